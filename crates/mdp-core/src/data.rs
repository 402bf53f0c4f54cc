//! Demonstrations and start distributions: [`Trajectory`], [`Dataset`] and
//! [`StartDistribution`] (eq. 6: `P_D(s_1 = s) = N_1(s) / N`).

use crate::error::{MdpError, Result};
use crate::features::{Features, Support};

/// Largest allowed deviation of a start distribution's sum from one.
pub const START_SUM_TOLERANCE: f64 = 1e-9;

/// One demonstration: the states `s_1..s_h` and the actions `a_1..a_h` taken
/// in them.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Trajectory {
    /// `s_1..s_h`.
    pub states: Vec<u32>,
    /// `a_1..a_h`.
    pub actions: Vec<u32>,
}

impl Trajectory {
    /// A trajectory from states and actions.
    pub fn new(states: Vec<u32>, actions: Vec<u32>) -> Self {
        Trajectory { states, actions }
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Whether the trajectory has no steps.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
}

/// A set of demonstrations, all checked against one model.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Dataset {
    trajectories: Vec<Trajectory>,
}

impl Dataset {
    /// A dataset, validated against a model of `n_states x n_actions`: at
    /// least one trajectory, every trajectory non-empty with as many actions
    /// as states, every index in range.
    ///
    /// # Errors
    /// [`MdpError::Empty`], [`MdpError::EmptyTrajectory`],
    /// [`MdpError::TrajectoryLengths`], [`MdpError::StateOutOfRange`] or
    /// [`MdpError::ActionOutOfRange`] (naming trajectory and step).
    pub fn new(trajectories: Vec<Trajectory>, n_states: usize, n_actions: usize) -> Result<Self> {
        if trajectories.is_empty() {
            return Err(MdpError::Empty { what: "dataset" });
        }
        for (i, t) in trajectories.iter().enumerate() {
            if t.states.len() != t.actions.len() {
                return Err(MdpError::TrajectoryLengths {
                    trajectory: i,
                    states: t.states.len(),
                    actions: t.actions.len(),
                });
            }
            if t.states.is_empty() {
                return Err(MdpError::EmptyTrajectory { trajectory: i });
            }
            for (step, (&s, &a)) in t.states.iter().zip(&t.actions).enumerate() {
                if s as usize >= n_states {
                    return Err(MdpError::StateOutOfRange {
                        context: format!("trajectory {i}, step {step}"),
                        state: s as u64,
                        n_states,
                    });
                }
                if a as usize >= n_actions {
                    return Err(MdpError::ActionOutOfRange {
                        context: format!("trajectory {i}, step {step}"),
                        action: a as u64,
                        n_actions,
                    });
                }
            }
        }
        Ok(Dataset { trajectories })
    }

    /// A dataset from `(state, action)` sequences, one per trajectory,
    /// checked against the model: every index in range and every step's
    /// successor reachable (as [`Dataset::check_transitions`]).
    ///
    /// ```
    /// use mdp_core::{Dataset, MdpError, TransitionBuilder};
    ///
    /// let mut b = TransitionBuilder::new(2, 2); // action 0 stays, 1 switches
    /// for s in 0..2 {
    ///     b.add(s, 0, s, 1.0)?.add(s, 1, 1 - s, 1.0)?;
    /// }
    /// let t = b.build()?;
    /// let data = Dataset::from_state_actions(&[vec![(0, 1), (1, 0)]], &t)?;
    /// assert_eq!(data.trajectories()[0].states, vec![0, 1]);
    /// // Staying in state 0 cannot lead to state 1.
    /// let e = Dataset::from_state_actions(&[vec![(0, 0), (1, 0)]], &t).unwrap_err();
    /// assert!(matches!(e, MdpError::ImpossibleStep { trajectory: 0, step: 0, .. }));
    /// # Ok::<(), MdpError>(())
    /// ```
    ///
    /// # Errors
    /// As [`Dataset::new`] (an empty list, an empty sequence, an index out
    /// of range, naming trajectory and step), and
    /// [`MdpError::ImpossibleStep`] for a step of probability zero.
    pub fn from_state_actions<T, D>(sequences: &[T], dynamics: &D) -> Result<Self>
    where
        T: AsRef<[(usize, usize)]>,
        D: crate::Dynamics + ?Sized,
    {
        let (n_states, n_actions) = (dynamics.n_states(), dynamics.n_actions());
        let mut trajectories = Vec::with_capacity(sequences.len());
        for (i, seq) in sequences.iter().enumerate() {
            let seq = seq.as_ref();
            let mut t =
                Trajectory::new(Vec::with_capacity(seq.len()), Vec::with_capacity(seq.len()));
            for (step, &(s, a)) in seq.iter().enumerate() {
                let context = || format!("trajectory {i}, step {step}");
                t.states.push(state_index(s, n_states, context)?);
                t.actions.push(action_index(a, n_actions, context)?);
            }
            trajectories.push(t);
        }
        let data = Dataset::new(trajectories, n_states, n_actions)?;
        data.check_transitions(dynamics)?;
        Ok(data)
    }

    /// A dataset from episodes as an environment records them: the states
    /// acted in, optionally followed by the state the last action led to
    /// (as gymnasium and imitation record episodes), and the actions. The
    /// final state is checked as the successor of the last step and not
    /// counted: a trajectory is the `h` states acted in.
    ///
    /// ```
    /// use mdp_core::{Dataset, MdpError, TransitionBuilder};
    ///
    /// let mut b = TransitionBuilder::new(2, 2); // action 0 stays, 1 switches
    /// for s in 0..2 {
    ///     b.add(s, 0, s, 1.0)?.add(s, 1, 1 - s, 1.0)?;
    /// }
    /// let t = b.build()?;
    /// // Observations 0, 1, 1 and actions 1, 0: two steps, ending in state 1.
    /// let data = Dataset::from_episodes(&[(vec![0, 1, 1], vec![1, 0])], &t)?;
    /// assert_eq!(data.trajectories()[0].states, vec![0, 1]);
    /// // A final state the last action cannot reach is refused.
    /// let e = Dataset::from_episodes(&[(vec![0, 1, 0], vec![1, 0])], &t).unwrap_err();
    /// assert!(matches!(e, MdpError::ImpossibleStep { step: 1, successor: 0, .. }));
    /// # Ok::<(), MdpError>(())
    /// ```
    ///
    /// # Errors
    /// [`MdpError::TrajectoryLengths`] when an episode has neither as many
    /// states as actions nor one more; otherwise as
    /// [`Dataset::from_state_actions`], the final state's errors naming its
    /// step.
    pub fn from_episodes<S, A, D>(episodes: &[(S, A)], dynamics: &D) -> Result<Self>
    where
        S: AsRef<[usize]>,
        A: AsRef<[usize]>,
        D: crate::Dynamics + ?Sized,
    {
        let n_states = dynamics.n_states();
        let mut sequences = Vec::with_capacity(episodes.len());
        let mut finals = Vec::with_capacity(episodes.len());
        for (i, (states, actions)) in episodes.iter().enumerate() {
            let (states, actions) = (states.as_ref(), actions.as_ref());
            let last = match states.len().checked_sub(actions.len()) {
                Some(0) => None,
                Some(1) => Some(states[actions.len()]),
                _ => {
                    return Err(MdpError::TrajectoryLengths {
                        trajectory: i,
                        states: states.len(),
                        actions: actions.len(),
                    })
                }
            };
            sequences.push(
                states
                    .iter()
                    .copied()
                    .zip(actions.iter().copied())
                    .collect::<Vec<_>>(),
            );
            finals.push(last);
        }
        let data = Dataset::from_state_actions(&sequences, dynamics)?;
        for (i, (t, last)) in data.trajectories.iter().zip(finals).enumerate() {
            let Some(last) = last else { continue };
            let step = t.len() - 1;
            let successor = state_index(last, n_states, || format!("trajectory {i}, final state"))?;
            check_step(
                dynamics,
                i,
                step,
                t.states[step],
                t.actions[step],
                successor,
            )?;
        }
        Ok(data)
    }

    /// The trajectories.
    pub fn trajectories(&self) -> &[Trajectory] {
        &self.trajectories
    }

    /// Number of trajectories `N`.
    pub fn len(&self) -> usize {
        self.trajectories.len()
    }

    /// Always false: a dataset has at least one trajectory.
    pub fn is_empty(&self) -> bool {
        self.trajectories.is_empty()
    }

    /// The common length `h` of the trajectories.
    ///
    /// # Errors
    /// [`MdpError::RaggedDataset`] naming the first trajectory of another length.
    pub fn horizon(&self) -> Result<usize> {
        let h = self.trajectories[0].len();
        match self.trajectories.iter().position(|t| t.len() != h) {
            Some(i) => Err(MdpError::RaggedDataset {
                trajectory: i,
                expected: h,
                found: self.trajectories[i].len(),
            }),
            None => Ok(h),
        }
    }

    /// Checks every step against the model: each trajectory's index in
    /// range and each transition `(s_t, a_t) -> s_{t+1}` of positive
    /// probability.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] or [`MdpError::ActionOutOfRange`] for
    /// an index the model does not have, and [`MdpError::ImpossibleStep`]
    /// naming the first transition of probability zero (trajectory, step,
    /// state, action and successor).
    pub fn check_transitions<D: crate::Dynamics + ?Sized>(&self, dynamics: &D) -> Result<()> {
        let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
        for (i, t) in self.trajectories.iter().enumerate() {
            for (step, (&s, &a)) in t.states.iter().zip(&t.actions).enumerate() {
                if s as usize >= s_n {
                    return Err(MdpError::StateOutOfRange {
                        context: format!("trajectory {i}, step {step}"),
                        state: s as u64,
                        n_states: s_n,
                    });
                }
                if a as usize >= a_n {
                    return Err(MdpError::ActionOutOfRange {
                        context: format!("trajectory {i}, step {step}"),
                        action: a as u64,
                        n_actions: a_n,
                    });
                }
            }
            for (step, w) in t.states.windows(2).enumerate() {
                check_step(dynamics, i, step, w[0], t.actions[step], w[1])?;
            }
        }
        Ok(())
    }

    /// The maximum-likelihood start distribution of eq. (6),
    /// `P(s_1 = s) = N_1(s) / N`.
    pub fn start_distribution(&self, n_states: usize) -> StartDistribution {
        let n = self.trajectories.len() as f64;
        let mut p = vec![0.0; n_states];
        for t in &self.trajectories {
            p[t.states[0] as usize] += 1.0;
        }
        for x in &mut p {
            *x /= n;
        }
        StartDistribution { probs: p }
    }

    /// The empirical feature expectation of eq. (5),
    /// `mu_k = (1/N) sum_tau sum_t gamma^(t-1) phi_k(s_t, a_t)`
    /// (`discount = 1` gives the paper's undiscounted form).
    ///
    /// # Errors
    /// [`MdpError::FeatureRows`] if the feature map does not fit the model,
    /// [`MdpError::NotFinite`] for a non-finite discount.
    pub fn feature_expectations(
        &self,
        features: &Features,
        n_states: usize,
        n_actions: usize,
        discount: f64,
    ) -> Result<Vec<f64>> {
        features.check_model(n_states, n_actions)?;
        if !discount.is_finite() {
            return Err(MdpError::NotFinite {
                what: "discount",
                index: 0,
                value: discount,
            });
        }
        let mut mu = crate::try_zeros(features.n_features(), "the empirical feature expectations")?;
        let n = self.trajectories.len() as f64;
        for t in &self.trajectories {
            let mut g = 1.0 / n;
            for (&s, &a) in t.states.iter().zip(&t.actions) {
                let row = match features.support() {
                    Support::State => s as usize,
                    Support::StateAction => s as usize * n_actions + a as usize,
                };
                features.for_each_in_row(row, |k, x| mu[k] += g * x);
                g *= discount;
            }
        }
        Ok(mu)
    }
}

/// Step `step` of trajectory `trajectory`, `state` under `action` to
/// `successor`, has positive probability in the model.
///
/// # Errors
/// [`MdpError::ImpossibleStep`] naming them otherwise.
fn check_step<D: crate::Dynamics + ?Sized>(
    dynamics: &D,
    trajectory: usize,
    step: usize,
    state: u32,
    action: u32,
    successor: u32,
) -> Result<()> {
    let p = dynamics.probability(state as usize, action as usize, successor as usize);
    if p.is_nan() || p <= 0.0 {
        return Err(MdpError::ImpossibleStep {
            trajectory,
            step,
            state,
            action,
            successor,
        });
    }
    Ok(())
}

/// `s` as a stored state index, or the error [`Dataset::new`] gives.
fn state_index(s: usize, n_states: usize, context: impl Fn() -> String) -> Result<u32> {
    match u32::try_from(s) {
        Ok(x) if s < n_states => Ok(x),
        _ => Err(MdpError::StateOutOfRange {
            context: context(),
            state: s as u64,
            n_states,
        }),
    }
}

/// `a` as a stored action index, or the error [`Dataset::new`] gives.
fn action_index(a: usize, n_actions: usize, context: impl Fn() -> String) -> Result<u32> {
    match u32::try_from(a) {
        Ok(x) if a < n_actions => Ok(x),
        _ => Err(MdpError::ActionOutOfRange {
            context: context(),
            action: a as u64,
            n_actions,
        }),
    }
}

/// A distribution over initial states, stored densely (length `S`).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StartDistribution {
    probs: Vec<f64>,
}

#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct RawStart {
    probs: Vec<f64>,
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for StartDistribution {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let raw = <RawStart as serde::Deserialize>::deserialize(d)?;
        let n = raw.probs.len();
        StartDistribution::new(raw.probs, n).map_err(serde::de::Error::custom)
    }
}

impl StartDistribution {
    /// A distribution from masses, validated: length `n_states`, finite,
    /// non-negative, summing to one within [`START_SUM_TOLERANCE`].
    ///
    /// # Errors
    /// [`MdpError::Length`], [`MdpError::BadStartMass`] or
    /// [`MdpError::StartNotNormalised`].
    pub fn new(probs: Vec<f64>, n_states: usize) -> Result<Self> {
        if probs.len() != n_states {
            return Err(MdpError::Length {
                what: "start distribution",
                expected: n_states,
                found: probs.len(),
            });
        }
        if let Some(s) = probs.iter().position(|p| !p.is_finite() || *p < 0.0) {
            return Err(MdpError::BadStartMass {
                state: s,
                value: probs[s],
            });
        }
        let sum: f64 = probs.iter().sum();
        if (sum - 1.0).abs() > START_SUM_TOLERANCE {
            return Err(MdpError::StartNotNormalised {
                sum,
                tolerance: START_SUM_TOLERANCE,
            });
        }
        Ok(StartDistribution { probs })
    }

    /// The empirical distribution of a list of start states (each listed
    /// state weighs `1 / len`; repeats add up).
    ///
    /// # Errors
    /// [`MdpError::Empty`] or [`MdpError::StateOutOfRange`].
    pub fn from_states(states: &[u32], n_states: usize) -> Result<Self> {
        if states.is_empty() {
            return Err(MdpError::Empty {
                what: "list of start states",
            });
        }
        let mut p = vec![0.0; n_states];
        let w = 1.0 / states.len() as f64;
        for (i, &s) in states.iter().enumerate() {
            if s as usize >= n_states {
                return Err(MdpError::StateOutOfRange {
                    context: format!("start state {i}"),
                    state: s as u64,
                    n_states,
                });
            }
            p[s as usize] += w;
        }
        Ok(StartDistribution { probs: p })
    }

    /// The uniform distribution over all states.
    pub fn uniform(n_states: usize) -> Self {
        StartDistribution {
            probs: vec![1.0 / n_states as f64; n_states],
        }
    }

    /// The masses.
    pub fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.probs.len()
    }
}
