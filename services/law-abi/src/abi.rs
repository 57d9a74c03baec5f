//! The C ABI between the controller (host) and a control-law plugin (a `cdylib`): the
//! version number, the `#[repr(C)]` types that cross the boundary, the status codes, the
//! exported symbol names and the function-pointer types the host resolves them to.
//!
//! Both sides compile this one module, so the layouts cannot drift apart; a change of any
//! type or signature here is a new [`ABI_VERSION`]. The size assertions at the bottom pin
//! the layouts to what version 1 promises.
// `AbiStr::to_str` reads borrowed memory through a raw pointer; that is what a string
// crossing a C ABI is. It is the only unsafe item here.
#![allow(unsafe_code)]

use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_DOF};
use std::ffi::c_void;
use std::fmt;

/// The ABI version this crate speaks. A plugin whose `skyloop_law_abi_version` returns
/// anything else is refused before any other symbol is touched.
pub const ABI_VERSION: u32 = 1;

/// Degrees of freedom of the state in [`LawInput`] (fixed by ABI version 1).
pub const ABI_STATE_DOF: usize = 17;
/// Dampers in [`LawOutput`] (fixed by ABI version 1).
pub const ABI_DAMPERS: usize = 4;
/// Capacity of a [`MessageBuffer`], bytes.
pub const MESSAGE_CAPACITY: usize = 256;
/// Longest law name or law version a plugin may report, bytes.
pub const MAX_METADATA_LEN: usize = 64;

const _: () = assert!(
    ABI_STATE_DOF == NUM_DOF,
    "the state no longer fits ABI version 1"
);
const _: () = assert!(
    ABI_DAMPERS == NUM_DAMPERS,
    "the dampers no longer fit ABI version 1"
);

/// What a law is given at each tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawInput {
    /// Tick number of the estimate.
    pub tick: u64,
    /// Time of the estimate since the start of the run, s.
    pub time_s: f64,
    /// [`VehicleState::position`]: heave m, pitch rad, roll rad, 14 wheel heaves m.
    pub position: [f64; ABI_STATE_DOF],
    /// [`VehicleState::velocity`]: the rates of `position`, m/s and rad/s.
    pub velocity: [f64; ABI_STATE_DOF],
}

impl LawInput {
    /// The input for the estimate `state` at `tick`, `time_s` seconds into the run.
    pub fn new(tick: u64, time_s: f64, state: &VehicleState) -> Self {
        Self {
            tick,
            time_s,
            position: state.position,
            velocity: state.velocity,
        }
    }

    /// The state this input carries.
    pub fn state(&self) -> VehicleState {
        VehicleState {
            position: self.position,
            velocity: self.velocity,
        }
    }
}

/// What a law returns at each tick.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawOutput {
    /// Coil currents right-1, right-7, left-1, left-7, A.
    pub current_a: [f64; ABI_DAMPERS],
}

/// A borrowed UTF-8 string: a pointer and a length, no terminator. The memory belongs to
/// the side that made it and is only valid for as long as that side says (the call, or
/// the life of the loaded library for the static name and version).
#[repr(C)]
#[derive(Clone, Copy)]
pub struct AbiStr {
    /// First byte; may be null when `len` is 0.
    pub ptr: *const u8,
    /// Length, bytes.
    pub len: usize,
}

impl AbiStr {
    /// A view of a static string (a plugin's name and version).
    pub const fn from_static(s: &'static str) -> Self {
        Self {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }

    /// A view of `s`, valid while `s` is; the caller keeps `s` alive across the call.
    pub fn borrowed(s: &str) -> Self {
        Self {
            ptr: s.as_ptr(),
            len: s.len(),
        }
    }

    /// The string, checked to be UTF-8.
    ///
    /// # Safety
    /// `ptr` must be valid for reads of `len` bytes for the lifetime `'a` (or `len` be 0),
    /// and the memory must not be written during `'a`.
    pub unsafe fn to_str<'a>(self) -> Result<&'a str, std::str::Utf8Error> {
        if self.len == 0 || self.ptr.is_null() {
            return Ok("");
        }
        // SAFETY: the caller guarantees `ptr..ptr+len` is readable and unchanged for 'a.
        let bytes = unsafe { std::slice::from_raw_parts(self.ptr, self.len) };
        std::str::from_utf8(bytes)
    }
}

impl fmt::Debug for AbiStr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("AbiStr")
            .field("ptr", &self.ptr)
            .field("len", &self.len)
            .finish()
    }
}

/// A fixed buffer the plugin writes an error message into: UTF-8, `len` bytes, cut at a
/// character boundary when the text is longer than [`MESSAGE_CAPACITY`]. Writing never
/// allocates, so a law's step may report an error on the real-time path.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct MessageBuffer {
    /// Bytes used.
    pub len: u32,
    /// The text; bytes past `len` are meaningless.
    pub bytes: [u8; MESSAGE_CAPACITY],
}

impl Default for MessageBuffer {
    fn default() -> Self {
        Self::new()
    }
}

impl MessageBuffer {
    /// An empty buffer.
    pub const fn new() -> Self {
        Self {
            len: 0,
            bytes: [0; MESSAGE_CAPACITY],
        }
    }

    /// Empties the buffer.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends as much of `s` as fits, cut at a character boundary.
    pub fn push_str(&mut self, s: &str) {
        let used = self.used();
        let fitted = prefix_at_char_boundary(s, MESSAGE_CAPACITY - used);
        self.bytes[used..used + fitted.len()].copy_from_slice(fitted.as_bytes());
        // `used + fitted.len()` ≤ MESSAGE_CAPACITY = 256, so it fits in u32.
        self.len = (used + fitted.len()) as u32;
    }

    /// The text. A length beyond the capacity is clamped and invalid UTF-8 (a plugin that
    /// did not use this type's writers) is cut at the first invalid byte.
    pub fn as_str(&self) -> &str {
        valid_utf8_prefix(&self.bytes[..self.used()])
    }

    fn used(&self) -> usize {
        (self.len as usize).min(MESSAGE_CAPACITY)
    }
}

impl fmt::Write for MessageBuffer {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.push_str(s);
        Ok(())
    }
}

impl fmt::Debug for MessageBuffer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("MessageBuffer")
            .field(&self.as_str())
            .finish()
    }
}

/// The longest prefix of `s` of at most `max_bytes` bytes that ends at a char boundary.
pub(crate) fn prefix_at_char_boundary(s: &str, max_bytes: usize) -> &str {
    if s.len() <= max_bytes {
        return s;
    }
    let mut end = max_bytes;
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// The longest prefix of `bytes` that is valid UTF-8.
pub(crate) fn valid_utf8_prefix(bytes: &[u8]) -> &str {
    match std::str::from_utf8(bytes) {
        Ok(s) => s,
        // `valid_up_to` is a boundary of valid UTF-8 by definition, so this cannot fail.
        Err(e) => std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or(""),
    }
}

/// `skyloop_law_step`: the law produced currents.
pub const STEP_OK: i32 = 0;
/// `skyloop_law_step`: the law returned an error; the message is in the buffer.
pub const STEP_ERROR: i32 = 1;
/// `skyloop_law_step`: the law panicked (caught in the plugin); the message is in the buffer.
pub const STEP_PANIC: i32 = 2;

/// Symbol of [`AbiVersionFn`].
pub const SYMBOL_ABI_VERSION: &[u8] = b"skyloop_law_abi_version\0";
/// Symbol of [`NameFn`] (the law's name).
pub const SYMBOL_NAME: &[u8] = b"skyloop_law_name\0";
/// Symbol of [`NameFn`] (the law's own semantic version).
pub const SYMBOL_VERSION: &[u8] = b"skyloop_law_version\0";
/// Symbol of [`CreateFn`].
pub const SYMBOL_CREATE: &[u8] = b"skyloop_law_create\0";
/// Symbol of [`StepFn`].
pub const SYMBOL_STEP: &[u8] = b"skyloop_law_step\0";
/// Symbol of [`DestroyFn`].
pub const SYMBOL_DESTROY: &[u8] = b"skyloop_law_destroy\0";
/// Symbol of [`AllocationsFn`].
pub const SYMBOL_ALLOCATIONS: &[u8] = b"skyloop_law_allocations\0";

/// Symbol of [`StateSizeFn`] (optional: the law's state can be saved and restored).
pub const SYMBOL_STATE_SIZE: &[u8] = b"skyloop_law_state_size\0";
/// Symbol of [`SaveStateFn`] (optional; exported together with [`SYMBOL_STATE_SIZE`]).
pub const SYMBOL_SAVE_STATE: &[u8] = b"skyloop_law_save_state\0";
/// Symbol of [`RestoreStateFn`] (optional; exported together with [`SYMBOL_STATE_SIZE`]).
pub const SYMBOL_RESTORE_STATE: &[u8] = b"skyloop_law_restore_state\0";

/// `skyloop_law_save_state` / `skyloop_law_restore_state`: done.
pub const STATE_OK: i32 = 0;
/// The law refused (the state does not fit, the bytes are not its state); the message is
/// in the buffer.
pub const STATE_ERROR: i32 = 1;
/// The law panicked (caught in the plugin); the message is in the buffer.
pub const STATE_PANIC: i32 = 2;

/// `skyloop_law_abi_version() -> u32`: the ABI version the plugin was built against.
pub type AbiVersionFn = unsafe extern "C" fn() -> u32;
/// `skyloop_law_name() -> AbiStr` and `skyloop_law_version() -> AbiStr`: static strings,
/// valid for the life of the loaded library.
pub type NameFn = unsafe extern "C" fn() -> AbiStr;
/// `skyloop_law_create(vehicle_ron, params_ron, params_origin, error) -> instance`: the
/// three strings are borrowed for the call; null on error or panic, with the message in
/// `*error`.
pub type CreateFn = unsafe extern "C" fn(
    vehicle_ron: AbiStr,
    params_ron: AbiStr,
    params_origin: AbiStr,
    error: *mut MessageBuffer,
) -> *mut c_void;
/// `skyloop_law_step(instance, input, output, error) -> STEP_*`: one tick; `*output` is
/// written on [`STEP_OK`], `*error` otherwise.
pub type StepFn = unsafe extern "C" fn(
    instance: *mut c_void,
    input: *const LawInput,
    output: *mut LawOutput,
    error: *mut MessageBuffer,
) -> i32;
/// `skyloop_law_destroy(instance)`: frees an instance made by `skyloop_law_create`.
pub type DestroyFn = unsafe extern "C" fn(instance: *mut c_void);
/// `skyloop_law_allocations() -> u64`: heap allocations made in the plugin so far.
pub type AllocationsFn = unsafe extern "C" fn() -> u64;

/// `skyloop_law_state_size(instance) -> size_t` (optional): the bytes a save of the
/// instance's state needs now; **0 says the law is stateless** (its output depends on the
/// tick's input alone), so nothing needs saving. A plugin that does not export it does not
/// support save/restore, which is not the same as stateless: its state is unknown. A
/// plugin that exports it exports [`SaveStateFn`] and [`RestoreStateFn`] too (the host
/// refuses it otherwise). Called on the real-time thread at keyframe ticks, after the
/// tick's command was sent: the rules of the step apply (no allocation, lock or I/O).
pub type StateSizeFn = unsafe extern "C" fn(instance: *mut c_void) -> usize;
/// `skyloop_law_save_state(instance, buf, capacity, len, error) -> STATE_*` (optional):
/// writes the instance's state into `buf[..capacity]` and its length into `*len`, or
/// returns [`STATE_ERROR`] with a message (e.g. it does not fit). Everything the law needs
/// to continue bit for bit from the next tick, in a format of its own (a plain copy of
/// its fields is fine: the bytes are restored into the same build, pinned by SHA-256).
/// The real-time thread's rules apply, as for [`StateSizeFn`].
pub type SaveStateFn = unsafe extern "C" fn(
    instance: *mut c_void,
    buf: *mut u8,
    capacity: usize,
    len: *mut usize,
    error: *mut MessageBuffer,
) -> i32;
/// `skyloop_law_restore_state(instance, buf, len, error) -> STATE_*` (optional): sets the
/// state of a freshly created instance (same vehicle, same parameters) from bytes its
/// save wrote; [`STATE_ERROR`] with the reason when the bytes are not acceptable. Called
/// off the real-time thread: it may allocate.
pub type RestoreStateFn = unsafe extern "C" fn(
    instance: *mut c_void,
    buf: *const u8,
    len: usize,
    error: *mut MessageBuffer,
) -> i32;

const _: () = assert!(std::mem::size_of::<LawInput>() == 8 + 8 + 2 * 8 * ABI_STATE_DOF);
const _: () = assert!(std::mem::size_of::<LawOutput>() == 8 * ABI_DAMPERS);
const _: () = assert!(std::mem::size_of::<MessageBuffer>() == 4 + MESSAGE_CAPACITY);
const _: () = assert!(std::mem::size_of::<AbiStr>() == 2 * std::mem::size_of::<usize>());

#[cfg(test)]
mod tests {
    use super::*;
    use std::fmt::Write;

    #[test]
    fn a_message_is_cut_at_a_character_boundary() {
        let mut m = MessageBuffer::new();
        m.push_str(&"a".repeat(MESSAGE_CAPACITY - 1));
        m.push_str("é"); // two bytes, only one left
        assert_eq!(m.len as usize, MESSAGE_CAPACITY - 1);
        assert_eq!(m.as_str(), "a".repeat(MESSAGE_CAPACITY - 1));
        m.push_str("b");
        assert_eq!(m.len as usize, MESSAGE_CAPACITY);
        m.push_str("c");
        assert_eq!(m.len as usize, MESSAGE_CAPACITY);
        assert!(m.as_str().ends_with("ab"));
    }

    #[test]
    fn formatting_into_a_message_appends() {
        let mut m = MessageBuffer::new();
        write!(m, "panicked: {}", 42).unwrap();
        assert_eq!(m.as_str(), "panicked: 42");
        m.clear();
        assert_eq!(m.as_str(), "");
    }

    #[test]
    fn a_foreign_message_is_clamped_and_validated() {
        let mut m = MessageBuffer::new();
        m.bytes[..4].copy_from_slice(b"ok\xffx");
        m.len = 4;
        assert_eq!(m.as_str(), "ok");
        m.len = 10_000;
        assert_eq!(m.as_str(), "ok");
    }

    #[test]
    fn the_input_carries_the_state_both_ways() {
        let mut s = VehicleState::AT_REST;
        s.position[5] = 0.012;
        s.velocity[1] = -0.3;
        let input = LawInput::new(7, 0.007, &s);
        assert_eq!(input.tick, 7);
        assert_eq!(input.time_s, 0.007);
        assert_eq!(input.state(), s);
    }

    #[test]
    fn an_abi_str_reads_back() {
        let s = String::from("skyhook-nonlinear");
        let v = AbiStr::borrowed(&s);
        // SAFETY: `s` outlives the read.
        assert_eq!(unsafe { v.to_str() }.unwrap(), "skyhook-nonlinear");
        let empty = AbiStr {
            ptr: std::ptr::null(),
            len: 0,
        };
        // SAFETY: a zero length is never dereferenced.
        assert_eq!(unsafe { empty.to_str() }.unwrap(), "");
    }
}
