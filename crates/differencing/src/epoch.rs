//! The output of one epoch: [`DdEpoch`], its double differences ([`DdObs`]), their blocks ([`DdGroup`]), the
//! single differences they were formed from ([`SdObs`]), per-satellite status ([`SatStatus`]) and the dense
//! correlated covariance.

use rtkwave_core::{GpsTime, SatId};

use crate::ids::{DdKind, FreqId, PairId};
use crate::slip::SlipFlags;

/// One double difference `DD(r, s) = SD(s) − SD(r)`, `SD = rover − base`, in metres.
///
/// Observation equation for the filter, linearised at the rover position x₀ used to form the epoch:
/// `omc_m() = design · δx + λ·N(r, s) (phase only) + ε`, with `δx = x − x₀` (ECEF, m) and
/// `N(r, s) = N_SD(s) − N_SD(r)` in cycles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DdObs {
    /// Stable key (reference, satellite, frequency).
    pub pair: PairId,
    /// Code or phase.
    pub kind: DdKind,
    /// Carrier wavelength, m (also given for code).
    pub wavelength_m: f64,
    /// Observed DD, m (phase: λ × DD of cycles).
    pub observed_m: f64,
    /// Computed DD of `ρ − c·δt^s` from the satellite positions, the base (known) and the rover (linearisation
    /// point) positions, m.
    pub computed_m: f64,
    /// ∂DD/∂x_rover = −(e_rover^s − e_rover^r): the design-matrix row for the rover ECEF position (e the unit
    /// vector receiver → satellite; RTKLIB `ddres`).
    pub design: [f64; 3],
    /// Elevation of the satellite at the rover, rad.
    pub elevation_sat_rad: f64,
    /// Elevation of the reference at the rover, rad.
    pub elevation_ref_rad: f64,
    /// The satellite's ambiguity continuity is broken at this epoch (slip or new channel at either receiver);
    /// for a reference slip see [`DdGroup::reference_flags`].
    pub slip: bool,
    /// Index of the satellite's entry in [`DdEpoch::sats`].
    pub sat_index: usize,
}

impl DdObs {
    /// Observed minus computed, m.
    pub fn omc_m(&self) -> f64 {
        self.observed_m - self.computed_m
    }
    /// Observed minus computed in cycles of the carrier.
    pub fn omc_cycles(&self) -> f64 {
        self.omc_m() / self.wavelength_m
    }
}

/// A contiguous block of [`DdEpoch::obs`] sharing frequency, kind and reference satellite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DdGroup {
    /// Frequency.
    pub freq: FreqId,
    /// Kind.
    pub kind: DdKind,
    /// Reference satellite.
    pub reference: SatId,
    /// Elevation of the reference at the rover, rad.
    pub reference_elevation_rad: f64,
    /// Slip flags of the reference (base | rover); non-empty only when no slip-free candidate was left: then
    /// every DD ambiguity of the group is discontinuous.
    pub reference_flags: SlipFlags,
    /// First index in [`DdEpoch::obs`].
    pub start: usize,
    /// Number of DDs.
    pub len: usize,
}

impl DdGroup {
    /// The index range in [`DdEpoch::obs`].
    pub fn range(&self) -> std::ops::Range<usize> {
        self.start..self.start + self.len
    }
}

/// Single difference `SD(s) = obs_rover − obs_base − (model_rover − model_base)` of one satellite, m: its
/// o−c. It contains the receiver clock difference c(δt_rover − δt_base) (common to all satellites of a
/// frequency and kind) and, for phase, λ·N_SD. `DD(r, s).omc_m() = SD(s) − SD(r)` exactly, for any r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SdObs {
    /// Satellite.
    pub sat: SatId,
    /// Frequency.
    pub freq: FreqId,
    /// Kind.
    pub kind: DdKind,
    /// SD observed minus computed, m.
    pub omc_m: f64,
    /// SD variance σ²_rover + σ²_base, m².
    pub variance_m2: f64,
}

/// One (satellite, frequency) taking part in the epoch, the reference included.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatStatus {
    /// Satellite.
    pub sat: SatId,
    /// Frequency.
    pub freq: FreqId,
    /// Elevation at the rover, rad.
    pub elevation_rover_rad: f64,
    /// Elevation at the base, rad.
    pub elevation_base_rad: f64,
    /// Azimuth at the rover, rad.
    pub azimuth_rover_rad: f64,
    /// Slip flags at the rover.
    pub rover_flags: SlipFlags,
    /// Slip flags at the base.
    pub base_flags: SlipFlags,
    /// It is the reference of its frequency.
    pub is_reference: bool,
    /// It was not part of this frequency at the previous formed epoch (rising, back above the mask, or first).
    pub joined: bool,
    /// Phase code used at the rover and base (the same attribute), e.g. `L1C`.
    pub phase_code: rtkwave_core::ObsCode,
    /// Code used at both receivers, e.g. `C1C`.
    pub code_code: rtkwave_core::ObsCode,
}

impl SatStatus {
    /// Slip flags of either receiver.
    pub fn flags(&self) -> SlipFlags {
        self.rover_flags | self.base_flags
    }
    /// The ambiguity of this satellite and frequency must be reset.
    pub fn slipped(&self) -> bool {
        self.flags().breaks_continuity()
    }
}

/// Why a reference satellite was replaced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceChangeReason {
    /// First epoch of this frequency (no previous reference).
    Initial,
    /// The old reference is no longer common (lost at a receiver, no ephemeris) or dropped below the mask.
    Lost,
    /// The old reference slipped.
    Slip,
    /// The old reference was low and well below the highest satellite (hysteresis rule).
    Low,
}

/// A reference change at this epoch. Series kept under `old` are re-expressed with [`crate::rereference()`]:
/// `DD(new, s) = DD(old, s) − DD(old, new)`, `DD(new, old) = −DD(old, new)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReferenceChange {
    /// Frequency.
    pub freq: FreqId,
    /// Previous reference (`None` at the first epoch).
    pub old: Option<SatId>,
    /// New reference.
    pub new: SatId,
    /// Why.
    pub reason: ReferenceChangeReason,
}

/// The double differences of one matched base/rover epoch. Filled in place by [`crate::Differencer::form`];
/// all vectors keep their capacity from epoch to epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct DdEpoch {
    /// Matched time: the rover's true reception time `rover_tag − rover_clock_s`, GPST.
    pub time: GpsTime,
    /// Base time tag (receiver time).
    pub base_tag: GpsTime,
    /// Rover time tag (receiver time).
    pub rover_tag: GpsTime,
    /// Base receiver clock bias estimated from its code, s (true time = tag − bias).
    pub base_clock_s: f64,
    /// Rover receiver clock bias estimated from its code, s.
    pub rover_clock_s: f64,
    /// Blocks of `obs`: for each configured frequency with a reference, phase then code.
    pub groups: Vec<DdGroup>,
    /// The double differences.
    pub obs: Vec<DdObs>,
    /// The single differences, every satellite of every group (the reference included), in the order of `sats`
    /// per kind: all phase SDs of a frequency, then its code SDs.
    pub sds: Vec<SdObs>,
    /// Every (satellite, frequency) used, references included.
    pub sats: Vec<SatStatus>,
    /// (satellite, frequency) used at the previous formed epoch and not any more.
    pub lost: Vec<(SatId, FreqId)>,
    /// Reference changes at this epoch.
    pub reference_changes: Vec<ReferenceChange>,
    /// DD covariance R = D Q_SD Dᵀ, dense row-major `n × n`, `n = obs.len()`, m².
    pub covariance_m2: Vec<f64>,
    /// Common satellites above the mask (with ephemeris and the first signal's code at both receivers).
    pub n_common: usize,
    /// Satellites observed at the base / at the rover with a usable geometry (before the mask).
    pub n_base_sats: usize,
    /// Satellites observed at the rover with a usable geometry (before the mask).
    pub n_rover_sats: usize,
}

impl Default for DdEpoch {
    fn default() -> Self {
        DdEpoch::with_capacity(0)
    }
}

impl DdEpoch {
    /// An empty epoch whose buffers hold `max_dd` double differences (and their covariance) without growing.
    pub fn with_capacity(max_dd: usize) -> Self {
        DdEpoch {
            time: GpsTime::EPOCH,
            base_tag: GpsTime::EPOCH,
            rover_tag: GpsTime::EPOCH,
            base_clock_s: 0.0,
            rover_clock_s: 0.0,
            groups: Vec::with_capacity(16),
            obs: Vec::with_capacity(max_dd),
            sds: Vec::with_capacity(max_dd + 16),
            sats: Vec::with_capacity(max_dd / 2 + 8),
            lost: Vec::with_capacity(16),
            reference_changes: Vec::with_capacity(8),
            covariance_m2: Vec::with_capacity(max_dd * max_dd),
            n_common: 0,
            n_base_sats: 0,
            n_rover_sats: 0,
        }
    }

    /// Number of double differences.
    pub fn len(&self) -> usize {
        self.obs.len()
    }
    /// True when there is no double difference.
    pub fn is_empty(&self) -> bool {
        self.obs.is_empty()
    }
    /// Covariance element (i, j), m².
    pub fn cov(&self, i: usize, j: usize) -> f64 {
        self.covariance_m2[i * self.obs.len() + j]
    }
    /// Number of phase DDs.
    pub fn n_phase(&self) -> usize {
        self.obs.iter().filter(|o| o.kind == DdKind::Phase).count()
    }
    /// Number of code DDs.
    pub fn n_code(&self) -> usize {
        self.obs.iter().filter(|o| o.kind == DdKind::Code).count()
    }
    /// The group of `freq` and `kind`, if formed.
    pub fn group(&self, freq: FreqId, kind: DdKind) -> Option<&DdGroup> {
        self.groups.iter().find(|g| g.freq == freq && g.kind == kind)
    }
    /// The reference satellite of `freq`, if any.
    pub fn reference(&self, freq: FreqId) -> Option<SatId> {
        self.groups.iter().find(|g| g.freq == freq).map(|g| g.reference)
    }
    /// The DD of `pair` and `kind`, if present.
    pub fn find(&self, pair: PairId, kind: DdKind) -> Option<&DdObs> {
        self.group(pair.freq, kind)
            .filter(|g| g.reference == pair.reference)
            .and_then(|g| self.obs[g.range()].iter().find(|o| o.pair.sat == pair.sat))
    }
    /// The SD o−c of `sat` on `freq` and `kind`, m.
    pub fn sd(&self, sat: SatId, freq: FreqId, kind: DdKind) -> Option<&SdObs> {
        self.sd_from(0, sat, freq, kind).map(|(_, s)| s)
    }
    /// [`Self::sd`] searching from index `hint` on (then from the start): with `hint` one past the previous
    /// find, a walk through the satellites in their order finds each at once (the SDs of a frequency are
    /// stored by kind, each in satellite order). Returns the index with the SD.
    pub fn sd_from(&self, hint: usize, sat: SatId, freq: FreqId, kind: DdKind) -> Option<(usize, &SdObs)> {
        let hint = hint.min(self.sds.len());
        let (head, tail) = self.sds.split_at(hint);
        let is = |s: &&SdObs| s.sat == sat && s.freq == freq && s.kind == kind;
        match tail.iter().position(|s| is(&s)) {
            Some(i) => Some((hint + i, &tail[i])),
            None => head.iter().position(|s| is(&s)).map(|i| (i, &head[i])),
        }
    }
    /// The DD o−c of satellite `sat` against **any** satellite `reference` of the same frequency, from the
    /// single differences, m: `SD(sat) − SD(reference)`. This is what keeps a per-satellite series continuous
    /// whichever reference the filter uses.
    pub fn omc_against(&self, reference: SatId, sat: SatId, freq: FreqId, kind: DdKind) -> Option<f64> {
        Some(self.sd(sat, freq, kind)?.omc_m - self.sd(reference, freq, kind)?.omc_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sd_from` finds what `sd` finds, from every hint, including absent SDs.
    #[test]
    fn sd_from_is_sd_from_any_hint() {
        let mut dd = DdEpoch::with_capacity(16);
        for freq in [FreqId::GPS_L1, FreqId::GPS_L2] {
            for kind in [DdKind::Phase, DdKind::Code] {
                for prn in [3u8, 7, 11, 19] {
                    let omc_m = f64::from(prn) + if kind == DdKind::Code { 0.5 } else { 0.0 };
                    dd.sds.push(SdObs { sat: SatId::gps(prn), freq, kind, omc_m, variance_m2: 1.0 });
                }
            }
        }
        for hint in 0..=dd.sds.len() + 2 {
            for freq in [FreqId::GPS_L1, FreqId::GPS_L2, FreqId::GPS_L5] {
                for kind in [DdKind::Phase, DdKind::Code] {
                    for prn in [3u8, 5, 7, 11, 19] {
                        let sat = SatId::gps(prn);
                        let a = dd.sd(sat, freq, kind);
                        let b = dd.sd_from(hint, sat, freq, kind);
                        assert_eq!(a, b.map(|(_, s)| s), "hint {hint} {freq} {kind:?} G{prn}");
                        if let Some((i, s)) = b {
                            assert_eq!(&dd.sds[i], s);
                        }
                    }
                }
            }
        }
    }
}
