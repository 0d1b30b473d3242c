//! The observation-file header: the facts later layers need ([`ObsHeader`]), read from the header
//! text directly (RINEX 2.11 §5.1 Table A1, RINEX 3.04 Table A2), and the copy of the header handed to
//! the `rinex` crate with its known pitfall defused (observation types it does not accept).
//!
//! The header is read here rather than taken from the `rinex` crate because the crate drops types it
//! does not know (`X1`), reads a blank `TIME OF FIRST OBS` system as TAI, and keeps no line numbers.

use crate::codes::{map_obs_type, rinex_crate_accepts};
use crate::fields::{field, label, parse_f64, parse_i64};
use crate::source::FileId;
use crate::timescale::{calendar_to_gps, TimeSystem};
use crate::RinexIoError;
use rtkwave_core::{Constellation, Ecef, GpsTime, ObsCode};
use std::fmt;
use std::path::Path;

/// A RINEX format version, e.g. 2.11 or 3.04.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct RinexVersion {
    /// Major version (2 or 3).
    pub major: u8,
    /// Minor version (the two digits after the point).
    pub minor: u8,
}

impl fmt::Display for RinexVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{:02}", self.major, self.minor)
    }
}

/// The observation types of one constellation, as written and as RINEX-3 codes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsTypes {
    /// The constellation.
    pub constellation: Constellation,
    /// The types in file order, as written (`C1`, `P2`, `X1`, `C1C`, ...).
    pub written: Vec<String>,
    /// The same list mapped to RINEX-3 codes ([`crate::map_obs_type`]); `None` for a type that is
    /// not an observable (e.g. `X1`, a Septentrio channel number), which is skipped.
    pub codes: Vec<Option<ObsCode>>,
}

/// Header facts of an observation file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsHeader {
    /// Format version.
    pub version: RinexVersion,
    /// CRINEX (Hatanaka) version major when the file was compressed (1 or 3).
    pub crinex: Option<u8>,
    /// Satellite system letter of the file (`G`, `R`, `E`, `C`, `J`, `S`, `M` mixed; blank read as `G`).
    pub system: char,
    /// `MARKER NAME`.
    pub marker_name: String,
    /// `MARKER NUMBER`.
    pub marker_number: String,
    /// `APPROX POSITION XYZ`, ECEF m (None when absent or all zero).
    pub approx_position_m: Option<Ecef>,
    /// `ANTENNA: DELTA H/E/N`: antenna reference point above the marker, m: [height, east, north].
    pub antenna_delta_hen_m: [f64; 3],
    /// `INTERVAL`, s.
    pub interval_s: Option<f64>,
    /// `REC # / TYPE / VERS`: serial number.
    pub receiver_number: String,
    /// `REC # / TYPE / VERS`: receiver type.
    pub receiver_type: String,
    /// `REC # / TYPE / VERS`: firmware version.
    pub receiver_version: String,
    /// `ANT # / TYPE`: serial number.
    pub antenna_number: String,
    /// `ANT # / TYPE`: antenna type (IGS name, with radome).
    pub antenna_type: String,
    /// Time system of the time tags.
    pub time_system: TimeSystem,
    /// `TIME OF FIRST OBS`, GPST. Can be stale (the UPC files of 2010 say 00:00 for data from 05:00):
    /// the epochs are the authority, [`crate::ObsWarning::HeaderFirstObsMismatch`] says when they differ.
    pub time_of_first_obs: Option<GpsTime>,
    /// `TIME OF LAST OBS`, GPST (optional in the format).
    pub time_of_last_obs: Option<GpsTime>,
    /// `LEAP SECONDS` (GPS − UTC), s.
    pub leap_seconds: Option<i32>,
    /// Observation types per constellation (RINEX 2: the one list, mapped for each system the file
    /// may hold).
    pub obs_types: Vec<ObsTypes>,
    /// Number of header lines (including the CRINEX lines of a compressed file).
    pub lines: usize,
}

impl ObsHeader {
    /// The RINEX-3 observable codes of `constellation`, in file order (non-observables left out).
    pub fn codes(&self, constellation: Constellation) -> Vec<ObsCode> {
        self.obs_types
            .iter()
            .find(|t| t.constellation == constellation)
            .map(|t| t.codes.iter().flatten().copied().collect())
            .unwrap_or_default()
    }
}

/// The constellations a RINEX-2 type list applies to, from the file's system letter.
fn rinex2_systems(system: char) -> Vec<Constellation> {
    use Constellation::*;
    match system {
        'R' => vec![Glonass],
        'E' => vec![Galileo],
        'S' => vec![Sbas],
        'C' => vec![BeiDou],
        'J' => vec![Qzss],
        'M' => vec![Gps, Glonass, Galileo, BeiDou, Qzss, Sbas],
        _ => vec![Gps],
    }
}

/// The parsed header plus the header text to hand to the `rinex` crate.
pub(crate) struct ParsedHeader {
    pub header: ObsHeader,
    /// Header text (CRINEX lines removed, unaccepted types renamed), ending with END OF HEADER + `\n`.
    pub patched: String,
    /// Byte offset of the first body line in the source text.
    pub body_offset: usize,
}

/// Reads an observation header from `text` (the whole file), identified by `id`.
pub(crate) fn parse_obs_header(path: &Path, text: &str, id: &FileId) -> Result<ParsedHeader, RinexIoError> {
    let err = |line: usize, detail: String| RinexIoError::Header { path: path.to_path_buf(), line, detail };
    let system = if id.system_letter == ' ' { 'G' } else { id.system_letter };
    let blank_ts = if system == 'R' { TimeSystem::Utc } else { TimeSystem::Gps };
    let mut h = ObsHeader {
        version: RinexVersion { major: id.major, minor: id.minor },
        crinex: id.crinex,
        system,
        marker_name: String::new(),
        marker_number: String::new(),
        approx_position_m: None,
        antenna_delta_hen_m: [0.0; 3],
        interval_s: None,
        receiver_number: String::new(),
        receiver_type: String::new(),
        receiver_version: String::new(),
        antenna_number: String::new(),
        antenna_type: String::new(),
        time_system: blank_ts,
        time_of_first_obs: None,
        time_of_last_obs: None,
        leap_seconds: None,
        obs_types: Vec::new(),
        lines: 0,
    };
    let mut patched = String::with_capacity(4096);
    let mut offset = 0usize;
    let mut done = false;
    let mut first_obs_raw: Option<(usize, String)> = None;
    let mut last_obs_raw: Option<(usize, String)> = None;
    // RINEX 3 continuation lines of SYS / # / OBS TYPES carry no system letter.
    let mut current_sys: Option<(Constellation, usize)> = None; // (system, declared count)
    let mut v2_types: Vec<String> = Vec::new();
    let mut v2_declared: Option<usize> = None;
    for (i, raw_line) in text.split_inclusive('\n').enumerate() {
        let line_no = i + 1;
        offset += raw_line.len();
        let line = raw_line.trim_end_matches(['\n', '\r']);
        let lab = label(line);
        h.lines = line_no;
        if lab.starts_with("CRINEX") {
            continue;
        }
        let mut out = line.to_string();
        match lab {
            "MARKER NAME" => h.marker_name = field(line, 0, 60).trim().to_string(),
            "MARKER NUMBER" => h.marker_number = field(line, 0, 20).trim().to_string(),
            "REC # / TYPE / VERS" => {
                h.receiver_number = field(line, 0, 20).trim().to_string();
                h.receiver_type = field(line, 20, 20).trim().to_string();
                h.receiver_version = field(line, 40, 20).trim().to_string();
            }
            "ANT # / TYPE" => {
                h.antenna_number = field(line, 0, 20).trim().to_string();
                h.antenna_type = field(line, 20, 20).trim().to_string();
            }
            "APPROX POSITION XYZ" => {
                let v: Vec<Option<f64>> = (0..3).map(|k| parse_f64(field(line, 14 * k, 14))).collect();
                match (v[0], v[1], v[2]) {
                    (Some(x), Some(y), Some(z)) => {
                        if x != 0.0 || y != 0.0 || z != 0.0 {
                            h.approx_position_m = Some(Ecef::new(x, y, z));
                        }
                    }
                    _ => return Err(err(line_no, format!("unreadable APPROX POSITION XYZ {:?}", field(line, 0, 42)))),
                }
            }
            "ANTENNA: DELTA H/E/N" => {
                for k in 0..3 {
                    h.antenna_delta_hen_m[k] = parse_f64(field(line, 14 * k, 14)).ok_or_else(|| {
                        err(line_no, format!("unreadable ANTENNA: DELTA H/E/N {:?}", field(line, 0, 42)))
                    })?;
                }
            }
            "INTERVAL" => {
                h.interval_s = parse_f64(field(line, 0, 10)).filter(|v| *v > 0.0);
            }
            "LEAP SECONDS" => h.leap_seconds = parse_i64(field(line, 0, 6)).map(|v| v as i32),
            "TIME OF FIRST OBS" => {
                let sys = field(line, 48, 3);
                h.time_system = TimeSystem::from_header(sys, blank_ts)
                    .ok_or_else(|| err(line_no, format!("unknown time system {sys:?} in TIME OF FIRST OBS")))?;
                first_obs_raw = Some((line_no, line.to_string()));
            }
            "TIME OF LAST OBS" => last_obs_raw = Some((line_no, line.to_string())),
            "# / TYPES OF OBSERV" if id.major == 2 => {
                if v2_declared.is_none() {
                    v2_declared = parse_i64(field(line, 0, 6)).map(|n| n.max(0) as usize);
                }
                let mut bytes = out.clone().into_bytes();
                for k in 0..9 {
                    let t = field(line, 6 + 6 * k, 6).trim();
                    if t.is_empty() {
                        continue;
                    }
                    if !rinex_crate_accepts(t) {
                        rename_for_crate(&mut bytes, 6 + 6 * k, 6, t).map_err(|d| err(line_no, d))?;
                    }
                    v2_types.push(t.to_string());
                }
                out = String::from_utf8(bytes).unwrap_or(out);
            }
            "SYS / # / OBS TYPES" if id.major == 3 => {
                let letter = field(line, 0, 1).chars().next().unwrap_or(' ');
                if letter != ' ' {
                    let c = Constellation::from_letter(letter).ok_or_else(|| {
                        err(line_no, format!("unknown satellite system {letter:?} in SYS / # / OBS TYPES"))
                    })?;
                    let n = parse_i64(field(line, 3, 3))
                        .ok_or_else(|| err(line_no, "unreadable number of observation types".into()))?;
                    current_sys = Some((c, n.max(0) as usize));
                    h.obs_types.push(ObsTypes { constellation: c, written: Vec::new(), codes: Vec::new() });
                }
                let Some((c, _)) = current_sys else {
                    return Err(err(line_no, "SYS / # / OBS TYPES continuation without a system".into()));
                };
                let mut bytes = out.clone().into_bytes();
                let entry = h.obs_types.last_mut().expect("pushed above");
                for k in 0..13 {
                    let t = field(line, 7 + 4 * k, 3).trim();
                    if t.is_empty() {
                        continue;
                    }
                    if !rinex_crate_accepts(t) {
                        rename_for_crate(&mut bytes, 7 + 4 * k, 3, t).map_err(|d| err(line_no, d))?;
                    }
                    entry.written.push(t.to_string());
                    entry.codes.push(map_obs_type(3, c, t));
                }
                out = String::from_utf8(bytes).unwrap_or(out);
            }
            "END OF HEADER" => done = true,
            _ => {}
        }
        patched.push_str(&out);
        patched.push('\n');
        if done {
            break;
        }
    }
    if !done {
        return Err(err(h.lines, "no END OF HEADER line".into()));
    }
    if id.major == 2 {
        if let Some(n) = v2_declared {
            if n != v2_types.len() {
                return Err(err(h.lines, format!("# / TYPES OF OBSERV declares {n} types, {} listed", v2_types.len())));
            }
        }
        for c in rinex2_systems(system) {
            let codes = v2_types.iter().map(|t| map_obs_type(2, c, t)).collect();
            h.obs_types.push(ObsTypes { constellation: c, written: v2_types.clone(), codes });
        }
    }
    if h.obs_types.iter().all(|t| t.written.is_empty()) {
        return Err(err(h.lines, "no observation types in the header".into()));
    }
    let read_time = |(line_no, line): (usize, String)| -> Result<GpsTime, RinexIoError> {
        let y = parse_i64(field(&line, 0, 6));
        let mo = parse_i64(field(&line, 6, 6));
        let d = parse_i64(field(&line, 12, 6));
        let hh = parse_i64(field(&line, 18, 6));
        let mi = parse_i64(field(&line, 24, 6));
        let s = parse_f64(field(&line, 30, 13));
        let bad = || err(line_no, format!("unreadable time {:?}", field(&line, 0, 43).trim()));
        match (y, mo, d, hh, mi, s) {
            (Some(y), Some(mo), Some(d), Some(hh), Some(mi), Some(s))
                if (1980..=2200).contains(&y) && (0..=255).contains(&mo) && (0..=255).contains(&d) =>
            {
                calendar_to_gps(
                    h.time_system,
                    y as i32,
                    mo as u8,
                    d as u8,
                    hh.clamp(0, 255) as u8,
                    mi.clamp(0, 255) as u8,
                    s,
                )
                .ok_or_else(bad)
            }
            _ => Err(bad()),
        }
    };
    h.time_of_first_obs = first_obs_raw.map(read_time).transpose()?;
    h.time_of_last_obs = last_obs_raw.map(read_time).transpose()?;
    Ok(ParsedHeader { header: h, patched, body_offset: offset })
}

/// Renames an observation type the `rinex` crate would drop (`X1` → `W1`, read by the crate as a
/// "power" observable that is skipped on conversion), keeping the column layout.
fn rename_for_crate(bytes: &mut [u8], start: usize, width: usize, t: &str) -> Result<(), String> {
    if !(2..=3).contains(&t.len()) {
        return Err(format!("observation type {t:?} is neither a RINEX-2 nor a RINEX-3 type"));
    }
    // The type is right-justified in RINEX 2 (width 6) and left-justified in RINEX 3 (width 3).
    let field_bytes = &bytes[start..(start + width).min(bytes.len())];
    let pos = field_bytes.iter().position(|b| !b.is_ascii_whitespace()).ok_or("blank type")?;
    bytes[start + pos] = b'W';
    Ok(())
}
