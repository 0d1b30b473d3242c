//! Stationary (undecimated, "à trous") wavelet transform in PyWavelets' `swt` / `iswt` layout.
//!
//! Level j (1-based) filters the level j − 1 approximation, periodically, with the filters upsampled by
//! `s = 2^(j−1)` (Holschneider et al. 1989; Nason & Silverman 1995, *The stationary wavelet transform and some
//! statistical applications*, Lecture Notes in Statistics 103):
//! `cA_j[o] = Σ_m dec_lo[m] · cA_(j−1)[(o + s F/2 − s m) mod n]`, and `cD_j` with `dec_hi`. The even samples of
//! `cA_1` are the periodisation DWT. The inverse averages the two interleaved periodisation inverses at each
//! level, as `pywt.iswt` does.

use crate::dwt::synthesis;
use crate::error::WaveletError;
use crate::mode::Mode;
use crate::wavelet::Wavelet;

/// One level of the stationary transform: `(cA_j, cD_j)`, each as long as the signal.
pub type SwtLevel = (Vec<f64>, Vec<f64>);

/// Deepest level the stationary transform allows for `n` samples: the number of times 2 divides n
/// (PyWavelets `swt_max_level`).
pub fn swt_max_level(n: usize) -> usize {
    if n == 0 {
        0
    } else {
        n.trailing_zeros() as usize
    }
}

fn check(n: usize, level: usize) -> Result<(), WaveletError> {
    if n == 0 {
        return Err(WaveletError::EmptySignal { what: "swt" });
    }
    if level == 0 || level > 32 {
        return Err(WaveletError::InvalidLevel { level, reason: "must be between 1 and 32" });
    }
    if level > swt_max_level(n) {
        return Err(WaveletError::SwtLength { len: n, level });
    }
    Ok(())
}

/// One à trous level: `out_lo/out_hi[o] = Σ_m f[m] x[(o + s F/2 − s m) mod n]`.
fn swt_level(x: &[f64], lo: &[f64], hi: &[f64], step: usize, a: &mut [f64], d: &mut [f64]) {
    let n = x.len();
    let f = lo.len();
    let offset = (step * f / 2) % n;
    let stride = step % n;
    for o in 0..n {
        let (mut sa, mut sd) = (0.0, 0.0);
        // index = (o + offset − m·step) mod n, walked downwards
        let mut idx = (o + offset) % n;
        for m in 0..f {
            let v = x[idx];
            sa += lo[m] * v;
            sd += hi[m] * v;
            idx = (idx + n - stride) % n;
        }
        a[o] = sa;
        d[o] = sd;
    }
}

/// Multi-level stationary transform (PyWavelets `pywt.swt(x, wavelet, level)`), returning
/// `[(cA_n, cD_n), …, (cA_1, cD_1)]`. The length must be divisible by `2^level`.
pub fn swt(x: &[f64], wavelet: &Wavelet, level: usize) -> Result<Vec<SwtLevel>, WaveletError> {
    let n = x.len();
    check(n, level)?;
    let mut out: Vec<SwtLevel> = Vec::with_capacity(level);
    let mut current = x.to_vec();
    for j in 0..level {
        let (mut a, mut d) = (vec![0.0; n], vec![0.0; n]);
        swt_level(&current, wavelet.dec_lo(), wavelet.dec_hi(), 1 << j, &mut a, &mut d);
        current.copy_from_slice(&a);
        out.push((a, d));
    }
    out.reverse();
    Ok(out)
}

/// Inverse stationary transform (PyWavelets `pywt.iswt`): uses `cA_n` and every `cD_j`.
pub fn iswt(coeffs: &[SwtLevel], wavelet: &Wavelet) -> Result<Vec<f64>, WaveletError> {
    let levels = coeffs.len();
    let first = coeffs.first().ok_or(WaveletError::EmptySignal { what: "iswt" })?;
    let n = first.0.len();
    check(n, levels)?;
    for (a, d) in coeffs {
        for (what, v) in [("iswt approximation", a), ("iswt detail", d)] {
            if v.len() != n {
                return Err(WaveletError::LengthMismatch { what, expected: n, got: v.len() });
            }
        }
    }
    let (lo, hi) = (wavelet.rec_lo(), wavelet.rec_hi());
    let mut output = first.0.clone();
    let mut ea = vec![0.0; n / 2];
    let mut ed = vec![0.0; n / 2];
    let mut oa = vec![0.0; n / 2];
    let mut od = vec![0.0; n / 2];
    let mut x1 = vec![0.0; n];
    let mut x2 = vec![0.0; n];
    for j in (1..=levels).rev() {
        let step = 1usize << (j - 1);
        let cd = &coeffs[levels - j].1;
        let m = n / step; // samples per interleaved sub-sequence (even)
        for first in 0..step {
            let h = m / 2;
            for p in 0..h {
                let (ie, io) = (first + 2 * p * step, first + (2 * p + 1) * step);
                ea[p] = output[ie];
                ed[p] = cd[ie];
                oa[p] = output[io];
                od[p] = cd[io];
            }
            synthesis(&ea[..h], &ed[..h], lo, hi, Mode::Periodization, &mut x1[..m]);
            synthesis(&oa[..h], &od[..h], lo, hi, Mode::Periodization, &mut x2[..m]);
            for q in 0..m {
                // x2 rolled right by one sample
                let rolled = x2[(q + m - 1) % m];
                output[first + q * step] = 0.5 * (x1[q] + rolled);
            }
        }
    }
    Ok(output)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dwt::dwt;

    #[test]
    fn level_one_even_samples_are_the_periodization_dwt() {
        let x: Vec<f64> = (0..16).map(|i| (i as f64 * 0.7).sin() + 0.1 * i as f64).collect();
        for name in ["haar", "db3", "bior3.5", "rbio3.5", "coif2"] {
            let w = Wavelet::new(name).unwrap();
            let c = swt(&x, &w, 1).unwrap();
            let (a, d) = dwt(&x, &w, Mode::Periodization).unwrap();
            for k in 0..8 {
                assert!((c[0].0[2 * k] - a[k]).abs() < 1e-14, "{name}");
                assert!((c[0].1[2 * k] - d[k]).abs() < 1e-14, "{name}");
            }
        }
    }

    #[test]
    fn haar_level_two_by_hand() {
        // Level 2 Haar: cA_2[o] = (x[o] + x[o+1] + x[o+2] + x[o+3])/2 with the pywt offsets:
        // cA_1[o] = (x[o] + x[o+1])/√2 (o + F/2 − m, F = 2), cA_2[o] = (cA_1[o] + cA_1[o+2])/√2 (s F/2 = 2).
        let w = Wavelet::new("haar").unwrap();
        let x = [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0, 128.0];
        let c = swt(&x, &w, 2).unwrap();
        for o in 0..8 {
            let expected = (x[o] + x[(o + 1) % 8] + x[(o + 2) % 8] + x[(o + 3) % 8]) / 2.0;
            assert!((c[0].0[o] - expected).abs() < 1e-12, "o={o}: {} vs {expected}", c[0].0[o]);
        }
    }

    #[test]
    fn errors() {
        let w = Wavelet::new("db2").unwrap();
        assert!(matches!(swt(&[1.0; 12], &w, 3), Err(WaveletError::SwtLength { len: 12, level: 3 })));
        assert!(matches!(swt(&[], &w, 1), Err(WaveletError::EmptySignal { .. })));
        assert!(matches!(swt(&[1.0; 8], &w, 0), Err(WaveletError::InvalidLevel { .. })));
        let c = vec![(vec![0.0; 8], vec![0.0; 7])];
        assert!(matches!(iswt(&c, &w), Err(WaveletError::LengthMismatch { .. })));
    }
}
