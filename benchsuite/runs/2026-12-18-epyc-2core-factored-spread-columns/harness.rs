use std::time::Instant;
use mdp_core::{Par, StartDistribution, Dynamics};
use soft_planner::{PlanSpec, SoftPlanner};
use feature_expect::ForwardPass;
fn main() {
    let what = std::env::args().nth(1).unwrap_or("both".into());
    let reps: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(4);
    let (f, phi) = mdp_core::SyntheticFactored::navigation_scale(2016).build().unwrap();
    let s_n = f.n_states();
    let w: Vec<f64> = (0..phi.n_features()).map(|k| -0.01 * (k % 7) as f64).collect();
    let r = phi.reward(&w);
    let spec = PlanSpec::time_indexed(30);
    let mut planner = SoftPlanner::new(spec, Par::Rayon);
    let pi = planner.plan(&f, &r).unwrap();
    let starts: Vec<u32> = (0..47u32).map(|i| (i * 17231) % s_n as u32).collect();
    let start = StartDistribution::from_states(&starts, s_n).unwrap();
    let tests: Vec<u32> = (0..100u32).map(|i| (i * 8_101 + 7) % s_n as u32).collect();
    let start2 = StartDistribution::from_states(&tests, s_n).unwrap();
    let mut fp = ForwardPass::new(Par::Rayon);
    fp.set_granularity(feature_expect::Granularity::for_features(&[&phi]));
    let mut occ = feature_expect::Occupancy::new();
    let mut reuse = soft_planner::Policy::empty();
    for _ in 0..reps {
        if what == "both" || what == "backward" {
            let t = Instant::now();
            planner.plan_into(&f, &r, &mut reuse).unwrap();
            eprintln!("backward {:.3}", t.elapsed().as_secs_f64());
        }
        if what == "both" || what == "forward" {
            let t = Instant::now();
            fp.occupancy_into(&f, &pi, &[&start], 1.0, &mut occ).unwrap();
            eprintln!("forward {:.3}", t.elapsed().as_secs_f64());
        }
        if what == "forward2" {
            let t = Instant::now();
            fp.occupancy_into(&f, &pi, &[&start], 1.0, &mut occ).unwrap();
            let one = t.elapsed().as_secs_f64();
            let t = Instant::now();
            fp.occupancy_into(&f, &pi, &[&start, &start2], 1.0, &mut occ).unwrap();
            eprintln!("forward M=1 {:.3}  M=2 {:.3}", one, t.elapsed().as_secs_f64());
        }
    }
    let tot: f64 = occ.state(0).iter().sum();
    println!("{tot}");
}
