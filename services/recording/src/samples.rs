//! [`tick_samples`]: a recording's Truth and Command streams as the simulator's
//! [`TickSample`]s, for the figures of `skyloop plot`.

use crate::reader::Recording;
use crate::records::Recordable;
use crate::RecordingError;
use skyloop_model::TickSample;
use skyloop_shared_types::messages::{
    Command, EventSource, ServiceEvent, ServiceEventKind, StartedInfo, Truth,
};
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_STATIONS};
use std::collections::HashMap;

/// One [`TickSample`] per Truth{k} on "/truth", in file order: tick, `time_s` (the
/// header's simulated time in s, `sim_time_ns / 1e9`, which can differ from the
/// simulator's `k as f64 * tick_s` in the last bit), state, body accelerations and applied currents from Truth;
/// `commanded_current_a` from Command{k} on "/command" (NaN where the recording has no
/// command of that tick). What neither message carries — road height, spring
/// deflection, ground and damper forces, damper velocities — is NaN, and
/// `integrator_steps` 0: enough for the time-response panels (state, rates,
/// accelerations, currents), not for [`skyloop_model::metrics`].
pub fn tick_samples(rec: &Recording) -> Result<Vec<TickSample>, RecordingError> {
    let mut commanded: HashMap<u64, [f64; NUM_DAMPERS]> = HashMap::new();
    for m in rec.messages_on(Command::TOPIC) {
        let c: Command = m.decode()?;
        commanded.insert(c.header.tick, c.current_a);
    }
    rec.messages_on(Truth::TOPIC)
        .map(|m| {
            let t: Truth = m.decode()?;
            Ok(TickSample {
                tick: t.header.tick,
                time_s: t.header.sim_time_ns as f64 / 1e9,
                state: t.state,
                body_acceleration: t.body_acceleration,
                applied_current_a: t.applied_current_a,
                commanded_current_a: commanded
                    .get(&t.header.tick)
                    .copied()
                    .unwrap_or([f64::NAN; NUM_DAMPERS]),
                road_height_m: [f64::NAN; NUM_STATIONS],
                spring_deflection_m: [f64::NAN; NUM_STATIONS],
                ground_force_n: [f64::NAN; NUM_STATIONS],
                damper_force_n: [f64::NAN; NUM_DAMPERS],
                damper_velocity_m_s: [f64::NAN; NUM_DAMPERS],
                integrator_steps: 0,
            })
        })
        .collect()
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
