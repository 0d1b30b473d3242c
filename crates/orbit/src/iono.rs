//! Klobuchar ionosphere model of the GPS navigation message (IS-GPS-200 §20.3.3.5.2.5, Figure 20-4).
//!
//! Angles inside the algorithm are in semicircles (π rad), as the standard writes them; the interface takes
//! radians. The model gives the L1 group delay; scale by (f_L1/f)² for another frequency.

use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::{GpsTime, KlobucharParams};
use std::f64::consts::PI;

/// Klobuchar L1 ionospheric group delay, s, for a user at geodetic latitude/longitude `lat_rad`, `lon_rad`,
/// looking at a satellite at azimuth `az_rad` and elevation `el_rad`, at GPS time `t` (IS-GPS-200
/// §20.3.3.5.2.5):
///
/// ψ = 0.0137 / (E + 0.11) − 0.022; φ_i = φ_u + ψ cos A (clamped to ±0.416); λ_i = λ_u + ψ sin A / cos φ_i;
/// φ_m = φ_i + 0.064 cos(λ_i − 1.617); t = 4.32·10⁴ λ_i + t_GPS (mod 86 400 s); F = 1 + 16 (0.53 − E)³;
/// AMP = Σ α_n φ_mⁿ (≥ 0); PER = Σ β_n φ_mⁿ (≥ 72 000 s); x = 2π (t − 50 400) / PER;
/// T_iono = F·[5·10⁻⁹ + AMP (1 − x²/2 + x⁴/24)] for |x| < 1.57, else F·5·10⁻⁹.
///
/// Returns 0 for a satellite at or below the horizon.
pub fn klobuchar_delay_s(p: &KlobucharParams, t: GpsTime, lat_rad: f64, lon_rad: f64, az_rad: f64, el_rad: f64) -> f64 {
    klobuchar_delay_sin_cos_s(p, t, lat_rad, lon_rad, az_rad.sin_cos(), el_rad)
}

/// [`klobuchar_delay_s`] with the azimuth given by its sine and cosine `(sin A, cos A)` (the only way the model
/// uses it), e.g. the east and north components of a horizontal unit line of sight, which saves the caller an
/// arctangent's inverse.
pub fn klobuchar_delay_sin_cos_s(
    p: &KlobucharParams,
    t: GpsTime,
    lat_rad: f64,
    lon_rad: f64,
    (sin_az, cos_az): (f64, f64),
    el_rad: f64,
) -> f64 {
    if el_rad.is_nan() || el_rad <= 0.0 {
        return 0.0;
    }
    let e = el_rad / PI;
    let phi_u = lat_rad / PI;
    let lam_u = lon_rad / PI;
    let psi = 0.0137 / (e + 0.11) - 0.022;
    let phi_i = (phi_u + psi * cos_az).clamp(-0.416, 0.416);
    let lam_i = lam_u + psi * sin_az / (phi_i * PI).cos();
    let phi_m = phi_i + 0.064 * ((lam_i - 1.617) * PI).cos();
    let tt = rem_day(4.32e4 * lam_i + t.tow_s());
    let f = 1.0 + 16.0 * (0.53 - e).powi(3);
    let poly = |c: &[f64; 4]| c[0] + phi_m * (c[1] + phi_m * (c[2] + phi_m * c[3]));
    let amp = poly(&p.alpha).max(0.0);
    let per = poly(&p.beta).max(72_000.0);
    let x = 2.0 * PI * (tt - 50_400.0) / per;
    if x.abs() < 1.57 {
        let x2 = x * x;
        f * (5e-9 + amp * (1.0 - x2 / 2.0 + x2 * x2 / 24.0))
    } else {
        f * 5e-9
    }
}

/// [`klobuchar_delay_s`] as a range on L1, m.
pub fn klobuchar_delay_l1_m(
    p: &KlobucharParams,
    t: GpsTime,
    lat_rad: f64,
    lon_rad: f64,
    az_rad: f64,
    el_rad: f64,
) -> f64 {
    SPEED_OF_LIGHT_M_S * klobuchar_delay_s(p, t, lat_rad, lon_rad, az_rad, el_rad)
}

/// `x.rem_euclid(86 400)` without the library's `fmod`: x − 86 400·k with k = ⌊x / 86 400⌋ (corrected by one
/// when the rounded quotient reached the next integer). Both are one rounding of the same exact value
/// x − 86 400·k (86 400·k is an exact integer; `rem_euclid` is the exact `fmod`, plus 86 400 for x < 0), so the
/// result is the same (but for the sign of a zero result).
#[inline]
fn rem_day(x: f64) -> f64 {
    const DAY_S: f64 = 86_400.0;
    if x.is_nan() || x.abs() >= 1e12 {
        return x.rem_euclid(DAY_S);
    }
    let k = (x / DAY_S).floor();
    let r = x - DAY_S * k;
    // The rounded quotient is never below the true one's floor, and above it by one at most (just under an
    // integer): then the result is negative and k − 1 is right.
    if r < 0.0 {
        x - DAY_S * (k - 1.0)
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values: RTKLIB 2.4.2 unit test `test/utest/t_atmos.c` (`ionmodel`, which implements the same
    /// IS-GPS-200 algorithm), L1 delay in metres, asserted there to 1e-8 m.
    #[test]
    fn rtklib_reference_values() {
        let p = KlobucharParams { alpha: [0.2e-7, -0.8e-8, -0.5e-7, 0.1e-6], beta: [0.2e6, 0.2e6, -0.1e6, -0.1e7] };
        let d = |deg: f64| deg.to_radians();
        let t1 = GpsTime::from_calendar(2007, 1, 16, 1, 0, 0.0).unwrap();
        let t2 = GpsTime::from_calendar(2007, 1, 16, 13, 0, 0.0).unwrap();
        let t3 = GpsTime::from_calendar(2007, 1, 16, 22, 0, 0.0).unwrap();
        let cases = [
            (t1, 35.0, 140.0, 60.0, 75.0, 6.73590532099438),
            (t1, -80.0, -170.0, 60.0, 75.0, 3.56895382197387),
            (t1, 10.0, 30.0, 60.0, 75.0, 3.80716435655161),
            (t2, 35.0, 140.0, 60.0, 75.0, 5.21796954585452),
            (t3, 35.0, 140.0, 60.0, 75.0, 5.90190539264777),
            (t1, 35.0, 140.0, 190.0, 3.0, 21.6345415123632),
            (t1, 35.0, 140.0, 350.0, 60.0, 7.33844278822561),
            (t1, 35.0, 140.0, 0.0, 90.0, 6.58339711400694),
        ];
        for (t, lat, lon, az, el, want) in cases {
            let got = klobuchar_delay_l1_m(&p, t, d(lat), d(lon), d(az), d(el));
            assert!((got - want).abs() < 1e-8, "lat {lat} lon {lon} az {az} el {el}: {got} vs {want}");
        }
        assert_eq!(klobuchar_delay_s(&p, t1, 0.5, 0.5, 0.0, -0.1), 0.0);
    }

    /// The day remainder against the library's, bit for bit, over GNSS-like and adversarial arguments.
    #[test]
    fn rem_day_is_rem_euclid() {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let day = 86_400.0f64;
        for _ in 0..200_000 {
            let r = next();
            let v = match r % 4 {
                0 => (r >> 11) as f64 / (1u64 << 53) as f64 * 800_000.0 - 100_000.0,
                1 => ((r >> 40) % 20) as f64 * day - 20.0 * day / 2.0,
                2 => ((r >> 40) % 20) as f64 * day - 10.0 * day + ((r % 1000) as f64 - 500.0) * 1e-12,
                _ => {
                    let base = ((r >> 40) % 20) as f64 * day - 10.0 * day;
                    f64::from_bits(base.to_bits().wrapping_add(r % 9).wrapping_sub(4))
                }
            };
            let (a, b) = (rem_day(v), v.rem_euclid(day));
            assert!(a == b || (a.is_nan() && b.is_nan()), "{v:e}: {a:e} vs {b:e}");
        }
    }

    #[test]
    fn night_time_floor() {
        // At night (|x| ≥ 1.57) the delay is the 5 ns floor times the obliquity factor; at zenith F = 1 + 16·0.03³.
        let p = KlobucharParams { alpha: [1e-8, 0.0, 0.0, 0.0], beta: [72_000.0, 0.0, 0.0, 0.0] };
        // Local time t = 4.32e4 λ_i + tow; at λ = 0 and tow = 0 (midnight) x = −2π·50400/72000 → night.
        let t = GpsTime::from_week_tow(1575, 0.0);
        let got = klobuchar_delay_s(&p, t, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let f = 1.0 + 16.0 * (0.53f64 - 0.5).powi(3);
        assert!((got - 5e-9 * f).abs() < 1e-20);
    }
}
