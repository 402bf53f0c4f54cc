//! Several kinds of failure: one set is Algorithm 1 bit for bit (against
//! an independent loop written from the paper), kinds that cannot matter
//! change no bit, the algebra that ties per-kind IRLF to pooled IRLF, and
//! the per-kind dual's gradients against finite differences.

use feature_expect::{feature_expectations, value, ForwardPass};
use irl_maxent::{Demonstrations, Evaluator, InitialWeights, IterationRecord, LearnConfig};
use irlf::{
    closed_form_failure_weights, dual_and_gradients_kinds, failure_dual_term, FailureKind,
    Failures, Irlf, IrlfConfig, Lambda,
};
use mdp_core::{
    Dataset, Features, Mdp, Par, StartDistribution, Support, SyntheticMdp, TransitionBuilder,
};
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

/// One iteration of Algorithm 1: `(w^D, w^F, lambda, dual, gradient max-norm)`.
type Step = (Vec<f64>, Vec<f64>, f64, f64, f64);

/// Algorithm 1 with the fixed step, written from the paper with the
/// library's planner and forward pass: plan with `(w^D + w^F) . phi`, push
/// `P_D` and `P_F` in one pass, step `w^D` by eq. (36), solve `w^F` by eq.
/// (38) with the next `lambda`. Returns per iteration `(w^D, w^F, lambda,
/// dual, gradient max-norm)`.
fn algorithm_1(s: &Setup, f: &Demonstrations, c: &IrlfConfig) -> Vec<Step> {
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

fn assert_is_algorithm_1(history: &[IterationRecord], want: &[Step]) {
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
        let irlf = Irlf::new(c);
        let fit = irlf
            .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f[0])))
            .unwrap();
        assert_is_algorithm_1(&fit.history, &want);
        // The same set as the one kind of a per-kind fit.
        let kind = FailureKind::new("only", Failures::new(phi, &s.f[0]), lambda);
        let one = irlf.fit_kinds(t, phi, &s.d, &[kind]).unwrap();
        assert_is_algorithm_1(&one.history, &want);
        assert_eq!(one.policy, fit.policy);
        assert_eq!(
            one.weights_failure_kinds,
            vec![fit.weights_failure.clone().unwrap()]
        );
        for r in &one.history {
            let k = &r.failure_kinds[0];
            assert_eq!(Some(k.lambda), r.lambda);
            let norm = r
                .weights_failure
                .as_ref()
                .unwrap()
                .iter()
                .map(|w| w * w)
                .sum::<f64>();
            assert_eq!(k.weights_norm, norm.sqrt());
        }
    }
}

#[test]
fn a_kind_at_infinite_lambda_changes_no_bit() {
    // Its w^{F_k} is (mu_pi|F_k - mu~^{F_k}) / inf = +-0 at every iteration,
    // so the reward, the dual and every other kind's numbers are those of
    // the fit without it.
    let s = setup(2);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let irlf = Irlf::new(config(s.h, Lambda::Fixed(1.0)));
    let a = FailureKind::new("a", Failures::new(phi, &s.f[0]), Lambda::Fixed(1.0 / 0.9));
    let b = FailureKind::new(
        "b",
        Failures::new(phi, &s.f[1]),
        Lambda::Fixed(f64::INFINITY),
    );
    let alone = irlf.fit_kinds(t, phi, &s.d, &[a]).unwrap();
    let both = irlf.fit_kinds(t, phi, &s.d, &[a, b]).unwrap();
    assert_eq!(alone.history.len(), both.history.len());
    for (x, y) in alone.history.iter().zip(&both.history) {
        assert_eq!(bits(&x.weights), bits(&y.weights), "w^D at {}", x.iteration);
        assert_eq!(
            x.dual.to_bits(),
            y.dual.to_bits(),
            "dual at {}",
            x.iteration
        );
        assert_eq!(x.failure_kinds[0], y.failure_kinds[0]);
        assert_eq!(y.failure_kinds[1].lambda, f64::INFINITY);
        // The record lays the kinds' multipliers one after another: a's,
        // then b's zeros.
        let (wx, wy) = (
            x.weights_failure.as_ref().unwrap(),
            y.weights_failure.as_ref().unwrap(),
        );
        assert_eq!(bits(&wy[..wx.len()]), bits(wx));
        assert!(wy[wx.len()..].iter().all(|w| *w == 0.0) && wy.len() == 2 * wx.len());
        // One set's lambda is reported as the paper's; two are per kind only.
        assert!(y.lambda.is_none());
    }
    assert_eq!(alone.policy, both.policy);
}

/// `(mu~ of the mixture, the mixture's start)` of two kinds of equal weight.
fn pooled(a: &Demonstrations, b: &Demonstrations, phi: &Features) -> Demonstrations {
    let mu = a
        .mu_tilde()
        .iter()
        .zip(b.mu_tilde())
        .map(|(x, y)| 0.5 * (x + y))
        .collect();
    let probs = a
        .start()
        .probs()
        .iter()
        .zip(b.start().probs())
        .map(|(x, y)| 0.5 * (x + y));
    let start = StartDistribution::new(probs.collect(), a.start().n_states()).unwrap();
    Demonstrations::from_expectations(mu, start, phi).unwrap()
}

#[test]
fn kinds_of_equal_weight_at_twice_lambda_are_the_pooled_fit() {
    // Eq. (38) is linear in mu_pi|F_k and mu~^{F_k}, and the forward pass is
    // linear in its start distribution: with P_F and mu~F the two kinds'
    // mixture, sum_k (mu_pi|F_k - mu~^{F_k}) / (2 lambda) = (mu_pi|F - mu~F) /
    // lambda, so per-kind IRLF plans with pooled IRLF's reward and follows
    // its iterates, up to rounding; with an annealed schedule the same
    // holds kind by kind at twice every lambda.
    let s = setup(3);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let f = pooled(&s.f[0], &s.f[1], phi);
    for (lambda, twice) in [
        (Lambda::Fixed(1.0 / 0.9), Lambda::Fixed(2.0 / 0.9)),
        (
            Lambda::Annealed {
                initial: 5.0,
                decay: 0.9,
                min: 1.0 / 0.7,
            },
            Lambda::Annealed {
                initial: 10.0,
                decay: 0.9,
                min: 2.0 / 0.7,
            },
        ),
    ] {
        let irlf = Irlf::new(config(s.h, lambda));
        let pool = irlf
            .fit(t, phi, &s.d, Some(Failures::new(phi, &f)))
            .unwrap();
        let kinds = [
            FailureKind::new("a", Failures::new(phi, &s.f[0]), twice),
            FailureKind::new("b", Failures::new(phi, &s.f[1]), twice),
        ];
        let each = irlf.fit_kinds(t, phi, &s.d, &kinds).unwrap();
        for (p, e) in pool.history.iter().zip(&each.history) {
            let close = |a: f64, b: f64, what: &str| {
                assert!(
                    (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                    "{what} at {}: {a} vs {b}",
                    p.iteration
                );
            };
            for (a, b) in p.weights.iter().zip(&e.weights) {
                close(*a, *b, "w^D");
            }
            let (w_f, w_k) = (
                p.weights_failure.as_ref().unwrap(),
                e.weights_failure.as_ref().unwrap(),
            );
            for j in 0..w_f.len() {
                close(
                    w_f[j],
                    w_k[j] + w_k[w_f.len() + j],
                    "w^F against the kinds' sum",
                );
            }
            // The duals are different functions (one constraint per kind
            // against one for the mixture); only their iterates coincide.
        }
        assert_eq!(pool.history.len(), each.history.len());
    }
}

#[test]
fn per_kind_dual_gradients_equal_finite_differences() {
    // With every P_{F_k} = P_D the per-kind dual is exact: its gradients in
    // w^D and in each w^{F_k} (two kinds, one with its own feature map)
    // against central differences.
    let s = setup(4);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let start = s.d.start().clone();
    let phi_b = SyntheticMdp::small(30, 3, 4, 99)
        .build()
        .unwrap()
        .into_parts()
        .1;
    let maps = [phi, &phi_b];
    let demos: Vec<Demonstrations> = maps
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let mu = (0..m.n_features())
                .map(|j| 0.3 * j as f64 + 0.1 + k as f64)
                .collect();
            Demonstrations::from_expectations(mu, start.clone(), m).unwrap()
        })
        .collect();
    let kinds = [
        Failures::new(maps[0], &demos[0]),
        Failures::new(maps[1], &demos[1]),
    ];
    let lambdas = [1.7, 3.1];
    let w_d = vec![0.2, -0.4, 0.6, 0.1, -0.3];
    let w_f: Vec<Vec<f64>> = maps
        .iter()
        .enumerate()
        .map(|(k, m)| {
            (0..m.n_features())
                .map(|j| 0.25 - 0.15 * j as f64 + 0.1 * k as f64)
                .collect()
        })
        .collect();
    let mut ev = Evaluator::new(t, PlanSpec::time_indexed(s.h), Par::Seq, 4);
    let (_, g_d, g_f) =
        dual_and_gradients_kinds(&mut ev, phi, &s.d, &kinds, &w_d, &w_f, &lambdas).unwrap();
    let mut dual = |wd: &[f64], wf: &[Vec<f64>]| {
        dual_and_gradients_kinds(&mut ev, phi, &s.d, &kinds, wd, wf, &lambdas)
            .unwrap()
            .0
    };
    let eps = 1e-5;
    let scale = |g: &[f64]| g.iter().fold(1e-3f64, |m, x| m.max(x.abs()));
    for j in 0..w_d.len() {
        let (mut p, mut m) = (w_d.clone(), w_d.clone());
        p[j] += eps;
        m[j] -= eps;
        let fd = (dual(&p, &w_f) - dual(&m, &w_f)) / (2.0 * eps);
        assert!(
            (fd - g_d[j]).abs() < 1e-6 * scale(&g_d),
            "w^D_{j}: {fd} vs {}",
            g_d[j]
        );
    }
    for k in 0..2 {
        for j in 0..w_f[k].len() {
            let (mut p, mut m) = (w_f.clone(), w_f.clone());
            p[k][j] += eps;
            m[k][j] -= eps;
            let fd = (dual(&w_d, &p) - dual(&w_d, &m)) / (2.0 * eps);
            let an = g_f[k][j];
            assert!(
                (fd - an).abs() < 1e-6 * scale(&g_f[k]),
                "w^F_{k},{j}: {fd} vs {an}"
            );
        }
    }
}

#[test]
fn kind_names_must_be_unique_and_not_empty() {
    let s = setup(5);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let irlf = Irlf::new(config(s.h, Lambda::Fixed(1.0)));
    let kind = |name| FailureKind::new(name, Failures::new(phi, &s.f[0]), Lambda::Fixed(1.0));
    for kinds in [vec![kind("")], vec![kind("a"), kind("a")]] {
        match irlf.fit_kinds(t, phi, &s.d, &kinds) {
            Err(irl_maxent::IrlError::InvalidConfig { name, .. }) => {
                assert_eq!(name, "failure kind")
            }
            other => panic!("{:?}", other.map(|f| f.stop)),
        }
    }
    let bad = FailureKind::new("a", Failures::new(phi, &s.f[0]), Lambda::Fixed(-1.0));
    assert!(irlf.fit_kinds(t, phi, &s.d, &[bad]).is_err());
}

#[test]
fn opposite_failures_cancel_pooled_and_per_kind_alike() {
    // A row of three cells, x = -1, 0, +1 (the one feature); actions left,
    // stay, right, deterministic, clamped at the ends; h = 2, every run
    // from the middle. The successes stay in the middle (mu~D = 0); one
    // kind of failure steps left (mu~ = 0 + -1 = -1), the other right
    // (mu~ = +1), so the pooled failures' mean is the successes' (mu~F = 0).
    //
    // From w = 0 the policy is uniform and mu_pi = 0 + (-1 + 0 + 1)/3 = 0
    // from the middle, so the successes' gradient is 0 and w^D stays 0.
    // Pooled, eq. (38) gives w^F = (0 - 0) / lambda = 0: it learns nothing.
    // Per kind it gives w^{F_left} = (0 - (-1)) / lambda = 1/lambda (reward
    // for moving right, away from that kind) and w^{F_right} = -1/lambda,
    // but the planner's reward is their sum, x (1/lambda - 1/lambda) = 0:
    // with one feature map the kinds cancel exactly as the pooled set does,
    // and the per-kind policy is the pooled one, leaving the middle with
    // probability 2/3 at the second step for both.
    let mut b = TransitionBuilder::new(3, 3);
    for s in 0..3usize {
        b.add(s, 0, s.saturating_sub(1), 1.0).unwrap();
        b.add(s, 1, s, 1.0).unwrap();
        b.add(s, 2, (s + 1).min(2), 1.0).unwrap();
    }
    let t = b.build().unwrap();
    let phi = Features::dense(Support::State, 3, 1, vec![-1.0, 0.0, 1.0]).unwrap();
    let demos = |runs: &[Vec<(usize, usize)>]| {
        let data = Dataset::from_state_actions(runs, &t).unwrap();
        Demonstrations::from_dataset(data, &phi, &t, 1.0).unwrap()
    };
    let (left, right) = (vec![(1, 0), (0, 1)], vec![(1, 2), (2, 1)]);
    let d = demos(&[vec![(1, 1), (1, 1)]]);
    let (f_left, f_right) = (
        demos(std::slice::from_ref(&left)),
        demos(std::slice::from_ref(&right)),
    );
    let f_pooled = demos(&[left, right]);
    assert_eq!(
        (d.mu_tilde(), f_pooled.mu_tilde()),
        (&[0.0][..], &[0.0][..])
    );
    assert_eq!(
        (f_left.mu_tilde(), f_right.mu_tilde()),
        (&[-1.0][..], &[1.0][..])
    );

    let lambda = 1.0 / 0.9;
    let irlf = Irlf::new(IrlfConfig {
        learn: LearnConfig {
            max_iterations: 6,
            tolerance: 0.0,
            ..LearnConfig::new(2)
        },
        lambda: Lambda::Fixed(lambda),
    });
    let pooled = irlf
        .fit(&t, &phi, &d, Some(Failures::new(&phi, &f_pooled)))
        .unwrap();
    let kinds = [
        FailureKind::new("left", Failures::new(&phi, &f_left), Lambda::Fixed(lambda)),
        FailureKind::new(
            "right",
            Failures::new(&phi, &f_right),
            Lambda::Fixed(lambda),
        ),
    ];
    let per_kind = irlf.fit_kinds(&t, &phi, &d, &kinds).unwrap();
    for (p, k) in pooled.history.iter().zip(&per_kind.history) {
        assert_eq!((&p.weights, &k.weights), (&vec![0.0], &vec![0.0]));
        assert_eq!(
            p.weights_failure,
            Some(vec![0.0]),
            "pooled w^F at {}",
            p.iteration
        );
        // The kinds' multipliers one after another: left's, then right's.
        let w = k.weights_failure.as_ref().unwrap();
        let (wl, wr) = (&w[..1], &w[1..]);
        if k.iteration == 0 {
            assert_eq!((wl, wr), (&[0.0][..], &[0.0][..]));
        } else {
            assert_eq!(
                (wl[0], wr[0]),
                (1.0 / lambda, -1.0 / lambda),
                "at {}",
                k.iteration
            );
        }
        // What per-kind IRLF does show: each kind is 1 away from the policy.
        assert_eq!(
            (k.failure_kinds[0].mismatch, k.failure_kinds[1].mismatch),
            (1.0, 1.0)
        );
        assert_eq!(p.failure_kinds[0].mismatch, 0.0);
    }
    assert_eq!(pooled.policy, per_kind.policy);
    let leave = |pi: &soft_planner::Policy| 1.0 - pi.prob(0, 1, 1);
    assert!((leave(&per_kind.policy) - 2.0 / 3.0).abs() < 1e-15);
}
