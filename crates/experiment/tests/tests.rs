//! Smoke test of the shared protocol on a seeded random model (the domain
//! crates sit above this one): the output keys other tools read, finite
//! values, one entry per iteration, determinism.

use experiment::{run_scenario, write_outputs, Protocol, Scenario, Stat, Summary, LEARNERS};
use irl_maxent::InitialWeights;
use soft_planner::PlanSpec;

fn protocol(runs: usize, iterations: usize) -> Protocol {
    Protocol {
        runs,
        iterations,
        n_train_d: 5,
        n_train_f: 5,
        n_test: 20,
        seed: 7,
        learning_rate: Protocol::AUTHORS_LEARNING_RATE,
        initial_weights: InitialWeights::Zeros,
        lambda_fixed: Protocol::AUTHORS_LAMBDA_FIXED,
        lambda_annealed: Protocol::AUTHORS_LAMBDA_ANNEALED,
        plan: PlanSpec::time_indexed(15),
        expert_plan: PlanSpec::time_indexed(15),
        sampled_trajectories: None,
    }
}

fn scenario() -> Scenario {
    Scenario {
        name: "factory".into(),
        w_d: vec![0.1, 0.1, 0.2, 0.2, 0.4],
        w_f: vec![1.0, -0.1, 0.4, 0.0, -2.0],
    }
}

/// 512 states, 10 actions and 5 dense features, like the Factory's sizes.
fn model() -> mdp_core::Mdp {
    mdp_core::SyntheticMdp::small(512, 10, 5, 11)
        .build()
        .unwrap()
}

#[test]
fn quick_run_has_the_stable_keys_and_finite_curves() {
    let mdp = model();
    let r = run_scenario(&mdp, &scenario(), &protocol(3, 6), &|| {}).unwrap();
    let summary = Summary {
        domain: "factory".into(),
        model: [
            ("n_states".to_string(), 512usize),
            ("nnz".to_string(), 7872),
        ]
        .into_iter()
        .collect(),
        scenarios: [("factory".to_string(), r.clone())].into_iter().collect(),
        notes: Default::default(),
        extra: Default::default(),
    };
    let v = serde_json::to_value(&summary).unwrap();
    let s = &v["scenarios"]["factory"];
    assert_eq!(s["config"]["horizon"], 15);
    assert_eq!(s["config"]["test_states"].as_array().unwrap().len(), 20);
    let runs = s["config"]["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    assert_eq!(runs[0]["train_states_d"].as_array().unwrap().len(), 5);
    assert_eq!(runs[0]["train_states_f"].as_array().unwrap().len(), 5);
    for p in ["success_policy", "failure_policy"] {
        for m in ["v_d_test", "v_f_test"] {
            assert!(s["reference"][p][m].as_f64().unwrap().is_finite());
        }
    }
    for l in LEARNERS {
        for m in ["v_d_test", "v_f_test"] {
            for k in ["mean", "sem"] {
                let curve = s["learners"][l][m][k].as_array().unwrap();
                assert_eq!(curve.len(), 6, "{l}.{m}.{k}");
                assert!(curve.iter().all(|x| x.as_f64().unwrap().is_finite()));
                assert!(s["learners"][l]["final"][m][k]
                    .as_f64()
                    .unwrap()
                    .is_finite());
            }
        }
        assert_eq!(r.learners[l].curves.len(), 3);
    }
    // Zero initial weights: every learner's first policy is uniform, so the
    // first test values agree across learners.
    let first = |l: &str| r.learners[l].v_d_test.mean[0];
    assert_eq!(first("irl"), first("irlf"));
    assert_eq!(first("irl"), first("irlf_annealed"));

    let dir = std::env::temp_dir().join(format!("experiment-smoke-{}", std::process::id()));
    write_outputs(&dir, &summary).unwrap();
    let csv = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 3 * 6);
    assert!(csv.starts_with("scenario,learner,run,iteration,v_d_test,v_f_test\n"));
    let back: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(back, v);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn same_seed_same_bits_for_any_thread_count() {
    let mdp = model();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let r = pool.install(|| run_scenario(&mdp, &scenario(), &protocol(4, 5), &|| {}).unwrap());
        serde_json::to_string(&r).unwrap()
    };
    assert_eq!(run(1), run(2));
    let mut other = protocol(4, 5);
    other.seed = 8;
    let r8 =
        serde_json::to_string(&run_scenario(&mdp, &scenario(), &other, &|| {}).unwrap()).unwrap();
    assert_ne!(run(1), r8);
}

#[test]
fn sampled_demonstrations_run_too() {
    let mdp = model();
    let mut p = protocol(2, 3);
    p.sampled_trajectories = Some(4);
    let r = run_scenario(&mdp, &scenario(), &p, &|| {}).unwrap();
    assert!(r.learners["irl"]
        .v_d_test
        .mean
        .iter()
        .all(|x| x.is_finite()));
}

#[test]
fn stat_by_hand() {
    // Mean 2; sample sd of (1, 2, 3) is 1; s.e.m. 1 / sqrt(3).
    let s = Stat::of(&[1.0, 2.0, 3.0]);
    assert_eq!(s.mean, 2.0);
    assert!((s.sem - 1.0 / 3f64.sqrt()).abs() < 1e-15);
    assert_eq!(Stat::of(&[5.0]).sem, 0.0);
}
