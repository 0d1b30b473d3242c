//! GPS LNAV broadcast orbit and clock of one ephemeris record.
//!
//! Position: the user algorithm of IS-GPS-200 Table 20-IV ("Elements of Coordinate Systems").
//! Velocity: its analytic time derivative (the "SV velocity" rows added to Table 20-IV in later revisions of
//! IS-GPS-200; see also Remondi, "Computing satellite velocity using the broadcast ephemeris", GPS Solutions 8,
//! 2004). Clock: IS-GPS-200 §20.3.3.3.3.1, Δt_sv = a_f0 + a_f1 (t − t_oc) + a_f2 (t − t_oc)² + Δt_r with the
//! relativistic term Δt_r = F e √A sin E_k, and its derivative for the drift.
//!
//! The result is ECEF (WGS-84) at the time `t` itself: the rotation of the Earth during the signal's flight is
//! the consumer's business (see [`crate::emission`]).
//!
//! The clock bias returned excludes the group delay T_GD: see [`crate::group_delay`].

use crate::emission::{small_angle_sin_cos, SMALL_ANGLE_RAD};
use crate::OrbitError;
use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, GM_GPS_M3_S2, REL_F_S_PER_SQRT_M};
use rtkwave_core::{Ecef, GpsEphemeris, GpsTime, SatState};

/// Convergence threshold of Kepler's equation, rad (≈ 3 µm along a GPS orbit).
const KEPLER_TOL_RAD: f64 = 1e-13;
/// Newton iterations allowed for Kepler's equation (converges in ≤ 5 for GPS eccentricities).
const KEPLER_MAX_ITER: usize = 30;

/// Solves Kepler's equation M = E − e sin E for the eccentric anomaly E (Newton's method), rad.
///
/// IS-GPS-200 Table 20-IV, "Kepler's equation for eccentric anomaly (may be solved by iteration)".
/// The mean anomaly is first reduced to [−π, π) (E − M is 2π-periodic in M), so the result lies within
/// [−π − e, π + e).
pub fn eccentric_anomaly(mean_anomaly_rad: f64, e: f64) -> Option<f64> {
    use std::f64::consts::{PI, TAU};
    if !(mean_anomaly_rad.is_finite() && e.is_finite()) {
        return None;
    }
    let mean_anomaly_rad = (mean_anomaly_rad + PI).rem_euclid(TAU) - PI;
    let mut ek = if e > 0.8 { PI.copysign(mean_anomaly_rad) } else { mean_anomaly_rad };
    let (mut sin_ek, mut cos_ek) = ek.sin_cos();
    for _ in 0..KEPLER_MAX_ITER {
        let f = ek - e * sin_ek - mean_anomaly_rad;
        let step = f / (1.0 - e * cos_ek);
        ek -= step;
        if step.abs() < KEPLER_TOL_RAD {
            return Some(ek);
        }
        // sin and cos of the new iterate: once the step is small (from the second step on for GPS
        // eccentricities) by the angle-addition formulas with the Taylor sin/cos of the step, within a few ulps
        // of libm; the libm call otherwise. Halves the transcendental calls of a solve.
        (sin_ek, cos_ek) = if step.abs() < SMALL_ANGLE_RAD {
            let (sd, cd) = small_angle_sin_cos(step);
            (sin_ek * cd - cos_ek * sd, cos_ek * cd + sin_ek * sd)
        } else {
            ek.sin_cos()
        };
    }
    None
}

/// `a − b` in seconds, correctly rounded (integer nanoseconds divided by 10⁹, so that whole seconds are exact).
pub fn seconds_between(a: GpsTime, b: GpsTime) -> f64 {
    (a.nanos() - b.nanos()) as f64 / 1e9
}

/// Checks that the record can describe an elliptic orbit at all.
pub fn validate(eph: &GpsEphemeris) -> Result<(), OrbitError> {
    let bad = |what| Err(OrbitError::InvalidEphemeris { sat: eph.sat, toe: eph.toe, what });
    if !(eph.sqrt_a.is_finite() && eph.sqrt_a > 1000.0) {
        return bad("sqrt(A) not finite or below 1000 sqrt(m)");
    }
    if !(eph.e.is_finite() && (0.0..0.9).contains(&eph.e)) {
        return bad("eccentricity not in [0, 0.9)");
    }
    let angles = [
        eph.m0_rad,
        eph.omega0_rad,
        eph.omega_rad,
        eph.i0_rad,
        eph.delta_n_rad_s,
        eph.omega_dot_rad_s,
        eph.idot_rad_s,
        eph.cuc_rad,
        eph.cus_rad,
        eph.cic_rad,
        eph.cis_rad,
        eph.crc_m,
        eph.crs_m,
        eph.af0_s,
        eph.af1,
        eph.af2_per_s,
    ];
    if angles.iter().any(|v| !v.is_finite()) {
        return bad("a parameter is not finite");
    }
    Ok(())
}

/// Satellite clock offset Δt_sv and its rate at GPS time `t`, from one ephemeris (IS-GPS-200 §20.3.3.3.3.1),
/// including the relativistic correction, excluding T_GD. Returns `(bias_s, drift)`.
///
/// `t` is GPS system time (the caller corrects the satellite's own time tag by this very offset; see
/// [`crate::emission`]).
pub fn clock_at(eph: &GpsEphemeris, t: GpsTime) -> Result<(f64, f64), OrbitError> {
    let k = kepler(eph, t)?;
    Ok(clock_from(eph, t, &k))
}

/// Anomalies at one instant.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KeplerState {
    /// Time from ephemeris reference epoch t_k, s.
    tk_s: f64,
    /// Corrected mean motion n, rad/s.
    n_rad_s: f64,
    /// Semi-major axis A, m.
    a_m: f64,
    /// Eccentric anomaly E_k, rad.
    ek_rad: f64,
}

fn kepler(eph: &GpsEphemeris, t: GpsTime) -> Result<KeplerState, OrbitError> {
    validate(eph)?;
    kepler_validated(eph, t)
}

/// [`kepler`] for a record that already passed [`validate`].
pub(crate) fn kepler_validated(eph: &GpsEphemeris, t: GpsTime) -> Result<KeplerState, OrbitError> {
    let a_m = eph.sqrt_a * eph.sqrt_a;
    let n0 = (GM_GPS_M3_S2 / (a_m * a_m * a_m)).sqrt();
    let n_rad_s = n0 + eph.delta_n_rad_s;
    // t_k = t − t_oe; GpsTime is continuous across weeks, so no week-crossover fold is needed here.
    let tk_s = seconds_between(t, eph.toe);
    let mk = eph.m0_rad + n_rad_s * tk_s;
    let ek_rad =
        eccentric_anomaly(mk, eph.e).ok_or(OrbitError::KeplerNotConverged { sat: eph.sat, toe: eph.toe, e: eph.e })?;
    Ok(KeplerState { tk_s, n_rad_s, a_m, ek_rad })
}

fn clock_from(eph: &GpsEphemeris, t: GpsTime, k: &KeplerState) -> (f64, f64) {
    let dt = seconds_between(t, eph.toc);
    let (sin_e, cos_e) = k.ek_rad.sin_cos();
    let e_dot = k.n_rad_s / (1.0 - eph.e * cos_e);
    let rel_s = REL_F_S_PER_SQRT_M * eph.e * eph.sqrt_a * sin_e;
    let rel_rate = REL_F_S_PER_SQRT_M * eph.e * eph.sqrt_a * cos_e * e_dot;
    let bias = eph.af0_s + eph.af1 * dt + eph.af2_per_s * dt * dt + rel_s;
    let drift = eph.af1 + 2.0 * eph.af2_per_s * dt + rel_rate;
    (bias, drift)
}

/// Satellite position, velocity (ECEF at `t`), clock bias and drift at GPS time `t` from one LNAV ephemeris.
///
/// IS-GPS-200 Table 20-IV, step by step (symbols as in the table):
/// A = (√A)², n₀ = √(μ/A³), t_k = t − t_oe, n = n₀ + Δn, M_k = M₀ + n t_k, M_k = E_k − e sin E_k,
/// ν_k = atan2(√(1−e²) sin E_k, cos E_k − e), Φ_k = ν_k + ω,
/// δu_k = c_us sin 2Φ_k + c_uc cos 2Φ_k, δr_k = c_rs sin 2Φ_k + c_rc cos 2Φ_k, δi_k = c_is sin 2Φ_k + c_ic cos 2Φ_k,
/// u_k = Φ_k + δu_k, r_k = A(1 − e cos E_k) + δr_k, i_k = i₀ + δi_k + IDOT t_k,
/// x'_k = r_k cos u_k, y'_k = r_k sin u_k, Ω_k = Ω₀ + (Ω̇ − Ω̇_e) t_k − Ω̇_e t_oe,
/// x_k = x'_k cos Ω_k − y'_k cos i_k sin Ω_k, y_k = x'_k sin Ω_k + y'_k cos i_k cos Ω_k, z_k = y'_k sin i_k.
///
/// The velocity is the exact time derivative of these expressions (Ė_k = n / (1 − e cos E_k),
/// ν̇_k = Ė_k √(1−e²) / (1 − e cos E_k), and the chain rule through every harmonic correction).
pub fn sat_state(eph: &GpsEphemeris, t: GpsTime) -> Result<SatState, OrbitError> {
    validate(eph)?;
    sat_state_validated(eph, t)
}

/// [`sat_state`] for a record that already passed [`validate`] (every record of an [`crate::EphemerisStore`]
/// did, when the store was built, and the store's records cannot change): the same arithmetic without the
/// checks.
pub(crate) fn sat_state_validated(eph: &GpsEphemeris, t: GpsTime) -> Result<SatState, OrbitError> {
    let k = kepler_validated(eph, t)?;
    Ok(state_from_kepler(eph, t, &k))
}

/// The rest of [`sat_state`] once Kepler's equation is solved ([`kepler_validated`] of the same `eph` and `t`):
/// split so that a table of many satellites can solve all their Kepler equations first, then evaluate all
/// their states (independent chains the CPU overlaps; the same arithmetic, the same bits).
#[inline]
pub(crate) fn state_from_kepler(eph: &GpsEphemeris, t: GpsTime, k: &KeplerState) -> SatState {
    let e = eph.e;
    let (sin_e, cos_e) = k.ek_rad.sin_cos();
    let one_minus_ecos = 1.0 - e * cos_e;
    let sqrt_1me2 = (1.0 - e * e).sqrt();
    let nu = (sqrt_1me2 * sin_e).atan2(cos_e - e);
    let phi = nu + eph.omega_rad;
    let (s2p, c2p) = (2.0 * phi).sin_cos();

    let du = eph.cus_rad * s2p + eph.cuc_rad * c2p;
    let dr = eph.crs_m * s2p + eph.crc_m * c2p;
    let di = eph.cis_rad * s2p + eph.cic_rad * c2p;
    let u = phi + du;
    let r = k.a_m * one_minus_ecos + dr;
    let inc = eph.i0_rad + di + eph.idot_rad_s * k.tk_s;

    // Rates.
    let e_dot = k.n_rad_s / one_minus_ecos;
    let nu_dot = e_dot * sqrt_1me2 / one_minus_ecos;
    let u_dot = nu_dot * (1.0 + 2.0 * (eph.cus_rad * c2p - eph.cuc_rad * s2p));
    let r_dot = k.a_m * e * sin_e * e_dot + 2.0 * nu_dot * (eph.crs_m * c2p - eph.crc_m * s2p);
    let inc_dot = eph.idot_rad_s + 2.0 * nu_dot * (eph.cis_rad * c2p - eph.cic_rad * s2p);

    let (su, cu) = u.sin_cos();
    let xp = r * cu;
    let yp = r * su;
    let xp_dot = r_dot * cu - r * u_dot * su;
    let yp_dot = r_dot * su + r * u_dot * cu;

    let omega_k_dot = eph.omega_dot_rad_s - EARTH_ROTATION_RAD_S;
    let omega_k = eph.omega0_rad + omega_k_dot * k.tk_s - EARTH_ROTATION_RAD_S * eph.toe.tow_s();
    let (so, co) = omega_k.sin_cos();
    let (si, ci) = inc.sin_cos();

    let x = xp * co - yp * ci * so;
    let y = xp * so + yp * ci * co;
    let z = yp * si;

    let vx = xp_dot * co - yp_dot * ci * so + yp * si * so * inc_dot - omega_k_dot * y;
    let vy = xp_dot * so + yp_dot * ci * co - yp * si * co * inc_dot + omega_k_dot * x;
    let vz = yp_dot * si + yp * ci * inc_dot;

    let (clock_bias_s, clock_drift) = clock_from(eph, t, k);
    SatState { sat: eph.sat, pos_m: Ecef::new(x, y, z), vel_m_s: Ecef::new(vx, vy, vz), clock_bias_s, clock_drift }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rtkwave_core::SatId;

    /// A circular, unperturbed orbit: the algorithm must reduce to textbook geometry.
    fn circular() -> GpsEphemeris {
        let toe = GpsTime::from_week_tow(1575, 345_600.0);
        GpsEphemeris {
            sat: SatId::gps(1),
            toc: toe,
            af0_s: 1e-4,
            af1: 1e-11,
            af2_per_s: 0.0,
            iode: 1,
            iodc: 1,
            crs_m: 0.0,
            delta_n_rad_s: 0.0,
            m0_rad: 0.0,
            cuc_rad: 0.0,
            e: 0.0,
            cus_rad: 0.0,
            sqrt_a: 5153.7,
            toe,
            cic_rad: 0.0,
            omega0_rad: 1.0,
            cis_rad: 0.0,
            i0_rad: 0.3 * std::f64::consts::PI,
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

    #[test]
    fn kepler_equation_solution_satisfies_the_equation() {
        for &e in &[0.0, 0.01, 0.3, 0.85] {
            for i in 0..50 {
                let m = -7.0 + i as f64 * 0.3;
                let ek = eccentric_anomaly(m, e).unwrap();
                let resid = (ek - e * ek.sin() - m).rem_euclid(std::f64::consts::TAU);
                assert!(resid.min(std::f64::consts::TAU - resid) < 1e-13, "e {e} m {m}");
            }
        }
    }

    #[test]
    fn circular_orbit_geometry() {
        let eph = circular();
        let a = eph.sqrt_a * eph.sqrt_a;
        let n = (GM_GPS_M3_S2 / (a * a * a)).sqrt();
        // At toe, u = 0: the satellite is at the ascending node, longitude Ω0 − ω_e toe in ECEF, z = 0.
        let s = sat_state(&eph, eph.toe).unwrap();
        let lon = eph.omega0_rad - EARTH_ROTATION_RAD_S * eph.toe.tow_s();
        assert!((s.pos_m - Ecef::new(a * lon.cos(), a * lon.sin(), 0.0)).norm() < 1e-6);
        // Inertial speed is n·A; in ECEF the Earth-rotation term −ω_e × r is added.
        let inertial = s.vel_m_s + Ecef::new(0.0, 0.0, EARTH_ROTATION_RAD_S).cross(&s.pos_m);
        assert!((inertial.norm() - n * a).abs() < 1e-6);
        // A quarter of the period later, u = π/2: z = A sin i.
        let q = sat_state(&eph, eph.toe.add_s(std::f64::consts::FRAC_PI_2 / n)).unwrap();
        assert!((q.pos_m.z - a * eph.i0_rad.sin()).abs() < 1e-3);
        assert!((q.pos_m.norm() - a).abs() < 1e-6);
        // No relativistic term on a circular orbit.
        assert!((s.clock_bias_s - 1e-4).abs() < 1e-18);
        assert!((s.clock_drift - 1e-11).abs() < 1e-22);
    }

    #[test]
    fn relativistic_term_magnitude() {
        // Δt_r = F e √A sin E: for e = 0.01 at E = 90° it is −4.4428e-10 · 0.01 · 5153.7 ≈ −22.9 ns.
        let mut eph = circular();
        eph.e = 0.01;
        eph.af0_s = 0.0;
        eph.af1 = 0.0;
        // Choose M0 so that E = π/2 at toe: M = E − e sin E.
        eph.m0_rad = std::f64::consts::FRAC_PI_2 - 0.01;
        let (b, _) = clock_at(&eph, eph.toe).unwrap();
        assert!((b - REL_F_S_PER_SQRT_M * 0.01 * 5153.7).abs() < 1e-15);
        assert!((b + 22.897e-9).abs() < 0.01e-9);
    }

    #[test]
    fn rejects_corrupt_records() {
        let mut eph = circular();
        eph.sqrt_a = f64::NAN;
        assert!(matches!(sat_state(&eph, eph.toe), Err(OrbitError::InvalidEphemeris { .. })));
        let mut eph = circular();
        eph.e = 1.5;
        assert!(matches!(sat_state(&eph, eph.toe), Err(OrbitError::InvalidEphemeris { .. })));
    }
}
