//! # rtkwave-differencing
//!
//! Between the orbits and the filter: from a base and a rover [`rtkwave_core::ObsEpoch`], satellite states and
//! the two receiver positions (base known, rover approximate) to a [`DdEpoch`] of double differences (DD)
//! `DD(r, s) = SD(s) − SD(r)`, `SD = rover − base`, of carrier phase and pseudorange, with their geometry,
//! design rows, correlated covariance and cycle-slip flags (de Souza, Monico & Pagamisse 2009, eqs. 2.4–2.5;
//! RTKLIB `relpos`/`ddres`/`ddcov` for the conventions).
//!
//! - [`ids`]: [`FreqId`] (constellation + band), [`DdKind`] (phase / code), [`PairId`] (reference, satellite,
//!   frequency), the stable key of a DD.
//! - [`config`]: [`DdConfig`]: signals with attribute priorities, elevation mask, weighting
//!   σ² = a² + b²/sin²e, reference hysteresis, slip thresholds, epoch tolerance.
//! - [`source`]: [`SatelliteSource`], how satellite states come in (any closure, the orbit crate's store, or
//!   [`CachedEphemerides`]: the store through one epoch's table of states).
//! - [`geometry`]: per-receiver timing (emission time, Sagnac), range, line of sight, elevation, clock.
//! - [`matching`]: [`match_epochs`], nearest-time pairing of base and rover tags.
//! - [`obs_scan`]: the observables of a satellite the differencer uses, found in one pass over its signals, and
//!   the plan of that choice per pair of receiver signal lists ([`obs_scan::PairPlan`]).
//! - [`slip`]: [`SlipDetector`] and [`SlipFlags`]: LLI, geometry-free, phase-minus-code, Doppler.
//! - [`reference`](mod@reference): [`choose_reference`], the highest satellite, changed only when needed.
//! - [`rereference`](mod@rereference): [`rereference()`], DD series re-expressed under a new reference.
//! - [`epoch`]: the output, [`DdEpoch`] with [`DdObs`], [`DdGroup`], [`SdObs`], [`SatStatus`].
//! - [`differencer`]: [`Differencer`], the reusable builder (no allocation per epoch in steady state).
//!
//! Units: metres unless named (`_cycles`, `_s`, `_rad`); times GPST.

pub mod config;
pub mod differencer;
pub mod epoch;
pub mod error;
pub mod geometry;
pub mod ids;
pub mod matching;
pub mod obs_scan;
pub mod reference;
pub mod rereference;
pub mod slip;
pub mod source;

pub use config::{DdConfig, MaskAt, NoiseModel, ReferencePolicy, SignalSpec, SlipConfig, SnrWeighting, Weighting};
pub use differencer::{Differencer, ReceiverInput};
pub use epoch::{DdEpoch, DdGroup, DdObs, ReferenceChange, ReferenceChangeReason, SatStatus, SdObs};
pub use error::DifferencingError;
pub use geometry::SatGeometry;
pub use ids::{DdKind, FreqId, PairId};
pub use matching::{match_epochs, EpochMatch};
pub use reference::choose_reference;
pub use rereference::rereference;
pub use slip::{SlipDetector, SlipFlags};
pub use source::{CachedEphemerides, SatelliteSource};
