//! Multipath from one vertical metal plate by the image-antenna model (Georgiadou & Kleusberg 1988;
//! METHOD-NOTES §6.4).
//!
//! - Image antenna: A' = A − 2d n̂ with d = (A − C)·n̂ the antenna's distance in front of the plate.
//!   A plane wave from direction ŝ reflects into the antenna only if the satellite is in front of the plate
//!   (ŝ·n̂ > 0) and the specular point S = A' + (d/ŝ·n̂) ŝ lies inside the rectangle.
//! - Path excess δ = 2d (ŝ·n̂) = 2d cos e |cos(az − az_n)|.
//! - Relative phase θ = 2πδ/λ + φ_r; carrier error ψ = atan2(α sin θ, 1 + α cos θ) rad, i.e. λψ/2π m,
//!   at most λ·asin(α)/2π (9.2 mm on L1 for α = 0.3).
//! - Code error: the zero of the coherent early–late discriminator R_c(τ + D/2) − R_c(τ − D/2) for the
//!   ideal triangular correlation R_c(x) = Λ(x) + α cos θ Λ(x − δ) (Braasch 1996's envelope): for δ ≤ D/2
//!   τ = αδ cos θ/(1 + α cos θ); for D/2 < δ ≤ 1 − D/2, τ = α(D/2) cos θ; zero beyond 1 + D/2. Solved
//!   exactly here (the discriminator is piecewise linear in τ).

use nalgebra::Vector3;
use rtkwave_core::Enu;
use std::f64::consts::TAU;

/// A vertical rectangular plate in the base's ENU frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plate {
    /// A point of the plate's vertical centre line (height irrelevant), ENU m.
    pub center_m: Enu,
    /// Outward unit normal (horizontal), pointing to the reflecting side.
    pub normal: Enu,
    /// Horizontal unit tangent, up × normal.
    pub tangent: Enu,
    /// Half the width, m.
    pub half_width_m: f64,
    /// Lower edge, m (ENU up).
    pub bottom_m: f64,
    /// Upper edge, m (ENU up).
    pub top_m: f64,
}

/// A specular reflection off the plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflection {
    /// Path excess of the reflected signal δ, m.
    pub path_delay_m: f64,
    /// Specular point, ENU m.
    pub specular_point_m: Enu,
}

impl Plate {
    /// From the scenario's description.
    pub fn new(cfg: &crate::scenario::PlateConfig) -> Self {
        let az = cfg.normal_azimuth_deg.to_radians();
        let normal = Vector3::new(az.sin(), az.cos(), 0.0);
        let tangent = Vector3::new(0.0, 0.0, 1.0).cross(&normal);
        Plate {
            center_m: Vector3::new(cfg.center_e_m, cfg.center_n_m, 0.0),
            normal,
            tangent,
            half_width_m: cfg.width_m / 2.0,
            bottom_m: cfg.bottom_up_m,
            top_m: cfg.top_up_m,
        }
    }

    fn contains(&self, p: &Enu) -> bool {
        let u = (p - self.center_m).dot(&self.tangent);
        u.abs() <= self.half_width_m && p.z >= self.bottom_m && p.z <= self.top_m
    }

    /// The reflection reaching an antenna at `antenna_m` from a satellite in the unit direction `s_hat`
    /// (both ENU), if the specular point lies on the plate.
    pub fn reflect(&self, antenna_m: &Enu, s_hat: &Enu) -> Option<Reflection> {
        let d = (antenna_m - self.center_m).dot(&self.normal);
        let c = s_hat.dot(&self.normal);
        if d <= 0.0 || c <= 0.0 {
            return None;
        }
        let image = antenna_m - self.normal * (2.0 * d);
        let s = image + s_hat * (d / c);
        self.contains(&s).then_some(Reflection { path_delay_m: 2.0 * d * c, specular_point_m: s })
    }

    /// Whether the plate blocks the direct signal from direction `s_hat` (satellite behind the plate).
    pub fn blocks(&self, antenna_m: &Enu, s_hat: &Enu) -> bool {
        let d = (antenna_m - self.center_m).dot(&self.normal);
        let c = s_hat.dot(&self.normal);
        if d <= 0.0 || c >= 0.0 {
            return false;
        }
        self.contains(&(antenna_m + s_hat * (d / -c)))
    }
}

/// Relative phase θ = 2πδ/λ + φ_r, rad.
pub fn relative_phase_rad(path_delay_m: f64, wavelength_m: f64, reflection_phase_rad: f64) -> f64 {
    TAU * path_delay_m / wavelength_m + reflection_phase_rad
}

/// Carrier-phase multipath error, m: λ/2π · atan2(α sin θ, 1 + α cos θ).
pub fn carrier_error_m(alpha: f64, theta_rad: f64, wavelength_m: f64) -> f64 {
    let (s, c) = theta_rad.sin_cos();
    wavelength_m / TAU * (alpha * s).atan2(1.0 + alpha * c)
}

/// C/N0 change from the composite amplitude, dB: 10 log10(1 + α² + 2α cos θ).
pub fn cn0_change_db(alpha: f64, theta_rad: f64) -> f64 {
    10.0 * (1.0 + alpha * alpha + 2.0 * alpha * theta_rad.cos()).max(1e-6).log10()
}

/// Ideal triangular autocorrelation Λ(x) = max(0, 1 − |x|), x in chips.
fn tri(x: f64) -> f64 {
    (1.0 - x.abs()).max(0.0)
}

/// Tracking error of a coherent early–late DLL, chips: the zero of
/// f(τ) = R_c(τ + D/2) − R_c(τ − D/2), R_c(x) = Λ(x) + a Λ(x − δ), a = α cos θ, nearest to τ = 0.
///
/// `delay_chips` is δ ≥ 0 and `spacing_chips` is D in (0, 1]. f is piecewise linear with breakpoints where
/// τ ± D/2 ∈ {−1, 0, 1, δ − 1, δ, δ + 1}, so the root is found exactly by scanning the pieces.
pub fn dll_error_chips(alpha: f64, theta_rad: f64, delay_chips: f64, spacing_chips: f64) -> f64 {
    let a = alpha * theta_rad.cos();
    let h = spacing_chips / 2.0;
    let d = delay_chips;
    let f = |t: f64| (tri(t + h) + a * tri(t + h - d)) - (tri(t - h) + a * tri(t - h - d));
    let mut bp = [0.0f64; 12];
    let mut k = 0;
    for knot in [-1.0, 0.0, 1.0, d - 1.0, d, d + 1.0] {
        bp[k] = knot - h;
        bp[k + 1] = knot + h;
        k += 2;
    }
    bp.sort_by(|x, y| x.total_cmp(y));
    // Roots of f on each linear piece; keep the one nearest 0 where f goes from + to − (a stable lock point).
    let mut best: Option<f64> = None;
    for w in bp.windows(2) {
        let (x0, x1) = (w[0], w[1]);
        if x1 - x0 < 1e-15 {
            continue;
        }
        let (f0, f1) = (f(x0), f(x1));
        if f0 >= 0.0 && f1 <= 0.0 && f0 != f1 {
            let r = x0 + (x1 - x0) * f0 / (f0 - f1);
            if !best.is_some_and(|b| r.abs() >= b.abs()) {
                best = Some(r);
            }
        }
    }
    best.unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::PlateConfig;
    use rtkwave_core::constants::GPS_L1_WAVELENGTH_M;

    #[test]
    fn carrier_error_maximum_and_rms() {
        // Max over θ is λ asin(α)/2π: 9.228 mm for α = 0.3 and 15.858 mm for α = 0.5 on L1 (§6.4: 9.2, 15.9).
        for (alpha, expect_mm) in [(0.3, 9.228), (0.5, 15.858)] {
            let mut max: f64 = 0.0;
            let mut sq = 0.0;
            let n = 200_000;
            for k in 0..n {
                let th = TAU * k as f64 / n as f64;
                let e = carrier_error_m(alpha, th, GPS_L1_WAVELENGTH_M);
                max = max.max(e.abs());
                sq += e * e;
            }
            let exact = GPS_L1_WAVELENGTH_M * f64::asin(alpha) / TAU;
            assert!((max - exact).abs() < 1e-9, "{max} vs {exact}");
            assert!((exact * 1e3 - expect_mm).abs() < 0.01);
            // Uniform θ: E[ψ²] = Li₂(α²)/2 (Fourier series of arg(1 + α e^{iθ})).
            let li2: f64 = (1..60).map(|k| alpha.powi(2 * k) / (k * k) as f64).sum();
            let rms = (sq / n as f64).sqrt();
            assert!((rms - GPS_L1_WAVELENGTH_M / TAU * (li2 / 2.0).sqrt()).abs() < 1e-9, "rms {rms}");
        }
    }

    #[test]
    fn dll_matches_the_envelope_formulas() {
        let alpha: f64 = 0.5;
        for &spacing in &[1.0, 0.1] {
            for k in 0..72 {
                let th = TAU * k as f64 / 72.0;
                let a = alpha * th.cos();
                // Short delay (δ ≤ D/2): τ = aδ/(1 + a).
                let d = 0.3 * spacing / 2.0;
                let t = dll_error_chips(alpha, th, d, spacing);
                assert!((t - a * d / (1.0 + a)).abs() < 1e-12, "D {spacing} θ {th}: {t}");
                // Mid delay: τ = a D/2.
                if spacing < 0.5 {
                    let t = dll_error_chips(alpha, th, 0.5, spacing);
                    assert!((t - a * spacing / 2.0).abs() < 1e-12, "mid θ {th}: {t}");
                }
                // Long delay: no error.
                assert!(dll_error_chips(alpha, th, 1.0 + spacing / 2.0 + 0.01, spacing).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn plate_reflection_geometry() {
        // Plate 2 m east of the antenna facing west (normal azimuth 270°), 12 m wide, up to 1.5 m above it.
        let plate = Plate::new(&PlateConfig {
            center_e_m: 2.0,
            center_n_m: 0.0,
            normal_azimuth_deg: 270.0,
            width_m: 12.0,
            bottom_up_m: -1.5,
            top_up_m: 1.5,
        });
        let ant = Vector3::new(0.0, 0.0, 0.0);
        let dir = |az_deg: f64, el_deg: f64| {
            let (az, el) = (az_deg.to_radians(), el_deg.to_radians());
            Vector3::new(az.sin() * el.cos(), az.cos() * el.cos(), el.sin())
        };
        // Satellite due west at 20°: δ = 2 d cos e = 3.7588 m; specular point at height d·tan e = 0.728 m.
        let r = plate.reflect(&ant, &dir(270.0, 20.0)).unwrap();
        assert!((r.path_delay_m - 4.0 * 20f64.to_radians().cos()).abs() < 1e-12);
        assert!((r.specular_point_m.z - 2.0 * 20f64.to_radians().tan()).abs() < 1e-12);
        assert!((r.specular_point_m.x - 2.0).abs() < 1e-12, "on the plate plane e = 2 m");
        // Law of reflection: the angles of incidence and reflection about the normal are equal.
        let to_ant = (ant - r.specular_point_m).normalize();
        assert!((to_ant.dot(&plate.normal) - dir(270.0, 20.0).dot(&plate.normal)).abs() < 1e-12);
        // Too high: specular point above the top edge (2 tan 40° = 1.68 m > 1.5 m).
        assert!(plate.reflect(&ant, &dir(270.0, 40.0)).is_none());
        // Off the side: azimuth 330° at 15°: u = 2 tan(60°) = 3.46 m < 6 m → reflects; 350° → 11.3 m → no.
        assert!(plate.reflect(&ant, &dir(330.0, 15.0)).is_some());
        assert!(plate.reflect(&ant, &dir(350.0, 15.0)).is_none());
        // Satellites east are behind the plate: no reflection; low ones are blocked.
        assert!(plate.reflect(&ant, &dir(90.0, 20.0)).is_none());
        assert!(plate.blocks(&ant, &dir(90.0, 20.0)));
        assert!(!plate.blocks(&ant, &dir(90.0, 45.0)));
        assert!(!plate.blocks(&ant, &dir(270.0, 20.0)));
    }
}
