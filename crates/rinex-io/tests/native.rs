//! The native record decoder against the format descriptions (RINEX 2.11 Table A2, RINEX 3.04
//! Table A3), on hand-written records: continuation lines of the satellite list, a blank system
//! letter, more than five types per satellite, blank fields, flags, clock offsets, comments and
//! events inside the records, repeated and out-of-order epochs; and malformed fields, which are
//! errors naming the file, the line and the column.

mod common;
use common::*;
use rtkwave_core::{Constellation, EpochFlag, ObsCode, SatId};
use rtkwave_rinex_io::{read_obs_text, ObsDecoder, ObsFile, ObsReadOptions, ObsWarning, RinexIoError};
use std::path::Path;

const NATIVE: ObsReadOptions = ObsReadOptions::STRICT;

fn read(name: &str, text: &str) -> Result<ObsFile, RinexIoError> {
    read_obs_text(Path::new(name), text, NATIVE)
}

/// `F14.3,I1,I1` as written; `None` value: a blank field.
fn obs(v: Option<f64>, lli: Option<u8>, ssi: Option<u8>) -> String {
    let d = |x: Option<u8>| x.map(|d| char::from(b'0' + d)).unwrap_or(' ');
    match v {
        Some(v) => format!("{v:14.3}{}{}", d(lli), d(ssi)),
        None => format!("{:14}{}{}", "", d(lli), d(ssi)),
    }
}

fn value_as_written(v: f64) -> f64 {
    format!("{v:.3}").parse().unwrap()
}

fn code(s: &str) -> ObsCode {
    ObsCode::new(s).unwrap()
}

/// RINEX 2.11 mixed header with 7 types (two data lines per satellite: 5 + 2 observations).
fn header_v2() -> String {
    let mut s = String::new();
    s += &hl("     2.11           OBSERVATION DATA    M (MIXED)", "RINEX VERSION / TYPE");
    s += &hl("TST2", "MARKER NAME");
    s += &hl("  4789031.3284   176583.3954  4195015.1071", "APPROX POSITION XYZ");
    s += &hl("        0.0000        0.0000        0.0000", "ANTENNA: DELTA H/E/N");
    s += &hl("     7    C1    P1    L1    L2    P2    D1    S1", "# / TYPES OF OBSERV");
    s += &hl("    30.000", "INTERVAL");
    s += &hl("  2010     3    18     5     0    0.0000000     GPS", "TIME OF FIRST OBS");
    s += &hl("", "END OF HEADER");
    s
}

/// The value of observation `k` of satellite `i` at epoch `e` (k in 0..7).
fn v2_value(i: usize, k: usize, e: usize) -> f64 {
    obs_value(i as u8 + 1, k, e)
}

/// One RINEX 2 epoch: `sats` as written in the list (3 characters each), values from [`v2_value`]
/// except where `blank(i, k)`.
fn v2_epoch(
    time: &str,
    flag: u8,
    sats: &[&str],
    clock: Option<&str>,
    e: usize,
    blank: impl Fn(usize, usize) -> bool,
) -> String {
    let mut s = String::new();
    let first: String = sats.iter().take(12).copied().collect();
    let mut line = format!(" {time}  {flag}{:3}{first}", sats.len());
    if let Some(c) = clock {
        line = format!("{line:<68}{c}");
    }
    s += &line;
    s += "\n";
    for chunk in sats[sats.len().min(12)..].chunks(12) {
        s += &format!("{:32}{}\n", "", chunk.concat());
    }
    for i in 0..sats.len() {
        for k in 0..7 {
            let v = (!blank(i, k)).then(|| v2_value(i, k, e));
            let lli = (k == 2).then_some(1);
            s += &obs(v, lli, Some(5 + (k as u8 % 4)));
            if k == 4 || k == 6 {
                s += "\n";
            }
        }
    }
    s
}

#[test]
fn rinex2_layout_continuation_lines_blank_letter_and_seven_types() {
    // 14 satellites: 12 on the epoch line, 2 on a continuation line (a blank system letter = GPS).
    let sats = ["G01", "G02", "G03", "G04", "G06", "G07", "G08", "G09", "G10", "G11", "G12", "G13", " 5", "R07"];
    let sats: Vec<String> = sats.iter().map(|s| format!("{s:>3}")).collect();
    let sats: Vec<&str> = sats.iter().map(String::as_str).collect();
    let blank = |i: usize, k: usize| (i == 3 && k == 1) || (i == 13 && k >= 5);
    let mut text = header_v2();
    text += &v2_epoch("10  3 18  5  0  0.0000000", 0, &sats, Some(" 0.000123456"), 0, blank);
    text += &hl("a comment between the records of an epoch is passed over", "COMMENT");
    text += &v2_epoch("10  3 18  5  0 30.0000000", 1, &sats[..3], None, 1, |_, _| false);
    let f = read("v2.11o", &text).unwrap();
    assert!(f.warnings.iter().all(|w| matches!(w, ObsWarning::HeaderFirstObsMismatch { .. })), "{:?}", f.warnings);
    assert_eq!(f.epochs.len(), 2);
    let e = &f.epochs[0];
    assert_eq!(e.flag, EpochFlag::Ok);
    assert_eq!(e.clock_offset_s, Some(0.000123456));
    assert_eq!(e.sats.len(), 14);
    let ids: Vec<String> = e.sats.iter().map(|s| s.sat.to_string()).collect();
    assert_eq!(
        ids,
        ["G01", "G02", "G03", "G04", "G05", "G06", "G07", "G08", "G09", "G10", "G11", "G12", "G13", "R07"],
        "sorted, the blank letter read as GPS"
    );
    let gps = ["C1C", "C1W", "L1C", "L2W", "C2W", "D1C", "S1C"];
    let glo = ["C1C", "C1P", "L1C", "L2P", "C2P", "D1C", "S1C"];
    for (i, name) in sats.iter().enumerate() {
        let sat: SatId = name.trim().parse().unwrap();
        let s = e.sat(sat).unwrap();
        let names = if sat.constellation == Constellation::Glonass { glo } else { gps };
        let want: Vec<&str> = (0..7).filter(|&k| !blank(i, k)).map(|k| names[k]).collect();
        let got: Vec<String> = s.signals.iter().map(|(c, _)| c.to_string()).collect();
        assert_eq!(got, want, "{sat}");
        for k in (0..7).filter(|&k| !blank(i, k)) {
            let v = s.get(code(names[k])).unwrap();
            assert_eq!(v.value, value_as_written(v2_value(i, k, 0)), "{sat} {}", names[k]);
            assert_eq!(v.lli, (k == 2).then_some(1), "{sat} {}", names[k]);
            assert_eq!(v.snr, Some(5 + (k as u8 % 4)), "{sat} {}", names[k]);
        }
    }
    assert_eq!(f.epochs[1].flag, EpochFlag::PowerFailure);
    assert_eq!(f.epochs[1].clock_offset_s, None);
    assert_eq!(f.epochs[1].sats.len(), 3);
    // The rinex crate reads the plain second epoch the same way, but not the first: it trims the
    // continuation line of the satellite list, so the blank system letter of "  5" shifts the list
    // ("5R0", "7"), it stops at the satellite it cannot read and its values land on the wrong types.
    let k = read_obs_text(Path::new("v2.11o"), &text, NATIVE.with_decoder(ObsDecoder::RinexCrate)).unwrap();
    assert_eq!(k.epochs[1], f.epochs[1]);
    assert_ne!(k.epochs[0], f.epochs[0]);
}

/// RINEX 3.04 GPS header with the types C1C L1C D1C S1C.
fn header_v3() -> String {
    let mut s = String::new();
    s += &hl("     3.04           OBSERVATION DATA    G: GPS", "RINEX VERSION / TYPE");
    s += &hl("TEST", "MARKER NAME");
    s += &hl("  4789013.0077   176610.1555  4195034.8091", "APPROX POSITION XYZ");
    s += &hl("        0.0000        0.0000        0.0000", "ANTENNA: DELTA H/E/N");
    s += &hl("G    4 C1C L1C D1C S1C", "SYS / # / OBS TYPES");
    s += &hl("  2024     6    24     8    20    0.0000000     GPS", "TIME OF FIRST OBS");
    s += &hl("", "END OF HEADER");
    s
}

fn v3_epoch(sec: u32, flag: u8, sats: &[(&str, [f64; 4])], clock: &str) -> String {
    let mut s = format!("> 2024 06 24 08 20 {sec:2}.0000000  {flag}{:3}      {clock}\n", sats.len());
    for (sat, v) in sats {
        s += sat;
        for (k, x) in v.iter().enumerate() {
            s += &obs(Some(*x), (k == 1).then_some(0), Some(7));
        }
        s += "\n";
    }
    s
}

#[test]
fn rinex3_short_lines_zero_values_events_slips_repeats_and_order() {
    let a = [21_000_000.125, 110_000_000.5, -1234.25, 45.0];
    let mut text = header_v3();
    text += &v3_epoch(0, 0, &[("G07", a), ("G05", a)], "  0.000000001250");
    // A line that ends early: only C1C and L1C (the rest blank); a zero value kept as written.
    text += "> 2024 06 24 08 20  1.0000000  0  1\n";
    text += &format!("G05{}{}\n", obs(Some(0.0), None, None), obs(Some(2.5), Some(1), None));
    // Event flag 4 (header records follow) and a cycle-slip record (flag 6).
    text += "> 2024 06 24 08 20  1.5000000  4  1\n";
    text += &hl("receiver reset", "COMMENT");
    text += &v3_epoch(1, 6, &[("G05", a)], "");
    // Out of order, and 08:20:03 written twice: the last one is kept.
    text += &v3_epoch(3, 0, &[("G05", [1.0, 2.0, 3.0, 4.0])], "");
    text += &v3_epoch(2, 0, &[("G05", a)], "");
    text += &v3_epoch(3, 0, &[("G05", [5.0, 6.0, 7.0, 8.0])], "");
    let f = read("v3.obs", &text).unwrap();
    let secs: Vec<f64> = f.epochs.iter().map(|e| e.time.diff_s(f.epochs[0].time)).collect();
    assert_eq!(secs, [0.0, 1.0, 2.0, 3.0]);
    assert_eq!(f.epochs[0].clock_offset_s, Some(1.25e-9));
    assert_eq!(f.epochs[0].sats.iter().map(|s| s.sat.prn).collect::<Vec<_>>(), [5, 7]);
    let g05 = f.epochs[1].sat(SatId::gps(5)).unwrap();
    assert_eq!(g05.signals.len(), 2);
    assert_eq!(g05.get(code("C1C")).unwrap().value, 0.0);
    assert_eq!((g05.get(code("L1C")).unwrap().value, g05.get(code("L1C")).unwrap().lli), (2.5, Some(1)));
    assert_eq!(f.epochs[3].sat(SatId::gps(5)).unwrap().get(code("C1C")).unwrap().value, 5.0);
    assert_eq!(f.events.len(), 2);
    assert_eq!((f.events[0].flag, f.events[0].records.len()), (EpochFlag::Event(4), 1));
    assert_eq!((f.events[1].flag, f.events[1].records.len()), (EpochFlag::CycleSlip, 0));
    let header_lines = header_v3().lines().count();
    let repeat_line = header_lines + 3 + 2 + 2 + 2 + 2 + 2 + 1;
    assert_eq!(
        f.warnings,
        [ObsWarning::EpochSkipped {
            line: Some(repeat_line),
            detail: "epoch repeated (same time and flag): the last one is kept".into()
        }]
    );
}

/// Replaces the byte at 1-based (line, column) of `text`.
fn poke(text: &str, line: usize, column: usize, c: u8) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut b = std::mem::take(&mut lines[line - 1]).into_bytes();
    b[column - 1] = c;
    lines[line - 1] = String::from_utf8(b).unwrap();
    lines.join("\n") + "\n"
}

fn record_error(e: RinexIoError) -> (usize, usize, String) {
    let msg = e.to_string();
    match e {
        RinexIoError::Record { line, column, .. } => (line, column, msg),
        other => panic!("expected a record error, got {other:?}"),
    }
}

#[test]
fn malformed_fields_are_errors_naming_file_line_and_column() {
    let text = rinex3(&Gen::default());
    let header_lines = text.lines().position(|l| l.contains("END OF HEADER")).unwrap() + 1;
    // Epoch 08:20:03: epoch line, then G30 G13 G07 G05; G13 is the second satellite line.
    let line = header_lines + 3 * 5 + 1 + 2;
    assert!(text.lines().nth(line - 1).unwrap().starts_with("G13"));
    // Type k starts at column 4 + 16 k (1-based); LLI at +14, signal strength at +15.
    for (column, c, what) in [
        (4 + 16 + 6, b'x', "G13 L1C: value"),
        (4 + 16 * 3 + 13, b'-', "G13 S1C: value"),
        (4 + 16 + 14, b'x', "G13 L1C: loss-of-lock indicator 'x' is not a digit"),
        (4 + 16 + 14, b'8', "G13 L1C: loss-of-lock indicator 8 outside 0–7"),
        (4 + 15, b'*', "G13 C1C: signal strength '*' is not a digit"),
        (3, b'x', "satellite \"G1x\""),
    ] {
        let bad = poke(&text, line, column, c);
        let (l, col, msg) = record_error(read("bad.obs", &bad).unwrap_err());
        let at = if what.contains("value") { 4 + 16 * ((column - 4) / 16) } else { column };
        let at = if what.starts_with("satellite") { 1 } else { at };
        assert_eq!((l, col), (line, at), "{msg}");
        assert!(msg.contains("bad.obs") && msg.contains(what), "{msg}");
        // The same corruption in lenient mode is still an error (only truncation is lenient).
        assert!(read_obs_text(Path::new("bad.obs"), &bad, ObsReadOptions::LENIENT).is_err());
    }
    // Receiver clock offset (columns 42–56).
    let mut v3 = header_v3();
    v3 += &v3_epoch(0, 0, &[("G05", [1.0, 2.0, 3.0, 4.0])], "  0.0000x0001250");
    let (l, col, msg) = record_error(read("clock.obs", &v3).unwrap_err());
    assert_eq!((l, col), (header_v3().lines().count() + 1, 42), "{msg}");
    assert!(msg.contains("receiver clock offset"), "{msg}");

    // RINEX 2: a value on the second data line of a satellite (type D1 = 6th, column 1), and the
    // satellite list.
    let text = rinex2(&Gen::default());
    let header_lines = text.lines().position(|l| l.contains("END OF HEADER")).unwrap() + 1;
    // Epoch 2 (index 1): epoch line, then 2 lines per satellite G05 G07 G13 G30; G07's second line.
    let line = header_lines + 9 + 1 + 2 + 2;
    let bad = poke(&text, line, 8, b'/');
    let (l, col, msg) = record_error(read("bad.11o", &bad).unwrap_err());
    assert_eq!((l, col), (line, 1), "{msg}");
    assert!(msg.contains("G07 D1: value"), "{msg}");
    let epoch_line = header_lines + 9 + 1;
    let bad = poke(&text, epoch_line, 33 + 3 + 2, b'?');
    let (l, col, msg) = record_error(read("bad.11o", &bad).unwrap_err());
    assert_eq!((l, col), (epoch_line, 33 + 3), "{msg}");
    assert!(msg.contains("satellite \"G0?\""), "{msg}");
}

#[test]
fn a_cut_last_epoch_is_truncation_not_a_malformed_field() {
    // The file ends right after the sign of the last value: decoding it would fail, but the epoch
    // is incomplete, which the truncation policy reports.
    let text = rinex3(&Gen::default());
    let last = text.trim_end().rfind('\n').unwrap() + 1;
    let mut cut = text[..last].to_string();
    cut += &text[last..last + 3 + 16 * 2];
    cut += "        -";
    let e = read("cut.obs", &cut).unwrap_err();
    assert!(matches!(&e, RinexIoError::Truncated { detail, .. } if detail.contains("cut")), "{e:?}");
    let f = read_obs_text(Path::new("cut.obs"), &cut, ObsReadOptions::LENIENT).unwrap();
    assert_eq!(f.epochs.len(), 9);
}
