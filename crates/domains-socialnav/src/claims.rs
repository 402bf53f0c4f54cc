//! The claims of section 4.3, one row per sentence, each judged by a
//! sign-flip test over the paired runs (or test starts).

use irlf_experiment::claims::{
    evaluate, judge, ClaimResult, ClaimSpec, Direction, Learner, Metric, Opponent, Statistic,
};
use irlf_experiment::ScenarioResult;

use crate::Error;

/// Iterations of "the first iterations" in "substantially outperform".
pub const EARLY: usize = 10;
/// Iterations of "the last iterations" in "still converges".
pub const LATE: usize = 5;

/// `max - min` of `x` (0 for an empty slice).
fn spread(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    hi - lo
}

/// The claims of section 4.3 on a scenario's result:
///
/// 1. "IRLF substantially outperforms IRL with respect to w^D*": IRLF and
///    annealed IRLF against IRL on the final `V_D,test` and on its mean over
///    the first [`EARLY`] iterations (four rows);
/// 2. "IRLF and IRL perform similarly with respect to w^F*": final
///    `V_F,test` within a tenth of the two reference policies' gap (two rows);
/// 3. "imitating good behaviour is sufficient to score very low with
///    respect to w^F*": each learner's final `V_F,test` nearer the success
///    policy's than the failure policy's (three rows);
/// 4. "IRLF without incremental updates clearly oscillates": its excess
///    variation of `V_D,test` above IRL's;
/// 5. "... but still converges": the spread (max - min) of its last
///    [`LATE`] iterations' `V_D,test` below that of its first [`EARLY`];
/// 6. "IRLF with incremental updates is stable": annealed IRLF's excess
///    variation below IRLF's (its "higher value than IRL" is row 1's).
///
/// # Errors
/// A learner or reference the result does not hold.
pub fn claims(r: &ScenarioResult) -> Result<Vec<ClaimResult>, Error> {
    use Learner::{Irl, Irlf, IrlfAnnealed};
    let v_f = |name: &str| r.reference.get(name).map(|x| x.v_f_test);
    let (Some(success_vf), Some(failure_vf), Some(gap)) = (
        v_f("success_policy"),
        v_f("failure_policy"),
        r.reference_gap(),
    ) else {
        return Err(Error::IncompleteResult("reference policies".into()));
    };
    let spec = |source: &str, statement: &str, metric, statistic, a, b, direction| ClaimSpec {
        source: source.into(),
        statement: statement.into(),
        scenario: "socialnav".into(),
        metric,
        statistic,
        a,
        b: Opponent::Learner(b),
        direction,
    };
    let early = Statistic::EarlyMean { iterations: EARLY };
    let similar = Direction::Similar { margin: 0.1 * gap };
    let specs = [
        spec(
            "4.3, Fig. 8a",
            "IRLF substantially outperforms IRL with respect to w^D* (final value)",
            Metric::VD,
            Statistic::Final,
            Irlf,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8a",
            "IRLF substantially outperforms IRL with respect to w^D* (first iterations)",
            Metric::VD,
            early,
            Irlf,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8a",
            "annealed IRLF substantially outperforms (achieves a higher value than) IRL with respect to w^D* (final value)",
            Metric::VD,
            Statistic::Final,
            IrlfAnnealed,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8a",
            "annealed IRLF substantially outperforms IRL with respect to w^D* (first iterations)",
            Metric::VD,
            early,
            IrlfAnnealed,
            Irl,
            Direction::Greater,
        ),
        spec(
            "4.3, Fig. 8b",
            "IRLF and IRL perform similarly with respect to w^F*",
            Metric::VF,
            Statistic::Final,
            Irlf,
            Irl,
            similar,
        ),
        spec(
            "4.3, Fig. 8b",
            "annealed IRLF and IRL perform similarly with respect to w^F*",
            Metric::VF,
            Statistic::Final,
            IrlfAnnealed,
            Irl,
            similar,
        ),
    ];
    let mut out = specs
        .iter()
        .map(|s| evaluate(s, r).map_err(Error::from))
        .collect::<Result<Vec<_>, _>>()?;
    let curves = |l: Learner| -> Result<&Vec<Vec<(f64, f64)>>, Error> {
        r.learners
            .get(l.key())
            .map(|x| &x.curves)
            .ok_or_else(|| Error::IncompleteResult(format!("{} runs", l.key())))
    };
    for (l, name) in [
        (Irl, "IRL"),
        (Irlf, "IRLF"),
        (IrlfAnnealed, "annealed IRLF"),
    ] {
        let diffs = curves(l)?
            .iter()
            .map(|c| {
                let last = c.last().map_or(f64::NAN, |x| x.1);
                (last - failure_vf).abs() - (last - success_vf).abs()
            })
            .collect();
        out.push(judge(
            "4.3, Fig. 8b",
            &format!("imitating good behaviour is sufficient to score very low with respect to w^F* ({name}: final V_F,test nearer the success policy's than the failure policy's)"),
            "socialnav",
            format!("|V_F - V_F(failure policy)| - |V_F - V_F(success policy)| of the final iterate, paired over runs (success {success_vf:.3}, failure {failure_vf:.3})"),
            diffs,
            None,
        ));
    }
    out.push(evaluate(
        &spec(
            "4.3, Fig. 8a",
            "IRLF without incremental updates clearly oscillates (more than IRL)",
            Metric::VD,
            Statistic::ExcessVariation,
            Irlf,
            Irl,
            Direction::Greater,
        ),
        r,
    )?);
    let diffs = curves(Irlf)?
        .iter()
        .map(|c| {
            let v: Vec<f64> = c.iter().map(|x| x.0).collect();
            let head = &v[..EARLY.min(v.len())];
            let tail = &v[v.len().saturating_sub(LATE)..];
            spread(head) - spread(tail)
        })
        .collect();
    out.push(judge(
        "4.3, Fig. 8a",
        "IRLF without incremental updates oscillates but still converges",
        "socialnav",
        format!("spread (max - min) of V_D,test over IRLF's first {EARLY} iterations minus over its last {LATE}, paired over runs"),
        diffs,
        None,
    ));
    out.push(evaluate(
        &spec(
            "4.3, Fig. 8a",
            "IRLF with incremental updates is stable (oscillates less than without)",
            Metric::VD,
            Statistic::ExcessVariation,
            IrlfAnnealed,
            Irlf,
            Direction::Less,
        ),
        r,
    )?);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_is_max_minus_min() {
        assert_eq!(spread(&[]), 0.0);
        assert_eq!(spread(&[3.0, -1.0, 2.0]), 4.0);
    }
}
