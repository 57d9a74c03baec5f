//! Transmissibility sweeps (Section 4, Eq. 29): one simulation per frequency, each run
//! from rest until the response is steady, reduced to dB by
//! [`TransmissibilityMeter`].

use crate::laws::{LawKind, LawParams};
use crate::metrics::transmissibility::TransmissibilityMeter;
use crate::plant::Plant;
use crate::road::Road;
use crate::sim::run_ticks;
use crate::vehicle::VehicleModel;
use skyloop_shared_types::config::{SineCase, SweepConfig};

/// One point of a transmissibility curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransmissibilityPoint {
    /// Excitation frequency, Hz.
    pub frequency_hz: f64,
    /// Transmissibility of z, pitch and roll, dB (Eq. 29).
    pub db: [f64; 3],
    /// True when two successive windows agreed within the tolerance; false when the
    /// time limit was reached first (the last window is reported).
    pub converged: bool,
    /// Simulated time the point took, s.
    pub simulated_s: f64,
}

/// Measures the transmissibility of `case` at `frequency_hz` under `law`.
pub fn transmissibility_point(
    model: &VehicleModel,
    law: LawKind,
    case: SineCase,
    amplitude_m: f64,
    frequency_hz: f64,
    ramp_periods: f64,
    sweep: &SweepConfig,
) -> TransmissibilityPoint {
    let tick_s = model.config.tick_period_s;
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
                done = meter.push(
                    w,
                    [s.state.heave_m(), s.state.pitch_rad(), s.state.roll_rad()],
                );
            }
        });
    }
    let converged = meter.converged_db().is_some();
    TransmissibilityPoint {
        frequency_hz,
        db: meter
            .latest_db()
            .unwrap_or([crate::metrics::transmissibility::FLOOR_DB; 3]),
        converged,
        simulated_s: plant.time_s(),
    }
}
