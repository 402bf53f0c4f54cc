//! The optimizers against each other: Adam and L-BFGS reach the policy of a
//! long fixed-step run, L-BFGS's dual decreases at every iterate, and the
//! planner calls and stop reasons are reported as they happen.

use irl_maxent::{
    Adam, Demonstrations, Fit, IrlError, Lbfgs, LearnConfig, MaxEntIrl, Optimizer, Returned,
    StopReason,
};
use mdp_core::{Mdp, Par, StartDistribution, SyntheticMdp};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

/// Exact expert feature expectations of the soft-optimal policy for `w`.
fn expert(mdp: &Mdp, w: &[f64], start: &StartDistribution, h: usize) -> Vec<f64> {
    let spec = PlanSpec::time_indexed(h);
    feature_expect::of_weights(mdp.transition(), mdp.features(), w, spec, start, Par::Seq).unwrap()
}

struct Case {
    mdp: Mdp,
    demos: Demonstrations,
    h: usize,
}

fn case(n: usize, a: usize, k: usize, seed: u64, h: usize, w: &[f64]) -> Case {
    let mdp = SyntheticMdp::small(n, a, k, seed).build().unwrap();
    let states: Vec<u32> = (0..n as u32).step_by(3).collect();
    let start = StartDistribution::from_states(&states, n).unwrap();
    let mu = expert(&mdp, w, &start, h);
    let demos = Demonstrations::from_expectations(mu, start, mdp.features()).unwrap();
    Case { mdp, demos, h }
}

fn fit(c: &Case, optimizer: Optimizer, learning_rate: f64, iterations: usize, tol: f64) -> Fit {
    let config = LearnConfig {
        learning_rate,
        optimizer,
        max_iterations: iterations,
        tolerance: tol,
        par: Par::Seq,
        ..LearnConfig::new(c.h)
    };
    MaxEntIrl::new(config)
        .fit(c.mdp.transition(), c.mdp.features(), &c.demos)
        .unwrap()
}

fn max_pi_difference(a: &Policy, b: &Policy) -> f64 {
    a.probs()
        .iter()
        .zip(b.probs())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

fn converged(f: &Fit, tol: f64) {
    assert!(
        matches!(f.stop, StopReason::Converged { gradient_max } if gradient_max < tol),
        "{:?} after {} iterates",
        f.stop,
        f.history.len()
    );
}

fn cases() -> [Case; 2] {
    [
        case(25, 3, 4, 3, 6, &[1.0, -1.0, 0.5, -0.25]),
        case(40, 4, 6, 11, 8, &[0.8, -0.6, 0.4, -0.2, 0.3, 0.0]),
    ]
}

/// The policy planned afresh for `w`.
fn plan(c: &Case, w: &[f64]) -> Policy {
    SoftPlanner::new(PlanSpec::time_indexed(c.h), Par::Seq)
        .plan(c.mdp.transition(), &c.mdp.features().reward(w))
        .unwrap()
}

#[test]
fn adam_and_lbfgs_reach_the_policy_of_a_long_fixed_step_run() {
    // The dual is strictly convex here (exact expert expectations, features
    // in general position), so every optimizer that drives the mismatch to
    // 1e-8 reaches the same policy; the difference left is of the order of
    // the mismatch.
    for c in cases() {
        let fixed = fit(&c, Optimizer::Fixed, 0.1, 50_000, 1e-8);
        let adam = fit(&c, Optimizer::Adam(Adam::default()), 0.1, 50_000, 1e-8);
        let lbfgs = fit(&c, Optimizer::Lbfgs(Lbfgs::default()), 0.1, 1000, 1e-8);
        for f in [&fixed, &adam, &lbfgs] {
            converged(f, 1e-8);
            let d = max_pi_difference(&f.policy, &fixed.policy);
            assert!(d < 1e-6, "max |pi difference| {d:e}");
        }
        // L-BFGS is the cheaper by far: a sanity bound, not the benchmark.
        let calls = |f: &Fit| f.history.last().unwrap().planner_calls;
        assert!(
            4 * calls(&lbfgs) <= calls(&fixed),
            "{} vs {}",
            calls(&lbfgs),
            calls(&fixed)
        );
    }
}

#[test]
fn lbfgs_dual_never_rises_and_its_planner_calls_are_counted() {
    for c in cases() {
        // Tolerance 0: it runs on into the dual's rounding, where the
        // approximate Wolfe acceptance lets it move within 1e-10 relative.
        let f = fit(&c, Optimizer::Lbfgs(Lbfgs::default()), 0.1, 60, 0.0);
        for pair in f.history.windows(2) {
            let (a, b) = (pair[0].dual, pair[1].dual);
            assert!(
                b <= a + 1e-10 * a.abs().max(1.0),
                "dual rose at {}: {a} -> {b}",
                pair[1].iteration
            );
            assert!(pair[1].planner_calls > pair[0].planner_calls);
        }
        // Before the rounding floor every accepted step is an Armijo
        // decrease.
        for pair in f
            .history
            .windows(2)
            .take_while(|p| p[0].feature_mismatch > 1e-6)
        {
            assert!(pair[1].dual < pair[0].dual);
        }
        assert_eq!(f.history[0].planner_calls, 1);
        for (i, r) in f.history.iter().enumerate() {
            assert_eq!(r.iteration, i);
        }
    }
}

#[test]
fn fixed_and_adam_make_one_planner_call_per_iterate() {
    let c = &cases()[0];
    for o in [Optimizer::Fixed, Optimizer::Adam(Adam::default())] {
        let f = fit(c, o, 0.1, 25, 0.0);
        assert_eq!(f.stop, StopReason::MaxIterations);
        assert_eq!(f.history.len(), 25);
        for r in &f.history {
            assert_eq!(r.planner_calls, r.iteration + 1);
        }
    }
}

#[test]
fn the_returned_policy_is_the_returned_weights_policy_whatever_the_stop() {
    // A planner budget can end L-BFGS in the middle of a line search, after
    // refused trials; the run must still return the iterate it names (the
    // best by gradient, or the last) with that iterate's own policy. An
    // Armijo constant near its bound of 1/2 refuses trials that the default
    // accepts, so that path is taken whatever the rounding of the plans.
    let c = &cases()[0];
    let mut stops = std::collections::BTreeSet::new();
    let strict = Lbfgs {
        armijo: 0.49,
        ..Lbfgs::default()
    };
    for budget in 1..40 {
        for o in [
            Optimizer::Fixed,
            Optimizer::Adam(Adam::default()),
            Optimizer::Lbfgs(Lbfgs::default()),
            Optimizer::Lbfgs(strict),
        ] {
            for returned in [Returned::Best, Returned::Last] {
                let config = LearnConfig {
                    optimizer: o,
                    max_iterations: 1000,
                    tolerance: 0.0,
                    max_planner_calls: Some(budget),
                    par: Par::Seq,
                    returned,
                    ..LearnConfig::new(c.h)
                };
                let f = MaxEntIrl::new(config)
                    .fit(c.mdp.transition(), c.mdp.features(), &c.demos)
                    .unwrap();
                assert_eq!(f.stop, StopReason::PlannerBudget, "{o:?}, budget {budget}");
                let last = f.history.last().unwrap();
                assert!(last.planner_calls <= budget);
                let best = (0..f.history.len())
                    .min_by(|&a, &b| {
                        f.history[a]
                            .gradient_max
                            .total_cmp(&f.history[b].gradient_max)
                    })
                    .unwrap();
                assert_eq!(f.best_iteration, best);
                let want = match returned {
                    Returned::Best => best,
                    Returned::Last => f.history.len() - 1,
                };
                assert_eq!(f.returned_iteration, want);
                assert_eq!(f.weights, f.history[want].weights);
                assert_eq!(
                    f.policy.probs(),
                    plan(c, &f.weights).probs(),
                    "{o:?}, budget {budget}, {returned:?}"
                );
                stops.insert((o.name(), f.history.len() < budget));
            }
        }
    }
    // L-BFGS stopped with fewer iterates than calls at some budget: the
    // refused-trial path was exercised.
    assert!(stops.contains(&("lbfgs", true)), "{stops:?}");
}

#[test]
fn dual_tolerance_stops_when_the_dual_stalls() {
    let c = &cases()[1];
    let config = LearnConfig {
        optimizer: Optimizer::Lbfgs(Lbfgs::default()),
        max_iterations: 1000,
        tolerance: 0.0,
        dual_tolerance: 1e-9,
        par: Par::Seq,
        ..LearnConfig::new(c.h)
    };
    let f = MaxEntIrl::new(config)
        .fit(c.mdp.transition(), c.mdp.features(), &c.demos)
        .unwrap();
    let StopReason::DualStalled { relative_change } = f.stop else {
        panic!("{:?}", f.stop);
    };
    let n = f.history.len();
    let (a, b) = (f.history[n - 2].dual, f.history[n - 1].dual);
    assert_eq!(relative_change, (a - b).abs() / a.abs());
    assert!(relative_change <= 1e-9);
    // Earlier iterates changed the dual by more.
    for p in f.history[..n - 1].windows(2) {
        assert!((p[0].dual - p[1].dual).abs() / p[0].dual.abs() > 1e-9);
    }
}

#[test]
fn bad_optimizer_settings_are_errors() {
    let c = &cases()[0];
    let run = |config: LearnConfig| {
        MaxEntIrl::new(config).fit(c.mdp.transition(), c.mdp.features(), &c.demos)
    };
    let bad = [
        (
            LearnConfig {
                max_planner_calls: Some(0),
                ..LearnConfig::new(c.h)
            },
            "max_planner_calls",
        ),
        (
            LearnConfig {
                dual_tolerance: f64::NAN,
                ..LearnConfig::new(c.h)
            },
            "dual_tolerance",
        ),
        (
            LearnConfig {
                optimizer: Optimizer::Adam(Adam {
                    step: -1.0,
                    ..Adam::default()
                }),
                ..LearnConfig::new(c.h)
            },
            "adam.step",
        ),
    ];
    for (config, name) in bad {
        match run(config) {
            Err(IrlError::InvalidConfig { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: {other:?}"),
        }
    }
}

#[test]
fn a_feature_count_too_large_for_memory_is_an_error_not_an_abort() {
    use mdp_core::{Features, Support};
    // Sparse features declaring 2^40 and 2^62 columns with one entry: the
    // map itself is small, the weights and expectations cannot be.
    let c = &cases()[0];
    for k in [1usize << 40, 1 << 62] {
        let n = c.mdp.n_states();
        let mut indptr = vec![0usize; n + 1];
        for p in indptr.iter_mut().skip(1) {
            *p = 1;
        }
        let phi = Features::sparse(Support::State, k, indptr, vec![0], vec![1.0]).unwrap();
        let e = irl_maxent::InitialWeights::Zeros
            .materialise(&phi)
            .unwrap_err();
        assert!(
            matches!(e, IrlError::Model(mdp_core::MdpError::TooLarge { .. })),
            "{k}: {e:?}"
        );
        let data = mdp_core::Dataset::new(
            vec![mdp_core::Trajectory::new(vec![0, 1], vec![0, 0])],
            n,
            c.mdp.n_actions(),
        )
        .unwrap();
        let e = data
            .feature_expectations(&phi, n, c.mdp.n_actions(), 1.0)
            .unwrap_err();
        assert!(
            matches!(e, mdp_core::MdpError::TooLarge { .. }),
            "{k}: {e:?}"
        );
    }
}

#[test]
fn an_observer_can_interrupt_a_run_between_iterations() {
    struct StopAfter(usize, usize);
    impl irl_maxent::Observer for StopAfter {
        fn observe(&mut self, _: &irl_maxent::IterationView<'_>) {
            self.0 += 1;
        }
        fn interrupted(&mut self) -> bool {
            self.0 >= self.1
        }
    }
    let c = &cases()[0];
    for o in [Optimizer::Fixed, Optimizer::Lbfgs(Lbfgs::default())] {
        let config = LearnConfig {
            optimizer: o,
            max_iterations: 100,
            tolerance: 0.0,
            par: Par::Seq,
            ..LearnConfig::new(c.h)
        };
        let mut obs = StopAfter(0, 3);
        let f = MaxEntIrl::new(config)
            .fit_with(
                c.mdp.transition(),
                c.mdp.features(),
                &c.demos,
                &[],
                &mut obs,
            )
            .unwrap();
        assert_eq!(f.stop, StopReason::Interrupted);
        assert_eq!(f.history.len(), 3);
        assert_eq!(f.policy.probs(), plan(c, &f.weights).probs());
    }
}
