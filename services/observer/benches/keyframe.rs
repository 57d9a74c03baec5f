//! The cost of the observer's keyframes, as its loop thread pays it at a keyframe tick
//! after the estimate was sent: the snapshot alone (`Estimator::keyframe` into memory of
//! its own) and the snapshot written in place into a loaned iceoryx2 sample and published
//! to one reader (`KeyframeOutput`'s path: loan, zero, fill, stamp, send), per
//! estimator, with each estimator in the state of a closed-loop bump run; and, for the
//! replay, the cost of a restore. Prints p50, p99 and max in ns of the wall clock and of
//! the thread's CPU time. Asserts no timing: these machines are shared and noisy.
//!
//! `cargo bench -p skyloop-observer --bench keyframe [-- REPEATS [CPU]]`: REPEATS
//! snapshots of each kind (2000 by default), pinned to CPU if given.

use skyloop_model::VehicleModel;
use skyloop_observer::keyframes::OBSERVER_KEYFRAMES;
use skyloop_observer::recorded::closed_loop_measurements;
use skyloop_observer::Estimator;
use skyloop_runtime::clock::{now_ns, thread_cpu_ns};
use skyloop_runtime::keyframes::{open_keyframe_publisher, open_keyframe_subscriber};
use skyloop_runtime::ports::{remove_instance_leftovers, Ipc};
use skyloop_runtime::realtime::RealtimeSettings;
use skyloop_shared_types::config::{embedded, ObserverKind};
use skyloop_shared_types::messages::ObserverKeyframe;

/// p50, p99 and max of `ns`, in ns.
fn summary(mut ns: Vec<u64>) -> (u64, u64, u64) {
    ns.sort_unstable();
    let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.99), *ns.last().unwrap_or(&0))
}

/// Wall and CPU ns of each of `repeats` calls of `f` (given the call's index).
fn timed(repeats: usize, mut f: impl FnMut(u64)) -> (Vec<u64>, Vec<u64>) {
    let mut wall = Vec::with_capacity(repeats);
    let mut cpu = Vec::with_capacity(repeats);
    for i in 0..repeats {
        let c0 = thread_cpu_ns();
        let t0 = now_ns();
        f(i as u64);
        let t1 = now_ns();
        let c1 = thread_cpu_ns();
        wall.push(t1 - t0);
        cpu.push(c1 - c0);
    }
    (wall, cpu)
}

fn print_row(observer: &str, what: &str, (wall, cpu): (Vec<u64>, Vec<u64>)) {
    for (clock, ns) in [("wall", wall), ("cpu", cpu)] {
        let n = ns.len();
        let (p50, p99, max) = summary(ns);
        println!("{observer:<6} {what:<22} {clock:<5} {n:>6} {p50:>9} {p99:>9} {max:>9}");
    }
}

fn main() {
    // `cargo bench` passes `--bench` to a harness-less bench: skip flags.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let repeats: usize = args.first().map_or(2000, |a| a.parse().expect("REPEATS"));
    if let Some(cpu) = args.get(1).map(|a| a.parse::<usize>().expect("CPU")) {
        let outcome = skyloop_runtime::realtime::apply(&RealtimeSettings {
            cpu: Some(cpu),
            ..RealtimeSettings::default()
        });
        match outcome.pinned_cpu {
            Some(cpu) => println!("pinned to CPU {cpu}"),
            None => println!("warning: {}; running unpinned", outcome.warnings.join("; ")),
        }
    }
    let model = VehicleModel::new(&embedded::vehicle()).expect("vehicle");
    let sensors = embedded::sensors_or_file(None).expect("sensors");
    let mut config = embedded::observer_or_file(None).expect("observer");
    config.kind = ObserverKind::Ekf;
    let mut scenario = embedded::scenario("bump").expect("bump");
    scenario.duration_s = 3.0;
    let mut plant_sensors = skyloop_model::sensors::Sensors::new(&sensors, &model).unwrap();
    let stream = closed_loop_measurements(
        &model,
        &scenario,
        &mut plant_sensors,
        Estimator::new(&model, &sensors, &config).expect("estimator"),
    );
    let instance = format!("kfbench{}", std::process::id());
    {
        let ipc = Ipc::new(&instance, "kf-bench-writer").expect("node");
        let reader = Ipc::new(&instance, "kf-bench-reader").expect("node");
        let publisher =
            open_keyframe_publisher::<ObserverKeyframe>(&ipc, OBSERVER_KEYFRAMES).expect("pub");
        let subscriber =
            open_keyframe_subscriber::<ObserverKeyframe>(&reader, OBSERVER_KEYFRAMES).expect("sub");
        println!(
            "observer keyframe cost ({} bytes), {repeats} each, ns",
            std::mem::size_of::<ObserverKeyframe>()
        );
        println!(
            "{:<6} {:<22} {:<5} {:>6} {:>9} {:>9} {:>9}",
            "kind", "what", "clock", "n", "p50", "p99", "max"
        );
        for kind in [ObserverKind::Ekf, ObserverKind::Fixed, ObserverKind::Truth] {
            config.kind = kind;
            let mut estimator = Estimator::new(&model, &sensors, &config).expect("estimator");
            for m in &stream {
                estimator.estimate(m, 0);
            }
            let tick = stream.last().map_or(0, |m| m.header.tick);
            let mut snapshot = Box::new(ObserverKeyframe::EMPTY);
            let copy = timed(repeats, |i| {
                estimator.keyframe(tick + i, &mut snapshot);
                std::hint::black_box(&snapshot);
            });
            print_row(kind.name(), "snapshot", copy);
            // The reader takes each keyframe between two timed publishes, as the
            // recorder does between two keyframe ticks.
            let mut publish = (Vec::with_capacity(repeats), Vec::with_capacity(repeats));
            for i in 0..repeats as u64 {
                let (wall, cpu) = timed(1, |_| {
                    publisher
                        .publish_with(|out| {
                            estimator.keyframe(tick + i, out);
                            out.publish_ns = now_ns();
                        })
                        .expect("published");
                });
                publish.0.extend(wall);
                publish.1.extend(cpu);
                let taken = subscriber.take_with(|k| k.tick).expect("received");
                assert_eq!(taken, Some(tick + i), "the reader got it");
            }
            print_row(kind.name(), "snapshot + publish", publish);
            let mut restored = Estimator::new(&model, &sensors, &config).expect("estimator");
            let restore = timed(repeats.min(500), |_| {
                restored.restore(&snapshot).expect("restored");
            });
            print_row(kind.name(), "restore (replay)", restore);
        }
    }
    let _ = remove_instance_leftovers(&instance);
}
