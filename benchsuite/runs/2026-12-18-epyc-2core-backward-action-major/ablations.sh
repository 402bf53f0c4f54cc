#!/bin/bash
# Build the ablation binaries of the backward pass from a worktree at the
# commit measured (/tmp/wtB) and a copy of ../2026-12-18-epyc-2core-forward-slab/harness_forward.rs
# whose Cargo.toml points at it (/tmp/profB). Each binary is the harness with one
# part of the backward removed or replaced; the results are wrong, the timings are the point.
set -e
W=/tmp/wtB
OP=$W/crates/mdp-core/src/factored/operator.rs
BK=$W/crates/soft-planner/src/backup.rs
EL=$W/crates/soft-planner/src/elementary.rs
build() { (cd /tmp/profB && cargo build --release -q 2>&1 | grep -E "^error" -A5 || true); cp /tmp/profB/target/release/prof /tmp/abl_$1; (cd $W && git checkout -q -- .); }
(cd $W && git checkout -q -- .)
build full
# no exponential: a cheap affine map in its place
python3 - <<'P'
p='/tmp/wtB/crates/soft-planner/src/elementary.rs'
s=open(p).read()
s=s.replace("pub fn exp_nonpositive_fused(x: f64) -> f64 {","pub fn exp_nonpositive_fused(x: f64) -> f64 {\n    if true { return 1.0 + 1e-3 * x; }",1)
open(p,'w').write(s)
P
build noexp
# no logarithm
python3 - <<'P'
p='/tmp/wtB/crates/soft-planner/src/elementary.rs'
s=open(p).read()
s=s.replace("pub fn ln_normal(x: f64) -> f64 {","pub fn ln_normal(x: f64) -> f64 {\n    if true { return x - 1.0; }",1)
open(p,'w').write(s)
P
build noln
# no controlled sums: a constant in place of lanes_dot
sed -i 's/let acc = unsafe { lanes_dot(cp\[r\], cp\[r + 1\], ci, cv, u, n_p, p0) };/let acc = [0.25 * a as f64; LANES];/' $OP
build nosums
# no passive gather (U left as it was)
sed -i 's/        par.for_each_block(work, n_p, |c, u_line| {/        if false { par.for_each_block(work, n_p, |c, u_line| {/' $OP
python3 - <<'P'
p='/tmp/wtB/crates/mdp-core/src/factored/operator.rs'
s=open(p).read()
s=s.replace("""            self.passive_gather(&v[c * n_p..(c + 1) * n_p], u_line);
        });""","""            self.passive_gather(&v[c * n_p..(c + 1) * n_p], u_line);
        }); }""",1)
open(p,'w').write(s)
P
build nogather
# no reward read: Q = gamma * PV
python3 - <<'P'
p='/tmp/wtB/crates/soft-planner/src/backup.rs'
s=open(p).read()
s=s.replace("            let done = E::q_state_action(r, gamma, t);","            let done = a_n; for q in t.iter_mut() { *q *= gamma; } let _ = r;",1)
open(p,'w').write(s)
P
build noreward
# no policy write
python3 - <<'P'
p='/tmp/wtB/crates/soft-planner/src/backup.rs'
s=open(p).read()
s=s.replace("    let done = E::normalised_rows(t, &inv, pi);","    let done = a_n; std::hint::black_box(&inv);",1)
open(p,'w').write(s)
P
build nowrite
ls -la /tmp/abl_*
# Two more, built the same way (one line of lanes_dot in operator.rs each):
#  sumsl1: the controlled sums' loads from a stretch of U that stays in L1,
#          `let base = (c2 % 2) * n_p + (p_lo & 63);` (same loop, same
#          arithmetic, no traffic from L3);
#  pfD:    a software prefetch of U, D values ahead of the line read, for
#          D = 64, 128, 256:
#          `_mm_prefetch::<_MM_HINT_T0>(u.as_ptr().wrapping_add(base + D) as *const i8)`.
