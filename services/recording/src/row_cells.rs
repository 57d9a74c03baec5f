//! [`RowCells`]: a record flattened straight into one CSV line, a cell per leaf, by a
//! serde [`Serializer`], for the CSV export.
//!
//! The export used to write each record as JSON text, parse that back into a tree and
//! walk the tree's leaves; at a recording's length that was most of its time. Serialising
//! the typed record here gives the same cells from one pass: every number as serde_json
//! writes it (its own formatter, so shortest round-trip text for an f64), non-finite
//! [`crate::Real`]s as their strings, `null` empty, a string quoted by [`push_quoted`].
//! A leaf's column is its dotted path (`state.wheel_heave_m.3`), the path serde_json's
//! text would give: struct fields and map keys by name, sequence items by index, an
//! enum's data under its variant's name.
//!
//! Rows of a topic nearly always have the same leaves, so paths are not built per row.
//! Each row leaves a trace of its structure: a tag per leaf, per sequence, struct, map
//! and variant and their ends, a struct field's or variant's name as the address and
//! length of its `&'static str` (the same in every record of a type), a map key as its
//! bytes. The grammar is self-delimiting, so two rows with equal traces have the same
//! leaf paths; only a row whose trace differs from the last row's is serialised again,
//! building its paths (a differing trace with the same paths costs that second pass and
//! nothing else).

use crate::serde_forwarding::{
    refuse_variants_with_data, serialize_elements, serialize_names_and_newtypes,
};
use serde::ser::{self, Impossible, Serialize, Serializer};
use serde_json::ser::{CompactFormatter, Formatter};
use std::fmt;

/// One table's line under construction and the leaf paths of its last row.
#[derive(Debug, Default)]
pub(crate) struct RowCells {
    /// The line: the leading cells, then `,` and the text of each leaf.
    pub line: Vec<u8>,
    /// Where each leaf's text lies in `line` (the comma before it excluded); left empty
    /// while `spans_skipped`, except in a row whose paths are being built.
    pub spans: Vec<(usize, usize)>,
    /// The caller writes the line as it is (its table's columns are the row's leaves in
    /// order) and needs no spans: a push per leaf saved.
    pub spans_skipped: bool,
    /// The leaves of the row being flattened.
    leaves: usize,
    /// The leaf paths of the last row that changed them, dotted.
    pub shape: Vec<String>,
    /// The cells every row starts with.
    leading: Vec<u8>,
    /// The structure of the row being flattened, and of the last one.
    trace: Vec<u64>,
    last_trace: Vec<u64>,
    /// Paths are being built (the row's trace differed from the last row's).
    with_paths: bool,
    /// `shape` as segments.
    shape_segments: Vec<Vec<Segment>>,
    /// The path of the value being serialised (when `with_paths`).
    path: Vec<Segment>,
    /// The first leaf whose path differs from `shape`, once one has.
    diverged_at: Option<usize>,
    /// The paths from `diverged_at` on.
    new_paths: Vec<Vec<Segment>>,
}

/// The tags of a trace.
const TAG_LEAF: u64 = 1;
const TAG_SEQ: u64 = 2;
const TAG_STRUCT: u64 = 3;
const TAG_MAP: u64 = 4;
const TAG_VARIANT: u64 = 5;
const TAG_END: u64 = 6;
/// Low byte of a name's first word (its length above), then its address.
const TAG_NAME: u64 = 7;
/// Low byte of a map key's first word (its length above), then its bytes, 8 a word.
const TAG_KEY: u64 = 8;

/// A step down a path, as the serialiser meets it.
#[derive(Clone, Copy)]
enum Step<'k> {
    Name(&'static str),
    Index(usize),
    Key(&'k str),
}

/// One step of a leaf's path.
#[derive(Debug, Clone)]
enum Segment {
    /// A struct field's or an enum variant's name.
    Name(&'static str),
    /// A sequence item's index.
    Index(usize),
    /// A map key's text.
    Key(String),
}

impl PartialEq for Segment {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Segment::Name(a), Segment::Name(b)) => {
                (a.as_ptr() == b.as_ptr() && a.len() == b.len()) || a == b
            }
            (Segment::Index(a), Segment::Index(b)) => a == b,
            (Segment::Key(a), Segment::Key(b)) => a == b,
            _ => false,
        }
    }
}

impl fmt::Display for Segment {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Segment::Name(name) => f.write_str(name),
            Segment::Index(i) => write!(f, "{i}"),
            Segment::Key(key) => f.write_str(key),
        }
    }
}

/// The dotted text of a path (`state.wheel_heave_m.3`).
fn dotted(path: &[Segment]) -> String {
    use std::fmt::Write as _;
    let mut text = String::new();
    for (i, segment) in path.iter().enumerate() {
        if i > 0 {
            text.push('.');
        }
        let _ = write!(text, "{segment}");
    }
    text
}

/// A value the flattening cannot express (none of the recorder's records has one).
#[derive(Debug)]
pub(crate) struct CellError(String);

impl fmt::Display for CellError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CellError {}

impl ser::Error for CellError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        CellError(msg.to_string())
    }
}

impl RowCells {
    /// Sets the cells every row starts with (written by `leading`).
    pub fn set_leading(&mut self, leading: impl FnOnce(&mut Vec<u8>)) {
        self.leading.clear();
        leading(&mut self.leading);
    }

    /// Flattens `value` into [`RowCells::line`] after the leading cells; true when its
    /// leaf paths differ from the last row's, and then [`RowCells::shape`] is this row's.
    /// On an error the shape is as it was.
    pub fn flatten<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<bool, CellError> {
        self.begin(false);
        value.serialize(&mut *self)?;
        if self.trace == self.last_trace {
            return Ok(false);
        }
        self.begin(true);
        value.serialize(&mut *self)?;
        std::mem::swap(&mut self.trace, &mut self.last_trace);
        Ok(self.finish())
    }

    /// Writes a row whose leaves are the last row's, by `cells` (which appends `,` and
    /// the text of each leaf, as [`RowCells::flatten`] would) into [`RowCells::line`]
    /// after the leading cells: no trace, no spans, the shape as it is. The caller knows
    /// that the leaves are the shape's (a typed row writer, [`crate::typed_cells`]); false
    /// when `cells` says they are not, and then the line is to be flattened again.
    pub fn write_typed(&mut self, cells: impl FnOnce(&mut Vec<u8>) -> bool) -> bool {
        self.line.clear();
        self.line.extend_from_slice(&self.leading);
        self.spans.clear();
        cells(&mut self.line)
    }

    /// Whether `cells` writes the leaves of the line just flattened, byte for byte.
    pub fn line_is(&self, cells: impl FnOnce(&mut Vec<u8>) -> bool) -> bool {
        let mut line = Vec::with_capacity(self.line.len());
        line.extend_from_slice(&self.leading);
        cells(&mut line) && line == self.line
    }

    fn begin(&mut self, with_paths: bool) {
        self.line.clear();
        self.line.extend_from_slice(&self.leading);
        self.spans.clear();
        self.leaves = 0;
        self.trace.clear();
        self.with_paths = with_paths;
        self.path.clear();
        self.diverged_at = None;
        self.new_paths.clear();
    }

    /// Ends a row serialised with paths: true when they differ from the shape, which
    /// then becomes them.
    fn finish(&mut self) -> bool {
        let leaves = self.leaves;
        if self.diverged_at.is_none() && leaves != self.shape_segments.len() {
            self.diverged_at = Some(leaves);
        }
        match self.diverged_at {
            None => false,
            Some(at) => {
                self.shape_segments.truncate(at);
                self.shape_segments.append(&mut self.new_paths);
                self.shape.truncate(at);
                self.shape
                    .extend(self.shape_segments[at..].iter().map(|p| dotted(p)));
                true
            }
        }
    }

    /// Writes one leaf: the comma and its text by `text` (and with paths, its path
    /// checked against the shape).
    fn leaf(&mut self, text: impl FnOnce(&mut Vec<u8>)) {
        self.trace.push(TAG_LEAF);
        if self.with_paths {
            let index = self.leaves;
            if self.diverged_at.is_none() && self.shape_segments.get(index) != Some(&self.path) {
                self.diverged_at = Some(index);
            }
            if self.diverged_at.is_some() {
                self.new_paths.push(self.path.clone());
            }
        }
        self.line.push(b',');
        let start = self.line.len();
        text(&mut self.line);
        self.leaves += 1;
        if !self.spans_skipped || self.with_paths {
            self.spans.push((start, self.line.len()));
        }
    }

    /// Goes one step down the path.
    fn enter(&mut self, step: Step<'_>) {
        match step {
            Step::Name(name) => {
                self.trace.push(((name.len() as u64) << 8) | TAG_NAME);
                self.trace.push(name.as_ptr() as u64);
            }
            Step::Index(_) => {}
            Step::Key(key) => {
                self.trace.push(((key.len() as u64) << 8) | TAG_KEY);
                for word in key.as_bytes().chunks(8) {
                    let mut bytes = [0u8; 8];
                    bytes[..word.len()].copy_from_slice(word);
                    self.trace.push(u64::from_le_bytes(bytes));
                }
            }
        }
        if self.with_paths {
            self.path.push(match step {
                Step::Name(name) => Segment::Name(name),
                Step::Index(i) => Segment::Index(i),
                Step::Key(key) => Segment::Key(key.to_string()),
            });
        }
    }

    /// Goes back up the step [`RowCells::enter`] went down.
    fn leave(&mut self) {
        if self.with_paths {
            self.path.pop();
        }
    }

    /// Serialises `value` as the child `step` of the current path.
    fn child<T: Serialize + ?Sized>(&mut self, step: Step<'_>, value: &T) -> Result<(), CellError> {
        self.enter(step);
        let result = value.serialize(&mut *self);
        self.leave();
        result
    }
}

/// `s` as a CSV field into `out`: quoted (quotes doubled) when it holds a comma, a quote,
/// a line break or leading or trailing space (RFC 4180).
pub(crate) fn push_quoted(s: &str, out: &mut Vec<u8>) {
    let needs = s.contains([',', '"', '\r', '\n'])
        || s.starts_with(char::is_whitespace)
        || s.ends_with(char::is_whitespace);
    if needs {
        out.push(b'"');
        for part in s.split('"').enumerate() {
            if part.0 > 0 {
                out.extend_from_slice(b"\"\"");
            }
            out.extend_from_slice(part.1.as_bytes());
        }
        out.push(b'"');
    } else {
        out.extend_from_slice(s.as_bytes());
    }
}

/// A number's text as serde_json writes it (writing into a Vec cannot fail).
macro_rules! number {
    ($self:ident, $method:ident, $v:expr) => {{
        $self.leaf(|out| {
            let _ = CompactFormatter.$method(&mut ShortCopy(out), $v);
        });
        Ok(())
    }};
}

/// Integer leaves, each as serde_json's formatter writes it.
macro_rules! numbers {
    ($($method:ident: $ty:ty => $write:ident),*) => {$(
        fn $method(self, v: $ty) -> Result<(), CellError> {
            number!(self, $write, v)
        }
    )*};
}

/// A writer into a Vec for the short texts of numbers: copies them with fixed-size moves
/// rather than a call to `memcpy`, which at 14 million cells a minute of recording was
/// ≈ 9 % of an export.
pub(crate) struct ShortCopy<'v>(pub &'v mut Vec<u8>);

impl std::io::Write for ShortCopy<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        push_short(self.0, buf);
        Ok(buf.len())
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        push_short(self.0, buf);
        Ok(())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Appends `s` to `out`: 4 to 32 bytes as two overlapping copies of a fixed size (its
/// head and its tail) into a 32-byte array, which is appended whole and cut to the text.
/// The copies are array moves, not `copy_from_slice`, so that they need no call even
/// where the optimiser does not inline (the `demo` profile made each a `memcpy` call).
#[inline]
fn push_short(out: &mut Vec<u8>, s: &[u8]) {
    let n = s.len();
    if !(4..=32).contains(&n) {
        out.extend_from_slice(s);
        return;
    }
    let mut room = [0u8; 32];
    if n >= 16 {
        put::<16>(&mut room, 0, s);
        put::<16>(&mut room, n - 16, &s[n - 16..]);
    } else if n >= 8 {
        put::<8>(&mut room, 0, s);
        put::<8>(&mut room, n - 8, &s[n - 8..]);
    } else {
        put::<4>(&mut room, 0, s);
        put::<4>(&mut room, n - 4, &s[n - 4..]);
    }
    let start = out.len();
    out.extend_from_slice(&room);
    out.truncate(start + n);
}

/// Copies the first `N` bytes of `from` to `room[at..at + N]`, as one array move.
#[inline(always)]
fn put<const N: usize>(room: &mut [u8; 32], at: usize, from: &[u8]) {
    let head: [u8; N] = from[..N].try_into().expect("N bytes");
    let slot: &mut [u8; N] = (&mut room[at..at + N]).try_into().expect("N bytes");
    *slot = head;
}

/// In the row's `Serializer`: the enum variants with data, each its compound (tagged
/// `$tag`) under the variant's name.
macro_rules! open_variants {
    ($($method:ident => $tag:ident),+) => {$(
        fn $method(
            self,
            _: &'static str,
            _: u32,
            variant: &'static str,
            _: usize,
        ) -> Result<Children<'a>, CellError> {
            Ok(Children::new(self, Some(variant), $tag))
        }
    )+};
}

impl<'a> Serializer for &'a mut RowCells {
    type Ok = ();
    type Error = CellError;
    type SerializeSeq = Children<'a>;
    type SerializeTuple = Children<'a>;
    type SerializeTupleStruct = Children<'a>;
    type SerializeTupleVariant = Children<'a>;
    type SerializeMap = Children<'a>;
    type SerializeStruct = Children<'a>;
    type SerializeStructVariant = Children<'a>;

    fn serialize_bool(self, v: bool) -> Result<(), CellError> {
        self.leaf(|out| out.extend_from_slice(if v { b"true" } else { b"false" }));
        Ok(())
    }
    numbers!(
        serialize_i8: i8 => write_i8,
        serialize_i16: i16 => write_i16,
        serialize_i32: i32 => write_i32,
        serialize_i64: i64 => write_i64,
        serialize_i128: i128 => write_i128,
        serialize_u8: u8 => write_u8,
        serialize_u16: u16 => write_u16,
        serialize_u32: u32 => write_u32,
        serialize_u64: u64 => write_u64,
        serialize_u128: u128 => write_u128
    );
    fn serialize_f32(self, v: f32) -> Result<(), CellError> {
        // serde_json writes a non-finite float as null: an empty cell.
        if !v.is_finite() {
            return self.serialize_unit();
        }
        number!(self, write_f32, v)
    }
    fn serialize_f64(self, v: f64) -> Result<(), CellError> {
        if !v.is_finite() {
            return self.serialize_unit();
        }
        number!(self, write_f64, v)
    }
    fn serialize_char(self, v: char) -> Result<(), CellError> {
        self.serialize_str(v.encode_utf8(&mut [0; 4]))
    }
    fn serialize_str(self, v: &str) -> Result<(), CellError> {
        self.leaf(|out| push_quoted(v, out));
        Ok(())
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<(), CellError> {
        // serde_json writes bytes as an array of numbers.
        self.trace.push(TAG_SEQ);
        for (i, b) in v.iter().enumerate() {
            self.child(Step::Index(i), b)?;
        }
        self.trace.push(TAG_END);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), CellError> {
        self.serialize_unit()
    }
    fn serialize_some<T: Serialize + ?Sized>(self, value: &T) -> Result<(), CellError> {
        value.serialize(self)
    }
    fn serialize_unit(self) -> Result<(), CellError> {
        self.leaf(|_| {});
        Ok(())
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<(), CellError> {
        self.serialize_unit()
    }
    serialize_names_and_newtypes!();
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        value: &T,
    ) -> Result<(), CellError> {
        self.trace.push(TAG_VARIANT);
        self.child(Step::Name(variant), value)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Children<'a>, CellError> {
        Ok(Children::new(self, None, TAG_SEQ))
    }
    fn serialize_tuple(self, _: usize) -> Result<Children<'a>, CellError> {
        Ok(Children::new(self, None, TAG_SEQ))
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Children<'a>, CellError> {
        Ok(Children::new(self, None, TAG_SEQ))
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Children<'a>, CellError> {
        Ok(Children::new(self, None, TAG_MAP))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Children<'a>, CellError> {
        Ok(Children::new(self, None, TAG_STRUCT))
    }
    open_variants!(
        serialize_tuple_variant => TAG_SEQ,
        serialize_struct_variant => TAG_STRUCT
    );
}

/// The items of a sequence, the fields of a struct or the entries of a map, each a child
/// of the path (under the variant's name, for an enum's).
pub(crate) struct Children<'a> {
    cells: &'a mut RowCells,
    /// The variant's name was pushed onto the path.
    in_variant: bool,
    index: usize,
    key: String,
}

impl<'a> Children<'a> {
    fn new(cells: &'a mut RowCells, variant: Option<&'static str>, open: u64) -> Self {
        if let Some(name) = variant {
            cells.trace.push(TAG_VARIANT);
            cells.enter(Step::Name(name));
        }
        cells.trace.push(open);
        Self {
            cells,
            in_variant: variant.is_some(),
            index: 0,
            key: String::new(),
        }
    }

    /// An item of a sequence-like compound: a child by its index.
    fn element<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        let index = self.index;
        self.index += 1;
        self.cells.child(Step::Index(index), value)
    }

    fn finish(self) -> Result<(), CellError> {
        self.cells.trace.push(TAG_END);
        if self.in_variant {
            self.cells.leave();
        }
        Ok(())
    }
}

serialize_elements!(Children<'_>, CellError:
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field
);

impl ser::SerializeMap for Children<'_> {
    type Ok = ();
    type Error = CellError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, key: &T) -> Result<(), CellError> {
        self.key.clear();
        key.serialize(KeyText(&mut self.key))
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), CellError> {
        let key = std::mem::take(&mut self.key);
        let result = self.cells.child(Step::Key(&key), value);
        self.key = key;
        result
    }
    fn end(self) -> Result<(), CellError> {
        Children::finish(self)
    }
}

/// The struct-like compounds: each field a child by its name.
macro_rules! fields {
    ($($compound:ident),*) => {$(
        impl ser::$compound for Children<'_> {
            type Ok = ();
            type Error = CellError;
            fn serialize_field<T: Serialize + ?Sized>(
                &mut self,
                key: &'static str,
                value: &T,
            ) -> Result<(), CellError> {
                self.cells.child(Step::Name(key), value)
            }
            fn end(self) -> Result<(), CellError> {
                Children::finish(self)
            }
        }
    )*};
}

fields!(SerializeStruct, SerializeStructVariant);

/// A map key as the text serde_json gives it as an object key: a string as is, a number,
/// a bool or a char as its text.
struct KeyText<'k>(&'k mut String);

impl KeyText<'_> {
    fn text(self, v: impl fmt::Display) -> Result<(), CellError> {
        use std::fmt::Write as _;
        let _ = write!(self.0, "{v}");
        Ok(())
    }
}

/// A key kind that serde_json refuses too.
fn not_a_key() -> CellError {
    CellError("a map key that is not a string, a number, a bool or a char".into())
}

/// Keys written as their text.
macro_rules! text_keys {
    ($($method:ident: $ty:ty),*) => {$(
        fn $method(self, v: $ty) -> Result<(), CellError> {
            self.text(v)
        }
    )*};
}

/// Keys serde_json refuses as well.
macro_rules! refused_keys {
    ($($method:ident($ty:ty) -> $out:ty),*) => {$(
        fn $method(self, _: $ty) -> Result<$out, CellError> {
            Err(not_a_key())
        }
    )*};
}

impl Serializer for KeyText<'_> {
    type Ok = ();
    type Error = CellError;
    type SerializeSeq = Impossible<(), CellError>;
    type SerializeTuple = Impossible<(), CellError>;
    type SerializeTupleStruct = Impossible<(), CellError>;
    type SerializeTupleVariant = Impossible<(), CellError>;
    type SerializeMap = Impossible<(), CellError>;
    type SerializeStruct = Impossible<(), CellError>;
    type SerializeStructVariant = Impossible<(), CellError>;

    text_keys!(
        serialize_bool: bool,
        serialize_i8: i8,
        serialize_i16: i16,
        serialize_i32: i32,
        serialize_i64: i64,
        serialize_u8: u8,
        serialize_u16: u16,
        serialize_u32: u32,
        serialize_u64: u64,
        serialize_char: char
    );
    refused_keys!(
        serialize_f32(f32) -> (),
        serialize_f64(f64) -> (),
        serialize_bytes(&[u8]) -> (),
        serialize_unit_struct(&'static str) -> (),
        serialize_seq(Option<usize>) -> Self::SerializeSeq,
        serialize_tuple(usize) -> Self::SerializeTuple,
        serialize_map(Option<usize>) -> Self::SerializeMap
    );

    fn serialize_str(self, v: &str) -> Result<(), CellError> {
        self.0.push_str(v);
        Ok(())
    }
    fn serialize_none(self) -> Result<(), CellError> {
        Err(not_a_key())
    }
    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<(), CellError> {
        Err(not_a_key())
    }
    fn serialize_unit(self) -> Result<(), CellError> {
        Err(not_a_key())
    }
    serialize_names_and_newtypes!();
    refuse_variants_with_data!(not_a_key());
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, CellError> {
        Err(not_a_key())
    }
    fn serialize_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStruct, CellError> {
        Err(not_a_key())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Serialize;
    use std::collections::BTreeMap;

    #[derive(Serialize)]
    enum Kind {
        Plain,
        Scaled(f64),
        Pair { x: u8, y: Option<u8> },
    }

    #[derive(Serialize)]
    struct Row {
        a_m: f64,
        #[serde(skip_serializing_if = "Option::is_none")]
        bytes: Option<Vec<u8>>,
        kind: Kind,
        tags: BTreeMap<u32, String>,
    }

    fn cells(c: &RowCells) -> Vec<String> {
        c.spans
            .iter()
            .map(|&(s, e)| String::from_utf8(c.line[s..e].to_vec()).unwrap())
            .collect()
    }

    #[test]
    fn short_copies_append_exactly_the_bytes() {
        let text: Vec<u8> = (0..40u8).map(|b| b'a' + b % 26).collect();
        for n in 0..=40 {
            let mut out = b"xy".to_vec();
            push_short(&mut out, &text[..n]);
            assert_eq!(&out[..2], b"xy");
            assert_eq!(&out[2..], &text[..n], "{n}");
        }
    }

    #[test]
    fn paths_follow_the_rows_structure_and_are_rebuilt_only_when_it_changes() {
        let mut c = RowCells::default();
        c.set_leading(|line| line.extend_from_slice(b"7"));
        let row = |a_m, bytes, kind, tags: &[(u32, &str)]| Row {
            a_m,
            bytes,
            kind,
            tags: tags.iter().map(|&(k, v)| (k, v.to_string())).collect(),
        };
        assert!(c
            .flatten(&row(0.1, None, Kind::Plain, &[(3, "a,b")]))
            .unwrap());
        assert_eq!(c.shape, ["a_m", "kind", "tags.3"]);
        assert_eq!(cells(&c), ["0.1", "Plain", "\"a,b\""]);
        assert!(c.line.starts_with(b"7,0.1,"));
        // The same structure: no new shape, whatever the values.
        assert!(!c
            .flatten(&row(f64::NAN, None, Kind::Plain, &[(3, "x")]))
            .unwrap());
        assert_eq!(cells(&c), ["", "Plain", "x"]);
        // An optional field, a variant with data, another key: each a new shape.
        assert!(c
            .flatten(&row(-0.0, Some(vec![1, 2]), Kind::Scaled(2.5), &[(3, "x")]))
            .unwrap());
        assert_eq!(
            c.shape,
            ["a_m", "bytes.0", "bytes.1", "kind.Scaled", "tags.3"]
        );
        assert_eq!(cells(&c), ["-0.0", "1", "2", "2.5", "x"]);
        let pair = Kind::Pair { x: 4, y: None };
        assert!(c.flatten(&row(1e300, None, pair, &[(10, "")])).unwrap());
        assert_eq!(c.shape, ["a_m", "kind.Pair.x", "kind.Pair.y", "tags.10"]);
        assert_eq!(cells(&c), ["1e+300", "4", "", ""]);
        // A different structure with the same paths (a unit variant's name against a
        // string of the same text) keeps the shape.
        #[derive(Serialize)]
        struct Same {
            a_m: f64,
            kind: &'static str,
            tags: BTreeMap<u32, String>,
        }
        c.flatten(&row(1.0, None, Kind::Plain, &[(3, "x")]))
            .unwrap();
        let same = Same {
            a_m: 2.0,
            kind: "Plain",
            tags: [(3, "y".to_string())].into_iter().collect(),
        };
        assert!(!c.flatten(&same).unwrap());
        assert_eq!(cells(&c), ["2.0", "Plain", "y"]);
    }
}
