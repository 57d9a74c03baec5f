//! Panics inside the FMU become logged errors. A cdylib links its own std with its own
//! panic hook, whose default writes to the importer's stderr (and, under
//! `RUST_BACKTRACE`, symbolises a backtrace first). The first instantiation replaces that
//! hook — in this library only — with one that just keeps the panic's location for the
//! boundary that catches it ([`crate::ffi::guarded`]), which logs
//! `panicked at src/x.rs:1:2: <message>` through the importer's logger.

use std::any::Any;
use std::cell::RefCell;
use std::sync::Once;

thread_local! {
    /// Where the last panic on this thread happened.
    static LOCATION: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Installs the quiet hook, once per process.
pub fn install_quiet_hook() {
    static INSTALLED: Once = Once::new();
    INSTALLED.call_once(|| std::panic::set_hook(Box::new(quiet_hook)));
}

/// Keeps the panic's location for [`describe`]; prints nothing.
fn quiet_hook(info: &std::panic::PanicHookInfo<'_>) {
    let location = info
        .location()
        .map(|l| format!("{}:{}:{}", l.file(), l.line(), l.column()));
    let _ = LOCATION.try_with(|slot| *slot.borrow_mut() = location);
}

/// `panicked at <location>: <message>` of a caught panic's payload.
pub fn describe(payload: &(dyn Any + Send)) -> String {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".to_string());
    let location = LOCATION
        .try_with(|slot| slot.borrow_mut().take())
        .ok()
        .flatten()
        .unwrap_or_else(|| "an unknown location".to_string());
    format!("internal error: panicked at {location}: {message}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_caught_panic_is_described_with_its_location() {
        // The test harness's own hook is put back, so that other tests still report.
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(quiet_hook));
        let payload = std::panic::catch_unwind(|| panic!("boom {}", 7)).unwrap_err();
        std::panic::set_hook(previous);
        let text = describe(&*payload);
        assert!(text.starts_with("internal error: panicked at "), "{text}");
        assert!(
            text.contains("panics.rs:") && text.ends_with(": boom 7"),
            "{text}"
        );
    }
}
