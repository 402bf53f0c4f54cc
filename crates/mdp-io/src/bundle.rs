//! The file formats of `docs/file-formats.md`: MDP bundles, weights, start
//! distributions and demonstrations.

use std::path::Path;

use mdp_core::{Dataset, Features, Mdp, StartDistribution, Support, Trajectory, Transition};

use crate::error::{InputError, Result};
use crate::json::{try_map, TryVec};
use crate::limits::{read_text, Limits};
use crate::npz::{Npy, Npz};
use crate::write::Out;

/// Reads and validates an MDP bundle from bytes (`path` names it in errors),
/// its arrays decoded within `limits`.
///
/// # Errors
/// [`InputError`] for a missing array, a wrong dtype or shape, an array
/// beyond the limits, or any validation error of the model.
pub fn bundle_from_bytes(bytes: Vec<u8>, path: &Path, limits: &Limits) -> Result<Mdp> {
    bundle_from_npz(Npz::from_bytes(bytes, path, limits)?)
}

/// How a bundle stores its features, from the headers alone.
enum FeatureLayout {
    /// `features`, `(rows, k)`.
    Dense { rows: usize, k: usize },
    /// `features_indptr` of `rows + 1`, `features_indices`/`features_data`
    /// of `nnz`.
    Csr { rows: usize, k: usize, nnz: u64 },
}

/// The bundle's arrays, in the order they are decoded.
const TRANSITION: [&str; 3] = ["transition_indptr", "transition_indices", "transition_data"];
const CSR_FEATURES: [&str; 3] = ["features_indptr", "features_indices", "features_data"];

fn bundle_from_npz(mut npz: Npz) -> Result<Mdp> {
    let path = &npz.path().to_path_buf();
    let bad = |m: String| InputError::new(path, m);
    // Every header first: no array is decoded until every shape and dtype
    // agrees with every other and the total is within the limit.
    let s_n = npz.scalar("n_states")?;
    let a_n = npz.scalar("n_actions")?;
    if s_n < 1 || a_n < 1 {
        return Err(bad(format!(
            "n_states = {s_n} and n_actions = {a_n} must both be at least 1"
        )));
    }
    let rows = (s_n as u64)
        .checked_mul(a_n as u64)
        .filter(|&r| r < npz.limits().max_decoded_bytes)
        .ok_or_else(|| {
            bad(format!(
                "n_states * n_actions = {s_n} * {a_n} is beyond the decoded-size limit"
            ))
        })?;
    let (s_n, a_n) = (s_n as usize, a_n as usize);
    let ip = npz.int_header(TRANSITION[0])?;
    npz.check_shape(
        TRANSITION[0],
        &ip,
        &[rows + 1],
        "S*A + 1 row pointers of the (S*A, S) CSR matrix with rows s*A + a",
    )?;
    let ix = npz.int_header(TRANSITION[1])?;
    let td = npz.float_header(TRANSITION[2])?;
    if ix.shape.len() != 1 || td.shape != ix.shape {
        return Err(bad(format!(
            "transition_indices {} and transition_data {} must be 1-D of the same length",
            ix.shape_string(),
            td.shape_string()
        )));
    }
    let nnz = ix.shape[0];
    let layout = if npz.has("features") {
        let f = npz.float_header("features")?;
        if f.shape.len() != 2 {
            return Err(bad(format!(
                "`features` must be 2-D (rows, K), got shape {}",
                f.shape_string()
            )));
        }
        FeatureLayout::Dense {
            rows: f.shape[0] as usize,
            k: f.shape[1] as usize,
        }
    } else if npz.has(CSR_FEATURES[0]) {
        let k = npz.scalar("n_features").map_err(|e| {
            bad(format!(
                "CSR features need the integer scalar `n_features` (scipy's .shape[1]): {e}"
            ))
        })?;
        if k < 0 {
            return Err(bad(format!("n_features = {k} is negative")));
        }
        let fip = npz.int_header(CSR_FEATURES[0])?;
        let fix = npz.int_header(CSR_FEATURES[1])?;
        let fd = npz.float_header(CSR_FEATURES[2])?;
        if fip.shape.len() != 1 || fip.shape[0] == 0 {
            return Err(bad(format!(
                "`features_indptr` must be 1-D of rows + 1 pointers, got shape {}",
                fip.shape_string()
            )));
        }
        if fix.shape.len() != 1 || fd.shape != fix.shape {
            return Err(bad(format!(
                "features_indices {} and features_data {} must be 1-D of the same length",
                fix.shape_string(),
                fd.shape_string()
            )));
        }
        FeatureLayout::Csr {
            rows: (fip.shape[0] - 1) as usize,
            k: usize::try_from(k).map_err(|_| bad(format!("n_features = {k} is too large")))?,
            nnz: fix.shape[0],
        }
    } else {
        return Err(bad(format!("missing features: give `features` (dense, (S, K) or (S*A, K)) or `features_indptr`/`features_indices`/`features_data` with `n_features` (CSR); the archive has: {}", npz.names().join(", "))));
    };
    let (feature_rows, feature_names): (usize, &[&str]) = match layout {
        FeatureLayout::Dense { rows, .. } => (rows, &["features"]),
        FeatureLayout::Csr { rows, .. } => (rows, &CSR_FEATURES),
    };
    let support = support_of(path, feature_rows, s_n, a_n)?;
    let all: Vec<&str> = TRANSITION.iter().chain(feature_names).copied().collect();
    npz.check_total(&all)?;

    // Then the values, each pointer array before the arrays it points into.
    let indptr = npz.indices_of::<usize>(TRANSITION[0], u64::MAX)?;
    check_csr_end(path, &indptr.data, TRANSITION, nnz)?;
    let indices = npz.indices_of::<u32>(TRANSITION[1], u64::from(u32::MAX))?;
    let data = npz.f64s_of(TRANSITION[2])?;
    let transition = Transition::from_csr(s_n, a_n, indptr.data, indices.data, data.data)
        .map_err(|e| bad(e.to_string()))?;

    let features = match layout {
        FeatureLayout::Dense { rows, k } => {
            let f = npz.f64s_of("features")?;
            Features::dense(support, rows, k, f.data).map_err(|e| bad(e.to_string()))?
        }
        FeatureLayout::Csr { k, nnz, .. } => {
            let ip = npz.indices_of::<usize>(CSR_FEATURES[0], u64::MAX)?;
            check_csr_end(path, &ip.data, CSR_FEATURES, nnz)?;
            let ix = npz.indices_of::<u32>(CSR_FEATURES[1], u64::from(u32::MAX))?;
            let fd = npz.f64s_of(CSR_FEATURES[2])?;
            Features::sparse(support, k, ip.data, ix.data, fd.data)
                .map_err(|e| bad(e.to_string()))?
        }
    };
    Mdp::new(transition, features).map_err(|e| bad(e.to_string()))
}

/// A CSR pointer array must end at the length of the arrays it points
/// into: checked before those are decoded.
fn check_csr_end(path: &Path, indptr: &[usize], names: [&str; 3], nnz: u64) -> Result<()> {
    let last = indptr.last().copied().unwrap_or(0) as u64;
    if last != nnz {
        return Err(InputError::new(
            path,
            format!(
                "`{}` ends at {last} but `{}` and `{}` hold {nnz} entries",
                names[0], names[1], names[2]
            ),
        ));
    }
    Ok(())
}

fn support_of(path: &Path, rows: usize, s_n: usize, a_n: usize) -> Result<Support> {
    if rows == s_n {
        Ok(Support::State)
    } else if rows == s_n * a_n {
        Ok(Support::StateAction)
    } else {
        Err(InputError::new(path, format!("features have {rows} rows; expected S = {s_n} (per state) or S*A = {} (per state-action, rows s*A + a)", s_n * a_n)))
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
            let dense = phi.dense_values().expect("a dense map").to_vec();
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
/// [`InputError`] for another shape or type, non-finite or wrong length.
pub fn read_weights(path: &Path, features: &Features, limits: &Limits) -> Result<Vec<f64>> {
    let w = if is_json(path) {
        let text = read_text(path, limits)?;
        serde_json::from_str::<TryVec<f64>>(&text)
            .map_err(|e| InputError::new(path, format!("expected a JSON list of numbers: {e}")))?
            .0
    } else {
        let npy = Npy::open(path, limits)?;
        let k = features.n_features() as u64;
        if npy.header().shape != [k] {
            return Err(InputError::new(
                path,
                format!(
                    "weights must have shape (K,) = ({k},), got {}",
                    npy.header().shape_string()
                ),
            ));
        }
        npy.f64s()?.data
    };
    features
        .check_weights("weights", &w)
        .map_err(|e| InputError::new(path, e.to_string()))?;
    Ok(w)
}

/// Reads a start distribution: `.npy` float64 of shape `(S,)` or a JSON
/// list of start states (each weighing `1 / len`).
///
/// # Errors
/// [`InputError`] naming the problem.
pub fn read_start(path: &Path, n_states: usize, limits: &Limits) -> Result<StartDistribution> {
    let r = if is_json(path) {
        let text = read_text(path, limits)?;
        let states = serde_json::from_str::<TryVec<u64>>(&text)
            .map_err(|e| {
                InputError::new(path, format!("expected a JSON list of state indices: {e}"))
            })?
            .0;
        // An index past `u32::MAX` is out of range for any model; saturating
        // keeps it out of range, so `from_states` names it.
        let states = try_map(&states, |&s| s.min(u64::from(u32::MAX)) as u32)
            .ok_or_else(|| no_room(path, states.len(), "start states"))?;
        StartDistribution::from_states(&states, n_states)
    } else {
        let npy = Npy::open(path, limits)?;
        if npy.header().shape != [n_states as u64] {
            return Err(InputError::new(
                path,
                format!(
                    "a start distribution has shape (S,) = ({n_states},), got {}",
                    npy.header().shape_string()
                ),
            ));
        }
        StartDistribution::new(npy.f64s()?.data, n_states)
    };
    r.map_err(|e| InputError::new(path, e.to_string()))
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonTrajectory {
    states: TryVec<i64>,
    actions: TryVec<i64>,
}

fn no_room(path: &Path, n: usize, what: &str) -> InputError {
    InputError::new(path, format!("cannot allocate {n} {what}"))
}

/// Reads demonstrations: JSON Lines of `{"states": [...], "actions": [...]}`
/// or `.npz` with int arrays `states` and `actions` of shape `(N, h)`.
///
/// # Errors
/// [`InputError`] naming the line or trajectory and what is wrong.
pub fn read_demos(
    path: &Path,
    n_states: usize,
    n_actions: usize,
    limits: &Limits,
) -> Result<Dataset> {
    let check = |v: &[i64], what: &str, line: usize| -> Result<Vec<u32>> {
        match v.iter().position(|&x| x < 0 || x > u32::MAX as i64) {
            Some(i) => Err(InputError::new(
                path,
                format!(
                    "trajectory {line}: {what}[{i}] = {} is not a valid index",
                    v[i]
                ),
            )),
            None => try_map(v, |&x| x as u32).ok_or_else(|| no_room(path, v.len(), what)),
        }
    };
    let mut trajs = Vec::new();
    if path.extension().is_some_and(|e| e == "npz") {
        let mut npz = Npz::open(path, limits)?;
        let sh = npz.int_header("states")?;
        let ah = npz.int_header("actions")?;
        if sh.shape.len() != 2 || sh.shape != ah.shape {
            return Err(InputError::new(
                path,
                format!(
                    "`states` {} and `actions` {} must both have shape (N, h)",
                    sh.shape_string(),
                    ah.shape_string()
                ),
            ));
        }
        let h = sh.shape[1] as usize;
        if h == 0 {
            return Err(InputError::new(
                path,
                format!(
                    "`states` has shape {}: trajectories of no steps",
                    sh.shape_string()
                ),
            ));
        }
        npz.check_total(&["states", "actions"])?;
        // A bad index is named by its (trajectory, step) position.
        let s = npz.indices_of::<u32>("states", u64::from(u32::MAX))?;
        let a = npz.indices_of::<u32>("actions", u64::from(u32::MAX))?;
        trajs.try_reserve_exact(s.shape[0]).map_err(|_| {
            InputError::new(path, format!("cannot allocate {} trajectories", s.shape[0]))
        })?;
        for (st, ac) in s.data.chunks_exact(h).zip(a.data.chunks_exact(h)) {
            let copy = |v: &[u32], what| try_map(v, |&x| x).ok_or_else(|| no_room(path, h, what));
            trajs.push(Trajectory::new(copy(st, "states")?, copy(ac, "actions")?));
        }
    } else {
        let text = read_text(path, limits)?;
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let t: JsonTrajectory = serde_json::from_str(line).map_err(|e| {
                InputError::new(
                    path,
                    format!(
                        "line {}: expected {{\"states\": [...], \"actions\": [...]}}: {e}",
                        i + 1
                    ),
                )
            })?;
            let n = trajs.len();
            let traj = Trajectory::new(
                check(&t.states.0, "states", n)?,
                check(&t.actions.0, "actions", n)?,
            );
            trajs
                .try_reserve(1)
                .map_err(|_| no_room(path, n + 1, "trajectories"))?;
            trajs.push(traj);
        }
    }
    Dataset::new(trajs, n_states, n_actions).map_err(|e| InputError::new(path, e.to_string()))
}
