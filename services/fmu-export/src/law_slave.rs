//! The law FMU's slave: a built-in control law, `kind.instantiate(&LawParams::from_model
//! (&model))` — the very code the native law plugins step — behind FMI. Inputs are the
//! state the law reads (17 positions, 17 rates) and `time_s`; outputs the four commanded
//! currents. `doStep(t, n ticks)` steps the law once per tick on the inputs as set, so
//! the outputs after it are the law's currents of its last tick; before the first
//! `doStep` they are the law at the start inputs (the vehicle at rest). The outputs do
//! not depend on the inputs set at the same communication point (no direct feedthrough),
//! so a plant and this law in one loop form no algebraic loop.
//!
//! `set_real` → `do_step` → `get_real` neither allocates, locks, logs nor does I/O (a
//! test holds it with the counting allocator): skyloop imports a law FMU onto its
//! real-time thread.
//!
//! **FMU state.** Time, tick, inputs and last outputs, copied or serialised bit for bit
//! (little-endian). The built-in laws keep nothing between steps (each is a function of
//! the state it reads), so nothing else is needed.

use crate::error::SlaveError;
use crate::fmi_version::FmiVersion;
use crate::kind::ExportKind;
use crate::layout::{LawVar, LAW};
use crate::slave::{same_length, CoSimulationSlave, FmuState, InstantiateError};
use crate::state_machine::{check, Call, FmiState};
use crate::ticks::{check_communication_point, step_ticks};
use skyloop_model::{ControlLaw, LawKind, LawParams, VehicleModel};
use skyloop_shared_types::config::VehicleConfig;
use skyloop_shared_types::state::VehicleState;
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_DOF};

/// Number of inputs: positions, rates, `time_s`.
const INPUTS: usize = 2 * NUM_DOF + 1;
const TIME_INPUT: usize = 2 * NUM_DOF;

/// The law FMU.
pub struct LawSlave {
    fmi: FmiVersion,
    kind: LawKind,
    law: Box<dyn ControlLaw>,
    tick_s: f64,
    /// The law at the start inputs.
    start_outputs: [f64; NUM_DAMPERS],
    state: LawState,
}

/// Everything that changes: the law FMU's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawState {
    fmi_state: FmiState,
    start_time_s: f64,
    tick: u64,
    inputs: [f64; INPUTS],
    outputs: [f64; NUM_DAMPERS],
}

/// `SKYLAW` and the serialisation's version.
const MAGIC: [u8; 8] = *b"SKYLAW\x00\x01";
/// Bytes of a serialised state: magic, law, FMI state, start time, tick, inputs, outputs.
const SERIALIZED_LEN: usize = 8 + 1 + 1 + 8 + 8 + 8 * INPUTS + 8 * NUM_DAMPERS;

impl LawSlave {
    /// Law `kind` for `vehicle`, instantiated.
    pub fn new(
        fmi: FmiVersion,
        kind: LawKind,
        vehicle: &VehicleConfig,
    ) -> Result<Self, InstantiateError> {
        let model = VehicleModel::new(vehicle)?;
        let mut law = kind.instantiate(&LawParams::from_model(&model));
        let start_outputs = law.step(&VehicleState::AT_REST).current_a;
        Ok(Self {
            fmi,
            kind,
            law,
            tick_s: vehicle.tick_period_s,
            start_outputs,
            state: LawState::start(start_outputs),
        })
    }

    fn decode(&self, vr: u32) -> Result<(LawVar, usize), SlaveError> {
        match LAW.decode(vr) {
            Some((LawVar::Time, _)) if self.fmi == FmiVersion::V2 => {
                Err(SlaveError::UnknownValueReference { vr })
            }
            Some(v) => Ok(v),
            None => Err(SlaveError::UnknownValueReference { vr }),
        }
    }

    /// The state the law reads, from the inputs.
    fn vehicle_state(&self) -> VehicleState {
        let mut s = VehicleState::AT_REST;
        s.position.copy_from_slice(&self.state.inputs[..NUM_DOF]);
        s.velocity
            .copy_from_slice(&self.state.inputs[NUM_DOF..2 * NUM_DOF]);
        s
    }

    fn input_index(kind: LawVar, i: usize) -> Option<usize> {
        match kind {
            LawVar::Position => Some(i),
            LawVar::Rate => Some(NUM_DOF + i),
            LawVar::TimeInput => Some(TIME_INPUT),
            LawVar::Time | LawVar::Current => None,
        }
    }
}

impl LawState {
    fn start(outputs: [f64; NUM_DAMPERS]) -> Self {
        Self {
            fmi_state: FmiState::Instantiated,
            start_time_s: 0.0,
            tick: 0,
            inputs: [0.0; INPUTS],
            outputs,
        }
    }

    fn to_bytes(self, kind: LawKind) -> Vec<u8> {
        let mut b = Vec::with_capacity(SERIALIZED_LEN);
        b.extend_from_slice(&MAGIC);
        b.push(law_code(kind));
        b.push(self.fmi_state.code());
        b.extend_from_slice(&self.start_time_s.to_le_bytes());
        b.extend_from_slice(&self.tick.to_le_bytes());
        for v in self.inputs.iter().chain(&self.outputs) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    fn from_bytes(bytes: &[u8], kind: LawKind) -> Result<Self, SlaveError> {
        if bytes.len() != SERIALIZED_LEN || bytes[..8] != MAGIC {
            return Err(SlaveError::State(
                "not a serialised skyloop law state of this version",
            ));
        }
        if bytes[8] != law_code(kind) {
            return Err(SlaveError::State("it is another law's state"));
        }
        let fmi_state = FmiState::from_code(bytes[9])
            .ok_or(SlaveError::State("its FMI state code is unknown"))?;
        let word = |i: usize| -> [u8; 8] {
            let at = 10 + 8 * i;
            bytes[at..at + 8].try_into().expect("8 bytes")
        };
        let mut s = Self {
            fmi_state,
            start_time_s: f64::from_le_bytes(word(0)),
            tick: u64::from_le_bytes(word(1)),
            inputs: [0.0; INPUTS],
            outputs: [0.0; NUM_DAMPERS],
        };
        for (i, v) in s.inputs.iter_mut().chain(s.outputs.iter_mut()).enumerate() {
            *v = f64::from_le_bytes(word(2 + i));
        }
        Ok(s)
    }
}

/// The law's position in [`LawKind::ALL`], its code in a serialised state.
fn law_code(kind: LawKind) -> u8 {
    LawKind::ALL
        .iter()
        .position(|&k| k == kind)
        .expect("every law is in LawKind::ALL") as u8
}

impl CoSimulationSlave for LawSlave {
    fn kind(&self) -> ExportKind {
        ExportKind::Law(self.kind)
    }

    fn fmi_state(&self) -> FmiState {
        self.state.fmi_state
    }

    fn fmi_state_mut(&mut self) -> &mut FmiState {
        &mut self.state.fmi_state
    }

    fn time_s(&self) -> f64 {
        self.state.start_time_s + self.state.tick as f64 * self.tick_s
    }

    fn take_experiment(
        &mut self,
        start_time_s: f64,
        _stop_time_s: Option<f64>,
    ) -> Result<(), SlaveError> {
        if !start_time_s.is_finite() {
            return Err(SlaveError::Experiment {
                what: "startTime",
                time_s: start_time_s,
                why: "it is not finite",
            });
        }
        self.state.start_time_s = start_time_s;
        Ok(())
    }

    fn reset(&mut self) {
        self.state = LawState::start(self.start_outputs);
    }

    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        for &vr in vrs {
            let (kind, _) = self.decode(vr)?;
            match kind {
                LawVar::Time => {
                    return Err(SlaveError::NotSettable {
                        vr,
                        why: "it is the independent variable",
                    })
                }
                LawVar::Current => {
                    return Err(SlaveError::NotSettable {
                        vr,
                        why: "it is an output",
                    })
                }
                _ => check(Call::SetInput, self.state.fmi_state)?,
            }
        }
        for (&vr, &v) in vrs.iter().zip(values) {
            let (kind, i) = self.decode(vr)?;
            if let Some(at) = Self::input_index(kind, i) {
                self.state.inputs[at] = v;
            }
        }
        Ok(())
    }

    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        check(Call::Get, self.state.fmi_state)?;
        for &vr in vrs {
            self.decode(vr)?;
        }
        for (&vr, value) in vrs.iter().zip(values.iter_mut()) {
            let (kind, i) = self.decode(vr)?;
            *value = match kind {
                LawVar::Time => self.time_s(),
                LawVar::Current => self.state.outputs[i],
                _ => self.state.inputs[Self::input_index(kind, i).expect("an input")],
            };
        }
        Ok(())
    }

    fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        self.refuse_type(vrs, "Integer")
    }

    fn get_integer(&mut self, vrs: &[u32], values: &mut [i32]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        self.refuse_type(vrs, "Integer")
    }

    fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Result<(), SlaveError> {
        same_length(vrs.len(), values.len())?;
        self.refuse_type(vrs, "String")
    }

    fn get_string(&mut self, vr: u32) -> Result<&str, SlaveError> {
        // A law FMU has no String variable: every value reference is unknown or another
        // type's.
        Err(match self.decode(vr) {
            Ok(_) => SlaveError::WrongType {
                vr,
                wanted: "String",
            },
            Err(e) => e,
        })
    }

    fn has_variable(&self, vr: u32) -> bool {
        self.decode(vr).is_ok()
    }

    fn do_step(&mut self, current_s: f64, step_s: f64) -> Result<(), SlaveError> {
        check(Call::DoStep, self.state.fmi_state)?;
        let n = step_ticks(step_s, self.tick_s)?;
        check_communication_point(current_s, self.time_s(), self.state.tick, self.tick_s)?;
        let state = self.vehicle_state();
        for _ in 0..n {
            let time_s = self.state.inputs[TIME_INPUT];
            self.state.outputs = self.law.step_at(self.state.tick, time_s, &state).current_a;
            self.state.tick += 1;
        }
        Ok(())
    }

    fn get_state(&self) -> FmuState {
        FmuState::Law(Box::new(self.state))
    }

    fn set_state(&mut self, state: &FmuState) -> Result<(), SlaveError> {
        match state {
            FmuState::Law(s) => {
                self.state = **s;
                Ok(())
            }
            FmuState::Plant(_) => Err(SlaveError::State("it is the plant FMU's state")),
        }
    }

    fn serialize_state(&self, state: &FmuState) -> Result<Vec<u8>, SlaveError> {
        match state {
            FmuState::Law(s) => Ok(s.to_bytes(self.kind)),
            FmuState::Plant(_) => Err(SlaveError::State("it is the plant FMU's state")),
        }
    }

    fn deserialize_state(&self, bytes: &[u8]) -> Result<FmuState, SlaveError> {
        LawState::from_bytes(bytes, self.kind).map(|s| FmuState::Law(Box::new(s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::embedded;

    fn slave(kind: LawKind) -> LawSlave {
        let mut s = LawSlave::new(FmiVersion::V2, kind, &embedded::vehicle()).unwrap();
        s.setup_experiment(0.0, None).unwrap();
        s.enter_initialization_mode().unwrap();
        s.exit_initialization_mode().unwrap();
        s
    }

    fn currents(s: &mut LawSlave) -> [f64; 4] {
        let vrs: [u32; 4] = std::array::from_fn(|d| LAW.value_reference(LawVar::Current, d));
        let mut out = [0.0; 4];
        s.get_real(&vrs, &mut out).unwrap();
        out
    }

    /// A moving state, as the native plugin tests move theirs.
    fn inputs(k: u64) -> ([u32; 35], [f64; 35]) {
        let t = k as f64 * 1e-3;
        let mut state = VehicleState::AT_REST;
        state.velocity[0] = 0.05 * (9.0 * t).sin();
        state.velocity[1] = 0.02 * (7.0 * t).cos();
        state.velocity[2] = 0.03 * (5.0 * t).sin();
        state.position[4] = 0.01 * (68.0 * t).sin();
        state.velocity[4] = 0.68 * (68.0 * t).cos();
        let vrs = std::array::from_fn(|i| i as u32 + 1);
        let mut values = [t; 35];
        values[..17].copy_from_slice(&state.position);
        values[17..34].copy_from_slice(&state.velocity);
        (vrs, values)
    }

    #[test]
    fn outputs_are_the_native_laws_bits_tick_by_tick() {
        let model = VehicleModel::new(&embedded::vehicle()).unwrap();
        for kind in LawKind::ALL {
            let mut s = slave(kind);
            let mut reference = kind.instantiate(&LawParams::from_model(&model));
            assert_eq!(
                currents(&mut s),
                reference.step(&VehicleState::AT_REST).current_a,
                "{kind} before the first step"
            );
            for k in 0..300 {
                let (vrs, values) = inputs(k);
                s.set_real(&vrs, &values).unwrap();
                s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
                let state = s.vehicle_state();
                assert_eq!(
                    currents(&mut s),
                    reference.step(&state).current_a,
                    "{kind} at {k}"
                );
            }
        }
    }

    #[test]
    fn outputs_do_not_change_when_inputs_are_set() {
        let mut s = slave(LawKind::SkyhookNonlinear);
        let (vrs, values) = inputs(30);
        s.set_real(&vrs, &values).unwrap();
        s.do_step(0.0, 1e-3).unwrap();
        let after_step = currents(&mut s);
        let (vrs, values) = inputs(31);
        s.set_real(&vrs, &values).unwrap();
        assert_eq!(currents(&mut s), after_step);
    }

    #[test]
    fn time_and_step_refusals() {
        let mut s = slave(LawKind::Passive);
        assert!(s.do_step(0.0, 0.7e-3).is_err());
        assert!(s.do_step(0.001, 1e-3).is_err());
        s.do_step(0.0, 4e-3).unwrap();
        assert_eq!(s.time_s(), 4.0 * 1e-3);
        let mut late =
            LawSlave::new(FmiVersion::V3, LawKind::Passive, &embedded::vehicle()).unwrap();
        late.setup_experiment(2.5, Some(3.0)).unwrap();
        late.enter_initialization_mode().unwrap();
        late.exit_initialization_mode().unwrap();
        late.do_step(2.5, 1e-3).unwrap();
        let mut t = [0.0];
        late.get_real(&[0], &mut t).unwrap();
        assert_eq!(t[0], 2.5 + 1e-3);
    }

    #[test]
    fn state_round_trips_through_bytes_and_continues_identically() {
        let mut s = slave(LawKind::HybridSkyhookGroundhook);
        for k in 0..50 {
            let (vrs, values) = inputs(k);
            s.set_real(&vrs, &values).unwrap();
            s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
        }
        let saved = s.get_state();
        let bytes = s.serialize_state(&saved).unwrap();
        assert_eq!(bytes.len(), SERIALIZED_LEN);
        let run = |s: &mut LawSlave| -> Vec<[f64; 4]> {
            (50..120)
                .map(|k| {
                    let (vrs, values) = inputs(k);
                    s.set_real(&vrs, &values).unwrap();
                    s.do_step(k as f64 * 1e-3, 1e-3).unwrap();
                    currents(s)
                })
                .collect()
        };
        let first = run(&mut s);
        let restored = s.deserialize_state(&bytes).unwrap();
        s.set_state(&restored).unwrap();
        assert_eq!(run(&mut s), first);
        // Another law's state, and garbage, are refused.
        let other = slave(LawKind::Passive);
        assert!(other.deserialize_state(&bytes).is_err());
        assert!(s.deserialize_state(&bytes[1..]).is_err());
    }

    #[test]
    fn outputs_cannot_be_set_nor_integers_read() {
        let mut s = slave(LawKind::Passive);
        let out = LAW.value_reference(LawVar::Current, 0);
        assert!(matches!(
            s.set_real(&[out], &[1.0]),
            Err(SlaveError::NotSettable { .. })
        ));
        assert!(matches!(
            s.get_integer(&[1], &mut [0]),
            Err(SlaveError::WrongType { vr: 1, .. })
        ));
        assert!(matches!(
            s.get_integer(&[999], &mut [0]),
            Err(SlaveError::UnknownValueReference { vr: 999 })
        ));
        assert!(s.get_integer(&[], &mut []).is_ok());
    }
}
