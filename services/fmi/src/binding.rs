//! Binding an FMU's variables to skyloop's signals by name (after the params file's
//! renames), with the names of `skyloop_shared_types::signal_names`:
//!
//! - inputs: the estimate of tick k — the 17 positions, the 17 rates and `time_s`. Every
//!   FMU variable of causality `input` must be one of these 35, of type Real/Float64; the
//!   FMU need not declare them all (an input it lacks is simply not sent);
//! - outputs: either the four `commanded_current_<damper>_a` (A, used as they are) or the
//!   four `desired_force_<damper>_n` (N, turned into currents by skyloop's inverse Bingham
//!   model); each a Real/Float64 output. Both sets, or a set with a member missing,
//!   mistyped or of another causality, is refused naming it. Other outputs are ignored.
//!
//! The result is what the step needs — value references in a fixed order and where each
//! input value comes from — and the bound signals for status.

use crate::description::{Causality, FmuDescription, FmuVariable, VariableType};
use crate::params::ParamsFile;
use crate::FmuError;
use skyloop_shared_types::signal_names;
use skyloop_shared_types::stations::{NUM_DAMPERS, NUM_DOF};
use std::collections::BTreeMap;
use std::path::Path;

/// Which way a bound signal flows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// skyloop → FMU, every tick before DoStep.
    Input,
    /// FMU → skyloop, every tick after DoStep.
    Output,
}

/// One FMU variable bound to a skyloop signal.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BoundSignal {
    /// The skyloop signal, e.g. `heave_rate_m_s`.
    pub skyloop_name: String,
    /// The FMU variable (different when renamed).
    pub fmu_name: String,
    /// Its value reference.
    pub value_reference: u32,
    /// The unit the FMU declares for it, if any.
    pub unit: Option<String>,
    /// Input or output.
    pub direction: Direction,
}

/// What the FMU's outputs are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Coil currents, A, used as they are.
    Currents,
    /// Desired damper forces, N, turned into currents by the inverse Bingham model
    /// (`skyloop_model::laws::semi_active_currents`).
    Forces,
}

/// Where one input value of a tick comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum InputSource {
    /// `LawInput::position[i]`.
    Position(usize),
    /// `LawInput::velocity[i]`.
    Rate(usize),
    /// `LawInput::time_s`.
    Time,
}

/// The binding the step uses.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Binding {
    /// Value references of the bound inputs, in the order of `input_sources`.
    pub input_vrs: Vec<u32>,
    /// Where each input comes from.
    pub input_sources: Vec<InputSource>,
    /// Value references of the four outputs, in damper order.
    pub output_vrs: [u32; NUM_DAMPERS],
    /// Currents or forces.
    pub outputs: OutputKind,
    /// Every bound signal: inputs (document order), then the outputs (damper order).
    pub signals: Vec<BoundSignal>,
}

/// The 35 input signals skyloop provides, with their sources.
fn input_signals() -> Vec<(String, InputSource)> {
    let mut all: Vec<(String, InputSource)> = (0..NUM_DOF)
        .map(|i| (signal_names::position(i), InputSource::Position(i)))
        .collect();
    all.extend((0..NUM_DOF).map(|i| (signal_names::rate(i), InputSource::Rate(i))));
    all.push((signal_names::TIME.to_string(), InputSource::Time));
    all
}

/// Binds `description`'s variables, with the renames of the params file.
pub(crate) fn bind(
    fmu: &Path,
    description: &FmuDescription,
    rename: &BTreeMap<String, String>,
    file: ParamsFile<'_>,
) -> Result<Binding, FmuError> {
    let version = description.fmi_version;
    let expected = match version {
        crate::FmiVersion::Fmi2 => "Real",
        crate::FmiVersion::Fmi3 => "Float64",
    };
    let fmu_path = || fmu.to_path_buf();
    let inputs = input_signals();
    let currents = signal_names::per_damper(signal_names::commanded_current);
    let forces = signal_names::per_damper(signal_names::desired_force);

    // Renames: from a variable the FMU has, to a signal skyloop knows.
    for (from, to) in rename {
        if description.variable(from).is_none() {
            return Err(file.refuse(
                "rename",
                from,
                format!("the FMU has no variable `{from}` to rename"),
            ));
        }
        let known =
            inputs.iter().any(|(n, _)| n == to) || currents.contains(to) || forces.contains(to);
        if !known {
            return Err(file.refuse(
                "rename",
                from,
                format!(
                    "`{to}` is not a skyloop signal (inputs: {}; outputs: the four \
                     commanded_current_<damper>_a or desired_force_<damper>_n)",
                    input_names(&inputs)
                ),
            ));
        }
    }
    let named: Vec<(String, &FmuVariable)> = description
        .variables
        .iter()
        .map(|v| (rename.get(&v.name).unwrap_or(&v.name).clone(), v))
        .collect();
    let by_name = |name: &str| named.iter().find(|(n, _)| n == name).map(|(_, v)| *v);

    // Two variables bound to one signal (only a rename can do that).
    let mut seen: BTreeMap<&str, &str> = BTreeMap::new();
    for (name, v) in &named {
        let is_signal = inputs.iter().any(|(n, _)| n == name)
            || currents.contains(name)
            || forces.contains(name);
        if !is_signal {
            continue;
        }
        if let Some(first) = seen.insert(name.as_str(), v.name.as_str()) {
            return Err(FmuError::DuplicateBinding {
                fmu: fmu_path(),
                signal: name.clone(),
                first: first.to_string(),
                second: v.name.clone(),
            });
        }
    }

    // Outputs.
    let declared = |set: &[String; NUM_DAMPERS]| {
        set.iter()
            .find(|n| by_name(n).is_some_and(|v| v.causality == Causality::Output))
            .cloned()
    };
    let (set, kind, unit) = match (declared(&currents), declared(&forces)) {
        (Some(current), Some(force)) => {
            return Err(FmuError::AmbiguousOutputs {
                fmu: fmu_path(),
                current,
                force,
            })
        }
        (Some(_), None) => (&currents, OutputKind::Currents, "A"),
        (None, Some(_)) => (&forces, OutputKind::Forces, "N"),
        (None, None) => {
            if let Some((name, v)) = named
                .iter()
                .find(|(n, _)| currents.contains(n) || forces.contains(n))
            {
                return Err(FmuError::OutputCausality {
                    fmu: fmu_path(),
                    name: name.clone(),
                    causality: v.causality.to_string(),
                });
            }
            return Err(FmuError::NoOutputs {
                fmu: fmu_path(),
                currents: currents.join(", "),
                forces: forces.join(", "),
            });
        }
    };
    let mut output_vrs = [0u32; NUM_DAMPERS];
    let mut output_signals = Vec::with_capacity(NUM_DAMPERS);
    for (d, name) in set.iter().enumerate() {
        let Some(v) = by_name(name) else {
            return Err(FmuError::MissingOutput {
                fmu: fmu_path(),
                name: name.clone(),
                unit,
            });
        };
        if v.causality != Causality::Output {
            return Err(FmuError::OutputCausality {
                fmu: fmu_path(),
                name: name.clone(),
                causality: v.causality.to_string(),
            });
        }
        if v.var_type != VariableType::Float64 {
            return Err(FmuError::OutputType {
                fmu: fmu_path(),
                name: name.clone(),
                found: v.var_type.name(version),
                expected,
            });
        }
        output_vrs[d] = v.value_reference;
        output_signals.push(BoundSignal {
            skyloop_name: name.clone(),
            fmu_name: v.name.clone(),
            value_reference: v.value_reference,
            unit: v.unit.clone(),
            direction: Direction::Output,
        });
    }

    // Inputs.
    let mut binding = Binding {
        input_vrs: Vec::new(),
        input_sources: Vec::new(),
        output_vrs,
        outputs: kind,
        signals: Vec::new(),
    };
    for (name, v) in named
        .iter()
        .filter(|(_, v)| v.causality == Causality::Input)
    {
        let Some((_, source)) = inputs.iter().find(|(n, _)| n == name) else {
            return Err(FmuError::UnknownInput {
                fmu: fmu_path(),
                name: name.clone(),
                known: input_names(&inputs),
            });
        };
        if v.var_type != VariableType::Float64 {
            return Err(FmuError::InputType {
                fmu: fmu_path(),
                name: name.clone(),
                found: v.var_type.name(version),
                expected,
            });
        }
        binding.input_vrs.push(v.value_reference);
        binding.input_sources.push(*source);
        binding.signals.push(BoundSignal {
            skyloop_name: name.clone(),
            fmu_name: v.name.clone(),
            value_reference: v.value_reference,
            unit: v.unit.clone(),
            direction: Direction::Input,
        });
    }
    binding.signals.extend(output_signals);
    Ok(binding)
}

fn input_names(inputs: &[(String, InputSource)]) -> String {
    inputs
        .iter()
        .map(|(n, _)| n.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_35_inputs_map_to_the_estimate() {
        let all = input_signals();
        assert_eq!(all.len(), 35);
        assert_eq!(all[0], ("heave_m".to_string(), InputSource::Position(0)));
        assert_eq!(
            all[17],
            ("heave_rate_m_s".to_string(), InputSource::Rate(0))
        );
        assert_eq!(
            all[33],
            (
                "wheel_heave_rate_left-7_m_s".to_string(),
                InputSource::Rate(16)
            )
        );
        assert_eq!(all[34], ("time_s".to_string(), InputSource::Time));
    }
}
