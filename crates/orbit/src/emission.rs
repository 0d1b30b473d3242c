//! Signal emission time from the pseudorange, and the rotation of the Earth during the signal's flight.
//!
//! Emission time (IS-GPS-200 §20.3.3.3.3.1 and the usual receiver practice): the pseudorange is by definition
//! P = c·(t_rx(receiver clock) − t_tx(satellite clock)), so the satellite-clock time of emission is
//! t_sv = t_rx − P/c without knowing the receiver clock, and GPS time of emission is t = t_sv − Δt_sv(t),
//! iterated (the clock changes by < 1e-11 s/s, so two passes converge to well below a nanosecond).
//!
//! Earth rotation (Sagnac): the orbit gives ECEF coordinates at emission; during the flight time τ the ECEF
//! frame turns by ω_E·τ about z, so in the frame of the reception instant the satellite is at
//! R_z(ω_E τ)·r_tx, with R_z(θ) = [[cos θ, sin θ, 0], [−sin θ, cos θ, 0], [0, 0, 1]]
//! (e.g. Misra & Enge, *Global Positioning System*, 2nd ed., §5.1.2; about 30 m at the horizon for GPS).

use crate::{broadcast, EphemerisStore, OrbitError};
use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, SPEED_OF_LIGHT_M_S};
use rtkwave_core::{Ecef, GpsEphemeris, GpsTime, SatId, SatState};

/// Smallest pseudorange accepted, m (a satellite well below any GNSS orbit).
pub const PSEUDORANGE_MIN_M: f64 = 1.0e6;
/// Largest pseudorange accepted, m (GEO at the horizon is ≈ 41 700 km, plus receiver clock offsets of ms).
pub const PSEUDORANGE_MAX_M: f64 = 1.0e8;
/// Passes of the emission-time iteration.
const EMISSION_PASSES: usize = 3;

/// A satellite state at signal emission, with the record it came from.
#[derive(Debug, Clone, Copy)]
pub struct Emission<'a> {
    /// State at emission time, ECEF of the emission instant.
    pub state: SatState,
    /// Emission time, GPST.
    pub time: GpsTime,
    /// The ephemeris record used (for T_GD, IODE, URA).
    pub ephemeris: &'a GpsEphemeris,
}

/// The GPS time of emission for a pseudorange measured at receiver time tag `t_rx` using one record.
pub fn emission_time(eph: &GpsEphemeris, t_rx: GpsTime, pseudorange_m: f64) -> Result<GpsTime, OrbitError> {
    check_pseudorange(eph.sat, t_rx, pseudorange_m)?;
    emission_time_with(t_rx, pseudorange_m, |t| broadcast::clock_at(eph, t).map(|(dt_sv, _)| dt_sv))
}

/// `pseudorange_m` is a plausible GNSS pseudorange ([`PSEUDORANGE_MIN_M`]..=[`PSEUDORANGE_MAX_M`]).
pub fn check_pseudorange(sat: SatId, t_rx: GpsTime, pseudorange_m: f64) -> Result<(), OrbitError> {
    if pseudorange_m.is_finite() && (PSEUDORANGE_MIN_M..=PSEUDORANGE_MAX_M).contains(&pseudorange_m) {
        Ok(())
    } else {
        Err(OrbitError::ImplausiblePseudorange { sat, time: t_rx, pseudorange_m })
    }
}

/// The fixed-point iteration of the module docs, t = (t_rx − P/c) − Δt_sv(t), with the satellite clock
/// `clock_s(t)` supplied by the caller (one record's polynomial, or an expansion of it); its error when the
/// clock is not available at an iterate.
pub fn emission_time_with<E>(
    t_rx: GpsTime,
    pseudorange_m: f64,
    mut clock_s: impl FnMut(GpsTime) -> Result<f64, E>,
) -> Result<GpsTime, E> {
    let t_sv = broadcast::add_seconds(t_rx, -pseudorange_m / SPEED_OF_LIGHT_M_S);
    let mut t = t_sv;
    for _ in 0..EMISSION_PASSES {
        let next = broadcast::add_seconds(t_sv, -clock_s(t)?);
        if next == t {
            // A fixed point of the (1 ns resolution) time: further passes would repeat this very value.
            break;
        }
        t = next;
    }
    Ok(t)
}

impl EphemerisStore {
    /// The state of `sat` at the emission of a signal received at `t_rx` with pseudorange `pseudorange_m`
    /// (record selected at `t_rx`; see the module docs). Allocation-free.
    pub fn emission_state(&self, sat: SatId, t_rx: GpsTime, pseudorange_m: f64) -> Result<Emission<'_>, OrbitError> {
        let (eph, c) = self.select_with_constants(sat, t_rx)?;
        let time = emission_time(eph, t_rx, pseudorange_m)?;
        Ok(Emission { state: broadcast::sat_state_validated(eph, c, time)?, time, ephemeris: eph })
    }
}

/// Rotates an ECEF vector given in the frame of the emission instant into the frame `tau_s` seconds later
/// (the reception instant): R_z(ω_E τ)·v.
pub fn rotate_earth(v: &Ecef, tau_s: f64) -> Ecef {
    let (s, c) = small_angle_sin_cos(EARTH_ROTATION_RAD_S * tau_s);
    Ecef::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// Below this angle, rad, [`small_angle_sin_cos`] uses its Taylor polynomials (a GNSS flight time turns the
/// Earth by ≈ 5·10⁻⁶ rad; 10⁻³ rad is ≈ 14 s of rotation).
pub const SMALL_ANGLE_RAD: f64 = 1e-3;

/// `(sin θ, cos θ)`, by the Taylor polynomials θ − θ³/6 + θ⁵/120 and 1 − θ²/2 + θ⁴/24 − θ⁶/720 for
/// |θ| < [`SMALL_ANGLE_RAD`], where the first omitted terms (θ⁷/5040 < 2·10⁻²⁵, θ⁸/40320 < 2.5·10⁻²⁹) are far
/// below the f64 resolution, so the result is within an ulp of the correctly rounded value; `sin_cos`
/// otherwise. The libm call was most of the cost of the Sagnac iteration (docs/PERFORMANCE.md).
#[inline]
pub fn small_angle_sin_cos(theta_rad: f64) -> (f64, f64) {
    if theta_rad.abs() < SMALL_ANGLE_RAD {
        let t2 = theta_rad * theta_rad;
        let s = theta_rad * (1.0 - t2 / 6.0 * (1.0 - t2 / 20.0));
        let c = 1.0 - t2 / 2.0 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0));
        (s, c)
    } else {
        theta_rad.sin_cos()
    }
}

/// Geometric range, m, from the satellite (ECEF position at emission) to the receiver (ECEF at reception), with
/// the Earth rotation during the flight; also returns the satellite position in the reception frame.
///
/// The flight time τ = |R_z(ω_E τ) r_sat − r_rx| / c is found by fixed-point iteration from the unrotated range,
/// until an iterate moves τ by less than [`FLIGHT_TIME_TOL_S`] (at most three passes). The iteration contracts
/// by ω_E·|r_sat|/c < 1.1·10⁻⁵ per pass, so the range is then within 1.1·10⁻⁵·c·10⁻¹² ≈ 4·10⁻⁹ m (an ulp of
/// a GNSS range) of the fixed point; for GNSS geometry two passes do it (the first moves τ by the Sagnac term,
/// up to ≈ 10⁻⁷ s, the second by ≈ 10⁻¹² s).
#[inline]
pub fn range_with_earth_rotation(receiver_m: &Ecef, sat_at_emission_m: &Ecef) -> (f64, Ecef) {
    let mut tau = (sat_at_emission_m - receiver_m).norm() / SPEED_OF_LIGHT_M_S;
    let mut rotated = rotate_earth(sat_at_emission_m, tau);
    let mut range = (rotated - receiver_m).norm();
    for _ in 0..2 {
        let next_tau = range / SPEED_OF_LIGHT_M_S;
        if (next_tau - tau).abs() < FLIGHT_TIME_TOL_S {
            break;
        }
        tau = next_tau;
        rotated = rotate_earth(sat_at_emission_m, tau);
        range = (rotated - receiver_m).norm();
    }
    (range, rotated)
}

/// Convergence threshold of the flight-time iteration of [`range_with_earth_rotation`], s.
pub const FLIGHT_TIME_TOL_S: f64 = 1e-12;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::g06_0400;

    #[test]
    fn emission_time_inverts_the_pseudorange_definition() {
        let eph = g06_0400();
        let t_rx = GpsTime::from_week_tow(1575, 363_600.0);
        let p = 21_000_000.0;
        let t = emission_time(&eph, t_rx, p).unwrap();
        // t_rx − P/c must equal the satellite-clock time of emission, t + Δt_sv(t).
        let (dt_sv, _) = broadcast::clock_at(&eph, t).unwrap();
        // (t + Δt_sv) − t_rx, computed relative to t_rx to keep the f64 resolution; GpsTime rounds to 1 ns.
        let t_sv_minus_rx = broadcast::seconds_between(t, t_rx) + dt_sv;
        assert!((t_sv_minus_rx + p / SPEED_OF_LIGHT_M_S).abs() < 1.01e-9, "{}", t_sv_minus_rx + p / SPEED_OF_LIGHT_M_S);
        assert!(emission_time(&eph, t_rx, f64::NAN).is_err());
        assert!(emission_time(&eph, t_rx, 10.0).is_err());
    }

    #[test]
    fn small_angle_sin_cos_is_within_an_ulp_of_libm() {
        // Flight times of 0.06–0.2 s (GNSS) and a sweep up to the threshold, both signs.
        let ulp = |x: f64| f64::EPSILON * x.abs().max(f64::MIN_POSITIVE);
        for k in 0..20_000 {
            let theta = (k as f64 / 20_000.0) * SMALL_ANGLE_RAD * if k % 2 == 0 { 1.0 } else { -1.0 };
            let (s, c) = small_angle_sin_cos(theta);
            let (s0, c0) = theta.sin_cos();
            assert!((s - s0).abs() <= ulp(s0), "sin({theta:e}): {s:e} vs {s0:e}");
            assert!((c - c0).abs() <= ulp(c0), "cos({theta:e}): {c:e} vs {c0:e}");
        }
        for tau in [0.06, 0.07, 0.0871, 0.2] {
            let theta = EARTH_ROTATION_RAD_S * tau;
            let ((s, c), (s0, c0)) = (small_angle_sin_cos(theta), theta.sin_cos());
            assert!((s - s0).abs() <= ulp(s0) && (c - c0).abs() <= ulp(c0));
        }
        // Beyond the threshold it is libm itself.
        assert_eq!(small_angle_sin_cos(0.5), 0.5f64.sin_cos());
    }

    #[test]
    fn earth_rotation_correction_matches_the_closed_form() {
        // Sagnac correction to first order: ω_E/c · (x_s y_r − y_s x_r) (e.g. IS-GPS-200 §20.3.3.4.3.4 in spirit,
        // RTKLIB geodist). Compare with the exact rotation for a satellite low in the east of UPC1.
        let rx = Ecef::new(4789013.0077, 176610.1555, 4195034.8091);
        let sat = Ecef::new(15487186.366, -3544547.927, 21469470.826);
        let (range, rotated) = range_with_earth_rotation(&rx, &sat);
        let plain = (sat - rx).norm();
        let first_order = EARTH_ROTATION_RAD_S * (sat.x * rx.y - sat.y * rx.x) / SPEED_OF_LIGHT_M_S;
        assert!((range - plain - first_order).abs() < 1e-3, "{} vs {}", range - plain, first_order);
        assert!((rotated.z - sat.z).abs() < 1e-9);
        assert!((rotated.norm() - sat.norm()).abs() < 1e-6);
        // Rotation is exactly invertible.
        let back = rotate_earth(&rotated, -(range / SPEED_OF_LIGHT_M_S));
        assert!((back - sat).norm() < 1e-3);
    }
}
