//! What a controller keyframe costs the loop thread at a keyframe tick (after the tick's
//! command was sent): [`keyframe::capture`] of a runner whose running law is a stateless
//! plugin (skyhook-nonlinear), a stateful plugin (the `faulty` fixture, 8 bytes of
//! state) or an FMU law (the C fixture FMU, FMI 2.0 and 3.0: Get, SerializedSize,
//! Serialize and Free of the FMU state, which allocate inside the FMU), each with a warm
//! previous law; then the whole publication of the stateless case through the keyframe
//! service (loan, zero ≈ 150 kB, capture in place, send). Prints p50, p99 and max in ns
//! per snapshot. Asserts nothing: these machines are shared and noisy.
//!
//! `cargo build --profile test -p skyloop-law-skyhook-nonlinear -p skyloop-law-passive \
//!  -p skyloop-law-faulty && cargo bench --profile test -p skyloop-controller --bench
//! keyframe_capture [-- SNAPSHOTS]` (2000 by default). The FMU rows need a C compiler and
//! FMPy's FMI headers (scripts/install-fmpy.sh); without them they are skipped, saying so.

#[path = "../tests/it/common/mod.rs"]
mod common;

use common::{config_for, input, loader, PluginDir};
use skyloop_controller::keyframe;
use skyloop_controller::swap_channels;
use skyloop_controller::LawRunner;
use skyloop_law_abi::host::clock_ns;
use skyloop_runtime::controller_keyframes::ControllerKeyframePublisher;
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_shared_types::config::ControllerConfig;
use skyloop_shared_types::messages::ControllerKeyframe;
use skyloop_test_support::fmu_fixture::{self, FmiVersion, Variant};
use std::os::unix::fs::PermissionsExt;

fn now() -> u64 {
    clock_ns(nix::time::ClockId::CLOCK_MONOTONIC)
}

/// A runner with `running` taking over from `warm` at tick 10, stepped to tick 100.
fn runner(config: &ControllerConfig, warm: &str, running: &str) -> LawRunner {
    let loader = loader(config);
    let first = loader.prepare(warm, "", "", 1, &[]).unwrap().law;
    let (mut manager, realtime) = swap_channels::open(64);
    let mut runner = LawRunner::new(
        realtime,
        first,
        1.0,
        config.fallback,
        loader.limits(),
        &config.swap,
    );
    for k in 0..100 {
        if k == 10 {
            let law = loader.prepare(running, "", "", 2, &[input(9)]).unwrap().law;
            assert!(manager.offer(law).is_none());
        }
        runner.step(&input(k));
        while manager.next_retired().is_some() {}
        while manager.next_event().is_some() {}
    }
    runner
}

/// p50, p99 and max of `times`, ns.
fn print_row(label: &str, mut times: Vec<u64>) {
    times.sort_unstable();
    let q = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    println!(
        "{label:<44} p50 {:>9} ns   p99 {:>9} ns   max {:>9} ns",
        q(0.5),
        q(0.99),
        times[times.len() - 1]
    );
}

fn measure_capture(label: &str, runner: &mut LawRunner, snapshots: usize) {
    let mut kf = Box::new(ControllerKeyframe::EMPTY);
    let mut times = Vec::with_capacity(snapshots);
    for i in 0..snapshots {
        let start = now();
        keyframe::capture(runner, 100 + i as u64, &mut kf);
        times.push(now() - start);
    }
    print_row(label, times);
}

fn main() {
    let snapshots: usize = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .map(|a| a.parse().expect("SNAPSHOTS: a number"))
        .unwrap_or(2000);
    let dir = PluginDir::with(&["passive", "skyhook-nonlinear", "faulty"]);
    let config = config_for(&dir.path);
    println!(
        "keyframe capture, {snapshots} snapshots each (ControllerKeyframe: {} bytes)",
        std::mem::size_of::<ControllerKeyframe>()
    );
    let mut stateless = runner(&config, "passive", "skyhook-nonlinear");
    measure_capture(
        "capture: stateless plugin (+ warm passive)",
        &mut stateless,
        snapshots,
    );
    let mut stateful = runner(&config, "passive", "faulty");
    measure_capture(
        "capture: stateful plugin, 8 B (+ warm)",
        &mut stateful,
        snapshots,
    );
    for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
        match fmu_fixture::build_c_law_fmu(&dir.path, version, &Variant::default()) {
            Ok(fmu) => {
                std::fs::set_permissions(&fmu, std::fs::Permissions::from_mode(0o644)).unwrap();
                let mut fmu_runner = runner(&config, "passive", &fmu.display().to_string());
                measure_capture(
                    &format!("capture: FMU law, {version:?}, serialised (+ warm)"),
                    &mut fmu_runner,
                    snapshots,
                );
            }
            Err(e) => println!("capture: FMU law, {version:?}: {e}"),
        }
    }
    let instance = format!("kfbench{}", std::process::id());
    {
        let ipc = Ipc::new(&instance, "bench-controller").unwrap();
        let publisher = ControllerKeyframePublisher::open(&ipc).unwrap();
        let mut times = Vec::with_capacity(snapshots);
        for i in 0..snapshots {
            let start = now();
            publisher
                .publish_with(|k| keyframe::capture(&mut stateless, i as u64, k))
                .unwrap();
            times.push(now() - start);
        }
        print_row("publish: loan + zero + capture + send", times);
    }
    remove_instance_leftovers(&instance).unwrap();
}
