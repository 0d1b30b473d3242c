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
//! | [`filter`] | [`KalmanFilter`]: predict, measurement update (Cholesky or Joseph form, [`CovarianceUpdate`]), LOM test and w-tests |
//! | [`lambda`] | LAMBDA / MLAMBDA integer least squares, ratio, bootstrapped success rate |
//! | [`resolve`] | DD ambiguities from SD states, ratio test, partial fixing, fixed solution, fix-and-hold |
//! | [`stats`] | χ² quantile, regularised gamma, normal distribution, erf |
//! | [`error`] | [`KalmanError`] |
//! | `sequential` (private) | the default update, block by block of R (rank-t form for blocks touching few columns) |
//! | `sparse` (private) | H by rows of nonzeros, its dense position block and ambiguity pairs |
//! | `kernels` (private) | hand-written small dense kernels (blocked product, Cholesky, triangular solves) |
//! | `dense` (private) | preallocated column-major buffers |
//!
//! Typical epoch: [`KalmanFilter::predict`] → add/reset/remove ambiguities on the [`FilterState`] → fill a
//! [`MeasurementModel`] → [`KalmanFilter::update`] → [`KalmanFilter::resolve`] → optionally
//! [`KalmanFilter::hold`]. All scratch is preallocated: none of these allocates in steady state.
//!
//! Performance (see `README.md` in this crate for the method and the figures): the update works on the
//! nonzeros of H with hand-written kernels (AVX2 when available, identical results), 9-satellite L1+L2 in
//! ≈ 7.6 µs including the model fill (was ≈ 20 µs); LAMBDA for 16 ambiguities ≈ 9 µs (was ≈ 16 µs),
//! bit-identical to the previous solver. On the engine's UPC L1+L2 epochs (README, second round) the update
//! and resolve path went from ≈ 254 000 to ≈ 188 000 instructions per epoch, then (third round: P̌ on
//! request, Q_â in one pass, fixed-size factorisations of the R blocks) to ≈ 171 000.
//!
//! ```
//! use rtkwave_kalman::*;
//!
//! const L1_M: f64 = 0.190_293_672_798_364_9;
//! let mut cfg = FilterConfig::new(Dynamics::Kinematic { position_variance_m2: 900.0 });
//! cfg.max_ambiguities = 4;
//! cfg.max_measurements = 8;
//! let mut kf = KalmanFilter::new(cfg)?;
//! let mut st = kf.initial_state([0.0; 3], 100.0)?;
//! let mut model = kf.measurement_model();
//! // One epoch: re-seed the position, add the SD ambiguities (cycles) of the reference r and satellite s.
//! kf.predict(&mut st, &Prediction { position_seed_m: Some([0.0; 3]), ..Prediction::new(1.0) })?;
//! let (r, s) = (AmbiguityKey(10), AmbiguityKey(11));
//! st.add_ambiguity(r, 0.0, 900.0)?;
//! st.add_ambiguity(s, 0.0, 900.0)?;
//! let (u_r, u_s) = ([0.0, 0.0, 1.0], [0.6, 0.0, 0.8]);
//! model.begin(st.dim())?;
//! // Code DD and phase DD (observed − computed, metres); phase row: +λ on N_s, −λ on N_r.
//! let cols = DdAmbiguityColumns {
//!     satellite_index: st.ambiguity_index(s).unwrap(),
//!     reference_index: st.ambiguity_index(r).unwrap(),
//!     wavelength_m: L1_M,
//! };
//! model.push_double_difference(0.42, u_s, u_r, None)?;
//! model.push_double_difference(0.40, u_s, u_r, Some(cols))?;
//! model.set_r(0, 0, 2.0 * 0.18)?; // D Q_SD Dᵀ with σ²_SD = 0.18 m² (code) …
//! model.set_r(1, 1, 2.0 * 1.8e-5)?; // … and 1.8e-5 m² (phase)
//! let out = kf.update(&mut st, &model)?;
//! assert_eq!(out.len(), 2);
//! assert!(out.lom >= 0.0 && out.lom_critical > 0.0);
//! // One DD ambiguity is too few to resolve with the default `min_ambiguities = 2`.
//! let fix = kf.resolve(&st, &[DdAmbiguity { satellite: s, reference: r, priority: 0.8 }])?;
//! assert_eq!(fix.status, FixStatus::TooFewAmbiguities);
//! # Ok::<(), KalmanError>(())
//! ```

// `!(x > 0.0)` is used deliberately throughout: it is true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod dense;
pub mod dynamics;
pub mod error;
pub mod filter;
mod kernels;
pub mod lambda;
pub mod measurement;
pub mod resolve;
mod sequential;
mod sparse;
pub mod state;
pub mod stats;

pub use dynamics::{enu_to_ecef_rotation, rotate_psd, Dynamics};
pub use error::{KalmanError, Result};
pub use faer;
pub use filter::{CovarianceUpdate, FilterConfig, KalmanFilter, Prediction, UpdateOutput};
pub use lambda::{bootstrap_success_rate, IlsSummary, Lambda, RATIO_MAX};
pub use measurement::{DdAmbiguityColumns, MeasurementModel};
pub use resolve::{AmbiguityConfig, DdAmbiguity, FixOutput, FixStatus, PartialFixing};
pub use state::{AmbiguityKey, FilterState};
