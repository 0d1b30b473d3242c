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
    /// A hash of the records and the policy ([`EphemerisStore::fingerprint`]).
    fingerprint: u64,
}

/// A choice of [`EphemerisStore::select`] with the open interval of times around its `t` over which the choice
/// is the same ([`EphemerisStore::select_stable`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StableSelection {
    /// Index of the record in the store.
    pub(crate) index: usize,
    /// The choice holds for every t with `after_ns < t.nanos() < before_ns` (empty when the choice was made at
    /// a switching instant, or when the policy's margin is NaN).
    pub after_ns: i64,
    /// See `after_ns`.
    pub before_ns: i64,
}

impl StableSelection {
    /// Whether the choice holds at `t`.
    #[inline]
    pub fn holds_at(&self, t: GpsTime) -> bool {
        self.after_ns < t.nanos() && t.nanos() < self.before_ns
    }
}

/// The hash of [`EphemerisStore::fingerprint`]: every field of every record (f64 by its bits) and the policy.
fn fingerprint_of(records: &[GpsEphemeris], policy: &SelectionPolicy) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::hash::DefaultHasher::new();
    policy.fit_margin_s.to_bits().hash(&mut h);
    policy.allow_unhealthy.hash(&mut h);
    for r in records {
        (r.sat, r.toc, r.toe, r.iode, r.iodc, r.health).hash(&mut h);
        for v in [
            r.af0_s,
            r.af1,
            r.af2_per_s,
            r.crs_m,
            r.delta_n_rad_s,
            r.m0_rad,
            r.cuc_rad,
            r.e,
            r.cus_rad,
            r.sqrt_a,
            r.cic_rad,
            r.omega0_rad,
            r.cis_rad,
            r.i0_rad,
            r.crc_m,
            r.omega_rad,
            r.omega_dot_rad_s,
            r.idot_rad_s,
            r.tgd_s,
            r.ura_m,
            r.fit_interval_h,
        ] {
            v.to_bits().hash(&mut h);
        }
    }
    h.finish()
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
        let fingerprint = fingerprint_of(&records, &policy);
        EphemerisStore {
            records,
            constants,
            slots,
            slot_index,
            policy,
            dropped_invalid,
            dropped_duplicate,
            fingerprint,
        }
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

    /// A hash of every record and the policy: two stores with the same fingerprint make the same choices
    /// (up to a 64-bit hash collision), so a cache of [`StableSelection`]s can tell whether it is still valid.
    pub fn fingerprint(&self) -> u64 {
        self.fingerprint
    }

    /// The record and constants of a [`StableSelection`] made by this store (`None` for an index it does not
    /// have: a selection of another store).
    pub fn selected(&self, s: &StableSelection) -> Option<(&GpsEphemeris, &RecordConstants)> {
        Some((self.records.get(s.index)?, self.constants.get(s.index)?))
    }

    /// [`Self::select`] with the interval of times around `t` over which its choice stays the same.
    ///
    /// The choice depends on t only through the signs of t − t_oe ∓ (largest limit) (the window searched),
    /// t − t_oe ∓ (the record's limit) (its acceptance) for every record of the satellite, and of
    /// |t − t_oe_j| − |t − t_oe_k| (the nearest record) for every pair, i.e. on which side of the instants
    /// t_oe ± limit and (t_oe_j + t_oe_k)/2 t lies. The interval is the one between the nearest such instants
    /// either side of t, each widened by 2 ns against the rounding of the f64 comparisons (t differences are
    /// exact nanoseconds converted once); empty when t is within it of one. Costs a pass over the satellite's
    /// records and their pairs (≈ 10² instants a day): for a caller that selects again and again, as
    /// [`crate::EpochStates`] does once per satellite and epoch.
    pub fn select_stable(&self, sat: SatId, t: GpsTime) -> Result<StableSelection, OrbitError> {
        let index = self.select_index(sat, t)?;
        let tn = t.nanos();
        let empty = StableSelection { index, after_ns: tn, before_ns: tn };
        let Some(slot) = self.slot(sat) else { return Ok(empty) };
        let max = slot.max_limit_s;
        if !max.is_finite() {
            return Ok(empty);
        }
        const MARGIN_NS: i64 = 2;
        let (mut after, mut before) = (i64::MIN, i64::MAX);
        let mut cut = |at_ns: i64| {
            if at_ns + MARGIN_NS < tn {
                after = after.max(at_ns + MARGIN_NS);
            } else if at_ns - MARGIN_NS > tn {
                before = before.min(at_ns - MARGIN_NS);
            } else {
                (after, before) = (tn, tn);
            }
        };
        let recs = &self.records[slot.start..slot.end];
        let max_ns = (max * 1e9).round() as i64;
        for (j, r) in recs.iter().enumerate() {
            let toe = r.toe.nanos();
            let limit = half_fit_interval_s(r) + self.policy.fit_margin_s;
            if !limit.is_finite() {
                return Ok(empty);
            }
            let limit_ns = (limit * 1e9).round() as i64;
            for at in [toe - max_ns, toe + max_ns, toe - limit_ns, toe + limit_ns] {
                cut(at);
            }
            for q in &recs[j + 1..] {
                // (toe_j + toe_q)/2, rounded down; the margin covers the half nanosecond.
                let (a, b) = (toe, q.toe.nanos());
                cut(a / 2 + b / 2 + (a % 2 + b % 2) / 2);
            }
        }
        Ok(StableSelection { index, after_ns: after, before_ns: before })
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

    /// Eleven records of G06 over a day and a bit: mixed fit intervals, one unhealthy, one with inconsistent
    /// IODs, a duplicated t_oe and gaps.
    fn mixed_records() -> Vec<GpsEphemeris> {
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
        recs
    }

    /// The windowed selection against the full scan, over a day in 37 s steps, with records of mixed fit
    /// intervals, health, IOD consistency, duplicated t_oe and gaps: the same record (the same reference) or
    /// the same error every time.
    #[test]
    fn windowed_selection_is_the_full_scan() {
        let base = g06_0400();
        let recs = mixed_records();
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

    /// Every stable selection holds over its interval: at the interval's ends (inside), at random instants
    /// inside, and it is the plain selection at its own instant; over a day in 7 s steps with the records of
    /// `windowed_selection_is_the_full_scan`, for several policies. The intervals are long (re-selection about
    /// once an hour), but for the NaN margin (no interval).
    #[test]
    fn stable_selection_holds_over_its_interval() {
        let base = g06_0400();
        let recs = mixed_records();
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for policy in [
            SelectionPolicy::default(),
            SelectionPolicy { fit_margin_s: 0.0, allow_unhealthy: true },
            SelectionPolicy { fit_margin_s: f64::NAN, allow_unhealthy: false },
        ] {
            let store = EphemerisStore::with_policy(recs.clone(), policy);
            let (mut reselections, mut steps) = (0usize, 0usize);
            let mut last: Option<StableSelection> = None;
            for i in 0..(36 * 3600 / 7) {
                let t = at(0.0).add_s(-3.0 * 3600.0 + 7.0 * i as f64);
                let Ok(plain) = store.select(base.sat, t) else {
                    assert!(store.select_stable(base.sat, t).is_err());
                    continue;
                };
                steps += 1;
                if !matches!(last, Some(s) if s.holds_at(t)) {
                    reselections += 1;
                    last = store.select_stable(base.sat, t).ok();
                }
                let s = last.unwrap();
                assert!(std::ptr::eq(store.selected(&s).unwrap().0, plain), "{t}");
                if s.after_ns < s.before_ns {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    let span = (s.before_ns - s.after_ns) as u64;
                    for probe in [s.after_ns + 1, s.before_ns - 1, s.after_ns + 1 + (x % span.max(2)) as i64] {
                        let tp = t.add_s((probe - t.nanos()) as f64 / 1e9);
                        if s.holds_at(tp) {
                            let chosen = store.select(base.sat, tp).unwrap();
                            assert!(std::ptr::eq(chosen, store.selected(&s).unwrap().0), "{t} probe {tp}");
                        }
                    }
                }
            }
            if policy.fit_margin_s.is_nan() {
                assert_eq!(reselections, steps);
            } else {
                assert!(reselections * 100 < steps, "{reselections} re-selections in {steps} steps");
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
