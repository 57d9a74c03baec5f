//! What the plant needs before it touches the instance: the vehicle, scenario, sensors
//! and loop configurations, checked together (every rule that spans the files), the road,
//! and how many ticks run and are recorded.

use crate::args::PlantArgs;
use skyloop_model::checks::{check_loop_setup, LoopSetup};
use skyloop_model::sensors::Sensors;
use skyloop_model::sim::tick_count;
use skyloop_model::{Plant, Road, VehicleModel};
use skyloop_runtime::events::StartedBuilder;
use skyloop_runtime::service::Role;
use skyloop_shared_types::config::{embedded, LoopConfig};

/// The plant's checked configuration.
pub struct PlantSetup {
    /// The vehicle model.
    pub model: VehicleModel,
    /// The scenario's name.
    pub scenario: String,
    /// The sensors.
    pub sensors: Sensors,
    /// The road under the scenario.
    pub road: Road,
    /// Ticks to run (`u64::MAX` for ever).
    pub ticks: u64,
    /// Ticks whose per-tick records are kept (0 for ever: memory stays flat).
    pub recorded: u64,
    /// The start event so far: the effective vehicle, scenario (after `--speed` and
    /// `--duration`) and sensor configurations, and the options of the command line that
    /// change the run (the loop configuration is the service context's, added by `main`).
    pub started: StartedBuilder,
}

/// Why the plant's configuration is unusable.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A configuration file is invalid or its rules conflict.
    #[error(transparent)]
    Config(#[from] skyloop_shared_types::ConfigError),
    /// The model refused the configuration, or the checks across the files failed.
    #[error(transparent)]
    Model(#[from] skyloop_model::ModelError),
    /// The scenario's overrides or the sensors are unusable.
    #[error("{0}")]
    Invalid(String),
    /// A configuration could not be encoded for the start event.
    #[error(transparent)]
    Encode(#[from] skyloop_runtime::events::EncodeError),
    /// The run would have no tick.
    #[error(
        "a run of 0 ticks: the duration {duration_s} s is shorter than half a tick ({tick_s} s)"
    )]
    NoTicks {
        /// Scenario duration, s.
        duration_s: f64,
        /// Tick period, s.
        tick_s: f64,
    },
}

impl PlantSetup {
    /// Loads and checks what `args` name.
    pub fn load(args: &PlantArgs) -> Result<Self, SetupError> {
        let vehicle = embedded::vehicle_loaded(args.service.config.as_deref())?;
        let model = VehicleModel::from_loaded(&vehicle)?;
        let mut scenario = embedded::scenario_loaded(&args.scenario)?;
        scenario
            .apply_overrides(args.speed, args.duration)
            .map_err(SetupError::Invalid)?;
        let sensor_config = embedded::sensors_loaded(args.service.sensors.as_deref())?;
        let loop_config = embedded::loop_loaded(args.service.loop_config.as_deref())?;
        let road = Road::new(&scenario, &model);
        check_loop_setup(&LoopSetup {
            vehicle: &vehicle,
            loop_config: Some(&loop_config),
            scenario: Some(&scenario),
            sensors: Some(&sensor_config),
            observer: None,
            road: Some(&road),
            real_time: !args.lockstep,
        })?;
        let sensors = Sensors::new(&sensor_config, &model).map_err(SetupError::Invalid)?;
        let tick_s = model.config.tick_period_s;
        // For ever: u64::MAX ticks (5.8e8 years at 1 kHz), and no per-tick records.
        let (ticks, recorded) = if args.forever {
            (u64::MAX, 0)
        } else {
            let n = tick_count(scenario.duration_s, tick_s);
            if n == 0 {
                return Err(SetupError::NoTicks {
                    duration_s: scenario.duration_s,
                    tick_s,
                });
            }
            (n, n)
        };
        let started = StartedBuilder::new(Role::Plant, env!("CARGO_PKG_VERSION"))
            .config("vehicle", &*vehicle)?
            .config("scenario", &*scenario)?
            .config("sensors", &*sensor_config)?
            .option("scenario", &args.scenario)
            .option("clock", args.clock())
            .option("forever", args.forever)
            .option_if("speed", args.speed)
            .option_if("duration", args.duration)
            .option_if("max_miss_ratio", args.max_miss_ratio);
        Ok(Self {
            model,
            started,
            scenario: scenario.name.clone(),
            sensors,
            road,
            ticks,
            recorded,
        })
    }

    /// The plant loop over `ports`, with `cfg`'s miss limit and safe current.
    pub fn into_loop(self, ports: crate::Ports, cfg: &LoopConfig) -> crate::PlantLoop {
        crate::PlantLoop::new(
            Plant::new(self.model, self.road),
            self.sensors,
            ports,
            self.recorded,
            cfg.miss_limit_ticks,
            cfg.safe_current_a,
        )
        .with_pacing(cfg)
    }
}
