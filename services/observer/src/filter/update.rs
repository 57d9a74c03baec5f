//! The measurement update, one scalar channel at a time (the noise of the channels is
//! independent, so R is diagonal), with the covariance in Joseph form
//! `P ← (I − k h) P (I − k h)ᵀ + k r kᵀ`, which stays symmetric positive semi-definite for
//! any gain. Written out with `a = P hᵀ` and `s = h a + r` it is
//! `P − k aᵀ − a kᵀ + s k kᵀ`: O(n²) per channel, computed on one triangle and mirrored.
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
    for (i, v) in h.entries() {
        a.axpy(v, &p.column(i), 1.0);
    }
    let s = h.dot(&a) + r;
    if !(s > 0.0 && s.is_finite()) {
        return None;
    }
    let k = a / s;
    x.axpy(nu, &k, 1.0);
    for c in 0..N {
        let (kc, ac) = (k[c], a[c]);
        for rr in 0..=c {
            let v = p[(rr, c)] - k[rr] * ac - a[rr] * kc + s * k[rr] * kc;
            p[(rr, c)] = v;
            p[(c, rr)] = v;
        }
    }
    Some(nu * nu / s)
}
