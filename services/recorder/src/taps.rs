//! The recorder's reading side: one thread with its own iceoryx2 node and a subscriber on
//! every chosen topic of the instance, which copies each message out of shared memory
//! with its receive time and hands it to the writer thread through a bounded queue. It
//! does nothing else, so that it empties the subscribers' buffers far faster than the
//! loop fills them, even in lockstep; encoding and compression happen on the writer
//! thread. It polls (every [`POLL_NS`]) instead of listening, so that the loop's writers
//! do not notify it: a reader beside the loop adds nothing to the loop's path.
//!
//! The publishers never wait for it: iceoryx2 overwrites the oldest sample of a full
//! subscriber buffer (safe overflow). When that may have happened (a drain found a full
//! buffer) or the queue to the writer was full, the topic is marked as having fallen
//! behind, and the writer names the cause of the gap it then sees in the ticks.
//!
//! **Adding a topic is one entry in [`TAPS`]**: its `--topics` group
//! ([`crate::topics::GROUPS`]), its MCAP topic and how to open its subscriber
//! (`open: |ipc| data_tap::<Message>(ipc, Topic::…)` for any message type with a
//! `skyloop_recording::Recordable` impl, whose ticks the writer then follows for gaps and
//! cuts). The keyframe topics `/keyframe/observer` and `/keyframe/controller` (group
//! `keyframes`) have their own taps ([`crate::keyframe_taps`]).

use crate::topics::TopicSelection;
use skyloop_recording::{Recordable, RecordingError, RecordingWriter};
use skyloop_runtime::clock::{now_ns, sleep_until_ns};
use skyloop_runtime::ports::{Ipc, Message, PortError, Receiver, TransferError, SUBSCRIBER_BUFFER};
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

/// Events a drain takes at most at once (the event topics' subscriber buffer).
const EVENT_BUFFER: usize = 16;

/// One tap: a topic the recorder can subscribe to.
pub struct TapEntry {
    /// The `--topics` group that selects it.
    pub group: &'static str,
    /// Its MCAP topic.
    pub mcap_topic: &'static str,
    /// Opens its subscriber on the instance's node.
    pub open: fn(&Ipc) -> Result<Box<dyn Tap>, PortError>,
}

impl TapEntry {
    /// The tap of `mcap_topic`, selected by `group`, opened by `open`.
    const fn new(
        group: &'static str,
        mcap_topic: &'static str,
        open: fn(&Ipc) -> Result<Box<dyn Tap>, PortError>,
    ) -> Self {
        Self {
            group,
            mcap_topic,
            open,
        }
    }
}

/// Every topic the recorder can record, in the order their subscribers are opened and
/// drained. The measurement is last: the plant waits for its readers on that topic, so
/// once it sees the recorder there every other subscriber is up. Events come first, so
/// that a start or a take-over is written before the ticks it explains.
pub const TAPS: &[TapEntry] = &[
    TapEntry::new("events", "/events/plant", |ipc| {
        event_tap(ipc, EventSource::Plant)
    }),
    TapEntry::new("events", "/events/observer", |ipc| {
        event_tap(ipc, EventSource::Observer)
    }),
    TapEntry::new("events", "/events/controller", |ipc| {
        event_tap(ipc, EventSource::Controller)
    }),
    TapEntry::new("events", "/events/laws", |ipc| {
        event_tap(ipc, EventSource::Laws)
    }),
    TapEntry::new("truth", "/truth", |ipc| {
        data_tap::<Truth>(ipc, Topic::Truth)
    }),
    TapEntry::new("estimate", "/estimate", |ipc| {
        data_tap::<Estimate>(ipc, Topic::Estimate)
    }),
    TapEntry::new("command", "/command", |ipc| {
        data_tap::<Command>(ipc, Topic::Command)
    }),
    TapEntry::new(
        "keyframes",
        "/keyframe/observer",
        crate::keyframe_taps::observer_keyframe_tap,
    ),
    TapEntry::new(
        "keyframes",
        "/keyframe/controller",
        crate::keyframe_taps::controller_keyframe_tap,
    ),
    TapEntry::new("measurement", "/measurement", |ipc| {
        data_tap::<Measurement>(ipc, Topic::Measurement)
    }),
];

/// A message of the loop as the writer sees it, whatever its type.
pub trait DataMessage: Send {
    /// Its tick.
    fn tick(&self) -> u64;
    /// Whether one comes every tick (the writer then follows its ticks for gaps).
    fn every_tick(&self) -> bool {
        true
    }
    /// Its MCAP topic.
    fn topic(&self) -> &'static str;
    /// Writes it at `log_time_ns`.
    fn write(&self, writer: &mut RecordingWriter, log_time_ns: u64) -> Result<(), RecordingError>;
    /// The bytes of its JSON record (computed: it encodes the record into a counter).
    fn json_bytes(&self) -> u64;
    /// The JSON Schema of its channel, as the recording stores it, bytes.
    fn schema_bytes(&self) -> u64;
}

impl<M: Recordable + Send> DataMessage for M {
    fn tick(&self) -> u64 {
        Recordable::tick(self)
    }

    fn topic(&self) -> &'static str {
        M::TOPIC
    }

    fn write(&self, writer: &mut RecordingWriter, log_time_ns: u64) -> Result<(), RecordingError> {
        writer.write(self, log_time_ns)
    }

    fn json_bytes(&self) -> u64 {
        json_bytes(&self.to_record())
    }

    fn schema_bytes(&self) -> u64 {
        json_bytes(&skyloop_recording::records::json_schema::<M>())
    }
}

/// The bytes `value` takes as JSON (counted, not stored).
pub fn json_bytes<T: serde::Serialize>(value: &T) -> u64 {
    struct Count(u64);
    impl std::io::Write for Count {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0 += buf.len() as u64;
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut count = Count(0);
    // Serializing into a counter cannot fail for the records' plain data.
    let _ = serde_json::to_writer(&mut count, value);
    count.0
}

/// What the reader hands the writer.
pub enum TappedMessage {
    /// A message of the loop (boxed: one type per tap).
    Data(Box<dyn DataMessage>),
    /// A service's event (boxed: 33 kB, and rare).
    Event(EventSource, Box<ServiceEvent>),
}

/// One message read, with its tap and its receive time.
pub struct Tapped {
    /// Index of its tap in [`TAPS`].
    pub slot: usize,
    /// Receive time, CLOCK_MONOTONIC ns.
    pub log_time_ns: u64,
    /// The message.
    pub message: TappedMessage,
}

/// Per tap: set when messages may have been lost since the writer last looked, and
/// counts of messages the queue refused.
pub struct Behind {
    flags: Vec<AtomicBool>,
    dropped: Vec<AtomicU64>,
}

impl Default for Behind {
    fn default() -> Self {
        Self {
            flags: TAPS.iter().map(|_| AtomicBool::new(false)).collect(),
            dropped: TAPS.iter().map(|_| AtomicU64::new(0)).collect(),
        }
    }
}

impl Behind {
    /// A message of tap `slot` could not be handed to the writer (its queue was full).
    fn note_dropped(&self, slot: usize) {
        self.dropped[slot].fetch_add(1, Ordering::Relaxed);
        self.mark(slot);
    }

    fn mark(&self, slot: usize) {
        self.flags[slot].store(true, Ordering::Relaxed);
    }

    /// True if the tap `slot` may have lost messages since the last call (and clears it).
    pub fn take(&self, slot: usize) -> bool {
        self.flags[slot].swap(false, Ordering::Relaxed)
    }

    /// Messages of the tap `slot` dropped because the queue to the writer was full.
    pub fn dropped(&self, slot: usize) -> u64 {
        self.dropped[slot].load(Ordering::Relaxed)
    }
}

/// Where a tap's messages go: the queue to the writer, as [`Tapped`] of its slot, and the
/// tap's entry in [`Behind`] when the queue refuses one.
pub struct Outlet<'q> {
    /// Index of the tap in [`TAPS`].
    pub slot: usize,
    queue: &'q SyncSender<Tapped>,
    behind: &'q Behind,
}

impl Outlet<'_> {
    /// Hands `message`, received now, to the writer; false when the writer has gone (it
    /// failed: nothing more to record). A full queue drops it and marks the tap behind.
    pub(crate) fn hand_over(&self, message: TappedMessage) -> bool {
        let tapped = Tapped {
            slot: self.slot,
            log_time_ns: now_ns(),
            message,
        };
        match self.queue.try_send(tapped) {
            Ok(()) => true,
            Err(TrySendError::Full(_)) => {
                self.behind.note_dropped(self.slot);
                true
            }
            Err(TrySendError::Disconnected(_)) => false,
        }
    }
}

/// An open subscriber, drained by the reader thread.
pub trait Tap {
    /// Takes everything waiting into `outlet`.
    fn drain(&self, outlet: &Outlet<'_>) -> Result<(), TransferError>;
}

struct DataTap<M: Message> {
    rx: Receiver<M>,
}

/// A tap on the data topic `topic` of message type `M`.
pub fn data_tap<M: Message + Recordable + Send>(
    ipc: &Ipc,
    topic: Topic,
) -> Result<Box<dyn Tap>, PortError> {
    Ok(Box::new(DataTap::<M> {
        rx: ipc.polling_receiver(topic)?,
    }))
}

impl<M: Message + Recordable + Send> Tap for DataTap<M> {
    fn drain(&self, outlet: &Outlet<'_>) -> Result<(), TransferError> {
        drain(&self.rx, SUBSCRIBER_BUFFER, outlet, |m| {
            TappedMessage::Data(Box::new(m))
        })
    }
}

struct EventTap {
    source: EventSource,
    rx: Receiver<ServiceEvent>,
}

fn event_tap(ipc: &Ipc, source: EventSource) -> Result<Box<dyn Tap>, PortError> {
    Ok(Box::new(EventTap {
        source,
        rx: ipc.polling_receiver(Topic::Events(source))?,
    }))
}

impl Tap for EventTap {
    fn drain(&self, outlet: &Outlet<'_>) -> Result<(), TransferError> {
        drain(&self.rx, EVENT_BUFFER, outlet, |e| {
            TappedMessage::Event(self.source, Box::new(e))
        })
    }
}

/// Takes everything waiting on `rx`. A drain that takes a whole buffer's worth may have
/// met a buffer that overflowed: the tap is marked as behind.
fn drain<T: Message>(
    rx: &Receiver<T>,
    buffer: usize,
    outlet: &Outlet<'_>,
    wrap: impl Fn(T) -> TappedMessage,
) -> Result<(), TransferError> {
    let mut taken = 0usize;
    while let Some(message) = rx.try_receive()? {
        taken += 1;
        if !outlet.hand_over(wrap(message)) {
            return Ok(());
        }
    }
    if taken >= buffer {
        outlet.behind.mark(outlet.slot);
    }
    Ok(())
}

/// The subscribers of one instance: (slot, tap), and the node, dropped after its ports.
struct Taps {
    taps: Vec<(usize, Box<dyn Tap>)>,
    _ipc: Ipc,
}

fn open(instance: &str, topics: &TopicSelection) -> Result<Taps, String> {
    let ipc = Ipc::new(instance, "skyloop-recorder").map_err(|e| e.to_string())?;
    let mut taps = Vec::new();
    for (slot, entry) in TAPS.iter().enumerate() {
        if topics.has(entry.group) {
            let tap = (entry.open)(&ipc).map_err(|e| format!("{}: {e}", entry.mcap_topic))?;
            taps.push((slot, tap));
        }
    }
    Ok(Taps { taps, _ipc: ipc })
}

/// The reader thread's result: an error that ended it, if any.
pub type TapResult = Result<(), String>;

/// Opens the chosen subscribers of `instance`, signals `ready`, then copies messages into
/// `queue` until `stop`; a last drain after the stop takes what the loop published
/// before it.
pub fn run(
    instance: &str,
    topics: TopicSelection,
    queue: SyncSender<Tapped>,
    behind: Arc<Behind>,
    stop: Shutdown,
    ready: std::sync::mpsc::Sender<Result<(), String>>,
) -> TapResult {
    let taps = match open(instance, &topics) {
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
        for (slot, tap) in &taps.taps {
            let outlet = Outlet {
                slot: *slot,
                queue: &queue,
                behind: &behind,
            };
            tap.drain(&outlet)
                .map_err(|e| format!("{}: {e}", TAPS[*slot].mcap_topic))?;
        }
        if last_pass {
            return Ok(());
        }
        // Absolute periods; after a stall, the next period from now (no burst of drains).
        next_ns = (next_ns + POLL_NS).max(now_ns());
        let _ = sleep_until_ns(next_ns);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topics::GROUPS;

    #[test]
    fn every_tap_belongs_to_a_group_and_its_topic_is_unique() {
        for entry in TAPS {
            assert!(
                GROUPS.iter().any(|(g, _)| *g == entry.group),
                "{}: group {}",
                entry.mcap_topic,
                entry.group
            );
            assert_eq!(
                TAPS.iter()
                    .filter(|e| e.mcap_topic == entry.mcap_topic)
                    .count(),
                1
            );
        }
        assert_eq!(
            TAPS.last().unwrap().mcap_topic,
            "/measurement",
            "opened last"
        );
    }

    #[test]
    fn json_bytes_counts_what_serde_json_writes() {
        let value = serde_json::json!({"a": [1.5, -0.0, "x"], "b": null});
        assert_eq!(
            json_bytes(&value),
            serde_json::to_vec(&value).unwrap().len() as u64
        );
    }
}
