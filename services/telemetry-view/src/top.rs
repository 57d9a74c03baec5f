//! `skyloop top`: live telemetry of the running loops. [`top`] chooses the source — this
//! machine's loops under the IPC root it reaches ([`LocalSource`]), or other hosts' through
//! their bridges ([`ZenohSource`]) — and the output: the screen ([`crate::screen`]), or
//! JSON ([`crate::json`]).

use crate::json;
use crate::remote::ZenohSource;
use crate::screen::screen;
use crate::source::LocalSource;
use crate::TelemetryError;
use skyloop_bridge::Endpoint;
use skyloop_runtime::guard::reach::reach;
use skyloop_runtime::shutdown::Shutdown;
use std::io::Write;
use std::time::Duration;

/// What `top` shows, and from where.
#[derive(Debug, Clone, PartialEq)]
pub struct TopOptions {
    /// Watch this instance only (default: every instance the source shows).
    pub instance: Option<String>,
    /// How often the stats are polled and the screen redrawn (`--json`: the stream's
    /// polling period).
    pub interval: Duration,
    /// The screen, the NDJSON stream, or one document.
    pub output: TopOutput,
    /// Other hosts' bridges to show instead of this machine's loops (empty: this machine).
    pub zenoh: Vec<Endpoint>,
}

/// How `top` shows what it reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TopOutput {
    /// The ratatui screen, until a quit key or a signal (standard output a terminal).
    Screen,
    /// One `skyloop.stats.v1` JSON line per stats message ([`json::stream`]).
    JsonStream,
    /// One `skyloop.top.v1` document of the latest stats ([`json::once`]).
    JsonOnce,
}

/// `skyloop top`: documents on `out` (the screen draws on standard output itself), why
/// an instance or a service cannot be shown on `diagnostics`.
pub fn top(
    options: &TopOptions,
    out: &mut dyn Write,
    diagnostics: &mut dyn Write,
) -> Result<(), TelemetryError> {
    if !options.zenoh.is_empty() {
        return top_remote(options, out, diagnostics);
    }
    let reached = reach(options.instance.as_deref(), diagnostics)?;
    let source = LocalSource::new(reached.root.clone(), options.instance.clone());
    if options.output == TopOutput::JsonOnce {
        return json::once(
            source,
            &reached,
            options.instance.as_deref(),
            out,
            diagnostics,
        );
    }
    let shutdown = install_shutdown()?;
    match options.output {
        TopOutput::JsonStream => json::stream(source, &reached, options, &shutdown, out),
        _ => screen(
            source,
            reached.root.display().to_string(),
            options,
            &shutdown,
        ),
    }
}

/// `top` from other hosts' bridges.
fn top_remote(
    options: &TopOptions,
    out: &mut dyn Write,
    diagnostics: &mut dyn Write,
) -> Result<(), TelemetryError> {
    let source = ZenohSource::connect(&options.zenoh, options.instance.clone())?;
    if options.output == TopOutput::JsonOnce {
        return json::once_remote(source, out, diagnostics);
    }
    let shutdown = install_shutdown()?;
    match options.output {
        TopOutput::JsonStream => json::stream_remote(source, options, &shutdown, out),
        _ => {
            let label = source.label();
            screen(source, label, options, &shutdown)
        }
    }
}

fn install_shutdown() -> Result<Shutdown, TelemetryError> {
    Shutdown::install().map_err(TelemetryError::Signals)
}
