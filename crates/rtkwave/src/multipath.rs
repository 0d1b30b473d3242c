//! The WAV strategy's bookkeeping (de Souza, Monico & Pagamisse 2009, §3): one sliding wavelet estimator per
//! DD series, a series per (satellite, frequency, code/phase) against the current reference satellite.
//!
//! Continuity across reference changes: a pair's series is kept as the recent DD residuals `v(r, s)`. When the
//! reference of a frequency changes from r1 to r2, every series of that frequency is re-expressed with
//! `v(r2, s) = v(r1, s) − v(r1, r2)` epoch by epoch (the old reference's own series becomes `−v(r1, r2)`), and
//! its estimator is refilled from the re-expressed history, so the wavelet window does not restart (RTKLIB-style
//! engines lose every series at a reference change). A series restarts after a cycle slip on its satellite
//! (phase only) or a gap of one epoch or more.
//!
//! Batched series: a corrector fed through [`MultipathCorrector::push_deferred`] from its first push on (the
//! engine's `residuals = "fixed"` feed) keeps its estimators in a [`SeriesBank`] when the configuration has the
//! default shape: the residuals of an epoch are staged and pushed together at [`MultipathCorrector::end_epoch`]
//! (or [`MultipathCorrector::flush`]), eight series per vector operation, with the estimates of one
//! [`SlidingEstimator`] per series bit for bit. Other correctors keep one [`SlidingEstimator`] per series.

use std::cell::Cell;
use std::collections::VecDeque;

use crate::config::MultipathConfig;
use rtkwave_core::SatId;
use rtkwave_differencing::{DdEpoch, DdKind, FreqId};
use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, Mode, NoiseSigma, SeriesBank, SlidingEstimator, ThresholdKind,
    ThresholdRule, ThresholdScope, Wavelet, WaveletError,
};

/// Series preallocated by [`MultipathCorrector::new`] (code and phase on two frequencies for 16 satellites),
/// so that a series appearing mid-session allocates nothing; more are allocated on demand.
pub const PREALLOCATED_SERIES: usize = 64;

/// Identity of one DD series: the non-reference satellite, its frequency and the observable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SeriesKey {
    /// Satellite (the pair's non-reference satellite).
    pub sat: SatId,
    /// Frequency.
    pub freq: FreqId,
    /// Code or phase.
    pub kind: DdKind,
}

/// A series' estimator: its own, or a lane of the corrector's [`SeriesBank`].
#[derive(Debug, Clone)]
enum Estimator {
    /// Boxed: the series are searched by key every push, so the list stays a few cache lines long.
    Own(Box<SlidingEstimator>),
    Lane(usize),
}

impl Estimator {
    fn reset(&mut self, bank: &mut Option<SeriesBank>) {
        match (self, bank) {
            (Estimator::Own(e), _) => e.reset(),
            (Estimator::Lane(l), Some(b)) => b.reset(*l),
            (Estimator::Lane(_), None) => {}
        }
    }

    fn push(&mut self, bank: &mut Option<SeriesBank>, sample: f64) -> Option<f64> {
        match (self, bank) {
            (Estimator::Own(e), _) => e.push(sample),
            (Estimator::Lane(l), Some(b)) => b.push(*l, sample),
            (Estimator::Lane(_), None) => None,
        }
    }
}

#[derive(Debug, Clone)]
struct Series {
    key: SeriesKey,
    estimator: Estimator,
    /// Recent residuals against the current reference, oldest first: (epoch counter, m); at most 2τ (a ring:
    /// dropping the oldest is O(1), not a 2τ-entry shift).
    history: VecDeque<(u64, f64)>,
    /// Epoch counter of the last sample.
    last_epoch: u64,
    /// The estimate made at `last_epoch` (0 until the window is full).
    last_estimate_m: f64,
}

/// Per-pair sliding estimators and their histories.
#[derive(Debug, Clone)]
pub struct MultipathCorrector {
    config: EstimatorConfig,
    window: usize,
    series: Vec<Series>,
    /// Series dropped earlier, kept for reuse so that a new series allocates nothing in steady state.
    spare: Vec<Series>,
    epoch: u64,
    scratch: Vec<(u64, f64)>,
    /// Where the next lookup looks first: the series after the one found last. The engine pushes the pairs in
    /// the same order at every epoch, and the series are in the order they were first pushed, so the lookup is
    /// one key comparison instead of a scan in steady state.
    lookup_hint: Cell<usize>,
    /// The estimators as lanes of a bank (configurations of the default shape; used once `batched`).
    bank: Option<SeriesBank>,
    /// Whether the series' estimators are lanes of `bank` (chosen at the first push: `push_deferred`).
    batched: bool,
    /// Whether anything was pushed yet.
    used: bool,
    /// Series whose sample is staged in `bank` (their estimate is read at the next flush).
    staged: Vec<usize>,
}

/// Parses the configured threshold rule name.
pub fn threshold_rule(name: &str) -> Result<ThresholdRule, WaveletError> {
    let (kind, scope) = match name {
        "universal-hard" | "hard" => (ThresholdKind::Hard, ThresholdScope::Finest),
        "universal-soft" | "soft" => (ThresholdKind::Soft, ThresholdScope::Finest),
        "level-dependent-hard" => (ThresholdKind::Hard, ThresholdScope::LevelDependent),
        "level-dependent-soft" => (ThresholdKind::Soft, ThresholdScope::LevelDependent),
        _ => return Err(WaveletError::UnknownMode { name: format!("threshold rule {name:?} (expected universal-hard, universal-soft, level-dependent-hard or level-dependent-soft)") }),
    };
    Ok(ThresholdRule { kind, sigma: NoiseSigma::Mad, scope })
}

/// The estimator configuration of the options.
pub fn estimator_config(cfg: &MultipathConfig) -> Result<EstimatorConfig, WaveletError> {
    let wavelet = Wavelet::new(&cfg.wavelet)?;
    let mode: Mode = cfg.boundary.parse()?;
    let estimator_mode = match cfg.window.as_str() {
        "paper" => EstimatorMode::Paper,
        "causal" => EstimatorMode::Causal,
        other => {
            return Err(WaveletError::UnknownMode { name: format!("window {other:?} (expected paper or causal)") })
        }
    };
    Ok(EstimatorConfig {
        window: cfg.tau,
        wavelet,
        levels: cfg.levels,
        mode,
        rule: threshold_rule(&cfg.threshold)?,
        estimator_mode,
        extrapolation: Extrapolation::Hold,
    })
}

impl MultipathCorrector {
    /// Estimators configured from the options (checked here, once).
    pub fn new(cfg: &MultipathConfig) -> Result<Self, WaveletError> {
        let config = estimator_config(cfg)?;
        let estimator = SlidingEstimator::new(config.clone())?;
        let spare = (0..PREALLOCATED_SERIES)
            .map(|_| Series {
                key: SeriesKey { sat: SatId::gps(0), freq: FreqId::GPS_L1, kind: DdKind::Phase },
                estimator: Estimator::Own(Box::new(estimator.clone())),
                history: VecDeque::with_capacity(2 * config.window + 1),
                last_epoch: 0,
                last_estimate_m: 0.0,
            })
            .collect();
        let bank = SeriesBank::new(config.clone(), PREALLOCATED_SERIES)?;
        Ok(MultipathCorrector {
            bank,
            batched: false,
            used: false,
            staged: Vec::with_capacity(PREALLOCATED_SERIES),
            window: config.window,
            config,
            series: Vec::with_capacity(PREALLOCATED_SERIES),
            spare,
            epoch: 0,
            scratch: Vec::with_capacity(256),
            lookup_hint: Cell::new(0),
        })
    }

    /// Starts an epoch: re-expresses the series of every frequency whose reference changed.
    pub fn begin_epoch(&mut self, dd: &DdEpoch) {
        self.flush();
        self.epoch += 1;
        for change in &dd.reference_changes {
            let Some(old) = change.old else { continue };
            for kind in [DdKind::Phase, DdKind::Code] {
                self.rereference(change.freq, kind, old, change.new);
            }
        }
    }

    /// `v(r2, s) = v(r1, s) − v(r1, r2)` for every series of (freq, kind); see the module docs.
    fn rereference(&mut self, freq: FreqId, kind: DdKind, old: SatId, new: SatId) {
        let Some(pivot) = self.series.iter().position(|s| s.key.sat == new && s.key.freq == freq && s.key.kind == kind)
        else {
            // The new reference had no series: nothing to re-express against; restart the group.
            self.recycle(|s| !(s.key.freq == freq && s.key.kind == kind));
            return;
        };
        self.scratch.clear();
        self.scratch.extend(self.series[pivot].history.iter().copied());
        let pivot_hist = std::mem::take(&mut self.scratch);
        for s in self.series.iter_mut().filter(|s| s.key.freq == freq && s.key.kind == kind) {
            if s.key.sat == new {
                // The new reference's own series (against itself) is empty; it becomes the old reference's
                // series against the new one: v(r2, r1) = −v(r1, r2).
                s.key.sat = old;
                for h in s.history.iter_mut() {
                    h.1 = -h.1;
                }
            } else {
                s.history.retain(|(e, _)| pivot_hist.iter().any(|(pe, _)| pe == e));
                for h in s.history.iter_mut() {
                    if let Some((_, pv)) = pivot_hist.iter().find(|(pe, _)| *pe == h.0) {
                        h.1 -= pv;
                    }
                }
            }
            s.estimator.reset(&mut self.bank);
            // Refill the window from the history (the estimates of past epochs are not needed).
            let start = s.history.len().saturating_sub(self.window);
            s.last_estimate_m = 0.0;
            for &(_, v) in s.history.range(start..) {
                s.last_estimate_m = s.estimator.push(&mut self.bank, v).unwrap_or(0.0);
            }
        }
        self.scratch = pivot_hist;
    }

    /// Adds the residual of `key` at this epoch (against `reference`) and returns the multipath estimate for this
    /// epoch, m (0 until the window is full). `slip`: the pair's ambiguity restarted at this epoch.
    pub fn push(&mut self, key: SeriesKey, reference: SatId, residual_m: f64, slip: bool) -> f64 {
        let _ = reference;
        self.flush();
        self.used = true;
        let Some(idx) = self.prepare(key, residual_m, slip) else { return 0.0 };
        let s = &mut self.series[idx];
        s.last_estimate_m = s.estimator.push(&mut self.bank, residual_m).unwrap_or(0.0);
        s.last_estimate_m
    }

    /// [`MultipathCorrector::push`] whose estimate is computed later, with those of the other series pushed so at
    /// this epoch: at [`MultipathCorrector::end_epoch`], [`MultipathCorrector::flush`] or any other `&mut`
    /// call ([`MultipathCorrector::held_correction`] before that still gives the previous estimate). The same
    /// estimates as [`MultipathCorrector::push`]; a corrector whose first push is this one keeps its series in a
    /// [`SeriesBank`] when the configuration has the default shape (see the module documentation).
    pub fn push_deferred(&mut self, key: SeriesKey, reference: SatId, residual_m: f64, slip: bool) {
        if !self.used && self.bank.is_some() {
            // every estimator is still new: the bank's new lanes replace them
            for (lane, s) in self.spare.iter_mut().enumerate() {
                s.estimator = Estimator::Lane(lane);
            }
            self.batched = true;
        }
        self.used = true;
        if !self.batched {
            self.push(key, reference, residual_m, slip);
            return;
        }
        let Some(idx) = self.prepare(key, residual_m, slip) else { return };
        if let (Estimator::Lane(lane), Some(bank)) = (&self.series[idx].estimator, self.bank.as_mut()) {
            bank.stage(*lane, residual_m);
            self.staged.push(idx);
        }
    }

    /// Computes the estimates of the samples [`MultipathCorrector::push_deferred`] staged.
    pub fn flush(&mut self) {
        if self.staged.is_empty() {
            return;
        }
        let Some(bank) = self.bank.as_mut() else { return };
        bank.flush();
        for &i in &self.staged {
            if let Some(s) = self.series.get_mut(i) {
                if let Estimator::Lane(lane) = s.estimator {
                    s.last_estimate_m = bank.last_estimate(lane).unwrap_or(0.0);
                }
            }
        }
        self.staged.clear();
    }

    /// The series of `key` (created if new), restarted on a slip or gap, with the residual appended to its
    /// history; `None` if no estimator could be made.
    fn prepare(&mut self, key: SeriesKey, residual_m: f64, slip: bool) -> Option<usize> {
        let epoch = self.epoch;
        let idx = match self.find(key) {
            Some(i) => i,
            None => {
                self.pack_spare();
                if let Some(mut s) = self.spare.pop() {
                    // A reset estimator is a new one (`SlidingEstimator::reset`); the buffers are reused.
                    s.key = key;
                    s.estimator.reset(&mut self.bank);
                    s.history.clear();
                    s.last_epoch = epoch;
                    s.last_estimate_m = 0.0;
                    self.series.push(s);
                } else {
                    let estimator = match self.bank.as_mut() {
                        Some(bank) if self.batched => Estimator::Lane(bank.add_lane()),
                        _ => Estimator::Own(Box::new(SlidingEstimator::new(self.config.clone()).ok()?)),
                    };
                    self.series.push(Series {
                        key,
                        estimator,
                        history: VecDeque::with_capacity(2 * self.window + 1),
                        last_epoch: epoch,
                        last_estimate_m: 0.0,
                    });
                }
                self.series.len() - 1
            }
        };
        let s = &mut self.series[idx];
        let gap = s.last_epoch + 1 < epoch;
        if (slip && key.kind == DdKind::Phase) || gap {
            s.estimator.reset(&mut self.bank);
            s.history.clear();
        }
        s.last_epoch = epoch;
        if s.history.len() >= 2 * self.window {
            s.history.pop_front();
        }
        s.history.push_back((epoch, residual_m));
        Some(idx)
    }

    /// Code multipath from the DD code-minus-carrier `cmc_m = DD(P) − λ·DD(Φ) = MP_P − λN + …` of this epoch
    /// (`residuals = "cmc"`): the series is the CMC itself, which no filter state enters; the estimate at this
    /// epoch minus the mean of the series' history (the constant −λN and the slowest part of the multipath) is
    /// returned, m; 0 until the window is full. A phase slip (`slip`) changes N: the series restarts.
    pub fn push_cmc(&mut self, key: SeriesKey, reference: SatId, cmc_m: f64, slip: bool) -> f64 {
        self.flush();
        if slip {
            // `push` restarts phase series on a slip; a CMC series (keyed as code) carries the phase too.
            if let Some(s) = self.series.iter_mut().find(|s| s.key == key) {
                s.estimator.reset(&mut self.bank);
                s.history.clear();
            }
        }
        let estimate = self.push(key, reference, cmc_m, slip);
        let Some(s) = self.series.iter().find(|s| s.key == key) else { return 0.0 };
        if s.history.len() < self.window {
            return 0.0;
        }
        let mean = s.history.iter().map(|h| h.1).sum::<f64>() / s.history.len() as f64;
        estimate - mean
    }

    /// The correction for this epoch from the estimate made at the previous one (zero-order hold), m: 0 when the
    /// series was not fed at the previous epoch (float epoch, gap, new pair) or its window is not full yet.
    /// Samples staged by [`MultipathCorrector::push_deferred`] count once flushed.
    pub fn held_correction(&self, key: SeriesKey) -> f64 {
        self.find(key)
            .map(|i| &self.series[i])
            .filter(|s| s.last_epoch + 1 == self.epoch)
            .map_or(0.0, |s| s.last_estimate_m)
    }

    /// The index of `key`'s series: the hinted one first (see `lookup_hint`), else a scan.
    fn find(&self, key: SeriesKey) -> Option<usize> {
        let hint = self.lookup_hint.get();
        let found = match self.series.get(hint) {
            Some(s) if s.key == key => Some(hint),
            _ => self.series.iter().position(|s| s.key == key),
        };
        if let Some(i) = found {
            self.lookup_hint.set(i + 1);
        }
        found
    }

    /// Bank: lets the spare series taken next own the lowest free lane (exchanging the states of two spare
    /// lanes, which are reset: the same estimator moves), so that the series in use stay in few chunks.
    fn pack_spare(&mut self) {
        let (Some(bank), true, Some(top)) = (self.bank.as_mut(), self.batched, self.spare.len().checked_sub(1)) else {
            return;
        };
        let lane = |s: &Series| match s.estimator {
            Estimator::Lane(l) => Some(l),
            Estimator::Own(_) => None,
        };
        let Some(next) = lane(&self.spare[top]) else { return };
        let lowest = self.spare.iter().enumerate().filter_map(|(j, s)| lane(s).map(|l| (l, j))).min();
        if let Some((l, j)) = lowest.filter(|&(l, _)| l < next) {
            bank.swap_lanes(next, l);
            self.spare[j].estimator = Estimator::Lane(next);
            self.spare[top].estimator = Estimator::Lane(l);
        }
    }

    /// Ends the epoch: series not seen for longer than a window are dropped.
    pub fn end_epoch(&mut self) {
        self.flush();
        let epoch = self.epoch;
        let keep = self.window as u64;
        self.recycle(|s| s.last_epoch + keep >= epoch);
    }

    /// `retain(keep)` on the series, moving the dropped ones to the spare pool (order of the rest kept).
    fn recycle(&mut self, keep: impl Fn(&Series) -> bool) {
        let mut i = 0;
        while i < self.series.len() {
            if keep(&self.series[i]) {
                i += 1;
            } else {
                // reset now rather than at reuse (the same state then): a bank's reset lanes need no
                // protection from the updates of the others
                let mut s = self.series.remove(i);
                s.estimator.reset(&mut self.bank);
                self.spare.push(s);
            }
        }
    }
}

#[cfg(test)]
mod cmc_tests {
    use super::*;
    use rtkwave_differencing::FreqId;

    /// DD code-minus-carrier = code multipath − λN + noise: the returned correction must follow the multipath
    /// about its recent mean, whatever the (integer) ambiguity, better than the raw CMC does, and restart after a
    /// slip.
    #[test]
    fn cmc_correction_tracks_the_multipath_not_the_ambiguity() {
        let cfg = MultipathConfig { tau: 32, levels: 3, ..MultipathConfig::default() };
        let mut mp = MultipathCorrector::new(&cfg).unwrap();
        let key = SeriesKey { sat: SatId::gps(5), freq: FreqId::GPS_L1, kind: DdKind::Code };
        let reference = SatId::gps(12);
        let lambda = rtkwave_core::constants::GPS_L1_WAVELENGTH_M;
        // Slow multipath (0.8 m, 32 s: the 64-sample history holds two whole periods, so its mean is 0) and white
        // noise of σ = 0.3 m (a uniform LCG sequence scaled to that σ: deterministic).
        let mp_m = |k: usize| 0.8 * (2.0 * std::f64::consts::PI * k as f64 / 32.0).sin();
        let mut seed: u64 = 12345;
        let mut noise = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.3 * 12f64.sqrt()
        };
        let dd = DdEpoch::default();
        let (mut err2, mut raw2, mut n) = (0.0, 0.0, 0.0);
        for k in 0..400 {
            mp.begin_epoch(&dd);
            let e = noise();
            let amb = if k < 200 { 123_456.0 } else { -7.0 };
            let c = mp.push_cmc(key, reference, mp_m(k) + e - lambda * amb, k == 200);
            mp.end_epoch();
            if (200..231).contains(&k) {
                assert_eq!(c, 0.0, "restarted after the slip at epoch 200");
            }
            if (64..200).contains(&k) || k >= 264 {
                err2 += (c - mp_m(k)).powi(2);
                raw2 += e * e;
                n += 1.0;
            }
        }
        let (rms, raw) = ((err2 / n).sqrt(), (raw2 / n).sqrt());
        // The correction is closer to the multipath than the raw (mean-removed) CMC, whose error is the noise.
        assert!(rms < 0.8 * raw, "correction error RMS {rms} m vs raw CMC noise {raw} m");
    }
}
