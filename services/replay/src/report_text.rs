//! What `skyloop replay` says to a person: the lines of a [`ReplayReport`] and of a
//! [`WhatIfReport`], and the reasons a replay did not cover what was asked. Text of the
//! library's results lives beside them so that every front end (the CLI, a test, a
//! service) words an outcome the same way; the JSON is the reports' serde form.

use crate::whatif::{WhatIfReport, WHATIF_COMMAND, WHATIF_ESTIMATE};
use crate::ReplayReport;

impl ReplayReport {
    /// The report for a person, a line per entry: the outcome (identical over which ticks
    /// of how many recorded, or the first divergence), the spans when the replay started
    /// elsewhere than asked or crossed keyframes, damage, what was not replayed, misses
    /// and notes.
    pub fn human_lines(&self) -> Vec<String> {
        let mut lines = Vec::new();
        match (&self.divergence, self.first_tick, self.last_tick) {
            (Some(d), _, _) => lines.push(format!(
                "diverged at tick {} on {}: field {} recorded {} replayed {} (after {} identical \
                 ticks)",
                d.tick,
                d.topic,
                d.field,
                d.recorded,
                d.replayed,
                self.covered_ticks.saturating_sub(1)
            )),
            (None, Some(a), Some(b)) => {
                let what = if self.outcome == "identical" {
                    "identical"
                } else {
                    "identical where replayed"
                };
                lines.push(format!(
                    "{what} over {} ticks ({a}..={b}) of {} recorded: {} estimates and {} \
                     commands compared bit for bit, {} law swap(s) and {} timing fault(s) \
                     re-enacted",
                    self.covered_ticks,
                    self.recorded_ticks,
                    self.estimates_compared,
                    self.commands_compared,
                    self.swaps,
                    self.timing_faults
                ))
            }
            _ => lines.push("nothing replayed".into()),
        }
        let asked_from = self.requested_ticks.map(|(a, _)| a);
        if self.spans.len() > 1
            || self
                .spans
                .first()
                .is_some_and(|s| s.start != "tick 0" || Some(s.first_tick) != asked_from)
        {
            lines.extend(self.spans.iter().map(|s| {
                format!(
                    "  from {}: ticks {}..={} ({} replayed)",
                    s.start, s.first_tick, s.last_tick, s.ticks
                )
            }));
        }
        lines.extend(
            self.damage
                .iter()
                .map(|d| format!("damaged: {d}; what it held is lost")),
        );
        if let Some(later) = &self.started_later {
            lines.push(format!("note: {later}"));
        }
        lines.extend(self.uncovered.iter().map(|u| {
            format!(
                "not replayed: ticks {}..={} ({} recorded): {}",
                u.first_tick, u.last_tick, u.recorded_ticks, u.reason
            )
        }));
        let counter = self
            .plant_misses_counter
            .map_or(String::new(), |c| format!(" (the plant's counter: {c})"));
        lines.push(format!(
            "recorded misses: {}{counter}",
            self.recorded_misses
        ));
        lines.extend(self.not_replayed.iter().map(|n| format!("note: {n}")));
        lines.extend(
            self.other_builds
                .iter()
                .map(|b| format!("note: law from another build: {b}")),
        );
        lines
    }

    /// Why recorded ticks were not replayed, in one line: the uncovered ranges and damage,
    /// else what could not be replayed, else that there is no measurement.
    pub fn reasons(&self) -> String {
        let mut out: Vec<String> = self
            .uncovered
            .iter()
            .map(|u| format!("ticks {}..={}: {}", u.first_tick, u.last_tick, u.reason))
            .collect();
        out.extend(
            self.damage
                .iter()
                .map(|d| format!("{d} (what it held is lost)")),
        );
        if out.is_empty() {
            out = self.not_replayed.clone();
        }
        if out.is_empty() {
            out.push("the recording has no measurement".into());
        }
        out.join("; ")
    }
}

impl WhatIfReport {
    /// The what-if replay for a person: the ticks, how many commands differ, the mean
    /// currents recorded and what-if, the file written, and what was not replayed.
    pub fn human_lines(&self) -> Vec<String> {
        let span = match (self.first_tick, self.last_tick) {
            (Some(a), Some(b)) => format!(" ({a}..={b})"),
            _ => String::new(),
        };
        let currents = |v: &[f64; 4]| {
            let items: Vec<String> = v.iter().map(|x| format!("{x:.3}")).collect();
            format!("[{}]", items.join(", "))
        };
        let mut lines = vec![
            format!(
                "what-if over {} ticks{span}: {} command(s) differ from the recorded ones; mean \
                 current recorded {} A, what-if {} A (right-1, right-7, left-1, left-7)",
                self.ticks,
                self.differing_commands,
                currents(&self.mean_recorded_current_a),
                currents(&self.mean_whatif_current_a)
            ),
            format!(
                "wrote {} ({:.1} MB): the recording with {WHATIF_ESTIMATE} and {WHATIF_COMMAND} \
                 beside it",
                self.out.display(),
                self.bytes as f64 / 1e6,
            ),
        ];
        lines.extend(
            self.not_replayed
                .iter()
                .map(|n| format!("not replayed: {n}")),
        );
        lines
    }
}
