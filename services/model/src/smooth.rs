//! The smooth sign `tanh(v/ε)` of docs/design.md §3 and its slope, shared by the spring
//! friction and the damper's Coulomb term, one at a time or a batch of lanes at once.
//!
//! Computed as `1 − 2/(1 + e^{2x})`, which costs one `exp` instead of libm's `tanh` (the
//! plant evaluates it 36 times per integrator step), with our own exponential
//! ([`crate::deterministic_exp`]): the same bits on every CPU, and whether a value is
//! computed alone or in a lane of [`smooth_signs`] compiled for any width
//! ([`crate::width`]). Its absolute error is below 1e-15 everywhere, which is what
//! matters here: the result multiplies a force.

use crate::deterministic_exp::exp;

/// Beyond `|v/ε| > 20` the sign is ±1 to the last bit (tanh(20) = 1 − 8.5e-18).
const SATURATION: f64 = 20.0;

/// `(tanh(v/ε), d tanh(v/ε)/dv)`.
#[inline(always)]
pub fn smooth_sign(velocity_m_s: f64, smoothing_m_s: f64) -> (f64, f64) {
    let s = smooth_sign_only(velocity_m_s, smoothing_m_s);
    (s, smooth_sign_slope(s, smoothing_m_s))
}

/// `tanh(v/ε)` alone, bit for bit the first half of [`smooth_sign`] (for the
/// evaluations that need no slope).
#[inline(always)]
pub fn smooth_sign_only(velocity_m_s: f64, smoothing_m_s: f64) -> f64 {
    let x = velocity_m_s / smoothing_m_s;
    // Computed whatever x is and then selected, so that a batch of lanes needs no
    // branch: beyond the saturation the exponential is out of its domain and unused.
    let unsaturated = 1.0 - 2.0 / (1.0 + exp(2.0 * x));
    if x > SATURATION {
        1.0
    } else if x < -SATURATION {
        -1.0
    } else {
        unsaturated
    }
}

/// `d tanh(v/ε)/dv = (1 − s²)/ε` from the sign `s`, the second half of [`smooth_sign`].
#[inline(always)]
pub fn smooth_sign_slope(sign: f64, smoothing_m_s: f64) -> f64 {
    (1.0 - sign * sign) / smoothing_m_s
}

/// [`smooth_sign_only`] of each lane, `sign[i] = tanh(velocity[i]/ε[i])`, and, when
/// asked for, [`smooth_sign_slope`] of each lane, 1/(m/s): bit for bit the one-at-a-time
/// values, written as loops over independent lanes so that the compiler computes four
/// (AVX2) or two (SSE2) lanes an instruction.
#[inline(always)]
pub fn smooth_signs<const LANES: usize>(
    velocity_m_s: &[f64; LANES],
    smoothing_m_s: &[f64; LANES],
    sign: &mut [f64; LANES],
    slope_s_m: Option<&mut [f64; LANES]>,
) {
    for ((s, &v), &eps) in sign.iter_mut().zip(velocity_m_s).zip(smoothing_m_s) {
        *s = smooth_sign_only(v, eps);
    }
    if let Some(slope_s_m) = slope_s_m {
        for ((ds, &s), &eps) in slope_s_m.iter_mut().zip(&*sign).zip(smoothing_m_s) {
            *ds = smooth_sign_slope(s, eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::width::Width;

    #[test]
    fn matches_tanh_to_rounding() {
        for i in -30_000..=30_000 {
            let v = f64::from(i) * 1e-6;
            let (s, _) = smooth_sign(v, 1e-3);
            assert!((s - (v / 1e-3).tanh()).abs() < 1e-15, "v = {v}");
        }
    }

    #[test]
    fn the_sign_alone_is_the_first_half_of_the_pair_bit_for_bit() {
        for i in -30_000..=30_000 {
            let v = f64::from(i) * 1e-6;
            assert_eq!(smooth_sign_only(v, 1e-3), smooth_sign(v, 1e-3).0, "v = {v}");
        }
    }

    /// 18 lanes (the model's batch) at `width`: stick, transition, slip, saturation,
    /// a NaN lane and a lane with another ε, against one value at a time (baseline).
    fn assert_batch_is_the_one_at_a_time_values_bit_for_bit(width: Width) {
        let mut eps = [1e-3; 18];
        eps[17] = 2e-3;
        for i in -40_000..=40_000 {
            let mut velocity: [f64; 18] =
                std::array::from_fn(|lane| f64::from(i) * 1e-6 * (1.0 + 0.05 * lane as f64));
            velocity[16] = f64::NAN;
            let (mut sign, mut slope) = ([0.0; 18], [0.0; 18]);
            let mut sign_alone = [0.0; 18];
            width.run(|| {
                smooth_signs(&velocity, &eps, &mut sign, Some(&mut slope));
                smooth_signs(&velocity, &eps, &mut sign_alone, None);
            });
            for lane in 0..18 {
                let (s, ds) = smooth_sign(velocity[lane], eps[lane]);
                assert_eq!(sign[lane].to_bits(), s.to_bits(), "i = {i}, lane {lane}");
                assert_eq!(
                    sign_alone[lane].to_bits(),
                    s.to_bits(),
                    "i = {i}, lane {lane}"
                );
                assert_eq!(slope[lane].to_bits(), ds.to_bits(), "i = {i}, lane {lane}");
            }
        }
    }

    #[test]
    fn a_batch_at_the_baseline_is_the_one_at_a_time_values_bit_for_bit() {
        assert_batch_is_the_one_at_a_time_values_bit_for_bit(Width::Baseline);
    }

    #[test]
    fn a_batch_at_avx2_is_the_one_at_a_time_values_bit_for_bit() {
        if !Width::Avx2.runs_here() {
            eprintln!("this CPU has no AVX2: only the baseline arithmetic runs here");
            return;
        }
        assert_batch_is_the_one_at_a_time_values_bit_for_bit(Width::Avx2);
    }

    #[test]
    fn is_odd_and_saturates() {
        assert_eq!(smooth_sign(0.0, 1e-3).0, 0.0);
        assert_eq!(smooth_sign(1.0, 1e-3).0, 1.0);
        assert_eq!(smooth_sign(-1.0, 1e-3).0, -1.0);
        assert_eq!(smooth_sign(f64::INFINITY, 1e-3).0, 1.0);
        assert!(smooth_sign(f64::NAN, 1e-3).0.is_nan());
        let (a, b) = (smooth_sign(3e-4, 1e-3).0, smooth_sign(-3e-4, 1e-3).0);
        assert!((a + b).abs() < 1e-15);
    }
}
