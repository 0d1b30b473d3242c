//! Cycle-slip detection per receiver, satellite and frequency, between consecutive epochs of one receiver.
//!
//! Tests (thresholds in [`crate::SlipConfig`]), each setting its own bit of [`SlipFlags`]:
//! - **LLI** (RINEX 2.11 §5.3 / RINEX 3.04 §5.3): bit 0 set (loss of lock since the previous epoch), or bit 1
//!   (half-cycle ambiguity) changed, as RTKLIB `detslp_ll`.
//! - **Geometry-free** phase `GF = λ₁φ₁ − λₖφₖ` (m), the primary band of the constellation against band k: a jump
//!   |GF(t) − GF(t⁻)| above `geometry_free_m` flags both bands (RTKLIB `detslp_gf`). Geometry and clocks cancel;
//!   what remains is the ionosphere's rate (mm/s) and phase noise. Blind to slips with λ₁Δn₁ = λₖΔnₖ (rare pairs
//!   such as 77/60 cycles).
//! - **Phase minus code** `λφ − P` (m): the jump since the previous epoch, minus the median jump of all
//!   satellites of this receiver on the same frequency (with ≥ 3 satellites), above `phase_minus_code_m`. The
//!   median removes a receiver clock jump, which moves code and phase by different but satellite-independent
//!   amounts (UPC2's code jumps by 1.5e6 m at 05:27:28 while its phase does not). Catches large slips only (code
//!   noise), including on single-frequency data.
//! - **Doppler**: the observed phase change minus the trapezoidal Doppler prediction
//!   `Δφ_pred = −(D(t⁻) + D(t))/2 · Δt` over the **true** interval Δt = (t_tag − δt_r) − (t_tag⁻ − δt_r⁻)
//!   (RINEX: phase grows with range, Doppler is positive for approaching satellites), minus the receiver-wide
//!   median on that frequency (with ≥ 3 satellites), above `doppler_cycles`. The true interval matters: a
//!   receiver whose sampling instant jumps by 5 ms sees each satellite's phase move by range-rate × 5 ms (up
//!   to 20 cycles), different per satellite, which the median cannot remove.
//! - **New** channel: first epoch, a gap longer than `max_gap_s`, or a change of the tracked attribute: the
//!   other tests cannot run and the ambiguity must be (re)initialised.
//! - **Receiver reset**: epoch flag 1 (power failure) marks every channel of that receiver.
//!
//! Cost ([`SlipDetector::finish_epoch`], callgrind, UPC L1+L2, ≈ 18 channels per receiver, both receivers):
//! 9.6 k → 5.6 k instructions per epoch by an O(1) table of this epoch's channels (the geometry-free partner
//! and the primary to flag were searched in the channel list), one pass for the geometry-free values and the
//! per-channel tests, and no median where the test cannot flag anything (≥ 3 values spread over at most the
//! threshold). The same flags bit for bit: a randomised comparison with the tests as first written
//! (`finish_epoch_is_the_reference`).

use rtkwave_core::{GpsTime, SatId};

use crate::config::SlipConfig;
use crate::geometry::median;

/// Why a channel's ambiguity continuity is broken (bit set, empty = continuous).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct SlipFlags(pub u16);

impl SlipFlags {
    /// No slip.
    pub const NONE: SlipFlags = SlipFlags(0);
    /// New channel: first epoch, gap longer than `max_gap_s`, or another tracking attribute.
    pub const NEW: SlipFlags = SlipFlags(1);
    /// LLI bit 0 (loss of lock).
    pub const LLI: SlipFlags = SlipFlags(1 << 1);
    /// LLI bit 1 (half-cycle ambiguity) changed.
    pub const HALF_CYCLE: SlipFlags = SlipFlags(1 << 2);
    /// Phase-minus-code jump.
    pub const PHASE_MINUS_CODE: SlipFlags = SlipFlags(1 << 3);
    /// Geometry-free phase jump.
    pub const GEOMETRY_FREE: SlipFlags = SlipFlags(1 << 4);
    /// Doppler-predicted phase mismatch.
    pub const DOPPLER: SlipFlags = SlipFlags(1 << 5);
    /// Epoch flag 1 (power failure) at this receiver.
    pub const RECEIVER_RESET: SlipFlags = SlipFlags(1 << 6);

    /// True when no bit is set.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
    /// True when every bit of `other` is set.
    pub fn contains(self, other: SlipFlags) -> bool {
        self.0 & other.0 == other.0
    }
    /// True when the ambiguity must be reset (any bit).
    pub fn breaks_continuity(self) -> bool {
        self.0 != 0
    }
}

impl std::ops::BitOr for SlipFlags {
    type Output = SlipFlags;
    fn bitor(self, rhs: SlipFlags) -> SlipFlags {
        SlipFlags(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for SlipFlags {
    fn bitor_assign(&mut self, rhs: SlipFlags) {
        self.0 |= rhs.0;
    }
}

impl std::fmt::Display for SlipFlags {
    /// Comma-separated names (`new,lli,hc,pmc,gf,dop,reset`), `-` when empty.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.is_empty() {
            return f.write_str("-");
        }
        let names = ["new", "lli", "hc", "pmc", "gf", "dop", "reset"];
        let mut first = true;
        for (i, n) in names.iter().enumerate() {
            if self.0 & (1 << i) != 0 {
                if !first {
                    f.write_str(",")?;
                }
                f.write_str(n)?;
                first = false;
            }
        }
        Ok(())
    }
}

/// One channel's observation at an epoch, as given to [`SlipDetector::observe`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelObs {
    /// Tracking attribute of the phase (e.g. `b'C'`).
    pub attribute: u8,
    /// Carrier phase, cycles.
    pub phase_cycles: f64,
    /// Pseudorange on the same band, m.
    pub code_m: f64,
    /// Doppler, Hz (NaN when absent).
    pub doppler_hz: f64,
    /// RINEX LLI (0 when absent).
    pub lli: u8,
    /// Wavelength, m.
    pub wavelength_m: f64,
}

#[derive(Debug, Clone, Copy)]
struct ChannelState {
    t_tag: GpsTime,
    t_true: GpsTime,
    obs: ChannelObs,
    /// Geometry-free value against the primary band, m (NaN when none).
    gf_m: f64,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    /// The satellite (its channel is `slot`; kept for `Debug` and the reference test's search).
    #[cfg_attr(not(test), allow(dead_code))]
    sat: SatId,
    signal: usize,
    slot: usize,
    obs: ChannelObs,
    flags: SlipFlags,
    gf_m: f64,
    /// Phase-minus-code jump, m (NaN when not testable).
    pmc_jump_m: f64,
    /// Doppler misclosure, cycles (NaN when not testable).
    doppler_misclosure_cycles: f64,
}

const PRN_SLOTS: usize = 64;
const CONSTELLATIONS: usize = 7;

fn sat_slot(sat: SatId) -> Option<usize> {
    use rtkwave_core::Constellation::*;
    let c = match sat.constellation {
        Gps => 0,
        Glonass => 1,
        Galileo => 2,
        BeiDou => 3,
        Qzss => 4,
        Sbas => 5,
        Irnss => 6,
    };
    ((sat.prn as usize) < PRN_SLOTS).then_some(c * PRN_SLOTS + sat.prn as usize)
}

/// The slip detector of one receiver: keeps the previous epoch's value of every channel (a fixed table, no
/// allocation after construction).
#[derive(Debug, Clone)]
pub struct SlipDetector {
    n_signals: usize,
    /// For each signal, the index of its constellation's primary signal (the GF partner), or itself.
    primary: Vec<usize>,
    states: Vec<Option<ChannelState>>,
    pending: Vec<Pending>,
    /// Per channel slot (as `states`): the index in `pending` of its first observation this epoch, or
    /// [`NOT_PENDING`]; the O(1) partner lookup of the geometry-free test (instead of a search of `pending`).
    pending_at: Vec<u32>,
    /// Per signal, the finite values of the phase-minus-code and Doppler tests this epoch.
    spread: Vec<[Spread; 2]>,
    scratch: Vec<f64>,
}

/// Count and range of the finite values of one median-removed test.
#[derive(Debug, Clone, Copy)]
struct Spread {
    count: usize,
    lo: f64,
    hi: f64,
}

impl Spread {
    const EMPTY: Spread = Spread { count: 0, lo: f64::INFINITY, hi: f64::NEG_INFINITY };

    #[inline]
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.count += 1;
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        }
    }

    /// Whether the test with `threshold` can flag any value: not without values, nor with ≥ 3 values spread
    /// over at most `threshold` (their median lies among them, so every |v − median| ≤ max − min, an order
    /// that rounding keeps).
    #[inline]
    fn may_flag(&self, threshold: f64) -> bool {
        self.count > 0 && !(self.count >= 3 && self.hi - self.lo <= threshold)
    }
}

/// No observation of this channel in the epoch being formed.
const NOT_PENDING: u32 = u32::MAX;

impl SlipDetector {
    /// A detector for `primary.len()` signals; `primary[k]` is the signal that signal k is compared with in the
    /// geometry-free test (`primary[k] == k` for a constellation's first signal).
    pub fn new(primary: Vec<usize>) -> Self {
        let n = primary.len();
        SlipDetector {
            n_signals: n,
            primary,
            states: vec![None; CONSTELLATIONS * PRN_SLOTS * n],
            pending: Vec::with_capacity(2 * PRN_SLOTS * n),
            pending_at: vec![NOT_PENDING; CONSTELLATIONS * PRN_SLOTS * n],
            spread: vec![[Spread::EMPTY; 2]; n],
            scratch: Vec::with_capacity(2 * PRN_SLOTS),
        }
    }

    /// Starts an epoch.
    pub fn begin_epoch(&mut self) {
        self.clear_pending();
    }

    fn clear_pending(&mut self) {
        for p in &self.pending {
            self.pending_at[p.slot] = NOT_PENDING;
        }
        self.pending.clear();
    }

    /// Registers one channel of the current epoch; returns its index for [`SlipDetector::flags`], or `None` for
    /// a satellite the table has no slot for (PRN ≥ 64) or a non-finite phase.
    pub fn observe(&mut self, sat: SatId, signal: usize, obs: ChannelObs) -> Option<usize> {
        let slot = sat_slot(sat)? * self.n_signals + signal;
        if !obs.phase_cycles.is_finite() || signal >= self.n_signals {
            return None;
        }
        self.pending.push(Pending {
            sat,
            signal,
            slot,
            obs,
            flags: SlipFlags::NONE,
            gf_m: f64::NAN,
            pmc_jump_m: f64::NAN,
            doppler_misclosure_cycles: f64::NAN,
        });
        let index = self.pending.len() - 1;
        if self.pending_at[slot] == NOT_PENDING {
            self.pending_at[slot] = index as u32;
        }
        Some(index)
    }

    /// The index in `pending` of the first observation this epoch of the channel of `p`'s satellite on
    /// `signal` (what a search of `pending` for that satellite and signal finds first).
    #[inline]
    fn pending_of(&self, p: &Pending, signal: usize) -> Option<usize> {
        // slot = sat_slot(sat) · n_signals + signal (`observe`).
        let i = self.pending_at[p.slot - p.signal + signal];
        (i != NOT_PENDING).then_some(i as usize)
    }

    /// Runs the tests for the epoch tagged `t_tag` whose true time is `t_true` (`t_tag − δt_r`) and stores the
    /// epoch as the new previous one. `receiver_reset` is the epoch flag 1.
    pub fn finish_epoch(&mut self, t_tag: GpsTime, t_true: GpsTime, receiver_reset: bool, cfg: &SlipConfig) {
        let n = self.pending.len();
        self.spread.iter_mut().for_each(|s| *s = [Spread::EMPTY; 2]);
        let mut any_gf = false;
        // Per channel: the geometry-free value of a non-primary signal (its primary partner found in O(1)), then
        // the tests against the previous epoch. One pass: a channel's tests read its own geometry-free value only.
        for i in 0..n {
            let (slot, signal, obs) = (self.pending[i].slot, self.pending[i].signal, self.pending[i].obs);
            let prim = self.primary[signal];
            let mut gf_m = f64::NAN;
            if prim != signal {
                let j = self.pending_at[slot - signal + prim];
                if j != NOT_PENDING {
                    let q = &self.pending[j as usize].obs;
                    gf_m = q.wavelength_m * q.phase_cycles - obs.wavelength_m * obs.phase_cycles;
                }
            }
            let mut flags = if receiver_reset { SlipFlags::RECEIVER_RESET } else { SlipFlags::NONE };
            if cfg.use_lli && obs.lli & 1 != 0 {
                flags |= SlipFlags::LLI;
            }
            let (mut pmc_jump_m, mut doppler_misclosure_cycles) = (f64::NAN, f64::NAN);
            match &self.states[slot] {
                Some(prev) if t_tag.diff_s(prev.t_tag) <= cfg.max_gap_s && prev.obs.attribute == obs.attribute => {
                    if cfg.use_lli && (prev.obs.lli & 2) != (obs.lli & 2) {
                        flags |= SlipFlags::HALF_CYCLE;
                    }
                    let lam = obs.wavelength_m;
                    let pmc = lam * obs.phase_cycles - obs.code_m;
                    let pmc_prev = lam * prev.obs.phase_cycles - prev.obs.code_m;
                    pmc_jump_m = pmc - pmc_prev;
                    if obs.doppler_hz.is_finite() && prev.obs.doppler_hz.is_finite() {
                        let dt = t_true.diff_s(prev.t_true);
                        let predicted = -0.5 * (obs.doppler_hz + prev.obs.doppler_hz) * dt;
                        doppler_misclosure_cycles = (obs.phase_cycles - prev.obs.phase_cycles) - predicted;
                    }
                    if gf_m.is_finite() && prev.gf_m.is_finite() && (gf_m - prev.gf_m).abs() > cfg.geometry_free_m {
                        flags |= SlipFlags::GEOMETRY_FREE;
                        any_gf = true;
                    }
                }
                _ => flags |= SlipFlags::NEW,
            }
            let p = &mut self.pending[i];
            (p.gf_m, p.flags, p.pmc_jump_m, p.doppler_misclosure_cycles) =
                (gf_m, flags, pmc_jump_m, doppler_misclosure_cycles);
            let spread = &mut self.spread[signal];
            spread[0].add(pmc_jump_m);
            spread[1].add(doppler_misclosure_cycles);
        }
        // A GF jump cannot tell which band slipped: flag the primary too.
        if any_gf {
            for i in 0..n {
                let p = &self.pending[i];
                if p.flags.contains(SlipFlags::GEOMETRY_FREE) {
                    if let Some(j) = self.pending_of(p, self.primary[p.signal]) {
                        self.pending[j].flags |= SlipFlags::GEOMETRY_FREE;
                    }
                }
            }
        }
        // Median-removed tests per signal, where they can flag anything ([`Spread::may_flag`]).
        for s in 0..self.n_signals {
            let [pmc, doppler] = self.spread[s];
            if pmc.may_flag(cfg.phase_minus_code_m) {
                self.median_test(s, |p| p.pmc_jump_m, cfg.phase_minus_code_m, SlipFlags::PHASE_MINUS_CODE);
            }
            if doppler.may_flag(cfg.doppler_cycles) {
                self.median_test(s, |p| p.doppler_misclosure_cycles, cfg.doppler_cycles, SlipFlags::DOPPLER);
            }
        }
        for p in &self.pending {
            self.states[p.slot] = Some(ChannelState { t_tag, t_true, obs: p.obs, gf_m: p.gf_m });
        }
    }

    /// Flags the channels of `signal` whose `value` departs from the receiver-wide median (0 with fewer than 3
    /// values) by more than `threshold`.
    fn median_test(&mut self, signal: usize, value: impl Fn(&Pending) -> f64, threshold: f64, flag: SlipFlags) {
        self.scratch.clear();
        self.scratch.extend(self.pending.iter().filter(|p| p.signal == signal).map(&value).filter(|v| v.is_finite()));
        let common = if self.scratch.len() >= 3 { median(&mut self.scratch).unwrap_or(0.0) } else { 0.0 };
        for p in self.pending.iter_mut().filter(|p| p.signal == signal) {
            let v = value(p);
            if v.is_finite() && (v - common).abs() > threshold {
                p.flags |= flag;
            }
        }
    }

    /// The flags of channel `index` (from [`SlipDetector::observe`]) after [`SlipDetector::finish_epoch`].
    pub fn flags(&self, index: usize) -> SlipFlags {
        self.pending.get(index).map_or(SlipFlags::NEW, |p| p.flags)
    }

    /// Forgets every channel (e.g. after a discontinuity of the data stream).
    pub fn reset(&mut self) {
        self.states.iter_mut().for_each(|s| *s = None);
        self.clear_pending();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rtkwave_core::constants::{GPS_L1_WAVELENGTH_M as L1, GPS_L2_WAVELENGTH_M as L2};

    fn ch(phase: f64, code: f64, dop: f64, lli: u8, lam: f64) -> ChannelObs {
        ChannelObs { attribute: b'C', phase_cycles: phase, code_m: code, doppler_hz: dop, lli, wavelength_m: lam }
    }

    /// Four satellites with smooth ranges; one-cycle L1 slip on sat 2 at epoch 5 (no LLI): GF and Doppler flag
    /// it, phase−code does not (0.19 m ≪ 5 m); a 5 ms receiver clock jump at epoch 8 flags nothing.
    #[test]
    fn one_cycle_slip_and_clock_jump() {
        let cfg = SlipConfig::default();
        let mut det = SlipDetector::new(vec![0, 0]);
        let t0 = GpsTime::from_week_tow(1575, 363_600.0);
        let rates = [-800.0, 300.0, 650.0, -100.0]; // range rates, m/s
        let mut clock = 0.0;
        for k in 0..12 {
            if k == 8 {
                clock += 5e-3; // the receiver's sampling instant jumps by 5 ms
            }
            let t_tag = t0.add_s(k as f64);
            let t_true = t_tag.add_s(-clock);
            det.begin_epoch();
            let mut idx = Vec::new();
            for (s, &rate) in rates.iter().enumerate() {
                let tt = t_true.diff_s(t0);
                let range = 2.0e7 + rate * tt + 0.05 * tt * tt;
                let rr = rate + 0.1 * tt;
                let iono = 1e-3 * tt; // slowly growing ionosphere on L1, m
                let slip = if s == 2 && k >= 5 { 1.0 } else { 0.0 };
                let code_clock = 299_792_458.0 * clock; // code sees the clock jump, phase does not
                let p1 = range + code_clock + iono;
                let phi1 = (range - iono) / L1 + slip;
                let phi2 = (range - iono * (L2 / L1).powi(2)) / L2;
                idx.push(det.observe(SatId::gps(s as u8 + 1), 0, ch(phi1, p1, -rr / L1, 0, L1)).unwrap());
                idx.push(det.observe(SatId::gps(s as u8 + 1), 1, ch(phi2, p1, -rr / L2, 0, L2)).unwrap());
            }
            det.finish_epoch(t_tag, t_true, false, &cfg);
            for (j, &i) in idx.iter().enumerate() {
                let f = det.flags(i);
                let sat = j / 2;
                if k == 0 {
                    assert_eq!(f, SlipFlags::NEW);
                } else if k == 5 && sat == 2 {
                    assert!(f.contains(SlipFlags::GEOMETRY_FREE), "k {k} j {j}: {f}");
                    if j % 2 == 0 {
                        assert!(f.contains(SlipFlags::DOPPLER), "k {k} j {j}: {f}");
                    }
                    assert!(!f.contains(SlipFlags::PHASE_MINUS_CODE));
                } else {
                    assert!(f.is_empty(), "k {k} j {j}: {f}");
                }
            }
        }
    }

    /// The tests as first written (a search of `pending` for each geometry-free partner, every median computed):
    /// the reference that `finish_epoch` must reproduce flag for flag.
    fn finish_epoch_reference(det: &mut SlipDetector, t_tag: GpsTime, t_true: GpsTime, reset: bool, cfg: &SlipConfig) {
        let n = det.pending.len();
        for i in 0..n {
            let p = det.pending[i];
            let prim = det.primary[p.signal];
            if prim == p.signal {
                continue;
            }
            if let Some(j) = det.pending.iter().position(|q| q.sat == p.sat && q.signal == prim) {
                let q = det.pending[j];
                det.pending[i].gf_m = q.obs.wavelength_m * q.obs.phase_cycles - p.obs.wavelength_m * p.obs.phase_cycles;
            }
        }
        for i in 0..n {
            let p = det.pending[i];
            let mut flags = if reset { SlipFlags::RECEIVER_RESET } else { SlipFlags::NONE };
            if cfg.use_lli && p.obs.lli & 1 != 0 {
                flags |= SlipFlags::LLI;
            }
            match det.states[p.slot] {
                Some(prev) if t_tag.diff_s(prev.t_tag) <= cfg.max_gap_s && prev.obs.attribute == p.obs.attribute => {
                    if cfg.use_lli && (prev.obs.lli & 2) != (p.obs.lli & 2) {
                        flags |= SlipFlags::HALF_CYCLE;
                    }
                    let lam = p.obs.wavelength_m;
                    det.pending[i].pmc_jump_m =
                        (lam * p.obs.phase_cycles - p.obs.code_m) - (lam * prev.obs.phase_cycles - prev.obs.code_m);
                    if p.obs.doppler_hz.is_finite() && prev.obs.doppler_hz.is_finite() {
                        let predicted = -0.5 * (p.obs.doppler_hz + prev.obs.doppler_hz) * t_true.diff_s(prev.t_true);
                        det.pending[i].doppler_misclosure_cycles =
                            (p.obs.phase_cycles - prev.obs.phase_cycles) - predicted;
                    }
                    if p.gf_m.is_finite() && prev.gf_m.is_finite() && (p.gf_m - prev.gf_m).abs() > cfg.geometry_free_m {
                        flags |= SlipFlags::GEOMETRY_FREE;
                    }
                }
                _ => flags |= SlipFlags::NEW,
            }
            det.pending[i].flags = flags;
        }
        for i in 0..n {
            let p = det.pending[i];
            if p.flags.contains(SlipFlags::GEOMETRY_FREE) {
                let prim = det.primary[p.signal];
                if let Some(j) = det.pending.iter().position(|q| q.sat == p.sat && q.signal == prim) {
                    det.pending[j].flags |= SlipFlags::GEOMETRY_FREE;
                }
            }
        }
        for s in 0..det.n_signals {
            det.median_test(s, |p| p.pmc_jump_m, cfg.phase_minus_code_m, SlipFlags::PHASE_MINUS_CODE);
            det.median_test(s, |p| p.doppler_misclosure_cycles, cfg.doppler_cycles, SlipFlags::DOPPLER);
        }
        for p in &det.pending {
            det.states[p.slot] = Some(ChannelState { t_tag, t_true, obs: p.obs, gf_m: p.gf_m });
        }
    }

    /// `finish_epoch` against the reference on random epochs: channels in random order, repeated and missing
    /// partners, slips of every size, clock jumps, spreads around the thresholds, Doppler present or not,
    /// gaps, resets. The same flags every epoch.
    #[test]
    fn finish_epoch_is_the_reference() {
        let cfg = SlipConfig::default();
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let (mut fast, mut slow) = (SlipDetector::new(vec![0, 0, 2]), SlipDetector::new(vec![0, 0, 2]));
        let t0 = GpsTime::from_week_tow(1575, 363_600.0);
        let mut counts = [0usize; 7];
        for k in 0..3000 {
            let t_tag = t0.add_s(k as f64 + if next() % 50 == 0 { 20.0 } else { 0.0 });
            let t_true = t_tag.add_s(-1e-3 * (next() % 8) as f64);
            let reset = next() % 200 == 0;
            fast.begin_epoch();
            slow.begin_epoch();
            let mut idx = Vec::new();
            let n_obs = next() % 30;
            let spread_m = [0.5, 4.9, 5.0, 5.1, 50.0][(next() % 5) as usize];
            for _ in 0..n_obs {
                let prn = (next() % 12 + 1) as u8;
                let signal = (next() % 3) as usize;
                let lam = [L1, L2, 0.25][signal];
                let range = 2.0e7 + 100.0 * prn as f64 + 300.0 * k as f64;
                let noise = spread_m * ((next() % 1000) as f64 / 1000.0 - 0.5);
                let slip = if next() % 40 == 0 { (next() % 5) as f64 } else { 0.0 };
                let doppler = if next() % 3 == 0 { f64::NAN } else { -300.0 / lam + (next() % 3) as f64 };
                let attr = if next() % 100 == 0 { b'W' } else { b'C' };
                let lli = if next() % 60 == 0 { (next() % 4) as u8 } else { 0 };
                let obs = ChannelObs {
                    attribute: attr,
                    phase_cycles: range / lam + slip,
                    code_m: range + noise,
                    doppler_hz: doppler,
                    lli,
                    wavelength_m: lam,
                };
                let sat = SatId::gps(prn);
                let a = fast.observe(sat, signal, obs);
                assert_eq!(a, slow.observe(sat, signal, obs));
                idx.extend(a);
            }
            fast.finish_epoch(t_tag, t_true, reset, &cfg);
            finish_epoch_reference(&mut slow, t_tag, t_true, reset, &cfg);
            for &i in &idx {
                let (f, r) = (fast.flags(i), slow.flags(i));
                assert_eq!(f, r, "epoch {k} channel {i}: {f} vs {r}");
                for (b, c) in counts.iter_mut().enumerate() {
                    *c += usize::from(f.0 & (1 << b) != 0);
                }
            }
        }
        // Every test fired somewhere.
        assert!(counts.iter().all(|&c| c > 0), "{counts:?}");
    }

    #[test]
    fn lli_half_cycle_and_gap() {
        let cfg = SlipConfig::default();
        let mut det = SlipDetector::new(vec![0]);
        let t0 = GpsTime::from_week_tow(2000, 0.0);
        let run = |det: &mut SlipDetector, k: f64, lli: u8| {
            det.begin_epoch();
            let i = det.observe(SatId::gps(3), 0, ch(1e7, 1.9e6, f64::NAN, lli, L1)).unwrap();
            det.finish_epoch(t0.add_s(k), t0.add_s(k), false, &cfg);
            det.flags(i)
        };
        assert_eq!(run(&mut det, 0.0, 0), SlipFlags::NEW);
        assert_eq!(run(&mut det, 1.0, 0), SlipFlags::NONE);
        assert_eq!(run(&mut det, 2.0, 1), SlipFlags::LLI);
        assert_eq!(run(&mut det, 3.0, 2), SlipFlags::HALF_CYCLE);
        assert_eq!(run(&mut det, 4.0, 2), SlipFlags::NONE);
        assert_eq!(run(&mut det, 20.0, 2), SlipFlags::NEW);
        assert_eq!(run(&mut det, 21.0, 2), SlipFlags::NONE);
        assert_eq!(SlipFlags(SlipFlags::LLI.0 | SlipFlags::DOPPLER.0).to_string(), "lli,dop");
    }
}
