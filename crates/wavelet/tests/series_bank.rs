//! `SeriesBank` against one `SlidingEstimator` per series: every estimate bit for bit, over long random and
//! pseudorange-like series with gaps (non-finite samples), resets (cycle slips), outliers, repeated values
//! (δ = 0), series that skip samples (their ring slots drift apart from the others': separate update passes),
//! refills (a reset and a run of single pushes, as the multipath corrector's re-referencing does), lanes
//! joining mid-run and lanes left idle, for both threshold kinds, both window modes and both the detected and
//! the baseline build. No tolerance: the bank performs the estimator's floating-point operations.

mod common;
use common::Rng;

fn config(kind: ThresholdKind, estimator_mode: EstimatorMode) -> EstimatorConfig {
    common::default_config(kind, estimator_mode, Extrapolation::Hold)
}

use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, SeriesBank, SlidingEstimator, ThresholdKind, ThresholdScope,
};

/// One series: a pseudorange-like or a noise-like signal.
struct Source {
    pseudorange: bool,
    t: f64,
    last: f64,
}

impl Source {
    fn sample(&mut self, r: &mut Rng) -> f64 {
        self.t += 1.0;
        let u = r.next();
        let v = match u {
            _ if u < 0.003 => f64::NAN,
            _ if u < 0.004 => f64::INFINITY,
            _ if u < 0.02 => self.last,
            _ if u < 0.035 => 40.0 * (r.next() - 0.5),
            _ if self.pseudorange => 1234.5 + 0.3 * (self.t * 1e-3).sin() + 1e-3 * (r.next() - 0.5),
            _ => 0.02 * (self.t * 0.05).sin() + 0.01 * (2.0 * r.next() - 1.0),
        };
        if v.is_finite() {
            self.last = v;
        }
        v
    }
}

/// A bank of `lanes` lanes in `build` (0 the detected default (AVX2), 1 the baseline, 2 AVX-512 where the CPU
/// has it) and one estimator per lane, all of the default configuration with `kind` and `mode`.
fn bank_and_estimators(
    kind: ThresholdKind,
    mode: EstimatorMode,
    build: usize,
    lanes: usize,
) -> (SeriesBank, Vec<SlidingEstimator>) {
    let cfg = config(kind, mode);
    let bank = match build {
        1 => SeriesBank::new_baseline(cfg.clone(), lanes),
        2 => SeriesBank::new_avx512(cfg.clone(), lanes),
        _ => SeriesBank::new(cfg.clone(), lanes),
    }
    .unwrap()
    .expect("the default configuration's shape");
    let ests = (0..lanes).map(|_| SlidingEstimator::new(cfg.clone()).unwrap()).collect();
    (bank, ests)
}

/// Runs `steps` epochs over lanes paired with estimators; returns the estimates compared.
/// The build a bank runs: 0 the detected default (AVX2), 1 the baseline, 2 AVX-512 (where the CPU has it).
fn run(kind: ThresholdKind, mode: EstimatorMode, build: usize, seed: u64, steps: usize) -> usize {
    let (mut bank, mut ests) = bank_and_estimators(kind, mode, build, 13);
    let mut r = Rng(seed | 1);
    let mut sources: Vec<Source> =
        (0..13).map(|i| Source { pseudorange: i % 3 != 0, t: 100.0 * i as f64, last: 0.0 }).collect();
    let mut compared = 0;
    let mut staged = Vec::new();
    for step in 0..steps {
        // lanes join mid-run
        if step % 700 == 350 && bank.lanes() < 29 {
            assert_eq!(bank.add_lane(), ests.len());
            ests.push(SlidingEstimator::new(config(kind, mode)).unwrap());
            sources.push(Source { pseudorange: r.next() < 0.5, t: 0.0, last: 0.0 });
        }
        staged.clear();
        for lane in 0..bank.lanes() {
            // lane 5 idles for long stretches; every lane skips an epoch now and then
            if (lane == 5 && (step / 400) % 2 == 1) || r.next() < 0.004 {
                continue;
            }
            let u = r.next();
            if u < 0.002 {
                bank.reset(lane);
                ests[lane].reset();
            } else if u < 0.003 {
                // a refill: reset, then a run of single pushes (only the last estimate kept)
                bank.reset(lane);
                ests[lane].reset();
                let k = 40 + (r.next() * 30.0) as usize;
                for _ in 0..k {
                    let v = sources[lane].sample(&mut r);
                    let (a, b) = (bank.push(lane, v), ests[lane].push(v));
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "refill lane {lane} step {step}");
                }
                continue;
            }
            let v = sources[lane].sample(&mut r);
            bank.stage(lane, v);
            staged.push((lane, ests[lane].push(v)));
        }
        bank.flush();
        for &(lane, want) in &staged {
            let got = bank.last_estimate(lane);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "lane {lane} step {step}: {got:?} vs {want:?}");
            assert_eq!(bank.filled(lane), ests[lane].filled(), "lane {lane} step {step}");
            compared += want.is_some() as usize;
        }
    }
    compared
}

#[test]
fn lanes_equal_estimators_bit_for_bit() {
    for (i, kind) in [ThresholdKind::Soft, ThresholdKind::Hard].into_iter().enumerate() {
        for (j, mode) in [EstimatorMode::Paper, EstimatorMode::Causal].into_iter().enumerate() {
            for build in 0..3 {
                let seed = 0x5eed_0000 + (6 * i + 3 * j + build) as u64;
                let n = run(kind, mode, build, seed, 3000);
                // most epochs of most lanes estimate (windows of 64 between resets and gaps)
                assert!(n > 15_000, "{kind:?} {mode:?} build {build}: only {n} estimates compared");
            }
        }
    }
}

/// The same lane pushed twice before a flush, resets of staged lanes and pushes to lanes that do not exist.
#[test]
fn restaging_and_resetting_staged_lanes_keep_the_order_of_pushes() {
    let cfg = config(ThresholdKind::Soft, EstimatorMode::Paper);
    let mut bank = SeriesBank::new(cfg.clone(), 3).unwrap().unwrap();
    let mut est = SlidingEstimator::new(cfg).unwrap();
    let mut r = Rng(77);
    for k in 0..400 {
        let v = r.next();
        bank.stage(1, v);
        let want = est.push(v);
        if k % 50 == 49 {
            bank.reset(1);
            est.reset();
            assert_eq!(bank.last_estimate(1), None);
            continue;
        }
        if k % 3 == 0 {
            // restaging flushes the staged sample first
            let w = r.next();
            bank.stage(1, w);
            let want2 = est.push(w);
            bank.flush();
            assert_eq!(bank.last_estimate(1).map(f64::to_bits), want2.map(f64::to_bits), "k={k}");
            continue;
        }
        bank.flush();
        assert_eq!(bank.last_estimate(1).map(f64::to_bits), want.map(f64::to_bits), "k={k}");
    }
    bank.stage(7, 1.0);
    bank.flush();
    assert_eq!(bank.last_estimate(7), None);
    assert_eq!(bank.filled(7), 0);
}

#[test]
fn other_configurations_are_refused() {
    let mut cfg = config(ThresholdKind::Soft, EstimatorMode::Paper);
    cfg.window = 32;
    assert!(SeriesBank::new(cfg.clone(), 4).unwrap().is_none());
    cfg.window = 3;
    assert!(SeriesBank::new(cfg, 4).is_err());
    let mut cfg = config(ThresholdKind::Soft, EstimatorMode::Paper);
    cfg.rule.scope = ThresholdScope::Finest;
    assert!(SeriesBank::new(cfg, 4).unwrap().is_none());
}

/// A bank of one chunk (8 lanes) and its estimators fed `sample(step, lane, rng)` for `steps` epochs, every
/// estimate compared bit for bit; returns the number of estimates compared.
fn run_chunk(
    kind: ThresholdKind,
    mode: EstimatorMode,
    build: usize,
    steps: usize,
    sample: &mut dyn FnMut(usize, usize, &mut Rng) -> f64,
) -> usize {
    let (mut bank, mut ests) = bank_and_estimators(kind, mode, build, 8);
    let mut r = Rng(0x1234_5678 + build as u64);
    let mut want = [None; 8];
    let mut compared = 0;
    for step in 0..steps {
        for (lane, est) in ests.iter_mut().enumerate() {
            let v = sample(step, lane, &mut r);
            bank.stage(lane, v);
            want[lane] = est.push(v);
        }
        bank.flush();
        for (lane, want) in want.iter().enumerate() {
            let got = bank.last_estimate(lane);
            let tag = format!("{kind:?} {mode:?} build {build} lane {lane} step {step}");
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{tag}");
            compared += want.is_some() as usize;
        }
    }
    compared
}

/// Gaussian-like noise (the sum of four uniforms, σ ≈ 0.58 · scale).
fn noise(r: &mut Rng, scale: f64) -> f64 {
    scale * (r.next() + r.next() + r.next() + r.next() - 2.0)
}

fn kinds_modes_builds() -> impl Iterator<Item = (ThresholdKind, EstimatorMode, usize)> {
    [ThresholdKind::Soft, ThresholdKind::Hard].into_iter().flat_map(|k| {
        [EstimatorMode::Paper, EstimatorMode::Causal].into_iter().flat_map(move |m| (0..3).map(move |b| (k, m, b)))
    })
}

/// Estimates from the 64th sample on (paper) or the 65th (causal: the window before the push).
fn estimates(mode: EstimatorMode, steps: usize) -> usize {
    8 * (steps - if mode == EstimatorMode::Paper { 63 } else { 64 })
}

/// Noise in every lane (levels of different σ): the estimator usually certifies the λ of levels 1 and 2
/// (`lambda_bound`: λ = +∞ without a median) while the bank takes the exact medians of its networks; both
/// thresholds give `+0.0` for every read coefficient, soft (`|c| ≤ λ`) and hard (`|c| < λ`): the same bits.
#[test]
fn noise_series_certified_by_the_estimator_give_the_same_bits() {
    for (kind, mode, build) in kinds_modes_builds() {
        let n = run_chunk(kind, mode, build, 1500, &mut |_, lane, r| {
            1000.0 + 0.01 * lane as f64 + noise(r, 0.002 * (1 + lane) as f64)
        });
        assert_eq!(n, estimates(mode, 1500), "{kind:?} {mode:?} build {build}");
    }
}

/// Spikes (≈ 400 σ) at the newest sample of all lanes, then of the even lanes only, every 16 epochs, and a lasting
/// step in lane 3 every 128: the estimator's certificate fails for the lanes hit (their level-1 read
/// coefficients exceed λ), holds for the others in the same chunk; the same bits throughout.
#[test]
fn spikes_and_steps_at_the_newest_samples_give_the_same_bits() {
    for (kind, mode, build) in kinds_modes_builds() {
        let hit = |step: usize, lane: usize| {
            step >= 200 && step.is_multiple_of(16) && (step.is_multiple_of(32) || lane.is_multiple_of(2))
        };
        let mut level = [0.0; 8];
        let n = run_chunk(kind, mode, build, 1500, &mut |step, lane, r| {
            if lane == 3 && step.is_multiple_of(128) {
                level[lane] += 0.3;
            }
            let spike = match (hit(step, lane), step.is_multiple_of(64)) {
                (false, _) => 0.0,
                (true, true) => -0.5,
                (true, false) => 0.5,
            };
            500.0 + level[lane] + spike + noise(r, 0.002)
        });
        assert_eq!(n, estimates(mode, 1500), "{kind:?} {mode:?} build {build}");
    }
}
