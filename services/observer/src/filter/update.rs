//! The measurement update, one scalar channel at a time (the noise of the channels is
//! independent, so R is diagonal). With `a = P hᵀ`, `s = h a + r` and the optimal gain
//! `k = a / s`, the Joseph form `P ← (I − k h) P (I − k h)ᵀ + k r kᵀ` is exactly
//! `P − a aᵀ / s` = `P − a kᵀ`, which is what is computed, on the upper triangle only
//! (row ≤ column, a multiply and a subtract per entry): the channels of one measurement
//! read and write only that triangle (`a` gathered from it), and [`mirror_upper`] copies
//! it into the lower one once after the last channel, so that P is exactly symmetric by
//! construction — about a sixth of the work of the Joseph form written out over the
//! whole matrix, and one mirror per measurement instead of one per channel. The Joseph
//! form's advantage, staying positive semi-definite under rounding and for any gain, is
//! not needed here: the gain is the optimal one and the EKF checks P's definiteness
//! itself (its diagonal after every update, a Cholesky factorisation every
//! `CHOLESKY_EVERY_UPDATES`, a reset to the initial covariance on failure; see
//! `covariance_check.rs`).
//!
//! [`ChannelUpdates`] stores two channels' updates in one pass over the triangle, with
//! the operations of each entry those of the one-at-a-time updates, in their order.
//!
//! The innovations of a sequential update are those of the batch update with the
//! measurement linearised at the prediction, and their normalised squares add up to the
//! batch NIS `νᵀ S⁻¹ ν`.

use super::layout::{Covariance, StateVector, N};
use super::linearisation::SparseRow;

/// Which of P's entries hold it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stored {
    /// All of them (P symmetric, as after the propagation or [`mirror_upper`]).
    Whole,
    /// The upper triangle (row ≤ column); the lower one is stale.
    Upper,
}

/// The channels of one measurement updated in turn (see [`ChannelUpdates::update`]),
/// with P's upper triangle rewritten once per two channels: a channel's `a`, `k` are
/// kept pending (x is updated at once), the next channel's `a = P hᵀ` reads each entry
/// of P as `p − a₁ k₁` (the very operation storing the first update would have done),
/// and one pass then stores `(p − a₁ k₁) − a₂ k₂` per entry. Every entry goes through
/// the same floating-point operations in the same order as in updates made one at a
/// time, so P, x and the NIS are the same to the bit, with half the passes over the
/// triangle. [`ChannelUpdates::flush`] stores a pending update alone, before anything
/// but [`ChannelUpdates::upper`] reads P or anything writes it.
pub struct ChannelUpdates {
    a: StateVector,
    k: StateVector,
    pending: bool,
    fuse: bool,
}

impl ChannelUpdates {
    /// Updates fused in pairs (`fuse`), or stored one at a time.
    pub fn new(fuse: bool) -> Self {
        Self {
            a: StateVector::zeros(),
            k: StateVector::zeros(),
            pending: false,
            fuse,
        }
    }

    /// Entry `(r, c)` (`r ≤ c`) of P's upper triangle with the pending update applied.
    #[inline(always)]
    pub fn upper(&self, p: &Covariance, r: usize, c: usize) -> f64 {
        if self.pending {
            p[(r, c)] - self.a[r] * self.k[c]
        } else {
            p[(r, c)]
        }
    }

    /// One channel's update: `x` and the upper triangle of `P` updated in place with the
    /// linearised innovation `nu` (measured − predicted at x) of a channel with H row
    /// `h` and noise variance `r`. P is read where `stored` says it is held (with the
    /// pending update, if any, applied), and its lower triangle is left as it was
    /// ([`mirror_upper`] after [`ChannelUpdates::flush`] makes P whole again). Returns
    /// `ν²/s`, or `None` (and leaves `x`, `P` and what is pending alone) if `s` is not
    /// positive.
    #[inline(always)]
    pub fn update(
        &mut self,
        x: &mut StateVector,
        p: &mut Covariance,
        stored: Stored,
        h: &SparseRow,
        nu: f64,
        r: f64,
    ) -> Option<f64> {
        let a = if self.pending {
            times_row_pending(p, h, &self.a, &self.k)
        } else {
            times_row(p, stored, h)
        };
        let s = h.dot(&a) + r;
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        let k = a / s;
        x.axpy(nu, &k, 1.0);
        if self.pending {
            subtract_two_outer_upper(p, &self.a, &self.k, &a, &k);
            self.pending = false;
        } else if self.fuse {
            (self.a, self.k, self.pending) = (a, k, true);
        } else {
            subtract_outer_upper(p, &a, &k);
        }
        Some(nu * nu / s)
    }

    /// Stores the pending update, if any, in P's upper triangle.
    #[inline(always)]
    pub fn flush(&mut self, p: &mut Covariance) {
        if self.pending {
            subtract_outer_upper(p, &self.a, &self.k);
            self.pending = false;
        }
    }
}

/// `P hᵀ` for the symmetric P held as `stored`: column `i` of P is stored column `i`
/// (whole), or its prefix `0..=i` and then row `i` of the columns after it (upper).
/// Each entry of the result adds the row's terms in the row's order, so both give the
/// same sums to the bit.
#[inline(always)]
fn times_row(p: &Covariance, stored: Stored, h: &SparseRow) -> StateVector {
    let mut a = StateVector::zeros();
    let ps = p.as_slice();
    let am = a.as_mut_slice();
    for (i, v) in h.entries() {
        let prefix = match stored {
            Stored::Whole => N - 1,
            Stored::Upper => i,
        };
        for (ar, &pc) in am[..=prefix].iter_mut().zip(&ps[i * N..=i * N + prefix]) {
            *ar += v * pc;
        }
        for (r, ar) in am.iter_mut().enumerate().skip(prefix + 1) {
            *ar += v * ps[r * N + i];
        }
    }
    a
}

/// [`times_row`] on the upper triangle of `P − a₁ k₁ᵀ`, each entry of which is formed
/// as [`subtract_outer_upper`] would store it.
#[inline(always)]
fn times_row_pending(
    p: &Covariance,
    h: &SparseRow,
    a1: &StateVector,
    k1: &StateVector,
) -> StateVector {
    let mut a = StateVector::zeros();
    let ps = p.as_slice();
    let (a1, k1) = (a1.as_slice(), k1.as_slice());
    let am = a.as_mut_slice();
    for (i, v) in h.entries() {
        let k1i = k1[i];
        for ((ar, &pc), &a1r) in am[..=i].iter_mut().zip(&ps[i * N..=i * N + i]).zip(a1) {
            *ar += v * (pc - a1r * k1i);
        }
        let a1i = a1[i];
        for (r, ar) in am.iter_mut().enumerate().skip(i + 1) {
            *ar += v * (ps[r * N + i] - a1i * k1[r]);
        }
    }
    a
}

/// [`subtract_outer_upper`] with `a₁, k₁` and then with `a₂, k₂`, in one pass.
#[inline(always)]
fn subtract_two_outer_upper(
    p: &mut Covariance,
    a1: &StateVector,
    k1: &StateVector,
    a2: &StateVector,
    k2: &StateVector,
) {
    let (a1, k1, a2, k2) = (a1.as_slice(), k1.as_slice(), a2.as_slice(), k2.as_slice());
    let pm = p.as_mut_slice();
    for c in 0..N {
        let (k1c, k2c) = (k1[c], k2[c]);
        for ((pr, &a1r), &a2r) in pm[c * N..=c * N + c].iter_mut().zip(a1).zip(a2) {
            *pr = (*pr - a1r * k1c) - a2r * k2c;
        }
    }
}

/// `P ← P − a kᵀ` on the upper triangle, over contiguous column prefixes (`k` parallel
/// to `a`, so the product is symmetric and the lower triangle is its mirror).
#[inline(always)]
fn subtract_outer_upper(p: &mut Covariance, a: &StateVector, k: &StateVector) {
    let (as_, ks) = (a.as_slice(), k.as_slice());
    let pm = p.as_mut_slice();
    for c in 0..N {
        let kc = ks[c];
        for (pr, &ar) in pm[c * N..=c * N + c].iter_mut().zip(as_) {
            *pr -= ar * kc;
        }
    }
}

/// Copies P's upper triangle into its lower one (after the last channel's update and
/// [`ChannelUpdates::flush`]), so that P is symmetric to the last bit.
#[inline(always)]
pub fn mirror_upper(p: &mut Covariance) {
    let pm = p.as_mut_slice();
    for c in 1..N {
        for r in 0..c {
            pm[r * N + c] = pm[c * N + r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dense symmetric positive definite P with entries of mixed scales.
    fn covariance() -> Covariance {
        let g = Covariance::from_fn(|r, c| (((r * 31 + c * 17) % 23) as f64 - 11.0) * 1e-2);
        let scale = StateVector::from_fn(|i, _| 10f64.powi((i % 5) as i32 - 3));
        let mut p = g * g.transpose() + Covariance::identity();
        for c in 0..N {
            for r in 0..N {
                p[(r, c)] *= scale[r] * scale[c];
            }
        }
        p
    }

    fn row() -> SparseRow {
        let mut h = SparseRow::default();
        h.push(3, 1.0);
        h.push(20, -0.7);
        h.push(41, 2.5);
        h
    }

    /// The Joseph form written out, for the comparison.
    fn joseph(p: &Covariance, h: &SparseRow, r: f64) -> Covariance {
        let mut hv = StateVector::zeros();
        for (i, v) in h.entries() {
            hv[i] = v;
        }
        let a = p * hv;
        let s = hv.dot(&a) + r;
        let k = a / s;
        let ikh = Covariance::identity() - k * hv.transpose();
        ikh * p * ikh.transpose() + k * r * k.transpose()
    }

    #[test]
    fn the_triangle_update_equals_the_joseph_form_and_is_exactly_symmetric() {
        let p0 = covariance();
        let h = row();
        let r = 1e-4;
        let mut p = p0;
        let mut x = StateVector::zeros();
        let nis = ChannelUpdates::new(false)
            .update(&mut x, &mut p, Stored::Whole, &h, 0.01, r)
            .unwrap();
        mirror_upper(&mut p);
        assert!(nis.is_finite() && nis > 0.0);
        let reference = joseph(&p0, &h, r);
        for c in 0..N {
            for rr in 0..N {
                assert_eq!(p[(rr, c)].to_bits(), p[(c, rr)].to_bits(), "({rr}, {c})");
                let scale = (reference[(rr, rr)] * reference[(c, c)]).sqrt();
                let error = (p[(rr, c)] - reference[(rr, c)]).abs();
                assert!(
                    error <= 1e-12 * scale,
                    "({rr}, {c}): {} vs Joseph {}",
                    p[(rr, c)],
                    reference[(rr, c)]
                );
            }
        }
    }

    /// The update as it was before the upper-triangle form: the product on the triangle,
    /// mirrored after every channel.
    fn update_mirrored_each_channel(
        x: &mut StateVector,
        p: &mut Covariance,
        h: &SparseRow,
        nu: f64,
        r: f64,
    ) {
        let mut a = StateVector::zeros();
        for (i, v) in h.entries() {
            for rr in 0..N {
                a[rr] += v * p[(rr, i)];
            }
        }
        let s = h.dot(&a) + r;
        let k = a / s;
        x.axpy(nu, &k, 1.0);
        for c in 0..N {
            for rr in 0..=c {
                p[(rr, c)] -= a[rr] * k[c];
            }
        }
        mirror_upper(p);
    }

    #[test]
    fn channels_on_the_upper_triangle_mirrored_once_equal_mirroring_after_each_bit_for_bit() {
        let mut rows = [SparseRow::default(); 5];
        rows[0] = row();
        rows[1].push(0, 1.0);
        rows[1].push(7, -1.3);
        rows[2].push(67, 0.4);
        rows[2].push(12, 1.0);
        rows[3].push(5, 1.0);
        rows[3].push(5, 0.5); // repeated index: the entries add
        rows[4].push(41, 1.0); // an odd channel count: the last one is flushed alone
        for fuse in [false, true] {
            let (mut p, mut x) = (covariance(), StateVector::zeros());
            let (mut p_ref, mut x_ref) = (p, x);
            let mut updates = ChannelUpdates::new(fuse);
            for (n, h) in rows.iter().enumerate() {
                let nu = 0.01 * (n as f64 + 1.0);
                let stored = if n == 0 { Stored::Whole } else { Stored::Upper };
                updates.update(&mut x, &mut p, stored, h, nu, 1e-4).unwrap();
                update_mirrored_each_channel(&mut x_ref, &mut p_ref, h, nu, 1e-4);
            }
            updates.flush(&mut p);
            mirror_upper(&mut p);
            for (u, v) in x
                .iter()
                .chain(p.iter())
                .zip(x_ref.iter().chain(p_ref.iter()))
            {
                assert_eq!(u.to_bits(), v.to_bits(), "fuse {fuse}");
            }
        }
    }

    #[test]
    fn a_non_positive_innovation_variance_leaves_the_estimate_alone() {
        let p0 = Covariance::zeros();
        let mut p = p0;
        let mut x = StateVector::zeros();
        assert_eq!(
            ChannelUpdates::new(true).update(&mut x, &mut p, Stored::Whole, &row(), 1.0, 0.0),
            None
        );
        assert_eq!(p, p0);
        assert_eq!(x, StateVector::zeros());
    }
}
