//! The reproduction's text and statistics: the generated sets' data
//! statistics, the behaviour table, and the report's sentences on the
//! ground truth and the learners' step.

use std::collections::BTreeMap;

use irlf_experiment::ScenarioResult;

use crate::behaviour::CellStats;
use crate::generate::Run;
use crate::ground_truth::{GroundTruth, GroundTruthFit, StepChoice};

/// Statistics of a generated set: acceptance, continuous path length and
/// closest distance from the simulator, and `cells`, its cell-based rates
/// ([`CellStats`], the same measure as every policy's; the validation's).
pub(crate) fn data_stats(runs: &[Run], cells: &CellStats) -> serde_json::Value {
    let mut by_kind: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    for r in runs {
        let e = by_kind.entry(r.kind.key()).or_insert((0, 0));
        e.0 += 1;
        e.1 += r.attempts;
    }
    let lengths: Vec<f64> = runs.iter().map(Run::path_length).collect();
    let mins: Vec<f64> = runs.iter().map(|r| r.min_distance).collect();
    let stat = |v: &[f64]| {
        serde_json::json!({
            "mean": v.iter().sum::<f64>() / v.len() as f64,
            "min": v.iter().copied().fold(f64::INFINITY, f64::min),
            "max": v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    };
    serde_json::json!({
        "runs": runs.len(),
        "accepted_of_attempts": by_kind.iter().map(|(k, (n, a))| (k.to_string(), serde_json::json!({"accepted": n, "attempts": a}))).collect::<BTreeMap<_, _>>(),
        "walker_runs": runs.iter().filter(|r| r.worlds[0].person.walking).count(),
        "path_length_m": stat(&lengths),
        "continuous_min_distance_m": stat(&mins),
        "continuous_contact_runs": runs.iter().filter(|r| r.contact()).count(),
        "continuous_walker_path_runs": runs.iter().filter(|r| r.entered_path).count(),
        "cells": cells,
    })
}

/// Markdown table of the behavioural metrics.
pub(crate) fn behaviour_table(result: &ScenarioResult) -> String {
    irlf_experiment::behaviour_table(
        "Behaviour from the test starts (seeded rollouts in the MDP, distances between cell centres; learners: mean ± s.e.m. over runs of the final policy):",
        &[
            ("reach_rate", "reach target"),
            ("reach_without_contact_rate", "reach without contact"),
            ("contact_rate", "contact"),
            ("walker_path_rate", "walker's path"),
            ("mean_min_distance_m", "mean min distance (m)"),
        ],
        result,
    )
}

/// The report's sentence on the ground truth: how each fit ended.
pub(crate) fn ground_truth_line(gt: &GroundTruth, cached: bool) -> String {
    let fit = |name: &str, f: &GroundTruthFit| {
        format!(
            "on {name} {} after {} planner calls ({}): max-norm gradient {:.4}, feature mismatch left {:.4} (worst feature {}, {}: mu~ {:.3}, mu_pi {:.3}), largest |w| {:.2}",
            if f.converged { "converged" } else { "**did not converge**" },
            f.planner_calls,
            f.stop_detail,
            f.final_gradient,
            f.final_mismatch,
            f.worst_feature.index,
            f.worst_feature.block,
            f.worst_feature.mu_tilde,
            f.worst_feature.mu_pi,
            f.max_abs_weight,
        )
    };
    format!(
        "\nGround truth: MCE IRL with L-BFGS and an L2 penalty of {} to a max-norm gradient of {} (expected feature counts per episode){}: {}; {}. Without the penalty the dual is unbounded below (a proof, `g(w) < 0`, is found within a few iterations on the quick grid): no policy of the counted model reproduces the simulator's runs exactly, because the simulator's robot knows where it is within a cell. The feature mismatch left at the penalised optimum is `l2 |w|` feature by feature.\n",
        gt.l2,
        gt.tolerance,
        if cached { ", read from the cache" } else { "" },
        fit("D", &gt.fit_d),
        fit("F", &gt.fit_f),
    )
}

/// The report's sentence on the learners' step.
pub(crate) fn step_line(learning_rate: f64, step: Option<&StepChoice>) -> String {
    match step {
        None => format!("\nThe learners' step is {learning_rate}, set by the caller.\n"),
        Some(c) => format!(
            "\nThe learners' step is {learning_rate}, chosen from the data: the largest of the candidates at which fixed-step MCE IRL on D lowers its dual at each of its first {} iterations ({}{}).\n",
            c.iterations,
            c.trials
                .iter()
                .map(|t| format!(
                    "{}: {}",
                    t.step,
                    if t.passed {
                        "falls throughout".to_string()
                    } else {
                        format!("rises at iteration {}", t.duals.len().saturating_sub(1))
                    }
                ))
                .collect::<Vec<_>>()
                .join("; "),
            if c.rule_met { "" } else { "; no candidate met the rule, so the smallest is used" },
        ),
    }
}
