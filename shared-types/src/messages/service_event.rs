//! ServiceEvent: what happens to a service outside its per-tick messages — it started
//! (with the configuration it runs), a control law took over, a swap was refused, a law
//! faulted. Each service writes its own event topic (one writer per topic), off its loop
//! thread; the flight recorder and the telemetry readers subscribe. The topics keep a
//! short history, so that a reader that joins late still gets the start events and the
//! latest law changes.
//!
//! Structured details travel as JSON in [`ServiceEvent::text`] ([`StartedInfo`] for a
//! start, [`LawTookOverInfo`] for a take-over; plain text for a refusal's reason or a
//! fault's kind), so that the fixed-size message does not grow a field per detail.

use super::law_control::FixedText;
use iceoryx2_bb_derive_macros::ZeroCopySend;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use std::collections::BTreeMap;

/// Bytes of an event's law names.
pub const EVENT_LAW_BYTES: usize = 64;
/// Bytes of an event's text (a start's configuration fits: the five RON files of the
/// loop are ≈ 10 kB).
pub const EVENT_TEXT_BYTES: usize = 32768;
/// [`ServiceEvent::tick`] of an event that belongs to no tick (a start).
pub const NO_TICK: u64 = u64::MAX;

/// What happened.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("skyloop::ServiceEventKind::v1")]
pub enum ServiceEventKind {
    /// The service started; `text` is a [`StartedInfo`] as JSON.
    Started = 1,
    /// A law took over at `tick` (`cause`: [`TakeOverCause`]); `law` is the new law,
    /// `from_law` the one it replaced (empty at the start), `text` a [`LawTookOverInfo`]
    /// as JSON.
    LawTookOver = 2,
    /// A swap to `law` was refused; `tick` is the last tick served then ([`NO_TICK`]:
    /// none yet); `text` is the reason.
    LawRefused = 3,
    /// `law` (generation `generation`) faulted at `tick`; `text` is the fault's kind
    /// (`non-finite`, `out-of-range`, `panic`, `overrun`, …).
    LawFault = 4,
}

/// Why a law took over ([`ServiceEventKind::LawTookOver`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("skyloop::TakeOverCause::v1")]
pub enum TakeOverCause {
    /// Not a take-over.
    None = 0,
    /// The law the controller started with.
    Start = 1,
    /// A validated swap was installed.
    Swap = 2,
    /// The running law faulted and this one took the same tick.
    Fallback = 3,
}

/// One event of one service.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("skyloop::ServiceEvent::v1")]
pub struct ServiceEvent {
    /// What happened.
    pub kind: ServiceEventKind,
    /// Why a law took over ([`TakeOverCause::None`] for other kinds).
    pub cause: TakeOverCause,
    /// The tick it belongs to, or [`NO_TICK`].
    pub tick: u64,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub publish_ns: u64,
    /// Events this writer published before this one (0 for its first): a reader sees
    /// from a jump that it missed some, and from a restart at 0 that the writer restarted.
    pub sequence: u64,
    /// Process id of the writer.
    pub pid: u32,
    /// Generation of `law` (install number; 0 the safe law); 0 for other kinds.
    pub generation: u64,
    /// The law concerned (name), empty if none.
    pub law: FixedText<EVENT_LAW_BYTES>,
    /// The law it replaced, for a take-over; empty otherwise.
    pub from_law: FixedText<EVENT_LAW_BYTES>,
    /// Details (see [`ServiceEventKind`]).
    pub text: FixedText<EVENT_TEXT_BYTES>,
}

impl ServiceEvent {
    /// An event of `kind` with nothing else set (tick [`NO_TICK`]).
    pub fn new(kind: ServiceEventKind) -> Self {
        Self {
            kind,
            cause: TakeOverCause::None,
            tick: NO_TICK,
            publish_ns: 0,
            sequence: 0,
            pid: std::process::id(),
            generation: 0,
            law: FixedText::EMPTY,
            from_law: FixedText::EMPTY,
            text: FixedText::EMPTY,
        }
    }
}

/// The text of a [`ServiceEventKind::Started`] event (JSON): who started and the
/// configuration it runs, so that a recording carries what produced it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StartedInfo {
    /// `plant`, `observer` or `controller`.
    pub service: String,
    /// skyloop's version (Cargo's package version).
    pub version: String,
    /// The effective configurations, by name — `vehicle`, `loop`, `sensors`,
    /// `observer`, `controller`, `scenario` — as RON text, after every command-line
    /// override (e.g. `--observer`).
    pub configs: BTreeMap<String, String>,
    /// Other settings of the command line that change what the service computes or
    /// when (e.g. `inject_delay_us`, `inject_every`, `seed`), as text.
    pub options: BTreeMap<String, String>,
}

/// The text of a [`ServiceEventKind::LawTookOver`] event (JSON): enough to create the
/// same law again (replay).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LawTookOverInfo {
    /// The plugin file (`None` for the safe law).
    pub plugin: Option<String>,
    /// SHA-256 of the plugin file (`None` for the safe law).
    pub sha256: Option<String>,
    /// The law's version (`None` for the safe law).
    pub version: Option<String>,
    /// The parameter file's content (RON) it was created with; empty: its defaults.
    pub params_ron: String,
    /// Where the parameters came from (a file name, or `defaults`).
    pub params_origin: String,
    /// Estimates it was shadow-run on before it took over (0 at the start or for a
    /// fallback).
    pub shadow_estimates: usize,
}
