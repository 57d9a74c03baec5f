//! The linearised natural frequencies come out of the model itself near the paper's two
//! (1.45 Hz body heave, 10.9 Hz wheel hop), with pitch and roll where docs/design.md §5 puts
//! them for the reference parameters.

use crate::common;

use skyloop_model::modes::{natural_modes, ModeShape};

#[test]
fn reference_modes_match_the_papers_frequencies() {
    let modes = natural_modes(&common::reference_model());
    assert_eq!(modes.len(), 17);
    let of = |shape: ModeShape| modes.iter().filter(move |m| m.shape == shape);
    let heave: Vec<_> = of(ModeShape::Heave).collect();
    assert_eq!(heave.len(), 1);
    assert!(
        (heave[0].frequency_hz - 1.45).abs() < 0.01,
        "heave {}",
        heave[0].frequency_hz
    );
    let pitch = of(ModeShape::Pitch).next().unwrap().frequency_hz;
    let roll = of(ModeShape::Roll).next().unwrap().frequency_hz;
    assert!((pitch - 1.37).abs() < 0.02, "pitch {pitch}");
    assert!((roll - 1.97).abs() < 0.03, "roll {roll}");
    let hop: Vec<f64> = of(ModeShape::WheelHop).map(|m| m.frequency_hz).collect();
    assert_eq!(hop.len(), 14);
    assert!(hop.iter().all(|f| (10.85..=10.95).contains(f)), "{hop:?}");
}

#[test]
fn stiffer_ground_raises_wheel_hop_only() {
    let mut config = common::reference_config();
    config.wheel.ground_stiffness_n_m *= 2.0;
    let modes = natural_modes(&skyloop_model::VehicleModel::new(&config).unwrap());
    let hop = modes
        .iter()
        .find(|m| m.shape == ModeShape::WheelHop)
        .unwrap()
        .frequency_hz;
    let heave = modes
        .iter()
        .find(|m| m.shape == ModeShape::Heave)
        .unwrap()
        .frequency_hz;
    assert!(hop > 14.0, "{hop}");
    assert!((1.45..1.6).contains(&heave), "{heave}");
}
