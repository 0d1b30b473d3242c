//! The satellite states of one epoch, evaluated once and shared by every consumer of the epoch (the rover's
//! single point position, the base's and the rover's double-difference geometry).
//!
//! Without it each consumer solves Kepler's equation and the harmonic corrections of IS-GPS-200 Table 20-IV
//! for every satellite and every emission-time pass: about eight evaluations per satellite and epoch, ≈ 40 % of
//! the whole epoch's time (docs/PERFORMANCE.md). The emission instants of one satellite seen by two receivers
//! at the same time tag differ only by the receivers' clock offsets and ranges (≤ a few ms), so one exact
//! evaluation at a reference instant t₀ per satellite serves all of them through the second-order expansion
//!
//! r(t₀+Δ) = r₀ + v₀Δ + ½a₀Δ², v(t₀+Δ) = v₀ + a₀Δ, δt(t₀+Δ) = δt₀ + δṫ₀Δ,
//!
//! with a₀ the acceleration of the Earth-fixed frame: point mass and J₂ (e.g. Montenbruck & Gill, *Satellite
//! Orbits*, eq. 3.30), Coriolis −2ω×v and centrifugal −ω×(ω×r). The neglected terms (lunisolar and higher
//! harmonics ≈ 10⁻⁵ of a₀, the jerk |ȧ| ≈ 10⁻⁴ m/s³, the broadcast fit's own departure from dynamics) stay
//! below the f64 rounding of the exact evaluation itself (≈ 5·10⁻⁸ m, measured against it on a real record up
//! to the limit [`MAX_EXPANSION_S`]); beyond it, or for a satellite not in the table, the exact evaluation is
//! used.
//! The clock's second derivative (2·a_f2 and the relativistic term's, < 10⁻¹⁶ s/s²) gives < 10⁻²¹ s.
//!
//! t₀ is the satellite-clock emission time t_rx − P/c of the first code of the rover epoch: the true emission
//! times sought are within the satellite clock offset (≤ 1 ms) of it.
//!
//! Cost of [`EpochStates::fill`] (callgrind, UPC L1+L2, ≈ 9 satellites): 21.8 k instructions per epoch before,
//! 17.7 k after (the windowed [`EphemerisStore::select`], no re-validation of the store's records); the
//! lookups [`EpochStates::get`] are a direct index by PRN (four per satellite and epoch in the double
//! differences). Results bit-identical.
//!
//! `fill` runs in two passes (loop fission): Kepler's equation of every satellite, then every state
//! ([`broadcast`]'s `state_from_kepler`, the rest of IS-GPS-200 Table 20-IV) and acceleration, so that the CPU
//! overlaps the satellites' independent libm chains. Same operations, same bits; 19.1 k → 19.4 k instructions
//! per epoch (callgrind, UPC L1+L2 Standard), less wall time (see [`crate::spp`]'s module docs for the engine
//! epoch).
//!
//! Two library sin/cos per satellite instead of seven and an atan2 ([`broadcast`]'s module docs: Kepler's
//! iterates, ν, 2Φ, u and i by exact identities, sin/cos of ω and i₀ kept per record by the store):
//! 19.4 k → 13.7 k instructions per epoch (callgrind, UPC L1+L2 Standard, 3600 epochs); → 11.0 k with the record
//! selections kept per satellite over the interval they hold ([`EphemerisStore::select_stable`], re-selected
//! about once an hour instead of every epoch; the same records, test `cached_selections_give_the_fresh_tables`)
//! and the emission instants without `f64::round`'s library call ([`broadcast::add_seconds`]). Not bit-identical
//! (a few ulps of the unit circle, ≤ 4·10⁻⁸ m against the table as written); the UPC `.pos` of `rtkwave solve`
//! (L1, L1+L2, Standard and WAV) are identical but for one ratio printed 203.1 instead of 203.2.
//!
//! Kepler's equation of each satellite starts from a kept cold-started solution of the same record
//! ([`broadcast::eccentric_anomaly_sin_cos_near`], within ≈ 20 s of mean motion of it; a new cold start, with its
//! library sin/cos, beyond): the start's sin/cos by angle addition, one Newton iteration, accepted by the quadratic
//! bound of `broadcast`'s Newton loop; the node's sin/cos likewise from a kept library evaluation
//! (`state_from_kepler_near`, within ≈ 40 s of the node's rate). `fill` 11.0 k → 9.0 k instructions per epoch
//! (callgrind, UPC L1+L2 WAV), one library sin/cos per satellite about every 20 epochs instead of two per
//! epoch. States within ≈ 10⁻⁸ m of a fresh table's (test
//! `cached_selections_give_the_fresh_tables`); the UPC `.pos` files differ from the cold-start ones only in
//! last printed digits (a longitude by 10⁻⁹°, ratios by 0.1).

use crate::emission::{check_pseudorange, emission_time_with, Emission};
use crate::store::StableSelection;
use crate::{broadcast, EphemerisStore, OrbitError};
use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, GM_GPS_M3_S2, SPEED_OF_LIGHT_M_S, WGS84_A_M};
use rtkwave_core::{Constellation, Ecef, GpsEphemeris, GpsTime, ObsEpoch, SatId, SatState};

/// Largest |t − t₀| served by the expansion, s; the exact evaluation beyond.
pub const MAX_EXPANSION_S: f64 = 0.02;
/// Second zonal harmonic of the Earth's gravity field (EGM96 / WGS 84 J₂ = −√5·C̄₂₀).
pub const J2: f64 = 1.082_626_683_553_15e-3;

/// One satellite's state at its reference instant, with the record it came from.
#[derive(Debug, Clone, Copy)]
pub struct CachedSat {
    /// Reference instant t₀ (GPST).
    pub t_ref: GpsTime,
    /// Exact state at t₀ (ECEF of t₀; clock with the relativistic term, without T_GD).
    pub state: SatState,
    /// Acceleration in the Earth-fixed frame at t₀, m/s² (module docs).
    pub accel_m_s2: Ecef,
    /// The ephemeris record (selected at the table's [`EpochStates::t_select`]).
    pub ephemeris: GpsEphemeris,
}

/// Acceleration of a satellite in the Earth-fixed frame: point mass + J₂ gravity, Coriolis and centrifugal, m/s².
pub fn ecef_acceleration_m_s2(pos_m: &Ecef, vel_m_s: &Ecef) -> Ecef {
    let r2 = pos_m.norm_squared();
    let r = r2.sqrt();
    let mu_r3 = GM_GPS_M3_S2 / (r2 * r);
    let k = 1.5 * J2 * WGS84_A_M * WGS84_A_M / r2;
    let z2_r2 = pos_m.z * pos_m.z / r2;
    let w = EARTH_ROTATION_RAD_S;
    let gxy = -mu_r3 * (1.0 + k * (1.0 - 5.0 * z2_r2));
    let gz = -mu_r3 * (1.0 + k * (3.0 - 5.0 * z2_r2));
    Ecef::new(
        gxy * pos_m.x + 2.0 * w * vel_m_s.y + w * w * pos_m.x,
        gxy * pos_m.y - 2.0 * w * vel_m_s.x + w * w * pos_m.y,
        gz * pos_m.z,
    )
}

impl CachedSat {
    /// The state at `t` by the expansion of the module docs; `None` beyond [`MAX_EXPANSION_S`].
    pub fn state_at(&self, t: GpsTime) -> Option<SatState> {
        let dt = broadcast::seconds_between(t, self.t_ref);
        if !(dt.abs() <= MAX_EXPANSION_S) {
            return None;
        }
        let s = &self.state;
        Some(SatState {
            sat: s.sat,
            pos_m: s.pos_m + s.vel_m_s * dt + self.accel_m_s2 * (0.5 * dt * dt),
            vel_m_s: s.vel_m_s + self.accel_m_s2 * dt,
            clock_bias_s: s.clock_bias_s + s.clock_drift * dt,
            clock_drift: s.clock_drift,
        })
    }

    /// The clock bias alone at `t`, s; `None` beyond [`MAX_EXPANSION_S`].
    pub fn clock_at(&self, t: GpsTime) -> Option<f64> {
        let dt = broadcast::seconds_between(t, self.t_ref);
        (dt.abs() <= MAX_EXPANSION_S).then(|| self.state.clock_bias_s + self.state.clock_drift * dt)
    }
}

/// The per-epoch table (one per engine, refilled each epoch; no allocation once its capacity is reached).
#[derive(Debug, Clone)]
pub struct EpochStates {
    t_select: GpsTime,
    entries: Vec<CachedSat>,
    /// Kepler solution and record constants of each entry, between the two passes of [`EpochStates::fill`].
    kepler: Vec<(broadcast::KeplerState, broadcast::RecordConstants)>,
    /// GPS PRN → position in `entries` ([`NOT_CACHED`] when absent): an O(1) [`EpochStates::get`], which the
    /// double differences call four times per satellite (a binary search cost ≈ 80 instructions each).
    index: [u16; 256],
    /// GPS PRN → the last record selection and the interval it holds over ([`EphemerisStore::select_stable`]),
    /// for the store of fingerprint `selections_of`: a satellite's record is re-selected about once an hour
    /// instead of every epoch.
    selections: Vec<Option<StableSelection>>,
    selections_of: Option<u64>,
    /// GPS PRN → the last cold-started Kepler solution and its record (t_oe, M₀), to start the next epochs'
    /// from ([`broadcast::eccentric_anomaly_sin_cos_near`], within ≈ 20 s of it).
    kepler_starts: Vec<Option<KeplerStart>>,
}

/// A kept Kepler solution of one satellite (`EpochStates::kepler_starts`).
#[derive(Debug, Clone, Copy)]
struct KeplerStart {
    toe: GpsTime,
    m0_bits: u64,
    solution: broadcast::KeplerSolution,
    /// The node's sin/cos of a library evaluation ([`broadcast`]'s `state_from_kepler_near`).
    node: Option<broadcast::NodeSinCos>,
}

/// No entry for this PRN.
const NOT_CACHED: u16 = u16::MAX;

impl EpochStates {
    /// An empty table with room for `capacity` satellites.
    pub fn with_capacity(capacity: usize) -> Self {
        EpochStates {
            t_select: GpsTime::EPOCH,
            entries: Vec::with_capacity(capacity),
            kepler: Vec::with_capacity(capacity),
            index: [NOT_CACHED; 256],
            selections: vec![None; 256],
            selections_of: None,
            kepler_starts: vec![None; 256],
        }
    }

    /// Evaluates, for every GPS satellite of `epoch` with a plausible code and a usable record (selected at
    /// the epoch's time tag), the exact state at t₀ = t_rx − P/c (module docs). Satellites without are left
    /// out (consumers then fall back to the store and report its error).
    pub fn fill(&mut self, store: &EphemerisStore, epoch: &ObsEpoch) {
        self.t_select = epoch.time;
        for e in &self.entries {
            self.index[e.state.sat.prn as usize] = NOT_CACHED;
        }
        self.entries.clear();
        self.kepler.clear();
        if self.selections_of != Some(store.fingerprint()) {
            self.selections.iter_mut().for_each(|s| *s = None);
            self.kepler_starts.iter_mut().for_each(|s| *s = None);
            self.selections_of = Some(store.fingerprint());
        }
        // Two passes (loop fission): Kepler's equation of every satellite, then every state and acceleration,
        // so that the CPU overlaps the satellites' independent chains of libm calls (same bits as one pass).
        for obs in &epoch.sats {
            if obs.sat.constellation != Constellation::Gps {
                continue;
            }
            let Some(p_m) = obs
                .signals
                .iter()
                .find(|(code, v)| code.0[0] == b'C' && v.value.is_finite())
                .map(|(_, v)| v.value)
                .filter(|p| check_pseudorange(obs.sat, epoch.time, *p).is_ok())
            else {
                continue;
            };
            let cached = &mut self.selections[obs.sat.prn as usize];
            let selection = match *cached {
                Some(s) if s.holds_at(epoch.time) => s,
                _ => match store.select_stable(obs.sat, epoch.time) {
                    Ok(s) => *cached.insert(s),
                    Err(_) => {
                        *cached = None;
                        continue;
                    }
                },
            };
            let Some((eph, c)) = store.selected(&selection) else { continue };
            let t_ref = broadcast::add_seconds(epoch.time, -p_m / SPEED_OF_LIGHT_M_S);
            // The store's records were validated when it was built. Kepler's equation from the previous
            // epoch's solution of the same record (module docs).
            let start = &mut self.kepler_starts[obs.sat.prn as usize];
            let near = match start {
                Some(k) if k.toe == eph.toe && k.m0_bits == eph.m0_rad.to_bits() => Some(k.solution),
                _ => None,
            };
            let Ok((k, cold)) = broadcast::kepler_validated_near(eph, c, t_ref, near.as_ref()) else {
                *start = None;
                continue;
            };
            if let Some(solution) = cold {
                // the node's kept sin/cos are of an angle, valid for any record (checked by distance when used)
                let node = start.as_ref().and_then(|k| k.node);
                *start = Some(KeplerStart { toe: eph.toe, m0_bits: eph.m0_rad.to_bits(), solution, node });
            }
            let slot = &mut self.index[obs.sat.prn as usize];
            if *slot == NOT_CACHED && self.entries.len() < NOT_CACHED as usize {
                *slot = self.entries.len() as u16;
            }
            self.kepler.push((k, *c));
            let state = SatState {
                sat: obs.sat,
                pos_m: Ecef::zeros(),
                vel_m_s: Ecef::zeros(),
                clock_bias_s: 0.0,
                clock_drift: 0.0,
            };
            self.entries.push(CachedSat { t_ref, state, accel_m_s2: Ecef::zeros(), ephemeris: *eph });
        }
        for (e, (k, c)) in self.entries.iter_mut().zip(&self.kepler) {
            let start = &mut self.kepler_starts[e.state.sat.prn as usize];
            let node = start.as_ref().and_then(|s| s.node);
            let (state, kept) = broadcast::state_from_kepler_near(&e.ephemeris, c, e.t_ref, k, node.as_ref());
            if let (Some(kept), Some(s)) = (kept, start.as_mut()) {
                s.node = Some(kept);
            }
            e.state = state;
            e.accel_m_s2 = ecef_acceleration_m_s2(&e.state.pos_m, &e.state.vel_m_s);
        }
    }

    /// The time tag the records were selected at.
    pub fn t_select(&self) -> GpsTime {
        self.t_select
    }

    /// The satellites in the table, sorted.
    pub fn entries(&self) -> &[CachedSat] {
        &self.entries
    }

    /// The entry of `sat` (a direct index by PRN: the table holds GPS satellites only).
    #[inline]
    pub fn get(&self, sat: SatId) -> Option<&CachedSat> {
        if sat.constellation != Constellation::Gps {
            return None;
        }
        let i = self.index[sat.prn as usize];
        if i == NOT_CACHED {
            return None;
        }
        self.entries.get(i as usize)
    }

    /// The state of `sat` at `t` for a record selected at `t_select`: the expansion when the table holds the
    /// satellite for that selection time and `t` is within [`MAX_EXPANSION_S`], else `None`.
    pub fn state_at(&self, sat: SatId, t: GpsTime, t_select: GpsTime) -> Option<SatState> {
        if t_select != self.t_select {
            return None;
        }
        self.get(sat)?.state_at(t)
    }

    /// The clock bias alone of [`Self::state_at`], s.
    pub fn clock_at(&self, sat: SatId, t: GpsTime, t_select: GpsTime) -> Option<f64> {
        if t_select != self.t_select {
            return None;
        }
        self.get(sat)?.clock_at(t)
    }

    /// [`EphemerisStore::emission_state`] served from the table: the emission time by the same fixed-point
    /// iteration ([`crate::emission::emission_time_with`]) on the expanded clock, the state by the expansion; the
    /// store's exact evaluation when the table cannot serve (`t_rx` is not its selection time, the satellite is
    /// missing, or the emission is beyond [`MAX_EXPANSION_S`]).
    pub fn emission_state<'a>(
        &'a self,
        store: &'a EphemerisStore,
        sat: SatId,
        t_rx: GpsTime,
        pseudorange_m: f64,
    ) -> Result<Emission<'a>, OrbitError> {
        let entry = if t_rx == self.t_select { self.get(sat) } else { None };
        let Some(entry) = entry else { return store.emission_state(sat, t_rx, pseudorange_m) };
        check_pseudorange(sat, t_rx, pseudorange_m)?;
        let Ok(t) = emission_time_with(t_rx, pseudorange_m, |t| entry.clock_at(t).ok_or(())) else {
            return store.emission_state(sat, t_rx, pseudorange_m);
        };
        match entry.state_at(t) {
            Some(state) => Ok(Emission { state, time: t, ephemeris: &entry.ephemeris }),
            None => store.emission_state(sat, t_rx, pseudorange_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::g06_0400;

    /// The expansion against the exact IS-GPS-200 evaluation, on a real record, over the whole range served.
    #[test]
    fn expansion_matches_the_exact_evaluation() {
        let eph = g06_0400();
        let t0 = eph.toe.add_s(1234.5678);
        let exact0 = broadcast::sat_state(&eph, t0).unwrap();
        let c = CachedSat {
            t_ref: t0,
            state: exact0,
            accel_m_s2: ecef_acceleration_m_s2(&exact0.pos_m, &exact0.vel_m_s),
            ephemeris: eph,
        };
        let mut worst_2ms: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for k in -40..=40 {
            let dt = k as f64 * MAX_EXPANSION_S / 40.0;
            let t = t0.add_s(dt);
            let exact = broadcast::sat_state(&eph, t).unwrap();
            let approx = c.state_at(t).unwrap();
            let dp = (approx.pos_m - exact.pos_m).norm();
            let dv = (approx.vel_m_s - exact.vel_m_s).norm();
            let dc = (approx.clock_bias_s - exact.clock_bias_s).abs();
            // GpsTime has a 1 ns resolution: both sides see the same rounded instant.
            assert!(dv < 1e-4, "velocity error {dv} m/s at {dt} s");
            assert!(dc < 1e-18, "clock error {dc} s at {dt} s");
            worst = worst.max(dp);
            if dt.abs() <= 0.002 {
                worst_2ms = worst_2ms.max(dp);
            }
        }
        eprintln!("expansion error: {worst_2ms:.3e} m within 2 ms, {worst:.3e} m within {MAX_EXPANSION_S} s");
        // The exact evaluation itself rounds at ≈ 1e-8 m (trigonometry of 2.6e7 m radii in f64).
        assert!(worst_2ms < 1e-7, "position error {worst_2ms} m within 2 ms");
        assert!(worst < 1e-7, "position error {worst} m within {MAX_EXPANSION_S} s");
        assert!(c.state_at(t0.add_s(1.5 * MAX_EXPANSION_S)).is_none());
    }

    /// A table kept from epoch to epoch (its record selections and Kepler solutions kept) against a new table
    /// every epoch: the same records, and the same states to the rounding of the exact evaluation (the kept
    /// table starts Kepler's equation from a kept cold solution: an ulp or two of the unit circle, ≈ 10⁻⁸ m on
    /// the orbit radius), over six hours of 11 s epochs across
    /// t_oe changes, and after a change of store.
    #[test]
    fn cached_selections_give_the_fresh_tables() {
        use crate::test_support::g06_0600;
        use rtkwave_core::{EpochFlag, ObsCode, ObsValue, SatObs};
        let stores = [EphemerisStore::new(vec![g06_0400(), g06_0600()]), EphemerisStore::new(vec![g06_0600()])];
        let mut kept = EpochStates::with_capacity(4);
        let t0 = g06_0400().toe.add_s(-1800.0);
        for k in 0..2000 {
            let store = &stores[usize::from(k >= 1500)];
            let time = t0.add_s(11.0 * k as f64);
            let v = ObsValue { value: 2.2e7, lli: None, snr: None };
            let sats = vec![SatObs { sat: g06_0400().sat, signals: vec![(ObsCode::new("C1C").unwrap(), v)] }];
            let epoch = ObsEpoch { time, flag: EpochFlag::Ok, clock_offset_s: None, sats };
            let mut fresh = EpochStates::with_capacity(4);
            kept.fill(store, &epoch);
            fresh.fill(store, &epoch);
            assert_eq!(kept.entries().len(), fresh.entries().len(), "{time}");
            for (a, b) in kept.entries().iter().zip(fresh.entries()) {
                assert_eq!(a.ephemeris.iode, b.ephemeris.iode);
                let dp = (a.state.pos_m - b.state.pos_m).norm();
                assert!(dp < 5e-8, "{time}: position {dp} m apart");
                let dc = (a.state.clock_bias_s - b.state.clock_bias_s).abs();
                assert!(dc < 1e-19, "{time}: clock {dc} s apart");
            }
        }
    }

    /// Without the acceleration the error at 20 ms is ≈ ½·0.6·(0.02)² ≈ 1e-4 m: the J₂ + frame terms matter.
    #[test]
    fn acceleration_is_the_broadcast_orbits_second_derivative() {
        let eph = g06_0400();
        let t0 = eph.toe.add_s(-777.0);
        let h = 1.0;
        let s = |dt: f64| broadcast::sat_state(&eph, t0.add_s(dt)).unwrap();
        let (sm, s0, sp) = (s(-h), s(0.0), s(h));
        let numeric = (sp.pos_m - s0.pos_m * 2.0 + sm.pos_m) / (h * h);
        let model = ecef_acceleration_m_s2(&s0.pos_m, &s0.vel_m_s);
        // The broadcast fit departs from J₂ dynamics by lunisolar and higher terms (≈ 1e-5 of |a| ≈ 0.6 m/s²).
        assert!((numeric - model).norm() < 2e-5 * model.norm() + 1e-6, "numeric {numeric:?} model {model:?}");
    }
}
