//! The recorder's reading side: one thread with its own iceoryx2 node and a subscriber on
//! every topic of the instance, which copies each message out of shared memory with its
//! receive time and hands it to the writer thread through a bounded queue. It does
//! nothing else, so that it empties the subscribers' buffers far faster than the loop
//! fills them, even in lockstep; encoding and compression happen on the writer thread.
//! It polls (every [`POLL_NS`]) instead of listening, so that the loop's writers do not
//! notify it: a reader beside the loop adds nothing to the loop's path.
//!
//! The publishers never wait for it: iceoryx2 overwrites the oldest sample of a full
//! subscriber buffer (safe overflow). When that may have happened (a drain found a full
//! buffer) or the queue to the writer was full, the topic is marked as having fallen
//! behind, and the writer names the cause of the gap it then sees in the ticks.

use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::ports::{Ipc, Receiver, TransferError, SUBSCRIBER_BUFFER};
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, Measurement, ServiceEvent, Topic, Truth,
};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::Arc;

/// Messages the queue to the writer holds (≈ 40 s of the loop at 1 kHz, ≈ 100 MB).
pub const QUEUE_CAPACITY: usize = 1 << 17;

/// The reader's polling period: it drains every subscriber once per period, on its own
/// absolute clock. It attaches no listener (a notification per message would be a system
/// call on the loop's path, and a wake-up of the recorder per message); 1 ms is 256 times
/// less than a subscriber buffer holds at 1 kHz and ≈ 40 times less in lockstep.
const POLL_NS: u64 = 1_000_000;

/// One message read, with its receive time (CLOCK_MONOTONIC, ns).
pub enum Tapped {
    /// Plant → observer.
    Measurement(Measurement, u64),
    /// Plant → evaluators.
    Truth(Truth, u64),
    /// Observer → controller.
    Estimate(Estimate, u64),
    /// Controller → plant.
    Command(Command, u64),
    /// A service's event (boxed: 33 kB, and rare).
    Event(EventSource, Box<ServiceEvent>, u64),
}

/// Slots of [`Behind`]: the four data topics, four event topics, three stats topics.
pub const TOPIC_SLOTS: usize = 11;

/// Index of a data topic in [`Behind`].
pub fn topic_index(topic: Topic) -> usize {
    match topic {
        Topic::Measurement => 0,
        Topic::Truth => 1,
        Topic::Estimate => 2,
        Topic::Command => 3,
        Topic::Events(s) => 4 + s as usize,
        // Not recorded yet; indexed so that every topic has a slot.
        Topic::Stats(s) => 7 + s as usize,
    }
}

/// Per topic: set when messages may have been lost since the writer last looked, and
/// counts of messages the queue refused.
#[derive(Default)]
pub struct Behind {
    flags: [AtomicBool; TOPIC_SLOTS],
    /// Messages dropped because the queue to the writer was full, per topic.
    pub dropped: [AtomicU64; TOPIC_SLOTS],
}

impl Behind {
    fn mark(&self, topic: Topic) {
        self.flags[topic_index(topic)].store(true, Ordering::Relaxed);
    }

    /// True if `topic` may have lost messages since the last call (and clears it).
    pub fn take(&self, topic: Topic) -> bool {
        self.flags[topic_index(topic)].swap(false, Ordering::Relaxed)
    }
}

/// The subscribers of one instance.
struct Taps {
    measurement: Receiver<Measurement>,
    truth: Receiver<Truth>,
    estimate: Receiver<Estimate>,
    command: Receiver<Command>,
    events: Vec<(EventSource, Receiver<ServiceEvent>)>,
    /// The node, dropped after its ports (fields drop in order).
    _ipc: Ipc,
}

/// The reader thread's result: an error that ended it, if any.
pub type TapResult = Result<(), String>;

/// Opens the subscribers of `instance` (the measurement one last: the plant waits for its
/// readers on that topic, so when it sees the recorder there every other subscriber is
/// up), signals `ready`, then copies messages into `queue` until `stop`; a last drain
/// after the stop takes what the loop published before it.
pub fn run(
    instance: &str,
    queue: SyncSender<Tapped>,
    behind: Arc<Behind>,
    stop: Shutdown,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> TapResult {
    let taps = match open(instance) {
        Ok(t) => {
            let _ = ready.send(Ok(()));
            t
        }
        Err(e) => {
            let _ = ready.send(Err(e.clone()));
            return Err(e);
        }
    };
    let mut last_pass = false;
    let mut next_ns = now_ns();
    loop {
        if stop.requested() {
            last_pass = true;
        }
        drain_all(&taps, &queue, &behind).map_err(|e| e.to_string())?;
        if last_pass {
            return Ok(());
        }
        // Absolute periods; after a stall, the next period from now (no burst of drains).
        next_ns = (next_ns + POLL_NS).max(now_ns());
        let _ = sleep_until_ns(next_ns);
    }
}

fn open(instance: &str) -> Result<Taps, String> {
    let ipc = Ipc::new(instance, "skyloop-recorder").map_err(|e| e.to_string())?;
    let err = |e: skyloop_runtime::ports::PortError| e.to_string();
    let mut events = Vec::new();
    for source in EventSource::ALL {
        events.push((
            source,
            ipc.polling_receiver(Topic::Events(source)).map_err(err)?,
        ));
    }
    let truth = ipc.polling_receiver(Topic::Truth).map_err(err)?;
    let estimate = ipc.polling_receiver(Topic::Estimate).map_err(err)?;
    let command = ipc.polling_receiver(Topic::Command).map_err(err)?;
    let measurement = ipc.polling_receiver(Topic::Measurement).map_err(err)?;
    Ok(Taps {
        measurement,
        truth,
        estimate,
        command,
        events,
        _ipc: ipc,
    })
}

fn drain_all(
    taps: &Taps,
    queue: &SyncSender<Tapped>,
    behind: &Behind,
) -> Result<(), TransferError> {
    // Events first: a start or a take-over is written before the ticks it explains.
    for (source, rx) in &taps.events {
        drain(rx, Topic::Events(*source), 16, queue, behind, |e, t| {
            Tapped::Event(*source, Box::new(e), t)
        })?;
    }
    drain(
        &taps.measurement,
        Topic::Measurement,
        SUBSCRIBER_BUFFER,
        queue,
        behind,
        Tapped::Measurement,
    )?;
    drain(
        &taps.truth,
        Topic::Truth,
        SUBSCRIBER_BUFFER,
        queue,
        behind,
        Tapped::Truth,
    )?;
    drain(
        &taps.estimate,
        Topic::Estimate,
        SUBSCRIBER_BUFFER,
        queue,
        behind,
        Tapped::Estimate,
    )?;
    drain(
        &taps.command,
        Topic::Command,
        SUBSCRIBER_BUFFER,
        queue,
        behind,
        Tapped::Command,
    )?;
    Ok(())
}

/// Takes everything waiting on `rx`. A drain that takes a whole buffer's worth may have
/// met a buffer that overflowed: the topic is marked as behind.
fn drain<T: skyloop_runtime::ports::Message>(
    rx: &Receiver<T>,
    topic: Topic,
    buffer: usize,
    queue: &SyncSender<Tapped>,
    behind: &Behind,
    wrap: impl Fn(T, u64) -> Tapped,
) -> Result<(), TransferError> {
    let mut taken = 0usize;
    while let Some(message) = rx.try_receive()? {
        taken += 1;
        match queue.try_send(wrap(message, now_ns())) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                behind.dropped[topic_index(topic)].fetch_add(1, Ordering::Relaxed);
                behind.mark(topic);
            }
            // The writer has gone (it failed): nothing more to record.
            Err(TrySendError::Disconnected(_)) => return Ok(()),
        }
    }
    if taken >= buffer {
        behind.mark(topic);
    }
    Ok(())
}
