//! Satellite identity: constellation and PRN.

use crate::CoreError;
use std::fmt;

/// A GNSS constellation, with its RINEX letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub enum Constellation {
    /// GPS (`G`).
    Gps,
    /// GLONASS (`R`).
    Glonass,
    /// Galileo (`E`).
    Galileo,
    /// BeiDou (`C`).
    BeiDou,
    /// QZSS (`J`).
    Qzss,
    /// SBAS (`S`).
    Sbas,
    /// NavIC / IRNSS (`I`).
    Irnss,
}

impl Constellation {
    /// The RINEX system letter.
    pub fn letter(self) -> char {
        match self {
            Constellation::Gps => 'G',
            Constellation::Glonass => 'R',
            Constellation::Galileo => 'E',
            Constellation::BeiDou => 'C',
            Constellation::Qzss => 'J',
            Constellation::Sbas => 'S',
            Constellation::Irnss => 'I',
        }
    }
    /// From the RINEX system letter (a blank means GPS, as RINEX 2 allows).
    pub fn from_letter(c: char) -> Option<Self> {
        Some(match c {
            'G' | ' ' => Constellation::Gps,
            'R' => Constellation::Glonass,
            'E' => Constellation::Galileo,
            'C' => Constellation::BeiDou,
            'J' => Constellation::Qzss,
            'S' => Constellation::Sbas,
            'I' => Constellation::Irnss,
            _ => return None,
        })
    }
}

/// A satellite: constellation and PRN (slot number for GLONASS).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct SatId {
    /// Constellation.
    pub constellation: Constellation,
    /// PRN (1..=63 for GPS).
    pub prn: u8,
}

impl SatId {
    /// A GPS satellite.
    pub const fn gps(prn: u8) -> Self {
        SatId { constellation: Constellation::Gps, prn }
    }
}

impl fmt::Display for SatId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{:02}", self.constellation.letter(), self.prn)
    }
}

impl std::str::FromStr for SatId {
    type Err = CoreError;
    /// Parses `G05`, `G 5` or `5` (GPS, as RINEX 2 allows).
    fn from_str(s: &str) -> Result<Self, CoreError> {
        let err = || CoreError::InvalidSatId(s.to_string());
        let mut chars = s.chars();
        let first = chars.next().ok_or_else(err)?;
        let (constellation, rest) = if first.is_ascii_digit() {
            (Constellation::Gps, s)
        } else {
            (Constellation::from_letter(first).ok_or_else(err)?, chars.as_str())
        };
        let prn: u8 = rest.trim().parse().map_err(|_| err())?;
        if prn == 0 {
            return Err(err());
        }
        Ok(SatId { constellation, prn })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn parse_and_print() {
        let s: SatId = "G05".parse().unwrap();
        assert_eq!(s, SatId::gps(5));
        assert_eq!(s.to_string(), "G05");
        assert_eq!("G 5".parse::<SatId>().unwrap(), SatId::gps(5));
        assert_eq!("E12".parse::<SatId>().unwrap().constellation, Constellation::Galileo);
        assert!("X01".parse::<SatId>().is_err());
        assert!("G".parse::<SatId>().is_err());
    }
}
