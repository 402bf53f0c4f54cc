//! Claims of the paper as data, judged by paired statistics.
//!
//! A [`ClaimSpec`] names where the paper makes a claim, what it says, and the
//! test: a per-run [`Statistic`] of one [`Metric`] curve, learner `a` against
//! learner `b` (or a reference value), in a stated [`Direction`]. Runs share
//! their seeds, starts and demonstrations across learners, so run `i` of `a`
//! is paired with run `i` of `b`; [`evaluate`] forms the paired differences,
//! signed so that the claim predicts them positive, and applies the
//! sign-flip test of [`crate::stats`].

use serde::{Deserialize, Serialize};

use crate::protocol::ScenarioResult;
use crate::stats::{curve, sign_flip, Verdict};

/// A learner of the protocol. Its serde name is the key used in
/// `summary.json` and `curves.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Learner {
    /// MCE IRL on the successful demonstrations only.
    Irl,
    /// IRLF with a fixed `lambda`.
    Irlf,
    /// IRLF with `lambda` annealed.
    IrlfAnnealed,
}

impl Learner {
    /// Every learner, in report order.
    pub const ALL: [Learner; 3] = [Learner::Irl, Learner::Irlf, Learner::IrlfAnnealed];

    /// The key in results (`"irl"`, `"irlf"`, `"irlf_annealed"`).
    pub fn key(self) -> &'static str {
        match self {
            Learner::Irl => "irl",
            Learner::Irlf => "irlf",
            Learner::IrlfAnnealed => "irlf_annealed",
        }
    }

    /// The name in reports.
    pub fn label(self) -> &'static str {
        match self {
            Learner::Irl => "IRL",
            Learner::Irlf => "IRLF",
            Learner::IrlfAnnealed => "IRLF annealed",
        }
    }
}

/// A test value recorded at every iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Metric {
    /// `V_D,test = w^D* . mu_pi|test`.
    #[serde(rename = "v_d_test")]
    VD,
    /// `V_F,test = w^F* . mu_pi|test`.
    #[serde(rename = "v_f_test")]
    VF,
}

impl Metric {
    /// The name in reports.
    pub fn label(self) -> &'static str {
        match self {
            Metric::VD => "V_D,test",
            Metric::VF => "V_F,test",
        }
    }
}

/// A per-run statistic of one curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// The value after the last iteration.
    Final,
    /// The mean over the first `iterations` iterations ("faster").
    EarlyMean {
        /// Iterations averaged.
        iterations: usize,
    },
    /// Total variation minus absolute net change ("stable" when small).
    ExcessVariation,
}

impl Statistic {
    /// The statistic of one run's curve.
    pub fn of(self, curve: &[f64]) -> f64 {
        match self {
            Statistic::Final => curve::last(curve),
            Statistic::EarlyMean { iterations } => curve::early_mean(curve, iterations),
            Statistic::ExcessVariation => curve::excess_variation(curve),
        }
    }

    /// The name in reports.
    pub fn label(self) -> String {
        match self {
            Statistic::Final => "final".to_string(),
            Statistic::EarlyMean { iterations } => format!("mean of the first {iterations}"),
            Statistic::ExcessVariation => "excess variation".to_string(),
        }
    }
}

/// What `a`'s statistic is compared with.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Opponent {
    /// Another learner, run by run.
    Learner(Learner),
    /// A value that is the same for every run (a reference policy's test
    /// value: the test starts are drawn once).
    Reference {
        /// What the value is.
        name: &'static str,
        /// The value.
        value: f64,
    },
}

/// The direction a claim predicts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// `a`'s statistic is larger.
    Greater,
    /// `a`'s statistic is smaller.
    Less,
    /// The two are within `margin` of each other.
    Similar {
        /// Largest difference still called similar.
        margin: f64,
    },
}

/// One claim of the paper and how it is tested.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClaimSpec {
    /// Where the paper makes it (section, figure).
    pub source: String,
    /// The claim, in the paper's words where possible.
    pub statement: String,
    /// The scenario it is about.
    pub scenario: String,
    /// The curve.
    pub metric: Metric,
    /// The per-run statistic of the curve.
    pub statistic: Statistic,
    /// The learner the claim is about.
    pub a: Learner,
    /// What it is compared with.
    pub b: Opponent,
    /// The predicted direction.
    pub direction: Direction,
}

/// A claim with its verdict and the numbers behind it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClaimResult {
    /// Where the paper makes it.
    pub source: String,
    /// The claim.
    pub statement: String,
    /// The scenario.
    pub scenario: String,
    /// The test, in words (metric, statistic, learners, direction).
    pub test: String,
    /// `"holds"`, `"inconclusive"` or `"contradicted"`.
    pub verdict: Verdict,
    /// Per-run paired differences, signed so that the claim predicts them
    /// positive (for a similarity claim: `a - b`).
    pub differences: Vec<f64>,
    /// Mean difference.
    pub mean: f64,
    /// Its standard error.
    pub sem: f64,
    /// Runs with a positive difference.
    pub wins: usize,
    /// Runs.
    pub n: usize,
    /// One-sided p-value in the claim's direction (for a similarity claim,
    /// that `a > b`).
    pub p_value: f64,
    /// The similarity margin (similarity claims only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    /// Two-sided p-value (similarity claims only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_value_two_sided: Option<f64>,
}

/// Why a claim could not be evaluated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ClaimError {
    /// The results have no curves for a learner the claim names.
    #[error("claim {statement:?}: no curves for learner {learner}")]
    MissingLearner {
        /// The claim.
        statement: String,
        /// The learner's key.
        learner: &'static str,
    },
    /// Two learners have different numbers of runs, so they cannot be paired.
    #[error(
        "claim {statement:?}: {a} has {runs_a} runs but {b} has {runs_b}; paired runs are needed"
    )]
    UnpairedRuns {
        /// The claim.
        statement: String,
        /// First learner.
        a: &'static str,
        /// Its runs.
        runs_a: usize,
        /// Second learner.
        b: &'static str,
        /// Its runs.
        runs_b: usize,
    },
}

/// One learner's curves: `[run][iteration] = (V_D,test, V_F,test)`.
pub type RunCurves = [Vec<(f64, f64)>];

/// Seed of the random sign patterns used beyond 20 runs (fixed, so a
/// report is reproducible).
pub const CLAIM_SEED: u64 = 2016;

/// Evaluates `spec` on per-run curves: `curves(l)` gives learner `l`'s
/// `[run][iteration] = (V_D,test, V_F,test)`.
///
/// # Errors
/// [`ClaimError`] if a learner has no curves or the runs do not pair.
pub fn evaluate_curves<'a>(
    spec: &ClaimSpec,
    curves: &dyn Fn(Learner) -> Option<&'a RunCurves>,
) -> Result<ClaimResult, ClaimError> {
    let stats_of = |l: Learner| -> Result<Vec<f64>, ClaimError> {
        let runs = curves(l).ok_or_else(|| ClaimError::MissingLearner {
            statement: spec.statement.clone(),
            learner: l.key(),
        })?;
        Ok(runs
            .iter()
            .map(|run| {
                let c: Vec<f64> = run
                    .iter()
                    .map(|&(vd, vf)| match spec.metric {
                        Metric::VD => vd,
                        Metric::VF => vf,
                    })
                    .collect();
                spec.statistic.of(&c)
            })
            .collect())
    };
    let a = stats_of(spec.a)?;
    let b = match spec.b {
        Opponent::Learner(l) => {
            let b = stats_of(l)?;
            if b.len() != a.len() {
                return Err(ClaimError::UnpairedRuns {
                    statement: spec.statement.clone(),
                    a: spec.a.key(),
                    runs_a: a.len(),
                    b: l.key(),
                    runs_b: b.len(),
                });
            }
            b
        }
        Opponent::Reference { value, .. } => vec![value; a.len()],
    };
    let differences: Vec<f64> = a
        .iter()
        .zip(&b)
        .map(|(x, y)| match spec.direction {
            Direction::Greater | Direction::Similar { .. } => x - y,
            Direction::Less => y - x,
        })
        .collect();
    Ok(judge(
        &spec.source,
        &spec.statement,
        &spec.scenario,
        describe(spec),
        differences,
        match spec.direction {
            Direction::Similar { margin } => Some(margin),
            _ => None,
        },
    ))
}

/// Judges per-run paired `differences` already signed so that the claim
/// predicts them positive (or, with `margin`, a similarity claim on
/// `a - b`): the sign-flip test and its verdict. For claims whose per-run
/// statistic is not a curve statistic (a reward map's dip, say).
pub fn judge(
    source: &str,
    statement: &str,
    scenario: &str,
    test: String,
    differences: Vec<f64>,
    margin: Option<f64>,
) -> ClaimResult {
    let t = sign_flip(&differences, CLAIM_SEED);
    let (verdict, two) = match margin {
        Some(m) => (t.equivalence(m), Some(t.p_two_sided)),
        None => (t.verdict(), None),
    };
    ClaimResult {
        source: source.to_string(),
        statement: statement.to_string(),
        scenario: scenario.to_string(),
        test,
        verdict,
        mean: t.mean,
        sem: t.sem,
        wins: t.wins,
        n: t.n,
        p_value: t.p_greater,
        margin,
        p_value_two_sided: two,
        differences,
    }
}

/// Evaluates `spec` on a scenario's results.
///
/// # Errors
/// As [`evaluate_curves`].
pub fn evaluate(spec: &ClaimSpec, result: &ScenarioResult) -> Result<ClaimResult, ClaimError> {
    evaluate_curves(spec, &|l| {
        result.learners.get(l.key()).map(|r| r.curves.as_slice())
    })
}

fn describe(spec: &ClaimSpec) -> String {
    let b = match spec.b {
        Opponent::Learner(l) => l.label().to_string(),
        Opponent::Reference { name, .. } => name.to_string(),
    };
    let rel = match spec.direction {
        Direction::Greater => ">".to_string(),
        Direction::Less => "<".to_string(),
        Direction::Similar { margin } => format!("within {margin:.3} of"),
    };
    format!(
        "{} of {}: {} {rel} {b}",
        spec.statistic.label(),
        spec.metric.label(),
        spec.a.label()
    )
}

/// The claims as a Markdown table: difference +- s.e.m., wins, p and verdict.
pub fn claims_table(results: &[ClaimResult]) -> String {
    let mut s = String::from(
        "| source | claim | scenario | test | difference ± s.e.m. | wins | p | verdict |\n|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let p = match r.p_value_two_sided {
            Some(two) => format!("{} (two-sided {})", fmt_p(r.p_value), fmt_p(two)),
            None => fmt_p(r.p_value),
        };
        let verdict = match r.verdict {
            Verdict::Holds => "holds",
            Verdict::Inconclusive => "inconclusive",
            Verdict::Contradicted => "**contradicted**",
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:+.3} ± {:.3} | {}/{} | {p} | {verdict} |\n",
            r.source, r.statement, r.scenario, r.test, r.mean, r.sem, r.wins, r.n,
        ));
    }
    s
}

/// How many claims hold, are inconclusive, are contradicted.
pub fn tally(results: &[ClaimResult]) -> [usize; 3] {
    let count = |v| results.iter().filter(|r| r.verdict == v).count();
    [
        count(Verdict::Holds),
        count(Verdict::Inconclusive),
        count(Verdict::Contradicted),
    ]
}

fn fmt_p(p: f64) -> String {
    if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Run = Vec<(f64, f64)>;

    /// Five runs of three learners, 12 iterations rising by 0.5: IRLF ends 1
    /// above IRL in every run and jumps 1.5 up at every odd iteration before
    /// the last (five dips of 1); annealed IRLF ends 1 above IRL in two runs
    /// and 0.2 below in three. `V_F` is the same for all.
    fn curves(l: Learner) -> Option<&'static RunCurves> {
        use std::sync::OnceLock;
        static C: OnceLock<[Vec<Run>; 3]> = OnceLock::new();
        let c = C.get_or_init(|| {
            let run = |r: usize, bonus: f64, wiggle: f64| -> Run {
                (0..12)
                    .map(|t| {
                        let base = t as f64 * 0.5 + r as f64;
                        let osc = if t % 2 == 1 && t < 11 { wiggle } else { 0.0 };
                        let b = if t == 11 { bonus } else { 0.0 };
                        (base + b + osc, -base)
                    })
                    .collect()
            };
            [
                (0..5).map(|r| run(r, 0.0, 0.0)).collect(),
                (0..5).map(|r| run(r, 1.0, 1.5)).collect(),
                (0..5)
                    .map(|r| run(r, if r < 2 { 1.0 } else { -0.2 }, 0.0))
                    .collect(),
            ]
        });
        Some(match l {
            Learner::Irl => &c[0],
            Learner::Irlf => &c[1],
            Learner::IrlfAnnealed => &c[2],
        })
    }

    fn spec(a: Learner, b: Opponent, statistic: Statistic, direction: Direction) -> ClaimSpec {
        ClaimSpec {
            source: "Fig. 2a".into(),
            statement: "test".into(),
            scenario: "contrasting".into(),
            metric: Metric::VD,
            statistic,
            a,
            b,
            direction,
        }
    }

    #[test]
    fn paired_verdicts_on_a_synthetic_result() {
        let irl = Opponent::Learner(Learner::Irl);
        // +1 in all five runs: p = 1/32, holds.
        let r = evaluate_curves(
            &spec(Learner::Irlf, irl, Statistic::Final, Direction::Greater),
            &curves,
        )
        .unwrap();
        assert_eq!(r.differences, vec![1.0; 5]);
        assert_eq!((r.wins, r.n, r.p_value), (5, 5, 1.0 / 32.0));
        assert_eq!(r.verdict, Verdict::Holds);
        // The opposite claim is contradicted by the same numbers.
        let r = evaluate_curves(
            &spec(Learner::Irlf, irl, Statistic::Final, Direction::Less),
            &curves,
        )
        .unwrap();
        assert_eq!(r.verdict, Verdict::Contradicted);
        // Differences (1, 1, -0.2, -0.2, -0.2): T = 1.4 = 2.6 - 2 F with F
        // the flipped magnitudes, so T* >= 1.4 when F <= 0.6: the subsets
        // of the three 0.2s (8 of 32); none that flips a 1.
        let r = evaluate_curves(
            &spec(
                Learner::IrlfAnnealed,
                irl,
                Statistic::Final,
                Direction::Greater,
            ),
            &curves,
        )
        .unwrap();
        assert_eq!(r.wins, 2);
        assert_eq!(r.p_value, 8.0 / 32.0);
        assert_eq!(r.verdict, Verdict::Inconclusive);
        // IRLF's curve dips by 1 five times: excess variation 2 * 5 = 10;
        // IRL's is monotone (0), so "IRL is more stable" holds.
        let r = evaluate_curves(
            &spec(
                Learner::Irl,
                Opponent::Learner(Learner::Irlf),
                Statistic::ExcessVariation,
                Direction::Less,
            ),
            &curves,
        )
        .unwrap();
        assert_eq!(r.differences, vec![10.0; 5]);
        assert_eq!(r.verdict, Verdict::Holds);
        // V_F of IRL and annealed IRLF are the same curves: similar within 0.1.
        let mut s = spec(
            Learner::IrlfAnnealed,
            irl,
            Statistic::EarlyMean { iterations: 10 },
            Direction::Similar { margin: 0.1 },
        );
        s.metric = Metric::VF;
        let r = evaluate_curves(&s, &curves).unwrap();
        assert_eq!(r.differences, vec![0.0; 5]);
        assert_eq!(r.verdict, Verdict::Holds);
        assert_eq!((r.margin, r.p_value_two_sided), (Some(0.1), Some(1.0)));
        // Against a reference value, run by run.
        let r = evaluate_curves(
            &spec(
                Learner::Irl,
                Opponent::Reference {
                    name: "expert",
                    value: 100.0,
                },
                Statistic::Final,
                Direction::Less,
            ),
            &curves,
        )
        .unwrap();
        assert_eq!(r.verdict, Verdict::Holds);
        assert_eq!(r.differences[0], 100.0 - 5.5);
        let table = claims_table(&[r]);
        assert!(
            table.contains("| final of V_D,test: IRL < expert |"),
            "{table}"
        );
        assert!(table.contains("| 5/5 | 0.031 | holds |"), "{table}");
    }

    #[test]
    fn unpaired_and_missing_learners_are_errors() {
        let short = |l: Learner| -> Option<&'static RunCurves> {
            match l {
                Learner::Irl => curves(l).map(|c| &c[..4]),
                Learner::Irlf => curves(l),
                Learner::IrlfAnnealed => None,
            }
        };
        let e = evaluate_curves(
            &spec(
                Learner::Irlf,
                Opponent::Learner(Learner::Irl),
                Statistic::Final,
                Direction::Greater,
            ),
            &short,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            ClaimError::UnpairedRuns {
                runs_a: 5,
                runs_b: 4,
                ..
            }
        ));
        let e = evaluate_curves(
            &spec(
                Learner::IrlfAnnealed,
                Opponent::Learner(Learner::Irl),
                Statistic::Final,
                Direction::Greater,
            ),
            &short,
        )
        .unwrap_err();
        assert!(e
            .to_string()
            .contains("no curves for learner irlf_annealed"));
    }

    #[test]
    fn serde_names_keep_the_result_keys() {
        assert_eq!(
            serde_json::to_string(&Learner::IrlfAnnealed).unwrap(),
            "\"irlf_annealed\""
        );
        assert_eq!(serde_json::to_string(&Metric::VD).unwrap(), "\"v_d_test\"");
        assert_eq!(serde_json::to_string(&Verdict::Holds).unwrap(), "\"holds\"");
        for l in Learner::ALL {
            assert_eq!(
                serde_json::to_string(&l).unwrap(),
                format!("\"{}\"", l.key())
            );
        }
        assert_eq!(
            Learner::ALL.map(Learner::key),
            crate::protocol::LEARNERS,
            "the learners the protocol runs"
        );
    }
}
