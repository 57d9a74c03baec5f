//! What `skyloop paper` runs: the experiments (the paper's steps, bumps and sine sweeps,
//! and the beyond-the-paper laws and wheel-hop sweep), as a list of independent jobs,
//! longest first, and the results gathered back by experiment.

use crate::error::PaperError;
use skyloop_model::checks::check_scenario;
use skyloop_model::metrics::transmissibility::log_spaced_hz;
use skyloop_model::metrics::Axis;
use skyloop_model::sweep::{
    transmissibility_point, Response, SineExcitation, TransmissibilityPoint,
};
use skyloop_model::{simulate, LawKind, RunOutput, VehicleModel};
use skyloop_shared_types::config::{embedded, RoadConfig, ScenarioConfig, SineCase, SineRoad};
use skyloop_shared_types::stations::DAMPER_STATIONS;
use std::collections::BTreeMap;

/// Bump speeds of Tables 2–4, m/s.
pub const BUMP_SPEEDS_M_S: [f64; 5] = [12.0, 13.0, 14.0, 15.0, 16.0];
/// The step scenarios of Figs. 8–10.
pub const STEP_SCENARIOS: [(&str, u32); 3] =
    [("step-heave", 8), ("step-pitch", 9), ("step-roll", 10)];

/// Laws beyond the paper: run on the bump and the sine sweeps, reported apart.
pub const BEYOND_LAWS: [LawKind; 1] = [LawKind::HybridSkyhookGroundhook];
/// The comparison of the beyond-the-paper part: passive, the paper's law, the hybrid.
pub const BEYOND_COMPARISON: [LawKind; 3] = [
    LawKind::Passive,
    LawKind::SkyhookNonlinear,
    LawKind::HybridSkyhookGroundhook,
];
/// The wheel-hop sweep of the damped road wheels: front-axle sine, 9.5–12.5 Hz in
/// 0.25 Hz steps.
pub const WHEEL_HOP_CASE: SineCase = SineCase::FrontAxle;
pub const WHEEL_HOP_POINTS: usize = 13;
pub const WHEEL_HOP_MIN_HZ: f64 = 9.5;
pub const WHEEL_HOP_STEP_HZ: f64 = 0.25;
/// Damper slots of the road wheels the front-axle sine drives (right-1, left-1).
pub const WHEEL_HOP_DAMPERS: [usize; 2] = [0, 2];
/// What the wheel-hop sweep measures: the road wheels of [`WHEEL_HOP_DAMPERS`] and the
/// body heave.
pub const WHEEL_HOP_RESPONSES: [Response; 3] = [
    Response::Wheel(DAMPER_STATIONS[WHEEL_HOP_DAMPERS[0]]),
    Response::Wheel(DAMPER_STATIONS[WHEEL_HOP_DAMPERS[1]]),
    Response::Body(Axis::Heave),
];

/// Runs by (scenario index, law).
pub type Runs = BTreeMap<(usize, LawKind), Box<RunOutput>>;
/// Sine-sweep points by (paper figure, law, frequency index).
pub type SweepPoints = BTreeMap<(u32, LawKind, usize), TransmissibilityPoint>;
/// Wheel-hop points by (law, frequency index), in the order of [`WHEEL_HOP_RESPONSES`].
pub type WheelHopPoints = BTreeMap<(LawKind, usize), TransmissibilityPoint>;

/// One independent simulation.
#[derive(Debug, Clone)]
pub enum Job {
    Step {
        index: usize,
        law: LawKind,
    },
    Bump {
        index: usize,
        law: LawKind,
    },
    Sine {
        case: SineCase,
        law: LawKind,
        freq_index: usize,
    },
    WheelHop {
        law: LawKind,
        freq_index: usize,
    },
}

/// What a job gives.
pub enum JobResult {
    Run(Box<RunOutput>),
    Point(TransmissibilityPoint),
}

/// The scenarios, the frequencies and the jobs of one `skyloop paper`.
pub struct Plan {
    /// The step scenarios, in the order of [`STEP_SCENARIOS`].
    pub steps: Vec<ScenarioConfig>,
    /// The bump at each of [`BUMP_SPEEDS_M_S`].
    pub bumps: Vec<ScenarioConfig>,
    /// The sine scenario's road (amplitude, ramp, sweep).
    pub sine: SineRoad,
    /// The frequencies of the sine sweeps, Hz.
    pub freqs: Vec<f64>,
    /// The frequencies of the wheel-hop sweep, Hz.
    pub wheel_hop_hz: Vec<f64>,
    /// Every job, longest first (low-frequency sine points), so that the cores finish
    /// together.
    pub jobs: Vec<Job>,
}

/// The results of a [`Plan`], by experiment.
pub struct Results {
    pub step_runs: Runs,
    pub bump_runs: Runs,
    pub points: SweepPoints,
    pub wheel_hop: WheelHopPoints,
}

impl Plan {
    /// The paper's roads on `model` (none may lift a wheel off), with `frequencies` per
    /// sine sweep (default: the sine scenario's sweep count).
    pub fn new(model: &VehicleModel, frequencies: Option<u32>) -> Result<Self, PaperError> {
        let checked = |name: &str| -> Result<ScenarioConfig, PaperError> {
            let s = embedded::scenario_loaded(name)?;
            check_scenario(model, &s, None)?;
            Ok(s.into_inner())
        };
        let steps: Vec<ScenarioConfig> = STEP_SCENARIOS
            .iter()
            .map(|(name, _)| checked(name))
            .collect::<Result<_, PaperError>>()?;
        let bumps: Vec<ScenarioConfig> = BUMP_SPEEDS_M_S
            .iter()
            .map(|&v| {
                let mut s = checked("bump")?;
                s.set_speed_m_s(v).map_err(PaperError::Speed)?;
                Ok(s)
            })
            .collect::<Result<_, PaperError>>()?;
        let sine = match checked("sine")?.road {
            RoadConfig::Sine(s) => s,
            _ => return Err(PaperError::NotASineRoad),
        };
        // Within [2, 1000]: `--frequencies` by the CLI, the sweep's count by the configuration.
        let count = frequencies.unwrap_or(sine.sweep.count);
        let freqs = log_spaced_hz(sine.sweep.min_hz, sine.sweep.max_hz, count as usize);
        let wheel_hop_hz: Vec<f64> = (0..WHEEL_HOP_POINTS)
            .map(|i| WHEEL_HOP_MIN_HZ + WHEEL_HOP_STEP_HZ * i as f64)
            .collect();
        let jobs = jobs(bumps.len(), steps.len(), freqs.len(), wheel_hop_hz.len());
        Ok(Self {
            steps,
            bumps,
            sine,
            freqs,
            wheel_hop_hz,
            jobs,
        })
    }

    /// Runs one job on `model`.
    pub fn run(&self, model: &VehicleModel, job: &Job) -> JobResult {
        let sweep = &self.sine.sweep;
        match job {
            Job::Step { index, law } => {
                JobResult::Run(Box::new(simulate(model, &self.steps[*index], *law)))
            }
            Job::Bump { index, law } => {
                JobResult::Run(Box::new(simulate(model, &self.bumps[*index], *law)))
            }
            Job::Sine {
                case,
                law,
                freq_index,
            } => JobResult::Point(transmissibility_point(
                model,
                *law,
                &SineExcitation::of(&self.sine, *case, self.freqs[*freq_index]),
                sweep,
                Response::BODY,
            )),
            Job::WheelHop { law, freq_index } => JobResult::Point(transmissibility_point(
                model,
                *law,
                &SineExcitation::of(&self.sine, WHEEL_HOP_CASE, self.wheel_hop_hz[*freq_index]),
                sweep,
                WHEEL_HOP_RESPONSES,
            )),
        }
    }

    /// Sorts `results` (in the order of [`Plan::jobs`]) by experiment.
    pub fn gather(&self, results: Vec<JobResult>) -> Results {
        let mut out = Results {
            step_runs: BTreeMap::new(),
            bump_runs: BTreeMap::new(),
            points: BTreeMap::new(),
            wheel_hop: BTreeMap::new(),
        };
        for (job, result) in self.jobs.iter().zip(results) {
            match (job, result) {
                (Job::Step { index, law }, JobResult::Run(r)) => {
                    out.step_runs.insert((*index, *law), r);
                }
                (Job::Bump { index, law }, JobResult::Run(r)) => {
                    out.bump_runs.insert((*index, *law), r);
                }
                (
                    Job::Sine {
                        case,
                        law,
                        freq_index,
                    },
                    JobResult::Point(p),
                ) => {
                    out.points
                        .insert((case.paper_figure(), *law, *freq_index), p);
                }
                (Job::WheelHop { law, freq_index }, JobResult::Point(p)) => {
                    out.wheel_hop.insert((*law, *freq_index), p);
                }
                _ => unreachable!("every job kind returns its own result kind"),
            }
        }
        out
    }
}

/// The jobs, longest first: the sine sweeps of the paper's laws and those beyond it, the
/// wheel-hop sweep, the bumps, the steps.
fn jobs(bumps: usize, steps: usize, freqs: usize, wheel_hop_freqs: usize) -> Vec<Job> {
    // The paper's laws and, for the bump and the sine sweeps, those beyond it.
    let swept_laws: Vec<LawKind> = LawKind::PAPER.into_iter().chain(BEYOND_LAWS).collect();
    let mut jobs = Vec::new();
    for freq_index in 0..freqs {
        for case in SineCase::ALL {
            for &law in &swept_laws {
                jobs.push(Job::Sine {
                    case,
                    law,
                    freq_index,
                });
            }
        }
    }
    for freq_index in 0..wheel_hop_freqs {
        for law in BEYOND_COMPARISON {
            jobs.push(Job::WheelHop { law, freq_index });
        }
    }
    for index in 0..bumps {
        for &law in &swept_laws {
            jobs.push(Job::Bump { index, law });
        }
    }
    for index in 0..steps {
        for law in LawKind::PAPER {
            jobs.push(Job::Step { index, law });
        }
    }
    jobs
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::stations::{station_index, Side};

    #[test]
    fn every_law_is_either_the_papers_or_reported_beyond_it() {
        for law in LawKind::ALL {
            assert!(
                law.is_paper() != BEYOND_LAWS.contains(&law),
                "{law} must be in exactly one of LawKind::PAPER and BEYOND_LAWS"
            );
        }
        assert_eq!(LawKind::PAPER.len() + BEYOND_LAWS.len(), LawKind::ALL.len());
        for law in BEYOND_LAWS {
            assert!(BEYOND_COMPARISON.contains(&law));
        }
    }

    #[test]
    fn wheel_hop_sweep_spans_the_wheel_hop_modes_on_the_damped_front_wheels() {
        let last = WHEEL_HOP_MIN_HZ + WHEEL_HOP_STEP_HZ * (WHEEL_HOP_POINTS - 1) as f64;
        assert!(
            WHEEL_HOP_MIN_HZ < 10.88 && last > 10.91,
            "{WHEEL_HOP_MIN_HZ}..{last}"
        );
        assert_eq!(
            WHEEL_HOP_DAMPERS.map(|d| DAMPER_STATIONS[d]),
            [station_index(Side::Right, 0), station_index(Side::Left, 0)]
        );
        assert_eq!(
            WHEEL_HOP_RESPONSES[..2],
            WHEEL_HOP_DAMPERS.map(|d| Response::Wheel(DAMPER_STATIONS[d]))
        );
    }

    #[test]
    fn every_job_kind_is_planned_once_per_experiment_point() {
        let jobs = jobs(5, 3, 4, 13);
        let count = |f: fn(&Job) -> bool| jobs.iter().filter(|j| f(j)).count();
        let swept = LawKind::PAPER.len() + BEYOND_LAWS.len();
        assert_eq!(
            count(|j| matches!(j, Job::Sine { .. })),
            4 * SineCase::ALL.len() * swept
        );
        assert_eq!(
            count(|j| matches!(j, Job::WheelHop { .. })),
            13 * BEYOND_COMPARISON.len()
        );
        assert_eq!(count(|j| matches!(j, Job::Bump { .. })), 5 * swept);
        assert_eq!(
            count(|j| matches!(j, Job::Step { .. })),
            3 * LawKind::PAPER.len()
        );
        assert!(matches!(jobs[0], Job::Sine { freq_index: 0, .. }));
    }
}
