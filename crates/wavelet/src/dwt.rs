//! One level of the discrete wavelet transform and its inverse, bit-for-bit in PyWavelets' layout.
//!
//! Analysis (Mallat 1989, *IEEE PAMI* 11:674, eq. 38–39, written as a convolution followed by decimation):
//!
//! * padded modes: `cA[k] = Σ_j dec_lo[j] · x̃[2k + 1 − j]`, `k = 0 .. ⌊(n + F − 1)/2⌋`, where `x̃` is the
//!   extension of `x` given by [`Mode`];
//! * periodisation: `cA[k] = Σ_j dec_lo[j] · x_p[(2k + F/2 − j) mod n']`, `k = 0 .. n'/2`, with `n' = n` for even
//!   n and the signal extended by a copy of its last sample for odd n (METHOD-NOTES §1.4);
//!
//! and likewise `cD` with `dec_hi`. Synthesis is the "valid" part of the upsampled convolution:
//!
//! * padded modes: `x[2m + e] = Σ_(j < F/2) rec_lo[2j + e] cA[m + F/2 − 1 − j] + rec_hi[2j + e] cD[…]`,
//!   giving `2L − F + 2` samples (PyWavelets `idwt_buffer_length`);
//! * periodisation: `x[(2k + j − F/2 + 1) mod 2L] += cA[k] rec_lo[j] + cD[k] rec_hi[j]`, giving `2L` samples.
//!
//! The `_into` functions write into caller buffers and never allocate.

use crate::error::WaveletError;
use crate::mode::Mode;
use crate::wavelet::Wavelet;

/// Number of coefficients per band of one analysis step (PyWavelets `dwt_coeff_len`).
pub fn dwt_len(signal_len: usize, filter_len: usize, mode: Mode) -> usize {
    if signal_len == 0 {
        return 0;
    }
    match mode {
        Mode::Periodization => signal_len.div_ceil(2),
        _ => (signal_len + filter_len - 1) / 2,
    }
}

/// Number of samples one synthesis step returns (PyWavelets `idwt_buffer_length`).
pub fn idwt_len(coeff_len: usize, filter_len: usize, mode: Mode) -> usize {
    match mode {
        Mode::Periodization => 2 * coeff_len,
        _ => (2 * coeff_len + 2).saturating_sub(filter_len),
    }
}

/// Deepest level at which the last decomposition still has at least one filter-length of data
/// (PyWavelets `dwt_max_level`: `⌊log2(n / (F − 1))⌋`, 0 if n < F − 1).
pub fn dwt_max_level(signal_len: usize, filter_len: usize) -> usize {
    if filter_len < 2 || signal_len < filter_len - 1 {
        return 0;
    }
    let ratio = signal_len / (filter_len - 1);
    (usize::BITS - 1 - ratio.leading_zeros()) as usize
}

/// One analysis step into caller buffers; `ca` and `cd` must have [`dwt_len`] elements.
pub fn dwt_into(x: &[f64], wavelet: &Wavelet, mode: Mode, ca: &mut [f64], cd: &mut [f64]) -> Result<(), WaveletError> {
    if x.is_empty() {
        return Err(WaveletError::EmptySignal { what: "dwt" });
    }
    let len = dwt_len(x.len(), wavelet.filter_len(), mode);
    if ca.len() != len {
        return Err(WaveletError::LengthMismatch { what: "dwt approximation buffer", expected: len, got: ca.len() });
    }
    if cd.len() != len {
        return Err(WaveletError::LengthMismatch { what: "dwt detail buffer", expected: len, got: cd.len() });
    }
    analysis(x, wavelet.dec_lo(), wavelet.dec_hi(), mode, ca, cd);
    Ok(())
}

/// Analysis with both filters in one pass. Lengths are the caller's responsibility (checked by the public
/// wrappers and by construction in [`crate::Dwt`]).
pub(crate) fn analysis(x: &[f64], lo: &[f64], hi: &[f64], mode: Mode, ca: &mut [f64], cd: &mut [f64]) {
    let n = x.len() as isize;
    let f = lo.len() as isize;
    // Output k reads x̃[c − j], j = 0..F, with c = centre(k).
    let (offset, period) = match mode {
        Mode::Periodization => (f / 2, n + n % 2),
        _ => (1, 0),
    };
    for (k, (a_out, d_out)) in ca.iter_mut().zip(cd.iter_mut()).enumerate() {
        let c = 2 * k as isize + offset;
        let (mut a, mut d) = (0.0, 0.0);
        if c - (f - 1) >= 0 && c < n {
            let window = &x[(c - (f - 1)) as usize..=c as usize];
            for ((&l, &h), &v) in lo.iter().zip(hi).zip(window.iter().rev()) {
                a += l * v;
                d += h * v;
            }
        } else if mode == Mode::Periodization {
            for j in 0..f {
                let i = (c - j).rem_euclid(period);
                let v = x[i.min(n - 1) as usize];
                a += lo[j as usize] * v;
                d += hi[j as usize] * v;
            }
        } else {
            for j in 0..f {
                let v = mode.extended(x, c - j);
                a += lo[j as usize] * v;
                d += hi[j as usize] * v;
            }
        }
        *a_out = a;
        *d_out = d;
    }
}

/// Length of the extended signal [`extend`] builds for an analysis step with `coeff_len` outputs per band:
/// `2·coeff_len + F − 2` samples.
pub(crate) fn extended_len(coeff_len: usize, filter_len: usize) -> usize {
    (2 * coeff_len + filter_len).saturating_sub(2)
}

/// The signal exactly as the analysis outputs read it, so that output k is the plain dot product
/// `Σ_j h[j] · ext[2k + F − 1 − j]` for every k (no boundary test, no modulo in the inner loop):
///
/// * padded modes: `ext[m] = x̃[m + 2 − F]` (the [`Mode`] extension);
/// * periodisation: `ext[m] = x_p[(m + 1 − F/2) mod n']`, with `x_p` the signal extended by its last sample for
///   odd n and `n' = n + n mod 2` (the module-level formulas shifted by the first index any output reads).
///
/// `x` must be non-empty and `ext` [`extended_len`] long (callers check).
pub(crate) fn extend(x: &[f64], filter_len: usize, mode: Mode, ext: &mut [f64]) {
    let len = ext.len();
    extend_range(x, filter_len, mode, ext, 0..len);
}

/// [`extend`] restricted to `ext[range]` (the other entries are left as they are), copying runs of `x` as
/// slices: the sliding estimator only needs the extension under the outputs near the window's edges.
pub(crate) fn extend_range(x: &[f64], filter_len: usize, mode: Mode, ext: &mut [f64], range: std::ops::Range<usize>) {
    let n = x.len();
    let end = range.end.min(ext.len());
    let mut m = range.start;
    if m >= end || n == 0 {
        return;
    }
    if mode == Mode::Periodization {
        let period = n + n % 2;
        let mut i = (m as isize + 1 - (filter_len / 2) as isize).rem_euclid(period as isize) as usize;
        if period < 8 {
            // short runs: element by element is cheaper than a copy call per run
            for e in &mut ext[m..end] {
                *e = x[i.min(n - 1)];
                i += 1;
                if i == period {
                    i = 0;
                }
            }
            return;
        }
        while m < end {
            // one run of consecutive indices of x_p: slice copy where x has them, its last sample for i = n
            let run = (period - i).min(end - m);
            let direct = run.min(n.saturating_sub(i));
            ext[m..m + direct].copy_from_slice(&x[i..i + direct]);
            ext[m + direct..m + run].fill(x[n - 1]);
            m += run;
            i = 0;
        }
        return;
    }
    // ext[m] = x̃[m − pad]: extension left of x, x itself, extension right of it
    let pad = filter_len.saturating_sub(2);
    let inner = pad..pad + n;
    while m < end.min(inner.start) {
        ext[m] = mode.extended(x, m as isize - pad as isize);
        m += 1;
    }
    let copy_end = end.min(inner.end);
    if m < copy_end {
        ext[m..copy_end].copy_from_slice(&x[m - pad..copy_end - pad]);
        m = copy_end;
    }
    while m < end {
        ext[m] = mode.extended(x, m as isize - pad as isize);
        m += 1;
    }
}

/// `Σ_i h[i] · w[len − 1 − i]`, i ascending (so bit-identical to the plain loop), four terms per iteration.
#[inline]
pub(crate) fn dot_reversed(h: &[f64], w: &[f64]) -> f64 {
    let mut acc = 0.0;
    let (hc, wc) = (h.chunks_exact(4), w.rchunks_exact(4));
    let (hr, wr) = (hc.remainder(), wc.remainder());
    for (c, v) in hc.zip(wc) {
        acc += c[0] * v[3];
        acc += c[1] * v[2];
        acc += c[2] * v[1];
        acc += c[3] * v[0];
    }
    for (c, v) in hr.iter().zip(wr.iter().rev()) {
        acc += c * v;
    }
    acc
}

/// Index range of the taps of `h` between its first and last non-zero value (empty for an all-zero filter).
/// The spline wavelets carry many zero taps (`rbio3.5`: 4 of 12 non-zero in `dec_lo`); skipping them leaves
/// every sum bit-identical, since adding `0·v` to a finite sum changes nothing.
pub(crate) fn support(h: &[f64]) -> std::ops::Range<usize> {
    match h.iter().position(|&v| v != 0.0) {
        Some(s) => s..h.len() - h.iter().rev().position(|&v| v != 0.0).unwrap_or(0),
        None => 0..0,
    }
}

/// Analysis step on an extended signal from [`extend`]: `ca[k] = Σ_(j ∈ lo_taps) lo[j] · ext[2k + F − 1 − j]`
/// and likewise `cd` with `hi` — the same terms, added in the same order (j ascending), as [`analysis`],
/// without the zero taps.
///
/// The loops run tap by tap over all outputs (`ca[·] += lo[j] · ext[2· + F − 1 − j]`), on the even and odd
/// samples of `ext` split into the two halves of `split` (at least `ext.len()` long): each tap is then one
/// contiguous multiply-add over the outputs, which the compiler vectorises without reordering any sum.
pub(crate) fn analysis_extended(
    ext: &[f64],
    split: &mut [f64],
    (lo, lo_taps): (&[f64], std::ops::Range<usize>),
    (hi, hi_taps): (&[f64], std::ops::Range<usize>),
    ca: &mut [f64],
    cd: &mut [f64],
) {
    let f = lo.len();
    let n_even = ext.len().div_ceil(2);
    let (even, odd) = split[..ext.len()].split_at_mut(n_even);
    for (i, pair) in ext.chunks(2).enumerate() {
        even[i] = pair[0];
        if let Some(&v) = pair.get(1) {
            odd[i] = v;
        }
    }
    let k_len = ca.len().min(cd.len());
    for (out, h, taps) in [(&mut ca[..k_len], lo, lo_taps), (&mut cd[..k_len], hi, hi_taps)] {
        out.fill(0.0);
        for j in taps {
            let t = f - 1 - j;
            let src = if t.is_multiple_of(2) { &even[t / 2..] } else { &odd[t / 2..] };
            let c = h[j];
            for (o, &v) in out.iter_mut().zip(&src[..k_len]) {
                *o += c * v;
            }
        }
    }
}

/// One synthesis step into a caller buffer of [`idwt_len`] samples. `ca` and `cd` must have equal length
/// (PyWavelets' `idwt` with both bands; pass zeros for a missing band).
pub fn idwt_into(ca: &[f64], cd: &[f64], wavelet: &Wavelet, mode: Mode, out: &mut [f64]) -> Result<(), WaveletError> {
    if ca.len() != cd.len() {
        return Err(WaveletError::LengthMismatch {
            what: "idwt detail coefficients",
            expected: ca.len(),
            got: cd.len(),
        });
    }
    if ca.is_empty() {
        return Err(WaveletError::EmptySignal { what: "idwt" });
    }
    let f = wavelet.filter_len();
    if mode != Mode::Periodization && ca.len() < f / 2 {
        return Err(WaveletError::TooShort { what: "idwt coefficients", min: f / 2, got: ca.len() });
    }
    let len = idwt_len(ca.len(), f, mode);
    if out.len() != len {
        return Err(WaveletError::LengthMismatch { what: "idwt output buffer", expected: len, got: out.len() });
    }
    synthesis(ca, cd, wavelet.rec_lo(), wavelet.rec_hi(), mode, out);
    Ok(())
}

/// Synthesis; lengths checked by callers.
pub(crate) fn synthesis(ca: &[f64], cd: &[f64], lo: &[f64], hi: &[f64], mode: Mode, out: &mut [f64]) {
    let f = lo.len();
    let l = ca.len();
    if mode == Mode::Periodization {
        out.fill(0.0);
        let period = 2 * l;
        let shift = f / 2 - 1;
        for k in 0..l {
            let (a, d) = (ca[k], cd[k]);
            // index (2k + j − shift) mod 2L, kept non-negative by adding whole periods
            let base = 2 * k + period * (shift / period + 1) - shift;
            for j in 0..f {
                out[(base + j) % period] += a * lo[j] + d * hi[j];
            }
        }
        return;
    }
    let half = f / 2;
    for m in 0..(l + 1 - half) {
        let (mut even, mut odd) = (0.0, 0.0);
        for j in 0..half {
            let (a, d) = (ca[m + half - 1 - j], cd[m + half - 1 - j]);
            even += lo[2 * j] * a + hi[2 * j] * d;
            odd += lo[2 * j + 1] * a + hi[2 * j + 1] * d;
        }
        out[2 * m] = even;
        out[2 * m + 1] = odd;
    }
}

/// One analysis step (PyWavelets `pywt.dwt(x, wavelet, mode)`), returning `(cA, cD)`.
pub fn dwt(x: &[f64], wavelet: &Wavelet, mode: Mode) -> Result<(Vec<f64>, Vec<f64>), WaveletError> {
    let len = dwt_len(x.len(), wavelet.filter_len(), mode);
    let (mut ca, mut cd) = (vec![0.0; len], vec![0.0; len]);
    dwt_into(x, wavelet, mode, &mut ca, &mut cd)?;
    Ok((ca, cd))
}

/// One synthesis step (PyWavelets `pywt.idwt(cA, cD, wavelet, mode)`); the result may be one sample longer
/// than the original odd-length signal, exactly as in PyWavelets.
pub fn idwt(ca: &[f64], cd: &[f64], wavelet: &Wavelet, mode: Mode) -> Result<Vec<f64>, WaveletError> {
    let mut out = vec![0.0; idwt_len(ca.len(), wavelet.filter_len(), mode)];
    idwt_into(ca, cd, wavelet, mode, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_follow_pywavelets() {
        // METHOD-NOTES §1.4: 12-tap filters give 7 coefficients for n = 4 and 13 for n = 16.
        assert_eq!(dwt_len(4, 12, Mode::Symmetric), 7);
        assert_eq!(dwt_len(16, 12, Mode::Symmetric), 13);
        assert_eq!(dwt_len(16, 12, Mode::Periodization), 8);
        assert_eq!(dwt_len(15, 12, Mode::Periodization), 8);
        assert_eq!(idwt_len(13, 12, Mode::Symmetric), 16);
        assert_eq!(dwt_max_level(16, 12), 0);
        assert_eq!(dwt_max_level(32, 12), 1);
        assert_eq!(dwt_max_level(1024, 2), 10);
        assert_eq!(dwt_max_level(1000, 8), 7);
    }

    #[test]
    fn haar_by_hand() {
        // cA = (x0 + x1)/√2, cD = (x0 − x1)/√2 (pywt: dec_hi = [−s, s] applied as a convolution, so
        // pywt.dwt([1, 2, 3, 4], 'db1') gives cD = [−0.7071, −0.7071]).
        let w = Wavelet::new("haar").unwrap();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let (a, d) = dwt(&[1.0, 3.0, 5.0, 11.0], &w, Mode::Periodization).unwrap();
        assert_eq!(a, [4.0 * s, 16.0 * s]);
        assert!((d[0] + 2.0 * s).abs() < 1e-15 && (d[1] + 6.0 * s).abs() < 1e-15);
        // Odd length, periodization: the last sample is repeated -> (7 + 7)/√2.
        let (a, d) = dwt(&[1.0, 3.0, 7.0], &w, Mode::Periodization).unwrap();
        assert_eq!(a.len(), 2);
        assert!((a[1] - 14.0 * s).abs() < 1e-15 && d[1].abs() < 1e-15);
        let r = idwt(&a, &d, &w, Mode::Periodization).unwrap();
        assert_eq!(r.len(), 4);
        for (u, v) in r.iter().zip([1.0, 3.0, 7.0, 7.0]) {
            assert!((u - v).abs() < 1e-14);
        }
    }

    #[test]
    fn db2_symmetric_hand_computed() {
        // pywt.dwt([1,2,3,4], 'db2', 'symmetric') by hand from the definition: x̃ = [2,1 | 1,2,3,4 | 4,3],
        // cA[k] = Σ_j dec_lo[j] x̃[2k+1−j].
        let w = Wavelet::new("db2").unwrap();
        let x = [1.0, 2.0, 3.0, 4.0];
        let xt = |i: isize| Mode::Symmetric.extended(&x, i);
        let (a, d) = dwt(&x, &w, Mode::Symmetric).unwrap();
        assert_eq!(a.len(), 3);
        for k in 0..3 {
            let c = 2 * k as isize + 1;
            let ea: f64 = (0..4).map(|j| w.dec_lo()[j] * xt(c - j as isize)).sum();
            let ed: f64 = (0..4).map(|j| w.dec_hi()[j] * xt(c - j as isize)).sum();
            assert!((a[k] - ea).abs() < 1e-15 && (d[k] - ed).abs() < 1e-15);
        }
        // First value written out: Σ dec_lo[j] x̃[1−j] = dec_lo·[x̃1, x̃0, x̃−1, x̃−2] = dec_lo·[2, 1, 1, 2].
        let h = w.dec_lo();
        let first = h[0] * 2.0 + h[1] + h[2] + h[3] * 2.0;
        assert!((a[0] - first).abs() < 1e-15);
        let r = idwt(&a, &d, &w, Mode::Symmetric).unwrap();
        assert_eq!(r.len(), 4);
        for (u, v) in r.iter().zip(x) {
            assert!((u - v).abs() < 1e-14, "{u} vs {v}");
        }
    }

    #[test]
    fn buffer_errors() {
        let w = Wavelet::new("db2").unwrap();
        let mut a = [0.0; 2];
        let mut d = [0.0; 3];
        assert!(matches!(dwt_into(&[], &w, Mode::Zero, &mut a, &mut d), Err(WaveletError::EmptySignal { .. })));
        assert!(matches!(
            dwt_into(&[1.0, 2.0], &w, Mode::Zero, &mut a, &mut d),
            Err(WaveletError::LengthMismatch { expected: 2, got: 3, .. })
        ));
        assert!(matches!(idwt(&[1.0], &[1.0, 2.0], &w, Mode::Zero), Err(WaveletError::LengthMismatch { .. })));
        assert!(matches!(idwt(&[1.0], &[1.0], &w, Mode::Zero), Err(WaveletError::TooShort { min: 2, .. })));
    }
}
