//! The one-pass evaluation of the equations of motion (the 14 packages, then the 4
//! dampers, then the ground and the body) gives exactly the bits of the station-by-station
//! evaluation it replaced, and the integrator's lean second-stage evaluation gives exactly
//! the accelerations of the full one. Checked over random states spanning stick and slip
//! of every friction element (|ż| from 0 to 100 ε), on the bump and the random road.

use crate::common;

use skyloop_model::integrator::RoadSource;
use skyloop_model::random::SplitMix64;
use skyloop_model::{Evaluation, RoadInput, VehicleModel};
use skyloop_shared_types::state::{DamperCurrents, VehicleState, HEAVE, WHEEL0};
use skyloop_shared_types::stations::{damper_at_station, NUM_STATIONS};

/// The station-by-station evaluation as it was before the one-pass evaluation: spring,
/// damper where there is one, ground, body, each station in turn (Eqs. 1, 2).
fn per_station(
    model: &VehicleModel,
    state: &VehicleState,
    road: &RoadInput,
    currents: &DamperCurrents,
) -> Evaluation {
    let mut out = Evaluation::default();
    let geo = &model.geometry;
    let mut body_force = [-model.mass[HEAVE] * model.gravity_m_s2, 0.0, 0.0];
    for j in 0..NUM_STATIONS {
        let deflection = geo.deflection_m(state, j, model.static_deflection_m[j]);
        let deflection_rate = geo.deflection_rate_m_s(state, j);
        let spring = model.spring.response(deflection, deflection_rate);
        let mut element_force = spring.force_n;
        let mut damping = spring.damping_n_s_m;
        if let Some(slot) = damper_at_station(j) {
            let velocity = -deflection_rate;
            let d = model.damper.response(currents.current_a[slot], velocity);
            element_force -= d.force_n;
            damping += d.damping_n_s_m;
            out.damper_force_n[slot] = d.force_n;
            out.damper_velocity_m_s[slot] = velocity;
        }
        let ground = model.ground_preload_n[j]
            + model.ground_stiffness_n_m * (road.height_m[j] - state.position[WHEEL0 + j])
            + model.ground_damping_n_s_m * (road.rate_m_s[j] - state.velocity[WHEEL0 + j]);
        body_force[0] += element_force;
        body_force[1] += geo.x_m[j] * element_force;
        body_force[2] += geo.y_m[j] * element_force;
        let m_u = model.mass[WHEEL0 + j];
        out.acceleration[WHEEL0 + j] = (ground - element_force) / m_u - model.gravity_m_s2;
        out.spring_force_n[j] = spring.force_n;
        out.spring_deflection_m[j] = deflection;
        out.ground_force_n[j] = ground;
        out.station_stiffness_n_m[j] = spring.stiffness_n_m;
        out.station_damping_n_s_m[j] = damping;
        // The reference vehicle is bilateral: always in contact.
        out.contact_stiffness_n_m[j] = model.ground_stiffness_n_m;
        out.contact_damping_n_s_m[j] = model.ground_damping_n_s_m;
    }
    for (i, f) in body_force.iter().enumerate() {
        out.acceleration[i] = f / model.mass[i];
    }
    out
}

#[test]
fn one_pass_evaluation_equals_the_station_by_station_evaluation_bit_for_bit() {
    let model = common::reference_model();
    let eps = model.config.sign_smoothing_m_s;
    let mut rng = SplitMix64::new(16);
    let roads = [
        skyloop_model::Road::new(&common::scenario("bump"), &model),
        skyloop_model::Road::new(&common::scenario("iso8608"), &model),
    ];
    let mut cases = 0;
    for road_source in &roads {
        for k in 0..2000 {
            let velocity_scale = eps * [0.5, 3.0, 100.0][k % 3];
            let state = common::random_state(&mut rng, velocity_scale);
            let mut road = RoadInput::default();
            road_source.road_at(0.5 + 1e-4 * k as f64, &mut road);
            let currents = DamperCurrents {
                current_a: std::array::from_fn(|_| 2.0 * rng.next_unit()),
            };
            let expected = per_station(&model, &state, &road, &currents);
            let mut full = Evaluation::default();
            model.evaluate(&state, &road, &currents, &mut full);
            assert_eq!(full, expected, "case {k}");
            // The lean evaluation leaves everything but the accelerations as it was.
            let mut lean = Evaluation::default();
            model.evaluate_accelerations(&state, &road, &currents, &mut lean);
            assert_eq!(lean.acceleration, expected.acceleration, "case {k}");
            assert_eq!(lean.spring_force_n, [0.0; NUM_STATIONS]);
            cases += 1;
        }
    }
    assert_eq!(cases, 4000);
}

#[test]
fn element_forces_alone_equal_the_responses_bit_for_bit() {
    let model = common::reference_model();
    let mut rng = SplitMix64::new(7);
    for _ in 0..20_000 {
        let z = 0.3 * rng.next_unit() - 0.05;
        let v = 0.02 * (2.0 * rng.next_unit() - 1.0);
        let i = 2.0 * rng.next_unit();
        assert_eq!(
            model.spring.force_n(z, v),
            model.spring.response(z, v).force_n
        );
        assert_eq!(
            model.damper.force_n(i, v),
            model.damper.response(i, v).force_n
        );
    }
}
