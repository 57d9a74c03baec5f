//! Configuration rules that need the vehicle model, and the one entry point that runs
//! every rule spanning files before a loop (or a simulation) starts.
//!
//! The rules that compare two files directly live in
//! `skyloop_shared_types::config::cross`; the scenario's road is checked here because
//! its limit comes from the vehicle's static equilibrium. Every error names the file,
//! line and field of the offending value, and says what the limit is and where it comes
//! from.

use crate::integrator::RoadSource;
use crate::road::Road;
use crate::tick_sample::tick_count;
use crate::vehicle::{station_name, ModelError, RoadInput, VehicleModel};
use skyloop_shared_types::config::cross::{
    check_observer_current, check_real_time_tick, check_safe_current, check_sensor_noise,
};
use skyloop_shared_types::config::{
    check_keyframe_period, ConfigError, Loaded, LoopConfig, ObserverConfig, RoadConfig,
    ScenarioConfig, SensorConfig, StepPattern, VehicleConfig,
};
use skyloop_shared_types::stations::NUM_STATIONS;

/// What a process has loaded, for [`check_loop_setup`]. The vehicle is always there;
/// each other file is checked against it when present.
#[derive(Debug, Clone, Copy)]
pub struct LoopSetup<'a> {
    /// The vehicle configuration.
    pub vehicle: &'a Loaded<VehicleConfig>,
    /// The loop configuration (plant, controller, `skyloop run`).
    pub loop_config: Option<&'a Loaded<LoopConfig>>,
    /// The scenario (plant, `skyloop run`, `sim`, `estimate`).
    pub scenario: Option<&'a Loaded<ScenarioConfig>>,
    /// The sensor set (plant, observer, `skyloop run`, `estimate`).
    pub sensors: Option<&'a Loaded<SensorConfig>>,
    /// The observer configuration (observer, `skyloop run`).
    pub observer: Option<&'a Loaded<ObserverConfig>>,
    /// The road already generated for `scenario` (the plant's), so that an ISO 8608
    /// road is not generated twice; `None`: generated here when needed.
    pub road: Option<&'a Road>,
    /// The three-process loop runs in real time (not lockstep, not the offline
    /// simulator): the tick must be one the loop can hold.
    pub real_time: bool,
}

/// Every rule that spans the files of `setup`, in this order, returning the first
/// refusal:
///
/// 1. the vehicle has a plausible static equilibrium ([`VehicleModel::from_loaded`]);
/// 2. loop vs vehicle: `safe_current_a` within [0, i_max] ([`check_safe_current`]),
///    `keyframe_every_s` a whole number of ticks ([`check_keyframe_period`]);
/// 3. real time only: `tick_period_s` ≥ 0.5 ms ([`check_real_time_tick`]);
/// 4. sensors vs the tick: per-sample noise within each range ([`check_sensor_noise`]);
/// 5. observer vs vehicle: `fixed_gain_current_a` within the damper's current range
///    ([`check_observer_current`]);
/// 6. scenario vs vehicle: no road drop deeper than a wheel's loaded travel
///    ([`check_scenario`]).
///
/// Each file has already passed its own rules when it loaded. The error is
/// [`ModelError::Config`] (file:line:field of the offending value) for rules 2–6, and the
/// model's own error for rule 1. Costs one static-equilibrium solve, and for an ISO 8608
/// scenario one generation of its road (as the simulation does).
pub fn check_loop_setup(setup: &LoopSetup<'_>) -> Result<(), ModelError> {
    let vehicle = setup.vehicle;
    let model = VehicleModel::from_loaded(vehicle)?;
    if let Some(loop_config) = setup.loop_config {
        check_safe_current(loop_config, vehicle)?;
        check_keyframe_period(loop_config, vehicle)?;
    }
    if setup.real_time {
        check_real_time_tick(vehicle)?;
    }
    if let Some(sensors) = setup.sensors {
        check_sensor_noise(sensors, vehicle.tick_period_s)?;
    }
    if let Some(observer) = setup.observer {
        check_observer_current(observer, vehicle)?;
    }
    if let Some(scenario) = setup.scenario {
        check_scenario(&model, scenario, setup.road)?;
    }
    Ok(())
}

/// The rules an in-process run (`skyloop sim`, `skyloop estimate`) checks on the model it
/// has built: the scenario's road against the vehicle ([`check_scenario`]) and the
/// sensors' noise against the tick ([`check_sensor_noise`]). The offline simulator holds
/// any tick the vehicle file accepts, so the real-time tick rule does not apply.
pub fn check_simulation(
    model: &VehicleModel,
    scenario: &Loaded<ScenarioConfig>,
    sensors: Option<&Loaded<SensorConfig>>,
) -> Result<(), ConfigError> {
    if let Some(sensors) = sensors {
        check_sensor_noise(sensors, model.config.tick_period_s)?;
    }
    check_scenario(model, scenario, None)
}

/// How far a wheel can drop below the body at rest before it leaves the ground,
/// quasi-statically: its static spring deflection (the spring extends back to free
/// length) plus its static tyre compression (ground preload / k_t), at the station where
/// that is smallest. ≈ 0.138 m for the embedded 2S1 (0.120 + 0.018).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadedTravel {
    /// The smallest travel over the 14 stations, m.
    pub travel_m: f64,
    /// The station it is at.
    pub station: usize,
    /// Its static spring deflection, m.
    pub spring_deflection_m: f64,
    /// Its static tyre compression, m.
    pub tyre_compression_m: f64,
}

impl LoadedTravel {
    /// The loaded travel of `model`.
    pub fn of(model: &VehicleModel) -> Self {
        (0..NUM_STATIONS)
            .map(|j| {
                let spring_deflection_m = model.static_deflection_m[j];
                let tyre_compression_m = model.ground_preload_n[j] / model.ground_stiffness_n_m;
                Self {
                    travel_m: spring_deflection_m + tyre_compression_m,
                    station: j,
                    spring_deflection_m,
                    tyre_compression_m,
                }
            })
            .min_by(|a, b| a.travel_m.total_cmp(&b.travel_m))
            .expect("a vehicle has stations")
    }
}

/// The deepest the road of a scenario goes below its start under any wheel.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadDrop {
    /// Depth below the start, m (0 for a road that only rises).
    pub drop_m: f64,
    /// The field that sets it (`road.amplitude_m`, `road.class`).
    pub field: &'static str,
    /// Where and how, for the message.
    pub what: String,
}

/// The deepest drop of `scenario`'s road under any wheel: a step's downward amplitude
/// (heave: −A under every wheel; pitch: axle 7 at −A, or axle 1 when A < 0; roll: the
/// right track at −A, or the left when A < 0), a sine's amplitude, an ISO 8608 road's
/// deepest point below its start as the wheels meet it (the generated profile sampled
/// at every tick of the scenario, fade-in included; `road` is that scenario's road if it
/// was generated already). Bumps only rise.
pub fn road_drop(model: &VehicleModel, scenario: &ScenarioConfig, road: Option<&Road>) -> RoadDrop {
    let field = "road.amplitude_m";
    match &scenario.road {
        RoadConfig::Flat | RoadConfig::Bump(_) => RoadDrop {
            drop_m: 0.0,
            field: "road",
            what: "the road only rises".into(),
        },
        RoadConfig::Step(s) => {
            let a = s.amplitude_m;
            let (drop_m, under) = match s.pattern {
                StepPattern::Heave => ((-a).max(0.0), "every wheel"),
                StepPattern::Pitch if a >= 0.0 => (a, "axle 7"),
                StepPattern::Pitch => (-a, "axle 1"),
                StepPattern::Roll if a >= 0.0 => (a, "the right track"),
                StepPattern::Roll => (-a, "the left track"),
            };
            RoadDrop {
                drop_m,
                field,
                what: format!(
                    "a {:?} step of amplitude {a} m drops the road {drop_m} m under {under}",
                    s.pattern
                ),
            }
        }
        RoadConfig::Sine(s) => RoadDrop {
            drop_m: s.amplitude_m,
            field,
            what: format!(
                "a sine of amplitude {} m drops the road {} m below its start (the \
                 transmissibility sweep too)",
                s.amplitude_m, s.amplitude_m
            ),
        },
        RoadConfig::Iso8608(r) => {
            let (drop_m, station, t_s) = match road {
                Some(road) => deepest_point(model, scenario, road),
                None => deepest_point(model, scenario, &Road::new(scenario, model)),
            };
            RoadDrop {
                drop_m,
                field: "road.class",
                what: format!(
                    "the ISO 8608 class {:?} road (seed {}, {} s at {} m/s) falls {drop_m:.4} m \
                     below its start under wheel {} at t = {t_s:.3} s",
                    r.class,
                    r.seed,
                    scenario.duration_s,
                    r.speed_m_s,
                    station_name(station)
                ),
            }
        }
    }
}

/// The lowest road height under any wheel at any tick: (depth m, station, time s).
fn deepest_point(
    model: &VehicleModel,
    scenario: &ScenarioConfig,
    road: &Road,
) -> (f64, usize, f64) {
    let tick_s = model.config.tick_period_s;
    let mut input = RoadInput::default();
    let mut deepest = (0.0, 0, 0.0);
    for k in 0..=tick_count(scenario.duration_s, tick_s) {
        let t_s = k as f64 * tick_s;
        road.road_at(t_s, &mut input);
        for (j, &h) in input.height_m.iter().enumerate() {
            if -h > deepest.0 {
                deepest = (-h, j, t_s);
            }
        }
    }
    deepest
}

/// Scenario vs vehicle: "road parameters that tear the wheels off the ground". The
/// deepest drop of the road under any wheel ([`road_drop`]) may not exceed the travel that
/// keeps a wheel loaded quasi-statically ([`LoadedTravel`]): a wheel whose road falls away
/// by more than its static spring deflection plus its static tyre compression, with the
/// body still where it was, carries no load — a real wheel leaves the ground, and the
/// model's bilateral tyre would pull it down instead. Rises are limited by the scenario's
/// own rules (≤ 1 m). The paper's scenarios (0.1 m steps, the 0.1 m sine sweep) pass on
/// the embedded 2S1 (0.138 m). `road`: the scenario's road if it was generated already.
pub fn check_scenario(
    model: &VehicleModel,
    scenario: &Loaded<ScenarioConfig>,
    road: Option<&Road>,
) -> Result<(), ConfigError> {
    let drop = road_drop(model, scenario, road);
    let travel = LoadedTravel::of(model);
    if drop.drop_m <= travel.travel_m {
        return Ok(());
    }
    Err(scenario.invalid(
        drop.field,
        format!(
            "{}, deeper than the {:.4} m a wheel of this vehicle can drop and stay on the \
             ground: static spring deflection {:.4} m + static tyre compression {:.4} m \
             (ground preload / wheel.ground_stiffness_n_m) at station {}, the smallest over \
             the 14 stations (set by body.sprung_mass_kg, spring.p1_n_m5/p2_n_m3/p3_n_m and \
             wheel.ground_stiffness_n_m of the vehicle); a deeper drop tears the wheel off \
             the ground",
            drop.what,
            travel.travel_m,
            travel.spring_deflection_m,
            travel.tyre_compression_m,
            station_name(travel.station)
        ),
    ))
}
