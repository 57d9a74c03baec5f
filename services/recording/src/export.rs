//! [`export_csv`]: one CSV table per topic.

use crate::reader::Recording;
use crate::RecordingError;
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::collections::HashMap;
use std::fmt;
use std::io::Write;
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

/// Writes one CSV file per topic that has messages into `dir` (created if missing),
/// named by [`table_file_name`]: the columns [`LEADING_COLUMNS`], then the JSON record
/// flattened with dotted paths in the record's field order (`state.wheel_heave_m.3`,
/// `applied_current_a.right_1`); a field that only some records have (e.g. a command's
/// `law_name_bytes`) gets its column where it first appears and is empty elsewhere.
///
/// Cells: numbers as the JSON has them (shortest round-trip text, so they parse back to
/// the same f64), `NaN`/`inf`/`-inf` as such, `true`/`false`, null empty, strings quoted
/// per RFC 4180 when they hold a comma, a quote, a line break or leading or trailing
/// space. Lines end with CRLF, as RFC 4180 says. A damaged recording exports what was
/// read.
pub fn export_csv(rec: &Recording, dir: &Path) -> Result<Vec<ExportedTable>, RecordingError> {
    std::fs::create_dir_all(dir).map_err(|source| RecordingError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    // Topics in the order of their channels, then any others in order of appearance.
    let mut topics: Vec<&str> = rec.channels.iter().map(|c| c.topic.as_str()).collect();
    for m in &rec.messages {
        if !topics.contains(&m.topic.as_str()) {
            topics.push(&m.topic);
        }
    }
    let mut tables = Vec::new();
    for topic in topics {
        let mut rows: Vec<Vec<(String, Cell)>> = Vec::new();
        let mut columns = Columns::default();
        let mut meta = Vec::new();
        for m in rec.messages_on(topic) {
            let text =
                crate::encoding::record_json_text(&m.message_encoding, &m.schema_name, &m.data)
                    .map_err(|e| RecordingError::encoding(topic, e))?;
            let value: Ordered =
                serde_json::from_slice(&text).map_err(|e| RecordingError::json(topic, e))?;
            let mut cells = Vec::new();
            flatten(&value, &mut String::new(), &mut cells);
            columns.add(cells.iter().map(|(path, _)| path.as_str()));
            rows.push(cells);
            meta.push((m.log_time_ns, m.publish_time_ns, m.sequence));
        }
        if rows.is_empty() {
            continue;
        }
        let path = dir.join(table_file_name(topic));
        let io = |source| RecordingError::Io {
            path: path.clone(),
            source,
        };
        let mut out = std::io::BufWriter::new(std::fs::File::create(&path).map_err(io)?);
        let names: Vec<String> = LEADING_COLUMNS
            .iter()
            .map(|s| s.to_string())
            .chain(columns.names.iter().cloned())
            .collect();
        let header: Vec<String> = names.iter().map(|n| quoted(n)).collect();
        write!(out, "{}\r\n", header.join(",")).map_err(io)?;
        let mut line = String::new();
        for (cells, (log, publish, sequence)) in rows.iter().zip(&meta) {
            let mut by_column: Vec<Option<&Cell>> = vec![None; columns.names.len()];
            for (name, cell) in cells {
                by_column[columns.index[name]] = Some(cell);
            }
            line.clear();
            line.push_str(&format!("{log},{publish},{sequence}"));
            for cell in by_column {
                line.push(',');
                if let Some(cell) = cell {
                    cell.write(&mut line);
                }
            }
            line.push_str("\r\n");
            out.write_all(line.as_bytes()).map_err(io)?;
        }
        out.flush().map_err(io)?;
        tables.push(ExportedTable {
            topic: topic.to_string(),
            path: path.clone(),
            rows: rows.len(),
            columns: names,
        });
    }
    Ok(tables)
}

/// Column names in first-seen order; a new name goes right after the name that came
/// before it in the row that brought it.
#[derive(Default)]
struct Columns {
    names: Vec<String>,
    index: HashMap<String, usize>,
}

impl Columns {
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

/// A CSV cell.
#[derive(Clone)]
enum Cell {
    Null,
    Bool(bool),
    Number(serde_json::Number),
    String(String),
}

impl Cell {
    fn write(&self, out: &mut String) {
        match self {
            Cell::Null => {}
            Cell::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
            Cell::Number(n) => out.push_str(&n.to_string()),
            Cell::String(s) => out.push_str(&quoted(s)),
        }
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

fn flatten(value: &Ordered, path: &mut String, out: &mut Vec<(String, Cell)>) {
    let child = |key: &str, v: &Ordered, path: &mut String, out: &mut Vec<(String, Cell)>| {
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(key);
        flatten(v, path, out);
        path.truncate(len);
    };
    match value {
        Ordered::Object(entries) => {
            for (k, v) in entries {
                child(k, v, path, out);
            }
        }
        Ordered::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                child(&i.to_string(), v, path, out);
            }
        }
        Ordered::Null => out.push((path.clone(), Cell::Null)),
        Ordered::Bool(b) => out.push((path.clone(), Cell::Bool(*b))),
        Ordered::Number(n) => out.push((path.clone(), Cell::Number(n.clone()))),
        Ordered::String(s) => out.push((path.clone(), Cell::String(s.clone()))),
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
        c.add(["a", "b", "d"].into_iter());
        c.add(["a", "b", "c", "d"].into_iter());
        c.add(["x", "a"].into_iter());
        assert_eq!(c.names, ["x", "a", "b", "c", "d"]);
        assert_eq!(c.index["d"], 4);
    }
}
