//! CSV export and tick samples from a recording.

use crate::common;

use common::{parse_csv, Rng};
use skyloop_recording::{
    event_topic, export_csv, read_recording, tick_samples, Gap, Recordable, RecordingStream,
    RecordingWriter,
};
use skyloop_shared_types::messages::{Command, EventSource, Measurement, ServiceEvent, Truth};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyloop-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn same(cell: &str, v: f64) -> bool {
    let parsed: f64 = cell
        .parse()
        .unwrap_or_else(|_| panic!("{cell:?} is not a number"));
    parsed.to_bits() == v.to_bits() || (parsed.is_nan() && v.is_nan())
}

#[test]
fn csv_tables_parse_back_to_the_same_values() {
    let dir = temp_dir("csv");
    let path = dir.join("run.mcap");
    let mut rng = Rng(1234);
    let measurements: Vec<Measurement> = (0..200).map(|_| rng.measurement()).collect();
    let commands: Vec<Command> = (0..50).map(|_| rng.command()).collect();
    let events: Vec<ServiceEvent> = (0..50).map(|_| rng.event()).collect();
    let mut w = RecordingWriter::create(&path, "skyloop").unwrap();
    for (i, m) in measurements.iter().enumerate() {
        w.write(m, i as u64).unwrap();
    }
    for (i, c) in commands.iter().enumerate() {
        w.write(c, i as u64).unwrap();
    }
    for (i, e) in events.iter().enumerate() {
        w.write_on(&event_topic(EventSource::Laws), e, i as u64)
            .unwrap();
    }
    w.write_gap(
        &Gap {
            topic: "/measurement".into(),
            first_tick: 3,
            last_tick: 9,
            reason: "buffer, \"overflow\"".into(),
        },
        7,
    )
    .unwrap();
    w.finish().unwrap();
    let out = dir.join("csv");
    let export = export_csv(&mut RecordingStream::open(&path).unwrap(), &out).unwrap();
    assert!(export.report.is_clean(), "{:?}", export.report);
    assert_eq!(export.report.messages_used, 200 + 50 + 50 + 1);
    let tables = export.tables;
    // No part file is left beside the tables.
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "command.csv",
            "events_laws.csv",
            "gaps.csv",
            "measurement.csv"
        ]
    );
    let names: Vec<String> = tables
        .iter()
        .map(|t| t.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "measurement.csv",
            "command.csv",
            "events_laws.csv",
            "gaps.csv"
        ]
    );

    for table in &tables {
        let rows = parse_csv(&std::fs::read_to_string(&table.path).unwrap());
        assert_eq!(rows[0], table.columns, "{}", table.topic);
        assert_eq!(rows.len() - 1, table.rows, "{}", table.topic);
        for row in &rows {
            assert_eq!(
                row.len(),
                table.columns.len(),
                "{}: column count",
                table.topic
            );
        }
        assert_eq!(
            rows[0][..3],
            ["mcap.log_time_ns", "mcap.publish_time_ns", "mcap.sequence"]
        );
    }

    // Measurements: columns in record order, every value back bit for bit.
    let rows = parse_csv(&std::fs::read_to_string(&tables[0].path).unwrap());
    let col = |name: &str| {
        rows[0]
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    assert_eq!(rows[0][3], "header.tick");
    assert!(col("sensors.deflection_m.13") < col("state.heave_m"));
    assert!(col("applied_current_a.right_1") < col("current_a.right_1"));
    for (m, row) in measurements.iter().zip(&rows[1..]) {
        assert_eq!(row[col("header.tick")], m.header.tick.to_string());
        assert_eq!(
            row[col("mcap.sequence")],
            (m.header.tick as u32).to_string()
        );
        assert_eq!(
            row[col("mcap.publish_time_ns")],
            m.header.publish_ns.to_string()
        );
        assert!(same(
            &row[col("sensors.heave_acceleration_m_s2")],
            m.sensors[0]
        ));
        for j in 0..14 {
            assert!(same(
                &row[col(&format!("sensors.deflection_m.{j}"))],
                m.sensors[3 + j]
            ));
            assert!(same(
                &row[col(&format!("state.wheel_heave_rate_m_s.{j}"))],
                m.state.velocity[3 + j]
            ));
        }
        assert!(same(&row[col("current_a.left_7")], m.current_a[3]));
    }

    // Commands: a law name's raw bytes get columns where they first appear, empty elsewhere.
    let rows = parse_csv(&std::fs::read_to_string(&tables[1].path).unwrap());
    let law = rows[0].iter().position(|c| c == "law").unwrap();
    assert_eq!(rows[0][law + 1], "law_name_bytes.0");
    for (c, row) in commands.iter().zip(&rows[1..]) {
        let record = c.to_record();
        assert_eq!(row[law], record.law);
        match &record.law_name_bytes {
            Some(raw) => assert_eq!(row[law + 1 + 31], raw[31].to_string()),
            None => assert_eq!(row[law + 1], ""),
        }
    }

    // Events: texts with commas, quotes and line breaks come back whole.
    let rows = parse_csv(&std::fs::read_to_string(&tables[2].path).unwrap());
    let text = rows[0].iter().position(|c| c == "text").unwrap();
    let tick = rows[0].iter().position(|c| c == "tick").unwrap();
    for (e, row) in events.iter().zip(&rows[1..]) {
        assert_eq!(row[text], e.text.as_str().unwrap());
        assert_eq!(
            row[tick],
            e.to_record()
                .tick
                .map(|t| t.to_string())
                .unwrap_or_default()
        );
    }
    let rows = parse_csv(&std::fs::read_to_string(&tables[3].path).unwrap());
    assert_eq!(
        rows[1][rows[0].iter().position(|c| c == "reason").unwrap()],
        "buffer, \"overflow\""
    );

    // A damaged recording exports what was read, and says where it is damaged.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let damaged = read_recording(&cut).unwrap();
    let export = export_csv(
        &mut RecordingStream::open(&cut).unwrap(),
        &dir.join("cut-csv"),
    )
    .unwrap();
    assert_eq!(export.report.damages, [damaged.damage.unwrap()]);
    let total: usize = export.tables.iter().map(|t| t.rows).sum();
    assert_eq!(total, damaged.messages.len());
    assert_eq!(export.report.messages_used, total as u64);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tick_samples_come_from_truth_and_command() {
    let dir = temp_dir("samples");
    let path = dir.join("run.mcap");
    let mut w = RecordingWriter::create(&path, "skyloop").unwrap();
    let mut info = skyloop_shared_types::messages::StartedInfo {
        service: "plant".into(),
        ..Default::default()
    };
    info.configs
        .insert("scenario".into(), "(name: \"bump\")".into());
    let mut started = ServiceEvent::new(skyloop_shared_types::messages::ServiceEventKind::Started);
    started.text = skyloop_shared_types::messages::FixedText::new(
        &serde_json::to_string(&info).unwrap(),
        "text",
    )
    .unwrap();
    w.write_on(&event_topic(EventSource::Plant), &started, 0)
        .unwrap();
    for k in 0..100 {
        let (m, t, e, c) = common::realistic_tick(k);
        w.write(&m, k).unwrap();
        w.write(&t, k).unwrap();
        w.write(&e, k).unwrap();
        if k != 50 {
            w.write(&c, k).unwrap();
        }
    }
    w.finish().unwrap();
    let rec = read_recording(&path).unwrap();
    let read = tick_samples(&mut RecordingStream::open(&path).unwrap(), 4096).unwrap();
    assert!(read.report.is_clean(), "{:?}", read.report);
    let samples = read.samples;
    assert_eq!(samples.len(), 100);
    for (k, s) in samples.iter().enumerate() {
        let (_, t, _, c) = common::realistic_tick(k as u64);
        assert_eq!(s.tick, k as u64);
        assert_eq!(s.time_s, t.header.sim_time_ns as f64 / 1e9);
        assert!((s.time_s - k as f64 * 1e-3).abs() < 1e-15);
        assert_eq!(s.state, t.state);
        assert_eq!(s.body_acceleration, t.body_acceleration);
        assert_eq!(s.applied_current_a, t.applied_current_a);
        if k == 50 {
            assert!(s.commanded_current_a.iter().all(|v| v.is_nan()));
        } else {
            assert_eq!(s.commanded_current_a, c.current_a);
        }
        assert!(s.road_height_m[0].is_nan());
    }
    assert_eq!(rec.messages_on(Truth::TOPIC).count(), 100);
    let back = skyloop_recording::started_info(&rec, EventSource::Plant).unwrap();
    assert_eq!(back, Some(info));
    assert_eq!(
        skyloop_recording::started_info(&rec, EventSource::Observer).unwrap(),
        None
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The JSON text of `value` with the string `"__X__"` replaced by `raw` (a bare `NaN`,
/// `1e999`: text no JSON writer makes).
fn with_raw(value: &serde_json::Value, raw: &str) -> Vec<u8> {
    serde_json::to_string(value)
        .unwrap()
        .replace("\"__X__\"", raw)
        .into_bytes()
}

/// Writes an MCAP by hand with the mcap crate: the given (topic, schema, record JSON,
/// tick) messages, each topic's channel with its record type's JSON Schema, in the order
/// given; two chunks (the second from message `split` on).
fn hand_built(path: &std::path::Path, messages: &[(String, &str, Vec<u8>, u64)], split: usize) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("skyloop")
        .create(file)
        .unwrap();
    let mut channels = std::collections::HashMap::new();
    for (i, (topic, schema, data, tick)) in messages.iter().enumerate() {
        if i == split {
            w.flush().unwrap();
        }
        let id = *channels.entry(topic.clone()).or_insert_with(|| {
            let schema_id = w.add_schema(schema, "jsonschema", b"{}").unwrap();
            w.add_channel(schema_id, topic, "json", &Default::default())
                .unwrap()
        });
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: *tick as u32,
                log_time: *tick,
                publish_time: *tick,
            },
            data,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

fn json<M: Recordable>(m: &M) -> serde_json::Value {
    serde_json::to_value(m.to_record()).unwrap()
}

#[test]
fn a_malformed_record_costs_that_record_and_every_table_is_written() {
    let dir = temp_dir("malformed");
    let path = dir.join("hand.mcap");
    let mut rng = Rng(99);
    let mut messages: Vec<(String, &str, Vec<u8>, u64)> = Vec::new();
    for k in 0..20u64 {
        let (m, t, e, c) = common::realistic_tick(k);
        let mut m = json(&m);
        let mut t = json(&t);
        let mut e = json(&e);
        let mut c = json(&c);
        let (m, t, e, c) = match k {
            // A field its type does not have.
            5 => {
                m["extra_m"] = 1.0.into();
                (
                    with_raw(&m, ""),
                    with_raw(&t, ""),
                    with_raw(&e, ""),
                    with_raw(&c, ""),
                )
            }
            // A bare NaN.
            7 => {
                t["body_acceleration"]["heave_m_s2"] = "__X__".into();
                (
                    with_raw(&m, ""),
                    with_raw(&t, "NaN"),
                    with_raw(&e, ""),
                    with_raw(&c, ""),
                )
            }
            // A number no f64 holds.
            3 => {
                e["nis"] = "__X__".into();
                (
                    with_raw(&m, ""),
                    with_raw(&t, ""),
                    with_raw(&e, "1e999"),
                    with_raw(&c, ""),
                )
            }
            // A wrong type.
            9 => {
                c["header"]["tick"] = "nine".into();
                (
                    with_raw(&m, ""),
                    with_raw(&t, ""),
                    with_raw(&e, ""),
                    with_raw(&c, ""),
                )
            }
            _ => (
                with_raw(&m, ""),
                with_raw(&t, ""),
                with_raw(&e, ""),
                with_raw(&c, ""),
            ),
        };
        messages.push(("/measurement".into(), Measurement::SCHEMA, m, k));
        messages.push(("/truth".into(), Truth::SCHEMA, t, k));
        messages.push((
            "/estimate".into(),
            skyloop_shared_types::messages::Estimate::SCHEMA,
            e,
            k,
        ));
        messages.push(("/command".into(), Command::SCHEMA, c, k));
        messages.push((
            "/whatif/command".into(),
            Command::SCHEMA,
            serde_json::to_vec(&rng.command().to_record()).unwrap(),
            k,
        ));
        let mut event = rng.event();
        event.tick = k;
        let topic = if k % 2 == 0 {
            EventSource::Plant
        } else {
            EventSource::Laws
        };
        messages.push((
            event_topic(topic),
            ServiceEvent::SCHEMA,
            serde_json::to_vec(&event.to_record()).unwrap(),
            k,
        ));
        let gap = Gap {
            topic: "/estimate".into(),
            first_tick: k,
            last_tick: k,
            reason: "test".into(),
        };
        messages.push((
            "/gaps".into(),
            skyloop_recording::GAP_SCHEMA,
            serde_json::to_vec(&gap).unwrap(),
            k,
        ));
    }
    hand_built(&path, &messages, 70);
    let bytes = std::fs::read(&path).unwrap();
    let out = dir.join("csv");
    let export = export_csv(&mut RecordingStream::open(&path).unwrap(), &out).unwrap();
    let r = &export.report;
    assert!(r.damages.is_empty(), "{:?}", r.damages);
    let mut skipped: Vec<(&str, u32)> = r
        .skipped
        .iter()
        .map(|s| (s.topic.as_str(), s.sequence))
        .collect();
    skipped.sort();
    assert_eq!(
        skipped,
        [
            ("/command", 9),
            ("/estimate", 3),
            ("/measurement", 5),
            ("/truth", 7)
        ],
        "{:?}",
        r.skipped
    );
    for s in &r.skipped {
        assert_eq!(bytes[s.chunk_offset as usize], 0x06, "{s}");
        assert!(
            s.to_string().contains(&format!("tick {}", s.sequence)),
            "{s}"
        );
        println!("skipped {s}");
    }
    // The ticks 3…9 are in the first chunk, so the skipped ones say so.
    assert!(r
        .skipped
        .iter()
        .all(|s| s.chunk_offset == r.skipped[0].chunk_offset));
    assert_eq!(r.skipped_count, 4);
    assert_eq!(r.messages_used, 20 * 7 - 4);
    let mut names: Vec<String> = export
        .tables
        .iter()
        .map(|t| t.path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "command.csv",
            "estimate.csv",
            "events_laws.csv",
            "events_plant.csv",
            "gaps.csv",
            "measurement.csv",
            "truth.csv",
            "whatif_command.csv"
        ]
    );
    for t in &export.tables {
        let rows = parse_csv(&std::fs::read_to_string(&t.path).unwrap());
        let expected = match t.topic.as_str() {
            "/measurement" | "/truth" | "/estimate" | "/command" => 19,
            "/events/plant" | "/events/laws" => 10,
            _ => 20,
        };
        assert_eq!(rows.len() - 1, expected, "{}", t.topic);
        assert_eq!(t.rows, expected, "{}", t.topic);
        // The malformed record's tick is missing, no other.
        let ticks: Vec<&str> = rows[1..].iter().map(|r| r[2].as_str()).collect();
        if let Some(s) = r.skipped.iter().find(|s| s.topic == t.topic) {
            assert!(
                !ticks.contains(&s.sequence.to_string().as_str()),
                "{}",
                t.topic
            );
        }
        // No column for the extra field.
        assert!(!rows[0].iter().any(|c| c == "extra_m"), "{}", t.topic);
    }

    // The plot's samples skip the malformed Truth (tick 7) and keep the others; the
    // malformed Command leaves tick 9's commanded current unknown.
    let read = tick_samples(&mut RecordingStream::open(&path).unwrap(), 4096).unwrap();
    let ticks: Vec<u64> = read.samples.iter().map(|s| s.tick).collect();
    assert_eq!(ticks, (0..20).filter(|&k| k != 7).collect::<Vec<_>>());
    assert!(read.samples[8].commanded_current_a[0].is_nan(), "tick 9");
    assert!(!read.samples[9].commanded_current_a[0].is_nan(), "tick 10");
    let mut skipped: Vec<(&str, u32)> = read
        .report
        .skipped
        .iter()
        .map(|s| (s.topic.as_str(), s.sequence))
        .collect();
    skipped.sort();
    assert_eq!(skipped, [("/command", 9), ("/truth", 7)]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tick_samples_pair_messages_out_of_order_and_report_those_too_late() {
    let dir = temp_dir("order");
    let path = dir.join("hand.mcap");
    let mut messages: Vec<(String, &str, Vec<u8>, u64)> = Vec::new();
    let ticks = 40u64;
    // In file order, tick k's command comes after tick k+3's truth.
    for k in 0..ticks + 3 {
        if k < ticks {
            let (_, t, _, _) = common::realistic_tick(k);
            messages.push((
                "/truth".into(),
                Truth::SCHEMA,
                serde_json::to_vec(&t.to_record()).unwrap(),
                k,
            ));
        }
        if k >= 3 {
            let (_, _, _, c) = common::realistic_tick(k - 3);
            messages.push((
                "/command".into(),
                Command::SCHEMA,
                serde_json::to_vec(&c.to_record()).unwrap(),
                k - 3,
            ));
        }
    }
    // Tick 2's command once more, long after the window (8 ticks) moved past it.
    let (_, _, _, late) = common::realistic_tick(2);
    messages.push((
        "/command".into(),
        Command::SCHEMA,
        serde_json::to_vec(&late.to_record()).unwrap(),
        2,
    ));
    hand_built(&path, &messages, usize::MAX);
    let read = tick_samples(&mut RecordingStream::open(&path).unwrap(), 8).unwrap();
    assert_eq!(read.samples.len(), ticks as usize);
    for (k, s) in read.samples.iter().enumerate() {
        let (_, _, _, c) = common::realistic_tick(k as u64);
        assert_eq!(s.tick, k as u64);
        assert_eq!(s.commanded_current_a, c.current_a, "tick {k}");
    }
    assert_eq!(read.report.skipped.len(), 1, "{:?}", read.report.skipped);
    let s = &read.report.skipped[0];
    assert_eq!((s.topic.as_str(), s.sequence), ("/command", 2));
    assert!(s.reason.contains("window of 8 ticks"), "{s}");
    let _ = std::fs::remove_dir_all(&dir);
}
