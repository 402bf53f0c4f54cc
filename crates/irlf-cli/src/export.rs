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

use crate::{emit, Domain};

/// Writes `domain` (its `scenario`; the social-navigation domain's preset
/// `quick` or full, its ground truth read from or written to `cache`) to
/// `out`.
pub(crate) fn export(
    json: bool,
    domain: Domain,
    scenario: Option<String>,
    out: &Path,
    quick: bool,
    cache: Option<&Path>,
    seed: u64,
) -> Result<()> {
    if domain != Domain::Socialnav && (quick || cache.is_some()) {
        return Err(CliError::Usage(
            "--quick and --cache apply to the socialnav export only".into(),
        ));
    }
    // The socialnav export also writes its generated D and F.
    let mut demos: Vec<(std::path::PathBuf, Vec<u8>)> = Vec::new();
    let (m, w_d, w_f, name) = match domain {
        Domain::Grid => {
            let name = scenario.unwrap_or_else(|| "contrasting".into());
            let (_, d, f) = domains_grid::SCENARIOS
                .iter()
                .find(|(n, _, _)| *n == name)
                .ok_or_else(|| {
                    CliError::Usage(format!(
                        "unknown grid scenario `{name}` (contrasting, overlapping, complementary)"
                    ))
                })?;
            let g = domains_grid::Grid::default();
            (
                g.build()?,
                domains_grid::weights(d, g.size).map_err(CliError::domain)?,
                domains_grid::weights(f, g.size).map_err(CliError::domain)?,
                name,
            )
        }
        Domain::Factory => {
            if let Some(s) = scenario.filter(|s| s != "factory") {
                return Err(CliError::Usage(format!(
                    "the factory domain has one scenario, `factory`, not `{s}`"
                )));
            }
            (
                domains_factory::build(Default::default())?,
                domains_factory::W_D.to_vec(),
                domains_factory::W_F.to_vec(),
                "factory".into(),
            )
        }
        Domain::Socialnav => {
            if let Some(s) = scenario.filter(|s| s != "socialnav") {
                return Err(CliError::Usage(format!(
                    "the socialnav domain has one scenario, `socialnav`, not `{s}`"
                )));
            }
            let settings = if quick {
                domains_socialnav::Settings::quick(seed)
            } else {
                domains_socialnav::Settings::full(seed)
            };
            let built = domains_socialnav::build(&settings).map_err(CliError::domain)?;
            let (gt, _) =
                domains_socialnav::ground_truth(&built, cache, &experiment::domain::Silent)
                    .map_err(CliError::domain)?;
            for (suffix, runs) in [("d", &built.d), ("f", &built.f)] {
                let data = built.dataset(runs).map_err(CliError::domain)?;
                demos.push((beside(out, suffix), jsonl(&data)));
            }
            let csr = built.transition.to_csr()?;
            (
                Mdp::new(csr, built.features)?,
                gt.w_d,
                gt.w_f,
                "socialnav".into(),
            )
        }
    };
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
