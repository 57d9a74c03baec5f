//! [`export_csv`]: one CSV table per topic, from a [`RecordingStream`].
//!
//! One pass over the file, in bounded memory: a CSV's columns are known only once every
//! row of its topic was seen (a field that only some records have gets its column where
//! it first appears), so each row is spooled, with its cells keyed by column, to a
//! hidden file beside the table (`.<table>.spool`) and the table is written from it at
//! the end, then the spool removed. A record that does not decode (malformed JSON, a
//! field its type does not have, a wrong type) is skipped and reported in the
//! [`ReadReport`], with its topic, tick and chunk; a damaged part of the file is reported
//! there too; every other record is exported.

use crate::known_records::checked_json;
use crate::report::ReadReport;
use crate::stream::{RecordingStream, StreamItem};
use crate::RecordingError;
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::collections::HashMap;
use std::fmt;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// One CSV table written by [`export_csv`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportedTable {
    /// The topic it holds.
    pub topic: String,
    /// The file.
    pub path: PathBuf,
    /// Data rows (the header line not counted).
    pub rows: usize,
    /// Column names, in order.
    pub columns: Vec<String>,
}

/// What [`export_csv`] wrote, and what it could not.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsvExport {
    /// The tables, in the order of their channels.
    pub tables: Vec<ExportedTable>,
    /// The damages of the file and the records skipped.
    pub report: ReadReport,
}

/// The columns every table starts with: the MCAP message's own fields, prefixed `mcap.` so
/// that they never clash with a record's (an event has a `sequence` of its own).
pub const LEADING_COLUMNS: [&str; 3] =
    ["mcap.log_time_ns", "mcap.publish_time_ns", "mcap.sequence"];

/// The file name of `topic`'s table: the topic without its leading `/`, `/` → `_`, any
/// other character outside `[A-Za-z0-9_.-]` → `_`, then `.csv` ("/events/laws" →
/// "events_laws.csv").
pub fn table_file_name(topic: &str) -> String {
    let name: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{}.csv", if name.is_empty() { "root" } else { &name })
}

/// One topic's table while the stream is read.
struct Table {
    topic: String,
    schema_name: String,
    columns: Columns,
    /// The leaf paths of the last row, and their column ids.
    shape: Vec<String>,
    ids: Vec<u32>,
    spool: Option<(PathBuf, BufWriter<File>)>,
    rows: usize,
}

/// Writes one CSV file per topic that has messages into `dir` (created if missing),
/// named by [`table_file_name`]: the columns [`LEADING_COLUMNS`], then the JSON record
/// flattened with dotted paths in the record's field order (`state.wheel_heave_m.3`,
/// `applied_current_a.right_1`); a field that only some records have (e.g. a command's
/// `law_name_bytes`) gets its column where it first appears and is empty elsewhere.
///
/// Cells: numbers as the JSON has them (shortest round-trip text, so they parse back to
/// the same f64), `NaN`/`inf`/`-inf` as such, `true`/`false`, null empty, strings quoted
/// per RFC 4180 when they hold a comma, a quote, a line break or leading or trailing
/// space. Lines end with CRLF, as RFC 4180 says.
///
/// A damaged recording exports everything that reads; a record of one of this crate's
/// schemas that does not decode as its type is skipped; both are in
/// [`CsvExport::report`]. Fails only when a file cannot be written or the recording can
/// no longer be read.
pub fn export_csv(stream: &mut RecordingStream, dir: &Path) -> Result<CsvExport, RecordingError> {
    let io_at = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RecordingError::Io {
            path: path.clone(),
            source,
        }
    };
    std::fs::create_dir_all(dir).map_err(io_at(dir))?;
    let mut tables: Vec<Table> = Vec::new();
    let mut by_topic: HashMap<String, usize> = HashMap::new();
    let mut report = ReadReport::default();
    let mut row = Vec::new();
    let mut path = String::new();
    let mut texts = String::new();
    let mut ends: Vec<usize> = Vec::new();
    let mut pending: Vec<String> = Vec::new();
    let result = (|| -> Result<(), RecordingError> {
        while let Some(item) = stream.next_item()? {
            let m = match item {
                StreamItem::Damage(d) => {
                    report.damage(d);
                    continue;
                }
                StreamItem::Metadata { .. } => continue,
                StreamItem::Channel(c) => {
                    if !by_topic.contains_key(&c.topic) {
                        by_topic.insert(c.topic.clone(), tables.len());
                        tables.push(Table::new(c.topic, c.schema_name));
                    }
                    continue;
                }
                StreamItem::Message(m) => m,
            };
            let index = *by_topic.entry(m.topic.clone()).or_insert_with(|| {
                tables.push(Table::new(m.topic.clone(), String::new()));
                tables.len() - 1
            });
            let table = &mut tables[index];
            let value = checked_json(&table.schema_name, &m).and_then(|json| {
                serde_json::from_slice::<Ordered>(&json).map_err(|e| e.to_string())
            });
            let value = match value {
                Ok(v) => v,
                Err(reason) => {
                    report.skip(&m, format!("the record does not decode: {reason}"));
                    continue;
                }
            };
            // The row's leaves: their text into `texts`, and their paths checked
            // against the table's last shape (a topic's rows nearly always have the
            // same fields, so the column ids are looked up only when they change).
            texts.clear();
            ends.clear();
            let mut leaf = 0usize;
            let mut same_shape = true;
            walk_leaves(&value, &mut path, &mut |path: &str, v: &Ordered| {
                if !(same_shape && table.shape.get(leaf).is_some_and(|p| p == path)) {
                    if same_shape {
                        same_shape = false;
                        pending.clear();
                        pending.extend(table.shape[..leaf].iter().cloned());
                    }
                    pending.push(path.to_string());
                }
                write_leaf(v, &mut texts);
                ends.push(texts.len());
                leaf += 1;
            });
            if same_shape && leaf != table.shape.len() {
                same_shape = false;
                pending.clear();
                pending.extend(table.shape[..leaf].iter().cloned());
            }
            if !same_shape {
                table.ids = pending.iter().map(|p| table.columns.id(p)).collect();
                table.columns.add(pending.iter().map(String::as_str));
                std::mem::swap(&mut table.shape, &mut pending);
            }
            row.clear();
            row.extend_from_slice(&m.log_time_ns.to_le_bytes());
            row.extend_from_slice(&m.publish_time_ns.to_le_bytes());
            row.extend_from_slice(&m.sequence.to_le_bytes());
            row.extend_from_slice(&(leaf as u32).to_le_bytes());
            let mut start = 0;
            for (&id, &end) in table.ids.iter().zip(&ends) {
                row.extend_from_slice(&id.to_le_bytes());
                row.extend_from_slice(&((end - start) as u32).to_le_bytes());
                row.extend_from_slice(&texts.as_bytes()[start..end]);
                start = end;
            }
            if table.spool.is_none() {
                let path = dir.join(format!(".{}.spool", table_file_name(&table.topic)));
                let file = File::options()
                    .read(true)
                    .write(true)
                    .create(true)
                    .truncate(true)
                    .open(&path)
                    .map_err(io_at(&path))?;
                table.spool = Some((path, BufWriter::with_capacity(64 * 1024, file)));
            }
            let (path, spool) = table.spool.as_mut().expect("created above");
            spool.write_all(&row).map_err(io_at(path))?;
            table.rows += 1;
            report.messages_used += 1;
        }
        Ok(())
    })();
    let mut exported = Vec::new();
    let mut failure = result.err();
    for table in tables {
        let Some((spool_path, spool)) = table.spool else {
            continue;
        };
        if failure.is_none() {
            match write_table(dir, &table.topic, &table.columns, table.rows, spool) {
                Ok(t) => exported.push(t),
                Err(e) => failure = Some(e),
            }
        }
        let _ = std::fs::remove_file(&spool_path);
    }
    match failure {
        Some(e) => Err(e),
        None => Ok(CsvExport {
            tables: exported,
            report,
        }),
    }
}

impl Table {
    fn new(topic: String, schema_name: String) -> Self {
        Self {
            topic,
            schema_name,
            columns: Columns::default(),
            shape: Vec::new(),
            ids: Vec::new(),
            spool: None,
            rows: 0,
        }
    }
}

/// Writes `topic`'s table from its spool.
fn write_table(
    dir: &Path,
    topic: &str,
    columns: &Columns,
    rows: usize,
    spool: BufWriter<File>,
) -> Result<ExportedTable, RecordingError> {
    let path = dir.join(table_file_name(topic));
    let io = |source| RecordingError::Io {
        path: path.clone(),
        source,
    };
    let spool = spool.into_inner().map_err(|e| io(e.into_error()))?;
    let mut spool = BufReader::with_capacity(64 * 1024, spool);
    std::io::Seek::rewind(&mut spool).map_err(io)?;
    let mut out = BufWriter::new(File::create(&path).map_err(io)?);
    let names: Vec<String> = LEADING_COLUMNS
        .iter()
        .map(|s| s.to_string())
        .chain(columns.names.iter().cloned())
        .collect();
    let header: Vec<String> = names.iter().map(|n| quoted(n)).collect();
    write!(out, "{}\r\n", header.join(",")).map_err(io)?;
    // Column id → position.
    let mut position = vec![0usize; columns.names.len()];
    for (name, &id) in &columns.ids {
        position[id as usize] = columns.index[name];
    }
    let mut line = String::new();
    let mut by_column: Vec<Option<(usize, usize)>> = vec![None; columns.names.len()];
    let mut texts = Vec::new();
    for _ in 0..rows {
        let mut fixed = [0u8; 8 + 8 + 4 + 4];
        spool.read_exact(&mut fixed).map_err(io)?;
        let u64_at = |i: usize| u64::from_le_bytes(fixed[i..i + 8].try_into().expect("8 bytes"));
        let u32_at = |i: usize| u32::from_le_bytes(fixed[i..i + 4].try_into().expect("4 bytes"));
        let (log, publish, sequence, count) = (u64_at(0), u64_at(8), u32_at(16), u32_at(20));
        by_column.fill(None);
        texts.clear();
        for _ in 0..count {
            let mut cell = [0u8; 8];
            spool.read_exact(&mut cell).map_err(io)?;
            let id = u32::from_le_bytes(cell[..4].try_into().expect("4 bytes"));
            let len = u32::from_le_bytes(cell[4..].try_into().expect("4 bytes")) as usize;
            let start = texts.len();
            texts.resize(start + len, 0);
            spool.read_exact(&mut texts[start..]).map_err(io)?;
            by_column[position[id as usize]] = Some((start, len));
        }
        line.clear();
        {
            use std::fmt::Write as _;
            let _ = write!(line, "{log},{publish},{sequence}");
        }
        for cell in &by_column {
            line.push(',');
            if let Some((start, len)) = *cell {
                line.push_str(
                    std::str::from_utf8(&texts[start..start + len]).expect("cells are text"),
                );
            }
        }
        line.push_str("\r\n");
        out.write_all(line.as_bytes()).map_err(io)?;
    }
    out.flush().map_err(io)?;
    Ok(ExportedTable {
        topic: topic.to_string(),
        path: path.clone(),
        rows,
        columns: names,
    })
}

/// Column names in first-seen order; a new name goes right after the name that came
/// before it in the row that brought it. Each name also has an id that never changes
/// (the order it was first seen in), for the spooled rows.
#[derive(Default)]
struct Columns {
    names: Vec<String>,
    index: HashMap<String, usize>,
    ids: HashMap<String, u32>,
}

impl Columns {
    /// The id of `name` (a new one if it is new; [`Columns::add`] then places it).
    fn id(&mut self, name: &str) -> u32 {
        if let Some(&id) = self.ids.get(name) {
            return id;
        }
        let id = self.ids.len() as u32;
        self.ids.insert(name.to_string(), id);
        id
    }

    fn add<'a>(&mut self, row: impl Iterator<Item = &'a str>) {
        let mut after: Option<usize> = None;
        for name in row {
            match self.index.get(name) {
                Some(&i) => after = Some(i),
                None => {
                    let at = after.map_or(0, |i| i + 1);
                    self.names.insert(at, name.to_string());
                    // Reindex (rare: only when a row brings a new field).
                    for (i, n) in self.names.iter().enumerate().skip(at) {
                        self.index.insert(n.clone(), i);
                    }
                    after = Some(at);
                }
            }
        }
    }
}

/// A JSON value that keeps its object's keys in their text order.
enum Ordered {
    Null,
    Bool(bool),
    Number(serde_json::Number),
    String(String),
    Array(Vec<Ordered>),
    Object(Vec<(String, Ordered)>),
}

struct OrderedVisitor;

impl<'de> Visitor<'de> for OrderedVisitor {
    type Value = Ordered;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_unit<E>(self) -> Result<Ordered, E> {
        Ok(Ordered::Null)
    }
    fn visit_none<E>(self) -> Result<Ordered, E> {
        Ok(Ordered::Null)
    }
    fn visit_bool<E>(self, v: bool) -> Result<Ordered, E> {
        Ok(Ordered::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Ordered, E> {
        Ok(Ordered::Number(v.into()))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Ordered, E> {
        Ok(Ordered::Number(v.into()))
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Ordered, E> {
        serde_json::Number::from_f64(v)
            .map(Ordered::Number)
            .ok_or_else(|| E::custom("a non-finite number"))
    }
    fn visit_str<E>(self, v: &str) -> Result<Ordered, E> {
        Ok(Ordered::String(v.to_string()))
    }
    fn visit_string<E>(self, v: String) -> Result<Ordered, E> {
        Ok(Ordered::String(v))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Ordered, A::Error> {
        let mut items = Vec::new();
        while let Some(item) = seq.next_element()? {
            items.push(item);
        }
        Ok(Ordered::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered, A::Error> {
        let mut entries = Vec::new();
        while let Some((k, v)) = map.next_entry::<String, Ordered>()? {
            entries.push((k, v));
        }
        Ok(Ordered::Object(entries))
    }
}

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(OrderedVisitor)
    }
}

/// Appends the CSV text of the leaf `value`: nothing for null, `true`/`false`, a number
/// as the JSON has it, a string [`quoted`].
fn write_leaf(value: &Ordered, out: &mut String) {
    use std::fmt::Write as _;
    match value {
        Ordered::Null => {}
        Ordered::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Ordered::Number(n) => {
            let _ = write!(out, "{n}");
        }
        Ordered::String(s) => out.push_str(&quoted(s)),
        Ordered::Object(_) | Ordered::Array(_) => {}
    }
}

/// `s` as a CSV field: quoted (quotes doubled) when it holds a comma, a quote, a line
/// break or leading or trailing space.
fn quoted(s: &str) -> String {
    let needs = s.contains([',', '"', '\r', '\n'])
        || s.starts_with(char::is_whitespace)
        || s.ends_with(char::is_whitespace);
    if needs {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Calls `visit` with each leaf of `value` in order and its dotted path (`path` is the
/// path so far, restored on return).
fn walk_leaves(value: &Ordered, path: &mut String, visit: &mut impl FnMut(&str, &Ordered)) {
    let mut child = |key: &dyn fmt::Display, v: &Ordered, path: &mut String| {
        use std::fmt::Write as _;
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        let _ = write!(path, "{key}");
        walk_leaves(v, path, visit);
        path.truncate(len);
    };
    match value {
        Ordered::Object(entries) => {
            for (k, v) in entries {
                child(k, v, path);
            }
        }
        Ordered::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                child(&i, v, path);
            }
        }
        leaf => visit(path, leaf),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_quotes() {
        assert_eq!(table_file_name("/events/laws"), "events_laws.csv");
        assert_eq!(table_file_name("/measurement"), "measurement.csv");
        assert_eq!(quoted("a,b"), "\"a,b\"");
        assert_eq!(quoted("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(quoted("plain"), "plain");
    }

    #[test]
    fn a_new_field_goes_after_the_one_before_it() {
        let mut c = Columns::default();
        for row in [&["a", "b", "d"][..], &["a", "b", "c", "d"], &["x", "a"]] {
            for name in row {
                c.id(name);
            }
            c.add(row.iter().copied());
        }
        assert_eq!(c.names, ["x", "a", "b", "c", "d"]);
        assert_eq!(c.index["d"], 4);
        // Ids keep the order names were first seen in.
        assert_eq!(
            (c.ids["a"], c.ids["d"], c.ids["c"], c.ids["x"]),
            (0, 2, 3, 4)
        );
    }
}
