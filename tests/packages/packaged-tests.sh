#!/usr/bin/env bash
# Packages every published crate (`cargo package`, which builds each from
# its own tarball), then runs each package's tests and doctests from the
# unpacked tarballs, so a test that reads a file outside its crate fails
# here. The unpacked packages form a scratch workspace whose
# `[patch.crates-io]` points each crate's dependencies on the others at
# their unpacked copies.
#
# Usage: bash tests/packages/packaged-tests.sh [WORK_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
work="${1:-$root/target/packaged}"
cd "$root"

# Every workspace member that may be published (publish = false ones are
# left out: xtask, the Python extension).
unpublished=(xtask irlf-py)
exclude=()
for p in "${unpublished[@]}"; do exclude+=(--exclude "$p"); done
cargo package --workspace "${exclude[@]}" --quiet

version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -n 1)
rm -rf "$work"
mkdir -p "$work"
members=() patches=()
for dir in crates/*/; do
  name=$(basename "$dir")
  [[ " ${unpublished[*]} " == *" $name "* ]] && continue
  tar -xzf "target/package/$name-$version.crate" -C "$work"
  for f in LICENSE-MIT LICENSE-APACHE README.md; do
    if [ ! -s "$work/$name-$version/$f" ]; then
      echo "error: the package of $name has no $f" >&2
      exit 1
    fi
  done
  members+=("\"$name-$version\"")
  patches+=("$name = { path = \"$name-$version\" }")
done
{
  echo '[workspace]'
  echo 'resolver = "2"'
  echo "members = [$(IFS=,; echo "${members[*]}")]"
  echo
  echo '[patch.crates-io]'
  printf '%s\n' "${patches[@]}"
  echo
  # The workspace's own profiles (numeric tests crawl at opt-level 0), so
  # that the external crates built for the workspace's tests are reused.
  sed -n '/^\[profile\./,$p' Cargo.toml
} >"$work/Cargo.toml"
cp Cargo.lock "$work/Cargo.lock"

cd "$work"
echo "== tests of the unpacked packages (${#members[@]} crates)"
CARGO_TARGET_DIR="$root/target" cargo test --workspace --quiet
