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

mod core;
mod factored;
mod host;
mod report;
mod table;
mod timing;

use anyhow::{Context, Result};
use mdp_core::SyntheticMdp;
use serde::Serialize;

use self::core::measure;
use self::factored::{
    factored, factored_phase, parse_stream, print_factored_summary, FACTORED_HORIZONS,
};
use self::report::{CoreReport, HostReport, Versions};
use self::table::print_table;
use self::timing::{Rounds, HOST_ROUNDS};
use crate::{project_root, Flags};

pub(crate) const HORIZON: usize = 15;

/// Successors of `s` lie within this many states of `s` in the main model.
pub(crate) const WINDOW: usize = 1024;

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
    let models: Models = flags.value("--models")?.unwrap_or(Models::All);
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
    if models == Models::Convergence {
        let report = crate::convergence::run(quick, seed)?;
        let path = match out {
            Some(p) => std::path::PathBuf::from(p),
            None => project_root().join("target/bench/convergence.json"),
        };
        write_json(&path, &report)?;
        println!("wrote {}", path.display());
        return Ok(());
    }
    let (with_main, with_uniform, with_factored) = models.parts();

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
        Some(measure(&local, &rounds, &opts, stream, true)?)
    } else {
        None
    };
    let uniform_report = if with_uniform {
        Some(measure(&uniform, &rounds, &opts, stream, false)?)
    } else {
        None
    };
    let factored_report = if with_factored {
        Some(factored(&opts, stream)?)
    } else {
        None
    };
    let host_end = rounds.host(repeats.max(HOST_ROUNDS));
    let stream_end = host_end.stream_gbps;
    let peak = peak_rss_bytes();

    let (factored_report, factored_csr) = factored_report.unzip();
    let report = CoreReport {
        main: local_report,
        stream_read_gbps: *stream,
        stream_read_gbps_end: stream_end,
        host: HostReport {
            start: host_start.report.clone(),
            end: host_end.report.clone(),
        },
        uniform_successors: uniform_report,
        factored: factored_report,
        factored_csr,
        peak_rss_bytes: peak,
        versions: Versions {
            rustc: rustc_version(),
            irlf_rs: env!("CARGO_PKG_VERSION").into(),
        },
    };

    let path = match out {
        Some(p) => std::path::PathBuf::from(p),
        None => project_root().join("target/bench/core.json"),
    };
    write_json(&path, &report)?;

    if let Some(main) = &report.main {
        let name = format!("successors within +-{WINDOW} states (main)");
        print_table(
            &format!("{name}, f64 Transition"),
            &main.kernels,
            &(&main.model).into(),
            HORIZON,
        );
        if let Some(c) = &main.compact {
            print_table(
                &format!("{name}, f32 CompactTransition"),
                &c.kernels,
                &(&main.model).into(),
                HORIZON,
            );
        }
    }
    if let Some(u) = &report.uniform_successors {
        print_table(
            "successors uniform over all states, f64 Transition",
            &u.kernels,
            &(&u.model).into(),
            HORIZON,
        );
    }
    if let (Some(f), Some(c)) = (&report.factored, &report.factored_csr) {
        for h in FACTORED_HORIZONS {
            print_table(
                "navigation-sized, FactoredTransition",
                f.at(h),
                &(&f.model).into(),
                h,
            );
            print_table(
                "navigation-sized, the same model as CSR (to_csr)",
                c.at(h),
                &(&c.model).into(),
                h,
            );
        }
        print_factored_summary(f, c);
    }
    println!(
        "stream read [GB/s]: {:.2} (1 thread), {:.2} (2 threads); at the end {:.2} / {:.2}",
        stream.get(0),
        stream.get(1),
        stream_end.get(0),
        stream_end.get(1)
    );
    println!(
        "what the host gives a second thread (paired, start / end): compute probe {:.2}x / {:.2}x, stream read {:.2}x / {:.2}x",
        host_start.report.compute_speedup_paired.0,
        host_end.report.compute_speedup_paired.0,
        host_start.report.stream_speedup_paired.0,
        host_end.report.stream_speedup_paired.0
    );
    println!("peak RSS: {:.2} GB", peak as f64 / 1e9);
    println!("wrote {}", path.display());
    Ok(())
}

/// What `--models` selects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Models {
    /// The main and uniform-successor CSR models and the factored one.
    All,
    /// The main and uniform-successor CSR models.
    Both,
    /// The main CSR model only.
    Main,
    /// The factored model (and its CSR form) only.
    Factored,
    /// The optimizers' convergence instead of the kernels.
    Convergence,
}

impl Models {
    const NAMES: &'static str = "all, both, main, factored or convergence";

    /// Whether the main, the uniform-successor and the factored models run.
    fn parts(self) -> (bool, bool, bool) {
        match self {
            Models::All => (true, true, true),
            Models::Both => (true, true, false),
            Models::Main => (true, false, false),
            Models::Factored => (false, false, true),
            Models::Convergence => (false, false, false),
        }
    }
}

impl std::str::FromStr for Models {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "all" => Models::All,
            "both" => Models::Both,
            "main" => Models::Main,
            "factored" => Models::Factored,
            "convergence" => Models::Convergence,
            other => return Err(format!("takes {}, not {other:?}", Models::NAMES)),
        })
    }
}

/// Settings shared by every measurement.
pub(crate) struct Opts {
    pub(crate) quick: bool,
    pub(crate) repeats: usize,
    pub(crate) learner_runs: usize,
    pub(crate) seed: u64,
}

/// Writes `report` as pretty JSON, its keys in sorted order at every level
/// (through `serde_json::Value`, whose maps are sorted).
pub(crate) fn write_json(path: &std::path::Path, report: &impl Serialize) -> Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let value = serde_json::to_value(report)?;
    mdp_core::write_atomic(path, serde_json::to_string_pretty(&value)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

pub(crate) fn peak_rss_bytes() -> u64 {
    irlf_experiment::peak_rss_bytes().unwrap_or(0)
}

pub(crate) fn rustc_version() -> String {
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
    use super::core::learner_stats;
    use super::host::{compute_probe, PROBE_LEN, PROBE_TASKS};
    use super::timing::{interleaved, median, Gaps, Timings};
    use super::*;

    #[test]
    fn models_parse_and_name_what_runs() {
        assert_eq!("all".parse::<Models>().unwrap().parts(), (true, true, true));
        assert_eq!("factored".parse(), Ok(Models::Factored));
        assert_eq!("convergence".parse(), Ok(Models::Convergence));
        let e = "cuda".parse::<Models>().unwrap_err();
        assert!(
            e.contains("all, both, main, factored or convergence"),
            "{e}"
        );
    }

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
