//! Multi-level pyramidal (Mallat) decomposition and reconstruction.
//!
//! [`Dwt`] is a preallocated plan for one signal length, wavelet, mode and depth: [`Dwt::forward`] and
//! [`Dwt::inverse`] run without heap allocation, and the coefficients can be modified in place between the two
//! (thresholding). [`wavedec`] / [`waverec`] are the allocating PyWavelets-compatible wrappers, with PyWavelets'
//! coefficient order `[cA_n, cD_n, …, cD_1]`.

use std::ops::Range;

use crate::dwt::{analysis_extended, dwt_len, extend, extended_len, idwt, idwt_len, support, synthesis};
use crate::error::WaveletError;
use crate::mode::Mode;
use crate::wavelet::Wavelet;

/// Deepest decomposition accepted; far beyond any useful depth (2^32 samples), it only guards nonsense input.
pub const MAX_LEVELS: usize = 32;

/// A preallocated multi-level DWT plan.
#[derive(Debug, Clone)]
pub struct Dwt {
    wavelet: Wavelet,
    mode: Mode,
    signal_len: usize,
    /// `input_lens[j]`: length of the signal entering level j + 1 (j = 0 is the original signal).
    input_lens: Vec<usize>,
    /// `details[j]`: detail coefficients of level j + 1 (j = 0 finest).
    details: Vec<Vec<f64>>,
    approx: Vec<f64>,
    buf_a: Vec<f64>,
    buf_b: Vec<f64>,
    /// The extended input of one analysis step ([`crate::dwt`]'s `extend`), long enough for the first level.
    ext: Vec<f64>,
    /// Its even and odd samples, split for the analysis loops.
    split: Vec<f64>,
    /// Non-zero tap ranges of `dec_lo` and `dec_hi`.
    taps: (Range<usize>, Range<usize>),
}

impl Dwt {
    /// Plan a `levels`-level decomposition of signals of `signal_len` samples.
    ///
    /// Any `levels ≥ 1` is accepted, also beyond [`crate::dwt_max_level`] (PyWavelets only warns there): short
    /// sliding windows are "all boundary" and are still useful.
    pub fn new(wavelet: Wavelet, mode: Mode, signal_len: usize, levels: usize) -> Result<Self, WaveletError> {
        if signal_len == 0 {
            return Err(WaveletError::EmptySignal { what: "multi-level DWT" });
        }
        if levels == 0 || levels > MAX_LEVELS {
            return Err(WaveletError::InvalidLevel { level: levels, reason: "must be between 1 and 32" });
        }
        let f = wavelet.filter_len();
        let mut input_lens = Vec::with_capacity(levels);
        let mut details = Vec::with_capacity(levels);
        let mut n = signal_len;
        let mut max_len = signal_len + 1;
        let mut max_ext = 0;
        for _ in 0..levels {
            input_lens.push(n);
            let l = dwt_len(n, f, mode);
            details.push(vec![0.0; l]);
            max_len = max_len.max(l).max(idwt_len(l, f, mode));
            max_ext = max_ext.max(extended_len(l, f));
            n = l;
        }
        let taps = (support(wavelet.dec_lo()), support(wavelet.dec_hi()));
        Ok(Dwt {
            wavelet,
            mode,
            signal_len,
            input_lens,
            details,
            approx: vec![0.0; n],
            buf_a: vec![0.0; max_len],
            buf_b: vec![0.0; max_len],
            ext: vec![0.0; max_ext],
            split: vec![0.0; max_ext],
            taps,
        })
    }

    /// The wavelet.
    pub fn wavelet(&self) -> &Wavelet {
        &self.wavelet
    }
    /// The boundary mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// Signal length the plan was made for.
    pub fn signal_len(&self) -> usize {
        self.signal_len
    }
    /// Number of levels.
    pub fn levels(&self) -> usize {
        self.details.len()
    }

    /// Decompose `x` (length [`Dwt::signal_len`]).
    ///
    /// Each level first writes its input as the analysis reads it (`dwt::extend`), then runs plain dot products
    /// over the non-zero taps: the same sums, term by term, as [`crate::dwt()`] (checked bit for bit in the
    /// tests), without a boundary test or a modulo per tap.
    pub fn forward(&mut self, x: &[f64]) -> Result<(), WaveletError> {
        if x.len() != self.signal_len {
            return Err(WaveletError::LengthMismatch { what: "DWT input", expected: self.signal_len, got: x.len() });
        }
        let f = self.wavelet.filter_len();
        let lo = (self.wavelet.dec_lo(), self.taps.0.clone());
        let hi = (self.wavelet.dec_hi(), self.taps.1.clone());
        let l0 = self.details[0].len();
        let ext = &mut self.ext[..extended_len(l0, f)];
        extend(x, f, self.mode, ext);
        analysis_extended(ext, &mut self.split, lo.clone(), hi.clone(), &mut self.buf_a[..l0], &mut self.details[0]);
        for j in 1..self.details.len() {
            let (n, l) = (self.input_lens[j], self.details[j].len());
            let ext = &mut self.ext[..extended_len(l, f)];
            extend(&self.buf_a[..n], f, self.mode, ext);
            analysis_extended(ext, &mut self.split, lo.clone(), hi.clone(), &mut self.buf_a[..l], &mut self.details[j]);
        }
        let l = self.approx.len();
        self.approx.copy_from_slice(&self.buf_a[..l]);
        Ok(())
    }

    /// Reconstruct into `out` (length [`Dwt::signal_len`]) from the current coefficients.
    ///
    /// At each level the reconstructed approximation is cut to the length the analysis saw (PyWavelets'
    /// `waverec` does the same between levels); the final output is cut to the signal length, where
    /// PyWavelets would return one extra sample for odd lengths.
    pub fn inverse(&mut self, out: &mut [f64]) -> Result<(), WaveletError> {
        if out.len() != self.signal_len {
            return Err(WaveletError::LengthMismatch {
                what: "inverse DWT output",
                expected: self.signal_len,
                got: out.len(),
            });
        }
        let (lo, hi) = (self.wavelet.rec_lo(), self.wavelet.rec_hi());
        let f = self.wavelet.filter_len();
        let la = self.approx.len();
        self.buf_a[..la].copy_from_slice(&self.approx);
        for j in (0..self.details.len()).rev() {
            let l = self.details[j].len();
            let m = idwt_len(l, f, self.mode);
            synthesis(&self.buf_a[..l], &self.details[j], lo, hi, self.mode, &mut self.buf_b[..m]);
            std::mem::swap(&mut self.buf_a, &mut self.buf_b);
        }
        out.copy_from_slice(&self.buf_a[..self.signal_len]);
        Ok(())
    }

    /// Length of the signal entering `level` (1 = the original signal), or `None` outside `1..=levels`.
    pub fn input_len(&self, level: usize) -> Option<usize> {
        level.checked_sub(1).and_then(|j| self.input_lens.get(j)).copied()
    }

    /// Coarsest approximation `cA_n`.
    pub fn approx(&self) -> &[f64] {
        &self.approx
    }
    /// Mutable coarsest approximation.
    pub fn approx_mut(&mut self) -> &mut [f64] {
        &mut self.approx
    }
    /// Detail coefficients of `level` (1 = finest), or `None` outside `1..=levels`.
    pub fn detail(&self, level: usize) -> Option<&[f64]> {
        level.checked_sub(1).and_then(|j| self.details.get(j)).map(|v| v.as_slice())
    }
    /// Mutable detail coefficients of `level` (1 = finest).
    pub fn detail_mut(&mut self, level: usize) -> Option<&mut [f64]> {
        level.checked_sub(1).and_then(|j| self.details.get_mut(j)).map(|v| v.as_mut_slice())
    }
    /// Coefficients in PyWavelets' `wavedec` order `[cA_n, cD_n, …, cD_1]` (allocates).
    pub fn coefficients(&self) -> Vec<Vec<f64>> {
        let mut v = Vec::with_capacity(self.details.len() + 1);
        v.push(self.approx.clone());
        v.extend(self.details.iter().rev().cloned());
        v
    }
    /// Replace all coefficients from PyWavelets' order `[cA_n, cD_n, …, cD_1]`; lengths must match the plan.
    pub fn set_coefficients(&mut self, coeffs: &[Vec<f64>]) -> Result<(), WaveletError> {
        let levels = self.details.len();
        if coeffs.len() != levels + 1 {
            return Err(WaveletError::LengthMismatch {
                what: "coefficient list",
                expected: levels + 1,
                got: coeffs.len(),
            });
        }
        if coeffs[0].len() != self.approx.len() {
            return Err(WaveletError::LengthMismatch {
                what: "approximation",
                expected: self.approx.len(),
                got: coeffs[0].len(),
            });
        }
        for (i, c) in coeffs[1..].iter().enumerate() {
            let d = &self.details[levels - 1 - i];
            if c.len() != d.len() {
                return Err(WaveletError::LengthMismatch { what: "detail band", expected: d.len(), got: c.len() });
            }
        }
        self.approx.copy_from_slice(&coeffs[0]);
        for (i, c) in coeffs[1..].iter().enumerate() {
            self.details[levels - 1 - i].copy_from_slice(c);
        }
        Ok(())
    }
}

/// Multi-level decomposition (PyWavelets `pywt.wavedec(x, wavelet, mode, level)`): `[cA_n, cD_n, …, cD_1]`.
pub fn wavedec(x: &[f64], wavelet: &Wavelet, mode: Mode, level: usize) -> Result<Vec<Vec<f64>>, WaveletError> {
    let mut plan = Dwt::new(wavelet.clone(), mode, x.len(), level)?;
    plan.forward(x)?;
    Ok(plan.coefficients())
}

/// Multi-level reconstruction (PyWavelets `pywt.waverec`): between levels an approximation one longer than the
/// next detail band is cut; the result has PyWavelets' length (one more than an odd original length).
pub fn waverec(coeffs: &[Vec<f64>], wavelet: &Wavelet, mode: Mode) -> Result<Vec<f64>, WaveletError> {
    let (first, rest) = coeffs.split_first().ok_or(WaveletError::EmptySignal { what: "waverec" })?;
    let mut a = first.clone();
    for d in rest {
        if a.len() == d.len() + 1 {
            a.truncate(d.len());
        } else if a.len() != d.len() {
            return Err(WaveletError::LengthMismatch { what: "waverec detail band", expected: a.len(), got: d.len() });
        }
        a = idwt(&a, d, wavelet, mode)?;
    }
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn haar_three_levels_by_hand() {
        // Orthonormal Haar on 8 samples: the coarsest approximation is Σx / √8.
        let w = Wavelet::new("haar").unwrap();
        let x = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        let c = wavedec(&x, &w, Mode::Periodization, 3).unwrap();
        assert_eq!(c.iter().map(Vec::len).collect::<Vec<_>>(), [1, 1, 2, 4]);
        assert!((c[0][0] - 36.0 / 8f64.sqrt()).abs() < 1e-14);
        // cD_3 = (Σ first half − Σ second half)/√8 = (10 − 26)/√8.
        assert!((c[1][0] + 16.0 / 8f64.sqrt()).abs() < 1e-14);
        let r = waverec(&c, &w, Mode::Periodization).unwrap();
        for (u, v) in r.iter().zip(x) {
            assert!((u - v).abs() < 1e-14);
        }
    }

    #[test]
    fn plan_matches_free_functions_and_trims_odd_lengths() {
        let w = Wavelet::new("sym4").unwrap();
        let x: Vec<f64> = (0..37).map(|i| ((i * 7919) % 101) as f64 / 10.0 - 5.0).collect();
        for mode in Mode::ALL {
            let c = wavedec(&x, &w, mode, 3).unwrap();
            let mut plan = Dwt::new(w.clone(), mode, x.len(), 3).unwrap();
            plan.forward(&x).unwrap();
            assert_eq!(plan.coefficients(), c);
            let r = waverec(&c, &w, mode).unwrap();
            assert_eq!(r.len(), 38, "{mode}: pywt returns n + 1 for odd n");
            let mut out = vec![0.0; x.len()];
            plan.inverse(&mut out).unwrap();
            assert_eq!(&r[..37], &out[..]);
            for (u, v) in out.iter().zip(&x) {
                assert!((u - v).abs() < 1e-12, "{mode}");
            }
        }
    }

    #[test]
    fn plan_forward_is_bit_identical_to_chained_single_steps() {
        // The plan's extended-signal analysis must add the same products in the same order as `dwt`, whose
        // boundary handling follows PyWavelets' loops: equality is exact, not within a tolerance.
        for name in crate::WAVELET_NAMES {
            let w = Wavelet::new(name).unwrap();
            for mode in Mode::ALL {
                for n in (1..=24).chain([31, 64, 65]) {
                    let x: Vec<f64> = (0..n).map(|i| ((i * 7919 + n) % 101) as f64 / 7.0 - 6.0).collect();
                    let mut plan = Dwt::new(w.clone(), mode, n, 4).unwrap();
                    plan.forward(&x).unwrap();
                    let mut a = x.clone();
                    for level in 1..=4 {
                        let (ca, cd) = crate::dwt(&a, &w, mode).unwrap();
                        assert_eq!(plan.detail(level).unwrap(), &cd[..], "{name} {mode} n={n} level {level}");
                        a = ca;
                    }
                    assert_eq!(plan.approx(), &a[..], "{name} {mode} n={n}");
                }
            }
        }
    }

    #[test]
    fn plan_errors() {
        let w = Wavelet::new("db2").unwrap();
        assert!(matches!(Dwt::new(w.clone(), Mode::Zero, 0, 1), Err(WaveletError::EmptySignal { .. })));
        assert!(matches!(Dwt::new(w.clone(), Mode::Zero, 8, 0), Err(WaveletError::InvalidLevel { .. })));
        let mut p = Dwt::new(w.clone(), Mode::Zero, 8, 2).unwrap();
        assert!(matches!(p.forward(&[0.0; 7]), Err(WaveletError::LengthMismatch { expected: 8, got: 7, .. })));
        assert!(p.detail(0).is_none() && p.detail(3).is_none() && p.detail(2).is_some());
        assert!(matches!(
            waverec(&[vec![1.0; 5], vec![1.0; 3]], &w, Mode::Zero),
            Err(WaveletError::LengthMismatch { .. })
        ));
    }
}
