//! Integration tests of soft-planner: hand-derived values, an independent
//! dense planner, invariants and determinism.

use mdp_core::{Dataset, Par, Reward, SyntheticMdp, Trajectory, Transition, TransitionBuilder};
use soft_planner::{Isa, PlanMode, PlanSpec, PlannerError, Policy, SoftPlanner, Sweeps};

fn close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{a} vs {b}");
}

/// States {0, 1}; action 0 stays, action 1 switches; deterministic.
fn stay_switch() -> Transition {
    let mut b = TransitionBuilder::new(2, 2);
    for s in 0..2 {
        b.add(s, 0, s, 1.0).unwrap().add(s, 1, 1 - s, 1.0).unwrap();
    }
    b.build().unwrap()
}

#[test]
fn two_state_deterministic_by_hand() {
    // R(0) = 0, R(1) = 1, h = 2, no discount.
    // t = 2: Q_2(s, .) = R(s), so V_2(0) = ln 2, V_2(1) = 1 + ln 2, pi_2 uniform.
    // t = 1: Q_1(0, stay) = ln 2, Q_1(0, switch) = 1 + ln 2
    //        => V_1(0) = ln(2 + 2e) = ln 2 + ln(1 + e), pi_1(switch | 0) = e / (1 + e);
    //        Q_1(1, stay) = 1 + 1 + ln 2, Q_1(1, switch) = 1 + ln 2
    //        => V_1(1) = 1 + ln 2 + ln(1 + e), pi_1(stay | 1) = e / (1 + e).
    let t = stay_switch();
    let r = Reward::per_state(vec![0.0, 1.0]);
    let pi = SoftPlanner::new(PlanSpec::time_indexed(2), Par::Seq)
        .plan(&t, &r)
        .unwrap();
    let e = std::f64::consts::E;
    let ln2 = 2f64.ln();
    close(pi.values_at(1)[0], ln2, 1e-14);
    close(pi.values_at(1)[1], 1.0 + ln2, 1e-14);
    close(pi.start_values()[0], ln2 + (1.0 + e).ln(), 1e-14);
    close(pi.start_values()[1], 1.0 + ln2 + (1.0 + e).ln(), 1e-14);
    close(pi.prob(1, 0, 0), 0.5, 1e-15);
    close(pi.prob(0, 0, 1), e / (1.0 + e), 1e-14);
    close(pi.prob(0, 1, 0), e / (1.0 + e), 1e-14);
    assert_eq!(pi.sweeps(), 2);
}

#[test]
fn two_state_stochastic_discounted_by_hand() {
    // Action 0 moves to a uniformly random state, action 1 stays.
    // R(0) = 0, R(1) = ln 3, gamma = 1/2, h = 2.
    // t = 2: V_2(0) = ln 2, V_2(1) = ln 3 + ln 2 = ln 6.
    // t = 1: Q_1(0, 0) = 0.5 * (0.5 ln 2 + 0.5 ln 6) = 0.25 ln 12, Q_1(0, 1) = 0.5 ln 2
    //        => V_1(0) = ln(12^(1/4) + 2^(1/2)), pi_1(0 | 0) = 12^(1/4) / (12^(1/4) + 2^(1/2));
    //        Q_1(1, 0) = ln 3 + 0.25 ln 12, Q_1(1, 1) = ln 3 + 0.5 ln 6
    //        => V_1(1) = ln 3 + ln(12^(1/4) + 6^(1/2)).
    let mut b = TransitionBuilder::new(2, 2);
    for s in 0..2 {
        b.add(s, 0, 0, 0.5)
            .unwrap()
            .add(s, 0, 1, 0.5)
            .unwrap()
            .add(s, 1, s, 1.0)
            .unwrap();
    }
    let t = b.build().unwrap();
    let r = Reward::per_state(vec![0.0, 3f64.ln()]);
    let spec = PlanSpec::time_indexed(2).with_discount(0.5);
    let pi = SoftPlanner::new(spec, Par::Seq).plan(&t, &r).unwrap();
    let q = 12f64.powf(0.25);
    close(pi.start_values()[0], (q + 2f64.sqrt()).ln(), 1e-14);
    close(
        pi.start_values()[1],
        3f64.ln() + (q + 6f64.sqrt()).ln(),
        1e-14,
    );
    close(pi.prob(0, 0, 0), q / (q + 2f64.sqrt()), 1e-14);
    close(pi.prob(0, 1, 1), 6f64.sqrt() / (q + 6f64.sqrt()), 1e-14);
}

#[test]
fn stationary_one_state_closed_form() {
    // One state, two self-loops, R = 0: V = ln 2 + gamma V, so after n sweeps
    // from V = 0, V_n = ln 2 (1 - gamma^n) / (1 - gamma), and the fixed point
    // is ln 2 / (1 - gamma).
    let mut b = TransitionBuilder::new(1, 2);
    b.add(0, 0, 0, 1.0).unwrap().add(0, 1, 0, 1.0).unwrap();
    let t = b.build().unwrap();
    let r = Reward::per_state(vec![0.0]);
    let g: f64 = 0.5;
    for n in [1, 2, 7] {
        let pi = SoftPlanner::new(PlanSpec::stationary(3, g, n), Par::Seq)
            .plan(&t, &r)
            .unwrap();
        close(
            pi.start_values()[0],
            2f64.ln() * (1.0 - g.powi(n as i32)) / (1.0 - g),
            1e-14,
        );
        assert_eq!(pi.sweeps(), n);
        assert!(pi.is_stationary());
        assert_eq!(pi.at(0), pi.at(2));
    }
    let spec = PlanSpec {
        horizon: 3,
        discount: g,
        mode: PlanMode::Stationary(Sweeps::Tolerance {
            tol: 1e-10,
            max_sweeps: 1000,
        }),
    };
    let pi = SoftPlanner::new(spec, Par::Seq).plan(&t, &r).unwrap();
    assert!(pi.residual() < 1e-10);
    close(pi.start_values()[0], 2.0 * 2f64.ln(), 1e-9);
    // Sweep k changes V by ln 2 * gamma^(k-1); that first drops below 1e-10
    // at k = 34 (2^-33 ln 2 = 8.1e-11, 2^-32 ln 2 = 1.6e-10).
    assert_eq!(pi.sweeps(), 34);
}

/// An independent planner over a dense `P[s][a][s']`, written plainly.
fn dense_plan(t: &Transition, r: &Reward, h: usize, gamma: f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let (s_n, a_n) = (t.n_states(), t.n_actions());
    let mut p = vec![vec![vec![0.0; s_n]; a_n]; s_n];
    for s in 0..s_n {
        for a in 0..a_n {
            for s2 in 0..s_n {
                p[s][a][s2] = t.prob(s, a, s2);
            }
        }
    }
    let mut v_next = vec![0.0; s_n];
    let mut values = vec![Vec::new(); h];
    let mut policies = vec![Vec::new(); h];
    for step in (0..h).rev() {
        let mut v = vec![0.0; s_n];
        let mut pi = vec![0.0; s_n * a_n];
        for s in 0..s_n {
            let q: Vec<f64> = (0..a_n)
                .map(|a| {
                    r.get(s, a, a_n)
                        + gamma * (0..s_n).map(|s2| p[s][a][s2] * v_next[s2]).sum::<f64>()
                })
                .collect();
            let m = q.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let z: f64 = q.iter().map(|x| (x - m).exp()).sum();
            v[s] = m + z.ln();
            for a in 0..a_n {
                pi[s * a_n + a] = (q[a] - v[s]).exp();
            }
        }
        values[step] = v.clone();
        policies[step] = pi;
        v_next = v;
    }
    (values, policies)
}

#[test]
fn csr_planner_agrees_with_dense_planner() {
    for (seed, gamma) in [(1, 1.0), (2, 0.9)] {
        let mdp = SyntheticMdp::small(25, 4, 6, seed).build().unwrap();
        let w = [0.7, -1.3, 0.2, 2.0, -0.4, 0.0];
        let r = mdp.features().reward(&w);
        let spec = PlanSpec::time_indexed(6).with_discount(gamma);
        let pi = SoftPlanner::new(spec, Par::Rayon)
            .plan(mdp.transition(), &r)
            .unwrap();
        let (v, p) = dense_plan(mdp.transition(), &r, 6, gamma);
        for t in 0..6 {
            for s in 0..25 {
                close(pi.values_at(t)[s], v[t][s], 1e-12);
            }
            for (x, y) in pi.at(t).iter().zip(&p[t]) {
                close(*x, *y, 1e-12);
            }
        }
    }
}

#[test]
fn stationary_fixed_sweeps_equals_first_step_of_time_indexed() {
    // h sweeps from V = 0 compute exactly the recursion of the time-indexed
    // policy, so the stationary policy is pi_1 and its V is V_1.
    let mdp = SyntheticMdp::small(30, 3, 5, 4).build().unwrap();
    let r = mdp.features().reward(&[1.0, -1.0, 0.5, 0.3, -2.0]);
    let ti = SoftPlanner::new(PlanSpec::time_indexed(9).with_discount(0.95), Par::Seq)
        .plan(mdp.transition(), &r)
        .unwrap();
    let st = SoftPlanner::new(PlanSpec::stationary(9, 0.95, 9), Par::Seq)
        .plan(mdp.transition(), &r)
        .unwrap();
    assert_eq!(st.at(4), ti.at(0));
    assert_eq!(st.start_values(), ti.start_values());
}

#[test]
fn policies_are_normalised_even_for_huge_rewards() {
    let mdp = SyntheticMdp::small(40, 5, 4, 9).build().unwrap();
    for scale in [1.0, 1e3] {
        let w: Vec<f64> = [1.0, -3.0, 2.0, -0.5].iter().map(|x| x * scale).collect();
        let r = mdp.features().reward(&w);
        for spec in [
            PlanSpec::time_indexed(15),
            PlanSpec::stationary(15, 0.9, 15),
        ] {
            let pi = SoftPlanner::new(spec, Par::Rayon)
                .plan(mdp.transition(), &r)
                .unwrap();
            for t in 0..15 {
                for row in pi.at(t).chunks(5) {
                    assert!(row.iter().all(|p| p.is_finite() && *p >= 0.0));
                    assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                }
                assert!(pi.values_at(t).iter().all(|v| v.is_finite()));
            }
        }
    }
}

#[test]
fn same_bits_for_any_thread_count() {
    let mdp = SyntheticMdp {
        n_states: 3000,
        dense_features: false,
        ..SyntheticMdp::small(3000, 5, 12, 5)
    }
    .build()
    .unwrap();
    let r = mdp
        .features()
        .reward(&(0..12).map(|k| (k as f64 - 6.0) * 0.3).collect::<Vec<_>>());
    let spec = PlanSpec::time_indexed(10);
    let seq = SoftPlanner::new(spec, Par::Seq)
        .plan(mdp.transition(), &r)
        .unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let par = pool.install(|| {
            SoftPlanner::new(spec, Par::Rayon)
                .plan(mdp.transition(), &r)
                .unwrap()
        });
        assert_eq!(par, seq, "{threads} threads");
    }
}

/// The wider variants this CPU can run, and the ones it cannot (reported,
/// never re-tested as a narrower variant under a wider name).
fn wider_variants() -> Vec<Isa> {
    let (ran, skipped): (Vec<Isa>, Vec<Isa>) = [Isa::Avx2, Isa::Avx512]
        .into_iter()
        .partition(|isa| isa.is_supported());
    if !skipped.is_empty() {
        #[allow(clippy::print_stderr)]
        {
            eprintln!("not run on this CPU (unsupported): {skipped:?}");
        }
    }
    // x86-64 machines of this project's kind have AVX2 at least: a test
    // that ran no wider variant there would check nothing.
    #[cfg(target_arch = "x86_64")]
    assert!(
        !ran.is_empty() || !std::arch::is_x86_feature_detected!("avx2"),
        "the CPU reports AVX2 but no wider variant ran"
    );
    ran
}

#[test]
fn the_variants_agree_the_fused_ones_bit_for_bit() {
    // The wider variants fuse the exponential's multiply-adds and run the
    // same source otherwise: they must agree with each other bit for bit
    // (what is checked here on a CPU with both), and with the baseline to
    // rounding (its exponential differs in the last bit now and then),
    // including the careful path taken for rewards near f64::MAX and the
    // stationary mode.
    let mdp = SyntheticMdp::small(700, 7, 6, 21).build().unwrap();
    let variants = wider_variants();
    let mut checked = 0;
    let mut differed = false;
    for w in [
        vec![0.4, -1.3, 2.0, 0.1, -0.7, 1.1],
        vec![3e2, -1e3, 7e2, 0.0, 1.0, -5e2],
        vec![1e307, -1e307, 0.0, 0.0, 0.0, 0.0],
    ] {
        let r = mdp.features().reward(&w);
        for spec in [PlanSpec::time_indexed(9), PlanSpec::stationary(9, 0.95, 9)] {
            let base = SoftPlanner::new(spec, Par::Rayon).with_isa(Isa::Baseline);
            assert_eq!(base.isa(), Isa::Baseline);
            let want = base.plan(mdp.transition(), &r).unwrap();
            let mut first_fused: Option<Policy> = None;
            for &isa in &variants {
                let planner = SoftPlanner::new(spec, Par::Rayon).with_isa(isa);
                // The variant itself ran, not a narrower fallback.
                assert_eq!(planner.isa(), isa);
                let got = planner.plan(mdp.transition(), &r).unwrap();
                // Values within 1e-13 relative (and the same infinities),
                // probabilities within 1e-13.
                let close = |a: &[f64], b: &[f64], rel: bool| {
                    a.iter().zip(b).all(|(&x, &y)| {
                        x == y || (x - y).abs() <= 1e-13 * if rel { x.abs().max(1.0) } else { 1.0 }
                    })
                };
                assert!(
                    close(got.start_values(), want.start_values(), true),
                    "{isa:?}"
                );
                assert!(close(got.probs(), want.probs(), false), "{isa:?}");
                differed |= got != want;
                match &first_fused {
                    Some(p) => assert_eq!(&got, p, "{isa:?}"),
                    None => first_fused = Some(got),
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 6 * variants.len());
    // Not a vacuous comparison: the exponentials did differ somewhere.
    assert!(variants.is_empty() || differed);
    assert_eq!(
        SoftPlanner::new(PlanSpec::time_indexed(2), Par::Seq).isa(),
        Isa::detect()
    );
}

#[test]
fn log_likelihood_by_hand() {
    // From two_state_deterministic_by_hand: the trajectory (0, switch), (1, stay)
    // has log-likelihood ln(e / (1 + e)) + ln(1/2).
    let t = stay_switch();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(2), Par::Seq)
        .plan(&t, &Reward::per_state(vec![0.0, 1.0]))
        .unwrap();
    let e = std::f64::consts::E;
    let d = Dataset::new(vec![Trajectory::new(vec![0, 1], vec![1, 0])], 2, 2).unwrap();
    close(
        pi.log_likelihood(&d).unwrap(),
        (e / (1.0 + e)).ln() + 0.5f64.ln(),
        1e-14,
    );
    let long = Dataset::new(vec![Trajectory::new(vec![0, 1, 1], vec![1, 0, 0])], 2, 2).unwrap();
    assert!(matches!(
        pi.log_likelihood(&long).unwrap_err(),
        PlannerError::TrajectoryTooLong {
            trajectory: 0,
            length: 3,
            horizon: 2
        }
    ));
}

#[test]
fn invalid_requests_are_errors() {
    let t = stay_switch();
    let r = Reward::per_state(vec![0.0, 1.0]);
    let plan =
        |spec: PlanSpec, r: &Reward| SoftPlanner::new(spec, Par::Seq).plan(&t, r).unwrap_err();
    assert!(matches!(
        plan(PlanSpec::time_indexed(0), &r),
        PlannerError::InvalidHorizon { horizon: 0 }
    ));
    for g in [0.0, 1.5, f64::NAN] {
        assert!(matches!(
            plan(PlanSpec::time_indexed(2).with_discount(g), &r),
            PlannerError::InvalidDiscount { .. }
        ));
    }
    assert!(matches!(
        plan(PlanSpec::stationary(2, 0.9, 0), &r),
        PlannerError::InvalidSweeps { .. }
    ));
    let tol = |tol, max_sweeps| PlanSpec {
        horizon: 2,
        discount: 0.9,
        mode: PlanMode::Stationary(Sweeps::Tolerance { tol, max_sweeps }),
    };
    assert!(matches!(
        plan(tol(0.0, 10), &r),
        PlannerError::InvalidSweeps { .. }
    ));
    assert!(matches!(
        plan(tol(1e-3, 0), &r),
        PlannerError::InvalidSweeps { .. }
    ));
    assert!(matches!(
        plan(PlanSpec::time_indexed(2), &Reward::per_state(vec![0.0])),
        PlannerError::Model(mdp_core::MdpError::Length {
            expected: 2,
            found: 1,
            ..
        })
    ));
    assert!(matches!(
        plan(
            PlanSpec::time_indexed(2),
            &Reward::per_state(vec![0.0, f64::NAN])
        ),
        PlannerError::Model(mdp_core::MdpError::NotFinite { index: 1, .. })
    ));
    fn assert_send_sync<T: Send + Sync + 'static>() {}
    assert_send_sync::<PlannerError>();
}

#[test]
fn policies_from_probabilities_are_validated() {
    use soft_planner::Policy;
    let p = Policy::from_probs(2, 2, 3, true, vec![0.5, 0.5, 1.0, 0.0]).unwrap();
    assert_eq!(p.prob(2, 1, 0), 1.0);
    assert!(matches!(
        Policy::from_probs(2, 2, 2, false, vec![0.5; 8]).map(|p| p.horizon()),
        Ok(2)
    ));
    assert!(matches!(
        Policy::from_probs(2, 2, 1, true, vec![0.5, 0.5, 0.7, 0.2]).unwrap_err(),
        PlannerError::PolicyRow {
            step: 0,
            state: 1,
            ..
        }
    ));
    assert!(matches!(
        Policy::from_probs(
            2,
            2,
            2,
            false,
            vec![0.5, 0.5, 0.5, 0.5, 0.5, 0.5, f64::NAN, 0.5]
        )
        .unwrap_err(),
        PlannerError::PolicyRow {
            step: 1,
            state: 1,
            ..
        }
    ));
    assert!(matches!(
        Policy::from_probs(2, 2, 1, true, vec![0.5; 3]).unwrap_err(),
        PlannerError::Model(mdp_core::MdpError::Length {
            expected: 4,
            found: 3,
            ..
        })
    ));
}

#[test]
fn plan_specs_read_as_written() {
    assert_eq!(
        PlanSpec::time_indexed(15).to_string(),
        "time-indexed, h = 15, undiscounted"
    );
    assert_eq!(
        PlanSpec::stationary(15, 0.95, 15).to_string(),
        "stationary from 15 sweeps, gamma = 0.95, applied for h = 15 steps"
    );
}

#[test]
fn a_reward_too_large_to_plan_with_is_an_error_not_nan() {
    // 6e307 per step is finite, but three steps of it overflow f64: the
    // planner names the step and state instead of returning NaN.
    let t = stay_switch();
    let r = Reward::per_state(vec![6e307, 0.0]);
    for spec in [PlanSpec::time_indexed(3), PlanSpec::stationary(3, 1.0, 3)] {
        let err = SoftPlanner::new(spec, Par::Seq).plan(&t, &r).unwrap_err();
        match err {
            PlannerError::ValueOverflow { state, value, .. } => {
                assert_eq!(value, f64::INFINITY, "{spec:?}");
                assert!(state < 2);
            }
            other => panic!("{spec:?}: {other}"),
        }
    }
    // One step of it still plans: V = 6e307 + log 2, finite.
    let pi = SoftPlanner::new(PlanSpec::time_indexed(1), Par::Seq)
        .plan(&t, &r)
        .unwrap();
    assert!(pi.start_values().iter().all(|v| v.is_finite()));
    assert!(pi.probs().iter().all(|p| p.is_finite()));
}

#[test]
fn softmax_of_a_row_with_infinite_entries_is_their_limit() {
    let mut row = [1.0, f64::INFINITY, 3.0, f64::INFINITY];
    let v = soft_planner::softmax_in_place(&mut row);
    assert_eq!(v, f64::INFINITY);
    assert_eq!(row, [0.0, 0.5, 0.0, 0.5]);
    let mut row = [f64::NEG_INFINITY; 3];
    assert_eq!(soft_planner::softmax_in_place(&mut row), f64::NEG_INFINITY);
    assert!(row.iter().all(|&p| (p - 1.0 / 3.0).abs() < 1e-15));
}

#[test]
fn a_horizon_too_large_for_memory_is_an_error_not_an_abort() {
    let mdp = SyntheticMdp::small(4, 2, 2, 1).build().unwrap();
    let reward = mdp.features().reward(&[0.1, -0.2]);
    // 2^62 x 4 x 2 overflows usize; 2^44 x 4 x 2 values are 2^50 bytes.
    for h in [1usize << 62, 1 << 44] {
        let e = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
            .plan(mdp.transition(), &reward)
            .unwrap_err();
        match e {
            PlannerError::Model(mdp_core::MdpError::TooLarge { what, .. }) => {
                assert_eq!(what, "the time-indexed policy", "{h}")
            }
            other => panic!("{h}: {other:?}"),
        }
    }
    // A policy read back with such a horizon: the same.
    let e = soft_planner::Policy::from_probs(4, 2, 1 << 62, false, vec![0.5; 8]).unwrap_err();
    assert!(
        matches!(e, PlannerError::Model(mdp_core::MdpError::TooLarge { .. })),
        "{e:?}"
    );
}

/// A model that runs another's operators but not its action-major backup
/// ([`mdp_core::Dynamics::backs_up_action_major`] is the default `false`),
/// so the planner takes its row-major sub-block path.
struct RowMajor<'a>(&'a mdp_core::FactoredTransition);

impl mdp_core::Dynamics for RowMajor<'_> {
    fn n_states(&self) -> usize {
        self.0.n_states()
    }

    fn n_actions(&self) -> usize {
        self.0.n_actions()
    }

    fn expected_next(&self, v: &[f64], states: std::ops::Range<usize>, out: &mut [f64]) {
        self.0.expected_next(v, states, out)
    }

    fn push(
        &self,
        states: std::ops::Range<usize>,
        mass: &[f64],
        n_dists: usize,
        out: &mut [f64],
    ) -> std::ops::Range<usize> {
        self.0.push(states, mass, n_dists, out)
    }

    fn sample_next(&self, s: usize, a: usize, rng: &mut dyn rand::RngCore) -> usize {
        self.0.sample_next(s, a, rng)
    }

    fn prepare_backup<'a>(
        &self,
        v: &'a [f64],
        work: &'a mut Vec<f64>,
        par: Par,
    ) -> mdp_core::BackupInput<'a> {
        self.0.prepare_backup(v, work, par)
    }

    fn expected_next_prepared(
        &self,
        input: &mdp_core::BackupInput<'_>,
        states: std::ops::Range<usize>,
        out: &mut [f64],
    ) {
        self.0.expected_next_prepared(input, states, out)
    }
}

#[test]
fn the_action_major_backup_gives_the_row_major_bits() {
    use mdp_core::{Dynamics, FactoredTransition};
    // Action counts below, at and around the AVX kernels' groups of 4
    // actions, and past the action-major scratch (32 actions: the planner
    // falls back to rows); passive factors whose runs of one controlled
    // state are and are not multiples of the 8-state sub-block.
    let mut variants = vec![Isa::Baseline];
    variants.extend(wider_variants());
    let mut checked = 0;
    for (a_n, n_c, n_p) in [
        (1, 5, 16),
        (3, 7, 13),
        (4, 6, 8),
        (5, 4, 21),
        (9, 5, 16),
        (9, 3, 11),
        (12, 4, 24),
        (33, 3, 16),
    ] {
        let controlled = SyntheticMdp::small(n_c, a_n, 2, 40 + a_n as u64)
            .build()
            .unwrap();
        let passive = SyntheticMdp::small(n_p, 1, 2, 50 + n_p as u64)
            .build()
            .unwrap();
        let f = FactoredTransition::new(
            controlled.transition().clone(),
            passive.transition().clone(),
        )
        .unwrap();
        assert!(f.backs_up_action_major());
        let rows = RowMajor(&f);
        let s_n = f.n_states();
        let noise = |i: usize, scale: f64| ((i * 7919 % 1013) as f64 / 1013.0 - 0.5) * scale;
        let mut huge: Vec<f64> = (0..s_n * a_n).map(|i| noise(i, 4.0)).collect();
        // Rewards near f64::MAX in some rows: the careful per-row path.
        for i in (0..huge.len()).step_by(17) {
            huge[i] = if i % 2 == 0 { 1e307 } else { -1e307 };
        }
        let rewards = [
            Reward::per_state((0..s_n).map(|i| noise(i, 6.0)).collect()),
            Reward::per_state_action((0..s_n * a_n).map(|i| noise(i, 6.0)).collect()),
            Reward::per_state_action(huge),
        ];
        for (j, r) in rewards.iter().enumerate() {
            for spec in [PlanSpec::time_indexed(7), PlanSpec::stationary(7, 0.9, 7)] {
                for &isa in &variants {
                    let planner = SoftPlanner::new(spec, Par::Rayon).with_isa(isa);
                    let want = planner.plan(&rows, r).unwrap();
                    let got = planner.plan(&f, r).unwrap();
                    assert!(
                        got == want,
                        "{a_n} actions, {n_c} x {n_p} states, {isa:?}, {spec:?}"
                    );
                    // A policy that is not all zeros and ones (rewards near
                    // f64::MAX make every row deterministic).
                    let soft = got.probs().iter().any(|&p| p > 0.0 && p < 1.0);
                    assert!(soft || a_n == 1 || j == 2, "reward {j}, {a_n} actions");
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 8 * 3 * 2 * variants.len());
}

#[test]
fn checked_accessors_are_the_unchecked_ones_in_range_and_none_outside() {
    let t = stay_switch();
    let r = Reward::per_state(vec![0.0, 1.0]);
    for spec in [PlanSpec::time_indexed(2), PlanSpec::stationary(2, 0.9, 20)] {
        let pi = SoftPlanner::new(spec, Par::Seq).plan(&t, &r).unwrap();
        for step in 0..2 {
            assert_eq!(pi.try_at(step), Some(pi.at(step)));
            assert_eq!(pi.try_values_at(step), Some(pi.values_at(step)));
            for s in 0..2 {
                assert_eq!(
                    pi.try_actions(step, s),
                    Some(&pi.at(step)[s * 2..s * 2 + 2])
                );
                for a in 0..2 {
                    assert_eq!(pi.try_prob(step, s, a), Some(pi.prob(step, s, a)));
                }
            }
        }
        assert_eq!(pi.try_at(2), None);
        assert_eq!(pi.try_prob(2, 0, 0), None);
        assert_eq!(pi.try_prob(0, 2, 0), None);
        assert_eq!(pi.try_prob(0, 0, 2), None);
        assert_eq!(pi.try_actions(0, 2), None);
        // A stationary policy has its one value vector at every step.
        assert_eq!(pi.try_values_at(5).is_some(), pi.is_stationary());
    }
}
