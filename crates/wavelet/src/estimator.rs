//! Sliding-window wavelet estimator for one time series (the multipath estimate of de Souza, Monico &
//! Pagamisse 2009, and a causal variant).
//!
//! At each new sample k the estimator takes a window of τ samples, decomposes it ([`crate::Dwt`]), applies the
//! threshold rule (hard universal threshold on the finest details in the paper), reconstructs, and returns the
//! reconstruction at the window's newest position:
//!
//! * [`EstimatorMode::Paper`]: window `k−τ+1 … k`; the estimate for k is the reconstruction at k. The estimate
//!   therefore contains part of sample k's own noise (METHOD-NOTES §1.4: at τ = 4 under periodisation it is
//!   exactly `(x[k−1] + x[k])/2`).
//! * [`EstimatorMode::Causal`]: window `k−τ … k−1`; the estimate for k is a one-step extrapolation of that
//!   reconstruction ([`Extrapolation`]), so a correction built from it does not consume the residual of k.
//!
//! Steady-state updates do not allocate: the window ring buffer, the DWT plan and all scratch space are
//! allocated in [`SlidingEstimator::new`] (checked by `tests/no_alloc.rs` with a counting allocator).
//!
//! ## Cost of one update
//!
//! The result is that of "forward DWT of the window, thresholds, inverse DWT, newest sample", but computed as:
//!
//! * forward, periodisation with `2^L | τ` (the default configuration), [`FastPath::RankOne`]: `Rank1Dwt`
//!   (private module `rank1_dwt`) keeps each detail band and the level-L approximation of the circular
//!   undecimated transform of the window's ring; a new sample changes them by `(x_new − x_old) · G_j`, one
//!   contiguous multiply-add slice per band (202 multiply-adds at rbio3.5, τ = 64, 4 levels), and the window's
//!   coefficients are read on a stride-2^j grid (one phase of the band, so without a wrap). The bands are recomputed exactly every 4 τ updates and after a
//!   reset. The medians come from one counting pass around the last median of the same level and phase and a
//!   short scan (`PivotMedian`, private module `pivot_median`; exact order statistics of the values);
//! * forward, periodisation with an even τ otherwise, or any even τ with [`SlidingEstimator::new_exact`]
//!   ([`FastPath::Circular`]): `CircularDwt` (private module `circular_dwt`) keeps
//!   each level's coefficients per phase `s mod 2^j` of the window start; the window `2^j` samples later shares
//!   every coefficient whose inputs miss the new samples (shifted by one), so only the others are recomputed,
//!   two or four neighbouring outputs per packed dot product (rbio3.5, τ = 64, 4 levels: 25 of 60 detail and 12
//!   of 60 approximation coefficients, ≈ 350 multiply-adds); the terms and their order are those of
//!   [`Dwt::forward`], so the coefficients are bit-identical to it (tested over 100 000 windows);
//! * forward, other modes: [`SlidingDwt`] reads every coefficient whose inputs lie inside the window from
//!   undecimated streams extended by one value per band and level per sample, and computes from the window only
//!   the few near its edges, over an extension built by a precomputed gather; bit-identical as well;
//! * thresholds, rank-1 path: a level's λ is needed exactly only if some coefficient the newest-sample form reads
//!   survives it; where the largest of them, M, lies below any λ the band's median can give (one counting
//!   pass: at most ⌊(n − 1)/2⌋ values of |d| below the median floor t of M, private module `lambda_bound`), λ
//!   is given as +∞ (the same +0.0 terms, so the same bits) and its exact value is left pending for
//!   [`SlidingEstimator::last_summary`] and [`SlidingEstimator::last_reconstruction`], which compute it from the
//!   kept bands; otherwise, and for bands of at most 8 values, the median as above (`PivotMedian`). The
//!   summary's zeroed count is computed on demand as well;
//! * thresholds, exact paths: the MAD median of each level from `RunningMad` (private module `running_mad`): the shared
//!   detail coefficients are kept sorted per phase (one replacement per window), the few others are sorted
//!   apart, and the middle ranks of the union are found by bisection; the thresholds are then applied only to
//!   the coefficients the inverse form reads (and counted on the finest band for the summary); the full band is
//!   thresholded only when [`SlidingEstimator::last_reconstruction`] asks for it;
//! * inverse: only the newest sample (or the linear extrapolation), a fixed sparse linear form of the
//!   thresholded coefficients ([`PointSynthesis`], 20 terms in that configuration) instead of the full inverse.
//!
//! [`SlidingEstimator::push_full_inverse`] keeps the full computation; `tests/fast_estimate.rs` checks:
//!
//! * exact paths ([`FastPath::Circular`], [`FastPath::Streams`]): estimates within 1e-12 × (1 + max|x|) of the
//!   full computation for every wavelet, boundary mode, window mode, rule, τ ∈ {4 … 64} and depth (observed:
//!   ≤ 4.6e-14), threshold summaries bit for bit;
//! * the rank-1 path ([`FastPath::RankOne`]) is exact to rounding, not bit-identical. Its contract: the
//!   estimate within 1e-12 × (1 + max|x|) of the full computation; σ and λ of the summary within 1e-12
//!   relative plus the coefficients' own rounding floor 1e-13 × (1 + max|x|) (which matters only when a
//!   window's offset dwarfs its variations: at 1e3 ± 1e-3, σ differs by ≈ 2e-9 relative, 2e-12 absolute);
//!   the zeroed count exact — except in windows where some thresholded coefficient of the full computation lies
//!   within 1e-9 × (1 + max|x|) of its λ, where rounding may put it on the other side (a hard rule's estimate
//!   jumps there; either rule's count may differ). Observed over all wavelets, τ ∈ {4 … 64} and depths with
//!   `2^L | τ` (3 300 configurations, 40 700 estimates): estimate ≤ 1.3e-15 × (1 + max|x|), σ and λ ≤ 1.2e-14
//!   relative, no window near a threshold; over 100 000 updates of values ≈ 1234.5 varying by
//!   ≈ 1e-3 (pseudorange-like, with gaps), default configuration, soft and hard, paper and causal: estimate
//!   ≤ 3.5e-15 × (1 + max|x|), σ 2.2e-9 relative (2e-12 absolute, under the floor), no drift, 811 of
//!   ≈ 99 750 windows within the 1e-9 margin (skipped).
//!
//! Instructions per update (valgrind callgrind: total of `examples/push_count.rs` with 10 000 updates minus
//! that with 0, divided by 10 000, so ≈ 100 instructions of the example's own sample generation included;
//! "full" = the full forward + inverse of commit 13235af, "streams" = commit 3c33ed9 (streams, point form,
//! selection medians), "incremental" = commit ad3e6c3 (incremental medians, lazy thresholds, gathered
//! extension), "now" = circular per-phase forward under periodisation, medians by bisection — the exact path,
//! [`SlidingEstimator::new_exact`]; "rank-1" = [`FastPath::RankOne`], the default of [`SlidingEstimator::new`]
//! where `2^L | τ`, on a CPU with AVX2 — the update loops are compiled for it when detected; with SSE2 only
//! the 2-lane loops cost ≈ 400 more at τ = 64; "—": 2^L does not divide τ, the exact path is used):
//!
//! | configuration                                                  | τ = 4  | 8      | 16     | 32     | 64     |
//! |----------------------------------------------------------------|--------|--------|--------|--------|--------|
//! | default (rbio3.5, 4 levels, periodization, level-dep. soft), full | 5 566 | 7 841 | 12 754 | 22 227 | 39 327 |
//! | same, streams                                                  | 4 337  | 5 223  | 6 791  | 9 302  | 12 556 |
//! | same, incremental                                              | 3 709  | 4 432  | 5 694  | 7 336  | 9 408  |
//! | same, now                                                      | 3 677  | 3 687  | 4 103  | 4 750  | 5 571  |
//! | same, rank-1 (commit 37d819e)                                  | —      | —      | 2 224  | 2 855  | 3 885  |
//! | same, rank-1 (commit fb6e953)                                  | —      | —      | 2 199  | 2 631  | 3 208  |
//! | same, rank-1 now (certified thresholds)                        | —      | —      | 2 139  | 2 710  | 3 207  |
//! | paper rule (bior3.5, 1 level, periodization, hard), full       | 2 304  | 3 831  | 6 533  | 11 274 | 19 962 |
//! | same, streams                                                  | 1 719  | 2 333  | 3 027  | 3 976  | 5 034  |
//! | same, incremental                                              | 1 501  | 2 131  | 2 526  | 2 903  | 3 518  |
//! | same, now                                                      | 1 170  | 1 451  | 1 770  | 1 811  | 1 920  |
//! | same, rank-1 (commit 37d819e)                                  | 992    | 1 099  | 1 349  | 1 513  | 1 955  |
//! | same, rank-1 (commit fb6e953)                                  | 1 090  | 1 044  | 1 129  | 1 335  | 1 507  |
//! | same, rank-1 now (certified thresholds)                        | —      | —      | 1 016  | 1 410  | 1 547  |
//! | default but symmetric boundary, full                           | 21 627 | 23 028 | 28 645 | 35 338 | 47 971 |
//! | same, streams                                                  | 14 663 | 15 219 | 18 718 | 21 254 | 24 417 |
//! | same, incremental                                              | 8 022  | 8 392  | 9 655  | 11 385 | 13 599 |
//! | same, now                                                      | 7 258  | 7 545  | 8 662  | 10 171 | 12 003 |
//!
//! The causal/hold form costs the same as the paper form (± 20 instructions).
//!
//! Wall time, not instructions, was the rank-1 path's problem at commit 37d819e (≈ 0.12 ns per instruction
//! against ≈ 0.08 elsewhere): ≈ 90 mispredicted branches per update at the default configuration, τ = 64
//! (callgrind `--branch-sim=yes`), 53 of them in the medians' scan (a branch per value and side of the pivot),
//! the others in the insertion sorts of the short bands, the soft thresholds and the wrapped strided reads.
//! Now ≈ 31: the medians count and collect their candidates through fixed min/max networks (private module
//! `pivot_median`; 4 and 8 values by AVX2 sorting networks), [`crate::shrink_value`] and the zero count mask
//! instead of branching, the bands are read one phase at a time (no wrap; stride 2 from contiguous AVX2
//! loads), and [`SlidingEstimator::push`] runs a build of itself compiled for AVX2 when detected, so these
//! helpers inline into one body (no fused multiply-add is formed, so the bits stay those of the baseline
//! build). The estimates are the same bits as at commit 37d819e (same terms, same order). Time per update
//! (`examples/push_count.rs`, 3 000 000 updates, user time, best of 4, both builds side by side on the same
//! loaded machine, ≈ 20 ns of sample generation included), 37d819e → now: default τ = 16 173 → 123 ns,
//! τ = 32 403 → 157 ns, τ = 64 447 → 217 ns; paper rule τ = 16 157 → 60 ns, τ = 32 183 → 133 ns, τ = 64 170 →
//! 157 ns. Criterion (`cargo bench -p rtkwave-wavelet --bench wavelet -- default-Paper`, same session, noisy
//! VM): `default-Paper/rbio3.5/periodization/64` 37d819e → now, three side-by-side runs: 545 → 281, 490 → 252,
//! 446 → 290 ns; 201–205 ns in the quietest runs (τ = 16: 174–186 → 143–153 ns, τ = 32: 250–374 → 155–216 ns;
//! paper rule τ = 64: 147–202 → 87 ns).
//! What remains at τ = 64 (of ≈ 3 210): the rank-1 updates ≈ 400, the band reads ≈ 400, the medians ≈ 700,
//! the newest-sample form ≈ 450, the exact recomputation ≈ 75 amortised, thresholds, summary and call overhead
//! the rest. (Exact path, of ≈ 5 570: forward ≈ 47 %, medians ≈ 30 %, newest-sample form ≈ 9 %.)
//!
//! The synthetic series of `examples/push_count.rs` (a sine plus a period-13 pattern, no noise) is the worst
//! case of the certified thresholds: its read coefficients mostly exceed λ, so the count is paid on top of the
//! median (the "now (certified thresholds)" rows). On the series the engine feeds (the UPC L1+L2 WAV run:
//! 89 132 estimates of ≈ 25 double-difference series at a time, 28 estimators, recorded and replayed through
//! the default configuration) the certificate holds for 82 % of the level-1 and 91 % of the level-2
//! thresholds, and an update costs
//! ≈ 2 920 instructions against ≈ 3 195 at commit fb6e953 (the same estimates, bit for bit; ≈ 100 of each
//! figure are the replay's own construction of the estimators); in the engine itself (callgrind of `rtkwave
//! solve`, 90 900 pushes) `push` went from 274.9 M to 250.1 M instructions, ≈ 3 020 → 2 750 per push. There, of the ≈ 2 800 of `push` itself: the
//! rank-1 updates ≈ 440 (memory-bound: ≈ 24 % of its time), the band reads ≈ 350 (the strided ones of levels ≥ 2
//! ≈ 250), the newest-sample form ≈ 320, the counting passes ≈ 160, the exact medians of levels 3 and 4 and
//! of the uncertified levels ≈ 340, the recomputation ≈ 75. Tried and dropped (no gain in instructions): the
//! bands held twice so that the form reads window-order slices; the form's terms computed over contiguous arcs
//! of the band and summed in the form's order (arcs of 2–6 terms are too short to vectorise); certifying the
//! 4- and 8-value bands too (their sorting networks are cheaper than the certificate); a four-fold unrolled
//! strided band read.
//!
//! ### The default configuration, specialised
//!
//! Where the configuration has the default's shape (rbio3.5, τ = 64, 4 levels, periodization,
//! level-dependent MAD thresholds, paper or causal/hold window; [`SlidingEstimator::is_specialised`]),
//! [`SlidingEstimator::push`] runs code specialised to it, chosen at construction (private module
//! `default_form`, and `Rank1Dwt::push_fixed` / `forward_fixed`): rank-1 updates of fixed lengths (12, 28, 56,
//! 64, 48) and band reads of fixed strides, unrolled; the form's 20 read coefficients by fixed indices with
//! the rotation's wrap as a mask; a certified level adds its precomputed sum of `w · (+0.0)` instead of its
//! terms; levels 3 and 4 straight to their sorting networks; the form's sums as unrolled left folds. The same
//! floating-point operations in the same order, so the same bits as the generic rank-1 path
//! ([`SlidingEstimator::new_unspecialised`]; `tests/default_specialised.rs` compares both over long random
//! and pseudorange-like series with gaps, resets and steps, summaries and reconstructions included; the UPC
//! outputs are byte-identical). On the engine's series (replay of the UPC L1+L2 WAV run's 89 132 estimates,
//! `examples/replay.rs`): `push` 249.3 M → 137.2 M instructions, ≈ 2 743 → 1 510 per call (1 547 before the
//! recomputation's AVX2 build); in the engine itself (callgrind of `rtkwave solve`, 90 896 pushes, commit
//! 76cc37a) 250.1 M → 140.6 M, ≈ 69.5 k → 39.1 k per epoch (≈ 38.1 k with the AVX2 recomputation).
//! Of the ≈ 1 510 left: the rank-1 updates ≈ 240, the band reads ≈ 190, the form's reads ≈ 90, the medians
//! (uncertified levels 1–2, sorting networks of 3–4) ≈ 150, the counting passes ≈ 60, the exact
//! recomputation ≈ 35, call and state bookkeeping the rest. Tried and dropped: level 1 read by contiguous
//! 8-value loads with the odd sums dropped (LLVM's code for it costs more than the strided loop).

use crate::circular_dwt::CircularDwt;
use crate::default_form::DefaultForm;
use crate::error::WaveletError;
use crate::lambda_bound::{median_floor, median_per_lambda};
use crate::mode::Mode;
use crate::multilevel::Dwt;
use crate::pivot_median::median_at_least;
use crate::pivot_median::PivotMedian;
use crate::point_synthesis::PointSynthesis;
use crate::rank1_dwt::Rank1Dwt;
use crate::running_mad::RunningMad;
use crate::sliding_dwt::SlidingDwt;
use crate::threshold::{
    apply_lambdas, highpass_gains, level_lambdas, level_lambdas_by, median_abs, shrink, universal_threshold,
    zeroed_count, NoiseSigma, ShrinkSummary, ThresholdKind, ThresholdRule, ThresholdScope, MAD_NORMAL_CONSTANT,
};
use crate::wavelet::Wavelet;

/// Smallest window accepted: two finest coefficients for a median and a second level (METHOD-NOTES §1.4).
pub const MIN_WINDOW: usize = 4;

/// Which samples the window holds when the estimate for sample k is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EstimatorMode {
    /// Window `k−τ+1 … k` (the paper's).
    Paper,
    /// Window `k−τ … k−1` plus one-step extrapolation.
    Causal,
}

/// One-step extrapolation of the denoised window in [`EstimatorMode::Causal`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Extrapolation {
    /// `ŷ[k] = ŷ[k−1]` (zero-order hold).
    Hold,
    /// `ŷ[k] = 2 ŷ[k−1] − ŷ[k−2]` (linear, from the last two reconstructed samples).
    Linear,
}

/// How [`SlidingEstimator::push`] computes the forward transform and the medians (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FastPath {
    /// Periodisation with `2^L | τ`: rank-1 updates of the circular undecimated transform, medians by
    /// selection; exact to rounding (the contract in the module docs). The default where it applies.
    RankOne,
    /// Periodisation with an even τ: coefficients kept per phase and recomputed where new samples reach;
    /// bit-identical to [`Dwt::forward`]. The default for even τ not divisible by `2^L`, and what
    /// [`SlidingEstimator::new_exact`] gives under periodisation.
    Circular,
    /// Every other configuration: undecimated streams plus window edges ([`SlidingDwt`]); bit-identical.
    Streams,
}

/// Configuration of a [`SlidingEstimator`].
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatorConfig {
    /// Window length τ (≥ [`MIN_WINDOW`]).
    pub window: usize,
    /// Filter bank.
    pub wavelet: Wavelet,
    /// Decomposition levels (≥ 1).
    pub levels: usize,
    /// Boundary mode.
    pub mode: Mode,
    /// Threshold rule.
    pub rule: ThresholdRule,
    /// Paper or causal window.
    pub estimator_mode: EstimatorMode,
    /// Extrapolation used by the causal mode.
    pub extrapolation: Extrapolation,
}

impl EstimatorConfig {
    /// The paper's configuration: one level, periodisation, hard universal threshold with MAD σ on the finest
    /// details, window `k−τ+1 … k`.
    pub fn paper(wavelet: Wavelet, window: usize) -> Self {
        EstimatorConfig {
            window,
            wavelet,
            levels: 1,
            mode: Mode::Periodization,
            rule: ThresholdRule::PAPER,
            estimator_mode: EstimatorMode::Paper,
            extrapolation: Extrapolation::Hold,
        }
    }
}

/// Sliding-window wavelet estimator for one series. Call [`SlidingEstimator::push`] once per sample and
/// [`SlidingEstimator::reset`] on a gap (cycle slip, missing epoch).
#[derive(Debug, Clone)]
pub struct SlidingEstimator {
    window: usize,
    estimator_mode: EstimatorMode,
    extrapolation: Extrapolation,
    rule: ThresholdRule,
    /// Ring buffer of 2τ samples, each written at `p` and `p + τ`, so that the window (oldest to newest) is
    /// always the contiguous slice `ring[head..head + τ]`.
    ring: Vec<f64>,
    /// Next write position in `0..τ`; when the window is full, also the position of its oldest sample.
    head: usize,
    filled: usize,
    /// The sample the last [`SlidingEstimator::store`] overwrote (in causal mode, the oldest of the last
    /// estimate's window).
    evicted: f64,
    /// Forward transform and MAD medians of the fast path.
    fast: Fast,
    /// The estimate as a linear form of the thresholded coefficients (see [`PointSynthesis`]).
    point: PointSynthesis,
    /// Full reconstruction of the last window, computed on demand by [`SlidingEstimator::last_reconstruction`].
    recon: Vec<f64>,
    recon_valid: bool,
    /// Threshold of each detail level for the last window (`None`: kept), and whether the plan's coefficients
    /// have been thresholded with them (the fast path thresholds only the coefficients it reads).
    lambdas: Vec<Option<f64>>,
    shrunk: bool,
    /// Whether `plan` holds the coefficients of the last window (the circular fast path keeps its own).
    plan_current: bool,
    scratch: Vec<f64>,
    gains: Vec<f64>,
    /// `√(2 ln τ)`, the universal threshold per unit σ ([`universal_threshold`]`(1, τ)`).
    factor: f64,
    /// `0.6745 / factor` (`lambda_bound::median_per_lambda`).
    median_per_lambda: f64,
    plan: Dwt,
    last: Option<ShrinkSummary>,
    /// Rank-1 path: the levels (bit L − 1 for level L) whose λ the last estimate did not need exactly
    /// (`lambda_bound`: it zeroes every coefficient read whatever its value); `lambdas` holds +∞ there until
    /// [`SlidingEstimator::last_reconstruction`] computes them.
    pending: u64,
    /// Rank-1 path: `last` holds only the count of the finest level; [`SlidingEstimator::last_summary`]
    /// computes the zeroed count (and σ, λ of the finest level if pending) from the kept band.
    summary_lazy: bool,
    /// Whether the CPU has AVX2 ([`SlidingEstimator::push`] then runs a build of itself for it).
    #[cfg(target_arch = "x86_64")]
    avx2: bool,
    /// Whether [`SlidingEstimator::push`] runs the code specialised to the default configuration
    /// (`default_form`; the rank-1 path with `form` set).
    specialised: bool,
}

/// The forward transform and medians of [`SlidingEstimator::push`].
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
enum Fast {
    /// Periodisation with an even window: coefficients kept per phase ([`CircularDwt`]), medians kept
    /// incrementally ([`RunningMad`]).
    Circular { circ: CircularDwt, mad: RunningMad },
    /// Every other configuration: undecimated streams plus window edges ([`SlidingDwt`]), medians kept
    /// incrementally ([`RunningMad`]).
    Streams { sliding: SlidingDwt, mad: RunningMad },
    /// Periodisation with `2^L | τ`: rank-1 updated bands ([`Rank1Dwt`]), medians around the last ones
    /// ([`PivotMedian`]).
    Rank1 { r1: Rank1Dwt, medians: PivotMedian, form: Option<DefaultForm> },
}

impl SlidingEstimator {
    /// Build the estimator and allocate everything it will need. Under periodisation with `2^L | τ` (the
    /// default configuration) the fast path is [`FastPath::RankOne`], exact to rounding; see
    /// [`SlidingEstimator::new_exact`] for the bit-identical one.
    pub fn new(config: EstimatorConfig) -> Result<Self, WaveletError> {
        Self::build(config, true)
    }

    /// As [`SlidingEstimator::new`], but with a fast path whose coefficients, thresholds and summaries are
    /// bit-identical to the full computation ([`FastPath::Circular`] or [`FastPath::Streams`], never
    /// [`FastPath::RankOne`]).
    pub fn new_exact(config: EstimatorConfig) -> Result<Self, WaveletError> {
        Self::build(config, false)
    }

    /// As [`SlidingEstimator::new`], but never with the code specialised to the default configuration
    /// (`default_form`): the generic rank-1 path the specialised one is tested against (same bits).
    #[doc(hidden)]
    pub fn new_unspecialised(config: EstimatorConfig) -> Result<Self, WaveletError> {
        let mut e = Self::build(config, true)?;
        if let Fast::Rank1 { form, .. } = &mut e.fast {
            *form = None;
        }
        e.specialised = false;
        Ok(e)
    }

    /// Whether [`SlidingEstimator::push`] runs the code specialised to the default configuration (rbio3.5,
    /// τ = 64, 4 levels, periodization, level-dependent MAD thresholds; the same bits as the generic path).
    pub fn is_specialised(&self) -> bool {
        self.specialised
    }

    /// The parts of the specialised path (`None` unless [`SlidingEstimator::is_specialised`]), for
    /// [`crate::SeriesBank`]: the rank-1 transform, the form, the window mode, the threshold kind and `√(2 ln τ)`.
    pub(crate) fn specialised_parts(&self) -> Option<(&Rank1Dwt, &DefaultForm, EstimatorMode, ThresholdKind, f64)> {
        match &self.fast {
            Fast::Rank1 { r1, form: Some(form), .. } if self.specialised => {
                Some((r1, form, self.estimator_mode, self.rule.kind, self.factor))
            }
            _ => None,
        }
    }

    /// The fast path [`SlidingEstimator::push`] uses.
    pub fn fast_path(&self) -> FastPath {
        match self.fast {
            Fast::Circular { .. } => FastPath::Circular,
            Fast::Streams { .. } => FastPath::Streams,
            Fast::Rank1 { .. } => FastPath::RankOne,
        }
    }

    fn build(config: EstimatorConfig, rank_one: bool) -> Result<Self, WaveletError> {
        if config.window < MIN_WINDOW {
            return Err(WaveletError::WindowTooShort { window: config.window, min: MIN_WINDOW });
        }
        config.rule.validate()?;
        let gains = highpass_gains(config.wavelet.dec_lo(), config.wavelet.dec_hi(), config.levels.min(32));
        let plan = Dwt::new(config.wavelet, config.mode, config.window, config.levels)?;
        let longest = (1..=plan.levels()).filter_map(|l| plan.detail(l)).map(<[f64]>::len).max().unwrap_or(0);
        let newest = config.window - 1;
        let form: &[(usize, f64)] = match (config.estimator_mode, config.extrapolation) {
            (EstimatorMode::Causal, Extrapolation::Linear) => &[(newest, 2.0), (newest - 1, -1.0)],
            _ => &[(newest, 1.0)],
        };
        let point = PointSynthesis::new(&plan, form);
        let mad_levels = match (config.rule.sigma, config.rule.scope) {
            (NoiseSigma::Known(_), _) => 0,
            (NoiseSigma::Mad, ThresholdScope::LevelDependent) => plan.levels(),
            (NoiseSigma::Mad, _) => 1,
        };
        let lens: Vec<usize> = (1..=mad_levels).map(|l| plan.detail(l).map_or(0, <[f64]>::len)).collect();
        let rank1 = if rank_one { Rank1Dwt::new(&plan) } else { None };
        let fast = match (rank1, CircularDwt::new(&plan)) {
            (Some(mut r1), _) => {
                // the point form reads few of a long approximation band (one level: ≈ F/2 of τ/2)
                let ks: Vec<usize> = point.approx_indices().collect();
                if 4 * ks.len() < plan.approx().len() {
                    r1.approx_only(ks);
                }
                // the default configuration's shape: the specialised form (`default_form`)
                let level_dependent = config.rule.sigma == NoiseSigma::Mad
                    && config.rule.scope == ThresholdScope::LevelDependent
                    && plan.levels() == 4;
                let form = if level_dependent { DefaultForm::new(&r1, &point) } else { None };
                Fast::Rank1 { r1, medians: PivotMedian::new(mad_levels, longest), form }
            }
            (None, Some(circ)) => {
                let interiors: Vec<_> = (1..=mad_levels).map(|l| circ.detail_interior(l)).collect();
                Fast::Circular { circ, mad: RunningMad::new(&interiors, &lens) }
            }
            (None, None) => {
                let sliding = SlidingDwt::new(&plan);
                let interiors: Vec<_> = (1..=mad_levels).map(|l| sliding.detail_interior(l)).collect();
                Fast::Streams { sliding, mad: RunningMad::new(&interiors, &lens) }
            }
        };
        let specialised = matches!(fast, Fast::Rank1 { form: Some(_), .. });
        Ok(SlidingEstimator {
            specialised,
            window: config.window,
            estimator_mode: config.estimator_mode,
            extrapolation: config.extrapolation,
            rule: config.rule,
            ring: vec![0.0; 2 * config.window],
            head: 0,
            filled: 0,
            evicted: 0.0,
            fast,
            point,
            recon: vec![0.0; config.window],
            recon_valid: false,
            lambdas: vec![None; plan.levels()],
            shrunk: true,
            plan_current: true,
            scratch: vec![0.0; longest],
            gains,
            factor: universal_threshold(1.0, config.window),
            median_per_lambda: median_per_lambda(universal_threshold(1.0, config.window)),
            plan,
            last: None,
            pending: 0,
            summary_lazy: false,
            #[cfg(target_arch = "x86_64")]
            avx2: std::arch::is_x86_feature_detected!("avx2"),
        })
    }

    /// Window length τ.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Samples currently held (at most τ).
    pub fn filled(&self) -> usize {
        self.filled
    }

    /// Forget every sample (call on a gap or cycle slip); the next estimate comes after a full window again.
    pub fn reset(&mut self) {
        self.head = 0;
        self.filled = 0;
        self.last = None;
        self.recon_valid = false;
        match &mut self.fast {
            Fast::Circular { circ, mad } => {
                circ.reset();
                mad.reset();
            }
            Fast::Streams { mad, .. } => mad.reset(),
            Fast::Rank1 { r1, .. } => r1.reset(),
        }
    }

    /// Add the sample of epoch k and return the estimate for epoch k, once enough samples are held
    /// (τ in paper mode, τ previous ones in causal mode). A non-finite sample is treated as a gap: the
    /// estimator resets and returns `None`.
    ///
    /// Cost: one forward DWT of the window, the threshold rule, and only the newest sample of the inverse
    /// (a sparse dot product with the [`PointSynthesis`] weights) instead of the whole inverse.
    pub fn push(&mut self, sample: f64) -> Option<f64> {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU supports AVX2 (checked in `new`).
            return unsafe { self.push_avx2(sample) };
        }
        if self.specialised {
            return self.push_with::<true>(sample, Self::estimate_point_fixed);
        }
        self.push_with::<false>(sample, Self::estimate_point)
    }

    /// [`SlidingEstimator::push`] compiled for AVX2, so that the helpers (band reads, medians, point form)
    /// inline into one body and the plain loops get four lanes. No fused multiply-add is formed (Rust does
    /// not contract `a * b + c`), so the bits are those of the baseline build.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn push_avx2(&mut self, sample: f64) -> Option<f64> {
        if self.specialised {
            return self.push_with::<true>(sample, Self::estimate_point_fixed);
        }
        self.push_with::<false>(sample, Self::estimate_point)
    }

    /// [`SlidingEstimator::push`] computed the long way: [`Dwt::forward`] of the whole window, the threshold rule,
    /// the whole inverse DWT and the sample (or extrapolation) taken from it. The reference the fast path is
    /// tested against (`tests/fast_estimate.rs`).
    #[doc(hidden)]
    pub fn push_full_inverse(&mut self, sample: f64) -> Option<f64> {
        self.push_with::<false>(sample, Self::estimate_full)
    }

    #[inline(always)]
    fn push_with<const FIXED: bool>(&mut self, sample: f64, estimate: fn(&mut Self) -> Option<f64>) -> Option<f64> {
        if !sample.is_finite() {
            self.reset();
            return None;
        }
        match self.estimator_mode {
            EstimatorMode::Paper => {
                self.store::<FIXED>(sample);
                if self.filled < self.window {
                    return None;
                }
                estimate(self)
            }
            EstimatorMode::Causal => {
                let e = if self.filled == self.window { estimate(self) } else { None };
                self.store::<FIXED>(sample);
                e
            }
        }
    }

    /// Threshold statistics of the most recent estimate.
    ///
    /// On the rank-1 path the zeroed count, and σ and λ of the finest level when the estimate did not need
    /// them (`lambda_bound`), are computed here from the kept coefficients of that window (allocation-free
    /// for bands of up to 512 coefficients), the same values as an eager computation.
    pub fn last_summary(&self) -> Option<ShrinkSummary> {
        let s = self.last?;
        let Fast::Rank1 { r1, .. } = &self.fast else { return Some(s) };
        if !self.summary_lazy {
            return Some(s);
        }
        let finest = r1.detail(1);
        let (sigma_finest, lambda_finest) = if self.pending & 1 != 0 {
            let sigma = median_abs_of(finest) / MAD_NORMAL_CONSTANT;
            (sigma, sigma * self.factor)
        } else {
            (s.sigma_finest, s.lambda_finest)
        };
        let zeroed_finest = match self.lambdas.first().copied().flatten() {
            Some(_) => zeroed_count(finest, lambda_finest, self.rule.kind),
            None => finest.iter().filter(|v| **v == 0.0).count(),
        };
        Some(ShrinkSummary { sigma_finest, lambda_finest, zeroed_finest, ..s })
    }

    /// Rank-1 path: compute the thresholds the last estimate left pending (exact medians of the kept bands).
    fn resolve_pending(&mut self) {
        if self.pending == 0 {
            return;
        }
        if let Fast::Rank1 { r1, .. } = &self.fast {
            let scratch = &mut self.scratch;
            let (sigma_finest, lambda_finest) = level_lambdas_by(
                self.window,
                self.factor,
                self.plan.levels(),
                &self.rule,
                &self.gains,
                |level| median_abs(r1.detail(level), scratch),
                &mut self.lambdas,
            );
            if let Some(s) = self.last.as_mut() {
                (s.sigma_finest, s.lambda_finest) = (sigma_finest, lambda_finest);
            }
        }
        self.pending = 0;
    }

    /// Denoised reconstruction of the most recent window, oldest to newest (valid after an estimate; all zeros
    /// before the first one). The estimate itself needs only one sample of it, so the full inverse DWT is run
    /// here, on demand, from the thresholded coefficients of that window.
    pub fn last_reconstruction(&mut self) -> &[f64] {
        if !self.recon_valid && self.last.is_some() {
            if !self.plan_current && self.estimator_mode == EstimatorMode::Causal {
                // The estimate's window is the one before the newest sample, which the fast path's state has moved
                // past: decompose it again ([`Dwt::forward`], the coefficients the circular path has bit for bit,
                // the rank-1 path to rounding) with its thresholds.
                // its oldest sample was overwritten by the newest one (`evicted`), the others follow in the ring
                let start = if self.head == 0 { self.window - 1 } else { self.head - 1 };
                if let (Some(rest), Some((first, others))) =
                    (self.ring.get(start + 1..start + self.window), self.recon.split_first_mut())
                {
                    *first = self.evicted;
                    others.copy_from_slice(rest);
                }
                // Lengths match by construction.
                let _ = self.plan.forward(&self.recon);
                let scratch = &mut self.scratch;
                level_lambdas(&self.plan, &self.rule, &self.gains, |_, d| median_abs(d, scratch), &mut self.lambdas);
                self.pending = 0;
                self.plan_current = true;
                self.shrunk = false;
            }
            if !self.plan_current {
                match &self.fast {
                    Fast::Circular { circ, .. } => circ.write_to(&mut self.plan),
                    Fast::Rank1 { r1, .. } => r1.write_to(&mut self.plan),
                    Fast::Streams { .. } => {}
                }
                self.plan_current = true;
            }
            if !self.shrunk {
                self.resolve_pending();
                apply_lambdas(&mut self.plan, &self.lambdas, self.rule.kind);
                self.shrunk = true;
            }
            // Lengths match by construction.
            let _ = self.plan.inverse(&mut self.recon);
            self.recon_valid = true;
        }
        &self.recon
    }

    #[inline(always)]
    fn store<const FIXED: bool>(&mut self, sample: f64) {
        self.evicted = self.ring[self.head];
        self.ring[self.head] = sample;
        self.ring[self.head + self.window] = sample;
        match &mut self.fast {
            Fast::Circular { circ, .. } => circ.push(sample),
            Fast::Streams { sliding, .. } => sliding.push(sample),
            Fast::Rank1 { r1, .. } if FIXED => r1.push_fixed(sample),
            Fast::Rank1 { r1, .. } => r1.push(sample),
        }
        self.head += 1;
        if self.head == self.window {
            self.head = 0;
        }
        self.filled = (self.filled + 1).min(self.window);
    }

    /// The fast path: the forward DWT from the streams, the thresholds (MAD medians kept incrementally), and
    /// the estimate as a sparse form of the coefficients thresholded on the fly; the plan keeps the
    /// unthresholded coefficients until [`SlidingEstimator::last_reconstruction`] needs them all.
    #[inline(always)]
    fn estimate_point(&mut self) -> Option<f64> {
        let (n, levels, kind) = (self.window, self.plan.levels(), self.rule.kind);
        let (circ, mad) = match &mut self.fast {
            Fast::Circular { circ, mad } => (circ, mad),
            Fast::Rank1 { r1, medians, .. } => {
                r1.forward();
                let start = r1.window_start();
                self.pending = 0;
                let (sigma_finest, lambda_finest) = match self.rule.sigma {
                    NoiseSigma::Mad => {
                        let (last, per_level) = match self.rule.scope {
                            ThresholdScope::Finest => (1, false),
                            ThresholdScope::AllLevels => (levels, false),
                            ThresholdScope::LevelDependent => (levels, true),
                        };
                        let mut at = Rank1Lambdas {
                            r1,
                            medians,
                            point: &self.point,
                            factor: self.factor,
                            median_per_lambda: self.median_per_lambda,
                            kind,
                            start,
                            pending: 0,
                        };
                        let (sigma1, lambda1) = at.lambda(1, if per_level { 1 } else { last });
                        for (li, l) in self.lambdas.iter_mut().enumerate() {
                            let level = li + 1;
                            *l = match level {
                                _ if level > last || level > levels => None,
                                1 => Some(lambda1),
                                _ if per_level => Some(at.lambda(level, level).1),
                                _ => Some(lambda1),
                            };
                        }
                        self.pending = at.pending;
                        (sigma1, lambda1)
                    }
                    NoiseSigma::Known(_) => {
                        level_lambdas_by(n, self.factor, levels, &self.rule, &self.gains, |_| 0.0, &mut self.lambdas)
                    }
                };
                let count_finest = r1.detail(1).len();
                // the zeroed count (and σ, λ if pending) on demand, in `last_summary`
                self.last = Some(ShrinkSummary { sigma_finest, lambda_finest, zeroed_finest: 0, count_finest });
                self.summary_lazy = true;
                self.shrunk = false;
                self.plan_current = false;
                self.recon_valid = false;
                return Some(self.point.evaluate_shrunk_rotated(
                    (r1.approx(), r1.approx_rotation()),
                    |l| (r1.detail(l), r1.detail_rotation(l)),
                    &self.lambdas,
                    kind,
                ));
            }
            Fast::Streams { sliding, mad } => {
                // When full, `head` points at the oldest sample. The lengths match by construction, so this
                // cannot fail.
                let window = &self.ring[self.head..self.head + self.window];
                sliding.forward(window, &mut self.plan).ok()?;
                let start = sliding.window_start();
                let (sigma_finest, lambda_finest) = level_lambdas(
                    &self.plan,
                    &self.rule,
                    &self.gains,
                    |level, d| mad.median_abs(level, d, start),
                    &mut self.lambdas,
                );
                let finest = self.plan.detail(1).unwrap_or(&[]);
                let zeroed_finest = match self.lambdas.first().copied().flatten() {
                    Some(lambda) => zeroed_count(finest, lambda, kind),
                    None => finest.iter().filter(|v| **v == 0.0).count(),
                };
                let count_finest = finest.len();
                self.last = Some(ShrinkSummary { sigma_finest, lambda_finest, zeroed_finest, count_finest });
                self.shrunk = false;
                self.recon_valid = false;
                return Some(self.point.evaluate_shrunk(&self.plan, &self.lambdas, kind));
            }
        };
        circ.forward();
        let start = circ.window_start();
        let (sigma_finest, lambda_finest) = level_lambdas_by(
            n,
            self.factor,
            levels,
            &self.rule,
            &self.gains,
            |level| mad.median_abs(level, circ.detail(level), start),
            &mut self.lambdas,
        );
        let finest = circ.detail(1);
        let zeroed_finest = match self.lambdas.first().copied().flatten() {
            Some(lambda) => zeroed_count(finest, lambda, kind),
            None => finest.iter().filter(|v| **v == 0.0).count(),
        };
        self.last = Some(ShrinkSummary { sigma_finest, lambda_finest, zeroed_finest, count_finest: finest.len() });
        self.shrunk = false;
        self.plan_current = false;
        self.recon_valid = false;
        Some(self.point.evaluate_shrunk_with(circ.approx(), |l| circ.detail(l), &self.lambdas, kind))
    }

    /// [`SlidingEstimator::estimate_point`] specialised to the default configuration (`default_form`; the
    /// rank-1 path with its form set, as chosen in `build`): the same values, bit for bit.
    #[inline(always)]
    fn estimate_point_fixed(&mut self) -> Option<f64> {
        let Fast::Rank1 { r1, medians, form: Some(form) } = &mut self.fast else { return self.estimate_point() };
        r1.forward_fixed();
        let start = r1.window_start();
        let e =
            form.evaluate(r1, medians, self.factor, self.median_per_lambda, self.rule.kind, start, &mut self.lambdas)?;
        self.pending = e.pending;
        let count_finest = r1.detail(1).len();
        self.last = Some(ShrinkSummary {
            sigma_finest: e.sigma_finest,
            lambda_finest: e.lambda_finest,
            zeroed_finest: 0,
            count_finest,
        });
        self.summary_lazy = true;
        self.shrunk = false;
        self.plan_current = false;
        self.recon_valid = false;
        Some(e.estimate)
    }

    /// The reference: [`Dwt::forward`] of the whole window, [`shrink`], the whole inverse.
    fn estimate_full(&mut self) -> Option<f64> {
        let window = &self.ring[self.head..self.head + self.window];
        self.plan.forward(window).ok()?;
        self.plan_current = true;
        self.last = Some(shrink(&mut self.plan, &self.rule, &self.gains, &mut self.scratch));
        self.shrunk = true;
        self.recon_valid = false;
        let linear = self.estimator_mode == EstimatorMode::Causal && self.extrapolation == Extrapolation::Linear;
        let r = self.last_reconstruction();
        let (last, previous) = (r[r.len() - 1], r[r.len() - 2]);
        Some(if linear { 2.0 * last - previous } else { last })
    }
}

/// The thresholds of the rank-1 path from its kept bands (free of closures so that all of it compiles into
/// [`SlidingEstimator::push`]'s AVX2 build).
const CERTIFY_MIN: usize = 8;

struct Rank1Lambdas<'a> {
    r1: &'a Rank1Dwt,
    medians: &'a mut PivotMedian,
    point: &'a PointSynthesis,
    factor: f64,
    median_per_lambda: f64,
    kind: ThresholdKind,
    start: usize,
    /// Bit L − 1: λ of level L left pending (+∞ given).
    pending: u64,
}

impl Rank1Lambdas<'_> {
    /// σ and λ of `level` from its band, or (NaN, +∞) where λ zeroes every coefficient read from levels `level ..=
    /// last` (those it applies to) whatever its value (`lambda_bound`): the same +0.0 terms. Bands of at most 8
    /// values are not tried (their median by a sorting network costs no more than the count).
    #[inline(always)]
    fn lambda(&mut self, level: usize, last: usize) -> (f64, f64) {
        let d = self.r1.detail(level);
        if d.len() > CERTIFY_MIN {
            let mut m: f64 = 0.0;
            for l in level..=last {
                m = m.max(self.point.max_abs_read_rotated(l, (self.r1.detail(l), self.r1.detail_rotation(l))));
            }
            if let Some(t) = median_floor(m, self.median_per_lambda, self.kind) {
                if median_at_least(d, t) {
                    self.pending |= 1 << (level - 1);
                    return (f64::NAN, f64::INFINITY);
                }
            }
        }
        let sigma = self.medians.median_abs(level, d, self.start) / MAD_NORMAL_CONSTANT;
        // λ = σ · √(2 ln τ), as `level_lambdas_by` (τ ≥ 4)
        (sigma, sigma * self.factor)
    }
}

/// `median(|d|)` with a scratch on the stack up to 512 values (allocated beyond).
fn median_abs_of(d: &[f64]) -> f64 {
    let mut scratch = [0.0; 512];
    match scratch.get_mut(..d.len()) {
        Some(s) => median_abs(d, s),
        None => median_abs(d, &mut vec![0.0; d.len()]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_too_short_is_an_error() {
        let w = Wavelet::new("bior3.5").unwrap();
        let e = SlidingEstimator::new(EstimatorConfig::paper(w, 3)).unwrap_err();
        assert_eq!(e, WaveletError::WindowTooShort { window: 3, min: 4 });
    }

    #[test]
    fn tau4_paper_mode_is_mean_of_last_two() {
        let w = Wavelet::new("bior3.5").unwrap();
        let mut est = SlidingEstimator::new(EstimatorConfig::paper(w, 4)).unwrap();
        let x = [0.3, -1.2, 2.5, 0.7, -0.4, 1.9, 3.3, -2.2];
        for (k, &v) in x.iter().enumerate() {
            let e = est.push(v);
            if k < 3 {
                assert_eq!(e, None);
            } else {
                let mean = 0.5 * (x[k - 1] + x[k]);
                assert!((e.unwrap() - mean).abs() < 1e-14, "k={k}");
                let s = est.last_summary().unwrap();
                assert_eq!((s.zeroed_finest, s.count_finest), (2, 2));
            }
        }
    }

    #[test]
    fn causal_mode_uses_only_previous_samples_and_reset_restarts() {
        let w = Wavelet::new("haar").unwrap();
        let mut cfg = EstimatorConfig::paper(w, 4);
        cfg.estimator_mode = EstimatorMode::Causal;
        let mut est = SlidingEstimator::new(cfg).unwrap();
        let x = [1.0, 2.0, 3.0, 5.0, 100.0, 8.0];
        let out: Vec<Option<f64>> = x.iter().map(|&v| est.push(v)).collect();
        assert_eq!(&out[..4], &[None, None, None, None]);
        // Estimate for k = 4 from x[0..4] = [1, 2, 3, 5]: haar periodisation keeps pair means -> last value 4,
        // independent of x[4] = 100.
        assert!((out[4].unwrap() - 4.0).abs() < 1e-14);
        // k = 5 from [2, 3, 5, 100]: mean of the last pair, 52.5.
        assert!((out[5].unwrap() - 52.5).abs() < 1e-12);
        est.reset();
        assert_eq!(est.filled(), 0);
        assert_eq!(est.push(1.0), None);
        assert_eq!(est.push(f64::NAN), None);
        assert_eq!(est.filled(), 0);
    }
}
