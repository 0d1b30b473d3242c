//! Drives one [`SlidingEstimator`] through a fixed number of pushes, for instruction counting:
//!
//! ```text
//! cargo build --release -p rtkwave-wavelet --example push_count
//! valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.out \
//!     target/release/examples/push_count rbio3.5 64 4 periodization level-dependent-soft paper 10000
//! ```
//!
//! Arguments (all optional, defaults in brackets): wavelet [rbio3.5], τ [64], levels [4], boundary mode
//! [periodization], rule [level-dependent-soft | level-dependent-hard | universal-soft | universal-hard],
//! window [paper | causal (hold)], pushes [10000]. Run once with 0 pushes and subtract to get the per-push cost.

use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, Mode, NoiseSigma, SlidingEstimator, ThresholdKind, ThresholdRule,
    ThresholdScope, Wavelet,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.to_string());
    let wavelet = Wavelet::new(&arg(0, "rbio3.5"))?;
    let tau: usize = arg(1, "64").parse()?;
    let levels: usize = arg(2, "4").parse()?;
    let mode: Mode = arg(3, "periodization").parse()?;
    let (kind, scope) = match arg(4, "level-dependent-soft").as_str() {
        "level-dependent-soft" => (ThresholdKind::Soft, ThresholdScope::LevelDependent),
        "level-dependent-hard" => (ThresholdKind::Hard, ThresholdScope::LevelDependent),
        "universal-soft" => (ThresholdKind::Soft, ThresholdScope::Finest),
        "universal-hard" => (ThresholdKind::Hard, ThresholdScope::Finest),
        other => return Err(format!("unknown rule {other}").into()),
    };
    let estimator_mode = match arg(5, "paper").as_str() {
        "paper" => EstimatorMode::Paper,
        "causal" => EstimatorMode::Causal,
        other => return Err(format!("unknown window {other}").into()),
    };
    let pushes: usize = arg(6, "10000").parse()?;
    let mut est = SlidingEstimator::new(EstimatorConfig {
        window: tau,
        wavelet,
        levels,
        mode,
        rule: ThresholdRule { kind, sigma: NoiseSigma::Mad, scope },
        estimator_mode,
        extrapolation: Extrapolation::Hold,
    })?;
    // Fill the window first so that every counted push makes an estimate.
    let sample = |k: usize| 0.02 * (k as f64 * 0.314).sin() + 0.003 * ((k * 7919) % 13) as f64 / 13.0;
    for k in 0..tau {
        est.push(sample(k));
    }
    let mut acc = 0.0;
    for k in tau..tau + pushes {
        acc += est.push(std::hint::black_box(sample(k))).unwrap_or(0.0);
    }
    println!("{pushes} pushes, sum of estimates {acc:.15e}");
    Ok(())
}
