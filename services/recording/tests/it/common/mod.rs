//! Messages for the tests: random bit patterns (a tiny xorshift) and a realistic tick.

#![allow(dead_code)]

use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, FixedText, Measurement, MessageHeader,
    ServiceEvent, ServiceEventKind, StepStamps, TakeOverCause, TickStatus, Truth, NO_TICK,
    SENSOR_CHANNELS,
};
use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::NUM_DOF;

/// xorshift64*.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Any f64 bit pattern, with the special values and near-specials often.
    pub fn f64(&mut self) -> f64 {
        const SPECIAL: [f64; 12] = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            5e-324,
            -5e-324,
            0.1,
        ];
        match self.next() % 8 {
            0 => SPECIAL[(self.next() % SPECIAL.len() as u64) as usize],
            // Physically sized values: many digits, small exponents.
            1 | 2 => (self.next() as i64 as f64) * 1e-19,
            _ => f64::from_bits(self.next()),
        }
    }

    pub fn u32(&mut self) -> u32 {
        self.next() as u32
    }

    pub fn array<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.f64())
    }

    pub fn header(&mut self) -> MessageHeader {
        MessageHeader {
            tick: self.next(),
            sim_time_ns: self.next(),
            release_ns: self.next(),
            input_arrival_ns: self.next(),
            publish_ns: self.next(),
        }
    }

    pub fn state(&mut self) -> VehicleState {
        VehicleState {
            position: self.array::<NUM_DOF>(),
            velocity: self.array::<NUM_DOF>(),
        }
    }

    pub fn stamps(&mut self) -> StepStamps {
        StepStamps {
            release_ns: self.next(),
            plant_wake_ns: self.next(),
            measurement_publish_ns: self.next(),
            observer_input_ns: self.next(),
            estimate_publish_ns: self.next(),
            controller_input_ns: self.next(),
            command_publish_ns: self.next(),
        }
    }

    /// Text of up to `max` bytes: ASCII, quotes, backslashes, control characters,
    /// multi-byte UTF-8.
    pub fn text(&mut self, max: usize) -> String {
        const PIECES: [&str; 10] = ["a", "Z", "\"", "\\", "\n", "\u{1}", "é", "φ̇", "🚗", ","];
        let target = (self.next() % (max as u64 + 1)) as usize;
        let mut s = String::new();
        loop {
            let piece = PIECES[(self.next() % PIECES.len() as u64) as usize];
            if s.len() + piece.len() > target {
                return s;
            }
            s.push_str(piece);
        }
    }

    pub fn measurement(&mut self) -> Measurement {
        Measurement {
            header: self.header(),
            sensors: self.array::<SENSOR_CHANNELS>(),
            state: self.state(),
            applied_current_a: self.array(),
            current_a: self.array(),
        }
    }

    pub fn truth(&mut self) -> Truth {
        Truth {
            header: self.header(),
            state: self.state(),
            applied_current_a: self.array(),
            body_acceleration: self.array(),
            status: TickStatus {
                flags: self.u32(),
                misses: self.next(),
                late: self.next(),
                safe_state_ticks: self.next(),
            },
        }
    }

    pub fn estimate(&mut self) -> Estimate {
        Estimate {
            header: self.header(),
            state: self.state(),
            variance: self.state(),
            nis: self.f64(),
            nis_dof: self.u32(),
            status: EstimateStatus {
                flags: self.u32(),
                rejected_channels: self.u32(),
            },
            stamps: self.stamps(),
        }
    }

    pub fn command(&mut self) -> Command {
        let law_name = match self.next() % 4 {
            // Raw bytes: invalid UTF-8, bytes after the NUL.
            0 => std::array::from_fn(|_| self.next() as u8),
            _ => Command::encode_law_name(&self.text(32)),
        };
        Command {
            header: self.header(),
            current_a: self.array(),
            law_name,
            status: CommandStatus { flags: self.u32() },
            stamps: self.stamps(),
        }
    }

    pub fn event(&mut self) -> ServiceEvent {
        const KINDS: [ServiceEventKind; 4] = [
            ServiceEventKind::Started,
            ServiceEventKind::LawTookOver,
            ServiceEventKind::LawRefused,
            ServiceEventKind::LawFault,
        ];
        const CAUSES: [TakeOverCause; 4] = [
            TakeOverCause::None,
            TakeOverCause::Start,
            TakeOverCause::Swap,
            TakeOverCause::Fallback,
        ];
        let mut e = ServiceEvent::new(KINDS[(self.next() % 4) as usize]);
        e.cause = CAUSES[(self.next() % 4) as usize];
        e.tick = if matches!(self.next() % 3, 0) {
            NO_TICK
        } else {
            self.next()
        };
        e.publish_ns = self.next();
        e.sequence = self.next();
        e.pid = self.u32();
        e.generation = self.next();
        e.law = FixedText::new(&self.text(64), "law").unwrap();
        e.from_law = FixedText::new(&self.text(64), "from_law").unwrap();
        e.text = FixedText::new(&self.text(300), "text").unwrap();
        e
    }
}

/// A realistic tick k: a rough road under a skyhook law, an EKF, stamps 1 kHz apart.
pub fn realistic_tick(k: u64) -> (Measurement, Truth, Estimate, Command) {
    let t = k as f64 * 1e-3;
    let release = 1_000_000_000_000 + k * 1_000_000;
    let header = |offset: u64| MessageHeader {
        tick: k,
        sim_time_ns: k * 1_000_000,
        release_ns: release,
        input_arrival_ns: release + offset,
        publish_ns: release + offset + 7_000,
    };
    let mut state = VehicleState::AT_REST;
    for i in 0..NUM_DOF {
        let f = 1.0 + i as f64 * 0.37;
        state.position[i] = 0.01 * (f * t).sin() + 1e-4 * (13.0 * f * t).cos();
        state.velocity[i] = 0.01 * f * (f * t).cos() - 1.3e-3 * f * (13.0 * f * t).sin();
    }
    let currents = [0.3 + 0.2 * t.sin(), 0.31, 0.5 * (2.0 * t).cos().abs(), 0.29];
    let mut sensors = [0.0; SENSOR_CHANNELS];
    for (i, s) in sensors.iter_mut().enumerate() {
        *s = 0.05
            + 0.02 * ((i as f64 + 1.0) * t).sin()
            + 1e-5 * ((k * 7919 + i as u64) % 101) as f64;
    }
    let measurement = Measurement {
        header: header(20_000),
        sensors,
        state,
        applied_current_a: currents,
        current_a: currents,
    };
    let truth = Truth {
        header: header(20_000),
        state,
        applied_current_a: currents,
        body_acceleration: [0.8 * (3.0 * t).sin(), 0.2 * (5.0 * t).cos(), 0.01 * t.sin()],
        status: TickStatus {
            flags: u32::from(k.is_multiple_of(97)),
            misses: k / 97,
            late: k / 97,
            safe_state_ticks: 0,
        },
    };
    let mut estimate_state = state;
    for v in estimate_state.position.iter_mut() {
        *v *= 1.0 + 1e-3 * (t * 17.0).sin();
    }
    let mut variance = VehicleState::AT_REST;
    for i in 0..NUM_DOF {
        variance.position[i] = 1e-6 * (1.0 + 0.1 * (t + i as f64).sin());
        variance.velocity[i] = 1e-4 * (1.0 + 0.1 * (t * 2.0 + i as f64).cos());
    }
    let stamps = StepStamps {
        release_ns: release,
        plant_wake_ns: release + 20_000,
        measurement_publish_ns: release + 27_000,
        observer_input_ns: release + 40_000,
        estimate_publish_ns: release + 120_000,
        ..StepStamps::default()
    };
    let estimate = Estimate {
        header: header(40_000),
        state: estimate_state,
        variance,
        nis: 17.0 + 3.0 * (t * 11.0).sin(),
        nis_dof: 17,
        status: EstimateStatus {
            flags: EstimateStatus::EKF,
            rejected_channels: 0,
        },
        stamps,
    };
    let command = Command {
        header: header(130_000),
        current_a: currents,
        law_name: Command::encode_law_name("skyhook-nonlinear"),
        status: CommandStatus::default(),
        stamps: StepStamps {
            controller_input_ns: release + 130_000,
            command_publish_ns: release + 150_000,
            ..stamps
        },
    };
    (measurement, truth, estimate, command)
}

/// A fresh temporary directory for test `name`.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("skyloop-stream-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Log time of tick k in the sample recordings, ns.
pub fn log_time(k: u64) -> u64 {
    5_000_000_000 + k * 1_000_000
}

/// A recording of `ticks` realistic ticks written by RecordingWriter (metadata, a start
/// event, the four loop topics per tick); its size.
pub fn write_sample(path: &std::path::Path, ticks: u64) -> u64 {
    use skyloop_recording::{event_topic, MessageEncoding, RecordingWriter, WriterOptions};
    use skyloop_shared_types::messages::EventSource;
    // JSON, as the stream tests' chunk counts and encodings expect (CDR's smaller
    // records fill fewer chunks; cdr.rs streams CDR files).
    let options = WriterOptions {
        encoding: MessageEncoding::Json,
        ..WriterOptions::default()
    };
    let mut w = RecordingWriter::create_with(path, "skyloop", options).unwrap();
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("instance".to_string(), "test".to_string());
    w.write_metadata("skyloop", &meta).unwrap();
    let mut started = ServiceEvent::new(ServiceEventKind::Started);
    started.text = FixedText::new("{\"service\":\"plant\"}", "text").unwrap();
    w.write_on(&event_topic(EventSource::Plant), &started, log_time(0))
        .unwrap();
    for k in 0..ticks {
        let (m, t, e, c) = realistic_tick(k);
        let at = log_time(k);
        w.write(&m, at).unwrap();
        w.write(&t, at).unwrap();
        w.write(&e, at).unwrap();
        w.write(&c, at).unwrap();
    }
    w.finish().unwrap()
}

/// (offset, opcode, body length) of every top-level record up to the footer.
pub fn records_of(bytes: &[u8]) -> Vec<(usize, u8, usize)> {
    let mut out = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        out.push((pos, opcode, len));
        if opcode == 0x02 {
            break;
        }
        pos += 9 + len;
    }
    out
}

/// Everything a stream of `path` yields: its messages and its damages.
pub fn stream_all(
    path: &std::path::Path,
) -> (
    Vec<skyloop_recording::RecordedMessage>,
    Vec<skyloop_recording::Damage>,
) {
    use skyloop_recording::{RecordingStream, StreamItem};
    let mut messages = Vec::new();
    let mut damages = Vec::new();
    for item in RecordingStream::open(path).unwrap() {
        match item.unwrap() {
            StreamItem::Message(m) => messages.push(m),
            StreamItem::Damage(d) => damages.push(d),
            _ => {}
        }
    }
    (messages, damages)
}

/// RFC 4180: fields separated by commas, records by CRLF, quoted fields with doubled
/// quotes (and line breaks inside).
pub fn parse_csv(text: &str) -> Vec<Vec<String>> {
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
