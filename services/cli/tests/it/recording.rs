//! The flight recorder with the real binaries: `skyloop run --record` and `skyloop
//! record` write MCAP files that the `mcap` crate reads back (one channel per topic, a
//! JSON Schema per message type, every message valid against it), and `skyloop replay`
//! recomputes every estimate and command from the recorded measurements bit for bit —
//! in lockstep, in real time with missed commands, across law swaps — names what it
//! cannot replay (a recorder that joined late, a damaged end of file), and finds a
//! difference of one ULP.

use crate::common;

use common::{skyloop, stderr, stdout, text, wait_for_commands, Instance, Running};
use serde_json::Value;
use skyloop_test_support::json_schema_judge::JsonSchemaJudge;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// One test at a time: each runs a loop of four processes, and seven of them at once on
/// a 2-core machine starve the observer until its subscriber buffer overflows — a real
/// divergence that the replay then reports, but not what these tests are about.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// `skyloop replay FILE --json`: its exit status and document.
fn replay_json(file: &Path) -> (Output, Value) {
    let o = skyloop(&["replay", &file.display().to_string(), "--json"]);
    let doc = serde_json::from_str(&stdout(&o))
        .unwrap_or_else(|e| panic!("replay --json printed no document ({e}): {}", stderr(&o)));
    (o, doc)
}

/// The recording of `inst`.
fn recording(inst: &Instance, name: &str) -> PathBuf {
    inst.dir.join(name)
}

/// Reads `file` with the `mcap` crate's own reader: per topic, the message count; and
/// has Python's jsonschema judge every message against its channel's JSON Schema.
fn check_with_mcap_crate(file: &Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(file).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .expect("a finished recording has a summary")
        .expect("and it is there");
    let mut schemas = BTreeMap::new();
    for channel in summary.channels.values() {
        let schema = channel.schema.as_ref().expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema", "{}", channel.topic);
        assert_eq!(channel.message_encoding, "json", "{}", channel.topic);
        let schema_json: Value = serde_json::from_slice(&schema.data)
            .unwrap_or_else(|e| panic!("{}: a schema that is not JSON: {e}", channel.topic));
        schemas.insert(channel.topic.clone(), schema_json.to_string());
    }
    let mut messages: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let value: Value = serde_json::from_slice(&message.data).unwrap();
        messages
            .entry(message.channel.topic.clone())
            .or_default()
            .push(value.to_string());
    }
    if let Some(judge) = JsonSchemaJudge::installed_or_skip("the recording's messages") {
        for (topic, texts) in &messages {
            let verdicts = judge
                .judge(&schemas[topic], texts)
                .unwrap_or_else(|e| panic!("{topic}: {e}"));
            if let Some((text, Some(e))) = texts.iter().zip(&verdicts).find(|(_, v)| v.is_some()) {
                panic!("a message of {topic} does not validate against its schema: {e}\n{text}");
            }
        }
    }
    messages
        .into_iter()
        .map(|(topic, texts)| (topic, texts.len()))
        .collect()
}

#[test]
fn a_lockstep_run_recorded_replays_identically_and_a_changed_bit_is_found() {
    let _serial = serial();
    let inst = Instance::new("rec-lockstep");
    let file = recording(&inst, "lockstep.mcap");
    let o = inst.run(&[
        "--lockstep",
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--record",
        &file.display().to_string(),
        // JSON, whose records are checked against their JSON Schemas below (the other
        // tests record CDR, the default).
        "--encoding",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The recorder's last words (on its stdout, as it stops) reach `run`'s stderr under
    // its name.
    let err = stderr(&o);
    assert!(
        err.lines().any(|l| l.starts_with("recorder  │ recorded ")),
        "no `recorder  │ recorded …` line:\n{err}"
    );
    let run = inst.run_json();
    let ticks = run["ticks"].as_u64().unwrap();
    assert_eq!(ticks, 2000);
    let recorder = &run["recorder"];
    assert_eq!(recorder["outcome"], "stopped", "{recorder}");
    assert_eq!(recorder["gaps"], 0, "{recorder}");
    // What became of the recording: finished, the file, its bytes.
    let outcome = &run["recording"];
    assert_eq!(outcome["state"], "finished", "{outcome}");
    assert_eq!(outcome["path"], file.display().to_string(), "{outcome}");
    assert_eq!(
        outcome["bytes"].as_u64(),
        Some(std::fs::metadata(&file).unwrap().len()),
        "{outcome}"
    );

    let counts = check_with_mcap_crate(&file);
    for topic in ["/measurement", "/truth", "/estimate", "/command"] {
        assert_eq!(
            counts.get(topic).copied(),
            Some(2000),
            "{topic}: {counts:?}"
        );
    }
    for topic in ["/events/plant", "/events/observer", "/events/controller"] {
        assert_eq!(counts.get(topic).copied(), Some(1), "{topic}: {counts:?}");
    }
    assert!(
        counts.get("/events/laws").copied().unwrap_or(0) >= 1,
        "{counts:?}"
    );

    let (o, doc) = replay_json(&file);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["ticks"], 2000);
    assert_eq!(doc["estimates_compared"], 2000);
    assert_eq!(doc["commands_compared"], 2000);
    let human = skyloop(&["replay", &file.display().to_string()]);
    assert!(
        stdout(&human).contains("identical over 2000 ticks"),
        "{}",
        stdout(&human)
    );

    // One estimate changed by one unit in the last place: the replay finds it, there.
    let tampered = recording(&inst, "tampered.mcap");
    let rec = skyloop_recording::read_recording(&file).unwrap();
    let mut w = skyloop_recording::RecordingWriter::create(&tampered, "skyloop").unwrap();
    for (name, entries) in &rec.metadata {
        w.write_metadata(name, entries).unwrap();
    }
    for m in &rec.messages {
        use skyloop_shared_types::messages::*;
        match m.topic.as_str() {
            "/measurement" => w.write(&m.decode::<Measurement>().unwrap(), m.log_time_ns),
            "/truth" => w.write(&m.decode::<Truth>().unwrap(), m.log_time_ns),
            "/estimate" => {
                let mut e = m.decode::<Estimate>().unwrap();
                if e.header.tick == 1234 {
                    let v = e.state.velocity[0];
                    e.state.velocity[0] = f64::from_bits(v.to_bits() ^ 1);
                }
                w.write(&e, m.log_time_ns)
            }
            "/command" => w.write(&m.decode::<Command>().unwrap(), m.log_time_ns),
            "/keyframe/observer" => {
                w.write(&m.decode::<ObserverKeyframe>().unwrap(), m.log_time_ns)
            }
            "/keyframe/controller" => {
                w.write(&m.decode::<ControllerKeyframe>().unwrap(), m.log_time_ns)
            }
            topic if topic.starts_with("/events/") => {
                w.write_on(topic, &m.decode::<ServiceEvent>().unwrap(), m.log_time_ns)
            }
            other => panic!("unexpected topic {other}"),
        }
        .unwrap();
    }
    w.finish().unwrap();
    let (o, doc) = replay_json(&tampered);
    assert_eq!(o.status.code(), Some(1), "{doc}");
    assert_eq!(doc["outcome"], "diverged");
    let d = &doc["divergence"];
    assert_eq!(d["tick"], 1234, "{d}");
    assert_eq!(d["topic"], "/estimate", "{d}");
    assert_eq!(d["field"], "state.heave_rate_m_s", "{d}");
    assert!(
        stderr(&o).contains("diverged at tick 1234"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_real_time_run_with_late_commands_replays_identically_and_its_misses_match_run_json() {
    let _serial = serial();
    let inst = Instance::new("rec-late");
    let file = recording(&inst, "late.mcap");
    let o = inst.run(&[
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--inject-delay-us",
        "2500",
        "--inject-every",
        "10",
        "--max-miss-ratio",
        "1",
        "--record",
        &file.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = inst.run_json();
    let misses = run["misses"].as_u64().unwrap();
    assert!(
        misses >= 150,
        "every 10th command 2.5 ms late: {misses} misses"
    );
    assert_eq!(run["recorder"]["gaps"], 0, "{}", run["recorder"]);

    let (o, doc) = replay_json(&file);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["ticks"], 2000);
    assert_eq!(doc["recorded_misses"], misses, "{doc}");
    assert_eq!(doc["plant_misses_counter"], misses, "{doc}");
}

/// `skyloop law swap --law LAW` on `instance`: the tick of the take-over.
fn swap(instance: &str, law: &str) -> u64 {
    let o = skyloop(&["law", "swap", "--instance", instance, "--law", law]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    out.rsplit("tick ")
        .next()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("no tick in `{out}`"))
}

/// SIGINT to `child`, then waits (bounded) for it to exit.
fn interrupt(child: &mut std::process::Child, within: Duration) {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        assert!(start.elapsed() < within, "did not stop within {within:?}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn laws_swapped_during_a_recorded_run_replay_identically_across_the_swaps() {
    let _serial = serial();
    let inst = Instance::new("rec-swaps");
    let file = recording(&inst, "swaps.mcap");
    let out = inst.out();
    let mut run = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["run", "--instance", &inst.name, "--out", &out])
        .args(["--scenario", "sine", "--duration", "3600"])
        .args(["--record", &file.display().to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_commands(&inst.name, 300);
    let first = swap(&inst.name, "passive");
    wait_for_commands(&inst.name, first + 300);
    let second = swap(&inst.name, "hybrid");
    wait_for_commands(&inst.name, second + 300);
    interrupt(&mut run, Duration::from_secs(150));
    let (o, doc) = replay_json(&file);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["swaps"], 2, "{doc}");
    assert!(doc["last_tick"].as_u64().unwrap() > second + 300, "{doc}");
}

#[test]
fn a_recorder_that_joins_late_writes_the_gap_and_a_replay_names_it() {
    let _serial = serial();
    let inst = Instance::new("rec-late-join");
    let out = inst.out();
    let mut run = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["run", "--instance", &inst.name, "--out", &out])
        .args(["--scenario", "sine", "--duration", "3600"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_commands(&inst.name, 500);
    // A first recorder, stopped; a second one, started after it: the second's file
    // begins mid-run.
    let mut files = Vec::new();
    for name in ["first.mcap", "second.mcap"] {
        let file = recording(&inst, name);
        let summary = recording(&inst, &format!("{name}.json"));
        // Subscribed to every topic, then 400 ticks more.
        let mut rec = common::record_subscribed(
            &inst.name,
            &file,
            &["--summary", &summary.display().to_string()],
        );
        let now = common::TickProbe::commands(&inst.name).wait_for(0, "a command");
        wait_for_commands(&inst.name, now + 400);
        rec.interrupt();
        let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        assert_eq!(s["outcome"], "stopped", "{s}");
        files.push((file, s));
    }
    interrupt(&mut run, Duration::from_secs(30));
    for (file, summary) in &files {
        let rec = skyloop_recording::read_recording(file).unwrap();
        assert!(rec.damage.is_none());
        let gaps: Vec<Value> = rec
            .messages
            .iter()
            .filter(|m| m.topic == "/gaps")
            .map(|m| m.json().unwrap())
            .collect();
        let measurement_gap = gaps
            .iter()
            .find(|g| g["topic"] == "/measurement")
            .unwrap_or_else(|| panic!("no gap record of /measurement: {gaps:?}"));
        assert_eq!(measurement_gap["first_tick"], 0);
        let first_recorded = summary["topics"]["/measurement"]["first_tick"]
            .as_u64()
            .unwrap();
        assert_eq!(measurement_gap["last_tick"], first_recorded - 1);
        assert!(
            measurement_gap["reason"]
                .as_str()
                .unwrap()
                .contains("before the recording started"),
            "{measurement_gap}"
        );
        let o = skyloop(&["replay", &file.display().to_string()]);
        assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
        assert!(
            stdout(&o).contains(&format!("the recording starts at tick {first_recorded}")),
            "{}",
            stdout(&o)
        );
    }
    let first_end = files[0].1["topics"]["/measurement"]["last_tick"]
        .as_u64()
        .unwrap();
    let second_start = files[1].1["topics"]["/measurement"]["first_tick"]
        .as_u64()
        .unwrap();
    assert!(second_start > first_end, "{first_end} {second_start}");
}

#[test]
fn a_truncated_recording_is_an_error_naming_the_offset_and_what_it_holds_is_exported() {
    let _serial = serial();
    let inst = Instance::new("rec-cut");
    let file = recording(&inst, "whole.mcap");
    // Real time, not lockstep: the services publish their start events from their
    // supervision threads, which a loaded machine can delay past the first 60 % of a
    // lockstep run that lasts a few tenths of a second (the cut below must hold them).
    let o = inst.run(&[
        "--max-miss-ratio",
        "1",
        "--scenario",
        "bump",
        "--duration",
        "2",
        "--record",
        &file.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&file).unwrap();
    let cut = recording(&inst, "cut.mcap");
    let keep = bytes.len() * 6 / 10;
    std::fs::write(&cut, &bytes[..keep]).unwrap();

    let csv = inst.dir.join("csv");
    let o = skyloop(&[
        "export",
        &cut.display().to_string(),
        "--csv",
        &csv.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let err = stderr(&o);
    assert!(err.contains("damaged at byte offset"), "{err}");
    let offset: u64 = err
        .split("damaged at byte offset ")
        .nth(1)
        .and_then(|t| t.split(':').next())
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("no offset in {err}"));
    assert!(
        offset <= keep as u64,
        "offset {offset} beyond the {keep} bytes"
    );
    let rows = std::fs::read_to_string(csv.join("measurement.csv"))
        .unwrap()
        .lines()
        .count();
    assert!(rows > 100, "only {rows} lines of measurements exported");

    // The whole file exports without an error, with every tick.
    let o = skyloop(&[
        "export",
        &file.display().to_string(),
        "--csv",
        &inst.dir.join("csv-whole").display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = std::fs::read_to_string(inst.dir.join("csv-whole/measurement.csv")).unwrap();
    assert_eq!(whole.lines().count(), 2001, "a header and 2000 ticks");
    assert!(rows < 2001);

    // The cut file replays as far as it holds, says where it is damaged, and does not
    // pass for a whole replay: outcome `incomplete`, exit status 3.
    let (o, doc) = replay_json(&cut);
    assert_eq!(o.status.code(), Some(3), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "incomplete", "{doc}");
    assert!(doc["covered_ticks"].as_u64().unwrap() > 0);
    assert!(doc["covered_ticks"].as_u64() <= doc["recorded_ticks"].as_u64());
    let damage = doc["damage"].to_string();
    assert!(damage.contains("damaged at byte"), "{damage}");
    assert!(
        stderr(&o).contains("incomplete: replayed"),
        "{}",
        stderr(&o)
    );

    let plots = inst.dir.join("plots");
    let o = skyloop(&[
        "plot",
        &file.display().to_string(),
        "--out",
        &plots.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svgs = std::fs::read_dir(&plots)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "svg")
        })
        .count();
    assert!(svgs >= 1, "no SVG panel in {}", plots.display());
}

#[test]
fn a_long_recording_rotates_into_segments_and_keeps_within_its_disk_budget() {
    let _serial = serial();
    let inst = Instance::new("rec-rotate");
    let out = inst.out();
    let mut run = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["run", "--instance", &inst.name, "--out", &out])
        .args(["--scenario", "sine", "--duration", "3600"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for_commands(&inst.name, 100);
    // ≈ 1.2 kB per tick: 0.3 MB segments close every ≈ 0.25 s; 1 MB keeps three or four.
    let by_size = inst.dir.join("size").join("drive.mcap");
    let by_time = inst.dir.join("time").join("drive.mcap");
    for f in [&by_size, &by_time] {
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
    }
    let summaries = [inst.dir.join("size.json"), inst.dir.join("time.json")];
    let record = |file: &Path, summary: &Path, extra: &[&str]| {
        let mut args = vec![
            "record".to_string(),
            "--instance".into(),
            inst.name.clone(),
            "--out".into(),
            file.display().to_string(),
            "--summary".into(),
            summary.display().to_string(),
            "--duration".into(),
            "4".into(),
        ];
        args.extend(extra.iter().map(|s| s.to_string()));
        Command::new(env!("CARGO_BIN_EXE_skyloop"))
            .args(&args)
            .stdin(Stdio::null())
            .output()
            .unwrap()
    };
    let (size_rec, time_rec) = std::thread::scope(|s| {
        let a = s.spawn(|| {
            record(
                &by_size,
                &summaries[0],
                &[
                    "--max-size",
                    "0.3",
                    "--keep",
                    "1",
                    "--keyframe-every-ticks",
                    "100",
                ],
            )
        });
        let b = s.spawn(|| {
            record(
                &by_time,
                &summaries[1],
                &["--split-every", "1", "--keyframe-every-ticks", "1000"],
            )
        });
        (a.join().unwrap(), b.join().unwrap())
    });
    interrupt(&mut run, Duration::from_secs(30));
    assert!(size_rec.status.success(), "{}", stderr(&size_rec));
    assert!(time_rec.status.success(), "{}", stderr(&time_rec));

    let listed = |dir: &Path| -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        v.sort();
        v
    };
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summaries[0]).unwrap()).unwrap();
    assert_eq!(s["outcome"], "duration", "{s}");
    let kept = listed(by_size.parent().unwrap());
    assert!(
        kept.iter()
            .all(|p| p.extension().is_some_and(|x| x == "mcap")),
        "only finished segments are left: {kept:?}"
    );
    let removed = s["removed_files"].as_array().unwrap().len();
    assert!(removed >= 3, "the budget removed {removed} segment(s): {s}");
    let total: u64 = kept
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert!(
        total <= 1_000_000,
        "{total} bytes kept for a 1 MB budget: {kept:?}"
    );
    assert!(kept.len() >= 2, "{kept:?}");
    // No segment exceeds --max-size, and the size cuts fell on keyframe ticks.
    for seg in s["segments"].as_array().unwrap() {
        assert!(seg["bytes"].as_u64().unwrap() <= 300_000, "{seg}");
        if seg["cut"] == "size" {
            let end = seg["end_tick"].as_u64();
            assert_eq!(end.map(|t| t % 100), Some(0), "{seg}");
        }
    }
    // Each kept segment is a whole recording that says which segment it is.
    for (i, file) in kept.iter().enumerate() {
        let rec = skyloop_recording::read_recording(file).unwrap();
        assert!(rec.damage.is_none(), "{}: {:?}", file.display(), rec.damage);
        let meta = rec
            .metadata
            .iter()
            .find(|(n, _)| n == "skyloop")
            .map(|(_, m)| m.clone())
            .unwrap();
        let first_kept = removed as u64 + 1;
        assert_eq!(
            meta["segment"],
            (first_kept + i as u64).to_string(),
            "{}",
            file.display()
        );
        assert!(
            rec.metadata.iter().any(|(n, _)| n == "started/plant"),
            "{}: every segment repeats the start events",
            file.display()
        );
    }
    let by_time_files = listed(by_time.parent().unwrap());
    assert!(
        (3..=6).contains(&by_time_files.len()),
        "4 s split every second: {by_time_files:?}"
    );
    // Cut by ticks: each segment but the first and the last holds ticks [1000 j, 1000 (j+1)).
    let t: Value = serde_json::from_str(&std::fs::read_to_string(&summaries[1]).unwrap()).unwrap();
    let segs = t["segments"].as_array().unwrap();
    for seg in &segs[1..segs.len() - 1] {
        let (a, b) = (
            seg["first_tick"].as_u64().unwrap(),
            seg["end_tick"].as_u64().unwrap(),
        );
        assert!(
            a % 1000 == 0 && b == a + 1000 && seg["cut"] == "time",
            "{seg}"
        );
        let rec =
            skyloop_recording::read_recording(Path::new(seg["path"].as_str().unwrap())).unwrap();
        let ticks: std::collections::BTreeSet<u64> = rec
            .messages_on("/measurement")
            .map(|m| u64::from(m.sequence))
            .collect();
        assert_eq!(ticks, (a..b).collect(), "{seg}");
    }
}

#[test]
fn a_controller_restarted_mid_recording_is_recorded_as_such_and_replay_stops_before_it() {
    let _serial = serial();
    use common::{spawn, stop, TickProbe};
    let inst = Instance::new("rec-restart");
    let file = recording(&inst, "restart.mcap");
    let summary = recording(&inst, "recorder.json");
    let common = ["--instance", inst.name.as_str()];
    // The recorder first, and the plant waits for it: the recording has tick 0.
    let mut recorder = Running::spawn_skyloop(&[
        "record",
        "--instance",
        &inst.name,
        "--out",
        &file.display().to_string(),
        "--summary",
        &summary.display().to_string(),
    ]);
    let observer = spawn("skyloop-observer", &common);
    let mut controller = spawn("skyloop-controller", &common);
    let mut plant = spawn(
        "skyloop-plant",
        &[
            "--instance",
            &inst.name,
            "--readers",
            "2",
            "--scenario",
            "flat",
            "--duration",
            "4",
            "--max-miss-ratio",
            "1",
        ],
    );
    let mut commands = TickProbe::commands(&inst.name);
    commands.wait_for(1000, "a command");
    controller.kill().unwrap(); // SIGKILL: no goodbye
    controller.wait().unwrap();
    // Every command of the dead controller is in shared memory by now.
    let killed_by = commands.newest().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let controller = spawn("skyloop-controller", &common);
    let back_at = commands.wait_for(killed_by + 1, "a command of the restarted controller");
    assert!(plant.wait().unwrap().success());
    stop(controller);
    stop(observer);
    recorder.interrupt();

    let rec = skyloop_recording::read_recording(&file).unwrap();
    let starts: Vec<u32> = rec
        .messages_on("/events/controller")
        .map(|m| {
            m.decode::<skyloop_shared_types::messages::ServiceEvent>()
                .unwrap()
                .pid
        })
        .collect();
    assert_eq!(starts.len(), 2, "two starts of the controller: {starts:?}");
    assert_ne!(starts[0], starts[1]);
    let gaps: Vec<Value> = rec
        .messages_on("/gaps")
        .map(|m| m.json().unwrap())
        .collect();
    let outage = gaps
        .iter()
        .find(|g| g["topic"] == "/command")
        .unwrap_or_else(|| panic!("no gap in /command: {gaps:?}"));
    let (first, last) = (
        outage["first_tick"].as_u64().unwrap(),
        outage["last_tick"].as_u64().unwrap(),
    );
    assert!(
        first <= killed_by + 1 && last < back_at,
        "{outage} killed by {killed_by}, back at {back_at}"
    );
    assert!(
        outage["reason"].as_str().unwrap().contains("not published"),
        "{outage}"
    );

    // Identical up to the restart, and not passing for a whole replay: the ticks after
    // it are named with the reason (exit 3, incomplete).
    let (o, doc) = replay_json(&file);
    assert_eq!(o.status.code(), Some(3), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "incomplete", "{doc}");
    let notes = doc["uncovered"].to_string();
    assert!(notes.contains("the controller restarted"), "{notes}");
    let replayed_to = doc["last_tick"].as_u64().unwrap();
    assert!(
        replayed_to >= 900 && replayed_to < back_at,
        "replayed up to {replayed_to}; the controller came back at {back_at}"
    );
}

/// A recording written by RecordingWriter without a loop: Truth and Command of `ticks`
/// ticks, a chunk closed every 500 ticks.
fn write_chunked(file: &Path, ticks: u64) {
    use skyloop_shared_types::messages::{
        Command as Cmd, CommandStatus, MessageHeader, StepStamps, TickStatus, Truth,
    };
    use skyloop_shared_types::state::VehicleState;
    let mut w = skyloop_recording::RecordingWriter::create(file, "skyloop").unwrap();
    for k in 0..ticks {
        let header = MessageHeader {
            tick: k,
            sim_time_ns: k * 1_000_000,
            release_ns: k * 1_000_000,
            input_arrival_ns: k * 1_000_000,
            publish_ns: k * 1_000_000,
        };
        let truth = Truth {
            header,
            state: VehicleState::AT_REST,
            applied_current_a: [0.3; 4],
            body_acceleration: [(k as f64 * 0.01).sin(), 0.0, 0.0],
            status: TickStatus::default(),
        };
        let command = Cmd {
            header,
            current_a: [0.3; 4],
            law_name: Cmd::encode_law_name("skyhook"),
            status: CommandStatus::default(),
            stamps: StepStamps::default(),
        };
        w.write(&truth, k).unwrap();
        w.write(&command, k).unwrap();
        if k % 500 == 499 {
            w.flush().unwrap();
        }
    }
    w.finish().unwrap();
}

/// The chunk records (opcode 0x06) of an MCAP file, walking its framing: (start, end)
/// byte offsets.
fn chunks_of(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut chunks = Vec::new();
    let mut pos = 8;
    while bytes[pos] != 0x0f {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        if bytes[pos] == 0x06 {
            chunks.push((pos, pos + 9 + len));
        }
        pos += 9 + len;
    }
    chunks
}

#[test]
fn export_and_plot_of_a_damaged_middle_chunk_use_the_rest_name_the_damage_and_exit_1() {
    let dir = std::env::temp_dir().join(format!("skyloop-export-damaged-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");
    write_chunked(&file, 3000);
    let mut bytes = std::fs::read(&file).unwrap();
    let chunks = chunks_of(&bytes);
    assert_eq!(chunks.len(), 6, "a chunk per 500 ticks");
    let (third, third_end) = chunks[2];
    bytes[(third + third_end) / 2] ^= 0xff;
    let bad = dir.join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();

    let csv = dir.join("csv");
    let o = skyloop(&[
        "export",
        &bad.display().to_string(),
        "--csv",
        &csv.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.matches("damaged at byte offset").count(), 1, "{err}");
    assert!(
        err.contains(&format!("damaged at byte offset {third}: ")),
        "{err}"
    );
    // Every chunk but the damaged one is exported, before and after it.
    for table in ["truth.csv", "command.csv"] {
        let text = std::fs::read_to_string(csv.join(table)).unwrap();
        assert_eq!(text.lines().count(), 1 + 2500, "{table}");
        assert!(text.lines().last().unwrap().contains(",2999,"), "{table}");
    }

    let plots = dir.join("plots");
    let o = skyloop(&[
        "plot",
        &bad.display().to_string(),
        "--out",
        &plots.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(&format!("damaged at byte offset {third}: ")));
    assert!(plots.join("recording.svg").exists());

    // The whole file: exit 0.
    let o = skyloop(&[
        "export",
        &file.display().to_string(),
        "--csv",
        &dir.join("csv-whole").display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));

    // A directory says so, once.
    let o = skyloop(&[
        "export",
        &dir.display().to_string(),
        "--csv",
        &dir.join("csv-dir").display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o).to_lowercase();
    assert_eq!(err.matches("is a directory").count(), 1, "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The PID of `skyloop record` started by `skyloop run --instance NAME --record`.
fn recorder_pid(instance: &str) -> Option<i32> {
    let wanted = format!("--instance={instance}");
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: i32 = e.file_name().to_str()?.parse().ok()?;
        let cmdline = std::fs::read(e.path().join("cmdline")).ok()?;
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        let is_recorder =
            args.get(1) == Some(&b"record".as_slice()) && args.contains(&wanted.as_bytes());
        is_recorder.then_some(pid)
    })
}

#[test]
fn a_run_whose_recorder_is_killed_says_so_in_run_json_and_exits_1() {
    let _serial = serial();
    let inst = Instance::new("rec-killed");
    let file = recording(&inst, "killed.mcap");
    let run = Command::new(env!("CARGO_BIN_EXE_skyloop"))
        .args(["run", "--instance", &inst.name, "--out", &inst.out()])
        .args([
            "--scenario",
            "sine",
            "--duration",
            "6",
            "--max-miss-ratio",
            "1",
        ])
        .args(["--record", &file.display().to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_commands(&inst.name, 200);
    let pid = recorder_pid(&inst.name).expect("the recorder runs beside the loop");
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .unwrap();
    let o = run.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("the flight recorder ended during the run"),
        "{err}"
    );
    assert!(
        err.contains("its recording did not: recorder-died"),
        "{err}"
    );
    let run = inst.run_json();
    // The loop itself completed; the recording did not.
    assert_eq!(run["outcome"], "completed", "{run}");
    let outcome = &run["recording"];
    assert_eq!(outcome["state"], "recorder-died", "{outcome}");
    assert_eq!(outcome["signal"], "SIGKILL", "{outcome}");
    let part = format!("{}.part", file.display());
    assert_eq!(outcome["part"], part, "{outcome}");
    assert!(Path::new(&part).exists() && !file.exists());
}

#[test]
fn run_record_refuses_an_unusable_or_existing_path_before_anything_starts() {
    let _serial = serial();
    let inst = Instance::new("rec-paths");
    let existing = recording(&inst, "old.mcap");
    std::fs::write(&existing, b"an earlier recording").unwrap();
    let a_dir = recording(&inst, "dir.mcap");
    std::fs::create_dir(&a_dir).unwrap();
    let cases = [
        (recording(&inst, "no-such-dir/x.mcap"), "does not exist"),
        (
            existing.clone(),
            "exists: a recording is never replaced silently",
        ),
        (a_dir, "is a directory"),
        (PathBuf::from("/sys/x.mcap"), "cannot write into /sys"),
    ];
    for (path, expected) in &cases {
        let o = inst.run(&[
            "--lockstep",
            "--scenario",
            "bump",
            "--duration",
            "0.2",
            "--record",
            &path.display().to_string(),
        ]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: {}",
            path.display(),
            stderr(&o)
        );
        assert!(
            stderr(&o).contains(expected),
            "{}: {}",
            path.display(),
            stderr(&o)
        );
        assert!(!inst.dir.join("run.json").exists(), "nothing started");
    }
    assert_eq!(std::fs::read(&existing).unwrap(), b"an earlier recording");
    // --overwrite replaces it.
    let o = inst.run(&[
        "--lockstep",
        "--scenario",
        "bump",
        "--duration",
        "0.2",
        "--record",
        &existing.display().to_string(),
        "--overwrite",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(inst.run_json()["recording"]["state"], "finished");
    let rec = skyloop_recording::read_recording(&existing).unwrap();
    assert_eq!(rec.messages_on("/measurement").count(), 200);
}

#[test]
fn record_refuses_bad_options_a_second_recorder_and_an_existing_file_with_exit_2() {
    let _serial = serial();
    let inst = Instance::new("rec-options");
    let out = recording(&inst, "drive.mcap");
    let out_arg = out.display().to_string();
    let record = |extra: &[&str]| {
        let mut args = vec![
            "record",
            "--instance",
            inst.name.as_str(),
            "--out",
            out_arg.as_str(),
        ];
        args.extend_from_slice(extra);
        skyloop(&args)
    };
    for (extra, expected) in [
        (
            &["--keep", "10"][..],
            "--keep needs --max-size or --split-every",
        ),
        (
            &["--topics", "measurement,stats"][..],
            "unknown topic `stats`",
        ),
        (&["--max-size", "0.01"][..], "a segment needs at least"),
    ] {
        let o = record(extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{extra:?}: {}", stderr(&o));
    }
    // One recorder per recording: the second is refused at once, naming the first.
    let mut first =
        Running::spawn_skyloop(&["record", "--instance", &inst.name, "--out", &out_arg]);
    let lock = PathBuf::from(format!("{out_arg}.lock"));
    let start = Instant::now();
    while !lock.exists()
        || std::fs::read_to_string(&lock)
            .unwrap_or_default()
            .trim()
            .is_empty()
    {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the first recorder took no lock"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = record(&[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another recorder (PID ") && stderr(&o).contains("drive.mcap.lock"),
        "{}",
        stderr(&o)
    );
    assert!(first.interrupt().success());
    assert!(!lock.exists(), "the lock is removed when its recorder ends");
    let first_bytes = std::fs::read(&out).unwrap();
    assert!(skyloop_recording::read_recording(&out)
        .unwrap()
        .damage
        .is_none());
    // The finished recording is not replaced by the next recorder.
    let o = record(&["--duration", "0.2"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("pass --overwrite"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&out).unwrap(), first_bytes);
    // The keyframe period is the loop configuration's: with keyframes every 0.5 s,
    // `--split-every 0.7` cuts every 1000 ticks.
    let loop_config = keyframes_every(&inst, "0.5");
    let o = record(&[
        "--loop-config",
        &loop_config,
        "--split-every",
        "0.7",
        "--duration",
        "0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("(500 ticks): segments are cut every 1000 ticks"),
        "{}",
        stderr(&o)
    );
}

/// Writes `src` again into `dst` without the messages `drop` picks (by topic and tick).
fn rewrite_without(src: &Path, dst: &Path, drop: impl Fn(&str, u64) -> bool) {
    use skyloop_shared_types::messages::*;
    let mut stream = skyloop_recording::RecordingStream::open(src).unwrap();
    let mut w = skyloop_recording::RecordingWriter::create(dst, "skyloop").unwrap();
    while let Some(item) = stream.next_item().unwrap() {
        let m = match item {
            skyloop_recording::StreamItem::Metadata { name, entries } => {
                w.write_metadata(&name, &entries).unwrap();
                continue;
            }
            skyloop_recording::StreamItem::Message(m) => m,
            _ => continue,
        };
        if drop(&m.topic, u64::from(m.sequence)) {
            continue;
        }
        let t = m.log_time_ns;
        match m.topic.as_str() {
            "/measurement" => w.write(&m.decode::<Measurement>().unwrap(), t),
            "/truth" => w.write(&m.decode::<Truth>().unwrap(), t),
            "/estimate" => w.write(&m.decode::<Estimate>().unwrap(), t),
            "/command" => w.write(&m.decode::<Command>().unwrap(), t),
            "/keyframe/observer" => w.write(&m.decode::<ObserverKeyframe>().unwrap(), t),
            "/keyframe/controller" => w.write(&m.decode::<ControllerKeyframe>().unwrap(), t),
            "/gaps" => w.write_gap(&serde_json::from_slice(&m.data).unwrap(), t),
            topic if topic.starts_with("/events/") => {
                w.write_on(topic, &m.decode::<ServiceEvent>().unwrap(), t)
            }
            other => panic!("unexpected topic {other}"),
        }
        .unwrap();
    }
    w.finish().unwrap();
}

/// `skyloop replay ARGS… --json`: its exit status and document.
fn replay_args_json(args: &[&str]) -> (Output, Value) {
    let mut all = vec!["replay"];
    all.extend_from_slice(args);
    all.push("--json");
    let o = skyloop(&all);
    let doc = serde_json::from_str(&stdout(&o))
        .unwrap_or_else(|e| panic!("replay --json printed no document ({e}): {}", stderr(&o)));
    (o, doc)
}

/// A loop configuration in `inst`'s directory: configs/loop.ron with keyframes every
/// `seconds` (as written in RON).
fn keyframes_every(inst: &Instance, seconds: &str) -> String {
    let loop_config = inst.dir.join("loop.ron");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/loop.ron"
    ))
    .unwrap();
    assert!(
        text.contains("keyframe_every_s: 10.0"),
        "configs/loop.ron changed"
    );
    let text = text.replace(
        "keyframe_every_s: 10.0",
        &format!("keyframe_every_s: {seconds}"),
    );
    std::fs::write(&loop_config, text).unwrap();
    loop_config.display().to_string()
}

#[test]
fn keyframes_let_a_replay_start_at_any_keyframe_and_a_hole_costs_only_the_ticks_to_the_next() {
    let _serial = serial();
    let inst = Instance::new("rec-keyframes");
    // Keyframes every second of a 9 s lockstep drive on an ISO 8608 road.
    let loop_config = keyframes_every(&inst, "1.0");
    let file = recording(&inst, "kf.mcap");
    let o = inst.run(&[
        "--lockstep",
        "--scenario",
        "iso8608",
        "--duration",
        "9",
        "--loop-config",
        &loop_config,
        "--record",
        &file.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let f = file.display().to_string();

    // The whole recording: identical, from tick 0.
    let (o, doc) = replay_args_json(&[&f]);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["covered_ticks"], 9000);
    assert_eq!(doc["recorded_ticks"], 9000);

    // One chunk in the middle damaged: replay and export name it with its offset, skip
    // it and go on — the replay from the next keyframe after it, identical elsewhere.
    let mut bytes = std::fs::read(&file).unwrap();
    let chunks = chunks_of(&bytes);
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    let (middle, middle_end) = chunks[chunks.len() / 2];
    bytes[(middle + middle_end) / 2] ^= 0xff;
    let damaged = recording(&inst, "damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let (o, doc) = replay_args_json(&[&damaged.display().to_string()]);
    assert_eq!(o.status.code(), Some(3), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "incomplete", "{doc}");
    assert!(doc["divergence"].is_null(), "{doc}");
    assert!(
        doc["damage"]
            .to_string()
            .contains(&format!("damaged at byte {middle}: ")),
        "{doc}"
    );
    let lost = &doc["uncovered"][0];
    let (lost_from, lost_to) = (
        lost["first_tick"].as_u64().unwrap(),
        lost["last_tick"].as_u64().unwrap(),
    );
    assert!(lost_from > 0 && lost_to < 8999, "{doc}");
    assert_eq!(lost_to % 1000, 0, "it resumes at a keyframe tick: {doc}");
    assert_eq!(
        doc["spans"][1]["start"],
        format!("keyframe at tick {lost_to}"),
        "{doc}"
    );
    assert_eq!(doc["spans"].as_array().unwrap().len(), 2, "{doc}");
    assert_eq!(doc["last_tick"], 8999, "{doc}");
    let csv = inst.dir.join("damaged-csv");
    let o = skyloop(&[
        "export",
        &damaged.display().to_string(),
        "--csv",
        &csv.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains(&format!("damaged at byte offset {middle}: ")),
        "{err}"
    );
    let measurements = std::fs::read_to_string(csv.join("measurement.csv")).unwrap();
    let rows = measurements.lines().count() - 1;
    assert!(
        rows < 9000 && rows > 9000 / 2,
        "{rows} measurements exported"
    );

    // --from 5.5 --to 7: from the keyframe of tick 5000, ticks 5001..=7000 replayed and
    // compared, 5500..=7000 counted.
    let (o, doc) = replay_args_json(&[&f, "--from", "5.5", "--to", "7"]);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["spans"][0]["start"], "keyframe at tick 5000", "{doc}");
    assert_eq!(doc["spans"][0]["first_tick"], 5001, "{doc}");
    assert_eq!(doc["covered_ticks"], 1501, "{doc}");
    assert_eq!(doc["estimates_compared"], 2000, "{doc}");

    // 100 ticks of measurements missing from tick 3000: the replay stops before them,
    // starts again from the keyframe of tick 4000 and says what it left: not identical.
    let holed = recording(&inst, "holed.mcap");
    rewrite_without(&file, &holed, |topic, tick| {
        topic == "/measurement" && (3000..3100).contains(&tick)
    });
    let (o, doc) = replay_args_json(&[&holed.display().to_string()]);
    assert_eq!(o.status.code(), Some(3), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "incomplete", "{doc}");
    assert_eq!(doc["recorded_ticks"], 8900, "{doc}");
    assert_eq!(doc["covered_ticks"], 3000 + (8999 - 4000), "{doc}");
    let u = &doc["uncovered"][0];
    assert_eq!(
        (u["first_tick"].as_u64(), u["last_tick"].as_u64()),
        (Some(3000), Some(4000)),
        "{doc}"
    );
    assert!(u["reason"].as_str().unwrap().contains("3000..=3099"), "{u}");
    assert_eq!(doc["spans"][1]["start"], "keyframe at tick 4000", "{doc}");
    assert!(
        stderr(&o).contains("incomplete: replayed"),
        "{}",
        stderr(&o)
    );

    // The second half on its own (as a later segment would be): from its first keyframe.
    let half = recording(&inst, "half.mcap");
    rewrite_without(&file, &half, |topic, tick| {
        if topic.starts_with("/keyframe/") {
            tick < 6000
        } else {
            tick <= 6000 && !topic.starts_with("/events/") && topic != "/gaps"
        }
    });
    let (o, doc) = replay_args_json(&[&half.display().to_string()]);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["spans"][0]["start"], "keyframe at tick 6000", "{doc}");
    assert_eq!(doc["covered_ticks"], 2999, "{doc}");

    // Both parts given one by one (in any order) or as a directory replay as one.
    let dir = inst.dir.join("parts");
    std::fs::create_dir_all(&dir).unwrap();
    let first = dir.join("kf-0001.mcap");
    rewrite_without(&file, &first, |topic, tick| {
        !topic.starts_with("/events/") && topic != "/gaps" && tick > 6000
            || topic.starts_with("/keyframe/") && tick >= 6000
    });
    std::fs::copy(&half, dir.join("kf-0002.mcap")).unwrap();
    let (o, doc) = replay_args_json(&[&dir.display().to_string()]);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["covered_ticks"], 9000, "{doc}");
    let (o, doc) = replay_args_json(&[
        &dir.join("kf-0002.mcap").display().to_string(),
        &first.display().to_string(),
    ]);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["covered_ticks"], 9000, "{doc}");
}

#[test]
fn a_real_time_run_rotated_into_segments_replays_each_segment_and_the_series_identically() {
    let _serial = serial();
    let inst = Instance::new("rec-series");
    // Keyframes every 0.5 s, a segment every 2.5 s of an 8 s real-time drive: segments
    // [0, 2500), [2500, 5000), [5000, 7500), [7500, 8000). Every 250th command 2.5 ms late
    // (misses in every segment) and a law swap inside the second.
    let loop_config = keyframes_every(&inst, "0.5");
    let dir = inst.dir.join("series");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("drive.mcap");
    let out = inst.out();
    let mut run = Running::from_command(
        Command::new(env!("CARGO_BIN_EXE_skyloop"))
            .args(["run", "--instance", &inst.name, "--out", &out])
            .args(["--scenario", "sine", "--duration", "8"])
            .args(["--loop-config", &loop_config])
            .args(["--inject-delay-us", "2500", "--inject-every", "250"])
            .args(["--max-miss-ratio", "1"])
            .args(["--record", &file.display().to_string()])
            .args(["--record-split-every", "2.5"]),
    );
    wait_for_commands(&inst.name, 2700);
    let swapped_at = swap(&inst.name, "passive");
    assert!(
        run.wait().success(),
        "the run failed: {}",
        inst.dir.display()
    );
    assert!(
        (2500..5000).contains(&swapped_at),
        "the swap took over at tick {swapped_at}, not in the second segment"
    );
    let run_doc = inst.run_json();
    assert_eq!(run_doc["recording"]["state"], "finished", "{run_doc}");
    let misses = run_doc["misses"].as_u64().unwrap();

    let mut segments: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    segments.sort();
    let names: Vec<String> = segments
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "drive-0001.mcap",
            "drive-0002.mcap",
            "drive-0003.mcap",
            "drive-0004.mcap"
        ],
        "cut by ticks at 2500, 5000, 7500"
    );

    // Each segment alone: identical over its ticks, the later ones from the keyframe
    // they start with.
    let mut covered = 0;
    for (i, segment) in segments.iter().enumerate() {
        let (o, doc) = replay_json(segment);
        assert!(o.status.success(), "{}: {}\n{doc}", names[i], stderr(&o));
        assert_eq!(doc["outcome"], "identical", "{}: {doc}", names[i]);
        let first = (i as u64) * 2500;
        if i > 0 {
            assert_eq!(
                doc["spans"][0]["start"],
                format!("keyframe at tick {first}"),
                "{}: {doc}",
                names[i]
            );
        }
        assert!(doc["recorded_misses"].as_u64().unwrap() > 0, "{doc}");
        assert_eq!(doc["swaps"], u64::from(i == 1), "{}: {doc}", names[i]);
        covered += doc["covered_ticks"].as_u64().unwrap();
    }
    // The series (the directory): one replay across the cuts, every tick.
    let (o, doc) = replay_json(&dir);
    assert!(o.status.success(), "{}\n{doc}", stderr(&o));
    assert_eq!(doc["outcome"], "identical", "{doc}");
    assert_eq!(doc["covered_ticks"], 8000, "{doc}");
    assert_eq!(doc["spans"].as_array().unwrap().len(), 1, "{doc}");
    assert_eq!(doc["swaps"], 1, "{doc}");
    assert_eq!(doc["recorded_misses"], misses, "{doc}");
    // A later segment's first tick is its keyframe's context, not replayed on its own.
    assert_eq!(covered, 8000 - 3, "the segments alone");
}
