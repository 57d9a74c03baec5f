//! The smooth sign `tanh(v/ε)` of docs/design.md §3 and its slope, shared by the spring
//! friction and the damper's Coulomb term.
//!
//! Computed as `1 − 2/(1 + e^{2x})`, which costs one `exp` instead of libm's `tanh` (the
//! plant evaluates it 36 times per integrator step). Its absolute error is below 1e-15
//! everywhere, which is what matters here: the result multiplies a force.

/// `(tanh(v/ε), d tanh(v/ε)/dv)`.
#[inline]
pub fn smooth_sign(velocity_m_s: f64, smoothing_m_s: f64) -> (f64, f64) {
    let s = smooth_sign_only(velocity_m_s, smoothing_m_s);
    (s, (1.0 - s * s) / smoothing_m_s)
}

/// `tanh(v/ε)` alone, bit for bit the first half of [`smooth_sign`] (for the
/// evaluations that need no slope).
#[inline]
pub fn smooth_sign_only(velocity_m_s: f64, smoothing_m_s: f64) -> f64 {
    let x = velocity_m_s / smoothing_m_s;
    if x > 20.0 {
        1.0
    } else if x < -20.0 {
        -1.0
    } else {
        1.0 - 2.0 / (1.0 + (2.0 * x).exp())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn is_odd_and_saturates() {
        assert_eq!(smooth_sign(0.0, 1e-3).0, 0.0);
        assert_eq!(smooth_sign(1.0, 1e-3).0, 1.0);
        assert_eq!(smooth_sign(-1.0, 1e-3).0, -1.0);
        let (a, b) = (smooth_sign(3e-4, 1e-3).0, smooth_sign(-3e-4, 1e-3).0);
        assert!((a + b).abs() < 1e-15);
    }
}
