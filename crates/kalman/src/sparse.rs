//! The nonzeros of the design matrix H by row (compressed sparse rows), the form the update works on.
//!
//! A double-difference row has at most 5 nonzeros (3 position columns and ±λ on two ambiguity columns;
//! 8 with unused velocity/acceleration states still ≤ 5), so P Hᵀ, H P Hᵀ and the residuals cost
//! O(nnz · n) instead of O(m · n²). The pattern is exactly the set of nonzero entries, columns ascending in
//! each row, whichever way H was given ([`crate::MeasurementModel`]'s recorded columns or a dense view), so
//! [`crate::KalmanFilter::update`] and [`crate::KalmanFilter::update_with`] on the same H compute the same
//! numbers bit for bit.

use faer::MatRef;

use crate::error::{KalmanError, Result};

/// H by rows: row i holds columns `col[ptr[i]..ptr[i+1]]` with values `val[..]`.
#[derive(Debug, Clone)]
pub(crate) struct RowSparse {
    m: usize,
    ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    /// Per-row fill cursor of [`Self::from_dense`].
    next: Vec<usize>,
}

impl RowSparse {
    /// Room for `m_max` rows of `n_max` columns (every entry nonzero at worst).
    pub(crate) fn new(m_max: usize, n_max: usize) -> Self {
        let cap = m_max.max(1) * n_max.max(1);
        Self { m: 0, ptr: vec![0; m_max + 2], col: vec![0; cap], val: vec![0.0; cap], next: vec![0; m_max + 1] }
    }

    /// Columns and values of row i.
    #[inline(always)]
    pub(crate) fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let (a, b) = (self.ptr[i], self.ptr[i + 1]);
        (&self.col[a..b], &self.val[a..b])
    }

    /// (H x)_i for every row, subtracted from `y`: y ← y − H x.
    #[inline(always)]
    pub(crate) fn sub_mul_vec(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.m) {
            let (c, v) = self.row(i);
            let mut s = 0.0;
            for (&j, &h) in c.iter().zip(v) {
                s += h * x[j];
            }
            *yi -= s;
        }
    }

    /// Builds the pattern from a dense m × n view, checking every entry is finite (error names "H" and the
    /// row-major index of the first non-finite entry in column order).
    pub(crate) fn from_dense(&mut self, h: MatRef<'_, f64>) -> Result<()> {
        let (m, n) = (h.nrows(), h.ncols());
        self.check_capacity(m, n)?;
        self.m = m;
        self.ptr[..=m].fill(0);
        // Pass 1: count per row (column by column: contiguous for a column-major view).
        for j in 0..n {
            for_col(h, j, |i, v| {
                if !v.is_finite() {
                    return Err(KalmanError::NonFinite { what: "H", index: i * n + j });
                }
                if v != 0.0 {
                    self.ptr[i + 1] += 1;
                }
                Ok(())
            })?;
        }
        for i in 0..m {
            self.ptr[i + 1] += self.ptr[i];
        }
        self.next[..m].copy_from_slice(&self.ptr[..m]);
        // Pass 2: fill, columns ascending within each row.
        for j in 0..n {
            for_col(h, j, |i, v| {
                if v != 0.0 {
                    let at = self.next[i];
                    self.col[at] = j;
                    self.val[at] = v;
                    self.next[i] = at + 1;
                }
                Ok(())
            })?;
        }
        Ok(())
    }

    /// Starts an incremental build of `m` rows with `n` columns (see [`Self::push_row`]).
    pub(crate) fn begin(&mut self, m: usize, n: usize) -> Result<()> {
        self.check_capacity(m, n)?;
        self.m = 0;
        self.ptr[0] = 0;
        Ok(())
    }

    /// Appends a row from its candidate (column, value) entries, columns ascending; zeros are dropped and
    /// non-finite values are an error naming "H" with the row-major index `row * n + column`.
    #[inline]
    pub(crate) fn push_row(&mut self, n: usize, entries: impl Iterator<Item = (usize, f64)>) -> Result<()> {
        let i = self.m;
        let mut at = self.ptr[i];
        for (j, v) in entries {
            if !v.is_finite() {
                return Err(KalmanError::NonFinite { what: "H", index: i * n + j });
            }
            if v != 0.0 {
                self.col[at] = j;
                self.val[at] = v;
                at += 1;
            }
        }
        self.m = i + 1;
        self.ptr[i + 1] = at;
        Ok(())
    }

    fn check_capacity(&self, m: usize, n: usize) -> Result<()> {
        if m + 1 >= self.ptr.len() || m * n > self.col.len() {
            return Err(KalmanError::CapacityExceeded {
                what: "design matrix entries (measurements × states)",
                capacity: self.col.len(),
                requested: m * n,
            });
        }
        Ok(())
    }
}

/// Calls `f(i, h[i, j])` for every row of column j, through a slice when the column is contiguous.
#[inline]
fn for_col(h: MatRef<'_, f64>, j: usize, mut f: impl FnMut(usize, f64) -> Result<()>) -> Result<()> {
    match h.col(j).try_as_col_major() {
        Some(c) => {
            for (i, &v) in c.as_slice().iter().enumerate() {
                f(i, v)?;
            }
        }
        None => {
            for i in 0..h.nrows() {
                f(i, h[(i, j)])?;
            }
        }
    }
    Ok(())
}
