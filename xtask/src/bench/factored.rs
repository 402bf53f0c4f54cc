//! `--models factored`: the navigation-sized factored model against its
//! own CSR, each in a process of its own, with the floor probe beside it.

use std::time::Instant;

use anyhow::{Context, Result};
use mdp_core::{Dynamics, Features};
use serde_json::{json, Value};
use soft_planner::Isa;

use super::core::{log_pair, measure_kernels, Extras};
use super::timing::{Rounds, THREADS};
use super::{peak_rss_bytes, Opts};
use crate::project_root;

/// Horizons of the factored comparison.
pub(crate) const FACTORED_HORIZONS: [usize; 2] = [15, 30];

/// The factored navigation-sized model against the same model as CSR. Each
/// runs in a process of its own (`--phase factored`, `--phase
/// factored-csr`), so that each one's peak resident set is its own; the
/// stream read measured here is passed on for the bandwidth fractions.
pub(crate) fn factored(
    opts: &Opts,
    stream: &serde_json::Map<String, Value>,
) -> Result<(Value, Value)> {
    let exe = std::env::current_exe().context("locating the xtask binary")?;
    let dir = project_root().join("target/bench");
    std::fs::create_dir_all(&dir)?;
    let stream_arg = format!(
        "{},{}",
        stream["1"].as_f64().unwrap_or(f64::NAN),
        stream["2"].as_f64().unwrap_or(f64::NAN)
    );
    let mut reports = Vec::new();
    for phase in ["factored", "factored-csr"] {
        let out = dir.join(format!("{phase}.phase.json"));
        let mut cmd = std::process::Command::new(&exe);
        cmd.args(["bench", "--phase", phase, "--out"])
            .arg(&out)
            .args(["--stream-gbps", &stream_arg])
            .args(["--repeats", &opts.repeats.to_string()])
            .args(["--learner-runs", &opts.learner_runs.to_string()])
            .args(["--seed", &opts.seed.to_string()]);
        if opts.quick {
            cmd.arg("--quick");
        }
        let status = cmd
            .status()
            .with_context(|| format!("running phase {phase}"))?;
        anyhow::ensure!(status.success(), "bench phase {phase} failed: {status}");
        let text = std::fs::read_to_string(&out)?;
        reports.push(serde_json::from_str::<Value>(&text)?);
        std::fs::remove_file(&out).ok();
    }
    let csr = reports.pop().expect("two phases");
    let mut fac = reports.pop().expect("two phases");
    // How much faster the factored model runs each kernel, per horizon and
    // thread count (fastest / fastest, same run).
    let mut ratio = serde_json::Map::new();
    for h in FACTORED_HORIZONS {
        let key = format!("h{h}");
        let mut per = serde_json::Map::new();
        for t in ["1", "2"] {
            let mut k = serde_json::Map::new();
            for m in [
                "backward_s",
                "forward_s",
                "features_s",
                "maxent_iteration_s",
                "irlf_iteration_s",
            ] {
                let f = fac[&key]["threads"][t][m].as_f64().unwrap_or(f64::NAN);
                let c = csr[&key]["threads"][t][m].as_f64().unwrap_or(f64::NAN);
                k.insert(m.trim_end_matches("_s").to_string(), json!(c / f));
            }
            per.insert(t.to_string(), Value::Object(k));
        }
        ratio.insert(key, Value::Object(per));
    }
    fac.as_object_mut()
        .expect("an object")
        .insert("speedup_over_csr".into(), Value::Object(ratio));
    Ok((fac, csr))
}

pub(crate) fn parse_stream(arg: Option<&str>) -> Result<serde_json::Map<String, Value>> {
    let mut m = serde_json::Map::new();
    let parts: Vec<f64> = match arg {
        Some(a) => a
            .split(',')
            .map(|x| x.parse::<f64>().map_err(anyhow::Error::from))
            .collect::<Result<_>>()?,
        None => vec![f64::NAN, f64::NAN],
    };
    anyhow::ensure!(parts.len() == 2, "--stream-gbps takes two numbers");
    m.insert("1".into(), json!(parts[0]));
    m.insert("2".into(), json!(parts[1]));
    Ok(m)
}

/// One factored phase, in its own process: builds the navigation-sized
/// factored model (or, `quick`, a 9 x 9 by 9 x 9 x 16 one) with its
/// state-action features, and times every kernel at each horizon on the
/// factored model (`factored`) or on its CSR (`factored-csr`).
pub(crate) fn factored_phase(
    phase: &str,
    opts: &Opts,
    stream: &serde_json::Map<String, Value>,
) -> Result<Value> {
    let spec = if opts.quick {
        mdp_core::SyntheticFactored {
            grid: (9, 9),
            passive: (9, 9, 16),
            ..mdp_core::SyntheticFactored::navigation_scale(opts.seed)
        }
    } else {
        mdp_core::SyntheticFactored::navigation_scale(opts.seed)
    };
    eprintln!(
        "[{phase}] building a factored model: {} x {} robot cells, {} x {} x {} person states, 9 actions, {} state-action features ({}-{} active) ...",
        spec.grid.0, spec.grid.1, spec.passive.0, spec.passive.1, spec.passive.2,
        spec.n_features, spec.active.0, spec.active.1
    );
    let t0 = Instant::now();
    let (f, phi) = spec.build()?;
    let build_s = t0.elapsed().as_secs_f64();
    let rounds = Rounds::new()?;
    let mut model = json!({
        "n_states": f.n_states(),
        "n_actions": f.n_actions(),
        "n_features": phi.n_features(),
        "factor_states": f.factor_states(),
        "factor_nnz": f.factor_nnz(),
        "nnz_equivalent": f.nnz_equivalent(),
        "nnz": f.nnz_equivalent(),
        "features_bytes": phi.memory_bytes(),
        "seed": opts.seed,
    });
    let m = model.as_object_mut().expect("an object");
    let mut report = serde_json::Map::new();
    match phase {
        "factored" => {
            m.insert("bytes".into(), json!(f.memory_bytes()));
            m.insert(
                "csr_equivalent_bytes".into(),
                json!(f.csr_equivalent_bytes()),
            );
            m.insert(
                "storage".into(),
                json!("FactoredTransition: a robot factor (rows c*A + a) and a person factor (rows p), f64 CSR each"),
            );
            m.insert("build_s".into(), json!(build_s));
            report.extend(measure_horizons(&f, &phi, &rounds, opts, stream, phase)?);
        }
        "factored-csr" => {
            let t0 = Instant::now();
            let csr = f.to_csr()?;
            let csr_s = t0.elapsed().as_secs_f64();
            m.insert("bytes".into(), json!(csr.memory_bytes()));
            m.insert("nnz".into(), json!(csr.nnz()));
            m.insert(
                "storage".into(),
                json!("the factored model materialised by to_csr(): Transition, f64 probabilities, usize row pointers, u32 successors"),
            );
            m.insert("build_s".into(), json!(build_s + csr_s));
            eprintln!(
                "[{phase}] CSR: {} non-zeros, {:.0} MB (built in {csr_s:.1} s)",
                csr.nnz(),
                csr.memory_bytes() as f64 / 1e6
            );
            drop(f);
            report.extend(measure_horizons(&csr, &phi, &rounds, opts, stream, phase)?);
        }
        other => anyhow::bail!("unknown bench phase {other:?}"),
    }
    report.insert("model".into(), model);
    report.insert("peak_rss_bytes".into(), json!(peak_rss_bytes()));
    Ok(Value::Object(report))
}

/// [`measure_kernels`] at every horizon of the factored comparison.
pub(crate) fn measure_horizons<D: Dynamics>(
    d: &D,
    phi: &Features,
    rounds: &Rounds,
    opts: &Opts,
    stream: &serde_json::Map<String, Value>,
    phase: &str,
) -> Result<serde_json::Map<String, Value>> {
    let mut r = serde_json::Map::new();
    for h in FACTORED_HORIZONS {
        eprintln!("[{phase}] h = {h}");
        let extras = Extras {
            baseline_isa: false,
            protocol: phase == "factored",
        };
        let mut v = measure_kernels(d, phi, h, rounds, opts, stream, extras)?;
        if phase == "factored" {
            measure_floor(&mut v, d.n_states(), d.n_actions(), h, rounds, opts.repeats);
        }
        r.insert(format!("h{h}"), v);
    }
    Ok(r)
}

/// The floor probe of [`crate::floor`] for `S` states, `A` actions and
/// horizon `h` on both pools, written into `v["threads"][N]`:
/// `floor_backward_s`, `floor_forward_s`, their sum `floor_s`, `exp_s`, and
/// the MCE IRL iteration's ratio to `floor_s + exp_s`
/// (`maxent_iteration_over_floor`).
pub(crate) fn measure_floor(
    v: &mut Value,
    s_n: usize,
    a_n: usize,
    h: usize,
    rounds: &Rounds,
    repeats: usize,
) {
    let mut w = crate::floor::FloorArrays::new(s_n, a_n, h);
    eprintln!(
        "floor probe: {:.2} GB of reward, policy, vectors and occupancy",
        w.bytes() as f64 / 1e9
    );
    let back = rounds.run(repeats, || crate::floor::backward_floor(&mut w));
    log_pair("floor: backward streaming (no transition, no exp)", &back);
    let fwd = rounds.run(repeats, || crate::floor::forward_floor(&mut w));
    log_pair("floor: forward streaming (no transition)", &fwd);
    drop(w);
    let isa = Isa::detect();
    let exp = rounds.run(repeats, || {
        std::hint::black_box(crate::floor::exp_only(h * s_n * a_n, a_n, isa));
    });
    log_pair(
        &format!("floor: the plan's exponentials alone ({isa:?})"),
        &exp,
    );
    for (i, threads) in THREADS.iter().enumerate() {
        let t = &mut v["threads"][threads.to_string()];
        let floor = back.min(i) + fwd.min(i);
        let iteration = t["maxent_iteration_s"].as_f64().unwrap_or(f64::NAN);
        if let Some(t) = t.as_object_mut() {
            t.insert("floor_backward_s".into(), json!(back.min(i)));
            t.insert("floor_forward_s".into(), json!(fwd.min(i)));
            t.insert("floor_s".into(), json!(floor));
            t.insert("exp_s".into(), json!(exp.min(i)));
            t.insert(
                "maxent_iteration_over_floor".into(),
                json!(iteration / (floor + exp.min(i))),
            );
        }
    }
}

pub(crate) fn print_factored_summary(f: &Value, c: &Value) {
    let m = &f["model"];
    let gb = |v: &Value| v.as_f64().unwrap_or(f64::NAN) / 1e9;
    println!(
        "
factored model: {} + {} factor non-zeros ({} as CSR), {:.4} GB against {:.2} GB as CSR; peak RSS {:.2} GB factored, {:.2} GB CSR (separate processes)",
        m["factor_nnz"][0],
        m["factor_nnz"][1],
        m["nnz_equivalent"],
        gb(&m["bytes"]),
        gb(&c["model"]["bytes"]),
        gb(&f["peak_rss_bytes"]),
        gb(&c["peak_rss_bytes"])
    );
    for h in FACTORED_HORIZONS {
        let r = &f["speedup_over_csr"][format!("h{h}")];
        let s = |t: &str, k: &str| r[t][k].as_f64().unwrap_or(f64::NAN);
        println!(
            "factored over CSR, h = {h}: MCE IRL iteration {:.2}x (1 thread) / {:.2}x (2 threads); backward {:.2}x / {:.2}x, forward {:.2}x / {:.2}x",
            s("1", "maxent_iteration"),
            s("2", "maxent_iteration"),
            s("1", "backward"),
            s("2", "backward"),
            s("1", "forward"),
            s("2", "forward")
        );
    }
}
