//! The JSON records of the wire messages: [`Recordable`] and one record type per message.
//!
//! A record is the message as Foxglove or PlotJuggler want it: nested objects whose field
//! names carry their units (`heave_m`, `pitch_rate_rad_s`, `right_1`), never positional
//! arrays of mixed quantities; arrays only where every element is the same quantity (the
//! 14 stations, in station order right-1…7, left-1…7). Every f64 is a [`Real`], so that
//! `from_record(to_record(m))` gives back `m` bit for bit, through JSON text too.

use crate::real::Real;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, EventSource, FixedText, Measurement,
    MessageHeader, ServiceEvent, ServiceEventKind, StepStamps, TakeOverCause, TickStatus, Truth,
    DEFLECTION0, HEAVE_ACCELERATION, LAW_NAME_BYTES, NO_TICK, PITCH_RATE, ROLL_RATE,
};
use skyloop_shared_types::state::{VehicleState, HEAVE, PITCH, ROLL, WHEEL0};
use skyloop_shared_types::stations::NUM_STATIONS;

/// A record that cannot become a message again.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordError {
    /// A text field of the message was unreadable when it was recorded (corrupt length or
    /// invalid UTF-8); the record keeps the reason instead of the text.
    #[error("the recorded {field} was unreadable: {detail}")]
    UnreadableText {
        /// The field.
        field: &'static str,
        /// Why.
        detail: String,
    },
    /// A text does not fit its fixed-size field.
    #[error(transparent)]
    TextTooLong(#[from] skyloop_shared_types::messages::TextTooLong),
    /// A command's law name cannot be encoded back into its 32 bytes.
    #[error("law name {name:?}: {detail}")]
    LawName {
        /// The name.
        name: String,
        /// Why.
        detail: String,
    },
}

/// A wire message that has a JSON record.
pub trait Recordable: Copy + Sized {
    /// MCAP topic of the recorded stream, e.g. "/measurement".
    const TOPIC: &'static str;
    /// Schema name, e.g. "skyloop.Measurement".
    const SCHEMA: &'static str;
    /// The JSON view of the message.
    type Record: Serialize + serde::de::DeserializeOwned + JsonSchema;
    /// The record of this message (bit-exact: [`Recordable::from_record`] gives it back).
    fn to_record(&self) -> Self::Record;
    /// The message of a record.
    fn from_record(record: Self::Record) -> Result<Self, RecordError>;
    /// The message's tick and publish stamp.
    fn stamp(&self) -> Stamp;
    /// Tick of the message (NO_TICK for an event without one); MCAP `sequence` = tick as
    /// u32 (wrapping; the JSON keeps the full u64).
    fn tick(&self) -> u64 {
        self.stamp().tick
    }
    /// CLOCK_MONOTONIC publish stamp, ns (0 when not stamped, e.g. lockstep).
    fn publish_ns(&self) -> u64 {
        self.stamp().publish_ns
    }
    /// Written as JSON whatever the recording's encoding: the keyframes, which come once
    /// every few seconds (their encoding costs nothing that matters) and whose records
    /// check the lengths of their matrices, which the ros2msg schema trace cannot meet.
    const JSON_ONLY: bool = false;
}

/// What the recording writes of a message besides its record: its tick (the MCAP
/// `sequence`) and its publish stamp (the MCAP `publish_time`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    /// Tick of the message (NO_TICK for an event without one).
    pub tick: u64,
    /// CLOCK_MONOTONIC publish stamp, ns (0 when not stamped).
    pub publish_ns: u64,
}

impl Stamp {
    /// The stamp of tick `tick` published at `publish_ns`.
    pub const fn new(tick: u64, publish_ns: u64) -> Self {
        Self { tick, publish_ns }
    }
}

impl From<&MessageHeader> for Stamp {
    fn from(h: &MessageHeader) -> Self {
        Self::new(h.tick, h.publish_ns)
    }
}

/// The MCAP topic of the events of `source`: `/events/<source.name()>`.
pub fn event_topic(source: EventSource) -> String {
    format!("/events/{}", source.name())
}

/// The JSON Schema of `M`'s record (draft 2020-12, every sub-schema inlined: no `$ref`,
/// which not every viewer follows), titled [`Recordable::SCHEMA`]; each property is
/// described by the doc comment of its field.
pub fn json_schema<M: Recordable>() -> serde_json::Value {
    schema_of::<M::Record>(M::SCHEMA)
}

/// The JSON Schema of any record type `R`, titled `title` (see [`json_schema`]).
pub fn schema_of<R: JsonSchema>(title: &str) -> serde_json::Value {
    let schema = schemars::generate::SchemaSettings::draft2020_12()
        .with(|s| s.inline_subschemas = true)
        .into_generator()
        .into_root_schema_for::<R>();
    let mut value = schema.to_value();
    if let Some(object) = value.as_object_mut() {
        object.insert("title".into(), title.into());
    }
    value
}

// ---------------------------------------------------------------------------------------
// Shared parts.

/// A record of plain u64 fields with the names of its message's fields: the record
/// struct (each field documented, for its schema), its conversions from and to the
/// message and its CSV cells ([`crate::typed_cells::TypedCells`]), from the one list of
/// fields.
macro_rules! u64_record {
    (
        $(#[$meta:meta])*
        $record:ident of $message:ident {
            $($(#[$field_meta:meta])* $field:ident,)+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
        #[serde(deny_unknown_fields)]
        pub struct $record {
            $($(#[$field_meta])* pub $field: u64,)+
        }

        impl From<&$message> for $record {
            fn from(m: &$message) -> Self {
                Self { $($field: m.$field),+ }
            }
        }

        impl From<$record> for $message {
            fn from(r: $record) -> Self {
                Self { $($field: r.$field),+ }
            }
        }

        impl crate::typed_cells::TypedCells for $record {
            fn push_cells(&self, line: &mut Vec<u8>) -> bool {
                $(crate::typed_cells::TypedCells::push_cells(&self.$field, line);)+
                true
            }
        }
    };
}

u64_record! {
    /// Tick, simulated time and CLOCK_MONOTONIC stamps of a message.
    HeaderRecord of MessageHeader {
        /// Tick number k.
        tick,
        /// Simulated time t_k = k·T, ns.
        sim_time_ns,
        /// Scheduled release of tick k on CLOCK_MONOTONIC, ns (0 in lockstep).
        release_ns,
        /// CLOCK_MONOTONIC when the producer's input arrived, ns.
        input_arrival_ns,
        /// CLOCK_MONOTONIC just before publication, ns.
        publish_ns,
    }
}

u64_record! {
    /// The CLOCK_MONOTONIC stamps of one control step, ns (0: not stamped).
    StampsRecord of StepStamps {
        /// Scheduled release t_k, ns.
        release_ns,
        /// The plant's actual wake for tick k, ns.
        plant_wake_ns,
        /// Measurement{k} published, ns.
        measurement_publish_ns,
        /// The observer took Measurement{k}, ns.
        observer_input_ns,
        /// Estimate{k} published, ns.
        estimate_publish_ns,
        /// The controller took Estimate{k}, ns.
        controller_input_ns,
        /// Command{k} published, ns.
        command_publish_ns,
    }
}

fn wheels(v: &[f64]) -> [Real; NUM_STATIONS] {
    std::array::from_fn(|j| Real(v[WHEEL0 + j]))
}

/// The 17-degree-of-freedom state: body heave, pitch, roll and the 14 road wheels
/// (stations right-1…7, left-1…7), from static equilibrium, and their rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StateRecord {
    /// Body heave of the centre of gravity (z up), m.
    pub heave_m: Real,
    /// Body pitch φ (rear up positive), rad.
    pub pitch_rad: Real,
    /// Body roll θ (right up positive), rad.
    pub roll_rad: Real,
    /// Vertical position of each road wheel, stations right-1…7, left-1…7, m.
    pub wheel_heave_m: [Real; NUM_STATIONS],
    /// Body heave rate, m/s.
    pub heave_rate_m_s: Real,
    /// Body pitch rate, rad/s.
    pub pitch_rate_rad_s: Real,
    /// Body roll rate, rad/s.
    pub roll_rate_rad_s: Real,
    /// Vertical velocity of each road wheel, stations right-1…7, left-1…7, m/s.
    pub wheel_heave_rate_m_s: [Real; NUM_STATIONS],
}

impl From<&VehicleState> for StateRecord {
    fn from(x: &VehicleState) -> Self {
        Self {
            heave_m: Real(x.position[HEAVE]),
            pitch_rad: Real(x.position[PITCH]),
            roll_rad: Real(x.position[ROLL]),
            wheel_heave_m: wheels(&x.position),
            heave_rate_m_s: Real(x.velocity[HEAVE]),
            pitch_rate_rad_s: Real(x.velocity[PITCH]),
            roll_rate_rad_s: Real(x.velocity[ROLL]),
            wheel_heave_rate_m_s: wheels(&x.velocity),
        }
    }
}

impl From<&StateRecord> for VehicleState {
    fn from(r: &StateRecord) -> Self {
        let mut x = VehicleState::AT_REST;
        x.position[HEAVE] = r.heave_m.0;
        x.position[PITCH] = r.pitch_rad.0;
        x.position[ROLL] = r.roll_rad.0;
        x.velocity[HEAVE] = r.heave_rate_m_s.0;
        x.velocity[PITCH] = r.pitch_rate_rad_s.0;
        x.velocity[ROLL] = r.roll_rate_rad_s.0;
        for j in 0..NUM_STATIONS {
            x.position[WHEEL0 + j] = r.wheel_heave_m[j].0;
            x.velocity[WHEEL0 + j] = r.wheel_heave_rate_m_s[j].0;
        }
        x
    }
}

/// Diagonal of an estimate's covariance, in the layout of the state (squared units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct VarianceRecord {
    /// Variance of body heave, m².
    pub heave_m2: Real,
    /// Variance of body pitch, rad².
    pub pitch_rad2: Real,
    /// Variance of body roll, rad².
    pub roll_rad2: Real,
    /// Variance of each road wheel's position, stations right-1…7, left-1…7, m².
    pub wheel_heave_m2: [Real; NUM_STATIONS],
    /// Variance of body heave rate, m²/s².
    pub heave_rate_m2_s2: Real,
    /// Variance of body pitch rate, rad²/s².
    pub pitch_rate_rad2_s2: Real,
    /// Variance of body roll rate, rad²/s².
    pub roll_rate_rad2_s2: Real,
    /// Variance of each road wheel's velocity, stations right-1…7, left-1…7, m²/s².
    pub wheel_heave_rate_m2_s2: [Real; NUM_STATIONS],
}

impl From<&VehicleState> for VarianceRecord {
    fn from(x: &VehicleState) -> Self {
        let s = StateRecord::from(x);
        Self {
            heave_m2: s.heave_m,
            pitch_rad2: s.pitch_rad,
            roll_rad2: s.roll_rad,
            wheel_heave_m2: s.wheel_heave_m,
            heave_rate_m2_s2: s.heave_rate_m_s,
            pitch_rate_rad2_s2: s.pitch_rate_rad_s,
            roll_rate_rad2_s2: s.roll_rate_rad_s,
            wheel_heave_rate_m2_s2: s.wheel_heave_rate_m_s,
        }
    }
}

impl From<&VarianceRecord> for VehicleState {
    fn from(v: &VarianceRecord) -> Self {
        VehicleState::from(&StateRecord {
            heave_m: v.heave_m2,
            pitch_rad: v.pitch_rad2,
            roll_rad: v.roll_rad2,
            wheel_heave_m: v.wheel_heave_m2,
            heave_rate_m_s: v.heave_rate_m2_s2,
            pitch_rate_rad_s: v.pitch_rate_rad2_s2,
            roll_rate_rad_s: v.roll_rate_rad2_s2,
            wheel_heave_rate_m_s: v.wheel_heave_rate_m2_s2,
        })
    }
}

/// One value per MR damper (right-1, right-7, left-1, left-7), A.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DampersRecord {
    /// Damper at right axle 1, A.
    pub right_1: Real,
    /// Damper at right axle 7, A.
    pub right_7: Real,
    /// Damper at left axle 1, A.
    pub left_1: Real,
    /// Damper at left axle 7, A.
    pub left_7: Real,
}

impl From<&[f64; 4]> for DampersRecord {
    fn from(c: &[f64; 4]) -> Self {
        Self {
            right_1: Real(c[0]),
            right_7: Real(c[1]),
            left_1: Real(c[2]),
            left_7: Real(c[3]),
        }
    }
}

impl From<&DampersRecord> for [f64; 4] {
    fn from(d: &DampersRecord) -> Self {
        [d.right_1.0, d.right_7.0, d.left_1.0, d.left_7.0]
    }
}

/// The (bit, constant name) of the named flags of a status type: `flag_table!(Type:
/// NAME, …)` gives `[(Type::NAME, "NAME"), …]`.
macro_rules! flag_table {
    ($status:ident: $($flag:ident),+) => {
        [$(($status::$flag, stringify!($flag))),+]
    };
}

/// The names of the set bits of `flags`, `|`-separated, from `names` (bit, constant
/// name), each in kebab case (`PASS_THROUGH` reads `pass-through`); an unnamed bit reads
/// `bit<i>`.
fn flag_names(flags: u32, names: &[(u32, &str)]) -> String {
    let mut out = Vec::new();
    for i in 0..32 {
        let bit = 1u32 << i;
        if flags & bit != 0 {
            match names.iter().find(|(b, _)| *b == bit) {
                Some((_, name)) => out.push(name.to_ascii_lowercase().replace('_', "-")),
                None => out.push(format!("bit{i}")),
            }
        }
    }
    out.join("|")
}

// ---------------------------------------------------------------------------------------
// Measurement.

/// The sensor channels of a measurement, SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SensorsRecord {
    /// IMU vertical acceleration (gravity removed), m/s².
    pub heave_acceleration_m_s2: Real,
    /// IMU pitch rate, rad/s.
    pub pitch_rate_rad_s: Real,
    /// IMU roll rate, rad/s.
    pub roll_rate_rad_s: Real,
    /// Spring deflection of each station (compression positive, static part included),
    /// stations right-1…7, left-1…7, m.
    pub deflection_m: [Real; NUM_STATIONS],
}

/// The record of a [`Measurement`] (plant → observer).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MeasurementRecord {
    /// Tick and stamps.
    pub header: HeaderRecord,
    /// Sensor readings at t_k.
    pub sensors: SensorsRecord,
    /// The true state x_k (read only by the `truth` observer).
    pub state: StateRecord,
    /// Currents applied over the last interval [t_(k−1), t_k), A.
    pub applied_current_a: DampersRecord,
    /// Currents applied from t_k over [t_k, t_(k+1)), A.
    pub current_a: DampersRecord,
}

impl Recordable for Measurement {
    const TOPIC: &'static str = "/measurement";
    const SCHEMA: &'static str = "skyloop.Measurement";
    type Record = MeasurementRecord;

    fn to_record(&self) -> MeasurementRecord {
        let s = &self.sensors;
        MeasurementRecord {
            header: (&self.header).into(),
            sensors: SensorsRecord {
                heave_acceleration_m_s2: Real(s[HEAVE_ACCELERATION]),
                pitch_rate_rad_s: Real(s[PITCH_RATE]),
                roll_rate_rad_s: Real(s[ROLL_RATE]),
                deflection_m: std::array::from_fn(|j| Real(s[DEFLECTION0 + j])),
            },
            state: (&self.state).into(),
            applied_current_a: (&self.applied_current_a).into(),
            current_a: (&self.current_a).into(),
        }
    }

    fn from_record(r: MeasurementRecord) -> Result<Self, RecordError> {
        let mut sensors = [0.0; skyloop_shared_types::messages::SENSOR_CHANNELS];
        sensors[HEAVE_ACCELERATION] = r.sensors.heave_acceleration_m_s2.0;
        sensors[PITCH_RATE] = r.sensors.pitch_rate_rad_s.0;
        sensors[ROLL_RATE] = r.sensors.roll_rate_rad_s.0;
        for j in 0..NUM_STATIONS {
            sensors[DEFLECTION0 + j] = r.sensors.deflection_m[j].0;
        }
        Ok(Measurement {
            header: r.header.into(),
            sensors,
            state: (&r.state).into(),
            applied_current_a: (&r.applied_current_a).into(),
            current_a: (&r.current_a).into(),
        })
    }

    fn stamp(&self) -> Stamp {
        (&self.header).into()
    }
}

// ---------------------------------------------------------------------------------------
// Truth.

/// Body accelerations at x_k.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BodyAccelerationRecord {
    /// Heave acceleration, m/s².
    pub heave_m_s2: Real,
    /// Pitch acceleration, rad/s².
    pub pitch_rad_s2: Real,
    /// Roll acceleration, rad/s².
    pub roll_rad_s2: Real,
}

const TICK_FLAGS: [(u32, &str); 2] = flag_table!(TickStatus: MISSED, SAFE_STATE);

/// What the plant did with the command due at a tick, and its counters so far.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TickStatusRecord {
    /// Bit set of TickStatus flags (1 missed: no fresh command at this tick; 2 the
    /// dampers at the safe current).
    pub flags: u32,
    /// Ticks that missed their command so far, this one included.
    pub misses: u64,
    /// Commands discarded as late so far.
    pub late: u64,
    /// Ticks run in the safe state so far, this one included.
    pub safe_state_ticks: u64,
    /// Names of the set flags, `|`-separated, for reading (ignored when read back).
    #[serde(default)]
    pub flag_names: String,
}

/// The record of a [`Truth`] (the full plant state, for evaluation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TruthRecord {
    /// Tick and stamps.
    pub header: HeaderRecord,
    /// The true state x_k.
    pub state: StateRecord,
    /// Currents applied over [t_k, t_(k+1)), A.
    pub applied_current_a: DampersRecord,
    /// Body accelerations at x_k.
    pub body_acceleration: BodyAccelerationRecord,
    /// The command taken at this tick and the loop's counters.
    pub status: TickStatusRecord,
}

impl Recordable for Truth {
    const TOPIC: &'static str = "/truth";
    const SCHEMA: &'static str = "skyloop.Truth";
    type Record = TruthRecord;

    fn to_record(&self) -> TruthRecord {
        let a = &self.body_acceleration;
        TruthRecord {
            header: (&self.header).into(),
            state: (&self.state).into(),
            applied_current_a: (&self.applied_current_a).into(),
            body_acceleration: BodyAccelerationRecord {
                heave_m_s2: Real(a[0]),
                pitch_rad_s2: Real(a[1]),
                roll_rad_s2: Real(a[2]),
            },
            status: TickStatusRecord {
                flags: self.status.flags,
                misses: self.status.misses,
                late: self.status.late,
                safe_state_ticks: self.status.safe_state_ticks,
                flag_names: flag_names(self.status.flags, &TICK_FLAGS),
            },
        }
    }

    fn from_record(r: TruthRecord) -> Result<Self, RecordError> {
        let a = &r.body_acceleration;
        Ok(Truth {
            header: r.header.into(),
            state: (&r.state).into(),
            applied_current_a: (&r.applied_current_a).into(),
            body_acceleration: [a.heave_m_s2.0, a.pitch_rad_s2.0, a.roll_rad_s2.0],
            status: TickStatus {
                flags: r.status.flags,
                misses: r.status.misses,
                late: r.status.late,
                safe_state_ticks: r.status.safe_state_ticks,
            },
        })
    }

    fn stamp(&self) -> Stamp {
        (&self.header).into()
    }
}

// ---------------------------------------------------------------------------------------
// Estimate.

const ESTIMATE_FLAGS: [(u32, &str); 10] = flag_table!(EstimateStatus:
    PASS_THROUGH, BAD_INPUT, EKF, FIXED_GAIN, REJECTED_NON_FINITE, REJECTED_SATURATED,
    REJECTED_FROZEN, COVARIANCE_RESET, PREDICTION_ONLY, ROAD_EVENT);

/// Flags of an estimate.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EstimateStatusRecord {
    /// Bit set of EstimateStatus flags (the value that is read back).
    pub flags: u32,
    /// Bit i set: sensor channel i was rejected at this tick (0–2 the IMU, 3+j the
    /// deflection of station j).
    pub rejected_channels: u32,
    /// Names of the set flags, `|`-separated, for reading (ignored when read back).
    #[serde(default)]
    pub flag_names: String,
}

/// The record of an [`Estimate`] (observer → controller).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EstimateRecord {
    /// Tick and stamps.
    pub header: HeaderRecord,
    /// Estimated state x̂_k.
    pub state: StateRecord,
    /// Diagonal of the estimate's covariance (zero for the pass-through).
    pub variance: VarianceRecord,
    /// Normalised innovation squared of this tick's update (0 for the pass-through).
    pub nis: Real,
    /// Channels in the update: the degrees of freedom of NIS's χ².
    pub nis_dof: u32,
    /// Flags.
    pub status: EstimateStatusRecord,
    /// Timing of this control step so far.
    pub stamps: StampsRecord,
}

impl Recordable for Estimate {
    const TOPIC: &'static str = "/estimate";
    const SCHEMA: &'static str = "skyloop.Estimate";
    type Record = EstimateRecord;

    fn to_record(&self) -> EstimateRecord {
        EstimateRecord {
            header: (&self.header).into(),
            state: (&self.state).into(),
            variance: (&self.variance).into(),
            nis: Real(self.nis),
            nis_dof: self.nis_dof,
            status: EstimateStatusRecord {
                flags: self.status.flags,
                rejected_channels: self.status.rejected_channels,
                flag_names: flag_names(self.status.flags, &ESTIMATE_FLAGS),
            },
            stamps: (&self.stamps).into(),
        }
    }

    fn from_record(r: EstimateRecord) -> Result<Self, RecordError> {
        Ok(Estimate {
            header: r.header.into(),
            state: (&r.state).into(),
            variance: (&r.variance).into(),
            nis: r.nis.0,
            nis_dof: r.nis_dof,
            status: EstimateStatus {
                flags: r.status.flags,
                rejected_channels: r.status.rejected_channels,
            },
            stamps: r.stamps.into(),
        })
    }

    fn stamp(&self) -> Stamp {
        (&self.header).into()
    }
}

// ---------------------------------------------------------------------------------------
// Command.

const COMMAND_FLAGS: [(u32, &str); 5] = flag_table!(CommandStatus:
    LAW_FAULT, BAD_ESTIMATE, LAW_SWAPPED, SLEW_LIMITED, SAFE_LAW);

/// Flags of a command.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandStatusRecord {
    /// Bit set of CommandStatus flags (the value that is read back).
    pub flags: u32,
    /// Names of the set flags, `|`-separated, for reading (ignored when read back).
    #[serde(default)]
    pub flag_names: String,
}

/// The record of a [`Command`] (controller → plant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandRecord {
    /// Tick and stamps (the tick of the estimate it was computed from).
    pub header: HeaderRecord,
    /// Commanded currents, A.
    pub current_a: DampersRecord,
    /// Name of the law that produced it.
    pub law: String,
    /// The 32 raw bytes of the law name, present only when `law` does not give them
    /// back (not UTF-8, or bytes after the terminating NUL): then they are read back.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law_name_bytes: Option<Vec<u8>>,
    /// Flags.
    pub status: CommandStatusRecord,
    /// Timing of this control step up to the command's publication.
    pub stamps: StampsRecord,
}

/// The law name of `bytes` and whether encoding that name gives `bytes` back.
fn law_name_text(bytes: &[u8; LAW_NAME_BYTES]) -> (String, bool) {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(LAW_NAME_BYTES);
    match std::str::from_utf8(&bytes[..end]) {
        Ok(text) => (text.to_string(), Command::encode_law_name(text) == *bytes),
        Err(_) => (String::from_utf8_lossy(&bytes[..end]).into_owned(), false),
    }
}

impl Recordable for Command {
    const TOPIC: &'static str = "/command";
    const SCHEMA: &'static str = "skyloop.Command";
    type Record = CommandRecord;

    fn to_record(&self) -> CommandRecord {
        let (law, exact) = law_name_text(&self.law_name);
        CommandRecord {
            header: (&self.header).into(),
            current_a: (&self.current_a).into(),
            law,
            law_name_bytes: (!exact).then(|| self.law_name.to_vec()),
            status: CommandStatusRecord {
                flags: self.status.flags,
                flag_names: flag_names(self.status.flags, &COMMAND_FLAGS),
            },
            stamps: (&self.stamps).into(),
        }
    }

    fn from_record(r: CommandRecord) -> Result<Self, RecordError> {
        let law_name = match &r.law_name_bytes {
            Some(raw) => <[u8; LAW_NAME_BYTES]>::try_from(raw.as_slice()).map_err(|_| {
                RecordError::LawName {
                    name: r.law.clone(),
                    detail: format!(
                        "law_name_bytes has {} bytes, not {LAW_NAME_BYTES}",
                        raw.len()
                    ),
                }
            })?,
            None => {
                let bytes = Command::encode_law_name(&r.law);
                if law_name_text(&bytes).0 != r.law {
                    return Err(RecordError::LawName {
                        name: r.law,
                        detail: format!(
                            "does not fit {LAW_NAME_BYTES} NUL-padded bytes (too long or holds NUL)"
                        ),
                    });
                }
                bytes
            }
        };
        Ok(Command {
            header: r.header.into(),
            current_a: (&r.current_a).into(),
            law_name,
            status: CommandStatus {
                flags: r.status.flags,
            },
            stamps: r.stamps.into(),
        })
    }

    fn stamp(&self) -> Stamp {
        (&self.header).into()
    }
}

// ---------------------------------------------------------------------------------------
// ServiceEvent.

/// What happened ([`ServiceEventKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum EventKindRecord {
    /// The service started; `text` is its StartedInfo as JSON.
    Started,
    /// A law took over at `tick`; `text` is a LawTookOverInfo as JSON.
    LawTookOver,
    /// A swap to `law` was refused; `text` is the reason.
    LawRefused,
    /// `law` faulted at `tick`; `text` is the fault's kind.
    LawFault,
}

/// Why a law took over ([`TakeOverCause`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum CauseRecord {
    /// Not a take-over.
    None,
    /// The law the controller started with.
    Start,
    /// A validated swap was installed.
    Swap,
    /// The running law faulted and this one took the same tick.
    Fallback,
}

/// The record of a [`ServiceEvent`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ServiceEventRecord {
    /// What happened.
    pub kind: EventKindRecord,
    /// Why a law took over (`none` for other kinds).
    pub cause: CauseRecord,
    /// The tick it belongs to; null for none (a start).
    pub tick: Option<u64>,
    /// CLOCK_MONOTONIC when it was published, ns.
    pub publish_ns: u64,
    /// Events the writer published before this one.
    pub sequence: u64,
    /// Process id of the writer.
    pub pid: u32,
    /// Generation of `law` (install number; 0 the safe law).
    pub generation: u64,
    /// The law concerned, empty if none.
    pub law: String,
    /// The law it replaced, for a take-over; empty otherwise.
    pub from_law: String,
    /// Details (a start's configuration and a take-over's plugin as JSON text, a
    /// refusal's reason, a fault's kind).
    pub text: String,
    /// Present when a text field of the message was unreadable (`<field>: <reason>`;
    /// that field is recorded empty); such a record is not read back.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unreadable: Option<String>,
}

fn text_of<const N: usize>(
    t: &FixedText<N>,
    field: &'static str,
    unreadable: &mut Vec<String>,
) -> String {
    match t.as_str() {
        Ok(s) => s.to_string(),
        Err(e) => {
            unreadable.push(format!("{field}: {e}"));
            String::new()
        }
    }
}

impl Recordable for ServiceEvent {
    /// The events of one source go to [`event_topic`]; this topic is only the default of
    /// [`crate::RecordingWriter::write`].
    const TOPIC: &'static str = "/events";
    const SCHEMA: &'static str = "skyloop.ServiceEvent";
    type Record = ServiceEventRecord;

    fn to_record(&self) -> ServiceEventRecord {
        let mut unreadable = Vec::new();
        let law = text_of(&self.law, "law", &mut unreadable);
        let from_law = text_of(&self.from_law, "from_law", &mut unreadable);
        let text = text_of(&self.text, "text", &mut unreadable);
        ServiceEventRecord {
            kind: match self.kind {
                ServiceEventKind::Started => EventKindRecord::Started,
                ServiceEventKind::LawTookOver => EventKindRecord::LawTookOver,
                ServiceEventKind::LawRefused => EventKindRecord::LawRefused,
                ServiceEventKind::LawFault => EventKindRecord::LawFault,
            },
            cause: match self.cause {
                TakeOverCause::None => CauseRecord::None,
                TakeOverCause::Start => CauseRecord::Start,
                TakeOverCause::Swap => CauseRecord::Swap,
                TakeOverCause::Fallback => CauseRecord::Fallback,
            },
            tick: (self.tick != NO_TICK).then_some(self.tick),
            publish_ns: self.publish_ns,
            sequence: self.sequence,
            pid: self.pid,
            generation: self.generation,
            law,
            from_law,
            text,
            unreadable: (!unreadable.is_empty()).then(|| unreadable.join("; ")),
        }
    }

    fn from_record(r: ServiceEventRecord) -> Result<Self, RecordError> {
        if let Some(detail) = r.unreadable {
            return Err(RecordError::UnreadableText {
                field: "event text",
                detail,
            });
        }
        Ok(ServiceEvent {
            kind: match r.kind {
                EventKindRecord::Started => ServiceEventKind::Started,
                EventKindRecord::LawTookOver => ServiceEventKind::LawTookOver,
                EventKindRecord::LawRefused => ServiceEventKind::LawRefused,
                EventKindRecord::LawFault => ServiceEventKind::LawFault,
            },
            cause: match r.cause {
                CauseRecord::None => TakeOverCause::None,
                CauseRecord::Start => TakeOverCause::Start,
                CauseRecord::Swap => TakeOverCause::Swap,
                CauseRecord::Fallback => TakeOverCause::Fallback,
            },
            tick: r.tick.unwrap_or(NO_TICK),
            publish_ns: r.publish_ns,
            sequence: r.sequence,
            pid: r.pid,
            generation: r.generation,
            law: FixedText::new(&r.law, "the event's law")?,
            from_law: FixedText::new(&r.from_law, "the event's from_law")?,
            text: FixedText::new(&r.text, "the event's text")?,
        })
    }

    fn stamp(&self) -> Stamp {
        Stamp::new(self.tick, self.publish_ns)
    }
}

// ---------------------------------------------------------------------------------------
// Gap.

/// Ticks of a topic that the recorder did not get (a subscriber's buffer overflowed, a
/// publisher restarted, …), on the topic [`GAP_TOPIC`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Gap {
    /// The topic that has the gap (an MCAP topic, e.g. "/measurement").
    pub topic: String,
    /// First missing tick.
    pub first_tick: u64,
    /// Last missing tick (inclusive).
    pub last_tick: u64,
    /// Why, as far as the recorder knows.
    pub reason: String,
}

/// The topic of [`Gap`]s.
pub const GAP_TOPIC: &str = "/gaps";
/// The schema name of [`Gap`].
pub const GAP_SCHEMA: &str = "skyloop.Gap";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flag_names_name_known_bits_and_number_others() {
        assert_eq!(flag_names(0, &ESTIMATE_FLAGS), "");
        assert_eq!(
            flag_names(
                EstimateStatus::EKF | EstimateStatus::BAD_INPUT,
                &ESTIMATE_FLAGS
            ),
            "bad-input|ekf"
        );
        assert_eq!(flag_names(1 << 31, &COMMAND_FLAGS), "bit31");
        assert_eq!(
            flag_names(EstimateStatus::REJECTED_NON_FINITE, &ESTIMATE_FLAGS),
            "rejected-non-finite"
        );
        assert_eq!(
            flag_names(TickStatus::SAFE_STATE, &TICK_FLAGS),
            "safe-state"
        );
    }

    #[test]
    fn a_law_name_with_bytes_after_its_nul_keeps_its_raw_bytes() {
        let mut bytes = Command::encode_law_name("passive");
        assert_eq!(law_name_text(&bytes), ("passive".to_string(), true));
        bytes[20] = 7;
        assert_eq!(law_name_text(&bytes), ("passive".to_string(), false));
        bytes[0] = 0xff;
        assert!(!law_name_text(&bytes).1);
    }
}
