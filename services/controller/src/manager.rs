//! The law manager: an ordinary (non-real-time) thread of the controller that serves
//! `skyloop law swap|status` over iceoryx2 request-response, prepares new laws with the
//! [`LawLoader`] (load, instantiate, shadow-run), puts them in the install slot and waits
//! for the loop to report the tick at which the new law took over. It also drains the
//! loop's rings: it logs faults and swaps, destroys retired law instances and keeps the
//! recent estimates for the next shadow run, and records the run's law history
//! ([`crate::law_history`]), each entry also published on the `events/laws` topic from
//! this thread ([`crate::law_events`]). None of its work can delay the loop: the only
//! things they share are wait-free. [`LawManager::spawn`] starts it on its own thread.

use crate::law_events::LawEvents;
use crate::law_history::{law_name, LawHistory, LawHistoryEntry, TakeOver};
use crate::law_loader::{LawDescription, LawLoader};
use crate::swap_channels::{LawEvent, ManagerEnd, TakeOverCause};
use serde::Serialize;
use skyloop_law_abi::LawInput;
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::events::EventWriter;
use skyloop_runtime::law_control::LawControlServer;
use skyloop_runtime::ports::Ipc;
use skyloop_runtime::realtime::demote_to_default_scheduler;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::{LawFallback, SwapConfig};
use skyloop_shared_types::messages::{
    EventSource, FixedText, LawOutcome, LawReply, LawRequest, LawRequestKind,
};
use std::collections::{BTreeMap, VecDeque};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::Duration;

/// How often the manager looks at its rings and its service when idle.
pub const POLL: Duration = Duration::from_millis(2);
/// Events kept for `skyloop law status`.
const RECENT_EVENTS: usize = 32;

/// A fault as status reports it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultRecord {
    /// Tick of the fault.
    pub tick: u64,
    /// The faulty law.
    pub law: String,
    /// Its generation.
    pub generation: u64,
    /// Fault kind ([`LawFault::kind`](crate::active_law::LawFault::kind): `non-finite`,
    /// `out-of-range`, `error`, `panic`, `allocation`, `blocked`, `overrun`).
    pub kind: &'static str,
    /// What happened.
    pub detail: String,
}

/// What `skyloop law status` shows.
#[derive(Debug, Clone, Serialize)]
pub struct LawStatus {
    /// The loop instance.
    pub instance: String,
    /// Last tick the loop served.
    pub last_tick: Option<u64>,
    /// The running law (`safe` when the safe law runs).
    pub law: Option<LawDescription>,
    /// Tick from which it runs.
    pub since_tick: Option<u64>,
    /// True when the compiled-in safe law runs.
    pub safe_law_running: bool,
    /// The warm previous law.
    pub previous: Option<LawDescription>,
    /// Fallback policy.
    pub fallback: LawFallback,
    /// Safe-law current, A.
    pub safe_current_a: f64,
    /// Step budget, µs.
    pub step_budget_us: f64,
    /// Swap rules.
    pub swap: SwapConfig,
    /// Directories plugins may come from.
    pub plugin_dirs: Vec<String>,
    /// Swaps accepted.
    pub swaps_accepted: u64,
    /// Swaps refused.
    pub swaps_rejected: u64,
    /// The last refusal's reason.
    pub last_rejection: Option<String>,
    /// Faults seen.
    pub faults: u64,
    /// The most recent faults, newest last.
    pub recent_faults: VecDeque<FaultRecord>,
    /// Events the loop could not report (ring full).
    pub events_lost: u64,
    /// Law instances destroyed on the loop thread (retired ring full).
    pub destroyed_in_loop: u64,
}

/// The manager's state (everything but the service port).
pub struct LawManager {
    end: ManagerEnd,
    loader: LawLoader,
    swap: SwapConfig,
    history: VecDeque<LawInput>,
    live: BTreeMap<u64, LawDescription>,
    next_generation: u64,
    /// The generation being swapped in, until the loop reports it.
    pending: Option<u64>,
    /// The last law a swap installed, and the tick it took over.
    installed: Option<(u64, u64)>,
    status: LawStatus,
    story: LawHistory,
    /// The story's entries on their way to the `events/laws` topic.
    events: LawEvents,
}

/// The law manager's thread could not start.
#[derive(Debug, thiserror::Error)]
pub enum ManagerStartError {
    /// The thread could not be created.
    #[error("cannot start the law manager thread: {0}")]
    Thread(std::io::Error),
    /// Its node or the law-control service could not be set up.
    #[error("the law-control service could not start: {0}")]
    Service(String),
    /// It died before it said whether it was up.
    #[error("the law manager thread died at start-up")]
    Died,
}

impl LawManager {
    /// Manages the loop behind `end`; `initial` is the law the loop starts with.
    pub fn new(
        instance: &str,
        end: ManagerEnd,
        loader: LawLoader,
        initial: LawDescription,
        fallback: LawFallback,
        safe_current_a: f64,
        swap: SwapConfig,
    ) -> Self {
        let plugin_dirs = loader
            .plugin_dirs()
            .iter()
            .map(|d| d.display().to_string())
            .collect();
        let step_budget_us = loader.limits().budget_ns as f64 / 1e3;
        let next_generation = initial.generation + 1;
        let status = LawStatus {
            instance: instance.to_string(),
            last_tick: None,
            law: Some(initial.clone()),
            since_tick: None,
            safe_law_running: false,
            previous: None,
            fallback,
            safe_current_a,
            step_budget_us,
            swap: swap.clone(),
            plugin_dirs,
            swaps_accepted: 0,
            swaps_rejected: 0,
            last_rejection: None,
            faults: 0,
            recent_faults: VecDeque::new(),
            events_lost: 0,
            destroyed_in_loop: 0,
        };
        let mut live = BTreeMap::new();
        live.insert(initial.generation, initial.clone());
        let mut manager = Self {
            end,
            loader,
            history: VecDeque::with_capacity(swap.shadow_estimates as usize),
            swap,
            live,
            next_generation,
            pending: None,
            installed: None,
            status,
            story: LawHistory::default(),
            events: LawEvents::default(),
        };
        let start = LawHistoryEntry::took_over(0, TakeOver::Start, None, Some(&initial));
        manager.record(start, Some(&initial));
        manager
    }

    /// Records `entry` in the history and queues its event; `law` is the description of
    /// the law that took over (a take-over of a plugin).
    fn record(&mut self, entry: LawHistoryEntry, law: Option<&LawDescription>) {
        self.events.record(&entry, law);
        self.story.push(entry);
    }

    /// Law events that could not be published (or were still queued).
    pub fn events_unpublished(&self) -> u64 {
        self.events.unpublished()
    }

    /// The laws of the run so far: every take-over, refused swap and fault.
    pub fn history(&self) -> &LawHistory {
        &self.story
    }

    /// Starts the manager on its own thread under the default scheduler, with its own
    /// node and the law-control service of `instance`; returns once the service is up (or
    /// failed). The thread runs until `shutdown` and hands the manager back on join (call
    /// [`LawManager::pump`] once more then, for the loop's last events).
    pub fn spawn(
        mut self,
        instance: String,
        shutdown: Shutdown,
    ) -> Result<JoinHandle<LawManager>, ManagerStartError> {
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        let handle = std::thread::Builder::new()
            .name("law-manager".into())
            .spawn(move || {
                if let Err(e) = demote_to_default_scheduler() {
                    tracing::warn!("law manager: {e}");
                }
                let server = Ipc::new(&instance, "skyloop-controller-laws")
                    .map_err(|e| e.to_string())
                    .and_then(|ipc| {
                        LawControlServer::new(&ipc)
                            .map(|server| (ipc, server))
                            .map_err(|e| e.to_string())
                    });
                let (ipc, server) = match server {
                    Ok(s) => {
                        let _ = ready_tx.send(Ok(()));
                        s
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return self;
                    }
                };
                // The law events' writer lives on this thread (ports are not `Send`).
                let mut writer = EventWriter::open(&ipc, EventSource::Laws)
                    .map_err(|e| tracing::warn!("no law events: {e}"))
                    .ok();
                while !shutdown.requested() {
                    self.pump();
                    if let Err(e) = server.serve_pending(|request| self.handle(request)) {
                        tracing::warn!("law-control service: {e}");
                    }
                    self.publish_events(writer.as_mut());
                    std::thread::sleep(POLL);
                }
                self
            })
            .map_err(ManagerStartError::Thread)?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(handle),
            Ok(Err(e)) => Err(ManagerStartError::Service(e)),
            Err(_) => Err(ManagerStartError::Died),
        }
    }

    /// Publishes the queued law events with `writer` (or counts them as unpublished when
    /// there is none), and hands late readers the topic's history.
    fn publish_events(&mut self, writer: Option<&mut EventWriter>) {
        let Some(writer) = writer else {
            self.events.abandon();
            return;
        };
        self.events.publish_into(writer);
        if let Err(e) = writer.refresh() {
            tracing::debug!("law events: {e}");
        }
    }

    /// The status as it stands.
    pub fn status(&self) -> &LawStatus {
        &self.status
    }

    /// Drains the loop's rings: events (logged), retired instances (destroyed here),
    /// recent estimates (kept for shadow runs).
    pub fn pump(&mut self) {
        while let Some(event) = self.end.next_event() {
            self.on_event(event);
        }
        while let Some(retired) = self.end.next_retired() {
            let generation = retired.generation();
            let (_, lost) = retired.drain_log(|m| {
                tracing::info!(generation, status = %m.status, category = %m.category, "FMU: {}", m.text)
            });
            if lost > 0 {
                tracing::warn!(
                    generation,
                    lost,
                    "FMU log messages lost (its ring was full)"
                );
            }
            tracing::debug!(generation, "law instance destroyed");
            drop(retired);
        }
        let keep = self.swap.shadow_estimates as usize;
        while let Some(input) = self.end.next_estimate() {
            if self.history.len() == keep {
                self.history.pop_front();
            }
            self.status.last_tick = Some(input.tick);
            self.history.push_back(input);
        }
        self.status.events_lost = self.end.events_lost();
    }

    fn on_event(&mut self, event: LawEvent) {
        match event {
            LawEvent::Arrangement {
                tick,
                current,
                previous,
                cause,
            } => {
                let from = law_name(self.status.law.as_ref());
                self.status.law = self.live.get(&current).cloned();
                self.status.safe_law_running = current == crate::active_law::SAFE_GENERATION;
                self.status.previous = previous.and_then(|g| self.live.get(&g).cloned());
                self.status.since_tick = Some(tick);
                let pending = self.pending;
                self.live
                    .retain(|g, _| *g == current || Some(*g) == previous || Some(*g) == pending);
                if cause == TakeOverCause::Swap {
                    self.installed = Some((current, tick));
                }
                let took_over = match cause {
                    TakeOverCause::Swap => TakeOver::Swap,
                    TakeOverCause::Fallback => TakeOver::Fallback,
                };
                let law = self.status.law.clone();
                let entry = LawHistoryEntry::took_over(tick, took_over, Some(from), law.as_ref());
                self.record(entry, law.as_ref());
                let name = self
                    .status
                    .law
                    .as_ref()
                    .map_or("safe".to_string(), |d| d.to_string());
                match cause {
                    TakeOverCause::Swap => tracing::info!(tick, "law swapped: {name} took over"),
                    TakeOverCause::Fallback => {
                        tracing::warn!(tick, "fallback: {name} took over")
                    }
                }
            }
            LawEvent::Fault {
                tick,
                generation,
                fault,
            } => {
                let law = self
                    .live
                    .get(&generation)
                    .map_or("?".to_string(), |d| d.name.clone());
                tracing::error!(
                    tick,
                    law = %law,
                    generation,
                    kind = fault.kind(),
                    "law taken out: {fault}"
                );
                self.status.faults += 1;
                let entry = LawHistoryEntry::Fault {
                    tick,
                    law: law.clone(),
                    generation,
                    kind: fault.kind(),
                };
                self.record(entry, None);
                if self.status.recent_faults.len() == RECENT_EVENTS {
                    self.status.recent_faults.pop_front();
                }
                self.status.recent_faults.push_back(FaultRecord {
                    tick,
                    law,
                    generation,
                    kind: fault.kind(),
                    detail: fault.to_string(),
                });
            }
            LawEvent::DestroyedInLoop { tick, generation } => {
                tracing::warn!(
                    tick,
                    generation,
                    "retired ring full: law destroyed in the loop"
                );
                self.status.destroyed_in_loop += 1;
            }
        }
    }

    /// Answers one request.
    pub fn handle(&mut self, request: &LawRequest) -> LawReply {
        match request.kind {
            LawRequestKind::Status => {
                self.pump();
                let json = serde_json::to_string(&self.status)
                    .unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
                reply(
                    LawOutcome::Status,
                    self.status.last_tick.unwrap_or(0),
                    &json,
                )
            }
            LawRequestKind::Swap => match self.swap_in(request) {
                Ok((tick, description)) => {
                    self.status.swaps_accepted += 1;
                    reply(LawOutcome::Accepted, tick, &description)
                }
                Err(reason) => {
                    tracing::warn!("swap refused: {reason}");
                    self.status.swaps_rejected += 1;
                    let entry = LawHistoryEntry::Refused {
                        tick: self.status.last_tick,
                        law: request.law.as_str().unwrap_or("?").to_string(),
                        reason: reason.clone(),
                    };
                    self.record(entry, None);
                    self.status.last_rejection = Some(reason.clone());
                    reply(LawOutcome::Rejected, 0, &reason)
                }
            },
        }
    }

    fn swap_in(&mut self, request: &LawRequest) -> Result<(u64, String), String> {
        let text = |t: Result<&str, &'static str>, what: &str| {
            t.map(str::to_string)
                .map_err(|e| format!("unreadable request ({what}: {e})"))
        };
        let spec = text(request.law.as_str(), "law")?;
        let params = text(request.params.as_str(), "params")?;
        let origin = text(request.params_origin.as_str(), "params origin")?;
        self.pump();
        let generation = self.next_generation;
        self.next_generation += 1;
        let recent: Vec<LawInput> = self.history.iter().copied().collect();
        let prepared = self
            .loader
            .prepare(&spec, &params, &origin, generation, &recent)?;
        let description = prepared.description.to_string();
        self.live.insert(generation, prepared.description);
        self.pending = Some(generation);
        if let Some(stale) = self.end.offer(prepared.law) {
            // Only this thread puts, and it waits for each install: nothing can be here.
            tracing::warn!(
                generation = stale.generation(),
                "stale law in the install slot"
            );
        }
        let result = self.await_install(generation);
        self.pending = None;
        if result.is_err() {
            self.live.remove(&generation);
        }
        result.map(|tick| (tick, description))
    }

    /// Waits for the loop to report that `generation` took over; withdraws it from the
    /// slot if the loop does not come for it in time.
    fn await_install(&mut self, generation: u64) -> Result<u64, String> {
        let timeout_ns = u64::from(self.swap.apply_timeout_ms) * 1_000_000;
        let deadline_ns = now_ns() + timeout_ns;
        loop {
            self.pump();
            if let Some((installed, tick)) = self.installed {
                if installed == generation {
                    return Ok(tick);
                }
            }
            let now = now_ns();
            if now >= deadline_ns {
                if let Some(withdrawn) = self.end.withdraw() {
                    drop(withdrawn);
                    return Err(format!(
                        "the loop did not reach a tick within {} ms (is it running?); the \
                         swap was withdrawn",
                        self.swap.apply_timeout_ms
                    ));
                }
                // The loop took it: its report is on the way, unless the event ring
                // overflowed — give it one more timeout, then say so.
                if now >= deadline_ns + timeout_ns {
                    return Err(
                        "the loop took the new law but its report was lost (event ring \
                         full); see `skyloop law status`"
                            .to_string(),
                    );
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

fn reply(outcome: LawOutcome, tick: u64, text: &str) -> LawReply {
    LawReply {
        outcome,
        tick,
        text: FixedText::truncated(text),
    }
}
