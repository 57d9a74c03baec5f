//! The event topics with real iceoryx2 ports in one process: an [`EventWriter`] stamps
//! its events 0, 1, 2, …; a reader that joins after they were published gets them all
//! from the topic's history once the writer refreshes its connections; a text too long
//! for the message is refused, not cut; and the shared memory of an event service stays
//! a few MB although each event is ≈ 33 kB.

use skyloop_runtime::events::{EventError, EventWriter, StartedBuilder};
use skyloop_runtime::ports::{instance_files, remove_instance_leftovers, Ipc, Receiver};
use skyloop_runtime::service::Role;
use skyloop_shared_types::messages::{
    EventSource, ServiceEvent, ServiceEventKind, StartedInfo, Topic, EVENT_TEXT_BYTES, NO_TICK,
};
use std::os::unix::fs::MetadataExt;
use std::time::Duration;

/// A test's instance name; its leftovers are removed on drop, also when the test fails.
struct Instance(String);

impl Instance {
    fn new(test: &str) -> Self {
        Self(format!("events{}{test}", std::process::id()))
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        let _ = remove_instance_leftovers(&self.0);
    }
}

/// Everything `rx` holds now (waiting up to `within` for the first one).
fn drain(rx: &Receiver<ServiceEvent>, within: Duration) -> Vec<ServiceEvent> {
    let _ = rx.wait(within);
    let mut got = Vec::new();
    while let Some(e) = rx.try_receive().unwrap() {
        got.push(e);
    }
    got
}

fn info(n: usize) -> StartedInfo {
    StartedBuilder::new(Role::Plant, "test")
        .option("n", n)
        .build()
}

#[test]
fn a_late_reader_gets_the_history_after_a_refresh_in_order() {
    let instance = Instance::new("history");
    let name = &instance.0;
    {
        let node = Ipc::new(name, "writer").unwrap();
        let mut writer = EventWriter::open(&node, EventSource::Plant).unwrap();
        for n in 0..3 {
            writer.started(&info(n)).unwrap();
        }
        assert_eq!(writer.published(), 3);
        let reader_node = Ipc::new(name, "late-reader").unwrap();
        let rx = reader_node
            .receiver::<ServiceEvent>(Topic::Events(EventSource::Plant))
            .unwrap();
        writer.refresh().unwrap();
        let got = drain(&rx, Duration::from_secs(1));
        let sequences: Vec<u64> = got.iter().map(|e| e.sequence).collect();
        assert_eq!(sequences, [0, 1, 2], "the history, oldest first");
        for (n, e) in got.iter().enumerate() {
            assert_eq!(e.kind, ServiceEventKind::Started);
            assert_eq!((e.tick, e.pid), (NO_TICK, std::process::id()));
            assert!(e.publish_ns > 0);
            let back: StartedInfo = serde_json::from_str(e.text.as_str().unwrap()).unwrap();
            assert_eq!(back, info(n));
        }
        assert!(got.windows(2).all(|w| w[0].publish_ns <= w[1].publish_ns));

        // What one event service costs in /dev/shm (writer and one reader connected).
        let (mut apparent, mut allocated) = (0u64, 0u64);
        for file in instance_files(name) {
            if let Ok(m) = std::fs::metadata(format!("/dev/shm/{file}")) {
                apparent += m.len();
                allocated += m.blocks() * 512;
            }
        }
        println!(
            "instance /dev/shm with one event service: {:.2} MB apparent, {:.2} MB allocated (du)",
            apparent as f64 / 1e6,
            allocated as f64 / 1e6
        );
        assert!(apparent < 8_000_000, "{apparent} bytes in /dev/shm");
    }
}

#[test]
fn a_text_that_does_not_fit_is_refused_and_costs_no_sequence_number() {
    let instance = Instance::new("toolong");
    let name = &instance.0;
    {
        let node = Ipc::new(name, "writer").unwrap();
        let mut writer = EventWriter::open(&node, EventSource::Observer).unwrap();
        let huge = StartedBuilder::new(Role::Observer, "test")
            .option("padding", "x".repeat(EVENT_TEXT_BYTES))
            .build();
        let e = writer.started(&huge).unwrap_err();
        assert!(matches!(e, EventError::TooLong(_)), "{e:?}");
        assert_eq!(writer.published(), 0);
        writer.started(&info(0)).unwrap();
        assert_eq!(writer.published(), 1);
    }
}
