//! The story of the laws over a run, for the controller's summary and `skyloop run`'s
//! run.json: the law it started with, every law that took over afterwards (the tick at
//! which it computed its first command, from which law, and why), every refused swap and
//! every fault. The manager records it off the loop thread, from the events the loop
//! reports through the hand-over's event ring — the loop itself records nothing — and
//! keeps at most [`MAX_ENTRIES`] entries (later ones are counted, not listed).

use crate::law_loader::LawDescription;
use serde::Serialize;

/// Most entries kept; beyond that they are only counted ([`LawHistory::dropped`]).
pub const MAX_ENTRIES: usize = 1024;

/// The name the history gives the compiled-in safe law.
pub const SAFE_LAW: &str = "safe";

/// Why a law took over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TakeOver {
    /// The law the controller started with.
    Start,
    /// A validated swap was installed.
    Swap,
    /// The running law faulted and this one took the same tick.
    Fallback,
}

/// One entry of the history.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum LawHistoryEntry {
    /// From `tick` on, `to` computes the commands.
    TookOver {
        /// First tick the new law computed.
        tick: u64,
        /// Why.
        cause: TakeOver,
        /// The law it replaced (`None` at the start).
        from: Option<String>,
        /// The law that took over ([`SAFE_LAW`] for the safe law).
        to: String,
        /// Its generation (install number; 0 for the safe law).
        generation: u64,
        /// Its plugin file (`None` for the safe law).
        plugin: Option<String>,
        /// SHA-256 of the plugin file (`None` for the safe law).
        sha256: Option<String>,
    },
    /// A swap was refused; the running law stayed.
    Refused {
        /// The last tick the loop had served when it was refused (`None`: none yet).
        tick: Option<u64>,
        /// The law asked for (name or path).
        law: String,
        /// Why it was refused.
        reason: String,
    },
    /// The law `law` faulted at `tick` and was taken out.
    Fault {
        /// Tick of the fault.
        tick: u64,
        /// The faulty law.
        law: String,
        /// Its generation.
        generation: u64,
        /// The fault's kind (`non-finite`, `out-of-range`, `panic`, `overrun`, …).
        kind: &'static str,
    },
}

/// The bounded history of one controller run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LawHistory {
    /// The entries, oldest first.
    pub entries: Vec<LawHistoryEntry>,
    /// Entries not kept because the history was full.
    pub dropped: u64,
}

impl LawHistory {
    /// A history that starts with `initial` at tick 0.
    pub fn starting_with(initial: &LawDescription) -> Self {
        let mut h = Self::default();
        h.took_over(0, TakeOver::Start, None, Some(initial));
        h
    }

    /// `to` (`None`: the safe law) took over from `from` at `tick`.
    pub fn took_over(
        &mut self,
        tick: u64,
        cause: TakeOver,
        from: Option<String>,
        to: Option<&LawDescription>,
    ) {
        self.push(LawHistoryEntry::took_over(tick, cause, from, to));
    }

    /// Records an entry (or counts it, once the history is full).
    pub fn push(&mut self, entry: LawHistoryEntry) {
        if self.entries.len() < MAX_ENTRIES {
            self.entries.push(entry);
        } else {
            self.dropped += 1;
        }
    }
}

impl LawHistoryEntry {
    /// The entry: `to` (`None`: the safe law) took over from `from` at `tick`.
    pub fn took_over(
        tick: u64,
        cause: TakeOver,
        from: Option<String>,
        to: Option<&LawDescription>,
    ) -> Self {
        LawHistoryEntry::TookOver {
            tick,
            cause,
            from,
            to: law_name(to),
            generation: to.map_or(crate::active_law::SAFE_GENERATION, |d| d.generation),
            plugin: to.map(|d| d.path.display().to_string()),
            sha256: to.map(|d| d.sha256.clone()),
        }
    }
}

/// The history's name of a law: its own name, or [`SAFE_LAW`].
pub fn law_name(law: Option<&LawDescription>) -> String {
    law.map_or_else(|| SAFE_LAW.to_string(), |d| d.name.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(name: &str, generation: u64) -> LawDescription {
        LawDescription {
            generation,
            name: name.into(),
            version: "1".into(),
            path: format!("/plugins/lib{name}.so").into(),
            sha256: "ab".repeat(32),
            params: "defaults".into(),
            shadow_estimates: 0,
            params_ron: String::new(),
            fmu: None,
        }
    }

    #[test]
    fn a_history_starts_with_the_initial_law_and_stops_growing_when_full() {
        let mut h = LawHistory::starting_with(&law("passive", 1));
        h.took_over(7, TakeOver::Fallback, Some("passive".into()), None);
        match &h.entries[1] {
            LawHistoryEntry::TookOver {
                tick,
                to,
                generation,
                plugin,
                ..
            } => {
                assert_eq!((*tick, to.as_str(), *generation), (7, SAFE_LAW, 0));
                assert!(plugin.is_none());
            }
            other => panic!("{other:?}"),
        }
        for k in 0..MAX_ENTRIES as u64 {
            h.took_over(k, TakeOver::Swap, None, Some(&law("hybrid", 2)));
        }
        assert_eq!(h.entries.len(), MAX_ENTRIES);
        assert_eq!(h.dropped, 2);
        let json = serde_json::to_value(&h.entries[0]).unwrap();
        assert_eq!(json["event"], "took-over");
        assert_eq!(json["cause"], "start");
        assert_eq!(json["plugin"], "/plugins/libpassive.so");
    }
}
