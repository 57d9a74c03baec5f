//! Records: bit-exact round trips through JSON text, and JSON Schema validation.

use crate::common;

use common::Rng;
use serde_json::Value;
use skyloop_recording::{json_schema, schema_of, Gap, Recordable, GAP_SCHEMA};
use skyloop_shared_types::messages::{
    Command, Estimate, Measurement, ServiceEvent, Truth, NO_TICK,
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

fn state_bits(x: &VehicleState) -> Vec<u64> {
    x.position
        .iter()
        .chain(&x.velocity)
        .map(|&v| bits(v))
        .collect()
}

/// Every field of a message as bits, in a fixed order.
trait Bits {
    fn bits(&self) -> Vec<u64>;
}

fn header_bits(h: &skyloop_shared_types::messages::MessageHeader) -> Vec<u64> {
    vec![
        h.tick,
        h.sim_time_ns,
        h.release_ns,
        h.input_arrival_ns,
        h.publish_ns,
    ]
}

fn stamps_bits(s: &skyloop_shared_types::messages::StepStamps) -> Vec<u64> {
    vec![
        s.release_ns,
        s.plant_wake_ns,
        s.measurement_publish_ns,
        s.observer_input_ns,
        s.estimate_publish_ns,
        s.controller_input_ns,
        s.command_publish_ns,
    ]
}

impl Bits for Measurement {
    fn bits(&self) -> Vec<u64> {
        let mut out = header_bits(&self.header);
        out.extend(self.sensors.iter().map(|&v| bits(v)));
        out.extend(state_bits(&self.state));
        out.extend(self.applied_current_a.iter().map(|&v| bits(v)));
        out.extend(self.current_a.iter().map(|&v| bits(v)));
        out
    }
}

impl Bits for Truth {
    fn bits(&self) -> Vec<u64> {
        let mut out = header_bits(&self.header);
        out.extend(state_bits(&self.state));
        out.extend(self.applied_current_a.iter().map(|&v| bits(v)));
        out.extend(self.body_acceleration.iter().map(|&v| bits(v)));
        out
    }
}

impl Bits for Estimate {
    fn bits(&self) -> Vec<u64> {
        let mut out = header_bits(&self.header);
        out.extend(state_bits(&self.state));
        out.extend(state_bits(&self.variance));
        out.push(bits(self.nis));
        out.push(self.nis_dof as u64);
        out.push(self.status.flags as u64);
        out.push(self.status.rejected_channels as u64);
        out.extend(stamps_bits(&self.stamps));
        out
    }
}

impl Bits for Command {
    fn bits(&self) -> Vec<u64> {
        let mut out = header_bits(&self.header);
        out.extend(self.current_a.iter().map(|&v| bits(v)));
        out.extend(self.law_name.iter().map(|&b| b as u64));
        out.push(self.status.flags as u64);
        out.extend(stamps_bits(&self.stamps));
        out
    }
}

impl Bits for ServiceEvent {
    fn bits(&self) -> Vec<u64> {
        let mut out = vec![
            self.kind as u64,
            self.cause as u64,
            self.tick,
            self.publish_ns,
            self.sequence,
            self.pid as u64,
            self.generation,
        ];
        for t in [self.law.as_str(), self.from_law.as_str()] {
            out.extend(t.unwrap().bytes().map(u64::from));
            out.push(u64::MAX);
        }
        out.extend(self.text.as_str().unwrap().bytes().map(u64::from));
        out
    }
}

fn through_json<M: Recordable>(m: &M) -> M {
    let text = serde_json::to_vec(&m.to_record()).unwrap();
    let record: M::Record = serde_json::from_slice(&text).unwrap();
    M::from_record(record).unwrap()
}

fn round_trips<M: Recordable + Bits>(mut make: impl FnMut(&mut Rng) -> M) {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for i in 0..3000 {
        let m = make(&mut rng);
        let back = through_json(&m);
        assert_eq!(m.bits(), back.bits(), "{} #{i}", M::SCHEMA);
        assert_eq!(back.tick(), m.tick());
        assert_eq!(back.publish_ns(), m.publish_ns());
    }
}

#[test]
fn measurements_round_trip_bit_for_bit() {
    round_trips(Rng::measurement);
}

#[test]
fn truths_round_trip_bit_for_bit() {
    round_trips(Rng::truth);
}

#[test]
fn estimates_round_trip_bit_for_bit() {
    round_trips(Rng::estimate);
}

#[test]
fn commands_round_trip_bit_for_bit() {
    round_trips(Rng::command);
}

#[test]
fn events_round_trip_bit_for_bit() {
    round_trips(Rng::event);
}

#[test]
fn negative_zero_and_non_finite_values_survive() {
    let (mut m, ..) = common::realistic_tick(3);
    m.sensors[0] = -0.0;
    m.sensors[1] = f64::NAN;
    m.sensors[2] = f64::INFINITY;
    m.sensors[3] = f64::NEG_INFINITY;
    let json: Value = serde_json::to_value(m.to_record()).unwrap();
    assert_eq!(json["sensors"]["pitch_rate_rad_s"], "NaN");
    assert_eq!(json["sensors"]["roll_rate_rad_s"], "inf");
    assert_eq!(json["sensors"]["deflection_m"][0], "-inf");
    let back = through_json(&m);
    assert_eq!(back.sensors[0].to_bits(), (-0.0f64).to_bits());
    assert!(back.sensors[1].is_nan());
    assert_eq!(back.sensors[2], f64::INFINITY);
    assert_eq!(back.sensors[3], f64::NEG_INFINITY);
}

#[test]
fn records_read_like_the_brief_says() {
    let (m, t, e, c) = common::realistic_tick(42);
    let m: Value = serde_json::to_value(m.to_record()).unwrap();
    assert_eq!(m["header"]["tick"], 42);
    assert!(m["sensors"]["heave_acceleration_m_s2"].is_number());
    assert_eq!(m["sensors"]["deflection_m"].as_array().unwrap().len(), 14);
    assert_eq!(
        m["state"]["wheel_heave_rate_m_s"].as_array().unwrap().len(),
        14
    );
    assert!(m["applied_current_a"]["left_7"].is_number());
    let t: Value = serde_json::to_value(t.to_record()).unwrap();
    assert!(t["body_acceleration"]["pitch_rad_s2"].is_number());
    let e: Value = serde_json::to_value(e.to_record()).unwrap();
    assert!(e["variance"]["wheel_heave_rate_m2_s2"].is_array());
    assert_eq!(e["status"]["flag_names"], "ekf");
    assert_eq!(e["nis_dof"], 17);
    let c: Value = serde_json::to_value(c.to_record()).unwrap();
    assert_eq!(c["law"], "skyhook-nonlinear");
    assert!(c.get("law_name_bytes").is_none());
    let mut ev = ServiceEvent::new(skyloop_shared_types::messages::ServiceEventKind::LawTookOver);
    ev.cause = skyloop_shared_types::messages::TakeOverCause::Fallback;
    let v: Value = serde_json::to_value(ev.to_record()).unwrap();
    assert_eq!(v["kind"], "law-took-over");
    assert_eq!(v["cause"], "fallback");
    assert_eq!(v["tick"], Value::Null);
    assert_eq!(through_json(&ev).tick, NO_TICK);
}

#[test]
fn a_text_too_long_for_its_field_is_refused_on_read() {
    let ev = ServiceEvent::new(skyloop_shared_types::messages::ServiceEventKind::LawFault);
    let mut record = ev.to_record();
    record.law = "x".repeat(65);
    let err = ServiceEvent::from_record(record).unwrap_err();
    assert!(err.to_string().contains("65 bytes"), "{err}");
    let (.., c) = common::realistic_tick(1);
    let mut record = c.to_record();
    record.law = "a-law-name-that-is-longer-than-32-bytes".into();
    assert!(Command::from_record(record).is_err());
}

/// The schema of `M` as text, after checking what every schema must be.
fn schema_text<M: Recordable>() -> String {
    let schema = json_schema::<M>();
    assert_eq!(schema["title"], M::SCHEMA);
    assert!(
        !schema.to_string().contains("$ref"),
        "{}: sub-schemas are inlined",
        M::SCHEMA
    );
    schema.to_string()
}

fn validates<M: Recordable>(mut make: impl FnMut(&mut Rng) -> M, wrong: &[&str]) {
    let schema = schema_text::<M>();
    let mut rng = Rng(77);
    let records: Vec<String> = (0..300)
        .map(|_| serde_json::to_string(&make(&mut rng).to_record()).unwrap())
        .collect();
    // A string where a number goes, a number where a string goes, a missing field.
    let good = serde_json::to_value(make(&mut rng).to_record()).unwrap();
    let mut bad: Vec<(String, String)> = Vec::new();
    for pointer in wrong {
        let mut changed = good.clone();
        let slot = changed
            .pointer_mut(pointer)
            .unwrap_or_else(|| panic!("{pointer}"));
        *slot = if slot.is_string() {
            Value::from(1.5)
        } else {
            Value::from("1.5")
        };
        bad.push((format!("{pointer} changed type"), changed.to_string()));
    }
    if good.get("header").is_some() {
        let mut headless = good.clone();
        headless.as_object_mut().unwrap().remove("header");
        bad.push(("no header".to_string(), headless.to_string()));
    }
    let Some(judge) = JsonSchemaJudge::installed_or_skip(M::SCHEMA) else {
        return;
    };
    let verdicts = judge.judge(&schema, &records).unwrap();
    for (record, verdict) in records.iter().zip(&verdicts) {
        if let Some(e) = verdict {
            panic!("{}: {e}\n{record}", M::SCHEMA);
        }
    }
    let texts: Vec<&str> = bad.iter().map(|(_, text)| text.as_str()).collect();
    let verdicts = judge.judge(&schema, &texts).unwrap();
    for ((what, _), verdict) in bad.iter().zip(&verdicts) {
        assert!(verdict.is_some(), "{}: {what} yet validates", M::SCHEMA);
    }
}

#[test]
fn every_record_validates_against_its_schema_and_a_wrong_type_does_not() {
    validates(
        Rng::measurement,
        &[
            "/header/tick",
            "/sensors/heave_acceleration_m_s2",
            "/state/wheel_heave_m/3",
            "/current_a/right_1",
        ],
    );
    validates(
        Rng::truth,
        &["/body_acceleration/roll_rad_s2", "/state/heave_m"],
    );
    validates(
        Rng::estimate,
        &[
            "/nis",
            "/variance/heave_m2",
            "/status/flags",
            "/stamps/plant_wake_ns",
        ],
    );
    validates(
        Rng::command,
        &["/law", "/current_a/left_7", "/status/flags"],
    );
    validates(Rng::event, &["/kind", "/text", "/pid", "/sequence"]);
}

#[test]
fn gaps_validate_against_their_schema() {
    let schema = schema_of::<Gap>(GAP_SCHEMA);
    assert_eq!(schema["title"], GAP_SCHEMA);
    let gap = Gap {
        topic: "/measurement".into(),
        first_tick: 10,
        last_tick: 12,
        reason: "overflow".into(),
    };
    let json = serde_json::to_value(&gap).unwrap();
    let mut bad = json.clone();
    bad["first_tick"] = "10".into();
    let Some(judge) = JsonSchemaJudge::installed_or_skip(GAP_SCHEMA) else {
        return;
    };
    let verdicts = judge
        .judge(&schema.to_string(), &[json.to_string(), bad.to_string()])
        .unwrap();
    assert_eq!(verdicts[0], None, "a gap validates");
    assert!(verdicts[1].is_some(), "a gap with a text tick does not");
}

#[test]
fn schemas_describe_their_properties() {
    let schema = json_schema::<Measurement>();
    let heave = &schema["properties"]["sensors"]["properties"]["heave_acceleration_m_s2"];
    assert!(
        heave["description"].as_str().unwrap().contains("m/s²"),
        "{heave}"
    );
    let enum_texts = heave["anyOf"][1]["enum"].clone();
    assert_eq!(enum_texts, serde_json::json!(["NaN", "inf", "-inf"]));
}
