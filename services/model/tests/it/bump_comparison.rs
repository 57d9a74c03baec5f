//! The paper's central claim on the bump (Tables 2–4): the nonlinear skyhook law lowers
//! the RMS of the body's vertical acceleration below passive at every speed, 12–16 m/s.

use crate::common;

use skyloop_model::{simulate, LawKind};

#[test]
fn nonlinear_skyhook_lowers_heave_rms_below_passive_at_every_speed() {
    let model = common::reference_model();
    for speed in [12.0, 13.0, 14.0, 15.0, 16.0] {
        let scenario = common::bump_at(speed);
        let passive = simulate(&model, &scenario, LawKind::Passive).metrics;
        let nonlinear = simulate(&model, &scenario, LawKind::SkyhookNonlinear).metrics;
        assert_eq!(passive.samples, 5000);
        assert!(
            nonlinear.heave_acc_rms < passive.heave_acc_rms,
            "{speed} m/s: nonlinear {} ≥ passive {}",
            nonlinear.heave_acc_rms,
            passive.heave_acc_rms
        );
        // The controller acts only where it can dissipate: never more than i_max.
        assert!(nonlinear.current_mean_a > 0.0 && nonlinear.current_mean_a <= 2.0);
        assert_eq!(passive.current_mean_a, 0.0);
    }
}

#[test]
fn bump_puts_the_bilateral_tyres_briefly_in_tension() {
    // docs/design.md §3: the bilateral tyre goes into tension on the bump; the run reports it.
    let out = simulate(
        &common::reference_model(),
        &common::bump_at(12.0),
        LawKind::Passive,
    );
    assert!(
        out.metrics.ground_force_min_n < 0.0,
        "{}",
        out.metrics.ground_force_min_n
    );
    assert!(out.metrics.dynamic_wheel_load_max_n > 1e4);
}
