//! The umbrella's error: every failure of a command as one line naming the file (and line or epoch where
//! known) and what was wrong.

use std::path::PathBuf;

/// Errors of the `rtkwave` commands.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading a RINEX file failed (the message names the file and the line or epoch).
    #[error(transparent)]
    Rinex(#[from] rtkwave_rinex_io::RinexIoError),
    /// An orbit or positioning computation failed as a whole (per-epoch failures are counted, not raised).
    #[error(transparent)]
    Orbit(#[from] rtkwave_orbit::OrbitError),
    /// The navigation file holds no GPS ephemeris usable for an orbit.
    #[error("{path}: no usable GPS ephemeris in the navigation file ({records} records read, {invalid} invalid)")]
    NoEphemerides {
        /// Navigation file.
        path: PathBuf,
        /// GPS records read.
        records: usize,
        /// Records whose parameters cannot describe an orbit.
        invalid: usize,
    },
    /// Not one epoch of the observation file could be solved.
    #[error("{path}: none of the {epochs} epochs could be solved; first reason: {first_reason}")]
    NoSolution {
        /// Observation file.
        path: PathBuf,
        /// Epochs read.
        epochs: usize,
        /// Why the first epoch failed.
        first_reason: String,
    },
    /// Writing an output file failed.
    #[error("{path}: cannot write output: {source}")]
    Write {
        /// The file being written.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A command-line value is invalid in a way clap cannot check.
    #[error("invalid argument: {0}")]
    Argument(String),
}
