//! The code specialised to the default configuration (rbio3.5, τ = 64, 4 levels, periodization,
//! level-dependent MAD thresholds; `SlidingEstimator::is_specialised`) against the generic rank-1 path
//! (`SlidingEstimator::new_unspecialised`): the same estimates bit for bit, the same threshold summaries and
//! reconstructions, over long random and pseudorange-like series with gaps (NaN), resets (cycle slips) and
//! steps, for both threshold kinds and window modes. No tolerance: the specialised code performs the same
//! floating-point operations in the same order.

mod common;
use common::{default_config as config, Rng};

use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, FastPath, Mode, NoiseSigma, SlidingEstimator, ThresholdKind,
    ThresholdRule, ThresholdScope, Wavelet,
};

/// What happens at one step of a series.
#[derive(Clone, Copy)]
enum Step {
    Sample(f64),
    /// `SlidingEstimator::reset` (a cycle slip).
    Reset,
}

/// White noise of unit scale, with occasional outliers (thresholds then not certified), NaN gaps and resets.
fn random_series(seed: u64, n: usize) -> Vec<Step> {
    let mut r = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    (0..n)
        .map(|_| {
            let u = r.next();
            match u {
                _ if u < 0.002 => Step::Reset,
                _ if u < 0.004 => Step::Sample(f64::NAN),
                _ if u < 0.02 => Step::Sample(50.0 * (r.next() - 0.5)),
                _ => Step::Sample(2.0 * r.next() - 1.0),
            }
        })
        .collect()
}

/// Double-difference-like residuals in m: an offset, a slow multipath oscillation (period ≈ 5 min at 1 Hz),
/// mm-level noise, ambiguity steps of a wavelength (≈ 0.19 m) after which the series is reset, and gaps.
fn real_like_series(seed: u64, n: usize, offset_m: f64) -> Vec<Step> {
    let mut r = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut level = offset_m;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let u = r.next();
        if u < 0.001 {
            level += 0.1903 * if r.next() < 0.5 { -1.0 } else { 1.0 };
            out.push(Step::Reset);
        } else if u < 0.002 {
            out.push(Step::Sample(f64::NAN));
        }
        let t = k as f64;
        let multipath = 0.004 * (t * 2.0 * std::f64::consts::PI / 300.0).sin() + 0.002 * (t * 0.013).cos();
        out.push(Step::Sample(level + multipath + 0.0015 * (r.next() + r.next() + r.next() - 1.5)));
    }
    out
}

/// Runs both estimators over `steps`, comparing every estimate's bits, and every 7th estimate's summary and
/// every 97th estimate's reconstruction; returns the number of estimates.
fn same_bits(cfg: &EstimatorConfig, steps: &[Step], label: &str) -> usize {
    let mut special = SlidingEstimator::new(cfg.clone()).unwrap();
    let mut generic = SlidingEstimator::new_unspecialised(cfg.clone()).unwrap();
    assert!(special.is_specialised(), "{label}: the default configuration is not specialised");
    assert!(!generic.is_specialised());
    assert_eq!((special.fast_path(), generic.fast_path()), (FastPath::RankOne, FastPath::RankOne));
    let mut estimates = 0;
    for (i, step) in steps.iter().enumerate() {
        let (a, b) = match *step {
            Step::Reset => {
                special.reset();
                generic.reset();
                continue;
            }
            Step::Sample(v) => (special.push(v), generic.push(v)),
        };
        assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{label}: step {i}: {a:?} vs {b:?}");
        if a.is_none() {
            continue;
        }
        estimates += 1;
        if estimates % 7 == 0 {
            let (sa, sb) = (special.last_summary().unwrap(), generic.last_summary().unwrap());
            let bits = |s: rtkwave_wavelet::ShrinkSummary| {
                (s.sigma_finest.to_bits(), s.lambda_finest.to_bits(), s.zeroed_finest, s.count_finest)
            };
            assert_eq!(bits(sa), bits(sb), "{label}: step {i}: summary");
        }
        if estimates % 97 == 0 {
            let ra: Vec<u64> = special.last_reconstruction().iter().map(|v| v.to_bits()).collect();
            let rb: Vec<u64> = generic.last_reconstruction().iter().map(|v| v.to_bits()).collect();
            assert_eq!(ra, rb, "{label}: step {i}: reconstruction");
        }
    }
    estimates
}

#[test]
fn specialised_default_path_gives_the_generic_bits() {
    // (the linear extrapolation's form reads two output samples: other counts, not specialised)
    let modes = [(EstimatorMode::Paper, Extrapolation::Hold), (EstimatorMode::Causal, Extrapolation::Hold)];
    let mut total = 0;
    for kind in [ThresholdKind::Soft, ThresholdKind::Hard] {
        for (mode, extrapolation) in modes {
            let cfg = config(kind, mode, extrapolation);
            let label = format!("{kind:?} {mode:?}/{extrapolation:?}");
            total += same_bits(&cfg, &random_series(11, 60_000), &format!("{label} random"));
            for (seed, offset_m) in [(3, 0.0), (5, 1234.5), (7, -0.37)] {
                let n = same_bits(&cfg, &real_like_series(seed, 60_000, offset_m), &format!("{label} real-like"));
                total += n;
            }
        }
    }
    // resets and gaps cost a window each; most steps still give an estimate
    assert!(total > 4 * 4 * 40_000, "{total} estimates");
}

/// The specialisation is chosen only where the shape matches; elsewhere the generic code runs.
#[test]
fn specialised_only_for_the_default_shape() {
    let base = config(ThresholdKind::Soft, EstimatorMode::Paper, Extrapolation::Hold);
    assert!(SlidingEstimator::new(base.clone()).unwrap().is_specialised());
    assert!(!SlidingEstimator::new_exact(base.clone()).unwrap().is_specialised());
    let variants = [
        EstimatorConfig { window: 32, ..base.clone() },
        EstimatorConfig { levels: 3, ..base.clone() },
        EstimatorConfig { estimator_mode: EstimatorMode::Causal, extrapolation: Extrapolation::Linear, ..base.clone() },
        EstimatorConfig { wavelet: Wavelet::new("db4").unwrap(), ..base.clone() },
        EstimatorConfig { mode: Mode::Symmetric, ..base.clone() },
        EstimatorConfig { rule: ThresholdRule { scope: ThresholdScope::Finest, ..base.rule }, ..base.clone() },
        EstimatorConfig { rule: ThresholdRule { sigma: NoiseSigma::Known(0.01), ..base.rule }, ..base.clone() },
    ];
    for cfg in variants {
        let e = SlidingEstimator::new(cfg.clone()).unwrap();
        assert!(!e.is_specialised(), "{cfg:?}");
    }
}
