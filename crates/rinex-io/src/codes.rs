//! Observation codes: RINEX-2 two-character types mapped to RINEX-3 three-character codes, and the
//! recognition of types that are not observables (Septentrio's `X1` channel number, ...).
//!
//! RINEX 2.11 (Gurtner & Estey 2007, §5.1) does not say which tracking mode a type comes from; the
//! mapping follows RTKLIB's `convcode` (rinex.c, 2.4.x) so that our results stay comparable with it:
//!
//! | RINEX 2 | GPS | GLONASS | Galileo | QZSS | SBAS | BeiDou |
//! |---|---|---|---|---|---|---|
//! | `C1` | C1C | C1C | C1X | C1C | C1C | – |
//! | `P1` | C1W | C1P | – | – | – | – |
//! | `L1 D1 S1` | ·1C | ·1C | ·1X | ·1C | ·1C | – |
//! | `C2` | C2X | C2C | – | C2X | – | C2I |
//! | `P2` | C2W | C2P | – | – | – | – |
//! | `L2 D2 S2` | ·2W | ·2P | – | ·2X | – | ·2I |
//! | `·5` | ·5X | – | ·5X | ·5X | ·5X | – |
//! | `·6` | – | – | ·6X | ·6X | – | ·6I |
//! | `·7` | – | – | ·7X | – | – | ·7I |
//! | `·8` | – | – | ·8X | – | – | – |
//!
//! Choices to note: `C2` is GPS L2C and maps to `C2X` (RTKLIB; gfzrnx also writes C2X when the L2C
//! component is unknown), *not* to `C2W`, so a file with both `C2` and `P2` keeps them apart. `L2` goes
//! with P2 (`L2W`), the semi-codeless tracking of the receivers that wrote RINEX 2. BeiDou in RINEX 2.12
//! drafts is rare; B1/B2/B3 (bands 2/7/6) map to the RINEX 3.02 codes `2I`/`7I`/`6I` (RTKLIB writes its
//! own internal `1X` for B1). Types with no RINEX-3 equivalent
//! (Transit `T1`/`T2`, `X1` channel numbers, unknown letters) are skipped without failing.

use rtkwave_core::{Constellation, ObsCode};

/// Maps an observation type as written in a file of RINEX `major` version to a RINEX-3 code, for a
/// satellite of `constellation`. `None`: not an observable (or none we can name): skip it.
pub fn map_obs_type(major: u8, constellation: Constellation, written: &str) -> Option<ObsCode> {
    let b = written.trim().as_bytes();
    if major >= 3 {
        return if b.len() == 3 { ObsCode::new(std::str::from_utf8(b).ok()?).ok() } else { None };
    }
    if b.len() != 2 {
        return None;
    }
    use Constellation::*;
    let (kind, band) = (b[0], b[1]);
    // P1/P2 are codes on the P(Y) (GPS) / P (GLONASS) signal.
    if kind == b'P' {
        let attr = match (constellation, band) {
            (Gps, b'1' | b'2') => b'W',
            (Glonass, b'1' | b'2') => b'P',
            _ => return None,
        };
        return Some(ObsCode([b'C', band, attr]));
    }
    if !matches!(kind, b'C' | b'L' | b'D' | b'S') {
        return None;
    }
    let code = |band: u8, attr: u8| Some(ObsCode([kind, band, attr]));
    match (constellation, band) {
        (Gps | Qzss | Sbas | Glonass, b'1') => code(b'1', b'C'),
        (Galileo, b'1') => code(b'1', b'X'),
        (Gps, b'2') if kind == b'C' => code(b'2', b'X'),
        (Gps, b'2') => code(b'2', b'W'),
        (Glonass, b'2') if kind == b'C' => code(b'2', b'C'),
        (Glonass, b'2') => code(b'2', b'P'),
        (Qzss, b'2') => code(b'2', b'X'),
        (Gps | Galileo | Qzss | Sbas, b'5') => code(b'5', b'X'),
        (Galileo, b'6' | b'7' | b'8') => code(band, b'X'),
        (Qzss, b'6') => code(b'6', b'X'),
        (BeiDou, b'2') => code(b'2', b'I'),
        (BeiDou, b'6' | b'7') => code(band, b'I'),
        _ => None,
    }
}

/// Whether the `rinex` crate accepts `written` as an observable (its `Observable::from_str` rule:
/// 2–3 characters starting with `C P L D S W`). A type it rejects is dropped from its list of header
/// codes, which shifts every following column of the records onto the wrong code (seen with the
/// Septentrio `X1` channel number): such types are renamed before the crate sees the header.
pub(crate) fn rinex_crate_accepts(written: &str) -> bool {
    let b = written.as_bytes();
    (2..=3).contains(&b.len()) && matches!(b[0].to_ascii_uppercase(), b'C' | b'P' | b'L' | b'D' | b'S' | b'W')
}

#[cfg(test)]
mod tests {
    use super::*;
    use Constellation::*;
    fn m(c: Constellation, s: &str) -> Option<String> {
        map_obs_type(2, c, s).map(|c| c.to_string())
    }
    #[test]
    fn rinex2_mapping_follows_rtklib() {
        assert_eq!(m(Gps, "C1").as_deref(), Some("C1C"));
        assert_eq!(m(Gps, "P1").as_deref(), Some("C1W"));
        assert_eq!(m(Gps, "P2").as_deref(), Some("C2W"));
        assert_eq!(m(Gps, "C2").as_deref(), Some("C2X"));
        assert_eq!(m(Gps, "L1").as_deref(), Some("L1C"));
        assert_eq!(m(Gps, "L2").as_deref(), Some("L2W"));
        assert_eq!(m(Gps, "D1").as_deref(), Some("D1C"));
        assert_eq!(m(Gps, "D2").as_deref(), Some("D2W"));
        assert_eq!(m(Gps, "S1").as_deref(), Some("S1C"));
        assert_eq!(m(Gps, "S2").as_deref(), Some("S2W"));
        assert_eq!(m(Gps, "C5").as_deref(), Some("C5X"));
        assert_eq!(m(Gps, "L5").as_deref(), Some("L5X"));
        assert_eq!(m(Glonass, "P2").as_deref(), Some("C2P"));
        assert_eq!(m(Glonass, "L2").as_deref(), Some("L2P"));
        assert_eq!(m(Glonass, "C2").as_deref(), Some("C2C"));
        assert_eq!(m(Galileo, "L7").as_deref(), Some("L7X"));
        assert_eq!(m(Gps, "T1"), None);
        assert_eq!(m(Gps, "X1"), None);
        assert_eq!(m(Galileo, "P1"), None);
        assert_eq!(map_obs_type(3, Gps, "C1C").map(|c| c.to_string()).as_deref(), Some("C1C"));
        assert_eq!(map_obs_type(3, Gps, "X1"), None);
        assert!(!rinex_crate_accepts("X1"));
        assert!(rinex_crate_accepts("C1C"));
    }
}
