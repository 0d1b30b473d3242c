//! The set of broadcast ephemerides of a navigation file, indexed per satellite, and the choice of the record
//! to use at a given time.
//!
//! Selection rule (the usual post-processing practice, e.g. RTKLIB `seleph`, made explicit):
//! 1. only healthy records (SV health = 0, IS-GPS-200 §20.3.3.3.1.4) whose parameters describe an orbit;
//! 2. only records inside their curve-fit interval: |t − t_oe| ≤ fit/2 + margin, where the fit interval is the
//!    record's (IS-GPS-200 §20.3.3.4.3.1; a value of 0, or 1 used as the "fit flag", means 4 h, so the limit is
//!    2 h plus [`SelectionPolicy::fit_margin_s`]);
//! 3. among those, records whose IODC and IODE agree (8 LSBs of IODC = IODE, IS-GPS-200 §20.3.4.4) are preferred
//!    over inconsistent ones (a record caught during an upload);
//! 4. then the nearest t_oe; on a tie the earlier t_oe (the one a receiver would already have).
//!
//! Queries allocate nothing: the records live in one vector sorted by (satellite, t_oe) and a per-satellite
//! index (direct, by constellation and PRN) gives each satellite's slice; [`EphemerisStore::select`] applies
//! the rule to the t_oe window that can qualify (a binary search), with the full scan's result (tested): 440
//! → 115 instructions per call on a day's brdc file.

use crate::broadcast::RecordConstants;
use crate::{broadcast, OrbitError};
use rtkwave_core::{GpsEphemeris, GpsTime, SatId, SatState};

/// Tunables of [`EphemerisStore::select`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelectionPolicy {
    /// Accepted excess over half the fit interval, s (default 300 s: covers t_oe values a few seconds or minutes
    /// off the even hour that some uploads carry).
    pub fit_margin_s: f64,
    /// Accept unhealthy satellites (never by default).
    pub allow_unhealthy: bool,
}

impl Default for SelectionPolicy {
    fn default() -> Self {
        SelectionPolicy { fit_margin_s: 300.0, allow_unhealthy: false }
    }
}

/// Per-satellite index entry: the satellite and its records' range in the sorted vector.
#[derive(Debug, Clone, Copy)]
struct Slot {
    sat: SatId,
    start: usize,
    end: usize,
    /// Largest acceptance limit (half fit interval + margin) over the satellite's records, s; NaN when the
    /// policy's margin is NaN (then no record can be excluded by time and [`EphemerisStore::select`] scans all).
    max_limit_s: f64,
}

/// Rows of the direct satellite index: one per constellation (`Constellation as usize`).
const INDEX_CONSTELLATIONS: usize = 7;
/// Columns of the direct satellite index: every `u8` PRN.
const INDEX_PRNS: usize = 256;
/// No slot for this satellite.
const NO_SLOT: u32 = u32::MAX;

fn index_of(sat: SatId) -> usize {
    (sat.constellation as usize) * INDEX_PRNS + sat.prn as usize
}

/// Broadcast ephemerides indexed per satellite.
#[derive(Debug, Clone)]
pub struct EphemerisStore {
    records: Vec<GpsEphemeris>,
    /// The [`RecordConstants`] of each record (sin/cos of ω and i₀, A, n, …: evaluated once, not per call).
    constants: Vec<RecordConstants>,
    slots: Vec<Slot>,
    /// `index_of(sat)` → position in `slots` ([`NO_SLOT`] when none): O(1) instead of a binary search.
    slot_index: Vec<u32>,
    policy: SelectionPolicy,
    dropped_invalid: usize,
    dropped_duplicate: usize,
}

/// Half of the record's curve-fit interval, s (0 or the flag value 1 → 4 h).
pub fn half_fit_interval_s(eph: &GpsEphemeris) -> f64 {
    let hours = if eph.fit_interval_h.is_finite() && eph.fit_interval_h > 1.0 { eph.fit_interval_h } else { 4.0 };
    hours * 1800.0
}

/// Whether IODC and IODE of a record agree (IS-GPS-200 §20.3.4.4: the 8 LSBs of IODC equal IODE).
pub fn iod_consistent(eph: &GpsEphemeris) -> bool {
    eph.iodc & 0xFF == eph.iode
}

impl EphemerisStore {
    /// Builds the store with the default [`SelectionPolicy`].
    pub fn new(records: Vec<GpsEphemeris>) -> Self {
        Self::with_policy(records, SelectionPolicy::default())
    }

    /// Builds the store. Records that cannot describe an orbit (see [`broadcast::validate`]) are dropped and
    /// counted ([`Self::dropped_invalid`]); exact repeats of a record (same satellite, t_oe, IODE, IODC, t_oc —
    /// the same upload read from several receivers or subframe repetitions) are kept once.
    pub fn with_policy(records: Vec<GpsEphemeris>, policy: SelectionPolicy) -> Self {
        let n_in = records.len();
        let mut records: Vec<GpsEphemeris> = records.into_iter().filter(|e| broadcast::validate(e).is_ok()).collect();
        let dropped_invalid = n_in - records.len();
        records.sort_by_key(|a| (a.sat, a.toe, a.toc, a.iode, a.iodc));
        let n_valid = records.len();
        records.dedup_by(|b, a| {
            a.sat == b.sat && a.toe == b.toe && a.toc == b.toc && a.iode == b.iode && a.iodc == b.iodc
        });
        let dropped_duplicate = n_valid - records.len();
        let mut slots: Vec<Slot> = Vec::new();
        for (i, r) in records.iter().enumerate() {
            match slots.last_mut() {
                Some(s) if s.sat == r.sat => s.end = i + 1,
                _ => slots.push(Slot { sat: r.sat, start: i, end: i + 1, max_limit_s: f64::NEG_INFINITY }),
            }
        }
        let mut slot_index = vec![NO_SLOT; INDEX_CONSTELLATIONS * INDEX_PRNS];
        for (k, slot) in slots.iter_mut().enumerate() {
            slot_index[index_of(slot.sat)] = k as u32;
            for r in &records[slot.start..slot.end] {
                let limit = half_fit_interval_s(r) + policy.fit_margin_s;
                slot.max_limit_s = if limit.is_nan() { f64::NAN } else { slot.max_limit_s.max(limit) };
            }
        }
        let constants = records.iter().map(RecordConstants::new).collect();
        EphemerisStore { records, constants, slots, slot_index, policy, dropped_invalid, dropped_duplicate }
    }

    /// The selection policy in force.
    pub fn policy(&self) -> SelectionPolicy {
        self.policy
    }

    /// Number of records kept.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether no record was kept.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Records dropped because their parameters cannot describe an orbit.
    pub fn dropped_invalid(&self) -> usize {
        self.dropped_invalid
    }

    /// Exact repeats dropped.
    pub fn dropped_duplicate(&self) -> usize {
        self.dropped_duplicate
    }

    /// The satellites that have at least one record, in order.
    pub fn satellites(&self) -> impl Iterator<Item = SatId> + '_ {
        self.slots.iter().map(|s| s.sat)
    }

    /// All records of one satellite, sorted by t_oe (empty if none).
    pub fn records(&self, sat: SatId) -> &[GpsEphemeris] {
        match self.slot(sat) {
            Some(s) => &self.records[s.start..s.end],
            None => &[],
        }
    }

    fn slot(&self, sat: SatId) -> Option<&Slot> {
        let k = *self.slot_index.get(index_of(sat))?;
        (k != NO_SLOT).then(|| &self.slots[k as usize])
    }

    /// The record to use for `sat` at GPS time `t` (module docs give the rule).
    ///
    /// Only records with |t − t_oe| ≤ the satellite's largest acceptance limit can qualify, and the records are
    /// sorted by t_oe: a binary search finds that window (typically 2–3 of a day's 12–13 records) and the rule
    /// is applied to it in the same order as to the whole slice, so the choice (ties included) is the full
    /// scan's. When no record qualifies the full scan runs, for the error's details.
    pub fn select(&self, sat: SatId, t: GpsTime) -> Result<&GpsEphemeris, OrbitError> {
        self.select_index(sat, t).map(|i| &self.records[i])
    }

    /// [`Self::select`] with the record's [`RecordConstants`] (what [`broadcast::sat_state`] would compute
    /// from it, kept by the store).
    pub fn select_with_constants(
        &self,
        sat: SatId,
        t: GpsTime,
    ) -> Result<(&GpsEphemeris, &RecordConstants), OrbitError> {
        self.select_index(sat, t).map(|i| (&self.records[i], &self.constants[i]))
    }

    /// [`Self::select`] as an index in `records`.
    fn select_index(&self, sat: SatId, t: GpsTime) -> Result<usize, OrbitError> {
        let Some(slot) = self.slot(sat) else { return Err(OrbitError::NoEphemeris { sat, time: t }) };
        let recs = &self.records[slot.start..slot.end];
        let max = slot.max_limit_s;
        if !max.is_nan() {
            let lo = recs.partition_point(|e| broadcast::seconds_between(t, e.toe) > max);
            let mut best: Option<(usize, (bool, f64))> = None;
            for (i, eph) in recs.iter().enumerate().skip(lo) {
                let dt = broadcast::seconds_between(t, eph.toe);
                if dt < -max {
                    break;
                }
                if eph.health != 0 && !self.policy.allow_unhealthy {
                    continue;
                }
                if dt.abs() > half_fit_interval_s(eph) + self.policy.fit_margin_s {
                    continue;
                }
                let key = (!iod_consistent(eph), dt.abs());
                if !matches!(best, Some((_, k)) if k <= key) {
                    best = Some((i, key));
                }
            }
            if let Some((i, _)) = best {
                return Ok(slot.start + i);
            }
        }
        self.select_scan(sat, t, recs).map(|i| slot.start + i)
    }

    /// [`Self::select`] by a scan of all of the satellite's records (`recs`, non-empty), with the error details;
    /// the index in `recs`.
    fn select_scan(&self, sat: SatId, t: GpsTime, recs: &[GpsEphemeris]) -> Result<usize, OrbitError> {
        // Key: (inconsistent IOD, |t − toe|); smaller is better; strict comparison keeps the earlier toe on ties.
        let mut best: Option<(usize, (bool, f64))> = None;
        let mut nearest_healthy: Option<(f64, f64)> = None;
        for (i, eph) in recs.iter().enumerate() {
            if eph.health != 0 && !self.policy.allow_unhealthy {
                continue;
            }
            let dt = crate::broadcast::seconds_between(t, eph.toe);
            let limit = half_fit_interval_s(eph) + self.policy.fit_margin_s;
            if !matches!(nearest_healthy, Some((d, _)) if d.abs() <= dt.abs()) {
                nearest_healthy = Some((dt, limit));
            }
            if dt.abs() > limit {
                continue;
            }
            let key = (!iod_consistent(eph), dt.abs());
            if !matches!(best, Some((_, k)) if k <= key) {
                best = Some((i, key));
            }
        }
        match best {
            Some((i, _)) => Ok(i),
            None => Err(OrbitError::NoUsableEphemeris {
                sat,
                time: t,
                count: recs.len(),
                nearest_healthy_dt_s: nearest_healthy.map(|(d, _)| d),
                limit_s: nearest_healthy.map_or(half_fit_interval_s(&recs[0]) + self.policy.fit_margin_s, |(_, l)| l),
            }),
        }
    }

    /// The state of `sat` at GPS time `t` from the selected record ([`broadcast::sat_state`]).
    pub fn sat_state(&self, sat: SatId, t: GpsTime) -> Result<SatState, OrbitError> {
        let (eph, c) = self.select_with_constants(sat, t)?;
        broadcast::sat_state_validated(eph, c, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{g06_0400, g06_0600};

    fn at(tow: f64) -> GpsTime {
        GpsTime::from_week_tow(1575, tow)
    }

    /// The windowed selection against the full scan, over a day in 37 s steps, with records of mixed fit
    /// intervals, health, IOD consistency, duplicated t_oe and gaps: the same record (the same reference) or
    /// the same error every time.
    #[test]
    fn windowed_selection_is_the_full_scan() {
        let base = g06_0400();
        let mut recs = Vec::new();
        for (k, hours) in [0.0, 2.0, 4.0, 6.0, 7.5, 10.0, 12.0, 16.0, 16.0, 20.0, 30.0].iter().enumerate() {
            let mut e = base;
            e.toe = at(0.0).add_s(hours * 3600.0);
            e.toc = e.toe;
            e.fit_interval_h = [0.0, 4.0, 6.0, 1.0, 8.0, 4.0, 2.0, 4.0, 4.0, 12.0, 4.0][k];
            e.health = u32::from(k == 5);
            e.iode = 10 + k as u32;
            e.iodc = if k == 7 { 999 } else { e.iode };
            recs.push(e);
        }
        for policy in [
            SelectionPolicy::default(),
            SelectionPolicy { fit_margin_s: 0.0, allow_unhealthy: true },
            SelectionPolicy { fit_margin_s: f64::INFINITY, allow_unhealthy: false },
            SelectionPolicy { fit_margin_s: f64::NAN, allow_unhealthy: false },
        ] {
            let store = EphemerisStore::with_policy(recs.clone(), policy);
            let recs = store.records(base.sat);
            assert_eq!(recs.len(), 11);
            for i in 0..(40 * 3600 / 37) {
                let t = at(0.0).add_s(-3.0 * 3600.0 + 37.0 * i as f64);
                match (store.select(base.sat, t), store.select_scan(base.sat, t, recs).map(|i| &recs[i])) {
                    (Ok(a), Ok(b)) => assert!(std::ptr::eq(a, b), "{t}: toe {} vs {}", a.toe, b.toe),
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                    (a, b) => panic!("{t}: {a:?} vs {b:?}"),
                }
            }
        }
    }

    #[test]
    fn nearest_toe_and_ties() {
        let store = EphemerisStore::new(vec![g06_0600(), g06_0400(), g06_0400()]);
        assert_eq!(store.len(), 2);
        assert_eq!(store.dropped_duplicate(), 1);
        assert_eq!(store.select(SatId::gps(6), at(361_000.0)).unwrap().iode, 86);
        assert_eq!(store.select(SatId::gps(6), at(366_000.0)).unwrap().iode, 104);
        // Exactly between the two toes: the earlier one.
        assert_eq!(store.select(SatId::gps(6), at(363_600.0)).unwrap().iode, 86);
    }

    #[test]
    fn fit_interval_limits() {
        let store = EphemerisStore::new(vec![g06_0400()]);
        let sat = SatId::gps(6);
        // 2 h + 300 s margin either side of toe 360000.
        assert!(store.select(sat, at(360_000.0 + 7_500.0)).is_ok());
        assert!(store.select(sat, at(360_000.0 - 7_500.0)).is_ok());
        let err = store.select(sat, at(360_000.0 + 7_501.0)).unwrap_err();
        match err {
            OrbitError::NoUsableEphemeris { count, nearest_healthy_dt_s, limit_s, .. } => {
                assert_eq!(count, 1);
                assert_eq!(nearest_healthy_dt_s, Some(7_501.0));
                assert_eq!(limit_s, 7_500.0);
            }
            e => panic!("unexpected {e:?}"),
        }
        // A fit interval of 0 in the file means 4 h as well.
        let mut e0 = g06_0400();
        e0.fit_interval_h = 0.0;
        assert!(EphemerisStore::new(vec![e0]).select(sat, at(367_400.0)).is_ok());
        // A 6 h fit interval widens the window to 3 h.
        let mut e6 = g06_0400();
        e6.fit_interval_h = 6.0;
        assert!(EphemerisStore::new(vec![e6]).select(sat, at(360_000.0 + 11_000.0)).is_ok());
    }

    #[test]
    fn health_and_iod_consistency() {
        let sat = SatId::gps(6);
        let mut sick = g06_0400();
        sick.health = 1;
        let store = EphemerisStore::new(vec![sick, g06_0600()]);
        // The 04:00 record is nearer but unhealthy.
        assert_eq!(store.select(sat, at(361_000.0)).unwrap().iode, 104);
        let only_sick = EphemerisStore::new(vec![sick]);
        assert!(matches!(
            only_sick.select(sat, at(361_000.0)),
            Err(OrbitError::NoUsableEphemeris { nearest_healthy_dt_s: None, .. })
        ));
        let lenient =
            EphemerisStore::with_policy(vec![sick], SelectionPolicy { allow_unhealthy: true, ..Default::default() });
        assert!(lenient.select(sat, at(361_000.0)).is_ok());
        // An IODC/IODE mismatch loses against a consistent record even if nearer.
        let mut torn = g06_0400();
        torn.iodc = 87;
        let store = EphemerisStore::new(vec![torn, g06_0600()]);
        assert_eq!(store.select(sat, at(361_000.0)).unwrap().iode, 104);
        // IODC carries 10 bits; only its 8 LSBs must equal IODE.
        let mut wide = g06_0400();
        wide.iodc = 86 + 256;
        assert!(iod_consistent(&wide));
    }

    #[test]
    fn unknown_and_invalid() {
        let mut bad = g06_0400();
        bad.e = f64::NAN;
        let store = EphemerisStore::new(vec![bad]);
        assert_eq!(store.dropped_invalid(), 1);
        assert!(store.is_empty());
        assert!(matches!(store.select(SatId::gps(6), at(360_000.0)), Err(OrbitError::NoEphemeris { .. })));
        assert_eq!(store.records(SatId::gps(7)).len(), 0);
    }
}
