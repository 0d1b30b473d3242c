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
                    match (a, b) {
                        (None, None) => {}
                        (Some(a), Some(b)) => {
                            found += 1;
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
                        }
                        (a, b) => panic!("{ro:?} {bo:?} signal {k}: {:?} vs {:?}", a.is_some(), b.is_some()),
                    }
                }
            }
            // Both outcomes were exercised.
            assert!(found > 200 && found < total, "{found} of {total}");
        }
    }
}
