//! Writing results: files appear whole or not at all (through the one helper every
//! skyloop program uses, [`skyloop_runtime::results`]: temporary file, fsync, rename), so
//! an interrupted run or a full disk never leaves a truncated CSV or JSON, nor a
//! temporary file, behind. Every JSON document the CLI writes or prints goes through
//! [`document_text`], which puts `schema_version` first. Standard output and error go
//! through `say!`, `say_raw!` and `say_err!` (over `skyloop_latency::console`, shared with
//! the `skyloop-latency` binary), never `println!`, which panics when standard output is
//! full or closed. Under `--json` ([`set_json_stdout`]) standard output carries the JSON
//! document alone: `say!` and `say_raw!` then write to standard error.

pub use skyloop_latency::console::{flush_stdout, StdoutError};
pub use skyloop_latency::say_err;

use anyhow::{Context, Result};
use serde_json::{Map, Value};
use skyloop_runtime::results::SCHEMA_VERSION;
use std::fmt;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether standard output is reserved for the JSON document (`--json`).
static JSON_STDOUT: AtomicBool = AtomicBool::new(false);

/// Reserves standard output for the JSON document (`--json`): the human text of `say!`
/// and `say_raw!` goes to standard error from now on.
pub fn set_json_stdout(on: bool) {
    JSON_STDOUT.store(on, Ordering::Relaxed);
}

/// Writes human text to standard output, or to standard error under `--json`. Use it
/// through `say!` and `say_raw!`.
pub fn human_fmt(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    if JSON_STDOUT.load(Ordering::Relaxed) {
        skyloop_latency::console::stderr_fmt(args);
        Ok(())
    } else {
        skyloop_latency::console::stdout_fmt(args)
    }
}

/// `println!` of human text that returns `Result<(), StdoutError>` instead of panicking
/// (standard error under `--json`): `say!("wrote {}", path.display())?;`.
macro_rules! say {
    ($($arg:tt)+) => {
        $crate::output::human_fmt(::std::format_args!("{}\n", ::std::format_args!($($arg)+)))
    };
}
/// `print!` of human text, as [`say!`] without the newline.
macro_rules! say_raw {
    ($($arg:tt)+) => {
        $crate::output::human_fmt(::std::format_args!($($arg)+))
    };
}
pub(crate) use {say, say_raw};

/// `value` as an indented JSON document with `schema_version` ([`SCHEMA_VERSION`]) as its
/// first field, and a final newline. The other fields keep their order; a
/// `schema_version` already in `value` is replaced. A value that is not an object is
/// written as it is.
pub fn document_text(value: &Value) -> Result<String> {
    #[derive(serde::Serialize)]
    struct Versioned<'a> {
        schema_version: u32,
        #[serde(flatten)]
        body: &'a Map<String, Value>,
    }
    let mut text = match value {
        Value::Object(fields) if fields.contains_key("schema_version") => {
            let mut body = fields.clone();
            body.remove("schema_version");
            serde_json::to_string_pretty(&Versioned {
                schema_version: SCHEMA_VERSION,
                body: &body,
            })
        }
        Value::Object(body) => serde_json::to_string_pretty(&Versioned {
            schema_version: SCHEMA_VERSION,
            body,
        }),
        other => serde_json::to_string_pretty(other),
    }
    .context("cannot format a JSON document")?;
    text.push('\n');
    Ok(text)
}

/// Prints `value` on standard output as a JSON document ([`document_text`]): what
/// `--json` prints.
pub fn print_document(value: &Value) -> Result<()> {
    skyloop_latency::console::stdout_fmt(format_args!("{}", document_text(value)?))?;
    Ok(())
}

/// Creates `dir` (and parents) with a clear error.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename; see
/// [`skyloop_runtime::results`]).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(skyloop_runtime::results::write_atomically(path, bytes)?)
}

/// Writes `value` atomically as a JSON document ([`document_text`]: `schema_version`
/// first).
pub fn write_json(path: &Path, value: &Value) -> Result<()> {
    write_atomically(path, document_text(value)?.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_document_starts_with_its_schema_version_and_keeps_its_fields() {
        let value = json!({"a_s": 1.5, "nested": {"x_m": [1, 2]}, "b": "text"});
        let text = document_text(&value).unwrap();
        let first = text.lines().nth(1).unwrap();
        assert_eq!(
            first.trim(),
            format!("\"schema_version\": {SCHEMA_VERSION},")
        );
        let mut back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["schema_version"], SCHEMA_VERSION);
        back.as_object_mut().unwrap().remove("schema_version");
        assert_eq!(back, value);
        assert!(text.ends_with("}\n"));
    }

    #[test]
    fn a_schema_version_already_present_is_written_once_and_first() {
        let text = document_text(&json!({"a": 1, "schema_version": 99})).unwrap();
        assert_eq!(text.matches("schema_version").count(), 1, "{text}");
        assert!(text.lines().nth(1).unwrap().contains("schema_version"));
        let back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back["schema_version"], SCHEMA_VERSION);
    }
}
