//! The `irlf` command end to end, every kind of bad input, and a property
//! test that mutated bundles load as the original or fail cleanly.

use std::path::{Path, PathBuf};
use std::process::Command;

use irlf_cli::bundle::{bundle_arrays, bundle_from_bytes};
use irlf_cli::npz::{Limits, Npz};
use irlf_cli::write::{npz_bytes, Out};
use mdp_core::SyntheticMdp;
use proptest::prelude::*;

mod common;
use common::patch_size;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "irlf-cli-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn irlf(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_irlf"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// A valid 2-state, 2-action bundle: rows (0,0) -> 0, (0,1) -> {0: .2, 1: .8},
/// (1,0) -> 1, (1,1) -> {0: .5, 1: .5}; one dense feature "in state 1".
fn arrays() -> Vec<Out<'static>> {
    vec![
        Out::i64s("n_states", &[], &[2]),
        Out::i64s("n_actions", &[], &[2]),
        Out::i64s("transition_indptr", &[5], &[0, 1, 3, 4, 6]),
        Out::i32s("transition_indices", &[6], &[0, 0, 1, 1, 0, 1]),
        Out::f64s("transition_data", &[6], &[1.0, 0.2, 0.8, 1.0, 0.5, 0.5]),
        Out::f64s("features", &[2, 1], &[0.0, 1.0]),
    ]
}

fn replace<'a>(mut a: Vec<Out<'a>>, name: &str, with: Option<Out<'a>>) -> Vec<Out<'a>> {
    let i = a.iter().position(|o| o_name(o) == name).unwrap();
    match with {
        Some(o) => a[i] = o,
        None => {
            a.remove(i);
        }
    }
    a
}

fn o_name(o: &Out) -> String {
    o.name().to_string()
}

fn load(a: &[Out]) -> Result<mdp_core::Mdp, irlf_cli::CliError> {
    bundle_from_bytes(npz_bytes(a), Path::new("bad.npz"), &Limits::default())
        .map_err(irlf_cli::CliError::from)
}

fn err(a: &[Out]) -> String {
    let e = load(a).unwrap_err();
    assert_eq!(e.exit_code(), 2, "{e}");
    e.to_string()
}

#[test]
fn a_valid_bundle_loads() {
    let m = load(&arrays()).unwrap();
    assert_eq!(
        (m.n_states(), m.n_actions(), m.transition().nnz()),
        (2, 2, 6)
    );
    assert_eq!(m.transition().prob(0, 1, 1), 0.8);
}

#[test]
fn every_bad_input_is_a_clear_error() {
    let cases: Vec<(Vec<Out>, &str)> = vec![
        (
            replace(arrays(), "transition_data", None),
            "missing array `transition_data`",
        ),
        (
            replace(
                arrays(),
                "transition_data",
                Some(Out::raw("transition_data", "<f4", &[6], vec![0; 24])),
            ),
            "dtype <f4; expected float64",
        ),
        (
            replace(
                arrays(),
                "transition_indices",
                Some(Out::f64s("transition_indices", &[6], &[0.0; 6])),
            ),
            "expected an integer type",
        ),
        (
            replace(
                arrays(),
                "transition_indptr",
                Some(Out::i64s("transition_indptr", &[4], &[0, 1, 3, 6])),
            ),
            "`transition_indptr` has shape (4,), expected (5,)",
        ),
        (
            replace(
                arrays(),
                "transition_indptr",
                Some(Out::i64s("transition_indptr", &[5], &[0, 3, 1, 4, 6])),
            ),
            "not monotone at row 1",
        ),
        (
            replace(
                arrays(),
                "transition_indptr",
                Some(Out::i64s("transition_indptr", &[5], &[0, 1, 3, 4, 5])),
            ),
            "`transition_indptr` ends at 5 but `transition_indices` and `transition_data` hold 6 entries",
        ),
        (
            replace(
                arrays(),
                "transition_indices",
                Some(Out::i32s("transition_indices", &[6], &[0, 0, 7, 1, 0, 1])),
            ),
            "(state 0, action 1) names successor 7",
        ),
        (
            replace(
                arrays(),
                "transition_indices",
                Some(Out::i32s("transition_indices", &[6], &[0, 0, -1, 1, 0, 1])),
            ),
            "`transition_indices`[2] = -1",
        ),
        (
            replace(
                arrays(),
                "transition_data",
                Some(Out::f64s(
                    "transition_data",
                    &[6],
                    &[1.0, -0.2, 1.2, 1.0, 0.5, 0.5],
                )),
            ),
            "= -0.2 is not a finite non-negative probability",
        ),
        (
            replace(
                arrays(),
                "transition_data",
                Some(Out::f64s(
                    "transition_data",
                    &[6],
                    &[1.0, f64::NAN, 0.8, 1.0, 0.5, 0.5],
                )),
            ),
            "NaN is not a finite non-negative probability",
        ),
        (
            replace(
                arrays(),
                "transition_data",
                Some(Out::f64s(
                    "transition_data",
                    &[6],
                    &[1.0, 0.2, 0.8, 0.9, 0.5, 0.5],
                )),
            ),
            "(state 1, action 0) sums to 0.9",
        ),
        (
            replace(
                arrays(),
                "n_actions",
                Some(Out::i64s("n_actions", &[], &[3])),
            ),
            "expected (7,) (S*A + 1",
        ),
        (
            replace(
                arrays(),
                "features",
                Some(Out::f64s("features", &[3, 1], &[0.0, 1.0, 0.0])),
            ),
            "features have 3 rows; expected S = 2",
        ),
        (replace(arrays(), "features", None), "missing features"),
        (
            replace(
                arrays(),
                "n_states",
                Some(Out::f64s("n_states", &[], &[2.0])),
            ),
            "expected an integer type",
        ),
        (
            replace(
                arrays(),
                "n_states",
                Some(Out::i64s("n_states", &[2], &[2, 2])),
            ),
            "must be an integer scalar",
        ),
    ];
    for (a, want) in cases {
        let msg = err(&a);
        assert!(msg.contains(want), "expected `{want}` in `{msg}`");
        assert!(msg.starts_with("bad.npz"), "{msg}");
    }
}

#[test]
fn truncated_and_flipped_files_are_errors() {
    let bytes = npz_bytes(&arrays());
    for cut in [0, 10, bytes.len() / 3, bytes.len() / 2, bytes.len() - 5] {
        let e = bundle_from_bytes(
            bytes[..cut].to_vec(),
            Path::new("cut.npz"),
            &Limits::default(),
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("cut.npz: "), "{e}");
    }
    // A flipped byte inside an array's data is caught by the zip CRC-32.
    let needle = 0.8f64.to_le_bytes();
    let pos = bytes.windows(8).position(|w| w == needle).unwrap();
    let mut flipped = bytes.clone();
    flipped[pos + 3] ^= 0x10;
    let e = bundle_from_bytes(flipped, Path::new("flip.npz"), &Limits::default()).unwrap_err();
    assert!(e.to_string().contains("transition_data"), "{e}");
}

#[test]
fn sparse_features_and_int32_or_int64_indices() {
    let mdp = SyntheticMdp {
        dense_features: false,
        ..SyntheticMdp::small(30, 3, 6, 4)
    }
    .build()
    .unwrap();
    let a = bundle_arrays(&mdp);
    assert_eq!(load(&a).unwrap(), mdp);
    let dense = SyntheticMdp::small(30, 3, 6, 4).build().unwrap();
    assert_eq!(load(&bundle_arrays(&dense)).unwrap(), dense);
    // CSR features without n_features: a clear error.
    let e = err(&replace(bundle_arrays(&mdp), "n_features", None));
    assert!(e.contains("n_features"), "{e}");
}

fn write(path: &Path, a: &[Out]) {
    std::fs::write(path, npz_bytes(a)).unwrap();
}

#[test]
fn commands_end_to_end() {
    let d = dir();
    let mdp_path = d.join("factory.npz");
    let (code, out, e) = irlf(&["export", "factory", "--out", mdp_path.to_str().unwrap()]);
    assert_eq!(code, 0, "{e}");
    assert!(out.contains("512 states"));
    let (code, out, _) = irlf(&["inspect", mdp_path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(v["nnz"], 7872);

    // plan with w_D*, uniform start: the specification's sanity value 9.194.
    let w = d.join("w.json");
    // w_D* as the export wrote it beside the model.
    let w_d = Npz::open(&mdp_path, &Limits::default())
        .unwrap()
        .f64s_of("w_d")
        .unwrap()
        .data;
    std::fs::write(&w, serde_json::to_string(&w_d).unwrap()).unwrap();
    // `irlf plan` of the bundle with w, h = 15, writing `out`, plus `extra`.
    let run_plan = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "plan",
            mdp_path.to_str().unwrap(),
            "--weights",
            w.to_str().unwrap(),
            "--horizon",
            "15",
            "--out",
            out.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        irlf(&args)
    };
    let plan = d.join("plan.npz");
    let (code, out, e) = run_plan(&plan, &[]);
    assert_eq!(code, 0, "{e}");
    let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert!((v["value"].as_f64().unwrap() - 9.194).abs() < 5e-4);
    let mut npz = Npz::open(&plan, &Limits::default()).unwrap();
    assert_eq!(
        npz.f64s("policy").unwrap().unwrap().shape,
        vec![15, 512, 10]
    );
    assert_eq!(
        npz.f64s("state_action_visitation").unwrap().unwrap().shape,
        vec![5120]
    );

    // evaluate the written policy from the uniform start gives the same value.
    let start = d.join("start.json");
    std::fs::write(
        &start,
        serde_json::to_string(&(0..512).collect::<Vec<u32>>()).unwrap(),
    )
    .unwrap();
    let (code, out, e) = irlf(&[
        "evaluate",
        mdp_path.to_str().unwrap(),
        "--weights",
        w.to_str().unwrap(),
        "--policy",
        plan.to_str().unwrap(),
        "--start",
        start.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{e}");
    assert!((out.trim().parse::<f64>().unwrap() - v["value"].as_f64().unwrap()).abs() < 1e-12);

    // --compact plans on f32 probabilities: the same policy and value up to
    // the rounding of P (6e-8 relative per entry).
    let plan_c = d.join("plan-compact.npz");
    let (code, out_c, e) = run_plan(&plan_c, &["--compact"]);
    assert_eq!(code, 0, "{e}");
    let vc: serde_json::Value = serde_json::from_str(out_c.trim()).unwrap();
    let (value, value_c) = (v["value"].as_f64().unwrap(), vc["value"].as_f64().unwrap());
    assert!((value - value_c).abs() < 1e-5, "{value} vs {value_c}");
    let exact = npz.f64s("policy").unwrap().unwrap().data;
    let rounded = Npz::open(&plan_c, &Limits::default())
        .unwrap()
        .f64s("policy")
        .unwrap()
        .unwrap()
        .data;
    let worst = exact
        .iter()
        .zip(&rounded)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst > 0.0 && worst < 1e-5, "{worst:e}");
    let (code, out_c, e) = irlf(&[
        "evaluate",
        mdp_path.to_str().unwrap(),
        "--weights",
        w.to_str().unwrap(),
        "--policy",
        plan.to_str().unwrap(),
        "--start",
        start.to_str().unwrap(),
        "--compact",
    ]);
    assert_eq!(code, 0, "{e}");
    assert!((out_c.trim().parse::<f64>().unwrap() - value).abs() < 1e-5);

    // learn from JSONL demonstrations.
    let demos = d.join("d.jsonl");
    let lines: Vec<String> = (0..20)
        .map(|i| {
            let s: Vec<u32> = (0..15).map(|t| (i * 7 + t * 3) % 512).collect();
            let a: Vec<u32> = (0..15).map(|t| (i + t) % 10).collect();
            serde_json::json!({"states": s, "actions": a}).to_string()
        })
        .collect();
    std::fs::write(&demos, lines.join("\n")).unwrap();
    let learned = d.join("learned.npz");
    let (code, _, e) = irlf(&[
        "learn",
        mdp_path.to_str().unwrap(),
        "--unchecked-demos",
        "--success",
        demos.to_str().unwrap(),
        "--failure",
        demos.to_str().unwrap(),
        "--algo",
        "irlf",
        "--horizon",
        "15",
        "--iterations",
        "5",
        "--out",
        learned.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{e}");
    let mut npz = Npz::open(&learned, &Limits::default()).unwrap();
    assert_eq!(npz.f64s("weights").unwrap().unwrap().shape, vec![5]);
    assert_eq!(npz.f64s("weights_failure").unwrap().unwrap().shape, vec![5]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(learned.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(summary["history"].as_array().unwrap().len(), 5);

    // The optimizers: each runs and reports its planner calls; L-BFGS with
    // failed demonstrations is refused.
    for (opt, name) in [
        ("fixed", "fixed step"),
        ("adam", "Adam"),
        ("lbfgs", "L-BFGS"),
    ] {
        let (code, out_s, e) = irlf(&[
            "learn",
            mdp_path.to_str().unwrap(),
            "--unchecked-demos",
            "--success",
            demos.to_str().unwrap(),
            "--horizon",
            "15",
            "--iterations",
            "8",
            "--optimizer",
            opt,
            "--out",
            learned.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(code, 0, "{opt}: {e}");
        assert!(out_s.contains("planner calls"), "{out_s}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(learned.with_extension("json")).unwrap())
                .unwrap();
        assert!(summary["optimizer"].as_str().unwrap().starts_with(name));
        let history = summary["history"].as_array().unwrap();
        // In all: the history's calls, and one more when the returned
        // (best) iterate is not the last and is planned again.
        let calls = summary["planner_calls"].as_u64().unwrap() as usize;
        let returned = summary["returned_iteration"].as_u64().unwrap() as usize;
        let replan = usize::from(returned + 1 != history.len());
        assert_eq!(
            history.last().unwrap()["planner_calls"].as_u64().unwrap() as usize + replan,
            calls
        );
        assert!(calls >= history.len());
        if opt != "lbfgs" {
            assert_eq!(calls, history.len() + replan);
        }
        assert_eq!(
            summary["best_iteration"].as_u64().unwrap() as usize,
            returned,
            "{opt}"
        );
    }
    let (code, _, e) = irlf(&[
        "learn",
        mdp_path.to_str().unwrap(),
        "--unchecked-demos",
        "--success",
        demos.to_str().unwrap(),
        "--failure",
        demos.to_str().unwrap(),
        "--algo",
        "irlf",
        "--optimizer",
        "lbfgs",
        "--horizon",
        "15",
        "--out",
        learned.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("optimizer = lbfgs"), "{e}");

    // They are also out of the model's reach: with an L2 penalty the fit
    // converges where mu_pi - mu~ = -l2 w, read back from the summary.
    let (code, _, e) = irlf(&[
        "learn",
        mdp_path.to_str().unwrap(),
        "--unchecked-demos",
        "--success",
        demos.to_str().unwrap(),
        "--horizon",
        "15",
        "--iterations",
        "500",
        "--optimizer",
        "lbfgs",
        "--l2",
        "0.5",
        "--tolerance",
        "1e-10",
        "--out",
        learned.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{e}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(learned.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(summary["stop"], "converged", "{}", summary["stop_detail"]);
    assert!(summary["failure"].is_null());
    let floats = |k: &str| -> Vec<f64> {
        summary[k]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (w, mu, mu_t) = (
        floats("weights"),
        floats("mu_policy_success"),
        floats("mu_tilde_success"),
    );
    for k in 0..w.len() {
        let r = mu[k] - mu_t[k] + 0.5 * w[k];
        assert!(r.abs() < 1e-8, "feature {k}: {r:e}");
    }

    // These made-up trajectories take steps the model cannot: checked (the
    // default), they are refused naming the first such step.
    let (code, _, e) = irlf(&[
        "learn",
        mdp_path.to_str().unwrap(),
        "--success",
        demos.to_str().unwrap(),
        "--horizon",
        "15",
        "--out",
        learned.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{e}");
    assert!(
        e.contains("d.jsonl: trajectory ") && e.contains("(probability 0 in the model)"),
        "{e}"
    );

    // Bad demonstrations and usage: exit code 2 with the reason.
    let bad = d.join("bad.jsonl");
    for (text, want) in [
        (
            r#"{"states": [0, 9999], "actions": [0, 1]}"#,
            "state 9999 out of range",
        ),
        (
            r#"{"states": [0, 1], "actions": [0, 10]}"#,
            "action 10 out of range",
        ),
        (
            r#"{"states": [0, 1], "actions": [0]}"#,
            "2 states but 1 actions",
        ),
        ("", "dataset is empty"),
        ("{not json", "line 1"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let (code, _, e) = irlf(&[
            "learn",
            mdp_path.to_str().unwrap(),
            "--unchecked-demos",
            "--success",
            bad.to_str().unwrap(),
            "--horizon",
            "2",
            "--out",
            learned.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{text}: {e}");
        assert!(e.contains(want), "expected `{want}` in `{e}`");
    }
    let (code, _, e) = irlf(&[
        "learn",
        mdp_path.to_str().unwrap(),
        "--unchecked-demos",
        "--success",
        demos.to_str().unwrap(),
        "--algo",
        "irlf",
        "--horizon",
        "15",
        "--out",
        learned.to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(e.contains("needs --failure"));
    let (code, _, _) = irlf(&["plan", "--nonsense"]);
    assert_eq!(code, 2);
    let missing = d.join("missing.npz");
    let (code, _, e) = irlf(&["inspect", missing.to_str().unwrap()]);
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("cannot read the file"), "{e}");
    // An output that cannot be written is an internal error: exit code 1.
    let (code, _, e) = irlf(&[
        "export",
        "factory",
        "--out",
        d.join("no/such/dir/x.npz").to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "{e}");

    // A bundle with a bad row: exit 2 naming state, action and sum.
    let badmdp = d.join("bad.npz");
    write(
        &badmdp,
        &replace(
            arrays(),
            "transition_data",
            Some(Out::f64s(
                "transition_data",
                &[6],
                &[1.0, 0.2, 0.7, 1.0, 0.5, 0.5],
            )),
        ),
    );
    let (code, _, e) = irlf(&["inspect", badmdp.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(e.contains("(state 0, action 1) sums to 0.89"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn demonstrations_from_npz_and_jsonl_agree() {
    let d = dir().join("demos");
    std::fs::create_dir_all(&d).unwrap();
    let npz = d.join("d.npz");
    write(
        &npz,
        &[
            Out::i64s("states", &[2, 3], &[0, 1, 1, 1, 0, 0]),
            Out::i32s("actions", &[2, 3], &[1, 0, 0, 1, 1, 1]),
        ],
    );
    let jsonl = d.join("d.jsonl");
    std::fs::write(&jsonl, "{\"states\": [0, 1, 1], \"actions\": [1, 0, 0]}\n{\"states\": [1, 0, 0], \"actions\": [1, 1, 1]}\n").unwrap();
    let a = irlf_cli::bundle::read_demos(&npz, 2, 2, &Limits::default()).unwrap();
    let b = irlf_cli::bundle::read_demos(&jsonl, 2, 2, &Limits::default()).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.len(), 2);
    write(
        &npz,
        &[
            Out::i64s("states", &[2, 3], &[0, 1, 1, 1, 0, 0]),
            Out::i32s("actions", &[3, 2], &[1, 0, 0, 1, 1, 1]),
        ],
    );
    let e = irlf_cli::bundle::read_demos(&npz, 2, 2, &Limits::default()).unwrap_err();
    assert!(e.to_string().contains("must both have shape (N, h)"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Any truncation or up to three flipped bytes: the bundle loads as the
    /// original (a flip in a field the reader ignores) or is an error.
    #[test]
    fn mutated_bundles_load_as_the_original_or_fail(cut in 0usize..2000, flips in proptest::collection::vec((0usize..100_000, 1u8..=255), 0..4)) {
        let mdp = SyntheticMdp::small(6, 2, 3, 1).build().unwrap();
        let original = bundle_arrays(&mdp);
        let bytes = npz_bytes(&original);
        let model = load(&original).unwrap();
        let mut b = bytes.clone();
        for (at, x) in &flips {
            let i = at % b.len();
            b[i] ^= x;
        }
        if !flips.is_empty() || cut < b.len() {
            b.truncate(b.len().min(if flips.is_empty() { cut } else { b.len() }));
        }
        match bundle_from_bytes(b, Path::new("m.npz"), &Limits::default()) {
            Ok(m) => prop_assert_eq!(m, model),
            Err(e) => prop_assert!(e.to_string().starts_with("m.npz: "), "{}", e),
        }
    }
}

#[test]
fn a_reward_too_large_to_plan_with_exits_2_and_writes_nothing() {
    // A finite weight of 6e307 on a feature that is 1 in state 1: three steps
    // of it overflow f64; unchecked, the plan would hold NaN and exit 0.
    let d = dir().join("overflow");
    std::fs::create_dir_all(&d).unwrap();
    let mdp = d.join("m.npz");
    std::fs::write(&mdp, npz_bytes(&arrays())).unwrap();
    let w = d.join("w.json");
    std::fs::write(&w, "[6e307]").unwrap();
    let out = d.join("plan.npz");
    let (code, _, e) = irlf(&[
        "plan",
        mdp.to_str().unwrap(),
        "--weights",
        w.to_str().unwrap(),
        "--horizon",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("too large in magnitude to plan with"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists());
    // One step of it still plans, with finite results.
    let (code, _, e) = irlf(&[
        "plan",
        mdp.to_str().unwrap(),
        "--weights",
        w.to_str().unwrap(),
        "--horizon",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{e}");
}

#[test]
fn a_closed_pipe_and_a_non_utf8_path_end_quietly() {
    use std::os::unix::ffi::OsStrExt;
    use std::process::Stdio;
    let d = dir().join("pipe");
    std::fs::create_dir_all(&d).unwrap();
    let mdp = d.join("m.npz");
    std::fs::write(&mdp, npz_bytes(&arrays())).unwrap();
    // The reader goes away before the command prints (`irlf inspect m | head -0`).
    let mut child = Command::new(env!("CARGO_BIN_EXE_irlf"))
        .args(["inspect", mdp.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // An output path that is not UTF-8 is written and printed lossily.
    let name = std::ffi::OsStr::from_bytes(b"bad-\xff-name.npz");
    let path = d.join(name);
    let out = Command::new(env!("CARGO_BIN_EXE_irlf"))
        .arg("export")
        .arg("factory")
        .arg("--out")
        .arg(&path)
        .arg("--json")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(path.exists());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["out"].as_str().unwrap().contains("bad-\u{FFFD}-name.npz"));
}

/// A `.npz` whose entries are deflate-compressed (numpy.savez_compressed).
fn deflated_npz(entries: &[(&str, Vec<u8>)]) -> Vec<u8> {
    use std::io::Write;
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::FileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(true);
    for (name, bytes) in entries {
        zip.start_file(format!("{name}.npy"), options).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap().into_inner()
}

#[test]
fn a_decompression_bomb_stops_at_the_decoded_size_limit() {
    let d = dir().join("bomb");
    std::fs::create_dir_all(&d).unwrap();
    // 64 MiB of zeros as transition_data: about 64 KiB compressed.
    let n = 8 << 20;
    let big = Out::f64s_owned("transition_data", &[n], vec![0.0; n]).npy();
    let declared = big.len() as u64;
    let mut entries: Vec<(&str, Vec<u8>)> = arrays()
        .iter()
        .filter(|o| o_name(o) != "transition_data")
        .map(|o| (Box::leak(o_name(o).into_boxed_str()) as &str, o.npy()))
        .collect();
    entries.push(("transition_data", big));
    let bytes = deflated_npz(&entries);
    assert!(bytes.len() < 1 << 20, "{} bytes", bytes.len());
    let honest = d.join("honest.npz");
    std::fs::write(&honest, &bytes).unwrap();
    // A lying entry: it declares 4 KiB and still inflates to 64 MiB.
    let mut lying = bytes.clone();
    assert!(patch_size(&mut lying, declared, 4096) >= 2);
    let liar = d.join("lying.npz");
    std::fs::write(&liar, &lying).unwrap();

    for (path, limit) in [(&honest, "1000000"), (&liar, "1000000")] {
        let (code, _, e) = irlf(&[
            "inspect",
            path.to_str().unwrap(),
            "--max-decoded-bytes",
            limit,
        ]);
        assert_eq!(code, 2, "{e}");
        assert!(!e.contains("panicked"), "{e}");
        assert!(e.contains("decoded-size limit of 1000000 bytes"), "{e}");
    }
    // The environment variable sets the same limit; a bad value is usage.
    let out = Command::new(env!("CARGO_BIN_EXE_irlf"))
        .args(["inspect", honest.to_str().unwrap()])
        .env("IRLF_MAX_DECODED_BYTES", "1000000")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("IRLF_MAX_DECODED_BYTES"));
    let out = Command::new(env!("CARGO_BIN_EXE_irlf"))
        .args(["inspect", honest.to_str().unwrap()])
        .env("IRLF_MAX_DECODED_BYTES", "lots")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    // In the library: the limit is checked while reading, so a declared
    // size of 4 KiB does not let 64 MiB through.
    let limits = Limits {
        max_decoded_bytes: 1_000_000,
    };
    let e = bundle_from_bytes(lying, Path::new("lying.npz"), &limits).unwrap_err();
    assert!(e.message.contains("decoded-size limit"), "{e}");
    // Under the default limit the honest bomb decodes (it is a valid,
    // if unnormalised, array) and fails only on the model's validation.
    let (code, _, e) = irlf(&["inspect", honest.to_str().unwrap()]);
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("must be 1-D of the same length"), "{e}");
}

#[test]
fn sizes_from_flags_and_files_are_checked_before_use() {
    let d = dir().join("sizes");
    std::fs::create_dir_all(&d).unwrap();
    let mdp = d.join("m.npz");
    std::fs::write(&mdp, npz_bytes(&arrays())).unwrap();
    let w = d.join("w.json");
    std::fs::write(&w, "[0.5]").unwrap();
    let out = d.join("o.npz");
    let m = mdp.to_str().unwrap();
    let o = out.to_str().unwrap();
    // A non-regular file is refused, never read until memory runs out.
    for path in ["/dev/zero", "/dev/null", d.to_str().unwrap()] {
        let (code, _, e) = irlf(&["inspect", path]);
        assert_eq!(code, 2, "{path}: {e}");
        assert!(e.contains("is not a regular file"), "{e}");
    }
    // Horizons from flags.
    for h in ["100000000000", "4611686018427387904"] {
        let (code, _, e) = irlf(&[
            "plan",
            m,
            "--weights",
            w.to_str().unwrap(),
            "--horizon",
            h,
            "--out",
            o,
        ]);
        assert_eq!(code, 2, "{e}");
        assert!(e.contains("above the limit of 1000000 steps"), "{e}");
    }
    // A huge iteration budget allocates nothing up front.
    let demos = d.join("d.jsonl");
    std::fs::write(&demos, "{\"states\": [0, 1], \"actions\": [1, 0]}\n").unwrap();
    let (code, _, e) = irlf(&[
        "learn",
        m,
        "--success",
        demos.to_str().unwrap(),
        "--horizon",
        "2",
        "--iterations",
        "1000000000000",
        "--max-planner-calls",
        "3",
        "--out",
        o,
        "--quiet",
    ]);
    assert_eq!(code, 0, "{e}");
    // Sparse features declaring 10^12 or 2^62 features.
    for k in [1_000_000_000_000i64, 1 << 62] {
        let a = replace(arrays(), "features", None);
        let mut a: Vec<Out> = a;
        a.push(Out::i64s_owned("n_features", &[], vec![k]));
        a.push(Out::i64s("features_indptr", &[3], &[0, 0, 1]));
        a.push(Out::i32s("features_indices", &[1], &[0]));
        a.push(Out::f64s("features_data", &[1], &[1.0]));
        let big = d.join("big_k.npz");
        std::fs::write(&big, npz_bytes(&a)).unwrap();
        let learn = |budget: &str| {
            irlf(&[
                "learn",
                big.to_str().unwrap(),
                "--success",
                demos.to_str().unwrap(),
                "--horizon",
                "2",
                "--out",
                o,
                "--max-memory",
                budget,
            ])
        };
        // Refused by the memory budget before anything is allocated...
        let (code, _, e) = learn("1073741824");
        assert_eq!(code, 2, "n_features {k}: {e}");
        assert!(e.contains(&format!("106 vectors of {k} values")), "{e}");
        assert!(
            e.contains("more than the 1073741824 bytes of --max-memory"),
            "{e}"
        );
        // ...and, past the largest budget, by the allocator (10^12 features)
        // or by the budget still (2^62 features: 3.9e21 bytes).
        let (code, _, e) = learn(&u64::MAX.to_string());
        assert_eq!(code, 2, "n_features {k}: {e}");
        let why = if k == 1 << 62 {
            "bytes of --max-memory"
        } else {
            "more than this machine can allocate"
        };
        assert!(e.contains(why), "{e}");
    }
    // Demonstrations of shape (2^40, 0) and (5, 0).
    for n in [1i64 << 40, 5] {
        let demos_npz = d.join("d.npz");
        let shape = [n as usize, 0];
        std::fs::write(
            &demos_npz,
            npz_bytes(&[
                Out::i64s("states", &shape, &[]),
                Out::i64s("actions", &shape, &[]),
            ]),
        )
        .unwrap();
        let (code, _, e) = irlf(&[
            "learn",
            m,
            "--success",
            demos_npz.to_str().unwrap(),
            "--horizon",
            "2",
            "--out",
            o,
        ]);
        assert_eq!(code, 2, "{e}");
        assert!(
            e.contains("declares a dimension of 1099511627776") || e.contains("no steps"),
            "{e}"
        );
    }
    // A stationary policy file claiming a horizon of 10^15.
    let policy = d.join("pi.npz");
    std::fs::write(
        &policy,
        npz_bytes(&[
            Out::f64s("policy", &[2, 2], &[0.5; 4]),
            Out::i64s("horizon", &[], &[1_000_000_000_000_000]),
        ]),
    )
    .unwrap();
    let start = d.join("s.json");
    std::fs::write(&start, "[0]").unwrap();
    let (code, _, e) = irlf(&[
        "evaluate",
        m,
        "--weights",
        w.to_str().unwrap(),
        "--policy",
        policy.to_str().unwrap(),
        "--start",
        start.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("above the limit of 1000000 steps"), "{e}");
}

#[test]
fn outputs_never_replace_inputs_and_appear_all_or_none() {
    let d = dir().join("outputs");
    std::fs::create_dir_all(&d).unwrap();
    let mdp = d.join("m.npz");
    let original = npz_bytes(&arrays());
    std::fs::write(&mdp, &original).unwrap();
    let w = d.join("w.json");
    std::fs::write(&w, "[0.5]").unwrap();
    let demos = d.join("d.jsonl");
    std::fs::write(&demos, "{\"states\": [0, 1], \"actions\": [1, 0]}\n").unwrap();
    let link = d.join("link.npz");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&mdp, &link).unwrap();
    let m = mdp.to_str().unwrap();
    let spelled = format!("{}/./m.npz", d.to_str().unwrap());
    // plan --out naming the bundle, directly, spelled otherwise, or through a link.
    for out in [
        m,
        spelled.as_str(),
        link.to_str().unwrap(),
        w.to_str().unwrap(),
    ] {
        let (code, _, e) = irlf(&[
            "plan",
            m,
            "--weights",
            w.to_str().unwrap(),
            "--horizon",
            "2",
            "--out",
            out,
        ]);
        assert_eq!(code, 2, "{out}: {e}");
        assert!(e.contains("(the same file)"), "{e}");
    }
    assert_eq!(std::fs::read(&mdp).unwrap(), original);
    assert_eq!(std::fs::read_to_string(&w).unwrap(), "[0.5]");
    // learn --out naming the demonstrations, or a .json whose summary would be itself.
    let learn = |out: &str| {
        irlf(&[
            "learn",
            m,
            "--success",
            demos.to_str().unwrap(),
            "--horizon",
            "2",
            "--iterations",
            "2",
            "--out",
            out,
            "--quiet",
        ])
    };
    let (code, _, e) = learn(demos.to_str().unwrap());
    assert_eq!(code, 2, "{e}");
    let json_out = d.join("res.json");
    let (code, _, e) = learn(json_out.to_str().unwrap());
    assert_eq!(code, 2, "{e}");
    assert!(e.contains("would be overwritten by its own summary"), "{e}");
    assert!(!json_out.exists());
    // The summary beside the result is an input (the demonstrations are
    // d.jsonl; a result d.npz would write d.json, which is fine, but a
    // result named after the weights file w.npz would replace w.json).
    let (code, _, e) = irlf(&[
        "learn",
        m,
        "--success",
        w.to_str().unwrap(),
        "--horizon",
        "2",
        "--out",
        d.join("w.npz").to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{e}");
    assert_eq!(std::fs::read_to_string(&w).unwrap(), "[0.5]");
    // All or none: the summary cannot be renamed into place (a directory
    // holds its name), so the result does not appear either.
    let res = d.join("res.npz");
    let _ = std::fs::remove_file(&res);
    std::fs::create_dir_all(d.join("res.json")).unwrap();
    let (code, _, e) = learn(res.to_str().unwrap());
    assert_eq!(code, 1, "{e}");
    assert!(!res.exists(), "the first output stayed");
    std::fs::remove_dir(d.join("res.json")).unwrap();
    let (code, _, e) = learn(res.to_str().unwrap());
    assert_eq!(code, 0, "{e}");
    assert!(res.exists() && d.join("res.json").is_file());
    // No temporary is left behind by any of the above.
    let stray: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(stray.is_empty(), "{stray:?}");
    // plan --no-policy leaves the policy out.
    let out = d.join("p.npz");
    let (code, _, e) = irlf(&[
        "plan",
        m,
        "--weights",
        w.to_str().unwrap(),
        "--horizon",
        "2",
        "--no-policy",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{e}");
    let npz = Npz::open(&out, &Limits::default()).unwrap();
    assert!(!npz.has("policy") && npz.has("state_action_visitation"));
}

/// The archive of `a` with, for `field` 7 to 11, one length field of
/// `transition_data` set to `size`: its `.npy` header length (7: version
/// 1.0, 2 bytes; 8: version 2.0, 4 bytes), or its zip entry's declared
/// sizes (9: stored, both; 10 and 11: deflated, the uncompressed or the
/// compressed size).
fn hostile_lengths(a: Vec<Out<'_>>, field: usize, size: u64) -> Vec<u8> {
    let entries = |a: &[Out], data: Vec<u8>| -> Vec<(String, Vec<u8>)> {
        a.iter()
            .map(|o| {
                let npy = if o.name() == "transition_data" {
                    data.clone()
                } else {
                    o.npy()
                };
                (o.name().to_string(), npy)
            })
            .collect()
    };
    let data = a
        .iter()
        .find(|o| o.name() == "transition_data")
        .map(|o| o.npy())
        .unwrap();
    let stored = |e: &[(String, Vec<u8>)]| {
        let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        let options = zip::write::FileOptions::default()
            .compression_method(zip::CompressionMethod::Stored)
            .large_file(true);
        for (name, bytes) in e {
            zip.start_file(format!("{name}.npy"), options).unwrap();
            std::io::Write::write_all(&mut zip, bytes).unwrap();
        }
        zip.finish().unwrap().into_inner()
    };
    match field {
        7 => {
            let mut npy = data;
            npy[8..10].copy_from_slice(&(size as u16).to_le_bytes());
            stored(&entries(&a, npy))
        }
        8 => {
            // Version 2.0 reads 4 bytes of length: the dict's first two
            // bytes become part of it.
            let mut npy = data;
            npy[6] = 2;
            npy[8..12].copy_from_slice(&(size.min(u64::from(u32::MAX)) as u32).to_le_bytes());
            stored(&entries(&a, npy))
        }
        9 => {
            let len = data.len() as u64;
            let mut b = stored(&entries(&a, data));
            assert!(patch_size(&mut b, len, size) >= 2, "the entry's sizes");
            b
        }
        10 | 11 => {
            let e = entries(&a, data.clone());
            let named: Vec<(&str, Vec<u8>)> =
                e.iter().map(|(n, b)| (n.as_str(), b.clone())).collect();
            let mut b = deflated_npz(&named);
            let from = if field == 10 {
                data.len() as u64
            } else {
                // The deflated length of this entry alone.
                let one = deflated_npz(&[("transition_data", data.clone())]);
                let z = zip::ZipArchive::new(std::io::Cursor::new(one)).unwrap();
                let n = z.clone().by_index(0).unwrap().compressed_size();
                n
            };
            assert!(patch_size(&mut b, from, size) >= 1, "the entry's size");
            b
        }
        _ => npz_bytes(&a),
    }
}

/// A size worth trying: small, near a power of two, or anywhere below 2^63.
fn hostile_size() -> impl Strategy<Value = i64> {
    prop_oneof![
        0i64..4,
        (1u32..63, -2i64..=2).prop_map(|(p, d)| (1i64 << p).saturating_add(d).max(0)),
        0i64..i64::MAX,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 72, ..ProptestConfig::default() })]

    /// Any size field of a bundle or of demonstrations set to a hostile
    /// value (an array's shape, a count, an `.npy` header's length, a zip
    /// entry's declared sizes): `learn` exits 0 or 2 (never 101, a panic,
    /// or 134, an abort).
    #[test]
    fn mutated_size_fields_exit_0_or_2(field in 0usize..12, size in hostile_size()) {
        let d = dir().join("size-fields");
        std::fs::create_dir_all(&d).unwrap();
        let u = size as usize;
        // A sparse-feature bundle of the 2-state model, one size replaced.
        let mut a = replace(arrays(), "features", None);
        let n_features = if field == 2 { size } else { 1 };
        a.push(Out::i64s_owned("n_features", &[], vec![n_features]));
        a.push(Out::i64s("features_indptr", &[3], &[0, 0, 1]));
        a.push(Out::i32s("features_indices", &[1], &[0]));
        a.push(Out::f64s("features_data", &[1], &[1.0]));
        // The original values under a hostile shape.
        let le = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let le_i = |v: &[i64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let a = match field {
            0 => replace(a, "n_states", Some(Out::i64s_owned("n_states", &[], vec![size]))),
            1 => replace(a, "n_actions", Some(Out::i64s_owned("n_actions", &[], vec![size]))),
            3 => {
                let bytes = le(&[1.0, 0.2, 0.8, 1.0, 0.5, 0.5]);
                replace(a, "transition_data", Some(Out::raw("transition_data", "<f8", &[u], bytes)))
            }
            4 => {
                let bytes = le_i(&[0, 1, 3, 4, 6]);
                replace(a, "transition_indptr", Some(Out::raw("transition_indptr", "<i8", &[u, 1], bytes)))
            }
            _ => a,
        };
        let mdp = d.join("m.npz");
        std::fs::write(&mdp, hostile_lengths(a, field, size as u64)).unwrap();
        // Demonstrations of shape (size, 2) or (2, size) with too few bytes.
        let demos = d.join("d.npz");
        let shape = match field {
            5 => [u, 2],
            6 => [2, u],
            _ => [1, 2],
        };
        std::fs::write(
            &demos,
            npz_bytes(&[
                Out::raw("states", "<i8", &shape, le_i(&[0, 1])),
                Out::raw("actions", "<i8", &shape, le_i(&[1, 0])),
            ]),
        )
        .unwrap();
        let (code, _, e) = irlf(&[
            "learn",
            mdp.to_str().unwrap(),
            "--success",
            demos.to_str().unwrap(),
            "--horizon",
            "2",
            "--iterations",
            "2",
            "--out",
            d.join("o.npz").to_str().unwrap(),
            "--quiet",
            // A declared feature count the fit's vectors cannot hold in
            // 64 MiB is refused (exit 2) rather than run to a summary of
            // gigabytes.
            "--max-memory",
            "67108864",
        ]);
        prop_assert!(code == 0 || code == 2, "field {} size {}: exit {} {}", field, size, code, e);
        prop_assert!(!e.contains("panicked"), "{}", e);
    }
}

/// `irlf export socialnav --quick` with its D and F beside the bundle, and
/// `irlf learn` taking them as they are (checked against the model).
fn export_quick_socialnav(d: &Path) -> PathBuf {
    let out = d.join("sn.npz");
    let (code, stdout, e) = irlf(&[
        "export",
        "socialnav",
        "--quick",
        "--cache",
        d.join("cache").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0, "{e}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["demonstrations"].as_array().unwrap().len(), 2);
    out
}

#[test]
fn the_socialnav_export_writes_its_runs_as_json_lines() {
    let d = dir();
    let out = export_quick_socialnav(&d);
    for (name, runs) in [("sn-d.jsonl", 47), ("sn-f.jsonl", 59)] {
        let text = std::fs::read_to_string(d.join(name)).unwrap();
        let lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), runs, "{name}");
        for l in &lines {
            assert_eq!(l["states"].as_array().unwrap().len(), 30);
            assert_eq!(l["actions"].as_array().unwrap().len(), 30);
        }
    }
    let mut npz = Npz::open(&out, &Limits::default()).unwrap();
    assert_eq!(npz.f64s("w_d").unwrap().unwrap().shape, vec![1401]);
    // The runs are valid demonstrations of the exported model: `learn`
    // checks every step against it.
    let (code, _, e) = irlf(&[
        "learn",
        out.to_str().unwrap(),
        "--success",
        d.join("sn-d.jsonl").to_str().unwrap(),
        "--failure",
        d.join("sn-f.jsonl").to_str().unwrap(),
        "--algo",
        "irlf",
        "--horizon",
        "30",
        "--iterations",
        "2",
        "--out",
        d.join("learned.npz").to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

/// The exported ground truth refitted from the exported files on the CSR
/// form of the model: the same L-BFGS fit, so the same weights up to the
/// two storages' rounding (about a minute in the dev profile).
#[test]
#[ignore]
fn the_socialnav_ground_truth_refits_from_its_export() {
    let d = dir();
    let out = export_quick_socialnav(&d);
    let learned = d.join("refit.npz");
    let (code, _, e) = irlf(&[
        "learn",
        out.to_str().unwrap(),
        "--success",
        d.join("sn-d.jsonl").to_str().unwrap(),
        "--algo",
        "maxent",
        "--horizon",
        "30",
        "--optimizer",
        "lbfgs",
        "--l2",
        "0.01",
        "--tolerance",
        "0.05",
        "--iterations",
        "300",
        "--max-planner-calls",
        "400",
        "--out",
        learned.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{e}");
    let w_d = Npz::open(&out, &Limits::default())
        .unwrap()
        .f64s("w_d")
        .unwrap()
        .unwrap()
        .data;
    let w = Npz::open(&learned, &Limits::default())
        .unwrap()
        .f64s("weights")
        .unwrap()
        .unwrap()
        .data;
    let gap = w_d
        .iter()
        .zip(&w)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(gap < 1e-4, "max |w_refit - w_d| = {gap}");
    let _ = std::fs::remove_dir_all(&d);
}

/// `irlf export` of a domain the command was not written for: with the
/// registry's example domain switched on, `export --help` lists it and the
/// export writes its model and weights, with no line of the CLI naming it.
#[test]
fn the_registry_s_example_domain_is_exported() {
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_irlf"))
            .args(args)
            .env("IRLF_EXAMPLE_DOMAIN", "1")
            .output()
            .unwrap();
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, help, e) = run(&["export", "--help"]);
    assert_eq!(code, 0, "{e}");
    assert!(help.contains("example"), "{help}");
    let path = dir().join("example.npz");
    let (code, _, e) = run(&["export", "example", "--out", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{e}");
    let mdp = irlf_cli::bundle::read_bundle(&path, &Limits::default()).unwrap();
    assert_eq!((mdp.n_states(), mdp.n_actions()), (2, 2));
    let w_d = Npz::open(&path, &Limits::default())
        .unwrap()
        .f64s_of("w_d")
        .unwrap()
        .data;
    assert_eq!(w_d, [1.0]);
    // Without the switch, the command does not know it.
    let (code, _, e) = irlf(&["export", "example", "--out", path.to_str().unwrap()]);
    assert_eq!(code, 2, "{e}");
}

#[test]
fn kinds_of_failure_from_repeated_failure_flags() {
    let d = dir();
    let mdp = d.join("factory.npz");
    let (code, _, e) = irlf(&["export", "factory", "--out", mdp.to_str().unwrap()]);
    assert_eq!(code, 0, "{e}");
    // Three files of 15-step runs of the 512-state model (read unchecked).
    let runs = |path: &Path, shift: u32| {
        let lines: Vec<String> = (0..4u32)
            .map(|i| {
                let s: Vec<u32> = (0..15).map(|t| (i * 7 + t * 3 + shift) % 512).collect();
                let a: Vec<u32> = (0..15).map(|t| (i + t + shift) % 10).collect();
                serde_json::json!({"states": s, "actions": a}).to_string()
            })
            .collect();
        std::fs::write(path, lines.join("\n")).unwrap();
    };
    let (success, hit, block) = (
        d.join("ok.jsonl"),
        d.join("hit.jsonl"),
        d.join("block.jsonl"),
    );
    runs(&success, 0);
    runs(&hit, 100);
    runs(&block, 200);
    let out = d.join("kinds.npz");
    let learn = |extra: &[&str]| {
        let mut args = vec![
            "learn",
            mdp.to_str().unwrap(),
            "--unchecked-demos",
            "--success",
            success.to_str().unwrap(),
            "--algo",
            "irlf",
            "--horizon",
            "15",
            "--iterations",
            "4",
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ];
        args.extend(extra);
        irlf(&args)
    };
    let summary = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap()).unwrap()
    };

    // Two kinds: one named on the command line, one after its file; a
    // lambda for every kind and one for the named kind.
    let named = format!("collide={}", hit.to_str().unwrap());
    let (code, _, e) = learn(&[
        "--failure",
        &named,
        "--failure",
        block.to_str().unwrap(),
        "--lambda",
        "2",
        "--lambda",
        "collide=5",
    ]);
    assert_eq!(code, 0, "{e}");
    let s = summary();
    let kinds = s["failure_kinds"].as_array().unwrap();
    let got: Vec<(&str, &str)> = (kinds.iter())
        .map(|k| (k["name"].as_str().unwrap(), k["schedule"].as_str().unwrap()))
        .collect();
    assert_eq!(got, [("collide", "lambda 5"), ("block", "lambda 2")]);
    let mut npz = Npz::open(&out, &Limits::default()).unwrap();
    assert!(!npz.has("weights_failure"));
    let returned = s["returned_iteration"].as_u64().unwrap() as usize;
    for (i, (k, name)) in kinds.iter().zip(["collide", "block"]).enumerate() {
        let w = npz
            .f64s_of(&format!("weights_failure_{name}"))
            .unwrap()
            .data;
        let in_summary: Vec<f64> = serde_json::from_value(k["weights"].clone()).unwrap();
        assert_eq!(w, in_summary);
        let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert_eq!(k["weights_norm"].as_f64().unwrap(), norm);
        let lambda = s["history"][returned]["failure_kinds"][i]["lambda"].as_f64();
        assert_eq!(lambda, Some([5.0, 2.0][i]));
    }
    // Several kinds' multipliers lie one after another in weights_failure.
    assert_eq!(s["weights_failure"].as_array().unwrap().len(), 10);

    // One set keeps the paper's array name and has one entry.
    let (code, _, e) = learn(&["--failure", hit.to_str().unwrap(), "--lambda", "3"]);
    assert_eq!(code, 0, "{e}");
    let s = summary();
    assert_eq!(s["failure_kinds"].as_array().unwrap().len(), 1);
    assert_eq!(s["failure_kinds"][0]["name"], "hit");
    let mut npz = Npz::open(&out, &Limits::default()).unwrap();
    assert_eq!(
        npz.f64s_of("weights_failure").unwrap().data,
        serde_json::from_value::<Vec<f64>>(s["weights_failure"].clone()).unwrap()
    );

    // A kind named twice, and a lambda for a kind no --failure names.
    let twice = format!("hit={}", block.to_str().unwrap());
    for (extra, want) in [
        (
            vec!["--failure", hit.to_str().unwrap(), "--failure", &twice],
            "already given",
        ),
        (
            vec!["--failure", hit.to_str().unwrap(), "--lambda", "walk=2"],
            "no --failure names",
        ),
    ] {
        let (code, _, e) = learn(&extra);
        assert_eq!(code, 2, "{e}");
        assert!(e.contains(want), "{e}");
    }
}
