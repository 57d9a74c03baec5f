//! The record types of the schemas this crate writes, found by a channel's schema name,
//! for consumers that take any topic (the CSV export): a JSON record of a known schema is
//! checked against its type (an extra field, a wrong type, a number out of range or a
//! bare `NaN` is a malformed record, which costs that record only), and a message in
//! another encoding is decoded as its type and given back as its JSON record.

use crate::encoding::record_json_text;
use crate::reader::RecordedMessage;
use crate::records::{Gap, Recordable, GAP_SCHEMA};
use crate::writer::MESSAGE_ENCODING;
use skyloop_shared_types::messages::{
    Command, ControllerKeyframe, Estimate, Measurement, ObserverKeyframe, ServiceEvent, Truth,
};
use std::borrow::Cow;

/// The JSON text of `m`'s record, checked against the record type of `schema_name` when
/// it is one of this crate's; or why it is malformed.
pub(crate) fn checked_json<'m>(
    schema_name: &str,
    m: &'m RecordedMessage,
) -> Result<Cow<'m, [u8]>, String> {
    fn check<M: Recordable>(m: &RecordedMessage) -> Result<Cow<'_, [u8]>, String> {
        serde_json::from_slice::<M::Record>(&m.data).map_err(|e| e.to_string())?;
        Ok(Cow::Borrowed(&m.data))
    }
    if &*m.message_encoding != MESSAGE_ENCODING {
        // A binary record is decoded as its schema's record type (which checks it) and
        // given as the JSON the JSON encoding writes.
        return record_json_text(&m.message_encoding, &m.schema_name, &m.data)
            .map(|text| Cow::Owned(text.into_owned()))
            .map_err(|e| e.to_string());
    }
    match schema_name {
        Measurement::SCHEMA => check::<Measurement>(m),
        Truth::SCHEMA => check::<Truth>(m),
        Estimate::SCHEMA => check::<Estimate>(m),
        Command::SCHEMA => check::<Command>(m),
        ServiceEvent::SCHEMA => check::<ServiceEvent>(m),
        ObserverKeyframe::SCHEMA => check::<ObserverKeyframe>(m),
        ControllerKeyframe::SCHEMA => check::<ControllerKeyframe>(m),
        GAP_SCHEMA => {
            serde_json::from_slice::<Gap>(&m.data).map_err(|e| e.to_string())?;
            Ok(Cow::Borrowed(&m.data))
        }
        _ => Ok(Cow::Borrowed(&m.data)),
    }
}
