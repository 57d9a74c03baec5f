//! [`replay`]: `skyloop replay` as a library call — plan, replay the spans, compare every
//! replayed Estimate and Command with the recorded one bit for bit — and its
//! [`ReplayReport`], which says how many of the recorded ticks it covered and why not the
//! others, so that a replay that could not cover the whole recording never looks like
//! one that did.

use crate::compare::{differ, FieldDifference};
use crate::drive::{drive, Drive, KeyframeMessages, TickVisitor, Ticked};
use crate::engine::Replayer;
use crate::plan::{ReplayPlan, Span, SpanStart, Uncovered};
use crate::source::Flow;
use crate::{ReplayError, Series};
use serde::Serialize;
use skyloop_recording::Recordable;

/// The first replayed message that differs from the recorded one.
#[derive(Debug, Clone, Serialize)]
pub struct Divergence {
    /// Its tick.
    pub tick: u64,
    /// `/estimate` or `/command`.
    pub topic: String,
    /// The field.
    pub field: String,
    /// Recorded value.
    pub recorded: String,
    /// Replayed value.
    pub replayed: String,
}

/// One replayed span.
#[derive(Debug, Clone, Serialize)]
pub struct SpanReport {
    /// `tick 0` or `keyframe at tick K`.
    pub start: String,
    /// First tick replayed.
    pub first_tick: u64,
    /// Last tick planned.
    pub last_tick: u64,
    /// Ticks replayed.
    pub ticks: u64,
}

/// What a replay found.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayReport {
    /// The recording's files, in tick order.
    pub files: Vec<String>,
    /// `identical` (every recorded tick asked for was replayed and matched),
    /// `incomplete` (what was replayed matched, but some recorded ticks were not
    /// replayed: see `uncovered`), `diverged` or `nothing-replayable`.
    pub outcome: String,
    /// The ticks asked for (`--from`/`--to`, clipped to the recording).
    pub requested_ticks: Option<(u64, u64)>,
    /// Ticks with a recorded measurement among those asked for.
    pub recorded_ticks: u64,
    /// Ticks replayed (each through the observer and the controller).
    pub covered_ticks: u64,
    /// The same as `covered_ticks` (older name).
    pub ticks: u64,
    /// First tick replayed of those asked for.
    pub first_tick: Option<u64>,
    /// Last tick replayed of those asked for.
    pub last_tick: Option<u64>,
    /// The spans replayed (a span may begin before the ticks asked for: from the
    /// keyframe or tick 0 that reaches them; those ticks are replayed and compared too).
    pub spans: Vec<SpanReport>,
    /// Recorded ticks not replayed, with why.
    pub uncovered: Vec<Uncovered>,
    /// The damaged parts of the recording's files (what they held is lost: the replay
    /// is `incomplete`).
    pub damage: Vec<String>,
    /// When the replay had to start later than asked: where and why.
    pub started_later: Option<String>,
    /// Estimates compared with recorded ones.
    pub estimates_compared: u64,
    /// Commands compared with recorded ones.
    pub commands_compared: u64,
    /// Law swaps re-enacted at their recorded ticks.
    pub swaps: u64,
    /// Recorded timing faults re-enacted.
    pub timing_faults: u64,
    /// Ticks the plant missed its command, from the recorded Truth (`TickStatus`).
    pub recorded_misses: u64,
    /// The plant's own count at the last recorded Truth (run.json's `misses`).
    pub plant_misses_counter: Option<u64>,
    /// The first difference, if any.
    pub divergence: Option<Divergence>,
    /// What could not be replayed or compared, and why (damage, skipped records, ticks
    /// not compared).
    pub not_replayed: Vec<String>,
    /// Laws created from another build than the recorded one (name: recorded → found).
    pub other_builds: Vec<String>,
}

/// The ticks a replay is asked for.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickRange {
    /// First tick (`None`: the recording's first).
    pub from: Option<u64>,
    /// Last tick (`None`: the recording's last).
    pub to: Option<u64>,
}

/// Builds a span's replayer: from the start configurations, or from its keyframes.
pub type ReplayerFactory<'a> =
    dyn FnMut(&Span, &KeyframeMessages) -> Result<Replayer, ReplayError> + 'a;

struct Comparison {
    /// The ticks asked for: replayed ticks outside them only warm the replay up.
    requested: (u64, u64),
    /// Replayed ticks within `requested`.
    covered: u64,
    estimates_compared: u64,
    commands_compared: u64,
    first_tick: Option<u64>,
    last_tick: Option<u64>,
    divergence: Option<Divergence>,
    not_compared: (u64, u64),
}

impl TickVisitor for Comparison {
    fn tick(&mut self, t: Ticked<'_>) -> Result<Flow, ReplayError> {
        if t.tick > self.requested.1 {
            return Ok(Flow::Stop);
        }
        if t.tick >= self.requested.0 {
            self.covered += 1;
            self.first_tick.get_or_insert(t.tick);
            self.last_tick = Some(t.tick);
        }
        match t.recorded_estimate {
            Some(recorded) => {
                self.estimates_compared += 1;
                if let Some(d) = differ(recorded, t.estimate) {
                    self.divergence = Some(divergence(t.tick, Estimate::TOPIC, d));
                    return Ok(Flow::Stop);
                }
            }
            None => self.not_compared.0 += 1,
        }
        match t.recorded_command {
            Some(recorded) => {
                self.commands_compared += 1;
                if let Some(d) = differ(recorded, t.command) {
                    self.divergence = Some(divergence(t.tick, Command::TOPIC, d));
                    return Ok(Flow::Stop);
                }
            }
            None => self.not_compared.1 += 1,
        }
        Ok(Flow::More)
    }
}

use skyloop_shared_types::messages::{Command, Estimate};

fn divergence(tick: u64, topic: &str, d: FieldDifference) -> Divergence {
    Divergence {
        tick,
        topic: topic.into(),
        field: d.field,
        recorded: d.recorded,
        replayed: d.replayed,
    }
}

/// The text of a span's start.
pub fn start_text(start: SpanStart) -> String {
    match start {
        SpanStart::Fresh => "tick 0".into(),
        SpanStart::Keyframe(k) => format!("keyframe at tick {k}"),
    }
}

/// Replays `range` of `series` (planned as `plan`) and compares; `make` builds each
/// span's replayer (see [`crate::SpanReplayers`]); `progress` gets (ticks replayed,
/// ticks planned).
pub fn replay(
    series: &Series,
    plan: &ReplayPlan,
    range: TickRange,
    make: &mut ReplayerFactory<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<ReplayReport, ReplayError> {
    let first = plan.measurements.first();
    let last = plan.measurements.last();
    let requested = match (first, last) {
        (Some(a), Some(b)) => {
            let from = range.from.unwrap_or(a).max(a);
            let to = range.to.unwrap_or(b).min(b);
            (from <= to).then_some((from, to))
        }
        _ => None,
    };
    let (spans, uncovered) = requested.map_or((Vec::new(), Vec::new()), |(a, b)| plan.spans(a, b));
    let planned: u64 = spans.iter().map(|s| s.last - s.first + 1).sum();
    let mut comparison = Comparison {
        requested: requested.unwrap_or((0, 0)),
        covered: 0,
        estimates_compared: 0,
        commands_compared: 0,
        first_tick: None,
        last_tick: None,
        divergence: None,
        not_compared: (0, 0),
    };
    let stats = {
        let mut build = |span: &Span, k: &KeyframeMessages| -> Result<Replayer, ReplayError> {
            let r = make(span, k)?;
            Ok(r)
        };
        let mut on_progress = |done: u64| progress(done, planned);
        let run = Drive {
            plan,
            spans: &spans,
            enact: true,
            make: &mut build,
            visitor: &mut comparison,
            progress: &mut on_progress,
        };
        drive(series, run)?
    };
    let recorded_ticks = requested.map_or(0, |(a, b)| plan.measurements.count_within(a, b));
    let covered = comparison.covered;
    let mut not_replayed = plan.notes.clone();
    let mut uncovered = uncovered;
    for (i, why) in &stats.unstarted {
        let s = &spans[*i];
        let done = stats.ticks_per_span[*i];
        let first = s.first + done;
        uncovered.push(Uncovered {
            first_tick: first,
            last_tick: s.last,
            recorded_ticks: plan.measurements.count_within(first, s.last),
            reason: format!(
                "the replay from {} could not go on: {why}",
                start_text(s.start)
            ),
        });
    }
    uncovered.sort_by_key(|u| u.first_tick);
    for (topic, n) in [
        (Estimate::TOPIC, comparison.not_compared.0),
        (Command::TOPIC, comparison.not_compared.1),
    ] {
        if n > 0 {
            not_replayed.push(format!(
                "{n} replayed tick(s) have no recorded {topic}: replayed, not compared"
            ));
        }
    }
    for (topic, n) in &stats.late_records {
        not_replayed.push(format!(
            "{n} record(s) of {topic} came more than {} ticks late in the file: not compared",
            crate::plan::REORDER_WINDOW_TICKS
        ));
    }
    let started_later = match (requested, spans.first()) {
        (Some((a, _)), Some(s)) if s.first > a => {
            uncovered.iter().find(|u| u.first_tick <= a).map(|u| {
                format!(
                    "asked from tick {a}, the replay starts at tick {} ({}): {}",
                    s.first,
                    start_text(s.start),
                    u.reason
                )
            })
        }
        _ => None,
    };
    let outcome = if comparison.divergence.is_some() {
        "diverged"
    } else if covered == 0 {
        "nothing-replayable"
    } else if covered < recorded_ticks || !plan.damage.is_empty() {
        "incomplete"
    } else {
        "identical"
    };
    Ok(ReplayReport {
        files: plan.files.iter().map(|f| f.display().to_string()).collect(),
        outcome: outcome.into(),
        requested_ticks: requested,
        recorded_ticks,
        covered_ticks: covered,
        ticks: covered,
        first_tick: comparison.first_tick,
        last_tick: comparison.last_tick,
        spans: spans
            .iter()
            .zip(&stats.ticks_per_span)
            .map(|(s, &n)| SpanReport {
                start: start_text(s.start),
                first_tick: s.first,
                last_tick: s.last,
                ticks: n,
            })
            .collect(),
        uncovered,
        damage: plan.damage.clone(),
        started_later,
        estimates_compared: comparison.estimates_compared,
        commands_compared: comparison.commands_compared,
        swaps: stats.swaps,
        timing_faults: stats.timing_faults,
        recorded_misses: stats.recorded_misses,
        plant_misses_counter: stats.plant_misses_counter,
        divergence: comparison.divergence,
        not_replayed,
        other_builds: stats.other_builds,
    })
}
