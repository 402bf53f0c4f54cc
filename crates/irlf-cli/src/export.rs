//! `irlf export`: a built-in domain's model as a bundle with its
//! ground-truth weights (and, for the social-navigation domain, its
//! generated D and F as JSON Lines beside it).

use std::path::Path;

use irlf_cli::bundle::bundle_arrays;
use irlf_cli::output::{check_finite, write_outputs, Output};
use irlf_cli::write::Out;
use irlf_cli::{CliError, Result};
use mdp_core::Mdp;
use serde_json::json;

use irlf_experiment::domain::{InstanceRequest, Preset, Silent};

use crate::emit;

/// Writes `domain`'s instance (its `scenario`; for a generated domain the
/// preset `quick` or full, `seed`, and its ground truth read from or
/// written to `cache`) to `out`.
pub(crate) fn export(
    json: bool,
    domain: &str,
    scenario: Option<String>,
    out: &Path,
    quick: bool,
    cache: Option<&Path>,
    seed: u64,
) -> Result<()> {
    let d = irlf_domains::find(domain).map_err(|e| CliError::Usage(e.to_string()))?;
    if !d.instance_is_generated() && (quick || cache.is_some()) {
        return Err(CliError::Usage(format!(
            "--quick and --cache apply to the {} export only",
            irlf_domains::generated().join(", ")
        )));
    }
    let request = InstanceRequest {
        scenario,
        preset: if quick { Preset::Quick } else { Preset::Full },
        seed,
        cache: cache.map(Path::to_path_buf),
        options: Default::default(),
    };
    let instance = d.instance(&request, &Silent).map_err(|e| {
        if irlf_domains::is_usage_error(&e) {
            CliError::Usage(e.to_string())
        } else {
            CliError::domain(e)
        }
    })?;
    // A domain with data of its own also writes its D and F.
    let mut demos: Vec<(std::path::PathBuf, Vec<u8>)> = Vec::new();
    if let Some((data_d, data_f)) = &instance.demonstrations {
        demos.push((beside(out, "d"), jsonl(data_d)));
        demos.push((beside(out, "f"), jsonl(data_f)));
    }
    let csr = instance.transition.to_csr()?.into_owned();
    let name = instance.scenario;
    let (w_d, w_f) = (instance.w_d, instance.w_f);
    let m = Mdp::new(csr, instance.features)?;
    let mut arrays = bundle_arrays(&m);
    arrays.push(Out::f64s("w_d", &[w_d.len()], &w_d));
    arrays.push(Out::f64s("w_f", &[w_f.len()], &w_f));
    check_finite(&arrays)?;
    let mut outputs = vec![(out, Output::Npz(&arrays))];
    outputs.extend(
        demos
            .iter()
            .map(|(p, bytes)| (p.as_path(), Output::Bytes(bytes))),
    );
    write_outputs(outputs)?;
    let written: Vec<String> = demos
        .iter()
        .map(|(p, _)| p.to_string_lossy().into_owned())
        .collect();
    emit(
        json,
        json!({"out": out.to_string_lossy(), "scenario": name, "n_states": m.n_states(), "n_actions": m.n_actions(), "demonstrations": written}),
        format!(
            "wrote {} ({name}: {} states, {} actions, with w_d and w_f){}",
            out.display(),
            m.n_states(),
            m.n_actions(),
            if written.is_empty() {
                String::new()
            } else {
                format!(" and the generated D and F as {}", written.join(", "))
            }
        ),
    );
    Ok(())
}

/// `DIR/STEM-suffix.jsonl` beside `out` (`sn.npz` -> `sn-d.jsonl`).
fn beside(out: &std::path::Path, suffix: &str) -> std::path::PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "export".into());
    out.with_file_name(format!("{stem}-{suffix}.jsonl"))
}

/// A dataset as JSON Lines demonstrations, the format `irlf learn` reads:
/// one `{"states": [...], "actions": [...]}` per trajectory.
fn jsonl(data: &mdp_core::Dataset) -> Vec<u8> {
    let mut out = Vec::new();
    for t in data.trajectories() {
        let line = json!({"states": t.states, "actions": t.actions});
        out.extend_from_slice(line.to_string().as_bytes());
        out.push(b'\n');
    }
    out
}
