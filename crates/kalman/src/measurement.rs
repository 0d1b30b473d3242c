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
//! only those entries (see `sparse`). [`MeasurementModel::push_dd_row`] writes a whole DD row (innovation,
//! the 3 geometry entries, the two ambiguity entries) and its pattern in one call, with the state and errors
//! of `push_row` + `set_h` ×3–5 (tested against that sequence): the engine epoch's H fill
//! (`examples/profile engine_fill` vs `engine_fill_seq`, 24 rows, callgrind) 8.3k → 1.6k instructions
//! (push_row 2.0k + set_h/record 6.3k → push_dd_row inlined, ≈ 67 per row). A row with more columns, or
//! every row once [`MeasurementModel::h_mut`] has handed out a mutable view, is scanned in full instead: the
//! result is the same either way.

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
    #[inline]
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

    /// Appends one row of a double difference in one call: innovation `innovation_m`, H = `design` on the
    /// position columns 0..3 and, for carrier phase, `ambiguity = Some((col_s, value_s, col_r, value_r))`
    /// (the satellite's and the reference's single-difference ambiguity columns with +λ and −λ); returns the
    /// row index.
    ///
    /// The model is left exactly as by [`Self::push_row`]`(innovation_m)` followed by
    /// [`Self::set_h`]`(row, k, design[k])` for k = 0, 1, 2 and then `set_h(row, col_s, value_s)`,
    /// `set_h(row, col_r, value_r)`: the same H, recorded columns, innovation and, for bad columns, the same
    /// error with the same partial row (tested against that sequence). The common case (n ≥ 3, two distinct
    /// ambiguity columns in 3..n) is validated once and written in one go: the columns 0, 1, 2, min, max
    /// recorded directly instead of five ascending-insertion `record` calls behind five index checks; any
    /// other input takes the call sequence itself.
    #[inline]
    pub fn push_dd_row(
        &mut self,
        innovation_m: f64,
        design: [f64; 3],
        ambiguity: Option<(usize, f64, usize, f64)>,
    ) -> Result<usize> {
        let n = self.n;
        let fast = n >= 3
            && match ambiguity {
                None => true,
                Some((cs, _, cr, _)) => cs >= 3 && cr >= 3 && cs < n && cr < n && cs != cr,
            };
        if !fast {
            let i = self.push_row(innovation_m)?;
            for (k, &v) in design.iter().enumerate() {
                self.set_h(i, k, v)?;
            }
            if let Some((cs, vs, cr, vr)) = ambiguity {
                self.set_h(i, cs, vs)?;
                self.set_h(i, cr, vr)?;
            }
            return Ok(i);
        }
        // `push_row`, inlined (the same checks and clearing).
        let stride = self.h.rows_max();
        if self.m >= stride {
            return Err(KalmanError::CapacityExceeded {
                what: "measurements",
                capacity: stride,
                requested: self.m + 1,
            });
        }
        let i = self.m;
        self.m += 1;
        self.innovation[i] = innovation_m;
        let hd = self.h.as_mut_slice();
        let slots = &mut self.row_cols[i * ROW_PATTERN_MAX..(i + 1) * ROW_PATTERN_MAX];
        match self.row_nnz[i] {
            ROW_DENSE => {
                for v in hd.iter_mut().skip(i).step_by(stride) {
                    *v = 0.0;
                }
            }
            k => {
                for &c in &slots[..usize::from(k).min(ROW_PATTERN_MAX)] {
                    hd[i + c as usize * stride] = 0.0;
                }
            }
        }
        // In bounds: i < rows_max = stride and every column < n ≤ cols_max (checked in `begin`).
        hd[i] = design[0];
        hd[i + stride] = design[1];
        hd[i + 2 * stride] = design[2];
        slots[..3].copy_from_slice(&[0, 1, 2]);
        match ambiguity {
            None => self.row_nnz[i] = 3,
            Some((cs, vs, cr, vr)) => {
                hd[i + cs * stride] = vs;
                hd[i + cr * stride] = vr;
                let (lo, hi) = if cs < cr { (cs, cr) } else { (cr, cs) };
                slots[3] = lo as u32;
                slots[4] = hi as u32;
                self.row_nnz[i] = 5;
            }
        }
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
    pub fn set_r_with(&mut self, cov: impl FnMut(usize, usize) -> f64) {
        let m = self.m;
        // Every entry is written: the recorded structure starts from "diagonal only" and the one block
        // 0..m records what it finds.
        for (b, last) in self.r_last[..m].iter_mut().enumerate() {
            *last = b;
        }
        // 0..m lies within the model's rows: no error.
        let _ = self.set_r_block_with(0..m, cov);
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
                // NaN counts as nonzero (NaN != 0 is true): the update's finiteness check then sees it.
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

#[cfg(test)]
mod tests {
    use super::*;

    /// m, n, innovation, H, R (bits), row_nnz, row_cols, r_last.
    type Snapshot = (usize, usize, Vec<u64>, Vec<u64>, Vec<u64>, Vec<u8>, Vec<u32>, Vec<usize>);

    /// Every field of the model, floats by their bits.
    fn snapshot(m: &MeasurementModel) -> Snapshot {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (
            m.m,
            m.n,
            bits(&m.innovation),
            bits(m.h.as_slice()),
            bits(m.r.as_slice()),
            m.row_nnz.clone(),
            m.row_cols.clone(),
            m.r_last.clone(),
        )
    }

    /// `push_dd_row` against `push_row` + `set_h` ×3–5, on epochs of random size (n = 0..=10 states, up to 7
    /// rows into room for 6: capacity errors), columns drawn from 0..12 (out of range, below 3, equal, in
    /// either order), rows reused across epochs with other patterns and after `h_mut` (dense rows): the same
    /// result (index or error) and the same state, bit for bit, after every call.
    #[test]
    fn push_dd_row_matches_push_row_and_set_h() {
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move |k: u64| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % k
        };
        let (mut a, mut b) = (MeasurementModel::with_capacity(6, 10), MeasurementModel::with_capacity(6, 10));
        let (mut fast, mut slow_ok, mut errors) = (0, 0, 0);
        for epoch in 0..3000 {
            let n = if next(4) == 0 { next(11) as usize } else { 6 + next(5) as usize };
            assert_eq!(format!("{:?}", a.begin(n)), format!("{:?}", b.begin(n)));
            for _ in 0..next(8) {
                let innovation = next(1000) as f64 * 0.013 - 6.0;
                let design = [next(100) as f64 * 0.01 - 0.5, next(100) as f64 * 0.01 - 0.5, -0.25];
                let amb = if next(3) == 0 {
                    None
                } else {
                    let lam = 0.19 + next(3) as f64 * 0.02;
                    Some((next(12) as usize, lam, next(12) as usize, -lam))
                };
                let ra = a.push_dd_row(innovation, design, amb);
                let rb = (|| {
                    let i = b.push_row(innovation)?;
                    for (k, &v) in design.iter().enumerate() {
                        b.set_h(i, k, v)?;
                    }
                    if let Some((cs, vs, cr, vr)) = amb {
                        b.set_h(i, cs, vs)?;
                        b.set_h(i, cr, vr)?;
                    }
                    Ok::<usize, KalmanError>(i)
                })();
                assert_eq!(format!("{ra:?}"), format!("{rb:?}"), "epoch {epoch}");
                assert!(snapshot(&a) == snapshot(&b), "epoch {epoch}: state differs after {amb:?}, n = {n}");
                match ra {
                    Err(_) => errors += 1,
                    Ok(_) if n >= 3 && amb.is_none_or(|(s, _, r, _)| s >= 3 && r >= 3 && s != r) => fast += 1,
                    Ok(_) => slow_ok += 1,
                }
            }
            if next(10) == 0 {
                let _ = (a.h_mut(), b.h_mut());
            }
        }
        assert!(fast > 1000 && slow_ok > 50 && errors > 1000, "{fast} {slow_ok} {errors}");
    }
}
