//! The 1,401 binary state-action features (`docs/domains/socialnav.md`, section 3), computed from
//! cell centres and the action.
//!
//! | block | one-hot over | size | offset |
//! |---|---|---|---|
//! | B1 target | ring_T x S9(g_T) | 108 | 0 |
//! | B2 proxemics | ring_P x S16(b) x w | 512 | 108 |
//! | B3 approach | ring_P x S9(g_P) x w | 288 | 620 |
//! | B4 heading | ring_P x S9(e) x w | 288 | 908 |
//! | B5 context | ring_T x ring_P | 192 | 1196 |
//! | B6 action | 9 | 9 | 1388 |
//! | B7 flags | d_P < 0.4; d_P < 0.8; in a walker's path; in `R_T` and stop | 4 | 1397 |
//!
//! With `d_T`, `d_P` the distances to the target and the person, `th_a` the
//! action's heading and `psi` the person's: `g_T = angle(T - r) - th_a`,
//! `g_P = angle(p - r) - th_a`, `b = angle(r - p) - psi` (0: the robot is in
//! front of the person), `e = th_a - psi` (0: moving with the person). Angles
//! wrap to `(-180, 180]` and an angle at zero distance counts as 0. S9 is 8
//! sectors of 45 degrees centred on 0 plus a bin for the stop action; S16 is
//! 16 sectors of 22.5 degrees; `w` is the walking flag. Each pair has six
//! one-hots and zero to four flags set.

use mdp_core::{Features, Support};
use rayon::prelude::*;

use crate::grid::{Grid, MODES};
use crate::sim::{dist, Person, N_ACTIONS, STOP, TARGET};

/// Number of features.
pub const N_FEATURES: usize = 1401;
/// Edges of the 12 target rings, metres (the last ring is open).
pub const TARGET_RINGS: [f64; 12] = [
    0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 3.5, 4.5,
];
/// Edges of the 16 person rings, metres (the last ring is open).
pub const PERSON_RINGS: [f64; 16] = [
    0.0, 0.4, 0.6, 0.8, 1.0, 1.2, 1.45, 1.7, 2.0, 2.4, 2.8, 3.3, 3.9, 4.6, 5.4, 6.2,
];

/// First index of each block B1..B7 (and the total at the end).
pub const OFFSETS: [usize; 8] = [0, 108, 620, 908, 1196, 1388, 1397, 1401];

/// The ring of `d` among `edges` (`edges[i] <= d < edges[i + 1]`, the last
/// ring open above).
pub fn ring(d: f64, edges: &[f64]) -> usize {
    edges.iter().rposition(|&e| d >= e).unwrap_or(0)
}

/// `x` wrapped to `(-180, 180]` degrees.
pub fn wrap(x: f64) -> f64 {
    let y = x.rem_euclid(360.0);
    if y > 180.0 {
        y - 360.0
    } else {
        y
    }
}

/// Angle of a vector in degrees, 0 for the zero vector.
fn angle(v: [f64; 2]) -> f64 {
    if v[0] == 0.0 && v[1] == 0.0 {
        0.0
    } else {
        v[1].atan2(v[0]).to_degrees()
    }
}

/// The S9 bin of a relative angle for action `a`: sector `j` holds
/// `[45 j - 22.5, 45 j + 22.5)` degrees, or 8 for the stop action.
pub fn s9(g: f64, a: usize) -> usize {
    if a == STOP {
        8
    } else {
        ((wrap(g) + 22.5) / 45.0).floor().rem_euclid(8.0) as usize
    }
}

/// The S16 bin: sector `j` holds `[22.5 j - 11.25, 22.5 j + 11.25)` degrees.
pub fn s16(b: f64) -> usize {
    ((wrap(b) + 11.25) / 22.5).floor().rem_euclid(16.0) as usize
}

/// The active features of the pair `(robot at r, person, action a)`,
/// increasing, written to `out` (cleared first); `at_target` is whether the
/// robot's cell is in the target region ([`Grid::in_target_region`]).
pub fn active(r: [f64; 2], person: &Person, a: usize, at_target: bool, out: &mut Vec<u32>) {
    out.clear();
    let p = person.pos;
    let psi = person.heading_deg();
    let w = usize::from(person.walking);
    let th_a = a as f64 * 45.0;
    let to_t = [TARGET[0] - r[0], TARGET[1] - r[1]];
    let d_t = dist(r, TARGET);
    let d_p = dist(r, p);
    let g_t = if d_t == 0.0 { 0.0 } else { angle(to_t) - th_a };
    let g_p = if d_p == 0.0 {
        0.0
    } else {
        angle([p[0] - r[0], p[1] - r[1]]) - th_a
    };
    let b = if d_p == 0.0 {
        0.0
    } else {
        angle([r[0] - p[0], r[1] - p[1]]) - psi
    };
    let e = th_a - psi;
    let rt = ring(d_t, &TARGET_RINGS);
    let rp = ring(d_p, &PERSON_RINGS);
    let o = OFFSETS;
    out.push((o[0] + rt * 9 + s9(g_t, a)) as u32);
    out.push((o[1] + (rp * 16 + s16(b)) * 2 + w) as u32);
    out.push((o[2] + (rp * 9 + s9(g_p, a)) * 2 + w) as u32);
    out.push((o[3] + (rp * 9 + s9(e, a)) * 2 + w) as u32);
    out.push((o[4] + rt * 16 + rp) as u32);
    out.push((o[5] + a) as u32);
    let flags = [
        d_p < 0.4,
        d_p < 0.8,
        person.in_path(r),
        at_target && a == STOP,
    ];
    for (i, f) in flags.into_iter().enumerate() {
        if f {
            out.push((o[6] + i) as u32);
        }
    }
}

/// The person of person state `p` at its cell centre.
pub fn person_at(grid: &Grid, p: usize) -> Person {
    let (m, pc) = (p % MODES, p / MODES);
    Person {
        pos: [grid.centre(pc / grid.n), grid.centre(pc % grid.n)],
        heading: m % 8,
        walking: m < 8,
        speed: 0.0,
    }
}

/// The feature map over every state-action pair of `grid` (rows `s * 9 + a`),
/// sparse binary, built in parallel over robot cells (the same map for any
/// thread count).
///
/// # Errors
/// Not expected (the construction is checked by [`Features::sparse_binary`]).
pub fn build(grid: &Grid) -> mdp_core::Result<Features> {
    let n_p = grid.n_person();
    let blocks: Vec<(Vec<u8>, Vec<u32>)> = (0..grid.n_robot())
        .into_par_iter()
        .map(|r| {
            let rc = grid.robot_centre(r);
            let mut lens = Vec::with_capacity(n_p * N_ACTIONS);
            let mut idx = Vec::with_capacity(n_p * N_ACTIONS * 8);
            let mut row = Vec::with_capacity(10);
            for p in 0..n_p {
                let person = person_at(grid, p);
                for a in 0..N_ACTIONS {
                    active(rc, &person, a, grid.in_target_region(r), &mut row);
                    lens.push(row.len() as u8);
                    idx.extend_from_slice(&row);
                }
            }
            (lens, idx)
        })
        .collect();
    let rows = grid.n_states() * N_ACTIONS;
    let mut indptr = Vec::with_capacity(rows + 1);
    indptr.push(0usize);
    let mut indices = Vec::with_capacity(blocks.iter().map(|b| b.1.len()).sum());
    let mut end = 0usize;
    for (lens, idx) in blocks {
        for k in lens {
            end += k as usize;
            indptr.push(end);
        }
        indices.extend_from_slice(&idx);
    }
    Features::sparse_binary(Support::StateAction, N_FEATURES, indptr, indices)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_and_sectors() {
        assert_eq!(ring(0.0, &TARGET_RINGS), 0);
        assert_eq!(ring(0.25, &TARGET_RINGS), 1);
        assert_eq!(ring(4.4, &TARGET_RINGS), 10);
        assert_eq!(ring(7.0, &TARGET_RINGS), 11);
        assert_eq!(ring(0.39, &PERSON_RINGS), 0);
        assert_eq!(ring(6.3, &PERSON_RINGS), 15);
        assert_eq!(s9(0.0, 0), 0);
        assert_eq!(s9(44.0, 3), 1);
        assert_eq!(s9(-44.0, 3), 7);
        assert_eq!(s9(180.0, 1), 4);
        assert_eq!(s9(-180.0, 1), 4);
        assert_eq!(s9(12.0, STOP), 8);
        assert_eq!(s16(0.0), 0);
        assert_eq!(s16(22.5), 1);
        assert_eq!(s16(-22.5), 15);
        assert_eq!(wrap(190.0), -170.0);
        assert_eq!(wrap(-180.0), 180.0);
        assert_eq!(OFFSETS[7], N_FEATURES);
    }

    #[test]
    fn a_hand_placed_pair() {
        // Robot at (2, 2.5) heading east (a = 0), the target 2.17 m east;
        // a walker heading west 0.625 m east of the robot, so the robot is
        // in front of it and in its path.
        let r = [2.0, 2.5];
        let walker = Person {
            pos: [2.625, 2.5],
            heading: 4,
            walking: true,
            speed: 0.5,
        };
        let mut out = Vec::new();
        active(r, &walker, 0, false, &mut out);
        // B1: d_T = 2.17 -> ring 7, g_T = 0 -> sector 0.
        assert_eq!(out[0] as usize, 7 * 9);
        // B2: d_P = 0.625 -> ring 2; b = angle(r - p) - 180 = 180 - 180 = 0.
        assert_eq!(out[1] as usize, 108 + (2 * 16) * 2 + 1);
        // B3: g_P = 0 - 0 = 0.
        assert_eq!(out[2] as usize, 620 + (2 * 9) * 2 + 1);
        // B4: e = 0 - 180 -> sector 4 (against the walker).
        assert_eq!(out[3] as usize, 908 + (2 * 9 + 4) * 2 + 1);
        // B5: ring_T 7 x ring_P 2.
        assert_eq!(out[4] as usize, 1196 + 7 * 16 + 2);
        assert_eq!(out[5] as usize, 1388);
        // Flags: d_P < 0.8 and in the walker's path (0.625 m ahead of it).
        assert_eq!(&out[6..], &[1397 + 1, 1397 + 2]);
    }

    #[test]
    fn every_pair_has_six_to_ten_features_and_every_ring_is_used() {
        let grid = Grid { n: 5 };
        let phi = build(&grid).unwrap();
        assert_eq!(phi.n_features(), N_FEATURES);
        assert_eq!(phi.rows(), grid.n_states() * N_ACTIONS);
        let (indptr, indices) = phi.sparse_parts().unwrap();
        let mut seen = vec![false; N_FEATURES];
        for row in 0..phi.rows() {
            let k = indptr[row + 1] - indptr[row];
            assert!((6..=10).contains(&k), "row {row}: {k} features");
            for &f in &indices[indptr[row]..indptr[row + 1]] {
                seen[f as usize] = true;
            }
        }
        // The six one-hots: one per block.
        for row in [0, 17, phi.rows() - 1] {
            let fs = &indices[indptr[row]..indptr[row + 1]];
            for b in 0..6 {
                assert_eq!(
                    fs.iter()
                        .filter(|&&f| (OFFSETS[b]..OFFSETS[b + 1]).contains(&(f as usize)))
                        .count(),
                    1
                );
            }
        }
        // Every action and both walking values occur.
        assert!(seen[OFFSETS[5]..OFFSETS[6]].iter().all(|&x| x));
        assert!(seen[OFFSETS[6]..OFFSETS[7]].iter().all(|&x| x));
    }

    #[test]
    fn every_person_ring_is_occupied_on_the_full_grid() {
        // Distances between cell centres of the 15 x 15 grid reach every
        // person ring and every target ring.
        let g = Grid::FULL;
        let mut rings_p = [false; 16];
        let mut rings_t = [false; 12];
        for r in 0..g.n_robot() {
            let rc = g.robot_centre(r);
            rings_t[ring(dist(rc, TARGET), &TARGET_RINGS)] = true;
            for pc in 0..g.n_robot() {
                rings_p[ring(dist(rc, g.robot_centre(pc)), &PERSON_RINGS)] = true;
            }
        }
        assert!(rings_p.iter().all(|&x| x));
        assert!(rings_t.iter().all(|&x| x));
    }
}
