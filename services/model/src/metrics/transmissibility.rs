//! Vibration transmissibility, Eq. (29): `T = 10·log10(∫y² dt / ∫w² dt)` over whole periods
//! of the excitation in steady state, with the constant part removed from both signals.
//!
//! Steady state is found, not assumed: after a settling time, successive windows of whole
//! periods are measured until two agree within a tolerance (or a time limit is reached).
//! A meter takes three outputs against the reference input w (m); in the paper's plots
//! they are the body heave z (m), pitch φ (rad) and roll θ (rad), so angle
//! transmissibilities are in dB re 1 rad/m, as in Figs. 11–15 (which outputs a sweep
//! measures: [`crate::sweep::Response`]).

use super::Axis;

/// The names of the three outputs of the paper's transmissibility plots ([`Axis::name`]).
pub const OUTPUTS: [&str; 3] = [Axis::Heave.name(), Axis::Pitch.name(), Axis::Roll.name()];

/// A transmissibility below this is reported as this, dB (an output that the excitation
/// does not move, such as roll under a symmetric axle, would otherwise be −∞).
pub const FLOOR_DB: f64 = -200.0;

/// Sums over one window.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Window {
    n: u64,
    w: f64,
    w2: f64,
    y: [f64; 3],
    y2: [f64; 3],
}

impl Window {
    fn db(&self) -> [f64; 3] {
        let n = self.n.max(1) as f64;
        let var_w = self.w2 - self.w * self.w / n;
        let mut out = [FLOOR_DB; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let var_y = (self.y2[k] - self.y[k] * self.y[k] / n).max(0.0);
            if var_w > 0.0 && var_y > 0.0 {
                *o = (10.0 * (var_y / var_w).log10()).max(FLOOR_DB);
            }
        }
        out
    }
}

/// Measures Eq. (29) at one frequency from a stream of samples.
#[derive(Debug, Clone)]
pub struct TransmissibilityMeter {
    settle_samples: u64,
    window_samples: u64,
    tolerance_db: f64,
    seen: u64,
    current: Window,
    previous: Option<[f64; 3]>,
    result: Option<[f64; 3]>,
    last: Option<[f64; 3]>,
}

impl TransmissibilityMeter {
    /// For excitation at `frequency_hz` sampled every `tick_s`: settle for `settle_s` (and
    /// at least 3 periods), then windows of whole periods at least `window_s` long.
    pub fn new(
        frequency_hz: f64,
        tick_s: f64,
        settle_s: f64,
        window_s: f64,
        tolerance_db: f64,
    ) -> Self {
        let period_s = 1.0 / frequency_hz;
        let settle_s = settle_s.max(3.0 * period_s);
        let periods = (window_s / period_s).ceil().max(1.0);
        Self {
            settle_samples: (settle_s / tick_s).round() as u64,
            window_samples: ((periods * period_s) / tick_s).round().max(1.0) as u64,
            tolerance_db,
            seen: 0,
            current: Window::default(),
            previous: None,
            result: None,
            last: None,
        }
    }

    /// Adds the reference input `w` and the three outputs `y` of one sample.
    /// Returns true once steady state has been reached.
    pub fn push(&mut self, w: f64, y: [f64; 3]) -> bool {
        self.seen += 1;
        if self.result.is_some() || self.seen <= self.settle_samples {
            return self.result.is_some();
        }
        let c = &mut self.current;
        c.n += 1;
        c.w += w;
        c.w2 += w * w;
        for (k, &yk) in y.iter().enumerate() {
            c.y[k] += yk;
            c.y2[k] += yk * yk;
        }
        if c.n == self.window_samples {
            let db = c.db();
            if let Some(prev) = self.previous {
                if (0..3).all(|k| (db[k] - prev[k]).abs() <= self.tolerance_db) {
                    self.result = Some(db);
                }
            }
            self.previous = Some(db);
            self.last = Some(db);
            self.current = Window::default();
        }
        self.result.is_some()
    }

    /// The steady-state transmissibility, dB, if it has been reached.
    pub fn converged_db(&self) -> Option<[f64; 3]> {
        self.result
    }

    /// The latest complete window, dB, converged or not.
    pub fn latest_db(&self) -> Option<[f64; 3]> {
        self.result.or(self.last)
    }
}

/// `count` frequencies from `min_hz` to `max_hz`, logarithmically spaced.
pub fn log_spaced_hz(min_hz: f64, max_hz: f64, count: usize) -> Vec<f64> {
    let count = count.max(2);
    let ratio = (max_hz / min_hz).ln();
    (0..count)
        .map(|i| min_hz * (ratio * i as f64 / (count - 1) as f64).exp())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_sine_scaled_by_half_gives_minus_six_db() {
        let (f, dt) = (2.0, 1e-3);
        let mut m = TransmissibilityMeter::new(f, dt, 1.0, 1.0, 1e-6);
        let mut k = 0u64;
        while !m.push((2.0 * PI * f * k as f64 * dt).sin(), [0.0; 3]) && k < 100_000 {
            k += 1;
        }
        // zero outputs hit the floor
        assert_eq!(m.converged_db(), Some([FLOOR_DB; 3]));

        let mut m = TransmissibilityMeter::new(f, dt, 1.0, 1.0, 1e-6);
        let mut k = 0u64;
        loop {
            let t = k as f64 * dt;
            let w = 0.1 * (2.0 * PI * f * t).sin();
            // offsets are removed; phase does not matter
            let y = [0.05 * (2.0 * PI * f * t + 1.0).sin() + 3.0, 0.1 * w, w];
            if m.push(w, y) {
                break;
            }
            k += 1;
            assert!(k < 100_000);
        }
        let db = m.converged_db().unwrap();
        assert!((db[0] - 20.0 * 0.5f64.log10()).abs() < 1e-3, "{db:?}");
        assert!((db[1] + 20.0).abs() < 1e-6);
        assert!(db[2].abs() < 1e-9);
    }

    #[test]
    fn a_growing_response_is_not_declared_steady() {
        let (f, dt) = (1.0, 1e-3);
        let mut m = TransmissibilityMeter::new(f, dt, 0.0, 1.0, 0.01);
        for k in 0..20_000u64 {
            let t = k as f64 * dt;
            let w = (2.0 * PI * f * t).sin();
            assert!(!m.push(w, [w * (1.0 + t); 3]));
        }
        assert!(m.converged_db().is_none());
        assert!(m.latest_db().is_some());
    }

    #[test]
    fn log_spacing_hits_both_ends() {
        let f = log_spaced_hz(0.25, 15.0, 60);
        assert_eq!(f.len(), 60);
        assert!((f[0] - 0.25).abs() < 1e-12 && (f[59] - 15.0).abs() < 1e-9);
        assert!(f.windows(2).all(|w| w[1] > w[0]));
    }
}
