//! A structural walk over the observation records as text, independent of the `rinex` crate, to find
//! what that crate does not report: a half-written last epoch (fewer record lines than the epoch line
//! declares, or a last line cut without its end of line), lines that fit no epoch, and event epochs.
//! Used with [`crate::ObsDecoder::RinexCrate`]; the native decoder ([`crate::records`]) does the same
//! walk in its own pass (same epoch-line rules and truncation report, [`truncation_detail`]).
//!
//! Record layout (RINEX 2.11 Table A2, RINEX 3.04 Table A3): an epoch line declares the number of
//! satellites n (or, for event flags 2–5, the number of special records that follow). RINEX 3 gives
//! one line per satellite; RINEX 2 lists the satellites 12 per line (continuation lines) and then
//! writes ⌈types/5⌉ lines per satellite.

use crate::fields::{field, parse_f64, parse_i64};
use crate::timescale::{calendar_to_gps, TimeSystem};
use rtkwave_core::GpsTime;

/// One epoch as found in the text.
#[derive(Debug, Clone)]
pub(crate) struct RawEpoch {
    /// One-based line of the epoch line in the (decompressed) file.
    pub line: usize,
    /// Time tag (None when blank or unreadable; event epochs may leave it blank).
    pub time: Option<GpsTime>,
    /// Epoch flag digit.
    pub flag: u8,
    /// Satellites (or special records) declared.
    pub declared: usize,
    /// Record lines found for it (satellite lines for RINEX 3, data lines for RINEX 2).
    pub found_lines: usize,
    /// Record lines expected.
    pub expected_lines: usize,
    /// Whether the epoch's last line is the file's last line and has no end of line (possibly cut).
    pub cut_last_line: bool,
    /// Special records of an event epoch (flags 2–5), as written.
    pub records: Vec<String>,
}

impl RawEpoch {
    /// All declared record lines present and the last one not cut.
    pub fn complete(&self) -> bool {
        self.found_lines == self.expected_lines && !self.cut_last_line
    }
    /// What is missing when the epoch is not complete (for [`crate::RinexIoError::Truncated`]).
    pub fn truncation_detail(&self) -> String {
        truncation_detail(self.time, self.declared, self.expected_lines, self.found_lines)
    }
}

/// What is missing from an incomplete last epoch: record lines (`found < expected`), or the end of
/// line of its last line.
pub(crate) fn truncation_detail(time: Option<GpsTime>, declared: usize, expected: usize, found: usize) -> String {
    let when = time.map(|t| t.to_string()).unwrap_or_else(|| "(no time tag)".into());
    if found < expected {
        format!(
            "last epoch {when} declares {declared} satellite(s) / record(s) ({expected} line(s)) but only {found} line(s) follow"
        )
    } else {
        format!("last epoch {when}: the file ends without an end of line, its last record line may be cut")
    }
}

/// Result of the walk.
#[derive(Debug, Default)]
pub(crate) struct Scan {
    pub epochs: Vec<RawEpoch>,
    /// Lines that belong to no epoch (one-based line, what they look like).
    pub stray_lines: Vec<(usize, String)>,
}

/// The time tag of an epoch line (RINEX 2: 2-digit year, 80–99 → 19xx, 00–79 → 20xx), in `ts`.
pub(crate) fn epoch_time(major: u8, line: &str, ts: TimeSystem) -> Option<GpsTime> {
    let (y, mo, d, h, mi, s) = if major >= 3 {
        (
            field(line, 2, 4),
            field(line, 7, 2),
            field(line, 10, 2),
            field(line, 13, 2),
            field(line, 16, 2),
            field(line, 18, 11),
        )
    } else {
        (
            field(line, 1, 2),
            field(line, 4, 2),
            field(line, 7, 2),
            field(line, 10, 2),
            field(line, 13, 2),
            field(line, 15, 11),
        )
    };
    let mut y = parse_i64(y)?;
    if major < 3 {
        y += if y < 80 { 2000 } else { 1900 };
    }
    let (mo, d, h, mi, s) = (parse_i64(mo)?, parse_i64(d)?, parse_i64(h)?, parse_i64(mi)?, parse_f64(s)?);
    if !(1980..=2200).contains(&y)
        || !(0..=255).contains(&mo)
        || !(0..=255).contains(&d)
        || !(0..=255).contains(&h)
        || !(0..=255).contains(&mi)
    {
        return None;
    }
    calendar_to_gps(ts, y as i32, mo as u8, d as u8, h as u8, mi as u8, s)
}

/// Whether `line` looks like a RINEX-3 satellite record start (`G05`, `E 5`).
pub(crate) fn is_sat_line(line: &str) -> bool {
    let b = line.as_bytes();
    b.len() >= 3
        && matches!(b[0], b'G' | b'R' | b'E' | b'C' | b'J' | b'S' | b'I')
        && (b[1] == b' ' || b[1].is_ascii_digit())
        && b[2].is_ascii_digit()
}

/// Parses the flag and count of a candidate epoch line; `None` when it is not one.
pub(crate) fn epoch_line(major: u8, line: &str) -> Option<(u8, usize)> {
    let (flag, n) = if major >= 3 {
        if !line.starts_with('>') {
            return None;
        }
        (field(line, 31, 1), field(line, 32, 3))
    } else {
        (field(line, 28, 1), field(line, 29, 3))
    };
    let flag = flag.trim().parse::<u8>().ok().filter(|f| *f <= 6)?;
    let n = n.trim().parse::<usize>().ok()?;
    if major < 3 {
        // The date may be blank only for event epochs; otherwise it must read as a date.
        let date = field(line, 0, 26);
        if date.trim().is_empty() {
            if !(2..=5).contains(&flag) {
                return None;
            }
        } else if epoch_time(2, line, TimeSystem::Gps).is_none() {
            return None;
        }
    }
    Some((flag, n))
}

/// Walks the body. `first_line` is the one-based line number of `body`'s first line; `types_of` gives
/// the number of observation types written for a satellite line (RINEX 2: the one list).
pub(crate) fn scan_body(
    major: u8,
    body: &str,
    first_line: usize,
    ts: TimeSystem,
    types_of: impl Fn(char) -> usize,
) -> Scan {
    let ends_with_newline = body.ends_with('\n');
    let lines: Vec<&str> = body.lines().collect();
    let n = lines.len();
    let mut scan = Scan::default();
    let mut i = 0;
    while i < n {
        let line = lines[i];
        if line.trim().is_empty() {
            i += 1;
            continue;
        }
        let Some((flag, declared)) = epoch_line(major, line) else {
            if crate::fields::label(line) != "COMMENT" {
                scan.stray_lines.push((first_line + i, line.chars().take(40).collect()));
            }
            i += 1;
            continue;
        };
        let mut e = RawEpoch {
            line: first_line + i,
            time: epoch_time(major, line, ts),
            flag,
            declared,
            found_lines: 0,
            expected_lines: 0,
            cut_last_line: false,
            records: Vec::new(),
        };
        let mut j = i + 1;
        if (2..=5).contains(&flag) {
            e.expected_lines = declared;
            while j < n && e.found_lines < declared {
                e.records.push(lines[j].to_string());
                e.found_lines += 1;
                j += 1;
            }
        } else if major >= 3 {
            e.expected_lines = declared;
            while j < n && e.found_lines < declared && is_sat_line(lines[j]) {
                e.found_lines += 1;
                j += 1;
            }
        } else {
            // Satellite list: 12 per line, continuation lines after the epoch line.
            let list_lines = declared.div_ceil(12).max(1) - 1;
            let mut sats: Vec<char> = Vec::with_capacity(declared);
            for k in 0..declared {
                let (row, col) = (k / 12, k % 12);
                let src = if row == 0 { line } else { lines.get(i + row).copied().unwrap_or("") };
                sats.push(field(src, 32 + 3 * col, 1).chars().next().unwrap_or('G'));
            }
            let mut expected = list_lines;
            for s in &sats {
                expected += types_of(if *s == ' ' { 'G' } else { *s }).div_ceil(5).max(1);
            }
            e.expected_lines = expected;
            while j < n && e.found_lines < expected {
                e.found_lines += 1;
                j += 1;
            }
        }
        if j == n && !ends_with_newline && e.found_lines > 0 {
            e.cut_last_line = true;
        }
        if j == n && !ends_with_newline && e.found_lines == 0 && e.expected_lines > 0 {
            e.cut_last_line = true;
        }
        scan.epochs.push(e);
        i = j;
    }
    scan
}

#[cfg(test)]
mod tests {
    use super::*;
    const V3: &str = "> 2024 06 24 08 20  0.0000000  0  2\nG05  20000000.000 7\nG07  21000000.000 7\n> 2024 06 24 08 20  1.0000000  0  2\nG05  20000000.000 7\n";
    #[test]
    fn v3_incomplete_last_epoch() {
        let s = scan_body(3, V3, 10, TimeSystem::Gps, |_| 1);
        assert_eq!(s.epochs.len(), 2);
        assert!(s.epochs[0].complete());
        assert_eq!(s.epochs[0].line, 10);
        assert!(!s.epochs[1].complete());
        assert_eq!((s.epochs[1].declared, s.epochs[1].found_lines), (2, 1));
        let t = s.epochs[1].time.unwrap();
        assert_eq!(t.diff_s(s.epochs[0].time.unwrap()), 1.0);
    }
    #[test]
    fn v2_line_counts_and_cut_line() {
        // 6 types → 2 lines per satellite.
        let body = " 10  3 18  5  0  0.0000000  0  2G19G07\n  1.0\n  2.0\n  3.0\n  4.0\n 10  3 18  5  0  1.0000000  0  2G19G07\n  1.0\n  2.0\n  3.0\n  4";
        let s = scan_body(2, body, 1, TimeSystem::Gps, |_| 6);
        assert_eq!(s.epochs.len(), 2);
        assert!(s.epochs[0].complete());
        assert_eq!(s.epochs[1].found_lines, 4);
        assert!(s.epochs[1].cut_last_line);
        assert!(!s.epochs[1].complete());
    }
}
