//! The variable table of each FMU: name, value reference, causality, variability, type,
//! unit, description and start value of every variable, and for each output the inputs it
//! depends on directly (what `<ModelStructure>` declares). It is the single source that
//! the modelDescription writer, the documentation page and the token read; the names are
//! those of [`skyloop_shared_types::signal_names`] and the value references those of
//! [`crate::layout`], which the slaves decode.

use crate::fmi_version::FmiVersion;
use crate::layout::{LawVar, PlantVar, LAW, PLANT};
use skyloop_model::LawKind;
use skyloop_shared_types::config::{embedded, VehicleConfig};
use skyloop_shared_types::signal_names as names;
use skyloop_shared_types::stations::{DAMPER_STATIONS, NUM_DAMPERS};

/// The scenario the plant FMU starts with (the `scenario` parameter's start value).
pub const DEFAULT_SCENARIO: &str = "bump";
/// The `speed_m_s` parameter's start value, m/s.
pub const DEFAULT_SPEED_M_S: f64 = 12.0;
/// The `seed` parameter's start value.
pub const DEFAULT_SEED: i32 = 1;
/// The name of FMI 3.0's independent variable.
pub const FMI3_TIME: &str = "time";

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// The independent variable (FMI 3.0's `time`).
    Independent,
    /// Set by the importer.
    Input,
    /// Set by the importer before the run.
    Parameter,
    /// Computed by the FMU.
    Output,
}

impl Causality {
    /// The attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Independent => "independent",
            Causality::Input => "input",
            Causality::Parameter => "parameter",
            Causality::Output => "output",
        }
    }
}

/// FMI variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialisation.
    Fixed,
    /// Changes only at communication points (sample-and-hold).
    Discrete,
    /// May change at any time.
    Continuous,
}

impl Variability {
    /// The attribute value.
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// The value type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Real,
    /// FMI 2.0 `Integer`, FMI 3.0 `Int32`.
    Integer,
    /// `String`.
    String,
}

impl VarType {
    /// The element name in a version's modelDescription.
    pub fn element(self, fmi: FmiVersion) -> &'static str {
        match (self, fmi) {
            (VarType::Real, FmiVersion::V2) => "Real",
            (VarType::Real, FmiVersion::V3) => "Float64",
            (VarType::Integer, FmiVersion::V2) => "Integer",
            (VarType::Integer, FmiVersion::V3) => "Int32",
            (VarType::String, _) => "String",
        }
    }
}

/// A start value.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// Of a Real.
    Real(f64),
    /// Of an Integer.
    Integer(i32),
    /// Of a String.
    String(String),
}

impl std::fmt::Display for Start {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // f64's Display is the shortest text that parses back to the same bits.
        match self {
            Start::Real(v) => write!(f, "{v}"),
            Start::Integer(v) => write!(f, "{v}"),
            Start::String(s) => f.write_str(s),
        }
    }
}

/// One variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// The name (a signal name of `signal_names`, or FMI 3.0's `time`).
    pub name: String,
    /// The value reference ([`crate::layout`]).
    pub value_reference: u32,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Type.
    pub var_type: VarType,
    /// FMI unit name, for Reals that have one.
    pub unit: Option<&'static str>,
    /// One or two sentences.
    pub description: String,
    /// The start value (inputs and parameters have one; outputs are calculated).
    pub start: Option<Start>,
    /// For an output: the value references of the inputs it depends on directly at a
    /// communication point (its `dependencies`); empty for none.
    pub direct_inputs: Vec<u32>,
    /// True for FMI 3.0's `time`, which FMI 2.0 leaves implicit.
    pub fmi3_only: bool,
}

/// The variables of one FMU, in value-reference order.
#[derive(Debug, Clone, PartialEq)]
pub struct VariableTable {
    /// Every variable of both versions (see [`Variable::fmi3_only`]).
    pub variables: Vec<Variable>,
}

/// How many variables of each causality a description holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VariableCounts {
    /// Inputs.
    pub inputs: usize,
    /// Parameters.
    pub parameters: usize,
    /// Outputs.
    pub outputs: usize,
    /// All, the independent variable included.
    pub total: usize,
}

impl VariableTable {
    /// The plant FMU's variables for `vehicle` (its initial current is the currents' start
    /// value, its current range is stated in their descriptions).
    pub fn plant(vehicle: &VehicleConfig) -> Self {
        let (lo, hi) = vehicle.damper.current_range_a;
        let scenarios: Vec<&str> = embedded::SCENARIOS.iter().map(|(n, _)| *n).collect();
        let currents: Vec<u32> = (0..NUM_DAMPERS)
            .map(|d| PLANT.value_reference(PlantVar::Current, d))
            .collect();
        let variables = PLANT
            .iter()
            .map(|(kind, i, vr)| {
                let v = Variable::new(vr);
                match kind {
                    PlantVar::Time => v.time(),
                    PlantVar::Current => v.input_real(
                        names::commanded_current(i),
                        Variability::Discrete,
                        vehicle.control.initial_current_a,
                        format!(
                            "Current of the MR damper at {} over the ticks of the next doStep \
                             (held, sample-and-hold): from the communication point on, as \
                             `skyloop sim` applies its command over [t_k, t_k+1). Clamped into \
                             [{lo}, {hi}] A; a non-finite value keeps the previous tick's current",
                            damper_place(i)
                        ),
                    ),
                    PlantVar::Scenario => v.parameter(
                        names::SCENARIO_PARAMETER,
                        VarType::String,
                        Start::String(DEFAULT_SCENARIO.to_string()),
                        format!(
                            "Built-in road scenario, one of: {} (`skyloop sim --scenario`)",
                            scenarios.join(", ")
                        ),
                    ),
                    PlantVar::Speed => v.parameter(
                        names::SPEED_PARAMETER,
                        VarType::Real,
                        Start::Real(DEFAULT_SPEED_M_S),
                        "Vehicle speed over the bump and iso8608 roads, in (0, 50] m/s \
                         (`skyloop sim --speed`); checked always, used by those two roads only"
                            .to_string(),
                    ),
                    PlantVar::Seed => v.parameter(
                        names::SEED_PARAMETER,
                        VarType::Integer,
                        Start::Integer(DEFAULT_SEED),
                        "Seed of the iso8608 road's random phases, >= 0 (`skyloop sim --seed`); \
                         ignored by the deterministic roads"
                            .to_string(),
                    ),
                    PlantVar::BodyAcceleration => v.output(
                        names::BODY_ACCELERATION[i].to_string(),
                        Variability::Continuous,
                        format!(
                            "Body {} acceleration from the equations of motion at the state of \
                             this tick with the input currents as set (skyloop sim's sample)",
                            ["heave", "pitch", "roll"][i]
                        ),
                        currents.clone(),
                    ),
                    PlantVar::Position => v.output(
                        names::position(i),
                        Variability::Continuous,
                        position_description(i),
                        Vec::new(),
                    ),
                    PlantVar::Rate => v.output(
                        names::rate(i),
                        Variability::Continuous,
                        format!("Rate of change of: {}", position_description(i)),
                        Vec::new(),
                    ),
                    PlantVar::Sensor => v.output(
                        names::sensor(i),
                        Variability::Discrete,
                        sensor_description(i),
                        if i == 0 { currents.clone() } else { Vec::new() },
                    ),
                    PlantVar::DamperVelocity => v.output(
                        names::damper_velocity(i),
                        Variability::Continuous,
                        format!(
                            "Relative velocity of the damper at {} (extension positive)",
                            damper_place(i)
                        ),
                        Vec::new(),
                    ),
                    PlantVar::DamperForce => v.output(
                        names::damper_force(i),
                        Variability::Continuous,
                        format!(
                            "Force of the MR damper at {} (extension positive) with the input \
                             current as set",
                            damper_place(i)
                        ),
                        vec![currents[i]],
                    ),
                    PlantVar::GroundForce => v.output(
                        names::ground_force(i),
                        Variability::Continuous,
                        format!(
                            "Wheel-to-ground force at {} (compression positive, static preload \
                             included)",
                            names::station_description(i)
                        ),
                        Vec::new(),
                    ),
                    PlantVar::SpringDeflection => v.output(
                        names::spring_deflection(i),
                        Variability::Continuous,
                        format!(
                            "Deflection of the spring package at {} (compression positive, \
                             static part included)",
                            names::station_description(i)
                        ),
                        Vec::new(),
                    ),
                    PlantVar::RoadHeight => v.output(
                        names::road_height(i),
                        Variability::Continuous,
                        format!(
                            "Road height under the wheel at {} at this tick",
                            names::station_description(i)
                        ),
                        Vec::new(),
                    ),
                }
            })
            .collect();
        Self { variables }
    }

    /// The variables of the FMU of law `kind`.
    pub fn law(kind: LawKind) -> Self {
        let variables = LAW
            .iter()
            .map(|(var, i, vr)| {
                let v = Variable::new(vr);
                match var {
                    LawVar::Time => v.time(),
                    LawVar::Position => v.input_real(
                        names::position(i),
                        Variability::Continuous,
                        0.0,
                        format!("The state the law reads: {}", position_description(i)),
                    ),
                    LawVar::Rate => v.input_real(
                        names::rate(i),
                        Variability::Continuous,
                        0.0,
                        format!(
                            "The state the law reads: rate of change of {}",
                            position_description(i)
                        ),
                    ),
                    LawVar::TimeInput => v.input_real(
                        names::TIME.to_string(),
                        Variability::Continuous,
                        0.0,
                        "Time of the state the law reads (the built-in laws do not use it)"
                            .to_string(),
                    ),
                    LawVar::Current => v.output(
                        names::commanded_current(i),
                        Variability::Discrete,
                        format!(
                            "Current the {} law commands for the damper at {}: after a doStep the \
                             law at the step's last tick on the inputs as set before it; before \
                             the first doStep the law at the start inputs (the vehicle at rest)",
                            kind.name(),
                            damper_place(i)
                        ),
                        Vec::new(),
                    ),
                }
            })
            .collect();
        Self { variables }
    }

    /// The variables a version's description lists, in order.
    pub fn for_version(&self, fmi: FmiVersion) -> impl Iterator<Item = &Variable> {
        self.variables
            .iter()
            .filter(move |v| fmi == FmiVersion::V3 || !v.fmi3_only)
    }

    /// The variable named `name`.
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The units the variables use, each once, in the order of [`crate::units::UNITS`].
    pub fn units(&self) -> Vec<&'static str> {
        crate::units::UNITS
            .iter()
            .map(|&(n, _)| n)
            .filter(|n| self.variables.iter().any(|v| v.unit == Some(*n)))
            .collect()
    }

    /// How many variables of each causality a version's description holds.
    pub fn counts(&self, fmi: FmiVersion) -> VariableCounts {
        let mut c = VariableCounts::default();
        for v in self.for_version(fmi) {
            c.total += 1;
            match v.causality {
                Causality::Input => c.inputs += 1,
                Causality::Parameter => c.parameters += 1,
                Causality::Output => c.outputs += 1,
                Causality::Independent => {}
            }
        }
        c
    }
}

impl Variable {
    /// A blank variable at `vr`, filled in by one of the builders below.
    fn new(vr: u32) -> Self {
        Self {
            name: String::new(),
            value_reference: vr,
            causality: Causality::Output,
            variability: Variability::Continuous,
            var_type: VarType::Real,
            unit: None,
            description: String::new(),
            start: None,
            direct_inputs: Vec::new(),
            fmi3_only: false,
        }
    }

    fn time(self) -> Self {
        Self {
            name: FMI3_TIME.to_string(),
            causality: Causality::Independent,
            unit: Some("s"),
            description: "Simulation time: the FMU's present time is a whole number of ticks"
                .to_string(),
            fmi3_only: true,
            ..self
        }
    }

    fn input_real(
        self,
        name: String,
        variability: Variability,
        start: f64,
        description: String,
    ) -> Self {
        Self {
            unit: names::unit_of(&name),
            name,
            causality: Causality::Input,
            variability,
            start: Some(Start::Real(start)),
            description,
            ..self
        }
    }

    fn parameter(self, name: &str, var_type: VarType, start: Start, description: String) -> Self {
        Self {
            name: name.to_string(),
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            var_type,
            unit: match var_type {
                VarType::Real => names::unit_of(name),
                _ => None,
            },
            start: Some(start),
            description,
            ..self
        }
    }

    fn output(
        self,
        name: String,
        variability: Variability,
        description: String,
        direct_inputs: Vec<u32>,
    ) -> Self {
        Self {
            unit: names::unit_of(&name),
            name,
            causality: Causality::Output,
            variability,
            description,
            direct_inputs,
            ..self
        }
    }
}

/// `right track, axle 1`: where damper `d` sits.
fn damper_place(d: usize) -> String {
    names::station_description(DAMPER_STATIONS[d])
}

/// What generalised position `dof` is (docs/design.md §3's signs).
fn position_description(dof: usize) -> String {
    match dof {
        0 => "body heave of the centre of gravity from static equilibrium (z up)".to_string(),
        1 => "body pitch angle phi (positive when the axle-7 end rises)".to_string(),
        2 => "body roll angle theta (positive when the right side rises)".to_string(),
        _ => format!(
            "heave of the road wheel at {} from static equilibrium (z up)",
            names::station_description(dof - 3)
        ),
    }
}

/// What sensor channel `c` reads.
fn sensor_description(c: usize) -> String {
    let what = match c {
        0 => "IMU at the centre of gravity: vertical acceleration, gravity removed".to_string(),
        1 => "IMU at the centre of gravity: pitch rate".to_string(),
        2 => "IMU at the centre of gravity: roll rate".to_string(),
        _ => format!(
            "deflection sensor of the spring package at {}",
            names::station_description(c - 3)
        ),
    };
    format!(
        "{what}, with the configured noise, bias, quantisation and range: skyloop's \
         Measurement of this tick, sampled once per tick (at the first read of a sensor output \
         at the tick, or at the tick's start inside doStep)"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::base_unit;
    use std::collections::HashSet;

    fn tables() -> Vec<(String, VariableTable)> {
        let mut t = vec![(
            "plant".to_string(),
            VariableTable::plant(&embedded::vehicle()),
        )];
        t.extend(
            LawKind::ALL
                .iter()
                .map(|&k| (k.name().to_string(), VariableTable::law(k))),
        );
        t
    }

    #[test]
    fn every_name_and_value_reference_is_there_once() {
        for (what, table) in tables() {
            let names: HashSet<&str> = table.variables.iter().map(|v| v.name.as_str()).collect();
            let vrs: HashSet<u32> = table.variables.iter().map(|v| v.value_reference).collect();
            assert_eq!(names.len(), table.variables.len(), "{what}: a name twice");
            assert_eq!(
                vrs.len(),
                table.variables.len(),
                "{what}: a value reference twice"
            );
            assert!(names.iter().all(|n| !n.is_empty()), "{what}: an empty name");
        }
    }

    #[test]
    fn the_plant_has_the_signal_names_of_the_brief() {
        let t = VariableTable::plant(&embedded::vehicle());
        let mut expected: Vec<String> = names::per_damper(names::commanded_current).into();
        expected.extend(names::BODY_ACCELERATION.iter().map(|s| s.to_string()));
        expected.extend(names::positions());
        expected.extend(names::rates());
        expected.extend((0..17).map(names::sensor));
        expected.extend(names::per_damper(names::damper_velocity));
        expected.extend(names::per_damper(names::damper_force));
        expected.extend((0..14).map(names::ground_force));
        expected.extend((0..14).map(names::spring_deflection));
        expected.extend((0..14).map(names::road_height));
        expected.extend(["scenario", "speed_m_s", "seed", "time"].map(String::from));
        for name in &expected {
            assert!(t.by_name(name).is_some(), "{name} missing");
        }
        assert_eq!(t.variables.len(), expected.len());
        let c = t.counts(FmiVersion::V2);
        assert_eq!(
            (c.inputs, c.parameters, c.outputs),
            (4, 3, 3 + 17 * 3 + 8 + 14 * 3)
        );
        assert_eq!(t.counts(FmiVersion::V3).total, c.total + 1);
    }

    #[test]
    fn the_law_reads_the_state_and_time_and_commands_four_currents() {
        let t = VariableTable::law(LawKind::SkyhookNonlinear);
        for name in names::positions().iter().chain(&names::rates()) {
            assert_eq!(t.by_name(name).unwrap().causality, Causality::Input);
        }
        assert_eq!(t.by_name("time_s").unwrap().unit, Some("s"));
        for name in names::per_damper(names::commanded_current) {
            let v = t.by_name(&name).unwrap();
            assert_eq!((v.causality, v.unit), (Causality::Output, Some("A")));
            assert!(v.direct_inputs.is_empty(), "no feedthrough: {name}");
        }
    }

    #[test]
    fn every_unit_used_is_defined_and_every_real_but_a_count_has_one() {
        for (what, table) in tables() {
            for v in &table.variables {
                if let Some(u) = v.unit {
                    assert!(
                        base_unit(u).is_some(),
                        "{what}: {} has undefined unit {u}",
                        v.name
                    );
                }
                if v.var_type == VarType::Real {
                    assert!(v.unit.is_some(), "{what}: {} has no unit", v.name);
                }
            }
        }
    }

    #[test]
    fn inputs_and_parameters_have_start_values_and_outputs_none() {
        let vehicle = embedded::vehicle();
        for (what, table) in tables() {
            for v in &table.variables {
                match v.causality {
                    Causality::Input | Causality::Parameter => {
                        assert!(v.start.is_some(), "{what}: {} has no start", v.name)
                    }
                    Causality::Output | Causality::Independent => {
                        assert!(v.start.is_none(), "{what}: {} has a start", v.name)
                    }
                }
            }
        }
        let t = VariableTable::plant(&vehicle);
        assert_eq!(
            t.by_name("commanded_current_left-7_a").unwrap().start,
            Some(Start::Real(vehicle.control.initial_current_a))
        );
        assert_eq!(
            t.by_name("scenario").unwrap().start,
            Some(Start::String("bump".into()))
        );
    }

    #[test]
    fn dependencies_name_inputs_only() {
        for (what, table) in tables() {
            let inputs: HashSet<u32> = table
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Input)
                .map(|v| v.value_reference)
                .collect();
            for v in &table.variables {
                assert!(
                    v.direct_inputs.iter().all(|vr| inputs.contains(vr)),
                    "{what}: {}",
                    v.name
                );
            }
        }
    }
}
