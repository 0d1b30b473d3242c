//! Physical and system constants.
//!
//! Sources: IS-GPS-200 (GPS user algorithm constants), NIMA TR8350.2 (WGS-84).

/// Speed of light in vacuum, m/s (IS-GPS-200 §20.3.4.3).
pub const SPEED_OF_LIGHT_M_S: f64 = 299_792_458.0;
/// WGS-84 Earth rotation rate used by the GPS user algorithm, rad/s (IS-GPS-200 Table 20-IV).
pub const EARTH_ROTATION_RAD_S: f64 = 7.292_115_146_7e-5;
/// Earth's gravitational constant μ for GPS, m³/s² (IS-GPS-200 Table 20-IV).
pub const GM_GPS_M3_S2: f64 = 3.986_005e14;
/// Relativistic clock constant F = −2√μ/c², s/√m (IS-GPS-200 §20.3.3.3.3.1).
pub const REL_F_S_PER_SQRT_M: f64 = -4.442_807_633e-10;
/// WGS-84 semi-major axis, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// GPS L1 carrier frequency, Hz.
pub const GPS_L1_HZ: f64 = 1_575.42e6;
/// GPS L2 carrier frequency, Hz.
pub const GPS_L2_HZ: f64 = 1_227.60e6;
/// GPS L5 carrier frequency, Hz.
pub const GPS_L5_HZ: f64 = 1_176.45e6;
/// GPS L1 wavelength, m (≈ 0.190294).
pub const GPS_L1_WAVELENGTH_M: f64 = SPEED_OF_LIGHT_M_S / GPS_L1_HZ;
/// GPS L2 wavelength, m (≈ 0.244210).
pub const GPS_L2_WAVELENGTH_M: f64 = SPEED_OF_LIGHT_M_S / GPS_L2_HZ;
/// GPS L5 wavelength, m (≈ 0.254828).
pub const GPS_L5_WAVELENGTH_M: f64 = SPEED_OF_LIGHT_M_S / GPS_L5_HZ;
/// Seconds in a GPS week.
pub const SECONDS_PER_WEEK: f64 = 604_800.0;

/// Carrier frequency in Hz of a RINEX-3 band digit for a constellation, where rtkwave supports it.
///
/// GPS and QZSS: 1 → L1, 2 → L2, 5 → L5. Galileo: 1 → E1, 5 → E5a, 7 → E5b, 8 → E5. Other systems: `None`
/// (GLONASS FDMA needs the channel number; BeiDou is not processed yet).
pub fn carrier_hz(constellation: crate::Constellation, band: u8) -> Option<f64> {
    use crate::Constellation::*;
    match (constellation, band) {
        (Gps | Qzss, b'1') => Some(GPS_L1_HZ),
        (Gps | Qzss, b'2') => Some(GPS_L2_HZ),
        (Gps | Qzss, b'5') => Some(GPS_L5_HZ),
        (Galileo, b'1') => Some(GPS_L1_HZ),
        (Galileo, b'5') => Some(GPS_L5_HZ),
        (Galileo, b'7') => Some(1_207.140e6),
        (Galileo, b'8') => Some(1_191.795e6),
        _ => None,
    }
}
