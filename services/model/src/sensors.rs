//! The plant's sensors: an IMU at the centre of gravity (vertical acceleration with gravity
//! removed, pitch rate, roll rate) and a deflection sensor at each of the 14 stations,
//! each with white noise, a constant bias, quantisation and saturation from
//! `configs/sensors.ron`, seeded so that a run is reproducible bit for bit, and faults
//! (NaN, frozen, saturated) that can be injected over a time window.
//!
//! Damper strokes are not a separate channel: at the four damper stations the stroke is
//! the same relative displacement the deflection sensor already measures.
//!
//! [`Sensors::sample`] does not allocate.

use crate::random::SplitMix64;
use crate::vehicle::{Evaluation, VehicleModel};
use skyloop_shared_types::config::{ChannelConfig, ChannelId, FaultKind, SensorConfig};
use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::NUM_STATIONS;

pub use skyloop_shared_types::messages::{
    DEFLECTION0, HEAVE_ACCELERATION, PITCH_RATE, ROLL_RATE, SENSOR_CHANNELS as NUM_CHANNELS,
};

/// The index of a channel.
pub fn channel_index(id: ChannelId) -> usize {
    match id {
        ChannelId::HeaveAcceleration => HEAVE_ACCELERATION,
        ChannelId::PitchRate => PITCH_RATE,
        ChannelId::RollRate => ROLL_RATE,
        ChannelId::Deflection(j) => DEFLECTION0 + j.min(NUM_STATIONS - 1),
    }
}

/// One channel's error model, ready to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// Standard deviation of one sample, channel unit.
    pub sigma: f64,
    /// Bias, channel unit.
    pub bias: f64,
    /// Quantisation step (0: none).
    pub lsb: f64,
    /// Range.
    pub min: f64,
    /// Range.
    pub max: f64,
}

impl Channel {
    /// From its configuration at `sample_rate_hz`.
    pub fn new(c: &ChannelConfig, sample_rate_hz: f64) -> Self {
        Self {
            sigma: c.noise_density_per_sqrt_hz * (0.5 * sample_rate_hz).sqrt(),
            bias: c.bias,
            lsb: c.lsb,
            min: c.range.0,
            max: c.range.1,
        }
    }

    /// A reading of `truth` with the standard-normal draw `noise`.
    pub fn read(&self, truth: f64, noise: f64) -> f64 {
        let mut v = truth + self.bias + self.sigma * noise;
        if self.lsb > 0.0 {
            v = (v / self.lsb).round() * self.lsb;
        }
        v.clamp(self.min, self.max)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Fault {
    channel: usize,
    kind: FaultKind,
    from_s: f64,
    until_s: f64,
}

/// Most faults a configuration may inject.
pub const MAX_FAULTS: usize = 16;

/// The sensor set of one plant.
#[derive(Debug, Clone)]
pub struct Sensors {
    channels: [Channel; NUM_CHANNELS],
    rng: SplitMix64,
    faults: [Option<Fault>; MAX_FAULTS],
    frozen: [f64; NUM_CHANNELS],
    last: [f64; NUM_CHANNELS],
    static_deflection_m: [f64; NUM_STATIONS],
    geometry: crate::kinematics::StationGeometry,
}

/// One sample of all channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorReading {
    /// Values in channel order (see the index constants), SI units.
    pub values: [f64; NUM_CHANNELS],
}

impl Sensors {
    /// The sensors of `config` on `model`, sampled at the tick rate. More than
    /// [`MAX_FAULTS`] faults are an error.
    pub fn new(config: &SensorConfig, model: &VehicleModel) -> Result<Self, String> {
        if config.faults.len() > MAX_FAULTS {
            return Err(format!(
                "at most {MAX_FAULTS} injected faults, got {}",
                config.faults.len()
            ));
        }
        let fs = 1.0 / model.config.tick_period_s;
        let mut channels = [Channel::new(&config.deflection_m, fs); NUM_CHANNELS];
        channels[HEAVE_ACCELERATION] = Channel::new(&config.heave_acceleration_m_s2, fs);
        channels[PITCH_RATE] = Channel::new(&config.pitch_rate_rad_s, fs);
        channels[ROLL_RATE] = Channel::new(&config.roll_rate_rad_s, fs);
        let mut faults = [None; MAX_FAULTS];
        for (slot, f) in faults.iter_mut().zip(&config.faults) {
            *slot = Some(Fault {
                channel: channel_index(f.channel),
                kind: f.kind,
                from_s: f.from_s,
                until_s: f.until_s,
            });
        }
        Ok(Self {
            channels,
            rng: SplitMix64::new(config.seed),
            faults,
            frozen: [f64::NAN; NUM_CHANNELS],
            last: [0.0; NUM_CHANNELS],
            static_deflection_m: model.static_deflection_m,
            geometry: model.geometry,
        })
    }

    /// The channels' error models.
    pub fn channels(&self) -> &[Channel; NUM_CHANNELS] {
        &self.channels
    }

    /// Noise-free values of every channel at x_k, with the accelerations of `eval`.
    pub fn truth(&self, state: &VehicleState, eval: &Evaluation) -> [f64; NUM_CHANNELS] {
        let mut t = [0.0; NUM_CHANNELS];
        t[HEAVE_ACCELERATION] = eval.acceleration[0];
        t[PITCH_RATE] = state.pitch_rate_rad_s();
        t[ROLL_RATE] = state.roll_rate_rad_s();
        for j in 0..NUM_STATIONS {
            t[DEFLECTION0 + j] = self
                .geometry
                .deflection_m(state, j, self.static_deflection_m[j]);
        }
        t
    }

    /// The reading at time `time_s` of x_k (accelerations from `eval`, the equations of
    /// motion at x_k). Draws one normal variate per channel, always, so the noise stream
    /// does not depend on faults.
    pub fn sample(
        &mut self,
        time_s: f64,
        state: &VehicleState,
        eval: &Evaluation,
    ) -> SensorReading {
        let truth = self.truth(state, eval);
        let mut values = [0.0; NUM_CHANNELS];
        for (i, v) in values.iter_mut().enumerate() {
            let noise = self.rng.next_standard_normal();
            *v = self.channels[i].read(truth[i], noise);
        }
        for fault in self.faults.iter().flatten() {
            let i = fault.channel;
            if time_s >= fault.from_s && time_s < fault.until_s {
                values[i] = match fault.kind {
                    FaultKind::NotANumber => f64::NAN,
                    FaultKind::Saturated => self.channels[i].max,
                    FaultKind::Frozen => {
                        if self.frozen[i].is_nan() {
                            self.frozen[i] = self.last[i];
                        }
                        self.frozen[i]
                    }
                };
            } else if time_s >= fault.until_s {
                self.frozen[i] = f64::NAN;
            }
        }
        self.last = values;
        SensorReading { values }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::{embedded, FaultConfig};

    fn model() -> VehicleModel {
        VehicleModel::new(&embedded::vehicle()).unwrap()
    }

    fn config() -> SensorConfig {
        embedded::sensors_or_file(None).unwrap()
    }

    /// The reference model and its sensors, configured as `edit` makes the embedded
    /// configuration.
    fn sensors_with(edit: impl FnOnce(&mut SensorConfig)) -> (VehicleModel, Sensors) {
        let m = model();
        let mut c = config();
        edit(&mut c);
        let s = Sensors::new(&c, &m).unwrap();
        (m, s)
    }

    #[test]
    fn noise_has_the_configured_density_and_bias() {
        let (_, mut s) = sensors_with(|c| c.heave_acceleration_m_s2.lsb = 0.0);
        let eval = Evaluation::default();
        let n = 50_000;
        let xs: Vec<f64> = (0..n)
            .map(|k| {
                s.sample(k as f64 * 1e-3, &VehicleState::AT_REST, &eval)
                    .values[HEAVE_ACCELERATION]
            })
            .collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let expected_sd = 1.5e-3 * 500f64.sqrt();
        assert!(
            (mean - 0.01).abs() < 3.0 * expected_sd / (n as f64).sqrt() + 1e-12,
            "bias {mean}"
        );
        assert!(
            (sd / expected_sd - 1.0).abs() < 0.02,
            "sd {sd} vs {expected_sd}"
        );
    }

    #[test]
    fn readings_are_quantised_and_saturate() {
        let ch = Channel {
            sigma: 0.0,
            bias: 0.0,
            lsb: 0.25,
            min: -1.0,
            max: 1.0,
        };
        assert_eq!(ch.read(0.3, 0.0), 0.25);
        assert_eq!(ch.read(0.4, 0.0), 0.5);
        assert_eq!(ch.read(7.0, 0.0), 1.0);
        assert_eq!(ch.read(-7.0, 0.0), -1.0);
    }

    #[test]
    fn deflections_read_the_static_deflection_at_rest() {
        let (m, mut s) = sensors_with(|c| c.deflection_m.noise_density_per_sqrt_hz = 0.0);
        let r = s.sample(0.0, &VehicleState::AT_REST, &Evaluation::default());
        for j in 0..NUM_STATIONS {
            assert!(
                (r.values[DEFLECTION0 + j] - m.static_deflection_m[j]).abs()
                    <= 0.5 * 7.3e-5 + 1e-12
            );
        }
    }

    #[test]
    fn same_seed_same_noise_and_other_seed_other_noise() {
        let run = |seed: u64| {
            let (_, mut s) = sensors_with(|c| c.seed = seed);
            (0..100)
                .map(|k| {
                    s.sample(
                        k as f64 * 1e-3,
                        &VehicleState::AT_REST,
                        &Evaluation::default(),
                    )
                    .values
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    /// A fault of `kind` on `channel` over `[from_s, until_s)`.
    fn fault(channel: ChannelId, kind: FaultKind, from_s: f64, until_s: f64) -> FaultConfig {
        FaultConfig {
            channel,
            kind,
            from_s,
            until_s,
        }
    }

    #[test]
    fn injected_faults_read_nan_frozen_and_saturated_only_in_their_window() {
        let m = model();
        let mut c = config();
        c.faults = vec![
            fault(ChannelId::PitchRate, FaultKind::NotANumber, 0.010, 0.020),
            fault(ChannelId::Deflection(4), FaultKind::Frozen, 0.010, 0.020),
            fault(ChannelId::RollRate, FaultKind::Saturated, 0.010, 0.020),
        ];
        let mut s = Sensors::new(&c, &m).unwrap();
        let mut state = VehicleState::AT_REST;
        let mut before_freeze = 0.0;
        for k in 0..30 {
            let t = k as f64 * 1e-3;
            state.position[3 + 4] = 1e-3 * k as f64; // wheel 4 rises: its deflection changes
            let r = s.sample(t, &state, &Evaluation::default()).values;
            let inside = (10..20).contains(&k);
            assert_eq!(r[PITCH_RATE].is_nan(), inside, "k={k}");
            assert_eq!(r[ROLL_RATE] == 34.9, inside, "k={k}");
            if k == 9 {
                before_freeze = r[DEFLECTION0 + 4];
            }
            if inside {
                assert_eq!(
                    r[DEFLECTION0 + 4],
                    before_freeze,
                    "frozen at its last value, k={k}"
                );
            } else if k > 20 {
                assert!(
                    r[DEFLECTION0 + 4] > before_freeze + 5e-3,
                    "live again, k={k}"
                );
            }
        }
    }

    #[test]
    fn too_many_faults_are_refused() {
        let mut c = config();
        c.faults = vec![fault(ChannelId::PitchRate, FaultKind::Frozen, 0.0, 1.0); MAX_FAULTS + 1];
        assert!(Sensors::new(&c, &model()).is_err());
    }
}
