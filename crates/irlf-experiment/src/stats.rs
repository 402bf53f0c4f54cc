//! Paired statistics for judging a claim about the paper: per-run
//! statistics of a learning curve, and the sign-flip permutation test on the
//! paired differences between two learners (the runs share their seeds,
//! starts and demonstrations, so run `i` of one learner is paired with run
//! `i` of the other).
//!
//! Under the null hypothesis that the two learners are exchangeable within
//! each run, each paired difference is as likely to have either sign, so the
//! distribution of `T = sum_i d_i` is that of `sum_i ±|d_i|` over all `2^n`
//! sign patterns. The one-sided p-value of a claim that predicts positive
//! differences is the fraction of patterns with `T* >= T` ([`sign_flip`]):
//! exact (every pattern) for `n <= 20`, else from at least 100,000 seeded
//! random patterns, counting the observed one.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Largest number of pairs for which every sign pattern is enumerated.
pub const EXACT_MAX_PAIRS: usize = 20;

/// Random sign patterns drawn beyond [`EXACT_MAX_PAIRS`].
pub const RANDOM_PATTERNS: usize = 100_000;

/// Significance level of every verdict.
pub const ALPHA: f64 = 0.05;

/// What the paired differences say about a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The claim's direction is significant (`p < 0.05`), or for an
    /// equivalence claim the interval lies inside the margin.
    Holds,
    /// Neither the claim nor its opposite is significant.
    Inconclusive,
    /// The opposite direction is significant, or for an equivalence claim the
    /// interval lies wholly outside the margin.
    Contradicted,
}

/// The sign-flip test of one vector of paired differences.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SignFlip {
    /// Mean difference.
    pub mean: f64,
    /// Standard error of the mean (sample standard deviation / sqrt(n); 0
    /// for fewer than two pairs).
    pub sem: f64,
    /// Pairs with a positive difference.
    pub wins: usize,
    /// Number of pairs.
    pub n: usize,
    /// One-sided p-value for positive differences: `P(T* >= T)`.
    pub p_greater: f64,
    /// One-sided p-value for negative differences: `P(T* <= T)`.
    pub p_less: f64,
    /// Two-sided p-value: `P(|T*| >= |T|)`.
    pub p_two_sided: f64,
    /// Whether every sign pattern was enumerated.
    pub exact: bool,
    /// Sign patterns evaluated.
    pub patterns: u64,
}

impl SignFlip {
    /// The verdict of a claim that predicts positive differences.
    pub fn verdict(&self) -> Verdict {
        if self.p_greater < ALPHA {
            Verdict::Holds
        } else if self.p_less < ALPHA {
            Verdict::Contradicted
        } else {
            Verdict::Inconclusive
        }
    }

    /// The verdict of an equivalence claim ("similar") with margin `margin`:
    /// holds when `mean +- 2 sem` lies inside `[-margin, margin]`, is
    /// contradicted when it lies wholly outside, inconclusive otherwise.
    pub fn equivalence(&self, margin: f64) -> Verdict {
        let (lo, hi) = (self.mean - 2.0 * self.sem, self.mean + 2.0 * self.sem);
        if lo >= -margin && hi <= margin {
            Verdict::Holds
        } else if lo > margin || hi < -margin {
            Verdict::Contradicted
        } else {
            Verdict::Inconclusive
        }
    }
}

/// The sign-flip permutation test of `differences` (see the module docs).
/// Patterns whose statistic ties the observed one within rounding
/// (`1e-12` of `sum |d_i|`) count as at least as extreme, so the p-values are
/// never too small. `seed` drives the random patterns for `n > 20`.
///
/// An empty vector gives p-values of 1 (nothing is significant).
pub fn sign_flip(differences: &[f64], seed: u64) -> SignFlip {
    let n = differences.len();
    let abs: Vec<f64> = differences.iter().map(|d| d.abs()).collect();
    let observed: f64 = differences.iter().sum();
    let tol = 1e-12 * abs.iter().sum::<f64>();
    let (mut ge, mut le, mut two) = (0u64, 0u64, 0u64);
    let mut tally = |t: f64| {
        ge += u64::from(t >= observed - tol);
        le += u64::from(t <= observed + tol);
        two += u64::from(t.abs() >= observed.abs() - tol);
    };
    let (exact, patterns) = if n <= EXACT_MAX_PAIRS {
        for mask in 0u64..(1u64 << n) {
            let t: f64 = abs
                .iter()
                .enumerate()
                .map(|(i, &a)| if mask >> i & 1 == 1 { -a } else { a })
                .sum();
            tally(t);
        }
        (true, 1u64 << n)
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // The observed pattern counts once, so the estimate is never zero.
        tally(observed);
        for _ in 0..RANDOM_PATTERNS {
            let t: f64 = abs
                .iter()
                .map(|&a| if rng.random::<bool>() { -a } else { a })
                .sum();
            tally(t);
        }
        (false, RANDOM_PATTERNS as u64 + 1)
    };
    let p = |k: u64| k as f64 / patterns as f64;
    SignFlip {
        mean: if n == 0 { 0.0 } else { observed / n as f64 },
        sem: sem(differences),
        wins: differences.iter().filter(|&&d| d > 0.0).count(),
        n,
        p_greater: p(ge),
        p_less: p(le),
        p_two_sided: p(two),
        exact,
        patterns,
    }
}

/// Standard error of the mean: the sample standard deviation (`n - 1`)
/// over `sqrt(n)`; 0 for fewer than two values.
pub fn sem(xs: &[f64]) -> f64 {
    let n = xs.len();
    if n < 2 {
        return 0.0;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    (var / n as f64).sqrt()
}

/// Per-run statistics of one learning curve (a value per iteration).
pub mod curve {
    /// The value at the last iteration (NaN for an empty curve).
    pub fn last(curve: &[f64]) -> f64 {
        curve.last().copied().unwrap_or(f64::NAN)
    }

    /// The mean over the first `k` iterations ("learns faster": more value
    /// early), or over the whole curve if it is shorter.
    pub fn early_mean(curve: &[f64], k: usize) -> f64 {
        let head = &curve[..k.min(curve.len())];
        if head.is_empty() {
            return f64::NAN;
        }
        head.iter().sum::<f64>() / head.len() as f64
    }

    /// Excess variation: the total variation `sum_t |x_{t+1} - x_t|` minus
    /// the absolute net change `|x_last - x_first|`. A monotone curve has
    /// none, so the learning rise itself is not counted as oscillation;
    /// every reversal adds twice its size.
    pub fn excess_variation(curve: &[f64]) -> f64 {
        if curve.len() < 2 {
            return 0.0;
        }
        let tv: f64 = curve.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        tv - (curve[curve.len() - 1] - curve[0]).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_p_values_by_hand() {
        // Three positive differences: of the 8 sign patterns only the
        // observed one reaches T = 6; every pattern is <= 6; |T*| >= 6 for
        // the all-plus and all-minus patterns.
        let t = sign_flip(&[1.0, 2.0, 3.0], 0);
        assert!(t.exact);
        assert_eq!(t.patterns, 8);
        assert_eq!(t.p_greater, 1.0 / 8.0);
        assert_eq!(t.p_less, 1.0);
        assert_eq!(t.p_two_sided, 2.0 / 8.0);
        assert_eq!((t.wins, t.n), (3, 3));
        assert_eq!(t.mean, 2.0);
        // sd = 1, sem = 1 / sqrt(3).
        assert!((t.sem - 1.0 / 3f64.sqrt()).abs() < 1e-15);
        assert_eq!(t.verdict(), Verdict::Inconclusive);

        // d = (1, -2, 3, 4): T = 6 = 10 - 2 * (sum of the flipped |d|), so
        // T* >= 6 exactly when the flipped magnitudes sum to at most 2:
        // {}, {1}, {2}: 3 of 16. T* <= 6: flipped sum >= 2: 16 - 2 ({}, {1}).
        let t = sign_flip(&[1.0, -2.0, 3.0, 4.0], 0);
        assert_eq!(t.p_greater, 3.0 / 16.0);
        assert_eq!(t.p_less, 14.0 / 16.0);
        // |T*| >= 6: flipped sum <= 2 or >= 8: {}, {1}, {2}, and the
        // complements {1,3,4}, {2,3,4}, {1,2,3,4}: 6 of 16.
        assert_eq!(t.p_two_sided, 6.0 / 16.0);
        assert_eq!(t.wins, 3);

        // Five positive (tied) differences: 1/32 < 0.05, the claim holds;
        // five negative ones contradict it.
        let t = sign_flip(&[1.0; 5], 0);
        assert_eq!(t.p_greater, 1.0 / 32.0);
        assert_eq!(t.verdict(), Verdict::Holds);
        let t = sign_flip(&[-0.5; 5], 0);
        assert_eq!(t.p_less, 1.0 / 32.0);
        assert_eq!(t.verdict(), Verdict::Contradicted);
    }

    #[test]
    fn zero_differences_and_empty_vectors_are_never_significant() {
        let t = sign_flip(&[0.0, 0.0, 0.0], 0);
        assert_eq!((t.p_greater, t.p_less, t.p_two_sided), (1.0, 1.0, 1.0));
        assert_eq!(t.verdict(), Verdict::Inconclusive);
        let t = sign_flip(&[], 0);
        assert_eq!(t.patterns, 1);
        assert_eq!((t.p_greater, t.mean, t.sem), (1.0, 0.0, 0.0));
    }

    #[test]
    fn random_patterns_beyond_twenty_pairs() {
        // 25 positive differences: the exact p is 2^-25; the estimate counts
        // the observed pattern, so it is 1 / (100,000 + 1) at the least.
        let d = vec![0.3; 25];
        let t = sign_flip(&d, 7);
        assert!(!t.exact);
        assert_eq!(t.patterns, RANDOM_PATTERNS as u64 + 1);
        assert!(t.p_greater < 2e-5, "{}", t.p_greater);
        assert_eq!(t.verdict(), Verdict::Holds);
        // Symmetric differences: p near one half, and the same seed gives
        // the same estimate.
        let d: Vec<f64> = (0..30)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let a = sign_flip(&d, 3);
        assert!((a.p_greater - 0.57).abs() < 0.02, "{}", a.p_greater);
        assert_eq!(a, sign_flip(&d, 3));
    }

    #[test]
    fn equivalence_against_a_margin() {
        let t = sign_flip(&[0.1, -0.1, 0.05, -0.05, 0.0], 0);
        assert_eq!(t.equivalence(1.0), Verdict::Holds);
        let t = sign_flip(&[3.0, 3.1, 2.9, 3.0], 0);
        assert_eq!(t.equivalence(1.0), Verdict::Contradicted);
        let t = sign_flip(&[0.0, 2.0, -1.0, 1.5], 0);
        assert_eq!(t.equivalence(1.0), Verdict::Inconclusive);
    }

    #[test]
    fn curve_statistics_by_hand() {
        let c = [0.0, 2.0, 1.0, 3.0];
        assert_eq!(curve::last(&c), 3.0);
        assert_eq!(curve::early_mean(&c, 2), 1.0);
        assert_eq!(curve::early_mean(&c, 10), 1.5);
        // Total variation 2 + 1 + 2 = 5, net change 3: excess 2 (the dip
        // of 1, counted down and up).
        assert_eq!(curve::excess_variation(&c), 2.0);
        assert_eq!(curve::excess_variation(&[1.0, 2.0, 5.0]), 0.0);
        assert_eq!(curve::excess_variation(&[5.0, 1.0]), 0.0);
        assert!(curve::last(&[]).is_nan());
    }
}
