#!/usr/bin/env bash
# Two crates a new user would write, outside the workspace, with path
# dependencies on this one:
#
# 1. `light` depends on mdp-core and soft-planner with their default
#    features: faer, sprs and serde must not be in its dependency tree, and
#    a clean build of it is timed.
# 2. `readme` depends on irlf alone and runs the README's example as its
#    main: the facade must carry everything the example uses.
#
# Usage: bash tests/packages/fresh-crates.sh [WORK_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
work="${1:-$root/target/fresh-crates}"
rm -rf "$work"
mkdir -p "$work"

# The same versions of the external crates as the workspace resolves.
new_crate() {
  local name=$1 deps=$2
  mkdir -p "$work/$name/src"
  cat >"$work/$name/Cargo.toml" <<TOML
[package]
name = "$name"
version = "0.0.0"
edition = "2021"
publish = false

[dependencies]
$deps

[workspace]
TOML
  cp "$root/Cargo.lock" "$work/$name/Cargo.lock"
}

echo "== light: mdp-core + soft-planner, default features"
new_crate light "mdp-core = { path = \"$root/crates/mdp-core\" }
soft-planner = { path = \"$root/crates/soft-planner\" }"
cat >"$work/light/src/main.rs" <<'RS'
use mdp_core::{Par, Reward, TransitionBuilder};
use soft_planner::{PlanSpec, SoftPlanner};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut b = TransitionBuilder::new(1, 2);
    b.add(0, 0, 0, 1.0)?.add(0, 1, 0, 1.0)?;
    let r = Reward::per_state_action(vec![0.0, 3f64.ln()]);
    let pi = SoftPlanner::new(PlanSpec::time_indexed(2), Par::Seq).plan(&b.build()?, &r)?;
    assert!((pi.prob(0, 0, 1) - 0.75).abs() < 1e-12);
    Ok(())
}
RS
tree=$(cd "$work/light" && cargo tree -e normal --prefix none)
for heavy in faer sprs serde postcard; do
  if grep -Eq "^$heavy v" <<<"$tree"; then
    echo "error: $heavy is in the default dependency tree of mdp-core + soft-planner:" >&2
    echo "$tree" >&2
    exit 1
  fi
done
echo "no faer, sprs, serde or postcard among $(wc -l <<<"$tree") crates"
start=$(date +%s)
(cd "$work/light" && CARGO_TARGET_DIR="$work/light/target" cargo build -q)
echo "clean build of light: $(( $(date +%s) - start )) s"
(cd "$work/light" && CARGO_TARGET_DIR="$work/light/target" cargo run -q)

echo "== readme: irlf alone, the README's example as main"
new_crate readme "irlf = { path = \"$root/crates/irlf\" }"
{
  echo 'fn main() -> Result<(), Box<dyn std::error::Error>> {'
  # The README's first rust block, its hidden doctest lines (`# `) shown
  # and its trailing `Ok::<...>(())` kept as the return value.
  awk '/^```rust$/{on=1; next} on && /^```$/{exit} on' "$root/README.md" | sed 's/^# //'
  echo '}'
} >"$work/readme/src/main.rs"
(cd "$work/readme" && CARGO_TARGET_DIR="$root/target/fresh-crates-target" cargo run -q --release)
echo "the README's example ran with irlf as the only dependency"
