//! The equations of motion at AVX2 width give the baseline's (SSE2) bits: every field of
//! the full and the lean evaluation, on random states from deep stick to slip of every
//! friction element and in saturation, and the plant's trajectory tick after tick on the
//! bump and the random road with a law in the loop. On a CPU without AVX2 only the
//! baseline runs, and the tests say so.

use crate::common;

use skyloop_model::integrator::RoadSource;
use skyloop_model::random::SplitMix64;
use skyloop_model::width::Width;
use skyloop_model::{Evaluation, LawKind, LawParams, Plant, Road, RoadInput, VehicleModel};
use skyloop_shared_types::state::DamperCurrents;

/// Every number of an evaluation, as bits (so that NaN and −0 compare too).
fn bits(e: &Evaluation) -> Vec<u64> {
    [
        &e.acceleration[..],
        &e.spring_force_n,
        &e.spring_deflection_m,
        &e.ground_force_n,
        &e.damper_force_n,
        &e.damper_velocity_m_s,
        &e.station_stiffness_n_m,
        &e.station_damping_n_s_m,
        &e.contact_stiffness_n_m,
        &e.contact_damping_n_s_m,
    ]
    .concat()
    .iter()
    .map(|v| v.to_bits())
    .collect()
}

/// The reference model at AVX2 and at the baseline, or `None` without AVX2.
fn both_widths() -> Option<(VehicleModel, VehicleModel)> {
    if !Width::Avx2.runs_here() {
        eprintln!("this CPU has no AVX2: only the baseline arithmetic runs here");
        return None;
    }
    let mut wide = common::reference_model();
    wide.set_width(Width::Avx2);
    let mut baseline = common::reference_model();
    baseline.set_width(Width::Baseline);
    assert_eq!(
        (wide.width(), baseline.width()),
        (Width::Avx2, Width::Baseline)
    );
    Some((wide, baseline))
}

#[test]
fn the_model_detects_the_widest_width_this_cpu_runs() {
    let expected = if Width::Avx2.runs_here() {
        Width::Avx2
    } else {
        Width::Baseline
    };
    assert_eq!(common::reference_model().width(), expected);
    assert_eq!(Width::detected(), expected);
}

#[test]
fn every_output_of_an_evaluation_is_the_same_at_both_widths() {
    let Some((wide, baseline)) = both_widths() else {
        return;
    };
    let eps = baseline.config.sign_smoothing_m_s;
    let mut rng = SplitMix64::new(26);
    let road_source = Road::new(&common::scenario("iso8608"), &baseline);
    for k in 0..6000 {
        // Stick, the smooth transition, slip, and beyond the saturation |v/ε| > 20.
        let velocity_scale = eps * [0.5, 3.0, 19.0, 100.0, 1e4][k % 5];
        let state = common::random_state(&mut rng, velocity_scale);
        let mut road = RoadInput::default();
        road_source.road_at(1e-3 * k as f64, &mut road);
        let currents = DamperCurrents {
            current_a: std::array::from_fn(|_| 2.0 * rng.next_unit()),
        };
        let (mut at_wide, mut at_baseline) = (Evaluation::default(), Evaluation::default());
        wide.evaluate(&state, &road, &currents, &mut at_wide);
        baseline.evaluate(&state, &road, &currents, &mut at_baseline);
        assert_eq!(bits(&at_wide), bits(&at_baseline), "full, case {k}");
        wide.evaluate_accelerations(&state, &road, &currents, &mut at_wide);
        baseline.evaluate_accelerations(&state, &road, &currents, &mut at_baseline);
        assert_eq!(bits(&at_wide), bits(&at_baseline), "lean, case {k}");
    }
}

#[test]
fn the_plant_runs_the_same_trajectory_at_both_widths() {
    let Some((wide, baseline)) = both_widths() else {
        return;
    };
    for name in ["bump", "iso8608"] {
        let scenario = common::scenario(name);
        let mut plants = [wide.clone(), baseline.clone()]
            .map(|model| Plant::new(model.clone(), Road::new(&scenario, &model)));
        let mut law = LawKind::SkyhookNonlinear.instantiate(&LawParams::from_model(&baseline));
        let mut steps = 0;
        for tick in 0..3000 {
            let command = law.step(plants[1].state());
            let mut at_sample = [Evaluation::default(), Evaluation::default()];
            for (plant, eval) in plants.iter_mut().zip(&mut at_sample) {
                steps += plant.advance(eval);
                plant.set_next_currents(&command);
            }
            assert_eq!(
                bits(&at_sample[0]),
                bits(&at_sample[1]),
                "{name}, tick {tick}"
            );
            let [a, b] = [0, 1].map(|i| {
                let s = plants[i].state();
                [s.position, s.velocity]
                    .concat()
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            });
            assert_eq!(a, b, "{name}, tick {tick}");
        }
        assert!(steps >= 2 * 3000, "{name}: {steps} steps");
    }
}
