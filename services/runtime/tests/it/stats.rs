//! The stats path in one process with real iceoryx2 ports: a [`StatsPublisher`] publishes
//! what a [`StatsCollector`] made of the samples a [`StatsFeed`] was handed; a
//! [`StatsReader`] that opens after the first publication gets it from the topic's
//! history as soon as the writer publishes again (iceoryx2 connects a new reader on the
//! writer's next send: at most a second later), followed by the new one.

use skyloop_runtime::ports::remove_instance_leftovers;
use skyloop_runtime::service::Role;
use skyloop_runtime::stats::{stats_feed, LoopSample, StatsCollector, StatsPublisher, StatsReader};
use skyloop_shared_types::config::LatencyStage;
use skyloop_shared_types::messages::{StatsSource, StepStamps};
use skyloop_shared_types::timing::StepTiming;

struct Instance(String);

impl Drop for Instance {
    fn drop(&mut self) {
        let _ = remove_instance_leftovers(&self.0);
    }
}

fn step(tick: u64, e2e_ns: u64) -> LoopSample {
    let t0 = 1_000_000 * (tick + 1);
    LoopSample::timing(StepTiming {
        tick,
        stamps: StepStamps {
            release_ns: t0,
            plant_wake_ns: t0 + 1,
            measurement_publish_ns: t0 + 2,
            observer_input_ns: t0 + 3,
            estimate_publish_ns: t0 + 4,
            controller_input_ns: t0 + 5,
            command_publish_ns: t0 + 6,
        },
        command_arrival_ns: t0 + e2e_ns,
    })
}

#[test]
fn a_late_reader_gets_the_latest_stats_then_each_new_one() {
    let instance = Instance(format!("stats{}", std::process::id()));
    let (mut feed, drain) = stats_feed(64);
    let mut collector = StatsCollector::new(StatsSource::Plant, drain, 0, 0);
    let mut publisher = StatsPublisher::open(&instance.0, Role::Plant);
    for k in 0..10 {
        feed.push(step(k, 200_000));
    }
    let first = collector.collect(1_000_000_000, |s| s.counters.handled = 10);
    publisher.publish(&first);

    let mut reader = StatsReader::open(&instance.0, "stats-reader").unwrap();
    reader.poll().unwrap();
    assert!(
        reader.latest(StatsSource::Plant).is_none(),
        "not connected yet"
    );

    feed.push(step(10, 900_000));
    let second = collector.collect(2_000_000_000, |s| s.counters.handled = 11);
    publisher.publish(&second);
    let mut seen = Vec::new();
    reader.poll_each(|s| seen.push(*s)).unwrap();
    assert_eq!(seen, [first, second], "the history, then the new one");
    assert!(reader.latest(StatsSource::Observer).is_none());
    let latest = reader.latest(StatsSource::Plant).unwrap();
    let e2e = &latest.stages[LatencyStage::EndToEnd.index()];
    assert_eq!((e2e.window.count, e2e.total.count), (1, 11));
    assert_eq!(latest.counters.handled_in_window, 1);
}
