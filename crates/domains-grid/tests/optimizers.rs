//! The optimizers on the gridworld's contrasting scenario (D's expert,
//! `reach_avoid`, from 50 start states; exact expert expectations, so the
//! dual's optimum has mismatch 0).
//!
//! The gridworld's dual is badly conditioned: the paper's step 0.08 leaves a
//! mismatch of 1.5e-4 after 20,000 iterations (step 1.0, about the largest
//! that converges, 4e-6 after 5,000). At a mismatch of 1e-8 the rewards
//! L-BFGS and Adam reach still differ along directions that only rarely
//! visited states feel: their policies are up to 6.6e-6 apart over all
//! `(t, s)`, but the probability that their trajectories from the starts
//! ever part is below 1e-6. The tests assert that at 1e-8, and the max-norm
//! agreement within 1e-6 with a long fixed-step run (step 1.0) at a
//! mismatch of 1e-10.

use domains_grid::{weights, Grid, HORIZON};
use irl_maxent::{Adam, Demonstrations, Fit, Lbfgs, LearnConfig, MaxEntIrl, Optimizer, StopReason};
use mdp_core::{Mdp, Par, StartDistribution};
use soft_planner::PlanSpec;

fn setup() -> (Mdp, Demonstrations) {
    let mdp = Grid::default().build().unwrap();
    let (t, phi) = (mdp.transition(), mdp.features());
    let states: Vec<u32> = (0..50u32).map(|i| (i * 61) % 3125).collect();
    let start = StartDistribution::from_states(&states, 3125).unwrap();
    let w_star = weights("reach_avoid", 5).unwrap();
    let spec = PlanSpec::time_indexed(HORIZON);
    let mu = feature_expect::of_weights(t, phi, &w_star, spec, &start, Par::Rayon).unwrap();
    let demos = Demonstrations::from_expectations(mu, start, phi).unwrap();
    (mdp, demos)
}

fn fit(
    mdp: &Mdp,
    demos: &Demonstrations,
    optimizer: Optimizer,
    step: f64,
    n: usize,
    tol: f64,
) -> Fit {
    let config = LearnConfig {
        learning_rate: step,
        optimizer,
        max_iterations: n,
        tolerance: tol,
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

/// An upper bound on the probability that trajectories of `a`'s and `b`'s
/// policies from `start` part within the horizon: coupled to act alike
/// while they can, they part at `(t, s)` with probability at most the total
/// variation between `pi_t(. | s)` and `pi'_t(. | s)`, and reach `(t, s)`
/// unparted with at most `D_t(s)` under `a`'s policy. The visitation is
/// pushed here row by row, apart from the forward pass.
fn parting_probability(mdp: &Mdp, start: &StartDistribution, a: &Fit, b: &Fit) -> f64 {
    let t = mdp.transition();
    let (n, a_n) = (t.n_states(), t.n_actions());
    let mut d = start.probs().to_vec();
    let mut next = vec![0.0; n];
    let mut bound = 0.0;
    for step in 0..a.policy.horizon() {
        let (pa, pb) = (a.policy.at(step), b.policy.at(step));
        next.iter_mut().for_each(|x| *x = 0.0);
        for s in (0..n).filter(|&s| d[s] > 0.0) {
            let row = s * a_n..(s + 1) * a_n;
            let tv: f64 = pa[row.clone()]
                .iter()
                .zip(&pb[row.clone()])
                .map(|(x, y)| (x - y).abs())
                .sum::<f64>()
                / 2.0;
            bound += d[s] * tv;
            for (act, &p) in pa[row].iter().enumerate() {
                let (succ, prob) = t.row(s, act);
                for (&s2, &q) in succ.iter().zip(prob) {
                    next[s2 as usize] += d[s] * p * q;
                }
            }
        }
        std::mem::swap(&mut d, &mut next);
        let total: f64 = d.iter().sum();
        assert!(
            (total - 1.0).abs() < 1e-12,
            "visitation at {step} sums to {total}"
        );
    }
    bound
}

#[test]
#[ignore = "a long fixed-step run (about 40 s): CI runs it in release with --ignored"]
fn adam_lbfgs_and_a_long_fixed_step_run_reach_the_same_policy_on_the_gridworld() {
    // The rewards they reach differ along the features' null directions
    // (each block of four one-hot features sums to one), the policy does not.
    let (mdp, demos) = setup();
    let adam = Optimizer::Adam(Adam::absolute(0.5));
    let lbfgs = Optimizer::Lbfgs(Lbfgs::default());
    for tol in [1e-8, 1e-10] {
        let l = fit(&mdp, &demos, lbfgs, 0.1, 1000, tol);
        let a = fit(&mdp, &demos, adam, 0.1, 10_000, tol);
        let parting = parting_probability(&mdp, demos.start(), &l, &a);
        assert!(parting < 1e-6, "mismatch {tol:e}: parting {parting:e}");
        for pair in l.history.windows(2) {
            let (a, b) = (pair[0].dual, pair[1].dual);
            assert!(b <= a + 1e-10 * a.abs().max(1.0), "{a} -> {b}");
        }
        if tol == 1e-10 {
            let fixed = fit(&mdp, &demos, Optimizer::Fixed, 1.0, 200_000, tol);
            for (what, f) in [("L-BFGS", &l), ("Adam", &a)] {
                let d = max_pi_difference(f, &fixed);
                assert!(d < 1e-6, "{what}: max |pi difference| {d:e}");
            }
        }
    }
}
