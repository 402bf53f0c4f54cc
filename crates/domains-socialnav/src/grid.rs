//! The discretisation (`docs/domains/socialnav.md`, section 2): square cells over the arena for the
//! robot and the person, and the person's mode.
//!
//! A state is `s = r * n_P + p` with the robot cell `r = rx * n + ry` and the
//! person state `p = (px * n + py) * 16 + m`, `m = k + 8 * standing`; on the
//! 15 x 15 grid this is the specification's `s = (((rx*15+ry)*15+px)*15+py)*16+m`, and
//! it is the state numbering of [`mdp_core::FactoredTransition`].

use serde::Serialize;

use crate::sim::{dist, World, ARENA, TARGET};

/// Radius of the target region, metres: a cell is in `R_T` when its centre
/// lies within this distance of the target.
pub const TARGET_RADIUS: f64 = 0.5;

/// Person modes: 8 headings, walking or standing.
pub const MODES: usize = 16;

/// An `n x n` grid of square cells of side `5 / n` m over the arena.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Grid {
    /// Cells per side.
    pub n: usize,
}

impl Grid {
    /// The specification's grid: 15 x 15 cells of 1/3 m.
    pub const FULL: Grid = Grid { n: 15 };

    /// Side of a cell, metres.
    pub fn cell_size(&self) -> f64 {
        ARENA / self.n as f64
    }

    /// `cell(x) = min(n - 1, floor(n x / 5))` (0 for a negative `x`).
    pub fn cell(&self, x: f64) -> usize {
        let c = (x * self.n as f64 / ARENA).floor();
        if c <= 0.0 {
            0
        } else {
            (c as usize).min(self.n - 1)
        }
    }

    /// Centre of cell index `i` along one axis, metres.
    pub fn centre(&self, i: usize) -> f64 {
        (i as f64 + 0.5) * self.cell_size()
    }

    /// Robot cells `n_R = n^2`.
    pub fn n_robot(&self) -> usize {
        self.n * self.n
    }

    /// Person states `n_P = n^2 * 16`.
    pub fn n_person(&self) -> usize {
        self.n * self.n * MODES
    }

    /// States `n_R * n_P`.
    pub fn n_states(&self) -> usize {
        self.n_robot() * self.n_person()
    }

    /// The robot cell `r = rx * n + ry` of a position.
    pub fn robot_cell(&self, pos: [f64; 2]) -> usize {
        self.cell(pos[0]) * self.n + self.cell(pos[1])
    }

    /// The person state `(px * n + py) * 16 + m`.
    pub fn person_state(&self, pos: [f64; 2], mode: usize) -> usize {
        (self.cell(pos[0]) * self.n + self.cell(pos[1])) * MODES + mode
    }

    /// The state of a world.
    pub fn state(&self, w: &World) -> usize {
        self.robot_cell(w.robot) * self.n_person()
            + self.person_state(w.person.pos, w.person.mode())
    }

    /// `(rx, ry, px, py, m)` of a state.
    pub fn decode(&self, s: usize) -> (usize, usize, usize, usize, usize) {
        let (r, p) = (s / self.n_person(), s % self.n_person());
        let m = p % MODES;
        let pc = p / MODES;
        (r / self.n, r % self.n, pc / self.n, pc % self.n, m)
    }

    /// Centre of robot cell `r`.
    pub fn robot_centre(&self, r: usize) -> [f64; 2] {
        [self.centre(r / self.n), self.centre(r % self.n)]
    }

    /// The cell holding the target.
    pub fn target_cell(&self) -> usize {
        self.robot_cell(TARGET)
    }

    /// Whether robot cell `r` is in the target region `R_T`: its centre lies
    /// within [`TARGET_RADIUS`] of the target, or it holds the target. On
    /// 15 x 15 cells of 1/3 m this is the 3 x 3 block centred on the target's
    /// cell (diagonal neighbours' centres are 0.47 m away); on a grid whose
    /// neighbouring centres are farther than 0.5 m, the target's cell alone.
    ///
    /// "At the target" means this everywhere: the expert's stopping rule,
    /// feature B7, the data statistics and every reach metric.
    pub fn in_target_region(&self, r: usize) -> bool {
        r == self.target_cell() || dist(self.robot_centre(r), TARGET) <= TARGET_RADIUS
    }

    /// Whether a robot at `pos` is in the target region (its cell is).
    pub fn at_target(&self, pos: [f64; 2]) -> bool {
        self.in_target_region(self.robot_cell(pos))
    }

    /// The cells of the target region, increasing.
    pub fn target_region(&self) -> Vec<usize> {
        (0..self.n_robot())
            .filter(|&r| self.in_target_region(r))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Person;

    #[test]
    fn cells_of_positions() {
        let g = Grid::FULL;
        assert_eq!(g.cell(0.0), 0);
        assert_eq!(g.cell(0.3333), 0);
        assert_eq!(g.cell(1.0 / 3.0 + 1e-9), 1);
        assert_eq!(g.cell(4.99), 14);
        assert_eq!(g.cell(5.0), 14);
        assert_eq!(g.cell(-0.1), 0);
        assert_eq!(g.target_cell(), 12 * 15 + 7);
        assert!((g.robot_centre(g.target_cell())[0] - TARGET[0]).abs() < 1e-12);
        assert_eq!(g.n_states(), 810_000);
    }

    #[test]
    fn the_target_region_is_the_block_on_15_and_the_cell_on_9() {
        let g = Grid::FULL;
        let (tx, ty) = (12, 7);
        let mut block: Vec<usize> = (tx - 1..=tx + 1)
            .flat_map(|x| (ty - 1..=ty + 1).map(move |y| x * 15 + y))
            .collect();
        block.sort_unstable();
        assert_eq!(g.target_region(), block);
        assert!(g.at_target([4.45, 2.2]));
        assert!(!g.at_target([3.5, 2.5]));
        let q = Grid { n: 9 };
        assert_eq!(q.target_region(), vec![q.target_cell()]);
        let tiny = Grid { n: 3 };
        assert_eq!(tiny.target_region(), vec![tiny.target_cell()]);
    }

    #[test]
    fn state_numbering_is_the_spec_s() {
        let g = Grid::FULL;
        let w = World {
            robot: [1.1, 4.0],
            person: Person {
                pos: [2.9, 0.2],
                heading: 3,
                walking: false,
                speed: 0.0,
            },
        };
        let (rx, ry, px, py, m) = (3, 12, 8, 0, 11);
        assert_eq!(g.state(&w), (((rx * 15 + ry) * 15 + px) * 15 + py) * 16 + m);
        assert_eq!(g.decode(g.state(&w)), (rx, ry, px, py, m));
    }
}
