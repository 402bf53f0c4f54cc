//! Section 4.1's reproduction as a [`Domain`]: both presets (the paper's
//! exact finite-horizon planner and the authors' code's discounted
//! stationary settings), Figure 3's sweep over the number of D's initial
//! states, Figure 4's reward maps, the section's claims judged on paired
//! runs, and Figures 2-4 as data.

use std::collections::BTreeMap;

use irl_maxent::InitialWeights;
use irlf_experiment::claims::{
    evaluate, judge, ClaimError, ClaimResult, ClaimSpec, Direction, Learner, Metric, Opponent,
    Statistic,
};
use irlf_experiment::domain::{
    BadOption, Domain, DomainError, Figure, Instance, InstanceRequest, Preset as RunPreset,
    Progress, Reproduction, Request, UnknownOption,
};
use irlf_experiment::{
    claims_section, finals_table, run_scenario, settings_line, value_panels, Model, Protocol,
    Scenario, ScenarioResult, Stat, Summary, LEARNERS,
};
use mdp_core::Mdp;
use serde_json::json;
use soft_planner::PlanSpec;

use crate::{weights, Grid, HORIZON, SCENARIOS};

/// What can go wrong in the gridworld's reproduction.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// An option with a value this domain does not accept.
    #[error("grid: {0}")]
    Option(#[from] BadOption),
    /// An option this domain does not know.
    #[error("{0}")]
    UnknownOption(#[from] UnknownOption),
    /// A model error.
    #[error(transparent)]
    Mdp(#[from] mdp_core::MdpError),
    /// A scenario names a reward that does not exist.
    #[error(transparent)]
    Reward(#[from] crate::UnknownReward),
    /// A protocol error.
    #[error(transparent)]
    Learn(#[from] irl_maxent::IrlError),
    /// A claim could not be evaluated.
    #[error(transparent)]
    Claim(#[from] ClaimError),
    /// The summary could not be serialised.
    #[error("grid summary: {0}")]
    Json(#[from] serde_json::Error),
}

/// Numbers of D's initial states in Figure 3.
const FIG3_SIZES: [usize; 4] = [5, 50, 200, 2000];

/// The two presets: ours (the paper's equations, exact finite-horizon
/// policies) and the authors' code's settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Exact time-indexed undiscounted policies for experts and learners.
    Default,
    /// The authors' code's planner only: stationary policies from 15
    /// discounted sweeps, gamma 0.9 for the experts, 0.95 for the learners.
    /// Everything else is this project's protocol, not the authors' code:
    /// the paper's eq. (38) sign for `w^F`, 5 + 5 training starts, and the
    /// annealing schedule's first `lambda` of 5.0 (their code starts at 4.8).
    /// It isolates the planner's effect on the claims.
    Authors,
}

/// The protocol of a preset: 4 runs x 30 iterations (full: 20 x 60), 5 + 5
/// training and 100 test states, the authors' step and `lambda` settings.
pub fn protocol(request: &Request, preset: Preset, sampled: Option<usize>, beta: f64) -> Protocol {
    let full = request.preset == RunPreset::Full;
    let (plan, expert_plan) = match preset {
        Preset::Default => (
            PlanSpec::time_indexed(HORIZON),
            PlanSpec::time_indexed(HORIZON),
        ),
        Preset::Authors => (
            PlanSpec::stationary(HORIZON, 0.95, HORIZON),
            PlanSpec::stationary(HORIZON, 0.9, HORIZON),
        ),
    };
    Protocol {
        runs: request.runs.unwrap_or(if full { 20 } else { 4 }),
        iterations: request.iterations.unwrap_or(if full { 60 } else { 30 }),
        n_train_d: 5,
        n_train_f: 5,
        n_test: 100,
        seed: request.seed,
        // The authors' step; both presets use it (not tuned).
        learning_rate: Protocol::AUTHORS_LEARNING_RATE,
        initial_weights: InitialWeights::Zeros,
        lambda_fixed: Protocol::AUTHORS_LAMBDA_FIXED,
        lambda_annealed: Protocol::AUTHORS_LAMBDA_ANNEALED,
        plan,
        expert_plan,
        sampled_trajectories: sampled,
        expert_beta: beta,
    }
}

fn run_preset(
    request: &Request,
    folder: Option<String>,
    grid: &Grid,
    mdp: &Mdp,
    preset: Preset,
    (sampled, beta): (Option<usize>, f64),
    progress: &dyn Progress,
) -> Result<Reproduction, GridError> {
    let protocol = protocol(request, preset, sampled, beta);
    let mut results = BTreeMap::new();
    for (name, d, f) in SCENARIOS {
        let scenario = Scenario {
            name: name.to_string(),
            w_d: weights(d, grid.size)?,
            w_f: weights(f, grid.size)?,
        };
        progress.phase(&format!("grid {preset:?} {name}"), protocol.runs as u64);
        let r = run_scenario(Model::of(mdp), &scenario, &protocol, &|| progress.tick())?;
        progress.finish();
        results.insert(name.to_string(), r);
    }

    // Figure 3: the contrasting scenario with more initial states for D.
    let fig3_runs = protocol.runs.max(6);
    let mut fig3 = BTreeMap::new();
    let mut fig3_results = BTreeMap::new();
    let contrasting = Scenario {
        name: "contrasting".into(),
        w_d: weights("reach_avoid", grid.size)?,
        w_f: weights("collide", grid.size)?,
    };
    for n_d in FIG3_SIZES {
        let p = Protocol {
            n_train_d: n_d,
            runs: fig3_runs,
            ..protocol.clone()
        };
        progress.phase(
            &format!("grid {preset:?} fig3 |D starts| = {n_d}"),
            p.runs as u64,
        );
        let r = run_scenario(Model::of(mdp), &contrasting, &p, &|| progress.tick())?;
        progress.finish();
        let expert = r.reference["success_policy"].v_d_test;
        let gaps: BTreeMap<String, Stat> = LEARNERS
            .iter()
            .map(|l| {
                let g: Vec<f64> = r.learners[*l]
                    .per_run_final
                    .iter()
                    .map(|f| expert - f.v_d_test)
                    .collect();
                (l.to_string(), Stat::of(&g))
            })
            .collect();
        fig3.insert(n_d, gaps);
        fig3_results.insert(n_d, r);
    }

    // Figure 4: reward maps with the obstacle static at (2, 2).
    let c = &results["contrasting"];
    let mean_w = |ws: &[Vec<f64>]| -> Vec<f64> {
        let k = ws[0].len();
        (0..k)
            .map(|i| ws.iter().map(|w| w[i]).sum::<f64>() / ws.len() as f64)
            .collect()
    };
    let w_irl = mean_w(&c.learners["irl"].final_weights);
    let ann = &c.learners["irlf_annealed"];
    let w_irlf: Vec<f64> = mean_w(&ann.final_weights)
        .iter()
        .zip(mean_w(&ann.final_weights_failure))
        .map(|(a, b)| a + b)
        .collect();
    let map = |w: &[f64]| -> Vec<Vec<f64>> {
        (0..grid.size)
            .map(|y| {
                (0..grid.size)
                    .map(|x| {
                        let s = grid.encode(crate::State {
                            robot: (x, y),
                            obstacle: (2, 2),
                            motion: 0,
                        });
                        grid.active_features(s).iter().map(|&k| w[k as usize]).sum()
                    })
                    .collect()
            })
            .collect()
    };
    let maps = [
        ("w_D* (true success reward)", map(&c.config.w_d)),
        ("w_F* (true failure reward)", map(&c.config.w_f)),
        ("IRL: w_D", map(&w_irl)),
        ("IRLF annealed: w_D + w_F", map(&w_irlf)),
    ];
    let dip = |m: &Vec<Vec<f64>>| {
        // Mean reward at the obstacle and its 4 neighbours minus the mean elsewhere.
        let (mut near, mut nn, mut far, mut nf) = (0.0, 0, 0.0, 0);
        for (y, row) in m.iter().enumerate() {
            for (x, v) in row.iter().enumerate() {
                if x.abs_diff(2) + y.abs_diff(2) <= 1 {
                    near += v;
                    nn += 1;
                } else {
                    far += v;
                    nf += 1;
                }
            }
        }
        near / nn as f64 - far / nf as f64
    };
    let dips: Vec<f64> = maps.iter().map(|(_, m)| dip(m)).collect();
    // The same dip for each run's own final weights: IRL's minus annealed
    // IRLF's (positive when IRLF's reward is lower around the obstacle).
    let run_dips: Vec<f64> = c.learners["irl"]
        .final_weights
        .iter()
        .zip(&ann.final_weights)
        .zip(&ann.final_weights_failure)
        .map(|((wi, wd), wf)| {
            let sum: Vec<f64> = wd.iter().zip(wf).map(|(a, b)| a + b).collect();
            dip(&map(wi)) - dip(&map(&sum))
        })
        .collect();

    let mut extra = BTreeMap::new();
    extra.insert(
        "fig3".to_string(),
        json!({
            "scenario": "contrasting",
            "runs": fig3_runs,
            "n_train_f": protocol.n_train_f,
            "quantity": "w_D* . mu~D_test - V_D,test after the last iteration (success policy's test value minus the learner's)",
            "sizes": FIG3_SIZES,
            "gap": fig3.iter().map(|(n, g)| (n.to_string(), json!(g))).collect::<serde_json::Map<_, _>>(),
        }),
    );
    extra.insert(
        "fig4".to_string(),
        json!({
            "scenario": "contrasting",
            "obstacle": [2, 2],
            "weights": "mean over runs of the final weights",
            "maps": maps.iter().map(|(t, m)| json!({"title": t, "reward": m})).collect::<Vec<_>>(),
            "obstacle_dip": maps.iter().zip(&dips).map(|((t, _), d)| (t.to_string(), json!(d))).collect::<serde_json::Map<_, _>>(),
        }),
    );
    let mut notes = BTreeMap::new();
    notes.insert("preset".to_string(), format!("{preset:?}"));
    notes.insert(
        "mode".to_string(),
        if request.preset == RunPreset::Full {
            "full"
        } else {
            "quick"
        }
        .to_string(),
    );
    notes.insert(
        "planner".to_string(),
        match preset {
            Preset::Default => "exact finite-horizon time-indexed soft policies, h = 15, undiscounted, experts and learners".to_string(),
            Preset::Authors => "the authors' code's planner only: stationary soft policies from 15 discounted sweeps applied at every step; gamma 0.9 for the experts (and their expectations), 0.95 for the learners; eq. 38's sign, the start counts and the first lambda (5.0, theirs 4.8) are this project's".to_string(),
        },
    );
    let claims = claims(&results, &fig3_results, &run_dips, &dips)?;
    extra.insert("claims".to_string(), serde_json::to_value(&claims)?);
    let summary = Summary {
        domain: "grid".into(),
        model: [
            ("n_states", mdp.n_states()),
            ("n_actions", mdp.n_actions()),
            ("n_features", mdp.features().n_features()),
            ("nnz", mdp.transition().nnz()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.into()))
        .collect(),
        scenarios: results.clone(),
        notes,
        extra,
    };

    // Figures, as data.
    let labels = [
        ("irl", "IRL"),
        ("irlf", "IRLF"),
        ("irlf_annealed", "IRLF (annealed)"),
    ];
    let mut panels = Vec::new();
    for k in 0..2 {
        for (name, _, _) in SCENARIOS {
            panels.push(value_panels(name, &results[name]).swap_remove(k));
        }
    }
    let fig3_figure = Figure::ErrorBars {
        title: "contrasting: expert value minus learner's V_D,test".into(),
        x_label: "initial states for D".into(),
        y_label: "w_D* . mu~D_test - V_D,test".into(),
        categories: FIG3_SIZES.iter().map(|n| n.to_string()).collect(),
        series: labels
            .iter()
            .map(|(k, label)| {
                (
                    label.to_string(),
                    FIG3_SIZES
                        .iter()
                        .map(|n| (fig3[n][*k].mean, fig3[n][*k].sem))
                        .collect(),
                )
            })
            .collect(),
    };
    let figures = vec![
        (
            "fig2.png".to_string(),
            Figure::Curves {
                panels,
                rows: 2,
                cols: 3,
            },
        ),
        ("fig3.png".to_string(), fig3_figure),
        (
            "fig4.png".to_string(),
            Figure::Heatmaps {
                maps: maps
                    .iter()
                    .map(|(t, m)| (t.to_string(), m.clone()))
                    .collect(),
            },
        ),
    ];

    // Claims.
    let mut section = claims_section(
        &format!(
            "Gridworld (section 4.1, Figures 2-4), preset `{}`: {} runs x {} iterations (Figure 3: {} runs)",
            match preset {
                Preset::Default => "default",
                Preset::Authors => "authors",
            },
            protocol.runs,
            protocol.iterations,
            fig3_runs
        ),
        &claims,
    );
    section.push_str(&settings_line(&protocol));
    if preset == Preset::Authors {
        section.push_str("The `authors` preset takes only the planner from the authors' code (stationary policies, gamma 0.9 for the experts and 0.95 for the learners); the sign of eq. 38, the start counts and the first lambda (5.0; their code: 4.8) are this project's, so it isolates the planner's effect.\n");
    }
    section.push_str("IRLF's closed-form w^F (eq. 38) is a saddle-point step, so its curves oscillate; the total variation below measures it.\n");
    section.push_str(&finals_table(&results));
    section.push_str(&format!(
        "\nFiles: `summary.json`, `curves.csv`, `fig2.png`, `fig3.png`, `fig4.png` in `{}`.\n",
        match preset {
            Preset::Default => "grid/",
            Preset::Authors => "grid/authors/",
        }
    ));
    Ok(Reproduction {
        summary,
        report: section,
        figures,
        folder,
    })
}

/// The claims of section 4.1, each judged on the paired runs.
fn claims(
    results: &BTreeMap<String, ScenarioResult>,
    fig3: &BTreeMap<usize, ScenarioResult>,
    run_dips: &[f64],
    dips: &[f64],
) -> Result<Vec<ClaimResult>, ClaimError> {
    use Learner::{Irl, Irlf, IrlfAnnealed};
    let irl = Opponent::Learner(Irl);
    let mut out = Vec::new();
    let mut claim = |source: &str,
                     statement: &str,
                     scenario: &str,
                     metric: Metric,
                     statistic: Statistic,
                     a: Learner,
                     b: Opponent,
                     direction: Direction,
                     r: &ScenarioResult|
     -> Result<(), ClaimError> {
        let spec = ClaimSpec {
            source: source.into(),
            statement: statement.into(),
            scenario: scenario.into(),
            metric,
            statistic,
            a,
            b,
            direction,
        };
        out.push(evaluate(&spec, r)?);
        Ok(())
    };
    let early = Statistic::EarlyMean { iterations: 10 };
    let both = [(Irlf, "IRLF"), (IrlfAnnealed, "annealed IRLF")];
    let c = &results["contrasting"];
    for (l, name) in both {
        claim(
            "4.1, Fig. 2a",
            &format!("{name} learns better than IRL"),
            "contrasting",
            Metric::VD,
            Statistic::Final,
            l,
            irl,
            Direction::Greater,
            c,
        )?;
        claim(
            "4.1, Fig. 2a",
            &format!("{name} learns faster than IRL"),
            "contrasting",
            Metric::VD,
            early,
            l,
            irl,
            Direction::Greater,
            c,
        )?;
    }
    // "Similar": within a tenth of the distance between the two reference
    // policies on the same test value, the spread the metric can show here.
    let reference_gap = |r: &ScenarioResult| {
        r.reference_gap()
            .expect("the protocol records both reference policies")
    };
    for (l, name) in both {
        claim(
            "4.1, Fig. 2d",
            &format!("IRL and {name} behave similarly with respect to w^F*"),
            "contrasting",
            Metric::VF,
            Statistic::Final,
            l,
            irl,
            Direction::Similar {
                margin: 0.1 * reference_gap(c),
            },
            c,
        )?;
    }
    let o = &results["overlapping"];
    for (l, name) in both {
        claim(
            "4.1, Fig. 2b",
            &format!("{name} learns better than IRL"),
            "overlapping",
            Metric::VD,
            Statistic::Final,
            l,
            irl,
            Direction::Greater,
            o,
        )?;
        claim(
            "4.1, Fig. 2e",
            &format!("{name} accumulates more value than IRL in terms of V_F"),
            "overlapping",
            Metric::VF,
            Statistic::Final,
            l,
            irl,
            Direction::Greater,
            o,
        )?;
    }
    let m = &results["complementary"];
    let own = m.reference["success_policy"].v_f_test;
    for (l, name) in both {
        claim(
            "4.1, Fig. 2c",
            &format!("{name} performs better than IRL in terms of V_D"),
            "complementary",
            Metric::VD,
            Statistic::Final,
            l,
            irl,
            Direction::Greater,
            m,
        )?;
        claim(
            "4.1, Fig. 2f",
            &format!("{name} performs better (lower) than IRL in terms of V_F"),
            "complementary",
            Metric::VF,
            Statistic::Final,
            l,
            irl,
            Direction::Less,
            m,
        )?;
        claim(
            "4.1, Fig. 2f",
            &format!("{name} outperforms even the successful data in terms of V_F"),
            "complementary",
            Metric::VF,
            Statistic::Final,
            l,
            Opponent::Reference {
                name: "success policy",
                value: own,
            },
            Direction::Less,
            m,
        )?;
    }
    for (name, r) in results {
        claim(
            "4.1, Fig. 2",
            "IRLF is more stable with incremental updates than without",
            name,
            Metric::VD,
            Statistic::ExcessVariation,
            IrlfAnnealed,
            Opponent::Learner(Irlf),
            Direction::Less,
            r,
        )?;
    }
    for name in ["contrasting", "complementary"] {
        claim(
            "4.1, Fig. 2",
            "IRLF with incremental updates learns more slowly",
            name,
            Metric::VD,
            early,
            IrlfAnnealed,
            Opponent::Learner(Irlf),
            Direction::Less,
            &results[name],
        )?;
    }
    claim(
        "4.1, Fig. 2",
        "IRLF with incremental updates learns faster initially",
        "overlapping",
        Metric::VD,
        early,
        IrlfAnnealed,
        Opponent::Learner(Irlf),
        Direction::Greater,
        o,
    )?;
    claim(
        "4.1, Fig. 2",
        "... but plateaus slightly lower",
        "overlapping",
        Metric::VD,
        Statistic::Final,
        IrlfAnnealed,
        Opponent::Learner(Irlf),
        Direction::Less,
        o,
    )?;
    for (n_d, r) in fig3 {
        for (l, name) in both {
            claim(
                "4.1, Fig. 3",
                &format!("{name}'s gap to the expert is below IRL's ({n_d} D starts)"),
                "contrasting",
                Metric::VD,
                Statistic::Final,
                l,
                irl,
                Direction::Greater,
                r,
            )?;
        }
    }
    // dips: [w_D*, w_F*, IRL, IRLF annealed], of the mean weights.
    out.push(judge(
        "4.1, Fig. 4",
        "IRLF's reward is low at and around the obstacle where IRL's is flat",
        "contrasting",
        format!(
            "per run: IRL's dip minus annealed IRLF's (dip = mean reward at the obstacle and its 4 neighbours minus the mean elsewhere; of the mean weights: IRL {:.3}, IRLF {:.3}, w_D* {:.3})",
            dips[2], dips[3], dips[0]
        ),
        run_dips.to_vec(),
        None,
    ));
    Ok(out)
}

/// The gridworld domain of section 4.1 (Figures 2-4).
#[derive(Clone, Copy, Debug, Default)]
pub struct GridDomain;

impl Domain for GridDomain {
    fn name(&self) -> &'static str {
        "grid"
    }

    fn about(&self) -> &'static str {
        "section 4.1, Figures 2-4: the simulated navigation gridworld, 3,125 states, three scenarios"
    }

    fn options(&self) -> &'static [&'static str] {
        &["preset", "sampled", "beta"]
    }

    fn scenarios(&self) -> &'static [&'static str] {
        &crate::SCENARIO_NAMES
    }

    fn instance(
        &self,
        request: &InstanceRequest,
        _: &dyn Progress,
    ) -> Result<Instance, DomainError> {
        let name = request.checked_scenario(self)?;
        let (_, d, f) = SCENARIOS
            .iter()
            .find(|s| s.0 == name)
            .expect("every name of SCENARIO_NAMES is a scenario");
        let grid = Grid::default();
        let (transition, features) = grid.build()?.into_parts();
        Ok(Instance {
            scenario: name.to_string(),
            transition: transition.into(),
            features,
            w_d: weights(d, grid.size)?,
            w_f: weights(f, grid.size)?,
            demonstrations: None,
        })
    }

    fn reproduce(
        &self,
        request: &Request,
        progress: &dyn Progress,
    ) -> Result<Vec<Reproduction>, DomainError> {
        Ok(reproduce(request, progress)?)
    }
}

fn reproduce(request: &Request, progress: &dyn Progress) -> Result<Vec<Reproduction>, GridError> {
    request.check_options(&GridDomain)?;
    let experts = request.expert_options()?;
    let (sampled, beta) = (experts.sampled, experts.beta.unwrap_or(1.0));
    let presets: Vec<Preset> = match request.options.get("preset").map(String::as_str) {
        Some("default") => vec![Preset::Default],
        Some("authors") => vec![Preset::Authors],
        None | Some("both") => vec![Preset::Default, Preset::Authors],
        Some(other) => {
            return Err(BadOption {
                name: "preset".into(),
                value: other.into(),
                expected: "default, authors or both",
            }
            .into())
        }
    };
    let grid = Grid::default();
    let mdp = grid.build()?;
    presets
        .into_iter()
        .map(|preset| {
            // The default preset writes the domain's folder itself, the
            // authors' preset its `authors/` subfolder.
            let folder = (preset == Preset::Authors).then(|| "authors".to_string());
            run_preset(
                request,
                folder,
                &grid,
                &mdp,
                preset,
                (sampled, beta),
                progress,
            )
        })
        .collect()
}
