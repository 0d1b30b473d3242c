//! Preallocated dense storage, and the one faer kernel still used (the prediction's Φ P Φᵀ product,
//! sequential `Par::Seq`); the update and the resolve step use the hand-written [`crate::kernels`].
//!
//! Every matrix lives in a `Vec<f64>` sized once for the maximum dimension and is viewed column-major with a
//! fixed column stride, so a dimension change (an ambiguity added or removed) never reallocates.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::error::{KalmanError, Result};

/// A column-major matrix buffer with a fixed capacity `rows_max × cols_max` (column stride `rows_max`).
#[derive(Debug, PartialEq)]
pub(crate) struct Buf {
    data: Vec<f64>,
    stride: usize,
    cols_max: usize,
}

impl Clone for Buf {
    fn clone(&self) -> Self {
        Self { data: self.data.clone(), stride: self.stride, cols_max: self.cols_max }
    }

    /// Reuses the allocation (`Vec::clone_from`): no allocation when the capacities match.
    fn clone_from(&mut self, source: &Self) {
        self.data.clone_from(&source.data);
        self.stride = source.stride;
        self.cols_max = source.cols_max;
    }
}

impl Buf {
    /// Whether `other` has the same capacity and stride.
    pub(crate) fn same_shape(&self, other: &Buf) -> bool {
        self.stride == other.stride && self.cols_max == other.cols_max && self.data.len() == other.data.len()
    }

    /// Copies the leading `m × m` block of `src` (same shape, `m` within the capacity), given that both are
    /// zero in rows `m..` of those columns: then one contiguous copy over the columns is the same as m
    /// column copies, and cheaper when the stride is not much larger than m (one `memcpy` call instead of m).
    pub(crate) fn copy_leading_from(&mut self, src: &Buf, m: usize) {
        let m = m.min(self.stride).min(self.cols_max);
        if m == 0 {
            return;
        }
        if self.stride <= 4 * m {
            let end = (m - 1) * self.stride + m;
            self.data[..end].copy_from_slice(&src.data[..end]);
            return;
        }
        for j in 0..m {
            let at = j * self.stride;
            self.data[at..at + m].copy_from_slice(&src.data[at..at + m]);
        }
    }

    /// A buffer with both capacities rounded up to a multiple of 4 ([`pad4`]): room for the padded column
    /// operations of the sequential update (rows and columns n..pad4(n) kept zero).
    pub(crate) fn new_padded(rows_max: usize, cols_max: usize) -> Self {
        Self::new(pad4(rows_max.max(1)), pad4(cols_max.max(1)))
    }

    pub(crate) fn new(rows_max: usize, cols_max: usize) -> Self {
        let stride = rows_max.max(1);
        Self { data: vec![0.0; stride * cols_max.max(1)], stride, cols_max: cols_max.max(1) }
    }

    #[inline(always)]
    pub(crate) fn rows_max(&self) -> usize {
        self.stride
    }

    #[inline(always)]
    pub(crate) fn cols_max(&self) -> usize {
        self.cols_max
    }

    /// View of the leading `rows × cols` block.
    #[inline]
    pub(crate) fn view(&self, rows: usize, cols: usize) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice_with_stride(&self.data, rows, cols, self.stride)
    }

    /// Mutable view of the leading `rows × cols` block.
    #[inline]
    pub(crate) fn view_mut(&mut self, rows: usize, cols: usize) -> MatMut<'_, f64> {
        MatMut::from_column_major_slice_with_stride_mut(&mut self.data, rows, cols, self.stride)
    }

    #[inline(always)]
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.stride]
    }

    #[inline(always)]
    pub(crate) fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.stride] = v;
    }

    #[inline(always)]
    pub(crate) fn add(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.stride] += v;
    }

    /// The whole backing slice (column-major, column stride [`Self::rows_max`]).
    #[inline(always)]
    pub(crate) fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The whole backing slice, mutable.
    #[inline(always)]
    pub(crate) fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Column `j`, rows `0..rows`.
    #[inline(always)]
    pub(crate) fn col(&self, j: usize, rows: usize) -> &[f64] {
        &self.data[j * self.stride..j * self.stride + rows]
    }

    /// Mutable column `j`, rows `0..rows`.
    #[inline(always)]
    pub(crate) fn col_mut(&mut self, j: usize, rows: usize) -> &mut [f64] {
        &mut self.data[j * self.stride..j * self.stride + rows]
    }

    /// Copies the leading `rows × cols` block of `src` (any strides) into this buffer.
    pub(crate) fn copy_from(&mut self, src: MatRef<'_, f64>) {
        let (rows, cols) = (src.nrows(), src.ncols());
        for j in 0..cols {
            let dst = self.col_mut(j, rows);
            match src.col(j).try_as_col_major() {
                Some(c) => dst.copy_from_slice(c.as_slice()),
                None => {
                    for (i, d) in dst.iter_mut().enumerate() {
                        *d = src[(i, j)];
                    }
                }
            }
        }
    }

    /// Replaces the leading `n × n` block by its symmetric part (A + Aᵀ)/2.
    pub(crate) fn symmetrise(&mut self, n: usize) {
        for j in 0..n {
            for i in (j + 1)..n {
                let s = 0.5 * (self.get(i, j) + self.get(j, i));
                self.set(i, j, s);
                self.set(j, i, s);
            }
        }
    }

    /// Checks the leading `rows × cols` block for NaN / infinity.
    pub(crate) fn check_finite(&self, what: &'static str, rows: usize, cols: usize) -> Result<()> {
        for j in 0..cols {
            if crate::kernels::all_finite(self.col(j, rows)) {
                continue;
            }
            if let Some(i) = self.col(j, rows).iter().position(|v| !v.is_finite()) {
                return Err(KalmanError::NonFinite { what, index: i * cols + j });
            }
        }
        Ok(())
    }
}

/// n rounded up to a multiple of 4 (the padded row count of the state-sized column operations).
#[inline(always)]
pub(crate) const fn pad4(n: usize) -> usize {
    (n + 3) & !3
}

/// `dst = a · b` (or `dst += a · b` with `accumulate`), sequential.
#[inline]
pub(crate) fn gemm(dst: MatMut<'_, f64>, accumulate: bool, a: MatRef<'_, f64>, b: MatRef<'_, f64>, alpha: f64) {
    let accum = if accumulate { Accum::Add } else { Accum::Replace };
    matmul(dst, accum, a, b, alpha, Par::Seq);
}

/// Checks every entry of a matrix view for NaN / infinity.
pub(crate) fn check_finite_view(what: &'static str, a: MatRef<'_, f64>) -> Result<()> {
    for j in 0..a.ncols() {
        if let Some(c) = a.col(j).try_as_col_major() {
            let c = c.as_slice();
            if crate::kernels::all_finite(c) {
                continue;
            }
            if let Some(i) = c.iter().position(|v| !v.is_finite()) {
                return Err(KalmanError::NonFinite { what, index: i * a.ncols() + j });
            }
        }
        for i in 0..a.nrows() {
            if !a[(i, j)].is_finite() {
                return Err(KalmanError::NonFinite { what, index: i * a.ncols() + j });
            }
        }
    }
    Ok(())
}
