//! [`Policy`]: the result of soft value iteration.

use mdp_core::Dataset;

use crate::error::{PlannerError, Result};

/// A soft-optimal policy and its values.
///
/// A time-indexed policy stores `pi_t(a | s)` for `t = 1..h` (step `t` at
/// index `t - 1`, entry `(t - 1) * S * A + s * A + a`) and `V_t(s)` for
/// `t = 1..h`. A stationary policy stores one `pi(a | s)` and the final `V`,
/// and is applied at every one of the `h` steps.
///
/// Memory: a time-indexed policy holds `h * S * A` probabilities and `h * S`
/// values in `f64`: for 837,808 states x 9 actions and `h = 30`, 1.81 GB and
/// 0.20 GB. `pi_t` is stored rather than recomputed from `V_{t+1}` in the
/// forward pass, which would repeat the backup and its exponentials at every
/// step of every forward pass.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Policy {
    pub(crate) n_states: usize,
    pub(crate) n_actions: usize,
    pub(crate) horizon: usize,
    pub(crate) stationary: bool,
    pub(crate) probs: Vec<f64>,
    pub(crate) values: Vec<f64>,
    #[cfg_attr(feature = "serde", serde(skip))]
    pub(crate) scratch: Vec<f64>,
    /// What the model prepares once per sweep ([`mdp_core::Dynamics::prepare_backup`]).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub(crate) sweep_work: Vec<f64>,
    pub(crate) sweeps: usize,
    pub(crate) residual: f64,
}

/// Equal when the policies and values are (the planner's scratch buffers
/// are not compared).
impl PartialEq for Policy {
    fn eq(&self, other: &Self) -> bool {
        self.n_states == other.n_states
            && self.n_actions == other.n_actions
            && self.horizon == other.horizon
            && self.stationary == other.stationary
            && self.probs == other.probs
            && self.values == other.values
            && self.sweeps == other.sweeps
            && self.residual == other.residual
    }
}

impl Policy {
    /// An empty policy, to be filled by [`crate::SoftPlanner::plan_into`].
    pub fn empty() -> Self {
        Policy {
            n_states: 0,
            n_actions: 0,
            horizon: 0,
            stationary: false,
            probs: Vec::new(),
            values: Vec::new(),
            scratch: Vec::new(),
            sweep_work: Vec::new(),
            sweeps: 0,
            residual: 0.0,
        }
    }

    /// A policy from its probabilities (for example read from a file):
    /// `h` step policies laid out `t * S * A + s * A + a`, or one stationary
    /// policy. Every row must be a distribution (finite, non-negative,
    /// summing to one within 1e-9). The values are unknown and set to 0.
    ///
    /// # Errors
    /// [`mdp_core::MdpError::Length`] for a wrong size,
    /// [`PlannerError::PolicyRow`] for a row that is not a distribution.
    pub fn from_probs(
        n_states: usize,
        n_actions: usize,
        horizon: usize,
        stationary: bool,
        probs: Vec<f64>,
    ) -> Result<Self> {
        use mdp_core::MdpError;
        if horizon == 0 {
            return Err(PlannerError::InvalidHorizon { horizon });
        }
        let steps = if stationary { 1 } else { horizon };
        let expected = mdp_core::checked_len("the policy", &[steps, n_states, n_actions])?;
        if probs.len() != expected || n_actions == 0 {
            return Err(MdpError::Length {
                what: "policy probabilities",
                expected,
                found: probs.len(),
            }
            .into());
        }
        for (r, row) in probs.chunks_exact(n_actions).enumerate() {
            let sum: f64 = row.iter().sum();
            if row.iter().any(|p| !p.is_finite() || *p < 0.0) || (sum - 1.0).abs() > 1e-9 {
                return Err(PlannerError::PolicyRow {
                    step: r / n_states,
                    state: r % n_states,
                    sum,
                });
            }
        }
        Ok(Policy {
            n_states,
            n_actions,
            horizon,
            stationary,
            probs,
            values: mdp_core::try_zeros(
                mdp_core::checked_len("the soft values", &[steps, n_states])?,
                "the soft values",
            )?,
            scratch: Vec::new(),
            sweep_work: Vec::new(),
            sweeps: 0,
            residual: 0.0,
        })
    }

    /// The stored probabilities (`h * S * A`, or `S * A` if stationary).
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Number of decisions `h` the policy covers.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Whether one policy is used at every step.
    pub fn is_stationary(&self) -> bool {
        self.stationary
    }

    /// `pi_t(. | .)` for step `t` in `0..h` (the paper's step `t + 1`), as a
    /// slice indexed `s * A + a`.
    ///
    /// # Panics
    /// If `t >= h`; [`Policy::try_at`] returns `None` instead.
    #[inline]
    #[track_caller]
    pub fn at(&self, t: usize) -> &[f64] {
        assert!(
            t < self.horizon,
            "step {t} outside horizon {}",
            self.horizon
        );
        let sa = self.n_states * self.n_actions;
        if self.stationary {
            &self.probs[..sa]
        } else {
            &self.probs[t * sa..(t + 1) * sa]
        }
    }

    /// `pi_t(. | .)` for step `t`, or `None` if `t >= h`.
    #[inline]
    pub fn try_at(&self, t: usize) -> Option<&[f64]> {
        (t < self.horizon).then(|| self.at(t))
    }

    /// `pi_t(a | s)` for step `t` in `0..h`.
    ///
    /// # Panics
    /// If `t >= h`, `s >= S` or `a >= A`, with a message naming the index
    /// and its bound; [`Policy::try_prob`] returns `None` instead.
    #[inline]
    #[track_caller]
    pub fn prob(&self, t: usize, s: usize, a: usize) -> f64 {
        match self.try_prob(t, s, a) {
            Some(p) => p,
            None => panic!(
                "pi_t(a | s) at step {t}, state {s}, action {a} is outside the policy \
                 (h = {}, S = {}, A = {})",
                self.horizon, self.n_states, self.n_actions
            ),
        }
    }

    /// `pi_t(a | s)`, or `None` if `t >= h`, `s >= S` or `a >= A`.
    #[inline]
    pub fn try_prob(&self, t: usize, s: usize, a: usize) -> Option<f64> {
        (t < self.horizon && s < self.n_states && a < self.n_actions)
            .then(|| self.at(t)[s * self.n_actions + a])
    }

    /// `pi_t(. | s)`, the action distribution in state `s` at step `t`, or
    /// `None` if `t >= h` or `s >= S`.
    pub fn try_actions(&self, t: usize, s: usize) -> Option<&[f64]> {
        (t < self.horizon && s < self.n_states)
            .then(|| &self.at(t)[s * self.n_actions..(s + 1) * self.n_actions])
    }

    /// `V_1(s)`: the soft value at the first step (for a stationary policy,
    /// the value of the last sweep).
    pub fn start_values(&self) -> &[f64] {
        &self.values[..self.n_states]
    }

    /// `V_t` for step `t` in `0..h` (time-indexed policies only; a stationary
    /// policy returns its one value vector for every `t`).
    ///
    /// # Panics
    /// If `t >= h` for a time-indexed policy; [`Policy::try_values_at`]
    /// returns `None` instead.
    #[track_caller]
    pub fn values_at(&self, t: usize) -> &[f64] {
        match self.try_values_at(t) {
            Some(v) => v,
            None => panic!("step {t} outside horizon {}", self.horizon),
        }
    }

    /// `V_t`, or `None` if `t >= h` (a stationary policy has its one value
    /// vector for every `t`).
    pub fn try_values_at(&self, t: usize) -> Option<&[f64]> {
        if !self.stationary && t >= self.horizon {
            return None;
        }
        Some(self.values_at_unchecked(t))
    }

    fn values_at_unchecked(&self, t: usize) -> &[f64] {
        let s = self.n_states;
        if self.stationary {
            &self.values[..s]
        } else {
            &self.values[t * s..(t + 1) * s]
        }
    }

    /// Every soft value, step-major: `h x S` values (`S` for a stationary
    /// policy).
    pub fn values(&self) -> &[f64] {
        let steps = if self.stationary { 1 } else { self.horizon };
        &self.values[..steps * self.n_states]
    }

    /// `sum_s p(s) V_1(s)`: the log-partition term of the MCE IRL dual.
    pub fn expected_start_value(&self, p: &[f64]) -> f64 {
        self.start_values()
            .iter()
            .zip(p)
            .map(|(v, q)| v * q)
            .filter(|x| *x != 0.0)
            .sum()
    }

    /// Sweeps performed (time-indexed: `h` backups).
    pub fn sweeps(&self) -> usize {
        self.sweeps
    }

    /// Sup-norm change of the last sweep (stationary policies; 0 otherwise).
    pub fn residual(&self) -> f64 {
        self.residual
    }

    /// Bytes held by probabilities and values.
    pub fn memory_bytes(&self) -> usize {
        (self.probs.capacity()
            + self.values.capacity()
            + self.scratch.capacity()
            + self.sweep_work.capacity())
            * 8
    }

    /// Mean log-likelihood of the demonstrations,
    /// `(1/N) sum_tau sum_t log pi_t(a_t | s_t)`.
    ///
    /// # Errors
    /// [`PlannerError::TrajectoryTooLong`] for a trajectory longer than the
    /// horizon of a time-indexed policy; [`mdp_core::MdpError::Length`] if the
    /// dataset's indices do not fit this policy.
    pub fn log_likelihood(&self, data: &Dataset) -> Result<f64> {
        let mut total = 0.0;
        for (i, tr) in data.trajectories().iter().enumerate() {
            if !self.stationary && tr.len() > self.horizon {
                return Err(PlannerError::TrajectoryTooLong {
                    trajectory: i,
                    length: tr.len(),
                    horizon: self.horizon,
                });
            }
            for (t, (&s, &a)) in tr.states.iter().zip(&tr.actions).enumerate() {
                if s as usize >= self.n_states {
                    return Err(mdp_core::MdpError::StateOutOfRange {
                        context: format!("trajectory {i}, step {t}, against the policy"),
                        state: s as u64,
                        n_states: self.n_states,
                    }
                    .into());
                }
                if a as usize >= self.n_actions {
                    return Err(mdp_core::MdpError::ActionOutOfRange {
                        context: format!("trajectory {i}, step {t}, against the policy"),
                        action: a as u64,
                        n_actions: self.n_actions,
                    }
                    .into());
                }
                let step = if self.stationary { 0 } else { t };
                let sa = self.n_states * self.n_actions;
                total += self.probs[step * sa + s as usize * self.n_actions + a as usize].ln();
            }
        }
        Ok(total / data.len() as f64)
    }
}
