//! The protocol: scenarios, runs, learners and aggregation.

use feature_expect::value;
use irl_maxent::{Demonstrations, InitialWeights, IterationView, LearnConfig, MaxEntIrl, Result};
use irlf::{Failures, Irlf, IrlfConfig, Lambda};
use mdp_core::{Dataset, Dynamics, Features, Mdp, Par, StartDistribution, Trajectory, Transition};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use soft_planner::{PlanSpec, Policy, SoftPlanner};

/// The learners, in the order and with the keys of every output.
pub const LEARNERS: [&str; 3] = ["irl", "irlf", "irlf_annealed"];

/// Ground truth of one scenario.
#[derive(Clone, Debug, Serialize)]
pub struct Scenario {
    /// Key in the outputs.
    pub name: String,
    /// `w^D*`: the successful demonstrator's reward weights.
    pub w_d: Vec<f64>,
    /// `w^F*`: the failed demonstrator's reward weights.
    pub w_f: Vec<f64>,
}

/// Every setting of the protocol (recorded in the outputs).
#[derive(Clone, Debug, Serialize)]
pub struct Protocol {
    /// Independent runs.
    pub runs: usize,
    /// Learner iterations per run.
    pub iterations: usize,
    /// Training initial states for D per run.
    pub n_train_d: usize,
    /// Training initial states for F per run.
    pub n_train_f: usize,
    /// Test initial states, drawn once.
    pub n_test: usize,
    /// Master seed: test states from `seed`, run `r` from its own stream.
    pub seed: u64,
    /// Step size of the `w^D` update.
    pub learning_rate: f64,
    /// Initial `w^D`.
    pub initial_weights: InitialWeights,
    /// `lambda` of the fixed-lambda IRLF.
    pub lambda_fixed: f64,
    /// Schedule of the annealed IRLF.
    pub lambda_annealed: Lambda,
    /// Planner of the learners (their forward passes use its discount).
    pub plan: PlanSpec,
    /// Planner of the two experts (their demonstrations' feature
    /// expectations use its discount). Test values are always undiscounted.
    pub expert_plan: PlanSpec,
    /// `None`: exact expectations of the experts; `Some(n)`: `n` sampled
    /// trajectories per training initial state.
    pub sampled_trajectories: Option<usize>,
    /// Inverse temperature `beta` of the experts: they follow the maximum
    /// causal entropy policy of `beta * w*` (1: the soft policy of `w*`
    /// itself; larger: closer to the optimal policy of `w*`). Test values are
    /// always measured with `w*` itself.
    pub expert_beta: f64,
}

impl Protocol {
    /// The authors' step size on `w^D` for the simulated domains.
    pub const AUTHORS_LEARNING_RATE: f64 = 0.08;
    /// The authors' fixed `lambda` (`1 / 0.9`).
    pub const AUTHORS_LAMBDA_FIXED: f64 = 1.0 / 0.9;
    /// The authors' schedule: `lambda` from 5, times 0.96 per iteration,
    /// never below `1 / 0.7`.
    pub const AUTHORS_LAMBDA_ANNEALED: Lambda = Lambda::Annealed {
        initial: 5.0,
        decay: 0.96,
        min: 1.0 / 0.7,
    };
}

/// Mean and standard error of the mean over runs.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// `sd / sqrt(n)` (sample standard deviation; 0 for one run).
    pub sem: f64,
}

impl Stat {
    /// Mean and s.e.m. of `xs`.
    pub fn of(xs: &[f64]) -> Stat {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let sem = if xs.len() > 1 {
            (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt()
        } else {
            0.0
        };
        Stat { mean, sem }
    }
}

/// A curve over iterations: mean and s.e.m. at each.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Band {
    /// Means.
    pub mean: Vec<f64>,
    /// Standard errors.
    pub sem: Vec<f64>,
}

/// Final values of one run.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct RunFinal {
    /// `V_D,test` after the last iteration.
    pub v_d_test: f64,
    /// `V_F,test` after the last iteration.
    pub v_f_test: f64,
}

/// The finals, aggregated.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Finals {
    /// `V_D,test`.
    pub v_d_test: Stat,
    /// `V_F,test`.
    pub v_f_test: Stat,
}

/// One learner's results over all runs.
#[derive(Clone, Debug, Serialize)]
pub struct LearnerResult {
    /// `V_D,test` per iteration.
    pub v_d_test: Band,
    /// `V_F,test` per iteration.
    pub v_f_test: Band,
    /// After the last iteration.
    #[serde(rename = "final")]
    pub finals: Finals,
    /// Per run, after the last iteration.
    pub per_run_final: Vec<RunFinal>,
    /// Total variation `sum_i |V_D(i+1) - V_D(i)|` of each run's curve, aggregated.
    pub total_variation_v_d: Stat,
    /// Each run's final `w^D`.
    pub final_weights: Vec<Vec<f64>>,
    /// Each run's final `w^F` (IRLF only).
    pub final_weights_failure: Vec<Vec<f64>>,
    /// Raw curves: `[run][iteration] = (V_D,test, V_F,test)`.
    #[serde(skip)]
    pub curves: Vec<Vec<(f64, f64)>>,
    /// Each run's behavioural statistics of the final policy (when the
    /// domain measures them, see [`Hooks::behaviour`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub behaviour: Vec<Behaviour>,
    /// Each run's stop reason ([`irl_maxent::StopReason::name`]): the
    /// protocol's iterations spent (`max_iterations`), or, when the fit was
    /// shown unable to succeed on the way, `unbounded` or `diverged` (the
    /// run still goes on to the protocol's last iteration).
    pub stops: Vec<String>,
}

impl LearnerResult {
    /// How many runs stopped for each reason other than the iteration
    /// budget, as `(reason, runs)`.
    pub fn failed_stops(&self) -> Vec<(String, usize)> {
        let mut counts = std::collections::BTreeMap::<&str, usize>::new();
        for s in self.stops.iter().filter(|s| s.as_str() != "max_iterations") {
            *counts.entry(s.as_str()).or_default() += 1;
        }
        counts
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect()
    }
}

/// Behavioural statistics of a policy, by name (for example
/// `reach_rate`).
pub type Behaviour = std::collections::BTreeMap<String, f64>;

/// Whose initial states a draw is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StartRole {
    /// The test states, drawn once.
    Test,
    /// A run's training states of D.
    TrainD,
    /// A run's training states of F.
    TrainF,
}

/// Draws `n` initial states for a role from a stream.
pub type StartSampler<'a> = dyn Fn(StartRole, usize, &mut ChaCha8Rng) -> Vec<u32> + Sync + 'a;

/// Measures a policy's behaviour (given a seed for any rollouts).
pub type BehaviourProbe<'a> = dyn Fn(&Policy, u64) -> Behaviour + Sync + 'a;

/// What a domain may add to the protocol.
#[derive(Clone, Copy, Default)]
pub struct Hooks<'a> {
    /// How initial states are drawn (default: uniform over states).
    pub starts: Option<&'a StartSampler<'a>>,
    /// Behaviour of the two reference policies and of each learner's final
    /// policy in every run (default: none).
    pub behaviour: Option<&'a BehaviourProbe<'a>>,
}

impl std::fmt::Debug for Hooks<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hooks")
            .field("starts", &self.starts.is_some())
            .field("behaviour", &self.behaviour.is_some())
            .finish()
    }
}

/// Test values of the two soft-optimal reference policies.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Reference {
    /// `w^D* . mu|test` of the policy.
    pub v_d_test: f64,
    /// `w^F* . mu|test` of the policy.
    pub v_f_test: f64,
}

/// One run's training initial states.
#[derive(Clone, Debug, Serialize)]
pub struct RunConfig {
    /// D's initial states.
    pub train_states_d: Vec<u32>,
    /// F's initial states.
    pub train_states_f: Vec<u32>,
}

/// The configuration recorded with a scenario's results.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioConfig {
    /// Horizon.
    pub horizon: usize,
    /// Test initial states.
    pub test_states: Vec<u32>,
    /// Per-run training states.
    pub runs: Vec<RunConfig>,
    /// Every setting.
    pub protocol: Protocol,
    /// Ground truth.
    pub w_d: Vec<f64>,
    /// Ground truth.
    pub w_f: Vec<f64>,
}

/// Results of one scenario.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioResult {
    /// Settings and every drawn state.
    pub config: ScenarioConfig,
    /// `success_policy` and `failure_policy`.
    pub reference: std::collections::BTreeMap<String, Reference>,
    /// `irl`, `irlf`, `irlf_annealed`.
    pub learners: std::collections::BTreeMap<String, LearnerResult>,
    /// Behaviour of `success_policy` and `failure_policy` (when measured).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub reference_behaviour: std::collections::BTreeMap<String, Behaviour>,
}

impl ScenarioResult {
    /// `|V_F,test(success policy) - V_F,test(failure policy)|`: how far
    /// apart the two reference policies are on the failure value, the
    /// spread a similarity claim's margin is measured against; `None` if
    /// either reference is missing.
    pub fn reference_gap(&self) -> Option<f64> {
        let v_f = |name: &str| self.reference.get(name).map(|r| r.v_f_test);
        Some((v_f("success_policy")? - v_f("failure_policy")?).abs())
    }
}

fn draw_uniform(rng: &mut ChaCha8Rng, n: usize, n_states: usize) -> Vec<u32> {
    (0..n)
        .map(|_| rng.random_range(0..n_states) as u32)
        .collect()
}

/// What the protocol runs on: any transition model behind [`Dynamics`]
/// (CSR, factored, or one of the caller's) with its reward features.
#[derive(Debug)]
pub struct Model<'a, D: Dynamics + ?Sized> {
    /// The transition model; the protocol plans, pushes and samples through
    /// [`Dynamics`] only.
    pub dynamics: &'a D,
    /// The reward features `phi`.
    pub features: &'a Features,
}

impl<D: Dynamics + ?Sized> Clone for Model<'_, D> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<D: Dynamics + ?Sized> Copy for Model<'_, D> {}

impl<'a, D: Dynamics + ?Sized> Model<'a, D> {
    /// A model of `dynamics` and `features`.
    ///
    /// # Errors
    /// [`mdp_core::MdpError::FeatureRows`] if the features do not fit.
    pub fn new(dynamics: &'a D, features: &'a Features) -> Result<Self> {
        features.check_model(dynamics.n_states(), dynamics.n_actions())?;
        Ok(Model { dynamics, features })
    }
}

impl<'a> Model<'a, Transition> {
    /// The CSR model and features of `mdp` (validated together already).
    pub fn of(mdp: &'a Mdp) -> Self {
        Model {
            dynamics: mdp.transition(),
            features: mdp.features(),
        }
    }
}

fn expectations<D: Dynamics + ?Sized>(
    model: Model<'_, D>,
    pi: &Policy,
    start: &StartDistribution,
    discount: f64,
) -> Result<Vec<f64>> {
    Ok(feature_expect::of_policy(
        model.dynamics,
        model.features,
        pi,
        start,
        discount,
        Par::Rayon,
    )?)
}

/// Samples `per_start` trajectories of `policy`'s horizon from each state in
/// `starts`.
///
/// # Errors
/// A dataset that does not fit the model (not expected).
pub fn sample_dataset<D: Dynamics + ?Sized>(
    dynamics: &D,
    policy: &Policy,
    starts: &[u32],
    per_start: usize,
    rng: &mut ChaCha8Rng,
) -> Result<Dataset> {
    let t = dynamics;
    let a_n = t.n_actions();
    let mut trajs = Vec::with_capacity(starts.len() * per_start);
    for &s0 in starts {
        for _ in 0..per_start {
            let mut s = s0 as usize;
            let (mut ss, mut aa) = (Vec::new(), Vec::new());
            for step in 0..policy.horizon() {
                let a = soft_planner::draw(&policy.at(step)[s * a_n..(s + 1) * a_n], rng);
                ss.push(s as u32);
                aa.push(a as u32);
                s = t.sample_next(s, a, rng);
            }
            trajs.push(Trajectory::new(ss, aa));
        }
    }
    Ok(Dataset::new(trajs, t.n_states(), a_n)?)
}

/// Largest learner policy (`h S A` values, in bytes) for which the runs of a
/// scenario go in parallel; above it they go one after another, each plan
/// and forward pass using the threads itself.
pub const PARALLEL_RUNS_MAX_POLICY_BYTES: usize = 256 << 20;

/// Runs the protocol on one scenario with uniformly drawn initial states.
/// `on_run` is called after each run (for a progress bar).
///
/// # Errors
/// Any learner error (invalid protocol settings, weights of the wrong length).
pub fn run_scenario<D: Dynamics + ?Sized>(
    model: Model<'_, D>,
    scenario: &Scenario,
    protocol: &Protocol,
    on_run: &(dyn Fn() + Sync),
) -> Result<ScenarioResult> {
    run_scenario_with(model, scenario, protocol, Hooks::default(), on_run)
}

/// Seed of the behaviour rollouts of learner `li` (in [`LEARNERS`] order)
/// in run `r`; the references use `r = 0` and `li = 3` (success policy), `4`
/// (failure policy).
pub fn behaviour_seed(seed: u64, r: usize, li: usize) -> u64 {
    seed ^ 0xB5AD_4ECE_DA1C_E2A9u64.wrapping_mul((r * 8 + li + 1) as u64)
}

/// Runs the protocol on one scenario with the domain's [`Hooks`].
///
/// The experts' policies give every run's demonstrations first and are
/// then freed; the learners' runs go side by side when a policy takes at
/// most [`PARALLEL_RUNS_MAX_POLICY_BYTES`], one after another otherwise
/// (each plan and forward pass is parallel by itself). Either way each run
/// computes the same bits.
///
/// # Errors
/// Any learner error; [`mdp_core::MdpError::StateOutOfRange`] for a start
/// sampler that draws a state outside the model.
pub fn run_scenario_with<D: Dynamics + ?Sized>(
    model: Model<'_, D>,
    scenario: &Scenario,
    protocol: &Protocol,
    hooks: Hooks<'_>,
    on_run: &(dyn Fn() + Sync),
) -> Result<ScenarioResult> {
    let s_n = model.dynamics.n_states();
    let draw_states = |role: StartRole, rng: &mut ChaCha8Rng, n: usize| -> Result<Vec<u32>> {
        let states = match hooks.starts {
            Some(f) => f(role, n, rng),
            None => draw_uniform(rng, n, s_n),
        };
        if let Some(&s) = states.iter().find(|&&s| s as usize >= s_n) {
            return Err(mdp_core::MdpError::StateOutOfRange {
                context: format!("initial state drawn for {role:?}"),
                state: u64::from(s),
                n_states: s_n,
            }
            .into());
        }
        Ok(states)
    };
    let phi = model.features;
    phi.check_weights("w_d", &scenario.w_d)?;
    phi.check_weights("w_f", &scenario.w_f)?;
    let plan = protocol.plan;
    let gamma = plan.discount;
    let expert_gamma = protocol.expert_plan.discount;
    let beta = protocol.expert_beta;
    if !(beta.is_finite() && beta > 0.0) {
        return Err(irl_maxent::IrlError::InvalidConfig {
            name: "expert_beta",
            value: beta.to_string(),
            expected: "a finite inverse temperature > 0",
        });
    }
    let sharpened = |w: &[f64]| -> Vec<f64> { w.iter().map(|x| beta * x).collect() };
    let planner = SoftPlanner::new(protocol.expert_plan, Par::Rayon);
    let pi_d = planner.plan(model.dynamics, &phi.reward(&sharpened(&scenario.w_d)))?;
    let pi_f = planner.plan(model.dynamics, &phi.reward(&sharpened(&scenario.w_f)))?;

    let mut rng = ChaCha8Rng::seed_from_u64(protocol.seed);
    let test_states = draw_states(StartRole::Test, &mut rng, protocol.n_test)?;
    let test = StartDistribution::from_states(&test_states, s_n)?;
    let mut reference = std::collections::BTreeMap::new();
    let mut reference_behaviour = std::collections::BTreeMap::new();
    for (i, (name, pi)) in [("success_policy", &pi_d), ("failure_policy", &pi_f)]
        .into_iter()
        .enumerate()
    {
        if let Some(probe) = hooks.behaviour {
            reference_behaviour.insert(
                name.to_string(),
                probe(pi, behaviour_seed(protocol.seed, 0, LEARNERS.len() + i)),
            );
        }
        let mu = expectations(model, pi, &test, 1.0)?;
        reference.insert(
            name.to_string(),
            Reference {
                v_d_test: value(&scenario.w_d, &mu),
                v_f_test: value(&scenario.w_f, &mu),
            },
        );
    }

    type RunOut = (
        RunConfig,
        Vec<(
            Vec<(f64, f64)>,
            Vec<f64>,
            Option<Vec<f64>>,
            Option<Behaviour>,
            &'static str,
        )>,
    );
    // Each run's training starts and demonstrations first, so that the
    // experts' policies (h S A values each) are freed before any learner
    // plans.
    let prepared: Vec<Result<(RunConfig, Demonstrations, Demonstrations)>> = (0..protocol.runs)
        .into_par_iter()
        .map(|r| {
            let mut rng = ChaCha8Rng::seed_from_u64(
                protocol
                    .seed
                    .wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(r as u64 + 1)),
            );
            let train_d = draw_states(StartRole::TrainD, &mut rng, protocol.n_train_d)?;
            let train_f = draw_states(StartRole::TrainF, &mut rng, protocol.n_train_f)?;
            let demos =
                |pi: &Policy, states: &[u32], rng: &mut ChaCha8Rng| -> Result<Demonstrations> {
                    match protocol.sampled_trajectories {
                        None => {
                            let start = StartDistribution::from_states(states, s_n)?;
                            Demonstrations::from_expectations(
                                expectations(model, pi, &start, expert_gamma)?,
                                start,
                                phi,
                            )
                        }
                        Some(n) => {
                            let data = sample_dataset(model.dynamics, pi, states, n, rng)?;
                            Demonstrations::from_dataset(data, phi, model.dynamics, expert_gamma)
                        }
                    }
                };
            let d = demos(&pi_d, &train_d, &mut rng)?;
            let f = demos(&pi_f, &train_f, &mut rng)?;
            Ok((
                RunConfig {
                    train_states_d: train_d,
                    train_states_f: train_f,
                },
                d,
                f,
            ))
        })
        .collect();
    let prepared: Vec<(RunConfig, Demonstrations, Demonstrations)> =
        prepared.into_iter().collect::<Result<_>>()?;
    drop((pi_d, pi_f));
    let learn_run = |(r, (config, d, f)): (usize, (RunConfig, Demonstrations, Demonstrations))|
     -> Result<RunOut> {
            let learn = LearnConfig {
                learning_rate: protocol.learning_rate,
                optimizer: irl_maxent::Optimizer::Fixed,
                dual_tolerance: 0.0,
                max_planner_calls: None,
                max_iterations: protocol.iterations,
                tolerance: 0.0,
                initial_weights: protocol.initial_weights.clone(),
                plan,
                par: Par::Rayon,
                forward_chunks: feature_expect::DEFAULT_CHUNKS,
                l2: 0.0,
                // The paper's protocol: a fixed number of steps, the policy
                // read after the last; a fit found unbounded or diverged
                // still says so in its stop reason.
                returned: irl_maxent::Returned::Last,
                on_failure: irl_maxent::OnFailure::Continue,
            };
            let mut out = Vec::with_capacity(3);
            for (li, learner) in LEARNERS.into_iter().enumerate() {
                let mut curve: Vec<(f64, f64)> =
                    Vec::with_capacity(protocol.iterations.min(1 << 16));
                let mut eval_err = None;
                let mut behaviour = None;
                let mut observer = |v: &IterationView<'_>| {
                    if v.record.iteration + 1 == protocol.iterations {
                        if let Some(probe) = hooks.behaviour {
                            behaviour = Some(probe(v.policy, behaviour_seed(protocol.seed, r, li)));
                        }
                    }
                    let mu_test = if gamma == 1.0 {
                        v.extra_mu[0].clone()
                    } else {
                        match expectations(model, v.policy, &test, 1.0) {
                            Ok(mu) => mu,
                            Err(e) => {
                                eval_err.get_or_insert(e);
                                return;
                            }
                        }
                    };
                    curve.push((
                        value(&scenario.w_d, &mu_test),
                        value(&scenario.w_f, &mu_test),
                    ));
                };
                let extra = std::slice::from_ref(&test);
                let fit = match learner {
                    "irl" => MaxEntIrl::new(learn.clone()).fit_with(
                        model.dynamics,
                        phi,
                        &d,
                        extra,
                        &mut observer,
                    )?,
                    _ => {
                        let lambda = if learner == "irlf" {
                            Lambda::Fixed(protocol.lambda_fixed)
                        } else {
                            protocol.lambda_annealed
                        };
                        let config = IrlfConfig {
                            learn: learn.clone(),
                            lambda,
                        };
                        Irlf::new(config).fit_with(
                            model.dynamics,
                            phi,
                            &d,
                            Some(Failures::new(phi, &f)),
                            extra,
                            &mut observer,
                        )?
                    }
                };
                if let Some(e) = eval_err {
                    return Err(e);
                }
                out.push((
                    curve,
                    fit.weights,
                    fit.weights_failure,
                    behaviour,
                    fit.stop.name(),
                ));
            }
            on_run();
            Ok((config, out))
    };
    // Runs side by side only while a learner's policy is small: on a large
    // model each plan already uses every thread, and runs in parallel would
    // only multiply the policies alive at once (1.75 GB each for the
    // 810,000-state navigation model at h = 30).
    let policy_bytes = plan
        .horizon
        .saturating_mul(s_n)
        .saturating_mul(model.dynamics.n_actions())
        .saturating_mul(std::mem::size_of::<f64>());
    let runs: Vec<Result<RunOut>> = if policy_bytes <= PARALLEL_RUNS_MAX_POLICY_BYTES {
        prepared
            .into_par_iter()
            .enumerate()
            .map(learn_run)
            .collect()
    } else {
        prepared.into_iter().enumerate().map(learn_run).collect()
    };
    let runs: Vec<RunOut> = runs.into_iter().collect::<Result<_>>()?;

    let mut learners = std::collections::BTreeMap::new();
    for (li, name) in LEARNERS.iter().enumerate() {
        let curves: Vec<Vec<(f64, f64)>> = runs.iter().map(|(_, o)| o[li].0.clone()).collect();
        let n_it = curves.iter().map(|c| c.len()).min().unwrap_or(0);
        let band = |pick: fn(&(f64, f64)) -> f64| {
            let stats: Vec<Stat> = (0..n_it)
                .map(|i| Stat::of(&curves.iter().map(|c| pick(&c[i])).collect::<Vec<_>>()))
                .collect();
            Band {
                mean: stats.iter().map(|s| s.mean).collect(),
                sem: stats.iter().map(|s| s.sem).collect(),
            }
        };
        let per_run_final: Vec<RunFinal> = curves
            .iter()
            .map(|c| {
                let last = c.last().copied().unwrap_or((f64::NAN, f64::NAN));
                RunFinal {
                    v_d_test: last.0,
                    v_f_test: last.1,
                }
            })
            .collect();
        let tv: Vec<f64> = curves
            .iter()
            .map(|c| c.windows(2).map(|w| (w[1].0 - w[0].0).abs()).sum())
            .collect();
        learners.insert(
            name.to_string(),
            LearnerResult {
                v_d_test: band(|x| x.0),
                v_f_test: band(|x| x.1),
                finals: Finals {
                    v_d_test: Stat::of(
                        &per_run_final.iter().map(|f| f.v_d_test).collect::<Vec<_>>(),
                    ),
                    v_f_test: Stat::of(
                        &per_run_final.iter().map(|f| f.v_f_test).collect::<Vec<_>>(),
                    ),
                },
                per_run_final,
                total_variation_v_d: Stat::of(&tv),
                final_weights: runs.iter().map(|(_, o)| o[li].1.clone()).collect(),
                final_weights_failure: runs.iter().filter_map(|(_, o)| o[li].2.clone()).collect(),
                behaviour: runs.iter().filter_map(|(_, o)| o[li].3.clone()).collect(),
                stops: runs.iter().map(|(_, o)| o[li].4.to_string()).collect(),
                curves,
            },
        );
    }
    Ok(ScenarioResult {
        config: ScenarioConfig {
            horizon: plan.horizon,
            test_states,
            runs: runs.into_iter().map(|(c, _)| c).collect(),
            protocol: protocol.clone(),
            w_d: scenario.w_d.clone(),
            w_f: scenario.w_f.clone(),
        },
        reference,
        learners,
        reference_behaviour,
    })
}
