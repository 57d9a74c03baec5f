//! The measurement update, one scalar channel at a time (the noise of the channels is
//! independent, so R is diagonal). With `a = P hᵀ`, `s = h a + r` and the optimal gain
//! `k = a / s`, the Joseph form `P ← (I − k h) P (I − k h)ᵀ + k r kᵀ` is exactly
//! `P − a aᵀ / s` = `P − a kᵀ`, which is what is computed: one triangle (row ≤ column),
//! a multiply and a subtract per entry, then mirrored, so that P is exactly symmetric by
//! construction — about a sixth of the work of the Joseph form written out over the
//! whole matrix. The Joseph form's advantage, staying positive semi-definite under
//! rounding and for any gain, is not needed here: the gain is the optimal one and the
//! EKF checks P's definiteness itself (its diagonal after every update, a Cholesky
//! factorisation every `CHOLESKY_EVERY_UPDATES`, a reset to the initial covariance on
//! failure; see `covariance_check.rs`).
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
    subtract_outer_symmetric(p, &a, &k);
    Some(nu * nu / s)
}

/// `P ← P − a kᵀ` for `k` parallel to `a` (so the product is symmetric): the upper
/// triangle over contiguous column prefixes, then mirrored into the lower one.
fn subtract_outer_symmetric(p: &mut Covariance, a: &StateVector, k: &StateVector) {
    let (as_, ks) = (a.as_slice(), k.as_slice());
    let pm = p.as_mut_slice();
    for c in 0..N {
        let kc = ks[c];
        for (pr, &ar) in pm[c * N..=c * N + c].iter_mut().zip(as_) {
            *pr -= ar * kc;
        }
    }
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
        let nis = update_scalar(&mut x, &mut p, &h, 0.01, r).unwrap();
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

    #[test]
    fn a_non_positive_innovation_variance_leaves_the_estimate_alone() {
        let p0 = Covariance::zeros();
        let mut p = p0;
        let mut x = StateVector::zeros();
        assert_eq!(update_scalar(&mut x, &mut p, &row(), 1.0, 0.0), None);
        assert_eq!(p, p0);
        assert_eq!(x, StateVector::zeros());
    }
}
