//! The ground truth of section 4.3 (`docs/domains/socialnav.md` section 6.2) and the learners' step
//! (`docs/domains/socialnav.md` section 6.4), both learned from the generated data and cached by
//! configuration.
//!
//! - **Ground truth**: MCE IRL with L-BFGS on D and on F (their own start
//!   distributions, `w = 0`, the L2 penalty
//!   [`Settings::ground_truth_l2`]) until the max-norm gradient, the feature
//!   mismatch plus `l2 w` (expected feature counts per episode), is at most
//!   [`Settings::ground_truth_tolerance`], or the planner-call budget is
//!   spent, which is reported as not converged. Without the penalty the
//!   dual of the generated data is unbounded below (see
//!   [`crate::GROUND_TRUTH_L2`]), so no unpenalised fit can
//!   converge; the feature mismatch left at the penalised optimum is
//!   reported beside the gradient. A fit that is shown unable to succeed (the dual unbounded, or
//!   diverging, see [`irl_maxent::watch`]) stops there and says so. The fit
//!   returns its best iterate; [`GroundTruthFit`] records how it ended and the
//!   feature that is matched worst.
//! - **The learners' step**: the largest of [`Settings::step_candidates`] at
//!   which fixed-step MCE IRL on the whole of D lowers its dual at each of its
//!   first [`Settings::step_iterations`] iterations (the paper gives no step
//!   for this section; the rule fixes it from the data, never from the
//!   claims).

use std::path::{Path, PathBuf};

use irl_maxent::{
    Demonstrations, InitialWeights, IterationView, LearnConfig, MaxEntIrl, Observer, OnFailure,
    Optimizer, Returned, StopReason,
};
use irlf_experiment::domain::Progress;
use mdp_core::{Dataset, FactoredTransition, Features, Par};
use serde::{Deserialize, Serialize};

use crate::features::OFFSETS;
use crate::reach::Reachable;
use crate::settings::{Built, Settings};
use crate::sim::N_ACTIONS;
use crate::Error;

/// Names of the feature blocks B1..B7.
pub const BLOCKS: [&str; 7] = [
    "B1 target",
    "B2 proxemics",
    "B3 approach",
    "B4 heading",
    "B5 context",
    "B6 action",
    "B7 flags",
];

/// The block of feature `k`.
pub fn block_of(k: usize) -> &'static str {
    let b = OFFSETS[1..].iter().position(|&end| k < end).unwrap_or(6);
    BLOCKS[b]
}

/// The feature a fit matches worst.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorstFeature {
    /// Its index.
    pub index: usize,
    /// Its block (`"B1 target"` ... `"B7 flags"`).
    pub block: String,
    /// `mu~_k` of the data.
    pub mu_tilde: f64,
    /// `mu_pi,k` of the fit's policy.
    pub mu_pi: f64,
}

/// How one ground-truth fit ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruthFit {
    /// The optimizer (`"lbfgs"`).
    pub optimizer: String,
    /// Planner calls made.
    pub planner_calls: usize,
    /// Iterates recorded.
    pub iterations: usize,
    /// The stop reason ([`StopReason::name`]).
    pub stop: String,
    /// The stop reason in words.
    pub stop_detail: String,
    /// Whether the fit reached its tolerance on the max-norm gradient
    /// (the feature mismatch, plus `l2 w` with a penalty): stopped as
    /// converged.
    pub converged: bool,
    /// Max-norm gradient of the returned iterate.
    pub final_gradient: f64,
    /// Max-norm feature mismatch `max_k |mu_pi,k - mu~_k|` of the returned
    /// iterate (with a penalty, `l2 |w|` of it is the penalty's share).
    pub final_mismatch: f64,
    /// The feature matched worst at the returned iterate.
    pub worst_feature: WorstFeature,
    /// `||w||_inf` of the returned weights.
    pub max_abs_weight: f64,
}

/// The ground truth: MCE IRL on D and on F.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// The configuration key it was learned under.
    pub key: String,
    /// `w^D*`.
    pub w_d: Vec<f64>,
    /// `w^F*`.
    pub w_f: Vec<f64>,
    /// The fit on D.
    pub fit_d: GroundTruthFit,
    /// The fit on F.
    pub fit_f: GroundTruthFit,
    /// The tolerance on the max-norm gradient.
    pub tolerance: f64,
    /// The L2 penalty.
    pub l2: f64,
}

impl GroundTruth {
    /// Final max-norm feature mismatch of the fit on D.
    pub fn mismatch_d(&self) -> f64 {
        self.fit_d.final_mismatch
    }

    /// Final max-norm feature mismatch of the fit on F.
    pub fn mismatch_f(&self) -> f64 {
        self.fit_f.final_mismatch
    }

    /// Whether both fits reached the tolerance.
    pub fn converged(&self) -> bool {
        self.fit_d.converged && self.fit_f.converged
    }
}

/// Version of the ground-truth computation (part of the cache key, beside
/// whether the planner's exponential is fused, which moves the last bits:
/// see [`soft_planner::Isa`]).
const GROUND_TRUTH_VERSION: u32 = 5;

fn key_of(basis: serde_json::Value) -> String {
    format!(
        "{:016x}",
        mdp_core::hash::fnv1a(basis.to_string().as_bytes())
    )
}

fn ground_truth_key(s: &Settings) -> String {
    key_of(serde_json::json!({
        "version": GROUND_TRUTH_VERSION,
        "fused_exp": soft_planner::Isa::detect().fuses_exp(),
        "grid": s.grid,
        "data": s.data,
        "optimizer": "lbfgs",
        "tolerance": s.ground_truth_tolerance,
        "iterations": s.ground_truth_iterations,
        "planner_calls": s.ground_truth_planner_calls,
        "l2": s.ground_truth_l2,
    }))
}

/// Learns `w^D*` and `w^F*` (see the module docs), or reads them from
/// `cache_dir/ground-truth-<key>.json` when a previous run with the same
/// configuration left them there. Returns whether the cache was used.
///
/// # Errors
/// Learner errors; an unreadable or malformed cache file.
pub fn ground_truth(
    built: &Built,
    cache_dir: Option<&Path>,
    progress: &dyn Progress,
) -> Result<(GroundTruth, bool), Error> {
    let (d, f) = (built.dataset(&built.d)?, built.dataset(&built.f)?);
    let input = GroundTruthInput {
        settings: &built.settings,
        transition: &built.transition,
        features: &built.features,
        d: &d,
        f: &f,
    };
    ground_truth_of(&input, cache_dir, progress, &mut || false)
}

/// What the ground truth is learned from: the settings [`crate::build`] was
/// given, the model and features it built, and D and F as datasets
/// ([`Built::dataset`]).
#[derive(Clone, Copy, Debug)]
pub struct GroundTruthInput<'a> {
    /// The settings (they key the cache).
    pub settings: &'a Settings,
    /// The factored transition built from them.
    pub transition: &'a FactoredTransition,
    /// The features built from them.
    pub features: &'a Features,
    /// The successful runs D.
    pub d: &'a Dataset,
    /// The failed runs F.
    pub f: &'a Dataset,
}

impl GroundTruthInput<'_> {
    fn check(&self) -> Result<(), Error> {
        let s_n = self.settings.grid.n_states();
        let n = self.transition.n_states();
        if n != s_n {
            return Err(Error::Mismatch(format!(
                "the transition has {n} states; the settings' grid has {s_n}"
            )));
        }
        self.features.check_model(s_n, N_ACTIONS)?;
        Ok(())
    }

    /// The demonstrations of `data`, checked against the model: every step
    /// must have non-zero probability in it.
    fn demonstrations(&self, data: &Dataset) -> Result<Demonstrations, Error> {
        Ok(Demonstrations::from_dataset(
            data.clone(),
            self.features,
            self.transition,
            1.0,
        )?)
    }
}

fn read_cache<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, Error> {
    let cache_err = |source| Error::Cache {
        path: path.to_path_buf(),
        source,
    };
    let text = std::fs::read_to_string(path).map_err(cache_err)?;
    serde_json::from_str(&text)
        .map_err(|e| cache_err(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
}

fn write_cache<T: Serialize>(path: &Path, value: &T) -> Result<(), Error> {
    let io = |source| Error::Cache {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let text = serde_json::to_string(value)
        .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
    mdp_core::write_atomic(path, text.as_bytes()).map_err(io)
}

/// [`ground_truth`] from its parts, for a caller that holds the model and
/// the datasets apart from a [`Built`] (the Python package). `interrupt`
/// is asked after every iterate of both fits; `true` ends the computation
/// with [`Error::Interrupted`], and nothing is cached.
///
/// # Errors
/// As [`ground_truth`]; [`Error::Model`] for parts whose sizes do not fit
/// the settings' grid; [`mdp_core::MdpError::ImpossibleStep`] for a
/// demonstrated step the model gives probability zero.
pub fn ground_truth_of(
    input: &GroundTruthInput<'_>,
    cache_dir: Option<&Path>,
    progress: &dyn Progress,
    interrupt: &mut dyn FnMut() -> bool,
) -> Result<(GroundTruth, bool), Error> {
    input.check()?;
    let s = input.settings;
    let key = ground_truth_key(s);
    let path = cache_dir.map(|d| d.join(format!("ground-truth-{key}.json")));
    if let Some(p) = path.as_ref().filter(|p| p.exists()) {
        let gt: GroundTruth = read_cache(p)?;
        input.features.check_weights("cached w_d", &gt.w_d)?;
        input.features.check_weights("cached w_f", &gt.w_f)?;
        if gt.key == key {
            return Ok((gt, true));
        }
    }
    let config = LearnConfig {
        // Unused: L-BFGS finds its step by line search.
        learning_rate: 1.0,
        optimizer: Optimizer::Lbfgs(Default::default()),
        dual_tolerance: 0.0,
        max_planner_calls: Some(s.ground_truth_planner_calls),
        max_iterations: s.ground_truth_iterations,
        tolerance: s.ground_truth_tolerance,
        initial_weights: InitialWeights::Zeros,
        plan: s.plan(),
        par: Par::Rayon,
        forward_chunks: feature_expect_chunks(),
        l2: s.ground_truth_l2,
        returned: Returned::Best,
        on_failure: OnFailure::Stop,
    };
    // Learned on the states the data and the starts can reach (see
    // `crate::reach`): the same fit at a part of the cost.
    let reach = Reachable::new(
        &s.grid,
        input.transition,
        input.features,
        &[input.d, input.f],
    )?;
    let mut fit = |data: &Dataset, name: &str| -> Result<(Vec<f64>, GroundTruthFit), Error> {
        // Checked against the full model, so that an impossible step is
        // named in the full numbering.
        input.demonstrations(data)?;
        let demos = Demonstrations::from_dataset(
            reach.dataset(data)?,
            reach.features(),
            reach.transition(),
            1.0,
        )?;
        progress.phase(name, s.ground_truth_planner_calls as u64);
        let mut observer = Watch {
            progress,
            interrupt: &mut *interrupt,
            mu_tilde: demos.mu_tilde(),
            worst: Vec::new(),
        };
        let out = MaxEntIrl::new(config.clone()).fit_with(
            reach.transition(),
            reach.features(),
            &demos,
            &[],
            &mut observer,
        )?;
        progress.finish();
        if out.stop == StopReason::Interrupted {
            return Err(Error::Interrupted);
        }
        let worst = observer
            .worst
            .iter()
            .find(|w| w.0 == out.returned_iteration)
            .map(|w| w.1.clone())
            .ok_or_else(|| Error::Model("the returned iterate was not observed".into()))?;
        let returned = &out.history[out.returned_iteration];
        let summary = GroundTruthFit {
            optimizer: "lbfgs".into(),
            planner_calls: out.planner_calls,
            iterations: out.history.len(),
            stop: out.stop.name().to_string(),
            stop_detail: out.stop.to_string(),
            converged: matches!(out.stop, StopReason::Converged { .. }),
            final_gradient: returned.gradient_max,
            final_mismatch: returned.feature_mismatch,
            worst_feature: worst,
            max_abs_weight: out.weights.iter().fold(0.0, |m: f64, w| m.max(w.abs())),
        };
        Ok((out.weights, summary))
    };
    let (w_d, fit_d) = fit(input.d, "ground truth w_D* (MCE IRL on D, L-BFGS)")?;
    let (w_f, fit_f) = fit(input.f, "ground truth w_F* (MCE IRL on F, L-BFGS)")?;
    let gt = GroundTruth {
        key,
        w_d,
        w_f,
        fit_d,
        fit_f,
        tolerance: s.ground_truth_tolerance,
        l2: s.ground_truth_l2,
    };
    if let Some(p) = path {
        write_cache(&p, &gt)?;
    }
    Ok((gt, false))
}

/// The ground truth's observer: a progress tick per iterate, the caller's
/// interrupt, and the worst-matched feature of every iterate.
struct Watch<'a> {
    progress: &'a dyn Progress,
    interrupt: &'a mut dyn FnMut() -> bool,
    mu_tilde: &'a [f64],
    worst: Vec<(usize, WorstFeature)>,
}

impl Observer for Watch<'_> {
    fn observe(&mut self, view: &IterationView<'_>) {
        self.progress.tick();
        let (mut index, mut gap) = (0, -1.0);
        for (k, (p, t)) in view.mu_pi.iter().zip(self.mu_tilde).enumerate() {
            if (p - t).abs() > gap {
                (index, gap) = (k, (p - t).abs());
            }
        }
        self.worst.push((
            view.record.iteration,
            WorstFeature {
                index,
                block: block_of(index).to_string(),
                mu_tilde: self.mu_tilde[index],
                mu_pi: view.mu_pi[index],
            },
        ));
    }

    fn interrupted(&mut self) -> bool {
        (self.interrupt)()
    }
}

pub(crate) fn feature_expect_chunks() -> usize {
    // The forward pass's default scatter chunks (results depend on them,
    // not on the thread count).
    LearnConfig::new(1).forward_chunks
}

/// One candidate of the step rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepTrial {
    /// The step.
    pub step: f64,
    /// The dual at each iterate tried (the first rise ends the trial).
    pub duals: Vec<f64>,
    /// Whether the dual fell at each of the first iterations.
    pub passed: bool,
}

/// The learners' step chosen from the data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepChoice {
    /// The configuration key.
    pub key: String,
    /// The step chosen.
    pub step: f64,
    /// Whether some candidate met the rule (else the smallest is used).
    pub rule_met: bool,
    /// Iterations over which the dual must fall.
    pub iterations: usize,
    /// The candidates tried, largest first.
    pub trials: Vec<StepTrial>,
}

fn step_key(s: &Settings) -> String {
    key_of(serde_json::json!({
        "version": 2,
        "grid": s.grid,
        "data": s.data,
        "candidates": s.step_candidates,
        "iterations": s.step_iterations,
    }))
}

/// The learners' step (see the module docs): candidates from the largest
/// down, each a fixed-step MCE IRL run on D from `w = 0` ended at the first
/// iteration whose dual is not below the one before; the first candidate
/// whose dual falls at each of the first `step_iterations` iterations is
/// chosen (the smallest, with `rule_met = false`, if none does). Cached
/// under `cache_dir/step-<key>.json`.
///
/// # Errors
/// Learner errors; an unreadable cache file.
pub fn choose_step(
    built: &Built,
    cache_dir: Option<&Path>,
    progress: &dyn Progress,
) -> Result<(StepChoice, bool), Error> {
    let s = &built.settings;
    let key = step_key(s);
    let path: Option<PathBuf> = cache_dir.map(|d| d.join(format!("step-{key}.json")));
    if let Some(p) = path.as_ref().filter(|p| p.exists()) {
        let c: StepChoice = read_cache(p)?;
        if c.key == key {
            return Ok((c, true));
        }
    }
    let d = built.dataset(&built.d)?;
    let reach = Reachable::new(&s.grid, &built.transition, &built.features, &[&d])?;
    let demos = Demonstrations::from_dataset(
        reach.dataset(&d)?,
        reach.features(),
        reach.transition(),
        1.0,
    )?;
    let mut candidates = s.step_candidates.clone();
    candidates.sort_by(|a, b| b.total_cmp(a));
    let mut trials = Vec::new();
    let mut chosen = None;
    progress.phase(
        "the learners' step: fixed-step MCE IRL on D",
        (candidates.len() * (s.step_iterations + 1)) as u64,
    );
    for &step in &candidates {
        let config = LearnConfig {
            learning_rate: step,
            optimizer: Optimizer::Fixed,
            max_iterations: s.step_iterations + 1,
            tolerance: 0.0,
            plan: s.plan(),
            forward_chunks: feature_expect_chunks(),
            returned: Returned::Last,
            on_failure: OnFailure::Continue,
            ..LearnConfig::new(s.data.horizon)
        };
        let mut observer = StepWatch {
            progress,
            duals: Vec::new(),
            rose: false,
        };
        MaxEntIrl::new(config).fit_with(
            reach.transition(),
            reach.features(),
            &demos,
            &[],
            &mut observer,
        )?;
        let StepWatch { duals, rose, .. } = observer;
        let passed = !rose && duals.len() > s.step_iterations;
        trials.push(StepTrial {
            step,
            duals,
            passed,
        });
        if passed {
            chosen = Some(step);
            break;
        }
    }
    progress.finish();
    let smallest = candidates.last().copied().unwrap_or(0.01);
    let choice = StepChoice {
        key,
        step: chosen.unwrap_or(smallest),
        rule_met: chosen.is_some(),
        iterations: s.step_iterations,
        trials,
    };
    if let Some(p) = path {
        write_cache(&p, &choice)?;
    }
    Ok((choice, false))
}

/// The step rule's observer: the dual of every iterate, and whether it
/// failed to fall (which ends the trial).
struct StepWatch<'a> {
    progress: &'a dyn Progress,
    duals: Vec<f64>,
    rose: bool,
}

impl Observer for StepWatch<'_> {
    fn observe(&mut self, view: &IterationView<'_>) {
        self.progress.tick();
        let g = view.record.dual;
        if let Some(&last) = self.duals.last() {
            // A rise, no change, or a NaN ends the trial.
            if g.partial_cmp(&last) != Some(std::cmp::Ordering::Less) {
                self.rose = true;
            }
        }
        self.duals.push(g);
    }

    fn interrupted(&mut self) -> bool {
        self.rose
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_of_features() {
        assert_eq!(block_of(0), "B1 target");
        assert_eq!(block_of(107), "B1 target");
        assert_eq!(block_of(108), "B2 proxemics");
        assert_eq!(block_of(1388), "B6 action");
        assert_eq!(block_of(1397), "B7 flags");
        assert_eq!(block_of(1400), "B7 flags");
    }
}
