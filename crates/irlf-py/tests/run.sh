#!/usr/bin/env bash
# The Python package's tests: a fresh virtual environment, `pip install` of
# the package from its source (maturin, numpy, scipy and pytest come from the
# package registry), then its pytest suite. Fails loudly if Python or the
# registry is unavailable, or if pytest collects no tests (its exit code 5).
set -euo pipefail
cd "$(dirname "$0")/../../.."
root=$(pwd)
command -v python3 >/dev/null || { echo "irlf-py: FAIL: python3 not found" >&2; exit 1; }
venv="$root/target/py-venv"
rm -rf "$venv"
python3 -m venv "$venv" || { echo "irlf-py: FAIL: python3 -m venv failed" >&2; exit 1; }
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "./crates/irlf-py[test]" \
  || { echo "irlf-py: FAIL: pip install ./crates/irlf-py failed" >&2; exit 1; }
set +e
"$venv/bin/python" -m pytest "crates/irlf-py/tests" -q -p no:cacheprovider
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "irlf-py: FAIL: pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
