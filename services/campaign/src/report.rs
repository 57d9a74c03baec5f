//! [`CampaignReport`]: a campaign's results compared law by law with passive on the same
//! road, its findings, its markdown table and its figures.
//!
//! A *case* is one road and vehicle (vehicle, contact model, class, speed); its laws'
//! metrics are means over the campaign's seeds. Changes are relative to passive in the
//! same case, in percent (negative: less than passive, i.e. better for every metric
//! here), except the time off the ground, whose change is in points of the drive.

use crate::cell::{speed_text, vehicle_label, CellMetrics, CellResult};
use crate::spec::CampaignSpec;
use serde::Serialize;
use skyloop_model::LawKind;
use skyloop_shared_types::config::{GroundContact, RoadClass};
use std::fmt::Write as _;

/// Two laws "differ" when a comfort or road-holding metric differs by more than this, %.
pub const NOTABLE_PCT: f64 = 2.0;

/// A campaign's comparisons.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignReport {
    /// What was run.
    pub spec: CampaignSpec,
    /// One entry per road and vehicle, in the campaign's order.
    pub cases: Vec<Case>,
    /// Where `skyhook-nonlinear` and `skyhook-linear` differ by more than
    /// [`NOTABLE_PCT`] in comfort or road holding (empty when they never do), and the
    /// largest difference seen.
    pub nonlinear_vs_linear: Contrast,
    /// Where `hybrid` holds the road better than `skyhook-nonlinear` (a smaller largest
    /// dynamic load coefficient), and its comfort there.
    pub hybrid_vs_skyhook: Contrast,
    /// Every drive.
    pub cells: Vec<CellResult>,
}

/// One road and vehicle, every law on it.
#[derive(Debug, Clone, Serialize)]
pub struct Case {
    /// The vehicle as listed.
    pub vehicle: String,
    /// The contact model.
    pub contact: GroundContact,
    /// The road class.
    pub class: RoadClass,
    /// The speed, m/s.
    pub speed_m_s: f64,
    /// Each law's metrics (mean over seeds) and change against passive, in the
    /// campaign's law order.
    pub laws: Vec<LawOnCase>,
}

/// One law on one case.
#[derive(Debug, Clone, Serialize)]
pub struct LawOnCase {
    /// The law's name.
    pub law: String,
    /// Its metrics, mean over the seeds.
    pub metrics: CellMetrics,
    /// Against passive on the same case.
    pub vs_passive: Change,
}

/// A law's metrics against another's on the same case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Change {
    /// Wk-weighted heave RMS, %.
    pub heave_wk_rms_pct: f64,
    /// Heave VDV, %.
    pub heave_vdv_pct: f64,
    /// Largest dynamic load coefficient, %.
    pub dlc_max_pct: f64,
    /// Mean dynamic load coefficient, %.
    pub dlc_mean_pct: f64,
    /// Largest fraction of the drive a wheel was off the ground, points (×100).
    pub off_ground_max_points: f64,
    /// Largest suspension travel, %.
    pub suspension_travel_pct: f64,
}

/// Cases where two laws compare notably, and the extreme over all cases.
#[derive(Debug, Clone, Serialize)]
pub struct Contrast {
    /// The law compared.
    pub first: String,
    /// The law it is compared against.
    pub second: String,
    /// Whether both were in the campaign (otherwise nothing was compared).
    pub compared: bool,
    /// Largest |difference| in comfort (Wk RMS), %, over all cases.
    pub largest_comfort_pct: f64,
    /// Largest |difference| in road holding (largest DLC), %, over all cases.
    pub largest_road_holding_pct: f64,
    /// The notable cases, each with `first` against `second`.
    pub cases: Vec<ContrastCase>,
}

/// A metric of a [`Change`] as the findings name it, and how to read it.
type FindingMetric = (&'static str, fn(&Change) -> f64);

/// Comfort: the Wk-weighted heave RMS.
const WK: FindingMetric = ("Wk", |c| c.heave_wk_rms_pct);
/// Road holding: the largest dynamic load coefficient.
const DLC: FindingMetric = ("DLC", |c| c.dlc_max_pct);

impl Contrast {
    /// The finding's line when the two laws were not both in the campaign.
    fn write_not_compared(&self, md: &mut String) {
        let _ = writeln!(
            md,
            "- {} against {}: not both in the campaign.",
            self.first, self.second
        );
    }

    /// One line per notable case: its change in the two `metrics`, in that order.
    fn write_cases(&self, md: &mut String, metrics: [FindingMetric; 2]) {
        let [(first, first_pct), (second, second_pct)] = metrics;
        for case in &self.cases {
            let _ = writeln!(
                md,
                "  - {}: {first} {:+.2} %, {second} {:+.2} %",
                case.case,
                first_pct(&case.change),
                second_pct(&case.change)
            );
        }
    }
}

/// One case of a [`Contrast`].
#[derive(Debug, Clone, Serialize)]
pub struct ContrastCase {
    /// The case as `vehicle, contact, class, speed`.
    pub case: String,
    /// `first` against `second`.
    pub change: Change,
}

fn pct(a: f64, b: f64) -> f64 {
    if b == 0.0 {
        if a == 0.0 {
            0.0
        } else {
            f64::INFINITY.copysign(a)
        }
    } else {
        100.0 * (a - b) / b.abs()
    }
}

impl Change {
    /// `a` against `b`.
    pub fn of(a: &CellMetrics, b: &CellMetrics) -> Self {
        Self {
            heave_wk_rms_pct: pct(a.heave_wk_rms_m_s2, b.heave_wk_rms_m_s2),
            heave_vdv_pct: pct(a.heave_vdv_m_s1_75, b.heave_vdv_m_s1_75),
            dlc_max_pct: pct(a.dlc_max, b.dlc_max),
            dlc_mean_pct: pct(a.dlc_mean, b.dlc_mean),
            off_ground_max_points: 100.0 * (a.off_ground_max - b.off_ground_max),
            suspension_travel_pct: pct(a.suspension_travel_max_m, b.suspension_travel_max_m),
        }
    }
}

/// The mean of some cells' metrics.
fn mean(cells: &[&CellMetrics]) -> CellMetrics {
    let n = cells.len() as f64;
    let m = |f: fn(&CellMetrics) -> f64| cells.iter().map(|c| f(c)).sum::<f64>() / n;
    CellMetrics {
        heave_wk_rms_m_s2: m(|c| c.heave_wk_rms_m_s2),
        heave_vdv_m_s1_75: m(|c| c.heave_vdv_m_s1_75),
        heave_acc_rms_m_s2: m(|c| c.heave_acc_rms_m_s2),
        pitch_acc_rms_rad_s2: m(|c| c.pitch_acc_rms_rad_s2),
        roll_acc_rms_rad_s2: m(|c| c.roll_acc_rms_rad_s2),
        suspension_travel_max_m: m(|c| c.suspension_travel_max_m),
        ground_force_min_n: cells
            .iter()
            .map(|c| c.ground_force_min_n)
            .fold(f64::INFINITY, f64::min),
        dlc_max: m(|c| c.dlc_max),
        dlc_mean: m(|c| c.dlc_mean),
        off_ground_max: m(|c| c.off_ground_max),
        lift_offs: cells.iter().map(|c| c.lift_offs).sum(),
        damper_power_mean_w: m(|c| c.damper_power_mean_w),
    }
}

impl CampaignReport {
    /// The comparisons of `results` (every cell of `spec`, in its order).
    pub fn new(spec: &CampaignSpec, results: Vec<CellResult>) -> Self {
        let mut cases = Vec::new();
        for vehicle in &spec.vehicles {
            for &contact in &spec.contacts {
                for &class in &spec.classes {
                    for &speed_m_s in &spec.speeds_m_s {
                        let of_case: Vec<&CellResult> = results
                            .iter()
                            .filter(|r| {
                                r.cell.vehicle == *vehicle
                                    && r.cell.contact == contact
                                    && r.cell.class == class
                                    && r.cell.speed_m_s.to_bits() == speed_m_s.to_bits()
                            })
                            .collect();
                        let law_mean = |law: &str| {
                            let of_law: Vec<&CellMetrics> = of_case
                                .iter()
                                .filter(|r| r.cell.law == law)
                                .map(|r| &r.metrics)
                                .collect();
                            mean(&of_law)
                        };
                        let passive = law_mean(LawKind::Passive.name());
                        let laws = spec
                            .laws
                            .iter()
                            .map(|law| {
                                let metrics = law_mean(law);
                                LawOnCase {
                                    law: law.clone(),
                                    vs_passive: Change::of(&metrics, &passive),
                                    metrics,
                                }
                            })
                            .collect();
                        cases.push(Case {
                            vehicle: vehicle.clone(),
                            contact,
                            class,
                            speed_m_s,
                            laws,
                        });
                    }
                }
            }
        }
        let nonlinear_vs_linear = contrast(
            &cases,
            LawKind::SkyhookNonlinear,
            LawKind::SkyhookLinear,
            |c| c.heave_wk_rms_pct.abs() > NOTABLE_PCT || c.dlc_max_pct.abs() > NOTABLE_PCT,
        );
        let hybrid_vs_skyhook = contrast(
            &cases,
            LawKind::HybridSkyhookGroundhook,
            LawKind::SkyhookNonlinear,
            |c| c.dlc_max_pct < 0.0,
        );
        Self {
            spec: spec.clone(),
            cases,
            nonlinear_vs_linear,
            hybrid_vs_skyhook,
            cells: results,
        }
    }

    /// The markdown report: the spec, a table per vehicle and contact model (passive's
    /// values, each other law's change against it), and the findings.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let others: Vec<&String> = self
            .spec
            .laws
            .iter()
            .filter(|l| *l != LawKind::Passive.name())
            .collect();
        let _ = writeln!(md, "# ISO 8608 campaign\n");
        let _ =
            writeln!(
            md,
            "{} drives: classes {}, speeds {} m/s, laws {}, seeds {}, vehicles {}, contact {}; \
             {} s each. Changes are against passive on the same road (mean over seeds): \
             Wk = ISO 2631 Wk-weighted heave RMS (comfort), DLC = largest dynamic load \
             coefficient of a wheel (road holding); negative is better.\n",
            self.cells.len(),
            list(self.spec.classes.iter().map(|c| format!("{c:?}"))),
            list(self.spec.speeds_m_s.iter().map(|&s| speed_text(s))),
            list(self.spec.laws.iter().cloned()),
            list(self.spec.seeds.iter().map(|s| s.to_string())),
            list(self.spec.vehicles.iter().map(|v| vehicle_label(v).to_string())),
            list(self.spec.contacts.iter().map(|c| c.name().to_string())),
            self.spec.duration_s
        );
        for vehicle in &self.spec.vehicles {
            for &contact in &self.spec.contacts {
                let _ = writeln!(
                    md,
                    "## {}, {} contact\n",
                    vehicle_label(vehicle),
                    contact.name()
                );
                let mut header = String::from(
                    "| class | speed m/s | passive Wk m/s² | passive DLC | passive off-ground % | passive min force kN |",
                );
                let mut rule = String::from("| --- | ---: | ---: | ---: | ---: | ---: |");
                for law in &others {
                    let _ = write!(header, " {law} ΔWk % | {law} ΔDLC % |");
                    rule.push_str(" ---: | ---: |");
                }
                let _ = writeln!(md, "{header}\n{rule}");
                for case in self
                    .cases
                    .iter()
                    .filter(|c| c.vehicle == *vehicle && c.contact == contact)
                {
                    let passive = &case.laws[self.law_index(LawKind::Passive.name())].metrics;
                    let mut row = format!(
                        "| {:?} | {} | {:.3} | {:.3} | {:.1} | {:.1} |",
                        case.class,
                        speed_text(case.speed_m_s),
                        passive.heave_wk_rms_m_s2,
                        passive.dlc_max,
                        100.0 * passive.off_ground_max,
                        passive.ground_force_min_n / 1000.0
                    );
                    for law in &others {
                        let change = &case.laws[self.law_index(law)].vs_passive;
                        let _ = write!(
                            row,
                            " {:+.1} | {:+.1} |",
                            change.heave_wk_rms_pct, change.dlc_max_pct
                        );
                    }
                    let _ = writeln!(md, "{row}");
                }
                md.push('\n');
            }
        }
        md.push_str(&self.findings());
        md
    }

    /// The findings as markdown.
    pub fn findings(&self) -> String {
        let mut md = String::from("## Findings\n\n");
        let c = &self.nonlinear_vs_linear;
        if !c.compared {
            c.write_not_compared(&mut md);
        } else if c.cases.is_empty() {
            let _ = writeln!(
                md,
                "- {} and {} never differ by more than {NOTABLE_PCT} % here: at most {:.2} % in \
                 comfort (Wk) and {:.2} % in road holding (DLC).",
                c.first, c.second, c.largest_comfort_pct, c.largest_road_holding_pct
            );
        } else {
            let _ = writeln!(
                md,
                "- {} against {} differ by more than {NOTABLE_PCT} % in {} of {} cases (at most \
                 {:.2} % in Wk, {:.2} % in DLC):",
                c.first,
                c.second,
                c.cases.len(),
                self.cases.len(),
                c.largest_comfort_pct,
                c.largest_road_holding_pct
            );
            c.write_cases(&mut md, [WK, DLC]);
        }
        let h = &self.hybrid_vs_skyhook;
        if !h.compared {
            h.write_not_compared(&mut md);
        } else {
            let _ = writeln!(
                md,
                "- {} holds the road better than {} (smaller largest DLC) in {} of {} cases; \
                 there its comfort (Wk) changes by {} against {}.",
                h.first,
                h.second,
                h.cases.len(),
                self.cases.len(),
                range_pct(h.cases.iter().map(|c| c.change.heave_wk_rms_pct)),
                h.second
            );
            h.write_cases(&mut md, [DLC, WK]);
        }
        md
    }

    fn law_index(&self, law: &str) -> usize {
        self.spec
            .laws
            .iter()
            .position(|l| l == law)
            .expect("a law of the campaign")
    }

    /// The figures a person would rather look at: each law's change in comfort and in
    /// road holding against passive over speed, a panel per class (a series per law and
    /// contact model, for the first vehicle), and comfort against road holding.
    pub fn figures(&self) -> Vec<Figure> {
        let vehicle = &self.spec.vehicles[0];
        let series_of = |class: RoadClass,
                         y: &dyn Fn(&LawOnCase) -> f64,
                         x: &dyn Fn(&Case, &LawOnCase) -> f64,
                         skip_passive: bool| {
            let mut series = Vec::new();
            for &contact in &self.spec.contacts {
                for (i, law) in self.spec.laws.iter().enumerate() {
                    if skip_passive && law == LawKind::Passive.name() {
                        continue;
                    }
                    let cases: Vec<&Case> = self
                        .cases
                        .iter()
                        .filter(|c| {
                            c.vehicle == *vehicle && c.contact == contact && c.class == class
                        })
                        .collect();
                    series.push(FigureSeries {
                        label: format!("{law}, {}", contact.name()),
                        x: cases.iter().map(|c| x(c, &c.laws[i])).collect(),
                        y: cases.iter().map(|c| y(&c.laws[i])).collect(),
                    });
                }
            }
            series
        };
        let speed = |c: &Case, _: &LawOnCase| c.speed_m_s;
        let per_class = |title: &str,
                         y_label: &str,
                         y: &dyn Fn(&LawOnCase) -> f64,
                         x_label: &str,
                         x: &dyn Fn(&Case, &LawOnCase) -> f64,
                         skip_passive: bool| {
            self.spec
                .classes
                .iter()
                .map(|&class| FigurePanel {
                    title: format!("class {class:?}: {title}"),
                    x_label: x_label.to_string(),
                    y_label: y_label.to_string(),
                    series: series_of(class, y, x, skip_passive),
                })
                .collect::<Vec<_>>()
        };
        vec![
            Figure {
                name: "comfort-vs-passive".into(),
                title: format!("Comfort against passive ({})", vehicle_label(vehicle)),
                panels: per_class(
                    "Wk heave RMS change",
                    "Wk RMS vs passive [%]",
                    &|l| l.vs_passive.heave_wk_rms_pct,
                    "speed [m/s]",
                    &speed,
                    true,
                ),
            },
            Figure {
                name: "road-holding-vs-passive".into(),
                title: format!("Road holding against passive ({})", vehicle_label(vehicle)),
                panels: per_class(
                    "largest DLC change",
                    "DLC max vs passive [%]",
                    &|l| l.vs_passive.dlc_max_pct,
                    "speed [m/s]",
                    &speed,
                    true,
                ),
            },
            Figure {
                name: "comfort-vs-road-holding".into(),
                title: format!(
                    "Comfort against road holding, points by speed ({})",
                    vehicle_label(vehicle)
                ),
                panels: per_class(
                    "Wk RMS over DLC",
                    "Wk heave RMS [m/s²]",
                    &|l| l.metrics.heave_wk_rms_m_s2,
                    "largest dynamic load coefficient [-]",
                    &|_, l| l.metrics.dlc_max,
                    false,
                ),
            },
        ]
    }
}

/// `first` against `second` on every case; the cases where `notable` holds.
fn contrast(
    cases: &[Case],
    first: LawKind,
    second: LawKind,
    notable: impl Fn(&Change) -> bool,
) -> Contrast {
    let mut out = Contrast {
        first: first.name().into(),
        second: second.name().into(),
        compared: false,
        largest_comfort_pct: 0.0,
        largest_road_holding_pct: 0.0,
        cases: Vec::new(),
    };
    for case in cases {
        let find = |k: LawKind| case.laws.iter().find(|l| l.law == k.name());
        let (Some(a), Some(b)) = (find(first), find(second)) else {
            continue;
        };
        out.compared = true;
        let change = Change::of(&a.metrics, &b.metrics);
        out.largest_comfort_pct = out.largest_comfort_pct.max(change.heave_wk_rms_pct.abs());
        out.largest_road_holding_pct = out.largest_road_holding_pct.max(change.dlc_max_pct.abs());
        if notable(&change) {
            out.cases.push(ContrastCase {
                case: format!(
                    "{}, {}, class {:?}, {} m/s",
                    vehicle_label(&case.vehicle),
                    case.contact.name(),
                    case.class,
                    speed_text(case.speed_m_s)
                ),
                change,
            });
        }
    }
    out
}

fn list(items: impl Iterator<Item = String>) -> String {
    items.collect::<Vec<_>>().join(", ")
}

/// "from a % to b %" over `values`, or "nothing" when empty.
fn range_pct(values: impl Iterator<Item = f64>) -> String {
    let values: Vec<f64> = values.collect();
    if values.is_empty() {
        return "nothing".into();
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    format!("{lo:+.1} % to {hi:+.1} %")
}

/// A figure: panels of line series, for the CLI's SVG writer.
#[derive(Debug, Clone, Serialize)]
pub struct Figure {
    /// File stem (`comfort-vs-passive`).
    pub name: String,
    /// Title above the panels.
    pub title: String,
    /// The panels.
    pub panels: Vec<FigurePanel>,
}

/// One panel of a [`Figure`].
#[derive(Debug, Clone, Serialize)]
pub struct FigurePanel {
    /// Caption above the chart.
    pub title: String,
    /// The x axis, with its unit.
    pub x_label: String,
    /// The y axis, with its unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<FigureSeries>,
}

/// One line of a [`FigurePanel`].
#[derive(Debug, Clone, Serialize)]
pub struct FigureSeries {
    /// The legend's text.
    pub label: String,
    /// X coordinates.
    pub x: Vec<f64>,
    /// Y coordinates, as many.
    pub y: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn change(heave_wk_rms_pct: f64, dlc_max_pct: f64) -> Change {
        Change {
            heave_wk_rms_pct,
            heave_vdv_pct: 0.0,
            dlc_max_pct,
            dlc_mean_pct: 0.0,
            off_ground_max_points: 0.0,
            suspension_travel_pct: 0.0,
        }
    }

    fn contrast(first: &str, second: &str, compared: bool, cases: usize) -> Contrast {
        Contrast {
            first: first.into(),
            second: second.into(),
            compared,
            largest_comfort_pct: 3.25,
            largest_road_holding_pct: -1.5,
            cases: (0..cases)
                .map(|i| ContrastCase {
                    case: format!("case {i}"),
                    change: change(1.0 + i as f64, -2.3 - i as f64),
                })
                .collect(),
        }
    }

    fn report(nonlinear_vs_linear: Contrast, hybrid_vs_skyhook: Contrast) -> CampaignReport {
        CampaignReport {
            spec: CampaignSpec::embedded(),
            cases: Vec::new(),
            nonlinear_vs_linear,
            hybrid_vs_skyhook,
            cells: Vec::new(),
        }
    }

    #[test]
    fn findings_name_each_case_with_its_two_metrics_in_the_contrast_s_order() {
        let r = report(
            contrast("skyhook-nonlinear", "skyhook-linear", true, 2),
            contrast("hybrid", "skyhook-nonlinear", true, 2),
        );
        assert_eq!(
            r.findings(),
            "## Findings\n\n\
             - skyhook-nonlinear against skyhook-linear differ by more than 2 % in 2 of 0 cases \
             (at most 3.25 % in Wk, -1.50 % in DLC):\n\
             \x20 - case 0: Wk +1.00 %, DLC -2.30 %\n\
             \x20 - case 1: Wk +2.00 %, DLC -3.30 %\n\
             - hybrid holds the road better than skyhook-nonlinear (smaller largest DLC) in 2 \
             of 0 cases; there its comfort (Wk) changes by +1.0 % to +2.0 % against \
             skyhook-nonlinear.\n\
             \x20 - case 0: DLC -2.30 %, Wk +1.00 %\n\
             \x20 - case 1: DLC -3.30 %, Wk +2.00 %\n"
        );
    }

    #[test]
    fn findings_say_when_a_contrast_was_not_run_or_found_nothing() {
        let r = report(
            contrast("skyhook-nonlinear", "skyhook-linear", true, 0),
            contrast("hybrid", "skyhook-nonlinear", false, 0),
        );
        assert_eq!(
            r.findings(),
            "## Findings\n\n\
             - skyhook-nonlinear and skyhook-linear never differ by more than 2 % here: at \
             most 3.25 % in comfort (Wk) and -1.50 % in road holding (DLC).\n\
             - hybrid against skyhook-nonlinear: not both in the campaign.\n"
        );
        let r = report(
            contrast("skyhook-nonlinear", "skyhook-linear", false, 0),
            contrast("hybrid", "skyhook-nonlinear", false, 0),
        );
        assert!(r
            .findings()
            .starts_with("## Findings\n\n- skyhook-nonlinear against skyhook-linear: not both"));
    }
}
