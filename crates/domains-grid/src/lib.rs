//! # domains-grid
//!
//! The simulated social-navigation domain of section 4.1 of Shiarlis,
//! Messias & Whiteson (AAMAS 2016): a robot on an `n x n` grid (default 5)
//! reaches a fixed target while an obstacle moves along a fixed direction,
//! reappearing on the opposite side when it crosses an edge. The
//! repository's `docs/domains/grid.md` specifies it.
//!
//! - State: robot `(x_r, y_r)`, obstacle `(x_o, y_o)`, obstacle motion
//!   `m` in {stopped, +x, -x, +y, -y}, indexed
//!   `s = x_r + n y_r + n^2 x_o + n^3 y_o + n^4 m` (3125 states for `n = 5`).
//! - Actions {stay, +x, -x, +y, -y} (numbered like the motions). The robot
//!   moves one cell or stays if the move would leave the grid; the obstacle
//!   moves one cell per step along its motion and wraps around; its motion
//!   never changes. Deterministic.
//! - Features (per state, binary, `4n`): one-hot of `|x_r - x_t|`,
//!   `|y_r - y_t|`, `|x_r - x_o|`, `|y_r - y_o|`, in that order.
//! - Ground truth: [`weights`] for `reach_avoid`, `collide`, `reach` and
//!   `collide_reach`; the three [`SCENARIOS`] pair them as (D, F).
//! - [`GridDomain`]: the section's reproduction as an
//!   [`irlf_experiment::domain::Domain`] (both [`Preset`]s, Figure 3's sweep over
//!   D's initial states, Figure 4's reward maps, the claims judged on paired
//!   runs, Figures 2-4 as data).
//!
//! ## Example
//! ```
//! use domains_grid::{Grid, State};
//! let g = Grid::default();
//! let mdp = g.build()?;
//! assert_eq!((mdp.n_states(), mdp.n_actions(), mdp.features().n_features()), (3125, 5, 20));
//! // Robot at (4, 0) moving +x stays put; the obstacle at (4, 2) moving +x wraps to (0, 2).
//! let s = g.encode(State { robot: (4, 0), obstacle: (4, 2), motion: 1 });
//! let next = g.step(s, 1);
//! assert_eq!(g.decode(next), State { robot: (4, 0), obstacle: (0, 2), motion: 1 });
//! # Ok::<(), mdp_core::MdpError>(())
//! ```

mod reproduction;

pub use reproduction::{protocol, GridDomain, GridError, Preset};

use mdp_core::{Features, Mdp, MdpError, Result, Support, TransitionBuilder};
use serde::{Deserialize, Serialize};

/// Actions and motions, in index order: stay, +x, -x, +y, -y.
pub const MOVES: [(i64, i64); 5] = [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)];
/// Action names.
pub const ACTION_NAMES: [&str; 5] = ["stay", "+x", "-x", "+y", "-y"];

/// A decoded state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct State {
    /// Robot cell `(x, y)`.
    pub robot: (usize, usize),
    /// Obstacle cell `(x, y)`.
    pub obstacle: (usize, usize),
    /// Obstacle motion, an index into [`MOVES`] (0 = stopped).
    pub motion: usize,
}

/// The grid: size and target.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Grid {
    /// Cells per side.
    pub size: usize,
    /// Target cell.
    pub target: (usize, usize),
}

impl Default for Grid {
    /// The paper's 5 x 5 grid with the target at (4, 4).
    fn default() -> Self {
        Grid {
            size: 5,
            target: (4, 4),
        }
    }
}

impl Grid {
    /// Number of states, `5 n^4`.
    pub fn n_states(&self) -> usize {
        5 * self.size.pow(4)
    }

    /// Number of features, `4 n`.
    pub fn n_features(&self) -> usize {
        4 * self.size
    }

    /// `s = x_r + n y_r + n^2 x_o + n^3 y_o + n^4 m`.
    ///
    /// # Panics
    /// On coordinates or motion out of range (a caller bug).
    #[track_caller]
    pub fn encode(&self, st: State) -> usize {
        let n = self.size;
        assert!(
            st.robot.0 < n
                && st.robot.1 < n
                && st.obstacle.0 < n
                && st.obstacle.1 < n
                && st.motion < 5
        );
        st.robot.0 + n * (st.robot.1 + n * (st.obstacle.0 + n * (st.obstacle.1 + n * st.motion)))
    }

    /// The inverse of [`Grid::encode`].
    pub fn decode(&self, s: usize) -> State {
        let n = self.size;
        State {
            robot: (s % n, (s / n) % n),
            obstacle: ((s / (n * n)) % n, (s / (n * n * n)) % n),
            motion: s / n.pow(4),
        }
    }

    /// The deterministic successor of `s` under action `a`.
    pub fn step(&self, s: usize, a: usize) -> usize {
        let n = self.size as i64;
        let st = self.decode(s);
        let (dx, dy) = MOVES[a];
        let (rx, ry) = (st.robot.0 as i64 + dx, st.robot.1 as i64 + dy);
        let robot = if (0..n).contains(&rx) && (0..n).contains(&ry) {
            (rx as usize, ry as usize)
        } else {
            st.robot
        };
        let (mx, my) = MOVES[st.motion];
        let obstacle = (
            (st.obstacle.0 as i64 + mx).rem_euclid(n) as usize,
            (st.obstacle.1 as i64 + my).rem_euclid(n) as usize,
        );
        self.encode(State {
            robot,
            obstacle,
            motion: st.motion,
        })
    }

    /// The active features of `s`: `|x_r - x_t|`, `n + |y_r - y_t|`,
    /// `2n + |x_r - x_o|`, `3n + |y_r - y_o|`.
    pub fn active_features(&self, s: usize) -> [u32; 4] {
        let n = self.size;
        let st = self.decode(s);
        let d = |a: usize, b: usize| a.abs_diff(b);
        [
            d(st.robot.0, self.target.0) as u32,
            (n + d(st.robot.1, self.target.1)) as u32,
            (2 * n + d(st.robot.0, st.obstacle.0)) as u32,
            (3 * n + d(st.robot.1, st.obstacle.1)) as u32,
        ]
    }

    /// The MDP with its sparse binary features.
    ///
    /// # Errors
    /// [`MdpError::Empty`] for a grid of size 0 or a target outside the grid.
    pub fn build(&self) -> Result<Mdp> {
        if self.size == 0 || self.target.0 >= self.size || self.target.1 >= self.size {
            return Err(MdpError::Empty {
                what: "grid (size 0 or target outside it)",
            });
        }
        let s_n = self.n_states();
        let mut b = TransitionBuilder::new(s_n, 5);
        b.reserve(s_n * 5);
        for s in 0..s_n {
            for a in 0..5 {
                b.add(s, a, self.step(s, a), 1.0)?;
            }
        }
        let rows: Vec<[u32; 4]> = (0..s_n).map(|s| self.active_features(s)).collect();
        let phi = Features::sparse_binary_from_rows(Support::State, self.n_features(), &rows)?;
        Mdp::new(b.build()?, phi)
    }
}

/// The ground-truth rewards of the three scenarios.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reward {
    /// Reach the target, avoid the obstacle.
    ReachAvoid,
    /// Collide with the obstacle.
    Collide,
    /// Reach the target.
    Reach,
    /// Collide with the obstacle and reach the target.
    CollideReach,
}

impl std::str::FromStr for Reward {
    type Err = UnknownReward;

    fn from_str(name: &str) -> std::result::Result<Self, UnknownReward> {
        Ok(match name {
            "reach_avoid" => Reward::ReachAvoid,
            "collide" => Reward::Collide,
            "reach" => Reward::Reach,
            "collide_reach" => Reward::CollideReach,
            _ => {
                return Err(UnknownReward {
                    name: name.to_string(),
                })
            }
        })
    }
}

/// A reward name that is not one of the gridworld's.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown gridworld reward `{name}` (known: reach_avoid, collide, reach, collide_reach)")]
pub struct UnknownReward {
    /// The name given.
    pub name: String,
}

/// The ground-truth weight vectors used by the authors, for a grid of `size`
/// (every feature -7 except the ones listed): `reach_avoid` (f0 = f5 = 0,
/// f10 = f15 = -10), `collide` (f10 = f15 = +1, f11 = f16 = 0), `reach`
/// (f0 = f5 = -3), `collide_reach` (f10 = f15 = -1, f11 = f16 = -7,
/// f0 = f5 = +1). Indices are for `size = 5`; in general `f(n k + i)`.
pub fn reward_weights(reward: Reward, size: usize) -> Vec<f64> {
    let n = size;
    let mut w = vec![-7.0; 4 * n];
    let set = |w: &mut Vec<f64>, pairs: &[(usize, f64)]| {
        for &(k, v) in pairs {
            w[k] = v;
        }
    };
    match reward {
        Reward::ReachAvoid => set(
            &mut w,
            &[(0, 0.0), (n, 0.0), (2 * n, -10.0), (3 * n, -10.0)],
        ),
        Reward::Collide => set(
            &mut w,
            &[
                (2 * n, 1.0),
                (3 * n, 1.0),
                (2 * n + 1, 0.0),
                (3 * n + 1, 0.0),
            ],
        ),
        Reward::Reach => set(&mut w, &[(0, -3.0), (n, -3.0)]),
        Reward::CollideReach => set(
            &mut w,
            &[
                (2 * n, -1.0),
                (3 * n, -1.0),
                (2 * n + 1, -7.0),
                (3 * n + 1, -7.0),
                (0, 1.0),
                (n, 1.0),
            ],
        ),
    }
    w
}

/// The weights of the reward named `name` (see [`Reward`]) for a grid of
/// `size`.
///
/// # Errors
/// [`UnknownReward`] for a name that is not one of [`Reward`]'s.
pub fn weights(name: &str, size: usize) -> std::result::Result<Vec<f64>, UnknownReward> {
    Ok(reward_weights(name.parse()?, size))
}

/// The scenarios' names, in the order of [`SCENARIOS`].
pub const SCENARIO_NAMES: [&str; 3] = ["contrasting", "overlapping", "complementary"];

/// The three scenarios as `(name, D reward, F reward)`.
pub const SCENARIOS: [(&str, &str, &str); 3] = [
    ("contrasting", "reach_avoid", "collide"),
    ("overlapping", "reach_avoid", "collide_reach"),
    ("complementary", "reach", "collide"),
];

/// Horizon of the protocol.
pub const HORIZON: usize = 15;

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
