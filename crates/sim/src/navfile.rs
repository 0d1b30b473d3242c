//! GPS navigation files: writing the generated ephemerides as RINEX 3.04 (`N: GNSS NAV DATA`, GPS LNAV
//! records, RINEX 3.04 Table A6/A8), and reading a real broadcast file through `rtkwave-rinex-io`.

use crate::fmt::{d19_12, header_line};
use crate::SimError;
use rtkwave_core::{GpsEphemeris, SatId};
use std::fmt::Write as _;
use std::path::Path;

/// The GPS ephemerides of a RINEX navigation file (2.x or 3.x), read with `rtkwave-rinex-io`.
pub fn read_gps_ephemerides(path: &Path) -> Result<Vec<GpsEphemeris>, SimError> {
    let nav = rtkwave_rinex_io::read_nav(path).map_err(|e| SimError::Geometry(e.to_string()))?;
    let ephs: Vec<GpsEphemeris> =
        nav.ephemerides.into_iter().filter(|e| e.sat.constellation == rtkwave_core::Constellation::Gps).collect();
    if ephs.is_empty() {
        return Err(SimError::Geometry(format!("{}: no GPS ephemerides", path.display())));
    }
    Ok(ephs)
}

/// URA index (IS-GPS-200 §20.3.3.3.1.3) → nominal URA in metres as RINEX writes it: the table's upper bound.
fn ura_m_rinex(ura_m: f64) -> f64 {
    const TABLE: [f64; 15] =
        [2.4, 3.4, 4.85, 6.85, 9.65, 13.65, 24.0, 48.0, 96.0, 192.0, 384.0, 768.0, 1536.0, 3072.0, 6144.0];
    TABLE.iter().copied().find(|&v| ura_m <= v).unwrap_or(6144.0)
}

/// The RINEX 3.04 GPS navigation file text for `ephs` (sorted by satellite, then t_oc as given).
/// Header: version/type, program, leap seconds, end of header; the Klobuchar coefficients are zero
/// (the simulated ionosphere is not Klobuchar) and therefore not written.
pub fn nav_text(ephs: &[GpsEphemeris], program_date: &str) -> String {
    let mut s = String::with_capacity(200 + ephs.len() * 640);
    s.push_str(&header_line(
        &format!("{:>9}{:11}{:<20}{:<20}", "3.04", "", "N: GNSS NAV DATA", "G: GPS"),
        "RINEX VERSION / TYPE",
    ));
    s.push_str(&header_line(
        &format!("{:<20}{:<20}{:<20}", "rtkwave-sim", "rtkwave", program_date),
        "PGM / RUN BY / DATE",
    ));
    s.push_str(&header_line("nominal 24-slot GPS constellation (SPS PS 2001 Table 3-1)", "COMMENT"));
    s.push_str(&header_line("circular orbits: e = 0, zero harmonics, zero clock", "COMMENT"));
    s.push_str(&header_line(&format!("{:>6}", 18), "LEAP SECONDS"));
    s.push_str(&header_line("", "END OF HEADER"));
    for e in ephs {
        write_record(&mut s, e);
    }
    s
}

fn write_record(s: &mut String, e: &GpsEphemeris) {
    let (y, mo, d, h, mi, sec) = e.toc.to_calendar();
    let sat = SatId { constellation: e.sat.constellation, prn: e.sat.prn };
    let _ = writeln!(
        s,
        "{sat} {y:04} {mo:02} {d:02} {h:02} {mi:02} {:02}{}{}{}",
        sec.round() as u32,
        d19_12(e.af0_s),
        d19_12(e.af1),
        d19_12(e.af2_per_s)
    );
    let line = |s: &mut String, v: [f64; 4]| {
        let _ = writeln!(s, "    {}{}{}{}", d19_12(v[0]), d19_12(v[1]), d19_12(v[2]), d19_12(v[3]));
    };
    line(s, [e.iode as f64, e.crs_m, e.delta_n_rad_s, e.m0_rad]);
    line(s, [e.cuc_rad, e.e, e.cus_rad, e.sqrt_a]);
    line(s, [e.toe.tow_s(), e.cic_rad, e.omega0_rad, e.cis_rad]);
    line(s, [e.i0_rad, e.crc_m, e.omega_rad, e.omega_dot_rad_s]);
    // IDOT, codes on L2 (1 = P code), GPS week (continuous, of t_oe), L2 P data flag.
    line(s, [e.idot_rad_s, 1.0, e.toe.week() as f64, 0.0]);
    line(s, [ura_m_rinex(e.ura_m), e.health as f64, e.tgd_s, e.iodc as f64]);
    // Transmission time (s of week; 2 h before t_oe as the control segment uploads, not before the week's
    // start) and fit interval (hours); the last two fields are spare and omitted.
    let tt = (e.toe.tow_s() - 7200.0).max(0.0);
    let _ = writeln!(s, "    {}{}", d19_12(tt), d19_12(e.fit_interval_h));
}
