//! Small RINEX files generated for the tests (no shared data needed).
#![allow(dead_code)]

/// A header line: content padded to 60 columns, then the label.
pub fn hl(content: &str, label: &str) -> String {
    format!("{content:<60}{label:<20}\n")
}

/// Deterministic observation value of satellite `prn`, type index `k`, epoch `e`.
pub fn obs_value(prn: u8, k: usize, e: usize) -> f64 {
    let base = 20_000_000.0 + prn as f64 * 100_000.0 + e as f64 * 3.125;
    match k % 4 {
        0 => base + k as f64 * 0.5,
        1 => base / 0.190293672798 + k as f64,
        2 => -1000.0 + prn as f64 * 10.0 + e as f64 * 0.25,
        _ => 40.0 + prn as f64 * 0.25,
    }
}

fn value_field(v: f64, lli: Option<u8>, snr: Option<u8>) -> String {
    let l = lli.map(|d| char::from(b'0' + d)).unwrap_or(' ');
    let s = snr.map(|d| char::from(b'0' + d)).unwrap_or(' ');
    format!("{v:14.3}{l}{s}")
}

/// Options of the generated observation files.
pub struct Gen {
    pub epochs: usize,
    pub prns: Vec<u8>,
    /// Header TIME OF LAST OBS written.
    pub last_obs: bool,
    /// Epoch indices left out (a gap).
    pub skip: Vec<usize>,
    /// Leading Septentrio-style `X1` channel-number type.
    pub x1: bool,
}

impl Default for Gen {
    fn default() -> Self {
        Gen { epochs: 10, prns: vec![5, 7, 13, 30], last_obs: true, skip: vec![], x1: false }
    }
}

/// A RINEX 3.04 GPS observation file, types C1C L1C D1C S1C (and X1 first when asked), 1 s interval
/// from 2024-06-24 08:20:00 GPST. Satellites are written in reverse PRN order (the reader sorts).
pub fn rinex3(g: &Gen) -> String {
    let mut s = String::new();
    s += &hl("     3.04           OBSERVATION DATA    G: GPS", "RINEX VERSION / TYPE");
    s += &hl("gen                 rtkwave             20240624 120000 UTC", "PGM / RUN BY / DATE");
    s += &hl("TEST", "MARKER NAME");
    s += &hl("TESTNUM", "MARKER NUMBER");
    s += &hl("123                 TESTRX              1.0", "REC # / TYPE / VERS");
    s += &hl("456                 TESTANT         NONE", "ANT # / TYPE");
    s += &hl("  4789013.0077   176610.1555  4195034.8091", "APPROX POSITION XYZ");
    s += &hl("        0.1234        0.0100       -0.0200", "ANTENNA: DELTA H/E/N");
    if g.x1 {
        s += &hl("G    5 X1  C1C L1C D1C S1C", "SYS / # / OBS TYPES");
    } else {
        s += &hl("G    4 C1C L1C D1C S1C", "SYS / # / OBS TYPES");
    }
    s += &hl("     1.000", "INTERVAL");
    s += &hl("  2024     6    24     8    20    0.0000000     GPS", "TIME OF FIRST OBS");
    if g.last_obs {
        s += &hl(&format!("  2024     6    24     8    20   {:>2}.0000000     GPS", g.epochs - 1), "TIME OF LAST OBS");
    }
    s += &hl("", "END OF HEADER");
    for e in 0..g.epochs {
        if g.skip.contains(&e) {
            continue;
        }
        s += &format!("> 2024 06 24 08 {:02} {:>2}.0000000  0 {:>2}\n", 20 + e / 60, e % 60, g.prns.len());
        for &prn in g.prns.iter().rev() {
            s += &format!("G{prn:02}");
            if g.x1 {
                s += &value_field(prn as f64 + 1.0, None, None);
            }
            for k in 0..4 {
                let lli = if k == 1 { Some(0) } else { None };
                s += &value_field(obs_value(prn, k, e), lli, Some(7));
            }
            s += "\n";
        }
    }
    s
}

/// A RINEX 2.11 GPS observation file with the types C1 P1 L1 L2 P2 D1 (two data lines per satellite).
pub fn rinex2(g: &Gen) -> String {
    let mut s = String::new();
    s += &hl("     2.11           OBSERVATION DATA    G (GPS)", "RINEX VERSION / TYPE");
    s += &hl("gen                 rtkwave             20100318 120000", "PGM / RUN BY / DATE");
    s += &hl("TST2", "MARKER NAME");
    s += &hl("789                 RX2                 2.0", "REC # / TYPE / VERS");
    s += &hl("012                 ANT2", "ANT # / TYPE");
    s += &hl("  4789031.3284   176583.3954  4195015.1071", "APPROX POSITION XYZ");
    s += &hl("        1.5000        0.0000        0.0000", "ANTENNA: DELTA H/E/N");
    s += &hl("     6    C1    P1    L1    L2    P2    D1", "# / TYPES OF OBSERV");
    s += &hl("    30.000", "INTERVAL");
    s += &hl("  2010     3    18     5     0    0.0000000     GPS", "TIME OF FIRST OBS");
    if g.last_obs {
        let end = (g.epochs - 1) * 30;
        s += &hl(
            &format!("  2010     3    18     5  {:>4}   {:>2}.0000000     GPS", end / 60, end % 60),
            "TIME OF LAST OBS",
        );
    }
    s += &hl("", "END OF HEADER");
    for e in 0..g.epochs {
        if g.skip.contains(&e) {
            continue;
        }
        let secs = e * 30;
        let list: String = g.prns.iter().map(|p| format!("G{p:02}")).collect();
        let (first, rest) = list.split_at(list.len().min(36));
        s += &format!(" 10  3 18  5 {:>2} {:>2}.0000000  0{:>3}{first}\n", secs / 60, secs % 60, g.prns.len());
        for chunk in rest.as_bytes().chunks(36) {
            s += &format!("{:32}{}\n", "", std::str::from_utf8(chunk).unwrap());
        }
        for &prn in &g.prns {
            for k in 0..6 {
                s += &value_field(obs_value(prn, k, e), if k == 2 { Some(1) } else { None }, Some(6));
                if k == 4 || k == 5 {
                    s += "\n";
                }
            }
        }
    }
    s
}

/// A RINEX 2.10 GPS navigation file with one record (the first record of brdc0770.11n, retyped) and
/// a RINEX 3 mixed one with a GPS, a GLONASS (4 lines) and a Galileo record.
pub fn nav2() -> String {
    let mut s = String::new();
    s += &hl("     2.10           N: GPS NAV DATA", "RINEX VERSION / TYPE");
    s += &hl("    1.1176D-08  7.4506D-09 -5.9605D-08 -5.9605D-08", "ION ALPHA");
    s += &hl("    9.0112D+04  0.0000D+00 -1.9661D+05 -6.5536D+04", "ION BETA");
    s += &hl("", "END OF HEADER");
    s += " 1 10  3 17 23  0  0.0-9.914208203554D-05-3.979039320257D-12 0.000000000000D+00\n";
    s += "    4.100000000000D+01 1.996875000000D+01 6.192043637758D-09-2.056284571820D-01\n";
    s += "    1.041218638420D-06 4.427124164067D-03 3.781169652939D-06 5.154786411285D+03\n";
    s += "    3.420000000000D+05-7.450580596924D-09-1.478049355488D+00 6.705522537231D-08\n";
    s += "    9.635294821619D-01 3.039062500000D+02 8.682395744862D-01-8.424993791951D-09\n";
    s += "    1.250052069686D-10 1.000000000000D+00 1.575000000000D+03 0.000000000000D+00\n";
    s += "    6.400000000000D+01 6.300000000000D+01-1.909211277962D-08 2.970000000000D+02\n";
    s += "    3.361920000000D+05 6.000000000000D+00\n";
    s
}
