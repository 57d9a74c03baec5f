//! Communication steps in whole ticks. Inside an FMU the model steps tick by tick, exactly
//! as `skyloop sim` does, so a `doStep` must cover a whole number n ≥ 1 of ticks and start
//! at the FMU's present time. Importers compute times in floating point (FMPy's
//! `(n + 1)·h − n·h` is not `h`), so both checks allow a rounding error of `1e-9·max(1, n)`
//! seconds — at most a thousandth of a tick, so that a long run's tolerance never reaches
//! a neighbouring tick.

use crate::error::SlaveError;

/// The rounding error allowed on a time that spans `n` ticks of `tick_s`, s.
fn tolerance_s(n: f64, tick_s: f64) -> f64 {
    (1e-9 * n.max(1.0)).min(1e-3 * tick_s)
}

/// The number of ticks in a communication step of `step_s`, or why it is refused.
pub fn step_ticks(step_s: f64, tick_s: f64) -> Result<u64, SlaveError> {
    let refused = SlaveError::StepSize { step_s, tick_s };
    if !(step_s.is_finite() && step_s > 0.0) {
        return Err(refused);
    }
    let n = (step_s / tick_s).round();
    if n < 1.0 || n >= u64::MAX as f64 || (step_s - n * tick_s).abs() > tolerance_s(n, tick_s) {
        return Err(refused);
    }
    Ok(n as u64)
}

/// Checks that a step starting at `given_s` starts at `present_s`, the time of tick
/// `tick`.
pub fn check_communication_point(
    given_s: f64,
    present_s: f64,
    tick: u64,
    tick_s: f64,
) -> Result<(), SlaveError> {
    if given_s.is_finite() && (given_s - present_s).abs() <= tolerance_s(tick as f64, tick_s) {
        Ok(())
    } else {
        Err(SlaveError::CommunicationPoint { given_s, present_s })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: f64 = 1e-3;

    #[test]
    fn whole_ticks_are_accepted_with_rounding_error() {
        assert_eq!(step_ticks(1e-3, T), Ok(1));
        assert_eq!(step_ticks(5e-3, T), Ok(5));
        // FMPy's step between its regular points 2 and 3.
        assert_eq!(step_ticks(0.003 - 0.002, T), Ok(1));
        assert_eq!(step_ticks(1e-3 + 5e-10, T), Ok(1));
        assert_eq!(step_ticks(3600.0, T), Ok(3_600_000));
    }

    #[test]
    fn fractions_of_a_tick_zero_and_nonsense_are_refused() {
        for h in [
            0.5e-3,
            1.5e-3,
            1e-3 + 2e-9,
            0.0,
            -1e-3,
            f64::NAN,
            f64::INFINITY,
            1e-7,
        ] {
            assert!(step_ticks(h, T).is_err(), "{h}");
        }
        let e = step_ticks(1.5e-3, T).unwrap_err().to_string();
        assert!(
            e.contains("0.0015 s is not a positive whole number of ticks of 0.001 s"),
            "{e}"
        );
    }

    #[test]
    fn the_tolerance_never_reaches_a_neighbouring_tick() {
        // After an hour, 1e-9·n would be 3.6 ms; the cap keeps it at 1 µs.
        let k = 3_600_000u64;
        let t = k as f64 * T;
        assert!(check_communication_point(t + 0.9e-6, t, k, T).is_ok());
        assert!(check_communication_point(t + 2e-6, t, k, T).is_err());
        assert!(step_ticks(3600.0 + 2e-6, T).is_err());
    }

    #[test]
    fn a_step_must_start_at_the_present_time() {
        assert!(check_communication_point(0.005, 5.0 * T, 5, T).is_ok());
        assert!(check_communication_point(0.004, 5.0 * T, 5, T).is_err());
        assert!(check_communication_point(f64::NAN, 0.0, 0, T).is_err());
        let e = check_communication_point(0.004, 0.005, 5, T)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "currentCommunicationPoint 0.004 s is not the FMU's present time 0.005 s"
            ),
            "{e}"
        );
    }
}
