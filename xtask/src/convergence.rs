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

use std::time::Instant;

use anyhow::Result;
use experiment::domain::{InstanceRequest, Silent};
use irl_maxent::{Adam, Demonstrations, Lbfgs, LearnConfig, MaxEntIrl, Optimizer, StopReason};
use mdp_core::{with_transition, Dynamics, Features, Par, StartDistribution, SyntheticMdp};
use rand::seq::index::sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use soft_planner::PlanSpec;

/// The horizon of every model.
const HORIZON: usize = 15;
/// The paper's step for the simulated domains, used for the fixed step.
const FIXED_STEP: f64 = experiment::Protocol::AUTHORS_LEARNING_RATE;
/// D's start states on the simulated domains.
const N_STARTS: usize = 50;

/// Every optimizer on each of `list` whose model is fixed (not generated
/// and learned), from its first scenario's D ground truth: in the registry,
/// the gridworld's contrasting scenario (D's reward `reach_avoid`) and the
/// Factory (canonical, `W_D`).
fn compare_domains(
    list: Vec<Box<dyn domains::Domain>>,
    seed: u64,
    budget: usize,
) -> Result<serde_json::Map<String, Value>> {
    let mut report = serde_json::Map::new();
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
pub fn run(quick: bool, seed: u64) -> Result<Value> {
    let (budget_small, budget_large) = if quick { (2_000, 100) } else { (20_000, 300) };
    let mut report = serde_json::Map::new();

    report.extend(compare_domains(domains::registry(), seed, budget_small)?);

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
    report.insert(
        "settings".into(),
        json!({
            "horizon": HORIZON,
            "fixed_step": FIXED_STEP,
            "adam": format!("{}", Optimizer::Adam(Adam::default())),
            "lbfgs": format!("{}", Optimizer::Lbfgs(Lbfgs::default())),
            "mismatch": "max-norm",
            "seed": seed,
            "quick": quick,
            "threads": rayon::current_num_threads(),
        }),
    );
    let report = Value::Object(report);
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
) -> Result<Value> {
    let spec = PlanSpec::time_indexed(HORIZON);
    let mu = feature_expect::of_weights(dynamics, phi, w_star, spec, &start, Par::Rayon)?;
    let demos = Demonstrations::from_expectations(mu, start, phi)?;
    let mut out = serde_json::Map::new();
    out.insert(
        "model".into(),
        json!({
            "n_states": dynamics.n_states(),
            "n_actions": dynamics.n_actions(),
            "n_features": phi.n_features(),
        }),
    );
    out.insert("target_mismatch".into(), json!(target));
    out.insert("budget_planner_calls".into(), json!(budget));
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
        let converged = matches!(fit.stop, StopReason::Converged { .. });
        eprintln!(
            "{name} {}: {} planner calls, {seconds:.1} s, mismatch {:.3e} ({})",
            optimizer.name(),
            fit.planner_calls,
            last.feature_mismatch,
            fit.stop
        );
        out.insert(
            optimizer.name().into(),
            json!({
                "planner_calls": fit.planner_calls,
                "iterates": fit.history.len(),
                "seconds": seconds,
                "final_mismatch": last.feature_mismatch,
                "converged": converged,
                "stop": fit.stop.to_string(),
            }),
        );
    }
    let calls = |o: &str| out[o]["planner_calls"].as_f64().unwrap_or(f64::NAN);
    let ratio = calls("lbfgs") / calls("fixed");
    // With an unconverged fixed step its calls are only the budget, so the
    // ratio is an upper bound of the true one.
    let key = if out["fixed"]["converged"] == json!(true) {
        "lbfgs_over_fixed_calls"
    } else {
        "lbfgs_over_fixed_calls_at_most"
    };
    if out["lbfgs"]["converged"] == json!(true) {
        out.insert(key.into(), json!(ratio));
    }
    Ok(Value::Object(out))
}

/// The report's compared models (each entry with a `model` section), by
/// name.
fn compared(report: &Value) -> impl Iterator<Item = (&String, &Value)> {
    report
        .as_object()
        .into_iter()
        .flatten()
        .filter(|(_, m)| m.get("model").is_some())
}

fn print_table(report: &Value) {
    println!(
        "\nTime to a converged reward (max-norm feature mismatch; h = {HORIZON}; fixed step {FIXED_STEP})\n"
    );
    println!(
        "| model | target | optimizer | planner calls | seconds | final mismatch | converged |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (model, m) in compared(report) {
        for o in ["fixed", "adam", "lbfgs"] {
            let r = &m[o];
            println!(
                "| {model} ({} states) | {:e} | {o} | {} | {:.2} | {:.2e} | {} |",
                m["model"]["n_states"],
                m["target_mismatch"].as_f64().unwrap_or(f64::NAN),
                r["planner_calls"],
                r["seconds"].as_f64().unwrap_or(f64::NAN),
                r["final_mismatch"].as_f64().unwrap_or(f64::NAN),
                if r["converged"] == json!(true) {
                    "yes".to_string()
                } else {
                    format!("no (budget {})", m["budget_planner_calls"])
                }
            );
        }
    }
    println!();
    for (model, m) in compared(report) {
        if let Some(r) = m["lbfgs_over_fixed_calls"].as_f64() {
            println!("{model}: L-BFGS needs {r:.4} of the fixed step's planner calls");
        } else if let Some(r) = m["lbfgs_over_fixed_calls_at_most"].as_f64() {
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
        let report =
            compare_domains(vec![Box::new(domains::example::Example)], 7, 2_000).expect("runs");
        let m = &report["example"];
        assert_eq!(m["model"]["n_states"], json!(2));
        for o in ["fixed", "adam", "lbfgs"] {
            assert_eq!(m[o]["converged"], json!(true), "{o}: {}", m[o]);
        }
        // The print-out finds it as well.
        let v = Value::Object(report);
        assert_eq!(
            compared(&v).map(|(k, _)| k.as_str()).collect::<Vec<_>>(),
            ["example"]
        );
    }
}
