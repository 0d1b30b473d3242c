//! The nominal 24-slot GPS constellation (GPS SPS Performance Standard 2001, Table 3-1; METHOD-NOTES §6.1)
//! as equivalent broadcast ephemerides.
//!
//! Circular orbits: u(t) = u₀ + n(t − t₀), node longitude λ(t) = RAAN − GHA₀ − ω_E(t − t₀), reference
//! epoch t₀ = 1993-07-01 00:00:00 (read as GPST), GHA₀ = 18 h 36 m 14.4 s. Each slot becomes a
//! [`GpsEphemeris`] with e = 0, ω = 0, Δn = 0, Ω̇ = 0, i̇ = 0, zero harmonic corrections and a zero clock, so
//! that the IS-GPS-200 user algorithm (Table 20-IV) gives exactly the circular orbit:
//! M₀ = u(t_oe), Ω₀ = RAAN − GHA₀ − ω_E(t_week − t₀) where t_week is the start of t_oe's GPS week
//! (Ω(t_k) = Ω₀ − ω_E t_k − ω_E t_oe in Table 20-IV).
//!
//! PRNs: slots A1…A4, B1…B4, …, F1…F4 are PRN 1…24 in that order.

use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, GM_GPS_M3_S2};
use rtkwave_core::{Ecef, GpsEphemeris, GpsTime, SatId};
use std::f64::consts::TAU;

/// One slot of SPS PS Table 3-1: plane, slot number, RAAN and argument of latitude at t₀, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slot {
    /// Plane letter A–F.
    pub plane: char,
    /// Slot number 1–4.
    pub number: u8,
    /// Right ascension of the ascending node at t₀, degrees.
    pub raan_deg: f64,
    /// Argument of latitude at t₀, degrees.
    pub arg_lat_deg: f64,
}

/// SPS PS 2001 Table 3-1 (also Kaplan & Hegarty Table 3.1); D3 uses 35.156°.
pub const NOMINAL_SLOTS: [Slot; 24] = {
    const fn s(plane: char, number: u8, raan_deg: f64, arg_lat_deg: f64) -> Slot {
        Slot { plane, number, raan_deg, arg_lat_deg }
    }
    [
        s('A', 1, 272.847, 268.126),
        s('A', 2, 272.847, 161.786),
        s('A', 3, 272.847, 11.676),
        s('A', 4, 272.847, 41.806),
        s('B', 1, 332.847, 80.956),
        s('B', 2, 332.847, 173.336),
        s('B', 3, 332.847, 309.976),
        s('B', 4, 332.847, 204.376),
        s('C', 1, 32.847, 111.876),
        s('C', 2, 32.847, 11.796),
        s('C', 3, 32.847, 339.666),
        s('C', 4, 32.847, 241.556),
        s('D', 1, 92.847, 135.226),
        s('D', 2, 92.847, 265.446),
        s('D', 3, 92.847, 35.156),
        s('D', 4, 92.847, 167.356),
        s('E', 1, 152.847, 197.046),
        s('E', 2, 152.847, 302.596),
        s('E', 3, 152.847, 66.066),
        s('E', 4, 152.847, 333.686),
        s('F', 1, 212.847, 238.886),
        s('F', 2, 212.847, 345.226),
        s('F', 3, 212.847, 105.206),
        s('F', 4, 212.847, 135.346),
    ]
};

/// Greenwich hour angle at t₀: 18 h 36 m 14.4 s, in degrees.
pub const GHA0_DEG: f64 = (18.0 + 36.0 / 60.0 + 14.4 / 3600.0) * 15.0;

/// The reference epoch t₀ of Table 3-1, 1993-07-01 00:00:00, read as GPST.
pub fn reference_epoch() -> GpsTime {
    // 1993-07-01 is 4925 days after 1980-01-06.
    GpsTime::from_nanos(4925 * 86_400 * 1_000_000_000)
}

/// The nominal constellation's orbit parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalConstellation {
    /// Semi-major axis, m.
    pub semi_major_axis_m: f64,
    /// Inclination, rad.
    pub inclination_rad: f64,
}

impl NominalConstellation {
    /// Mean motion n = √(μ/a³), rad/s.
    pub fn mean_motion_rad_s(&self) -> f64 {
        (GM_GPS_M3_S2 / self.semi_major_axis_m.powi(3)).sqrt()
    }

    /// The satellite of slot index `i` (0-based): PRN i + 1.
    pub fn sat(i: usize) -> SatId {
        SatId::gps(i as u8 + 1)
    }

    /// Argument of latitude of slot `slot` at `t`, rad in [0, 2π).
    fn arg_lat_rad(&self, slot: &Slot, t: GpsTime) -> f64 {
        // Reduce n·(t − t₀) modulo 2π in two steps to keep the f64 product exact enough (|t − t₀| ~ 1e9 s).
        let dt = t.diff_s(reference_epoch());
        (slot.arg_lat_deg.to_radians() + (self.mean_motion_rad_s() * dt).rem_euclid(TAU)).rem_euclid(TAU)
    }

    /// Longitude of the ascending node of `slot` at `t` (Earth-fixed), rad.
    fn node_longitude_rad(&self, slot: &Slot, t: GpsTime) -> f64 {
        let dt = t.diff_s(reference_epoch());
        (slot.raan_deg.to_radians() - GHA0_DEG.to_radians() - (EARTH_ROTATION_RAD_S * dt).rem_euclid(TAU))
            .rem_euclid(TAU)
    }

    /// ECEF position of slot `i` at `t` straight from the circular-orbit model of METHOD-NOTES §6.1
    /// (independent of the ephemeris route; used to check it).
    pub fn circular_position(&self, i: usize, t: GpsTime) -> Ecef {
        let slot = &NOMINAL_SLOTS[i];
        let u = self.arg_lat_rad(slot, t);
        let node = self.node_longitude_rad(slot, t);
        let (su, cu) = u.sin_cos();
        let (si, ci) = self.inclination_rad.sin_cos();
        let (sn, cn) = node.sin_cos();
        let a = self.semi_major_axis_m;
        Ecef::new(a * (cu * cn - su * ci * sn), a * (cu * sn + su * ci * cn), a * su * si)
    }

    /// The equivalent broadcast ephemeris of slot `i` with reference time `toe` (= t_oc).
    pub fn ephemeris(&self, i: usize, toe: GpsTime, iode: u32) -> GpsEphemeris {
        let slot = &NOMINAL_SLOTS[i];
        let week_start = GpsTime::from_week_tow(toe.week(), 0.0);
        let m0 = wrap_pi(self.arg_lat_rad(slot, toe));
        let omega0 = wrap_pi(self.node_longitude_rad(slot, week_start));
        GpsEphemeris {
            sat: Self::sat(i),
            toc: toe,
            af0_s: 0.0,
            af1: 0.0,
            af2_per_s: 0.0,
            iode,
            iodc: iode,
            crs_m: 0.0,
            delta_n_rad_s: 0.0,
            m0_rad: m0,
            cuc_rad: 0.0,
            e: 0.0,
            cus_rad: 0.0,
            sqrt_a: self.semi_major_axis_m.sqrt(),
            toe,
            cic_rad: 0.0,
            omega0_rad: omega0,
            cis_rad: 0.0,
            i0_rad: self.inclination_rad,
            crc_m: 0.0,
            omega_rad: 0.0,
            omega_dot_rad_s: 0.0,
            idot_rad_s: 0.0,
            health: 0,
            tgd_s: 0.0,
            ura_m: 2.0,
            fit_interval_h: 4.0,
        }
    }

    /// Ephemerides of all 24 slots with t_oe on multiples of `spacing_s` (counted from the GPS epoch): the
    /// t_oe nearest `start` to the t_oe nearest `end`, so every instant of [start, end] is within
    /// spacing/2 (≤ 2 h, inside the 4 h fit interval) of one of them. Sorted by satellite, then t_oe.
    pub fn ephemerides(&self, start: GpsTime, end: GpsTime, spacing_s: f64) -> Vec<GpsEphemeris> {
        let spacing_ns = (spacing_s * 1e9).round() as i64;
        let nearest = |t: GpsTime| (t.nanos() + spacing_ns / 2).div_euclid(spacing_ns) * spacing_ns;
        let (first, last) = (nearest(start), nearest(end));
        let mut out = Vec::new();
        for i in 0..NOMINAL_SLOTS.len() {
            let mut toe = first;
            let mut iode = 0u32;
            while toe <= last {
                out.push(self.ephemeris(i, GpsTime::from_nanos(toe), iode % 256));
                iode += 1;
                toe += spacing_ns;
            }
        }
        out
    }
}

/// Angle wrapped to [−π, π).
fn wrap_pi(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sidereal_repeat() {
        // a = 26 561.76 km gives two revolutions per sidereal day (86 164.09 s) to within 0.05 s.
        let c = NominalConstellation { semi_major_axis_m: 26_561_760.0, inclination_rad: 55f64.to_radians() };
        let period = TAU / c.mean_motion_rad_s();
        assert!((2.0 * period - 86_164.09).abs() < 0.05, "2T = {}", 2.0 * period);
        let t = GpsTime::from_calendar(2024, 6, 24, 12, 0, 0.0).unwrap();
        for i in 0..24 {
            let p = c.circular_position(i, t);
            assert!((p.norm() - 26_561_760.0).abs() < 1e-6);
            // Ground track repeats after one sidereal day to the metre scale of the 0.05 s mismatch (4 km/s·dt).
            let q = c.circular_position(i, t.add_s(86_164.09));
            assert!((p - q).norm() < 250.0, "slot {i}: {}", (p - q).norm());
        }
    }

    #[test]
    fn ephemeris_grid_covers_session() {
        let c = NominalConstellation { semi_major_axis_m: 26_561_760.0, inclination_rad: 55f64.to_radians() };
        let start = GpsTime::from_calendar(2024, 6, 24, 12, 30, 0.0).unwrap();
        let e = c.ephemerides(start, start.add_s(1000.0), 7200.0);
        assert_eq!(e.len(), 24, "one record per satellite: t_oe 12:00 is within 1 h of the whole session");
        assert_eq!(e[0].toe, GpsTime::from_calendar(2024, 6, 24, 12, 0, 0.0).unwrap());
        let e = c.ephemerides(start, start.add_s(7200.0), 7200.0);
        let g01: Vec<_> = e.iter().filter(|x| x.sat == SatId::gps(1)).collect();
        assert_eq!(g01.len(), 2, "toe 12:00 and 14:00 at 2 h spacing");
        assert_eq!(g01[1].toe, GpsTime::from_calendar(2024, 6, 24, 14, 0, 0.0).unwrap());
        assert_eq!(e.len(), 48);
        for x in &e {
            assert!(x.omega0_rad.abs() <= std::f64::consts::PI && x.m0_rad.abs() <= std::f64::consts::PI);
        }
    }
}
