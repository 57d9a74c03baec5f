//! The JSON record of the observer's keyframe ([`ObserverKeyframe`], topic
//! `/keyframe/observer`): what a replay restores the estimator from to start at a
//! keyframe tick. Like every record it is bit-exact both ways (every f64 a [`Real`]) and
//! names its units: x̂ by state (the vehicle's 34 as in the state record, the road under
//! each wheel, the body disturbances, the IMU biases), the channel health by channel as
//! in the measurement record. The 68×68 covariance and the Cholesky factor in progress
//! are flat arrays of one triangle each, in the order their field documents (an entry's
//! unit is the product of its two states' units). Every part is recorded, the parts of
//! the estimators the keyframe is not of too (zeros), so that nothing of the message is
//! lost; a triangle of another length is refused when the record is read.

use crate::real::Real;
use crate::records::{RecordError, Recordable, SensorsRecord, Stamp, StateRecord};
use schemars::{json_schema, JsonSchema, Schema, SchemaGenerator};
use serde::{Deserialize, Deserializer, Serialize};
use skyloop_shared_types::messages::{
    CovarianceCheckKeyframe, CovarianceKeyframe, KalmanKeyframe, KeyframeEstimator,
    ObserverKeyframe, PassThroughKeyframe, DEFLECTION0, HEAVE_ACCELERATION, OBSERVER_FILTER_STATES,
    OBSERVER_TRIANGLE_ENTRIES, PITCH_RATE, ROLL_RATE,
};
use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::{NUM_DOF, NUM_STATIONS};
use std::borrow::Cow;

/// First road height in the filter's state (after the 17 positions and 17 velocities).
const ROAD0: usize = 2 * NUM_DOF;
/// First road rate.
const ROAD_RATE0: usize = ROAD0 + NUM_STATIONS;
/// First body disturbance.
const DISTURBANCE0: usize = ROAD_RATE0 + NUM_STATIONS;
/// First IMU bias.
const BIAS0: usize = DISTURBANCE0 + 3;
const _: () = assert!(BIAS0 + 3 == OBSERVER_FILTER_STATES);

/// One triangle of a 68×68 matrix of the filter's states, flat: exactly
/// [`OBSERVER_TRIANGLE_ENTRIES`] (2346) entries, the order given by the field.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct TriangleRecord(pub Vec<Real>);

impl<'de> Deserialize<'de> for TriangleRecord {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let entries = Vec::<Real>::deserialize(deserializer)?;
        if entries.len() != OBSERVER_TRIANGLE_ENTRIES {
            return Err(serde::de::Error::invalid_length(
                entries.len(),
                &"the 2346 entries of one triangle of the 68×68 matrix",
            ));
        }
        Ok(Self(entries))
    }
}

impl JsonSchema for TriangleRecord {
    fn inline_schema() -> bool {
        true
    }

    fn schema_name() -> Cow<'static, str> {
        "Triangle".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let item = generator.subschema_for::<Real>();
        json_schema!({
            "type": "array",
            "items": item,
            "minItems": OBSERVER_TRIANGLE_ENTRIES,
            "maxItems": OBSERVER_TRIANGLE_ENTRIES
        })
    }
}

/// Body disturbance accelerations the filter estimates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceRecord {
    /// Heave, m/s².
    pub heave_m_s2: Real,
    /// Pitch, rad/s².
    pub pitch_rad_s2: Real,
    /// Roll, rad/s².
    pub roll_rad_s2: Real,
}

/// IMU biases the filter estimates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImuBiasRecord {
    /// Accelerometer, m/s².
    pub heave_acceleration_m_s2: Real,
    /// Pitch gyro, rad/s.
    pub pitch_rate_rad_s: Real,
    /// Roll gyro, rad/s.
    pub roll_rate_rad_s: Real,
}

/// x̂: the 68 states of the observer's filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FilterStateRecord {
    /// The vehicle's 34 states (filter states 0–33).
    pub vehicle: StateRecord,
    /// Road height under each wheel, stations right-1…7, left-1…7, m (states 34–47).
    pub road_height_m: [Real; NUM_STATIONS],
    /// Rate of the road height under each wheel, m/s (states 48–61).
    pub road_rate_m_s: [Real; NUM_STATIONS],
    /// Body disturbance accelerations (states 62–64).
    pub body_disturbance: DisturbanceRecord,
    /// IMU biases (states 65–67).
    pub imu_bias: ImuBiasRecord,
}

/// A count per sensor channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ChannelCountsRecord {
    /// IMU vertical acceleration.
    pub heave_acceleration: u32,
    /// IMU pitch rate.
    pub pitch_rate: u32,
    /// IMU roll rate.
    pub roll_rate: u32,
    /// Spring deflection of each station, right-1…7, left-1…7.
    pub deflection: [u32; NUM_STATIONS],
}

/// What both Kalman filters remember.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct KalmanRecord {
    /// 1: the filter has had a measurement, at `last_tick`; 0: none yet.
    pub has_last_tick: u32,
    /// Tick of the last measurement.
    pub last_tick: u64,
    /// x̂.
    pub state: FilterStateRecord,
    /// Each channel's last finite reading ("NaN": none yet).
    pub health_last: SensorsRecord,
    /// Times in a row each channel repeated its last reading exactly.
    pub health_repeats: ChannelCountsRecord,
}

/// The EKF's covariance check in progress.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CovarianceCheckRecord {
    /// Measurement updates since the last copy of P was taken for the Cholesky check.
    pub updates_since_copy: u32,
    /// Columns of the copy factored; 68 when no factorisation is in progress.
    pub factored_columns: u32,
    /// The lower triangle of the copy being factored, column by column: (0,0), (1,0) …
    /// (67,0), (1,1), (2,1) … (67,67); zeros when none is in progress.
    pub factor_lower_column_major: TriangleRecord,
}

/// The EKF's covariance P and its check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CovarianceRecord {
    /// P's upper triangle (P is symmetric), row by row: (0,0), (0,1) … (0,67), (1,1),
    /// (1,2) … (67,67), in the filter's state order (that of `kalman.state`); an entry's
    /// unit is the product of its two states' units.
    pub upper_row_major: TriangleRecord,
    /// The positive-definiteness check, mid-way.
    pub check: CovarianceCheckRecord,
}

/// What the pass-through remembers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PassThroughRecord {
    /// 1: `last_good` holds the last finite true state; 0: none yet.
    pub has_last_good: u32,
    /// The last finite true state.
    pub last_good: StateRecord,
}

/// The record of an [`ObserverKeyframe`] (observer → recorder, at keyframe ticks).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObserverKeyframeRecord {
    /// Layout version of the keyframe (the value read back).
    pub format: u32,
    /// The estimator's code: 1 truth, 2 ekf, 3 fixed (the value read back).
    pub kind: u32,
    /// The estimator's name (`truth`, `ekf`, `fixed`, `unknown`), for reading.
    pub observer: String,
    /// The keyframe is the estimator after Estimate{tick}.
    pub tick: u64,
    /// CLOCK_MONOTONIC just before it was published, ns (0: not published).
    pub publish_ns: u64,
    /// Filter states of the build that wrote it (68).
    pub filter_states: u32,
    /// Sensor channels of the build that wrote it (17).
    pub channels: u32,
    /// EKF and fixed gain: x̂, the last tick, the channel health (zeros for the truth).
    pub kalman: KalmanRecord,
    /// EKF: P and its check (zeros for the others).
    pub covariance: CovarianceRecord,
    /// Pass-through: the last finite true state (zeros for the others).
    pub pass_through: PassThroughRecord,
}

fn reals(values: &[f64]) -> Vec<Real> {
    values.iter().map(|&v| Real(v)).collect()
}

fn triangle(values: &[f64; OBSERVER_TRIANGLE_ENTRIES]) -> TriangleRecord {
    TriangleRecord(reals(values))
}

/// The triangle's values (its length is checked when it is read).
fn triangle_values(r: &TriangleRecord, out: &mut [f64; OBSERVER_TRIANGLE_ENTRIES]) {
    for (o, v) in out.iter_mut().zip(&r.0) {
        *o = v.0;
    }
}

fn filter_state_record(x: &[f64; OBSERVER_FILTER_STATES]) -> FilterStateRecord {
    let mut vehicle = VehicleState::AT_REST;
    vehicle.position.copy_from_slice(&x[..NUM_DOF]);
    vehicle.velocity.copy_from_slice(&x[NUM_DOF..ROAD0]);
    FilterStateRecord {
        vehicle: (&vehicle).into(),
        road_height_m: std::array::from_fn(|j| Real(x[ROAD0 + j])),
        road_rate_m_s: std::array::from_fn(|j| Real(x[ROAD_RATE0 + j])),
        body_disturbance: DisturbanceRecord {
            heave_m_s2: Real(x[DISTURBANCE0]),
            pitch_rad_s2: Real(x[DISTURBANCE0 + 1]),
            roll_rad_s2: Real(x[DISTURBANCE0 + 2]),
        },
        imu_bias: ImuBiasRecord {
            heave_acceleration_m_s2: Real(x[BIAS0]),
            pitch_rate_rad_s: Real(x[BIAS0 + 1]),
            roll_rate_rad_s: Real(x[BIAS0 + 2]),
        },
    }
}

fn filter_state(r: &FilterStateRecord, x: &mut [f64; OBSERVER_FILTER_STATES]) {
    let vehicle = VehicleState::from(&r.vehicle);
    x[..NUM_DOF].copy_from_slice(&vehicle.position);
    x[NUM_DOF..ROAD0].copy_from_slice(&vehicle.velocity);
    for j in 0..NUM_STATIONS {
        x[ROAD0 + j] = r.road_height_m[j].0;
        x[ROAD_RATE0 + j] = r.road_rate_m_s[j].0;
    }
    let d = &r.body_disturbance;
    x[DISTURBANCE0..BIAS0].copy_from_slice(&[d.heave_m_s2.0, d.pitch_rad_s2.0, d.roll_rad_s2.0]);
    let b = &r.imu_bias;
    x[BIAS0..].copy_from_slice(&[
        b.heave_acceleration_m_s2.0,
        b.pitch_rate_rad_s.0,
        b.roll_rate_rad_s.0,
    ]);
}

fn kalman_record(k: &KalmanKeyframe) -> KalmanRecord {
    let (last, repeats) = (&k.health_last, &k.health_repeats);
    KalmanRecord {
        has_last_tick: k.has_last_tick,
        last_tick: k.last_tick,
        state: filter_state_record(&k.state),
        health_last: SensorsRecord {
            heave_acceleration_m_s2: Real(last[HEAVE_ACCELERATION]),
            pitch_rate_rad_s: Real(last[PITCH_RATE]),
            roll_rate_rad_s: Real(last[ROLL_RATE]),
            deflection_m: std::array::from_fn(|j| Real(last[DEFLECTION0 + j])),
        },
        health_repeats: ChannelCountsRecord {
            heave_acceleration: repeats[HEAVE_ACCELERATION],
            pitch_rate: repeats[PITCH_RATE],
            roll_rate: repeats[ROLL_RATE],
            deflection: std::array::from_fn(|j| repeats[DEFLECTION0 + j]),
        },
    }
}

fn kalman(r: &KalmanRecord, k: &mut KalmanKeyframe) {
    k.has_last_tick = r.has_last_tick;
    k.last_tick = r.last_tick;
    filter_state(&r.state, &mut k.state);
    let last = &r.health_last;
    k.health_last[HEAVE_ACCELERATION] = last.heave_acceleration_m_s2.0;
    k.health_last[PITCH_RATE] = last.pitch_rate_rad_s.0;
    k.health_last[ROLL_RATE] = last.roll_rate_rad_s.0;
    let repeats = &r.health_repeats;
    k.health_repeats[HEAVE_ACCELERATION] = repeats.heave_acceleration;
    k.health_repeats[PITCH_RATE] = repeats.pitch_rate;
    k.health_repeats[ROLL_RATE] = repeats.roll_rate;
    for j in 0..NUM_STATIONS {
        k.health_last[DEFLECTION0 + j] = last.deflection_m[j].0;
        k.health_repeats[DEFLECTION0 + j] = repeats.deflection[j];
    }
}

fn covariance_record(c: &CovarianceKeyframe) -> CovarianceRecord {
    CovarianceRecord {
        upper_row_major: triangle(&c.upper),
        check: CovarianceCheckRecord {
            updates_since_copy: c.check.updates_since_copy,
            factored_columns: c.check.factored_columns,
            factor_lower_column_major: triangle(&c.check.factor_lower),
        },
    }
}

fn covariance(r: &CovarianceRecord, c: &mut CovarianceKeyframe) {
    triangle_values(&r.upper_row_major, &mut c.upper);
    let check: &mut CovarianceCheckKeyframe = &mut c.check;
    check.updates_since_copy = r.check.updates_since_copy;
    check.factored_columns = r.check.factored_columns;
    triangle_values(&r.check.factor_lower_column_major, &mut check.factor_lower);
}

impl Recordable for ObserverKeyframe {
    const JSON_ONLY: bool = true;
    const TOPIC: &'static str = "/keyframe/observer";
    const SCHEMA: &'static str = "skyloop.ObserverKeyframe";
    type Record = ObserverKeyframeRecord;

    fn to_record(&self) -> ObserverKeyframeRecord {
        ObserverKeyframeRecord {
            format: self.format,
            kind: self.kind,
            observer: self
                .estimator()
                .map_or("unknown", KeyframeEstimator::name)
                .to_string(),
            tick: self.tick,
            publish_ns: self.publish_ns,
            filter_states: self.filter_states,
            channels: self.channels,
            kalman: kalman_record(&self.kalman),
            covariance: covariance_record(&self.covariance),
            pass_through: PassThroughRecord {
                has_last_good: self.pass_through.has_last_good,
                last_good: (&self.pass_through.last_good).into(),
            },
        }
    }

    /// The keyframe of a record (boxed by the caller if it keeps many: 38 kB each).
    fn from_record(r: ObserverKeyframeRecord) -> Result<Self, RecordError> {
        let mut k = ObserverKeyframe::EMPTY;
        k.format = r.format;
        k.kind = r.kind;
        k.tick = r.tick;
        k.publish_ns = r.publish_ns;
        k.filter_states = r.filter_states;
        k.channels = r.channels;
        kalman(&r.kalman, &mut k.kalman);
        covariance(&r.covariance, &mut k.covariance);
        k.pass_through = PassThroughKeyframe {
            has_last_good: r.pass_through.has_last_good,
            last_good: (&r.pass_through.last_good).into(),
        };
        Ok(k)
    }

    fn stamp(&self) -> Stamp {
        Stamp::new(self.tick, self.publish_ns)
    }
}
