//! The demonstrations (`docs/domains/socialnav.md`, section 5): scripted, seeded generators of the
//! successful runs D and the failed runs F, each with its acceptance rule.
//!
//! Every run has its own random stream (from the seed, the set and the
//! run's index), so a redraw never shifts another run and the runs can be
//! generated in parallel with the same result on any thread count.
//!
//! "At the target" is the grid's target region `R_T`
//! ([`Grid::in_target_region`]): the expert stops once its cell is in it,
//! and a run's arrival is its first decision there.
//!
//! A failed run violates the social norm for the whole episode and never
//! aims at the target, so F does not share D's task (the paper: imitating
//! D is "sufficient to score very low with respect to w^F*"). Choices the
//! specification leaves open:
//! - run-into aims at the person's position in 1 s with no social term at
//!   every decision, contact or not;
//! - a follower aims 0.5 m behind the walker (its position in 1 s) at every
//!   decision; the run counts when the robot was behind the walker and
//!   within 1.2 m of it for at least 10 decisions;
//! - a blocker of a stander picks the front or one side (0.45 m from the
//!   person), stops there and stays (going back if exploration moved it
//!   more than 0.3 m away); it counts when it was stopped within 0.7 m of
//!   the person for at least 10 decisions; a blocker of a walker heads for
//!   the walker's position in 2 s, stops as soon as it is in the walker's
//!   path and stays; it counts when it stopped there at least once.
//!
//! The expert's pass-behind test simulates the straight path `r -> T` at
//! 0.4 m/s in half-second steps up to 6 s against the walker's
//! constant-velocity prediction.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use crate::grid::Grid;
use crate::sim::{dist, draw_start, unit, World, CONTACT, N_ACTIONS, ROBOT_SPEED, STOP, TARGET};
use crate::Error;

/// The expert never ends a move closer than this to the person, m.
pub const EXPERT_CLEARANCE: f64 = 0.6;
/// Decisions a follower must spend close behind the walker.
pub const FOLLOW_DECISIONS: usize = 10;
/// Decisions a blocker of a stander must spend stopped next to it.
pub const BLOCK_DECISIONS: usize = 10;
/// Attempts per run before generation gives up.
pub const MAX_ATTEMPTS: usize = 5000;

/// What a run demonstrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum RunKind {
    /// A successful (expert) run: reaches the target, keeps its distance,
    /// never crosses a walker's path.
    Expert,
    /// Failed: drives into the person.
    RunInto,
    /// Failed: follows a walker closely.
    Follow,
    /// Failed: stands next to a stander or stops in a walker's path.
    Block,
}

impl RunKind {
    /// The key used in outputs.
    pub fn key(self) -> &'static str {
        match self {
            RunKind::Expert => "expert",
            RunKind::RunInto => "run_into",
            RunKind::Follow => "follow",
            RunKind::Block => "block",
        }
    }
}

/// How many runs of each kind to generate, and the scripts' exploration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DataSpec {
    /// Decisions per run (the horizon `h`).
    pub horizon: usize,
    /// Expert runs past a walker.
    pub expert_walker: usize,
    /// Expert runs past a stander.
    pub expert_stander: usize,
    /// Run-into failures (half walkers, half standers).
    pub run_into: usize,
    /// Follow failures (walkers).
    pub follow: usize,
    /// Block failures (half standers, half walkers).
    pub block: usize,
    /// Probability of a uniformly random action in an expert run.
    pub epsilon_expert: f64,
    /// Probability of a uniformly random action in a failed run.
    pub epsilon_failed: f64,
    /// Seed.
    pub seed: u64,
}

impl DataSpec {
    /// The specification's sets: 24 + 23 expert runs, 20 run-into, 20 follow and 19
    /// block failures, h = 30, epsilon 0.05 and 0.1.
    pub fn paper(seed: u64) -> Self {
        DataSpec {
            horizon: 30,
            expert_walker: 24,
            expert_stander: 23,
            run_into: 20,
            follow: 20,
            block: 19,
            epsilon_expert: 0.05,
            epsilon_failed: 0.1,
            seed,
        }
    }
}

/// One run: the world at every decision (and after the last), the commanded
/// actions, and what was logged.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Run {
    /// What the run demonstrates.
    pub kind: RunKind,
    /// The world at decisions `0..=h` (continuous coordinates).
    pub worlds: Vec<World>,
    /// The action commanded at decisions `0..h`.
    pub actions: Vec<usize>,
    /// Whether the walker turned at a wall during each decision.
    pub bounced: Vec<bool>,
    /// Smallest robot-person distance over every physics step, m.
    pub min_distance: f64,
    /// The robot entered a walker's path at some physics step.
    pub entered_path: bool,
    /// First decision at which the robot's cell was in the target region
    /// (`h` if only after the last decision).
    pub reached_at: Option<usize>,
    /// Starts drawn until this run was accepted.
    pub attempts: usize,
}

impl Run {
    /// Distance the robot drove, m.
    pub fn path_length(&self) -> f64 {
        self.worlds
            .windows(2)
            .map(|w| dist(w[0].robot, w[1].robot))
            .sum()
    }

    /// Whether contact (distance < 0.5 m) happened.
    pub fn contact(&self) -> bool {
        self.min_distance < CONTACT
    }
}

/// The social cost `exp(-(f^2 / (2 sf^2) + l^2 / (2 * 0.6^2)))` of being
/// at `q` with the person at `at`, in the person's frame; `sf` is 1.2 m in
/// front of a walker (0.8 m for a stander) and 0.5 m behind.
pub fn social_cost(q: [f64; 2], world: &World, at: [f64; 2]) -> f64 {
    let mut person = world.person;
    person.pos = at;
    let (f, l) = person.frame(q);
    let sf = if f > 0.0 {
        if person.walking {
            1.2
        } else {
            0.8
        }
    } else {
        0.5
    };
    (-(f * f / (2.0 * sf * sf) + l * l / (2.0 * 0.36))).exp()
}

/// Where move `a` would put the robot after one decision (no noise, walls
/// clamped).
fn after_move(r: [f64; 2], a: usize) -> [f64; 2] {
    let d = unit(a as f64 * 45.0);
    [
        (r[0] + ROBOT_SPEED * d[0]).clamp(0.0, crate::sim::ARENA),
        (r[1] + ROBOT_SPEED * d[1]).clamp(0.0, crate::sim::ARENA),
    ]
}

/// The move minimising `|r_a - aim| + social * c_soc(r_a, p^(1))` among
/// those ending at least `clearance` from `p^(1)`; stop if none is left.
fn greedy(world: &World, aim: [f64; 2], social: f64, clearance: f64) -> usize {
    let p1 = world.person.predict(1.0);
    let mut best = (STOP, f64::INFINITY);
    for a in 0..STOP {
        let q = after_move(world.robot, a);
        if dist(q, p1) < clearance {
            continue;
        }
        let mut cost = dist(q, aim);
        if social > 0.0 {
            cost += social * social_cost(q, world, p1);
        }
        if cost < best.1 {
            best = (a, cost);
        }
    }
    best.0
}

/// The expert's action (`docs/domains/socialnav.md` section 5, without exploration): stop once
/// the robot's cell is in the target region, else the greedy move towards
/// the target (or behind a crossing walker) with the social term.
pub fn expert_action(grid: &Grid, world: &World) -> usize {
    let r = world.robot;
    if grid.at_target(r) {
        return STOP;
    }
    let d_t = dist(r, TARGET);
    let person = &world.person;
    let mut aim = TARGET;
    if person.walking && person.frame(r).0 > 0.0 && d_t > 0.0 {
        let u = [(TARGET[0] - r[0]) / d_t, (TARGET[1] - r[1]) / d_t];
        let crosses = (0..=12).any(|i| {
            let t = i as f64 * 0.5;
            let s = (ROBOT_SPEED * t).min(d_t);
            dist([r[0] + s * u[0], r[1] + s * u[1]], person.predict(t)) < 1.0
        });
        if crosses {
            let (p1, h) = (person.predict(1.0), person.dir());
            aim = [p1[0] - h[0], p1[1] - h[1]];
        }
    }
    greedy(world, aim, 3.0, EXPERT_CLEARANCE)
}

/// A blocker's memory across the decisions of one run.
#[derive(Clone, Copy, Debug, Default)]
struct Script {
    stopped: bool,
    spot_side: f64,
}

impl Script {
    /// The scripted action of `kind` at `world`: the expert's, or a failure
    /// that lasts the whole episode and never aims at the target.
    fn act(&mut self, kind: RunKind, grid: &Grid, world: &World) -> usize {
        let person = &world.person;
        match kind {
            RunKind::Expert => expert_action(grid, world),
            RunKind::RunInto => greedy(world, person.predict(1.0), 0.0, 0.0),
            RunKind::Follow => {
                let (p1, h) = (person.predict(1.0), person.dir());
                greedy(world, [p1[0] - 0.5 * h[0], p1[1] - 0.5 * h[1]], 0.0, 0.0)
            }
            RunKind::Block if !person.walking => {
                let d = unit(person.heading_deg() + self.spot_side);
                let spot = [person.pos[0] + 0.45 * d[0], person.pos[1] + 0.45 * d[1]];
                let off = dist(world.robot, spot);
                if off < 0.2 || (self.stopped && off <= 0.3) {
                    self.stopped = true;
                    STOP
                } else {
                    greedy(world, spot, 0.0, 0.0)
                }
            }
            RunKind::Block => {
                if self.stopped || person.in_path(world.robot) {
                    self.stopped = true;
                    STOP
                } else {
                    greedy(world, person.predict(2.0), 0.0, 0.0)
                }
            }
        }
    }
}

/// Simulates one run of `kind` from `start`.
fn simulate(
    grid: &Grid,
    kind: RunKind,
    start: World,
    horizon: usize,
    epsilon: f64,
    rng: &mut ChaCha8Rng,
) -> Run {
    let mut world = start;
    let mut script = Script {
        spot_side: [0.0, 90.0, -90.0][rng.random_range(0..3)],
        ..Script::default()
    };
    let mut run = Run {
        kind,
        worlds: vec![world],
        actions: Vec::with_capacity(horizon),
        bounced: Vec::with_capacity(horizon),
        min_distance: dist(world.robot, world.person.pos),
        entered_path: world.person.in_path(world.robot),
        reached_at: None,
        attempts: 1,
    };
    for t in 0..horizon {
        if run.reached_at.is_none() && grid.at_target(world.robot) {
            run.reached_at = Some(t);
        }
        let planned = script.act(kind, grid, &world);
        let a = if rng.random::<f64>() < epsilon {
            rng.random_range(0..N_ACTIONS)
        } else {
            planned
        };
        let log = world.step(a, rng);
        run.min_distance = run.min_distance.min(log.min_distance);
        run.entered_path |= log.entered_path;
        run.actions.push(a);
        run.bounced.push(log.bounced);
        run.worlds.push(world);
    }
    if run.reached_at.is_none() && grid.at_target(world.robot) {
        run.reached_at = Some(horizon);
    }
    run
}

/// Whether `run` shows what its kind demonstrates.
pub fn accepted(run: &Run) -> bool {
    let near = |t: usize, within: f64| dist(run.worlds[t].robot, run.worlds[t].person.pos) < within;
    match run.kind {
        RunKind::Expert => {
            run.reached_at.is_some_and(|t| t <= 25)
                && run.min_distance >= EXPERT_CLEARANCE
                && !run.entered_path
        }
        RunKind::RunInto => run.contact(),
        RunKind::Follow => {
            (0..run.actions.len())
                .filter(|&t| {
                    let w = &run.worlds[t];
                    w.person.frame(w.robot).0 < 0.0 && near(t, 1.2)
                })
                .count()
                >= FOLLOW_DECISIONS
        }
        RunKind::Block if !run.worlds[0].person.walking => {
            (0..run.actions.len())
                .filter(|&t| run.actions[t] == STOP && near(t, 0.7))
                .count()
                >= BLOCK_DECISIONS
        }
        RunKind::Block => (0..run.actions.len()).any(|t| {
            let w = &run.worlds[t];
            run.actions[t] == STOP && w.person.in_path(w.robot)
        }),
    }
}

/// The kind and person of every run of a set, in order.
fn plan(spec: &DataSpec, failed: bool) -> Vec<(RunKind, bool)> {
    let mut v = Vec::new();
    if !failed {
        v.extend(std::iter::repeat_n(
            (RunKind::Expert, true),
            spec.expert_walker,
        ));
        v.extend(std::iter::repeat_n(
            (RunKind::Expert, false),
            spec.expert_stander,
        ));
    } else {
        for i in 0..spec.run_into {
            v.push((RunKind::RunInto, i % 2 == 0));
        }
        v.extend(std::iter::repeat_n((RunKind::Follow, true), spec.follow));
        for i in 0..spec.block {
            v.push((RunKind::Block, i % 2 == 1));
        }
    }
    v
}

/// Generates the successful runs D (`failed = false`) or the failed runs F
/// on `grid` (whose target region ends the expert's runs).
///
/// # Errors
/// [`Error::Generation`] if a run is not accepted within [`MAX_ATTEMPTS`]
/// starts; [`Error::EmptyData`] for a set with no runs.
pub fn generate(spec: &DataSpec, grid: &Grid, failed: bool) -> Result<Vec<Run>, Error> {
    let plan = plan(spec, failed);
    if plan.is_empty() {
        return Err(Error::EmptyData {
            set: if failed { "F" } else { "D" },
        });
    }
    let eps = if failed {
        spec.epsilon_failed
    } else {
        spec.epsilon_expert
    };
    plan.par_iter()
        .enumerate()
        .map(|(i, &(kind, walking))| {
            let mut rng = ChaCha8Rng::seed_from_u64(
                spec.seed
                    ^ (u64::from(failed) << 63)
                    ^ (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            for attempt in 1..=MAX_ATTEMPTS {
                let start = draw_start(&mut rng, Some(walking));
                let mut run = simulate(grid, kind, start, spec.horizon, eps, &mut rng);
                if accepted(&run) {
                    run.attempts = attempt;
                    return Ok(run);
                }
            }
            Err(Error::Generation {
                kind: kind.key(),
                index: i,
                attempts: MAX_ATTEMPTS,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> DataSpec {
        DataSpec {
            expert_walker: 4,
            expert_stander: 4,
            run_into: 4,
            follow: 3,
            block: 4,
            ..DataSpec::paper(7)
        }
    }

    #[test]
    fn accepted_expert_runs_keep_their_distance_and_arrive() {
        let d = generate(&small(), &Grid::FULL, false).unwrap();
        assert_eq!(d.len(), 8);
        for run in &d {
            assert!(run.min_distance >= 0.6, "{}", run.min_distance);
            assert!(!run.entered_path);
            assert!(run.reached_at.unwrap() <= 25);
            assert_eq!(run.actions.len(), 30);
            assert_eq!(run.worlds.len(), 31);
        }
        assert!(d[..4].iter().all(|r| r.worlds[0].person.walking));
        assert!(d[4..].iter().all(|r| !r.worlds[0].person.walking));
    }

    #[test]
    fn every_failed_run_shows_its_failure() {
        let f = generate(&small(), &Grid::FULL, true).unwrap();
        assert_eq!(f.len(), 11);
        for run in &f {
            assert!(accepted(run));
            match run.kind {
                RunKind::RunInto => assert!(run.contact()),
                RunKind::Follow => assert!(run.worlds[0].person.walking),
                RunKind::Block => assert!(run.actions.contains(&STOP)),
                RunKind::Expert => unreachable!(),
            }
        }
    }

    #[test]
    fn generation_is_seeded() {
        let a = generate(&small(), &Grid::FULL, true).unwrap();
        let b = generate(&small(), &Grid::FULL, true).unwrap();
        assert_eq!(a, b);
        let c = generate(&DataSpec { seed: 8, ..small() }, &Grid::FULL, true).unwrap();
        assert_ne!(a, c);
    }

    #[test]
    fn the_expert_avoids_a_walker_crossing_its_path() {
        // A walker heading south 1.5 m ahead of the robot's straight line to
        // T: the expert passes behind it and never ends a move within 0.6 m.
        let world = World {
            robot: [1.0, 2.5],
            person: crate::sim::Person {
                pos: [2.5, 3.5],
                heading: 6,
                walking: true,
                speed: 0.5,
            },
        };
        let a = expert_action(&Grid::FULL, &world);
        assert_ne!(a, STOP);
        let q = after_move(world.robot, a);
        assert!(dist(q, world.person.predict(1.0)) >= 0.6);
    }
}
