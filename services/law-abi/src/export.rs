//! The plugin author's side: the [`Law`] trait a Rust control law implements and the
//! [`export_law!`](crate::export_law) macro that turns it into a plugin exporting the C ABI
//! of [`crate::abi`], so that the author writes no `unsafe`.
//!
//! ```
//! use skyloop_law_abi::{abi::LawInput, export::Law, export_law};
//!
//! struct Constant(f64);
//! impl Law for Constant {
//!     const NAME: &'static str = "constant";
//!     const VERSION: &'static str = env!("CARGO_PKG_VERSION");
//!     type Params = ();
//!     fn new(vehicle: &skyloop_model::LawParams, _: ()) -> Result<Self, String> {
//!         Ok(Self(vehicle.passive_current_a))
//!     }
//!     fn step(&mut self, _: &LawInput) -> Result<[f64; 4], &'static str> {
//!         Ok([self.0; 4])
//!     }
//! }
//! export_law!(Constant);
//! # fn main() {}
//! ```
//!
//! **State.** A law whose output depends on the tick's input alone says so with one word,
//! `export_law!(Constant, stateless)`: the plugin exports the optional state symbols with
//! a state size of 0, and a keyframe records "stateless". A law with memory (a filter, a
//! counter) implements [`LawState`] and exports itself with `export_law!(MyLaw,
//! stateful)`, so that a recording can be replayed from any keyframe. `export_law!(MyLaw)`
//! alone exports no state symbols: the host then knows nothing of the law's state and a
//! replay cannot start in the middle of its run.
//!
//! The macro expands to thin `#[no_mangle] extern "C"` functions that forward to the
//! generic, panic-catching implementations in [`crate::__private`], and installs a counting
//! global allocator in the plugin (a `cdylib` has its own allocator, which the host's
//! counting allocator cannot see), whose count `skyloop_law_allocations` exports. The
//! plugin's first `skyloop_law_create` installs a quiet panic hook in the plugin's own
//! std: a panic in the law builds no backtrace and prints nothing, and its message names
//! its location, `panicked at src/lib.rs:120:27: <payload>`.

use crate::abi::LawInput;

/// A control law that can be exported as a plugin.
pub trait Law: Send + Sized + 'static {
    /// Stable name, e.g. `skyhook-nonlinear` (at most 64 bytes).
    const NAME: &'static str;
    /// The law's own semantic version, usually `env!("CARGO_PKG_VERSION")` (at most 64 bytes).
    const VERSION: &'static str;
    /// The law's parameters, parsed from the parameter file (RON); an empty file gives
    /// `Default::default()`. Use `#[serde(deny_unknown_fields)]`.
    type Params: serde::de::DeserializeOwned + Default;

    /// Builds the law for a vehicle; `Err` says what is wrong, naming the field.
    fn new(vehicle: &skyloop_model::LawParams, params: Self::Params) -> Result<Self, String>;

    /// The four damper currents, A, for this tick. Runs on the real-time path: it must not
    /// allocate, lock or do I/O, which is why the error text is static.
    fn step(&mut self, input: &LawInput) -> Result<[f64; 4], &'static str>;
}

/// The state of a [`Law`] with memory, saved at keyframe ticks and restored into a fresh
/// instance (same vehicle, same parameters) when a replay starts there.
pub trait LawState: Law {
    /// Bytes [`LawState::save_state`] needs now (more than 0: a stateless law uses
    /// `export_law!(L, stateless)` instead).
    fn state_size(&self) -> usize;

    /// Writes the state into `out` (at least [`LawState::state_size`] bytes) and returns
    /// the bytes written: everything needed to continue bit for bit from the next tick.
    /// Runs on the real-time thread (after the tick's command was sent): no allocation,
    /// lock or I/O, hence the static error text.
    fn save_state(&self, out: &mut [u8]) -> Result<usize, &'static str>;

    /// Sets the state from bytes [`LawState::save_state`] wrote; `Err` says why they are
    /// refused. Runs off the real-time thread.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), String>;
}

/// Exports a [`Law`] as a skyloop control-law plugin. Invoke it once, at the root of a
/// `cdylib` crate: `export_law!(MyLaw, stateless);` for a law without memory,
/// `export_law!(MyLaw, stateful);` for one that implements [`LawState`], or
/// `export_law!(MyLaw);` (its state cannot be saved: no keyframe restores it). It defines
/// the `skyloop_law_*` symbols and the crate's `#[global_allocator]`.
#[macro_export]
macro_rules! export_law {
    ($law:ty, stateless) => {
        $crate::export_law!($law);

        /// The law is stateless: nothing to save.
        #[allow(unsafe_code)] // `no_mangle`: the symbol is the ABI.
        #[no_mangle]
        pub extern "C" fn skyloop_law_state_size(_instance: *mut ::std::ffi::c_void) -> usize {
            0
        }

        /// Saves nothing (a stateless law).
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::SaveStateFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_save_state(
            _instance: *mut ::std::ffi::c_void,
            _buf: *mut u8,
            _capacity: usize,
            len: *mut usize,
            error: *mut $crate::abi::MessageBuffer,
        ) -> i32 {
            // SAFETY: the host's guarantees for this call are those of `save_stateless`.
            unsafe { $crate::__private::save_stateless(len, error) }
        }

        /// Accepts only an empty state (a stateless law).
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::RestoreStateFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_restore_state(
            _instance: *mut ::std::ffi::c_void,
            _buf: *const u8,
            len: usize,
            error: *mut $crate::abi::MessageBuffer,
        ) -> i32 {
            // SAFETY: the host's guarantees for this call are those of `restore_stateless`.
            unsafe { $crate::__private::restore_stateless(len, error) }
        }
    };
    ($law:ty, stateful) => {
        $crate::export_law!($law);

        /// Bytes a save of the instance's state needs now.
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::StateSizeFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_state_size(
            instance: *mut ::std::ffi::c_void,
        ) -> usize {
            // SAFETY: the host's guarantees for this call are exactly those of `state_size`.
            unsafe { $crate::__private::state_size::<$law>(instance) }
        }

        /// Saves the instance's state.
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::SaveStateFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_save_state(
            instance: *mut ::std::ffi::c_void,
            buf: *mut u8,
            capacity: usize,
            len: *mut usize,
            error: *mut $crate::abi::MessageBuffer,
        ) -> i32 {
            // SAFETY: the host's guarantees for this call are exactly those of `save_state`.
            unsafe { $crate::__private::save_state::<$law>(instance, buf, capacity, len, error) }
        }

        /// Restores the instance's state.
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::RestoreStateFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_restore_state(
            instance: *mut ::std::ffi::c_void,
            buf: *const u8,
            len: usize,
            error: *mut $crate::abi::MessageBuffer,
        ) -> i32 {
            // SAFETY: the host's guarantees for this call are exactly those of `restore_state`.
            unsafe { $crate::__private::restore_state::<$law>(instance, buf, len, error) }
        }
    };
    ($law:ty) => {
        /// The plugin's global allocator: the system allocator, counting allocations for
        /// `skyloop_law_allocations`.
        #[global_allocator]
        static SKYLOOP_LAW_ALLOCATOR: $crate::__private::CountingSystemAllocator =
            $crate::__private::CountingSystemAllocator;

        /// The ABI version this plugin was built against.
        #[allow(unsafe_code)] // `no_mangle`: the symbol is the ABI.
        #[no_mangle]
        pub extern "C" fn skyloop_law_abi_version() -> u32 {
            $crate::abi::ABI_VERSION
        }

        /// The law's name (static).
        #[allow(unsafe_code)] // `no_mangle`: the symbol is the ABI.
        #[no_mangle]
        pub extern "C" fn skyloop_law_name() -> $crate::abi::AbiStr {
            $crate::abi::AbiStr::from_static(<$law as $crate::export::Law>::NAME)
        }

        /// The law's own version (static).
        #[allow(unsafe_code)] // `no_mangle`: the symbol is the ABI.
        #[no_mangle]
        pub extern "C" fn skyloop_law_version() -> $crate::abi::AbiStr {
            $crate::abi::AbiStr::from_static(<$law as $crate::export::Law>::VERSION)
        }

        /// Creates an instance; null with the reason in `*error` on failure.
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::CreateFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_create(
            vehicle_ron: $crate::abi::AbiStr,
            params_ron: $crate::abi::AbiStr,
            params_origin: $crate::abi::AbiStr,
            error: *mut $crate::abi::MessageBuffer,
        ) -> *mut ::std::ffi::c_void {
            // The first create of the plugin silences its panics (see `__private`).
            $crate::__private::install_quiet_panic_hook();
            // SAFETY: the host's guarantees for this call are exactly those of `create`.
            unsafe {
                $crate::__private::create::<$law>(vehicle_ron, params_ron, params_origin, error)
            }
        }

        /// Steps an instance; returns `STEP_OK`, `STEP_ERROR` or `STEP_PANIC`.
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::StepFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_step(
            instance: *mut ::std::ffi::c_void,
            input: *const $crate::abi::LawInput,
            output: *mut $crate::abi::LawOutput,
            error: *mut $crate::abi::MessageBuffer,
        ) -> i32 {
            // SAFETY: the host's guarantees for this call are exactly those of `step`.
            unsafe { $crate::__private::step::<$law>(instance, input, output, error) }
        }

        /// Destroys an instance made by `skyloop_law_create`.
        ///
        /// # Safety
        /// The contract of `skyloop_law_abi::abi::DestroyFn`.
        #[allow(unsafe_code)] // `no_mangle` and the forwarded raw-pointer contract.
        #[no_mangle]
        pub unsafe extern "C" fn skyloop_law_destroy(instance: *mut ::std::ffi::c_void) {
            // SAFETY: the host's guarantees for this call are exactly those of `destroy`.
            unsafe { $crate::__private::destroy::<$law>(instance) }
        }

        /// Heap allocations made inside this plugin so far.
        #[allow(unsafe_code)] // `no_mangle`: the symbol is the ABI.
        #[no_mangle]
        pub extern "C" fn skyloop_law_allocations() -> u64 {
            $crate::__private::allocations()
        }
    };
}

/// Parses a law's parameter text: empty or whitespace-only text gives
/// `P::default()`; otherwise RON (with `implicit_some`, so `zeta_heave: 0.5` sets an
/// `Option<f64>`). An error reads `"<origin>:<line>:<column>: <message>"`.
pub fn parse_params<P>(text: &str, origin: &str) -> Result<P, String>
where
    P: serde::de::DeserializeOwned + Default,
{
    if text.trim().is_empty() {
        return Ok(P::default());
    }
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(text)
        .map_err(|e| {
            format!(
                "{origin}:{}:{}: {}",
                e.span.end.line, e.span.end.col, e.code
            )
        })
}

#[cfg(test)]
mod tests {
    use super::parse_params;

    #[derive(Debug, Default, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Gains {
        zeta_heave: Option<f64>,
        zeta_roll: Option<f64>,
    }

    #[test]
    fn empty_text_gives_the_defaults() {
        assert_eq!(
            parse_params::<Gains>(" \n\t", "p.ron"),
            Ok(Gains::default())
        );
    }

    #[test]
    fn a_bare_value_sets_an_option() {
        let g: Gains = parse_params("(zeta_heave: 0.5, zeta_roll: Some(0.25))", "p.ron").unwrap();
        assert_eq!(g.zeta_heave, Some(0.5));
        assert_eq!(g.zeta_roll, Some(0.25));
    }

    #[test]
    fn an_unknown_field_names_origin_line_and_column() {
        let e = parse_params::<Gains>("(\n  zeta_heave: 0.5,\n  zeta_pith: 1.0,\n)", "p.ron")
            .unwrap_err();
        assert!(e.starts_with("p.ron:3:"), "{e}");
        assert!(e.contains("zeta_pith"), "{e}");
    }
}
