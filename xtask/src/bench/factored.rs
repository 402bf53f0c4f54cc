//! `--models factored`: the navigation-sized factored model against its
//! own CSR, each in a process of its own, with the floor probe beside it.

use std::time::Instant;

use anyhow::{Context, Result};
use mdp_core::{Dynamics, Features};
use soft_planner::Isa;

use super::core::{log_pair, measure_kernels, Extras};
use super::report::SpeedupOverCsr;
use super::report::{FactoredModel, FactoredReport, FloorTimes, KernelReport, Num, PerThreads};
use super::timing::Rounds;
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
    stream: &PerThreads<Num>,
) -> Result<(FactoredReport, FactoredReport)> {
    let exe = std::env::current_exe().context("locating the xtask binary")?;
    let dir = project_root().join("target/bench");
    std::fs::create_dir_all(&dir)?;
    let stream_arg = format!("{},{}", stream.get(0), stream.get(1));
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
        reports.push(
            serde_json::from_str::<FactoredReport>(&text)
                .with_context(|| format!("reading {}", out.display()))?,
        );
        std::fs::remove_file(&out).ok();
    }
    let csr = reports.pop().expect("two phases");
    let mut fac = reports.pop().expect("two phases");
    // How much faster the factored model runs each kernel, per horizon and
    // thread count (fastest / fastest, same run).
    let mut ratio = std::collections::BTreeMap::new();
    for h in FACTORED_HORIZONS {
        let (f, c) = (&fac.at(h).threads, &csr.at(h).threads);
        let per = PerThreads::from_fn(|i| {
            let (f, c) = (f.at(i), c.at(i));
            let r = |c: Num, f: Num| Num(c.0 / f.0);
            SpeedupOverCsr {
                backward: r(c.backward_s, f.backward_s),
                forward: r(c.forward_s, f.forward_s),
                features: r(c.features_s, f.features_s),
                maxent_iteration: r(c.maxent_iteration_s, f.maxent_iteration_s),
                irlf_iteration: r(c.irlf_iteration_s, f.irlf_iteration_s),
            }
        });
        ratio.insert(format!("h{h}"), per);
    }
    fac.speedup_over_csr = Some(ratio);
    Ok((fac, csr))
}

pub(crate) fn parse_stream(arg: Option<&str>) -> Result<PerThreads<Num>> {
    let parts: Vec<f64> = match arg {
        Some(a) => a
            .split(',')
            .map(|x| x.parse::<f64>().map_err(anyhow::Error::from))
            .collect::<Result<_>>()?,
        None => vec![f64::NAN, f64::NAN],
    };
    anyhow::ensure!(parts.len() == 2, "--stream-gbps takes two numbers");
    Ok(PerThreads::from_fn(|i| Num(parts[i])))
}

/// One factored phase, in its own process: builds the navigation-sized
/// factored model (or, `quick`, a 9 x 9 by 9 x 9 x 16 one) with its
/// state-action features, and times every kernel at each horizon on the
/// factored model (`factored`) or on its CSR (`factored-csr`).
pub(crate) fn factored_phase(
    phase: &str,
    opts: &Opts,
    stream: &PerThreads<Num>,
) -> Result<FactoredReport> {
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
    let model = |bytes: usize, csr_equivalent_bytes, nnz, storage: &str, build_s| FactoredModel {
        n_states: f.n_states(),
        n_actions: f.n_actions(),
        n_features: phi.n_features(),
        factor_states: f.factor_states(),
        factor_nnz: f.factor_nnz(),
        nnz_equivalent: f.nnz_equivalent(),
        nnz,
        features_bytes: phi.memory_bytes(),
        seed: opts.seed,
        bytes,
        csr_equivalent_bytes,
        storage: storage.into(),
        build_s: Num(build_s),
    };
    let (model, [h15, h30]) = match phase {
        "factored" => (
            model(
                f.memory_bytes(),
                Some(f.csr_equivalent_bytes()),
                f.nnz_equivalent(),
                "FactoredTransition: a robot factor (rows c*A + a) and a person factor (rows p), f64 CSR each",
                build_s,
            ),
            measure_horizons(&f, &phi, &rounds, opts, stream, phase)?,
        ),
        "factored-csr" => {
            let t0 = Instant::now();
            let csr = f.to_csr()?;
            let csr_s = t0.elapsed().as_secs_f64();
            eprintln!(
                "[{phase}] CSR: {} non-zeros, {:.0} MB (built in {csr_s:.1} s)",
                csr.nnz(),
                csr.memory_bytes() as f64 / 1e6
            );
            let m = model(
                csr.memory_bytes(),
                None,
                csr.nnz(),
                "the factored model materialised by to_csr(): Transition, f64 probabilities, usize row pointers, u32 successors",
                build_s + csr_s,
            );
            drop(f);
            (m, measure_horizons(&csr, &phi, &rounds, opts, stream, phase)?)
        }
        other => anyhow::bail!("unknown bench phase {other:?}"),
    };
    Ok(FactoredReport {
        model,
        h15,
        h30,
        peak_rss_bytes: peak_rss_bytes(),
        speedup_over_csr: None,
    })
}

/// [`measure_kernels`] at every horizon of the factored comparison, with
/// the floor probe beside the factored model's.
pub(crate) fn measure_horizons<D: Dynamics>(
    d: &D,
    phi: &Features,
    rounds: &Rounds,
    opts: &Opts,
    stream: &PerThreads<Num>,
    phase: &str,
) -> Result<[KernelReport; 2]> {
    let mut out = Vec::with_capacity(FACTORED_HORIZONS.len());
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
        out.push(v);
    }
    let [a, b]: [KernelReport; 2] = out
        .try_into()
        .map_err(|_| anyhow::anyhow!("two horizons"))?;
    Ok([a, b])
}

/// The floor probe of [`crate::floor`] for `S` states, `A` actions and
/// horizon `h` on both pools, written into each thread count's timings:
/// `floor_backward_s`, `floor_forward_s`, their sum `floor_s`, `exp_s`, and
/// the MCE IRL iteration's ratio to `floor_s + exp_s`
/// (`maxent_iteration_over_floor`).
pub(crate) fn measure_floor(
    v: &mut KernelReport,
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
    for (i, t) in [&mut v.threads.one, &mut v.threads.two]
        .into_iter()
        .enumerate()
    {
        let floor = back.min(i) + fwd.min(i);
        t.floor = Some(FloorTimes {
            floor_backward_s: back.min(i),
            floor_forward_s: fwd.min(i),
            floor_s: floor,
            exp_s: exp.min(i),
            maxent_iteration_over_floor: t.maxent_iteration_s.0 / (floor + exp.min(i)),
        });
    }
}

pub(crate) fn print_factored_summary(f: &FactoredReport, c: &FactoredReport) {
    let m = &f.model;
    let gb = |v: f64| v / 1e9;
    println!(
        "
factored model: {} + {} factor non-zeros ({} as CSR), {:.4} GB against {:.2} GB as CSR; peak RSS {:.2} GB factored, {:.2} GB CSR (separate processes)",
        m.factor_nnz[0],
        m.factor_nnz[1],
        m.nnz_equivalent,
        gb(m.bytes as f64),
        gb(c.model.bytes as f64),
        gb(f.peak_rss_bytes as f64),
        gb(c.peak_rss_bytes as f64)
    );
    let Some(ratios) = &f.speedup_over_csr else {
        return;
    };
    for h in FACTORED_HORIZONS {
        let Some(r) = ratios.get(&format!("h{h}")) else {
            continue;
        };
        println!(
            "factored over CSR, h = {h}: MCE IRL iteration {:.2}x (1 thread) / {:.2}x (2 threads); backward {:.2}x / {:.2}x, forward {:.2}x / {:.2}x",
            r.one.maxent_iteration.0,
            r.two.maxent_iteration.0,
            r.one.backward.0,
            r.two.backward.0,
            r.one.forward.0,
            r.two.forward.0
        );
    }
}
