//! Section 4.2's reproduction as a [`Domain`]: the protocol's settings, the
//! claims of the section judged on paired runs, and Figure 5 as data.

use std::collections::BTreeMap;

use irl_maxent::InitialWeights;
use irlf_experiment::claims::{
    evaluate, ClaimError, ClaimResult, ClaimSpec, Direction, Learner, Metric, Opponent, Statistic,
};
use irlf_experiment::domain::{
    BadOption, Domain, DomainError, Figure, Instance, InstanceRequest, Preset, Progress,
    Reproduction, Request, UnknownOption,
};
use irlf_experiment::{
    claims_section, finals_table, run_scenario, settings_line, value_panels, Model, Protocol,
    Scenario, ScenarioResult, Summary, LEARNERS,
};
use soft_planner::PlanSpec;

use crate::{build, Defaults, FactoryVariant, W_D, W_F};

/// What can go wrong in the Factory's reproduction.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReproductionError {
    /// An option with a value this domain does not accept.
    #[error("factory: {0}")]
    Option(#[from] BadOption),
    /// An option this domain does not know.
    #[error("{0}")]
    UnknownOption(#[from] UnknownOption),
    /// A model error.
    #[error(transparent)]
    Mdp(#[from] mdp_core::MdpError),
    /// A protocol error.
    #[error(transparent)]
    Learn(#[from] irl_maxent::IrlError),
    /// A claim could not be evaluated.
    #[error(transparent)]
    Claim(#[from] ClaimError),
    /// The summary could not be serialised.
    #[error("factory summary: {0}")]
    Json(#[from] serde_json::Error),
}

/// The Factory domain of section 4.2 (Figure 5).
#[derive(Clone, Copy, Debug, Default)]
pub struct Factory;

/// Options: `variant` (`canonical` or `prototype2015`), `sampled` (sampled
/// trajectories per initial state instead of exact expectations), `beta`
/// (the experts' inverse temperature).
const OPTIONS: &[&str] = &["variant", "sampled", "beta"];

impl Factory {
    /// The protocol of a request: the preset's runs (quick 5, full 15), 30
    /// iterations, 5 + 5 training and 100 test states, the authors' step and
    /// `lambda` settings, the exact time-indexed planner at `h = 15`.
    pub fn protocol(
        preset: Preset,
        request: &Request,
        sampled: Option<usize>,
        beta: f64,
    ) -> Protocol {
        Protocol {
            runs: request.runs.unwrap_or(match preset {
                Preset::Full => Defaults::RUNS,
                Preset::Quick => 5,
            }),
            iterations: request.iterations.unwrap_or(Defaults::ITERATIONS),
            n_train_d: Defaults::TRAIN_STATES,
            n_train_f: Defaults::TRAIN_STATES,
            n_test: Defaults::TEST_STATES,
            seed: request.seed,
            // The authors' step for the simulated domains; with it MCE IRL's
            // training mismatch falls steadily on this domain.
            learning_rate: Protocol::AUTHORS_LEARNING_RATE,
            initial_weights: InitialWeights::Zeros,
            // The authors' settings: fixed lambda = 1/0.9; annealed from 5
            // by 0.96 per iteration down to 1/0.7 (never below).
            lambda_fixed: Protocol::AUTHORS_LAMBDA_FIXED,
            lambda_annealed: Protocol::AUTHORS_LAMBDA_ANNEALED,
            plan: PlanSpec::time_indexed(Defaults::HORIZON),
            expert_plan: PlanSpec::time_indexed(Defaults::HORIZON),
            sampled_trajectories: sampled,
            expert_beta: beta,
        }
    }

    fn run(
        &self,
        request: &Request,
        progress: &dyn Progress,
    ) -> Result<Reproduction, ReproductionError> {
        request.check_options(self)?;
        let variant = match request.options.get("variant") {
            Some(v) => parse_variant(v)?,
            None => FactoryVariant::Canonical,
        };
        let experts = request.expert_options()?;
        let (sampled, beta) = (experts.sampled, experts.beta.unwrap_or(1.0));
        let mdp = build(variant)?;
        // Two readings of "demonstrations drawn from the optimal policy"
        // unless the request fixes one: the exact expectations of the soft
        // policy of w* (temperature 1: with rewards of 0.1-0.4 per step it is
        // nearly uniform), and the paper's reading, one sampled trajectory per
        // training state from the soft policy of PAPER_BETA w*, a much
        // greedier expert.
        let given = request.options.contains_key("sampled") || request.options.contains_key("beta");
        let readings: Vec<(&str, Option<usize>, f64)> = if given {
            vec![("factory", sampled, beta)]
        } else {
            vec![
                ("factory", None, 1.0),
                ("factory_paper", Some(PAPER_SAMPLED), PAPER_BETA),
            ]
        };
        let mut results = BTreeMap::new();
        let mut all_claims = Vec::new();
        let mut report = String::new();
        let mut figures = Vec::new();
        for (k, &(name, sampled, beta)) in readings.iter().enumerate() {
            let protocol = Factory::protocol(request.preset, request, sampled, beta);
            let scenario = Scenario {
                name: name.to_string(),
                w_d: W_D.to_vec(),
                w_f: W_F.to_vec(),
            };
            progress.phase(
                &format!(
                    "{name} ({variant:?}): {} runs x {} iterations x {} learners",
                    protocol.runs,
                    protocol.iterations,
                    LEARNERS.len()
                ),
                protocol.runs as u64,
            );
            let result = run_scenario(Model::of(&mdp), &scenario, &protocol, &|| progress.tick())?;
            progress.finish();
            let claims = claims(&result, name)?;
            let title = if name == "factory" {
                format!(
                    "Factory (section 4.2, Figure 5): {variant:?} variant, {} runs x {} iterations",
                    protocol.runs, protocol.iterations
                )
            } else {
                format!(
                    "Factory, the paper's reading (experts at inverse temperature {beta}, {} sampled trajectory per training state): {variant:?} variant, {} runs x {} iterations",
                    sampled.unwrap_or(0),
                    protocol.runs,
                    protocol.iterations
                )
            };
            let section = claims_section(&title, &claims);
            if k > 0 {
                report.push('\n');
            }
            report.push_str(&section);
            report.push_str(&settings_line(&protocol));
            let one: BTreeMap<String, ScenarioResult> =
                [(name.to_string(), result.clone())].into_iter().collect();
            report.push_str(&finals_table(&one));
            report.push_str(&weights_table(&result));
            let file = if name == "factory" {
                "fig5.png".to_string()
            } else {
                format!("fig5_{}.png", &name["factory_".len()..])
            };
            figures.push((
                file,
                Figure::Curves {
                    panels: value_panels(&title_short(name), &result),
                    rows: 1,
                    cols: 2,
                },
            ));
            all_claims.extend(claims);
            results.insert(name.to_string(), result);
        }

        let mut notes = BTreeMap::new();
        notes.insert("variant".to_string(), format!("{variant:?}"));
        notes.insert(
            "mode".to_string(),
            match request.preset {
                Preset::Full => "full",
                Preset::Quick => "quick",
            }
            .to_string(),
        );
        notes.insert(
            "planner".to_string(),
            "exact finite-horizon time-indexed soft policy, h = 15, undiscounted, for experts and learners".to_string(),
        );
        let mut extra = BTreeMap::new();
        extra.insert("claims".to_string(), serde_json::to_value(&all_claims)?);
        let model = [
            ("n_states", mdp.n_states()),
            ("n_actions", mdp.n_actions()),
            ("n_features", mdp.features().n_features()),
            ("nnz", mdp.transition().nnz()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.into()))
        .collect();
        let summary = Summary {
            domain: "factory".to_string(),
            model,
            scenarios: results,
            notes,
            extra,
        };
        report.push_str(&format!(
            "\nFiles: `summary.json`, `curves.csv`, {} in this domain's folder.\n",
            figures
                .iter()
                .map(|(f, _)| format!("`{f}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        Ok(Reproduction {
            summary,
            report,
            figures,
            folder: None,
        })
    }
}

/// The `variant` option: `canonical` or `prototype2015`.
fn parse_variant(value: &str) -> Result<FactoryVariant, BadOption> {
    match value {
        "canonical" => Ok(FactoryVariant::Canonical),
        "prototype2015" => Ok(FactoryVariant::Prototype2015),
        _ => Err(BadOption {
            name: "variant".to_string(),
            value: value.to_string(),
            expected: "canonical or prototype2015",
        }),
    }
}

/// Inverse temperature of the experts in the paper's reading.
pub const PAPER_BETA: f64 = 10.0;
/// Sampled trajectories per training state in the paper's reading.
pub const PAPER_SAMPLED: usize = 1;

fn title_short(name: &str) -> String {
    if name == "factory" {
        "Factory".to_string()
    } else {
        "Factory (paper's reading)".to_string()
    }
}

/// The learned weights against the ground truth: mean over runs of each
/// learner's final `w^D` (IRLF: and `w^F`), so an overshoot of the reward
/// scale is visible.
fn weights_table(r: &ScenarioResult) -> String {
    let k = r.config.w_d.len();
    let fmt = |w: &[f64]| {
        w.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mean = |ws: &[Vec<f64>]| -> Vec<f64> {
        (0..k)
            .map(|i| ws.iter().map(|w| w[i]).sum::<f64>() / ws.len().max(1) as f64)
            .collect()
    };
    let mut t = format!(
        "\nLearned weights (mean over runs) against the ground truth (w^D* = [{}], w^F* = [{}]):\n\n| learner | w^D | w^F |\n|---|---|---|\n",
        fmt(&r.config.w_d),
        fmt(&r.config.w_f)
    );
    for l in LEARNERS {
        let x = &r.learners[l];
        let wf = if x.final_weights_failure.is_empty() {
            String::new()
        } else {
            format!("[{}]", fmt(&mean(&x.final_weights_failure)))
        };
        t.push_str(&format!(
            "| {l} | [{}] | {wf} |\n",
            fmt(&mean(&x.final_weights))
        ));
    }
    t
}

/// The claims of section 4.2, each judged on the paired runs.
///
/// # Errors
/// A result without the learners the claims name.
pub fn claims(r: &ScenarioResult, scenario: &str) -> Result<Vec<ClaimResult>, ClaimError> {
    use Learner::{Irl, Irlf, IrlfAnnealed};
    let mut out = Vec::new();
    let original = r.reference["success_policy"].v_d_test;
    for (l, name) in [(Irlf, "IRLF"), (IrlfAnnealed, "annealed IRLF")] {
        let specs = [
            (
                "4.2, Fig. 5a",
                format!("{name} achieves a higher V_D,test than IRL"),
                Metric::VD,
                Opponent::Learner(Irl),
                Direction::Greater,
            ),
            // "Very close": within 5 % of the original policy's value.
            (
                "4.2, Fig. 5a",
                format!("{name}'s V_D,test is very close to the original policy's (within 5 %)"),
                Metric::VD,
                Opponent::Reference {
                    name: "original policy",
                    value: original,
                },
                Direction::Similar {
                    margin: 0.05 * original.abs(),
                },
            ),
            (
                "4.2, Fig. 5b",
                format!("{name} achieves a lower V_F,test than IRL"),
                Metric::VF,
                Opponent::Learner(Irl),
                Direction::Less,
            ),
        ];
        for (source, statement, metric, b, direction) in specs {
            let spec = ClaimSpec {
                source: source.into(),
                statement,
                scenario: scenario.into(),
                metric,
                statistic: Statistic::Final,
                a: l,
                b,
                direction,
            };
            out.push(evaluate(&spec, r)?);
        }
    }
    Ok(out)
}

impl Domain for Factory {
    fn name(&self) -> &'static str {
        "factory"
    }

    fn about(&self) -> &'static str {
        "section 4.2, Figure 5: the Factory benchmark, 512 states"
    }

    fn options(&self) -> &'static [&'static str] {
        OPTIONS
    }

    fn scenarios(&self) -> &'static [&'static str] {
        &["factory"]
    }

    fn instance_options(&self) -> &'static [&'static str] {
        &["variant"]
    }

    fn instance(
        &self,
        request: &InstanceRequest,
        _: &dyn Progress,
    ) -> Result<Instance, DomainError> {
        let name = request.checked_scenario(self)?;
        let variant = match request.options.get("variant") {
            Some(v) => parse_variant(v)?,
            None => FactoryVariant::Canonical,
        };
        let (transition, features) = build(variant)?.into_parts();
        Ok(Instance {
            scenario: name.to_string(),
            transition: transition.into(),
            features,
            w_d: W_D.to_vec(),
            w_f: W_F.to_vec(),
            demonstrations: None,
        })
    }

    fn reproduce(
        &self,
        request: &Request,
        progress: &dyn Progress,
    ) -> Result<Vec<Reproduction>, DomainError> {
        Ok(vec![self.run(request, progress)?])
    }
}
