//! Telling a fit that cannot succeed from one that is slow: the proof that
//! the dual is unbounded below, and the three tests of divergence.
//!
//! ## Unbounded: a certificate, never a guess
//!
//! For any policy `pi0` of the model whose feature expectations from `P_D`
//! are exactly `mu~D`, the MCE dual satisfies
//!
//! ```text
//! g(w) = sum_s P_D(s) V_1(s; w) - w . mu~D  >=  E_pi0[sum_t w . phi] + H(pi0) - w . mu~D  =  H(pi0)  >=  0
//! ```
//!
//! (the soft value is the maximum over policies of reward plus causal
//! entropy, and that entropy is never negative). So a single point `w` with
//! `g(w) < 0` proves that no policy of the model produces `mu~D`: the dual
//! then falls without end along some direction, and no number of iterations
//! will match the demonstrations. The loop reports
//! [`crate::StopReason::Unbounded`] only with such a point in hand
//! ([`Unbounded::certificate`]); a feasible fit, however slow, is never
//! flagged.
//!
//! The point comes from two places:
//!
//! 1. **The iterates.** MCE IRL's recorded dual is `g(w)` itself (with
//!    `l2 = 0`); the first iterate where it is below `-1e-9 (|sum P V| +
//!    |w . mu~| + 1)` (rounding of its two terms) is the proof. L-BFGS, whose
//!    steps grow along the direction of descent, gets there in a few
//!    iterates.
//! 2. **Probes.** A first-order step moves slowly, so the loop also plans,
//!    off the path, at a point far along the direction the weights have been
//!    moving, when the iterates look like a dual falling without end: at
//!    iterate `k >= 2W` (`W =` [`WINDOW`] `= 10`), with `w_a, w_b, w_c` the
//!    weights of iterates `k - 2W`, `k - W`, `k`, the probe is made when
//!    - the weights' norm grew over both windows, `|w_a| < |w_b| < |w_c|`;
//!    - the direction is stable, `cos(w_b - w_a, w_c - w_b) >= 0.9`;
//!    - (MCE IRL) the dual fell over both windows and not much less over
//!      the second, `g_b - g_c >= 0.5 (g_a - g_b) > 0`: linear, not
//!      levelling off.
//!
//!    With `d` the unit direction of `w_c - w_b`, the probe point is `w_c +
//!    t d` with `t = max(2 max(g_c, 0) / (-grad . d), 4 |w_c|, 1)` (where a
//!    linear fall from `g_c` at the current slope passes `-g_c`); IRLF, whose
//!    recorded dual is not `g`, uses `t = max(4 |w^D|, 1)` on its `w^D`. A
//!    probe that proves nothing costs one planner call and postpones the
//!    next by a spacing that starts at `W` iterates and doubles each time, so
//!    a run of `n` iterates makes at most about `log2(n / W)` probes. Probes
//!    are counted in [`crate::IterationRecord::planner_calls`] and never
//!    become iterates.
//!
//! The features named ([`Unbounded::features`]) are those whose component
//! of the unit direction is at least a third of the largest: a feature the
//! demonstrations never show but every policy reaches has its weight run to
//! minus infinity. The remedies are `l2 > 0` (the dual then always has a
//! minimiser) or more demonstrations. With `l2 > 0` nothing is tested.
//!
//! ## Diverged: three tests, `K =` [`DIVERGENCE_RUN`] `= 10`
//!
//! - **The gradient grew** (fixed step and Adam, MCE IRL and IRLF): its
//!   2-norm rose, by more than rounding, at each of the last `K` iterates
//!   and is now above its norm at iterate 0 (the fit is worse than where it
//!   started, and getting worse).
//! - **No progress** (fixed step and Adam, MCE IRL and IRLF): over the last
//!   [`NO_PROGRESS_WINDOW`] `= 50` iterates, all planned with the final
//!   `lambda`, the gradient's 2-norm averaged above its norm at iterate 0,
//!   and its mean over the newer 25 is not below its mean over the older 25:
//!   an iteration that oscillates without growing, further from the
//!   demonstrations than where it started and not getting closer. IRLF's
//!   `w^F` can hold the successes' mismatch above its start for a while on
//!   the way to its fixed point, where it is zero; it is then falling.
//! - **The dual rose** (fixed step, MCE IRL): it stayed above the lowest
//!   value seen so far by more than `1e-9 max(|g_min|, 1)` at each of the
//!   last `K` iterates. A fixed step below `2 / L` (`L` the largest
//!   curvature of the dual on the path) lowers the dual at every step, so a
//!   dual that goes up and stays up says the step is too large for the
//!   features' scale. IRLF's dual moves with `w^F` and `lambda`, and Adam is
//!   not a descent method, so neither is judged by it.
//!
//! The remedy: a smaller step, or L-BFGS (MCE IRL), which finds its step.
//! With IRLF the usual cause is eq. (38) itself: `w^F = (mu_pi|F - mu~F) /
//! lambda` follows the policy, so when `lambda` is small against how fast
//! `mu_pi|F` moves with the reward (its Jacobian, the features' covariance,
//! grows with their scale and the horizon) the iteration oscillates with
//! growing amplitude whatever the step; the remedy is a larger `lambda`.

use crate::history::IterationRecord;

/// Iterates per window of the probe's trigger.
pub const WINDOW: usize = 10;

/// Consecutive iterates of growth that make a divergence.
pub const DIVERGENCE_RUN: usize = 10;

/// Iterates over which the no-progress test averages the gradient.
pub const NO_PROGRESS_WINDOW: usize = 50;

/// Relative rounding allowance of the certificate `g(w) < 0`.
pub const CERTIFICATE_TOLERANCE: f64 = 1e-9;

/// Why a fit cannot succeed, with what shows it ([`crate::Fit::failure`]).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FitFailure {
    /// The dual is unbounded below.
    Unbounded(Unbounded),
    /// The iteration diverged.
    Diverged(Divergence),
}

/// The proof that no policy of the model matches `mu~D`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Unbounded {
    /// The iterate at which it was shown.
    pub iteration: usize,
    /// Weights `w` with `g(w) < 0` (the MCE dual of the successful
    /// demonstrations, without any penalty).
    pub certificate: Vec<f64>,
    /// `g(certificate)`.
    pub certificate_dual: f64,
    /// The unit direction along which the weights were running.
    pub direction: Vec<f64>,
    /// The features that carry the direction, largest component first.
    pub features: Vec<UnboundedFeature>,
}

/// A feature along which the dual falls without end.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct UnboundedFeature {
    /// Its index.
    pub feature: usize,
    /// Its component of the unit direction (negative: its weight runs to
    /// minus infinity, the demonstrations show less of it than any policy
    /// can).
    pub direction: f64,
    /// Its empirical expectation `mu~D`.
    pub mu_tilde: f64,
    /// Its expectation under the policy of the iterate where it was shown.
    pub mu_pi: f64,
}

/// Which test found a divergence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DivergenceTest {
    /// The gradient's norm grew at [`DIVERGENCE_RUN`] consecutive iterates
    /// to above its initial norm.
    GradientGrew,
    /// The dual stayed above its lowest value at [`DIVERGENCE_RUN`]
    /// consecutive iterates under the fixed step.
    DualRose,
    /// The gradient's norm, averaged over the last [`NO_PROGRESS_WINDOW`]
    /// iterates (all with the final `lambda`), is above its initial norm
    /// and not falling (the newer half's mean at least the older half's).
    NoProgress,
}

/// A divergence and where it was found.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Divergence {
    /// The iterate at which it was found.
    pub iteration: usize,
    /// The test.
    pub test: DivergenceTest,
    /// The gradient's 2-norm at iterate 0.
    pub initial_gradient_norm: f64,
    /// The gradient's 2-norm at the iterate where it was found (its mean
    /// over the window for [`DivergenceTest::NoProgress`]).
    pub gradient_norm: f64,
    /// The lowest dual seen.
    pub lowest_dual: f64,
    /// The dual at the iterate where it was found.
    pub dual: f64,
    /// Whether the run had failed demonstrations (IRLF), whose closed-form
    /// `w^F` (eq. 38) is the usual cause.
    #[cfg_attr(feature = "serde", serde(default))]
    pub with_failures: bool,
}

impl FitFailure {
    /// The iterate at which it was found.
    pub fn iteration(&self) -> usize {
        match self {
            FitFailure::Unbounded(u) => u.iteration,
            FitFailure::Diverged(d) => d.iteration,
        }
    }

    /// What to do about it.
    pub fn remedy(&self) -> &'static str {
        match self {
            FitFailure::Unbounded(_) => {
                "add an L2 penalty (l2 > 0), which always has a minimiser, or give more \
                 demonstrations"
            }
            FitFailure::Diverged(d) if d.with_failures => {
                "use a larger lambda (eq. 38 is a stable iteration only while lambda exceeds how \
                 fast the failures' feature expectations change with the reward, which grows with \
                 the features' scale and the horizon), or a smaller step"
            }
            FitFailure::Diverged(_) => {
                "use a smaller step, or L-BFGS, which finds its own step (MCE IRL)"
            }
        }
    }
}

/// A full sentence: what failed, where, what shows it, the remedy.
impl std::fmt::Display for FitFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FitFailure::Unbounded(u) => {
                write!(
                    f,
                    "the dual is unbounded below (shown at iteration {}: the dual is {:.3e} < 0 \
                     at a point along the weights' direction): no policy of the model produces \
                     the demonstrations' feature expectations",
                    u.iteration, u.certificate_dual
                )?;
                if !u.features.is_empty() {
                    f.write_str("; the direction is carried by ")?;
                    for (i, x) in u.features.iter().enumerate() {
                        if i > 0 {
                            f.write_str(", ")?;
                        }
                        write!(
                            f,
                            "feature {} (weight to {} infinity; demonstrations {:.4}, policy {:.4})",
                            x.feature,
                            if x.direction < 0.0 { "minus" } else { "plus" },
                            x.mu_tilde,
                            x.mu_pi
                        )?;
                    }
                }
            }
            FitFailure::Diverged(d) => match d.test {
                DivergenceTest::GradientGrew => write!(
                    f,
                    "diverged at iteration {}: the gradient's norm grew at each of the last {} \
                     iterates to {:.3e}, above its initial {:.3e}",
                    d.iteration, DIVERGENCE_RUN, d.gradient_norm, d.initial_gradient_norm
                )?,
                DivergenceTest::NoProgress => write!(
                    f,
                    "diverged at iteration {}: over the last {} iterates the gradient's norm \
                     averaged {:.3e}, above its initial {:.3e}, and did not fall; the fit is not \
                     getting closer to the demonstrations",
                    d.iteration, NO_PROGRESS_WINDOW, d.gradient_norm, d.initial_gradient_norm
                )?,
                DivergenceTest::DualRose => write!(
                    f,
                    "diverged at iteration {}: the dual stayed above its lowest value {:.6e} at \
                     each of the last {} iterates (now {:.6e}); the fixed step is too large for \
                     the features' scale",
                    d.iteration, d.lowest_dual, DIVERGENCE_RUN, d.dual
                )?,
            },
        }
        write!(f, "; remedy: {}", self.remedy())
    }
}

/// What the watch needs of the current iterate besides the history.
pub(crate) struct Current<'a> {
    /// The gradient of the minimised objective.
    pub grad: &'a [f64],
    /// `mu_pi|D`.
    pub mu: &'a [f64],
    /// `mu~D`.
    pub mu_tilde: &'a [f64],
    /// The MCE dual `g(w)` and its rounding scale, when the iterate planned
    /// with `w^D . phi^D` alone and no penalty.
    pub certificate: Option<(f64, f64)>,
}

/// What the watch asks of the loop.
pub(crate) enum Verdict {
    /// Nothing to report.
    Fine,
    /// Plan at these weights and report `g` there ([`Watch::probe_result`]).
    Probe {
        /// The point.
        weights: Vec<f64>,
        /// The unit direction it lies along.
        direction: Vec<f64>,
    },
    /// The fit cannot succeed.
    Failed(FitFailure),
}

/// Which tests apply to a run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tests {
    /// Unbounded: the certificate and probes (off with `l2 > 0`).
    pub unbounded: bool,
    /// The dual is judged by its value (the certificate from iterates, the
    /// linear-fall trigger, the dual-rose test): MCE IRL.
    pub dual_is_mce: bool,
    /// The gradient-grew and no-progress tests (first-order optimizers).
    pub gradient_grew: bool,
    /// The dual-rose test (fixed step, MCE IRL).
    pub dual_rose: bool,
}

/// The state of the tests across iterates.
pub(crate) struct Watch {
    tests: Tests,
    next_probe: usize,
    spacing: usize,
    grew: usize,
    above: usize,
    lowest_dual: f64,
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// The unit vector along `x`, if `x` is not zero.
fn unit(x: &[f64]) -> Option<Vec<f64>> {
    let n = norm(x);
    (n > 0.0 && n.is_finite()).then(|| x.iter().map(|v| v / n).collect())
}

/// Whether `g` at a point proves the dual unbounded: below minus its
/// rounding allowance.
pub(crate) fn certifies(dual: f64, scale: f64) -> bool {
    dual < -CERTIFICATE_TOLERANCE * scale
}

/// The features whose component of `direction` is at least a third of the
/// largest, largest first.
pub(crate) fn carrying_features(
    direction: &[f64],
    mu_tilde: &[f64],
    mu_pi: &[f64],
) -> Vec<UnboundedFeature> {
    let top = direction.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let mut out: Vec<UnboundedFeature> = direction
        .iter()
        .enumerate()
        .filter(|(_, d)| top > 0.0 && d.abs() >= top / 3.0)
        .map(|(k, &d)| UnboundedFeature {
            feature: k,
            direction: d,
            mu_tilde: mu_tilde[k],
            mu_pi: mu_pi[k],
        })
        .collect();
    out.sort_by(|a, b| b.direction.abs().total_cmp(&a.direction.abs()));
    out
}

impl Watch {
    pub(crate) fn new(tests: Tests) -> Self {
        Watch {
            tests,
            next_probe: 2 * WINDOW,
            spacing: WINDOW,
            grew: 0,
            above: 0,
            lowest_dual: f64::INFINITY,
        }
    }

    /// Judges the newest iterate (the last of `history`).
    pub(crate) fn after(&mut self, history: &[IterationRecord], cur: &Current<'_>) -> Verdict {
        let k = history.len() - 1;
        let rec = &history[k];
        if self.tests.unbounded {
            if let Some((g, scale)) = cur.certificate {
                if certifies(g, scale) {
                    let back = &history[k.saturating_sub(WINDOW)].weights;
                    let direction = unit(&diff(&rec.weights, back))
                        .or_else(|| unit(&rec.weights))
                        .unwrap_or_else(|| vec![0.0; rec.weights.len()]);
                    return Verdict::Failed(FitFailure::Unbounded(Unbounded {
                        iteration: k,
                        certificate: rec.weights.clone(),
                        certificate_dual: g,
                        features: carrying_features(&direction, cur.mu_tilde, cur.mu),
                        direction,
                    }));
                }
            }
        }
        if let Some(f) = self.diverged(history) {
            return Verdict::Failed(FitFailure::Diverged(f));
        }
        if self.tests.unbounded {
            if let Some((weights, direction)) = self.trigger(history, cur) {
                return Verdict::Probe { weights, direction };
            }
        }
        Verdict::Fine
    }

    /// The outcome of a probe made at iterate `k`: `g` there (`None` if the
    /// planner could not plan there) and its rounding scale.
    pub(crate) fn probe_result(
        &mut self,
        k: usize,
        weights: Vec<f64>,
        direction: Vec<f64>,
        dual: Option<(f64, f64)>,
        cur: &Current<'_>,
    ) -> Option<FitFailure> {
        match dual {
            Some((g, scale)) if certifies(g, scale) => Some(FitFailure::Unbounded(Unbounded {
                iteration: k,
                certificate: weights,
                certificate_dual: g,
                features: carrying_features(&direction, cur.mu_tilde, cur.mu),
                direction,
            })),
            _ => {
                self.next_probe = k + self.spacing;
                self.spacing = self.spacing.saturating_mul(2);
                None
            }
        }
    }

    fn diverged(&mut self, history: &[IterationRecord]) -> Option<Divergence> {
        let k = history.len() - 1;
        let rec = &history[k];
        let found = |test, lowest_dual| Divergence {
            iteration: k,
            test,
            initial_gradient_norm: history[0].gradient_norm,
            gradient_norm: rec.gradient_norm,
            lowest_dual,
            dual: rec.dual,
            with_failures: !self.tests.dual_is_mce,
        };
        if self.tests.gradient_grew && k > 0 {
            let prev = history[k - 1].gradient_norm;
            if rec.gradient_norm > prev * (1.0 + 1e-12) {
                self.grew += 1;
            } else {
                self.grew = 0;
            }
            if self.grew >= DIVERGENCE_RUN && rec.gradient_norm > history[0].gradient_norm {
                return Some(found(DivergenceTest::GradientGrew, self.lowest_dual));
            }
            if k >= NO_PROGRESS_WINDOW {
                let window = &history[k + 1 - NO_PROGRESS_WINDOW..];
                if window.iter().all(|r| r.same_lambdas(rec)) {
                    let half = NO_PROGRESS_WINDOW / 2;
                    let mean = |w: &[IterationRecord]| {
                        w.iter().map(|r| r.gradient_norm).sum::<f64>() / w.len() as f64
                    };
                    let (older, newer) = (mean(&window[..half]), mean(&window[half..]));
                    let all = mean(window);
                    if all > history[0].gradient_norm && newer >= older {
                        let mut d = found(DivergenceTest::NoProgress, self.lowest_dual);
                        d.gradient_norm = all;
                        return Some(d);
                    }
                }
            }
        }
        if self.tests.dual_rose {
            if rec.dual < self.lowest_dual {
                self.lowest_dual = rec.dual;
                self.above = 0;
            } else if rec.dual > self.lowest_dual + 1e-9 * self.lowest_dual.abs().max(1.0) {
                self.above += 1;
            } else {
                self.above = 0;
            }
            if self.above >= DIVERGENCE_RUN {
                return Some(found(DivergenceTest::DualRose, self.lowest_dual));
            }
        }
        None
    }

    /// The probe point, when the iterates look like an unbounded fall.
    fn trigger(
        &self,
        history: &[IterationRecord],
        cur: &Current<'_>,
    ) -> Option<(Vec<f64>, Vec<f64>)> {
        let k = history.len() - 1;
        if k < 2 * WINDOW || k < self.next_probe {
            return None;
        }
        let (a, b, c) = (&history[k - 2 * WINDOW], &history[k - WINDOW], &history[k]);
        let (na, nb, nc) = (norm(&a.weights), norm(&b.weights), norm(&c.weights));
        if !(na < nb && nb < nc) {
            return None;
        }
        let (d1, d2) = (diff(&b.weights, &a.weights), diff(&c.weights, &b.weights));
        let cos = dot(&d1, &d2) / (norm(&d1) * norm(&d2));
        if cos.is_nan() || cos < 0.9 {
            return None;
        }
        let d = unit(&d2)?;
        let t = if self.tests.dual_is_mce {
            let (fall_1, fall_2) = (a.dual - b.dual, b.dual - c.dual);
            if !(fall_1 > 0.0 && fall_2 >= 0.5 * fall_1) {
                return None;
            }
            let slope = dot(cur.grad, &d);
            if slope.is_nan() || slope >= 0.0 {
                return None;
            }
            let g = cur.certificate.map_or(c.dual, |(g, _)| g);
            (2.0 * g.max(0.0) / -slope).max(4.0 * nc).max(1.0)
        } else {
            (4.0 * nc).max(1.0)
        };
        if !t.is_finite() {
            return None;
        }
        let w = c.weights.iter().zip(&d).map(|(x, y)| x + t * y).collect();
        Some((w, d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_certificate_allows_rounding_only() {
        assert!(certifies(-1e-6, 10.0));
        assert!(!certifies(-1e-9, 10.0));
        assert!(!certifies(0.0, 1.0));
        assert!(!certifies(f64::NAN, 1.0));
    }

    #[test]
    fn carrying_features_are_those_within_a_third_of_the_largest() {
        let d = [0.1, -0.9, 0.35, 0.29];
        let mu_t = [0.0, 0.0, 1.0, 2.0];
        let mu_p = [0.5, 0.25, 1.5, 2.5];
        let f = carrying_features(&d, &mu_t, &mu_p);
        let idx: Vec<usize> = f.iter().map(|x| x.feature).collect();
        assert_eq!(idx, vec![1, 2]);
        assert_eq!(f[0].mu_pi, 0.25);
        assert!(carrying_features(&[0.0, 0.0], &mu_t, &mu_p).is_empty());
    }
}
