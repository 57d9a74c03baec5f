//! The value references of the two FMUs: consecutive blocks of one kind each, numbered
//! from 0 in block order. The variable table ([`crate::variables`]) is built by walking
//! these blocks, and the slaves decode an importer's value reference with the same blocks,
//! so a name and its value reference cannot drift apart. Decoding is a walk over a dozen
//! blocks: no allocation, no lookup table, fit for the law's real-time path.

use skyloop_shared_types::messages::SENSOR_CHANNELS;
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_DOF, NUM_STATIONS};

/// One block: `len` consecutive value references of kind `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block<K> {
    /// What the block's variables are.
    pub kind: K,
    /// How many there are.
    pub len: u32,
}

/// The value references of one FMU kind, as a list of blocks.
#[derive(Debug, Clone, Copy)]
pub struct Layout<K: 'static> {
    blocks: &'static [Block<K>],
}

impl<K: Copy + PartialEq + std::fmt::Debug> Layout<K> {
    /// The layout of `blocks`, numbered from 0.
    pub const fn new(blocks: &'static [Block<K>]) -> Self {
        Self { blocks }
    }

    /// The kind and the index within its block of value reference `vr`, or `None` for a
    /// value reference this FMU does not have.
    pub fn decode(&self, vr: u32) -> Option<(K, usize)> {
        // Blocks are walked in order, so `vr >= base` holds at every block reached.
        let mut base = 0u32;
        for b in self.blocks {
            if vr - base < b.len {
                return Some((b.kind, (vr - base) as usize));
            }
            base += b.len;
        }
        None
    }

    /// The value reference of variable `index` of block `kind`. Panics when the layout
    /// has no such variable (a programming error: the callers name their own blocks).
    pub fn value_reference(&self, kind: K, index: usize) -> u32 {
        let mut base = 0u32;
        for b in self.blocks {
            if b.kind == kind {
                assert!(
                    index < b.len as usize,
                    "{kind:?} has {} variables, not {index}",
                    b.len
                );
                return base + index as u32;
            }
            base += b.len;
        }
        panic!("the layout has no block {kind:?}")
    }

    /// Every variable in value-reference order: (kind, index in its block, value
    /// reference).
    pub fn iter(&self) -> impl Iterator<Item = (K, usize, u32)> + '_ {
        let mut base = 0u32;
        self.blocks.iter().flat_map(move |b| {
            let first = base;
            base += b.len;
            (0..b.len).map(move |i| (b.kind, i as usize, first + i))
        })
    }

    /// Number of value references.
    pub fn len(&self) -> u32 {
        self.blocks.iter().map(|b| b.len).sum()
    }

    /// True when the layout has no variables (never for the two FMUs).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The plant FMU's variables by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlantVar {
    /// FMI 3.0's independent variable `time`, s (not in the FMI 2.0 description).
    Time,
    /// Input: the current of damper d over the next tick(s), A.
    Current,
    /// Parameter: the built-in scenario's name.
    Scenario,
    /// Parameter: the speed of the bump and iso8608 roads, m/s.
    Speed,
    /// Parameter: the seed of the iso8608 road.
    Seed,
    /// Output: heave m/s², pitch rad/s², roll rad/s² from the equations of motion.
    BodyAcceleration,
    /// Output: generalised position `dof` (state order).
    Position,
    /// Output: rate of generalised position `dof`.
    Rate,
    /// Output: sensor channel `c` of Measurement{k}.
    Sensor,
    /// Output: relative velocity of damper d, m/s.
    DamperVelocity,
    /// Output: force of damper d, N.
    DamperForce,
    /// Output: wheel-to-ground force of station j, N.
    GroundForce,
    /// Output: spring-package deflection of station j, m.
    SpringDeflection,
    /// Output: road height under the wheel of station j, m.
    RoadHeight,
}

/// The plant's value references: 0 `time`, 1–4 the currents, 5–7 the parameters, then the
/// outputs.
pub const PLANT: Layout<PlantVar> = Layout::new(&[
    Block {
        kind: PlantVar::Time,
        len: 1,
    },
    Block {
        kind: PlantVar::Current,
        len: NUM_DAMPERS as u32,
    },
    Block {
        kind: PlantVar::Scenario,
        len: 1,
    },
    Block {
        kind: PlantVar::Speed,
        len: 1,
    },
    Block {
        kind: PlantVar::Seed,
        len: 1,
    },
    Block {
        kind: PlantVar::BodyAcceleration,
        len: 3,
    },
    Block {
        kind: PlantVar::Position,
        len: NUM_DOF as u32,
    },
    Block {
        kind: PlantVar::Rate,
        len: NUM_DOF as u32,
    },
    Block {
        kind: PlantVar::Sensor,
        len: SENSOR_CHANNELS as u32,
    },
    Block {
        kind: PlantVar::DamperVelocity,
        len: NUM_DAMPERS as u32,
    },
    Block {
        kind: PlantVar::DamperForce,
        len: NUM_DAMPERS as u32,
    },
    Block {
        kind: PlantVar::GroundForce,
        len: NUM_STATIONS as u32,
    },
    Block {
        kind: PlantVar::SpringDeflection,
        len: NUM_STATIONS as u32,
    },
    Block {
        kind: PlantVar::RoadHeight,
        len: NUM_STATIONS as u32,
    },
]);

/// The law FMU's variables by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LawVar {
    /// FMI 3.0's independent variable `time`, s (not in the FMI 2.0 description).
    Time,
    /// Input: generalised position `dof` of the state the law reads.
    Position,
    /// Input: rate of generalised position `dof`.
    Rate,
    /// Input: `time_s`, the time of the state, s (the built-in laws do not read it).
    TimeInput,
    /// Output: the current the law commands for damper d, A.
    Current,
}

/// The law's value references: 0 `time`, 1–17 positions, 18–34 rates, 35 `time_s`, 36–39
/// the commanded currents.
pub const LAW: Layout<LawVar> = Layout::new(&[
    Block {
        kind: LawVar::Time,
        len: 1,
    },
    Block {
        kind: LawVar::Position,
        len: NUM_DOF as u32,
    },
    Block {
        kind: LawVar::Rate,
        len: NUM_DOF as u32,
    },
    Block {
        kind: LawVar::TimeInput,
        len: 1,
    },
    Block {
        kind: LawVar::Current,
        len: NUM_DAMPERS as u32,
    },
]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decode_inverts_value_reference_for_every_variable() {
        for (kind, index, vr) in PLANT.iter() {
            assert_eq!(PLANT.decode(vr), Some((kind, index)));
            assert_eq!(PLANT.value_reference(kind, index), vr);
        }
        for (kind, index, vr) in LAW.iter() {
            assert_eq!(LAW.decode(vr), Some((kind, index)));
            assert_eq!(LAW.value_reference(kind, index), vr);
        }
    }

    #[test]
    fn references_past_the_end_decode_to_nothing() {
        assert_eq!(PLANT.decode(PLANT.len()), None);
        assert_eq!(PLANT.decode(u32::MAX), None);
        assert_eq!(LAW.decode(LAW.len()), None);
    }

    #[test]
    fn the_documented_numbers_hold() {
        assert_eq!(PLANT.value_reference(PlantVar::Time, 0), 0);
        assert_eq!(PLANT.value_reference(PlantVar::Current, 0), 1);
        assert_eq!(PLANT.value_reference(PlantVar::Scenario, 0), 5);
        assert_eq!(PLANT.value_reference(PlantVar::Seed, 0), 7);
        assert_eq!(LAW.value_reference(LawVar::Rate, 0), 18);
        assert_eq!(LAW.value_reference(LawVar::TimeInput, 0), 35);
        assert_eq!(LAW.value_reference(LawVar::Current, 3), 39);
    }
}
