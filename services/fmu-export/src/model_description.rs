//! The `modelDescription.xml` of an FMU, FMI 2.0 or FMI 3.0, written from the variable
//! table: the co-simulation capabilities, a `<UnitDefinitions>` entry for every unit a
//! variable uses, the log categories, the default experiment, the variables, and the
//! model structure — one `Outputs` entry per output with its direct dependencies on the
//! inputs, and every output (all are `initial="calculated"`) as an initial unknown without
//! `dependencies` (it may depend on every known: the parameters choose the road).
//!
//! FMI 2.0 numbers the model structure by the 1-based index of a variable in
//! `<ModelVariables>`; FMI 3.0 by value reference and adds the independent `time`.

use crate::fmi_version::FmiVersion;
use crate::units::base_unit;
use crate::variables::{Causality, Start, VarType, Variable, VariableTable};
use crate::xml::XmlWriter;

/// The log categories of the FMUs: (name, description). Errors are reported under the
/// first whatever `loggingOn` says; the second only when logging is on.
pub const LOG_CATEGORIES: [(&str, &str); 2] = [
    (
        "logStatusError",
        "A refused call and its reason (always reported when a logger is given)",
    ),
    (
        "logEvents",
        "Instantiation, initialisation, reset and termination (when logging is on)",
    ),
];

/// What the description says about the FMU besides its variables.
#[derive(Debug, Clone)]
pub struct FmuDescription<'a> {
    /// The FMI version.
    pub fmi: FmiVersion,
    /// `modelName`.
    pub model_name: &'a str,
    /// `modelIdentifier`: the binary's file name without `.so`.
    pub model_identifier: &'a str,
    /// The model's description (semantics, caveats).
    pub description: &'a str,
    /// FMI 2.0 `guid` / FMI 3.0 `instantiationToken`.
    pub token: &'a str,
    /// The tick, s: the default step and FMI 3.0's `fixedInternalStepSize`.
    pub tick_s: f64,
    /// The default experiment's stop time, s (the plant's default scenario's duration).
    pub stop_time_s: Option<f64>,
    /// Whether the FMU state can be serialised (`canSerializeFMUstate`).
    pub can_serialize_state: bool,
    /// The variables.
    pub variables: &'a VariableTable,
}

/// The `modelDescription.xml` text of `d`.
pub fn model_description_xml(d: &FmuDescription<'_>) -> String {
    let mut w = XmlWriter::new();
    let generation_tool = format!("skyloop-fmu-export {}", env!("CARGO_PKG_VERSION"));
    let token_attr = match d.fmi {
        FmiVersion::V2 => "guid",
        FmiVersion::V3 => "instantiationToken",
    };
    w.start(
        "fmiModelDescription",
        &[
            ("fmiVersion", d.fmi.as_str().to_string()),
            ("modelName", d.model_name.to_string()),
            (token_attr, d.token.to_string()),
            ("description", d.description.to_string()),
            ("version", env!("CARGO_PKG_VERSION").to_string()),
            ("generationTool", generation_tool),
            ("variableNamingConvention", "flat".to_string()),
        ],
    );
    co_simulation(&mut w, d);
    unit_definitions(&mut w, d.variables);
    w.start("LogCategories", &[]);
    for (name, description) in LOG_CATEGORIES {
        w.empty(
            "Category",
            &[
                ("name", name.to_string()),
                ("description", description.to_string()),
            ],
        );
    }
    w.end();
    let mut experiment = vec![("startTime", "0".to_string())];
    if let Some(stop) = d.stop_time_s {
        experiment.push(("stopTime", stop.to_string()));
    }
    experiment.push(("stepSize", d.tick_s.to_string()));
    w.empty("DefaultExperiment", &experiment);
    let listed: Vec<&Variable> = d.variables.for_version(d.fmi).collect();
    w.start("ModelVariables", &[]);
    for v in &listed {
        match d.fmi {
            FmiVersion::V2 => fmi2_variable(&mut w, v),
            FmiVersion::V3 => fmi3_variable(&mut w, v),
        }
    }
    w.end();
    model_structure(&mut w, d.fmi, &listed);
    w.end();
    w.finish()
}

fn flag(b: bool) -> String {
    b.to_string()
}

fn co_simulation(w: &mut XmlWriter, d: &FmuDescription<'_>) {
    let mut attrs = vec![
        ("modelIdentifier", d.model_identifier.to_string()),
        ("needsExecutionTool", flag(false)),
        ("canHandleVariableCommunicationStepSize", flag(true)),
        ("canBeInstantiatedOnlyOncePerProcess", flag(false)),
        ("maxOutputDerivativeOrder", "0".to_string()),
    ];
    match d.fmi {
        FmiVersion::V2 => attrs.extend([
            ("canInterpolateInputs", flag(false)),
            ("canRunAsynchronuously", flag(false)),
            ("canNotUseMemoryManagementFunctions", flag(true)),
            ("canGetAndSetFMUstate", flag(true)),
            ("canSerializeFMUstate", flag(d.can_serialize_state)),
            ("providesDirectionalDerivative", flag(false)),
        ]),
        FmiVersion::V3 => attrs.extend([
            ("fixedInternalStepSize", d.tick_s.to_string()),
            ("canGetAndSetFMUState", flag(true)),
            ("canSerializeFMUState", flag(d.can_serialize_state)),
            ("providesDirectionalDerivatives", flag(false)),
            ("providesAdjointDerivatives", flag(false)),
            ("providesPerElementDependencies", flag(false)),
            ("providesIntermediateUpdate", flag(false)),
            ("mightReturnEarlyFromDoStep", flag(false)),
            ("canReturnEarlyAfterIntermediateUpdate", flag(false)),
            ("hasEventMode", flag(false)),
            ("providesEvaluateDiscreteStates", flag(false)),
        ]),
    }
    w.empty("CoSimulation", &attrs);
}

fn unit_definitions(w: &mut XmlWriter, variables: &VariableTable) {
    w.start("UnitDefinitions", &[]);
    for name in variables.units() {
        w.start("Unit", &[("name", name.to_string())]);
        let base = base_unit(name).expect("every unit the table uses is defined (tested)");
        let attrs: Vec<(&str, String)> = base
            .attributes()
            .into_iter()
            .map(|(k, e)| (k, e.to_string()))
            .collect();
        w.empty("BaseUnit", &attrs);
        w.end();
    }
    w.end();
}

/// name, valueReference, description, causality, variability: the attributes both
/// versions share.
fn common_attributes(v: &Variable) -> Vec<(&'static str, String)> {
    vec![
        ("name", v.name.clone()),
        ("valueReference", v.value_reference.to_string()),
        ("description", v.description.clone()),
        ("causality", v.causality.as_str().to_string()),
        ("variability", v.variability.as_str().to_string()),
    ]
}

fn typed_attributes(v: &Variable) -> Vec<(&'static str, String)> {
    let mut attrs = Vec::new();
    if let Some(u) = v.unit {
        attrs.push(("unit", u.to_string()));
    }
    match &v.start {
        Some(Start::String(_)) | None => {}
        Some(s) => attrs.push(("start", s.to_string())),
    }
    attrs
}

fn fmi2_variable(w: &mut XmlWriter, v: &Variable) {
    w.start("ScalarVariable", &common_attributes(v));
    let mut attrs = typed_attributes(v);
    if let Some(Start::String(s)) = &v.start {
        attrs.push(("start", s.clone()));
    }
    w.empty(v.var_type.element(FmiVersion::V2), &attrs);
    w.end();
}

fn fmi3_variable(w: &mut XmlWriter, v: &Variable) {
    let mut attrs = common_attributes(v);
    attrs.extend(typed_attributes(v));
    let element = v.var_type.element(FmiVersion::V3);
    match (&v.var_type, &v.start) {
        (VarType::String, Some(Start::String(s))) => {
            w.start(element, &attrs);
            w.empty("Start", &[("value", s.clone())]);
            w.end();
        }
        _ => w.empty(element, &attrs),
    }
}

fn model_structure(w: &mut XmlWriter, fmi: FmiVersion, listed: &[&Variable]) {
    // FMI 2.0 refers to a variable by its 1-based position in the listing.
    let reference = |vr: u32| -> String {
        match fmi {
            FmiVersion::V2 => (listed
                .iter()
                .position(|v| v.value_reference == vr)
                .expect("dependencies name listed variables")
                + 1)
            .to_string(),
            FmiVersion::V3 => vr.to_string(),
        }
    };
    let key = match fmi {
        FmiVersion::V2 => "index",
        FmiVersion::V3 => "valueReference",
    };
    let outputs: Vec<&&Variable> = listed
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    let dependencies = |v: &Variable| -> String {
        v.direct_inputs
            .iter()
            .map(|&vr| reference(vr))
            .collect::<Vec<_>>()
            .join(" ")
    };
    w.start("ModelStructure", &[]);
    match fmi {
        FmiVersion::V2 => {
            w.start("Outputs", &[]);
            for v in &outputs {
                w.empty(
                    "Unknown",
                    &[
                        (key, reference(v.value_reference)),
                        ("dependencies", dependencies(v)),
                    ],
                );
            }
            w.end();
            w.start("InitialUnknowns", &[]);
            for v in &outputs {
                w.empty("Unknown", &[(key, reference(v.value_reference))]);
            }
            w.end();
        }
        FmiVersion::V3 => {
            for v in &outputs {
                w.empty(
                    "Output",
                    &[
                        (key, reference(v.value_reference)),
                        ("dependencies", dependencies(v)),
                    ],
                );
            }
            for v in &outputs {
                w.empty("InitialUnknown", &[(key, reference(v.value_reference))]);
            }
        }
    }
    w.end();
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_model::LawKind;
    use skyloop_shared_types::config::embedded;

    fn xml(fmi: FmiVersion, table: &VariableTable) -> String {
        model_description_xml(&FmuDescription {
            fmi,
            model_name: "m",
            model_identifier: "m_id",
            description: "a <model> & \"more\"",
            token: "{0000}",
            tick_s: 0.001,
            stop_time_s: Some(5.0),
            can_serialize_state: false,
            variables: table,
        })
    }

    /// A strict well-formedness check: the declaration, matched tags, quoted attributes
    /// without a raw `<` or `&` that is not an entity. (FMPy's schema validation is the
    /// full check: tests/it/fmpy.rs.)
    fn assert_well_formed(doc: &str) {
        let body = doc
            .strip_prefix("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n")
            .expect("declaration");
        let mut stack: Vec<String> = Vec::new();
        let mut rest = body;
        let mut roots = 0;
        while let Some(open) = rest.find('<') {
            assert!(
                rest[..open].trim().is_empty(),
                "text outside tags: {}",
                &rest[..open]
            );
            let close = rest[open..].find('>').expect("tag ends") + open;
            let tag = &rest[open + 1..close];
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(stack.pop().as_deref(), Some(name), "mismatched </{name}>");
            } else {
                let empty = tag.ends_with('/');
                let tag = tag.trim_end_matches('/');
                let name = tag.split_whitespace().next().expect("a name");
                let mut attrs = tag[name.len()..].trim();
                while !attrs.is_empty() {
                    let eq = attrs.find("=\"").expect("key=\"value\"");
                    let end = attrs[eq + 2..].find('"').expect("closing quote") + eq + 2;
                    let value = &attrs[eq + 2..end];
                    assert!(!value.contains('<'), "raw < in {value}");
                    for (i, _) in value.match_indices('&') {
                        let entity = &value[i..value[i..].find(';').expect("entity ends") + i];
                        assert!(
                            ["&amp", "&lt", "&gt", "&quot", "&apos", "&#9", "&#10", "&#13"]
                                .contains(&entity),
                            "bad entity {entity}"
                        );
                    }
                    attrs = attrs[end + 1..].trim_start();
                }
                if stack.is_empty() {
                    roots += 1;
                }
                if !empty {
                    stack.push(name.to_string());
                }
            }
            rest = &rest[close + 1..];
        }
        assert!(rest.trim().is_empty());
        assert!(stack.is_empty(), "unclosed {stack:?}");
        assert_eq!(roots, 1);
    }

    #[test]
    fn both_versions_are_well_formed_for_the_plant_and_every_law() {
        let mut tables = vec![VariableTable::plant(&embedded::vehicle())];
        tables.extend(LawKind::ALL.map(VariableTable::law));
        for t in &tables {
            for fmi in [FmiVersion::V2, FmiVersion::V3] {
                assert_well_formed(&xml(fmi, t));
            }
        }
    }

    #[test]
    fn fmi2_has_guid_and_no_time_and_fmi3_has_token_time_and_fixed_step() {
        let t = VariableTable::plant(&embedded::vehicle());
        let two = xml(FmiVersion::V2, &t);
        assert!(two.contains("guid=\"{0000}\""));
        assert!(!two.contains("name=\"time\""));
        assert!(two.contains("canGetAndSetFMUstate=\"true\""));
        assert!(
            two.contains("<DefaultExperiment startTime=\"0\" stopTime=\"5\" stepSize=\"0.001\"/>")
        );
        let three = xml(FmiVersion::V3, &t);
        assert!(three.contains("instantiationToken=\"{0000}\""));
        assert!(three.contains("<Float64 name=\"time\" valueReference=\"0\""));
        assert!(three.contains("causality=\"independent\""));
        assert!(three.contains("fixedInternalStepSize=\"0.001\""));
        assert!(three.contains("<Start value=\"bump\"/>"));
    }

    #[test]
    fn fmi2_structure_counts_by_listing_index_and_fmi3_by_value_reference() {
        let t = VariableTable::plant(&embedded::vehicle());
        // heave_acc_m_s2 is value reference 8, the 8th variable of FMI 2.0's listing (no
        // `time`), and depends on the four currents: value references 1–4, indices 1–4.
        let two = xml(FmiVersion::V2, &t);
        assert!(two.contains("<Unknown index=\"8\" dependencies=\"1 2 3 4\"/>"));
        assert!(two.contains("<Unknown index=\"9\" dependencies=\"1 2 3 4\"/>"));
        let three = xml(FmiVersion::V3, &t);
        assert!(three.contains("<Output valueReference=\"8\" dependencies=\"1 2 3 4\"/>"));
        assert!(three.contains("<InitialUnknown valueReference=\"8\"/>"));
        let outputs = t.counts(FmiVersion::V2).outputs;
        assert_eq!(three.matches("<Output ").count(), outputs);
        assert_eq!(three.matches("<InitialUnknown ").count(), outputs);
        assert_eq!(two.matches("<Unknown ").count(), 2 * outputs);
    }

    #[test]
    fn every_used_unit_is_defined_once() {
        let t = VariableTable::plant(&embedded::vehicle());
        let doc = xml(FmiVersion::V3, &t);
        for u in t.units() {
            assert_eq!(
                doc.matches(&format!("<Unit name=\"{u}\">")).count(),
                1,
                "{u}"
            );
        }
        assert!(doc.contains("<Unit name=\"N\">\n      <BaseUnit kg=\"1\" m=\"1\" s=\"-2\"/>"));
    }
}
