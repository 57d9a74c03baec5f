//! `e^x` of our own, the same bits on every CPU and at every width.
//!
//! libm's `exp` is not ours to pin: glibc picks its implementation by CPU at run time
//! (an ifunc that selects an FMA variant where the CPU has FMA), so a recording made on
//! one x86-64 CPU is not guaranteed to replay bit for bit on another. This one uses only
//! IEEE 754's correctly rounded +, −, × and ÷ and exact bit operations, in a fixed order,
//! with no branch on the value, so the same body compiled for the baseline target (SSE2)
//! and, four lanes at a time, for AVX2 gives the same bits (Rust neither reassociates
//! floating-point operations nor contracts a multiply and an add unless "fma" is enabled,
//! which it never is here).
//!
//! The method is the classic one of fdlibm's `e_exp.c` (Sun Microsystems, 1993):
//! 1. range reduction `x = k·ln2 + r`, `|r| ≤ ln2/2`, with ln2 split into a high part of
//!    32 significant bits (so `k·ln2_hi` is exact) and a low part;
//! 2. `e^r = 1 + 2r/(2 − R(r))` where `R(r) = r·(e^r + 1)/(e^r − 1)`, approximated by
//!    `R(r) ≈ 2 + r²/6 − r⁴·P(r²)`, a degree-5 Remez polynomial with error below 2⁻⁵⁹;
//! 3. scaling by `2^k`, made exactly from its bits.
//!
//! `k` is found by adding and subtracting `1.5·2⁵²` (round to nearest, no conversion to
//! an integer), so nothing depends on the rounding instructions a CPU has.
//!
//! Domain: `|x| ≤ 700` gives `e^x` within 1 ulp (the smooth sign uses `|x| ≤ 40`;
//! `exp_is_within_one_ulp_of_libm_on_a_million_points_measured_max_1_ulp` in the tests
//! measures it). Outside the domain the result is meaningless but finite or NaN, never
//! a trap: callers select it away ([`crate::smooth`] does for `|x| > 40`). NaN gives NaN.

/// `1.5·2⁵²`: adding it rounds a double of magnitude below 2⁵¹ to an integer held in
/// its low mantissa bits.
const ROUND_SHIFT: f64 = 6_755_399_441_055_744.0;
/// 1/ln 2.
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// High 32 significant bits of ln 2 (≈ 0.693 147 180 369): `k·LN2_HI` is exact for
/// `|k| < 2²⁰`. The constants are fdlibm's, given by their bits.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
/// ln 2 − LN2_HI (≈ 1.908 214 929e-10).
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// The Remez coefficients of fdlibm's `e_exp.c`, `P1..P5` (≈ 1/6, −1/360, 1/15120, …).
const P1: f64 = f64::from_bits(0x3fc5_5555_5555_553e);
const P2: f64 = f64::from_bits(0xbf66_c16c_16be_bd93);
const P3: f64 = f64::from_bits(0x3f11_566a_af25_de2c);
const P4: f64 = f64::from_bits(0xbebb_bd41_c5d2_6bf1);
const P5: f64 = f64::from_bits(0x3e66_3769_72be_a4d0);
/// IEEE 754 double's exponent bias.
const EXPONENT_BIAS: u64 = 1023;
/// Bits below the exponent field of a double.
const MANTISSA_BITS: u32 = 52;

/// `e^x`, within 1 ulp for `|x| ≤ 700` (module doc), the same bits on every CPU.
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // k = round(x / ln 2), both as a double and in the low bits of `shifted`.
    let shifted = x * INV_LN2 + ROUND_SHIFT;
    let k = shifted - ROUND_SHIFT;
    // r = x − k·ln2 = hi − lo, hi exact.
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let t = r * r;
    let c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))));
    let e_r = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // 2^k from its bits: the low 12 bits of `shifted`'s bit pattern are k mod 4096
    // (1.5·2⁵²'s mantissa is a multiple of 4096), so `(bits + 1023) << 52` is 2^k's
    // exponent field for −1022 ≤ k ≤ 1023, with a zero sign and mantissa.
    let two_to_k = f64::from_bits(shifted.to_bits().wrapping_add(EXPONENT_BIAS) << MANTISSA_BITS);
    e_r * two_to_k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two positive finite doubles.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn exp_is_within_one_ulp_of_libm_on_a_million_points_measured_max_1_ulp() {
        // 2·10⁶ + 1 evenly spaced points over the smooth sign's range |x| ≤ 40, each
        // nudged by an irrational fraction of the spacing so the points are not all
        // short binary fractions.
        let n = 1_000_000;
        let mut max_ulps = 0;
        let mut off_by_one = 0;
        for i in -n..=n {
            let x = 40.0 * (f64::from(i) + std::f64::consts::FRAC_1_PI) / f64::from(n + 1);
            let d = ulps(exp(x), x.exp());
            max_ulps = max_ulps.max(d);
            off_by_one += u64::from(d == 1);
        }
        assert!(max_ulps <= 1, "max error {max_ulps} ulps");
        // Measured (2026-12-24, glibc's exp): 195 628 of the 2 000 001 points, 9.8 %,
        // are 1 ulp away; the rest agree exactly.
        assert!(
            off_by_one <= 2 * n as u64 / 10,
            "{off_by_one} points 1 ulp away"
        );
    }

    #[test]
    fn exp_keeps_one_ulp_up_to_the_edge_of_its_domain() {
        for i in -7000..=7000 {
            let x = f64::from(i) * 0.1 + 0.012_345;
            assert!(ulps(exp(x), x.exp()) <= 1, "x = {x}");
        }
    }

    #[test]
    fn exp_of_zero_is_exactly_one_and_of_nan_is_nan() {
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert!(exp(f64::NAN).is_nan());
    }
}
