//! The measurement update, one scalar channel at a time (the noise of the channels is
//! independent, so R is diagonal), with the covariance in Joseph form
//! `P ← (I − k h) P (I − k h)ᵀ + k r kᵀ`, which stays symmetric positive semi-definite for
//! any gain. Written out with `a = P hᵀ` and `s = h a + r` it is
//! `P − k aᵀ − a kᵀ + s k kᵀ`: O(n²) per channel, over whole contiguous columns, written
//! so that it keeps P exactly symmetric.
//!
//! The innovations of a sequential update are those of the batch update with the
//! measurement linearised at the prediction, and their normalised squares add up to the
//! batch NIS `νᵀ S⁻¹ ν`.

use super::layout::{Covariance, StateVector, N};
use super::linearisation::SparseRow;

/// One channel's update: `x`, `P` updated in place with the linearised innovation `nu`
/// (measured − predicted at x) of a channel with H row `h` and noise variance `r`.
/// Returns `ν²/s`, or `None` (and leaves `x`, `P` alone) if `s` is not positive.
pub fn update_scalar(
    x: &mut StateVector,
    p: &mut Covariance,
    h: &SparseRow,
    nu: f64,
    r: f64,
) -> Option<f64> {
    let mut a = StateVector::zeros();
    {
        let ps = p.as_slice();
        for (i, v) in h.entries() {
            for (ar, &pc) in a.iter_mut().zip(&ps[i * N..(i + 1) * N]) {
                *ar += v * pc;
            }
        }
    }
    let s = h.dot(&a) + r;
    if !(s > 0.0 && s.is_finite()) {
        return None;
    }
    let k = a / s;
    x.axpy(nu, &k, 1.0);
    // Joseph: P − (k aᵀ + a kᵀ) + q qᵀ with q = k√s, over whole contiguous columns.
    // Every term is the same product pair at (r, c) and (c, r), so a symmetric P stays
    // symmetric to the last bit.
    let q = k * s.sqrt();
    let (ks, as_, qs) = (k.as_slice(), a.as_slice(), q.as_slice());
    let pm = p.as_mut_slice();
    for c in 0..N {
        let (kc, ac, qc) = (ks[c], as_[c], qs[c]);
        let col = &mut pm[c * N..(c + 1) * N];
        for r in 0..N {
            col[r] += qs[r] * qc - (ks[r] * ac + as_[r] * kc);
        }
    }
    Some(nu * nu / s)
}
