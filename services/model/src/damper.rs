//! The MR damper: the Bingham model of Eqs. (2)–(4) with Table 1, and its inverse, Eq. (26)
//! as corrected in docs/design.md §4, followed by the semi-active clipping.
//!
//! Forward: `F = f_a(i)·tanh(v/ε) + f_c(i)·v`, v the relative velocity `ż_b − ż_u`
//! (extension positive); F acts as `−F` on the body and `+F` on the wheel.
//! Inverse: Eq. (26) picks the wrong root for v < 0; the model is odd in v, so it is solved
//! with magnitudes and the sign is restored by the clipping rule `F·v > 0`.

use crate::smooth::{smooth_sign, smooth_sign_only};
use skyloop_shared_types::config::BinghamConfig;

/// A quadratic in the coil current i, `i2·i² + i1·i + i0`: the form of f_a and f_c,
/// Eqs. (3)–(4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentQuadratic {
    /// Coefficient of i² (a1, c1).
    pub i2: f64,
    /// Coefficient of i (a2, c2).
    pub i1: f64,
    /// Constant term (a3, c3).
    pub i0: f64,
}

impl CurrentQuadratic {
    /// The value at `current_a`.
    pub fn at(&self, current_a: f64) -> f64 {
        (self.i2 * current_a + self.i1) * current_a + self.i0
    }
}

/// One MR damper (all four are equal). The coefficients are those of the configuration
/// ([`BinghamConfig`]), grouped by the function they make.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinghamDamper {
    /// f_a(i) = a1·i² + a2·i + a3, N (a1 N/A², a2 N/A, a3 N).
    pub coulomb_n: CurrentQuadratic,
    /// f_c(i) = c1·i² + c2·i + c3, N·s/m (c1 N·s/(m·A²), c2 N·s/(m·A), c3 N·s/m).
    pub viscous_n_s_m: CurrentQuadratic,
    /// ε of the smooth sign, m/s; also the dead band of the clipping rule.
    pub smoothing_m_s: f64,
}

/// Force of a damper and its slope at one operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamperResponse {
    /// Damper force F_t, N (positive in extension).
    pub force_n: f64,
    /// ∂F/∂v, N·s/m.
    pub damping_n_s_m: f64,
}

impl BinghamDamper {
    /// From the validated configuration and the smoothing ε.
    pub fn new(config: &BinghamConfig, smoothing_m_s: f64) -> Self {
        Self {
            coulomb_n: CurrentQuadratic {
                i2: config.a1_n_a2,
                i1: config.a2_n_a,
                i0: config.a3_n,
            },
            viscous_n_s_m: CurrentQuadratic {
                i2: config.c1_n_s_m_a2,
                i1: config.c2_n_s_m_a,
                i0: config.c3_n_s_m,
            },
            smoothing_m_s,
        }
    }

    /// Coulomb force f_a(i), Eq. (3), N.
    pub fn coulomb_force_n(&self, current_a: f64) -> f64 {
        self.coulomb_n.at(current_a)
    }

    /// Viscous coefficient f_c(i), Eq. (4), N·s/m.
    pub fn viscous_coefficient_n_s_m(&self, current_a: f64) -> f64 {
        self.viscous_n_s_m.at(current_a)
    }

    /// Force and slope at `current_a` and relative velocity `velocity_m_s`, Eq. (2) with the
    /// smooth sign.
    pub fn response(&self, current_a: f64, velocity_m_s: f64) -> DamperResponse {
        let (s, ds) = smooth_sign(velocity_m_s, self.smoothing_m_s);
        self.response_at_sign(current_a, velocity_m_s, s, ds)
    }

    /// [`BinghamDamper::response`] from the smooth sign `tanh(v/ε)` and its slope
    /// `d tanh(v/ε)/dv` (1/(m/s)) computed beforehand, e.g. in a batch
    /// ([`crate::smooth::smooth_signs`]); bit for bit the same.
    #[inline(always)]
    pub fn response_at_sign(
        &self,
        current_a: f64,
        velocity_m_s: f64,
        sign: f64,
        sign_slope_s_m: f64,
    ) -> DamperResponse {
        let fa = self.coulomb_force_n(current_a);
        let fc = self.viscous_coefficient_n_s_m(current_a);
        DamperResponse {
            force_n: fa * sign + fc * velocity_m_s,
            damping_n_s_m: fa * sign_slope_s_m + fc,
        }
    }

    /// The force alone of [`BinghamDamper::response`], bit for bit, N (Eq. 2).
    #[inline]
    pub fn force_n(&self, current_a: f64, velocity_m_s: f64) -> f64 {
        let s = smooth_sign_only(velocity_m_s, self.smoothing_m_s);
        self.force_at_sign_n(current_a, velocity_m_s, s)
    }

    /// [`BinghamDamper::force_n`] from the smooth sign `tanh(v/ε)` computed beforehand,
    /// bit for bit the same, N (Eq. 2).
    #[inline(always)]
    pub fn force_at_sign_n(&self, current_a: f64, velocity_m_s: f64, sign: f64) -> f64 {
        let fa = self.coulomb_force_n(current_a);
        let fc = self.viscous_coefficient_n_s_m(current_a);
        fa * sign + fc * velocity_m_s
    }

    /// Eq. (2) with the exact sign, N: the model the inverse inverts.
    pub fn bingham_force_n(&self, current_a: f64, velocity_m_s: f64) -> f64 {
        self.coulomb_force_n(current_a) * velocity_m_s.signum()
            + self.viscous_coefficient_n_s_m(current_a) * velocity_m_s
    }

    /// The current that makes the damper produce `desired_force_n` at `velocity_m_s`,
    /// Eq. (26) solved with magnitudes, then the semi-active clipping of docs/design.md §4:
    /// 1. `F·v ≤ 0` or `|v| < ε` → 0 A (a damper can only dissipate);
    /// 2. demand below the 0 A force (negative discriminant) → 0 A;
    /// 3. clamp to `[0, max_current_a]`.
    pub fn current_for_force_a(
        &self,
        desired_force_n: f64,
        velocity_m_s: f64,
        max_current_a: f64,
    ) -> f64 {
        let v = velocity_m_s.abs();
        if desired_force_n * velocity_m_s <= 0.0
            || v < self.smoothing_m_s
            || !desired_force_n.is_finite()
        {
            return 0.0;
        }
        // |F| = f_a(i) + f_c(i)·|v|, i.e. a·i² + b·i + c = 0 with the |F| moved into c.
        let (fa, fc) = (&self.coulomb_n, &self.viscous_n_s_m);
        let a = fa.i2 + fc.i2 * v;
        let b = fa.i1 + fc.i1 * v;
        let c = fa.i0 + fc.i0 * v - desired_force_n.abs();
        let current = if a.abs() < 1e-12 {
            // Degenerate (linear in i): b·i + c = 0.
            if b.abs() < 1e-12 {
                0.0
            } else {
                -c / b
            }
        } else {
            let discriminant = b * b - 4.0 * a * c;
            if discriminant < 0.0 {
                return 0.0;
            }
            (-b + discriminant.sqrt()) / (2.0 * a)
        };
        if current.is_nan() {
            return 0.0;
        }
        current.clamp(0.0, max_current_a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table1() -> BinghamDamper {
        BinghamDamper {
            coulomb_n: CurrentQuadratic {
                i2: 3898.0,
                i1: -110.84,
                i0: 34.5,
            },
            viscous_n_s_m: CurrentQuadratic {
                i2: 9780.0,
                i1: -773.54,
                i0: 902.76,
            },
            smoothing_m_s: 1e-3,
        }
    }

    #[test]
    fn design_check_value_holds_for_both_signs() {
        let d = table1();
        assert!((d.current_for_force_a(1000.0, 0.1, 2.0) - 0.4434).abs() < 1e-4);
        assert!((d.current_for_force_a(-1000.0, -0.1, 2.0) - 0.4434).abs() < 1e-4);
    }

    #[test]
    fn inverse_round_trips_through_the_forward_model_for_both_signs() {
        let d = table1();
        for &v in &[0.02, 0.1, 0.5, -0.02, -0.1, -0.5] {
            for &i in &[0.1, 0.5, 1.0, 1.9] {
                let f = d.bingham_force_n(i, v);
                let back = d.current_for_force_a(f, v, 2.0);
                assert!((back - i).abs() < 1e-9, "v={v} i={i}: {back}");
            }
        }
    }

    #[test]
    fn a_damper_that_would_have_to_push_gets_zero_current() {
        let d = table1();
        assert_eq!(d.current_for_force_a(1000.0, -0.1, 2.0), 0.0);
        assert_eq!(d.current_for_force_a(-1000.0, 0.1, 2.0), 0.0);
        assert_eq!(d.current_for_force_a(0.0, 0.1, 2.0), 0.0);
    }

    #[test]
    fn velocity_inside_the_dead_band_gets_zero_current() {
        assert_eq!(table1().current_for_force_a(1000.0, 5e-4, 2.0), 0.0);
    }

    #[test]
    fn demand_below_the_zero_current_force_gets_zero_current() {
        let d = table1();
        let f0 = d.bingham_force_n(0.0, 0.1);
        // Well below the 0 A force the discriminant is negative.
        assert_eq!(d.current_for_force_a(0.5 * f0, 0.1, 2.0), 0.0);
    }

    #[test]
    fn demand_above_the_range_is_clamped_to_max_current() {
        let d = table1();
        assert_eq!(d.current_for_force_a(1e6, 0.1, 2.0), 2.0);
        assert_eq!(d.current_for_force_a(1e6, 0.1, 1.2), 1.2);
    }

    #[test]
    fn non_finite_demand_gets_zero_current() {
        assert_eq!(table1().current_for_force_a(f64::NAN, 0.1, 2.0), 0.0);
    }

    #[test]
    fn damping_slope_matches_finite_difference() {
        let d = table1();
        let (i, v, h) = (1.5, 3e-4, 1e-9);
        let fd = (d.response(i, v + h).force_n - d.response(i, v - h).force_n) / (2.0 * h);
        let c = d.response(i, v).damping_n_s_m;
        assert!((fd - c).abs() < 1e-5 * c, "{fd} vs {c}");
    }
}
