//! The campaign's cell files (`<out>/cells/<id>.json`): each drive's result is written as
//! soon as it is known, whole or not at all (a temporary file renamed into place), so a
//! campaign stopped at any moment resumes where it stopped and a finished cell is never
//! computed again. A file that does not parse, or whose fingerprint differs from the
//! cell's inputs now, is computed again (and overwritten).

use crate::cell::{Cell, CellResult};
use crate::CampaignError;
use std::path::{Path, PathBuf};

/// The directory of the cell files under `out`.
pub fn cells_dir(out: &Path) -> PathBuf {
    out.join("cells")
}

/// The file of `cell` under `out`.
pub fn cell_path(out: &Path, cell: &Cell) -> PathBuf {
    cells_dir(out).join(format!("{}.json", cell.id()))
}

/// The stored result of `cell`, if there is one for these inputs.
pub fn load(out: &Path, cell: &Cell, fingerprint: &str) -> Option<CellResult> {
    let text = std::fs::read(cell_path(out, cell)).ok()?;
    let result: CellResult = serde_json::from_slice(&text).ok()?;
    (result.fingerprint == fingerprint && result.cell == *cell).then_some(result)
}

/// Writes `result` whole under `out`.
pub fn store(out: &Path, result: &CellResult) -> Result<(), CampaignError> {
    let path = cell_path(out, &result.cell);
    let temporary = path.with_extension("json.part");
    let io = |source| CampaignError::Io {
        path: path.clone(),
        source,
    };
    let text = serde_json::to_vec_pretty(result).expect("a cell result serialises");
    std::fs::write(&temporary, text).map_err(io)?;
    std::fs::rename(&temporary, &path).map_err(io)
}
