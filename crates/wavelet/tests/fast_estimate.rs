//! The estimator's fast path (forward DWT, threshold, one sample of the inverse as a sparse linear form) against
//! the full computation it replaces (the whole inverse DWT of the thresholded window, then the newest sample
//! or the extrapolation), for every wavelet, boundary mode, window mode, extrapolation, threshold rule,
//! τ ∈ {4, 8, 16, 32, 64} and depth.
//!
//! Tolerance: both paths share the forward transform and the thresholds bit for bit; they differ only in the
//! order of the ≈ 2·L·F products of the synthesis, each of magnitude ≤ max|x| × (filter gain), so the
//! difference is a few ulps of max|x| — 1e-12 × (1 + max|x|) leaves three orders of margin.

use proptest::prelude::*;
use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, Mode, NoiseSigma, SlidingEstimator, ThresholdKind, ThresholdRule,
    ThresholdScope, Wavelet, WAVELET_NAMES,
};

const TAUS: [usize; 5] = [4, 8, 16, 32, 64];

/// Deepest level exercised for a window of τ: until the periodised length reaches 1, plus one level beyond.
fn max_levels(tau: usize) -> usize {
    tau.ilog2() as usize + 1
}

fn rule_at(i: usize) -> ThresholdRule {
    let kind = [ThresholdKind::Hard, ThresholdKind::Soft][i % 2];
    let scope = [ThresholdScope::Finest, ThresholdScope::AllLevels, ThresholdScope::LevelDependent][(i / 2) % 3];
    let sigma = if (i / 6).is_multiple_of(2) { NoiseSigma::Mad } else { NoiseSigma::Known(0.05) };
    ThresholdRule { kind, sigma, scope }
}

/// Runs both paths over `samples` (NaN = gap) and returns the worst |fast − full| / (1 + max|x|).
fn compare(cfg: EstimatorConfig, samples: &[f64]) -> Result<f64, String> {
    let label = format!(
        "{} {} {:?}/{:?} tau={} levels={} {:?}",
        cfg.wavelet.name(),
        cfg.mode,
        cfg.estimator_mode,
        cfg.extrapolation,
        cfg.window,
        cfg.levels,
        cfg.rule
    );
    let mut fast = SlidingEstimator::new(cfg.clone()).map_err(|e| e.to_string())?;
    let mut full = SlidingEstimator::new(cfg).map_err(|e| e.to_string())?;
    let mut max_abs: f64 = 0.0;
    let mut worst: f64 = 0.0;
    let mut estimates = 0;
    for (k, &x) in samples.iter().enumerate() {
        if x.is_finite() {
            max_abs = max_abs.max(x.abs());
        }
        let (a, b) = (fast.push(x), full.push_full_inverse(x));
        match (a, b) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                let e = (a - b).abs() / (1.0 + max_abs);
                if e.is_nan() || e > 1e-12 {
                    return Err(format!("{label} k={k}: fast {a:e} full {b:e} (relative difference {e:e})"));
                }
                worst = worst.max(e);
                estimates += 1;
            }
            _ => return Err(format!("{label} k={k}: fast {a:?} full {b:?}")),
        }
        if fast.last_summary() != full.last_summary() {
            return Err(format!("{label} k={k}: summaries {:?} vs {:?}", fast.last_summary(), full.last_summary()));
        }
    }
    if estimates == 0 && samples.len() > 70 && samples.iter().all(|x| x.is_finite()) {
        return Err(format!("{label}: no estimate made"));
    }
    Ok(worst)
}

fn series(seed: u64, n: usize, scale: f64, gaps: bool) -> Vec<f64> {
    // xorshift64*: deterministic and platform independent
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|k| {
            let u = next();
            if gaps && u < 0.01 {
                f64::NAN
            } else {
                // a slow multipath-like oscillation plus white noise
                scale * (0.5 * (k as f64 * 0.11).sin() + (next() * 2.0 - 1.0))
            }
        })
        .collect()
}

#[test]
fn every_wavelet_mode_window_and_depth() {
    // Exhaustive over wavelet × mode × window mode × τ × depth, with the threshold rule cycling through the 12.
    let mut worst: f64 = 0.0;
    let mut runs = 0usize;
    for (w_i, name) in WAVELET_NAMES.iter().enumerate() {
        let wavelet = Wavelet::new(name).unwrap();
        for (m_i, mode) in Mode::ALL.into_iter().enumerate() {
            for (estimator_mode, extrapolation) in [
                (EstimatorMode::Paper, Extrapolation::Hold),
                (EstimatorMode::Causal, Extrapolation::Hold),
                (EstimatorMode::Causal, Extrapolation::Linear),
            ] {
                for tau in TAUS {
                    for levels in 1..=max_levels(tau) {
                        let i = w_i + 7 * m_i + 3 * levels + tau;
                        let cfg = EstimatorConfig {
                            window: tau,
                            wavelet: wavelet.clone(),
                            levels,
                            mode,
                            rule: rule_at(i),
                            estimator_mode,
                            extrapolation,
                        };
                        let x = series(i as u64, tau + 12, 1.0, false);
                        worst = worst.max(compare(cfg, &x).unwrap());
                        runs += 1;
                    }
                }
            }
        }
    }
    assert_eq!(runs, 55 * 7 * 3 * (3 + 4 + 5 + 6 + 7));
    println!("{runs} configurations, worst relative difference {worst:e}");
}

fn config_strategy() -> impl Strategy<Value = EstimatorConfig> {
    (0..WAVELET_NAMES.len(), 0..Mode::ALL.len(), 0..3usize, 0..TAUS.len(), 0..12usize, 1..=7usize).prop_map(
        |(w, m, e, t, r, l)| {
            let tau = TAUS[t];
            let (estimator_mode, extrapolation) = [
                (EstimatorMode::Paper, Extrapolation::Hold),
                (EstimatorMode::Causal, Extrapolation::Hold),
                (EstimatorMode::Causal, Extrapolation::Linear),
            ][e];
            EstimatorConfig {
                window: tau,
                wavelet: Wavelet::new(WAVELET_NAMES[w]).unwrap(),
                levels: 1 + (l - 1) % max_levels(tau),
                mode: Mode::ALL[m],
                rule: rule_at(r),
                estimator_mode,
                extrapolation,
            }
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    /// Random configurations and inputs of random scale, with gaps (NaN) that reset the window.
    #[test]
    fn fast_estimate_equals_full_inverse(
        cfg in config_strategy(),
        seed in any::<u64>(),
        log_scale in -6.0f64..6.0,
        extra in 20usize..120,
    ) {
        let n = cfg.window + extra;
        let x = series(seed, n, 10f64.powf(log_scale), true);
        let r = compare(cfg, &x);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

#[test]
fn default_pipeline_configuration_over_long_series() {
    // MultipathConfig::default() of the rtkwave crate: rbio3.5, τ = 64, 4 levels, periodization,
    // level-dependent soft threshold with MAD σ, paper window; and its causal/hold variant.
    for estimator_mode in [EstimatorMode::Paper, EstimatorMode::Causal] {
        let cfg = EstimatorConfig {
            window: 64,
            wavelet: Wavelet::new("rbio3.5").unwrap(),
            levels: 4,
            mode: Mode::Periodization,
            rule: ThresholdRule {
                kind: ThresholdKind::Soft,
                sigma: NoiseSigma::Mad,
                scope: ThresholdScope::LevelDependent,
            },
            estimator_mode,
            extrapolation: Extrapolation::Hold,
        };
        let worst = compare(cfg, &series(7, 5000, 0.01, true)).unwrap();
        println!("{estimator_mode:?}: worst relative difference {worst:e}");
    }
}
