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
                let (s, s2, a) = (w[0], w[1], t.actions[step]);
                let p = dynamics.probability(s as usize, a as usize, s2 as usize);
                if p.is_nan() || p <= 0.0 {
                    return Err(MdpError::ImpossibleStep {
                        trajectory: i,
                        step,
                        state: s,
                        action: a,
                        successor: s2,
                    });
                }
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
