//! What [`export_law!`](crate::export_law) expands to, written once and generic over the
//! [`Law`]: the panic-catching bodies of the exported functions, the plugin's quiet panic
//! hook and its counting global allocator. Not an API: public only so that the macro can
//! name it from the plugin crate.
//!
//! **Panics.** A `cdylib` links its own copy of std, with its own panic hook. std's
//! default hook writes `thread '…' panicked at …` to stderr and, under `RUST_BACKTRACE=1`
//! or `full`, captures and symbolises a backtrace first (reading the plugin's debug
//! information: 10⁵ allocations and hundreds of milliseconds on the first panic,
//! milliseconds on each later one) — on the controller's real-time thread. So the first
//! `skyloop_law_create` of a plugin (on the law manager's thread, before any instance of
//! it can be stepped) replaces that hook with [`quiet_panic_hook`], which neither
//! captures a backtrace nor writes anything nor reads the environment: it copies the
//! panic's location (`file:line:column`) into a fixed thread-local buffer, and the
//! boundary that catches the panic reads it back into the fault message,
//! `panicked at src/lib.rs:120:27: <payload>`. What a panic still costs the stepping
//! thread is std's own: the payload is boxed (one allocation for a literal message, two or
//! three for a formatted one) and so is the unwinder's exception object (one more), the
//! unwinder walks the frames between the panic and `catch_unwind` (a few µs; glibc ≥ 2.35
//! finds their unwind tables without the loader's lock), and the first panic of a plugin
//! on a thread makes glibc allocate that thread's block of the plugin's thread-local
//! storage (std's panic count lives there too). No other thread-local storage is touched
//! by a step that does not panic.
// The exported functions receive raw pointers from the host and hand an instance to it as
// a raw pointer; the counting allocator implements `GlobalAlloc`. Every unsafe block says
// which part of the ABI contract makes it sound.
#![allow(unsafe_code)]

use crate::abi::{
    AbiStr, LawInput, LawOutput, MessageBuffer, STATE_ERROR, STATE_OK, STATE_PANIC, STEP_ERROR,
    STEP_OK, STEP_PANIC,
};
use crate::export::{parse_params, Law, LawState};
use skyloop_model::{LawParams, VehicleModel};
use skyloop_shared_types::config::{from_ron_str, VehicleConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::any::Any;
use std::cell::Cell;
use std::ffi::c_void;
use std::fmt::Write;
use std::panic::{catch_unwind, AssertUnwindSafe, PanicHookInfo};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Once;

/// The origin used in messages when the host passes an empty `params_origin`.
const DEFAULT_PARAMS_ORIGIN: &str = "parameters";

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

/// The plugin's global allocator: [`System`], counting every allocation.
pub struct CountingSystemAllocator;

// SAFETY: every call is forwarded unchanged to the system allocator; the wrapper only
// increments an atomic counter, which neither allocates nor can fail.
unsafe impl GlobalAlloc for CountingSystemAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations counted so far by [`CountingSystemAllocator`] in this binary (0 in a binary
/// that does not install it, such as the host).
pub fn allocations() -> u64 {
    ALLOCATIONS.load(Ordering::Relaxed)
}

thread_local! {
    /// Where the last panic on this thread happened (`file:line:column`), from
    /// [`quiet_panic_hook`] to [`write_panic`]; empty when unknown. Touched only while
    /// panicking.
    static PANIC_LOCATION: Cell<MessageBuffer> = const { Cell::new(MessageBuffer::new()) };
}

/// Installs [`quiet_panic_hook`] as this binary's panic hook, once. Called by
/// `skyloop_law_create` before anything else (so on the law manager's thread, before any
/// instance of the plugin exists), never by a step.
pub fn install_quiet_panic_hook() {
    static INSTALLED: Once = Once::new();
    INSTALLED.call_once(|| std::panic::set_hook(Box::new(quiet_panic_hook)));
}

/// The plugin's panic hook: records where the panic happened, without allocating, and
/// does nothing else — no backtrace, no output, no environment lookup. The boundary
/// that catches the panic reports it (see the module's documentation).
pub fn quiet_panic_hook(info: &PanicHookInfo<'_>) {
    if let Some(location) = info.location() {
        record_panic_location(location.file(), location.line(), location.column());
    }
}

/// Keeps `file:line:column` for the next [`write_panic`] on this thread.
fn record_panic_location(file: &str, line: u32, column: u32) {
    let mut text = MessageBuffer::new();
    // Formatting into the fixed buffer cannot fail and does not allocate.
    let _ = write!(text, "{file}:{line}:{column}");
    // During thread teardown the slot may be gone; the location is then simply unknown.
    let _ = PANIC_LOCATION.try_with(|slot| slot.set(text));
}

/// Takes the location [`record_panic_location`] kept (empty if none).
fn take_panic_location() -> MessageBuffer {
    PANIC_LOCATION.try_with(Cell::take).unwrap_or_default()
}

/// Body of `skyloop_law_create`.
///
/// # Safety
/// Each [`AbiStr`] is readable for the duration of the call; `error` is null or points to
/// a [`MessageBuffer`] writable for the duration of the call.
pub unsafe fn create<L: Law>(
    vehicle_ron: AbiStr,
    params_ron: AbiStr,
    params_origin: AbiStr,
    error: *mut MessageBuffer,
) -> *mut c_void {
    // SAFETY: `error` is null or valid and exclusively ours for the call (contract above).
    let error = unsafe { error.as_mut() };
    let built = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the three strings are readable for the call (contract above), and the
        // borrows end inside it.
        let (vehicle, params, origin) = unsafe {
            (
                vehicle_ron.to_str(),
                params_ron.to_str(),
                params_origin.to_str(),
            )
        };
        let vehicle =
            vehicle.map_err(|e| format!("the vehicle configuration is not UTF-8: {e}"))?;
        let params = params.map_err(|e| format!("the parameters are not UTF-8: {e}"))?;
        let origin = origin.map_err(|e| format!("the parameter origin is not UTF-8: {e}"))?;
        build::<L>(vehicle, params, origin)
    }));
    match built {
        Ok(Ok(law)) => Box::into_raw(Box::new(law)).cast(),
        Ok(Err(message)) => {
            if let Some(e) = error {
                e.clear();
                e.push_str(&message);
            }
            std::ptr::null_mut()
        }
        Err(payload) => {
            write_panic(error, payload);
            std::ptr::null_mut()
        }
    }
}

/// Parses the vehicle and the parameters and builds the law; the error is the message.
fn build<L: Law>(vehicle_ron: &str, params_ron: &str, params_origin: &str) -> Result<L, String> {
    let origin = if params_origin.is_empty() {
        DEFAULT_PARAMS_ORIGIN
    } else {
        params_origin
    };
    let config: VehicleConfig = from_ron_str(vehicle_ron, "vehicle configuration (from the host)")
        .map_err(|e| e.to_string())?;
    let model = VehicleModel::new(&config).map_err(|e| format!("vehicle model: {e}"))?;
    let vehicle = LawParams::from_model(&model);
    let params = parse_params::<L::Params>(params_ron, origin)?;
    L::new(&vehicle, params).map_err(|e| format!("{origin}: {e}"))
}

/// Body of `skyloop_law_step`. Allocates nothing unless the law panics.
///
/// # Safety
/// `instance` is null or came from [`create::<L>`] and was not destroyed, and no other
/// call uses it meanwhile; `input` is null or readable; `output` and `error` are null or
/// writable, for the duration of the call.
pub unsafe fn step<L: Law>(
    instance: *mut c_void,
    input: *const LawInput,
    output: *mut LawOutput,
    error: *mut MessageBuffer,
) -> i32 {
    // SAFETY: `error` is null or valid and exclusively ours for the call (contract above).
    let error = unsafe { error.as_mut() };
    if instance.is_null() || input.is_null() || output.is_null() {
        if let Some(e) = error {
            e.clear();
            e.push_str("skyloop_law_step: null instance, input or output");
        }
        return STEP_ERROR;
    }
    // SAFETY: non-null, made by `create::<L>` (so it points to a live `L`) and used by
    // nobody else during this call (contract above).
    let law = unsafe { &mut *instance.cast::<L>() };
    // SAFETY: non-null and readable for the call (contract above).
    let input = unsafe { &*input };
    match catch_unwind(AssertUnwindSafe(|| law.step(input))) {
        Ok(Ok(current_a)) => {
            // SAFETY: non-null and writable for the call (contract above).
            unsafe { output.write(LawOutput { current_a }) };
            STEP_OK
        }
        Ok(Err(message)) => {
            if let Some(e) = error {
                e.clear();
                e.push_str(message);
            }
            STEP_ERROR
        }
        Err(payload) => {
            write_panic(error, payload);
            STEP_PANIC
        }
    }
}

/// Body of `skyloop_law_destroy`: drops the instance; a panic in its `Drop` is swallowed.
///
/// # Safety
/// `instance` is null or came from [`create::<L>`], was not destroyed before, and is not
/// used by any other call, now or later.
pub unsafe fn destroy<L: Law>(instance: *mut c_void) {
    if instance.is_null() {
        return;
    }
    // SAFETY: made by `Box::into_raw` in `create::<L>` and given back exactly once.
    let law = unsafe { Box::from_raw(instance.cast::<L>()) };
    if let Err(payload) = catch_unwind(AssertUnwindSafe(move || drop(law))) {
        take_panic_location();
        drop_payload(payload);
    }
}

/// Replaces the message in `error` (if any) with `text`.
fn set_message(error: Option<&mut MessageBuffer>, text: &str) {
    if let Some(e) = error {
        e.clear();
        e.push_str(text);
    }
}

/// Body of `skyloop_law_state_size` (stateful laws). 0 for a null instance, or when
/// [`LawState::state_size`] panics (the save that follows then reports it).
///
/// # Safety
/// As [`step`]: `instance` is null or a live instance of `L` used by no other call.
pub unsafe fn state_size<L: LawState>(instance: *mut c_void) -> usize {
    if instance.is_null() {
        return 0;
    }
    // SAFETY: non-null, made by `create::<L>`, used by nobody else (contract above).
    let law = unsafe { &*instance.cast::<L>() };
    match catch_unwind(AssertUnwindSafe(|| law.state_size())) {
        Ok(size) => size,
        Err(payload) => {
            take_panic_location();
            drop_payload(payload);
            0
        }
    }
}

/// Body of `skyloop_law_save_state` (stateful laws). Allocates nothing unless the law
/// panics.
///
/// # Safety
/// As [`step`]; `buf` is writable for `capacity` bytes and `len` is null or writable, for
/// the duration of the call.
pub unsafe fn save_state<L: LawState>(
    instance: *mut c_void,
    buf: *mut u8,
    capacity: usize,
    len: *mut usize,
    error: *mut MessageBuffer,
) -> i32 {
    // SAFETY: `error` is null or valid and exclusively ours for the call (contract above).
    let error = unsafe { error.as_mut() };
    if instance.is_null() || len.is_null() || (buf.is_null() && capacity > 0) {
        set_message(
            error,
            "skyloop_law_save_state: null instance, buffer or length",
        );
        return STATE_ERROR;
    }
    // SAFETY: non-null, made by `create::<L>`, used by nobody else (contract above).
    let law = unsafe { &*instance.cast::<L>() };
    let out: &mut [u8] = if capacity == 0 {
        &mut []
    } else {
        // SAFETY: non-null and writable for `capacity` bytes for the call (contract above).
        unsafe { std::slice::from_raw_parts_mut(buf, capacity) }
    };
    match catch_unwind(AssertUnwindSafe(|| law.save_state(out))) {
        Ok(Ok(written)) if written <= capacity => {
            // SAFETY: non-null and writable for the call (contract above).
            unsafe { len.write(written) };
            STATE_OK
        }
        Ok(Ok(_)) => {
            set_message(
                error,
                "the law reported more state bytes than the buffer holds",
            );
            STATE_ERROR
        }
        Ok(Err(message)) => {
            set_message(error, message);
            STATE_ERROR
        }
        Err(payload) => {
            write_panic(error, payload);
            STATE_PANIC
        }
    }
}

/// Body of `skyloop_law_restore_state` (stateful laws).
///
/// # Safety
/// As [`step`]; `buf` is readable for `len` bytes (or `len` is 0) for the duration of the
/// call.
pub unsafe fn restore_state<L: LawState>(
    instance: *mut c_void,
    buf: *const u8,
    len: usize,
    error: *mut MessageBuffer,
) -> i32 {
    // SAFETY: `error` is null or valid and exclusively ours for the call (contract above).
    let error = unsafe { error.as_mut() };
    if instance.is_null() || (buf.is_null() && len > 0) {
        set_message(error, "skyloop_law_restore_state: null instance or buffer");
        return STATE_ERROR;
    }
    // SAFETY: non-null, made by `create::<L>`, used by nobody else (contract above).
    let law = unsafe { &mut *instance.cast::<L>() };
    let bytes: &[u8] = if len == 0 {
        &[]
    } else {
        // SAFETY: non-null and readable for `len` bytes for the call (contract above).
        unsafe { std::slice::from_raw_parts(buf, len) }
    };
    match catch_unwind(AssertUnwindSafe(|| law.restore_state(bytes))) {
        Ok(Ok(())) => STATE_OK,
        Ok(Err(message)) => {
            set_message(error, &message);
            STATE_ERROR
        }
        Err(payload) => {
            write_panic(error, payload);
            STATE_PANIC
        }
    }
}

/// Body of a stateless law's `skyloop_law_save_state`: zero bytes.
///
/// # Safety
/// `len` and `error` are null or writable for the duration of the call.
pub unsafe fn save_stateless(len: *mut usize, error: *mut MessageBuffer) -> i32 {
    if len.is_null() {
        // SAFETY: `error` is null or valid for the call (contract above).
        set_message(
            unsafe { error.as_mut() },
            "skyloop_law_save_state: null length",
        );
        return STATE_ERROR;
    }
    // SAFETY: non-null and writable for the call (contract above).
    unsafe { len.write(0) };
    STATE_OK
}

/// Body of a stateless law's `skyloop_law_restore_state`: only an empty state is its own.
///
/// # Safety
/// `error` is null or writable for the duration of the call.
pub unsafe fn restore_stateless(len: usize, error: *mut MessageBuffer) -> i32 {
    if len == 0 {
        return STATE_OK;
    }
    let mut text = MessageBuffer::new();
    // Formatting into the fixed buffer cannot fail and does not allocate.
    let _ = write!(
        text,
        "the law is stateless; it was given {len} bytes of state"
    );
    // SAFETY: `error` is null or valid for the call (contract above).
    set_message(unsafe { error.as_mut() }, text.as_str());
    STATE_ERROR
}

/// Writes `panicked at <file:line:column>: <payload>` (`panicked: <payload>` when the
/// location is unknown) without allocating.
fn write_panic(error: Option<&mut MessageBuffer>, payload: Box<dyn Any + Send>) {
    let location = take_panic_location();
    if let Some(e) = error {
        let text = payload
            .downcast_ref::<&'static str>()
            .copied()
            .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
            .unwrap_or("(a panic payload that is not a string)");
        e.clear();
        if location.as_str().is_empty() {
            e.push_str("panicked: ");
        } else {
            e.push_str("panicked at ");
            e.push_str(location.as_str());
            e.push_str(": ");
        }
        e.push_str(text);
    }
    drop_payload(payload);
}

/// Drops a panic payload, whose own `Drop` could panic again, without unwinding further.
fn drop_payload(payload: Box<dyn Any + Send>) {
    if let Err(again) = catch_unwind(AssertUnwindSafe(move || drop(payload))) {
        std::mem::forget(again);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::embedded;
    use skyloop_shared_types::state::VehicleState;
    use std::sync::atomic::AtomicBool;

    static DROPPED: AtomicBool = AtomicBool::new(false);

    /// A law that panics where its parameters say.
    struct Fragile {
        panic_in_step: bool,
        panic_in_drop: bool,
    }

    #[derive(Default, serde::Deserialize)]
    #[serde(deny_unknown_fields, default)]
    struct FragileParams {
        in_new: bool,
        in_step: bool,
        in_drop: bool,
    }

    impl Law for Fragile {
        const NAME: &'static str = "fragile";
        const VERSION: &'static str = "0.0.1";
        type Params = FragileParams;
        fn new(_: &LawParams, p: FragileParams) -> Result<Self, String> {
            if p.in_new {
                panic!("boom in new");
            }
            Ok(Self {
                panic_in_step: p.in_step,
                panic_in_drop: p.in_drop,
            })
        }
        fn step(&mut self, input: &LawInput) -> Result<[f64; 4], &'static str> {
            if self.panic_in_step {
                panic!("boom in step at tick {}", input.tick);
            }
            Ok([input.time_s; 4])
        }
    }

    impl Drop for Fragile {
        fn drop(&mut self) {
            if self.panic_in_drop {
                // Only the test of a panicking drop makes such instances.
                DROPPED.store(true, Ordering::SeqCst);
                panic!("boom in drop");
            }
        }
    }

    fn create_fragile(params: &str, error: &mut MessageBuffer) -> *mut c_void {
        let vehicle = ron::to_string(&embedded::vehicle()).unwrap();
        // SAFETY: the strings and the buffer live across the call.
        unsafe {
            create::<Fragile>(
                AbiStr::borrowed(&vehicle),
                AbiStr::borrowed(params),
                AbiStr::borrowed("fragile.ron"),
                error,
            )
        }
    }

    #[test]
    fn a_panic_in_create_is_a_null_instance_with_the_message() {
        let mut error = MessageBuffer::new();
        assert!(create_fragile("(in_new: true)", &mut error).is_null());
        assert_eq!(error.as_str(), "panicked: boom in new");
        assert!(create_fragile("(in_nw: true)", &mut error).is_null());
        assert!(error.as_str().starts_with("fragile.ron:1:"), "{error:?}");
    }

    #[test]
    fn a_panic_in_step_is_step_panic_with_the_formatted_message() {
        let mut error = MessageBuffer::new();
        let instance = create_fragile("(in_step: true)", &mut error);
        assert!(!instance.is_null(), "{error:?}");
        let input = LawInput::new(42, 0.042, &VehicleState::AT_REST);
        let mut output = LawOutput {
            current_a: [0.0; 4],
        };
        // SAFETY: a live instance of `Fragile` and live input, output and buffer.
        let status = unsafe { step::<Fragile>(instance, &input, &mut output, &mut error) };
        assert_eq!(status, STEP_PANIC);
        assert_eq!(error.as_str(), "panicked: boom in step at tick 42");
        // SAFETY: made by `create::<Fragile>`, destroyed once.
        unsafe { destroy::<Fragile>(instance) };
    }

    #[test]
    fn a_recorded_location_leads_the_panic_message() {
        // This test binary keeps std's hook (only a plugin's create installs the quiet
        // one), so the location is recorded by hand, as the quiet hook would.
        let mut error = MessageBuffer::new();
        let instance = create_fragile("(in_step: true)", &mut error);
        let input = LawInput::new(7, 0.007, &VehicleState::AT_REST);
        let mut output = LawOutput {
            current_a: [0.0; 4],
        };
        record_panic_location("src/lib.rs", 120, 27);
        // SAFETY: a live instance of `Fragile` and live input, output and buffer.
        let status = unsafe { step::<Fragile>(instance, &input, &mut output, &mut error) };
        assert_eq!(status, STEP_PANIC);
        assert_eq!(
            error.as_str(),
            "panicked at src/lib.rs:120:27: boom in step at tick 7"
        );
        assert_eq!(take_panic_location().as_str(), "", "taken by the message");
        // SAFETY: made by `create::<Fragile>`, destroyed once.
        unsafe { destroy::<Fragile>(instance) };
    }

    #[test]
    fn a_null_pointer_is_a_step_error_not_a_crash() {
        let mut error = MessageBuffer::new();
        let mut output = LawOutput {
            current_a: [0.0; 4],
        };
        // SAFETY: null pointers are what the function checks for.
        let status = unsafe {
            step::<Fragile>(
                std::ptr::null_mut(),
                std::ptr::null(),
                &mut output,
                &mut error,
            )
        };
        assert_eq!(status, STEP_ERROR);
        assert!(error.as_str().contains("null"), "{error:?}");
    }

    #[test]
    fn a_normal_step_writes_the_output() {
        let mut error = MessageBuffer::new();
        let instance = create_fragile("", &mut error);
        let input = LawInput::new(1, 0.25, &VehicleState::AT_REST);
        let mut output = LawOutput {
            current_a: [0.0; 4],
        };
        // SAFETY: a live instance of `Fragile` and live input, output and buffer.
        let status = unsafe { step::<Fragile>(instance, &input, &mut output, &mut error) };
        assert_eq!(status, STEP_OK);
        assert_eq!(output.current_a, [0.25; 4]);
        // SAFETY: made by `create::<Fragile>`, destroyed once.
        unsafe { destroy::<Fragile>(instance) };
    }

    #[test]
    fn a_panic_in_drop_is_swallowed_by_destroy() {
        let mut error = MessageBuffer::new();
        let instance = create_fragile("(in_drop: true)", &mut error);
        assert!(!instance.is_null(), "{error:?}");
        assert!(!DROPPED.load(Ordering::SeqCst));
        // SAFETY: made by `create::<Fragile>`, destroyed once.
        unsafe { destroy::<Fragile>(instance) };
        assert!(DROPPED.load(Ordering::SeqCst));
    }
}
