//! The `ros2msg` schema of a record type: the text Foxglove, PlotJuggler and
//! `mcap-ros2-support` decode a [`crate::cdr`] message with.
//!
//! The layout is traced, not written by hand: [`ros2msg_schema`] drives the record type's
//! own serde `Deserialize` with a tracing deserializer (not human-readable, like CDR), which
//! sees every field in declaration order with its type, so the schema follows the same
//! serde model as the bytes [`crate::cdr::to_cdr`] writes. Each field's doc comment (from
//! the record's JSON Schema) is a `#` comment above it. Nested records are `MSG:
//! skyloop/<Type>` sections; [`crate::Real`] is `float64`; `[Real; 14]` is `float64[14]`;
//! `Vec<u8>` is `uint8[]`; `Option<T>` is `T[<=1]` (an optional sequence the sequence
//! itself, empty for none); a unit enum is a `string` holding its serde name.

use crate::cdr::CdrError;
use crate::serde_forwarding::{deserialize_like_cdr, ElementReader, Elements, UnitVariant};
use schemars::JsonSchema;
use serde::de::{self, DeserializeOwned, DeserializeSeed, Visitor};
use std::fmt::Write as _;

/// The ROS package of the recorder's message types.
pub const ROS_PACKAGE: &str = "skyloop";

/// The ros2msg schema name of a record's schema name: "skyloop.Measurement" →
/// "skyloop/msg/Measurement" (the form ROS 2 tools resolve).
pub fn ros2_schema_name(schema: &str) -> String {
    let short = schema.rsplit('.').next().unwrap_or(schema);
    format!("{ROS_PACKAGE}/msg/{short}")
}

/// The ros2msg text of record type `R` (its nested records as `MSG:` sections).
pub fn ros2msg_schema<R: DeserializeOwned + JsonSchema>() -> Result<String, CdrError> {
    let mut root = Shape::Unknown;
    R::deserialize(Tracer { shape: &mut root })?;
    let docs = crate::records::schema_of::<R>("");
    let Shape::Struct { fields, .. } = &root else {
        return Err(CdrError::Unsupported("a record that is not a struct"));
    };
    let mut sections: Vec<Section<'_>> = Vec::new();
    let mut text = String::new();
    write_fields(fields, &docs, &mut text, &mut sections)?;
    let mut i = 0;
    while i < sections.len() {
        let (name, fields, docs) = sections[i];
        text.push_str(&"=".repeat(80));
        let _ = writeln!(text, "\nMSG: {ROS_PACKAGE}/{name}");
        write_fields(fields, docs, &mut text, &mut sections)?;
        i += 1;
    }
    Ok(text)
}

/// A nested record to write as a `MSG:` section: its type name, fields and JSON Schema
/// (for the fields' descriptions).
type Section<'s> = (
    &'static str,
    &'s [(&'static str, Shape)],
    &'s serde_json::Value,
);

/// The layout of a value as its `Deserialize` asks for it.
#[derive(Debug, Clone, PartialEq)]
enum Shape {
    Unknown,
    Bool,
    Int(&'static str),
    String,
    Enum(&'static [&'static str]),
    Struct {
        name: &'static str,
        fields: Vec<(&'static str, Shape)>,
    },
    Array(Box<Shape>, usize),
    Sequence(Box<Shape>),
    Optional(Box<Shape>),
}

fn valid_field_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_lowercase())
        && chars.all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        && !name.contains("__")
        && !name.ends_with('_')
}

fn valid_type_name(name: &str) -> bool {
    let mut chars = name.chars();
    chars.next().is_some_and(|c| c.is_ascii_uppercase()) && chars.all(|c| c.is_ascii_alphanumeric())
}

/// The ros2msg type of an element (not itself an array or an option).
fn element_type<'s>(
    shape: &'s Shape,
    docs: &'s serde_json::Value,
    sections: &mut Vec<Section<'s>>,
) -> Result<String, CdrError> {
    Ok(match shape {
        Shape::Bool => "bool".into(),
        Shape::Int(t) => (*t).into(),
        Shape::String | Shape::Enum(_) => "string".into(),
        Shape::Struct { name, fields } => {
            if !valid_type_name(name) {
                return Err(CdrError::Message(format!(
                    "record type {name:?} is not a ROS 2 message name ([A-Z][A-Za-z0-9]*)"
                )));
            }
            if !sections.iter().any(|(n, _, _)| n == name) {
                sections.push((name, fields, struct_docs(docs)));
            }
            format!("{ROS_PACKAGE}/{name}")
        }
        Shape::Unknown => return Err(CdrError::Unsupported("a value whose type was not traced")),
        Shape::Array(..) | Shape::Sequence(_) => {
            return Err(CdrError::Unsupported(
                "an array of arrays (ros2msg has none)",
            ))
        }
        Shape::Optional(_) => return Err(CdrError::Unsupported("an array of options")),
    })
}

/// The JSON Schema node that holds a struct's `properties` (an option's is inside an
/// `anyOf`).
fn struct_docs(node: &serde_json::Value) -> &serde_json::Value {
    if node.get("properties").is_some() {
        return node;
    }
    ["anyOf", "oneOf"]
        .iter()
        .filter_map(|k| node.get(k)?.as_array())
        .flatten()
        .find(|n| n.get("properties").is_some())
        .unwrap_or(node)
}

fn write_fields<'s>(
    fields: &'s [(&'static str, Shape)],
    docs: &'s serde_json::Value,
    text: &mut String,
    sections: &mut Vec<Section<'s>>,
) -> Result<(), CdrError> {
    static NONE: serde_json::Value = serde_json::Value::Null;
    for (name, shape) in fields {
        if !valid_field_name(name) {
            return Err(CdrError::Message(format!(
                "field {name:?} is not a ROS 2 field name ([a-z][a-z0-9_]*)"
            )));
        }
        let node = docs
            .get("properties")
            .and_then(|p| p.get(*name))
            .unwrap_or(&NONE);
        let mut doc: String = node
            .get("description")
            .and_then(|d| d.as_str())
            .unwrap_or("")
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        let inner_node = node.get("items").unwrap_or(node);
        let ty = match shape {
            Shape::Array(e, n) => format!("{}[{n}]", element_type(e, inner_node, sections)?),
            Shape::Sequence(e) => format!("{}[]", element_type(e, inner_node, sections)?),
            Shape::Optional(inner) => match &**inner {
                Shape::Sequence(e) => {
                    doc.push_str(" (empty: none)");
                    format!("{}[]", element_type(e, inner_node, sections)?)
                }
                e => {
                    doc.push_str(" (empty: none)");
                    format!("{}[<=1]", element_type(e, node, sections)?)
                }
            },
            e => element_type(e, node, sections)?,
        };
        if let Shape::Enum(variants) = shape {
            let _ = write!(doc, " One of: {}.", variants.join(", "));
        }
        let doc = doc.trim();
        if !doc.is_empty() {
            let _ = writeln!(text, "# {doc}");
        }
        let _ = writeln!(text, "{ty} {name}");
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Tracing.

/// A deserializer that gives every value a default and notes what was asked for.
struct Tracer<'a> {
    shape: &'a mut Shape,
}

macro_rules! trace_int {
    ($name:ident, $visit:ident, $ros:literal, $zero:expr) => {
        fn $name<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
            *self.shape = Shape::Int($ros);
            visitor.$visit($zero)
        }
    };
}

impl<'de> de::Deserializer<'de> for Tracer<'_> {
    type Error = CdrError;

    fn is_human_readable(&self) -> bool {
        false
    }

    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("a value of unknown type"))
    }

    deserialize_like_cdr!();

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        *self.shape = Shape::Bool;
        visitor.visit_bool(false)
    }

    trace_int!(deserialize_i8, visit_i8, "int8", 0);
    trace_int!(deserialize_i16, visit_i16, "int16", 0);
    trace_int!(deserialize_i32, visit_i32, "int32", 0);
    trace_int!(deserialize_i64, visit_i64, "int64", 0);
    trace_int!(deserialize_u8, visit_u8, "uint8", 0);
    trace_int!(deserialize_u16, visit_u16, "uint16", 0);
    trace_int!(deserialize_u32, visit_u32, "uint32", 0);
    trace_int!(deserialize_u64, visit_u64, "uint64", 0);
    trace_int!(deserialize_f32, visit_f32, "float32", 0.0);
    trace_int!(deserialize_f64, visit_f64, "float64", 0.0);

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        *self.shape = Shape::String;
        visitor.visit_str("")
    }

    fn deserialize_bytes<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        *self.shape = Shape::Sequence(Box::new(Shape::Int("uint8")));
        visitor.visit_bytes(&[])
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        *self.shape = Shape::Optional(Box::new(Shape::Unknown));
        let Shape::Optional(inner) = self.shape else {
            unreachable!("just set")
        };
        let value = visitor.visit_some(Tracer { shape: inner })?;
        if matches!(**inner, Shape::Optional(_)) {
            return Err(CdrError::Unsupported("an option of an option"));
        }
        Ok(value)
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, CdrError> {
        *self.shape = Shape::Sequence(Box::new(Shape::Unknown));
        let Shape::Sequence(element) = self.shape else {
            unreachable!("just set")
        };
        visitor.visit_seq(Elements {
            reader: TraceElement {
                first: element,
                traced: false,
            },
            left: 1,
        })
    }

    fn deserialize_tuple<V: Visitor<'de>>(
        self,
        len: usize,
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        *self.shape = Shape::Array(Box::new(Shape::Unknown), len);
        let Shape::Array(element, _) = self.shape else {
            unreachable!("just set")
        };
        visitor.visit_seq(Elements {
            reader: TraceElement {
                first: element,
                traced: false,
            },
            left: len,
        })
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        *self.shape = Shape::Struct {
            name,
            fields: fields.iter().map(|f| (*f, Shape::Unknown)).collect(),
        };
        let Shape::Struct { fields, .. } = self.shape else {
            unreachable!("just set")
        };
        visitor.visit_seq(TraceFields { fields, next: 0 })
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, CdrError> {
        let first = variants
            .first()
            .ok_or(CdrError::Unsupported("an enum without variants"))?;
        *self.shape = Shape::Enum(variants);
        visitor.visit_enum(UnitVariant(first))
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, CdrError> {
        Err(CdrError::Unsupported("skipping a value"))
    }
}

/// The elements of an array or sequence: the first is traced, the others must be alike.
struct TraceElement<'a> {
    first: &'a mut Shape,
    traced: bool,
}

impl<'de> ElementReader<'de> for TraceElement<'_> {
    fn read<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<T::Value, CdrError> {
        if !self.traced {
            self.traced = true;
            return seed.deserialize(Tracer { shape: self.first });
        }
        let mut other = Shape::Unknown;
        let value = seed.deserialize(Tracer { shape: &mut other })?;
        if other != *self.first {
            return Err(CdrError::Unsupported("an array of unlike elements"));
        }
        Ok(value)
    }
}

/// The fields of a struct, in declaration order.
struct TraceFields<'a> {
    fields: &'a mut [(&'static str, Shape)],
    next: usize,
}

impl<'de> de::SeqAccess<'de> for TraceFields<'_> {
    type Error = CdrError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, CdrError> {
        let Some((_, shape)) = self.fields.get_mut(self.next) else {
            return Ok(None);
        };
        self.next += 1;
        seed.deserialize(Tracer { shape }).map(Some)
    }
}
