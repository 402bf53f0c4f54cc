//! IRLF with Adam on FrozenLake 8x8 (slippery, holes and goal absorbing,
//! one-hot state features, h = 60) from 5 successes and 20 falls into a
//! hole: at Adam's default step IRLF does at least as well as MCE IRL on
//! the successes alone (at either of Adam's scales), and the failure of a slow `w^D` (an absolute Adam
//! step of 0.1, or a fixed step of 0.01), where eq. (38) comes to reward the
//! holes, is reproduced.

use irl_maxent::{Adam, Demonstrations, LearnConfig, MaxEntIrl, OnFailure, Optimizer, Returned};
use irlf::{Failures, Irlf, IrlfConfig, Lambda};
use mdp_core::{
    Dataset, Dynamics, Features, Par, Support, Trajectory, Transition, TransitionBuilder,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use soft_planner::{PlanSpec, Policy, SoftPlanner};

const MAP: [&str; 8] = [
    "SFFFFFFF", "FFFFFFFF", "FFFHFFFF", "FFFFFHFF", "FFFHFFFF", "FHHFFFHF", "FHFFHFHF", "FFFHFFFG",
];

fn cell(s: usize) -> u8 {
    MAP[s / 8].as_bytes()[s % 8]
}

fn lake() -> (Transition, Features) {
    let mut b = TransitionBuilder::new(64, 4);
    // Actions: left, down, right, up; the move goes the intended way or
    // either perpendicular one, each with probability 1/3.
    let step = |s: usize, a: usize| -> usize {
        let (r, c) = ((s / 8) as i64, (s % 8) as i64);
        let (r2, c2) = match a {
            0 => (r, c - 1),
            1 => (r + 1, c),
            2 => (r, c + 1),
            _ => (r - 1, c),
        };
        if (0..8).contains(&r2) && (0..8).contains(&c2) {
            (r2 * 8 + c2) as usize
        } else {
            s
        }
    };
    for s in 0..64 {
        for a in 0..4 {
            if matches!(cell(s), b'H' | b'G') {
                b.add(s, a, s, 1.0).unwrap();
                continue;
            }
            let mut p = std::collections::BTreeMap::new();
            for d in [(a + 3) % 4, a, (a + 1) % 4] {
                *p.entry(step(s, d)).or_insert(0.0) += 1.0 / 3.0;
            }
            for (s2, q) in p {
                b.add(s, a, s2, q).unwrap();
            }
        }
    }
    let mut values = vec![0.0; 64 * 64];
    for s in 0..64 {
        values[s * 64 + s] = 1.0;
    }
    (
        b.build().unwrap(),
        Features::dense(Support::State, 64, 64, values).unwrap(),
    )
}

fn plan(t: &Transition, phi: &Features, w: &[f64], h: usize) -> Policy {
    SoftPlanner::new(PlanSpec::time_indexed(h), Par::Seq)
        .plan(t, &phi.reward(w))
        .unwrap()
}

/// Probability of ending in the goal and in a hole from state 0.
fn outcome(t: &Transition, pi: &Policy) -> (f64, f64) {
    let mut d = vec![0.0; 64];
    d[0] = 1.0;
    for step in 0..pi.horizon() {
        let mut next = vec![0.0; 64];
        for s in 0..64 {
            for a in 0..4 {
                let m = d[s] * pi.prob(step, s, a);
                let (idx, val) = t.row(s, a);
                for (s2, p) in idx.iter().zip(val) {
                    next[*s2 as usize] += m * p;
                }
            }
        }
        d = next;
    }
    let goal = d[63];
    let hole = (0..64).filter(|&s| cell(s) == b'H').map(|s| d[s]).sum();
    (goal, hole)
}

fn sample(t: &Transition, pi: &Policy, rng: &mut ChaCha8Rng) -> Trajectory {
    let (mut ss, mut aa) = (vec![], vec![]);
    let mut s = 0usize;
    for step in 0..pi.horizon() {
        let u: f64 = rng.random();
        let mut acc = 0.0;
        let mut a = 3;
        for b in 0..4 {
            acc += pi.prob(step, s, b);
            if u < acc {
                a = b;
                break;
            }
        }
        ss.push(s as u32);
        aa.push(a as u32);
        s = t.sample_next(s, a, rng);
    }
    Trajectory::new(ss, aa)
}

/// Five successes and twenty falls into a hole, sampled from a mediocre
/// expert (soft-optimal for +3 in the goal and -3 in the holes) from the
/// start cell.
fn demonstrations(t: &Transition, phi: &Features, seed: u64) -> (Demonstrations, Demonstrations) {
    let mut w = vec![0.0; 64];
    for (s, x) in w.iter_mut().enumerate() {
        *x = match cell(s) {
            b'G' => 3.0,
            b'H' => -3.0,
            _ => 0.0,
        };
    }
    let expert = plan(t, phi, &w, H);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut succ, mut fail) = (vec![], vec![]);
    while succ.len() < 5 || fail.len() < 20 {
        let tr = sample(t, &expert, &mut rng);
        let end = *tr.states.last().unwrap() as usize;
        if end == 63 && succ.len() < 5 {
            succ.push(tr);
        } else if cell(end) == b'H' && fail.len() < 20 {
            fail.push(tr);
        }
    }
    let d = Demonstrations::from_dataset(Dataset::new(succ, 64, 4).unwrap(), phi, t, 1.0).unwrap();
    let f = Demonstrations::from_dataset(Dataset::new(fail, 64, 4).unwrap(), phi, t, 1.0).unwrap();
    (d, f)
}

const H: usize = 60;

fn lambdas() -> [Lambda; 2] {
    [
        Lambda::Fixed(1.0 / 0.9),
        Lambda::Annealed {
            initial: 5.0,
            decay: 0.96,
            min: 1.0 / 0.7,
        },
    ]
}

fn learn(optimizer: Optimizer, learning_rate: f64) -> LearnConfig {
    LearnConfig {
        optimizer,
        learning_rate,
        max_iterations: 100,
        tolerance: 0.0,
        par: Par::Seq,
        ..LearnConfig::new(H)
    }
}

fn mean_over_holes(w: &[f64]) -> f64 {
    let holes: Vec<usize> = (0..64).filter(|&s| cell(s) == b'H').collect();
    holes.iter().map(|&s| w[s]).sum::<f64>() / holes.len() as f64
}

#[test]
fn irlf_with_adam_at_its_default_step_does_at_least_as_well_as_mce_irl_on_the_successes() {
    let (t, phi) = lake();
    for seed in 1..=3 {
        let (d, f) = demonstrations(&t, &phi, seed);
        let config = learn(Optimizer::Adam(Adam::default()), 0.1);
        // MCE IRL at its default (absolute) Adam step and at IRLF's
        // (relative) one: IRLF must do at least as well as the better.
        let irl_goal = [Adam::default(), Adam::relative(0.1)]
            .map(|a| {
                let irl = MaxEntIrl::new(learn(Optimizer::Adam(a), 0.1))
                    .fit(&t, &phi, &d)
                    .unwrap();
                outcome(&t, &irl.policy).0
            })
            .into_iter()
            .fold(0.0f64, f64::max);
        for lambda in lambdas() {
            let fit = Irlf::new(IrlfConfig {
                learn: config.clone(),
                lambda,
            })
            .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))
            .unwrap();
            let (goal, hole) = outcome(&t, &fit.policy);
            assert!(
                goal >= irl_goal - 1e-3,
                "seed {seed}, {lambda}: goal {goal} (hole {hole}) < MCE IRL's {irl_goal}; {}",
                fit.stop
            );
            // w^F penalises the holes.
            assert!(mean_over_holes(fit.weights_failure.as_ref().unwrap()) < 0.0);
        }
    }
}

#[test]
fn a_slow_w_d_lets_eq_38_reward_the_holes_under_adam_and_the_fixed_step_alike() {
    // An absolute Adam step of 0.1 (0.1 per weight per iteration, where the
    // first gradient is 18) and a fixed step of 0.01 both leave w^D near
    // zero while eq. (38) follows the policy into the holes.
    let (t, phi) = lake();
    let (d, f) = demonstrations(&t, &phi, 1);
    for config in [
        learn(Optimizer::Adam(Adam::absolute(0.1)), 0.1),
        learn(Optimizer::Fixed, 0.01),
    ] {
        for lambda in lambdas() {
            let mut c = config.clone();
            c.returned = Returned::Last;
            c.on_failure = OnFailure::Continue;
            let fit = Irlf::new(IrlfConfig { learn: c, lambda })
                .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))
                .unwrap();
            let (goal, hole) = outcome(&t, &fit.policy);
            let wf = mean_over_holes(fit.weights_failure.as_ref().unwrap());
            assert!(goal < 0.02 && hole > 0.8, "{goal} {hole}");
            assert!(wf > 0.0, "w^F rewards the holes: {wf}");
        }
    }
    // A step that moves w^D as fast as the paper's (0.08) does not.
    let fit = Irlf::new(IrlfConfig {
        learn: learn(Optimizer::Fixed, 0.08),
        lambda: lambdas()[0],
    })
    .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))
    .unwrap();
    assert!(outcome(&t, &fit.policy).0 > 0.2);
}

/// The step sweep behind docs/optimizers.md's "Choosing an optimizer": IRLF and MCE IRL
/// at each step, 100 iterations read at the last (as the paper's protocol
/// does), at the defaults (the best iterate, stopping on a failure), and at
/// the defaults with an L2 penalty of 0.01.
/// Writes `target/tmp/frozen_lake_steps.md`; `cargo test -p irlf --test
/// frozen_lake -- --ignored`.
#[test]
#[ignore = "a measurement: writes target/tmp/frozen_lake_steps.md"]
fn step_sweep() {
    use std::fmt::Write;
    let (t, phi) = lake();
    let mut table = String::from(
        "| optimizer | read | lambda | MCE IRL goal | IRLF goal | IRLF hole | mean w^F on holes | IRLF stop |\n|---|---|---|---|---|---|---|---|\n",
    );
    let mut configs: Vec<Optimizer> = [0.01, 0.03, 0.08, 0.3].map(|_| Optimizer::Fixed).to_vec();
    let steps = [0.01, 0.03, 0.08, 0.3];
    configs.extend([0.1, 0.3, 1.0, 3.0].map(|s| Optimizer::Adam(Adam::absolute(s))));
    configs.extend([0.03, 0.1, 0.3].map(|s| Optimizer::Adam(Adam::relative(s))));
    let (d, f) = demonstrations(&t, &phi, 1);
    for (i, optimizer) in configs.into_iter().enumerate() {
        let lr = if i < 4 { steps[i] } else { 0.1 };
        for mode in ["last of 100", "best, stop on failure", "best, l2 0.01"] {
            let mut c = learn(optimizer, lr);
            if mode == "last of 100" {
                c.returned = Returned::Last;
                c.on_failure = OnFailure::Continue;
            }
            if mode == "best, l2 0.01" {
                c.l2 = 0.01;
            }
            let irl = MaxEntIrl::new(c.clone()).fit(&t, &phi, &d).unwrap();
            for lambda in lambdas() {
                let fit = Irlf::new(IrlfConfig {
                    learn: c.clone(),
                    lambda,
                })
                .fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))
                .unwrap();
                let (goal, hole) = outcome(&t, &fit.policy);
                let name = match optimizer {
                    Optimizer::Fixed => format!("fixed {lr}"),
                    o => o.to_string(),
                };
                writeln!(
                    table,
                    "| {name} | {mode} | {lambda} | {:.3} | {goal:.3} | {hole:.3} | {:.2} | {} (returned {}) |",
                    outcome(&t, &irl.policy).0,
                    mean_over_holes(fit.weights_failure.as_ref().unwrap()),
                    fit.stop.name(),
                    fit.returned_iteration
                )
                .unwrap();
            }
        }
    }
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("frozen_lake_steps.md"), table).unwrap();
}
