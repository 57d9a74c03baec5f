//! The FMU's log messages: a preallocated, bounded, lossy ring per instance, written by
//! the FMU's logger callback — which may run inside DoStep, on the real-time thread — and
//! emptied off the loop by [`FmuLaw::drain_messages`](crate::FmuLaw::drain_messages).
//!
//! Writing a message copies at most [`MESSAGE_TEXT_BYTES`] of text and
//! [`CATEGORY_BYTES`] of category into a fixed slot: no allocation, no lock, no system
//! call. One writer at a time holds a flag (a second, concurrent writer — an FMU's own
//! thread — drops its message rather than wait); a full ring drops the message; both
//! count as lost. The reader holds its own flag. Head and tail are atomics (Release on
//! publish, Acquire on read), so a slot is read only after it was written, and rewritten
//! only after it was read.
//!
//! The ring sits in an `Environment`, the `componentEnvironment` (FMI 2.0) /
//! `instanceEnvironment` (FMI 3.0) pointer the FMU hands back to its logger. Its first
//! field is the function the FMI 2.0 C shim (`ffi/fmi2_logger.c`) calls with the text it
//! formatted.
// The slots are shared between the logger (any thread, one at a time) and the reader
// through `UnsafeCell`, guarded by the atomics; the C callbacks take raw pointers.
#![allow(unsafe_code)]

use crate::description::FmiVersion;
use crate::FmiStatus;
use skyloop_law_abi::FaultMessage;
use std::cell::UnsafeCell;
use std::ffi::{c_char, c_int, c_void};
use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Text kept of one message, bytes (the rest is cut at a character boundary).
pub const MESSAGE_TEXT_BYTES: usize = 256;
/// Category kept of one message, bytes.
pub const CATEGORY_BYTES: usize = 32;
/// Messages the ring holds before it drops new ones.
pub const RING_SLOTS: usize = 64;

/// One message the FMU logged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FmuMessage {
    /// The status it was logged with.
    pub status: FmiStatus,
    /// Its category (`logStatusError`, `logAll`, … as the FMU names them).
    pub category: String,
    /// Its text (FMI 2.0: formatted by skyloop's logger from the FMU's format string).
    pub text: String,
}

#[derive(Clone, Copy)]
struct SlotData {
    status: c_int,
    category_len: u8,
    category: [u8; CATEGORY_BYTES],
    text_len: u16,
    text: [u8; MESSAGE_TEXT_BYTES],
}

const EMPTY_SLOT: SlotData = SlotData {
    status: 0,
    category_len: 0,
    category: [0; CATEGORY_BYTES],
    text_len: 0,
    text: [0; MESSAGE_TEXT_BYTES],
};

struct Slot(UnsafeCell<SlotData>);

/// The bounded, lossy ring of the module doc.
pub(crate) struct MessageRing {
    slots: Box<[Slot]>,
    /// Messages published so far (the next slot to write is `head % RING_SLOTS`).
    head: AtomicU64,
    /// Messages read so far.
    tail: AtomicU64,
    writing: AtomicBool,
    reading: AtomicBool,
    lost: AtomicU64,
    version: FmiVersion,
}

// SAFETY: a slot is written only by the thread that holds `writing`, and only when it is
// not between `tail` and `head` (not yet read); it is read only by the thread that holds
// `reading`, for indices in `[tail, head)`, after an Acquire load of `head` that pairs
// with the writer's Release store; `peek_since` reads a published slot while holding
// `writing`, so no write can race it. Everything else is atomics.
unsafe impl Sync for MessageRing {}
// SAFETY: the ring owns its slots; nothing in it is tied to a thread.
unsafe impl Send for MessageRing {}

impl MessageRing {
    pub(crate) fn new(version: FmiVersion) -> Self {
        Self {
            slots: (0..RING_SLOTS)
                .map(|_| Slot(UnsafeCell::new(EMPTY_SLOT)))
                .collect(),
            head: AtomicU64::new(0),
            tail: AtomicU64::new(0),
            writing: AtomicBool::new(false),
            reading: AtomicBool::new(false),
            lost: AtomicU64::new(0),
            version,
        }
    }

    /// Stores one message, or counts it lost. Allocates nothing, never blocks.
    pub(crate) fn push(&self, status: c_int, category: &[u8], text: &[u8]) {
        if self.writing.swap(true, Ordering::Acquire) {
            self.lost.fetch_add(1, Ordering::Relaxed);
            return;
        }
        let head = self.head.load(Ordering::Relaxed);
        let tail = self.tail.load(Ordering::Acquire);
        if head - tail >= RING_SLOTS as u64 {
            self.lost.fetch_add(1, Ordering::Relaxed);
        } else {
            let slot = &self.slots[(head % RING_SLOTS as u64) as usize];
            // SAFETY: we hold `writing`, and the slot is not in `[tail, head)`: no one
            // else reads or writes it (see the `Sync` impl).
            let data = unsafe { &mut *slot.0.get() };
            data.status = status;
            let c = utf8_prefix(category, CATEGORY_BYTES);
            data.category[..c.len()].copy_from_slice(c);
            data.category_len = c.len() as u8;
            let t = utf8_prefix(text, MESSAGE_TEXT_BYTES);
            data.text[..t.len()].copy_from_slice(t);
            data.text_len = t.len() as u16;
            self.head.store(head + 1, Ordering::Release);
        }
        self.writing.store(false, Ordering::Release);
    }

    /// Messages published so far (a mark for [`Self::peek_since`]).
    pub(crate) fn published(&self) -> u64 {
        self.head.load(Ordering::Acquire)
    }

    /// Messages dropped so far (ring full, or a concurrent writer).
    pub(crate) fn lost(&self) -> u64 {
        self.lost.load(Ordering::Relaxed)
    }

    /// Appends `: <text>` of the last message published after the mark `since` to `out`,
    /// if there is one. Allocates nothing (the loop's fault message).
    pub(crate) fn peek_since(&self, since: u64, out: &mut FaultMessage) {
        if self.writing.swap(true, Ordering::Acquire) {
            return;
        }
        let head = self.head.load(Ordering::Acquire);
        if head > since {
            let slot = &self.slots[((head - 1) % RING_SLOTS as u64) as usize];
            // SAFETY: we hold `writing`, so no writer touches any slot; the slot was
            // published (it is below `head`); readers only read.
            let data = unsafe { &*slot.0.get() };
            let text = std::str::from_utf8(&data.text[..usize::from(data.text_len)]).unwrap_or("");
            let _ = write!(out, ": {text}");
        }
        self.writing.store(false, Ordering::Release);
    }

    /// Hands every stored message to `f`, oldest first, and empties the ring; returns how
    /// many. Off the loop (it allocates the messages' strings).
    pub(crate) fn drain(&self, f: &mut dyn FnMut(&FmuMessage)) -> usize {
        if self.reading.swap(true, Ordering::Acquire) {
            return 0;
        }
        let tail = self.tail.load(Ordering::Relaxed);
        let head = self.head.load(Ordering::Acquire);
        for i in tail..head {
            let slot = &self.slots[(i % RING_SLOTS as u64) as usize];
            // SAFETY: we hold `reading` and `i` is in `[tail, head)`: published, and not
            // rewritten until `tail` moves past it below.
            let data = unsafe { *slot.0.get() };
            let message = FmuMessage {
                status: match self.version {
                    FmiVersion::Fmi2 => FmiStatus::from_fmi2(data.status),
                    FmiVersion::Fmi3 => FmiStatus::from_fmi3(data.status),
                },
                category: String::from_utf8_lossy(&data.category[..usize::from(data.category_len)])
                    .into_owned(),
                text: String::from_utf8_lossy(&data.text[..usize::from(data.text_len)])
                    .into_owned(),
            };
            f(&message);
        }
        self.tail.store(head, Ordering::Release);
        self.reading.store(false, Ordering::Release);
        (head - tail) as usize
    }

    /// Every stored message as `: text; text` (empty if none), draining the ring: for
    /// the errors of instantiation and set-up.
    pub(crate) fn drain_to_suffix(&self) -> String {
        let mut texts: Vec<String> = Vec::new();
        self.drain(&mut |m| texts.push(m.text.clone()));
        if texts.is_empty() {
            String::new()
        } else {
            format!(": {}", texts.join("; "))
        }
    }
}

/// The longest prefix of `bytes` of at most `max` bytes that does not cut a UTF-8
/// character (invalid UTF-8 is kept as bytes and shown lossily when drained).
fn utf8_prefix(bytes: &[u8], max: usize) -> &[u8] {
    if bytes.len() <= max {
        return bytes;
    }
    let mut end = max;
    // Back off over continuation bytes (10xxxxxx), at most 3.
    while end > 0 && max - end < 3 && bytes[end] & 0xC0 == 0x80 {
        end -= 1;
    }
    &bytes[..end]
}

/// The FMI 2.0 shim's callback: `env` is an [`Environment`], `text` the formatted
/// message of `text_len` bytes.
pub(crate) type SinkFn = unsafe extern "C" fn(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    text: *const c_char,
    text_len: usize,
);

/// What the FMU gets as its environment pointer.
#[repr(C)]
pub(crate) struct Environment {
    /// First field, read by `fmi2_logger.c` (`struct skyloop_environment`).
    sink: SinkFn,
    /// The instance's messages.
    pub ring: MessageRing,
}

impl Environment {
    pub(crate) fn new(version: FmiVersion) -> Box<Self> {
        Box::new(Self {
            sink: sink_formatted,
            ring: MessageRing::new(version),
        })
    }

    /// The pointer the FMU is given.
    pub(crate) fn as_ptr(&self) -> *mut c_void {
        self as *const Self as *mut c_void
    }
}

/// At most `max` bytes of the NUL-terminated string at `p` (fewer if it ends sooner);
/// empty for a null pointer. Bounded: it never scans past `max` bytes.
///
/// # Safety
/// `p` is null or points at a NUL-terminated string or at least `max` readable bytes.
unsafe fn bounded_c_str<'a>(p: *const c_char, max: usize) -> &'a [u8] {
    if p.is_null() {
        return &[];
    }
    let mut n = 0;
    // SAFETY: the caller guarantees the bytes up to the NUL or to `max` are readable.
    while n < max && unsafe { *p.add(n) } != 0 {
        n += 1;
    }
    // SAFETY: the `n` bytes just read are readable and not written during the call.
    unsafe { std::slice::from_raw_parts(p.cast::<u8>(), n) }
}

/// The shim's sink: stores an already formatted message.
///
/// # Safety
/// `env` is null or an [`Environment`] that outlives the instance; `category` a C string
/// (or null); `text` `text_len` readable bytes (or null).
unsafe extern "C" fn sink_formatted(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    text: *const c_char,
    text_len: usize,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: skyloop passed this pointer as the environment and keeps it alive for as
    // long as the instance exists (`FmuLaw` frees the instance first, or leaks both).
    let env = unsafe { &*(env as *const Environment) };
    // SAFETY: as the function's contract.
    let category = unsafe { bounded_c_str(category, CATEGORY_BYTES) };
    let text = if text.is_null() {
        &[][..]
    } else {
        // SAFETY: the shim passes its own buffer and the length it wrote into it.
        unsafe {
            std::slice::from_raw_parts(text.cast::<u8>(), text_len.min(MESSAGE_TEXT_BYTES * 2))
        }
    };
    env.ring.push(status, category, text);
}

/// FMI 3.0's `fmi3LogMessageCallback` (not variadic: the FMU formats).
///
/// # Safety
/// `env` is null or an [`Environment`] that outlives the instance; `category` and
/// `message` C strings (or null).
pub(crate) unsafe extern "C" fn fmi3_log_message(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: as `sink_formatted`.
    let env = unsafe { &*(env as *const Environment) };
    // SAFETY: the FMU passes C strings; at most the bytes we keep are read.
    let (category, text) = unsafe {
        (
            bounded_c_str(category, CATEGORY_BYTES),
            bounded_c_str(message, MESSAGE_TEXT_BYTES + 4),
        )
    };
    env.ring.push(status, category, text);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drained(ring: &MessageRing) -> Vec<FmuMessage> {
        let mut out = Vec::new();
        ring.drain(&mut |m| out.push(m.clone()));
        out
    }

    #[test]
    fn messages_come_out_in_order_and_the_ring_empties() {
        let ring = MessageRing::new(FmiVersion::Fmi2);
        ring.push(3, b"logStatusError", b"first");
        ring.push(1, b"logAll", b"second");
        let m = drained(&ring);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].status, FmiStatus::Error);
        assert_eq!(m[0].category, "logStatusError");
        assert_eq!(m[1].text, "second");
        assert!(drained(&ring).is_empty());
    }

    #[test]
    fn a_full_ring_drops_and_counts() {
        let ring = MessageRing::new(FmiVersion::Fmi3);
        for i in 0..RING_SLOTS + 5 {
            ring.push(0, b"c", format!("m{i}").as_bytes());
        }
        assert_eq!(ring.lost(), 5);
        let m = drained(&ring);
        assert_eq!(m.len(), RING_SLOTS);
        assert_eq!(m[RING_SLOTS - 1].text, format!("m{}", RING_SLOTS - 1));
        ring.push(0, b"c", b"again");
        assert_eq!(drained(&ring)[0].text, "again");
    }

    #[test]
    fn long_texts_are_cut_at_a_character_boundary() {
        let ring = MessageRing::new(FmiVersion::Fmi2);
        let text = "é".repeat(200);
        ring.push(0, "ü".repeat(40).as_bytes(), text.as_bytes());
        let m = &drained(&ring)[0];
        assert_eq!(m.text, "é".repeat(MESSAGE_TEXT_BYTES / 2));
        assert_eq!(m.category, "ü".repeat(CATEGORY_BYTES / 2));
    }

    #[test]
    fn the_last_message_since_a_mark_goes_into_a_fault() {
        let ring = MessageRing::new(FmiVersion::Fmi2);
        ring.push(0, b"c", b"old");
        let mark = ring.published();
        let mut f = FaultMessage::from_text("fmi2DoStep returned Error");
        ring.peek_since(mark, &mut f);
        assert_eq!(f.as_str(), "fmi2DoStep returned Error");
        ring.push(3, b"c", b"injected");
        ring.peek_since(mark, &mut f);
        assert_eq!(f.as_str(), "fmi2DoStep returned Error: injected");
    }

    #[test]
    fn the_c_callbacks_store_into_the_environment() {
        let env = Environment::new(FmiVersion::Fmi3);
        // SAFETY: a live environment and C string literals.
        unsafe { fmi3_log_message(env.as_ptr(), 1, c"logAll".as_ptr(), c"hello".as_ptr()) };
        // SAFETY: as above; null pointers are allowed.
        unsafe { fmi3_log_message(std::ptr::null_mut(), 1, std::ptr::null(), std::ptr::null()) };
        let m = drained(&env.ring);
        assert_eq!(m.len(), 1);
        assert_eq!(
            (m[0].status, m[0].text.as_str()),
            (FmiStatus::Warning, "hello")
        );
    }
}
