//! # rtkwave-sim
//!
//! The simulator of the validation design (METHOD-NOTES §6): a scenario TOML becomes base and rover
//! RINEX 3.04 observation files, a GPS navigation file and the truth (positions, clocks, integer
//! ambiguities, injected events), so that the engine can be checked against known answers through the same
//! door as real data.
//!
//! - [`scenario`]: [`Scenario`], the serde schema (`from_toml_str`, `load`), with METHOD-NOTES defaults.
//! - [`constellation`]: the nominal 24-slot constellation (SPS PS Table 3-1) as equivalent ephemerides.
//! - [`geometry`]: [`SatelliteSource`] (IS-GPS-200 orbits through `rtkwave-orbit`), light time with Sagnac.
//! - [`trajectory`]: the rover on the 14.98 m circle, segment by segment.
//! - [`multipath`]: the plate reflector, image-antenna model, carrier and DLL code errors.
//! - [`signals`]: RINEX codes and constants per band.
//! - [`rng`]: the deterministic xoshiro256** generator and its independent streams.
//! - [`simulate`]: the epoch loop, [`simulate()`] → [`Simulation`].
//! - [`truth`]: truth epochs, ambiguity arcs, events, multipath samples.
//! - [`obsfile`], [`navfile`], [`fmt`]: RINEX 3.04 writers (and the nav reader for broadcast geometry).
//! - [`write`](mod@write): [`write()`] a simulation to a folder (atomic; optional gzip).
//! - [`run`]: [`run_simulate`], the one call behind `rtkwave simulate`.
//! - [`error`][]: [`SimError`].

pub mod constellation;
pub mod error;
pub mod fmt;
pub mod geometry;
pub mod multipath;
pub mod navfile;
pub mod obsfile;
pub mod rng;
pub mod run;
pub mod scenario;
pub mod signals;
pub mod simulate;
pub mod trajectory;
pub mod truth;
pub mod write;

pub use error::SimError;
pub use geometry::{BroadcastOrbits, SatelliteSource};
pub use run::{run_simulate, SimReport};
pub use scenario::{Band, Receiver, Scenario};
pub use simulate::{simulate, simulate_with, NavSource, Simulation};
pub use truth::{AmbiguityArc, EventKind, MultipathSample, SimEvent, TruthEpoch};
pub use write::write;
