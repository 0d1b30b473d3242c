//! WGS-84 coordinates: ECEF, geodetic, local east-north-up, azimuth and elevation.

use crate::constants::{WGS84_A_M, WGS84_F};
use nalgebra::{Matrix3, Vector3};

/// Earth-centred, Earth-fixed position or vector, m.
pub type Ecef = Vector3<f64>;
/// Local east, north, up vector, m.
pub type Enu = Vector3<f64>;

/// Geodetic coordinates on the WGS-84 ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geodetic {
    /// Latitude, rad.
    pub lat_rad: f64,
    /// Longitude, rad.
    pub lon_rad: f64,
    /// Ellipsoidal height, m.
    pub height_m: f64,
}

impl Geodetic {
    /// From degrees and metres.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, height_m: f64) -> Self {
        Geodetic { lat_rad: lat_deg.to_radians(), lon_rad: lon_deg.to_radians(), height_m }
    }
    /// To ECEF (closed form).
    pub fn to_ecef(&self) -> Ecef {
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let (sl, cl) = self.lat_rad.sin_cos();
        let n = WGS84_A_M / (1.0 - e2 * sl * sl).sqrt();
        Vector3::new(
            (n + self.height_m) * cl * self.lon_rad.cos(),
            (n + self.height_m) * cl * self.lon_rad.sin(),
            (n * (1.0 - e2) + self.height_m) * sl,
        )
    }
    /// From ECEF: Newton's method on z = Z + e² N(φ) sin φ (the fixed point of RTKLIB's `ecef2pos`, with
    /// sin φ = z/√(X² + Y² + z²)), started at the ellipsoid's z = Z/(1 − e²); the pole and the centre are
    /// handled.
    ///
    /// With g(z) = Z + e² N s, s = z/ρ, ρ = √(r² + z²), N = a/√w, w = 1 − e² s²:
    /// g′(z) = e² N (1 + e² s²/w) r²/ρ³ and z ← z − (z − g(z))/(1 − g′(z)). The start is within ≈ e² h of the
    /// fixed point (≈ 1 m at h = 166 m), so two steps reach it to ≈ 10⁻¹² m near the Earth's surface (the
    /// second step, ≈ 10⁻⁷ m, ends the iteration; a few more for orbit heights), where the fixed-point
    /// iteration from z = Z took six (each contracting by ≈ e²). Results agree with it to the rounding of h = ρ − N (≈ 10⁻⁸ m)
    /// (`newton_matches_the_fixed_point_iteration`); about half the square roots and divisions.
    pub fn from_ecef(p: &Ecef) -> Self {
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let r2 = p.x * p.x + p.y * p.y;
        let mut z = p.z / (1.0 - e2);
        // h = ρ − N at the last evaluated z, and dh/dz there (for the last step: h to first order at the new z,
        // off by ≈ step²/ρ)
        let (mut h, mut dh_dz, mut last_step) = ((r2 + z * z).sqrt() - WGS84_A_M, 0.0, 0.0);
        for _ in 0..20 {
            let rho2 = r2 + z * z;
            if rho2.is_nan() || rho2 <= 0.0 {
                break;
            }
            let rho = rho2.sqrt();
            let s = z / rho;
            let w = 1.0 - e2 * s * s;
            let v = WGS84_A_M / w.sqrt();
            let f = z - p.z - e2 * v * s;
            // ds/dz = r²/ρ³, dN/ds = e² N s / w
            let ds_dz = r2 / (rho2 * rho);
            let dg = e2 * v * (1.0 + e2 * s * s / w) * ds_dz;
            let step = f / (1.0 - dg);
            h = rho - v;
            dh_dz = s - e2 * v * s / w * ds_dz;
            last_step = step;
            z -= step;
            if step.abs() < 1e-6 {
                break;
            }
        }
        let height_m = h - dh_dz * last_step;
        let lat = if r2 > 1e-12 {
            (z / r2.sqrt()).atan()
        } else if p.z > 0.0 {
            std::f64::consts::FRAC_PI_2
        } else {
            -std::f64::consts::FRAC_PI_2
        };
        let lon = if r2 > 1e-12 { p.y.atan2(p.x) } else { 0.0 };
        Geodetic { lat_rad: lat, lon_rad: lon, height_m }
    }
}

/// Rotation matrix from ECEF vectors to ENU at a geodetic position: `enu = R · ecef`.
pub fn ecef_to_enu_rotation(at: &Geodetic) -> Matrix3<f64> {
    let (sl, cl) = at.lat_rad.sin_cos();
    let (so, co) = at.lon_rad.sin_cos();
    Matrix3::new(-so, co, 0.0, -sl * co, -sl * so, cl, cl * co, cl * so, sl)
}

/// ENU components of the ECEF vector `v` at `at`.
pub fn ecef_vector_to_enu(v: &Ecef, at: &Geodetic) -> Enu {
    ecef_to_enu_rotation(at) * v
}

/// ECEF vector of the ENU components `e` at `at`.
pub fn enu_vector_to_ecef(e: &Enu, at: &Geodetic) -> Ecef {
    ecef_to_enu_rotation(at).transpose() * e
}

/// Azimuth (from north, clockwise) and elevation, rad, of `target` seen from `receiver` (both ECEF, m).
pub fn azimuth_elevation(receiver: &Ecef, target: &Ecef) -> (f64, f64) {
    let geo = Geodetic::from_ecef(receiver);
    let los = target - receiver;
    let enu = ecef_vector_to_enu(&los, &geo);
    let horiz = (enu.x * enu.x + enu.y * enu.y).sqrt();
    let mut az = enu.x.atan2(enu.y);
    if az < 0.0 {
        az += 2.0 * std::f64::consts::PI;
    }
    (az, enu.z.atan2(horiz))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn upc1_truth() {
        // ../shared/data/glab-upc1-upc2-2010/PROVENANCE.md: lat 41.388922095 lon 2.112007831 h 166.416.
        let p = Vector3::new(4789013.0077, 176610.1555, 4195034.8091);
        let g = Geodetic::from_ecef(&p);
        assert!((g.lat_rad.to_degrees() - 41.388922095).abs() < 1e-8);
        assert!((g.lon_rad.to_degrees() - 2.112007831).abs() < 1e-8);
        assert!((g.height_m - 166.416).abs() < 1e-3);
        // UPC2 − UPC1 in ENU: (−27.4171, −26.2340, −0.0306) m.
        let q = Vector3::new(4789031.3284, 176583.3954, 4195015.1071);
        let enu = ecef_vector_to_enu(&(q - p), &g);
        assert!((enu - Vector3::new(-27.4171, -26.2340, -0.0306)).norm() < 2e-4);
    }

    #[test]
    fn zenith_satellite() {
        let g = Geodetic::from_degrees(45.0, 10.0, 0.0);
        let r = g.to_ecef();
        let up = Geodetic::from_degrees(45.0, 10.0, 20_000e3).to_ecef();
        let (_, el) = azimuth_elevation(&r, &up);
        assert!((el - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let north = r + enu_vector_to_ecef(&Vector3::new(0.0, 1000.0, 0.0), &g);
        let (az, el) = azimuth_elevation(&r, &north);
        assert!(az.abs() < 1e-6 || (az - 2.0 * std::f64::consts::PI).abs() < 1e-6);
        assert!(el.abs() < 1e-3);
    }

    /// The fixed-point iteration from z = Z that `from_ecef` used before (RTKLIB `ecef2pos`), as reference.
    fn fixed_point(p: &Ecef) -> Geodetic {
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let r2 = p.x * p.x + p.y * p.y;
        let (mut z, mut zk, mut v) = (p.z, 0.0, WGS84_A_M);
        for _ in 0..100 {
            if (z - zk).abs() < 1e-9 {
                break;
            }
            zk = z;
            let sinp = z / (r2 + z * z).sqrt();
            v = WGS84_A_M / (1.0 - e2 * sinp * sinp).sqrt();
            z = p.z + v * e2 * sinp;
        }
        let lat = if r2 > 1e-12 { (z / r2.sqrt()).atan() } else { std::f64::consts::FRAC_PI_2.copysign(p.z) };
        let lon = if r2 > 1e-12 { p.y.atan2(p.x) } else { 0.0 };
        Geodetic { lat_rad: lat, lon_rad: lon, height_m: (r2 + z * z).sqrt() - v }
    }

    /// Newton's iterate agrees with the fixed point (iterated to 10⁻⁹ m) to 2·10⁻⁸ m in height (h = ρ − N is a
    /// difference of numbers up to 4·10⁷ m, whose ulp is 7.5·10⁻⁹ m) and 10⁻¹⁵ rad (6 nm) in latitude from 10 km below the ellipsoid to geostationary height, at every latitude; the pole
    /// and the centre give the conventional values.
    #[test]
    fn newton_matches_the_fixed_point_iteration() {
        for lat in (-90..=90).map(|d| d as f64) {
            for h in [-10_000.0, -500.0, 0.0, 166.416, 3_000.0, 40_000.0, 800e3, 20_200e3, 35_786e3] {
                let p = Geodetic::from_degrees(lat, 37.0, h).to_ecef();
                let (a, b) = (Geodetic::from_ecef(&p), fixed_point(&p));
                assert!((a.height_m - b.height_m).abs() < 2e-8, "lat {lat} h {h}: {} vs {}", a.height_m, b.height_m);
                assert!((a.lat_rad - b.lat_rad).abs() < 1e-15, "lat {lat} h {h}: {} vs {}", a.lat_rad, b.lat_rad);
                assert_eq!(a.lon_rad, b.lon_rad);
                assert!((a.height_m - h).abs() < 2e-8, "lat {lat} h {h}: round trip {}", a.height_m);
            }
        }
        let pole = Geodetic::from_ecef(&Vector3::new(0.0, 0.0, WGS84_A_M * (1.0 - WGS84_F)));
        assert_eq!(pole.lat_rad, std::f64::consts::FRAC_PI_2);
        assert!(pole.height_m.abs() < 1e-8, "{}", pole.height_m);
        let centre = Geodetic::from_ecef(&Vector3::zeros());
        assert_eq!((centre.lat_rad, centre.height_m), (-std::f64::consts::FRAC_PI_2, -WGS84_A_M));
    }

    proptest! {
        #[test]
        fn geodetic_roundtrip(lat in -89.9f64..89.9, lon in -180.0f64..180.0, h in -500.0f64..30_000_000.0) {
            let g = Geodetic::from_degrees(lat, lon, h);
            let back = Geodetic::from_ecef(&g.to_ecef());
            prop_assert!((back.lat_rad - g.lat_rad).abs() < 1e-10);
            prop_assert!((back.lon_rad - g.lon_rad).abs() < 1e-10);
            prop_assert!((back.height_m - h).abs() < 1e-4);
        }
    }
}
