//! modelDescription.xml, parsed with fmi-schema (the rust-fmi project's FMI 2.0 and 3.0
//! schema) and mapped into one description that does not depend on the FMI version:
//! what the refusals, the binding and the parameters need, and what status shows.
//!
//! The version is read first (by the [`xml_prepass`](crate::xml_prepass), which also
//! reads the variables' units and leaves out what fmi-schema 0.8 would refuse); only
//! FMI 2.0 and 3.x are parsed further. fmi-schema builds on hard-xml, whose generated
//! readers contain `unwrap`s on the token stream; a panic there on hostile XML is caught
//! (`catch_unwind`) and reported as a damaged modelDescription, never unwinding into the
//! controller. (The panic hook still runs: std prints the panic to stderr.)

use crate::xml_prepass::{prepass, Prepassed};
use crate::FmuError;
use fmi_schema::fmi3::{
    AbstractVariableTrait, ArrayableVariableTrait, FmiClock, InitializableVariableTrait,
    TypeDefinition, TypedVariableTrait, Variable,
};
use fmi_schema::traits::FmiInterfaceType;
use std::fmt;
use std::path::Path;

/// The FMI standard an FMU follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0.
    Fmi2,
    /// FMI 3.x.
    Fmi3,
}

impl fmt::Display for FmiVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FmiVersion::Fmi2 => "2.0",
            FmiVersion::Fmi3 => "3.0",
        })
    }
}

/// A variable's type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum VariableType {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Float64,
    /// FMI 3.0 `Float32`.
    Float32,
    /// FMI 2.0 `Integer` (32 bits, signed), FMI 3.0 `Int8` … `UInt64`.
    Int {
        /// Width, bits.
        bits: u8,
        /// Signed or not.
        signed: bool,
    },
    /// `Boolean`.
    Boolean,
    /// `String`.
    String,
    /// Anything skyloop neither binds nor sets (FMI 2.0 `Enumeration`, FMI 3.0 `Binary`,
    /// `Clock`, arrays), by its name.
    Other(String),
}

impl VariableType {
    /// The type's name as `version`'s modelDescription spells it.
    pub fn name(&self, version: FmiVersion) -> String {
        match (self, version) {
            (VariableType::Float64, FmiVersion::Fmi2) => "Real".to_string(),
            (VariableType::Float64, FmiVersion::Fmi3) => "Float64".to_string(),
            (VariableType::Float32, _) => "Float32".to_string(),
            (VariableType::Int { .. }, FmiVersion::Fmi2) => "Integer".to_string(),
            (VariableType::Int { bits, signed }, FmiVersion::Fmi3) => {
                format!("{}Int{bits}", if *signed { "" } else { "U" })
            }
            (VariableType::Boolean, _) => "Boolean".to_string(),
            (VariableType::String, _) => "String".to_string(),
            (VariableType::Other(name), _) => name.clone(),
        }
    }
}

/// A variable's causality (FMI 3.0's set, which contains FMI 2.0's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// `parameter`.
    Parameter,
    /// `calculatedParameter`.
    CalculatedParameter,
    /// `input`.
    Input,
    /// `output`.
    Output,
    /// `local`.
    Local,
    /// `independent`.
    Independent,
    /// `dependent` (FMI 3.0).
    Dependent,
    /// `structuralParameter` (FMI 3.0).
    StructuralParameter,
}

impl fmt::Display for Causality {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
            Causality::Dependent => "dependent",
            Causality::StructuralParameter => "structuralParameter",
        })
    }
}

/// A variable's variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// `constant`.
    Constant,
    /// `fixed`.
    Fixed,
    /// `tunable`.
    Tunable,
    /// `discrete`.
    Discrete,
    /// `continuous`.
    Continuous,
}

impl fmt::Display for Variability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        })
    }
}

/// A variable's start value (the first element for an FMI 3.0 array).
#[derive(Debug, Clone, PartialEq)]
pub enum StartValue {
    /// A float.
    Float(f64),
    /// A signed integer.
    Int(i64),
    /// An unsigned integer.
    UInt(u64),
    /// A Boolean.
    Bool(bool),
    /// A string.
    String(String),
}

/// One model variable.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuVariable {
    /// Its name in the modelDescription.
    pub name: String,
    /// Its value reference.
    pub value_reference: u32,
    /// Its type.
    pub var_type: VariableType,
    /// Its causality.
    pub causality: Causality,
    /// Its variability (the standard's default when not written).
    pub variability: Variability,
    /// Its start value, when declared (FMI 2.0 strings' start values are not read).
    pub start: Option<StartValue>,
    /// Its unit: its own `unit` attribute, else its declared type's.
    pub unit: Option<String>,
    /// Its description.
    pub description: Option<String>,
}

/// What the CoSimulation element declares.
#[derive(Debug, Clone, PartialEq)]
pub struct Capabilities {
    /// `needsExecutionTool`.
    pub needs_execution_tool: bool,
    /// `canBeInstantiatedOnlyOncePerProcess`.
    pub can_be_instantiated_only_once_per_process: bool,
    /// `canGetAndSetFMUstate` (FMI 3.0: `canGetAndSetFMUState`).
    pub can_get_and_set_fmu_state: bool,
    /// `canSerializeFMUstate` (FMI 3.0: `canSerializeFMUState`).
    pub can_serialize_fmu_state: bool,
    /// FMI 3.0 `fixedInternalStepSize`, s.
    pub fixed_internal_step_size_s: Option<f64>,
}

/// The CoSimulation element.
#[derive(Debug, Clone, PartialEq)]
pub struct CoSimulation {
    /// `modelIdentifier`: the binary's file name without `.so`.
    pub model_identifier: String,
    /// Its capability flags.
    pub capabilities: Capabilities,
}

/// An FMU's modelDescription, independent of the FMI version.
#[derive(Debug, Clone, PartialEq)]
pub struct FmuDescription {
    /// FMI 2.0 or 3.x.
    pub fmi_version: FmiVersion,
    /// The `fmiVersion` attribute as written.
    pub fmi_version_text: String,
    /// `modelName`.
    pub model_name: String,
    /// FMI 2.0 `guid` / FMI 3.0 `instantiationToken`.
    pub instantiation_token: String,
    /// `generationTool`.
    pub generation_tool: Option<String>,
    /// The CoSimulation element, if there is one.
    pub co_simulation: Option<CoSimulation>,
    /// Whether a ModelExchange element exists.
    pub has_model_exchange: bool,
    /// `DefaultExperiment stepSize`, s.
    pub default_step_size_s: Option<f64>,
    /// The model variables, in document order.
    pub variables: Vec<FmuVariable>,
}

impl FmuDescription {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&FmuVariable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// Parses modelDescription.xml of the FMU `fmu`.
pub(crate) fn parse(fmu: &Path, bytes: &[u8]) -> Result<FmuDescription, FmuError> {
    let damaged = |reason: String| FmuError::DamagedModelDescription {
        fmu: fmu.to_path_buf(),
        reason,
    };
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| damaged(format!("not UTF-8: {e}")))?;
    let pre = prepass(text).map_err(damaged)?;
    let version = pre.fmi_version.trim();
    let parsed = if version == "2.0" || version.starts_with("2.0.") {
        catch(|| fmi_schema::deserialize(&pre.text)).map(|md| from_fmi2(md, &pre))
    } else if version.starts_with("3.") {
        catch(|| fmi_schema::deserialize(&pre.text)).map(|md| from_fmi3(md, &pre))
    } else {
        return Err(FmuError::UnsupportedFmiVersion {
            fmu: fmu.to_path_buf(),
            version: version.to_string(),
        });
    };
    parsed.map_err(damaged)
}

/// Runs fmi-schema, turning its error or its panic into the reason.
fn catch<T>(parse: impl FnOnce() -> Result<T, fmi_schema::Error>) -> Result<T, String> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)) {
        Ok(Ok(md)) => Ok(md),
        Ok(Err(e)) => Err(e.to_string()),
        Err(panic) => Err(format!(
            "the FMI schema reader panicked: {}",
            panic
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| panic.downcast_ref::<String>().map(String::as_str))
                .unwrap_or("(no message)")
        )),
    }
}

/// The causality an attribute `causality="name"` declares (either version's spelling);
/// `local`, the standard's default, for any other. fmi-schema's enums are read through
/// their XML names (`Display`), so that one mapping serves both versions and the
/// variables only the pre-pass reads.
fn causality_named(name: &str) -> Causality {
    match name {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "independent" => Causality::Independent,
        "dependent" => Causality::Dependent,
        "structuralParameter" => Causality::StructuralParameter,
        _ => Causality::Local,
    }
}

/// The variability an attribute `variability="name"` declares; `discrete` for any other
/// (as [`causality_named`]).
fn variability_named(name: &str) -> Variability {
    match name {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "continuous" => Variability::Continuous,
        _ => Variability::Discrete,
    }
}

/// The CoSimulation element, read through the interface both versions' schemas share;
/// `fixedInternalStepSize` is FMI 3.0's only.
fn co_simulation(
    cs: &impl FmiInterfaceType,
    fixed_internal_step_size_s: Option<f64>,
) -> CoSimulation {
    CoSimulation {
        model_identifier: cs.model_identifier().to_string(),
        capabilities: Capabilities {
            needs_execution_tool: cs.needs_execution_tool().unwrap_or(false),
            can_be_instantiated_only_once_per_process: cs
                .can_be_instantiated_only_once_per_process()
                .unwrap_or(false),
            can_get_and_set_fmu_state: cs.can_get_and_set_fmu_state().unwrap_or(false),
            can_serialize_fmu_state: cs.can_serialize_fmu_state().unwrap_or(false),
            fixed_internal_step_size_s,
        },
    }
}

fn from_fmi2(md: fmi_schema::fmi2::Fmi2ModelDescription, pre: &Prepassed) -> FmuDescription {
    use fmi_schema::fmi2::{ScalarVariableElement as E, SimpleTypeElement};
    let type_unit = |type_name: &str| {
        let types = &md.type_definitions.as_ref()?.types;
        types
            .iter()
            .find(|t| t.name == type_name)
            .and_then(|t| match &t.elem {
                SimpleTypeElement::Real(r) => r.unit.clone(),
                _ => None,
            })
    };
    let variables = md
        .model_variables
        .variables
        .iter()
        .map(|sv| {
            let (var_type, start, declared) = match &sv.elem {
                E::Real(r) => (
                    VariableType::Float64,
                    r.start.map(StartValue::Float),
                    r.declared_type.clone(),
                ),
                E::Integer(i) => (
                    VariableType::Int {
                        bits: 32,
                        signed: true,
                    },
                    i.start.map(|s| StartValue::Int(i64::from(s))),
                    None,
                ),
                E::Boolean(b) => (VariableType::Boolean, b.start.map(StartValue::Bool), None),
                E::String => (VariableType::String, None, None),
                E::Enumeration => (VariableType::Other("Enumeration".to_string()), None, None),
            };
            let causality = causality_named(&sv.causality.to_string());
            let variability = match sv.variability {
                Some(v) => variability_named(&v.to_string()),
                // The standard's default is continuous, which only a Real can be.
                None if var_type == VariableType::Float64 => Variability::Continuous,
                None => Variability::Discrete,
            };
            let unit = pre.unit(&sv.name, declared.as_deref(), type_unit);
            FmuVariable {
                name: sv.name.clone(),
                value_reference: sv.value_reference,
                var_type,
                causality,
                variability,
                start,
                unit,
                description: sv.description.clone(),
            }
        })
        .collect();
    FmuDescription {
        fmi_version: FmiVersion::Fmi2,
        fmi_version_text: md.fmi_version.clone(),
        model_name: md.model_name.clone(),
        instantiation_token: md.guid.clone(),
        generation_tool: md.generation_tool.clone(),
        co_simulation: md.co_simulation.as_ref().map(|cs| co_simulation(cs, None)),
        has_model_exchange: md.model_exchange.is_some(),
        default_step_size_s: md.default_experiment.as_ref().and_then(|d| d.step_size),
        variables,
    }
}

/// Type, first start value and declared type of one FMI 3.0 variable.
type Fmi3Type = (VariableType, Option<StartValue>, Option<String>);

/// The first of `x`'s start values, as `to` maps it.
fn first_start<S: Copy>(
    x: &impl InitializableVariableTrait<StartType = S>,
    to: impl FnOnce(S) -> StartValue,
) -> Option<StartValue> {
    x.start().and_then(|s| s.first().copied()).map(to)
}

/// A signed integer variable of `bits` bits (its declared type is not needed).
fn signed<S: Copy + Into<i64>>(
    x: &impl InitializableVariableTrait<StartType = S>,
    bits: u8,
) -> Fmi3Type {
    let start = first_start(x, |s| StartValue::Int(s.into()));
    (VariableType::Int { bits, signed: true }, start, None)
}

/// An unsigned integer variable of `bits` bits.
fn unsigned<S: Copy + Into<u64>>(
    x: &impl InitializableVariableTrait<StartType = S>,
    bits: u8,
) -> Fmi3Type {
    let start = first_start(x, |s| StartValue::UInt(s.into()));
    (
        VariableType::Int {
            bits,
            signed: false,
        },
        start,
        None,
    )
}

/// Type, start value and declared type of one FMI 3.0 variable; an array is `Other`.
fn fmi3_type(v: &Variable) -> Fmi3Type {
    let declared = |t: &dyn TypedVariableTrait| t.declared_type().map(str::to_string);
    let (ty, start, decl) = match v {
        Variable::Float64(x) => (
            VariableType::Float64,
            first_start(x, StartValue::Float),
            declared(x),
        ),
        Variable::Float32(x) => {
            let start = first_start(x, |s| StartValue::Float(f64::from(s)));
            (VariableType::Float32, start, declared(x))
        }
        Variable::Int8(x) => signed(x, 8),
        Variable::UInt8(x) => unsigned(x, 8),
        Variable::Int16(x) => signed(x, 16),
        Variable::UInt16(x) => unsigned(x, 16),
        Variable::Int32(x) => signed(x, 32),
        Variable::UInt32(x) => unsigned(x, 32),
        Variable::Int64(x) => signed(x, 64),
        Variable::UInt64(x) => unsigned(x, 64),
        Variable::Boolean(x) => (
            VariableType::Boolean,
            first_start(x, StartValue::Bool),
            None,
        ),
        Variable::String(x) => (
            VariableType::String,
            x.start.first().map(|s| StartValue::String(s.value.clone())),
            None,
        ),
        Variable::Binary(_) => (VariableType::Other("Binary".to_string()), None, None),
        Variable::Clock(_) => (VariableType::Other("Clock".to_string()), None, None),
    };
    let dims = as_arrayable(v).map_or(0, |a| a.dimensions().len());
    if dims > 0 {
        let name = ty.name(FmiVersion::Fmi3);
        return (VariableType::Other(format!("{name} array")), start, decl);
    }
    (ty, start, decl)
}

/// The variable as an arrayable one (every type but Clock), or the Clock.
fn as_arrayable(v: &Variable) -> Result<&dyn ArrayableVariableTrait, &FmiClock> {
    match v {
        Variable::Int8(x) => Ok(x),
        Variable::UInt8(x) => Ok(x),
        Variable::Int16(x) => Ok(x),
        Variable::UInt16(x) => Ok(x),
        Variable::Int32(x) => Ok(x),
        Variable::UInt32(x) => Ok(x),
        Variable::Int64(x) => Ok(x),
        Variable::UInt64(x) => Ok(x),
        Variable::Float32(x) => Ok(x),
        Variable::Float64(x) => Ok(x),
        Variable::Boolean(x) => Ok(x),
        Variable::String(x) => Ok(x),
        Variable::Binary(x) => Ok(x),
        Variable::Clock(x) => Err(x),
    }
}

fn as_abstract(v: &Variable) -> &dyn AbstractVariableTrait {
    match as_arrayable(v) {
        Ok(a) => a,
        Err(clock) => clock,
    }
}

fn from_fmi3(md: fmi_schema::fmi3::Fmi3ModelDescription, pre: &Prepassed) -> FmuDescription {
    let type_unit = |type_name: &str| {
        let types = &md.type_definitions.as_ref()?.type_definitions;
        types.iter().find_map(|t| match t {
            TypeDefinition::Float64(f) if f.name == type_name => f.unit.clone(),
            TypeDefinition::Float32(f) if f.name == type_name => f.unit.clone(),
            _ => None,
        })
    };
    let mut variables: Vec<FmuVariable> = md
        .model_variables
        .variables
        .iter()
        .map(|v| {
            let a = as_abstract(v);
            let (var_type, start, declared) = fmi3_type(v);
            let causality = causality_named(&a.causality().to_string());
            let variability = variability_named(&a.variability().to_string());
            FmuVariable {
                name: a.name().to_string(),
                value_reference: a.value_reference(),
                unit: pre.unit(a.name(), declared.as_deref(), type_unit),
                var_type,
                causality,
                variability,
                start,
                description: a.description().map(str::to_string),
            }
        })
        .collect();
    variables.extend(pre.unread_variables.iter().map(|u| FmuVariable {
        name: u.name.clone(),
        value_reference: u.value_reference,
        var_type: VariableType::Other(u.element.clone()),
        causality: causality_named(&u.causality),
        variability: variability_named(&u.variability),
        start: None,
        unit: None,
        description: u.description.clone(),
    }));
    FmuDescription {
        fmi_version: FmiVersion::Fmi3,
        fmi_version_text: md.fmi_version.clone(),
        model_name: md.model_name.clone(),
        instantiation_token: md.instantiation_token.clone(),
        generation_tool: md.generation_tool.clone(),
        co_simulation: (md.co_simulation.as_ref())
            .map(|cs| co_simulation(cs, cs.fixed_internal_step_size)),
        has_model_exchange: md.model_exchange.is_some(),
        default_step_size_s: md.default_experiment.as_ref().and_then(|d| d.step_size),
        variables,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_text(xml: &str) -> Result<FmuDescription, String> {
        parse(Path::new("t.fmu"), xml.as_bytes()).map_err(|e| e.to_string())
    }

    #[test]
    fn an_fmi2_description_maps_types_units_and_capabilities() {
        let d = parse_text(
            r#"<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="{g}" generationTool="tool">
<CoSimulation modelIdentifier="mi" canGetAndSetFMUstate="true"/>
<TypeDefinitions><SimpleType name="I"><Real unit="A"/></SimpleType></TypeDefinitions>
<DefaultExperiment stepSize="0.0005"/>
<ModelVariables>
<ScalarVariable name="x" valueReference="3" causality="input"><Real unit="m/s" start="0.5"/></ScalarVariable>
<ScalarVariable name="y" valueReference="4" causality="output"><Real declaredType="I"/></ScalarVariable>
<ScalarVariable name="k" valueReference="5" causality="parameter" variability="fixed"><Integer start="-2"/></ScalarVariable>
<ScalarVariable name="e" valueReference="6"><Enumeration declaredType="E"/></ScalarVariable>
</ModelVariables></fmiModelDescription>"#,
        )
        .unwrap();
        assert_eq!(d.fmi_version, FmiVersion::Fmi2);
        assert_eq!(d.instantiation_token, "{g}");
        assert_eq!(d.generation_tool.as_deref(), Some("tool"));
        let cs = d.co_simulation.as_ref().unwrap();
        assert_eq!(cs.model_identifier, "mi");
        assert!(cs.capabilities.can_get_and_set_fmu_state);
        assert!(!cs.capabilities.can_serialize_fmu_state);
        assert_eq!(d.default_step_size_s, Some(0.0005));
        let x = d.variable("x").unwrap();
        assert_eq!((x.value_reference, x.unit.as_deref()), (3, Some("m/s")));
        assert_eq!(x.start, Some(StartValue::Float(0.5)));
        assert_eq!(x.variability, Variability::Continuous);
        assert_eq!(d.variable("y").unwrap().unit.as_deref(), Some("A"));
        let k = d.variable("k").unwrap();
        assert_eq!(k.var_type.name(FmiVersion::Fmi2), "Integer");
        assert_eq!(
            (k.causality, k.start.clone()),
            (Causality::Parameter, Some(StartValue::Int(-2)))
        );
        assert_eq!(d.variable("e").unwrap().causality, Causality::Local);
    }

    #[test]
    fn an_fmi3_description_maps_arrays_and_the_fixed_step() {
        let d = parse_text(
            r#"<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="t">
<CoSimulation modelIdentifier="mi" fixedInternalStepSize="0.0002" canSerializeFMUState="true"/>
<ModelVariables>
<Float64 name="a" valueReference="1" causality="input" start="1 2"><Dimension start="2"/></Float64>
<UInt16 name="u" valueReference="2" causality="parameter" variability="tunable" start="7"/>
<String name="s" valueReference="3" causality="parameter" variability="fixed"><Start value="hi"/></String>
<Enumeration name="heave_rate_m_s" valueReference="4" causality="input" declaredType="E"/>
</ModelVariables></fmiModelDescription>"#,
        )
        .unwrap();
        let cs = d.co_simulation.clone().unwrap();
        assert_eq!(cs.capabilities.fixed_internal_step_size_s, Some(0.0002));
        assert!(cs.capabilities.can_serialize_fmu_state);
        assert_eq!(
            d.variable("a").unwrap().var_type,
            VariableType::Other("Float64 array".into())
        );
        let u = d.variable("u").unwrap();
        assert_eq!(u.var_type.name(FmiVersion::Fmi3), "UInt16");
        assert_eq!(u.start, Some(StartValue::UInt(7)));
        assert_eq!(
            d.variable("s").unwrap().start,
            Some(StartValue::String("hi".into()))
        );
    }

    #[test]
    fn a_panic_in_the_schema_reader_is_a_reason_not_an_unwind() {
        let r: Result<(), String> = catch(|| panic!("hostile"));
        assert_eq!(r.unwrap_err(), "the FMI schema reader panicked: hostile");
        let r: Result<(), String> = catch(|| panic!("{}", String::from("formatted")));
        assert_eq!(r.unwrap_err(), "the FMI schema reader panicked: formatted");
    }

    #[test]
    fn other_versions_and_bad_text_are_refused() {
        let e = parse_text(r#"<fmiModelDescription fmiVersion="1.0" modelName="m"/>"#).unwrap_err();
        assert!(e.contains("is FMI 1.0"), "{e}");
        let e = parse(Path::new("t.fmu"), b"<a\xff>")
            .unwrap_err()
            .to_string();
        assert!(e.contains("damaged modelDescription.xml: not UTF-8"), "{e}");
        let e = parse_text(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g" bogus="1"/>"#,
        )
        .unwrap_err();
        assert!(
            e.contains("damaged modelDescription.xml") && e.contains("bogus"),
            "{e}"
        );
    }
}
