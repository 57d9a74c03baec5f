//! The record types of the schemas this crate writes, found by a channel's schema name,
//! for consumers that take any topic (the CSV export): a JSON record of a known schema is
//! checked against its type (an extra field, a wrong type, a number out of range or a
//! bare `NaN` is a malformed record, which costs that record only), and a message in
//! another encoding is decoded as its type and given back as its JSON record.

use crate::reader::RecordedMessage;
use crate::records::{Gap, Recordable, GAP_SCHEMA};
use crate::writer::MESSAGE_ENCODING;
use skyloop_shared_types::messages::{Command, Estimate, Measurement, ServiceEvent, Truth};
use std::borrow::Cow;

/// The JSON text of `m`'s record, checked against the record type of `schema_name` when
/// it is one of this crate's; or why it is malformed.
pub(crate) fn checked_json<'m>(
    schema_name: &str,
    m: &'m RecordedMessage,
) -> Result<Cow<'m, [u8]>, String> {
    fn check<M: Recordable>(m: &RecordedMessage) -> Result<Cow<'_, [u8]>, String> {
        if &*m.message_encoding == MESSAGE_ENCODING {
            serde_json::from_slice::<M::Record>(&m.data).map_err(|e| e.to_string())?;
            Ok(Cow::Borrowed(&m.data))
        } else {
            let message: M = m.decode().map_err(|e| e.to_string())?;
            serde_json::to_vec(&message.to_record())
                .map(Cow::Owned)
                .map_err(|e| e.to_string())
        }
    }
    match schema_name {
        Measurement::SCHEMA => check::<Measurement>(m),
        Truth::SCHEMA => check::<Truth>(m),
        Estimate::SCHEMA => check::<Estimate>(m),
        Command::SCHEMA => check::<Command>(m),
        ServiceEvent::SCHEMA => check::<ServiceEvent>(m),
        GAP_SCHEMA if &*m.message_encoding == MESSAGE_ENCODING => {
            serde_json::from_slice::<Gap>(&m.data).map_err(|e| e.to_string())?;
            Ok(Cow::Borrowed(&m.data))
        }
        _ if &*m.message_encoding == MESSAGE_ENCODING => Ok(Cow::Borrowed(&m.data)),
        _ => Err(format!(
            "message encoding {:?} of an unknown schema {schema_name:?}, which the export does not read",
            m.message_encoding
        )),
    }
}
