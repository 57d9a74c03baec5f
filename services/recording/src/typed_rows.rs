//! [`TypedRows`]: one table's choice, row by row, between the typed row writer
//! ([`TypedCells`]) and the generic flattening ([`record_cells`]), for the CSV export.
//!
//! A record of a schema with a typed writer (measurement, truth, estimate, command) is
//! decoded as its type, as [`record_cells`] would, so that a malformed one is skipped for
//! the same reason. The first row of a run is flattened the generic way, which places
//! its columns; if the typed writer gives that row's line byte for byte, the rows after
//! it are written by the typed writer while the table's columns are the row's leaves in
//! order. A row the typed writer cannot write (a command with its law name's raw bytes),
//! a record of another schema, a table whose columns are not the row's leaves in order:
//! each goes the generic way, and the run starts again at the next row that can.

use crate::encoding::MessageEncoding;
use crate::known_records::record_cells;
use crate::reader::RecordedMessage;
use crate::records::{CommandRecord, EstimateRecord, MeasurementRecord, Recordable, TruthRecord};
use crate::ros2msg::ros2_schema_name;
use crate::row_cells::RowCells;
use crate::typed_cells::TypedCells;
use serde::de::DeserializeOwned;
use serde::Serialize;
use skyloop_shared_types::messages::{Command, Estimate, Measurement, Truth};

/// The record types that have a typed row writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum TypedSchema {
    Measurement,
    Truth,
    Estimate,
    Command,
}

impl TypedSchema {
    /// The record schemas by their name (`skyloop.Measurement`).
    const ALL: [(TypedSchema, &'static str); 4] = [
        (TypedSchema::Measurement, Measurement::SCHEMA),
        (TypedSchema::Truth, Truth::SCHEMA),
        (TypedSchema::Estimate, Estimate::SCHEMA),
        (TypedSchema::Command, Command::SCHEMA),
    ];

    /// The schema a channel's schema name names, in either of the forms the decoding
    /// accepts (the record schema's name or its ros2msg name), whatever the encoding.
    fn of(schema_name: &str) -> Option<Self> {
        Self::ALL
            .iter()
            .find(|(_, schema)| schema_name == *schema || schema_name == ros2_schema_name(schema))
            .map(|&(kind, _)| kind)
    }
}

/// One table's typed writing: which schema its last schema name was, and the run of rows
/// being written by a typed writer.
#[derive(Debug, Default)]
pub(crate) struct TypedRows {
    /// Every row goes the generic way (the export as it was, for comparison).
    generic_only: bool,
    /// The last schema name seen and its typed schema.
    last_schema: Option<(String, Option<TypedSchema>)>,
    /// The rows are written by this schema's typed writer while the columns allow.
    run: Option<TypedSchema>,
}

impl TypedRows {
    /// A table's typed writing; with `generic_only`, none (every row as
    /// [`record_cells`] flattens it).
    pub fn new(generic_only: bool) -> Self {
        Self {
            generic_only,
            ..Self::default()
        }
    }

    /// Writes `m`'s record into `cells` after the leading cells, as [`record_cells`] does
    /// (true when its leaf paths differ from the last row's; the reason when it is
    /// malformed). `in_order`: the table's columns are the last row's leaves in order,
    /// so that a typed line is written as it is.
    pub fn flatten(
        &mut self,
        m: &RecordedMessage,
        cells: &mut RowCells,
        in_order: bool,
    ) -> Result<bool, String> {
        let kind = match self.kind_of(&m.schema_name) {
            Some(kind) => kind,
            None => return self.generic(m, cells),
        };
        let Ok(encoding) = MessageEncoding::of_message_encoding(&m.message_encoding) else {
            return self.generic(m, cells);
        };
        match kind {
            TypedSchema::Measurement => {
                self.typed::<MeasurementRecord>(kind, encoding, m, cells, in_order)
            }
            TypedSchema::Truth => self.typed::<TruthRecord>(kind, encoding, m, cells, in_order),
            TypedSchema::Estimate => {
                self.typed::<EstimateRecord>(kind, encoding, m, cells, in_order)
            }
            TypedSchema::Command => self.typed::<CommandRecord>(kind, encoding, m, cells, in_order),
        }
    }

    /// The typed schema of `schema_name` (none when typed writing is off).
    fn kind_of(&mut self, schema_name: &str) -> Option<TypedSchema> {
        if self.generic_only {
            return None;
        }
        match &self.last_schema {
            Some((name, kind)) if name == schema_name => *kind,
            _ => {
                let kind = TypedSchema::of(schema_name);
                self.last_schema = Some((schema_name.to_string(), kind));
                kind
            }
        }
    }

    /// A row the generic way, which ends the run.
    fn generic(&mut self, m: &RecordedMessage, cells: &mut RowCells) -> Result<bool, String> {
        self.run = None;
        record_cells(m, cells)
    }

    /// A record of typed schema `kind`, decoded as `R`: by its typed writer within a run,
    /// else flattened the generic way (and a run started if the typed writer gives the
    /// same line).
    fn typed<R: TypedCells + Serialize + DeserializeOwned>(
        &mut self,
        kind: TypedSchema,
        encoding: MessageEncoding,
        m: &RecordedMessage,
        cells: &mut RowCells,
        in_order: bool,
    ) -> Result<bool, String> {
        let record = encoding.decode::<R>(&m.data).map_err(|e| e.to_string())?;
        if self.run == Some(kind) && in_order && cells.write_typed(|line| record.push_cells(line)) {
            return Ok(false);
        }
        let changed = cells.flatten(&record).map_err(|e| e.to_string());
        self.run = match changed {
            Ok(_) if cells.line_is(|line| record.push_cells(line)) => Some(kind),
            _ => None,
        };
        changed
    }
}
