//! Hand-checked vectors embedded in the test (no shared data needed): PyWavelets 1.9.0 values quoted in
//! METHOD-NOTES §1.3–1.5 and the numbers docs/wavelet.md states about the τ = 4 degeneracy and boundary modes.

use rtkwave_wavelet::{dwt, newest_sample_weights, EstimatorConfig, EstimatorMode, Mode, SlidingEstimator, Wavelet};

const X: [f64; 16] = [
    0.0031,
    0.001980339887499,
    0.013455705045849,
    0.021680339887499,
    0.016721130325903,
    0.0192,
    0.022921130325903,
    0.010080339887499,
    0.012955705045849,
    0.008880339887499,
    -0.0035,
    -0.005280339887499,
    -0.013155705045849,
    -0.011380339887499,
    -0.021621130325903,
    -0.0196,
];

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn bior35_periodization_one_level() {
    // METHOD-NOTES §1.5 (15 decimals; the input above is also rounded to 15 decimals, so 2e-15).
    let w = Wavelet::new("bior3.5").unwrap();
    let (ca, cd) = dwt(&X, &w, Mode::Periodization).unwrap();
    let ca_ref = [
        0.005623882060285,
        0.026324232831688,
        0.026816889282204,
        0.024182658018958,
        0.016448595387907,
        -0.009379461955969,
        -0.014676582932567,
        -0.035432863018921,
    ];
    let cd_ref = [
        -0.006437267742336,
        0.001755943082224,
        0.001095276333917,
        -0.005706011669641,
        0.000239398851856,
        0.002951291395275,
        0.00383020048915,
        -0.001487920412753,
    ];
    assert!(close(&ca, &ca_ref, 2e-15), "{ca:?}");
    assert!(close(&cd, &cd_ref, 2e-15), "{cd:?}");
}

#[test]
fn sliding_estimates_tau4_and_tau8() {
    let run = |name: &str, tau: usize| -> Vec<f64> {
        let mut est = SlidingEstimator::new(EstimatorConfig::paper(Wavelet::new(name).unwrap(), tau)).unwrap();
        X.iter().filter_map(|&v| est.push(v)).collect()
    };
    // τ = 4, epochs 3..8: equals (x[k−1] + x[k]) / 2 for bior3.5 and rbio3.5 (METHOD-NOTES §1.5).
    let tau4 = [
        0.017568022466674,
        0.019200735106701,
        0.017960565162952,
        0.021060565162952,
        0.016500735106701,
        0.011518022466674,
    ];
    for name in ["bior3.5", "rbio3.5"] {
        assert!(close(&run(name, 4)[..6], &tau4, 2e-15), "{name}");
    }
    // τ = 8, bior3.5, epochs 7..12.
    let tau8 = [
        0.013970469083811,
        0.009458146361732,
        0.010049847000419,
        0.004694648889488,
        -0.002687891317825,
        -0.006709775910112,
    ];
    assert!(close(&run("bior3.5", 8)[..6], &tau8, 2e-15));
}

#[test]
fn newest_sample_weights_per_mode() {
    // METHOD-NOTES §1.4 (fir.py, PyWavelets): bior3.5, all finest details zeroed, oldest → newest.
    let w = Wavelet::new("bior3.5").unwrap();
    let weights = |mode, tau| newest_sample_weights(&w, mode, tau, 1).unwrap();
    assert!(close(&weights(Mode::Periodization, 4), &[0.0, 0.0, 0.5, 0.5], 1e-15));
    assert!(close(&weights(Mode::Reflect, 4), &[-0.1196, 0.0, 0.6196, 0.5], 5e-5));
    assert!(close(&weights(Mode::Symmetric, 4), &[0.0371, -0.1113, 0.1113, 0.9629], 5e-5));
    let tau8 = [0.1328125, 0.021484375, 0.037109375, 0.0, -0.1328125, -0.021484375, 0.462890625, 0.5];
    assert!(close(&weights(Mode::Periodization, 8), &tau8, 1e-15));
    // Same τ = 4 periodization projection for the other spline / Haar wavelets (METHOD-NOTES §1.4).
    for name in ["rbio3.5", "bior1.5", "haar"] {
        let w = Wavelet::new(name).unwrap();
        assert!(close(&newest_sample_weights(&w, Mode::Periodization, 4, 1).unwrap(), &[0.0, 0.0, 0.5, 0.5], 1e-15));
    }
}

/// Standard normal samples: xorshift64* + Box–Muller (same generator as examples/boundary_modes.rs).
fn gauss(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed;
    let mut uniform = move || {
        s ^= s >> 12;
        s ^= s << 25;
        s ^= s >> 27;
        ((s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (u, v) = (uniform(), uniform());
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        })
        .collect()
}

fn residual_std(mode: Mode, estimator_mode: EstimatorMode, tau: usize) -> f64 {
    let mut cfg = EstimatorConfig::paper(Wavelet::new("bior3.5").unwrap(), tau);
    cfg.mode = mode;
    cfg.estimator_mode = estimator_mode;
    let mut est = SlidingEstimator::new(cfg).unwrap();
    let r: Vec<f64> =
        gauss(0x5EED + tau as u64, 20_000).into_iter().filter_map(|v| est.push(v).map(|e| v - e)).collect();
    let m = r.iter().sum::<f64>() / r.len() as f64;
    (r.iter().map(|v| (v - m).powi(2)).sum::<f64>() / r.len() as f64).sqrt()
}

#[test]
fn white_noise_residual_by_boundary_mode() {
    // METHOD-NOTES §1.4 Monte-Carlo (sim_check.py, PyWavelets, 2000 windows): std(x_last − estimate_last)/σ.
    // 20 000 epochs here: the standard error of a std estimate is ≈ 0.5 %, so ±0.03 covers both runs' noise.
    for (mode, tau, expected) in [
        (Mode::Periodization, 4, 0.70),
        (Mode::Periodization, 8, 0.66),
        (Mode::Periodization, 16, 0.66),
        (Mode::Reflect, 4, 0.77),
        (Mode::Reflect, 8, 0.66),
        (Mode::Reflect, 16, 0.73),
        (Mode::Symmetric, 8, 0.13),
        (Mode::Symmetric, 16, 0.14),
    ] {
        let s = residual_std(mode, EstimatorMode::Paper, tau);
        assert!((s - expected).abs() < 0.03, "{mode} tau={tau}: {s}");
    }
    // Symmetric and smooth at τ = 4: the estimate is the current sample itself (residual removed entirely).
    assert!(residual_std(Mode::Symmetric, EstimatorMode::Paper, 4) < 1e-12);
    assert!(residual_std(Mode::Smooth, EstimatorMode::Paper, 4) < 1e-12);
    // Causal mode never sees x_k: for white noise the residual std must exceed σ (var = σ² + var(estimate)).
    for mode in [Mode::Periodization, Mode::Symmetric] {
        for tau in [4, 16] {
            let s = residual_std(mode, EstimatorMode::Causal, tau);
            assert!(s > 1.1, "{mode} tau={tau}: {s}");
        }
    }
}
