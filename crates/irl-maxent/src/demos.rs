//! [`Demonstrations`]: what a learner matches.

use mdp_core::{Dataset, Dynamics, Features, MdpError, StartDistribution};

use crate::error::{IrlError, Result};

/// The statistics of a set of demonstrations: the empirical feature
/// expectation `mu~` (eq. 5), the start distribution `P(s_1)` (eq. 6), and,
/// when built from trajectories, the trajectories themselves (for the
/// log-likelihood in the history).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Demonstrations {
    mu_tilde: Vec<f64>,
    start: StartDistribution,
    dataset: Option<Dataset>,
}

impl Demonstrations {
    /// From trajectories: `mu~` by eq. (5) (discounted by `gamma^(t-1)` if
    /// `discount < 1`) and `P(s_1) = N_1(s) / N`, after checking every step
    /// against the model: a trajectory that takes a transition of
    /// probability zero (an index off by one, data from another model) has
    /// feature expectations no policy of this model produces, and is
    /// refused.
    ///
    /// # Errors
    /// [`mdp_core::MdpError`] if the features do not fit the model, an index
    /// is out of range, or a step has probability zero
    /// ([`mdp_core::MdpError::ImpossibleStep`], naming trajectory, step,
    /// state, action and successor).
    pub fn from_dataset<D: Dynamics + ?Sized>(
        data: Dataset,
        features: &Features,
        dynamics: &D,
        discount: f64,
    ) -> Result<Self> {
        let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
        let demos = Self::from_dataset_unchecked(data, features, s_n, a_n, discount)?;
        if let Some(d) = &demos.dataset {
            d.check_transitions(dynamics)?;
        }
        Ok(demos)
    }

    /// As [`Demonstrations::from_dataset`] without the check of each step
    /// against the model: for data the model is known not to cover (a
    /// model counted from part of the data, a deliberately misspecified
    /// model). Indices are still checked against `n_states x n_actions`.
    ///
    /// # Errors
    /// [`mdp_core::MdpError`] if the features do not fit the model or the
    /// dataset's indices are out of range.
    pub fn from_dataset_unchecked(
        data: Dataset,
        features: &Features,
        n_states: usize,
        n_actions: usize,
        discount: f64,
    ) -> Result<Self> {
        // Re-check the indices against this model: a dataset may have been
        // validated against another.
        let data = Dataset::new(data.trajectories().to_vec(), n_states, n_actions)?;
        let mu_tilde = data.feature_expectations(features, n_states, n_actions, discount)?;
        let start = data.start_distribution(n_states);
        Ok(Demonstrations {
            mu_tilde,
            start,
            dataset: Some(data),
        })
    }

    /// From known expectations (for example computed exactly from an
    /// expert policy) and their start distribution.
    ///
    /// ```
    /// use irl_maxent::mdp_core::{Features, MdpError, StartDistribution, Support};
    /// use irl_maxent::{Demonstrations, IrlError};
    ///
    /// let phi = Features::dense(Support::State, 2, 2, vec![1.0, 0.0, 0.0, 1.0])?;
    /// let d = Demonstrations::from_expectations(vec![3.0, 1.0], StartDistribution::uniform(2), &phi)?;
    /// assert_eq!(d.mu_tilde(), &[3.0, 1.0]);
    /// // One expectation per feature, finite.
    /// let e = Demonstrations::from_expectations(vec![3.0], StartDistribution::uniform(2), &phi);
    /// assert!(matches!(e, Err(IrlError::Model(MdpError::FeatureCount { .. }))));
    /// # Ok::<(), IrlError>(())
    /// ```
    ///
    /// # Errors
    /// [`mdp_core::MdpError::FeatureCount`] or [`mdp_core::MdpError::NotFinite`].
    pub fn from_expectations(
        mu_tilde: Vec<f64>,
        start: StartDistribution,
        features: &Features,
    ) -> Result<Self> {
        features.check_weights("empirical feature expectation", &mu_tilde)?;
        Ok(Demonstrations {
            mu_tilde,
            start,
            dataset: None,
        })
    }

    /// `mu~`.
    pub fn mu_tilde(&self) -> &[f64] {
        &self.mu_tilde
    }

    /// `P(s_1)`.
    pub fn start(&self) -> &StartDistribution {
        &self.start
    }

    /// The trajectories, if known.
    pub fn dataset(&self) -> Option<&Dataset> {
        self.dataset.as_ref()
    }

    /// Checks the demonstrations fit a model, features and horizon.
    pub(crate) fn check(
        &self,
        which: &'static str,
        features: &Features,
        n_states: usize,
        horizon: usize,
    ) -> Result<()> {
        features.check_weights("empirical feature expectation", &self.mu_tilde)?;
        if self.start.n_states() != n_states {
            return Err(MdpError::Length {
                what: "start distribution",
                expected: n_states,
                found: self.start.n_states(),
            }
            .into());
        }
        if let Some(d) = &self.dataset {
            let h = d.horizon()?;
            if h != horizon {
                return Err(IrlError::HorizonMismatch {
                    which,
                    expected: horizon,
                    found: h,
                });
            }
        }
        Ok(())
    }
}
