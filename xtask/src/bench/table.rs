//! The printed tables of a bench run.

use serde_json::Value;

pub(crate) fn print_table(name: &str, r: &Value, m: &Value, horizon: usize) {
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
        ("protocol_iteration_s", "protocol iteration (test cols) [s]"),
        (
            "protocol_over_maxent_iteration",
            "protocol / MCE IRL iteration",
        ),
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
            // Not measured for this model (the floor probe and the
            // protocol iteration run on the factored model only).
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
