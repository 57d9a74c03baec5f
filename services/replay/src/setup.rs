//! [`setup_at`]: the observer's and the controller's configurations for a replay that
//! starts at a given tick, from the start (event or segment metadata) of each service in
//! force then.

use crate::engine::{parse_config, LawSpec, ReplaySetup};
use crate::plan::ReplayPlan;
use crate::ReplayError;
use skyloop_shared_types::config::{
    ControllerConfig, LoopConfig, ObserverConfig, SensorConfig, VehicleConfig,
};
use skyloop_shared_types::messages::StartedInfo;

/// One configuration of a start.
fn config<'a>(info: &'a StartedInfo, name: &str) -> Result<&'a str, ReplayError> {
    info.configs.get(name).map(String::as_str).ok_or_else(|| {
        ReplayError::Missing(format!(
            "the {}'s start has no `{name}` configuration",
            info.service
        ))
    })
}

fn origin(service: &str, name: &str) -> String {
    format!("recording:{service}/{name}")
}

/// What the services ran at `tick`, with `law` the law the controller ran then.
pub fn setup_at(plan: &ReplayPlan, tick: u64, law: LawSpec) -> Result<ReplaySetup, ReplayError> {
    let observer = &plan
        .observer_at(tick)
        .ok_or_else(|| ReplayError::Missing("the observer's start is not in the recording".into()))?
        .info;
    let controller = &plan
        .controller_at(tick)
        .ok_or_else(|| {
            ReplayError::Missing("the controller's start is not in the recording".into())
        })?
        .info;
    Ok(ReplaySetup {
        vehicle: parse_config::<VehicleConfig>(
            config(observer, "vehicle")?,
            &origin("observer", "vehicle"),
        )?,
        sensors: parse_config::<SensorConfig>(
            config(observer, "sensors")?,
            &origin("observer", "sensors"),
        )?
        .into_inner(),
        observer: parse_config::<ObserverConfig>(
            config(observer, "observer")?,
            &origin("observer", "observer"),
        )?
        .into_inner(),
        controller_vehicle: parse_config::<VehicleConfig>(
            config(controller, "vehicle")?,
            &origin("controller", "vehicle"),
        )?
        .into_inner(),
        controller: parse_config::<ControllerConfig>(
            config(controller, "controller")?,
            &origin("controller", "controller"),
        )?
        .into_inner(),
        controller_loop: parse_config::<LoopConfig>(
            config(controller, "loop")?,
            &origin("controller", "loop"),
        )?
        .into_inner(),
        initial_law: law,
    })
}
