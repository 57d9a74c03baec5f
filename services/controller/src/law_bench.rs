//! What a law's step costs, as the controller's loop pays it: the same law as a native
//! plugin, as an FMU (FMI 2.0, 3.0) or in C, stepped through the loader and the guard the
//! controller uses ([`LawLoader`], [`ActiveLaw::step`]) on the estimates of a real
//! closed-loop run. `skyloop bench law` prints it; nothing here asserts a time (these
//! machines are shared and noisy).
//!
//! Fairness on a noisy machine: the laws take turns, round after round (law 1 over every
//! estimate, law 2 over every estimate, …, then again), so that a stall of the machine
//! falls on every law alike. A step's time is the monotonic clock around the guarded step
//! (`ActiveLaw::step`): the law, its ABI or FMI calls, and the guard's own probes (thread
//! CPU time, voluntary switches, allocation count), which cost every law the same. The
//! difference between the same law as a plugin and as an FMU is what the FMI calls add.

use crate::active_law::StepLimits;
use crate::law_loader::{LawLoader, PreparedLaw};
use skyloop_law_abi::host::clock_ns;
use skyloop_law_abi::LawInput;

/// Step times, ns, sorted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepTimes(pub Vec<u64>);

impl StepTimes {
    /// The `q`-quantile (0–1), µs.
    pub fn quantile_us(&self, q: f64) -> f64 {
        if self.0.is_empty() {
            return f64::NAN;
        }
        let i = ((self.0.len() - 1) as f64 * q).round() as usize;
        self.0[i.min(self.0.len() - 1)] as f64 / 1e3
    }

    /// The mean, µs.
    pub fn mean_us(&self) -> f64 {
        let n = self.0.len().max(1) as f64;
        self.0.iter().map(|&t| t as f64).sum::<f64>() / n / 1e3
    }
}

/// One law's step times over a benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct LawCost {
    /// The law as asked for.
    pub spec: String,
    /// Its name (the plugin's, the FMU's model name).
    pub name: String,
    /// The guarded step, as the loop pays it.
    pub guarded: StepTimes,
    /// The law's own step alone (its ABI or FMI calls included, the guard's probes not).
    pub bare: StepTimes,
    /// Faults met (a law that faults is not measured further in that round).
    pub faults: u64,
}

/// Steps each of `specs` (made by `loader` as a swap makes them) over `inputs`, `rounds`
/// times in turn; their costs in the order given. A law the loader refuses is an error
/// naming it.
pub fn measure(
    loader: &LawLoader,
    specs: &[String],
    inputs: &[LawInput],
    rounds: usize,
) -> Result<Vec<LawCost>, String> {
    let limits = StepLimits {
        // The benchmark measures; it does not take a slow law out.
        budget_ns: u64::MAX,
        overruns: 16,
        ..loader.limits()
    };
    let mut laws: Vec<(PreparedLaw, LawCost)> = Vec::with_capacity(specs.len());
    for (i, spec) in specs.iter().enumerate() {
        let prepared = loader
            .prepare(spec, "", "", i as u64 + 1, &inputs[..inputs.len().min(16)])
            .map_err(|e| format!("{spec}: {e}"))?;
        let cost = LawCost {
            spec: spec.clone(),
            name: prepared.description.name.clone(),
            guarded: StepTimes(Vec::with_capacity(inputs.len() * rounds)),
            bare: StepTimes(Vec::with_capacity(inputs.len() * rounds)),
            faults: 0,
        };
        laws.push((prepared, cost));
    }
    let now = || clock_ns(nix::time::ClockId::CLOCK_MONOTONIC);
    for _ in 0..rounds {
        for (prepared, cost) in &mut laws {
            for input in inputs {
                let start = now();
                let guarded = prepared.law.step(input, &limits);
                let middle = now();
                let bare = prepared.law.step_unguarded(input);
                let end = now();
                if guarded.is_err() || bare.is_err() {
                    cost.faults += 1;
                    break;
                }
                cost.guarded.0.push(middle.saturating_sub(start));
                cost.bare.0.push(end.saturating_sub(middle));
            }
        }
    }
    Ok(laws
        .into_iter()
        .map(|(_, mut cost)| {
            cost.guarded.0.sort_unstable();
            cost.bare.0.sort_unstable();
            cost
        })
        .collect())
}
