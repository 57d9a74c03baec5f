//! Field-by-field comparison of a recorded message with its replayed twin, on their JSON
//! records: every leaf is compared as text, and a number's text is the shortest one that
//! reads back to the same bits, so equal text is equal bits (0.0 and -0.0 differ). The
//! stamps are left out: they are when the machine did it, not what it computed.
//!
//! [`differ`] first compares the two messages' CDR records with their stamps cleared,
//! byte for byte (CDR writes every f64's bits, so equal bytes are equal bits); only when
//! they differ does it build the JSON records to name the field. A replay compares two
//! messages a tick, and the JSON trees were most of its time.

use serde_json::Value;
use skyloop_recording::{MessageEncoding, Recordable};
use skyloop_shared_types::messages::{Command, Estimate, StepStamps};
use std::cell::RefCell;

/// A replayed message type: what it holds apart from machine time.
pub trait Compared: Recordable + Copy {
    /// The message with its stamps (the fields [`is_stamp`] names) cleared.
    fn without_stamps(self) -> Self;
}

impl Compared for Estimate {
    fn without_stamps(mut self) -> Self {
        self.header.input_arrival_ns = 0;
        self.header.publish_ns = 0;
        self.stamps = StepStamps::default();
        self
    }
}

impl Compared for Command {
    fn without_stamps(mut self) -> Self {
        self.header.input_arrival_ns = 0;
        self.header.publish_ns = 0;
        self.stamps = StepStamps::default();
        self
    }
}

thread_local! {
    /// The two CDR records [`differ`] compares, kept between calls.
    static CDR_RECORDS: RefCell<(Vec<u8>, Vec<u8>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// The first field in which `recorded` and `replayed` differ, stamps left out; `None`
/// when they are identical.
pub fn differ<M: Compared>(recorded: &M, replayed: &M) -> Option<FieldDifference> {
    let same_bytes = CDR_RECORDS.with(|buffers| {
        let (a, b) = &mut *buffers.borrow_mut();
        MessageEncoding::Cdr
            .encode(&recorded.without_stamps().to_record(), a)
            .is_ok()
            && MessageEncoding::Cdr
                .encode(&replayed.without_stamps().to_record(), b)
                .is_ok()
            && a == b
    });
    if same_bytes {
        return None;
    }
    let a = serde_json::to_value(recorded.to_record()).ok()?;
    let b = serde_json::to_value(replayed.to_record()).ok()?;
    first_difference(&a, &b)
}

/// The first field in which two records differ.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDifference {
    /// Dotted path of the field (`state.wheel_heave_m.3`).
    pub field: String,
    /// The recorded value, as text.
    pub recorded: String,
    /// The replayed value, as text.
    pub replayed: String,
}

/// True for the fields that hold machine time, not results.
fn is_stamp(path: &str) -> bool {
    path.starts_with("stamps.") || path == "header.input_arrival_ns" || path == "header.publish_ns"
}

/// The leaves of `value` in order, as (dotted path, text).
pub fn leaves(value: &Value) -> Vec<(String, String)> {
    let mut out = Vec::new();
    walk(value, &mut String::new(), &mut out);
    out
}

fn walk(value: &Value, path: &mut String, out: &mut Vec<(String, String)>) {
    let base = path.len();
    let child = |key: &str, v: &Value, path: &mut String, out: &mut Vec<(String, String)>| {
        if base > 0 {
            path.push('.');
        }
        path.push_str(key);
        walk(v, path, out);
        path.truncate(base);
    };
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                child(k, v, path, out);
            }
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                child(&i.to_string(), v, path, out);
            }
        }
        leaf => out.push((path.clone(), leaf.to_string())),
    }
}

/// The first difference between `recorded` and `replayed`, stamps left out; `None` when
/// they are identical.
pub fn first_difference(recorded: &Value, replayed: &Value) -> Option<FieldDifference> {
    let a = leaves(recorded);
    let b = leaves(replayed);
    let mut a_it = a.iter().filter(|(p, _)| !is_stamp(p));
    let mut b_it = b.iter().filter(|(p, _)| !is_stamp(p));
    loop {
        match (a_it.next(), b_it.next()) {
            (None, None) => return None,
            (Some((pa, va)), Some((pb, vb))) if pa == pb => {
                if va != vb {
                    return Some(FieldDifference {
                        field: pa.clone(),
                        recorded: va.clone(),
                        replayed: vb.clone(),
                    });
                }
            }
            (a, b) => {
                return Some(FieldDifference {
                    field: a.or(b).map(|(p, _)| p.clone()).unwrap_or_default(),
                    recorded: a.map_or("<absent>".into(), |(p, v)| format!("{p} = {v}")),
                    replayed: b.map_or("<absent>".into(), |(p, v)| format!("{p} = {v}")),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_first_differing_leaf_is_named_and_stamps_are_ignored() {
        let a = json!({"header": {"tick": 3, "publish_ns": 10}, "state": {"wheel_heave_m": [0.0, 1.5]}});
        let b = json!({"header": {"tick": 3, "publish_ns": 99}, "state": {"wheel_heave_m": [0.0, 1.5]}});
        assert_eq!(first_difference(&a, &b), None, "publish stamps differ only");
        let c = json!({"header": {"tick": 3, "publish_ns": 10}, "state": {"wheel_heave_m": [-0.0, 1.5]}});
        let d = first_difference(&a, &c).expect("0.0 and -0.0 are different bits");
        assert_eq!(d.field, "state.wheel_heave_m.0");
        assert_eq!((d.recorded.as_str(), d.replayed.as_str()), ("0.0", "-0.0"));
    }

    fn estimate() -> Estimate {
        use skyloop_shared_types::messages::{EstimateStatus, MessageHeader};
        use skyloop_shared_types::state::VehicleState;
        Estimate {
            header: MessageHeader {
                tick: 7,
                ..MessageHeader::default()
            },
            state: VehicleState::AT_REST,
            variance: VehicleState::AT_REST,
            nis: 3.5,
            nis_dof: 17,
            status: EstimateStatus::default(),
            stamps: StepStamps::default(),
        }
    }

    #[test]
    fn messages_that_differ_in_their_stamps_only_are_identical_and_one_bit_is_named() {
        let recorded = estimate();
        let mut replayed = recorded;
        replayed.header.publish_ns = 123_456;
        replayed.header.input_arrival_ns = 99;
        replayed.stamps = StepStamps {
            plant_wake_ns: 5,
            ..StepStamps::default()
        };
        assert_eq!(differ(&recorded, &replayed), None);
        replayed.state.velocity[2] = -0.0;
        assert_ne!(recorded.state.velocity[2].to_bits(), (-0.0f64).to_bits());
        let d = differ(&recorded, &replayed).expect("-0.0 is another bit pattern");
        assert!(d.field.starts_with("state."), "{d:?}");
        let mut one_ulp = recorded;
        one_ulp.nis = f64::from_bits(recorded.nis.to_bits() + 1);
        assert_eq!(differ(&recorded, &one_ulp).unwrap().field, "nis");
    }

    #[test]
    fn numbers_one_ulp_apart_differ() {
        let x = 0.1f64;
        let y = f64::from_bits(x.to_bits() + 1);
        let d = first_difference(&json!({ "v": x }), &json!({ "v": y })).unwrap();
        assert_eq!(d.field, "v");
        assert_ne!(d.recorded, d.replayed);
    }
}
