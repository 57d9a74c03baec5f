//! The closed-form skyhook forces (Eq. 19, A1–A3 as corrected in docs/design.md §4) solve the
//! paper's 4×4 system (18): checked against a numerical solve for asymmetric geometry.

use crate::common;

use nalgebra::{Matrix4, Vector4};
use skyloop_model::laws::{skyhook_forces_n, LawParams, StiffnessSums};

fn asymmetric_params() -> LawParams {
    let mut p = LawParams::from_model(&common::reference_model());
    p.l1_m = 2.7;
    p.l7_m = 3.1;
    p.d_right_m = 1.1;
    p.d_left_m = 1.35;
    p.zeta_heave = 0.8;
    p.zeta_pitch = 1.2;
    p.zeta_roll = 0.6;
    p
}

#[test]
fn closed_form_forces_solve_system_18() {
    let p = asymmetric_params();
    let sums = StiffnessSums {
        right_n_m: 6.1e5,
        left_n_m: 7.3e5,
        right_moment_n_m: 2.2e6,
        left_moment_n_m: 2.9e6,
    };
    let (zdot, phidot, thetadot) = (0.31, -0.12, 0.07);
    let f = skyhook_forces_n(&p, &sums, zdot, phidot, thetadot);

    let (l1, l7, dr, dl) = (p.l1_m, p.l7_m, p.d_right_m, p.d_left_m);
    let h =
        2.0 * p.zeta_heave * (p.sprung_mass_kg * (sums.right_n_m + sums.left_n_m)).sqrt() * zdot;
    let m = 2.0
        * p.zeta_pitch
        * (p.pitch_inertia_kg_m2 * (sums.right_moment_n_m + sums.left_moment_n_m)).sqrt()
        * phidot;
    let r = 2.0
        * p.zeta_roll
        * (p.roll_inertia_kg_m2 * (dr * dr * sums.right_n_m + dl * dl * sums.left_n_m)).sqrt()
        * thetadot;
    // Unknowns [F_r1, F_r7, F_l1, F_l7]; rows: (9), (13), (15), (17).
    let a = Matrix4::new(
        1.0, 1.0, 1.0, 1.0, //
        -l1, l7, -l1, l7, //
        dr, dr, -dl, -dl, //
        -dr, dr, dl, -dl,
    );
    let solved = a
        .lu()
        .solve(&Vector4::new(h, m, r, 0.0))
        .expect("system (18) is regular");
    for k in 0..4 {
        assert!(
            (f[k] - solved[k]).abs() < 1e-9 * solved.amax(),
            "F[{k}]: {} vs {}",
            f[k],
            solved[k]
        );
    }
}

#[test]
fn pure_heave_rate_loads_all_dampers_in_extension() {
    let p = asymmetric_params();
    let sums = StiffnessSums {
        right_n_m: 6e5,
        left_n_m: 6e5,
        right_moment_n_m: 2e6,
        left_moment_n_m: 2e6,
    };
    let f = skyhook_forces_n(&p, &sums, 0.2, 0.0, 0.0);
    assert!(f.iter().all(|&x| x > 0.0), "{f:?}");
    let f = skyhook_forces_n(&p, &sums, 0.0, 0.0, 0.0);
    assert!(f.iter().all(|&x| x == 0.0));
}
