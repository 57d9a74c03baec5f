//! The JSON payloads the bridge publishes besides the stats (whose form is
//! `skyloop_shared_types::telemetry::StatsReport`): a decimated [`EstimateSample`] and
//! [`CommandSample`], the [`BridgeInfo`] message, and the error reply of the law-status
//! query ([`QueryError`]). Units are in the field names (`_m`, `_rad`, `_m_s`, `_rad_s`,
//! `_a`, `_s`, `_ns`); CLOCK_MONOTONIC stamps (`*_mono_ns`) are the vehicle computer's
//! clock, comparable with each other but not with the subscriber's. docs/telemetry.md ("Over
//! zenoh") documents every field.

use crate::counters::CountersSnapshot;
use serde::{Deserialize, Serialize};
use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, StepStamps,
};
use skyloop_shared_types::stations::NUM_STATIONS;

/// [`EstimateSample::schema`].
pub const ESTIMATE_SCHEMA: &str = "skyloop.estimate.v1";
/// [`CommandSample::schema`].
pub const COMMAND_SCHEMA: &str = "skyloop.command.v1";
/// [`BridgeInfo::schema`].
pub const BRIDGE_SCHEMA: &str = "skyloop.bridge.v1";
/// [`QueryError::schema`].
pub const QUERY_ERROR_SCHEMA: &str = "skyloop.query_error.v1";

/// The CLOCK_MONOTONIC stamps of one control step so far, ns (0: not stamped).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StepStampsReport {
    /// Scheduled release of the tick.
    pub release_mono_ns: u64,
    /// The plant's wake-up for the tick.
    pub plant_wake_mono_ns: u64,
    /// Measurement published.
    pub measurement_publish_mono_ns: u64,
    /// The observer took the measurement.
    pub observer_input_mono_ns: u64,
    /// Estimate published.
    pub estimate_publish_mono_ns: u64,
    /// The controller took the estimate (0 in an estimate).
    pub controller_input_mono_ns: u64,
    /// Command published (0 in an estimate).
    pub command_publish_mono_ns: u64,
}

impl From<&StepStamps> for StepStampsReport {
    fn from(s: &StepStamps) -> Self {
        Self {
            release_mono_ns: s.release_ns,
            plant_wake_mono_ns: s.plant_wake_ns,
            measurement_publish_mono_ns: s.measurement_publish_ns,
            observer_input_mono_ns: s.observer_input_ns,
            estimate_publish_mono_ns: s.estimate_publish_ns,
            controller_input_mono_ns: s.controller_input_ns,
            command_publish_mono_ns: s.command_publish_ns,
        }
    }
}

/// The observer's estimate of one tick (`skyloop/<host>/<instance>/estimate`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimateSample {
    /// [`ESTIMATE_SCHEMA`].
    pub schema: String,
    /// The loop instance.
    pub instance: String,
    /// Tick number k (a multiple of the bridge's decimation).
    pub tick: u64,
    /// Simulated time t_k = k·T, s.
    pub sim_time_s: f64,
    /// Body heave of the centre of gravity, m (from static equilibrium, z up).
    pub heave_m: f64,
    /// Body pitch, rad (positive: the rear rises).
    pub pitch_rad: f64,
    /// Body roll, rad (positive: the right side rises).
    pub roll_rad: f64,
    /// Body heave rate, m/s.
    pub heave_rate_m_s: f64,
    /// Body pitch rate, rad/s.
    pub pitch_rate_rad_s: f64,
    /// Body roll rate, rad/s.
    pub roll_rate_rad_s: f64,
    /// Road wheels' heave, m, stations right 1–7 then left 1–7.
    pub wheel_heave_m: Vec<f64>,
    /// Road wheels' heave rate, m/s, same order.
    pub wheel_heave_rate_m_s: Vec<f64>,
    /// Standard deviation of heave, pitch and roll from the estimate's covariance
    /// (m, rad, rad; 0 for the pass-through).
    pub body_std: [f64; 3],
    /// Normalised innovation squared of this tick's update.
    pub nis: f64,
    /// Its degrees of freedom (channels in the update).
    pub nis_dof: u32,
    /// Flags set (`pass_through`, `bad_input`, `ekf`, `fixed_gain`, `rejected_non_finite`,
    /// `rejected_saturated`, `rejected_frozen`, `covariance_reset`, `prediction_only`,
    /// `road_event`).
    pub flags: Vec<String>,
    /// Sensor channels rejected at this tick (indices).
    pub rejected_channels: Vec<u32>,
    /// The step's stamps up to the estimate's publication.
    pub stamps: StepStampsReport,
    /// When the bridge read it, CLOCK_MONOTONIC, ns.
    pub bridge_read_mono_ns: u64,
}

const ESTIMATE_FLAGS: [(u32, &str); 10] = [
    (EstimateStatus::PASS_THROUGH, "pass_through"),
    (EstimateStatus::BAD_INPUT, "bad_input"),
    (EstimateStatus::EKF, "ekf"),
    (EstimateStatus::FIXED_GAIN, "fixed_gain"),
    (EstimateStatus::REJECTED_NON_FINITE, "rejected_non_finite"),
    (EstimateStatus::REJECTED_SATURATED, "rejected_saturated"),
    (EstimateStatus::REJECTED_FROZEN, "rejected_frozen"),
    (EstimateStatus::COVARIANCE_RESET, "covariance_reset"),
    (EstimateStatus::PREDICTION_ONLY, "prediction_only"),
    (EstimateStatus::ROAD_EVENT, "road_event"),
];

const COMMAND_FLAGS: [(u32, &str); 5] = [
    (CommandStatus::LAW_FAULT, "law_fault"),
    (CommandStatus::BAD_ESTIMATE, "bad_estimate"),
    (CommandStatus::LAW_SWAPPED, "law_swapped"),
    (CommandStatus::SLEW_LIMITED, "slew_limited"),
    (CommandStatus::SAFE_LAW, "safe_law"),
];

fn flag_names(flags: u32, table: &[(u32, &str)]) -> Vec<String> {
    table
        .iter()
        .filter(|(bit, _)| flags & bit != 0)
        .map(|(_, name)| (*name).to_string())
        .collect()
}

fn bits(mask: u32) -> Vec<u32> {
    (0..32).filter(|i| mask & (1 << i) != 0).collect()
}

impl EstimateSample {
    /// The sample of `e`, published in `instance`, read at `read_ns`.
    pub fn new(instance: &str, e: &Estimate, read_ns: u64) -> Self {
        use skyloop_shared_types::state::{HEAVE, PITCH, ROLL, WHEEL0};
        let s = &e.state;
        let wheels = WHEEL0..WHEEL0 + NUM_STATIONS;
        Self {
            schema: ESTIMATE_SCHEMA.to_string(),
            instance: instance.to_string(),
            tick: e.header.tick,
            sim_time_s: e.header.sim_time_ns as f64 * 1e-9,
            heave_m: s.heave_m(),
            pitch_rad: s.pitch_rad(),
            roll_rad: s.roll_rad(),
            heave_rate_m_s: s.heave_rate_m_s(),
            pitch_rate_rad_s: s.pitch_rate_rad_s(),
            roll_rate_rad_s: s.roll_rate_rad_s(),
            wheel_heave_m: s.position[wheels.clone()].to_vec(),
            wheel_heave_rate_m_s: s.velocity[wheels].to_vec(),
            body_std: [HEAVE, PITCH, ROLL].map(|i| e.variance.position[i].max(0.0).sqrt()),
            nis: e.nis,
            nis_dof: e.nis_dof,
            flags: flag_names(e.status.flags, &ESTIMATE_FLAGS),
            rejected_channels: bits(e.status.rejected_channels),
            stamps: (&e.stamps).into(),
            bridge_read_mono_ns: read_ns,
        }
    }
}

/// The four damper currents, A.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CurrentsReport {
    /// Right side, station 1.
    pub right_1: f64,
    /// Right side, station 7.
    pub right_7: f64,
    /// Left side, station 1.
    pub left_1: f64,
    /// Left side, station 7.
    pub left_7: f64,
}

/// The controller's command of one tick (`skyloop/<host>/<instance>/command`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CommandSample {
    /// [`COMMAND_SCHEMA`].
    pub schema: String,
    /// The loop instance.
    pub instance: String,
    /// Tick number k of the estimate it was computed from (a multiple of the decimation).
    pub tick: u64,
    /// Simulated time t_k, s.
    pub sim_time_s: f64,
    /// Damper currents, A, by damper.
    pub currents_a: CurrentsReport,
    /// The law that computed it.
    pub law: String,
    /// Flags set (`law_fault`, `bad_estimate`, `law_swapped`, `slew_limited`,
    /// `safe_law`).
    pub flags: Vec<String>,
    /// The step's stamps up to the command's publication.
    pub stamps: StepStampsReport,
    /// Release to command publication, µs (0 when either is not stamped).
    pub release_to_command_us: f64,
    /// When the bridge read it, CLOCK_MONOTONIC, ns.
    pub bridge_read_mono_ns: u64,
}

impl CommandSample {
    /// The sample of `c`, published in `instance`, read at `read_ns`.
    pub fn new(instance: &str, c: &Command, read_ns: u64) -> Self {
        let [right_1, right_7, left_1, left_7] = c.current_a;
        let st = &c.stamps;
        let release_to_command_us = if st.release_ns > 0 && st.command_publish_ns > st.release_ns {
            (st.command_publish_ns - st.release_ns) as f64 / 1000.0
        } else {
            0.0
        };
        Self {
            schema: COMMAND_SCHEMA.to_string(),
            instance: instance.to_string(),
            tick: c.header.tick,
            sim_time_s: c.header.sim_time_ns as f64 * 1e-9,
            currents_a: CurrentsReport {
                right_1,
                right_7,
                left_1,
                left_7,
            },
            law: c.law_name_str().to_string(),
            flags: flag_names(c.status.flags, &COMMAND_FLAGS),
            stamps: st.into(),
            release_to_command_us,
            bridge_read_mono_ns: read_ns,
        }
    }
}

/// The decimation and rates of a bridge.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RatesReport {
    /// `--rate-hz` as asked, Hz.
    pub requested_hz: f64,
    /// Every this many ticks an estimate and a command are forwarded.
    pub every_ticks: u64,
    /// The rate that gives with the loop's tick, Hz.
    pub estimate_command_hz: f64,
    /// Stats per service, Hz (the services publish once a second).
    pub stats_hz: f64,
    /// How often the bridge polls iceoryx2, Hz.
    pub poll_hz: f64,
}

/// A bridge's description and counters (`skyloop/<host>/<instance>/bridge`, once a
/// second; a liveliness token on the same key while it runs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeInfo {
    /// [`BRIDGE_SCHEMA`].
    pub schema: String,
    /// The host segment of its keys.
    pub host: String,
    /// The loop instance it forwards.
    pub instance: String,
    /// skyloop's version.
    pub version: String,
    /// Its process id.
    pub pid: u32,
    /// When it started, s since the Unix epoch (the host's clock).
    pub started_unix_s: f64,
    /// Since it started, s.
    pub uptime_s: f64,
    /// Decimation and rates.
    pub rates: RatesReport,
    /// Endpoints it listens on.
    pub listen: Vec<String>,
    /// Endpoints it connects to.
    pub connect: Vec<String>,
    /// What it has forwarded so far.
    pub counters: CountersSnapshot,
}

/// The error reply of a query (the law-status queryable when no controller answers).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QueryError {
    /// [`QUERY_ERROR_SCHEMA`].
    pub schema: String,
    /// The loop instance asked.
    pub instance: String,
    /// Why there is no answer (`no controller serves instance …`).
    pub error: String,
}

impl QueryError {
    /// The reply for `instance` saying `error`.
    pub fn new(instance: &str, error: impl std::fmt::Display) -> Self {
        Self {
            schema: QUERY_ERROR_SCHEMA.to_string(),
            instance: instance.to_string(),
            error: error.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::messages::MessageHeader;
    use skyloop_shared_types::state::VehicleState;

    #[test]
    fn an_estimate_names_its_state_flags_and_channels() {
        let mut state = VehicleState::AT_REST;
        state.position[0] = 0.01;
        state.position[1] = -0.002;
        state.velocity[2] = 0.3;
        state.position[3] = 0.05;
        let mut variance = VehicleState::AT_REST;
        variance.position[0] = 4e-6;
        let e = Estimate {
            header: MessageHeader {
                tick: 40,
                sim_time_ns: 40_000_000,
                ..MessageHeader::default()
            },
            state,
            variance,
            nis: 3.5,
            nis_dof: 4,
            status: EstimateStatus {
                flags: EstimateStatus::EKF | EstimateStatus::REJECTED_FROZEN,
                rejected_channels: 0b101,
            },
            stamps: StepStamps {
                release_ns: 7,
                estimate_publish_ns: 9,
                ..StepStamps::default()
            },
        };
        let s = EstimateSample::new("i", &e, 11);
        assert_eq!((s.tick, s.sim_time_s), (40, 0.04));
        assert_eq!(
            (s.heave_m, s.pitch_rad, s.roll_rate_rad_s),
            (0.01, -0.002, 0.3)
        );
        assert_eq!(s.wheel_heave_m.len(), NUM_STATIONS);
        assert_eq!(s.wheel_heave_m[0], 0.05);
        assert!((s.body_std[0] - 2e-3).abs() < 1e-12);
        assert_eq!(s.flags, ["ekf", "rejected_frozen"]);
        assert_eq!(s.rejected_channels, [0, 2]);
        assert_eq!(s.stamps.estimate_publish_mono_ns, 9);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<EstimateSample>(&json).unwrap(), s);
    }

    #[test]
    fn a_command_names_its_currents_law_and_flags() {
        let c = Command {
            header: MessageHeader {
                tick: 20,
                sim_time_ns: 20_000_000,
                ..MessageHeader::default()
            },
            current_a: [0.5, 1.0, 1.5, 2.0],
            law_name: Command::encode_law_name("hybrid"),
            status: CommandStatus {
                flags: CommandStatus::LAW_SWAPPED | CommandStatus::SAFE_LAW,
            },
            stamps: StepStamps {
                release_ns: 1_000,
                command_publish_ns: 251_000,
                ..StepStamps::default()
            },
        };
        let s = CommandSample::new("i", &c, 0);
        assert_eq!(s.currents_a.right_1, 0.5);
        assert_eq!(s.currents_a.left_7, 2.0);
        assert_eq!(s.law, "hybrid");
        assert_eq!(s.flags, ["law_swapped", "safe_law"]);
        assert_eq!(s.release_to_command_us, 250.0);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<CommandSample>(&json).unwrap(), s);
    }
}
