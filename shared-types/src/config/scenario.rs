//! Schema of a scenario (`configs/scenarios/*.ron`): what the road does to the wheels and
//! for how long. The paper's experiments (steps, the bump of Tables 2–4, the sine sweeps
//! of Section 4) and a seeded ISO 8608 random road are the variants of [`RoadConfig`].

use super::error::Validator;
use super::LoadableConfig;
use crate::stations::Side;
use serde::{Deserialize, Serialize};

/// One scenario: a road excitation applied for a duration, starting from rest at static
/// equilibrium.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Short name, used in file names and reports.
    pub name: String,
    /// One sentence for reports.
    pub description: String,
    /// Simulated time, s, in (0, 3600]; the run has `duration_s / tick` samples.
    pub duration_s: f64,
    /// The excitation.
    pub road: RoadConfig,
}

/// The road excitation of the 14 wheels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RoadConfig {
    /// A flat road: the vehicle stays at rest.
    Flat,
    /// Smoothed steps under whole axles or sides (Figs. 8–10).
    Step(StepRoad),
    /// A triangular bump driven over at constant speed (Tables 2–4).
    Bump(BumpRoad),
    /// Sinusoidal excitation of chosen axles (Section 4, Eq. 29).
    Sine(SineRoad),
    /// ISO 8608 random road at constant speed (beyond the paper).
    Iso8608(Iso8608Road),
}

/// Which wheels a step moves, and in which direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StepPattern {
    /// All 14 wheels up by the amplitude (Fig. 8).
    Heave,
    /// Axle 1 up, axle 7 down (Fig. 9).
    Pitch,
    /// Left track up, right track down (Fig. 10).
    Roll,
}

/// A step of the road under the wheels, smoothed by a raised cosine of length `rise_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRoad {
    /// Which wheels move.
    pub pattern: StepPattern,
    /// Height of the step, m, |a| ≤ 1.
    pub amplitude_m: f64,
    /// Time the step begins, s, ≥ 0.
    pub start_s: f64,
    /// Duration of the raised-cosine rise, s, in (0, 1].
    pub rise_s: f64,
}

/// A symmetric triangular bump on one track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpRoad {
    /// The track that meets the bump.
    pub side: Side,
    /// Length of the bump's base along the road, m, > 0.
    pub base_m: f64,
    /// Height of the apex, m, > 0.
    pub height_m: f64,
    /// Vehicle speed, m/s, in (0, 50].
    pub speed_m_s: f64,
    /// Time at which the bump's leading edge reaches axle 1, s, ≥ 0.
    pub leading_edge_at_axle1_s: f64,
}

/// The five sine excitation cases of Section 4.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SineCase {
    /// Both wheels of axle 1 in phase.
    FrontAxle,
    /// Axle 1, the right wheel π/2 later than the left: `w_r1 = A·sin(ωt − π/2)`.
    FrontAxleRightLate,
    /// Both wheels of axle 4 in phase.
    MiddleAxle,
    /// Both wheels of axle 7 in phase.
    RearAxle,
    /// Axles 1 and 7 a quarter period apart, the front delayed relative to the rear as in
    /// the caption of Fig. 15: `w_1 = A·sin(ωt)`, `w_7 = A·sin(ωt + π/2)`.
    FrontRearQuarter,
}

impl SineCase {
    /// All five, in the order of Figs. 11–15.
    pub const ALL: [SineCase; 5] = [
        SineCase::FrontAxle,
        SineCase::FrontAxleRightLate,
        SineCase::MiddleAxle,
        SineCase::RearAxle,
        SineCase::FrontRearQuarter,
    ];

    /// Kebab-case name for files and JSON.
    pub fn name(self) -> &'static str {
        match self {
            SineCase::FrontAxle => "front-axle",
            SineCase::FrontAxleRightLate => "front-axle-right-late",
            SineCase::MiddleAxle => "middle-axle",
            SineCase::RearAxle => "rear-axle",
            SineCase::FrontRearQuarter => "front-rear-quarter",
        }
    }

    /// The figure of the paper that shows this case.
    pub fn paper_figure(self) -> u32 {
        match self {
            SineCase::FrontAxle => 11,
            SineCase::FrontAxleRightLate => 12,
            SineCase::MiddleAxle => 13,
            SineCase::RearAxle => 14,
            SineCase::FrontRearQuarter => 15,
        }
    }
}

/// Sine excitation of some wheels; also the transmissibility sweep that `skyloop paper`
/// runs over all five cases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineRoad {
    /// Which wheels, in which phase.
    pub case: SineCase,
    /// Amplitude A, m, in (0, 1].
    pub amplitude_m: f64,
    /// Excitation frequency for a single run, Hz, in (0, 100].
    pub frequency_hz: f64,
    /// The amplitude rises by a raised cosine over this many periods, ≥ 0.
    pub ramp_periods: f64,
    /// Transmissibility sweep.
    pub sweep: SweepConfig,
}

/// How a transmissibility curve (Eq. 29) is measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// Lowest frequency, Hz, > 0.
    pub min_hz: f64,
    /// Highest frequency, Hz, > `min_hz`.
    pub max_hz: f64,
    /// Number of frequencies, logarithmically spaced, in [2, 1000].
    pub count: u32,
    /// Simulated time before the first measuring window, s, ≥ 0.
    pub settle_s: f64,
    /// Shortest measuring window, s, > 0 (rounded up to whole periods).
    pub window_s: f64,
    /// Steady state is declared when two successive windows agree within this, dB, > 0.
    pub tolerance_db: f64,
    /// Give up waiting for steady state after this much simulated time, s.
    pub max_s: f64,
}

/// ISO 8608 road roughness class (displacement PSD at n₀ = 0.1 cycle/m).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum RoadClass {
    /// G_d(n₀) = 16e-6 m³.
    A,
    /// 64e-6 m³.
    B,
    /// 256e-6 m³.
    C,
    /// 1024e-6 m³.
    D,
    /// 4096e-6 m³.
    E,
}

impl RoadClass {
    /// Geometric-mean displacement PSD G_d(n₀) of the class, m³.
    pub fn psd_at_n0_m3(self) -> f64 {
        let steps = match self {
            RoadClass::A => 0,
            RoadClass::B => 1,
            RoadClass::C => 2,
            RoadClass::D => 3,
            RoadClass::E => 4,
        };
        16e-6 * 4f64.powi(steps)
    }
}

/// A seeded random road of ISO 8608 class, one independent profile per track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso8608Road {
    /// Roughness class.
    pub class: RoadClass,
    /// Vehicle speed, m/s, in (0, 50].
    pub speed_m_s: f64,
    /// Seed of the random phases.
    pub seed: u64,
    /// Lowest spatial frequency, cycle/m, > 0.
    pub min_cycles_per_m: f64,
    /// Highest spatial frequency, cycle/m, > `min_cycles_per_m`.
    pub max_cycles_per_m: f64,
    /// Number of harmonic components per track, in [1, 10000].
    pub components: u32,
}

impl LoadableConfig for ScenarioConfig {
    fn validate(&self, v: &mut Validator<'_>) {
        if self.name.trim().is_empty() {
            v.fail("name", "must not be empty");
        }
        v.within("duration_s", self.duration_s, 1e-3, 3600.0);
        match &self.road {
            RoadConfig::Flat => {}
            RoadConfig::Step(s) => {
                v.within("road.amplitude_m", s.amplitude_m, -1.0, 1.0);
                v.non_negative("road.start_s", s.start_s);
                v.within("road.rise_s", s.rise_s, 1e-6, 1.0);
            }
            RoadConfig::Bump(b) => {
                v.positive("road.base_m", b.base_m);
                v.within("road.height_m", b.height_m, 1e-9, 1.0);
                v.within("road.speed_m_s", b.speed_m_s, 1e-3, 50.0);
                v.non_negative("road.leading_edge_at_axle1_s", b.leading_edge_at_axle1_s);
            }
            RoadConfig::Sine(s) => {
                v.within("road.amplitude_m", s.amplitude_m, 1e-9, 1.0);
                v.within("road.frequency_hz", s.frequency_hz, 1e-3, 100.0);
                v.within("road.ramp_periods", s.ramp_periods, 0.0, 100.0);
                let w = &s.sweep;
                v.within("road.sweep.min_hz", w.min_hz, 1e-3, 100.0);
                v.within("road.sweep.max_hz", w.max_hz, 1e-3, 100.0);
                if w.max_hz <= w.min_hz {
                    v.fail("road.sweep.max_hz", "must be greater than min_hz");
                }
                if !(2..=1000).contains(&w.count) {
                    v.fail(
                        "road.sweep.count",
                        format!("must be within [2, 1000], got {}", w.count),
                    );
                }
                v.non_negative("road.sweep.settle_s", w.settle_s);
                v.positive("road.sweep.window_s", w.window_s);
                v.positive("road.sweep.tolerance_db", w.tolerance_db);
                v.within("road.sweep.max_s", w.max_s, 1e-3, 3600.0);
            }
            RoadConfig::Iso8608(r) => {
                v.within("road.speed_m_s", r.speed_m_s, 1e-3, 50.0);
                v.positive("road.min_cycles_per_m", r.min_cycles_per_m);
                v.positive("road.max_cycles_per_m", r.max_cycles_per_m);
                if r.max_cycles_per_m <= r.min_cycles_per_m {
                    v.fail(
                        "road.max_cycles_per_m",
                        "must be greater than min_cycles_per_m",
                    );
                }
                if !(1..=10000).contains(&r.components) {
                    v.fail(
                        "road.components",
                        format!("must be within [1, 10000], got {}", r.components),
                    );
                }
            }
        }
    }
}

impl ScenarioConfig {
    /// The vehicle speed of the scenario, m/s, where the road is driven over.
    pub fn speed_m_s(&self) -> Option<f64> {
        match &self.road {
            RoadConfig::Bump(b) => Some(b.speed_m_s),
            RoadConfig::Iso8608(r) => Some(r.speed_m_s),
            _ => None,
        }
    }

    /// Applies command-line overrides of the speed and the duration, checking both.
    pub fn apply_overrides(
        &mut self,
        speed_m_s: Option<f64>,
        duration_s: Option<f64>,
    ) -> Result<(), String> {
        if let Some(v) = speed_m_s {
            self.set_speed_m_s(v)?;
        }
        if let Some(d) = duration_s {
            if !(d.is_finite() && d > 0.0 && d <= 3600.0) {
                return Err(format!("duration must be within (0, 3600] s, got {d}"));
            }
            self.duration_s = d;
        }
        Ok(())
    }

    /// Replaces the vehicle speed; fails for a scenario that has none.
    pub fn set_speed_m_s(&mut self, speed_m_s: f64) -> Result<(), String> {
        if !(speed_m_s.is_finite() && speed_m_s > 0.0 && speed_m_s <= 50.0) {
            return Err(format!("speed must be within (0, 50] m/s, got {speed_m_s}"));
        }
        match &mut self.road {
            RoadConfig::Bump(b) => b.speed_m_s = speed_m_s,
            RoadConfig::Iso8608(r) => r.speed_m_s = speed_m_s,
            _ => {
                return Err(format!(
                    "scenario `{}` has no vehicle speed (only bump and iso8608 roads do)",
                    self.name
                ))
            }
        }
        Ok(())
    }
}
