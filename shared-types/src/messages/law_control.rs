//! The control-law service of a controller (issue 6): `skyloop law swap|status` sends a
//! [`LawRequest`] over iceoryx2 request-response and gets one [`LawReply`]. Fixed-size
//! `#[repr(C)]` like every message here; text travels as length-prefixed UTF-8 in
//! [`FixedText`] buffers, and a text that does not fit is refused by the sender, never cut.

use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;

/// Bytes of a law name or path in a request.
pub const LAW_SPEC_BYTES: usize = 512;
/// Bytes of a parameter file carried in a request.
pub const LAW_PARAMS_BYTES: usize = 8192;
/// Bytes of the parameter file's name (for error messages).
pub const LAW_PARAMS_ORIGIN_BYTES: usize = 512;
/// Bytes of a reply's text.
pub const LAW_REPLY_BYTES: usize = 16384;

/// Length-prefixed UTF-8 in a fixed buffer.
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
#[type_name("skyloop::FixedText::v1")]
pub struct FixedText<const N: usize> {
    len: u32,
    bytes: [u8; N],
}

/// A text longer than its buffer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what} is {len} bytes; at most {capacity} fit")]
pub struct TextTooLong {
    /// What the text is.
    pub what: &'static str,
    /// Its length.
    pub len: usize,
    /// The buffer's capacity.
    pub capacity: usize,
}

impl<const N: usize> FixedText<N> {
    /// The empty text.
    pub const EMPTY: Self = Self {
        len: 0,
        bytes: [0; N],
    };

    /// `text` if it fits; `what` names it in the error.
    pub fn new(text: &str, what: &'static str) -> Result<Self, TextTooLong> {
        if text.len() > N {
            return Err(TextTooLong {
                what,
                len: text.len(),
                capacity: N,
            });
        }
        let mut out = Self::EMPTY;
        out.bytes[..text.len()].copy_from_slice(text.as_bytes());
        out.len = text.len() as u32;
        Ok(out)
    }

    /// `text`, cut at a character boundary to fit (for replies, whose end is a detail).
    pub fn truncated(text: &str) -> Self {
        let mut end = text.len().min(N);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        Self::new(&text[..end], "text").unwrap_or(Self::EMPTY)
    }

    /// The text; a corrupt length or invalid UTF-8 (a peer from another build) reads as
    /// an error.
    pub fn as_str(&self) -> Result<&str, &'static str> {
        let len = self.len as usize;
        if len > N {
            return Err("text length beyond its buffer");
        }
        std::str::from_utf8(&self.bytes[..len]).map_err(|_| "text is not UTF-8")
    }
}

impl<const N: usize> std::fmt::Debug for FixedText<N> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

/// What a request asks.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("skyloop::LawRequestKind::v1")]
pub enum LawRequestKind {
    /// The controller's law status (JSON in the reply).
    Status = 1,
    /// Replace the running law.
    Swap = 2,
}

/// `skyloop law` → controller.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("skyloop::LawRequest::v1")]
pub struct LawRequest {
    /// What is asked.
    pub kind: LawRequestKind,
    /// Swap: the plugin name or path.
    pub law: FixedText<LAW_SPEC_BYTES>,
    /// Swap: the parameter file's content (RON), empty for the law's defaults.
    pub params: FixedText<LAW_PARAMS_BYTES>,
    /// Swap: the parameter file's name, so that the controller's errors name it.
    pub params_origin: FixedText<LAW_PARAMS_ORIGIN_BYTES>,
}

/// How a request ended.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("skyloop::LawOutcome::v1")]
pub enum LawOutcome {
    /// The swap took effect at `tick`.
    Accepted = 1,
    /// The swap was refused; the text says why, the running law is unchanged.
    Rejected = 2,
    /// A status reply; the text is JSON.
    Status = 3,
    /// The request itself was unreadable.
    BadRequest = 4,
}

/// Controller → `skyloop law`.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("skyloop::LawReply::v1")]
pub struct LawReply {
    /// How the request ended.
    pub outcome: LawOutcome,
    /// Accepted: the tick of the first command from the new law; Status: the last tick
    /// the controller served.
    pub tick: u64,
    /// Accepted: the new law's description; Rejected/BadRequest: the reason; Status: JSON.
    pub text: FixedText<LAW_REPLY_BYTES>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_and_refuses_what_does_not_fit() {
        let t = FixedText::<8>::new("passive", "law").unwrap();
        assert_eq!(t.as_str(), Ok("passive"));
        let e = FixedText::<4>::new("passive", "law").unwrap_err();
        assert_eq!(e.to_string(), "law is 7 bytes; at most 4 fit");
        assert_eq!(FixedText::<4>::truncated("ααα").as_str(), Ok("αα"));
    }

    #[test]
    fn a_corrupt_length_is_an_error_not_a_panic() {
        let mut t = FixedText::<4>::new("ab", "x").unwrap();
        t.len = 99;
        assert!(t.as_str().is_err());
    }
}
