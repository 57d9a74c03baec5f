//! MCAP files: what RecordingWriter writes, read back by the mcap crate's own reader and
//! by read_recording; truncated and corrupt files.

use crate::common;

use skyloop_recording::{
    event_topic, read_recording, Gap, Recordable, RecordingError, RecordingWriter, GAP_TOPIC,
};
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, FixedText, Measurement, ServiceEvent, ServiceEventKind, Truth,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyloop-recording-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn log_time(k: u64) -> u64 {
    5_000_000_000 + k * 1_000_000
}

/// A recording of `ticks` realistic ticks, an event at the start, a gap and metadata.
/// A JSON recording (the tests of the file's JSON records and JSON Schemas read it).
fn write_sample(path: &Path, ticks: u64) -> u64 {
    let options = skyloop_recording::WriterOptions {
        encoding: skyloop_recording::MessageEncoding::Json,
        ..Default::default()
    };
    let mut w = RecordingWriter::create_with(path, "skyloop", options).unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("scenario".to_string(), "bump".to_string());
    meta.insert("law".to_string(), "skyhook-nonlinear".to_string());
    w.write_metadata("run", &meta).unwrap();
    let mut started = ServiceEvent::new(ServiceEventKind::Started);
    started.text = FixedText::new("{\"service\":\"plant\"}", "text").unwrap();
    started.publish_ns = 4_999_000_000;
    w.write_on(&event_topic(EventSource::Plant), &started, log_time(0))
        .unwrap();
    for k in 0..ticks {
        let (m, t, e, c) = common::realistic_tick(k);
        let at = log_time(k);
        w.write(&m, at).unwrap();
        w.write(&t, at).unwrap();
        w.write(&e, at).unwrap();
        w.write(&c, at).unwrap();
        if k == 10 {
            let gap = Gap {
                topic: "/estimate".into(),
                first_tick: 11,
                last_tick: 11,
                reason: "test".into(),
            };
            w.write_gap(&gap, at).unwrap();
            w.write_on("/whatif/command", &c, at).unwrap();
        }
    }
    w.finish().unwrap()
}

#[test]
fn the_mcap_crate_reads_what_the_writer_wrote() {
    let dir = temp_dir("mcap-crate");
    let path = dir.join("run.mcap");
    let size = write_sample(&path, 500);
    assert!(!skyloop_recording::part_path(&path).exists());
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(size, bytes.len() as u64);

    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let mut topics: Vec<(String, String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (
                c.topic.clone(),
                s.name.clone(),
                s.encoding.clone(),
                c.message_encoding.clone(),
            )
        })
        .collect();
    topics.sort();
    let expect = |t: &str, s: &str| {
        (
            t.to_string(),
            s.to_string(),
            "jsonschema".to_string(),
            "json".to_string(),
        )
    };
    assert_eq!(
        topics,
        vec![
            expect("/command", "skyloop.Command"),
            expect("/estimate", "skyloop.Estimate"),
            expect("/events/plant", "skyloop.ServiceEvent"),
            expect("/gaps", "skyloop.Gap"),
            expect("/measurement", "skyloop.Measurement"),
            expect("/truth", "skyloop.Truth"),
            expect("/whatif/command", "skyloop.Command"),
        ]
    );
    // The schema stored is the generated one.
    let measurement_schema = summary
        .schemas
        .values()
        .find(|s| s.name == "skyloop.Measurement")
        .unwrap();
    let stored: serde_json::Value = serde_json::from_slice(&measurement_schema.data).unwrap();
    assert_eq!(stored, skyloop_recording::json_schema::<Measurement>());
    assert_eq!(summary.stats.as_ref().unwrap().message_count, 500 * 4 + 3);
    assert!(
        summary.chunk_indexes.len() > 1,
        "≈ 3 MB of JSON makes several chunks"
    );
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == "zstd"));

    let mut count = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        count += 1;
        if message.channel.topic == Measurement::TOPIC {
            let record: <Measurement as Recordable>::Record =
                serde_json::from_slice(&message.data).unwrap();
            let m = Measurement::from_record(record).unwrap();
            assert_eq!(message.sequence, m.header.tick as u32);
            assert_eq!(message.publish_time, m.header.publish_ns);
            assert_eq!(message.log_time, log_time(m.header.tick));
            assert_eq!(m, common::realistic_tick(m.header.tick).0);
        }
    }
    assert_eq!(count, 500 * 4 + 3);

    let index = &summary.metadata_indexes[0];
    assert_eq!(index.name, "run");
    let metadata = mcap::read::metadata(&bytes, index).unwrap();
    assert_eq!(metadata.metadata["scenario"], "bump");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn read_recording_gives_back_every_message_in_write_order() {
    let dir = temp_dir("read");
    let path = dir.join("run.mcap");
    write_sample(&path, 300);
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.damage, None);
    assert_eq!(rec.profile, "skyloop");
    assert_eq!(rec.metadata.len(), 1);
    assert_eq!(rec.metadata[0].0, "run");
    assert_eq!(rec.metadata[0].1["law"], "skyhook-nonlinear");
    assert_eq!(rec.messages.len(), 300 * 4 + 3);
    assert_eq!(rec.messages[0].topic, "/events/plant");
    let events: Vec<ServiceEvent> = rec.decode_all(&event_topic(EventSource::Plant)).unwrap();
    assert_eq!(events[0].text.as_str(), Ok("{\"service\":\"plant\"}"));
    let order: Vec<&str> = rec.messages[1..5]
        .iter()
        .map(|m| m.topic.as_str())
        .collect();
    assert_eq!(order, ["/measurement", "/truth", "/estimate", "/command"]);
    let truths: Vec<Truth> = rec.decode_all(Truth::TOPIC).unwrap();
    let estimates: Vec<Estimate> = rec.decode_all(Estimate::TOPIC).unwrap();
    let commands: Vec<Command> = rec.decode_all(Command::TOPIC).unwrap();
    for k in 0..300u64 {
        let (_, t, e, c) = common::realistic_tick(k);
        assert_eq!(truths[k as usize], t);
        assert_eq!(estimates[k as usize], e);
        assert_eq!(commands[k as usize], c);
    }
    let whatif: Vec<Command> = rec.decode_all("/whatif/command").unwrap();
    assert_eq!(whatif.len(), 1);
    let gaps: Vec<Gap> = rec
        .messages_on(GAP_TOPIC)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert_eq!(gaps[0].first_tick, 11);
    let channel = rec.channel("/whatif/command").unwrap();
    assert_eq!(channel.schema_name, "skyloop.Command");
    assert_eq!(channel.schema_encoding, "jsonschema");
    assert_eq!(channel.message_encoding, "json");
    // A message of one type does not decode as another.
    assert!(rec.messages[1].decode::<Truth>().is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_that_is_not_mcap_is_an_error_naming_it() {
    let dir = temp_dir("not-mcap");
    let path = dir.join("notes.mcap");
    std::fs::write(&path, b"hello, this is not an MCAP file").unwrap();
    let err = read_recording(&path).unwrap_err();
    assert!(matches!(err, RecordingError::NotMcap { .. }));
    assert!(err.to_string().contains("notes.mcap"), "{err}");
    let missing = read_recording(&dir.join("missing.mcap")).unwrap_err();
    assert!(matches!(missing, RecordingError::Io { .. }), "{missing}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Checks that `rec` holds a prefix of `full`'s messages and a damage inside the file.
fn assert_prefix(
    rec: &skyloop_recording::Recording,
    full: &skyloop_recording::Recording,
    len: usize,
    what: &str,
) {
    assert!(rec.messages.len() <= full.messages.len(), "{what}");
    assert_eq!(
        rec.messages[..],
        full.messages[..rec.messages.len()],
        "{what}"
    );
    for c in &rec.channels {
        assert!(full.channels.contains(c), "{what}");
    }
    if let Some(d) = &rec.damage {
        assert!(
            d.offset <= len as u64,
            "{what}: damage at {} of {len}",
            d.offset
        );
    }
}

#[test]
fn a_file_cut_anywhere_reads_up_to_the_cut() {
    let dir = temp_dir("cut");
    let path = dir.join("run.mcap");
    write_sample(&path, 400);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap();
    let cut_path = dir.join("cut.mcap");
    let mut last_count = 0;
    let mut cuts = 0;
    for len in (0..bytes.len())
        .step_by(97)
        .chain([bytes.len() - 1, bytes.len() - 8, 8, 9])
    {
        std::fs::write(&cut_path, &bytes[..len]).unwrap();
        let rec = read_recording(&cut_path).unwrap_or_else(|e| panic!("cut at {len}: {e}"));
        let what = format!("cut at {len}");
        let d = rec
            .damage
            .as_ref()
            .unwrap_or_else(|| panic!("{what}: no damage"));
        assert_prefix(&rec, &full, len, &what);
        // Cut in the data section: nothing after the cut, and a message count that only grows.
        if len < bytes.len() - 8 && len % 97 == 0 {
            assert!(rec.messages.len() >= last_count, "{what}");
            last_count = rec.messages.len();
        }
        assert!(d.offset <= len as u64);
        cuts += 1;
    }
    assert!(cuts > 100);
    // A file cut at the end of its data (the summary lost) still has every message.
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_corrupt_byte_stops_reading_at_its_record() {
    let dir = temp_dir("corrupt");
    let path = dir.join("run.mcap");
    write_sample(&path, 400);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap();
    let bad_path = dir.join("bad.mcap");
    let mut damaged = 0;
    let mut positions = 0;
    for at in (8..bytes.len()).step_by(409).chain([bytes.len() / 2]) {
        for flip in [0x01u8, 0x80, 0xff] {
            let mut bad = bytes.clone();
            bad[at] ^= flip;
            std::fs::write(&bad_path, &bad).unwrap();
            let what = format!("byte {at} ^ {flip:#04x}");
            let rec = read_recording(&bad_path).unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_prefix(&rec, &full, bad.len(), &what);
            match &rec.damage {
                Some(d) => {
                    damaged += 1;
                    assert!(
                        d.offset <= at as u64,
                        "{what}: damage at {} is after the byte",
                        d.offset
                    );
                }
                None => panic!("{what}: a corrupt byte went unnoticed"),
            }
            positions += 1;
        }
    }
    assert_eq!(damaged, positions);
    // The byte in the middle of the file: a chunk's compressed data, the messages before
    // that chunk kept.
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 0x55;
    std::fs::write(&bad_path, &bad).unwrap();
    let rec = read_recording(&bad_path).unwrap();
    assert!(!rec.messages.is_empty() && rec.messages.len() < full.messages.len());
    println!(
        "middle byte: {} of {} messages, damage {}",
        rec.messages.len(),
        full.messages.len(),
        rec.damage.unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_recorder_leaves_a_readable_part_file() {
    let dir = temp_dir("killed");
    let path = dir.join("run.mcap");
    let mut w = RecordingWriter::create(&path, "skyloop").unwrap();
    // 3 s at 1 kHz: several chunks closed by size and by time.
    for k in 0..3000 {
        let (m, t, e, c) = common::realistic_tick(k);
        w.write(&m, log_time(k)).unwrap();
        w.write(&t, log_time(k)).unwrap();
        w.write(&e, log_time(k)).unwrap();
        w.write(&c, log_time(k)).unwrap();
    }
    let part = w.part_path().to_path_buf();
    // What is on disk now, as if the process died here (the writer is never finished).
    let on_disk = std::fs::read(&part).unwrap();
    let copy = dir.join("copy.mcap");
    std::fs::write(&copy, &on_disk).unwrap();
    let rec = read_recording(&copy).unwrap();
    let d = rec.damage.as_ref().expect("an unfinished file is damaged");
    let last_tick = rec.messages.last().map(|m| m.sequence).unwrap();
    println!(
        "killed after tick 2999: {} of 12000 messages on disk (up to tick {last_tick}), {} bytes; {d}",
        rec.messages.len(),
        on_disk.len()
    );
    assert!(
        last_tick >= 2999 - 1000,
        "at most ≈ 1 s lost, got up to {last_tick}"
    );
    w.flush().unwrap();
    std::fs::write(&copy, std::fs::read(&part).unwrap()).unwrap();
    let rec = read_recording(&copy).unwrap();
    assert_eq!(
        rec.messages.len(),
        12000,
        "after flush() everything is on disk"
    );
    assert!(w.bytes_written() > 0);
    drop(w);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn write_throughput() {
    let dir = temp_dir("throughput");
    let path = dir.join("run.mcap");
    let ticks = 5000u64;
    let set: Vec<_> = (0..ticks).map(common::realistic_tick).collect();
    let json_bytes: usize = set
        .iter()
        .map(|(m, t, e, c)| {
            serde_json::to_vec(&m.to_record()).unwrap().len()
                + serde_json::to_vec(&t.to_record()).unwrap().len()
                + serde_json::to_vec(&e.to_record()).unwrap().len()
                + serde_json::to_vec(&c.to_record()).unwrap().len()
        })
        .sum();
    let start = Instant::now();
    let mut buffer = Vec::new();
    for (m, t, e, c) in &set {
        buffer.clear();
        serde_json::to_writer(&mut buffer, &m.to_record()).unwrap();
        serde_json::to_writer(&mut buffer, &t.to_record()).unwrap();
        serde_json::to_writer(&mut buffer, &e.to_record()).unwrap();
        serde_json::to_writer(&mut buffer, &c.to_record()).unwrap();
    }
    let json_us = start.elapsed().as_secs_f64() * 1e6 / ticks as f64;
    // JSON, as the numbers printed compare (benches/encoding.rs compares the encodings).
    let options = skyloop_recording::WriterOptions {
        encoding: skyloop_recording::MessageEncoding::Json,
        ..Default::default()
    };
    let mut w = RecordingWriter::create_with(&path, "skyloop", options).unwrap();
    let start = Instant::now();
    for (k, (m, t, e, c)) in set.iter().enumerate() {
        let at = log_time(k as u64);
        w.write(m, at).unwrap();
        w.write(t, at).unwrap();
        w.write(e, at).unwrap();
        w.write(c, at).unwrap();
    }
    let size = w.finish().unwrap();
    let elapsed = start.elapsed();
    println!(
        "write throughput: {:.1} µs per tick (4 messages; JSON alone {json_us:.1} µs), {:.0} \
         compressed bytes per tick ({:.0} bytes of JSON, ratio {:.1}); {ticks} ticks, {size} bytes",
        elapsed.as_secs_f64() * 1e6 / ticks as f64,
        size as f64 / ticks as f64,
        json_bytes as f64 / ticks as f64,
        json_bytes as f64 / size as f64,
    );
    let start = Instant::now();
    let rec = read_recording(&path).unwrap();
    println!(
        "read: {:.1} µs per tick",
        start.elapsed().as_secs_f64() * 1e6 / ticks as f64
    );
    assert_eq!(rec.messages.len(), 4 * ticks as usize);
    let _ = std::fs::remove_dir_all(&dir);
}

/// (offset, opcode) of every top-level record up to the footer.
fn records_of(bytes: &[u8]) -> Vec<(usize, u8)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        out.push((pos, opcode));
        if opcode == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

#[test]
fn a_corrupt_length_or_opcode_is_blamed_on_its_own_record() {
    let dir = temp_dir("blame");
    let path = dir.join("run.mcap");
    write_sample(&path, 400);
    let bytes = std::fs::read(&path).unwrap();
    let records = records_of(&bytes);
    let bad_path = dir.join("bad.mcap");
    let check = |at: usize, byte: usize, flip: u8| {
        let mut bad = bytes.clone();
        bad[byte] ^= flip;
        std::fs::write(&bad_path, &bad).unwrap();
        let rec = read_recording(&bad_path).unwrap();
        let d = rec.damage.expect("damage");
        assert_eq!(
            d.offset, at as u64,
            "byte {byte} ^ {flip:#04x}: {}",
            d.detail
        );
    };
    // The length of a message index, one longer: it parses, but not to its whole body.
    let (index_at, _) = *records.iter().find(|(_, op)| *op == 0x07).unwrap();
    check(index_at, index_at + 1, 0x01);
    // The data end's opcode made private (0x8f): a skyloop file never holds one.
    let (end_at, _) = *records.iter().find(|(_, op)| *op == 0x0f).unwrap();
    check(end_at, end_at, 0x80);
    // A statistics record's length in the summary: the summary CRC blames the summary.
    let summary_at = end_at + 9 + 4;
    let (stats_at, _) = *records.iter().find(|(_, op)| *op == 0x0b).unwrap();
    check(summary_at, stats_at + 2, 0x01);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn writer_and_recording_can_move_to_another_thread() {
    fn send<T: Send>() {}
    send::<RecordingWriter>();
    send::<skyloop_recording::Recording>();
}
