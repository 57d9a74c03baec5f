//! The record types of the schemas this crate writes, found by a channel's schema name,
//! for consumers that take any topic (the CSV export): a record of a known schema, JSON or
//! CDR, is read as its type (an extra field, a wrong type, a number out of range or a
//! bare `NaN` is a malformed record, which costs that record only) and flattened into CSV
//! cells ([`RowCells`]); a JSON record of another schema is flattened as its JSON text
//! says, keys in their order.

use crate::encoding::{with_record, EncodingError, MessageEncoding, WithRecord};
use crate::reader::RecordedMessage;
use crate::row_cells::{CellError, RowCells};
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{Serialize, SerializeMap, SerializeSeq, Serializer};
use std::fmt;

/// Flattens `m`'s record into `cells` ([`RowCells::flatten`]: true when the row's leaf
/// paths differ from the last row's), or says why it is malformed.
pub(crate) fn record_cells(m: &RecordedMessage, cells: &mut RowCells) -> Result<bool, String> {
    struct IntoCells<'c>(&'c mut RowCells);
    impl WithRecord for IntoCells<'_> {
        type Out = Result<bool, CellError>;
        fn with<R: Serialize>(self, record: &R) -> Result<Self::Out, EncodingError> {
            Ok(self.0.flatten(record))
        }
    }
    let encoding =
        MessageEncoding::of_message_encoding(&m.message_encoding).map_err(|e| e.to_string())?;
    match with_record(encoding, &m.schema_name, &m.data, IntoCells(&mut *cells)) {
        Ok(flattened) => flattened.map_err(|e| e.to_string()),
        Err(EncodingError::UnknownSchema(_)) if encoding == MessageEncoding::Json => {
            let value: Ordered = serde_json::from_slice(&m.data).map_err(|e| e.to_string())?;
            cells.flatten(&value).map_err(|e| e.to_string())
        }
        Err(e) => Err(e.to_string()),
    }
}

/// A JSON value that keeps its object's keys in their text order.
pub(crate) enum Ordered {
    Null,
    Bool(bool),
    Number(serde_json::Number),
    String(String),
    Array(Vec<Ordered>),
    Object(Vec<(String, Ordered)>),
}

impl Serialize for Ordered {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Ordered::Null => serializer.serialize_unit(),
            Ordered::Bool(b) => serializer.serialize_bool(*b),
            Ordered::Number(n) => n.serialize(serializer),
            Ordered::String(s) => serializer.serialize_str(s),
            Ordered::Array(items) => {
                let mut seq = serializer.serialize_seq(Some(items.len()))?;
                for item in items {
                    seq.serialize_element(item)?;
                }
                seq.end()
            }
            Ordered::Object(entries) => {
                let mut map = serializer.serialize_map(Some(entries.len()))?;
                for (k, v) in entries {
                    map.serialize_entry(k, v)?;
                }
                map.end()
            }
        }
    }
}

struct OrderedVisitor;

impl<'de> Visitor<'de> for OrderedVisitor {
    type Value = Ordered;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_unit<E>(self) -> Result<Ordered, E> {
        Ok(Ordered::Null)
    }
    fn visit_none<E>(self) -> Result<Ordered, E> {
        Ok(Ordered::Null)
    }
    fn visit_bool<E>(self, v: bool) -> Result<Ordered, E> {
        Ok(Ordered::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Ordered, E> {
        Ok(Ordered::Number(v.into()))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Ordered, E> {
        Ok(Ordered::Number(v.into()))
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Ordered, E> {
        serde_json::Number::from_f64(v)
            .map(Ordered::Number)
            .ok_or_else(|| E::custom("a non-finite number"))
    }
    fn visit_str<E>(self, v: &str) -> Result<Ordered, E> {
        Ok(Ordered::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Ordered, E> {
        Ok(Ordered::String(v))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Ordered, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Ok(Ordered::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered, A::Error> {
        let mut entries = Vec::new();
        while let Some((k, v)) = map.next_entry::<String, Ordered>()? {
            entries.push((k, v));
        }
        Ok(Ordered::Object(entries))
    }
}

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(OrderedVisitor)
    }
}
