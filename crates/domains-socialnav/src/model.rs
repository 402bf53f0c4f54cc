//! The factored transition counted from D (spec section 4):
//! `T(s' | s, a) = P_R(dr | a) * P_P(dp, m' | m)`.
//!
//! - `P_R`: robot cell displacements counted per action over the pairs of
//!   D, applied at every cell with the successor clamped into the grid.
//! - `P_P`: person displacements pooled over three classes (standing, axis
//!   walker, diagonal walker), rotated into the heading frame (axis walkers
//!   to heading 0, diagonal walkers to heading 1; rotations by multiples of
//!   90 degrees are exact on the grid), with the decisions in which the
//!   walker turned at a wall skipped. The bounce is exact in the model: an
//!   outcome that would leave the grid keeps the cell and turns the walker
//!   by 180 degrees.
//! - Smoothing `P = (C + 2 P0) / (N + 2)` with the nominal prior `P0` (the
//!   robot moves `(round(cos), round(sin))` of its heading or stays for
//!   stop; a walker advances one cell, a stander stays); outcomes below
//!   0.02 dropped, the 4 most likely kept, renormalised. An action never
//!   seen in D therefore gets `P0`.

use std::collections::BTreeMap;

use mdp_core::{FactoredTransition, TransitionBuilder};
use serde::Serialize;

use crate::generate::Run;
use crate::grid::{Grid, MODES};
use crate::sim::{unit, N_ACTIONS, STOP};
use crate::Error;

/// Outcomes below this probability are dropped.
pub const DROP_BELOW: f64 = 0.02;
/// At most this many outcomes per factor row.
pub const MAX_OUTCOMES: usize = 4;
/// Weight of the prior in the smoothing (pseudo-counts).
pub const PRIOR_WEIGHT: f64 = 2.0;

/// A distribution over cell displacements.
pub type Displacements = Vec<([i64; 2], f64)>;

/// The person classes pooled by the counts.
pub const PERSON_CLASSES: [&str; 3] = ["standing", "axis_walker", "diagonal_walker"];

/// The counted and smoothed factor distributions, with their counts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Counts {
    /// `P_R(dr | a)` per action.
    pub robot: Vec<Displacements>,
    /// Pairs counted per action.
    pub robot_pairs: Vec<usize>,
    /// `P_P(dp | class)` in the class's canonical heading frame.
    pub person: Vec<Displacements>,
    /// Pairs counted per class.
    pub person_pairs: Vec<usize>,
    /// Walker decisions skipped because the walker turned at a wall.
    pub bounces_skipped: usize,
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

/// `(C + 2 P0) / (N + 2)`, drop below 0.02, keep the top 4, renormalise.
fn smooth(counts: &BTreeMap<[i64; 2], usize>, prior: [i64; 2]) -> Result<Displacements, Error> {
    let n: usize = counts.values().sum();
    let mut all: BTreeMap<[i64; 2], f64> = counts.iter().map(|(&d, &c)| (d, c as f64)).collect();
    *all.entry(prior).or_insert(0.0) += PRIOR_WEIGHT;
    let total = n as f64 + PRIOR_WEIGHT;
    let mut v: Displacements = all
        .into_iter()
        .map(|(d, c)| (d, c / total))
        .filter(|&(_, p)| p >= DROP_BELOW)
        .collect();
    // Most likely first; equal probabilities in displacement order.
    v.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    v.truncate(MAX_OUTCOMES);
    let sum: f64 = v.iter().map(|x| x.1).sum();
    for x in &mut v {
        x.1 /= sum;
    }
    let check: f64 = v.iter().map(|x| x.1).sum();
    if v.is_empty() || (check - 1.0).abs() > 1e-12 {
        return Err(Error::Model(format!(
            "a smoothed displacement distribution sums to {check} (prior {prior:?})"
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
/// `t + 1 < h`, of the runs in D.
///
/// # Errors
/// [`Error::EmptyData`] for no runs.
pub fn count(grid: &Grid, d: &[Run]) -> Result<Counts, Error> {
    if d.is_empty() {
        return Err(Error::EmptyData { set: "D" });
    }
    let cell = |p: [f64; 2]| [grid.cell(p[0]) as i64, grid.cell(p[1]) as i64];
    let mut robot = vec![BTreeMap::new(); N_ACTIONS];
    let mut person = vec![BTreeMap::new(); 3];
    let mut bounces_skipped = 0;
    for run in d {
        for t in 0..run.actions.len().saturating_sub(1) {
            let (w0, w1) = (&run.worlds[t], &run.worlds[t + 1]);
            let (a, b) = (cell(w0.robot), cell(w1.robot));
            *robot[run.actions[t]]
                .entry([b[0] - a[0], b[1] - a[1]])
                .or_insert(0) += 1;
            if run.bounced[t] || w0.person.mode() != w1.person.mode() {
                bounces_skipped += 1;
                continue;
            }
            let (a, b) = (cell(w0.person.pos), cell(w1.person.pos));
            let (class, q) = class_of(w0.person.mode());
            let canon = rotate([b[0] - a[0], b[1] - a[1]], (4 - q) % 4);
            *person[class].entry(canon).or_insert(0) += 1;
        }
    }
    let pairs = |m: &Vec<BTreeMap<[i64; 2], usize>>| -> Vec<usize> {
        m.iter().map(|c| c.values().sum()).collect()
    };
    let person_prior = [[0, 0], [1, 0], [1, 1]];
    Ok(Counts {
        robot_pairs: pairs(&robot),
        person_pairs: pairs(&person),
        robot: robot
            .iter()
            .enumerate()
            .map(|(a, c)| smooth(c, nominal_move(a)))
            .collect::<Result<_, _>>()?,
        person: person
            .iter()
            .zip(person_prior)
            .map(|(c, p)| smooth(c, p))
            .collect::<Result<_, _>>()?,
        bounces_skipped,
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
                    let to = if inside(x, y) {
                        ((x * n + y) as usize) * MODES + m
                    } else {
                        // The walker turns at the wall and keeps its cell.
                        let turned = if m < 8 { (m + 4) % 8 } else { m };
                        ((px * n + py) as usize) * MODES + turned
                    };
                    pp.add(from, 0, to, p)?;
                }
            }
        }
    }
    Ok(FactoredTransition::new(c.build()?, pp.build()?)?)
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

    #[test]
    fn unseen_actions_fall_back_to_the_prior() {
        let counts: BTreeMap<[i64; 2], usize> = BTreeMap::new();
        assert_eq!(smooth(&counts, [1, -1]).unwrap(), vec![([1, -1], 1.0)]);
        // Seen: (C + 2 P0) / (N + 2), the rare outcome dropped.
        let counts: BTreeMap<[i64; 2], usize> = [([1, 0], 60), ([2, 0], 37), ([0, 0], 1)]
            .into_iter()
            .collect();
        let s = smooth(&counts, [1, 0]).unwrap();
        assert_eq!(s.len(), 2);
        let p1 = 62.0 / 100.0;
        let p2 = 37.0 / 100.0;
        assert!((s[0].1 - p1 / (p1 + p2)).abs() < 1e-15);
        assert!((s[1].1 - p2 / (p1 + p2)).abs() < 1e-15);
    }

    #[test]
    fn counted_factors_are_small_and_sum_to_one() {
        let grid = Grid { n: 9 };
        let spec = DataSpec {
            expert_walker: 6,
            expert_stander: 6,
            ..DataSpec::paper(3)
        };
        let d = generate(&spec, false).unwrap();
        let counts = count(&grid, &d).unwrap();
        assert_eq!(counts.robot_pairs.iter().sum::<usize>(), 12 * 29);
        for dist in counts.robot.iter().chain(&counts.person) {
            assert!(dist.len() <= MAX_OUTCOMES);
            assert!((dist.iter().map(|x| x.1).sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // A stander never moves.
        assert_eq!(counts.person[0], vec![([0, 0], 1.0)]);
        let t = transition(&grid, &counts).unwrap();
        assert_eq!(t.n_states(), grid.n_states());
        let [c, p] = t.factor_states();
        assert_eq!((c, p), (81, 81 * 16));
        for row in 0..c * N_ACTIONS {
            let (idx, _) = t.controlled().row(row / N_ACTIONS, row % N_ACTIONS);
            assert!(idx.len() <= MAX_OUTCOMES);
        }
        // Validated factors: every row sums to one (checked on build); the
        // stop row of a corner cell stays.
        assert_eq!(t.controlled().prob(0, STOP, 0), 1.0);
    }
}
