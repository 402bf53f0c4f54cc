//! Integration tests of irlf: reduction to MCE IRL, the gradients of the
//! dual (eqs. 36-37) against finite differences, eq. (38) in the loop, the
//! lambda schedule, separate failure features and errors.

use feature_expect::{feature_expectations, ForwardPass};
use irl_maxent::{
    Demonstrations, Evaluator, InitialWeights, IrlError, IterationView, LearnConfig, MaxEntIrl,
};
use irlf::{
    closed_form_failure_weights, dual_and_gradients, failure_gradient, Failures, Irlf, IrlfConfig,
    Lambda,
};
use mdp_core::{Features, Mdp, Par, StartDistribution, Support, SyntheticMdp};
use soft_planner::{PlanSpec, SoftPlanner};

fn expert(mdp: &Mdp, phi: &Features, w: &[f64], start: &StartDistribution, h: usize) -> Vec<f64> {
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(mdp.transition(), &mdp.features().reward(w))
        .unwrap();
    let occ = ForwardPass::new(Par::Seq)
        .occupancy(mdp.transition(), &pi, &[start], 1.0)
        .unwrap();
    feature_expectations(&occ, phi, Par::Seq).unwrap().remove(0)
}

struct Setup {
    mdp: Mdp,
    d: Demonstrations,
    f: Demonstrations,
    h: usize,
}

fn setup(seed: u64) -> Setup {
    let mdp = SyntheticMdp::small(30, 3, 5, seed).build().unwrap();
    let h = 6;
    let sd = StartDistribution::from_states(&[0, 4, 8, 12, 16], 30).unwrap();
    let sf = StartDistribution::from_states(&[1, 3, 5, 7, 29], 30).unwrap();
    let phi = mdp.features();
    let d = Demonstrations::from_expectations(
        expert(&mdp, phi, &[1.0, -1.0, 0.5, 0.0, -0.5], &sd, h),
        sd,
        phi,
    )
    .unwrap();
    let f = Demonstrations::from_expectations(
        expert(&mdp, phi, &[-1.0, 1.0, 0.0, 0.5, 0.5], &sf, h),
        sf,
        phi,
    )
    .unwrap();
    Setup { mdp, d, f, h }
}

fn config(h: usize, lambda: Lambda) -> IrlfConfig {
    IrlfConfig {
        learn: LearnConfig {
            max_iterations: 25,
            tolerance: 0.0,
            initial_weights: InitialWeights::Random {
                seed: 3,
                scale: 0.5,
            },
            ..LearnConfig::new(h)
        },
        lambda,
    }
}

#[test]
fn without_failures_or_with_infinite_lambda_it_is_mce_irl_exactly() {
    let s = setup(1);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let c = config(s.h, Lambda::Fixed(f64::INFINITY));
    let mce = MaxEntIrl::new(c.learn.clone()).fit(t, phi, &s.d).unwrap();
    let empty = Irlf::new(c.clone()).fit(t, phi, &s.d, None).unwrap();
    let inf = Irlf::new(c.clone())
        .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f)))
        .unwrap();
    let annealed_inf = Irlf::new(IrlfConfig {
        lambda: Lambda::Annealed {
            initial: f64::INFINITY,
            decay: 0.5,
            min: f64::MAX,
        },
        ..c
    })
    .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f)))
    .unwrap();
    assert_eq!(mce.history, empty.history);
    for run in [&inf, &annealed_inf] {
        assert_eq!(run.history.len(), mce.history.len());
        for (a, b) in run.history.iter().zip(&mce.history) {
            assert_eq!(a.weights, b.weights, "iteration {}", a.iteration);
            assert_eq!(a.feature_mismatch, b.feature_mismatch);
            assert_eq!(a.dual, b.dual);
            assert!(a
                .weights_failure
                .as_ref()
                .unwrap()
                .iter()
                .all(|x| *x == 0.0));
        }
    }
    assert_eq!(inf.policy, mce.policy);
}

#[test]
fn with_adam_on_w_d_and_no_failures_it_is_mce_irl_with_adam_exactly() {
    let s = setup(2);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let mut c = config(s.h, Lambda::Fixed(f64::INFINITY));
    c.learn.optimizer = irl_maxent::Optimizer::Adam(irl_maxent::Adam {
        step: 0.05,
        ..Default::default()
    });
    let mce = MaxEntIrl::new(c.learn.clone()).fit(t, phi, &s.d).unwrap();
    let empty = Irlf::new(c.clone()).fit(t, phi, &s.d, None).unwrap();
    let inf = Irlf::new(c.clone())
        .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f)))
        .unwrap();
    assert_eq!(mce.history, empty.history);
    assert_eq!(inf.history.len(), mce.history.len());
    for (a, b) in inf.history.iter().zip(&mce.history) {
        assert_eq!(a.weights, b.weights, "iteration {}", a.iteration);
        assert_eq!(a.dual, b.dual);
    }
    assert_eq!(inf.policy, mce.policy);
    // Adam moved w^D differently from the fixed step.
    let fixed = MaxEntIrl::new(config(s.h, Lambda::Fixed(1.0)).learn)
        .fit(t, phi, &s.d)
        .unwrap();
    assert_ne!(fixed.weights, mce.weights);
    // With finite lambda, w^F is still eq. (38) of the previous policy.
    c.lambda = Lambda::Fixed(2.0);
    let mut mu_f = Vec::new();
    let mut obs = |v: &IterationView<'_>| mu_f.push(v.mu_pi_failure.unwrap().to_vec());
    let fit = Irlf::new(c)
        .fit_with(t, phi, &s.d, Some(Failures::new(phi, &s.f)), &[], &mut obs)
        .unwrap();
    for (i, r) in fit.history.iter().enumerate().skip(1) {
        let want = closed_form_failure_weights(&mu_f[i - 1], s.f.mu_tilde(), 2.0);
        assert_eq!(r.weights_failure.as_ref().unwrap(), &want);
    }
}

#[test]
fn lbfgs_with_failures_is_refused_and_without_them_runs() {
    let s = setup(2);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let mut c = config(s.h, Lambda::Fixed(1.0));
    c.learn.optimizer = irl_maxent::Optimizer::Lbfgs(Default::default());
    match Irlf::new(c.clone()).fit(t, phi, &s.d, Some(Failures::new(phi, &s.f))) {
        Err(IrlError::InvalidConfig { name, .. }) => assert_eq!(name, "optimizer"),
        other => panic!("{other:?}"),
    }
    let fit = Irlf::new(c).fit(t, phi, &s.d, None).unwrap();
    assert!(fit.history.len() > 1);
}

#[test]
fn dual_gradients_equal_finite_differences_when_starts_agree() {
    // With P_D = P_F the dual L*(w^D, w^F) is exact; check eq. (36) and (37)
    // by central differences, with phi^F = phi^D and with a different phi^F.
    let s = setup(2);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let start = s.d.start().clone();
    let phi_f_other = SyntheticMdp::small(30, 3, 4, 99)
        .build()
        .unwrap()
        .into_parts()
        .1;
    for phi_f in [phi, &phi_f_other] {
        let k_f = phi_f.n_features();
        let mu_f: Vec<f64> = (0..k_f).map(|k| 0.3 * k as f64 + 0.1).collect();
        let f = Demonstrations::from_expectations(mu_f, start.clone(), phi_f).unwrap();
        let fails = Failures::new(phi_f, &f);
        let w_d = [0.2, -0.4, 0.6, 0.1, -0.3];
        let w_f: Vec<f64> = (0..k_f).map(|k| 0.25 - 0.15 * k as f64).collect();
        let lambda = 1.7;
        let mut ev = Evaluator::new(t, PlanSpec::time_indexed(s.h), Par::Seq, 4);
        let (_, g_d, g_f) =
            dual_and_gradients(&mut ev, phi, &s.d, fails, &w_d, &w_f, lambda).unwrap();
        let mut dual = |wd: &[f64], wf: &[f64]| {
            dual_and_gradients(&mut ev, phi, &s.d, fails, wd, wf, lambda)
                .unwrap()
                .0
        };
        let eps = 1e-5;
        let check = |fd: f64, an: f64, scale: f64, what: &str| {
            assert!((fd - an).abs() < 1e-6 * scale, "{what}: fd {fd} vs {an}");
        };
        let scale_d = g_d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let scale_f = g_f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for k in 0..w_d.len() {
            let (mut p, mut m) = (w_d.to_vec(), w_d.to_vec());
            p[k] += eps;
            m[k] -= eps;
            check(
                (dual(&p, &w_f) - dual(&m, &w_f)) / (2.0 * eps),
                g_d[k],
                scale_d,
                "w^D",
            );
        }
        for k in 0..k_f {
            let (mut p, mut m) = (w_f.clone(), w_f.clone());
            p[k] += eps;
            m[k] -= eps;
            check(
                (dual(&w_d, &p) - dual(&w_d, &m)) / (2.0 * eps),
                g_f[k],
                scale_f,
                "w^F",
            );
        }
    }
}

#[test]
fn each_w_f_is_eq_38_of_the_previous_policy_and_zeroes_eq_37() {
    let s = setup(3);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let schedule = Lambda::Annealed {
        initial: 5.0,
        decay: 0.9,
        min: 1.5,
    };
    let mut seen: Vec<(Vec<f64>, Option<Vec<f64>>, f64)> = Vec::new();
    let mut obs = |v: &IterationView<'_>| {
        seen.push((
            v.mu_pi_failure.unwrap().to_vec(),
            v.record.weights_failure.clone(),
            v.record.lambda.unwrap(),
        ));
    };
    Irlf::new(config(s.h, schedule))
        .fit_with(t, phi, &s.d, Some(Failures::new(phi, &s.f)), &[], &mut obs)
        .unwrap();
    assert!(
        seen[0].1.as_ref().unwrap().iter().all(|x| *x == 0.0),
        "w^F starts at 0"
    );
    for k in 1..seen.len() {
        let mu_prev = &seen[k - 1].0;
        // The recorded lambda is the one this iteration's w^F was solved with.
        let lambda = seen[k].2;
        let expect = closed_form_failure_weights(mu_prev, s.f.mu_tilde(), lambda);
        assert_eq!(seen[k].1.as_ref().unwrap(), &expect, "iteration {k}");
        // Eq. (37) at the policy eq. (38) was computed from is zero.
        let g = failure_gradient(mu_prev, s.f.mu_tilde(), &expect, lambda);
        assert!(g.iter().all(|x| x.abs() < 1e-12), "{g:?}");
    }
    // Lambda in phase with w^F: the initial 5 for the initial zero weights
    // and for the first solved ones, then 4.5, 4.05, ... never below the
    // floor, reaching it.
    let lambdas: Vec<f64> = seen.iter().map(|x| x.2).collect();
    assert_eq!(lambdas[0], 5.0);
    assert_eq!(lambdas[1], 5.0);
    assert!((lambdas[2] - 4.5).abs() < 1e-15);
    assert!(lambdas.iter().all(|l| *l >= 1.5));
    assert_eq!(*lambdas.last().unwrap(), 1.5);
    assert!(lambdas.windows(2).all(|w| w[1] <= w[0]));
}

#[test]
fn schedule_by_hand() {
    let a = Lambda::Annealed {
        initial: 2.0,
        decay: 0.5,
        min: 0.3,
    };
    assert_eq!(a.next(2.0), 1.0);
    assert_eq!(a.next(0.5), 0.3); // 0.25 would undershoot the floor
    assert_eq!(a.next(0.3), 0.3);
    assert_eq!(Lambda::Fixed(1.1).next(1.1), 1.1);
}

#[test]
fn failures_change_the_planned_reward_and_policy() {
    // Compared with MCE IRL from the same start, IRLF's w^F is planned with:
    // the reward differs, so its policy differs, and the loop runs.
    let s = setup(4);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let c = config(s.h, Lambda::Fixed(1.0 / 0.9));
    let mce = MaxEntIrl::new(c.learn.clone()).fit(t, phi, &s.d).unwrap();
    let irlf = Irlf::new(c)
        .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f)))
        .unwrap();
    assert_ne!(irlf.policy, mce.policy);
    assert_eq!(irlf.weights_failure.as_ref().unwrap().len(), 5);
    assert!(irlf
        .history
        .iter()
        .all(|r| r.dual.is_finite() && r.lambda == Some(1.0 / 0.9)));
}

#[test]
fn separate_failure_features_of_another_size() {
    let s = setup(5);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    // phi^F per state-action: one-hot of the action (3 features).
    let rows: Vec<f64> = (0..30 * 3)
        .flat_map(|r| (0..3).map(move |k| if r % 3 == k { 1.0 } else { 0.0 }))
        .collect();
    let phi_f = Features::dense(Support::StateAction, 90, 3, rows).unwrap();
    let f = Demonstrations::from_expectations(vec![4.0, 1.0, 1.0], s.f.start().clone(), &phi_f)
        .unwrap();
    let fit = Irlf::new(config(s.h, Lambda::Fixed(2.0)))
        .fit(t, phi, &s.d, Some(Failures::new(&phi_f, &f)))
        .unwrap();
    assert_eq!(fit.weights_failure.as_ref().unwrap().len(), 3);
    assert_eq!(fit.weights.len(), 5);
}

#[test]
fn bad_lambda_and_mismatched_failures_are_errors() {
    let s = setup(6);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let fails = Some(Failures::new(phi, &s.f));
    for (l, name) in [
        (Lambda::Fixed(0.0), "lambda"),
        (Lambda::Fixed(f64::NAN), "lambda"),
        (
            Lambda::Annealed {
                initial: -1.0,
                decay: 0.9,
                min: 1.0,
            },
            "lambda.initial",
        ),
        (
            Lambda::Annealed {
                initial: 5.0,
                decay: 1.5,
                min: 1.0,
            },
            "lambda.decay",
        ),
        (
            Lambda::Annealed {
                initial: 5.0,
                decay: 0.9,
                min: 0.0,
            },
            "lambda.min",
        ),
    ] {
        match Irlf::new(config(s.h, l))
            .fit(t, phi, &s.d, fails)
            .unwrap_err()
        {
            IrlError::InvalidConfig { name: n, .. } => assert_eq!(n, name),
            other => panic!("unexpected {other:?}"),
        }
    }
    let other = SyntheticMdp::small(30, 3, 2, 1)
        .build()
        .unwrap()
        .into_parts()
        .1;
    let e = Irlf::new(config(s.h, Lambda::Fixed(1.0)))
        .fit(t, phi, &s.d, Some(Failures::new(&other, &s.f)))
        .unwrap_err();
    assert!(matches!(
        e,
        IrlError::Model(mdp_core::MdpError::FeatureCount {
            expected: 2,
            found: 5,
            ..
        })
    ));
    let wrong_start =
        Demonstrations::from_expectations(vec![0.0; 5], StartDistribution::uniform(31), phi)
            .unwrap();
    let e = Irlf::new(config(s.h, Lambda::Fixed(1.0)))
        .fit(t, phi, &s.d, Some(Failures::new(phi, &wrong_start)))
        .unwrap_err();
    assert!(matches!(
        e,
        IrlError::Model(mdp_core::MdpError::Length {
            expected: 30,
            found: 31,
            ..
        })
    ));
}

#[test]
fn failed_trajectories_of_another_length_are_an_error() {
    let s = setup(7);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let data = mdp_core::Dataset::new(
        vec![mdp_core::Trajectory::new(vec![0, 1, 2], vec![0, 1, 2])],
        30,
        3,
    )
    .unwrap();
    let f = Demonstrations::from_dataset_unchecked(data, phi, 30, 3, 1.0).unwrap();
    let e = Irlf::new(config(s.h, Lambda::Fixed(1.0)))
        .fit(t, phi, &s.d, Some(Failures::new(phi, &f)))
        .unwrap_err();
    assert!(matches!(
        e,
        IrlError::HorizonMismatch {
            which: "failed",
            expected: 6,
            found: 3
        }
    ));
}

/// The whole pipeline on `dynamics`: a time-indexed plan for `w` and its
/// state-action occupancy from two starts, then 20 iterations of MCE IRL and
/// of annealed IRLF from demonstrations generated on the same model.
fn pipeline<D: mdp_core::Dynamics>(
    dynamics: &D,
    phi: &Features,
    par: Par,
) -> (soft_planner::Policy, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let s_n = dynamics.n_states();
    let h = 12;
    let k = phi.n_features();
    let w_d: Vec<f64> = (0..k).map(|i| ((i * 7 % 11) as f64 - 5.0) / 5.0).collect();
    let w_f: Vec<f64> = (0..k).map(|i| ((i * 5 % 13) as f64 - 6.0) / 6.0).collect();
    let sd = StartDistribution::from_states(&[0, 7, s_n as u32 / 3, s_n as u32 - 2], s_n).unwrap();
    let sf = StartDistribution::from_states(&[3, s_n as u32 / 2, s_n as u32 - 9], s_n).unwrap();
    let planner = SoftPlanner::new(PlanSpec::time_indexed(h), par);
    let mut fp = ForwardPass::new(par);
    let pi = planner.plan(dynamics, &phi.reward(&w_d)).unwrap();
    let occ = fp.occupancy(dynamics, &pi, &[&sd, &sf], 1.0).unwrap();
    let mu = feature_expectations(&occ, phi, par).unwrap();
    let pi_f = planner.plan(dynamics, &phi.reward(&w_f)).unwrap();
    let occ_f = fp.occupancy(dynamics, &pi_f, &[&sf], 1.0).unwrap();
    let mu_f = feature_expectations(&occ_f, phi, par).unwrap().remove(0);
    let d = Demonstrations::from_expectations(mu[0].clone(), sd, phi).unwrap();
    let f = Demonstrations::from_expectations(mu_f, sf, phi).unwrap();
    let learn = LearnConfig {
        max_iterations: 20,
        tolerance: 0.0,
        learning_rate: 0.1,
        par,
        ..LearnConfig::new(h)
    };
    let maxent = MaxEntIrl::new(learn.clone())
        .fit(dynamics, phi, &d)
        .unwrap();
    let irlf = Irlf::new(IrlfConfig {
        learn,
        lambda: Lambda::Annealed {
            initial: 5.0,
            decay: 0.9,
            min: 1.0 / 0.7,
        },
    })
    .fit(dynamics, phi, &d, Some(Failures::new(phi, &f)))
    .unwrap();
    let mut wf = irlf.weights.clone();
    wf.extend(irlf.weights_failure.unwrap());
    (pi, occ.as_slice().to_vec(), maxent.weights, wf, mu.concat())
}

#[test]
fn factored_model_learns_what_its_csr_learns() {
    let (f, phi) = mdp_core::SyntheticFactored::small(21).build().unwrap();
    let csr = f.to_csr().unwrap();
    let (pi_f, occ_f, w_f, irlf_f, mu_f) = pipeline(&f, &phi, Par::Rayon);
    let (pi_c, occ_c, w_c, irlf_c, mu_c) = pipeline(&csr, &phi, Par::Rayon);
    let close = |a: &[f64], b: &[f64], what: &str| {
        let worst = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(worst < 1e-10, "{what}: max difference {worst:e}");
        assert!(a.iter().any(|&x| x != 0.0), "{what} is all zero");
    };
    close(pi_f.probs(), pi_c.probs(), "policy");
    close(&occ_f, &occ_c, "occupancy");
    close(&mu_f, &mu_c, "feature expectations");
    close(&w_f, &w_c, "MCE IRL weights after 20 iterations");
    close(&irlf_f, &irlf_c, "IRLF w^D and w^F after 20 iterations");
    // Mass is conserved through the two-stage push: h per start.
    let occ_total: f64 = occ_f.iter().sum();
    assert!((occ_total - 2.0 * 12.0).abs() < 1e-9, "{occ_total}");
}

#[test]
fn factored_pipeline_same_bits_for_any_thread_count() {
    let (f, phi) = mdp_core::SyntheticFactored::small(22).build().unwrap();
    let seq = pipeline(&f, &phi, Par::Seq);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let par = pool.install(|| pipeline(&f, &phi, Par::Rayon));
        assert!(par.0 == seq.0, "policy differs on {threads} threads");
        assert_eq!(par.1, seq.1, "occupancy differs on {threads} threads");
        assert_eq!(par.2, seq.2);
        assert_eq!(par.3, seq.3);
    }
}

#[test]
fn lambda_reads_as_written_and_the_dual_term_is_finite_at_infinity() {
    assert_eq!(Lambda::Fixed(1.0 / 0.9).to_string(), "lambda 1/0.9");
    assert_eq!(
        Lambda::Annealed {
            initial: 5.0,
            decay: 0.96,
            min: 1.0 / 0.7
        }
        .to_string(),
        "lambda 5 x 0.96 per iteration, floor 1/0.7"
    );
    assert_eq!(Lambda::Fixed(2.5).to_string(), "lambda 2.5");
    // -w . mu - lambda/2 |w|^2, and 0 (not NaN) at lambda = inf, w = 0.
    assert_eq!(
        irlf::failure_dual_term(&[1.0, 2.0], &[3.0, -1.0], 2.0),
        -1.0 - 5.0
    );
    assert_eq!(
        irlf::failure_dual_term(&[0.0, 0.0], &[3.0, -1.0], f64::INFINITY),
        0.0
    );
}

#[test]
fn the_returned_iterate_is_the_best_among_those_of_the_final_lambda() {
    let s = setup(5);
    let (t, phi) = (s.mdp.transition(), s.mdp.features());
    let mut c = config(
        s.h,
        Lambda::Annealed {
            initial: 5.0,
            decay: 0.8,
            min: 1.0,
        },
    );
    c.learn.max_iterations = 30;
    let fit = Irlf::new(c)
        .fit(t, phi, &s.d, Some(Failures::new(phi, &s.f)))
        .unwrap();
    let last_lambda = fit.history.last().unwrap().lambda;
    assert_eq!(last_lambda, Some(1.0));
    let candidates: Vec<usize> = (0..fit.history.len())
        .filter(|&i| fit.history[i].lambda == last_lambda)
        .collect();
    assert!(candidates.len() < fit.history.len());
    let best = *candidates
        .iter()
        .min_by(|&&a, &&b| {
            fit.history[a]
                .gradient_max
                .total_cmp(&fit.history[b].gradient_max)
        })
        .unwrap();
    assert_eq!((fit.best_iteration, fit.returned_iteration), (best, best));
    let rec = &fit.history[best];
    assert_eq!(fit.weights, rec.weights);
    assert_eq!(fit.weights_failure.as_ref(), rec.weights_failure.as_ref());
    // Its policy is the plan of w^D . phi + w^F . phi.
    let w: Vec<f64> = rec
        .weights
        .iter()
        .zip(rec.weights_failure.as_ref().unwrap())
        .map(|(a, b)| a + b)
        .collect();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(s.h), Par::Rayon)
        .plan(t, &phi.reward(&w))
        .unwrap();
    let d = fit
        .policy
        .probs()
        .iter()
        .zip(pi.probs())
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(d < 1e-12, "{d:e}");
}

/// A 6 x 6 slippery grid (0.8 as intended, 0.2 stay) with one-hot x and y
/// features; D goes to x = 5 and F to y = 5 (docs/python.md's example).
fn grid_example() -> (
    mdp_core::Transition,
    Features,
    Demonstrations,
    Demonstrations,
) {
    let (n, a_n) = (6usize, 4usize);
    let moves: [(i64, i64); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];
    let mut b = mdp_core::TransitionBuilder::new(n * n, a_n);
    for s in 0..n * n {
        let (x, y) = ((s / n) as i64, (s % n) as i64);
        for (a, (dx, dy)) in moves.iter().enumerate() {
            let clamp = |v: i64| v.clamp(0, n as i64 - 1);
            let t = (clamp(x + dx) * n as i64 + clamp(y + dy)) as usize;
            if t == s {
                b.add(s, a, s, 1.0).unwrap();
            } else {
                b.add(s, a, t, 0.8).unwrap();
                b.add(s, a, s, 0.2).unwrap();
            }
        }
    }
    let t = b.build().unwrap();
    let mut v = vec![0.0; n * n * 2 * n];
    for s in 0..n * n {
        v[s * 2 * n + s / n] = 1.0;
        v[s * 2 * n + n + s % n] = 1.0;
    }
    let phi = Features::dense(Support::State, n * n, 2 * n, v).unwrap();
    let start = StartDistribution::uniform(n * n);
    let ramp: Vec<f64> = (0..n).map(|i| -1.0 + 0.4 * i as f64).collect();
    let good: Vec<f64> = ramp.iter().copied().chain(vec![0.0; n]).collect();
    let bad: Vec<f64> = vec![0.0; n]
        .into_iter()
        .chain(ramp.iter().copied())
        .collect();
    let ex = |w: &[f64]| {
        let spec = PlanSpec::time_indexed(12);
        feature_expect::of_weights(&t, &phi, w, spec, &start, Par::Seq).unwrap()
    };
    let d = Demonstrations::from_expectations(ex(&good), start.clone(), &phi).unwrap();
    let f = Demonstrations::from_expectations(ex(&bad), start, &phi).unwrap();
    (t, phi, d, f)
}

#[test]
fn a_lambda_too_small_for_the_features_scale_stops_diverged_and_a_larger_one_converges() {
    // The counts over 12 steps change by several units per unit of reward,
    // so eq. (38) at lambda = 1/0.7 overshoots at every iteration.
    let (t, phi, d, f) = grid_example();
    let learn = LearnConfig {
        learning_rate: 0.1,
        max_iterations: 600,
        tolerance: 1e-3,
        par: Par::Seq,
        ..LearnConfig::new(12)
    };
    let small = Irlf::new(IrlfConfig {
        learn: learn.clone(),
        lambda: Lambda::Annealed {
            initial: 5.0,
            decay: 0.96,
            min: 1.0 / 0.7,
        },
    })
    .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))
    .unwrap();
    let Some(irl_maxent::FitFailure::Diverged(div)) = &small.failure else {
        panic!("{:?} ({})", small.failure, small.stop);
    };
    assert!(div.with_failures);
    assert!(small
        .failure
        .as_ref()
        .unwrap()
        .to_string()
        .contains("larger lambda"));
    let large = Irlf::new(IrlfConfig {
        learn,
        lambda: Lambda::Fixed(10.0),
    })
    .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))
    .unwrap();
    assert!(
        matches!(large.stop, irl_maxent::StopReason::Converged { .. }),
        "{}",
        large.stop
    );
}
