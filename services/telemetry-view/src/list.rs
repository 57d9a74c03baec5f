//! `skyloop list`: the loops running on this machine, for an operator's first look — each
//! instance under the IPC root with a held claim, its processes (role, pid, since when,
//! from the claims' lock files) and, when their stats arrive within [`STATS_WAIT`], the
//! rate and iterations of each service and the plant's misses. Nothing running is not an
//! error: it says so and exits 0.

use crate::source::LocalSource;
use crate::{write_out, TelemetryError};
use serde::Serialize;
use skyloop_runtime::guard::claim::{utc_text, RunningInstance};
use skyloop_runtime::guard::reach::reach;
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::StatsReport;
use std::io::Write;
use std::time::Duration;

/// `schema` of `skyloop list --json`.
pub const LIST_SCHEMA: &str = "skyloop.list.v1";
/// How long `list` waits for the services' stats (the first comes within a second).
pub const STATS_WAIT: Duration = Duration::from_millis(1500);

/// What `list` prints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ListOptions {
    /// A `skyloop.list.v1` JSON document instead of the table.
    pub json: bool,
}

/// `skyloop list`: the table or the document on `out`, why an instance's stats cannot
/// be read on `diagnostics`.
pub fn list(
    options: ListOptions,
    out: &mut dyn Write,
    diagnostics: &mut dyn Write,
) -> Result<(), TelemetryError> {
    let reached = reach(None, diagnostics)?;
    let running = reached.running()?;
    let mut source = LocalSource::new(reached.root.clone(), None);
    if !running.is_empty() {
        source.rescan()?;
        source.gather(STATS_WAIT, Duration::from_millis(50))?;
        source.say_problems(diagnostics);
    }
    let stats = |instance: &str, role: &str| {
        StatsSource::from_name(role).and_then(|s| source.latest(instance, s))
    };
    if options.json {
        let doc = ListDocument {
            schema: LIST_SCHEMA,
            ipc_root: reached.root.display().to_string(),
            instances: running.iter().map(|r| listed(r, &stats)).collect(),
        };
        let text = serde_json::to_string_pretty(&doc).map_err(|source| TelemetryError::Format {
            what: "list",
            source,
        })?;
        return write_out(out, format_args!("{text}\n"));
    }
    if running.is_empty() {
        return write_out(out, format_args!("{}\n", reached.nothing_runs(None)));
    }
    for r in &running {
        write_out(
            out,
            format_args!("{} (under {})\n", r.instance, reached.root.display()),
        )?;
        for (role, holder) in &r.roles {
            write_out(
                out,
                format_args!(
                    "  {role:<10}  pid {:<7}  since {}",
                    holder.pid,
                    utc_text(holder.since_unix_s)
                ),
            )?;
            match stats(&r.instance, role) {
                Some(s) => write_out(out, format_args!("  {}\n", stats_text(&s)))?,
                None if role == "run" => write_out(out, format_args!("\n"))?,
                None => write_out(
                    out,
                    format_args!("  (no stats within {:.1} s)\n", STATS_WAIT.as_secs_f64()),
                )?,
            }
        }
    }
    Ok(())
}

/// `1000.0 Hz, 52981 ticks, misses 12 (0.02 %)`.
fn stats_text(s: &StatsReport) -> String {
    let what = match s.service.as_str() {
        "plant" => "ticks",
        "observer" => "estimates",
        _ => "commands",
    };
    let mut text = format!("{:.1} Hz, {} {what}", s.rate_hz, s.handled);
    if s.service == "plant" {
        text.push_str(&format!(
            ", misses {} ({:.2} %)",
            s.misses,
            100.0 * s.misses as f64 / s.handled.max(1) as f64
        ));
    }
    if let Some(law) = &s.law {
        text.push_str(&format!(", law {}", law.name));
    }
    text
}

/// The `list --json` document.
#[derive(Debug, Serialize)]
struct ListDocument {
    schema: &'static str,
    ipc_root: String,
    instances: Vec<ListedInstance>,
}

#[derive(Debug, Serialize)]
struct ListedInstance {
    instance: String,
    services: Vec<ListedService>,
}

/// One held claim, with its stats when they came.
#[derive(Debug, Serialize)]
struct ListedService {
    role: String,
    pid: u32,
    since_unix_s: u64,
    since: String,
    command: String,
    rate_hz: Option<f64>,
    handled: Option<u64>,
    misses: Option<u64>,
}

fn listed(
    r: &RunningInstance,
    stats: &dyn Fn(&str, &str) -> Option<StatsReport>,
) -> ListedInstance {
    let services = r
        .roles
        .iter()
        .map(|(role, holder)| {
            let s = stats(&r.instance, role);
            ListedService {
                role: role.clone(),
                pid: holder.pid,
                since_unix_s: holder.since_unix_s,
                since: utc_text(holder.since_unix_s),
                command: holder.command.clone(),
                rate_hz: s.as_ref().map(|s| s.rate_hz),
                handled: s.as_ref().map(|s| s.handled),
                misses: s
                    .as_ref()
                    .filter(|s| s.service == "plant")
                    .map(|s| s.misses),
            }
        })
        .collect();
    ListedInstance {
        instance: r.instance.clone(),
        services,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::report;
    use skyloop_runtime::guard::claim::Holder;

    #[test]
    fn the_plant_s_line_has_its_misses_and_the_others_their_own_iterations() {
        // Sequence 4: 5000 handled, 8 misses.
        let plant = report("a", StatsSource::Plant, 7, 4, 500_000);
        let text = stats_text(&plant);
        assert!(
            text.ends_with(" Hz, 5000 ticks, misses 8 (0.16 %)"),
            "{text}"
        );
        let observer = stats_text(&report("a", StatsSource::Observer, 8, 4, 0));
        assert!(observer.ends_with(" Hz, 5000 estimates"), "{observer}");
        let controller = stats_text(&report("a", StatsSource::Controller, 9, 4, 0));
        assert!(controller.contains(" Hz, 5000 commands"), "{controller}");
    }

    #[test]
    fn a_listed_service_carries_its_stats_and_only_the_plant_its_misses() {
        let holder = |pid| Holder {
            pid,
            since_unix_s: 0,
            command: "skyloop run".into(),
        };
        let running = RunningInstance {
            instance: "a".into(),
            roles: vec![("plant".into(), holder(7)), ("run".into(), holder(6))],
        };
        let stats = |instance: &str, role: &str| {
            (role == "plant").then(|| report(instance, StatsSource::Plant, 7, 4, 0))
        };
        let listed = listed(&running, &stats);
        let json = serde_json::to_value(&listed).unwrap();
        assert_eq!(json["instance"], "a");
        assert_eq!(json["services"][0]["handled"], 5000);
        assert_eq!(json["services"][0]["misses"], 8);
        assert_eq!(json["services"][0]["since"], utc_text(0));
        assert_eq!(json["services"][1]["role"], "run");
        assert!(json["services"][1]["handled"].is_null());
    }
}
