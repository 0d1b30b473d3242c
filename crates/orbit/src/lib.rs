//! # rtkwave-orbit
//!
//! GPS broadcast orbits and clocks, and code single-point positioning (SPP).
//!
//! - [`broadcast`]: one LNAV record → satellite ECEF position, velocity, clock bias and drift with the
//!   relativistic term (IS-GPS-200 Table 20-IV, §20.3.3.3.3.1), as a [`rtkwave_core::SatState`].
//! - [`group_delay`]: T_GD and the signals it applies to (IS-GPS-200 §20.3.3.3.3.2).
//! - [`store`]: [`EphemerisStore`], the records of a navigation file indexed per satellite, and the selection
//!   rule (healthy, inside the fit interval, IODC/IODE consistent, nearest t_oe); per record its
//!   [`broadcast::RecordConstants`], and [`EphemerisStore::select_stable`], a choice with the interval it holds over.
//! - [`emission`]: emission time from the pseudorange; Earth rotation during the signal's flight.
//! - [`epoch_states`]: [`EpochStates`], every satellite's state of one epoch evaluated once and served by a
//!   second-order expansion to the rover SPP and both receivers' double-difference geometry.
//! - [`iono`]: Klobuchar ionosphere (IS-GPS-200 §20.3.3.5.2.5).
//! - [`tropo`]: Saastamoinen troposphere with a standard atmosphere.
//! - [`dop`]: dilutions of precision.
//! - [`spp`]: [`SppSolver`], weighted least-squares code positioning with the receiver clock.
//! - [`error`]: the error type, [`OrbitError`].
//!
//! Our own code throughout (the `rinex` crate's `nav` feature is not used). Units in names or doc comments;
//! angles in radians; times are [`rtkwave_core::GpsTime`] (GPST).

pub mod broadcast;
pub mod dop;
pub mod emission;
pub mod epoch_states;
pub mod error;
pub mod group_delay;
pub mod iono;
pub mod spp;
pub mod store;
pub mod tropo;

pub use dop::Dops;
pub use emission::{range_with_earth_rotation, rotate_earth, Emission};
pub use epoch_states::{CachedSat, EpochStates};
pub use error::OrbitError;
pub use group_delay::{clock_bias_for_s, ClockSignal};
pub use spp::{CodeCombination, SkipCounts, SppConfig, SppResidual, SppSeed, SppSolution, SppSolver};
pub use store::{EphemerisStore, SelectionPolicy, StableSelection};

#[cfg(test)]
#[path = "../tests/common/brdc.rs"]
mod test_support;
