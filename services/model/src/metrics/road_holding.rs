//! Road holding, per wheel: how often and how long each wheel is off the ground, its
//! smallest ground force and its dynamic load coefficient. It exists beside the comfort
//! indicators because a law that smooths the body can do so by letting the wheels go,
//! and an engineer choosing a law needs both.
//!
//! All of it is read from the tick samples (the ground force at x_k with the road at t_k,
//! docs/design.md "Ground force: what is sampled"). A wheel is *off the ground* at a tick
//! when its ground force is not positive, F ≤ 0: a unilateral contact then carries
//! nothing (F = 0), a bilateral one carries tension (F < 0: a real wheel would have lifted
//! off). Both contact models are thus reported the same way. Being sampled, a lift-off
//! shorter than a tick between two samples in contact is not seen.

use skyloop_shared_types::stations::NUM_STATIONS;

/// The road-holding indicators of one wheel over a run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct WheelRoadHolding {
    /// Lift-off events: transitions from a tick on the ground (F > 0) to a tick off it
    /// (F ≤ 0). The run starts on the ground (the static preload).
    pub lift_off_events: u32,
    /// Time off the ground, s: ticks with F ≤ 0 times the tick.
    pub time_off_ground_s: f64,
    /// Fraction of the run's ticks off the ground, in [0, 1].
    #[serde(rename = "off_ground_time_ratio")]
    pub fraction_off_ground: f64,
    /// Smallest ground force, N (compression positive; negative only for bilateral).
    pub ground_force_min_n: f64,
    /// Dynamic load coefficient: the standard deviation of the ground force over the
    /// run divided by the static load (the wheel's preload F_pre), dimensionless.
    #[serde(rename = "dynamic_load_coefficient_ratio")]
    pub dynamic_load_coefficient: f64,
}

/// Accumulates [`WheelRoadHolding`] for the 14 wheels tick by tick, in fixed arrays (no
/// allocation per sample).
#[derive(Debug, Clone)]
pub struct RoadHoldingAccumulator {
    preload_n: [f64; NUM_STATIONS],
    off_ground: [bool; NUM_STATIONS],
    lift_off_events: [u32; NUM_STATIONS],
    off_ticks: [u64; NUM_STATIONS],
    min_n: [f64; NUM_STATIONS],
    /// Welford's running mean and sum of squared deviations of F − F_pre.
    mean_n: [f64; NUM_STATIONS],
    m2_n2: [f64; NUM_STATIONS],
    samples: u64,
    tick_s: f64,
}

impl RoadHoldingAccumulator {
    /// For wheels whose static loads are `preload_n`, sampled every `tick_s`.
    pub fn new(preload_n: [f64; NUM_STATIONS], tick_s: f64) -> Self {
        Self {
            preload_n,
            off_ground: [false; NUM_STATIONS],
            lift_off_events: [0; NUM_STATIONS],
            off_ticks: [0; NUM_STATIONS],
            min_n: [f64::INFINITY; NUM_STATIONS],
            mean_n: [0.0; NUM_STATIONS],
            m2_n2: [0.0; NUM_STATIONS],
            samples: 0,
            tick_s,
        }
    }

    /// Adds the ground forces of one tick, N.
    pub fn push(&mut self, ground_force_n: &[f64; NUM_STATIONS]) {
        self.samples += 1;
        let n = self.samples as f64;
        for (j, &force) in ground_force_n.iter().enumerate() {
            let off = force <= 0.0;
            if off && !self.off_ground[j] {
                self.lift_off_events[j] += 1;
            }
            self.off_ground[j] = off;
            self.off_ticks[j] += u64::from(off);
            self.min_n[j] = self.min_n[j].min(force);
            // Welford: the deviation from the static load keeps the sums small.
            let dynamic = force - self.preload_n[j];
            let delta = dynamic - self.mean_n[j];
            self.mean_n[j] += delta / n;
            self.m2_n2[j] += delta * (dynamic - self.mean_n[j]);
        }
    }

    /// The indicators so far (all zero before the first sample).
    pub fn finish(&self) -> [WheelRoadHolding; NUM_STATIONS] {
        let mut out = [WheelRoadHolding::default(); NUM_STATIONS];
        if self.samples == 0 {
            return out;
        }
        let n = self.samples as f64;
        for (j, w) in out.iter_mut().enumerate() {
            // σ over the run (population form), ÷ the static load.
            let sigma_n = (self.m2_n2[j] / n).sqrt();
            *w = WheelRoadHolding {
                lift_off_events: self.lift_off_events[j],
                time_off_ground_s: self.off_ticks[j] as f64 * self.tick_s,
                fraction_off_ground: self.off_ticks[j] as f64 / n,
                ground_force_min_n: self.min_n[j],
                dynamic_load_coefficient: sigma_n / self.preload_n[j],
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lift_offs_time_off_and_dlc_of_known_forces() {
        let mut acc = RoadHoldingAccumulator::new([100.0; NUM_STATIONS], 0.5);
        // Wheel 0: 100, −20, 0, 150, −1 → two lift-offs, three ticks off.
        for f in [100.0, -20.0, 0.0, 150.0, -1.0] {
            let mut forces = [100.0; NUM_STATIONS];
            forces[0] = f;
            acc.push(&forces);
        }
        let w = acc.finish();
        assert_eq!(w[0].lift_off_events, 2);
        assert_eq!(w[0].time_off_ground_s, 1.5);
        assert_eq!(w[0].fraction_off_ground, 0.6);
        assert_eq!(w[0].ground_force_min_n, -20.0);
        let values = [100.0, -20.0, 0.0, 150.0, -1.0];
        let mean = values.iter().sum::<f64>() / 5.0;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 5.0;
        assert!((w[0].dynamic_load_coefficient - var.sqrt() / 100.0).abs() < 1e-12);
        // A wheel that never leaves its static load.
        assert_eq!(w[1].lift_off_events, 0);
        assert_eq!(w[1].time_off_ground_s, 0.0);
        assert_eq!(w[1].dynamic_load_coefficient, 0.0);
        assert_eq!(w[1].ground_force_min_n, 100.0);
    }
}
