use std::time::Instant;
use mdp_core::{Par, StartDistribution};
pub fn phases(reps: usize) {
    let (f, phi) = mdp_core::SyntheticFactored::navigation_scale(2016).build().unwrap();
    let s_n = f.n_states();
    eprintln!("features bytes {:.0} MB, rows {}", phi.memory_bytes() as f64/1e6, phi.rows());
    let k = phi.n_features();
    let w: Vec<f64> = (0..k).map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0).collect();
    let start = StartDistribution::uniform(s_n);
    let mut ev = irl_maxent::Evaluator::new(&f, soft_planner::PlanSpec::time_indexed(30), Par::Rayon, feature_expect::DEFAULT_CHUNKS);
    let mut buf = vec![0.0; phi.rows()];
    for _ in 0..reps {
        let t = Instant::now(); phi.reward_into(&w, &mut buf); let rw = t.elapsed().as_secs_f64();
        let t = Instant::now(); ev.plan(&[(&phi, &w)]).unwrap(); let pl = t.elapsed().as_secs_f64();
        let t = Instant::now(); ev.push(&[&start], &[&phi]).unwrap(); let pu = t.elapsed().as_secs_f64();
        let t = Instant::now(); let mu = ev.expectations(&phi).unwrap(); let ex = t.elapsed().as_secs_f64();
        std::hint::black_box(mu);
        eprintln!("reward_into {rw:.3} plan(incl reward) {pl:.3} push {pu:.3} expectations {ex:.3} total {:.3}", pl+pu+ex);
    }
}
pub fn feat(reps: usize) {
    let (f, phi) = mdp_core::SyntheticFactored::navigation_scale(2016).build().unwrap();
    let s_n = f.n_states();
    let k = phi.n_features();
    let w: Vec<f64> = (0..k).map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0).collect();
    let start = StartDistribution::uniform(s_n);
    let tests: Vec<u32> = (0..100u32).map(|i| (i * 8_101 + 7) % s_n as u32).collect();
    let start2 = StartDistribution::from_states(&tests, s_n).unwrap();
    let mut ev = irl_maxent::Evaluator::new(&f, soft_planner::PlanSpec::time_indexed(30), Par::Rayon, feature_expect::DEFAULT_CHUNKS);
    ev.plan(&[(&phi, &w)]).unwrap();
    let mut buf = vec![0.0; phi.rows()];
    let (mut a, mut b, mut c, mut d) = (f64::MAX, f64::MAX, f64::MAX, f64::MAX);
    ev.push(&[&start], &[&phi]).unwrap();
    let mu1 = ev.expectations(&phi).unwrap();
    for _ in 0..reps {
        let t = Instant::now(); phi.reward_into(&w, &mut buf); a = a.min(t.elapsed().as_secs_f64());
        let t = Instant::now(); ev.plan(&[(&phi, &w)]).unwrap(); c = c.min(t.elapsed().as_secs_f64());
        let t = Instant::now(); let mu = ev.expectations(&phi).unwrap(); b = b.min(t.elapsed().as_secs_f64());
        std::hint::black_box(mu);
    }
    let r = phi.reward(&w);
    let planner = soft_planner::SoftPlanner::new(soft_planner::PlanSpec::time_indexed(30), Par::Rayon);
    let mut pol = soft_planner::Policy::empty();
    let mut e = f64::MAX;
    for _ in 0..reps.min(4) {
        let t = Instant::now(); planner.plan_into(&f, &r, &mut pol).unwrap(); e = e.min(t.elapsed().as_secs_f64());
    }
    eprintln!("plan_into alone {e:.4}");
    drop(pol);
    ev.push(&[&start, &start2], &[&phi]).unwrap();
    let mu2 = ev.expectations(&phi).unwrap();
    for _ in 0..reps {
        let t = Instant::now(); let mu = ev.expectations(&phi).unwrap(); d = d.min(t.elapsed().as_secs_f64());
        std::hint::black_box(mu);
    }
    let h = |v: &[Vec<f64>]| v.iter().flatten().fold(0u64, |acc, x| acc.rotate_left(5) ^ x.to_bits());
    let hr = buf.iter().fold(0u64, |acc, x| acc.rotate_left(5) ^ x.to_bits());
    eprintln!("min: reward_into {a:.4} plan {c:.4} expectations(1) {b:.4} expectations(2) {d:.4}  hashes {:x} {:x} {:x}", hr, h(&mu1), h(&mu2));
}
pub fn rw(reps: usize) {
    use rayon::prelude::*;
    let (_f, phi) = mdp_core::SyntheticFactored::navigation_scale(2016).build().unwrap();
    let k = phi.n_features();
    let w: Vec<f64> = (0..k).map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0).collect();
    let (indptr, indices) = phi.sparse_parts().unwrap();
    let n = phi.rows();
    eprintln!("nnz/row {:.2}", indices.len() as f64 / n as f64);
    let mut out = vec![0.0; n];
    let mut out2 = vec![0.0; n];
    for _ in 0..reps {
        let t = Instant::now(); phi.reward_into(&w, &mut out); let a = t.elapsed().as_secs_f64();
        let t = Instant::now();
        out2.par_chunks_mut(4096).enumerate().for_each(|(b, ch)| {
            let r0 = b * 4096;
            let mut i = 0;
            while i + 4 <= ch.len() {
                let mut acc = [-0.0f64; 4];
                let mut q = [indptr[r0+i], indptr[r0+i+1], indptr[r0+i+2], indptr[r0+i+3]];
                let e = [indptr[r0+i+1], indptr[r0+i+2], indptr[r0+i+3], indptr[r0+i+4]];
                loop {
                    let mut any = false;
                    for j in 0..4 { if q[j] < e[j] { acc[j] += unsafe { *w.get_unchecked(*indices.get_unchecked(q[j]) as usize) }; q[j] += 1; any = true; } }
                    if !any { break; }
                }
                ch[i..i+4].copy_from_slice(&acc);
                i += 4;
            }
            for j in i..ch.len() { ch[j] = phi.dot_row(r0 + j, &w); }
        });
        let b = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let s: f64 = indices.par_chunks(1<<16).map(|c| c.iter().map(|&x| x as f64).sum::<f64>()).sum();
        let c = t.elapsed().as_secs_f64();
        std::hint::black_box(s);
        eprintln!("reward_into {a:.4} interleaved4 {b:.4} stream-indices {c:.4} same {}", out.iter().zip(&out2).all(|(x,y)| x.to_bits()==y.to_bits()));
    }
}
