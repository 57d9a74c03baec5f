//! The wait-free channels a law swap travels through, between the law manager (an
//! ordinary thread) and the real-time loop: the install slot (manager → loop, one
//! validated law at a time, withdrawable), and three single-producer single-consumer
//! rings from the loop: events (swaps, faults), retired law instances (destroyed by the
//! manager, never on the real-time thread) and the recent estimates the manager
//! shadow-runs a new law on. Every ring is allocated here, once ([`open`]); pushing and
//! popping never allocates, locks or waits (`rtrb`). The hand-over itself — taking the
//! offered law at a tick boundary, keeping the previous one warm, falling back on a fault
//! — is [`crate::law_runner::LawRunner`]'s.

use crate::active_law::{ActiveLaw, LawFault};
use crate::atomic_slot::AtomicBoxSlot;
use rtrb::{Consumer, Producer, RingBuffer};
use skyloop_law_abi::LawInput;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Events the real-time loop can report between two manager polls (2 ms apart).
const EVENT_CAPACITY: usize = 256;
/// Retired instances awaiting destruction.
const RETIRED_CAPACITY: usize = 16;

/// Why a law took over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TakeOverCause {
    /// A validated swap was installed.
    Swap,
    /// The running law faulted.
    Fallback,
}

/// What the real-time loop reports. (A fault carries its message inline: the ring holds
/// events by value, so that reporting never allocates.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawEvent {
    /// From `tick` on, `current` computes the commands and `previous` is kept warm.
    Arrangement {
        /// First tick of the new arrangement.
        tick: u64,
        /// Generation of the running law.
        current: u64,
        /// Generation of the warm previous law, if any.
        previous: Option<u64>,
        /// Why it changed.
        cause: TakeOverCause,
    },
    /// The law of `generation` faulted at `tick` and was taken out.
    Fault {
        /// Tick of the fault.
        tick: u64,
        /// The faulty law.
        generation: u64,
        /// What happened.
        fault: LawFault,
    },
    /// The retired-instance ring was full: the instance was destroyed on the loop thread.
    DestroyedInLoop {
        /// Tick.
        tick: u64,
        /// The instance's generation.
        generation: u64,
    },
}

/// The loop's ends.
pub struct RealtimeEnd {
    pub(crate) slot: Arc<AtomicBoxSlot<ActiveLaw>>,
    pub(crate) events: Producer<LawEvent>,
    pub(crate) retired: Producer<Box<ActiveLaw>>,
    pub(crate) history: Producer<LawInput>,
    pub(crate) events_lost: Arc<AtomicU64>,
}

impl RealtimeEnd {
    /// Reports `event`; a full ring counts it as lost instead of waiting.
    pub(crate) fn emit(&mut self, event: LawEvent) {
        if self.events.push(event).is_err() {
            self.events_lost.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The manager's ends.
pub struct ManagerEnd {
    slot: Arc<AtomicBoxSlot<ActiveLaw>>,
    events: Consumer<LawEvent>,
    retired: Consumer<Box<ActiveLaw>>,
    history: Consumer<LawInput>,
    events_lost: Arc<AtomicU64>,
}

impl ManagerEnd {
    /// Offers `law` to the loop (it takes it at its next tick); returns a law that was
    /// still waiting in the slot, if any.
    pub fn offer(&self, law: Box<ActiveLaw>) -> Option<Box<ActiveLaw>> {
        self.slot.put(law)
    }

    /// Takes back the offered law if the loop has not taken it yet.
    pub fn withdraw(&self) -> Option<Box<ActiveLaw>> {
        self.slot.take()
    }

    /// The next event from the loop.
    pub fn next_event(&mut self) -> Option<LawEvent> {
        self.events.pop().ok()
    }

    /// The next retired instance (the caller destroys it).
    pub fn next_retired(&mut self) -> Option<Box<ActiveLaw>> {
        self.retired.pop().ok()
    }

    /// The next recent estimate.
    pub fn next_estimate(&mut self) -> Option<LawInput> {
        self.history.pop().ok()
    }

    /// Events the loop could not report because the ring was full.
    pub fn events_lost(&self) -> u64 {
        self.events_lost.load(Ordering::Relaxed)
    }
}

/// Opens the channels, with room for `history` recent estimates: the manager's ends and
/// the loop's.
pub fn open(history: usize) -> (ManagerEnd, RealtimeEnd) {
    let slot = Arc::new(AtomicBoxSlot::new());
    let events_lost = Arc::new(AtomicU64::new(0));
    let (events_tx, events_rx) = RingBuffer::new(EVENT_CAPACITY);
    let (retired_tx, retired_rx) = RingBuffer::new(RETIRED_CAPACITY);
    let (history_tx, history_rx) = RingBuffer::new(history.max(1));
    (
        ManagerEnd {
            slot: Arc::clone(&slot),
            events: events_rx,
            retired: retired_rx,
            history: history_rx,
            events_lost: Arc::clone(&events_lost),
        },
        RealtimeEnd {
            slot,
            events: events_tx,
            retired: retired_tx,
            history: history_tx,
            events_lost,
        },
    )
}
