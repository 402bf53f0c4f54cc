//! The printed tables of a bench run.

use super::report::{CsrModel, FactoredModel, KernelReport, KernelStat, ThreadTimes};

/// What a table's heading says of its model.
pub(crate) struct ModelLine {
    n_states: usize,
    n_actions: usize,
    nnz: usize,
    n_features: usize,
}

impl From<&CsrModel> for ModelLine {
    fn from(m: &CsrModel) -> Self {
        ModelLine {
            n_states: m.n_states,
            n_actions: m.n_actions,
            nnz: m.nnz,
            n_features: m.n_features,
        }
    }
}

impl From<&FactoredModel> for ModelLine {
    fn from(m: &FactoredModel) -> Self {
        ModelLine {
            n_states: m.n_states,
            n_actions: m.n_actions,
            nnz: m.nnz,
            n_features: m.n_features,
        }
    }
}

type Row = (fn(&ThreadTimes) -> f64, &'static str);

pub(crate) fn print_table(name: &str, r: &KernelReport, m: &ModelLine, horizon: usize) {
    println!(
        "\nmodel ({name}): {} states x {} actions, {} non-zeros, {} features; h = {horizon}",
        m.n_states, m.n_actions, m.nnz, m.n_features
    );
    println!("{:<34} {:>10} {:>10}", "", "1 thread", "2 threads");
    let rows: [Row; 20] = [
        (|t| t.backward_s.0, "backward pass [s]"),
        (|t| t.backward_median_s.0, "  median over rounds [s]"),
        (
            |t| t.backward_baseline_isa_s.0,
            "backward, baseline kernel [s]",
        ),
        (|t| t.forward_s.0, "forward pass [s]"),
        (|t| t.forward_median_s.0, "  median over rounds [s]"),
        (
            |t| t.forward_state_action_s.0,
            "forward, state-action occ. [s]",
        ),
        (|t| t.features_s.0, "feature expectations [s]"),
        (|t| t.maxent_iteration_s.0, "MCE IRL iteration [s]"),
        (
            |t| t.maxent_iteration_median_s.0,
            "  median over iterations [s]",
        ),
        (|t| t.irlf_iteration_s.0, "IRLF iteration [s]"),
        (
            |t| t.irlf_iteration_median_s.0,
            "  median over iterations [s]",
        ),
        (
            |t| t.protocol_iteration_s.0,
            "protocol iteration (test cols) [s]",
        ),
        (
            |t| t.protocol_over_maxent_iteration.0,
            "protocol / MCE IRL iteration",
        ),
        (
            |t| t.floor.as_ref().map_or(f64::NAN, |f| f.floor_s),
            "floor: streaming only [s]",
        ),
        (
            |t| t.floor.as_ref().map_or(f64::NAN, |f| f.exp_s),
            "floor: exponentials only [s]",
        ),
        (
            |t| {
                t.floor
                    .as_ref()
                    .map_or(f64::NAN, |f| f.maxent_iteration_over_floor)
            },
            "MCE IRL iteration / (floor + exp)",
        ),
        (|t| t.backward_gbps.0, "backward [GB/s]"),
        (|t| t.forward_gbps.0, "forward [GB/s]"),
        (
            |t| t.backward_fraction_of_stream.0,
            "backward / stream read",
        ),
        (|t| t.forward_fraction_of_stream.0, "forward / stream read"),
    ];
    for (get, label) in rows {
        let v = [get(&r.threads.one), get(&r.threads.two)];
        if v.iter().all(|x| x.is_nan()) {
            // Not measured for this model (the floor probe and the
            // protocol iteration run on the factored model only).
            continue;
        }
        println!("{label:<34} {:>10.3} {:>10.3}", v[0], v[1]);
    }
    let stats: [(&KernelStat, &str); 3] = [
        (
            &r.speedup_2_threads,
            "2-thread speed-up (fastest / fastest)",
        ),
        (
            &r.speedup_2_threads_paired,
            "  paired (median over rounds of the ratio within a round)",
        ),
        (
            &r.host_compute_speedup_paired,
            "  compute probe in the same rounds (the host's ceiling)",
        ),
    ];
    for (s, label) in stats {
        println!(
            "{label}: backward {:.2}x, forward {:.2}x, MCE IRL iteration {:.2}x, IRLF iteration {:.2}x",
            s.backward.0, s.forward.0, s.maxent_iteration.0, s.irlf_iteration.0
        );
    }
}
