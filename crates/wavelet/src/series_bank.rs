//! Many series of the default configuration in one structure of arrays: [`SeriesBank`], eight
//! [`SlidingEstimator`]s per instruction, the same estimates bit for bit.
//!
//! Every series of one configuration runs the same arithmetic at every sample — the rank-1 update of its five
//! bands `D_j[u] += δ · G_j[(u − p) mod N]` (`rank1_dwt`), the band reads, the four medians, the thresholds and
//! the newest-sample form (`default_form`) — with its own δ and values. The bank keeps each band of eight
//! series ("lanes" of a chunk) interleaved, `band[u] = [D_j[u] of lane 0, …, lane 7]` ([`crate::lanes`]), so
//! one vector operation does a step for all eight. Samples are staged per lane ([`SeriesBank::stage`]) and
//! processed together by [`SeriesBank::flush`] (the multipath corrector stages the residuals of an epoch and
//! flushes once).
//!
//! ## The same bits as one [`SlidingEstimator`] per series
//!
//! A lane follows the state machine of a [`SlidingEstimator`] of the specialised shape
//! ([`SlidingEstimator::is_specialised`]: rbio3.5, τ = 64, 4 levels, periodization, level-dependent MAD
//! thresholds, paper or causal/hold window) created with [`SlidingEstimator::new`]: its ring slot (which
//! counts every push since the lane was created, resets included), the validity of its bands (false after a
//! reset until the first full window recomputes them), the updates since the last exact recomputation (every
//! 4 τ), the fill count. Each step is the estimator's own floating-point operation on the same operands:
//!
//! * the update adds `δ · G_j[i]` to the same one of the band's two halves (`Band::buf[u]` or `buf[u + N]`:
//!   which one depends on the lane's slot, as in `rank1_dwt`); lanes whose slots differ are updated in
//!   separate passes (one per slot among the chunk's staged lanes; in the engine every series of an epoch
//!   shares its slot), valid lanes outside a pass keep their values bit for bit (a lane-wise select), and
//!   lanes with δ = 0 or invalid bands are left alone as the estimator leaves them;
//! * a band value is `buf[u] + buf[u + N]`, read at the window's positions; the recomputation is the
//!   estimator's own (`Rank1Dwt::recompute_from` on the lane's ring), written into the lane;
//! * the medians: exact order statistics by comparator networks (`median_network`), `0.5 · (lower + upper)`,
//!   the bits of [`crate::median_abs`] and of the estimator's pivot and sorting-network medians; a lane whose
//!   detail bands hold a non-finite value takes [`crate::median_abs`] itself;
//! * λ = (median / 0.6745) · √(2 ln τ) for every level. The estimator gives a level whose read
//!   coefficients λ certainly zeroes λ = +∞ instead (`lambda_bound`); both give `+0.0` for every read term
//!   ([`crate::shrink_value`] zeroes to `+0.0` bits), so the form's sums are the same;
//! * the form: the approximation's terms, then each level's thresholded terms, each a left fold from the
//!   empty sum in the estimator's order.
//!
//! The three builds (AVX2 where the CPU has it, else baseline; AVX-512 on request, [`SeriesBank::new_avx512`]:
//! slower in the engine where measured) are the same lane-wise IEEE operations, so
//! the same bits. `tests/series_bank.rs` compares lanes against estimators over long random and
//! pseudorange-like series with gaps, resets, refills, outliers, non-finite values and lanes joining and
//! leaving, in all builds.
//!
//! ## Cost
//!
//! Callgrind of the UPC L1+L2 WAV solve (3 600 epochs, ≈ 25 series per epoch in 4 chunks; valgrind has no
//! AVX-512, so this is the AVX2 build): the engine's feed (`Engine::feed_fixed_residuals` inclusive)
//! 43.4 k → 37.4 k instructions per epoch (commit b0723c3: 25 `SlidingEstimator::push` of ≈ 1.5 k), of which
//! [`SeriesBank::flush`] ≈ 29.6 k: per chunk of 8 lanes the evaluation ≈ 2 340 (band reads, the four median
//! networks with register spills — 64 live AVX2 registers for the 32-value band —, λ and the form), the rank-1
//! updates ≈ 1 620 (208 positions × 2 registers, ≈ 8 instructions per position, 4 positions per loop step),
//! the per-lane bookkeeping ≈ 700 per chunk, the exact recomputations ≈ 1 k per epoch in all. The AVX-512 build
//! (not the default: natively slower in the engine, see `SeriesBank::new`) needs half the vector instructions and no spills in the networks; it cannot be counted by
//! callgrind. Measured and not kept: LLVM widens a loop over band positions whose body is lane-wise across the
//! positions (strided gathers, 21 instructions per position instead of 10): an empty `asm!` statement in the loop
//! body keeps the lanes together (`lanes::keep_lanes_together`); `if a < b { a } else { b }` on 8 lanes compiled
//! to compare + blend instead of `vminpd` inside the networks (1 280 instead of 640 instructions per chunk),
//! hence the explicit `vminpd`/`vmaxpd` of `Lanes::min_in`/`max_in` in the AVX builds.
//!
//! Measured and not kept (session 6): the estimator's certificate (`lambda_bound`) in the bank, leaving out the network
//! of level 1 or 2 when every lane of the evaluation is certified (lane-wise M, `median_floor` and a compare + subtract
//! count of `|d| < t` per register, ≈ 215 instructions per level and evaluation with explicit AVX2, same bits, all 8
//! UPC outputs byte-identical). The networks run unless all eight lanes certify: on UPC L1+L2 (14 132 evaluations, 3.9
//! per epoch) level 1 was left out in 36.6 % of the evaluations, level 2 in 59.2 % (most lanes certify level 1 in
//! 82–98 % of their evaluations, a group of 7 series in 39–55 %). Callgrind of [`SeriesBank::flush`]: 106.6 M → 107.6 M
//! instructions (29.6 k → 29.9 k per epoch; inlined, LLVM rearranged the rest of the evaluation: 109.9 M); epoch bench
//! WAV L1+L2, eight alternating runs each, median 22.1–23.2 µs before, 22.0–23.9 µs after. Even skipping every level-1
//! and level-2 network would save an estimated ≈ 1.1 k instructions per evaluation, ≈ 4 k per epoch.

use crate::default_form::empty_sum;
use crate::error::WaveletError;
use crate::estimator::{EstimatorConfig, EstimatorMode, SlidingEstimator};
use crate::lanes::{keep_lanes_together, Lanes, Mask, AVX2, AVX512, BASELINE, W};
use crate::median_network::{median_16, median_32, median_4, median_8};
use crate::rank1_dwt::{Rank1Dwt, EXACT_EVERY_WINDOWS, FIXED_N};
use crate::threshold::{median_abs, ThresholdKind, MAD_NORMAL_CONSTANT};

const N: usize = FIXED_N;
/// Detail levels 1–4, then the level-4 approximation.
const BANDS: usize = 5;
/// `Lanes` per chunk: the two halves of every band.
const CHUNK: usize = 2 * BANDS * N;
/// Most terms of the form on one band.
const MAX_TERMS: usize = 8;

/// One band's update and read shape (from the estimator's `Rank1Dwt`).
#[derive(Debug, Clone)]
struct BandShape {
    /// Start of the equivalent filter's support.
    lo: usize,
    /// `G[(lo + i) mod N]`, zero-padded to `len`, the update length.
    g: [f64; N],
    len: usize,
    /// Offset of the window's first coefficient from the window's first slot.
    offset: usize,
    /// The form's window-order indices and weights on this band.
    idx: [usize; MAX_TERMS],
    w: [f64; MAX_TERMS],
    terms: usize,
}

/// The per-series state (a [`SlidingEstimator`]'s, less the bands).
#[derive(Debug, Clone)]
struct Lane {
    /// The ring: slot u holds `x[u]`.
    x: [f64; N],
    /// Slot of the next sample.
    slot: usize,
    valid: bool,
    updates: usize,
    filled: usize,
    staged: Option<f64>,
    last: Option<f64>,
}

impl Lane {
    fn new() -> Self {
        Lane { x: [0.0; N], slot: 0, valid: false, updates: 0, filled: 0, staged: None, last: None }
    }

    fn reset(&mut self) {
        self.valid = false;
        self.filled = 0;
        self.last = None;
    }
}

/// Which build [`SeriesBank::flush`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    Baseline,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// Sliding wavelet estimators of the default configuration for many series at once (see the module
/// documentation): lane i behaves as one [`SlidingEstimator::new`] of the configuration, bit for bit.
#[derive(Debug, Clone)]
pub struct SeriesBank {
    mode: EstimatorMode,
    soft: bool,
    factor: f64,
    exact_every: usize,
    /// The recomputation (its ring and scratch).
    r1: Rank1Dwt,
    shapes: [BandShape; BANDS],
    lanes: Vec<Lane>,
    /// Chunk c (lanes 8c … 8c + 7) at `CHUNK · c`: band b at `2N · b`, its value at ring position u
    /// `band[u] + band[u + N]` (`Band::buf`).
    bands: Vec<Lanes>,
    /// Lanes staged since the last flush.
    staged: usize,
    scratch: [f64; N],
    isa: Isa,
}

/// Per-lane operands of one chunk's update.
struct Updates {
    bits: u32,
    slot: [usize; W],
    delta: [f64; W],
}

impl SeriesBank {
    /// A bank of `lanes` series of `config` (`Ok(None)` if `config` is not of the specialised shape,
    /// [`SlidingEstimator::is_specialised`]; the configuration's errors otherwise). Allocates; only
    /// [`SeriesBank::add_lane`] allocates later.
    pub fn new(config: EstimatorConfig, lanes: usize) -> Result<Option<Self>, WaveletError> {
        let est = SlidingEstimator::new(config)?;
        let Some((r1, form, mode, kind, factor)) = est.specialised_parts() else { return Ok(None) };
        let mut shapes = Vec::with_capacity(BANDS);
        for b in 0..BANDS {
            let Some((lo, g, offset, _, m)) = r1.band_shape(b) else { return Ok(None) };
            let (idx, w) = form.terms(b);
            if g.len() > N || idx.len() > MAX_TERMS || idx.len() != w.len() || idx.iter().any(|&i| i >= m) {
                return Ok(None);
            }
            let mut s = BandShape {
                lo,
                g: [0.0; N],
                len: g.len(),
                offset,
                idx: [0; MAX_TERMS],
                w: [0.0; MAX_TERMS],
                terms: idx.len(),
            };
            s.g[..g.len()].copy_from_slice(g);
            s.idx[..idx.len()].copy_from_slice(idx);
            s.w[..w.len()].copy_from_slice(w);
            shapes.push(s);
        }
        let Ok(shapes) = <[BandShape; BANDS]>::try_from(shapes) else { return Ok(None) };
        // AVX2 where the CPU has it, not AVX-512: in the engine on this project's 2-core Xeon (AVX-512 F/VL/DQ/BW
        // present) the AVX-512 build made the whole WAV epoch slower, median 22.5 µs against 21.6–21.9 µs with
        // AVX2 (UPC L1+L2, `benches/epoch.rs` of rtkwave, two alternating runs of the same binary; Standard
        // 17.1–17.4 µs either way). [`SeriesBank::new_avx512`] selects it.
        #[cfg(target_arch = "x86_64")]
        let isa = if std::arch::is_x86_feature_detected!("avx2") { Isa::Avx2 } else { Isa::Baseline };
        #[cfg(not(target_arch = "x86_64"))]
        let isa = Isa::Baseline;
        let mut bank = SeriesBank {
            mode,
            soft: kind == ThresholdKind::Soft,
            factor,
            exact_every: EXACT_EVERY_WINDOWS * N,
            r1: r1.clone(),
            shapes,
            lanes: Vec::with_capacity(lanes),
            bands: Vec::with_capacity(lanes.div_ceil(W) * CHUNK),
            staged: 0,
            scratch: [0.0; N],
            isa,
        };
        for _ in 0..lanes {
            bank.add_lane();
        }
        Ok(Some(bank))
    }

    /// As [`SeriesBank::new`], but [`SeriesBank::flush`] runs the AVX-512 build when the CPU has AVX-512 F, VL,
    /// DQ and BW (the builds give the same bits; slower in the engine than AVX2 where measured, see `new`).
    pub fn new_avx512(config: EstimatorConfig, lanes: usize) -> Result<Option<Self>, WaveletError> {
        #[cfg(target_arch = "x86_64")]
        if ["avx512f", "avx512vl", "avx512dq", "avx512bw"].iter().all(|f| avx512_detected(f)) {
            return Ok(Self::new(config, lanes)?.map(|mut b| {
                b.isa = Isa::Avx512;
                b
            }));
        }
        Self::new(config, lanes)
    }

    /// As [`SeriesBank::new`], but [`SeriesBank::flush`] runs the baseline build whatever the CPU (the builds
    /// give the same bits; for tests).
    #[doc(hidden)]
    pub fn new_baseline(config: EstimatorConfig, lanes: usize) -> Result<Option<Self>, WaveletError> {
        Ok(Self::new(config, lanes)?.map(|mut b| {
            b.isa = Isa::Baseline;
            b
        }))
    }

    /// Adds a lane in the state of a new estimator and returns its index (allocates a chunk every 8 lanes).
    pub fn add_lane(&mut self) -> usize {
        self.lanes.push(Lane::new());
        let chunks = self.lanes.len().div_ceil(W);
        if self.bands.len() < chunks * CHUNK {
            self.bands.resize(chunks * CHUNK, Lanes::splat(0.0));
        }
        self.lanes.len() - 1
    }

    /// Exchanges the series of lanes `a` and `b` (their whole state: a reset lane's costs nothing to move),
    /// so that a caller can keep the lanes it uses in few chunks (the cost of a flush is per chunk touched).
    /// The sample staged on either, if any, is flushed first.
    pub fn swap_lanes(&mut self, a: usize, b: usize) {
        if a == b || a >= self.lanes.len() || b >= self.lanes.len() {
            return;
        }
        if self.lanes[a].staged.is_some() || self.lanes[b].staged.is_some() {
            self.flush();
        }
        self.lanes.swap(a, b);
        if self.lanes[a].valid || self.lanes[b].valid {
            let (ca, la, cb, lb) = (a / W, a % W, b / W, b % W);
            for u in 0..CHUNK {
                let (x, y) = (self.bands[ca * CHUNK + u].0[la], self.bands[cb * CHUNK + u].0[lb]);
                self.bands[ca * CHUNK + u].0[la] = y;
                self.bands[cb * CHUNK + u].0[lb] = x;
            }
        }
    }

    /// Number of lanes.
    pub fn lanes(&self) -> usize {
        self.lanes.len()
    }

    /// Samples held by `lane` as of the last flush (at most τ; 0 for a lane that does not exist).
    pub fn filled(&self, lane: usize) -> usize {
        self.lanes.get(lane).map_or(0, |l| l.filled)
    }

    /// [`SlidingEstimator::reset`] of `lane` (after the push staged on it, if any: that one is flushed first).
    pub fn reset(&mut self, lane: usize) {
        if self.lanes.get(lane).is_some_and(|l| l.staged.is_some()) {
            self.flush();
        }
        if let Some(l) = self.lanes.get_mut(lane) {
            l.reset();
        }
    }

    /// Stages the next sample of `lane` for [`SeriesBank::flush`] (which [`SlidingEstimator::push`] would
    /// get; a lane staged already is flushed first). Nothing for a lane that does not exist.
    pub fn stage(&mut self, lane: usize, sample: f64) {
        if self.lanes.get(lane).is_some_and(|l| l.staged.is_some()) {
            self.flush();
        }
        if let Some(l) = self.lanes.get_mut(lane) {
            l.staged = Some(sample);
            self.staged += 1;
        }
    }

    /// What [`SlidingEstimator::push`] returned for the last sample of `lane` flushed (`None` also after a
    /// reset and for a lane that does not exist).
    pub fn last_estimate(&self, lane: usize) -> Option<f64> {
        self.lanes.get(lane).and_then(|l| l.last)
    }

    /// [`SeriesBank::stage`], [`SeriesBank::flush`] and [`SeriesBank::last_estimate`]: one lane's
    /// [`SlidingEstimator::push`] (flushes the other staged lanes too).
    pub fn push(&mut self, lane: usize, sample: f64) -> Option<f64> {
        self.stage(lane, sample);
        self.flush();
        self.last_estimate(lane)
    }

    /// Pushes every staged sample into its lane and computes the estimates ([`SeriesBank::last_estimate`]).
    pub fn flush(&mut self) {
        if self.staged == 0 {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        match self.isa {
            // SAFETY: the features were detected in `new`.
            Isa::Avx512 => return unsafe { self.flush_avx512() },
            // SAFETY: as above.
            Isa::Avx2 => return unsafe { self.flush_avx2() },
            Isa::Baseline => {}
        }
        self.flush_with::<BASELINE>();
    }

    /// [`SeriesBank::flush`] compiled for AVX-512 (one register per [`Lanes`]; the same lane-wise operations).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx512bw")]
    unsafe fn flush_avx512(&mut self) {
        self.flush_with::<AVX512>();
    }

    /// [`SeriesBank::flush`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn flush_avx2(&mut self) {
        self.flush_with::<AVX2>();
    }

    #[inline(always)]
    fn flush_with<const ISA: u8>(&mut self) {
        let chunks = self.lanes.len().div_ceil(W);
        for c in 0..chunks {
            let mut staged = 0u32;
            for (l, lane) in self.lanes.iter().skip(c * W).take(W).enumerate() {
                staged |= (lane.staged.is_some() as u32) << l;
            }
            if staged != 0 {
                self.flush_chunk::<ISA>(c, staged);
            }
        }
        self.staged = 0;
    }

    /// The staged lanes of chunk `c`, in the estimator's order of steps.
    #[inline(always)]
    fn flush_chunk<const ISA: u8>(&mut self, c: usize, staged: u32) {
        let mut samples = [0.0; W];
        let mut active = 0u32;
        for l in lanes_of(staged) {
            let Some(lane) = self.lanes.get_mut(c * W + l) else { continue };
            let s = lane.staged.take().unwrap_or(f64::NAN);
            if s.is_finite() {
                samples[l] = s;
                active |= 1 << l;
            } else {
                // a non-finite sample is a gap: reset, no estimate
                lane.reset();
            }
        }
        match self.mode {
            EstimatorMode::Paper => {
                let u = self.store(c, active, &samples);
                self.update(c, &u);
                let want = self.full_lanes(c, active);
                self.estimate::<ISA>(c, want);
            }
            EstimatorMode::Causal => {
                let want = self.full_lanes(c, active);
                self.estimate::<ISA>(c, want);
                let u = self.store(c, active, &samples);
                self.update(c, &u);
            }
        }
    }

    /// The lanes of `active` holding a full window (the others get no estimate).
    #[inline(always)]
    fn full_lanes(&mut self, c: usize, active: u32) -> u32 {
        let mut want = 0;
        for l in lanes_of(active) {
            let Some(lane) = self.lanes.get_mut(c * W + l) else { continue };
            if lane.filled >= N {
                want |= 1 << l;
            } else {
                lane.last = None;
            }
        }
        want
    }

    /// The sample into each active lane's ring (`SlidingEstimator::store`, `Rank1Dwt::push_fixed`): the
    /// lanes whose bands then take a rank-1 update, with their slot and δ.
    #[inline(always)]
    fn store(&mut self, c: usize, active: u32, samples: &[f64; W]) -> Updates {
        let mut u = Updates { bits: 0, slot: [0; W], delta: [0.0; W] };
        for l in lanes_of(active) {
            let Some(lane) = self.lanes.get_mut(c * W + l) else { continue };
            let p = lane.slot;
            let Some(old) = lane.x.get_mut(p) else { continue };
            let delta = samples[l] - *old;
            *old = samples[l];
            if lane.valid {
                if delta != 0.0 {
                    u.bits |= 1 << l;
                    (u.slot[l], u.delta[l]) = (p, delta);
                }
                lane.updates += 1;
            }
            lane.slot = if p + 1 == N { 0 } else { p + 1 };
            lane.filled = (lane.filled + 1).min(N);
        }
        u
    }

    /// The rank-1 updates, one pass per slot among the updated lanes.
    #[inline(always)]
    fn update(&mut self, c: usize, u: &Updates) {
        let mut valid = 0u32;
        for (l, lane) in self.lanes.iter().skip(c * W).take(W).enumerate() {
            valid |= (lane.valid as u32) << l;
        }
        let Some(chunk) = self.bands.get_mut(c * CHUNK..(c + 1) * CHUNK) else { return };
        let delta = Lanes(u.delta);
        let mut todo = u.bits;
        while todo != 0 {
            let p = u.slot[todo.trailing_zeros() as usize];
            let mut class = 0u32;
            for l in lanes_of(todo) {
                class |= ((u.slot[l] == p) as u32) << l;
            }
            todo &= !class;
            // valid lanes outside the pass keep their values; the others' are recomputed before use
            let protect = valid & !class;
            let m = Mask::from_bits(class);
            if protect == 0 {
                add_bands::<false>(chunk, &self.shapes, p, delta, m);
            } else {
                add_bands::<true>(chunk, &self.shapes, p, delta, m);
            }
        }
    }

    /// The estimates of the lanes `want` (recomputing their bands where the estimator would), one pass per
    /// window start.
    #[inline(always)]
    fn estimate<const ISA: u8>(&mut self, c: usize, want: u32) {
        if want == 0 {
            return;
        }
        for l in lanes_of(want) {
            let exact = self.exact_every;
            let needs = self.lanes.get(c * W + l).is_some_and(|lane| !lane.valid || lane.updates >= exact);
            if needs {
                self.recompute(c, l);
            }
        }
        let mut todo = want;
        while todo != 0 {
            let q = self.lanes.get(c * W + todo.trailing_zeros() as usize).map_or(0, |lane| lane.slot);
            let mut class = 0u32;
            for l in lanes_of(todo) {
                class |= (self.lanes.get(c * W + l).is_some_and(|lane| lane.slot == q) as u32) << l;
            }
            todo &= !class;
            let e = if self.soft {
                self.evaluate::<ISA, true>(c, q, class)
            } else {
                self.evaluate::<ISA, false>(c, q, class)
            };
            for l in lanes_of(class) {
                if let Some(lane) = self.lanes.get_mut(c * W + l) {
                    lane.last = Some(e.0[l]);
                }
            }
        }
    }

    /// Lane l of chunk c: the bands recomputed from its ring (`Rank1Dwt::recompute_from`: first halves the
    /// exact values, second halves zero).
    fn recompute(&mut self, c: usize, l: usize) {
        let Some(lane) = self.lanes.get_mut(c * W + l) else { return };
        self.r1.recompute_from(&lane.x);
        lane.valid = true;
        lane.updates = 0;
        let Some(chunk) = self.bands.get_mut(c * CHUNK..(c + 1) * CHUNK) else { return };
        for (b, band) in chunk.chunks_exact_mut(2 * N).enumerate() {
            let (first, second) = band.split_at_mut(N);
            for (v, &x) in first.iter_mut().zip(self.r1.band_values(b)) {
                v.0[l] = x;
            }
            for v in second {
                v.0[l] = 0.0;
            }
        }
    }

    /// The estimate of every lane of chunk c whose window starts at slot `q` (meaningful in `class`).
    #[inline(always)]
    fn evaluate<const ISA: u8, const SOFT: bool>(&mut self, c: usize, q: usize, class: u32) -> Lanes {
        let Some(chunk) = self.bands.get(c * CHUNK..(c + 1) * CHUNK) else { return Lanes::splat(0.0) };
        let band = |b: usize| &chunk[2 * N * b..2 * N * (b + 1)];
        let (r1, rot1) = phase::<2>(q, &self.shapes[0]);
        let (r2, rot2) = phase::<4>(q, &self.shapes[1]);
        let (r3, rot3) = phase::<8>(q, &self.shapes[2]);
        let (r4, rot4) = phase::<16>(q, &self.shapes[3]);
        let (ra, rota) = phase::<16>(q, &self.shapes[4]);
        let v1 = read::<32, 2>(band(0), r1);
        let v2 = read::<16, 4>(band(1), r2);
        let v3 = read::<8, 8>(band(2), r3);
        let v4 = read::<4, 16>(band(3), r4);
        let va = read::<4, 16>(band(4), ra);
        let (a1, a2, a3, a4) = (v1.map(Lanes::abs), v2.map(Lanes::abs), v3.map(Lanes::abs), v4.map(Lanes::abs));
        // NaN or ∞ if some value is (or the sum overflows: the exact medians then, which are right anyway)
        let check = sum(&a1).add(sum(&a2)).add(sum(&a3)).add(sum(&a4));
        let mut med = [median_32::<ISA>(a1), median_16::<ISA>(a2), median_8::<ISA>(a3), median_4::<ISA>(a4)];
        let odd = check.non_finite_bits() & class;
        if odd != 0 {
            self.exact_medians(c, q, odd, &mut med);
        }
        let per_sigma = Lanes::splat(MAD_NORMAL_CONSTANT);
        let factor = Lanes::splat(self.factor);
        let lambda = med.map(|m| m.div(per_sigma).mul(factor));
        let s = &self.shapes;
        let mut sum = dot::<4>(&va, rota, &s[4]);
        sum = sum.add(dot_shrunk::<32, SOFT>(&v1, rot1, &s[0], lambda[0]));
        sum = sum.add(dot_shrunk::<16, SOFT>(&v2, rot2, &s[1], lambda[1]));
        sum = sum.add(dot_shrunk::<8, SOFT>(&v3, rot3, &s[2], lambda[2]));
        sum.add(dot_shrunk::<4, SOFT>(&v4, rot4, &s[3], lambda[3]))
    }

    /// [`crate::median_abs`] of the detail bands of the lanes `odd` (a non-finite value: the networks' min/max
    /// would not order NaN as the selection does).
    #[cold]
    fn exact_medians(&mut self, c: usize, q: usize, odd: u32, med: &mut [Lanes; 4]) {
        let Some(chunk) = self.bands.get(c * CHUNK..(c + 1) * CHUNK) else { return };
        let mut values = [0.0; N];
        for (b, m) in med.iter_mut().enumerate() {
            let stride = 2 << b;
            let count = N / stride;
            let (r, _) = match b {
                0 => phase::<2>(q, &self.shapes[0]),
                1 => phase::<4>(q, &self.shapes[1]),
                2 => phase::<8>(q, &self.shapes[2]),
                _ => phase::<16>(q, &self.shapes[3]),
            };
            for l in lanes_of(odd) {
                for (i, v) in values.iter_mut().take(count).enumerate() {
                    let u = 2 * N * b + r + stride * i;
                    *v = chunk[u].0[l] + chunk[u + N].0[l];
                }
                m.0[l] = median_abs(&values[..count], &mut self.scratch);
            }
        }
    }
}

/// `std::arch::is_x86_feature_detected!` for the AVX-512 features the bank's build enables.
#[cfg(target_arch = "x86_64")]
fn avx512_detected(feature: &str) -> bool {
    match feature {
        "avx512f" => std::arch::is_x86_feature_detected!("avx512f"),
        "avx512vl" => std::arch::is_x86_feature_detected!("avx512vl"),
        "avx512dq" => std::arch::is_x86_feature_detected!("avx512dq"),
        "avx512bw" => std::arch::is_x86_feature_detected!("avx512bw"),
        _ => false,
    }
}

/// The lanes whose bit is set, ascending.
#[inline(always)]
fn lanes_of(bits: u32) -> impl Iterator<Item = usize> {
    (0..W).filter(move |&l| (bits >> l) & 1 != 0)
}

/// The rank-1 update of the five bands of a chunk, with the update lengths of the default configuration
/// (12, 28, 56, 64, 48) fixed at compile time.
#[inline(always)]
fn add_bands<const MASKED: bool>(chunk: &mut [Lanes], shapes: &[BandShape; BANDS], p: usize, delta: Lanes, m: Mask) {
    let mut bands = chunk.chunks_exact_mut(2 * N);
    let (Some(b1), Some(b2), Some(b3), Some(b4), Some(ba)) =
        (bands.next(), bands.next(), bands.next(), bands.next(), bands.next())
    else {
        return;
    };
    add_band::<12, MASKED>(b1, &shapes[0], p, delta, m);
    add_band::<28, MASKED>(b2, &shapes[1], p, delta, m);
    add_band::<56, MASKED>(b3, &shapes[2], p, delta, m);
    add_band::<64, MASKED>(b4, &shapes[3], p, delta, m);
    add_band::<48, MASKED>(ba, &shapes[4], p, delta, m);
}

/// `band[(p + lo) mod N + i] += δ · G[lo + i]` for i < L (the band's two halves as one slice of 2N, as
/// `Band::add_fixed`; `MASKED`: only in the lanes of `m`, the others keep their bits). Nothing if the band's
/// update length is not L.
#[inline(always)]
fn add_band<const L: usize, const MASKED: bool>(band: &mut [Lanes], s: &BandShape, p: usize, delta: Lanes, m: Mask) {
    let mut u0 = p + s.lo;
    if u0 >= N {
        u0 -= N;
    }
    if s.len != L {
        return;
    }
    let (Some(v), Some(g)) = (band.get_mut(u0..u0 + L), s.g.get(..L)) else { return };
    let (Ok(v), Ok(g)) = (<&mut [Lanes; L]>::try_from(v), <&[f64; L]>::try_from(g)) else { return };
    // four positions per barrier (every update length is a multiple of 4)
    for (v, g) in v.chunks_exact_mut(4).zip(g.chunks_exact(4)) {
        keep_lanes_together();
        for (v, &g) in v.iter_mut().zip(g) {
            let n = v.add(delta.mul(Lanes::splat(g)));
            *v = if MASKED { n.select(m, *v) } else { n };
        }
    }
}

/// `Σ a` (pairwise; only its finiteness is used).
#[inline(always)]
fn sum<const M: usize>(a: &[Lanes; M]) -> Lanes {
    let mut s = [Lanes::splat(0.0); 4];
    for (i, v) in a.iter().enumerate() {
        s[i % 4] = s[i % 4].add(*v);
    }
    s[0].add(s[1]).add(s[2].add(s[3]))
}

/// Phase `r` (mod the stride S) of the band's window coefficients and the rotation of window order against
/// ring order, for the window starting at slot q (`Band::gather_fixed`).
#[inline(always)]
fn phase<const S: usize>(q: usize, s: &BandShape) -> (usize, usize) {
    let mut b = q + s.offset;
    if b >= N {
        b -= N;
    }
    (b % S, b / S)
}

/// The M window coefficients of a band in ring order, `band[r + S·i] + band[N + r + S·i]`.
#[inline(always)]
fn read<const M: usize, const S: usize>(band: &[Lanes], r: usize) -> [Lanes; M] {
    let span = S * (M - 1) + 1;
    let (Some(f), Some(s)) = (band.get(r..r + span), band.get(N + r..N + r + span)) else {
        return [Lanes::splat(0.0); M];
    };
    std::array::from_fn(|i| f[S * i].add(s[S * i]))
}

/// `Σ w · v` over the form's terms on a band (window index k at ring index `(rot + k) mod M`), a left fold
/// from the empty sum (`Read::dot`).
#[inline(always)]
fn dot<const M: usize>(v: &[Lanes; M], rot: usize, s: &BandShape) -> Lanes {
    let mut sum = Lanes::splat(empty_sum());
    for (&k, &w) in s.idx.iter().zip(&s.w).take(s.terms) {
        sum = sum.add(Lanes::splat(w).mul(v[(rot + k) & (M - 1)]));
    }
    sum
}

/// `Σ w · shrink(v, λ)` (`Read::dot_shrunk`).
#[inline(always)]
fn dot_shrunk<const M: usize, const SOFT: bool>(v: &[Lanes; M], rot: usize, s: &BandShape, lambda: Lanes) -> Lanes {
    let mut sum = Lanes::splat(empty_sum());
    for (&k, &w) in s.idx.iter().zip(&s.w).take(s.terms) {
        sum = sum.add(Lanes::splat(w).mul(v[(rot + k) & (M - 1)].shrink::<SOFT>(lambda)));
    }
    sum
}
