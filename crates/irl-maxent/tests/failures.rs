//! A fit that cannot succeed says so: demonstrations out of the model's
//! reach stop `Unbounded` naming the feature, a too-large step stops
//! `Diverged`, a feasible but slow fit is not flagged, the L2 penalty's
//! optimum satisfies `mu_pi - mu~ = -l2 w`, and trajectories are checked
//! against the model.

use feature_expect::{feature_expectations, ForwardPass};
use irl_maxent::{
    Demonstrations, DivergenceTest, FitFailure, IrlError, LearnConfig, MaxEntIrl, OnFailure,
    Optimizer, StopReason,
};
use mdp_core::{
    Dataset, Features, MdpError, Par, StartDistribution, Support, SyntheticMdp, Trajectory,
    Transition, TransitionBuilder,
};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

const H: usize = 5;

/// Five states on a ring and a sixth, the "slip" state 5: from each ring
/// state, action 0 stays and action 1 moves one step on, each with
/// probability 0.9, and both slip into state 5 with probability 0.1; from
/// state 5 either action returns to 0. One-hot state features.
fn slippery_ring() -> (Transition, Features) {
    let mut b = TransitionBuilder::new(6, 2);
    for s in 0..5 {
        b.add(s, 0, s, 0.9).unwrap();
        b.add(s, 0, 5, 0.1).unwrap();
        b.add(s, 1, (s + 1) % 5, 0.9).unwrap();
        b.add(s, 1, 5, 0.1).unwrap();
    }
    b.add(5, 0, 0, 1.0).unwrap();
    b.add(5, 1, 0, 1.0).unwrap();
    let mut values = vec![0.0; 36];
    for s in 0..6 {
        values[s * 6 + s] = 1.0;
    }
    let phi = Features::dense(Support::State, 6, 6, values).unwrap();
    (b.build().unwrap(), phi)
}

/// Ten trajectories that never slip: every step has probability 0.9 in the
/// model, but no policy avoids state 5, so `mu~_5 = 0` is out of reach.
fn never_slipping() -> Dataset {
    let mut trajs = Vec::new();
    for start in 0..5u32 {
        // Move on every step, or stay every step.
        trajs.push(Trajectory::new(
            (0..H as u32).map(|t| (start + t) % 5).collect(),
            vec![1; H],
        ));
        trajs.push(Trajectory::new(vec![start; H], vec![0; H]));
    }
    Dataset::new(trajs, 6, 2).unwrap()
}

fn config(optimizer: Optimizer, learning_rate: f64, iterations: usize) -> LearnConfig {
    LearnConfig {
        optimizer,
        learning_rate,
        max_iterations: iterations,
        tolerance: 0.0,
        par: Par::Seq,
        ..LearnConfig::new(H)
    }
}

fn lbfgs() -> Optimizer {
    Optimizer::Lbfgs(Default::default())
}

fn plan(t: &Transition, phi: &Features, w: &[f64]) -> Policy {
    SoftPlanner::new(PlanSpec::time_indexed(H), Par::Seq)
        .plan(t, &phi.reward(w))
        .unwrap()
}

fn expectations(
    t: &Transition,
    phi: &Features,
    pi: &Policy,
    start: &StartDistribution,
) -> Vec<f64> {
    let occ = ForwardPass::new(Par::Seq)
        .occupancy(t, pi, &[start], 1.0)
        .unwrap();
    feature_expectations(&occ, phi, Par::Seq).unwrap().remove(0)
}

fn unbounded(fit: &irl_maxent::Fit) -> &irl_maxent::Unbounded {
    match &fit.failure {
        Some(FitFailure::Unbounded(u)) => u,
        other => panic!("expected an unbounded dual, got {other:?} ({})", fit.stop),
    }
}

#[test]
fn demonstrations_that_never_visit_a_reachable_state_stop_unbounded_naming_it() {
    let (t, phi) = slippery_ring();
    let demos = Demonstrations::from_dataset(never_slipping(), &phi, &t, 1.0).unwrap();
    assert_eq!(demos.mu_tilde()[5], 0.0);
    for (optimizer, step, budget) in [(lbfgs(), 0.1, 200), (Optimizer::Fixed, 0.1, 2000)] {
        let fit = MaxEntIrl::new(config(optimizer, step, budget))
            .fit(&t, &phi, &demos)
            .unwrap();
        let u = unbounded(&fit);
        assert_eq!(
            fit.stop,
            StopReason::Unbounded {
                iteration: u.iteration
            }
        );
        assert!(fit.stop.is_failure());
        assert_eq!(
            fit.history.len(),
            u.iteration + 1,
            "it stops where it was shown"
        );
        // The proof checks: the MCE dual at the certificate is negative,
        // recomputed here from a separate plan.
        let pi = plan(&t, &phi, &u.certificate);
        let g = pi.expected_start_value(demos.start().probs())
            - feature_expect::value(&u.certificate, demos.mu_tilde());
        assert!(g < 0.0, "{optimizer:?}: g = {g}");
        assert!((g - u.certificate_dual).abs() <= 1e-9 * (1.0 + g.abs()));
        // The unvisited state's feature carries the direction, its weight
        // running to minus infinity.
        let first = u.features[0];
        assert_eq!(first.feature, 5, "{optimizer:?}: {:?}", u.features);
        assert!(first.direction < 0.0);
        assert_eq!(first.mu_tilde, 0.0);
        assert!(first.mu_pi > 0.0);
        let message = fit.failure.as_ref().unwrap().to_string();
        assert!(
            message.contains("feature 5 (weight to minus infinity"),
            "{message}"
        );
        assert!(message.contains("l2"), "{message}");
    }
}

#[test]
fn going_on_after_an_unbounded_dual_still_names_it() {
    let (t, phi) = slippery_ring();
    let demos = Demonstrations::from_dataset(never_slipping(), &phi, &t, 1.0).unwrap();
    let mut c = config(Optimizer::Fixed, 0.1, 2000);
    c.on_failure = OnFailure::Continue;
    let fit = MaxEntIrl::new(c).fit(&t, &phi, &demos).unwrap();
    let u = unbounded(&fit);
    assert_eq!(fit.history.len(), 2000);
    assert!(u.iteration < 1999);
    assert_eq!(
        fit.stop,
        StopReason::Unbounded {
            iteration: u.iteration
        }
    );
}

#[test]
fn with_l2_the_same_demonstrations_converge_where_mu_pi_minus_mu_tilde_is_minus_l2_w() {
    let (t, phi) = slippery_ring();
    let demos = Demonstrations::from_dataset(never_slipping(), &phi, &t, 1.0).unwrap();
    for l2 in [0.01, 0.1, 1.0] {
        let mut c = config(lbfgs(), 0.1, 500);
        c.l2 = l2;
        c.tolerance = 1e-10;
        let fit = MaxEntIrl::new(c).fit(&t, &phi, &demos).unwrap();
        assert!(
            matches!(fit.stop, StopReason::Converged { .. }),
            "l2 {l2}: {}",
            fit.stop
        );
        assert!(fit.failure.is_none());
        // Recomputed from the returned weights by a separate plan and pass.
        let pi = plan(&t, &phi, &fit.weights);
        let mu = expectations(&t, &phi, &pi, demos.start());
        for k in 0..6 {
            let residual = mu[k] - demos.mu_tilde()[k] + l2 * fit.weights[k];
            assert!(residual.abs() < 1e-8, "l2 {l2}, feature {k}: {residual:e}");
        }
        // The unvisited state's weight is finite and negative.
        assert!(fit.weights[5] < 0.0 && fit.weights[5].is_finite());
    }
}

#[test]
fn a_feasible_but_slow_fit_is_probed_and_not_flagged() {
    let (t, phi) = slippery_ring();
    let start = StartDistribution::uniform(6);
    // Exact expectations of a soft expert, and of a sharper one whose
    // weights are eight times larger (a longer way to go at a small step).
    // Both are feasible, so g(w) >= 0 everywhere and no probe can prove
    // otherwise.
    for w_star in [
        vec![1.0, -0.5, 0.3, 0.0, 0.7, -1.0],
        vec![8.0, -8.0, 4.0, 0.0, 6.0, -8.0],
    ] {
        let expert = plan(&t, &phi, &w_star);
        let mu = expectations(&t, &phi, &expert, &start);
        let demos = Demonstrations::from_expectations(mu, start.clone(), &phi).unwrap();
        for (optimizer, step) in [(Optimizer::Fixed, 0.002), (lbfgs(), 0.1)] {
            let fit = MaxEntIrl::new(config(optimizer, step, 400))
                .fit(&t, &phi, &demos)
                .unwrap();
            assert!(fit.failure.is_none(), "{w_star:?}: {:?}", fit.failure);
            assert!(!fit.stop.is_failure());
            assert!(fit.history.iter().all(|r| r.dual >= 0.0));
            if optimizer == Optimizer::Fixed {
                // The trigger fired (a slow, steady fall looks like an
                // unbounded one) and the probes proved nothing.
                assert_eq!(fit.stop, StopReason::MaxIterations);
                let probes = fit.planner_calls - fit.history.len();
                assert!(probes >= 1, "{w_star:?}: no probe was made");
                assert!(probes <= 6, "{probes} probes in 400 iterates");
            }
        }
    }
}

/// A random model whose features are ten times the unit scale: the dual's
/// curvature grows with their square, and the default step of 0.1 is far
/// too large.
fn unnormalised() -> (mdp_core::Mdp, Features, Demonstrations) {
    let mdp = SyntheticMdp {
        dense_features: true,
        ..SyntheticMdp::small(40, 3, 6, 11)
    }
    .build()
    .unwrap();
    let rows = mdp.features().rows();
    let mut values = Vec::with_capacity(rows * 6);
    for r in 0..rows {
        let mut row = [0.0; 6];
        mdp.features().for_each_in_row(r, |k, x| row[k] = x);
        for (k, x) in row.iter().enumerate() {
            values.push(10.0 * x + (r * 7 + k * 3) as f64 % 5.0);
        }
    }
    let phi = Features::dense(Support::State, rows, 6, values).unwrap();
    let start = StartDistribution::uniform(40);
    let expert = SoftPlanner::new(PlanSpec::time_indexed(H), Par::Seq)
        .plan(
            mdp.transition(),
            &phi.reward(&[0.1, -0.1, 0.05, 0.0, 0.02, -0.05]),
        )
        .unwrap();
    let mu = expectations(mdp.transition(), &phi, &expert, &start);
    let demos = Demonstrations::from_expectations(mu, start, &phi).unwrap();
    (mdp, phi, demos)
}

#[test]
fn unnormalised_features_under_a_too_large_fixed_step_stop_diverged() {
    let (mdp, phi, demos) = unnormalised();
    let t = mdp.transition();
    let fit = MaxEntIrl::new(config(Optimizer::Fixed, 0.1, 20_000))
        .fit(t, &phi, &demos)
        .unwrap();
    let Some(FitFailure::Diverged(d)) = &fit.failure else {
        panic!(
            "expected a divergence, got {:?} ({})",
            fit.failure, fit.stop
        );
    };
    assert_eq!(
        fit.stop,
        StopReason::Diverged {
            iteration: d.iteration
        }
    );
    // Left to run, it never gets below its initial mismatch: a real
    // divergence, not a slow start.
    let mut c = config(Optimizer::Fixed, 0.1, 3000);
    c.on_failure = OnFailure::Continue;
    let cont = MaxEntIrl::new(c).fit(t, &phi, &demos).unwrap();
    assert_eq!(cont.history.len(), 3000);
    assert_eq!(cont.best_iteration, 0);
    assert!(matches!(cont.stop, StopReason::Diverged { .. }));
    assert!(fit.history.len() <= 100, "{} iterates", fit.history.len());
    match d.test {
        DivergenceTest::DualRose => assert!(d.dual > d.lowest_dual),
        DivergenceTest::GradientGrew | DivergenceTest::NoProgress => {
            assert!(d.gradient_norm > d.initial_gradient_norm)
        }
    }
    let message = fit.failure.as_ref().unwrap().to_string();
    assert!(message.contains("smaller step"), "{message}");
    // The best iterate is returned, with its policy.
    let best = &fit.history[fit.best_iteration];
    assert_eq!(fit.returned_iteration, fit.best_iteration);
    assert!(fit
        .history
        .iter()
        .all(|r| r.gradient_max >= best.gradient_max));
    assert_eq!(fit.weights, best.weights);
    assert_eq!(fit.policy.probs(), plan(t, &phi, &fit.weights).probs());
    // The remedies work: a step below 2 / L, or L-BFGS.
    for (optimizer, step) in [(Optimizer::Fixed, 1e-4), (lbfgs(), 0.1)] {
        let fit = MaxEntIrl::new(config(optimizer, step, 300))
            .fit(t, &phi, &demos)
            .unwrap();
        assert!(fit.failure.is_none(), "{optimizer:?}: {:?}", fit.failure);
        assert!(fit
            .history
            .windows(2)
            .all(|p| p[1].dual <= p[0].dual + 1e-9));
    }
}

#[test]
fn a_trajectory_through_a_transition_of_probability_zero_is_refused_naming_the_step() {
    let (t, phi) = slippery_ring();
    // Off by one at step 2: action 1 from state 2 reaches 3 or 5, not 4.
    let data = Dataset::new(
        vec![
            Trajectory::new(vec![0, 1, 2, 3, 4], vec![1; 5]),
            Trajectory::new(vec![1, 2, 4, 0, 1], vec![1; 5]),
        ],
        6,
        2,
    )
    .unwrap();
    let e = Demonstrations::from_dataset(data.clone(), &phi, &t, 1.0).unwrap_err();
    match e {
        IrlError::Model(MdpError::ImpossibleStep {
            trajectory,
            step,
            state,
            action,
            successor,
        }) => assert_eq!(
            (trajectory, step, state, action, successor),
            (1, 1, 2, 1, 4)
        ),
        other => panic!("{other:?}"),
    }
    let message = Demonstrations::from_dataset(data.clone(), &phi, &t, 1.0)
        .unwrap_err()
        .to_string();
    assert!(
        message
            .contains("trajectory 1, step 1: state 2 under action 1 cannot reach the next state 4"),
        "{message}"
    );
    // The opt-out builds them.
    let d = Demonstrations::from_dataset_unchecked(data, &phi, 6, 2, 1.0).unwrap();
    assert_eq!(d.dataset().unwrap().len(), 2);
}
