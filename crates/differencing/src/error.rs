//! The error type of the differencing layer.

use crate::ids::FreqId;
use rtkwave_core::{EpochFlag, GpsTime};

/// What can go wrong while forming double differences. Every variant names the epoch(s) concerned.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DifferencingError {
    /// The configuration is inconsistent.
    #[error("invalid differencing configuration: {0}")]
    InvalidConfig(String),
    /// A configured frequency has no known wavelength (GLONASS FDMA, BeiDou) or is not supported.
    #[error("unsupported signal {0}: no wavelength known for this constellation and band")]
    UnsupportedSignal(FreqId),
    /// The base and rover time tags are further apart than the configured tolerance.
    #[error("epochs too far apart: base {base}, rover {rover}: |Δt| = {offset_s:.6} s > {tolerance_s} s")]
    EpochsTooFarApart {
        /// Base time tag.
        base: GpsTime,
        /// Rover time tag.
        rover: GpsTime,
        /// rover − base, s.
        offset_s: f64,
        /// The tolerance, s.
        tolerance_s: f64,
    },
    /// An epoch carries no observations (event flags 2–5, cycle-slip records 6).
    #[error("{receiver} epoch {time} has epoch flag {flag:?}: not an observation epoch")]
    NotObservationEpoch {
        /// "base" or "rover".
        receiver: &'static str,
        /// Time tag.
        time: GpsTime,
        /// The flag.
        flag: EpochFlag,
    },
    /// A receiver position is not finite or is near the Earth's centre.
    #[error("{receiver} position ({x_m}, {y_m}, {z_m}) m at {time} is not a valid ECEF position")]
    InvalidPosition {
        /// "base" or "rover".
        receiver: &'static str,
        /// Epoch.
        time: GpsTime,
        /// X, m.
        x_m: f64,
        /// Y, m.
        y_m: f64,
        /// Z, m.
        z_m: f64,
    },
    /// No satellite is observed by both receivers (with ephemeris, above the mask).
    #[error("no common satellites at rover epoch {rover} (base {base}): base has {base_sats}, rover {rover_sats}")]
    NoCommonSatellites {
        /// Base time tag.
        base: GpsTime,
        /// Rover time tag.
        rover: GpsTime,
        /// Satellites usable at the base.
        base_sats: usize,
        /// Satellites usable at the rover.
        rover_sats: usize,
    },
    /// Fewer common satellites than `min_satellites`.
    #[error("too few common satellites at rover epoch {rover}: {found} above the mask, {needed} needed")]
    TooFewSatellites {
        /// Rover time tag.
        rover: GpsTime,
        /// Usable common satellites.
        found: usize,
        /// Configured minimum.
        needed: usize,
    },
    /// A series to re-express does not contain the new reference satellite.
    #[error("cannot re-reference {freq}: new reference {new_reference} not in the series (old {old_reference})")]
    ReferenceNotInSeries {
        /// Frequency.
        freq: FreqId,
        /// Old reference.
        old_reference: rtkwave_core::SatId,
        /// New reference.
        new_reference: rtkwave_core::SatId,
    },
}
