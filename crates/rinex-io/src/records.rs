//! The native decoder of observation records ([`crate::ObsDecoder::Native`], the default): the text
//! after `END OF HEADER` (plain, or CRINEX already decompressed) straight to [`ObsEpoch`]s, with the
//! structural walk (truncation, stray lines, event epochs) folded into the same single pass.
//!
//! Record layout, fixed columns (0-based below; the format descriptions count from 1):
//!
//! - RINEX 2.10/2.11 (Gurtner & Estey 2007, Table A2): epoch line `1X,I2.2,4(1X,I2),F11.7` time tag
//!   (2-digit year: 80–99 → 19xx, 00–79 → 20xx, §6.5), `2X,I1` epoch flag (col 28), `I3` number of
//!   satellites (cols 29–31), `12(A1,I2)` satellite list (from col 32), `F12.9` receiver clock offset
//!   (cols 68–79, optional); more than 12 satellites continue on lines `32X,12(A1,I2)`. Then, per
//!   satellite in list order, `m(F14.3,I1,I1)` — value, LLI, signal strength — five per line
//!   (`⌈types/5⌉` lines per satellite, a line may end early or be blank). A blank system letter is
//!   GPS (§5.1).
//! - RINEX 3.0x (RINEX 3.04, Table A3): epoch line `>`, `1X,I4,4(1X,I2.2),F11.7` time tag (cols
//!   2–28), flag (col 31), number of satellites (cols 32–34), receiver clock offset `F15.12`
//!   (cols 41–55, optional); then one line per satellite: `A1,I2.2` satellite, `m(F14.3,I1,I1)` in
//!   the order of its system's `SYS / # / OBS TYPES`.
//! - Event flags 2–5: the count is the number of special records that follow (kept as written in
//!   [`ObsEvent::records`]); flag 6 (cycle-slip records) has the layout of observations and is kept
//!   as an event without records.
//!
//! Values are read as written: a blank field is no observation; `0.000` is kept (the format allows
//! writing a missing observation as 0.0 or blank — consumers treat 0 as missing, the differencing
//! does). `F14.3` fields are parsed by Clinger's fast path (integer mantissa of ≤ 15 digits divided
//! by an exact power of ten: one correctly rounded IEEE division, so the result is the correctly
//! rounded decimal, bit-identical to `str::parse::<f64>`), other spellings (`D`/`E` exponents, `+`)
//! by the general parser. Columns of types that are not observables (`X1` channel numbers, the
//! `codes` of [`crate::ObsTypes`] that are `None`) are skipped, not parsed.
//!
//! Policy: a malformed field (value not a number, LLI not a digit 0–7, signal strength not a digit,
//! satellite number unreadable, clock offset not a number) is [`RinexIoError::Record`] naming the
//! file, line and column. An epoch line whose time tag does not read is
//! [`ObsWarning::EpochSkipped`] (its records are passed over). A repeated epoch (same time and flag)
//! keeps the last one and is reported as skipped. Satellites of a system without observation types
//! in the header are passed over. Within the records, `COMMENT` lines (label in columns 61–80) are
//! passed over, except as special records of an event. Truncation (the last epoch has fewer lines
//! than declared, or its last line has no end of line) is handed to the checks of [`crate::obs`]; the
//! incomplete epoch is not decoded. RINEX 3 epochs take their declared count of lines; an epoch line
//! (`>`) met before ends the epoch early, and such a short epoch inside the file is kept as it is
//! (without a warning, as with the `rinex` crate). Satellites come out sorted; a satellite listed
//! twice is merged.
//!
//! Allocation: one `Vec` per epoch (satellites, reserved at the declared count) and one per satellite
//! (signals, reserved at its system's count of observables), nothing per field; the epoch vector is
//! reserved from the size of the first epoch.

use crate::fastnum::{parse_fixed, parse_int};
use crate::fields::field;
use crate::header::{ObsHeader, ObsTypes};
use crate::obs::{Decoded, ObsEvent, ObsWarning};
use crate::scan::truncation_detail;
use crate::timescale::{calendar_to_gps, TimeSystem};
use crate::RinexIoError;
use rtkwave_core::{Constellation, EpochFlag, GpsTime, ObsCode, ObsEpoch, ObsValue, SatId, SatObs};
use std::path::Path;

/// Width of one observation: `F14.3,I1,I1`.
const OBS_WIDTH: usize = 16;
/// Width of the value part.
const VALUE_WIDTH: usize = 14;

/// A one-digit flag field (`I1`): `Ok(None)` blank or beyond the line, `Err(byte)` not a digit.
fn digit_at(line: &[u8], col: usize) -> Result<Option<u8>, u8> {
    match line.get(col) {
        None | Some(b' ') => Ok(None),
        Some(&c) if c.is_ascii_digit() => Ok(Some(c - b'0')),
        Some(&c) => Err(c),
    }
}

/// Columns `start..start+len` of `line`, clipped (bytes: no char-boundary concerns).
fn cols(line: &[u8], start: usize, len: usize) -> &[u8] {
    if start >= line.len() {
        return &[];
    }
    &line[start..(start + len).min(line.len())]
}

/// Whether a line is a `COMMENT` line (label in columns 61–80).
fn is_comment(line: &str) -> bool {
    let b = line.as_bytes();
    b.len() >= 67 && cols(b, 60, 20).trim_ascii() == b"COMMENT"
}

/// Lines of the body with their one-based numbers; `\r\n` read like `\n`.
struct Cursor<'a> {
    text: &'a str,
    pos: usize,
    /// Number of the next line.
    line: usize,
}

impl<'a> Cursor<'a> {
    fn next(&mut self) -> Option<(usize, &'a str)> {
        if self.pos >= self.text.len() {
            return None;
        }
        let rest = &self.text[self.pos..];
        let (raw, advance) = match rest.find('\n') {
            Some(k) => (&rest[..k], k + 1),
            None => (rest, rest.len()),
        };
        self.pos += advance;
        let n = self.line;
        self.line += 1;
        Some((n, raw.strip_suffix('\r').unwrap_or(raw)))
    }
    /// Where the cursor is, to come back to ([`Cursor::reset`]).
    fn mark(&self) -> (usize, usize) {
        (self.pos, self.line)
    }
    fn reset(&mut self, mark: (usize, usize)) {
        (self.pos, self.line) = mark;
    }
    fn at_end(&self) -> bool {
        self.pos >= self.text.len()
    }
    /// The next line that is not a `COMMENT` line.
    fn next_record(&mut self) -> Option<(usize, &'a str)> {
        loop {
            let (n, l) = self.next()?;
            if !is_comment(l) {
                return Some((n, l));
            }
        }
    }
}

/// What the decoder needs from the header: per constellation its observation types.
struct Tables<'a> {
    path: &'a Path,
    major: u8,
    /// Indexed by `Constellation as usize`.
    types: [Option<&'a ObsTypes>; 7],
    /// Observables (codes that are `Some`) per constellation.
    observables: [usize; 7],
    /// RINEX 2: lines per satellite, ⌈types/5⌉ of the one list.
    v2_lines_per_sat: usize,
}

impl<'a> Tables<'a> {
    fn new(path: &'a Path, header: &'a ObsHeader) -> Self {
        let mut types = [None; 7];
        let mut observables = [0; 7];
        for t in &header.obs_types {
            let k = t.constellation as usize;
            if types[k].is_none() {
                types[k] = Some(t);
                observables[k] = t.codes.iter().flatten().count();
            }
        }
        let n = header.obs_types.first().map(|t| t.written.len()).unwrap_or(0);
        Tables { path, major: header.version.major, types, observables, v2_lines_per_sat: n.div_ceil(5).max(1) }
    }

    fn err(&self, line: usize, col0: usize, detail: String) -> RinexIoError {
        RinexIoError::Record { path: self.path.to_path_buf(), line, column: col0 + 1, detail }
    }

    /// Decodes observation `k` of `sat` (value at column `col`) into `out`.
    fn observation(
        &self,
        t: &ObsTypes,
        sat: SatId,
        k: usize,
        (line_no, line): (usize, &[u8]),
        col: usize,
        out: &mut Vec<(ObsCode, ObsValue)>,
    ) -> Result<(), RinexIoError> {
        let Some(code) = t.codes[k] else { return Ok(()) };
        // Common case: the whole F14.3,I1,I1 group present, flags blank or digits in range.
        if let Some(f) = line.get(col..col + OBS_WIDTH) {
            let flag = |c: u8, max: u8| match c {
                b' ' => Some(None),
                c if c.wrapping_sub(b'0') <= max => Some(Some(c - b'0')),
                _ => None,
            };
            if let (Ok(Some(value)), Some(lli), Some(snr)) =
                (parse_fixed(&f[..VALUE_WIDTH]), flag(f[14], 7), flag(f[15], 9))
            {
                out.push((code, ObsValue { value, lli, snr }));
                return Ok(());
            }
        }
        let raw = cols(line, col, VALUE_WIDTH);
        let value = match parse_fixed(raw) {
            Ok(Some(v)) => v,
            Ok(None) => return Ok(()),
            Err(()) => {
                let text = String::from_utf8_lossy(raw);
                return Err(self.err(
                    line_no,
                    col,
                    format!("{sat} {}: value {text:?} is not an F14.3 number", t.written[k]),
                ));
            }
        };
        let lli = match digit_at(line, col + VALUE_WIDTH) {
            Ok(Some(d)) if d > 7 => {
                return Err(self.err(
                    line_no,
                    col + VALUE_WIDTH,
                    format!("{sat} {}: loss-of-lock indicator {d} outside 0–7", t.written[k]),
                ))
            }
            Ok(l) => l,
            Err(c) => {
                return Err(self.err(
                    line_no,
                    col + VALUE_WIDTH,
                    format!("{sat} {}: loss-of-lock indicator {:?} is not a digit", t.written[k], char::from(c)),
                ))
            }
        };
        let snr = digit_at(line, col + VALUE_WIDTH + 1).map_err(|c| {
            self.err(
                line_no,
                col + VALUE_WIDTH + 1,
                format!("{sat} {}: signal strength {:?} is not a digit", t.written[k], char::from(c)),
            )
        })?;
        out.push((code, ObsValue { value, lli, snr }));
        Ok(())
    }

    /// A satellite `snn` at column `col`: `Ok(None)` for a system letter we do not know (passed over).
    fn satellite(&self, line_no: usize, line: &[u8], col: usize) -> Result<Option<SatId>, RinexIoError> {
        let s = cols(line, col, 3);
        let bad = |what: &str| {
            self.err(line_no, col, format!("satellite {:?}: {what}", String::from_utf8_lossy(s).into_owned()))
        };
        if s.len() < 3 {
            return Err(bad("cut short"));
        }
        let Some(constellation) = Constellation::from_letter(char::from(s[0])) else {
            return if s[0].is_ascii_alphabetic() { Ok(None) } else { Err(bad("not a system letter")) };
        };
        let tens = match s[1] {
            b' ' => 0,
            c if c.is_ascii_digit() => c - b'0',
            _ => return Err(bad("unreadable number")),
        };
        if !s[2].is_ascii_digit() {
            return Err(bad("unreadable number"));
        }
        let prn = tens * 10 + (s[2] - b'0');
        if prn == 0 {
            return Err(bad("number 00"));
        }
        Ok(Some(SatId { constellation, prn }))
    }

    /// The receiver clock offset of an epoch line, s.
    fn clock_offset(&self, line_no: usize, line: &[u8]) -> Result<Option<f64>, RinexIoError> {
        let (col, len) = if self.major >= 3 { (41, 15) } else { (68, 12) };
        let raw = cols(line, col, len);
        parse_fixed(raw).map_err(|()| {
            self.err(line_no, col, format!("receiver clock offset {:?} is not a number", String::from_utf8_lossy(raw)))
        })
    }
}

/// One observation epoch being walked.
struct Block {
    line: usize,
    time: Option<GpsTime>,
    flag: u8,
    declared: usize,
    expected: usize,
    found: usize,
    cut: bool,
    /// The decoded epoch (`Ok(None)`: not decoded: flag 6, unreadable time tag, or an error found).
    result: Result<Option<ObsEpoch>, RinexIoError>,
    /// The special records (flags 2–5).
    records: Vec<String>,
    /// Why an observation epoch is not decoded (its time tag does not read).
    skip_detail: Option<String>,
}

impl Block {
    fn complete(&self) -> bool {
        self.found == self.expected && !self.cut
    }
}

/// Sorts the satellites of an epoch and merges a satellite listed twice (its later signals appended).
pub(crate) fn sort_and_merge(sats: &mut Vec<SatObs>) {
    if sats.windows(2).all(|w| w[0].sat < w[1].sat) {
        return;
    }
    sats.sort_by_key(|s| s.sat);
    sats.dedup_by(|later, earlier| {
        if later.sat == earlier.sat {
            earlier.signals.append(&mut later.signals);
            true
        } else {
            false
        }
    });
}

/// Walks a RINEX 3 observation block (flag 0, 1 or 6): `declared` satellite lines, fewer when an
/// epoch line (`>`) comes first.
fn block_v3(tables: &Tables<'_>, cur: &mut Cursor<'_>, b: &mut Block, decode: bool) {
    b.expected = b.declared;
    let mut sats: Vec<SatObs> = if decode { Vec::with_capacity(b.declared) } else { Vec::new() };
    let mut failed: Option<RinexIoError> = None;
    while b.found < b.declared {
        let mark = cur.mark();
        let Some((n, line)) = cur.next_record() else { break };
        if line.starts_with('>') {
            // The next epoch: this one is short.
            cur.reset(mark);
            break;
        }
        b.found += 1;
        if !decode || failed.is_some() {
            continue;
        }
        if let Err(e) = sat_line_v3(tables, n, line.as_bytes(), &mut sats) {
            failed = Some(e);
        }
    }
    b.cut = cur.at_end() && !cur.text.ends_with('\n') && (b.found > 0 || b.expected > 0);
    if decode {
        b.result = finish_epoch(b, sats, failed);
    }
}

fn sat_line_v3(tables: &Tables<'_>, n: usize, line: &[u8], sats: &mut Vec<SatObs>) -> Result<(), RinexIoError> {
    let Some(sat) = tables.satellite(n, line, 0)? else { return Ok(()) };
    let Some(t) = tables.types[sat.constellation as usize] else { return Ok(()) };
    let mut signals = Vec::with_capacity(tables.observables[sat.constellation as usize]);
    for k in 0..t.written.len() {
        tables.observation(t, sat, k, (n, line), 3 + OBS_WIDTH * k, &mut signals)?;
    }
    if !signals.is_empty() {
        sats.push(SatObs { sat, signals });
    }
    Ok(())
}

/// Walks a RINEX 2 observation block: satellite-list continuation lines, then `⌈types/5⌉` lines per
/// satellite.
fn block_v2(tables: &Tables<'_>, cur: &mut Cursor<'_>, first: &str, b: &mut Block, decode: bool) {
    let list_lines = b.declared.div_ceil(12).max(1) - 1;
    let per_sat = tables.v2_lines_per_sat;
    b.expected = list_lines + b.declared * per_sat;
    let mut failed: Option<RinexIoError> = None;
    // Satellite list: 12 per line from column 32.
    let mut list: Vec<Option<SatId>> = Vec::with_capacity(b.declared);
    let mut row_line = (b.line, first);
    for k in 0..b.declared {
        let (row, col) = (k / 12, k % 12);
        if row > 0 && col == 0 {
            match cur.next_record() {
                Some(l) => {
                    b.found += 1;
                    row_line = l;
                }
                None => break,
            }
        }
        if decode && failed.is_none() {
            match tables.satellite(row_line.0, row_line.1.as_bytes(), 32 + 3 * col) {
                Ok(s) => list.push(s),
                Err(e) => failed = Some(e),
            }
        }
    }
    let mut sats: Vec<SatObs> = if decode { Vec::with_capacity(b.declared) } else { Vec::new() };
    let mut k_sat = 0;
    'walk: while b.found < b.expected {
        let sat = list.get(k_sat).copied().flatten();
        let t = sat.and_then(|s| tables.types[s.constellation as usize]);
        let mut signals = match (t, decode && failed.is_none()) {
            (Some(_), true) => Vec::with_capacity(tables.observables[sat.map_or(0, |s| s.constellation as usize)]),
            _ => Vec::new(),
        };
        for r in 0..per_sat {
            let Some((n, line)) = cur.next_record() else { break 'walk };
            b.found += 1;
            let (Some(sat), Some(t), true) = (sat, t, decode && failed.is_none()) else { continue };
            let bytes = line.as_bytes();
            for k in (5 * r)..(5 * r + 5).min(t.written.len()) {
                if let Err(e) = tables.observation(t, sat, k, (n, bytes), OBS_WIDTH * (k - 5 * r), &mut signals) {
                    failed = Some(e);
                    break;
                }
            }
        }
        if let (Some(sat), false) = (sat, signals.is_empty()) {
            sats.push(SatObs { sat, signals });
        }
        k_sat += 1;
    }
    b.cut = cur.at_end() && !cur.text.ends_with('\n') && (b.found > 0 || b.expected > 0);
    if decode {
        b.result = finish_epoch(b, sats, failed);
    }
}

fn finish_epoch(
    b: &Block,
    mut sats: Vec<SatObs>,
    failed: Option<RinexIoError>,
) -> Result<Option<ObsEpoch>, RinexIoError> {
    if let Some(e) = failed {
        return Err(e);
    }
    let Some(time) = b.time else { return Ok(None) };
    sort_and_merge(&mut sats);
    Ok(Some(ObsEpoch { time, flag: EpochFlag::from_digit(b.flag), clock_offset_s: None, sats }))
}

/// Decodes the observation records of `body` (`first_line`: one-based line number of its first line).
pub(crate) fn decode(path: &Path, header: &ObsHeader, body: &str, first_line: usize) -> Result<Decoded, RinexIoError> {
    let tables = Tables::new(path, header);
    let major = header.version.major;
    let ts: TimeSystem = header.time_system;
    let mut cur = Cursor { text: body, pos: 0, line: first_line };
    let mut epochs: Vec<ObsEpoch> = Vec::new();
    let mut epoch_lines: Vec<usize> = Vec::new();
    let mut events: Vec<ObsEvent> = Vec::new();
    let mut skipped: Vec<(usize, String)> = Vec::new();
    let mut stray: Vec<ObsWarning> = Vec::new();
    let mut in_text = 0usize;
    let mut pending: Option<Block> = None;
    let mut reserved = false;

    // Commits the previous epoch once another epoch line shows it was not the last one.
    let mut commit = |b: Block,
                      epochs: &mut Vec<ObsEpoch>,
                      epoch_lines: &mut Vec<usize>,
                      skipped: &mut Vec<(usize, String)>|
     -> Result<(), RinexIoError> {
        if b.flag <= 1 {
            in_text += 1;
            match b.result? {
                Some(e) => {
                    epochs.push(e);
                    epoch_lines.push(b.line);
                }
                None => skipped.push((b.line, b.skip_detail.unwrap_or_default())),
            }
        }
        Ok(())
    };

    let mut first_start: Option<usize> = None;
    loop {
        let start = cur.pos;
        let Some((n, line)) = cur.next() else { break };
        if line.trim().is_empty() {
            continue;
        }
        let Some((flag, declared, time)) = epoch_header(major, line, ts) else {
            if !is_comment(line) {
                stray.push(ObsWarning::StrayLine { line: n, text: line.chars().take(40).collect() });
            }
            continue;
        };
        if let Some(b) = pending.take() {
            commit(b, &mut epochs, &mut epoch_lines, &mut skipped)?;
        }
        match first_start {
            None => first_start = Some(start),
            Some(first) if !reserved => {
                // Bytes of the first epoch → an estimate of the number of epochs.
                let estimate = body.len() / (start - first).max(1) + 1;
                epochs.reserve(estimate);
                epoch_lines.reserve(estimate);
                reserved = true;
            }
            _ => {}
        }
        let mut b = Block {
            line: n,
            time,
            flag,
            declared,
            expected: 0,
            found: 0,
            cut: false,
            result: Ok(None),
            records: Vec::new(),
            skip_detail: time.is_none().then(|| format!("unreadable time tag {:?}", time_text(major, line))),
        };
        if (2..=5).contains(&flag) {
            b.expected = declared;
            while b.found < declared {
                let Some((_, l)) = cur.next() else { break };
                b.records.push(l.to_string());
                b.found += 1;
            }
            b.cut = cur.at_end() && !body.ends_with('\n') && (b.found > 0 || b.expected > 0);
            events.push(ObsEvent {
                line: n,
                time,
                flag: EpochFlag::from_digit(flag),
                records: std::mem::take(&mut b.records),
            });
        } else {
            let decode = flag <= 1 && time.is_some();
            if major >= 3 {
                block_v3(&tables, &mut cur, &mut b, decode);
            } else {
                block_v2(&tables, &mut cur, line, &mut b, decode);
            }
            if let (true, Ok(Some(e))) = (decode, &mut b.result) {
                match tables.clock_offset(n, line.as_bytes()) {
                    Ok(c) => e.clock_offset_s = c,
                    Err(err) => b.result = Err(err),
                }
            }
            if flag == 6 {
                events.push(ObsEvent { line: n, time, flag: EpochFlag::CycleSlip, records: Vec::new() });
            }
        }
        pending = Some(b);
    }

    let mut truncated = None;
    if let Some(b) = pending.take() {
        if b.complete() {
            commit(b, &mut epochs, &mut epoch_lines, &mut skipped)?;
        } else {
            truncated = Some((b.line, truncation_detail(b.time, b.declared, b.expected, b.found)));
        }
    }

    // Time order; a repeated (time, flag) keeps the last one.
    let key = |e: &ObsEpoch| (e.time, flag_rank(e.flag));
    if !epochs.windows(2).all(|w| key(&w[0]) < key(&w[1])) {
        let mut order: Vec<usize> = (0..epochs.len()).collect();
        order.sort_by_key(|&i| key(&epochs[i]));
        let mut keep = vec![false; epochs.len()];
        for (j, &i) in order.iter().enumerate() {
            let next_same = order.get(j + 1).is_some_and(|&k| key(&epochs[k]) == key(&epochs[i]));
            if j > 0 && key(&epochs[order[j - 1]]) == key(&epochs[i]) {
                skipped.push((epoch_lines[i], "epoch repeated (same time and flag): the last one is kept".into()));
            }
            keep[i] = !next_same;
        }
        let mut slots: Vec<Option<ObsEpoch>> = epochs.into_iter().map(Some).collect();
        epochs = order.iter().filter(|&&i| keep[i]).filter_map(|&i| slots[i].take()).collect();
        skipped.sort_by_key(|s| s.0);
    }

    let mut warnings: Vec<ObsWarning> =
        skipped.into_iter().map(|(line, detail)| ObsWarning::EpochSkipped { line: Some(line), detail }).collect();
    warnings.extend(stray);
    let body_lines = cur.line - first_line;
    Ok(Decoded { epochs, events, warnings, truncated, in_text, body_lines })
}

/// The time tag of an epoch line in `ts` (the fields of [`crate::scan`]'s walk, read from bytes).
fn epoch_time(major: u8, b: &[u8], ts: TimeSystem) -> Option<GpsTime> {
    let (y, rest) = if major >= 3 { (parse_int(cols(b, 2, 4))?, 7) } else { (parse_int(cols(b, 1, 2))?, 4) };
    let y = if major >= 3 { y } else { y + if y < 80 { 2000 } else { 1900 } };
    let mo = parse_int(cols(b, rest, 2))?;
    let d = parse_int(cols(b, rest + 3, 2))?;
    let h = parse_int(cols(b, rest + 6, 2))?;
    let mi = parse_int(cols(b, rest + 9, 2))?;
    let s = parse_fixed(cols(b, rest + 11, 11)).ok()??;
    let small = |v: i64| (0..=255).contains(&v).then_some(v as u8);
    if !(1980..=2200).contains(&y) {
        return None;
    }
    calendar_to_gps(ts, y as i32, small(mo)?, small(d)?, small(h)?, small(mi)?, s)
}

/// An epoch line: (flag, number of satellites or special records, time tag in `ts`), or `None` when
/// `line` is not one. RINEX 3: starts with `>`. RINEX 2: flag and count read, and the date reads
/// (it may be blank only for event flags 2–5). Same rules as [`crate::scan`]'s walk.
fn epoch_header(major: u8, line: &str, ts: TimeSystem) -> Option<(u8, usize, Option<GpsTime>)> {
    let b = line.as_bytes();
    let (flag_col, n_col) = if major >= 3 {
        if b.first() != Some(&b'>') {
            return None;
        }
        (31, 32)
    } else {
        (28, 29)
    };
    let flag = match cols(b, flag_col, 1) {
        [c @ b'0'..=b'6'] => c - b'0',
        _ => return None,
    };
    let n = cols(b, n_col, 3);
    if n.trim_ascii().first() == Some(&b'-') {
        return None;
    }
    let n = usize::try_from(parse_int(n)?).ok()?;
    if major >= 3 {
        return Some((flag, n, epoch_time(3, b, ts)));
    }
    if cols(b, 0, 26).trim_ascii().is_empty() {
        return (2..=5).contains(&flag).then_some((flag, n, None));
    }
    let gps = epoch_time(2, b, TimeSystem::Gps)?;
    Some((flag, n, if ts == TimeSystem::Gps { Some(gps) } else { epoch_time(2, b, ts) }))
}

/// The epoch flag's RINEX digit, for ordering epochs of the same time.
fn flag_rank(f: EpochFlag) -> u8 {
    match f {
        EpochFlag::Ok => 0,
        EpochFlag::PowerFailure => 1,
        EpochFlag::Event(d) => d,
        EpochFlag::CycleSlip => 6,
    }
}

/// The time tag text of an epoch line, for messages.
fn time_text(major: u8, line: &str) -> &str {
    if major >= 3 {
        field(line, 2, 27).trim()
    } else {
        field(line, 0, 26).trim()
    }
}
