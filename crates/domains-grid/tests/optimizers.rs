//! The optimizers on the gridworld's contrasting scenario (D's expert,
//! `reach_avoid`, from 50 start states; exact expert expectations, so the
//! dual's optimum has mismatch 0).
//!
//! The gridworld's dual is badly conditioned: the paper's step 0.08 leaves a
//! mismatch of 1.5e-4 after 20,000 iterations (step 1.0, about the largest
//! that converges, 4e-6 after 5,000), and a mismatch of 1e-8 still leaves
//! the policies of L-BFGS, Adam and the fixed step up to 1.3e-5 apart in
//! rarely visited states (L-BFGS against Adam: 6.6e-6 over all `(t, s)`,
//! 5.4e-6 over the 14,750 of 46,875 that the starts reach, and at most
//! 4.9e-9 once weighted by the probability `D_t(s)` of being there). The
//! tests therefore run to a mismatch of 1e-10, where they agree within
//! 1e-6; the fixed step's run to it takes about a minute and is the ignored
//! test.

use domains_grid::{weights, Grid, HORIZON};
use feature_expect::{feature_expectations, ForwardPass};
use irl_maxent::{Adam, Demonstrations, Fit, Lbfgs, LearnConfig, MaxEntIrl, Optimizer, StopReason};
use mdp_core::{Mdp, Par, StartDistribution};
use soft_planner::{PlanSpec, SoftPlanner};

const TOL: f64 = 1e-10;

fn setup() -> (Mdp, Demonstrations) {
    let mdp = Grid::default().build().unwrap();
    let (t, phi) = (mdp.transition(), mdp.features());
    let states: Vec<u32> = (0..50u32).map(|i| (i * 61) % 3125).collect();
    let start = StartDistribution::from_states(&states, 3125).unwrap();
    let w_star = weights("reach_avoid", 5).unwrap();
    let pi = SoftPlanner::new(PlanSpec::time_indexed(HORIZON), Par::Rayon)
        .plan(t, &phi.reward(&w_star))
        .unwrap();
    let occ = ForwardPass::new(Par::Rayon)
        .occupancy(t, &pi, &[&start], 1.0)
        .unwrap();
    let mu = feature_expectations(&occ, phi, Par::Rayon)
        .unwrap()
        .remove(0);
    let demos = Demonstrations::from_expectations(mu, start, phi).unwrap();
    (mdp, demos)
}

fn fit(mdp: &Mdp, demos: &Demonstrations, optimizer: Optimizer, step: f64, n: usize) -> Fit {
    let config = LearnConfig {
        learning_rate: step,
        optimizer,
        max_iterations: n,
        tolerance: TOL,
        ..LearnConfig::new(HORIZON)
    };
    let f = MaxEntIrl::new(config)
        .fit(mdp.transition(), mdp.features(), demos)
        .unwrap();
    assert!(
        matches!(f.stop, StopReason::Converged { .. }),
        "{optimizer}: {:?} after {} iterates",
        f.stop,
        f.history.len()
    );
    f
}

fn max_pi_difference(a: &Fit, b: &Fit) -> f64 {
    a.policy
        .probs()
        .iter()
        .zip(b.policy.probs())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn adam_and_lbfgs_reach_the_same_policy_on_the_gridworld() {
    // The rewards they reach differ along the features' null directions
    // (each block of four one-hot features sums to one), the policy does not.
    let (mdp, demos) = setup();
    let lbfgs = fit(&mdp, &demos, Optimizer::Lbfgs(Lbfgs::default()), 0.1, 1000);
    let adam = Optimizer::Adam(Adam {
        step: 0.5,
        ..Adam::default()
    });
    let adam = fit(&mdp, &demos, adam, 0.1, 10_000);
    let d = max_pi_difference(&lbfgs, &adam);
    assert!(d < 1e-6, "max |pi difference| {d:e}");
    for pair in lbfgs.history.windows(2) {
        let (a, b) = (pair[0].dual, pair[1].dual);
        assert!(b <= a + 1e-10 * a.abs().max(1.0), "{a} -> {b}");
    }
}

#[test]
#[ignore = "the fixed step needs about a minute at step 1.0; run with --ignored"]
fn the_fixed_step_reaches_the_lbfgs_policy_on_the_gridworld() {
    let (mdp, demos) = setup();
    let lbfgs = fit(&mdp, &demos, Optimizer::Lbfgs(Lbfgs::default()), 0.1, 1000);
    let fixed = fit(&mdp, &demos, Optimizer::Fixed, 1.0, 200_000);
    let d = max_pi_difference(&lbfgs, &fixed);
    assert!(d < 1e-6, "max |pi difference| {d:e}");
}
