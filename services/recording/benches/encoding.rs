//! Where the recorder's CPU and bytes go, per candidate encoding: today's JSON records
//! and CDR (ROS 2's binary encoding), zstd levels and chunk sizes, on 10 s of a realistic
//! loop at 1 kHz (Measurement, Truth, Estimate, Command each tick, an event every second).
//!
//! Prints, per topic and in total: encode time per message (the record made from the
//! message and written to bytes), bytes per message before compression, compressed bytes
//! per message and compression time (messages framed as MCAP message records, chunked
//! and compressed with zstd as the writer does); then the whole writer
//! (`RecordingWriter::create_with`, to a file in the temp directory) per candidate: file
//! bytes per minute and CPU per second of recording, with ratios against today's (JSON,
//! zstd 1, 1 MiB chunks). Times are the best of a few runs (the VM is noisy).
//!
//! `cargo bench -p skyloop-recording --bench encoding` (or scripts/bench-recording.sh).

#[path = "../tests/it/common/mod.rs"]
mod common;

use skyloop_recording::{event_topic, MessageEncoding, Recordable, RecordingWriter, WriterOptions};
use skyloop_shared_types::messages::{
    Command, Estimate, EventSource, FixedText, Measurement, ServiceEvent, ServiceEventKind, Truth,
};
use std::time::{Duration, Instant};

const SECONDS: u64 = 10;
const TICKS: u64 = SECONDS * 1000;
const RUNS: usize = 3;
/// Opcode, length and header of an MCAP message record.
const MESSAGE_RECORD_OVERHEAD: usize = 9 + 2 + 4 + 8 + 8;

struct Stream {
    measurements: Vec<Measurement>,
    truths: Vec<Truth>,
    estimates: Vec<Estimate>,
    commands: Vec<Command>,
    events: Vec<ServiceEvent>,
}

fn stream() -> Stream {
    let mut s = Stream {
        measurements: Vec::new(),
        truths: Vec::new(),
        estimates: Vec::new(),
        commands: Vec::new(),
        events: Vec::new(),
    };
    for k in 0..TICKS {
        let (m, t, e, c) = common::realistic_tick(k);
        s.measurements.push(m);
        s.truths.push(t);
        s.estimates.push(e);
        s.commands.push(c);
        if k % 1000 == 0 {
            let mut ev = ServiceEvent::new(ServiceEventKind::LawTookOver);
            ev.tick = k;
            ev.law = FixedText::new("skyhook-nonlinear", "law").unwrap();
            ev.from_law = FixedText::new("passive", "from_law").unwrap();
            ev.text =
                FixedText::new("{\"plugin\":\"libskyhook.so\",\"generation\":3}", "text").unwrap();
            s.events.push(ev);
        }
    }
    s
}

/// One topic's messages encoded: the bytes of each, and the best time per message.
struct Encoded {
    topic: &'static str,
    messages: Vec<Vec<u8>>,
    encode_ns_per_message: f64,
}

fn encode_all<M: Recordable>(msgs: &[M], encoding: MessageEncoding) -> Encoded {
    let mut buffer = Vec::with_capacity(16 * 1024);
    let mut best = Duration::MAX;
    for _ in 0..RUNS {
        let start = Instant::now();
        for m in msgs {
            encoding.encode(&m.to_record(), &mut buffer).unwrap();
            std::hint::black_box(&buffer);
        }
        best = best.min(start.elapsed());
    }
    let messages = msgs
        .iter()
        .map(|m| {
            encoding.encode(&m.to_record(), &mut buffer).unwrap();
            buffer.clone()
        })
        .collect();
    Encoded {
        topic: M::TOPIC,
        messages,
        encode_ns_per_message: best.as_nanos() as f64 / msgs.len() as f64,
    }
}

fn encode_stream(s: &Stream, encoding: MessageEncoding) -> Vec<Encoded> {
    vec![
        encode_all(&s.measurements, encoding),
        encode_all(&s.truths, encoding),
        encode_all(&s.estimates, encoding),
        encode_all(&s.commands, encoding),
        encode_all(&s.events, encoding),
    ]
}

/// Compressed bytes and best compression time of `messages` framed as MCAP message
/// records in chunks of `chunk_bytes`.
fn compress(messages: &[&[u8]], level: u32, chunk_bytes: usize) -> (usize, Duration) {
    let mut chunks: Vec<Vec<u8>> = Vec::new();
    let mut chunk = Vec::with_capacity(chunk_bytes + 16 * 1024);
    for m in messages {
        chunk.extend_from_slice(&[0u8; MESSAGE_RECORD_OVERHEAD]);
        chunk.extend_from_slice(m);
        if chunk.len() >= chunk_bytes {
            chunks.push(std::mem::take(&mut chunk));
        }
    }
    if !chunk.is_empty() {
        chunks.push(chunk);
    }
    let mut compressor = zstd::bulk::Compressor::new(level as i32).unwrap();
    let mut out = Vec::with_capacity(chunk_bytes + 64 * 1024);
    let mut best = Duration::MAX;
    let mut bytes = 0;
    for _ in 0..RUNS {
        bytes = 0;
        let start = Instant::now();
        for c in &chunks {
            out.clear();
            compressor.compress_to_buffer(c, &mut out).unwrap();
            bytes += out.len();
        }
        best = best.min(start.elapsed());
    }
    (bytes, best)
}

fn per_topic(s: &Stream) {
    println!("\nper topic (zstd 1, 1 MiB chunks of one topic alone), {SECONDS} s at 1 kHz:");
    println!(
        "{:<8} {:<13} {:>10} {:>10} {:>13} {:>13}",
        "encoding", "topic", "encode_ns", "raw_bytes", "zstd_bytes", "zstd_ns"
    );
    let mut totals = Vec::new();
    for encoding in [MessageEncoding::Json, MessageEncoding::Cdr] {
        let encoded = encode_stream(s, encoding);
        let (mut encode_ns, mut raw, mut zstd_bytes, mut zstd_ns, mut n) = (0.0, 0, 0, 0.0, 0);
        for e in &encoded {
            let refs: Vec<&[u8]> = e.messages.iter().map(Vec::as_slice).collect();
            let (bytes, time) = compress(&refs, 1, 1 << 20);
            let count = e.messages.len();
            let raw_bytes: usize = e.messages.iter().map(Vec::len).sum();
            println!(
                "{:<8} {:<13} {:>10.0} {:>10.0} {:>13.1} {:>13.0}",
                encoding.to_string(),
                e.topic,
                e.encode_ns_per_message,
                raw_bytes as f64 / count as f64,
                bytes as f64 / count as f64,
                time.as_nanos() as f64 / count as f64
            );
            encode_ns += e.encode_ns_per_message * count as f64;
            raw += raw_bytes;
            zstd_bytes += bytes;
            zstd_ns += time.as_nanos() as f64;
            n += count;
        }
        println!(
            "{:<8} {:<13} {:>10.0} {:>10.0} {:>13.1} {:>13.0}",
            encoding.to_string(),
            "all",
            encode_ns / n as f64,
            raw as f64 / n as f64,
            zstd_bytes as f64 / n as f64,
            zstd_ns / n as f64
        );
        totals.push((encoding, encode_ns, raw, zstd_bytes, zstd_ns));
    }
    let (j, c) = (&totals[0], &totals[1]);
    println!(
        "cdr / json: encode time {:.3}, raw bytes {:.3}, compressed bytes {:.3}, compression time {:.3}",
        c.1 / j.1,
        c.2 as f64 / j.2 as f64,
        c.3 as f64 / j.3 as f64,
        c.4 / j.4
    );
}

/// The interleaved stream (tick order) compressed at each level and chunk size.
fn levels_and_chunks(s: &Stream) {
    println!("\ninterleaved stream, compression only (encode cost above): per second of recording");
    println!(
        "{:<8} {:>5} {:>9} {:>12} {:>12} {:>10}",
        "encoding", "zstd", "chunk_KiB", "raw_MB_min", "zstd_MB_min", "zstd_ms_s"
    );
    for encoding in [MessageEncoding::Json, MessageEncoding::Cdr] {
        let encoded = encode_stream(s, encoding);
        let mut interleaved: Vec<&[u8]> = Vec::new();
        for k in 0..TICKS as usize {
            for e in &encoded[..4] {
                interleaved.push(&e.messages[k]);
            }
            if k % 1000 == 0 {
                interleaved.push(&encoded[4].messages[k / 1000]);
            }
        }
        let raw: usize = interleaved
            .iter()
            .map(|m| m.len() + MESSAGE_RECORD_OVERHEAD)
            .sum();
        for level in [1, 3, 6, 9] {
            for chunk_kib in [256, 1024, 4096] {
                let (bytes, time) = compress(&interleaved, level, chunk_kib << 10);
                println!(
                    "{:<8} {:>5} {:>9} {:>12.2} {:>12.2} {:>10.2}",
                    encoding.to_string(),
                    level,
                    chunk_kib,
                    raw as f64 * 60.0 / SECONDS as f64 / 1e6,
                    bytes as f64 * 60.0 / SECONDS as f64 / 1e6,
                    time.as_secs_f64() * 1e3 / SECONDS as f64
                );
            }
        }
    }
}

/// The whole writer: file bytes and time per second of recording.
fn writer(s: &Stream, options: WriterOptions) -> (u64, Duration) {
    let path = std::env::temp_dir().join(format!("skyloop-bench-{}.mcap", std::process::id()));
    let mut best = Duration::MAX;
    let mut size = 0;
    for _ in 0..RUNS {
        let start = Instant::now();
        let mut w = RecordingWriter::create_with(&path, "skyloop", options).unwrap();
        for k in 0..TICKS as usize {
            let at = k as u64 * 1_000_000;
            w.write(&s.measurements[k], at).unwrap();
            w.write(&s.truths[k], at).unwrap();
            w.write(&s.estimates[k], at).unwrap();
            w.write(&s.commands[k], at).unwrap();
            if k % 1000 == 0 {
                w.write_on(&event_topic(EventSource::Laws), &s.events[k / 1000], at)
                    .unwrap();
            }
        }
        size = w.finish().unwrap();
        best = best.min(start.elapsed());
    }
    std::fs::remove_file(&path).unwrap();
    (size, best)
}

fn whole_writer(s: &Stream) {
    println!("\nthe whole writer (encode + frame + compress + write), per second of recording:");
    println!(
        "{:<8} {:>5} {:>9} {:>10} {:>13} {:>11} {:>11}",
        "encoding", "zstd", "chunk_KiB", "MB_min", "cpu_ms_s", "bytes_ratio", "cpu_ratio"
    );
    let today = WriterOptions {
        encoding: MessageEncoding::Json,
        zstd_level: 1,
        chunk_bytes: 1 << 20,
    };
    let (base_size, base_time) = writer(s, today);
    let mut candidates = vec![today];
    for encoding in [MessageEncoding::Json, MessageEncoding::Cdr] {
        for (zstd_level, chunk_kib) in [(1, 256), (1, 1024), (1, 4096), (3, 1024), (6, 1024)] {
            let o = WriterOptions {
                encoding,
                zstd_level,
                chunk_bytes: chunk_kib << 10,
            };
            if o != today {
                candidates.push(o);
            }
        }
    }
    for o in candidates {
        let (size, time) = if o == today {
            (base_size, base_time)
        } else {
            writer(s, o)
        };
        println!(
            "{:<8} {:>5} {:>9} {:>10.2} {:>13.2} {:>11.3} {:>11.3}",
            o.encoding.to_string(),
            o.zstd_level,
            o.chunk_bytes >> 10,
            size as f64 * 60.0 / SECONDS as f64 / 1e6,
            time.as_secs_f64() * 1e3 / SECONDS as f64,
            size as f64 / base_size as f64,
            time.as_secs_f64() / base_time.as_secs_f64()
        );
    }
    println!("(cpu_ms_s: ms of one core per second of recording; /10 = % of a core)");
}

fn main() {
    let s = stream();
    per_topic(&s);
    levels_and_chunks(&s);
    whole_writer(&s);
}
