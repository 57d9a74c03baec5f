//! The observers' accuracy in the closed loop, from the plant's realistic sensors: RMSE of
//! the law's inputs against the truth on the bump and on an ISO 8608 class C road, NIS
//! consistency when the filter's road prior matches the road, bad sensor data rejected
//! without poisoning the estimate, and the closed-loop cost of estimating instead of
//! knowing the state.
//!
//! Bounds are the measured values (docs/results.md, "Observer") with a margin of about
//! 1.5×; a broken filter misses them by orders of magnitude (a wrong sign or a stiff
//! covariance step diverges to metres per second).

use crate::common;

use common::{configs, run, run_believing};
use skyloop_model::LawKind;
use skyloop_shared_types::config::{ChannelId, FaultConfig, FaultKind, ObserverKind};
use skyloop_shared_types::messages::{EstimateStatus, DEFLECTION0, HEAVE_ACCELERATION, PITCH_RATE};

#[test]
fn ekf_tracks_the_law_inputs_on_the_bump() {
    let (sensors, observer) = configs(ObserverKind::Ekf);
    for speed in [12.0, 16.0] {
        let r = run(
            "bump",
            Some(speed),
            None,
            LawKind::SkyhookNonlinear,
            &sensors,
            &observer,
        );
        let a = &r.accuracy;
        // Measured: ż 1.1e-3 (0.8e-3 above 0.5 Hz), φ̇ 6.6e-4, θ̇ 7.5e-4 rad/s, dampers
        // 0.012 (right, quiet) and 0.024 m/s (left, on the bump; truth RMS 0.09–0.12).
        assert!(a.rmse.heave_rate_m_s < 1.8e-3, "{speed} m/s: {a:?}");
        assert!(
            a.rmse_above_0_5_hz.heave_rate_m_s < 1.3e-3,
            "{speed} m/s: {a:?}"
        );
        assert!(a.rmse.pitch_rate_rad_s < 1.0e-3, "{speed} m/s: {a:?}");
        assert!(a.rmse.roll_rate_rad_s < 1.1e-3, "{speed} m/s: {a:?}");
        for (d, (&e, &t)) in a
            .rmse
            .damper_velocity_m_s
            .iter()
            .zip(&a.truth_rms.damper_velocity_m_s)
            .enumerate()
        {
            assert!(e < 0.036, "{speed} m/s damper {d}: {e}");
            if t > 0.05 {
                assert!(e < 0.3 * t, "{speed} m/s damper {d}: {e} of {t}");
            }
        }
        assert_eq!(a.covariance_resets, 0);
    }
}

#[test]
fn ekf_and_fixed_gain_track_an_iso8608_class_c_road() {
    for (kind, heave, damper) in [
        (ObserverKind::Ekf, 0.024, 0.043),
        (ObserverKind::Fixed, 0.023, 0.047),
    ] {
        let (sensors, observer) = configs(kind);
        let r = run(
            "iso8608",
            None,
            None,
            LawKind::SkyhookNonlinear,
            &sensors,
            &observer,
        );
        let a = &r.accuracy;
        // Measured (EKF, fixed): ż 0.016, 0.015 (0.008 above 0.5 Hz; truth RMS 0.026),
        // φ̇ 9.6e-4 (truth 0.010), θ̇ 1.9e-3, 1.5e-3 (truth 0.017), dampers 0.028, 0.031
        // (truth 0.16–0.18).
        assert!(a.rmse.heave_rate_m_s < heave, "{kind:?}: {a:?}");
        assert!(
            a.rmse_above_0_5_hz.heave_rate_m_s < 0.012,
            "{kind:?}: {a:?}"
        );
        assert!(a.rmse.pitch_rate_rad_s < 1.5e-3, "{kind:?}: {a:?}");
        assert!(a.rmse.roll_rate_rad_s < 2.8e-3, "{kind:?}: {a:?}");
        for (&e, &t) in a
            .rmse
            .damper_velocity_m_s
            .iter()
            .zip(&a.truth_rms.damper_velocity_m_s)
        {
            assert!(e < damper && e < 0.3 * t, "{kind:?}: {e} of {t}");
        }
    }
}

#[test]
fn nis_stays_in_its_chi_square_band_when_the_road_prior_matches_the_road() {
    // The iso8608 scenario is class C at 12 m/s: tell the filter so.
    let (sensors, mut observer) = configs(ObserverKind::Ekf);
    observer.road.roughness_m3 = 256e-6;
    observer.road.speed_m_s = 12.0;
    let r = run(
        "iso8608",
        None,
        Some(10.0),
        LawKind::SkyhookNonlinear,
        &sensors,
        &observer,
    );
    let nis = r.accuracy.nis;
    // Measured: NIS/dof 1.13, 91 % of ticks inside the per-tick 95 % band of χ²(17). A
    // consistent filter gives 1 and 95 %; the unmodelled road correlation between axles
    // and the quantisation make it slightly optimistic.
    assert_eq!(nis.mean_dof, 17.0);
    assert!((0.85..1.2).contains(&nis.mean_per_dof), "{nis:?}");
    assert!(nis.share_in_95_band > 0.88, "{nis:?}");
}

#[test]
fn bad_sensor_data_is_flagged_and_does_not_poison_the_filter() {
    let (mut sensors, observer) = configs(ObserverKind::Ekf);
    let clean = run(
        "bump",
        Some(12.0),
        None,
        LawKind::SkyhookNonlinear,
        &sensors,
        &observer,
    );
    // Faults inside the bump's response (the bump reaches axle 1 at about 0.5 s): the
    // pitch gyro reads NaN, the left axle-1 deflection (station 7) freezes, the
    // accelerometer saturates.
    let window = |channel, kind, from_s: f64| FaultConfig {
        channel,
        kind,
        from_s,
        until_s: from_s + 0.3,
    };
    sensors.faults = vec![
        window(ChannelId::PitchRate, FaultKind::NotANumber, 0.5),
        window(ChannelId::Deflection(7), FaultKind::Frozen, 0.6),
        window(ChannelId::HeaveAcceleration, FaultKind::Saturated, 0.7),
    ];
    let faulty = run(
        "bump",
        Some(12.0),
        None,
        LawKind::SkyhookNonlinear,
        &sensors,
        &observer,
    );
    let (frozen_after, tick_s) = (observer.frozen_after_samples as usize, 1e-3);
    for (k, e) in faulty.estimates.iter().enumerate() {
        let t = k as f64 * tick_s;
        let inside = |from: f64| t >= from && t < from + 0.3 - 1e-9;
        let bit = |i: usize| e.status.rejected_channels & (1 << i) != 0;
        assert!(e.state.is_finite(), "tick {k}");
        assert_eq!(bit(PITCH_RATE), inside(0.5), "tick {k}");
        assert_eq!(bit(HEAVE_ACCELERATION), inside(0.7), "tick {k}");
        if inside(0.5) {
            assert!(e.status.has(EstimateStatus::REJECTED_NON_FINITE));
            assert!(e.status.has(EstimateStatus::BAD_INPUT));
        }
        if inside(0.7) {
            assert!(e.status.has(EstimateStatus::REJECTED_SATURATED));
        }
        // Frozen: detected once the value has repeated `frozen_after` times.
        let frozen_from = 600 + frozen_after;
        if (frozen_from..899).contains(&k) {
            assert!(bit(DEFLECTION0 + 7), "tick {k}");
            assert!(e.status.has(EstimateStatus::REJECTED_FROZEN), "tick {k}");
        }
        if k >= 1000 {
            assert_eq!(e.status.rejected_channels, 0, "tick {k}: all live again");
        }
        assert_eq!(
            e.nis_dof,
            17 - e.status.rejected_channels.count_ones(),
            "tick {k}"
        );
    }
    // Not poisoned: the estimate stays about as good as without faults. The left axle-1
    // damper loses its own sensor for 0.3 s of the bump and is estimated from the model
    // meanwhile (measured 0.036 against 0.023 m/s); had the frozen value been believed,
    // it would be far worse (the run without the frozen check below).
    let (c, f) = (&clean.accuracy.rmse, &faulty.accuracy.rmse);
    assert!(f.heave_rate_m_s < 1.5 * c.heave_rate_m_s, "{f:?} vs {c:?}");
    assert!(
        f.pitch_rate_rad_s < 1.5 * c.pitch_rate_rad_s,
        "{f:?} vs {c:?}"
    );
    for d in [0, 1, 3] {
        assert!(
            f.damper_velocity_m_s[d] < 1.5 * c.damper_velocity_m_s[d],
            "{f:?} vs {c:?}"
        );
    }
    assert!(
        f.damper_velocity_m_s[2] < 2.0 * c.damper_velocity_m_s[2],
        "{f:?} vs {c:?}"
    );
    assert_eq!(faulty.accuracy.covariance_resets, 0);
}

#[test]
fn a_saturated_deflection_believed_would_poison_the_estimate() {
    // The left axle-1 deflection (station 7) sticks at the top of its range during the
    // bump. The observer rejects it; one told the sensor reaches 1 m believes it.
    let (mut sensors, observer) = configs(ObserverKind::Ekf);
    sensors.faults = vec![FaultConfig {
        channel: ChannelId::Deflection(7),
        kind: FaultKind::Saturated,
        from_s: 0.5,
        until_s: 0.8,
    }];
    let mut believed = sensors.clone();
    believed.deflection_m.range = (-1.0, 1.0);
    let law = LawKind::SkyhookNonlinear;
    let guarded = run("bump", Some(12.0), None, law, &sensors, &observer);
    let trusting = run_believing(
        "bump",
        Some(12.0),
        None,
        law,
        &sensors,
        &believed,
        &observer,
    );
    let rejected = guarded
        .estimates
        .iter()
        .filter(|e| e.status.has(EstimateStatus::REJECTED_SATURATED))
        .count();
    assert_eq!(rejected, 300, "every saturated sample rejected and flagged");
    let (g, t) = (&guarded.accuracy.rmse, &trusting.accuracy.rmse);
    assert!(
        t.damper_velocity_m_s[2] > 2.0 * g.damper_velocity_m_s[2]
            || t.heave_rate_m_s > 2.0 * g.heave_rate_m_s,
        "believed: {t:?}, rejected: {g:?}"
    );
}

#[test]
fn skyhook_fed_by_the_ekf_keeps_its_heave_improvement_on_the_bump() {
    // The improvement of skyhook-nonlinear over passive in heave RMS (Eq. 28), fed by
    // the truth and fed by the EKF; the issue allows losing at most 10 % of it.
    // Measured: kept 114, 116, 192, 150, 211 % at 12…16 m/s.
    for speed in [12.0, 13.0, 14.0, 15.0, 16.0] {
        let heave = |law, kind| {
            let (sensors, observer) = configs(kind);
            run("bump", Some(speed), None, law, &sensors, &observer)
                .metrics
                .heave_acc_rms
        };
        let passive = heave(LawKind::Passive, ObserverKind::Truth);
        let truth_fed = heave(LawKind::SkyhookNonlinear, ObserverKind::Truth);
        let ekf_fed = heave(LawKind::SkyhookNonlinear, ObserverKind::Ekf);
        let kept = (passive - ekf_fed) / (passive - truth_fed);
        assert!(
            passive > truth_fed,
            "{speed} m/s: the law improves heave at all"
        );
        assert!(
            kept >= 0.9,
            "{speed} m/s: kept {:.0} % of the improvement",
            100.0 * kept
        );
    }
}
