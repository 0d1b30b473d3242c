//! Loading a RINEX file as text: plain, gzip (detected by its magic bytes, not by the name), and the
//! identification of the file from its first line (`RINEX VERSION / TYPE` or `CRINEX VERS   / TYPE`).

use crate::RinexIoError;
use std::io::Read;
use std::path::Path;

/// What the first header line says about a file.
#[derive(Debug, Clone, PartialEq)]
pub struct FileId {
    /// RINEX major version (2 or 3).
    pub major: u8,
    /// RINEX minor version (10, 11, 4 for 3.04, ...).
    pub minor: u8,
    /// The file type letter (column 21): `O` observation, `N` GPS navigation, `G` GLONASS navigation, ...
    pub type_letter: char,
    /// The satellite system letter (column 41), `' '` when blank.
    pub system_letter: char,
    /// CRINEX (Hatanaka-compressed) version major (1 or 3), if the file is compressed.
    pub crinex: Option<u8>,
}

/// Reads the whole file, gunzips it when it starts with the gzip magic bytes, and checks it is not empty.
pub(crate) fn load_bytes(path: &Path) -> Result<Vec<u8>, RinexIoError> {
    let raw = std::fs::read(path).map_err(|source| RinexIoError::Io { path: path.to_path_buf(), source })?;
    decode_bytes(path, raw)
}

/// Gunzips `raw` when it starts with the gzip magic bytes and checks it is not empty (`path`: messages).
pub(crate) fn decode_bytes(path: &Path, raw: Vec<u8>) -> Result<Vec<u8>, RinexIoError> {
    if raw.is_empty() {
        return Err(RinexIoError::Empty { path: path.to_path_buf() });
    }
    let bytes = if raw.len() >= 2 && raw[0] == 0x1f && raw[1] == 0x8b {
        // ISIZE (RFC 1952 §2.3.1): the last member's uncompressed size mod 2^32, little-endian in the
        // last 4 bytes. A hint only (multi-member or corrupt streams): bounded by DEFLATE's maximum
        // ratio (1032:1) so that a corrupt trailer cannot ask for a huge allocation.
        let isize_hint = raw
            .get(raw.len().saturating_sub(4)..)
            .and_then(|t| <[u8; 4]>::try_from(t).ok())
            .map(|t| u32::from_le_bytes(t) as usize)
            .unwrap_or(0);
        let capacity = if isize_hint > 0 { isize_hint.min(raw.len().saturating_mul(1032)) } else { raw.len() * 4 };
        // One spare byte: `read_to_end` probes for more data past a full buffer.
        let mut out = Vec::with_capacity(capacity + 1);
        flate2::read::MultiGzDecoder::new(raw.as_slice())
            .read_to_end(&mut out)
            .map_err(|e| RinexIoError::Gzip { path: path.to_path_buf(), detail: e.to_string() })?;
        out
    } else {
        raw
    };
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(RinexIoError::Empty { path: path.to_path_buf() });
    }
    Ok(bytes)
}

/// Converts the bytes to text. RINEX is ASCII; any other byte is replaced (U+FFFD) so that the
/// column-based readers see a clearly invalid character rather than failing on the whole file.
pub(crate) fn to_text(bytes: Vec<u8>) -> String {
    match String::from_utf8(bytes) {
        Ok(s) => s,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    }
}

/// Identifies the file from its first line(s).
pub(crate) fn identify(path: &Path, text: &str) -> Result<FileId, RinexIoError> {
    let mut lines = text.lines();
    let first = lines.next().unwrap_or("");
    let not_rinex = |line: usize, detail: String| RinexIoError::NotRinex { path: path.to_path_buf(), line, detail };
    let label = crate::fields::label(first);
    let (version_line, line_no, crinex) = if label.starts_with("CRINEX VERS") {
        let v = crate::fields::field(first, 0, 20).trim().to_string();
        let major = match v.split('.').next().and_then(|m| m.trim().parse::<u8>().ok()) {
            Some(m @ (1 | 3)) => m,
            _ => return Err(not_rinex(1, format!("unsupported CRINEX version {v:?}"))),
        };
        // The RINEX VERSION / TYPE line follows the two CRINEX lines.
        let found = text.lines().enumerate().take(4).find(|(_, l)| crate::fields::label(l) == "RINEX VERSION / TYPE");
        match found {
            Some((i, l)) => (l, i + 1, Some(major)),
            None => return Err(not_rinex(3, "CRINEX header without a RINEX VERSION / TYPE line".into())),
        }
    } else if label == "RINEX VERSION / TYPE" {
        (first, 1, None)
    } else {
        let shown: String = first.chars().take(40).collect();
        return Err(not_rinex(1, format!("first line {shown:?} has no RINEX VERSION / TYPE label")));
    };
    let v = crate::fields::field(version_line, 0, 20).trim();
    let mut parts = v.split('.');
    let major = parts.next().and_then(|m| m.trim().parse::<u8>().ok());
    let minor = parts.next().map(|m| m.trim()).unwrap_or("0");
    let minor = minor.get(..minor.len().min(2)).unwrap_or("0").parse::<u8>().unwrap_or(0);
    let major = match major {
        Some(m) => m,
        None => return Err(not_rinex(line_no, format!("unreadable version {v:?}"))),
    };
    if !(2..=3).contains(&major) {
        return Err(RinexIoError::UnsupportedVersion { path: path.to_path_buf(), version: v.to_string() });
    }
    let type_letter = crate::fields::field(version_line, 20, 1).chars().next().unwrap_or(' ');
    let system_letter = crate::fields::field(version_line, 40, 1).chars().next().unwrap_or(' ');
    Ok(FileId { major, minor, type_letter, system_letter, crinex })
}

/// The type as written (columns 21–60 of the version line), for error messages.
pub(crate) fn type_text(text: &str) -> String {
    text.lines()
        .take(4)
        .find(|l| crate::fields::label(l) == "RINEX VERSION / TYPE")
        .map(|l| crate::fields::field(l, 20, 40).trim().to_string())
        .unwrap_or_default()
}
