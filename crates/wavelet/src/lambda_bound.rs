//! When the exact threshold does not matter: a lower bound on λ from one counting pass over the band.
//!
//! The estimate reads a few coefficients `c` of each detail band (the newest-sample form, [`crate::PointSynthesis`])
//! and thresholds them with `λ = (median(|d|) / 0.6745) · √(2 ln τ)` of their band `d` (the universal threshold
//! with the MAD noise estimate, [`crate::threshold`]). Every read coefficient comes out of the threshold as `+0.0`
//! — soft: `|c| ≤ λ`, hard: `|c| < λ` ([`crate::shrink_value`]) — as soon as λ is at least (above) `M = max |c|`,
//! whatever its exact value. In noise this is the rule (λ ≈ 2.9 σ: a coefficient above it has probability
//! ≈ 0.4 %), and λ then needs no median, only a certificate that it exceeds M:
//!
//! * [`median_floor`] gives a value t such that `λ(t)`, λ computed from a median equal to t in the same
//!   floating-point steps, reaches (exceeds) M; every step (÷ 0.6745, × √(2 ln τ)) is monotone in floating
//!   point, so any median ≥ t gives a λ ≥ `λ(t)`;
//! * `median(|d|) ≥ t` holds when at most `⌊(n − 1)/2⌋` values of `|d|` lie below t (the lower middle rank is
//!   then ≥ t, and so are the upper one and the mean of both, in floating point as well):
//!   `pivot_median::median_at_least`, one branch-free counting pass, against a pivot median's counting pass
//!   plus a collection pass. Bands of at most 8 values are not certified (their sorting-network median costs
//!   no more than the count).
//!
//! The thresholded read coefficients are then `+0.0` with the exact λ as with λ = +∞, which the estimator uses in
//! its place: the estimate is the same bits as with the exact median. The exact λ of such a level is computed only
//! if asked for ([`crate::SlidingEstimator::last_summary`], [`crate::SlidingEstimator::last_reconstruction`]).
//! A band holding a NaN is never certified (its median is taken exactly).

use crate::threshold::{ThresholdKind, MAD_NORMAL_CONSTANT};

/// `0.6745 / factor`, the median per unit λ ([`median_floor`]'s argument).
pub(crate) fn median_per_lambda(factor: f64) -> f64 {
    MAD_NORMAL_CONSTANT / factor
}

/// A median t whose λ (`σ = t / 0.6745`, `λ = σ · factor`, the steps of `threshold::level_lambdas_by`) zeroes every coefficient of magnitude ≤ `m` under either kind:
/// `λ(t) > m` (`λ(0) = 0 ≥ 0` for m = 0 under a soft rule; `None` under a hard one), with
/// `k` = [`median_per_lambda`]`(factor)`.
///
/// `t = (m · k) · (1 + 2⁻⁵⁰)`, no division: with u = 2⁻⁵³ each of the five roundings on the way from m to λ(t)
/// (k, m · k, × (1 + 2⁻⁵⁰), ÷ 0.6745, × factor) loses at most a factor (1 − u), so
/// `λ(t) ≥ m (1 + 8u)(1 − u)⁵ > m` while every intermediate is a normal number, which `1e-290 ≤ m ≤ 1e290`
/// ensures (k ≈ 0.1–0.5 for τ ≥ 4); outside that range, `None` (the exact median is taken).
#[inline(always)]
pub(crate) fn median_floor(m: f64, k: f64, kind: ThresholdKind) -> Option<f64> {
    if m == 0.0 {
        return (kind == ThresholdKind::Soft).then_some(0.0);
    }
    (1e-290..=1e290).contains(&m).then_some((m * k) * (1.0 + 4.0 * f64::EPSILON))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threshold::{median_abs, shrink_value, universal_threshold};

    /// λ from a median, in the steps of `threshold::level_lambdas_by` (σ = median / 0.6745, λ = σ · factor).
    fn lambda_of_median(median: f64, factor: f64) -> f64 {
        (median / MAD_NORMAL_CONSTANT) * factor
    }

    fn xorshift(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// λ of the floor zeroes `m` (also at the ends of the range and at the worst-rounded mantissas), and the
    /// floor is within 8 ulps of the real quotient, for magnitudes over 580 orders, both kinds and several window
    /// lengths.
    #[test]
    fn floor_zeroes_the_bound_and_is_tight() {
        let mut state = 0x0123_4567_89ab_cdefu64;
        for n in [4usize, 16, 64, 1000] {
            let factor = universal_threshold(1.0, n);
            let k = median_per_lambda(factor);
            for _ in 0..20_000 {
                let m = (xorshift(&mut state) + 1.0) * 10f64.powi((xorshift(&mut state) * 579.0) as i32 - 290);
                for kind in [ThresholdKind::Soft, ThresholdKind::Hard] {
                    let t = median_floor(m, k, kind).unwrap();
                    let lambda = lambda_of_median(t, factor);
                    assert_eq!(shrink_value(m, lambda, kind).to_bits(), 0, "n={n} m={m:e} {kind:?}");
                    assert_eq!(shrink_value(-m, lambda, kind).to_bits(), 0, "n={n} m={m:e} {kind:?}");
                    let quotient = m * MAD_NORMAL_CONSTANT / factor;
                    assert!(t >= quotient && t <= quotient * (1.0 + 8.0 * f64::EPSILON), "n={n} m={m:e}");
                }
            }
        }
        for n in 4..=2048usize {
            let factor = universal_threshold(1.0, n);
            let k = median_per_lambda(factor);
            for m in [1e-290, 1e290, 1.0, f64::from_bits(0x3ff0_0000_0000_0001), f64::from_bits(0x3fef_ffff_ffff_ffff)]
            {
                for m in [m, m * 1.5, m / 1.5] {
                    let Some(t) = median_floor(m, k, ThresholdKind::Hard) else { continue };
                    assert!(lambda_of_median(t, factor) > m, "n={n} m={m:e}");
                }
            }
        }
        let factor = universal_threshold(1.0, 64);
        let k = median_per_lambda(factor);
        assert_eq!(median_floor(0.0, k, ThresholdKind::Soft), Some(0.0));
        assert_eq!(median_floor(0.0, k, ThresholdKind::Hard), None);
        assert_eq!(median_floor(f64::INFINITY, k, ThresholdKind::Soft), None);
        assert_eq!(median_floor(f64::NAN, k, ThresholdKind::Soft), None);
        assert_eq!(median_floor(1e-300, k, ThresholdKind::Soft), None);
    }

    /// Any median ≥ the floor gives a λ that zeroes `m` (monotonicity of the floating-point steps), checked
    /// with medians of real bands against the brute-force median.
    #[test]
    fn medians_at_or_above_the_floor_zero_the_bound() {
        let mut state = 0x5555_aaaa_1234_4321u64;
        let mut scratch = [0.0; 64];
        let factor = universal_threshold(1.0, 64);
        for _ in 0..20_000 {
            let n = 1 + (xorshift(&mut state) * 40.0) as usize;
            let d: Vec<f64> = (0..n).map(|_| xorshift(&mut state) - 0.5).collect();
            let median = median_abs(&d, &mut scratch);
            let lambda = lambda_of_median(median, factor);
            assert_eq!(lambda, universal_threshold(median / MAD_NORMAL_CONSTANT, 64));
            let m = xorshift(&mut state) * 3.0;
            for kind in [ThresholdKind::Soft, ThresholdKind::Hard] {
                let t = median_floor(m, median_per_lambda(factor), kind).unwrap();
                if median >= t {
                    assert_eq!(shrink_value(m, lambda, kind).to_bits(), 0, "m={m} median={median} {kind:?}");
                }
            }
        }
    }
}
