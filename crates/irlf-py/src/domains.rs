//! The built-in domains from Python: `read_bundle`, `builtin` and the
//! social-navigation domain (`_irlf.SocialNav`).

use irlf_experiment::domain::{InstanceRequest, Silent};
use mdp_core::{AnyTransition, Dataset, Mdp};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods, PyReadonlyArray1};
use rand_chacha::rand_core::SeedableRng;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{indices, slice};
use crate::errors::{irl_error, model_error, ConfigError, ModelError};
use crate::model::{GroundTruthArrays, PyModel, RunArrays};
use crate::policy::PyPolicy;

/// A model with its ground-truth `w^D` and `w^F`.
pub(crate) type Domain<'py> = (
    PyModel,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// A model from an `.npz` bundle, read by the same loader as the `irlf`
/// command (`mdp-io`: headers first, each array decoded within its
/// declared size and the decoded-size limit, `max_decoded_bytes` or the
/// `IRLF_MAX_DECODED_BYTES` variable, 4 GiB by default).
#[pyfunction]
#[pyo3(signature = (path, max_decoded_bytes=None))]
pub(crate) fn read_bundle(
    py: Python<'_>,
    path: std::path::PathBuf,
    max_decoded_bytes: Option<u64>,
) -> PyResult<PyModel> {
    let limits = match max_decoded_bytes {
        Some(0) => {
            return Err(ConfigError::new_err(
                "max_decoded_bytes = 0: expected a positive number of bytes",
            ))
        }
        Some(b) => mdp_io::Limits {
            max_decoded_bytes: b,
        },
        None => mdp_io::Limits::from_env().map_err(|e| ConfigError::new_err(e.to_string()))?,
    };
    let mdp = py
        .detach(|| mdp_io::bundle::read_bundle(&path, &limits))
        .map_err(model_error)?;
    Ok(PyModel::from_mdp(mdp))
}

/// A domain of the registry (`irlf_domains::names`) as `(model, w_d, w_f)`, its
/// `scenario` or its first: `"grid"` (`contrasting`, `overlapping`,
/// `complementary`) or `"factory"` (the Python layer takes
/// `"socialnav"` through `socialnav`, whose ground truth Ctrl-C
/// interrupts).
#[pyfunction]
#[pyo3(signature = (name, scenario=None))]
pub(crate) fn builtin<'py>(
    py: Python<'py>,
    name: &str,
    scenario: Option<&str>,
) -> PyResult<Domain<'py>> {
    let domain = irlf_domains::find(name).map_err(|e| ConfigError::new_err(e.to_string()))?;
    let request = InstanceRequest {
        scenario: scenario.map(str::to_string),
        ..InstanceRequest::new()
    };
    let instance = py
        .detach(|| domain.instance(&request, &Silent))
        .map_err(|e| {
            if irlf_domains::is_usage_error(&e) {
                ConfigError::new_err(e.to_string())
            } else {
                ModelError::new_err(e.to_string())
            }
        })?;
    let features = instance.features;
    let model = match instance.transition {
        AnyTransition::Csr(t) => PyModel::from_mdp(Mdp::new(t, features).map_err(model_error)?),
        AnyTransition::Factored(t) => PyModel::factored(t, features),
        other => {
            return Err(ModelError::new_err(format!(
                "the {name} domain builds a {} transition, which a Python model cannot hold",
                other.kind()
            )))
        }
    };
    Ok((
        model,
        instance.w_d.into_pyarray(py),
        instance.w_f.into_pyarray(py),
    ))
}

/// The social-navigation domain of section 4.3 on its synthetic stand-in:
/// the factored model built from the generated runs, the runs of D and F
/// as `(N, T)` state and action arrays, and the ground truth `w^D*`, `w^F*`
/// (MCE IRL on D and on F, as `cargo xtask reproduce` learns it).
#[pyclass(frozen, module = "irlf._irlf", name = "SocialNav")]
pub struct PySocialNav {
    pub(crate) settings: irlf_domains::socialnav::Settings,
    pub(crate) d: Dataset,
    pub(crate) f: Dataset,
    /// What each run of D and of F demonstrates (`RunKind::key`).
    pub(crate) kinds: [Vec<&'static str>; 2],
    pub(crate) model: Py<PyModel>,
}

pub(crate) fn socialnav_error(e: irlf_domains::socialnav::Error) -> PyErr {
    match e {
        irlf_domains::socialnav::Error::Setting { .. } => ConfigError::new_err(e.to_string()),
        irlf_domains::socialnav::Error::Learn(e) => irl_error(e),
        e => ModelError::new_err(e.to_string()),
    }
}

/// `(states, actions)` of a dataset as `(N, T)` int64 arrays (every run of
/// the domain has the horizon's `T` decisions).
pub(crate) fn runs_arrays<'py>(
    py: Python<'py>,
    data: &Dataset,
    horizon: usize,
) -> PyResult<RunArrays<'py>> {
    let n = data.len();
    let mut states = Vec::with_capacity(n * horizon);
    let mut actions = Vec::with_capacity(n * horizon);
    for t in data.trajectories() {
        if t.len() != horizon {
            return Err(ModelError::new_err(format!(
                "a run has {} decisions, not the horizon's {horizon}",
                t.len()
            )));
        }
        states.extend(t.states.iter().map(|&x| i64::from(x)));
        actions.extend(t.actions.iter().map(|&x| i64::from(x)));
    }
    Ok((
        states.into_pyarray(py).reshape([n, horizon])?,
        actions.into_pyarray(py).reshape([n, horizon])?,
    ))
}

#[pymethods]
impl PySocialNav {
    /// The model (factored transition, 1,401 state-action features).
    #[getter]
    pub(crate) fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// Decisions per run and the planners' horizon.
    #[getter]
    pub(crate) fn horizon(&self) -> usize {
        self.settings.data.horizon
    }

    /// Cells per side of the robot's and the person's grids.
    #[getter]
    pub(crate) fn grid(&self) -> usize {
        self.settings.grid.n
    }

    /// The robot cell `rx * n + ry` that holds the target; states are
    /// numbered `s = r * n_P + p` with `n_P = n^2 * 16` person states, so
    /// the target's states are `target_cell * n_P` up to the next cell's.
    #[getter]
    pub(crate) fn target_cell(&self) -> usize {
        self.settings.grid.target_cell()
    }

    /// The robot cells of the target region `R_T` (centres within 0.5 m of
    /// the target), increasing: "at the target" everywhere in the domain.
    #[getter]
    pub(crate) fn target_region(&self) -> Vec<usize> {
        self.settings.grid.target_region()
    }

    /// Planner calls at most of each ground-truth fit.
    #[getter]
    pub(crate) fn ground_truth_planner_calls(&self) -> usize {
        self.settings.ground_truth_planner_calls
    }

    /// Person states `n_P = n^2 * 16` (cell and one of 16 modes).
    #[getter]
    pub(crate) fn n_person_states(&self) -> usize {
        self.settings.grid.n_person()
    }

    /// The seed of the generated runs and of the protocol's draws (the
    /// presets take one seed for both).
    #[getter]
    pub(crate) fn seed(&self) -> u64 {
        self.settings.seed
    }

    /// The protocol learners' fixed step, or `None` when the reproduction
    /// chooses it from the data.
    #[getter]
    pub(crate) fn learning_rate(&self) -> Option<f64> {
        self.settings.learning_rate
    }

    /// The ground-truth fits' tolerance on the max-norm feature mismatch.
    #[getter]
    pub(crate) fn ground_truth_tolerance(&self) -> f64 {
        self.settings.ground_truth_tolerance
    }

    /// The ground-truth fits' L2 penalty.
    #[getter]
    pub(crate) fn ground_truth_l2(&self) -> f64 {
        self.settings.ground_truth_l2
    }

    /// Iterates at most of each ground-truth fit (MCE IRL with L-BFGS).
    #[getter]
    pub(crate) fn ground_truth_iterations(&self) -> usize {
        self.settings.ground_truth_iterations
    }

    /// The successful runs D as `(states, actions)`, each `(N, T)`.
    pub(crate) fn runs_d<'py>(&self, py: Python<'py>) -> PyResult<RunArrays<'py>> {
        runs_arrays(py, &self.d, self.settings.data.horizon)
    }

    /// The failed runs F as `(states, actions)`, each `(N, T)`.
    pub(crate) fn runs_f<'py>(&self, py: Python<'py>) -> PyResult<RunArrays<'py>> {
        runs_arrays(py, &self.f, self.settings.data.horizon)
    }

    /// What each run of D (`"d"`) or F (`"f"`) demonstrates: `expert`,
    /// `run_into`, `follow` or `block`, in the order of `runs_d` / `runs_f`.
    pub(crate) fn run_kinds(&self, which: &str) -> PyResult<Vec<&'static str>> {
        match which {
            "d" => Ok(self.kinds[0].clone()),
            "f" => Ok(self.kinds[1].clone()),
            other => Err(ConfigError::new_err(format!(
                "which must be 'd' or 'f', not {other:?}"
            ))),
        }
    }

    /// `n` start states drawn from the simulator's start distribution
    /// (a ChaCha8 stream from `seed`), as the protocol draws its starts:
    /// `draw_starts(100, nav.seed)` are the reproduction's test starts.
    pub(crate) fn draw_starts<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        seed: u64,
    ) -> Bound<'py, PyArray1<i64>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        irlf_domains::socialnav::draw_start_states(&self.settings.grid, n, &mut rng)
            .into_iter()
            .map(i64::from)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    /// What `policy` does from each of `starts`: `per_start` seeded
    /// rollouts in the model (the GIL released). A dict of per-start arrays
    /// (`reach`, `contact`, `walker_path`, `reach_without_contact`: rates
    /// over the rollouts; `min_distance_m`: the mean closest robot-person
    /// distance) and `summary`, their means under the keys of the
    /// reproduction's `summary.json`.
    #[pyo3(signature = (policy, starts, per_start=20, seed=0))]
    pub(crate) fn behaviour<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        starts: PyReadonlyArray1<'py, i64>,
        per_start: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = self.model.get();
        let (s_n, a_n) = (model.n_states(), model.n_actions());
        let pi = &policy.policy;
        if pi.n_states() != s_n || pi.n_actions() != a_n {
            return Err(ModelError::new_err(format!(
                "the policy has {} states and {} actions; the model {s_n} and {a_n}",
                pi.n_states(),
                pi.n_actions()
            )));
        }
        if per_start == 0 {
            return Err(ConfigError::new_err("per_start must be at least 1"));
        }
        let starts = indices::<u32>(slice(&starts, "starts")?, "starts", s_n as i64 - 1)?;
        if starts.is_empty() {
            return Err(ModelError::new_err("starts is empty"));
        }
        let Some(transition) = model.dynamics.as_factored() else {
            return Err(ModelError::new_err(
                "the social-navigation model is not factored",
            ));
        };
        let grid = &self.settings.grid;
        let stats = py.detach(|| {
            irlf_domains::socialnav::behaviour(grid, transition, pi, &starts, per_start, seed)
        });
        let out = PyDict::new(py);
        let summary = PyDict::new(py);
        for (k, v) in stats.summary() {
            summary.set_item(k, v)?;
        }
        out.set_item("reach", stats.reach.into_pyarray(py))?;
        out.set_item("contact", stats.contact.into_pyarray(py))?;
        out.set_item("walker_path", stats.path.into_pyarray(py))?;
        out.set_item(
            "reach_without_contact",
            stats.reach_without_contact.into_pyarray(py),
        )?;
        out.set_item("min_distance_m", stats.min_distance.into_pyarray(py))?;
        out.set_item("summary", summary)?;
        Ok(out)
    }

    /// `(w_d, w_f, info)`: the ground truth, learned (the GIL released;
    /// Ctrl-C interrupts it between iterations and caches nothing) or read
    /// from `cache_dir` when a run with the same configuration left it
    /// there (the reproduction keeps it in `results/socialnav/cache`).
    /// `info` holds `mismatch_d`, `mismatch_f` (max-norm feature mismatch
    /// of each fit), `converged` (both fits reached the tolerance on the
    /// penalised gradient), `planner_calls_d`, `planner_calls_f`, `stop_d`,
    /// `stop_f`, `key` and `cached`.
    #[pyo3(signature = (cache_dir=None))]
    pub(crate) fn ground_truth<'py>(
        &self,
        py: Python<'py>,
        cache_dir: Option<std::path::PathBuf>,
    ) -> PyResult<GroundTruthArrays<'py>> {
        let model = self.model.get();
        let Some(transition) = model.dynamics.as_factored() else {
            return Err(ModelError::new_err(
                "the social-navigation model is not factored",
            ));
        };
        let input = irlf_domains::socialnav::GroundTruthInput {
            settings: &self.settings,
            transition,
            features: &model.features,
            d: &self.d,
            f: &self.f,
        };
        let mut signal: Option<PyErr> = None;
        let result = py.detach(|| {
            let mut interrupt = || {
                Python::attach(|py| match py.check_signals() {
                    Ok(()) => false,
                    Err(e) => {
                        signal = Some(e);
                        true
                    }
                })
            };
            irlf_domains::socialnav::ground_truth_of(
                &input,
                cache_dir.as_deref(),
                &irlf_experiment::domain::Silent,
                &mut interrupt,
            )
        });
        if let Some(e) = signal {
            return Err(e);
        }
        let (gt, cached) = result.map_err(socialnav_error)?;
        let info = PyDict::new(py);
        info.set_item("mismatch_d", gt.mismatch_d())?;
        info.set_item("mismatch_f", gt.mismatch_f())?;
        info.set_item("converged", gt.converged())?;
        info.set_item("planner_calls_d", gt.fit_d.planner_calls)?;
        info.set_item("planner_calls_f", gt.fit_f.planner_calls)?;
        info.set_item("stop_d", gt.fit_d.stop.clone())?;
        info.set_item("stop_f", gt.fit_f.stop.clone())?;
        info.set_item("key", gt.key)?;
        info.set_item("cached", cached)?;
        Ok((gt.w_d.into_pyarray(py), gt.w_f.into_pyarray(py), info))
    }
}

/// Generates the social-navigation domain's runs and builds its model
/// (the GIL released): preset `"full"` (15 x 15 cells, 810,000 states) or
/// `"quick"` (9 x 9, 104,976), optionally on another grid, with another
/// budget of ground-truth iterates or another ground-truth tolerance.
#[pyfunction]
#[pyo3(signature = (preset="full", seed=2016, grid=None, ground_truth_iterations=None, ground_truth_tolerance=None))]
pub(crate) fn socialnav(
    py: Python<'_>,
    preset: &str,
    seed: u64,
    grid: Option<usize>,
    ground_truth_iterations: Option<usize>,
    ground_truth_tolerance: Option<f64>,
) -> PyResult<PySocialNav> {
    let mut settings = match preset {
        "full" => irlf_domains::socialnav::Settings::full(seed),
        "quick" => irlf_domains::socialnav::Settings::quick(seed),
        other => {
            return Err(ConfigError::new_err(format!(
                "preset must be 'full' or 'quick', not {other:?}"
            )))
        }
    };
    if let Some(n) = grid {
        settings.grid.n = n;
    }
    if let Some(k) = ground_truth_iterations {
        settings.ground_truth_iterations = k;
    }
    if let Some(t) = ground_truth_tolerance {
        settings.ground_truth_tolerance = t;
    }
    let (built, d, f) = py
        .detach(|| {
            let built = irlf_domains::socialnav::build(&settings)?;
            let d = built.dataset(&built.d)?;
            let f = built.dataset(&built.f)?;
            Ok::<_, irlf_domains::socialnav::Error>((built, d, f))
        })
        .map_err(socialnav_error)?;
    let kinds = [&built.d, &built.f].map(|runs| runs.iter().map(|r| r.kind.key()).collect());
    let irlf_domains::socialnav::Built {
        settings,
        transition,
        features,
        ..
    } = built;
    let model = Py::new(py, PyModel::factored(transition, features))?;
    Ok(PySocialNav {
        settings,
        d,
        f,
        kinds,
        model,
    })
}
