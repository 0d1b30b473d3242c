//! Observation types: one receiver's epoch, per satellite its signals keyed by RINEX-3 code.

use crate::{CoreError, GpsTime, SatId};
use std::fmt;

/// A RINEX-3 observation code: type letter (`C` code, `L` phase, `D` Doppler, `S` signal strength),
/// band digit and attribute, e.g. `C1C`, `L2W`. Stored as three ASCII bytes (no allocation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct ObsCode(pub [u8; 3]);

/// What an observation code measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObsKind {
    /// Pseudorange, m.
    Code,
    /// Carrier phase, cycles.
    Phase,
    /// Doppler, Hz.
    Doppler,
    /// Carrier-to-noise density, dB-Hz.
    Snr,
}

impl ObsCode {
    /// Constructs from a string such as `"C1C"`.
    pub fn new(s: &str) -> Result<Self, CoreError> {
        let b = s.as_bytes();
        if b.len() != 3
            || !matches!(b[0], b'C' | b'L' | b'D' | b'S')
            || !b[1].is_ascii_digit()
            || !b[2].is_ascii_alphanumeric()
        {
            return Err(CoreError::InvalidObsCode(s.to_string()));
        }
        Ok(ObsCode([b[0], b[1], b[2]]))
    }
    /// What it measures.
    pub fn kind(self) -> ObsKind {
        match self.0[0] {
            b'C' => ObsKind::Code,
            b'L' => ObsKind::Phase,
            b'D' => ObsKind::Doppler,
            _ => ObsKind::Snr,
        }
    }
    /// The band digit as an ASCII byte (`b'1'`, `b'2'`, `b'5'`, ...).
    pub fn band(self) -> u8 {
        self.0[1]
    }
    /// The tracking attribute as an ASCII byte (`b'C'`, `b'W'`, ...).
    pub fn attribute(self) -> u8 {
        self.0[2]
    }
    /// The code as a `&str`.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.0).unwrap_or("???")
    }
}

impl fmt::Display for ObsCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One observed value with its RINEX flags.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsValue {
    /// The value: m (code), cycles (phase), Hz (Doppler), dB-Hz (SNR).
    pub value: f64,
    /// Loss-of-lock indicator (bit 0: slip possible; bit 1: half-cycle ambiguity), if given.
    pub lli: Option<u8>,
    /// Signal-strength indicator 1–9, if given.
    pub snr: Option<u8>,
}

/// One satellite's observations at an epoch.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SatObs {
    /// The satellite.
    pub sat: SatId,
    /// Its signals, keyed by RINEX-3 code (a short vector: a handful of codes per satellite).
    pub signals: Vec<(ObsCode, ObsValue)>,
}

impl SatObs {
    /// The value of one code, if observed.
    pub fn get(&self, code: ObsCode) -> Option<&ObsValue> {
        self.signals.iter().find(|(c, _)| *c == code).map(|(_, v)| v)
    }
    /// The first observed code of `kind` on `band` whose attribute is in `attributes` (in that priority order).
    ///
    /// One pass over the signals: of those of `kind` and `band`, the one whose attribute ranks first in
    /// `attributes` (the first such signal on a tie, as [`Self::get`] finds it), instead of one scan of the
    /// signals per attribute tried.
    pub fn find(&self, kind: u8, band: u8, attributes: &[u8]) -> Option<(ObsCode, &ObsValue)> {
        let mut best: Option<(usize, ObsCode, &ObsValue)> = None;
        for (code, v) in &self.signals {
            if code.0[0] != kind || code.0[1] != band {
                continue;
            }
            let Some(rank) = attributes.iter().position(|&a| a == code.0[2]) else { continue };
            if best.is_none_or(|(r, _, _)| rank < r) {
                best = Some((rank, *code, v));
                if rank == 0 {
                    break;
                }
            }
        }
        best.map(|(_, code, v)| (code, v))
    }
}

/// RINEX epoch flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum EpochFlag {
    /// 0: OK.
    Ok,
    /// 1: power failure since the previous epoch.
    PowerFailure,
    /// 2–5: event records (antenna moving, new site, header information, external event).
    Event(u8),
    /// 6: cycle-slip records.
    CycleSlip,
}

impl EpochFlag {
    /// From the RINEX digit.
    pub fn from_digit(d: u8) -> Self {
        match d {
            0 => EpochFlag::Ok,
            1 => EpochFlag::PowerFailure,
            6 => EpochFlag::CycleSlip,
            n => EpochFlag::Event(n),
        }
    }
}

/// One receiver's observation epoch.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsEpoch {
    /// Time tag as written in the file (receiver time, read as GPST).
    pub time: GpsTime,
    /// Epoch flag.
    pub flag: EpochFlag,
    /// Receiver clock offset written in the file, s, if any.
    pub clock_offset_s: Option<f64>,
    /// Satellites observed, sorted by [`SatId`].
    pub sats: Vec<SatObs>,
}

impl ObsEpoch {
    /// Asks the CPU to start loading this epoch's records (the satellite list and every satellite's signals)
    /// into its caches, without waiting for them; values are not touched. For a consumer that processes epochs
    /// in order: called on the next epoch while it works on the current one, it overlaps the cache misses of
    /// the next epoch's first reads (the records of a file parsed beforehand are long out of cache when their
    /// turn comes: ≈ 1.3 µs of an `rtkwave` engine epoch on the UPC pair, one allocation per satellite).
    /// Nothing on targets other than x86-64.
    #[inline]
    pub fn prefetch(&self) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            const LINE: usize = 64;
            let lines = |p: *const i8, bytes: usize| {
                for off in (0..bytes).step_by(LINE) {
                    // SAFETY: a prefetch reads nothing and cannot fault; `p + off` stays inside the allocation
                    // (off < bytes, its size).
                    unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(off)) };
                }
            };
            lines(self.sats.as_ptr().cast(), std::mem::size_of_val(&self.sats[..]));
            for s in &self.sats {
                lines(s.signals.as_ptr().cast(), std::mem::size_of_val(&s.signals[..]));
            }
        }
    }

    /// The observations of one satellite, if present (binary search: `sats` is sorted).
    pub fn sat(&self, sat: SatId) -> Option<&SatObs> {
        self.sats.binary_search_by(|s| s.sat.cmp(&sat)).ok().map(|i| &self.sats[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn codes() {
        let c = ObsCode::new("L2W").unwrap();
        assert_eq!(c.kind(), ObsKind::Phase);
        assert_eq!(c.band(), b'2');
        assert_eq!(c.to_string(), "L2W");
        assert!(ObsCode::new("X1").is_err());
        assert!(ObsCode::new("Q1C").is_err());
    }

    /// `find` is the first attribute in priority order that `get` finds, over random signal lists (with
    /// repeated codes) and attribute lists.
    #[test]
    fn find_is_get_in_priority_order() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |n: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % n) as usize
        };
        let (kinds, bands, attrs) = (*b"CLDS", *b"125", *b"CWPXL");
        for _ in 0..20_000 {
            let signals: Vec<(ObsCode, ObsValue)> = (0..next(10))
                .map(|i| {
                    let code = ObsCode([kinds[next(4)], bands[next(3)], attrs[next(5)]]);
                    (code, ObsValue { value: i as f64, lli: None, snr: None })
                })
                .collect();
            let obs = SatObs { sat: crate::SatId::gps(1), signals };
            let priority: Vec<u8> = (0..next(4)).map(|_| attrs[next(5)]).collect();
            let (kind, band) = (kinds[next(4)], bands[next(3)]);
            let expected = priority.iter().find_map(|&a| {
                let code = ObsCode([kind, band, a]);
                obs.get(code).map(|v| (code, v))
            });
            assert_eq!(obs.find(kind, band, &priority), expected, "{:?} {priority:?}", obs.signals);
        }
    }
}
