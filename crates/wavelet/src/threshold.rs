//! Wavelet shrinkage: hard and soft thresholding with the universal threshold.
//!
//! Donoho & Johnstone (1994), *Ideal spatial adaptation by wavelet shrinkage*, Biometrika 81:425–455:
//! `λ = σ √(2 ln n)` (their eq. 9) with the robust noise estimate `σ̂ = median(|d_finest|) / 0.6745`
//! (Donoho 1995, IEEE Trans. IT 41:613, §6). The level-dependent variant estimates σ per level (Johnstone &
//! Silverman 1997, *J. R. Statist. Soc. B* 59:319, eq. 2).

use crate::error::WaveletError;
use crate::multilevel::{Dwt, MAX_LEVELS};

/// The normal-consistency constant of the median absolute deviation: Φ⁻¹(3/4) = 0.6745 (to the four digits
/// used by Donoho & Johnstone and by PyWavelets' documentation).
pub const MAD_NORMAL_CONSTANT: f64 = 0.6745;

/// Hard or soft shrinkage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ThresholdKind {
    /// Keep `d` when `|d| ≥ λ`, else 0 (PyWavelets `threshold(…, 'hard')`, which keeps ties).
    Hard,
    /// `sign(d) · max(|d| − λ, 0)`.
    Soft,
}

/// Where the noise level comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoiseSigma {
    /// Robust estimate from the detail coefficients: `median(|d|)/0.6745`.
    Mad,
    /// The white-noise standard deviation of the *samples*, known to the caller (e.g. from a filter's
    /// stochastic model). The coefficient noise of level j is then `σ · ‖g̃_j‖₂`, the norm of the equivalent
    /// analysis high-pass filter of that level, which is 1 for orthonormal wavelets and differs from 1 for
    /// biorthogonal ones (0.79 for `bior3.5`, 1.43 for `rbio3.5` at the finest level).
    Known(f64),
}

/// Which detail levels are thresholded, with which λ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ThresholdScope {
    /// Only the finest details, with the finest-level σ (the method of de Souza et al. 2009); coarser levels are
    /// kept, so the result does not depend on the number of levels.
    Finest,
    /// Every detail level with the single finest-level λ (VisuShrink).
    AllLevels,
    /// Every detail level j with its own `λ_j = σ_j √(2 ln n)`.
    LevelDependent,
}

/// A complete shrinkage rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThresholdRule {
    /// Hard or soft.
    pub kind: ThresholdKind,
    /// Noise level source.
    pub sigma: NoiseSigma,
    /// Levels thresholded.
    pub scope: ThresholdScope,
}

impl ThresholdRule {
    /// Hard universal threshold on the finest details with the MAD σ̂ (de Souza, Monico & Pagamisse 2009).
    pub const PAPER: ThresholdRule =
        ThresholdRule { kind: ThresholdKind::Hard, sigma: NoiseSigma::Mad, scope: ThresholdScope::Finest };

    /// Check the parameters (a known σ must be finite and ≥ 0).
    pub fn validate(&self) -> Result<(), WaveletError> {
        if let NoiseSigma::Known(s) = self.sigma {
            if !(s.is_finite() && s >= 0.0) {
                return Err(WaveletError::InvalidParameter { what: "known noise sigma", value: s });
            }
        }
        Ok(())
    }
}

impl Default for ThresholdRule {
    fn default() -> Self {
        Self::PAPER
    }
}

/// What one application of a rule did (finest level).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShrinkSummary {
    /// Noise level used at the finest level (coefficient domain).
    pub sigma_finest: f64,
    /// Threshold used at the finest level.
    pub lambda_finest: f64,
    /// Number of finest-level coefficients set to zero.
    pub zeroed_finest: usize,
    /// Number of finest-level coefficients.
    pub count_finest: usize,
}

/// Hard threshold in place: `|d| < λ → 0` (ties kept, as PyWavelets).
pub fn hard_threshold(d: &mut [f64], lambda: f64) {
    for v in d.iter_mut() {
        *v = shrink_value(*v, lambda, ThresholdKind::Hard);
    }
}

/// Soft threshold in place: `d → sign(d) max(|d| − λ, 0)`.
pub fn soft_threshold(d: &mut [f64], lambda: f64) {
    for v in d.iter_mut() {
        *v = shrink_value(*v, lambda, ThresholdKind::Soft);
    }
}

/// Apply `kind` in place.
pub fn threshold(d: &mut [f64], lambda: f64, kind: ThresholdKind) {
    match kind {
        ThresholdKind::Hard => hard_threshold(d, lambda),
        ThresholdKind::Soft => soft_threshold(d, lambda),
    }
}

/// Median of `|d|`, computed in `scratch` (at least `d.len()` long); NumPy's convention for even counts
/// (mean of the two middle values). Returns 0 for an empty slice. Never allocates.
///
/// Selection, not sorting (`select_nth_unstable_by`, O(n)). A hand-written Hoare FIND on `<` was tried: 20 %
/// fewer instructions but twice the branch mispredictions on random data (valgrind `--branch-sim`), so slower.
pub fn median_abs(d: &[f64], scratch: &mut [f64]) -> f64 {
    let n = d.len();
    if n == 0 || scratch.len() < n {
        return 0.0;
    }
    let s = &mut scratch[..n];
    for (o, v) in s.iter_mut().zip(d) {
        *o = v.abs();
    }
    let mid = n / 2;
    let (_, upper, _) = s.select_nth_unstable_by(mid, f64::total_cmp);
    let upper = *upper;
    if n % 2 == 1 {
        return upper;
    }
    let lower = s[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
    0.5 * (lower + upper)
}

/// `σ̂ = median(|d|)/0.6745` (allocates a scratch copy; see [`median_abs`] for the allocation-free form).
pub fn mad_sigma(d: &[f64]) -> f64 {
    let mut scratch = vec![0.0; d.len()];
    median_abs(d, &mut scratch) / MAD_NORMAL_CONSTANT
}

/// Universal threshold `λ = σ √(2 ln n)` for a signal of `n` samples (0 for n ≤ 1).
pub fn universal_threshold(sigma: f64, n: usize) -> f64 {
    if n <= 1 {
        return 0.0;
    }
    sigma * (2.0 * (n as f64).ln()).sqrt()
}

/// `‖g̃_j‖₂` for levels j = 1..=levels: norm of the equivalent analysis high-pass filter of each level,
/// `g̃_j = h̃ ∗ h̃↑2 ∗ … ∗ h̃↑2^(j−2) ∗ g̃↑2^(j−1)` (Mallat, *A Wavelet Tour*, 3rd ed., §7.3.1).
pub fn highpass_gains(dec_lo: &[f64], dec_hi: &[f64], levels: usize) -> Vec<f64> {
    let mut gains = Vec::with_capacity(levels);
    let mut lowpass = vec![1.0];
    for j in 0..levels {
        let step = 1usize << j;
        let up = |f: &[f64]| -> Vec<f64> {
            let mut u = vec![0.0; (f.len() - 1) * step + 1];
            for (i, &v) in f.iter().enumerate() {
                u[i * step] = v;
            }
            u
        };
        let conv = |a: &[f64], b: &[f64]| -> Vec<f64> {
            let mut c = vec![0.0; a.len() + b.len() - 1];
            for (i, &x) in a.iter().enumerate() {
                for (k, &y) in b.iter().enumerate() {
                    c[i + k] += x * y;
                }
            }
            c
        };
        let g = conv(&lowpass, &up(dec_hi));
        gains.push(g.iter().map(|v| v * v).sum::<f64>().sqrt());
        lowpass = conv(&lowpass, &up(dec_lo));
    }
    gains
}

/// One value of [`threshold`]: hard `|v| < λ → 0`, soft `sign(v) max(|v| − λ, 0)`; the slice forms apply it to
/// every value, so thresholding a coefficient on the fly gives the same bits as thresholding the band.
///
/// Computed without a branch (the kept value masked by the comparison), so a run of coefficients near λ costs
/// no mispredictions; the bits are those of the `if` form (tested, also for ±0, ±∞ and NaN).
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN on purpose: `!(|v| < λ)` keeps a NaN, as the `if` form
pub fn shrink_value(v: f64, lambda: f64, kind: ThresholdKind) -> f64 {
    let (keep, value) = match kind {
        ThresholdKind::Hard => (!(v.abs() < lambda), v),
        ThresholdKind::Soft => {
            let m = v.abs() - lambda;
            (m > 0.0, m.copysign(v))
        }
    };
    // all ones or +0.0
    f64::from_bits(value.to_bits() & (keep as u64).wrapping_neg())
}

/// Number of values of `d` that [`threshold`] leaves at zero (those it zeroes and those already zero),
/// without modifying `d`.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN on purpose (see `shrink_value`)
pub(crate) fn zeroed_count(d: &[f64], lambda: f64, kind: ThresholdKind) -> usize {
    match kind {
        ThresholdKind::Hard => d.iter().map(|v| ((v.abs() < lambda) | (*v == 0.0)) as usize).sum(),
        // soft: zero exactly when |v| − λ is not positive (`shrink_value`)
        ThresholdKind::Soft => d.iter().map(|v| (!(v.abs() - lambda > 0.0)) as usize).sum(),
    }
}

/// The thresholds of `rule` for the detail levels of `plan`: `lambdas[L − 1]` is λ of level L, or `None`
/// for a level the rule keeps (`lambdas` at least `plan.levels()` long; extra entries are set to `None`).
/// `median(L, d)` must return `median(|d|)` of level L's band `d` (used with [`NoiseSigma::Mad`] only).
/// Returns σ and λ of the finest level.
pub(crate) fn level_lambdas(
    plan: &Dwt,
    rule: &ThresholdRule,
    gains: &[f64],
    mut median: impl FnMut(usize, &[f64]) -> f64,
    lambdas: &mut [Option<f64>],
) -> (f64, f64) {
    let median = |level: usize| median(level, plan.detail(level).unwrap_or(&[]));
    let factor = universal_threshold(1.0, plan.signal_len());
    level_lambdas_by(plan.signal_len(), factor, plan.levels(), rule, gains, median, lambdas)
}

/// [`level_lambdas`] for a decomposition of `signal_len` samples into `levels` levels held elsewhere:
/// `median(L)` must return `median(|d_L|)`; `factor` must be `universal_threshold(1.0, signal_len)`.
pub(crate) fn level_lambdas_by(
    signal_len: usize,
    factor: f64,
    levels: usize,
    rule: &ThresholdRule,
    gains: &[f64],
    mut median: impl FnMut(usize) -> f64,
    lambdas: &mut [Option<f64>],
) -> (f64, f64) {
    let n = signal_len;
    let mut sigma_at = |level: usize| -> f64 {
        match rule.sigma {
            NoiseSigma::Mad => median(level) / MAD_NORMAL_CONSTANT,
            NoiseSigma::Known(s) => s * gains.get(level - 1).copied().unwrap_or(1.0),
        }
    };
    // λ = σ·√(2 ln n) with one n for every level: the factor once (bit-identical to `universal_threshold`).
    let universal = |sigma: f64| if n <= 1 { 0.0 } else { sigma * factor };
    let sigma_finest = sigma_at(1);
    let lambda_finest = universal(sigma_finest);
    let last = match rule.scope {
        ThresholdScope::Finest => 1,
        _ => levels,
    };
    for (li, l) in lambdas.iter_mut().enumerate() {
        let level = li + 1;
        *l = match rule.scope {
            _ if level > last || level > levels => None,
            ThresholdScope::LevelDependent if level > 1 => Some(universal(sigma_at(level))),
            _ => Some(lambda_finest),
        };
    }
    (sigma_finest, lambda_finest)
}

/// Apply `rule` to the detail coefficients held by `plan`.
///
/// `gains` are the [`highpass_gains`] of the plan's wavelet (only used with [`NoiseSigma::Known`]);
/// `scratch` must hold at least as many values as the longest detail band (in the padded modes a coarser
/// band can be longer than the finest one; a shorter scratch gives σ = 0 there). Never allocates.
pub fn shrink(plan: &mut Dwt, rule: &ThresholdRule, gains: &[f64], scratch: &mut [f64]) -> ShrinkSummary {
    let mut lambdas = [None; MAX_LEVELS];
    let (sigma_finest, lambda_finest) = level_lambdas(plan, rule, gains, |_, d| median_abs(d, scratch), &mut lambdas);
    apply_lambdas(plan, &lambdas, rule.kind);
    let finest = plan.detail(1).unwrap_or(&[]);
    let count_finest = finest.len();
    let zeroed_finest = finest.iter().filter(|v| **v == 0.0).count();
    ShrinkSummary { sigma_finest, lambda_finest, zeroed_finest, count_finest }
}

/// Threshold each detail level L of `plan` with `lambdas[L − 1]` (none: kept).
pub(crate) fn apply_lambdas(plan: &mut Dwt, lambdas: &[Option<f64>], kind: ThresholdKind) {
    for (li, lambda) in lambdas.iter().enumerate() {
        if let (Some(lambda), Some(d)) = (lambda, plan.detail_mut(li + 1)) {
            threshold(d, *lambda, kind);
        }
    }
}

#[cfg(test)]
mod tests {
    /// The branch-free [`super::shrink_value`] and [`super::zeroed_count`] against the `if` forms, bit for bit.
    #[test]
    fn shrink_value_equals_the_branching_form() {
        use super::{shrink_value, zeroed_count, ThresholdKind};
        let reference = |v: f64, lambda: f64, kind: ThresholdKind| match kind {
            ThresholdKind::Hard => {
                if v.abs() < lambda {
                    0.0
                } else {
                    v
                }
            }
            ThresholdKind::Soft => {
                let m = v.abs() - lambda;
                if m > 0.0 {
                    m.copysign(v)
                } else {
                    0.0
                }
            }
        };
        let values = [0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 1.5, -2.5, 1e300, -1e-300, f64::INFINITY, f64::NEG_INFINITY];
        let values: Vec<f64> = values.iter().copied().chain([f64::NAN, -f64::NAN]).collect();
        for kind in [ThresholdKind::Hard, ThresholdKind::Soft] {
            for lambda in [0.0, -0.0, 0.5, 1.0, -1.0, f64::INFINITY, f64::NAN] {
                for &v in &values {
                    let (got, want) = (shrink_value(v, lambda, kind), reference(v, lambda, kind));
                    assert_eq!(got.to_bits(), want.to_bits(), "{kind:?} v={v} lambda={lambda}");
                }
                let zeros = values.iter().filter(|&&v| reference(v, lambda, kind) == 0.0).count();
                assert_eq!(zeroed_count(&values, lambda, kind), zeros, "{kind:?} lambda={lambda}");
            }
        }
    }

    use super::*;

    #[test]
    fn selection_median_equals_sorted_median() {
        // Brute force: sort and take the middle value(s), for many lengths, with ties and signed zeros.
        let mut scratch = [0.0; 80];
        let mut state = 0x1234_5678_9abc_def0u64;
        for n in 1..80 {
            for round in 0..20 {
                let d: Vec<f64> = (0..n)
                    .map(|_| {
                        state ^= state << 13;
                        state ^= state >> 7;
                        state ^= state << 17;
                        let v = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                        // every third round: few distinct values, so ties and ±0 are frequent
                        if round % 3 == 0 {
                            (v * 6.0).round() / 2.0
                        } else {
                            v
                        }
                    })
                    .collect();
                let mut sorted: Vec<f64> = d.iter().map(|v| v.abs()).collect();
                sorted.sort_by(f64::total_cmp);
                let expected = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
                assert_eq!(median_abs(&d, &mut scratch), expected, "n={n} {d:?}");
            }
        }
        // with a NaN the total order puts it last
        assert_eq!(median_abs(&[f64::NAN, 1.0, -3.0], &mut scratch), 3.0);
    }

    #[test]
    fn hard_and_soft_by_hand() {
        let mut d = [-3.0, -1.0, 0.5, 1.0, 2.5];
        hard_threshold(&mut d, 1.0);
        assert_eq!(d, [-3.0, -1.0, 0.0, 1.0, 2.5], "ties |d| = λ are kept");
        let mut d = [-3.0, -1.0, 0.5, 1.0, 2.5];
        soft_threshold(&mut d, 1.0);
        assert_eq!(d, [-2.0, 0.0, 0.0, 0.0, 1.5]);
    }

    #[test]
    fn median_follows_numpy() {
        let mut s = [0.0; 6];
        assert_eq!(median_abs(&[3.0, -1.0, 2.0], &mut s), 2.0);
        assert_eq!(median_abs(&[3.0, -1.0, 2.0, -10.0], &mut s), 2.5);
        assert_eq!(median_abs(&[], &mut s), 0.0);
        // METHOD-NOTES §1.5: bior3.5/periodization cD of the reference signal gives σ = 0.003489425113045785.
        let cd = [
            -0.006437267742335823,
            0.00175594308222378,
            0.0010952763339169723,
            -0.005706011669641006,
            0.00023939885185638734,
            0.002951291395274984,
            0.003830200489149947,
            -0.0014879204127532593,
        ];
        let sigma = mad_sigma(&cd);
        assert!((sigma - 0.003489425113045785).abs() < 1e-18);
        assert!((universal_threshold(sigma, 16) - 0.008216968201834601).abs() < 1e-17);
    }

    #[test]
    fn tau4_threshold_exceeds_both_coefficients() {
        // METHOD-NOTES §1.4: with two coefficients a, b, λ = 1.2343 (a + b) ≥ max(a, b).
        let (a, b): (f64, f64) = (0.3, 0.7);
        let lambda = universal_threshold(mad_sigma(&[a, -b]), 4);
        assert!((lambda / (a + b) - (2.0 * 4f64.ln()).sqrt() / (2.0 * MAD_NORMAL_CONSTANT)).abs() < 1e-15);
        assert!((lambda / (a + b) - 1.2343).abs() < 1e-4);
        assert!(lambda > a.max(b));
    }

    #[test]
    fn gains_are_one_for_orthonormal_and_the_filter_norm_for_bior() {
        for name in ["haar", "db4", "sym8", "coif3"] {
            let w = crate::Wavelet::new(name).unwrap();
            for g in highpass_gains(w.dec_lo(), w.dec_hi(), 4) {
                assert!((g - 1.0).abs() < 1e-14, "{name}: {g}");
            }
        }
        let w = crate::Wavelet::new("bior3.5").unwrap();
        // ‖dec_hi‖ = (√2/8)·√(1 + 9 + 9 + 1) = √(40)/8.
        assert!((highpass_gains(w.dec_lo(), w.dec_hi(), 1)[0] - 40f64.sqrt() / 8.0).abs() < 1e-15);
        let r = crate::Wavelet::new("rbio3.5").unwrap();
        let g = highpass_gains(r.dec_lo(), r.dec_hi(), 1)[0];
        assert!((g - 2f64.sqrt() / 512.0 * 266392f64.sqrt()).abs() < 1e-14, "{g}");
    }
}
