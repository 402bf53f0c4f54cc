//! MCE IRL from `(state, action)` sequences.
//!
//! A corridor of six states (action 0 left, action 1 right, deterministic),
//! one feature per state. The demonstrations walk from either end to state
//! 3 and wait there (stepping between 3 and 4); the learned reward is
//! highest at states 3 and 4, where they spend their time. The
//! sequences go in as plain `(state, action)` lists, checked against the
//! model: a step the model cannot make is an error naming it.
//!
//! `cargo run -p irl-maxent --example from_sequences`
#![allow(clippy::print_stdout)]

use irl_maxent::mdp_core::{Dataset, Features, MdpError, Support, TransitionBuilder};
use irl_maxent::{Demonstrations, LearnConfig, MaxEntIrl, Optimizer};

const S: usize = 6;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut b = TransitionBuilder::new(S, 2);
    for s in 0..S {
        b.add(s, 0, s.saturating_sub(1), 1.0)?;
        b.add(s, 1, (s + 1).min(S - 1), 1.0)?;
    }
    let t = b.build()?;
    let one_hot: Vec<Vec<u32>> = (0..S as u32).map(|s| vec![s]).collect();
    let phi = Features::sparse_binary_from_rows(Support::State, S, &one_hot)?;

    // Waiting at state 3 alternates left and right moves (3 -> 2 -> 3 ...
    // would leave it), so the demonstrations wait by stepping 3 -> 4 -> 3.
    let from_left = vec![
        (0, 1),
        (1, 1),
        (2, 1),
        (3, 1),
        (4, 0),
        (3, 1),
        (4, 0),
        (3, 1),
    ];
    let from_right = vec![
        (5, 0),
        (4, 0),
        (3, 1),
        (4, 0),
        (3, 1),
        (4, 0),
        (3, 1),
        (4, 0),
    ];
    let data = Dataset::from_state_actions(&[from_left, from_right], &t)?;
    let demos = Demonstrations::from_dataset(data, &phi, &t, 1.0)?;

    let config = LearnConfig {
        optimizer: Optimizer::Lbfgs(Default::default()),
        tolerance: 1e-6,
        l2: 0.01,
        max_iterations: 200,
        ..LearnConfig::new(8)
    };
    let fit = MaxEntIrl::new(config).fit(&t, &phi, &demos)?;
    println!("stop: {}", fit.stop);
    for (s, w) in fit.weights.iter().enumerate() {
        println!("w[{s}] = {w:+.3}");
    }

    // A sequence that jumps from state 0 to state 2 is refused.
    match Dataset::from_state_actions(&[vec![(0, 1), (2, 1)]], &t) {
        Err(e @ MdpError::ImpossibleStep { .. }) => println!("refused: {e}"),
        other => panic!("a jump must be refused, got {other:?}"),
    }
    Ok(())
}
