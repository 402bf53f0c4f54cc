//! # soft-planner
//!
//! Soft value iteration, the planner of maximum causal entropy IRL (eq. 18
//! of Shiarlis, Messias & Whiteson, AAMAS 2016; Ziebart 2010):
//!
//! ```text
//! Q_t(s, a) = R(s, a) + gamma * sum_s' P(s' | s, a) V_{t+1}(s')
//! V_t(s)    = log sum_a exp Q_t(s, a)
//! pi_t(a|s) = exp(Q_t(s, a) - V_t(s))
//! ```
//!
//! Second in the stack (`mdp-core` ← **`soft-planner`** ← `feature-expect` ←
//! `irl-maxent` ← `irlf`). Two modes, both first class ([`PlanMode`]):
//! - [`PlanMode::TimeIndexed`]: the exact solution for horizon `h`, one
//!   policy per step, `V_{h+1} = 0`;
//! - [`PlanMode::Stationary`]: discounted soft value iteration from `V = 0`
//!   for a fixed number of sweeps or to a sup-norm tolerance ([`Sweeps`]),
//!   one policy used at every step.
//!
//! The planner reaches the model only through [`mdp_core::Dynamics`]: once
//! per sweep [`Dynamics::prepare_backup`] (a no-op for CSR models; the
//! passive-factor product for a factored one), then
//! [`Dynamics::expected_next_prepared`] over blocks of 64 states (worked
//! through in sub-blocks of 8); each computes its `Q` rows in the output
//! policy buffer itself and turns them into probabilities in place (a
//! max-subtracted log-sum-exp per state), so the per-step loop allocates
//! nothing. The block kernel is compiled for several instruction sets and
//! picked at run time ([`Isa`]). Each state's result depends on no other
//! state's, so results are bit-identical for any thread count. The AVX2 and
//! AVX-512 variants fuse the exponential's multiply-adds
//! ([`exp_nonpositive_fused`]) and agree bit for bit; the baseline's
//! exponential ([`exp_nonpositive`]) is unfused, so its plans match theirs
//! to rounding.
//!
//! A planned (or given) [`Policy`] can also be sampled in a model:
//! [`Policy::sample`] draws seeded [`Episodes`], one random stream per
//! episode, so the same seed gives the same episodes on any thread count.
//!
//! Main types: [`SoftPlanner`], [`PlanSpec`], [`Policy`], [`Episodes`], [`Isa`].
//!
//! ## Features and examples
//!
//! One feature, `serde` (off by default): serde derives on [`PlanSpec`]
//! and [`Policy`] (and on `mdp-core`'s types). [`Policy::prob`] panics on
//! an index outside the policy, naming it; [`Policy::try_prob`],
//! [`Policy::try_at`], [`Policy::try_actions`] and
//! [`Policy::try_values_at`] return `None` instead.
//!
//! `examples/plan.rs` plans on a small grid and reads the policy
//! (`cargo run -p soft-planner --example plan`).
//!
//! ## Example
//! ```
//! use mdp_core::{Reward, TransitionBuilder, Par};
//! use soft_planner::{PlanSpec, SoftPlanner};
//!
//! // One state, two actions (a self-loop each), rewards 0 and ln 3.
//! let mut b = TransitionBuilder::new(1, 2);
//! b.add(0, 0, 0, 1.0)?.add(0, 1, 0, 1.0)?;
//! let t = b.build()?;
//! let r = Reward::per_state_action(vec![0.0, 3f64.ln()]);
//! let pi = SoftPlanner::new(PlanSpec::time_indexed(2), Par::Seq).plan(&t, &r)?;
//! // Q_2 = r, V_2 = ln 4; Q_1 = r + ln 4, V_1 = ln 16; pi = (1/4, 3/4) at both steps.
//! assert!((pi.start_values()[0] - 16f64.ln()).abs() < 1e-12);
//! assert!((pi.prob(0, 0, 1) - 0.75).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod backup;
mod elementary;
mod error;
mod policy;
mod sample;
mod spec;

pub use backup::{softmax_in_place, Isa};
pub use elementary::{exp_nonpositive, exp_nonpositive_fused, ln_normal};
pub use error::{PlannerError, Result};
pub use policy::Policy;
pub use sample::{draw, draw_index, Episodes};
pub use spec::{PlanMode, PlanSpec, Sweeps};

use mdp_core::{checked_len, try_resize_buffer, Dynamics, Par, Reward};

/// Soft value iteration for a [`PlanSpec`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoftPlanner {
    spec: PlanSpec,
    par: Par,
    isa: Isa,
}

impl SoftPlanner {
    /// A planner for `spec`, using threads as `par` says and the widest
    /// instruction set the CPU supports ([`Isa::detect`]).
    pub fn new(spec: PlanSpec, par: Par) -> Self {
        SoftPlanner {
            spec,
            par,
            isa: Isa::detect(),
        }
    }

    /// The same planner with the backup kernel compiled for `isa` (or the
    /// next narrower variant the CPU supports). Every variant gives the same
    /// bits; this exists to measure and to test that.
    pub fn with_isa(mut self, isa: Isa) -> Self {
        self.isa = isa.or_supported();
        self
    }

    /// The instruction set the backup kernel runs with.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// The request this planner serves.
    pub fn spec(&self) -> &PlanSpec {
        &self.spec
    }

    /// Plans into a new [`Policy`].
    ///
    /// ```
    /// use mdp_core::{Par, Reward, TransitionBuilder};
    /// use soft_planner::{PlanSpec, SoftPlanner};
    ///
    /// // One state, two self-loops with rewards 0 and 1, one step: the policy
    /// // is the softmax of the rewards and V_1 their log-sum-exp.
    /// let mut b = TransitionBuilder::new(1, 2);
    /// b.add(0, 0, 0, 1.0)?.add(0, 1, 0, 1.0)?;
    /// let r = Reward::per_state_action(vec![0.0, 1.0]);
    /// let pi = SoftPlanner::new(PlanSpec::time_indexed(1), Par::Seq).plan(&b.build()?, &r)?;
    /// let e = std::f64::consts::E;
    /// assert!((pi.prob(0, 0, 1) - e / (1.0 + e)).abs() < 1e-15);
    /// assert!((pi.start_values()[0] - (1.0 + e).ln()).abs() < 1e-15);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// As [`SoftPlanner::plan_into`].
    pub fn plan<D: Dynamics + ?Sized>(&self, dynamics: &D, reward: &Reward) -> Result<Policy> {
        let mut p = Policy::empty();
        self.plan_into(dynamics, reward, &mut p)?;
        Ok(p)
    }

    /// Plans into `out`, reusing its buffers when the sizes allow (the only
    /// allocations happen when `out` is too small).
    ///
    /// # Errors
    /// [`PlannerError`] for an invalid spec; [`mdp_core::MdpError::Length`] or
    /// [`mdp_core::MdpError::NotFinite`] for a reward that does not fit the model;
    /// [`PlannerError::ValueOverflow`] for a finite reward too large to plan
    /// with (a soft value beyond `f64`); [`mdp_core::MdpError::TooLarge`] for
    /// a horizon whose policy cannot be allocated (`h x S x A` values).
    pub fn plan_into<D: Dynamics + ?Sized>(
        &self,
        dynamics: &D,
        reward: &Reward,
        out: &mut Policy,
    ) -> Result<()> {
        self.spec.check()?;
        let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
        reward.check_model(s_n, a_n)?;
        let h = self.spec.horizon;
        let gamma = self.spec.discount;
        let sa = checked_len("the policy", &[s_n, a_n])?;
        out.n_states = s_n;
        out.n_actions = a_n;
        out.horizon = h;
        match self.spec.mode {
            PlanMode::TimeIndexed => {
                out.stationary = false;
                let probs = checked_len("the time-indexed policy", &[h, s_n, a_n])?;
                let values = checked_len("the soft values", &[h, s_n])?;
                try_resize_buffer(&mut out.probs, probs, "the time-indexed policy")?;
                try_resize_buffer(&mut out.values, values, "the soft values")?;
                // Backward from t = h (index h - 1), where V_{h+1} = 0.
                for t in (0..h).rev() {
                    let (now, later) = out.values.split_at_mut((t + 1) * s_n);
                    let work = &mut out.sweep_work;
                    let v_next =
                        (t + 1 < h).then(|| dynamics.prepare_backup(&later[..s_n], work, self.par));
                    let v_out = &mut now[t * s_n..];
                    let pi = &mut out.probs[t * sa..(t + 1) * sa];
                    let args = backup::BlockArgs {
                        dynamics,
                        reward,
                        gamma,
                        v_next,
                    };
                    backup::soft_backup(&args, v_out, pi, self.par, self.isa);
                    check_finite(&v_out[..s_n], t)?;
                }
                out.sweeps = h;
                out.residual = 0.0;
            }
            PlanMode::Stationary(sweeps) => {
                out.stationary = true;
                try_resize_buffer(&mut out.probs, sa, "the stationary policy")?;
                try_resize_buffer(&mut out.values, s_n, "the soft values")?;
                try_resize_buffer(&mut out.scratch, s_n, "the soft values")?;
                let (max, tol) = match sweeps {
                    Sweeps::Fixed(n) => (n, None),
                    Sweeps::Tolerance { tol, max_sweeps } => (max_sweeps, Some(tol)),
                };
                out.values.fill(0.0);
                let mut residual = f64::INFINITY;
                let mut done = 0;
                for k in 0..max {
                    let work = &mut out.sweep_work;
                    let v_next =
                        (k > 0).then(|| dynamics.prepare_backup(&out.values[..], work, self.par));
                    let args = backup::BlockArgs {
                        dynamics,
                        reward,
                        gamma,
                        v_next,
                    };
                    backup::soft_backup(
                        &args,
                        &mut out.scratch,
                        &mut out.probs,
                        self.par,
                        self.isa,
                    );
                    check_finite(&out.scratch, k)?;
                    residual = sup_diff(&out.scratch, &out.values);
                    std::mem::swap(&mut out.values, &mut out.scratch);
                    done = k + 1;
                    if tol.is_some_and(|tol| residual < tol) {
                        break;
                    }
                }
                out.sweeps = done;
                out.residual = residual;
            }
        }
        Ok(())
    }
}

/// [`PlannerError::ValueOverflow`] for the first value of `v` that is not
/// finite (a reward whose sum over the horizon overflows `f64`).
fn check_finite(v: &[f64], step: usize) -> Result<()> {
    // One pass, negligible beside the step's exponentials.
    if v.iter().all(|x| x.is_finite()) {
        return Ok(());
    }
    let state = v.iter().position(|x| !x.is_finite()).unwrap_or(0);
    Err(PlannerError::ValueOverflow {
        step,
        state,
        value: v[state],
    })
}

fn sup_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
