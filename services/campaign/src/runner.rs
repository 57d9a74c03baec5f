//! [`run_campaign`]: every cell of a campaign, on `jobs` threads, each cell's result
//! stored as it comes ([`crate::store`]) and reported to a progress callback; cells
//! already stored for the same inputs are taken as they are.
//!
//! Each drive is the simulator's ([`skyloop_model::simulate`], the law reading the true
//! state), deterministic for its inputs, so the results do not depend on the number of
//! threads or on which thread ran which cell.

use crate::cell::{cells_of, Cell, CellMetrics, CellResult};
use crate::spec::{CampaignSpec, EMBEDDED_VEHICLE};
use crate::store;
use crate::CampaignError;
use skyloop_model::{simulate, LawKind, VehicleModel};
use skyloop_shared_types::config::{embedded, VehicleConfig};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Where and how a campaign runs.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The campaign's directory (its `cells/` and reports).
    pub out: PathBuf,
    /// Threads; at least 1.
    pub jobs: usize,
    /// The directory relative vehicle paths are read from (the campaign file's).
    pub base_dir: PathBuf,
}

/// How far a campaign is, for a progress bar.
#[derive(Debug, Clone)]
pub struct Progress {
    /// Cells done (computed or taken from an earlier run).
    pub done: usize,
    /// Cells in all.
    pub total: usize,
    /// Of `done`, those taken from an earlier run.
    pub reused: usize,
    /// The id of the cell just done.
    pub last: String,
}

/// Every cell's result, in the campaign's cell order, and how many were computed.
#[derive(Debug, Clone)]
pub struct CampaignOutcome {
    /// The results.
    pub results: Vec<CellResult>,
    /// Cells computed by this run.
    pub computed: usize,
    /// Cells taken from an earlier run.
    pub reused: usize,
}

/// Runs `spec` as `options` say, calling `progress` after every cell (from the worker
/// threads). Fails on a vehicle file that does not load or has no static equilibrium, and
/// on a cell file that cannot be written; the cells finished before stay stored.
pub fn run_campaign(
    spec: &CampaignSpec,
    options: &RunOptions,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<CampaignOutcome, CampaignError> {
    let cells = cells_of(spec);
    let models = vehicle_models(spec, &options.base_dir)?;
    let dir = store::cells_dir(&options.out);
    std::fs::create_dir_all(&dir).map_err(|source| CampaignError::Io {
        path: dir.clone(),
        source,
    })?;
    // The inputs of each cell, and those already stored.
    let mut results: Vec<Option<CellResult>> = Vec::with_capacity(cells.len());
    let mut pending = Vec::new();
    for (i, cell) in cells.iter().enumerate() {
        let (vehicle, _) = &models[&(cell.vehicle.clone(), cell.contact.name())];
        let fingerprint = cell.fingerprint(vehicle, &cell.scenario(spec.duration_s));
        let stored = store::load(&options.out, cell, &fingerprint);
        if stored.is_none() {
            pending.push((i, fingerprint));
        }
        results.push(stored);
    }
    let reused = cells.len() - pending.len();
    let done = AtomicUsize::new(reused);
    if reused > 0 {
        progress(&Progress {
            done: reused,
            total: cells.len(),
            reused,
            last: String::new(),
        });
    }
    let next = AtomicUsize::new(0);
    let computed: Mutex<Vec<(usize, CellResult)>> = Mutex::new(Vec::new());
    let failure: Mutex<Option<CampaignError>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..options.jobs.max(1).min(pending.len().max(1)) {
            scope.spawn(|| loop {
                if failure.lock().expect("no worker panics").is_some() {
                    return;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some((i, fingerprint)) = pending.get(k) else {
                    return;
                };
                let cell = &cells[*i];
                let (_, model) = &models[&(cell.vehicle.clone(), cell.contact.name())];
                let result = drive(cell, model, spec.duration_s, fingerprint.clone());
                if let Err(e) = store::store(&options.out, &result) {
                    failure.lock().expect("no worker panics").get_or_insert(e);
                    return;
                }
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(&Progress {
                    done: n,
                    total: cells.len(),
                    reused,
                    last: cell.id(),
                });
                computed
                    .lock()
                    .expect("no worker panics")
                    .push((*i, result));
            });
        }
    });
    if let Some(e) = failure.into_inner().expect("no worker panics") {
        return Err(e);
    }
    let computed = computed.into_inner().expect("no worker panics");
    let computed_count = computed.len();
    for (i, result) in computed {
        results[i] = Some(result);
    }
    Ok(CampaignOutcome {
        results: results
            .into_iter()
            .map(|r| r.expect("every cell was stored or computed"))
            .collect(),
        computed: computed_count,
        reused,
    })
}

/// One drive.
fn drive(cell: &Cell, model: &VehicleModel, duration_s: f64, fingerprint: String) -> CellResult {
    let law = LawKind::from_name(&cell.law).expect("validated with the campaign");
    let run = simulate(model, &cell.scenario(duration_s), law);
    CellResult {
        cell: cell.clone(),
        fingerprint,
        digest: run.digest_hex,
        metrics: CellMetrics::from(&run.metrics),
    }
}

/// Each vehicle and contact model (by name): its configuration and model.
type Models = HashMap<(String, &'static str), (VehicleConfig, VehicleModel)>;

/// The configuration and model of every listed vehicle with every contact model.
fn vehicle_models(spec: &CampaignSpec, base_dir: &Path) -> Result<Models, CampaignError> {
    let mut models = HashMap::new();
    for listed in &spec.vehicles {
        let config = if listed == EMBEDDED_VEHICLE {
            embedded::vehicle()
        } else {
            embedded::vehicle_or_file(Some(&base_dir.join(listed)))?
        };
        for &contact in &spec.contacts {
            let mut config = config.clone();
            config.wheel.ground_contact = contact;
            let model = VehicleModel::new(&config).map_err(|source| CampaignError::Vehicle {
                vehicle: listed.clone(),
                source,
            })?;
            models.insert((listed.clone(), contact.name()), (config, model));
        }
    }
    Ok(models)
}
