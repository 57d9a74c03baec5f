//! Telling a step's own allocations from another thread's in the same plugin library.
//!
//! A plugin counts its allocations in one counter per loaded library
//! (`skyloop_law_allocations`), and loading the same file twice yields the same library
//! (glibc matches device and inode), so every instance of a file shares that counter. The
//! controller steps its instances on the loop thread while the law manager creates,
//! shadow-runs and destroys other instances of the same file — and `create` allocates
//! (it parses RON). Comparing the counter before and after a loop step would then charge
//! the manager's allocations to the law.
//!
//! **Decision: an announced-activity counter per library, read around each loop step
//! (seqlock style).** Every call into a library that is not a loop step — create,
//! destroy, a shadow step — is announced: [`Activity::enter`] before, [`Activity::leave`]
//! after (two monotonic counters, `entered` and `left`; `entered != left` while some
//! thread is inside). The loop reads both before its step and `entered` again after it,
//! and judges the allocation count only when nobody was inside at the start and nobody
//! entered meanwhile ([`Activity::quiet_since`], [`Activity::still_quiet`]); otherwise the
//! step's count is unknown and the step is not judged. A law that allocates on every step
//! is still caught at its first step outside the manager's (rare, millisecond-long)
//! calls; a single allocation that falls inside one goes unseen. The loop pays two loads
//! and a fence, and never writes.
//!
//! The alternative — counting per thread in the plugin's allocator — was rejected: the
//! counter would live in the plugin's thread-local storage, which glibc allocates for a
//! `dlopen`ed library on a thread's first touch (a `malloc` on the loop thread at the
//! first step of every new plugin), and it would change what `skyloop_law_allocations`
//! means (ABI version 2 for every plugin).
//!
//! The record is keyed by the library's identity in this process (the address of its
//! `skyloop_law_allocations`), so that every [`PluginLibrary`](super::PluginLibrary) of
//! one loaded file shares it, and lives while any of them does (the file stays loaded
//! that long, so the address is not reused meanwhile).
//!
//! Memory ordering: `enter` is followed by a fence before the plugin runs, and the loop
//! fences between reading the plugin's counter and re-reading `entered`; so if the loop
//! saw any allocation of an announced call, it also sees that call's `enter`. Symmetric
//! for `leave`: a call's allocations happen before its `leave`, so a loop that saw the
//! `leave` counts them in its starting value.

use std::sync::atomic::{fence, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError, Weak};

/// Announced calls into one loaded library.
#[derive(Debug, Default)]
pub(crate) struct Activity {
    entered: AtomicU64,
    left: AtomicU64,
}

/// Every library loaded in this process, by its key (see the module's documentation).
static LIBRARIES: Mutex<Vec<(usize, Weak<Activity>)>> = Mutex::new(Vec::new());

impl Activity {
    /// The record of the loaded library identified by `key`, shared with every other
    /// handle of the same library. Off the real-time thread (it takes a lock).
    pub(crate) fn of_library(key: usize) -> Arc<Activity> {
        let mut libraries = LIBRARIES.lock().unwrap_or_else(PoisonError::into_inner);
        libraries.retain(|(_, record)| record.strong_count() > 0);
        if let Some(record) = libraries
            .iter()
            .find(|(k, _)| *k == key)
            .and_then(|(_, record)| record.upgrade())
        {
            return record;
        }
        let record = Arc::new(Activity::default());
        libraries.push((key, Arc::downgrade(&record)));
        record
    }

    /// A thread other than the loop is about to call into the library.
    pub(crate) fn enter(&self) {
        self.entered.fetch_add(1, Ordering::SeqCst);
        fence(Ordering::SeqCst);
    }

    /// That thread's call has returned.
    pub(crate) fn leave(&self) {
        fence(Ordering::SeqCst);
        self.left.fetch_add(1, Ordering::SeqCst);
    }

    /// Before a loop step: the number of announced calls so far if none is in progress
    /// (read the plugin's allocation counter after this), `None` if one is.
    pub(crate) fn quiet_since(&self) -> Option<u64> {
        let left = self.left.load(Ordering::SeqCst);
        let entered = self.entered.load(Ordering::SeqCst);
        (entered == left).then_some(entered)
    }

    /// After a loop step (and after reading the plugin's allocation counter): true if no
    /// announced call began since [`Activity::quiet_since`] returned `since`.
    pub(crate) fn still_quiet(&self, since: u64) -> bool {
        fence(Ordering::SeqCst);
        self.entered.load(Ordering::SeqCst) == since
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_is_quiet_only_without_announced_calls() {
        let a = Activity::default();
        let since = a.quiet_since().expect("nobody inside");
        assert!(a.still_quiet(since));
        a.enter();
        assert!(!a.still_quiet(since), "a call began during the window");
        assert_eq!(a.quiet_since(), None, "a call is in progress");
        a.leave();
        let again = a.quiet_since().expect("the call returned");
        assert_eq!(again, since + 1);
        assert!(a.still_quiet(again));
    }

    #[test]
    fn handles_of_one_library_share_one_record_while_any_lives() {
        let first = Activity::of_library(0x1000);
        let second = Activity::of_library(0x1000);
        let other = Activity::of_library(0x2000);
        assert!(Arc::ptr_eq(&first, &second));
        assert!(!Arc::ptr_eq(&first, &other));
        first.enter();
        assert_eq!(second.quiet_since(), None);
        first.leave();
        drop((first, second));
        let fresh = Activity::of_library(0x1000);
        assert_eq!(
            fresh.quiet_since(),
            Some(0),
            "a new library at the same address"
        );
    }
}
