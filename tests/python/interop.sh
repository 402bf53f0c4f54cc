#!/usr/bin/env bash
# Interoperability test: a Python program builds an MDP bundle with numpy and
# scipy.sparse, runs `irlf plan` and `irlf learn`, and checks the results
# against its own numpy computation. Creates a virtual environment and
# installs numpy and scipy from the package registry; if Python or the
# registry is unavailable it fails loudly (exit 1), it never skips.
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

command -v python3 >/dev/null || { echo "interop: FAIL: python3 not found" >&2; exit 1; }
echo "interop: building irlf (release)"
cargo build --release -q -p irlf-cli
venv="$root/target/interop-venv"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" || { echo "interop: FAIL: python3 -m venv failed" >&2; exit 1; }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check numpy scipy \
  || { echo "interop: FAIL: cannot install numpy and scipy from the package registry" >&2; exit 1; }
work="$root/target/interop"
rm -rf "$work"
mkdir -p "$work"
"$venv/bin/python" tests/python/interop.py --irlf "$root/target/release/irlf" --work "$work"
