//! CSV export and tick samples from a recording.

mod common;

use common::Rng;
use skyloop_recording::{
    event_topic, export_csv, read_recording, tick_samples, Gap, Recordable, RecordingWriter,
};
use skyloop_shared_types::messages::{Command, EventSource, Measurement, ServiceEvent, Truth};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyloop-export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// RFC 4180: fields separated by commas, records by CRLF, quoted fields with doubled
/// quotes (and line breaks inside).
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut row = Vec::new();
    let mut field = String::new();
    let mut chars = text.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        if quoted {
            match c {
                '"' if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                '"' => quoted = false,
                _ => field.push(c),
            }
            continue;
        }
        match c {
            '"' => {
                assert!(field.is_empty(), "a quote inside an unquoted field");
                quoted = true;
            }
            ',' => row.push(std::mem::take(&mut field)),
            '\r' => {
                assert_eq!(chars.next(), Some('\n'), "CR without LF");
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            '\n' => panic!("LF without CR outside quotes"),
            _ => field.push(c),
        }
    }
    assert!(
        !quoted && field.is_empty() && row.is_empty(),
        "the file ends mid-record"
    );
    rows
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
    let rec = read_recording(&path).unwrap();
    let out = dir.join("csv");
    let tables = export_csv(&rec, &out).unwrap();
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

    // A damaged recording exports what was read.
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let damaged = read_recording(&cut).unwrap();
    assert!(damaged.damage.is_some());
    let tables = export_csv(&damaged, &dir.join("cut-csv")).unwrap();
    let total: usize = tables.iter().map(|t| t.rows).sum();
    assert_eq!(total, damaged.messages.len());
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
    let samples = tick_samples(&rec).unwrap();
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
