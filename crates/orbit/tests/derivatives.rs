//! Property tests: the analytic velocity is the time derivative of the position, and the clock drift the
//! derivative of the clock bias, for arbitrary GPS-like ephemerides and times inside the fit interval.
//!
//! Central difference with h = 1 s: truncation error h²/6·|d³r/dt³| ≲ (1/6)·n³·A ≈ 1.3e-5 m/s for GPS
//! (n ≈ 1.46e-4 rad/s, A ≈ 2.66e7 m) plus the harmonic terms, rounding ≈ ulp(2.7e7 m)/h ≈ 4e-9 m/s — well inside
//! the 1e-3 m/s tolerance. For the clock: the polynomial is exact to second order and the relativistic term's
//! third derivative is ≈ |F| e √A n³ ≈ 1e-18 s/s³.

#[path = "common/brdc.rs"]
mod brdc;

use proptest::prelude::*;
use rtkwave_core::GpsEphemeris;
use rtkwave_orbit::broadcast::sat_state;

fn ephemeris() -> impl Strategy<Value = GpsEphemeris> {
    (
        (0.0f64..0.03, 5100.0f64..5200.0, -3.2f64..3.2, -3.2f64..3.2, -3.2f64..3.2, 0.85f64..1.0),
        (-1e-5f64..1e-5, -1e-5f64..1e-5, -3e-7f64..3e-7, -3e-7f64..3e-7, -400.0f64..400.0, -400.0f64..400.0),
        (-1e-8f64..1e-8, -1e-9f64..1e-9, 0.0f64..1e-8, -1e-3f64..1e-3, -1e-10f64..1e-10, -1e-18f64..1e-18),
    )
        .prop_map(
            |((e, sqrt_a, m0, om0, w, i0), (cuc, cus, cic, cis, crc, crs), (omd, idot, dn, af0, af1, af2))| {
                let mut eph = brdc::g06_0400();
                eph.e = e;
                eph.sqrt_a = sqrt_a;
                eph.m0_rad = m0;
                eph.omega0_rad = om0;
                eph.omega_rad = w;
                eph.i0_rad = i0;
                eph.cuc_rad = cuc;
                eph.cus_rad = cus;
                eph.cic_rad = cic;
                eph.cis_rad = cis;
                eph.crc_m = crc;
                eph.crs_m = crs;
                eph.omega_dot_rad_s = omd;
                eph.idot_rad_s = idot;
                eph.delta_n_rad_s = dn;
                eph.af0_s = af0;
                eph.af1 = af1;
                eph.af2_per_s = af2;
                eph
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn velocity_and_drift_are_derivatives(eph in ephemeris(), dt_s in -7200.0f64..7200.0) {
        let t = eph.toe.add_s(dt_s.round());
        let h = 1.0;
        let s = sat_state(&eph, t).unwrap();
        let p = sat_state(&eph, t.add_s(h)).unwrap();
        let m = sat_state(&eph, t.add_s(-h)).unwrap();
        let v_num = (p.pos_m - m.pos_m) / (2.0 * h);
        prop_assert!((s.vel_m_s - v_num).norm() < 1e-3, "velocity {:?} vs {:?}", s.vel_m_s, v_num);
        let drift_num = (p.clock_bias_s - m.clock_bias_s) / (2.0 * h);
        prop_assert!((s.clock_drift - drift_num).abs() < 1e-14, "drift {} vs {}", s.clock_drift, drift_num);
        // Sanity: a GPS orbit speed in ECEF is 2–4.5 km/s.
        prop_assert!(s.vel_m_s.norm() > 1500.0 && s.vel_m_s.norm() < 4500.0);
    }
}
