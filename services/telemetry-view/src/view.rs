//! How `skyloop top` draws its [`Model`] with ratatui: for the selected instance, a table
//! of its services (state, rate, iterations, pid, memory, CPU, uptime), one line each for
//! the plant's misses and safe state, the controller's law and the observer's health, the
//! stage table of one service (p50/p99/max over the last second and since start, µs) and
//! the sparkline of the plant's end-to-end p99 over the last minute. Everything fits an
//! 80×24 terminal; a stale service is drawn grey with how long it has been silent.
//! Pure drawing: tested against ratatui's `TestBackend`.

use crate::model::{InstanceKey, InstanceView, Liveness, Model, ServiceView};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph, Row, Sparkline, Table};
use ratatui::Frame;
use skyloop_shared_types::config::LatencyStage;
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::{PercentilesReport, StatsReport};
use std::time::{Duration, Instant};

/// What the user chose, beside the model.
#[derive(Debug, Clone, PartialEq)]
pub struct Ui {
    /// The instance shown (an index into the model's instances, wrapping).
    pub selected: usize,
    /// The service whose stage table is shown.
    pub stages_of: StatsSource,
    /// The IPC root watched, for the footer.
    pub root: String,
    /// The poll interval, for the footer.
    pub interval: Duration,
}

/// Draws the whole screen.
pub fn draw(frame: &mut Frame, model: &Model, ui: &Ui, now: Instant) {
    let [title, body, footer] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(0),
        Constraint::Length(1),
    ])
    .areas(frame.area());
    frame.render_widget(footer_line(ui), footer);
    let Some((key, view)) = model.nth(ui.selected) else {
        frame.render_widget(
            Paragraph::new(Line::from("skyloop top").style(bold())),
            title,
        );
        frame.render_widget(
            Paragraph::new(vec![
                Line::from(format!("no skyloop instance is running under {}", ui.root)),
                Line::from("waiting for one (q quits)"),
            ]),
            body,
        );
        return;
    };
    frame.render_widget(title_line(key, ui.selected, model.count()), title);
    draw_instance(frame, body, view, ui, now);
}

fn bold() -> Style {
    Style::default().add_modifier(Modifier::BOLD)
}

fn title_line(key: &InstanceKey, selected: usize, count: usize) -> Paragraph<'static> {
    let (host, instance) = key;
    let host = host.as_deref().unwrap_or("this host");
    Paragraph::new(Line::from(vec![
        Span::styled("skyloop top", bold()),
        Span::raw("  instance "),
        Span::styled(instance.clone(), bold().fg(Color::Cyan)),
        Span::raw(format!(
            " ({host})  [{}/{count}]",
            selected % count.max(1) + 1
        )),
    ]))
}

fn footer_line(ui: &Ui) -> Paragraph<'static> {
    Paragraph::new(Line::from(format!(
        "q quit  ←/→ instance  s stages: {}  │ every {} ms, {}",
        ui.stages_of.name(),
        ui.interval.as_millis(),
        ui.root
    )))
    .style(Style::default().fg(Color::DarkGray))
}

fn draw_instance(frame: &mut Frame, area: Rect, view: &InstanceView, ui: &Ui, now: Instant) {
    if view.services.is_empty() {
        let text = match &view.problem {
            Some(p) => format!("its stats cannot be read: {p}"),
            None => "waiting for its first stats (one a second per service)".to_string(),
        };
        frame.render_widget(Paragraph::new(text), area);
        return;
    }
    let [services, health, stages, spark] = Layout::vertical([
        Constraint::Length(5),
        Constraint::Length(3),
        Constraint::Length(10),
        Constraint::Min(2),
    ])
    .areas(area);
    frame.render_widget(services_table(view, now), services);
    frame.render_widget(Paragraph::new(health_lines(view)), health);
    frame.render_widget(stages_table(view, ui.stages_of), stages);
    frame.render_widget(sparkline(view), spark);
}

fn section(title: String) -> Block<'static> {
    Block::default()
        .borders(Borders::TOP)
        .title(Span::styled(title, bold()))
}

fn services_table(view: &InstanceView, now: Instant) -> Table<'static> {
    let header = Row::new([
        "service", "state", "rate Hz", "handled", "pid", "RSS", "CPU %", "uptime",
    ])
    .style(bold());
    let rows = StatsSource::ALL.iter().map(|&source| {
        let Some(s) = view.service(source) else {
            return Row::new([source.name().to_string(), "–".into()])
                .style(Style::default().fg(Color::DarkGray));
        };
        let r = &s.latest;
        let (state, style) = match s.liveness(now) {
            Liveness::Up if s.restarts > 0 => (
                format!("up ↻{}", s.restarts),
                Style::default().fg(Color::Yellow),
            ),
            Liveness::Up => ("up".to_string(), Style::default().fg(Color::Green)),
            Liveness::Stale(d) => (
                format!("stale {}s", d.as_secs()),
                Style::default().fg(Color::DarkGray),
            ),
        };
        Row::new([
            source.name().to_string(),
            state,
            format!("{:.1}", r.rate_hz),
            r.handled.to_string(),
            r.pid.to_string(),
            megabytes(r.process.rss_bytes),
            format!("{:.1}", s.cpu_percent),
            duration_text(r.uptime_s),
        ])
        .style(style)
    });
    Table::new(
        rows,
        [
            Constraint::Length(10),
            Constraint::Length(9),
            Constraint::Length(7),
            Constraint::Length(10),
            Constraint::Length(7),
            Constraint::Length(8),
            Constraint::Length(5),
            Constraint::Length(8),
        ],
    )
    .header(header)
    .block(section("services".into()))
}

fn health_lines(view: &InstanceView) -> Vec<Line<'static>> {
    let mut lines = Vec::new();
    if let Some(p) = view.service(StatsSource::Plant) {
        lines.push(plant_line(p));
    }
    if let Some(law) = view
        .service(StatsSource::Controller)
        .and_then(|c| c.latest.law.as_ref())
    {
        lines.push(Line::from(vec![
            Span::styled("law ", bold()),
            Span::styled(law.name.clone(), Style::default().fg(Color::Cyan)),
            Span::raw(format!(
                ", generation {}, swaps {}, faults {}",
                law.generation, law.swaps, law.faults
            )),
        ]));
    }
    if let Some(o) = view
        .service(StatsSource::Observer)
        .and_then(|o| o.latest.observer.as_ref())
    {
        let rejected = if o.rejected_channels.is_empty() {
            "none".to_string()
        } else {
            o.rejected_channels
                .iter()
                .map(u32::to_string)
                .collect::<Vec<_>>()
                .join(",")
        };
        lines.push(Line::from(vec![
            Span::styled("observer ", bold()),
            Span::raw(format!(
                "NIS {:.2} / {:.1} dof, resets {}, bad {}, rejected ch {rejected}",
                o.nis_mean, o.nis_dof_mean, o.covariance_resets, o.bad_measurements
            )),
        ]));
    }
    lines
}

fn plant_line(p: &ServiceView) -> Line<'static> {
    let r = &p.latest;
    let safe = if r.in_safe_state {
        Span::styled("IN SAFE STATE", bold().fg(Color::Red))
    } else {
        Span::raw("safe state no")
    };
    Line::from(vec![
        Span::styled("plant ", bold()),
        Span::raw(format!(
            "misses {} ({:.2} %, +{}), late {}, ",
            r.misses,
            p.miss_percent(),
            p.misses_since_last,
            r.late
        )),
        safe,
        Span::raw(format!(
            " (ticks {}, entries {})",
            r.safe_state_ticks, r.safe_state_entries
        )),
    ])
}

fn stages_table(view: &InstanceView, stages_of: StatsSource) -> Table<'static> {
    let shown = view
        .service(stages_of)
        .map(|s| (stages_of, &s.latest))
        .or_else(|| {
            StatsSource::ALL
                .iter()
                .find_map(|&src| view.service(src).map(|s| (src, &s.latest)))
        });
    let header = Row::new([
        "stage, µs",
        "1s p50",
        "1s p99",
        "1s max",
        "all p50",
        "all p99",
        "all max",
    ])
    .style(bold());
    let rows: Vec<Row> = match shown {
        Some((_, report)) => stage_rows(report),
        None => Vec::new(),
    };
    let title = match shown {
        Some((src, r)) => format!(
            "stages seen by the {} (last {:.0} s │ since start)",
            src.name(),
            r.window_s
        ),
        None => "stages".to_string(),
    };
    Table::new(
        rows,
        [
            Constraint::Length(23),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(7),
            Constraint::Length(7),
        ],
    )
    .header(header)
    .block(section(title))
}

fn stage_rows(report: &StatsReport) -> Vec<Row<'static>> {
    LatencyStage::ALL
        .iter()
        .filter_map(|&stage| {
            let s = report.stage(stage)?;
            let cells = |p: &PercentilesReport| -> [String; 3] {
                if p.count == 0 {
                    ["–".into(), "–".into(), "–".into()]
                } else {
                    [micros(p.p50_us), micros(p.p99_us), micros(p.max_us)]
                }
            };
            let [w50, w99, wmax] = cells(&s.window);
            let [t50, t99, tmax] = cells(&s.total);
            Some(Row::new([
                stage.name().to_string(),
                w50,
                w99,
                wmax,
                t50,
                t99,
                tmax,
            ]))
        })
        .collect()
}

fn sparkline(view: &InstanceView) -> Sparkline<'static> {
    let data: Vec<u64> = view
        .e2e_p99_us
        .iter()
        .map(|v| v.round().max(0.0) as u64)
        .collect();
    let title = match (view.e2e_p99_us.back(), data.iter().max()) {
        (Some(now), Some(peak)) => format!(
            "end-to-end p99, last {} s: now {} µs, peak {peak} µs",
            data.len(),
            micros(*now)
        ),
        _ => "end-to-end p99: no plant stats yet".to_string(),
    };
    Sparkline::default()
        .block(section(title))
        .data(data)
        .style(Style::default().fg(Color::Cyan))
}

/// µs with three significant digits at most below 100 (`3.21`, `45.6`, `612`).
pub fn micros(us: f64) -> String {
    if us < 10.0 {
        format!("{us:.2}")
    } else if us < 100.0 {
        format!("{us:.1}")
    } else {
        format!("{us:.0}")
    }
}

/// Bytes as `12.3 MB` (10⁶ bytes).
fn megabytes(bytes: u64) -> String {
    format!("{:.1} MB", bytes as f64 / 1e6)
}

/// Seconds as `42s`, `5m03s`, `2h07m`.
pub fn duration_text(seconds: f64) -> String {
    let s = seconds.max(0.0) as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, s / 60 % 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::report;
    use ratatui::backend::TestBackend;
    use ratatui::Terminal;

    fn screen(model: &Model, ui: &Ui, now: Instant, width: u16, height: u16) -> Vec<String> {
        let mut terminal = Terminal::new(TestBackend::new(width, height)).unwrap();
        terminal.draw(|f| draw(f, model, ui, now)).unwrap();
        let buffer = terminal.backend().buffer();
        (0..height)
            .map(|y| {
                (0..width)
                    .map(|x| buffer[(x, y)].symbol().to_string())
                    .collect::<String>()
            })
            .collect()
    }

    fn ui() -> Ui {
        Ui {
            selected: 0,
            stages_of: StatsSource::Plant,
            root: "/tmp/iceoryx2".into(),
            interval: Duration::from_millis(200),
        }
    }

    fn loop_model(t0: Instant) -> Model {
        let mut m = Model::new();
        for k in 0..3u64 {
            let at = t0 + Duration::from_secs(k);
            let mut plant = report("car1", StatsSource::Plant, 100, k, 600_000 + k * 10_000);
            plant.misses = 12;
            m.ingest(at, None, plant);
            let mut c = report("car1", StatsSource::Controller, 101, k, 0);
            c.law.as_mut().unwrap().name = "skyhook-nonlinear".into();
            c.law.as_mut().unwrap().generation = 1;
            m.ingest(at, None, c);
            m.ingest(at, None, report("car1", StatsSource::Observer, 102, k, 0));
        }
        m
    }

    #[test]
    fn an_instance_fits_80_by_24_with_its_services_law_stages_and_sparkline() {
        let t0 = Instant::now();
        let m = loop_model(t0);
        let lines = screen(&m, &ui(), t0 + Duration::from_secs(2), 80, 24);
        let all = lines.join("\n");
        assert!(
            lines[0].starts_with("skyloop top  instance car1 (this host)  [1/1]"),
            "{all}"
        );
        let row = |name: &str| {
            lines
                .iter()
                .find(|l| l.starts_with(name))
                .unwrap_or_else(|| panic!("no `{name}` row in\n{all}"))
                .clone()
        };
        // service, state, rate, handled (3 reports: 3000), pid.
        let plant: Vec<String> = row("plant ").split_whitespace().map(String::from).collect();
        assert_eq!(
            &plant[..5],
            ["plant", "up", "1000.0", "3000", "100"],
            "{all}"
        );
        assert!(row("observer ").contains("102"), "{all}");
        assert!(row("controller ").contains(" up "), "{all}");
        assert!(
            all.contains("plant misses 12 (0.40 %, +0), late 0, safe state no"),
            "{all}"
        );
        assert!(
            all.contains("law skyhook-nonlinear, generation 1, swaps 0, faults 0"),
            "{all}"
        );
        assert!(all.contains("observer NIS 0.00 / 0.0 dof"), "{all}");
        // The plant's end-to-end stage: window p50/p99/max of the last report, µs.
        let e2e: Vec<String> = row("end_to_end")
            .split_whitespace()
            .map(String::from)
            .collect();
        assert_eq!(&e2e[..4], ["end_to_end", "310", "620", "1240"], "{all}");
        assert!(all.contains("release_lateness"), "{all}");
        assert!(
            all.contains("end-to-end p99, last 3 s: now 620 µs, peak 620 µs"),
            "{all}"
        );
        // The sparkline: bars under its title, the latest (largest) the tallest.
        let spark = lines
            .iter()
            .position(|l| l.contains("end-to-end p99, last"))
            .unwrap();
        assert!(spark < 23, "{all}");
        assert!(
            lines[spark + 1..23].iter().any(|l| l.starts_with("███")),
            "{all}"
        );
        assert!(lines[23].starts_with("q quit"), "{all}");
    }

    #[test]
    fn a_silent_service_is_shown_stale_and_an_empty_model_says_nothing_runs() {
        let t0 = Instant::now();
        let m = loop_model(t0);
        let lines = screen(&m, &ui(), t0 + Duration::from_secs(8), 80, 24);
        let plant = lines.iter().find(|l| l.starts_with("plant ")).unwrap();
        assert!(plant.contains("stale 6s"), "{}", lines.join("\n"));

        let lines = screen(&Model::new(), &ui(), t0, 80, 24);
        assert_eq!(
            lines[1].trim_end(),
            "no skyloop instance is running under /tmp/iceoryx2"
        );
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(micros(3.214), "3.21");
        assert_eq!(micros(45.66), "45.7");
        assert_eq!(micros(612.4), "612");
        assert_eq!(duration_text(42.9), "42s");
        assert_eq!(duration_text(303.0), "5m03s");
        assert_eq!(duration_text(7620.0), "2h07m");
        assert_eq!(megabytes(12_345_678), "12.3 MB");
    }
}
