//! [`Real`]: an f64 that survives JSON whatever its value (and binary formats as its raw
//! bits).

use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::borrow::Cow;
use std::fmt;

/// An f64 in a record: a finite value is a JSON number (printed shortest-round-trip and
/// parsed back exactly: serde_json's `float_roundtrip`), so every bit comes back, `-0.0`
/// included; a non-finite one (a sensor fault can read NaN or infinity) is one of the
/// strings `"NaN"`, `"inf"`, `"-inf"`, which JSON numbers cannot express. A NaN's payload
/// and sign are not kept: every NaN reads back as [`f64::NAN`]. In a binary format
/// (serde's `is_human_readable() == false`, e.g. [`crate::cdr`]) it is the plain f64, every
/// bit kept, a NaN's payload too.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Real(pub f64);

/// The text of a NaN.
pub const NAN_TEXT: &str = "NaN";
/// The text of +∞.
pub const INF_TEXT: &str = "inf";
/// The text of −∞.
pub const NEG_INF_TEXT: &str = "-inf";

impl Real {
    /// The text of a non-finite value, `None` for a finite one.
    pub fn non_finite_text(v: f64) -> Option<&'static str> {
        if v.is_nan() {
            Some(NAN_TEXT)
        } else if v == f64::INFINITY {
            Some(INF_TEXT)
        } else if v == f64::NEG_INFINITY {
            Some(NEG_INF_TEXT)
        } else {
            None
        }
    }

    /// The value of one of the non-finite texts.
    pub fn from_text(text: &str) -> Option<f64> {
        match text {
            NAN_TEXT => Some(f64::NAN),
            INF_TEXT => Some(f64::INFINITY),
            NEG_INF_TEXT => Some(f64::NEG_INFINITY),
            _ => None,
        }
    }
}

impl From<f64> for Real {
    fn from(v: f64) -> Self {
        Real(v)
    }
}

impl From<Real> for f64 {
    fn from(r: Real) -> Self {
        r.0
    }
}

impl Serialize for Real {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        if !serializer.is_human_readable() {
            return serializer.serialize_f64(self.0);
        }
        match Real::non_finite_text(self.0) {
            Some(text) => serializer.serialize_str(text),
            None => serializer.serialize_f64(self.0),
        }
    }
}

struct RealVisitor;

impl Visitor<'_> for RealVisitor {
    type Value = Real;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or one of \"NaN\", \"inf\", \"-inf\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Real, E> {
        Ok(Real(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Real, E> {
        Ok(Real(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Real, E> {
        Ok(Real(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Real, E> {
        Real::from_text(v)
            .map(Real)
            .ok_or_else(|| E::invalid_value(de::Unexpected::Str(v), &self))
    }
}

impl<'de> Deserialize<'de> for Real {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        if !deserializer.is_human_readable() {
            return f64::deserialize(deserializer).map(Real);
        }
        deserializer.deserialize_any(RealVisitor)
    }
}

impl JsonSchema for Real {
    fn inline_schema() -> bool {
        true
    }

    fn schema_name() -> Cow<'static, str> {
        "Real".into()
    }

    fn json_schema(_generator: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "anyOf": [
                { "type": "number" },
                { "type": "string", "enum": [NAN_TEXT, INF_TEXT, NEG_INF_TEXT] }
            ]
        })
    }
}
