//! The screen of `skyloop top`: its event loop polls a [`ReportSource`] on its own clock
//! (the interval, never a listener), feeds the [`Model`], draws it with [`view`] and reads
//! the keys — `q`, `Esc` and Ctrl-C quit, ←/→ (Tab) choose the instance, `s` the service
//! whose stages are shown. The terminal is restored however it ends: on return, on error,
//! on SIGTERM/SIGINT (checked every turn) and on a panic (ratatui's hook).

use crate::model::Model;
use crate::source::ReportSource;
use crate::top::TopOptions;
use crate::view::{self, Ui};
use crate::TelemetryError;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::messages::StatsSource;
use std::io::IsTerminal;
use std::time::Instant;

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

/// The screen of `source` (`watched`: the root or the endpoints, for the footer), until
/// a quit key or a signal.
pub(crate) fn screen(
    mut source: impl ReportSource,
    watched: String,
    options: &TopOptions,
    shutdown: &Shutdown,
) -> Result<(), TelemetryError> {
    if !std::io::stdout().is_terminal() {
        return Err(TelemetryError::NotATerminal);
    }
    let interval = options.interval;
    let mut ui = Ui {
        selected: 0,
        stages_of: StatsSource::Plant,
        root: watched,
        interval,
    };
    let mut model = Model::new();
    let mut terminal = ratatui::try_init().map_err(terminal_error("set up"))?;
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
                .map_err(terminal_error("draw on"))?;
            redraw = false;
        }
        let wait = next_poll.saturating_duration_since(Instant::now());
        if !event::poll(wait).map_err(terminal_error("read"))? {
            continue;
        }
        match event::read().map_err(terminal_error("read"))? {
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

/// A terminal error of `what` (`cannot {what} the terminal`).
fn terminal_error(what: &'static str) -> impl Fn(std::io::Error) -> TelemetryError {
    move |source| TelemetryError::Terminal { what, source }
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
