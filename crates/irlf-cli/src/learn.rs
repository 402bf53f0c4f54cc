//! `irlf learn`: MCE IRL or IRLF from demonstrations, with one set of
//! failed demonstrations or several kinds of failure (one `--failure` per
//! kind). The driver reads its stages in order: the kinds and their
//! `lambda`s from the flags, the inputs, the configuration, the fit and
//! the outputs.

use std::path::{Path, PathBuf};

use clap::Args;
use feature_expect::{feature_expectations, ForwardPass};
use irl_maxent::{
    Adam, AdamScale, Demonstrations, Fit, InitialWeights, IterationView, Lbfgs, LearnConfig,
    MaxEntIrl, Optimizer, Returned,
};
use irlf::{FailureKind, Failures, Irlf, IrlfConfig, Lambda};
use irlf_cli::bundle::{read_bundle, read_demos};
use irlf_cli::npz::Limits;
use irlf_cli::output::{
    check_finite, check_outputs, write_outputs, KindSummary, LearnSummary, Output,
};
use irlf_cli::write::Out;
use irlf_cli::{CliError, Result};
use mdp_core::{with_transition, AnyTransition, Features, Par};
use serde_json::json;

use crate::{check_horizon, emit, policy_arrays, progress, AdamScaleArg, Algo, OptimizerArg};
use crate::{Globals, Storage};

/// The arguments of `irlf learn`.
#[derive(Args)]
pub(crate) struct LearnArgs {
    /// The model bundle (.npz: a SciPy CSR transition and its features).
    mdp: PathBuf,
    /// The successful demonstrations (JSON Lines, one trajectory a line).
    #[arg(long)]
    success: PathBuf,
    /// Failed demonstrations (JSON Lines), for --algo irlf. Give it once per
    /// kind of failure: FILE names the kind after the file's stem, NAME=FILE
    /// names it NAME (letters, digits, '_' and '-'). One set is the paper's
    /// IRLF; several learn one w^F_k and lambda_k per kind.
    #[arg(long = "failure", value_name = "[NAME=]FILE")]
    failures: Vec<String>,
    /// MCE IRL, or IRLF (with --failure).
    #[arg(long, value_enum, default_value_t = Algo::Maxent)]
    algo: Algo,
    /// The horizon h: the number of decisions in a trajectory (the
    /// demonstrations' length).
    #[arg(long)]
    horizon: usize,
    /// The most iterations of the learner.
    #[arg(long, default_value_t = 100)]
    iterations: usize,
    /// How w^D moves: the paper's fixed step, Adam, or L-BFGS (MCE IRL only).
    #[arg(long, value_enum, default_value_t = OptimizerArg::Fixed)]
    optimizer: OptimizerArg,
    /// Step size of the fixed step and of Adam.
    #[arg(long, default_value_t = 0.1)]
    step: f64,
    /// What Adam's --step is measured in: absolute (each weight moves by about --step per
    /// iteration), relative (times the first gradient's max-norm), or auto (relative for
    /// IRLF, absolute for MCE IRL).
    #[arg(long, value_enum, default_value_t = AdamScaleArg::Auto)]
    adam_scale: AdamScaleArg,
    /// lambda of eq. (38), the first one when annealed (IRLF): a number for
    /// every kind (default 1/0.9), or NAME=NUMBER for the kind NAME; repeat
    /// it for several kinds.
    #[arg(long = "lambda", value_name = "[NAME=]LAMBDA")]
    lambdas: Vec<String>,
    /// Anneal every kind's lambda by this factor per iteration (IRLF).
    #[arg(long)]
    lambda_decay: Option<f64>,
    /// The floor an annealed lambda stops at (with --lambda-decay; default
    /// the kind's first lambda).
    #[arg(long)]
    lambda_min: Option<f64>,
    /// Stop when the gradient (max-norm; the feature mismatch without --l2) is below this.
    #[arg(long, default_value_t = 1e-6)]
    tolerance: f64,
    /// L2 penalty (l2/2)|w^D|^2 on the dual: a minimiser always exists, where
    /// mu_pi - mu~ = -l2 w (for demonstrations no policy of the model matches exactly).
    #[arg(long, default_value_t = 0.0)]
    l2: f64,
    /// Return the last iterate rather than the one of smallest gradient.
    #[arg(long)]
    last: bool,
    /// Do not check the demonstrations' steps against the model (a step of probability
    /// zero is otherwise an error).
    #[arg(long)]
    unchecked_demos: bool,
    /// Stop when the dual's relative change between iterates is at most this.
    #[arg(long, default_value_t = 0.0)]
    dual_tolerance: f64,
    /// Stop before planning more than this many times.
    #[arg(long)]
    max_planner_calls: Option<usize>,
    /// Random initial weights (uniform on [-0.1, 0.1]) from this seed; zeros if absent.
    #[arg(long)]
    seed: Option<u64>,
    #[command(flatten)]
    storage: Storage,
    /// Where the result goes (.npz); its summary goes beside it as OUT.json.
    #[arg(long)]
    out: PathBuf,
}

/// One kind of failure as the flags name it.
struct KindArg {
    name: String,
    path: PathBuf,
    lambda: f64,
}

/// The default `lambda` of eq. (38): the paper's `1 / 0.9`.
const DEFAULT_LAMBDA: f64 = 1.0 / 0.9;

/// Whether `name` may name a kind (it becomes part of an array's name).
fn is_kind_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// The kinds of `--failure` with their `lambda` from `--lambda`.
///
/// # Errors
/// [`CliError::Usage`] for a name given twice, a file with no usable stem,
/// a `--lambda` that is not a number or names no kind, or two global ones.
fn kinds(failures: &[String], lambdas: &[String]) -> Result<Vec<KindArg>> {
    let usage = |m: String| CliError::Usage(m);
    let mut kinds: Vec<KindArg> = Vec::with_capacity(failures.len());
    for arg in failures {
        let (name, path) = match arg.split_once('=') {
            Some((name, path)) if is_kind_name(name) => (name.to_string(), PathBuf::from(path)),
            _ => {
                let path = PathBuf::from(arg);
                let stem = path.file_stem().map(|s| s.to_string_lossy().to_string());
                match stem {
                    Some(stem) if is_kind_name(&stem) => (stem, path),
                    _ => {
                        return Err(usage(format!(
                            "--failure {arg}: the file's stem cannot name a kind of failure \
                             (letters, digits, '_' and '-'); name it: --failure NAME={arg}"
                        )))
                    }
                }
            }
        };
        if kinds.iter().any(|k| k.name == name) {
            return Err(usage(format!(
                "--failure {arg}: a kind named {name} is already given; name each kind once (NAME=FILE)"
            )));
        }
        kinds.push(KindArg {
            name,
            path,
            lambda: f64::NAN,
        });
    }
    let number = |flag: &str, v: &str| {
        v.parse::<f64>()
            .map_err(|_| usage(format!("--lambda {flag}: {v} is not a number")))
    };
    let mut global: Option<f64> = None;
    let mut named: Vec<(&str, f64)> = Vec::new();
    for arg in lambdas {
        match arg.split_once('=') {
            Some((name, v)) => {
                if !kinds.iter().any(|k| k.name == name) {
                    return Err(usage(format!(
                        "--lambda {arg}: no --failure names a kind {name}"
                    )));
                }
                named.push((name, number(arg, v)?));
            }
            None if global.is_some() => {
                return Err(usage(format!(
                    "--lambda {arg}: a lambda for every kind is already given; name the kind (NAME=LAMBDA)"
                )))
            }
            None => global = Some(number(arg, arg)?),
        }
    }
    for k in &mut kinds {
        k.lambda = named
            .iter()
            .rev()
            .find(|(n, _)| *n == k.name)
            .map_or(global.unwrap_or(DEFAULT_LAMBDA), |(_, l)| *l);
    }
    Ok(kinds)
}

/// The schedule of one kind's `lambda` from the shared annealing flags.
fn schedule(lambda: f64, decay: Option<f64>, min: Option<f64>) -> Result<Lambda> {
    match (decay, min) {
        (Some(decay), min) => Ok(Lambda::from_schedule(lambda, decay, min.unwrap_or(lambda))),
        (None, None) => Ok(Lambda::Fixed(lambda)),
        (None, Some(_)) => Err(CliError::Usage("--lambda-min needs --lambda-decay".into())),
    }
}

/// The learner's configuration from the flags.
fn learn_config(a: &LearnArgs) -> LearnConfig {
    let optimizer = match a.optimizer {
        OptimizerArg::Fixed => Optimizer::Fixed,
        OptimizerArg::Adam => Optimizer::Adam(Adam {
            step: a.step,
            scale: match a.adam_scale {
                AdamScaleArg::Auto => AdamScale::Auto,
                AdamScaleArg::Absolute => AdamScale::Absolute,
                AdamScaleArg::Relative => AdamScale::Relative,
            },
            ..Adam::default()
        }),
        OptimizerArg::Lbfgs => Optimizer::Lbfgs(Lbfgs::default()),
    };
    LearnConfig {
        learning_rate: a.step,
        optimizer,
        max_iterations: a.iterations,
        tolerance: a.tolerance,
        dual_tolerance: a.dual_tolerance,
        max_planner_calls: a.max_planner_calls,
        l2: a.l2,
        returned: if a.last {
            Returned::Last
        } else {
            Returned::Best
        },
        initial_weights: match a.seed {
            Some(seed) => InitialWeights::Random { seed, scale: 0.1 },
            None => InitialWeights::Zeros,
        },
        ..LearnConfig::new(a.horizon)
    }
}

/// Reads demonstrations and checks them against the model (unless
/// `unchecked`), naming the file in any error.
fn read_demonstrations(
    path: &Path,
    model: &AnyTransition,
    phi: &Features,
    unchecked: bool,
    limits: &Limits,
) -> Result<Demonstrations> {
    let (s_n, a_n) = (model.n_states(), model.n_actions());
    let data = read_demos(path, s_n, a_n, limits)?;
    let built = if unchecked {
        Demonstrations::from_dataset_unchecked(data, phi, s_n, a_n, 1.0)
    } else {
        with_transition!(model, |t| Demonstrations::from_dataset(data, phi, t, 1.0))
    };
    built.map_err(|e| {
        let hint = match e {
            irl_maxent::IrlError::Model(mdp_core::MdpError::ImpossibleStep { .. }) => {
                " (--unchecked-demos skips this check)"
            }
            _ => "",
        };
        CliError::Input {
            path: path.to_path_buf(),
            message: format!("{e}{hint}"),
        }
    })
}

/// `irlf learn`.
pub(crate) fn learn(a: LearnArgs, g: &Globals) -> Result<()> {
    check_horizon(a.horizon, "--horizon")?;
    let kinds = kinds(&a.failures, &a.lambdas)?;
    match (a.algo, kinds.is_empty()) {
        (Algo::Irlf, true) => return Err(CliError::Usage("--algo irlf needs --failure".into())),
        (Algo::Maxent, false) => {
            return Err(CliError::Usage(
                "--failure is only used by --algo irlf".into(),
            ))
        }
        _ => {}
    }
    let schedules: Vec<Lambda> = (kinds.iter())
        .map(|k| schedule(k.lambda, a.lambda_decay, a.lambda_min))
        .collect::<Result<_>>()?;
    // The summary goes beside the result as OUT.json.
    let summary_path = a.out.with_extension("json");
    if summary_path == a.out {
        return Err(CliError::Usage(format!(
            "--out {} would be overwritten by its own summary (OUT.json); give the result another extension, such as .npz",
            a.out.to_string_lossy()
        )));
    }
    let mut inputs = vec![a.mdp.as_path(), a.success.as_path()];
    inputs.extend(kinds.iter().map(|k| k.path.as_path()));
    check_outputs(&[&a.out, &summary_path], &inputs)?;

    let (t, phi) = read_bundle(&a.mdp, &g.limits)?.into_parts();
    let model = a.storage.transition(t)?;
    let learn = learn_config(&a);
    // Refused before any buffer of the feature count is allocated.
    if let Some(budget) = mdp_core::MemoryBudget::resolve(g.max_memory, "--max-memory")? {
        budget.check(
            "the fit",
            learn.feature_vectors_held_kinds(kinds.len()),
            phi.n_features(),
        )?;
    }
    let read = |p: &Path| read_demonstrations(p, &model, &phi, a.unchecked_demos, &g.limits);
    let d = read(&a.success)?;
    let f: Vec<Demonstrations> = kinds.iter().map(|k| read(&k.path)).collect::<Result<_>>()?;

    let optimizer = learn.optimizer.to_string();
    let bar = progress(g.quiet, a.iterations as u64);
    let mut observer = |_: &IterationView<'_>| bar.inc(1);
    let fit = if kinds.is_empty() {
        with_transition!(&model, |t| MaxEntIrl::new(learn).fit_with(
            t,
            &phi,
            &d,
            &[],
            &mut observer
        ))?
    } else {
        let failure_kinds: Vec<FailureKind<'_>> = (kinds.iter().zip(&f).zip(&schedules))
            .map(|((k, f), s)| FailureKind::new(&k.name, Failures::new(&phi, f), *s))
            .collect();
        let irlf = Irlf::new(IrlfConfig {
            learn,
            lambda: schedules[0],
        });
        with_transition!(&model, |t| irlf.fit_kinds_with(
            t,
            &phi,
            &d,
            &failure_kinds,
            &[],
            &mut observer
        ))?
    };
    bar.finish_and_clear();
    let kind_summaries: Vec<KindSummary<'_>> = (kinds.iter().zip(&schedules).enumerate())
        .map(|(i, (k, s))| KindSummary {
            name: &k.name,
            file: k.path.to_string_lossy().to_string(),
            schedule: s.to_string(),
            weights: &fit.weights_failure_kinds[i],
            record: &fit.history[fit.returned_iteration].failure_kinds[i],
        })
        .collect();
    write_results(
        &a,
        g,
        &model,
        &phi,
        &d,
        &fit,
        &optimizer,
        kind_summaries,
        &summary_path,
    )
}

/// Writes the result (`OUT`) and its summary (`OUT.json`), and reports.
#[allow(clippy::too_many_arguments)]
fn write_results(
    a: &LearnArgs,
    g: &Globals,
    model: &AnyTransition,
    phi: &Features,
    d: &Demonstrations,
    fit: &Fit,
    optimizer: &str,
    kinds: Vec<KindSummary<'_>>,
    summary_path: &Path,
) -> Result<()> {
    let occ = with_transition!(model, |t| ForwardPass::new(Par::Rayon).occupancy(
        t,
        &fit.policy,
        &[d.start()],
        1.0
    ))?;
    let mu = feature_expectations(&occ, phi, Par::Rayon)?.remove(0);
    let visitation = occ.state_action(0);
    let mut arrays: Vec<Out> = policy_arrays(&fit.policy).into_iter().collect();
    arrays.extend([
        Out::f64s("state_action_visitation", &[visitation.len()], &visitation),
        Out::f64s("feature_expectations", &[mu.len()], &mu),
        Out::f64s("weights", &[fit.weights.len()], &fit.weights),
    ]);
    // One set of failures keeps the paper's name; several kinds are named.
    let names: Vec<String> = kinds
        .iter()
        .map(|k| format!("weights_failure_{}", k.name))
        .collect();
    match kinds.as_slice() {
        [] => {}
        [one] => arrays.push(Out::f64s(
            "weights_failure",
            &[one.weights.len()],
            one.weights,
        )),
        many => arrays.extend(
            (many.iter().zip(&names)).map(|(k, n)| Out::f64s(n, &[k.weights.len()], k.weights)),
        ),
    }
    check_finite(&arrays)?;
    let summary = LearnSummary {
        algo: match a.algo {
            Algo::Maxent => "maxent",
            Algo::Irlf => "irlf",
        },
        best_iteration: fit.best_iteration,
        failure: fit.failure.as_ref(),
        failure_message: fit.failure.as_ref().map(|f| f.to_string()),
        failure_kinds: kinds,
        history: &fit.history,
        iterations: fit.history.len(),
        l2: a.l2,
        mu_policy_success: &mu,
        mu_tilde_success: d.mu_tilde(),
        optimizer: optimizer.to_string(),
        planner_calls: fit.planner_calls,
        returned_iteration: fit.returned_iteration,
        stop: fit.stop.name(),
        stop_detail: &fit.stop,
        weights: &fit.weights,
        weights_failure: fit.weights_failure.as_deref(),
    };
    write_outputs(vec![
        (&a.out, Output::Npz(&arrays)),
        (summary_path, Output::Json(&summary)),
    ])?;
    let chosen = &fit.history[fit.returned_iteration];
    if let Some(failure) = &fit.failure {
        if !g.quiet || g.json {
            eprintln!("warning: {failure}");
        }
    }
    emit(
        g.json,
        json!({"out": a.out.to_string_lossy(), "summary": summary_path.to_string_lossy(), "iterations": fit.history.len(), "planner_calls": fit.planner_calls, "best_iteration": fit.best_iteration, "returned_iteration": fit.returned_iteration, "feature_mismatch": chosen.feature_mismatch, "stop": fit.stop.name(), "failure": fit.failure.as_ref().map(|f| f.to_string())}),
        format!(
            "wrote {} and {} after {} iterations and {} planner calls ({}; returned iteration {}, feature mismatch {:.3e})",
            a.out.display(),
            summary_path.display(),
            fit.history.len(),
            fit.planner_calls,
            fit.stop,
            fit.returned_iteration,
            chosen.feature_mismatch
        ),
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(x: &[&str]) -> Vec<String> {
        x.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn kinds_are_named_by_stem_or_name_and_take_their_lambda() {
        let k = kinds(
            &strings(&["runs/collide.jsonl", "follow=f.jsonl", "x=y/block.jsonl"]),
            &strings(&["2.5", "follow=7"]),
        )
        .unwrap();
        let got: Vec<(&str, &str, f64)> = (k.iter())
            .map(|k| (k.name.as_str(), k.path.to_str().unwrap(), k.lambda))
            .collect();
        assert_eq!(
            got,
            [
                ("collide", "runs/collide.jsonl", 2.5),
                ("follow", "f.jsonl", 7.0),
                ("x", "y/block.jsonl", 2.5)
            ]
        );
        // No --lambda: the paper's 1/0.9 for every kind.
        let k = kinds(&strings(&["a.jsonl"]), &[]).unwrap();
        assert_eq!(k[0].lambda, DEFAULT_LAMBDA);
    }

    #[test]
    fn bad_kind_flags_are_usage_errors_that_say_what_to_do() {
        let fails = |f: &[&str], l: &[&str], want: &str| match kinds(&strings(f), &strings(l)) {
            Err(CliError::Usage(m)) => assert!(m.contains(want), "{m}"),
            other => panic!("{:?}", other.map(|k| k.len())),
        };
        fails(&["a.jsonl", "b/a.jsonl"], &[], "already given");
        fails(&["a b.jsonl"], &[], "name it: --failure NAME=");
        fails(&["a.jsonl"], &["b=2"], "no --failure names a kind b");
        fails(&["a.jsonl"], &["two"], "is not a number");
        fails(&["a.jsonl"], &["1", "2"], "already given; name the kind");
    }
}
