//! Static equilibrium: the vehicle at rest on a flat road stays at rest, for the
//! reference layout and for an asymmetric one (the equilibrium is solved, not assumed).

use crate::common;

use skyloop_model::{simulate, LawKind, VehicleModel};

fn max_excursion(model: &VehicleModel, law: LawKind) -> f64 {
    let out = simulate(model, &common::scenario("flat"), law);
    assert_eq!(out.samples.len(), 10_000, "10 s at 1 kHz");
    let last = out.samples.last().unwrap();
    last.state
        .position
        .iter()
        .chain(&last.state.velocity)
        .fold(0.0, |m, v| m.max(v.abs()))
}

#[test]
fn reference_vehicle_does_not_drift_over_ten_seconds_at_rest() {
    let model = common::reference_model();
    for law in LawKind::ALL {
        let drift = max_excursion(&model, law);
        assert!(drift < 1e-9, "{law}: drift {drift}");
    }
}

#[test]
fn asymmetric_vehicle_finds_its_own_equilibrium() {
    let mut config = common::reference_config();
    config.geometry.axle_x_m = [-2.5, -1.6, -0.7, 0.2, 1.1, 2.0, 3.2];
    config.geometry.half_track_left_m = 1.4;
    let model = VehicleModel::new(&config).unwrap();
    // Loads differ between stations, and still balance the weight.
    let total: f64 = model.static_spring_force_n.iter().sum();
    let weight = config.body.sprung_mass_kg * config.gravity_m_s2;
    assert!((total - weight).abs() < 1e-6 * weight);
    assert!(model.static_deflection_m[0] != model.static_deflection_m[6]);
    let drift = max_excursion(&model, LawKind::SkyhookNonlinear);
    assert!(drift < 1e-9, "drift {drift}");
}
