//! Errors of the orbit layer and of single-point positioning.

use rtkwave_core::{GpsTime, SatId};

/// Everything that can go wrong computing an orbit or a single-point position.
///
/// Each variant names the satellite and/or epoch concerned, so that the caller can print one clear line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrbitError {
    /// The store holds no ephemeris at all for this satellite.
    #[error("{sat} at {time}: no broadcast ephemeris for this satellite in the navigation data")]
    NoEphemeris {
        /// Satellite.
        sat: SatId,
        /// Requested time, GPST.
        time: GpsTime,
    },
    /// Ephemerides exist for this satellite but none is healthy and inside its fit interval at this time.
    #[error(
        "{sat} at {time}: no usable ephemeris ({count} records; nearest healthy toe {nearest_healthy_dt_s:?} s away, \
         fit limit {limit_s} s)"
    )]
    NoUsableEphemeris {
        /// Satellite.
        sat: SatId,
        /// Requested time, GPST.
        time: GpsTime,
        /// Number of ephemeris records for this satellite.
        count: usize,
        /// `t − toe` of the nearest healthy record, s (`None` if every record is unhealthy).
        nearest_healthy_dt_s: Option<f64>,
        /// The largest |t − toe| accepted for that record, s.
        limit_s: f64,
    },
    /// An ephemeris record whose parameters cannot describe an orbit (e.g. √A ≤ 0 or e ∉ [0, 1)).
    #[error("{sat} toe {toe}: invalid ephemeris: {what}")]
    InvalidEphemeris {
        /// Satellite.
        sat: SatId,
        /// Time of ephemeris.
        toe: GpsTime,
        /// What is wrong.
        what: &'static str,
    },
    /// Kepler's equation did not converge (only possible for corrupt parameters).
    #[error("{sat} toe {toe}: Kepler's equation did not converge (e = {e})")]
    KeplerNotConverged {
        /// Satellite.
        sat: SatId,
        /// Time of ephemeris.
        toe: GpsTime,
        /// Eccentricity.
        e: f64,
    },
    /// A pseudorange that cannot give an emission time: not finite, or outside
    /// [`crate::emission::PSEUDORANGE_MIN_M`, `crate::emission::PSEUDORANGE_MAX_M`].
    #[error("{sat} at {time}: pseudorange {pseudorange_m} m is not plausible for a GNSS satellite")]
    ImplausiblePseudorange {
        /// Satellite.
        sat: SatId,
        /// Reception time, GPST.
        time: GpsTime,
        /// Pseudorange, m.
        pseudorange_m: f64,
    },
    /// Single-point positioning: fewer usable satellites than unknowns.
    #[error(
        "epoch {time}: only {used} usable satellites ({observed} observed, {no_ephemeris} without usable ephemeris, \
         {below_mask} below the elevation mask), single-point positioning needs {needed}"
    )]
    TooFewSatellites {
        /// Epoch, GPST (receiver time tag).
        time: GpsTime,
        /// Satellites that passed every check.
        used: usize,
        /// Satellites in the epoch.
        observed: usize,
        /// Unknowns to solve for.
        needed: usize,
        /// Satellites skipped for want of a usable broadcast ephemeris.
        no_ephemeris: usize,
        /// Satellites below the elevation mask.
        below_mask: usize,
    },
    /// Single-point positioning: the normal matrix is singular (degenerate geometry).
    #[error("epoch {time}: degenerate satellite geometry ({used} satellites), normal matrix not invertible")]
    SingularGeometry {
        /// Epoch, GPST.
        time: GpsTime,
        /// Satellites used.
        used: usize,
    },
    /// Single-point positioning: the iterations did not converge.
    #[error("epoch {time}: least squares did not converge in {iterations} iterations (last step {last_step_m} m)")]
    NotConverged {
        /// Epoch, GPST.
        time: GpsTime,
        /// Iterations made.
        iterations: usize,
        /// Norm of the last position update, m.
        last_step_m: f64,
    },
}
