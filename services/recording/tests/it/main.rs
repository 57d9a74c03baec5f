//! The recording crate's integration tests, one test binary: each module was a test file
//! of its own; [`common`] is what they share (each module's scratch directories carry its
//! own prefix and the PID, so they run side by side).
//!
//! `tests/stream_memory.rs` stays a binary of its own: its global allocator measures the
//! peak of the whole process's live heap bytes, which any test running beside it on
//! another thread would add to.

mod common;

mod cdr;
mod export;
mod mcap_files;
mod observer_keyframe;
mod python_reader;
mod records;
mod stream;
