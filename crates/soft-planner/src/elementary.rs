//! The elementary functions of the backup: `exp` for non-positive
//! arguments and `ln` for the row sums, written without branches or calls
//! so that loops over slices vectorise, and without the platform's libm so
//! that a plan's bits depend only on its inputs.

const LOG2E: f64 = std::f64::consts::LOG2_E;
// ln 2 split so that k * LN2_HI is exact for |k| < 2^20 (fdlibm's constants).
const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
// 1.5 * 2^52: adding it rounds to the nearest integer, which then sits in
// the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
// Below ln(2^-1022) the result would be subnormal; it is returned as 0.
pub(crate) const MIN_ARG: f64 = -708.396_418_532_264_1;

/// `1 / i!` for `i = 2..=13`: the coefficients of `P` in
/// [`taylor13_estrin`] and [`taylor13_estrin_fused`].
const TAYLOR13: [f64; 12] = [
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `sum_{i <= 13} r^i / i!` as `1 + (r + r^2 P(r))`, `P` the remaining
/// degree-11 part by Estrin's scheme (pairs `c_i + c_{i+1} r`, then pairs
/// of pairs with `r^2`, `r^4`, `r^8`): the longest chain of dependent
/// operations is 9 rather than Horner's 26, and only the last two
/// additions round at the result's magnitude (within 1 ulp of `f64::exp`,
/// as Horner's rule; Estrin's scheme for the whole polynomial rounds four
/// times there and reaches 2 ulp).
#[inline(always)]
fn taylor13_estrin(r: f64) -> f64 {
    const C: [f64; 12] = TAYLOR13;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let a0 = C[0] + C[1] * r;
    let a1 = C[2] + C[3] * r;
    let a2 = C[4] + C[5] * r;
    let a3 = C[6] + C[7] * r;
    let a4 = C[8] + C[9] * r;
    let a5 = C[10] + C[11] * r;
    let b0 = a0 + a1 * r2;
    let b1 = a2 + a3 * r2;
    let b2 = a4 + a5 * r2;
    let p = (b0 + b1 * r4) + b2 * r8;
    1.0 + (r + r2 * p)
}

/// The last step of both exponentials: `p * 2^k` with `k` read from the
/// low bits of `y = x log2(e) + 1.5 * 2^52` (the exponent assembled from
/// bits, exact), or `0` for `x` below [`MIN_ARG`] (or NaN).
#[inline(always)]
fn scale_by_2k(x: f64, y: f64, p: f64) -> f64 {
    let ki = y.to_bits().wrapping_sub(ROUND.to_bits()) as i64;
    let scale = f64::from_bits(((ki + 1023) as u64) << 52);
    if x >= MIN_ARG {
        p * scale
    } else {
        0.0
    }
}

/// `exp(x)` for `x <= 0`, the baseline kernel's, written without branches
/// or calls so that loops over slices vectorise: `x = k ln 2 + r`, `|r| <= ln 2 / 2`, `e^r` by its
/// degree-13 Taylor polynomial (truncation below 1e-17 relative) evaluated
/// by Estrin's scheme (`taylor13_estrin`), and `2^k` assembled from
/// bits. Within 1 ulp of `f64::exp` for `x >= -708.39`
/// (tested on 6 million arguments); `0` below (where `exp(x) < 2.3e-308`). Rust does not
/// contract `a * b + c` into fused multiply-adds, so the bits are the same on
/// every x86-64 or ARM machine and with any vector width.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    let y = x * LOG2E + ROUND;
    let k = y - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    scale_by_2k(x, y, taylor13_estrin(r))
}

/// [`taylor13_estrin`] with every `c + a * b` fused into one
/// multiply-add (`f64::mul_add`, rounded once): the same pairs, the same
/// scheme, 12 fused operations and 3 products where the unfused form has 24
/// operations.
#[inline(always)]
fn taylor13_estrin_fused(r: f64) -> f64 {
    let c = &TAYLOR13;
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let a0 = c[1].mul_add(r, c[0]);
    let a1 = c[3].mul_add(r, c[2]);
    let a2 = c[5].mul_add(r, c[4]);
    let a3 = c[7].mul_add(r, c[6]);
    let a4 = c[9].mul_add(r, c[8]);
    let a5 = c[11].mul_add(r, c[10]);
    let b0 = a1.mul_add(r2, a0);
    let b1 = a3.mul_add(r2, a2);
    let b2 = a5.mul_add(r2, a4);
    let p = b2.mul_add(r8, b1.mul_add(r4, b0));
    1.0 + r2.mul_add(p, r)
}

/// The AVX2 and AVX-512 kernels' `exp(x)` for `x <= 0`: the method of
/// [`exp_nonpositive`] with its multiply-adds fused, in the reduction
/// (`y = x log2(e) + 1.5 * 2^52`, `r = x - k ln2_hi - k ln2_lo`) and in the
/// polynomial (the same Estrin scheme). Within 1 ulp of `f64::exp` for
/// `x >= -708.39` (tested), `0` below. Fusing shortens the chains of
/// dependent operations and halves the polynomial's operations: 1.39-1.45
/// ns per value against 1.90-2.10 unfused in the AVX2 kernel on an AMD EPYC
/// (Zen 3) core.
///
/// `f64::mul_add` is IEEE 754's fusedMultiplyAdd, correctly rounded, so
/// this function gives the same bits on every machine and with any vector
/// width: compiled for a CPU with FMA it is one instruction per operation;
/// compiled without, it calls the C library's `fma` (exact too, but about
/// 20 times slower here), which is why the baseline kernel uses
/// [`exp_nonpositive`] instead. The two differ in the last bit for about
/// one argument in ten.
#[inline(always)]
pub fn exp_nonpositive_fused(x: f64) -> f64 {
    let y = x.mul_add(LOG2E, ROUND);
    let k = y - ROUND;
    let r = (-k).mul_add(LN2_LO, (-k).mul_add(LN2_HI, x));
    scale_by_2k(x, y, taylor13_estrin_fused(r))
}

/// `ln(x)` for a positive, normal, finite `x` (the row sums of the backup,
/// which lie in `[1, A]`), written without branches or calls so that a loop
/// over a block's rows vectorises; fdlibm's method: `x = 2^k (1 + f)` with
/// `1 + f` in `[sqrt(2)/2, sqrt(2))`, `s = f / (2 + f)`, and
/// `ln(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2))` with its degree-14 minimax
/// `R` (error below 2^-58.45), within 1 ulp of the exact logarithm. The
/// same bits on every machine: only IEEE additions, multiplications and a
/// division, never contracted, and no call into the platform's libm (whose
/// `log` differs between C libraries in the last bit).
#[inline(always)]
pub fn ln_normal(x: f64) -> f64 {
    const LG1: f64 = f64::from_bits(0x3FE5_5555_5555_5593);
    const LG2: f64 = f64::from_bits(0x3FD9_9999_9997_FA04);
    const LG3: f64 = f64::from_bits(0x3FD2_4924_9422_9359);
    const LG4: f64 = f64::from_bits(0x3FCC_71C5_1D8E_78AF);
    const LG5: f64 = f64::from_bits(0x3FC7_4664_96CB_03DE);
    const LG6: f64 = f64::from_bits(0x3FC3_9A09_D078_C69F);
    const LG7: f64 = f64::from_bits(0x3FC2_F112_DF3E_5244);
    // 2^52 + 1023 as a double, and its bits: `from_bits(TWO52_BITS | e)` is
    // 2^52 + e for a biased exponent `e`, so subtracting this gives e - 1023.
    const TWO52_BITS: u64 = 0x4330_0000_0000_0000;
    const TWO52_PLUS_BIAS: f64 = (1u64 << 52) as f64 + 1023.0;
    debug_assert!(x.is_normal() && x > 0.0, "ln_normal({x})");
    let bits = x.to_bits();
    // Shift the mantissa's range so that the exponent field counts from
    // sqrt(2)/2 (fdlibm's 0x3fe6a09e high word) rather than from 1.
    let hx = (bits >> 32) + (0x3FF0_0000 - 0x3FE6_A09E);
    let k = f64::from_bits(TWO52_BITS | (hx >> 20)) - TWO52_PLUS_BIAS;
    let m = f64::from_bits((((hx & 0x000F_FFFF) + 0x3FE6_A09E) << 32) | (bits & 0xFFFF_FFFF));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    s * (hfsq + r) + k * LN2_LO - hfsq + f + k * LN2_HI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_is_within_one_ulp_of_std_over_the_normal_range() {
        let mut worst_ulps: f64 = 0.0;
        let mut check = |x: f64| {
            let (a, b) = (ln_normal(x), x.ln());
            let ulp = if b == 0.0 {
                f64::MIN_POSITIVE
            } else {
                b.abs().next_up() - b.abs()
            };
            worst_ulps = worst_ulps.max((a - b).abs() / ulp);
        };
        // The backup's sums (1 to a few hundred), densely; then every
        // binade of the normal range; then the edges.
        for i in 0..=1_000_000 {
            check(1.0 + i as f64 * 1e-4);
        }
        for e in -1022..1024 {
            for j in 0..64 {
                check(2f64.powi(e) * (1.0 + j as f64 / 64.0 + 1e-3 * (j % 5) as f64));
            }
        }
        for x in [
            1.0,
            f64::MIN_POSITIVE,
            f64::MAX,
            2f64.sqrt(),
            0.5f64.sqrt(),
            std::f64::consts::E,
        ] {
            check(x);
        }
        assert!(worst_ulps <= 1.0, "worst error {worst_ulps} ulp");
        assert_eq!(ln_normal(1.0), 0.0);
        assert_eq!(ln_normal(2.0), std::f64::consts::LN_2);
    }

    #[test]
    fn exp_matches_std_within_one_ulp() {
        for exp in [exp_nonpositive, exp_nonpositive_fused] {
            exp_within_one_ulp(exp);
        }
    }

    fn exp_within_one_ulp(exp: fn(f64) -> f64) {
        // In units of the last place of std's result (itself within an ulp
        // of the exact value), over the whole range, densely near 0 where
        // the backup's arguments mostly lie, and across table boundaries.
        let ulps = |x: f64| {
            let (a, b) = (exp(x), x.exp());
            if !b.is_normal() {
                // Below MIN_ARG (zero by design) and near it (subnormal
                // results, whose last place is not relative).
                return 0.0;
            }
            (a - b).abs() / (b.next_up() - b)
        };
        let mut worst: f64 = 0.0;
        let n = 2_000_000;
        for i in 0..=n {
            worst = worst.max(ulps(-708.0 * (i as f64 / n as f64).powf(1.5)));
            worst = worst.max(ulps(-40.0 * i as f64 / n as f64));
        }
        for k in 0..=(708 * 185) {
            let x = -(k as f64) * std::f64::consts::LN_2 / 128.0;
            for d in [-1e-12, 0.0, 1e-12] {
                worst = worst.max(ulps((x + d).min(0.0)));
            }
        }
        assert!(worst <= 1.0, "worst error {worst} ulp");
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert_eq!(exp(-1000.0), 0.0);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(f64::NAN), 0.0);
        assert!(exp(-708.3) > 0.0);
    }
}
