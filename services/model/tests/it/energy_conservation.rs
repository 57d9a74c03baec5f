//! With damping and friction switched off, the model is conservative: the mechanical energy
//! (kinetic, elastic, gravitational) stays constant while the body and wheels oscillate.
//! This checks the force assembly against the potential it derives from, bilateral and
//! unilateral (the clipped ground force is still the gradient of a potential).

use crate::common;

use skyloop_model::sim::run_ticks;
use skyloop_model::{LawKind, LawParams, Plant, Road};
use skyloop_shared_types::config::GroundContact;
use skyloop_shared_types::state::{VehicleState, WHEEL0};

#[test]
fn energy_is_conserved_without_damping_or_friction() {
    let worst = conservative_energy_error(GroundContact::Bilateral, 0.3);
    assert!(worst < 5e-5, "relative energy error {worst:e}");
}

/// A unilateral wheel thrown up at 3 m/s leaves the ground (it rises ≈ 44 mm, beyond its
/// release height F_pre/k_t ≈ 18 mm) and lands again, over and over: the clipped force is
/// still conservative, and the integrator keeps the energy through every lift-off and
/// touch-down (measured 1.7e-4 over 10 s at 16 fixed steps per tick; bilateral 8.7e-6:
/// a fixed step straddles every kink).
#[test]
fn energy_is_conserved_through_lift_offs_without_damping_or_friction() {
    let worst = conservative_energy_error(GroundContact::Unilateral, 3.0);
    assert!(worst < 5e-4, "relative energy error {worst:e}");
}

/// The worst relative energy error over 10 s of the conservative model with `contact`,
/// one wheel starting at `wheel_velocity_m_s`.
fn conservative_energy_error(contact: GroundContact, wheel_velocity_m_s: f64) -> f64 {
    let mut config = common::reference_config();
    config.wheel.ground_contact = contact;
    config.wheel.ground_damping_n_s_m = 0.0;
    config.spring.q2_n_m = 0.0;
    let d = &mut config.damper;
    (
        d.a1_n_a2,
        d.a2_n_a,
        d.a3_n,
        d.c1_n_s_m_a2,
        d.c2_n_s_m_a,
        d.c3_n_s_m,
    ) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    // Fixed fine steps: the test is about the model, not the step controller.
    config.integrator.min_substeps = 16;
    config.integrator.max_substeps = 16;
    let model = skyloop_model::VehicleModel::new(&config).unwrap();

    let mut start = VehicleState::AT_REST;
    start.velocity[0] = 0.2; // heave, m/s
    start.velocity[1] = 0.05; // pitch, rad/s
    start.velocity[2] = -0.08; // roll, rad/s
    start.velocity[WHEEL0 + 3] = wheel_velocity_m_s; // one wheel
    let initial = model.mechanical_energy_j(&start);
    assert!(
        initial > 100.0,
        "the test must start with energy in the system: {initial} J"
    );

    let scenario = common::scenario("flat");
    let mut plant = Plant::new(model.clone(), Road::new(&scenario, &model)).with_state(start);
    let mut law = LawKind::Passive.instantiate(&LawParams::from_model(&model));
    let mut worst: f64 = 0.0;
    let mut lifted = false;
    run_ticks(&mut plant, law.as_mut(), 10_000, |s| {
        let e = model.mechanical_energy_j(&s.state);
        worst = worst.max((e - initial).abs() / initial);
        lifted |= s.ground_force_n[3] == 0.0;
    });
    assert_eq!(lifted, contact == GroundContact::Unilateral, "{contact:?}");
    println!("{contact:?}: relative energy error {worst:e}");
    worst
}

#[test]
fn energy_decays_with_damping_on() {
    let model = common::reference_model();
    let mut start = VehicleState::AT_REST;
    start.velocity[0] = 0.2;
    let initial = model.mechanical_energy_j(&start);
    let scenario = common::scenario("flat");
    let mut plant = Plant::new(model.clone(), Road::new(&scenario, &model)).with_state(start);
    let mut law = LawKind::Passive.instantiate(&LawParams::from_model(&model));
    run_ticks(&mut plant, law.as_mut(), 5_000, |_| {});
    let after = model.mechanical_energy_j(plant.state());
    assert!(after < 0.8 * initial, "{after} J of {initial} J left");
}
