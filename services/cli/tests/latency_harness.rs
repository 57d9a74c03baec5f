//! The latency harness as a user runs it (`skyloop bench latency`, short runs): its outputs,
//! its exit status, and an injected controller delay detected as misses that fail the
//! miss-ratio budget. Never a wall-clock bound: the numbers themselves are the machine's.

use std::path::PathBuf;
use std::process::Command;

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
    assert!(report["misses"].as_u64().unwrap() >= 300, "{report}");
    let budgets = report["budgets"].as_array().unwrap();
    let miss = budgets.iter().find(|b| b["name"] == "miss_ratio").unwrap();
    assert_eq!(miss["pass"], false);
    assert!(miss["measured_ratio"].as_f64().unwrap() >= 0.15);
    assert_eq!(report["pass"], false);
    // Every stage has its percentiles, and its .hgrm file.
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
        assert!(s["count"].as_u64().unwrap() > 1000, "{stage}: {s}");
        for p in ["p50_us", "p99_us", "p999_us", "p9999_us", "max_us"] {
            assert!(s[p].as_f64().unwrap() >= 0.0, "{stage} {p}");
        }
        assert!(s["p50_us"].as_f64() <= s["max_us"].as_f64());
        let hgrm = std::fs::read_to_string(dir.join(format!("{stage}.hgrm"))).unwrap();
        assert!(hgrm.contains("Total count"), "{stage}");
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
