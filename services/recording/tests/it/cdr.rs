//! CDR records: bit-exact round trips of every message type (NaN payloads included), the
//! JSON a CDR record reads as, the traced ros2msg schemas, the byte layout, refusals of
//! malformed bytes, and whole recordings written in each encoding.

use crate::common;

use common::Rng;
use skyloop_recording::cdr::{from_cdr, to_cdr, CdrError};
use skyloop_recording::ros2msg::{ros2_schema_name, ros2msg_schema};
use skyloop_recording::{
    export_csv, read_recording, record_json, record_json_text, Gap, MessageEncoding, Recordable,
    RecordingWriter, WriterOptions, GAP_SCHEMA,
};
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, FixedText, Measurement, ServiceEvent, ServiceEventKind, Truth,
    NO_TICK,
};

/// Every f64 bit pattern of `m`'s record (in field order), via CDR's own raw layout: the
/// record written as CDR and read back as a CDR of the same record type.
fn through_cdr<M: Recordable>(m: &M) -> M {
    let mut buf = Vec::new();
    to_cdr(&m.to_record(), &mut buf).unwrap();
    M::from_record(from_cdr::<M::Record>(&buf).unwrap()).unwrap()
}

/// The bits of every f64 of `v`.
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn round_trips<M: Recordable>(mut make: impl FnMut(&mut Rng) -> M) {
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let mut buf = Vec::new();
    for i in 0..3000 {
        let m = make(&mut rng);
        let back = through_cdr(&m);
        // Bit for bit: every f64 (a NaN's payload too: PartialEq would fail on NaN).
        assert_eq!(exact_bits(&m), exact_bits(&back), "{} #{i}", M::SCHEMA);
        assert_eq!(back.tick(), m.tick());
        assert_eq!(back.publish_ns(), m.publish_ns());
        // The JSON a CDR record reads as is the JSON encoding's, exactly.
        to_cdr(&m.to_record(), &mut buf).unwrap();
        let json_text = serde_json::to_vec(&m.to_record()).unwrap();
        let from_json: serde_json::Value = serde_json::from_slice(&json_text).unwrap();
        let schema = ros2_schema_name(M::SCHEMA);
        assert_eq!(
            record_json("cdr", &schema, &buf).unwrap(),
            from_json,
            "{} #{i}",
            M::SCHEMA
        );
        assert_eq!(
            &*record_json_text("cdr", &schema, &buf).unwrap(),
            &json_text[..],
            "{} #{i}: the JSON text, fields in order",
            M::SCHEMA
        );
    }
}

/// A message's record as CDR bytes (its fields in order, every f64 raw: equal bytes, equal
/// bits, NaN payloads included) and as JSON text (its texts, flags and options spelled
/// out): equal for two messages iff every field of theirs is equal bit for bit.
fn exact_bits<M: Recordable>(m: &M) -> (Vec<u8>, String) {
    let mut buf = Vec::new();
    to_cdr(&m.to_record(), &mut buf).unwrap();
    (buf, serde_json::to_string(&m.to_record()).unwrap())
}

#[test]
fn measurements_round_trip_bit_for_bit() {
    round_trips(Rng::measurement);
}

#[test]
fn truths_round_trip_bit_for_bit() {
    round_trips(Rng::truth);
}

#[test]
fn estimates_round_trip_bit_for_bit() {
    round_trips(Rng::estimate);
}

#[test]
fn commands_round_trip_bit_for_bit() {
    round_trips(Rng::command);
}

#[test]
fn events_round_trip_bit_for_bit() {
    round_trips(Rng::event);
}

#[test]
fn nan_payloads_negative_zero_and_infinities_keep_every_bit() {
    let (mut m, ..) = common::realistic_tick(7);
    let quiet_nan_with_payload = f64::from_bits(0x7ff8_0000_dead_beef);
    let negative_nan = f64::from_bits(0xfff0_0000_0000_0001);
    m.sensors[0] = quiet_nan_with_payload;
    m.sensors[1] = negative_nan;
    m.sensors[2] = -0.0;
    m.state.position[0] = f64::INFINITY;
    m.state.velocity[0] = f64::NEG_INFINITY;
    m.current_a[3] = 5e-324;
    let back = through_cdr(&m);
    assert_eq!(bits(&back.sensors), bits(&m.sensors));
    assert_eq!(back.sensors[0].to_bits(), 0x7ff8_0000_dead_beef);
    assert_eq!(back.sensors[1].to_bits(), 0xfff0_0000_0000_0001);
    assert_eq!(back.sensors[2].to_bits(), (-0.0f64).to_bits());
    assert_eq!(back.state.position[0], f64::INFINITY);
    assert_eq!(back.state.velocity[0], f64::NEG_INFINITY);
    assert_eq!(back.current_a[3].to_bits(), 1);
    // And its JSON is the JSON encoding's ("NaN", "inf", "-inf" strings).
    let mut buf = Vec::new();
    to_cdr(&m.to_record(), &mut buf).unwrap();
    let json = record_json("cdr", "skyloop/msg/Measurement", &buf).unwrap();
    assert_eq!(json["sensors"]["heave_acceleration_m_s2"], "NaN");
    assert_eq!(json["state"]["heave_m"], "inf");
    assert_eq!(json["state"]["heave_rate_m_s"], "-inf");
    assert_eq!(
        json["sensors"]["roll_rate_rad_s"]
            .as_f64()
            .unwrap()
            .to_bits(),
        (-0.0f64).to_bits()
    );
}

#[test]
fn events_keep_their_texts_optional_tick_and_unit_enums() {
    let mut e = ServiceEvent::new(ServiceEventKind::LawTookOver);
    e.tick = NO_TICK;
    e.law = FixedText::new("skyhook-nonlinear", "law").unwrap();
    e.from_law = FixedText::new("", "from_law").unwrap();
    e.text = FixedText::new("{\"a\": \"é🚗\\n\"}", "text").unwrap();
    let back = through_cdr(&e);
    assert_eq!(back.kind, ServiceEventKind::LawTookOver);
    assert_eq!(back.tick, NO_TICK);
    assert_eq!(back.law.as_str().unwrap(), "skyhook-nonlinear");
    assert_eq!(back.from_law.as_str().unwrap(), "");
    assert_eq!(back.text.as_str().unwrap(), "{\"a\": \"é🚗\\n\"}");
    e.tick = 17;
    assert_eq!(through_cdr(&e).tick, 17);
}

#[test]
fn a_command_with_raw_law_name_bytes_keeps_them() {
    let (.., mut c) = common::realistic_tick(9);
    c.law_name = Command::encode_law_name("passive");
    c.law_name[20] = 7;
    c.law_name[0] = 0xff;
    let back = through_cdr(&c);
    assert_eq!(back.law_name, c.law_name);
    let record = c.to_record();
    assert!(record.law_name_bytes.is_some());
}

#[test]
fn the_layout_is_xcdr1_little_endian_naturally_aligned() {
    let gap = Gap {
        topic: "/m".into(),
        first_tick: 0x0102_0304_0506_0708,
        last_tick: 9,
        reason: String::new(),
    };
    let mut buf = Vec::new();
    to_cdr(&gap, &mut buf).unwrap();
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        0x00, 0x01, 0x00, 0x00,             // CDR_LE encapsulation header
        3, 0, 0, 0, b'/', b'm', 0,          // string: length with its NUL, bytes, NUL
        0,                                   // pad to 8 (offset 8 from the header's end)
        8, 7, 6, 5, 4, 3, 2, 1,             // uint64 first_tick, LE
        9, 0, 0, 0, 0, 0, 0, 0,             // uint64 last_tick
        1, 0, 0, 0, 0,                       // the empty string: its NUL alone
    ];
    assert_eq!(buf, expected);
    assert_eq!(from_cdr::<Gap>(&buf).unwrap(), gap);
}

#[test]
fn malformed_bytes_are_refused_with_the_reason() {
    let (m, ..) = common::realistic_tick(1);
    let mut buf = Vec::new();
    to_cdr(&m.to_record(), &mut buf).unwrap();
    type R = <Measurement as Recordable>::Record;
    assert!(matches!(
        from_cdr::<R>(&buf[..buf.len() - 1]),
        Err(CdrError::Truncated { .. })
    ));
    let mut longer = buf.clone();
    longer.extend_from_slice(&[0; 8]);
    assert_eq!(from_cdr::<R>(&longer), Err(CdrError::Trailing(8)));
    let mut big_endian = buf.clone();
    big_endian[1] = 0x00;
    assert!(matches!(
        from_cdr::<R>(&big_endian),
        Err(CdrError::Header(_))
    ));
    assert!(matches!(from_cdr::<R>(&[]), Err(CdrError::Header(_))));

    // An event whose optional tick holds two elements; a string without its NUL.
    let mut e = ServiceEvent::new(ServiceEventKind::Started);
    e.tick = 5;
    to_cdr(&e.to_record(), &mut buf).unwrap();
    type E = <ServiceEvent as Recordable>::Record;
    let kind_len = 4 + "started".len() + 1;
    let cause_at = 4 + kind_len + 1; // after the kind string, aligned to 4
    let cause_len = 4 + "none".len() + 1;
    let tick_count_at = cause_at + cause_len + (4 - (cause_at + cause_len - 4) % 4) % 4;
    assert_eq!(&buf[tick_count_at..tick_count_at + 4], &[1, 0, 0, 0]);
    let mut two = buf.clone();
    two[tick_count_at] = 2;
    assert!(matches!(
        from_cdr::<E>(&two),
        Err(CdrError::BadValue { .. })
    ));
    let mut no_nul = buf.clone();
    no_nul[4 + kind_len - 1] = b'x';
    assert!(matches!(
        from_cdr::<E>(&no_nul),
        Err(CdrError::BadString { .. })
    ));
    // An unknown enum variant is serde's own error.
    let mut unknown = buf.clone();
    unknown[4 + 4] = b'S';
    assert!(matches!(from_cdr::<E>(&unknown), Err(CdrError::Message(_))));
}

#[test]
fn schemas_are_traced_from_the_record_types_in_field_order() {
    let text = ros2msg_schema::<<Measurement as Recordable>::Record>().unwrap();
    let fields: Vec<&str> = text
        .lines()
        .take_while(|l| !l.starts_with("==="))
        .filter(|l| !l.starts_with('#'))
        .collect();
    assert_eq!(
        fields,
        [
            "skyloop/HeaderRecord header",
            "skyloop/SensorsRecord sensors",
            "skyloop/StateRecord state",
            "skyloop/DampersRecord applied_current_a",
            "skyloop/DampersRecord current_a",
        ]
    );
    for section in [
        "MSG: skyloop/HeaderRecord\n# Tick number k.\nuint64 tick\n",
        "float64[14] wheel_heave_m\n",
        "MSG: skyloop/DampersRecord\n# Damper at right axle 1, A.\nfloat64 right_1\n",
    ] {
        assert!(text.contains(section), "{section:?} in\n{text}");
    }
    assert_eq!(text.matches("MSG: skyloop/DampersRecord").count(), 1);

    let text = ros2msg_schema::<<ServiceEvent as Recordable>::Record>().unwrap();
    assert!(text.contains("string kind\n"), "{text}");
    assert!(text.contains("One of: started, law-took-over, law-refused, law-fault."));
    assert!(text.contains("uint64[<=1] tick\n"), "{text}");
    assert!(text.contains("string[<=1] unreadable\n"), "{text}");
    let text = ros2msg_schema::<<Command as Recordable>::Record>().unwrap();
    assert!(text.contains("uint8[] law_name_bytes\n"), "{text}");
    for t in [
        ros2msg_schema::<<Truth as Recordable>::Record>().unwrap(),
        ros2msg_schema::<<Estimate as Recordable>::Record>().unwrap(),
        ros2msg_schema::<Gap>().unwrap(),
    ] {
        assert!(!t.is_empty());
    }
    assert_eq!(
        ros2_schema_name("skyloop.Measurement"),
        "skyloop/msg/Measurement"
    );
}

/// A recording at `path` written in `encoding`.
fn writer_in(path: &std::path::Path, encoding: MessageEncoding) -> RecordingWriter {
    let options = WriterOptions {
        encoding,
        ..WriterOptions::default()
    };
    RecordingWriter::create_with(path, "skyloop", options).unwrap()
}

fn write_every_type(path: &std::path::Path, encoding: MessageEncoding) {
    let mut w = writer_in(path, encoding);
    let mut rng = Rng(77);
    for k in 0..200u64 {
        let (m, t, e, c) = common::realistic_tick(k);
        let at = 1_000_000 * k;
        w.write(&m, at).unwrap();
        w.write(&t, at).unwrap();
        w.write(&e, at).unwrap();
        w.write(&c, at).unwrap();
        if k % 50 == 0 {
            w.write_on(
                &skyloop_recording::event_topic(EventSource::Laws),
                &rng.event(),
                at,
            )
            .unwrap();
            w.write_on("/whatif/command", &rng.command(), at).unwrap();
        }
    }
    w.write_gap(
        &Gap {
            topic: "/truth".into(),
            first_tick: 3,
            last_tick: 4,
            reason: "overflow".into(),
        },
        300_000_000,
    )
    .unwrap();
    w.finish().unwrap();
}

#[test]
fn a_cdr_recording_reads_back_like_a_json_one() {
    let dir = std::env::temp_dir().join(format!("skyloop-cdr-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cdr_path = dir.join("cdr.mcap");
    let json_path = dir.join("json.mcap");
    write_every_type(&cdr_path, MessageEncoding::Cdr);
    write_every_type(&json_path, MessageEncoding::Json);
    let cdr = read_recording(&cdr_path).unwrap();
    let json = read_recording(&json_path).unwrap();
    assert_eq!(cdr.damage, None);
    for c in &cdr.channels {
        if c.topic == "/gaps" {
            assert_eq!(
                (c.message_encoding.as_str(), c.schema_encoding.as_str()),
                ("json", "jsonschema")
            );
            assert_eq!(c.schema_name, GAP_SCHEMA);
        } else {
            assert_eq!(
                (c.message_encoding.as_str(), c.schema_encoding.as_str()),
                ("cdr", "ros2msg"),
                "{}",
                c.topic
            );
            assert!(
                c.schema_name.starts_with("skyloop/msg/"),
                "{}",
                c.schema_name
            );
        }
    }
    assert_eq!(cdr.messages.len(), json.messages.len());
    for (a, b) in cdr.messages.iter().zip(&json.messages) {
        assert_eq!(
            (&a.topic, a.sequence, a.log_time_ns),
            (&b.topic, b.sequence, b.log_time_ns)
        );
        assert_eq!(a.json().unwrap(), b.json().unwrap(), "{}", a.topic);
    }
    let m: Vec<Measurement> = cdr.decode_all("/measurement").unwrap();
    let back: Vec<Measurement> = json.decode_all("/measurement").unwrap();
    assert_eq!(m.len(), 200);
    assert_eq!(m, back);
    assert_eq!(m[5], common::realistic_tick(5).0);
    let c: Vec<Command> = cdr.decode_all("/whatif/command").unwrap();
    assert_eq!(c.len(), 4);
    let events: Vec<ServiceEvent> = cdr.decode_all("/events/laws").unwrap();
    assert_eq!(events.len(), 4);
    // Decoding as the wrong type is an error naming the topic.
    let err = cdr
        .messages_on("/truth")
        .next()
        .unwrap()
        .decode::<Measurement>()
        .unwrap_err();
    assert!(err.to_string().starts_with("/truth: CDR:"), "{err}");
    // The CSV export is the same file for either encoding.
    let (a, b) = (dir.join("csv-cdr"), dir.join("csv-json"));
    let export = |path: &std::path::Path, out: &std::path::Path| {
        let mut stream = skyloop_recording::RecordingStream::open(path).unwrap();
        let e = export_csv(&mut stream, out).unwrap();
        assert!(e.report.damages.is_empty() && e.report.skipped.is_empty());
        e.tables
    };
    let ta = export(&cdr_path, &a);
    let tb = export(&json_path, &b);
    assert_eq!(ta.len(), tb.len());
    for (x, y) in ta.iter().zip(&tb) {
        assert_eq!(
            std::fs::read(&x.path).unwrap(),
            std::fs::read(&y.path).unwrap(),
            "{}",
            x.path.display()
        );
    }
    // And CDR costs fewer bytes.
    let size = |p: &std::path::Path| std::fs::metadata(p).unwrap().len();
    assert!(
        size(&cdr_path) < size(&json_path),
        "{} vs {}",
        size(&cdr_path),
        size(&json_path)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A JSON text's leaves in text order, each with its dotted path and the text its CSV
/// cell should hold: numbers as serde_json writes them, strings as they are, `null`
/// empty. Read here with serde_json's own parser, independently of the export's path.
fn json_leaves(text: &[u8]) -> Vec<(String, String)> {
    use serde::de::{Deserializer as _, MapAccess, SeqAccess, Visitor};
    enum J {
        Leaf(String),
        Items(Vec<(String, J)>),
    }
    struct V;
    impl<'de> Visitor<'de> for V {
        type Value = J;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("JSON")
        }
        fn visit_unit<E>(self) -> Result<J, E> {
            Ok(J::Leaf(String::new()))
        }
        fn visit_bool<E>(self, v: bool) -> Result<J, E> {
            Ok(J::Leaf(v.to_string()))
        }
        fn visit_u64<E>(self, v: u64) -> Result<J, E> {
            Ok(J::Leaf(v.to_string()))
        }
        fn visit_i64<E>(self, v: i64) -> Result<J, E> {
            Ok(J::Leaf(v.to_string()))
        }
        fn visit_f64<E>(self, v: f64) -> Result<J, E> {
            Ok(J::Leaf(serde_json::to_string(&v).unwrap()))
        }
        fn visit_str<E>(self, v: &str) -> Result<J, E> {
            Ok(J::Leaf(v.to_string()))
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<J, A::Error> {
            let mut items = Vec::new();
            while let Some(item) = seq.next_element_seed(S)? {
                items.push((items.len().to_string(), item));
            }
            Ok(J::Items(items))
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<J, A::Error> {
            let mut items = Vec::new();
            while let Some(key) = map.next_key::<String>()? {
                items.push((key, map.next_value_seed(S)?));
            }
            Ok(J::Items(items))
        }
    }
    struct S;
    impl<'de> serde::de::DeserializeSeed<'de> for S {
        type Value = J;
        fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<J, D::Error> {
            d.deserialize_any(V)
        }
    }
    fn walk(j: J, path: &str, out: &mut Vec<(String, String)>) {
        match j {
            J::Leaf(text) => out.push((path.to_string(), text)),
            J::Items(items) => {
                for (key, item) in items {
                    let child = if path.is_empty() {
                        key
                    } else {
                        format!("{path}.{key}")
                    };
                    walk(item, &child, out);
                }
            }
        }
    }
    let mut de = serde_json::Deserializer::from_slice(text);
    let mut out = Vec::new();
    walk(de.deserialize_any(V).unwrap(), "", &mut out);
    out
}

#[test]
fn every_csv_cell_is_its_records_json_text_in_either_encoding() {
    let dir = std::env::temp_dir().join(format!("skyloop-cells-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Realistic ticks, and records of any bit patterns (NaN, ±inf, -0.0, subnormals,
    // raw law-name bytes, texts with commas, quotes and line breaks).
    let random = |path: &std::path::Path, encoding| {
        let mut w = writer_in(path, encoding);
        let mut rng = Rng(4242);
        for k in 0..60u64 {
            w.write(&rng.measurement(), k).unwrap();
            w.write(&rng.truth(), k).unwrap();
            w.write(&rng.estimate(), k).unwrap();
            w.write(&rng.command(), k).unwrap();
            w.write_on(
                &skyloop_recording::event_topic(EventSource::Plant),
                &rng.event(),
                k,
            )
            .unwrap();
        }
        w.finish().unwrap();
    };
    for (name, encoding) in [
        ("realistic", MessageEncoding::Cdr),
        ("realistic", MessageEncoding::Json),
        ("random", MessageEncoding::Cdr),
        ("random", MessageEncoding::Json),
    ] {
        let path = dir.join(format!("{name}-{encoding}.mcap"));
        if name == "realistic" {
            write_every_type(&path, encoding);
        } else {
            random(&path, encoding);
        }
        let out = dir.join(format!("csv-{name}-{encoding}"));
        let mut stream = skyloop_recording::RecordingStream::open(&path).unwrap();
        let export = export_csv(&mut stream, &out).unwrap();
        assert!(export.report.is_clean(), "{:?}", export.report);
        let recording = read_recording(&path).unwrap();
        let mut checked_cells = 0usize;
        for table in &export.tables {
            let rows = common::parse_csv(&std::fs::read_to_string(&table.path).unwrap());
            assert_eq!(rows[0], table.columns, "{}", table.topic);
            let column: std::collections::HashMap<&str, usize> = rows[0]
                .iter()
                .enumerate()
                .map(|(i, c)| (c.as_str(), i))
                .collect();
            let messages: Vec<_> = recording.messages_on(&table.topic).collect();
            assert_eq!(rows.len() - 1, messages.len(), "{}", table.topic);
            for (row, m) in rows[1..].iter().zip(&messages) {
                assert_eq!(row.len(), rows[0].len(), "{}", table.topic);
                let json = record_json_text(&m.message_encoding, &m.schema_name, &m.data).unwrap();
                let mut expected = vec![String::new(); row.len()];
                expected[0] = m.log_time_ns.to_string();
                expected[1] = m.publish_time_ns.to_string();
                expected[2] = m.sequence.to_string();
                for (leaf_path, text) in json_leaves(&json) {
                    expected[column[leaf_path.as_str()]] = text;
                }
                assert_eq!(row, &expected, "{} tick {}", table.topic, m.sequence);
                checked_cells += row.len();
            }
            if name == "random" && table.topic == "/command" {
                // Raw law-name bytes first come after the first row: the table was
                // written under fewer columns, then rewritten under all of them.
                let raw = column["law_name_bytes.0"];
                assert_eq!(rows[1][raw], "");
                assert!(rows.iter().skip(2).any(|r| !r[raw].is_empty()));
            }
        }
        assert!(
            checked_cells > 50 * 200,
            "{name} {encoding}: {checked_cells}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
