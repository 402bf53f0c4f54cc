//! [`Example`]: the smallest domain there can be, a template for writing a
//! new one and the proof that the front ends hold no per-domain code.
//!
//! It is in the [`registry`](crate::registry) only when the environment
//! variable [`EXAMPLE_SWITCH`] is `1`: the front-end tests set it, run
//! `cargo xtask reproduce`, `irlf export` and Python's `irlf.builtin` as a
//! user would, and see a domain that none of them was written for.

use std::collections::BTreeMap;

use irlf_experiment::domain::{
    Domain, DomainError, Instance, InstanceRequest, Progress, Reproduction, Request,
};
use irlf_experiment::Summary;
use mdp_core::{Features, Support, TransitionBuilder};

/// Set to `1`, the registry lists [`Example`] after the paper's domains.
pub const EXAMPLE_SWITCH: &str = "IRLF_EXAMPLE_DOMAIN";

/// Two states, two actions (0 stays, 1 switches), one feature "in state
/// 1"; the successful demonstrator likes state 1 (`w_D = [1]`), the failed
/// one avoids it (`w_F = [-1]`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Example;

impl Example {
    /// The model and its features.
    fn model() -> Result<(mdp_core::Transition, Features), mdp_core::MdpError> {
        let mut b = TransitionBuilder::new(2, 2);
        for s in 0..2 {
            b.add(s, 0, s, 1.0)?.add(s, 1, 1 - s, 1.0)?;
        }
        let phi = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]])?;
        Ok((b.build()?, phi))
    }
}

impl Domain for Example {
    fn name(&self) -> &'static str {
        "example"
    }

    fn about(&self) -> &'static str {
        "a two-state example domain (a template, listed when IRLF_EXAMPLE_DOMAIN=1)"
    }

    fn scenarios(&self) -> &'static [&'static str] {
        &["example"]
    }

    fn instance(
        &self,
        request: &InstanceRequest,
        _progress: &dyn Progress,
    ) -> Result<Instance, DomainError> {
        let name = request.checked_scenario(self)?;
        let (transition, features) = Example::model()?;
        Ok(Instance {
            scenario: name.to_string(),
            transition: transition.into(),
            features,
            w_d: vec![1.0],
            w_f: vec![-1.0],
            demonstrations: None,
        })
    }

    fn reproduce(
        &self,
        request: &Request,
        _progress: &dyn Progress,
    ) -> Result<Vec<Reproduction>, DomainError> {
        request.check_options(self)?;
        let (t, phi) = Example::model()?;
        let model: BTreeMap<String, serde_json::Value> = [
            ("n_states".to_string(), t.n_states().into()),
            ("n_actions".to_string(), t.n_actions().into()),
            ("n_features".to_string(), phi.n_features().into()),
            ("nnz".to_string(), t.nnz().into()),
        ]
        .into_iter()
        .collect();
        Ok(vec![Reproduction {
            summary: Summary {
                domain: self.name().to_string(),
                model,
                scenarios: BTreeMap::new(),
                notes: BTreeMap::new(),
                extra: BTreeMap::new(),
            },
            report: "## Example domain\n\nTwo states and two actions; nothing of the paper is tested here.\n"
                .to_string(),
            figures: Vec::new(),
            folder: None,
        }])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irlf_experiment::domain::Silent;

    #[test]
    fn the_example_is_a_valid_domain() {
        let i = Example.instance(&InstanceRequest::new(), &Silent).unwrap();
        assert_eq!((i.transition.n_states(), i.transition.n_actions()), (2, 2));
        assert_eq!(i.features.n_features(), i.w_d.len());
        assert!(Example
            .instance(&InstanceRequest::new().scenario("other"), &Silent)
            .is_err());
    }
}
