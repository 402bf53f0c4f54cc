//! The learning loop shared by MCE IRL and IRLF, and the hook
//! ([`Auxiliary`]) through which IRLF adds its closed-form multiplier (what
//! a fit records is in `history.rs`).
use mdp_core::{Dynamics, Features, StartDistribution};

use crate::config::{LearnConfig, OnFailure, Returned};
use crate::demos::Demonstrations;
use crate::error::{IrlError, Result};
use crate::evaluator::Evaluator;
use crate::history::{
    FailureKindRecord, Fit, IterationRecord, IterationView, Observer, StopReason,
};
use crate::optim::{accept, backtrack, AdamState, Lbfgs, LbfgsMemory, Optimizer};
use crate::watch::{Current, FitFailure, Tests, Verdict, Watch};

/// Further blocks of Lagrange multipliers, each solved in closed form every
/// iteration and planned with alongside `w^D`: IRLF's `w^F` (eq. 38), one
/// block per kind of failure. Block `k` has its own feature map, start
/// distribution, empirical expectations and `lambda`; every block's start
/// goes through the same forward pass as `P_D`.
pub trait Auxiliary {
    /// The number of blocks `K` (at least one).
    fn blocks(&self) -> usize;
    /// Block `k`'s feature map (`phi^{F_k}`).
    fn features(&self, k: usize) -> &Features;
    /// Block `k`'s start distribution (`P_{F_k}`).
    fn start(&self, k: usize) -> &StartDistribution;
    /// Block `k`'s empirical feature expectations (`mu~^{F_k}`).
    fn mu_tilde(&self, k: usize) -> &[f64];
    /// Block `k`'s current weights.
    fn weights(&self, k: usize) -> &[f64];
    /// The regulariser `lambda_k` in phase with [`Auxiliary::weights`]: the
    /// one block `k`'s weights were solved with.
    fn lambda(&self, k: usize) -> f64;
    /// Every block's terms of the dual at the current weights.
    fn dual_term(&self) -> f64;
    /// Checks every block fits the model and horizon.
    ///
    /// # Errors
    /// Any mismatch.
    fn check(&self, n_states: usize, horizon: usize) -> Result<()>;
    /// Moves every block's weights given this iteration's `mu_pi|F_k`, one
    /// vector per block.
    fn update(&mut self, mu_pi: &[Vec<f64>]);
}

/// The dual, its gradient and the expectations at one point: one planner
/// call and one forward pass.
struct Point {
    w: Vec<f64>,
    /// Each block's weights (none without an auxiliary).
    wf: Vec<Vec<f64>>,
    grad: Vec<f64>,
    gradient_norm: f64,
    gradient_max: f64,
    feature_mismatch: f64,
    dual: f64,
    /// The MCE dual `g(w)` and its rounding scale, when the point planned
    /// with `w . phi^D` alone (no auxiliary) and no penalty.
    certificate: Option<(f64, f64)>,
    mu: Vec<f64>,
    /// Each block's `mu_pi|F_k`.
    mu_failure: Vec<Vec<f64>>,
    extra_mu: Vec<Vec<f64>>,
}

/// The loop's model, data and workspace, and the count of planner calls.
struct Objective<'a, 'm, D: Dynamics + ?Sized> {
    ev: Evaluator<'m, D>,
    features: &'a Features,
    demos: &'a Demonstrations,
    extra_starts: &'a [StartDistribution],
    calls: usize,
    l2: f64,
    /// The iterate whose policy the evaluator holds (`None` after a trial
    /// point or a probe).
    holds: Option<usize>,
}

/// The watch over a run and what it found.
struct Control {
    watch: Watch,
    failure: Option<FitFailure>,
}

impl<D: Dynamics + ?Sized> Objective<'_, '_, D> {
    /// Plans with `w . phi^D (+ w^F . phi^F)`, pushes `P_D` (`P_F`, the
    /// extra starts) in one pass and evaluates the dual and its gradient.
    fn evaluate(&mut self, w: &[f64], aux: Option<&dyn Auxiliary>) -> Result<Point> {
        let features = self.features;
        let blocks = aux.map_or(0, |x| x.blocks());
        let wf: Vec<Vec<f64>> = (0..blocks)
            .filter_map(|k| aux.map(|x| x.weights(k).to_vec()))
            .collect();
        self.calls += 1;
        self.holds = None;
        {
            let mut terms: Vec<(&Features, &[f64])> = vec![(features, w)];
            if let Some(x) = aux {
                terms.extend(
                    wf.iter()
                        .enumerate()
                        .map(|(k, wk)| (x.features(k), &wk[..])),
                );
            }
            self.ev.plan(&terms)?;
        }
        let mut starts: Vec<&StartDistribution> = vec![self.demos.start()];
        let mut maps = vec![features];
        if let Some(x) = aux {
            starts.extend((0..blocks).map(|k| x.start(k)));
            maps.extend((0..blocks).map(|k| x.features(k)));
        }
        let first_extra = starts.len();
        starts.extend(self.extra_starts.iter());
        self.ev.push(&starts, &maps)?;
        let mut mu_all = self.ev.expectations(features)?;
        // Block k's start is column 1 + k; a map other than phi^D is
        // counted once however many blocks share it.
        let mut mu_failure = Vec::with_capacity(blocks);
        if let Some(x) = aux {
            let mut other: Vec<(&Features, Vec<Vec<f64>>)> = Vec::new();
            for k in 0..blocks {
                let map = x.features(k);
                if std::ptr::eq(map, features) {
                    mu_failure.push(mu_all[1 + k].clone());
                    continue;
                }
                let i = match other.iter().position(|(m, _)| std::ptr::eq(*m, map)) {
                    Some(i) => i,
                    None => {
                        other.push((map, self.ev.expectations(map)?));
                        other.len() - 1
                    }
                };
                mu_failure.push(std::mem::take(&mut other[i].1[1 + k]));
            }
        }
        let extra_mu = mu_all.split_off(first_extra);
        let mu = mu_all.swap_remove(0);
        let feature_mismatch = mu
            .iter()
            .zip(self.demos.mu_tilde())
            .fold(0.0f64, |a, (m, t)| a.max((m - t).abs()));
        let grad: Vec<f64> = mu
            .iter()
            .zip(self.demos.mu_tilde())
            .zip(w)
            .map(|((m, t), wk)| m - t + self.l2 * wk)
            .collect();
        let gradient_norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        let gradient_max = grad.iter().fold(0.0f64, |a, g| a.max(g.abs()));
        let value = self
            .ev
            .policy()
            .expected_start_value(self.demos.start().probs());
        let lin = feature_expect::value(w, self.demos.mu_tilde());
        let penalty = if self.l2 > 0.0 {
            0.5 * self.l2 * w.iter().map(|x| x * x).sum::<f64>()
        } else {
            0.0
        };
        let dual = value - lin + penalty + aux.map_or(0.0, |x| x.dual_term());
        let certificate =
            (aux.is_none() && self.l2 == 0.0).then(|| (value - lin, value.abs() + lin.abs() + 1.0));
        Ok(Point {
            w: w.to_vec(),
            wf,
            grad,
            gradient_norm,
            gradient_max,
            feature_mismatch,
            dual,
            certificate,
            mu,
            mu_failure,
            extra_mu,
        })
    }

    /// The MCE dual `g(w)` of the successful demonstrations at `w` (no
    /// auxiliary, no penalty) and its rounding scale: one planner call, no
    /// forward pass. `None` where the soft values overflow.
    fn probe(&mut self, w: &[f64]) -> Result<Option<(f64, f64)>> {
        self.calls += 1;
        self.holds = None;
        match self.ev.plan(&[(self.features, w)]) {
            Ok(_) => {}
            Err(e) if is_overflow(&e) => return Ok(None),
            Err(e) => return Err(e),
        }
        let value = self
            .ev
            .policy()
            .expected_start_value(self.demos.start().probs());
        let lin = feature_expect::value(w, self.demos.mu_tilde());
        let g = value - lin;
        Ok(g.is_finite().then(|| (g, value.abs() + lin.abs() + 1.0)))
    }

    /// Records `point` (the last one evaluated, so the evaluator's policy is
    /// its policy) as iterate `iteration` and shows it to `observer`.
    fn record<O: Observer + ?Sized>(
        &mut self,
        iteration: usize,
        point: &Point,
        aux: Option<&dyn Auxiliary>,
        observer: &mut O,
    ) -> Result<IterationRecord> {
        self.holds = Some(iteration);
        let policy = self.ev.policy();
        let log_likelihood = match self.demos.dataset() {
            Some(d) => Some(policy.log_likelihood(d)?),
            None => None,
        };
        let failure_kinds = match aux {
            Some(x) => (0..x.blocks())
                .map(|k| FailureKindRecord {
                    lambda: x.lambda(k),
                    weights_norm: point.wf[k].iter().map(|v| v * v).sum::<f64>().sqrt(),
                    mismatch: point.mu_failure[k]
                        .iter()
                        .zip(x.mu_tilde(k))
                        .fold(0.0f64, |a, (m, t)| a.max((m - t).abs())),
                })
                .collect(),
            None => Vec::new(),
        };
        // One block is reported as the paper's single `w^F` and `lambda`.
        let single = aux.filter(|x| x.blocks() == 1);
        let record = IterationRecord {
            iteration,
            weights: point.w.clone(),
            weights_failure: aux.map(|_| point.wf.concat()),
            lambda: single.map(|x| x.lambda(0)),
            gradient_norm: point.gradient_norm,
            feature_mismatch: point.feature_mismatch,
            gradient_max: point.gradient_max,
            dual: point.dual,
            log_likelihood,
            planner_calls: self.calls,
            failure_kinds,
        };
        observer.observe(&IterationView {
            record: &record,
            policy,
            mu_pi: &point.mu,
            mu_pi_failure: single.map(|_| &point.mu_failure[0][..]),
            mu_pi_kinds: &point.mu_failure,
            extra_mu: &point.extra_mu,
        });
        Ok(record)
    }

    /// The tests every optimizer makes after an iterate, in order: the
    /// observer's interrupt, the gradient, the watch (unbounded, diverged;
    /// a probe is one planner call), the dual's relative change, the planner
    /// budget, the iteration budget. Once a failure is found, every stop but
    /// convergence and an interrupt reports the failure.
    fn stop_after<O: Observer + ?Sized>(
        &mut self,
        config: &LearnConfig,
        control: &mut Control,
        history: &[IterationRecord],
        point: &Point,
        observer: &mut O,
    ) -> Result<Option<StopReason>> {
        if observer.interrupted() {
            return Ok(Some(StopReason::Interrupted));
        }
        if point.gradient_max < config.tolerance {
            return Ok(Some(StopReason::Converged {
                gradient_max: point.gradient_max,
            }));
        }
        if control.failure.is_none() {
            let cur = Current {
                grad: &point.grad,
                mu: &point.mu,
                mu_tilde: self.demos.mu_tilde(),
                certificate: point.certificate,
            };
            let k = history.len() - 1;
            control.failure = match control.watch.after(history, &cur) {
                Verdict::Fine => None,
                Verdict::Failed(f) => Some(f),
                Verdict::Probe { weights, direction } => {
                    if config.max_planner_calls.is_some_and(|b| self.calls >= b) {
                        None
                    } else {
                        let g = self.probe(&weights)?;
                        control.watch.probe_result(k, weights, direction, g, &cur)
                    }
                }
            };
            if control.failure.is_some() && config.on_failure == OnFailure::Stop {
                return Ok(control.failure.as_ref().map(failure_stop));
            }
        }
        let failed = control.failure.as_ref().map(failure_stop);
        if config.dual_tolerance > 0.0 && history.len() >= 2 {
            let prev = history[history.len() - 2].dual;
            let relative_change = (prev - point.dual).abs() / prev.abs().max(f64::MIN_POSITIVE);
            if relative_change <= config.dual_tolerance {
                return Ok(Some(
                    failed.unwrap_or(StopReason::DualStalled { relative_change }),
                ));
            }
        }
        if config.max_planner_calls.is_some_and(|b| self.calls >= b) {
            return Ok(Some(failed.unwrap_or(StopReason::PlannerBudget)));
        }
        if history.len() >= config.max_iterations {
            return Ok(Some(failed.unwrap_or(StopReason::MaxIterations)));
        }
        Ok(None)
    }
}

/// The stop reason of a failure.
fn failure_stop(f: &FitFailure) -> StopReason {
    match f {
        FitFailure::Unbounded(u) => StopReason::Unbounded {
            iteration: u.iteration,
        },
        FitFailure::Diverged(d) => StopReason::Diverged {
            iteration: d.iteration,
        },
    }
}

/// The loop: plan with `w^D . phi^D (+ w^F . phi^F)`, push `P_D` (`P_F`, the
/// extra starts) in one pass, record, observe, stop or move `w^D` by the
/// configured [`Optimizer`] and update the auxiliary.
/// The last iterate does not move. The fit returns the best iterate (or the
/// last, [`Returned::Last`]) with its policy, planned again if the loop
/// ended on another.
///
/// With the fixed step, `w^D <- w^D - alpha (mu_pi|D - mu~D + l2 w^D)` (eq. 19
/// and 36); with Adam, Adam's step on the same gradient; both make one
/// planner call per iterate. L-BFGS (MCE IRL only) takes the quasi-Newton
/// direction and backtracks along it until the dual decreases enough, one
/// planner call per trial; only accepted points become iterates.
///
/// After every iterate the loop looks for a fit that cannot succeed (the
/// tests and their thresholds are those of [`crate::FitFailure`]'s module
/// docs, [`crate::watch`]): a proof that the dual is unbounded below
/// ([`StopReason::Unbounded`]), or a divergence ([`StopReason::Diverged`]).
///
/// # Errors
/// Invalid config (L-BFGS with an auxiliary among them) or any mismatch
/// between model, features and data.
pub fn run<D, O>(
    dynamics: &D,
    features: &Features,
    config: &LearnConfig,
    demos: &Demonstrations,
    mut aux: Option<&mut dyn Auxiliary>,
    extra_starts: &[StartDistribution],
    observer: &mut O,
) -> Result<Fit>
where
    D: Dynamics + ?Sized,
    O: Observer + ?Sized,
{
    config.check()?;
    let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
    features.check_model(s_n, a_n)?;
    let h = config.plan.horizon;
    demos.check("successful", features, s_n, h)?;
    if let Some(x) = aux.as_deref() {
        x.check(s_n, h)?;
    }
    for (i, p) in extra_starts.iter().enumerate() {
        if p.n_states() != s_n {
            return Err(feature_expect::ExpectError::StartSize {
                index: i,
                expected: s_n,
                found: p.n_states(),
            }
            .into());
        }
    }
    let w = config.initial_weights.materialise(features)?;
    let mut obj = Objective {
        ev: Evaluator::new(dynamics, config.plan, config.par, config.forward_chunks),
        features,
        demos,
        extra_starts,
        calls: 0,
        l2: config.l2,
        holds: None,
    };
    let first_order_step = !matches!(config.optimizer, Optimizer::Lbfgs(_));
    let mut control = Control {
        watch: Watch::new(Tests {
            unbounded: config.l2 == 0.0,
            dual_is_mce: aux.is_none(),
            gradient_grew: first_order_step,
            dual_rose: aux.is_none() && config.optimizer == Optimizer::Fixed,
        }),
        failure: None,
    };
    let mut history = Vec::with_capacity(config.max_iterations.min(1 << 16));
    let stop = match config.optimizer {
        Optimizer::Fixed | Optimizer::Adam(_) => first_order(
            &mut obj,
            config,
            &mut control,
            w,
            aux.as_deref_mut(),
            observer,
            &mut history,
        )?,
        Optimizer::Lbfgs(params) => {
            if aux.is_some() {
                return Err(IrlError::InvalidConfig {
                    name: "optimizer",
                    value: "lbfgs".into(),
                    expected: "fixed or adam when failed demonstrations are given \
                               (w^F and lambda change the objective every iteration)",
                });
            }
            lbfgs(
                &mut obj,
                config,
                &mut control,
                params,
                w,
                observer,
                &mut history,
            )?
        }
    };
    // IRLF's iterates before lambda reached its final value solve another
    // objective: the best is chosen among those that share the last one
    // (every kind's).
    let last = history.last().expect("the loop records an iterate").clone();
    let best_iteration = history
        .iter()
        .enumerate()
        .filter(|(_, r)| r.same_lambdas(&last))
        .fold((history.len() - 1, f64::INFINITY), |(bi, bv), (i, r)| {
            if r.gradient_max < bv {
                (i, r.gradient_max)
            } else {
                (bi, bv)
            }
        })
        .0;
    let returned_iteration = match config.returned {
        Returned::Best => best_iteration,
        Returned::Last => history.len() - 1,
    };
    let chosen = &history[returned_iteration];
    if obj.holds != Some(returned_iteration) {
        let mut terms: Vec<(&Features, &[f64])> = vec![(features, &chosen.weights)];
        if let (Some(x), Some(wf)) = (aux.as_deref(), chosen.weights_failure.as_deref()) {
            let blocks = split_blocks(x, wf).into_iter().enumerate();
            terms.extend(blocks.map(|(k, w)| (x.features(k), w)));
        }
        obj.calls += 1;
        obj.ev.plan(&terms)?;
    }
    Ok(Fit {
        weights: chosen.weights.clone(),
        weights_failure: chosen.weights_failure.clone(),
        weights_failure_kinds: match (aux.as_deref(), chosen.weights_failure.as_deref()) {
            (Some(x), Some(wf)) => split_blocks(x, wf)
                .into_iter()
                .map(<[f64]>::to_vec)
                .collect(),
            _ => Vec::new(),
        },
        policy: obj.ev.into_policy(),
        stop,
        best_iteration,
        returned_iteration,
        failure: control.failure,
        planner_calls: obj.calls,
        history,
    })
}

/// The blocks' weights laid one after another (as a record holds them),
/// split into one slice per block.
fn split_blocks<'w>(aux: &dyn Auxiliary, mut weights: &'w [f64]) -> Vec<&'w [f64]> {
    (0..aux.blocks())
        .map(|k| {
            let (block, rest) = weights.split_at(aux.features(k).n_features());
            weights = rest;
            block
        })
        .collect()
}

/// The fixed step and Adam: one planner call per iterate; the auxiliary
/// moves after `w^D`.
fn first_order<D: Dynamics + ?Sized, O: Observer + ?Sized>(
    obj: &mut Objective<'_, '_, D>,
    config: &LearnConfig,
    control: &mut Control,
    mut w: Vec<f64>,
    mut aux: Option<&mut (dyn Auxiliary + '_)>,
    observer: &mut O,
    history: &mut Vec<IterationRecord>,
) -> Result<StopReason> {
    let mut adam = match config.optimizer {
        // IRLF's failures count only at a finite lambda (infinity ignores
        // them, and the iterates are MCE IRL's exactly).
        Optimizer::Adam(p) => {
            let with_failures = aux
                .as_deref()
                .is_some_and(|x| (0..x.blocks()).any(|k| x.lambda(k).is_finite()));
            Some(AdamState::new(p, w.len(), p.is_relative(with_failures)))
        }
        _ => None,
    };
    for it in 0.. {
        let point = obj.evaluate(&w, aux.as_deref())?;
        let record = obj.record(it, &point, aux.as_deref(), observer)?;
        history.push(record);
        if let Some(stop) = obj.stop_after(config, control, history, &point, observer)? {
            return Ok(stop);
        }
        match adam.as_mut() {
            Some(a) => a.step(&mut w, &point.grad),
            None => {
                for (wk, g) in w.iter_mut().zip(&point.grad) {
                    *wk -= config.learning_rate * g;
                }
            }
        }
        if let Some(x) = aux.as_deref_mut() {
            x.update(&point.mu_failure);
        }
    }
    unreachable!("the loop returns when a budget runs out")
}

/// Whether a failed planner call is a step too long for the reward's scale
/// (the soft values overflow), which the line search answers by a shorter
/// step rather than an error.
fn is_overflow(e: &IrlError) -> bool {
    matches!(
        e,
        IrlError::Planner(soft_planner::PlannerError::ValueOverflow { .. })
    )
}

/// L-BFGS with a backtracking line search on the MCE IRL dual.
fn lbfgs<D: Dynamics + ?Sized, O: Observer + ?Sized>(
    obj: &mut Objective<'_, '_, D>,
    config: &LearnConfig,
    control: &mut Control,
    params: Lbfgs,
    w: Vec<f64>,
    observer: &mut O,
    history: &mut Vec<IterationRecord>,
) -> Result<StopReason> {
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut memory = LbfgsMemory::new(params.memory);
    let mut point = obj.evaluate(&w, None)?;
    let record = obj.record(0, &point, None, observer)?;
    history.push(record);
    if let Some(stop) = obj.stop_after(config, control, history, &point, observer)? {
        return Ok(stop);
    }
    for it in 1.. {
        let mut d = memory.direction(&point.grad);
        let mut slope0 = dot(&point.grad, &d);
        if slope0.is_nan() || slope0 >= 0.0 {
            // Not a descent direction (rounding in H): restart from the
            // gradient.
            memory.clear();
            d = memory.direction(&point.grad);
            slope0 = dot(&point.grad, &d);
        }
        // The first step has no curvature to scale it: at most unit length.
        let mut alpha = if history.len() == 1 {
            (1.0 / point.gradient_norm).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        let mut out_of_budget = false;
        for _ in 0..params.max_line_search {
            if config.max_planner_calls.is_some_and(|b| obj.calls >= b) {
                out_of_budget = true;
                break;
            }
            let trial: Vec<f64> = point.w.iter().zip(&d).map(|(x, d)| x + alpha * d).collect();
            let (f, slope, candidate) = match obj.evaluate(&trial, None) {
                Ok(p) => (p.dual, dot(&p.grad, &d), Some(p)),
                Err(e) if is_overflow(&e) => (f64::INFINITY, f64::NAN, None),
                Err(e) => return Err(e),
            };
            if accept(point.dual, slope0, alpha, params.armijo, f, slope) {
                accepted = candidate;
                break;
            }
            alpha = backtrack(point.dual, slope0, alpha, f);
        }
        let Some(next) = accepted else {
            let failed = control.failure.as_ref().map(failure_stop);
            return Ok(failed.unwrap_or(if out_of_budget {
                StopReason::PlannerBudget
            } else {
                StopReason::LineSearchFailed
            }));
        };
        let s = next.w.iter().zip(&point.w).map(|(a, b)| a - b).collect();
        let y = next
            .grad
            .iter()
            .zip(&point.grad)
            .map(|(a, b)| a - b)
            .collect();
        memory.push(s, y);
        point = next;
        let record = obj.record(it, &point, None, observer)?;
        history.push(record);
        if let Some(stop) = obj.stop_after(config, control, history, &point, observer)? {
            return Ok(stop);
        }
    }
    unreachable!("the loop returns when a budget runs out")
}
