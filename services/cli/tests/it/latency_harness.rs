//! The latency harness as a user runs it (`skyloop bench latency`, short runs): its outputs,
//! its exit status, and an injected controller delay detected as misses that fail the
//! miss-ratio budget. Never a wall-clock bound: the numbers themselves are the machine's.

use std::path::PathBuf;
use std::process::Command;

/// The percentiles of a stage in latency.json, ascending, the maximum last.
const PERCENTILES: [&str; 5] = ["p50_us", "p99_us", "p999_us", "p9999_us", "max_us"];

/// `value[key]` as a number; a missing or non-numeric value fails the test, naming it.
fn number(value: &serde_json::Value, what: &str, key: &str) -> f64 {
    value[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: `{key}` missing or not a number: {value}"))
}

/// The number after `name =` in an .hgrm file's `#[…]` footer.
fn hgrm_footer(hgrm: &str, name: &str) -> f64 {
    let at = hgrm
        .find(&format!("{name} "))
        .unwrap_or_else(|| panic!("no `{name}` in the .hgrm footer:\n{hgrm}"));
    let rest = hgrm[at..].split_once('=').unwrap().1;
    let value = rest.trim_start().split([',', ']']).next().unwrap().trim();
    value
        .parse()
        .unwrap_or_else(|e| panic!("`{name}` = `{value}` in the .hgrm footer: {e}"))
}

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyloop-latency-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn an_injected_delay_is_counted_as_misses_and_fails_the_miss_budget() {
    let dir = out_dir("inject");
    let instance = format!("lat{}", std::process::id());
    let o = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args([
            "bench",
            "latency",
            "--duration",
            "2",
            "--floor-samples",
            "300",
            "--instance",
            &instance,
            "--inject-delay-us",
            "2500",
            "--inject-every",
            "5",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a budget failed: {stdout}\n{stderr}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("latency.json")).unwrap()).unwrap();
    // Every 5th command 2.5 ms late: ≥ 300 of 2000 ticks missed.
    assert!(number(&report, "report", "misses") >= 300.0, "{report}");
    let budgets = report["budgets"].as_array().unwrap();
    let miss = budgets.iter().find(|b| b["name"] == "miss_ratio").unwrap();
    assert_eq!(miss["pass"], false);
    assert!(number(miss, "miss_ratio budget", "measured_ratio") >= 0.15);
    assert_eq!(report["pass"], false);
    // Every stage has its percentiles, in order, from the steps the plant recorded, and
    // its .hgrm file holds the same histogram.
    let recorded = number(&report, "report", "steps_recorded") as u64;
    let incomplete = number(&report, "report", "steps_incomplete") as u64;
    // Every applied command's step is recorded: all ticks but tick 0 (no command due yet)
    // and the missed ones. How many are missed depends on the machine (a VM with a
    // quarter of its time stolen misses most of them), so the counts are checked against
    // each other, never against a fixed number.
    let ticks = number(&report, "report", "ticks") as u64;
    let misses = number(&report, "report", "misses") as u64;
    assert_eq!(recorded, ticks - 1 - misses, "{report}");
    let e2e = &report["stages"]["end_to_end"];
    for stage in [
        "release_lateness",
        "plant_compute",
        "measurement_to_observer",
        "observer_compute",
        "estimate_to_controller",
        "controller_compute",
        "command_to_plant",
        "end_to_end",
    ] {
        let s = &report["stages"][stage];
        let count = number(s, stage, "count") as u64;
        assert!(count > 0, "{stage}: {s}");
        // A stage is recorded once per step whose stamps for it are sound.
        assert!(
            (recorded - incomplete..=recorded).contains(&count),
            "{stage}: {count} samples from {recorded} steps ({incomplete} incomplete)"
        );
        let p: Vec<f64> = PERCENTILES.iter().map(|k| number(s, stage, k)).collect();
        assert!(
            p[0] > 0.0,
            "{stage}: a median of 0 µs means nothing was recorded: {s}"
        );
        assert!(
            p.windows(2).all(|w| w[0] <= w[1]),
            "{stage}: percentiles out of order {PERCENTILES:?} = {p:?}"
        );
        if incomplete == 0 {
            // Each step's end-to-end span contains each of its stages: every percentile
            // of a stage is at most the same percentile of end-to-end.
            for k in PERCENTILES {
                assert!(
                    number(s, stage, k) <= number(e2e, "end_to_end", k),
                    "{stage} {k} above end-to-end's: {s} vs {e2e}"
                );
            }
        }
        let hgrm = std::fs::read_to_string(dir.join(format!("{stage}.hgrm"))).unwrap();
        assert_eq!(
            hgrm_footer(&hgrm, "Total count"),
            count as f64,
            "{stage}.hgrm against latency.json"
        );
        assert_eq!(
            format!("{:.3}", hgrm_footer(&hgrm, "Max")),
            format!("{:.3}", p[4]),
            "{stage}.hgrm's maximum against latency.json's"
        );
    }
    // The delayed commands came too late to be applied: the steps recorded are exactly
    // the applied ones.
    let (ticks, misses) = (
        report["ticks"].as_u64().unwrap(),
        report["misses"].as_u64().unwrap(),
    );
    assert_eq!(
        report["steps_recorded"].as_u64().unwrap(),
        ticks - 1 - misses
    );
    // The IPC floor was measured; cyclictest either was, or the report says why not.
    assert!(
        report["baseline"]["ipc_floor"]["one_way"]["count"]
            .as_u64()
            .unwrap()
            > 0
    );
    let c = &report["baseline"]["cyclictest"];
    if c["available"] == true {
        assert!(c["stats"]["count"].as_u64().unwrap() > 0);
        assert!(report["ratios"]["release_lateness_p99_to_cyclictest_ratio"].is_number());
    } else {
        println!("cyclictest absent: {}", c["reason"]);
        assert!(c["reason"].as_str().unwrap().contains("install-rt-tests"));
    }
    // The stall witness ran beside the loop: it accounts for every missed tick, and the
    // injected delays (a sleep in the controller, which no CPU sees as a stall) are the
    // loop's own misses, not all explained by the machine.
    let w = &report["stall_witness"];
    if w["available"] == true {
        let a = &w["attribution"];
        assert_eq!(a["misses"].as_u64(), Some(misses), "{w}");
        let explained = a["explained"].as_u64().unwrap();
        assert!(
            explained < misses,
            "every injected miss called a stall: {w}"
        );
        let unexplained = a["unexplained_ticks"].as_array().unwrap();
        assert!(!unexplained.is_empty(), "{w}");
        assert_eq!(w["witness"]["cpus"], serde_json::json!([0, 1]), "{w}");
        assert!(stdout.contains("stall witness:"), "{stdout}");
    } else {
        println!("stall witness absent: {}", w["reason"]);
        assert!(
            w["reason"].as_str().unwrap().contains("install-rt-tests"),
            "{w}"
        );
    }
    assert!(std::fs::read_to_string(dir.join("latency.svg"))
        .unwrap()
        .contains("<svg"));
    assert!(stdout.contains("budget miss_ratio") && stdout.contains("FAIL"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_harness_input_is_refused_before_anything_runs() {
    let dir = out_dir("bad");
    let o = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["bench", "latency", "--duration", "0.5", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "the run itself failed");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--duration"));
    let budgets = dir.with_extension("ron");
    std::fs::write(&budgets, "BudgetConfig(latency: [], max_miss_ratio: 0.0)").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["bench", "latency", "--budgets"])
        .arg(&budgets)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&budgets.display().to_string()) && err.contains("latency"),
        "{err}"
    );
    let _ = std::fs::remove_file(&budgets);
    let _ = std::fs::remove_dir_all(&dir);
}
