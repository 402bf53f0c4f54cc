//! IRLF from successful and failed demonstrations, beside MCE IRL on the
//! successes alone.
//!
//! A corridor of seven states (action 0 left, action 1 right, each
//! succeeding with probability 0.9); every run starts in the middle. The
//! successes walk right to the end; the failures walk left into the other
//! end. Both learners see the same successes; IRLF also sees the failures
//! and learns `w^F` by eq. (38), whose reward pushes the policy away from
//! where the failures went. Printed: each learner's planning weights and
//! its policy's probability of moving right in the middle at the first step.
//!
//! `cargo run -p irlf --example successes_and_failures`
#![allow(clippy::print_stdout)]

use irlf::prelude::*;

const S: usize = 7;
const H: usize = 6;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut b = TransitionBuilder::new(S, 2);
    for s in 0..S {
        let (left, right) = (s.saturating_sub(1), (s + 1).min(S - 1));
        b.add(s, 0, left, 0.9)?.add(s, 0, right, 0.1)?;
        b.add(s, 1, right, 0.9)?.add(s, 1, left, 0.1)?;
    }
    let t = b.build()?;
    let one_hot: Vec<Vec<u32>> = (0..S as u32).map(|s| vec![s]).collect();
    let phi = Features::sparse_binary_from_rows(Support::State, S, &one_hot)?;

    // Episodes as an environment records them: the states (and the one
    // after the last action) and the actions.
    let success = (vec![3, 4, 5, 6, 6, 6, 6], vec![1, 1, 1, 1, 1, 1]);
    let slip = (vec![3, 2, 3, 4, 5, 6, 6], vec![1, 1, 1, 1, 1, 1]);
    let failure = (vec![3, 2, 1, 0, 0, 0, 0], vec![0, 0, 0, 0, 0, 0]);
    let d =
        Demonstrations::from_dataset(Dataset::from_episodes(&[success, slip], &t)?, &phi, &t, 1.0)?;
    let f = Demonstrations::from_dataset(Dataset::from_episodes(&[failure], &t)?, &phi, &t, 1.0)?;

    let learn = LearnConfig {
        max_iterations: 40,
        ..LearnConfig::new(H)
    };
    let mce = MaxEntIrl::new(learn.clone()).fit(&t, &phi, &d)?;
    let irlf = Irlf::new(IrlfConfig {
        learn,
        lambda: Lambda::Annealed {
            initial: 5.0,
            decay: 0.9,
            min: 1.0,
        },
    })
    .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))?;

    let planner = SoftPlanner::new(PlanSpec::time_indexed(H), Par::Seq);
    let w_irlf: Vec<f64> = match &irlf.weights_failure {
        Some(w_f) => irlf.weights.iter().zip(w_f).map(|(a, b)| a + b).collect(),
        None => irlf.weights.clone(),
    };
    for (name, w, stop) in [
        ("MCE IRL", &mce.weights, &mce.stop),
        ("IRLF", &w_irlf, &irlf.stop),
    ] {
        let pi = planner.plan(&t, &phi.reward(w))?;
        let right = pi.try_prob(0, 3, 1).expect("state 3, action 1");
        let shown: Vec<String> = w.iter().map(|x| format!("{x:+.2}")).collect();
        println!(
            "{name:8} w = [{}]  P(right | middle) = {right:.3}  ({stop})",
            shown.join(", ")
        );
    }
    Ok(())
}
