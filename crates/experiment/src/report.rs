//! Outputs: `summary.json` and `curves.csv`.

use std::collections::BTreeMap;
use std::path::Path;

use mdp_core::write_atomic;
use serde::Serialize;

use crate::protocol::{ScenarioResult, LEARNERS};

/// Everything one domain's reproduction produced.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Domain name.
    pub domain: String,
    /// `n_states`, `n_actions`, `n_features`, `nnz`.
    pub model: BTreeMap<String, usize>,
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
