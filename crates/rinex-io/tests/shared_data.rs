//! Real-data tests on `../shared/data` (or `$RTKWAVE_DATA`): epoch counts against the headers and the
//! interval, satellite counts per epoch against an independent walk of the raw text, and values
//! checked against the raw text. When the data is absent the tests say so and return.

use rtkwave_core::{Constellation, GpsTime, ObsCode, SatId};
use rtkwave_rinex_io::{read_nav, read_obs, ObsFile, ObsWarning};
use std::io::Read;
use std::path::PathBuf;

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("RTKWAVE_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("shared data not found at {}; skipping", dir.display());
        None
    }
}

fn file(rel: &str) -> Option<PathBuf> {
    let p = data_dir()?.join(rel);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("shared data file {} not found; skipping", p.display());
        None
    }
}

fn raw_text(p: &PathBuf) -> String {
    let bytes = std::fs::read(p).unwrap();
    if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut s = String::new();
        flate2::read::GzDecoder::new(bytes.as_slice()).read_to_string(&mut s).unwrap();
        s
    } else {
        String::from_utf8(bytes).unwrap()
    }
}

/// Declared satellite count of every epoch line, by a walk written for these files only: RINEX 3 epoch
/// lines start with `>`; the RINEX 2 files here have 5 types (one data line per satellite).
fn declared_counts(text: &str, v3: bool) -> Vec<usize> {
    let body = &text[text.find("END OF HEADER").unwrap()..];
    let mut out = Vec::new();
    let mut lines = body.lines().skip(1);
    while let Some(l) = lines.next() {
        if v3 {
            if let Some(rest) = l.strip_prefix('>') {
                out.push(rest[31..34].trim().parse().unwrap());
            }
        } else {
            let n: usize = l[29..32].trim().parse().unwrap();
            out.push(n);
            for _ in 0..(n.div_ceil(12) - 1) + n {
                lines.next();
            }
        }
    }
    out
}

fn t(y: i32, mo: u8, d: u8, h: u8, mi: u8, s: f64) -> GpsTime {
    GpsTime::from_calendar(y, mo, d, h, mi, s).unwrap()
}

fn code(s: &str) -> ObsCode {
    ObsCode::new(s).unwrap()
}

fn value(f: &ObsFile, epoch: usize, sat: SatId, c: &str) -> (f64, Option<u8>, Option<u8>) {
    let v = f.epochs[epoch].sat(sat).unwrap_or_else(|| panic!("{sat} missing")).get(code(c)).unwrap();
    (v.value, v.lli, v.snr)
}

fn check_every_epoch(f: &ObsFile, raw: &str, v3: bool, first: GpsTime, n: usize) {
    assert_eq!(f.epochs.len(), n);
    let interval = f.header.interval_s.unwrap();
    for (k, e) in f.epochs.iter().enumerate() {
        assert_eq!(e.time, first.add_s(k as f64 * interval), "epoch {k}");
        assert!(e.sats.windows(2).all(|w| w[0].sat < w[1].sat), "sats sorted at epoch {k}");
    }
    let declared = declared_counts(raw, v3);
    assert_eq!(declared.len(), n);
    for (k, (e, d)) in f.epochs.iter().zip(&declared).enumerate() {
        assert_eq!(e.sats.len(), *d, "satellites at epoch {k} ({})", e.time);
    }
    assert!(
        !f.warnings.iter().any(|w| matches!(
            w,
            ObsWarning::Gap { .. } | ObsWarning::EpochSkipped { .. } | ObsWarning::Truncated { .. }
        )),
        "{:?}",
        f.warnings
    );
}

#[test]
fn upc1_and_upc2_rinex211_gz() {
    for (name, marker, pos, g19_c1, g07_l2) in [
        ("UPC10770.11o.gz", "UPC1", [4789013.0077, 176610.1555, 4195034.8091], 22907163.076, -2581350.785),
        ("UPC20770.11o.gz", "UPC2", [4789031.3284, 176583.3954, 4195015.1071], 22328592.731, -4106933.395),
    ] {
        let Some(p) = file(&format!("glab-upc1-upc2-2010/{name}")) else { return };
        let f = read_obs(&p).unwrap();
        let h = &f.header;
        assert_eq!((h.version.major, h.version.minor), (2, 11));
        assert_eq!(h.marker_name, marker);
        let ap = h.approx_position_m.unwrap();
        assert_eq!([ap.x, ap.y, ap.z], pos);
        assert_eq!(h.antenna_delta_hen_m, [0.0; 3]);
        assert_eq!(h.interval_s, Some(1.0));
        assert_eq!(h.receiver_type, "SEPT POLARX2");
        assert_eq!(h.antenna_type, "-");
        // Stale header (PROVENANCE): TIME OF FIRST OBS 00:00:00, data 05:00:00–05:59:59.
        assert_eq!(h.time_of_first_obs, Some(t(2010, 3, 18, 0, 0, 0.0)));
        assert!(f.warnings.iter().any(|w| matches!(w, ObsWarning::HeaderFirstObsMismatch { .. })));
        let codes: Vec<String> = h.codes(Constellation::Gps).iter().map(|c| c.to_string()).collect();
        assert_eq!(codes, ["C1C", "L1C", "L2W", "C2W", "C1W"]);
        let raw = raw_text(&p);
        check_every_epoch(&f, &raw, false, t(2010, 3, 18, 5, 0, 0.0), 3600);
        assert_eq!(f.epochs.last().unwrap().time, t(2010, 3, 18, 5, 59, 59.0));
        assert_eq!(f.epochs[0].sats.len(), 9);
        // Values of the first epoch as written (first satellite G19, third G07).
        assert_eq!(value(&f, 0, SatId::gps(19), "C1C"), (g19_c1, None, Some(8)));
        assert_eq!(value(&f, 0, SatId::gps(7), "L2W").0, g07_l2);
        assert!(f.epochs.iter().all(|e| e.sats.iter().all(|s| s.sat.constellation == Constellation::Gps)));
    }
}

#[test]
fn upc1_last_epoch_values() {
    let Some(p) = file("glab-upc1-upc2-2010/UPC10770.11o.gz") else { return };
    let f = read_obs(&p).unwrap();
    // Epoch 05:59:58: 11 satellites G19 G16 G26 G24 G21 G22 G11 G06 G18 G03 G14; G19 first line:
    //   20624347.267 9 -28925154.965 9 -22377836.278 9  20624345.609 9  20624345.653 9
    let e = f.epochs.len() - 2;
    assert_eq!(f.epochs[e].time, t(2010, 3, 18, 5, 59, 58.0));
    assert_eq!(f.epochs[e].sats.len(), 11);
    let g19 = SatId::gps(19);
    assert_eq!(value(&f, e, g19, "C1C"), (20624347.267, None, Some(9)));
    assert_eq!(value(&f, e, g19, "L1C").0, -28925154.965);
    assert_eq!(value(&f, e, g19, "L2W").0, -22377836.278);
    assert_eq!(value(&f, e, g19, "C2W").0, 20624345.609);
    assert_eq!(value(&f, e, g19, "C1W").0, 20624345.653);
}

#[test]
fn matrtklib_rinex304_with_x1_channel_numbers() {
    for name in ["base.obs", "rover.obs"] {
        let Some(p) = file(&format!("matrtklib-static-2024/{name}")) else { return };
        let f = read_obs(&p).unwrap();
        let h = &f.header;
        assert_eq!((h.version.major, h.version.minor), (3, 4));
        assert_eq!(h.receiver_type, "SEPT MOSAIC-X5");
        assert_eq!(h.antenna_type, "Unknown");
        assert_eq!(h.time_of_first_obs, Some(t(2024, 6, 24, 8, 20, 0.0)));
        assert_eq!(h.time_of_last_obs, Some(t(2024, 6, 24, 8, 25, 0.0)));
        let gps = h.obs_types.iter().find(|t| t.constellation == Constellation::Gps).unwrap();
        assert_eq!(gps.written.len(), 17);
        assert_eq!(gps.written[0], "X1");
        assert_eq!(gps.codes[0], None);
        assert_eq!(h.codes(Constellation::Gps).len(), 16);
        let raw = raw_text(&p);
        check_every_epoch(&f, &raw, true, t(2024, 6, 24, 8, 20, 0.0), 301);
        if name == "base.obs" {
            assert_eq!(f.header.marker_name, "SEPT");
            let ap = h.approx_position_m.unwrap();
            assert_eq!([ap.x, ap.y, ap.z], [-3817680.7270, 3562839.5216, 3650159.2407]);
            assert_eq!(f.epochs[0].sats.len(), 57);
            // C01: X1 = 9.000 (channel), then C2I 36689218.704 7, L2I 191050392.041 0 7, D2I 305.142 7.
            let c01 = SatId { constellation: Constellation::BeiDou, prn: 1 };
            assert_eq!(value(&f, 0, c01, "C2I"), (36689218.704, None, Some(7)));
            assert_eq!(value(&f, 0, c01, "L2I"), (191050392.041, Some(0), Some(7)));
            assert_eq!(value(&f, 0, c01, "D2I").0, 305.142);
            assert_eq!(value(&f, 0, c01, "S2I").0, 43.469);
            // G05: C1C 20437584.735 7, L1C 107400233.901 0 7, D1C 39.609 7, S1C 47.031, C2W 20437579.112 8.
            let g05 = SatId::gps(5);
            assert_eq!(value(&f, 0, g05, "C1C"), (20437584.735, None, Some(7)));
            assert_eq!(value(&f, 0, g05, "L1C"), (107400233.901, Some(0), Some(7)));
            assert_eq!(value(&f, 0, g05, "D1C").0, 39.609);
            assert_eq!(value(&f, 0, g05, "S1C").0, 47.031);
            assert_eq!(value(&f, 0, g05, "C2W"), (20437579.112, None, Some(8)));
            assert_eq!(f.epochs[300].sats.len(), 56);
        }
    }
}

#[test]
fn spirent_rinex304_simulated() {
    for name in ["Base-static_MO_Spirent.obs", "Rover-static-2km-east_MO_Spirent.obs", "Rover-dynamic_MO_Spirent.obs"] {
        let Some(p) = file(&format!("instinct-spirent-sim-rtk-2023/iono-Klob_tropo-Saast/{name}")) else { return };
        let f = read_obs(&p).unwrap();
        let raw = raw_text(&p);
        check_every_epoch(&f, &raw, true, t(2023, 1, 8, 10, 0, 0.0), 601);
        assert_eq!(f.epochs[0].clock_offset_s, Some(0.0));
        let gal: Vec<String> = f.header.codes(Constellation::Galileo).iter().map(|c| c.to_string()).collect();
        assert_eq!(gal.len(), 32);
        assert_eq!(&gal[..4], ["C1B", "L1B", "D1B", "S1B"]);
        if name.starts_with("Base") {
            // G08: 25065224.554 9 131718593.471 9 -1476.856 9 54.233 9 25065228.662 8 ...
            let g08 = SatId::gps(8);
            assert_eq!(value(&f, 0, g08, "C1C"), (25065224.554, None, Some(9)));
            assert_eq!(value(&f, 0, g08, "L1C").0, 131718593.471);
            assert_eq!(value(&f, 0, g08, "D1C").0, -1476.856);
            assert_eq!(value(&f, 0, g08, "C2X"), (25065228.662, None, Some(8)));
        }
    }
}

#[test]
fn brdc_rinex210_nav() {
    let Some(p) = file("glab-upc1-upc2-2010/brdc0770.11n") else { return };
    let n = read_nav(&p).unwrap();
    assert_eq!((n.version.major, n.version.minor), (2, 10));
    // 194 records in the file (counted by epoch lines), no duplicates of (PRN, Toc, IODE).
    assert_eq!(n.ephemerides.len(), 194);
    assert_eq!(n.other_records, 0);
    assert!(n.warnings.is_empty());
    let k = n.klobuchar.unwrap();
    assert_eq!(k.alpha, [1.1176e-08, 7.4506e-09, -5.9605e-08, -5.9605e-08]);
    assert_eq!(k.beta, [9.0112e+04, 0.0, -1.9661e+05, -6.5536e+04]);
    let mut sats: Vec<u8> = n.ephemerides.iter().map(|e| e.sat.prn).collect();
    sats.dedup();
    assert_eq!(sats.len(), 31, "31 GPS satellites (PROVENANCE)");
    // First record: PRN 1, 10 3 17 23 0 0.0, af0 -9.914208203554E-05 ...
    let e = &n.ephemerides[0];
    assert_eq!(e.sat, SatId::gps(1));
    assert_eq!(e.toc, t(2010, 3, 17, 23, 0, 0.0));
    assert_eq!(e.af0_s, -9.914208203554e-05);
    assert_eq!(e.af1, -3.979039320257e-12);
    assert_eq!(e.iode, 41);
    assert_eq!(e.crs_m, 19.96875);
    assert_eq!(e.delta_n_rad_s, 6.192043637758e-09);
    assert_eq!(e.m0_rad, -2.056284571820e-01);
    assert_eq!(e.e, 4.427124164067e-03);
    assert_eq!(e.sqrt_a, 5.154786411285e+03);
    assert_eq!(e.toe, GpsTime::from_week_tow(1575, 342000.0));
    assert_eq!(e.toe, e.toc);
    assert_eq!(e.omega0_rad, -1.478049355488e+00);
    assert_eq!(e.i0_rad, 9.635294821619e-01);
    assert_eq!(e.omega_dot_rad_s, -8.424993791951e-09);
    assert_eq!(e.idot_rad_s, 1.250052069686e-10);
    assert_eq!(e.ura_m, 64.0);
    assert_eq!(e.health, 63);
    assert_eq!(e.tgd_s, -1.909211277962e-08);
    assert_eq!(e.iodc, 297);
    assert_eq!(e.fit_interval_h, 6.0);
}

#[test]
fn matrtklib_rinex304_mixed_nav() {
    let Some(p) = file("matrtklib-static-2024/base.nav") else { return };
    let n = read_nav(&p).unwrap();
    assert_eq!(n.ephemerides.len(), 13, "13 GPS records");
    assert_eq!(n.other_records, 121);
    let k = n.klobuchar.unwrap();
    assert_eq!(k.alpha, [1.8626e-08, 2.2352e-08, -1.1921e-07, -5.9605e-08]);
    assert_eq!(k.beta, [1.2902e+05, 1.6384e+05, -1.9661e+05, -2.6214e+05]);
    // G05 2024 06 24 10 00 00 -1.774230040610E-04 ...; IODE 72, toe 1.224E+05, week 2320.
    let e = n.ephemerides.iter().find(|e| e.sat == SatId::gps(5)).unwrap();
    assert_eq!(e.toc, t(2024, 6, 24, 10, 0, 0.0));
    assert_eq!(e.af0_s, -1.774230040610e-04);
    assert_eq!(e.iode, 72);
    assert_eq!(e.crs_m, -9.821875e+01);
    assert_eq!(e.sqrt_a, 5.153635631561e+03);
    assert_eq!(e.toe, GpsTime::from_week_tow(2320, 122400.0));
    assert_eq!(e.tgd_s, -1.071020960808e-08);
    assert_eq!(e.iodc, 72);
    assert_eq!(e.fit_interval_h, 4.0);
    assert!(n.ephemerides.iter().all(|e| e.toe >= t(2024, 6, 24, 8, 0, 0.0) && e.toe <= t(2024, 6, 24, 10, 0, 0.0)));
}

#[test]
fn spirent_rinex304_gps_nav_d_exponents() {
    let Some(p) = file("instinct-spirent-sim-rtk-2023/RINEX_GN_Spirent.23N") else { return };
    let n = read_nav(&p).unwrap();
    assert_eq!(n.ephemerides.len(), 31);
    // G05 2023 01 08 10 00 00-1.111798919737D-04 ... toe 3.6D+04, week 2244.
    let e = n.ephemerides.iter().find(|e| e.sat == SatId::gps(5)).unwrap();
    assert_eq!(e.af0_s, -1.111798919737e-04);
    assert_eq!(e.crs_m, -1.249062500000e+02);
    assert_eq!(e.e, 5.806419067085e-03);
    assert_eq!(e.toe, GpsTime::from_week_tow(2244, 36000.0));
    assert_eq!(e.ura_m, 1.2);
    assert_eq!(n.klobuchar.unwrap().alpha[0], 4.6566e-09);
    // The Galileo file holds no GPS record.
    let Some(p) = file("instinct-spirent-sim-rtk-2023/RINEX_EN_Spirent.23L") else { return };
    let n = read_nav(&p).unwrap();
    assert!(n.ephemerides.is_empty());
    assert_eq!(n.other_records, 26);
}
