//! # rtkwave-rinex-io
//!
//! RINEX in: observation files (RINEX 2.10/2.11/3.0x, plain, gzip, CRINEX 1 and 3) and GPS navigation
//! files (RINEX 2 and 3, mixed too), read into `rtkwave-core` types.
//!
//! - [`read_obs`] / [`read_obs_with`] → [`ObsFile`]: [`ObsHeader`], `Vec<ObsEpoch>` (satellites sorted,
//!   signals keyed by RINEX-3 code), events, [`ObsWarning`]s. Records are decoded by the `rinex` crate;
//!   the header, the CRINEX hand-off and the integrity checks (truncation, gaps) are ours.
//! - [`read_nav`] → [`NavFile`]: `Vec<GpsEphemeris>` and the Klobuchar parameters, by our own reader
//!   (the `rinex` crate without its `nav` feature misreads RINEX 2 and some RINEX 3 navigation files).
//! - [`map_obs_type`]: RINEX-2 types (C1, P1, P2, L1, L2, ...) to RINEX-3 codes (RTKLIB's convention).
//! - [`RinexIoError`]: every error names the file, and the line or epoch where known.
//!
//! ## `rinex` crate (0.24, no `nav` feature) behaviours that needed a guard
//!
//! | behaviour | guard |
//! |---|---|
//! | drops header types it does not accept (`X1` channel numbers): every later column lands on the wrong code | types renamed (`X1` → `W1`) in the copy of the header it parses, skipped on conversion ([`codes`]) |
//! | `Rinex::from_file` panics (`expect`) on a missing file | bytes read here, [`RinexIoError::Io`] |
//! | a blank `TIME OF FIRST OBS` system is read as TAI | tags taken as written, GPS by default ([`timescale`]) |
//! | truncated files: `Ok` with a partial last epoch | structural walk of the text (`scan`), [`RinexIoError::Truncated`] |
//! | epochs it cannot decode vanish (reported only through `parse_with_diagnostics`) | [`ObsWarning::EpochSkipped`] with the line, [`ObsWarning::EpochCountMismatch`] |
//! | event epochs (flags 2–5) come back as decoding failures | recognised by the walk, kept in [`ObsFile::events`] |
//! | corrupt CRINEX: errors, or panics in the decompressor | CRINEX decompressed first, under `catch_unwind` with a silenced, restored panic hook (`guard`) |
//! | RINEX 2 navigation with a blank system column: no record; some RINEX 3 navigation headers: `TypeParsing` | own GPS navigation reader ([`nav`]) |
//!
//! Outside the crate: `rtkwave_core::GpsTime::from_calendar` overflows (panics in debug) on years far outside
//! the GNSS era, so corrupt year fields are range-checked before it is called.
//!
//! Modules: [`source`] (bytes, gzip, identification), [`header`], [`codes`], [`timescale`],
//! [`obs`], [`nav`]; private: `crinex`, `scan`, `convert`, `guard` (panic containment), `fields`.

pub mod codes;
mod convert;
mod crate_decoder;
mod crinex;
pub mod error;
mod fastnum;
mod fields;
mod guard;
pub mod header;
pub mod nav;
pub mod obs;
pub mod records;
mod scan;
pub mod source;
pub mod timescale;

pub use codes::map_obs_type;
pub use error::RinexIoError;
pub use header::{ObsHeader, ObsTypes, RinexVersion};
pub use nav::{read_nav, read_nav_bytes, read_nav_text, NavFile, NavWarning};
pub use obs::{
    read_obs, read_obs_bytes, read_obs_text, read_obs_with, ObsDecoder, ObsEvent, ObsFile, ObsReadOptions, ObsWarning,
};
pub use source::FileId;
pub use timescale::TimeSystem;
