//! The simulator's error type.

use std::path::PathBuf;

/// Everything that can go wrong while loading a scenario, simulating or writing the files.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    ReadScenario {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The scenario text is not valid TOML for a [`crate::Scenario`] (the message names line and column).
    #[error("invalid scenario{}: {message}", path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    ParseScenario {
        /// The file, when loaded from one.
        path: Option<PathBuf>,
        /// The TOML/serde message, with line and column.
        message: String,
    },
    /// A scenario field has a value outside its valid range.
    #[error("invalid scenario field `{field}`: {reason}")]
    InvalidField {
        /// Dotted field name, e.g. `rover.segments[1].duration_s`.
        field: String,
        /// What is wrong and what is expected.
        reason: String,
    },
    /// The geometry source could not be built (navigation file missing or unreadable, no ephemerides).
    #[error("geometry source: {0}")]
    Geometry(String),
    /// No ephemeris covers a satellite at a time the simulation needs it.
    #[error("no valid ephemeris for {sat} at {time} (GPST)")]
    NoEphemeris {
        /// The satellite.
        sat: rtkwave_core::SatId,
        /// The time.
        time: rtkwave_core::GpsTime,
    },
    /// The light-time (emission-time) iteration did not converge.
    #[error("light-time iteration did not converge for {sat} at {time} (GPST)")]
    LightTime {
        /// The satellite.
        sat: rtkwave_core::SatId,
        /// The reception time.
        time: rtkwave_core::GpsTime,
    },
    /// A value does not fit its RINEX field (e.g. a pseudorange beyond F14.3).
    #[error("value {value} of {code} for {sat} at {time} does not fit RINEX field {format}")]
    Format {
        /// The satellite.
        sat: rtkwave_core::SatId,
        /// The observation code.
        code: rtkwave_core::ObsCode,
        /// The epoch.
        time: rtkwave_core::GpsTime,
        /// The value.
        value: f64,
        /// The Fortran format it had to fit.
        format: &'static str,
    },
    /// Writing an output file failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}
