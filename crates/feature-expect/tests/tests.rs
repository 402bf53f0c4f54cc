//! Integration tests of feature-expect: hand rollouts, path enumeration,
//! mass conservation, multi-start agreement and determinism.

use feature_expect::{feature_expectations, ExpectError, ForwardPass};
use mdp_core::{Features, Par, StartDistribution, Support, SyntheticMdp, TransitionBuilder};
use soft_planner::{PlanSpec, SoftPlanner};

/// One action: 0 -> 1 -> 2 -> 2 (absorbing).
fn chain() -> mdp_core::Transition {
    let mut b = TransitionBuilder::new(3, 1);
    b.add(0, 0, 1, 1.0)
        .unwrap()
        .add(1, 0, 2, 1.0)
        .unwrap()
        .add(2, 0, 2, 1.0)
        .unwrap();
    b.build().unwrap()
}

#[test]
fn deterministic_chain_matches_hand_rollout() {
    // One action: 0 -> 1 -> 2 -> 2 (absorbing). From state 0 for h = 4 the
    // visits are 0, 1, 2, 2: D = (1, 1, 2). With gamma = 1/2 the weights are
    // 1, 1/2, 1/4, 1/8: D = (1, 0.5, 0.375).
    let t = chain();
    let r = mdp_core::Reward::per_state(vec![0.0; 3]);
    let pi = SoftPlanner::new(PlanSpec::time_indexed(4), Par::Seq)
        .plan(&t, &r)
        .unwrap();
    let start = StartDistribution::from_states(&[0], 3).unwrap();
    let mut fp = ForwardPass::new(Par::Seq);
    let occ = fp.occupancy(&t, &pi, &[&start], 1.0).unwrap();
    assert_eq!(occ.state(0), vec![1.0, 1.0, 2.0]);
    let occ = fp.occupancy(&t, &pi, &[&start], 0.5).unwrap();
    assert_eq!(occ.state(0), vec![1.0, 0.5, 0.375]);
}

#[test]
fn deterministic_mdp_matches_enumeration_of_all_paths() {
    // On a deterministic MDP the expectation is a finite sum over the A^h
    // action sequences, each weighted by prod_t pi_t(a_t | s_t): an
    // independent path to mu.
    let mdp = SyntheticMdp {
        successors: 1,
        ..SyntheticMdp::small(12, 3, 5, 21)
    }
    .build()
    .unwrap();
    let (t, phi) = (mdp.transition(), mdp.features());
    let w = [0.4, -1.0, 0.9, 0.0, 1.5];
    let h = 5;
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(t, &phi.reward(&w))
        .unwrap();
    for s0 in [0u32, 7] {
        let start = StartDistribution::from_states(&[s0], 12).unwrap();
        let occ = ForwardPass::new(Par::Rayon)
            .occupancy(t, &pi, &[&start], 1.0)
            .unwrap();
        let mu = feature_expectations(&occ, phi, Par::Seq).unwrap().remove(0);
        let mut expect = [0.0; 5];
        for code in 0..3usize.pow(h as u32) {
            let (mut s, mut c, mut p) = (s0 as usize, code, 1.0);
            let mut f = [0.0; 5];
            for step in 0..h {
                let a = c % 3;
                c /= 3;
                p *= pi.prob(step, s, a);
                phi.for_each_in_row(s, |k, x| f[k] += x);
                s = t.row(s, a).0[0] as usize;
            }
            for k in 0..5 {
                expect[k] += p * f[k];
            }
        }
        for k in 0..5 {
            assert!(
                (mu[k] - expect[k]).abs() < 1e-12,
                "{k}: {} vs {}",
                mu[k],
                expect[k]
            );
        }
    }
}

#[test]
fn mass_is_h_or_the_discounted_sum_per_start() {
    let mdp = SyntheticMdp::small(50, 4, 3, 2).build().unwrap();
    let r = mdp.features().reward(&[1.0, -1.0, 0.5]);
    let h = 8;
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(mdp.transition(), &r)
        .unwrap();
    let a = StartDistribution::uniform(50);
    let b = StartDistribution::from_states(&[3, 3, 9], 50).unwrap();
    let mut fp = ForwardPass::new(Par::Rayon);
    for g in [1.0, 0.9] {
        let occ = fp.occupancy(mdp.transition(), &pi, &[&a, &b], g).unwrap();
        let expect = if g == 1.0 {
            h as f64
        } else {
            (1.0 - g.powi(h as i32)) / (1.0 - g)
        };
        for m in 0..2 {
            assert!(
                (occ.total(m) - expect).abs() < 1e-12,
                "{} vs {expect}",
                occ.total(m)
            );
            assert!(occ.state_action(m).iter().all(|x| *x >= 0.0));
        }
    }
}

#[test]
fn pushing_together_equals_pushing_apart() {
    let mdp = SyntheticMdp::small(60, 3, 4, 8).build().unwrap();
    let t = mdp.transition();
    let pi = SoftPlanner::new(PlanSpec::stationary(6, 0.9, 6), Par::Seq)
        .plan(t, &mdp.features().reward(&[0.5, 0.1, -1.0, 2.0]))
        .unwrap();
    let starts = [
        StartDistribution::uniform(60),
        StartDistribution::from_states(&[1, 2, 3], 60).unwrap(),
        StartDistribution::from_states(&[59], 60).unwrap(),
    ];
    let refs: Vec<&StartDistribution> = starts.iter().collect();
    let mut fp = ForwardPass::new(Par::Rayon);
    let together = fp.occupancy(t, &pi, &refs, 1.0).unwrap();
    let mu_together = feature_expectations(&together, mdp.features(), Par::Rayon).unwrap();
    for (m, s) in starts.iter().enumerate() {
        let alone = fp.occupancy(t, &pi, &[s], 1.0).unwrap();
        // Each distribution sees the same operations in the same order.
        assert_eq!(alone.state_action(0), together.state_action(m));
        assert_eq!(
            feature_expectations(&alone, mdp.features(), Par::Seq).unwrap()[0],
            mu_together[m]
        );
    }
}

#[test]
fn same_bits_for_any_thread_count_and_chunks_change_only_rounding() {
    let mdp = SyntheticMdp {
        dense_features: false,
        ..SyntheticMdp::small(5000, 4, 30, 3)
    }
    .build()
    .unwrap();
    let t = mdp.transition();
    let w: Vec<f64> = (0..30).map(|k| ((k * 7) % 11) as f64 * 0.1 - 0.5).collect();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(12), Par::Rayon)
        .plan(t, &mdp.features().reward(&w))
        .unwrap();
    let start = StartDistribution::from_states(&[0, 10, 4000], 5000).unwrap();
    let run = |chunks: usize, par: Par| {
        let occ = ForwardPass::new(par)
            .with_chunks(chunks)
            .occupancy(t, &pi, &[&start], 1.0)
            .unwrap();
        let mu = feature_expectations(&occ, mdp.features(), par).unwrap();
        (occ, mu)
    };
    let base = run(4, Par::Seq);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let got = pool.install(|| run(4, Par::Rayon));
        assert_eq!(got.0, base.0, "{threads} threads");
        assert_eq!(got.1, base.1, "{threads} threads");
    }
    let one = run(1, Par::Seq);
    for (a, b) in one.0.as_slice().iter().zip(base.0.as_slice()) {
        assert!((a - b).abs() < 1e-14);
    }
}

#[test]
fn dense_and_sparse_features_give_the_same_expectations() {
    let sparse = SyntheticMdp {
        dense_features: false,
        ..SyntheticMdp::small(80, 3, 7, 12)
    }
    .build()
    .unwrap();
    let dense = SyntheticMdp::small(80, 3, 7, 12).build().unwrap();
    assert_eq!(sparse.transition(), dense.transition());
    let w = [1.0, 0.0, -1.0, 0.5, 0.5, 2.0, -2.0];
    let r = sparse.features().reward(&w);
    assert_eq!(r, dense.features().reward(&w));
    let pi = SoftPlanner::new(PlanSpec::time_indexed(5), Par::Seq)
        .plan(sparse.transition(), &r)
        .unwrap();
    let start = StartDistribution::uniform(80);
    let occ = ForwardPass::new(Par::Seq)
        .occupancy(sparse.transition(), &pi, &[&start], 1.0)
        .unwrap();
    let a = feature_expectations(&occ, sparse.features(), Par::Seq).unwrap();
    let b = feature_expectations(&occ, dense.features(), Par::Seq).unwrap();
    for (x, y) in a[0].iter().zip(&b[0]) {
        assert!((x - y).abs() < 1e-13);
    }
}

#[test]
fn state_action_features_use_the_action() {
    // Two states, switch/stay, phi(s, a) = [a == switch]. Zero reward, so the
    // policy is uniform: the expected number of switches in h = 3 steps is 1.5.
    let mut b = TransitionBuilder::new(2, 2);
    for s in 0..2 {
        b.add(s, 0, s, 1.0).unwrap().add(s, 1, 1 - s, 1.0).unwrap();
    }
    let t = b.build().unwrap();
    let phi = Features::dense(Support::StateAction, 4, 1, vec![0.0, 1.0, 0.0, 1.0]).unwrap();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(3), Par::Seq)
        .plan(&t, &phi.reward(&[0.0]))
        .unwrap();
    let start = StartDistribution::from_states(&[0], 2).unwrap();
    let occ = ForwardPass::new(Par::Seq)
        .occupancy(&t, &pi, &[&start], 1.0)
        .unwrap();
    let mu = feature_expectations(&occ, &phi, Par::Seq).unwrap();
    assert!((mu[0][0] - 1.5).abs() < 1e-15);
}

#[test]
fn bad_requests_are_errors() {
    let mdp = SyntheticMdp::small(10, 2, 3, 1).build().unwrap();
    let t = mdp.transition();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(3), Par::Seq)
        .plan(t, &mdp.features().reward(&[0.0; 3]))
        .unwrap();
    let ok = StartDistribution::uniform(10);
    let wrong = StartDistribution::uniform(11);
    let mut fp = ForwardPass::new(Par::Seq);
    assert!(matches!(
        fp.occupancy(t, &pi, &[], 1.0).unwrap_err(),
        ExpectError::NoStarts
    ));
    assert!(matches!(
        fp.occupancy(t, &pi, &[&ok, &wrong], 1.0).unwrap_err(),
        ExpectError::StartSize {
            index: 1,
            expected: 10,
            found: 11
        }
    ));
    assert!(matches!(
        fp.occupancy(t, &pi, &[&ok], 0.0).unwrap_err(),
        ExpectError::InvalidDiscount { .. }
    ));
    let other = SyntheticMdp::small(10, 3, 3, 1).build().unwrap();
    assert!(matches!(
        fp.occupancy(other.transition(), &pi, &[&ok], 1.0)
            .unwrap_err(),
        ExpectError::PolicyShape {
            policy_actions: 2,
            model_actions: 3,
            ..
        }
    ));
    let mut zero = ForwardPass::new(Par::Seq).with_chunks(0);
    assert!(matches!(
        zero.occupancy(t, &pi, &[&ok], 1.0).unwrap_err(),
        ExpectError::NoChunks
    ));
    let occ = fp.occupancy(t, &pi, &[&ok], 1.0).unwrap();
    let phi = Features::dense(Support::State, 9, 1, vec![0.0; 9]).unwrap();
    assert!(matches!(
        feature_expectations(&occ, &phi, Par::Seq).unwrap_err(),
        ExpectError::Model(mdp_core::MdpError::FeatureRows {
            expected: 10,
            found: 9,
            ..
        })
    ));
}

#[test]
fn state_granularity_agrees_with_summing_actions() {
    use feature_expect::Granularity;
    let mdp = SyntheticMdp::small(70, 4, 6, 17).build().unwrap();
    let t = mdp.transition();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(7), Par::Seq)
        .plan(t, &mdp.features().reward(&[1.0, -0.3, 0.2, 0.0, 0.7, -1.1]))
        .unwrap();
    let starts = [
        StartDistribution::uniform(70),
        StartDistribution::from_states(&[5, 6], 70).unwrap(),
    ];
    let refs: Vec<&StartDistribution> = starts.iter().collect();
    let full = ForwardPass::new(Par::Seq)
        .occupancy(t, &pi, &refs, 0.9)
        .unwrap();
    let coarse = ForwardPass::new(Par::Rayon)
        .with_granularity(Granularity::State)
        .occupancy(t, &pi, &refs, 0.9)
        .unwrap();
    assert_eq!(coarse.granularity(), Granularity::State);
    for m in 0..2 {
        for (a, b) in full.state(m).iter().zip(coarse.state(m)) {
            assert!((a - b).abs() < 1e-14);
        }
        assert!((coarse.total(m) - full.total(m)).abs() < 1e-12);
    }
    let mu_full = feature_expectations(&full, mdp.features(), Par::Seq).unwrap();
    let mu_coarse = feature_expectations(&coarse, mdp.features(), Par::Seq).unwrap();
    for (a, b) in mu_full.iter().flatten().zip(mu_coarse.iter().flatten()) {
        assert!((a - b).abs() < 1e-13);
    }
    let phi_sa = Features::dense(Support::StateAction, 280, 1, vec![1.0; 280]).unwrap();
    assert!(matches!(
        feature_expectations(&coarse, &phi_sa, Par::Seq).unwrap_err(),
        ExpectError::NeedsActions
    ));
    assert_eq!(
        Granularity::for_features(&[mdp.features(), &phi_sa]),
        Granularity::StateAction
    );
    assert_eq!(
        Granularity::for_features(&[mdp.features()]),
        Granularity::State
    );
}

#[test]
fn same_bits_for_any_thread_count_with_a_compact_model_close_to_exact() {
    use mdp_core::CompactTransition;
    let mdp = SyntheticMdp {
        dense_features: false,
        ..SyntheticMdp::small(3000, 5, 20, 4)
    }
    .build()
    .unwrap();
    let t = mdp.transition();
    let c = CompactTransition::from_transition(t).unwrap();
    let w: Vec<f64> = (0..20).map(|k| ((k * 5) % 9) as f64 * 0.2 - 0.8).collect();
    let r = mdp.features().reward(&w);
    let start = StartDistribution::from_states(&[3, 70, 2999], 3000).unwrap();
    let h = 10;
    let run = |par: Par| {
        let pi = SoftPlanner::new(PlanSpec::time_indexed(h), par)
            .plan(&c, &r)
            .unwrap();
        let occ = ForwardPass::new(par)
            .occupancy(&c, &pi, &[&start], 1.0)
            .unwrap();
        let mu = feature_expectations(&occ, mdp.features(), par).unwrap();
        (pi, occ, mu)
    };
    let base = run(Par::Seq);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let got = pool.install(|| run(Par::Rayon));
        assert_eq!(got.0, base.0, "{threads} threads");
        assert_eq!(got.1, base.1, "{threads} threads");
        assert_eq!(got.2, base.2, "{threads} threads");
    }
    // Against the exact model: rounding P by 2^-24 relative moves the
    // visitation by about h^2 * 1e-7 at most, far below anything learned.
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Rayon)
        .plan(t, &r)
        .unwrap();
    let occ = ForwardPass::new(Par::Rayon)
        .occupancy(t, &pi, &[&start], 1.0)
        .unwrap();
    let mu = feature_expectations(&occ, mdp.features(), Par::Rayon).unwrap();
    for (a, b) in pi.probs().iter().zip(base.0.probs()) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    for (a, b) in mu[0].iter().zip(&base.2[0]) {
        assert!((a - b).abs() < 1e-5 * (1.0 + a.abs()), "{a} vs {b}");
    }
    assert!((occ.total(0) - base.1.total(0)).abs() < h as f64 * 1e-6);
}

#[test]
fn of_weights_is_the_soft_policy_s_expectation_by_hand() {
    // Two states; action 0 stays, action 1 switches; feature "in state 1".
    // With weight w and h = 2 from state 0, the last step's value is
    // V_2(s) = w phi(s) + ln 2, so the first step switches with probability
    // e^w / (1 + e^w) and mu = P(state 1 at t = 2): 3/4 for w = ln 3.
    let mut b = TransitionBuilder::new(2, 2);
    for s in 0..2 {
        b.add(s, 0, s, 1.0).unwrap().add(s, 1, 1 - s, 1.0).unwrap();
    }
    let t = b.build().unwrap();
    let phi = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]]).unwrap();
    let start = StartDistribution::from_states(&[0], 2).unwrap();
    let spec = PlanSpec::time_indexed(2);
    let w = [3f64.ln()];
    let mu = feature_expect::of_weights(&t, &phi, &w, spec, &start, Par::Seq).unwrap();
    assert!((mu[0] - 0.75).abs() < 1e-12, "{mu:?}");
    // The same as planning and pushing by hand.
    let pi = SoftPlanner::new(spec, Par::Seq)
        .plan(&t, &phi.reward(&w))
        .unwrap();
    let by_policy = feature_expect::of_policy(&t, &phi, &pi, &start, 1.0, Par::Seq).unwrap();
    assert_eq!(by_policy, mu);
    // Weights that do not fit the features are a typed error.
    assert!(matches!(
        feature_expect::of_weights(&t, &phi, &[1.0, 2.0], spec, &start, Par::Seq),
        Err(ExpectError::Model(mdp_core::MdpError::FeatureCount { .. }))
    ));
}

#[test]
fn state_marginals_by_hand_and_summing_to_the_occupancy() {
    // The deterministic chain 0 -> 1 -> 2 -> 2 for h = 4 from state 0:
    // s_0..s_4 = 0, 1, 2, 2, 2.
    let t = chain();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(4), Par::Seq)
        .plan(&t, &mdp_core::Reward::per_state(vec![0.0; 3]))
        .unwrap();
    let start = StartDistribution::from_states(&[0], 3).unwrap();
    let m = ForwardPass::new(Par::Seq)
        .state_marginals(&t, &pi, &[&start])
        .unwrap();
    let one_hot = |s: usize| {
        (0..3)
            .map(|i| f64::from(u8::from(i == s)))
            .collect::<Vec<_>>()
    };
    let expected: Vec<f64> = [0, 1, 2, 2, 2].iter().flat_map(|&s| one_hot(s)).collect();
    assert_eq!(m, expected);

    // A stochastic model and two starts: every step a distribution, the
    // sum over t < h the occupancy, the bits the same on any thread count,
    // and the occupancy pass unchanged by having served marginals.
    let mdp = SyntheticMdp::small(70, 4, 3, 5).build().unwrap();
    let t = mdp.transition();
    let h = 7;
    let pi = SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(t, &mdp.features().reward(&[1.0, -0.5, 0.25]))
        .unwrap();
    let a = StartDistribution::uniform(70);
    let b = StartDistribution::from_states(&[4, 4, 60], 70).unwrap();
    let mut fp = ForwardPass::new(Par::Rayon);
    let before = fp.occupancy(t, &pi, &[&a, &b], 1.0).unwrap();
    let m = fp.state_marginals(t, &pi, &[&a, &b]).unwrap();
    assert_eq!(m.len(), 2 * (h + 1) * 70);
    for row in m.chunks(70) {
        let sum: f64 = row.iter().sum();
        assert!((sum - 1.0).abs() < 1e-12 && row.iter().all(|x| *x >= 0.0));
    }
    let after = fp.occupancy(t, &pi, &[&a, &b], 1.0).unwrap();
    assert_eq!(before.as_slice(), after.as_slice());
    for (k, start) in [&a, &b].into_iter().enumerate() {
        let occ = before.state(k);
        assert_eq!(&m[k * (h + 1) * 70..k * (h + 1) * 70 + 70], start.probs());
        for s in 0..70 {
            let sum: f64 = (0..h).map(|t_| m[(k * (h + 1) + t_) * 70 + s]).sum();
            assert!((sum - occ[s]).abs() < 1e-12, "{k} {s}: {sum} vs {}", occ[s]);
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let one = pool.install(|| fp.state_marginals(t, &pi, &[&a, &b]).unwrap());
    assert_eq!(one, m);
}
