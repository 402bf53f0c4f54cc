//! # domains
//!
//! The registry of the project's domains, above the domain crates and below
//! the front ends (`cargo xtask reproduce` and `bench`, `irlf export`,
//! Python's `irlf.builtin`). A front end names no domain: it lists them
//! with [`registry`] or [`names`], finds one with [`find`], and asks it,
//! through [`irlf_experiment::domain::Domain`], for its reproduction
//! ([`Domain::reproduce`]) or its model with its ground truth
//! ([`Domain::instance`]). Adding a domain is one crate and one line of
//! [`registry`]; its options, scenarios and help text come from its own
//! `Domain` implementation. What one domain has beyond the trait (the
//! social-navigation simulator's rollouts, its interruptible ground truth)
//! is in that domain's module here ([`socialnav`]).
//!
//! ## Example
//! ```
//! use irlf_experiment::domain::{InstanceRequest, Silent};
//!
//! assert_eq!(irlf_domains::names(), ["grid", "factory", "socialnav"]);
//! let factory = irlf_domains::find("factory")?;
//! let instance = factory.instance(&InstanceRequest::new(), &Silent)?;
//! assert_eq!(instance.transition.n_states(), 512);
//! assert_eq!(instance.w_d.len(), instance.features.n_features());
//! assert!(irlf_domains::find("kitchen").is_err());
//! # Ok::<(), Box<dyn std::error::Error + Send + Sync>>(())
//! ```

pub mod example;
pub mod socialnav;

pub use irlf_experiment::domain::{Domain, Instance, InstanceRequest};

/// Every domain, in the order the reproduction runs them: the paper's
/// three, and [`example::Example`] after them when the environment
/// variable [`example::EXAMPLE_SWITCH`] is `1`.
pub fn registry() -> Vec<Box<dyn Domain>> {
    let mut all: Vec<Box<dyn Domain>> = vec![
        Box::new(domains_grid::GridDomain),
        Box::new(domains_factory::Factory),
        Box::new(domains_socialnav::SocialNav),
    ];
    if std::env::var_os(example::EXAMPLE_SWITCH).is_some_and(|v| v == "1") {
        all.push(Box::new(example::Example));
    }
    all
}

/// The domains' names, in [`registry`] order.
pub fn names() -> Vec<&'static str> {
    registry().iter().map(|d| d.name()).collect()
}

/// A name that is not a domain's.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown domain `{name}` (known: {})", known.join(", "))]
pub struct UnknownDomain {
    /// The name given.
    pub name: String,
    /// The domains there are.
    pub known: Vec<&'static str>,
}

/// The domain named `name`.
///
/// # Errors
/// [`UnknownDomain`] naming the known ones.
pub fn find(name: &str) -> Result<Box<dyn Domain>, UnknownDomain> {
    registry()
        .into_iter()
        .find(|d| d.name() == name)
        .ok_or_else(|| UnknownDomain {
            name: name.to_string(),
            known: names(),
        })
}

/// Every option some domain's reproduction takes ([`Domain::options`]),
/// each once, in registry order: the flags `cargo xtask reproduce` accepts
/// beside its own.
pub fn reproduce_options() -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for d in registry() {
        for o in d.options() {
            if !out.contains(o) {
                out.push(o);
            }
        }
    }
    out
}

/// The domains whose instance is generated from a preset and a seed
/// ([`Domain::instance_is_generated`]).
pub fn generated() -> Vec<&'static str> {
    registry()
        .iter()
        .filter(|d| d.instance_is_generated())
        .map(|d| d.name())
        .collect()
}

/// Whether a domain's error is the request's fault (an unknown scenario or
/// option, a bad option value) rather than the domain's: the error itself
/// or any error in its chain of sources (a domain's own error type wraps
/// them).
pub fn is_usage_error(e: &irlf_experiment::domain::DomainError) -> bool {
    use irlf_experiment::domain::{BadOption, UnknownOption, UnknownScenario};
    let first: &(dyn std::error::Error + 'static) = e.as_ref();
    std::iter::successors(Some(first), |e| e.source())
        .any(|e| e.is::<UnknownScenario>() || e.is::<UnknownOption>() || e.is::<BadOption>())
}

/// One line per domain for a front end's help: its name, what it is, its
/// scenarios and its reproduction's options.
pub fn help() -> String {
    registry()
        .iter()
        .map(|d| {
            let options = if d.options().is_empty() {
                String::new()
            } else {
                format!(
                    "; options {}",
                    d.options()
                        .iter()
                        .map(|o| format!("--{o}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            };
            format!(
                "  {:<10} {} (scenarios: {}{options})\n",
                d.name(),
                d.about(),
                d.scenarios().join(", ")
            )
        })
        .collect()
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

#[cfg(test)]
mod tests {
    use super::*;
    use irlf_experiment::domain::{Silent, UnknownOption, UnknownScenario};

    #[test]
    fn every_domain_builds_its_default_instance_but_the_slow_one() {
        for d in registry() {
            assert_eq!(find(d.name()).unwrap().name(), d.name());
            assert!(!d.scenarios().is_empty(), "{}", d.name());
            if d.name() == "socialnav" {
                continue; // its ground truth is learned; see its own tests
            }
            for s in d.scenarios() {
                let i = d
                    .instance(&InstanceRequest::new().scenario(s), &Silent)
                    .unwrap();
                assert_eq!(i.scenario, *s);
                let k = i.features.n_features();
                assert_eq!((i.w_d.len(), i.w_f.len()), (k, k), "{}", d.name());
                let (s_n, a_n) = (i.transition.n_states(), i.transition.n_actions());
                assert_eq!(i.features.support().rows(s_n, a_n), i.features.rows());
            }
        }
        assert_eq!(
            reproduce_options(),
            ["preset", "sampled", "beta", "variant"]
        );
        assert!(help().contains("  grid "));
    }

    #[test]
    fn unknown_domains_scenarios_and_options_are_typed_errors() {
        let e = find("kitchen").err().unwrap();
        assert_eq!(e.known, ["grid", "factory", "socialnav"]);
        let grid = find("grid").unwrap();
        let e = grid
            .instance(&InstanceRequest::new().scenario("nonsense"), &Silent)
            .unwrap_err();
        let e = e.downcast::<UnknownScenario>().unwrap();
        assert_eq!(e.known, ["contrasting", "overlapping", "complementary"]);
        let mut r = InstanceRequest::new();
        r.options.insert("variant".into(), "canonical".into());
        let e = grid.instance(&r, &Silent).unwrap_err();
        assert!(e.downcast::<UnknownOption>().is_ok());
        // The factory takes it.
        let factory = find("factory").unwrap();
        r.options.insert("variant".into(), "prototype2015".into());
        assert!(factory.instance(&r, &Silent).is_ok());
    }

    #[test]
    fn a_reproduction_refuses_bad_options_as_the_request_s_fault() {
        let request = |name: &str, value: &str| irlf_experiment::domain::Request {
            preset: irlf_experiment::domain::Preset::Quick,
            runs: None,
            iterations: None,
            seed: 0,
            dir: std::env::temp_dir().join("domains-bad-options-never-written"),
            options: [(name.to_string(), value.to_string())].into(),
        };
        for d in registry() {
            // Every domain refuses an option it does not take, before it
            // runs anything, whatever error type wraps the refusal.
            let e = d.reproduce(&request("colour", "red"), &Silent).unwrap_err();
            assert!(is_usage_error(&e), "{}: {e}", d.name());
            assert!(e.to_string().contains("--colour does not apply"), "{e}");
        }
        let cases = [
            ("grid", "preset", "nonsense"),
            ("grid", "sampled", "0"),
            ("factory", "variant", "nonsense"),
            ("factory", "beta", "hot"),
        ];
        for (domain, name, value) in cases {
            let e = find(domain)
                .unwrap()
                .reproduce(&request(name, value), &Silent)
                .unwrap_err();
            assert!(is_usage_error(&e), "{domain} --{name} {value}: {e}");
        }
        // A domain's own failure is not the request's fault.
        let own: irlf_experiment::domain::DomainError = "the model is broken".into();
        assert!(!is_usage_error(&own));
    }
}
