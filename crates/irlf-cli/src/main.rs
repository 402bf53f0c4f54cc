//! The `irlf` command: inspect, plan, learn, evaluate and export MDP bundles
//! written with NumPy/SciPy. Exit codes: 0 ok, 2 bad input or usage,
//! 1 internal error (for example an unwritable output).
#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

mod export;
mod learn;

use clap::{Args, Parser, Subcommand, ValueEnum};
use feature_expect::{feature_expectations, value, ForwardPass};
use irlf_cli::bundle::{read_bundle, read_start, read_weights};
use irlf_cli::npz::{Limits, Npz};
use irlf_cli::output::{check_finite, check_outputs, write_outputs, Output};
use irlf_cli::write::Out;
use irlf_cli::{CliError, Result};
use mdp_core::{
    with_transition, AnyTransition, CompactTransition, Mdp, Par, StartDistribution, Transition,
};
use serde_json::json;
use soft_planner::{PlanSpec, Policy, SoftPlanner};

#[derive(Parser)]
#[command(
    name = "irlf",
    version,
    about = "MCE IRL and IRL from failure on NumPy/SciPy MDP bundles"
)]
struct Cli {
    /// Machine-readable JSON on stdout.
    #[arg(long, global = true)]
    json: bool,
    /// No progress bar.
    #[arg(long, global = true)]
    quiet: bool,
    /// The most bytes an input file may hold, and an .npz archive's arrays
    /// decode to (default 4 GiB, or the environment variable
    /// IRLF_MAX_DECODED_BYTES).
    #[arg(long, global = true)]
    max_decoded_bytes: Option<u64>,
    /// The most bytes a fit may hold in feature-sized vectors (default the
    /// environment variable IRLF_MAX_MEMORY, else the memory available).
    #[arg(long, global = true)]
    max_memory: Option<u64>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum Algo {
    Maxent,
    Irlf,
}

/// What Adam's step is measured in (`--adam-scale`).
#[derive(Clone, Copy, Debug, ValueEnum)]
enum AdamScaleArg {
    Auto,
    Absolute,
    Relative,
}

/// How `w^D` moves (`--optimizer`).
#[derive(Clone, Copy, ValueEnum)]
enum OptimizerArg {
    /// The paper's fixed step `--step`.
    Fixed,
    /// Adam with step `--step`, betas 0.9 / 0.999.
    Adam,
    /// L-BFGS with a line search (MCE IRL only; ignores `--step`).
    Lbfgs,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a bundle and print its sizes.
    Inspect {
        /// The model bundle (.npz: a SciPy CSR transition and its features).
        mdp: PathBuf,
    },
    /// Soft value iteration and a forward pass.
    Plan {
        /// The model bundle (.npz: a SciPy CSR transition and its features).
        mdp: PathBuf,
        /// The reward weights w (.npy float64 (K,) or a JSON list).
        #[arg(long)]
        weights: PathBuf,
        /// The horizon h: the number of decisions (of discounted sweeps with
        /// --stationary).
        #[arg(long)]
        horizon: usize,
        /// The discount gamma in (0, 1] of the values and the visitation.
        #[arg(long, default_value_t = 1.0)]
        discount: f64,
        /// A stationary policy from `horizon` discounted sweeps.
        #[arg(long)]
        stationary: bool,
        #[command(flatten)]
        storage: Storage,
        /// Start distribution (.npy (S,) or JSON list of states); uniform if absent.
        #[arg(long)]
        start: Option<PathBuf>,
        /// Leave the policy out of the result (visitation and feature
        /// expectations only; the policy is the largest array by far).
        #[arg(long)]
        no_policy: bool,
        /// Where the result goes (.npz).
        #[arg(long)]
        out: PathBuf,
    },
    /// MCE IRL or IRLF from demonstrations.
    Learn(learn::LearnArgs),
    /// The value w . mu of a policy from a start distribution.
    Evaluate {
        /// The model bundle (.npz: a SciPy CSR transition and its features).
        mdp: PathBuf,
        /// The reward weights w (.npy float64 (K,) or a JSON list).
        #[arg(long)]
        weights: PathBuf,
        /// A policy as `plan` or `learn` wrote it (.npz with `policy`).
        #[arg(long)]
        policy: PathBuf,
        /// The start distribution (.npy (S,) or JSON list of states).
        #[arg(long)]
        start: PathBuf,
        #[command(flatten)]
        storage: Storage,
    },
    /// Write a built-in domain as a bundle, with its ground-truth weights.
    Export {
        /// A domain of the registry.
        #[arg(value_parser = clap::builder::PossibleValuesParser::new(irlf_domains::names()))]
        domain: String,
        /// The domain's scenario (the gridworld's contrasting, overlapping or
        /// complementary); its default if absent.
        #[arg(long)]
        scenario: Option<String>,
        /// Where the bundle goes (.npz).
        #[arg(long)]
        out: PathBuf,
        /// socialnav: the quick preset's 9 x 9 grid instead of the full 15 x 15.
        #[arg(long)]
        quick: bool,
        /// socialnav: read and keep the learned ground truth in this folder
        /// (the reproduction keeps it in results/socialnav/cache).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// socialnav: the seed of the generated runs.
        #[arg(long, default_value_t = 2016)]
        seed: u64,
    },
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    let json = cli.json;
    match run(cli) {
        Ok(()) => {}
        Err(e) => {
            if json {
                say(&json!({"error": e.to_string(), "exit_code": e.exit_code()}).to_string());
            }
            eprintln!("irlf: error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}

fn emit(json: bool, value: serde_json::Value, text: String) {
    if json {
        say(&value.to_string());
    } else {
        say(&text);
    }
}

/// Prints a line on stdout. A reader that has gone away (`irlf inspect x |
/// head -0`) ends the process quietly with status 0, as for other command
/// line tools; any other failure to write is exit code 1.
fn say(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{line}").and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("irlf: error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// The policy array and its horizon (a stationary policy is applied for
/// `horizon` steps).
fn policy_arrays(p: &Policy) -> [Out<'_>; 2] {
    let (s, a) = (p.n_states(), p.n_actions());
    let policy = if p.is_stationary() {
        Out::f64s("policy", &[s, a], p.probs())
    } else {
        Out::f64s("policy", &[p.horizon(), s, a], p.probs())
    };
    [
        policy,
        Out::i64s_owned("horizon", &[], vec![p.horizon() as i64]),
    ]
}

/// How the transition is stored for the run (shared by `plan`, `learn` and
/// `evaluate`).
#[derive(Args)]
struct Storage {
    /// Run on the transition with f32 probabilities and u32 row pointers
    /// (36 % fewer bytes per sweep; each probability rounded by at most
    /// 6e-8 relative).
    #[arg(long)]
    compact: bool,
}

impl Storage {
    /// The transition the algorithms run on: the exact model, or its
    /// compact form (`--compact`), which replaces it (the f64 rows are
    /// dropped once the f32 ones are built).
    fn transition(&self, t: Transition) -> Result<AnyTransition> {
        Ok(if self.compact {
            CompactTransition::from_transition(&t)?.into()
        } else {
            t.into()
        })
    }
}

/// The longest horizon a command accepts, from a flag or a policy file: a
/// horizon-h pass costs h sweeps over the model, and a stationary policy's
/// horizon costs no memory, so only this bound keeps `evaluate` from running
/// for ever on a file that claims 10^15 steps.
const MAX_HORIZON: usize = 1_000_000;

fn check_horizon(h: usize, source: &str) -> Result<()> {
    if h > MAX_HORIZON {
        return Err(CliError::Usage(format!(
            "{source}: horizon {h} is above the limit of {MAX_HORIZON} steps"
        )));
    }
    Ok(())
}

/// The global flags every subcommand reads.
struct Globals {
    json: bool,
    quiet: bool,
    max_memory: Option<u64>,
    limits: Limits,
}

fn run(cli: Cli) -> Result<()> {
    let json = cli.json;
    let limits = match cli.max_decoded_bytes {
        Some(0) => {
            return Err(CliError::Usage(
                "--max-decoded-bytes must be positive".into(),
            ))
        }
        Some(b) => Limits {
            max_decoded_bytes: b,
        },
        None => Limits::from_env()?,
    };
    let globals = Globals {
        json,
        quiet: cli.quiet,
        max_memory: cli.max_memory,
        limits,
    };
    let limits = &globals.limits;
    match cli.command {
        Command::Inspect { mdp } => {
            let m = read_bundle(&mdp, limits)?;
            let t = m.transition();
            let phi = m.features();
            let bytes = t.memory_bytes() + phi.memory_bytes();
            emit(
                json,
                json!({"n_states": m.n_states(), "n_actions": m.n_actions(), "n_features": phi.n_features(), "nnz": t.nnz(),
                       "features": if phi.is_sparse() { "sparse" } else { "dense" }, "support": phi.support().name(), "memory_bytes": bytes, "valid": true}),
                format!(
                    "{}: valid\n  states {}\n  actions {}\n  features {} ({}, {})\n  transition non-zeros {}\n  memory {:.1} MB",
                    mdp.display(), m.n_states(), m.n_actions(), phi.n_features(), if phi.is_sparse() { "sparse" } else { "dense" }, phi.support().name(), t.nnz(), bytes as f64 / 1e6
                ),
            );
        }
        Command::Plan {
            mdp,
            weights,
            horizon,
            discount,
            stationary,
            storage,
            start,
            no_policy,
            out,
        } => {
            check_horizon(horizon, "--horizon")?;
            let mut inputs = vec![mdp.as_path(), weights.as_path()];
            inputs.extend(start.as_deref());
            check_outputs(&[&out], &inputs)?;
            let (t, phi) = read_bundle(&mdp, limits)?.into_parts();
            let model = storage.transition(t)?;
            let s_n = model.n_states();
            let w = read_weights(&weights, &phi, limits)?;
            let spec = if stationary {
                PlanSpec::stationary(horizon, discount, horizon)
            } else {
                PlanSpec::time_indexed(horizon).with_discount(discount)
            };
            let reward = phi.reward(&w);
            let pi = with_transition!(&model, |t| SoftPlanner::new(spec, Par::Rayon)
                .plan(t, &reward))?;
            let start = match start {
                Some(p) => read_start(&p, s_n, limits)?,
                None => StartDistribution::uniform(s_n),
            };
            let occ = with_transition!(&model, |t| ForwardPass::new(Par::Rayon).occupancy(
                t,
                &pi,
                &[&start],
                discount
            ))?;
            let mu = feature_expectations(&occ, &phi, Par::Rayon)?.remove(0);
            let visitation = occ.state_action(0);
            let mut arrays: Vec<Out> = if no_policy {
                Vec::new()
            } else {
                policy_arrays(&pi).into_iter().collect()
            };
            arrays.extend([
                Out::f64s("state_action_visitation", &[visitation.len()], &visitation),
                Out::f64s("feature_expectations", &[mu.len()], &mu),
            ]);
            check_finite(&arrays)?;
            write_outputs(vec![(&out, Output::Npz(&arrays))])?;
            let v = value(&w, &mu);
            emit(
                json,
                json!({"out": out.to_string_lossy(), "value": v, "feature_expectations": mu}),
                format!("wrote {} (value w . mu = {v})", out.display()),
            );
        }
        Command::Learn(args) => learn::learn(args, &globals)?,
        Command::Evaluate {
            mdp,
            weights,
            policy,
            start,
            storage,
        } => {
            let m = read_bundle(&mdp, limits)?;
            let w = read_weights(&weights, m.features(), limits)?;
            let pi = read_policy(&policy, &m, limits)?;
            let start = read_start(&start, m.n_states(), limits)?;
            let (t, phi) = m.into_parts();
            let model = storage.transition(t)?;
            let mu = with_transition!(&model, |t| feature_expect::of_policy(
                t,
                &phi,
                &pi,
                &start,
                1.0,
                Par::Rayon
            ))?;
            let v = value(&w, &mu);
            check_finite(&[
                Out::f64s("value", &[1], &[v]),
                Out::f64s("feature_expectations", &[mu.len()], &mu),
            ])?;
            emit(
                json,
                json!({"value": v, "feature_expectations": mu, "horizon": pi.horizon()}),
                format!("{v}"),
            );
        }
        Command::Export {
            domain,
            scenario,
            out,
            quick,
            cache,
            seed,
        } => export::export(json, &domain, scenario, &out, quick, cache.as_deref(), seed)?,
    }
    Ok(())
}

fn progress(quiet: bool, n: u64) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(n);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "learning [{bar:30}] {pos}/{len} iterations ({elapsed})",
        )
        .expect("valid template"),
    );
    bar
}

fn read_policy(path: &Path, m: &Mdp, limits: &Limits) -> Result<Policy> {
    let mut npz = Npz::open(path, limits)?;
    // The shape is checked on the header, before the values are decoded.
    let header = npz.float_header("policy")?;
    let (s_n, a_n) = (m.n_states() as u64, m.n_actions() as u64);
    let (h, stationary) = match *header.shape.as_slice() {
        [h, s, a] if s == s_n && a == a_n => (h as usize, false),
        [s, a] if s == s_n && a == a_n => (1, true),
        _ => {
            return Err(CliError::input(
                path,
                format!(
                    "`policy` has shape {}; expected (h, {s_n}, {a_n}) or ({s_n}, {a_n})",
                    header.shape_string()
                ),
            ))
        }
    };
    // A stationary policy is applied for `horizon` steps (written by `plan`
    // and `learn`); without it, for one step.
    let h = if stationary && npz.has("horizon") {
        let h = npz.scalar("horizon")?;
        if h < 1 {
            return Err(CliError::input(
                path,
                format!("`horizon` = {h} must be at least 1"),
            ));
        }
        h as usize
    } else {
        h
    };
    if h > MAX_HORIZON {
        return Err(CliError::input(
            path,
            format!("`horizon` = {h} is above the limit of {MAX_HORIZON} steps"),
        ));
    }
    let p = npz.f64s_of("policy")?;
    Policy::from_probs(m.n_states(), m.n_actions(), h, stationary, p.data)
        .map_err(|e| CliError::input(path, e.to_string()))
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    #[test]
    fn every_argument_of_every_subcommand_has_a_help_line() {
        let cli = super::Cli::command();
        let mut missing = Vec::new();
        for sub in cli.get_subcommands() {
            for arg in sub.get_arguments() {
                if arg.get_help().is_none() && arg.get_id() != "help" {
                    missing.push(format!("irlf {} {}", sub.get_name(), arg.get_id()));
                }
            }
        }
        assert!(missing.is_empty(), "no help line: {missing:?}");
    }
}
