//! Every setting of the experiment with its two presets, and the built
//! domain: the generated runs, the counted model and the features.

use irlf_experiment::domain::Preset;
use mdp_core::{Dataset, FactoredTransition, Features, Trajectory};
use serde::Serialize;
use soft_planner::PlanSpec;

use crate::features;
use crate::generate::{generate, DataSpec, Run};
use crate::grid::Grid;
use crate::model::{count, transition, Counts};
use crate::sim::N_ACTIONS;
use crate::Error;

/// Every setting of the experiment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// The discretisation.
    pub grid: Grid,
    /// The generated demonstrations.
    pub data: DataSpec,
    /// Iterates at most of each ground-truth fit (MCE IRL with L-BFGS on D
    /// and on F).
    pub ground_truth_iterations: usize,
    /// Planner calls at most of each ground-truth fit (line-search trials
    /// included); a fit that spends them is reported as not converged.
    pub ground_truth_planner_calls: usize,
    /// A ground-truth fit has converged when its max-norm feature mismatch
    /// (expected feature counts per episode) is at most this.
    pub ground_truth_tolerance: f64,
    /// L2 penalty of the ground-truth fits (0: none).
    pub ground_truth_l2: f64,
    /// The learners' fixed step on `w`; `None` chooses it from the data
    /// ([`crate::choose_step`]).
    pub learning_rate: Option<f64>,
    /// The steps the rule chooses from.
    pub step_candidates: Vec<f64>,
    /// Iterations at each of which the chosen step must lower the dual.
    pub step_iterations: usize,
    /// Independent runs.
    pub runs: usize,
    /// Learner iterations per run.
    pub iterations: usize,
    /// Training starts of D per run (one sampled rollout each).
    pub n_train_d: usize,
    /// Training starts of F per run.
    pub n_train_f: usize,
    /// Test starts, drawn once.
    pub n_test: usize,
    /// Rollouts per test start for the behavioural metrics.
    pub rollouts_per_start: usize,
    /// Master seed of the protocol (test starts, runs, rollouts).
    pub seed: u64,
}

/// L2 penalty of the ground-truth fits. Without one the MCE dual of D (and
/// of F) is unbounded below: the generated runs come from a simulator whose
/// robot knows where it is within a cell and whose successive moves are
/// correlated, so no policy of the counted model reproduces D's feature
/// counts (L-BFGS proves `g(w) < 0` at iterate 11 on the quick grid and 16
/// on the full one, along "stop in R_T" up and "closer than 0.8 m to the
/// person" down). The
/// penalty makes the fit well posed; at its optimum `mu_pi - mu~ = -l2 w`,
/// so the residual mismatch is `l2 |w|` and is reported. 0.01 keeps it near
/// the quick grid's infeasibility (0.24 at |w| up to 30; 0.1 leaves 0.43).
pub const GROUND_TRUTH_L2: f64 = 0.01;

impl Settings {
    /// The specification's protocol: the 15 x 15 grid (810,000 states), h = 30,
    /// 47 + 59 generated runs, the ground truth to a max-norm mismatch of
    /// 0.05 (at most 300 iterates and 400 planner calls per fit, with the
    /// L2 penalty [`GROUND_TRUTH_L2`]),
    /// the learners' step from the data (the largest of 0.005, 0.01, 0.02,
    /// 0.04, 0.08 that lowers the dual at each of 30 iterations), 100 test
    /// starts, 6 runs x 30 iterations with 47 D and 59 F starts.
    pub fn full(seed: u64) -> Self {
        Settings {
            grid: Grid::FULL,
            data: DataSpec::paper(seed),
            ground_truth_iterations: 300,
            ground_truth_planner_calls: 400,
            ground_truth_tolerance: 0.05,
            ground_truth_l2: GROUND_TRUTH_L2,
            learning_rate: None,
            step_candidates: vec![0.005, 0.01, 0.02, 0.04, 0.08],
            step_iterations: 30,
            runs: 6,
            iterations: 30,
            n_train_d: 47,
            n_train_f: 59,
            n_test: 100,
            rollouts_per_start: 20,
            seed,
        }
    }

    /// The quick preset: a 9 x 9 grid of 5/9 m cells (104,976 states; the
    /// target stays a cell centre on odd multiples of 3 cells per side),
    /// the same data sizes, horizon, features and ground-truth tolerance,
    /// 4 runs x 15 iterations.
    pub fn quick(seed: u64) -> Self {
        Settings {
            grid: Grid { n: 9 },
            runs: 4,
            iterations: 15,
            ..Settings::full(seed)
        }
    }

    /// The preset's settings.
    pub fn preset(preset: Preset, seed: u64) -> Self {
        match preset {
            Preset::Quick => Settings::quick(seed),
            Preset::Full => Settings::full(seed),
        }
    }

    fn check(&self) -> Result<(), Error> {
        let bad = |name, value: String, expected| {
            Err(Error::Setting {
                name,
                value,
                expected,
            })
        };
        if self.grid.n == 0 || self.grid.n > 64 {
            return bad("grid.n", self.grid.n.to_string(), "1 to 64 cells per side");
        }
        if self.data.horizon < 2 {
            return bad(
                "horizon",
                self.data.horizon.to_string(),
                "at least 2 decisions",
            );
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if let Some(lr) = self.learning_rate.filter(|&x| !positive(x)) {
            return bad("learning_rate", lr.to_string(), "finite and positive");
        }
        if self.step_candidates.is_empty() || !self.step_candidates.iter().all(|&x| positive(x)) {
            return bad(
                "step_candidates",
                format!("{:?}", self.step_candidates),
                "at least one, each finite and positive",
            );
        }
        if !(self.ground_truth_tolerance.is_finite() && self.ground_truth_tolerance >= 0.0) {
            return bad(
                "ground_truth_tolerance",
                self.ground_truth_tolerance.to_string(),
                "finite and at least 0",
            );
        }
        if !(self.ground_truth_l2.is_finite() && self.ground_truth_l2 >= 0.0) {
            return bad(
                "ground_truth_l2",
                self.ground_truth_l2.to_string(),
                "finite and at least 0",
            );
        }
        for (name, v) in [
            ("ground_truth_iterations", self.ground_truth_iterations),
            (
                "ground_truth_planner_calls",
                self.ground_truth_planner_calls,
            ),
            ("step_iterations", self.step_iterations),
            ("runs", self.runs),
            ("iterations", self.iterations),
            ("n_train_d", self.n_train_d),
            ("n_train_f", self.n_train_f),
            ("n_test", self.n_test),
            ("rollouts_per_start", self.rollouts_per_start),
        ] {
            if v == 0 {
                return bad(name, "0".into(), "at least 1");
            }
        }
        Ok(())
    }

    /// The planner of experts and learners: time-indexed, undiscounted, `h`.
    pub fn plan(&self) -> PlanSpec {
        PlanSpec::time_indexed(self.data.horizon)
    }
}

/// The generated data, the counted model and the features.
#[derive(Debug)]
pub struct Built {
    /// The settings it was built with.
    pub settings: Settings,
    /// The successful runs D.
    pub d: Vec<Run>,
    /// The failed runs F.
    pub f: Vec<Run>,
    /// The counted factor distributions.
    pub counts: Counts,
    /// The factored transition.
    pub transition: FactoredTransition,
    /// The 1,401 features.
    pub features: Features,
}

impl Built {
    /// The runs as a dataset of `h` (state, action) pairs each.
    ///
    /// # Errors
    /// A run that does not fit the model (not expected).
    pub fn dataset(&self, runs: &[Run]) -> Result<Dataset, Error> {
        let g = &self.settings.grid;
        let trajs = runs
            .iter()
            .map(|r| {
                Trajectory::new(
                    r.worlds[..r.actions.len()]
                        .iter()
                        .map(|w| g.state(w) as u32)
                        .collect(),
                    r.actions.iter().map(|&a| a as u32).collect(),
                )
            })
            .collect();
        Ok(Dataset::new(trajs, g.n_states(), N_ACTIONS)?)
    }

    /// The demonstrated steps of D and of F (cells and mode before and
    /// after, action) that have probability zero in the counted model: 0
    /// and 0 when the model supports its data.
    ///
    /// # Errors
    /// A run that does not fit the model (not expected).
    pub fn zero_probability_steps(&self) -> Result<[usize; 2], Error> {
        Ok([
            crate::model::zero_probability_steps(&self.transition, &self.dataset(&self.d)?),
            crate::model::zero_probability_steps(&self.transition, &self.dataset(&self.f)?),
        ])
    }
}

/// Generates D and F, counts the transition and builds the features.
///
/// # Errors
/// An invalid setting, a generator that fails, or a model error.
pub fn build(settings: &Settings) -> Result<Built, Error> {
    settings.check()?;
    let d = generate(&settings.data, &settings.grid, false)?;
    let f = generate(&settings.data, &settings.grid, true)?;
    let counts = count(&settings.grid, &d)?;
    let transition = transition(&settings.grid, &counts)?;
    let features = features::build(&settings.grid)?;
    Ok(Built {
        settings: settings.clone(),
        d,
        f,
        counts,
        transition,
        features,
    })
}
