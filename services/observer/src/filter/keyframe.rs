//! The estimator's keyframes: [`Estimator::keyframe`] writes everything an estimator
//! remembers after Estimate{k} into an [`ObserverKeyframe`] (the observer service does
//! it in place in a loaned sample at every keyframe tick, without allocating), and
//! [`Estimator::restore`] puts it into an estimator built afresh from the same
//! configurations, so that it goes on from Measurement{k+1} bit for bit (what a replay
//! from a keyframe does). The message's doc lists what is kept and why.
//!
//! A restore checks the whole keyframe before it changes anything: a keyframe of another
//! layout or another estimator, or one holding a value that estimator never holds after
//! an estimate (a non-finite x̂, which restarts the filter; a P whose diagonal is not
//! finite and positive, which resets it; a check beyond its cadence), is refused with a
//! [`KeyframeError`] and the estimator is left as it was.

use super::covariance_check::CovarianceCheck;
use super::layout::{M, N};
use super::Estimator;
use skyloop_shared_types::messages::{
    CovarianceKeyframe, KalmanKeyframe, KeyframeEstimator, ObserverKeyframe, PassThroughKeyframe,
    OBSERVER_CHANNELS, OBSERVER_FILTER_STATES, OBSERVER_KEYFRAME_FORMAT,
};
use skyloop_shared_types::VehicleState;

const _: () = assert!(N == OBSERVER_FILTER_STATES && M == OBSERVER_CHANNELS);

/// Why a keyframe cannot be restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KeyframeError {
    /// Written in another layout (another skyloop version).
    #[error(
        "the keyframe of tick {tick} has layout format {found}, this observer reads format \
         {expected}: it was written by another skyloop version"
    )]
    Format {
        /// The keyframe's tick.
        tick: u64,
        /// Its format.
        found: u32,
        /// Ours.
        expected: u32,
    },
    /// Its filter has other dimensions than this build's.
    #[error(
        "the keyframe of tick {tick} is of a filter with {found_states} states and \
         {found_channels} channels, this observer's has {expected_states} and \
         {expected_channels}"
    )]
    Dimensions {
        /// The keyframe's tick.
        tick: u64,
        /// Its filter states.
        found_states: u32,
        /// Its channels.
        found_channels: u32,
        /// Ours.
        expected_states: usize,
        /// Ours.
        expected_channels: usize,
    },
    /// Its estimator code is none of the estimators.
    #[error("the keyframe of tick {tick} names estimator code {code}, which is no estimator")]
    UnknownEstimator {
        /// The keyframe's tick.
        tick: u64,
        /// The code.
        code: u32,
    },
    /// It is of another estimator than the one it is restored into.
    #[error(
        "the keyframe of tick {tick} is of the `{keyframe}` observer, this one runs \
         `{running}`: restore it into an observer of its kind"
    )]
    KindMismatch {
        /// The keyframe's tick.
        tick: u64,
        /// The keyframe's estimator (`truth`, `ekf`, `fixed`).
        keyframe: &'static str,
        /// The estimator restored into.
        running: &'static str,
    },
    /// A value the estimator never holds after an estimate.
    #[error(
        "the keyframe of tick {tick} holds {field} = {value}, which the `{estimator}` \
         observer never holds after an estimate: {rule}"
    )]
    Impossible {
        /// The keyframe's tick.
        tick: u64,
        /// The estimator.
        estimator: &'static str,
        /// The field, e.g. `kalman.state[12]`.
        field: String,
        /// Its value, as text.
        value: String,
        /// The rule it breaks.
        rule: &'static str,
    },
}

impl Estimator {
    /// The estimator a keyframe of this one says it is of.
    fn keyframe_kind(&self) -> KeyframeEstimator {
        match self {
            Estimator::Truth(_) => KeyframeEstimator::PassThrough,
            Estimator::Ekf(_) => KeyframeEstimator::Ekf,
            Estimator::Fixed(_) => KeyframeEstimator::FixedGain,
        }
    }

    /// Writes everything this estimator remembers into `out`, as the keyframe of `tick`
    /// (taken after Estimate{tick}): the header (`publish_ns` 0: the publisher stamps
    /// it), this estimator's part, zeros in the others. Does not allocate.
    pub fn keyframe(&self, tick: u64, out: &mut ObserverKeyframe) {
        out.format = OBSERVER_KEYFRAME_FORMAT;
        out.kind = self.keyframe_kind().code();
        out.tick = tick;
        out.publish_ns = 0;
        out.filter_states = N as u32;
        out.channels = M as u32;
        match self {
            Estimator::Truth(t) => {
                zero_kalman(&mut out.kalman);
                zero_covariance(&mut out.covariance);
                out.pass_through = PassThroughKeyframe {
                    has_last_good: u32::from(t.last_good.is_some()),
                    last_good: t.last_good.unwrap_or(VehicleState::AT_REST),
                };
            }
            Estimator::Ekf(f) => {
                f.save(&mut out.kalman, &mut out.covariance);
                zero_pass_through(&mut out.pass_through);
            }
            Estimator::Fixed(f) => {
                f.save(&mut out.kalman);
                zero_covariance(&mut out.covariance);
                zero_pass_through(&mut out.pass_through);
            }
        }
    }

    /// Puts `keyframe` into this estimator (built from the configurations of the run that
    /// wrote it), so that its next measurement is the keyframe's tick + 1. Checks the
    /// whole keyframe first: on an error nothing has changed.
    pub fn restore(&mut self, keyframe: &ObserverKeyframe) -> Result<(), KeyframeError> {
        let tick = keyframe.tick;
        check_header(keyframe)?;
        let running = self.keyframe_kind();
        let kind = keyframe
            .estimator()
            .ok_or(KeyframeError::UnknownEstimator {
                tick,
                code: keyframe.kind,
            })?;
        if kind != running {
            return Err(KeyframeError::KindMismatch {
                tick,
                keyframe: kind.name(),
                running: running.name(),
            });
        }
        let impossible = Impossible {
            tick,
            estimator: running.name(),
        };
        match self {
            Estimator::Truth(t) => {
                let saved = &keyframe.pass_through;
                impossible.flag("pass_through.has_last_good", saved.has_last_good)?;
                if saved.has_last_good != 0 {
                    let values = saved
                        .last_good
                        .position
                        .iter()
                        .chain(&saved.last_good.velocity);
                    for (i, &v) in values.enumerate() {
                        if !v.is_finite() {
                            return Err(impossible.value(
                                format!("pass_through.last_good[{i}]"),
                                v,
                                "it keeps the last finite true state only",
                            ));
                        }
                    }
                }
                t.last_good = (saved.has_last_good != 0).then_some(saved.last_good);
            }
            Estimator::Ekf(f) => {
                check_kalman(&impossible, &keyframe.kalman)?;
                check_covariance(&impossible, &keyframe.covariance)?;
                f.restore(&keyframe.kalman, &keyframe.covariance);
            }
            Estimator::Fixed(f) => {
                check_kalman(&impossible, &keyframe.kalman)?;
                f.restore(&keyframe.kalman);
            }
        }
        Ok(())
    }
}

/// The format and the dimensions of this build.
fn check_header(k: &ObserverKeyframe) -> Result<(), KeyframeError> {
    if k.format != OBSERVER_KEYFRAME_FORMAT {
        return Err(KeyframeError::Format {
            tick: k.tick,
            found: k.format,
            expected: OBSERVER_KEYFRAME_FORMAT,
        });
    }
    if k.filter_states as usize != N || k.channels as usize != M {
        return Err(KeyframeError::Dimensions {
            tick: k.tick,
            found_states: k.filter_states,
            found_channels: k.channels,
            expected_states: N,
            expected_channels: M,
        });
    }
    Ok(())
}

/// Makes the [`KeyframeError::Impossible`] of one keyframe.
struct Impossible {
    tick: u64,
    estimator: &'static str,
}

impl Impossible {
    fn value(&self, field: String, value: impl ToString, rule: &'static str) -> KeyframeError {
        KeyframeError::Impossible {
            tick: self.tick,
            estimator: self.estimator,
            field,
            value: value.to_string(),
            rule,
        }
    }

    /// A flag is 0 or 1.
    fn flag(&self, field: &str, value: u32) -> Result<(), KeyframeError> {
        if value > 1 {
            return Err(self.value(field.to_string(), value, "a flag is 0 or 1"));
        }
        Ok(())
    }
}

/// x̂ finite (a non-finite one restarts the filter), last readings finite or NaN (only
/// finite readings are kept; NaN is none), the flag 0 or 1.
fn check_kalman(impossible: &Impossible, k: &KalmanKeyframe) -> Result<(), KeyframeError> {
    impossible.flag("kalman.has_last_tick", k.has_last_tick)?;
    for (i, &v) in k.state.iter().enumerate() {
        if !v.is_finite() {
            return Err(impossible.value(
                format!("kalman.state[{i}]"),
                v,
                "a non-finite estimate restarts the filter",
            ));
        }
    }
    for (i, &v) in k.health_last.iter().enumerate() {
        if v.is_infinite() {
            return Err(impossible.value(
                format!("kalman.health_last[{i}]"),
                v,
                "a channel's last reading is finite, or NaN when there is none",
            ));
        }
    }
    Ok(())
}

/// P's diagonal finite and positive (else it is reset after the update), the check
/// within its cadence.
fn check_covariance(impossible: &Impossible, c: &CovarianceKeyframe) -> Result<(), KeyframeError> {
    for i in 0..N {
        let d = c.upper[ObserverKeyframe::upper_index(i, i)];
        if !(d.is_finite() && d > 0.0) {
            return Err(impossible.value(
                format!("covariance.upper[({i}, {i})]"),
                d,
                "a covariance whose diagonal is not finite and positive is reset",
            ));
        }
    }
    CovarianceCheck::is_possible(&c.check).map_err(|rule| {
        impossible.value(
            "covariance.check".to_string(),
            format!(
                "{{ updates_since_copy: {}, factored_columns: {} }}",
                c.check.updates_since_copy, c.check.factored_columns
            ),
            rule,
        )
    })
}

fn zero_kalman(k: &mut KalmanKeyframe) {
    k.has_last_tick = 0;
    k.last_tick = 0;
    k.state.fill(0.0);
    k.health_last.fill(0.0);
    k.health_repeats.fill(0);
}

fn zero_covariance(c: &mut CovarianceKeyframe) {
    c.upper.fill(0.0);
    c.check.updates_since_copy = 0;
    c.check.factored_columns = 0;
    c.check.factor_lower.fill(0.0);
}

fn zero_pass_through(p: &mut PassThroughKeyframe) {
    p.has_last_good = 0;
    p.last_good = VehicleState::AT_REST;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorded::closed_loop_measurements;
    use skyloop_model::VehicleModel;
    use skyloop_shared_types::config::{embedded, ObserverKind};

    /// Why the keyframe keeps P's upper triangle only: after every step of the bump run
    /// (road events, resets and all) P equals its transpose to the bit.
    #[test]
    fn the_covariance_is_symmetric_to_the_bit_after_every_step() {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        let sensors = embedded::sensors_or_file(None).unwrap();
        let mut config = embedded::observer_or_file(None).unwrap();
        config.kind = ObserverKind::Ekf;
        let mut scenario = embedded::scenario("bump").unwrap();
        scenario.duration_s = 3.0;
        let mut plant_sensors = skyloop_model::sensors::Sensors::new(&sensors, &model).unwrap();
        let estimator = Estimator::new(&model, &sensors, &config).unwrap();
        let stream = closed_loop_measurements(&model, &scenario, &mut plant_sensors, estimator);
        let Estimator::Ekf(mut ekf) = Estimator::new(&model, &sensors, &config).unwrap() else {
            unreachable!("an EKF was configured")
        };
        for m in &stream {
            ekf.step(m);
            let p = ekf.covariance();
            for r in 0..N {
                for c in r + 1..N {
                    assert_eq!(
                        p[(r, c)].to_bits(),
                        p[(c, r)].to_bits(),
                        "tick {}: ({r}, {c})",
                        m.header.tick
                    );
                }
            }
        }
        assert!(stream.len() > 1000);
    }
}
