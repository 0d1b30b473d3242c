//! # rtkwave
//!
//! The umbrella crate and the `rtkwave` binary: it ties the layers (`rtkwave-core`, `rtkwave-rinex-io`,
//! `rtkwave-orbit`, ...) into commands that read files and write results.
//!
//! - [`cli`]: the command line (clap): one [`cli::Command`] enum, one variant per subcommand.
//! - [`spp_cmd`]: `rtkwave spp`, code single-point positioning of one observation file.
//! - [`summary`]: error statistics against a truth position and the JSON/text summary of a run.
//! - [`output`]: atomic file writing (temporary file in the same directory, fsync, rename).
//! - [`solve_cmd`]: `rtkwave solve`, relative positioning (Standard or WAV) from base and rover RINEX.
//! - [`demo_cmd`]: `rtkwave demo`, the paper's experiment simulated, Standard vs WAV, in one step.
//! - [`simulate_cmd`]: `rtkwave simulate`, truth simulation of the paper's experiment (`rtkwave-sim`).
//! - [`engine`]: the epoch loop, [`engine::Engine`]: SPP seed → prediction → double differences → float update
//!   (→ wavelet correction → re-run) → LAMBDA.
//! - [`multipath`]: the WAV strategy's per-pair wavelet series across reference changes.
//! - [`fix_validation`]: validation of an integer fix (phase redundancy, fixed-solution residuals, confirmation).
//! - [`config`]: processing options (TOML + flags).
//! - [`solve_summary`]: the run summary of `solve` (JSON keys are a contract).
//! - [`pos`]: RTKLIB `.pos` solution format.
//! - [`diag`]: per-epoch diagnostics (CSV or JSON lines).
//! - [`truth`]: static or trajectory truth for error statistics.
//! - [`compare_cmd`]: `rtkwave compare`, Standard and WAV on the same data side by side.
//! - [`batch_cmd`]: `rtkwave batch`, many baselines of a TOML manifest in parallel (rayon), one combined table.
//! - [`parsed_files`]: RINEX files parsed once for several runs (a batch's shared base and navigation files).
//! - [`report`]: the comparison report: the paper's Tables 2 and 3, LOM, baseline length, TTFF, truth errors.
//! - [`plots`]: the comparison figures (plotters, PNG and SVG, bundled font).
//! - [`progress`]: a progress bar on stderr when it is a terminal.
//! - [`fixed_fmt`]: fixed-point decimal formatting of `f64`, byte-identical to `format!`, for the `.pos` lines.
//! - [`error`]: [`Error`], wrapping the layers' errors into one line each.

pub mod batch_cmd;
pub mod cli;
pub mod compare_cmd;
pub mod config;
pub mod demo_cmd;
pub mod diag;
pub mod engine;
pub mod error;
pub mod fix_validation;
pub mod fixed_fmt;
pub mod multipath;
pub mod output;
pub mod parsed_files;
pub mod plots;
pub mod pos;
pub mod progress;
pub mod report;
pub mod simulate_cmd;
pub mod solve_cmd;
pub mod solve_summary;
pub mod spp_cmd;
pub mod summary;
pub mod truth;

pub use error::Error;
