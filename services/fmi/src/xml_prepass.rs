//! One pass of the XML tokenizer over modelDescription.xml before fmi-schema parses it:
//! it checks that the document is well-formed (every tag closed by its own name; the
//! tokenizer's errors and ours carry line and column), reads what fmi-schema 0.8 does
//! not (the `fmiVersion`, and each variable's own `unit`), and leaves out of the text
//! handed to fmi-schema only what its strict structs would refuse although the FMI
//! standard allows it, and what skyloop never reads:
//!
//! - on the root element, namespace declarations and `xsi:` attributes (`xmlns:xsi`,
//!   `xsi:noNamespaceSchemaLocation`), which many exporters write;
//! - FMI 2.0 `ScalarVariable canHandleMultipleSetPerTimeInstant`;
//! - FMI 3.0 `Float32`/`Float64` `quantity`, `unit`, `displayUnit`, `relativeQuantity`,
//!   `unbounded`, `nominal` (fmi-schema 0.8 declares none of them on variables);
//! - FMI 3.0 `UnitDefinitions` (fmi-schema 0.8 spells `BaseUnit`'s `A` and `K` as `a`
//!   and `k`, so a unit defined in amperes would be refused).
//!
//! It also lists the FMI 3.0 variables fmi-schema 0.8 skips without a word (it has no
//! `Enumeration` variable): an FMU input skyloop could not see would silently keep its
//! start value, so such variables are reported and the binding judges them.
//!
//! Measured against fmi-schema 0.8.0: each of these, left in, makes it refuse a valid
//! modelDescription (`UnknownField`); FMI 2.0 `Real unit` it ignores silently, so the
//! unit is read here for both versions. Nothing else is changed.

use std::collections::HashMap;
use std::ops::Range;
use xmlparser::{ElementEnd, Token, Tokenizer};

/// What the pre-pass found, and the text for fmi-schema.
#[derive(Debug)]
pub(crate) struct Prepassed {
    /// The modelDescription without the attributes and elements of the module doc.
    pub text: String,
    /// The root's `fmiVersion` attribute.
    pub fmi_version: String,
    /// A variable's own `unit` attribute, by variable name.
    pub units: HashMap<String, String>,
    /// FMI 3.0 variables of element types fmi-schema does not read.
    pub unread_variables: Vec<UnreadVariable>,
}

impl Prepassed {
    /// The unit of the variable called `name`: its own `unit` attribute, else that of its
    /// declared type (`declared_type`), as `type_unit` finds it in the type definitions.
    pub(crate) fn unit(
        &self,
        name: &str,
        declared_type: Option<&str>,
        type_unit: impl FnOnce(&str) -> Option<String>,
    ) -> Option<String> {
        self.units
            .get(name)
            .cloned()
            .or_else(|| declared_type.and_then(type_unit))
    }
}

/// An FMI 3.0 variable fmi-schema 0.8 skips (an `Enumeration`), as its attributes say.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct UnreadVariable {
    /// The element, e.g. `Enumeration`.
    pub element: String,
    /// `name`.
    pub name: String,
    /// `valueReference` (0 if absent or not a number).
    pub value_reference: u32,
    /// `causality` as written (empty: the default, local).
    pub causality: String,
    /// `variability` as written.
    pub variability: String,
    /// `description`.
    pub description: Option<String>,
}

/// The FMI 3.0 variable elements fmi-schema 0.8 reads.
const FMI3_READ_VARIABLES: [&str; 14] = [
    "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64",
    "Boolean", "String", "Binary", "Clock",
];

/// FMI 3.0 float attributes fmi-schema 0.8 does not declare on variables.
const FMI3_FLOAT_EXTRAS: [&str; 6] = [
    "quantity",
    "unit",
    "displayUnit",
    "relativeQuantity",
    "unbounded",
    "nominal",
];

/// Runs the pre-pass; the error says what is wrong and where (`line:column`).
pub(crate) fn prepass(xml: &str) -> Result<Prepassed, String> {
    let mut remove: Vec<Range<usize>> = Vec::new();
    let mut stack: Vec<&str> = Vec::new();
    let mut fmi_version: Option<String> = None;
    let mut units = HashMap::new();
    let mut unread_variables = Vec::new();
    let mut unread: Option<UnreadVariable> = None;
    // The element whose attributes are being read, and what they said.
    let mut current: &str = "";
    let mut var_name: Option<String> = None;
    let mut var_unit: Option<String> = None;
    // FMI 2.0: the ScalarVariable a `Real` belongs to.
    let mut scalar_variable: Option<String> = None;
    // Where an element being left out started, and the depth it started at.
    let mut dropping: Option<(usize, usize)> = None;
    let fmi3 = |v: &Option<String>| v.as_deref().is_some_and(|v| v.starts_with('3'));

    for token in Tokenizer::from(xml) {
        let token = token.map_err(|e| e.to_string())?;
        match token {
            Token::ElementStart {
                prefix,
                local,
                span,
            } => {
                if stack.is_empty()
                    && (!prefix.is_empty() || local.as_str() != "fmiModelDescription")
                {
                    return Err(format!(
                        "the root element is <{}> (at {}), not <fmiModelDescription>",
                        &xml[span.start() + 1..local.end()],
                        position(xml, span.start())
                    ));
                }
                current = local.as_str();
                unread = (fmi3(&fmi_version)
                    && stack.last() == Some(&"ModelVariables")
                    && !FMI3_READ_VARIABLES.contains(&current))
                .then(|| UnreadVariable {
                    element: current.to_string(),
                    ..UnreadVariable::default()
                });
                var_name = None;
                var_unit = None;
                if current == "ScalarVariable" {
                    scalar_variable = None;
                }
                if dropping.is_none()
                    && stack.len() == 1
                    && current == "UnitDefinitions"
                    && fmi3(&fmi_version)
                {
                    dropping = Some((span.start(), stack.len()));
                }
            }
            Token::Attribute {
                prefix,
                local,
                value,
                span,
            } => {
                let (name, value_text) = (local.as_str(), value.as_str());
                let depth = stack.len();
                if depth == 0 {
                    if prefix.as_str() == "xmlns"
                        || (prefix.is_empty() && name == "xmlns")
                        || prefix.as_str() == "xsi"
                    {
                        remove.push(span.range());
                    } else if prefix.is_empty() && name == "fmiVersion" {
                        fmi_version = Some(unescape(value_text));
                    }
                    continue;
                }
                if !prefix.is_empty() {
                    continue;
                }
                if let Some(u) = unread.as_mut() {
                    let v = unescape(value_text);
                    match name {
                        "name" => u.name = v,
                        "valueReference" => u.value_reference = v.trim().parse().unwrap_or(0),
                        "causality" => u.causality = v,
                        "variability" => u.variability = v,
                        "description" => u.description = Some(v),
                        _ => {}
                    }
                }
                match (current, name) {
                    ("ScalarVariable", "name") => scalar_variable = Some(unescape(value_text)),
                    ("ScalarVariable", "canHandleMultipleSetPerTimeInstant") => {
                        remove.push(span.range())
                    }
                    ("Real", "unit") => var_unit = Some(unescape(value_text)),
                    ("Float32" | "Float64", _)
                        if fmi3(&fmi_version) && stack.last() == Some(&"ModelVariables") =>
                    {
                        if name == "name" {
                            var_name = Some(unescape(value_text));
                        } else if FMI3_FLOAT_EXTRAS.contains(&name) {
                            if name == "unit" {
                                var_unit = Some(unescape(value_text));
                            }
                            remove.push(span.range());
                        }
                    }
                    _ => {}
                }
            }
            Token::ElementEnd { end, span } => {
                // The end of a start tag: record what its attributes said.
                if matches!(end, ElementEnd::Open | ElementEnd::Empty) {
                    if let Some(u) = unread.take() {
                        unread_variables.push(u);
                    }
                    if let Some(unit) = var_unit.take() {
                        let owner = match current {
                            "Real" if stack.last() == Some(&"ScalarVariable") => {
                                scalar_variable.clone()
                            }
                            "Float32" | "Float64" => var_name.take(),
                            _ => None,
                        };
                        if let Some(owner) = owner {
                            units.insert(owner, unit);
                        }
                    }
                }
                match end {
                    ElementEnd::Open => stack.push(current),
                    ElementEnd::Empty => {
                        if let Some((start, depth)) = dropping {
                            if depth == stack.len() {
                                remove.push(start..span.end());
                                dropping = None;
                            }
                        }
                    }
                    ElementEnd::Close(prefix, local) => {
                        let name = &xml[prefix.start().min(local.start())..local.end()];
                        match stack.pop() {
                            Some(open) if open == local.as_str() && prefix.is_empty() => {}
                            Some(open) => {
                                return Err(format!(
                                    "</{name}> at {} closes <{open}>",
                                    position(xml, span.start())
                                ))
                            }
                            None => {
                                return Err(format!(
                                    "</{name}> at {} closes nothing",
                                    position(xml, span.start())
                                ))
                            }
                        }
                        if let Some((start, depth)) = dropping {
                            if depth == stack.len() {
                                remove.push(start..span.end());
                                dropping = None;
                            }
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if let Some(open) = stack.last() {
        return Err(format!(
            "the document ends inside <{open}> (at {}): it is truncated",
            position(xml, xml.len())
        ));
    }
    let fmi_version = fmi_version
        .ok_or_else(|| "the root element <fmiModelDescription> has no fmiVersion".to_string())?;
    Ok(Prepassed {
        text: without(xml, remove),
        fmi_version,
        units,
        unread_variables,
    })
}

/// `xml` with the byte ranges `remove` left out (they come sorted and do not overlap,
/// except an attribute inside an element dropped whole, which the element's range
/// covers).
fn without(xml: &str, mut remove: Vec<Range<usize>>) -> String {
    remove.sort_by_key(|r| (r.start, std::cmp::Reverse(r.end)));
    let mut out = String::with_capacity(xml.len());
    let mut at = 0usize;
    for r in remove {
        if r.start < at {
            continue;
        }
        out.push_str(&xml[at..r.start]);
        at = r.end;
    }
    out.push_str(&xml[at..]);
    out
}

/// `line:column` (1-based) of byte offset `at`.
fn position(xml: &str, at: usize) -> String {
    let before = &xml[..at.min(xml.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("{line}:{column}")
}

/// The value of an attribute with XML's predefined and numeric entities replaced (an
/// unknown entity is kept as written).
fn unescape(raw: &str) -> String {
    if !raw.contains('&') {
        return raw.to_string();
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(amp) = rest.find('&') {
        out.push_str(&rest[..amp]);
        let after = &rest[amp + 1..];
        let Some(semi) = after.find(';') else {
            out.push_str(&rest[amp..]);
            return out;
        };
        let entity = &after[..semi];
        let decoded = match entity {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => entity
                .strip_prefix("#x")
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| entity.strip_prefix('#').and_then(|d| d.parse().ok()))
                .and_then(char::from_u32),
        };
        match decoded {
            Some(c) => out.push(c),
            None => {
                out.push('&');
                out.push_str(entity);
                out.push(';');
            }
        }
        rest = &after[semi + 1..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const FMI3: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" fmiVersion="3.0" modelName="m" instantiationToken="t">
  <CoSimulation modelIdentifier="m"/>
  <UnitDefinitions><Unit name="A"><BaseUnit A="1"/></Unit></UnitDefinitions>
  <ModelVariables>
    <Float64 name="v&amp;w" valueReference="1" causality="input" quantity="Velocity" unit="m/s" start="0"/>
    <Float64 name="i" valueReference="2" causality="output" unit="A"><Alias name="j"/></Float64>
  </ModelVariables>
</fmiModelDescription>"#;

    #[test]
    fn fmi3_units_are_read_and_what_fmi_schema_refuses_is_left_out() {
        let p = prepass(FMI3).unwrap();
        assert_eq!(p.fmi_version, "3.0");
        assert_eq!(p.units["v&w"], "m/s");
        assert_eq!(p.units["i"], "A");
        for gone in ["xmlns:xsi", "UnitDefinitions", "quantity=", "unit="] {
            assert!(!p.text.contains(gone), "{gone} in {}", p.text);
        }
        assert!(p.text.contains("<Alias name=\"j\"/>"));
        let md: fmi_schema::fmi3::Fmi3ModelDescription = fmi_schema::deserialize(&p.text).unwrap();
        assert_eq!(md.model_variables.len(), 2);
    }

    #[test]
    fn fmi3_enumerations_are_reported() {
        let xml = r#"<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="t">
<ModelVariables>
<Enumeration name="gear" valueReference="9" causality="input" variability="discrete" declaredType="G" start="1"/>
<Float64 name="x" valueReference="1"/>
</ModelVariables></fmiModelDescription>"#;
        let p = prepass(xml).unwrap();
        assert_eq!(
            p.unread_variables,
            vec![UnreadVariable {
                element: "Enumeration".into(),
                name: "gear".into(),
                value_reference: 9,
                causality: "input".into(),
                variability: "discrete".into(),
                description: None,
            }]
        );
    }

    #[test]
    fn fmi2_units_and_extra_attributes() {
        let xml = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g" xsi:noNamespaceSchemaLocation="x.xsd" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
<ModelVariables>
<ScalarVariable name="a" valueReference="1" causality="input" canHandleMultipleSetPerTimeInstant="false"><Real unit="m/s" start="0"/></ScalarVariable>
<ScalarVariable name="b" valueReference="2" causality="output"><Real declaredType="T"/></ScalarVariable>
</ModelVariables></fmiModelDescription>"#;
        let p = prepass(xml).unwrap();
        assert_eq!(p.fmi_version, "2.0");
        assert_eq!(p.units.get("a").map(String::as_str), Some("m/s"));
        assert!(!p.units.contains_key("b"));
        let md: fmi_schema::fmi2::Fmi2ModelDescription = fmi_schema::deserialize(&p.text).unwrap();
        assert_eq!(md.model_variables.variables.len(), 2);
    }

    #[test]
    fn malformed_documents_are_placed() {
        let e = prepass("<fmiModelDescription fmiVersion=\"2.0\">\n<ModelVariables>\n</Model>")
            .unwrap_err();
        assert!(e.contains("</Model> at 3:1 closes <ModelVariables>"), "{e}");
        let e = prepass("<fmiModelDescription fmiVersion=\"2.0\">\n<ModelVariables>").unwrap_err();
        assert!(e.contains("ends inside <ModelVariables>"), "{e}");
        let e = prepass("<other fmiVersion=\"2.0\"/>").unwrap_err();
        assert!(e.contains("not <fmiModelDescription>"), "{e}");
        let e = prepass("<fmiModelDescription modelName=\"m\"/>").unwrap_err();
        assert!(e.contains("no fmiVersion"), "{e}");
        let e = prepass("<fmiModelDescription fmiVersion=\"2.0\" <").unwrap_err();
        assert!(e.contains("1:"), "{e}");
    }

    #[test]
    fn entities_are_decoded() {
        assert_eq!(unescape("a&lt;b&#x41;&#66;&zz;"), "a<bAB&zz;");
        assert_eq!(unescape("tail&amp"), "tail&amp");
    }
}
