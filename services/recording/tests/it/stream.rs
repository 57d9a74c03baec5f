//! The streaming reader on real files written by RecordingWriter and damaged by the test:
//! the magic first, a directory, a cut, flipped bytes in the middle chunk, a corrupt
//! length, bad inner framing, a damaged first chunk (its channels), and that nothing
//! after a damage is given out unless it checks.

use crate::common;

use common::{records_of, stream_all, temp_dir, write_sample};
use skyloop_recording::{read_recording, RecordingError, RecordingStream, StreamItem};

const CHUNK: u8 = 0x06;

#[test]
fn a_2_gb_file_of_zeros_is_refused_after_its_magic() {
    let dir = temp_dir("zeros");
    let path = dir.join("zeros.mcap");
    let file = std::fs::File::create(&path).unwrap();
    file.set_len(2 << 30).unwrap();
    let err = RecordingStream::open(&path).unwrap_err();
    assert!(matches!(err, RecordingError::NotMcap { .. }), "{err}");
    assert!(err.to_string().contains("zeros.mcap"), "{err}");
    let err = read_recording(&path).unwrap_err();
    assert!(matches!(err, RecordingError::NotMcap { .. }), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_directory_is_said_to_be_one_once() {
    let dir = temp_dir("dir");
    let err = RecordingStream::open(&dir).unwrap_err();
    assert!(matches!(err, RecordingError::IsDirectory { .. }), "{err}");
    let text = format!("{:#}", anyhow_like(&err));
    assert_eq!(text.matches("is a directory").count(), 1, "{text}");
    assert_eq!(
        text.to_lowercase().matches("is a directory").count(),
        1,
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The error and its sources, as anyhow's `{:#}` prints them.
fn anyhow_like(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    text
}

#[test]
fn a_whole_file_streams_what_read_recording_reads_with_chunk_offsets_and_encodings() {
    let dir = temp_dir("whole");
    let path = dir.join("run.mcap");
    write_sample(&path, 600);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap();
    assert_eq!(full.damage, None);
    let mut stream = RecordingStream::open(&path).unwrap();
    let (mut messages, mut channels, mut metadata) = (Vec::new(), Vec::new(), Vec::new());
    while let Some(item) = stream.next_item().unwrap() {
        match item {
            StreamItem::Message(m) => {
                assert!(
                    channels
                        .iter()
                        .any(|c: &skyloop_recording::ChannelInfo| c.topic == m.topic),
                    "a message before its channel"
                );
                messages.push(m)
            }
            StreamItem::Channel(c) => channels.push(c),
            StreamItem::Metadata { name, entries } => metadata.push((name, entries)),
            StreamItem::Damage(d) => panic!("{d}"),
        }
    }
    assert_eq!(stream.profile(), "skyloop");
    assert_eq!(stream.bytes_read(), bytes.len() as u64);
    assert_eq!(messages, full.messages);
    assert_eq!(channels, full.channels);
    assert_eq!(metadata, full.metadata);
    assert_eq!(messages.len(), 600 * 4 + 1);
    let chunks: Vec<u64> = records_of(&bytes)
        .iter()
        .filter(|r| r.1 == CHUNK)
        .map(|r| r.0 as u64)
        .collect();
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    for m in &messages {
        assert!(chunks.contains(&m.chunk_offset), "{}", m.chunk_offset);
        assert_eq!(&*m.message_encoding, "json");
    }
    // Every chunk holds messages, in file order.
    let mut seen: Vec<u64> = messages.iter().map(|m| m.chunk_offset).collect();
    seen.dedup();
    assert_eq!(seen, chunks);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_cut_anywhere_yields_everything_before_the_cut_and_one_damage() {
    let dir = temp_dir("cut");
    let path = dir.join("run.mcap");
    write_sample(&path, 600);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap();
    let cut_path = dir.join("cut.mcap");
    let mut cuts = 0;
    for len in (9..bytes.len())
        .step_by(4099)
        .chain([bytes.len() / 2, bytes.len() - 1, 8])
    {
        std::fs::write(&cut_path, &bytes[..len]).unwrap();
        let (messages, damages) = stream_all(&cut_path);
        assert_eq!(damages.len(), 1, "cut at {len}: {damages:?}");
        assert!(
            damages[0].offset <= len as u64,
            "cut at {len}: {}",
            damages[0]
        );
        assert_eq!(
            messages[..],
            full.messages[..messages.len()],
            "cut at {len}"
        );
        // Every chunk that ends before the cut is there.
        let whole_chunks = full
            .messages
            .iter()
            .filter(|m| {
                let at = m.chunk_offset as usize;
                let body = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
                at + 9 + body <= len
            })
            .count();
        assert!(messages.len() >= whole_chunks, "cut at {len}");
        cuts += 1;
    }
    assert!(cuts > 10);
    // Cut in half: the messages of every chunk before the half, then one damage there.
    std::fs::write(&cut_path, &bytes[..bytes.len() / 2]).unwrap();
    let (messages, damages) = stream_all(&cut_path);
    println!(
        "cut in half: {} of {} messages, {}",
        messages.len(),
        full.messages.len(),
        damages[0]
    );
    assert!(!messages.is_empty() && messages.len() < full.messages.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The offsets of the chunks of `bytes` and of the record after each.
fn chunks_of(bytes: &[u8]) -> Vec<(usize, usize)> {
    records_of(bytes)
        .iter()
        .filter(|r| r.1 == CHUNK)
        .map(|&(at, _, len)| (at, at + 9 + len))
        .collect()
}

/// Checks that the stream of `bad` holds every message of `full` except those of the
/// chunk at `lost`, and exactly one damage, at `lost`.
fn assert_costs_one_chunk(
    bad: &std::path::Path,
    full: &[skyloop_recording::RecordedMessage],
    lost: usize,
    what: &str,
) {
    let (messages, damages) = stream_all(bad);
    let expected: Vec<_> = full
        .iter()
        .filter(|m| m.chunk_offset != lost as u64)
        .cloned()
        .collect();
    assert!(
        expected.len() < full.len(),
        "{what}: the chunk holds messages"
    );
    assert_eq!(damages.len(), 1, "{what}: {damages:?}");
    assert_eq!(damages[0].offset, lost as u64, "{what}: {}", damages[0]);
    assert_eq!(messages.len(), expected.len(), "{what}: {}", damages[0]);
    assert!(messages == expected, "{what}");
    println!(
        "{what}: {} of {} messages, {}",
        messages.len(),
        full.len(),
        damages[0]
    );
}

#[test]
fn a_damaged_middle_chunk_costs_that_chunk_only() {
    let dir = temp_dir("middle");
    let path = dir.join("run.mcap");
    write_sample(&path, 900);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap().messages;
    let chunks = chunks_of(&bytes);
    assert!(chunks.len() >= 4, "{} chunks", chunks.len());
    let (middle, middle_end) = chunks[chunks.len() / 2];
    let bad = dir.join("bad.mcap");

    // Flipped bytes in its compressed data.
    let mut b = bytes.clone();
    for i in 0..4 {
        b[(middle + middle_end) / 2 + i * 101] ^= 0x5a;
    }
    std::fs::write(&bad, &b).unwrap();
    assert_costs_one_chunk(&bad, &full, middle, "flipped bytes");

    // Its CRC.
    let mut b = bytes.clone();
    b[middle + 9 + 24] ^= 0x01;
    std::fs::write(&bad, &b).unwrap();
    assert_costs_one_chunk(&bad, &full, middle, "its CRC");

    // A corrupt length: longer, shorter, far past the end.
    for (byte, flip) in [(1, 0x01u8), (2, 0x01), (8, 0x10)] {
        let mut b = bytes.clone();
        b[middle + byte] ^= flip;
        std::fs::write(&bad, &b).unwrap();
        assert_costs_one_chunk(
            &bad,
            &full,
            middle,
            &format!("length byte {byte} ^ {flip:#04x}"),
        );
    }

    // Bad inner framing under a good CRC: the chunk replaced by an uncompressed one of the
    // same size whose first record claims more bytes than the chunk holds.
    let body_len = middle_end - middle - 9;
    let data_len = body_len - (8 + 8 + 8 + 4 + 4 + 8);
    let mut data = vec![0u8; data_len];
    data[0] = 0x05;
    data[1..9].copy_from_slice(&(data_len as u64).to_le_bytes());
    let mut chunk = Vec::new();
    chunk.push(CHUNK);
    chunk.extend_from_slice(&(body_len as u64).to_le_bytes());
    chunk.extend_from_slice(&bytes[middle + 9..middle + 9 + 16]); // its times
    chunk.extend_from_slice(&(data_len as u64).to_le_bytes());
    chunk.extend_from_slice(&crc32fast::hash(&data).to_le_bytes());
    chunk.extend_from_slice(&0u32.to_le_bytes()); // no compression
    chunk.extend_from_slice(&(data_len as u64).to_le_bytes());
    chunk.extend_from_slice(&data);
    assert_eq!(chunk.len(), middle_end - middle);
    let mut b = bytes.clone();
    b[middle..middle_end].copy_from_slice(&chunk);
    std::fs::write(&bad, &b).unwrap();
    let (_, damages) = stream_all(&bad);
    assert!(
        damages[0].detail.contains("inside the chunk"),
        "{}",
        damages[0]
    );
    assert_costs_one_chunk(&bad, &full, middle, "bad inner framing");

    // read_recording stops at the damage, as the replay needs.
    let rec = read_recording(&bad).unwrap();
    assert_eq!(rec.damage.unwrap().offset, middle as u64);
    assert!(rec.messages.iter().all(|m| m.chunk_offset < middle as u64));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_damaged_first_chunk_leaves_its_channels_to_the_summary() {
    let dir = temp_dir("first");
    let path = dir.join("run.mcap");
    write_sample(&path, 600);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap();
    let (first, first_end) = chunks_of(&bytes)[0];
    let mut b = bytes.clone();
    b[(first + first_end) / 2] ^= 0xff;
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, &b).unwrap();
    // A finished file: the channels and schemas come from its summary.
    assert_costs_one_chunk(&bad, &full.messages, first, "first chunk");
    let mut channels = Vec::new();
    for item in RecordingStream::open(&bad).unwrap() {
        if let StreamItem::Channel(c) = item.unwrap() {
            channels.push(c);
        }
    }
    let mut expected = full.channels.clone();
    expected.sort_by(|a, b| a.topic.cmp(&b.topic));
    channels.sort_by(|a, b| a.topic.cmp(&b.topic));
    assert_eq!(channels, expected);

    // Without a summary (the file cut at its data end, as a recorder killed before it
    // finished leaves it), the messages of those channels cannot be named: each later
    // chunk says how many it skipped, and nothing is given out under a wrong name.
    let data_end = records_of(&b).iter().find(|r| r.1 == 0x0f).unwrap().0;
    std::fs::write(&bad, &b[..data_end]).unwrap();
    let (messages, damages) = stream_all(&bad);
    let chunks = chunks_of(&bytes).len();
    assert!(messages.is_empty(), "{} messages", messages.len());
    assert_eq!(damages.len(), 1 + (chunks - 1) + 1, "{damages:?}");
    assert!(damages[1..chunks]
        .iter()
        .all(|d| d.detail.contains("no readable record defines")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nothing_after_a_damage_is_given_out_unchecked() {
    let dir = temp_dir("flips");
    let path = dir.join("run.mcap");
    write_sample(&path, 600);
    let bytes = std::fs::read(&path).unwrap();
    let full = read_recording(&path).unwrap();
    let bad = dir.join("bad.mcap");
    let mut positions = 0;
    let mut flipped_metadata = 0;
    for at in (8..bytes.len()).step_by(3001) {
        for flip in [0x01u8, 0xff] {
            let mut b = bytes.clone();
            b[at] ^= flip;
            std::fs::write(&bad, &b).unwrap();
            let what = format!("byte {at} ^ {flip:#04x}");
            let mut damages = 0;
            let mut metadata = Vec::new();
            let mut next = 0;
            for item in RecordingStream::open(&bad).unwrap() {
                match item.unwrap() {
                    StreamItem::Damage(_) => damages += 1,
                    // Every message is one of the file's, in order.
                    StreamItem::Message(m) => {
                        let i = full.messages[next..]
                            .iter()
                            .position(|f| *f == m)
                            .unwrap_or_else(|| panic!("{what}: a message not in the file"));
                        next += i + 1;
                    }
                    StreamItem::Metadata { name, entries } => metadata.push((name, entries)),
                    StreamItem::Channel(c) => {
                        assert!(full.channels.contains(&c), "{what}: {c:?}")
                    }
                }
            }
            assert!(damages >= 1, "{what}: a corrupt byte went unnoticed");
            // Metadata read is the file's, or fewer of its records (corrupt metadata may
            // be given out, having no check of its own, but then it is the data
            // section's CRC that found the damage, and the check above holds).
            if metadata.iter().any(|m| !full.metadata.contains(m)) {
                flipped_metadata += 1;
            }
            positions += 1;
        }
    }
    assert!(positions > 100, "{positions}");
    println!("{positions} flips, {flipped_metadata} gave out corrupt metadata (and a damage)");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_shorter_than_the_magic_is_one_damage() {
    let dir = temp_dir("short");
    let path = dir.join("short.mcap");
    std::fs::write(&path, &mcap::MAGIC[..5]).unwrap();
    let items: Vec<StreamItem> = RecordingStream::open(&path)
        .unwrap()
        .map(|i| i.unwrap())
        .collect();
    assert!(
        matches!(&items[..], [StreamItem::Damage(d)] if d.offset == 0),
        "{items:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
