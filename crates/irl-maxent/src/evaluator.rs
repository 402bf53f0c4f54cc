//! [`Evaluator`]: plan for a linear reward, then push start distributions
//! through the policy, reusing every buffer across iterations.

use feature_expect::{feature_expectations, ForwardPass, Granularity, Occupancy};
use mdp_core::{Dynamics, Features, MdpError, Par, Reward, StartDistribution, Support};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

use crate::error::Result;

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
    scratch: Vec<f64>,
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
            scratch: Vec::new(),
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
        self.reward.support = support;
        self.reward.values.clear();
        self.reward.values.resize(rows, 0.0);
        for (f, w) in terms {
            f.check_model(s_n, a_n)?;
            f.check_weights("reward weights", w)?;
            self.scratch.clear();
            self.scratch.resize(f.rows(), 0.0);
            f.reward_into(w, &mut self.scratch);
            match (f.support(), support) {
                (Support::State, Support::StateAction) => {
                    for (r, x) in self.reward.values.iter_mut().enumerate() {
                        *x += self.scratch[r / a_n];
                    }
                }
                _ => {
                    for (x, y) in self.reward.values.iter_mut().zip(&self.scratch) {
                        *x += y;
                    }
                }
            }
        }
        if let Some(i) = self.reward.values.iter().position(|x| !x.is_finite()) {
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
