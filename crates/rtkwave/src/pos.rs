//! RTKLIB solution format (`.pos`), so that rtkplot and scripts written for RTKLIB open our output.
//!
//! Layout follows RTKLIB 2.4.x `outsolheads` / `outpos` with `llh` coordinates: a `%`-comment header with the
//! options used, a column line, then one line per epoch:
//! `GPST latitude(deg) longitude(deg) height(m) Q ns sdn sde sdu sdne sdeu sdun age(s) ratio`, where Q = 1 fixed,
//! 2 float, 5 single; the cross terms are RTKLIB's signed square roots of the ENU covariance entries.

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
    let _ = writeln!(
        out,
        "{} {:14.9} {:14.9} {:10.4} {:3} {:3} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:8.4} {:6.2} {:6.1}",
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
    );
}

#[cfg(test)]
mod tests {
    use super::*;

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
