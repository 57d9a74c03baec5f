//! [`tick_samples`]: a recording's Truth and Command streams as the simulator's
//! [`TickSample`]s, for the figures of `skyloop plot`, read from a [`RecordingStream`]:
//! a Truth and the Command of its tick are paired in a [`TickWindow`], so that only the
//! window's ticks are held while reading, and a message that does not decode, or comes
//! after its tick left the window, is reported and skipped.

use crate::reader::Recording;
use crate::records::Recordable;
use crate::report::ReadReport;
use crate::stream::{RecordingStream, StreamItem};
use crate::tick_window::TickWindow;
use crate::RecordingError;
use skyloop_model::TickSample;
use skyloop_shared_types::messages::{
    Command, EventSource, ServiceEvent, ServiceEventKind, StartedInfo, Truth,
};
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_STATIONS};
use std::collections::BTreeMap;

/// What [`tick_samples`] read.
#[derive(Debug, Clone)]
pub struct TickSamples {
    /// One sample per Truth, in tick order.
    pub samples: Vec<TickSample>,
    /// The recording's metadata records, in file order: name and entries.
    pub metadata: Vec<(String, BTreeMap<String, String>)>,
    /// The damages of the file and the messages skipped.
    pub report: ReadReport,
}

/// A message held in the window: a Truth, or the currents of a Command.
enum TickMessage {
    Truth(Box<Truth>),
    Command([f64; NUM_DAMPERS]),
}

/// One [`TickSample`] per Truth{k} on "/truth", in tick order (ticks held in a
/// [`TickWindow`] of `window_ticks`): tick, `time_s` (the header's simulated time in s,
/// `sim_time_ns / 1e9`, which can differ from the simulator's `k as f64 * tick_s` in the
/// last bit), state, body accelerations and applied currents from Truth;
/// `commanded_current_a` from Command{k} on "/command" (the last one of that tick; NaN
/// where the recording has no command of that tick). What neither message carries —
/// road height, spring deflection, ground and damper forces, damper velocities — is NaN,
/// and `integrator_steps` 0: enough for the time-response panels (state, rates,
/// accelerations, currents), not for [`skyloop_model::metrics`].
///
/// Fails only when the recording can no longer be read; damages and messages that do not
/// decode are in [`TickSamples::report`].
pub fn tick_samples(
    stream: &mut RecordingStream,
    window_ticks: u64,
) -> Result<TickSamples, RecordingError> {
    let mut window: TickWindow<TickMessage> = TickWindow::new(window_ticks);
    let mut out = TickSamples {
        samples: Vec::new(),
        metadata: Vec::new(),
        report: ReadReport::default(),
    };
    while let Some(item) = stream.next_item()? {
        let m = match item {
            StreamItem::Message(m) => m,
            StreamItem::Damage(d) => {
                out.report.damage(d);
                continue;
            }
            StreamItem::Metadata { name, entries } => {
                out.metadata.push((name, entries));
                continue;
            }
            StreamItem::Channel(_) => continue,
        };
        let decoded = match m.topic.as_str() {
            Truth::TOPIC => m
                .decode::<Truth>()
                .map(|t| (t.header.tick, TickMessage::Truth(Box::new(t)))),
            Command::TOPIC => m
                .decode::<Command>()
                .map(|c| (c.header.tick, TickMessage::Command(c.current_a))),
            _ => continue,
        };
        let (tick, message) = match decoded {
            Ok(d) => d,
            Err(e) => {
                out.report.skip(&m, format!("it does not decode: {e}"));
                continue;
            }
        };
        if let Err(late) = window.push(tick, message) {
            out.report.skip(
                &m,
                format!(
                    "tick {} came after the plot had moved past it (ticks from {} held, a \
                     window of {} ticks)",
                    late.tick,
                    late.window_start_tick,
                    window.span_ticks()
                ),
            );
            continue;
        }
        out.report.messages_used += 1;
        while let Some((_, messages)) = window.pop_ready() {
            samples_of(messages, &mut out.samples);
        }
    }
    while let Some((_, messages)) = window.pop_oldest() {
        samples_of(messages, &mut out.samples);
    }
    Ok(out)
}

/// The samples of one tick's messages.
fn samples_of(messages: Vec<TickMessage>, out: &mut Vec<TickSample>) {
    let commanded = messages
        .iter()
        .rev()
        .find_map(|m| match m {
            TickMessage::Command(current_a) => Some(*current_a),
            TickMessage::Truth(_) => None,
        })
        .unwrap_or([f64::NAN; NUM_DAMPERS]);
    for m in &messages {
        let TickMessage::Truth(t) = m else { continue };
        out.push(TickSample {
            tick: t.header.tick,
            time_s: t.header.sim_time_ns as f64 / 1e9,
            state: t.state,
            body_acceleration: t.body_acceleration,
            applied_current_a: t.applied_current_a,
            commanded_current_a: commanded,
            road_height_m: [f64::NAN; NUM_STATIONS],
            spring_deflection_m: [f64::NAN; NUM_STATIONS],
            ground_force_n: [f64::NAN; NUM_STATIONS],
            damper_force_n: [f64::NAN; NUM_DAMPERS],
            damper_velocity_m_s: [f64::NAN; NUM_DAMPERS],
            integrator_steps: 0,
        });
    }
}

/// The [`StartedInfo`] of the last start of `source` in the recording (its event on
/// [`crate::event_topic`]`(source)`): who ran, with which configurations (RON text by
/// name: `vehicle`, `loop`, `sensors`, `observer`, `controller`, `scenario`) and options.
/// `None` if the recording has no start event of that source.
pub fn started_info(
    rec: &Recording,
    source: EventSource,
) -> Result<Option<StartedInfo>, RecordingError> {
    let topic = crate::event_topic(source);
    let mut last = None;
    for m in rec.messages_on(&topic) {
        let event: ServiceEvent = m.decode()?;
        if event.kind == ServiceEventKind::Started {
            last = Some(event);
        }
    }
    let Some(event) = last else {
        return Ok(None);
    };
    let text = event.text.as_str().map_err(|e| RecordingError::Record {
        topic: topic.clone(),
        source: crate::RecordError::UnreadableText {
            field: "text",
            detail: e.to_string(),
        },
    })?;
    serde_json::from_str(text)
        .map(Some)
        .map_err(|source| RecordingError::Json { topic, source })
}
