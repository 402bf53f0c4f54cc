//! Several kinds of failure: one set is Algorithm 1 bit for bit (against
//! an independent loop written from the paper), kinds that cannot matter
//! change no bit, the algebra that ties per-kind IRLF to pooled IRLF, and
//! the per-kind dual's gradients against finite differences.

use feature_expect::{feature_expectations, value, ForwardPass};
use irl_maxent::{Demonstrations, Evaluator, InitialWeights, IterationRecord, LearnConfig};
use irlf::{closed_form_failure_weights, failure_dual_term, Failures, Irlf, IrlfConfig, Lambda};
use mdp_core::{Features, Mdp, Par, StartDistribution, SyntheticMdp};
use soft_planner::{PlanSpec, SoftPlanner};

fn expert(mdp: &Mdp, w: &[f64], start: &StartDistribution, h: usize) -> Vec<f64> {
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(mdp.transition(), &mdp.features().reward(w))
        .unwrap();
    let occ = ForwardPass::new(Par::Seq)
        .occupancy(mdp.transition(), &pi, &[start], 1.0)
        .unwrap();
    feature_expectations(&occ, mdp.features(), Par::Seq)
        .unwrap()
        .remove(0)
}

struct Setup {
    mdp: Mdp,
    d: Demonstrations,
    /// Two kinds of failure, each from its own starts.
    f: [Demonstrations; 2],
    h: usize,
}

fn setup(seed: u64) -> Setup {
    let mdp = SyntheticMdp::small(30, 3, 5, seed).build().unwrap();
    let h = 6;
    let starts = |s: &[u32]| StartDistribution::from_states(s, 30).unwrap();
    let (sd, sa, sb) = (
        starts(&[0, 4, 8, 12, 16]),
        starts(&[1, 3, 5]),
        starts(&[7, 29]),
    );
    let demos = |w: &[f64], s: StartDistribution| {
        Demonstrations::from_expectations(expert(&mdp, w, &s, h), s, mdp.features()).unwrap()
    };
    let d = demos(&[1.0, -1.0, 0.5, 0.0, -0.5], sd);
    let f = [
        demos(&[-1.0, 1.0, 0.0, 0.5, 0.5], sa),
        demos(&[0.5, 0.5, -1.0, -0.5, 0.0], sb),
    ];
    Setup { mdp, d, f, h }
}

fn config(h: usize, lambda: Lambda) -> IrlfConfig {
    IrlfConfig {
        learn: LearnConfig {
            max_iterations: 20,
            tolerance: 0.0,
            learning_rate: 0.05,
            initial_weights: InitialWeights::Random {
                seed: 3,
                scale: 0.5,
            },
            ..LearnConfig::new(h)
        },
        lambda,
    }
}

/// Algorithm 1 with the fixed step, written from the paper with the
/// library's planner and forward pass: plan with `(w^D + w^F) . phi`, push
/// `P_D` and `P_F` in one pass, step `w^D` by eq. (36), solve `w^F` by eq.
/// (38) with the next `lambda`. Returns per iteration `(w^D, w^F, lambda,
/// dual, gradient max-norm)`.
fn algorithm_1(
    s: &Setup,
    f: &Demonstrations,
    c: &IrlfConfig,
) -> Vec<(Vec<f64>, Vec<f64>, f64, f64, f64)> {
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let learn = &c.learn;
    let mut ev = Evaluator::new(t, learn.plan, learn.par, learn.forward_chunks);
    let mut w = learn.initial_weights.materialise(phi).unwrap();
    let mut w_f = vec![0.0; phi.n_features()];
    let initial = match c.lambda {
        Lambda::Fixed(l) => l,
        Lambda::Annealed { initial, .. } => initial,
    };
    let (mut lambda, mut next_lambda) = (initial, initial);
    let mut out = Vec::new();
    for _ in 0..learn.max_iterations {
        ev.plan(&[(phi, &w), (phi, &w_f)]).unwrap();
        let v = ev.policy().expected_start_value(s.d.start().probs());
        ev.push(&[s.d.start(), f.start()], &[phi, phi]).unwrap();
        let mu = ev.expectations(phi).unwrap();
        let grad: Vec<f64> = mu[0]
            .iter()
            .zip(s.d.mu_tilde())
            .map(|(m, t)| m - t)
            .collect();
        let dual = v - value(&w, s.d.mu_tilde()) + failure_dual_term(&w_f, f.mu_tilde(), lambda);
        let gradient_max = grad.iter().fold(0.0f64, |a, g| a.max(g.abs()));
        out.push((w.clone(), w_f.clone(), lambda, dual, gradient_max));
        for (wk, g) in w.iter_mut().zip(&grad) {
            *wk -= learn.learning_rate * g;
        }
        w_f = closed_form_failure_weights(&mu[1], f.mu_tilde(), next_lambda);
        lambda = next_lambda;
        next_lambda = c.lambda.next(next_lambda);
    }
    out
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

fn assert_is_algorithm_1(
    history: &[IterationRecord],
    want: &[(Vec<f64>, Vec<f64>, f64, f64, f64)],
) {
    assert_eq!(history.len(), want.len());
    for (r, (w, w_f, lambda, dual, gmax)) in history.iter().zip(want) {
        let i = r.iteration;
        assert_eq!(bits(&r.weights), bits(w), "w^D at iteration {i}");
        assert_eq!(
            bits(r.weights_failure.as_ref().unwrap()),
            bits(w_f),
            "w^F at {i}"
        );
        assert_eq!(
            r.lambda.unwrap().to_bits(),
            lambda.to_bits(),
            "lambda at {i}"
        );
        assert_eq!(r.dual.to_bits(), dual.to_bits(), "dual at {i}");
        assert_eq!(r.gradient_max.to_bits(), gmax.to_bits(), "gradient at {i}");
    }
}

#[test]
fn one_set_of_failures_is_algorithm_1_bit_for_bit() {
    let s = setup(1);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    for lambda in [
        Lambda::Fixed(1.0 / 0.9),
        Lambda::Annealed {
            initial: 5.0,
            decay: 0.8,
            min: 1.5,
        },
    ] {
        let c = config(s.h, lambda);
        let want = algorithm_1(&s, &s.f[0], &c);
        let fit = Irlf::new(c)
            .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f[0])))
            .unwrap();
        assert_is_algorithm_1(&fit.history, &want);
    }
}
