//! The observer's keyframe record: every bit of every field comes back through JSON text
//! (NaN as NaN), the record validates against its schema, a triangle of the wrong length
//! or a wrong type is refused.

use crate::common;

use common::Rng;
use skyloop_recording::{json_schema, Recordable};
use skyloop_shared_types::messages::{
    KeyframeEstimator, ObserverKeyframe, OBSERVER_CHANNELS, OBSERVER_FILTER_STATES,
    OBSERVER_KEYFRAME_FORMAT, OBSERVER_TRIANGLE_ENTRIES,
};
use skyloop_shared_types::state::VehicleState;
use skyloop_test_support::json_schema_judge::JsonSchemaJudge;

/// Bits of an f64, every NaN alike (the documented loss: NaN payloads).
fn bits(v: f64) -> u64 {
    if v.is_nan() {
        f64::NAN.to_bits()
    } else {
        v.to_bits()
    }
}

/// Every field of a keyframe as bits, in a fixed order.
fn keyframe_bits(k: &ObserverKeyframe) -> Vec<u64> {
    let mut out = vec![
        u64::from(k.format),
        u64::from(k.kind),
        k.tick,
        k.publish_ns,
        u64::from(k.filter_states),
        u64::from(k.channels),
        u64::from(k.kalman.has_last_tick),
        k.kalman.last_tick,
    ];
    out.extend(k.kalman.state.iter().map(|&v| bits(v)));
    out.extend(k.kalman.health_last.iter().map(|&v| bits(v)));
    out.extend(k.kalman.health_repeats.iter().map(|&v| u64::from(v)));
    out.extend(k.covariance.upper.iter().map(|&v| bits(v)));
    out.push(u64::from(k.covariance.check.updates_since_copy));
    out.push(u64::from(k.covariance.check.factored_columns));
    out.extend(k.covariance.check.factor_lower.iter().map(|&v| bits(v)));
    out.push(u64::from(k.pass_through.has_last_good));
    let good = &k.pass_through.last_good;
    out.extend(good.position.iter().chain(&good.velocity).map(|&v| bits(v)));
    out
}

/// A keyframe with every field random (any bit pattern, the specials often).
fn random_keyframe(rng: &mut Rng) -> Box<ObserverKeyframe> {
    let mut k = Box::new(ObserverKeyframe::EMPTY);
    k.format = rng.u32();
    k.kind = rng.u32() % 5;
    k.tick = rng.next();
    k.publish_ns = rng.next();
    k.filter_states = rng.u32();
    k.channels = rng.u32();
    k.kalman.has_last_tick = rng.u32();
    k.kalman.last_tick = rng.next();
    k.kalman.state = rng.array::<OBSERVER_FILTER_STATES>();
    k.kalman.health_last = rng.array::<OBSERVER_CHANNELS>();
    k.kalman.health_repeats = std::array::from_fn(|_| rng.u32());
    for v in k.covariance.upper.iter_mut() {
        *v = rng.f64();
    }
    k.covariance.check.updates_since_copy = rng.u32();
    k.covariance.check.factored_columns = rng.u32();
    for v in k.covariance.check.factor_lower.iter_mut() {
        *v = rng.f64();
    }
    k.pass_through.has_last_good = rng.u32();
    k.pass_through.last_good = VehicleState {
        position: rng.array(),
        velocity: rng.array(),
    };
    k
}

#[test]
fn every_bit_of_a_keyframe_comes_back_through_json_text() {
    let mut rng = Rng(2024);
    for _ in 0..20 {
        let k = random_keyframe(&mut rng);
        let text = serde_json::to_string(&k.to_record()).unwrap();
        let back = ObserverKeyframe::from_record(serde_json::from_str(&text).unwrap()).unwrap();
        assert_eq!(keyframe_bits(&back), keyframe_bits(&k));
    }
}

#[test]
fn the_record_names_the_estimator_and_puts_the_states_where_their_units_say() {
    let mut k = ObserverKeyframe::EMPTY;
    k.format = OBSERVER_KEYFRAME_FORMAT;
    k.kind = KeyframeEstimator::Ekf.code();
    for (i, v) in k.kalman.state.iter_mut().enumerate() {
        *v = i as f64;
    }
    k.kalman.health_last[0] = f64::NAN;
    k.covariance.upper[ObserverKeyframe::upper_index(0, 67)] = 0.25;
    let json = serde_json::to_value(k.to_record()).unwrap();
    assert_eq!(json["observer"], "ekf");
    let state = &json["kalman"]["state"];
    assert_eq!(state["vehicle"]["heave_m"], 0.0);
    assert_eq!(state["vehicle"]["heave_rate_m_s"], 17.0);
    assert_eq!(state["road_height_m"][0], 34.0);
    assert_eq!(state["road_rate_m_s"][13], 61.0);
    assert_eq!(state["body_disturbance"]["roll_rad_s2"], 64.0);
    assert_eq!(state["imu_bias"]["roll_rate_rad_s"], 67.0);
    assert_eq!(
        json["kalman"]["health_last"]["heave_acceleration_m_s2"],
        "NaN"
    );
    assert_eq!(json["covariance"]["upper_row_major"][67], 0.25);
    k.kind = 0;
    assert_eq!(
        serde_json::to_value(k.to_record()).unwrap()["observer"],
        "unknown"
    );
}

#[test]
fn a_triangle_of_another_length_or_a_wrong_type_is_refused() {
    let k = random_keyframe(&mut Rng(7));
    let good = serde_json::to_value(k.to_record()).unwrap();
    for (pointer, entries) in [
        ("/covariance/upper_row_major", OBSERVER_TRIANGLE_ENTRIES - 1),
        ("/covariance/upper_row_major", OBSERVER_TRIANGLE_ENTRIES + 1),
        (
            "/covariance/check/factor_lower_column_major",
            OBSERVER_TRIANGLE_ENTRIES - 1,
        ),
    ] {
        let mut bad = good.clone();
        *bad.pointer_mut(pointer).unwrap() = serde_json::Value::from(vec![0.5; entries]);
        let err = serde_json::from_value::<<ObserverKeyframe as Recordable>::Record>(bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("invalid length {entries}")), "{err}");
        assert!(err.contains("2346 entries"), "{err}");
    }
    let mut short = good.clone();
    *short.pointer_mut("/covariance/upper_row_major").unwrap() =
        serde_json::Value::from(vec![0.5; 3]);
    let mut wrong: Vec<(String, String)> =
        vec![("a short triangle".to_string(), short.to_string())];
    for pointer in [
        "/kalman/state/imu_bias/pitch_rate_rad_s",
        "/tick",
        "/observer",
    ] {
        let mut bad = good.clone();
        let slot = bad.pointer_mut(pointer).unwrap();
        *slot = if slot.is_string() {
            serde_json::Value::from(1.5)
        } else {
            serde_json::Value::from("1.5")
        };
        wrong.push((format!("{pointer} of a wrong type"), bad.to_string()));
    }
    let Some(judge) = JsonSchemaJudge::installed_or_skip("the observer keyframe") else {
        return;
    };
    let schema = json_schema::<ObserverKeyframe>().to_string();
    assert!(
        judge.is_valid(&schema, &good.to_string()),
        "a keyframe validates"
    );
    let texts: Vec<&str> = wrong.iter().map(|(_, text)| text.as_str()).collect();
    let verdicts = judge.judge(&schema, &texts).unwrap();
    for ((what, _), verdict) in wrong.iter().zip(&verdicts) {
        assert!(verdict.is_some(), "{what} validates");
    }
}

#[test]
fn the_schema_inlines_its_parts_and_describes_the_triangles_layout() {
    let schema = json_schema::<ObserverKeyframe>();
    assert_eq!(schema["title"], "skyloop.ObserverKeyframe");
    let text = schema.to_string();
    assert!(!text.contains("$ref"), "inlined");
    assert!(text.contains("row by row"), "the covariance's layout");
    assert!(text.contains("column by column"), "the factor's layout");
}
