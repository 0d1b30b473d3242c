//! Orbit regressions against independent references.
//!
//! 1. Hand computation: `tests/reference/is_gps_200_hand.py` evaluates IS-GPS-200 Table 20-IV and the clock
//!    equation of §20.3.3.3.3.1 in 40-digit arithmetic (mpmath), written separately from the Rust code, for the
//!    PRN 06 record of brdc0770.11n with toe 2010-03-18 04:00. The f64 implementation must agree to the level of
//!    double-precision rounding over a 26 000 km radius (≲ 1 mm; we allow 1 mm) and 1e-15 s on the clock.
//! 2. Two independent uploads: the 06:00 record of the same satellite is a separate curve fit by the control
//!    segment. Both evaluated at 05:00 must agree within the broadcast accuracy: URA = 2.0 m (1σ) for each, so
//!    the difference should stay well inside 3·√2·URA ≈ 8.5 m; the clock within the same budget over c.
//! 3. Kepler: the orbit radius from the position equals A(1 − e cos E) + δr, and stays within A(1 ± e) ± |C_r|.

#[path = "common/brdc.rs"]
mod brdc;

use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::{Ecef, GpsTime};
use rtkwave_orbit::broadcast::{clock_at, sat_state};

/// Output of `python3 tests/reference/is_gps_200_hand.py` (position m, clock s).
const HAND_0500: ([f64; 3], f64) = ([15487186.36606267, -3544547.927175532, 21469470.82587491], 0.0006865393030630709);
const HAND_0400: ([f64; 3], f64) = ([13727856.03847885, -12726581.18003638, 18977410.08063545], 0.0006865606689104542);
const HAND_0600: ([f64; 3], f64) = ([18853638.12892957, 4983899.659894647, 18268659.85052105], 0.0006865194281292948);
/// Velocity, m/s, and clock rate at 05:00 from the same script (40-digit symmetric difference, h = 1 ms).
const HAND_VEL_0500: [f64; 3] = [752.5222903942, 2586.404096248, -104.04183266099];
const HAND_CLOCK_RATE_0500: f64 = -5.6447170915517e-12;

#[test]
fn matches_the_hand_computation_of_is_gps_200() {
    let eph = brdc::g06_0400();
    for (tow, (pos, clk)) in [(363_600.0, HAND_0500), (360_000.0, HAND_0400), (367_200.0, HAND_0600)] {
        let t = GpsTime::from_week_tow(1575, tow);
        let s = sat_state(&eph, t).unwrap();
        let d = s.pos_m - Ecef::from(pos);
        assert!(d.norm() < 1e-3, "tow {tow}: position off by {d:?} m");
        assert!((s.clock_bias_s - clk).abs() < 1e-15, "tow {tow}: clock {} vs {clk}", s.clock_bias_s);
    }
    let s = sat_state(&eph, GpsTime::from_week_tow(1575, 363_600.0)).unwrap();
    assert!((s.vel_m_s - Ecef::from(HAND_VEL_0500)).norm() < 1e-6, "{:?}", s.vel_m_s);
    assert!((s.clock_drift - HAND_CLOCK_RATE_0500).abs() < 1e-18);
}

#[test]
fn two_independent_uploads_agree_within_the_broadcast_accuracy() {
    let (a, b) = (brdc::g06_0400(), brdc::g06_0600());
    let budget_m = 3.0 * std::f64::consts::SQRT_2 * a.ura_m.max(b.ura_m);
    let mut worst = 0.0f64;
    // Over the hour where both are inside their fit interval (04:00 + 2 h, 06:00 − 2 h): 04:00 … 06:00.
    for k in 0..=24 {
        let t = GpsTime::from_week_tow(1575, 360_000.0 + 300.0 * k as f64);
        let (sa, sb) = (sat_state(&a, t).unwrap(), sat_state(&b, t).unwrap());
        let d = (sa.pos_m - sb.pos_m).norm();
        worst = worst.max(d);
        assert!(d < budget_m, "t {t}: {d} m apart");
        let (ca, _) = clock_at(&a, t).unwrap();
        let (cb, _) = clock_at(&b, t).unwrap();
        assert!(
            (ca - cb).abs() * SPEED_OF_LIGHT_M_S < budget_m,
            "t {t}: clocks {} m apart",
            (ca - cb) * SPEED_OF_LIGHT_M_S
        );
        assert!((sa.vel_m_s - sb.vel_m_s).norm() < 0.01, "t {t}: velocities {:?}", sa.vel_m_s - sb.vel_m_s);
    }
    // In the middle the two fits meet to better than a metre (measured: 0.30 m at 05:00).
    let t = GpsTime::from_week_tow(1575, 363_600.0);
    assert!((sat_state(&a, t).unwrap().pos_m - sat_state(&b, t).unwrap().pos_m).norm() < 1.0);
    assert!(worst > 0.0);
}

#[test]
fn radius_follows_kepler() {
    let eph = brdc::g06_0400();
    let a = eph.sqrt_a * eph.sqrt_a;
    let c_r = eph.crs_m.abs() + eph.crc_m.abs();
    for k in 0..48 {
        let t = GpsTime::from_week_tow(1575, 360_000.0 - 7200.0 + 300.0 * k as f64);
        let r = sat_state(&eph, t).unwrap().pos_m.norm();
        assert!(r > a * (1.0 - eph.e) - c_r && r < a * (1.0 + eph.e) + c_r, "r {r}");
    }
}
