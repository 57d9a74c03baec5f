//! [`whatif`]: what another law or observer would have computed from the same recorded
//! measurements, written beside the recorded channels (`/whatif/estimate`,
//! `/whatif/command`) in a new recording, so that one Foxglove plot shows both. It is
//! open loop: the plant in the recording reacted to the recorded commands, not to these.
//! The recording is copied and the what-if channels written in one streaming pass.

use crate::drive::{drive, Drive, KeyframeMessages, TickVisitor, Ticked};
use crate::engine::{LawSpec, Replayer};
use crate::plan::{ReplayPlan, Span};
use crate::source::Flow;
use crate::{ReplayError, Series};
use skyloop_recording::{Gap, Recordable, RecordedMessage, RecordingError, RecordingWriter};
use skyloop_shared_types::config::ObserverKind;
use skyloop_shared_types::messages::{Command, Estimate, Measurement, ServiceEvent, Truth};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Topic of the what-if estimates.
pub const WHATIF_ESTIMATE: &str = "/whatif/estimate";
/// Topic of the what-if commands.
pub const WHATIF_COMMAND: &str = "/whatif/command";

/// What to replay instead of what was recorded.
#[derive(Debug, Clone)]
pub struct WhatIf {
    /// Another law, from the start of each span (`None`: the recorded ones).
    pub law: Option<LawSpec>,
    /// Another observer (`None`: the recorded one).
    pub observer: Option<ObserverKind>,
    /// The recording to write.
    pub out: PathBuf,
}

/// What a what-if replay did.
#[derive(Debug, Clone)]
pub struct WhatIfReport {
    /// Ticks replayed.
    pub ticks: u64,
    /// First and last tick replayed.
    pub first_tick: Option<u64>,
    /// Last tick replayed.
    pub last_tick: Option<u64>,
    /// Replayed commands that differ from the recorded ones.
    pub differing_commands: u64,
    /// Mean recorded current per damper (right-1, right-7, left-1, left-7), A.
    pub mean_recorded_current_a: [f64; 4],
    /// Mean what-if current per damper, A.
    pub mean_whatif_current_a: [f64; 4],
    /// The recording written.
    pub out: PathBuf,
    /// Its size, bytes.
    pub bytes: u64,
    /// What could not be replayed, and why.
    pub not_replayed: Vec<String>,
}

/// `drive.mcap` → `drive.whatif.mcap`.
pub fn whatif_path(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into());
    file.with_file_name(format!("{stem}.whatif.mcap"))
}

struct Writer {
    writer: RecordingWriter,
    differing: u64,
    sums: ([f64; 4], [f64; 4]),
    compared: u64,
    first_tick: Option<u64>,
    last_tick: Option<u64>,
    ticks: u64,
}

impl TickVisitor for Writer {
    fn message(&mut self, msg: &RecordedMessage) -> Result<(), ReplayError> {
        copy_message(&mut self.writer, msg)
    }

    fn tick(&mut self, t: Ticked<'_>) -> Result<Flow, ReplayError> {
        let publish_ns = t.measurement.header.publish_ns;
        // Stamped with the measurement's publish time, so that a plot lines them up.
        let mut estimate = *t.estimate;
        let mut command = *t.command;
        estimate.header.publish_ns = publish_ns;
        command.header.publish_ns = publish_ns;
        self.writer
            .write_on(WHATIF_ESTIMATE, &estimate, publish_ns)?;
        self.writer.write_on(WHATIF_COMMAND, &command, publish_ns)?;
        if let Some(r) = t.recorded_command {
            if r.current_a != command.current_a {
                self.differing += 1;
            }
            for i in 0..4 {
                self.sums.0[i] += r.current_a[i];
                self.sums.1[i] += command.current_a[i];
            }
            self.compared += 1;
        }
        self.first_tick.get_or_insert(t.tick);
        self.last_tick = Some(t.tick);
        self.ticks += 1;
        Ok(Flow::More)
    }
}

/// Writes the what-if recording of `series` (planned as `plan`) to `what.out`; `make`
/// builds each span's replayer (with the what-if law or observer).
pub fn whatif(
    series: &Series,
    plan: &ReplayPlan,
    what: &WhatIf,
    make: &mut dyn FnMut(&Span, &KeyframeMessages) -> Result<Replayer, ReplayError>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<WhatIfReport, ReplayError> {
    if series.files.contains(&what.out) {
        return Err(ReplayError::Source {
            path: what.out.clone(),
            detail: "is the recording itself: give the what-if another --out".into(),
        });
    }
    let (spans, uncovered) = match (plan.measurements.first(), plan.measurements.last()) {
        (Some(a), Some(b)) => plan.spans(a, b),
        _ => (Vec::new(), Vec::new()),
    };
    if spans.is_empty() {
        let why: Vec<String> = uncovered.iter().map(|u| u.reason.clone()).collect();
        return Err(ReplayError::Missing(format!(
            "nothing to replay: {}",
            if why.is_empty() {
                "the recording has no measurement".to_string()
            } else {
                why.join("; ")
            }
        )));
    }
    let planned: u64 = spans.iter().map(|s| s.last - s.first + 1).sum();
    let mut w = Writer {
        writer: RecordingWriter::create(&what.out, "skyloop")?,
        differing: 0,
        sums: ([0.0; 4], [0.0; 4]),
        compared: 0,
        first_tick: None,
        last_tick: None,
        ticks: 0,
    };
    for (name, entries) in metadata_of_first(series)? {
        w.writer.write_metadata(&name, &entries)?;
    }
    let stats = {
        let mut on_progress = |done: u64| progress(done, planned);
        // With the recorded law, its swaps and timing faults happen as recorded; another
        // law runs alone.
        let run = Drive {
            plan,
            spans: &spans,
            enact: what.law.is_none(),
            make,
            visitor: &mut w,
            progress: &mut on_progress,
        };
        drive(series, run)?
    };
    let mut meta = BTreeMap::new();
    meta.insert(
        "source".into(),
        plan.files
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
    );
    meta.insert(
        "law".into(),
        what.law
            .as_ref()
            .map_or("as recorded".into(), |l| l.name.clone()),
    );
    meta.insert(
        "observer".into(),
        what.observer
            .map_or("as recorded".into(), |k| k.name().to_string()),
    );
    if let (Some(a), Some(b)) = (w.first_tick, w.last_tick) {
        meta.insert("ticks".into(), format!("{a}..={b}"));
    }
    meta.insert(
        "note".into(),
        "open loop: the recorded plant reacted to the recorded commands".into(),
    );
    w.writer.write_metadata("whatif", &meta)?;
    let bytes = w.writer.finish()?;
    let mean = |s: &[f64; 4]| s.map(|v| v / w.compared.max(1) as f64);
    let mut not_replayed: Vec<String> = uncovered
        .iter()
        .map(|u| format!("ticks {}..={}: {}", u.first_tick, u.last_tick, u.reason))
        .collect();
    not_replayed.extend(plan.damage.iter().cloned());
    not_replayed.extend(plan.notes.iter().cloned());
    not_replayed.extend(stats.unstarted.iter().map(|(i, why)| {
        format!(
            "the span from tick {} could not go on: {why}",
            spans[*i].first
        )
    }));
    Ok(WhatIfReport {
        ticks: w.ticks,
        first_tick: w.first_tick,
        last_tick: w.last_tick,
        differing_commands: w.differing,
        mean_recorded_current_a: mean(&w.sums.0),
        mean_whatif_current_a: mean(&w.sums.1),
        out: what.out.clone(),
        bytes,
        not_replayed,
    })
}

/// The metadata records of the series' first file (the others repeat them per segment).
/// Metadata records: name and entries.
type MetadataRecords = Vec<(String, BTreeMap<String, String>)>;

fn metadata_of_first(series: &Series) -> Result<MetadataRecords, ReplayError> {
    let mut out = Vec::new();
    series.visit(0, &mut |item| match item {
        crate::source::Item::Metadata(name, entries) => {
            out.push((name, entries));
            Flow::More
        }
        _ => Flow::More,
    })?;
    Ok(out)
}

/// `msg` written again into `writer`.
fn copy_message(writer: &mut RecordingWriter, msg: &RecordedMessage) -> Result<(), ReplayError> {
    let t = msg.log_time_ns;
    let result: Result<(), RecordingError> = match msg.topic.as_str() {
        topic if topic == Measurement::TOPIC => msg
            .decode::<Measurement>()
            .and_then(|m| writer.write(&m, t)),
        topic if topic == Truth::TOPIC => msg.decode::<Truth>().and_then(|m| writer.write(&m, t)),
        topic if topic == Estimate::TOPIC || topic == WHATIF_ESTIMATE => msg
            .decode::<Estimate>()
            .and_then(|m| writer.write_on(topic, &m, t)),
        topic if topic == Command::TOPIC || topic == WHATIF_COMMAND => msg
            .decode::<Command>()
            .and_then(|m| writer.write_on(topic, &m, t)),
        topic if topic.starts_with("/events/") => msg
            .decode::<ServiceEvent>()
            .and_then(|m| writer.write_on(topic, &m, t)),
        skyloop_recording::GAP_TOPIC => match serde_json::from_slice::<Gap>(&msg.data) {
            Ok(gap) => writer.write_gap(&gap, t),
            Err(_) => Ok(()),
        },
        // Keyframes and topics of newer recorders: not needed beside a what-if.
        _ => Ok(()),
    };
    match result {
        Ok(()) => Ok(()),
        // A record that does not decode is left out of the copy (the replay's plan
        // has named it).
        Err(RecordingError::Json { .. } | RecordingError::Record { .. }) => Ok(()),
        Err(e) => Err(e.into()),
    }
}
