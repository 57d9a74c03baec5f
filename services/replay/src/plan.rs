//! The replay's first pass: [`ReplayPlan::scan`] reads a recording's series once,
//! decoding only the events (the messages of every tick are known by their topic and
//! their MCAP sequence, which is the tick), and works out where a replay can start — tick
//! 0 of a run recorded from its beginning, or a keyframe — and where a running replay
//! must stop: a tick without its measurement (a gap, a damaged chunk, ticks before the
//! recording began), a restarted observer or controller, a damaged part of a file (it
//! may have held a law swap), the end of the plant's run. [`ReplayPlan::spans`] turns
//! that into the spans to replay for a requested range of ticks, each with its start,
//! and the reasons for every recorded tick left out.
//!
//! What the plan keeps grows with the number of holes, swaps and keyframes, not with the
//! recording's length.

use crate::engine::LawSpec;
use crate::source::{Flow, Item};
use crate::tick_ranges::TickRanges;
use crate::{ReplayError, Series};
use skyloop_recording::{event_topic, Gap, Recordable, RecordedMessage, GAP_TOPIC};
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, LawTookOverInfo, Measurement, ServiceEvent, ServiceEventKind,
    StartedInfo, TakeOverCause,
};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The topic of the observer's keyframes.
pub const OBSERVER_KEYFRAME_TOPIC: &str = "/keyframe/observer";
/// The topic of the controller's keyframes.
pub const CONTROLLER_KEYFRAME_TOPIC: &str = "/keyframe/controller";

/// Ticks by which a later message may come before an earlier one in file order (the
/// recorder's readers of different topics are not in step); a measurement tick further
/// back than this is a new run of the plant.
pub const REORDER_WINDOW_TICKS: u64 = 4096;

/// A swap the controller installed at `tick`.
#[derive(Debug, Clone)]
pub struct Swap {
    /// First tick the new law computed.
    pub tick: u64,
    /// Its generation.
    pub generation: u64,
    /// The law.
    pub law: LawSpec,
}

/// A fault the controller reported at `tick`.
#[derive(Debug, Clone)]
pub struct Fault {
    /// Tick of the fault.
    pub tick: u64,
    /// Generation of the faulty law.
    pub generation: u64,
    /// Its kind (`overrun`, `non-finite`, …).
    pub kind: String,
}

/// A service's start, as the recording has it (an event, or a segment's metadata).
#[derive(Debug, Clone)]
pub struct Start {
    /// What it ran.
    pub info: StartedInfo,
    /// Its process.
    pub pid: u32,
    /// The first measurement tick recorded after it was seen (it holds from there).
    pub from_tick: u64,
}

/// Something a running replay cannot cross: ticks `first..=last` (a replay stops before
/// `first` and starts again from a keyframe at or after `last`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    /// First tick affected.
    pub first: u64,
    /// Last tick affected.
    pub last: u64,
    /// Why.
    pub reason: String,
}

/// Where a replay span begins.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpanStart {
    /// Tick 0 of the run, from the services' start configurations.
    Fresh,
    /// The state after tick `k`, from the keyframes of tick `k` (the span's first tick
    /// is `k + 1`).
    Keyframe(u64),
}

/// Ticks `first..=last` replayed from `start`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Span {
    /// How the observer and the controller get their state.
    pub start: SpanStart,
    /// First tick replayed.
    pub first: u64,
    /// Last tick replayed.
    pub last: u64,
}

/// The recorded ticks a replay of a range leaves out, and why.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Uncovered {
    /// First tick.
    pub first_tick: u64,
    /// Last tick.
    pub last_tick: u64,
    /// Recorded ticks (ticks with a measurement) among them.
    pub recorded_ticks: u64,
    /// Why they are not replayed.
    pub reason: String,
}

/// What the first pass found.
#[derive(Debug, Default)]
pub struct ReplayPlan {
    /// The files, in tick order.
    pub files: Vec<PathBuf>,
    /// Ticks with a measurement (of the first run of the plant in the recording).
    pub measurements: TickRanges,
    /// Ticks with an estimate.
    pub estimates: TickRanges,
    /// Ticks with a command.
    pub commands: TickRanges,
    /// Ticks with both keyframes (observer and controller).
    pub keyframes: BTreeSet<u64>,
    /// The observer's starts, in order.
    pub observer_starts: Vec<Start>,
    /// The controller's starts, in order.
    pub controller_starts: Vec<Start>,
    /// The law the controller started with (at tick 0).
    pub initial_law: Option<LawSpec>,
    /// Swaps, in tick order.
    pub swaps: Vec<Swap>,
    /// Faults, in tick order.
    pub faults: Vec<Fault>,
    /// The recorder's gap records.
    pub gaps: Vec<Gap>,
    /// What a running replay cannot cross.
    pub blocks: Vec<Block>,
    /// Notes on the recording (records skipped, the plant's restart), for the report.
    pub notes: Vec<String>,
    /// The damaged parts of the files: what they held is lost, so no replay of the
    /// recording is complete.
    pub damage: Vec<String>,
    /// Records that could not be decoded (skipped), by topic.
    pub unreadable_records: BTreeMap<String, u64>,
}

/// Scanning state across the files of a series.
struct Scan {
    plan: ReplayPlan,
    observer_keyframes: BTreeSet<u64>,
    controller_keyframes: BTreeSet<u64>,
    /// The last measurement tick seen, in file order.
    last_measurement: Option<u64>,
    /// A damage waiting for the next measurement to know the ticks it cost.
    pending_damage: Vec<String>,
    /// The plant's run ended (its ticks went back): the rest is ignored.
    run_ended: bool,
    /// The file being read.
    file: PathBuf,
    /// Restarts: the index of their block, of their start, and whether the observer.
    restarts: Vec<(usize, usize, bool)>,
    /// The topic names of the events.
    observer_events: String,
    controller_events: String,
    laws_events: String,
}

/// The tick of a message: its MCAP sequence (the tick as u32, wrapping), widened to the
/// tick nearest `near`.
pub fn tick_of(sequence: u32, near: Option<u64>) -> u64 {
    let Some(near) = near else {
        return u64::from(sequence);
    };
    let high = near & !0xffff_ffff;
    let candidates = [
        high.wrapping_sub(1 << 32) | u64::from(sequence),
        high | u64::from(sequence),
        high.wrapping_add(1 << 32) | u64::from(sequence),
    ];
    candidates
        .into_iter()
        .min_by_key(|c| c.abs_diff(near))
        .unwrap_or(u64::from(sequence))
}

impl ReplayPlan {
    /// Reads `series` once and plans.
    pub fn scan(series: &Series) -> Result<Self, ReplayError> {
        let mut scan = Scan {
            plan: ReplayPlan::default(),
            observer_keyframes: BTreeSet::new(),
            controller_keyframes: BTreeSet::new(),
            last_measurement: None,
            pending_damage: Vec::new(),
            run_ended: false,
            restarts: Vec::new(),
            file: PathBuf::new(),
            observer_events: event_topic(EventSource::Observer),
            controller_events: event_topic(EventSource::Controller),
            laws_events: event_topic(EventSource::Laws),
        };
        let order = file_order(series)?;
        for &index in &order {
            let file = series.files[index].clone();
            scan.plan.files.push(file.clone());
            series.visit(index, &mut |item| scan.item(&file, item))?;
            if scan.run_ended {
                break;
            }
        }
        scan.finish()
    }

    /// The observer's start in force at `tick`.
    pub fn observer_at(&self, tick: u64) -> Option<&Start> {
        start_at(&self.observer_starts, tick)
    }

    /// The controller's start in force at `tick`.
    pub fn controller_at(&self, tick: u64) -> Option<&Start> {
        start_at(&self.controller_starts, tick)
    }

    /// The tick period the observer ran with, s (from its recorded vehicle).
    pub fn tick_period_s(&self) -> Result<f64, ReplayError> {
        let start = self.observer_starts.first().ok_or_else(|| {
            ReplayError::Missing("the observer's start is not in the recording".into())
        })?;
        let text = start.info.configs.get("vehicle").ok_or_else(|| {
            ReplayError::Missing("the observer's start has no `vehicle` configuration".into())
        })?;
        let vehicle = crate::engine::parse_config::<skyloop_shared_types::config::VehicleConfig>(
            text,
            "recording:observer/vehicle",
        )?;
        Ok(vehicle.tick_period_s)
    }

    /// The tick of recorded time `s` seconds.
    pub fn tick_at(&self, s: f64) -> Result<u64, ReplayError> {
        Ok((s / self.tick_period_s()?).round() as u64)
    }

    /// Whether a replay can start fresh at tick 0.
    fn fresh_start(&self) -> bool {
        self.measurements.contains(0)
            && self.observer_at(0).is_some()
            && self.controller_at(0).is_some()
            && self.initial_law.is_some()
    }

    /// The first block that touches `a..=b`.
    fn first_block_within(&self, a: u64, b: u64) -> Option<&Block> {
        self.blocks
            .iter()
            .filter(|x| x.last >= a && x.first <= b)
            .min_by_key(|x| x.first)
    }

    /// The latest start from which tick `t` can be reached without crossing a block.
    fn start_reaching(&self, t: u64) -> Option<SpanStart> {
        let clear = |from: u64| self.first_block_within(from, t).is_none();
        let keyframe = self
            .keyframes
            .range(..t)
            .next_back()
            .copied()
            .filter(|&k| clear(k + 1));
        match keyframe {
            Some(k) => Some(SpanStart::Keyframe(k)),
            None if self.fresh_start() && clear(0) => Some(SpanStart::Fresh),
            None => None,
        }
    }

    /// The spans that replay the recorded ticks of `from..=to` (clipped to the
    /// recording), and the recorded ticks they leave out, with why.
    pub fn spans(&self, from: u64, to: u64) -> (Vec<Span>, Vec<Uncovered>) {
        let (Some(first), Some(last)) = (self.measurements.first(), self.measurements.last())
        else {
            return (Vec::new(), Vec::new());
        };
        let (from, to) = (from.max(first), to.min(last));
        let mut spans = Vec::new();
        let mut uncovered = Vec::new();
        let mut cursor = from;
        while cursor <= to {
            let (start, begin) = match self.start_reaching(cursor) {
                // From a start before `cursor`: the ticks between warm the replay up.
                Some(SpanStart::Fresh) => (SpanStart::Fresh, 0),
                Some(SpanStart::Keyframe(k)) => (SpanStart::Keyframe(k), k + 1),
                None => {
                    // No start reaches `cursor`: the next keyframe after it does.
                    // The first keyframe after `cursor` whose next tick is no block's.
                    let next = self
                        .keyframes
                        .range(cursor..to)
                        .copied()
                        .find(|&k| self.first_block_within(k + 1, k + 1).is_none());
                    let reason = self.why_not_reached(cursor);
                    match next {
                        Some(k) => {
                            self.note_uncovered(&mut uncovered, cursor, k, reason);
                            (SpanStart::Keyframe(k), k + 1)
                        }
                        None => {
                            self.note_uncovered(&mut uncovered, cursor, to, reason);
                            break;
                        }
                    }
                }
            };
            if begin > to {
                break;
            }
            // The span runs until the next block.
            let end = match self.first_block_within(begin, to) {
                Some(b) if b.first > begin => b.first - 1,
                Some(b) => {
                    // The block is at `begin` itself: nothing to replay before it.
                    let resume = b.last.saturating_add(1).max(begin + 1);
                    let reason = b.reason.clone();
                    self.note_uncovered(&mut uncovered, begin, (resume - 1).min(to), reason);
                    cursor = resume;
                    continue;
                }
                None => to,
            };
            spans.push(Span {
                start,
                first: begin,
                last: end,
            });
            cursor = end + 1;
        }
        (spans, uncovered)
    }

    /// Why no start reaches `tick`.
    fn why_not_reached(&self, tick: u64) -> String {
        let block = self
            .blocks
            .iter()
            .filter(|b| b.first <= tick)
            .max_by_key(|b| b.first);
        match block {
            Some(b) => format!(
                "{}, and no keyframe between it and tick {tick} to start again from",
                b.reason
            ),
            None if !self.fresh_start() => {
                let mut missing = Vec::new();
                if !self.measurements.contains(0) {
                    missing.push(format!(
                        "the recording starts at tick {} (not at tick 0)",
                        self.measurements.first().unwrap_or(0)
                    ));
                }
                if self.observer_at(0).is_none() {
                    missing.push("the observer's start is not in the recording".into());
                }
                if self.controller_at(0).is_none() {
                    missing.push("the controller's start is not in the recording".into());
                }
                if self.initial_law.is_none() && self.measurements.contains(0) {
                    missing.push("the law the controller started with is not recorded".into());
                }
                format!(
                    "{}, and no keyframe before tick {tick} to start from",
                    missing.join("; ")
                )
            }
            None => format!("no keyframe before tick {tick} to start from"),
        }
    }

    fn note_uncovered(&self, out: &mut Vec<Uncovered>, a: u64, b: u64, reason: String) {
        let recorded = self.measurements.count_within(a, b);
        if recorded == 0 && a > b {
            return;
        }
        out.push(Uncovered {
            first_tick: a,
            last_tick: b,
            recorded_ticks: recorded,
            reason,
        });
    }
}

fn start_at(starts: &[Start], tick: u64) -> Option<&Start> {
    starts.iter().rfind(|s| s.from_tick <= tick)
}

/// The order of the series' files by their first measurement tick (a directory's are in
/// name order already; files given one by one may not be). Two files that overlap in
/// ticks are refused: they are two recordings of one run, or of two runs.
fn file_order(series: &Series) -> Result<Vec<usize>, ReplayError> {
    if series.files.len() == 1 {
        return Ok(vec![0]);
    }
    let mut extents = Vec::new();
    for index in 0..series.files.len() {
        let mut near = None;
        let mut extent: Option<(u64, u64)> = None;
        series.visit(index, &mut |item| {
            if let Item::Message(m) = item {
                if m.topic == Measurement::TOPIC {
                    let t = tick_of(m.sequence, near);
                    near = Some(t);
                    extent = Some(extent.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
                }
            }
            Flow::More
        })?;
        extents.push((extent, index));
    }
    extents.sort_by_key(|(e, i)| (e.map_or(u64::MAX, |e| e.0), *i));
    for w in extents.windows(2) {
        if let ((Some(a), ia), (Some(b), ib)) = (w[0], w[1]) {
            if b.0 <= a.1 {
                return Err(ReplayError::Source {
                    path: series.files[ib].clone(),
                    detail: format!(
                        "overlaps {} in ticks ({}..={} and {}..={}): not segments of one recording",
                        series.files[ia].display(),
                        a.0,
                        a.1,
                        b.0,
                        b.1
                    ),
                });
            }
        }
    }
    Ok(extents.into_iter().map(|(_, i)| i).collect())
}

/// A start event's text as a [`StartedInfo`].
fn started_info(e: &ServiceEvent) -> Result<StartedInfo, String> {
    let text = e.text.as_str().map_err(|err| err.to_string())?;
    serde_json::from_str(text).map_err(|err| err.to_string())
}

/// A segment's `started/<source>` metadata as a [`StartedInfo`] and its PID.
fn started_from_metadata(entries: &BTreeMap<String, String>) -> Option<(StartedInfo, u32)> {
    let pid = entries.get("pid")?.parse().ok()?;
    let mut info = StartedInfo {
        service: entries.get("service")?.clone(),
        version: entries.get("version").cloned().unwrap_or_default(),
        ..StartedInfo::default()
    };
    for (k, v) in entries {
        if let Some(name) = k.strip_prefix("config.") {
            info.configs.insert(name.to_string(), v.clone());
        } else if let Some(name) = k.strip_prefix("option.") {
            info.options.insert(name.to_string(), v.clone());
        }
    }
    Some((info, pid))
}

impl Scan {
    fn next_tick(&self) -> u64 {
        self.last_measurement.map_or(0, |t| t + 1)
    }

    fn item(&mut self, file: &Path, item: Item) -> Flow {
        if self.run_ended {
            return Flow::Stop;
        }
        self.file = file.to_path_buf();
        match item {
            Item::Metadata(name, entries) => {
                let source = match name.as_str() {
                    "started/observer" => Some(true),
                    "started/controller" => Some(false),
                    _ => None,
                };
                if let (Some(is_observer), Some((info, pid))) =
                    (source, started_from_metadata(&entries))
                {
                    self.started(is_observer, info, pid, file);
                }
            }
            Item::Damage(d) => {
                let what = format!(
                    "{} is damaged at byte {}: {}",
                    file.display(),
                    d.offset,
                    d.detail
                );
                self.plan.damage.push(what.clone());
                self.pending_damage.push(what);
            }
            Item::Message(m) => self.message(file, &m),
        }
        if self.run_ended {
            Flow::Stop
        } else {
            Flow::More
        }
    }

    fn started(&mut self, is_observer: bool, info: StartedInfo, pid: u32, file: &Path) {
        let from_tick = self.next_tick();
        let starts = if is_observer {
            &mut self.plan.observer_starts
        } else {
            &mut self.plan.controller_starts
        };
        match starts.last() {
            Some(last) if last.pid == pid => {}
            // A restart before the first measurement is no restart of the run.
            Some(_) if self.last_measurement.is_none() => {
                starts.pop();
                starts.push(Start {
                    info,
                    pid,
                    from_tick: 0,
                });
            }
            Some(last) => {
                let what = format!(
                    "the {} restarted (PID {} → {pid}, seen in {})",
                    info.service,
                    last.pid,
                    file.display()
                );
                starts.push(Start {
                    info,
                    pid,
                    from_tick,
                });
                let start = starts.len() - 1;
                // It began afresh before it announced itself: where its output resumed
                // after the outage, worked out when the scan is done.
                self.plan.blocks.push(Block {
                    first: from_tick,
                    last: from_tick,
                    reason: what,
                });
                let index = self.plan.blocks.len() - 1;
                self.restarts.push((index, start, is_observer));
            }
            // The first start holds from the beginning: its event may come after the
            // first measurements (another reader thread of the recorder).
            None => starts.push(Start {
                info,
                pid,
                from_tick: 0,
            }),
        }
    }

    fn unreadable(&mut self, m: &RecordedMessage, tick: Option<u64>, detail: &str) {
        *self
            .plan
            .unreadable_records
            .entry(m.topic.clone())
            .or_default() += 1;
        let at = tick.map_or(String::new(), |t| format!(" of tick {t}"));
        self.plan.notes.push(format!(
            "a record on {}{at} (in the chunk at byte {} of {}) is unreadable and was \
             skipped: {detail}",
            m.topic,
            m.chunk_offset,
            self.file.display()
        ));
    }

    fn message(&mut self, file: &Path, m: &RecordedMessage) {
        let topic = m.topic.as_str();
        let near = self.last_measurement;
        if topic == Measurement::TOPIC {
            let tick = tick_of(m.sequence, near);
            if let Some(last) = self.last_measurement {
                if tick + REORDER_WINDOW_TICKS < last {
                    self.plan.notes.push(format!(
                        "the plant restarted in {} (ticks went back from {last} to {tick}): \
                         what follows is another run, not replayed",
                        file.display()
                    ));
                    self.run_ended = true;
                    return;
                }
            }
            if let Err(e) = m.decode::<Measurement>() {
                self.unreadable(m, Some(tick), &e.to_string());
                return;
            }
            if !self.pending_damage.is_empty() {
                let before = self.last_measurement;
                let first = before.map_or(0, |b| b + 1);
                let reason = std::mem::take(&mut self.pending_damage).join("; ");
                self.plan.blocks.push(Block {
                    first: first.min(tick),
                    last: tick.saturating_sub(1).max(first.min(tick)),
                    reason,
                });
            }
            self.plan.measurements.insert(tick);
            self.last_measurement = Some(self.last_measurement.map_or(tick, |l| l.max(tick)));
        } else if topic == Estimate::TOPIC {
            self.plan.estimates.insert(tick_of(m.sequence, near));
        } else if topic == Command::TOPIC {
            self.plan.commands.insert(tick_of(m.sequence, near));
        } else if topic == OBSERVER_KEYFRAME_TOPIC {
            self.observer_keyframes.insert(tick_of(m.sequence, near));
        } else if topic == CONTROLLER_KEYFRAME_TOPIC {
            self.controller_keyframes.insert(tick_of(m.sequence, near));
        } else if topic == GAP_TOPIC {
            match serde_json::from_slice::<Gap>(&m.data) {
                Ok(g) => self.plan.gaps.push(g),
                Err(e) => self.unreadable(m, None, &e.to_string()),
            }
        } else if topic == self.observer_events || topic == self.controller_events {
            let is_observer = topic == self.observer_events;
            let e = match m.decode::<ServiceEvent>() {
                Ok(e) => e,
                Err(e) => {
                    self.unreadable(m, None, &e.to_string());
                    return;
                }
            };
            if e.kind != ServiceEventKind::Started {
                return;
            }
            match started_info(&e) {
                Ok(info) => self.started(is_observer, info, e.pid, file),
                Err(detail) => self.unreadable(m, None, &format!("start event: {detail}")),
            }
        } else if topic == self.laws_events {
            self.law_event(m);
        }
    }

    fn law_event(&mut self, m: &RecordedMessage) {
        let e = match m.decode::<ServiceEvent>() {
            Ok(e) => e,
            Err(err) => {
                // It may have been a swap: a replay must not cross it.
                let at = self.next_tick();
                self.unreadable(m, None, &err.to_string());
                self.plan.blocks.push(Block {
                    first: at,
                    last: at,
                    reason: format!("an unreadable law event near tick {at} (a swap?)"),
                });
                return;
            }
        };
        match e.kind {
            ServiceEventKind::LawTookOver => {
                let info: LawTookOverInfo =
                    match serde_json::from_str(e.text.as_str().unwrap_or("")) {
                        Ok(i) => i,
                        Err(err) => {
                            self.unreadable(m, Some(e.tick), &format!("take-over: {err}"));
                            self.plan.blocks.push(Block {
                                first: e.tick,
                                last: e.tick,
                                reason: format!(
                                    "the law that took over at tick {} is unreadable",
                                    e.tick
                                ),
                            });
                            return;
                        }
                    };
                // An FMU law is known by its model name, which no directory lookup
                // finds: it is made again from its file, when that exists.
                let fmu_file = info
                    .plugin
                    .as_deref()
                    .filter(|p| p.ends_with(".fmu") && Path::new(p).is_file())
                    .map(str::to_string);
                let law = LawSpec {
                    name: fmu_file.unwrap_or_else(|| e.law.as_str().unwrap_or("").to_string()),
                    sha256: info.sha256,
                    params_ron: info.params_ron,
                    params_origin: info.params_origin,
                };
                match e.cause {
                    TakeOverCause::Start if self.plan.initial_law.is_none() => {
                        self.plan.initial_law = Some(law)
                    }
                    TakeOverCause::Swap => self.plan.swaps.push(Swap {
                        tick: e.tick,
                        generation: e.generation,
                        law,
                    }),
                    _ => {}
                }
            }
            ServiceEventKind::LawFault => self.plan.faults.push(Fault {
                tick: e.tick,
                generation: e.generation,
                kind: e.text.as_str().unwrap_or("").to_string(),
            }),
            _ => {}
        }
    }

    fn finish(mut self) -> Result<ReplayPlan, ReplayError> {
        let mut plan = self.plan;
        if !self.pending_damage.is_empty() {
            let at = self.last_measurement.map_or(0, |t| t + 1);
            plan.blocks.push(Block {
                first: at,
                last: at,
                reason: std::mem::take(&mut self.pending_damage).join("; "),
            });
        }
        // A restarted service began where its output resumed after its outage: the last
        // hole in its ticks before it announced itself.
        for (index, start, is_observer) in self.restarts {
            let seen_at = plan.blocks[index].first;
            let ticks = if is_observer {
                &plan.estimates
            } else {
                &plan.commands
            };
            let resumed = ticks
                .ranges()
                .windows(2)
                .map(|w| w[1].0)
                .rfind(|&t| t <= seen_at + REORDER_WINDOW_TICKS)
                .unwrap_or(seen_at);
            if is_observer {
                plan.observer_starts[start].from_tick = resumed;
            } else {
                plan.controller_starts[start].from_tick = resumed;
            }
            let block = &mut plan.blocks[index];
            block.reason = format!("{}; it began afresh at tick {resumed}", block.reason);
            block.first = resumed;
            block.last = resumed;
        }
        // Ticks without a measurement inside the recording.
        if let (Some(a), Some(b)) = (plan.measurements.first(), plan.measurements.last()) {
            for (x, y) in plan.measurements.holes_within(a, b) {
                let gap = plan
                    .gaps
                    .iter()
                    .find(|g| {
                        g.topic == Measurement::TOPIC && g.first_tick <= y && g.last_tick >= x
                    })
                    .map_or(String::new(), |g| format!(" ({})", g.reason));
                plan.blocks.push(Block {
                    first: x,
                    last: y,
                    reason: format!("ticks {x}..={y} have no measurement{gap}"),
                });
            }
        }
        plan.blocks.sort_by_key(|b| (b.first, b.last));
        plan.swaps.sort_by_key(|s| s.tick);
        plan.faults.sort_by_key(|f| f.tick);
        plan.keyframes = self
            .observer_keyframes
            .intersection(&self.controller_keyframes)
            .copied()
            .collect();
        // A recording (a later segment) that starts at a keyframe tick k holds tick k as
        // the context of its keyframe: it is replayed from k + 1, and tick k belongs to
        // the segment before, which replays it.
        if let Some(first) = plan.measurements.first() {
            if first > 0 && plan.keyframes.contains(&first) {
                plan.measurements.remove_first();
                plan.notes.push(format!(
                    "the recording starts at keyframe tick {first}: it replays from tick {} \
                     (tick {first} is its keyframe's, replayed with the recording before it)",
                    first + 1
                ));
            }
        }
        Ok(plan)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start(from_tick: u64) -> Start {
        Start {
            info: StartedInfo::default(),
            pid: 1,
            from_tick,
        }
    }

    /// A plan of a recording with measurements at `ticks`, started at tick 0 unless the
    /// ticks say otherwise, with keyframes at `keyframes` and the holes as blocks.
    fn plan(ticks: &[(u64, u64)], keyframes: &[u64]) -> ReplayPlan {
        let mut p = ReplayPlan::default();
        for &(a, b) in ticks {
            for t in a..=b {
                p.measurements.insert(t);
            }
        }
        p.observer_starts.push(start(0));
        p.controller_starts.push(start(0));
        p.initial_law = Some(LawSpec {
            name: "passive".into(),
            sha256: None,
            params_ron: String::new(),
            params_origin: String::new(),
        });
        p.keyframes = keyframes.iter().copied().collect();
        let (a, b) = (
            p.measurements.first().unwrap(),
            p.measurements.last().unwrap(),
        );
        for (x, y) in p.measurements.holes_within(a, b) {
            p.blocks.push(Block {
                first: x,
                last: y,
                reason: format!("ticks {x}..={y} have no measurement"),
            });
        }
        p
    }

    #[test]
    fn a_whole_recording_is_one_span_from_tick_0() {
        for keyframes in [&[][..], &[0, 500][..]] {
            let p = plan(&[(0, 999)], keyframes);
            let (spans, uncovered) = p.spans(0, 999);
            assert_eq!(
                spans,
                vec![Span {
                    start: SpanStart::Fresh,
                    first: 0,
                    last: 999
                }],
                "keyframes {keyframes:?}"
            );
            assert!(uncovered.is_empty());
        }
    }

    #[test]
    fn a_gap_ends_a_span_and_the_next_keyframe_starts_the_next() {
        let p = plan(&[(0, 399), (450, 1999)], &[1000, 1500]);
        let (spans, uncovered) = p.spans(0, 1999);
        assert_eq!(spans.len(), 2, "{spans:?}");
        assert_eq!(
            (spans[0].start, spans[0].first, spans[0].last),
            (SpanStart::Fresh, 0, 399)
        );
        assert_eq!(
            (spans[1].start, spans[1].first, spans[1].last),
            (SpanStart::Keyframe(1000), 1001, 1999)
        );
        assert_eq!(uncovered.len(), 1, "{uncovered:?}");
        let u = &uncovered[0];
        assert_eq!((u.first_tick, u.last_tick), (400, 1000));
        assert_eq!(
            u.recorded_ticks,
            1000 - 450 + 1,
            "ticks 450..=1000 were recorded"
        );
        assert!(u.reason.contains("400..=449"), "{}", u.reason);
    }

    #[test]
    fn from_starts_at_the_nearest_keyframe_before_it() {
        let p = plan(&[(0, 29_999)], &[0, 10_000, 20_000]);
        let (spans, uncovered) = p.spans(15_000, 25_000);
        assert_eq!(
            spans,
            vec![Span {
                start: SpanStart::Keyframe(10_000),
                first: 10_001,
                last: 25_000
            }]
        );
        assert!(uncovered.is_empty());
    }

    #[test]
    fn a_recording_that_starts_late_replays_from_its_first_keyframe_and_says_so() {
        let p = plan(&[(5_000, 29_999)], &[10_000, 20_000]);
        let (spans, uncovered) = p.spans(0, u64::MAX);
        assert_eq!(spans[0].start, SpanStart::Keyframe(10_000));
        assert_eq!(spans[0].first, 10_001);
        assert_eq!(
            (uncovered[0].first_tick, uncovered[0].last_tick),
            (5_000, 10_000)
        );
        assert_eq!(uncovered[0].recorded_ticks, 5_001);
        assert!(
            uncovered[0].reason.contains("starts at tick 5000"),
            "{}",
            uncovered[0].reason
        );
    }

    #[test]
    fn nothing_after_a_block_without_a_later_keyframe_is_replayed() {
        let mut p = plan(&[(0, 2_999)], &[1_000]);
        p.blocks.push(Block {
            first: 2_000,
            last: 2_000,
            reason: "the controller restarted".into(),
        });
        let (spans, uncovered) = p.spans(0, 2_999);
        assert_eq!(spans.len(), 1);
        assert_eq!((spans[0].first, spans[0].last), (0, 1_999));
        assert_eq!(
            (uncovered[0].first_tick, uncovered[0].last_tick),
            (2_000, 2_999)
        );
        assert!(
            uncovered[0].reason.contains("restarted"),
            "{}",
            uncovered[0].reason
        );
        assert!(
            uncovered[0].reason.contains("no keyframe"),
            "{}",
            uncovered[0].reason
        );
    }

    #[test]
    fn a_tick_is_widened_from_its_32_bit_sequence_near_the_last_one() {
        assert_eq!(tick_of(5, None), 5);
        let near = (1u64 << 32) + 10;
        assert_eq!(tick_of(12, Some(near)), (1 << 32) + 12);
        assert_eq!(tick_of(u32::MAX, Some(near)), (1 << 32) - 1);
    }
}
