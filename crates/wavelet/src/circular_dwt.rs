//! Multi-level periodised DWT of a sliding window, kept per phase and recomputed only where new samples
//! reach (the fast path of [`crate::SlidingEstimator`] under [`Mode::Periodization`]).
//!
//! Under periodisation a window of N samples with `2^J | N` is analysed circularly at levels 1..=J, and its
//! coefficients are samples of the circular undecimated ("à trous") transform of the samples held in a ring
//! indexed by absolute time mod N: with `A_0[u] = x[u mod N]` and
//!
//! `A_j[u] = Σ_(m ∈ taps) h[m] · A_(j−1)[(u − 2^(j−1) m) mod N]` (likewise `D_j` with the high-pass filter),
//!
//! the window starting at absolute sample s has `a_j[k] = A_j[s + c_j + 2^j k]`, `d_j[k] = D_j[s + c_j + 2^j k]`
//! (mod N), `c_j = (F/2)(2^j − 1)`: substituting `a_(j−1)[i] = A_(j−1)[s + c_(j−1) + 2^(j−1) i]` into the analysis
//! step `a_j[k] = Σ_m h[m] a_(j−1)[(2k + F/2 − m) mod N/2^(j−1)]` of [`crate::dwt`] gives it term by term, in the
//! same order, so a coefficient is a fixed function of the ring values it depends on — bit for bit the value
//! [`Dwt::forward`] computes.
//!
//! Consequently the windows s and s + 2^j share every level-j coefficient whose dependency (an interval of
//! ring positions, from the tap supports) misses the 2^j samples that arrived in between: coefficient k of
//! window s + 2^j is coefficient k + 1 of window s (mod N/2^j). The coefficients of each level are kept per
//! phase `s mod 2^j` in rings with a moving base, so that sharing costs one increment, and only the others —
//! those that read the newest samples or wrap around the window's ends, a set fixed by the filters and
//! N — are recomputed, from the current window's coefficients one level finer. For rbio3.5, τ = 64 and four
//! levels: 25 of the 60 detail coefficients (7, 7, 7, all 4) and 12 of the approximations (3 per level),
//! ≈ 350 multiply-adds per window (the streams and window edges of [`crate::SlidingDwt`], which this replaces
//! under periodisation, do about as many, with far more bookkeeping: 4 400 + 940 instructions per update there
//! against ≈ 2 600 here, valgrind callgrind, `examples/push_count.rs`).
//!
//! Nothing is approximated and nothing drifts: no value is updated incrementally, each is recomputed from its
//! inputs or kept as it was (`default_configuration_stays_bit_identical_over_100000_windows`).
//!
//! The rings a next level reads carry copies of their values beyond both ends and are stored split by
//! parity ([`Split`]), so that the circular reads are plain contiguous loads and two neighbouring outputs are
//! computed as one packed (two-lane) dot product, each lane adding its products in the reference order.
//! Levels deeper than J (odd input lengths, which periodisation extends by the last sample) are recomputed
//! whole, from a gathered extension.

use crate::dwt::support;
use crate::mode::Mode;
use crate::multilevel::Dwt;

/// Where a band's outputs go: element k of a circular sequence of `n` values rotated by a base.
trait Out {
    fn write(&mut self, base: usize, k: usize, v: f64);
    #[inline(always)]
    fn write2(&mut self, base: usize, k: usize, v: [f64; 2]) {
        self.write(base, k, v[0]);
        self.write(base, k + 1, v[1]);
    }
}

/// `n` values rotated by `base < n`, stored twice (and slot 0 a third time) so that the rotated sequence is
/// the contiguous `buf[base..base + n]`.
#[derive(Debug, Clone)]
struct Plain {
    buf: Vec<f64>,
    n: usize,
}

impl Plain {
    fn new(n: usize) -> Self {
        Plain { buf: vec![0.0; 2 * n + 1], n }
    }
    fn window(&self, base: usize) -> &[f64] {
        self.buf.get(base..base + self.n).unwrap_or(&[])
    }
}

impl Out for Plain {
    #[inline(always)]
    fn write(&mut self, base: usize, k: usize, v: f64) {
        let n = self.n;
        let q = if base + k >= n { base + k - n } else { base + k };
        if let Some([a, .., b]) = self.buf.get_mut(q..=q + n) {
            *a = v;
            *b = v;
        }
        if q == 0 {
            if let Some(c) = self.buf.get_mut(2 * n) {
                *c = v;
            }
        }
    }

    #[inline(always)]
    fn write2(&mut self, base: usize, k: usize, v: [f64; 2]) {
        let n = self.n;
        let q = if base + k >= n { base + k - n } else { base + k };
        // positions q, q + 1 and q + n, q + n + 1 (slot 0 is also at 2n; slot n − 1 + 1 wraps to slot 0)
        if let Some(w) = self.buf.get_mut(q..q + 2) {
            w.copy_from_slice(&v);
        }
        if let Some(w) = self.buf.get_mut(q + n..q + n + 2) {
            w.copy_from_slice(&v);
        }
        if q + 1 == n {
            if let Some(x) = self.buf.first_mut() {
                *x = v[1];
            }
        } else if q == 0 {
            if let Some(x) = self.buf.get_mut(2 * n) {
                *x = v[0];
            }
        }
    }
}

/// `n` values in circular order, rotated by a base, with copies in margins of `pad_l` values before and `pad_r`
/// after: element `i ∈ −pad_l .. n + pad_r` of the sequence rotated by `base < n` is at position
/// `q = base + pad_l + i`, stored by parity (`buf[q & 1][q >> 1]`) so that the stride-2 reads of neighbouring
/// outputs of the next level are contiguous.
#[derive(Debug, Clone)]
struct Split {
    buf: [Vec<f64>; 2],
    n: usize,
    pad_l: usize,
    len: usize,
}

impl Split {
    fn new(n: usize, (pad_l, pad_r): (usize, usize)) -> Self {
        let n = n.max(1);
        let len = 2 * n + pad_l + pad_r - 1;
        Split { buf: [vec![0.0; len.div_ceil(2)], vec![0.0; len / 2]], n, pad_l, len }
    }

    /// Position of element 0 of the sequence rotated by `base`.
    #[inline]
    fn origin(&self, base: usize) -> usize {
        base + self.pad_l
    }

    /// The value at position q.
    #[inline]
    fn get(&self, q: usize) -> f64 {
        self.buf[q & 1].get(q >> 1).copied().unwrap_or(0.0)
    }
}

impl Out for Split {
    #[inline(always)]
    fn write(&mut self, base: usize, k: usize, v: f64) {
        let n = self.n;
        let mut q = base + k + self.pad_l;
        while q >= n {
            q -= n;
        }
        if n.is_multiple_of(2) {
            // the copies q + i·n share q's parity
            let (buf, step) = (&mut self.buf[q & 1], n / 2);
            let mut i = q >> 1;
            while let Some(x) = buf.get_mut(i) {
                *x = v;
                i += step;
            }
        } else {
            while q < self.len {
                if let Some(x) = self.buf[q & 1].get_mut(q >> 1) {
                    *x = v;
                }
                q += n;
            }
        }
    }
}

/// The coefficients of one phase of one level: approximation (split for the next level's reads, plain at the
/// last level) and detail.
#[derive(Debug, Clone)]
struct Phase {
    a: Split,
    a_last: Plain,
    d: Plain,
    base: usize,
    /// Window (absolute start index) these coefficients were last computed for.
    last: Option<usize>,
}

/// A tap duplicated for the two outputs computed together (aligned for packed arithmetic).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(16))]
struct Tap2([f64; 2]);

/// One band's non-zero taps `h[m0..m0 + len]`.
#[derive(Debug, Clone)]
struct Taps {
    h: Vec<f64>,
    h2: Vec<Tap2>,
    m0: usize,
}

impl Taps {
    fn end(&self) -> usize {
        self.m0 + self.h.len()
    }
}

/// Outputs of a band computed together: four at a time from each `quads` entry, two from each `pairs` entry.
#[derive(Debug, Clone, Default)]
struct Cover {
    quads: Vec<u32>,
    pairs: Vec<u32>,
}

impl Cover {
    /// Groups covering the ascending outputs `ks` of a band of `n ≥ 2` (a group may include outputs that did not
    /// need recomputing: recomputing them gives the same bits).
    fn new(ks: &[usize], n: usize) -> Self {
        let mut c = Cover::default();
        let mut covered = vec![false; n];
        for &k in ks {
            if covered[k] {
                continue;
            }
            let width = if n >= 4 && ks.iter().filter(|&&j| (k..k + 4).contains(&j)).count() >= 3 { 4 } else { 2 };
            let k0 = k.min(n - width);
            if width == 4 { &mut c.quads } else { &mut c.pairs }.push(k0 as u32);
            covered[k0..k0 + width].fill(true);
        }
        c
    }

    /// Number of outputs the groups compute.
    #[cfg(test)]
    fn len(&self) -> usize {
        4 * self.quads.len() + 2 * self.pairs.len()
    }
}

#[derive(Debug, Clone)]
struct Level {
    n: usize,
    last: bool,
    /// Coefficients shared between windows `2^j` apart (levels 1..=J); `mask = 2^j − 1` then.
    reuse: bool,
    mask: usize,
    /// Per band, the outputs a window recomputes when the same phase was computed `2^j` samples earlier (with
    /// `n = 1`: the one output).
    stale: [Cover; 2],
    /// All outputs `0..n`.
    all: Cover,
    /// Outputs shared (shifted by one) with the window `2^j` earlier in every band: a contiguous part of the
    /// detail outputs not recomputed (for the running medians).
    interior: std::ops::Range<usize>,
    /// Levels beyond J: `ext[i] = input[gather[i]]`, the periodised extension the outputs read.
    gather: Vec<u32>,
    /// Offset added to every read of the extension (see [`CircularDwt::new`]).
    ext_shift: usize,
    phases: Vec<Phase>,
}

/// Sliding periodised multi-level DWT (see the module documentation).
#[derive(Debug, Clone)]
pub(crate) struct CircularDwt {
    n: usize,
    o: usize,
    taps: [Taps; 2],
    /// Samples by absolute time mod N, extended for the first level's reads.
    samples: Split,
    /// Ring position of the next sample (the oldest one once N are held).
    slot: usize,
    /// Samples pushed (wrapping): the current window starts at `t − N`.
    t: usize,
    levels: Vec<Level>,
    ext: Vec<f64>,
    /// Scratch of the outputs computed together.
    acc: Box<[f64; 4]>,
}

/// Margins an analysis level with `taps` reads beyond its input `0..n_in`: output k reads `2k + o − m`.
fn margins(taps: &[Taps; 2], o: usize) -> (usize, usize) {
    let mut pads = (0, 0);
    for t in taps.iter().filter(|t| !t.h.is_empty()) {
        pads.0 = pads.0.max((t.end() - 1).saturating_sub(o));
        pads.1 = pads.1.max(o.saturating_sub(t.m0 + 1));
    }
    pads
}

/// Outputs k and k + 1 of a band with the T taps `h` from the split ring `src`, whose output k reads positions
/// `r − t` (t = 0..T, tap `m0 + t`) and output k + 1 `r + 2 − t`: `Σ_t h[t] · src[r − t]`, t ascending from 0.0
/// (the order of [`crate::dwt`]'s analysis) in each lane. The lanes are stored to `acc` together, so that the
/// compiler computes them as one packed chain.
#[inline(always)]
fn pair<const T: usize>(h: &[Tap2], src: &Split, r: usize, acc: &mut [f64; 2]) -> Option<()> {
    let h: &[Tap2; T] = h.try_into().ok()?;
    let p = r & 1;
    let (a, b) = (&src.buf[p], &src.buf[p ^ 1]);
    let (na, nb) = (T.div_ceil(2), T / 2);
    // even t: position r − t = a[r/2 − t/2]; odd t: b[(r − 1)/2 − (t − 1)/2]; each with the next for lane 2
    let ia = r >> 1;
    let wa = a.get(ia.checked_sub(na - 1)?..ia + 2)?;
    let wb = match nb {
        0 => &[][..],
        _ => {
            let ib = r.checked_sub(1)? >> 1;
            b.get(ib.checked_sub(nb - 1)?..ib + 2)?
        }
    };
    let (mut a0, mut a1) = (0.0f64, 0.0f64);
    #[allow(clippy::needless_range_loop)] // t indexes h and selects the parity
    for t in 0..T {
        let (w, i) = if t % 2 == 0 { (wa, na - 1 - t / 2) } else { (wb, nb - 1 - t / 2) };
        a0 += h[t].0[0] * w[i];
        a1 += h[t].0[1] * w[i + 1];
    }
    acc[0] = a0;
    acc[1] = a1;
    Some(())
}

/// Outputs k .. k + 4 of a band, as [`pair`] (lane l reads positions `r + 2l − t`).
#[inline(always)]
fn quad<const T: usize>(h: &[Tap2], src: &Split, r: usize, acc: &mut [f64; 4]) -> Option<()> {
    let h: &[Tap2; T] = h.try_into().ok()?;
    let p = r & 1;
    let (a, b) = (&src.buf[p], &src.buf[p ^ 1]);
    let (na, nb) = (T.div_ceil(2), T / 2);
    let ia = r >> 1;
    let wa = a.get(ia.checked_sub(na - 1)?..ia + 4)?;
    let wb = match nb {
        0 => &[][..],
        _ => {
            let ib = r.checked_sub(1)? >> 1;
            b.get(ib.checked_sub(nb - 1)?..ib + 4)?
        }
    };
    let mut l = [0.0f64; 4];
    #[allow(clippy::needless_range_loop)] // t indexes h and selects the parity
    for t in 0..T {
        let (w, i) = if t % 2 == 0 { (wa, na - 1 - t / 2) } else { (wb, nb - 1 - t / 2) };
        l[0] += h[t].0[0] * w[i];
        l[1] += h[t].0[1] * w[i + 1];
        l[2] += h[t].0[0] * w[i + 2];
        l[3] += h[t].0[1] * w[i + 3];
    }
    *acc = l;
    Some(())
}

/// The outputs of `cover` of a band with T = `taps.h.len()` taps (T given as a constant, or 0 for any), whose
/// output k reads positions `r0 + 2k − t` of `src`, written to `out` (rotated by `base`).
#[inline(always)]
fn band<const T: usize>(
    taps: &Taps,
    src: &Split,
    r0: usize,
    cover: &Cover,
    out: &mut impl Out,
    base: usize,
    acc: &mut [f64; 4],
) {
    if T != 0 && taps.h.len() == T {
        for &k in &cover.quads {
            let k = k as usize;
            if quad::<T>(&taps.h2, src, r0 + 2 * k, acc).is_none() {
                return;
            }
            out.write2(base, k, [acc[0], acc[1]]);
            out.write2(base, k + 2, [acc[2], acc[3]]);
        }
        for &k in &cover.pairs {
            let k = k as usize;
            let Some(a2) = acc.first_chunk_mut::<2>() else { return };
            if pair::<T>(&taps.h2, src, r0 + 2 * k, a2).is_none() {
                return;
            }
            out.write2(base, k, *a2);
        }
        return;
    }
    macro_rules! fixed {
        ($($t:literal)*) => {
            match taps.h.len() {
                $($t => band::<$t>(taps, src, r0, cover, out, base, acc),)*
                _ => {
                    let groups = cover.quads.iter().map(|&k| (k as usize, 4)).chain(cover.pairs.iter().map(|&k| (k as usize, 2)));
                    for (k0, width) in groups {
                        for k in k0..k0 + width {
                            let r = r0 + 2 * k;
                            let mut v = 0.0;
                            for (t, &c) in taps.h.iter().enumerate() {
                                v += c * r.checked_sub(t).map_or(0.0, |q| src.get(q));
                            }
                            out.write(base, k, v);
                        }
                    }
                }
            }
        };
    }
    if T == 0 {
        fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 16 17 18 20 24 30);
    }
}

/// `Σ_t h[t] · w[T − 1 − t]` (t ascending from 0.0, as [`crate::dwt`]) for `w = src[first + 2k ..][..T]`, each
/// output k of `0..n` (contiguous `src`).
fn band_all(h: &[f64], src: &[f64], first: usize, n: usize, out: &mut impl Out) {
    for k in 0..n {
        let at = first + 2 * k;
        let w = src.get(at..at + h.len()).unwrap_or(&[]);
        let v = h.iter().zip(w.iter().rev()).fold(0.0, |acc, (&c, &x)| acc + c * x);
        out.write(0, k, v);
    }
}

impl CircularDwt {
    /// For windows of `plan.signal_len()` samples of a periodisation plan of even length (`None` otherwise: no
    /// level would share coefficients). Allocates; nothing later does.
    pub(crate) fn new(plan: &Dwt) -> Option<Self> {
        let n = plan.signal_len();
        if plan.mode() != Mode::Periodization || n < 2 || !n.is_multiple_of(2) || n > u32::MAX as usize {
            return None;
        }
        let w = plan.wavelet();
        let o = w.filter_len() / 2;
        let taps = [w.dec_lo(), w.dec_hi()].map(|h| {
            let s = support(h);
            let h = h[s.clone()].to_vec();
            Taps { h2: h.iter().map(|&c| Tap2([c, c])).collect(), h, m0: s.start }
        });
        let pads = margins(&taps, o);
        // Dependency of the current level's approximation on the ring: offsets `lo..=hi` (u − off).
        let mut dep_a: Option<(usize, usize)> = Some((0, 0));
        let mut reuse = true;
        let mut n_in = n;
        let mut levels = Vec::with_capacity(plan.levels());
        let mut max_ext = 0;
        for level in 1..=plan.levels() {
            let n_out = n_in.div_ceil(2);
            reuse = reuse && n_in.is_multiple_of(2) && level < usize::BITS as usize;
            let last = level == plan.levels();
            let new_phase = || Phase {
                a: Split::new(if last { 1 } else { n_out }, if last { (0, 0) } else { pads }),
                a_last: Plain::new(if last { n_out } else { 0 }),
                d: Plain::new(n_out),
                base: 0,
                last: None,
            };
            let cover = |ks: &[usize]| if n_out == 1 { Cover::default() } else { Cover::new(ks, n_out) };
            let all = cover(&(0..n_out).collect::<Vec<_>>());
            let dil = 1usize << (level - 1).min(usize::BITS as usize - 1);
            let deps = taps.clone().map(|t| match (dep_a, t.h.is_empty()) {
                (Some((lo, hi)), false) => Some((lo + dil * t.m0, hi + dil * (t.end() - 1))),
                _ => None,
            });
            let (mut stale, mut gather, mut ext_shift, mut mask, mut interior, phases);
            (stale, gather, ext_shift, mask, interior) = (<[Cover; 2]>::default(), Vec::new(), 0, 0, 0..0);
            if reuse {
                let step = 2 * dil;
                mask = step - 1;
                let c = o * (step - 1);
                let mut fresh = [vec![false; n_out], vec![false; n_out]];
                for (b, dep) in deps.iter().enumerate() {
                    let Some((lo, hi)) = *dep else { continue };
                    // Coefficient k reads window positions pos − off (mod N), off ∈ lo..=hi; the samples that
                    // arrived since the window `step` earlier are the positions N − step .. N.
                    for (k, f) in fresh[b].iter_mut().enumerate() {
                        let pos = (c + step * k) % n;
                        *f = hi - lo + 1 >= n || (lo..=hi).any(|off| (pos + n - off % n) % n >= n - step);
                    }
                    let ks: Vec<usize> = (0..n_out).filter(|&k| fresh[b][k]).collect();
                    stale[b] = if ks.is_empty() { Cover::default() } else { cover(&ks) };
                }
                // the longest run of detail outputs kept
                let (mut best, mut run_start) = (0..0, 0);
                for (k, &f) in fresh[1].iter().chain([&true]).enumerate() {
                    if f {
                        if k - run_start > best.len() {
                            best = run_start..k;
                        }
                        run_start = k + 1;
                    }
                }
                interior = best;
                phases = (0..step).map(|_| new_phase()).collect();
            } else {
                // ext[i] = x_p[(i − shift) mod n'] (x_p: the input extended by its last sample for odd n_in),
                // so that output k reads ext[2k + o − m + shift] ≥ 0.
                ext_shift = pads.0;
                let period = n_in + n_in % 2;
                let ext_len = 2 * (n_out - 1) + o + ext_shift + 1;
                gather = (0..ext_len)
                    .map(|i| ((i + period * (ext_shift / period + 1) - ext_shift) % period).min(n_in - 1) as u32)
                    .collect();
                max_ext = max_ext.max(ext_len);
                phases = vec![new_phase()];
            }
            levels.push(Level { n: n_out, last, reuse, mask, stale, all, interior, gather, ext_shift, phases });
            dep_a = deps[0];
            n_in = n_out;
        }
        Some(CircularDwt {
            n,
            o,
            taps,
            samples: Split::new(n, pads),
            slot: 0,
            t: 0,
            levels,
            ext: vec![0.0; max_ext],
            acc: Box::new([0.0; 4]),
        })
    }

    /// Take the next sample.
    pub(crate) fn push(&mut self, sample: f64) {
        self.samples.write(0, self.slot, sample);
        self.slot += 1;
        if self.slot == self.n {
            self.slot = 0;
        }
        self.t = self.t.wrapping_add(1);
    }

    /// Forget the kept coefficients (the samples are overwritten before the next full window).
    pub(crate) fn reset(&mut self) {
        for level in &mut self.levels {
            for p in &mut level.phases {
                p.last = None;
            }
        }
    }

    /// Absolute (wrapping) index of the oldest sample of the current window: the windows `s` and `s + 2^L` share
    /// the [`CircularDwt::detail_interior`] coefficients of level L, shifted by one.
    pub(crate) fn window_start(&self) -> usize {
        self.t.wrapping_sub(self.n)
    }

    /// Detail outputs of `level` shared (shifted by one) by windows `2^level` apart.
    pub(crate) fn detail_interior(&self, level: usize) -> std::ops::Range<usize> {
        match level.checked_sub(1).and_then(|li| self.levels.get(li)) {
            Some(l) if l.reuse => l.interior.clone(),
            _ => 0..0,
        }
    }

    /// Decompose the window of the last N samples pushed (which must all have been pushed since the last
    /// [`CircularDwt::reset`]); read the result with [`CircularDwt::detail`] and [`CircularDwt::approx`].
    pub(crate) fn forward(&mut self) {
        match (self.taps[0].h.len(), self.taps[1].h.len()) {
            (4, 12) => self.forward_t::<4, 12>(),
            (12, 4) => self.forward_t::<12, 4>(),
            _ => self.forward_t::<0, 0>(),
        }
    }

    #[inline(always)]
    fn forward_t<const TA: usize, const TD: usize>(&mut self) {
        let s = self.window_start();
        let o = self.o;
        let [ta, td] = &self.taps;
        let acc = &mut *self.acc;
        for li in 0..self.levels.len() {
            let (done, rest) = self.levels.split_at_mut(li);
            let Some(level) = rest.first_mut() else { return };
            let (src, origin): (&Split, usize) = match done.last() {
                None => (&self.samples, self.samples.origin(self.slot)),
                Some(prev) => {
                    let Some(p) = prev.phases.get(if prev.reuse { s & prev.mask } else { 0 }) else { return };
                    (&p.a, p.a.origin(p.base))
                }
            };
            if level.reuse {
                let step = level.mask.wrapping_add(1);
                let Some(phase) = level.phases.get_mut(s & level.mask) else { return };
                let (ka, kd) = if phase.last == Some(s.wrapping_sub(step)) {
                    phase.base = if phase.base + 1 == level.n { 0 } else { phase.base + 1 };
                    (&level.stale[0], &level.stale[1])
                } else {
                    phase.base = 0;
                    (&level.all, &level.all)
                };
                phase.last = Some(s);
                let base = phase.base;
                // output k reads input 2k + o − m, m = m0 + t: position origin + o − m0 + 2k − t
                if level.n == 1 {
                    let [va, vd] = [ta, td].map(|t| {
                        let r = origin + o - t.m0;
                        t.h.iter()
                            .enumerate()
                            .fold(0.0, |acc, (i, &c)| acc + c * r.checked_sub(i).map_or(0.0, |q| src.get(q)))
                    });
                    if level.last {
                        phase.a_last.write(base, 0, va);
                    } else {
                        phase.a.write(base, 0, va);
                    }
                    phase.d.write(base, 0, vd);
                    continue;
                }
                if level.last {
                    band::<TA>(ta, src, origin + o - ta.m0, ka, &mut phase.a_last, base, acc);
                } else {
                    band::<TA>(ta, src, origin + o - ta.m0, ka, &mut phase.a, base, acc);
                }
                band::<TD>(td, src, origin + o - td.m0, kd, &mut phase.d, base, acc);
            } else {
                let ext = &mut self.ext[..level.gather.len()];
                for (e, &g) in ext.iter_mut().zip(&level.gather) {
                    *e = src.get(origin + g as usize);
                }
                let Some(phase) = level.phases.first_mut() else { return };
                let first = |t: &Taps| (level.ext_shift + o + 1).saturating_sub(t.end());
                if level.last {
                    band_all(&ta.h, ext, first(ta), level.n, &mut phase.a_last);
                } else {
                    band_all(&ta.h, ext, first(ta), level.n, &mut phase.a);
                }
                band_all(&td.h, ext, first(td), level.n, &mut phase.d);
            }
        }
    }

    fn phase(&self, level: usize) -> Option<&Phase> {
        let l = self.levels.get(level.checked_sub(1)?)?;
        l.phases.get(if l.reuse { self.window_start() & l.mask } else { 0 })
    }

    /// Detail coefficients of `level` (1 = finest) of the last window decomposed (empty outside the depth).
    pub(crate) fn detail(&self, level: usize) -> &[f64] {
        self.phase(level).map_or(&[], |p| p.d.window(p.base))
    }

    /// Coarsest approximation of the last window decomposed.
    pub(crate) fn approx(&self) -> &[f64] {
        self.phase(self.levels.len()).map_or(&[], |p| p.a_last.window(p.base))
    }

    /// Copy the last window's coefficients into `plan` (the plan given to [`CircularDwt::new`], or a clone).
    pub(crate) fn write_to(&self, plan: &mut Dwt) {
        for level in 1..=self.levels.len() {
            if let Some(d) = plan.detail_mut(level) {
                let src = self.detail(level);
                if src.len() == d.len() {
                    d.copy_from_slice(src);
                }
            }
        }
        let a = self.approx();
        if a.len() == plan.approx().len() {
            plan.approx_mut().copy_from_slice(a);
        }
    }

    /// Coefficients recomputed per window in steady state (detail, approximation), summed over the levels.
    #[cfg(test)]
    pub(crate) fn recomputed(&self) -> (usize, usize) {
        let count = |b: usize| self.levels.iter().map(|l| if l.reuse { l.stale[b].len() } else { l.n }).sum();
        (count(1), count(0))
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
            for (n, levels) in [(4, 1), (4, 3), (6, 3), (8, 4), (12, 2), (16, 4), (24, 5), (64, 4), (64, 7), (96, 6)] {
                let mut plan = Dwt::new(w.clone(), Mode::Periodization, n, levels).unwrap();
                let mut reference = plan.clone();
                let mut circ = CircularDwt::new(&plan).unwrap();
                let x: Vec<f64> = (0..3 * n + 70).map(|i| ((i * 7919 + n) % 101) as f64 / 7.0 - 6.0).collect();
                let mut filled = 0;
                for (t, &v) in x.iter().enumerate() {
                    if t == 2 * n + 5 {
                        circ.reset();
                        filled = 0;
                    }
                    circ.push(v);
                    filled += 1;
                    // skip some windows: a phase not computed 2^j samples earlier is recomputed whole
                    if filled >= n && t % 17 != 3 {
                        circ.forward();
                        circ.write_to(&mut plan);
                        reference.forward(&x[t + 1 - n..=t]).unwrap();
                        assert_eq!(plan.coefficients(), reference.coefficients(), "{name} n={n} L={levels} t={t}");
                    }
                }
            }
        }
    }

    #[test]
    fn default_configuration_stays_bit_identical_over_100000_windows() {
        // Coefficients kept across windows are never recomputed in steady state, so any error would persist or
        // grow; there is none: every window equals the full transform bit for bit.
        let mut plan = Dwt::new(Wavelet::new("rbio3.5").unwrap(), Mode::Periodization, 64, 4).unwrap();
        let mut reference = plan.clone();
        let mut circ = CircularDwt::new(&plan).unwrap();
        let mut x = [0.0; 64];
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for t in 0..100_064usize {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = 0.01 * (t as f64 * 0.11).sin() + ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 1e-3;
            circ.push(v);
            x[t % 64] = v;
            if t >= 63 {
                circ.forward();
                circ.write_to(&mut plan);
                let window: Vec<f64> = (0..64).map(|i| x[(t + 1 + i) % 64]).collect();
                reference.forward(&window).unwrap();
                assert_eq!(plan.coefficients(), reference.coefficients(), "t={t}");
            }
        }
    }

    #[test]
    fn odd_windows_and_other_modes_are_refused() {
        let w = Wavelet::new("rbio3.5").unwrap();
        assert!(CircularDwt::new(&Dwt::new(w.clone(), Mode::Periodization, 63, 2).unwrap()).is_none());
        assert!(CircularDwt::new(&Dwt::new(w, Mode::Symmetric, 64, 2).unwrap()).is_none());
    }

    #[test]
    fn default_configuration_recomputes_few_coefficients() {
        // rbio3.5, τ = 64, 4 levels: detail 7 + 7 + 7 + 4 (12 taps), approximation 3 per level (4 taps).
        let plan = Dwt::new(Wavelet::new("rbio3.5").unwrap(), Mode::Periodization, 64, 4).unwrap();
        let circ = CircularDwt::new(&plan).unwrap();
        // (in groups of four: 0..4 and 28..32 for cD1; in pairs for the approximations: 0..2, 30..32)
        assert_eq!(circ.recomputed(), (28, 16));
        let stale: Vec<&[u32]> = circ.levels.iter().map(|l| &l.stale[1].quads[..]).collect();
        assert_eq!(stale[0], [0, 28]);
        assert_eq!(stale[2], [0, 4]);
        assert_eq!(circ.levels[0].stale[0].pairs, [0, 30]);
    }
}
