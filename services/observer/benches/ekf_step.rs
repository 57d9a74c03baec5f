//! The cost of one EKF step (prediction, update, checks) on the measurements of a real
//! closed-loop run (ISO 8608 class C and the bump, recorded once in process under
//! skyhook-nonlinear fed by the EKF), as `skyloop bench observer` measures it but
//! inside the observer crate, so that the filter can be measured without building the
//! CLI. Prints p50, p99, p99.9 and max per scenario and the ratio of p99 to issue 16's
//! aim (EKF ≤ 40 µs), of the wall-clock time and of the thread's CPU time (the step's
//! cost without the time it was preempted, the steadier of the two on a shared machine).
//! Asserts nothing: these machines are shared and noisy.
//!
//! `cargo bench -p skyloop-observer --bench ekf_step [-- SECONDS [CPU [WIDTH]]]`: SECONDS
//! of simulated measurements per scenario (20 by default), pinned to CPU if given, the
//! filter's arithmetic at WIDTH (`baseline` or `avx2`; by default the widest the CPU
//! has, as the filter chooses).

use skyloop_model::width::Width;
use skyloop_model::VehicleModel;
use skyloop_observer::recorded::{closed_loop_measurements, percentile_us};
use skyloop_observer::Estimator;
use skyloop_runtime::clock::{now_ns, thread_cpu_ns};
use skyloop_runtime::realtime::RealtimeSettings;
use skyloop_shared_types::config::{embedded, ObserverConfig, ObserverKind, SensorConfig};
use skyloop_shared_types::messages::Measurement;

/// Issue 16's aim for the EKF's p99.
const AIM_US: f64 = 40.0;

/// The measurements of `scenario` (`seconds` long) run under skyhook-nonlinear fed by
/// the EKF.
fn record(
    model: &VehicleModel,
    sensor_config: &SensorConfig,
    config: &ObserverConfig,
    scenario: &str,
    seconds: f64,
) -> Vec<Measurement> {
    let mut s = embedded::scenario(scenario).expect("embedded scenario");
    s.duration_s = seconds;
    let mut sensors = skyloop_model::sensors::Sensors::new(sensor_config, model).expect("sensors");
    let estimator = Estimator::new(model, sensor_config, config).expect("estimator");
    closed_loop_measurements(model, &s, &mut sensors, estimator)
}

fn main() {
    // `cargo bench` passes `--bench` to a harness-less bench: skip flags.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let seconds: f64 = args.first().map_or(20.0, |a| a.parse().expect("SECONDS"));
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
    let width = match args.get(2).map(String::as_str) {
        None => Width::detected(),
        Some("baseline") => Width::Baseline,
        Some("avx2") => {
            assert!(Width::Avx2.runs_here(), "this CPU has no AVX2");
            Width::Avx2
        }
        Some(other) => panic!("WIDTH is baseline or avx2, not {other}"),
    };
    let model = VehicleModel::new(&embedded::vehicle()).expect("vehicle");
    let sensor_config = embedded::sensors_or_file(None).expect("sensors");
    let mut config = embedded::observer_or_file(None).expect("observer");
    config.kind = ObserverKind::Ekf;
    println!(
        "EKF step cost on recorded closed-loop measurements ({seconds} s per scenario, {} arithmetic)",
        width.name()
    );
    println!(
        "{:<10} {:<5} {:>8} {:>9} {:>9} {:>10} {:>9} {:>8} {:>10}",
        "scenario",
        "clock",
        "steps",
        "p50 µs",
        "p99 µs",
        "p99.9 µs",
        "max µs",
        "aim µs",
        "p99 / aim"
    );
    for scenario in ["iso8608", "bump"] {
        let stream = record(&model, &sensor_config, &config, scenario, seconds);
        let mut estimator = Estimator::new(&model, &sensor_config, &config).expect("estimator");
        if let Estimator::Ekf(ekf) = &mut estimator {
            ekf.set_width(width);
        }
        let mut wall_ns = Vec::with_capacity(stream.len());
        let mut cpu_ns = Vec::with_capacity(stream.len());
        let mut sink = 0.0;
        for m in &stream {
            let c0 = thread_cpu_ns();
            let t0 = now_ns();
            let out = estimator.step(m);
            let t1 = now_ns();
            let c1 = thread_cpu_ns();
            sink += out.state.velocity[0];
            wall_ns.push(t1 - t0);
            cpu_ns.push(c1 - c0);
        }
        std::hint::black_box(sink);
        for (clock, mut ns) in [("wall", wall_ns), ("cpu", cpu_ns)] {
            ns.sort_unstable();
            let p99 = percentile_us(&ns, 0.99);
            println!(
                "{:<10} {:<5} {:>8} {:>9.2} {:>9.2} {:>10.2} {:>9.1} {:>8.0} {:>10.2}",
                scenario,
                clock,
                ns.len(),
                percentile_us(&ns, 0.5),
                p99,
                percentile_us(&ns, 0.999),
                *ns.last().unwrap_or(&0) as f64 / 1e3,
                AIM_US,
                p99 / AIM_US,
            );
        }
    }
}
