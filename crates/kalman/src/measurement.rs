//! The linear(ised) measurement model handed to [`crate::KalmanFilter::update`]: innovations, design matrix H
//! and full measurement covariance R, in preallocated buffers.
//!
//! Model (EKF, one linearisation per epoch): y − h(x̂⁻) = H (x − x̂⁻) + e, e ~ N(0, R). The caller computes the
//! innovation "observed − computed" at the *predicted* state (after [`crate::KalmanFilter::predict`], which in
//! kinematic mode has already re-seeded the position) and the Jacobian H = ∂h/∂x there.
//!
//! # Double differences on single-difference ambiguities
//!
//! With single-difference (rover − base) ambiguities N_s in cycles, a carrier-phase double difference in
//! metres between satellite s and reference satellite r on a carrier of wavelength λ is
//!
//! Φ_DD = ρ_DD + λ (N_s − N_r) + e,  ρ_DD = (ρ_rov^s − ρ_base^s) − (ρ_rov^r − ρ_base^r),
//!
//! and since ∂ρ_rov^s/∂x_rov = −u^s (u = unit vector rover → satellite), its row of H is
//!
//! - columns 0..3 (rover position): −(u^s − u^r),
//! - column of N_s: +λ, column of N_r: −λ, everything else 0;
//!
//! a code double difference has the same geometry part and no ambiguity. That is exactly what
//! [`MeasurementModel::push_double_difference`] writes. The DD covariance R = D Q_SD Dᵀ is correlated through
//! the common reference (RTKLIB `ddcov()`); the caller fills it with [`MeasurementModel::set_r`].
//!
//! # Recorded sparsity
//!
//! The model records, per row, the columns written through [`MeasurementModel::set_h`] and
//! [`MeasurementModel::push_double_difference`] (up to 8 per row, columns ascending), so the update visits
//! only those entries (see `sparse`). A row with more columns, or every row once [`MeasurementModel::h_mut`]
//! has handed out a mutable view, is scanned in full instead: the result is the same either way.

use faer::{MatMut, MatRef};

use crate::dense::Buf;
use crate::error::{KalmanError, Result};
use crate::sparse::RowSparse;

/// Columns recorded per row before the row is treated as dense.
const ROW_PATTERN_MAX: usize = 8;
/// `row_nnz` marker: the row's nonzeros are not recorded (scan it).
const ROW_DENSE: u8 = u8::MAX;

/// Ambiguity columns of one carrier-phase double difference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DdAmbiguityColumns {
    /// State index of the satellite's single-difference ambiguity.
    pub satellite_index: usize,
    /// State index of the reference satellite's single-difference ambiguity.
    pub reference_index: usize,
    /// Carrier wavelength, m.
    pub wavelength_m: f64,
}

/// Preallocated m × n measurement model: innovation vector, design matrix H and covariance R.
#[derive(Debug, Clone)]
pub struct MeasurementModel {
    m: usize,
    n: usize,
    innovation: Vec<f64>,
    h: Buf,
    r: Buf,
    /// Per row: number of recorded columns, or [`ROW_DENSE`].
    row_nnz: Vec<u8>,
    /// Per row: the recorded columns (ascending), `ROW_PATTERN_MAX` slots per row.
    row_cols: Vec<u32>,
    /// Per column j of R: the last row (≥ j) that may hold a nonzero of the lower triangle, i.e. every
    /// nonzero R[a, j] with a ≥ j has a ≤ `r_last[j]` (j itself when the column is diagonal). Conservative
    /// (a value overwritten by zero stays counted). It gives R's block-diagonal structure
    /// ([`Self::r_blocks`]), what `begin` must clear, and where the update checks R.
    r_last: Vec<usize>,
}

impl MeasurementModel {
    /// Room for `max_measurements` rows and `max_states` columns.
    pub fn with_capacity(max_measurements: usize, max_states: usize) -> Self {
        Self {
            m: 0,
            n: 0,
            innovation: vec![0.0; max_measurements.max(1)],
            h: Buf::new(max_measurements, max_states),
            r: Buf::new(max_measurements, max_measurements),
            row_nnz: vec![0; max_measurements.max(1)],
            row_cols: vec![0; max_measurements.max(1) * ROW_PATTERN_MAX],
            r_last: (0..max_measurements.max(1)).collect(),
        }
    }

    /// Starts a new epoch's model with `n_states` columns (the filter state's [`crate::FilterState::dim`])
    /// and no rows.
    pub fn begin(&mut self, n_states: usize) -> Result<()> {
        if n_states > self.h.cols_max() {
            return Err(KalmanError::CapacityExceeded {
                what: "measurement model columns (states)",
                capacity: self.h.cols_max(),
                requested: n_states,
            });
        }
        // R is zero outside the diagonal blocks of the last epoch's structure (so a new row and column start
        // at zero): clear those blocks only, column by column (for the DD model: 4 blocks of ≈ 7 × 7 instead
        // of the whole m × m block, let alone the buffer's columns).
        let rs = self.r.rows_max();
        let m_old = self.m;
        let rd = self.r.as_mut_slice();
        let mut s = 0;
        while s < m_old {
            let e = block_end(&self.r_last[..m_old], s);
            for j in s..=e {
                rd[j * rs + s..j * rs + e + 1].iter_mut().for_each(|v| *v = 0.0);
                self.r_last[j] = j;
            }
            s = e + 1;
        }
        self.m = 0;
        self.n = n_states;
        Ok(())
    }

    /// Appends a row with the given innovation (observed − computed) and an all-zero H row; returns its index.
    /// The new row and column of R are zeroed.
    pub fn push_row(&mut self, innovation: f64) -> Result<usize> {
        if self.m >= self.h.rows_max() {
            return Err(KalmanError::CapacityExceeded {
                what: "measurements",
                capacity: self.h.rows_max(),
                requested: self.m + 1,
            });
        }
        let i = self.m;
        self.m += 1;
        self.innovation[i] = innovation;
        // Clear what the row's previous occupant left in H: outside the recorded columns a row is zero.
        let stride = self.h.rows_max();
        let hd = self.h.as_mut_slice();
        match self.row_nnz[i] {
            ROW_DENSE => {
                for v in hd.iter_mut().skip(i).step_by(stride) {
                    *v = 0.0;
                }
            }
            k => {
                for &c in &self.row_cols[i * ROW_PATTERN_MAX..i * ROW_PATTERN_MAX + usize::from(k)] {
                    hd[i + c as usize * stride] = 0.0;
                }
            }
        }
        self.row_nnz[i] = 0;
        // The new row and column of R are already zero (see `begin`).
        Ok(i)
    }

    /// Appends one double-difference row (see the module docs): geometry −(u_sat − u_ref) on the position
    /// columns 0..3 and, for carrier phase, +λ / −λ on the two single-difference ambiguity columns.
    ///
    /// `los_sat` / `los_ref` are the unit vectors rover → satellite (ECEF); `innovation_m` is observed −
    /// computed in metres.
    pub fn push_double_difference(
        &mut self,
        innovation_m: f64,
        los_sat: [f64; 3],
        los_ref: [f64; 3],
        ambiguity: Option<DdAmbiguityColumns>,
    ) -> Result<usize> {
        if self.n < 3 {
            return Err(KalmanError::DimensionMismatch {
                what: "measurement model columns (need the 3 position states)",
                expected: 3,
                got: self.n,
            });
        }
        if let Some(a) = ambiguity {
            for idx in [a.satellite_index, a.reference_index] {
                if idx < 3 || idx >= self.n {
                    return Err(KalmanError::DimensionMismatch {
                        what: "ambiguity column index (must be a state index >= 3 and < n)",
                        expected: self.n,
                        got: idx,
                    });
                }
            }
            if a.satellite_index == a.reference_index {
                return Err(KalmanError::DimensionMismatch {
                    what: "DD ambiguity columns (satellite and reference must differ)",
                    expected: a.reference_index,
                    got: a.satellite_index,
                });
            }
        }
        let i = self.push_row(innovation_m)?;
        for k in 0..3 {
            self.h.set(i, k, -(los_sat[k] - los_ref[k]));
            self.record(i, k);
        }
        if let Some(a) = ambiguity {
            self.h.set(i, a.satellite_index, a.wavelength_m);
            self.h.set(i, a.reference_index, -a.wavelength_m);
            self.record(i, a.satellite_index);
            self.record(i, a.reference_index);
        }
        Ok(i)
    }

    /// Number of rows m.
    pub fn rows(&self) -> usize {
        self.m
    }

    /// Number of columns n.
    pub fn cols(&self) -> usize {
        self.n
    }

    /// Sets H[row, col].
    pub fn set_h(&mut self, row: usize, col: usize, value: f64) -> Result<()> {
        self.check_index("H row", row, self.m)?;
        self.check_index("H column", col, self.n)?;
        self.h.set(row, col, value);
        self.record(row, col);
        Ok(())
    }

    /// Sets R[i, j] and R[j, i] (R is symmetric).
    pub fn set_r(&mut self, i: usize, j: usize, value: f64) -> Result<()> {
        self.check_index("R row", i, self.m)?;
        self.check_index("R column", j, self.m)?;
        self.r.set(i, j, value);
        self.r.set(j, i, value);
        // NaN counts as nonzero (NaN != 0 is true): the update's finiteness check then sees it.
        if value != 0.0 {
            let (a, b) = (i.max(j), i.min(j));
            self.r_last[b] = self.r_last[b].max(a);
        }
        Ok(())
    }

    /// Fills all of R from `cov(a, b)`, evaluated once per pair b ≤ a (lower triangle) and mirrored: the
    /// m(m+1)/2-call equivalent of calling [`Self::set_r`] for every (a, b). When R is known to be block
    /// diagonal, [`Self::set_r_block_with`] per block evaluates only the pairs inside the blocks.
    pub fn set_r_with(&mut self, mut cov: impl FnMut(usize, usize) -> f64) {
        let m = self.m;
        let rs = self.r.rows_max();
        let rd = self.r.as_mut_slice();
        for b in 0..m {
            let mut last = b;
            for a in b..m {
                let v = cov(a, b);
                rd[a + b * rs] = v;
                rd[b + a * rs] = v;
                // NaN counts as nonzero (NaN != 0 is true): the update's finiteness check then sees it.
                if v != 0.0 {
                    last = a;
                }
            }
            self.r_last[b] = last;
        }
    }

    /// Fills the diagonal block `rows` × `rows` of R from `cov(a, b)` (a, b model rows in `rows`), evaluated
    /// once per pair b ≤ a and mirrored: [`Self::set_r`] for every pair of the block, without evaluating the
    /// pairs outside it. The rest of R keeps its values (zero after [`Self::begin`] unless set since), so
    /// calling this once per block of a block-diagonal R (a DD model: one block per carrier and kind, the
    /// rows of each block consecutive) gives the R of [`Self::set_r_with`] at a fraction of the calls
    /// (engine UPC L1+L2 epochs: 4 blocks of ≈ 8 rows, 144 instead of 528 pairs).
    ///
    /// Errors if `rows` does not lie within the model's rows.
    pub fn set_r_block_with(
        &mut self,
        rows: core::ops::Range<usize>,
        mut cov: impl FnMut(usize, usize) -> f64,
    ) -> Result<()> {
        let (s, e) = (rows.start, rows.end);
        if s > e || e > self.m {
            return Err(KalmanError::DimensionMismatch { what: "R block rows (end)", expected: self.m, got: e });
        }
        let rs = self.r.rows_max();
        let rd = self.r.as_mut_slice();
        for b in s..e {
            let mut last = b;
            for a in b..e {
                let v = cov(a, b);
                rd[a + b * rs] = v;
                rd[b + a * rs] = v;
                // NaN counts as nonzero, as in `set_r_with`.
                if v != 0.0 {
                    last = a;
                }
            }
            self.r_last[b] = self.r_last[b].max(last);
        }
        Ok(())
    }

    /// Sets the innovation of row i.
    pub fn set_innovation(&mut self, i: usize, value: f64) -> Result<()> {
        self.check_index("innovation", i, self.m)?;
        self.innovation[i] = value;
        Ok(())
    }

    /// Innovation vector (length m).
    pub fn innovation(&self) -> &[f64] {
        &self.innovation[..self.m]
    }

    /// H (m × n).
    pub fn h(&self) -> MatRef<'_, f64> {
        self.h.view(self.m, self.n)
    }

    /// Mutable H (m × n). The rows' recorded columns are forgotten (any entry may change through the view):
    /// the next update scans these rows in full.
    pub fn h_mut(&mut self) -> MatMut<'_, f64> {
        self.row_nnz[..self.m].fill(ROW_DENSE);
        self.h.view_mut(self.m, self.n)
    }

    /// R (m × m).
    pub fn r(&self) -> MatRef<'_, f64> {
        self.r.view(self.m, self.m)
    }

    /// Mutable R (m × m). Any entry may change through the view: R's recorded structure becomes dense.
    pub fn r_mut(&mut self) -> MatMut<'_, f64> {
        let m = self.m;
        self.r_last[..m].fill(m.saturating_sub(1));
        self.r.view_mut(self.m, self.m)
    }

    /// The block-diagonal structure of R recorded while it was filled: for every column j < m the last row
    /// that may hold a nonzero (≥ j); see [`block_end`].
    pub(crate) fn r_last(&self) -> &[usize] {
        &self.r_last[..self.m]
    }

    /// Records column `col` of row `row` as possibly nonzero (kept ascending; the row turns dense when full).
    #[inline]
    fn record(&mut self, row: usize, col: usize) {
        let k = self.row_nnz[row];
        if k == ROW_DENSE {
            return;
        }
        let k = usize::from(k);
        let c = col as u32;
        let slots = &mut self.row_cols[row * ROW_PATTERN_MAX..(row + 1) * ROW_PATTERN_MAX];
        // Columns usually arrive ascending: append.
        if k < ROW_PATTERN_MAX && (k == 0 || slots[k - 1] < c) {
            slots[k] = c;
            self.row_nnz[row] = (k + 1) as u8;
            return;
        }
        let mut pos = k;
        while pos > 0 && slots[pos - 1] > c {
            pos -= 1;
        }
        if pos > 0 && slots[pos - 1] == c {
            return;
        }
        if k == ROW_PATTERN_MAX {
            self.row_nnz[row] = ROW_DENSE;
            return;
        }
        // Insert at `pos` by adjacent swaps (at most 7; a `copy_within` would be a memmove call).
        slots[k] = c;
        let mut q = k;
        while q > pos {
            slots.swap(q, q - 1);
            q -= 1;
        }
        self.row_nnz[row] = (k + 1) as u8;
    }

    /// R's backing storage and column stride (entries outside the leading m × m block are zero).
    pub(crate) fn r_data(&self) -> (&[f64], usize) {
        (self.r.as_slice(), self.r.rows_max())
    }

    /// The nonzeros of H by row, from the recorded columns (rows marked dense are scanned).
    pub(crate) fn fill_sparse(&self, sp: &mut RowSparse) -> Result<()> {
        let (m, n) = (self.m, self.n);
        sp.begin(m, n)?;
        for i in 0..m {
            let k = self.row_nnz[i];
            if k == ROW_DENSE {
                sp.push_row(n, (0..n).map(|j| (j, self.h.get(i, j))))?;
            } else {
                let cols = &self.row_cols[i * ROW_PATTERN_MAX..i * ROW_PATTERN_MAX + usize::from(k)];
                sp.push_row_at(n, self.h.as_slice(), self.h.rows_max(), i, cols)?;
            }
        }
        Ok(())
    }

    fn check_index(&self, what: &'static str, i: usize, len: usize) -> Result<()> {
        if i < len {
            Ok(())
        } else {
            Err(KalmanError::DimensionMismatch { what, expected: len, got: i })
        }
    }
}

/// End (inclusive) of the diagonal block of a symmetric matrix that starts at row/column `s`, given per column
/// j the last row `last[j]` ≥ j of its lower-triangle nonzeros: the smallest e ≥ s with `last[j]` ≤ e for
/// every j in s..=e. Consecutive blocks partition the matrix; it is zero outside them.
#[inline]
pub(crate) fn block_end(last: &[usize], s: usize) -> usize {
    let mut e = last[s];
    let mut j = s + 1;
    while j <= e {
        e = e.max(last[j]);
        j += 1;
    }
    e.min(last.len() - 1)
}
