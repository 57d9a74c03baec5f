//! Road excitation of the 14 wheels for each scenario: smoothed steps, the triangular
//! bump, sine excitation of chosen axles, and a seeded ISO 8608 random road.
//!
//! Wheel j of side s meets the profile delayed by `(x_j − x_1)/V` behind axle 1
//! (docs/design.md §3). Heights are point contact (no tyre or track envelope), as in the paper.

pub mod iso8608;

use crate::integrator::RoadSource;
use crate::vehicle::{RoadInput, VehicleModel};
use iso8608::RandomProfile;
use skyloop_shared_types::config::{RoadConfig, ScenarioConfig, SineCase, StepPattern};
use skyloop_shared_types::stations::{
    station_axle, station_index, station_side, Side, NUM_AXLES, NUM_STATIONS,
};
use std::f64::consts::{FRAC_PI_2, PI};

/// Grid spacing of the precomputed random road, m.
const RANDOM_GRID_M: f64 = 0.01;
/// The random road fades in over this time so that the vehicle starts in equilibrium, s.
const RANDOM_FADE_IN_S: f64 = 1.0;

/// A road ready to be sampled at any time.
#[derive(Debug, Clone)]
pub struct Road {
    kind: RoadKind,
    /// Distance of each axle behind axle 1, m.
    axle_offset_m: [f64; NUM_AXLES],
    /// Distance of each station's axle behind axle 1, m (looked up once, not per call).
    station_offset_m: [f64; NUM_STATIONS],
    /// The side of each station.
    station_side: [Side; NUM_STATIONS],
}

#[derive(Debug, Clone)]
enum RoadKind {
    Flat,
    Step {
        target_m: [f64; NUM_STATIONS],
        start_s: f64,
        rise_s: f64,
    },
    Bump {
        side: Side,
        base_m: f64,
        height_m: f64,
        speed_m_s: f64,
        leading_edge_at_axle1_s: f64,
    },
    Sine {
        /// Phase of each wheel, rad, or `None` where the wheel is not excited.
        phase_rad: [Option<f64>; NUM_STATIONS],
        amplitude_m: f64,
        omega_rad_s: f64,
        ramp_s: f64,
    },
    Random {
        right: Box<RandomProfile>,
        left: Box<RandomProfile>,
        speed_m_s: f64,
        wheelbase_m: f64,
    },
}

/// Raised-cosine ramp from 0 to 1 over `[0, length]` and its derivative.
fn raised_cosine(t: f64, length: f64) -> (f64, f64) {
    if t <= 0.0 {
        (0.0, 0.0)
    } else if t >= length {
        (1.0, 0.0)
    } else {
        let a = PI * t / length;
        (0.5 * (1.0 - a.cos()), 0.5 * PI / length * a.sin())
    }
}

impl Road {
    /// The road of `scenario` for `model`'s axle layout.
    pub fn new(scenario: &ScenarioConfig, model: &VehicleModel) -> Self {
        let kind = match &scenario.road {
            RoadConfig::Flat => RoadKind::Flat,
            RoadConfig::Step(s) => {
                let mut target_m = [0.0; NUM_STATIONS];
                for (j, t) in target_m.iter_mut().enumerate() {
                    let axle = station_axle(j);
                    *t = match s.pattern {
                        StepPattern::Heave => s.amplitude_m,
                        StepPattern::Pitch if axle == 0 => s.amplitude_m,
                        StepPattern::Pitch if axle == NUM_AXLES - 1 => -s.amplitude_m,
                        StepPattern::Pitch => 0.0,
                        StepPattern::Roll => match station_side(j) {
                            Side::Left => s.amplitude_m,
                            Side::Right => -s.amplitude_m,
                        },
                    };
                }
                RoadKind::Step {
                    target_m,
                    start_s: s.start_s,
                    rise_s: s.rise_s,
                }
            }
            RoadConfig::Bump(b) => RoadKind::Bump {
                side: b.side,
                base_m: b.base_m,
                height_m: b.height_m,
                speed_m_s: b.speed_m_s,
                leading_edge_at_axle1_s: b.leading_edge_at_axle1_s,
            },
            RoadConfig::Sine(s) => {
                Self::sine_kind(s.case, s.amplitude_m, s.frequency_hz, s.ramp_periods)
            }
            RoadConfig::Iso8608(r) => {
                let wheelbase_m = model.wheelbase_m();
                let length_m = r.speed_m_s * scenario.duration_s + wheelbase_m + 1.0;
                let psd = r.class.psd_at_n0_m3();
                let gen = |seed: u64| {
                    Box::new(RandomProfile::generate(
                        psd,
                        r.min_cycles_per_m,
                        r.max_cycles_per_m,
                        r.components as usize,
                        length_m,
                        RANDOM_GRID_M,
                        seed,
                    ))
                };
                RoadKind::Random {
                    right: gen(r.seed),
                    left: gen(r.seed ^ 0x5DEE_CE66_D1CE_4E5B),
                    speed_m_s: r.speed_m_s,
                    wheelbase_m,
                }
            }
        };
        Self::with_kind(kind, model)
    }

    /// A road of `kind` on `model`'s axle layout, with the per-station tables.
    fn with_kind(kind: RoadKind, model: &VehicleModel) -> Self {
        let x = model.config.geometry.axle_x_m;
        let axle_offset_m = x.map(|xa| xa - x[0]);
        Self {
            kind,
            axle_offset_m,
            station_offset_m: std::array::from_fn(|j| axle_offset_m[station_axle(j)]),
            station_side: std::array::from_fn(station_side),
        }
    }

    /// A sine road of `case` at `frequency_hz` (used by the transmissibility sweep).
    pub fn sine(
        model: &VehicleModel,
        case: SineCase,
        amplitude_m: f64,
        frequency_hz: f64,
        ramp_periods: f64,
    ) -> Self {
        Self::with_kind(
            Self::sine_kind(case, amplitude_m, frequency_hz, ramp_periods),
            model,
        )
    }

    fn sine_kind(
        case: SineCase,
        amplitude_m: f64,
        frequency_hz: f64,
        ramp_periods: f64,
    ) -> RoadKind {
        let mut phase_rad = [None; NUM_STATIONS];
        let both = |phase: &mut [Option<f64>; NUM_STATIONS], axle: usize, p: f64| {
            phase[station_index(Side::Right, axle)] = Some(p);
            phase[station_index(Side::Left, axle)] = Some(p);
        };
        match case {
            SineCase::FrontAxle => both(&mut phase_rad, 0, 0.0),
            SineCase::FrontAxleRightLate => {
                phase_rad[station_index(Side::Left, 0)] = Some(0.0);
                phase_rad[station_index(Side::Right, 0)] = Some(-FRAC_PI_2);
            }
            SineCase::MiddleAxle => both(&mut phase_rad, 3, 0.0),
            SineCase::RearAxle => both(&mut phase_rad, NUM_AXLES - 1, 0.0),
            SineCase::FrontRearQuarter => {
                both(&mut phase_rad, 0, 0.0);
                both(&mut phase_rad, NUM_AXLES - 1, FRAC_PI_2);
            }
        }
        RoadKind::Sine {
            phase_rad,
            amplitude_m,
            omega_rad_s: 2.0 * PI * frequency_hz,
            ramp_s: ramp_periods / frequency_hz,
        }
    }

    /// The reference input `w` of Eq. (29) at `t_s`: the excitation of the wheel with
    /// phase 0 (sine roads); 0 for other roads.
    pub fn reference_input_m(&self, t_s: f64) -> f64 {
        match &self.kind {
            RoadKind::Sine {
                amplitude_m,
                omega_rad_s,
                ramp_s,
                ..
            } => amplitude_m * raised_cosine(t_s, *ramp_s).0 * (omega_rad_s * t_s).sin(),
            _ => 0.0,
        }
    }
}

impl RoadSource for Road {
    fn next_breakpoint_s(&self, t_s: f64, before_s: f64) -> Option<f64> {
        let mut next: Option<f64> = None;
        let mut consider = |b: f64| {
            if b > t_s && b < before_s && next.is_none_or(|n| b < n) {
                next = Some(b);
            }
        };
        match &self.kind {
            RoadKind::Flat | RoadKind::Sine { .. } | RoadKind::Random { .. } => {}
            RoadKind::Step {
                start_s, rise_s, ..
            } => {
                consider(*start_s);
                consider(start_s + rise_s);
            }
            RoadKind::Bump {
                base_m,
                speed_m_s,
                leading_edge_at_axle1_s,
                ..
            } => {
                for offset in self.axle_offset_m {
                    let enter = leading_edge_at_axle1_s + offset / speed_m_s;
                    consider(enter);
                    consider(enter + 0.5 * base_m / speed_m_s);
                    consider(enter + base_m / speed_m_s);
                }
            }
        }
        next
    }

    fn road_at(&self, t_s: f64, out: &mut RoadInput) {
        match &self.kind {
            RoadKind::Flat => *out = RoadInput::default(),
            RoadKind::Step {
                target_m,
                start_s,
                rise_s,
            } => {
                let (s, ds) = raised_cosine(t_s - start_s, *rise_s);
                for (j, target) in target_m.iter().enumerate() {
                    out.height_m[j] = target * s;
                    out.rate_m_s[j] = target * ds;
                }
            }
            RoadKind::Bump {
                side,
                base_m,
                height_m,
                speed_m_s,
                leading_edge_at_axle1_s,
            } => {
                let half = 0.5 * base_m;
                let slope = height_m / half;
                for j in 0..NUM_STATIONS {
                    out.height_m[j] = 0.0;
                    out.rate_m_s[j] = 0.0;
                    if self.station_side[j] != *side {
                        continue;
                    }
                    // Distance travelled over the bump by this wheel.
                    let xi = speed_m_s * (t_s - leading_edge_at_axle1_s) - self.station_offset_m[j];
                    if xi > 0.0 && xi < *base_m {
                        if xi <= half {
                            out.height_m[j] = slope * xi;
                            out.rate_m_s[j] = slope * speed_m_s;
                        } else {
                            out.height_m[j] = slope * (base_m - xi);
                            out.rate_m_s[j] = -slope * speed_m_s;
                        }
                    }
                }
            }
            RoadKind::Sine {
                phase_rad,
                amplitude_m,
                omega_rad_s,
                ramp_s,
            } => {
                let (env, denv) = raised_cosine(t_s, *ramp_s);
                for (j, phase) in phase_rad.iter().enumerate() {
                    match *phase {
                        Some(p) => {
                            let arg = omega_rad_s * t_s + p;
                            out.height_m[j] = amplitude_m * env * arg.sin();
                            out.rate_m_s[j] =
                                amplitude_m * (denv * arg.sin() + env * omega_rad_s * arg.cos());
                        }
                        None => {
                            out.height_m[j] = 0.0;
                            out.rate_m_s[j] = 0.0;
                        }
                    }
                }
            }
            RoadKind::Random {
                right,
                left,
                speed_m_s,
                wheelbase_m,
            } => {
                let (env, denv) = raised_cosine(t_s, RANDOM_FADE_IN_S);
                for j in 0..NUM_STATIONS {
                    let profile = match self.station_side[j] {
                        Side::Right => right,
                        Side::Left => left,
                    };
                    // The rear axle starts at the beginning of the generated road.
                    let x = speed_m_s * t_s + (wheelbase_m - self.station_offset_m[j]);
                    let (h, slope) = profile.height_and_slope(x);
                    out.height_m[j] = env * h;
                    out.rate_m_s[j] = env * slope * speed_m_s + denv * h;
                }
            }
        }
    }
}
