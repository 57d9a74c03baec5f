//! The replay's second pass: [`drive`] streams the series again, gathers each tick's
//! recorded Measurement, Estimate and Command in a window of at most
//! [`REORDER_WINDOW_TICKS`] ticks (the recorder's topics are not in step in the file),
//! and, span by span of the plan, steps the in-process observer and controller on the
//! recorded measurements, handing every replayed tick to a [`TickVisitor`] (the
//! comparison of `skyloop replay`, or the what-if writer). Memory is the window, not the
//! recording.

use crate::engine::Replayer;
use crate::plan::{
    tick_of, ReplayPlan, Span, SpanStart, CONTROLLER_KEYFRAME_TOPIC, OBSERVER_KEYFRAME_TOPIC,
    REORDER_WINDOW_TICKS,
};
use crate::source::{Flow, Item};
use crate::{ReplayError, Series};
use skyloop_recording::{Recordable, RecordedMessage};
use skyloop_shared_types::messages::{Command, Estimate, Measurement, TickStatus, Truth};
use std::collections::BTreeMap;

/// The keyframes a span starts from, as recorded (decoded by the builder).
#[derive(Debug, Default, Clone)]
pub struct KeyframeMessages {
    /// The observer's.
    pub observer: Option<RecordedMessage>,
    /// The controller's.
    pub controller: Option<RecordedMessage>,
}

/// One replayed tick.
pub struct Ticked<'a> {
    /// Its tick.
    pub tick: u64,
    /// The recorded measurement it was computed from.
    pub measurement: &'a Measurement,
    /// The replayed estimate.
    pub estimate: &'a Estimate,
    /// The replayed command.
    pub command: &'a Command,
    /// The recorded estimate, if recorded.
    pub recorded_estimate: Option<&'a Estimate>,
    /// The recorded command, if recorded.
    pub recorded_command: Option<&'a Command>,
}

/// What sees the replay go by.
pub trait TickVisitor {
    /// Every message of the series as it is read (the what-if copies them).
    fn message(&mut self, _message: &RecordedMessage) -> Result<(), ReplayError> {
        Ok(())
    }
    /// A replayed tick; `Flow::Stop` ends the replay (a divergence).
    fn tick(&mut self, ticked: Ticked<'_>) -> Result<Flow, ReplayError>;
}

/// Makes the replayer of a span (from the start configurations, or from its keyframes).
pub type MakeReplayer<'a> =
    dyn FnMut(&Span, &KeyframeMessages) -> Result<Replayer, ReplayError> + 'a;

/// What the second pass counted.
#[derive(Debug, Default, Clone)]
pub struct DriveStats {
    /// Ticks replayed, per span (same order as the spans).
    pub ticks_per_span: Vec<u64>,
    /// Law swaps re-enacted.
    pub swaps: u64,
    /// Timing faults re-enacted.
    pub timing_faults: u64,
    /// Ticks the plant missed its command (recorded Truth), over the whole recording.
    pub recorded_misses: u64,
    /// The plant's miss counter at its last recorded Truth.
    pub plant_misses_counter: Option<u64>,
    /// Records that came later than the window and were not compared, by topic.
    pub late_records: BTreeMap<String, u64>,
    /// Spans that could not start, with why.
    pub unstarted: Vec<(usize, String)>,
    /// Whether a visitor stopped the replay.
    pub stopped: bool,
    /// Laws created from another build than the recorded one (name: recorded → found).
    pub other_builds: Vec<String>,
}

#[derive(Default)]
struct TickData {
    measurement: Option<Measurement>,
    estimate: Option<Estimate>,
    command: Option<Command>,
}

/// What [`drive`] replays, how, and where its ticks go.
pub struct Drive<'a> {
    /// The plan the spans belong to (its files, swaps and timing faults).
    pub plan: &'a ReplayPlan,
    /// The spans to replay, in order.
    pub spans: &'a [Span],
    /// Whether the recorded swaps and timing faults are re-enacted.
    pub enact: bool,
    /// Builds each span's replayer.
    pub make: &'a mut MakeReplayer<'a>,
    /// Gets every replayed tick.
    pub visitor: &'a mut dyn TickVisitor,
    /// Gets the ticks replayed so far.
    pub progress: &'a mut dyn FnMut(u64),
}

struct Driver<'a> {
    run: Drive<'a>,
    /// The span being replayed, and the next tick to replay.
    span: usize,
    next: u64,
    replayer: Option<Replayer>,
    pending: BTreeMap<u64, TickData>,
    keyframes: BTreeMap<u64, KeyframeMessages>,
    highest_measurement: Option<u64>,
    near: Option<u64>,
    done_ticks: u64,
    stats: DriveStats,
    error: Option<ReplayError>,
}

/// Replays `run`'s spans of its plan over `series`: its `make` builds each span's
/// replayer, the recorded swaps and timing faults are re-enacted when its `enact`, and
/// every replayed tick goes to its `visitor`; its `progress` gets the ticks replayed so
/// far.
pub fn drive(series: &Series, run: Drive<'_>) -> Result<DriveStats, ReplayError> {
    let (plan, spans) = (run.plan, run.spans);
    let mut d = Driver {
        run,
        span: 0,
        next: spans.first().map_or(0, |s| s.first),
        replayer: None,
        pending: BTreeMap::new(),
        keyframes: BTreeMap::new(),
        highest_measurement: None,
        near: None,
        done_ticks: 0,
        stats: DriveStats {
            ticks_per_span: vec![0; spans.len()],
            ..DriveStats::default()
        },
        error: None,
    };
    for file in &plan.files {
        let index = series
            .files
            .iter()
            .position(|f| f == file)
            .expect("the plan's files are the series'");
        series.visit(index, &mut |item| d.item(item))?;
        if let Some(e) = d.error.take() {
            return Err(e);
        }
        if d.stats.stopped {
            break;
        }
    }
    if !d.stats.stopped {
        d.advance(true);
        if let Some(e) = d.error.take() {
            return Err(e);
        }
    }
    d.retire_replayer();
    Ok(d.stats)
}

impl Driver<'_> {
    /// Whether `tick` is in a span still to come (or the one running).
    fn wanted(&self, tick: u64) -> bool {
        tick >= self.next
            && self.run.spans[self.span..]
                .iter()
                .any(|s| s.first <= tick && tick <= s.last)
    }

    /// Whether the keyframes of `tick` start a span still to come.
    fn keyframe_wanted(&self, tick: u64) -> bool {
        self.run.spans[self.span..]
            .iter()
            .any(|s| s.start == SpanStart::Keyframe(tick))
    }

    fn item(&mut self, item: Item) -> Flow {
        if self.stats.stopped || self.error.is_some() || self.span >= self.run.spans.len() {
            // Nothing left to replay; the what-if still copies the rest.
            if let Item::Message(m) = &item {
                if let Err(e) = self.run.visitor.message(m) {
                    self.error = Some(e);
                    return Flow::Stop;
                }
                self.count_truth(m);
            }
            return if self.error.is_some() || self.stats.stopped {
                Flow::Stop
            } else {
                Flow::More
            };
        }
        let Item::Message(m) = item else {
            return Flow::More;
        };
        if let Err(e) = self.run.visitor.message(&m) {
            self.error = Some(e);
            return Flow::Stop;
        }
        self.count_truth(&m);
        let topic = m.topic.as_str();
        let tick = tick_of(m.sequence, self.near);
        if topic == Measurement::TOPIC {
            self.near = Some(tick);
            self.highest_measurement = Some(self.highest_measurement.map_or(tick, |h| h.max(tick)));
            if self.wanted(tick) {
                if let Ok(v) = m.decode::<Measurement>() {
                    self.pending.entry(tick).or_default().measurement = Some(v);
                }
            }
        } else if topic == Estimate::TOPIC || topic == Command::TOPIC {
            if tick < self.next && self.replayer.is_some() {
                *self.stats.late_records.entry(m.topic.clone()).or_default() += 1;
            } else if self.wanted(tick) {
                let slot = self.pending.entry(tick).or_default();
                if topic == Estimate::TOPIC {
                    if let Ok(v) = m.decode::<Estimate>() {
                        slot.estimate.get_or_insert(v);
                    }
                } else if let Ok(v) = m.decode::<Command>() {
                    slot.command.get_or_insert(v);
                }
            }
        } else if (topic == OBSERVER_KEYFRAME_TOPIC || topic == CONTROLLER_KEYFRAME_TOPIC)
            && self.keyframe_wanted(tick)
        {
            let k = self.keyframes.entry(tick).or_default();
            if topic == OBSERVER_KEYFRAME_TOPIC {
                k.observer.get_or_insert(m);
            } else {
                k.controller.get_or_insert(m);
            }
        }
        self.advance(false);
        if self.error.is_some() || self.stats.stopped {
            Flow::Stop
        } else {
            Flow::More
        }
    }

    fn count_truth(&mut self, m: &RecordedMessage) {
        if m.topic == Truth::TOPIC {
            if let Ok(t) = m.decode::<Truth>() {
                if t.status.flags & TickStatus::MISSED != 0 {
                    self.stats.recorded_misses += 1;
                }
                self.stats.plant_misses_counter = Some(t.status.misses);
            }
        }
    }

    /// Replays every tick whose messages are all in (the window has moved past it, or
    /// the stream has ended: `at_end`).
    fn advance(&mut self, at_end: bool) {
        while self.span < self.run.spans.len() && self.error.is_none() && !self.stats.stopped {
            let span = self.run.spans[self.span].clone();
            if self.next > span.last {
                self.span += 1;
                self.retire_replayer();
                if let Some(s) = self.run.spans.get(self.span) {
                    self.next = s.first;
                }
                continue;
            }
            let ready = at_end
                || self
                    .highest_measurement
                    .is_some_and(|h| h >= self.next + REORDER_WINDOW_TICKS);
            if !ready {
                return;
            }
            if self.replayer.is_none() {
                let keyframes = match span.start {
                    SpanStart::Keyframe(k) => self.keyframes.remove(&k).unwrap_or_default(),
                    SpanStart::Fresh => KeyframeMessages::default(),
                };
                match (self.run.make)(&span, &keyframes) {
                    Ok(r) => self.replayer = Some(r),
                    Err(e) => {
                        self.stats.unstarted.push((self.span, e.to_string()));
                        self.drop_span();
                        continue;
                    }
                }
            }
            let tick = self.next;
            let data = self.pending.remove(&tick).unwrap_or_default();
            let Some(measurement) = data.measurement else {
                // The plan said it is there; a record unreadable now ends the span.
                self.stats.unstarted.push((
                    self.span,
                    format!("the measurement of tick {tick} is unreadable"),
                ));
                self.drop_span();
                continue;
            };
            if let Err(e) = self.step(tick, &measurement, &data) {
                self.error = Some(e);
                return;
            }
            self.next += 1;
            self.done_ticks += 1;
            (self.run.progress)(self.done_ticks);
        }
    }

    /// Gives up the rest of the current span.
    fn drop_span(&mut self) {
        let span = &self.run.spans[self.span];
        self.pending.retain(|&t, _| t > span.last);
        self.next = span.last + 1;
        self.retire_replayer();
    }

    /// Ends the span's replayer, keeping what it noticed.
    fn retire_replayer(&mut self) {
        if let Some(r) = self.replayer.take() {
            for (name, recorded, found) in r.other_builds {
                let line = format!("{name}: recorded {recorded}, found {found}");
                if !self.stats.other_builds.contains(&line) {
                    self.stats.other_builds.push(line);
                }
            }
        }
    }

    fn step(&mut self, tick: u64, m: &Measurement, data: &TickData) -> Result<(), ReplayError> {
        let replayer = self.replayer.as_mut().expect("made above");
        let mut forced = None;
        if self.run.enact {
            for swap in self.run.plan.swaps.iter().filter(|s| s.tick == tick) {
                replayer.offer_swap(&swap.law, swap.generation)?;
                self.stats.swaps += 1;
            }
            forced = self
                .run
                .plan
                .faults
                .iter()
                .find(|f| f.tick == tick)
                .and_then(|f| crate::engine::timing_fault(&f.kind, f.generation));
            self.stats.timing_faults += u64::from(forced.is_some());
        }
        let (estimate, command) = replayer.step(m, forced);
        self.stats.ticks_per_span[self.span] += 1;
        let flow = self.run.visitor.tick(Ticked {
            tick,
            measurement: m,
            estimate: &estimate,
            command: &command,
            recorded_estimate: data.estimate.as_ref(),
            recorded_command: data.command.as_ref(),
        })?;
        if flow == Flow::Stop {
            self.stats.stopped = true;
        }
        Ok(())
    }
}
