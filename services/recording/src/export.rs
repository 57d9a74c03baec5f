//! [`export_csv`]: one CSV table per topic, from a [`RecordingStream`].
//!
//! One pass over the file, in bounded memory, each record flattened straight into its
//! table's line ([`RowCells`]), or written there by its type's typed row writer for the
//! per-tick records ([`TypedRows`]: the same bytes without serde's walk), and the line
//! written. A CSV's columns are known only once
//! every row of its topic was seen (a field that only some records have gets its column
//! where it first appears), so a table is written under the columns known so far, into a
//! hidden `.<table>.part` beside it; in the rare case that a later row brings a new
//! column, the table is rewritten once at the end with every row under the final
//! columns. Each table is renamed into place only when the whole export succeeded. A
//! record that does not decode (malformed JSON, a field its type does not have, a wrong
//! type) is skipped and reported in the [`ReadReport`], with its topic, tick and chunk; a
//! damaged part of the file is reported there too; every other record is exported.

use crate::report::ReadReport;
use crate::row_cells::{push_quoted, RowCells};
use crate::stream::{RecordingStream, StreamItem};
use crate::typed_rows::TypedRows;
use crate::write_behind::WriteBehind;
use crate::RecordingError;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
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
    columns: Columns,
    /// The line being built and the leaf paths of the last row.
    cells: RowCells,
    /// Whether a row is written by its record type's typed writer or flattened.
    typed: TypedRows,
    /// The column of each leaf of `cells.shape`, in `columns` as they are now.
    positions: Vec<usize>,
    /// `positions` is 0, 1, … and covers every column: the line is written as built.
    in_order: bool,
    /// Where each leaf's text goes when not `in_order` (by column).
    by_column: Vec<Option<(usize, usize)>>,
    out: Option<TableFile>,
    rows: usize,
}

/// A table's file while it is written.
struct TableFile {
    part: PathBuf,
    file: BufWriter<WriteBehind>,
    /// Bytes written so far.
    bytes: u64,
    /// Each run of rows written under one column list: the byte where it starts, and the
    /// columns (the header's for the first).
    epochs: Vec<(u64, Vec<String>)>,
}

/// Writes one CSV file per topic that has messages into `dir` (created if missing),
/// named by [`table_file_name`]: the columns [`LEADING_COLUMNS`], then the record
/// flattened with dotted paths in the record's field order (`state.wheel_heave_m.3`,
/// `applied_current_a.right_1`), the paths its JSON text has; a field that only some
/// records have (e.g. a command's `law_name_bytes`) gets its column where it first
/// appears and is empty elsewhere.
///
/// Cells: numbers as the JSON encoding writes them (shortest round-trip text, so they
/// parse back to the same f64), `NaN`/`inf`/`-inf` as such, `true`/`false`, null empty,
/// strings quoted per RFC 4180 when they hold a comma, a quote, a line break or leading
/// or trailing space. Lines end with CRLF, as RFC 4180 says.
///
/// A damaged recording exports everything that reads; a record of one of this crate's
/// schemas that does not decode as its type is skipped; both are in
/// [`CsvExport::report`]. Fails only when a file cannot be written or the recording can
/// no longer be read; then no table is left (an earlier export's files stay as they
/// were).
pub fn export_csv(stream: &mut RecordingStream, dir: &Path) -> Result<CsvExport, RecordingError> {
    export_tables(stream, dir, false)
}

/// [`export_csv`]; with `generic_only`, every row flattened by serde as before the typed
/// row writers (the same bytes: the tests compare the two).
fn export_tables(
    stream: &mut RecordingStream,
    dir: &Path,
    generic_only: bool,
) -> Result<CsvExport, RecordingError> {
    std::fs::create_dir_all(dir).map_err(io_at(dir))?;
    let mut tables: Vec<Table> = Vec::new();
    let mut by_topic: HashMap<String, usize> = HashMap::new();
    let mut report = ReadReport::default();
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
                        tables.push(Table::new(c.topic, generic_only));
                    }
                    continue;
                }
                StreamItem::Message(m) => m,
            };
            let index = match by_topic.get(&m.topic) {
                Some(&i) => i,
                None => {
                    by_topic.insert(m.topic.clone(), tables.len());
                    tables.push(Table::new(m.topic.clone(), generic_only));
                    tables.len() - 1
                }
            };
            let table = &mut tables[index];
            table.cells.set_leading(|line| {
                // Integers as serde_json writes them, like every other number.
                use serde_json::ser::{CompactFormatter, Formatter};
                let _ = CompactFormatter.write_u64(line, m.log_time_ns);
                line.push(b',');
                let _ = CompactFormatter.write_u64(line, m.publish_time_ns);
                line.push(b',');
                let _ = CompactFormatter.write_u32(line, m.sequence);
            });
            match table.typed.flatten(&m, &mut table.cells, table.in_order) {
                Ok(true) => table.reshape(),
                Ok(false) => {}
                Err(reason) => {
                    report.skip(&m, format!("the record does not decode: {reason}"));
                    continue;
                }
            }
            table.write_row(dir)?;
            report.messages_used += 1;
        }
        Ok(())
    })();
    let mut exported = Vec::new();
    let mut failure = result.err();
    for table in tables {
        let Some(out) = table.out else {
            continue;
        };
        let part = out.part.clone();
        if failure.is_none() {
            let columns = table.columns.names;
            match finish_table(dir, &table.topic, columns, table.rows, out) {
                Ok(t) => exported.push(t),
                Err(e) => failure = Some(e),
            }
        }
        let _ = std::fs::remove_file(&part);
    }
    match failure {
        Some(e) => {
            for t in &exported {
                let _ = std::fs::remove_file(&t.path);
            }
            Err(e)
        }
        None => Ok(CsvExport {
            tables: exported,
            report,
        }),
    }
}

/// The error of an I/O failure on `path`.
fn io_at(path: &Path) -> impl Fn(std::io::Error) -> RecordingError {
    let path = path.to_path_buf();
    move |source| RecordingError::Io {
        path: path.clone(),
        source,
    }
}

impl Table {
    fn new(topic: String, generic_only: bool) -> Self {
        Self {
            topic,
            columns: Columns::default(),
            cells: RowCells::default(),
            typed: TypedRows::new(generic_only),
            positions: Vec::new(),
            in_order: false,
            by_column: Vec::new(),
            out: None,
            rows: 0,
        }
    }

    /// The last row's leaves differ from the row's before: places new columns, and the
    /// rows from here on are a new epoch if the columns changed.
    fn reshape(&mut self) {
        let before = self.columns.names.len();
        self.columns
            .add(self.cells.shape.iter().map(String::as_str));
        if self.columns.names.len() != before {
            if let Some(out) = &mut self.out {
                out.epochs.push((out.bytes, self.columns.names.clone()));
            }
        }
        self.positions.clear();
        self.positions
            .extend(self.cells.shape.iter().map(|p| self.columns.index[p]));
        self.in_order = self.positions.len() == self.columns.names.len()
            && self.positions.iter().enumerate().all(|(i, &p)| i == p);
        self.cells.spans_skipped = self.in_order;
        self.by_column.clear();
        self.by_column.resize(self.columns.names.len(), None);
    }

    /// Writes the row in `cells` (creating the file with the columns known now, for its
    /// first).
    fn write_row(&mut self, dir: &Path) -> Result<(), RecordingError> {
        if self.out.is_none() {
            let part = dir.join(format!(".{}.part", table_file_name(&self.topic)));
            let file = File::create(&part).map_err(io_at(&part))?;
            let mut file = BufWriter::with_capacity(256 * 1024, WriteBehind::new(file));
            let header = header_line(&self.columns.names);
            file.write_all(&header).map_err(io_at(&part))?;
            self.out = Some(TableFile {
                part,
                file,
                bytes: header.len() as u64,
                epochs: vec![(header.len() as u64, self.columns.names.clone())],
            });
        }
        let out = self.out.as_mut().expect("created above");
        let cells = &mut self.cells;
        let line: &[u8] = if self.in_order {
            cells.line.extend_from_slice(b"\r\n");
            &cells.line
        } else {
            // Cells by column, then the line rebuilt after the leading cells.
            self.by_column.fill(None);
            for (&position, &span) in self.positions.iter().zip(&cells.spans) {
                self.by_column[position] = Some(span);
            }
            let leading = cells.spans.first().map_or(cells.line.len(), |s| s.0 - 1);
            let mut line = cells.line[..leading].to_vec();
            for cell in &self.by_column {
                line.push(b',');
                if let Some((start, end)) = *cell {
                    line.extend_from_slice(&cells.line[start..end]);
                }
            }
            line.extend_from_slice(b"\r\n");
            cells.line = line;
            &cells.line
        };
        out.file.write_all(line).map_err(io_at(&out.part))?;
        out.bytes += line.len() as u64;
        self.rows += 1;
        Ok(())
    }
}

/// The header line of `columns` (after [`LEADING_COLUMNS`]).
fn header_line(columns: &[String]) -> Vec<u8> {
    let mut line = Vec::new();
    for (i, name) in LEADING_COLUMNS
        .iter()
        .copied()
        .chain(columns.iter().map(String::as_str))
        .enumerate()
    {
        if i > 0 {
            line.push(b',');
        }
        push_quoted(name, &mut line);
    }
    line.extend_from_slice(b"\r\n");
    line
}

/// Puts `topic`'s table in place: its part file renamed when every row was written under
/// the final columns, else every row rewritten under them first.
fn finish_table(
    dir: &Path,
    topic: &str,
    columns: Vec<String>,
    rows: usize,
    out: TableFile,
) -> Result<ExportedTable, RecordingError> {
    let path = dir.join(table_file_name(topic));
    let part = out.part.clone();
    out.file
        .into_inner()
        .map_err(|e| io_at(&part)(e.into_error()))?;
    if out.epochs.len() > 1 {
        rewrite_under(&columns, &part, &out.epochs).map_err(io_at(&part))?;
    }
    std::fs::rename(&part, &path).map_err(io_at(&path))?;
    Ok(ExportedTable {
        topic: topic.to_string(),
        path,
        rows,
        columns: LEADING_COLUMNS
            .iter()
            .map(|s| s.to_string())
            .chain(columns)
            .collect(),
    })
}

/// Rewrites the table in `part`, whose rows were written in `epochs` under changing
/// columns, with every row under `columns` (which hold every epoch's).
fn rewrite_under(
    columns: &[String],
    part: &Path,
    epochs: &[(u64, Vec<String>)],
) -> std::io::Result<()> {
    let index: HashMap<&str, usize> = columns
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect();
    let rewritten = part.with_extension("rewrite");
    let mut input = BufReader::with_capacity(256 * 1024, File::open(part)?);
    let mut output =
        BufWriter::with_capacity(256 * 1024, WriteBehind::new(File::create(&rewritten)?));
    output.write_all(&header_line(columns))?;
    let mut skip_header = Vec::new();
    input.read_until(b'\n', &mut skip_header)?;
    let mut at = epochs[0].0;
    let mut line = Vec::new();
    let mut cells = Vec::new();
    let mut by_column: Vec<Option<(usize, usize)>> = vec![None; columns.len()];
    for (e, (_, epoch_columns)) in epochs.iter().enumerate() {
        let end = epochs.get(e + 1).map_or(u64::MAX, |next| next.0);
        let to_final: Vec<usize> = epoch_columns.iter().map(|c| index[c.as_str()]).collect();
        while at < end {
            line.clear();
            let n = read_csv_record(&mut input, &mut line)?;
            if n == 0 {
                break;
            }
            at += n as u64;
            split_cells(&line, &mut cells);
            by_column.fill(None);
            for (k, &span) in cells.iter().enumerate().skip(LEADING_COLUMNS.len()) {
                by_column[to_final[k - LEADING_COLUMNS.len()]] = Some(span);
            }
            for (k, &(start, stop)) in cells.iter().take(LEADING_COLUMNS.len()).enumerate() {
                if k > 0 {
                    output.write_all(b",")?;
                }
                output.write_all(&line[start..stop])?;
            }
            for cell in &by_column {
                output.write_all(b",")?;
                if let Some((start, stop)) = *cell {
                    output.write_all(&line[start..stop])?;
                }
            }
            output.write_all(b"\r\n")?;
        }
    }
    output.into_inner().map_err(|e| e.into_error())?;
    std::fs::rename(&rewritten, part)
}

/// Reads one CSV record (its line break included; a quoted cell may hold line breaks)
/// into `line`; the bytes read, 0 at the end.
fn read_csv_record(input: &mut impl BufRead, line: &mut Vec<u8>) -> std::io::Result<usize> {
    let mut read = 0;
    loop {
        let n = input.read_until(b'\n', line)?;
        read += n;
        // Quotes pair up outside a cell's text: an odd count means a cell goes on.
        if n == 0 || line.iter().filter(|&&b| b == b'"').count() % 2 == 0 {
            return Ok(read);
        }
    }
}

/// The spans of the cells of one record (its line break left out), each as written
/// (quotes kept).
fn split_cells(line: &[u8], cells: &mut Vec<(usize, usize)>) {
    cells.clear();
    let end = line.len() - line.ends_with(b"\r\n") as usize * 2;
    let mut start = 0;
    let mut quoted = false;
    for (i, &b) in line[..end].iter().enumerate() {
        match b {
            b'"' => quoted = !quoted,
            b',' if !quoted => {
                cells.push((start, i));
                start = i + 1;
            }
            _ => {}
        }
    }
    cells.push((start, end));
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

#[cfg(test)]
mod tests {
    use super::*;

    fn quoted(s: &str) -> String {
        let mut out = Vec::new();
        push_quoted(s, &mut out);
        String::from_utf8(out).unwrap()
    }

    #[test]
    fn names_and_quotes() {
        assert_eq!(table_file_name("/events/laws"), "events_laws.csv");
        assert_eq!(table_file_name("/measurement"), "measurement.csv");
        assert_eq!(quoted("a,b"), "\"a,b\"");
        assert_eq!(quoted("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(quoted(" x"), "\" x\"");
        assert_eq!(quoted("plain"), "plain");
    }

    #[test]
    fn a_new_field_goes_after_the_one_before_it() {
        let mut c = Columns::default();
        for row in [&["a", "b", "d"][..], &["a", "b", "c", "d"], &["x", "a"]] {
            c.add(row.iter().copied());
        }
        assert_eq!(c.names, ["x", "a", "b", "c", "d"]);
        assert_eq!(c.index["d"], 4);
    }

    #[test]
    fn records_split_where_quotes_allow() {
        let text = b"1,\"a,\r\nb\",\"\"\"q\"\r\n2,,\r\n";
        let mut input = &text[..];
        let mut line = Vec::new();
        let mut cells = Vec::new();
        let n = read_csv_record(&mut input, &mut line).unwrap();
        assert_eq!(n, 17);
        split_cells(&line, &mut cells);
        let texts: Vec<&[u8]> = cells.iter().map(|&(s, e)| &line[s..e]).collect();
        assert_eq!(texts, [&b"1"[..], b"\"a,\r\nb\"", b"\"\"\"q\""]);
        line.clear();
        read_csv_record(&mut input, &mut line).unwrap();
        split_cells(&line, &mut cells);
        assert_eq!(cells.len(), 3);
        line.clear();
        assert_eq!(read_csv_record(&mut input, &mut line).unwrap(), 0);
    }

    /// A recording in `encoding` of every per-tick record type, commands with a law
    /// name's raw bytes now and then (new columns mid-table, so one table is rewritten),
    /// an event and a gap; written to `path`.
    fn random_recording(path: &Path, encoding: crate::MessageEncoding, seed: u64) {
        use crate::random_messages::Random;
        use crate::records::Gap;
        use crate::writer::{RecordingWriter, WriterOptions};
        use skyloop_shared_types::messages::{
            EventSource, FixedText, ServiceEvent, ServiceEventKind,
        };
        let options = WriterOptions {
            encoding,
            chunk_bytes: 64 * 1024,
            ..WriterOptions::default()
        };
        let mut w = RecordingWriter::create_with(path, "skyloop", options).unwrap();
        let mut random = Random(seed);
        for k in 0..600u64 {
            w.write(&random.measurement(), k).unwrap();
            w.write(&random.truth(), k).unwrap();
            w.write(&random.estimate(), k).unwrap();
            // Raw law-name bytes first at some tick past the first, then now and then.
            let raw_one_in = if k < 100 { u64::MAX } else { 40 };
            w.write(&random.command(raw_one_in), k).unwrap();
            if k % 250 == 7 {
                let mut event = ServiceEvent::new(ServiceEventKind::LawRefused);
                event.tick = k;
                event.text = FixedText::new("no, \"never\"", "text").unwrap();
                w.write_on(&crate::event_topic(EventSource::Laws), &event, k)
                    .unwrap();
            }
        }
        w.write_gap(
            &Gap {
                topic: "/measurement".into(),
                first_tick: 3,
                last_tick: 9,
                reason: "overflow".into(),
            },
            9,
        )
        .unwrap();
        w.finish().unwrap();
    }

    #[test]
    fn typed_row_writers_give_the_generic_export_byte_for_byte() {
        let dir = std::env::temp_dir().join(format!("skyloop-typed-rows-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for (encoding, seed) in [
            (crate::MessageEncoding::Cdr, 11),
            (crate::MessageEncoding::Json, 12),
        ] {
            let path = dir.join(format!("{encoding}.mcap"));
            random_recording(&path, encoding, seed);
            let export = |generic_only: bool| {
                let out = dir.join(format!("{encoding}-{generic_only}"));
                let mut stream = RecordingStream::open(&path).unwrap();
                let export = export_tables(&mut stream, &out, generic_only).unwrap();
                let tables: Vec<(String, Vec<u8>)> = export
                    .tables
                    .iter()
                    .map(|t| (t.topic.clone(), std::fs::read(&t.path).unwrap()))
                    .collect();
                (export.report, tables, export.tables)
            };
            let (typed_report, typed, typed_tables) = export(false);
            let (generic_report, generic, generic_tables) = export(true);
            assert!(typed_report.is_clean(), "{typed_report:?}");
            assert_eq!(typed_report, generic_report);
            assert_eq!(typed.len(), 6, "{encoding}");
            for ((topic, typed), (_, generic)) in typed.iter().zip(&generic) {
                assert!(typed == generic, "{encoding}: {topic} differs");
            }
            for (t, g) in typed_tables.iter().zip(&generic_tables) {
                assert_eq!(
                    (&t.topic, t.rows, &t.columns),
                    (&g.topic, g.rows, &g.columns)
                );
            }
            // The commands' table did change its columns mid-way.
            let command = typed_tables.iter().find(|t| t.topic == "/command").unwrap();
            assert!(command.columns.iter().any(|c| c == "law_name_bytes.31"));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
