//! The hybrid skyhook–groundhook law beyond the paper: at α = 1 it is the nonlinear
//! skyhook to the bit, at α = 0 it damps the road wheels and only where a damper can
//! dissipate, at its default gains it lowers the wheel-hop peak below the nonlinear skyhook
//! and keeps the bump heave RMS it was tuned to, and its gains are validated by name.

use crate::common;

use serde::Deserialize;
use skyloop_model::laws::{
    groundhook_damping_n_s_m, ControlLaw, HybridGains, HybridSkyhookGroundhook, LawKind, LawParams,
    Skyhook, StiffnessModel,
};
use skyloop_model::metrics::transmissibility::TransmissibilityMeter;
use skyloop_model::sim::run_ticks;
use skyloop_model::{simulate, Plant, Road, VehicleModel};
use skyloop_shared_types::config::{RoadConfig, SineCase, SineRoad};
use skyloop_shared_types::state::{VehicleState, HEAVE, WHEEL0};
use skyloop_shared_types::stations::{DAMPER_STATIONS, NUM_DAMPERS};

fn params() -> LawParams {
    LawParams::from_model(&common::reference_model())
}

fn hybrid(skyhook_share: f64, groundhook_zeta: f64) -> HybridSkyhookGroundhook {
    HybridSkyhookGroundhook::new(
        &params(),
        HybridGains {
            skyhook_share,
            groundhook_zeta,
        },
    )
}

#[test]
fn law_params_carry_the_tyre_and_the_wheel_of_the_model() {
    let config = common::reference_config();
    let p = params();
    assert_eq!(p.unsprung_mass_kg, config.wheel.unsprung_mass_kg);
    assert_eq!(p.tyre_stiffness_n_m, config.wheel.ground_stiffness_n_m);
    // c_gnd = 2 ζ_g √(k_t m_u): at ζ_g = 1 the critical damping of one wheel on its tyre.
    let critical = 2.0 * (p.tyre_stiffness_n_m * p.unsprung_mass_kg).sqrt();
    assert_eq!(groundhook_damping_n_s_m(&p, 1.0), critical);
    assert_eq!(
        hybrid(0.5, 0.25).groundhook_damping_n_s_m(),
        0.25 * critical
    );
}

#[test]
fn the_law_is_registered_as_hybrid_beyond_the_paper_with_default_gains() {
    let kind = LawKind::HybridSkyhookGroundhook;
    assert_eq!(LawKind::from_name("hybrid"), Some(kind));
    assert_eq!("hybrid".parse::<LawKind>(), Ok(kind));
    assert!(LawKind::ALL.contains(&kind) && !kind.is_paper());
    assert_eq!(
        LawKind::PAPER,
        [
            LawKind::Passive,
            LawKind::SkyhookLinear,
            LawKind::SkyhookNonlinear
        ]
    );
    let mut from_kind = kind.instantiate(&params());
    assert_eq!(from_kind.name(), "hybrid");
    let mut explicit = HybridSkyhookGroundhook::new(&params(), HybridGains::default());
    let state = moving_state();
    assert_eq!(from_kind.step(&state), explicit.step(&state));
}

/// Body and wheels all moving, so that both parts of the blend are non-zero.
fn moving_state() -> VehicleState {
    let mut s = VehicleState::AT_REST;
    s.position[HEAVE] = 0.01;
    s.velocity[..3].copy_from_slice(&[0.12, -0.05, 0.03]);
    for j in 0..14 {
        s.velocity[WHEEL0 + j] = 0.2 * ((j as f64) * 0.9).sin();
    }
    s
}

#[test]
fn full_skyhook_share_gives_exactly_the_nonlinear_skyhook_currents() {
    // Drive the plant over the bump with the nonlinear skyhook and ask both laws at every
    // tick: at α = 1 the groundhook term is multiplied by zero, whatever ζ_g.
    let model = common::reference_model();
    let p = LawParams::from_model(&model);
    let scenario = common::bump_at(12.0);
    let mut plant = Plant::new(model.clone(), Road::new(&scenario, &model));
    let mut skyhook = Skyhook::new(&p, StiffnessModel::Tangent);
    let mut reference = Skyhook::new(&p, StiffnessModel::Tangent);
    let mut laws = [hybrid(1.0, 0.3), hybrid(1.0, 2.0)];
    let mut active_ticks = 0;
    run_ticks(&mut plant, &mut skyhook, 3000, |s| {
        let expected = reference.step(&s.state);
        for law in &mut laws {
            assert_eq!(law.step(&s.state), expected, "tick {}", s.tick);
        }
        if expected.current_a.iter().any(|&i| i > 0.0) {
            active_ticks += 1;
        }
    });
    // The comparison covered ticks where the skyhook actually commanded current.
    assert!(active_ticks > 100, "{active_ticks} active ticks");
}

#[test]
fn pure_groundhook_damps_a_moving_wheel_and_only_where_it_dissipates() {
    let p = params();
    let mut law = hybrid(0.0, 0.4);
    let c_gnd = law.groundhook_damping_n_s_m();
    // Body at rest; wheel right-1 rising, right-7 falling, left-1 still, left-7 inside the
    // dead band; undamped wheels moving too (the law must ignore them).
    let mut s = VehicleState::AT_REST;
    let wheel_rates = [0.3, -0.2, 0.0, 5e-4];
    for (d, &rate) in wheel_rates.iter().enumerate() {
        s.velocity[WHEEL0 + DAMPER_STATIONS[d]] = rate;
    }
    for j in [1, 2, 3, 4, 5, 8, 9, 10, 11, 12] {
        s.velocity[WHEEL0 + j] = 0.4;
    }
    let forces = law.desired_forces_n(&s);
    let currents = law.step(&s).current_a;
    let velocities = p.geometry.damper_velocities_m_s(&s);
    for d in 0..NUM_DAMPERS {
        let zu = wheel_rates[d];
        // The damper force acts +F on the wheel: it must oppose the wheel's velocity.
        assert_eq!(forces[d], -c_gnd * zu, "damper {d}");
        assert!(forces[d] * zu <= 0.0, "damper {d}");
        if d < 2 {
            // F·ż_wz = c ż_u² > 0 with the body still: dissipative, so current flows, and
            // the forward model at that current gives back the demanded force.
            assert!(forces[d] * velocities[d] > 0.0);
            assert!(
                currents[d] > 0.0 && currents[d] < p.max_current_a,
                "{currents:?}"
            );
            let f = p.damper.bingham_force_n(currents[d], velocities[d]);
            assert!(
                (f - forces[d]).abs() < 1e-6 * forces[d].abs(),
                "{f} vs {}",
                forces[d]
            );
        } else {
            assert_eq!(currents[d], 0.0, "damper {d}: {currents:?}");
        }
    }

    // The body rising faster than the wheel: extension, while the groundhook asks for a
    // downward force on the rising wheel, i.e. compression — the damper would have to push.
    let mut s = VehicleState::AT_REST;
    s.velocity[HEAVE] = 0.5;
    for j in DAMPER_STATIONS {
        s.velocity[WHEEL0 + j] = 0.2;
    }
    let forces = law.desired_forces_n(&s);
    let velocities = p.geometry.damper_velocities_m_s(&s);
    for (f, v) in forces.iter().zip(&velocities) {
        assert!(*f < 0.0 && *v > 0.0, "F {f} N, v {v} m/s");
    }
    assert_eq!(law.step(&s).current_a, [0.0; NUM_DAMPERS]);
}

fn sine() -> SineRoad {
    match common::scenario("sine").road {
        RoadConfig::Sine(s) => s,
        _ => unreachable!("the sine scenario has a sine road"),
    }
}

/// Transmissibility (Eq. 29) of road wheel right-1 and of the body heave under the
/// front-axle sine at `frequency_hz`, dB (the sweep's settling and convergence rule; the
/// meter's third output, wheel left-1, mirrors right-1 and is not reported).
fn wheel_and_body_db(
    model: &VehicleModel,
    law: &mut dyn ControlLaw,
    frequency_hz: f64,
) -> [f64; 2] {
    let s = sine();
    let tick_s = model.config.tick_period_s;
    let road = Road::sine(
        model,
        SineCase::FrontAxle,
        s.amplitude_m,
        frequency_hz,
        s.ramp_periods,
    );
    let reference = road.clone();
    let mut plant = Plant::new(model.clone(), road);
    let mut meter = TransmissibilityMeter::new(
        frequency_hz,
        tick_s,
        s.sweep.settle_s + s.ramp_periods / frequency_hz,
        s.sweep.window_s,
        s.sweep.tolerance_db,
    );
    let max_ticks = (s.sweep.max_s / tick_s).round() as u64;
    let mut done = false;
    while !done && plant.tick() < max_ticks {
        let ticks = 500.min(max_ticks - plant.tick());
        run_ticks(&mut plant, law, ticks, |t| {
            if !done {
                let w = reference.reference_input_m(t.time_s);
                let y = [
                    t.state.wheel_heave_m(DAMPER_STATIONS[0]),
                    t.state.heave_m(),
                    t.state.wheel_heave_m(DAMPER_STATIONS[2]),
                ];
                done = meter.push(w, y);
            }
        });
    }
    let db = meter.latest_db().expect("at least one window");
    [db[0], db[1]]
}

#[test]
fn default_hybrid_lowers_the_wheel_hop_peak_below_the_nonlinear_skyhook() {
    // Measured (docs/results.md, "The hybrid law"), 10.0–11.6 Hz: the damped wheel right-1
    // peaks at +9.32 dB under the skyhook and +8.59 dB under the hybrid; the body heave
    // at −36.5 and −37.3 dB. Required: at least 0.3 dB lower on both.
    let model = common::reference_model();
    let p = LawParams::from_model(&model);
    let freqs: Vec<f64> = (0..9).map(|i| 10.0 + 0.2 * i as f64).collect();
    let peak = |make: &dyn Fn() -> Box<dyn ControlLaw>| {
        freqs.iter().fold([f64::NEG_INFINITY; 2], |acc, &f| {
            let db = wheel_and_body_db(&model, make().as_mut(), f);
            [acc[0].max(db[0]), acc[1].max(db[1])]
        })
    };
    let skyhook = peak(&|| LawKind::SkyhookNonlinear.instantiate(&p));
    let hybrid = peak(&|| LawKind::HybridSkyhookGroundhook.instantiate(&p));
    // The wheel hop is a resonance: the wheel moves more than the road near 10.9 Hz.
    assert!(skyhook[0] > 6.0, "skyhook wheel peak {} dB", skyhook[0]);
    assert!(
        hybrid[0] < skyhook[0] - 0.3,
        "wheel right-1: hybrid {} dB, skyhook {} dB",
        hybrid[0],
        skyhook[0]
    );
    assert!(
        hybrid[1] < skyhook[1] - 0.3,
        "body heave at the wheel hop: hybrid {} dB, skyhook {} dB",
        hybrid[1],
        skyhook[1]
    );
}

#[test]
fn default_hybrid_keeps_the_bump_heave_rms_it_was_tuned_to() {
    // Measured at 12 m/s: heave RMS 0.05248 m/s² (skyhook-nonlinear 0.05325, passive
    // 0.05383), heave peak 0.2481 m/s² (skyhook-nonlinear 0.2620). Margin: ±1 % of the
    // measured RMS, and at least 1 % below the skyhook (measured 1.45 %).
    let model = common::reference_model();
    let scenario = common::bump_at(12.0);
    let hybrid = simulate(&model, &scenario, LawKind::HybridSkyhookGroundhook).metrics;
    let skyhook = simulate(&model, &scenario, LawKind::SkyhookNonlinear).metrics;
    let measured = 0.05248;
    assert!(
        (hybrid.heave_acc_rms / measured - 1.0).abs() < 0.01,
        "heave RMS {} vs measured {measured}",
        hybrid.heave_acc_rms
    );
    assert!(
        hybrid.heave_acc_rms < 0.99 * skyhook.heave_acc_rms,
        "hybrid {} vs skyhook {}",
        hybrid.heave_acc_rms,
        skyhook.heave_acc_rms
    );
    assert!(hybrid.heave_acc_max <= skyhook.heave_acc_max);
    assert!(hybrid.current_mean_a > 0.0 && hybrid.current_mean_a <= 2.0);
}

#[test]
fn gains_validation_names_the_offending_field() {
    assert_eq!(HybridGains::default().validate(), Ok(()));
    for (alpha, zeta) in [(0.0, 0.0), (1.0, 0.0), (0.5, 3.0)] {
        let g = HybridGains {
            skyhook_share: alpha,
            groundhook_zeta: zeta,
        };
        assert_eq!(g.validate(), Ok(()), "{g:?}");
    }
    for alpha in [-0.01, 1.01, f64::NAN, f64::INFINITY] {
        let g = HybridGains {
            skyhook_share: alpha,
            ..HybridGains::default()
        };
        let err = g.validate().unwrap_err();
        assert!(err.contains("skyhook_share"), "{err}");
    }
    for zeta in [-0.1, f64::NAN, f64::INFINITY] {
        let g = HybridGains {
            groundhook_zeta: zeta,
            ..HybridGains::default()
        };
        let err = g.validate().unwrap_err();
        assert!(err.contains("groundhook_zeta"), "{err}");
    }
}

#[test]
fn gains_deserialise_with_defaults_and_reject_unknown_fields() {
    use serde::de::value::{Error, MapDeserializer};
    let parse = |fields: Vec<(&'static str, f64)>| {
        HybridGains::deserialize(MapDeserializer::<_, Error>::new(fields.into_iter()))
    };
    let g = parse(vec![("skyhook_share", 0.5)]).unwrap();
    assert_eq!(g.skyhook_share, 0.5);
    assert_eq!(g.groundhook_zeta, HybridGains::default().groundhook_zeta);
    let g = parse(vec![("skyhook_share", 0.25), ("groundhook_zeta", 1.5)]).unwrap();
    assert_eq!((g.skyhook_share, g.groundhook_zeta), (0.25, 1.5));
    let err = parse(vec![("skyhook_sahre", 0.5)]).unwrap_err().to_string();
    assert!(err.contains("skyhook_sahre"), "{err}");
}
