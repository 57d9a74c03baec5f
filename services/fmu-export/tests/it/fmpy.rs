//! The FMUs as FMPy, the independent FMI importer, sees them: built with `export` from the
//! built `libskyloop_fmu.so`, then handed to `tests/fmpy_check.py`. `fmpy.validate_fmu`
//! finds no problem in the plant and the skyhook-nonlinear law, FMI 2.0 and 3.0;
//! `fmpy.simulate_fmu` of the plant (bump, 12 m/s, 0 A, 5 s, 1 ms output interval) gives
//! the body accelerations, and the positions, ground and damper forces checked besides,
//! of `skyloop_model::sim::simulate(.., LawKind::Passive)` (what `skyloop sim --scenario
//! bump --law passive` runs) bit for bit at every 1 ms sample, and so does an iso8608 run
//! with seed 7 at 8 m/s; a step that is not a whole number of ticks is refused with the
//! reason in FMPy's log. The numbers cross as little-endian f64 bytes.
//!
//! Every FMU gets a fresh scratch directory (FMPy's TMPDIR too), removed afterwards. When
//! FMPy cannot be installed (no Python, no PyPI) the tests say so and return.

use crate::common::{export_default, model, scenario, Scratch};
use skyloop_fmu_export::{ExportKind, FmiVersion};
use skyloop_model::sim::simulate;
use skyloop_model::{LawKind, TickSample};
use std::path::{Path, PathBuf};
use std::process::Command;

/// FMPy's python, or `None` after saying why the FMPy checks do not run.
fn fmpy() -> Option<PathBuf> {
    match skyloop_test_support::fmpy::python() {
        Ok(p) => Some(p),
        Err(why) => {
            println!("FMPy is absent, the FMPy checks did not run: {why}");
            None
        }
    }
}

/// The checker script.
fn checker() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fmpy_check.py")
}

/// An FMU of `kind` for `fmi` in a fresh scratch directory.
fn fmu(kind: ExportKind, fmi: FmiVersion) -> (Scratch, PathBuf) {
    let scratch = Scratch::new("fmpy");
    let out = scratch.join(&format!("{}.fmu", kind.model_identifier()));
    export_default(kind, fmi, &out);
    (scratch, out)
}

/// Runs the checker in `scratch` (also FMPy's temporary directory) and parses its JSON.
fn run(python: &Path, scratch: &Scratch, args: &[&str]) -> serde_json::Value {
    let out = Command::new(python)
        .arg(checker())
        .args(args)
        .current_dir(&scratch.0)
        .env("TMPDIR", &scratch.0)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "fmpy_check.py {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.lines().last().unwrap_or_default())
        .unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

#[test]
fn fmpy_finds_no_problem_in_the_plant_and_a_law_in_both_versions() {
    let Some(python) = fmpy() else { return };
    for kind in [
        ExportKind::Plant,
        ExportKind::Law(LawKind::SkyhookNonlinear),
    ] {
        for fmi in [FmiVersion::V2, FmiVersion::V3] {
            let (scratch, path) = fmu(kind, fmi);
            let r = run(&python, &scratch, &["validate", path.to_str().unwrap()]);
            let problems = r["problems"].as_array().unwrap();
            assert!(problems.is_empty(), "{} {fmi}: {problems:#?}", kind.name());
            println!(
                "FMPy {}: validate_fmu({} {fmi}) = no problems",
                r["fmpy"],
                kind.model_identifier()
            );
        }
    }
}

/// `fmu` rewritten with `edit` applied to its modelDescription.xml.
fn with_description(fmu: &Path, out: &Path, edit: impl Fn(&str) -> String) {
    use std::io::{Read, Write};
    let mut zip = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut w = zip::ZipWriter::new(std::fs::File::create(out).unwrap());
    for i in 0..zip.len() {
        let mut e = zip.by_index(i).unwrap();
        let name = e.name().to_string();
        let mut bytes = Vec::new();
        e.read_to_end(&mut bytes).unwrap();
        if e.is_dir() {
            w.add_directory(name, zip::write::SimpleFileOptions::default())
                .unwrap();
            continue;
        }
        if name == "modelDescription.xml" {
            bytes = edit(std::str::from_utf8(&bytes).unwrap()).into_bytes();
        }
        w.start_file(name, zip::write::SimpleFileOptions::default())
            .unwrap();
        w.write_all(&bytes).unwrap();
    }
    w.finish().unwrap();
}

/// The validation above is not vacuous: the same FMU with one unit definition or one
/// output's structure entry removed is found wanting.
#[test]
fn fmpy_finds_the_problem_in_a_broken_description() {
    let Some(python) = fmpy() else { return };
    let (scratch, path) = fmu(ExportKind::Plant, FmiVersion::V2);
    let broken = scratch.join("broken.fmu");
    with_description(&path, &broken, |xml| {
        let start = xml.find("<Unit name=\"N\">").unwrap();
        let end = xml[start..].find("</Unit>").unwrap() + start + "</Unit>".len();
        format!("{}{}", &xml[..start], &xml[end..])
    });
    let problems = |scratch: &Scratch, fmu: &Path| -> Vec<String> {
        let r = run(&python, scratch, &["validate", fmu.to_str().unwrap()]);
        serde_json::from_value(r["problems"].clone()).unwrap()
    };
    let found = problems(&scratch, &broken);
    assert!(
        found
            .iter()
            .any(|p| p.contains("The unit \"N\"") && p.contains("is not defined")),
        "{found:?}"
    );
    with_description(&path, &broken, |xml| {
        xml.replacen("<Unknown index=\"8\" dependencies=\"1 2 3 4\"/>", "", 1)
    });
    let found = problems(&scratch, &broken);
    assert!(
        found.iter().any(|p| p.contains("ModelStructure/Outputs")),
        "{found:?}"
    );
}

/// What FMPy's simulation of the plant recorded: the time column and each output's.
struct Recorded {
    time: Vec<f64>,
    columns: Vec<Vec<f64>>,
}

fn simulate_with_fmpy(
    python: &Path,
    fmi: FmiVersion,
    stop_s: f64,
    start_values: &[&str],
    outputs: &[&str],
) -> Recorded {
    let (scratch, path) = fmu(ExportKind::Plant, fmi);
    let bin = scratch.join("result.f64");
    let stop = stop_s.to_string();
    let mut args = vec![
        "simulate",
        path.to_str().unwrap(),
        bin.to_str().unwrap(),
        &stop,
    ];
    args.extend_from_slice(start_values);
    args.push("--");
    args.extend_from_slice(outputs);
    let r = run(python, &scratch, &args);
    let rows = r["rows"].as_u64().unwrap() as usize;
    let bytes = std::fs::read(&bin).unwrap();
    assert_eq!(bytes.len(), 8 * rows * (1 + outputs.len()));
    let values: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    let mut columns: Vec<Vec<f64>> = values.chunks_exact(rows).map(<[f64]>::to_vec).collect();
    let time = columns.remove(0);
    Recorded { time, columns }
}

/// `name`'s value in sample `s`.
fn value_of(s: &TickSample, name: &str) -> f64 {
    use skyloop_shared_types::signal_names as n;
    if let Some(i) = n::BODY_ACCELERATION.iter().position(|&b| b == name) {
        return s.body_acceleration[i];
    }
    for i in 0..17 {
        if n::position(i) == name {
            return s.state.position[i];
        }
        if n::rate(i) == name {
            return s.state.velocity[i];
        }
    }
    for j in 0..14 {
        if n::ground_force(j) == name {
            return s.ground_force_n[j];
        }
        if n::spring_deflection(j) == name {
            return s.spring_deflection_m[j];
        }
        if n::road_height(j) == name {
            return s.road_height_m[j];
        }
    }
    for d in 0..4 {
        if n::damper_force(d) == name {
            return s.damper_force_n[d];
        }
    }
    panic!("no sample value for {name}")
}

/// Compares FMPy's record with `samples` bit for bit: (samples compared per output,
/// largest |difference|).
fn compare(what: &str, rec: &Recorded, outputs: &[&str], samples: &[TickSample]) -> (usize, f64) {
    // FMPy records t = 0 and then after every step, through the stop time: one row more
    // than the run has samples.
    assert_eq!(rec.time.len(), samples.len() + 1, "{what}: rows");
    let mut max_diff = 0.0f64;
    let mut mismatches = Vec::new();
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(
            rec.time[k].to_bits(),
            s.time_s.to_bits(),
            "{what}: time of row {k}"
        );
        for (name, column) in outputs.iter().zip(&rec.columns) {
            let (got, want) = (column[k], value_of(s, name));
            max_diff = max_diff.max((got - want).abs());
            if got.to_bits() != want.to_bits() && mismatches.len() < 10 {
                mismatches.push(format!(
                    "{name} at tick {k}: FMPy {got:e}, skyloop sim {want:e}"
                ));
            }
        }
    }
    assert!(mismatches.is_empty(), "{what}:\n{}", mismatches.join("\n"));
    (samples.len(), max_diff)
}

const OUTPUTS: [&str; 11] = [
    "heave_acc_m_s2",
    "pitch_acc_rad_s2",
    "roll_acc_rad_s2",
    "heave_m",
    "roll_rad",
    "wheel_heave_left-1_m",
    "ground_force_left-1_n",
    "ground_force_right-4_n",
    "damper_force_left-1_n",
    "spring_deflection_left-3_m",
    "road_left-1_m",
];

#[test]
fn fmpy_simulates_the_bump_with_skyloop_sims_bits() {
    let Some(python) = fmpy() else { return };
    let model = model();
    let bump = scenario("bump", None, None, None);
    let reference = simulate(&model, &bump, LawKind::Passive);
    assert!(reference
        .samples
        .iter()
        .all(|s| s.applied_current_a == [0.0; 4]));
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let rec = simulate_with_fmpy(
            &python,
            fmi,
            5.0,
            &["scenario=bump", "speed_m_s=12.0"],
            &OUTPUTS,
        );
        let (n, max) = compare(&format!("bump {fmi}"), &rec, &OUTPUTS, &reference.samples);
        println!(
            "FMPy simulate_fmu, bump at 12 m/s, {fmi}: {n} samples x {} outputs, \
             max |difference| {max:e}",
            OUTPUTS.len()
        );
    }
}

#[test]
fn fmpy_simulates_the_iso8608_road_with_its_seed_and_speed() {
    let Some(python) = fmpy() else { return };
    let model = model();
    // FMPy passes its stop time, which the FMU takes as the run's duration, as
    // `skyloop sim --duration 3` does.
    let road = scenario("iso8608", Some(8.0), Some(7), Some(3.0));
    let reference = simulate(&model, &road, LawKind::Passive);
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let rec = simulate_with_fmpy(
            &python,
            fmi,
            3.0,
            &["scenario=iso8608", "speed_m_s=8.0", "seed=7"],
            &OUTPUTS,
        );
        let (n, max) = compare(
            &format!("iso8608 {fmi}"),
            &rec,
            &OUTPUTS,
            &reference.samples,
        );
        println!(
            "FMPy simulate_fmu, iso8608 seed 7 at 8 m/s, {fmi}: {n} samples x {} outputs, \
             max |difference| {max:e}",
            OUTPUTS.len()
        );
    }
}

#[test]
fn fmpy_reports_why_a_step_of_a_fraction_of_a_tick_is_refused() {
    let Some(python) = fmpy() else { return };
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let (scratch, path) = fmu(ExportKind::Plant, fmi);
        let r = run(&python, &scratch, &["refused-step", path.to_str().unwrap()]);
        let error = r["error"].as_str().unwrap();
        assert!(
            error.contains("DoStep failed with status 3"),
            "{fmi}: {error}"
        );
        let messages: Vec<&str> = r["messages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m.as_str().unwrap())
            .collect();
        assert!(
            messages.iter().any(|m| m.contains(
                "DoStep: communication step 0.0015 s is not a positive whole number of ticks"
            )),
            "{fmi}: {messages:?}"
        );
    }
}
