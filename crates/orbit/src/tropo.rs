//! Saastamoinen tropospheric delay with a standard atmosphere.
//!
//! Saastamoinen, J. (1972), "Atmospheric correction for the troposphere and stratosphere in radio ranging of
//! satellites", Geophysical Monograph 15, AGU, in the form common to GNSS software (e.g. RTKLIB `tropmodel`):
//! zenith angle z = π/2 − el,
//! T_h = 0.0022768 · p / (1 − 0.00266 cos 2φ − 0.00028 h_km) / cos z (hydrostatic), and
//! T_w = 0.002277 · (1255 / T + 0.05) · e / cos z (wet), with p and e in hPa and T in K.
//!
//! Standard atmosphere (Berg 1948, as used with the model): p = 1013.25 (1 − 2.2557·10⁻⁵ h)^5.2568 hPa,
//! T = 15 °C − 6.5·10⁻³ h (in K), e = 6.108 · RH · exp((17.15 T − 4684) / (T − 38.45)) hPa, h ≥ 0 (a height
//! below the ellipsoid is taken as 0).

/// Degrees Celsius to kelvin offset used by the model, K.
///
/// RTKLIB uses 273.16 here. The water-vapour pressure is steep in T (d ln e / dT ≈ 0.065 K⁻¹ at 15 °C), so the
/// 0.01 K changes the wet delay by ≈ 0.065 %: ≈ 5·10⁻⁵ m at zenith, ≈ 1 mm at 3° elevation.
pub const CELSIUS_TO_KELVIN: f64 = 273.15;
/// Heights outside this range, m, get no correction (the model is meaningless there, e.g. during the first
/// iterations of a position solution starting at the centre of the Earth).
pub const MODEL_HEIGHT_RANGE_M: (f64, f64) = (-100.0, 1.0e4);

/// Pressure, temperature and water-vapour partial pressure of the standard atmosphere at `height_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandardAtmosphere {
    /// Total pressure, hPa.
    pub pressure_hpa: f64,
    /// Temperature, K.
    pub temperature_k: f64,
    /// Partial pressure of water vapour, hPa.
    pub water_vapour_hpa: f64,
}

impl StandardAtmosphere {
    /// The standard atmosphere at ellipsoidal height `height_m` with relative humidity `relative_humidity`
    /// (0–1).
    pub fn at(height_m: f64, relative_humidity: f64) -> Self {
        Self::with_kelvin(height_m, relative_humidity, CELSIUS_TO_KELVIN)
    }

    fn with_kelvin(height_m: f64, relative_humidity: f64, kelvin: f64) -> Self {
        let h = height_m.max(0.0);
        let pressure_hpa = 1013.25 * (1.0 - 2.2557e-5 * h).powf(5.2568);
        let temperature_k = 15.0 - 6.5e-3 * h + kelvin;
        let water_vapour_hpa =
            6.108 * relative_humidity * ((17.15 * temperature_k - 4684.0) / (temperature_k - 38.45)).exp();
        StandardAtmosphere { pressure_hpa, temperature_k, water_vapour_hpa }
    }
}

/// Slant tropospheric delay, m, at geodetic latitude `lat_rad`, ellipsoidal height `height_m`, elevation
/// `el_rad`, with the standard atmosphere at relative humidity `relative_humidity` (module docs give the
/// formulas). Returns 0 for a satellite at or below the horizon or a height outside [`MODEL_HEIGHT_RANGE_M`].
pub fn saastamoinen_delay_m(lat_rad: f64, height_m: f64, el_rad: f64, relative_humidity: f64) -> f64 {
    delay_with_kelvin(lat_rad, height_m, el_rad, relative_humidity, CELSIUS_TO_KELVIN)
}

fn delay_with_kelvin(lat_rad: f64, height_m: f64, el_rad: f64, relative_humidity: f64, kelvin: f64) -> f64 {
    SaastamoinenSite::with_kelvin(lat_rad, height_m, relative_humidity, kelvin).delay_m(el_rad)
}

/// The receiver-dependent part of [`saastamoinen_delay_m`] (standard atmosphere, latitude and height terms),
/// computed once per receiver position and reused for every satellite: `site.delay_m(el)` is bit for bit
/// `saastamoinen_delay_m(lat, h, el, rh)` (the same operations in the same order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaastamoinenSite {
    /// 0.0022768 P / (1 − 0.00266 cos 2φ − 0.00028 h_km), m (divided by sin el per satellite); NaN outside
    /// [`MODEL_HEIGHT_RANGE_M`], which gives a delay of 0.
    hydro_zenith_m: f64,
    /// 0.002277 (1255/T + 0.05) e, m (divided by sin el per satellite).
    wet_zenith_m: f64,
}

impl SaastamoinenSite {
    /// The terms at geodetic latitude `lat_rad`, ellipsoidal height `height_m`, relative humidity 0–1.
    pub fn new(lat_rad: f64, height_m: f64, relative_humidity: f64) -> Self {
        Self::with_kelvin(lat_rad, height_m, relative_humidity, CELSIUS_TO_KELVIN)
    }

    fn with_kelvin(lat_rad: f64, height_m: f64, relative_humidity: f64, kelvin: f64) -> Self {
        if !(MODEL_HEIGHT_RANGE_M.0..=MODEL_HEIGHT_RANGE_M.1).contains(&height_m) {
            return SaastamoinenSite { hydro_zenith_m: f64::NAN, wet_zenith_m: f64::NAN };
        }
        let atm = StandardAtmosphere::with_kelvin(height_m, relative_humidity, kelvin);
        let h_km = height_m.max(0.0) / 1e3;
        SaastamoinenSite {
            hydro_zenith_m: 0.0022768 * atm.pressure_hpa / (1.0 - 0.00266 * (2.0 * lat_rad).cos() - 0.00028 * h_km),
            wet_zenith_m: 0.002277 * (1255.0 / atm.temperature_k + 0.05) * atm.water_vapour_hpa,
        }
    }

    /// The slant delay at elevation `el_rad`, m (0 at or below the horizon and outside the height range).
    pub fn delay_m(&self, el_rad: f64) -> f64 {
        self.delay_from_sin_m(el_rad, el_rad.sin())
    }

    /// [`Self::delay_m`] with `sin_el` = sin(`el_rad`) supplied by a caller that needs it anyway (the SPP
    /// weight), so that it is computed once.
    #[inline]
    pub fn delay_from_sin_m(&self, el_rad: f64, sin_el: f64) -> f64 {
        if el_rad.is_nan() || el_rad <= 0.0 || self.hydro_zenith_m.is_nan() {
            return 0.0;
        }
        let cos_z = sin_el;
        let hydro = self.hydro_zenith_m / cos_z;
        let wet = self.wet_zenith_m / cos_z;
        hydro + wet
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values: RTKLIB 2.4.2 unit test `test/utest/t_atmos.c` (`tropmodel`, humidity 0.5 or 0), m,
    /// asserted there to 1e-8 m. With RTKLIB's 273.16 K offset our formula reproduces them to 1e-8 m; with the
    /// exact 273.15 K the difference stays within the sensitivity bound of [`CELSIUS_TO_KELVIN`]
    /// (0.065 % of the wet delay, + rounding).
    #[test]
    fn rtklib_reference_values() {
        let d = |deg: f64| deg.to_radians();
        let cases = [
            (35.0, 100.0, 75.0, 0.5, 2.44799870144088),
            (35.0, 100.0, 3.0, 0.5, 45.1808916506163),
            (-80.0, 1000.0, 75.0, 0.5, 2.17295817298152),
            (35.0, 100.0, -10.0, 0.0, 0.0),
            (-80.0, 100_000.0, 75.0, 0.0, 0.0),
            (-80.0, -200.0, 75.0, 0.0, 0.0),
        ];
        for (lat, h, el, rh, want) in cases {
            let rtklib = delay_with_kelvin(d(lat), h, d(el), rh, 273.16);
            assert!((rtklib - want).abs() < 1e-8, "lat {lat} h {h} el {el}: {rtklib} vs {want}");
            let ours = saastamoinen_delay_m(d(lat), h, d(el), rh);
            let wet = if want > 0.0 { want - delay_with_kelvin(d(lat), h, d(el), 0.0, 273.16) } else { 0.0 };
            assert!((ours - want).abs() <= 0.00066 * wet + 1e-9, "lat {lat} h {h} el {el}: {ours} vs {want}");
        }
    }

    #[test]
    fn sea_level_zenith_is_about_2_3_m() {
        // Dry zenith delay at sea level, 45°: 0.0022768 · 1013.25 / (1 − 0.00266·cos 90°) = 2.3070 m.
        let dry = saastamoinen_delay_m(45f64.to_radians(), 0.0, std::f64::consts::FRAC_PI_2, 0.0);
        assert!((dry - 0.0022768 * 1013.25).abs() < 1e-9);
    }
}
