//! The protocol of section 4.3 as a [`Domain`]: settings and presets, the
//! built model, the cached ground truth, behavioural metrics, claims and
//! figures.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use experiment::claims::{
    evaluate, judge, ClaimResult, ClaimSpec, Direction, Learner, Metric, Opponent, Statistic,
};
use experiment::domain::{
    Domain, DomainError, Figure, PathData, PathPanel, Preset, Progress, Reproduction, Request,
};
use experiment::{
    behaviour_seed, claims_section, finals_table, run_scenario_with, settings_line, value_panels,
    Behaviour, Hooks, Model, Protocol, Scenario, ScenarioResult, StartRole, Summary, LEARNERS,
};
use irl_maxent::{
    Demonstrations, InitialWeights, IterationView, LearnConfig, MaxEntIrl, Observer, StopReason,
};
use mdp_core::{Dataset, Dynamics, FactoredTransition, Features, Par, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

use crate::features::{self, person_at};
use crate::generate::{generate, DataSpec, Run, RunKind};
use crate::grid::Grid;
use crate::model::{count, transition, Counts};
use crate::sim::{dist, draw_start, CONTACT, N_ACTIONS, TARGET};
use crate::Error;

/// Every setting of the experiment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Settings {
    /// The discretisation.
    pub grid: Grid,
    /// The generated demonstrations.
    pub data: DataSpec,
    /// MCE IRL iterations of the ground truth (on D and on F).
    pub ground_truth_iterations: usize,
    /// Step size of every `w` update (ground truth and learners).
    pub learning_rate: f64,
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

impl Settings {
    /// The spec's protocol: the 15 x 15 grid (810,000 states), h = 30,
    /// 47 + 59 generated runs, 300 ground-truth iterations, 100 test
    /// starts, 6 runs x 30 iterations with 47 D and 59 F starts.
    pub fn full(seed: u64) -> Self {
        Settings {
            grid: Grid::FULL,
            data: DataSpec::paper(seed),
            ground_truth_iterations: 300,
            learning_rate: DEFAULT_LEARNING_RATE,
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
    /// the same data, horizon and features, 60 ground-truth iterations,
    /// 4 runs x 15 iterations (about 100 s on 2 cores).
    pub fn quick(seed: u64) -> Self {
        Settings {
            grid: Grid { n: 9 },
            ground_truth_iterations: 60,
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
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad(
                "learning_rate",
                self.learning_rate.to_string(),
                "finite and positive",
            );
        }
        for (name, v) in [
            ("ground_truth_iterations", self.ground_truth_iterations),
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

/// The step size on `w`: the authors' step for the simulated domains (the
/// paper gives none for section 4.3). Of 0.02, 0.08 and 0.2 on the quick
/// grid it reached the lowest ground-truth mismatch on D after 100
/// iterations, with a lower dual than 0.02 on both D and F.
pub const DEFAULT_LEARNING_RATE: f64 = Protocol::AUTHORS_LEARNING_RATE;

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
}

/// Generates D and F, counts the transition and builds the features.
///
/// # Errors
/// An invalid setting, a generator that fails, or a model error.
pub fn build(settings: &Settings) -> Result<Built, Error> {
    settings.check()?;
    let d = generate(&settings.data, false)?;
    let f = generate(&settings.data, true)?;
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

/// The ground truth: MCE IRL on D and on F.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// The configuration key it was learned under.
    pub key: String,
    /// `w^D*`.
    pub w_d: Vec<f64>,
    /// `w^F*`.
    pub w_f: Vec<f64>,
    /// Final max-norm feature mismatch of the fit on D.
    pub mismatch_d: f64,
    /// Final max-norm feature mismatch of the fit on F.
    pub mismatch_f: f64,
    /// Iterations of each fit.
    pub iterations: usize,
}

/// Version of the ground-truth computation (part of the cache key).
const GROUND_TRUTH_VERSION: u32 = 1;

/// FNV-1a, 64 bits: a stable hash for the cache key.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn ground_truth_key(s: &Settings) -> String {
    let basis = serde_json::json!({
        "version": GROUND_TRUTH_VERSION,
        "grid": s.grid,
        "data": s.data,
        "iterations": s.ground_truth_iterations,
        "learning_rate": s.learning_rate,
    });
    format!("{:016x}", fnv1a(basis.to_string().as_bytes()))
}

/// Learns `w^D*` and `w^F*` by MCE IRL on D and on F (from their start
/// distributions, `w = 0`, the settings' iterations and step), or reads
/// them from `cache_dir/ground-truth-<key>.json` when a previous run with the
/// same configuration left them there. Returns whether the cache was used.
///
/// # Errors
/// Learner errors; an unreadable or malformed cache file.
pub fn ground_truth(
    built: &Built,
    cache_dir: Option<&Path>,
    progress: &dyn Progress,
) -> Result<(GroundTruth, bool), Error> {
    let (d, f) = (built.dataset(&built.d)?, built.dataset(&built.f)?);
    let input = GroundTruthInput {
        settings: &built.settings,
        transition: &built.transition,
        features: &built.features,
        d: &d,
        f: &f,
    };
    ground_truth_of(&input, cache_dir, progress, &mut || false)
}

/// What the ground truth is learned from: the settings [`build`] was given,
/// the model and features it built, and D and F as datasets
/// ([`Built::dataset`]).
#[derive(Clone, Copy, Debug)]
pub struct GroundTruthInput<'a> {
    /// The settings (they key the cache).
    pub settings: &'a Settings,
    /// The factored transition built from them.
    pub transition: &'a FactoredTransition,
    /// The features built from them.
    pub features: &'a Features,
    /// The successful runs D.
    pub d: &'a Dataset,
    /// The failed runs F.
    pub f: &'a Dataset,
}

/// [`ground_truth`] from its parts, for a caller that holds the model and
/// the datasets apart from a [`Built`] (the Python package). `interrupt`
/// is asked after every iteration of both fits; `true` ends the computation
/// with [`Error::Interrupted`], and nothing is cached.
///
/// # Errors
/// As [`ground_truth`]; [`Error::Model`] for parts whose sizes do not fit
/// the settings' grid.
pub fn ground_truth_of(
    input: &GroundTruthInput<'_>,
    cache_dir: Option<&Path>,
    progress: &dyn Progress,
    interrupt: &mut dyn FnMut() -> bool,
) -> Result<(GroundTruth, bool), Error> {
    let s = input.settings;
    let s_n = s.grid.n_states();
    let n = input.transition.n_states();
    if n != s_n {
        return Err(Error::Model(format!(
            "the transition has {n} states; the settings' grid has {s_n}"
        )));
    }
    input.features.check_model(s_n, N_ACTIONS)?;
    let key = ground_truth_key(s);
    let path = cache_dir.map(|d| d.join(format!("ground-truth-{key}.json")));
    if let Some(p) = path.as_ref().filter(|p| p.exists()) {
        let cache_err = |source| Error::Cache {
            path: p.clone(),
            source,
        };
        let text = std::fs::read_to_string(p).map_err(cache_err)?;
        let gt: GroundTruth = serde_json::from_str(&text)
            .map_err(|e| cache_err(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
        input.features.check_weights("cached w_d", &gt.w_d)?;
        input.features.check_weights("cached w_f", &gt.w_f)?;
        if gt.key == key {
            return Ok((gt, true));
        }
    }
    let config = LearnConfig {
        learning_rate: s.learning_rate,
        optimizer: irl_maxent::Optimizer::Fixed,
        dual_tolerance: 0.0,
        max_planner_calls: None,
        max_iterations: s.ground_truth_iterations,
        tolerance: 0.0,
        initial_weights: InitialWeights::Zeros,
        plan: s.plan(),
        par: Par::Rayon,
        forward_chunks: feature_expect_chunks(),
        l2: 0.0,
        // The ground truth is the weights after a fixed number of steps.
        returned: irl_maxent::Returned::Last,
        on_failure: irl_maxent::OnFailure::Continue,
    };
    let mut fit = |data: &Dataset, name: &str| -> Result<(Vec<f64>, f64), Error> {
        // Unchecked: the model is counted from the generated runs with each
        // row capped at its most frequent successors, so some recorded
        // steps have probability zero in it.
        let demos = Demonstrations::from_dataset_unchecked(
            data.clone(),
            input.features,
            s_n,
            N_ACTIONS,
            1.0,
        )?;
        progress.phase(name, s.ground_truth_iterations as u64);
        let mut observer = Ticks {
            progress,
            interrupt: &mut *interrupt,
        };
        let out = MaxEntIrl::new(config.clone()).fit_with(
            input.transition,
            input.features,
            &demos,
            &[],
            &mut observer,
        )?;
        progress.finish();
        if out.stop == StopReason::Interrupted {
            return Err(Error::Interrupted);
        }
        let mismatch = out
            .history
            .last()
            .map(|r| r.feature_mismatch)
            .unwrap_or(f64::NAN);
        Ok((out.weights, mismatch))
    };
    let (w_d, mismatch_d) = fit(input.d, "ground truth w_D* (MCE IRL on D)")?;
    let (w_f, mismatch_f) = fit(input.f, "ground truth w_F* (MCE IRL on F)")?;
    let gt = GroundTruth {
        key,
        w_d,
        w_f,
        mismatch_d,
        mismatch_f,
        iterations: s.ground_truth_iterations,
    };
    if let Some(p) = path {
        let io = |source| Error::Cache {
            path: p.clone(),
            source,
        };
        if let Some(dir) = p.parent() {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let text = serde_json::to_string(&gt)
            .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
        mdp_core::write_atomic(&p, text.as_bytes()).map_err(io)?;
    }
    Ok((gt, false))
}

/// The ground truth's observer: a progress tick per iteration, and the
/// caller's interrupt.
struct Ticks<'a> {
    progress: &'a dyn Progress,
    interrupt: &'a mut dyn FnMut() -> bool,
}

impl Observer for Ticks<'_> {
    fn observe(&mut self, _: &IterationView<'_>) {
        self.progress.tick();
    }

    fn interrupted(&mut self) -> bool {
        (self.interrupt)()
    }
}

fn feature_expect_chunks() -> usize {
    // The forward pass's default scatter chunks (results depend on them,
    // not on the thread count).
    LearnConfig::new(1).forward_chunks
}

/// What seeded rollouts of a policy in the MDP did, per test start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RolloutStats {
    /// Per start: fraction of rollouts whose robot reached the target cell.
    pub reach: Vec<f64>,
    /// Per start: fraction with contact (cell centres closer than 0.5 m).
    pub contact: Vec<f64>,
    /// Per start: fraction that entered a walker's path.
    pub path: Vec<f64>,
    /// Per start: fraction that reached the target without contact.
    pub reach_without_contact: Vec<f64>,
    /// Per start: mean over rollouts of the minimum robot-person distance.
    pub min_distance: Vec<f64>,
}

impl RolloutStats {
    /// The means over starts, keyed as in `summary.json`.
    pub fn summary(&self) -> Behaviour {
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        [
            ("reach_rate", mean(&self.reach)),
            ("contact_rate", mean(&self.contact)),
            ("walker_path_rate", mean(&self.path)),
            (
                "reach_without_contact_rate",
                mean(&self.reach_without_contact),
            ),
            ("mean_min_distance_m", mean(&self.min_distance)),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }
}

/// `n` states drawn from the simulator's start distribution
/// ([`draw_start`](crate::sim::draw_start), discretised) from `rng`: the
/// protocol's test and training starts. The reproduction's test starts are
/// the first `n_test` drawn from `ChaCha8Rng::seed_from_u64(settings.seed)`.
pub fn draw_start_states(grid: &Grid, n: usize, rng: &mut ChaCha8Rng) -> Vec<u32> {
    (0..n)
        .map(|_| grid.state(&draw_start(rng, None)) as u32)
        .collect()
}

/// Behaviour of `policy` from each of `starts`: `per_start` seeded
/// rollouts in the MDP (the transition's own sampler), distances measured
/// between cell centres, the target reached when the robot's cell holds it.
/// Rollouts, not the occupancy: "ever reached" and "ever in contact" are
/// first-passage events, which the occupancy does not give.
pub fn behaviour<D: Dynamics + ?Sized>(
    grid: &Grid,
    dynamics: &D,
    policy: &Policy,
    starts: &[u32],
    per_start: usize,
    seed: u64,
) -> RolloutStats {
    let a_n = dynamics.n_actions();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let target = grid.target_cell();
    let n_p = grid.n_person();
    let mut out = RolloutStats {
        reach: Vec::with_capacity(starts.len()),
        contact: Vec::with_capacity(starts.len()),
        path: Vec::with_capacity(starts.len()),
        reach_without_contact: Vec::with_capacity(starts.len()),
        min_distance: Vec::with_capacity(starts.len()),
    };
    for &s0 in starts {
        let (mut reach, mut contact, mut path, mut rwc, mut dmin) = (0, 0, 0, 0, 0.0);
        for _ in 0..per_start {
            let mut s = s0 as usize;
            let (mut reached, mut touched, mut crossed, mut closest) =
                (false, false, false, f64::INFINITY);
            for t in 0..=policy.horizon() {
                let (r, p) = (s / n_p, s % n_p);
                let person = person_at(grid, p);
                let rc = grid.robot_centre(r);
                let d = dist(rc, person.pos);
                closest = closest.min(d);
                touched |= d < CONTACT;
                crossed |= person.in_path(rc);
                reached |= r == target;
                if t == policy.horizon() {
                    break;
                }
                let row = &policy.at(t)[s * a_n..(s + 1) * a_n];
                let u: f64 = rng.random();
                let mut acc = 0.0;
                let mut a = a_n - 1;
                for (i, &q) in row.iter().enumerate() {
                    acc += q;
                    if u < acc {
                        a = i;
                        break;
                    }
                }
                s = dynamics.sample_next(s, a, &mut rng);
            }
            reach += usize::from(reached);
            contact += usize::from(touched);
            path += usize::from(crossed);
            rwc += usize::from(reached && !touched);
            dmin += closest;
        }
        let n = per_start as f64;
        out.reach.push(reach as f64 / n);
        out.contact.push(contact as f64 / n);
        out.path.push(path as f64 / n);
        out.reach_without_contact.push(rwc as f64 / n);
        out.min_distance.push(dmin / n);
    }
    out
}

/// Robot and person positions (cell centres) of one sampled trajectory.
type Paths = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Seeded rollouts of `policy` from `starts` (one each), as robot and
/// person positions (cell centres) per step.
fn sample_paths<D: Dynamics + ?Sized>(
    grid: &Grid,
    dynamics: &D,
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
            let states = &t.states;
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

/// Figure 6: a sample of the generated runs, robot and person paths.
fn fig6(built: &Built) -> Figure {
    let pick = |runs: &[Run], f: &dyn Fn(&Run) -> bool| -> Vec<PathData> {
        runs.iter()
            .filter(|r| f(r))
            .take(3)
            .flat_map(|r| {
                [
                    PathData {
                        points: r.worlds.iter().map(|w| w.robot).collect(),
                        series: 0,
                        fade_dots: false,
                    },
                    PathData {
                        points: r.worlds.iter().map(|w| w.person.pos).collect(),
                        series: 1,
                        fade_dots: false,
                    },
                ]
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
        legend: vec!["robot".into(), "person".into()],
    }
}

/// Statistics of a generated set.
fn data_stats(runs: &[Run]) -> serde_json::Value {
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
        "min_distance_m": stat(&mins),
        "contact_runs": runs.iter().filter(|r| r.contact()).count(),
        "walker_path_runs": runs.iter().filter(|r| r.entered_path).count(),
        "reached_target_runs": runs.iter().filter(|r| r.reached_at.is_some()).count(),
    })
}

/// The claims of section 4.3, judged on the paired runs.
fn claims(r: &ScenarioResult) -> Result<Vec<ClaimResult>, Error> {
    use Learner::{Irl, Irlf, IrlfAnnealed};
    let gap =
        (r.reference["success_policy"].v_f_test - r.reference["failure_policy"].v_f_test).abs();
    let spec = |source: &str, statement: &str, metric, statistic, a, b, direction| ClaimSpec {
        source: source.into(),
        statement: statement.into(),
        scenario: "socialnav".into(),
        metric,
        statistic,
        a,
        b: Opponent::Learner(b),
        direction,
    };
    // "Similar": within a tenth of the distance between the two reference
    // policies' V_F,test, the spread the metric can show (as for the
    // gridworld).
    let similar = Direction::Similar { margin: 0.1 * gap };
    let specs = [
        spec(
            "4.3, Fig. 8a",
            "IRLF substantially outperforms IRL with respect to w^D*",
            Metric::VD,
            Statistic::Final,
            Irlf,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8a",
            "annealed IRLF substantially outperforms IRL with respect to w^D*",
            Metric::VD,
            Statistic::Final,
            IrlfAnnealed,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8b",
            "IRLF and IRL perform similarly with respect to w^F*",
            Metric::VF,
            Statistic::Final,
            Irlf,
            Irl,
            similar,
        ),
        spec(
            "4.3, Fig. 8b",
            "annealed IRLF and IRL perform similarly with respect to w^F*",
            Metric::VF,
            Statistic::Final,
            IrlfAnnealed,
            Irl,
            similar,
        ),
        spec(
            "4.3, Fig. 8a",
            "IRLF without incremental updates clearly oscillates (more than IRL)",
            Metric::VD,
            Statistic::ExcessVariation,
            Irlf,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8a",
            "IRLF with incremental updates is stable (oscillates less than without)",
            Metric::VD,
            Statistic::ExcessVariation,
            IrlfAnnealed,
            Irlf,
            Direction::Less,
        ),
    ];
    specs
        .iter()
        .map(|s| evaluate(s, r).map_err(Error::from))
        .collect()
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
    fn protocol(s: &Settings) -> Protocol {
        Protocol {
            runs: s.runs,
            iterations: s.iterations,
            n_train_d: s.n_train_d,
            n_train_f: s.n_train_f,
            n_test: s.n_test,
            seed: s.seed,
            learning_rate: s.learning_rate,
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
        let (gt, cached) = ground_truth(&built, Some(&dir.join("cache")), progress)?;
        lap("ground_truth", &mut phases);

        let grid = settings.grid;
        let sampler =
            move |_: StartRole, n: usize, rng: &mut ChaCha8Rng| draw_start_states(&grid, n, rng);
        let dynamics = &built.transition;
        let per_start = settings.rollouts_per_start;
        let test_states: std::sync::OnceLock<Vec<u32>> = std::sync::OnceLock::new();
        let protocol = SocialNav::protocol(settings);
        {
            let mut rng = ChaCha8Rng::seed_from_u64(protocol.seed);
            // The protocol draws the test starts first from this stream.
            let _ = test_states.set(sampler(StartRole::Test, protocol.n_test, &mut rng));
        }
        let probe = |pi: &Policy, seed: u64| -> Behaviour {
            behaviour(
                &grid,
                dynamics,
                pi,
                &test_states.get().expect("set above")[..],
                per_start,
                seed,
            )
            .summary()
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
        let result = run_scenario_with(
            Model::new(dynamics, &built.features)?,
            &scenario,
            &protocol,
            hooks,
            &|| progress.tick(),
        )?;
        progress.finish();
        lap("runs", &mut phases);

        // Figure 7 and its claim: the two ground-truth policies again, from
        // the same test starts with the same rollout seeds as the reference
        // behaviour above.
        progress.phase("figure 7: rollouts of the ground-truth policies", 2);
        let planner = SoftPlanner::new(protocol.expert_plan, Par::Rayon);
        let test = &result.config.test_states;
        let mut fig7 = Vec::new();
        let mut per_start = Vec::new();
        for (i, (name, w)) in [("w_D*", &gt.w_d), ("w_F*", &gt.w_f)]
            .into_iter()
            .enumerate()
        {
            let pi = planner.plan(dynamics, &built.features.reward(w))?;
            let stats = behaviour(
                &grid,
                dynamics,
                &pi,
                test,
                settings.rollouts_per_start,
                behaviour_seed(protocol.seed, 0, LEARNERS.len() + i),
            );
            let paths = sample_paths(
                &grid,
                dynamics,
                &pi,
                &test[..test.len().min(8)],
                protocol.seed ^ 7,
            )?;
            let data = paths
                .into_iter()
                .flat_map(|(robot, person)| {
                    [
                        PathData {
                            points: person,
                            series: 1,
                            fade_dots: false,
                        },
                        PathData {
                            points: robot,
                            series: 0,
                            fade_dots: true,
                        },
                    ]
                })
                .collect();
            fig7.push(arena_panel(
                format!("trajectories of the soft policy of {name}"),
                data,
            ));
            per_start.push(stats);
            progress.tick();
        }
        progress.finish();
        lap("figure_7", &mut phases);

        let mut claims = claims(&result)?;
        let diffs: Vec<f64> = per_start[0]
            .reach_without_contact
            .iter()
            .zip(&per_start[1].reach_without_contact)
            .map(|(a, b)| a - b)
            .collect();
        claims.push(judge(
            "4.3, Fig. 7",
            "w^D*'s policy reaches the target without contact more often than w^F*'s",
            "socialnav",
            "rate of reaching the target without contact, paired over test starts".to_string(),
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
        extra.insert(
            "phases_s".to_string(),
            serde_json::json!(phases
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect::<BTreeMap<_, _>>()),
        );
        extra.insert(
            "data".to_string(),
            serde_json::json!({ "d": data_stats(&built.d), "f": data_stats(&built.f) }),
        );
        extra.insert(
            "transition_counts".to_string(),
            serde_json::to_value(&built.counts).map_err(io_json)?,
        );
        extra.insert(
            "ground_truth".to_string(),
            serde_json::json!({
                "iterations": gt.iterations,
                "learning_rate": settings.learning_rate,
                "final_mismatch_d": gt.mismatch_d,
                "final_mismatch_f": gt.mismatch_f,
                "from_cache": cached,
                "key": gt.key,
            }),
        );
        extra.insert(
            "settings".to_string(),
            serde_json::to_value(settings).map_err(io_json)?,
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
            "\nThe model is a synthetic stand-in (the paper's recordings are private): {} states = {} robot cells x {} person states, {} actions, {} features; factored transition with {} + {} non-zeros ({} as CSR). Ground truth: MCE IRL, {} iterations on D and on F (final max-norm mismatch {:.3} and {:.3}{}).\n",
            t.n_states(), n_r, n_p, t.n_actions(), built.features.n_features(),
            t.factor_nnz()[0], t.factor_nnz()[1], t.nnz_equivalent(),
            gt.iterations, gt.mismatch_d, gt.mismatch_f,
            if cached { ", read from the cache" } else { "" }
        ));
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
                    cols: 2,
                    legend: vec!["robot (darker: later)".into(), "person".into()],
                },
            ),
            (
                "fig8.png".to_string(),
                Figure::Curves {
                    panels: value_panels("Social navigation", &result),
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
