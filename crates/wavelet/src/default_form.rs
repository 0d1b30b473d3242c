//! The rank-1 path's thresholds and newest-sample form specialised to the default configuration (rbio3.5,
//! τ = 64, 4 levels, periodization, level-dependent MAD thresholds; any window mode).
//!
//! [`crate::SlidingEstimator::new`] chooses it at construction when the configuration has that shape
//! (`Rank1Dwt::has_fixed_shape`: N = 64, bands of 32, 16, 8, 4 detail and 4 approximation coefficients,
//! update lengths 12, 28, 56, 64, 48; the form reads 2, 4, 6, 4 coefficients of levels 1–4 and 4 of the
//! approximation). The computation is that of the generic rank-1 path, term for term and in the same order:
//!
//! * the coefficients the form reads are taken from the band buffers by fixed indices, `c[(rot + i) & (M − 1)]`
//!   (M a power of two, so the rotation's wrap is a mask);
//! * λ of levels 1 and 2 by the certificate of `lambda_bound` (their largest read `|c|`, the median floor and
//!   one counting pass over 32 or 16 values, unrolled) or the pivot median; levels 3 and 4 by their sorting
//!   networks (as the generic path: bands of ≤ 8 values are not certified);
//! * the form: the approximation's terms, then each level's thresholded terms (`shrink_value`), summed as the
//!   generic path's iterators sum them; a level whose λ is given as +∞ adds the sum of its terms `w · (+0.0)`
//!   (computed once here: every read coefficient of a certified level is finite, so the generic path's terms
//!   are exactly these).
//!
//! The estimates, summaries and reconstructions are the generic path's bit for bit (`tests/fast_estimate.rs`
//! compares both over long random and pseudorange-like series with resets).

use crate::lambda_bound::median_floor;
use crate::pivot_median::{median_abs_small, median_at_least, PivotMedian};
use crate::point_synthesis::PointSynthesis;
use crate::rank1_dwt::Rank1Dwt;
use crate::threshold::{shrink_value, ThresholdKind, MAD_NORMAL_CONSTANT};

/// K terms `(index, weight)` of the form on one band.
#[derive(Debug, Clone)]
struct Read<const K: usize> {
    idx: [usize; K],
    w: [f64; K],
}

impl<const K: usize> Read<K> {
    /// The terms, if there are K of them with indices below `m`.
    fn new(terms: &[(usize, f64)], m: usize) -> Option<Self> {
        if terms.len() != K || terms.iter().any(|&(i, _)| i >= m) {
            return None;
        }
        Some(Read { idx: std::array::from_fn(|k| terms[k].0), w: std::array::from_fn(|k| terms[k].1) })
    }

    /// The coefficients read from a band of M values (a power of two) held rotated by `rot < M`.
    #[inline(always)]
    fn values<const M: usize>(&self, band: (&[f64; M], usize)) -> [f64; K] {
        let (c, rot) = band;
        let mut v = [0.0; K];
        for (v, &i) in v.iter_mut().zip(&self.idx) {
            *v = c[(rot + i) & (M - 1)];
        }
        v
    }

    /// `Σ w · v` in the order of the terms, as `PointSynthesis::evaluate_shrunk_rotated`'s iterator sums it
    /// (`Iterator::sum` of f64 is a left fold from the empty sum, [`empty_sum`]), unrolled.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // indexed: unrolled over the fixed K
    fn dot(&self, v: &[f64; K]) -> f64 {
        let mut s = empty_sum();
        for k in 0..K {
            s += self.w[k] * v[k];
        }
        s
    }

    /// `Σ w · shrink_value(v, λ)` in the order of the terms (as [`Read::dot`]).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)]
    fn dot_shrunk(&self, v: &[f64; K], lambda: f64, kind: ThresholdKind) -> f64 {
        let mut s = empty_sum();
        for k in 0..K {
            s += self.w[k] * shrink_value(v[k], lambda, kind);
        }
        s
    }

    /// The value of [`Read::dot_shrunk`] when every read value shrinks to +0.0 (λ = +∞, finite values).
    fn zero(&self) -> f64 {
        self.dot(&[0.0; K])
    }
}

/// The start of `Iterator::sum` for f64 (−0.0 or +0.0 depending on the standard library; a constant).
#[inline(always)]
pub(crate) fn empty_sum() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// The largest `|v|` (NaN passed over; 0 for none), as `PointSynthesis::max_abs_read_rotated`.
#[inline(always)]
fn max_abs<const K: usize>(v: &[f64; K]) -> f64 {
    v.iter().map(|v| v.abs()).fold(0.0, |m, v| if v > m { v } else { m })
}

/// The form and thresholds of the default configuration (see the module documentation).
#[derive(Debug, Clone)]
pub(crate) struct DefaultForm {
    approx: Read<4>,
    d1: Read<2>,
    d2: Read<4>,
    d3: Read<6>,
    d4: Read<4>,
    /// [`Read::zero`] of levels 1 and 2.
    zero: [f64; 2],
}

/// What [`DefaultForm::evaluate`] gives: the estimate, σ and λ of level 1, and the pending levels (bit L − 1).
pub(crate) struct Evaluation {
    pub(crate) estimate: f64,
    pub(crate) sigma_finest: f64,
    pub(crate) lambda_finest: f64,
    pub(crate) pending: u64,
}

impl DefaultForm {
    /// For a rank-1 transform and newest-sample form of the default configuration's shape (`None` otherwise).
    pub(crate) fn new(r1: &Rank1Dwt, point: &PointSynthesis) -> Option<Self> {
        if !r1.has_fixed_shape() || !point.detail_terms(5).is_empty() {
            return None;
        }
        let d1 = Read::new(point.detail_terms(1), 32)?;
        let d2 = Read::new(point.detail_terms(2), 16)?;
        Some(DefaultForm {
            approx: Read::new(point.approx_terms(), 4)?,
            zero: [d1.zero(), d2.zero()],
            d1,
            d2,
            d3: Read::new(point.detail_terms(3), 8)?,
            d4: Read::new(point.detail_terms(4), 4)?,
        })
    }

    /// The form's terms (window-order indices and weights) on band `b`: 0–3 the detail levels 1–4, 4 the
    /// approximation (empty beyond).
    pub(crate) fn terms(&self, b: usize) -> (&[usize], &[f64]) {
        match b {
            0 => (&self.d1.idx, &self.d1.w),
            1 => (&self.d2.idx, &self.d2.w),
            2 => (&self.d3.idx, &self.d3.w),
            3 => (&self.d4.idx, &self.d4.w),
            4 => (&self.approx.idx, &self.approx.w),
            _ => (&[], &[]),
        }
    }

    /// The thresholds (into `lambdas`, 4 entries) and the estimate of the window [`Rank1Dwt::forward_fixed`]
    /// read out last, with the steps of the generic rank-1 path (`factor` = √(2 ln τ), `median_per_lambda` its
    /// certificate constant, `start` the window's start for the pivots).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate(
        &self,
        r1: &Rank1Dwt,
        medians: &mut PivotMedian,
        factor: f64,
        median_per_lambda: f64,
        kind: ThresholdKind,
        start: usize,
        lambdas: &mut [Option<f64>],
    ) -> Option<Evaluation> {
        let (b1, b2, b3, b4, ba) = (
            r1.band_fixed::<32>(0)?,
            r1.band_fixed::<16>(1)?,
            r1.band_fixed::<8>(2)?,
            r1.band_fixed::<4>(3)?,
            r1.band_fixed::<4>(4)?,
        );
        let [l1_out, l2_out, l3_out, l4_out] = lambdas else { return None };
        let (v1, v2, v3, v4, va) =
            (self.d1.values(b1), self.d2.values(b2), self.d3.values(b3), self.d4.values(b4), self.approx.values(ba));
        let mut pending = 0u64;
        // levels 1 and 2: the certificate (`lambda_bound`), else the median
        let (sigma1, lambda1) = match median_floor(max_abs(&v1), median_per_lambda, kind) {
            Some(t) if median_at_least(b1.0, t) => {
                pending |= 1;
                (f64::NAN, f64::INFINITY)
            }
            _ => {
                let sigma = medians.median_abs(1, b1.0, start) / MAD_NORMAL_CONSTANT;
                (sigma, sigma * factor)
            }
        };
        let lambda2 = match median_floor(max_abs(&v2), median_per_lambda, kind) {
            Some(t) if median_at_least(b2.0, t) => {
                pending |= 2;
                f64::INFINITY
            }
            _ => (medians.median_abs(2, b2.0, start) / MAD_NORMAL_CONSTANT) * factor,
        };
        // levels 3 and 4 (8 and 4 values): the sorting networks
        let lambda3 = (median_abs_small(b3.0) / MAD_NORMAL_CONSTANT) * factor;
        let lambda4 = (median_abs_small(b4.0) / MAD_NORMAL_CONSTANT) * factor;
        (*l1_out, *l2_out, *l3_out, *l4_out) = (Some(lambda1), Some(lambda2), Some(lambda3), Some(lambda4));
        let mut sum = self.approx.dot(&va);
        sum += if pending & 1 != 0 { self.zero[0] } else { self.d1.dot_shrunk(&v1, lambda1, kind) };
        sum += if pending & 2 != 0 { self.zero[1] } else { self.d2.dot_shrunk(&v2, lambda2, kind) };
        sum += self.d3.dot_shrunk(&v3, lambda3, kind);
        sum += self.d4.dot_shrunk(&v4, lambda4, kind);
        Some(Evaluation { estimate: sum, sigma_finest: sigma1, lambda_finest: lambda1, pending })
    }
}
