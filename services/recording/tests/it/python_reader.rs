//! The independent judge of the CDR encoding: Python's `mcap` reader with the ROS 2
//! decoder of `mcap-ros2-support` (installed by scripts/install-mcap-python.sh into
//! target/mcap-venv) reads a CDR recording of every message type with tricky values
//! (NaN with a payload, ±∞, −0.0, subnormals, texts with quotes, control characters and
//! multi-byte UTF-8, events with and without a tick, raw law-name bytes), parsing the
//! file's ros2msg schemas itself; every decoded field must equal the Rust value, f64 bit
//! for bit. Without Python or PyPI the test says "skipped: …" and why.

use crate::common;

use common::Rng;
use serde_json::Value;
use skyloop_recording::{event_topic, MessageEncoding, Recordable, RecordingWriter, WriterOptions};
use skyloop_shared_types::messages::EventSource;
use skyloop_test_support::installer::installed_by;
use std::path::Path;
use std::process::Command;

/// The bits of an f64 as Python prints them (`struct.pack(">d", v).hex()`).
fn hex(v: f64) -> String {
    format!("{:016x}", v.to_bits())
}

/// Compares the Rust record's JSON value with Python's decoded message (f64 as
/// `{"f64": hex}`; an option as a list of 0 or 1; bytes as a list), at `path`.
fn compare(rust: &Value, py: &Value, path: &str) -> Result<(), String> {
    let differ = || Err(format!("{path}: Rust {rust} vs Python {py}"));
    if let Some(bits) = py.get("f64").and_then(Value::as_str) {
        let nan = || u64::from_str_radix(bits, 16).is_ok_and(|b| f64::from_bits(b).is_nan());
        return match rust {
            Value::Number(n) if hex(n.as_f64().expect("an f64")) == bits => Ok(()),
            Value::String(s) if s == "NaN" && nan() => Ok(()),
            Value::String(s) if s == "inf" && bits == hex(f64::INFINITY) => Ok(()),
            Value::String(s) if s == "-inf" && bits == hex(f64::NEG_INFINITY) => Ok(()),
            _ => differ(),
        };
    }
    match (rust, py) {
        (Value::Object(r), Value::Object(p)) => {
            if let Some(k) = r.keys().find(|k| !p.contains_key(*k)) {
                return Err(format!("{path}.{k}: missing in Python's message"));
            }
            for (k, pv) in p {
                compare(r.get(k).unwrap_or(&Value::Null), pv, &format!("{path}.{k}"))?;
            }
            Ok(())
        }
        // An absent option: the empty sequence.
        (Value::Null, Value::Array(p)) if p.is_empty() => Ok(()),
        (Value::Array(r), Value::Array(p)) if r.len() == p.len() => r
            .iter()
            .zip(p)
            .enumerate()
            .try_for_each(|(i, (r, p))| compare(r, p, &format!("{path}[{i}]"))),
        // A present option of a value: one element.
        (r, Value::Array(p)) if p.len() == 1 && !r.is_array() => compare(r, &p[0], path),
        (r, p) if r == p => Ok(()),
        _ => differ(),
    }
}

#[test]
fn python_mcap_ros2_reads_every_cdr_message_field_for_field() {
    let python = match installed_by("install-mcap-python.sh") {
        Ok(p) => p,
        Err(why) => {
            eprintln!("skipped: Python's mcap reader is absent ({why})");
            return;
        }
    };
    let dir = std::env::temp_dir().join(format!("skyloop-pyreader-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("every-type.mcap");
    let options = WriterOptions {
        encoding: MessageEncoding::Cdr,
        ..WriterOptions::default()
    };
    let mut w = RecordingWriter::create_with(&path, "skyloop", options).unwrap();
    let mut expected: Vec<(String, Value)> = Vec::new();
    let mut rng = Rng(0xC0FF_EE00_1234_5678);
    let mut at = 0u64;
    let mut put = |topic: &str, record: Value| expected.push((topic.to_string(), record));
    // A NaN with a payload, whose bits Python must see as they are.
    let (mut tricky, ..) = common::realistic_tick(1);
    tricky.sensors[0] = f64::from_bits(0x7ff8_0000_dead_beef);
    tricky.sensors[1] = -0.0;
    tricky.sensors[2] = 5e-324;
    tricky.state.position[0] = f64::INFINITY;
    tricky.state.velocity[0] = f64::NEG_INFINITY;
    w.write(&tricky, at).unwrap();
    put(
        "/measurement",
        serde_json::to_value(tricky.to_record()).unwrap(),
    );
    for i in 0..60 {
        at += 1;
        match i % 5 {
            0 => {
                let m = rng.measurement();
                w.write(&m, at).unwrap();
                put("/measurement", serde_json::to_value(m.to_record()).unwrap());
            }
            1 => {
                let m = rng.truth();
                w.write(&m, at).unwrap();
                put("/truth", serde_json::to_value(m.to_record()).unwrap());
            }
            2 => {
                let m = rng.estimate();
                w.write(&m, at).unwrap();
                put("/estimate", serde_json::to_value(m.to_record()).unwrap());
            }
            3 => {
                let m = rng.command();
                w.write(&m, at).unwrap();
                put("/command", serde_json::to_value(m.to_record()).unwrap());
            }
            _ => {
                let m = rng.event();
                let topic = event_topic(EventSource::Laws);
                w.write_on(&topic, &m, at).unwrap();
                put(&topic, serde_json::to_value(m.to_record()).unwrap());
            }
        }
    }
    w.finish().unwrap();

    let out = Command::new(&python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python_reader/read_cdr.py"))
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "Python's reader failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), expected.len(), "messages Python decoded");
    let mut raw_law_names = 0;
    for (i, (line, (topic, record))) in lines.iter().zip(&expected).enumerate() {
        assert_eq!(line["topic"], topic.as_str(), "message {i}");
        assert!(line["schema"].as_str().unwrap().starts_with("skyloop/msg/"));
        if let Err(e) = compare(record, &line["value"], &format!("{topic} #{i}")) {
            panic!("{e}");
        }
        raw_law_names += usize::from(record.get("law_name_bytes").is_some());
    }
    assert!(raw_law_names > 0, "some commands carry raw law-name bytes");
    // The NaN's payload, as Python read it.
    assert_eq!(
        lines[0]["value"]["sensors"]["heave_acceleration_m_s2"]["f64"],
        "7ff80000deadbeef"
    );
    assert_eq!(
        lines[0]["value"]["sensors"]["pitch_rate_rad_s"]["f64"],
        "8000000000000000"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_comparison_sees_one_bit_an_option_and_a_missing_field() {
    use serde_json::json;
    let one = json!(1.0);
    assert!(compare(&one, &json!({"f64": hex(1.0)}), "x").is_ok());
    assert!(compare(
        &one,
        &json!({"f64": hex(f64::from_bits(1.0f64.to_bits() + 1))}),
        "x"
    )
    .is_err());
    assert!(compare(&json!(-0.0), &json!({"f64": hex(0.0)}), "x").is_err());
    assert!(compare(&json!("NaN"), &json!({"f64": hex(f64::NAN)}), "x").is_ok());
    assert!(compare(&json!("inf"), &json!({"f64": hex(f64::NEG_INFINITY)}), "x").is_err());
    assert!(compare(&Value::Null, &json!([]), "x").is_ok());
    assert!(compare(&Value::Null, &json!([5]), "x").is_err());
    assert!(compare(&json!(5), &json!([5]), "x").is_ok());
    assert!(compare(&json!(5), &json!([6]), "x").is_err());
    assert!(compare(&json!({"a": 1, "b": 2}), &json!({"a": 1}), "x").is_err());
    assert!(compare(&json!({"a": "t"}), &json!({"a": "u"}), "x").is_err());
    assert!(compare(&json!([1, 2]), &json!([1, 2, 3]), "x").is_err());
}
