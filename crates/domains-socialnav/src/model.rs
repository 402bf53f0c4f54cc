//! The factored transition counted from D (`docs/domains/socialnav.md`, section 4):
//! `T(s' | s, a) = P_R(dr | a) * P_P(dp, m' | m)`.
//!
//! - `P_R`: robot cell displacements counted per action over the pairs of
//!   D, applied at every cell with the successor clamped into the grid.
//! - `P_P`: person displacements pooled over five classes: standing, axis
//!   walker, diagonal walker, and the bounces of each walker kind (a
//!   decision in which the walker reached a wall, stood one physics step,
//!   turned by 180 degrees and walked back). Displacements are rotated into
//!   the heading frame (axis walkers to heading 0, diagonal walkers to
//!   heading 1; rotations by multiples of 90 degrees are exact on the grid).
//!   In the model a walker moves by its class's displacement; the mass of
//!   every displacement that would leave the grid is a bounce: it is spread
//!   over the bounce class's displacements (in the walker's original
//!   heading frame, clamped into the grid) and the walker turns by 180
//!   degrees.
//! - Smoothing `P = (C + 2 P0) / (N + 2)`. The prior `P0` is the nominal
//!   outcome (the robot moves `(round(cos), round(sin))` of its heading or
//!   stays for stop; a walker advances one cell; a stander, a bouncing
//!   walker, stays) with [`PRIOR_SPREAD`] of its mass spread evenly over
//!   the 3 x 3 block of displacements centred on the nominal one (none for
//!   a stander or the stop action, which never move), so that an action D
//!   shows rarely still reaches every cell the simulator can put it in.
//!   The simulator is symmetric about the heading's line, and so is the
//!   model: each count is shared equally between a displacement and its
//!   mirror image across that line, so no pair is ever split. No outcome is
//!   dropped and no row is capped: every displacement D shows and every one
//!   of the prior's block is kept: the rare ones are real, and dropping
//!   those below 0.005 or beyond the 9 most likely gives demonstrated steps
//!   of D and of F probability zero (4 of D's and 6 of F's on the full grid). A robot row has at most 9 outcomes
//!   per move (its block) and 1 for stop, and the factored operator's cost
//!   grows with them. An action never
//!   seen in D gets `P0`.
//!
//! Every demonstrated step of D and of F must have non-zero probability in
//! the model ([`zero_probability_steps`]); the domain reports the count.

use std::collections::BTreeMap;

use mdp_core::{Dataset, Dynamics, FactoredTransition, TransitionBuilder};
use serde::Serialize;

use crate::generate::Run;
use crate::grid::{Grid, MODES};
use crate::sim::{unit, N_ACTIONS, STOP};
use crate::Error;

/// Weight of the prior in the smoothing (pseudo-counts).
pub const PRIOR_WEIGHT: f64 = 2.0;
/// Fraction of a moving prior's mass spread over the 3 x 3 block around its
/// nominal displacement.
pub const PRIOR_SPREAD: f64 = 0.5;

/// A distribution over cell displacements.
pub type Displacements = Vec<([i64; 2], f64)>;

/// The person classes pooled by the counts.
pub const PERSON_CLASSES: [&str; 5] = [
    "standing",
    "axis_walker",
    "diagonal_walker",
    "axis_bounce",
    "diagonal_bounce",
];

/// The counted and smoothed factor distributions, with their counts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Counts {
    /// `P_R(dr | a)` per action.
    pub robot: Vec<Displacements>,
    /// Pairs counted per action.
    pub robot_pairs: Vec<usize>,
    /// `P_P(dp | class)` in the class's canonical heading frame, classes as
    /// in [`PERSON_CLASSES`].
    pub person: Vec<Displacements>,
    /// Pairs counted per class.
    pub person_pairs: Vec<usize>,
}

/// `v` turned by `q` quarter turns counter-clockwise.
fn rotate(v: [i64; 2], q: usize) -> [i64; 2] {
    match q % 4 {
        0 => v,
        1 => [-v[1], v[0]],
        2 => [-v[0], -v[1]],
        _ => [v[1], -v[0]],
    }
}

/// Class of person mode `m` and the quarter turns from its canonical
/// heading to its own.
fn class_of(m: usize) -> (usize, usize) {
    if m >= 8 {
        (0, 0)
    } else if m.is_multiple_of(2) {
        (1, m / 2)
    } else {
        (2, (m - 1) / 2)
    }
}

/// The bounce class of a walker class.
fn bounce_class(class: usize) -> usize {
    class + 2
}

/// The mirror image of `d` across the line at `45 * k` degrees (`None`: a
/// distribution with no heading, whose outcomes are their own images).
fn mirror(d: [i64; 2], k: Option<usize>) -> [i64; 2] {
    match k.map(|k| k % 4) {
        None => d,
        Some(0) => [d[0], -d[1]],
        Some(1) => [d[1], d[0]],
        Some(2) => [-d[0], d[1]],
        Some(_) => [-d[1], -d[0]],
    }
}

/// The prior of a distribution with nominal displacement `nominal`: all of
/// it there, or (`spread`) [`PRIOR_SPREAD`] of it over the 3 x 3 block
/// centred on it.
fn prior(nominal: [i64; 2], spread: bool) -> BTreeMap<[i64; 2], f64> {
    let mut p = BTreeMap::new();
    if !spread {
        p.insert(nominal, 1.0);
        return p;
    }
    p.insert(nominal, 1.0 - PRIOR_SPREAD);
    for dx in -1..=1 {
        for dy in -1..=1 {
            *p.entry([nominal[0] + dx, nominal[1] + dy]).or_insert(0.0) += PRIOR_SPREAD / 9.0;
        }
    }
    p
}

/// `(C + 2 P0) / (N + 2)` with each count shared with its mirror image
/// across the line at `45 * heading` degrees, most likely outcome first
/// (equal probabilities in displacement order).
fn smooth(
    counts: &BTreeMap<[i64; 2], usize>,
    prior: &BTreeMap<[i64; 2], f64>,
    heading: Option<usize>,
) -> Result<Displacements, Error> {
    let n: usize = counts.values().sum();
    // The simulator is symmetric about the heading's line: each count is
    // shared with its mirror image.
    let mut all: BTreeMap<[i64; 2], f64> = BTreeMap::new();
    for (&d, &c) in counts {
        *all.entry(d).or_insert(0.0) += c as f64 / 2.0;
        *all.entry(mirror(d, heading)).or_insert(0.0) += c as f64 / 2.0;
    }
    for (&d, &p) in prior {
        *all.entry(d).or_insert(0.0) += PRIOR_WEIGHT * p;
    }
    let total = n as f64 + PRIOR_WEIGHT;
    let mut v: Displacements = all.into_iter().map(|(d, c)| (d, c / total)).collect();
    v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let check: f64 = v.iter().map(|x| x.1).sum();
    if v.is_empty() || (check - 1.0).abs() > 1e-12 {
        return Err(Error::Model(format!(
            "a smoothed displacement distribution sums to {check}"
        )));
    }
    Ok(v)
}

/// The nominal displacement of robot action `a`.
pub fn nominal_move(a: usize) -> [i64; 2] {
    if a == STOP {
        [0, 0]
    } else {
        let d = unit(a as f64 * 45.0);
        [d[0].round() as i64, d[1].round() as i64]
    }
}

/// Counts and smooths both factors from the pairs `(t, t + 1)`,
/// `t + 1 < h`, of the runs in D (the steps its dataset demonstrates).
///
/// # Errors
/// [`Error::EmptyData`] for no runs.
pub fn count(grid: &Grid, d: &[Run]) -> Result<Counts, Error> {
    if d.is_empty() {
        return Err(Error::EmptyData { set: "D" });
    }
    let cell = |p: [f64; 2]| [grid.cell(p[0]) as i64, grid.cell(p[1]) as i64];
    let mut robot = vec![BTreeMap::new(); N_ACTIONS];
    let mut person = vec![BTreeMap::new(); PERSON_CLASSES.len()];
    for run in d {
        for t in 0..run.actions.len().saturating_sub(1) {
            let (w0, w1) = (&run.worlds[t], &run.worlds[t + 1]);
            let (a, b) = (cell(w0.robot), cell(w1.robot));
            *robot[run.actions[t]]
                .entry([b[0] - a[0], b[1] - a[1]])
                .or_insert(0) += 1;
            let (a, b) = (cell(w0.person.pos), cell(w1.person.pos));
            let (class, q) = class_of(w0.person.mode());
            let class = if run.bounced[t] {
                bounce_class(class)
            } else {
                class
            };
            let canon = rotate([b[0] - a[0], b[1] - a[1]], (4 - q) % 4);
            *person[class].entry(canon).or_insert(0) += 1;
        }
    }
    let pairs = |m: &Vec<BTreeMap<[i64; 2], usize>>| -> Vec<usize> {
        m.iter().map(|c| c.values().sum()).collect()
    };
    // Canonical nominal outcome, spread, and heading of each person class.
    let person_prior: [([i64; 2], bool, Option<usize>); 5] = [
        ([0, 0], false, None),
        ([1, 0], true, Some(0)),
        ([1, 1], true, Some(1)),
        ([0, 0], true, Some(0)),
        ([0, 0], true, Some(1)),
    ];
    Ok(Counts {
        robot_pairs: pairs(&robot),
        person_pairs: pairs(&person),
        robot: robot
            .iter()
            .enumerate()
            .map(|(a, c)| {
                let moving = a != STOP;
                smooth(c, &prior(nominal_move(a), moving), moving.then_some(a))
            })
            .collect::<Result<_, _>>()?,
        person: person
            .iter()
            .zip(person_prior)
            .map(|(c, (nominal, spread, heading))| smooth(c, &prior(nominal, spread), heading))
            .collect::<Result<_, _>>()?,
    })
}

/// The factored transition of `counts` on `grid`: `P_R` over the `n^2`
/// robot cells (rows `r * 9 + a`), `P_P` over the `n^2 * 16` person states.
///
/// # Errors
/// [`Error::Mdp`] if a factor fails validation (not expected).
pub fn transition(grid: &Grid, counts: &Counts) -> Result<FactoredTransition, Error> {
    let n = grid.n as i64;
    let inside = |x: i64, y: i64| (0..n).contains(&x) && (0..n).contains(&y);
    let mut c = TransitionBuilder::new(grid.n_robot(), N_ACTIONS);
    for rx in 0..n {
        for ry in 0..n {
            let from = (rx * n + ry) as usize;
            for (a, dist) in counts.robot.iter().enumerate() {
                for &(d, p) in dist {
                    let x = (rx + d[0]).clamp(0, n - 1);
                    let y = (ry + d[1]).clamp(0, n - 1);
                    c.add(from, a, (x * n + y) as usize, p)?;
                }
            }
        }
    }
    let mut pp = TransitionBuilder::new(grid.n_person(), 1);
    for px in 0..n {
        for py in 0..n {
            for m in 0..MODES {
                let from = ((px * n + py) as usize) * MODES + m;
                let (class, q) = class_of(m);
                for &(canon, p) in &counts.person[class] {
                    let d = rotate(canon, q);
                    let (x, y) = (px + d[0], py + d[1]);
                    if inside(x, y) {
                        pp.add(from, 0, ((x * n + y) as usize) * MODES + m, p)?;
                        continue;
                    }
                    // A bounce (never for a stander, who does not move):
                    // back along the turned heading, clamped at the wall.
                    let turned = (m + 4) % 8;
                    for &(canon_b, pb) in &counts.person[bounce_class(class)] {
                        let b = rotate(canon_b, q);
                        let x = (px + b[0]).clamp(0, n - 1);
                        let y = (py + b[1]).clamp(0, n - 1);
                        pp.add(from, 0, ((x * n + y) as usize) * MODES + turned, p * pb)?;
                    }
                }
            }
        }
    }
    Ok(FactoredTransition::new(c.build()?, pp.build()?)?)
}

/// The demonstrated steps `(s_t, a_t, s_{t+1})` of `data` that have
/// probability zero in `dynamics`.
pub fn zero_probability_steps<D: Dynamics + ?Sized>(dynamics: &D, data: &Dataset) -> usize {
    data.trajectories()
        .iter()
        .map(|t| {
            t.states
                .windows(2)
                .zip(&t.actions)
                .filter(|(w, &a)| {
                    let p = dynamics.probability(w[0] as usize, a as usize, w[1] as usize);
                    // Zero, or NaN: not a step the model can take.
                    p.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
                })
                .count()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, DataSpec};

    #[test]
    fn rotations_and_classes() {
        assert_eq!(rotate([1, 0], 1), [0, 1]);
        assert_eq!(rotate([1, 1], 3), [1, -1]);
        assert_eq!(class_of(0), (1, 0));
        assert_eq!(class_of(6), (1, 3));
        assert_eq!(class_of(5), (2, 2));
        assert_eq!(class_of(12), (0, 0));
        assert_eq!(nominal_move(1), [1, 1]);
        assert_eq!(nominal_move(4), [-1, 0]);
        assert_eq!(nominal_move(STOP), [0, 0]);
    }

    fn point_at(d: [i64; 2]) -> BTreeMap<[i64; 2], f64> {
        prior(d, false)
    }

    fn p_of(s: &Displacements, d: [i64; 2]) -> f64 {
        s.iter().find(|x| x.0 == d).map_or(0.0, |x| x.1)
    }

    #[test]
    fn unseen_actions_fall_back_to_the_prior() {
        let counts: BTreeMap<[i64; 2], usize> = BTreeMap::new();
        assert_eq!(
            smooth(&counts, &point_at([1, -1]), Some(7)).unwrap(),
            vec![([1, -1], 1.0)]
        );
        // Spread: half on the nominal outcome, the rest over its 3 x 3 block.
        let spread = smooth(&counts, &prior([1, 0], true), Some(0)).unwrap();
        assert_eq!(spread.len(), 9);
        assert_eq!(spread[0].0, [1, 0]);
        assert!((spread[0].1 - (0.5 + 0.5 / 9.0)).abs() < 1e-15);
        assert!((p_of(&spread, [2, -1]) - 0.5 / 9.0).abs() < 1e-15);
        // Seen: (C + 2 P0) / (N + 2), every seen outcome kept.
        let counts: BTreeMap<[i64; 2], usize> = [([1, 0], 600), ([2, 0], 397), ([3, 0], 1)]
            .into_iter()
            .collect();
        let s = smooth(&counts, &point_at([1, 0]), Some(0)).unwrap();
        assert_eq!(s.len(), 3);
        assert!((p_of(&s, [1, 0]) - 602.0 / 1000.0).abs() < 1e-15);
        assert!((p_of(&s, [2, 0]) - 397.0 / 1000.0).abs() < 1e-15);
        assert!((p_of(&s, [3, 0]) - 1.0 / 1000.0).abs() < 1e-15);
    }

    #[test]
    fn counts_are_shared_with_their_mirror_images() {
        // East (heading 0): (1, 1) and (1, -1) are images. One seen, its
        // image never: the count is shared, so both have 50 of 602.
        let counts: BTreeMap<[i64; 2], usize> =
            [([1, 0], 500), ([1, 1], 100)].into_iter().collect();
        let s = smooth(&counts, &point_at([1, 0]), Some(0)).unwrap();
        assert!((p_of(&s, [1, 1]) - 50.0 / 602.0).abs() < 1e-15);
        assert!((p_of(&s, [1, -1]) - 50.0 / 602.0).abs() < 1e-15);
        assert!((p_of(&s, [1, 0]) - 502.0 / 602.0).abs() < 1e-15);
        // The images across each heading's line.
        assert_eq!(mirror([2, 1], Some(1)), [1, 2]);
        assert_eq!(mirror([0, 1], Some(2)), [0, 1]);
        assert_eq!(mirror([1, 0], Some(2)), [-1, 0]);
        assert_eq!(mirror([1, 0], Some(3)), [0, -1]);
        assert_eq!(mirror([1, 2], None), [1, 2]);
        // Every mirror is an involution that fixes the heading's direction.
        for k in 0..8 {
            let h = nominal_move(k);
            assert_eq!(mirror(h, Some(k)), h);
            for d in [[1, 0], [2, -1], [0, 3], [-1, -2]] {
                assert_eq!(mirror(mirror(d, Some(k)), Some(k)), d);
            }
        }
    }

    #[test]
    fn counted_factors_are_small_and_sum_to_one() {
        let grid = Grid { n: 9 };
        let spec = DataSpec {
            expert_walker: 6,
            expert_stander: 6,
            ..DataSpec::paper(3)
        };
        let d = generate(&spec, &grid, false).unwrap();
        let counts = count(&grid, &d).unwrap();
        assert_eq!(counts.robot_pairs.iter().sum::<usize>(), 12 * 29);
        for dist in counts.robot.iter().chain(&counts.person) {
            assert!((dist.iter().map(|x| x.1).sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // Every move reaches its whole 3 x 3 block around the nominal
        // displacement, symmetrically about its heading.
        for a in 0..STOP {
            let n = nominal_move(a);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let d = [n[0] + dx, n[1] + dy];
                    let p = p_of(&counts.robot[a], d);
                    assert!(p > 0.0, "action {a}, {d:?}");
                    assert_eq!(p, p_of(&counts.robot[a], mirror(d, Some(a))));
                }
            }
        }
        assert_eq!(counts.robot[STOP], vec![([0, 0], 1.0)]);
        // A stander never moves.
        assert_eq!(counts.person[0], vec![([0, 0], 1.0)]);
        let t = transition(&grid, &counts).unwrap();
        assert_eq!(t.n_states(), grid.n_states());
        let [c, p] = t.factor_states();
        assert_eq!((c, p), (81, 81 * 16));
        // Validated factors: every row sums to one (checked on build); the
        // stop row of a corner cell stays.
        assert_eq!(t.controlled().prob(0, STOP, 0), 1.0);
    }
}
