//! GPS navigation files (RINEX 2 `N`, RINEX 3 `N` GPS or mixed) → [`GpsEphemeris`] records and the
//! header's Klobuchar coefficients.
//!
//! Our own reader: without its `nav` feature (which pulls anise and a TLS stack) the `rinex` crate 0.24
//! returns no record for RINEX 2.10 files whose header leaves the system column blank (`brdc0770.11n`)
//! and refuses some RINEX 3 headers (`N: NAVIGATION DATA  G: GPS`, Spirent). The format is small:
//!
//! - RINEX 2.11 Table A4 / RINEX 3.04 Table A6 (GPS): an epoch line (PRN, time of clock, a_f0, a_f1,
//!   a_f2) and 7 "broadcast orbit" lines of 4 fields D19.12 (`D` or `E` exponents). RINEX 2 writes the
//!   PRN as I2 and a 2-digit year with the fields from column 23 (3 leading blanks on orbit lines);
//!   RINEX 3 writes `G05 2010 03 18 05 00 00` and the fields from column 24 (4 leading blanks).
//! - Records of other systems in mixed files are skipped: a record starts at a line whose first columns
//!   are a system letter, a PRN and a 4-digit year, and runs until the next such line (so the line count
//!   of each system, 4 for GLONASS/SBAS, 5 for GLONASS in 3.05, 8 otherwise, need not be known).
//! - Klobuchar α/β: `ION ALPHA` / `ION BETA` (RINEX 2, 4 × D12.4 from column 3) or
//!   `IONOSPHERIC CORR` `GPSA` / `GPSB` (RINEX 3, 4 × D12.4 from column 6).
//!
//! Angles in the file are radians for GPS in RINEX (Table A4 gives M0, Ω0, i0, ω in radians and their
//! rates in rad/s), so no semicircle conversion is needed. Toe comes from the record's GPS week and toe
//! seconds, brought to within half a week of Toc (a record written across a week roll-over).

use crate::fields::{field, label, parse_f64, parse_i64};
use crate::header::RinexVersion;
use crate::source::{identify, load_bytes, to_text, type_text};
use crate::RinexIoError;
use rtkwave_core::{Constellation, GpsEphemeris, GpsTime, KlobucharParams, SatId};
use std::path::{Path, PathBuf};

/// A navigation record that could not be read (skipped).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NavWarning {
    /// One-based line where the record starts.
    pub line: usize,
    /// What was wrong.
    pub detail: String,
}

/// The GPS content of a navigation file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NavFile {
    /// The file read.
    pub path: PathBuf,
    /// Format version.
    pub version: RinexVersion,
    /// GPS ephemerides, sorted by satellite then time of clock; exact repeats (same satellite, Toc and
    /// IODE) are kept once.
    pub ephemerides: Vec<GpsEphemeris>,
    /// Klobuchar coefficients from the header, when both α and β are given.
    pub klobuchar: Option<KlobucharParams>,
    /// `LEAP SECONDS` of the header.
    pub leap_seconds: Option<i32>,
    /// Records of other constellations skipped.
    pub other_records: usize,
    /// GPS records that could not be read (skipped).
    pub warnings: Vec<NavWarning>,
}

/// Reads the GPS ephemerides and Klobuchar parameters of a RINEX 2 or 3 navigation file (plain or gzip).
pub fn read_nav(path: impl AsRef<Path>) -> Result<NavFile, RinexIoError> {
    let path = path.as_ref();
    let text = to_text(load_bytes(path)?);
    read_nav_text(path, &text)
}

/// Reads navigation data from the bytes of a file already in memory (plain or gzip; `path` is used in
/// messages only).
pub fn read_nav_bytes(path: &Path, bytes: Vec<u8>) -> Result<NavFile, RinexIoError> {
    let text = to_text(crate::source::decode_bytes(path, bytes)?);
    read_nav_text(path, &text)
}

/// Reads navigation data from text already in memory (`path` is used in messages only).
pub fn read_nav_text(path: &Path, text: &str) -> Result<NavFile, RinexIoError> {
    let id = identify(path, text)?;
    let is_nav = match id.major {
        2 => id.type_letter == 'N',
        _ => id.type_letter == 'N' && matches!(id.system_letter, 'G' | 'M' | ' ' | 'E' | 'R' | 'C' | 'J' | 'S' | 'I'),
    };
    if !is_nav || id.crinex.is_some() {
        return Err(RinexIoError::WrongType {
            path: path.to_path_buf(),
            expected: "GPS navigation",
            found: type_text(text),
        });
    }
    let lines: Vec<&str> = text.lines().collect();
    let mut alpha: Option<[f64; 4]> = None;
    let mut beta: Option<[f64; 4]> = None;
    let mut leap_seconds = None;
    let mut body_start = None;
    let hdr_err = |line: usize, detail: String| RinexIoError::Header { path: path.to_path_buf(), line, detail };
    let four = |line: &str, start: usize, line_no: usize| -> Result<[f64; 4], RinexIoError> {
        let mut v = [0.0; 4];
        for (k, x) in v.iter_mut().enumerate() {
            *x = parse_f64(field(line, start + 12 * k, 12))
                .ok_or_else(|| hdr_err(line_no, format!("unreadable ionosphere coefficient {}", k)))?;
        }
        Ok(v)
    };
    for (i, line) in lines.iter().enumerate() {
        let line_no = i + 1;
        match label(line) {
            "ION ALPHA" => alpha = Some(four(line, 2, line_no)?),
            "ION BETA" => beta = Some(four(line, 2, line_no)?),
            "IONOSPHERIC CORR" => match field(line, 0, 4) {
                "GPSA" => alpha = Some(four(line, 5, line_no)?),
                "GPSB" => beta = Some(four(line, 5, line_no)?),
                _ => {}
            },
            "LEAP SECONDS" => leap_seconds = parse_i64(field(line, 0, 6)).map(|v| v as i32),
            "END OF HEADER" => {
                body_start = Some(i + 1);
                break;
            }
            _ => {}
        }
    }
    let body_start = body_start.ok_or_else(|| hdr_err(lines.len(), "no END OF HEADER line".into()))?;
    let klobuchar = match (alpha, beta) {
        (Some(alpha), Some(beta)) => Some(KlobucharParams { alpha, beta }),
        _ => None,
    };

    let v3 = id.major >= 3;
    // Record starts.
    let is_start = |l: &str| -> bool {
        if v3 {
            let b = l.as_bytes();
            b.len() >= 23
                && matches!(b[0], b'G' | b'R' | b'E' | b'C' | b'J' | b'S' | b'I')
                && (b[1] == b' ' || b[1].is_ascii_digit())
                && b[2].is_ascii_digit()
                && b[3] == b' '
                && b[4..8].iter().all(|c| c.is_ascii_digit())
        } else {
            l.len() >= 22 && parse_i64(field(l, 0, 2)).is_some_and(|p| (1..=99).contains(&p))
        }
    };
    let mut ephemerides = Vec::new();
    let mut warnings = Vec::new();
    let mut other_records = 0usize;
    let mut gps_records = 0usize;
    let mut i = body_start;
    while i < lines.len() {
        if !is_start(lines[i]) {
            if !lines[i].trim().is_empty() {
                warnings.push(NavWarning { line: i + 1, detail: "line outside any record ignored".into() });
            }
            i += 1;
            continue;
        }
        let start = i;
        let mut end = i + 1;
        while end < lines.len() && !is_start(lines[end]) && end - start < 8 {
            end += 1;
        }
        let is_gps = !v3 || lines[start].starts_with('G');
        if is_gps {
            gps_records += 1;
            match parse_gps_record(&lines[start..end], v3) {
                Ok(e) => ephemerides.push(e),
                Err((k, detail)) => warnings.push(NavWarning { line: start + 1 + k, detail }),
            }
        } else {
            other_records += 1;
        }
        i = end;
    }
    if gps_records > 0 && ephemerides.is_empty() {
        let w = &warnings[warnings.len() - 1];
        return Err(RinexIoError::NavRecord { path: path.to_path_buf(), line: w.line, detail: w.detail.clone() });
    }
    ephemerides.sort_by(|a, b| a.sat.cmp(&b.sat).then(a.toc.cmp(&b.toc)).then(a.iode.cmp(&b.iode)));
    ephemerides.dedup_by(|a, b| a.sat == b.sat && a.toc == b.toc && a.iode == b.iode);
    Ok(NavFile {
        path: path.to_path_buf(),
        version: RinexVersion { major: id.major, minor: id.minor },
        ephemerides,
        klobuchar,
        leap_seconds,
        other_records,
        warnings,
    })
}

/// Parses one GPS record (epoch line + orbit lines). Error: (line index within the record, detail).
fn parse_gps_record(rec: &[&str], v3: bool) -> Result<GpsEphemeris, (usize, String)> {
    if rec.len() < 7 {
        return Err((0, format!("GPS record has {} line(s), at least 7 expected", rec.len())));
    }
    let l0 = rec[0];
    let (prn, y, mo, d, h, mi, s, f0) = if v3 {
        (
            field(l0, 1, 2),
            field(l0, 4, 4),
            field(l0, 9, 2),
            field(l0, 12, 2),
            field(l0, 15, 2),
            field(l0, 18, 2),
            field(l0, 21, 2),
            23,
        )
    } else {
        (
            field(l0, 0, 2),
            field(l0, 3, 2),
            field(l0, 6, 2),
            field(l0, 9, 2),
            field(l0, 12, 2),
            field(l0, 15, 2),
            field(l0, 17, 5),
            22,
        )
    };
    let bad_time = || (0usize, format!("unreadable time of clock {:?}", field(l0, 0, f0)));
    let prn = parse_i64(prn).filter(|p| (1..=63).contains(p)).ok_or_else(|| (0, format!("bad PRN {prn:?}")))? as u8;
    let mut year = parse_i64(y).ok_or_else(bad_time)?;
    if !v3 {
        year += if year < 80 { 2000 } else { 1900 };
    }
    let (mo, d, h, mi) = (
        parse_i64(mo).ok_or_else(bad_time)?,
        parse_i64(d).ok_or_else(bad_time)?,
        parse_i64(h).ok_or_else(bad_time)?,
        parse_i64(mi).ok_or_else(bad_time)?,
    );
    let s = parse_f64(s).ok_or_else(bad_time)?;
    if !(1980..=2200).contains(&year) || ![mo, d, h, mi].iter().all(|v| (0..=255).contains(v)) {
        return Err(bad_time());
    }
    let toc = crate::timescale::from_calendar_checked(year as i32, mo as u8, d as u8, h as u8, mi as u8, s)
        .ok_or_else(bad_time)?;
    let epoch_field = |k: usize| -> Result<f64, (usize, String)> {
        parse_f64(field(l0, f0 + 19 * k, 19)).ok_or_else(|| (0, format!("unreadable clock field {}", k + 1)))
    };
    let (af0_s, af1, af2_per_s) = (epoch_field(0)?, epoch_field(1)?, epoch_field(2)?);
    let o0 = if v3 { 4 } else { 3 };
    // orbit(line 1..=7, field 0..=3)
    let orbit = |line: usize, k: usize, required: bool| -> Result<f64, (usize, String)> {
        let text = rec.get(line).map(|l| field(l, o0 + 19 * k, 19)).unwrap_or("");
        match parse_f64(text) {
            Some(v) => Ok(v),
            None if !required && text.trim().is_empty() => Ok(0.0),
            None => Err((line, format!("unreadable broadcast orbit {line} field {} ({:?})", k + 1, text.trim()))),
        }
    };
    let as_u32 = |v: f64, line: usize, what: &str| -> Result<u32, (usize, String)> {
        if v.is_finite() && (0.0..=u32::MAX as f64).contains(&v) {
            Ok(v.round() as u32)
        } else {
            Err((line, format!("{what} {v} out of range")))
        }
    };
    let toe_s = orbit(3, 0, true)?;
    let week = orbit(5, 2, true)?;
    if !(0.0..=604_800.0).contains(&toe_s) || !(0.0..=10_000.0).contains(&week) {
        return Err((3, format!("toe {toe_s} s / week {week} out of range")));
    }
    let mut toe = GpsTime::from_week_tow(week.round() as u32, toe_s);
    let dt = toe.diff_s(toc);
    if dt > 302_400.0 {
        toe = toe.add_s(-604_800.0);
    } else if dt < -302_400.0 {
        toe = toe.add_s(604_800.0);
    }
    Ok(GpsEphemeris {
        sat: SatId { constellation: Constellation::Gps, prn },
        toc,
        af0_s,
        af1,
        af2_per_s,
        iode: as_u32(orbit(1, 0, true)?, 1, "IODE")?,
        crs_m: orbit(1, 1, true)?,
        delta_n_rad_s: orbit(1, 2, true)?,
        m0_rad: orbit(1, 3, true)?,
        cuc_rad: orbit(2, 0, true)?,
        e: orbit(2, 1, true)?,
        cus_rad: orbit(2, 2, true)?,
        sqrt_a: orbit(2, 3, true)?,
        toe,
        cic_rad: orbit(3, 1, true)?,
        omega0_rad: orbit(3, 2, true)?,
        cis_rad: orbit(3, 3, true)?,
        i0_rad: orbit(4, 0, true)?,
        crc_m: orbit(4, 1, true)?,
        omega_rad: orbit(4, 2, true)?,
        omega_dot_rad_s: orbit(4, 3, true)?,
        idot_rad_s: orbit(5, 0, true)?,
        ura_m: orbit(6, 0, true)?,
        health: as_u32(orbit(6, 1, true)?, 6, "SV health")?,
        tgd_s: orbit(6, 2, true)?,
        iodc: as_u32(orbit(6, 3, false)?, 6, "IODC")?,
        fit_interval_h: orbit(7, 1, false)?,
    })
}
