//! Rules that span two configuration files, checked once both are loaded.
//!
//! Each file is valid on its own when it loads; some values only mean something against
//! another file: the safe-state current against the vehicle's i_max, the tick against
//! what the real-time loop can hold, a sensor's noise against the rate it is sampled at.
//! Every check returns the error of the offending value's file, line and field
//! ([`Loaded::invalid`]) and says the limit and where it comes from. The single entry point
//! that runs all of them (with the rules that need the vehicle model) is
//! `skyloop_model::checks::check_loop_setup`.

use super::cut::short_number as n;
use super::{ConfigError, Loaded, LoopConfig, ObserverConfig, SensorConfig, VehicleConfig};

/// Shortest tick the three-process loop runs in real time, s. One tick carries three
/// process hand-overs (measurement → observer → controller → plant) and the EKF step:
/// on the reference VM end to end ≈ 0.24 ms at the median and ≈ 0.5 ms at p99
/// (docs/results.md, "The latency harness": 235 / 499 µs idle), of which the EKF step is
/// 74 / 178 µs. A shorter tick than the p99 end-to-end time would miss a command in every
/// hundred ticks or more, and every one below the median.
pub const MIN_REAL_TIME_TICK_PERIOD_S: f64 = 5e-4;

/// `safe_current_a` of the loop within [0, i_max], i_max = `control.max_current_a` of the
/// vehicle: the safe state may not ask the dampers for more than any law may.
pub fn check_safe_current(
    loop_config: &Loaded<LoopConfig>,
    vehicle: &Loaded<VehicleConfig>,
) -> Result<(), ConfigError> {
    let safe = loop_config.safe_current_a;
    let i_max = vehicle.control.max_current_a;
    if (0.0..=i_max).contains(&safe) {
        return Ok(());
    }
    Err(loop_config.invalid(
        "safe_current_a",
        format!(
            "{} A is outside [0, i_max] = [0, {i_max}] A; i_max is `control.max_current_a` \
             of the vehicle ({}), the largest current a law may command",
            n(safe),
            field_at(vehicle, "control.max_current_a")
        ),
    ))
}

/// The vehicle's `tick_period_s` within [[`MIN_REAL_TIME_TICK_PERIOD_S`],
/// [`super::MAX_TICK_PERIOD_S`]] for the three-process loop in real time (the offline
/// simulator accepts ticks down to [`super::MIN_TICK_PERIOD_S`]).
pub fn check_real_time_tick(vehicle: &Loaded<VehicleConfig>) -> Result<(), ConfigError> {
    let tick = vehicle.tick_period_s;
    if tick >= MIN_REAL_TIME_TICK_PERIOD_S {
        return Ok(());
    }
    Err(vehicle.invalid(
        "tick_period_s",
        format!(
            "{} s is shorter than the real-time loop can hold: within \
             [{MIN_REAL_TIME_TICK_PERIOD_S}, {}] s, because a tick carries three process \
             hops and the EKF step, ≈ 0.5 ms at p99 (docs/results.md, the latency harness); the \
             offline simulator (`skyloop sim`) accepts down to {} s",
            n(tick),
            super::MAX_TICK_PERIOD_S,
            super::MIN_TICK_PERIOD_S
        ),
    ))
}

/// Every channel's per-sample noise σ = density·√(f_s/2) at the vehicle's tick
/// (f_s = 1/`tick_period_s`) no wider than the channel's range: a channel whose noise
/// spans more than it can read is not a sensor. (1e308/√Hz gives an infinite σ.)
pub fn check_sensor_noise(
    sensors: &Loaded<SensorConfig>,
    tick_period_s: f64,
) -> Result<(), ConfigError> {
    let sample_rate_hz = 1.0 / tick_period_s;
    for (name, channel) in sensors.channels() {
        let sigma = channel.sample_sigma(sample_rate_hz);
        let width = channel.range_width();
        if sigma > width {
            return Err(sensors.invalid(
                &format!("{name}.noise_density_per_sqrt_hz"),
                format!(
                    "{}/√Hz gives a per-sample σ of {} at the vehicle's tick of \
                     {tick_period_s} s (σ = density·√(f_s/2), f_s = {sample_rate_hz} Hz), \
                     wider than the channel's range ({}, {}), width {}: must be at most {}/√Hz",
                    n(channel.noise_density_per_sqrt_hz),
                    n(sigma),
                    n(channel.range.0),
                    n(channel.range.1),
                    n(width),
                    n(four_digits(width / (0.5 * sample_rate_hz).sqrt()))
                ),
            ));
        }
    }
    Ok(())
}

/// The observer's `fixed_gain_current_a` within the vehicle's damper current range
/// (`damper.current_range_a`): the fixed gain is linearised at a current the dampers
/// can have.
pub fn check_observer_current(
    observer: &Loaded<ObserverConfig>,
    vehicle: &Loaded<VehicleConfig>,
) -> Result<(), ConfigError> {
    let current = observer.fixed_gain_current_a;
    let (lo, hi) = vehicle.damper.current_range_a;
    if (lo..=hi).contains(&current) {
        return Ok(());
    }
    Err(observer.invalid(
        "fixed_gain_current_a",
        format!(
            "{} A is outside the dampers' current range [{lo}, {hi}] A \
             (`damper.current_range_a` of the vehicle, {})",
            n(current),
            field_at(vehicle, "damper.current_range_a")
        ),
    ))
}

/// `value` rounded to four significant digits.
fn four_digits(value: f64) -> f64 {
    if value == 0.0 || !value.is_finite() {
        return value;
    }
    let scale = 10f64.powi(3 - value.abs().log10().floor() as i32);
    (value * scale).round() / scale
}

/// `file:line` of `field` in `loaded`, for naming where a limit comes from.
pub fn field_at<T>(loaded: &Loaded<T>, field: &str) -> String {
    match loaded.line_of(field) {
        Some(line) => format!("{}:{line}", loaded.origin()),
        None => loaded.origin().to_string(),
    }
}
