//! The law history as events: every [`LawHistoryEntry`] the law manager records (the
//! start, each take-over, refused swap and fault) also becomes a [`ServiceEvent`] on the
//! `events/laws` topic, for the flight recorder, with what a replay needs to create the
//! same law again (the parameter file's RON text, not only its name).
//!
//! The manager is handed between threads (it comes back on join), but iceoryx2 ports are
//! not `Send`: so the manager only fills this bounded outbox, and the manager thread,
//! which owns the writer, empties it after each round ([`LawEvents::publish_into`]).
//! Nothing here runs on the loop thread. Telemetry never stops the controller: what
//! cannot be published is counted ([`LawEvents::unpublished`]) and logged once.

use crate::law_history::{LawHistoryEntry, TakeOver};
use crate::law_loader::LawDescription;
use skyloop_runtime::events::EventWriter;
use skyloop_shared_types::messages::{
    FixedText, LawTookOverInfo, ServiceEvent, ServiceEventKind, TakeOverCause, EVENT_LAW_BYTES,
    NO_TICK,
};
use std::collections::VecDeque;

/// Events kept while no writer takes them (before the manager thread is up, or after it
/// stopped); beyond that they are counted as unpublished.
const OUTBOX: usize = 64;

/// The events recorded and not yet published.
#[derive(Debug, Default)]
pub struct LawEvents {
    outbox: VecDeque<Box<ServiceEvent>>,
    unpublished: u64,
    warned: bool,
}

impl LawEvents {
    /// Queues the event of `entry`; `law` is the description of the law that took over
    /// (for a take-over; `None` for the safe law or another kind).
    pub fn record(&mut self, entry: &LawHistoryEntry, law: Option<&LawDescription>) {
        match event_of(entry, law) {
            Ok(event) if self.outbox.len() < OUTBOX => self.outbox.push_back(event),
            Ok(_) => self.lost("the outbox is full"),
            Err(e) => self.lost(&e),
        }
    }

    /// Publishes what is queued with `writer`, oldest first.
    pub fn publish_into(&mut self, writer: &mut EventWriter) {
        while let Some(event) = self.outbox.pop_front() {
            if let Err(e) = writer.publish(*event) {
                self.lost(&e.to_string());
            }
        }
    }

    /// Drops what is queued as unpublished (there is no writer).
    pub fn abandon(&mut self) {
        while self.outbox.pop_front().is_some() {
            self.unpublished += 1;
        }
    }

    /// Events that could not be published, and those still queued.
    pub fn unpublished(&self) -> u64 {
        self.unpublished + self.outbox.len() as u64
    }

    fn lost(&mut self, why: &str) {
        self.unpublished += 1;
        if !self.warned {
            tracing::warn!("a law event was not published ({why}); later ones are counted");
            self.warned = true;
        }
    }
}

/// The [`ServiceEvent`] of `entry` (boxed: ≈ 33 kB).
fn event_of(
    entry: &LawHistoryEntry,
    law: Option<&LawDescription>,
) -> Result<Box<ServiceEvent>, String> {
    let text_err = |e: skyloop_shared_types::messages::TextTooLong| e.to_string();
    Ok(Box::new(match entry {
        LawHistoryEntry::TookOver {
            tick,
            cause,
            from,
            to,
            generation,
            plugin,
            sha256,
        } => {
            let mut e = ServiceEvent::new(ServiceEventKind::LawTookOver);
            e.tick = *tick;
            e.cause = match cause {
                TakeOver::Start => TakeOverCause::Start,
                TakeOver::Swap => TakeOverCause::Swap,
                TakeOver::Fallback => TakeOverCause::Fallback,
            };
            e.generation = *generation;
            e.law = FixedText::new(to, "law").map_err(text_err)?;
            e.from_law = FixedText::new(from.as_deref().unwrap_or(""), "law").map_err(text_err)?;
            let info = LawTookOverInfo {
                plugin: plugin.clone(),
                sha256: sha256.clone(),
                version: law.map(|d| d.version.clone()),
                params_ron: law.map(|d| d.params_ron.clone()).unwrap_or_default(),
                params_origin: law.map(|d| d.params.clone()).unwrap_or_default(),
                shadow_estimates: match (cause, law) {
                    (TakeOver::Swap, Some(d)) => d.shadow_estimates,
                    _ => 0,
                },
            };
            let json = serde_json::to_string(&info).map_err(|e| e.to_string())?;
            e.text = FixedText::new(&json, "take-over").map_err(text_err)?;
            e
        }
        LawHistoryEntry::Refused { tick, law, reason } => {
            let mut e = ServiceEvent::new(ServiceEventKind::LawRefused);
            e.tick = tick.unwrap_or(NO_TICK);
            // A path may be longer than a law name: then the name field has its file
            // name and the text the whole request.
            let (name, text) = match FixedText::new(law, "law") {
                Ok(name) => (name, reason.clone()),
                Err(_) => (short_name(law), format!("{law}: {reason}")),
            };
            e.law = name;
            e.text = FixedText::new(&text, "refusal").map_err(text_err)?;
            e
        }
        LawHistoryEntry::Fault {
            tick,
            law,
            generation,
            kind,
        } => {
            let mut e = ServiceEvent::new(ServiceEventKind::LawFault);
            e.tick = *tick;
            e.generation = *generation;
            e.law = FixedText::new(law, "law").map_err(text_err)?;
            e.text = FixedText::new(kind, "fault").map_err(text_err)?;
            e
        }
    }))
}

/// A plugin path's file name, cut to fit a law name.
fn short_name(spec: &str) -> FixedText<EVENT_LAW_BYTES> {
    let file = std::path::Path::new(spec)
        .file_name()
        .and_then(|f| f.to_str())
        .unwrap_or(spec);
    FixedText::truncated(file)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law_history::SAFE_LAW;

    fn law(name: &str, generation: u64, params_ron: &str) -> LawDescription {
        LawDescription {
            generation,
            name: name.into(),
            version: "1.2".into(),
            path: format!("/plugins/lib{name}.so").into(),
            sha256: "ab".repeat(32),
            params: "p.ron".into(),
            shadow_estimates: 7,
            params_ron: params_ron.into(),
            fmu: None,
        }
    }

    fn info(e: &ServiceEvent) -> LawTookOverInfo {
        serde_json::from_str(e.text.as_str().unwrap()).unwrap()
    }

    #[test]
    fn a_fallback_a_fault_and_a_refusal_become_their_events() {
        let warm = law("passive", 3, "(current_a: 0.3)");
        let back = LawHistoryEntry::took_over(9, TakeOver::Fallback, Some("x".into()), Some(&warm));
        let e = event_of(&back, Some(&warm)).unwrap();
        assert_eq!(
            (e.cause, e.tick, e.generation),
            (TakeOverCause::Fallback, 9, 3)
        );
        let i = info(&e);
        assert_eq!(i.params_ron, "(current_a: 0.3)");
        assert_eq!((i.version.as_deref(), i.shadow_estimates), (Some("1.2"), 0));

        let safe = LawHistoryEntry::took_over(10, TakeOver::Fallback, Some("passive".into()), None);
        let e = event_of(&safe, None).unwrap();
        assert_eq!((e.law.as_str().unwrap(), e.generation), (SAFE_LAW, 0));
        assert_eq!(info(&e), LawTookOverInfo::default());

        let fault = LawHistoryEntry::Fault {
            tick: 11,
            law: "faulty".into(),
            generation: 4,
            kind: "non-finite",
        };
        let e = event_of(&fault, None).unwrap();
        assert_eq!(e.kind, ServiceEventKind::LawFault);
        assert_eq!((e.tick, e.generation), (11, 4));
        assert_eq!(e.text.as_str().unwrap(), "non-finite");

        let path = format!("/{}/libskyloop_law_passive.so", "d".repeat(80));
        let refused = LawHistoryEntry::Refused {
            tick: None,
            law: path.clone(),
            reason: "writable".into(),
        };
        let e = event_of(&refused, None).unwrap();
        assert_eq!(e.tick, NO_TICK);
        assert_eq!(e.law.as_str().unwrap(), "libskyloop_law_passive.so");
        assert_eq!(e.text.as_str().unwrap(), format!("{path}: writable"));
    }

    #[test]
    fn a_full_outbox_counts_what_it_drops() {
        let mut events = LawEvents::default();
        let fault = LawHistoryEntry::Fault {
            tick: 1,
            law: "faulty".into(),
            generation: 2,
            kind: "panic",
        };
        for _ in 0..OUTBOX + 3 {
            events.record(&fault, None);
        }
        assert_eq!(events.unpublished(), OUTBOX as u64 + 3);
        events.abandon();
        assert_eq!(events.unpublished(), OUTBOX as u64 + 3);
    }
}
