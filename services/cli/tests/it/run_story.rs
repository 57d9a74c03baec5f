//! run.json keeps the whole story of a `skyloop run`: a lockstep run whose law is swapped
//! while it runs (and a swap that is refused) records, beside the law it started with,
//! the swap at the tick the controller reported, the refusal, the law running at the
//! end, and the observer's, controller's and plant's own summaries, each with its
//! `schema_version` (run.json's first field).

use crate::common;

use common::{skyloop, text, wait_for_commands, Instance};
use serde_json::Value;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// `skyloop law swap --law LAW`: the tick of the take-over, or the refusal's text.
fn swap(instance: &str, law: &str) -> Result<u64, String> {
    let o = skyloop(&["law", "swap", "--instance", instance, "--law", law]);
    let out = text(&o.stdout);
    if !o.status.success() {
        return Err(text(&o.stderr));
    }
    Ok(out
        .rsplit("tick ")
        .next()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("no tick in `{out}`")))
}

#[test]
fn run_json_records_the_swap_its_tick_the_refusal_the_final_law_and_every_summary() {
    let inst = Instance::new("story");
    let out = inst.out();
    // Long enough never to end by itself: the test stops it once the story is told.
    let mut run = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["run", "--instance", &inst.name, "--out", &out, "--lockstep"])
        .args(["--scenario", "sine", "--duration", "3600"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_commands(&inst.name, 50);
    let refused = swap(&inst.name, "no-such-law").expect_err("an unknown law is refused");
    let tick = swap(&inst.name, "passive").expect("passive is accepted");
    wait_for_commands(&inst.name, tick + 100);
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(run.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let start = Instant::now();
    while run.try_wait().unwrap().is_none() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "skyloop run did not stop"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    let text = std::fs::read_to_string(inst.dir.join("run.json")).unwrap();
    assert!(
        text.trim_start().starts_with("{\n  \"schema_version\": 1,"),
        "schema_version is not run.json's first field: {}",
        &text[..text.len().min(120)]
    );
    let j: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(j["outcome"], "interrupted");
    let start_law = j["law"].as_str().unwrap().to_string();
    assert_ne!(start_law, "passive", "the run must start with another law");
    assert_eq!(j["final_law"], "passive", "{}", j["law_history"]);

    let history = j["law_history"]["entries"].as_array().unwrap();
    let took_over: Vec<&Value> = history
        .iter()
        .filter(|e| e["event"] == "took-over")
        .collect();
    assert_eq!(took_over.len(), 2, "{history:?}");
    assert_eq!(took_over[0]["cause"], "start");
    assert_eq!(took_over[0]["to"], start_law.as_str());
    assert_eq!(took_over[0]["tick"], 0);
    let swapped = took_over[1];
    assert_eq!(swapped["cause"], "swap");
    assert_eq!(
        swapped["tick"], tick,
        "the swap's tick is the one the reply gave"
    );
    assert_eq!(swapped["from"], start_law.as_str());
    assert_eq!(swapped["to"], "passive");
    assert!(
        swapped["plugin"].as_str().unwrap().ends_with(".so") && swapped["sha256"].is_string(),
        "{swapped}"
    );
    let refusals: Vec<&Value> = history.iter().filter(|e| e["event"] == "refused").collect();
    assert_eq!(refusals.len(), 1, "{history:?}");
    assert_eq!(refusals[0]["law"], "no-such-law");
    assert!(
        refused.contains(refusals[0]["reason"].as_str().unwrap()),
        "the recorded reason is the one the CLI printed: {refused} vs {}",
        refusals[0]["reason"]
    );
    assert!(history.iter().all(|e| e["event"] != "fault"), "{history:?}");

    let services = &j["services"];
    for name in ["skyloop-observer", "skyloop-controller", "skyloop-plant"] {
        let s = &services[name];
        assert_eq!(s["schema_version"], 1, "{name}: {s}");
        assert_eq!(s["service"], name);
        assert_eq!(s["instance"], inst.name.as_str());
    }
    let controller = &services["skyloop-controller"];
    assert_eq!(controller["law_swaps"], 1);
    assert_eq!(controller["final_law"], "passive");
    assert_eq!(controller["law_at_start"]["name"], start_law.as_str());
    assert!(services["skyloop-observer"]["estimates"].as_u64().unwrap() > tick);
    assert_eq!(services["skyloop-plant"]["ticks"], j["ticks"]);
}
