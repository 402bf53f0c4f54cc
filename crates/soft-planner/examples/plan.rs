//! Plan with soft value iteration (eq. 18) and read the policy.
//!
//! A 5 x 5 grid, four moves that succeed with probability 0.9, a reward of
//! 1 in the far corner and -0.1 elsewhere. The time-indexed policy of the
//! first step is printed as each cell's most likely move and its
//! probability, then the soft value of the start cell.
//!
//! `cargo run -p soft-planner --example plan`
#![allow(clippy::print_stdout)]

use mdp_core::{Par, Reward, TransitionBuilder};
use soft_planner::{PlanSpec, SoftPlanner};

const N: usize = 5;
const MOVES: [(isize, isize, char); 4] = [(0, -1, '^'), (1, 0, '>'), (0, 1, 'v'), (-1, 0, '<')];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cell = |x: usize, y: usize| y * N + x;
    let mut b = TransitionBuilder::new(N * N, MOVES.len());
    for y in 0..N {
        for x in 0..N {
            for (a, &(dx, dy, _)) in MOVES.iter().enumerate() {
                let nx = (x as isize + dx).clamp(0, N as isize - 1) as usize;
                let ny = (y as isize + dy).clamp(0, N as isize - 1) as usize;
                b.add(cell(x, y), a, cell(nx, ny), 0.9)?;
                b.add(cell(x, y), a, cell(x, y), 0.1)?; // repeats are merged
            }
        }
    }
    let t = b.build()?;
    let mut r = vec![-0.1; N * N];
    r[cell(N - 1, N - 1)] = 1.0;
    let pi =
        SoftPlanner::new(PlanSpec::time_indexed(12), Par::Rayon).plan(&t, &Reward::per_state(r))?;

    for y in 0..N {
        let mut line = String::new();
        for x in 0..N {
            let probs = pi.try_actions(0, cell(x, y)).expect("a state of the grid");
            let (a, p) =
                probs.iter().enumerate().fold(
                    (0, 0.0),
                    |best, (a, &p)| if p > best.1 { (a, p) } else { best },
                );
            line.push_str(&format!(" {}{:.2}", MOVES[a].2, p));
        }
        println!("{line}");
    }
    println!("V_1(start) = {:.3}", pi.start_values()[cell(0, 0)]);
    assert_eq!(pi.try_prob(0, N * N, 0), None, "no such state");
    Ok(())
}
