//! The observer's keyframes, in process: an estimator run over a closed-loop stream of
//! measurements, its keyframe taken at a tick K in the middle (`Estimator::keyframe`,
//! what the service publishes), restored into an estimator built afresh from the same
//! configurations, gives every estimate from K+1 to the end bit for bit as the run that
//! was not interrupted — EKF (with road events after K and a frozen channel across K),
//! fixed gain (the frozen channel too) and pass-through (a bad true state right after
//! K). The EKF's Cholesky check in progress is part of it: a copy of P that fails it
//! resets P at the same tick after a restore, and not there when the check's state is
//! not restored. A keyframe that does not fit is refused with its reason, changing nothing.

use skyloop_model::sensors::Sensors;
use skyloop_model::VehicleModel;
use skyloop_observer::recorded::closed_loop_measurements;
use skyloop_observer::{Estimator, KeyframeError};
use skyloop_shared_types::config::{embedded, ObserverConfig, ObserverKind, SensorConfig};
use skyloop_shared_types::messages::{
    Estimate, EstimateStatus, Measurement, ObserverKeyframe, DEFLECTION0, OBSERVER_FILTER_STATES,
    OBSERVER_KEYFRAME_FORMAT,
};

/// The run's configurations and its measurements.
struct Stream {
    model: VehicleModel,
    sensors: SensorConfig,
    observer: ObserverConfig,
    measurements: Vec<Measurement>,
}

/// `seconds` of `scenario` in closed loop under skyhook-nonlinear fed by the EKF.
fn stream(scenario: &str, seconds: f64) -> Stream {
    let model = VehicleModel::new(&embedded::vehicle()).unwrap();
    let sensors = embedded::sensors_or_file(None).unwrap();
    let mut observer = embedded::observer_or_file(None).unwrap();
    observer.kind = ObserverKind::Ekf;
    let mut s = embedded::scenario(scenario).unwrap();
    s.duration_s = seconds;
    let mut plant_sensors = Sensors::new(&sensors, &model).unwrap();
    let estimator = Estimator::new(&model, &sensors, &observer).unwrap();
    let measurements = closed_loop_measurements(&model, &s, &mut plant_sensors, estimator);
    Stream {
        model,
        sensors,
        observer,
        measurements,
    }
}

impl Stream {
    /// A fresh estimator of `kind` from the run's configurations.
    fn estimator(&self, kind: ObserverKind) -> Estimator {
        let mut config = self.observer.clone();
        config.kind = kind;
        Estimator::new(&self.model, &self.sensors, &config).unwrap()
    }
}

/// Every field of an estimate the estimator computes, as bits.
fn estimate_bits(e: &Estimate) -> Vec<u64> {
    let mut out = vec![
        e.header.tick,
        e.nis.to_bits(),
        u64::from(e.nis_dof),
        u64::from(e.status.flags),
        u64::from(e.status.rejected_channels),
    ];
    for x in [&e.state, &e.variance] {
        out.extend(x.position.iter().chain(&x.velocity).map(|v| v.to_bits()));
    }
    out
}

fn run(estimator: &mut Estimator, measurements: &[Measurement]) -> Vec<Estimate> {
    measurements
        .iter()
        .map(|m| estimator.estimate(m, 0))
        .collect()
}

fn assert_bit_identical(restored: &[Estimate], reference: &[Estimate], what: &str) {
    assert_eq!(restored.len(), reference.len(), "{what}");
    for (a, b) in restored.iter().zip(reference) {
        assert_eq!(
            estimate_bits(a),
            estimate_bits(b),
            "{what}: tick {} differs",
            b.header.tick
        );
    }
}

/// The reference run over `measurements` with the keyframe taken after Estimate{k} for
/// every k in `at`.
fn reference_with_keyframes(
    mut estimator: Estimator,
    measurements: &[Measurement],
    at: &[u64],
) -> (Vec<Estimate>, Vec<Box<ObserverKeyframe>>) {
    let mut keyframes = Vec::new();
    let mut estimates = Vec::new();
    for m in measurements {
        estimates.push(estimator.estimate(m, 0));
        let k = m.header.tick;
        if at.contains(&k) {
            let mut keyframe = Box::new(ObserverKeyframe::EMPTY);
            estimator.keyframe(k, &mut keyframe);
            keyframes.push(keyframe);
        }
    }
    (estimates, keyframes)
}

/// Restores `keyframe` (of tick k) into a fresh estimator of `kind` and runs it from
/// Measurement{k+1}: the estimates from k+1 on, and the reference's from k+1 on.
fn restored_run(
    s: &Stream,
    kind: ObserverKind,
    keyframe: &ObserverKeyframe,
    measurements: &[Measurement],
) -> Vec<Estimate> {
    let mut restored = s.estimator(kind);
    restored.restore(keyframe).unwrap();
    let from = keyframe.tick as usize + 1;
    run(&mut restored, &measurements[from..])
}

/// The channel frozen across K: a deflection repeating one value from K−30 to K+40, so
/// that the filter has judged it frozen before K (after 25 equal samples) and goes on
/// doing so after, counting its repeats.
fn freeze_a_channel_across(measurements: &mut [Measurement], k: usize) {
    let value = measurements[k - 30].sensors[DEFLECTION0 + 2];
    for m in &mut measurements[k - 30..k + 40] {
        m.sensors[DEFLECTION0 + 2] = value;
    }
}

#[test]
fn an_ekf_restored_at_a_middle_tick_goes_on_bit_for_bit_through_road_events_and_a_frozen_channel() {
    let mut s = stream("bump", 5.0);
    // Where the road events are, in an uninterrupted EKF run.
    let events: Vec<u64> = run(&mut s.estimator(ObserverKind::Ekf), &s.measurements)
        .iter()
        .filter(|e| e.status.has(EstimateStatus::ROAD_EVENT))
        .map(|e| e.header.tick)
        .collect();
    assert!(events.len() > 4, "the bump makes road events: {events:?}");
    let k = events[events.len() / 2] as usize; // road events before and after it
    freeze_a_channel_across(&mut s.measurements, k);
    // Also at each tick after K until one has the Cholesky check half-way.
    let candidates: Vec<u64> = (k as u64..k as u64 + 80).collect();
    let (reference, keyframes) =
        reference_with_keyframes(s.estimator(ObserverKind::Ekf), &s.measurements, &candidates);
    let at_k = &keyframes[0];
    assert_eq!(at_k.tick, k as u64);
    let mid_check = keyframes
        .iter()
        .find(|kf| (kf.covariance.check.factored_columns as usize) < OBSERVER_FILTER_STATES)
        .expect("a factorisation in progress within 80 updates");
    for keyframe in [at_k, mid_check] {
        let from = keyframe.tick as usize + 1;
        let restored = restored_run(&s, ObserverKind::Ekf, keyframe, &s.measurements);
        let tail = &reference[from..];
        assert!(
            tail.iter()
                .any(|e| e.status.has(EstimateStatus::ROAD_EVENT)),
            "the gate fires after the restore"
        );
        assert_bit_identical(&restored, tail, &format!("EKF from {}", keyframe.tick));
    }
    let frozen = &reference[k + 1];
    assert_ne!(
        frozen.status.rejected_channels & (1 << (DEFLECTION0 + 2)),
        0,
        "the frozen channel is rejected after K"
    );

    // The same keyframe without the channel health's memory: no longer the same run.
    let mut forgetful = at_k.clone();
    forgetful.kalman.health_repeats = [0; 17];
    let other = restored_run(&s, ObserverKind::Ekf, &forgetful, &s.measurements);
    assert_ne!(
        estimate_bits(&other[0]),
        estimate_bits(&reference[k + 1]),
        "the health's memory changes the estimate (the test can fail)"
    );
}

#[test]
fn a_fixed_gain_restored_at_a_middle_tick_goes_on_bit_for_bit() {
    let mut s = stream("iso8608", 4.0);
    let k = s.measurements.len() / 2;
    freeze_a_channel_across(&mut s.measurements, k);
    let (reference, keyframes) = reference_with_keyframes(
        s.estimator(ObserverKind::Fixed),
        &s.measurements,
        &[k as u64],
    );
    let restored = restored_run(&s, ObserverKind::Fixed, &keyframes[0], &s.measurements);
    assert_bit_identical(&restored, &reference[k + 1..], "fixed gain");
    assert_ne!(reference[k + 1].status.rejected_channels, 0, "frozen");
    // A fresh filter without the keyframe starts over: not the same estimates.
    let fresh = run(
        &mut s.estimator(ObserverKind::Fixed),
        &s.measurements[k + 1..],
    );
    assert_ne!(estimate_bits(&fresh[0]), estimate_bits(&reference[k + 1]));
}

#[test]
fn a_pass_through_restored_at_a_middle_tick_holds_the_last_good_state_bit_for_bit() {
    let mut s = stream("iso8608", 2.0);
    let k = s.measurements.len() / 2;
    // A bad true state right after K: the estimate is the last good one, from before K.
    s.measurements[k + 1].state.velocity[1] = f64::NAN;
    let (reference, keyframes) = reference_with_keyframes(
        s.estimator(ObserverKind::Truth),
        &s.measurements,
        &[k as u64],
    );
    let restored = restored_run(&s, ObserverKind::Truth, &keyframes[0], &s.measurements);
    assert_bit_identical(&restored, &reference[k + 1..], "pass-through");
    assert!(restored[0].status.has(EstimateStatus::BAD_INPUT));
    assert_eq!(restored[0].state, s.measurements[k].state, "held from K");
}

#[test]
fn the_cholesky_check_in_progress_is_restored_and_fails_at_the_same_tick() {
    let s = stream("iso8608", 3.0);
    // A keyframe just after a copy of P was taken for the Cholesky check.
    let candidates: Vec<u64> = (1000..1080).collect();
    let (_, keyframes) =
        reference_with_keyframes(s.estimator(ObserverKind::Ekf), &s.measurements, &candidates);
    let copied = keyframes
        .iter()
        .find(|k| k.covariance.check.factored_columns == 0)
        .expect("a copy within 80 updates");
    let k0 = copied.tick;
    // The copy being factored made indefinite (its last pivot negative; P itself is
    // intact): the check fails when the factorisation reaches that column.
    let mut doomed = copied.clone();
    let last = OBSERVER_FILTER_STATES - 1;
    doomed.covariance.check.factor_lower[ObserverKeyframe::lower_index(last, last)] = -1.0;
    let mut first = s.estimator(ObserverKind::Ekf);
    first.restore(&doomed).unwrap();
    let k1 = k0 + 1;
    first.estimate(&s.measurements[k1 as usize], 0);
    let mut at_k1 = Box::new(ObserverKeyframe::EMPTY);
    first.keyframe(k1, &mut at_k1);
    let factored = at_k1.covariance.check.factored_columns as usize;
    assert!(
        (1..OBSERVER_FILTER_STATES).contains(&factored),
        "mid-way at K1: {factored} columns"
    );
    let reference = run(&mut first, &s.measurements[k1 as usize + 1..]);
    let reset_tick = |estimates: &[Estimate]| {
        estimates
            .iter()
            .find(|e| e.status.has(EstimateStatus::COVARIANCE_RESET))
            .map(|e| e.header.tick)
    };
    let reset = reset_tick(&reference).expect("the check fails on the indefinite copy");
    assert!(reset > k1, "{reset}");

    let restored = restored_run(&s, ObserverKind::Ekf, &at_k1, &s.measurements);
    assert_bit_identical(
        &restored,
        &reference,
        "EKF with a failing check in progress",
    );

    // The check's state not restored (as if it had restarted): no reset there.
    let mut restarted = at_k1.clone();
    restarted.covariance.check.updates_since_copy = 0;
    restarted.covariance.check.factored_columns = OBSERVER_FILTER_STATES as u32;
    let other = restored_run(&s, ObserverKind::Ekf, &restarted, &s.measurements);
    assert_ne!(
        reset_tick(&other),
        Some(reset),
        "the check's state decides when P is reset"
    );
}

#[test]
fn a_keyframe_that_does_not_fit_is_refused_with_its_reason_and_changes_nothing() {
    let s = stream("bump", 1.5);
    let k = 700usize;
    let (reference, keyframes) =
        reference_with_keyframes(s.estimator(ObserverKind::Ekf), &s.measurements, &[k as u64]);
    let good = &keyframes[0];
    type Edit = fn(&mut ObserverKeyframe);
    let cases: [(&str, Edit, &str); 9] = [
        (
            "format",
            |k| k.format = OBSERVER_KEYFRAME_FORMAT + 1,
            "format 2",
        ),
        ("states", |k| k.filter_states = 67, "67 states"),
        ("kind", |k| k.kind = 9, "estimator code 9"),
        (
            "state",
            |k| k.kalman.state[12] = f64::NAN,
            "kalman.state[12] = NaN",
        ),
        (
            "diagonal",
            |k| k.covariance.upper[ObserverKeyframe::upper_index(40, 40)] = 0.0,
            "covariance.upper[(40, 40)] = 0",
        ),
        (
            "cadence",
            |k| k.covariance.check.updates_since_copy = 64,
            "updates_since_copy must be below",
        ),
        (
            "columns",
            |k| k.covariance.check.factored_columns = 69,
            "factored_columns must be at most",
        ),
        ("flag", |k| k.kalman.has_last_tick = 2, "a flag is 0 or 1"),
        (
            "health",
            |k| k.kalman.health_last[3] = f64::INFINITY,
            "kalman.health_last[3] = inf",
        ),
    ];
    // An estimator in the middle of its run: every refusal leaves it there.
    let mut estimator = s.estimator(ObserverKind::Ekf);
    run(&mut estimator, &s.measurements[..=k]);
    for (name, edit, says) in cases {
        let mut bad = good.clone();
        edit(&mut bad);
        let err = estimator.restore(&bad).unwrap_err();
        assert!(err.to_string().contains(says), "{name}: {err}");
        assert!(err.to_string().contains("tick 700"), "{name}: {err}");
    }
    let after = run(&mut estimator, &s.measurements[k + 1..]);
    assert_bit_identical(&after, &reference[k + 1..], "after the refusals");

    // Another estimator's keyframe.
    let mut fixed = s.estimator(ObserverKind::Fixed);
    match fixed.restore(good) {
        Err(KeyframeError::KindMismatch {
            keyframe, running, ..
        }) => assert_eq!((keyframe, running), ("ekf", "fixed")),
        other => panic!("{other:?}"),
    }
    let mut truth_keyframe = Box::new(ObserverKeyframe::EMPTY);
    s.estimator(ObserverKind::Truth)
        .keyframe(3, &mut truth_keyframe);
    truth_keyframe.pass_through.has_last_good = 1;
    truth_keyframe.pass_through.last_good.position[0] = f64::NEG_INFINITY;
    let err = s
        .estimator(ObserverKind::Truth)
        .restore(&truth_keyframe)
        .unwrap_err();
    assert!(
        err.to_string().contains("pass_through.last_good[0] = -inf"),
        "{err}"
    );
}
