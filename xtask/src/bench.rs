//! `cargo xtask bench`: the core kernels at the paper's scale.
//!
//! Builds a seeded random sparse MDP of 837,808 states x 9 actions with 4
//! successors per row and 1401 sparse binary state features (8 active per
//! state), then times, with 1 and 2 threads: one soft backward pass
//! (time-indexed, h = 15), one forward pass, one feature-expectation pass,
//! one whole MCE IRL iteration and one IRLF iteration. It also measures a
//! STREAM-like read of a 1 GiB array to put each pass's effective bandwidth
//! in proportion, and the peak resident set. Results go to
//! `target/bench/core.json` and to stdout as a table.
//!
//! The 1- and 2-thread timings are interleaved: each round times a kernel on
//! one pool and then on the other, seconds apart. On a shared host, whose
//! memory bandwidth comes and goes over minutes, a ratio of two timings
//! taken minutes apart measures the host as much as the code; the paired
//! speed-up (`speedup_2_threads_paired`) compares timings taken under the
//! same conditions. The stream read is taken at the start and again at the
//! end (`stream_read_gbps_end`), to show how far the host drifted.
//!
//! `--models factored` (part of the default `all`) times a factored model of
//! the social-navigation size: a 15 x 15 robot grid (9 actions, 3-4
//! successors per move, 1 for stop) times a 15 x 15 x 16 person space (1-6
//! successors), 810,000 states, with 1,401 sparse binary state-action
//! features (6-10 active per pair), at h = 15 and h = 30, as a
//! `FactoredTransition` and as its `to_csr()`. Each runs in a process of its
//! own (`--phase`), so `factored.peak_rss_bytes` and
//! `factored_csr.peak_rss_bytes` are each model's own;
//! `factored.speedup_over_csr` divides the CSR's fastest times by the
//! factored model's. Beside the factored model's timings runs the floor
//! probe of [`crate::floor`] (`floor_s`, `exp_s`,
//! `maxent_iteration_over_floor` per thread count): what the same passes
//! cost on this machine with no transition work and no exponentials, and
//! the exponentials alone.
//!
//! `--models convergence` (not part of `all`: it runs minutes of fits)
//! compares the optimizers instead; see [`crate::convergence`].
//!
//! What a second thread can gain on this host at all is measured beside the
//! kernels (`host.start`, `host.end`): the paired speed-up of the stream read
//! (the ceiling for a memory-bound pass) and of a compute probe that touches
//! only L1 (the ceiling for any pass). On two idle cores both are near 2; on
//! a shared host a neighbour on the same physical core, or a clock that
//! drops when both cores run, pulls them down, and no kernel can beat them.
//! The compute probe also runs right after every kernel timing, on the same
//! pool, so each paired speed-up has beside it what the host gave in the same
//! rounds (`host_compute_speedup_paired`).

use std::time::Instant;

use anyhow::{Context, Result};
use experiment::Protocol;
use feature_expect::{feature_expectations, ForwardPass, Granularity, Occupancy};
use irl_maxent::{Demonstrations, InitialWeights, IterationView, LearnConfig};
use irlf::{Failures, Irlf, IrlfConfig};
use mdp_core::{CompactTransition, Dynamics, Features, Par, StartDistribution, SyntheticMdp};
use serde_json::{json, Value};
use soft_planner::{exp_nonpositive, Isa, PlanSpec, Policy, SoftPlanner};

use crate::{project_root, Flags};

const HORIZON: usize = 15;

/// Successors of `s` lie within this many states of `s` in the main model.
const WINDOW: usize = 1024;

pub fn run(args: &[String]) -> Result<()> {
    let mut flags = Flags::new(args);
    let quick = flags.switch("--quick");
    let repeats: usize = flags
        .value("--repeats")?
        .unwrap_or(if quick { 2 } else { 3 });
    let learner_runs: usize = flags
        .value("--learner-runs")?
        .unwrap_or(if quick { 1 } else { 2 });
    let seed: u64 = flags.value("--seed")?.unwrap_or(2016);
    let out: Option<String> = flags.value("--out")?;
    let models: String = flags
        .value("--models")?
        .unwrap_or_else(|| "all".to_string());
    // Internal: one factored phase in a process of its own (see `factored`).
    let phase: Option<String> = flags.value("--phase")?;
    let stream_arg: Option<String> = flags.value("--stream-gbps")?;
    flags.finish()?;
    let opts = Opts {
        quick,
        repeats,
        learner_runs,
        seed,
    };
    if let Some(phase) = phase {
        let out = out.context("--phase needs --out")?;
        let stream = parse_stream(stream_arg.as_deref())?;
        let report = factored_phase(&phase, &opts, &stream)?;
        return write_json(std::path::Path::new(&out), &report);
    }
    if models == "convergence" {
        let report = crate::convergence::run(quick, seed)?;
        let path = match out {
            Some(p) => std::path::PathBuf::from(p),
            None => project_root().join("target/bench/convergence.json"),
        };
        write_json(&path, &report)?;
        println!("wrote {}", path.display());
        return Ok(());
    }
    let (with_main, with_uniform, with_factored) = match models.as_str() {
        "all" => (true, true, true),
        "both" => (true, true, false),
        "main" => (true, false, false),
        "factored" => (false, false, true),
        other => {
            anyhow::bail!("--models takes all, both, main, factored or convergence, not {other:?}")
        }
    };

    let n_states = if quick { 50_000 } else { 837_808 };
    let local = SyntheticMdp {
        n_states,
        successor_window: Some(WINDOW),
        ..SyntheticMdp::paper_scale(seed)
    };
    let uniform = SyntheticMdp {
        n_states,
        ..SyntheticMdp::paper_scale(seed)
    };

    let rounds = Rounds::new()?;
    let host_start = rounds.host(repeats.max(HOST_ROUNDS));
    let stream = &host_start.stream_gbps;
    let local_report = if with_main {
        measure(&local, &rounds, &opts, stream, true)?
    } else {
        Value::Null
    };
    let uniform_report = if with_uniform {
        measure(&uniform, &rounds, &opts, stream, false)?
    } else {
        Value::Null
    };
    let factored_report = if with_factored {
        Some(factored(&opts, stream)?)
    } else {
        None
    };
    let host_end = rounds.host(repeats.max(HOST_ROUNDS));
    let stream_end = &host_end.stream_gbps;
    let peak = peak_rss_bytes();

    let mut report = if with_main {
        local_report.clone()
    } else {
        json!({})
    };
    let obj = report.as_object_mut().expect("an object");
    obj.insert("stream_read_gbps".into(), Value::Object(stream.clone()));
    obj.insert(
        "stream_read_gbps_end".into(),
        Value::Object(stream_end.clone()),
    );
    obj.insert(
        "host".into(),
        json!({ "start": host_start.report, "end": host_end.report }),
    );
    if with_uniform {
        obj.insert("uniform_successors".into(), uniform_report.clone());
    }
    if let Some((f, c)) = &factored_report {
        obj.insert("factored".into(), f.clone());
        obj.insert("factored_csr".into(), c.clone());
    }
    obj.insert("peak_rss_bytes".into(), json!(peak));
    obj.insert(
        "versions".into(),
        json!({ "rustc": rustc_version(), "irlf-rs": env!("CARGO_PKG_VERSION") }),
    );

    let path = match out {
        Some(p) => std::path::PathBuf::from(p),
        None => project_root().join("target/bench/core.json"),
    };
    write_json(&path, &report)?;

    let mut tables = Vec::new();
    if with_main {
        tables.push((
            format!("successors within +-{WINDOW} states (main), f64 Transition"),
            &local_report,
            &local_report["model"],
            HORIZON,
        ));
    }
    if !local_report["compact"].is_null() {
        tables.push((
            format!("successors within +-{WINDOW} states (main), f32 CompactTransition"),
            &local_report["compact"],
            &local_report["model"],
            HORIZON,
        ));
    }
    if !uniform_report.is_null() {
        tables.push((
            "successors uniform over all states, f64 Transition".to_string(),
            &uniform_report,
            &uniform_report["model"],
            HORIZON,
        ));
    }
    if let Some((f, c)) = &factored_report {
        for h in FACTORED_HORIZONS {
            let key = format!("h{h}");
            tables.push((
                "navigation-sized, FactoredTransition".to_string(),
                &f[&key],
                &f["model"],
                h,
            ));
            tables.push((
                "navigation-sized, the same model as CSR (to_csr)".to_string(),
                &c[&key],
                &c["model"],
                h,
            ));
        }
    }
    for (name, r, model, h) in tables {
        print_table(&name, r, model, h);
    }
    if let Some((f, c)) = &factored_report {
        print_factored_summary(f, c);
    }
    let g = |m: &serde_json::Map<String, Value>, t: &str| m[t].as_f64().unwrap_or(f64::NAN);
    println!(
        "stream read [GB/s]: {:.2} (1 thread), {:.2} (2 threads); at the end {:.2} / {:.2}",
        g(stream, "1"),
        g(stream, "2"),
        g(stream_end, "1"),
        g(stream_end, "2")
    );
    let h = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    println!(
        "what the host gives a second thread (paired, start / end): compute probe {:.2}x / {:.2}x, stream read {:.2}x / {:.2}x",
        h(&host_start.report, "compute_speedup_paired"),
        h(&host_end.report, "compute_speedup_paired"),
        h(&host_start.report, "stream_speedup_paired"),
        h(&host_end.report, "stream_speedup_paired")
    );
    println!("peak RSS: {:.2} GB", peak as f64 / 1e9);
    println!("wrote {}", path.display());
    Ok(())
}

/// Settings shared by every measurement.
struct Opts {
    quick: bool,
    repeats: usize,
    learner_runs: usize,
    seed: u64,
}

fn write_json(path: &std::path::Path, report: &Value) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    mdp_core::write_atomic(path, serde_json::to_string_pretty(report)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Horizons of the factored comparison.
const FACTORED_HORIZONS: [usize; 2] = [15, 30];

/// The factored navigation-sized model against the same model as CSR. Each
/// runs in a process of its own (`--phase factored`, `--phase
/// factored-csr`), so that each one's peak resident set is its own; the
/// stream read measured here is passed on for the bandwidth fractions.
fn factored(opts: &Opts, stream: &serde_json::Map<String, Value>) -> Result<(Value, Value)> {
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

fn parse_stream(arg: Option<&str>) -> Result<serde_json::Map<String, Value>> {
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
fn factored_phase(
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
fn measure_horizons<D: Dynamics>(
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
        let mut v = measure_kernels(d, phi, h, rounds, opts, stream, false)?;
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
fn measure_floor(v: &mut Value, s_n: usize, a_n: usize, h: usize, rounds: &Rounds, repeats: usize) {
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

fn print_factored_summary(f: &Value, c: &Value) {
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

fn print_table(name: &str, r: &Value, m: &Value, horizon: usize) {
    println!(
        "\nmodel ({name}): {} states x {} actions, {} non-zeros, {} features; h = {horizon}",
        m["n_states"], m["n_actions"], m["nnz"], m["n_features"]
    );
    println!("{:<34} {:>10} {:>10}", "", "1 thread", "2 threads");
    let keys = [
        ("backward_s", "backward pass [s]"),
        ("backward_median_s", "  median over rounds [s]"),
        ("backward_baseline_isa_s", "backward, baseline kernel [s]"),
        ("forward_s", "forward pass [s]"),
        ("forward_median_s", "  median over rounds [s]"),
        ("forward_state_action_s", "forward, state-action occ. [s]"),
        ("features_s", "feature expectations [s]"),
        ("maxent_iteration_s", "MCE IRL iteration [s]"),
        ("maxent_iteration_median_s", "  median over iterations [s]"),
        ("irlf_iteration_s", "IRLF iteration [s]"),
        ("irlf_iteration_median_s", "  median over iterations [s]"),
        ("floor_s", "floor: streaming only [s]"),
        ("exp_s", "floor: exponentials only [s]"),
        (
            "maxent_iteration_over_floor",
            "MCE IRL iteration / (floor + exp)",
        ),
        ("backward_gbps", "backward [GB/s]"),
        ("forward_gbps", "forward [GB/s]"),
        ("backward_fraction_of_stream", "backward / stream read"),
        ("forward_fraction_of_stream", "forward / stream read"),
    ];
    for (key, label) in keys {
        let v: Vec<f64> = ["1", "2"]
            .iter()
            .map(|t| r["threads"][t][key].as_f64().unwrap_or(f64::NAN))
            .collect();
        if v.iter().all(|x| x.is_nan()) {
            // Not measured for this model (the floor probe runs on the
            // factored model only).
            continue;
        }
        println!("{label:<34} {:>10.3} {:>10.3}", v[0], v[1]);
    }
    for (key, label) in [
        ("speedup_2_threads", "2-thread speed-up (fastest / fastest)"),
        (
            "speedup_2_threads_paired",
            "  paired (median over rounds of the ratio within a round)",
        ),
        (
            "host_compute_speedup_paired",
            "  compute probe in the same rounds (the host's ceiling)",
        ),
    ] {
        let s = |k: &str| r[key][k].as_f64().unwrap_or(f64::NAN);
        println!(
            "{label}: backward {:.2}x, forward {:.2}x, MCE IRL iteration {:.2}x, IRLF iteration {:.2}x",
            s("backward"),
            s("forward"),
            s("maxent_iteration"),
            s("irlf_iteration")
        );
    }
}

/// Builds `spec` and times every kernel with 1 and 2 threads.
fn measure(
    spec: &SyntheticMdp,
    rounds: &Rounds,
    opts: &Opts,
    stream: &serde_json::Map<String, Value>,
    with_compact: bool,
) -> Result<Value> {
    let (repeats, learner_runs, seed) = (opts.repeats, opts.learner_runs, opts.seed);
    eprintln!(
        "building a random MDP: {} states x {} actions, {} successors ({}), {} features ({} active) ...",
        spec.n_states,
        spec.n_actions,
        spec.successors,
        match spec.successor_window {
            Some(w) => format!("within +-{w} states"),
            None => "uniform over all states".to_string(),
        },
        spec.n_features,
        spec.active_features
    );
    let t0 = Instant::now();
    let mdp = spec.build()?;
    let build_s = t0.elapsed().as_secs_f64();
    let (s_n, a_n) = (mdp.n_states(), mdp.n_actions());
    let nnz = mdp.transition().nnz();
    eprintln!(
        "built in {build_s:.2} s ({nnz} non-zeros, {:.0} MB)",
        mdp.transition().memory_bytes() as f64 / 1e6
    );

    let k = mdp.features().n_features();
    let exact = measure_kernels(
        mdp.transition(),
        mdp.features(),
        HORIZON,
        rounds,
        opts,
        stream,
        true,
    )?;
    let compact = if with_compact {
        let t0 = Instant::now();
        let c = CompactTransition::from_transition(mdp.transition())?;
        let compact_build_s = t0.elapsed().as_secs_f64();
        eprintln!(
            "compact model: {:.0} MB, worst row-sum error {:.2e} (built in {compact_build_s:.2} s)",
            c.memory_bytes() as f64 / 1e6,
            c.max_row_error()
        );
        let mut r = measure_kernels(&c, mdp.features(), HORIZON, rounds, opts, stream, true)?;
        let obj = r.as_object_mut().expect("an object");
        obj.insert("transition_bytes".into(), json!(c.memory_bytes()));
        obj.insert("max_row_error".into(), json!(c.max_row_error()));
        obj.insert("build_s".into(), json!(compact_build_s));
        obj.insert(
            "storage".into(),
            json!("f32 probabilities, u32 row pointers and successors (CompactTransition)"),
        );
        r
    } else {
        Value::Null
    };
    let mut report = json!({
        "model": {
            "n_states": s_n,
            "n_actions": a_n,
            "nnz": nnz,
            "n_features": k,
            "active_features_per_state": spec.active_features,
            "successors": match spec.successor_window {
                Some(w) => format!("{} distinct, uniform within +-{w} states of s", spec.successors),
                None => format!("{} distinct, uniform over all states", spec.successors),
            },
            "transition_bytes": mdp.transition().memory_bytes(),
            "storage": "f64 probabilities, usize row pointers, u32 successors (Transition)",
            "build_s": build_s,
            "seed": seed,
        },
        "config": {
            "horizon": HORIZON,
            "plan": "time-indexed, undiscounted",
            "start_distribution": "uniform over all states (every row is touched at every step); IRLF's F: 59 states",
            "repeats": repeats,
            "learner_runs": learner_runs,
            "statistic": "kernels: one warm-up per thread count, then `repeats` rounds, each timing the kernel with 1 and 2 threads seconds apart (order alternating between rounds); `*_s` is the fastest, `*_median_s` the median. Learners: `learner_runs` rounds of one fit per thread count, 8 timed iterations each; fastest and median iteration. `speedup_2_threads` divides the fastest times; `speedup_2_threads_paired` is the median over rounds of the ratio within a round. `host_compute_speedup_paired` is the same statistic for the compute probe (L1-only work of fixed size) timed right after each kernel timing on the same pool: what the host gave a second thread in those rounds. `*_fraction_of_stream` divides the fastest pass's bandwidth by the fastest stream read (`stream_read_gbps`, taken at the start; `stream_read_gbps_end` at the end)",
            "forward_chunks": feature_expect::DEFAULT_CHUNKS,
            "backup_isa": format!("{:?}", Isa::detect()),
        },
    });
    let obj = report.as_object_mut().expect("an object");
    for (key, value) in exact.as_object().expect("an object") {
        obj.insert(key.clone(), value.clone());
    }
    if !compact.is_null() {
        obj.insert("compact".into(), compact);
    }
    Ok(report)
}

/// Rounds of the host measurements ([`Rounds::host`]), at least.
const HOST_ROUNDS: usize = 5;

/// Thread counts the benchmark compares.
const THREADS: [usize; 2] = [1, 2];

/// One kernel's timings on every pool, taken in interleaved rounds (see
/// [`Rounds::run`]): `secs[i][r]` on pool `i` in round `r`; `probe[i][r]`
/// is the compute probe's time right after it on the same pool (empty when
/// the probe itself is what was timed).
#[derive(Clone)]
struct Timings {
    secs: [Vec<f64>; 2],
    probe: [Vec<f64>; 2],
}

impl Timings {
    fn min(&self, i: usize) -> f64 {
        self.secs[i].iter().copied().fold(f64::INFINITY, f64::min)
    }

    fn median(&self, i: usize) -> f64 {
        median(&self.secs[i])
    }

    /// The median over rounds of the 1-thread / 2-thread time ratio: both
    /// timings of a round are seconds apart, so a slow spell of the host
    /// slows both and leaves the ratio.
    fn paired_speedup(&self) -> f64 {
        paired_speedup(&self.secs)
    }

    /// The compute probe's paired speed-up over the same rounds: what the
    /// host gave a second thread while the kernel was measured.
    fn probe_speedup(&self) -> f64 {
        paired_speedup(&self.probe)
    }
}

/// The median over rounds `r` of `secs[0][r] / secs[1][r]`.
fn paired_speedup(secs: &[Vec<f64>; 2]) -> f64 {
    let r: Vec<f64> = secs[0].iter().zip(&secs[1]).map(|(a, b)| a / b).collect();
    median(&r)
}

/// The pool of each timing in `rounds` interleaved rounds: both pools in
/// every round, the order alternating between rounds (0, 1 / 1, 0 / ...).
fn interleaved(rounds: usize) -> impl Iterator<Item = usize> {
    (0..rounds).flat_map(|r| if r % 2 == 0 { [0, 1] } else { [1, 0] })
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Learner fits in interleaved rounds (see [`Rounds::learner`]).
struct Gaps {
    /// Iteration gaps: `[pool][round][iteration]`.
    gaps: [Vec<Vec<f64>>; 2],
    /// The compute probe right after each fit: `[pool][round]`.
    probe: [Vec<f64>; 2],
}

/// What [`Rounds::host`] measured: the fastest stream read per thread count
/// (GB/s, keyed `"1"`, `"2"`) and the whole measurement for the report.
struct Host {
    stream_gbps: serde_json::Map<String, Value>,
    report: Value,
}

/// A 1-thread and a 2-thread pool.
struct Rounds {
    pools: [rayon::ThreadPool; 2],
}

impl Rounds {
    fn new() -> Result<Self> {
        let build = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build();
        Ok(Rounds {
            pools: [build(THREADS[0])?, build(THREADS[1])?],
        })
    }

    /// What the host gives a second thread, measured like the kernels: the
    /// STREAM-like read of a 1 GiB array and a compute probe that needs no
    /// memory at all ([`compute_probe`]), each in `repeats` interleaved
    /// rounds. The probe's paired speed-up is the most any kernel could gain
    /// from a second thread on this host at this time (2.0 on two idle
    /// cores; less when a neighbour shares a core or the clock drops as both
    /// cores run), the stream read's the most a memory-bound kernel could.
    /// The 1 GiB array lives only for this call, so it does not add to the
    /// peak resident set measured with the models.
    fn host(&self, repeats: usize) -> Host {
        let array = self.pools[1].install(stream_array);
        let bytes = (array.len() * 8) as f64;
        let stream = self.rounds(repeats, false, || {
            std::hint::black_box(stream_read(&array));
        });
        drop(array);
        let compute = self.rounds(repeats, false, || {
            std::hint::black_box(compute_probe(PROBE_SWEEPS));
        });
        let mut stream_gbps = serde_json::Map::new();
        let mut compute_s = serde_json::Map::new();
        for (i, threads) in THREADS.iter().enumerate() {
            stream_gbps.insert(threads.to_string(), json!(bytes / stream.min(i) / 1e9));
            compute_s.insert(threads.to_string(), json!(compute.min(i)));
        }
        let host = Host {
            stream_gbps,
            report: json!({
                "stream_speedup_paired": stream.paired_speedup(),
                "compute_probe_s": compute_s,
                "compute_speedup": compute.min(0) / compute.min(1),
                "compute_speedup_paired": compute.paired_speedup(),
                "rounds": repeats,
            }),
        };
        eprintln!(
            "stream read {:.2} / {:.2} GB/s (1 / 2 threads, paired speed-up {:.2}x); compute probe {:.3} / {:.3} s (paired speed-up {:.2}x)",
            bytes / stream.min(0) / 1e9,
            bytes / stream.min(1) / 1e9,
            stream.paired_speedup(),
            compute.min(0),
            compute.min(1),
            compute.paired_speedup()
        );
        host
    }

    /// Runs `f` once on each pool to warm up, then `rounds` times on each,
    /// alternating pools within a round and the order between rounds
    /// (1, 2 / 2, 1 / ...); after each timing, the compute probe on the same
    /// pool.
    fn run(&self, rounds: usize, f: impl FnMut() + Send) -> Timings {
        self.rounds(rounds, true, f)
    }

    /// [`Rounds::run`], with or without the probe after each timing.
    fn rounds(&self, rounds: usize, with_probe: bool, mut f: impl FnMut() + Send) -> Timings {
        for p in &self.pools {
            p.install(&mut f);
        }
        let mut t = Timings {
            secs: [Vec::new(), Vec::new()],
            probe: [Vec::new(), Vec::new()],
        };
        for i in interleaved(rounds) {
            t.secs[i].push(self.time(i, &mut f));
            if with_probe {
                t.probe[i].push(self.probe(i));
            }
        }
        t
    }

    /// Seconds `f` takes on pool `i`.
    fn time(&self, i: usize, f: &mut (impl FnMut() + Send)) -> f64 {
        self.pools[i].install(|| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
    }

    /// Seconds the compute probe takes on pool `i`.
    fn probe(&self, i: usize) -> f64 {
        self.time(i, &mut || {
            std::hint::black_box(compute_probe(PROBE_SWEEPS));
        })
    }

    /// The gaps between consecutive observer calls of `runs` learner fits
    /// on each pool, the pools alternating as in [`Rounds::run`]:
    /// `gaps[i][r]` are the gaps of the fit on pool `i` in round `r`, each
    /// fit followed by the compute probe on its pool.
    fn learner(
        &self,
        runs: usize,
        mut fit: impl FnMut(&mut dyn FnMut(&IterationView<'_>)) -> irl_maxent::Result<()> + Send,
    ) -> Result<Gaps> {
        let mut g = Gaps {
            gaps: [Vec::new(), Vec::new()],
            probe: [Vec::new(), Vec::new()],
        };
        for i in interleaved(runs) {
            g.gaps[i].push(self.pools[i].install(|| iteration_gaps(&mut fit))?);
            g.probe[i].push(self.probe(i));
        }
        Ok(g)
    }
}

/// Learner iteration statistics (see [`learner_stats`]).
struct LearnerStats {
    /// Fastest iteration per pool.
    min: [f64; 2],
    /// Median iteration per pool.
    median: [f64; 2],
    /// Median over rounds of the ratio of the two pools' median iterations.
    speedup: f64,
    /// The compute probe's paired speed-up over the same rounds.
    probe_speedup: f64,
}

/// The statistics of learner fits, logged as `what`.
fn learner_stats(what: &str, g: &Gaps) -> LearnerStats {
    let all = |i: usize| -> Vec<f64> { g.gaps[i].iter().flatten().copied().collect() };
    let min = |i: usize| all(i).into_iter().fold(f64::INFINITY, f64::min);
    let ratios: Vec<f64> = g.gaps[0]
        .iter()
        .zip(&g.gaps[1])
        .map(|(a, b)| median(a) / median(b))
        .collect();
    let st = LearnerStats {
        min: [min(0), min(1)],
        median: [median(&all(0)), median(&all(1))],
        speedup: median(&ratios),
        probe_speedup: paired_speedup(&g.probe),
    };
    eprintln!(
        "{what}: {:.3} / {:.3} s fastest, {:.3} / {:.3} s median (1 / 2 threads), paired speed-up {:.2}x (compute probe {:.2}x)",
        st.min[0], st.min[1], st.median[0], st.median[1], st.speedup, st.probe_speedup
    );
    st
}

/// Times every kernel on `dynamics` (with the features of `mdp`) with 1 and
/// 2 threads, interleaved: `threads`, `speedup_2_threads`,
/// `speedup_2_threads_paired` and `bytes_per_pass`.
fn measure_kernels<D: Dynamics>(
    dynamics: &D,
    phi: &Features,
    horizon: usize,
    rounds: &Rounds,
    opts: &Opts,
    stream: &serde_json::Map<String, Value>,
    with_baseline: bool,
) -> Result<Value> {
    let (repeats, learner_runs, seed) = (opts.repeats, opts.learner_runs, opts.seed);
    let s_n = dynamics.n_states();
    let k = phi.n_features();
    let w_true: Vec<f64> = (0..k)
        .map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0)
        .collect();
    let start_uniform = StartDistribution::uniform(s_n);
    let bytes = pass_bytes(dynamics, phi, horizon, 1);
    let bytes_two = pass_bytes(dynamics, phi, horizon, 2);

    let planner = SoftPlanner::new(PlanSpec::time_indexed(horizon), Par::Rayon);
    let baseline = planner.with_isa(Isa::Baseline);
    let reward = phi.reward(&w_true);
    let mut policy = Policy::empty();
    let backward = rounds.run(repeats, || {
        planner
            .plan_into(dynamics, &reward, &mut policy)
            .expect("valid request")
    });
    log_pair(&format!("backward ({:?} kernel)", planner.isa()), &backward);
    let backward_baseline = with_baseline.then(|| {
        let t = rounds.run(repeats, || {
            baseline
                .plan_into(dynamics, &reward, &mut policy)
                .expect("valid request")
        });
        log_pair("backward (baseline kernel)", &t);
        t
    });

    let mut fp = ForwardPass::new(Par::Rayon);
    let mut occ = Occupancy::new();
    let forward_sa = rounds.run(repeats, || {
        fp.occupancy_into(dynamics, &policy, &[&start_uniform], 1.0, &mut occ)
            .expect("valid request")
    });
    log_pair("forward (state-action occupancy)", &forward_sa);
    // The learners accumulate state visitation only when the features are
    // per state: that is the pass timed as `forward_s`, and the same pass as
    // `forward_state_action_s` when they are per state-action.
    let granularity = Granularity::for_features(&[phi]);
    let forward = if granularity == Granularity::State {
        fp.set_granularity(Granularity::State);
        let t = rounds.run(repeats, || {
            fp.occupancy_into(dynamics, &policy, &[&start_uniform], 1.0, &mut occ)
                .expect("valid request")
        });
        log_pair("forward (state occupancy)", &t);
        t
    } else {
        forward_sa.clone()
    };
    let features = rounds.run(repeats, || {
        std::hint::black_box(feature_expectations(&occ, phi, Par::Rayon).expect("fits"));
    });
    log_pair("features", &features);

    let mu = feature_expectations(&occ, phi, Par::Rayon)?.remove(0);
    // The learners plan into policies of their own: free this one (1.75 GB
    // at h = 30 on the navigation-sized model) so that the peak resident set
    // is a learner's, not a learner's plus this one.
    drop(policy);
    drop(occ);
    drop(fp);
    let demos = Demonstrations::from_expectations(mu, start_uniform.clone(), phi)?;
    let config = LearnConfig {
        // Eight timed gaps per fit.
        max_iterations: 9,
        tolerance: 0.0,
        learning_rate: 0.05,
        initial_weights: InitialWeights::Random { seed, scale: 0.5 },
        ..LearnConfig::new(horizon)
    };
    let maxent = rounds.learner(learner_runs, |obs| {
        irl_maxent::MaxEntIrl::new(config.clone())
            .fit_with(dynamics, phi, &demos, &[], obs)
            .map(|_| ())
    })?;
    let maxent = learner_stats("MCE IRL iteration", &maxent);

    let failures = Demonstrations::from_expectations(
        demos.mu_tilde().iter().map(|x| x * 0.5).collect(),
        StartDistribution::from_states(
            &(0..59u32)
                .map(|i| i * 14_000 % s_n as u32)
                .collect::<Vec<_>>(),
            s_n,
        )?,
        phi,
    )?;
    let irlf_config = IrlfConfig {
        learn: config.clone(),
        // The authors' annealing schedule, as in the reproductions.
        lambda: Protocol::AUTHORS_LAMBDA_ANNEALED,
    };
    let irlf = rounds.learner(learner_runs, |obs| {
        Irlf::new(irlf_config.clone())
            .fit_with(
                dynamics,
                phi,
                &demos,
                Some(Failures::new(phi, &failures)),
                &[],
                obs,
            )
            .map(|_| ())
    })?;
    let irlf = learner_stats("IRLF iteration", &irlf);

    let bw = |b: usize, s: f64| b as f64 / s / 1e9;
    let mut per_threads = serde_json::Map::new();
    for (i, threads) in THREADS.iter().enumerate() {
        let gbps = stream[&threads.to_string()].as_f64().unwrap_or(f64::NAN);
        per_threads.insert(
            threads.to_string(),
            json!({
                "backward_s": backward.min(i),
                "backward_median_s": backward.median(i),
                "backward_baseline_isa_s": backward_baseline.as_ref().map(|t| t.min(i)),
                "forward_s": forward.min(i),
                "forward_median_s": forward.median(i),
                "forward_state_action_s": forward_sa.min(i),
                "features_s": features.min(i),
                "maxent_iteration_s": maxent.min[i],
                "maxent_iteration_median_s": maxent.median[i],
                "irlf_iteration_s": irlf.min[i],
                "irlf_iteration_median_s": irlf.median[i],
                "backward_gbps": bw(bytes.backward, backward.min(i)),
                "forward_gbps": bw(bytes.forward, forward.min(i)),
                "forward_state_action_gbps": bw(bytes.forward_state_action, forward_sa.min(i)),
                "features_gbps": bw(bytes.features, features.min(i)),
                "backward_fraction_of_stream": bw(bytes.backward, backward.min(i)) / gbps,
                "forward_fraction_of_stream": bw(bytes.forward, forward.min(i)) / gbps,
                "features_fraction_of_stream": bw(bytes.features, features.min(i)) / gbps,
            }),
        );
    }
    let t1 = &per_threads["1"];
    let t2 = &per_threads["2"];
    let speedup =
        |key: &str| t1[key].as_f64().unwrap_or(f64::NAN) / t2[key].as_f64().unwrap_or(f64::NAN);
    Ok(json!({
        "threads": per_threads,
        "speedup_2_threads": {
            "backward": speedup("backward_s"),
            "forward": speedup("forward_s"),
            "maxent_iteration": speedup("maxent_iteration_s"),
            "irlf_iteration": speedup("irlf_iteration_s"),
        },
        "speedup_2_threads_paired": {
            "backward": backward.paired_speedup(),
            "forward": forward.paired_speedup(),
            "maxent_iteration": maxent.speedup,
            "irlf_iteration": irlf.speedup,
        },
        "host_compute_speedup_paired": {
            "backward": backward.probe_speedup(),
            "forward": forward.probe_speedup(),
            "maxent_iteration": maxent.probe_speedup,
            "irlf_iteration": irlf.probe_speedup,
        },
        "bytes_per_pass": {
            "backward": bytes.backward,
            "forward": bytes.forward,
            "forward_state_action": bytes.forward_state_action,
            "features": bytes.features,
            "forward_two_starts": bytes_two.forward,
            "counting": "every byte a pass must read or write once: the transition's arrays per backup or push, the value vector gathered, pi written (backward) or read (forward), occupancy read and written, state distributions; not cache misses, write-allocate reads or scratch buffers",
        },
    }))
}

fn log_pair(what: &str, t: &Timings) {
    eprintln!(
        "{what}: {:.3} / {:.3} s fastest, {:.3} / {:.3} s median (1 / 2 threads), paired speed-up {:.2}x (compute probe {:.2}x)",
        t.min(0),
        t.min(1),
        t.median(0),
        t.median(1),
        t.paired_speedup(),
        t.probe_speedup()
    );
}

/// Bytes each pass must move at least once.
struct PassBytes {
    backward: usize,
    forward: usize,
    forward_state_action: usize,
    features: usize,
}

fn pass_bytes<D: Dynamics>(t: &D, phi: &Features, h: usize, n_dists: usize) -> PassBytes {
    let (s, sa) = (t.n_states(), t.n_states() * t.n_actions());
    let csr = t.sweep_bytes();
    // Backward: h - 1 backups read the CSR and gather V (S doubles); every
    // step reads the per-state reward and writes pi (S*A) and V (S).
    let backward = (h - 1) * (csr + s * 8) + h * (s * 8 + sa * 8 + s * 8);
    // Forward, state occupancy: every step reads the state distribution
    // (S*M) and reads and writes the occupancy (S*M); h - 1 pushes read the
    // CSR and pi (S*A) and write the next distribution (S*M).
    let m = n_dists;
    let forward = h * (3 * s * m * 8) + (h - 1) * (csr + sa * 8 + s * m * 8);
    // With a state-action occupancy every step also reads pi and reads and
    // writes S*A*M instead of S*M.
    let forward_state_action =
        h * (sa * 8 + s * m * 8 + 2 * sa * m * 8) + (h - 1) * (csr + s * m * 8);
    // Features: read the (state) occupancy and the feature structure, write K*M.
    let occ = if phi.support() == mdp_core::Support::State {
        s
    } else {
        sa
    };
    let features = occ * m * 8 + phi.memory_bytes() + phi.n_features() * m * 8;
    PassBytes {
        backward,
        forward,
        forward_state_action,
        features,
    }
}

/// The gaps between consecutive observer calls of one fit, after the first
/// call (the first iteration also allocates the workspaces).
fn iteration_gaps(
    fit: &mut impl FnMut(&mut dyn FnMut(&IterationView<'_>)) -> irl_maxent::Result<()>,
) -> Result<Vec<f64>> {
    let mut stamps = Vec::new();
    fit(&mut |_v: &IterationView<'_>| stamps.push(Instant::now()))?;
    Ok(stamps
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64())
        .collect())
}

/// A 1 GiB array of f64 for the STREAM-like read, first touched in parallel.
fn stream_array() -> Vec<f64> {
    use rayon::prelude::*;
    let n = (1usize << 30) / 8;
    let mut a = vec![0.0f64; n];
    a.par_chunks_mut(1 << 16)
        .enumerate()
        .for_each(|(i, c)| c.fill(i as f64 * 1e-9));
    a
}

/// A STREAM-like read of `a` on the current pool, in fixed chunks; returns
/// the sum. Each chunk is summed into 8 independent accumulators: a single
/// running sum is a chain of dependent additions (4 cycles each) that caps
/// the read below what the memory delivers (measured: 5.7 against 8.7 GB/s
/// on one thread).
fn stream_read(a: &[f64]) -> f64 {
    use rayon::prelude::*;
    a.par_chunks(1 << 16).map(sum8).sum()
}

/// Tasks of the compute probe; a multiple of every thread count compared.
const PROBE_TASKS: usize = 16;
/// Values per probe task: 16 KiB, well inside a core's L1 data cache.
const PROBE_LEN: usize = 2048;
/// Sweeps of [`exp_nonpositive`] over a task's values.
const PROBE_SWEEPS: usize = 4000;

/// Work that reads no memory beyond L1: [`PROBE_TASKS`] independent tasks on
/// the current pool, each iterating `x <- exp(-x)` over its own
/// [`PROBE_LEN`] values `sweeps` times ([`PROBE_SWEEPS`] in the bench),
/// with the backward pass's [`exp_nonpositive`]. The total work does not
/// depend on the thread count, so its 1- / 2-thread time ratio is what the
/// host's second core delivers. Returns the sum of the values, each of
/// which tends to the fixed point of `x = exp(-x)` (the omega constant).
fn compute_probe(sweeps: usize) -> f64 {
    use rayon::prelude::*;
    (0..PROBE_TASKS)
        .into_par_iter()
        .map(|t| {
            let mut x: Vec<f64> = (0..PROBE_LEN)
                .map(|i| (t * PROBE_LEN + i) as f64 / (PROBE_TASKS * PROBE_LEN) as f64)
                .collect();
            for _ in 0..sweeps {
                for v in &mut x {
                    *v = exp_nonpositive(-*v);
                }
            }
            x.iter().sum::<f64>()
        })
        .sum()
}

/// The sum of `c` in 8 interleaved partial sums, so the additions do not
/// wait on each other and the loop vectorises.
fn sum8(c: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut it = c.chunks_exact(8);
    for x in &mut it {
        for k in 0..8 {
            acc[k] += x[k];
        }
    }
    acc.iter().sum::<f64>() + it.remainder().iter().sum::<f64>()
}

fn peak_rss_bytes() -> u64 {
    experiment::peak_rss_bytes().unwrap_or(0)
}

fn rustc_version() -> String {
    std::process::Command::new("rustc")
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_empty_samples() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn interleaved_rounds_time_both_pools_alternating_the_order() {
        assert_eq!(interleaved(3).collect::<Vec<_>>(), [0, 1, 1, 0, 0, 1]);
    }

    #[test]
    fn paired_speedup_is_the_median_ratio_within_rounds() {
        // Round 2 is slow for both pools (a slow spell of the host): the
        // ratio of the fastest times (1.0 / 1.0) hides the 2x within every
        // round, which the paired statistic keeps.
        let t = Timings {
            secs: [vec![2.0, 2.2, 6.0], vec![1.0, 1.1, 3.0]],
            probe: [vec![1.0, 1.5, 1.0], vec![1.0, 1.0, 0.5]],
        };
        assert_eq!(t.min(0), 2.0);
        assert_eq!(t.median(1), 1.1);
        assert!((t.paired_speedup() - 2.0).abs() < 1e-12);
        // Probe ratios 1, 1.5, 2 in the same rounds.
        assert!((t.probe_speedup() - 1.5).abs() < 1e-12);
        let skew = Timings {
            secs: [vec![2.0, 6.0], vec![3.0, 1.0]],
            probe: [Vec::new(), Vec::new()],
        };
        // Ratios 2/3 and 6: the median of two is their mean.
        assert!((skew.paired_speedup() - (2.0 / 3.0 + 6.0) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn learner_stats_take_every_gap_and_pair_rounds() {
        let gaps = Gaps {
            gaps: [
                vec![vec![2.0, 2.0, 2.0], vec![4.0, 4.0, 4.0]],
                vec![vec![1.0, 1.0, 1.0], vec![2.0, 2.0, 2.0]],
            ],
            probe: [vec![0.4, 0.4], vec![0.2, 0.4]],
        };
        let st = learner_stats("test", &gaps);
        assert_eq!(st.min, [2.0, 1.0]);
        assert_eq!(st.median, [3.0, 1.5]);
        assert!((st.speedup - 2.0).abs() < 1e-12);
        // Probe ratios 2 and 1: the median of two is their mean.
        assert!((st.probe_speedup - 1.5).abs() < 1e-12);
    }

    #[test]
    fn compute_probe_does_the_same_work_on_any_pool() {
        // x <- exp(-x) contracts by |exp(-x)| ~ 0.57 per sweep towards the
        // omega constant W(1); after 80 sweeps every value is there to
        // rounding, on one thread or two.
        const OMEGA: f64 = 0.567_143_290_409_783_8;
        let want = (PROBE_TASKS * PROBE_LEN) as f64 * OMEGA;
        let rounds = Rounds::new().expect("pools");
        for pool in &rounds.pools {
            let got = pool.install(|| compute_probe(80));
            assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        }
    }
}
