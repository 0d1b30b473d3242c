//! The observables of one satellite that the differencer needs, found by **one pass** over its signal list
//! instead of one linear [`rtkwave_core::SatObs::get`] per attribute tried (`common_obs`, Doppler and C/N0:
//! ≈ 12 scans of the list per satellite, frequency and receiver, most of the differencing's bookkeeping cost).
//!
//! For each configured signal k, the rank of an attribute in its phase and code priority lists is a table
//! lookup ([`RankTables`]); a pass over a satellite's signals records, per rank, the **first** occurrence of
//! each code (the one `get` returns) and whether its value is usable (finite, non-zero: the filter of
//! `common_obs`). The choice of [`common_phase_code`] is then the lowest rank usable at both receivers, which is
//! by construction `common_obs`'s choice (first attribute in priority order that both observe with a usable
//! value); Doppler and C/N0 are the first occurrences at the chosen phase attribute, as `get` gives them.
//!
//! Attribute lists of more than [`MAX_RANKS`] entries (never in practice: an attribute is one letter) are not
//! served here; the differencer then uses the per-attribute lookups.

use rtkwave_core::{ObsCode, ObsValue, SatObs};

use crate::config::SignalSpec;

/// Priority ranks a scan can hold (bits of a `u32` mask).
pub const MAX_RANKS: usize = 32;
/// No rank: the attribute is not in the list.
const NO_RANK: u8 = u8::MAX;
/// No signal of this constellation and band is configured.
const NO_SIGNAL: u8 = u8::MAX;

/// Per configured signal: attribute → priority rank, and (constellation, band) → signal index.
#[derive(Debug, Clone)]
pub struct RankTables {
    /// `[k][attribute]` → rank in `phase_attributes` of signal k (first position), [`NO_RANK`] if absent.
    phase: Vec<[u8; 256]>,
    /// `[k][attribute]` → rank in `code_attributes`.
    code: Vec<[u8; 256]>,
    /// `[constellation as usize][band]` → k, [`NO_SIGNAL`] if none (signals have distinct frequencies).
    signal_of: Vec<[u8; 256]>,
    /// The attribute of each phase rank, per signal.
    phase_attributes: Vec<Vec<u8>>,
    /// The attribute of each code rank, per signal.
    code_attributes: Vec<Vec<u8>>,
}

fn ranks(attributes: &[u8]) -> [u8; 256] {
    let mut t = [NO_RANK; 256];
    for (r, &a) in attributes.iter().enumerate().take(MAX_RANKS).rev() {
        t[a as usize] = r as u8;
    }
    t
}

impl RankTables {
    /// The tables of `signals`; `None` when a list is longer than [`MAX_RANKS`] or there are more than 254
    /// signals (the caller then keeps the per-attribute lookups).
    pub fn new(signals: &[SignalSpec]) -> Option<Self> {
        if signals.len() >= NO_SIGNAL as usize
            || signals.iter().any(|s| s.phase_attributes.len() > MAX_RANKS || s.code_attributes.len() > MAX_RANKS)
        {
            return None;
        }
        let mut signal_of = vec![[NO_SIGNAL; 256]; 7];
        for (k, s) in signals.iter().enumerate() {
            let slot = &mut signal_of[s.freq.constellation as usize][s.freq.band as usize];
            if *slot == NO_SIGNAL {
                *slot = k as u8;
            }
        }
        Some(RankTables {
            phase: signals.iter().map(|s| ranks(&s.phase_attributes)).collect(),
            code: signals.iter().map(|s| ranks(&s.code_attributes)).collect(),
            signal_of,
            phase_attributes: signals.iter().map(|s| s.phase_attributes.clone()).collect(),
            code_attributes: signals.iter().map(|s| s.code_attributes.clone()).collect(),
        })
    }

    /// Number of signals.
    pub fn len(&self) -> usize {
        self.phase.len()
    }

    /// True when there is no signal.
    pub fn is_empty(&self) -> bool {
        self.phase.is_empty()
    }
}

/// First occurrences of the codes of one kind on one band, by priority rank.
#[derive(Debug, Clone, Copy)]
struct Ranked {
    /// Bit r: a code of rank r was seen.
    seen: u32,
    /// Bit r: its first occurrence has a usable value.
    usable: u32,
    /// Index in the signal list of the first occurrence of rank r (valid where `seen`).
    index: [u32; MAX_RANKS],
}

impl Ranked {
    const EMPTY: Ranked = Ranked { seen: 0, usable: 0, index: [0; MAX_RANKS] };

    #[inline]
    fn record(&mut self, rank: u8, i: usize, usable: bool) {
        if rank == NO_RANK {
            return;
        }
        let bit = 1u32 << rank;
        if self.seen & bit == 0 {
            self.seen |= bit;
            self.usable |= u32::from(usable) << rank;
            self.index[rank as usize] = i as u32;
        }
    }
}

/// One satellite's codes of one configured signal at one receiver.
#[derive(Debug, Clone, Copy)]
pub struct SignalScan {
    phase: Ranked,
    code: Ranked,
    /// Doppler and C/N0 by the rank of their attribute in the **phase** list (they are looked up at the chosen
    /// phase attribute).
    doppler: Ranked,
    cn0: Ranked,
}

impl SignalScan {
    const EMPTY: SignalScan =
        SignalScan { phase: Ranked::EMPTY, code: Ranked::EMPTY, doppler: Ranked::EMPTY, cn0: Ranked::EMPTY };
}

/// The scans of one satellite at one receiver, one per configured signal (buffer reused across satellites).
#[derive(Debug, Clone)]
pub struct SatScan {
    signals: Vec<SignalScan>,
}

impl SatScan {
    /// Room for `n_signals` signals.
    pub fn new(n_signals: usize) -> Self {
        SatScan { signals: vec![SignalScan::EMPTY; n_signals] }
    }

    /// One pass over `obs`'s signal list.
    pub fn fill(&mut self, tables: &RankTables, obs: &SatObs) {
        for s in self.signals.iter_mut() {
            s.phase.seen = 0;
            s.phase.usable = 0;
            s.code.seen = 0;
            s.code.usable = 0;
            s.doppler.seen = 0;
            s.cn0.seen = 0;
        }
        let signal_of = &tables.signal_of[obs.sat.constellation as usize];
        for (i, (code, v)) in obs.signals.iter().enumerate() {
            let [kind, band, attribute] = code.0;
            let k = signal_of[band as usize];
            if k == NO_SIGNAL {
                continue;
            }
            let k = k as usize;
            let usable = v.value.is_finite() && v.value != 0.0;
            let s = &mut self.signals[k];
            match kind {
                b'L' => s.phase.record(tables.phase[k][attribute as usize], i, usable),
                b'C' => s.code.record(tables.code[k][attribute as usize], i, usable),
                b'D' => s.doppler.record(tables.phase[k][attribute as usize], i, false),
                b'S' => s.cn0.record(tables.phase[k][attribute as usize], i, false),
                _ => {}
            }
        }
    }
}

/// The phase and code both receivers observe on signal `k`, as `common_obs` chooses them: per kind, the first
/// attribute in priority order usable at both; `None` when either kind has none.
pub struct Common<'o> {
    /// Phase code and the two values (rover, base).
    pub phase: (ObsCode, &'o ObsValue, &'o ObsValue),
    /// Code (pseudorange) code and the two values.
    pub code: (ObsCode, &'o ObsValue, &'o ObsValue),
    /// Doppler at the phase attribute, Hz (rover, base; NaN when absent).
    pub doppler_hz: (f64, f64),
    /// C/N0 at the phase attribute, dB-Hz (rover, base; NaN when absent).
    pub cn0_dbhz: (f64, f64),
}

/// The common observables of signal `k` from the two receivers' scans (module docs).
pub fn common_phase_code<'o>(
    tables: &RankTables,
    k: usize,
    band: u8,
    rover: (&SatScan, &'o SatObs),
    base: (&SatScan, &'o SatObs),
) -> Option<Common<'o>> {
    let (rs, bs) = (&rover.0.signals[k], &base.0.signals[k]);
    let phase_both = rs.phase.usable & bs.phase.usable;
    if phase_both == 0 {
        return None;
    }
    let code_both = rs.code.usable & bs.code.usable;
    if code_both == 0 {
        return None;
    }
    let pr = phase_both.trailing_zeros() as usize;
    let cr = code_both.trailing_zeros() as usize;
    let value = |r: &Ranked, o: &'o SatObs, rank: usize| &o.signals[r.index[rank] as usize].1;
    let optional = |r: &Ranked, o: &SatObs| {
        if r.seen & (1 << pr) != 0 {
            o.signals[r.index[pr] as usize].1.value
        } else {
            f64::NAN
        }
    };
    let phase_attr = tables.phase_attributes[k][pr];
    let code_attr = tables.code_attributes[k][cr];
    Some(Common {
        phase: (ObsCode([b'L', band, phase_attr]), value(&rs.phase, rover.1, pr), value(&bs.phase, base.1, pr)),
        code: (ObsCode([b'C', band, code_attr]), value(&rs.code, rover.1, cr), value(&bs.code, base.1, cr)),
        doppler_hz: (optional(&rs.doppler, rover.1), optional(&bs.doppler, base.1)),
        cn0_dbhz: (optional(&rs.cn0, rover.1), optional(&bs.cn0, base.1)),
    })
}

/// One phase rank observed at both receivers: the indices of its first occurrences, and of the Doppler and
/// C/N0 at its attribute ([`NO_INDEX`] when absent).
#[derive(Debug, Clone, Copy)]
struct PhaseCandidate {
    rank: u8,
    rover: u32,
    base: u32,
    rover_doppler: u32,
    base_doppler: u32,
    rover_cn0: u32,
    base_cn0: u32,
}

/// One code rank observed at both receivers: the indices of its first occurrences.
#[derive(Debug, Clone, Copy)]
struct CodeCandidate {
    rank: u8,
    rover: u32,
    base: u32,
}

/// No such observable in the list.
const NO_INDEX: u32 = u32::MAX;

/// The candidates of one configured signal, in priority order.
#[derive(Debug, Clone, Default)]
struct SignalPlan {
    phase: Vec<PhaseCandidate>,
    code: Vec<CodeCandidate>,
}

/// [`common_phase_code`] for a pair of signal **lists** rather than of satellites: the codes a receiver reports,
/// in order, are the same for every satellite of a constellation epoch after epoch (RINEX 2 declares them once
/// per file, RINEX 3 once per system), and the choice of [`common_phase_code`] depends on a satellite only
/// through which of those values are usable. The plan of a (rover list, base list) pair, made from one
/// satellite's [`SatScan`]s, holds per signal the ranks observed at both receivers in priority order with the
/// indices of their first occurrences; for every satellite whose two lists are the same codes in the same order
/// ([`PairPlan::matches`]) the choice is then the first candidate whose two values are usable: the lowest rank
/// usable at both, exactly [`common_phase_code`]'s (test `plan_choice_is_the_scan_choice`). Two scans and a
/// rank search per satellite become a comparison of the code lists and a check of one or two values.
#[derive(Debug, Clone)]
pub struct PairPlan {
    /// The constellation and the two code lists the plan was made for (`None`: no plan yet).
    constellation: Option<rtkwave_core::Constellation>,
    rover_codes: Vec<ObsCode>,
    base_codes: Vec<ObsCode>,
    signals: Vec<SignalPlan>,
}

impl PairPlan {
    /// An empty plan for `n_signals` signals (room for the usual lists, so that re-planning does not allocate).
    pub fn new(n_signals: usize) -> Self {
        let signal = SignalPlan { phase: Vec::with_capacity(MAX_RANKS), code: Vec::with_capacity(MAX_RANKS) };
        PairPlan {
            constellation: None,
            rover_codes: Vec::with_capacity(64),
            base_codes: Vec::with_capacity(64),
            signals: vec![signal; n_signals],
        }
    }

    /// Whether the plan was made for the lists of `rover` and `base` (same constellation, same codes in the same
    /// order).
    #[inline]
    pub fn matches(&self, rover: &SatObs, base: &SatObs) -> bool {
        self.constellation == Some(rover.sat.constellation)
            && rover.sat.constellation == base.sat.constellation
            && same_codes(&self.rover_codes, rover)
            && same_codes(&self.base_codes, base)
    }

    /// Makes the plan of the lists of `rover` and `base` from their scans (`rover_scan` and `base_scan`, filled by
    /// [`SatScan::fill`] from these very satellites). Both satellites must be of one constellation.
    pub fn rebuild(&mut self, rover: (&SatScan, &SatObs), base: (&SatScan, &SatObs)) {
        let ((rsc, ro), (bsc, bo)) = (rover, base);
        self.constellation = (ro.sat.constellation == bo.sat.constellation).then_some(ro.sat.constellation);
        self.rover_codes.clear();
        self.rover_codes.extend(ro.signals.iter().map(|(c, _)| *c));
        self.base_codes.clear();
        self.base_codes.extend(bo.signals.iter().map(|(c, _)| *c));
        let index = |r: &Ranked, rank: u32| if r.seen & (1 << rank) != 0 { r.index[rank as usize] } else { NO_INDEX };
        for (k, plan) in self.signals.iter_mut().enumerate() {
            plan.phase.clear();
            plan.code.clear();
            let (rs, bs) = (&rsc.signals[k], &bsc.signals[k]);
            let mut both = rs.phase.seen & bs.phase.seen;
            while both != 0 {
                let r = both.trailing_zeros();
                both &= both - 1;
                plan.phase.push(PhaseCandidate {
                    rank: r as u8,
                    rover: rs.phase.index[r as usize],
                    base: bs.phase.index[r as usize],
                    rover_doppler: index(&rs.doppler, r),
                    base_doppler: index(&bs.doppler, r),
                    rover_cn0: index(&rs.cn0, r),
                    base_cn0: index(&bs.cn0, r),
                });
            }
            let mut both = rs.code.seen & bs.code.seen;
            while both != 0 {
                let r = both.trailing_zeros();
                both &= both - 1;
                plan.code.push(CodeCandidate {
                    rank: r as u8,
                    rover: rs.code.index[r as usize],
                    base: bs.code.index[r as usize],
                });
            }
        }
    }

    /// [`common_phase_code`] of signal `k` for two satellites whose lists the plan [`PairPlan::matches`].
    #[inline]
    pub fn common<'o>(
        &self,
        tables: &RankTables,
        k: usize,
        band: u8,
        rover: &'o SatObs,
        base: &'o SatObs,
    ) -> Option<Common<'o>> {
        let plan = &self.signals[k];
        let usable = |o: &SatObs, i: u32| {
            let v = o.signals[i as usize].1.value;
            v.is_finite() && v != 0.0
        };
        let p = plan.phase.iter().find(|c| usable(rover, c.rover) && usable(base, c.base))?;
        let c = plan.code.iter().find(|c| usable(rover, c.rover) && usable(base, c.base))?;
        let optional = |o: &SatObs, i: u32| if i == NO_INDEX { f64::NAN } else { o.signals[i as usize].1.value };
        let phase_attr = tables.phase_attributes[k][p.rank as usize];
        let code_attr = tables.code_attributes[k][c.rank as usize];
        Some(Common {
            phase: (
                ObsCode([b'L', band, phase_attr]),
                &rover.signals[p.rover as usize].1,
                &base.signals[p.base as usize].1,
            ),
            code: (
                ObsCode([b'C', band, code_attr]),
                &rover.signals[c.rover as usize].1,
                &base.signals[c.base as usize].1,
            ),
            doppler_hz: (optional(rover, p.rover_doppler), optional(base, p.base_doppler)),
            cn0_dbhz: (optional(rover, p.rover_cn0), optional(base, p.base_cn0)),
        })
    }
}

/// `obs` reports exactly the codes of `codes`, in that order.
#[inline]
fn same_codes(codes: &[ObsCode], obs: &SatObs) -> bool {
    codes.len() == obs.signals.len() && codes.iter().zip(&obs.signals).all(|(a, (b, _))| a == b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::differencer::common_by_lookups;
    use crate::DdConfig;
    use rtkwave_core::SatId;

    fn random_obs(x: &mut u64, sat: SatId) -> SatObs {
        let mut next = || {
            *x ^= *x << 13;
            *x ^= *x >> 7;
            *x ^= *x << 17;
            *x
        };
        let n = (next() % 24) as usize;
        let signals = (0..n)
            .map(|_| {
                let kind = b"LLCCDSX"[(next() % 7) as usize];
                let band = b"1125"[(next() % 4) as usize];
                let attr = b"CWXWPLQ"[(next() % 7) as usize];
                let value = [f64::NAN, 0.0, f64::INFINITY, 2.1e7, 1.1e8, -1234.5, 42.0, 7.0, 3e5]
                    [(next() % 9) as usize]
                    + (next() % 1000) as f64 * 1e-3;
                let lli = if next() % 3 == 0 { Some((next() % 4) as u8) } else { None };
                (ObsCode([kind, band, attr]), ObsValue { value, lli, snr: None })
            })
            .collect();
        SatObs { sat, signals }
    }

    /// Asserts that two choices of common observables agree: both nothing, or the same codes, the same values
    /// (the same first occurrences, by address) and the same Doppler and C/N0 bits. Returns whether one was made.
    fn assert_same_choice(a: Option<Common<'_>>, b: Option<Common<'_>>, context: impl Fn() -> String) -> bool {
        match (a, b) {
            (None, None) => false,
            (Some(a), Some(b)) => {
                assert_eq!(a.phase.0, b.phase.0);
                assert_eq!(a.code.0, b.code.0);
                for (p, q) in [(a.phase.1, b.phase.1), (a.phase.2, b.phase.2), (a.code.1, b.code.1)]
                    .into_iter()
                    .chain([(a.code.2, b.code.2)])
                {
                    assert!(std::ptr::eq(p, q));
                }
                let bits = |(u, v): (f64, f64)| (u.to_bits(), v.to_bits());
                assert_eq!(bits(a.doppler_hz), bits(b.doppler_hz));
                assert_eq!(bits(a.cn0_dbhz), bits(b.cn0_dbhz));
                true
            }
            (a, b) => panic!("{}: {:?} vs {:?}", context(), a.is_some(), b.is_some()),
        }
    }

    /// The one-pass choice against the per-attribute lookups it replaces, on random signal lists with repeated
    /// codes, unusable values (NaN, ∞, 0) and codes of unconfigured bands: the same codes, the same values (the
    /// same first occurrences) and the same Doppler and C/N0, or both nothing.
    #[test]
    fn one_pass_choice_is_the_lookups_choice() {
        let mut odd = DdConfig::gps_l1_l2();
        odd.signals.push(crate::SignalSpec::gps_l5());
        odd.signals[1].phase_attributes = b"XWWL".to_vec();
        for cfg in [DdConfig::gps_l1_l2(), odd] {
            let tables = RankTables::new(&cfg.signals).unwrap();
            let (mut rs, mut bs) = (SatScan::new(tables.len()), SatScan::new(tables.len()));
            let mut x = 0x2545_F491_4F6C_DD1D_u64;
            let (mut found, mut total) = (0, 0);
            for _ in 0..20_000 {
                let (ro, bo) = (random_obs(&mut x, SatId::gps(7)), random_obs(&mut x, SatId::gps(7)));
                rs.fill(&tables, &ro);
                bs.fill(&tables, &bo);
                for (k, spec) in cfg.signals.iter().enumerate() {
                    let a = common_phase_code(&tables, k, spec.freq.band, (&rs, &ro), (&bs, &bo));
                    let b = common_by_lookups(&ro, &bo, spec);
                    total += 1;
                    found += usize::from(assert_same_choice(a, b, || format!("{ro:?} {bo:?} signal {k}")));
                }
            }
            // Both outcomes were exercised.
            assert!(found > 200 && found < total, "{found} of {total}");
        }
    }

    /// The plan's choice against the scans' on random lists: per random pair of code lists, many satellites with
    /// those lists and random values (usable or not, repeated codes included); the same codes, the same values
    /// (the same first occurrences), the same Doppler and C/N0, or both nothing.
    #[test]
    fn plan_choice_is_the_scan_choice() {
        let cfg = DdConfig::gps_l1_l2();
        let tables = RankTables::new(&cfg.signals).unwrap();
        let (mut rs, mut bs) = (SatScan::new(tables.len()), SatScan::new(tables.len()));
        let mut plan = PairPlan::new(tables.len());
        let mut x = 0x1234_5678_9ABC_DEF1_u64;
        let (mut found, mut total) = (0, 0);
        for _ in 0..2_000 {
            let (ro0, bo0) = (random_obs(&mut x, SatId::gps(3)), random_obs(&mut x, SatId::gps(3)));
            rs.fill(&tables, &ro0);
            bs.fill(&tables, &bo0);
            plan.rebuild((&rs, &ro0), (&bs, &bo0));
            for _ in 0..20 {
                // Same codes, new values.
                let (mut ro, mut bo) = (ro0.clone(), bo0.clone());
                for o in [&mut ro, &mut bo] {
                    let fresh = random_obs(&mut x, SatId::gps(3));
                    for (i, (_, v)) in o.signals.iter_mut().enumerate() {
                        if let Some((_, w)) = fresh.signals.get(i) {
                            *v = *w;
                        }
                    }
                }
                assert!(plan.matches(&ro, &bo));
                rs.fill(&tables, &ro);
                bs.fill(&tables, &bo);
                for (k, spec) in cfg.signals.iter().enumerate() {
                    let band = spec.freq.band;
                    let a = plan.common(&tables, k, band, &ro, &bo);
                    let b = common_phase_code(&tables, k, band, (&rs, &ro), (&bs, &bo));
                    total += 1;
                    found += usize::from(assert_same_choice(a, b, || format!("signal {k}")));
                }
            }
            // Another code list does not match.
            let mut other = ro0.clone();
            other.signals.push((ObsCode([b'L', b'1', b'C']), ObsValue { value: 1.0, lli: None, snr: None }));
            assert!(!plan.matches(&other, &bo0));
        }
        assert!(found > 500 && found < total, "{found} of {total}");
    }
}
