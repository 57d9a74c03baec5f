//! Seeded ISO 8608 random road profile, synthesised by harmonic superposition
//! and precomputed on a grid for fast cubic Hermite lookup.
//!
//! The 2S1 suspension simulator drives every road wheel over the same
//! stochastic profile, so it needs a reproducible (seeded) road with the
//! ISO 8608 displacement PSD and a cheap, allocation-free way to evaluate the
//! height and its slope at any distance inside the integrator.
//!
//! ISO 8608 displacement PSD: `G_d(n) = G_d(n0)·(n/n0)^−2` with
//! `n0 = 0.1 cycle/m`. Typical `G_d(n0)` (geometric mean of each class):
//!
//! | class | G_d(n0), m³ |
//! |-------|-------------|
//! | A     | 16e-6       |
//! | B     | 64e-6       |
//! | C     | 256e-6      |
//! | D     | 1024e-6     |
//! | E     | 4096e-6     |
//!
//! Synthesis: `N` components at equally spaced spatial frequencies
//! `n_k = n_min + (k + 0.5)·Δn`, `Δn = (n_max − n_min)/N`, amplitudes
//! `sqrt(2·∫_bin G_d dn)` (the exact variance of each bin) and phases uniform in `[0, 2π)` drawn from SplitMix64.
//! The height is `h(x) = Σ a_k·cos(2π n_k x + φ_k) − h_raw(0)`.

use crate::random::SplitMix64;
use std::f64::consts::PI;

/// ISO 8608 reference spatial frequency n0, cycle/m.
pub const REFERENCE_CYCLES_PER_M: f64 = 0.1;

/// Nodes between exact re-evaluations of each component's phasor while the
/// grid is filled by rotation (keeps rounding drift far below 1e-12).
const REANCHOR_NODES: usize = 256;

/// Phase uniform in `[0, 2π)`.
fn next_phase_rad(rng: &mut SplitMix64) -> f64 {
    rng.next_unit() * (2.0 * PI)
}

/// One harmonic `amplitude_m·cos(wavenumber_rad_per_m·x + phase_rad)`.
#[derive(Clone, Copy, Debug)]
struct Component {
    amplitude_m: f64,
    wavenumber_rad_per_m: f64,
    phase_rad: f64,
}

/// Draws the harmonic components; shared by the grid fill and the tests'
/// direct evaluation.
fn synthesise_components(
    psd_at_n0_m3: f64,
    min_cycles_per_m: f64,
    max_cycles_per_m: f64,
    components: usize,
    seed: u64,
) -> Vec<Component> {
    let mut rng = SplitMix64::new(seed);
    let delta_cycles_per_m = (max_cycles_per_m - min_cycles_per_m) / components as f64;
    (0..components)
        .map(|k| {
            let n_cycles_per_m = min_cycles_per_m + (k as f64 + 0.5) * delta_cycles_per_m;
            // Each component carries the exact variance of its bin, ∫ G_d dn, so that the
            // n⁻² slope inside a bin does not bias the total (midpoint sampling of G_d
            // loses ≈ 10 % at the low end of the band).
            let n_lo = min_cycles_per_m + k as f64 * delta_cycles_per_m;
            let n_hi = n_lo + delta_cycles_per_m;
            let bin_variance_m2 = psd_at_n0_m3
                * REFERENCE_CYCLES_PER_M
                * REFERENCE_CYCLES_PER_M
                * (1.0 / n_lo - 1.0 / n_hi);
            Component {
                amplitude_m: (2.0 * bin_variance_m2).sqrt(),
                wavenumber_rad_per_m: 2.0 * PI * n_cycles_per_m,
                phase_rad: next_phase_rad(&mut rng),
            }
        })
        .collect()
}

/// ISO 8608 displacement PSD `G_d(n) = G_d(n0)·(n/n0)^−2`, m³.
pub fn displacement_psd_m3(psd_at_n0_m3: f64, n_cycles_per_m: f64) -> f64 {
    let ratio = n_cycles_per_m / REFERENCE_CYCLES_PER_M;
    psd_at_n0_m3 / (ratio * ratio)
}

/// Seeded ISO 8608 random road profile precomputed on a uniform grid.
///
/// Height and exact analytic slope are stored at every node of a grid covering
/// `[0, length_m]`; between nodes the profile is the cubic Hermite polynomial
/// through the node values and slopes, so height and slope are continuous and
/// consistent (the returned slope is the derivative of the returned height).
///
/// * The profile is shifted by a constant so that the height at `x = 0` is
///   exactly 0 (this changes nothing in the PSD above n = 0). The road still
///   starts with a non-zero slope and roughness, so callers should blend it in
///   (e.g. ramp its amplitude over the first metres) if a smooth start is
///   wanted.
/// * Outside the grid the profile is clamped: for `x_m <= 0` it is
///   `(0.0, 0.0)`, for `x_m >= length_m` it is `(height at length_m, 0.0)`.
///   A NaN distance gives NaN.
#[derive(Clone, Debug)]
pub struct RandomProfile {
    /// `[height_m, slope]` at nodes `i·spacing_m`, `i = 0..=intervals`.
    nodes: Vec<[f64; 2]>,
    spacing_m: f64,
    inv_spacing_per_m: f64,
    length_m: f64,
    band_variance_m2: f64,
    synthesised_variance_m2: f64,
}

impl RandomProfile {
    /// psd_at_n0_m3: G_d(n0); frequencies in cycle/m; length_m: road length to precompute; seed: u64.
    ///
    /// `components` harmonics are placed at `n_k = n_min + (k + 0.5)·Δn`. The
    /// grid spacing is `grid_m` shrunk slightly, if needed, so that a whole
    /// number of intervals spans exactly `length_m`. A spacing of about 1/30 of
    /// the shortest wavelength (`1/max_cycles_per_m`) keeps the interpolation
    /// error near 1e-6 of the height RMS; 0.01 m suits `max_cycles_per_m ≈ 3`.
    /// Memory is two `f64` per node (16 bytes per `grid_m`).
    ///
    /// # Panics
    ///
    /// Panics if `psd_at_n0_m3` is negative or not finite, unless
    /// `0 <= min_cycles_per_m < max_cycles_per_m` (finite), if `components` is
    /// 0, or if `length_m` or `grid_m` is not finite and positive.
    pub fn generate(
        psd_at_n0_m3: f64,
        min_cycles_per_m: f64,
        max_cycles_per_m: f64,
        components: usize,
        length_m: f64,
        grid_m: f64,
        seed: u64,
    ) -> Self {
        assert!(
            psd_at_n0_m3.is_finite() && psd_at_n0_m3 >= 0.0,
            "G_d(n0) must be finite and non-negative, got {psd_at_n0_m3} m³"
        );
        assert!(
            min_cycles_per_m >= 0.0
                && max_cycles_per_m.is_finite()
                && min_cycles_per_m < max_cycles_per_m,
            "need 0 <= min < max spatial frequency, got {min_cycles_per_m}..{max_cycles_per_m} cycle/m"
        );
        assert!(components > 0, "need at least one component");
        assert!(
            length_m.is_finite() && length_m > 0.0,
            "road length must be finite and positive, got {length_m} m"
        );
        assert!(
            grid_m.is_finite() && grid_m > 0.0,
            "grid spacing must be finite and positive, got {grid_m} m"
        );

        let harmonics = synthesise_components(
            psd_at_n0_m3,
            min_cycles_per_m,
            max_cycles_per_m,
            components,
            seed,
        );
        let intervals = ((length_m / grid_m).ceil() as usize).max(1);
        let spacing_m = length_m / intervals as f64;
        let mut nodes = vec![[0.0_f64; 2]; intervals + 1];

        // Fill block by block; inside a block each component's phasor is
        // advanced by an exact rotation of κ·spacing per node.
        let mut block_start = 0;
        while block_start < nodes.len() {
            let block = &mut nodes[block_start..(block_start + REANCHOR_NODES).min(intervals + 1)];
            let x0_m = block_start as f64 * spacing_m;
            for c in &harmonics {
                let (mut sin, mut cos) = (c.wavenumber_rad_per_m * x0_m + c.phase_rad).sin_cos();
                let (step_sin, step_cos) = (c.wavenumber_rad_per_m * spacing_m).sin_cos();
                let slope_amplitude = c.amplitude_m * c.wavenumber_rad_per_m;
                for node in block.iter_mut() {
                    node[0] += c.amplitude_m * cos;
                    node[1] -= slope_amplitude * sin;
                    let next_sin = sin * step_cos + cos * step_sin;
                    cos = cos * step_cos - sin * step_sin;
                    sin = next_sin;
                }
            }
            block_start += REANCHOR_NODES;
        }
        let offset_m = nodes[0][0];
        for node in &mut nodes {
            node[0] -= offset_m;
        }

        let c = psd_at_n0_m3 * REFERENCE_CYCLES_PER_M * REFERENCE_CYCLES_PER_M;
        let band_variance_m2 = if min_cycles_per_m > 0.0 {
            c * (1.0 / min_cycles_per_m - 1.0 / max_cycles_per_m)
        } else {
            f64::INFINITY
        };
        let synthesised_variance_m2 = harmonics
            .iter()
            .map(|h| 0.5 * h.amplitude_m * h.amplitude_m)
            .sum();

        Self {
            nodes,
            spacing_m,
            inv_spacing_per_m: 1.0 / spacing_m,
            length_m,
            band_variance_m2,
            synthesised_variance_m2,
        }
    }

    /// Height (m) and slope (m/m) at distance x_m along the road. No allocation.
    ///
    /// Clamped outside `[0, length_m]` (end height, slope 0); see the type
    /// documentation.
    #[inline]
    pub fn height_and_slope(&self, x_m: f64) -> (f64, f64) {
        if x_m <= 0.0 {
            return (self.nodes[0][0], 0.0);
        }
        let last = self.nodes.len() - 1;
        if x_m >= self.length_m {
            return (self.nodes[last][0], 0.0);
        }
        let u = x_m * self.inv_spacing_per_m;
        // NaN casts to 0 and then propagates through `t`.
        let i = (u as usize).min(last - 1);
        let t = u - i as f64;
        let [y0, m0] = self.nodes[i];
        let [y1, m1] = self.nodes[i + 1];
        let h = self.spacing_m;
        let t2 = t * t;
        let t3 = t2 * t;
        let height_m = (2.0 * t3 - 3.0 * t2 + 1.0) * y0
            + (t3 - 2.0 * t2 + t) * h * m0
            + (3.0 * t2 - 2.0 * t3) * y1
            + (t3 - t2) * h * m1;
        let slope = (6.0 * (t2 - t) * (y0 - y1)) * self.inv_spacing_per_m
            + (3.0 * t2 - 4.0 * t + 1.0) * m0
            + (3.0 * t2 - 2.0 * t) * m1;
        (height_m, slope)
    }

    /// Theoretical variance of the height over the band, ∫ G_d dn, m².
    ///
    /// `G_d(n0)·n0²·(1/n_min − 1/n_max)`; infinite if `n_min = 0`. The finite
    /// sum of components approximates this integral by the midpoint rule, which
    /// under-estimates it when the lowest bin is wide compared with `n_min`
    /// (see [`RandomProfile::synthesised_variance_m2`]).
    pub fn band_variance_m2(&self) -> f64 {
        self.band_variance_m2
    }

    /// Variance actually synthesised, `Σ a_k²/2 = Σ G_d(n_k)·Δn`, m².
    pub fn synthesised_variance_m2(&self) -> f64 {
        self.synthesised_variance_m2
    }

    /// Length of road covered by the grid, m.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// Actual grid spacing (at most the requested `grid_m`), m.
    pub fn grid_spacing_m(&self) -> f64 {
        self.spacing_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CLASS_C_M3: f64 = 256e-6;
    const N_MIN: f64 = 0.011;
    const N_MAX: f64 = 2.83;

    fn class_c(length_m: f64, components: usize, seed: u64) -> RandomProfile {
        RandomProfile::generate(CLASS_C_M3, N_MIN, N_MAX, components, length_m, 0.01, seed)
    }

    /// Direct sum of sines with the same components and offset as the grid.
    fn direct_height_and_slope(components: &[Component], x_m: f64) -> (f64, f64) {
        let raw = |x: f64| {
            components.iter().fold((0.0, 0.0), |(h, s), c| {
                let (sin, cos) = (c.wavenumber_rad_per_m * x + c.phase_rad).sin_cos();
                (
                    h + c.amplitude_m * cos,
                    s - c.amplitude_m * c.wavenumber_rad_per_m * sin,
                )
            })
        };
        let (h, s) = raw(x_m);
        (h - raw(0.0).0, s)
    }

    fn samples_m(profile: &RandomProfile, step_m: f64) -> Vec<f64> {
        let n = (profile.length_m() / step_m) as usize;
        (0..n)
            .map(|i| profile.height_and_slope(i as f64 * step_m).0)
            .collect()
    }

    fn variance(xs: &[f64]) -> f64 {
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / xs.len() as f64
    }

    #[test]
    fn phases_are_in_zero_to_two_pi() {
        let mut rng = SplitMix64::new(42);
        for _ in 0..10_000 {
            let p = next_phase_rad(&mut rng);
            assert!((0.0..2.0 * PI).contains(&p));
        }
    }

    #[test]
    fn same_seed_gives_bit_identical_heights() {
        let a = class_c(200.0, 100, 7);
        let b = class_c(200.0, 100, 7);
        for i in 0..5000 {
            let x_m = i as f64 * 0.0373;
            let (ha, sa) = a.height_and_slope(x_m);
            let (hb, sb) = b.height_and_slope(x_m);
            assert_eq!(ha.to_bits(), hb.to_bits());
            assert_eq!(sa.to_bits(), sb.to_bits());
        }
    }

    #[test]
    fn different_seeds_give_different_profiles() {
        let a = samples_m(&class_c(200.0, 100, 1), 0.1);
        let b = samples_m(&class_c(200.0, 100, 2), 0.1);
        let rms_diff =
            (a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
        assert!(rms_diff > 0.1 * variance(&a).sqrt(), "rms diff {rms_diff}");
    }

    #[test]
    fn height_is_zero_at_start_and_clamped_outside_grid() {
        let p = class_c(50.0, 100, 3);
        assert_eq!(p.height_and_slope(0.0).0, 0.0);
        assert_eq!(p.height_and_slope(-5.0), (0.0, 0.0));
        let (end_m, _) = p.height_and_slope(p.length_m() - 1e-12);
        let (after_m, after_slope) = p.height_and_slope(p.length_m() + 3.0);
        assert!((after_m - end_m).abs() < 1e-9);
        assert_eq!(after_slope, 0.0);
        assert_eq!(p.length_m(), 50.0);
        assert!(p.grid_spacing_m() <= 0.01);
        assert!(p.height_and_slope(f64::NAN).0.is_nan());
    }

    #[test]
    fn sample_variance_of_long_class_c_road_is_near_band_variance() {
        let p = class_c(2000.0, 200, 11);
        let var_m2 = variance(&samples_m(&p, 0.05));
        let band = p.band_variance_m2();
        let expected_band = CLASS_C_M3 * 0.01 * (1.0 / N_MIN - 1.0 / N_MAX);
        assert!((band / expected_band - 1.0).abs() < 1e-12);
        assert!(
            (var_m2 / band - 1.0).abs() < 0.15,
            "sample variance {var_m2}, band variance {band}"
        );
        // Against the variance actually synthesised the match is much closer.
        let synth = p.synthesised_variance_m2();
        assert!(
            (var_m2 / synth - 1.0).abs() < 0.05,
            "sample {var_m2}, synthesised {synth}"
        );
    }

    #[test]
    fn hermite_height_and_slope_match_direct_sum_between_nodes() {
        let seed = 5;
        let p = class_c(300.0, 200, seed);
        let components = synthesise_components(CLASS_C_M3, N_MIN, N_MAX, 200, seed);
        let height_scale_m = p.band_variance_m2().sqrt();
        let slope_scale = 2.0 * PI * (CLASS_C_M3 * 0.01 * (N_MAX - N_MIN)).sqrt();
        for i in 0..2000 {
            // Off-grid points, including interval midpoints (worst case).
            let x_m = 0.005 + i as f64 * 0.1497;
            let (h, s) = p.height_and_slope(x_m);
            let (hd, sd) = direct_height_and_slope(&components, x_m);
            assert!(
                (h - hd).abs() < 1e-6 * height_scale_m,
                "x {x_m}: {h} vs {hd}"
            );
            assert!(
                (s - sd).abs() < 1e-4 * slope_scale,
                "x {x_m}: slope {s} vs {sd}"
            );
        }
    }

    #[test]
    fn slope_matches_finite_difference_of_height() {
        let p = class_c(100.0, 200, 9);
        let dx_m = 1e-5;
        for i in 1..3000 {
            let x_m = i as f64 * 0.0331;
            let (_, s) = p.height_and_slope(x_m);
            let fd = (p.height_and_slope(x_m + dx_m).0 - p.height_and_slope(x_m - dx_m).0)
                / (2.0 * dx_m);
            assert!((s - fd).abs() < 1e-6, "x {x_m}: slope {s}, fd {fd}");
        }
    }

    #[test]
    fn slope_variance_is_white_noise_level_of_n_minus_2_psd() {
        // G_d ∝ n⁻² makes the slope PSD flat: (2π)²·G_d(n0)·n0², so the slope
        // variance is that level times the bandwidth.
        let p = class_c(1000.0, 400, 21);
        let slopes: Vec<f64> = (0..100_000)
            .map(|i| p.height_and_slope(i as f64 * 0.01).1)
            .collect();
        let expected = (2.0 * PI).powi(2) * CLASS_C_M3 * 0.01 * (N_MAX - N_MIN);
        let got = variance(&slopes);
        assert!((got / expected - 1.0).abs() < 0.05, "{got} vs {expected}");
    }

    /// One-sided periodogram band variance `(2/N²)·Σ|X_m|²` over DFT bins whose
    /// frequency `m/L` lies in `[lo, hi)`.
    fn dft_band_variance_m2(xs: &[f64], step_m: f64, lo: f64, hi: f64) -> f64 {
        let n = xs.len();
        let length_m = n as f64 * step_m;
        let mean = xs.iter().sum::<f64>() / n as f64;
        let m_lo = (lo * length_m).ceil() as usize;
        let m_hi = (hi * length_m).ceil() as usize;
        let mut total = 0.0;
        for m in m_lo..m_hi {
            let (step_sin, step_cos) = (-2.0 * PI * m as f64 / n as f64).sin_cos();
            let (mut sin, mut cos) = (0.0_f64, 1.0_f64);
            let (mut re, mut im) = (0.0, 0.0);
            for (i, x) in xs.iter().enumerate() {
                if i % 512 == 0 {
                    (sin, cos) = (-2.0 * PI * (m * i % n) as f64 / n as f64).sin_cos();
                }
                re += (x - mean) * cos;
                im += (x - mean) * sin;
                let next_sin = sin * step_cos + cos * step_sin;
                cos = cos * step_cos - sin * step_sin;
                sin = next_sin;
            }
            total += re * re + im * im;
        }
        2.0 * total / (n as f64 * n as f64)
    }

    #[test]
    fn octave_band_variances_follow_n_minus_2() {
        let components = 200;
        let p = class_c(2000.0, components, 33);
        let step_m = 0.1;
        let xs = samples_m(&p, step_m);
        // Band edges on component-bin edges so each band holds whole bins.
        let dn = (N_MAX - N_MIN) / components as f64;
        let edge = |target: f64| N_MIN + ((target - N_MIN) / dn).round() * dn;
        let (a_lo, a_hi) = (edge(0.1), edge(0.2));
        let (b_lo, b_hi) = (edge(0.4), edge(0.8));
        let measured = dft_band_variance_m2(&xs, step_m, a_lo, a_hi)
            / dft_band_variance_m2(&xs, step_m, b_lo, b_hi);
        // ∫ n⁻² dn ratio for the same edges (≈ 4 for true octaves).
        let theory = (1.0 / a_lo - 1.0 / a_hi) / (1.0 / b_lo - 1.0 / b_hi);
        assert!(
            (measured / theory - 1.0).abs() < 0.25,
            "band ratio {measured}, n^-2 predicts {theory}"
        );
        assert!((theory / 4.0 - 1.0).abs() < 0.2);
    }

    #[test]
    fn psd_law_scales_with_inverse_square_of_frequency() {
        assert!((displacement_psd_m3(CLASS_C_M3, 0.1) - CLASS_C_M3).abs() < 1e-18);
        assert!((displacement_psd_m3(CLASS_C_M3, 0.2) - CLASS_C_M3 / 4.0).abs() < 1e-18);
        assert!((displacement_psd_m3(CLASS_C_M3, 0.05) - CLASS_C_M3 * 4.0).abs() < 1e-18);
    }
}
