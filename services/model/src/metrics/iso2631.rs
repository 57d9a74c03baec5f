//! ISO 2631-1 whole-body vibration frequency weightings Wk (vertical) and
//! Wd (horizontal), with a streaming digital weighting filter, weighted RMS
//! and vibration dose value (VDV).
//!
//! Ride comfort of the simulated 2S1 crew seat is judged on frequency-weighted
//! acceleration, so the simulator needs the ISO 2631-1 weightings both as an
//! analog reference (exact formula) and as a per-sample digital filter that can
//! run inside the integration loop without allocating.
//!
//! The analog weighting is the product of four stages (s = jω, ω_i = 2π f_i):
//!
//! * high pass `1/(1 + √2·ω1/s + (ω1/s)²)`,
//! * low pass `1/(1 + √2·s/ω2 + (s/ω2)²)`,
//! * transition `(1 + s/ω3)/(1 + s/(Q4·ω4) + (s/ω4)²)`,
//! * upward step `(ω5/ω6)²·(1 + s/(Q5·ω5) + (s/ω5)²)/(1 + s/(Q6·ω6) + (s/ω6)²)`
//!   (Wk only).
//!
//! The digital filter converts each stage separately with the bilinear
//! transform, pre-warped at that stage's characteristic frequency, and runs the
//! stages as a cascade of direct form II transposed biquads.

use super::RmsPeak;
use std::f64::consts::{PI, SQRT_2};

/// Maximum number of second-order stages of any weighting.
const MAX_STAGES: usize = 4;

/// Pre-warp frequencies are clamped below this fraction of the sample rate so
/// that `tan(π f / fs)` stays finite and well conditioned.
const MAX_PREWARP_FRACTION_OF_FS: f64 = 0.45;

/// ISO 2631-1 frequency weighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Weighting {
    /// Wk: vertical (z-axis) acceleration for comfort and health, seated.
    Wk,
    /// Wd: horizontal (x- and y-axis) acceleration, seated.
    Wd,
}

/// Parameters of one ISO 2631-1 weighting (ISO 2631-1:1997, table 3).
struct WeightingParameters {
    /// High-pass corner, Hz.
    f1_hz: f64,
    /// Low-pass corner, Hz.
    f2_hz: f64,
    /// Transition numerator corner, Hz.
    f3_hz: f64,
    /// Transition denominator corner, Hz.
    f4_hz: f64,
    /// Transition denominator quality factor.
    q4: f64,
    /// Upward step `(f5_hz, q5, f6_hz, q6)`, if the weighting has one.
    step: Option<(f64, f64, f64, f64)>,
}

impl Weighting {
    fn parameters(self) -> WeightingParameters {
        match self {
            Weighting::Wk => WeightingParameters {
                f1_hz: 0.4,
                f2_hz: 100.0,
                f3_hz: 12.5,
                f4_hz: 12.5,
                q4: 0.63,
                step: Some((2.37, 0.91, 3.35, 0.91)),
            },
            Weighting::Wd => WeightingParameters {
                f1_hz: 0.4,
                f2_hz: 100.0,
                f3_hz: 2.0,
                f4_hz: 2.0,
                q4: 0.63,
                step: None,
            },
        }
    }
}

/// Analog second-order section
/// `(b[0] + b[1]·s + b[2]·s²)/(a[0] + a[1]·s + a[2]·s²)` with the frequency at
/// which its bilinear transform is pre-warped.
#[derive(Clone, Copy, Debug)]
struct AnalogSection {
    /// Numerator coefficients of s⁰, s¹, s².
    b: [f64; 3],
    /// Denominator coefficients of s⁰, s¹, s².
    a: [f64; 3],
    /// Characteristic frequency used for pre-warping, Hz.
    prewarp_hz: f64,
}

impl AnalogSection {
    /// |H(jω)|.
    fn magnitude(&self, omega_rad_s: f64) -> f64 {
        let w2 = omega_rad_s * omega_rad_s;
        let num = (self.b[0] - self.b[2] * w2).hypot(self.b[1] * omega_rad_s);
        let den = (self.a[0] - self.a[2] * w2).hypot(self.a[1] * omega_rad_s);
        num / den
    }

    /// Bilinear transform with pre-warping at `prewarp_hz` (clamped below
    /// `0.45·fs`).
    fn to_digital(self, sample_rate_hz: f64) -> Biquad {
        let f_w_hz = self
            .prewarp_hz
            .min(MAX_PREWARP_FRACTION_OF_FS * sample_rate_hz);
        let omega_w = 2.0 * PI * f_w_hz;
        // s = k·(1 − z⁻¹)/(1 + z⁻¹), exact at ω_w.
        let k = omega_w / (PI * f_w_hz / sample_rate_hz).tan();
        let k2 = k * k;
        let z = |c: [f64; 3]| {
            [
                c[2] * k2 + c[1] * k + c[0],
                2.0 * (c[0] - c[2] * k2),
                c[2] * k2 - c[1] * k + c[0],
            ]
        };
        let bz = z(self.b);
        let az = z(self.a);
        let a0 = az[0];
        Biquad {
            b0: bz[0] / a0,
            b1: bz[1] / a0,
            b2: bz[2] / a0,
            a1: az[1] / a0,
            a2: az[2] / a0,
            s1: 0.0,
            s2: 0.0,
        }
    }
}

/// The analog stages of a weighting; only the first `count` entries are used.
fn analog_sections(weighting: Weighting) -> ([AnalogSection; MAX_STAGES], usize) {
    let p = weighting.parameters();
    let w = |f_hz: f64| 2.0 * PI * f_hz;
    let (w1, w2, w3, w4) = (w(p.f1_hz), w(p.f2_hz), w(p.f3_hz), w(p.f4_hz));
    let identity = AnalogSection {
        b: [1.0, 0.0, 0.0],
        a: [1.0, 0.0, 0.0],
        prewarp_hz: 1.0,
    };
    // Slots past `count` stay unused (the filter never runs them).
    let mut sections = [identity; MAX_STAGES];
    // High pass, multiplied through by (s/ω1)².
    sections[0] = AnalogSection {
        b: [0.0, 0.0, 1.0 / (w1 * w1)],
        a: [1.0, SQRT_2 / w1, 1.0 / (w1 * w1)],
        prewarp_hz: p.f1_hz,
    };
    // Low pass.
    sections[1] = AnalogSection {
        b: [1.0, 0.0, 0.0],
        a: [1.0, SQRT_2 / w2, 1.0 / (w2 * w2)],
        prewarp_hz: p.f2_hz,
    };
    // Transition: first-order numerator over second-order denominator.
    sections[2] = AnalogSection {
        b: [1.0, 1.0 / w3, 0.0],
        a: [1.0, 1.0 / (p.q4 * w4), 1.0 / (w4 * w4)],
        prewarp_hz: p.f4_hz,
    };
    let mut count = 3;
    if let Some((f5_hz, q5, f6_hz, q6)) = p.step {
        let (w5, w6) = (w(f5_hz), w(f6_hz));
        let gain = (w5 / w6) * (w5 / w6);
        sections[3] = AnalogSection {
            b: [gain, gain / (q5 * w5), gain / (w5 * w5)],
            a: [1.0, 1.0 / (q6 * w6), 1.0 / (w6 * w6)],
            // Geometric mean of the numerator and denominator corners.
            prewarp_hz: (f5_hz * f6_hz).sqrt(),
        };
        count = 4;
    }
    (sections, count)
}

/// Magnitude of the analog weighting at f_hz.
///
/// This is the exact ISO 2631-1 formula (band limiting included), e.g.
/// `|Wk(1 Hz)| ≈ 0.48`, `|Wk(5 Hz)| ≈ 1.04`.
pub fn analog_magnitude(weighting: Weighting, f_hz: f64) -> f64 {
    let (sections, count) = analog_sections(weighting);
    let omega_rad_s = 2.0 * PI * f_hz;
    sections[..count]
        .iter()
        .map(|s| s.magnitude(omega_rad_s))
        .product()
}

/// One direct form II transposed biquad
/// `(b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²)` with its state.
#[derive(Clone, Copy, Debug)]
struct Biquad {
    b0: f64,
    b1: f64,
    b2: f64,
    a1: f64,
    a2: f64,
    s1: f64,
    s2: f64,
}

impl Biquad {
    #[inline]
    fn process(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.s1;
        self.s1 = self.b1 * x - self.a1 * y + self.s2;
        self.s2 = self.b2 * x - self.a2 * y;
        y
    }

    /// |H(e^{jθ})|, θ = 2π f / fs.
    fn magnitude(&self, theta_rad: f64) -> f64 {
        let (s1, c1) = theta_rad.sin_cos();
        let (s2, c2) = (2.0 * theta_rad).sin_cos();
        let num = (self.b0 + self.b1 * c1 + self.b2 * c2).hypot(self.b1 * s1 + self.b2 * s2);
        let den = (1.0 + self.a1 * c1 + self.a2 * c2).hypot(self.a1 * s1 + self.a2 * s2);
        num / den
    }
}

/// Streaming digital filter: cascade of biquads, each stage converted from the
/// analog prototype by the bilinear transform with frequency pre-warping at
/// that stage's characteristic frequency (clamp pre-warp frequencies below
/// 0.45·fs). Construct once, then one call per sample, no allocation.
///
/// Characteristic frequencies: f1 (high pass), f2 (low pass), f4 (transition)
/// and √(f5·f6) (upward step). At 1 kHz sampling the digital magnitude agrees
/// with [`analog_magnitude`] within 2 % from 0.5 Hz to 80 Hz. Sample rates
/// below about 250 Hz clamp the 100 Hz low-pass pre-warp and bend the response
/// near the Nyquist frequency; the comfort band (0.5–20 Hz) is still close.
#[derive(Clone, Debug)]
pub struct WeightingFilter {
    stages: [Biquad; MAX_STAGES],
    stage_count: usize,
    sample_rate_hz: f64,
}

impl WeightingFilter {
    /// Builds the digital weighting filter for `sample_rate_hz`, in zero state.
    ///
    /// # Panics
    ///
    /// Panics if `sample_rate_hz` is not finite and positive.
    pub fn new(weighting: Weighting, sample_rate_hz: f64) -> Self {
        assert!(
            sample_rate_hz.is_finite() && sample_rate_hz > 0.0,
            "sample rate must be finite and positive, got {sample_rate_hz} Hz"
        );
        let (sections, stage_count) = analog_sections(weighting);
        let stages = sections.map(|s| s.to_digital(sample_rate_hz));
        Self {
            stages,
            stage_count,
            sample_rate_hz,
        }
    }

    /// Filters one acceleration sample (any unit) and returns the weighted
    /// sample in the same unit.
    #[inline]
    pub fn filter(&mut self, x: f64) -> f64 {
        self.stages[..self.stage_count]
            .iter_mut()
            .fold(x, |acc, stage| stage.process(acc))
    }

    /// Clears the filter state (as if freshly constructed).
    pub fn reset(&mut self) {
        for stage in &mut self.stages {
            stage.s1 = 0.0;
            stage.s2 = 0.0;
        }
    }

    /// Magnitude of the digital filter's frequency response at f_hz (evaluated
    /// on the unit circle from the coefficients).
    pub fn digital_magnitude(&self, f_hz: f64) -> f64 {
        let theta_rad = 2.0 * PI * f_hz / self.sample_rate_hz;
        self.stages[..self.stage_count]
            .iter()
            .map(|s| s.magnitude(theta_rad))
            .product()
    }

    /// Sample rate the filter was designed for, Hz.
    pub fn sample_rate_hz(&self) -> f64 {
        self.sample_rate_hz
    }
}

/// Accumulates a weighted signal sample by sample: weighted RMS and vibration
/// dose value.
///
/// Each pushed (unweighted) acceleration goes through a [`WeightingFilter`];
/// the running sums of a_w² and a_w⁴ give the weighted RMS and the VDV. The
/// filter starts at rest, so its start-up transient (a few seconds for the
/// 0.4 Hz high pass) is included in the totals.
#[derive(Clone, Debug)]
pub struct WeightedExposure {
    filter: WeightingFilter,
    sample_period_s: f64,
    /// RMS of a_w, m/s².
    weighted: RmsPeak,
    sum_fourth_m4_s8: f64,
}

impl WeightedExposure {
    /// Starts an empty exposure for samples arriving at `sample_rate_hz`.
    ///
    /// # Panics
    ///
    /// Panics if `sample_rate_hz` is not finite and positive.
    pub fn new(weighting: Weighting, sample_rate_hz: f64) -> Self {
        Self {
            filter: WeightingFilter::new(weighting, sample_rate_hz),
            sample_period_s: 1.0 / sample_rate_hz,
            weighted: RmsPeak::default(),
            sum_fourth_m4_s8: 0.0,
        }
    }

    /// Adds one unweighted acceleration sample, m/s².
    #[inline]
    pub fn push(&mut self, acceleration_m_s2: f64) {
        let a_w_m_s2 = self.filter.filter(acceleration_m_s2);
        self.weighted.push(a_w_m_s2);
        let sq = a_w_m_s2 * a_w_m_s2;
        self.sum_fourth_m4_s8 += sq * sq;
    }

    /// sqrt(mean(a_w²)), m/s²; 0 with no samples
    pub fn weighted_rms_m_s2(&self) -> f64 {
        self.weighted.rms()
    }

    /// VDV = (∫ a_w⁴ dt)^(1/4), m/s^1.75
    ///
    /// The integral is the rectangle sum `Σ a_w⁴·Δt`; 0 with no samples.
    pub fn vdv_m_s1_75(&self) -> f64 {
        (self.sum_fourth_m4_s8 * self.sample_period_s).powf(0.25)
    }

    /// Number of samples pushed so far.
    pub fn samples(&self) -> usize {
        self.weighted.count() as usize
    }

    /// Duration covered by the pushed samples, s.
    pub fn duration_s(&self) -> f64 {
        self.samples() as f64 * self.sample_period_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FS_HZ: f64 = 1000.0;

    /// Logarithmically spaced frequencies from `lo_hz` to `hi_hz` inclusive.
    fn log_sweep_hz(lo_hz: f64, hi_hz: f64, points: usize) -> impl Iterator<Item = f64> {
        (0..points).map(move |i| lo_hz * (hi_hz / lo_hz).powf(i as f64 / (points - 1) as f64))
    }

    fn sine_m_s2(amplitude_m_s2: f64, f_hz: f64, i: usize) -> f64 {
        amplitude_m_s2 * (2.0 * PI * f_hz * i as f64 / FS_HZ).sin()
    }

    #[test]
    fn digital_magnitude_matches_analog_within_two_percent_from_half_to_80_hz() {
        for weighting in [Weighting::Wk, Weighting::Wd] {
            let filter = WeightingFilter::new(weighting, FS_HZ);
            for f_hz in log_sweep_hz(0.5, 80.0, 200) {
                let analog = analog_magnitude(weighting, f_hz);
                let digital = filter.digital_magnitude(f_hz);
                let rel = (digital / analog - 1.0).abs();
                assert!(
                    rel < 0.02,
                    "{weighting:?} at {f_hz:.3} Hz: analog {analog}, digital {digital}"
                );
            }
        }
    }

    #[test]
    fn wk_analog_peak_is_between_4_and_8_hz_and_slightly_above_one() {
        let (peak_hz, peak) = log_sweep_hz(0.5, 20.0, 2000)
            .map(|f_hz| (f_hz, analog_magnitude(Weighting::Wk, f_hz)))
            .fold((0.0, 0.0), |best, p| if p.1 > best.1 { p } else { best });
        assert!((4.0..=8.0).contains(&peak_hz), "peak at {peak_hz} Hz");
        assert!(peak > 1.0 && peak < 1.1, "peak magnitude {peak}");
    }

    #[test]
    fn wk_analog_matches_iso_table_values() {
        // ISO 2631-1:1997 table 3 (band-limited Wk, factor / 1000).
        let table = [
            (0.5, 0.418),
            (1.0, 0.482),
            (2.0, 0.531),
            (4.0, 0.967),
            (5.0, 1.039),
            (8.0, 1.036),
            (10.0, 0.988),
            (16.0, 0.768),
        ];
        for (f_hz, expected) in table {
            let got = analog_magnitude(Weighting::Wk, f_hz);
            assert!(
                (got / expected - 1.0).abs() < 0.03,
                "|Wk({f_hz} Hz)| = {got}, table {expected}"
            );
        }
        let at_1_hz = analog_magnitude(Weighting::Wk, 1.0);
        assert!((0.48..=0.50).contains(&at_1_hz), "|Wk(1 Hz)| = {at_1_hz}");
    }

    #[test]
    fn wd_analog_is_flat_below_2_hz_and_falls_above() {
        // ISO 2631-1:1997 table 3 (band-limited Wd, factor / 1000).
        let table = [(1.0, 1.011), (2.0, 0.890), (4.0, 0.512), (8.0, 0.253)];
        for (f_hz, expected) in table {
            let got = analog_magnitude(Weighting::Wd, f_hz);
            assert!(
                (got / expected - 1.0).abs() < 0.03,
                "|Wd({f_hz} Hz)| = {got}, table {expected}"
            );
        }
    }

    #[test]
    fn weighted_rms_of_5_hz_sine_is_amplitude_over_root2_times_wk() {
        let amplitude_m_s2 = 2.0;
        let f_hz = 5.0;
        let settle = (5.0 * FS_HZ) as usize;
        let total = settle + (20.0 * FS_HZ) as usize;
        // Both exposures see identical first `settle` samples, so the
        // difference of their square sums is the settled 20 s alone.
        let mut short = WeightedExposure::new(Weighting::Wk, FS_HZ);
        let mut long = WeightedExposure::new(Weighting::Wk, FS_HZ);
        for i in 0..total {
            let a = sine_m_s2(amplitude_m_s2, f_hz, i);
            if i < settle {
                short.push(a);
            }
            long.push(a);
        }
        assert_eq!(long.samples(), total);
        let ms = |e: &WeightedExposure| e.weighted_rms_m_s2().powi(2) * e.samples() as f64;
        let settled_rms = ((ms(&long) - ms(&short)) / (total - settle) as f64).sqrt();
        let expected = amplitude_m_s2 / SQRT_2 * analog_magnitude(Weighting::Wk, f_hz);
        assert!(
            (settled_rms / expected - 1.0).abs() < 0.01,
            "settled rms {settled_rms}, expected {expected}"
        );
        // Transient included, 25 s total: still close.
        assert!((long.weighted_rms_m_s2() / expected - 1.0).abs() < 0.05);
    }

    #[test]
    fn vdv_of_constant_sine_matches_three_eighths_closed_form() {
        let amplitude_m_s2 = 1.5;
        let f_hz = 8.0;
        let settle = (5.0 * FS_HZ) as usize;
        let measured = (30.0 * FS_HZ) as usize;
        let mut short = WeightedExposure::new(Weighting::Wk, FS_HZ);
        let mut long = WeightedExposure::new(Weighting::Wk, FS_HZ);
        for i in 0..settle + measured {
            let a = sine_m_s2(amplitude_m_s2, f_hz, i);
            if i < settle {
                short.push(a);
            }
            long.push(a);
        }
        let settled_vdv = (long.vdv_m_s1_75().powi(4) - short.vdv_m_s1_75().powi(4)).powf(0.25);
        let duration_s = measured as f64 / FS_HZ;
        let a_w_m_s2 = amplitude_m_s2 * analog_magnitude(Weighting::Wk, f_hz);
        let expected = (a_w_m_s2.powi(4) * 3.0 * duration_s / 8.0).powf(0.25);
        assert!(
            (settled_vdv / expected - 1.0).abs() < 0.02,
            "vdv {settled_vdv}, expected {expected}"
        );
    }

    #[test]
    fn empty_exposure_reports_zero() {
        let e = WeightedExposure::new(Weighting::Wd, FS_HZ);
        assert_eq!(e.samples(), 0);
        assert_eq!(e.weighted_rms_m_s2(), 0.0);
        assert_eq!(e.vdv_m_s1_75(), 0.0);
        assert_eq!(e.duration_s(), 0.0);
    }

    #[test]
    fn reset_returns_filter_to_zero_state() {
        let mut fresh = WeightingFilter::new(Weighting::Wk, FS_HZ);
        let mut used = fresh.clone();
        for i in 0..3000 {
            used.filter(sine_m_s2(3.0, 2.0, i) + 1.0);
        }
        used.reset();
        // Zero input keeps a reset filter exactly at zero.
        assert_eq!(used.filter(0.0), 0.0);
        used.reset();
        for i in 0..2000 {
            let x = sine_m_s2(1.0, 7.0, i);
            assert_eq!(used.filter(x).to_bits(), fresh.filter(x).to_bits());
        }
    }

    #[test]
    fn filter_removes_constant_offset() {
        // The 0.4 Hz high pass blocks DC: a step settles back to zero.
        for weighting in [Weighting::Wk, Weighting::Wd] {
            let mut filter = WeightingFilter::new(weighting, FS_HZ);
            let mut y = 1.0;
            for _ in 0..(60.0 * FS_HZ) as usize {
                y = filter.filter(9.81);
            }
            assert!(y.abs() < 1e-6, "{weighting:?} step residue {y}");
        }
    }

    #[test]
    fn low_sample_rate_clamps_prewarp_and_stays_stable_and_accurate_in_band() {
        let fs_hz = 150.0;
        let mut filter = WeightingFilter::new(Weighting::Wk, fs_hz);
        assert!(filter.digital_magnitude(0.5 * fs_hz).is_finite());
        for f_hz in log_sweep_hz(0.5, 20.0, 50) {
            let rel = filter.digital_magnitude(f_hz) / analog_magnitude(Weighting::Wk, f_hz);
            assert!((rel - 1.0).abs() < 0.05, "{f_hz} Hz: ratio {rel}");
        }
        // Impulse response decays.
        let mut y = filter.filter(1.0);
        for _ in 0..(60.0 * fs_hz) as usize {
            y = filter.filter(0.0);
        }
        assert!(y.abs() < 1e-9, "impulse residue {y}");
    }

    #[test]
    fn digital_filter_gain_on_sine_matches_digital_magnitude() {
        let f_hz = 12.5;
        let mut filter = WeightingFilter::new(Weighting::Wd, FS_HZ);
        let mut peak = 0.0_f64;
        for i in 0..(20.0 * FS_HZ) as usize {
            let y = filter.filter(sine_m_s2(1.0, f_hz, i));
            if i > (10.0 * FS_HZ) as usize {
                peak = peak.max(y.abs());
            }
        }
        let expected = filter.digital_magnitude(f_hz);
        assert!(
            (peak / expected - 1.0).abs() < 0.005,
            "{peak} vs {expected}"
        );
    }
}
