//! Campaigns from outside: the default spec, refusals of bad specs naming the field, a
//! small campaign run on two threads against the simulator itself, resumed without
//! recomputing, a damaged cell file computed again, and the same report on one thread.

use skyloop_campaign::{run_campaign, CampaignReport, CampaignSpec, Progress, RunOptions};
use skyloop_model::{simulate, LawKind, VehicleModel};
use skyloop_shared_types::config::{embedded, from_ron_str, GroundContact, RoadClass};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyloop-campaign-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn small() -> CampaignSpec {
    CampaignSpec {
        classes: vec![RoadClass::D],
        speeds_m_s: vec![12.0],
        laws: vec!["passive".into(), "skyhook-nonlinear".into()],
        seeds: vec![3],
        vehicles: vec!["embedded".into()],
        contacts: vec![GroundContact::Bilateral, GroundContact::Unilateral],
        duration_s: 2.0,
    }
}

fn run(
    spec: &CampaignSpec,
    out: &Path,
    jobs: usize,
) -> (skyloop_campaign::CampaignOutcome, Vec<Progress>) {
    let seen = Mutex::new(Vec::new());
    let outcome = run_campaign(
        spec,
        &RunOptions {
            out: out.to_path_buf(),
            jobs,
            base_dir: out.to_path_buf(),
        },
        &|p: &Progress| seen.lock().unwrap().push(p.clone()),
    )
    .unwrap();
    (outcome, seen.into_inner().unwrap())
}

#[test]
fn the_default_campaign_is_every_law_on_four_classes_three_speeds_three_seeds_two_contacts() {
    let spec = CampaignSpec::embedded();
    assert_eq!(spec.cell_count(), 4 * 3 * 4 * 3 * 2);
    assert_eq!(spec.law_kinds(), LawKind::ALL);
}

#[test]
fn every_campaign_file_in_configs_loads_with_its_vehicles() {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut files = 0;
    for entry in std::fs::read_dir(&configs).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.starts_with("campaign") {
            continue;
        }
        let spec = CampaignSpec::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        for vehicle in spec.vehicles.iter().filter(|v| *v != "embedded") {
            let config = embedded::vehicle_or_file(Some(&configs.join(vehicle)))
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            VehicleModel::new(&config).unwrap_or_else(|e| panic!("{name}: {vehicle}: {e}"));
        }
        files += 1;
    }
    assert_eq!(files, 2);
}

#[test]
fn a_bad_campaign_is_refused_naming_its_field_and_line() {
    let text = skyloop_campaign::spec::DEFAULT_SPEC;
    let cases = [
        (
            "vehicles: [\"embedded\"]",
            "vehicles: [\"a/heavy.ron\", \"b/heavy.ron\"]",
            "vehicles.1",
            "would both be called \"heavy\"",
        ),
        (
            "\"hybrid\"]",
            "\"hybird\"]",
            "laws.3",
            "unknown law \"hybird\"",
        ),
        (
            "speeds_m_s: [6.0, 12.0, 18.0]",
            "speeds_m_s: [6.0, 60.0, 18.0]",
            "speeds_m_s.1",
            "(0, 50]",
        ),
        (
            "speeds_m_s: [6.0, 12.0, 18.0]",
            "speeds_m_s: [6.0, 12.0, 12.0]",
            "speeds_m_s.2",
            "twice",
        ),
        (
            "laws: [\"passive\", ",
            "laws: [",
            "laws",
            "must include \"passive\"",
        ),
        ("seeds: [1, 2, 3]", "seeds: []", "seeds", "at least one"),
        (
            "duration_s: 30.0",
            "duration_s: 0.0",
            "duration_s",
            "(0, 600]",
        ),
        (
            "duration_s: 30.0",
            "duration: 20.0",
            "duration",
            "Unexpected field",
        ),
    ];
    for (from, to, field, says) in cases {
        assert!(text.contains(from), "{from}");
        let bad = text.replace(from, to);
        let err = from_ron_str::<CampaignSpec>(&bad, "bad.ron").unwrap_err();
        let message = err.to_string();
        assert!(message.starts_with("bad.ron:"), "{message}");
        assert!(err.line().is_some(), "{message}");
        assert_eq!(err.field(), Some(field), "{message}");
        assert!(message.contains(says), "{message}");
    }
}

#[test]
fn a_campaign_runs_the_simulator_resumes_and_does_not_depend_on_its_threads() {
    let spec = small();
    let out = scratch("resume");
    let (first, progress) = run(&spec, &out, 2);
    assert_eq!((first.computed, first.reused), (4, 0));
    assert_eq!(progress.last().unwrap().done, 4);
    let mut done: Vec<usize> = progress.iter().map(|p| p.done).collect();
    done.sort();
    assert_eq!(done, [1, 2, 3, 4]);
    // Each drive is the simulator's on the same inputs.
    for r in &first.results {
        let mut vehicle = embedded::vehicle();
        vehicle.wheel.ground_contact = r.cell.contact;
        let model = VehicleModel::new(&vehicle).unwrap();
        let law = LawKind::from_name(&r.cell.law).unwrap();
        let direct = simulate(&model, &r.cell.scenario(spec.duration_s), law);
        assert_eq!(r.digest, direct.digest_hex, "{}", r.cell.id());
        assert_eq!(
            r.metrics.heave_wk_rms_m_s2,
            direct.metrics.heave_acc_wk_rms_m_s2
        );
        if r.cell.contact == GroundContact::Unilateral {
            assert!(r.metrics.ground_force_min_n >= 0.0, "{}", r.cell.id());
        }
    }
    // Resumed: nothing computed again, the same results.
    let (again, _) = run(&spec, &out, 2);
    assert_eq!((again.computed, again.reused), (0, 4));
    assert_eq!(again.results, first.results);
    // A damaged cell file is computed again.
    let damaged = skyloop_campaign::store::cell_path(&out, &first.results[1].cell);
    std::fs::write(&damaged, b"{ not json").unwrap();
    let (mended, _) = run(&spec, &out, 2);
    assert_eq!((mended.computed, mended.reused), (1, 3));
    assert_eq!(mended.results, first.results);
    // One thread gives the same report, byte for byte.
    let solo = scratch("solo");
    let (alone, _) = run(&spec, &solo, 1);
    let report = |o: skyloop_campaign::CampaignOutcome| {
        let r = CampaignReport::new(&spec, o.results);
        (serde_json::to_string(&r).unwrap(), r.markdown())
    };
    assert_eq!(report(alone), report(first.clone()));
    // Passive against itself is no change; the law against passive is a real number.
    let r = CampaignReport::new(&spec, first.results);
    assert_eq!(r.cases.len(), 2);
    for case in &r.cases {
        assert_eq!(case.laws[0].vs_passive.heave_wk_rms_pct, 0.0);
        assert!(case.laws[1].vs_passive.heave_wk_rms_pct.is_finite());
        assert_ne!(case.laws[1].vs_passive.heave_wk_rms_pct, 0.0);
    }
    assert!(r.markdown().contains("| D | 12 |"), "{}", r.markdown());
    assert_eq!(r.figures().len(), 3);
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&solo).unwrap();
}

#[test]
fn a_vehicle_file_that_does_not_load_is_an_error_naming_it() {
    let out = scratch("vehicle");
    std::fs::write(out.join("heavy.ron"), "VehicleConfig(body: ())").unwrap();
    let mut spec = small();
    spec.vehicles = vec!["heavy.ron".into()];
    let err = run_campaign(
        &spec,
        &RunOptions {
            out: out.clone(),
            jobs: 1,
            base_dir: out.clone(),
        },
        &|_: &Progress| {},
    )
    .unwrap_err();
    assert!(err.to_string().contains("heavy.ron"), "{err}");
    std::fs::remove_dir_all(&out).unwrap();
}
