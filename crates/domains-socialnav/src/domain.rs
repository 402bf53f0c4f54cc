//! The protocol of section 4.3 as a [`Domain`]: the run of the
//! protocol from settings to report (the settings, the figures and the
//! report's text are modules of their own).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use irl_maxent::InitialWeights;
use irlf_experiment::claims::judge;
use irlf_experiment::domain::{
    Domain, DomainError, Figure, Instance, InstanceRequest, Progress, Reproduction, Request,
};
use irlf_experiment::{
    behaviour_seed, claims_section, finals_table, run_scenario_with, settings_line, Behaviour,
    Hooks, Model, Protocol, Scenario, StartRole, Summary, LEARNERS,
};
use mdp_core::Par;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use soft_planner::{Policy, SoftPlanner};

use crate::behaviour::{behaviour_in, draw_start_states, CellStats, Validation};
use crate::claims::claims;
use crate::figures::{fig6, fig7_panel, fig7_starts, fig8_panels, sample_paths};
use crate::generate::Run;
use crate::grid::Grid;
use crate::ground_truth::{choose_step, ground_truth};
use crate::reach::Reachable;
use crate::report::{behaviour_table, data_stats, ground_truth_line, step_line};
use crate::settings::{build, Settings};
use crate::Error;

/// The domain of section 4.3 (see the crate docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct SocialNav;

impl SocialNav {
    fn protocol(s: &Settings, learning_rate: f64) -> Protocol {
        Protocol {
            runs: s.runs,
            iterations: s.iterations,
            n_train_d: s.n_train_d,
            n_train_f: s.n_train_f,
            n_test: s.n_test,
            seed: s.seed,
            learning_rate,
            initial_weights: InitialWeights::Zeros,
            lambda_fixed: Protocol::AUTHORS_LAMBDA_FIXED,
            lambda_annealed: Protocol::AUTHORS_LAMBDA_ANNEALED,
            plan: s.plan(),
            expert_plan: s.plan(),
            sampled_trajectories: Some(1),
            expert_beta: 1.0,
        }
    }

    /// Runs the whole protocol with `settings`, caching the ground truth
    /// under `dir/cache`.
    ///
    /// # Errors
    /// Any step's error.
    pub fn run(
        &self,
        settings: &Settings,
        dir: &Path,
        progress: &dyn Progress,
    ) -> Result<Reproduction, Error> {
        let t0 = Instant::now();
        let mut phases: Vec<(&str, f64)> = Vec::new();
        let mut lap = {
            let mut last = Instant::now();
            move |name: &'static str, phases: &mut Vec<(&'static str, f64)>| {
                phases.push((name, last.elapsed().as_secs_f64()));
                last = Instant::now();
            }
        };
        progress.phase("generate D and F, count the model, build the features", 1);
        let built = build(settings)?;
        progress.tick();
        progress.finish();
        lap("build", &mut phases);
        let zero = built.zero_probability_steps()?;
        if zero != [0, 0] {
            return Err(Error::UnsupportedSteps {
                d: zero[0],
                f: zero[1],
            });
        }
        let cache = dir.join("cache");
        let (learning_rate, step, step_cached) = match settings.learning_rate {
            Some(lr) => (lr, None, false),
            None => {
                let (c, cached) = choose_step(&built, Some(&cache), progress)?;
                (c.step, Some(c), cached)
            }
        };
        lap("step", &mut phases);
        let (gt, cached) = ground_truth(&built, Some(&cache), progress)?;
        lap("ground_truth", &mut phases);

        let grid = settings.grid;
        // Validation, Figure 7 and the runs plan on the states the starts
        // and the data can reach (`crate::reach`); states go in and out in
        // the grid's numbering.
        let reach = Reachable::new(
            &grid,
            &built.transition,
            &built.features,
            &[&built.dataset(&built.d)?, &built.dataset(&built.f)?],
        )?;
        let restriction = reach.restriction();
        let to_grid = |s: usize| restriction.to_full(s);
        let to_reach = |states: &[u32], what: &str| restriction.map_states(states, what);
        // Every start the sampler can draw is kept (`start_person_states`);
        // a state that were not would be out of range and reported by the
        // protocol.
        let sampler = move |_: StartRole, n: usize, rng: &mut ChaCha8Rng| -> Vec<u32> {
            draw_start_states(&grid, n, rng)
                .into_iter()
                .map(|s| {
                    restriction
                        .to_restricted(s as usize)
                        .map_or(u32::MAX, |r| r as u32)
                })
                .collect()
        };
        let dynamics = reach.transition();
        let per_start = settings.rollouts_per_start;
        let protocol = SocialNav::protocol(settings, learning_rate);
        // The protocol draws the test starts first from this stream.
        let test_grid = draw_start_states(
            &grid,
            protocol.n_test,
            &mut ChaCha8Rng::seed_from_u64(protocol.seed),
        );
        let test = to_reach(&test_grid, "test start")?;

        // Validation before learning, and Figure 7 with its claim: each
        // ground-truth policy planned once, rolled out from its data's
        // starts and from the test starts (with the seeds of the reference
        // behaviour the runs measure, so the claim's differences are those
        // rates').
        progress.phase("validation of the ground truth, figure 7", 2);
        let planner = SoftPlanner::new(protocol.expert_plan, Par::Rayon);
        let firsts = |runs: &[Run]| -> Result<Vec<u32>, Error> {
            let full: Vec<u32> = runs
                .iter()
                .map(|r| grid.state(&r.worlds[0]) as u32)
                .collect();
            Ok(to_reach(&full, "first state of a run")?)
        };
        let mut fig7 = Vec::new();
        let mut per_test_start = Vec::new();
        let mut policy_stats = Vec::new();
        let fig7_starts = to_reach(&fig7_starts(&grid, &test_grid), "Figure 7 start")?;
        for (i, (name, w, runs)) in [("w_D*", &gt.w_d, &built.d), ("w_F*", &gt.w_f, &built.f)]
            .into_iter()
            .enumerate()
        {
            let pi = planner.plan(dynamics, &reach.features().reward(w))?;
            policy_stats.push(
                behaviour_in(
                    &grid,
                    dynamics,
                    &to_grid,
                    &pi,
                    &firsts(runs)?,
                    per_start,
                    protocol.seed ^ 0x5641_4c49_4441_5445 ^ i as u64,
                )
                .cell_stats(),
            );
            per_test_start.push(behaviour_in(
                &grid,
                dynamics,
                &to_grid,
                &pi,
                &test,
                per_start,
                behaviour_seed(protocol.seed, 0, LEARNERS.len() + i),
            ));
            let paths = sample_paths(
                &grid,
                dynamics,
                &to_grid,
                &pi,
                &fig7_starts,
                protocol.seed ^ 7,
            )?;
            fig7.push(fig7_panel(name, paths));
            progress.tick();
        }
        progress.finish();
        let validation = Validation::new(
            CellStats::of_runs(&grid, &built.d),
            policy_stats[0].clone(),
            CellStats::of_runs(&grid, &built.f),
            policy_stats[1].clone(),
        );
        lap("validation_and_figure_7", &mut phases);

        let probe = |pi: &Policy, seed: u64| -> Behaviour {
            behaviour_in(&grid, dynamics, &to_grid, pi, &test, per_start, seed).summary()
        };
        let hooks = Hooks {
            starts: Some(&sampler),
            behaviour: Some(&probe),
        };
        let scenario = Scenario {
            name: "socialnav".to_string(),
            w_d: gt.w_d.clone(),
            w_f: gt.w_f.clone(),
        };
        progress.phase("runs (IRL, IRLF, annealed IRLF)", protocol.runs as u64);
        let mut result = run_scenario_with(
            Model::new(dynamics, reach.features())?,
            &scenario,
            &protocol,
            hooks,
            &|| progress.tick(),
        )?;
        let back = |states: &mut Vec<u32>| {
            for s in states.iter_mut() {
                *s = to_grid(*s as usize) as u32;
            }
        };
        back(&mut result.config.test_states);
        for run in &mut result.config.runs {
            back(&mut run.train_states_d);
            back(&mut run.train_states_f);
        }
        progress.finish();
        lap("runs", &mut phases);

        let mut claims = claims(&result)?;
        let diffs: Vec<f64> = per_test_start[0]
            .reach_without_contact
            .iter()
            .zip(&per_test_start[1].reach_without_contact)
            .map(|(a, b)| a - b)
            .collect();
        claims.push(judge(
            "4.3, Fig. 7",
            "w^D*'s policy reaches the target without contact more often than w^F*'s",
            "socialnav",
            "rate of reaching the target region R_T without contact, paired over test starts"
                .to_string(),
            diffs,
            None,
        ));

        let elapsed = t0.elapsed().as_secs_f64();
        let t = &built.transition;
        let [n_r, n_p] = t.factor_states();
        let model: BTreeMap<String, serde_json::Value> = [
            ("n_states", serde_json::json!(t.n_states())),
            ("n_actions", serde_json::json!(t.n_actions())),
            ("n_features", serde_json::json!(built.features.n_features())),
            ("factor_states", serde_json::json!([n_r, n_p])),
            ("factor_nnz", serde_json::json!(t.factor_nnz())),
            ("nnz_equivalent", serde_json::json!(t.nnz_equivalent())),
            ("bytes", serde_json::json!(t.memory_bytes())),
            (
                "csr_equivalent_bytes",
                serde_json::json!(t.csr_equivalent_bytes()),
            ),
            (
                "feature_bytes",
                serde_json::json!(built.features.memory_bytes()),
            ),
            ("grid_cells_per_side", serde_json::json!(grid.n)),
            (
                "reachable",
                serde_json::json!({
                    "n_states": reach.transition().n_states(),
                    "person_states": restriction.kept_passive().len(),
                }),
            ),
            (
                "zero_probability_steps",
                serde_json::json!({"d": zero[0], "f": zero[1]}),
            ),
            (
                "target_region_cells",
                serde_json::json!(grid.target_region().len()),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let mut notes = BTreeMap::new();
        notes.insert(
            "mode".to_string(),
            if grid == Grid::FULL { "full" } else { "quick" }.to_string(),
        );
        notes.insert(
            "stand_in".to_string(),
            "synthetic: 810,000 states at full size where the paper had 837,808 from private recordings".to_string(),
        );
        notes.insert(
            "behaviour".to_string(),
            format!(
                "{} seeded rollouts per test start in the MDP",
                settings.rollouts_per_start
            ),
        );
        let mut extra = BTreeMap::new();
        extra.insert("claims".to_string(), serde_json::to_value(&claims)?);
        extra.insert("elapsed_s".to_string(), serde_json::json!(elapsed));
        // The process's maximum resident set at the end of the run (null
        // where the platform does not report it).
        extra.insert(
            "peak_rss_bytes".to_string(),
            serde_json::json!(irlf_experiment::peak_rss_bytes()),
        );
        extra.insert(
            "phases_s".to_string(),
            serde_json::json!(phases
                .iter()
                .map(|(k, v)| (k.to_string(), *v))
                .collect::<BTreeMap<_, _>>()),
        );
        // The runs phase per learner iteration (plan, one forward pass of
        // the training, failure and test starts, the values), to set beside
        // the bench's iteration.
        let learner_iterations = protocol.runs * LEARNERS.len() * protocol.iterations;
        let runs_s = phases
            .iter()
            .find(|(k, _)| *k == "runs")
            .map_or(f64::NAN, |(_, v)| *v);
        extra.insert(
            "learner_iteration_s".to_string(),
            serde_json::json!(runs_s / learner_iterations.max(1) as f64),
        );
        extra.insert(
            "data".to_string(),
            serde_json::json!({
                "d": data_stats(&built.d, &validation.d),
                "f": data_stats(&built.f, &validation.f),
            }),
        );
        extra.insert(
            "transition_counts".to_string(),
            serde_json::to_value(&built.counts)?,
        );
        extra.insert(
            "ground_truth".to_string(),
            serde_json::json!({
                "optimizer": gt.fit_d.optimizer,
                "tolerance": gt.tolerance,
                "l2": settings.ground_truth_l2,
                "converged": gt.converged(),
                "planner_calls": {"d": gt.fit_d.planner_calls, "f": gt.fit_f.planner_calls},
                "final_mismatch_d": gt.mismatch_d(),
                "final_mismatch_f": gt.mismatch_f(),
                "worst_feature_d": gt.fit_d.worst_feature,
                "worst_feature_f": gt.fit_f.worst_feature,
                "fit_d": gt.fit_d,
                "fit_f": gt.fit_f,
                "from_cache": cached,
                "key": gt.key,
            }),
        );
        extra.insert("validation".to_string(), serde_json::to_value(&validation)?);
        extra.insert(
            "step".to_string(),
            serde_json::json!({
                "learning_rate": learning_rate,
                "from": if step.is_some() { "data" } else { "settings" },
                "choice": step,
                "from_cache": step_cached,
            }),
        );
        let recorded = Settings {
            learning_rate: Some(learning_rate),
            ..settings.clone()
        };
        extra.insert("settings".to_string(), serde_json::to_value(&recorded)?);
        let summary = Summary {
            domain: "socialnav".to_string(),
            model,
            scenarios: [("socialnav".to_string(), result.clone())]
                .into_iter()
                .collect(),
            notes,
            extra,
        };

        let mut report = claims_section(
            &format!(
                "Social navigation (section 4.3, Figures 6-8): synthetic stand-in, {} states ({} x {} cells), {} runs x {} iterations",
                t.n_states(), grid.n, grid.n, protocol.runs, protocol.iterations
            ),
            &claims,
        );
        report.push_str(&format!(
            "\nWith {} runs the smallest one-sided p-value of a paired sign-flip test is 1/{}; `--runs N` makes more.\n",
            protocol.runs,
            1u64 << protocol.runs.min(63)
        ));
        report.push_str(&format!(
            "\nThe model is a synthetic stand-in (the paper's recordings are private): {} states = {} robot cells x {} person states, {} actions, {} features; factored transition with {} + {} non-zeros ({} as CSR), counted from D; every demonstrated step of D and F has non-zero probability in it. The target region R_T is {} cell(s).\n",
            t.n_states(), n_r, n_p, t.n_actions(), built.features.n_features(),
            t.factor_nnz()[0], t.factor_nnz()[1], t.nnz_equivalent(),
            grid.target_region().len(),
        ));
        report.push_str(&format!(
            "The ground truth, the validation and the learners plan on the {} states ({} of the {} person states) that the starts and the data can reach: the same values and policies at those states as on the full model, at {:.0} % of its size.\n",
            reach.transition().n_states(),
            restriction.kept_passive().len(),
            n_p,
            100.0 * reach.transition().n_states() as f64 / t.n_states() as f64,
        ));
        report.push_str(&ground_truth_line(&gt, cached));
        report.push_str(&step_line(learning_rate, step.as_ref()));
        report.push_str(&validation.markdown());
        report.push('\n');
        report.push_str(&settings_line(&protocol));
        report.push_str(&behaviour_table(&result));
        report.push_str(&finals_table(&summary.scenarios));
        report.push_str(&format!(
            "\nTime: {:.0} s in all ({}).\n\nFiles: `summary.json`, `curves.csv`, `fig6.png` (generated runs), `fig7.png` (trajectories of the ground-truth policies), `fig8.png` (value curves) in this domain's folder.\n",
            elapsed,
            phases
                .iter()
                .map(|(k, v)| format!("{k} {v:.0} s, {:.0} %", 100.0 * v / elapsed))
                .collect::<Vec<_>>()
                .join("; ")
        ));
        let figures = vec![
            ("fig6.png".to_string(), fig6(&built)),
            (
                "fig7.png".to_string(),
                Figure::Paths {
                    panels: fig7,
                    cols: 1,
                    legend: (1..=4).map(|i| format!("start {i}")).collect(),
                },
            ),
            (
                "fig8.png".to_string(),
                Figure::Curves {
                    panels: fig8_panels(&result),
                    rows: 1,
                    cols: 2,
                },
            ),
        ];
        Ok(Reproduction {
            summary,
            report,
            figures,
            folder: None,
        })
    }
}

impl Domain for SocialNav {
    fn name(&self) -> &'static str {
        "socialnav"
    }

    fn about(&self) -> &'static str {
        "section 4.3, Figures 6-8: synthetic social navigation, 810,000 states (quick: 104,976), factored"
    }

    fn scenarios(&self) -> &'static [&'static str] {
        &["socialnav"]
    }

    fn instance_is_generated(&self) -> bool {
        true
    }

    /// The generated runs, the counted factored model and the ground truth
    /// learned on them (read from `request.cache` when a run with the same
    /// configuration left it there); D and F come with it.
    fn instance(
        &self,
        request: &InstanceRequest,
        progress: &dyn Progress,
    ) -> Result<Instance, DomainError> {
        let name = request.checked_scenario(self)?;
        let built = build(&Settings::preset(request.preset, request.seed))?;
        let (gt, _) = ground_truth(&built, request.cache.as_deref(), progress)?;
        let d = built.dataset(&built.d)?;
        let f = built.dataset(&built.f)?;
        Ok(Instance {
            scenario: name.to_string(),
            transition: built.transition.into(),
            features: built.features,
            w_d: gt.w_d,
            w_f: gt.w_f,
            demonstrations: Some((d, f)),
        })
    }

    fn reproduce(
        &self,
        request: &Request,
        progress: &dyn Progress,
    ) -> Result<Vec<Reproduction>, DomainError> {
        request.check_options(self)?;
        let mut s = Settings::preset(request.preset, request.seed);
        if let Some(r) = request.runs {
            s.runs = r;
        }
        if let Some(i) = request.iterations {
            s.iterations = i;
        }
        Ok(vec![self.run(&s, &request.dir, progress)?])
    }
}
