//! The plant slave, driven in process as an importer drives an FMU (set the inputs →
//! read the outputs → doStep), against `skyloop sim`'s loop: fed at each communication
//! point the currents `skyloop sim` applies over the next tick, every output at every
//! communication point — sensors included — equals `skyloop sim`'s sample bit for bit,
//! for 1 ms steps with currents that change every tick and for 5 ms steps (with a law
//! that holds its command over 5 ticks, which is what a 5 ms step can carry). The same
//! through the C ABI of the built binary: tests/it/c_abi.rs.

use crate::common::*;
use skyloop_fmu_export::layout::{PlantVar, PLANT};
use skyloop_fmu_export::plant_slave::PlantSlave;
use skyloop_fmu_export::{CoSimulationSlave, FmiVersion};
use skyloop_model::sensors::NUM_CHANNELS;
use skyloop_model::{LawKind, TickSample};
use skyloop_shared_types::config::embedded;

/// Drives a fresh plant slave over `samples` with communication steps of `every` ticks;
/// returns how many values were compared (all equal, or the test fails).
fn drive(
    fmi: FmiVersion,
    params: (&str, f64, i32),
    stop_time_s: Option<f64>,
    samples: &[TickSample],
    sensors: &[[f64; NUM_CHANNELS]],
    every: usize,
) -> usize {
    let mut s = PlantSlave::new(
        fmi,
        &embedded::vehicle(),
        &embedded::sensors_or_file(None).unwrap(),
    )
    .unwrap();
    s.setup_experiment(0.0, stop_time_s).unwrap();
    s.set_string(&[PLANT.value_reference(PlantVar::Scenario, 0)], &[params.0])
        .unwrap();
    s.set_real(&[PLANT.value_reference(PlantVar::Speed, 0)], &[params.1])
        .unwrap();
    s.set_integer(&[PLANT.value_reference(PlantVar::Seed, 0)], &[params.2])
        .unwrap();
    s.enter_initialization_mode().unwrap();
    s.exit_initialization_mode().unwrap();
    let vrs = output_vrs();
    let mut got = vec![0.0; vrs.len()];
    let mut compared = 0;
    let tick_s = 1e-3;
    for k in (0..samples.len()).step_by(every) {
        s.set_real(&current_vrs(), &samples[k].applied_current_a)
            .unwrap();
        s.get_real(&vrs, &mut got).unwrap();
        let diffs = differences(k, &got, &expected_outputs(&samples[k], &sensors[k]));
        assert!(diffs.is_empty(), "{}", diffs.join("\n"));
        compared += got.len();
        let n = every.min(samples.len() - k);
        s.do_step(k as f64 * tick_s, n as f64 * tick_s).unwrap();
    }
    compared
}

#[test]
fn one_ms_steps_with_currents_changing_every_tick_give_sims_bits() {
    let model = model();
    let bump = scenario("bump", None, None, None);
    let (samples, sensors) = sim_run_of(&model, &bump, LawKind::SkyhookNonlinear);
    // The currents do change from tick to tick (this is not a constant-input test).
    let changes = samples
        .windows(2)
        .filter(|w| w[0].applied_current_a != w[1].applied_current_a)
        .count();
    assert!(changes > 100, "{changes} changes");
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let n = drive(fmi, ("bump", 12.0, 1), Some(5.0), &samples, &sensors, 1);
        assert_eq!(n, samples.len() * output_vrs().len());
    }
}

#[test]
fn five_ms_steps_give_sims_bits_at_their_points() {
    let model = model();
    let bump = scenario("bump", None, None, None);
    let (samples, sensors) = sim_run(
        &model,
        &bump,
        &mut Held::new(&model, LawKind::SkyhookNonlinear, 5),
    );
    for (k, w) in samples.windows(2).enumerate() {
        if (k + 1) % 5 != 0 {
            assert_eq!(
                w[0].applied_current_a, w[1].applied_current_a,
                "held at {k}"
            );
        }
    }
    assert!(samples.iter().any(|s| s.applied_current_a != [0.0; 4]));
    drive(
        FmiVersion::V3,
        ("bump", 12.0, 1),
        None,
        &samples,
        &sensors,
        5,
    );
}

#[test]
fn the_iso8608_road_takes_seed_speed_and_duration_from_parameters_and_stop_time() {
    let model = model();
    let road = scenario("iso8608", Some(8.0), Some(7), Some(2.0));
    let (samples, sensors) = sim_run_of(&model, &road, LawKind::SkyhookLinear);
    drive(
        FmiVersion::V2,
        ("iso8608", 8.0, 7),
        Some(2.0),
        &samples,
        &sensors,
        1,
    );
    // Without a stop time the road is the scenario's own, laid out over its 20 s (as
    // `skyloop sim` without --duration): compared over its first 2 s.
    let full = scenario("iso8608", Some(8.0), Some(7), None);
    let (full_samples, full_sensors) = sim_run_of(&model, &full, LawKind::SkyhookLinear);
    drive(
        FmiVersion::V3,
        ("iso8608", 8.0, 7),
        None,
        &full_samples[..2000],
        &full_sensors[..2000],
        1,
    );
    // Another seed is another road: the parameters are not ignored.
    let other = scenario("iso8608", Some(8.0), Some(8), Some(2.0));
    let (other_samples, _) = sim_run_of(&model, &other, LawKind::SkyhookLinear);
    assert_ne!(
        samples[1000].road_height_m,
        other_samples[1000].road_height_m
    );
}

#[test]
fn two_instances_in_one_process_are_independent() {
    let make = || {
        let mut s = PlantSlave::new(
            FmiVersion::V3,
            &embedded::vehicle(),
            &embedded::sensors_or_file(None).unwrap(),
        )
        .unwrap();
        s.enter_initialization_mode().unwrap();
        s.exit_initialization_mode().unwrap();
        s
    };
    let (mut a, mut b) = (make(), make());
    let vrs = output_vrs();
    let (mut va, mut vb) = (vec![0.0; vrs.len()], vec![0.0; vrs.len()]);
    for k in 0..800 {
        // b is driven with other currents between a's calls; a must not notice.
        b.set_real(&current_vrs(), &[2.0; 4]).unwrap();
        a.get_real(&vrs, &mut va).unwrap();
        b.get_real(&vrs, &mut vb).unwrap();
        a.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        b.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let mut alone = make();
    for k in 0..800 {
        alone.do_step(k as f64 * 1e-3, 1e-3).unwrap();
    }
    let mut v_alone = vec![0.0; vrs.len()];
    a.get_real(&vrs, &mut va).unwrap();
    alone.get_real(&vrs, &mut v_alone).unwrap();
    assert_eq!(va, v_alone);
    assert_ne!(va, vb);
}
