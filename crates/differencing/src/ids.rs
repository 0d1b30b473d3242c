//! Identities: a carrier frequency of a constellation ([`FreqId`]), the two observables ([`DdKind`]) and the
//! stable key of a double difference ([`PairId`]).

use rtkwave_core::{Constellation, SatId};
use std::fmt;

/// A carrier frequency of one constellation, named by its RINEX-3 band digit (`b'1'` for GPS L1, `b'2'` for
/// L2, ...). Reference satellites are chosen per `FreqId`, and double differences are only formed inside one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FreqId {
    /// Constellation.
    pub constellation: Constellation,
    /// RINEX-3 band digit as an ASCII byte (`b'1'`, `b'2'`, `b'5'`, ...).
    pub band: u8,
}

impl FreqId {
    /// GPS L1.
    pub const GPS_L1: FreqId = FreqId { constellation: Constellation::Gps, band: b'1' };
    /// GPS L2.
    pub const GPS_L2: FreqId = FreqId { constellation: Constellation::Gps, band: b'2' };
    /// GPS L5.
    pub const GPS_L5: FreqId = FreqId { constellation: Constellation::Gps, band: b'5' };

    /// Carrier frequency, Hz ([`rtkwave_core::constants::carrier_hz`]); `None` where rtkwave has none
    /// (GLONASS FDMA, BeiDou).
    pub fn carrier_hz(self) -> Option<f64> {
        rtkwave_core::constants::carrier_hz(self.constellation, self.band)
    }

    /// Wavelength λ = c / f, m. The common carriers' quotients are compile-time constants (the same IEEE
    /// division, so the same bits): the engine asks several times per observation and epoch.
    #[inline]
    pub fn wavelength_m(self) -> Option<f64> {
        use rtkwave_core::constants::{GPS_L1_HZ, GPS_L2_HZ, GPS_L5_HZ, SPEED_OF_LIGHT_M_S};
        const L1_M: f64 = SPEED_OF_LIGHT_M_S / GPS_L1_HZ;
        const L2_M: f64 = SPEED_OF_LIGHT_M_S / GPS_L2_HZ;
        const L5_M: f64 = SPEED_OF_LIGHT_M_S / GPS_L5_HZ;
        match self.carrier_hz()? {
            f if f == GPS_L1_HZ => Some(L1_M),
            f if f == GPS_L2_HZ => Some(L2_M),
            f if f == GPS_L5_HZ => Some(L5_M),
            f => Some(SPEED_OF_LIGHT_M_S / f),
        }
    }
}

impl fmt::Display for FreqId {
    /// `GL1`, `GL2`, `EL5`, ... (system letter, `L`, band digit).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}L{}", self.constellation.letter(), self.band as char)
    }
}

/// The observable of a difference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DdKind {
    /// Carrier phase (observed in cycles, differenced in metres).
    Phase,
    /// Pseudorange, m.
    Code,
}

impl fmt::Display for DdKind {
    /// `CP` or `PR`, as RTKLIB names them.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DdKind::Phase => "CP",
            DdKind::Code => "PR",
        })
    }
}

/// The stable key of one double difference: `DD(reference, sat) = SD(sat) − SD(reference)` on `freq`, where
/// `SD(s) = obs_rover(s) − obs_base(s)`.
///
/// The key does not change while the reference satellite of `freq` stays the same; when the reference changes,
/// [`PairId::rereferenced`] and [`crate::rereference()`] give the new key and re-express a series so that it stays
/// continuous (`DD(r2, s) = DD(r1, s) − DD(r1, r2)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PairId {
    /// Reference satellite (the one subtracted).
    pub reference: SatId,
    /// The other satellite.
    pub sat: SatId,
    /// Frequency.
    pub freq: FreqId,
}

impl PairId {
    /// The key of the same satellite under a new reference `new_reference`: `(new_reference, sat)`, or, for the
    /// pair whose satellite *is* the new reference, `(new_reference, old reference)`.
    pub fn rereferenced(self, new_reference: SatId) -> PairId {
        let sat = if self.sat == new_reference { self.reference } else { self.sat };
        PairId { reference: new_reference, sat, freq: self.freq }
    }
}

impl fmt::Display for PairId {
    /// `G05-G12 GL1` (reference first).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}-{} {}", self.reference, self.sat, self.freq)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_wavelengths() {
        let p = PairId { reference: SatId::gps(5), sat: SatId::gps(12), freq: FreqId::GPS_L1 };
        assert_eq!(p.to_string(), "G05-G12 GL1");
        assert!((FreqId::GPS_L1.wavelength_m().unwrap() - 0.190_293_672_798_365).abs() < 1e-12);
        assert!((FreqId::GPS_L2.wavelength_m().unwrap() - 0.244_210_213_424_568).abs() < 1e-12);
        let glo = FreqId { constellation: Constellation::Glonass, band: b'1' };
        assert!(glo.wavelength_m().is_none());
        assert_eq!(p.rereferenced(SatId::gps(7)).to_string(), "G07-G12 GL1");
        assert_eq!(p.rereferenced(SatId::gps(12)).to_string(), "G12-G05 GL1");
    }

    /// The constant wavelengths are the run-time quotient c / f bit for bit, for every carrier rtkwave has.
    #[test]
    fn wavelengths_are_the_quotients() {
        use Constellation::*;
        for constellation in [Gps, Qzss, Galileo, Glonass, BeiDou, Sbas] {
            for band in *b"125678" {
                let f = FreqId { constellation, band };
                let quotient = f.carrier_hz().map(|hz| rtkwave_core::constants::SPEED_OF_LIGHT_M_S / hz);
                assert_eq!(f.wavelength_m().map(f64::to_bits), quotient.map(f64::to_bits), "{f}");
            }
        }
    }
}
