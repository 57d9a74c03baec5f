//! `skyloop list`: the loops running on this machine, for an operator's first look — each
//! instance under the IPC root with a held claim, its processes (role, pid, since when,
//! from the claims' lock files) and, when their stats arrive within [`STATS_WAIT`], the
//! rate and iterations of each service and the plant's misses. Nothing running is not an
//! error: it says so and exits 0.

use super::top::source::LocalSource;
use crate::output::{say, say_raw};
use crate::reach::reach;
use crate::telemetry_args::ListArgs;
use anyhow::{Context, Result};
use serde::Serialize;
use skyloop_latency::console::stdout_fmt;
use skyloop_runtime::guard::claim::{utc_text, RunningInstance};
use skyloop_shared_types::messages::StatsSource;
use skyloop_shared_types::telemetry::StatsReport;
use std::time::Duration;

/// `schema` of `skyloop list --json`.
pub const LIST_SCHEMA: &str = "skyloop.list.v1";
/// How long `list` waits for the services' stats (the first comes within a second).
pub const STATS_WAIT: Duration = Duration::from_millis(1500);

/// `skyloop list`.
pub fn run(args: &ListArgs) -> Result<()> {
    let reached = reach(None)?;
    let running = reached.running()?;
    let mut source = LocalSource::new(reached.root.clone(), None);
    if !running.is_empty() {
        source.rescan()?;
        source.gather(STATS_WAIT, Duration::from_millis(50))?;
        super::top::report_problems(&source);
    }
    let stats = |instance: &str, role: &str| {
        StatsSource::from_name(role).and_then(|s| source.latest(instance, s))
    };
    if args.json {
        let doc = ListDocument {
            schema: LIST_SCHEMA,
            ipc_root: reached.root.display().to_string(),
            instances: running.iter().map(|r| listed(r, &stats)).collect(),
        };
        let text = serde_json::to_string_pretty(&doc).context("cannot format the list")?;
        stdout_fmt(format_args!("{text}\n"))?;
        return Ok(());
    }
    if running.is_empty() {
        say!("{}", reached.nothing_runs(None))?;
        return Ok(());
    }
    for r in &running {
        say!("{} (under {})", r.instance, reached.root.display())?;
        for (role, holder) in &r.roles {
            say_raw!(
                "  {role:<10}  pid {:<7}  since {}",
                holder.pid,
                utc_text(holder.since_unix_s)
            )?;
            match stats(&r.instance, role) {
                Some(s) => say!("  {}", stats_text(&s))?,
                None if role == "run" => say!("")?,
                None => say!("  (no stats within {:.1} s)", STATS_WAIT.as_secs_f64())?,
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
