//! The spiral-spring package of Eq. (1), with the smooth sign of docs/design.md §3.
//!
//! `F_s = p1·z⁵ + p2·z³ + p3·z + tanh(ż/ε)·(q1·P + q2)·|z|`, z the deflection (compression
//! positive). The `|z|` form equals Eq. (1) while the package is compressed and stays
//! dissipative if a large excitation drives it out of compression. The tangent stiffness
//! of Eq. (20) is [`SpiralSpring::tangent_stiffness_n_m`]; the plant's Jacobian and the
//! nonlinear skyhook law both use it, so the law sees exactly the stiffness the model has.

use crate::smooth::{smooth_sign, smooth_sign_only};
use skyloop_shared_types::config::SpringConfig;

/// One spring package (all 14 are equal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpiralSpring {
    /// p̂1, N/m⁵.
    pub p1_n_m5: f64,
    /// p̂2, N/m³.
    pub p2_n_m3: f64,
    /// p̂3, N/m.
    pub p3_n_m: f64,
    /// Friction coefficient q̂1·P + q̂2, N/m.
    pub friction_n_m: f64,
    /// ε of the smooth sign, m/s.
    pub smoothing_m_s: f64,
}

/// Force of a package and its partial derivatives at one operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringResponse {
    /// Force pushing body and wheel apart, N.
    pub force_n: f64,
    /// ∂F/∂z, N/m: the tangent stiffness of Eq. (20).
    pub stiffness_n_m: f64,
    /// ∂F/∂ż, N·s/m: the friction term's viscous slope near ż = 0.
    pub damping_n_s_m: f64,
}

impl SpiralSpring {
    /// From the validated configuration and the smoothing ε.
    pub fn new(config: &SpringConfig, smoothing_m_s: f64) -> Self {
        Self {
            p1_n_m5: config.p1_n_m5,
            p2_n_m3: config.p2_n_m3,
            p3_n_m: config.p3_n_m,
            friction_n_m: config.friction_n_m(),
            smoothing_m_s,
        }
    }

    /// The elastic part `p1 z⁵ + p2 z³ + p3 z`, N (Eq. 1 without friction).
    #[inline(always)]
    pub fn elastic_force_n(&self, deflection_m: f64) -> f64 {
        let z = deflection_m;
        let z2 = z * z;
        ((self.p1_n_m5 * z2 + self.p2_n_m3) * z2 + self.p3_n_m) * z
    }

    /// The elastic tangent `5 p1 z⁴ + 3 p2 z² + p3`, N/m.
    #[inline(always)]
    pub fn elastic_stiffness_n_m(&self, deflection_m: f64) -> f64 {
        let z2 = deflection_m * deflection_m;
        (5.0 * self.p1_n_m5 * z2 + 3.0 * self.p2_n_m3) * z2 + self.p3_n_m
    }

    /// Elastic potential energy stored at `deflection_m`, J (integral of the elastic force).
    pub fn elastic_energy_j(&self, deflection_m: f64) -> f64 {
        let z2 = deflection_m * deflection_m;
        ((self.p1_n_m5 / 6.0 * z2 + self.p2_n_m3 / 4.0) * z2 + self.p3_n_m / 2.0) * z2
    }

    /// Force and derivatives at deflection z and deflection rate ż (Eqs. 1 and 20).
    pub fn response(&self, deflection_m: f64, deflection_rate_m_s: f64) -> SpringResponse {
        let (s, ds) = smooth_sign(deflection_rate_m_s, self.smoothing_m_s);
        self.response_at_sign(deflection_m, s, ds)
    }

    /// [`SpiralSpring::response`] from the smooth sign `tanh(ż/ε)` and its slope
    /// `d tanh(ż/ε)/dż` (1/(m/s)) computed beforehand, e.g. in a batch
    /// ([`crate::smooth::smooth_signs`]); bit for bit the same.
    #[inline(always)]
    pub fn response_at_sign(
        &self,
        deflection_m: f64,
        sign: f64,
        sign_slope_s_m: f64,
    ) -> SpringResponse {
        let friction_scale = self.friction_n_m * deflection_m.abs();
        SpringResponse {
            force_n: self.elastic_force_n(deflection_m) + sign * friction_scale,
            // Eq. (20), with d|z|/dz = sign(z).
            stiffness_n_m: self.elastic_stiffness_n_m(deflection_m)
                + sign * self.friction_n_m * deflection_m.signum(),
            damping_n_s_m: sign_slope_s_m * friction_scale,
        }
    }

    /// The force alone of [`SpiralSpring::response`], bit for bit, N (Eq. 1).
    #[inline]
    pub fn force_n(&self, deflection_m: f64, deflection_rate_m_s: f64) -> f64 {
        let s = smooth_sign_only(deflection_rate_m_s, self.smoothing_m_s);
        self.force_at_sign_n(deflection_m, s)
    }

    /// [`SpiralSpring::force_n`] from the smooth sign `tanh(ż/ε)` computed beforehand,
    /// bit for bit the same, N (Eq. 1).
    #[inline(always)]
    pub fn force_at_sign_n(&self, deflection_m: f64, sign: f64) -> f64 {
        self.elastic_force_n(deflection_m) + sign * (self.friction_n_m * deflection_m.abs())
    }

    /// Tangent stiffness ∂F_s/∂z_w at the present deflection and rate, Eq. (20), N/m.
    pub fn tangent_stiffness_n_m(&self, deflection_m: f64, deflection_rate_m_s: f64) -> f64 {
        let (s, _) = smooth_sign(deflection_rate_m_s, self.smoothing_m_s);
        self.elastic_stiffness_n_m(deflection_m) + s * self.friction_n_m * deflection_m.signum()
    }

    /// The deflection at which the elastic force equals `force_n` (≥ 0), by Newton's method
    /// on the monotone polynomial.
    pub fn deflection_for_force_m(&self, force_n: f64) -> f64 {
        let mut z = force_n / self.p3_n_m;
        for _ in 0..100 {
            let step = (self.elastic_force_n(z) - force_n) / self.elastic_stiffness_n_m(z);
            z -= step;
            if step.abs() <= 1e-15 * z.abs().max(1e-12) {
                break;
            }
        }
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reference() -> SpiralSpring {
        SpiralSpring {
            p1_n_m5: 8.2e6,
            p2_n_m3: 2.45e5,
            p3_n_m: 7.42e4,
            friction_n_m: 1.5e3,
            smoothing_m_s: 1e-3,
        }
    }

    #[test]
    fn tangent_stiffness_matches_finite_difference_of_force() {
        let s = reference();
        for &(z, v) in &[(0.12, 0.0), (0.12, 0.01), (0.05, -0.2), (-0.01, 0.3)] {
            let h = 1e-7;
            let fd = (s.response(z + h, v).force_n - s.response(z - h, v).force_n) / (2.0 * h);
            let k = s.response(z, v).stiffness_n_m;
            assert!((fd - k).abs() < 1e-4 * k.abs(), "z={z} v={v}: {fd} vs {k}");
            assert_eq!(k, s.tangent_stiffness_n_m(z, v));
        }
    }

    #[test]
    fn friction_slope_matches_finite_difference_in_rate() {
        let s = reference();
        let (z, v, h) = (0.12, 2e-4, 1e-9);
        let fd = (s.response(z, v + h).force_n - s.response(z, v - h).force_n) / (2.0 * h);
        let c = s.response(z, v).damping_n_s_m;
        assert!((fd - c).abs() < 1e-5 * c, "{fd} vs {c}");
    }

    #[test]
    fn reference_static_deflection_and_tangent_match_design_values() {
        let s = reference();
        let z0 = s.deflection_for_force_m(13600.0 * 9.81 / 14.0);
        assert!((z0 - 0.1200).abs() < 5e-4, "z0 = {z0}");
        let k0 = s.elastic_stiffness_n_m(z0);
        assert!((k0 - 93_277.0).abs() < 100.0, "k0 = {k0}");
    }

    #[test]
    fn friction_opposes_deflection_rate_in_and_out_of_compression() {
        let s = reference();
        for z in [0.12, -0.05] {
            let loading = s.response(z, 0.1).force_n - s.elastic_force_n(z);
            let unloading = s.response(z, -0.1).force_n - s.elastic_force_n(z);
            assert!(loading > 0.0 && unloading < 0.0, "z={z}");
        }
    }
}
