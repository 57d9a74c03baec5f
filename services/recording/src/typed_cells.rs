//! [`TypedCells`]: the CSV cells of a record type written straight from its fields, for
//! the export's tables of the per-tick records (measurement, truth, estimate, command).
//!
//! The generic flattening ([`crate::row_cells::RowCells`]) walks a record through serde
//! and leaves a trace of its structure per row, to find the rows whose columns change;
//! at 14 million cells a minute of recording that walk was a quarter of an export. A
//! record type whose leaves are the same in every row (or nearly every: a command keeps
//! its law name's raw bytes only when the name does not give them back) needs neither:
//! its fields are written here in declaration order, each number by the formatter the
//! generic path uses (serde_json's [`CompactFormatter`], so shortest round-trip text for
//! an f64, [`itoa`]'s digits for an integer), a non-finite [`Real`] as its text, a string
//! by [`push_quoted`]. The text is the generic path's byte for byte (tested below for
//! every type, the special values included); the export checks it again on the first
//! row of every run it writes this way.
//!
//! [`itoa`]: https://docs.rs/itoa

use crate::real::Real;
use crate::records::{
    BodyAccelerationRecord, CommandRecord, CommandStatusRecord, DampersRecord, EstimateRecord,
    EstimateStatusRecord, MeasurementRecord, SensorsRecord, StateRecord, TickStatusRecord,
    TruthRecord, VarianceRecord,
};
use crate::row_cells::{push_quoted, ShortCopy};
use serde_json::ser::{CompactFormatter, Formatter};

/// A value whose CSV cells can be written without serde.
pub(crate) trait TypedCells {
    /// Appends `,` and the text of each leaf, in the order and with the text of the
    /// generic flattening; false when this value's leaves are not its type's usual ones
    /// (the line is then to be flattened the generic way).
    fn push_cells(&self, line: &mut Vec<u8>) -> bool;
}

impl TypedCells for Real {
    fn push_cells(&self, line: &mut Vec<u8>) -> bool {
        line.push(b',');
        // As `Real`'s Serialize for a human-readable format: a string if non-finite.
        match Real::non_finite_text(self.0) {
            Some(text) => push_quoted(text, line),
            None => {
                let _ = CompactFormatter.write_f64(&mut ShortCopy(line), self.0);
            }
        }
        true
    }
}

impl TypedCells for u64 {
    fn push_cells(&self, line: &mut Vec<u8>) -> bool {
        line.push(b',');
        let _ = CompactFormatter.write_u64(&mut ShortCopy(line), *self);
        true
    }
}

impl TypedCells for u32 {
    fn push_cells(&self, line: &mut Vec<u8>) -> bool {
        line.push(b',');
        let _ = CompactFormatter.write_u32(&mut ShortCopy(line), *self);
        true
    }
}

impl TypedCells for String {
    fn push_cells(&self, line: &mut Vec<u8>) -> bool {
        line.push(b',');
        push_quoted(self, line);
        true
    }
}

impl<T: TypedCells, const N: usize> TypedCells for [T; N] {
    fn push_cells(&self, line: &mut Vec<u8>) -> bool {
        self.iter().all(|item| item.push_cells(line))
    }
}

/// A command's `law_name_bytes`, serialised only when present: absent, it has no cell;
/// present, the row has 32 more leaves than usual (not written here).
impl TypedCells for Option<Vec<u8>> {
    fn push_cells(&self, _: &mut Vec<u8>) -> bool {
        self.is_none()
    }
}

/// [`TypedCells`] for record structs, each field in turn: `$record { $field, … }` lists
/// every field (the destructuring makes the compiler check that none is missing) in
/// declaration order (which the tests check). The records of plain u64 fields
/// (`HeaderRecord`, `StampsRecord`) get theirs from `u64_record!` in [`crate::records`].
macro_rules! typed_cells {
    ($($record:ident { $($field:ident),+ $(,)? })+) => {$(
        impl TypedCells for $record {
            fn push_cells(&self, line: &mut Vec<u8>) -> bool {
                let $record { $($field),+ } = self;
                $(
                    if !$field.push_cells(line) {
                        return false;
                    }
                )+
                true
            }
        }
    )+};
}

typed_cells! {
    StateRecord {
        heave_m,
        pitch_rad,
        roll_rad,
        wheel_heave_m,
        heave_rate_m_s,
        pitch_rate_rad_s,
        roll_rate_rad_s,
        wheel_heave_rate_m_s,
    }
    VarianceRecord {
        heave_m2,
        pitch_rad2,
        roll_rad2,
        wheel_heave_m2,
        heave_rate_m2_s2,
        pitch_rate_rad2_s2,
        roll_rate_rad2_s2,
        wheel_heave_rate_m2_s2,
    }
    DampersRecord { right_1, right_7, left_1, left_7 }
    SensorsRecord { heave_acceleration_m_s2, pitch_rate_rad_s, roll_rate_rad_s, deflection_m }
    MeasurementRecord { header, sensors, state, applied_current_a, current_a }
    BodyAccelerationRecord { heave_m_s2, pitch_rad_s2, roll_rad_s2 }
    TickStatusRecord { flags, misses, late, safe_state_ticks, flag_names }
    TruthRecord { header, state, applied_current_a, body_acceleration, status }
    EstimateStatusRecord { flags, rejected_channels, flag_names }
    EstimateRecord { header, state, variance, nis, nis_dof, status, stamps }
    CommandStatusRecord { flags, flag_names }
    CommandRecord { header, current_a, law, law_name_bytes, status, stamps }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random_messages::Random;
    use crate::records::{HeaderRecord, Recordable};
    use crate::row_cells::RowCells;
    use serde::Serialize;

    /// `record`'s line by the typed writer, or None where it declines; and by the
    /// generic flattening.
    fn both_lines<R: TypedCells + Serialize>(record: &R) -> (Option<Vec<u8>>, Vec<u8>) {
        let mut cells = RowCells::default();
        cells.set_leading(|line| line.extend_from_slice(b"1,2,3"));
        cells.flatten(record).unwrap();
        let generic = cells.line.clone();
        let typed = cells
            .write_typed(|line| record.push_cells(line))
            .then(|| cells.line.clone());
        (typed, generic)
    }

    fn same_line<R: TypedCells + Serialize>(record: &R) {
        let (typed, generic) = both_lines(record);
        let text = String::from_utf8_lossy(&generic);
        assert_eq!(typed.as_deref(), Some(&generic[..]), "{text}");
    }

    #[test]
    fn every_typed_record_is_written_as_the_generic_flattening_writes_it() {
        let mut random = Random(0x5eed);
        for _ in 0..2000 {
            same_line(&random.measurement().to_record());
            same_line(&random.truth().to_record());
            same_line(&random.estimate().to_record());
            let command = random.command(4).to_record();
            match command.law_name_bytes {
                None => same_line(&command),
                // Its 32 more leaves are the generic path's.
                Some(_) => assert_eq!(both_lines(&command).0, None),
            }
        }
    }

    #[test]
    fn special_values_are_written_as_the_generic_flattening_writes_them() {
        let specials = [
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            5e-324,
            f64::MAX,
            1e21,
            1e-7,
            123456789.0,
        ];
        for v in specials {
            let dampers = DampersRecord {
                right_1: Real(v),
                right_7: Real(-v),
                left_1: Real(v * 0.5),
                left_7: Real(v * 3.0),
            };
            same_line(&dampers);
        }
        let (typed, _) = both_lines(&DampersRecord {
            right_1: Real(f64::NAN),
            right_7: Real(-0.0),
            left_1: Real(f64::NEG_INFINITY),
            left_7: Real(1e300),
        });
        assert_eq!(typed.unwrap(), b"1,2,3,NaN,-0.0,-inf,1e+300");
        for n in [0, 9, 10, u64::MAX] {
            same_line(&HeaderRecord {
                tick: n,
                sim_time_ns: n / 3,
                release_ns: 1,
                input_arrival_ns: 0,
                publish_ns: n,
            });
        }
    }
}
