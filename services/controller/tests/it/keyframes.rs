//! The controller's keyframes, in process, as a replay uses them: a law runner runs N
//! ticks and takes the keyframe of tick K with the function the loop calls
//! ([`keyframe::capture`]); a second runner, built fresh as the replay engine builds it
//! (the initial law through the [`LawLoader`]), is restored from it
//! ([`keyframe::restore_into`]) and continues: every command from K+1 on is bit for bit
//! the uninterrupted run's — currents (`to_bits`), flags and law name — for stateless
//! plugins, a stateful plugin whose state decides when it faults, a warm previous law in
//! the middle of a slew-limited hand-over, the safe law after a fault, and an FMU law.
//! And a restore is refused for each reason, naming it.

use crate::common;

use common::{config_for, input, PluginDir};
use skyloop_controller::active_law::StepLimits;
use skyloop_controller::keyframe::{self, KeyframeRestoreError, Slot};
use skyloop_controller::law_loader::LawLoader;
use skyloop_controller::law_runner::LawStep;
use skyloop_controller::swap_channels::{self, ManagerEnd};
use skyloop_controller::LawRunner;
use skyloop_shared_types::config::{embedded, ControllerConfig};
use skyloop_shared_types::messages::{
    CommandStatus, ControllerKeyframe, FixedText, LawIdentityStatus, LawSlotKind, LawStateStatus,
};
use skyloop_test_support::fmu_fixture::{self, FmiVersion, Variant};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};

/// The safe law's current, A.
const SAFE_A: f64 = 1.0;

/// A loader over `config` with the replay's limits: no budget (a noisy machine must not
/// fault one run and not the other).
fn loader(config: &ControllerConfig) -> LawLoader {
    let vehicle = embedded::vehicle();
    let law_params =
        skyloop_model::LawParams::from_model(&skyloop_model::VehicleModel::new(&vehicle).unwrap());
    let limits = StepLimits {
        max_current_a: vehicle.control.max_current_a,
        budget_ns: u64::MAX,
        overruns: config.step_budget_overruns,
    };
    LawLoader::new(
        config,
        Path::new("/nonexistent"),
        ron::to_string(&vehicle).unwrap(),
        law_params,
        limits,
    )
}

/// A runner and the manager's end of its channels.
struct Run {
    runner: LawRunner,
    manager: ManagerEnd,
}

impl Run {
    /// `spec` with `params` as the controller starts it.
    fn start(loader: &LawLoader, config: &ControllerConfig, spec: &str, params: &str) -> Self {
        let (manager, realtime) = swap_channels::open(64);
        let first = loader.prepare_initial(spec, params, "initial.ron").unwrap();
        Self {
            runner: LawRunner::new(
                realtime,
                first.law,
                SAFE_A,
                config.fallback,
                loader.limits(),
                &config.swap,
            ),
            manager,
        }
    }

    /// Offers the swaps of `tick`, steps, and does what the manager does between ticks.
    fn step(&mut self, loader: &LawLoader, swaps: &[Swap], tick: u64) -> LawStep {
        for (i, swap) in swaps.iter().enumerate().filter(|(_, s)| s.tick == tick) {
            let recent = [input(tick - 2), input(tick - 1)];
            let law = loader
                .prepare(swap.spec, swap.params, "swap.ron", i as u64 + 2, &recent)
                .unwrap()
                .law;
            assert!(self.manager.offer(law).is_none());
        }
        let step = self.runner.step(&input(tick));
        while self.manager.next_estimate().is_some() {}
        while self.manager.next_retired().is_some() {}
        while self.manager.next_event().is_some() {}
        step
    }
}

/// A swap to `spec` with `params`, offered before the step of `tick`.
struct Swap {
    tick: u64,
    spec: &'static str,
    params: &'static str,
}

/// The bits of a command: currents, flags, law name.
fn bits(s: &LawStep) -> ([u64; 4], u32, [u8; 32]) {
    (s.current_a.map(f64::to_bits), s.flags, s.law_name)
}

/// Runs `initial` with `swaps` for ticks 0..=n, takes the keyframe of tick `k`, restores
/// a fresh runner from it and checks that it continues to `n` with the same bits; the
/// keyframe and the uninterrupted run's commands after it.
fn assert_continues(
    config: &ControllerConfig,
    initial: (&str, &str),
    swaps: &[Swap],
    k: u64,
    n: u64,
) -> (Box<ControllerKeyframe>, Vec<LawStep>) {
    let loader = loader(config);
    let mut whole = Run::start(&loader, config, initial.0, initial.1);
    let mut keyframe = Box::new(ControllerKeyframe::EMPTY);
    let mut after = Vec::new();
    for tick in 0..=n {
        let step = whole.step(&loader, swaps, tick);
        if tick == k {
            keyframe::capture(&mut whole.runner, tick, &mut keyframe);
        }
        if tick > k {
            after.push(step);
        }
    }
    assert_eq!(keyframe.tick, k);
    let mut resumed = Run::start(&loader, config, initial.0, initial.1);
    keyframe::restore_into(&mut resumed.runner, &loader, &keyframe).unwrap();
    for (tick, expected) in (k + 1..=n).zip(&after) {
        let step = resumed.step(&loader, swaps, tick);
        assert_eq!(
            bits(&step),
            bits(expected),
            "{initial:?}: tick {tick} after the keyframe of tick {k}"
        );
    }
    (keyframe, after)
}

fn plugin_config(laws: &[&str]) -> (PluginDir, ControllerConfig) {
    let dir = PluginDir::with(laws);
    let config = config_for(&dir.path);
    (dir, config)
}

#[test]
fn stateless_plugins_continue_bit_for_bit_through_a_hand_over() {
    let (_dir, config) = plugin_config(&["passive", "skyhook-nonlinear", "hybrid"]);
    // Passive, then skyhook-nonlinear at 100 (passive warm, 100 slew-limited ticks), the
    // keyframe in the middle of the slew, then hybrid at 300 after the restore.
    let swaps = [
        Swap {
            tick: 100,
            spec: "skyhook-nonlinear",
            params: "",
        },
        Swap {
            tick: 300,
            spec: "hybrid",
            params: "(skyhook_share: 0.7)",
        },
    ];
    let (kf, after) = assert_continues(&config, ("passive", ""), &swaps, 130, 500);
    assert_eq!(kf.current.kind, LawSlotKind::Plugin);
    assert_eq!(kf.current.spec.as_str(), Ok("skyhook-nonlinear"));
    assert_eq!(kf.current.generation, 2);
    assert_eq!(kf.current.state_status, LawStateStatus::Stateless);
    assert_eq!(kf.current.sha256.as_str().unwrap().len(), 64);
    assert_eq!(kf.previous.spec.as_str(), Ok("passive"));
    assert_eq!(kf.previous.state_status, LawStateStatus::Stateless);
    assert_eq!(
        kf.slew.remaining_ticks, 69,
        "31 of the 100 slew-limited ticks (100 to 130) are past"
    );
    assert_eq!(kf.swaps, 1);
    assert!(after
        .iter()
        .any(|s| s.flags & CommandStatus::LAW_SWAPPED != 0));
    // The hybrid law alone, from a keyframe of its own.
    assert_continues(&config, ("hybrid", ""), &[], 250, 600);
}

#[test]
fn a_stateful_plugin_faults_at_the_same_tick_after_a_restore() {
    let (_dir, config) = plugin_config(&["faulty"]);
    // The law errs from its 300th step on: the step count is its state. Restored at
    // 120, it must fault at tick 300 again (a fresh instance would at 420), and the safe
    // law takes over, slew-limited from the faulty law's last current.
    let params = "(fault: Error, after_steps: 300, current_a: 0.25)";
    let (kf, after) = assert_continues(&config, ("faulty", params), &[], 120, 500);
    assert_eq!(kf.current.state_status, LawStateStatus::Saved);
    assert_eq!(kf.current.state_bytes(), 121u64.to_le_bytes());
    assert_eq!(kf.current.params.as_str(), Ok(params));
    let fault = &after[(300 - 121) as usize];
    assert!(fault.flags & CommandStatus::LAW_FAULT != 0);
    assert!(fault.flags & CommandStatus::SAFE_LAW != 0);
    // From a keyframe after the fault: the safe law runs, stateless.
    let (kf, _) = assert_continues(&config, ("faulty", params), &[], 350, 520);
    assert_eq!(kf.current.kind, LawSlotKind::Safe);
    assert_eq!(kf.current.generation, 0);
    assert_eq!(kf.faults, 1);
}

/// The fixture FMU of `variant` in `dir`, mode 0644; `None` (with a note) where the C
/// compiler or FMPy's headers are missing.
fn fixture_fmu(dir: &Path, variant: &Variant) -> Option<PathBuf> {
    match fmu_fixture::build_c_law_fmu(dir, FmiVersion::Fmi2, variant) {
        Ok(path) => {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
            Some(path)
        }
        Err(skip) if skip.starts_with("SKIPPED") => {
            eprintln!("{skip}");
            None
        }
        Err(e) => panic!("the fixture FMU: {e}"),
    }
}

#[test]
fn an_fmu_law_continues_bit_for_bit_from_its_serialised_state() {
    let (dir, config) = plugin_config(&[]);
    let Some(fmu) = fixture_fmu(&dir.path, &Variant::default()) else {
        return;
    };
    let spec = fmu.display().to_string();
    // The keyframe inside the fixture's soft-start ramp (50 ms): its state matters.
    let (kf, _) = assert_continues(&config, (&spec, ""), &[], 20, 300);
    assert_eq!(kf.current.kind, LawSlotKind::Fmu);
    assert_eq!(kf.current.state_status, LawStateStatus::Saved);
    assert!(
        kf.current.state_len > 48,
        "skyloop's header and the FMU's bytes"
    );
}

/// Runs `spec` with `params` to tick `k` and takes its keyframe.
fn keyframe_of(
    loader: &LawLoader,
    config: &ControllerConfig,
    spec: &str,
    params: &str,
    k: u64,
) -> (Box<ControllerKeyframe>, Run) {
    let mut run = Run::start(loader, config, spec, params);
    let mut kf = Box::new(ControllerKeyframe::EMPTY);
    for tick in 0..=k {
        run.step(loader, &[], tick);
    }
    keyframe::capture(&mut run.runner, k, &mut kf);
    (kf, run)
}

/// Restores a fresh runner (started with passive) from `kf`; the error.
fn refusal(
    loader: &LawLoader,
    config: &ControllerConfig,
    kf: &ControllerKeyframe,
) -> KeyframeRestoreError {
    let mut run = Run::start(loader, config, "passive", "");
    keyframe::restore_into(&mut run.runner, loader, kf).unwrap_err()
}

#[test]
fn a_restore_is_refused_for_each_reason_with_the_reason() {
    let (dir, config) = plugin_config(&["passive", "faulty"]);
    let loader = loader(&config);
    let (good, _) = keyframe_of(&loader, &config, "faulty", "", 10);

    let mut kf = good.clone();
    kf.format = 99;
    let e = refusal(&loader, &config, &kf);
    assert!(
        matches!(e, KeyframeRestoreError::Format { found: 99, .. }),
        "{e}"
    );

    let mut kf = good.clone();
    kf.current.spec = FixedText::new("no-such-law", "spec").unwrap();
    match refusal(&loader, &config, &kf) {
        KeyframeRestoreError::LawUnavailable {
            slot, spec, reason, ..
        } => {
            assert_eq!((slot, spec.as_str()), (Slot::Current, "no-such-law"));
            assert!(reason.contains("libskyloop_law_no_such_law.so"), "{reason}");
        }
        e => panic!("{e}"),
    }

    let mut kf = good.clone();
    kf.current.sha256 = FixedText::new(&"0".repeat(64), "sha").unwrap();
    let e = refusal(&loader, &config, &kf);
    assert!(matches!(e, KeyframeRestoreError::OtherSha { .. }), "{e}");
    assert!(e.to_string().contains("another build"), "{e}");

    // The law refuses its state (the fixture's injected refusal).
    let (kf, _) = keyframe_of(
        &loader,
        &config,
        "faulty",
        "(state_fault: RestoreError)",
        10,
    );
    match refusal(&loader, &config, &kf) {
        KeyframeRestoreError::StateRefused { reason, .. } => {
            assert!(
                reason.ends_with("faulty: injected refusal of the state"),
                "{reason}"
            )
        }
        e => panic!("{e}"),
    }

    // A state larger than a keyframe holds.
    let (kf, _) = keyframe_of(&loader, &config, "faulty", "(state_bytes: 70000)", 10);
    assert_eq!(kf.current.state_status, LawStateStatus::TooLarge);
    assert_eq!(kf.current.state_size_bytes, 70_000);
    match refusal(&loader, &config, &kf) {
        KeyframeRestoreError::NotSerialisable { status, note, .. } => {
            assert_eq!(status, "too large");
            assert!(note.contains("70000 bytes"), "{note}");
        }
        e => panic!("{e}"),
    }

    // Parameters too large for the keyframe (padded with RON whitespace).
    let padded = format!("(current_a: 0.5){}", " ".repeat(9000));
    let (kf, _) = keyframe_of(&loader, &config, "faulty", &padded, 10);
    assert_eq!(
        kf.current.identity_status,
        LawIdentityStatus::ParamsTooLarge
    );
    let e = refusal(&loader, &config, &kf);
    assert!(
        matches!(
            e,
            KeyframeRestoreError::Identity {
                slot: Slot::Current,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("parameters were too large"), "{e}");

    // An FMU that cannot serialise its state.
    let variant = Variant {
        file_name: Some("unserialisable.fmu".into()),
        can_serialize_state: false,
        ..Variant::default()
    };
    if let Some(fmu) = fixture_fmu(&dir.path, &variant) {
        let (kf, _) = keyframe_of(&loader, &config, &fmu.display().to_string(), "", 10);
        assert_eq!(kf.current.state_status, LawStateStatus::NotSerialisable);
        match refusal(&loader, &config, &kf) {
            KeyframeRestoreError::NotSerialisable { status, note, .. } => {
                assert_eq!(status, "not serialisable");
                assert!(note.contains("canSerializeFMUstate"), "{note}");
            }
            e => panic!("{e}"),
        }
    }
}

#[test]
fn a_save_that_fails_takes_the_law_out_at_the_next_tick() {
    let (_dir, config) = plugin_config(&["passive", "faulty"]);
    let loader = loader(&config);
    for (params, needle) in [
        ("(state_fault: SaveError)", "faulty: injected error in save"),
        ("(state_fault: SavePanic)", "faulty: injected panic in save"),
        ("(state_fault: SaveAllocate)", "allocated"),
    ] {
        let (kf, mut run) = keyframe_of(&loader, &config, "faulty", params, 10);
        assert_eq!(
            kf.current.state_status,
            LawStateStatus::SaveFailed,
            "{params}"
        );
        let note = kf.current.note.as_str().unwrap();
        assert!(note.contains(needle), "{params}: {note}");
        let next = run.step(&loader, &[], 11);
        assert!(next.flags & CommandStatus::LAW_FAULT != 0, "{params}");
        assert!(next.flags & CommandStatus::SAFE_LAW != 0, "{params}");
        assert_eq!(run.runner.faults, 1);
        match refusal(&loader, &config, &kf) {
            KeyframeRestoreError::NotSerialisable { status, .. } => {
                assert_eq!(status, "save failed")
            }
            e => panic!("{params}: {e}"),
        }
    }
}
