//! `cargo xtask bench --models convergence`: planner calls and seconds to a
//! converged reward for each optimizer of `irl-maxent`.
//!
//! Three models, each with exact expert feature expectations (so the dual's
//! optimum has mismatch 0 and every optimizer can reach it):
//!
//! - `grid`: the gridworld's contrasting scenario, D's expert (`reach_avoid`)
//!   from 50 start states drawn uniformly without replacement (seeded),
//!   h = 15, to a feature mismatch of 1e-6;
//! - `factory`: the Factory (canonical), D's expert (`W_D`) from 50 start
//!   states, h = 15, to 1e-6;
//! - `paper_scale`: the core benchmark's synthetic model (837,808 states x 9
//!   actions, successors within +-1024 states, 1,401 sparse binary state
//!   features), its expert weights, uniform start, h = 15, to 1e-4
//!   (`--quick`: 50,000 states).
//!
//! Each optimizer runs with its defaults: the fixed step at the paper's 0.08,
//! Adam at step 0.1 (absolute, as `AdamScale::Auto` gives MCE IRL; betas 0.9
//! / 0.999), L-BFGS with memory 10; planner calls include the probes of an
//! unbounded dual (`irl_maxent::watch`) and the replan of the returned
//! iterate. Every run
//! has the same planner-call budget (20,000 on the simulated domains, 300
//! at paper scale; `--quick` 2,000 and 100); a run that spends it has not
//! converged, and the ratio of L-BFGS's calls to the fixed step's is then an
//! upper bound (`lbfgs_over_fixed_calls_at_most`). The mismatch is the
//! max-norm `max_k |mu_pi,k - mu~_k|`. Results go to
//! `target/bench/convergence.json` as
//! `<model>.<fixed|adam|lbfgs>.{planner_calls, seconds, final_mismatch, converged}`.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::Result;
use irl_maxent::{Adam, Demonstrations, Lbfgs, LearnConfig, MaxEntIrl, Optimizer, StopReason};
use irlf_experiment::domain::{InstanceRequest, Silent};
use mdp_core::{with_transition, Dynamics, Features, Par, StartDistribution, SyntheticMdp};
use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use soft_planner::PlanSpec;

/// The horizon of every model.
const HORIZON: usize = 15;
/// The paper's step for the simulated domains, used for the fixed step.
const FIXED_STEP: f64 = irlf_experiment::Protocol::AUTHORS_LEARNING_RATE;
/// D's start states on the simulated domains.
const N_STARTS: usize = 50;

/// `convergence.json`: each compared model under its name, and the
/// settings.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    #[serde(flatten)]
    models: BTreeMap<String, Compared>,
    settings: Settings,
}

/// How the comparison ran.
#[derive(Clone, Debug, Serialize)]
struct Settings {
    horizon: usize,
    fixed_step: f64,
    adam: String,
    lbfgs: String,
    mismatch: &'static str,
    seed: u64,
    quick: bool,
    threads: usize,
}

/// Every optimizer on one model.
#[derive(Clone, Debug, Serialize)]
struct Compared {
    model: ModelSize,
    target_mismatch: f64,
    budget_planner_calls: usize,
    fixed: Run,
    adam: Run,
    lbfgs: Run,
    /// L-BFGS's planner calls over the fixed step's, when both converged.
    #[serde(skip_serializing_if = "Option::is_none")]
    lbfgs_over_fixed_calls: Option<f64>,
    /// The same when only L-BFGS converged: the fixed step's calls are its
    /// budget, so the ratio bounds the true one from above.
    #[serde(skip_serializing_if = "Option::is_none")]
    lbfgs_over_fixed_calls_at_most: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
struct ModelSize {
    n_states: usize,
    n_actions: usize,
    n_features: usize,
}

/// One optimizer's fit.
#[derive(Clone, Debug, Serialize)]
struct Run {
    planner_calls: usize,
    iterates: usize,
    seconds: f64,
    final_mismatch: f64,
    converged: bool,
    stop: String,
}

impl Compared {
    /// The three runs with their optimizers' names.
    fn runs(&self) -> [(&'static str, &Run); 3] {
        [
            ("fixed", &self.fixed),
            ("adam", &self.adam),
            ("lbfgs", &self.lbfgs),
        ]
    }
}

/// Every optimizer on each of `list` whose model is fixed (not generated
/// and learned), from its first scenario's D ground truth: in the registry,
/// the gridworld's contrasting scenario (D's reward `reach_avoid`) and the
/// Factory (canonical, `W_D`).
fn compare_domains(
    list: Vec<Box<dyn irlf_domains::Domain>>,
    seed: u64,
    budget: usize,
) -> Result<BTreeMap<String, Compared>> {
    let mut report = BTreeMap::new();
    for domain in list.into_iter().filter(|d| !d.instance_is_generated()) {
        let name = domain.name();
        let instance = domain
            .instance(&InstanceRequest::new(), &Silent)
            .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        let start = random_starts(instance.transition.n_states(), seed)?;
        let result = with_transition!(&instance.transition, |t| compare(
            name,
            t,
            &instance.features,
            &instance.w_d,
            start,
            1e-6,
            budget,
        ))?;
        report.insert(name.into(), result);
    }
    Ok(report)
}

/// Runs the comparison and returns the report (also printed as a table).
pub fn run(quick: bool, seed: u64) -> Result<Report> {
    let (budget_small, budget_large) = if quick { (2_000, 100) } else { (20_000, 300) };
    let mut report = BTreeMap::new();

    report.extend(compare_domains(
        irlf_domains::registry(),
        seed,
        budget_small,
    )?);

    let n_states = if quick { 50_000 } else { 837_808 };
    eprintln!("building the paper-scale model ({n_states} states)");
    let big = SyntheticMdp {
        n_states,
        successor_window: Some(1024),
        ..SyntheticMdp::paper_scale(seed)
    }
    .build()?;
    let k = big.features().n_features();
    // The core benchmark's expert weights.
    let w: Vec<f64> = (0..k)
        .map(|i| ((i * 37 % 101) as f64 / 101.0 - 0.5) * 2.0)
        .collect();
    report.insert(
        "paper_scale".into(),
        compare(
            "paper_scale",
            big.transition(),
            big.features(),
            &w,
            StartDistribution::uniform(n_states),
            1e-4,
            budget_large,
        )?,
    );
    let report = Report {
        models: report,
        settings: Settings {
            horizon: HORIZON,
            fixed_step: FIXED_STEP,
            adam: format!("{}", Optimizer::Adam(Adam::default())),
            lbfgs: format!("{}", Optimizer::Lbfgs(Lbfgs::default())),
            mismatch: "max-norm",
            seed,
            quick,
            threads: rayon::current_num_threads(),
        },
    };
    print_table(&report);
    Ok(report)
}

/// A start distribution uniform over `N_STARTS` distinct seeded states.
fn random_starts(n_states: usize, seed: u64) -> Result<StartDistribution> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let states: Vec<u32> = sample(&mut rng, n_states, N_STARTS.min(n_states))
        .into_iter()
        .map(|s| s as u32)
        .collect();
    Ok(StartDistribution::from_states(&states, n_states)?)
}

/// Every optimizer on one model from the expert `w_star`'s exact
/// expectations, to `target` within `budget` planner calls.
fn compare<D: Dynamics + Sync>(
    name: &str,
    dynamics: &D,
    phi: &Features,
    w_star: &[f64],
    start: StartDistribution,
    target: f64,
    budget: usize,
) -> Result<Compared> {
    let spec = PlanSpec::time_indexed(HORIZON);
    let mu = feature_expect::of_weights(dynamics, phi, w_star, spec, &start, Par::Rayon)?;
    let demos = Demonstrations::from_expectations(mu, start, phi)?;
    let mut runs = Vec::with_capacity(3);
    for optimizer in [
        Optimizer::Fixed,
        Optimizer::Adam(Adam::default()),
        Optimizer::Lbfgs(Lbfgs::default()),
    ] {
        let config = LearnConfig {
            learning_rate: FIXED_STEP,
            optimizer,
            max_iterations: budget,
            tolerance: target,
            max_planner_calls: Some(budget),
            ..LearnConfig::new(HORIZON)
        };
        let t0 = Instant::now();
        let fit = MaxEntIrl::new(config).fit(dynamics, phi, &demos)?;
        let seconds = t0.elapsed().as_secs_f64();
        let last = fit.history.last().expect("at least one iterate");
        eprintln!(
            "{name} {}: {} planner calls, {seconds:.1} s, mismatch {:.3e} ({})",
            optimizer.name(),
            fit.planner_calls,
            last.feature_mismatch,
            fit.stop
        );
        runs.push(Run {
            planner_calls: fit.planner_calls,
            iterates: fit.history.len(),
            seconds,
            final_mismatch: last.feature_mismatch,
            converged: matches!(fit.stop, StopReason::Converged { .. }),
            stop: fit.stop.to_string(),
        });
    }
    let [fixed, adam, lbfgs]: [Run; 3] = runs.try_into().expect("three optimizers");
    let ratio = lbfgs.planner_calls as f64 / fixed.planner_calls as f64;
    let converged = lbfgs.converged.then_some(ratio);
    Ok(Compared {
        model: ModelSize {
            n_states: dynamics.n_states(),
            n_actions: dynamics.n_actions(),
            n_features: phi.n_features(),
        },
        target_mismatch: target,
        budget_planner_calls: budget,
        lbfgs_over_fixed_calls: converged.filter(|_| fixed.converged),
        lbfgs_over_fixed_calls_at_most: converged.filter(|_| !fixed.converged),
        fixed,
        adam,
        lbfgs,
    })
}

fn print_table(report: &Report) {
    println!(
        "\nTime to a converged reward (max-norm feature mismatch; h = {HORIZON}; fixed step {FIXED_STEP})\n"
    );
    println!(
        "| model | target | optimizer | planner calls | seconds | final mismatch | converged |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (model, m) in &report.models {
        for (o, r) in m.runs() {
            println!(
                "| {model} ({} states) | {:e} | {o} | {} | {:.2} | {:.2e} | {} |",
                m.model.n_states,
                m.target_mismatch,
                r.planner_calls,
                r.seconds,
                r.final_mismatch,
                if r.converged {
                    "yes".to_string()
                } else {
                    format!("no (budget {})", m.budget_planner_calls)
                }
            );
        }
    }
    println!();
    for (model, m) in &report.models {
        if let Some(r) = m.lbfgs_over_fixed_calls {
            println!("{model}: L-BFGS needs {r:.4} of the fixed step's planner calls");
        } else if let Some(r) = m.lbfgs_over_fixed_calls_at_most {
            println!(
                "{model}: L-BFGS needs at most {r:.4} of the fixed step's planner calls (the fixed step did not converge within its budget)"
            );
        } else {
            println!("{model}: L-BFGS did not converge within its budget");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_domain_the_bench_was_not_written_for_is_compared_from_the_registry() {
        let models = compare_domains(vec![Box::new(irlf_domains::example::Example)], 7, 2_000)
            .expect("runs");
        assert_eq!(models.keys().collect::<Vec<_>>(), ["example"]);
        let m = &models["example"];
        assert_eq!(m.model.n_states, 2);
        for (o, r) in m.runs() {
            assert!(r.converged, "{o}: {r:?}");
        }
        // Both converged: the ratio is exact, and it is in the file.
        assert!(m.lbfgs_over_fixed_calls.is_some() && m.lbfgs_over_fixed_calls_at_most.is_none());
        let v = serde_json::to_value(&models).unwrap();
        assert_eq!(v["example"]["lbfgs"]["converged"], serde_json::json!(true));
        assert!(v["example"].get("lbfgs_over_fixed_calls_at_most").is_none());
    }
}
