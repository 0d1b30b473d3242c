//! Multi-level DWT of a sliding window that recomputes only the coefficients the window's edges change.
//!
//! With the window `x[s … s+n−1]` (absolute sample indices) and the analysis of [`crate::dwt`] written as
//! `a_L[k] = Σ_(j ∈ taps) h[j] · a_(L−1)[2k + o − j]` (`o = F/2` under periodisation, 1 in the padded modes,
//! `a_0` = the window), a coefficient whose inputs all lie inside the window — recursively, inside the part of
//! `a_(L−1)` that is itself of this kind — does not depend on the boundary extension, only on the samples.
//! Substituting `a_(L−1)[i] = S_(L−1)[s + c_(L−1) + 2^(L−1) i]` gives
//!
//! * `a_L[k] = S^a_L[s + c_L + 2^L k]`, with `c_L = c_(L−1) + 2^(L−1) o` (`c_0 = 0`), and
//! * `S^a_L[u] = Σ_(j ∈ taps) h[j] · S^a_(L−1)[u − 2^(L−1) j]` (`S^a_0[u] = x[u]`), likewise `S^d_L` with the
//!   high-pass filter:
//!
//! the undecimated ("à trous", Holschneider et al. 1989; Shensap 1992, *IEEE Trans. SP* 40:2464) transform of
//! the whole series, sampled at the window's positions. Each stream value is computed once, when its newest
//! input arrives ([`SlidingDwt::push`], |taps| multiply-adds per band and level); a window's interior
//! coefficients are then read from the streams, and only the few near either edge (≈ F/2 per band and level)
//! are computed from the extended window ([`SlidingDwt::forward`], which extends the window only under them). The terms and their order are those of
//! [`Dwt::forward`], so the coefficients are bit-for-bit the same.
//!
//! Stream values older than a [`crate::SlidingEstimator::reset`] are never read: an interior coefficient's
//! inputs lie in the current window, which starts after the reset, and its stream value was computed when its
//! newest input arrived.

use std::ops::Range;

use crate::dwt::{dot_reversed, dwt_len, extend_range, extended_len, support};
use crate::error::WaveletError;
use crate::mode::Mode;
use crate::multilevel::Dwt;

/// One band (approximation or detail) of one level.
#[derive(Debug, Clone)]
struct Band {
    /// Filter and its non-zero taps.
    h: Vec<f64>,
    taps: Range<usize>,
    /// Window outputs read from the stream.
    interior: Range<usize>,
    /// The stream, a ring indexed by absolute position `u & mask` (empty above the deepest streamed level).
    stream: Vec<f64>,
    mask: usize,
    /// `S[t + lead]` is the newest value computable once sample `x[t]` has arrived.
    lead: usize,
}

#[derive(Debug, Clone)]
struct Level {
    /// Length of the level's input and number of outputs per band.
    n_in: usize,
    k_len: usize,
    /// `c_L` and `2^L` of the window-to-stream mapping.
    c: usize,
    step: usize,
    /// `[approximation, detail]`.
    bands: [Band; 2],
    /// Approximation of the current window at this level (the next level's input).
    approx: Vec<f64>,
    /// The parts of the extended input the window-computed outputs read: `ext[..head]` and `ext[tail]`.
    head: usize,
    tail: Range<usize>,
    /// For the modes whose extension only copies input samples (all but zero and smooth), the input index of
    /// each of those extended samples (`head` ones, then the tail's), so that extending is a plain gather.
    gather: Option<Vec<u32>>,
}

/// Sliding multi-level DWT for windows of one [`Dwt`] plan's length, wavelet, mode and depth.
#[derive(Debug, Clone)]
pub struct SlidingDwt {
    f: usize,
    mode: Mode,
    window: usize,
    /// Levels whose streams are maintained (those with at least one interior output).
    streamed: usize,
    levels: Vec<Level>,
    /// Recent samples, `S^a_0`.
    samples: Vec<f64>,
    sample_mask: usize,
    /// Absolute index of the newest sample (wrapping).
    t: usize,
    ext: Vec<f64>,
}

/// `⌈a/2⌉` and `⌊a/2⌋` for signed a.
fn ceil_half(a: isize) -> isize {
    (a + 1).div_euclid(2)
}
fn floor_half(a: isize) -> isize {
    a.div_euclid(2)
}

/// Outputs `k ∈ 0..k_len` whose inputs `2k + o − j`, `j ∈ taps`, all lie in `inputs` (inclusive, may be empty).
fn interior_outputs(inputs: (isize, isize), o: isize, taps: &Range<usize>, k_len: usize) -> Range<usize> {
    if taps.is_empty() {
        return 0..k_len; // an all-zero filter: every output is 0, from the stream as from the window
    }
    let (lo, hi) = inputs;
    let first = ceil_half(lo - o + taps.end as isize - 1).max(0);
    let last = floor_half(hi - o + taps.start as isize).min(k_len as isize - 1);
    if lo > hi || first > last {
        return 0..0;
    }
    first as usize..last as usize + 1
}

/// `out[i] = Σ_j h[j] · ext[w_start + 2(k0 + i) + len − 1 − j]` (j ascending, as [`dot_reversed`], so
/// bit-identical to it), with the dot product unrolled for the usual numbers of non-zero taps.
fn edge_dots(h: &[f64], ext: &[f64], w_start: usize, k0: usize, out: &mut [f64]) {
    #[inline(always)]
    fn fixed<const N: usize>(h: &[f64], ext: &[f64], w_start: usize, k0: usize, out: &mut [f64]) {
        let Ok(h) = <&[f64; N]>::try_from(h) else { return };
        for (i, o) in out.iter_mut().enumerate() {
            let at = w_start + 2 * (k0 + i);
            let Some(Ok(w)) = ext.get(at..at + N).map(<&[f64; N]>::try_from) else { return };
            let mut acc = 0.0;
            for t in 0..N {
                acc += h[t] * w[N - 1 - t];
            }
            *o = acc;
        }
    }
    match h.len() {
        2 => fixed::<2>(h, ext, w_start, k0, out),
        4 => fixed::<4>(h, ext, w_start, k0, out),
        6 => fixed::<6>(h, ext, w_start, k0, out),
        8 => fixed::<8>(h, ext, w_start, k0, out),
        10 => fixed::<10>(h, ext, w_start, k0, out),
        12 => fixed::<12>(h, ext, w_start, k0, out),
        16 => fixed::<16>(h, ext, w_start, k0, out),
        20 => fixed::<20>(h, ext, w_start, k0, out),
        len => {
            for (i, o) in out.iter_mut().enumerate() {
                let at = w_start + 2 * (k0 + i);
                *o = ext.get(at..at + len).map_or(0.0, |w| dot_reversed(h, w));
            }
        }
    }
}

impl SlidingDwt {
    /// Streams and scratch for windows of `plan.signal_len()` samples (allocates; nothing later does).
    pub fn new(plan: &Dwt) -> Self {
        let w = plan.wavelet();
        let f = w.filter_len();
        let mode = plan.mode();
        let o = if mode == Mode::Periodization { f / 2 } else { 1 } as isize;
        let n = plan.signal_len();
        let (lo, hi) = (w.dec_lo().to_vec(), w.dec_hi().to_vec());
        let taps = [support(&lo), support(&hi)];
        let mut levels: Vec<Level> = Vec::with_capacity(plan.levels());
        // Interior inputs of the next level, and the stream parameters of its input `S^a_(L−1)`.
        let mut inputs = (0isize, n as isize - 1);
        let (mut c, mut in_lead) = (0usize, 0usize);
        let mut n_in = n;
        let mut max_ext = 0;
        for level in 1..=plan.levels() {
            let k_len = dwt_len(n_in, f, mode);
            let dil = 1usize << (level - 1).min(usize::BITS as usize - 2);
            let c_l = c + dil * o as usize;
            let band = |b: usize| Band {
                h: [&lo, &hi][b].clone(),
                taps: taps[b].clone(),
                interior: interior_outputs(inputs, o, &taps[b], k_len),
                stream: Vec::new(),
                mask: 0,
                lead: in_lead + dil * taps[b].start,
            };
            let bands = [band(0), band(1)];
            let a_interior = &bands[0].interior;
            inputs =
                if a_interior.is_empty() { (0, -1) } else { (a_interior.start as isize, a_interior.end as isize - 1) };
            in_lead = bands[0].lead;
            levels.push(Level {
                n_in,
                k_len,
                c: c_l,
                step: dil * 2,
                bands,
                approx: vec![0.0; k_len],
                head: 0,
                tail: 0..0,
                gather: None,
            });
            max_ext = max_ext.max(extended_len(k_len, f));
            c = c_l;
            n_in = k_len;
        }
        let streamed = levels.iter().rposition(|l| l.bands.iter().any(|b| !b.interior.is_empty())).map_or(0, |i| i + 1);
        for (li, level) in levels.iter_mut().enumerate() {
            let interior = |b: usize| if li < streamed { level.bands[b].interior.clone() } else { 0..0 };
            // Outputs computed from the window: k < left (for some band) and k ≥ right; the extension is only
            // needed under them.
            let (int_a, int_d) = (interior(0), interior(1));
            let first = |r: &Range<usize>| if r.is_empty() { level.k_len } else { r.start };
            let end = |r: &Range<usize>| if r.is_empty() { 0 } else { r.end };
            let left = first(&int_a).max(first(&int_d));
            let right = end(&int_a).min(end(&int_d)).max(left);
            let n_ext = extended_len(level.k_len, f);
            level.head = (2 * left + f).saturating_sub(2).min(n_ext);
            level.tail = (2 * right).min(n_ext).max(level.head)..n_ext;
            let copies =
                matches!(mode, Mode::Periodization | Mode::Periodic | Mode::Symmetric | Mode::Reflect | Mode::Constant);
            if copies && level.n_in > 0 && level.n_in <= u32::MAX as usize {
                // Extending the probe signal x[i] = i yields the source index of every extended sample.
                let probe: Vec<f64> = (0..level.n_in).map(|i| i as f64).collect();
                let mut ext = vec![0.0; n_ext];
                extend_range(&probe, f, mode, &mut ext, 0..level.head);
                extend_range(&probe, f, mode, &mut ext, level.tail.clone());
                let idx = ext[..level.head].iter().chain(&ext[level.tail.clone()]).map(|&v| v as u32).collect();
                level.gather = Some(idx);
            }
        }
        // Ring sizes: from the newest value computed to the oldest one still read, by a window (its first interior
        // output) or by the next level's stream update. Offsets relative to the newest sample t.
        let mut oldest_read = vec![[0isize; 2]; streamed + 1];
        let win_start = -(n as isize - 1);
        for (li, l) in levels.iter().enumerate().take(streamed) {
            let dil = (l.step / 2) as isize;
            for (b, band) in l.bands.iter().enumerate() {
                if !band.taps.is_empty() {
                    // reads of S^a_(L−1) by this band's update: u − dil·j for the last tap
                    let read = (band.lead as isize) - dil * (band.taps.end as isize - 1);
                    let r = &mut oldest_read[li][0];
                    *r = (*r).min(read);
                }
                if !band.interior.is_empty() {
                    let read = win_start + (l.c + l.step * band.interior.start) as isize;
                    let r = &mut oldest_read[li + 1][b];
                    *r = (*r).min(read);
                }
            }
        }
        let ring = |newest: isize, oldest: isize| (newest - oldest.min(newest) + 1).max(1) as usize;
        let sample_len = ring(0, oldest_read[0][0]).next_power_of_two();
        for (li, l) in levels.iter_mut().enumerate().take(streamed) {
            for (b, band) in l.bands.iter_mut().enumerate() {
                let len = ring(band.lead as isize, oldest_read[li + 1][b]).next_power_of_two();
                band.stream = vec![0.0; len];
                band.mask = len - 1;
            }
        }
        SlidingDwt {
            f,
            mode,
            window: n,
            streamed,
            levels,
            samples: vec![0.0; sample_len],
            sample_mask: sample_len - 1,
            t: 0,
            ext: vec![0.0; max_ext],
        }
    }

    /// Number of coefficients per push computed from streams versus from the window, summed over the levels
    /// and bands (a cost summary for the documentation and tests).
    pub fn interior_and_edge_outputs(&self) -> (usize, usize) {
        let mut inner = 0;
        let mut total = 0;
        for (li, l) in self.levels.iter().enumerate() {
            for b in &l.bands {
                total += l.k_len;
                if li < self.streamed {
                    inner += b.interior.len();
                }
            }
        }
        (inner, total - inner)
    }

    /// Window outputs of the detail band of `level` (1 = finest) read from the stream, which therefore do not
    /// change from one window to the next but by a shift (empty for an unstreamed level or outside the depth).
    pub(crate) fn detail_interior(&self, level: usize) -> Range<usize> {
        match level.checked_sub(1) {
            Some(li) if li < self.streamed => self.levels[li].bands[1].interior.clone(),
            _ => 0..0,
        }
    }

    /// Absolute (wrapping) index of the oldest sample of the current window: the windows `s` and `s + 2^L`
    /// share their interior coefficients of level L, shifted by one.
    pub(crate) fn window_start(&self) -> usize {
        self.t.wrapping_sub(self.window - 1)
    }

    /// Take the next sample: extend every stream by the value its newest input completes.
    pub fn push(&mut self, sample: f64) {
        self.t = self.t.wrapping_add(1);
        let t = self.t;
        self.samples[t & self.sample_mask] = sample;
        for li in 0..self.streamed {
            let (done, rest) = self.levels.split_at_mut(li);
            let level = &mut rest[0];
            let (input, in_mask): (&[f64], usize) = match done.last() {
                None => (&self.samples, self.sample_mask),
                Some(prev) => (&prev.bands[0].stream, prev.bands[0].mask),
            };
            let dil = level.step / 2;
            for band in level.bands.iter_mut() {
                let u = t.wrapping_add(band.lead);
                let mut acc = 0.0;
                let mut i = u.wrapping_sub(dil * band.taps.start);
                for &c in &band.h[band.taps.clone()] {
                    acc += c * input[i & in_mask];
                    i = i.wrapping_sub(dil);
                }
                band.stream[u & band.mask] = acc;
            }
        }
    }

    /// Decompose `window` — the last `plan.signal_len()` samples given to [`SlidingDwt::push`], oldest first —
    /// into `plan`'s coefficient arrays, exactly as `plan.forward(window)` would. `plan` must be the plan given
    /// to [`SlidingDwt::new`] (or a clone): a plan of another shape is refused, one of another wavelet or mode
    /// would get wrong coefficients.
    pub fn forward(&mut self, window: &[f64], plan: &mut Dwt) -> Result<(), WaveletError> {
        if window.len() != self.window {
            return Err(WaveletError::LengthMismatch {
                what: "sliding DWT window",
                expected: self.window,
                got: window.len(),
            });
        }
        if plan.signal_len() != self.window || plan.levels() != self.levels.len() {
            return Err(WaveletError::LengthMismatch {
                what: "sliding DWT plan levels",
                expected: self.levels.len(),
                got: plan.levels(),
            });
        }
        for (li, level) in self.levels.iter().enumerate() {
            let got = plan.detail(li + 1).map_or(0, <[f64]>::len);
            if got != level.k_len {
                return Err(WaveletError::LengthMismatch { what: "sliding DWT plan band", expected: level.k_len, got });
            }
        }
        let f = self.f;
        let s = self.t.wrapping_sub(self.window - 1);
        for li in 0..self.levels.len() {
            let (done, rest) = self.levels.split_at_mut(li);
            let level = &mut rest[0];
            let input: &[f64] = match done.last() {
                None => window,
                Some(prev) => &prev.approx,
            };
            let k_len = level.k_len;
            let streamed = li < self.streamed;
            let interior = |b: usize| if streamed { level.bands[b].interior.clone() } else { 0..0 };
            let (int_a, int_d) = (interior(0), interior(1));
            let ext = &mut self.ext[..extended_len(k_len, f)];
            let input = &input[..level.n_in];
            match &level.gather {
                Some(idx) => {
                    let (idx_head, idx_tail) = idx.split_at(level.head.min(idx.len()));
                    for (e, &i) in ext[..level.head].iter_mut().zip(idx_head) {
                        *e = input[i as usize];
                    }
                    for (e, &i) in ext[level.tail.clone()].iter_mut().zip(idx_tail) {
                        *e = input[i as usize];
                    }
                }
                None => {
                    extend_range(input, f, self.mode, ext, 0..level.head);
                    extend_range(input, f, self.mode, ext, level.tail.clone());
                }
            }
            let ext = &*ext;
            let (approx, bands) = (&mut level.approx, &level.bands);
            let Some(detail) = plan.detail_mut(li + 1) else { continue };
            for (band, inner, out) in [(&bands[0], int_a, &mut approx[..]), (&bands[1], int_d, detail)] {
                let (h, w_start) = (&band.h[band.taps.clone()], f - band.taps.end);
                let (lo_end, hi_start) = if inner.is_empty() { (k_len, k_len) } else { (inner.start, inner.end) };
                edge_dots(h, ext, w_start, 0, &mut out[..lo_end]);
                let (stream, mask, step) = (&band.stream[..], band.mask, level.step);
                let mut u = s.wrapping_add(level.c + step * lo_end);
                for o in out[lo_end..hi_start].iter_mut() {
                    *o = stream[u & mask];
                    u = u.wrapping_add(step);
                }
                edge_dots(h, ext, w_start, hi_start, &mut out[hi_start..]);
            }
        }
        if let Some(last) = self.levels.last() {
            plan.approx_mut().copy_from_slice(&last.approx);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::{Wavelet, WAVELET_NAMES};

    #[test]
    fn coefficients_are_bit_identical_to_the_plan() {
        for name in WAVELET_NAMES {
            let w = Wavelet::new(name).unwrap();
            for mode in Mode::ALL {
                for (n, levels) in [(4, 1), (4, 3), (8, 4), (13, 2), (16, 4), (64, 4), (64, 7)] {
                    let mut plan = Dwt::new(w.clone(), mode, n, levels).unwrap();
                    let mut reference = plan.clone();
                    let mut sliding = SlidingDwt::new(&plan);
                    assert!(sliding.forward(&[0.0; 3], &mut plan).is_err());
                    let x: Vec<f64> = (0..n + 40).map(|i| ((i * 7919 + n) % 101) as f64 / 7.0 - 6.0).collect();
                    for (t, &v) in x.iter().enumerate() {
                        sliding.push(v);
                        if t + 1 >= n {
                            let window = &x[t + 1 - n..=t];
                            sliding.forward(window, &mut plan).unwrap();
                            reference.forward(window).unwrap();
                            assert_eq!(plan.coefficients(), reference.coefficients(), "{name} {mode} n={n} L={levels}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn default_configuration_reads_most_coefficients_from_the_streams() {
        // rbio3.5, τ = 64, 4 levels, periodization: 120 outputs (a and d, 32 + 16 + 8 + 4 each).
        let plan = Dwt::new(Wavelet::new("rbio3.5").unwrap(), Mode::Periodization, 64, 4).unwrap();
        let (inner, edge) = SlidingDwt::new(&plan).interior_and_edge_outputs();
        assert_eq!(inner + edge, 120);
        // a: 1..=30, 1..=14, 1..=6, 1..=2 (4 taps); d: 3..=28, 3..=12, 3..=4, none (12 taps).
        assert_eq!(inner, 30 + 14 + 6 + 2 + 26 + 10 + 2);
    }
}
