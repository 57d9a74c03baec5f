//! The EKF's guard on its covariance after each measurement update. A full Cholesky
//! factorisation of the 68×68 P (the proof that P is still positive definite) costs
//! about as much as the update itself, so it runs on a cadence: every
//! [`CHOLESKY_EVERY_UPDATES`] updates, counted (not timed) so that a run is
//! deterministic. Every update gets the cheap part — each diagonal entry finite and
//! positive, which every positive definite matrix has — and a P that fails it is not
//! positive definite, so it is reported at once without waiting for the cadence.

use super::layout::{Covariance, N};
use nalgebra::Cholesky;

/// Measurement updates between two full Cholesky checks of P. Between them, a P that
/// lost definiteness with its diagonal still positive goes on for at most this many
/// updates (its mean still checked for finiteness at every one).
pub const CHOLESKY_EVERY_UPDATES: u32 = 64;

/// Counts the updates since the last full check.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CovarianceCheck {
    updates_since_full: u32,
}

/// Every diagonal entry of `p` finite and positive (necessary for positive
/// definiteness; O(N)).
pub fn diagonal_positive(p: &Covariance) -> bool {
    (0..N).all(|i| {
        let d = p[(i, i)];
        d.is_finite() && d > 0.0
    })
}

impl CovarianceCheck {
    /// Whether `p`, just updated, must be reset: its diagonal fails
    /// [`diagonal_positive`], or this is the [`CHOLESKY_EVERY_UPDATES`]th update since the
    /// last full check and Cholesky fails on it.
    pub fn fails(&mut self, p: &Covariance) -> bool {
        if !diagonal_positive(p) {
            self.updates_since_full = 0;
            return true;
        }
        self.updates_since_full += 1;
        if self.updates_since_full < CHOLESKY_EVERY_UPDATES {
            return false;
        }
        self.updates_since_full = 0;
        Cholesky::new(*p).is_none()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn positive_definite() -> Covariance {
        let mut p = Covariance::identity();
        for i in 0..N - 1 {
            p[(i, i + 1)] = 0.3;
            p[(i + 1, i)] = 0.3;
        }
        p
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
        let failed_at = (1..=CHOLESKY_EVERY_UPDATES).find(|_| check.fails(&p));
        assert_eq!(failed_at, Some(CHOLESKY_EVERY_UPDATES - 5));
    }
}
