//! `skyloop demo`'s plan and comparison: two drives, each with `passive` and then
//! `skyhook-nonlinear`, each run for real in the three-process loop at 1 kHz — the
//! paper's bump (12 m/s by default, where the nonlinear law gains about 1 % in heave RMS),
//! then a short ISO 8608 drive (class C at 12 m/s, 10 s), where a law pays tens of
//! percent. Here: which drives, which laws, the options of each loop run, the check that
//! an in-process replay reproduces a loop run's digest, and the report's Markdown
//! (comfort beside road holding, the loop's latency). The caller runs the loop
//! ([`crate::run`]), replays it in process and draws the figures.

use crate::options::RunOptions;
use serde_json::Value;
use skyloop_controller::law_spec::LawSpec;
use skyloop_model::{LawKind, RunOutput};
use skyloop_shared_types::config::{embedded, ConfigError, ScenarioConfig};
use std::fmt::Write as _;
use std::path::PathBuf;

/// The laws every drive runs, in this order (the comparison is the second against the
/// first).
pub const LAWS: [LawKind; 2] = [LawKind::Passive, LawKind::SkyhookNonlinear];

/// The ISO 8608 drive's speed, m/s (class C: the embedded scenario's).
pub const ISO_SPEED_M_S: f64 = 12.0;
/// The ISO 8608 drive's length, s.
pub const ISO_DURATION_S: f64 = 10.0;

/// Why the demo cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum DemoError {
    /// A drive's scenario cannot be loaded.
    #[error(transparent)]
    Scenario(#[from] ConfigError),
    /// A drive's speed is refused by its scenario.
    #[error("{0}")]
    Speed(String),
    /// The replay is not the loop's trajectory.
    #[error("the in-process replay of the {law} run on the {title} does not reproduce its digest")]
    DigestMismatch {
        /// The law of the run.
        law: LawKind,
        /// The drive's title.
        title: String,
    },
}

/// What every loop run of the demo shares.
#[derive(Debug, Clone, Default)]
pub struct DemoOptions {
    /// Vehicle configuration (RON); `None`: the embedded one.
    pub vehicle_config: Option<PathBuf>,
    /// The report's directory; each run goes under `out/STEM/LAW`.
    pub out: PathBuf,
    /// Loop configuration (RON); `None`: the embedded one.
    pub loop_config: Option<PathBuf>,
    /// Instance name; `None`: the loop configuration's.
    pub instance: Option<String>,
    /// Largest share of ticks each run may miss; `None`: the loop configuration's.
    pub max_miss_ratio: Option<f64>,
}

/// One drive of the demo.
#[derive(Debug, Clone, PartialEq)]
pub struct Drive {
    /// The built-in scenario.
    pub scenario: &'static str,
    /// Speed, m/s.
    pub speed_m_s: f64,
    /// Length, s (`None`: the scenario's).
    pub duration_s: Option<f64>,
    /// Directory of its runs under the report's directory.
    pub stem: &'static str,
    /// What the report calls it.
    pub title: String,
}

/// The demo's drives: the bump at `bump_speed_m_s`, then the ISO 8608 road.
pub fn drives(bump_speed_m_s: f64) -> [Drive; 2] {
    [
        Drive {
            scenario: "bump",
            speed_m_s: bump_speed_m_s,
            duration_s: None,
            stem: "demo",
            title: format!("bump at {bump_speed_m_s} m/s"),
        },
        Drive {
            scenario: "iso8608",
            speed_m_s: ISO_SPEED_M_S,
            duration_s: Some(ISO_DURATION_S),
            stem: "demo-iso8608",
            title: format!("ISO 8608 class C road at {ISO_SPEED_M_S} m/s, {ISO_DURATION_S} s"),
        },
    ]
}

impl Drive {
    /// The scenario as the loop runs it (speed and length applied): what the replay runs.
    pub fn scenario_config(&self) -> Result<ScenarioConfig, DemoError> {
        let mut scenario = embedded::scenario(self.scenario)?;
        scenario
            .set_speed_m_s(self.speed_m_s)
            .map_err(DemoError::Speed)?;
        if let Some(d) = self.duration_s {
            scenario.duration_s = d;
        }
        Ok(scenario)
    }

    /// The loop run of `law` on this drive, into `out/STEM/LAW`.
    pub fn run_options(&self, law: LawKind, demo: &DemoOptions) -> RunOptions {
        RunOptions {
            vehicle_config: demo.vehicle_config.clone(),
            law: Some(LawSpec::Builtin(law)),
            speed_m_s: Some(self.speed_m_s),
            duration_s: self.duration_s,
            loop_config: demo.loop_config.clone(),
            instance: demo.instance.clone(),
            max_miss_ratio: demo.max_miss_ratio,
            ..RunOptions::new(self.scenario, demo.out.join(self.stem).join(law.name()))
        }
    }

    /// The file name of its figure.
    pub fn figure_name(&self) -> String {
        format!("demo-{}.svg", self.scenario)
    }

    /// The name of the run of `law` in the report's timing table.
    pub fn run_name(&self, law: LawKind) -> String {
        format!("{}, {law}", self.scenario)
    }

    /// Ok when `replay` (in process, with the loop run's missed ticks) reproduces the loop
    /// run's `trajectory_digest`: the plotted trajectory is then the loop's, bit for bit.
    pub fn check_replay(
        &self,
        law: LawKind,
        run: &Value,
        replay: &RunOutput,
    ) -> Result<(), DemoError> {
        if run["trajectory_digest"].as_str() == Some(replay.digest_hex.as_str()) {
            Ok(())
        } else {
            Err(DemoError::DigestMismatch {
                law,
                title: self.title.clone(),
            })
        }
    }
}

/// One law's run on a drive: its run.json and its in-process replay.
#[derive(Debug, Clone)]
pub struct DemoRun {
    /// The law.
    pub law: LawKind,
    /// The loop run's run.json.
    pub run: Value,
    /// Its replay in process (the digest checked).
    pub replay: RunOutput,
}

/// One drive's section: comfort beside road holding for each law, and the nonlinear
/// law's change against passive.
pub fn drive_markdown(title: &str, svg: &str, runs: &[DemoRun]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## {title}\n");
    let _ = writeln!(md, "| law | heave RMS [m/s²] | heave Wk RMS [m/s²] | pitch RMS [rad/s²] | roll RMS [rad/s²] | largest DLC | most time off ground [%] | lift-offs | smallest ground force [kN] |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for DemoRun { law, replay, .. } in runs {
        let m = &replay.metrics;
        let _ = writeln!(
            md,
            "| {law} | {:.4} | {:.4} | {:.4} | {:.4} | {:.3} | {:.1} | {} | {:.1} |",
            m.heave_acc_rms,
            m.heave_acc_wk_rms_m_s2,
            m.pitch_acc_rms,
            m.roll_acc_rms,
            m.dynamic_load_coefficient_max,
            100.0 * m.fraction_off_ground_max,
            m.lift_off_events_total,
            m.ground_force_min_n / 1000.0
        );
    }
    if let [p, n] = runs {
        let change = |a: f64, b: f64| 100.0 * (a / b - 1.0);
        let (p, n) = (&p.replay.metrics, &n.replay.metrics);
        let _ = writeln!(
            md,
            "\nskyhook-nonlinear vs passive: heave RMS {:+.1} %, Wk RMS {:+.1} %, largest DLC {:+.1} %",
            change(n.heave_acc_rms, p.heave_acc_rms),
            change(n.heave_acc_wk_rms_m_s2, p.heave_acc_wk_rms_m_s2),
            change(n.dynamic_load_coefficient_max, p.dynamic_load_coefficient_max)
        );
    }
    let _ = writeln!(md, "\n![{title}]({svg})\n");
    md
}

/// The whole report: its introduction, the drives' sections (`drives`, from
/// [`drive_markdown`]) and the loop's timing of every run (`runs`: name and run.json).
pub fn report_markdown(drives: &str, runs: &[(String, Value)]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# skyloop demo: the three-process loop on two roads\n");
    let observer = runs
        .first()
        .and_then(|(_, r)| r["observer"].as_str())
        .unwrap_or("?");
    let _ = writeln!(md, "Each law ran for real: plant, observer and controller as separate processes over iceoryx2 at 1 kHz (real time on CLOCK_MONOTONIC). The law reads the `{observer}` observer's estimate built from the plant's sensors (configs/sensors.ron, configs/observer.ron). Comfort: RMS of the body's accelerations and the ISO 2631 Wk-weighted heave RMS; road holding: the largest dynamic load coefficient of a wheel (σ of its ground force ÷ static load), its time off the ground (ground force ≤ 0; the paper's bilateral tyre then pulls) and the smallest ground force.\n");
    md.push_str(drives);
    let _ = writeln!(md, "## Loop timing\n");
    let _ = writeln!(md, "| run | ticks | misses | late | safe-state ticks | release lateness p50 / p99 / max [µs] | tick release → command p50 / p99 / max [µs] |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (name, run) in runs {
        let p = |k: &str, q: &str| run[k][q].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.0} / {:.0} / {:.0} |",
            run["ticks"],
            run["misses"],
            run["late"],
            run["safe_state_ticks"],
            p("release_lateness_us", "p50_us"),
            p("release_lateness_us", "p99_us"),
            p("release_lateness_us", "max_us"),
            p("end_to_end_us", "p50_us"),
            p("end_to_end_us", "p99_us"),
            p("end_to_end_us", "max_us"),
        );
    }
    let _ = writeln!(
        md,
        "\nA missed command is held (docs/design.md §2); the trajectories in the figures are the loop runs themselves, reproduced in process with their missed ticks (digests checked)."
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_bump_then_the_iso_road_each_run_into_its_own_directory() {
        let [bump, iso] = drives(8.0);
        assert_eq!(bump.title, "bump at 8 m/s");
        assert_eq!(iso.title, "ISO 8608 class C road at 12 m/s, 10 s");
        let demo = DemoOptions {
            out: PathBuf::from("o"),
            instance: Some("x".into()),
            ..DemoOptions::default()
        };
        let run = iso.run_options(LawKind::Passive, &demo);
        assert_eq!(run.out, PathBuf::from("o/demo-iso8608/passive"));
        assert_eq!(run.scenario, "iso8608");
        assert_eq!((run.speed_m_s, run.duration_s), (Some(12.0), Some(10.0)));
        assert_eq!(run.instance.as_deref(), Some("x"));
        assert!(run.record.is_none() && !run.timing && !run.lockstep);
        assert_eq!(bump.figure_name(), "demo-bump.svg");
        assert_eq!(iso.run_name(LawKind::Passive), "iso8608, passive");
    }

    #[test]
    fn the_drives_scenarios_take_their_speed_and_length() {
        let [bump, iso] = drives(8.0);
        assert!(bump.scenario_config().is_ok());
        let iso = iso.scenario_config().unwrap();
        assert_eq!(iso.duration_s, ISO_DURATION_S);
        assert_eq!(iso.speed_m_s(), Some(ISO_SPEED_M_S));
        assert!(matches!(
            drives(-1.0)[0].scenario_config(),
            Err(DemoError::Speed(_))
        ));
    }

    #[test]
    fn the_timing_table_has_a_row_per_run_and_names_the_observer() {
        let run = json!({"observer": "ekf", "ticks": 5, "misses": 0, "late": 1, "safe_state_ticks": 0,
                         "release_lateness_us": {"p50_us": 3.2, "p99_us": 9.0, "max_us": 20.0},
                         "end_to_end_us": {"p50_us": 40.0, "p99_us": 80.0, "max_us": 100.0}});
        let md = report_markdown("## drive\n", &[("bump, passive".into(), run)]);
        assert!(md.contains("the `ekf` observer's estimate"), "{md}");
        assert!(md.contains("## drive\n## Loop timing"), "{md}");
        assert!(
            md.contains("| bump, passive | 5 | 0 | 1 | 0 | 3 / 9 / 20 | 40 / 80 / 100 |"),
            "{md}"
        );
    }
}
