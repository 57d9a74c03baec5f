//! The EKF's measurement update with the covariance rewritten once per measurement
//! instead of once per channel (or pair of channels).
//!
//! The channels are still processed in turn, as the sequential scalar filter does (the
//! noise of the channels is independent, R is diagonal): channel m sees
//! `P_{m−1} = P₀ + D − Σ_{k<m} a_k k_kᵀ`, where P₀ is the predicted covariance, D what
//! the road events so far added to its diagonal, and `a_k = P_{k−1} h_kᵀ`, `k_k = a_k / s_k`
//! the earlier channels' columns and gains (the optimal gain's `P − a kᵀ`, as in
//! `update.rs`). So `a_m = P₀ h_mᵀ − Σ_{k<m} a_k (k_k · h_m) + D h_mᵀ` is formed from P₀'s
//! whole, contiguous columns and the short list of earlier channels, and P itself is
//! written once, at [`DeferredUpdates::finish`]: `P₀ − Σ_k a_k k_kᵀ + D` on the upper
//! triangle, four channels per pass over it, then mirrored. In exact arithmetic this is
//! the sequential filter (the same innovations, gains, road-event gates and NIS); in
//! floating point the sums are taken in another order, so the last bits differ from
//! `update.rs`'s channel-by-channel rewriting (tested against it).
//!
//! Every loop is over independent lanes (entries of a 68-vector or of a column of P)
//! with the operations of each lane in a fixed order, so that [`skyloop_model::width::Width`]'s
//! two builds give the same bits.

use super::layout::{Covariance, StateVector, M, N};
use super::linearisation::SparseRow;

/// The channels of one measurement, used so far: their `a = P hᵀ` and gains, and what
/// road events added to P's diagonal.
pub struct DeferredUpdates {
    a: [StateVector; M],
    gain: [StateVector; M],
    used: usize,
    widened: StateVector,
    any_widened: bool,
}

impl Default for DeferredUpdates {
    fn default() -> Self {
        Self {
            a: [StateVector::zeros(); M],
            gain: [StateVector::zeros(); M],
            used: 0,
            widened: StateVector::zeros(),
            any_widened: false,
        }
    }
}

impl DeferredUpdates {
    /// Starts a measurement on the whole, symmetric P₀ (as after the prediction).
    #[inline(always)]
    pub fn begin(&mut self) {
        self.used = 0;
        if self.any_widened {
            self.widened.fill(0.0);
            self.any_widened = false;
        }
    }

    /// Adds `variance` to P's diagonal entry `i` (a road event; applied to P at
    /// [`DeferredUpdates::finish`], seen by [`DeferredUpdates::times_row`] at once).
    #[inline(always)]
    pub fn widen(&mut self, i: usize, variance: f64) {
        self.widened[i] += variance;
        self.any_widened = true;
    }

    /// `P hᵀ` for the P the next channel sees: `P₀ hᵀ − Σ a_k (k_k · h) + D hᵀ`, with
    /// `p` holding P₀.
    #[inline(always)]
    pub fn times_row(&self, p: &Covariance, h: &SparseRow) -> StateVector {
        let mut a = StateVector::zeros();
        let ps = p.as_slice();
        let am = a.as_mut_slice();
        for (i, v) in h.entries() {
            for (ar, &pc) in am.iter_mut().zip(&ps[i * N..(i + 1) * N]) {
                *ar += v * pc;
            }
        }
        for (ak, gk) in self.a[..self.used].iter().zip(&self.gain[..self.used]) {
            let along = h.dot(gk);
            for (ar, &akr) in am.iter_mut().zip(ak.as_slice()) {
                *ar -= akr * along;
            }
        }
        if self.any_widened {
            for (i, v) in h.entries() {
                am[i] += v * self.widened[i];
            }
        }
        a
    }

    /// One channel's update with `a = P hᵀ` ([`DeferredUpdates::times_row`]), its
    /// innovation variance `s = h a + r` and linearised innovation `nu`: `x += nu·k` at
    /// once with the gain `k = a / s`, P's `− a kᵀ` kept for
    /// [`DeferredUpdates::finish`]. Returns `ν²/s`, or `None` (and changes nothing) if
    /// `s` is not positive and finite.
    #[inline(always)]
    pub fn update(&mut self, x: &mut StateVector, a: &StateVector, s: f64, nu: f64) -> Option<f64> {
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        let k = a / s;
        x.axpy(nu, &k, 1.0);
        self.a[self.used] = *a;
        self.gain[self.used] = k;
        self.used += 1;
        Some(nu * nu / s)
    }

    /// Writes the measurement's update into `p` (P₀ on entry): `P₀ − Σ_k a_k k_kᵀ` on
    /// the upper triangle, each entry's products subtracted in the channels' order, the
    /// road events' `D` added to the diagonal, and the triangle mirrored.
    #[inline(always)]
    pub fn finish(&self, p: &mut Covariance) {
        let (a, gain) = (&self.a[..self.used], &self.gain[..self.used]);
        let pm = p.as_mut_slice();
        for c in 0..N {
            let column = &mut pm[c * N..=c * N + c];
            let mut quads = a.chunks_exact(4).zip(gain.chunks_exact(4));
            for (a4, g4) in &mut quads {
                let [g0, g1, g2, g3] = [g4[0][c], g4[1][c], g4[2][c], g4[3][c]];
                let lanes = column
                    .iter_mut()
                    .zip(a4[0].as_slice())
                    .zip(a4[1].as_slice())
                    .zip(a4[2].as_slice())
                    .zip(a4[3].as_slice());
                for ((((pr, &a0), &a1), &a2), &a3) in lanes {
                    *pr = (((*pr - a0 * g0) - a1 * g1) - a2 * g2) - a3 * g3;
                }
            }
            let rest = a.chunks_exact(4).remainder().iter();
            for (ak, gk) in rest.zip(gain.chunks_exact(4).remainder()) {
                let gc = gk[c];
                for (pr, &akr) in column.iter_mut().zip(ak.as_slice()) {
                    *pr -= akr * gc;
                }
            }
        }
        if self.any_widened {
            for i in 0..N {
                pm[i * N + i] += self.widened[i];
            }
        }
        super::update::mirror_upper(p);
    }
}

#[cfg(test)]
mod tests {
    use super::super::update::{mirror_upper, ChannelUpdates, Stored};
    use super::*;

    /// A dense symmetric positive definite P with entries of mixed scales.
    fn covariance() -> Covariance {
        let g = Covariance::from_fn(|r, c| (((r * 29 + c * 13) % 19) as f64 - 9.0) * 1e-2);
        let scale = StateVector::from_fn(|i, _| 10f64.powi((i % 4) as i32 - 2));
        let mut p = g * g.transpose() + Covariance::identity();
        for c in 0..N {
            for r in 0..N {
                p[(r, c)] *= scale[r] * scale[c];
            }
        }
        p
    }

    /// Seven channels: a dense-ish row, short ones, a repeated index.
    fn rows() -> [SparseRow; 7] {
        let mut rows = [SparseRow::default(); 7];
        for i in (0..N).step_by(3) {
            rows[0].push(i, 0.1 * (i as f64 - 30.0));
        }
        rows[1].push(0, 1.0);
        rows[1].push(7, -1.3);
        rows[2].push(67, 0.4);
        rows[2].push(12, 1.0);
        rows[3].push(5, 1.0);
        rows[3].push(5, 0.5);
        rows[4].push(41, 1.0);
        rows[4].push(3, -0.2);
        rows[5].push(20, 2.0);
        rows[6].push(33, 1.0);
        rows[6].push(1, 0.7);
        rows
    }

    /// What the road event before channel 3 adds to P's diagonal.
    const WIDENED: [(usize, f64); 2] = [(5, 0.3), (41, 2.0)];

    /// The deferred updates give the sequential filter's x, P and NIS (the updates of
    /// `update.rs`, P rewritten after every channel, a widening applied to P between
    /// channels) to rounding, and an exactly symmetric P.
    #[test]
    fn deferred_updates_equal_the_sequential_ones_to_rounding() {
        let p0 = covariance();
        let (mut p, mut x) = (p0, StateVector::zeros());
        let (mut p_seq, mut x_seq) = (p0, StateVector::zeros());
        let (mut nis, mut nis_seq) = (0.0, 0.0);
        let mut deferred = DeferredUpdates::default();
        // A widening left from an earlier measurement must not leak into this one.
        deferred.widen(0, 1.0);
        deferred.begin();
        let mut sequential = ChannelUpdates::new(false);
        for (n, h) in rows().iter().enumerate() {
            let nu = 0.01 * (n as f64 - 2.5);
            let r = 1e-4 * (n as f64 + 1.0);
            if n == 3 {
                for (i, v) in WIDENED {
                    deferred.widen(i, v);
                    p_seq[(i, i)] += v;
                }
            }
            let a = deferred.times_row(&p, h);
            let s = h.dot(&a) + r;
            nis += deferred.update(&mut x, &a, s, nu).unwrap();
            let stored = if n == 0 { Stored::Whole } else { Stored::Upper };
            nis_seq += sequential
                .update(&mut x_seq, &mut p_seq, stored, h, nu, r)
                .unwrap();
        }
        deferred.finish(&mut p);
        mirror_upper(&mut p_seq);
        assert!(
            (nis - nis_seq).abs() <= 1e-12 * nis_seq,
            "{nis} vs {nis_seq}"
        );
        for i in 0..N {
            let scale = p_seq[(i, i)].sqrt();
            assert!((x[i] - x_seq[i]).abs() <= 1e-12 * scale, "x[{i}]");
        }
        for c in 0..N {
            for r in 0..N {
                assert_eq!(p[(r, c)].to_bits(), p[(c, r)].to_bits(), "({r}, {c})");
                let scale = (p0[(r, r)] * p0[(c, c)]).sqrt();
                let error = (p[(r, c)] - p_seq[(r, c)]).abs();
                assert!(error <= 1e-12 * scale, "({r}, {c}): {error:e}");
            }
        }
    }

    #[test]
    fn a_non_positive_innovation_variance_changes_nothing() {
        let mut deferred = DeferredUpdates::default();
        let (p0, mut x) = (covariance(), StateVector::zeros());
        let h = &rows()[1];
        let a = deferred.times_row(&p0, h);
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(deferred.update(&mut x, &a, s, 1.0), None);
        }
        let mut p = p0;
        deferred.finish(&mut p);
        assert_eq!((p, x), (p0, StateVector::zeros()));
    }
}
