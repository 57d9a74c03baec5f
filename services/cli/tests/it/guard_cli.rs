//! The `skyloop` binary keeps its exit-status contract at the edges (issue 12): a full
//! standard output is exit 1 with one error line, never a panic; a closed pipe ends
//! quietly with 0; a value out of range and an option the subcommand does not use are
//! usage errors (exit 2) naming the option; `show-config` lists every name it knows.

use crate::common;

use common::{bin_dir, skyloop, skyloop_in, stderr, stdout, Instance};
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// Runs `program` with `args`, its standard output `out`, its standard error captured.
fn run_with_stdout(program: &Path, args: &[&str], out: Stdio) -> Output {
    Command::new(program)
        .args(args)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(Stdio::piped())
        .output()
        .expect("run the binary")
}

fn skyloop_exe() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_skyloop"))
}

/// /dev/full: every write fails with ENOSPC.
fn dev_full() -> Stdio {
    std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("open /dev/full")
        .into()
}

/// The write end of a pipe whose read end is already closed: every write fails with
/// EPIPE. (std's pipe is close-on-exec, so no other test's child holds the read end.)
fn closed_pipe() -> Stdio {
    let (reader, writer) = std::io::pipe().expect("create a pipe");
    drop(reader);
    writer.into()
}

/// Checks that `o` is the one-line stdout error, exit status 1.
fn assert_stdout_full(o: &Output, what: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{what}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{what}: {err}");
    assert!(
        lines[0].starts_with("skyloop: error: cannot write to standard output: ")
            && lines[0].contains("No space left on device"),
        "{what}: {err}"
    );
}

/// Command lines that print (words; `INST` stands for the test's instance): embedded
/// text, clap's help and version, a simulation's summary, cleanup's report.
const PRINTING: [&str; 7] = [
    "show-config",
    "show-config budgets",
    "--help",
    "sim --help",
    "--version",
    "sim --scenario bump --duration 0.05 --digest",
    "cleanup --instance INST",
];

/// The words of `line`, `INST` replaced by `instance`.
fn words(line: &str, instance: &str) -> Vec<String> {
    line.split_whitespace()
        .map(|w| w.replace("INST", instance))
        .collect()
}

/// Runs `skyloop` with the words of `line` and standard output `out`.
fn skyloop_with_stdout(line: &str, inst: &Instance, out: Stdio) -> Output {
    let args = words(line, &inst.name);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run_with_stdout(skyloop_exe(), &args, out)
}

#[test]
fn a_full_standard_output_is_exit_1_with_one_line_and_no_panic() {
    let inst = Instance::new("devfull");
    let with_files = format!(
        "sim --scenario flat --duration 0.05 --out {}",
        inst.dir.join("sim").display()
    );
    for line in PRINTING.iter().copied().chain([with_files.as_str()]) {
        let o = skyloop_with_stdout(line, &inst, dev_full());
        assert_stdout_full(&o, line);
    }
}

#[test]
fn a_closed_pipe_ends_quietly_with_exit_0() {
    let inst = Instance::new("closedpipe");
    for line in PRINTING {
        let o = skyloop_with_stdout(line, &inst, closed_pipe());
        assert_eq!(o.status.code(), Some(0), "{line}: {}", stderr(&o));
        assert_eq!(stderr(&o), "", "{line}");
    }
}

#[test]
fn the_latency_binary_passes_a_full_standard_output_through() {
    let latency = bin_dir().join("skyloop-latency");
    if !latency.is_file() {
        println!(
            "skipped: {} is not built (cargo build --workspace --profile test)",
            latency.display()
        );
        return;
    }
    let o = run_with_stdout(&latency, &["--help"], dev_full());
    assert_stdout_full(&o, "skyloop-latency --help");
    let o = run_with_stdout(&latency, &["--help"], closed_pipe());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o), "");
}

/// Runs each command line of `cases` (words; `INST` stands for a unique instance) in a
/// scratch directory and checks that it is clap's usage error (exit 2, no panic, nothing
/// on stdout) with `expected` in its message; then that nothing was written.
fn assert_usage_errors(test: &str, cases: &[(&str, &[&str])]) {
    let inst = Instance::new(test);
    for (line, expected) in cases {
        let args = words(line, &inst.name);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = skyloop_in(&inst.dir, &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{line}: {err}");
        assert!(err.starts_with("error: "), "{line}: {err}");
        assert!(!err.contains("panicked"), "{line}: {err}");
        for e in *expected {
            assert!(err.contains(e), "{line}: should say {e}: {err}");
        }
        assert_eq!(stdout(&o), "", "{line}");
    }
    let made: Vec<_> = std::fs::read_dir(&inst.dir).unwrap().collect();
    assert!(
        made.is_empty(),
        "nothing runs, nothing is written: {made:?}"
    );
}

#[test]
fn a_value_out_of_range_is_a_usage_error_naming_the_option() {
    const SPEED: &[&str] = &["invalid value", "'--speed <M_PER_S>'"];
    const DURATION: &[&str] = &["invalid value", "'--duration <SECONDS>'"];
    const FREQUENCY: &[&str] = &["invalid value", "'--frequency <HZ>'"];
    const SECONDS: &[&str] = &["invalid value", "'--seconds <SECONDS>'"];
    const FIFO: &[&str] = &["invalid value", "'--fifo <PRIO>'"];
    assert_usage_errors(
        "ranges",
        &[
            ("sim --speed 0", SPEED),
            ("sim --speed 50.5", SPEED),
            ("sim --duration NaN", DURATION),
            ("sim --duration=-1", DURATION),
            ("sim --duration -1", DURATION),
            ("sim --duration inf", DURATION),
            ("sim --duration 3601", DURATION),
            ("sim --scenario sine --frequency 0", FREQUENCY),
            ("sim --scenario sine --frequency 101", FREQUENCY),
            ("estimate --duration 0", DURATION),
            ("run --instance INST --speed -12", SPEED),
            (
                "run --instance INST --inject-delay-us 0",
                &["'--inject-delay-us"],
            ),
            ("demo --instance INST --speed 0", SPEED),
            ("paper --jobs 0", &["invalid value", "'--jobs <JOBS>'"]),
            ("paper --frequencies 1", &["'--frequencies <FREQUENCIES>'"]),
            ("bench sim --seconds 0", SECONDS),
            ("bench sim --repeats 0", &["'--repeats <REPEATS>'"]),
            ("bench observer --seconds 0.5", SECONDS),
            ("bench accuracy --speed NaN", SPEED),
            (
                "bench accuracy --reference-substeps 0",
                &["'--reference-substeps"],
            ),
            ("bench latency --duration 0.5", DURATION),
            ("bench latency --fifo 100", FIFO),
            ("bench latency --fifo -1", FIFO),
            (
                "bench latency --release-spin-us 501",
                &["'--release-spin-us"],
            ),
            ("bench latency --poll-window-us 501", &["'--poll-window-us"]),
            (
                "bench latency --load 9",
                &["invalid value", "'--load <LOAD>'"],
            ),
            ("bench latency --floor-samples 0", &["'--floor-samples"]),
            ("bench latency --floor-period-us 0", &["'--floor-period-us"]),
            ("bench latency --swap-every-ms 0", &["'--swap-every-ms"]),
            (
                "bench latency --inject-delay-us 1 --inject-every 0",
                &["'--inject-every"],
            ),
            (
                "law status --instance INST --timeout-ms 0",
                &["'--timeout-ms"],
            ),
        ],
    );
}

#[test]
fn an_option_the_subcommand_does_not_use_is_a_usage_error() {
    const CONFIG: &str = "'--config <FILE>'";
    const SPEED: &str = "'--speed <M_PER_S>'";
    assert_usage_errors(
        "unused",
        &[
            ("--config x show-config", &[CONFIG, "'skyloop show-config'"]),
            (
                "--config x cleanup --instance INST",
                &[CONFIG, "'skyloop cleanup'"],
            ),
            (
                "cleanup --instance INST --config x",
                &[CONFIG, "'skyloop cleanup'"],
            ),
            (
                "law swap --instance INST --law passive --config x",
                &[CONFIG, "'skyloop law swap'"],
            ),
            (
                "--config x law status --instance INST",
                &[CONFIG, "'skyloop law status'"],
            ),
            (
                "sim --frequency 5 --scenario bump",
                &["'--frequency <HZ>'", "'skyloop sim'", "not a sine"],
            ),
            (
                "sim --seed 7 --scenario sine",
                &["'--seed <SEED>'", "'skyloop sim'"],
            ),
            (
                "sim --scenario step-roll --speed 12",
                &[SPEED, "'skyloop sim'", "no vehicle speed"],
            ),
            (
                "estimate --scenario flat --speed 12",
                &[SPEED, "'skyloop estimate'"],
            ),
            (
                "run --instance INST --scenario sine --speed 12",
                &[SPEED, "'skyloop run'"],
            ),
            (
                "bench observer --observer fixed",
                &["'--observer <KIND>'", "'skyloop bench observer'"],
            ),
            // clap's own conflicts and requirements (a hidden option is not in the usage).
            (
                "run --instance INST --timing --lockstep",
                &["'--timing'", "'--lockstep'"],
            ),
            (
                "run --instance INST --inject-every 5",
                &["--inject-delay-us", "Usage: skyloop run"],
            ),
            (
                "law status --instance INST --loop-config x",
                &["'--instance <INSTANCE>'", "'--loop-config <FILE>'"],
            ),
            (
                "bench latency --swap-laws passive",
                &["--swap-every-ms", "--swap-laws"],
            ),
            (
                "bench latency --inject-every 5",
                &["--inject-delay-us", "--inject-every"],
            ),
        ],
    );
}

#[test]
fn show_config_answers_an_unknown_name_with_every_name() {
    let o = skyloop(&["show-config", "nosuch"]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    for name in [
        "vehicle",
        "loop",
        "sensors",
        "observer",
        "controller",
        "budgets",
        "flat",
        "step-heave",
        "step-pitch",
        "step-roll",
        "bump",
        "sine",
        "iso8608",
    ] {
        assert!(err.contains(name), "{name}: {err}");
    }
    // And each of them is shown.
    for name in ["controller", "budgets"] {
        let o = skyloop(&["show-config", name]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert!(!stdout(&o).is_empty());
    }
}

#[test]
fn sim_and_estimate_run_skyhook_nonlinear_without_law() {
    for command in ["sim", "estimate"] {
        let o = skyloop(&[command, "--scenario", "bump", "--duration", "0.05"]);
        assert!(o.status.success(), "{command}: {}", stderr(&o));
        assert!(
            stdout(&o).contains("skyhook-nonlinear"),
            "{command}: {}",
            stdout(&o)
        );
    }
}
