//! Property tests of the transforms, thresholding and estimator.

use proptest::prelude::*;
use rtkwave_wavelet::{
    denoise, dwt, hard_threshold, iswt, soft_threshold, swt, wavedec, wavelet_names, Dwt, EstimatorConfig, Mode,
    NoiseSigma, SlidingEstimator, ThresholdKind, ThresholdRule, ThresholdScope, Wavelet, WAVELET_NAMES,
};

fn wavelet_at(i: usize) -> Wavelet {
    Wavelet::new(WAVELET_NAMES[i % WAVELET_NAMES.len()]).unwrap()
}

fn signal(len: usize, seed: u64) -> Vec<f64> {
    // xorshift64*: deterministic, platform independent
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Round trip through the plan; error relative to max(1, max|x|).
fn reconstruction_error(w: &Wavelet, mode: Mode, x: &[f64], levels: usize) -> f64 {
    let mut plan = Dwt::new(w.clone(), mode, x.len(), levels).unwrap();
    plan.forward(x).unwrap();
    let mut out = vec![0.0; x.len()];
    plan.inverse(&mut out).unwrap();
    let e = out.iter().zip(x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    e / max_abs(x).max(1.0)
}

#[test]
fn perfect_reconstruction_every_wavelet_mode_and_length() {
    // Exhaustive sweep: 55 wavelets × 7 modes × lengths 1..=40 and a few long ones × 1..=3 levels.
    let lengths: Vec<usize> = (1..=40).chain([63, 64, 100, 129]).collect();
    let mut worst: f64 = 0.0;
    for name in wavelet_names() {
        let w = Wavelet::new(name).unwrap();
        for mode in Mode::ALL {
            for &n in &lengths {
                let x = signal(n, n as u64 * 31 + name.len() as u64);
                for levels in 1..=3 {
                    let e = reconstruction_error(&w, mode, &x, levels);
                    assert!(e < 1e-10, "{name} {mode} n={n} levels={levels}: {e:e}");
                    worst = worst.max(e);
                }
            }
        }
    }
    println!("worst relative reconstruction error: {worst:e}");
}

#[test]
fn rbio35_kills_quartics_but_not_quintics() {
    // Interior analysis details of rbio3.5 vanish for polynomials of degree ≤ 4 (its analysis wavelet has five
    // vanishing moments; METHOD-NOTES §1.2), and not for degree 5.
    let w = Wavelet::new("rbio3.5").unwrap();
    let n = 64;
    let f = w.filter_len();
    for (degree, vanishes) in [(3, true), (4, true), (5, false)] {
        let x: Vec<f64> = (0..n).map(|t| (t as f64 / n as f64).powi(degree)).collect();
        let (_, d) = dwt(&x, &w, Mode::Symmetric).unwrap();
        let interior: Vec<f64> = (0..d.len()).filter(|k| 2 * k + 1 >= f - 1 && 2 * k + 1 < n).map(|k| d[k]).collect();
        let m = max_abs(&interior);
        assert_eq!(m < 1e-13, vanishes, "degree {degree}: max interior detail {m:e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn perfect_reconstruction_random(
        wi in 0usize..55, mi in 0usize..7, n in 1usize..200, levels in 1usize..5,
        scale in -6.0f64..6.0, seed in any::<u64>(),
    ) {
        let w = wavelet_at(wi);
        let mode = Mode::ALL[mi];
        let x: Vec<f64> = signal(n, seed).iter().map(|v| v * 10f64.powf(scale)).collect();
        let e = reconstruction_error(&w, mode, &x, levels);
        prop_assert!(e < 1e-10, "{} {} n={} levels={}: {:e}", w.name(), mode, n, levels, e);
    }

    #[test]
    fn transform_is_linear(
        wi in 0usize..55, mi in 0usize..7, n in 1usize..100, a in -5.0f64..5.0, b in -5.0f64..5.0,
        seed in any::<u64>(),
    ) {
        let w = wavelet_at(wi);
        let mode = Mode::ALL[mi];
        let x = signal(n, seed);
        let y = signal(n, seed ^ 0xABCD);
        let z: Vec<f64> = x.iter().zip(&y).map(|(p, q)| a * p + b * q).collect();
        let (cx, cy, cz) = (wavedec(&x, &w, mode, 2).unwrap(), wavedec(&y, &w, mode, 2).unwrap(), wavedec(&z, &w, mode, 2).unwrap());
        for ((bx, by), bz) in cx.iter().zip(&cy).zip(&cz) {
            for ((p, q), r) in bx.iter().zip(by).zip(bz) {
                // each coefficient is a sum of O(10²) products of size ≤ 10: rounding well below 1e-11
                prop_assert!((a * p + b * q - r).abs() < 1e-11 * (1.0 + r.abs()));
            }
        }
    }

    #[test]
    fn orthogonal_periodization_keeps_energy(wi in 0usize..55, k in 1usize..8, levels in 1usize..4, seed in any::<u64>()) {
        let w = wavelet_at(wi);
        prop_assume!(w.is_orthogonal());
        let n = k << levels; // divisible by 2^levels: no odd-length padding at any level
        let x = signal(n, seed);
        let c = wavedec(&x, &w, Mode::Periodization, levels).unwrap();
        let ex: f64 = x.iter().map(|v| v * v).sum();
        let ec: f64 = c.iter().flatten().map(|v| v * v).sum();
        prop_assert!((ex - ec).abs() < 1e-12 * ex.max(1e-300), "{}: {} vs {}", w.name(), ex, ec);
    }

    #[test]
    fn rbio35_interior_details_vanish_for_polynomials(
        coeffs in proptest::collection::vec(-3.0f64..3.0, 5), n in 24usize..120, mi in 0usize..7,
    ) {
        let w = Wavelet::new("rbio3.5").unwrap();
        let mode = Mode::ALL[mi];
        let x: Vec<f64> = (0..n).map(|t| {
            let u = t as f64 / n as f64;
            coeffs.iter().rev().fold(0.0, |acc, c| acc * u + c)
        }).collect();
        let (_, d) = dwt(&x, &w, mode).unwrap();
        let f = w.filter_len();
        // interior: the 12 taps read only x[0..n] (periodization reads x[(2k + 6 − j) mod n'])
        let offset = if mode == Mode::Periodization { f / 2 } else { 1 };
        let bound = 1e-12 * (1.0 + max_abs(&x));
        for (k, dk) in d.iter().enumerate() {
            let c = 2 * k + offset;
            if c + 1 >= f && c < n {
                prop_assert!(dk.abs() < bound, "{} k={}: {:e}", mode, k, dk);
            }
        }
    }

    #[test]
    fn thresholding_idempotent(d in proptest::collection::vec(-10.0f64..10.0, 0..50), l in 0.0f64..5.0, m in 0.0f64..5.0) {
        let mut h = d.clone();
        hard_threshold(&mut h, l);
        let mut hh = h.clone();
        hard_threshold(&mut hh, l);
        prop_assert_eq!(&h, &hh);
        // soft thresholding is not idempotent but a semigroup: S_m ∘ S_l = S_(l+m)
        let mut s = d.clone();
        soft_threshold(&mut s, l);
        soft_threshold(&mut s, m);
        let mut s2 = d.clone();
        soft_threshold(&mut s2, l + m);
        for (a, b) in s.iter().zip(&s2) {
            prop_assert!((a - b).abs() < 1e-14);
        }
    }

    #[test]
    fn hard_denoising_idempotent_under_periodization(
        wi in 0usize..55, k in 2usize..12, levels in 1usize..3, sigma in 0.01f64..1.0, seed in any::<u64>(),
        scope in 0usize..3,
    ) {
        // Periodization is an invertible square transform, so re-analysing the denoised signal gives back the
        // thresholded coefficients, which a fixed λ (known σ) keeps: denoise ∘ denoise = denoise.
        let w = wavelet_at(wi);
        let n = k << levels;
        let x: Vec<f64> = signal(n, seed).iter().enumerate().map(|(i, v)| v + (i as f64 / 3.0).sin()).collect();
        let rule = ThresholdRule {
            kind: ThresholdKind::Hard,
            sigma: NoiseSigma::Known(sigma),
            scope: [ThresholdScope::Finest, ThresholdScope::AllLevels, ThresholdScope::LevelDependent][scope],
        };
        let (y, _) = denoise(&x, &w, Mode::Periodization, levels, &rule).unwrap();
        let (z, _) = denoise(&y, &w, Mode::Periodization, levels, &rule).unwrap();
        for (a, b) in y.iter().zip(&z) {
            prop_assert!((a - b).abs() < 1e-10, "{}: {} vs {}", w.name(), a, b);
        }
    }

    #[test]
    fn swt_round_trip_and_shift_invariance(wi in 0usize..55, k in 1usize..6, levels in 1usize..4, seed in any::<u64>()) {
        let w = wavelet_at(wi);
        let n = k << levels;
        let x = signal(n, seed);
        let c = swt(&x, &w, levels).unwrap();
        let r = iswt(&c, &w).unwrap();
        for (a, b) in r.iter().zip(&x) {
            prop_assert!((a - b).abs() < 1e-10, "{}", w.name());
        }
        // shift invariance: swt(roll(x, 1)) = roll(swt(x), 1)
        let mut xs = x.clone();
        xs.rotate_right(1);
        let cs = swt(&xs, &w, levels).unwrap();
        for ((a, d), (as_, ds)) in c.iter().zip(&cs) {
            for i in 0..n {
                prop_assert!((a[i] - as_[(i + 1) % n]).abs() < 1e-12 && (d[i] - ds[(i + 1) % n]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn tau4_periodization_estimate_is_mean_of_last_two(
        wi in 0usize..4, samples in proptest::collection::vec(-1.0f64..1.0, 4..40),
    ) {
        // METHOD-NOTES §1.4: λ = 1.2343 (|a| + |b|) exceeds both finest coefficients, so both are zeroed and the
        // newest-sample estimate is (x[k−1] + x[k]) / 2 for these spline / Haar wavelets.
        let name = ["bior3.5", "rbio3.5", "bior1.5", "haar"][wi];
        let mut est = SlidingEstimator::new(EstimatorConfig::paper(Wavelet::new(name).unwrap(), 4)).unwrap();
        for (k, &v) in samples.iter().enumerate() {
            let e = est.push(v);
            if k >= 3 {
                let e = e.unwrap();
                prop_assert!((e - 0.5 * (samples[k - 1] + samples[k])).abs() < 1e-14, "{} k={}", name, k);
                let s = est.last_summary().unwrap();
                prop_assert_eq!((s.zeroed_finest, s.count_finest), (2, 2));
            } else {
                prop_assert!(e.is_none());
            }
        }
    }
}
