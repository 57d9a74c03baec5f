//! What a run is judged by. The paper's indicators — RMS (Eq. 28) and peak of the heave,
//! pitch and roll accelerations, exposure time, transmissibility (Eq. 29) — and, beyond the
//! paper, ISO 2631-1 Wk-weighted RMS and VDV of the vertical acceleration, suspension
//! travel, dynamic wheel load, road holding per wheel ([`road_holding`]) and damper power.
//!
//! Accelerations come from the equations of motion at each tick sample (docs/design.md §5),
//! never from finite differences.

pub mod iso2631;
pub mod road_holding;
pub mod transmissibility;

use crate::tick_sample::TickSample;
use crate::vehicle::VehicleModel;
use iso2631::{WeightedExposure, Weighting};
use road_holding::{RoadHoldingAccumulator, WheelRoadHolding};
use skyloop_shared_types::stations::{DAMPER_STATIONS, NUM_DAMPERS, NUM_STATIONS};

/// A body coordinate of the paper's indicators (Tables 2–4) and transmissibility plots
/// (Figs. 11–15): heave z at the centre of gravity, pitch φ, roll θ. Arrays of the three
/// ([`TickSample::body_acceleration`], a sweep's dB) are in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Axis {
    /// Heave z, m.
    Heave,
    /// Pitch φ, rad.
    Pitch,
    /// Roll θ, rad.
    Roll,
}

impl Axis {
    /// The three, in array order.
    pub const ALL: [Axis; 3] = [Axis::Heave, Axis::Pitch, Axis::Roll];

    /// The position in `[heave, pitch, roll]` arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name of the paper's transmissibility plots: `z`, `pitch`, `roll`.
    pub const fn name(self) -> &'static str {
        match self {
            Axis::Heave => "z",
            Axis::Pitch => "pitch",
            Axis::Roll => "roll",
        }
    }
}

/// Streaming RMS and peak of one signal.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RmsPeak {
    sum_sq: f64,
    peak: f64,
    count: u64,
}

impl RmsPeak {
    /// Adds one sample.
    pub fn push(&mut self, value: f64) {
        self.sum_sq += value * value;
        self.peak = self.peak.max(value.abs());
        self.count += 1;
    }
    /// RMS of the samples so far, Eq. (28).
    pub fn rms(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.sum_sq / self.count as f64).sqrt()
        }
    }
    /// Peak magnitude so far.
    pub fn peak(&self) -> f64 {
        self.peak
    }
    /// Samples so far.
    pub fn count(&self) -> u64 {
        self.count
    }
}

/// The indicators of one run (the paper's names for the paper's indicators; in JSON every
/// key carries its unit, e.g. `heave_acc_rms_m_s2`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunMetrics {
    /// Tick samples evaluated.
    pub samples: u64,
    /// Heave acceleration RMS, m/s².
    #[serde(rename = "heave_acc_rms_m_s2")]
    pub heave_acc_rms: f64,
    /// Heave acceleration peak, m/s².
    #[serde(rename = "heave_acc_max_m_s2")]
    pub heave_acc_max: f64,
    /// Pitch acceleration RMS, rad/s².
    #[serde(rename = "pitch_acc_rms_rad_s2")]
    pub pitch_acc_rms: f64,
    /// Pitch acceleration peak, rad/s².
    #[serde(rename = "pitch_acc_max_rad_s2")]
    pub pitch_acc_max: f64,
    /// Roll acceleration RMS, rad/s².
    #[serde(rename = "roll_acc_rms_rad_s2")]
    pub roll_acc_rms: f64,
    /// Roll acceleration peak, rad/s².
    #[serde(rename = "roll_acc_max_rad_s2")]
    pub roll_acc_max: f64,
    /// ISO 2631-1 Wk-weighted RMS of the heave acceleration at the centre of gravity, m/s².
    pub heave_acc_wk_rms_m_s2: f64,
    /// ISO 2631-1 vibration dose value of the Wk-weighted heave acceleration, m/s^1.75.
    pub heave_vdv_m_s1_75: f64,
    /// Largest spring deflection away from static, m.
    pub suspension_travel_max_m: f64,
    /// Largest change of a wheel-to-ground force from its static value, N.
    pub dynamic_wheel_load_max_n: f64,
    /// Smallest wheel-to-ground force, N (negative: the bilateral tyre is in tension,
    /// where a real wheel would lift off). A tick sample: on the bump it depends on where
    /// the ticks fall against each wheel's trailing edge (docs/design.md).
    pub ground_force_min_n: f64,
    /// Lift-off events summed over the 14 wheels ([`WheelRoadHolding::lift_off_events`]).
    pub lift_off_events_total: u64,
    /// Longest time one wheel spent off the ground, s.
    pub time_off_ground_max_s: f64,
    /// Largest fraction of the run one wheel spent off the ground, in [0, 1].
    #[serde(rename = "max_off_ground_time_ratio")]
    pub fraction_off_ground_max: f64,
    /// Largest dynamic load coefficient of a wheel (σ of its ground force ÷ its static
    /// load).
    #[serde(rename = "max_dynamic_load_coefficient_ratio")]
    pub dynamic_load_coefficient_max: f64,
    /// Road holding of each wheel, in station order (right-1 … right-7, left-1 …
    /// left-7); see [`road_holding`].
    pub wheels: [WheelRoadHolding; NUM_STATIONS],
    /// Mean power dissipated by the four dampers, W.
    pub damper_power_mean_w: f64,
    /// Mean commanded current over the four dampers, A.
    pub current_mean_a: f64,
}

impl RunMetrics {
    /// RMS (Eq. 28) and peak of the body acceleration along `axis`: m/s² for heave,
    /// rad/s² for pitch and roll.
    pub fn acceleration_rms_max(&self, axis: Axis) -> (f64, f64) {
        match axis {
            Axis::Heave => (self.heave_acc_rms, self.heave_acc_max),
            Axis::Pitch => (self.pitch_acc_rms, self.pitch_acc_max),
            Axis::Roll => (self.roll_acc_rms, self.roll_acc_max),
        }
    }
}

/// Accumulates [`RunMetrics`] tick by tick; no allocation per sample.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    heave: RmsPeak,
    pitch: RmsPeak,
    roll: RmsPeak,
    wk: WeightedExposure,
    static_deflection_m: [f64; NUM_STATIONS],
    ground_preload_n: [f64; NUM_STATIONS],
    travel_max_m: f64,
    dynamic_load_max_n: f64,
    ground_min_n: f64,
    road_holding: RoadHoldingAccumulator,
    damper_energy_j: f64,
    current_sum_a: f64,
    samples: u64,
    tick_s: f64,
}

impl MetricsAccumulator {
    /// For a run of `model` sampled every `tick_s`.
    pub fn new(model: &VehicleModel, tick_s: f64) -> Self {
        Self {
            heave: RmsPeak::default(),
            pitch: RmsPeak::default(),
            roll: RmsPeak::default(),
            wk: WeightedExposure::new(Weighting::Wk, 1.0 / tick_s),
            static_deflection_m: model.static_deflection_m,
            ground_preload_n: model.ground_preload_n,
            travel_max_m: 0.0,
            dynamic_load_max_n: 0.0,
            ground_min_n: f64::INFINITY,
            road_holding: RoadHoldingAccumulator::new(model.ground_preload_n, tick_s),
            damper_energy_j: 0.0,
            current_sum_a: 0.0,
            samples: 0,
            tick_s,
        }
    }

    /// Adds one tick sample.
    pub fn push(&mut self, s: &TickSample) {
        let [heave, pitch, roll] = s.body_acceleration;
        self.heave.push(heave);
        self.pitch.push(pitch);
        self.roll.push(roll);
        self.wk.push(heave);
        for j in 0..NUM_STATIONS {
            self.travel_max_m = self
                .travel_max_m
                .max((s.spring_deflection_m[j] - self.static_deflection_m[j]).abs());
            self.dynamic_load_max_n = self
                .dynamic_load_max_n
                .max((s.ground_force_n[j] - self.ground_preload_n[j]).abs());
            self.ground_min_n = self.ground_min_n.min(s.ground_force_n[j]);
        }
        self.road_holding.push(&s.ground_force_n);
        for d in 0..NUM_DAMPERS {
            self.damper_energy_j += s.damper_force_n[d] * s.damper_velocity_m_s[d] * self.tick_s;
            self.current_sum_a += s.applied_current_a[d];
        }
        self.samples += 1;
    }

    /// The indicators so far.
    pub fn finish(&self) -> RunMetrics {
        let n = self.samples.max(1) as f64;
        let wheels = self.road_holding.finish();
        let most = |f: fn(&WheelRoadHolding) -> f64| wheels.iter().map(f).fold(0.0, f64::max);
        RunMetrics {
            samples: self.samples,
            heave_acc_rms: self.heave.rms(),
            heave_acc_max: self.heave.peak(),
            pitch_acc_rms: self.pitch.rms(),
            pitch_acc_max: self.pitch.peak(),
            roll_acc_rms: self.roll.rms(),
            roll_acc_max: self.roll.peak(),
            heave_acc_wk_rms_m_s2: self.wk.weighted_rms_m_s2(),
            heave_vdv_m_s1_75: self.wk.vdv_m_s1_75(),
            suspension_travel_max_m: self.travel_max_m,
            dynamic_wheel_load_max_n: self.dynamic_load_max_n,
            ground_force_min_n: if self.samples == 0 {
                0.0
            } else {
                self.ground_min_n
            },
            lift_off_events_total: wheels.iter().map(|w| u64::from(w.lift_off_events)).sum(),
            time_off_ground_max_s: most(|w| w.time_off_ground_s),
            fraction_off_ground_max: most(|w| w.fraction_off_ground),
            dynamic_load_coefficient_max: most(|w| w.dynamic_load_coefficient),
            wheels,
            damper_power_mean_w: self.damper_energy_j / (n * self.tick_s),
            current_mean_a: self.current_sum_a / (n * NUM_DAMPERS as f64),
        }
    }
}

/// Exposure times of the bump (Tables 2–4): the whole chassis `(x_7 − x_1)/V`, from axle 1
/// meeting the obstacle to axle 7 meeting it, and one wheel, the mean axle spacing over V.
/// With the reference layout this reproduces the paper's 0.50 (0.0828) s at 12 m/s.
pub fn exposure_times_s(model: &VehicleModel, speed_m_s: f64) -> (f64, f64) {
    let wheelbase = model.wheelbase_m();
    let axles = model.config.geometry.axle_x_m.len() as f64;
    (wheelbase / speed_m_s, wheelbase / (axles - 1.0) / speed_m_s)
}

/// The wheel-to-ground force at the damped road wheels ([`DAMPER_STATIONS`]) over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedWheelLoads {
    /// The smallest force, N (negative: the bilateral tyre in tension).
    pub ground_force_min_n: f64,
    /// The RMS of the force's change from its static preload, N.
    pub dynamic_load_rms_n: f64,
}

/// [`DampedWheelLoads`] of the `samples` of a run of `model`.
pub fn damped_wheel_loads(model: &VehicleModel, samples: &[TickSample]) -> DampedWheelLoads {
    let mut min_n = f64::INFINITY;
    let (mut sum_sq, mut count) = (0.0, 0usize);
    for s in samples {
        for j in DAMPER_STATIONS {
            let force = s.ground_force_n[j];
            min_n = min_n.min(force);
            let dynamic = force - model.ground_preload_n[j];
            sum_sq += dynamic * dynamic;
            count += 1;
        }
    }
    DampedWheelLoads {
        ground_force_min_n: min_n,
        dynamic_load_rms_n: (sum_sq / count.max(1) as f64).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_of_known_data() {
        let empty = RmsPeak::default();
        assert_eq!((empty.rms(), empty.peak()), (0.0, 0.0));
        let mut s = RmsPeak::default();
        for v in [3.0, -4.0] {
            s.push(v);
        }
        assert!((s.rms() - (12.5f64).sqrt()).abs() < 1e-15);
        assert_eq!(s.peak(), 4.0);
        let mut p = RmsPeak::default();
        for v in [1.0, -7.5, 2.0] {
            p.push(v);
        }
        assert_eq!(p.peak(), 7.5);
    }
}
