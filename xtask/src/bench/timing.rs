//! Interleaved timing on a 1- and a 2-thread pool, paired speed-ups and
//! medians, and the host measurements taken the same way.

use std::time::Instant;

use anyhow::Result;
use irl_maxent::IterationView;

use super::core::iteration_gaps;
use super::host::{compute_probe, stream_array, stream_read, PROBE_SWEEPS};
use super::report::{HostProbe, Num, PerThreads};

/// Rounds of the host measurements ([`Rounds::host`]), at least.
pub(crate) const HOST_ROUNDS: usize = 5;

/// Thread counts the benchmark compares.
pub(crate) const THREADS: [usize; 2] = [1, 2];

/// One kernel's timings on every pool, taken in interleaved rounds (see
/// [`Rounds::run`]): `secs[i][r]` on pool `i` in round `r`; `probe[i][r]`
/// is the compute probe's time right after it on the same pool (empty when
/// the probe itself is what was timed).
#[derive(Clone)]
pub(crate) struct Timings {
    pub(crate) secs: [Vec<f64>; 2],
    pub(crate) probe: [Vec<f64>; 2],
}

impl Timings {
    pub(crate) fn min(&self, i: usize) -> f64 {
        self.secs[i].iter().copied().fold(f64::INFINITY, f64::min)
    }

    pub(crate) fn median(&self, i: usize) -> f64 {
        median(&self.secs[i])
    }

    /// The median over rounds of the 1-thread / 2-thread time ratio: both
    /// timings of a round are seconds apart, so a slow spell of the host
    /// slows both and leaves the ratio.
    pub(crate) fn paired_speedup(&self) -> f64 {
        paired_speedup(&self.secs)
    }

    /// The compute probe's paired speed-up over the same rounds: what the
    /// host gave a second thread while the kernel was measured.
    pub(crate) fn probe_speedup(&self) -> f64 {
        paired_speedup(&self.probe)
    }
}

/// The median over rounds `r` of `secs[0][r] / secs[1][r]`.
pub(crate) fn paired_speedup(secs: &[Vec<f64>; 2]) -> f64 {
    let r: Vec<f64> = secs[0].iter().zip(&secs[1]).map(|(a, b)| a / b).collect();
    median(&r)
}

/// The pool of each timing in `rounds` interleaved rounds: both pools in
/// every round, the order alternating between rounds (0, 1 / 1, 0 / ...).
pub(crate) fn interleaved(rounds: usize) -> impl Iterator<Item = usize> {
    (0..rounds).flat_map(|r| if r % 2 == 0 { [0, 1] } else { [1, 0] })
}

pub(crate) fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Learner fits in interleaved rounds (see [`Rounds::learner`]).
pub(crate) struct Gaps {
    /// Iteration gaps: `[pool][round][iteration]`.
    pub(crate) gaps: [Vec<Vec<f64>>; 2],
    /// The compute probe right after each fit: `[pool][round]`.
    pub(crate) probe: [Vec<f64>; 2],
}

/// What [`Rounds::host`] measured: the fastest stream read per thread count
/// (GB/s, keyed `"1"`, `"2"`) and the whole measurement for the report.
pub(crate) struct Host {
    pub(crate) stream_gbps: PerThreads<Num>,
    pub(crate) report: HostProbe,
}

/// A 1-thread and a 2-thread pool.
pub(crate) struct Rounds {
    pub(crate) pools: [rayon::ThreadPool; 2],
}

impl Rounds {
    pub(crate) fn new() -> Result<Self> {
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
    pub(crate) fn host(&self, repeats: usize) -> Host {
        let array = self.pools[1].install(stream_array);
        let bytes = (array.len() * 8) as f64;
        let stream = self.rounds(repeats, false, || {
            std::hint::black_box(stream_read(&array));
        });
        drop(array);
        let compute = self.rounds(repeats, false, || {
            std::hint::black_box(compute_probe(PROBE_SWEEPS));
        });
        let host = Host {
            stream_gbps: PerThreads::from_fn(|i| Num(bytes / stream.min(i) / 1e9)),
            report: HostProbe {
                stream_speedup_paired: Num(stream.paired_speedup()),
                compute_probe_s: PerThreads::from_fn(|i| Num(compute.min(i))),
                compute_speedup: Num(compute.min(0) / compute.min(1)),
                compute_speedup_paired: Num(compute.paired_speedup()),
                rounds: repeats,
            },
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
    pub(crate) fn run(&self, rounds: usize, f: impl FnMut() + Send) -> Timings {
        self.rounds(rounds, true, f)
    }

    /// [`Rounds::run`], with or without the probe after each timing.
    pub(crate) fn rounds(
        &self,
        rounds: usize,
        with_probe: bool,
        mut f: impl FnMut() + Send,
    ) -> Timings {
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
    pub(crate) fn time(&self, i: usize, f: &mut (impl FnMut() + Send)) -> f64 {
        self.pools[i].install(|| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
    }

    /// Seconds the compute probe takes on pool `i`.
    pub(crate) fn probe(&self, i: usize) -> f64 {
        self.time(i, &mut || {
            std::hint::black_box(compute_probe(PROBE_SWEEPS));
        })
    }

    /// The gaps between consecutive observer calls of `runs` learner fits
    /// on each pool, the pools alternating as in [`Rounds::run`]:
    /// `gaps[i][r]` are the gaps of the fit on pool `i` in round `r`, each
    /// fit followed by the compute probe on its pool.
    pub(crate) fn learner(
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
