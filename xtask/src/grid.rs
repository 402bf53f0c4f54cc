//! Section 4.1: the simulated navigation gridworld, Figures 2, 3 and 4.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use domains_grid::{weights, Grid, HORIZON, SCENARIOS};
use experiment::claims::{
    evaluate, judge, ClaimResult, ClaimSpec, Direction, Learner, Metric, Opponent, Statistic,
};
use experiment::{
    run_scenario, write_outputs, Model, Protocol, Scenario, ScenarioResult, Stat, Summary, LEARNERS,
};
use irl_maxent::InitialWeights;
use mdp_core::Mdp;
use serde_json::json;
use soft_planner::PlanSpec;

use crate::figures::{curves_png, errorbars_png, heatmaps_png, Heatmap, Series};
use crate::reproduce::{model_info, progress, value_panel, Options};
use experiment::{claims_section, finals_table, settings_line};

/// Numbers of D's initial states in Figure 3.
const FIG3_SIZES: [usize; 4] = [5, 50, 200, 2000];

/// The two presets: ours (the paper's equations, exact finite-horizon
/// policies) and the authors' code's settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Exact time-indexed undiscounted policies for experts and learners.
    Default,
    /// Stationary policies from 15 discounted sweeps; gamma 0.9 for the
    /// experts, 0.95 for the learners.
    Authors,
}

fn protocol(opts: &Options, preset: Preset) -> Protocol {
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
        runs: opts.runs.unwrap_or(if opts.full { 20 } else { 4 }),
        iterations: opts.iterations.unwrap_or(if opts.full { 60 } else { 30 }),
        n_train_d: 5,
        n_train_f: 5,
        n_test: 100,
        seed: opts.seed,
        // The authors' step; both presets use it (not tuned).
        learning_rate: Protocol::AUTHORS_LEARNING_RATE,
        initial_weights: InitialWeights::Zeros,
        lambda_fixed: Protocol::AUTHORS_LAMBDA_FIXED,
        lambda_annealed: Protocol::AUTHORS_LAMBDA_ANNEALED,
        plan,
        expert_plan,
        sampled_trajectories: opts.sampled,
        expert_beta: opts.beta,
    }
}

pub fn run(opts: &Options, dir: &Path) -> Result<String> {
    let presets: Vec<Preset> = match opts.preset.as_deref() {
        None | Some("both") => vec![Preset::Default, Preset::Authors],
        Some("default") => vec![Preset::Default],
        Some("authors") => vec![Preset::Authors],
        Some(p) => anyhow::bail!("--preset {p}: expected default, authors or both"),
    };
    let grid = Grid::default();
    let mdp = grid.build()?;
    let mut out = String::new();
    for preset in presets {
        let d = if preset == Preset::Default && opts.preset.as_deref() != Some("authors") {
            dir.to_path_buf()
        } else {
            dir.join("authors")
        };
        out.push_str(&run_preset(opts, &d, &grid, &mdp, preset)?);
        out.push('\n');
    }
    Ok(out)
}

fn run_preset(
    opts: &Options,
    dir: &Path,
    grid: &Grid,
    mdp: &Mdp,
    preset: Preset,
) -> Result<String> {
    let protocol = protocol(opts, preset);
    let mut results = BTreeMap::new();
    for (name, d, f) in SCENARIOS {
        let scenario = Scenario {
            name: name.to_string(),
            w_d: weights(d, grid.size)?,
            w_f: weights(f, grid.size)?,
        };
        let bar = progress(protocol.runs as u64, &format!("grid {preset:?} {name}"));
        let r = run_scenario(Model::of(mdp), &scenario, &protocol, &|| bar.inc(1))
            .with_context(|| format!("grid scenario {name}"))?;
        bar.finish_and_clear();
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
        let bar = progress(
            p.runs as u64,
            &format!("grid {preset:?} fig3 |D starts| = {n_d}"),
        );
        let r = run_scenario(Model::of(mdp), &contrasting, &p, &|| bar.inc(1))?;
        bar.finish_and_clear();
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
                        let s = grid.encode(domains_grid::State {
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

    std::fs::create_dir_all(dir)?;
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
        if opts.full { "full" } else { "quick" }.to_string(),
    );
    notes.insert(
        "planner".to_string(),
        match preset {
            Preset::Default => "exact finite-horizon time-indexed soft policies, h = 15, undiscounted, experts and learners".to_string(),
            Preset::Authors => "stationary soft policies from 15 discounted sweeps applied at every step; gamma 0.9 for the experts (and their expectations), 0.95 for the learners".to_string(),
        },
    );
    let claims = claims(&results, &fig3_results, &run_dips, &dips)?;
    extra.insert("claims".to_string(), serde_json::to_value(&claims)?);
    let summary = Summary {
        domain: "grid".into(),
        model: model_info(mdp),
        scenarios: results.clone(),
        notes,
        extra,
    };
    write_outputs(dir, &summary)?;

    // Figures.
    let labels = [
        ("irl", "IRL"),
        ("irlf", "IRLF"),
        ("irlf_annealed", "IRLF (annealed)"),
    ];
    let mut panels = Vec::new();
    for failure in [false, true] {
        for (name, _, _) in SCENARIOS {
            panels.push(value_panel(name, &results[name], failure));
        }
    }
    curves_png(&dir.join("fig2.png"), &panels, 2, 3)?;
    let x_labels: Vec<String> = FIG3_SIZES.iter().map(|n| n.to_string()).collect();
    let series: Vec<Series<'_>> = labels
        .iter()
        .map(|(k, label)| Series {
            label,
            points: FIG3_SIZES
                .iter()
                .map(|n| (fig3[n][*k].mean, fig3[n][*k].sem))
                .collect(),
        })
        .collect();
    errorbars_png(
        &dir.join("fig3.png"),
        "contrasting: expert value minus learner's V_D,test",
        "initial states for D",
        "w_D* . mu~D_test - V_D,test",
        &x_labels,
        &series,
    )?;
    let heat: Vec<Heatmap<'_>> = maps
        .iter()
        .map(|(t, m)| Heatmap {
            title: t,
            values: m.clone(),
        })
        .collect();
    heatmaps_png(&dir.join("fig4.png"), &heat)?;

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
    section.push_str("IRLF's closed-form w^F (eq. 38) is a saddle-point step, so its curves oscillate; the total variation below measures it.\n");
    section.push_str(&finals_table(&results));
    section.push_str(&format!(
        "\nFiles: `summary.json`, `curves.csv`, `fig2.png`, `fig3.png`, `fig4.png` in `{}`.\n",
        match preset {
            Preset::Default => "grid/",
            Preset::Authors => "grid/authors/",
        }
    ));
    mdp_core::write_atomic(&dir.join("REPORT.md"), section.as_bytes())?;
    Ok(section)
}

/// The claims of section 4.1, each judged on the paired runs.
fn claims(
    results: &BTreeMap<String, ScenarioResult>,
    fig3: &BTreeMap<usize, ScenarioResult>,
    run_dips: &[f64],
    dips: &[f64],
) -> Result<Vec<ClaimResult>> {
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
     -> Result<()> {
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
        (r.reference["success_policy"].v_f_test - r.reference["failure_policy"].v_f_test).abs()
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn finite_numbers(v: &serde_json::Value, path: &str) {
        match v {
            serde_json::Value::Number(n) => {
                assert!(n.as_f64().is_some_and(f64::is_finite), "{path}")
            }
            serde_json::Value::Array(a) => a
                .iter()
                .enumerate()
                .for_each(|(i, x)| finite_numbers(x, &format!("{path}[{i}]"))),
            serde_json::Value::Object(o) => o
                .iter()
                .for_each(|(k, x)| finite_numbers(x, &format!("{path}.{k}"))),
            // serde_json writes NaN and infinities as null: only the one
            // optional setting may be null.
            serde_json::Value::Null => assert!(
                path.ends_with("sampled_trajectories"),
                "null (non-finite?) at {path}"
            ),
            _ => {}
        }
    }

    /// The text with every number printed to three or more decimals
    /// rounded to two, so that a snapshot reviews the format, not the last
    /// digits of a measurement.
    pub(crate) fn round_numbers(text: &str) -> String {
        let mut out = String::with_capacity(text.len());
        let chars: Vec<char> = text.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let start = i;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            if i > start && i + 1 < chars.len() && chars[i] == '.' && chars[i + 1].is_ascii_digit()
            {
                let mut j = i + 1;
                while j < chars.len() && chars[j].is_ascii_digit() {
                    j += 1;
                }
                let token: String = chars[start..j].iter().collect();
                if j - i > 3 {
                    let x: f64 = token.parse().expect("digits.digits");
                    out.push_str(&format!("{x:.2}"));
                } else {
                    out.push_str(&token);
                }
                i = j;
            } else if i > start {
                out.extend(&chars[start..i]);
            } else {
                out.push(chars[i]);
                i += 1;
            }
        }
        out
    }

    /// The key structure of a JSON document: objects with their keys,
    /// arrays as their length and the shape of their first element, scalars
    /// as their type.
    pub(crate) fn json_shape(v: &serde_json::Value, indent: usize, out: &mut String) {
        use serde_json::Value;
        let pad = "  ".repeat(indent);
        match v {
            Value::Object(o) => {
                for (k, x) in o {
                    match x {
                        Value::Object(_) => {
                            out.push_str(&format!("{pad}{k}:\n"));
                            json_shape(x, indent + 1, out);
                        }
                        _ => {
                            out.push_str(&format!("{pad}{k}: "));
                            json_shape(x, indent + 1, out);
                        }
                    }
                }
            }
            Value::Array(a) => {
                out.push_str(&format!("[{} x ", a.len()));
                match a.first() {
                    Some(Value::Object(_)) => {
                        out.push_str("object]\n");
                        json_shape(&a[0], indent + 1, out);
                    }
                    Some(first) => {
                        let mut inner = String::new();
                        json_shape(first, indent + 1, &mut inner);
                        out.push_str(inner.trim_end());
                        out.push_str("]\n");
                    }
                    None => out.push_str("nothing]\n"),
                }
            }
            Value::Number(_) => out.push_str("number\n"),
            Value::String(_) => out.push_str("string\n"),
            Value::Bool(_) => out.push_str("bool\n"),
            Value::Null => out.push_str("null\n"),
        }
    }

    #[test]
    fn quick_driver_writes_the_stable_keys_and_files() {
        let dir = std::env::temp_dir().join(format!("grid-driver-{}", std::process::id()));
        let opts = Options {
            full: false,
            runs: Some(2),
            iterations: Some(4),
            seed: 3,
            out: Some(dir.clone()),
            raw: Default::default(),
            sampled: None,
            preset: Some("default".into()),
            beta: 1.0,
        };
        let report = run(&opts, &dir).unwrap();
        assert!(report.contains("| 4.1, Fig. 3 |"));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(v["model"]["n_states"], 3125);
        assert_eq!(v["model"]["n_actions"], 5);
        assert_eq!(v["model"]["n_features"], 20);
        assert_eq!(v["model"]["nnz"], 15625);
        for (name, _, _) in SCENARIOS {
            let s = &v["scenarios"][name];
            assert_eq!(s["config"]["horizon"], 15);
            assert_eq!(s["config"]["test_states"].as_array().unwrap().len(), 100);
            let runs = s["config"]["runs"].as_array().unwrap();
            assert_eq!(runs.len(), 2);
            assert!(runs
                .iter()
                .all(|r| r["train_states_d"].as_array().unwrap().len() == 5
                    && r["train_states_f"].as_array().unwrap().len() == 5));
            for p in ["success_policy", "failure_policy"] {
                for m in ["v_d_test", "v_f_test"] {
                    assert!(s["reference"][p][m].is_number());
                }
            }
            for l in LEARNERS {
                for m in ["v_d_test", "v_f_test"] {
                    for k in ["mean", "sem"] {
                        assert_eq!(
                            s["learners"][l][m][k].as_array().unwrap().len(),
                            4,
                            "{name}.{l}.{m}.{k}"
                        );
                        assert!(s["learners"][l]["final"][m][k].is_number());
                    }
                }
            }
        }
        // The formats, as reviewed snapshots.
        insta::assert_snapshot!("grid_report", round_numbers(&report));
        let mut shape = String::new();
        json_shape(&v, 0, &mut shape);
        insta::assert_snapshot!("grid_summary_shape", shape);
        assert_eq!(v["fig3"]["gap"].as_object().unwrap().len(), 4);
        assert_eq!(v["fig4"]["maps"].as_array().unwrap().len(), 4);
        finite_numbers(&v, "summary");
        let csv = std::fs::read_to_string(dir.join("curves.csv")).unwrap();
        assert_eq!(csv.lines().count(), 1 + 3 * 3 * 2 * 4);
        for f in ["fig2.png", "fig3.png", "fig4.png", "REPORT.md"] {
            assert!(std::fs::metadata(dir.join(f)).unwrap().len() > 0, "{f}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
