//! Integration tests of irl-maxent: the gradient of eq. (19) against finite
//! differences of the dual, the likelihood identity on deterministic MDPs,
//! convergence, monotone descent, observers and errors.

use feature_expect::{feature_expectations, ForwardPass};
use irl_maxent::{
    dual_and_gradient, Demonstrations, Evaluator, InitialWeights, IrlError, IterationView,
    LearnConfig, MaxEntIrl, StopReason,
};
use mdp_core::{Dataset, Mdp, Par, StartDistribution, SyntheticMdp, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use soft_planner::{PlanSpec, SoftPlanner};

/// Exact expert feature expectations of the soft-optimal policy for `w`.
fn expert(mdp: &Mdp, w: &[f64], start: &StartDistribution, spec: PlanSpec) -> Vec<f64> {
    feature_expect::of_weights(mdp.transition(), mdp.features(), w, spec, start, Par::Seq).unwrap()
}

/// Trajectories sampled from the soft-optimal policy for `w` (for a
/// realistic, non-exact `mu~`).
fn sample(mdp: &Mdp, w: &[f64], h: usize, n: usize, seed: u64) -> Dataset {
    let t = mdp.transition();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(t, &mdp.features().reward(w))
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pick = |rng: &mut ChaCha8Rng, p: &mut dyn Iterator<Item = f64>| {
        let u: f64 = rng.random();
        let mut acc = 0.0;
        let mut last = 0;
        for (i, x) in p.enumerate() {
            acc += x;
            last = i;
            if u < acc {
                return i;
            }
        }
        last
    };
    let trajs = (0..n)
        .map(|_| {
            let mut s = rng.random_range(0..t.n_states());
            let (mut ss, mut aa) = (vec![], vec![]);
            for step in 0..h {
                let a = pick(
                    &mut rng,
                    &mut (0..t.n_actions()).map(|a| pi.prob(step, s, a)),
                );
                ss.push(s as u32);
                aa.push(a as u32);
                let (idx, val) = t.row(s, a);
                s = idx[pick(&mut rng, &mut val.iter().copied())] as usize;
            }
            Trajectory::new(ss, aa)
        })
        .collect();
    Dataset::new(trajs, t.n_states(), t.n_actions()).unwrap()
}

fn max_rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-8);
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

/// Central differences of `f` at `w` with step `eps`.
fn numeric_gradient(f: &mut dyn FnMut(&[f64]) -> f64, w: &[f64], eps: f64) -> Vec<f64> {
    (0..w.len())
        .map(|k| {
            let (mut p, mut m) = (w.to_vec(), w.to_vec());
            p[k] += eps;
            m[k] -= eps;
            (f(&p) - f(&m)) / (2.0 * eps)
        })
        .collect()
}

#[test]
fn gradient_equals_finite_differences_of_the_dual() {
    // A random stochastic MDP; mu~ and P_D from sampled demonstrations.
    let mdp = SyntheticMdp::small(20, 3, 5, 31).build().unwrap();
    let h = 6;
    let data = sample(&mdp, &[1.0, -0.5, 0.3, 0.0, -1.2], h, 40, 5);
    let w = [0.3, -0.2, 0.8, -0.6, 0.1];
    for gamma in [1.0, 0.9] {
        let demos =
            Demonstrations::from_dataset(data.clone(), mdp.features(), mdp.transition(), gamma)
                .unwrap();
        let spec = PlanSpec::time_indexed(h).with_discount(gamma);
        let mut ev = Evaluator::new(mdp.transition(), spec, Par::Seq, 4);
        let (_, grad) = dual_and_gradient(&mut ev, mdp.features(), &demos, &w).unwrap();
        let mut g = |x: &[f64]| {
            dual_and_gradient(&mut ev, mdp.features(), &demos, x)
                .unwrap()
                .0
        };
        let fd = numeric_gradient(&mut g, &w, 1e-5);
        let err = max_rel_err(&fd, &grad);
        assert!(
            err < 1e-6,
            "gamma {gamma}: relative error {err:e}\n fd {fd:?}\n an {grad:?}"
        );
    }
}

#[test]
fn on_a_deterministic_mdp_the_dual_is_the_negative_log_likelihood() {
    // Deterministic: Q_t(s, a) = R(s, a) + V_{t+1}(s'), so sum_t log pi_t(a_t|s_t)
    // telescopes to sum_t R(s_t, a_t) - V_1(s_1): the mean negative
    // log-likelihood equals g(w) exactly, and its gradient is mu_pi - mu~.
    let mdp = SyntheticMdp {
        successors: 1,
        ..SyntheticMdp::small(15, 3, 4, 77)
    }
    .build()
    .unwrap();
    let h = 5;
    let data = sample(&mdp, &[0.5, -1.0, 1.0, 0.2], h, 30, 9);
    let demos =
        Demonstrations::from_dataset(data.clone(), mdp.features(), mdp.transition(), 1.0).unwrap();
    let mut ev = Evaluator::new(mdp.transition(), PlanSpec::time_indexed(h), Par::Seq, 4);
    let w = [0.1, 0.4, -0.3, 0.7];
    let mut nll = |x: &[f64]| -> f64 {
        let pi = ev.plan(&[(mdp.features(), x)]).unwrap();
        -pi.log_likelihood(&data).unwrap()
    };
    let fd = numeric_gradient(&mut nll, &w, 1e-5);
    let nll_w = nll(&w);
    let mut ev = Evaluator::new(mdp.transition(), PlanSpec::time_indexed(h), Par::Seq, 4);
    let (dual, grad) = dual_and_gradient(&mut ev, mdp.features(), &demos, &w).unwrap();
    assert!(
        (nll_w - dual).abs() < 1e-12 * dual.abs().max(1.0),
        "{nll_w} vs {dual}"
    );
    let err = max_rel_err(&fd, &grad);
    assert!(err < 1e-6, "relative error {err:e}");
}

#[test]
fn converges_to_the_expert_expectations_with_monotone_dual() {
    let mdp = SyntheticMdp::small(25, 3, 4, 3).build().unwrap();
    let start = StartDistribution::from_states(&[0, 5, 9, 14, 22], 25).unwrap();
    let h = 6;
    let mu = expert(
        &mdp,
        &[1.0, -1.0, 0.5, -0.25],
        &start,
        PlanSpec::time_indexed(h),
    );
    let demos = Demonstrations::from_expectations(mu, start, mdp.features()).unwrap();
    let config = LearnConfig {
        learning_rate: 0.1,
        max_iterations: 3000,
        tolerance: 1e-5,
        ..LearnConfig::new(h)
    };
    let fit = MaxEntIrl::new(config)
        .fit(mdp.transition(), mdp.features(), &demos)
        .unwrap();
    let last = fit.history.last().unwrap();
    assert!(
        matches!(fit.stop, StopReason::Converged { .. }),
        "{:?} after {}",
        fit.stop,
        fit.history.len()
    );
    assert!(last.feature_mismatch < 1e-4);
    for pair in fit.history.windows(2) {
        assert!(
            pair[1].dual <= pair[0].dual + 1e-12,
            "dual rose at {}: {} -> {}",
            pair[1].iteration,
            pair[0].dual,
            pair[1].dual
        );
    }
    // The weights returned are those of the returned policy.
    assert_eq!(fit.weights, last.weights);
}

#[test]
fn observer_sees_every_iteration_and_extra_starts_match_a_separate_pass() {
    let mdp = SyntheticMdp::small(30, 3, 4, 6).build().unwrap();
    let start = StartDistribution::uniform(30);
    let test = StartDistribution::from_states(&[1, 2, 3, 4], 30).unwrap();
    let h = 5;
    let mu = expert(
        &mdp,
        &[1.0, 0.0, -1.0, 0.5],
        &start,
        PlanSpec::time_indexed(h),
    );
    let demos = Demonstrations::from_expectations(mu, start, mdp.features()).unwrap();
    let config = LearnConfig {
        max_iterations: 7,
        tolerance: 0.0,
        ..LearnConfig::new(h)
    };
    let mut seen = Vec::new();
    let mut observer = |v: &IterationView<'_>| {
        let occ = ForwardPass::new(Par::Seq)
            .occupancy(mdp.transition(), v.policy, &[&test], 1.0)
            .unwrap();
        let direct = feature_expectations(&occ, mdp.features(), Par::Seq)
            .unwrap()
            .remove(0);
        assert_eq!(v.extra_mu.len(), 1);
        for (a, b) in v.extra_mu[0].iter().zip(&direct) {
            assert!((a - b).abs() < 1e-12);
        }
        seen.push(v.record.iteration);
    };
    let fit = MaxEntIrl::new(config)
        .fit_with(
            mdp.transition(),
            mdp.features(),
            &demos,
            std::slice::from_ref(&test),
            &mut observer,
        )
        .unwrap();
    assert_eq!(seen, (0..7).collect::<Vec<_>>());
    assert_eq!(fit.history.len(), 7);
    assert_eq!(fit.stop, StopReason::MaxIterations);
    // Each step is w <- w - alpha (mu_pi - mu~); the gradient norm recorded is
    // the size of the move divided by alpha.
    for pair in fit.history.windows(2) {
        let moved: f64 = pair[1]
            .weights
            .iter()
            .zip(&pair[0].weights)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!((moved / 0.1 - pair[0].gradient_norm).abs() < 1e-12);
    }
}

#[test]
fn same_seed_same_bits_for_any_thread_count() {
    let mdp = SyntheticMdp {
        dense_features: false,
        ..SyntheticMdp::small(2000, 4, 10, 13)
    }
    .build()
    .unwrap();
    let start = StartDistribution::from_states(&[0, 100, 1999], 2000).unwrap();
    let mu = expert(&mdp, &[0.5; 10], &start, PlanSpec::time_indexed(8));
    let demos = Demonstrations::from_expectations(mu, start, mdp.features()).unwrap();
    let config = LearnConfig {
        max_iterations: 5,
        initial_weights: InitialWeights::Random {
            seed: 42,
            scale: 1.0,
        },
        ..LearnConfig::new(8)
    };
    let fit = |par: Par| {
        let c = LearnConfig {
            par,
            ..config.clone()
        };
        MaxEntIrl::new(c)
            .fit(mdp.transition(), mdp.features(), &demos)
            .unwrap()
            .history
    };
    let base = fit(Par::Seq);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        assert_eq!(pool.install(|| fit(Par::Rayon)), base, "{threads} threads");
    }
    // The seed decides the starting weights.
    let w42 = InitialWeights::Random {
        seed: 42,
        scale: 1.0,
    }
    .materialise(mdp.features())
    .unwrap();
    let w43 = InitialWeights::Random {
        seed: 43,
        scale: 1.0,
    }
    .materialise(mdp.features())
    .unwrap();
    assert_eq!(base[0].weights, w42);
    assert_ne!(w42, w43);
    assert!(w42.iter().all(|x| x.abs() <= 1.0));
}

#[test]
fn log_likelihood_is_recorded_when_trajectories_are_known() {
    let mdp = SyntheticMdp::small(10, 2, 3, 2).build().unwrap();
    let data = sample(&mdp, &[1.0, 0.0, -1.0], 4, 10, 1);
    let demos = Demonstrations::from_dataset(data, mdp.features(), mdp.transition(), 1.0).unwrap();
    let fit = MaxEntIrl::new(LearnConfig {
        max_iterations: 3,
        ..LearnConfig::new(4)
    })
    .fit(mdp.transition(), mdp.features(), &demos)
    .unwrap();
    // Zero weights: uniform policy, log-likelihood 4 ln(1/2).
    assert!((fit.history[0].log_likelihood.unwrap() - 4.0 * 0.5f64.ln()).abs() < 1e-12);
    assert!(fit.history.iter().all(|r| r.log_likelihood.is_some()));
}

#[test]
fn bad_configs_and_data_are_errors() {
    let mdp = SyntheticMdp::small(10, 2, 3, 2).build().unwrap();
    let (t, phi) = (mdp.transition(), mdp.features());
    let demos =
        Demonstrations::from_expectations(vec![1.0; 3], StartDistribution::uniform(10), phi)
            .unwrap();
    let fit = |c: LearnConfig| MaxEntIrl::new(c).fit(t, phi, &demos).unwrap_err();
    let base = LearnConfig::new(4);
    for (c, name) in [
        (
            LearnConfig {
                learning_rate: 0.0,
                ..base.clone()
            },
            "learning_rate",
        ),
        (
            LearnConfig {
                learning_rate: f64::NAN,
                ..base.clone()
            },
            "learning_rate",
        ),
        (
            LearnConfig {
                max_iterations: 0,
                ..base.clone()
            },
            "max_iterations",
        ),
        (
            LearnConfig {
                tolerance: -1.0,
                ..base.clone()
            },
            "tolerance",
        ),
        (
            LearnConfig {
                forward_chunks: 0,
                ..base.clone()
            },
            "forward_chunks",
        ),
        (
            LearnConfig {
                initial_weights: InitialWeights::Random {
                    seed: 1,
                    scale: f64::NAN,
                },
                ..base.clone()
            },
            "initial_weights.scale",
        ),
    ] {
        match fit(c) {
            IrlError::InvalidConfig { name: n, .. } => assert_eq!(n, name),
            other => panic!("{name}: unexpected {other:?}"),
        }
    }
    assert!(matches!(
        fit(LearnConfig {
            initial_weights: InitialWeights::Explicit(vec![0.0; 2]),
            ..base.clone()
        }),
        IrlError::Model(mdp_core::MdpError::FeatureCount {
            expected: 3,
            found: 2,
            ..
        })
    ));
    assert!(matches!(
        fit(LearnConfig {
            plan: PlanSpec::time_indexed(0),
            ..base.clone()
        }),
        IrlError::Planner(_)
    ));
    let e = Demonstrations::from_expectations(vec![1.0; 4], StartDistribution::uniform(10), phi)
        .unwrap_err();
    assert!(matches!(
        e,
        IrlError::Model(mdp_core::MdpError::FeatureCount {
            expected: 3,
            found: 4,
            ..
        })
    ));
    // Demonstrations of length 3 for a horizon-4 learner.
    let data = Dataset::new(vec![Trajectory::new(vec![0, 1, 2], vec![0, 1, 0])], 10, 2).unwrap();
    let short = Demonstrations::from_dataset_unchecked(data, phi, 10, 2, 1.0).unwrap();
    let e = MaxEntIrl::new(base.clone())
        .fit(t, phi, &short)
        .unwrap_err();
    assert!(matches!(
        e,
        IrlError::HorizonMismatch {
            which: "successful",
            expected: 4,
            found: 3
        }
    ));
    // A dataset validated against a bigger model is re-checked.
    let big = Dataset::new(vec![Trajectory::new(vec![50], vec![0])], 100, 2).unwrap();
    let e = Demonstrations::from_dataset(big, phi, t, 1.0).unwrap_err();
    assert!(matches!(
        e,
        IrlError::Model(mdp_core::MdpError::StateOutOfRange { state: 50, .. })
    ));
    let e = MaxEntIrl::new(base.clone())
        .fit_with(
            t,
            phi,
            &demos,
            &[StartDistribution::uniform(9)],
            &mut irl_maxent::NoObserver,
        )
        .unwrap_err();
    assert!(matches!(
        e,
        IrlError::Expect(feature_expect::ExpectError::StartSize { index: 0, .. })
    ));
    fn assert_send_sync<T: Send + Sync + 'static>() {}
    assert_send_sync::<IrlError>();
}
