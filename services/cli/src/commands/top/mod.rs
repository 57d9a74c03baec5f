//! `skyloop top`: live telemetry of the running loops. The screen's event loop is here:
//! it polls a [`ReportSource`] on its own clock (`--interval-ms`, never a listener), feeds
//! the [`model::Model`], draws it with [`view`] and reads the keys — `q`, `Esc` and
//! Ctrl-C quit, ←/→ (Tab) choose the instance, `s` the service whose stages are shown.
//! The terminal is restored however it ends: on return, on error, on SIGTERM/SIGINT
//! (checked every turn) and on a panic (ratatui's hook). `--json` and `--once --json`
//! print instead ([`json`]). `--zenoh ENDPOINT` shows other hosts' loops through their
//! bridges ([`remote`]) on the same screen.

mod json;
pub mod model;
pub mod remote;
pub mod source;
pub mod view;

use crate::reach::reach;
use crate::telemetry_args::TopArgs;
use anyhow::{bail, Context, Result};
use model::Model;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::StatsSource;
use source::{LocalSource, ReportSource};
use std::io::IsTerminal;
use std::time::{Duration, Instant};
use view::Ui;

/// `skyloop top`.
pub fn run(args: &TopArgs) -> Result<()> {
    if !args.zenoh.is_empty() {
        return run_remote(args);
    }
    let reached = reach(args.instance.as_deref())?;
    let source = LocalSource::new(reached.root.clone(), args.instance.clone());
    if args.once {
        return json::once(source, &reached, args.instance.as_deref());
    }
    let shutdown = Shutdown::install().context("cannot install the SIGINT/SIGTERM handlers")?;
    if args.json {
        json::stream(source, &reached, args, &shutdown)
    } else {
        screen(source, reached.root.display().to_string(), args, &shutdown)
    }
}

/// `skyloop top --zenoh ENDPOINT…`: the same, from other hosts' bridges.
fn run_remote(args: &TopArgs) -> Result<()> {
    let source = remote::ZenohSource::connect(&args.zenoh, args.instance.clone())?;
    if args.once {
        return json::once_remote(source);
    }
    let shutdown = Shutdown::install().context("cannot install the SIGINT/SIGTERM handlers")?;
    if args.json {
        json::stream_remote(source, args, &shutdown)
    } else {
        let label = source.label();
        screen(source, label, args, &shutdown)
    }
}

/// Says on stderr why an instance's stats cannot be read (`--once`, `list`).
pub fn report_problems(source: &LocalSource) {
    for (instance, problem) in source.problems() {
        crate::output::say_err!(
            "skyloop: cannot read the stats of instance `{instance}`: {problem}"
        );
    }
}

/// Leaves raw mode and the alternate screen when dropped.
struct Restore;

impl Drop for Restore {
    fn drop(&mut self) {
        ratatui::restore();
    }
}

/// What a key asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Action {
    Quit,
    Next,
    Previous,
    NextStages,
    Nothing,
}

fn action(key: KeyEvent) -> Action {
    if key.kind != KeyEventKind::Press {
        return Action::Nothing;
    }
    match key.code {
        KeyCode::Char('q') | KeyCode::Esc => Action::Quit,
        KeyCode::Char('c') if key.modifiers.contains(KeyModifiers::CONTROL) => Action::Quit,
        KeyCode::Right | KeyCode::Tab => Action::Next,
        KeyCode::Left | KeyCode::BackTab => Action::Previous,
        KeyCode::Char('s') => Action::NextStages,
        _ => Action::Nothing,
    }
}

fn next_source(s: StatsSource) -> StatsSource {
    match s {
        StatsSource::Plant => StatsSource::Observer,
        StatsSource::Observer => StatsSource::Controller,
        StatsSource::Controller => StatsSource::Plant,
    }
}

/// The screen, until a quit key or a signal.
fn screen(
    mut source: impl ReportSource,
    watched: String,
    args: &TopArgs,
    shutdown: &Shutdown,
) -> Result<()> {
    if !std::io::stdout().is_terminal() {
        bail!(
            "skyloop top draws on a terminal and standard output is not one: use `skyloop top \
             --json` (a stream of JSON lines) or `skyloop top --once --json`"
        );
    }
    let interval = Duration::from_millis(args.interval_ms);
    let mut ui = Ui {
        selected: 0,
        stages_of: StatsSource::Plant,
        root: watched,
        interval,
    };
    let mut model = Model::new();
    let mut terminal = ratatui::try_init().context("cannot set up the terminal")?;
    let _restore = Restore;
    let mut next_poll = Instant::now();
    let mut redraw = true;
    while !shutdown.requested() {
        let now = Instant::now();
        if now >= next_poll {
            for (host, report) in source.poll()? {
                model.ingest(now, host, report);
            }
            model.set_known(now, &source.known());
            next_poll = now + interval;
            redraw = true;
        }
        if redraw {
            terminal
                .draw(|frame| view::draw(frame, &model, &ui, now))
                .context("cannot draw on the terminal")?;
            redraw = false;
        }
        let wait = next_poll.saturating_duration_since(Instant::now());
        if !event::poll(wait).context("cannot read the terminal")? {
            continue;
        }
        match event::read().context("cannot read the terminal")? {
            Event::Key(key) => match action(key) {
                Action::Quit => break,
                Action::Next => ui.selected = ui.selected.wrapping_add(1),
                Action::Previous => {
                    ui.selected = (ui.selected + model.count().max(1) - 1) % model.count().max(1)
                }
                Action::NextStages => ui.stages_of = next_source(ui.stages_of),
                Action::Nothing => continue,
            },
            Event::Resize(..) => {}
            _ => continue,
        }
        redraw = true;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(code: KeyCode, modifiers: KeyModifiers) -> KeyEvent {
        KeyEvent::new(code, modifiers)
    }

    #[test]
    fn q_escape_and_control_c_quit_and_a_plain_c_does_not() {
        assert_eq!(
            action(key(KeyCode::Char('q'), KeyModifiers::NONE)),
            Action::Quit
        );
        assert_eq!(action(key(KeyCode::Esc, KeyModifiers::NONE)), Action::Quit);
        assert_eq!(
            action(key(KeyCode::Char('c'), KeyModifiers::CONTROL)),
            Action::Quit
        );
        assert_eq!(
            action(key(KeyCode::Char('c'), KeyModifiers::NONE)),
            Action::Nothing
        );
        assert_eq!(action(key(KeyCode::Tab, KeyModifiers::NONE)), Action::Next);
        let mut s = StatsSource::Plant;
        for _ in 0..3 {
            s = next_source(s);
        }
        assert_eq!(s, StatsSource::Plant);
    }
}
