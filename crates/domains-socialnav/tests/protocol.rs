//! The socialnav domain end to end on a tiny grid, and its model against its
//! CSR form on the quick grid.

use domains_socialnav::{
    build, draw_start_states, ground_truth, ground_truth_of, Error, GroundTruthInput, Settings,
    SocialNav,
};
use irlf_experiment::domain::{Domain, Figure, Preset, Request, Silent};
use mdp_core::Dynamics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn tiny(seed: u64) -> Settings {
    let mut s = Settings::quick(seed);
    s.grid.n = 3;
    s.ground_truth_iterations = 4;
    s.step_iterations = 3;
    s.runs = 2;
    s.iterations = 3;
    s.n_test = 12;
    s.rollouts_per_start = 3;
    s
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("socialnav-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn the_quick_model_equals_its_csr() {
    let built = build(&Settings::quick(5)).unwrap();
    let t = &built.transition;
    assert_eq!(t.n_states(), 9 * 9 * 9 * 9 * 16);
    // A move reaches at most its 3 x 3 block; stop stays.
    assert!(t.factor_nnz()[0] <= 81 * (8 * 9 + 1));
    let csr = t.to_csr().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let v: Vec<f64> = (0..t.n_states())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let rows = 4096;
    let mut a = vec![0.0; rows * 9];
    let mut b = vec![0.0; rows * 9];
    let start = 51_200;
    t.expected_next(&v, start..start + rows, &mut a);
    csr.expected_next(&v, start..start + rows, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-13 * (1.0 + y.abs()), "{x} vs {y}");
    }
}

#[test]
fn a_tiny_protocol_runs_end_to_end_and_its_two_behaviour_paths_agree() {
    let dir = temp_dir("e2e");
    let settings = tiny(11);
    let out = SocialNav.run(&settings, &dir, &Silent).unwrap();
    let s = &out.summary;
    assert_eq!(s.domain, "socialnav");
    assert_eq!(s.model["n_states"], 3 * 3 * 3 * 3 * 16);
    assert_eq!(s.model["n_features"], 1401);
    assert_eq!(s.model["factor_states"], serde_json::json!([9, 144]));
    let claims = s.extra["claims"].as_array().unwrap();
    // Four "outperform" rows, two "similar", three "score very low on
    // w^F*", oscillates, still converges, stable, and Figure 7's.
    assert_eq!(claims.len(), 13);
    for c in claims {
        let v = c["verdict"].as_str().unwrap();
        assert!(["holds", "inconclusive", "contradicted"].contains(&v));
    }
    let r = &s.scenarios["socialnav"];
    // The protocol's test starts are the first draws of the settings' seed.
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    assert_eq!(
        r.config.test_states,
        draw_start_states(&settings.grid, settings.n_test, &mut rng)
    );
    for l in irlf_experiment::LEARNERS {
        assert_eq!(r.learners[l].curves.len(), 2);
        assert_eq!(r.learners[l].curves[0].len(), 3);
        assert_eq!(r.learners[l].behaviour.len(), 2);
        let b = &r.learners[l].behaviour[0];
        for k in ["reach_rate", "contact_rate", "walker_path_rate"] {
            assert!((0.0..=1.0).contains(&b[k]), "{k} = {}", b[k]);
        }
    }
    // The Figure 7 claim recomputes the reference behaviour per test start
    // (another plan, the same seeds): its mean difference must equal the
    // difference of the hook's aggregated rates.
    let rb = &r.reference_behaviour;
    let fig7 = claims.last().unwrap();
    let expected = rb["success_policy"]["reach_without_contact_rate"]
        - rb["failure_policy"]["reach_without_contact_rate"];
    let mean = fig7["mean"].as_f64().unwrap();
    assert!((mean - expected).abs() < 1e-12, "{mean} vs {expected}");
    assert_eq!(fig7["differences"].as_array().unwrap().len(), 12);
    // Validation: the data's rates are the data statistics' cell rates (one
    // measure), and every key is there for the data and the policies.
    let v = &s.extra["validation"];
    assert_eq!(v["d"], s.extra["data"]["d"]["cells"]);
    assert_eq!(v["f"], s.extra["data"]["f"]["cells"]);
    for set in ["d", "success_policy", "f", "failure_policy"] {
        for k in [
            "reach_rate",
            "mean_arrival",
            "contact_rate",
            "walker_path_rate",
            "mean_min_distance_m",
        ] {
            assert!(v[set].get(k).is_some(), "validation.{set}.{k}");
        }
    }
    assert_eq!(v["criteria"].as_array().unwrap().len(), 4);
    assert_eq!(
        s.model["zero_probability_steps"],
        serde_json::json!({"d": 0, "f": 0})
    );
    for k in [
        "optimizer",
        "planner_calls",
        "final_mismatch_d",
        "final_mismatch_f",
    ] {
        assert!(s.extra["ground_truth"].get(k).is_some(), "ground_truth.{k}");
    }
    assert!(s.extra["ground_truth"]["worst_feature_d"]["block"]
        .as_str()
        .unwrap()
        .starts_with('B'));
    // The run's peak resident set, as the process reports it. Linux syncs
    // the per-thread RSS counters behind VmHWM lazily, so a later reading
    // can come out a little below an earlier one: compare loosely.
    if let Some(peak) = irlf_experiment::peak_rss_bytes() {
        let recorded = s.extra["peak_rss_bytes"].as_u64().unwrap();
        assert!(
            recorded > 0 && recorded as f64 <= 1.5 * peak as f64,
            "{recorded} vs {peak}"
        );
    }
    // The runs phase per learner iteration: 2 runs x 3 learners x 3.
    let per = s.extra["learner_iteration_s"].as_f64().unwrap();
    let runs_s = s.extra["phases_s"]["runs"].as_f64().unwrap();
    assert!(
        (per * 18.0 - runs_s).abs() <= 1e-9 * runs_s.max(1.0),
        "{per} vs {runs_s}"
    );
    // The learners' step is recorded in the settings.
    assert_eq!(
        s.extra["settings"]["learning_rate"],
        s.extra["step"]["learning_rate"]
    );
    let names: Vec<&str> = out.figures.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["fig6.png", "fig7.png", "fig8.png"]);
    match &out.figures[0].1 {
        Figure::Paths { panels, .. } => assert_eq!(panels.len(), 5),
        other => panic!("fig6 is {other:?}"),
    }
    assert!(out.report.contains("synthetic stand-in"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_ground_truth_is_cached_by_configuration() {
    let dir = temp_dir("cache");
    let built = build(&tiny(3)).unwrap();
    let (a, cached) = ground_truth(&built, Some(&dir), &Silent).unwrap();
    assert!(!cached);
    let (b, cached) = ground_truth(&built, Some(&dir), &Silent).unwrap();
    assert!(cached);
    assert_eq!(a, b);
    // Another configuration does not read it.
    let mut other = tiny(3);
    other.ground_truth_iterations = 5;
    let built = build(&other).unwrap();
    let (c, cached) = ground_truth(&built, Some(&dir), &Silent).unwrap();
    assert!(!cached);
    assert_ne!(c.key, a.key);
    // A corrupt cache file is an error naming the file, not a panic.
    let file = dir.join(format!("ground-truth-{}.json", c.key));
    std::fs::write(&file, b"{ not json").unwrap();
    let err = ground_truth(&built, Some(&dir), &Silent).unwrap_err();
    assert!(err.to_string().contains("ground-truth cache"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupted_ground_truth_is_an_error_and_is_not_cached() {
    let dir = temp_dir("interrupt");
    let built = build(&tiny(4)).unwrap();
    let (d, f) = (
        built.dataset(&built.d).unwrap(),
        built.dataset(&built.f).unwrap(),
    );
    let input = GroundTruthInput {
        settings: &built.settings,
        transition: &built.transition,
        features: &built.features,
        d: &d,
        f: &f,
    };
    // Asked once per iterate: stop at the first fit's second.
    let mut asked = 0;
    let mut interrupt = || {
        asked += 1;
        asked == 2
    };
    let err = ground_truth_of(&input, Some(&dir), &Silent, &mut interrupt).unwrap_err();
    assert!(matches!(err, Error::Interrupted), "{err}");
    assert_eq!(asked, 2);
    assert!(!dir.exists() || std::fs::read_dir(&dir).unwrap().next().is_none());
    // Never interrupted, the parts give what the built domain gives.
    let (a, _) = ground_truth_of(&input, None, &Silent, &mut || false).unwrap();
    let (b, _) = ground_truth(&built, None, &Silent).unwrap();
    assert_eq!(a, b);
    // Parts from another grid are refused.
    let other = build(&Settings {
        grid: domains_socialnav::grid::Grid { n: 1 },
        ..tiny(4)
    })
    .unwrap();
    let wrong = GroundTruthInput {
        transition: &other.transition,
        ..input
    };
    let err = ground_truth_of(&wrong, None, &Silent, &mut || false).unwrap_err();
    assert!(err.to_string().contains("the settings' grid has"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_options_and_bad_settings_are_refused() {
    let request = Request {
        preset: Preset::Quick,
        runs: None,
        iterations: None,
        seed: 1,
        dir: temp_dir("opts"),
        options: [("variant".to_string(), "x".to_string())]
            .into_iter()
            .collect(),
    };
    let err = SocialNav.reproduce(&request, &Silent).unwrap_err();
    assert!(err.to_string().contains("--variant"), "{err}");
    let mut s = tiny(1);
    s.runs = 0;
    let err = build(&s).unwrap_err();
    assert!(err.to_string().contains("runs"), "{err}");
}
