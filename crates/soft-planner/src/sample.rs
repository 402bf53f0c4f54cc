//! Episodes drawn from a policy in a model: seeded, one random stream per
//! episode, so the same seed gives the same episodes on any thread count.

use mdp_core::{Dynamics, MdpError, Par, StartDistribution};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::{PlannerError, Policy, Result};

/// `n` episodes of a policy's horizon `h`, stored flat: episode `i`'s
/// states `s_0 .. s_h` (the state reached after the last action included)
/// at `states[i * (h + 1) ..]`, its actions `a_0 .. a_{h-1}` at
/// `actions[i * h ..]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Episodes {
    /// Number of episodes.
    pub n: usize,
    /// Actions per episode.
    pub horizon: usize,
    /// `n * (horizon + 1)` states.
    pub states: Vec<u32>,
    /// `n * horizon` actions.
    pub actions: Vec<u32>,
}

/// Index of the entry of `probs` a uniform draw `u` in `[0, 1)` falls on:
/// the first `i` with `u < probs[0] + ... + probs[i]`, or the last entry
/// if rounding leaves the sum at or below `u`.
pub fn draw_index(probs: &[f64], u: f64) -> usize {
    let mut acc = 0.0;
    for (i, &p) in probs.iter().enumerate() {
        acc += p;
        if u < acc {
            return i;
        }
    }
    probs.len().saturating_sub(1)
}

/// Draws an action index from `probs` with one uniform draw of `rng`.
pub fn draw<R: Rng + ?Sized>(probs: &[f64], rng: &mut R) -> usize {
    draw_index(probs, rng.random())
}

impl Policy {
    /// Samples `n` episodes of the policy's horizon in `dynamics`: the
    /// first state drawn from `start`, then at each step an action from
    /// `pi_t(. | s)` and a successor from the model.
    ///
    /// Episode `i` uses its own ChaCha8 stream (`seed`, stream `i`): its
    /// draws are the same whichever episodes run on which thread.
    ///
    /// # Errors
    /// [`PlannerError::Model`] with [`MdpError::Length`] when the policy
    /// or `start` does not have the model's size.
    pub fn sample<D: Dynamics + ?Sized>(
        &self,
        dynamics: &D,
        start: &StartDistribution,
        n: usize,
        seed: u64,
        par: Par,
    ) -> Result<Episodes> {
        let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
        if self.n_states() != s_n || self.n_actions() != a_n {
            return Err(PlannerError::Model(MdpError::Length {
                what: "the policy's states x actions",
                expected: s_n * a_n,
                found: self.n_states() * self.n_actions(),
            }));
        }
        if start.n_states() != s_n {
            return Err(PlannerError::Model(MdpError::Length {
                what: "the start distribution",
                expected: s_n,
                found: start.n_states(),
            }));
        }
        let h = self.horizon();
        // The start distribution's support with cumulative masses, so that
        // a start is one binary search however many states there are.
        let (support, cumulative): (Vec<u32>, Vec<f64>) = {
            let mut acc = 0.0;
            start
                .probs()
                .iter()
                .enumerate()
                .filter(|(_, &p)| p > 0.0)
                .map(|(s, &p)| {
                    acc += p;
                    (s as u32, acc)
                })
                .unzip()
        };
        let states_len = mdp_core::checked_len("the sampled states", &[n, h + 1])?;
        let actions_len = mdp_core::checked_len("the sampled actions", &[n, h])?;
        let mut states = zeros(states_len, "the sampled states")?;
        let mut actions = zeros(actions_len, "the sampled actions")?;
        let one = |(i, (ss, aa)): (usize, (&mut [u32], &mut [u32]))| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(i as u64);
            let u: f64 = rng.random();
            let k = cumulative
                .partition_point(|&c| c <= u)
                .min(support.len() - 1);
            let mut s = support[k] as usize;
            for t in 0..h {
                let a = draw(&self.at(t)[s * a_n..(s + 1) * a_n], &mut rng);
                ss[t] = s as u32;
                aa[t] = a as u32;
                s = dynamics.sample_next(s, a, &mut rng);
            }
            ss[h] = s as u32;
        };
        // A policy has at least one step, so every episode has an action.
        let work: Vec<(&mut [u32], &mut [u32])> = states
            .chunks_mut(h + 1)
            .zip(actions.chunks_mut(h))
            .collect();
        match par {
            Par::Seq => work.into_iter().enumerate().for_each(one),
            Par::Rayon => work.into_par_iter().enumerate().for_each(one),
        }
        Ok(Episodes {
            n,
            horizon: h,
            states,
            actions,
        })
    }
}

/// `n` zeros, or [`MdpError::TooLarge`] naming `what` when the allocator
/// cannot provide them.
fn zeros(n: usize, what: &'static str) -> Result<Vec<u32>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| MdpError::TooLarge {
        what,
        size: format!("{n} u32 values ({} bytes)", (n as u128) * 4),
    })?;
    v.resize(n, 0);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PlanSpec, SoftPlanner};
    use mdp_core::{Reward, TransitionBuilder};

    /// Two states; action 0 stays, action 1 moves to the other state with
    /// probability 0.7 (else stays).
    fn model() -> mdp_core::Transition {
        let mut b = TransitionBuilder::new(2, 2);
        for s in 0..2 {
            b.add(s, 0, s, 1.0).unwrap();
            b.add(s, 1, 1 - s, 0.7).unwrap().add(s, 1, s, 0.3).unwrap();
        }
        b.build().unwrap()
    }

    #[test]
    fn draw_index_takes_the_entry_the_draw_falls_on() {
        let p = [0.25, 0.0, 0.5, 0.25];
        assert_eq!(draw_index(&p, 0.0), 0);
        assert_eq!(draw_index(&p, 0.2499), 0);
        assert_eq!(draw_index(&p, 0.25), 2);
        assert_eq!(draw_index(&p, 0.7499), 2);
        assert_eq!(draw_index(&p, 0.75), 3);
        // Rounding that leaves the sum below the draw: the last entry.
        assert_eq!(draw_index(&[0.3, 0.3], 0.9), 1);
    }

    #[test]
    fn episodes_follow_the_model_and_agree_with_its_visitation() {
        let t = model();
        // Uniform policy (zero reward), 4 steps, start in state 0.
        let pi = SoftPlanner::new(PlanSpec::time_indexed(4), Par::Seq)
            .plan(&t, &Reward::per_state_action(vec![0.0; 4]))
            .unwrap();
        let start = StartDistribution::from_states(&[0], 2).unwrap();
        let n = 40_000;
        let ep = pi.sample(&t, &start, n, 7, Par::Rayon).unwrap();
        assert_eq!((ep.states.len(), ep.actions.len()), (n * 5, n * 4));
        // P(s_t = 1) by hand: each step moves with probability 1/2 * 0.7 =
        // 0.35 whatever the state, so P(s_t = 1) = (1 - 0.3^t) / 2.
        for t_ in 0..=4 {
            let ones = (0..n).filter(|&i| ep.states[i * 5 + t_] == 1).count();
            let expected = (1.0 - 0.3f64.powi(t_ as i32)) / 2.0;
            let sd = (expected * (1.0 - expected) / n as f64).sqrt();
            let got = ones as f64 / n as f64;
            assert!(
                (got - expected).abs() < 5.0 * sd + 1e-12,
                "t {t_}: {got} vs {expected}"
            );
        }
        // Every step is possible in the model.
        for i in 0..n {
            for k in 0..4 {
                let (s, a, s2) = (
                    ep.states[i * 5 + k],
                    ep.actions[i * 4 + k],
                    ep.states[i * 5 + k + 1],
                );
                assert!(a == 1 || s == s2, "action 0 stays");
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_episodes_on_any_thread_count() {
        let t = model();
        let pi = SoftPlanner::new(PlanSpec::time_indexed(6), Par::Seq)
            .plan(&t, &Reward::per_state_action(vec![0.0, 0.1, 0.2, -0.3]))
            .unwrap();
        let start = StartDistribution::new(vec![0.4, 0.6], 2).unwrap();
        let seq = pi.sample(&t, &start, 500, 3, Par::Seq).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let par = pool.install(|| pi.sample(&t, &start, 500, 3, Par::Rayon).unwrap());
        assert_eq!(seq, par);
        // Episode i does not depend on how many episodes are drawn.
        let fewer = pi.sample(&t, &start, 10, 3, Par::Seq).unwrap();
        assert_eq!(fewer.states[..], seq.states[..10 * 7]);
        assert_ne!(pi.sample(&t, &start, 500, 4, Par::Seq).unwrap(), seq);
    }

    #[test]
    fn a_start_of_the_wrong_size_is_an_error() {
        let t = model();
        let pi = SoftPlanner::new(PlanSpec::time_indexed(2), Par::Seq)
            .plan(&t, &Reward::per_state_action(vec![0.0; 4]))
            .unwrap();
        let start = StartDistribution::uniform(3);
        let e = pi.sample(&t, &start, 5, 0, Par::Seq).unwrap_err();
        assert!(e.to_string().contains("start distribution"), "{e}");
    }
}
