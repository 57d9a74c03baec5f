//! The EKF's guard on its covariance after each measurement update. A full Cholesky
//! factorisation of the 68×68 P (the proof that P is still positive definite) costs
//! about as much as the update itself, so it runs on a cadence and is spread over
//! several updates: every [`CHOLESKY_EVERY_UPDATES`] updates a copy of P is taken, and
//! the next [`CHOLESKY_SLICES`] updates each factor a slice of its columns (left-looking,
//! the slices of about equal work), so that no single step carries the whole
//! factorisation. Everything is counted, not timed, so that a run is deterministic.
//! Every update gets the cheap part — each diagonal entry finite and positive, which
//! every positive definite matrix has — and a P that fails it is not positive definite,
//! so it is reported at once without waiting for the cadence. A copy found not positive
//! definite is reported on the update that finishes its factorisation.

use super::layout::{Covariance, N};
use skyloop_shared_types::messages::{CovarianceCheckKeyframe, ObserverKeyframe};

/// Measurement updates between two copies of P taken for the full Cholesky check.
/// A P that lost definiteness with its diagonal still positive goes on for at most
/// `CHOLESKY_EVERY_UPDATES + CHOLESKY_SLICES` updates (its mean still checked for
/// finiteness at every one).
pub const CHOLESKY_EVERY_UPDATES: u32 = 64;

/// Updates over which one factorisation is spread (the copy is factored in this many
/// slices of about equal work, one per update after the copy).
pub const CHOLESKY_SLICES: u32 = 8;

const _: () = assert!(CHOLESKY_SLICES >= 1 && CHOLESKY_SLICES < CHOLESKY_EVERY_UPDATES);

/// Counts the updates since the last copy and holds the factorisation in progress.
#[derive(Debug, Clone)]
pub struct CovarianceCheck {
    updates_since_copy: u32,
    /// The copy of P being factored: its lower triangle becomes L column by column.
    factor: Covariance,
    /// Columns of `factor` already factored (`N` when none is in progress).
    factored_columns: usize,
}

impl Default for CovarianceCheck {
    fn default() -> Self {
        Self {
            updates_since_copy: 0,
            factor: Covariance::zeros(),
            factored_columns: N,
        }
    }
}

/// Every diagonal entry of `p` finite and positive (necessary for positive
/// definiteness; O(N)).
#[inline(always)]
pub fn diagonal_positive(p: &Covariance) -> bool {
    (0..N).all(|i| {
        let d = p[(i, i)];
        d.is_finite() && d > 0.0
    })
}

/// Multiply-adds of the left-looking Cholesky's column `j` (`j` earlier columns over
/// `N − j` rows), plus one for the division, so that every column counts.
const fn column_work(j: usize) -> usize {
    j * (N - j) + (N - j)
}

/// Multiply-adds of the whole factorisation.
const TOTAL_WORK: usize = {
    let mut total = 0;
    let mut j = 0;
    while j < N {
        total += column_work(j);
        j += 1;
    }
    total
};

/// Factors column `j` of the left-looking Cholesky factorisation in place in the lower
/// triangle of `a` (columns `0..j` already hold L): `L[j.., j] = (A[j.., j] − Σ_k
/// L[j.., k]·L[j, k]) / L[j, j]`. False if the pivot is not finite and positive, i.e. `a`
/// is not (numerically) positive definite.
#[inline(always)]
fn factor_column(a: &mut Covariance, j: usize) -> bool {
    let m = a.as_mut_slice();
    let (done, rest) = m.split_at_mut(j * N);
    let column = &mut rest[j..N];
    for k in 0..j {
        let earlier = &done[k * N + j..(k + 1) * N];
        let ljk = earlier[0];
        for (c, &e) in column.iter_mut().zip(earlier) {
            *c -= e * ljk;
        }
    }
    let pivot = column[0];
    if !(pivot.is_finite() && pivot > 0.0) {
        return false;
    }
    let d = pivot.sqrt();
    column[0] = d;
    let inv = 1.0 / d;
    for c in &mut column[1..] {
        *c *= inv;
    }
    true
}

#[cfg(test)]
/// Whether `p` is positive definite by a Cholesky factorisation done all at once (the
/// reference of the sliced one; the factor is left in `p`'s lower triangle).
pub fn cholesky_in_place(p: &mut Covariance) -> bool {
    (0..N).all(|j| factor_column(p, j))
}

impl CovarianceCheck {
    /// Its state, for a keyframe: the cadence's count, the columns factored and, while a
    /// factorisation is in progress, the lower triangle of the copy (zeros otherwise).
    pub(crate) fn save(&self, out: &mut CovarianceCheckKeyframe) {
        out.updates_since_copy = self.updates_since_copy;
        out.factored_columns = self.factored_columns as u32;
        let in_progress = self.factored_columns < N;
        for c in 0..N {
            for r in c..N {
                out.factor_lower[ObserverKeyframe::lower_index(r, c)] = if in_progress {
                    self.factor[(r, c)]
                } else {
                    0.0
                };
            }
        }
    }

    /// Back to the state [`CovarianceCheck::save`] gave, which must be one a check can
    /// be in (`updates_since_copy` below [`CHOLESKY_EVERY_UPDATES`], `factored_columns`
    /// at most `N`: see [`CovarianceCheck::is_possible`]). The upper triangle of the copy
    /// is never read; it is zeroed.
    pub(crate) fn restore(&mut self, saved: &CovarianceCheckKeyframe) {
        self.updates_since_copy = saved.updates_since_copy;
        self.factored_columns = saved.factored_columns as usize;
        self.factor = Covariance::zeros();
        for c in 0..N {
            for r in c..N {
                self.factor[(r, c)] = saved.factor_lower[ObserverKeyframe::lower_index(r, c)];
            }
        }
    }

    /// Whether a check can be in `saved`'s state after an update; the rule it breaks if
    /// not.
    pub(crate) fn is_possible(saved: &CovarianceCheckKeyframe) -> Result<(), &'static str> {
        if saved.updates_since_copy >= CHOLESKY_EVERY_UPDATES {
            return Err("updates_since_copy must be below CHOLESKY_EVERY_UPDATES (64)");
        }
        if saved.factored_columns as usize > N {
            return Err("factored_columns must be at most the 68 filter states");
        }
        Ok(())
    }

    /// Whether `p`, just updated, must be reset: its diagonal fails
    /// [`diagonal_positive`], or this update finishes the factorisation of a copy of
    /// P and the copy is not positive definite. On every
    /// [`CHOLESKY_EVERY_UPDATES`]th update a new copy is taken; the
    /// [`CHOLESKY_SLICES`] updates after it each factor a slice of it.
    #[inline(always)]
    pub fn fails(&mut self, p: &Covariance) -> bool {
        if !diagonal_positive(p) {
            self.updates_since_copy = 0;
            self.factored_columns = N;
            return true;
        }
        self.updates_since_copy += 1;
        if self.updates_since_copy >= CHOLESKY_EVERY_UPDATES {
            self.updates_since_copy = 0;
            self.factor.copy_from(p);
            self.factored_columns = 0;
            return false;
        }
        if self.factored_columns == N {
            return false;
        }
        let slice = self.updates_since_copy.min(CHOLESKY_SLICES) as usize;
        let target = TOTAL_WORK * slice / CHOLESKY_SLICES as usize;
        let mut done: usize = (0..self.factored_columns).map(column_work).sum();
        while self.factored_columns < N && done < target {
            let j = self.factored_columns;
            if !factor_column(&mut self.factor, j) {
                self.factored_columns = N;
                return true;
            }
            done += column_work(j);
            self.factored_columns += 1;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Cholesky;

    fn positive_definite() -> Covariance {
        let mut p = Covariance::identity();
        for i in 0..N - 1 {
            p[(i, i + 1)] = 0.3;
            p[(i + 1, i)] = 0.3;
        }
        p
    }

    /// A dense positive definite matrix with entries of mixed scales.
    fn dense_positive_definite() -> Covariance {
        let g = Covariance::from_fn(|r, c| (((r * 31 + c * 17) % 23) as f64 - 11.0) * 1e-2);
        let mut p = g * g.transpose() + Covariance::identity() * 1e-3;
        for c in 0..N {
            for r in 0..N {
                p[(r, c)] *= 10f64.powi((r % 5) as i32 - 3) * 10f64.powi((c % 5) as i32 - 3);
            }
        }
        p
    }

    #[test]
    fn the_column_factorisation_equals_nalgebras_cholesky() {
        let p = dense_positive_definite();
        let reference = Cholesky::new(p).expect("positive definite").l();
        let mut l = p;
        assert!(cholesky_in_place(&mut l));
        for c in 0..N {
            for r in c..N {
                let scale = reference[(c, c)].abs().max(reference[(r, r)].abs());
                let error = (l[(r, c)] - reference[(r, c)]).abs();
                assert!(error <= 1e-12 * scale, "({r}, {c}): {error:e}");
            }
        }
    }

    #[test]
    fn the_slices_cover_every_column_once_in_about_equal_work() {
        let mut check = CovarianceCheck::default();
        let p = dense_positive_definite();
        for _ in 0..CHOLESKY_EVERY_UPDATES {
            assert!(!check.fails(&p));
        }
        assert_eq!(check.factored_columns, 0, "the copy is taken");
        let mut work = Vec::new();
        for _ in 0..CHOLESKY_SLICES {
            let before: usize = (0..check.factored_columns).map(column_work).sum();
            assert!(!check.fails(&p));
            let after: usize = (0..check.factored_columns).map(column_work).sum();
            work.push(after - before);
        }
        assert_eq!(check.factored_columns, N);
        let mut reference = p;
        assert!(cholesky_in_place(&mut reference));
        assert_eq!(check.factor.lower_triangle(), reference.lower_triangle());
        let largest_column = (0..N).map(column_work).max().unwrap();
        for w in &work {
            assert!(
                w.abs_diff(TOTAL_WORK / CHOLESKY_SLICES as usize) <= largest_column,
                "slices {work:?} of {TOTAL_WORK}"
            );
        }
    }

    #[test]
    fn a_positive_definite_covariance_passes_every_update_and_every_full_check() {
        let mut check = CovarianceCheck::default();
        let p = positive_definite();
        for k in 0..3 * CHOLESKY_EVERY_UPDATES {
            assert!(!check.fails(&p), "update {k}");
        }
    }

    #[test]
    fn a_non_finite_or_non_positive_diagonal_fails_at_once() {
        for bad in [f64::NAN, f64::INFINITY, 0.0, -1e-9] {
            let mut check = CovarianceCheck::default();
            let mut p = positive_definite();
            assert!(!check.fails(&p));
            p[(37, 37)] = bad;
            assert!(check.fails(&p), "diagonal {bad}");
        }
    }

    #[test]
    fn a_covariance_not_positive_definite_with_a_positive_diagonal_fails_within_the_cadence() {
        let mut check = CovarianceCheck::default();
        // Start the count somewhere inside a cadence.
        for _ in 0..5 {
            assert!(!check.fails(&positive_definite()));
        }
        let mut p = positive_definite();
        p[(3, 9)] = 2.0; // |ρ| > 1 between states 3 and 9: indefinite, diagonal still 1
        p[(9, 3)] = 2.0;
        assert!(diagonal_positive(&p));
        let failed_at = (1..=CHOLESKY_EVERY_UPDATES + CHOLESKY_SLICES).find(|_| check.fails(&p));
        let copied_at = CHOLESKY_EVERY_UPDATES - 5;
        let failed_at = failed_at.expect("found within the cadence");
        assert!(
            failed_at > copied_at && failed_at <= copied_at + CHOLESKY_SLICES,
            "failed at {failed_at}"
        );
    }
}
