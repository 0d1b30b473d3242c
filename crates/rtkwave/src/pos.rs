//! RTKLIB solution format (`.pos`), so that rtkplot and scripts written for RTKLIB open our output.
//!
//! Layout follows RTKLIB 2.4.x `outsolheads` / `outpos` with `llh` coordinates: a `%`-comment header with the
//! options used, a column line, then one line per epoch:
//! `GPST latitude(deg) longitude(deg) height(m) Q ns sdn sde sdu sdne sdeu sdun age(s) ratio`, where Q = 1 fixed,
//! 2 float, 5 single; the cross terms are RTKLIB's signed square roots of the ENU covariance entries.

use crate::fixed_fmt::{push_fixed, push_uint};
use rtkwave_core::{coords::ecef_to_enu_rotation, Ecef, Geodetic, GpsTime};
use std::fmt::Write as _;

/// Solution quality flag (RTKLIB's Q column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Quality {
    /// Integer ambiguities fixed (Q = 1).
    Fixed,
    /// Float ambiguities (Q = 2).
    Float,
    /// Code-only single point (Q = 5).
    Single,
}

impl Quality {
    /// RTKLIB's numeric code.
    pub fn code(self) -> u8 {
        match self {
            Quality::Fixed => 1,
            Quality::Float => 2,
            Quality::Single => 5,
        }
    }
}

/// One solution line.
#[derive(Debug, Clone, Copy)]
pub struct PosRecord {
    /// Epoch, GPST.
    pub time: GpsTime,
    /// Rover position, ECEF m.
    pub pos_m: Ecef,
    /// Position covariance, ECEF m², row-major 3×3.
    pub cov_ecef_m2: [[f64; 3]; 3],
    /// Quality.
    pub quality: Quality,
    /// Number of satellites used.
    pub nsat: usize,
    /// Age of differential, s.
    pub age_s: f64,
    /// Ambiguity ratio-test value (0 when not attempted).
    pub ratio: f64,
}

fn signed_sqrt(x: f64) -> f64 {
    if x < 0.0 {
        -(-x).sqrt()
    } else {
        x.sqrt()
    }
}

/// The header block: `options` are (name, value) pairs echoed as `% name : value`.
pub fn header(options: &[(String, String)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "% program   : rtkwave {}", env!("CARGO_PKG_VERSION"));
    for (k, v) in options {
        let _ = writeln!(s, "% {k:<10}: {v}");
    }
    let _ = writeln!(s, "%");
    let _ = writeln!(
        s,
        "% (lat/lon/height=WGS84/ellipsoidal,Q=1:fix,2:float,3:sbas,4:dgps,5:single,6:ppp,ns=# of satellites)"
    );
    let _ = writeln!(
        s,
        "%  GPST                  latitude(deg) longitude(deg)  height(m)   Q  ns   sdn(m)   sde(m)   sdu(m)  sdne(m)  sdeu(m)  sdun(m) age(s)  ratio"
    );
    s
}

/// Appends one solution line to `out` (no allocation when `out` has capacity).
pub fn write_record(out: &mut String, r: &PosRecord) {
    let g = Geodetic::from_ecef(&r.pos_m);
    let rot = ecef_to_enu_rotation(&g);
    let c = nalgebra::Matrix3::from_fn(|i, j| r.cov_ecef_m2[i][j]);
    let q = rot * c * rot.transpose(); // ENU covariance
                                       // `format!("{} {:14.9} {:14.9} {:10.4} {:3} {:3} {:8.4} ×6 {:6.2} {:6.1}")` with the time as
                                       // `GpsTime`'s Display, written by `fixed_fmt` (byte-identical, ≈ 15× fewer instructions; unit tests there
                                       // and below).
    push_time(out, r.time);
    let fields: [(f64, usize, usize); 3] =
        [(g.lat_rad.to_degrees(), 14, 9), (g.lon_rad.to_degrees(), 14, 9), (g.height_m, 10, 4)];
    for (x, width, decimals) in fields {
        out.push(' ');
        push_fixed(out, x, width, decimals, false);
    }
    out.push(' ');
    push_uint(out, u64::from(r.quality.code()), 3, false);
    out.push(' ');
    push_uint(out, r.nsat as u64, 3, false);
    let sigmas = [
        q[(1, 1)].max(0.0).sqrt(),
        q[(0, 0)].max(0.0).sqrt(),
        q[(2, 2)].max(0.0).sqrt(),
        signed_sqrt(q[(1, 0)]),
        signed_sqrt(q[(0, 2)]),
        signed_sqrt(q[(2, 1)]),
    ];
    for x in sigmas {
        out.push(' ');
        push_fixed(out, x, 8, 4, false);
    }
    out.push(' ');
    push_fixed(out, r.age_s, 6, 2, false);
    out.push(' ');
    push_fixed(out, r.ratio, 6, 1, false);
    out.push('\n');
}

/// `time` as `GpsTime`'s Display writes it (`YYYY/MM/DD HH:MM:SS.SSS`, rounded to the millisecond).
fn push_time(out: &mut String, time: GpsTime) {
    let (y, mo, d, h, mi, s) = time.rounded_to_ms().to_calendar();
    if !(0..=9999).contains(&y) {
        let _ = write!(out, "{time}");
        return;
    }
    push_uint(out, y as u64, 4, true);
    out.push('/');
    push_uint(out, u64::from(mo), 2, true);
    out.push('/');
    push_uint(out, u64::from(d), 2, true);
    out.push(' ');
    push_uint(out, u64::from(h), 2, true);
    out.push(':');
    push_uint(out, u64::from(mi), 2, true);
    out.push(':');
    push_fixed(out, s, 6, 3, true);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The line as `format!` writes it (the implementation before `fixed_fmt`).
    fn reference_line(r: &PosRecord) -> String {
        let g = Geodetic::from_ecef(&r.pos_m);
        let rot = ecef_to_enu_rotation(&g);
        let c = nalgebra::Matrix3::from_fn(|i, j| r.cov_ecef_m2[i][j]);
        let q = rot * c * rot.transpose();
        format!(
            "{} {:14.9} {:14.9} {:10.4} {:3} {:3} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:6.2} {:6.1}\n",
            r.time,
            g.lat_rad.to_degrees(),
            g.lon_rad.to_degrees(),
            g.height_m,
            r.quality.code(),
            r.nsat,
            q[(1, 1)].max(0.0).sqrt(),
            q[(0, 0)].max(0.0).sqrt(),
            q[(2, 2)].max(0.0).sqrt(),
            signed_sqrt(q[(1, 0)]),
            signed_sqrt(q[(0, 2)]),
            signed_sqrt(q[(2, 1)]),
            r.age_s,
            r.ratio,
        )
    }

    #[test]
    fn line_is_byte_identical_to_format() {
        let mut state = 11u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let t0 = GpsTime::from_calendar(2010, 3, 18, 5, 0, 0.0).unwrap();
        for i in 0..20_000 {
            let lat = (next() - 0.5) * 179.0;
            let lon = (next() - 0.5) * 359.0;
            let h = (next() - 0.3) * 9000.0;
            let pos = Geodetic::from_degrees(lat, lon, h).to_ecef();
            let s = 10f64.powf(-6.0 * next());
            let cov = [
                [s * next(), s * (next() - 0.5) * 0.1, s * (next() - 0.5) * 0.1],
                [0.0, s * next(), s * (next() - 0.5) * 0.1],
                [0.0, 0.0, s * next()],
            ];
            let cov = [
                [cov[0][0], cov[0][1], cov[0][2]],
                [cov[0][1], cov[1][1], cov[1][2]],
                [cov[0][2], cov[1][2], cov[2][2]],
            ];
            let r = PosRecord {
                time: t0.add_s(i as f64 * 0.37 + next() * 1e-3),
                pos_m: pos,
                cov_ecef_m2: cov,
                quality: [Quality::Fixed, Quality::Float, Quality::Single][i % 3],
                nsat: i % 20,
                age_s: next() * 30.0,
                ratio: next() * 2000.0,
            };
            let mut got = String::new();
            write_record(&mut got, &r);
            assert_eq!(got, reference_line(&r));
        }
    }

    #[test]
    fn line_matches_rtklib_layout() {
        let pos = Geodetic::from_degrees(41.388685889, 2.111680037, 166.386).to_ecef();
        let t = GpsTime::from_calendar(2010, 3, 18, 5, 0, 1.0).unwrap();
        let r = PosRecord {
            time: t,
            pos_m: pos,
            cov_ecef_m2: [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]],
            quality: Quality::Fixed,
            nsat: 9,
            age_s: 0.0,
            ratio: 12.34,
        };
        let mut s = String::new();
        write_record(&mut s, &r);
        assert!(
            s.starts_with(
                "2010/03/18 05:00:01.000   41.388685889    2.111680037   166.3860   1   9   0.0100   0.0100   0.0100"
            ),
            "{s}"
        );
        assert!(s.trim_end().ends_with("0.00   12.3"), "{s}");
        // Columns as RTKLIB's: 15 whitespace-separated fields (date and time are two).
        assert_eq!(s.split_whitespace().count(), 15);
    }
}
