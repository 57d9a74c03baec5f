//! What a panicking law step costs the thread that steps it, under each `RUST_BACKTRACE`
//! setting. The plugin's own std has its own panic hook; std's default one builds a
//! backtrace and prints it, which is what stalled the loop thread for tens of
//! milliseconds. Each measurement runs in a child process (this test binary again, with
//! the variable set in its environment and its stderr captured), so that the setting and
//! the plugin's hook are those of a fresh process.
//!
//! - `a_panic_under_rust_backtrace_full_is_quiet_and_allocates_only_its_payload`: the
//!   deterministic test — a few plugin allocations per panic, not a backtrace's
//!   hundreds, and nothing on stderr.
//! - `bench_panic_cost` (ignored; `cargo test -p skyloop-law-abi --test it --
//!   --ignored quiet_panic::bench_panic_cost --nocapture`): prints the wall and CPU time of a
//!   panicking step, its plugin allocations and the bytes written to stderr, for
//!   `RUST_BACKTRACE` unset, `1` and `full`. It asserts nothing about time.

use crate::common;

use common::*;
use skyloop_law_abi::{LawInput, PluginLibrary, StepFault};
use skyloop_shared_types::state::VehicleState;
use std::process::Command;
use std::time::Instant;

/// Set in a child's environment: the child tests run only when it is present.
const CHILD: &str = "SKYLOOP_QUIET_PANIC_CHILD";

/// One child's measurements of its panicking steps.
#[derive(Debug)]
struct ChildReport {
    /// Panicking steps measured (after the first).
    steps: usize,
    /// Wall time of the first panicking step, µs.
    first_wall_us: f64,
    /// Wall time of the later ones, µs, sorted.
    wall_us: Vec<f64>,
    /// Their CPU time, µs, sorted.
    cpu_us: Vec<f64>,
    /// Plugin allocations of the first panicking step.
    first_allocations: u64,
    /// Largest number of plugin allocations one of the later ones made.
    max_allocations: u64,
    /// The fault message of the last step.
    message: String,
    /// Bytes the child wrote to stderr.
    stderr: String,
}

/// Runs the child test `name` with `RUST_BACKTRACE` set to `backtrace` (or removed) and
/// parses what it printed.
fn run_child(name: &str, backtrace: Option<&str>) -> ChildReport {
    let mut command = Command::new(std::env::current_exe().unwrap());
    command
        .args([
            "--exact",
            name,
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD, "1");
    match backtrace {
        Some(value) => command.env("RUST_BACKTRACE", value),
        None => command.env_remove("RUST_BACKTRACE"),
    };
    let output = command.output().expect("run the child test");
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "child failed:\n{stdout}\n{stderr}");
    let field = |key: &str| -> String {
        let prefix = format!("{key}=");
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(&prefix))
            .unwrap_or_else(|| panic!("no {key} in:\n{stdout}"))
            .to_string()
    };
    let list = |key: &str| -> Vec<f64> {
        let mut v: Vec<f64> = field(key)
            .split(',')
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().unwrap())
            .collect();
        v.sort_by(f64::total_cmp);
        v
    };
    ChildReport {
        steps: field("steps").parse().unwrap(),
        first_wall_us: field("first_wall_us").parse().unwrap(),
        wall_us: list("wall_us"),
        cpu_us: list("cpu_us"),
        first_allocations: field("first_allocations").parse().unwrap(),
        max_allocations: field("max_allocations").parse().unwrap(),
        message: field("message"),
        stderr,
    }
}

/// In the child: steps a panicking `faulty` instance `steps + 1` times and prints the
/// measurements as `key=value` lines.
/// CPU time of the calling thread, ns (what the step cost without its preemption).
fn thread_cpu_ns() -> u64 {
    use nix::time::{clock_gettime, ClockId};
    let t = clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID).expect("the thread's CPU clock");
    t.tv_sec() as u64 * 1_000_000_000 + t.tv_nsec() as u64
}

fn measure_panics(steps: usize) {
    let dir = TempDir::with_plugins(&[FAULTY]);
    let library = PluginLibrary::open("faulty", &dir.policy()).unwrap();
    let mut law = library
        .instantiate(&vehicle_ron(), "(fault: Panic)", "p")
        .unwrap();
    let input = LawInput::new(0, 0.0, &VehicleState::AT_REST);
    let mut wall_us = Vec::with_capacity(steps + 1);
    let mut cpu_us = Vec::with_capacity(steps + 1);
    let mut allocations = Vec::with_capacity(steps + 1);
    let mut message = String::new();
    for _ in 0..=steps {
        let allocations_before = library.allocations();
        let (wall_before, cpu_before) = (Instant::now(), thread_cpu_ns());
        let result = law.step(&input);
        let (wall_after, cpu_after) = (Instant::now(), thread_cpu_ns());
        allocations.push(library.allocations() - allocations_before);
        wall_us.push((wall_after - wall_before).as_secs_f64() * 1e6);
        cpu_us.push((cpu_after - cpu_before) as f64 / 1e3);
        match result {
            Err(StepFault::Panic(m)) => message = m.as_str().to_string(),
            other => panic!("expected a panic, got {other:?}"),
        }
    }
    let joined = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.2}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    // A line of its own: libtest has printed `test <name> ... ` without a newline.
    println!();
    println!("steps={steps}");
    println!("first_wall_us={:.2}", wall_us[0]);
    println!("wall_us={}", joined(&wall_us[1..]));
    println!("cpu_us={}", joined(&cpu_us[1..]));
    println!("first_allocations={}", allocations[0]);
    let later = allocations[1..].iter().max().copied().unwrap_or(0);
    println!("max_allocations={later}");
    println!("message={message}");
}

#[test]
#[ignore = "a child of the tests in this file"]
fn child_three_panics() {
    if std::env::var_os(CHILD).is_some() {
        measure_panics(3);
    }
}

#[test]
#[ignore = "a child of bench_panic_cost"]
fn child_bench_panics() {
    if std::env::var_os(CHILD).is_some() {
        measure_panics(50);
    }
}

/// A panic's own allocations: its payload (a literal: one box) and the unwinder's
/// exception object; a backtrace makes 10⁵ on the first panic.
const PANIC_ALLOCATIONS_AT_MOST: u64 = 4;

#[test]
fn a_panic_under_rust_backtrace_full_is_quiet_and_allocates_only_its_payload() {
    let r = run_child("quiet_panic::child_three_panics", Some("full"));
    assert_eq!(r.stderr, "", "the plugin wrote to stderr");
    assert!(
        r.first_allocations <= PANIC_ALLOCATIONS_AT_MOST
            && r.max_allocations <= PANIC_ALLOCATIONS_AT_MOST,
        "allocations per panic: first {}, later at most {}",
        r.first_allocations,
        r.max_allocations
    );
    assert_faulty_panic_message(&r.message);
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[test]
#[ignore = "a benchmark: prints numbers, asserts nothing about time"]
fn bench_panic_cost() {
    println!(
        "{:<22} {:>10} {:>10} {:>10} {:>10} {:>10} {:>14} {:>14}",
        "RUST_BACKTRACE",
        "first µs",
        "p50 µs",
        "p99 µs",
        "max µs",
        "cpu p50 µs",
        "allocs 1st/max",
        "stderr B/panic"
    );
    let mut messages = Vec::new();
    for setting in [None, Some("1"), Some("full")] {
        let r = run_child("quiet_panic::child_bench_panics", setting);
        messages.push(r.message.clone());
        println!(
            "{:<22} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>14} {:>14}",
            setting.unwrap_or("(unset)"),
            r.first_wall_us,
            percentile(&r.wall_us, 0.5),
            percentile(&r.wall_us, 0.99),
            percentile(&r.wall_us, 1.0),
            percentile(&r.cpu_us, 0.5),
            format!("{}/{}", r.first_allocations, r.max_allocations),
            r.stderr.len() / (r.steps + 1)
        );
    }
    println!("fault messages: {messages:?}");
}
