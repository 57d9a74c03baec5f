//! The default step control against a much finer solution of the same model: fixed ROS2
//! steps of 1/256 ms (the reference converges: halving it again changes the heave
//! acceleration by ~2e-4 relative). The paper's indicators must agree closely.

use crate::common;

use skyloop_model::{simulate, LawKind, VehicleModel};

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn fine_model() -> VehicleModel {
    let mut fine = common::reference_config();
    fine.integrator.min_substeps = 256;
    fine.integrator.max_substeps = 256;
    VehicleModel::new(&fine).unwrap()
}

#[test]
fn default_step_control_matches_a_fine_reference_on_the_bump() {
    let default_model = common::reference_model();
    let fine_model = fine_model();
    let scenario = common::bump_at(12.0);
    for law in [LawKind::Passive, LawKind::SkyhookNonlinear] {
        let ours = simulate(&default_model, &scenario, law);
        let reference = simulate(&fine_model, &scenario, law);
        let (m, r) = (&ours.metrics, &reference.metrics);
        for (name, a, b) in [
            ("heave rms", m.heave_acc_rms, r.heave_acc_rms),
            ("pitch rms", m.pitch_acc_rms, r.pitch_acc_rms),
            ("roll rms", m.roll_acc_rms, r.roll_acc_rms),
        ] {
            assert!(relative(a, b) < 0.005, "{law} {name}: {a} vs {b}");
        }
        for (name, a, b) in [
            ("heave max", m.heave_acc_max, r.heave_acc_max),
            ("pitch max", m.pitch_acc_max, r.pitch_acc_max),
            ("roll max", m.roll_acc_max, r.roll_acc_max),
        ] {
            assert!(relative(a, b) < 0.02, "{law} {name}: {a} vs {b}");
        }
        let z_max = reference
            .samples
            .iter()
            .fold(0.0f64, |acc, s| acc.max(s.state.heave_m().abs()));
        let z_err = ours
            .samples
            .iter()
            .zip(&reference.samples)
            .fold(0.0f64, |acc, (a, b)| {
                acc.max((a.state.heave_m() - b.state.heave_m()).abs())
            });
        assert!(
            z_err < 0.03 * z_max,
            "{law}: heave trajectory error {z_err} of {z_max}"
        );
    }
}

#[test]
fn one_fixed_step_per_tick_is_visibly_worse_than_the_step_control() {
    // The reason the step control exists: one ROS2 step per tick misses the friction
    // transitions.
    let mut coarse = common::reference_config();
    coarse.integrator.max_substeps = 1;
    let coarse_model = VehicleModel::new(&coarse).unwrap();
    let scenario = common::bump_at(12.0);
    let reference = simulate(&fine_model(), &scenario, LawKind::Passive)
        .metrics
        .roll_acc_rms;
    let coarse_err = relative(
        simulate(&coarse_model, &scenario, LawKind::Passive)
            .metrics
            .roll_acc_rms,
        reference,
    );
    let ours_err = relative(
        simulate(&common::reference_model(), &scenario, LawKind::Passive)
            .metrics
            .roll_acc_rms,
        reference,
    );
    assert!(
        coarse_err > 5.0 * ours_err,
        "coarse {coarse_err:e}, adaptive {ours_err:e}"
    );
}
