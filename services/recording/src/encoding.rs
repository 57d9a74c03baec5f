//! [`MessageEncoding`]: how a recording's messages are written (JSON or CDR), and the
//! one place that turns a record's bytes back into a record, whichever it is.
//!
//! Both encodings carry the same record types of [`crate::records`]: JSON with a JSON
//! Schema (`json` + `jsonschema`), CDR with a ROS 2 message definition (`cdr` + `ros2msg`).
//! A CDR record read as JSON ([`record_json`]) is the JSON value the JSON encoding would
//! have written, so export and comparisons do not depend on the encoding.

use crate::cdr::{from_cdr, to_cdr, CdrError};
use crate::records::{Gap, Recordable, GAP_SCHEMA};
use crate::ros2msg::{ros2_schema_name, ROS_PACKAGE};
use serde::de::DeserializeOwned;
use serde::Serialize;
use skyloop_shared_types::messages::{
    Command, ControllerKeyframe, Estimate, Measurement, ObserverKeyframe, ServiceEvent, Truth,
};
use std::borrow::Cow;
use std::str::FromStr;

/// How the messages of a recording are encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MessageEncoding {
    /// The JSON record (shortest round-trip text for every f64), JSON Schema per channel.
    Json,
    /// The record as CDR (XCDR1 little-endian, raw f64), a ros2msg schema per channel:
    /// 0.12× the encoding time and 0.31× the bytes before compression, so the writer
    /// takes 0.53× the CPU and writes 0.86× the bytes of JSON (docs/results.md,
    /// "Recording cost").
    #[default]
    Cdr,
}

/// The MCAP message encoding of JSON records.
pub const JSON_ENCODING: &str = "json";
/// The MCAP schema encoding of JSON records.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";
/// The MCAP message encoding of CDR records.
pub const CDR_ENCODING: &str = "cdr";
/// The MCAP schema encoding of CDR records.
pub const ROS2MSG_SCHEMA_ENCODING: &str = "ros2msg";

/// What can go wrong turning a record's bytes into a record.
#[derive(Debug, thiserror::Error)]
pub enum EncodingError {
    /// Not the JSON of the record type.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Not the CDR of the record type.
    #[error("CDR: {0}")]
    Cdr(#[from] CdrError),
    /// A message encoding this crate does not write.
    #[error("message encoding {0:?} is neither \"json\" nor \"cdr\"")]
    UnknownEncoding(String),
    /// A CDR message whose schema is none of the recorder's.
    #[error("schema {0:?} is none of the recorder's, so its CDR cannot be read")]
    UnknownSchema(String),
}

impl MessageEncoding {
    /// The MCAP message encoding: "json" or "cdr".
    pub fn message_encoding(self) -> &'static str {
        match self {
            MessageEncoding::Json => JSON_ENCODING,
            MessageEncoding::Cdr => CDR_ENCODING,
        }
    }

    /// The MCAP schema encoding: "jsonschema" or "ros2msg".
    pub fn schema_encoding(self) -> &'static str {
        match self {
            MessageEncoding::Json => JSON_SCHEMA_ENCODING,
            MessageEncoding::Cdr => ROS2MSG_SCHEMA_ENCODING,
        }
    }

    /// The encoding of an MCAP message encoding.
    pub fn of_message_encoding(name: &str) -> Result<Self, EncodingError> {
        match name {
            JSON_ENCODING => Ok(MessageEncoding::Json),
            CDR_ENCODING => Ok(MessageEncoding::Cdr),
            other => Err(EncodingError::UnknownEncoding(other.to_string())),
        }
    }

    /// The MCAP schema name of the record schema `schema` ("skyloop.Measurement"): as is
    /// for JSON, "skyloop/msg/Measurement" for CDR.
    pub fn schema_name(self, schema: &str) -> String {
        match self {
            MessageEncoding::Json => schema.to_string(),
            MessageEncoding::Cdr => ros2_schema_name(schema),
        }
    }

    /// Writes `record` into `out` (cleared first).
    pub fn encode<R: Serialize>(self, record: &R, out: &mut Vec<u8>) -> Result<(), EncodingError> {
        match self {
            MessageEncoding::Json => {
                out.clear();
                serde_json::to_writer(&mut *out, record)?;
            }
            MessageEncoding::Cdr => to_cdr(record, out)?,
        }
        Ok(())
    }

    /// Reads a record written by [`MessageEncoding::encode`].
    pub fn decode<R: DeserializeOwned>(self, data: &[u8]) -> Result<R, EncodingError> {
        Ok(match self {
            MessageEncoding::Json => serde_json::from_slice(data)?,
            MessageEncoding::Cdr => from_cdr(data)?,
        })
    }
}

impl FromStr for MessageEncoding {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "json" => Ok(MessageEncoding::Json),
            "cdr" => Ok(MessageEncoding::Cdr),
            other => Err(format!("unknown encoding {other:?} (cdr or json)")),
        }
    }
}

impl std::fmt::Display for MessageEncoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.message_encoding())
    }
}

/// What to make of a record once its type is known.
pub(crate) trait WithRecord {
    type Out;
    fn with<R: Serialize>(self, record: &R) -> Result<Self::Out, EncodingError>;
}

struct AsValue;

impl WithRecord for AsValue {
    type Out = serde_json::Value;
    fn with<R: Serialize>(self, record: &R) -> Result<serde_json::Value, EncodingError> {
        Ok(serde_json::to_value(record)?)
    }
}

struct AsText;

impl WithRecord for AsText {
    type Out = Vec<u8>;
    fn with<R: Serialize>(self, record: &R) -> Result<Vec<u8>, EncodingError> {
        Ok(serde_json::to_vec(record)?)
    }
}

/// Whether `name`, as a channel gives it, names the record schema `schema`: the schema
/// itself ("skyloop.Measurement", JSON) or its ros2msg name ("skyloop/msg/Measurement").
fn names_schema(name: &str, schema: &str) -> bool {
    let short = schema.rsplit('.').next().unwrap_or(schema);
    name == schema
        || name
            .strip_prefix(ROS_PACKAGE)
            .and_then(|rest| rest.strip_prefix("/msg/"))
            .is_some_and(|rest| rest == short)
}

/// The record `data` of schema `schema_name` in `encoding` read as its record type (which
/// checks it: a field the type does not have, a wrong type, a bare `NaN` is an error),
/// given to `w`.
pub(crate) fn with_record<W: WithRecord>(
    encoding: MessageEncoding,
    schema_name: &str,
    data: &[u8],
    w: W,
) -> Result<W::Out, EncodingError> {
    fn read<R: DeserializeOwned + Serialize, W: WithRecord>(
        encoding: MessageEncoding,
        data: &[u8],
        w: W,
    ) -> Result<W::Out, EncodingError> {
        w.with(&encoding.decode::<R>(data)?)
    }
    let is = |schema: &str| names_schema(schema_name, schema);
    if is(Measurement::SCHEMA) {
        read::<<Measurement as Recordable>::Record, W>(encoding, data, w)
    } else if is(Truth::SCHEMA) {
        read::<<Truth as Recordable>::Record, W>(encoding, data, w)
    } else if is(Estimate::SCHEMA) {
        read::<<Estimate as Recordable>::Record, W>(encoding, data, w)
    } else if is(Command::SCHEMA) {
        read::<<Command as Recordable>::Record, W>(encoding, data, w)
    } else if is(ServiceEvent::SCHEMA) {
        read::<<ServiceEvent as Recordable>::Record, W>(encoding, data, w)
    } else if is(GAP_SCHEMA) {
        read::<Gap, W>(encoding, data, w)
    } else if is(ObserverKeyframe::SCHEMA) {
        read::<<ObserverKeyframe as Recordable>::Record, W>(encoding, data, w)
    } else if is(ControllerKeyframe::SCHEMA) {
        read::<<ControllerKeyframe as Recordable>::Record, W>(encoding, data, w)
    } else {
        Err(EncodingError::UnknownSchema(schema_name.to_string()))
    }
}

/// The CDR record `data` of schema `schema_name` read as its record type, given to `w`.
fn with_cdr_record<W: WithRecord>(
    schema_name: &str,
    data: &[u8],
    w: W,
) -> Result<W::Out, EncodingError> {
    with_record(MessageEncoding::Cdr, schema_name, data, w)
}

/// The JSON value of a record of schema `schema_name` (as the channel names it) in
/// `message_encoding`: the JSON as parsed, or a CDR record decoded as its record type and
/// given as the JSON the JSON encoding would have written.
pub fn record_json(
    message_encoding: &str,
    schema_name: &str,
    data: &[u8],
) -> Result<serde_json::Value, EncodingError> {
    match MessageEncoding::of_message_encoding(message_encoding)? {
        MessageEncoding::Json => Ok(serde_json::from_slice(data)?),
        MessageEncoding::Cdr => with_cdr_record(schema_name, data, AsValue),
    }
}

/// The JSON text of a record (see [`record_json`]), its fields in declaration order as
/// the JSON encoding writes them (a `serde_json::Value` sorts them): the JSON bytes as
/// they are, or a CDR record written as JSON.
pub fn record_json_text<'d>(
    message_encoding: &str,
    schema_name: &str,
    data: &'d [u8],
) -> Result<Cow<'d, [u8]>, EncodingError> {
    match MessageEncoding::of_message_encoding(message_encoding)? {
        MessageEncoding::Json => Ok(Cow::Borrowed(data)),
        MessageEncoding::Cdr => with_cdr_record(schema_name, data, AsText).map(Cow::Owned),
    }
}
