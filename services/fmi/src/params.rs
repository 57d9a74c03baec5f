//! The FMU law's parameter file (RON, optional):
//!
//! ```ron
//! (
//!     rename: {"body_heave_velocity": "heave_rate_m_s"},
//!     parameters: {"gain_a_per_m_s": 1.5, "fault_mode": 2, "enabled": true, "label": "front"},
//! )
//! ```
//!
//! `rename` maps FMU variable names to skyloop signal names (checked by the
//! [`binding`](crate::binding)); `parameters` sets FMU variables of causality `parameter`
//! (variability fixed or tunable) by their FMU name before initialisation, each value
//! checked against the variable's type: Real/Float64/Float32 take numbers, Integer/IntN/
//! UIntN integers within their range, Boolean `true`/`false`, String a string. Syntax
//! errors name `file:line:column` (`skyloop_law_abi::export::parse_params`); a refused
//! field names `file:line` and the field.

use crate::description::{Causality, FmuDescription, Variability, VariableType};
use crate::FmuError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ffi::CString;

/// The parameter file of an FMU law.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuLawParams {
    /// FMU variable name → skyloop signal name.
    #[serde(default)]
    pub rename: BTreeMap<String, String>,
    /// FMU parameter name → value.
    #[serde(default)]
    pub parameters: BTreeMap<String, ParamValue>,
}

/// A parameter value as written in the file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ParamValue {
    /// `true` / `false`.
    Bool(bool),
    /// An integer that fits `i64`.
    Int(i64),
    /// An integer above `i64::MAX`.
    UInt(u64),
    /// A number with a fraction or exponent.
    Float(f64),
    /// A string.
    Text(String),
}

impl FmuLawParams {
    /// Parses `text` (empty: no renames, no parameters) from the file `origin`.
    pub fn parse(text: &str, origin: &str) -> Result<Self, FmuError> {
        skyloop_law_abi::export::parse_params(text, origin)
            .map_err(|message| FmuError::ParamsSyntax { message })
    }
}

/// A value ready for the FMU's setter of the variable's type.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SetValue {
    F64(f64),
    F32(f32),
    I8(i8),
    U8(u8),
    I16(i16),
    U16(u16),
    I32(i32),
    U32(u32),
    I64(i64),
    U64(u64),
    Bool(bool),
    Text(CString),
}

impl std::fmt::Display for SetValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetValue::F64(x) => write!(f, "{x}"),
            SetValue::F32(x) => write!(f, "{x}"),
            SetValue::I8(x) => write!(f, "{x}"),
            SetValue::U8(x) => write!(f, "{x}"),
            SetValue::I16(x) => write!(f, "{x}"),
            SetValue::U16(x) => write!(f, "{x}"),
            SetValue::I32(x) => write!(f, "{x}"),
            SetValue::U32(x) => write!(f, "{x}"),
            SetValue::I64(x) => write!(f, "{x}"),
            SetValue::U64(x) => write!(f, "{x}"),
            SetValue::Bool(x) => write!(f, "{x}"),
            SetValue::Text(x) => write!(f, "{:?}", x.to_string_lossy()),
        }
    }
}

/// One parameter to set before initialisation.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Assignment {
    /// The FMU variable's name.
    pub name: String,
    /// Its value reference.
    pub value_reference: u32,
    /// The value.
    pub value: SetValue,
}

/// The parameter file's text and name, for refusals that point into it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ParamsFile<'a> {
    pub text: &'a str,
    pub origin: &'a str,
}

impl ParamsFile<'_> {
    /// A refusal of `section."key"`, at the line the key is written on.
    pub(crate) fn refuse(&self, section: &str, key: &str, reason: String) -> FmuError {
        FmuError::Params {
            origin: if self.origin.is_empty() {
                "params".to_string()
            } else {
                self.origin.to_string()
            },
            line: line_of(self.text, section, key),
            field: format!("{section}.\"{key}\""),
            reason,
        }
    }
}

/// The line (1-based) of `"key"` after the `section` field in `text`; the section's
/// line if the key cannot be found (written with escapes), 1 if neither can.
fn line_of(text: &str, section: &str, key: &str) -> usize {
    let line_at = |at: usize| text[..at].matches('\n').count() + 1;
    let Some(start) = find_field(text, section) else {
        return 1;
    };
    let quoted = format!("\"{key}\"");
    let mut from = start;
    while let Some(i) = text[from..].find(&quoted) {
        let at = from + i;
        // A key is followed by `:`; the same text as a value is not.
        if text[at + quoted.len()..].trim_start().starts_with(':') {
            return line_at(at);
        }
        from = at + quoted.len();
    }
    line_at(start)
}

/// Byte offset of the field name `section` followed by `:`.
fn find_field(text: &str, section: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(i) = text[from..].find(section) {
        let at = from + i;
        let before_ok = text[..at]
            .chars()
            .next_back()
            .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
        if before_ok && text[at + section.len()..].trim_start().starts_with(':') {
            return Some(at);
        }
        from = at + section.len();
    }
    None
}

/// The parameters of the file, checked against the FMU's variables.
pub(crate) fn assignments(
    params: &FmuLawParams,
    description: &FmuDescription,
    file: ParamsFile<'_>,
) -> Result<Vec<Assignment>, FmuError> {
    let version = description.fmi_version;
    let mut out = Vec::with_capacity(params.parameters.len());
    for (name, value) in &params.parameters {
        let refuse = |reason: String| file.refuse("parameters", name, reason);
        let Some(var) = description.variable(name) else {
            let known: Vec<&str> = description
                .variables
                .iter()
                .filter(|v| v.causality == Causality::Parameter)
                .map(|v| v.name.as_str())
                .collect();
            return Err(refuse(format!(
                "the FMU has no variable `{name}` (its parameters: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            )));
        };
        if var.causality != Causality::Parameter {
            return Err(refuse(format!(
                "`{name}` is {} `{}`, not a parameter",
                if var.causality == Causality::Input {
                    "an"
                } else {
                    "a variable of causality"
                },
                var.causality
            )));
        }
        if !matches!(var.variability, Variability::Fixed | Variability::Tunable) {
            return Err(refuse(format!(
                "`{name}` is a {} parameter; only fixed or tunable ones can be set",
                var.variability
            )));
        }
        let type_name = var.var_type.name(version);
        let mismatch = || {
            refuse(format!(
                "`{name}` is {type_name}, which does not take {}",
                describe(value)
            ))
        };
        let set = match (&var.var_type, value) {
            (VariableType::Float64, v) => SetValue::F64(number(v).ok_or_else(mismatch)?),
            (VariableType::Float32, v) => {
                let x = number(v).ok_or_else(mismatch)?;
                if x.is_finite() && x.abs() > f64::from(f32::MAX) {
                    return Err(refuse(format!("{x} does not fit `{name}` ({type_name})")));
                }
                SetValue::F32(x as f32)
            }
            (VariableType::Int { bits, signed }, v) => {
                let wide = integer(v).ok_or_else(mismatch)?;
                int_value(*bits, *signed, wide).ok_or_else(|| {
                    refuse(format!(
                        "{wide} is out of the range of `{name}` ({type_name})"
                    ))
                })?
            }
            (VariableType::Boolean, ParamValue::Bool(b)) => SetValue::Bool(*b),
            (VariableType::String, ParamValue::Text(s)) => SetValue::Text(
                CString::new(s.as_str())
                    .map_err(|_| refuse("the string contains a NUL character".to_string()))?,
            ),
            (VariableType::Other(_), _) => {
                return Err(refuse(format!(
                    "`{name}` is {type_name}, which skyloop cannot set"
                )))
            }
            _ => return Err(mismatch()),
        };
        out.push(Assignment {
            name: name.clone(),
            value_reference: var.value_reference,
            value: set,
        });
    }
    Ok(out)
}

/// A number for a float variable: a float, or an integer that `f64` holds exactly.
fn number(v: &ParamValue) -> Option<f64> {
    const EXACT: i64 = 1 << 53;
    match *v {
        ParamValue::Float(x) => Some(x),
        ParamValue::Int(i) if (-EXACT..=EXACT).contains(&i) => Some(i as f64),
        ParamValue::UInt(u) if u <= EXACT as u64 => Some(u as f64),
        _ => None,
    }
}

/// An integer for an integer variable (never a float, even `2.0`).
fn integer(v: &ParamValue) -> Option<i128> {
    match *v {
        ParamValue::Int(i) => Some(i128::from(i)),
        ParamValue::UInt(u) => Some(i128::from(u)),
        _ => None,
    }
}

fn int_value(bits: u8, signed: bool, v: i128) -> Option<SetValue> {
    Some(match (bits, signed) {
        (8, true) => SetValue::I8(i8::try_from(v).ok()?),
        (8, false) => SetValue::U8(u8::try_from(v).ok()?),
        (16, true) => SetValue::I16(i16::try_from(v).ok()?),
        (16, false) => SetValue::U16(u16::try_from(v).ok()?),
        (32, true) => SetValue::I32(i32::try_from(v).ok()?),
        (32, false) => SetValue::U32(u32::try_from(v).ok()?),
        (64, true) => SetValue::I64(i64::try_from(v).ok()?),
        (64, false) => SetValue::U64(u64::try_from(v).ok()?),
        _ => return None,
    })
}

fn describe(v: &ParamValue) -> String {
    match v {
        ParamValue::Bool(b) => format!("the Boolean {b}"),
        ParamValue::Int(i) => format!("the integer {i}"),
        ParamValue::UInt(u) => format!("the integer {u}"),
        ParamValue::Float(x) => format!("the number {x:?}"),
        ParamValue::Text(s) => format!("the string {s:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_keep_their_kind() {
        let p = FmuLawParams::parse(
            "(parameters: {\"g\": 1.5, \"m\": 2, \"f\": 2.0, \"b\": true, \"s\": \"x\", \"u\": 18446744073709551615})",
            "p.ron",
        )
        .unwrap();
        assert_eq!(p.parameters["g"], ParamValue::Float(1.5));
        assert_eq!(p.parameters["m"], ParamValue::Int(2));
        assert_eq!(p.parameters["f"], ParamValue::Float(2.0));
        assert_eq!(p.parameters["b"], ParamValue::Bool(true));
        assert_eq!(p.parameters["s"], ParamValue::Text("x".into()));
        assert_eq!(p.parameters["u"], ParamValue::UInt(u64::MAX));
        assert!(p.rename.is_empty());
        assert_eq!(
            FmuLawParams::parse("  ", "p.ron").unwrap(),
            FmuLawParams::default()
        );
    }

    #[test]
    fn syntax_errors_and_unknown_fields_name_the_file_and_line() {
        let e = FmuLawParams::parse("(\n  renames: {},\n)", "p.ron")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("p.ron:2:"), "{e}");
        assert!(e.contains("renames"), "{e}");
    }

    #[test]
    fn keys_are_found_on_their_line() {
        let text = "(\n  rename: {\"a\": \"b\"},\n  parameters: {\n    \"b\": 1,\n    \"gain\": 2,\n  },\n)";
        assert_eq!(line_of(text, "parameters", "gain"), 5);
        // `"b"` as a value (line 2) is not the key (line 4).
        assert_eq!(line_of(text, "parameters", "b"), 4);
        assert_eq!(line_of(text, "rename", "a"), 2);
        assert_eq!(line_of(text, "parameters", "missing"), 3);
        assert_eq!(line_of("", "rename", "a"), 1);
    }

    #[test]
    fn integers_are_range_checked_and_floats_are_not_integers() {
        assert_eq!(int_value(8, false, 255), Some(SetValue::U8(255)));
        assert_eq!(int_value(8, false, 256), None);
        assert_eq!(int_value(32, true, -1), Some(SetValue::I32(-1)));
        assert_eq!(integer(&ParamValue::Float(2.0)), None);
        assert_eq!(number(&ParamValue::Int(3)), Some(3.0));
        assert_eq!(number(&ParamValue::Int(i64::MAX)), None);
        assert_eq!(number(&ParamValue::Bool(true)), None);
    }
}
