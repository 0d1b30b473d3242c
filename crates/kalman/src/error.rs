//! The crate's error type.

use crate::state::AmbiguityKey;

/// Everything that can go wrong in the filter, the ambiguity bookkeeping and LAMBDA.
///
/// Every numeric entry point validates its input (finite values, dimensions, capacities) and returns one of
/// these instead of panicking. An update or resolve that fails leaves the [`crate::FilterState`] untouched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KalmanError {
    /// Two operands do not fit together (e.g. H has the wrong number of columns).
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// Which operand.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Actual size.
        got: usize,
    },
    /// A preallocated capacity (states, measurements, ambiguities) would be exceeded.
    #[error("capacity exceeded for {what}: capacity {capacity}, requested {requested}")]
    CapacityExceeded {
        /// Which capacity.
        what: &'static str,
        /// Configured maximum.
        capacity: usize,
        /// Requested size.
        requested: usize,
    },
    /// A matrix that must be symmetric positive definite is not (Cholesky / LᵀDL pivot ≤ 0).
    #[error("{matrix} is not positive definite (pivot {pivot} of {dim} is not > 0)")]
    NotPositiveDefinite {
        /// Which matrix (e.g. "innovation covariance S = H P Hᵀ + R").
        matrix: &'static str,
        /// Index of the failing pivot.
        pivot: usize,
        /// Matrix dimension.
        dim: usize,
    },
    /// A NaN or infinity in the input.
    #[error("non-finite value in {what} at index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Flat index (row-major for vectors, `row * ncols + col` for matrices).
        index: usize,
    },
    /// A scalar parameter is out of its valid range.
    #[error("invalid parameter {what} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        what: &'static str,
        /// Offending value.
        value: f64,
        /// Valid range.
        reason: &'static str,
    },
    /// An ambiguity key is already present in the state.
    #[error("ambiguity {0:?} already in the state")]
    DuplicateAmbiguity(AmbiguityKey),
    /// An ambiguity key is not in the state.
    #[error("ambiguity {0:?} not in the state")]
    UnknownAmbiguity(AmbiguityKey),
    /// The integer search did not find two candidates within its iteration limit.
    #[error("LAMBDA search found {found} of 2 candidates within {iterations} iterations")]
    SearchFailed {
        /// Candidates found.
        found: usize,
        /// Iterations spent.
        iterations: usize,
    },
    /// `hold` was called without an accepted fix from the last `resolve`.
    #[error("fix-and-hold requested but the last resolve produced no accepted fix")]
    NoFixToHold,
}

/// Result alias of this crate.
pub type Result<T> = core::result::Result<T, KalmanError>;

/// Returns an error naming the first non-finite entry of `values`.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    if crate::kernels::all_finite(values) {
        return Ok(());
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(KalmanError::NonFinite { what, index }),
        None => Ok(()),
    }
}
