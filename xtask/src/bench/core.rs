//! The paper-scale kernels: each pass and each learner iteration timed on
//! 1 and 2 threads, with the bytes each pass moves.

use std::time::Instant;

use anyhow::Result;
use feature_expect::{feature_expectations, ForwardPass, Granularity, Occupancy};
use irl_maxent::{Demonstrations, InitialWeights, IterationView, LearnConfig};
use irlf::{Failures, Irlf, IrlfConfig};
use irlf_experiment::Protocol;
use mdp_core::{CompactTransition, Dynamics, Features, Par, StartDistribution, SyntheticMdp};
use soft_planner::{Isa, PlanSpec, Policy, SoftPlanner};

use super::report::{
    BytesPerPass, CompactReport, CsrConfig, CsrModel, CsrReport, KernelReport, KernelStat, Num,
    PerThreads, ThreadTimes,
};
use super::timing::{median, paired_speedup, Gaps, Rounds, Timings};
use super::{Opts, HORIZON};

/// Builds `spec` and times every kernel with 1 and 2 threads.
pub(crate) fn measure(
    spec: &SyntheticMdp,
    rounds: &Rounds,
    opts: &Opts,
    stream: &PerThreads<Num>,
    with_compact: bool,
) -> Result<CsrReport> {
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
        Extras {
            baseline_isa: true,
            protocol: false,
        },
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
        let extras = Extras {
            baseline_isa: true,
            protocol: false,
        };
        let kernels = measure_kernels(&c, mdp.features(), HORIZON, rounds, opts, stream, extras)?;
        Some(CompactReport {
            kernels,
            transition_bytes: c.memory_bytes(),
            max_row_error: Num(c.max_row_error()),
            build_s: Num(compact_build_s),
            storage: "f32 probabilities, u32 row pointers and successors (CompactTransition)"
                .into(),
        })
    } else {
        None
    };
    Ok(CsrReport {
        model: CsrModel {
            n_states: s_n,
            n_actions: a_n,
            nnz,
            n_features: k,
            active_features_per_state: spec.active_features,
            successors: match spec.successor_window {
                Some(w) => format!("{} distinct, uniform within +-{w} states of s", spec.successors),
                None => format!("{} distinct, uniform over all states", spec.successors),
            },
            transition_bytes: mdp.transition().memory_bytes(),
            storage: "f64 probabilities, usize row pointers, u32 successors (Transition)".into(),
            build_s: Num(build_s),
            seed,
        },
        config: CsrConfig {
            horizon: HORIZON,
            plan: "time-indexed, undiscounted".into(),
            start_distribution: "uniform over all states (every row is touched at every step); IRLF's F: 59 states".into(),
            repeats,
            learner_runs,
            statistic: "kernels: one warm-up per thread count, then `repeats` rounds, each timing the kernel with 1 and 2 threads seconds apart (order alternating between rounds); `*_s` is the fastest, `*_median_s` the median. Learners: `learner_runs` rounds of one fit per thread count, 8 timed iterations each; fastest and median iteration. `speedup_2_threads` divides the fastest times; `speedup_2_threads_paired` is the median over rounds of the ratio within a round. `host_compute_speedup_paired` is the same statistic for the compute probe (L1-only work of fixed size) timed right after each kernel timing on the same pool: what the host gave a second thread in those rounds. `*_fraction_of_stream` divides the fastest pass's bandwidth by the fastest stream read (`stream_read_gbps`, taken at the start; `stream_read_gbps_end` at the end)".into(),
            forward_chunks: feature_expect::DEFAULT_CHUNKS,
            backup_isa: format!("{:?}", Isa::detect()),
        },
        kernels: exact,
        compact,
    })
}

/// Learner iteration statistics (see [`learner_stats`]).
pub(crate) struct LearnerStats {
    /// Fastest iteration per pool.
    pub(crate) min: [f64; 2],
    /// Median iteration per pool.
    pub(crate) median: [f64; 2],
    /// Median over rounds of the ratio of the two pools' median iterations.
    pub(crate) speedup: f64,
    /// The compute probe's paired speed-up over the same rounds.
    pub(crate) probe_speedup: f64,
}

/// The statistics of learner fits, logged as `what`.
pub(crate) fn learner_stats(what: &str, g: &Gaps) -> LearnerStats {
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

/// What [`measure_kernels`] times beside the kernels and learners.
#[derive(Clone, Copy)]
pub(crate) struct Extras {
    /// The backward pass on the baseline instruction set as well.
    pub(crate) baseline_isa: bool,
    /// The protocol's learner-iteration (MCE IRL with a test set's
    /// columns): `protocol_iteration_s`.
    pub(crate) protocol: bool,
}

/// Times every kernel on `dynamics` (with the features of `mdp`) with 1 and
/// 2 threads, interleaved: `threads`, `speedup_2_threads`,
/// `speedup_2_threads_paired` and `bytes_per_pass`.
pub(crate) fn measure_kernels<D: Dynamics>(
    dynamics: &D,
    phi: &Features,
    horizon: usize,
    rounds: &Rounds,
    opts: &Opts,
    stream: &PerThreads<Num>,
    extras: Extras,
) -> Result<KernelReport> {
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
    let backward_baseline = extras.baseline_isa.then(|| {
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

    // A learner-iteration as the experiment's protocol runs it: MCE IRL
    // with a test set's columns (100 start states) pushed in the same
    // forward pass as the training columns, and read by the observer.
    let test_starts = StartDistribution::from_states(
        &(0..100u32)
            .map(|i| (i * 8_101 + 7) % s_n as u32)
            .collect::<Vec<_>>(),
        s_n,
    )?;
    let protocol = if extras.protocol {
        let g = rounds.learner(learner_runs, |obs| {
            irl_maxent::MaxEntIrl::new(config.clone())
                .fit_with(
                    dynamics,
                    phi,
                    &demos,
                    std::slice::from_ref(&test_starts),
                    obs,
                )
                .map(|_| ())
        })?;
        Some(learner_stats(
            "protocol iteration (MCE IRL, test columns)",
            &g,
        ))
    } else {
        None
    };

    let bw = |b: usize, s: f64| Num(b as f64 / s / 1e9);
    let of_stream = |b: usize, s: f64, i: usize| Num(bw(b, s).0 / stream.get(i));
    let opt = |x: Option<f64>| Num(x.unwrap_or(f64::NAN));
    let threads = PerThreads::from_fn(|i| ThreadTimes {
        backward_s: Num(backward.min(i)),
        backward_median_s: Num(backward.median(i)),
        backward_baseline_isa_s: opt(backward_baseline.as_ref().map(|t| t.min(i))),
        forward_s: Num(forward.min(i)),
        forward_median_s: Num(forward.median(i)),
        forward_state_action_s: Num(forward_sa.min(i)),
        features_s: Num(features.min(i)),
        maxent_iteration_s: Num(maxent.min[i]),
        maxent_iteration_median_s: Num(maxent.median[i]),
        irlf_iteration_s: Num(irlf.min[i]),
        irlf_iteration_median_s: Num(irlf.median[i]),
        protocol_iteration_s: opt(protocol.as_ref().map(|p| p.min[i])),
        protocol_iteration_median_s: opt(protocol.as_ref().map(|p| p.median[i])),
        protocol_over_maxent_iteration: opt(protocol.as_ref().map(|p| p.min[i] / maxent.min[i])),
        backward_gbps: bw(bytes.backward, backward.min(i)),
        forward_gbps: bw(bytes.forward, forward.min(i)),
        forward_state_action_gbps: bw(bytes.forward_state_action, forward_sa.min(i)),
        features_gbps: bw(bytes.features, features.min(i)),
        backward_fraction_of_stream: of_stream(bytes.backward, backward.min(i), i),
        forward_fraction_of_stream: of_stream(bytes.forward, forward.min(i), i),
        features_fraction_of_stream: of_stream(bytes.features, features.min(i), i),
        floor: None,
    });
    let ratio = |f: fn(&ThreadTimes) -> Num| Num(f(&threads.one).0 / f(&threads.two).0);
    Ok(KernelReport {
        speedup_2_threads: KernelStat {
            backward: ratio(|t| t.backward_s),
            forward: ratio(|t| t.forward_s),
            maxent_iteration: ratio(|t| t.maxent_iteration_s),
            irlf_iteration: ratio(|t| t.irlf_iteration_s),
        },
        speedup_2_threads_paired: KernelStat {
            backward: Num(backward.paired_speedup()),
            forward: Num(forward.paired_speedup()),
            maxent_iteration: Num(maxent.speedup),
            irlf_iteration: Num(irlf.speedup),
        },
        host_compute_speedup_paired: KernelStat {
            backward: Num(backward.probe_speedup()),
            forward: Num(forward.probe_speedup()),
            maxent_iteration: Num(maxent.probe_speedup),
            irlf_iteration: Num(irlf.probe_speedup),
        },
        bytes_per_pass: BytesPerPass {
            backward: bytes.backward,
            forward: bytes.forward,
            forward_state_action: bytes.forward_state_action,
            features: bytes.features,
            forward_two_starts: bytes_two.forward,
            counting: "every byte a pass must read or write once: the transition's arrays per backup or push, the value vector gathered, pi written (backward) or read (forward), occupancy read and written, state distributions; not cache misses, write-allocate reads or scratch buffers".into(),
        },
        threads,
    })
}

pub(crate) fn log_pair(what: &str, t: &Timings) {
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
pub(crate) struct PassBytes {
    pub(crate) backward: usize,
    pub(crate) forward: usize,
    pub(crate) forward_state_action: usize,
    pub(crate) features: usize,
}

pub(crate) fn pass_bytes<D: Dynamics>(
    t: &D,
    phi: &Features,
    h: usize,
    n_dists: usize,
) -> PassBytes {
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
pub(crate) fn iteration_gaps(
    fit: &mut impl FnMut(&mut dyn FnMut(&IterationView<'_>)) -> irl_maxent::Result<()>,
) -> Result<Vec<f64>> {
    let mut stamps = Vec::new();
    fit(&mut |_v: &IterationView<'_>| stamps.push(Instant::now()))?;
    Ok(stamps
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64())
        .collect())
}
