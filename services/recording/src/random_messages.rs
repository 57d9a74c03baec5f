//! Random wire messages for the crate's unit tests of the CSV export (the integration
//! tests have their own in `tests/it/common`): any f64 bit pattern, the special values
//! (NaN, ±∞, ±0, subnormals) often, law names whose raw bytes do not round-trip.

use skyloop_shared_types::messages::{
    Command, CommandStatus, Estimate, EstimateStatus, Measurement, MessageHeader, StepStamps,
    TickStatus, Truth, SENSOR_CHANNELS,
};
use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::NUM_DOF;

/// xorshift64*.
pub(crate) struct Random(pub u64);

impl Random {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// An integer, small (few digits) as often as any.
    fn integer(&mut self) -> u64 {
        match self.next() % 3 {
            0 => self.next() % 1000,
            _ => self.next(),
        }
    }

    fn f64(&mut self) -> f64 {
        const SPECIAL: [f64; 11] = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            5e-324,
            -5e-324,
            0.1,
        ];
        match self.next() % 8 {
            0 => SPECIAL[(self.next() % SPECIAL.len() as u64) as usize],
            1 | 2 => (self.next() as i64 as f64) * 1e-19,
            3 => (self.next() % 2000) as f64 - 1000.0,
            _ => f64::from_bits(self.next()),
        }
    }

    fn array<const N: usize>(&mut self) -> [f64; N] {
        std::array::from_fn(|_| self.f64())
    }

    fn header(&mut self) -> MessageHeader {
        MessageHeader {
            tick: self.integer(),
            sim_time_ns: self.integer(),
            release_ns: self.integer(),
            input_arrival_ns: self.integer(),
            publish_ns: self.integer(),
        }
    }

    fn state(&mut self) -> VehicleState {
        VehicleState {
            position: self.array::<NUM_DOF>(),
            velocity: self.array::<NUM_DOF>(),
        }
    }

    fn stamps(&mut self) -> StepStamps {
        StepStamps {
            release_ns: self.integer(),
            plant_wake_ns: self.integer(),
            measurement_publish_ns: self.integer(),
            observer_input_ns: self.integer(),
            estimate_publish_ns: self.integer(),
            controller_input_ns: self.integer(),
            command_publish_ns: self.integer(),
        }
    }

    fn flags(&mut self) -> u32 {
        match self.next() % 3 {
            0 => 0,
            1 => (self.next() % 16) as u32,
            _ => self.next() as u32,
        }
    }

    pub fn measurement(&mut self) -> Measurement {
        Measurement {
            header: self.header(),
            sensors: self.array::<SENSOR_CHANNELS>(),
            state: self.state(),
            applied_current_a: self.array(),
            current_a: self.array(),
        }
    }

    pub fn truth(&mut self) -> Truth {
        Truth {
            header: self.header(),
            state: self.state(),
            applied_current_a: self.array(),
            body_acceleration: self.array(),
            status: TickStatus {
                flags: self.flags(),
                misses: self.integer(),
                late: self.integer(),
                safe_state_ticks: self.integer(),
            },
        }
    }

    pub fn estimate(&mut self) -> Estimate {
        Estimate {
            header: self.header(),
            state: self.state(),
            variance: self.state(),
            nis: self.f64(),
            nis_dof: self.integer() as u32,
            status: EstimateStatus {
                flags: self.flags(),
                rejected_channels: self.flags(),
            },
            stamps: self.stamps(),
        }
    }

    /// A command; one in `raw_one_in` has a law name whose raw bytes are kept.
    pub fn command(&mut self, raw_one_in: u64) -> Command {
        const NAMES: [&str; 5] = ["passive", "skyhook-linear", "a,b", " padded", "say \"hi\""];
        let law_name = if self.next().is_multiple_of(raw_one_in) {
            std::array::from_fn(|_| self.next() as u8)
        } else {
            Command::encode_law_name(NAMES[(self.next() % NAMES.len() as u64) as usize])
        };
        Command {
            header: self.header(),
            current_a: self.array(),
            law_name,
            status: CommandStatus {
                flags: self.flags(),
            },
            stamps: self.stamps(),
        }
    }
}
