//! The real-time body of the plant and the laws allocates nothing: a counting global
//! allocator watches `Plant::advance`, `Plant::set_next_currents` and `ControlLaw::step`
//! over a bump passage and an ISO 8608 road.

use crate::common;

use skyloop_model::{Evaluation, LawKind, LawParams, Plant, Road};
use skyloop_test_support::alloc_count::allocations_in;

#[test]
fn plant_and_laws_do_not_allocate_per_tick() {
    let model = common::reference_model();
    for name in ["bump", "iso8608"] {
        let scenario = common::scenario(name);
        for kind in LawKind::ALL {
            let mut plant = Plant::new(model.clone(), Road::new(&scenario, &model));
            let mut law = kind.instantiate(&LawParams::from_model(&model));
            let mut eval = Evaluation::default();
            let ((), count) = allocations_in(|| {
                for _ in 0..2000 {
                    let command = law.step(plant.state());
                    plant.advance(&mut eval);
                    plant.set_next_currents(&command);
                }
            });
            assert_eq!(count, 0, "{name}, {kind}");
            assert!(plant.tick() == 2000 && plant.state().is_finite());
        }
    }
}

#[test]
fn sensors_do_not_allocate_per_sample() {
    let model = common::reference_model();
    let mut config = skyloop_shared_types::config::embedded::sensors_or_file(None).unwrap();
    config.faults = vec![skyloop_shared_types::config::FaultConfig {
        channel: skyloop_shared_types::config::ChannelId::Deflection(2),
        kind: skyloop_shared_types::config::FaultKind::Frozen,
        from_s: 0.5,
        until_s: 1.0,
    }];
    let mut sensors = skyloop_model::sensors::Sensors::new(&config, &model).unwrap();
    let state = skyloop_shared_types::VehicleState::AT_REST;
    let eval = Evaluation::default();
    let (sum, count) = allocations_in(|| {
        (0..2000)
            .map(|k| sensors.sample(k as f64 * 1e-3, &state, &eval).values[0])
            .sum::<f64>()
    });
    assert!(sum.is_finite());
    assert_eq!(count, 0);
}

#[test]
fn the_counter_sees_an_allocation() {
    let ((), count) = allocations_in(|| {
        let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
        drop(v);
    });
    assert!(count >= 1);
}
