//! The recorder's writer without a loop: synthetic ticks (Measurement, Truth, Estimate,
//! Command with noisy values, so that compression is realistic; start and take-over
//! events) fed to a `Sink` in the orders the reader produces — one drain per topic, in
//! batches of one tick (real time) or of many (lockstep) — and the files read back.
//! They prove that segments hold exactly ticks [a, b) cut at keyframe ticks, that the
//! arrival order does not change the split, that no segment exceeds `--max-size`, that
//! `--keep` counts the segment being written, and that every segment carries the start
//! events and the law in force.

use skyloop_recorder::sink::{Progress, Sink};
use skyloop_recorder::taps::{Behind, Tapped, TappedMessage, TAPS};
use skyloop_recorder::{SegmentPolicy, SinkReport, TopicSelection};
use skyloop_recording::{read_recording, Recordable};
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, Measurement, MessageHeader, ServiceEvent, ServiceEventKind,
    Truth, SENSOR_CHANNELS,
};
use skyloop_shared_types::state::VehicleState;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A small deterministic generator (xorshift) of noisy values.
struct Noise(u64);

impl Noise {
    fn f64(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    fn array<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.f64())
    }
}

fn slot(topic: &str) -> usize {
    TAPS.iter().position(|t| t.mcap_topic == topic).unwrap()
}

fn header(tick: u64) -> MessageHeader {
    MessageHeader {
        tick,
        sim_time_ns: tick * 1_000_000,
        ..MessageHeader::default()
    }
}

/// The four messages of `tick`, one per data topic, in topic order.
fn tick_messages(tick: u64, noise: &mut Noise) -> Vec<(usize, TappedMessage)> {
    let state = VehicleState {
        position: noise.array(),
        velocity: noise.array(),
    };
    let m = Measurement {
        header: header(tick),
        sensors: noise.array::<SENSOR_CHANNELS>(),
        state,
        applied_current_a: noise.array(),
        current_a: noise.array(),
    };
    let t = Truth {
        header: header(tick),
        state,
        applied_current_a: noise.array(),
        body_acceleration: noise.array(),
        status: Default::default(),
    };
    let e = Estimate {
        header: header(tick),
        state,
        variance: VehicleState {
            position: noise.array(),
            velocity: noise.array(),
        },
        nis: noise.f64(),
        nis_dof: 17,
        status: Default::default(),
        stamps: Default::default(),
    };
    let c = Command {
        header: header(tick),
        current_a: noise.array(),
        law_name: Command::encode_law_name("skyhook-linear"),
        status: Default::default(),
        stamps: Default::default(),
    };
    vec![
        (slot(Measurement::TOPIC), TappedMessage::Data(Box::new(m))),
        (slot(Truth::TOPIC), TappedMessage::Data(Box::new(t))),
        (slot(Estimate::TOPIC), TappedMessage::Data(Box::new(e))),
        (slot(Command::TOPIC), TappedMessage::Data(Box::new(c))),
    ]
}

fn event(kind: ServiceEventKind, pid: u32, sequence: u64, tick: u64) -> ServiceEvent {
    let mut e = ServiceEvent::new(kind);
    e.pid = pid;
    e.sequence = sequence;
    e.tick = tick;
    e
}

/// Feeds ticks `0..ticks` the way the reader drains: `batch` ticks per drain, each
/// drain topic after topic (all measurements of the batch, then all truths, …); start
/// events before tick 0, a take-over at tick 0 and at `swap_tick`. Returns the report.
fn record(
    policy: SegmentPolicy,
    ticks: u64,
    batch: u64,
    swap_tick: u64,
    mut after_each: impl FnMut(&Path),
) -> SinkReport {
    let dir = policy.out.parent().unwrap().to_path_buf();
    let segments = skyloop_recorder::segments::Segments::new(policy, false).unwrap();
    let mut sink = Sink::new(
        segments,
        BTreeMap::from([("instance".to_string(), "test".to_string())]),
        &TopicSelection::default(),
        Arc::new(Progress::default()),
    );
    let behind = Behind::default();
    let mut noise = Noise(0x2545_f491_4f6c_dd1d);
    let mut log_ns = 1_000_000_000u64;
    let take = |sink: &mut Sink, slot: usize, message: TappedMessage, log_ns: u64| {
        sink.take(
            Tapped {
                slot,
                log_time_ns: log_ns,
                message,
            },
            &behind,
        )
        .unwrap();
    };
    for (i, source) in [
        EventSource::Plant,
        EventSource::Observer,
        EventSource::Controller,
    ]
    .into_iter()
    .enumerate()
    {
        let e = event(
            ServiceEventKind::Started,
            100 + i as u32,
            0,
            skyloop_shared_types::messages::NO_TICK,
        );
        take(
            &mut sink,
            slot(&format!("/events/{}", source.name())),
            TappedMessage::Event(source, Box::new(e)),
            log_ns,
        );
    }
    let mut start = 0;
    while start < ticks {
        let end = (start + batch).min(ticks);
        let mut per_topic: Vec<Vec<(usize, TappedMessage)>> = (0..4).map(|_| Vec::new()).collect();
        for tick in start..end {
            for (i, m) in tick_messages(tick, &mut noise).into_iter().enumerate() {
                per_topic[i].push(m);
            }
        }
        // The law manager's take-overs, drained first (events come first in a drain).
        for tick in start..end {
            if tick == 0 || tick == swap_tick {
                let e = event(
                    ServiceEventKind::LawTookOver,
                    102,
                    u64::from(tick != 0),
                    tick,
                );
                take(
                    &mut sink,
                    slot("/events/laws"),
                    TappedMessage::Event(EventSource::Laws, Box::new(e)),
                    log_ns,
                );
            }
        }
        for topic in per_topic {
            for (slot, m) in topic {
                take(&mut sink, slot, m, log_ns);
            }
        }
        log_ns += batch * 1_000_000;
        start = end;
        after_each(&dir);
    }
    sink.finish(&behind).unwrap()
}

fn policy(
    dir: &Path,
    max_bytes: Option<u64>,
    split_every_ticks: Option<u64>,
    keep_bytes: Option<u64>,
) -> SegmentPolicy {
    SegmentPolicy {
        max_bytes,
        split_every_ticks,
        keyframe_every_ticks: 500,
        keep_bytes,
        ..SegmentPolicy::single(dir.join("drive.mcap"))
    }
}

/// The ticks of every data message in `file`, per topic.
fn ticks_in(file: &Path) -> BTreeMap<String, BTreeSet<u64>> {
    let rec = read_recording(file).unwrap();
    assert!(rec.damage.is_none(), "{}: {:?}", file.display(), rec.damage);
    let mut out: BTreeMap<String, BTreeSet<u64>> = BTreeMap::new();
    for m in &rec.messages {
        if ["/measurement", "/truth", "/estimate", "/command"].contains(&m.topic.as_str()) {
            out.entry(m.topic.clone())
                .or_default()
                .insert(u64::from(m.sequence));
        }
    }
    out
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

#[test]
fn segments_cut_by_time_hold_exactly_their_ticks_whatever_the_arrival_order() {
    let mut splits = Vec::new();
    for batch in [1, 37, 200] {
        let dir = tempfile::tempdir().unwrap();
        let report = record(
            policy(dir.path(), None, Some(1000), None),
            3600,
            batch,
            1700,
            |_| {},
        );
        let got: Vec<(Option<u64>, Option<u64>, String)> = report
            .segments
            .iter()
            .map(|s| (s.first_tick, s.end_tick, s.cut.clone()))
            .collect();
        assert_eq!(
            got,
            vec![
                (Some(0), Some(1000), "time".to_string()),
                (Some(1000), Some(2000), "time".to_string()),
                (Some(2000), Some(3000), "time".to_string()),
                (Some(3000), Some(3600), "end".to_string()),
            ],
            "batch {batch}"
        );
        assert_eq!(report.late_messages, 0);
        for s in &report.segments {
            let (a, b) = (s.first_tick.unwrap(), s.end_tick.unwrap());
            let ticks = ticks_in(&s.path);
            assert_eq!(ticks.len(), 4, "{}", s.path.display());
            for (topic, t) in ticks {
                assert_eq!(
                    t,
                    (a..b).collect::<BTreeSet<u64>>(),
                    "{topic} in {}",
                    s.path.display()
                );
            }
        }
        splits.push(got);
    }
    assert!(splits.windows(2).all(|p| p[0] == p[1]));
}

#[test]
fn every_segment_carries_the_start_events_and_the_law_in_force() {
    let dir = tempfile::tempdir().unwrap();
    let report = record(
        policy(dir.path(), None, Some(1000), None),
        2500,
        50,
        1700,
        |_| {},
    );
    assert_eq!(report.segments.len(), 3);
    for (i, s) in report.segments.iter().enumerate() {
        let rec = read_recording(&s.path).unwrap();
        let meta: BTreeMap<&str, &BTreeMap<String, String>> =
            rec.metadata.iter().map(|(n, m)| (n.as_str(), m)).collect();
        assert_eq!(meta["skyloop"]["segment"], (i + 1).to_string());
        for service in ["plant", "observer", "controller"] {
            let started = meta
                .get(format!("started/{service}").as_str())
                .unwrap_or_else(|| panic!("segment {}: no started/{service}", i + 1));
            let record: <ServiceEvent as Recordable>::Record =
                serde_json::from_str(&started["event"]).unwrap();
            let e = ServiceEvent::from_record(record).unwrap();
            assert_eq!(e.kind, ServiceEventKind::Started);
        }
        // The last take-over before the segment's first tick.
        let law = meta["law_in_force"];
        let expected_tick = if s.first_tick.unwrap() > 1700 {
            "1700"
        } else {
            "0"
        };
        // A segment's head has the law in force when it opened; a take-over inside it is
        // written as it comes (a later record of the same name).
        let first_law = rec
            .metadata
            .iter()
            .find(|(n, _)| n == "law_in_force")
            .map(|(_, m)| m["tick"].clone())
            .unwrap();
        if i > 0 {
            assert_eq!(first_law, expected_tick, "segment {}", i + 1);
        }
        assert!(law.contains_key("event"));
        assert_eq!(
            meta["segment"]["first_tick"],
            s.first_tick.unwrap().to_string()
        );
    }
}

#[test]
fn no_segment_exceeds_max_size_and_cuts_fall_on_keyframe_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let max = 400_000;
    let mut p = policy(dir.path(), Some(max), None, None);
    // ≈ 1.5 kB per tick: a segment holds ≈ 250 ticks, several keyframe periods.
    p.keyframe_every_ticks = 50;
    let report = record(p, 3000, 25, 1700, |_| {});
    assert!(report.segments.len() >= 4, "{:?}", report.segments);
    for s in &report.segments {
        let size = std::fs::metadata(&s.path).unwrap().len();
        assert!(size <= max, "{} is {size} bytes > {max}", s.path.display());
        assert_eq!(size, s.bytes);
        let first = s.first_tick.unwrap();
        if s.cut != "end" {
            assert!(s.cut == "size" && s.end_tick.unwrap() % 50 == 0, "{:?}", s);
        }
        let ticks = ticks_in(&s.path);
        for t in ticks.values() {
            assert_eq!(t.first(), Some(&first));
        }
    }
    assert_eq!(report.forced_cuts, 0);
    // Not wasteful: a segment cut by size holds more than half of what it may.
    let fullest = report.segments.iter().map(|s| s.bytes).max().unwrap();
    println!(
        "segments (bytes): {:?}",
        report.segments.iter().map(|s| s.bytes).collect::<Vec<_>>()
    );
    assert!(fullest > max / 2, "{fullest}");
}

#[test]
fn a_max_size_below_the_keyframe_period_forces_cuts_between_keyframes_and_is_never_exceeded() {
    let dir = tempfile::tempdir().unwrap();
    let max = 150_000;
    let mut p = policy(dir.path(), Some(max), None, None);
    p.keyframe_every_ticks = 100_000;
    let report = record(p, 3000, 40, 1700, |_| {});
    assert!(report.forced_cuts >= 2, "{report:?}");
    for s in &report.segments {
        assert!(s.bytes <= max, "{:?}", s);
    }
}

#[test]
fn keep_counts_the_segment_being_written() {
    let dir = tempfile::tempdir().unwrap();
    let keep = 1_000_000;
    let mut largest_on_disk = 0;
    let report = record(
        policy(dir.path(), Some(300_000), None, Some(keep)),
        8000,
        20,
        1700,
        |dir| {
            let total: u64 = files_in(dir)
                .iter()
                .filter(|p| !p.to_string_lossy().ends_with(".lock"))
                .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
                .sum();
            largest_on_disk = largest_on_disk.max(total);
        },
    );
    assert!(report.removed_files.len() >= 3, "{report:?}");
    assert!(
        largest_on_disk <= keep,
        "{largest_on_disk} bytes on disk for --keep {keep}"
    );
    let left: u64 = files_in(dir.path())
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert!(
        left <= keep && left == report.bytes,
        "{left} {}",
        report.bytes
    );
}

#[test]
fn ticks_that_go_back_start_a_segment() {
    let dir = tempfile::tempdir().unwrap();
    let segments = skyloop_recorder::segments::Segments::new(
        policy(dir.path(), None, Some(100_000), None),
        false,
    )
    .unwrap();
    let mut sink = Sink::new(
        segments,
        BTreeMap::new(),
        &TopicSelection::default(),
        Arc::new(Progress::default()),
    );
    let behind = Behind::default();
    let mut noise = Noise(7);
    for tick in (5000..6000).chain(0..700) {
        for (slot, m) in tick_messages(tick, &mut noise) {
            sink.take(
                Tapped {
                    slot,
                    log_time_ns: tick,
                    message: m,
                },
                &behind,
            )
            .unwrap();
        }
    }
    let report = sink.finish(&behind).unwrap();
    let cuts: Vec<(Option<u64>, Option<u64>, &str)> = report
        .segments
        .iter()
        .map(|s| (s.first_tick, s.end_tick, s.cut.as_str()))
        .collect();
    assert_eq!(
        cuts,
        vec![
            (Some(5000), Some(6000), "restart"),
            (Some(0), Some(700), "end")
        ]
    );
}

#[test]
fn a_take_over_long_before_the_first_tick_recorded_does_not_cut() {
    // A recorder that joins a running loop gets the last take-over (tick 0) from the
    // event topic's history, then ticks from 700000 on.
    let dir = tempfile::tempdir().unwrap();
    let segments = skyloop_recorder::segments::Segments::new(
        policy(dir.path(), Some(2_000_000), Some(1000), None),
        false,
    )
    .unwrap();
    let mut sink = Sink::new(
        segments,
        BTreeMap::new(),
        &TopicSelection::default(),
        Arc::new(Progress::default()),
    );
    let behind = Behind::default();
    let e = event(ServiceEventKind::LawTookOver, 7, 0, 0);
    sink.take(
        Tapped {
            slot: slot("/events/laws"),
            log_time_ns: 0,
            message: TappedMessage::Event(EventSource::Laws, Box::new(e)),
        },
        &behind,
    )
    .unwrap();
    let mut noise = Noise(11);
    for tick in 700_000..700_900 {
        for (slot, m) in tick_messages(tick, &mut noise) {
            sink.take(
                Tapped {
                    slot,
                    log_time_ns: tick,
                    message: m,
                },
                &behind,
            )
            .unwrap();
        }
    }
    let report = sink.finish(&behind).unwrap();
    let cuts: Vec<(Option<u64>, Option<u64>, &str)> = report
        .segments
        .iter()
        .map(|s| (s.first_tick, s.end_tick, s.cut.as_str()))
        .collect();
    assert_eq!(cuts, vec![(Some(700_000), Some(700_900), "end")]);
}
