//! Smoke test of the shared protocol on a seeded random model (the domain
//! crates sit above this one): the output keys other tools read, finite
//! values, one entry per iteration, determinism.

use irl_maxent::InitialWeights;
use irlf_experiment::{
    run_scenario, write_outputs, Model, Protocol, Scenario, Stat, Summary, LEARNERS,
};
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
        expert_beta: 1.0,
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
    let r = run_scenario(Model::of(&mdp), &scenario(), &protocol(3, 6), &|| {}).unwrap();
    let summary = Summary {
        domain: "factory".into(),
        model: [
            ("n_states".to_string(), 512usize.into()),
            ("nnz".to_string(), 7872.into()),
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
        let r = pool.install(|| {
            run_scenario(Model::of(&mdp), &scenario(), &protocol(4, 5), &|| {}).unwrap()
        });
        serde_json::to_string(&r).unwrap()
    };
    assert_eq!(run(1), run(2));
    let mut other = protocol(4, 5);
    other.seed = 8;
    let r8 =
        serde_json::to_string(&run_scenario(Model::of(&mdp), &scenario(), &other, &|| {}).unwrap())
            .unwrap();
    assert_ne!(run(1), r8);
}

#[test]
fn sampled_demonstrations_run_too() {
    let mdp = model();
    let mut p = protocol(2, 3);
    p.sampled_trajectories = Some(4);
    let r = run_scenario(Model::of(&mdp), &scenario(), &p, &|| {}).unwrap();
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

/// A transition model that is not CSR: the whole `S*A x S` matrix, dense.
/// It implements only the required methods of `Dynamics`.
struct Dense {
    s_n: usize,
    a_n: usize,
    p: Vec<f64>,
}

impl Dense {
    fn of(t: &mdp_core::Transition) -> Self {
        let (s_n, a_n) = (t.n_states(), t.n_actions());
        let mut p = vec![0.0; s_n * a_n * s_n];
        for s in 0..s_n {
            for a in 0..a_n {
                let (idx, val) = t.row(s, a);
                for (&j, &x) in idx.iter().zip(val) {
                    p[(s * a_n + a) * s_n + j as usize] = x;
                }
            }
        }
        Dense { s_n, a_n, p }
    }

    fn row(&self, s: usize, a: usize) -> &[f64] {
        let r = s * self.a_n + a;
        &self.p[r * self.s_n..(r + 1) * self.s_n]
    }
}

impl mdp_core::Dynamics for Dense {
    fn n_states(&self) -> usize {
        self.s_n
    }

    fn n_actions(&self) -> usize {
        self.a_n
    }

    fn expected_next(&self, v: &[f64], states: std::ops::Range<usize>, out: &mut [f64]) {
        for (i, s) in states.enumerate() {
            for a in 0..self.a_n {
                out[i * self.a_n + a] = self.row(s, a).iter().zip(v).map(|(p, x)| p * x).sum();
            }
        }
    }

    fn push(
        &self,
        states: std::ops::Range<usize>,
        mass: &[f64],
        n_dists: usize,
        out: &mut [f64],
    ) -> std::ops::Range<usize> {
        for (i, s) in states.enumerate() {
            for a in 0..self.a_n {
                let m = &mass[(i * self.a_n + a) * n_dists..(i * self.a_n + a + 1) * n_dists];
                for (j, &p) in self.row(s, a).iter().enumerate() {
                    for (k, &x) in m.iter().enumerate() {
                        out[j * n_dists + k] += x * p;
                    }
                }
            }
        }
        0..self.s_n
    }

    fn sample_next(&self, s: usize, a: usize, rng: &mut dyn rand::RngCore) -> usize {
        let u: f64 = rand::Rng::random(rng);
        let mut acc = 0.0;
        let mut last = 0;
        for (j, &p) in self.row(s, a).iter().enumerate() {
            if p > 0.0 {
                acc += p;
                last = j;
                if u < acc {
                    return j;
                }
            }
        }
        last
    }
}

#[test]
fn the_protocol_needs_nothing_but_dynamics() {
    let mdp = mdp_core::SyntheticMdp::small(60, 4, 5, 3).build().unwrap();
    let dense = Dense::of(mdp.transition());
    let dense_model = Model::new(&dense, mdp.features()).unwrap();
    for sampled in [None, Some(2)] {
        let p = Protocol {
            sampled_trajectories: sampled,
            ..protocol(2, 5)
        };
        let a = run_scenario(Model::of(&mdp), &scenario(), &p, &|| {}).unwrap();
        let b = run_scenario(dense_model, &scenario(), &p, &|| {}).unwrap();
        for l in LEARNERS {
            for (x, y) in a.learners[l].curves.iter().zip(&b.learners[l].curves) {
                for (u, v) in x.iter().zip(y) {
                    assert!(
                        (u.0 - v.0).abs() < 1e-9 && (u.1 - v.1).abs() < 1e-9,
                        "{l}, sampled {sampled:?}: {u:?} vs {v:?}"
                    );
                }
            }
        }
    }
    // Features that do not fit the model are refused.
    let other = mdp_core::SyntheticMdp::small(30, 4, 5, 3).build().unwrap();
    assert!(Model::new(&dense, other.features()).is_err());
}

#[test]
fn sharper_experts_and_invalid_temperatures() {
    let mdp = model();
    let value_of = |beta: f64| {
        let p = Protocol {
            expert_beta: beta,
            ..protocol(1, 2)
        };
        run_scenario(Model::of(&mdp), &scenario(), &p, &|| {})
            .unwrap()
            .reference["success_policy"]
            .v_d_test
    };
    // The soft policy of beta * w_D* tends to w_D*'s optimal policy as beta
    // grows: its value under w_D* rises towards the optimum.
    let (soft, sharp, sharper) = (value_of(1.0), value_of(10.0), value_of(100.0));
    assert!(
        soft < sharp && sharp <= sharper + 1e-9,
        "{soft} {sharp} {sharper}"
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let p = Protocol {
            expert_beta: bad,
            ..protocol(1, 2)
        };
        let e = run_scenario(Model::of(&mdp), &scenario(), &p, &|| {}).unwrap_err();
        assert!(e.to_string().contains("expert_beta"), "{e}");
    }
}

#[test]
fn every_run_names_its_stop_and_the_report_lists_the_failed_ones() {
    let mdp = model();
    let mut r = run_scenario(Model::of(&mdp), &scenario(), &protocol(2, 4), &|| {}).unwrap();
    // Exact expectations: every fit runs the protocol's iterations.
    for l in LEARNERS {
        assert_eq!(r.learners[l].stops, vec!["max_iterations"; 2], "{l}");
        assert!(r.learners[l].failed_stops().is_empty());
    }
    let results = [("factory".to_string(), r.clone())].into_iter().collect();
    assert!(!irlf_experiment::finals_table(&results).contains("cannot succeed"));
    r.learners.get_mut("irl").unwrap().stops[1] = "unbounded".into();
    assert_eq!(
        r.learners["irl"].failed_stops(),
        vec![("unbounded".to_string(), 1)]
    );
    let results = [("factory".to_string(), r)].into_iter().collect();
    let table = irlf_experiment::finals_table(&results);
    assert!(table.contains("factory irl: 1 of 2 unbounded"), "{table}");
}

#[test]
fn the_behaviour_table_has_a_row_per_policy_with_behaviour_and_a_column_per_metric() {
    let mdp = model();
    let mut r = run_scenario(Model::of(&mdp), &scenario(), &protocol(2, 2), &|| {}).unwrap();
    let b = |pairs: &[(&str, f64)]| -> irlf_experiment::Behaviour {
        pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    };
    r.reference_behaviour.insert(
        "success_policy".into(),
        b(&[("reach", 0.9), ("contact", 0.05)]),
    );
    r.learners.get_mut("irlf").unwrap().behaviour =
        vec![b(&[("reach", 0.2), ("contact", 0.0)]), b(&[("reach", 0.4)])];
    let t = irlf_experiment::behaviour_table(
        "Behaviour:",
        &[("reach", "reach target"), ("contact", "contact")],
        &r,
    );
    let lines: Vec<&str> = t.lines().filter(|l| !l.is_empty()).collect();
    assert_eq!(
        lines,
        [
            "Behaviour:",
            "| policy | reach target | contact |",
            "|---|---|---|",
            "| success policy | 0.900 | 0.050 |",
            // Two runs: mean 0.3, sample s.d. 0.1414, s.e.m. 0.1; a metric
            // a run did not record is NaN, not a silent zero.
            "| irlf | 0.300 ± 0.100 | NaN ± NaN |",
        ]
    );
}
