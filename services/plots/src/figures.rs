//! The figures: time responses in the spirit of Figs. 8–10 and of the bump runs, and
//! transmissibility curves in the spirit of Figs. 11–15. One function per kind of figure;
//! the layout of the panels is chosen from the scenario. `skyloop sim`, `paper`, `demo`
//! and `plot` draw with them.

use crate::{write_svg, Panel, PlotError, Scale, Series};
use skyloop_model::metrics::transmissibility::OUTPUTS;
use skyloop_model::{RunOutput, TickSample};
use skyloop_shared_types::config::{RoadConfig, ScenarioConfig, StepPattern};
use std::path::Path;

/// One run's signal, decimated so that its peaks survive ([`Series::decimated`]).
fn series(label: &str, samples: &[TickSample], value: impl Fn(&TickSample) -> f64) -> Series {
    let x: Vec<f64> = samples.iter().map(|s| s.time_s).collect();
    let y: Vec<f64> = samples.iter().map(value).collect();
    Series::decimated(label, &x, &y)
}

fn panel(
    title: &str,
    y_label: &str,
    runs: &[(&str, &RunOutput)],
    value: impl Fn(&TickSample) -> f64 + Copy,
) -> Panel {
    Panel {
        title: title.to_string(),
        x_label: "time [s]".to_string(),
        y_label: y_label.to_string(),
        x_scale: Scale::Linear,
        series: runs
            .iter()
            .map(|(label, out)| series(label, &out.samples, value))
            .collect(),
    }
}

/// Time response of one scenario for one or more laws.
pub fn time_response(
    path: &Path,
    scenario: &ScenarioConfig,
    runs: &[(&str, &RunOutput)],
) -> Result<(), PlotError> {
    let title = format!("{}: {}", scenario.name, scenario.description);
    let panels = match &scenario.road {
        RoadConfig::Step(s) => {
            let (name, unit, index) = match s.pattern {
                StepPattern::Heave => ("vertical displacement z", "m", 0),
                StepPattern::Pitch => ("pitch angle φ", "rad", 1),
                StepPattern::Roll => ("roll angle θ", "rad", 2),
            };
            vec![
                panel(
                    &format!("(a) {name}"),
                    &format!("[{unit}]"),
                    runs,
                    move |s| s.state.position[index],
                ),
                panel(
                    &format!("(b) rate of {name}"),
                    &format!("[{unit}/s]"),
                    runs,
                    move |s| s.state.velocity[index],
                ),
            ]
        }
        _ => vec![
            panel("heave acceleration", "[m/s²]", runs, |s| {
                s.body_acceleration[0]
            }),
            panel("pitch acceleration", "[rad/s²]", runs, |s| {
                s.body_acceleration[1]
            }),
            panel("roll acceleration", "[rad/s²]", runs, |s| {
                s.body_acceleration[2]
            }),
            panel("mean damper current", "[A]", runs, |s| {
                s.applied_current_a.iter().sum::<f64>() / 4.0
            }),
            panel(
                "smallest wheel-ground force of the 14 (≤ 0: off the ground)",
                "[kN]",
                runs,
                |s| {
                    s.ground_force_n
                        .iter()
                        .copied()
                        .fold(f64::INFINITY, f64::min)
                        / 1000.0
                },
            ),
        ],
    };
    let columns = if panels.len() > 2 { 2 } else { panels.len() };
    write_svg(path, &title, &panels, columns)
}

/// A recording's time response (`skyloop plot`): the body's accelerations and motion
/// from its Truth stream, and the damper currents the controller commanded beside those
/// the plant applied (they differ where a command was missed or held).
pub fn recording(path: &Path, title: &str, samples: &[TickSample]) -> Result<(), PlotError> {
    let one = |title: &str, unit: &str, value: fn(&TickSample) -> f64| Panel {
        title: title.to_string(),
        x_label: "time [s]".to_string(),
        y_label: unit.to_string(),
        x_scale: Scale::Linear,
        series: vec![series("recorded", samples, value)],
    };
    let mean = |c: &[f64; 4]| c.iter().sum::<f64>() / 4.0;
    let panels = vec![
        one("heave acceleration", "[m/s²]", |s| s.body_acceleration[0]),
        one("pitch acceleration", "[rad/s²]", |s| {
            s.body_acceleration[1]
        }),
        one("roll acceleration", "[rad/s²]", |s| s.body_acceleration[2]),
        Panel {
            title: "mean damper current".to_string(),
            x_label: "time [s]".to_string(),
            y_label: "[A]".to_string(),
            x_scale: Scale::Linear,
            series: vec![
                series("applied", samples, |s| mean(&s.applied_current_a)),
                series("commanded", samples, |s| mean(&s.commanded_current_a)),
            ],
        },
        one("heave z", "[m]", |s| s.state.position[0]),
        one("pitch φ", "[rad]", |s| s.state.position[1]),
    ];
    write_svg(path, title, &panels, 2)
}

/// One law's transmissibility curve: frequencies and dB of z, pitch and roll.
pub struct Curve<'a> {
    /// Law name.
    pub law: &'a str,
    /// Frequencies, Hz.
    pub freq_hz: &'a [f64],
    /// dB per output, in the order of [`OUTPUTS`].
    pub db: [&'a [f64]; 3],
}

/// Transmissibility of one excitation case: z, pitch and roll panels, log frequency axis.
pub fn transmissibility(path: &Path, title: &str, curves: &[Curve<'_>]) -> Result<(), PlotError> {
    let units = ["[dB re 1 m/m]", "[dB re 1 rad/m]", "[dB re 1 rad/m]"];
    let panels: Vec<Panel> = OUTPUTS
        .iter()
        .enumerate()
        .map(|(k, output)| Panel {
            title: format!("T {output}"),
            x_label: "frequency [Hz]".to_string(),
            y_label: units[k].to_string(),
            x_scale: Scale::Log,
            series: curves
                .iter()
                .map(|c| Series {
                    label: c.law.to_string(),
                    x: c.freq_hz.to_vec(),
                    y: c.db[k].to_vec(),
                })
                .collect(),
        })
        .collect();
    write_svg(path, title, &panels, 3)
}
