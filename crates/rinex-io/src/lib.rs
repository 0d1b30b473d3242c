//! # rtkwave-rinex-io
//!
//! RINEX in: observation files (RINEX 2.10/2.11/3.0x, plain, gzip, CRINEX 1 and 3) and GPS navigation
//! files (RINEX 2 and 3, mixed too), read into `rtkwave-core` types.
//!
//! - [`read_obs`] / [`read_obs_with`] → [`ObsFile`]: [`ObsHeader`], `Vec<ObsEpoch>` (satellites sorted,
//!   signals keyed by RINEX-3 code), events, [`ObsWarning`]s. The header, the CRINEX hand-off and the
//!   integrity checks (truncation, gaps) are ours; the records are decoded by our fixed-column decoder
//!   ([`records`], [`ObsDecoder::Native`], the default) or, selectable with [`ObsReadOptions::decoder`],
//!   by the `rinex` crate ([`ObsDecoder::RinexCrate`]), the reference the native decoder is tested
//!   against (identical `ObsFile`s, values bit for bit, on every shared and simulated file).
//! - [`read_nav`] → [`NavFile`]: `Vec<GpsEphemeris>` and the Klobuchar parameters, by our own reader
//!   (the `rinex` crate without its `nav` feature misreads RINEX 2 and some RINEX 3 navigation files).
//! - [`map_obs_type`]: RINEX-2 types (C1, P1, P2, L1, L2, ...) to RINEX-3 codes (RTKLIB's convention).
//! - [`RinexIoError`]: every error names the file, and the line (and column) or epoch where known.
//!
//! ## `rinex` crate (0.24, no `nav` feature) behaviours that needed a guard
//!
//! The `rinex` crate still parses the header copy for CRINEX decompression (`crinex`) and decodes the
//! records with [`ObsDecoder::RinexCrate`]; the native decoder does not go through it.
//!
//! | behaviour | guard (`RinexCrate` path) | native decoder |
//! |---|---|---|
//! | drops header types it does not accept (`X1` channel numbers): every later column lands on the wrong code | types renamed (`X1` → `W1`) in the copy of the header it parses, skipped on conversion ([`codes`]) | columns from our header ([`ObsTypes::codes`]); `None` columns skipped |
//! | `Rinex::from_file` panics (`expect`) on a missing file | bytes read here, [`RinexIoError::Io`] | same |
//! | a blank `TIME OF FIRST OBS` system is read as TAI | tags taken as written, GPS by default ([`timescale`]) | tags read from the text, same rule |
//! | truncated files: `Ok` with a partial last epoch | structural walk of the text (`scan`), [`RinexIoError::Truncated`] | the walk is the decoder's own pass; the incomplete epoch is not decoded |
//! | epochs it cannot decode vanish (reported only through `parse_with_diagnostics`) | [`ObsWarning::EpochSkipped`] with the line, [`ObsWarning::EpochCountMismatch`] | unreadable time tag: [`ObsWarning::EpochSkipped`] with the line |
//! | a malformed value, LLI or signal strength is dropped silently | – | [`RinexIoError::Record`] with line and column |
//! | RINEX 2: trims the continuation lines of the satellite list, so a blank system letter there shifts the list and the values | – | fixed columns (`32X,12(A1,I2)`), blank letter = GPS |
//! | event epochs (flags 2–5) come back as decoding failures | recognised by the walk, kept in [`ObsFile::events`] | same |
//! | corrupt CRINEX: errors, or panics in the decompressor | CRINEX decompressed first, under `catch_unwind` with a silenced, restored panic hook (`guard`) | same decompression, then the native decoder |
//! | RINEX 2 navigation with a blank system column: no record; some RINEX 3 navigation headers: `TypeParsing` | own GPS navigation reader ([`nav`]) | – |
//!
//! Outside the crate: `rtkwave_core::GpsTime::from_calendar` overflows (panics in debug) on years far outside
//! the GNSS era, so corrupt year fields are range-checked before it is called.
//!
//! Speed (UPC2 1 h RINEX 2.11 gz, 3600 epochs, 167 k values; `examples/stages.rs`, callgrind): `read_obs`
//! ≈ 13 ms / 129 M instructions with the native decoder against ≈ 55–85 ms / 538 M before it (rinex
//! crate and miniz gunzip); gunzip now goes through zlib-rs (flate2 feature), sized from the ISIZE trailer.
//!
//! Modules: [`source`] (bytes, gzip, identification), [`header`], [`codes`], [`timescale`],
//! [`obs`] (the flow and the checks), [`records`] (native decoder), [`nav`]; private: `fastnum`
//! (fixed-column numbers), `crinex`, `crate_decoder`, `scan`, `convert` (the `rinex`-crate path), `guard`
//! (panic containment), `fields`.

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
