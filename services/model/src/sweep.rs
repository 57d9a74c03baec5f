//! Transmissibility sweeps (Section 4, Eq. 29): one simulation per frequency, each run
//! from rest until the response is steady, reduced to dB by
//! [`TransmissibilityMeter`]. [`Response`] names what is measured: the body's heave,
//! pitch and roll of the paper's Figs. 11–15, or a road wheel (the wheel hop).

use crate::laws::{LawKind, LawParams};
use crate::metrics::transmissibility::{TransmissibilityMeter, FLOOR_DB};
use crate::metrics::Axis;
use crate::plant::Plant;
use crate::road::Road;
use crate::sim::run_ticks;
use crate::vehicle::VehicleModel;
use skyloop_shared_types::config::{SineCase, SineRoad, SweepConfig};
use skyloop_shared_types::state::VehicleState;

/// An output of a transmissibility measurement (the y of Eq. 29).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Response {
    /// A body coordinate at the centre of gravity: heave z, m; pitch φ or roll θ, rad.
    Body(Axis),
    /// The vertical position of the road wheel at a station (`stations::station_index`),
    /// m.
    Wheel(usize),
}

impl Response {
    /// The outputs of the paper's transmissibility plots: z, pitch, roll.
    pub const BODY: [Response; 3] = [
        Response::Body(Axis::Heave),
        Response::Body(Axis::Pitch),
        Response::Body(Axis::Roll),
    ];

    /// This output of the vehicle state `state`.
    pub fn of(self, state: &VehicleState) -> f64 {
        match self {
            Response::Body(Axis::Heave) => state.heave_m(),
            Response::Body(Axis::Pitch) => state.pitch_rad(),
            Response::Body(Axis::Roll) => state.roll_rad(),
            Response::Wheel(station) => state.wheel_heave_m(station),
        }
    }
}

/// The road of one point of a sweep: a sine of `case` at `frequency_hz`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineExcitation {
    /// Which wheels, in which phase.
    pub case: SineCase,
    /// Amplitude, m.
    pub amplitude_m: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// The amplitude rises over this many periods.
    pub ramp_periods: f64,
}

impl SineExcitation {
    /// The sine road `sine`'s amplitude and ramp, on the wheels of `case` at
    /// `frequency_hz`.
    pub fn of(sine: &SineRoad, case: SineCase, frequency_hz: f64) -> Self {
        Self {
            case,
            amplitude_m: sine.amplitude_m,
            frequency_hz,
            ramp_periods: sine.ramp_periods,
        }
    }
}

/// One point of a transmissibility curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransmissibilityPoint {
    /// Excitation frequency, Hz.
    pub frequency_hz: f64,
    /// Transmissibility of each measured [`Response`], in the order asked for, dB (Eq. 29).
    pub db: [f64; 3],
    /// True when two successive windows agreed within the tolerance; false when the
    /// time limit was reached first (the last window is reported).
    pub converged: bool,
    /// Simulated time the point took, s.
    pub simulated_s: f64,
}

/// Measures the transmissibility of the three `responses` to `excitation` under `law`,
/// from rest: settling for the sweep's time plus the ramp, then windows until two agree
/// or `sweep.max_s` is reached.
pub fn transmissibility_point(
    model: &VehicleModel,
    law: LawKind,
    excitation: &SineExcitation,
    sweep: &SweepConfig,
    responses: [Response; 3],
) -> TransmissibilityPoint {
    let tick_s = model.config.tick_period_s;
    let SineExcitation {
        case,
        amplitude_m,
        frequency_hz,
        ramp_periods,
    } = *excitation;
    let road = Road::sine(model, case, amplitude_m, frequency_hz, ramp_periods);
    let reference = road.clone();
    let mut plant = Plant::new(model.clone(), road);
    let mut law = law.instantiate(&LawParams::from_model(model));
    let settle_s = sweep.settle_s + ramp_periods / frequency_hz;
    let mut meter = TransmissibilityMeter::new(
        frequency_hz,
        tick_s,
        settle_s,
        sweep.window_s,
        sweep.tolerance_db,
    );
    // Run in chunks so that a converged point stops early.
    let chunk = 500;
    let max_ticks = (sweep.max_s / tick_s).round() as u64;
    let mut done = false;
    while !done && plant.tick() < max_ticks {
        let ticks = chunk.min(max_ticks - plant.tick());
        run_ticks(&mut plant, law.as_mut(), ticks, |s| {
            if !done {
                let w = reference.reference_input_m(s.time_s);
                done = meter.push(w, responses.map(|r| r.of(&s.state)));
            }
        });
    }
    TransmissibilityPoint {
        frequency_hz,
        db: meter.latest_db().unwrap_or([FLOOR_DB; 3]),
        converged: meter.converged_db().is_some(),
        simulated_s: plant.time_s(),
    }
}

/// The largest value of a sweep within a frequency band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandPeak {
    /// The value, dB (−∞ when no frequency of the sweep is in the band).
    pub db: f64,
    /// Its frequency, Hz (NaN when no frequency of the sweep is in the band).
    pub frequency_hz: f64,
}

/// The largest of `db(i)` over the frequencies `freqs[i]` within `band_hz` (inclusive);
/// the first of equal values.
pub fn band_peak(freqs: &[f64], db: impl Fn(usize) -> f64, band_hz: (f64, f64)) -> BandPeak {
    (0..freqs.len())
        .filter(|&i| (band_hz.0..=band_hz.1).contains(&freqs[i]))
        .map(|i| BandPeak {
            db: db(i),
            frequency_hz: freqs[i],
        })
        .fold(
            BandPeak {
                db: f64::NEG_INFINITY,
                frequency_hz: f64::NAN,
            },
            |best, p| if p.db > best.db { p } else { best },
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn band_peak_picks_the_largest_value_inside_the_band() {
        let f = [0.5, 1.0, 2.0, 8.0, 11.0, 20.0];
        let db = [5.0, 1.0, 3.0, -9.0, -2.0, 40.0];
        let at = |band| {
            let p = band_peak(&f, |i| db[i], band);
            (p.db, p.frequency_hz)
        };
        assert_eq!(at((0.8, 4.0)), (3.0, 2.0));
        assert_eq!(at((7.0, 15.0)), (-2.0, 11.0));
        let none = band_peak(&f, |i| db[i], (30.0, 40.0));
        assert!(none.db == f64::NEG_INFINITY && none.frequency_hz.is_nan());
    }

    #[test]
    fn responses_read_the_coordinates_they_name() {
        use skyloop_shared_types::state::{HEAVE, PITCH, ROLL, WHEEL0};
        let mut s = VehicleState::AT_REST;
        for (i, p) in s.position.iter_mut().enumerate() {
            *p = i as f64 + 1.0;
        }
        let at = |i: usize| i as f64 + 1.0;
        assert_eq!(
            Response::BODY.map(|r| r.of(&s)),
            [at(HEAVE), at(PITCH), at(ROLL)]
        );
        assert_eq!(Response::Wheel(5).of(&s), at(WHEEL0 + 5));
        for axis in Axis::ALL {
            assert_eq!(Response::BODY[axis.index()], Response::Body(axis));
        }
    }
}
