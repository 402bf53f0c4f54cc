//! Outputs: `summary.json` and `curves.csv`.

use std::collections::BTreeMap;
use std::path::Path;

use mdp_core::write_atomic;
use serde::Serialize;

use crate::claims::{claims_table, tally, ClaimResult};
use crate::figure::{CurveData, CurvePanel};
use crate::protocol::{Protocol, ScenarioResult, LEARNERS};

/// Everything one domain's reproduction produced.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Domain name.
    pub domain: String,
    /// The model's sizes (`n_states`, `n_actions`, `n_features`, `nnz`, and
    /// whatever else the domain records about its model).
    pub model: BTreeMap<String, serde_json::Value>,
    /// Results by scenario name.
    pub scenarios: BTreeMap<String, ScenarioResult>,
    /// Free-form notes recorded with the results (preset, variant, ...).
    pub notes: BTreeMap<String, String>,
    /// Further top-level sections of `summary.json` (for example `fig3`).
    #[serde(flatten)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

/// Writes `summary.json` and `curves.csv` (tidy: scenario, learner, run,
/// iteration, v_d_test, v_f_test) under `dir`, each atomically.
///
/// # Errors
/// I/O errors.
pub fn write_outputs(dir: &Path, summary: &Summary) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let json = serde_json::to_string_pretty(summary).map_err(std::io::Error::other)?;
    write_atomic(&dir.join("summary.json"), json.as_bytes())?;
    let mut csv = String::from("scenario,learner,run,iteration,v_d_test,v_f_test\n");
    for (name, r) in &summary.scenarios {
        for learner in LEARNERS {
            for (run, curve) in r.learners[learner].curves.iter().enumerate() {
                for (it, (vd, vf)) in curve.iter().enumerate() {
                    csv.push_str(&format!("{name},{learner},{run},{it},{vd},{vf}\n"));
                }
            }
        }
    }
    write_atomic(&dir.join("curves.csv"), csv.as_bytes())
}

/// A domain's section of REPORT.md: its title, how many claims hold, are
/// inconclusive or contradicted, and the claims table.
pub fn claims_section(title: &str, claims: &[ClaimResult]) -> String {
    let [holds, open, against] = tally(claims);
    let mut s = format!(
        "## {title}\n\nVerdicts of the {} claims: holds {holds}, inconclusive {open}, contradicted {against} (paired sign-flip test over runs, one-sided p < 0.05; similarity: mean ± 2 s.e.m. inside the margin).\n",
        claims.len()
    );
    if let Some(n) = claims.iter().map(|c| c.n).min() {
        let floor = 0.5f64.powi(n as i32);
        if floor >= crate::stats::ALPHA {
            s.push_str(&format!(
                "With {n} runs the smallest one-sided p the test can give is 1/2^{n} = {floor:.3}, so no directional claim can hold at this size: this is a smoke test; `--full` runs the paper's protocol.\n"
            ));
        }
    }
    s.push('\n');
    s.push_str(&claims_table(claims));
    s
}

/// Final values (mean ± s.e.m. over runs), the total variation of each
/// learner's V_D,test curve (its oscillation) and the reference policies'
/// values, one Markdown table for all scenarios.
pub fn finals_table(results: &std::collections::BTreeMap<String, ScenarioResult>) -> String {
    let mut t = String::from("\nFinal values (mean ± s.e.m. over runs) and total variation of the V_D,test curve (oscillation):\n\n| scenario | learner | V_D,test | V_F,test | total variation of V_D |\n|---|---|---|---|---|\n");
    for (name, r) in results {
        for l in LEARNERS {
            let x = &r.learners[l];
            t.push_str(&format!(
                "| {name} | {l} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} ± {:.3} |\n",
                x.finals.v_d_test.mean,
                x.finals.v_d_test.sem,
                x.finals.v_f_test.mean,
                x.finals.v_f_test.sem,
                x.total_variation_v_d.mean,
                x.total_variation_v_d.sem
            ));
        }
        for p in ["success_policy", "failure_policy"] {
            let x = &r.reference[p];
            t.push_str(&format!(
                "| {name} | {} | {:.3} | {:.3} | |\n",
                p.replace('_', " "),
                x.v_d_test,
                x.v_f_test
            ));
        }
    }
    let mut failed = Vec::new();
    for (name, r) in results {
        for l in LEARNERS {
            let x = &r.learners[l];
            for (reason, n) in x.failed_stops() {
                failed.push(format!("{name} {l}: {n} of {} {reason}", x.stops.len()));
            }
        }
    }
    if !failed.is_empty() {
        t.push_str(&format!(
            "\nFits that cannot succeed (found on the way; each run still went on to the protocol's last iteration): {}. `unbounded`: no policy of the model produces the demonstrations' feature expectations (sampled demonstrations usually), so the learned weights grow without end; `diverged`: the step is too large for the features' scale (docs/optimizers.md, \"When a fit cannot succeed\").\n",
            failed.join("; ")
        ));
    }
    t
}

/// A Markdown table of behavioural metrics ([`ScenarioResult`]'s
/// `reference_behaviour` and each learner's per-run `behaviour`): one row
/// per reference policy (its value of each metric) and per learner that
/// has behaviour (mean ± s.e.m. over runs), one column per
/// `(key, header)` of `columns`, under the sentence `caption`.
pub fn behaviour_table(caption: &str, columns: &[(&str, &str)], r: &ScenarioResult) -> String {
    let mut t = format!("\n{caption}\n\n| policy |");
    for (_, header) in columns {
        t.push_str(&format!(" {header} |"));
    }
    t.push_str(&format!("\n|---|{}\n", "---|".repeat(columns.len())));
    let cell = |b: &crate::protocol::Behaviour, k: &str| b.get(k).copied().unwrap_or(f64::NAN);
    for (name, b) in &r.reference_behaviour {
        t.push_str(&format!("| {} |", name.replace('_', " ")));
        for (k, _) in columns {
            t.push_str(&format!(" {:.3} |", cell(b, k)));
        }
        t.push('\n');
    }
    for l in LEARNERS {
        let runs = &r.learners[l].behaviour;
        if runs.is_empty() {
            continue;
        }
        t.push_str(&format!("| {l} |"));
        for (k, _) in columns {
            let s = crate::Stat::of(&runs.iter().map(|b| cell(b, k)).collect::<Vec<_>>());
            t.push_str(&format!(" {:.3} ± {:.3} |", s.mean, s.sem));
        }
        t.push('\n');
    }
    t
}

/// The protocol's settings as one sentence for the reports.
pub fn settings_line(protocol: &Protocol) -> String {
    format!(
        "\nSettings (not tuned toward any claim): step {} on w^D, w^D starts at {}, IRLF {}, annealed IRLF {}, learners' planner {}, experts' planner {}, {} test and {} + {} training initial states, demonstrations {}, experts the {}.\n",
        protocol.learning_rate,
        protocol.initial_weights,
        irlf::Lambda::Fixed(protocol.lambda_fixed),
        protocol.lambda_annealed,
        protocol.plan,
        protocol.expert_plan,
        protocol.n_test,
        protocol.n_train_d,
        protocol.n_train_f,
        match protocol.sampled_trajectories {
            None => "exact (forward pass of the expert policy)".to_string(),
            Some(n) => format!("{n} sampled trajectories per initial state"),
        },
        if protocol.expert_beta == 1.0 {
            "soft policies of w*".to_string()
        } else {
            format!("soft policies of {} w* (inverse temperature {})", protocol.expert_beta, protocol.expert_beta)
        }
    )
}

/// The two panels of one scenario's value curves: `V_D,test` and
/// `V_F,test` over iterations for the three learners (mean ± s.e.m.), the
/// two reference policies as dashed lines.
pub fn value_panels(title: &str, r: &ScenarioResult) -> Vec<CurvePanel> {
    const LABELS: [(&str, &str); 3] = [
        ("irl", "IRL"),
        ("irlf", "IRLF"),
        ("irlf_annealed", "IRLF (annealed)"),
    ];
    [false, true]
        .into_iter()
        .map(|failure| {
            let y = if failure { "V_F,test" } else { "V_D,test" };
            let pick = |p: &str| {
                let x = &r.reference[p];
                if failure {
                    x.v_f_test
                } else {
                    x.v_d_test
                }
            };
            CurvePanel {
                title: format!("{title}: {y}"),
                y_label: y.to_string(),
                curves: LABELS
                    .iter()
                    .map(|(k, label)| {
                        let l = &r.learners[*k];
                        let band = if failure { &l.v_f_test } else { &l.v_d_test };
                        CurveData {
                            label: label.to_string(),
                            mean: band.mean.clone(),
                            sem: band.sem.clone(),
                            runs: Vec::new(),
                        }
                    })
                    .collect(),
                references: vec![
                    ("success policy".to_string(), pick("success_policy")),
                    ("failure policy".to_string(), pick("failure_policy")),
                ],
                y_range: None,
            }
        })
        .collect()
}

/// The process's peak resident set so far (`VmHWM` of `/proc/self/status`),
/// in bytes; `None` where that file does not exist (outside Linux).
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
