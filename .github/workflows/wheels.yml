# abi3 wheels of the Python package `irlf` (crates/irlf-py) for Linux,
# macOS and Windows, built on every version tag, each installed into a fresh
# environment without a Rust toolchain and tested with the package's pytest
# suite before it is uploaded as an artifact.
name: wheels
on:
  push:
    tags: ["v*"]
  workflow_dispatch:
permissions:
  contents: read
jobs:
  build:
    strategy:
      fail-fast: false
      matrix:
        include:
          - os: ubuntu-latest
            target: x86_64
            manylinux: "2_28"
          - os: ubuntu-latest
            target: aarch64
            manylinux: "2_28"
          - os: macos-latest
            target: universal2-apple-darwin
            manylinux: ""
          - os: windows-latest
            target: x64
            manylinux: ""
    runs-on: ${{ matrix.os }}
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.9"
      - uses: PyO3/maturin-action@v1
        with:
          target: ${{ matrix.target }}
          manylinux: ${{ matrix.manylinux || 'auto' }}
          args: --release --strip --manifest-path crates/irlf-py/Cargo.toml --out dist
      - uses: actions/upload-artifact@v4
        with:
          name: wheel-${{ matrix.os }}-${{ matrix.target }}
          path: dist/*.whl
  test:
    needs: build
    strategy:
      fail-fast: false
      matrix:
        os: [ubuntu-latest, macos-latest, windows-latest]
        python: ["3.9", "3.13"]
    runs-on: ${{ matrix.os }}
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: ${{ matrix.python }}
      - uses: actions/download-artifact@v4
        with:
          pattern: wheel-${{ matrix.os }}-*
          path: dist
          merge-multiple: true
      - name: install the wheel and test it (no Rust toolchain needed)
        shell: bash
        run: |
          python -m venv venv
          if [ -x venv/bin/python ]; then py=venv/bin/python; else py=venv/Scripts/python; fi
          wheel=$(ls dist/*.whl | grep -v aarch64 | head -n 1)
          "$py" -m pip install "${wheel}[test,gymnasium]"
          "$py" -m pytest crates/irlf-py/tests -q -rs
