//! # rtkwave-core
//!
//! Shared GNSS types for every rtkwave layer. It depends on nothing of ours.
//!
//! - [`constants`]: speed of light, GPS frequencies and wavelengths, WGS-84 and GPS (IS-GPS-200) constants.
//! - [`time`]: [`GpsTime`], nanoseconds since the GPS epoch (1980-01-06 00:00:00 GPST), week / seconds of week.
//! - [`sat`]: [`Constellation`] and [`SatId`] (constellation + PRN), parsed from and printed as `G05`.
//! - [`coords`]: WGS-84 ECEF ↔ geodetic, ECEF ↔ local ENU, azimuth and elevation.
//! - [`obs`]: one receiver's epoch ([`ObsEpoch`]): per satellite its signals keyed by RINEX-3 code ([`ObsCode`]).
//! - [`nav`]: [`GpsEphemeris`], the GPS LNAV broadcast parameters as a navigation file carries them.
//!
//! Units are in the names (`_m`, `_s`, `_hz`, `_rad`) or in the doc comments; angles are radians.

pub mod constants;
pub mod coords;
pub mod nav;
pub mod obs;
pub mod sat;
pub mod time;

pub use coords::{Ecef, Enu, Geodetic};
pub use nav::{GpsEphemeris, KlobucharParams, SatState};
pub use obs::{EpochFlag, ObsCode, ObsEpoch, ObsValue, SatObs};
pub use sat::{Constellation, SatId};
pub use time::GpsTime;

/// Errors of the core types (parsing identifiers and codes).
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CoreError {
    /// A satellite identifier such as `G05` could not be parsed.
    #[error("invalid satellite id {0:?} (expected a constellation letter and a PRN, e.g. G05)")]
    InvalidSatId(String),
    /// An observation code such as `C1C` could not be parsed.
    #[error("invalid observation code {0:?} (expected a RINEX-3 code such as C1C or L2W)")]
    InvalidObsCode(String),
    /// A calendar date or time out of range.
    #[error("invalid calendar time: {0}")]
    InvalidTime(String),
}
