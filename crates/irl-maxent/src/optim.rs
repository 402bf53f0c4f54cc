//! The optimizers of the dual: the paper's fixed step, Adam, and L-BFGS
//! with a backtracking line search.
//!
//! Each is a rule for the next `w^D` given the gradient `mu_pi|D - mu~D`
//! (and, for L-BFGS, the dual itself). The loop in [`crate::run`] owns the
//! planner calls; this module holds the arithmetic, so that it can be tested
//! without a model.

use std::collections::VecDeque;

use crate::error::{IrlError, Result};

/// How `w^D` moves along the dual's gradient.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Optimizer {
    /// `w <- w - alpha g` with `alpha = LearnConfig::learning_rate`
    /// (eq. 19; the paper's rule, used by every reproduction).
    #[default]
    Fixed,
    /// Adam (Kingma & Ba 2015) on `w^D`; with IRLF, `w^F` keeps its closed
    /// form (eq. 38).
    Adam(Adam),
    /// Limited-memory BFGS on the MCE IRL dual `g(w)` with a backtracking
    /// line search; every trial point is a planner call. MCE IRL only: IRLF
    /// changes its objective every iteration (`w^F` and `lambda` move), which
    /// breaks the curvature pairs and the line search's comparisons.
    Lbfgs(Lbfgs),
}

/// A name that is not an optimizer's.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("optimizer must be 'fixed', 'adam' or 'lbfgs', not {0:?}")]
pub struct UnknownOptimizer(pub String);

/// `fixed`, `adam` or `lbfgs` ([`Optimizer::name`]), each with its default
/// parameters.
impl std::str::FromStr for Optimizer {
    type Err = UnknownOptimizer;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        match s {
            "fixed" => Ok(Optimizer::Fixed),
            "adam" => Ok(Optimizer::Adam(Adam::default())),
            "lbfgs" => Ok(Optimizer::Lbfgs(Lbfgs::default())),
            other => Err(UnknownOptimizer(other.to_string())),
        }
    }
}

impl Optimizer {
    /// The short name used by the command line and in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Optimizer::Fixed => "fixed",
            Optimizer::Adam(_) => "adam",
            Optimizer::Lbfgs(_) => "lbfgs",
        }
    }

    /// Checks the optimizer's parameters.
    ///
    /// # Errors
    /// [`IrlError::InvalidConfig`] naming the parameter.
    pub fn check(&self) -> Result<()> {
        let bad = |name, value: String, expected| {
            Err(IrlError::InvalidConfig {
                name,
                value,
                expected,
            })
        };
        match *self {
            Optimizer::Fixed => Ok(()),
            Optimizer::Adam(a) => {
                if !(a.step.is_finite() && a.step > 0.0) {
                    bad("adam.step", a.step.to_string(), "finite and positive")
                } else if !(0.0..1.0).contains(&a.beta1) {
                    bad("adam.beta1", a.beta1.to_string(), "in [0, 1)")
                } else if !(0.0..1.0).contains(&a.beta2) {
                    bad("adam.beta2", a.beta2.to_string(), "in [0, 1)")
                } else if !(a.epsilon.is_finite() && a.epsilon > 0.0) {
                    bad("adam.epsilon", a.epsilon.to_string(), "finite and positive")
                } else {
                    Ok(())
                }
            }
            Optimizer::Lbfgs(l) => {
                if l.memory == 0 {
                    bad("lbfgs.memory", "0".into(), "at least 1")
                } else if !(l.armijo > 0.0 && l.armijo < 0.5) {
                    bad("lbfgs.armijo", l.armijo.to_string(), "in (0, 0.5)")
                } else if l.max_line_search == 0 {
                    bad("lbfgs.max_line_search", "0".into(), "at least 1")
                } else {
                    Ok(())
                }
            }
        }
    }
}

/// As a reader would write it: `fixed step`, `Adam (step 0.1, betas 0.9 /
/// 0.999)`, `L-BFGS (memory 10)`.
impl std::fmt::Display for Optimizer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Optimizer::Fixed => f.write_str("fixed step"),
            Optimizer::Adam(a) => write!(
                f,
                "Adam (step {}{}, betas {} / {}, epsilon {:e})",
                a.step,
                match a.scale {
                    AdamScale::Auto => ", x the initial gradient's max-norm with failures",
                    AdamScale::Absolute => "",
                    AdamScale::Relative => " x the initial gradient's max-norm",
                },
                a.beta1,
                a.beta2,
                a.epsilon
            ),
            Optimizer::Lbfgs(l) => write!(
                f,
                "L-BFGS (memory {}, Armijo {:e}, at most {} trials per line search)",
                l.memory, l.armijo, l.max_line_search
            ),
        }
    }
}

/// What Adam's step is measured in ([`Adam::scale`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum AdamScale {
    /// Relative with failed demonstrations (IRLF at a finite `lambda`),
    /// absolute without (MCE IRL): the choice measured best for each.
    #[default]
    Auto,
    /// Each weight moves by about `step` per iteration, as in most Adam
    /// implementations.
    Absolute,
    /// Each weight moves by about `step * ||g_0||_inf` per iteration: Adam's
    /// first move of the steepest weight equals the fixed step `step` there.
    Relative,
}

/// Adam's parameters.
///
/// Adam moves every weight by about the same amount per iteration whatever
/// the gradient's size, so the step that suits a model depends on how large
/// its weights must grow. [`AdamScale`] says whether `step` is that amount
/// (absolute) or a multiple of the first gradient's max-norm (relative).
///
/// IRLF needs the relative step: `w^F` is eq. (38)'s closed form at every
/// iteration, as large as the failures' feature mismatch, while `w^D` moves
/// by Adam's step. On features that count visits over a long horizon
/// (FrozenLake with one-hot states, `h = 60`, `||g_0||_inf = 18`), an
/// absolute step of 0.1 leaves `w^D` near zero for dozens of iterations, and
/// in that time `w^F` locks onto the failures' own states (a policy that
/// visits the holes more than the failures did makes eq. 38 reward the holes,
/// which makes it visit them more): success 0.002, 97 % in a hole. The fixed
/// step fails the same way at `alpha = 0.01` and works at 0.03-0.3; Adam
/// works from an absolute step of 0.3, and at a relative step of 0.03-0.3.
/// MCE IRL alone has no `w^F` to keep pace with, and there the absolute
/// step of 0.1 was measured faster at paper scale (107 planner calls to a
/// mismatch of 1e-4 at 837,808 states, where the relative step had not got
/// there in 300), though slower on the gridworld (2,855 against 826). So by
/// default ([`AdamScale::Auto`]) the step is relative for IRLF and absolute
/// for MCE IRL.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Adam {
    /// Step size (times `||g_0||_inf` when relative).
    pub step: f64,
    /// Decay of the first moment.
    pub beta1: f64,
    /// Decay of the second moment.
    pub beta2: f64,
    /// Added to the square root of the second moment.
    pub epsilon: f64,
    /// What `step` is measured in.
    #[cfg_attr(feature = "serde", serde(default))]
    pub scale: AdamScale,
}

impl Default for Adam {
    /// Step 0.1 (relative for IRLF, absolute for MCE IRL), betas 0.9 /
    /// 0.999, epsilon 1e-8.
    fn default() -> Self {
        Adam {
            step: 0.1,
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-8,
            scale: AdamScale::Auto,
        }
    }
}

impl Adam {
    /// Adam with an absolute step: the weights move by about `step` per
    /// iteration.
    pub fn absolute(step: f64) -> Self {
        Adam {
            step,
            scale: AdamScale::Absolute,
            ..Adam::default()
        }
    }

    /// Adam with a step relative to the initial gradient's max-norm.
    pub fn relative(step: f64) -> Self {
        Adam {
            step,
            scale: AdamScale::Relative,
            ..Adam::default()
        }
    }

    /// Whether the step is relative, for a run with (`true`) or without
    /// failed demonstrations.
    pub fn is_relative(&self, with_failures: bool) -> bool {
        match self.scale {
            AdamScale::Auto => with_failures,
            AdamScale::Absolute => false,
            AdamScale::Relative => true,
        }
    }
}

/// L-BFGS's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Lbfgs {
    /// Number of curvature pairs kept.
    pub memory: usize,
    /// The sufficient-decrease constant `c1` of the Armijo condition.
    pub armijo: f64,
    /// Trial points per line search before the run stops
    /// ([`crate::StopReason::LineSearchFailed`]).
    pub max_line_search: usize,
}

impl Default for Lbfgs {
    /// Memory 10, Armijo 1e-4, 20 trials.
    fn default() -> Self {
        Lbfgs {
            memory: 10,
            armijo: 1e-4,
            max_line_search: 20,
        }
    }
}

/// Adam's moments, bias-corrected at each step.
#[derive(Clone, Debug)]
pub(crate) struct AdamState {
    params: Adam,
    m: Vec<f64>,
    v: Vec<f64>,
    t: i32,
    /// The step in weight units, fixed at the first step.
    step: f64,
    relative: bool,
}

impl AdamState {
    /// Adam's state for `k` weights, its step relative or not.
    pub(crate) fn new(params: Adam, k: usize, relative: bool) -> Self {
        AdamState {
            params,
            m: vec![0.0; k],
            v: vec![0.0; k],
            t: 0,
            step: params.step,
            relative,
        }
    }

    /// `w <- w - step * m^ / (sqrt(v^) + epsilon)`, with `step` times
    /// `||g_0||_inf` when relative (1 if the first gradient is zero).
    pub(crate) fn step(&mut self, w: &mut [f64], g: &[f64]) {
        let Adam {
            beta1,
            beta2,
            epsilon,
            ..
        } = self.params;
        if self.t == 0 && self.relative {
            let scale = g.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if scale > 0.0 && scale.is_finite() {
                self.step = self.params.step * scale;
            }
        }
        let step = self.step;
        self.t = self.t.saturating_add(1);
        let c1 = 1.0 - beta1.powi(self.t);
        let c2 = 1.0 - beta2.powi(self.t);
        for (((wk, gk), mk), vk) in w.iter_mut().zip(g).zip(&mut self.m).zip(&mut self.v) {
            *mk = beta1 * *mk + (1.0 - beta1) * gk;
            *vk = beta2 * *vk + (1.0 - beta2) * gk * gk;
            *wk -= step * (*mk / c1) / ((*vk / c2).sqrt() + epsilon);
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The curvature pairs `(s, y, 1 / s.y)` of L-BFGS, newest last.
#[derive(Clone, Debug)]
pub(crate) struct LbfgsMemory {
    capacity: usize,
    pairs: VecDeque<(Vec<f64>, Vec<f64>, f64)>,
}

impl LbfgsMemory {
    pub(crate) fn new(capacity: usize) -> Self {
        LbfgsMemory {
            capacity,
            pairs: VecDeque::with_capacity(capacity),
        }
    }

    /// Number of pairs held.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.pairs.len()
    }

    /// Forgets every pair (the direction falls back to steepest descent).
    pub(crate) fn clear(&mut self) {
        self.pairs.clear();
    }

    /// Keeps `(s, y)` if it has positive curvature, `s.y > 1e-12 |s| |y|`
    /// (on a convex dual `s.y >= 0`; a pair at rounding level carries no
    /// information and would blow `H` up). Returns whether it was kept.
    pub(crate) fn push(&mut self, s: Vec<f64>, y: Vec<f64>) -> bool {
        let sy = dot(&s, &y);
        let scale = (dot(&s, &s) * dot(&y, &y)).sqrt();
        if !(sy > 1e-12 * scale && sy.is_finite()) {
            return false;
        }
        if self.pairs.len() == self.capacity {
            self.pairs.pop_front();
        }
        self.pairs.push_back((s, y, 1.0 / sy));
        true
    }

    /// The two-loop recursion: `d = -H g` with `H0 = (s.y / y.y) I` from the
    /// newest pair, `-g` without pairs.
    pub(crate) fn direction(&self, g: &[f64]) -> Vec<f64> {
        let mut q = g.to_vec();
        let mut alphas = Vec::with_capacity(self.pairs.len());
        for (s, y, rho) in self.pairs.iter().rev() {
            let a = rho * dot(s, &q);
            for (qk, yk) in q.iter_mut().zip(y) {
                *qk -= a * yk;
            }
            alphas.push(a);
        }
        if let Some((s, y, _)) = self.pairs.back() {
            let gamma = dot(s, y) / dot(y, y);
            for qk in &mut q {
                *qk *= gamma;
            }
        }
        for ((s, y, rho), a) in self.pairs.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &q);
            for (qk, sk) in q.iter_mut().zip(s) {
                *qk += (a - b) * sk;
            }
        }
        for qk in &mut q {
            *qk = -*qk;
        }
        q
    }
}

/// Whether a trial step `alpha` along `d` is accepted, given the dual `f0`
/// and slope `slope0 = g0 . d < 0` at the start and the dual `f` and slope
/// `slope = g . d` at the trial.
///
/// Accepted when the Armijo condition holds (`f <= f0 + c1 alpha slope0`),
/// or, when the predicted decrease `-alpha slope0` is itself below the
/// dual's rounding (`1e-10 max(|f0|, 1)`), when `f` is within that rounding
/// of `f0` and the approximate Wolfe conditions of Hager & Zhang (2005) hold
/// (`0.9 slope0 <= slope <= -0.8 slope0`): near the optimum the dual's change
/// is smaller than its rounding error, while its slope, a difference of
/// feature expectations, is still exact to many digits.
pub(crate) fn accept(f0: f64, slope0: f64, alpha: f64, c1: f64, f: f64, slope: f64) -> bool {
    if !(f.is_finite() && slope.is_finite()) {
        return false;
    }
    let armijo = f <= f0 + c1 * alpha * slope0;
    let noise = 1e-10 * f0.abs().max(1.0);
    let flat = -alpha * slope0 <= noise && f <= f0 + noise;
    let approx_wolfe = 0.9 * slope0 <= slope && slope <= -0.8 * slope0;
    armijo || (flat && approx_wolfe)
}

/// The next, shorter trial step after `alpha` was refused: the minimiser of
/// the quadratic through `f0`, `slope0` and `f(alpha)`, kept within
/// `[0.1 alpha, 0.5 alpha]` (and `0.1 alpha` if `f` is not finite).
pub(crate) fn backtrack(f0: f64, slope0: f64, alpha: f64, f: f64) -> f64 {
    let curvature = (f - f0 - slope0 * alpha) / (alpha * alpha);
    let t = if f.is_finite() && curvature > 0.0 {
        -slope0 / (2.0 * curvature)
    } else {
        0.1 * alpha
    };
    t.clamp(0.1 * alpha, 0.5 * alpha)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optimizers_parse_from_their_names() {
        for o in [
            Optimizer::Fixed,
            Optimizer::Adam(Adam::default()),
            Optimizer::Lbfgs(Lbfgs::default()),
        ] {
            assert_eq!(o.name().parse::<Optimizer>(), Ok(o));
        }
        assert_eq!(
            "sgd".parse::<Optimizer>(),
            Err(UnknownOptimizer("sgd".into()))
        );
    }

    /// A convex quadratic `f(x) = 1/2 x' A x - b' x` with its gradient.
    fn quadratic(a: &[[f64; 3]; 3], b: &[f64; 3], x: &[f64]) -> (f64, Vec<f64>) {
        let ax: Vec<f64> = (0..3).map(|i| dot(&a[i], x)).collect();
        let f = 0.5 * dot(x, &ax) - dot(b, x);
        let g = ax.iter().zip(b).map(|(p, q)| p - q).collect();
        (f, g)
    }

    const A: [[f64; 3]; 3] = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
    const B: [f64; 3] = [1.0, -2.0, 0.5];

    #[test]
    fn two_loop_recursion_satisfies_the_secant_equation() {
        // Whatever the older pairs, the BFGS matrix maps the newest y to
        // the newest s: H y = s, so direction(y) = -s.
        let mut mem = LbfgsMemory::new(3);
        for e in [[1.0, 0.0, 0.0], [0.3, 1.0, 0.0], [0.0, -0.2, 1.0]] {
            let y: Vec<f64> = (0..3).map(|i| dot(&A[i], &e)).collect();
            assert!(mem.push(e.to_vec(), y.clone()));
            let d = mem.direction(&y);
            for (dk, sk) in d.iter().zip(e) {
                assert!((dk + sk).abs() < 1e-12, "{d:?} vs {e:?}");
            }
        }
    }

    #[test]
    fn without_pairs_the_direction_is_steepest_descent_and_old_pairs_drop() {
        let mut mem = LbfgsMemory::new(2);
        assert_eq!(mem.direction(&[1.0, -2.0]), vec![-1.0, 2.0]);
        assert!(mem.push(vec![1.0, 0.0], vec![2.0, 0.0]));
        assert!(mem.push(vec![0.0, 1.0], vec![0.0, 4.0]));
        assert!(mem.push(vec![1.0, 1.0], vec![2.0, 4.0]));
        assert_eq!(mem.len(), 2);
        // Zero and negative curvature are refused.
        assert!(!mem.push(vec![1.0, 0.0], vec![0.0, 1.0]));
        assert!(!mem.push(vec![1.0, 0.0], vec![-1.0, 0.0]));
        assert_eq!(mem.len(), 2);
        mem.clear();
        assert_eq!(mem.len(), 0);
    }

    #[test]
    fn direction_is_a_descent_direction() {
        let mut mem = LbfgsMemory::new(5);
        let mut x = vec![2.0, -1.0, 0.5];
        let (mut f, mut g) = quadratic(&A, &B, &x);
        for _ in 0..6 {
            let d = mem.direction(&g);
            let slope0 = dot(&g, &d);
            assert!(slope0 < 0.0);
            let mut alpha = 1.0;
            loop {
                let xt: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x + alpha * d).collect();
                let (ft, gt) = quadratic(&A, &B, &xt);
                if accept(f, slope0, alpha, 1e-4, ft, dot(&gt, &d)) {
                    assert!(ft < f, "the dual decreases: {ft} vs {f}");
                    let s = xt.iter().zip(&x).map(|(a, b)| a - b).collect();
                    let y = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
                    mem.push(s, y);
                    (x, f, g) = (xt, ft, gt);
                    break;
                }
                alpha = backtrack(f, slope0, alpha, ft);
            }
        }
        assert!(g.iter().all(|g| g.abs() < 1e-10), "{g:?}");
    }

    #[test]
    fn backtracking_stays_in_its_bracket_and_finds_a_quadratics_minimum() {
        // f(t) = (t - 0.3)^2: f0 = 0.09, slope0 = -0.6; from alpha = 1 the
        // interpolant is exact, t* = 0.3, inside [0.1, 0.5].
        let f = |t: f64| (t - 0.3) * (t - 0.3);
        assert!((backtrack(f(0.0), -0.6, 1.0, f(1.0)) - 0.3).abs() < 1e-12);
        assert_eq!(backtrack(0.0, -1.0, 1.0, f64::INFINITY), 0.1);
        assert_eq!(backtrack(0.0, -1.0, 1.0, f64::NAN), 0.1);
        // Far too long a step: the minimiser is tiny, clamped to 0.1 alpha.
        assert_eq!(backtrack(0.0, -1e-6, 1.0, 1e6), 0.1);
    }

    #[test]
    fn acceptance_needs_decrease_or_a_flat_dual_with_a_wolfe_slope() {
        // Armijo; a predicted decrease of 0.5 must be seen.
        assert!(accept(1.0, -1.0, 0.5, 1e-4, 0.9, -0.5));
        assert!(!accept(1.0, -1.0, 0.5, 1e-4, 1.0, -0.5));
        // Within rounding of f0 and the slope has risen: accepted.
        assert!(accept(1.0, -1e-11, 1.0, 1e-4, 1.0 + 1e-12, -1e-12));
        // Within rounding but the slope is still as steep: refused.
        assert!(!accept(1.0, -1e-11, 1.0, 1e-4, 1.0 + 1e-12, -0.95e-11));
        // Overshot far beyond the minimum along d: refused.
        assert!(!accept(1.0, -1e-11, 1.0, 1e-4, 1.0 + 1e-12, 0.9e-11));
        // Above the rounding band: refused.
        assert!(!accept(1.0, -1e-11, 1.0, 1e-4, 1.0 + 1e-9, -1e-12));
        assert!(!accept(1.0, -1.0, 0.5, 1e-4, f64::NAN, -0.5));
    }

    #[test]
    fn adam_auto_is_relative_exactly_with_failures() {
        let a = Adam::default();
        assert!(a.is_relative(true) && !a.is_relative(false));
        assert!(!Adam::absolute(0.1).is_relative(true));
        assert!(Adam::relative(0.1).is_relative(false));
    }

    #[test]
    fn adam_first_step_moves_each_weight_by_the_step() {
        // Bias correction makes the first step exactly step * sign(g)
        // (up to epsilon); relative, step * ||g_0||_inf * sign(g), and the
        // scale stays that of the first gradient.
        for (params, unit) in [(Adam::absolute(0.1), 0.1), (Adam::relative(0.1), 0.2)] {
            let mut st = AdamState::new(params, 3, params.is_relative(false));
            let mut w = vec![0.0, 1.0, -1.0];
            st.step(&mut w, &[2.0, -0.5, 1e-3]);
            let want = [-unit, 1.0 + unit, -1.0 - unit];
            for (a, b) in w.iter().zip(want) {
                assert!((a - b).abs() < 1e-5, "{params:?}: {w:?}");
            }
            let before = w.clone();
            st.step(&mut w, &[2e3, -0.5e3, 1.0]);
            // The second step is bounded by the first step's length times
            // the bias-corrected ratio (< 2 here), not by the new gradient.
            for (a, b) in w.iter().zip(&before) {
                assert!((a - b).abs() < 2.0 * unit, "{params:?}: {w:?}");
            }
        }
        // A zero first gradient leaves the step as given.
        let mut st = AdamState::new(Adam::relative(0.1), 2, true);
        let mut w = vec![0.0, 0.0];
        st.step(&mut w, &[0.0, 0.0]);
        st.step(&mut w, &[1.0, -1.0]);
        assert!(w[0] < 0.0 && w[0] > -0.11, "{w:?}");
    }

    #[test]
    fn bad_parameters_are_named() {
        let cases = [
            (
                Optimizer::Adam(Adam {
                    step: 0.0,
                    ..Adam::default()
                }),
                "adam.step",
            ),
            (
                Optimizer::Adam(Adam {
                    beta1: 1.0,
                    ..Adam::default()
                }),
                "adam.beta1",
            ),
            (
                Optimizer::Adam(Adam {
                    beta2: f64::NAN,
                    ..Adam::default()
                }),
                "adam.beta2",
            ),
            (
                Optimizer::Adam(Adam {
                    epsilon: 0.0,
                    ..Adam::default()
                }),
                "adam.epsilon",
            ),
            (
                Optimizer::Lbfgs(Lbfgs {
                    memory: 0,
                    ..Lbfgs::default()
                }),
                "lbfgs.memory",
            ),
            (
                Optimizer::Lbfgs(Lbfgs {
                    armijo: 0.5,
                    ..Lbfgs::default()
                }),
                "lbfgs.armijo",
            ),
            (
                Optimizer::Lbfgs(Lbfgs {
                    max_line_search: 0,
                    ..Lbfgs::default()
                }),
                "lbfgs.max_line_search",
            ),
        ];
        for (o, name) in cases {
            match o.check() {
                Err(IrlError::InvalidConfig { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{o:?}: {other:?}"),
            }
        }
        assert!(Optimizer::Fixed.check().is_ok());
        assert!(Optimizer::Lbfgs(Lbfgs::default()).check().is_ok());
    }
}
