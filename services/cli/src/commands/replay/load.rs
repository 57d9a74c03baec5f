//! A recording turned into what a replay needs: the messages by tick, the services'
//! start configurations, the law swaps and faults with their ticks, and the span of ticks
//! that can be replayed — from tick 0 up to the first measurement missing, the first
//! restart of a service, or the damaged end of the file — with every reason it stops.

use super::engine::{parse_config, timing_fault, LawSpec, ReplaySetup, Replayer};
use anyhow::{anyhow, Result};
use skyloop_controller::ForcedFault;
use skyloop_recording::{event_topic, Gap, Recording};
use skyloop_shared_types::config::{
    ControllerConfig, LoopConfig, ObserverConfig, SensorConfig, VehicleConfig,
};
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, LawTookOverInfo, Measurement, ServiceEvent, ServiceEventKind,
    StartedInfo, TakeOverCause, TickStatus, Truth,
};
use std::collections::BTreeMap;
use std::path::Path;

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

/// What a recording holds, for a replay.
pub struct Recorded {
    /// Measurements by tick (of the replayable span's run).
    pub measurements: BTreeMap<u64, Measurement>,
    /// Recorded estimates by tick.
    pub estimates: BTreeMap<u64, Estimate>,
    /// Recorded commands by tick.
    pub commands: BTreeMap<u64, Command>,
    /// Swaps, in order.
    pub swaps: Vec<Swap>,
    /// Faults, in order.
    pub faults: Vec<Fault>,
    /// The law the controller started with.
    pub initial_law: Option<LawSpec>,
    /// The observer's start.
    pub observer: Option<StartedInfo>,
    /// The controller's start.
    pub controller: Option<StartedInfo>,
    /// Ticks the plant missed its command (recorded Truth's `TickStatus`).
    pub recorded_misses: u64,
    /// The plant's miss counter at its last recorded Truth.
    pub plant_misses_counter: Option<u64>,
    /// The ticks that can be replayed, first and last.
    pub span: Option<(u64, u64)>,
    /// What cannot be replayed or compared, and why.
    pub not_replayable: Vec<String>,
    /// The recording's gap records.
    pub gaps: Vec<Gap>,
}

impl Recorded {
    /// Reads `rec`'s messages and events and works out the replayable span.
    pub fn from_recording(rec: &Recording) -> Result<Self> {
        let mut r = Recorded {
            measurements: BTreeMap::new(),
            estimates: BTreeMap::new(),
            commands: BTreeMap::new(),
            swaps: Vec::new(),
            faults: Vec::new(),
            initial_law: None,
            observer: None,
            controller: None,
            recorded_misses: 0,
            plant_misses_counter: None,
            span: None,
            not_replayable: Vec::new(),
            gaps: Vec::new(),
        };
        let topic_of = |s| event_topic(s);
        let (observer_topic, controller_topic, laws_topic) = (
            topic_of(EventSource::Observer),
            topic_of(EventSource::Controller),
            topic_of(EventSource::Laws),
        );
        // Measurements of one run from tick 0, in order; the span ends where they stop.
        let mut next_tick: Option<u64> = None;
        let mut ended = false;
        // Services that started a second time, with when the recorder saw it.
        let mut restarts: Vec<(u64, bool, String)> = Vec::new();
        let mut starts: BTreeMap<String, u32> = BTreeMap::new();
        for msg in &rec.messages {
            let topic = msg.topic.as_str();
            if topic == <Measurement as skyloop_recording::Recordable>::TOPIC {
                let m: Measurement = msg.decode()?;
                let tick = m.header.tick;
                if ended {
                    continue;
                }
                match next_tick {
                    None if tick != 0 => {
                        r.not_replayable.push(format!(
                            "the recording starts at tick {tick}: the observer's state then \
                             was not recorded, and a replay needs every measurement from \
                             tick 0"
                        ));
                        ended = true;
                        continue;
                    }
                    Some(n) if tick != n => {
                        r.not_replayable.push(if tick > n {
                            format!(
                                "ticks {n}..={} have no measurement (see the gap records); \
                                 nothing after tick {} can be replayed",
                                tick - 1,
                                n - 1
                            )
                        } else {
                            format!(
                                "the plant restarted (ticks went back from {} to {tick}); \
                                 the recording after that is another run, not replayed",
                                n - 1
                            )
                        });
                        ended = true;
                        continue;
                    }
                    _ => {}
                }
                next_tick = Some(tick + 1);
                r.measurements.insert(tick, m);
            } else if topic == <Truth as skyloop_recording::Recordable>::TOPIC {
                let t: Truth = msg.decode()?;
                if t.status.flags & TickStatus::MISSED != 0 {
                    r.recorded_misses += 1;
                }
                r.plant_misses_counter = Some(t.status.misses);
            } else if topic == <Estimate as skyloop_recording::Recordable>::TOPIC {
                let e: Estimate = msg.decode()?;
                r.estimates.entry(e.header.tick).or_insert(e);
            } else if topic == <Command as skyloop_recording::Recordable>::TOPIC {
                let c: Command = msg.decode()?;
                r.commands.entry(c.header.tick).or_insert(c);
            } else if topic == observer_topic || topic == controller_topic {
                let e: ServiceEvent = msg.decode()?;
                if e.kind != ServiceEventKind::Started {
                    continue;
                }
                let info: StartedInfo = serde_json::from_str(e.text.as_str().unwrap_or(""))
                    .map_err(|err| anyhow!("{topic}: unreadable start event: {err}"))?;
                let service = info.service.clone();
                match starts.insert(topic.to_string(), e.pid) {
                    Some(pid) if pid != e.pid => {
                        restarts.push((
                            msg.log_time_ns,
                            topic == observer_topic,
                            format!("the {service} restarted (PID {pid} → {})", e.pid),
                        ));
                    }
                    Some(_) => {}
                    None => {
                        if topic == observer_topic {
                            r.observer = Some(info);
                        } else {
                            r.controller = Some(info);
                        }
                    }
                }
            } else if topic == laws_topic {
                let e: ServiceEvent = msg.decode()?;
                let tick = e.tick;
                match e.kind {
                    ServiceEventKind::LawTookOver => {
                        let info: LawTookOverInfo =
                            serde_json::from_str(e.text.as_str().unwrap_or(""))
                                .map_err(|err| anyhow!("{topic}: unreadable take-over: {err}"))?;
                        // An FMU law is known by its model name, which no directory
                        // lookup finds: it is made again from its file, when that exists.
                        let fmu_file = info
                            .plugin
                            .as_deref()
                            .filter(|p| p.ends_with(".fmu") && Path::new(p).is_file())
                            .map(str::to_string);
                        let law = LawSpec {
                            name: fmu_file
                                .unwrap_or_else(|| e.law.as_str().unwrap_or("").to_string()),
                            sha256: info.sha256,
                            params_ron: info.params_ron,
                            params_origin: info.params_origin,
                        };
                        match e.cause {
                            TakeOverCause::Start if r.initial_law.is_none() => {
                                r.initial_law = Some(law)
                            }
                            TakeOverCause::Swap => r.swaps.push(Swap {
                                tick,
                                generation: e.generation,
                                law,
                            }),
                            _ => {}
                        }
                    }
                    ServiceEventKind::LawFault => r.faults.push(Fault {
                        tick,
                        generation: e.generation,
                        kind: e.text.as_str().unwrap_or("").to_string(),
                    }),
                    _ => {}
                }
            } else if topic == "/gaps" {
                if let Ok(g) = serde_json::from_slice::<Gap>(&msg.data) {
                    r.gaps.push(g);
                }
            }
        }
        // A restarted observer or controller began afresh: the span ends before it.
        let mut last = next_tick.and_then(|n| n.checked_sub(1));
        for (log_time_ns, is_observer, what) in restarts {
            let seen_at = r
                .measurements
                .iter()
                .filter(|(_, m)| m.header.publish_ns < log_time_ns)
                .map(|(k, _)| *k)
                .next_back();
            // A restart before the first measurement is no restart of the run.
            let Some(seen_at) = seen_at else { continue };
            // The restarted process announces itself once its ports are up, after its
            // first outputs perhaps: it began where its topic resumed after the outage,
            // the last gap in its ticks before the announcement.
            let ticks: Vec<u64> = if is_observer {
                r.estimates.keys().copied().collect()
            } else {
                r.commands.keys().copied().collect()
            };
            let resumed = ticks
                .windows(2)
                .filter(|w| w[1] > w[0] + 1 && w[1] <= seen_at)
                .map(|w| w[1])
                .next_back()
                .unwrap_or(seen_at);
            let end = resumed.saturating_sub(1);
            r.not_replayable.push(format!(
                "{what}; it began afresh at tick {resumed}: nothing after tick {end} is replayed"
            ));
            last = last.map(|l| l.min(end));
        }
        if let Some(d) = &rec.damage {
            r.not_replayable.push(format!(
                "the file is damaged at byte {}: {}; nothing after it was read",
                d.offset, d.detail
            ));
        }
        for (what, present) in [
            ("the observer's start event", r.observer.is_some()),
            ("the controller's start event", r.controller.is_some()),
            (
                "the law the controller started with",
                r.initial_law.is_some(),
            ),
        ] {
            if !present {
                r.not_replayable.push(format!(
                    "{what} is not in the recording (a recorder that joined a running loop \
                     after its history was overwritten, or an older skyloop)"
                ));
                last = None;
            }
        }
        r.span = last
            .map(|l| (0, l))
            .filter(|_| r.measurements.contains_key(&0));
        if let Some((a, b)) = r.span {
            for (name, present) in [
                ("/estimate", &r.estimates as &dyn HasTick),
                ("/command", &r.commands as &dyn HasTick),
            ] {
                let missing = (a..=b).filter(|k| !present.has(*k)).count();
                if missing > 0 {
                    r.not_replayable.push(format!(
                        "{missing} tick(s) of {name} within {a}..={b} are not recorded: \
                         replayed, not compared"
                    ));
                }
            }
        }
        Ok(r)
    }

    /// Does to `replayer` what the recording says happened to the laws at `tick`: offers
    /// the swaps that took over then; returns how many, and the recorded timing fault to
    /// re-enact at this tick, if any.
    pub fn enact_at(
        &self,
        replayer: &mut Replayer,
        tick: u64,
    ) -> Result<(u64, Option<ForcedFault>)> {
        let mut swaps = 0;
        for swap in self.swaps.iter().filter(|s| s.tick == tick) {
            replayer.offer_swap(&swap.law, swap.generation)?;
            swaps += 1;
        }
        let forced = self
            .faults
            .iter()
            .find(|f| f.tick == tick)
            .and_then(|f| timing_fault(&f.kind, f.generation));
        Ok((swaps, forced))
    }

    /// The observer's and the controller's configurations, as they started.
    pub fn setup(&self) -> Result<ReplaySetup> {
        let observer = self
            .observer
            .as_ref()
            .ok_or_else(|| anyhow!("no start event of the observer"))?;
        let controller = self
            .controller
            .as_ref()
            .ok_or_else(|| anyhow!("no start event of the controller"))?;
        let config = |info: &StartedInfo, name: &str| -> Result<String> {
            info.configs.get(name).cloned().ok_or_else(|| {
                anyhow!(
                    "the {}'s start event has no `{name}` configuration",
                    info.service
                )
            })
        };
        let origin = |service: &str, name: &str| format!("recording:{service}/{name}");
        Ok(ReplaySetup {
            vehicle: parse_config::<VehicleConfig>(
                &config(observer, "vehicle")?,
                &origin("observer", "vehicle"),
            )?,
            sensors: parse_config::<SensorConfig>(
                &config(observer, "sensors")?,
                &origin("observer", "sensors"),
            )?
            .into_inner(),
            observer: parse_config::<ObserverConfig>(
                &config(observer, "observer")?,
                &origin("observer", "observer"),
            )?
            .into_inner(),
            controller_vehicle: parse_config::<VehicleConfig>(
                &config(controller, "vehicle")?,
                &origin("controller", "vehicle"),
            )?
            .into_inner(),
            controller: parse_config::<ControllerConfig>(
                &config(controller, "controller")?,
                &origin("controller", "controller"),
            )?
            .into_inner(),
            controller_loop: parse_config::<LoopConfig>(
                &config(controller, "loop")?,
                &origin("controller", "loop"),
            )?
            .into_inner(),
            initial_law: self
                .initial_law
                .clone()
                .ok_or_else(|| anyhow!("no start of the controller's law"))?,
        })
    }
}

/// A map of messages by tick.
trait HasTick {
    fn has(&self, tick: u64) -> bool;
}

impl<T> HasTick for BTreeMap<u64, T> {
    fn has(&self, tick: u64) -> bool {
        self.contains_key(&tick)
    }
}
