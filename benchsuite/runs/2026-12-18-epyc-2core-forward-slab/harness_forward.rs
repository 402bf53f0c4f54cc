use std::time::Instant;
use mdp_core::{Par, StartDistribution};
fn main() {
    let mode = std::env::args().nth(1).unwrap_or("phases".into());
    let reps: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(5);
    let m_n: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1);
    let (f, phi) = mdp_core::SyntheticFactored::navigation_scale(2016).build().unwrap();
    let s_n = f.n_states();
    let k = phi.n_features();
    let w: Vec<f64> = (0..k).map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0).collect();
    let start = StartDistribution::uniform(s_n);
    let tests: Vec<u32> = (0..100u32).map(|i| (i * 8_101 + 7) % s_n as u32).collect();
    let start2 = StartDistribution::from_states(&tests, s_n).unwrap();
    let starts: Vec<&StartDistribution> = if m_n == 1 { vec![&start] } else { vec![&start, &start2] };
    let phis: Vec<&mdp_core::Features> = starts.iter().map(|_| &phi).collect();
    let mut ev = irl_maxent::Evaluator::new(&f, soft_planner::PlanSpec::time_indexed(30), Par::Rayon, feature_expect::DEFAULT_CHUNKS);
    ev.plan(&[(&phi, &w)]).unwrap();
    ev.push(&starts, &phis).unwrap();
    let mu0 = ev.expectations(&phi).unwrap();
    let (mut pl, mut pu, mut ex) = (f64::MAX, f64::MAX, f64::MAX);
    for _ in 0..reps {
        if mode != "forward" {
            let t = Instant::now(); ev.plan(&[(&phi, &w)]).unwrap(); pl = pl.min(t.elapsed().as_secs_f64());
        }
        if mode != "backward" {
            let t = Instant::now(); ev.push(&starts, &phis).unwrap(); pu = pu.min(t.elapsed().as_secs_f64());
            let t = Instant::now(); let mu = ev.expectations(&phi).unwrap(); ex = ex.min(t.elapsed().as_secs_f64());
            assert_eq!(mu, mu0);
        }
    }
    let h: u64 = mu0.iter().flatten().fold(0u64, |a, x| a.rotate_left(5) ^ x.to_bits());
    eprintln!("mode {mode} m {m_n}: plan {pl:.3} push {pu:.3} expectations {ex:.3} hash {h:016x}");
}
