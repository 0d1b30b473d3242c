//! The one-call entry point for `rtkwave simulate --scenario FILE.toml --out DIR [--seed N]`.

use crate::scenario::Scenario;
use crate::simulate::simulate;
use crate::truth::EventKind;
use crate::write::write;
use crate::SimError;
use std::path::{Path, PathBuf};

/// What [`run_simulate`] did, for the command line to print.
#[derive(Debug, Clone, PartialEq)]
pub struct SimReport {
    /// Scenario name.
    pub scenario: String,
    /// Seed used.
    pub seed: u64,
    /// Number of epochs.
    pub epochs: usize,
    /// Fewest and most satellites in a rover epoch.
    pub rover_sats_min_max: (usize, usize),
    /// Cycle slips injected (all receivers and bands).
    pub cycle_slips: usize,
    /// Code outliers injected.
    pub code_outliers: usize,
    /// Forced reference-satellite masks.
    pub reference_masks: usize,
    /// Rover epochs×satellites×bands with multipath.
    pub multipath_samples: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// Loads the scenario at `scenario_path`, simulates it with `seed` (or the scenario's `seed` when `None`)
/// and writes every output file into `out_dir`.
pub fn run_simulate(
    scenario_path: impl AsRef<Path>,
    out_dir: impl AsRef<Path>,
    seed: Option<u64>,
) -> Result<SimReport, SimError> {
    let scenario = Scenario::load(scenario_path)?;
    let seed = seed.unwrap_or(scenario.seed);
    let sim = simulate(&scenario, seed)?;
    let files = write(&sim, out_dir)?;
    let count = |f: fn(&EventKind) -> bool| sim.events.iter().filter(|e| f(&e.kind)).count();
    let sats = sim.truth.iter().map(|t| t.rover_sat_count);
    Ok(SimReport {
        scenario: scenario.name.clone(),
        seed,
        epochs: sim.truth.len(),
        rover_sats_min_max: (sats.clone().min().unwrap_or(0), sats.max().unwrap_or(0)),
        cycle_slips: count(|k| matches!(k, EventKind::CycleSlip { .. })),
        code_outliers: count(|k| matches!(k, EventKind::CodeOutlier { .. })),
        reference_masks: count(|k| matches!(k, EventKind::Masked { .. })),
        multipath_samples: sim.multipath.len(),
        files,
    })
}
