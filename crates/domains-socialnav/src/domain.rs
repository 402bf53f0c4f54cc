//! The protocol of section 4.3 as a [`Domain`]: settings and presets, the
//! built model, the cached ground truth, behavioural metrics, claims and
//! figures.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use experiment::claims::judge;
use experiment::domain::{
    Domain, DomainError, Figure, PathData, PathPanel, Preset, Progress, Reproduction, Request,
};
use experiment::{
    behaviour_seed, claims_section, finals_table, run_scenario_with, settings_line, value_panels,
    Behaviour, Hooks, Model, Protocol, Scenario, ScenarioResult, StartRole, Summary, LEARNERS,
};
use irl_maxent::InitialWeights;
use mdp_core::{Dataset, Dynamics, FactoredTransition, Features, Par, Trajectory};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use soft_planner::{PlanSpec, Policy, SoftPlanner};

use crate::behaviour::{behaviour_in, draw_start_states, CellStats, Validation};
use crate::claims::claims;
use crate::features::{self, person_at};
use crate::generate::{generate, DataSpec, Run, RunKind};
use crate::grid::Grid;
use crate::ground_truth::{choose_step, ground_truth, GroundTruth, GroundTruthFit, StepChoice};
use crate::model::{count, transition, Counts};
use crate::reach::Reachable;
use crate::sim::{N_ACTIONS, TARGET};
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
    /// 0.05 (at most 300 iterates and 400 planner calls per fit, no L2),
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

/// Robot and person positions (cell centres) of one sampled trajectory.
type Paths = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Seeded rollouts of `policy` from `starts` (one each), as robot and
/// person positions (cell centres) per step.
fn sample_paths<D: Dynamics + ?Sized>(
    grid: &Grid,
    dynamics: &D,
    to_grid: &dyn Fn(usize) -> usize,
    policy: &Policy,
    starts: &[u32],
    seed: u64,
) -> Result<Vec<Paths>, Error> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let data = experiment::sample_dataset(dynamics, policy, starts, 1, &mut rng)?;
    let n_p = grid.n_person();
    Ok(data
        .trajectories()
        .iter()
        .map(|t| {
            let states: Vec<u32> = t
                .states
                .iter()
                .map(|&s| to_grid(s as usize) as u32)
                .collect();
            (
                states
                    .iter()
                    .map(|&s| grid.robot_centre(s as usize / n_p))
                    .collect(),
                states
                    .iter()
                    .map(|&s| person_at(grid, s as usize % n_p).pos)
                    .collect(),
            )
        })
        .collect())
}

/// The domain of section 4.3 (see the crate docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct SocialNav;

fn arena_panel(title: String, paths: Vec<PathData>) -> PathPanel {
    PathPanel {
        title,
        x_range: [0.0, crate::sim::ARENA],
        y_range: [0.0, crate::sim::ARENA],
        paths,
        markers: vec![("target".to_string(), TARGET)],
    }
}

/// One run's robot (dots, darker later) and person (a thin line) in the
/// hue of `series`.
fn run_paths(robot: Vec<[f64; 2]>, person: Vec<[f64; 2]>, series: usize) -> [PathData; 2] {
    [
        PathData {
            points: person,
            series,
            fade_dots: false,
        },
        PathData {
            points: robot,
            series,
            fade_dots: true,
        },
    ]
}

/// Figure 6: three generated runs per kind, each in its own hue.
fn fig6(built: &Built) -> Figure {
    let pick = |runs: &[Run], f: &dyn Fn(&Run) -> bool| -> Vec<PathData> {
        runs.iter()
            .filter(|r| f(r))
            .take(3)
            .enumerate()
            .flat_map(|(i, r)| {
                run_paths(
                    r.worlds.iter().map(|w| w.robot).collect(),
                    r.worlds.iter().map(|w| w.person.pos).collect(),
                    i,
                )
            })
            .collect()
    };
    let walking = |r: &Run| r.worlds[0].person.walking;
    let panels = vec![
        arena_panel("D: past a walker".into(), pick(&built.d, &walking)),
        arena_panel("D: past a stander".into(), pick(&built.d, &|r| !walking(r))),
        arena_panel(
            "F: run into the person".into(),
            pick(&built.f, &|r| r.kind == RunKind::RunInto),
        ),
        arena_panel(
            "F: follow a walker".into(),
            pick(&built.f, &|r| r.kind == RunKind::Follow),
        ),
        arena_panel(
            "F: stand next to / block".into(),
            pick(&built.f, &|r| r.kind == RunKind::Block),
        ),
    ];
    Figure::Paths {
        panels,
        cols: 3,
        legend: vec![
            "run 1 (robot: dots, darker later; person: line)".into(),
            "run 2".into(),
            "run 3".into(),
        ],
    }
}

/// Figure 7's starts: the first two test starts with a walker and the first
/// two with a stander (fewer if the test starts lack them).
fn fig7_starts(grid: &Grid, test: &[u32]) -> Vec<u32> {
    let walking = |s: &u32| (*s as usize % grid.n_person()) % crate::grid::MODES < 8;
    let mut v: Vec<u32> = test
        .iter()
        .filter(|s| walking(s))
        .take(2)
        .copied()
        .collect();
    v.extend(test.iter().filter(|s| !walking(s)).take(2));
    v
}

/// A Figure 7 panel: one sampled rollout per start, one hue per start.
fn fig7_panel(name: &str, paths: Vec<Paths>) -> PathPanel {
    arena_panel(
        format!("{name}'s policy (robot: dots, darker later)"),
        paths
            .into_iter()
            .enumerate()
            .flat_map(|(i, (robot, person))| run_paths(robot, person, i))
            .collect(),
    )
}

/// Statistics of a generated set: acceptance, continuous path length and
/// closest distance from the simulator, and `cells`, its cell-based rates
/// ([`CellStats`], the same measure as every policy's; the validation's).
fn data_stats(runs: &[Run], cells: &CellStats) -> serde_json::Value {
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
fn behaviour_table(result: &ScenarioResult) -> String {
    let keys = [
        "reach_rate",
        "reach_without_contact_rate",
        "contact_rate",
        "walker_path_rate",
        "mean_min_distance_m",
    ];
    let mut t = String::from("\nBehaviour from the test starts (seeded rollouts in the MDP, distances between cell centres; learners: mean ± s.e.m. over runs of the final policy):\n\n| policy | reach target | reach without contact | contact | walker's path | mean min distance (m) |\n|---|---|---|---|---|---|\n");
    for (name, b) in &result.reference_behaviour {
        t.push_str(&format!("| {} |", name.replace('_', " ")));
        for k in keys {
            t.push_str(&format!(" {:.3} |", b[k]));
        }
        t.push('\n');
    }
    for l in LEARNERS {
        let runs = &result.learners[l].behaviour;
        if runs.is_empty() {
            continue;
        }
        t.push_str(&format!("| {l} |"));
        for k in keys {
            let s = experiment::Stat::of(&runs.iter().map(|b| b[k]).collect::<Vec<_>>());
            t.push_str(&format!(" {:.3} ± {:.3} |", s.mean, s.sem));
        }
        t.push('\n');
    }
    t
}

impl SocialNav {
    fn protocol(s: &Settings, learning_rate: f64) -> Protocol {
        Protocol {
            runs: s.runs,
            iterations: s.iterations,
            n_train_d: s.n_train_d,
            n_train_f: s.n_train_f,
            n_test: s.n_test,
            seed: s.seed,
            learning_rate,
            initial_weights: InitialWeights::Zeros,
            lambda_fixed: Protocol::AUTHORS_LAMBDA_FIXED,
            lambda_annealed: Protocol::AUTHORS_LAMBDA_ANNEALED,
            plan: s.plan(),
            expert_plan: s.plan(),
            sampled_trajectories: Some(1),
            expert_beta: 1.0,
        }
    }

    /// Runs the whole protocol with `settings`, caching the ground truth
    /// under `dir/cache`.
    ///
    /// # Errors
    /// Any step's error.
    pub fn run(
        &self,
        settings: &Settings,
        dir: &Path,
        progress: &dyn Progress,
    ) -> Result<Reproduction, Error> {
        let t0 = Instant::now();
        let mut phases: Vec<(&str, f64)> = Vec::new();
        let mut lap = {
            let mut last = Instant::now();
            move |name: &'static str, phases: &mut Vec<(&'static str, f64)>| {
                phases.push((name, last.elapsed().as_secs_f64()));
                last = Instant::now();
            }
        };
        progress.phase("generate D and F, count the model, build the features", 1);
        let built = build(settings)?;
        progress.tick();
        progress.finish();
        lap("build", &mut phases);
        let zero = built.zero_probability_steps()?;
        if zero != [0, 0] {
            return Err(Error::Model(format!(
                "{} of D's and {} of F's demonstrated steps have probability zero in the counted model",
                zero[0], zero[1]
            )));
        }
        let cache = dir.join("cache");
        let (learning_rate, step, step_cached) = match settings.learning_rate {
            Some(lr) => (lr, None, false),
            None => {
                let (c, cached) = choose_step(&built, Some(&cache), progress)?;
                (c.step, Some(c), cached)
            }
        };
        lap("step", &mut phases);
        let (gt, cached) = ground_truth(&built, Some(&cache), progress)?;
        lap("ground_truth", &mut phases);

        let grid = settings.grid;
        // Validation, Figure 7 and the runs plan on the states the starts
        // and the data can reach (`crate::reach`); states go in and out in
        // the grid's numbering.
        let reach = Reachable::new(
            &grid,
            &built.transition,
            &built.features,
            &[&built.dataset(&built.d)?, &built.dataset(&built.f)?],
        )?;
        let restriction = reach.restriction();
        let to_grid = |s: usize| restriction.to_full(s);
        let to_reach = |states: &[u32], what: &str| restriction.map_states(states, what);
        // Every start the sampler can draw is kept (`start_person_states`);
        // a state that were not would be out of range and reported by the
        // protocol.
        let sampler = move |_: StartRole, n: usize, rng: &mut ChaCha8Rng| -> Vec<u32> {
            draw_start_states(&grid, n, rng)
                .into_iter()
                .map(|s| {
                    restriction
                        .to_restricted(s as usize)
                        .map_or(u32::MAX, |r| r as u32)
                })
                .collect()
        };
        let dynamics = reach.transition();
        let per_start = settings.rollouts_per_start;
        let protocol = SocialNav::protocol(settings, learning_rate);
        // The protocol draws the test starts first from this stream.
        let test_grid = draw_start_states(
            &grid,
            protocol.n_test,
            &mut ChaCha8Rng::seed_from_u64(protocol.seed),
        );
        let test = to_reach(&test_grid, "test start")?;

        // Validation before learning, and Figure 7 with its claim: each
        // ground-truth policy planned once, rolled out from its data's
        // starts and from the test starts (with the seeds of the reference
        // behaviour the runs measure, so the claim's differences are those
        // rates').
        progress.phase("validation of the ground truth, figure 7", 2);
        let planner = SoftPlanner::new(protocol.expert_plan, Par::Rayon);
        let firsts = |runs: &[Run]| -> Result<Vec<u32>, Error> {
            let full: Vec<u32> = runs
                .iter()
                .map(|r| grid.state(&r.worlds[0]) as u32)
                .collect();
            Ok(to_reach(&full, "first state of a run")?)
        };
        let mut fig7 = Vec::new();
        let mut per_test_start = Vec::new();
        let mut policy_stats = Vec::new();
        let fig7_starts = to_reach(&fig7_starts(&grid, &test_grid), "Figure 7 start")?;
        for (i, (name, w, runs)) in [("w_D*", &gt.w_d, &built.d), ("w_F*", &gt.w_f, &built.f)]
            .into_iter()
            .enumerate()
        {
            let pi = planner.plan(dynamics, &reach.features().reward(w))?;
            policy_stats.push(
                behaviour_in(
                    &grid,
                    dynamics,
                    &to_grid,
                    &pi,
                    &firsts(runs)?,
                    per_start,
                    protocol.seed ^ 0x5641_4c49_4441_5445 ^ i as u64,
                )
                .cell_stats(),
            );
            per_test_start.push(behaviour_in(
                &grid,
                dynamics,
                &to_grid,
                &pi,
                &test,
                per_start,
                behaviour_seed(protocol.seed, 0, LEARNERS.len() + i),
            ));
            let paths = sample_paths(
                &grid,
                dynamics,
                &to_grid,
                &pi,
                &fig7_starts,
                protocol.seed ^ 7,
            )?;
            fig7.push(fig7_panel(name, paths));
            progress.tick();
        }
        progress.finish();
        let validation = Validation::new(
            CellStats::of_runs(&grid, &built.d),
            policy_stats[0].clone(),
            CellStats::of_runs(&grid, &built.f),
            policy_stats[1].clone(),
        );
        lap("validation_and_figure_7", &mut phases);

        let probe = |pi: &Policy, seed: u64| -> Behaviour {
            behaviour_in(&grid, dynamics, &to_grid, pi, &test, per_start, seed).summary()
        };
        let hooks = Hooks {
            starts: Some(&sampler),
            behaviour: Some(&probe),
        };
        let scenario = Scenario {
            name: "socialnav".to_string(),
            w_d: gt.w_d.clone(),
            w_f: gt.w_f.clone(),
        };
        progress.phase("runs (IRL, IRLF, annealed IRLF)", protocol.runs as u64);
        let mut result = run_scenario_with(
            Model::new(dynamics, reach.features())?,
            &scenario,
            &protocol,
            hooks,
            &|| progress.tick(),
        )?;
        let back = |states: &mut Vec<u32>| {
            for s in states.iter_mut() {
                *s = to_grid(*s as usize) as u32;
            }
        };
        back(&mut result.config.test_states);
        for run in &mut result.config.runs {
            back(&mut run.train_states_d);
            back(&mut run.train_states_f);
        }
        progress.finish();
        lap("runs", &mut phases);

        let mut claims = claims(&result)?;
        let diffs: Vec<f64> = per_test_start[0]
            .reach_without_contact
            .iter()
            .zip(&per_test_start[1].reach_without_contact)
            .map(|(a, b)| a - b)
            .collect();
        claims.push(judge(
            "4.3, Fig. 7",
            "w^D*'s policy reaches the target without contact more often than w^F*'s",
            "socialnav",
            "rate of reaching the target region R_T without contact, paired over test starts"
                .to_string(),
            diffs,
            None,
        ));

        let elapsed = t0.elapsed().as_secs_f64();
        let t = &built.transition;
        let [n_r, n_p] = t.factor_states();
        let model: BTreeMap<String, serde_json::Value> = [
            ("n_states", serde_json::json!(t.n_states())),
            ("n_actions", serde_json::json!(t.n_actions())),
            ("n_features", serde_json::json!(built.features.n_features())),
            ("factor_states", serde_json::json!([n_r, n_p])),
            ("factor_nnz", serde_json::json!(t.factor_nnz())),
            ("nnz_equivalent", serde_json::json!(t.nnz_equivalent())),
            ("bytes", serde_json::json!(t.memory_bytes())),
            (
                "csr_equivalent_bytes",
                serde_json::json!(t.csr_equivalent_bytes()),
            ),
            (
                "feature_bytes",
                serde_json::json!(built.features.memory_bytes()),
            ),
            ("grid_cells_per_side", serde_json::json!(grid.n)),
            (
                "reachable",
                serde_json::json!({
                    "n_states": reach.transition().n_states(),
                    "person_states": restriction.kept_passive().len(),
                }),
            ),
            (
                "zero_probability_steps",
                serde_json::json!({"d": zero[0], "f": zero[1]}),
            ),
            (
                "target_region_cells",
                serde_json::json!(grid.target_region().len()),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let mut notes = BTreeMap::new();
        notes.insert(
            "mode".to_string(),
            if grid == Grid::FULL { "full" } else { "quick" }.to_string(),
        );
        notes.insert(
            "stand_in".to_string(),
            "synthetic: 810,000 states at full size where the paper had 837,808 from private recordings".to_string(),
        );
        notes.insert(
            "behaviour".to_string(),
            format!(
                "{} seeded rollouts per test start in the MDP",
                settings.rollouts_per_start
            ),
        );
        let mut extra = BTreeMap::new();
        extra.insert(
            "claims".to_string(),
            serde_json::to_value(&claims).map_err(io_json)?,
        );
        extra.insert("elapsed_s".to_string(), serde_json::json!(elapsed));
        // The process's maximum resident set at the end of the run (null
        // where the platform does not report it).
        extra.insert(
            "peak_rss_bytes".to_string(),
            serde_json::json!(experiment::peak_rss_bytes()),
        );
        extra.insert(
            "phases_s".to_string(),
            serde_json::json!(phases
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect::<BTreeMap<_, _>>()),
        );
        // The runs phase per learner iteration (plan, one forward pass of
        // the training, failure and test starts, the values), to set beside
        // the bench's iteration.
        let learner_iterations = protocol.runs * LEARNERS.len() * protocol.iterations;
        let runs_s = phases
            .iter()
            .find(|(k, _)| *k == "runs")
            .map_or(f64::NAN, |(_, v)| *v);
        extra.insert(
            "learner_iteration_s".to_string(),
            serde_json::json!(runs_s / learner_iterations.max(1) as f64),
        );
        extra.insert(
            "data".to_string(),
            serde_json::json!({
                "d": data_stats(&built.d, &validation.d),
                "f": data_stats(&built.f, &validation.f),
            }),
        );
        extra.insert(
            "transition_counts".to_string(),
            serde_json::to_value(&built.counts).map_err(io_json)?,
        );
        extra.insert(
            "ground_truth".to_string(),
            serde_json::json!({
                "optimizer": gt.fit_d.optimizer,
                "tolerance": gt.tolerance,
                "l2": settings.ground_truth_l2,
                "converged": gt.converged(),
                "planner_calls": {"d": gt.fit_d.planner_calls, "f": gt.fit_f.planner_calls},
                "final_mismatch_d": gt.mismatch_d(),
                "final_mismatch_f": gt.mismatch_f(),
                "worst_feature_d": gt.fit_d.worst_feature,
                "worst_feature_f": gt.fit_f.worst_feature,
                "fit_d": gt.fit_d,
                "fit_f": gt.fit_f,
                "from_cache": cached,
                "key": gt.key,
            }),
        );
        extra.insert(
            "validation".to_string(),
            serde_json::to_value(&validation).map_err(io_json)?,
        );
        extra.insert(
            "step".to_string(),
            serde_json::json!({
                "learning_rate": learning_rate,
                "from": if step.is_some() { "data" } else { "settings" },
                "choice": step,
                "from_cache": step_cached,
            }),
        );
        let recorded = Settings {
            learning_rate: Some(learning_rate),
            ..settings.clone()
        };
        extra.insert(
            "settings".to_string(),
            serde_json::to_value(&recorded).map_err(io_json)?,
        );
        let summary = Summary {
            domain: "socialnav".to_string(),
            model,
            scenarios: [("socialnav".to_string(), result.clone())]
                .into_iter()
                .collect(),
            notes,
            extra,
        };

        let mut report = claims_section(
            &format!(
                "Social navigation (section 4.3, Figures 6-8): synthetic stand-in, {} states ({} x {} cells), {} runs x {} iterations",
                t.n_states(), grid.n, grid.n, protocol.runs, protocol.iterations
            ),
            &claims,
        );
        report.push_str(&format!(
            "\nWith {} runs the smallest one-sided p-value of a paired sign-flip test is 1/{}; `--runs N` makes more.\n",
            protocol.runs,
            1u64 << protocol.runs.min(63)
        ));
        report.push_str(&format!(
            "\nThe model is a synthetic stand-in (the paper's recordings are private): {} states = {} robot cells x {} person states, {} actions, {} features; factored transition with {} + {} non-zeros ({} as CSR), counted from D; every demonstrated step of D and F has non-zero probability in it. The target region R_T is {} cell(s).\n",
            t.n_states(), n_r, n_p, t.n_actions(), built.features.n_features(),
            t.factor_nnz()[0], t.factor_nnz()[1], t.nnz_equivalent(),
            grid.target_region().len(),
        ));
        report.push_str(&format!(
            "The ground truth, the validation and the learners plan on the {} states ({} of the {} person states) that the starts and the data can reach: the same values and policies at those states as on the full model, at {:.0} % of its size.\n",
            reach.transition().n_states(),
            restriction.kept_passive().len(),
            n_p,
            100.0 * reach.transition().n_states() as f64 / t.n_states() as f64,
        ));
        report.push_str(&ground_truth_line(&gt, cached));
        report.push_str(&step_line(learning_rate, step.as_ref()));
        report.push_str(&validation.markdown());
        report.push('\n');
        report.push_str(&settings_line(&protocol));
        report.push_str(&behaviour_table(&result));
        report.push_str(&finals_table(&summary.scenarios));
        report.push_str(&format!(
            "\nTime: {:.0} s in all ({}).\n\nFiles: `summary.json`, `curves.csv`, `fig6.png` (generated runs), `fig7.png` (trajectories of the ground-truth policies), `fig8.png` (value curves) in this domain's folder.\n",
            elapsed,
            phases
                .iter()
                .map(|(k, v)| format!("{k} {v:.0} s, {:.0} %", 100.0 * v / elapsed))
                .collect::<Vec<_>>()
                .join("; ")
        ));
        let figures = vec![
            ("fig6.png".to_string(), fig6(&built)),
            (
                "fig7.png".to_string(),
                Figure::Paths {
                    panels: fig7,
                    cols: 1,
                    legend: (1..=4).map(|i| format!("start {i}")).collect(),
                },
            ),
            (
                "fig8.png".to_string(),
                Figure::Curves {
                    panels: fig8_panels(&result),
                    rows: 1,
                    cols: 2,
                },
            ),
        ];
        Ok(Reproduction {
            summary,
            report,
            figures,
            folder: None,
        })
    }
}

/// Figure 8: `V_D,test` and `V_F,test` of the learners, mean and standard
/// error over runs with each run as a thin line, the y-axis spanning the
/// learners' bands and the success policy's level (the failure policy's,
/// far off on both, is written as an annotation when outside).
fn fig8_panels(result: &ScenarioResult) -> Vec<experiment::domain::CurvePanel> {
    let mut panels = value_panels("Social navigation", result);
    for (i, panel) in panels.iter_mut().enumerate() {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (curve, key) in panel.curves.iter_mut().zip(LEARNERS) {
            curve.runs = result.learners[key]
                .curves
                .iter()
                .map(|c| c.iter().map(|x| if i == 0 { x.0 } else { x.1 }).collect())
                .collect();
            for (m, e) in curve.mean.iter().zip(&curve.sem) {
                lo = lo.min(m - e);
                hi = hi.max(m + e);
            }
        }
        if let Some((_, v)) = panel.references.iter().find(|(l, _)| l == "success policy") {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        if lo.is_finite() && hi.is_finite() {
            let pad = ((hi - lo) * 0.06).max(1e-6);
            panel.y_range = Some([lo - pad, hi + pad]);
        }
    }
    panels
}

/// The report's sentence on the ground truth: how each fit ended.
fn ground_truth_line(gt: &GroundTruth, cached: bool) -> String {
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
fn step_line(learning_rate: f64, step: Option<&StepChoice>) -> String {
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

fn io_json(e: serde_json::Error) -> Error {
    Error::Model(format!("serialising the summary: {e}"))
}

impl Domain for SocialNav {
    fn name(&self) -> &'static str {
        "socialnav"
    }

    fn about(&self) -> &'static str {
        "section 4.3, Figures 6-8: synthetic social navigation, 810,000 states (quick: 104,976), factored"
    }

    fn reproduce(
        &self,
        request: &Request,
        progress: &dyn Progress,
    ) -> Result<Vec<Reproduction>, DomainError> {
        if let Some(k) = request.options.keys().next() {
            return Err(Box::new(Error::UnknownOption(k.clone())));
        }
        let mut s = Settings::preset(request.preset, request.seed);
        if let Some(r) = request.runs {
            s.runs = r;
        }
        if let Some(i) = request.iterations {
            s.iterations = i;
        }
        Ok(vec![self.run(&s, &request.dir, progress)?])
    }
}
