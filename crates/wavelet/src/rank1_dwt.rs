//! Multi-level periodised DWT of a sliding window by rank-1 updates of the circular undecimated transform
//! (the default fast path of [`crate::SlidingEstimator`] under [`Mode::Periodization`] when `2^L | N`).
//!
//! Under periodisation a window of N samples with `2^L | N` is analysed circularly at every level, and its
//! coefficients are samples of the circular undecimated ("à trous") transform of the ring `x[u]`, u = 0..N, that
//! holds the window indexed by absolute time mod N (the derivation is in `circular_dwt`): with `A_0 = x`,
//!
//! `A_j[u] = Σ_m h[m] · A_(j−1)[(u − 2^(j−1) m) mod N]`, `D_j[u] = Σ_m g[m] · A_(j−1)[(u − 2^(j−1) m) mod N]`,
//!
//! the window whose oldest sample sits in ring slot p has `cD_j[k] = D_j[(p + c_j + 2^j k) mod N]` and
//! `cA_L[k] = A_L[(p + c_L + 2^L k) mod N]`, `c_j = (F/2)(2^j − 1)`. Each band is a circular convolution of
//! the ring, `D_j = G_j ⊛ x`, with `G_j` the periodised equivalent filter of the band (`D_j` of a unit impulse
//! in slot 0). A new sample replaces only ring slot p, so each band moves by a rank-1 term:
//!
//! `D_j[u] += (x_new − x_old) · G_j[(u − p) mod N]`,
//!
//! one multiply-add per ring position that `G_j` reaches: `G_j` is stored twice (length 2N) so that the update is
//! at most two contiguous slices, which the compiler vectorises. For rbio3.5, τ = 64 and four levels the
//! supports are 12, 26, 54 and 64 (all) of the details and 46 of the approximation: 202 multiply-adds per
//! update, against ≈ 350 (and far more bookkeeping) for the exact per-phase recomputation of `circular_dwt`;
//! on a CPU with AVX2 (detected at construction) the loops are compiled for it, separate multiply and add as
//! in the baseline loop, so the bits do not depend on the CPU. Only the bands the estimator reads are kept:
//! the L detail bands and the level-L approximation (and of the latter, when the newest-sample form reads few
//! of a long band, only those are read out).
//!
//! The window's coefficients of band j sit at `(p + c_j + 2^j k) mod N`, k = 0 … N/2^j − 1: all the
//! positions of one phase `(p + c_j) mod 2^j` of the band. They are read in ring order, one pass without a
//! wrap (stride 2 from contiguous AVX2 loads, the odd lanes dropped), and the window order is a rotation of
//! that, which the estimator's newest-sample form applies; the medians and counts do not depend on the order.
//! For the default configuration's shape ([`FIXED_N`]) [`Rank1Dwt::push_fixed`] and [`Rank1Dwt::forward_fixed`]
//! do the same with the lengths and strides fixed at compile time (the same operations, unrolled).
//!
//! ## Rounding, drift and the exact recomputation
//!
//! The updated values differ from the direct computation by rounding only, and that difference would
//! accumulate (a random walk of `ε · |D_j|` per update). The bands are therefore recomputed from the ring by
//! the à trous recursion above every [`EXACT_EVERY_WINDOWS`] · N updates (one tap at a time over all N
//! outputs, vectorised, in an AVX2 build when detected: ≈ 4 100 multiply-adds per recomputation at the
//! default configuration, ≈ 8 900 instructions against ≈ 18 400 in the 2-lane build, ≈ 35 per update
//! amortised), and at the first window after a
//! [`Rank1Dwt::reset`] (samples arriving before the window is full are only stored). A recomputed band's terms
//! are those of the exact path in the same order, so right after a recomputation the coefficients equal
//! [`Dwt::forward`]'s bit for bit (tested); in between they are exact to rounding: within a few ulps of
//! `max|x|` times the filter gains (tested over 100 000 updates of values ≈ 1e3 varying by 1e-3).

use crate::dwt::support;
use crate::mode::Mode;
use crate::multilevel::Dwt;

/// The bands are recomputed from the ring every this many whole windows of updates.
pub(crate) const EXACT_EVERY_WINDOWS: usize = 4;

/// One kept band: its values, its equivalent filter and where the window's coefficients sit.
///
/// The value at ring position u < N is `buf[u] + buf[u + N]`: an update starting at position `u0 = (p + lo) mod N`
/// is added to the one contiguous slice `buf[u0 .. u0 + len4]` (the part beyond N, which wrapped round the
/// ring, accumulates in the second half), so that no update is split.
#[derive(Debug, Clone)]
struct Band {
    /// `2N + 4` partial values (see above; the last 4 only ever receive zeros).
    buf: Vec<f64>,
    /// `G[(lo + i) mod N]` for i < len, then zeros up to `len4`, the length rounded up to a multiple of 4.
    g: Vec<f64>,
    /// Non-zero part of G: the cyclic arc `lo, lo + 1, …, lo + len − 1` (mod N).
    lo: usize,
    len: usize,
    /// Coefficient k of the window starting at slot p is `D[(p + offset + stride·k) mod N]`.
    offset: usize,
    stride: usize,
    /// The coefficients of the last window decomposed, in ring order: coefficient k of the window is
    /// `coeffs[(rot + k) mod m]` (m = `coeffs.len()`). The window's positions `(p + offset + stride·k) mod N`
    /// are all those of one phase `r` (mod stride) of the ring, so they are read in one pass without a wrap,
    /// `coeffs[i] = D[r + stride·i]`, and the window order is a rotation of that.
    coeffs: Vec<f64>,
    rot: usize,
}

impl Band {
    /// `D[(p + lo + i) mod N] += delta · G[lo + i]` over G's support.
    #[inline(always)]
    fn add(&mut self, p: usize, delta: f64) {
        let n = self.coeffs.len() * self.stride;
        let mut u0 = p + self.lo;
        if u0 >= n {
            u0 -= n;
        }
        let Some(v) = self.buf.get_mut(u0..u0 + self.g.len()) else { return };
        for (v, &g) in v.iter_mut().zip(&self.g) {
            *v += delta * g;
        }
    }

    /// Copy the coefficients of the window starting at slot p into `coeffs` (ring order, see there): the
    /// phase `r = b mod stride` of the band, `b = (p + offset) mod N` the position of the window's first one.
    #[inline(always)]
    fn gather(&mut self, p: usize) {
        let (stride, m) = (self.stride, self.coeffs.len());
        let n = m * stride;
        let mut b = p + self.offset;
        while b >= n {
            b -= n;
        }
        // the stride is a power of two
        let (r, rot) = (b & (stride - 1), b >> stride.trailing_zeros());
        self.rot = rot;
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 detected (the function checks its reads against the buffer's length).
            unsafe { gather_avx2(&mut self.coeffs, &self.buf, r, n, stride) };
            return;
        }
        let (lo, hi) = self.buf.split_at(n);
        let (Some(lo), Some(hi)) = (lo.get(r..), hi.get(r..)) else { return };
        for ((c, l), h) in self.coeffs.iter_mut().zip(lo.iter().step_by(stride)).zip(hi.iter().step_by(stride)) {
            *c = l + h;
        }
    }

    /// Where coefficient k (< m) of the window sits in `coeffs`.
    #[inline(always)]
    fn slot_of(&self, k: usize) -> usize {
        let i = self.rot + k;
        let m = self.coeffs.len();
        if i >= m {
            i - m
        } else {
            i
        }
    }

    /// Coefficient k of the window starting at slot p.
    #[inline(always)]
    fn value(&self, p: usize, k: usize) -> f64 {
        let n = self.coeffs.len() * self.stride;
        let mut i = p + self.offset + self.stride * k;
        while i >= n && n > 0 {
            i -= n;
        }
        self.buf.get(i).copied().unwrap_or(0.0) + self.buf.get(i + n).copied().unwrap_or(0.0)
    }

    /// Set the values to `d` (N of them).
    fn set(&mut self, d: &[f64]) {
        let (lo, hi) = self.buf.split_at_mut(d.len());
        lo.copy_from_slice(d);
        hi.fill(0.0);
    }
}

impl Band {
    /// [`Band::add`] for an update of exactly `L` values (`g.len() == L`) in a ring of [`FIXED_N`]: the same
    /// multiply-adds in the same order, fully unrolled.
    #[inline(always)]
    fn add_fixed<const L: usize>(&mut self, p: usize, delta: f64) {
        let mut u0 = p + self.lo;
        if u0 >= FIXED_N {
            u0 -= FIXED_N;
        }
        let (Some(v), Some(g)) = (self.buf.get_mut(u0..u0 + L), self.g.get(..L)) else { return };
        let (Ok(v), Ok(g)) = (<&mut [f64; L]>::try_from(v), <&[f64; L]>::try_from(g)) else { return };
        for i in 0..L {
            v[i] += delta * g[i];
        }
    }

    /// [`Band::gather`] of `M` coefficients at stride `S` in a ring of [`FIXED_N`] (the same additions).
    #[inline(always)]
    fn gather_fixed<const S: usize, const M: usize>(&mut self, p: usize) {
        let mut b = p + self.offset;
        if b >= FIXED_N {
            b -= FIXED_N;
        }
        let (r, rot) = (b % S, b / S);
        self.rot = rot;
        let span = S * (M - 1) + 1;
        let (Some(lo), Some(hi), Some(c)) =
            (self.buf.get(r..r + span), self.buf.get(FIXED_N + r..FIXED_N + r + span), self.coeffs.get_mut(..M))
        else {
            return;
        };
        for i in 0..M {
            c[i] = lo[S * i] + hi[S * i];
        }
    }
}

/// The shape [`Rank1Dwt::push_fixed`] and [`Rank1Dwt::forward_fixed`] are compiled for: the default
/// configuration (rbio3.5, τ = 64, 4 levels): N = 64, update lengths 12, 28, 56, 64, 48 (the supports 12, 26,
/// 54, 64, 46 rounded up to 4) and strides 2, 4, 8, 16, 16 of the bands of levels 1–4 and the approximation.
pub(crate) const FIXED_N: usize = 64;
const FIXED_UPDATE: [usize; 5] = [12, 28, 56, 64, 48];
const FIXED_STRIDE: [usize; 5] = [2, 4, 8, 16, 16];

/// The rank-1 update of every band.
#[inline(always)]
fn add_all(bands: &mut [Band], p: usize, delta: f64) {
    for b in bands {
        b.add(p, delta);
    }
}

/// [`add_all`] compiled for AVX2 (four lanes instead of two; separate multiply and add as in [`add_all`], no
/// fused multiply-add, so the result is the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn add_all_avx2(bands: &mut [Band], p: usize, delta: f64) {
    add_all(bands, p, delta);
}

/// `c[i] = buf[r + s·i] + buf[n + r + s·i]` for i < `c.len()` (s the stride): with s = 2 and a multiple of 4
/// values, four at a time from contiguous loads (the odd positions are loaded and dropped), otherwise one at a
/// time without bounds checks (one check of the whole range first); the same additions as the scalar loop of
/// [`Band::gather`], so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn gather_avx2(c: &mut [f64], buf: &[f64], r: usize, n: usize, stride: usize) {
    use std::arch::x86_64::*;
    let m = c.len();
    if m == 0 || n + r + stride * (m - 1) >= buf.len() {
        return;
    }
    let (l, h, o) = (buf.as_ptr().add(r), buf.as_ptr().add(n + r), c.as_mut_ptr());
    if stride != 2 || !m.is_multiple_of(4) || n + r + 2 * m > buf.len() {
        for i in 0..m {
            // SAFETY: n + r + stride·i < buf.len() (checked above), i < m.
            *o.add(i) = *l.add(stride * i) + *h.add(stride * i);
        }
        return;
    }
    // the loads reach n + r + 2m − 1 < buf.len() (checked above)
    for q in 0..m / 4 {
        // SAFETY: n + r + 8q + 7 < n + r + 2m ≤ buf.len(), 4q + 3 < m.
        let s0 = _mm256_add_pd(_mm256_loadu_pd(l.add(8 * q)), _mm256_loadu_pd(h.add(8 * q)));
        let s1 = _mm256_add_pd(_mm256_loadu_pd(l.add(8 * q + 4)), _mm256_loadu_pd(h.add(8 * q + 4)));
        // [s0₀, s1₀, s0₂, s1₂] → [s0₀, s0₂, s1₀, s1₂]
        let v = _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpacklo_pd(s0, s1));
        _mm256_storeu_pd(o.add(4 * q), v);
    }
}

/// `ext[i] = src[(i + shift) mod N]` (N = `src.len()`, `shift < N`).
fn fill_cyclic(ext: &mut [f64], src: &[f64], shift: usize) {
    let mut from = shift;
    let mut rest = ext;
    while !rest.is_empty() {
        let Some(s) = src.get(from..) else { return };
        let m = s.len().min(rest.len());
        let (head, tail) = rest.split_at_mut(m);
        head.copy_from_slice(&s[..m]);
        rest = tail;
        from = 0;
    }
}

/// Sliding periodised multi-level DWT by rank-1 updates (see the module documentation).
#[derive(Debug, Clone)]
pub(crate) struct Rank1Dwt {
    n: usize,
    /// The ring: sample of absolute time t at slot t mod N (t counted from construction).
    x: Vec<f64>,
    /// Slot of the next sample (the oldest one once N are held).
    slot: usize,
    /// Whether the bands hold the transform of the ring (false after a reset until the next recomputation).
    valid: bool,
    /// Rank-1 updates since the last recomputation.
    updates: usize,
    /// Recompute once `updates` reaches this.
    exact_every: usize,
    /// The approximation coefficients [`Rank1Dwt::forward`] computes (`None`: all).
    approx_needed: Option<Vec<usize>>,
    /// Whether the CPU has AVX2 (the update loops are then compiled for it).
    #[cfg(target_arch = "x86_64")]
    avx2: bool,
    /// Non-zero taps of dec_lo and dec_hi and the index of the first.
    taps: [(Vec<f64>, usize); 2],
    /// Detail bands of levels 1..=L, then the level-L approximation.
    bands: Vec<Band>,
    /// Scratch of the recomputation: the previous level's approximation (`cur`, `next`) and its extension.
    cur: Vec<f64>,
    next: Vec<f64>,
    out: Vec<f64>,
    ext: Vec<f64>,
}

impl Rank1Dwt {
    /// For windows of `plan.signal_len()` = N samples of a periodisation plan of L levels with `2^L | N` (`None`
    /// otherwise). Allocates; nothing later does.
    pub(crate) fn new(plan: &Dwt) -> Option<Self> {
        let n = plan.signal_len();
        let levels = plan.levels();
        if plan.mode() != Mode::Periodization || levels >= usize::BITS as usize || n > u32::MAX as usize {
            return None;
        }
        if n < 2 || !n.is_multiple_of(1usize << levels) {
            return None;
        }
        let w = plan.wavelet();
        let o = w.filter_len() / 2;
        let taps = [w.dec_lo(), w.dec_hi()].map(|h| {
            let s = support(h);
            (h[s.clone()].to_vec(), s.start)
        });
        let reach = |t: &(Vec<f64>, usize)| (t.1 + t.0.len()).saturating_sub(1);
        let max_reach = (1usize << (levels - 1)) * reach(&taps[0]).max(reach(&taps[1]));
        let band = |offset: usize, stride: usize| Band {
            buf: vec![0.0; 2 * n + 4],
            g: Vec::new(),
            lo: 0,
            len: n,
            offset: offset % n,
            stride,
            coeffs: vec![0.0; n / stride],
            rot: 0,
        };
        let mut bands: Vec<Band> = (1..=levels).map(|j| band(o * ((1 << j) - 1), 1 << j)).collect();
        bands.push(band(o * ((1 << levels) - 1), 1 << levels));
        let mut r = Rank1Dwt {
            n,
            x: vec![0.0; n],
            slot: 0,
            valid: false,
            updates: 0,
            exact_every: EXACT_EVERY_WINDOWS * n,
            approx_needed: None,
            #[cfg(target_arch = "x86_64")]
            avx2: std::arch::is_x86_feature_detected!("avx2"),
            taps,
            bands,
            cur: vec![0.0; n],
            next: vec![0.0; n],
            out: vec![0.0; n],
            ext: vec![0.0; n + max_reach],
        };
        // The equivalent filters: the transform of a unit impulse in slot 0.
        r.x[0] = 1.0;
        r.recompute();
        for b in &mut r.bands {
            let values: Vec<f64> = (0..n).map(|u| b.buf[u] + b.buf[u + n]).collect();
            (b.lo, b.len) = cyclic_support(&values);
            b.g = (0..b.len.div_ceil(4) * 4).map(|i| if i < b.len { values[(b.lo + i) % n] } else { 0.0 }).collect();
        }
        r.x.fill(0.0);
        r.recompute();
        r.valid = false;
        Some(r)
    }

    /// Take the next sample: the rank-1 update of every band (only stored while the bands are not valid).
    #[inline]
    pub(crate) fn push(&mut self, sample: f64) {
        let p = self.slot;
        let Some(old) = self.x.get_mut(p) else { return };
        let delta = sample - *old;
        *old = sample;
        if self.valid {
            if delta != 0.0 {
                #[cfg(target_arch = "x86_64")]
                if self.avx2 {
                    // SAFETY: the CPU supports AVX2 (checked in `new`).
                    unsafe { add_all_avx2(&mut self.bands, p, delta) };
                } else {
                    add_all(&mut self.bands, p, delta);
                }
                #[cfg(not(target_arch = "x86_64"))]
                add_all(&mut self.bands, p, delta);
            }
            self.updates += 1;
        }
        self.slot = if p + 1 == self.n { 0 } else { p + 1 };
    }

    /// Whether this transform has the shape of the default configuration ([`FIXED_N`]), for which
    /// [`Rank1Dwt::push_fixed`] and [`Rank1Dwt::forward_fixed`] may replace [`Rank1Dwt::push`] and
    /// [`Rank1Dwt::forward`] (the same results, bit for bit).
    pub(crate) fn has_fixed_shape(&self) -> bool {
        self.n == FIXED_N
            && self.approx_needed.is_none()
            && self.bands.len() == FIXED_UPDATE.len()
            && self.bands.iter().zip(FIXED_UPDATE.iter().zip(FIXED_STRIDE)).all(|(b, (&l, s))| {
                b.g.len() == l && b.stride == s && b.coeffs.len() * s == FIXED_N && b.buf.len() == 2 * FIXED_N + 4
            })
    }

    /// [`Rank1Dwt::push`] with the update lengths of the default configuration fixed at compile time (only if
    /// [`Rank1Dwt::has_fixed_shape`]): the same multiply-adds in the same order, without loop bookkeeping.
    #[inline(always)]
    pub(crate) fn push_fixed(&mut self, sample: f64) {
        let p = self.slot;
        let Some(old) = self.x.get_mut(p) else { return };
        let delta = sample - *old;
        *old = sample;
        if self.valid {
            if delta != 0.0 {
                if let [b1, b2, b3, b4, a] = &mut self.bands[..] {
                    b1.add_fixed::<12>(p, delta);
                    b2.add_fixed::<28>(p, delta);
                    b3.add_fixed::<56>(p, delta);
                    b4.add_fixed::<64>(p, delta);
                    a.add_fixed::<48>(p, delta);
                }
            }
            self.updates += 1;
        }
        self.slot = if p + 1 == FIXED_N { 0 } else { p + 1 };
    }

    /// [`Rank1Dwt::forward`] with the strides and lengths of the default configuration fixed at compile time
    /// (only if [`Rank1Dwt::has_fixed_shape`]; the same values and rotations).
    #[inline(always)]
    pub(crate) fn forward_fixed(&mut self) {
        if !self.valid || self.updates >= self.exact_every {
            self.recompute();
        }
        let p = self.slot;
        if let [b1, b2, b3, b4, a] = &mut self.bands[..] {
            b1.gather_fixed::<2, 32>(p);
            b2.gather_fixed::<4, 16>(p);
            b3.gather_fixed::<8, 8>(p);
            b4.gather_fixed::<16, 4>(p);
            a.gather_fixed::<16, 4>(p);
        }
    }

    /// The coefficients of band `b` (0–3: detail levels 1–4, 4: the approximation) of the last window, `M`
    /// of them in ring order, and their rotation (as [`Rank1Dwt::detail`]); `None` if the band has another length.
    #[inline(always)]
    pub(crate) fn band_fixed<const M: usize>(&self, b: usize) -> Option<(&[f64; M], usize)> {
        let band = self.bands.get(b)?;
        Some((<&[f64; M]>::try_from(&band.coeffs[..]).ok()?, band.rot))
    }

    /// Band `b` (0 … L − 1: detail levels 1 … L, L: the approximation) as [`crate::SeriesBank`] keeps it: the
    /// start `lo` of its equivalent filter's support, the filter from there (`G[(lo + i) mod N]`, padded with
    /// zeros to the update length), the offset and stride of the window's coefficients and their count.
    pub(crate) fn band_shape(&self, b: usize) -> Option<(usize, &[f64], usize, usize, usize)> {
        let band = self.bands.get(b)?;
        Some((band.lo, &band.g, band.offset, band.stride, band.coeffs.len()))
    }

    /// Recompute the bands from the ring `x` (N samples, slot u at `x[u]`; as [`Rank1Dwt::forward`] does after a
    /// reset): then [`Rank1Dwt::band_values`] holds the exact transform.
    pub(crate) fn recompute_from(&mut self, x: &[f64]) {
        if x.len() == self.n {
            self.x.copy_from_slice(x);
            self.recompute();
        }
    }

    /// The N values of band `b` right after [`Rank1Dwt::recompute_from`] (whose second halves are then zero).
    pub(crate) fn band_values(&self, b: usize) -> &[f64] {
        self.bands.get(b).and_then(|band| band.buf.get(..self.n)).unwrap_or(&[])
    }

    /// Forget the bands (the samples are overwritten before the next full window).
    pub(crate) fn reset(&mut self) {
        self.valid = false;
    }

    /// Decompose the window of the last N samples pushed (which must all have been pushed since the last
    /// [`Rank1Dwt::reset`]); read the result with [`Rank1Dwt::detail`] and [`Rank1Dwt::approx`].
    #[inline]
    pub(crate) fn forward(&mut self) {
        if !self.valid || self.updates >= self.exact_every {
            self.recompute();
        }
        let p = self.slot;
        let Some((approx, details)) = self.bands.split_last_mut() else { return };
        for b in details {
            b.gather(p);
        }
        // only the approximation coefficients the caller reads (all by default)
        match &self.approx_needed {
            None => approx.gather(p),
            Some(ks) => {
                // the rotation of a full gather (whose other coefficients are left stale)
                let n = self.n;
                let mut b = p + approx.offset;
                while b >= n {
                    b -= n;
                }
                approx.rot = b >> approx.stride.trailing_zeros();
                for &k in ks {
                    let v = approx.value(p, k);
                    let i = approx.slot_of(k);
                    if let Some(c) = approx.coeffs.get_mut(i) {
                        *c = v;
                    }
                }
            }
        }
    }

    /// Let [`Rank1Dwt::forward`] compute only the approximation coefficients `ks` ([`Rank1Dwt::approx`] is then
    /// valid at those indices only; [`Rank1Dwt::write_to`] still writes them all).
    pub(crate) fn approx_only(&mut self, ks: Vec<usize>) {
        self.approx_needed = Some(ks);
    }

    /// Recompute every band from the ring by the à trous recursion (the terms and order of `circular_dwt`:
    /// each output starts at 0.0 and adds its tap products in ascending tap order, here one tap at a time over
    /// all outputs).
    fn recompute(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU supports AVX2 (checked in `new`).
            unsafe { self.recompute_avx2() };
            return;
        }
        self.recompute_with();
    }

    /// [`Rank1Dwt::recompute`] compiled for AVX2 (four lanes; separate multiply and add, no fused multiply-add,
    /// so the same bits).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn recompute_avx2(&mut self) {
        self.recompute_with();
    }

    #[inline(always)]
    fn recompute_with(&mut self) {
        let n = self.n;
        let levels = self.bands.len() - 1;
        self.cur.copy_from_slice(&self.x);
        for j in 1..=levels {
            let dil = 1usize << (j - 1);
            // ext[i] = A_(j−1)[(i − R) mod N], R the reach of the taps at this dilation
            let r = dil * self.taps.iter().map(|t| (t.1 + t.0.len()).saturating_sub(1)).max().unwrap_or(0);
            let Some(ext) = self.ext.get_mut(..n + r) else { return };
            fill_cyclic(ext, &self.cur, (n - r % n) % n);
            for (b, (h, m0)) in self.taps.iter().enumerate() {
                let out = &mut self.out;
                out.fill(0.0);
                for (t, &c) in h.iter().enumerate() {
                    // A_(j−1)[u − dil·(m0 + t)] = ext[u + R − dil·(m0 + t)]
                    let at = r - dil * (m0 + t);
                    let Some(e) = ext.get(at..at + n) else { return };
                    for (o, &e) in out.iter_mut().zip(e) {
                        *o += c * e;
                    }
                }
                if b == 1 {
                    self.bands[j - 1].set(out);
                } else if j == levels {
                    self.bands[levels].set(out);
                } else {
                    self.next.copy_from_slice(out);
                }
            }
            std::mem::swap(&mut self.cur, &mut self.next);
        }
        self.valid = true;
        self.updates = 0;
    }

    /// Ring slot of the oldest sample of the current window (congruent to its absolute start modulo N, hence
    /// modulo `2^j` for every level j).
    pub(crate) fn window_start(&self) -> usize {
        self.slot
    }

    /// Detail coefficients of `level` (1 = finest) of the last window decomposed (empty outside the depth), in
    /// ring order: coefficient k of the window is at `(detail_rotation(level) + k) mod len` (the medians and
    /// counts do not depend on the order).
    pub(crate) fn detail(&self, level: usize) -> &[f64] {
        match level.checked_sub(1) {
            Some(li) if li + 1 < self.bands.len() => &self.bands[li].coeffs,
            _ => &[],
        }
    }

    /// Rotation of [`Rank1Dwt::detail`] (0 outside the depth).
    pub(crate) fn detail_rotation(&self, level: usize) -> usize {
        match level.checked_sub(1) {
            Some(li) if li + 1 < self.bands.len() => self.bands[li].rot,
            _ => 0,
        }
    }

    /// Coarsest approximation of the last window decomposed, in ring order (as [`Rank1Dwt::detail`]).
    pub(crate) fn approx(&self) -> &[f64] {
        self.bands.last().map_or(&[], |b| &b.coeffs)
    }

    /// Rotation of [`Rank1Dwt::approx`].
    pub(crate) fn approx_rotation(&self) -> usize {
        self.bands.last().map_or(0, |b| b.rot)
    }

    /// Copy the last window's coefficients into `plan` (the plan given to [`Rank1Dwt::new`], or a clone), in
    /// window order: those read out by the last [`Rank1Dwt::forward`], so later pushes do not change them —
    /// except with [`Rank1Dwt::approx_only`], whose approximation is read from the bands.
    pub(crate) fn write_to(&self, plan: &mut Dwt) {
        for level in 1..self.bands.len() {
            if let (Some(d), Some(b)) = (plan.detail_mut(level), self.bands.get(level - 1)) {
                if b.coeffs.len() == d.len() {
                    for (k, v) in d.iter_mut().enumerate() {
                        *v = b.coeffs[b.slot_of(k)];
                    }
                }
            }
        }
        if let Some(b) = self.bands.last() {
            // read out whole by the last `forward` unless only some were (then from the bands, which must not
            // have moved since)
            let p = self.slot;
            let whole = self.approx_needed.is_none();
            for (k, a) in plan.approx_mut().iter_mut().enumerate().take(b.coeffs.len()) {
                *a = if whole { b.coeffs[b.slot_of(k)] } else { b.value(p, k) };
            }
        }
    }

    /// Multiply-adds of one rank-1 update (the supports of the kept bands' equivalent filters).
    #[cfg(test)]
    pub(crate) fn update_terms(&self) -> Vec<usize> {
        self.bands.iter().map(|b| b.len).collect()
    }
}

/// The shortest cyclic arc `(start, len)` holding every non-zero of `g` (the complement of its longest cyclic
/// run of zeros); `(0, g.len())` if none is zero.
fn cyclic_support(g: &[f64]) -> (usize, usize) {
    let n = g.len();
    let Some(first_nz) = g.iter().position(|&v| v != 0.0) else { return (0, 0) };
    // longest run of zeros, going round once starting just after a non-zero
    let (mut best_len, mut best_end, mut run) = (0, first_nz, 0);
    for i in 1..=n {
        let k = (first_nz + i) % n;
        if g[k] == 0.0 {
            run += 1;
        } else {
            if run > best_len {
                (best_len, best_end) = (run, k);
            }
            run = 0;
        }
    }
    // the arc starts at the non-zero ending the longest zero run
    (best_end, n - best_len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::{Wavelet, WAVELET_NAMES};

    fn xorshift(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    #[test]
    fn cyclic_support_by_hand() {
        assert_eq!(cyclic_support(&[0.0, 1.0, 2.0, 0.0, 0.0]), (1, 2));
        assert_eq!(cyclic_support(&[3.0, 0.0, 0.0, 0.0, 5.0, 0.0]), (4, 3));
        assert_eq!(cyclic_support(&[1.0, 2.0]), (0, 2));
        assert_eq!(cyclic_support(&[0.0, 0.0]), (0, 0));
    }

    #[test]
    fn default_configuration_update_terms() {
        // rbio3.5 (dec_lo 4 taps, dec_hi 12), τ = 64: supports 1 + 11·2^(j−1) + 3·(2^(j−1) − 1) of the details
        // (12, 26, 54, 110 → all 64) and 1 + 3·15 = 46 of the level-4 approximation.
        let plan = Dwt::new(Wavelet::new("rbio3.5").unwrap(), Mode::Periodization, 64, 4).unwrap();
        let r = Rank1Dwt::new(&plan).unwrap();
        assert_eq!(r.update_terms(), [12, 26, 54, 64, 46]);
    }

    #[test]
    fn refused_outside_periodisation_or_when_2_to_the_l_does_not_divide_n() {
        let w = Wavelet::new("rbio3.5").unwrap();
        assert!(Rank1Dwt::new(&Dwt::new(w.clone(), Mode::Periodization, 48, 4).unwrap()).is_some());
        assert!(Rank1Dwt::new(&Dwt::new(w.clone(), Mode::Periodization, 48, 5).unwrap()).is_none());
        assert!(Rank1Dwt::new(&Dwt::new(w.clone(), Mode::Periodization, 64, 7).unwrap()).is_none());
        assert!(Rank1Dwt::new(&Dwt::new(w, Mode::Symmetric, 64, 2).unwrap()).is_none());
    }

    /// Right after a recomputation the coefficients are those of [`Dwt::forward`] bit for bit; in between
    /// within rounding of them (a few ulps of max|x| times the filter gains).
    #[test]
    fn coefficients_equal_the_plan_bit_for_bit_after_recomputation_and_to_rounding_between() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for name in WAVELET_NAMES {
            let w = Wavelet::new(name).unwrap();
            for (n, levels) in [(4, 1), (4, 2), (8, 3), (12, 2), (16, 4), (24, 3), (48, 4), (64, 4), (64, 6)] {
                let mut plan = Dwt::new(w.clone(), Mode::Periodization, n, levels).unwrap();
                let mut reference = plan.clone();
                let mut r = Rank1Dwt::new(&plan).unwrap();
                let x: Vec<f64> = (0..4 * n + 70).map(|_| xorshift(&mut state) * 10.0).collect();
                let mut filled = 0;
                for (t, &v) in x.iter().enumerate() {
                    if t == 2 * n + 5 {
                        r.reset();
                        filled = 0;
                    }
                    r.push(v);
                    filled += 1;
                    if filled >= n && t % 13 != 3 {
                        let exact_now = !r.valid || r.updates >= r.exact_every;
                        r.forward();
                        r.write_to(&mut plan);
                        reference.forward(&x[t + 1 - n..=t]).unwrap();
                        let (got, want) = (plan.coefficients(), reference.coefficients());
                        if exact_now {
                            assert_eq!(got, want, "{name} n={n} L={levels} t={t}");
                        } else {
                            for (g, e) in got.iter().flatten().zip(want.iter().flatten()) {
                                assert!((g - e).abs() < 1e-12, "{name} n={n} L={levels} t={t}: {g} vs {e}");
                            }
                        }
                    }
                }
            }
        }
    }

    /// 100 000 updates of values ≈ 1e3 varying by 1e-3 (pseudorange double differences in m): the largest
    /// difference to [`Dwt::forward`] stays at rounding level of the values (≈ 1e3 · 2⁻⁵² ≈ 2e-13 times the
    /// gain of the band), with no growth along the run.
    #[test]
    fn no_drift_over_100000_updates_with_a_large_offset() {
        let mut plan = Dwt::new(Wavelet::new("rbio3.5").unwrap(), Mode::Periodization, 64, 4).unwrap();
        let mut reference = plan.clone();
        let mut r = Rank1Dwt::new(&plan).unwrap();
        let mut x = [0.0; 64];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let (mut worst_first, mut worst_last) = (0.0f64, 0.0f64);
        let total = 100_064usize;
        for t in 0..total {
            let v = 1234.5 + 0.3 * (t as f64 * 1e-3).sin() + 1e-3 * xorshift(&mut state);
            r.push(v);
            x[t % 64] = v;
            if t >= 63 {
                r.forward();
                r.write_to(&mut plan);
                let window: Vec<f64> = (0..64).map(|i| x[(t + 1 + i) % 64]).collect();
                reference.forward(&window).unwrap();
                let e = plan
                    .coefficients()
                    .iter()
                    .flatten()
                    .zip(reference.coefficients().iter().flatten())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                if t < 10_000 {
                    worst_first = worst_first.max(e);
                } else if t >= total - 10_000 {
                    worst_last = worst_last.max(e);
                }
            }
        }
        // ≤ 64 ulps of the largest band value (cA4 ≈ 4 · 1234.5 ≈ 5e3, ulp 9e-13)
        let bound = 64.0 * f64::EPSILON * 5e3;
        println!("worst |rank-1 − forward|: first 10k {worst_first:e}, last 10k {worst_last:e} (bound {bound:e})");
        assert!(worst_first < bound && worst_last < bound, "{worst_first:e} {worst_last:e}");
        assert!(worst_last < 4.0 * worst_first.max(f64::EPSILON * 5e3), "drift: {worst_first:e} → {worst_last:e}");
    }
}
