//! The [`Differencer`]: the reusable builder that forms a [`DdEpoch`] from a base and a rover epoch.
//!
//! Per call of [`Differencer::form`]:
//! 1. checks: epoch flags, positions, |t_rover − t_base| ≤ `max_time_offset_s`;
//! 2. per receiver, satellite geometry at its own epoch ([`crate::geometry`]) for every satellite of a
//!    configured constellation that has a code on one of its signals and a state from the source; the receiver
//!    clock is estimated from the code residuals (or taken from [`ReceiverInput::clock_bias_s`]);
//! 3. for each satellite seen at both receivers and each configured frequency, the first code and the first
//!    phase attribute that **both** receivers observe; the channels go through each receiver's
//!    [`SlipDetector`] (whatever the elevation, so a satellite under the mask keeps its continuity);
//! 4. the elevation mask ([`crate::MaskAt`]); fewer than `min_satellites` distinct satellites is an error;
//! 5. per frequency with ≥ 2 satellites: the reference ([`crate::reference::choose_reference`]); single
//!    differences rover − base of the o−c; double differences `SD(s) − SD(ref)`, phase block then code block;
//!    design rows; the covariance `R = D Q_SD Dᵀ` block by block: `R[i][j] = σ²_SD(ref) + δ_ij σ²_SD(s_i)` with
//!    `σ²_SD = σ²_rover(e_rover) + σ²_base(e_base)` and `σ² = a² + b²/sin²e (+ C/N0 term)` (RTKLIB `ddcov`,
//!    `varerr`); code and phase, and different frequencies, are uncorrelated.
//!
//! All buffers live in the differencer and in the caller's [`DdEpoch`]; after the first epochs (capacity
//! reached) a call allocates nothing.
//!
//! Cost (callgrind, `rtkwave solve` UPC L1+L2 WAV, 3600 epochs, ≈ 9 satellites): 80.1 k instructions per
//! epoch before, 53.7 k after reorganising without changing a single bit of the output (the DdEpoch of every
//! epoch of the day and the run's `.pos` were compared with the previous implementation's): the observables of
//! a satellite found in one pass over its signals ([`crate::obs_scan`]) and its `ObsEpoch` entry kept with its
//! geometry; phase and code SDs in one pass with sin(e) once per receiver and satellite; no base azimuth (not
//! reported); the base frame reused while the base does not move; the covariance written row by row instead of
//! cleared first; joined/lost by a generation table; the slip tests' medians by insertion sort.
//!
//! The geometry of a receiver's satellites (step 2) runs by loop fission: the source lookups of all satellites
//! ([`crate::geometry::emitted`]), then the Sagnac iterations of all, then the line of sight, asin and atan2 of
//! all ([`ReceiverFrame::finish_all`]), instead of one satellite's whole chain of square roots, divisions and
//! libm calls at a time, which the CPU could not overlap. Same operations per satellite, so the same bits (the
//! UPC `.pos`/`.json` of `rtkwave solve` are byte-identical); 16.6 k → 16.9 k instructions per epoch for both
//! receivers (callgrind, UPC L1+L2 Standard), less wall time (criterion `dd_form_upc_broadcast_L1+L2_cached`
//! and the engine epoch: see `rtkwave_orbit::spp`'s module docs).
//!
//! Session 4 (callgrind, `rtkwave solve` UPC L1+L2 Standard, 3600 epochs, per epoch, DD formation inlined into
//! the engine): 54.1 k → 38.4 k instructions. The common observables by a plan per pair of receiver signal
//! lists ([`crate::obs_scan::PairPlan`]: 9.0 k → 0.4 k), the slip detector's O(1) partner lookups and skipped
//! medians ([`crate::slip`]: 9.6 k → 5.6 k), the emission clock and state with one table lookup
//! ([`SatelliteSource::emission_selected`]), the noise model's sin(e) from the line of sight (no `sin`), the SD
//! model kept for the DDs, the Sagnac iteration to a 10⁻¹² s bound ([`crate::geometry`]: two passes instead of
//! three) and the emission times without `f64::round`'s library call (`rtkwave_orbit::broadcast::add_seconds`).
//! The UPC `.pos` are byte-identical with these changes but for the Sagnac bound, which moves nothing but two
//! ratios' last printed digit.

use rtkwave_core::{Ecef, EpochFlag, ObsCode, ObsEpoch, SatId, SatObs};

use crate::config::{DdConfig, MaskAt, SignalSpec};
use crate::epoch::{DdEpoch, DdGroup, DdObs, ReferenceChange, SatStatus, SdObs};
use crate::geometry::{emitted, estimate_clock_s, ReceiverFrame, SatGeometry};
use crate::ids::{DdKind, FreqId, PairId};
use crate::obs_scan::{Common, PairPlan, RankTables, SatScan};
use crate::reference::{choose_reference, Candidate};
use crate::slip::{ChannelObs, SlipDetector, SlipFlags};
use crate::source::SatelliteSource;
use crate::DifferencingError;

/// One receiver's input for an epoch.
#[derive(Debug, Clone, Copy)]
pub struct ReceiverInput<'a> {
    /// The observation epoch as read (time tag in receiver time).
    pub epoch: &'a ObsEpoch,
    /// Position, ECEF m: known for the base, the linearisation point (SPP or filter prediction) for the rover.
    pub position_m: Ecef,
    /// Receiver clock bias, s (true time = tag − bias), e.g. from an SPP. `None`: estimated from the code
    /// residuals at `position_m`. It sets the true times (matched time, Doppler test), not the geometry.
    pub clock_bias_s: Option<f64>,
}

impl<'a> ReceiverInput<'a> {
    /// Input with the clock estimated internally.
    pub fn new(epoch: &'a ObsEpoch, position_m: Ecef) -> Self {
        ReceiverInput { epoch, position_m, clock_bias_s: None }
    }
}

/// A satellite/frequency seen at both receivers this epoch.
#[derive(Debug, Clone, Copy)]
struct Member {
    sat: SatId,
    signal: usize,
    rover_geo: usize,
    base_geo: usize,
    phase_code: ObsCode,
    code_code: ObsCode,
    rover_phase_cycles: f64,
    base_phase_cycles: f64,
    rover_code_m: f64,
    base_code_m: f64,
    rover_cn0: f64,
    base_cn0: f64,
    rover_slip: Option<usize>,
    base_slip: Option<usize>,
    rover_flags: SlipFlags,
    base_flags: SlipFlags,
    in_mask: bool,
}

/// The reusable double-difference builder: configuration, reference satellites, slip-detection state and work
/// buffers. One per base/rover pair; feed it epochs in time order.
#[derive(Debug, Clone)]
pub struct Differencer {
    config: DdConfig,
    wavelengths_m: Vec<f64>,
    references: Vec<Option<SatId>>,
    base_slips: SlipDetector,
    rover_slips: SlipDetector,
    base_geo: Vec<SatGeometry>,
    rover_geo: Vec<SatGeometry>,
    /// Index in the receiver's `ObsEpoch::sats` of each geometry entry.
    base_obs: Vec<usize>,
    rover_obs: Vec<usize>,
    /// sin(max(e, 10⁻³)) of each geometry entry for the noise model ([`noise_sin_of`]).
    base_sin_el: Vec<f64>,
    rover_sin_el: Vec<f64>,
    /// The base's frame of the previous epoch (a static base keeps its position).
    base_frame: Option<ReceiverFrame>,
    /// One-pass observable lookup (`None`: per-attribute lookups, for attribute lists beyond its capacity).
    ranks: Option<RankTables>,
    rover_scan: SatScan,
    base_scan: SatScan,
    /// The choice of common observables for the receivers' current signal lists ([`PairPlan`]).
    plan: PairPlan,
    members: Vec<Member>,
    /// Per satellite of the signal being formed: its index in `members`.
    sat_members: Vec<usize>,
    /// Per satellite of the signal being formed: the single-difference model ρ − c·δt^s rover − base, m.
    sd_model: Vec<f64>,
    /// The code SDs of the signal being formed (they follow its phase SDs).
    code_sds: Vec<SdObs>,
    candidates: Vec<Candidate>,
    prev_used: Vec<(SatId, usize)>,
    cur_used: Vec<(SatId, usize)>,
    /// Per (satellite, signal) ([`used_key`]): the `generation` of the last formed epoch that used it, so that
    /// "was it used at the previous formed epoch" is a lookup rather than a search of `prev_used`.
    used_generation: Vec<u64>,
    /// Counts the formed epochs (step 5); starts at 2 so that no entry reads as used before the first.
    generation: u64,
    scratch: Vec<f64>,
}

impl Differencer {
    /// A differencer for `config` (validated).
    pub fn new(config: DdConfig) -> Result<Self, DifferencingError> {
        config.validate()?;
        let n = config.signals.len();
        let primary: Vec<usize> = (0..n)
            .map(|k| {
                let c = config.signals[k].freq.constellation;
                config.signals.iter().position(|s| s.freq.constellation == c).unwrap_or(k)
            })
            .collect();
        let wavelengths_m = config.signals.iter().map(|s| s.freq.wavelength_m().unwrap_or(f64::NAN)).collect();
        Ok(Differencer {
            wavelengths_m,
            references: vec![None; n],
            base_slips: SlipDetector::new(primary.clone()),
            rover_slips: SlipDetector::new(primary),
            base_geo: Vec::with_capacity(64),
            rover_geo: Vec::with_capacity(64),
            base_obs: Vec::with_capacity(64),
            rover_obs: Vec::with_capacity(64),
            base_sin_el: Vec::with_capacity(64),
            rover_sin_el: Vec::with_capacity(64),
            base_frame: None,
            ranks: RankTables::new(&config.signals),
            rover_scan: SatScan::new(n),
            base_scan: SatScan::new(n),
            plan: PairPlan::new(n),
            members: Vec::with_capacity(64 * n),
            sat_members: Vec::with_capacity(64),
            sd_model: Vec::with_capacity(64),
            code_sds: Vec::with_capacity(64),
            candidates: Vec::with_capacity(64),
            prev_used: Vec::with_capacity(64 * n),
            cur_used: Vec::with_capacity(64 * n),
            used_generation: vec![0; USED_CONSTELLATIONS * USED_PRNS * n],
            generation: 2,
            scratch: Vec::with_capacity(64),
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DdConfig {
        &self.config
    }

    /// The current reference satellite of `freq`, if any.
    pub fn reference(&self, freq: FreqId) -> Option<SatId> {
        let k = self.config.signals.iter().position(|s| s.freq == freq)?;
        self.references[k]
    }

    /// Forgets references, slip history and previous membership (e.g. after a data gap or a restart).
    pub fn reset(&mut self) {
        self.references.iter_mut().for_each(|r| *r = None);
        self.base_slips.reset();
        self.rover_slips.reset();
        self.prev_used.clear();
        // Nothing stored can equal the next formed epoch's generation − 1.
        self.generation += 2;
    }

    /// Forms the double differences of one matched epoch into `out` (overwritten). See the module docs for the
    /// steps. On error `out` is left cleared of observations, and the slip detectors still advance (so a
    /// skipped epoch does not break continuity).
    pub fn form<S: SatelliteSource + ?Sized>(
        &mut self,
        base: &ReceiverInput<'_>,
        rover: &ReceiverInput<'_>,
        source: &S,
        out: &mut DdEpoch,
    ) -> Result<(), DifferencingError> {
        clear_epoch(out);
        let (bt, rt) = (base.epoch.time, rover.epoch.time);
        out.base_tag = bt;
        out.rover_tag = rt;
        out.time = rt;
        let base_reset = check_receiver("base", base)?;
        let rover_reset = check_receiver("rover", rover)?;
        let offset_s = rt.diff_s(bt);
        if offset_s.abs() > self.config.max_time_offset_s {
            return Err(DifferencingError::EpochsTooFarApart {
                base: bt,
                rover: rt,
                offset_s,
                tolerance_s: self.config.max_time_offset_s,
            });
        }

        // 2. Geometry and clocks per receiver.
        let base_frame = match self.base_frame {
            Some(f) if same_position(&f.pos_m, &base.position_m) => f,
            _ => ReceiverFrame::new(base.position_m),
        };
        self.base_frame = Some(base_frame);
        let rover_frame = ReceiverFrame::new(rover.position_m);
        // The base's azimuth is not reported (SatStatus carries the rover's): not computed.
        let base_out = (&mut self.base_geo, &mut self.base_obs, &mut self.base_sin_el);
        fill_geometry(&self.config, &base_frame, false, base.epoch, rt, source, base_out);
        let rover_out = (&mut self.rover_geo, &mut self.rover_obs, &mut self.rover_sin_el);
        fill_geometry(&self.config, &rover_frame, true, rover.epoch, rt, source, rover_out);
        out.n_base_sats = self.base_geo.len();
        out.n_rover_sats = self.rover_geo.len();
        let base_clock =
            base.clock_bias_s.or_else(|| estimate_clock_s(&self.base_geo, &mut self.scratch)).unwrap_or(0.0);
        let rover_clock =
            rover.clock_bias_s.or_else(|| estimate_clock_s(&self.rover_geo, &mut self.scratch)).unwrap_or(0.0);
        out.base_clock_s = base_clock;
        out.rover_clock_s = rover_clock;
        out.time = rt.add_s(-rover_clock);

        // 3. Common satellites, signal choice, slip detection.
        self.members.clear();
        self.base_slips.begin_epoch();
        self.rover_slips.begin_epoch();
        let (mut i, mut j) = (0, 0);
        while i < self.rover_geo.len() && j < self.base_geo.len() {
            let (rs, bs) = (self.rover_geo[i].sat, self.base_geo[j].sat);
            if rs < bs {
                i += 1;
                continue;
            }
            if bs < rs {
                j += 1;
                continue;
            }
            // The geometry lists were built from the epochs' own satellite entries.
            let (ro, bo) = (&rover.epoch.sats[self.rover_obs[i]], &base.epoch.sats[self.base_obs[j]]);
            if let Some(t) = &self.ranks {
                if !self.plan.matches(ro, bo) {
                    self.rover_scan.fill(t, ro);
                    self.base_scan.fill(t, bo);
                    self.plan.rebuild((&self.rover_scan, ro), (&self.base_scan, bo));
                }
            }
            for (k, spec) in self.config.signals.iter().enumerate() {
                if spec.freq.constellation != rs.constellation {
                    continue;
                }
                let band = spec.freq.band;
                let found = match &self.ranks {
                    Some(t) => self.plan.common(t, k, band, ro, bo),
                    None => common_by_lookups(ro, bo, spec),
                };
                let Some(c) = found else { continue };
                let ((phase_code, rp, bp), (code_code, rc, bc)) = (c.phase, c.code);
                let lam = self.wavelengths_m[k];
                let ch = |phase: &rtkwave_core::ObsValue, code: f64, doppler_hz: f64| ChannelObs {
                    attribute: phase_code.0[2],
                    phase_cycles: phase.value,
                    code_m: code,
                    doppler_hz,
                    lli: phase.lli.unwrap_or(0),
                    wavelength_m: lam,
                };
                let rover_slip = self.rover_slips.observe(rs, k, ch(rp, rc.value, c.doppler_hz.0));
                let base_slip = self.base_slips.observe(bs, k, ch(bp, bc.value, c.doppler_hz.1));
                self.members.push(Member {
                    sat: rs,
                    signal: k,
                    rover_geo: i,
                    base_geo: j,
                    phase_code,
                    code_code,
                    rover_phase_cycles: rp.value,
                    base_phase_cycles: bp.value,
                    rover_code_m: rc.value,
                    base_code_m: bc.value,
                    rover_cn0: c.cn0_dbhz.0,
                    base_cn0: c.cn0_dbhz.1,
                    rover_slip,
                    base_slip,
                    rover_flags: SlipFlags::NONE,
                    base_flags: SlipFlags::NONE,
                    in_mask: false,
                });
            }
            i += 1;
            j += 1;
        }
        self.base_slips.finish_epoch(bt, bt.add_s(-base_clock), base_reset, &self.config.slips);
        self.rover_slips.finish_epoch(rt, rt.add_s(-rover_clock), rover_reset, &self.config.slips);

        // 4. Flags and mask.
        let mask = self.config.elevation_mask_rad;
        for m in self.members.iter_mut() {
            m.rover_flags = m.rover_slip.map_or(SlipFlags::NEW, |x| self.rover_slips.flags(x));
            m.base_flags = m.base_slip.map_or(SlipFlags::NEW, |x| self.base_slips.flags(x));
            let er = self.rover_geo[m.rover_geo].elevation_rad;
            let eb = self.base_geo[m.base_geo].elevation_rad;
            m.in_mask = er >= mask && (self.config.mask_at == MaskAt::Rover || eb >= mask);
        }
        let mut n_common = 0;
        let mut last: Option<SatId> = None;
        for m in self.members.iter().filter(|m| m.in_mask) {
            if last != Some(m.sat) {
                n_common += 1;
                last = Some(m.sat);
            }
        }
        out.n_common = n_common;
        if n_common == 0 {
            return Err(DifferencingError::NoCommonSatellites {
                base: bt,
                rover: rt,
                base_sats: self.base_geo.len(),
                rover_sats: self.rover_geo.len(),
            });
        }
        if n_common < self.config.min_satellites {
            return Err(DifferencingError::TooFewSatellites {
                rover: rt,
                found: n_common,
                needed: self.config.min_satellites,
            });
        }

        // 5. Per frequency: reference, SDs, DDs.
        self.cur_used.clear();
        self.generation += 1;
        for k in 0..self.config.signals.len() {
            self.form_signal(k, out);
        }
        fill_covariance(out, &mut self.scratch);
        // Lost since the previous formed epoch.
        for &(sat, k) in &self.prev_used {
            if self.used_generation[used_key(sat, k, self.references.len())] != self.generation {
                out.lost.push((sat, self.config.signals[k].freq));
            }
        }
        std::mem::swap(&mut self.prev_used, &mut self.cur_used);
        Ok(())
    }

    fn form_signal(&mut self, k: usize, out: &mut DdEpoch) {
        let freq = self.config.signals[k].freq;
        let lam = self.wavelengths_m[k];
        self.candidates.clear();
        for m in self.members.iter().filter(|m| m.signal == k && m.in_mask) {
            self.candidates.push(Candidate {
                sat: m.sat,
                elevation_rad: self.rover_geo[m.rover_geo].elevation_rad,
                slipped: (m.rover_flags | m.base_flags).breaks_continuity(),
            });
        }
        if self.candidates.len() < 2 {
            return;
        }
        let Some((reference, reason)) = choose_reference(self.references[k], &self.candidates, &self.config.reference)
        else {
            return;
        };
        if let Some(reason) = reason {
            out.reference_changes.push(ReferenceChange { freq, old: self.references[k], new: reference, reason });
        }
        self.references[k] = Some(reference);
        let w = &self.config.weighting;
        let n_signals = self.references.len();
        let sat0 = out.sats.len();
        let sd0 = out.sds.len();
        let mut ref_member = None;
        self.sat_members.clear();
        self.sd_model.clear();
        self.code_sds.clear();
        // SatStatus and SDs in satellite order, phase and code from one pass over the members (the code SDs wait
        // in `code_sds`: all phase SDs of the signal come first). sin(e) per receiver and satellite comes with
        // the geometry (`noise_sin_of`); the SD model is kept for the DDs (`sd_model`).
        for (mi, m) in self.members.iter().enumerate() {
            if m.signal != k || !m.in_mask {
                continue;
            }
            let rg = &self.rover_geo[m.rover_geo];
            let bg = &self.base_geo[m.base_geo];
            let s_rover = self.rover_sin_el[m.rover_geo];
            let s_base = self.base_sin_el[m.base_geo];
            let computed = rg.model_m() - bg.model_m();
            let var = |noise: &crate::NoiseModel, snr_c: Option<f64>, s: f64, cn0: f64| {
                let mut v = noise.variance_from_sin_m2(s);
                if let (Some(sw), Some(c)) = (w.snr, snr_c) {
                    if cn0.is_finite() {
                        v += c * c * 10f64.powf((sw.cn0_ref_dbhz - cn0) / 10.0);
                    }
                }
                v
            };
            let (phase_c, code_c) = (w.snr.map(|s| s.phase_c_m), w.snr.map(|s| s.code_c_m));
            let phase_var = var(&w.phase, phase_c, s_rover, m.rover_cn0) + var(&w.phase, phase_c, s_base, m.base_cn0);
            let code_var = var(&w.code, code_c, s_rover, m.rover_cn0) + var(&w.code, code_c, s_base, m.base_cn0);
            let phase_observed = lam * (m.rover_phase_cycles - m.base_phase_cycles);
            let code_observed = m.rover_code_m - m.base_code_m;
            out.sds.push(SdObs {
                sat: m.sat,
                freq,
                kind: DdKind::Phase,
                omc_m: phase_observed - computed,
                variance_m2: phase_var,
            });
            self.code_sds.push(SdObs {
                sat: m.sat,
                freq,
                kind: DdKind::Code,
                omc_m: code_observed - computed,
                variance_m2: code_var,
            });
            if m.sat == reference {
                ref_member = Some(*m);
            }
            out.sats.push(SatStatus {
                sat: m.sat,
                freq,
                elevation_rover_rad: rg.elevation_rad,
                elevation_base_rad: bg.elevation_rad,
                azimuth_rover_rad: rg.azimuth_rad,
                rover_flags: m.rover_flags,
                base_flags: m.base_flags,
                is_reference: m.sat == reference,
                joined: self.used_generation[used_key(m.sat, k, n_signals)] != self.generation - 1,
                phase_code: m.phase_code,
                code_code: m.code_code,
            });
            self.cur_used.push((m.sat, k));
            self.used_generation[used_key(m.sat, k, n_signals)] = self.generation;
            self.sat_members.push(mi);
            self.sd_model.push(computed);
        }
        out.sds.extend_from_slice(&self.code_sds);
        let Some(rm) = ref_member else { return };
        let n_sats = out.sats.len() - sat0;
        let ref_idx = out.sats[sat0..].iter().position(|s| s.is_reference).map_or(sat0, |p| sat0 + p);
        let rr = &self.rover_geo[rm.rover_geo];
        let br = &self.base_geo[rm.base_geo];
        let ref_model = rr.model_m() - br.model_m();
        let e_ref = rr.los;
        let el_ref = rr.elevation_rad;
        let ref_flags = rm.rover_flags | rm.base_flags;
        for (b, kind) in [DdKind::Phase, DdKind::Code].into_iter().enumerate() {
            let block = sd0 + b * n_sats;
            let start = out.obs.len();
            let sd_ref = out.sds[block + (ref_idx - sat0)];
            for q in 0..n_sats {
                let st = out.sats[sat0 + q];
                if st.is_reference {
                    continue;
                }
                let sd = out.sds[block + q];
                let m = &self.members[self.sat_members[q]];
                let rg = &self.rover_geo[m.rover_geo];
                let computed_m = self.sd_model[q] - ref_model;
                let d = e_ref - rg.los;
                out.obs.push(DdObs {
                    pair: PairId { reference, sat: st.sat, freq },
                    kind,
                    wavelength_m: lam,
                    observed_m: (sd.omc_m - sd_ref.omc_m) + computed_m,
                    computed_m,
                    design: [d.x, d.y, d.z],
                    elevation_sat_rad: st.elevation_rover_rad,
                    elevation_ref_rad: el_ref,
                    slip: st.slipped(),
                    sat_index: sat0 + q,
                });
            }
            out.groups.push(DdGroup {
                freq,
                kind,
                reference,
                reference_elevation_rad: el_ref,
                reference_flags: ref_flags,
                start,
                len: out.obs.len() - start,
            });
        }
    }
}

fn clear_epoch(out: &mut DdEpoch) {
    out.groups.clear();
    out.obs.clear();
    out.sds.clear();
    out.sats.clear();
    out.lost.clear();
    out.reference_changes.clear();
    out.covariance_m2.clear();
    out.n_common = 0;
    out.n_base_sats = 0;
    out.n_rover_sats = 0;
    out.base_clock_s = 0.0;
    out.rover_clock_s = 0.0;
}

/// Epoch flag and position checks; returns whether the receiver was reset (flag 1).
fn check_receiver(receiver: &'static str, input: &ReceiverInput<'_>) -> Result<bool, DifferencingError> {
    let p = input.position_m;
    if !(p.iter().all(|v| v.is_finite()) && p.norm() > 1.0e6) {
        return Err(DifferencingError::InvalidPosition {
            receiver,
            time: input.epoch.time,
            x_m: p.x,
            y_m: p.y,
            z_m: p.z,
        });
    }
    match input.epoch.flag {
        EpochFlag::Ok => Ok(false),
        EpochFlag::PowerFailure => Ok(true),
        flag => Err(DifferencingError::NotObservationEpoch { receiver, time: input.epoch.time, flag }),
    }
}

/// The first code of `kind` on `band` with an attribute in priority order that both satellites observe with a
/// finite value.
fn common_obs<'o>(
    rover: &'o SatObs,
    base: &'o SatObs,
    kind: u8,
    band: u8,
    attributes: &[u8],
) -> Option<(ObsCode, &'o rtkwave_core::ObsValue, &'o rtkwave_core::ObsValue)> {
    attributes.iter().find_map(|&a| {
        let code = ObsCode([kind, band, a]);
        let r = rover.get(code).filter(|v| v.value.is_finite() && v.value != 0.0)?;
        let b = base.get(code).filter(|v| v.value.is_finite() && v.value != 0.0)?;
        Some((code, r, b))
    })
}

/// The common observables of `spec` by per-attribute lookups ([`common_obs`], [`SatObs::get`]): the definition
/// that [`crate::obs_scan`] reproduces in one pass, used when its tables cannot hold the configuration.
pub(crate) fn common_by_lookups<'o>(rover: &'o SatObs, base: &'o SatObs, spec: &SignalSpec) -> Option<Common<'o>> {
    let band = spec.freq.band;
    let phase = common_obs(rover, base, b'L', band, &spec.phase_attributes)?;
    let code = common_obs(rover, base, b'C', band, &spec.code_attributes)?;
    let at_phase = |o: &SatObs, kind: u8| o.get(ObsCode([kind, band, phase.0 .0[2]])).map_or(f64::NAN, |v| v.value);
    Some(Common {
        phase,
        code,
        doppler_hz: (at_phase(rover, b'D'), at_phase(base, b'D')),
        cn0_dbhz: (at_phase(rover, b'S'), at_phase(base, b'S')),
    })
}

/// Rows of the (satellite, signal) usage table: one per constellation.
const USED_CONSTELLATIONS: usize = 7;
/// Columns: every `u8` PRN.
const USED_PRNS: usize = 256;

/// Index of (`sat`, signal `k`) in the usage table of `n_signals` signals.
#[inline]
fn used_key(sat: SatId, k: usize, n_signals: usize) -> usize {
    ((sat.constellation as usize) * USED_PRNS + sat.prn as usize) * n_signals + k
}

/// Bit-equal positions (a static base: its frame is reused).
fn same_position(a: &Ecef, b: &Ecef) -> bool {
    a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// sin(max(e, 10⁻³)), the sine of [`crate::NoiseModel::variance_m2`] ([`crate::config::noise_sin`]), of a
/// geometry: its `sin_elevation` (the up component of the line of sight, of which the elevation is the asin:
/// the same value to an ulp) above 10⁻³ rad, sin(10⁻³) below.
#[inline]
fn noise_sin_of(g: &SatGeometry) -> f64 {
    if g.elevation_rad >= 1e-3 {
        g.sin_elevation
    } else {
        crate::config::noise_sin(g.elevation_rad)
    }
}

/// Geometry of every satellite of `epoch` with a configured constellation, a code and a source state
/// (ephemeris record chosen at `t_select`, common to both receivers); with each, its index in `epoch.sats` and
/// the sine of its noise model ([`noise_sin_of`]).
fn fill_geometry<S: SatelliteSource + ?Sized>(
    config: &DdConfig,
    frame: &ReceiverFrame,
    with_azimuth: bool,
    epoch: &ObsEpoch,
    t_select: rtkwave_core::GpsTime,
    source: &S,
    (out, obs_index, sin_el): (&mut Vec<SatGeometry>, &mut Vec<usize>, &mut Vec<f64>),
) {
    out.clear();
    obs_index.clear();
    sin_el.clear();
    // Step 1 for every satellite, then steps 2 and the angles for all of them (`ReceiverFrame::finish_all`):
    // the same results as `satellite_with` one satellite at a time, computed in an order the CPU overlaps.
    for (i, so) in epoch.sats.iter().enumerate() {
        let pr = config
            .signals
            .iter()
            .filter(|s| s.freq.constellation == so.sat.constellation)
            .find_map(|s| so.find(b'C', s.freq.band, &s.code_attributes).map(|(_, v)| v.value))
            .filter(|v| v.is_finite() && *v > 0.0);
        if let Some(pr) = pr {
            if let Some(g) = emitted(source, so.sat, epoch.time, pr, t_select) {
                out.push(g);
                obs_index.push(i);
            }
        }
    }
    let mut w = 0;
    frame.finish_all(out, with_azimuth, |i, kept| {
        if kept {
            obs_index[w] = obs_index[i];
            w += 1;
        }
    });
    obs_index.truncate(w);
    sin_el.extend(out.iter().map(noise_sin_of));
}

/// R = D Q_SD Dᵀ per group (module docs), zero between groups. Groups come in pairs (phase, code) per
/// frequency over the same satellites; the SDs of a frequency are its phase SDs then its code SDs, each in the
/// order of its entries in `sats`.
///
/// The groups cover `obs` in order, so the matrix is appended row by row: per group one template row (zeros,
/// σ²_SD(ref) over the group's columns) copied for each of its rows, then the diagonal term. No clearing of the
/// n² buffer first (that memset was two thirds of the previous version's cost). `row` is scratch.
fn fill_covariance(out: &mut DdEpoch, row: &mut Vec<f64>) {
    let n = out.obs.len();
    let cov = &mut out.covariance_m2;
    cov.clear();
    let (mut sd_block, mut sat_block) = (0, 0);
    let mut in_order = true;
    'groups: for g in (0..out.groups.len()).step_by(2) {
        let n_sats = out.groups[g].len + 1;
        let ref_pos = out.sats[sat_block..sat_block + n_sats].iter().position(|s| s.is_reference).unwrap_or(0);
        for b in 0..2 {
            let Some(grp) = out.groups.get(g + b).copied() else { break };
            if grp.len == 0 {
                continue;
            }
            if cov.len() != grp.start * n || grp.start + grp.len > n {
                in_order = false;
                break 'groups;
            }
            let sds = sd_block + b * n_sats;
            let v_ref = out.sds[sds + ref_pos].variance_m2;
            row.clear();
            row.resize(n, 0.0);
            row[grp.range()].fill(v_ref);
            for i in grp.range() {
                cov.extend_from_slice(row);
                let q = out.obs[i].sat_index - sat_block;
                cov[i * n + i] += out.sds[sds + q].variance_m2;
            }
        }
        sd_block += 2 * n_sats;
        sat_block += n_sats;
    }
    if !in_order || cov.len() != n * n {
        fill_covariance_dense(out);
    }
}

/// [`fill_covariance`] for groups in any order: clear the whole matrix, then write the blocks.
fn fill_covariance_dense(out: &mut DdEpoch) {
    let n = out.obs.len();
    out.covariance_m2.clear();
    out.covariance_m2.resize(n * n, 0.0);
    let (mut sd_block, mut sat_block) = (0, 0);
    for g in (0..out.groups.len()).step_by(2) {
        let n_sats = out.groups[g].len + 1;
        let ref_pos = out.sats[sat_block..sat_block + n_sats].iter().position(|s| s.is_reference).unwrap_or(0);
        for b in 0..2 {
            let Some(grp) = out.groups.get(g + b).copied() else { break };
            let sds = sd_block + b * n_sats;
            let v_ref = out.sds[sds + ref_pos].variance_m2;
            for i in grp.range() {
                for j in grp.range() {
                    out.covariance_m2[i * n + j] = v_ref;
                }
                let q = out.obs[i].sat_index - sat_block;
                out.covariance_m2[i * n + i] += out.sds[sds + q].variance_m2;
            }
        }
        sd_block += 2 * n_sats;
        sat_block += n_sats;
    }
}
