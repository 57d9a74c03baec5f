//! The service events with the real processes (for the flight recorder): each service
//! publishes one start event on its own topic whose configurations parse back into what
//! it loaded (after the command line's overrides), and the controller's law manager
//! publishes its law history — the start, an accepted swap with the parameter file's
//! text, a refused swap — on `events/laws`. Every reader here joins after the events
//! were published: the writers' periodic refresh hands it the topics' history.

use crate::common;

use common::{skyloop, text, wait_for_commands, Instance, Running};
use skyloop_runtime::ports::{Ipc, Receiver};
use skyloop_shared_types::config::{
    embedded, ControllerConfig, LoopConfig, ObserverConfig, ObserverKind, ScenarioConfig,
    SensorConfig, VehicleConfig,
};
use skyloop_shared_types::messages::{
    EventSource, LawTookOverInfo, ServiceEvent, ServiceEventKind, StartedInfo, TakeOverCause,
    Topic, NO_TICK,
};
use std::time::{Duration, Instant};

/// The events on `source`'s topic, waiting (bounded) until there are `n` of them.
fn events(ipc: &Ipc, source: EventSource, n: usize) -> Vec<ServiceEvent> {
    let rx: Receiver<ServiceEvent> = ipc.receiver(Topic::Events(source)).unwrap();
    let start = Instant::now();
    let mut got = Vec::new();
    while got.len() < n {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "{} of {n} events on {} within 10 s",
            got.len(),
            source.name()
        );
        let _ = rx.wait(Duration::from_millis(100));
        while let Some(e) = rx.try_receive().unwrap() {
            got.push(e);
        }
    }
    got
}

fn started(ipc: &Ipc, source: EventSource) -> StartedInfo {
    let got = events(ipc, source, 1);
    assert_eq!(got.len(), 1, "one start event of {}", source.name());
    let e = &got[0];
    assert_eq!(
        (e.kind, e.tick, e.sequence),
        (ServiceEventKind::Started, NO_TICK, 0)
    );
    serde_json::from_str(e.text.as_str().unwrap()).unwrap()
}

fn config<T: serde::de::DeserializeOwned>(info: &StartedInfo, name: &str) -> T {
    let text = info
        .configs
        .get(name)
        .unwrap_or_else(|| panic!("{}: no `{name}` in {:?}", info.service, info.configs));
    ron::from_str(text).unwrap_or_else(|e| panic!("{}: `{name}` does not parse: {e}", info.service))
}

fn keys(info: &StartedInfo) -> Vec<&str> {
    info.configs.keys().map(String::as_str).collect()
}

#[test]
fn each_service_publishes_its_start_with_the_configurations_it_runs() {
    let inst = Instance::new("evstart");
    let name = inst.name.as_str();
    let _observer = Running::spawn(
        "skyloop-observer",
        &["--instance", name, "--observer", "fixed"],
    );
    let _controller = Running::spawn(
        "skyloop-controller",
        &[
            "--instance",
            name,
            "--inject-delay-us",
            "1",
            "--inject-every",
            "100000",
        ],
    );
    let _plant = Running::spawn(
        "skyloop-plant",
        &[
            "--instance",
            name,
            "--duration",
            "40",
            "--speed",
            "12.5",
            "--max-miss-ratio",
            "1",
        ],
    );
    wait_for_commands(name, 10);
    let ipc = Ipc::new(name, "test-events").unwrap();
    let mut loop_config: LoopConfig = embedded::loop_or_file(None).unwrap();
    loop_config.instance = name.to_string();
    let vehicle = embedded::vehicle();
    let version = env!("CARGO_PKG_VERSION");

    let plant = started(&ipc, EventSource::Plant);
    assert_eq!(
        (plant.service.as_str(), plant.version.as_str()),
        ("plant", version)
    );
    assert_eq!(keys(&plant), ["loop", "scenario", "sensors", "vehicle"]);
    let mut scenario: ScenarioConfig = embedded::scenario("bump").unwrap();
    scenario.apply_overrides(Some(12.5), Some(40.0)).unwrap();
    assert_eq!(config::<ScenarioConfig>(&plant, "scenario"), scenario);
    assert_eq!(config::<VehicleConfig>(&plant, "vehicle"), vehicle);
    assert_eq!(config::<LoopConfig>(&plant, "loop"), loop_config);
    assert_eq!(
        config::<SensorConfig>(&plant, "sensors"),
        embedded::sensors_or_file(None).unwrap()
    );
    assert_eq!(plant.options["speed"], "12.5");
    assert_eq!(plant.options["clock"], "real-time");

    let observer = started(&ipc, EventSource::Observer);
    assert_eq!(observer.service, "observer");
    assert_eq!(keys(&observer), ["loop", "observer", "sensors", "vehicle"]);
    let mut observer_config = embedded::observer_or_file(None).unwrap();
    observer_config.kind = ObserverKind::Fixed;
    assert_eq!(
        config::<ObserverConfig>(&observer, "observer"),
        observer_config,
        "after --observer"
    );
    assert_eq!(config::<VehicleConfig>(&observer, "vehicle"), vehicle);
    assert_eq!(config::<LoopConfig>(&observer, "loop"), loop_config);

    let controller = started(&ipc, EventSource::Controller);
    assert_eq!(controller.service, "controller");
    assert_eq!(keys(&controller), ["controller", "loop", "vehicle"]);
    assert_eq!(
        config::<ControllerConfig>(&controller, "controller"),
        embedded::controller_or_file(None).unwrap()
    );
    assert_eq!(config::<VehicleConfig>(&controller, "vehicle"), vehicle);
    assert_eq!(config::<LoopConfig>(&controller, "loop"), loop_config);
    assert_eq!(controller.options["inject_delay_us"], "1");
    assert_eq!(controller.options["inject_every"], "100000");
}

fn took_over(e: &ServiceEvent) -> LawTookOverInfo {
    assert_eq!(e.kind, ServiceEventKind::LawTookOver, "{e:?}");
    serde_json::from_str(e.text.as_str().unwrap()).unwrap()
}

#[test]
fn the_law_manager_publishes_the_start_each_swap_with_its_params_and_each_refusal() {
    let inst = Instance::new("evlaws");
    let name = inst.name.as_str();
    let start_params = inst.dir.join("start.ron");
    std::fs::write(&start_params, "(current_a: 0.2)\n").unwrap();
    let swap_params = inst.dir.join("swap.ron");
    let swap_text = "// swapped in\n(zeta_heave: Some(0.3))\n";
    std::fs::write(&swap_params, swap_text).unwrap();
    let _observer = Running::spawn(
        "skyloop-observer",
        &["--instance", name, "--observer", "truth"],
    );
    let start_params_arg = start_params.display().to_string();
    let _controller = Running::spawn(
        "skyloop-controller",
        &[
            "--instance",
            name,
            "--law",
            "passive",
            "--law-params",
            &start_params_arg,
        ],
    );
    let _plant = Running::spawn(
        "skyloop-plant",
        &[
            "--instance",
            name,
            "--duration",
            "40",
            "--max-miss-ratio",
            "1",
        ],
    );
    wait_for_commands(name, 10);
    let swap_params_arg = swap_params.display().to_string();
    let o = skyloop(&[
        "law",
        "swap",
        "--instance",
        name,
        "--law",
        "skyhook-linear",
        "--params",
        &swap_params_arg,
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let tick: u64 = out
        .rsplit("tick ")
        .next()
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("no tick in `{out}`"));
    let o = skyloop(&["law", "swap", "--instance", name, "--law", "no-such-law"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));

    let ipc = Ipc::new(name, "test-events").unwrap();
    let got = events(&ipc, EventSource::Laws, 3);
    assert_eq!(got.len(), 3, "{got:?}");
    let sequences: Vec<u64> = got.iter().map(|e| e.sequence).collect();
    assert_eq!(sequences, [0, 1, 2]);

    let start = &got[0];
    let info = took_over(start);
    assert_eq!((start.cause, start.tick), (TakeOverCause::Start, 0));
    assert_eq!(start.law.as_str().unwrap(), "passive");
    assert_eq!(start.from_law.as_str().unwrap(), "");
    assert_eq!(start.generation, 1);
    assert_eq!(info.params_ron, "(current_a: 0.2)\n");
    assert_eq!(info.params_origin, start_params_arg);
    assert!(info.plugin.unwrap().ends_with("libskyloop_law_passive.so"));
    assert_eq!(info.sha256.map(|s| s.len()), Some(64));

    let swap = &got[1];
    let info = took_over(swap);
    assert_eq!((swap.cause, swap.tick), (TakeOverCause::Swap, tick));
    assert_eq!(swap.law.as_str().unwrap(), "skyhook-linear");
    assert_eq!(swap.from_law.as_str().unwrap(), "passive");
    assert_eq!(swap.generation, 2);
    assert_eq!(info.params_ron, swap_text, "the file's content, as sent");
    assert_eq!(info.params_origin, swap_params_arg);
    assert!(info.shadow_estimates > 0);

    let refused = &got[2];
    assert_eq!(refused.kind, ServiceEventKind::LawRefused);
    assert_eq!(refused.law.as_str().unwrap(), "no-such-law");
    assert!(refused.tick >= tick && refused.tick != NO_TICK);
    let reason = refused.text.as_str().unwrap();
    assert!(reason.contains("libskyloop_law_no_such_law.so"), "{reason}");
}
