#!/bin/bash
# Build the ablation binaries of the factored forward pass from a worktree at the
# commit measured (/tmp/wtF) and a copy of ../2026-12-18-epyc-2core-forward-slab/harness_forward.rs
# whose Cargo.toml points at it (/tmp/profF). Each binary is the harness with one
# part of the forward pass removed; the results are wrong, the timings are the point.
set -e
W=/tmp/wtF
OP=$W/crates/mdp-core/src/factored/operator.rs
FW=$W/crates/feature-expect/src/forward.rs
build() { (cd /tmp/profF && cargo build --release -q 2>&1 | grep -E "^error" -A7 || true); cp /tmp/profF/target/release/prof /tmp/fabl_$1; (cd $W && git checkout -q -- .); }
(cd $W && git checkout -q -- .)
build full
# no occupancy update (M = 1)
python3 - <<'P'
p='/tmp/wtF/crates/mdp-core/src/factored/operator.rs'
s=open(p).read()
old="""        if m_n == 1 {
            if let Some((g, occ)) = occ {"""
assert old in s
s=s.replace(old,"""        if m_n == 1 {
            if let Some((g, occ)) = occ.filter(|_| false) {""",1)
open(p,'w').write(s)
P
build noocc
# no controlled scatter (the mass still written, the spans still counted)
python3 - <<'P'
p='/tmp/wtF/crates/mdp-core/src/factored/operator.rs'
s=open(p).read()
old="""                    W::add_contiguous(&mut out[base..base + src.len()], src, cv[q]);"""
assert old in s
s=s.replace(old,"""                    std::hint::black_box((base, src.len(), cv[q]));""",1)
open(p,'w').write(s)
P
build noscatter
# no passive stage
python3 - <<'P'
p='/tmp/wtF/crates/mdp-core/src/factored/operator.rs'
s=open(p).read()
old="""        let (pp, pi, pv) = self.passive.csr();
        let line = n_p * m_n;"""
assert old in s
s=s.replace(old,"""        if std::hint::black_box(true) { return; }
        let (pp, pi, pv) = self.passive.csr();
        let line = n_p * m_n;""",1)
open(p,'w').write(s)
P
build nofinish
# no reduction of the chunk buffers (cur left as it was) and no zeroing of them
python3 - <<'P'
p='/tmp/wtF/crates/feature-expect/src/forward.rs'
s=open(p).read()
old="""                    buf[written.start * m_n..written.end * m_n].fill(0.0);"""
assert old in s
s=s.replace(old,"""                    std::hint::black_box(&buf);""",1)
old="""                    Par::Rayon => cur
                        .par_chunks_mut(REDUCE_BLOCK)
                        .enumerate()
                        .for_each(reduce),"""
assert old in s
s=s.replace(old,"""                    Par::Rayon => if std::hint::black_box(false) { cur
                        .par_chunks_mut(REDUCE_BLOCK)
                        .enumerate()
                        .for_each(reduce) },""",1)
open(p,'w').write(s)
P
build noreduce
# no mass loop: the spread writes nothing to the mass (the scatter reads stale mass)
python3 - <<'P'
p='/tmp/wtF/crates/mdp-core/src/factored/operator.rs'
s=open(p).read()
old="""            for (a, col) in mass.chunks_exact_mut(len).enumerate() {
                for ((x, &dk), pk) in col.iter_mut().zip(d).zip(pi.chunks_exact(a_n)) {
                    *x = dk * pk[a];
                }
            }
            return;"""
assert old in s
s=s.replace(old,"""            if std::hint::black_box(false) { for (a, col) in mass.chunks_exact_mut(len).enumerate() {
                for ((x, &dk), pk) in col.iter_mut().zip(d).zip(pi.chunks_exact(a_n)) {
                    *x = dk * pk[a];
                }
            } }
            if mass[0] == 0.0 { mass.fill(1e-9); }
            return;""",1)
open(p,'w').write(s)
P
build nomass
ls -la /tmp/fabl_*
