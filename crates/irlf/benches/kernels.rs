//! Criterion benches of the core kernels on models small enough for
//! regression tracking (`cargo bench -p irlf`); the paper-scale numbers come
//! from `cargo xtask bench`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use feature_expect::{feature_expectations, ForwardPass, Granularity, Occupancy};
use irl_maxent::{Demonstrations, LearnConfig, MaxEntIrl};
use mdp_core::{Par, StartDistribution, SyntheticMdp};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

/// One shared configuration: seeded models of growing size with the
/// paper-scale shape (9 actions, 4 successors, 8 of 1401 features active).
fn model(n_states: usize) -> mdp_core::Mdp {
    SyntheticMdp {
        n_states,
        successor_window: Some(1024),
        ..SyntheticMdp::paper_scale(2016)
    }
    .build()
    .expect("valid synthetic model")
}

const SIZES: [usize; 2] = [10_000, 100_000];
const H: usize = 15;

fn weights(k: usize) -> Vec<f64> {
    (0..k)
        .map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0)
        .collect()
}

fn kernels(c: &mut Criterion) {
    let mut group = c.benchmark_group("kernels");
    group.sample_size(10);
    for n in SIZES {
        let mdp = model(n);
        let t = mdp.transition();
        let reward = mdp.features().reward(&weights(mdp.features().n_features()));
        let planner = SoftPlanner::new(PlanSpec::time_indexed(H), Par::Rayon);
        let mut policy = Policy::empty();
        planner.plan_into(t, &reward, &mut policy).expect("plans");
        group.bench_with_input(BenchmarkId::new("backward_h15", n), &n, |b, _| {
            b.iter(|| planner.plan_into(t, &reward, &mut policy).expect("plans"))
        });
        let start = StartDistribution::uniform(n);
        let mut fp = ForwardPass::new(Par::Rayon).with_granularity(Granularity::State);
        let mut occ = Occupancy::new();
        group.bench_with_input(BenchmarkId::new("forward_h15", n), &n, |b, _| {
            b.iter(|| {
                fp.occupancy_into(t, &policy, &[&start], 1.0, &mut occ)
                    .expect("pushes")
            })
        });
        group.bench_with_input(BenchmarkId::new("features", n), &n, |b, _| {
            b.iter(|| feature_expectations(&occ, mdp.features(), Par::Rayon).expect("fits"))
        });
        let mu = feature_expectations(&occ, mdp.features(), Par::Rayon)
            .expect("fits")
            .remove(0);
        let demos =
            Demonstrations::from_expectations(mu, start.clone(), mdp.features()).expect("valid");
        let config = LearnConfig {
            max_iterations: 3,
            tolerance: 0.0,
            ..LearnConfig::new(H)
        };
        group.bench_with_input(BenchmarkId::new("maxent_3_iterations", n), &n, |b, _| {
            b.iter(|| {
                MaxEntIrl::new(config.clone())
                    .fit(t, mdp.features(), &demos)
                    .expect("fits")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, kernels);
criterion_main!(benches);
