//! Unilateral wheel–ground contact, F = max(0, F_b) (`wheel.ground_contact: Unilateral`):
//! on a 0.2 m step met at 12 m/s and on the bump the wheels leave the ground and the
//! ground never pulls; the default step control through lift-off and touch-down agrees
//! with a 256× finer solution of the same model; the static equilibrium is that of the
//! bilateral model; and the bilateral default keeps its trajectory digests bit for bit.

use crate::common;

use skyloop_model::metrics::road_holding::WheelRoadHolding;
use skyloop_model::{simulate, LawKind, RunOutput, VehicleModel};
use skyloop_shared_types::config::{from_ron_str, GroundContact, ScenarioConfig};
use skyloop_shared_types::state::WHEEL0;
use skyloop_shared_types::stations::NUM_STATIONS;

/// All 14 wheels step up 0.2 m, the rise lasting as long as a 45° ramp of 0.2 m takes at
/// 12 m/s (0.2/12 s), raised-cosine smoothed as the paper's steps are.
const STEP_0_2_AT_12: &str = r#"ScenarioConfig(
    name: "step-0.2-at-12",
    description: "All 14 wheels step up 0.2 m over 0.2/12 s",
    duration_s: 1.0,
    road: Step(pattern: Heave, amplitude_m: 0.2, start_s: 0.1, rise_s: 0.0166666667),
)"#;

fn step_scenario() -> ScenarioConfig {
    from_ron_str(STEP_0_2_AT_12, "step-0.2-at-12").unwrap()
}

/// The reference vehicle with `contact` and, if given, fixed `substeps` per tick.
fn model(contact: GroundContact, substeps: Option<u32>) -> VehicleModel {
    let mut c = common::reference_config();
    c.wheel.ground_contact = contact;
    if let Some(n) = substeps {
        c.integrator.min_substeps = n;
        c.integrator.max_substeps = n;
    }
    VehicleModel::new(&c).unwrap()
}

fn min_ground_force_n(run: &RunOutput) -> f64 {
    run.samples
        .iter()
        .flat_map(|s| s.ground_force_n)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn unilateral_wheels_lift_off_a_0_2_m_step_and_the_ground_never_pulls() {
    let scenario = step_scenario();
    let bilateral = simulate(
        &model(GroundContact::Bilateral, None),
        &scenario,
        LawKind::Passive,
    );
    let unilateral = simulate(
        &model(GroundContact::Unilateral, None),
        &scenario,
        LawKind::Passive,
    );
    // The bilateral tyre goes into deep tension here; the unilateral one lets go.
    assert!(
        min_ground_force_n(&bilateral) < -10e3,
        "{}",
        min_ground_force_n(&bilateral)
    );
    assert_eq!(min_ground_force_n(&unilateral), 0.0);
    let m = &unilateral.metrics;
    assert!(m.lift_off_events_total >= NUM_STATIONS as u64, "{m:?}");
    assert!(m
        .wheels
        .iter()
        .all(|w| w.lift_off_events > 0 && w.time_off_ground_s > 0.0));
    assert!(m.wheels.iter().all(|w| w.ground_force_min_n == 0.0));
    // Bilateral runs say it the same way: where the tyre pulled, the wheel would have lifted.
    assert!(bilateral.metrics.lift_off_events_total > 0);
    assert!(bilateral.metrics.ground_force_min_n < 0.0);
}

#[test]
fn unilateral_wheels_lift_off_on_the_bump_falling_flank() {
    let run = simulate(
        &model(GroundContact::Unilateral, None),
        &common::bump_at(12.0),
        LawKind::Passive,
    );
    assert!(min_ground_force_n(&run) >= 0.0);
    // The left wheels ride the bump; the right track stays on flat ground.
    let left_lifted = run.metrics.wheels[7..]
        .iter()
        .filter(|w| w.lift_off_events > 0)
        .count();
    assert!(left_lifted >= 5, "{:?}", run.metrics.wheels);
    assert!(run.metrics.wheels[..7]
        .iter()
        .all(|w| w.lift_off_events == 0));
}

/// Largest difference over the run of `f` between two runs, and the largest |f| of the
/// reference.
fn trajectory_error(
    ours: &RunOutput,
    reference: &RunOutput,
    f: impl Fn(&skyloop_model::TickSample) -> f64,
) -> (f64, f64) {
    let peak = reference
        .samples
        .iter()
        .fold(0.0f64, |a, s| a.max(f(s).abs()));
    let err = ours
        .samples
        .iter()
        .zip(&reference.samples)
        .fold(0.0f64, |a, (o, r)| a.max((f(o) - f(r)).abs()));
    (err, peak)
}

/// The accuracy of `coarse` against `fine` on `scenario`: (worst wheel position error /
/// largest wheel travel, heave error / largest heave, heave RMS relative error, largest
/// difference of a wheel's time off the ground in s).
fn accuracy(coarse: &VehicleModel, fine: &VehicleModel, scenario: &ScenarioConfig) -> [f64; 4] {
    let ours = simulate(coarse, scenario, LawKind::Passive);
    let reference = simulate(fine, scenario, LawKind::Passive);
    let mut wheel = 0.0f64;
    let mut travel = 0.0f64;
    for j in 0..NUM_STATIONS {
        let (e, p) = trajectory_error(&ours, &reference, |s| s.state.position[WHEEL0 + j]);
        wheel = wheel.max(e);
        travel = travel.max(p);
    }
    let (heave, heave_peak) = trajectory_error(&ours, &reference, |s| s.state.heave_m());
    let rms = (ours.metrics.heave_acc_rms - reference.metrics.heave_acc_rms).abs()
        / reference.metrics.heave_acc_rms;
    let off = |w: &[WheelRoadHolding; NUM_STATIONS], j: usize| w[j].time_off_ground_s;
    let off_err = (0..NUM_STATIONS)
        .map(|j| (off(&ours.metrics.wheels, j) - off(&reference.metrics.wheels, j)).abs())
        .fold(0.0, f64::max);
    let out = [wheel / travel, heave / heave_peak, rms, off_err];
    println!("{}: wheel {:.2e}, heave {:.2e}, heave rms {:.2e}, time off ground {:.1e} s (reference lift-offs {}, off max {} s)",
        scenario.name, out[0], out[1], out[2], out[3], reference.metrics.lift_off_events_total, reference.metrics.time_off_ground_max_s);
    out
}

/// Measured (commit of this test): step 1.1e-3 / 5.6e-4 / 9.3e-5 / 0 s; bump 2.9e-3 /
/// 5.8e-3 / 1.2e-3 / 0 s. The 256-step reference itself moves by 4e-7 (step) and 1.0e-3
/// (bump, the friction's stick–slip) against 2048 steps per tick.
#[test]
fn default_step_control_through_lift_off_matches_a_256_times_finer_solution() {
    let coarse = model(GroundContact::Unilateral, None);
    let fine = model(GroundContact::Unilateral, Some(256));
    for scenario in [step_scenario(), common::bump_at(12.0)] {
        let [wheel, heave, rms, off] = accuracy(&coarse, &fine, &scenario);
        assert!(wheel < 0.01, "{}: wheel {wheel}", scenario.name);
        assert!(heave < 0.02, "{}: heave {heave}", scenario.name);
        assert!(rms < 0.005, "{}: heave rms {rms}", scenario.name);
        assert!(
            off <= 0.001 + 1e-12,
            "{}: time off ground {off}",
            scenario.name
        );
    }
}

#[test]
fn the_static_equilibrium_does_not_depend_on_the_contact_model() {
    let (b, u) = (
        model(GroundContact::Bilateral, None),
        model(GroundContact::Unilateral, None),
    );
    assert_eq!(b.static_deflection_m, u.static_deflection_m);
    assert_eq!(b.ground_preload_n, u.ground_preload_n);
    assert!(
        u.ground_preload_n.iter().all(|&f| f > 0.0),
        "all wheels in contact at rest"
    );
    // At rest on a flat road it stays at rest (as the bilateral model does) and on the ground.
    let flat = simulate(&u, &common::scenario("flat"), LawKind::Passive);
    let last = flat.samples.last().unwrap().state;
    let drift = last
        .position
        .iter()
        .chain(&last.velocity)
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(drift < 1e-9, "drift {drift}");
    assert_eq!(flat.metrics.lift_off_events_total, 0);
}

/// The bilateral default's digests (`simulate` with the law reading the true state; each
/// scenario cut to 3 s). Unchanged from before unilateral contact existed (main at
/// 729db2a) until the smooth sign's `exp` became our own (2026-12-24), which differs
/// from libm's in the last bit at ≈ 10 % of the arguments
/// (`deterministic_exp`'s tests): then 67615ca8…, fb27ae44…, d5af5507… replaced
/// e86bd764…, cec23586…, db13655c….
#[test]
fn the_bilateral_default_keeps_its_digests() {
    let model = common::reference_model();
    assert_eq!(model.ground_contact, GroundContact::Bilateral);
    let cut = |name: &str| {
        let mut s = common::scenario(name);
        s.duration_s = 3.0;
        s
    };
    for (scenario, law, digest) in [
        (
            cut("bump"),
            LawKind::Passive,
            "67615ca81c49ea638fe6428905bdeb45741cb340ddeb8d00d29f10e24560300b",
        ),
        (
            cut("bump"),
            LawKind::SkyhookNonlinear,
            "fb27ae445c6d3109217d08e0eb96770d66b1e4acd9ad81bd2f9000a62430fc5a",
        ),
        (
            cut("iso8608"),
            LawKind::HybridSkyhookGroundhook,
            "d5af5507fb9fd7d430df377690cef79272f73d0f311221fbe2f18dba93d39b52",
        ),
    ] {
        assert_eq!(
            simulate(&model, &scenario, law).digest_hex,
            digest,
            "{} {law}",
            scenario.name
        );
    }
}
