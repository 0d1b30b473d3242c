//! Criterion benchmarks: one sliding-estimator update for τ = 4, 8, 16, 32, 64 — the paper's configuration
//! (bior3.5, one level, periodization, hard universal threshold) and the pipeline's default
//! (`MultipathConfig::default()`: rbio3.5, four levels, periodization, level-dependent soft threshold with MAD σ),
//! each in paper and causal form — and one full multi-level DWT (forward, and forward + inverse) of 1024 samples.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use rtkwave_wavelet::{
    dwt_max_level, Dwt, EstimatorConfig, EstimatorMode, Mode, NoiseSigma, SlidingEstimator, ThresholdKind,
    ThresholdRule, ThresholdScope, Wavelet,
};

fn series(n: usize) -> Vec<f64> {
    (0..n).map(|i| 0.02 * (i as f64 * 0.314).sin() + 0.003 * ((i * 7919) % 13) as f64 / 13.0).collect()
}

fn estimator_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("estimator_update");
    let xs = series(4096);
    for (label, wavelet, levels, scope, kind, estimator_mode) in [
        ("Paper/bior3.5", "bior3.5", 1, ThresholdScope::Finest, ThresholdKind::Hard, EstimatorMode::Paper),
        ("Causal/bior3.5", "bior3.5", 1, ThresholdScope::Finest, ThresholdKind::Hard, EstimatorMode::Causal),
        (
            "default-Paper/rbio3.5",
            "rbio3.5",
            4,
            ThresholdScope::LevelDependent,
            ThresholdKind::Soft,
            EstimatorMode::Paper,
        ),
        (
            "default-Causal/rbio3.5",
            "rbio3.5",
            4,
            ThresholdScope::LevelDependent,
            ThresholdKind::Soft,
            EstimatorMode::Causal,
        ),
    ] {
        for tau in [4usize, 8, 16, 32, 64] {
            let mut cfg = EstimatorConfig::paper(Wavelet::new(wavelet).unwrap(), tau);
            cfg.estimator_mode = estimator_mode;
            cfg.levels = levels;
            cfg.rule = ThresholdRule { kind, sigma: NoiseSigma::Mad, scope };
            let mut est = SlidingEstimator::new(cfg).unwrap();
            for &v in &xs[..tau + 1] {
                est.push(v);
            }
            let mut i = 0usize;
            group.bench_with_input(BenchmarkId::new(format!("{label}/periodization"), tau), &tau, |b, _| {
                b.iter(|| {
                    i = (i + 1) & 4095;
                    black_box(est.push(black_box(xs[i])))
                })
            });
        }
    }
    group.finish();
}

fn full_dwt_1024(c: &mut Criterion) {
    let mut group = c.benchmark_group("dwt_1024");
    let x = series(1024);
    for name in ["haar", "db4", "bior3.5", "coif5"] {
        let w = Wavelet::new(name).unwrap();
        let levels = dwt_max_level(1024, w.filter_len()).max(1);
        for mode in [Mode::Periodization, Mode::Symmetric] {
            let mut plan = Dwt::new(w.clone(), mode, 1024, levels).unwrap();
            let mut out = vec![0.0; 1024];
            group.bench_function(format!("forward/{name}/{mode}/L{levels}"), |b| {
                b.iter(|| plan.forward(black_box(&x)).unwrap())
            });
            group.bench_function(format!("forward+inverse/{name}/{mode}/L{levels}"), |b| {
                b.iter(|| {
                    plan.forward(black_box(&x)).unwrap();
                    plan.inverse(&mut out).unwrap();
                    black_box(out[1023])
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300))
        .measurement_time(std::time::Duration::from_millis(800));
    targets = estimator_update, full_dwt_1024
}
criterion_main!(benches);
