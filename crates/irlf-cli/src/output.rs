//! The command's outputs: never a non-finite result, never an input
//! replaced, all written or none.

use std::io::Write;
use std::path::{Path, PathBuf};

use irl_maxent::{FitFailure, IterationRecord, StopReason};
use mdp_io::write::{write_npz, Out};
use serde::Serialize;

use crate::error::{CliError, Result};

/// [`CliError::NonFinite`] for the first output array holding a NaN or an
/// infinity: no command writes a non-finite result.
///
/// # Errors
/// As above.
pub fn check_finite(arrays: &[Out]) -> Result<()> {
    match arrays
        .iter()
        .find_map(|a| a.first_non_finite().map(|(i, v)| (a, i, v)))
    {
        Some((a, index, value)) => Err(CliError::NonFinite {
            quantity: a.name().to_string(),
            index,
            value,
        }),
        None => Ok(()),
    }
}

/// The file-system identity of `path` if it exists: (device, inode) on
/// Unix, the canonical path elsewhere.
fn identity(path: &Path) -> Option<(u64, u64, PathBuf)> {
    let meta = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((meta.dev(), meta.ino(), PathBuf::new()))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        Some((0, 0, std::fs::canonicalize(path).ok()?))
    }
}

/// Refuses outputs that are the same file as an input (by device and inode,
/// so through any link or spelling of the path) or as each other: writing
/// them would replace the input.
///
/// # Errors
/// [`CliError::Usage`] naming both paths.
pub fn check_outputs(outputs: &[&Path], inputs: &[&Path]) -> Result<()> {
    for (i, out) in outputs.iter().enumerate() {
        for other in &outputs[i + 1..] {
            if out == other {
                return Err(CliError::Usage(format!(
                    "two outputs are the same file {}",
                    out.to_string_lossy()
                )));
            }
        }
        let Some(id) = identity(out) else { continue };
        for input in inputs {
            if identity(input).is_some_and(|i| i == id) {
                return Err(CliError::Usage(format!(
                    "the output {} is the input {} (the same file); write elsewhere",
                    out.to_string_lossy(),
                    input.to_string_lossy()
                )));
            }
        }
    }
    Ok(())
}

/// Writes a command's outputs all or none: every file is written in full
/// and synced to an exclusively created temporary beside its target (an
/// unpredictable name, never a link followed) before any is renamed into
/// place; if a write fails nothing is renamed, and if a rename fails the
/// outputs already renamed are removed again.
///
/// # Errors
/// [`CliError::Io`] naming the file.
pub fn write_outputs(outputs: Vec<(&Path, Output<'_>)>) -> Result<()> {
    let mut staged = Vec::with_capacity(outputs.len());
    for (path, what) in outputs {
        let io = |source| CliError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = mdp_core::AtomicFile::create(path).map_err(io)?;
        match what {
            Output::Npz(arrays) => {
                file = write_npz(file, arrays).map_err(io)?;
            }
            Output::Bytes(b) => file.write_all(b).map_err(io)?,
            Output::Json(value) => {
                let mut w = std::io::BufWriter::new(&mut file);
                serde_json::to_writer_pretty(&mut w, value)
                    .map_err(std::io::Error::from)
                    .and_then(|()| w.flush())
                    .map_err(io)?;
            }
        }
        file.sync().map_err(io)?;
        staged.push((path, file));
    }
    let mut done: Vec<&Path> = Vec::with_capacity(staged.len());
    for (path, file) in staged {
        if let Err(source) = file.commit() {
            for p in done {
                let _ = std::fs::remove_file(p);
            }
            return Err(CliError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
        done.push(path);
    }
    Ok(())
}

/// One output of a command.
pub enum Output<'a> {
    /// An `.npz` archive of these arrays.
    Npz(&'a [Out<'a>]),
    /// These bytes (a JSON summary).
    Bytes(&'a [u8]),
    /// `learn`'s summary as pretty-printed JSON, serialised straight into
    /// the file (a summary holding vectors of many features is never built
    /// as a string or a JSON tree first, which would cost several times its
    /// size).
    Json(&'a LearnSummary<'a>),
}

/// The `.json` summary `irlf learn` writes beside its
/// `.npz` result. Its fields are named as in the file; they are declared in
/// alphabetical order, the order of the file's keys.
#[derive(Serialize)]
pub struct LearnSummary<'a> {
    /// `"maxent"` or `"irlf"`.
    pub algo: &'static str,
    /// The iterate of smallest gradient max-norm.
    pub best_iteration: usize,
    /// Why the fit cannot succeed, when it was found.
    pub failure: Option<&'a FitFailure>,
    /// One entry per kind of failure (IRLF; one for one set of failures).
    pub failure_kinds: Vec<KindSummary<'a>>,
    /// The failure as a sentence.
    pub failure_message: Option<String>,
    /// One record per iteration.
    pub history: &'a [IterationRecord],
    /// The number of iterations.
    pub iterations: usize,
    /// The L2 penalty.
    pub l2: f64,
    /// `mu_pi|D` of the returned policy.
    pub mu_policy_success: &'a [f64],
    /// `mu~D`.
    pub mu_tilde_success: &'a [f64],
    /// The optimiser with its settings.
    pub optimizer: String,
    /// Planner calls made in all.
    pub planner_calls: usize,
    /// The iterate returned.
    pub returned_iteration: usize,
    /// Why the run stopped, as a name.
    pub stop: &'static str,
    /// Why the run stopped, with its figures.
    pub stop_detail: &'a StopReason,
    /// `w^D` of the returned iterate.
    pub weights: &'a [f64],
    /// The failures' multipliers of the returned iterate (IRLF): `w^F` for
    /// one set of failures, every kind's `w^{F_k}` one after another for
    /// several (each kind's is in its entry of `failure_kinds`).
    pub weights_failure: Option<&'a [f64]>,
}

/// One kind of failure in the summary of `irlf learn`.
#[derive(Serialize)]
pub struct KindSummary<'a> {
    /// The kind's name (`--failure NAME=FILE`, or the file's stem).
    pub name: &'a str,
    /// The file its demonstrations came from.
    pub file: String,
    /// Its schedule of `lambda_k`, as a sentence.
    pub schedule: String,
    /// `w^{F_k}` of the returned iterate.
    pub weights: &'a [f64],
    /// The returned iterate's `lambda_k`, `||w^{F_k}||` and mismatch.
    #[serde(flatten)]
    pub record: &'a irl_maxent::FailureKindRecord,
}
