//! The recorder's writing side: takes what the reader thread copied, notes what is
//! missing per topic ([`super::gaps`]) and writes messages, gap records and metadata into
//! MCAP segments ([`super::segments`]). Every segment opens with the recorder's own
//! metadata and the start events seen so far (as metadata too), so that each file says
//! on its own what produced it.

use super::gaps::TickFollower;
use super::segments::Segments;
use super::taps::{topic_index, Behind, Tapped};
use anyhow::{Context, Result};
use serde::Serialize;
use skyloop_recording::{
    event_topic, Gap, MessageEncoding, Recordable, RecordingWriter, WriterOptions,
};
use skyloop_shared_types::messages::{
    EventSource, ServiceEvent, ServiceEventKind, StartedInfo, Topic,
};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::AtomicU32;
use std::sync::Arc;

/// Gap records listed in the summary (later ones are counted).
const MAX_LISTED_GAPS: usize = 64;

/// What one topic's recording holds.
#[derive(Debug, Clone, Default, Serialize)]
pub struct TopicCounts {
    /// Messages recorded.
    pub recorded: u64,
    /// Ticks known to be missing (gaps).
    pub missing_ticks: u64,
    /// Messages the recorder dropped because it fell behind.
    pub dropped: u64,
    /// First tick recorded.
    pub first_tick: Option<u64>,
    /// Last tick recorded.
    pub last_tick: Option<u64>,
}

/// A gap as the summary lists it.
#[derive(Debug, Clone, Serialize)]
pub struct GapEntry {
    /// MCAP topic.
    pub topic: String,
    /// First tick missing.
    pub first_tick: u64,
    /// Last tick missing.
    pub last_tick: u64,
    /// Why.
    pub reason: String,
}

/// The writer's account of a recording.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SinkReport {
    /// Per MCAP topic.
    pub topics: BTreeMap<String, TopicCounts>,
    /// Events recorded, per source.
    pub events: BTreeMap<String, u64>,
    /// Gap records written.
    pub gaps: u64,
    /// The first [`MAX_LISTED_GAPS`] of them.
    pub gap_list: Vec<GapEntry>,
    /// Files written, oldest first (those the disk budget removed are not listed).
    pub files: Vec<PathBuf>,
    /// Files removed to keep within the disk budget.
    pub removed_files: Vec<PathBuf>,
    /// Bytes of the files listed.
    pub bytes: u64,
}

/// The writer thread's state.
pub struct Sink {
    segments: Segments,
    writer: Option<RecordingWriter>,
    base_metadata: BTreeMap<String, String>,
    started: BTreeMap<EventSource, BTreeMap<String, String>>,
    followers: [TickFollower; 4],
    event_sequence: BTreeMap<EventSource, (u32, u64)>,
    report: SinkReport,
    /// The number of the segment being written, for the `STATUS=` line.
    segment: Arc<AtomicU32>,
    /// How the segments are written.
    options: WriterOptions,
}

impl Sink {
    /// Writes into `segments`; every segment starts with `base_metadata` (name
    /// `skyloop`).
    /// `segment` follows the number of the segment being written.
    pub fn new(
        segments: Segments,
        base_metadata: BTreeMap<String, String>,
        segment: Arc<AtomicU32>,
    ) -> Self {
        Self {
            segments,
            writer: None,
            base_metadata,
            started: BTreeMap::new(),
            followers: Default::default(),
            event_sequence: BTreeMap::new(),
            report: SinkReport::default(),
            segment,
            options: WriterOptions::default(),
        }
    }

    /// Writes the segments in `encoding` (default: [`WriterOptions::default`]'s).
    pub fn with_encoding(mut self, encoding: MessageEncoding) -> Self {
        self.options.encoding = encoding;
        self
    }

    /// The open segment (opened, with its metadata, on first use or after a rotation).
    fn writer(&mut self) -> Result<&mut RecordingWriter> {
        if self.writer.is_none() {
            let path = self.segments.next_path();
            self.segment
                .store(self.segments.index(), std::sync::atomic::Ordering::Relaxed);
            let mut w = RecordingWriter::create_with(&path, "skyloop", self.options)
                .with_context(|| format!("cannot create the recording {}", path.display()))?;
            let mut base = self.base_metadata.clone();
            base.insert("segment".into(), self.segments.index().to_string());
            w.write_metadata("skyloop", &base)?;
            for (source, entries) in &self.started {
                w.write_metadata(&format!("started/{}", source.name()), entries)?;
            }
            self.writer = Some(w);
        }
        Ok(self.writer.as_mut().expect("opened above"))
    }

    /// Bytes of the open segment so far.
    pub fn segment_bytes(&self) -> u64 {
        self.writer
            .as_ref()
            .map_or(0, RecordingWriter::bytes_written)
    }

    /// Closes the open segment if its size or age asks for it.
    pub fn rotate_if_due(&mut self) -> Result<()> {
        if self.writer.is_some() && self.segments.due(self.segment_bytes()) {
            self.close_segment()?;
        }
        Ok(())
    }

    fn close_segment(&mut self) -> Result<()> {
        if let Some(w) = self.writer.take() {
            let path = self.segments.current_path();
            w.finish()
                .with_context(|| format!("cannot finish the recording {}", path.display()))?;
            self.report.files.push(path);
            let removed = self.segments.enforce_budget(&self.report.files)?;
            self.report.files.retain(|f| !removed.contains(f));
            self.report.removed_files.extend(removed);
        }
        Ok(())
    }

    /// Records one message.
    pub fn take(&mut self, tapped: Tapped, behind: &Behind) -> Result<()> {
        match tapped {
            Tapped::Measurement(m, t) => self.data(Topic::Measurement, &m, t, behind),
            Tapped::Truth(m, t) => self.data(Topic::Truth, &m, t, behind),
            Tapped::Estimate(m, t) => self.data(Topic::Estimate, &m, t, behind),
            Tapped::Command(m, t) => self.data(Topic::Command, &m, t, behind),
            Tapped::Event(source, e, t) => self.event(source, &e, t),
        }
    }

    fn data<M: Recordable>(
        &mut self,
        topic: Topic,
        message: &M,
        log_time_ns: u64,
        behind: &Behind,
    ) -> Result<()> {
        let tick = message.tick();
        let i = topic_index(topic);
        let missing = self.followers[i].take(tick, behind.take(topic));
        let counts = self.report.topics.entry(M::TOPIC.to_string()).or_default();
        counts.recorded += 1;
        counts.first_tick.get_or_insert(tick);
        counts.last_tick = Some(tick);
        counts.missing_ticks = self.followers[i].missing;
        if let Some(m) = missing {
            self.gap(
                Gap {
                    topic: M::TOPIC.to_string(),
                    first_tick: m.first_tick,
                    last_tick: m.last_tick,
                    reason: m.reason,
                },
                log_time_ns,
            )?;
        }
        self.writer()?.write(message, log_time_ns)?;
        Ok(())
    }

    fn gap(&mut self, gap: Gap, log_time_ns: u64) -> Result<()> {
        self.report.gaps += 1;
        if self.report.gap_list.len() < MAX_LISTED_GAPS {
            self.report.gap_list.push(GapEntry {
                topic: gap.topic.clone(),
                first_tick: gap.first_tick,
                last_tick: gap.last_tick,
                reason: gap.reason.clone(),
            });
        }
        self.writer()?.write_gap(&gap, log_time_ns)?;
        Ok(())
    }

    fn event(&mut self, source: EventSource, e: &ServiceEvent, log_time_ns: u64) -> Result<()> {
        let topic = event_topic(source);
        *self
            .report
            .events
            .entry(source.name().to_string())
            .or_default() += 1;
        // Events carry a per-writer sequence: a jump is a gap, a new writer starts at 0.
        let expected = self.event_sequence.get(&source).copied();
        if let Some((pid, next)) = expected {
            if pid == e.pid && e.sequence > next {
                self.gap(
                    Gap {
                        topic: topic.clone(),
                        first_tick: next,
                        last_tick: e.sequence - 1,
                        reason: format!(
                            "events {next}..={} of PID {pid} not received (the gap's ticks \
                             are event sequence numbers)",
                            e.sequence - 1
                        ),
                    },
                    log_time_ns,
                )?;
            }
        }
        self.event_sequence.insert(source, (e.pid, e.sequence + 1));
        if e.kind == ServiceEventKind::Started {
            let entries = started_metadata(e);
            if let Some(w) = self.writer.as_mut() {
                w.write_metadata(&format!("started/{}", source.name()), &entries)?;
            }
            self.started.insert(source, entries);
            // A segment opened after this writes it as part of its header (above).
        }
        self.writer()?.write_on(&topic, e, log_time_ns)?;
        Ok(())
    }

    /// Closes the last segment; the report of the whole recording.
    pub fn finish(mut self, behind: &Behind) -> Result<SinkReport> {
        for topic in [
            Topic::Measurement,
            Topic::Truth,
            Topic::Estimate,
            Topic::Command,
        ] {
            let dropped =
                behind.dropped[topic_index(topic)].load(std::sync::atomic::Ordering::Relaxed);
            if dropped > 0 {
                let name = format!("/{}", topic.name());
                self.report.topics.entry(name).or_default().dropped = dropped;
            }
        }
        let summary = self.summary_metadata();
        self.writer()?.write_metadata("recording", &summary)?;
        self.close_segment()?;
        self.report.bytes = self
            .report
            .files
            .iter()
            .filter_map(|f| std::fs::metadata(f).ok())
            .map(|m| m.len())
            .sum();
        Ok(self.report)
    }

    /// The `recording` metadata the last segment ends with: the counts per topic.
    fn summary_metadata(&self) -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        for (topic, c) in &self.report.topics {
            let t = topic.trim_start_matches('/');
            out.insert(format!("{t}.recorded"), c.recorded.to_string());
            out.insert(format!("{t}.missing_ticks"), c.missing_ticks.to_string());
            out.insert(format!("{t}.dropped"), c.dropped.to_string());
            if let (Some(a), Some(b)) = (c.first_tick, c.last_tick) {
                out.insert(format!("{t}.ticks"), format!("{a}..={b}"));
            }
        }
        out.insert("gaps".into(), self.report.gaps.to_string());
        out
    }
}

/// A start event as metadata: `pid`, `version`, `config.<name>` (RON), `option.<name>`.
fn started_metadata(e: &ServiceEvent) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    out.insert("pid".into(), e.pid.to_string());
    let text = e.text.as_str().unwrap_or("");
    match serde_json::from_str::<StartedInfo>(text) {
        Ok(info) => {
            out.insert("service".into(), info.service);
            out.insert("version".into(), info.version);
            for (k, v) in info.configs {
                out.insert(format!("config.{k}"), v);
            }
            for (k, v) in info.options {
                out.insert(format!("option.{k}"), v);
            }
        }
        Err(err) => {
            out.insert("unreadable".into(), format!("{err}"));
        }
    }
    out
}
