//! How a plugin's step fails, as seen by the host: [`StepFault`] with a [`FaultMessage`]
//! copied out of the plugin's [`MessageBuffer`] into a fixed array, so that reporting a
//! fault on the real-time path allocates nothing.

use crate::abi::{prefix_at_char_boundary, valid_utf8_prefix, MessageBuffer, MESSAGE_CAPACITY};
use std::fmt;

/// A fault message: up to [`MESSAGE_CAPACITY`] bytes of UTF-8, stored inline.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct FaultMessage {
    // Invariant: `bytes[..len]` is UTF-8 and `bytes[len..]` is zero, so that the derived
    // equality is equality of the text.
    len: u16,
    bytes: [u8; MESSAGE_CAPACITY],
}

impl Default for FaultMessage {
    fn default() -> Self {
        Self::new()
    }
}

impl FaultMessage {
    /// An empty message.
    pub const fn new() -> Self {
        Self {
            len: 0,
            bytes: [0; MESSAGE_CAPACITY],
        }
    }

    /// `text`, cut at a character boundary if longer than the capacity.
    pub fn from_text(text: &str) -> Self {
        let mut m = Self::new();
        m.push_str(text);
        m
    }

    /// The (validated) text of a plugin's message buffer.
    pub fn from_buffer(buffer: &MessageBuffer) -> Self {
        Self::from_text(buffer.as_str())
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        valid_utf8_prefix(&self.bytes[..self.len as usize])
    }

    fn push_str(&mut self, s: &str) {
        let used = self.len as usize;
        let fitted = prefix_at_char_boundary(s, MESSAGE_CAPACITY - used);
        self.bytes[used..used + fitted.len()].copy_from_slice(fitted.as_bytes());
        // At most MESSAGE_CAPACITY = 256 bytes, so it fits in u16.
        self.len = (used + fitted.len()) as u16;
    }
}

impl fmt::Write for FaultMessage {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.push_str(s);
        Ok(())
    }
}

impl fmt::Debug for FaultMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

impl fmt::Display for FaultMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a plugin's step produced no currents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepFault {
    /// The law returned an error (or the plugin broke the ABI's status codes).
    Error(FaultMessage),
    /// The law panicked; the plugin caught it at the boundary.
    Panic(FaultMessage),
}

impl StepFault {
    /// The message of either kind.
    pub fn message(&self) -> &FaultMessage {
        match self {
            StepFault::Error(m) | StepFault::Panic(m) => m,
        }
    }
}

impl fmt::Display for StepFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepFault::Error(m) => write!(f, "law error: {m}"),
            StepFault::Panic(m) => write!(f, "law panic: {m}"),
        }
    }
}

impl std::error::Error for StepFault {}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fmt::Write;

    #[test]
    fn equal_texts_are_equal_messages() {
        let mut a = FaultMessage::new();
        let what = "injected error";
        write!(a, "faulty: {what}").unwrap();
        assert_eq!(a, FaultMessage::from_text("faulty: injected error"));
        assert_ne!(a, FaultMessage::from_text("faulty: injected"));
        assert_eq!(format!("{a:?}"), "\"faulty: injected error\"");
    }

    #[test]
    fn a_long_text_is_cut_at_a_character_boundary() {
        let text = "ü".repeat(200); // 400 bytes
        let m = FaultMessage::from_text(&text);
        assert_eq!(m.as_str(), "ü".repeat(128));
    }

    #[test]
    fn the_fault_displays_its_kind() {
        let m = FaultMessage::from_text("panicked: boom");
        assert_eq!(StepFault::Panic(m).to_string(), "law panic: panicked: boom");
        assert_eq!(StepFault::Error(m).message().as_str(), "panicked: boom");
    }
}
