//! Bad input: each case gives a clear error naming the file (and the line or epoch where known).

mod common;
use common::*;
use rtkwave_core::{Constellation, EpochFlag, SatId};
use rtkwave_rinex_io::{
    read_nav, read_nav_text, read_obs, read_obs_bytes, read_obs_text, read_obs_with, ObsReadOptions, ObsWarning,
    RinexIoError,
};
use std::path::{Path, PathBuf};

fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rtkwave-rinex-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

const LENIENT: ObsReadOptions = ObsReadOptions::LENIENT;

#[test]
fn missing_file() {
    let p = Path::new("/nonexistent/dir/UPC10770.11o");
    let e = read_obs(p).unwrap_err();
    assert!(matches!(e, RinexIoError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("/nonexistent/dir/UPC10770.11o"), "{e}");
    assert!(matches!(read_nav(p).unwrap_err(), RinexIoError::Io { .. }));
}

#[test]
fn empty_file() {
    for (name, bytes) in [("empty.obs", &b""[..]), ("blank.obs", &b"  \n\n  \n"[..])] {
        let p = tmp(name, bytes);
        let e = read_obs(&p).unwrap_err();
        assert!(matches!(e, RinexIoError::Empty { .. }), "{e:?}");
        assert!(e.to_string().contains(name) && e.to_string().contains("empty"), "{e}");
        assert!(matches!(read_nav(&p).unwrap_err(), RinexIoError::Empty { .. }));
    }
    // An empty gzip stream is empty too.
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    std::io::Write::write_all(&mut gz, b"").unwrap();
    let p = tmp("empty.obs.gz", &gz.finish().unwrap());
    assert!(matches!(read_obs(&p).unwrap_err(), RinexIoError::Empty { .. }));
}

#[test]
fn not_rinex() {
    let p = tmp("notes.txt", b"hello world\nthis is not a RINEX file\n");
    let e = read_obs(&p).unwrap_err();
    assert!(matches!(e, RinexIoError::NotRinex { line: 1, .. }), "{e:?}");
    assert!(e.to_string().contains("notes.txt"), "{e}");
}

#[test]
fn nav_given_as_obs_and_obs_given_as_nav() {
    let p = tmp("brdc.10n", nav2().as_bytes());
    let e = read_obs(&p).unwrap_err();
    assert!(matches!(&e, RinexIoError::WrongType { expected: "observation", .. }), "{e:?}");
    assert!(e.to_string().contains("brdc.10n") && e.to_string().contains("N: GPS NAV DATA"), "{e}");
    let p = tmp("obs.24o", rinex3(&Gen::default()).as_bytes());
    let e = read_nav(&p).unwrap_err();
    assert!(matches!(&e, RinexIoError::WrongType { expected: "GPS navigation", .. }), "{e:?}");
    assert!(e.to_string().contains("obs.24o"), "{e}");
}

#[test]
fn generated_files_read_back_exactly() {
    for v3 in [true, false] {
        let g = Gen { prns: (1..=14).rev().collect(), ..Gen::default() };
        let text = if v3 { rinex3(&g) } else { rinex2(&g) };
        let f = read_obs_text(Path::new("gen"), &text, ObsReadOptions::default()).unwrap();
        assert_eq!(f.epochs.len(), 10);
        assert!(f.warnings.is_empty(), "{:?}", f.warnings);
        let interval = if v3 { 1.0 } else { 30.0 };
        for (e, ep) in f.epochs.iter().enumerate() {
            assert_eq!(ep.time.nanos() - f.epochs[0].time.nanos(), e as i64 * interval as i64 * 1_000_000_000);
            assert_eq!(ep.flag, EpochFlag::Ok);
            assert_eq!(ep.sats.len(), 14);
            for (i, s) in ep.sats.iter().enumerate() {
                assert_eq!(s.sat, SatId::gps(i as u8 + 1));
                let prn = s.sat.prn;
                let codes: Vec<String> = s.signals.iter().map(|(c, _)| c.to_string()).collect();
                if v3 {
                    assert_eq!(codes, ["C1C", "L1C", "D1C", "S1C"]);
                    for (k, (_, v)) in s.signals.iter().enumerate() {
                        // F14.3 as written.
                        assert_eq!(v.value, format!("{:.3}", obs_value(prn, k, e)).parse::<f64>().unwrap());
                        assert_eq!(v.snr, Some(7));
                        assert_eq!(v.lli, if k == 1 { Some(0) } else { None });
                    }
                } else {
                    assert_eq!(codes, ["C1C", "C1W", "L1C", "L2W", "C2W", "D1C"]);
                    for (k, (_, v)) in s.signals.iter().enumerate() {
                        assert_eq!(v.value, format!("{:.3}", obs_value(prn, k, e)).parse::<f64>().unwrap());
                        assert_eq!(v.lli, if k == 2 { Some(1) } else { None });
                    }
                }
            }
        }
        let h = &f.header;
        assert_eq!(h.antenna_delta_hen_m, if v3 { [0.1234, 0.01, -0.02] } else { [1.5, 0.0, 0.0] });
        assert_eq!(h.interval_s, Some(interval));
    }
}

#[test]
fn x1_channel_number_is_skipped_without_shifting_columns() {
    let g = Gen { x1: true, ..Gen::default() };
    let f = read_obs_text(Path::new("x1.obs"), &rinex3(&g), ObsReadOptions::default()).unwrap();
    let s = f.epochs[3].sat(SatId::gps(13)).unwrap();
    let codes: Vec<String> = s.signals.iter().map(|(c, _)| c.to_string()).collect();
    assert_eq!(codes, ["C1C", "L1C", "D1C", "S1C"]);
    assert_eq!(s.signals[0].1.value, format!("{:.3}", obs_value(13, 0, 3)).parse::<f64>().unwrap());
    assert_eq!(s.signals[3].1.value, format!("{:.3}", obs_value(13, 3, 3)).parse::<f64>().unwrap());
}

/// Cuts `text` after the line that contains `marker` plus `extra` more lines.
fn cut_after(text: &str, keep_lines: usize) -> String {
    text.split_inclusive('\n').take(keep_lines).collect()
}

#[test]
fn truncated_last_epoch_missing_satellite_lines() {
    let text = rinex3(&Gen::default());
    let header_lines = text.lines().position(|l| l.contains("END OF HEADER")).unwrap() + 1;
    // Keep 9 complete epochs (5 lines each) + the epoch line and 2 of 4 satellite lines of the 10th.
    let cut = cut_after(&text, header_lines + 9 * 5 + 3);
    let p = tmp("cut.obs", cut.as_bytes());
    let e = read_obs(&p).unwrap_err();
    let epoch_line = header_lines + 9 * 5 + 1;
    match &e {
        RinexIoError::Truncated { line, detail, .. } => {
            assert_eq!(*line, epoch_line);
            assert!(detail.contains("declares 4") && detail.contains("only 2"), "{detail}");
            assert!(detail.contains("2024/06/24 08:20:09"), "{detail}");
        }
        _ => panic!("{e:?}"),
    }
    assert!(e.to_string().contains("cut.obs"), "{e}");
    let f = read_obs_with(&p, LENIENT).unwrap();
    assert_eq!(f.epochs.len(), 9, "the incomplete epoch is dropped");
    assert!(f.warnings.iter().any(|w| matches!(w, ObsWarning::Truncated { line, .. } if *line == epoch_line)));
}

#[test]
fn truncated_mid_line_and_missing_tail() {
    for v3 in [true, false] {
        let text = if v3 { rinex3(&Gen::default()) } else { rinex2(&Gen::default()) };
        // Cut in the middle of the last value of the file (no end of line).
        let cut = &text[..text.len() - 6];
        let e = read_obs_text(Path::new("midline.obs"), cut, ObsReadOptions::default()).unwrap_err();
        assert!(matches!(&e, RinexIoError::Truncated { detail, .. } if detail.contains("cut")), "{e:?}");
        let f = read_obs_text(Path::new("midline.obs"), cut, LENIENT).unwrap();
        assert_eq!(f.epochs.len(), 9);
        // Whole epochs missing at the end: detected from TIME OF LAST OBS.
        let header_lines = text.lines().position(|l| l.contains("END OF HEADER")).unwrap() + 1;
        let per_epoch = if v3 { 5 } else { 1 + 4 * 2 };
        let cut = cut_after(&text, header_lines + 7 * per_epoch);
        let e = read_obs_text(Path::new("tail.obs"), &cut, ObsReadOptions::default()).unwrap_err();
        match &e {
            RinexIoError::Truncated { detail, .. } => assert!(detail.contains("3 epoch(s) missing"), "{detail}"),
            _ => panic!("{e:?}"),
        }
        let f = read_obs_text(Path::new("tail.obs"), &cut, LENIENT).unwrap();
        assert_eq!(f.epochs.len(), 7);
    }
}

#[test]
fn truncated_gzip_stream() {
    let text = rinex3(&Gen::default());
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    std::io::Write::write_all(&mut gz, text.as_bytes()).unwrap();
    let bytes = gz.finish().unwrap();
    let full = read_obs_bytes(Path::new("ok.obs.gz"), bytes.clone(), ObsReadOptions::default()).unwrap();
    assert_eq!(full.epochs.len(), 10);
    let e = read_obs_bytes(Path::new("cut.obs.gz"), bytes[..bytes.len() / 2].to_vec(), ObsReadOptions::default())
        .unwrap_err();
    assert!(matches!(e, RinexIoError::Gzip { .. }), "{e:?}");
    assert!(e.to_string().contains("cut.obs.gz"));
}

#[test]
fn gaps_are_warnings() {
    let g = Gen { skip: vec![3, 4, 7], ..Gen::default() };
    let f = read_obs_text(Path::new("gap.obs"), &rinex3(&g), ObsReadOptions::default()).unwrap();
    assert_eq!(f.epochs.len(), 7);
    let gaps: Vec<u64> = f
        .warnings
        .iter()
        .filter_map(|w| if let ObsWarning::Gap { missing, .. } = w { Some(*missing) } else { None })
        .collect();
    assert_eq!(gaps, [2, 1]);
}

#[test]
fn event_epoch_records_are_kept_aside() {
    let text = rinex3(&Gen::default());
    let header_lines = text.lines().position(|l| l.contains("END OF HEADER")).unwrap() + 1;
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let event = vec![
        "> 2024 06 24 08 20  2.5000000  4  2".to_string(),
        format!("{:<60}{:<20}", "receiver restarted", "COMMENT"),
        format!("{:<60}{:<20}", "  4789013.0077   176610.1555  4195034.8091", "APPROX POSITION XYZ"),
    ];
    let at = header_lines + 3 * 5;
    lines.splice(at..at, event);
    let text = lines.join("\n") + "\n";
    let f = read_obs_text(Path::new("event.obs"), &text, ObsReadOptions::default()).unwrap();
    assert_eq!(f.epochs.len(), 10);
    assert_eq!(f.events.len(), 1);
    assert_eq!(f.events[0].flag, EpochFlag::Event(4));
    assert_eq!(f.events[0].line, at + 1);
    assert_eq!(f.events[0].records.len(), 2);
    assert!(f.warnings.is_empty(), "{:?}", f.warnings);
}

#[test]
fn bad_header_fields_name_the_line() {
    let text = rinex3(&Gen::default())
        .replace("  4789013.0077   176610.1555  4195034.8091", "  4789013.0077   xx6610.1555  4195034.8091");
    let e = read_obs_text(Path::new("badpos.obs"), &text, ObsReadOptions::default()).unwrap_err();
    assert!(matches!(e, RinexIoError::Header { line: 7, .. }), "{e:?}");
    let text: String =
        rinex3(&Gen::default()).lines().filter(|l| !l.contains("END OF HEADER")).map(|l| format!("{l}\n")).collect();
    let e = read_obs_text(Path::new("noend.obs"), &text, ObsReadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("END OF HEADER"), "{e}");
}

#[test]
fn nav_record_with_d_exponents_and_bad_record() {
    let n = read_nav_text(Path::new("n.10n"), &nav2()).unwrap();
    assert_eq!(n.ephemerides.len(), 1);
    let e = &n.ephemerides[0];
    assert_eq!(e.sat.constellation, Constellation::Gps);
    assert_eq!(e.af0_s, -9.914208203554e-05);
    assert_eq!(n.klobuchar.unwrap().beta[2], -1.9661e+05);
    // A corrupted field: the only GPS record unreadable → error naming file and line.
    let bad = nav2().replace("5.154786411285D+03", "5.15478641x285D+03");
    let err = read_nav_text(Path::new("bad.10n"), &bad).unwrap_err();
    match &err {
        RinexIoError::NavRecord { line, .. } => assert_eq!(*line, 7),
        _ => panic!("{err:?}"),
    }
    assert!(err.to_string().contains("bad.10n"));
}

#[test]
fn corrupt_epoch_in_the_middle_is_skipped_with_its_line() {
    let text = rinex3(&Gen::default());
    let header_lines = text.lines().position(|l| l.contains("END OF HEADER")).unwrap() + 1;
    let bad_line = header_lines + 4 * 5 + 1; // epoch line of the 5th epoch (08:20:04)
    let text: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == bad_line { l.replace("2024 06 24", "2024 x6 24") } else { l.to_string() } + "\n")
        .collect();
    let f = read_obs_text(Path::new("mid.obs"), &text, ObsReadOptions::default()).unwrap();
    assert_eq!(f.epochs.len(), 9);
    assert!(
        f.warnings.iter().any(|w| matches!(w, ObsWarning::EpochSkipped { line: Some(l), .. } if *l == bad_line)),
        "{:?}",
        f.warnings
    );
    assert!(f.warnings.iter().any(|w| matches!(w, ObsWarning::Gap { missing: 1, .. })));
    assert!(f.warnings.iter().any(|w| w.to_string().contains(&format!("line {bad_line}"))));
}

#[test]
fn crlf_line_endings_read_like_lf() {
    for v3 in [true, false] {
        let text = if v3 { rinex3(&Gen::default()) } else { rinex2(&Gen::default()) };
        let crlf = text.replace('\n', "\r\n");
        let a = read_obs_text(Path::new("lf.obs"), &text, ObsReadOptions::default()).unwrap();
        let b = read_obs_bytes(Path::new("crlf.obs"), crlf.into_bytes(), ObsReadOptions::default()).unwrap();
        assert_eq!(a.epochs, b.epochs);
        assert_eq!(a.header, b.header);
        assert!(b.warnings.is_empty(), "{:?}", b.warnings);
    }
    let nav = nav2().replace('\n', "\r\n");
    let n = rtkwave_rinex_io::read_nav_bytes(Path::new("crlf.10n"), nav.into_bytes()).unwrap();
    assert_eq!(n.ephemerides.len(), 1);
    assert_eq!(n.ephemerides[0].fit_interval_h, 6.0);
}
