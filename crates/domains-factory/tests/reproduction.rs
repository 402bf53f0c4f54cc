//! The Factory's reproduction through its `Domain`: a small run, its claims
//! and options.

use domains_factory::Factory;
use irlf_experiment::domain::{Domain, Figure, Preset, Request, Silent};

fn request(options: &[(&str, &str)]) -> Request {
    Request {
        preset: Preset::Quick,
        runs: Some(2),
        iterations: Some(3),
        seed: 5,
        dir: std::env::temp_dir(),
        options: options
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    }
}

#[test]
fn a_small_run_has_both_readings_their_six_claims_each_and_figure_5() {
    let mut parts = Factory.reproduce(&request(&[]), &Silent).unwrap();
    assert_eq!(parts.len(), 1);
    let out = parts.remove(0);
    assert_eq!(out.folder, None);
    let claims = out.summary.extra["claims"].as_array().unwrap();
    assert_eq!(claims.len(), 12);
    for (i, c) in claims.iter().enumerate() {
        assert_eq!(c["differences"].as_array().unwrap().len(), 2);
        let expected = if i < 6 { "factory" } else { "factory_paper" };
        assert_eq!(c["scenario"], expected);
    }
    // Two of each six are similarity claims against the original policy.
    assert_eq!(
        claims.iter().filter(|c| c.get("margin").is_some()).count(),
        4
    );
    assert_eq!(out.summary.model["n_states"], 512);
    let exact = &out.summary.scenarios["factory"].config.protocol;
    assert_eq!((exact.sampled_trajectories, exact.expert_beta), (None, 1.0));
    let paper = &out.summary.scenarios["factory_paper"].config.protocol;
    assert_eq!(
        (paper.sampled_trajectories, paper.expert_beta),
        (
            Some(domains_factory::PAPER_SAMPLED),
            domains_factory::PAPER_BETA
        )
    );
    let r = &out.summary.scenarios["factory"];
    assert_eq!(r.learners["irl"].curves[0].len(), 3);
    assert_eq!(r.learners["irlf"].final_weights_failure.len(), 2);
    let names: Vec<&str> = out.figures.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["fig5.png", "fig5_paper.png"]);
    match &out.figures[0].1 {
        Figure::Curves {
            panels,
            rows: 1,
            cols: 2,
        } => {
            assert_eq!(panels.len(), 2);
            assert_eq!(panels[0].curves.len(), 3);
        }
        other => panic!("fig5: {other:?}"),
    }
    assert!(out.report.contains("Factory (section 4.2, Figure 5)"));
    assert!(out.report.contains("Learned weights"));
}

#[test]
fn options_are_parsed_and_checked() {
    let out = Factory
        .reproduce(
            &request(&[
                ("variant", "prototype2015"),
                ("sampled", "2"),
                ("beta", "4"),
            ]),
            &Silent,
        )
        .unwrap()
        .remove(0);
    assert_eq!(out.summary.notes["variant"], "Prototype2015");
    // A given sampling or temperature runs that reading only.
    assert_eq!(out.summary.scenarios.len(), 1);
    let p = &out.summary.scenarios["factory"].config.protocol;
    assert_eq!(p.sampled_trajectories, Some(2));
    assert_eq!(p.expert_beta, 4.0);
    for (k, v, needle) in [
        ("variant", "x", "canonical or prototype2015"),
        ("sampled", "0", "trajectories"),
        ("beta", "hot", "inverse temperature"),
        (
            "colour",
            "red",
            "--colour does not apply to the factory domain",
        ),
    ] {
        let err = Factory.reproduce(&request(&[(k, v)]), &Silent).unwrap_err();
        assert!(err.to_string().contains(needle), "{k}: {err}");
    }
    // A negative beta is refused by the protocol itself.
    assert!(Factory
        .reproduce(&request(&[("beta", "-1")]), &Silent)
        .is_err());
}
