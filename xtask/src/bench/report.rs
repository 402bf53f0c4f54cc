//! The types of `core.json` and of a factored phase's report. Each field's
//! name is its key in the file; a number the run could not measure (a
//! bandwidth without a stream read, say) is `null`, read back as NaN.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A measured number: NaN is written as `null` and `null` read as NaN, so
/// a report with a missing measurement still round-trips.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Num(pub(crate) f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_none()
        }
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Num(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN)))
    }
}

/// One value per thread count compared (`"1"`, `"2"`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub(crate) struct PerThreads<T> {
    #[serde(rename = "1")]
    pub(crate) one: T,
    #[serde(rename = "2")]
    pub(crate) two: T,
}

impl<T> PerThreads<T> {
    /// The value of the `i`-th thread count of [`super::timing::THREADS`].
    pub(crate) fn at(&self, i: usize) -> &T {
        if i == 0 {
            &self.one
        } else {
            &self.two
        }
    }

    /// `f` of each thread count's index.
    pub(crate) fn from_fn(mut f: impl FnMut(usize) -> T) -> Self {
        PerThreads {
            one: f(0),
            two: f(1),
        }
    }
}

impl PerThreads<Num> {
    /// The two values as `f64`.
    pub(crate) fn get(&self, i: usize) -> f64 {
        self.at(i).0
    }
}

/// Every timing of one thread count (`threads.N`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct ThreadTimes {
    pub(crate) backward_s: Num,
    pub(crate) backward_median_s: Num,
    pub(crate) backward_baseline_isa_s: Num,
    pub(crate) forward_s: Num,
    pub(crate) forward_median_s: Num,
    pub(crate) forward_state_action_s: Num,
    pub(crate) features_s: Num,
    pub(crate) maxent_iteration_s: Num,
    pub(crate) maxent_iteration_median_s: Num,
    pub(crate) irlf_iteration_s: Num,
    pub(crate) irlf_iteration_median_s: Num,
    pub(crate) protocol_iteration_s: Num,
    pub(crate) protocol_iteration_median_s: Num,
    pub(crate) protocol_over_maxent_iteration: Num,
    pub(crate) backward_gbps: Num,
    pub(crate) forward_gbps: Num,
    pub(crate) forward_state_action_gbps: Num,
    pub(crate) features_gbps: Num,
    pub(crate) backward_fraction_of_stream: Num,
    pub(crate) forward_fraction_of_stream: Num,
    pub(crate) features_fraction_of_stream: Num,
    /// The floor probe's numbers (the factored model's timings only).
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub(crate) floor: Option<FloorTimes>,
}

/// The floor probe beside the factored model's timings. Its fields are
/// plain numbers, required when read: timings without them (the CSR
/// phase's) read back with no floor, not with a floor of nulls.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct FloorTimes {
    pub(crate) floor_backward_s: f64,
    pub(crate) floor_forward_s: f64,
    /// `floor_backward_s + floor_forward_s`.
    pub(crate) floor_s: f64,
    pub(crate) exp_s: f64,
    /// `maxent_iteration_s / (floor_s + exp_s)`.
    pub(crate) maxent_iteration_over_floor: f64,
}

/// A statistic of the four kernels a table prints.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct KernelStat {
    pub(crate) backward: Num,
    pub(crate) forward: Num,
    pub(crate) maxent_iteration: Num,
    pub(crate) irlf_iteration: Num,
}

/// Bytes each pass must move at least once.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct BytesPerPass {
    pub(crate) backward: usize,
    pub(crate) forward: usize,
    pub(crate) forward_state_action: usize,
    pub(crate) features: usize,
    pub(crate) forward_two_starts: usize,
    pub(crate) counting: String,
}

/// Every kernel of one model at one horizon, on both thread counts.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct KernelReport {
    pub(crate) threads: PerThreads<ThreadTimes>,
    pub(crate) speedup_2_threads: KernelStat,
    pub(crate) speedup_2_threads_paired: KernelStat,
    pub(crate) host_compute_speedup_paired: KernelStat,
    pub(crate) bytes_per_pass: BytesPerPass,
}

/// The random CSR model of `--models main` / `both`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct CsrModel {
    pub(crate) n_states: usize,
    pub(crate) n_actions: usize,
    pub(crate) nnz: usize,
    pub(crate) n_features: usize,
    pub(crate) active_features_per_state: usize,
    pub(crate) successors: String,
    pub(crate) transition_bytes: usize,
    pub(crate) storage: String,
    pub(crate) build_s: Num,
    pub(crate) seed: u64,
}

/// How a CSR model was timed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct CsrConfig {
    pub(crate) horizon: usize,
    pub(crate) plan: String,
    pub(crate) start_distribution: String,
    pub(crate) repeats: usize,
    pub(crate) learner_runs: usize,
    pub(crate) statistic: String,
    pub(crate) forward_chunks: usize,
    pub(crate) backup_isa: String,
}

/// The same model with f32 probabilities (`compact`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct CompactReport {
    #[serde(flatten)]
    pub(crate) kernels: KernelReport,
    pub(crate) transition_bytes: usize,
    pub(crate) max_row_error: Num,
    pub(crate) build_s: Num,
    pub(crate) storage: String,
}

/// A CSR model's measurements: its description, the settings, its kernels
/// and (for the main model) its compact form.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct CsrReport {
    pub(crate) model: CsrModel,
    pub(crate) config: CsrConfig,
    #[serde(flatten)]
    pub(crate) kernels: KernelReport,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) compact: Option<CompactReport>,
}

/// The navigation-sized model of a factored phase.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct FactoredModel {
    pub(crate) n_states: usize,
    pub(crate) n_actions: usize,
    pub(crate) n_features: usize,
    pub(crate) factor_states: [usize; 2],
    pub(crate) factor_nnz: [usize; 2],
    pub(crate) nnz_equivalent: usize,
    /// The factored model's product entries, or the CSR's entries.
    pub(crate) nnz: usize,
    pub(crate) features_bytes: usize,
    pub(crate) seed: u64,
    /// Bytes of the transition as the phase stores it.
    pub(crate) bytes: usize,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) csr_equivalent_bytes: Option<usize>,
    pub(crate) storage: String,
    pub(crate) build_s: Num,
}

/// One factored phase (`factored` or `factored-csr`): every kernel at each
/// horizon of [`super::factored::FACTORED_HORIZONS`], and for the factored
/// model its speed-up over the CSR.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct FactoredReport {
    pub(crate) model: FactoredModel,
    pub(crate) h15: KernelReport,
    pub(crate) h30: KernelReport,
    pub(crate) peak_rss_bytes: u64,
    /// `speedup_over_csr.hH.N.kernel`: the CSR's fastest time over the
    /// factored model's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) speedup_over_csr: Option<BTreeMap<String, PerThreads<SpeedupOverCsr>>>,
}

impl FactoredReport {
    /// The kernels at horizon `h`.
    pub(crate) fn at(&self, h: usize) -> &KernelReport {
        if h == 15 {
            &self.h15
        } else {
            &self.h30
        }
    }
}

/// How much faster the factored model runs each kernel than its CSR.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct SpeedupOverCsr {
    pub(crate) backward: Num,
    pub(crate) forward: Num,
    pub(crate) features: Num,
    pub(crate) maxent_iteration: Num,
    pub(crate) irlf_iteration: Num,
}

/// What the host gave at one end of the run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct HostProbe {
    pub(crate) stream_speedup_paired: Num,
    pub(crate) compute_probe_s: PerThreads<Num>,
    pub(crate) compute_speedup: Num,
    pub(crate) compute_speedup_paired: Num,
    pub(crate) rounds: usize,
}

/// The host probes at the start and at the end of the run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct HostReport {
    pub(crate) start: HostProbe,
    pub(crate) end: HostProbe,
}

/// What built the numbers.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Versions {
    pub(crate) rustc: String,
    #[serde(rename = "irlf-rs")]
    pub(crate) irlf_rs: String,
}

/// `core.json`: the main model's measurements at the top level (when it
/// ran), then the host, the other models and the versions.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct CoreReport {
    #[serde(flatten, default, skip_serializing_if = "Option::is_none")]
    pub(crate) main: Option<CsrReport>,
    pub(crate) stream_read_gbps: PerThreads<Num>,
    pub(crate) stream_read_gbps_end: PerThreads<Num>,
    pub(crate) host: HostReport,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) uniform_successors: Option<CsrReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) factored: Option<FactoredReport>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) factored_csr: Option<FactoredReport>,
    pub(crate) peak_rss_bytes: u64,
    pub(crate) versions: Versions,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_number_is_null_and_reads_back_as_nan() {
        let p = PerThreads {
            one: Num(1.5),
            two: Num(f64::NAN),
        };
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(text, r#"{"1":1.5,"2":null}"#);
        let back: PerThreads<Num> = serde_json::from_str(&text).unwrap();
        assert_eq!(back.get(0), 1.5);
        assert!(back.get(1).is_nan());
    }

    #[test]
    fn timings_without_a_floor_read_back_without_one() {
        let mut t: ThreadTimes = serde_json::from_value(serde_json::json!({
            "backward_s": 1.0, "backward_median_s": 1.0, "backward_baseline_isa_s": null,
            "forward_s": 1.0, "forward_median_s": 1.0, "forward_state_action_s": 1.0,
            "features_s": 1.0, "maxent_iteration_s": 2.0, "maxent_iteration_median_s": 2.0,
            "irlf_iteration_s": 3.0, "irlf_iteration_median_s": 3.0,
            "protocol_iteration_s": null, "protocol_iteration_median_s": null,
            "protocol_over_maxent_iteration": null, "backward_gbps": 1.0, "forward_gbps": 1.0,
            "forward_state_action_gbps": 1.0, "features_gbps": 1.0,
            "backward_fraction_of_stream": 0.5, "forward_fraction_of_stream": 0.5,
            "features_fraction_of_stream": 0.5
        }))
        .unwrap();
        assert!(t.floor.is_none());
        assert!(t.protocol_iteration_s.0.is_nan());
        let v = serde_json::to_value(&t).unwrap();
        assert!(v.get("floor_s").is_none() && v["protocol_iteration_s"].is_null());
        t.floor = Some(FloorTimes {
            floor_backward_s: 0.2,
            floor_forward_s: 0.1,
            floor_s: 0.3,
            exp_s: 0.2,
            maxent_iteration_over_floor: 4.0,
        });
        let back: ThreadTimes = serde_json::from_value(serde_json::to_value(&t).unwrap()).unwrap();
        assert_eq!(back.floor.map(|f| f.floor_s), Some(0.3));
    }
}
