//! One sample of the multi-level inverse DWT as a fixed linear form of the coefficients.
//!
//! The inverse transform is linear, so output sample t of [`Dwt::inverse`] is
//! `x[t] = Σ_k v_k · cA_n[k] + Σ_j Σ_k w_(j,k) · cD_j[k]`, with weights that depend only on the plan (filters,
//! boundary mode, lengths, depth) and on t: row t of the synthesis matrix. They are computed once, from the
//! finest level to the coarsest, by the transpose of each synthesis step of [`crate::dwt`]:
//!
//! * periodisation, `x[(2k + j − F/2 + 1) mod 2L] += cA[k] rec_lo[j] + cD[k] rec_hi[j]`, transposed:
//!   `v[k] = Σ_j w[(2k + j − F/2 + 1) mod 2L] · rec_lo[j]` (and `rec_hi` for the detail weights);
//! * padded modes, `x[2m + e] = Σ_(i < F/2) rec_lo[2i + e] cA[m + F/2 − 1 − i] + rec_hi[2i + e] cD[…]`,
//!   transposed: `v[m + F/2 − 1 − i] += rec_lo[2i + e] · w[2m + e]`;
//!
//! where `w` are the weights of the reconstructed approximation one level finer (zero beyond the length the
//! analysis saw, since [`Dwt::inverse`] cuts there). Only the non-zero weights are kept: per level about
//! F/2 detail coefficients reach one output sample (the synthesis filters' support), so evaluating an
//! estimate is a sparse dot product of a few dozen terms instead of a full inverse of `≈ 2·n·F` products.

use crate::dwt::idwt_len;
use crate::mode::Mode;
use crate::multilevel::Dwt;
use crate::threshold::{shrink_value, ThresholdKind};

/// The non-zero weights of one linear form of a plan's inverse output, band by band.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSynthesis {
    /// `(index, weight)` of the coarsest approximation `cA_n`.
    approx: Vec<(usize, f64)>,
    /// `details[j]`: `(index, weight)` of `cD_(j+1)` (j = 0 finest).
    details: Vec<Vec<(usize, f64)>>,
}

impl PointSynthesis {
    /// Weights of the form `Σ (i, c) ∈ output_weights: c · out[i]`, where `out` is what [`Dwt::inverse`] returns
    /// for the plan's current coefficients. Indices outside the signal are ignored.
    pub fn new(plan: &Dwt, output_weights: &[(usize, f64)]) -> Self {
        let wavelet = plan.wavelet();
        let (lo, hi) = (wavelet.rec_lo(), wavelet.rec_hi());
        let f = wavelet.filter_len();
        let mode = plan.mode();
        let mut w = vec![0.0; plan.signal_len()];
        for &(i, c) in output_weights {
            if let Some(v) = w.get_mut(i) {
                *v += c;
            }
        }
        let mut details = Vec::with_capacity(plan.levels());
        for level in 1..=plan.levels() {
            let l = plan.detail(level).map_or(0, <[f64]>::len);
            // Synthesis output of this level, of which the first `w.len()` samples are kept.
            w.resize(idwt_len(l, f, mode).max(w.len()), 0.0);
            let (mut wa, mut wd) = (vec![0.0; l], vec![0.0; l]);
            if mode == Mode::Periodization {
                let period = 2 * l;
                let shift = f / 2 - 1;
                for k in 0..l {
                    for j in 0..f {
                        let i = (2 * k + j + period * (shift / period + 1) - shift) % period;
                        wa[k] += w[i] * lo[j];
                        wd[k] += w[i] * hi[j];
                    }
                }
            } else {
                let half = f / 2;
                for m in 0..(l + 1).saturating_sub(half) {
                    for i in 0..half {
                        let k = m + half - 1 - i;
                        for e in 0..2 {
                            wa[k] += lo[2 * i + e] * w[2 * m + e];
                            wd[k] += hi[2 * i + e] * w[2 * m + e];
                        }
                    }
                }
            }
            details.push(sparse(&wd));
            w = wa;
        }
        PointSynthesis { approx: sparse(&w), details }
    }

    /// Value of the form for the plan's current coefficients (the plan must be the one given to
    /// [`PointSynthesis::new`], or one of identical shape).
    pub fn evaluate(&self, plan: &Dwt) -> f64 {
        let mut sum = dot(&self.approx, plan.approx());
        for (level, weights) in self.details.iter().enumerate() {
            sum += dot(weights, plan.detail(level + 1).unwrap_or(&[]));
        }
        sum
    }

    /// Value of the form for the plan's coefficients thresholded on the fly: those of detail level L with
    /// `lambdas[L − 1]` ([`shrink_value`]; `None` or a missing entry: kept). The same as thresholding the plan
    /// with [`crate::threshold()`] and then [`PointSynthesis::evaluate`], bit for bit, reading only the terms.
    pub fn evaluate_shrunk(&self, plan: &Dwt, lambdas: &[Option<f64>], kind: ThresholdKind) -> f64 {
        self.evaluate_shrunk_with(plan.approx(), |level| plan.detail(level).unwrap_or(&[]), lambdas, kind)
    }

    /// [`PointSynthesis::evaluate_shrunk`] for coefficients held elsewhere: `approx` is `cA_n` and
    /// `detail(L)` is `cD_L` (of the plan's lengths), bit for bit the same sums.
    pub fn evaluate_shrunk_with<'a>(
        &self,
        approx: &[f64],
        detail: impl Fn(usize) -> &'a [f64],
        lambdas: &[Option<f64>],
        kind: ThresholdKind,
    ) -> f64 {
        let mut sum = dot(&self.approx, approx);
        for (level, weights) in self.details.iter().enumerate() {
            let c = detail(level + 1);
            sum += match lambdas.get(level).copied().flatten() {
                Some(lambda) => weights
                    .iter()
                    .map(|&(i, w)| w * c.get(i).map_or(0.0, |&v| shrink_value(v, lambda, kind)))
                    .sum::<f64>(),
                None => dot(weights, c),
            };
        }
        sum
    }

    /// [`PointSynthesis::evaluate_shrunk_with`] for bands held rotated: coefficient i of a band `(c, rot)` is
    /// `c[(rot + i) mod c.len()]` (`rot < c.len()`); the same terms in the same order, so the same bits as the
    /// unrotated bands would give.
    #[inline]
    pub(crate) fn evaluate_shrunk_rotated<'a>(
        &self,
        approx: (&[f64], usize),
        detail: impl Fn(usize) -> (&'a [f64], usize),
        lambdas: &[Option<f64>],
        kind: ThresholdKind,
    ) -> f64 {
        let (a, rot) = approx;
        let mut sum: f64 = self.approx.iter().map(|&(i, w)| w * at(a, rot, i)).sum();
        for (level, weights) in self.details.iter().enumerate() {
            let (c, rot) = detail(level + 1);
            sum += match lambdas.get(level).copied().flatten() {
                Some(lambda) => {
                    weights.iter().map(|&(i, w)| w * shrink_value(at(c, rot, i), lambda, kind)).sum::<f64>()
                }
                None => weights.iter().map(|&(i, w)| w * at(c, rot, i)).sum::<f64>(),
            };
        }
        sum
    }

    /// The largest `|c|` of the coefficients the form reads from detail level `level` (1 = finest), held
    /// rotated as in [`PointSynthesis::evaluate_shrunk_rotated`] (0 for a level it does not read; a NaN is
    /// passed over).
    #[inline(always)]
    pub(crate) fn max_abs_read_rotated(&self, level: usize, detail: (&[f64], usize)) -> f64 {
        let (c, rot) = detail;
        let Some(weights) = level.checked_sub(1).and_then(|li| self.details.get(li)) else { return 0.0 };
        weights.iter().map(|&(i, _)| at(c, rot, i).abs()).fold(0.0, |m, v| if v > m { v } else { m })
    }

    /// The `(index, weight)` terms of the coarsest approximation, in the order of the sums.
    pub(crate) fn approx_terms(&self) -> &[(usize, f64)] {
        &self.approx
    }

    /// The `(index, weight)` terms of detail level `level` (1 = finest; empty beyond the depth), in the order
    /// of the sums.
    pub(crate) fn detail_terms(&self, level: usize) -> &[(usize, f64)] {
        level.checked_sub(1).and_then(|li| self.details.get(li)).map_or(&[], Vec::as_slice)
    }

    /// Indices of the coarsest approximation the form reads (ascending).
    pub(crate) fn approx_indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.approx.iter().map(|&(i, _)| i)
    }

    /// Number of coefficients the form reads (its cost in multiply-adds).
    pub fn terms(&self) -> usize {
        self.approx.len() + self.details.iter().map(Vec::len).sum::<usize>()
    }
}

/// Coefficient i of a band held rotated: `c[(rot + i) mod c.len()]` (`rot < c.len()`, i < `c.len()`).
#[inline(always)]
fn at(c: &[f64], rot: usize, i: usize) -> f64 {
    let j = rot + i;
    // the wrap as a mask (no branch)
    let j = j - (c.len() & ((j >= c.len()) as usize).wrapping_neg());
    c.get(j).copied().unwrap_or(0.0)
}

fn sparse(w: &[f64]) -> Vec<(usize, f64)> {
    w.iter().enumerate().filter(|(_, &v)| v != 0.0).map(|(i, &v)| (i, v)).collect()
}

fn dot(weights: &[(usize, f64)], c: &[f64]) -> f64 {
    weights.iter().map(|&(i, w)| w * c.get(i).copied().unwrap_or(0.0)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::{Wavelet, WAVELET_NAMES};

    /// Brute force: the weight of each coefficient is the inverse of the unit vector on that coefficient.
    #[test]
    fn weights_equal_inverse_of_unit_coefficients() {
        for name in WAVELET_NAMES.iter().step_by(3).chain(&["rbio3.5", "bior3.5", "coif5"]) {
            let w = Wavelet::new(name).unwrap();
            for mode in Mode::ALL {
                for (n, levels) in [(4, 1), (4, 3), (9, 2), (16, 4), (33, 3), (64, 4)] {
                    let mut plan = Dwt::new(w.clone(), mode, n, levels).unwrap();
                    let form = [(n - 1, 2.0), (n - 2, -1.0)];
                    let point = PointSynthesis::new(&plan, &form);
                    let mut out = vec![0.0; n];
                    let mut coeffs = plan.coefficients();
                    for b in 0..coeffs.len() {
                        for i in 0..coeffs[b].len() {
                            for c in coeffs.iter_mut() {
                                c.fill(0.0);
                            }
                            coeffs[b][i] = 1.0;
                            plan.set_coefficients(&coeffs).unwrap();
                            plan.inverse(&mut out).unwrap();
                            let expected = 2.0 * out[n - 1] - out[n - 2];
                            let got = point.evaluate(&plan);
                            assert!((got - expected).abs() < 1e-13, "{name} {mode} n={n} L={levels} band {b}[{i}]");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn default_configuration_reads_few_coefficients() {
        // rbio3.5, τ = 64, 4 levels, periodization: rec_hi has 4 non-zero taps, 2 of each output parity, so
        // the newest sample reads 2 coefficients of cD1; through rec_lo's 10 taps the support widens level by
        // level (4 of cD2, 6 of cD3) until it covers whole bands (all 4 of cD4 and cA4): 20 products instead of
        // the ≈ 2·64·12 of a full inverse.
        let plan = Dwt::new(Wavelet::new("rbio3.5").unwrap(), Mode::Periodization, 64, 4).unwrap();
        let point = PointSynthesis::new(&plan, &[(63, 1.0)]);
        let per_band: Vec<usize> =
            std::iter::once(point.approx.len()).chain(point.details.iter().rev().map(Vec::len)).collect();
        assert_eq!(per_band, [4, 4, 6, 4, 2]);
        assert_eq!(point.terms(), 20);
    }
}
