//! [`Evaluator`]: plan for a linear reward, then push start distributions
//! through the policy, reusing every buffer across iterations.

use std::sync::atomic::{AtomicUsize, Ordering};

use feature_expect::{feature_expectations, ForwardPass, Granularity, Occupancy};
use mdp_core::{Dynamics, Features, MdpError, Par, Reward, StartDistribution, Support};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

use crate::error::Result;

/// States per parallel block of the reward's assembly.
const REWARD_BLOCK: usize = 4096;

/// The inner loop of every learner: `R = sum_i phi_i . w_i`, soft value
/// iteration, then one forward pass for all start distributions.
pub struct Evaluator<'m, D: Dynamics + ?Sized> {
    dynamics: &'m D,
    planner: SoftPlanner,
    forward: ForwardPass,
    par: Par,
    policy: Policy,
    occupancy: Occupancy,
    reward: Reward,
}

impl<'m, D: Dynamics + ?Sized> Evaluator<'m, D> {
    /// A workspace for `dynamics`.
    pub fn new(dynamics: &'m D, plan: PlanSpec, par: Par, forward_chunks: usize) -> Self {
        Evaluator {
            dynamics,
            planner: SoftPlanner::new(plan, par),
            forward: ForwardPass::new(par).with_chunks(forward_chunks),
            par,
            policy: Policy::empty(),
            occupancy: Occupancy::new(),
            reward: Reward::per_state(Vec::new()),
        }
    }

    /// The model.
    pub fn dynamics(&self) -> &'m D {
        self.dynamics
    }

    /// The planning request.
    pub fn plan_spec(&self) -> &PlanSpec {
        self.planner.spec()
    }

    /// Plans for `R = sum_i phi_i . w_i` (several feature maps may add up,
    /// as IRLF's `w^D . phi^D + w^F . phi^F`).
    ///
    /// # Errors
    /// A feature map that does not fit the model, weights of the wrong
    /// length or non-finite, or the planner's error.
    pub fn plan(&mut self, terms: &[(&Features, &[f64])]) -> Result<&Policy> {
        let (s_n, a_n) = (self.dynamics.n_states(), self.dynamics.n_actions());
        let support = if terms.iter().all(|(f, _)| f.support() == Support::State) {
            Support::State
        } else {
            Support::StateAction
        };
        let rows = support.rows(s_n, a_n);
        for (f, w) in terms {
            f.check_model(s_n, a_n)?;
            f.check_weights("reward weights", w)?;
        }
        self.reward.support = support;
        // Every entry is overwritten below: only the length matters here.
        self.reward.values.resize(rows, 0.0);
        // One parallel pass: each block starts from zero and adds the terms
        // in order (a per-state term to each of its state's A entries), then
        // looks for a non-finite entry while the block is in cache.
        let block = match support {
            Support::State => REWARD_BLOCK,
            Support::StateAction => REWARD_BLOCK * a_n,
        };
        let first_bad = AtomicUsize::new(usize::MAX);
        self.par
            .for_each_block(&mut self.reward.values, block, |b, out| {
                out.fill(0.0);
                for (f, w) in terms {
                    match (f.support(), support) {
                        (Support::State, Support::StateAction) => {
                            f.add_reward_into(w, b * REWARD_BLOCK, a_n, out)
                        }
                        _ => f.add_reward_into(w, b * block, 1, out),
                    }
                }
                if let Some(i) = out.iter().position(|x| !x.is_finite()) {
                    first_bad.fetch_min(b * block + i, Ordering::Relaxed);
                }
            });
        let i = first_bad.into_inner();
        if i != usize::MAX {
            return Err(MdpError::NotFinite {
                what: "reward",
                index: i,
                value: self.reward.values[i],
            }
            .into());
        }
        self.planner
            .plan_into(self.dynamics, &self.reward, &mut self.policy)?;
        Ok(&self.policy)
    }

    /// Pushes the start distributions through the last planned policy,
    /// accumulating what `features` need (state visitation only, if every
    /// map is per state).
    ///
    /// # Errors
    /// The forward pass's error.
    pub fn push(
        &mut self,
        starts: &[&StartDistribution],
        features: &[&Features],
    ) -> Result<&Occupancy> {
        let discount = self.planner.spec().discount;
        self.forward
            .set_granularity(Granularity::for_features(features));
        self.forward.occupancy_into(
            self.dynamics,
            &self.policy,
            starts,
            discount,
            &mut self.occupancy,
        )?;
        Ok(&self.occupancy)
    }

    /// Feature expectations of every pushed distribution under `features`.
    ///
    /// # Errors
    /// A feature map that does not fit the model.
    pub fn expectations(&self, features: &Features) -> Result<Vec<Vec<f64>>> {
        Ok(feature_expectations(&self.occupancy, features, self.par)?)
    }

    /// Consumes the workspace, returning the last planned policy.
    pub fn into_policy(self) -> Policy {
        self.policy
    }

    /// The last planned policy.
    pub fn policy(&self) -> &Policy {
        &self.policy
    }

    /// The last reward planned for.
    pub fn reward(&self) -> &Reward {
        &self.reward
    }

    /// The last occupancy.
    pub fn occupancy(&self) -> &Occupancy {
        &self.occupancy
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mdp_core::SyntheticMdp;

    /// 9,000 states (three reward blocks, the last one short) and 3
    /// actions, with a per-state map and a per-state-action one.
    fn model() -> (mdp_core::Mdp, Features) {
        let mdp = SyntheticMdp::small(9_000, 3, 6, 7).build().unwrap();
        let rows: Vec<Vec<u32>> = (0..9_000 * 3)
            .map(|r| vec![(r % 5) as u32, 5 + (r % 2) as u32])
            .collect();
        let sa = Features::sparse_binary_from_rows(Support::StateAction, 7, &rows).unwrap();
        (mdp, sa)
    }

    #[test]
    fn the_planned_reward_is_the_terms_added_in_order_bit_for_bit() {
        let (mdp, sa) = model();
        let state = mdp.features();
        let w_state: Vec<f64> = (0..state.n_features())
            .map(|k| 0.1 * k as f64 - 0.23)
            .collect();
        let w_sa: Vec<f64> = (0..7).map(|k| (k as f64).sin() * 1e-3).collect();
        let mut ev = Evaluator::new(mdp.transition(), PlanSpec::time_indexed(2), Par::Rayon, 4);
        ev.plan(&[(state, &w_state), (&sa, &w_sa)]).unwrap();
        let (r_state, r_sa) = (state.reward(&w_state).values, sa.reward(&w_sa).values);
        assert_eq!(ev.reward().support, Support::StateAction);
        for (i, &x) in ev.reward().values.iter().enumerate() {
            let want = 0.0 + r_state[i / 3] + r_sa[i];
            assert_eq!(x.to_bits(), want.to_bits(), "entry {i}");
        }
        // One per-state term: a per-state reward, the term's own values
        // (from +0.0, as the assembly starts every entry).
        ev.plan(&[(state, &w_state)]).unwrap();
        assert_eq!(ev.reward().support, Support::State);
        for (x, &y) in ev.reward().values.iter().zip(&r_state) {
            assert_eq!(x.to_bits(), (0.0 + y).to_bits());
        }
    }

    #[test]
    fn a_reward_that_overflows_is_an_error_naming_its_first_entry() {
        let (mdp, _) = model();
        // Per-state features of 1e300 in states 8_500 and 5_000 (the third
        // and the second block): with weight 1e10 both overflow to +inf.
        let mut values = vec![0.0; 9_000 * 2];
        for s in 0..9_000 {
            let big = s == 5_000 || s == 8_500;
            values[s * 2 + usize::from(big)] = if big { 1e300 } else { 1.0 };
        }
        let phi = Features::dense(Support::State, 9_000, 2, values).unwrap();
        let mut ev = Evaluator::new(mdp.transition(), PlanSpec::time_indexed(2), Par::Rayon, 4);
        let e = ev.plan(&[(&phi, &[0.0, 1e10])]).unwrap_err();
        match e {
            crate::IrlError::Model(MdpError::NotFinite { what, index, value }) => {
                assert_eq!((what, index), ("reward", 5_000));
                assert_eq!(value, f64::INFINITY);
            }
            other => panic!("{other:?}"),
        }
    }
}
