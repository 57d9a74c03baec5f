//! The ecosystem's own tools see an instance: the stock `iox2` CLI (crate iceoryx2-cli,
//! the iceoryx2 version skyloop links, installed by scripts/install-iox2-cli.sh), started
//! in a directory whose config/iceoryx2.toml is `skyloop show-config iceoryx2 --instance
//! I`, lists a running loop's services, describes one, measures its rate and subscribes to
//! it; in a directory without that file it sees none of them (an instance's files carry
//! its own prefix). Skipped, saying so, when iceoryx2-cli cannot be installed.

use crate::common::{skyloop, stderr, stdout, wait_for_commands, Instance, Running};
use serde_json::Value;
use skyloop_shared_types::messages::Measurement;
use skyloop_test_support::installer::installed_by;
use std::path::Path;
use std::process::Command;

/// Runs `iox2 ARGS -f JSON` in `dir` (iox2 finds its subcommands' binaries on PATH) and
/// parses what it printed: one JSON document, or the last of several (`hz` prints one a
/// second).
fn iox2_json(bin: &Path, dir: &Path, args: &[&str]) -> Value {
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new(bin.join("iox2"))
        .args(args)
        .args(["-f", "JSON"])
        .current_dir(dir)
        .env("PATH", path)
        .output()
        .expect("run iox2");
    assert!(
        o.status.success(),
        "iox2 {args:?}: {}{}",
        stdout(&o),
        stderr(&o)
    );
    let printed = stdout(&o);
    let documents: Result<Vec<Value>, _> = serde_json::Deserializer::from_str(&printed)
        .into_iter()
        .collect();
    match documents {
        Ok(mut documents) if !documents.is_empty() => documents.pop().unwrap(),
        other => panic!("iox2 {args:?} printed no JSON ({other:?}): {printed}"),
    }
}

/// The service names in `iox2 service list`'s JSON (`[{"PublishSubscribe": name}, …]`).
fn service_names(list: &Value, pattern: &str) -> Vec<String> {
    list.as_array()
        .expect("a list")
        .iter()
        .filter_map(|s| s.get(pattern).and_then(Value::as_str))
        .map(str::to_string)
        .collect()
}

#[test]
fn the_stock_iox2_cli_lists_describes_measures_and_subscribes_to_a_running_instance() {
    let bin = match installed_by("install-iox2-cli.sh") {
        Ok(bin) => bin,
        Err(why) => {
            eprintln!("SKIPPED: the stock iox2 CLI is not available: {why}");
            return;
        }
    };
    let inst = Instance::new("iox2-cli");
    let mut run = Running::spawn_skyloop(&[
        "run",
        "--instance",
        &inst.name,
        "--scenario",
        "iso8608",
        "--duration",
        "120",
        "--out",
        &inst.out(),
    ]);
    wait_for_commands(&inst.name, 200);

    let with_config = inst.dir.join("iox2");
    std::fs::create_dir_all(with_config.join("config")).unwrap();
    let o = skyloop(&["show-config", "iceoryx2", "--instance", &inst.name]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(with_config.join("config/iceoryx2.toml"), stdout(&o)).unwrap();
    let without_config = inst.dir.join("plain");
    std::fs::create_dir_all(&without_config).unwrap();

    let measurement = format!("{}/measurement", inst.name);
    // Commands flow before every service of the loop exists (the statistics publishers
    // open theirs on their own threads): ask again until all are listed, or 20 s.
    let expected: Vec<String> = ["measurement", "estimate", "command", "truth", "stats/plant"]
        .iter()
        .map(|leaf| format!("{}/{leaf}", inst.name))
        .collect();
    let asked = std::time::Instant::now();
    let list = loop {
        let list = iox2_json(&bin, &with_config, &["service", "list"]);
        let pubsub = service_names(&list, "PublishSubscribe");
        let missing: Vec<&String> = expected.iter().filter(|n| !pubsub.contains(n)).collect();
        if missing.is_empty() {
            break list;
        }
        assert!(
            asked.elapsed() < std::time::Duration::from_secs(20),
            "{missing:?} not in {list}"
        );
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    assert!(
        service_names(&list, "Event").contains(&format!("{measurement}/event")),
        "{list}"
    );
    assert!(
        service_names(&list, "RequestResponse").contains(&format!("{}/law-control", inst.name)),
        "{list}"
    );
    let plain = iox2_json(&bin, &without_config, &["service", "list"]);
    assert!(
        !plain.to_string().contains(&inst.name),
        "iox2 without the instance's config saw it: {plain}"
    );

    let details = iox2_json(&bin, &with_config, &["service", "details", &measurement]);
    let payload = &details["pattern"]["PublishSubscribe"]["message_type_details"]["payload"];
    assert_eq!(
        payload["type_name"].as_str(),
        Some("skyloop::Measurement::v2"), // its #[type_name] in shared-types
        "{details}"
    );
    assert_eq!(
        payload["size"].as_u64(),
        Some(std::mem::size_of::<Measurement>() as u64)
    );
    assert_eq!(
        details["pattern"]["PublishSubscribe"]["max_publishers"].as_u64(),
        Some(1),
        "{details}"
    );

    // iox2 received the loop's measurements (how fast is the loop's business, not the
    // test's: only that it counted messages and a rate from them).
    let hz = iox2_json(
        &bin,
        &with_config,
        &["service", "hz", &measurement, "-t", "2"],
    );
    assert!(hz["window"].as_u64().is_some_and(|n| n >= 2), "{hz}");
    assert!(
        hz["rate_hz"]
            .as_f64()
            .is_some_and(|r| r.is_finite() && r > 0.0),
        "{hz}"
    );

    let sample = iox2_json(
        &bin,
        &with_config,
        &[
            "service",
            "subscribe",
            &measurement,
            "-m",
            "1",
            "-t",
            "10000",
        ],
    );
    assert_eq!(
        sample["payload_len"].as_u64(),
        Some(std::mem::size_of::<Measurement>() as u64),
        "{sample}"
    );

    // Stopped early on purpose (exit 1): nothing iox2 did failed the loop.
    assert_eq!(run.interrupt().code(), Some(1));
    assert_eq!(
        inst.run_json()["outcome"],
        "interrupted",
        "{}",
        inst.run_json()
    );
}

#[test]
fn show_config_takes_an_instance_only_for_iceoryx2_and_names_a_bad_one() {
    let o = skyloop(&["show-config", "vehicle", "--instance", "x"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("only `show-config iceoryx2` is of an instance"),
        "{}",
        stderr(&o)
    );

    let o = skyloop(&["show-config", "iceoryx2", "--instance", "no/slash"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("invalid instance name `no/slash`"),
        "{}",
        stderr(&o)
    );

    let o = skyloop(&["show-config", "iceoryx2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("prefix = \"skyloop_skyloop_\""),
        "{}",
        stdout(&o)
    );
}
