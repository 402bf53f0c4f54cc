//! What a robot does, measured the same way on the data and on a policy's
//! rollouts: from the cells of every decision (`h + 1` states, the last one
//! after the last action), with distances between cell centres and "at the
//! target" the target region `R_T`.
//!
//! - [`Events`]: one episode's first arrival in `R_T`, contact (centres
//!   closer than 0.5 m), entering a walker's path, closest distance.
//! - [`CellStats`]: rates over episodes, the keys of `summary.json`.
//! - [`behaviour`]: seeded rollouts of a policy in the MDP per start
//!   ([`RolloutStats`]).
//! - [`Validation`]: the ground truth checked against its own data before
//!   anything is learned from it.

use mdp_core::Dynamics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use soft_planner::Policy;

use crate::features::person_at;
use crate::generate::Run;
use crate::grid::Grid;
use crate::sim::{dist, draw_start, CONTACT};
use irlf_experiment::Behaviour;

/// What happened in one episode, from its cells.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Events {
    /// First decision whose robot cell is in `R_T`.
    pub arrival: Option<usize>,
    /// Robot and person cell centres closer than 0.5 m at some decision.
    pub contact: bool,
    /// The robot's cell centre in a walker's path at some decision.
    pub walker_path: bool,
    /// Smallest robot-person distance between cell centres, m.
    pub min_distance: f64,
}

impl Default for Events {
    fn default() -> Self {
        Events {
            arrival: None,
            contact: false,
            walker_path: false,
            min_distance: f64::INFINITY,
        }
    }
}

impl Events {
    /// Records state `s` at decision `t`.
    pub fn see(&mut self, grid: &Grid, t: usize, s: usize) {
        let n_p = grid.n_person();
        let (r, p) = (s / n_p, s % n_p);
        let person = person_at(grid, p);
        let rc = grid.robot_centre(r);
        let d = dist(rc, person.pos);
        self.min_distance = self.min_distance.min(d);
        self.contact |= d < CONTACT;
        self.walker_path |= person.in_path(rc);
        if self.arrival.is_none() && grid.in_target_region(r) {
            self.arrival = Some(t);
        }
    }

    /// The events of a sequence of states.
    pub fn of_states(grid: &Grid, states: impl IntoIterator<Item = usize>) -> Self {
        let mut e = Events::default();
        for (t, s) in states.into_iter().enumerate() {
            e.see(grid, t, s);
        }
        e
    }

    /// The events of a generated run, from the cells of its `h + 1` worlds.
    pub fn of_run(grid: &Grid, run: &Run) -> Self {
        Events::of_states(grid, run.worlds.iter().map(|w| grid.state(w)))
    }
}

/// Rates over episodes, each measured by [`Events`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellStats {
    /// Episodes.
    pub episodes: usize,
    /// Fraction that reached `R_T`.
    pub reach_rate: f64,
    /// Mean decision of first arrival, over the episodes that arrive
    /// (`None` if none does).
    pub mean_arrival: Option<f64>,
    /// Fraction with contact.
    pub contact_rate: f64,
    /// Fraction that entered a walker's path.
    pub walker_path_rate: f64,
    /// Fraction that reached `R_T` without contact.
    pub reach_without_contact_rate: f64,
    /// Mean closest distance, m.
    pub mean_min_distance_m: f64,
}

impl CellStats {
    /// The rates of `events`.
    pub fn of(events: &[Events]) -> Self {
        let n = events.len().max(1) as f64;
        let rate = |f: &dyn Fn(&Events) -> bool| events.iter().filter(|e| f(e)).count() as f64 / n;
        let arrivals: Vec<f64> = events
            .iter()
            .filter_map(|e| e.arrival.map(|t| t as f64))
            .collect();
        CellStats {
            episodes: events.len(),
            reach_rate: rate(&|e| e.arrival.is_some()),
            mean_arrival: (!arrivals.is_empty())
                .then(|| arrivals.iter().sum::<f64>() / arrivals.len() as f64),
            contact_rate: rate(&|e| e.contact),
            walker_path_rate: rate(&|e| e.walker_path),
            reach_without_contact_rate: rate(&|e| e.arrival.is_some() && !e.contact),
            mean_min_distance_m: events.iter().map(|e| e.min_distance).sum::<f64>() / n,
        }
    }

    /// The rates of generated runs.
    pub fn of_runs(grid: &Grid, runs: &[Run]) -> Self {
        CellStats::of(
            &runs
                .iter()
                .map(|r| Events::of_run(grid, r))
                .collect::<Vec<_>>(),
        )
    }
}

/// What seeded rollouts of a policy in the MDP did, per start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RolloutStats {
    /// Per start: fraction of rollouts whose robot reached `R_T`.
    pub reach: Vec<f64>,
    /// Per start: fraction with contact (cell centres closer than 0.5 m).
    pub contact: Vec<f64>,
    /// Per start: fraction that entered a walker's path.
    pub path: Vec<f64>,
    /// Per start: fraction that reached `R_T` without contact.
    pub reach_without_contact: Vec<f64>,
    /// Per start: mean over rollouts of the minimum robot-person distance.
    pub min_distance: Vec<f64>,
    /// Every rollout's events, start by start.
    #[serde(skip)]
    pub events: Vec<Events>,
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

    /// The rates over every rollout.
    pub fn cell_stats(&self) -> CellStats {
        CellStats::of(&self.events)
    }
}

/// `n` states drawn from the simulator's start distribution
/// ([`draw_start`], discretised) from `rng`: the
/// protocol's test and training starts. The reproduction's test starts are
/// the first `n_test` drawn from `ChaCha8Rng::seed_from_u64(settings.seed)`.
pub fn draw_start_states(grid: &Grid, n: usize, rng: &mut ChaCha8Rng) -> Vec<u32> {
    (0..n)
        .map(|_| grid.state(&draw_start(rng, None)) as u32)
        .collect()
}

/// Behaviour of `policy` from each of `starts`: `per_start` seeded
/// rollouts in the MDP (the transition's own sampler), each measured by
/// [`Events`] over its `h + 1` states. Rollouts, not the occupancy: "ever
/// reached" and "ever in contact" are first-passage events, which the
/// occupancy does not give.
pub fn behaviour<D: Dynamics + ?Sized>(
    grid: &Grid,
    dynamics: &D,
    policy: &Policy,
    starts: &[u32],
    per_start: usize,
    seed: u64,
) -> RolloutStats {
    behaviour_in(grid, dynamics, &|s| s, policy, starts, per_start, seed)
}

/// [`behaviour`] in a model whose states are numbered apart from the
/// grid's (a [`crate::Reachable`] restriction): `starts` and the rollouts
/// are in the model's numbering, and `to_grid` gives each state's number on
/// the grid, where it is measured.
pub fn behaviour_in<D: Dynamics + ?Sized>(
    grid: &Grid,
    dynamics: &D,
    to_grid: &dyn Fn(usize) -> usize,
    policy: &Policy,
    starts: &[u32],
    per_start: usize,
    seed: u64,
) -> RolloutStats {
    let a_n = dynamics.n_actions();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = RolloutStats {
        reach: Vec::with_capacity(starts.len()),
        contact: Vec::with_capacity(starts.len()),
        path: Vec::with_capacity(starts.len()),
        reach_without_contact: Vec::with_capacity(starts.len()),
        min_distance: Vec::with_capacity(starts.len()),
        events: Vec::with_capacity(starts.len() * per_start),
    };
    for &s0 in starts {
        let first = out.events.len();
        for _ in 0..per_start {
            let mut s = s0 as usize;
            let mut e = Events::default();
            for t in 0..=policy.horizon() {
                e.see(grid, t, to_grid(s));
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
            out.events.push(e);
        }
        let st = CellStats::of(&out.events[first..]);
        out.reach.push(st.reach_rate);
        out.contact.push(st.contact_rate);
        out.path.push(st.walker_path_rate);
        out.reach_without_contact
            .push(st.reach_without_contact_rate);
        out.min_distance.push(st.mean_min_distance_m);
    }
    out
}

/// One criterion of [`Validation`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Criterion {
    /// What is required.
    pub requirement: String,
    /// The measured value.
    pub value: f64,
    /// Whether it holds.
    pub holds: bool,
}

/// The ground truth against its own data: the success policy (of `w^D*`)
/// from D's starts beside D, the failure policy (of `w^F*`) from F's starts
/// beside F, and the criteria under which the experiment is meaningful.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// The runs of D.
    pub d: CellStats,
    /// Rollouts of `w^D*`'s policy from D's starts.
    pub success_policy: CellStats,
    /// The runs of F.
    pub f: CellStats,
    /// Rollouts of `w^F*`'s policy from F's starts.
    pub failure_policy: CellStats,
    /// The success policy reaches `R_T` at least 0.85 of the time and
    /// within 0.10 of D, its contact rate is at most 0.05, and the failure
    /// policy's contact rate is within 0.15 of F's.
    pub criteria: Vec<Criterion>,
    /// Every criterion holds.
    pub meaningful: bool,
}

impl Validation {
    /// The validation of the four sets of rates.
    pub fn new(d: CellStats, success: CellStats, f: CellStats, failure: CellStats) -> Self {
        let criteria = vec![
            Criterion {
                requirement: "success policy's reach rate >= 0.85".into(),
                value: success.reach_rate,
                holds: success.reach_rate >= 0.85,
            },
            Criterion {
                requirement: "|success policy's reach rate - D's| <= 0.10".into(),
                value: (success.reach_rate - d.reach_rate).abs(),
                holds: (success.reach_rate - d.reach_rate).abs() <= 0.10,
            },
            Criterion {
                requirement: "success policy's contact rate <= 0.05".into(),
                value: success.contact_rate,
                holds: success.contact_rate <= 0.05,
            },
            Criterion {
                requirement: "|failure policy's contact rate - F's| <= 0.15".into(),
                value: (failure.contact_rate - f.contact_rate).abs(),
                holds: (failure.contact_rate - f.contact_rate).abs() <= 0.15,
            },
        ];
        Validation {
            meaningful: criteria.iter().all(|c| c.holds),
            d,
            success_policy: success,
            f,
            failure_policy: failure,
            criteria,
        }
    }

    /// The Markdown section of the report.
    pub fn markdown(&self) -> String {
        let mut t = String::from(
            "\n### Validation of the ground truth against its data\n\nFrom the cells of every decision (h + 1 states per episode), distances between cell centres, \"at the target\" the target region R_T. Policies: seeded rollouts in the MDP from the data's own starts.\n\n| episodes of | n | reach R_T | mean arrival (decision) | contact | walker's path | reach without contact | mean min distance (m) |\n|---|---|---|---|---|---|---|---|\n",
        );
        for (name, c) in [
            ("D", &self.d),
            ("success policy (w_D*, D's starts)", &self.success_policy),
            ("F", &self.f),
            ("failure policy (w_F*, F's starts)", &self.failure_policy),
        ] {
            t.push_str(&format!(
                "| {name} | {} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
                c.episodes,
                c.reach_rate,
                c.mean_arrival
                    .map_or_else(|| "-".to_string(), |a| format!("{a:.1}")),
                c.contact_rate,
                c.walker_path_rate,
                c.reach_without_contact_rate,
                c.mean_min_distance_m
            ));
        }
        t.push_str("\n| criterion | value | holds |\n|---|---|---|\n");
        for c in &self.criteria {
            t.push_str(&format!(
                "| {} | {:.3} | {} |\n",
                c.requirement,
                c.value,
                if c.holds { "yes" } else { "**no**" }
            ));
        }
        t.push_str(&format!(
            "\nThe experiment is {}.\n",
            if self.meaningful {
                "meaningful: every criterion holds"
            } else {
                "**not meaningful as specified**: a criterion fails, and every claim below must be read with that"
            }
        ));
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, DataSpec};

    #[test]
    fn the_data_arrive_in_the_target_region_when_the_runs_do() {
        let grid = Grid { n: 9 };
        let spec = DataSpec {
            expert_walker: 3,
            expert_stander: 3,
            ..DataSpec::paper(5)
        };
        let d = generate(&spec, &grid, false).unwrap();
        for run in &d {
            let e = Events::of_run(&grid, run);
            // The generator's arrival and the cells' arrival are one rule.
            assert_eq!(e.arrival, run.reached_at);
        }
        let st = CellStats::of_runs(&grid, &d);
        assert_eq!(st.reach_rate, 1.0);
        assert_eq!(st.episodes, 6);
    }

    #[test]
    fn criteria_follow_the_rates() {
        let c = |reach: f64, contact: f64| CellStats {
            episodes: 10,
            reach_rate: reach,
            mean_arrival: Some(12.0),
            contact_rate: contact,
            walker_path_rate: 0.0,
            reach_without_contact_rate: reach,
            mean_min_distance_m: 1.0,
        };
        let v = Validation::new(c(1.0, 0.0), c(0.9, 0.02), c(0.1, 0.8), c(0.1, 0.7));
        assert!(v.meaningful);
        let v = Validation::new(c(1.0, 0.0), c(0.88, 0.02), c(0.1, 0.8), c(0.1, 0.5));
        assert!(!v.meaningful);
        assert_eq!(
            v.criteria.iter().map(|x| x.holds).collect::<Vec<_>>(),
            [true, false, true, false]
        );
        assert!(v.markdown().contains("**no**"));
    }
}
