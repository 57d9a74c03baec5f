//! The streaming reader's memory is bounded by a chunk, not by the file: a counting
//! global allocator (its own test binary, so that no other test's allocations count)
//! measures the peak of live heap bytes while a file of many chunks is streamed, exported
//! and plotted, against what reading it whole costs.
// The counting allocator implements `GlobalAlloc` (realloc and alloc_zeroed are the
// trait's defaults, through alloc and dealloc, so they are counted too).
#![allow(unsafe_code)]

#[path = "it/common/mod.rs"]
mod common;

use skyloop_recording::{export_csv, read_recording, tick_samples, RecordingStream, StreamItem};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is forwarded unchanged to the system allocator; the wrapper only
// updates atomic counters, which neither allocate nor can fail.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is passed through unchanged.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is passed through unchanged.
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The peak of live heap bytes above what was live before, while `f` runs.
fn peak_of<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let out = f();
    (out, PEAK.load(Ordering::Relaxed) - before)
}

#[test]
fn streaming_holds_one_chunk_not_the_file() {
    let dir = common::temp_dir("memory");
    let path = dir.join("run.mcap");
    // ≈ 5.7 kB of JSON per tick: ≈ 34 MB of JSON in ≈ 33 chunks of 1 MiB.
    let ticks = 6000;
    let size = common::write_sample(&path, ticks);
    let chunk_bytes = skyloop_recording::writer::CHUNK_BYTES as usize;

    let (json_bytes, stream_peak) = peak_of(|| {
        let mut json_bytes = 0;
        let mut messages = 0;
        for item in RecordingStream::open(&path).unwrap() {
            match item.unwrap() {
                StreamItem::Message(m) => {
                    json_bytes += m.data.len();
                    messages += 1;
                }
                StreamItem::Damage(d) => panic!("{d}"),
                _ => {}
            }
        }
        assert_eq!(messages, ticks as usize * 4 + 1);
        json_bytes
    });
    let (_, whole_peak) = peak_of(|| read_recording(&path).unwrap());
    let (export, export_peak) = peak_of(|| {
        export_csv(&mut RecordingStream::open(&path).unwrap(), &dir.join("csv")).unwrap()
    });
    let (samples, plot_peak) = peak_of(|| {
        tick_samples(&mut RecordingStream::open(&path).unwrap(), 4096)
            .unwrap()
            .samples
            .len()
    });
    println!(
        "{ticks} ticks, {size} bytes of file, {json_bytes} bytes of JSON, chunks of {chunk_bytes}: \
         peak live heap streaming {stream_peak}, exporting {export_peak}, tick samples \
         {plot_peak}, read_recording {whole_peak}"
    );
    assert!(json_bytes > 30 * chunk_bytes, "a file of many chunks");
    // A chunk's compressed body, its JSON and its messages (≈ 2 × 1 MiB), buffers.
    assert!(
        stream_peak < 4 * chunk_bytes,
        "streaming peak {stream_peak}"
    );
    assert!(export_peak < 5 * chunk_bytes, "export peak {export_peak}");
    assert!(export.report.is_clean());
    assert_eq!(samples, ticks as usize);
    // The samples themselves are the plot's (≈ 0.8 kB a tick, a growing Vec), the window
    // 4096 ticks of Truth and Command (≈ 2 MB); the reading adds a chunk.
    let sample_bytes = ticks as usize * std::mem::size_of::<skyloop_model::TickSample>();
    assert!(
        plot_peak < 6 * chunk_bytes + 3 * sample_bytes,
        "plot peak {plot_peak}"
    );
    // The counter counts: reading the whole file holds all of its JSON.
    assert!(whole_peak > json_bytes, "read_recording peak {whole_peak}");
    let _ = std::fs::remove_dir_all(&dir);
}
