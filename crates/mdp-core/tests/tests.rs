//! Integration tests of mdp-core: every validation error is produced by a
//! malformed input, and model files round-trip and refuse corruption.

use mdp_core::{
    Dataset, Features, Mdp, MdpError, StartDistribution, Support, SyntheticMdp, Trajectory,
    Transition, TransitionBuilder,
};

fn csr(
    s: usize,
    a: usize,
    indptr: Vec<usize>,
    idx: Vec<u32>,
    val: Vec<f64>,
) -> Result<Transition, MdpError> {
    Transition::from_csr(s, a, indptr, idx, val)
}

/// A valid 2 x 2 model to corrupt: rows (0,0)->0, (0,1)->{0: .2, 1: .8},
/// (1,0)->1, (1,1)->{0: .5, 1: .5}.
fn good() -> (Vec<usize>, Vec<u32>, Vec<f64>) {
    (
        vec![0, 1, 3, 4, 6],
        vec![0, 0, 1, 1, 0, 1],
        vec![1.0, 0.2, 0.8, 1.0, 0.5, 0.5],
    )
}

#[test]
fn transition_errors_name_what_and_where() {
    let (p, i, v) = good();
    assert!(csr(2, 2, p.clone(), i.clone(), v.clone()).is_ok());

    let e = csr(0, 2, vec![0], vec![], vec![]).unwrap_err();
    assert!(matches!(
        e,
        MdpError::EmptyModel {
            n_states: 0,
            n_actions: 2
        }
    ));
    let e = csr(1 << 33, 1, vec![], vec![], vec![]).unwrap_err();
    assert!(matches!(e, MdpError::TooManyStates { .. }));
    let e = csr(2, 2, vec![0, 1, 3, 4], i.clone(), v.clone()).unwrap_err();
    assert!(matches!(
        e,
        MdpError::IndptrLength {
            expected: 5,
            found: 4
        }
    ));
    let e = csr(2, 2, vec![1, 1, 3, 4, 6], i.clone(), v.clone()).unwrap_err();
    assert!(matches!(e, MdpError::IndptrStart { found: 1 }));
    let e = csr(2, 2, vec![0, 3, 1, 4, 6], i.clone(), v.clone()).unwrap_err();
    assert!(matches!(
        e,
        MdpError::IndptrNotMonotone {
            row: 1,
            start: 3,
            end: 1
        }
    ));
    let e = csr(2, 2, vec![0, 1, 3, 4, 5], i.clone(), v.clone()).unwrap_err();
    assert!(matches!(e, MdpError::IndptrEnd { last: 5, nnz: 6 }));
    let e = csr(2, 2, p.clone(), i.clone(), v[..5].to_vec()).unwrap_err();
    assert!(matches!(
        e,
        MdpError::IndicesValuesLength {
            indices: 6,
            values: 5
        }
    ));

    let mut bad = i.clone();
    bad[2] = 7;
    let e = csr(2, 2, p.clone(), bad, v.clone()).unwrap_err();
    assert!(matches!(
        e,
        MdpError::SuccessorOutOfRange {
            state: 0,
            action: 1,
            successor: 7,
            n_states: 2
        }
    ));
    let mut bad = i.clone();
    bad.swap(1, 2);
    let e = csr(2, 2, p.clone(), bad, v.clone()).unwrap_err();
    assert!(matches!(
        e,
        MdpError::SuccessorsNotSorted {
            state: 0,
            action: 1,
            position: 1,
            previous: 1,
            next: 0
        }
    ));
    let mut bad = i.clone();
    bad[5] = 0; // repeated successor in row (1,1)
    let e = csr(2, 2, p.clone(), bad, v.clone()).unwrap_err();
    assert!(matches!(
        e,
        MdpError::SuccessorsNotSorted {
            state: 1,
            action: 1,
            ..
        }
    ));

    for x in [-0.1, f64::NAN, f64::INFINITY] {
        let mut bad = v.clone();
        bad[4] = x;
        let e = csr(2, 2, p.clone(), i.clone(), bad).unwrap_err();
        match e {
            MdpError::BadProbability {
                state: 1,
                action: 1,
                successor: 0,
                value,
            } => {
                assert!(value.is_nan() || value == x)
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    let mut bad = v.clone();
    bad[2] = 0.7; // row (0,1) sums to 0.9
    match csr(2, 2, p.clone(), i.clone(), bad).unwrap_err() {
        MdpError::RowNotStochastic {
            state: 0,
            action: 1,
            sum,
            ..
        } => assert!((sum - 0.9).abs() < 1e-12),
        other => panic!("unexpected {other:?}"),
    }
    // An empty row sums to zero: there is no implicit terminal state.
    let e = csr(
        2,
        2,
        vec![0, 0, 2, 3, 5],
        vec![0, 1, 1, 0, 1],
        vec![0.2, 0.8, 1.0, 0.5, 0.5],
    )
    .unwrap_err();
    assert!(matches!(e, MdpError::RowNotStochastic { state: 0, action: 0, sum, .. } if sum == 0.0));
    assert!(e.to_string().contains("self-loop"), "{e}");
    // The tolerance is 1e-9; an error that large is rounding, said so.
    let mut near = v.clone();
    near[2] += 5e-10;
    assert!(csr(2, 2, p.clone(), i.clone(), near).is_ok());
    let mut off = v.clone();
    off[2] += 2e-9;
    let e = csr(2, 2, p.clone(), i.clone(), off).unwrap_err();
    assert!(matches!(e, MdpError::RowNotStochastic { .. }));
    assert!(e.to_string().contains("off by rounding only"), "{e}");
    let mut far = v.clone();
    far[2] = 0.5;
    let e = csr(2, 2, p, i, far).unwrap_err();
    assert!(
        e.to_string().contains("the distribution P(. | s, a)"),
        "{e}"
    );
}

#[test]
fn first_bad_row_is_reported_whatever_the_thread_count() {
    // Many bad rows: the error names the lowest one, deterministically.
    let n = 20_000;
    let mut values = vec![1.0; n];
    for r in (5_000..n).step_by(3) {
        values[r] = 0.5;
    }
    let build = || {
        Transition::from_csr(
            n,
            1,
            (0..=n).collect(),
            (0..n as u32).collect(),
            values.clone(),
        )
    };
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let e = pool.install(build).unwrap_err();
        assert!(
            matches!(
                e,
                MdpError::RowNotStochastic {
                    state: 5_000,
                    action: 0,
                    ..
                }
            ),
            "{e}"
        );
    }
}

#[test]
fn builder_errors() {
    let mut b = TransitionBuilder::new(2, 2);
    assert!(matches!(
        b.add(2, 0, 0, 1.0).unwrap_err(),
        MdpError::StateOutOfRange { state: 2, .. }
    ));
    assert!(matches!(
        b.add(0, 0, 5, 1.0).unwrap_err(),
        MdpError::StateOutOfRange { state: 5, .. }
    ));
    assert!(matches!(
        b.add(0, 2, 0, 1.0).unwrap_err(),
        MdpError::ActionOutOfRange { action: 2, .. }
    ));
    // A row never filled sums to 0.
    b.add(0, 0, 0, 1.0).unwrap();
    assert!(matches!(
        b.build().unwrap_err(),
        MdpError::RowNotStochastic {
            state: 0,
            action: 1,
            ..
        }
    ));
}

#[test]
fn feature_errors() {
    let e = Features::dense(Support::State, 2, 3, vec![0.0; 5]).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeatureStorage {
            rows: 2,
            n_features: 3,
            expected: 6,
            found: 5
        }
    ));
    let e = Features::dense(
        Support::State,
        2,
        3,
        vec![0.0, 0.0, 0.0, 0.0, f64::NAN, 0.0],
    )
    .unwrap_err();
    assert!(matches!(
        e,
        MdpError::BadFeatureValue {
            row: 1,
            feature: 1,
            ..
        }
    ));
    let e = Features::sparse_binary(Support::State, 3, vec![0, 1, 2], vec![0, 3]).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeatureOutOfRange {
            row: 1,
            feature: 3,
            n_features: 3
        }
    ));
    let e = Features::sparse_binary(Support::State, 3, vec![0, 2], vec![2, 1]).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeaturesNotSorted {
            row: 0,
            position: 1,
            previous: 2,
            next: 1
        }
    ));
    let e = Features::sparse_binary(Support::State, 3, vec![0, 2, 1], vec![0, 1]).unwrap_err();
    assert!(matches!(e, MdpError::IndptrNotMonotone { row: 1, .. }));
    let e = Features::sparse_binary(Support::State, 3, vec![0, 1], vec![0, 1]).unwrap_err();
    assert!(matches!(e, MdpError::IndptrEnd { last: 1, nnz: 2 }));
    let e = Features::sparse_binary(Support::State, 3, vec![], vec![]).unwrap_err();
    assert!(matches!(e, MdpError::IndptrLength { .. }));
    let e = Features::sparse_binary_from_rows(Support::State, 2, &[vec![4u32]]).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeatureOutOfRange {
            row: 0,
            feature: 4,
            ..
        }
    ));

    let f = Features::dense(Support::State, 3, 2, vec![0.0; 6]).unwrap();
    let e = f.check_weights("weights", &[1.0]).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeatureCount {
            expected: 2,
            found: 1,
            ..
        }
    ));
    let e = f
        .check_weights("weights", &[1.0, f64::INFINITY])
        .unwrap_err();
    assert!(matches!(e, MdpError::NotFinite { index: 1, .. }));
    // Rows must match the model: 3 rows per state is right for 3 states,
    // wrong for per-state-action features or another model.
    let (p, i, v) = good();
    let t = Transition::from_csr(2, 2, p, i, v).unwrap();
    let e = Mdp::new(t.clone(), f).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeatureRows {
            expected: 2,
            found: 3,
            support: "per-state",
            ..
        }
    ));
    let fsa = Features::dense(Support::StateAction, 2, 1, vec![0.0; 2]).unwrap();
    let e = Mdp::new(t, fsa).unwrap_err();
    assert!(matches!(
        e,
        MdpError::FeatureRows {
            expected: 4,
            found: 2,
            ..
        }
    ));
}

#[test]
fn dataset_and_start_errors() {
    let tr = |s: Vec<u32>, a: Vec<u32>| Trajectory::new(s, a);
    let check = |t: Vec<Trajectory>| Dataset::new(t, 3, 2).unwrap_err();
    assert!(matches!(check(vec![]), MdpError::Empty { what: "dataset" }));
    assert!(matches!(
        check(vec![tr(vec![0, 1], vec![0, 1]), tr(vec![0, 1], vec![0])]),
        MdpError::TrajectoryLengths {
            trajectory: 1,
            states: 2,
            actions: 1
        }
    ));
    assert!(matches!(
        check(vec![tr(vec![], vec![])]),
        MdpError::EmptyTrajectory { trajectory: 0 }
    ));
    let e = check(vec![tr(vec![0, 3], vec![0, 1])]);
    assert!(matches!(
        e,
        MdpError::StateOutOfRange {
            state: 3,
            n_states: 3,
            ..
        }
    ));
    assert!(e.to_string().contains("trajectory 0, step 1"), "{e}");
    assert!(matches!(
        check(vec![tr(vec![0], vec![2])]),
        MdpError::ActionOutOfRange { action: 2, .. }
    ));
    let ragged =
        Dataset::new(vec![tr(vec![0, 1], vec![0, 0]), tr(vec![1], vec![1])], 3, 2).unwrap();
    assert!(matches!(
        ragged.horizon().unwrap_err(),
        MdpError::RaggedDataset {
            trajectory: 1,
            expected: 2,
            found: 1
        }
    ));

    assert!(matches!(
        StartDistribution::new(vec![0.5, 0.5], 3).unwrap_err(),
        MdpError::Length {
            expected: 3,
            found: 2,
            ..
        }
    ));
    assert!(matches!(
        StartDistribution::new(vec![0.5, -0.1, 0.6], 3).unwrap_err(),
        MdpError::BadStartMass { state: 1, .. }
    ));
    assert!(matches!(
        StartDistribution::new(vec![0.5, f64::NAN, 0.5], 3).unwrap_err(),
        MdpError::BadStartMass { state: 1, .. }
    ));
    assert!(matches!(
        StartDistribution::new(vec![0.5, 0.2, 0.2], 3).unwrap_err(),
        MdpError::StartNotNormalised { .. }
    ));
    assert!(matches!(
        StartDistribution::from_states(&[], 3).unwrap_err(),
        MdpError::Empty { .. }
    ));
    assert!(matches!(
        StartDistribution::from_states(&[0, 9], 3).unwrap_err(),
        MdpError::StateOutOfRange { state: 9, .. }
    ));
}

#[test]
fn empirical_expectations_and_start_distribution_by_hand() {
    // Features per state-action: phi(s, a) = one-hot of a, 2 features.
    let phi = Features::dense(
        Support::StateAction,
        6,
        2,
        vec![1., 0., 0., 1., 1., 0., 0., 1., 1., 0., 0., 1.],
    )
    .unwrap();
    let data = Dataset::new(
        vec![
            Trajectory::new(vec![0, 1, 2], vec![0, 1, 1]),
            Trajectory::new(vec![2, 2, 2], vec![0, 0, 0]),
        ],
        3,
        2,
    )
    .unwrap();
    // Undiscounted: action 0 taken 1 + 3 times, action 1 twice, over N = 2.
    assert_eq!(
        data.feature_expectations(&phi, 3, 2, 1.0).unwrap(),
        vec![2.0, 1.0]
    );
    // gamma = 0.5: tau 1 gives (1, 0.5 + 0.25), tau 2 gives (1.75, 0).
    assert_eq!(
        data.feature_expectations(&phi, 3, 2, 0.5).unwrap(),
        vec![1.375, 0.375]
    );
    assert_eq!(data.start_distribution(3).probs(), &[0.5, 0.0, 0.5]);
    assert_eq!(data.horizon().unwrap(), 3);
    let e = data.feature_expectations(&phi, 4, 2, 1.0).unwrap_err();
    assert!(matches!(e, MdpError::FeatureRows { .. }));
}

#[cfg(feature = "serde")]
#[test]
fn model_file_round_trips_and_refuses_corruption() {
    let dir = std::env::temp_dir().join(format!("mdp-core-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for dense in [false, true] {
        let mut spec = SyntheticMdp::small(40, 3, 5, 11);
        spec.dense_features = dense;
        let mdp = spec.build().unwrap();
        let path = dir.join(format!("m{dense}.irlf"));
        mdp.save(&path).unwrap();
        assert_eq!(Mdp::load(&path).unwrap(), mdp);

        let bytes = std::fs::read(&path).unwrap();
        let origin = std::path::Path::new("x");
        // Truncated anywhere: header or payload.
        for cut in [0, 5, 27, bytes.len() / 2, bytes.len() - 1] {
            let e = Mdp::from_bytes(&bytes[..cut], origin).unwrap_err();
            assert!(matches!(e, MdpError::Decode { .. }), "cut {cut}: {e}");
        }
        // A flipped payload byte is caught by the checksum.
        let mut flipped = bytes.clone();
        let k = bytes.len() - 10;
        flipped[k] ^= 0x40;
        assert!(matches!(
            Mdp::from_bytes(&flipped, origin).unwrap_err(),
            MdpError::Decode { .. }
        ));
        let mut magic = bytes.clone();
        magic[0] = b'X';
        assert!(matches!(
            Mdp::from_bytes(&magic, origin).unwrap_err(),
            MdpError::Decode { .. }
        ));
        let mut version = bytes.clone();
        version[8] = 99;
        assert!(matches!(
            Mdp::from_bytes(&version, origin).unwrap_err(),
            MdpError::FormatVersion { found: 99, .. }
        ));
    }
    let e = Mdp::load(dir.join("missing.irlf")).unwrap_err();
    assert!(matches!(e, MdpError::Io { .. }));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(feature = "serde")]
#[test]
fn serde_json_refuses_an_invalid_transition() {
    // Deserialisation validates: a row that does not sum to one is refused.
    let json = r#"{"n_states":1,"n_actions":1,"indptr":[0,1],"indices":[0],"values":[0.5]}"#;
    let e = serde_json::from_str::<Transition>(json).unwrap_err();
    assert!(e.to_string().contains("sums to 0.5"), "{e}");
    let ok = r#"{"n_states":1,"n_actions":1,"indptr":[0,1],"indices":[0],"values":[1.0]}"#;
    assert!(serde_json::from_str::<Transition>(ok).is_ok());
}

#[test]
fn errors_are_send_sync_and_messages_are_lowercase() {
    fn assert_send_sync<T: Send + Sync + 'static>() {}
    assert_send_sync::<MdpError>();
    let e = MdpError::Empty { what: "dataset" };
    let msg = e.to_string();
    assert!(msg.chars().next().unwrap().is_lowercase() && !msg.ends_with('.'));
}

#[test]
fn synthetic_paper_scale_shape_without_building() {
    let s = SyntheticMdp::paper_scale(1);
    assert_eq!(
        (
            s.n_states,
            s.n_actions,
            s.successors,
            s.n_features,
            s.active_features
        ),
        (837_808, 9, 4, 1401, 8)
    );
    // A mid-sized one is built and is stochastic by construction (validated).
    let m = SyntheticMdp {
        n_states: 10_000,
        dense_features: false,
        ..SyntheticMdp::paper_scale(3)
    }
    .build()
    .unwrap();
    assert_eq!(m.transition().nnz(), 10_000 * 9 * 4);
    assert!(m.features().is_sparse());
}

#[test]
fn compact_transition_is_the_rounded_model() {
    use mdp_core::{CompactTransition, Dynamics};
    let mdp = SyntheticMdp::small(400, 6, 3, 17).build().unwrap();
    let t = mdp.transition();
    let c = CompactTransition::from_transition(t).unwrap();
    assert_eq!((c.n_states(), c.n_actions(), c.nnz()), (400, 6, t.nnz()));
    // 4 + 4 bytes per entry and 4 per row pointer, against 4 + 8 and 8.
    assert_eq!(c.memory_bytes(), t.nnz() * 8 + (400 * 6 + 1) * 4);
    assert_eq!(c.sweep_bytes(), c.memory_bytes());
    let mut worst: f64 = 0.0;
    for s in 0..400 {
        for a in 0..6 {
            let (ti, tv) = t.row(s, a);
            let (ci, cv) = c.row(s, a);
            assert_eq!(ti, ci);
            for (&p, &q) in tv.iter().zip(cv) {
                assert_eq!(q, p as f32);
                // Round to nearest: within half an f32 ulp, 2^-24 relative.
                assert!((f64::from(q) - p).abs() <= p * 2f64.powi(-24));
            }
            let sum: f64 = cv.iter().map(|&q| f64::from(q)).sum();
            worst = worst.max((sum - 1.0).abs());
        }
    }
    assert_eq!(c.max_row_error(), worst);
    assert!(worst > 0.0 && worst < 2.4e-7, "{worst:e}");
    // Cost splitting sees the same structure.
    assert_eq!(c.work_before(123), t.work_before(123));
}

#[test]
fn compact_operators_agree_with_the_exact_ones() {
    use mdp_core::{CompactTransition, Dynamics};
    let mdp = SyntheticMdp::small(300, 4, 3, 8).build().unwrap();
    let t = mdp.transition();
    let c = CompactTransition::from_transition(t).unwrap();
    let v: Vec<f64> = (0..300).map(|s| ((s * 13) % 29) as f64 - 14.0).collect();
    let (mut pv_t, mut pv_c) = (vec![0.0; 300 * 4], vec![0.0; 300 * 4]);
    t.expected_next(&v, 0..300, &mut pv_t);
    c.expected_next(&v, 0..300, &mut pv_c);
    for (a, b) in pv_t.iter().zip(&pv_c) {
        // |P v - P' v| <= max|v| * sum|P - P'| <= 14 * 2^-24 per row.
        assert!((a - b).abs() <= 14.0 * 2f64.powi(-24) + 1e-12, "{a} vs {b}");
    }
    // Two distributions side by side, over a sub-range of states.
    let mass: Vec<f64> = (0..100 * 4 * 2).map(|k| (k % 7) as f64 * 0.01).collect();
    let (mut out_t, mut out_c) = (vec![0.0; 600], vec![0.0; 600]);
    t.push(100..200, &mass, 2, &mut out_t);
    c.push(100..200, &mass, 2, &mut out_c);
    let total: f64 = mass.iter().sum();
    for (a, b) in out_t.iter().zip(&out_c) {
        assert!((a - b).abs() <= total * 2f64.powi(-24), "{a} vs {b}");
    }
    // Mass is conserved up to the rounding of each row.
    let pushed: f64 = out_c.iter().sum();
    assert!((pushed - total).abs() <= total * c.max_row_error() + 1e-12);
}

#[test]
fn push_reports_exactly_the_span_it_wrote() {
    use mdp_core::{CompactTransition, Dynamics};
    let mdp = SyntheticMdp {
        successor_window: Some(20),
        ..SyntheticMdp::small(500, 3, 2, 5)
    }
    .build()
    .unwrap();
    let t = mdp.transition();
    let c = CompactTransition::from_transition(t).unwrap();
    for (states, n_dists) in [(100..140, 1), (0..500, 2), (230..260, 3), (480..500, 5)] {
        let rows = states.len() * 3;
        // Mass on every third row only, so some rows are skipped.
        let mass: Vec<f64> = (0..rows * n_dists)
            .map(|k| if (k / n_dists) % 3 == 0 { 0.25 } else { 0.0 })
            .collect();
        for d in [t as &dyn Dynamics, &c as &dyn Dynamics] {
            let mut out = vec![0.0; 500 * n_dists];
            let span = d.push(states.clone(), &mass, n_dists, &mut out);
            let written: Vec<usize> = (0..500)
                .filter(|&s| {
                    out[s * n_dists..(s + 1) * n_dists]
                        .iter()
                        .any(|&x| x != 0.0)
                })
                .collect();
            assert_eq!(span.start, written[0], "{states:?}");
            assert_eq!(span.end, written[written.len() - 1] + 1, "{states:?}");
        }
    }
    // No mass: nothing written, an empty span.
    let mut out = vec![0.0; 500];
    assert!(t.push(0..10, &[0.0; 30], 1, &mut out).is_empty());
    assert!(out.iter().all(|&x| x == 0.0));
}

#[test]
fn the_policy_push_is_spread_then_push_bit_for_bit() {
    // The CSR types push each row's mass as they compute it; the trait's
    // default stores it with `spread_mass` first. Same bits, same span, for
    // 1 to 5 distributions, with states and rows that carry no mass.
    use mdp_core::{spread_mass, CompactTransition, Dynamics};
    let mdp = SyntheticMdp {
        successor_window: Some(20),
        ..SyntheticMdp::small(400, 3, 2, 11)
    }
    .build()
    .unwrap();
    let t = mdp.transition();
    let c = CompactTransition::from_transition(t).unwrap();
    let (f, _) = factored_models().remove(0);
    // With the conservation tolerance of the push (the factored partial
    // push is staged before `finish_push`, so its sum is not checked).
    let models: [(&dyn Dynamics, Option<f64>); 3] = [
        (t, Some(1e-12)),
        (&c, Some(c.max_row_error() + 1e-12)),
        (&f, None),
    ];
    for (d, tolerance) in models {
        let (s_n, a_n) = (d.n_states(), d.n_actions());
        for (n_dists, states) in [
            (1, 0..s_n),
            (2, 10..70),
            (3, 0..s_n / 2),
            (4, 5..6),
            (5, 30..90),
        ] {
            let k = states.len();
            // Every fourth state without mass, every third action with none.
            let dist: Vec<f64> = noise(k * n_dists, 3 + n_dists as u64, 1.0)
                .iter()
                .enumerate()
                .map(|(i, x)| if (i / n_dists) % 4 == 1 { 0.0 } else { x.abs() })
                .collect();
            let pi: Vec<f64> = noise(k * a_n, 17, 1.0)
                .iter()
                .enumerate()
                .map(|(i, x)| if i % 3 == 2 { 0.0 } else { x.abs() })
                .collect();
            let mut mass = vec![0.0; k * a_n * n_dists];
            spread_mass(&dist, &pi, a_n, n_dists, &mut mass);
            let mut want = vec![0.0; s_n * n_dists];
            let want_span = d.push_partial(states.clone(), &mass, n_dists, &mut want);
            let mut scratch = vec![f64::NAN; k * a_n * n_dists];
            let mut got = vec![0.0; s_n * n_dists];
            let got_span =
                d.push_policy_partial(states.clone(), &dist, &pi, n_dists, &mut scratch, &mut got);
            assert_eq!(
                got_span, want_span,
                "{n_dists} distributions, states {states:?}"
            );
            for (a, b) in got.iter().zip(&want) {
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "{n_dists} distributions, states {states:?}"
                );
            }
            // And the mass is what `d` times `pi` says.
            let total: f64 = (0..k)
                .map(|i| {
                    (0..a_n).map(|a| pi[i * a_n + a]).sum::<f64>()
                        * (0..n_dists).map(|m| dist[i * n_dists + m]).sum::<f64>()
                })
                .sum();
            if let Some(tol) = tolerance {
                let pushed: f64 = got.iter().sum();
                assert!(
                    (pushed - total).abs() <= tol * total.max(1.0),
                    "{pushed} vs {total}"
                );
            }
        }
    }
}

/// A seeded vector of `n` values in `[-scale, scale]` (a small LCG; the
/// tests need variety, not quality).
fn noise(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut x = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * scale
        })
        .collect()
}

/// The two factored models of the tests: a 5 x 5 robot grid times a
/// 5 x 5 x 2 person space, and a 9 x 7 grid times 6 x 5 x 16.
fn factored_models() -> Vec<(mdp_core::FactoredTransition, Features)> {
    use mdp_core::SyntheticFactored;
    let larger = SyntheticFactored {
        grid: (9, 7),
        passive: (6, 5, 16),
        n_features: 30,
        active: (3, 6),
        seed: 11,
    };
    vec![
        SyntheticFactored::small(3).build().unwrap(),
        larger.build().unwrap(),
    ]
}

fn assert_close(a: &[f64], b: &[f64], rel: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= rel * scale,
            "{what}[{i}]: {x} vs {y} (scale {scale})"
        );
    }
}

#[test]
fn factored_operators_equal_their_csr() {
    use mdp_core::{Dynamics, Par};
    for (f, _) in factored_models() {
        let csr = f.to_csr().unwrap();
        let (s_n, a_n) = (f.n_states(), f.n_actions());
        assert_eq!((csr.n_states(), csr.n_actions()), (s_n, a_n));
        assert_eq!(csr.nnz(), f.nnz_equivalent());
        assert_eq!(csr.memory_bytes(), f.csr_equivalent_bytes());
        assert_eq!(
            f.nnz_equivalent(),
            f.factor_nnz()[0] * f.factor_nnz()[1],
            "every (c, p, a) row has nnz_C(c, a) * nnz_P(p) entries"
        );
        assert!(f.memory_bytes() < csr.memory_bytes() / 10);
        let [n_c, n_p] = f.factor_states();
        assert_eq!(n_c * n_p, s_n);
        // Entries of the product are products of the factors' entries.
        for &(s, a) in &[(0, 0), (s_n / 2, 3), (s_n - 1, 8)] {
            let (idx, val) = csr.row(s, a);
            for (&j, &p) in idx.iter().zip(val) {
                assert_eq!(f.prob(s, a, j as usize), p);
            }
        }

        // Backup over the whole model and over ragged sub-ranges that
        // cross controlled-state boundaries.
        let v = noise(s_n, 1, 10.0);
        for states in [0..s_n, 3..n_p + 5, s_n - 7..s_n] {
            let rows = states.len() * a_n;
            let (mut want, mut plain, mut prepared) =
                (vec![0.0; rows], vec![0.0; rows], vec![0.0; rows]);
            csr.expected_next(&v, states.clone(), &mut want);
            f.expected_next(&v, states.clone(), &mut plain);
            let mut work = Vec::new();
            let input = f.prepare_backup(&v, &mut work, Par::Rayon);
            assert_eq!(input.prepared().len(), s_n);
            f.expected_next_prepared(&input, states.clone(), &mut prepared);
            assert_close(&plain, &want, 1e-13, "backup");
            // Both factored paths sum in the same order.
            assert_eq!(plain, prepared, "prepared and plain backups differ");
        }
        // Runs of 8 states within one controlled state, as the planner's
        // sub-blocks call it (the path that keeps a run in registers).
        let mut work = Vec::new();
        let input = f.prepare_backup(&v, &mut work, Par::Seq);
        let mut eights = 0;
        for s0 in (0..s_n - 8).step_by(8) {
            if s0 / n_p != (s0 + 7) / n_p {
                continue;
            }
            eights += 1;
            let (mut plain, mut prepared) = (vec![0.0; 8 * a_n], vec![0.0; 8 * a_n]);
            f.expected_next(&v, s0..s0 + 8, &mut plain);
            f.expected_next_prepared(&input, s0..s0 + 8, &mut prepared);
            assert_eq!(plain, prepared, "run of 8 from state {s0}");
        }
        assert!(eights > s_n / 16, "{eights} runs of 8");

        // The action-major backup: the transposed values, the same bits, on
        // runs of 8 within and across controlled states, ragged ranges, with
        // and without a prepared `U`; and the trait's default (the CSR's),
        // which transposes `expected_next_prepared`.
        assert!(f.backs_up_action_major() && !csr.backs_up_action_major());
        let plain_input = mdp_core::BackupInput::plain(&v);
        let transposed = |rows: &[f64], n: usize| -> Vec<f64> {
            (0..n * a_n).map(|j| rows[(j % n) * a_n + j / n]).collect()
        };
        for states in [
            0..8,
            n_p - 3..n_p + 5,
            8..24,
            3..n_p + 5,
            s_n - 7..s_n,
            0..s_n,
        ] {
            let n = states.len();
            for (inp, what) in [(&input, "prepared"), (&plain_input, "plain")] {
                let mut rows = vec![0.0; n * a_n];
                f.expected_next_prepared(inp, states.clone(), &mut rows);
                let mut cols = vec![f64::NAN; n * a_n];
                f.expected_next_action_major(inp, states.clone(), &mut cols);
                assert_eq!(cols, transposed(&rows, n), "{what} {states:?}");
            }
            let mut rows = vec![0.0; n * a_n];
            csr.expected_next(&v, states.clone(), &mut rows);
            let mut cols = vec![f64::NAN; n * a_n];
            csr.expected_next_action_major(&plain_input, states.clone(), &mut cols);
            assert_eq!(cols, transposed(&rows, n), "CSR {states:?}");
        }

        // Push of 1-3 distributions: directly, and in two stages over
        // blocks summed in order (as the forward pass does).
        for n in 1..=3 {
            let mass: Vec<f64> = noise(s_n * a_n * n, 7 + n as u64, 1.0)
                .into_iter()
                .enumerate()
                .map(|(k, x)| if k % 5 == 0 { 0.0 } else { x.abs() })
                .collect();
            let mut want = vec![0.0; s_n * n];
            csr.push(0..s_n, &mass, n, &mut want);
            let mut direct = vec![0.0; s_n * n];
            f.push(0..s_n, &mass, n, &mut direct);
            assert_close(&direct, &want, 1e-13, "push");
            let mut staged = vec![0.0; s_n * n];
            for lo in (0..s_n).step_by(97) {
                let hi = (lo + 97).min(s_n);
                let mut part = vec![0.0; s_n * n];
                let span = f.push_partial(lo..hi, &mass[lo * a_n * n..hi * a_n * n], n, &mut part);
                for (j, x) in part.iter().enumerate() {
                    if *x != 0.0 {
                        assert!(span.contains(&(j / n)), "partial push outside its span");
                    }
                }
                for (y, x) in staged.iter_mut().zip(&part) {
                    *y += x;
                }
            }
            let mut work = Vec::new();
            f.finish_push(&mut staged, n, &mut work, Par::Rayon);
            assert_close(&staged, &want, 1e-13, "two-stage push");
        }

        // The adjoint identity <P v, m> = <v, P^T m>.
        let m = noise(s_n * a_n, 5, 1.0);
        let mut pv = vec![0.0; s_n * a_n];
        f.expected_next(&v, 0..s_n, &mut pv);
        let mut ptm = vec![0.0; s_n];
        f.push(0..s_n, &m, 1, &mut ptm);
        let lhs: f64 = pv.iter().zip(&m).map(|(a, b)| a * b).sum();
        let rhs: f64 = ptm.iter().zip(&v).map(|(a, b)| a * b).sum();
        assert!(
            (lhs - rhs).abs() <= 1e-12 * lhs.abs().max(1.0),
            "{lhs} vs {rhs}"
        );
    }
}

#[test]
fn factored_push_of_several_distributions_is_each_pushed_alone_bit_for_bit() {
    // Each distribution's outputs are the same sums in the same order
    // whether it is pushed alone or beside others: 2-4 take the kernels
    // specialised by count, 5 the general loop.
    use mdp_core::{Dynamics, Par};
    for (f, _) in factored_models() {
        let (s_n, a_n) = (f.n_states(), f.n_actions());
        for n in 2..=5 {
            let mass: Vec<f64> = noise(s_n * a_n * n, 20 + n as u64, 1.0)
                .into_iter()
                .enumerate()
                .map(|(k, x)| if k % 7 == 0 { 0.0 } else { x.abs() })
                .collect();
            let two_stage = |mass: &[f64], n: usize| {
                let mut staged = vec![0.0; s_n * n];
                for lo in (0..s_n).step_by(61) {
                    let hi = (lo + 61).min(s_n);
                    f.push_partial(lo..hi, &mass[lo * a_n * n..hi * a_n * n], n, &mut staged);
                }
                f.finish_push(&mut staged, n, &mut Vec::new(), Par::Seq);
                staged
            };
            let all = two_stage(&mass, n);
            for m in 0..n {
                let alone: Vec<f64> = mass.iter().skip(m).step_by(n).copied().collect();
                let want = two_stage(&alone, 1);
                let got: Vec<f64> = all.iter().skip(m).step_by(n).copied().collect();
                assert_eq!(got, want, "distribution {m} of {n}");
            }
        }
    }
}

#[test]
fn factored_policy_pushes_equal_spreading_then_pushing_bit_for_bit() {
    // The factored model writes a block's mass action-major and updates the
    // occupancy as it goes; the outputs, the occupancy and the spans must be
    // the bits of spreading the mass row-major, adding it, and pushing it.
    use mdp_core::{spread_mass, Dynamics};
    for (f, _) in factored_models() {
        let (s_n, a_n) = (f.n_states(), f.n_actions());
        for n in 1..=5 {
            // Some states without mass (whole runs of them at the start),
            // so that skipped runs are compared too.
            let d: Vec<f64> = noise(s_n * n, 40 + n as u64, 1.0)
                .into_iter()
                .enumerate()
                .map(|(k, x)| {
                    if k < 2 * n * 37 || k % 5 == 0 {
                        0.0
                    } else {
                        x.abs()
                    }
                })
                .collect();
            let pi: Vec<f64> = noise(s_n * a_n, 50 + n as u64, 1.0)
                .into_iter()
                .map(|x| if x < -0.8 { 0.0 } else { x.abs() })
                .collect();
            let g = 0.7;
            let (mut out_a, mut out_b) = (vec![0.0; s_n * n], vec![0.0; s_n * n]);
            let (mut occ_a, mut occ_b) = (vec![0.25; s_n * a_n * n], vec![0.25; s_n * a_n * n]);
            let mut out_c = vec![0.0; s_n * n];
            for lo in (0..s_n).step_by(53) {
                let hi = (lo + 53).min(s_n);
                let (dk, pk) = (&d[lo * n..hi * n], &pi[lo * a_n..hi * a_n]);
                let rows = (hi - lo) * a_n * n;
                let mut mass = vec![0.0; rows];
                spread_mass(dk, pk, a_n, n, &mut mass);
                for (o, &x) in occ_a[lo * a_n * n..hi * a_n * n].iter_mut().zip(&mass) {
                    *o += g * x;
                }
                let want = f.push_partial(lo..hi, &mass, n, &mut out_a);
                let mut scratch = vec![f64::NAN; rows];
                let got = f.push_policy_occupancy_partial(
                    lo..hi,
                    dk,
                    pk,
                    n,
                    g,
                    &mut occ_b[lo * a_n * n..hi * a_n * n],
                    &mut scratch,
                    &mut out_b,
                );
                assert_eq!(got, want, "span of block {lo}, {n} distributions");
                let mut scratch = vec![f64::NAN; rows];
                let got = f.push_policy_partial(lo..hi, dk, pk, n, &mut scratch, &mut out_c);
                assert_eq!(got, want, "span of block {lo}, {n} distributions");
            }
            assert!(out_a.iter().any(|&x| x > 0.0));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&out_b), bits(&out_a), "{n} distributions");
            assert_eq!(bits(&out_c), bits(&out_a), "{n} distributions");
            assert_eq!(bits(&occ_b), bits(&occ_a), "{n} distributions");
        }
    }
}

#[test]
fn factored_push_reports_exactly_the_span_it_wrote() {
    use mdp_core::Dynamics;
    let (f, _) = mdp_core::SyntheticFactored::small(9).build().unwrap();
    let (s_n, a_n) = (f.n_states(), f.n_actions());
    for states in [0..40, 300..420, s_n - 30..s_n] {
        let mass = vec![0.5; states.len() * a_n];
        let mut out = vec![0.0; s_n];
        let span = f.push(states.clone(), &mass, 1, &mut out);
        let written: Vec<usize> = (0..s_n).filter(|&s| out[s] != 0.0).collect();
        assert_eq!(span, written[0]..written[written.len() - 1] + 1);
        let mut part = vec![0.0; s_n];
        let span = f.push_partial(states.clone(), &mass, 1, &mut part);
        let written: Vec<usize> = (0..s_n).filter(|&s| part[s] != 0.0).collect();
        assert_eq!(span, written[0]..written[written.len() - 1] + 1);
    }
    let mut out = vec![0.0; s_n];
    assert!(f.push(0..10, &vec![0.0; 10 * a_n], 1, &mut out).is_empty());
}

#[test]
fn factored_stages_same_bits_for_any_thread_count() {
    use mdp_core::{Dynamics, Par};
    let (f, _) = factored_models().pop().unwrap();
    let s_n = f.n_states();
    let v = noise(s_n, 3, 5.0);
    let w: Vec<f64> = noise(s_n * 2, 4, 1.0).iter().map(|x| x.abs()).collect();
    let run = |par: Par| {
        let mut work = Vec::new();
        let u = f.prepare_backup(&v, &mut work, par).prepared().to_vec();
        let mut staged = w.clone();
        f.finish_push(&mut staged, 2, &mut Vec::new(), par);
        (u, staged)
    };
    let seq = run(Par::Seq);
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        assert_eq!(pool.install(|| run(Par::Rayon)), seq, "{threads} threads");
    }
}

#[test]
fn factored_sampler_draws_each_factor() {
    use mdp_core::Dynamics;
    use rand::SeedableRng;
    let (f, _) = mdp_core::SyntheticFactored::small(5).build().unwrap();
    let csr = f.to_csr().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    // A state in the middle of the robot grid with a walking person, and a
    // move: 3-4 robot outcomes times 1-6 person outcomes.
    let s = f.state(12, 2 * (2 * 5 + 2));
    let a = 1;
    let n = 200_000;
    let mut counts = std::collections::BTreeMap::new();
    for _ in 0..n {
        *counts
            .entry(f.sample_next(s, a, &mut rng))
            .or_insert(0usize) += 1;
    }
    let (idx, val) = csr.row(s, a);
    assert!(idx.len() >= 3, "{} successors", idx.len());
    assert_eq!(
        counts.keys().copied().collect::<Vec<_>>(),
        idx.iter().map(|&j| j as usize).collect::<Vec<_>>(),
        "only successors are drawn, and every one is"
    );
    for (&j, &p) in idx.iter().zip(val) {
        let freq = counts[&(j as usize)] as f64 / n as f64;
        let sd = (p * (1.0 - p) / n as f64).sqrt();
        assert!((freq - p).abs() < 5.0 * sd, "successor {j}: {freq} vs {p}");
    }
    // A CSR model draws from the same row with one uniform per draw.
    let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let mut r2 = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let u: f64 = rand::Rng::random(&mut r2);
    let mut acc = 0.0;
    let want = idx[val
        .iter()
        .position(|&p| {
            acc += p;
            u < acc
        })
        .unwrap_or(idx.len() - 1)];
    assert_eq!(csr.sample_next(s, a, &mut r1), want as usize);
}

#[test]
fn malformed_factors_are_refused_with_typed_errors() {
    use mdp_core::{Factor, FactorCsr, FactoredTransition};
    // Controlled: 2 cells x 2 actions; passive: 2 states x 1 action.
    let controlled = || FactorCsr {
        n_states: 2,
        n_actions: 2,
        indptr: vec![0, 1, 2, 3, 4],
        indices: vec![0, 1, 1, 0],
        values: vec![1.0; 4],
    };
    let passive = || FactorCsr {
        n_states: 2,
        n_actions: 1,
        indptr: vec![0, 2, 3],
        indices: vec![0, 1, 1],
        values: vec![0.25, 0.75, 1.0],
    };
    assert!(FactoredTransition::from_csr(controlled(), passive()).is_ok());

    let mut c = controlled();
    c.values[3] = 0.5;
    let e = FactoredTransition::from_csr(c, passive()).unwrap_err();
    let msg = e.to_string();
    match e {
        MdpError::InFactor { factor, source } => {
            assert_eq!(factor, Factor::Controlled);
            assert!(matches!(
                *source,
                MdpError::RowNotStochastic {
                    state: 1,
                    action: 1,
                    sum,
                    ..
                } if sum == 0.5
            ));
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(
        msg.starts_with("controlled factor P_C(c' | c, a): "),
        "{msg}"
    );
    assert!(msg.contains("(state 1, action 1) sums to 0.5"), "{msg}");

    let mut p = passive();
    p.values[0] = f64::NAN;
    let e = FactoredTransition::from_csr(controlled(), p).unwrap_err();
    assert!(
        matches!(&e, MdpError::InFactor { factor: Factor::Passive, source }
            if matches!(**source, MdpError::BadProbability { state: 0, successor: 0, .. })),
        "{e:?}"
    );
    assert!(e.to_string().starts_with("passive factor P_P(p' | p): "));

    let mut p = passive();
    p.indices[2] = 2;
    let e = FactoredTransition::from_csr(controlled(), p).unwrap_err();
    assert!(
        matches!(&e, MdpError::InFactor { factor: Factor::Passive, source }
            if matches!(**source, MdpError::SuccessorOutOfRange { state: 1, successor: 2, .. })),
        "{e:?}"
    );

    let mut c = controlled();
    c.indices[0] = 1;
    c.indices[1] = 0;
    c.indptr = vec![0, 2, 2, 3, 4];
    c.values = vec![0.5, 0.5, 1.0, 1.0];
    let e = FactoredTransition::from_csr(c, passive()).unwrap_err();
    assert!(
        matches!(&e, MdpError::InFactor { factor: Factor::Controlled, source }
            if matches!(**source, MdpError::SuccessorsNotSorted { .. })),
        "{e:?}"
    );

    let mut c = controlled();
    c.indptr.pop();
    let e = FactoredTransition::from_csr(c, passive()).unwrap_err();
    assert!(
        matches!(&e, MdpError::InFactor { factor: Factor::Controlled, source }
            if matches!(**source, MdpError::IndptrLength { expected: 5, found: 4 })),
        "{e:?}"
    );

    let e = FactoredTransition::from_csr(
        controlled(),
        FactorCsr {
            n_states: 0,
            n_actions: 1,
            indptr: vec![0],
            indices: vec![],
            values: vec![],
        },
    )
    .unwrap_err();
    assert!(
        matches!(&e, MdpError::InFactor { factor: Factor::Passive, source }
            if matches!(**source, MdpError::EmptyModel { .. })),
        "{e:?}"
    );

    let mut p = passive();
    p.n_actions = 2;
    let e = FactoredTransition::from_csr(controlled(), p).unwrap_err();
    assert!(matches!(e, MdpError::PassiveFactorActions { n_actions: 2 }));
    assert!(e.to_string().contains("exactly 1 action"));

    // A product beyond the u32 state space: 2^17 x 2^16 states.
    let big = |n: usize, a: usize| {
        Transition::from_csr(
            n,
            a,
            (0..=n * a).collect(),
            (0..n * a).map(|r| (r / a) as u32).collect(),
            vec![1.0; n * a],
        )
        .unwrap()
    };
    let e = FactoredTransition::new(big(1 << 17, 1), big(1 << 16, 1)).unwrap_err();
    assert!(matches!(e, MdpError::TooManyStates { .. }), "{e:?}");
    let e = FactoredTransition::new(big(2, 1), big(2, 2)).unwrap_err();
    assert!(matches!(e, MdpError::PassiveFactorActions { n_actions: 2 }));
}

#[test]
fn synthetic_factored_has_the_navigation_shape() {
    use mdp_core::SyntheticFactored;
    let (f, phi) = SyntheticFactored::small(4).build().unwrap();
    assert_eq!((f.n_states(), f.n_actions()), (1250, 9));
    assert_eq!(f.factor_states(), [25, 50]);
    assert_eq!(phi.support(), Support::StateAction);
    assert_eq!(phi.rows(), 1250 * 9);
    let c = f.controlled();
    for cell in 0..25 {
        // Stop stays; a move has 1-4 outcomes (fewer where a wall merges them).
        assert_eq!(c.row(cell, 8).0, &[cell as u32]);
        for a in 0..8 {
            assert!((1..=4).contains(&c.row(cell, a).0.len()));
        }
        // Away from the walls every move has 3 or 4.
        let (x, y) = (cell / 5, cell % 5);
        if (2..3).contains(&x) && (2..3).contains(&y) {
            for a in 0..8 {
                assert!((3..=4).contains(&c.row(cell, a).0.len()));
            }
        }
    }
    let p = f.passive();
    for q in 0..50 {
        let n = p.row(q, 0).0.len();
        if q % 2 == 1 {
            assert_eq!(n, 1, "a stander stays");
        } else {
            assert!((1..=6).contains(&n));
        }
    }
    let (indptr, _) = phi.sparse_parts().unwrap();
    assert!(indptr.windows(2).all(|w| (2..=4).contains(&(w[1] - w[0]))));
    let (g, phi2) = SyntheticFactored::small(4).build().unwrap();
    assert_eq!((&f, &phi), (&g, &phi2));
}

/// The two-state stay/switch model: action 0 stays, action 1 switches.
fn stay_switch() -> Transition {
    let mut b = TransitionBuilder::new(2, 2);
    for s in 0..2 {
        b.add(s, 0, s, 1.0).unwrap().add(s, 1, 1 - s, 1.0).unwrap();
    }
    b.build().unwrap()
}

#[test]
fn datasets_from_state_action_sequences_and_episodes() {
    let t = stay_switch();
    // The same data three ways: sequences, episodes without and with the
    // final state.
    let a = Dataset::from_state_actions(&[vec![(0, 1), (1, 0), (1, 1)]], &t).unwrap();
    let b = Dataset::from_episodes(&[(vec![0, 1, 1], vec![1, 0, 1])], &t).unwrap();
    let c = Dataset::from_episodes(&[(vec![0, 1, 1, 0], vec![1, 0, 1])], &t).unwrap();
    let want = Dataset::new(vec![Trajectory::new(vec![0, 1, 1], vec![1, 0, 1])], 2, 2).unwrap();
    assert_eq!((&a, &b, &c), (&want, &want, &want));

    let check = |e: MdpError, want: &str| assert_eq!(e.to_string(), want, "{e:?}");
    let none: [Vec<(usize, usize)>; 0] = [];
    assert!(matches!(
        Dataset::from_state_actions(&none, &t).unwrap_err(),
        MdpError::Empty { what: "dataset" }
    ));
    assert!(matches!(
        Dataset::from_state_actions(&[vec![(0, 1)], vec![]], &t).unwrap_err(),
        MdpError::EmptyTrajectory { trajectory: 1 }
    ));
    let e = Dataset::from_state_actions(&[vec![(0, 1), (2, 0)]], &t).unwrap_err();
    assert!(matches!(
        e,
        MdpError::StateOutOfRange {
            state: 2,
            n_states: 2,
            ..
        }
    ));
    assert!(e.to_string().contains("trajectory 0, step 1"), "{e}");
    let e = Dataset::from_state_actions(&[vec![(0, 1)], vec![(1, 5)]], &t).unwrap_err();
    assert!(matches!(
        e,
        MdpError::ActionOutOfRange {
            action: 5,
            n_actions: 2,
            ..
        }
    ));
    assert!(e.to_string().contains("trajectory 1, step 0"), "{e}");
    // An index past u32 is out of range, not wrapped.
    let e = Dataset::from_state_actions(&[vec![(1 << 32, 0)]], &t).unwrap_err();
    assert!(matches!(
        e,
        MdpError::StateOutOfRange {
            state: 4_294_967_296,
            ..
        }
    ));
    assert!(matches!(
        Dataset::from_state_actions(&[vec![(0, 0), (1, 0)]], &t).unwrap_err(),
        MdpError::ImpossibleStep {
            trajectory: 0,
            step: 0,
            state: 0,
            action: 0,
            successor: 1
        }
    ));
    // Episodes: two more states than actions, a final state out of range
    // or unreachable.
    check(
        Dataset::from_episodes(&[(vec![0, 1, 1], vec![1])], &t).unwrap_err(),
        &Dataset::new(vec![Trajectory::new(vec![0, 1, 1], vec![1])], 2, 2)
            .unwrap_err()
            .to_string(),
    );
    let e = Dataset::from_episodes(&[(vec![0, 7], vec![1])], &t).unwrap_err();
    assert!(e.to_string().contains("trajectory 0, final state"), "{e}");
    assert!(matches!(
        Dataset::from_episodes(&[(vec![0, 1], vec![1]), (vec![1, 1], vec![1])], &t).unwrap_err(),
        MdpError::ImpossibleStep {
            trajectory: 1,
            step: 0,
            state: 1,
            action: 1,
            successor: 1
        }
    ));
}
