//! # rtkwave-kalman
//!
//! Extended Kalman filter for relative (RTK) positioning with float and fixed carrier-phase ambiguities,
//! independent of RINEX and of any GNSS observation type: the caller supplies a linearised measurement model
//! (innovations, design matrix, full covariance) and gets back the float state, innovation statistics and
//! the LAMBDA-fixed solution.
//!
//! | module | concept |
//! |---|---|
//! | [`state`] | [`FilterState`]: x, P and the single-difference ambiguity bookkeeping, one `Clone` value |
//! | [`dynamics`] | rover models (static, kinematic, constant velocity / acceleration), ENU process noise |
//! | [`measurement`] | [`MeasurementModel`]: innovation, H, R; the DD-on-SD-ambiguity row mapping |
//! | [`filter`] | [`KalmanFilter`]: predict, Joseph-form update, LOM test and w-tests |
//! | [`lambda`] | LAMBDA / MLAMBDA integer least squares, ratio, bootstrapped success rate |
//! | [`resolve`] | DD ambiguities from SD states, ratio test, partial fixing, fixed solution, fix-and-hold |
//! | [`stats`] | χ² quantile, regularised gamma, normal distribution |
//! | [`error`] | [`KalmanError`] |
//!
//! Typical epoch: [`KalmanFilter::predict`] → add/reset/remove ambiguities on the [`FilterState`] → fill a
//! [`MeasurementModel`] → [`KalmanFilter::update`] → [`KalmanFilter::resolve`] → optionally
//! [`KalmanFilter::hold`]. All scratch is preallocated: none of these allocates in steady state.

// `!(x > 0.0)` is used deliberately throughout: it is true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod dense;
pub mod dynamics;
pub mod error;
pub mod filter;
pub mod lambda;
pub mod measurement;
pub mod resolve;
pub mod state;
pub mod stats;

pub use dynamics::{enu_to_ecef_rotation, rotate_psd, Dynamics};
pub use error::{KalmanError, Result};
pub use faer;
pub use filter::{FilterConfig, KalmanFilter, Prediction, UpdateOutput};
pub use lambda::{bootstrap_success_rate, IlsSummary, Lambda, RATIO_MAX};
pub use measurement::{DdAmbiguityColumns, MeasurementModel};
pub use resolve::{AmbiguityConfig, DdAmbiguity, FixOutput, FixStatus, PartialFixing};
pub use state::{AmbiguityKey, FilterState};
