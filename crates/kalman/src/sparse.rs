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

/// Leading columns considered for the dense part (the dynamic states: position, velocity, acceleration).
const DENSE_COLS_MAX: usize = 9;

/// H by rows: row i holds columns `col[ptr[i]..ptr[i+1]]` with values `val[..]`.
///
/// Besides, the leading columns `0..nd` that are nonzero in at least half of the rows (the position columns
/// of a DD model) are also kept as a dense m × nd block `hd`, and `split[i]` marks where row i's remaining
/// (sparse) columns start, so that products with H can run the dense part as a small gemm.
#[derive(Debug, Clone)]
pub(crate) struct RowSparse {
    m: usize,
    ptr: Vec<usize>,
    col: Vec<usize>,
    val: Vec<f64>,
    /// Per-row fill cursor of [`Self::build_from_dense`].
    next: Vec<usize>,
    nd: usize,
    hd: Vec<f64>,
    split: Vec<usize>,
    /// Whether every row has at most two sparse (≥ nd) entries; then, for the rows that have any
    /// (ascending, `pair_rows`), their (column, value) pairs padded with (0, 0.0), aligned with `pair_rows`.
    pairs: bool,
    pair_col: Vec<[usize; 2]>,
    pair_val: Vec<[f64; 2]>,
    pair_rows: Vec<usize>,
}

impl RowSparse {
    /// Room for `m_max` rows of `n_max` columns (every entry nonzero at worst).
    pub(crate) fn new(m_max: usize, n_max: usize) -> Self {
        let cap = m_max.max(1) * n_max.max(1);
        Self {
            m: 0,
            ptr: vec![0; m_max + 2],
            col: vec![0; cap],
            val: vec![0.0; cap],
            next: vec![0; m_max + 1],
            nd: 0,
            hd: vec![0.0; m_max.max(1) * DENSE_COLS_MAX],
            split: vec![0; m_max + 1],
            pairs: false,
            pair_col: Vec::with_capacity(m_max + 1),
            pair_val: Vec::with_capacity(m_max + 1),
            pair_rows: Vec::with_capacity(m_max + 1),
        }
    }

    /// When every row has at most two sparse entries: the rows that have any (ascending) and, aligned with
    /// them, their (column, value) pairs padded with (0, 0.0). Every column is < the built column count.
    #[inline]
    #[allow(clippy::type_complexity)]
    pub(crate) fn pairs(&self) -> Option<(&[usize], &[[usize; 2]], &[[f64; 2]])> {
        self.pairs.then_some((&self.pair_rows[..], &self.pair_col[..], &self.pair_val[..]))
    }

    /// Number of rows m.
    #[inline]
    pub(crate) fn rows(&self) -> usize {
        self.m
    }

    /// Copies the rows of `src` (the used part only; capacities must suffice, as for two of the same shape).
    pub(crate) fn copy_rows_from(&mut self, src: &RowSparse) {
        let m = src.m;
        let nnz = src.ptr[m];
        self.m = m;
        self.ptr[..=m].copy_from_slice(&src.ptr[..=m]);
        self.col[..nnz].copy_from_slice(&src.col[..nnz]);
        self.val[..nnz].copy_from_slice(&src.val[..nnz]);
    }

    /// Number of leading dense columns nd.
    #[inline]
    pub(crate) fn dense_cols(&self) -> usize {
        self.nd
    }

    /// The dense block H[:, ..nd] (column-major) and its column stride.
    #[inline]
    pub(crate) fn dense(&self) -> (&[f64], usize) {
        (&self.hd, self.ptr.len() - 2)
    }

    /// Columns ≥ nd of row i and their values.
    #[inline(always)]
    pub(crate) fn sparse_row(&self, i: usize) -> (&[usize], &[f64]) {
        let (a, b) = (self.split[i], self.ptr[i + 1]);
        (&self.col[a..b], &self.val[a..b])
    }

    /// Chooses nd and fills the dense block, the row splits and the pairs (after the rows are built; needed by
    /// [`Self::dense`], [`Self::sparse_row`] and [`Self::pairs`] only, i.e. by the Joseph-form update).
    pub(crate) fn finish(&mut self) {
        let m = self.m;
        let ld = self.ptr.len() - 2;
        let nnz = self.ptr[m];
        let mut counts = [0usize; DENSE_COLS_MAX];
        for &c in &self.col[..nnz] {
            if c < DENSE_COLS_MAX {
                counts[c] += 1;
            }
        }
        let nd = counts.iter().take_while(|&&k| k > 0 && 2 * k >= m).count();
        self.nd = nd;
        self.hd[..nd * ld].fill(0.0);
        self.pairs = true;
        self.pair_rows.clear();
        self.pair_col.clear();
        self.pair_val.clear();
        for i in 0..m {
            let (a, b) = (self.ptr[i], self.ptr[i + 1]);
            let (cols, vals) = (&self.col[a..b], &self.val[a..b]);
            let dense = cols.iter().take_while(|&&c| c < nd).count();
            for (&c, &v) in cols[..dense].iter().zip(vals) {
                self.hd[i + c * ld] = v;
            }
            self.split[i] = a + dense;
            let rest = b - a - dense;
            if rest > 2 {
                self.pairs = false;
            } else if rest > 0 && self.pairs {
                let (mut c, mut v) = ([0usize; 2], [0.0f64; 2]);
                c[..rest].copy_from_slice(&cols[dense..]);
                v[..rest].copy_from_slice(&vals[dense..]);
                self.pair_rows.push(i);
                self.pair_col.push(c);
                self.pair_val.push(v);
            }
        }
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
    pub(crate) fn build_from_dense(&mut self, h: MatRef<'_, f64>) -> Result<()> {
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

    /// Appends row `row` of a column-major H (`h`, stride `ld`) restricted to the columns `cols` (ascending):
    /// its nonzeros; a non-finite value is an error naming "H" (row-major index).
    #[inline]
    pub(crate) fn push_row_at(&mut self, n: usize, h: &[f64], ld: usize, row: usize, cols: &[u32]) -> Result<()> {
        let i = self.m;
        let mut at = self.ptr[i];
        let mut finite = true;
        for &c in cols {
            let c = c as usize;
            let v = h[row + c * ld];
            finite &= v.is_finite();
            self.col[at] = c;
            self.val[at] = v;
            at += usize::from(v != 0.0);
        }
        if !finite {
            let c = cols.iter().map(|&c| c as usize).find(|&c| !h[row + c * ld].is_finite()).unwrap_or(0);
            return Err(KalmanError::NonFinite { what: "H", index: i * n + c });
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
