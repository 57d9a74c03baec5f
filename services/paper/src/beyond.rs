//! The beyond-the-paper part of `skyloop paper`, kept apart from the paper's tables and
//! figures: the hybrid skyhook–groundhook law beside passive and the nonlinear skyhook on
//! the bump and the sine sweeps (with the peaks near the body and wheel resonances), and
//! the wheel-hop sweep of the damped road wheels — `beyond_the_paper` in `paper.json` and
//! `beyond-the-paper.md`.

use crate::plan::{
    Runs, SweepPoints, WheelHopPoints, BEYOND_COMPARISON, BUMP_SPEEDS_M_S, WHEEL_HOP_CASE,
    WHEEL_HOP_DAMPERS, WHEEL_HOP_POINTS,
};
use crate::tables::{bump_json, transmissibility_json};
use serde_json::{json, Value};
use skyloop_model::laws::{groundhook_damping_n_s_m, HybridGains};
use skyloop_model::metrics::{damped_wheel_loads, Axis};
use skyloop_model::sweep::{band_peak, BandPeak, TransmissibilityPoint};
use skyloop_model::{LawKind, LawParams, VehicleModel};
use skyloop_shared_types::config::{ScenarioConfig, SineCase, SineRoad};
use skyloop_shared_types::stations::DAMPER_NAMES;
use std::fmt::Write as _;

/// Frequency band of the body resonances (heave 1.45 Hz, pitch 1.37 Hz, roll 1.97 Hz), Hz.
const BODY_BAND_HZ: (f64, f64) = (0.5, 4.0);
/// Frequency band of the wheel hop (10.88–10.91 Hz), Hz.
const WHEEL_BAND_HZ: (f64, f64) = (7.0, 15.0);

/// The hybrid law's gains as the `hybrid` law runs them in `skyloop paper`.
fn hybrid_gains_json(model: &VehicleModel) -> Value {
    let gains = HybridGains::default();
    json!({
        "skyhook_share": gains.skyhook_share,
        "groundhook_zeta": gains.groundhook_zeta,
        "groundhook_damping_n_s_m":
            groundhook_damping_n_s_m(&LawParams::from_model(model), gains.groundhook_zeta),
    })
}

/// The bump rows of `beyond_the_paper`: those of `bump` for [`BEYOND_COMPARISON`], plus
/// the wheel-to-ground force at the damped road wheels and the run's road holding
/// (lift-offs, longest time off the ground, largest DLC; `skyloop_model::metrics::road_holding`).
fn beyond_bump_json(model: &VehicleModel, bumps: &[ScenarioConfig], runs: &Runs) -> Value {
    let mut rows = bump_json(model, bumps, runs, &BEYOND_COMPARISON);
    if let Value::Array(rows) = &mut rows {
        let keys = (0..bumps.len()).flat_map(|i| BEYOND_COMPARISON.map(|law| (i, law)));
        for (row, key) in rows.iter_mut().zip(keys) {
            let loads = damped_wheel_loads(model, &runs[&key].samples);
            row["damped_wheel_ground_force_min_n"] = json!(loads.ground_force_min_n);
            row["damped_wheel_dynamic_load_rms_n"] = json!(loads.dynamic_load_rms_n);
            let m = &runs[&key].metrics;
            row["lift_off_events_total"] = json!(m.lift_off_events_total);
            row["time_off_ground_max_s"] = json!(m.time_off_ground_max_s);
            row["max_dynamic_load_coefficient_ratio"] = json!(m.dynamic_load_coefficient_max);
        }
    }
    rows
}

/// `beyond_the_paper` of `paper.json`: the hybrid law beside passive and the nonlinear
/// skyhook on the bump and the sine sweeps, and the wheel-hop sweep of the damped wheels.
pub fn beyond_json(
    model: &VehicleModel,
    bumps: &[ScenarioConfig],
    bump_runs: &Runs,
    freqs: &[f64],
    points: &SweepPoints,
    sine: &SineRoad,
    wheel_hop: &WheelHopPoints,
) -> Value {
    let mut peaks = Vec::new();
    for case in SineCase::ALL {
        for law in BEYOND_COMPARISON {
            for axis in Axis::ALL {
                let db = |i: usize| points[&(case.paper_figure(), law, i)].db[axis.index()];
                let body = band_peak(freqs, db, BODY_BAND_HZ);
                let wheel = band_peak(freqs, db, WHEEL_BAND_HZ);
                peaks.push(json!({
                    "case": case.name(),
                    "law": law.name(),
                    "output": axis.name(),
                    "body_band_hz": [BODY_BAND_HZ.0, BODY_BAND_HZ.1],
                    "body_peak_db": body.db,
                    "body_peak_hz": body.frequency_hz,
                    "wheel_band_hz": [WHEEL_BAND_HZ.0, WHEEL_BAND_HZ.1],
                    "wheel_peak_db": wheel.db,
                    "wheel_peak_hz": wheel.frequency_hz,
                }));
            }
        }
    }
    let hop_hz: Vec<f64> = (0..WHEEL_HOP_POINTS)
        .map(|i| wheel_hop[&(LawKind::Passive, i)].frequency_hz)
        .collect();
    let mut hop = Vec::new();
    for law in BEYOND_COMPARISON {
        let pts: Vec<&TransmissibilityPoint> = (0..WHEEL_HOP_POINTS)
            .map(|i| &wheel_hop[&(law, i)])
            .collect();
        let outputs = [
            format!("wheel {}", DAMPER_NAMES[WHEEL_HOP_DAMPERS[0]]),
            format!("wheel {}", DAMPER_NAMES[WHEEL_HOP_DAMPERS[1]]),
            "z".to_string(),
        ];
        for (k, output) in outputs.iter().enumerate() {
            hop.push(json!({
                "case": WHEEL_HOP_CASE.name(),
                "law": law.name(),
                "output": output,
                "freq_hz": hop_hz,
                "db": pts.iter().map(|p| p.db[k]).collect::<Vec<_>>(),
                "converged": pts.iter().map(|p| p.converged).collect::<Vec<_>>(),
                "peak_db": pts.iter().map(|p| p.db[k]).fold(f64::NEG_INFINITY, f64::max),
            }));
        }
    }
    json!({
        "ground_contact": model.ground_contact.name(),
        "hybrid": {
            "law": LawKind::HybridSkyhookGroundhook.name(),
            "gains": hybrid_gains_json(model),
            "compared_with": BEYOND_COMPARISON.map(LawKind::name),
            "bump": beyond_bump_json(model, bumps, bump_runs),
            "transmissibility": transmissibility_json(freqs, points, sine, &BEYOND_COMPARISON),
            "transmissibility_peaks": peaks,
            "wheel_hop": hop,
        }
    })
}

/// `beyond-the-paper.md`: the hybrid law beside passive and the nonlinear skyhook, in the
/// layout of Tables 2–4, then the transmissibility peaks near the body and wheel
/// resonances and the wheel-hop sweep of the damped wheels.
pub fn beyond_markdown(
    model: &VehicleModel,
    runs: &Runs,
    freqs: &[f64],
    points: &SweepPoints,
    wheel_hop: &WheelHopPoints,
) -> String {
    let gains = HybridGains::default();
    let c_gnd = groundhook_damping_n_s_m(&LawParams::from_model(model), gains.groundhook_zeta);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Beyond the paper: hybrid skyhook–groundhook\n\n`hybrid`: F = α·F_sky + (1 − α)·F_gnd per damper, α = {}, ζ_g = {} (c_gnd = {c_gnd:.0} N·s/m), \
         compared with `passive` and `skyhook-nonlinear`.",
        gains.skyhook_share, gains.groundhook_zeta
    );
    let titles = [
        (
            Axis::Heave,
            "Bump: vertical acceleration of the body",
            "m/s²",
        ),
        (Axis::Pitch, "Bump: angular acceleration, pitch", "rad/s²"),
        (Axis::Roll, "Bump: angular acceleration, roll", "rad/s²"),
    ];
    for (axis, title, unit) in titles {
        let _ = writeln!(md, "\n### {title} [{unit}]\n");
        let _ = writeln!(
            md,
            "| V [m/s] | passive RMS | passive max | nonlinear RMS | nonlinear max | hybrid RMS | hybrid max | hybrid vs nonlinear RMS | hybrid vs passive RMS |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
        for (i, &v) in BUMP_SPEEDS_M_S.iter().enumerate() {
            let pick = |law: LawKind| runs[&(i, law)].metrics.acceleration_rms_max(axis);
            let [p, n, h] = BEYOND_COMPARISON.map(pick);
            let _ = writeln!(
                md,
                "| {v:.0} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:+.1} % | {:+.1} % |",
                p.0,
                p.1,
                n.0,
                n.1,
                h.0,
                h.1,
                100.0 * (h.0 / n.0 - 1.0),
                100.0 * (h.0 / p.0 - 1.0)
            );
        }
    }
    let _ = writeln!(
        md,
        "\n### Bump: wheel-to-ground forces [N], {} contact (negative: the bilateral tyre in tension)\n",
        model.ground_contact.name()
    );
    let _ = writeln!(
        md,
        "| V [m/s] | min, 14 wheels: passive | nonlinear | hybrid | min, 4 damped wheels: passive | nonlinear | hybrid | dynamic RMS, 4 damped wheels: passive | nonlinear | hybrid |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for (i, &v) in BUMP_SPEEDS_M_S.iter().enumerate() {
        let all = BEYOND_COMPARISON.map(|law| runs[&(i, law)].metrics.ground_force_min_n);
        let damped =
            BEYOND_COMPARISON.map(|law| damped_wheel_loads(model, &runs[&(i, law)].samples));
        let _ = writeln!(
            md,
            "| {v:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} | {:.0} |",
            all[0],
            all[1],
            all[2],
            damped[0].ground_force_min_n,
            damped[1].ground_force_min_n,
            damped[2].ground_force_min_n,
            damped[0].dynamic_load_rms_n,
            damped[1].dynamic_load_rms_n,
            damped[2].dynamic_load_rms_n
        );
    }
    let _ = writeln!(
        md,
        "\n### Transmissibility of the body heave z: peaks near the body ({}–{} Hz) and wheel ({}–{} Hz) resonances [dB @ Hz]\n",
        BODY_BAND_HZ.0, BODY_BAND_HZ.1, WHEEL_BAND_HZ.0, WHEEL_BAND_HZ.1
    );
    let _ = writeln!(
        md,
        "| case (fig.) | passive body | nonlinear body | hybrid body | passive wheel | nonlinear wheel | hybrid wheel |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for case in SineCase::ALL {
        let fig = case.paper_figure();
        let heave = Axis::Heave.index();
        let peak =
            |law: LawKind, band| band_peak(freqs, |i| points[&(fig, law, i)].db[heave], band);
        let body = BEYOND_COMPARISON.map(|law| peak(law, BODY_BAND_HZ));
        let wheel = BEYOND_COMPARISON.map(|law| peak(law, WHEEL_BAND_HZ));
        let cell = |p: BandPeak| format!("{:+.1} @ {:.2}", p.db, p.frequency_hz);
        let _ = writeln!(
            md,
            "| {} ({fig}) | {} | {} | {} | {} | {} | {} |",
            case.name(),
            cell(body[0]),
            cell(body[1]),
            cell(body[2]),
            cell(wheel[0]),
            cell(wheel[1]),
            cell(wheel[2])
        );
    }
    let names = WHEEL_HOP_DAMPERS.map(|d| DAMPER_NAMES[d]);
    let _ = writeln!(
        md,
        "\n### Wheel hop: transmissibility of the damped road wheels {} and {} and of the body heave, {} sine [dB re 1 m/m]\n",
        names[0],
        names[1],
        WHEEL_HOP_CASE.name()
    );
    let _ = writeln!(
        md,
        "| f [Hz] | passive {0} | nonlinear {0} | hybrid {0} | passive {1} | nonlinear {1} | hybrid {1} | passive z | nonlinear z | hybrid z |",
        names[0], names[1]
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    let mut peak = [[f64::NEG_INFINITY; 3]; 3];
    for i in 0..WHEEL_HOP_POINTS {
        let p = BEYOND_COMPARISON.map(|law| wheel_hop[&(law, i)]);
        let mut row = format!("| {:.2} |", p[0].frequency_hz);
        for (k, peak_k) in peak.iter_mut().enumerate() {
            for (pl, peak_kl) in p.iter().zip(peak_k.iter_mut()) {
                let _ = write!(
                    row,
                    " {:+.2}{} |",
                    pl.db[k],
                    if pl.converged { "" } else { "*" }
                );
                *peak_kl = peak_kl.max(pl.db[k]);
            }
        }
        let _ = writeln!(md, "{row}");
    }
    let mut row = "| **peak** |".to_string();
    for pk in &peak {
        for v in pk {
            let _ = write!(row, " **{v:+.2}** |");
        }
    }
    let _ = writeln!(md, "{row}");
    let _ = writeln!(
        md,
        "\n`*`: the point reached the time limit before two successive windows agreed (the last window is shown)."
    );
    md
}
