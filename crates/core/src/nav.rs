//! GPS LNAV broadcast ephemeris parameters, as a RINEX navigation record carries them.
//!
//! The orbit computation (IS-GPS-200 Table 20-IV) lives in `rtkwave-orbit`; this is only the record, so
//! that the navigation-file reader and the orbit layer share one type.

use crate::{GpsTime, SatId};

/// One GPS LNAV ephemeris (IS-GPS-200 subframes 1–3). Angles in radians (semicircles converted), SI units.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GpsEphemeris {
    /// Satellite.
    pub sat: SatId,
    /// Time of clock (the record's epoch), GPST.
    pub toc: GpsTime,
    /// Clock bias a_f0, s.
    pub af0_s: f64,
    /// Clock drift a_f1, s/s.
    pub af1: f64,
    /// Clock drift rate a_f2, s/s².
    pub af2_per_s: f64,
    /// Issue of data, ephemeris.
    pub iode: u32,
    /// Issue of data, clock.
    pub iodc: u32,
    /// Amplitude of the sine harmonic correction to the orbit radius, m.
    pub crs_m: f64,
    /// Mean motion difference, rad/s.
    pub delta_n_rad_s: f64,
    /// Mean anomaly at reference time, rad.
    pub m0_rad: f64,
    /// Cosine harmonic correction to the argument of latitude, rad.
    pub cuc_rad: f64,
    /// Eccentricity.
    pub e: f64,
    /// Sine harmonic correction to the argument of latitude, rad.
    pub cus_rad: f64,
    /// Square root of the semi-major axis, √m.
    pub sqrt_a: f64,
    /// Time of ephemeris, GPST (from the week of the record and toe seconds of week).
    pub toe: GpsTime,
    /// Cosine harmonic correction to inclination, rad.
    pub cic_rad: f64,
    /// Longitude of ascending node at weekly epoch, rad.
    pub omega0_rad: f64,
    /// Sine harmonic correction to inclination, rad.
    pub cis_rad: f64,
    /// Inclination at reference time, rad.
    pub i0_rad: f64,
    /// Cosine harmonic correction to the orbit radius, m.
    pub crc_m: f64,
    /// Argument of perigee, rad.
    pub omega_rad: f64,
    /// Rate of right ascension, rad/s.
    pub omega_dot_rad_s: f64,
    /// Rate of inclination, rad/s.
    pub idot_rad_s: f64,
    /// SV health (0 = healthy).
    pub health: u32,
    /// Group delay T_GD, s.
    pub tgd_s: f64,
    /// User range accuracy, m.
    pub ura_m: f64,
    /// Fit interval, hours (0 in the file means 4 h).
    pub fit_interval_h: f64,
}

/// Klobuchar ionosphere coefficients broadcast in the GPS navigation message (IS-GPS-200 §20.3.3.5.2.5),
/// as the navigation file header carries them (`ION ALPHA` / `ION BETA`, or `IONOSPHERIC CORR GPSA/GPSB`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct KlobucharParams {
    /// α0..α3: s, s/semicircle, s/semicircle², s/semicircle³.
    pub alpha: [f64; 4],
    /// β0..β3: s, s/semicircle, s/semicircle², s/semicircle³.
    pub beta: [f64; 4],
}

/// A satellite's state at signal emission, ECEF at the emission time (the Earth-rotation correction during
/// the signal's flight is applied by the consumer, which knows the receiver). Produced by `rtkwave-orbit`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SatState {
    /// Satellite.
    pub sat: SatId,
    /// Position, ECEF m.
    pub pos_m: crate::Ecef,
    /// Velocity, ECEF m/s.
    pub vel_m_s: crate::Ecef,
    /// Satellite clock bias including the relativistic term, s (subtract T_GD for single-frequency L1 use as
    /// the producer documents).
    pub clock_bias_s: f64,
    /// Satellite clock drift, s/s.
    pub clock_drift: f64,
}
