//! `rtkwave simulate --scenario FILE.toml --out DIR [--seed N]`: writes base and rover RINEX, a navigation file and
//! the truth from a scenario (`rtkwave-sim`; the scenarios of the paper's experiment are in `testdata/scenarios/`).

use crate::Error;
use clap::Args;
use std::path::PathBuf;

/// Arguments of `rtkwave simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// Scenario TOML (see `testdata/scenarios/`).
    #[arg(long, value_name = "FILE.toml")]
    pub scenario: PathBuf,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Random seed (default: the scenario's).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
}

/// Runs `rtkwave simulate` and returns a one-paragraph report.
pub fn run(args: &SimulateArgs) -> Result<String, Error> {
    let r = rtkwave_sim::run_simulate(&args.scenario, &args.out, args.seed)
        .map_err(|e| Error::Argument(format!("{}: {e}", args.scenario.display())))?;
    let mut s = format!(
        "simulated {} (seed {}): {} epochs, rover satellites {}-{}, {} cycle slips, {} code outliers, {} multipath samples\n",
        r.scenario, r.seed, r.epochs, r.rover_sats_min_max.0, r.rover_sats_min_max.1, r.cycle_slips, r.code_outliers,
        r.multipath_samples
    );
    for f in &r.files {
        s.push_str(&format!("  wrote {}\n", f.display()));
    }
    Ok(s)
}
