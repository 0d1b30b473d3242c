//! `rtkwave demo`: the whole method in one step, with no argument and no external data. It simulates the paper's
//! experiment (scenario S1 of `testdata/scenarios/s1.toml`, embedded in the binary: rover parked beside a bus on
//! the 14.98 m circle, built-in nominal GPS constellation), runs the Standard and the WAV strategies on it, and
//! writes the comparison (tables, plots, summary) into `./rtkwave-demo/` (or `--out DIR`).

use crate::compare_cmd::{self, CompareArgs, CompareRun};
use crate::progress::Progress;
use crate::Error;
use clap::Args;
use std::path::PathBuf;

/// The embedded S1 scenario.
pub const S1_SCENARIO: &str = include_str!("../../../testdata/scenarios/s1.toml");

/// Arguments of `rtkwave demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "rtkwave-demo")]
    pub out: PathBuf,
    /// Random seed of the simulation (default: the scenario's).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
}

/// Runs the demo; returns the comparison.
pub fn run(args: &DemoArgs, make_progress: impl FnOnce(u64) -> Progress) -> Result<CompareRun, Error> {
    let scenario = rtkwave_sim::Scenario::from_toml_str(S1_SCENARIO)
        .map_err(|e| Error::Argument(format!("embedded scenario S1: {e}")))?;
    let seed = args.seed.unwrap_or(scenario.seed);
    let sim = rtkwave_sim::simulate(&scenario, seed).map_err(|e| Error::Argument(format!("simulating S1: {e}")))?;
    let sim_dir = args.out.join("simulation");
    let files =
        rtkwave_sim::write(&sim, &sim_dir).map_err(|e| Error::Argument(format!("{}: {e}", sim_dir.display())))?;
    let find = |prefix: &str| {
        files
            .iter()
            .find(|f| f.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(prefix)))
            .cloned()
            .ok_or_else(|| Error::Argument(format!("the simulation wrote no {prefix} file")))
    };
    let mut cmp = CompareArgs::new(find("rover.")?, find("base.")?, find("nav.")?, &args.out);
    cmp.run.base_pos = Some(sim.base_ecef_m);
    cmp.run.truth_csv = Some(find("truth.")?);
    cmp.summary = Some(args.out.join("summary.json"));
    compare_cmd::run(&cmp, make_progress)
}
