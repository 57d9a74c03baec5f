//! Laws written in C: the shipped header `include/skyloop_law.h` is compiled by the system
//! C compiler against the Rust ABI's layouts and constants (so the two cannot drift), the
//! documented example `services/laws/c/skyhook_onoff.c` is built with it and run by the
//! host exactly as a Rust plugin is, and a C law that calls `malloc` in its step is caught
//! by the process-wide count of the stepping thread's allocations, which this test binary
//! installs as the controller does ([`skyloop_law_abi::count_thread_allocations!`]).

#[path = "it/common/mod.rs"]
mod common;

use common::*;
use skyloop_law_abi::abi::{
    AbiStr, LawInput, LawOutput, MessageBuffer, ABI_DAMPERS, ABI_STATE_DOF, ABI_VERSION,
    MAX_METADATA_LEN, MESSAGE_CAPACITY, STATE_ERROR, STATE_OK, STATE_PANIC, STEP_ERROR, STEP_OK,
    STEP_PANIC, SYMBOL_ABI_VERSION, SYMBOL_ALLOCATIONS, SYMBOL_CREATE, SYMBOL_DESTROY, SYMBOL_NAME,
    SYMBOL_RESTORE_STATE, SYMBOL_SAVE_STATE, SYMBOL_STATE_SIZE, SYMBOL_STEP, SYMBOL_VERSION,
};
use skyloop_law_abi::host::thread_allocations;
use skyloop_law_abi::{PluginError, PluginLibrary, SavedState, StepFault, StepSide};
use skyloop_shared_types::state::{VehicleState, HEAVE, PITCH, ROLL, WHEEL0};
use std::mem::{offset_of, size_of};
use std::path::{Path, PathBuf};
use std::process::Command;

skyloop_law_abi::count_thread_allocations!();

fn repo_file(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(relative)
}

fn header_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include")
}

/// The system C compiler, or `None` (with a note) when there is none.
fn c_compiler() -> Option<String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    match Command::new(&cc).arg("--version").output() {
        Ok(o) if o.status.success() => Some(cc),
        _ => {
            eprintln!("SKIPPED: no C compiler (`{cc}`) on this machine");
            None
        }
    }
}

/// Compiles `sources` into a shared library `dir/file` (mode 0644); panics with the
/// compiler's output on failure.
fn compile_law(cc: &str, sources: &[PathBuf], dir: &TempDir, file: &str) -> PathBuf {
    let out = dir.join(file);
    let o = Command::new(cc)
        .args([
            "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-fPIC", "-shared",
        ])
        .arg("-I")
        .arg(header_dir())
        .arg("-o")
        .arg(&out)
        .args(sources)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{cc} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    set_mode(&out, 0o644);
    out
}

fn symbol_text(symbol: &[u8]) -> &str {
    std::str::from_utf8(symbol.strip_suffix(b"\0").unwrap()).unwrap()
}

#[test]
fn the_c_header_has_the_rust_abis_layouts_constants_and_symbols() {
    let Some(cc) = c_compiler() else { return };
    let checks = [
        ("SKYLOOP_LAW_ABI_VERSION", ABI_VERSION as usize),
        ("SKYLOOP_LAW_STATE_DOF", ABI_STATE_DOF),
        ("SKYLOOP_LAW_DAMPERS", ABI_DAMPERS),
        ("SKYLOOP_LAW_MESSAGE_CAPACITY", MESSAGE_CAPACITY),
        ("SKYLOOP_LAW_MAX_METADATA_LEN", MAX_METADATA_LEN),
        ("SKYLOOP_LAW_STEP_OK", STEP_OK as usize),
        ("SKYLOOP_LAW_STEP_ERROR", STEP_ERROR as usize),
        ("SKYLOOP_LAW_STEP_PANIC", STEP_PANIC as usize),
        ("SKYLOOP_LAW_STATE_OK", STATE_OK as usize),
        ("SKYLOOP_LAW_STATE_ERROR", STATE_ERROR as usize),
        ("SKYLOOP_LAW_STATE_PANIC", STATE_PANIC as usize),
        ("SKYLOOP_LAW_HEAVE", HEAVE),
        ("SKYLOOP_LAW_PITCH", PITCH),
        ("SKYLOOP_LAW_ROLL", ROLL),
        ("SKYLOOP_LAW_WHEEL0", WHEEL0),
        ("sizeof(skyloop_law_input)", size_of::<LawInput>()),
        (
            "offsetof(skyloop_law_input, tick)",
            offset_of!(LawInput, tick),
        ),
        (
            "offsetof(skyloop_law_input, time_s)",
            offset_of!(LawInput, time_s),
        ),
        (
            "offsetof(skyloop_law_input, position)",
            offset_of!(LawInput, position),
        ),
        (
            "offsetof(skyloop_law_input, velocity)",
            offset_of!(LawInput, velocity),
        ),
        (
            "_Alignof(skyloop_law_input)",
            std::mem::align_of::<LawInput>(),
        ),
        ("sizeof(skyloop_law_output)", size_of::<LawOutput>()),
        (
            "offsetof(skyloop_law_output, current_a)",
            offset_of!(LawOutput, current_a),
        ),
        ("sizeof(skyloop_law_str)", size_of::<AbiStr>()),
        ("offsetof(skyloop_law_str, ptr)", offset_of!(AbiStr, ptr)),
        ("offsetof(skyloop_law_str, len)", offset_of!(AbiStr, len)),
        ("sizeof(skyloop_law_message)", size_of::<MessageBuffer>()),
        (
            "offsetof(skyloop_law_message, len)",
            offset_of!(MessageBuffer, len),
        ),
        (
            "offsetof(skyloop_law_message, bytes)",
            offset_of!(MessageBuffer, bytes),
        ),
        (
            "_Alignof(skyloop_law_message)",
            std::mem::align_of::<MessageBuffer>(),
        ),
    ];
    let mut source = String::from("#include <stddef.h>\n#include \"skyloop_law.h\"\n");
    for (i, (expr, value)) in checks.iter().enumerate() {
        source.push_str(&format!(
            "_Static_assert(({expr}) == {value}u, \"check {i}: {expr} is not {value} (the Rust ABI)\");\n"
        ));
    }
    // The exported functions have the types the host resolves them to.
    source.push_str(
        "typedef uint32_t (*abi_version_fn)(void);\n\
         typedef skyloop_law_str (*name_fn)(void);\n\
         typedef void *(*create_fn)(skyloop_law_str, skyloop_law_str, skyloop_law_str, skyloop_law_message *);\n\
         typedef int32_t (*step_fn)(void *, const skyloop_law_input *, skyloop_law_output *, skyloop_law_message *);\n\
         typedef void (*destroy_fn)(void *);\n\
         typedef uint64_t (*allocations_fn)(void);\n\
         typedef size_t (*state_size_fn)(void *);\n\
         typedef int32_t (*save_state_fn)(void *, uint8_t *, size_t, size_t *, skyloop_law_message *);\n\
         typedef int32_t (*restore_state_fn)(void *, const uint8_t *, size_t, skyloop_law_message *);\n\
         state_size_fn check_state_size = skyloop_law_state_size;\n\
         save_state_fn check_save_state = skyloop_law_save_state;\n\
         restore_state_fn check_restore_state = skyloop_law_restore_state;\n\
         abi_version_fn check_abi_version = skyloop_law_abi_version;\n\
         name_fn check_name = skyloop_law_name, check_version = skyloop_law_version;\n\
         create_fn check_create = skyloop_law_create;\n\
         step_fn check_step = skyloop_law_step;\n\
         destroy_fn check_destroy = skyloop_law_destroy;\n\
         allocations_fn check_allocations = skyloop_law_allocations;\n",
    );
    let dir = TempDir::new();
    let file = dir.join("abi_check.c");
    std::fs::write(&file, &source).unwrap();
    let o = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-c", "-o"])
        .arg(dir.join("abi_check.o"))
        .arg("-I")
        .arg(header_dir())
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "the header disagrees with the Rust ABI:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Every symbol of the Rust ABI is declared by the header, and no other.
    let header = std::fs::read_to_string(header_dir().join("skyloop_law.h")).unwrap();
    let declared: Vec<&str> = header
        .lines()
        // Not comments, preprocessor lines, inline helpers, or the body of the
        // SKYLOOP_LAW_STATELESS macro (whose lines end in a backslash).
        .filter(|l| {
            !l.trim_start().starts_with(['*', '/', '#'])
                && !l.contains("static inline")
                && !l.trim_end().ends_with('\\')
        })
        .filter_map(|l| {
            // The identifier right before the first `(` of a declaration line.
            let before = &l[..l.find('(')?];
            let name = before.rsplit([' ', '*']).next()?;
            (name.starts_with("skyloop_law_")
                && name.bytes().all(|b| b.is_ascii_lowercase() || b == b'_'))
            .then_some(name)
        })
        .collect();
    let mut expected: Vec<&str> = [
        SYMBOL_ABI_VERSION,
        SYMBOL_NAME,
        SYMBOL_VERSION,
        SYMBOL_CREATE,
        SYMBOL_STEP,
        SYMBOL_DESTROY,
        SYMBOL_ALLOCATIONS,
        SYMBOL_STATE_SIZE,
        SYMBOL_SAVE_STATE,
        SYMBOL_RESTORE_STATE,
    ]
    .iter()
    .map(|s| symbol_text(s))
    .collect();
    let mut found = declared.clone();
    found.sort();
    expected.sort();
    assert_eq!(found, expected, "declared: {declared:?}");
}

fn input_with(velocity: &[(usize, f64)]) -> LawInput {
    let mut state = VehicleState::AT_REST;
    for &(i, v) in velocity {
        state.velocity[i] = v;
    }
    LawInput::new(7, 0.007, &state)
}

#[test]
fn the_c_example_law_runs_in_the_host_like_a_rust_plugin() {
    let Some(cc) = c_compiler() else { return };
    let dir = TempDir::new();
    compile_law(
        &cc,
        &[repo_file("services/laws/c/skyhook_onoff.c")],
        &dir,
        "libskyloop_law_skyhook_onoff.so",
    );
    let library = PluginLibrary::open("skyhook-onoff", &dir.policy()).unwrap();
    assert_eq!(library.name(), "skyhook-onoff");
    assert_eq!(library.version(), "1.0.0");
    let mut law = library.instantiate(&vehicle_ron(), "", "p.ron").unwrap();
    // The fault inline, as the host keeps it (no allocation for a fault).
    #[allow(clippy::result_large_err)]
    let step = |law: &mut skyloop_law_abi::PluginLaw, input: &LawInput| {
        let observed = law.step_observed(input, StepSide::Loop);
        assert_eq!(observed.allocations, Some(0), "the C law allocated");
        assert_eq!(observed.usage.voluntary_switches, 0);
        observed.result
    };
    assert_eq!(step(&mut law, &input_with(&[])), Ok([0.0; 4]));
    // Body rising and the dampers extending: skyhook asks for 20 A per m/s.
    assert_eq!(step(&mut law, &input_with(&[(HEAVE, 0.05)])), Ok([1.0; 4]));
    assert_eq!(step(&mut law, &input_with(&[(HEAVE, -0.05)])), Ok([1.0; 4]));
    // Capped at the vehicle's i_max.
    assert_eq!(step(&mut law, &input_with(&[(HEAVE, 0.5)])), Ok([2.0; 4]));
    // Every wheel rising faster than the body: the damper would push the body up.
    let wheels: Vec<(usize, f64)> = (0..14).map(|j| (WHEEL0 + j, 0.2)).collect();
    let mut v = wheels.clone();
    v.push((HEAVE, 0.05));
    assert_eq!(step(&mut law, &input_with(&v)), Ok([0.0; 4]));
    // Pitch: the rear (axle 7, x = +2.982 m) rises, the front falls.
    let currents = step(&mut law, &input_with(&[(PITCH, 0.01)])).unwrap();
    let rear = (20.0f64 * 2.982 * 0.01).min(2.0);
    assert_eq!(currents, [rear; 4]);
    // Roll: right side up, left down; both dampers see their own body velocity.
    let currents = step(&mut law, &input_with(&[(ROLL, 0.02)])).unwrap();
    assert!(
        (currents[0] - 20.0 * 1.225 * 0.02).abs() < 1e-12,
        "{currents:?}"
    );
    assert!(
        (currents[2] - 20.0 * 1.225 * 0.02).abs() < 1e-12,
        "{currents:?}"
    );
    // A non-finite estimate is the law's error, with its message.
    match step(&mut law, &input_with(&[(HEAVE, f64::NAN)])) {
        Err(StepFault::Error(m)) => assert!(m.as_str().contains("not finite"), "{m:?}"),
        other => panic!("{other:?}"),
    }
    // Parameters, and their refusal naming the file.
    let mut stiff = library
        .instantiate(&vehicle_ron(), "(gain_a_per_m_s: 5.0)", "gain.ron")
        .unwrap();
    assert_eq!(step(&mut stiff, &input_with(&[(HEAVE, 0.1)])), Ok([0.5; 4]));
    match library.instantiate(&vehicle_ron(), "(gain_a_per_m_s: -1)", "gain.ron") {
        Err(PluginError::Create { law, message }) => {
            assert_eq!(law, "skyhook-onoff");
            assert!(message.starts_with("gain.ron: gain_a_per_m_s"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_c_example_law_declares_itself_stateless() {
    let Some(cc) = c_compiler() else { return };
    let dir = TempDir::new();
    compile_law(
        &cc,
        &[repo_file("services/laws/c/skyhook_onoff.c")],
        &dir,
        "libskyloop_law_skyhook_onoff.so",
    );
    let library = PluginLibrary::open("skyhook-onoff", &dir.policy()).unwrap();
    assert!(library.supports_state());
    let mut law = library.instantiate(&vehicle_ron(), "", "p.ron").unwrap();
    let mut buf = [0xAAu8; 64];
    let before = thread_allocations::count().unwrap();
    assert_eq!(law.save_state(&mut buf), Ok(SavedState::Stateless));
    assert_eq!(
        thread_allocations::count().unwrap(),
        before,
        "the save allocated"
    );
    assert_eq!(buf, [0xAA; 64], "a stateless save writes nothing");
    law.restore_state(&[]).unwrap();
    match law.restore_state(&[1, 2, 3]) {
        Err(PluginError::StateRefused { law, message }) => {
            assert_eq!(law, "skyhook-onoff");
            assert!(message.contains("stateless"), "{message}");
        }
        other => panic!("{other:?}"),
    }
}

/// The law of [`a_c_law_that_allocates_in_its_step_is_seen`] without a step that
/// allocates, plus `extra` (C source).
fn minimal_c_law(name: &str, extra: &str) -> String {
    format!(
        r#"#include <stdlib.h>
#include "skyloop_law.h"
uint32_t skyloop_law_abi_version(void) {{ return SKYLOOP_LAW_ABI_VERSION; }}
skyloop_law_str skyloop_law_name(void) {{ return skyloop_law_str_from("{name}"); }}
skyloop_law_str skyloop_law_version(void) {{ return skyloop_law_str_from("0.1.0"); }}
uint64_t skyloop_law_allocations(void) {{ return 0; }}
void *skyloop_law_create(skyloop_law_str v, skyloop_law_str p, skyloop_law_str o,
                         skyloop_law_message *e) {{
    (void)v; (void)p; (void)o; (void)e;
    return calloc(1, sizeof(double));
}}
int32_t skyloop_law_step(void *instance, const skyloop_law_input *input,
                         skyloop_law_output *output, skyloop_law_message *error) {{
    (void)error;
    double *sum = instance;
    *sum += input->time_s;
    /* A running sum of the times: the output depends on every tick so far. */
    for (int d = 0; d < SKYLOOP_LAW_DAMPERS; d++) output->current_a[d] = 1e-3 * *sum;
    return SKYLOOP_LAW_STEP_OK;
}}
void skyloop_law_destroy(void *instance) {{ free(instance); }}
{extra}
"#
    )
}

/// A law built before the state functions (ABI version 1 as it was) still loads, and says
/// nothing of its state: "unsupported", distinct from stateless; a restore is refused.
#[test]
fn a_c_law_without_state_functions_loads_and_its_state_is_unsupported() {
    let Some(cc) = c_compiler() else { return };
    let dir = TempDir::new();
    let source = dir.join("old.c");
    std::fs::write(&source, minimal_c_law("old", "")).unwrap();
    compile_law(&cc, &[source], &dir, "libskyloop_law_old.so");
    let library = PluginLibrary::open("old", &dir.policy()).unwrap();
    assert!(!library.supports_state());
    let mut law = library.instantiate(&vehicle_ron(), "", "p").unwrap();
    assert!(law.step(&input(1)).is_ok());
    assert_eq!(law.save_state(&mut [0u8; 8]), Ok(SavedState::Unsupported));
    match law.restore_state(&[]) {
        Err(e @ PluginError::StateUnsupported { .. }) => {
            assert!(e.to_string().contains("skyloop_law_state_size"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

/// A stateful C law (a running sum): saved, restored into a fresh instance, the two
/// continue with the same bits; a state that does not fit is "too large"; a save or a
/// restore that returns an error is reported with its message; a plugin exporting only
/// part of the state functions is refused at load.
#[test]
fn a_stateful_c_law_saves_and_restores_its_state() {
    let Some(cc) = c_compiler() else { return };
    let dir = TempDir::new();
    let source = dir.join("summing.c");
    std::fs::write(
        &source,
        minimal_c_law(
            "summing",
            r#"#include <string.h>
size_t skyloop_law_state_size(void *instance) { (void)instance; return sizeof(double); }
int32_t skyloop_law_save_state(void *instance, uint8_t *buf, size_t capacity, size_t *len,
                               skyloop_law_message *error) {
    if (*(double *)instance < 0) {
        skyloop_law_message_set(error, "negative sum");
        return SKYLOOP_LAW_STATE_ERROR;
    }
    if (capacity < sizeof(double)) return SKYLOOP_LAW_STATE_ERROR;
    memcpy(buf, instance, sizeof(double));
    *len = sizeof(double);
    return SKYLOOP_LAW_STATE_OK;
}
int32_t skyloop_law_restore_state(void *instance, const uint8_t *buf, size_t len,
                                  skyloop_law_message *error) {
    if (len != sizeof(double)) {
        skyloop_law_message_set(error, "not 8 bytes");
        return SKYLOOP_LAW_STATE_ERROR;
    }
    memcpy(instance, buf, sizeof(double));
    return SKYLOOP_LAW_STATE_OK;
}"#,
        ),
    )
    .unwrap();
    compile_law(&cc, &[source], &dir, "libskyloop_law_summing.so");
    let library = PluginLibrary::open("summing", &dir.policy()).unwrap();
    let mut law = library.instantiate(&vehicle_ron(), "", "p").unwrap();
    for k in 0..300 {
        law.step(&input(k)).unwrap();
    }
    let mut buf = [0u8; 16];
    assert_eq!(
        law.save_state(&mut buf[..4]),
        Ok(SavedState::TooLarge { size_bytes: 8 })
    );
    assert_eq!(
        law.save_state(&mut buf),
        Ok(SavedState::Saved { len_bytes: 8 })
    );
    let mut restored = library.instantiate(&vehicle_ron(), "", "p").unwrap();
    restored.restore_state(&buf[..8]).unwrap();
    for k in 300..1200 {
        let (a, b) = (
            law.step(&input(k)).unwrap(),
            restored.step(&input(k)).unwrap(),
        );
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "tick {k}");
    }
    match restored.restore_state(&buf[..3]) {
        Err(PluginError::StateRefused { message, .. }) => {
            assert_eq!(message, "refused: not 8 bytes")
        }
        other => panic!("{other:?}"),
    }
    // A negative sum: the save's error comes back as a fault with the law's message.
    restored.restore_state(&(-1.0f64).to_ne_bytes()).unwrap();
    match restored.save_state(&mut buf) {
        Err(StepFault::Error(m)) => assert_eq!(m.as_str(), "negative sum"),
        other => panic!("{other:?}"),
    }

    let partial = dir.join("partial.c");
    std::fs::write(
        &partial,
        minimal_c_law(
            "partial",
            "size_t skyloop_law_state_size(void *instance) { (void)instance; return 0; }",
        ),
    )
    .unwrap();
    compile_law(&cc, &[partial], &dir, "libskyloop_law_partial.so");
    match PluginLibrary::open("partial", &dir.policy()) {
        Err(PluginError::MissingSymbol {
            symbol, message, ..
        }) => {
            assert_eq!(symbol, "skyloop_law_save_state");
            assert!(
                message.contains("exports skyloop_law_state_size"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// A C law that calls `malloc` (and `strdup`, which mallocs inside libc) in its step: no
/// Rust allocator sees it and its own `skyloop_law_allocations` says 0, but the count of
/// the stepping thread's allocation calls does.
#[test]
fn a_c_law_that_allocates_in_its_step_is_seen() {
    let Some(cc) = c_compiler() else { return };
    let dir = TempDir::new();
    let source = dir.join("allocating.c");
    std::fs::write(
        &source,
        r#"#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>
#include "skyloop_law.h"
uint32_t skyloop_law_abi_version(void) { return SKYLOOP_LAW_ABI_VERSION; }
skyloop_law_str skyloop_law_name(void) { return skyloop_law_str_from("allocating"); }
skyloop_law_str skyloop_law_version(void) { return skyloop_law_str_from("0.1.0"); }
uint64_t skyloop_law_allocations(void) { return 0; }
void *skyloop_law_create(skyloop_law_str v, skyloop_law_str p, skyloop_law_str o,
                         skyloop_law_message *e) {
    (void)v; (void)p; (void)o; (void)e;
    return malloc(16);
}
int32_t skyloop_law_step(void *instance, const skyloop_law_input *input,
                         skyloop_law_output *output, skyloop_law_message *error) {
    (void)instance; (void)error;
    double *scratch = malloc(8 * sizeof(double));
    char *name = strdup("scratch");
    for (int d = 0; d < SKYLOOP_LAW_DAMPERS; d++) {
        scratch[d] = input->tick % 2 ? 0.5 : 0.25;
        output->current_a[d] = scratch[d] + (name[d % 7] == "scratch"[d % 7] ? 0.0 : 1.0);
    }
    free(name);
    free(scratch);
    return SKYLOOP_LAW_STEP_OK;
}
void skyloop_law_destroy(void *instance) { free(instance); }
"#,
    )
    .unwrap();
    compile_law(&cc, &[source], &dir, "libskyloop_law_allocating.so");
    let library = PluginLibrary::open("allocating", &dir.policy()).unwrap();
    let mut law = library.instantiate(&vehicle_ron(), "", "p").unwrap();
    assert!(
        thread_allocations::count().is_some(),
        "the interposer is in this binary"
    );
    for side in [StepSide::Loop, StepSide::Announced] {
        let observed = law.step_observed(&input(3), side);
        assert_eq!(observed.result, Ok([0.5; 4]));
        assert_eq!(observed.allocations, Some(2), "{side:?}: malloc and strdup");
    }
    assert_eq!(library.allocations(), 0, "the law itself counts nothing");
    // A Rust plugin's own allocations are the same thread's and are seen too.
    let rust_dir = TempDir::with_plugins(&[FAULTY]);
    let faulty = PluginLibrary::open("faulty", &rust_dir.policy()).unwrap();
    let mut allocating = faulty
        .instantiate(&vehicle_ron(), "(fault: Allocate)", "p")
        .unwrap();
    let observed = allocating.step_observed(&input(0), StepSide::Loop);
    assert!(observed.allocations.unwrap() >= 1, "{observed:?}");
}
