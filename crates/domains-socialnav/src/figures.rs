//! Figures 6-8 as data: generated runs, rollouts of the ground-truth
//! policies, and the learners' value curves.

use irlf_experiment::domain::{Figure, PathData, PathPanel};
use irlf_experiment::{value_panels, ScenarioResult, LEARNERS};
use mdp_core::Dynamics;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use soft_planner::Policy;

use crate::features::person_at;
use crate::generate::{Run, RunKind};
use crate::grid::Grid;
use crate::settings::Built;
use crate::sim::TARGET;
use crate::Error;

/// Robot and person positions (cell centres) of one sampled trajectory.
pub(crate) type Paths = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Seeded rollouts of `policy` from `starts` (one each), as robot and
/// person positions (cell centres) per step.
pub(crate) fn sample_paths<D: Dynamics + ?Sized>(
    grid: &Grid,
    dynamics: &D,
    to_grid: &dyn Fn(usize) -> usize,
    policy: &Policy,
    starts: &[u32],
    seed: u64,
) -> Result<Vec<Paths>, Error> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let data = irlf_experiment::sample_dataset(dynamics, policy, starts, 1, &mut rng)?;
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

pub(crate) fn arena_panel(title: String, paths: Vec<PathData>) -> PathPanel {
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
pub(crate) fn run_paths(
    robot: Vec<[f64; 2]>,
    person: Vec<[f64; 2]>,
    series: usize,
) -> [PathData; 2] {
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
pub(crate) fn fig6(built: &Built) -> Figure {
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
pub(crate) fn fig7_starts(grid: &Grid, test: &[u32]) -> Vec<u32> {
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
pub(crate) fn fig7_panel(name: &str, paths: Vec<Paths>) -> PathPanel {
    arena_panel(
        format!("{name}'s policy (robot: dots, darker later)"),
        paths
            .into_iter()
            .enumerate()
            .flat_map(|(i, (robot, person))| run_paths(robot, person, i))
            .collect(),
    )
}

/// Figure 8: `V_D,test` and `V_F,test` of the learners, mean and standard
/// error over runs with each run as a thin line, the y-axis spanning the
/// learners' bands and the success policy's level (the failure policy's,
/// far off on both, is written as an annotation when outside).
pub(crate) fn fig8_panels(result: &ScenarioResult) -> Vec<irlf_experiment::domain::CurvePanel> {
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
