//! The file formats of `docs/file-formats.md`: MDP bundles, weights, start
//! distributions and demonstrations.

use std::path::Path;

use mdp_core::{Dataset, Features, Mdp, StartDistribution, Support, Trajectory, Transition};

use crate::error::{CliError, Result};
use crate::npz::{read_npy_f64, read_text, Limits, Npz, Out};

fn to_usize(npz: &Npz, name: &str, data: Vec<i64>) -> Result<Vec<usize>> {
    match data.iter().position(|&x| x < 0) {
        Some(i) => Err(CliError::input(
            npz.path(),
            format!("`{name}`[{i}] = {} is negative", data[i]),
        )),
        None => Ok(data.into_iter().map(|x| x as usize).collect()),
    }
}

fn to_u32(npz: &Npz, name: &str, data: Vec<i64>) -> Result<Vec<u32>> {
    match data.iter().position(|&x| x < 0 || x > u32::MAX as i64) {
        Some(i) => Err(CliError::input(
            npz.path(),
            format!("`{name}`[{i}] = {} is not a valid index", data[i]),
        )),
        None => Ok(data.into_iter().map(|x| x as u32).collect()),
    }
}

/// Reads and validates an MDP bundle from bytes (`path` names it in errors),
/// its arrays decoded within `limits`.
///
/// # Errors
/// [`CliError::Input`] for a missing array, a wrong dtype or shape, an
/// array beyond the limits, or any validation error of the model
/// ([`CliError::Model`]).
pub fn bundle_from_bytes(bytes: Vec<u8>, path: &Path, limits: &Limits) -> Result<Mdp> {
    bundle_from_npz(Npz::from_bytes(bytes, path, limits)?)
}

fn bundle_from_npz(mut npz: Npz) -> Result<Mdp> {
    let path = &npz.path().to_path_buf();
    let s_n = npz.scalar("n_states")?;
    let a_n = npz.scalar("n_actions")?;
    if s_n < 1 || a_n < 1 {
        return Err(CliError::input(
            path,
            format!("n_states = {s_n} and n_actions = {a_n} must both be at least 1"),
        ));
    }
    let (s_n, a_n) = (s_n as usize, a_n as usize);
    let rows = s_n
        .checked_mul(a_n)
        .filter(|&r| r < usize::MAX)
        .ok_or_else(|| CliError::input(path, "n_states * n_actions overflows"))?;

    let indptr = npz.ints("transition_indptr")?;
    let indptr = npz.require("transition_indptr", indptr)?;
    npz.check_shape(
        "transition_indptr",
        &indptr,
        &[rows + 1],
        "S*A + 1 row pointers of the (S*A, S) CSR matrix with rows s*A + a",
    )?;
    let indices = npz.ints("transition_indices")?;
    let indices = npz.require("transition_indices", indices)?;
    let data = npz.f64s("transition_data")?;
    let data = npz.require("transition_data", data)?;
    if indices.shape.len() != 1 || data.shape != indices.shape {
        return Err(CliError::input(
            path,
            format!(
                "transition_indices {:?} and transition_data {:?} must be 1-D of the same length",
                indices.shape, data.shape
            ),
        ));
    }
    let transition = Transition::from_csr(
        s_n,
        a_n,
        to_usize(&npz, "transition_indptr", indptr.data)?,
        to_u32(&npz, "transition_indices", indices.data)?,
        data.data,
    )
    .map_err(|e| CliError::input(path, e.to_string()))?;

    let features = if npz.has("features") {
        let f = npz.f64s("features")?;
        let f = npz.require("features", f)?;
        if f.shape.len() != 2 {
            return Err(CliError::input(
                path,
                format!("`features` must be 2-D (rows, K), got shape {:?}", f.shape),
            ));
        }
        let support = support_of(path, f.shape[0], s_n, a_n)?;
        Features::dense(support, f.shape[0], f.shape[1], f.data)
            .map_err(|e| CliError::input(path, e.to_string()))?
    } else if npz.has("features_indptr") {
        let k = npz.scalar("n_features").map_err(|e| {
            CliError::input(
                path,
                format!(
                    "CSR features need the integer scalar `n_features` (scipy's .shape[1]): {e}"
                ),
            )
        })?;
        if k < 0 {
            return Err(CliError::input(
                path,
                format!("n_features = {k} is negative"),
            ));
        }
        let ip = npz.ints("features_indptr")?;
        let ip = npz.require("features_indptr", ip)?;
        let ix = npz.ints("features_indices")?;
        let ix = npz.require("features_indices", ix)?;
        let fd = npz.f64s("features_data")?;
        let fd = npz.require("features_data", fd)?;
        if ip.shape.len() != 1 {
            return Err(CliError::input(path, "`features_indptr` must be 1-D"));
        }
        let support = support_of(path, ip.shape[0].saturating_sub(1), s_n, a_n)?;
        Features::sparse(
            support,
            k as usize,
            to_usize(&npz, "features_indptr", ip.data)?,
            to_u32(&npz, "features_indices", ix.data)?,
            fd.data,
        )
        .map_err(|e| CliError::input(path, e.to_string()))?
    } else {
        return Err(CliError::input(
            path,
            format!("missing features: give `features` (dense, (S, K) or (S*A, K)) or `features_indptr`/`features_indices`/`features_data` with `n_features` (CSR); the archive has: {}", npz.names().join(", ")),
        ));
    };
    Mdp::new(transition, features).map_err(|e| CliError::input(path, e.to_string()))
}

fn support_of(path: &Path, rows: usize, s_n: usize, a_n: usize) -> Result<Support> {
    if rows == s_n {
        Ok(Support::State)
    } else if rows == s_n * a_n {
        Ok(Support::StateAction)
    } else {
        Err(CliError::input(path, format!("features have {rows} rows; expected S = {s_n} (per state) or S*A = {} (per state-action, rows s*A + a)", s_n * a_n)))
    }
}

/// Reads a bundle file, entry by entry ([`Npz::open`]: a regular file within the limits).
///
/// # Errors
/// As [`bundle_from_bytes`].
pub fn read_bundle(path: &Path, limits: &Limits) -> Result<Mdp> {
    bundle_from_npz(Npz::open(path, limits)?)
}

/// The arrays of a bundle for `mdp` (features as CSR if sparse, dense otherwise).
pub fn bundle_arrays(mdp: &Mdp) -> Vec<Out<'_>> {
    let t = mdp.transition();
    let phi = mdp.features();
    let rows = t.n_states() * t.n_actions();
    let mut out = vec![
        Out::i64s_owned("n_states", &[], vec![t.n_states() as i64]),
        Out::i64s_owned("n_actions", &[], vec![t.n_actions() as i64]),
        Out::i64s_owned(
            "transition_indptr",
            &[rows + 1],
            t.indptr().iter().map(|&x| x as i64).collect(),
        ),
        Out::i32s_owned(
            "transition_indices",
            &[t.nnz()],
            t.indices().iter().map(|&x| x as i32).collect(),
        ),
        Out::f64s("transition_data", &[t.nnz()], t.values()),
    ];
    match phi.sparse_parts() {
        Some((ip, ix)) => {
            let mut vals = Vec::with_capacity(ix.len());
            for r in 0..phi.rows() {
                phi.for_each_in_row(r, |_, x| vals.push(x));
            }
            out.push(Out::i64s_owned(
                "n_features",
                &[],
                vec![phi.n_features() as i64],
            ));
            out.push(Out::i64s_owned(
                "features_indptr",
                &[ip.len()],
                ip.iter().map(|&x| x as i64).collect(),
            ));
            out.push(Out::i32s_owned(
                "features_indices",
                &[ix.len()],
                ix.iter().map(|&x| x as i32).collect(),
            ));
            out.push(Out::f64s_owned("features_data", &[vals.len()], vals));
        }
        None => {
            let m = phi.as_faer().expect("a dense map");
            let mut dense = Vec::with_capacity(phi.rows() * phi.n_features());
            for r in 0..phi.rows() {
                for k in 0..phi.n_features() {
                    dense.push(m[(r, k)]);
                }
            }
            out.push(Out::f64s_owned(
                "features",
                &[phi.rows(), phi.n_features()],
                dense,
            ));
        }
    }
    out
}

fn is_json(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "json")
}

/// Reads weights: `.npy` float64 of shape `(K,)` or a JSON list.
///
/// # Errors
/// [`CliError::Input`] for another shape or type, non-finite or wrong length.
pub fn read_weights(path: &Path, features: &Features, limits: &Limits) -> Result<Vec<f64>> {
    let w = if is_json(path) {
        let text = read_text(path, limits)?;
        serde_json::from_str::<Vec<f64>>(&text)
            .map_err(|e| CliError::input(path, format!("expected a JSON list of numbers: {e}")))?
    } else {
        let a = read_npy_f64(path, limits)?;
        if a.shape.len() != 1 {
            return Err(CliError::input(
                path,
                format!("weights must have shape (K,), got {:?}", a.shape),
            ));
        }
        a.data
    };
    features
        .check_weights("weights", &w)
        .map_err(|e| CliError::input(path, e.to_string()))?;
    Ok(w)
}

/// Reads a start distribution: `.npy` float64 of shape `(S,)` or a JSON
/// list of start states (each weighing `1 / len`).
///
/// # Errors
/// [`CliError::Input`] naming the problem.
pub fn read_start(path: &Path, n_states: usize, limits: &Limits) -> Result<StartDistribution> {
    let r = if is_json(path) {
        let text = read_text(path, limits)?;
        let states = serde_json::from_str::<Vec<u64>>(&text).map_err(|e| {
            CliError::input(path, format!("expected a JSON list of state indices: {e}"))
        })?;
        let states: Vec<u32> = states
            .into_iter()
            .map(|s| s.min(u32::MAX as u64) as u32)
            .collect();
        StartDistribution::from_states(&states, n_states)
    } else {
        let a = read_npy_f64(path, limits)?;
        if a.shape.len() != 1 {
            return Err(CliError::input(
                path,
                format!("a start distribution has shape (S,), got {:?}", a.shape),
            ));
        }
        StartDistribution::new(a.data, n_states)
    };
    r.map_err(|e| CliError::input(path, e.to_string()))
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonTrajectory {
    states: Vec<i64>,
    actions: Vec<i64>,
}

/// Reads demonstrations: JSON Lines of `{"states": [...], "actions": [...]}`
/// or `.npz` with int arrays `states` and `actions` of shape `(N, h)`.
///
/// # Errors
/// [`CliError::Input`] naming the line or trajectory and what is wrong.
pub fn read_demos(
    path: &Path,
    n_states: usize,
    n_actions: usize,
    limits: &Limits,
) -> Result<Dataset> {
    let check = |v: Vec<i64>, what: &str, line: usize| -> Result<Vec<u32>> {
        match v.iter().position(|&x| x < 0 || x > u32::MAX as i64) {
            Some(i) => Err(CliError::input(
                path,
                format!(
                    "trajectory {line}: {what}[{i}] = {} is not a valid index",
                    v[i]
                ),
            )),
            None => Ok(v.into_iter().map(|x| x as u32).collect()),
        }
    };
    let mut trajs = Vec::new();
    if path.extension().is_some_and(|e| e == "npz") {
        let mut npz = Npz::open(path, limits)?;
        let s = npz.ints("states")?;
        let s = npz.require("states", s)?;
        let a = npz.ints("actions")?;
        let a = npz.require("actions", a)?;
        if s.shape.len() != 2 || s.shape != a.shape {
            return Err(CliError::input(
                path,
                format!(
                    "`states` {:?} and `actions` {:?} must both have shape (N, h)",
                    s.shape, a.shape
                ),
            ));
        }
        let h = s.shape[1];
        if h == 0 {
            return Err(CliError::input(
                path,
                format!("`states` has shape {:?}: trajectories of no steps", s.shape),
            ));
        }
        for i in 0..s.shape[0] {
            trajs.push(Trajectory::new(
                check(s.data[i * h..(i + 1) * h].to_vec(), "states", i)?,
                check(a.data[i * h..(i + 1) * h].to_vec(), "actions", i)?,
            ));
        }
    } else {
        let text = read_text(path, limits)?;
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let t: JsonTrajectory = serde_json::from_str(line).map_err(|e| {
                CliError::input(
                    path,
                    format!(
                        "line {}: expected {{\"states\": [...], \"actions\": [...]}}: {e}",
                        i + 1
                    ),
                )
            })?;
            let n = trajs.len();
            trajs.push(Trajectory::new(
                check(t.states, "states", n)?,
                check(t.actions, "actions", n)?,
            ));
        }
    }
    Dataset::new(trajs, n_states, n_actions).map_err(|e| CliError::input(path, e.to_string()))
}
