//! The estimator's fast path (forward DWT, threshold, one sample of the inverse as a sparse linear form) against
//! the full computation it replaces (the whole inverse DWT of the thresholded window, then the newest sample
//! or the extrapolation), for every wavelet, boundary mode, window mode, extrapolation, threshold rule,
//! τ ∈ {4, 8, 16, 32, 64} and depth.
//!
//! Exact paths ([`SlidingEstimator::new_exact`]: `FastPath::Circular`, `FastPath::Streams`). Tolerance: both
//! paths share the forward transform and the thresholds bit for bit; they differ only in the order of the
//! ≈ 2·L·F products of the synthesis, each of magnitude ≤ max|x| × (filter gain), so the difference is a few ulps
//! of max|x| — 1e-12 × (1 + max|x|) leaves three orders of margin. The summaries are compared bit for bit.
//!
//! Rank-1 path ([`SlidingEstimator::new`] under periodisation with `2^L | τ`, `FastPath::RankOne`): its
//! coefficients differ from [`Dwt::forward`]'s by rounding (a few ulps of max|x| times the band gains), so the
//! estimate is held to the same 1e-12 × (1 + max|x|), σ and λ to 1e-12 relative (plus the coefficients' own
//! rounding floor, 1e-13 × (1 + max|x|), which only matters for windows whose offset dwarfs their variations),
//! and the zeroed count exactly — except in windows where some thresholded coefficient of the full computation
//! lies within 1e-9 × (1 + max|x|) of its λ (rounding may put it on the other side: for a hard rule the estimate
//! jumps there, for either rule the count may differ by one), which the test finds itself, skips and counts.

mod common;
use common::Rng;
use proptest::prelude::*;
use rtkwave_wavelet::threshold::{highpass_gains, MAD_NORMAL_CONSTANT};
use rtkwave_wavelet::{
    median_abs, universal_threshold, Dwt, EstimatorConfig, EstimatorMode, Extrapolation, FastPath, Mode, NoiseSigma,
    SlidingEstimator, ThresholdKind, ThresholdRule, ThresholdScope, Wavelet, WAVELET_NAMES,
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

/// Runs the exact fast path and the full computation over `samples` (NaN = gap) and returns the worst
/// |fast − full| / (1 + max|x|).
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
    let mut fast = SlidingEstimator::new_exact(cfg.clone()).map_err(|e| e.to_string())?;
    if fast.fast_path() == FastPath::RankOne {
        return Err(format!("{label}: new_exact gave the rank-1 path"));
    }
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
                // the whole reconstruction on demand, also in causal mode where the window has moved on
                if k % 5 == 0 {
                    let want = full.last_reconstruction().to_vec();
                    let r = fast.last_reconstruction().iter().zip(&want).map(|(p, q)| (p - q).abs());
                    let e = r.fold(0.0, f64::max) / (1.0 + max_abs);
                    if e.is_nan() || e > 1e-12 {
                        return Err(format!("{label} k={k}: reconstruction differs by {e:e} (relative)"));
                    }
                }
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

/// What [`compare_rank1`] saw.
#[derive(Debug, Default, Clone, Copy)]
struct Rank1Stats {
    estimates: usize,
    /// Windows skipped: a coefficient within 1e-9 × (1 + max|x|) of its threshold.
    near_threshold: usize,
    /// Worst |fast − full| / (1 + max|x|) of the estimates, and worst relative σ and λ differences.
    estimate: f64,
    sigma: f64,
    lambda: f64,
}

impl Rank1Stats {
    fn merge(&mut self, o: Rank1Stats) {
        self.estimates += o.estimates;
        self.near_threshold += o.near_threshold;
        self.estimate = self.estimate.max(o.estimate);
        self.sigma = self.sigma.max(o.sigma);
        self.lambda = self.lambda.max(o.lambda);
    }
}

/// The thresholds `rule` gives the plan's current coefficients (`None`: level kept), as the full computation
/// derives them (`threshold::shrink`): σ from the MAD of the level (or the known σ times the band gain), λ
/// universal with the window length.
fn full_lambdas(plan: &Dwt, rule: &ThresholdRule, gains: &[f64]) -> Vec<Option<f64>> {
    let n = plan.signal_len();
    let mut scratch = vec![0.0; n];
    let mut sigma = |level: usize| match rule.sigma {
        NoiseSigma::Mad => median_abs(plan.detail(level).unwrap(), &mut scratch) / MAD_NORMAL_CONSTANT,
        NoiseSigma::Known(s) => s * gains[level - 1],
    };
    let finest = universal_threshold(sigma(1), n);
    (1..=plan.levels())
        .map(|level| match rule.scope {
            ThresholdScope::Finest if level > 1 => None,
            ThresholdScope::LevelDependent if level > 1 => Some(universal_threshold(sigma(level), n)),
            _ => Some(finest),
        })
        .collect()
}

/// Runs the rank-1 fast path ([`SlidingEstimator::new`]) and the full computation over `samples` (NaN = gap)
/// and checks the contract of the module docs.
fn compare_rank1(cfg: EstimatorConfig, samples: &[f64]) -> Result<Rank1Stats, String> {
    let label = format!(
        "{} {:?}/{:?} tau={} levels={} {:?}",
        cfg.wavelet.name(),
        cfg.estimator_mode,
        cfg.extrapolation,
        cfg.window,
        cfg.levels,
        cfg.rule
    );
    let mut fast = SlidingEstimator::new(cfg.clone()).map_err(|e| e.to_string())?;
    if fast.fast_path() != FastPath::RankOne {
        return Err(format!("{label}: not the rank-1 path but {:?}", fast.fast_path()));
    }
    let mut full = SlidingEstimator::new(cfg.clone()).map_err(|e| e.to_string())?;
    let mut plan = Dwt::new(cfg.wavelet.clone(), cfg.mode, cfg.window, cfg.levels).map_err(|e| e.to_string())?;
    let gains = highpass_gains(cfg.wavelet.dec_lo(), cfg.wavelet.dec_hi(), cfg.levels);
    let tau = cfg.window;
    let mut held: Vec<f64> = Vec::new();
    let mut max_abs: f64 = 0.0;
    let mut st = Rank1Stats::default();
    for (k, &x) in samples.iter().enumerate() {
        if x.is_finite() {
            max_abs = max_abs.max(x.abs());
        }
        // the window the estimate of k is made from
        let window: Option<Vec<f64>> = match cfg.estimator_mode {
            EstimatorMode::Causal if held.len() >= tau && x.is_finite() => Some(held[held.len() - tau..].to_vec()),
            EstimatorMode::Paper if held.len() + 1 >= tau && x.is_finite() => {
                Some(held[held.len() + 1 - tau..].iter().copied().chain([x]).collect())
            }
            _ => None,
        };
        if x.is_finite() {
            held.push(x);
        } else {
            held.clear();
        }
        let (a, b) = (fast.push(x), full.push_full_inverse(x));
        let (a, b) = match (a, b) {
            (None, None) => continue,
            (Some(a), Some(b)) => (a, b),
            _ => return Err(format!("{label} k={k}: fast {a:?} full {b:?}")),
        };
        let window = window.ok_or_else(|| format!("{label} k={k}: an estimate without a full window"))?;
        plan.forward(&window).map_err(|e| e.to_string())?;
        let scale = 1.0 + max_abs;
        let margin = full_lambdas(&plan, &cfg.rule, &gains)
            .iter()
            .enumerate()
            .filter_map(|(li, l)| l.map(|l| (li + 1, l)))
            .flat_map(|(level, l)| plan.detail(level).unwrap().iter().map(move |d| (d.abs() - l).abs()))
            .fold(f64::INFINITY, f64::min);
        if margin <= 1e-9 * scale {
            st.near_threshold += 1;
            continue;
        }
        let (sf, sb) = (fast.last_summary().unwrap(), full.last_summary().unwrap());
        let e = (a - b).abs() / scale;
        let rel = |p: f64, q: f64| if p == q { 0.0 } else { (p - q).abs() / q.abs().max(f64::MIN_POSITIVE) };
        let floor = 1e-13 * scale;
        let (es, el) = (rel(sf.sigma_finest, sb.sigma_finest), rel(sf.lambda_finest, sb.lambda_finest));
        let sigma_ok = (sf.sigma_finest - sb.sigma_finest).abs() <= 1e-12 * sb.sigma_finest.abs() + floor;
        let lambda_ok = (sf.lambda_finest - sb.lambda_finest).abs() <= 1e-12 * sb.lambda_finest.abs() + 4.0 * floor;
        if e.is_nan() || e > 1e-12 || !sigma_ok || !lambda_ok || sf.zeroed_finest != sb.zeroed_finest {
            return Err(format!(
                "{label} k={k}: fast {a:e} full {b:e} (relative {e:e}); summaries {sf:?} vs {sb:?} (margin {margin:e})"
            ));
        }
        if sf.count_finest != sb.count_finest {
            return Err(format!("{label} k={k}: counts {sf:?} vs {sb:?}"));
        }
        // the whole reconstruction on demand (thresholds the estimate left pending computed then), also in causal
        // mode where the window has moved on
        if k % 5 == 0 {
            let want = full.last_reconstruction().to_vec();
            let worst = fast.last_reconstruction().iter().zip(&want).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
            if worst.is_nan() || worst > 1e-12 * scale {
                return Err(format!("{label} k={k}: reconstruction differs by {worst:e}"));
            }
        }
        st.estimates += 1;
        st.estimate = st.estimate.max(e);
        st.sigma = st.sigma.max(es);
        st.lambda = st.lambda.max(el);
    }
    Ok(st)
}

fn series(seed: u64, n: usize, scale: f64, gaps: bool) -> Vec<f64> {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut next = move || rng.next();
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
    let (mut rank1, mut rank1_runs) = (Rank1Stats::default(), 0usize);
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
                        if SlidingEstimator::new(cfg.clone()).unwrap().fast_path() == FastPath::RankOne {
                            rank1.merge(compare_rank1(cfg.clone(), &x).unwrap());
                            rank1_runs += 1;
                        }
                        worst = worst.max(compare(cfg, &x).unwrap());
                        runs += 1;
                    }
                }
            }
        }
    }
    assert_eq!(runs, 55 * 7 * 3 * (3 + 4 + 5 + 6 + 7));
    // periodization with 2^L | τ: L ≤ log2 τ, i.e. all depths but the deepest
    assert_eq!(rank1_runs, 55 * 3 * (2 + 3 + 4 + 5 + 6));
    println!("{runs} configurations, worst relative difference {worst:e}");
    println!("rank-1, {rank1_runs} configurations: {rank1:?}");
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
        if SlidingEstimator::new(cfg.clone()).unwrap().fast_path() == FastPath::RankOne {
            let r = compare_rank1(cfg.clone(), &x);
            prop_assert!(r.is_ok(), "{}", r.unwrap_err());
        }
        let r = compare(cfg, &x);
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}

#[test]
fn default_pipeline_configuration_over_long_series() {
    // MultipathConfig::default() of the rtkwave crate: rbio3.5, τ = 64, 4 levels, periodization,
    // level-dependent soft threshold with MAD σ, paper window; and its causal/hold variant.
    for estimator_mode in [EstimatorMode::Paper, EstimatorMode::Causal] {
        let cfg = common::default_config(ThresholdKind::Soft, estimator_mode, Extrapolation::Hold);
        let worst = compare(cfg.clone(), &series(7, 5000, 0.01, true)).unwrap();
        println!("{estimator_mode:?}: worst relative difference {worst:e}");
        let st = compare_rank1(cfg, &series(7, 5000, 0.01, true)).unwrap();
        println!("{estimator_mode:?} rank-1: {st:?}");
    }
}

/// The rank-1 path over 100 000 updates of values ≈ 1e3 varying by ≈ 1e-3 (pseudorange double differences in m:
/// a slowly drifting offset, multipath-like oscillation and white noise), with a few gaps: the contract holds
/// throughout (no drift), for the default configuration's soft rule and its hard variant, paper and causal.
#[test]
fn rank1_path_over_100000_updates_with_a_large_offset() {
    let mut rng = Rng(0x2545_F491_4F6C_DD1D);
    let mut next = move || rng.next() - 0.5;
    let x: Vec<f64> = (0..100_064)
        .map(|k| {
            if k % 25_000 == 12_345 {
                return f64::NAN;
            }
            let t = k as f64;
            1234.5 + 0.25 * (t * 1e-4).sin() + 2e-3 * (t * 0.11).sin() + 1e-3 * next()
        })
        .collect();
    for kind in [ThresholdKind::Soft, ThresholdKind::Hard] {
        for estimator_mode in [EstimatorMode::Paper, EstimatorMode::Causal] {
            let cfg = common::default_config(kind, estimator_mode, Extrapolation::Hold);
            let st = compare_rank1(cfg, &x).unwrap();
            println!("{kind:?} {estimator_mode:?}: {st:?}");
            assert!(st.estimates + st.near_threshold > 99_000);
        }
    }
}
