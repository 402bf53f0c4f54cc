#!/usr/bin/env bash
# The Python package's tests, on the wheel a user would install:
# 1. `maturin build --release` (maturin from the package registry, in its
#    own virtual environment) makes the abi3 wheel in target/py-wheels;
# 2. a fresh virtual environment installs that wheel with its test extras
#    (pytest, scipy, gymnasium from the registry) with no Rust toolchain on
#    PATH, so nothing can be compiled behind the test's back;
# 3. pytest runs the suite against the installed package.
# Fails loudly if Python or the registry is unavailable, if the wheel is
# not abi3, or if pytest collects no tests (its exit code 5).
set -euo pipefail
cd "$(dirname "$0")/../../.."
root=$(pwd)
command -v python3 >/dev/null || { echo "irlf-py: FAIL: python3 not found" >&2; exit 1; }

build_venv="$root/target/py-build-venv"
if [ ! -x "$build_venv/bin/maturin" ]; then
  rm -rf "$build_venv"
  python3 -m venv "$build_venv" || { echo "irlf-py: FAIL: python3 -m venv failed" >&2; exit 1; }
  "$build_venv/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.9,<2" \
    || { echo "irlf-py: FAIL: pip install maturin failed" >&2; exit 1; }
fi
wheels="$root/target/py-wheels"
rm -rf "$wheels"
"$build_venv/bin/maturin" build --release --strip --quiet \
  --manifest-path crates/irlf-py/Cargo.toml --out "$wheels" \
  || { echo "irlf-py: FAIL: maturin build failed" >&2; exit 1; }
wheel=$(ls "$wheels"/irlf-*.whl)
case "$(basename "$wheel")" in
  *-abi3-*) echo "irlf-py: built $(basename "$wheel")" ;;
  *) echo "irlf-py: FAIL: $(basename "$wheel") is not an abi3 wheel" >&2; exit 1 ;;
esac

# PATH without the Rust toolchain: the wheel must install and run as is.
no_rust_path=$(printf '%s' "$PATH" | tr ':' '\n' | grep -v -e '\.cargo' -e rustup -e '/cargo/' | paste -sd: -)
venv="$root/target/py-venv"
rm -rf "$venv"
python3 -m venv "$venv" || { echo "irlf-py: FAIL: python3 -m venv failed" >&2; exit 1; }
export PATH="$venv/bin:$no_rust_path"
if command -v cargo >/dev/null || command -v rustc >/dev/null; then
  echo "irlf-py: FAIL: a Rust toolchain is still on PATH for the wheel test" >&2
  exit 1
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$wheel[test,gymnasium]" \
  || { echo "irlf-py: FAIL: pip install of the wheel failed" >&2; exit 1; }
set +e
"$venv/bin/python" -m pytest "crates/irlf-py/tests" -q -p no:cacheprovider -rs
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
  echo "irlf-py: FAIL: pytest collected no tests" >&2
  exit 1
fi
exit "$rc"
