//! # domains-factory
//!
//! The Factory benchmark of section 4.2 of Shiarlis, Messias & Whiteson
//! (AAMAS 2016), after Dearden & Boutilier (1997), as specified in the
//! repository's `docs/domains/factory.md`: 9 binary state variables (512 states),
//! 10 actions, rewards over 5 propositions (Table 1).
//!
//! The dynamics are written as data, not per-state code: each action is a
//! list of [`Rule`]s (a precondition, a conjunction of bit literals, and a
//! list of [`Outcome`]s, an effect with a raw weight), so the table of the
//! specification can be checked line by line against [`rules`]. The first
//! rule whose precondition holds applies; each outcome's effect is applied to
//! a copy of the state; outcomes that reach the same successor are merged
//! (weights added for [`FactoryVariant::Canonical`], the later weight kept
//! for [`FactoryVariant::Prototype2015`], as the authors' 2015 code did), and
//! the result is divided by its total.
//!
//! [`Factory`] is the section's reproduction as an
//! [`irlf_experiment::domain::Domain`]: the protocol, the claims judged on paired
//! runs and Figure 5 as data.
//!
//! Sits above `irlf-experiment` (domains are at the top of the stack).
//!
//! `examples/reproduce.rs` runs the reproduction from code and prints its
//! claims (`cargo run --release -p domains-factory --example reproduce`).
//!
//! ## Example
//! ```
//! use domains_factory::{build, outcomes, FactoryVariant, Action, W_D};
//!
//! let mdp = build(FactoryVariant::Canonical)?;
//! assert_eq!((mdp.n_states(), mdp.n_actions(), mdp.transition().nnz()), (512, 10, 7872));
//! // Glue with both parts shaped joins with probability 0.35 + 0.35.
//! let shaped = (1 << 2) | (1 << 3);
//! let joined: f64 = outcomes(FactoryVariant::Canonical, shaped, Action::Glue)
//!     .iter().filter(|(s, _)| s & (1 << 8) != 0).map(|(_, p)| p).sum();
//! assert!((joined - 0.7).abs() < 1e-12);
//! assert_eq!(W_D, [0.1, 0.1, 0.2, 0.2, 0.4]);
//! # Ok::<(), mdp_core::MdpError>(())
//! ```

mod reproduction;

pub use reproduction::{claims, Factory, ReproductionError, PAPER_BETA, PAPER_SAMPLED};

use mdp_core::{Features, Mdp, Result, Support, TransitionBuilder};
use serde::{Deserialize, Serialize};

/// Number of state variables.
pub const N_BITS: usize = 9;
/// Number of states, `2^9`.
pub const N_STATES: usize = 1 << N_BITS;
/// Number of actions.
pub const N_ACTIONS: usize = 10;

/// Bit positions of the state variables: `s = sum_i b_i << i`.
pub mod bit {
    /// Part A is clean.
    pub const A_CLEAN: u8 = 0;
    /// Part B is clean.
    pub const B_CLEAN: u8 = 1;
    /// Part A is shaped.
    pub const A_SHAPED: u8 = 2;
    /// Part B is shaped.
    pub const B_SHAPED: u8 = 3;
    /// Part A is painted.
    pub const A_PAINTED: u8 = 4;
    /// Part B is painted.
    pub const B_PAINTED: u8 = 5;
    /// Part A is drilled.
    pub const A_DRILLED: u8 = 6;
    /// Part B is drilled.
    pub const B_DRILLED: u8 = 7;
    /// The parts are joined.
    pub const JOINED: u8 = 8;
}

/// The ten actions, in index order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Action {
    /// Paint part A.
    PaintA = 0,
    /// Paint part B.
    PaintB = 1,
    /// Shape part A.
    ShapeA = 2,
    /// Shape part B.
    ShapeB = 3,
    /// Drill part A.
    DrillA = 4,
    /// Drill part B.
    DrillB = 5,
    /// Wash part A.
    WashA = 6,
    /// Wash part B.
    WashB = 7,
    /// Bolt the parts together.
    Bolt = 8,
    /// Glue the parts together.
    Glue = 9,
}

impl Action {
    /// All actions in index order.
    pub const ALL: [Action; N_ACTIONS] = [
        Action::PaintA,
        Action::PaintB,
        Action::ShapeA,
        Action::ShapeB,
        Action::DrillA,
        Action::DrillB,
        Action::WashA,
        Action::WashB,
        Action::Bolt,
        Action::Glue,
    ];
}

/// Which specification to build.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum FactoryVariant {
    /// The specification with the prototype's bugs fixed (section 7 of the spec).
    #[default]
    Canonical,
    /// The authors' 2015 prototype: PaintA lists its success twice and has no
    /// dirt outcome, repeated successors keep the later weight, and Glue's
    /// spill branch tests only A's shape.
    Prototype2015,
}

/// A bit literal: `(bit, value)`.
pub type Literal = (u8, bool);

/// An outcome: set these bits, with this raw weight.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Bits set by the effect (others keep their values); empty is "none".
    pub effect: Vec<Literal>,
    /// Raw weight, normalised after merging.
    pub weight: f64,
}

/// A precondition (all literals hold; empty means always) and its outcomes.
#[derive(Clone, Debug, PartialEq)]
pub struct Rule {
    /// Conjunction of literals.
    pub precondition: Vec<Literal>,
    /// Outcomes in the specification's order.
    pub outcomes: Vec<Outcome>,
}

fn o(effect: &[Literal], weight: f64) -> Outcome {
    Outcome {
        effect: effect.to_vec(),
        weight,
    }
}

fn rule(precondition: &[Literal], outcomes: Vec<Outcome>) -> Rule {
    Rule {
        precondition: precondition.to_vec(),
        outcomes,
    }
}

/// The rules of `action`, tried in order (the last has an empty
/// precondition, "otherwise"). Transcribed from the table of section 3 of
/// the specification.
pub fn rules(variant: FactoryVariant, action: Action) -> Vec<Rule> {
    use bit::*;
    // (clean, shaped, painted, drilled) bits of a part.
    let part = |b: bool| {
        if b {
            (B_CLEAN, B_SHAPED, B_PAINTED, B_DRILLED)
        } else {
            (A_CLEAN, A_SHAPED, A_PAINTED, A_DRILLED)
        }
    };
    let proto = variant == FactoryVariant::Prototype2015;
    match action {
        Action::PaintA | Action::PaintB => {
            let (c, _, p, _) = part(action == Action::PaintB);
            let success = if proto && action == Action::PaintA {
                // The prototype listed the success outcome where the dirt outcome belongs.
                vec![o(&[(p, true)], 0.75), o(&[(p, true)], 0.25), o(&[], 0.05)]
            } else {
                vec![o(&[(p, true)], 0.75), o(&[(c, false)], 0.25), o(&[], 0.05)]
            };
            vec![rule(&[(c, true)], success), rule(&[], vec![o(&[], 1.0)])]
        }
        Action::ShapeA | Action::ShapeB => {
            let (c, sh, p, d) = part(action == Action::ShapeB);
            vec![
                rule(
                    &[(JOINED, false)],
                    vec![
                        o(&[(sh, true), (p, false)], 0.8),
                        o(&[(sh, false), (p, false), (c, false), (d, false)], 0.1),
                        o(&[(p, false)], 0.1),
                    ],
                ),
                rule(&[], vec![o(&[(sh, true), (p, false)], 1.0)]),
            ]
        }
        Action::DrillA | Action::DrillB => {
            let (_, _, _, d) = part(action == Action::DrillB);
            vec![
                rule(&[(JOINED, false)], vec![o(&[(d, true)], 0.9), o(&[], 0.1)]),
                rule(&[], vec![o(&[], 1.0)]),
            ]
        }
        Action::WashA | Action::WashB => {
            let (c, _, _, _) = part(action == Action::WashB);
            vec![rule(&[], vec![o(&[(c, true)], 0.9), o(&[], 0.1)])]
        }
        Action::Bolt => vec![
            rule(
                &[
                    (A_SHAPED, true),
                    (B_SHAPED, true),
                    (A_DRILLED, true),
                    (B_DRILLED, true),
                ],
                vec![o(&[(JOINED, true)], 0.8), o(&[], 0.2)],
            ),
            rule(&[], vec![o(&[], 1.0)]),
        ],
        Action::Glue => {
            let join = vec![
                o(&[(JOINED, true), (A_CLEAN, false), (B_CLEAN, false)], 0.35),
                o(&[(JOINED, true)], 0.35),
                o(&[(A_CLEAN, false), (B_CLEAN, false)], 0.15),
                o(&[], 0.15),
            ];
            let spill = vec![o(&[(A_CLEAN, false), (B_CLEAN, false)], 0.5), o(&[], 0.5)];
            if proto {
                vec![
                    rule(&[(A_SHAPED, true), (B_SHAPED, true)], join),
                    rule(&[(A_SHAPED, false)], spill),
                    rule(&[], vec![o(&[], 1.0)]),
                ]
            } else {
                vec![
                    rule(&[(A_SHAPED, true), (B_SHAPED, true)], join),
                    rule(&[], spill),
                ]
            }
        }
    }
}

fn holds(state: usize, lits: &[Literal]) -> bool {
    lits.iter().all(|&(b, v)| ((state >> b) & 1 == 1) == v)
}

fn apply(state: usize, lits: &[Literal]) -> usize {
    lits.iter().fold(
        state,
        |s, &(b, v)| if v { s | (1 << b) } else { s & !(1 << b) },
    )
}

/// The successor distribution of `(state, action)`: the merged and
/// normalised outcomes of the first applicable rule, sorted by successor.
///
/// # Panics
/// If `state >= 512` (a caller bug).
#[track_caller]
pub fn outcomes(variant: FactoryVariant, state: usize, action: Action) -> Vec<(usize, f64)> {
    assert!(state < N_STATES, "state {state} out of range");
    let rs = rules(variant, action);
    let r = rs
        .iter()
        .find(|r| holds(state, &r.precondition))
        .expect("the last rule always applies");
    let mut merged: Vec<(usize, f64)> = Vec::new();
    for out in &r.outcomes {
        let next = apply(state, &out.effect);
        match merged.iter_mut().find(|(s, _)| *s == next) {
            Some(entry) => match variant {
                FactoryVariant::Canonical => entry.1 += out.weight,
                FactoryVariant::Prototype2015 => entry.1 = out.weight,
            },
            None => merged.push((next, out.weight)),
        }
    }
    let total: f64 = merged.iter().map(|(_, w)| w).sum();
    for entry in &mut merged {
        entry.1 /= total;
    }
    merged.sort_by_key(|(s, _)| *s);
    merged
}

/// The 5 rewarded propositions, in feature order.
pub const FEATURE_BITS: [u8; 5] = [
    bit::A_CLEAN,
    bit::B_CLEAN,
    bit::A_PAINTED,
    bit::B_PAINTED,
    bit::JOINED,
];
/// Feature names, in order.
pub const FEATURE_NAMES: [&str; 5] = ["AClean", "BClean", "APainted", "BPainted", "Joined"];
/// `w^D*` of Table 1 (the benchmark's additive rewards).
pub const W_D: [f64; 5] = [0.1, 0.1, 0.2, 0.2, 0.4];
/// `w^F*` of Table 1.
pub const W_F: [f64; 5] = [1.0, -0.1, 0.4, 0.0, -2.0];

/// The binary state features `phi(s) = (AClean, BClean, APainted, BPainted, Joined)`.
///
/// # Errors
/// None in practice (the map is valid by construction).
pub fn features() -> Result<Features> {
    let rows: Vec<Vec<u32>> = (0..N_STATES)
        .map(|s| {
            (0..5u32)
                .filter(|&k| (s >> FEATURE_BITS[k as usize]) & 1 == 1)
                .collect()
        })
        .collect();
    Features::sparse_binary_from_rows(Support::State, 5, &rows)
}

/// The Factory MDP of `variant` with its features.
///
/// # Errors
/// None in practice: the model is validated by `mdp-core` like any other.
pub fn build(variant: FactoryVariant) -> Result<Mdp> {
    let mut b = TransitionBuilder::new(N_STATES, N_ACTIONS);
    for s in 0..N_STATES {
        for a in Action::ALL {
            for (next, p) in outcomes(variant, s, a) {
                b.add(s, a as usize, next, p)?;
            }
        }
    }
    Mdp::new(b.build()?, features()?)
}

/// Protocol defaults of section 5 of the specification.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Defaults;

impl Defaults {
    /// Horizon `h = 15`.
    pub const HORIZON: usize = 15;
    /// 15 runs.
    pub const RUNS: usize = 15;
    /// 30 iterations.
    pub const ITERATIONS: usize = 30;
    /// 5 training initial states for D and for F.
    pub const TRAIN_STATES: usize = 5;
    /// 100 test initial states.
    pub const TEST_STATES: usize = 100;
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
