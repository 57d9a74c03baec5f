//! `skyloop run`: starts the three services as child processes, supervises them and
//! writes `run.json`. The observer and the controller start first; the plant waits for
//! them, runs the scenario and exits; then the others are stopped with SIGTERM. A child
//! that dies early is reported and the rest are stopped; Ctrl-C stops all of them. At the
//! end, resources of any process that died are reclaimed, so no stale shared memory of the
//! instance is left behind.

use crate::args::RunArgs;
use crate::output::{ensure_dir, write_json};
use anyhow::{bail, Context, Result};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use serde_json::Value;
use skyloop_runtime::ports::remove_instance_leftovers;
use skyloop_runtime::service::SUPERVISED_ENV;
use skyloop_runtime::shutdown::Shutdown;
use skyloop_shared_types::config::embedded;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long a service gets to stop after SIGTERM before SIGKILL.
const STOP_GRACE: Duration = Duration::from_secs(3);

/// Where the service binaries are: `SKYLOOP_BIN_DIR`, else beside this executable.
pub fn service_binary(name: &str) -> Result<PathBuf> {
    let dir = match std::env::var_os("SKYLOOP_BIN_DIR") {
        Some(d) => PathBuf::from(d),
        None => std::env::current_exe()
            .context("cannot locate the skyloop executable")?
            .parent()
            .map(Path::to_path_buf)
            .context("the skyloop executable has no directory")?,
    };
    let path = dir.join(name);
    if !path.is_file() {
        bail!(
            "service binary {} not found (build the workspace: cargo build --release; or set SKYLOOP_BIN_DIR)",
            path.display()
        );
    }
    Ok(path)
}

struct Service {
    name: &'static str,
    child: Child,
    status: Option<ExitStatus>,
}

impl Service {
    fn spawn(name: &'static str, args: &[String]) -> Result<Self> {
        let child = Command::new(service_binary(name)?)
            .args(args)
            .env(SUPERVISED_ENV, std::process::id().to_string())
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("cannot start {name}"))?;
        Ok(Self {
            name,
            child,
            status: None,
        })
    }

    fn poll(&mut self) -> Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait()?;
        }
        Ok(self.status)
    }

    fn stop(&mut self) {
        if self.poll().ok().flatten().is_some() {
            return;
        }
        let _ = kill(Pid::from_raw(self.child.id() as i32), Signal::SIGTERM);
        let start = Instant::now();
        while start.elapsed() < STOP_GRACE {
            if self.poll().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        self.status = self.child.wait().ok();
    }
}

/// Runs `skyloop run`; returns the content of the run.json it wrote.
pub fn run(vehicle_config: Option<&Path>, args: &RunArgs) -> Result<Value> {
    // Validate everything before a process is started.
    embedded::vehicle_or_file(vehicle_config)?;
    let loop_config = embedded::loop_or_file(args.loop_config.as_deref())?;
    embedded::scenario(&args.run.scenario)?;
    embedded::controller_or_file(args.controller_config.as_deref())?;
    let observing = crate::observing::ObserverSetup::from_args(&args.run.observer)?;
    let instance = args
        .instance
        .clone()
        .unwrap_or(loop_config.instance.clone());
    ensure_dir(&args.out)?;
    let plant_summary = args.out.join("plant.json");
    let _ = std::fs::remove_file(&plant_summary);

    let mut common = vec!["--instance".to_string(), instance.clone()];
    if let Some(c) = vehicle_config {
        common.extend(["--config".to_string(), c.display().to_string()]);
    }
    if let Some(c) = &args.loop_config {
        common.extend(["--loop-config".to_string(), c.display().to_string()]);
    }
    let o = &args.run.observer;
    for (flag, value) in [
        (
            "--sensors",
            o.sensors.as_ref().map(|p| p.display().to_string()),
        ),
        (
            "--observer-config",
            o.observer_config.as_ref().map(|p| p.display().to_string()),
        ),
        ("--observer", o.observer.map(|k| k.name().to_string())),
    ] {
        if let Some(v) = value {
            common.extend([flag.to_string(), v]);
        }
    }
    let mut plant_args = common.clone();
    plant_args.extend([
        "--scenario".into(),
        args.run.scenario.clone(),
        "--summary".into(),
        plant_summary.display().to_string(),
    ]);
    if let Some(v) = args.run.speed {
        plant_args.extend(["--speed".into(), v.to_string()]);
    }
    if let Some(d) = args.run.duration {
        plant_args.extend(["--duration".into(), d.to_string()]);
    }
    if args.lockstep {
        plant_args.push("--lockstep".into());
    }
    if args.timing {
        plant_args.extend([
            "--timing".into(),
            args.out.join("timing.csv").display().to_string(),
        ]);
    }
    let mut controller_args = common.clone();
    controller_args.extend(["--law".into(), args.run.law_or_default().name().to_string()]);
    if let Some(c) = &args.controller_config {
        controller_args.extend(["--controller-config".into(), c.display().to_string()]);
    }
    if let Some(d) = args.inject_delay_us {
        controller_args.extend([
            "--inject-delay-us".into(),
            d.to_string(),
            "--inject-every".into(),
            args.inject_every.to_string(),
        ]);
    }

    let shutdown = Shutdown::install().context("cannot install signal handlers")?;
    let mut observer = Service::spawn("skyloop-observer", &common)?;
    let mut controller = Service::spawn("skyloop-controller", &controller_args)?;
    let mut plant = Service::spawn("skyloop-plant", &plant_args)?;

    let mut rss = RssSamples::default();
    let outcome = supervise(
        &mut plant,
        &mut [&mut observer, &mut controller],
        &shutdown,
        &mut rss,
    );
    for s in [&mut plant, &mut observer, &mut controller] {
        s.stop();
    }
    reclaim_dead_nodes(&instance);
    let plant_status = outcome?;
    if shutdown.requested() {
        bail!("interrupted; all services stopped");
    }
    if !plant_status.success() {
        bail!("skyloop-plant failed ({plant_status}); see its log above");
    }
    let text = std::fs::read_to_string(&plant_summary)
        .with_context(|| format!("cannot read {}", plant_summary.display()))?;
    let mut run: Value =
        serde_json::from_str(&text).context("the plant's summary is not valid JSON")?;
    run["law"] = Value::from(args.run.law_or_default().name());
    run["observer"] = Value::from(observing.observer.kind.name());
    let mut rss_json = serde_json::Map::new();
    for (i, name) in ["skyloop-plant", "skyloop-observer", "skyloop-controller"]
        .iter()
        .enumerate()
    {
        rss_json.insert(
            name.to_string(),
            serde_json::json!({
                "after_2_s_kb": rss.early.get(i).copied().flatten(),
                "last_kb": rss.last.get(i).copied().flatten(),
            }),
        );
    }
    run["rss"] = Value::Object(rss_json);
    run["instance"] = Value::from(instance);
    write_json(&args.out.join("run.json"), &run)?;
    println!(
        "run: {} ticks ({}), misses {}, late {}, safe-state ticks {}, digest {}",
        run["ticks"],
        run["clock"].as_str().unwrap_or("?"),
        run["misses"],
        run["late"],
        run["safe_state_ticks"],
        run["trajectory_digest"].as_str().unwrap_or("?")
    );
    println!("wrote {}", args.out.join("run.json").display());
    Ok(run)
}

/// The observer a run.json records (runs before the observer existed: none).
pub fn observer_of(run: &Value) -> Result<Option<skyloop_shared_types::config::ObserverKind>> {
    match run.get("observer").and_then(Value::as_str) {
        None => Ok(None),
        Some(name) => name.parse().map(Some).map_err(anyhow::Error::msg),
    }
}

/// The missed ticks, miss limit and safe current recorded in a run.json.
pub fn misses_of(run: &Value, source: &Path) -> Result<(Vec<u64>, u32, f64)> {
    let field = |name: &str| {
        run.get(name)
            .with_context(|| format!("{}: no field `{name}`", source.display()))
    };
    let mut ticks: Vec<u64> = field("missed_ticks")?
        .as_array()
        .with_context(|| format!("{}: `missed_ticks` is not an array", source.display()))?
        .iter()
        .map(|v| {
            v.as_u64().with_context(|| {
                format!("{}: `missed_ticks` holds a non-integer", source.display())
            })
        })
        .collect::<Result<_>>()?;
    ticks.sort_unstable();
    let limit = field("miss_limit_ticks")?
        .as_u64()
        .with_context(|| format!("{}: bad `miss_limit_ticks`", source.display()))?;
    let safe = field("safe_current_a")?
        .as_f64()
        .with_context(|| format!("{}: bad `safe_current_a`", source.display()))?;
    Ok((ticks, limit.min(u64::from(u32::MAX)) as u32, safe))
}

/// Waits for the plant to finish; fails if another service dies first.
/// Resident set size of a process, kB (`VmRSS` in /proc/PID/status).
fn rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .trim()
        .trim_end_matches("kB")
        .trim()
        .parse()
        .ok()
}

/// RSS of each service: once start-up is over (2 s in) and the last sample before the
/// plant finished (sampled every second), kB.
#[derive(Debug, Default)]
struct RssSamples {
    early: Vec<Option<u64>>,
    last: Vec<Option<u64>>,
}

fn supervise(
    plant: &mut Service,
    others: &mut [&mut Service],
    shutdown: &Shutdown,
    rss: &mut RssSamples,
) -> Result<ExitStatus> {
    let started = Instant::now();
    let mut next_sample = Duration::from_secs(2);
    loop {
        if started.elapsed() >= next_sample {
            let sample: Vec<Option<u64>> = std::iter::once(&*plant)
                .chain(others.iter().map(|s| &**s))
                .map(|s| rss_kb(s.child.id()))
                .collect();
            if rss.early.is_empty() {
                rss.early = sample.clone();
            }
            rss.last = sample;
            next_sample += Duration::from_secs(1);
        }
        if let Some(status) = plant.poll()? {
            return Ok(status);
        }
        for s in others.iter_mut() {
            if let Some(status) = s.poll()? {
                bail!("{} exited before the run ended ({status})", s.name);
            }
        }
        if shutdown.requested() {
            bail!("interrupted");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Reclaims what dead processes of the instance left and, once none is alive, the
/// instance's last shared-memory file.
fn reclaim_dead_nodes(instance: &str) {
    if let Err(e) = remove_instance_leftovers(instance) {
        eprintln!("skyloop: warning: cannot clean up instance `{instance}`: {e}");
    }
}
