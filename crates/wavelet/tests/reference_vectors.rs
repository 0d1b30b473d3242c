//! Comparison with PyWavelets 1.9.0 outputs in `../shared/reference/wavelet_reference_vectors.json`
//! (made by METHOD-NOTES' `refvec.py`): one-level `pywt.dwt`, MAD σ, universal λ, hard threshold, `pywt.idwt`,
//! and the sliding-window estimate at the newest sample for τ = 4 and τ = 8, for bior3.5 / rbio3.5 under
//! periodization and symmetric extension.
//!
//! The file is found through `RTKWAVE_REFERENCE` (a directory) or `<workspace>/../shared/reference`; when absent
//! the test prints a message and returns.

use std::path::PathBuf;

use rtkwave_wavelet::{
    dwt, idwt, mad_sigma, universal_threshold, EstimatorConfig, Mode, SlidingEstimator, ThresholdKind, Wavelet,
};
use serde_json::Value;

fn reference_file() -> PathBuf {
    let dir = std::env::var_os("RTKWAVE_REFERENCE")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join("../shared/reference"));
    dir.join("wavelet_reference_vectors.json")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

/// Largest |a − b| over two equal-length slices.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn pywavelets_reference_vectors() {
    let path = reference_file();
    let Ok(text) = std::fs::read_to_string(&path) else {
        println!("reference vectors not found at {}; skipping", path.display());
        return;
    };
    let doc: Value = serde_json::from_str(&text).expect("valid JSON");
    let x = floats(&doc["x"]);
    assert_eq!(x.len(), 16);
    // Tolerance: every value is a sum of ≤ 12 products of magnitude ≤ 0.03; PyWavelets and this crate add them
    // in different orders, so results may differ by a few ulp of 0.03 (≈ 3.5e-18 each); 1e-16 is ~30 ulp.
    let tol = 1e-16;
    let mut worst: f64 = 0.0;
    let mut cases = 0;
    for (key, case) in doc.as_object().expect("object") {
        let Some((name, mode)) = key.split_once('/') else { continue };
        let w = Wavelet::new(name).unwrap();
        let mode: Mode = mode.parse().unwrap();
        let (ca, cd) = dwt(&x, &w, mode).unwrap();
        let d = max_diff(&ca, &floats(&case["cA"])).max(max_diff(&cd, &floats(&case["cD"])));
        assert!(d < tol, "{key} coefficients: {d:e}");
        worst = worst.max(d);

        let sigma = mad_sigma(&cd);
        let lambda = universal_threshold(sigma, x.len());
        let ds = (sigma - case["sigma"].as_f64().unwrap()).abs().max((lambda - case["lambda"].as_f64().unwrap()).abs());
        assert!(ds < tol, "{key} sigma/lambda: {ds:e}");
        worst = worst.max(ds);

        let mut cdt = cd.clone();
        rtkwave_wavelet::threshold(&mut cdt, lambda, ThresholdKind::Hard);
        assert_eq!(cdt, floats(&case["cD_thr"]), "{key} thresholded details");
        let est = idwt(&ca, &cdt, &w, mode).unwrap();
        let d = max_diff(&est[..16], &floats(&case["estimate"]));
        assert!(d < tol, "{key} estimate: {d:e}");
        worst = worst.max(d);

        for tau in [4usize, 8] {
            let expected = floats(&case[format!("sliding_tau{tau}_last").as_str()]);
            let mut cfg = EstimatorConfig::paper(w.clone(), tau);
            cfg.mode = mode;
            let mut est = SlidingEstimator::new(cfg).unwrap();
            let got: Vec<f64> = x.iter().filter_map(|&v| est.push(v)).collect();
            let d = max_diff(&got, &expected);
            assert!(d < tol, "{key} sliding tau={tau}: {d:e}");
            worst = worst.max(d);
        }
        cases += 1;
    }
    assert_eq!(cases, 4, "expected the four bior3.5/rbio3.5 × periodization/symmetric cases");
    println!("largest difference against the PyWavelets vectors: {worst:e}");
}
