//! The scenario: everything a simulation needs, read from TOML (serde).
//!
//! Units are in the field names; angles at this edge are degrees. Every table except the session fields,
//! `base` and `rover.segments` has defaults, so a minimal scenario is short (see `testdata/scenarios/`).
//! METHOD-NOTES §6 gives the physics and the starting values used as defaults here.

use crate::SimError;
use rtkwave_core::GpsTime;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A complete simulation scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (used in RINEX headers and file names), e.g. `S1`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Default seed (used when none is given on the command line).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// First epoch, GPST calendar `YYYY-MM-DD HH:MM:SS` (a `T` may separate date and time).
    pub start_gpst: String,
    /// Session length, s (epochs at `start + k·interval_s` for `k·interval_s < duration_s`).
    pub duration_s: f64,
    /// Sampling interval, s.
    #[serde(default = "default_interval")]
    pub interval_s: f64,
    /// Elevation mask, degrees (applied per receiver).
    #[serde(default = "default_mask")]
    pub elevation_mask_deg: f64,
    /// Frequencies to simulate: `["L1"]` or `["L1", "L2"]` (C1C L1C D1C S1C; C2W L2W D2W S2W).
    #[serde(default = "default_bands")]
    pub bands: Vec<Band>,
    /// Where the satellite orbits come from.
    #[serde(default)]
    pub geometry: GeometryConfig,
    /// The static base at the pivot.
    pub base: BaseConfig,
    /// The rover on the circle around the base.
    pub rover: RoverConfig,
    /// Receiver measurement noise (both receivers).
    #[serde(default)]
    pub noise: NoiseConfig,
    /// Atmospheric delays, equal at both receivers (they cancel in double differences).
    #[serde(default)]
    pub atmosphere: AtmosphereConfig,
    /// Integer ambiguities.
    #[serde(default)]
    pub ambiguities: AmbiguityConfig,
    /// The reflecting plate near the rover (absent: no multipath).
    #[serde(default)]
    pub multipath: Option<MultipathConfig>,
    /// Cycle slips (absent: none).
    #[serde(default)]
    pub cycle_slips: Option<SlipConfig>,
    /// Code outliers (absent: none).
    #[serde(default)]
    pub code_outliers: Option<OutlierConfig>,
    /// Forced reference-satellite changes: the highest satellite is masked at both receivers.
    #[serde(default)]
    pub reference_changes: Vec<ReferenceChange>,
    /// Output options.
    #[serde(default)]
    pub output: OutputConfig,
}

fn default_seed() -> u64 {
    1
}
fn default_interval() -> f64 {
    1.0
}
fn default_mask() -> f64 {
    10.0
}
fn default_bands() -> Vec<Band> {
    vec![Band::L1]
}

/// A GPS frequency band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Band {
    /// L1, C/A code (RINEX C1C L1C D1C S1C).
    L1,
    /// L2, P(Y) code semi-codeless (RINEX C2W L2W D2W S2W).
    L2,
}

/// Source of the satellite orbits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum GeometryConfig {
    /// The nominal 24-slot constellation (SPS PS 2001 Table 3-1, METHOD-NOTES §6.1), circular orbits,
    /// turned into equivalent broadcast ephemerides. Needs no external data.
    Nominal {
        /// Semi-major axis, m (26 561 760 m: exactly two revolutions per sidereal day).
        #[serde(default = "default_sma")]
        semi_major_axis_m: f64,
        /// Inclination, degrees.
        #[serde(default = "default_inclination")]
        inclination_deg: f64,
        /// Spacing of the generated ephemeris records, s (each valid ±2 h: fit interval 4 h).
        #[serde(default = "default_eph_spacing")]
        ephemeris_spacing_s: f64,
    },
    /// A real RINEX GPS navigation file (path relative to the scenario file's folder); the output
    /// references it instead of writing a navigation file.
    Broadcast {
        /// The navigation file.
        nav: PathBuf,
    },
}

impl Default for GeometryConfig {
    fn default() -> Self {
        GeometryConfig::Nominal {
            semi_major_axis_m: default_sma(),
            inclination_deg: default_inclination(),
            ephemeris_spacing_s: default_eph_spacing(),
        }
    }
}

fn default_sma() -> f64 {
    26_561_760.0
}
fn default_inclination() -> f64 {
    55.0
}
fn default_eph_spacing() -> f64 {
    7200.0
}

/// The base station.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseConfig {
    /// Geodetic latitude, degrees.
    pub lat_deg: f64,
    /// Geodetic longitude, degrees.
    pub lon_deg: f64,
    /// Ellipsoidal height, m.
    pub height_m: f64,
    /// Receiver clock.
    #[serde(default)]
    pub clock: ClockConfig,
}

/// The rover: a point on a horizontal circle around the base, moving segment by segment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoverConfig {
    /// Circle radius, m (the paper: 14.98 m).
    #[serde(default = "default_radius")]
    pub radius_m: f64,
    /// Angle of the starting point, degrees counter-clockwise from east (ENU: `R[cos φ, sin φ, 0]`).
    #[serde(default)]
    pub start_angle_deg: f64,
    /// Rover antenna height above the base antenna, m.
    #[serde(default)]
    pub up_m: f64,
    /// Vertical bounce amplitude, m (0: none).
    #[serde(default)]
    pub bounce_amplitude_m: f64,
    /// Vertical bounce frequency, Hz.
    #[serde(default)]
    pub bounce_frequency_hz: f64,
    /// Motion segments in order; after the last one the rover stays where it is.
    pub segments: Vec<Segment>,
    /// Receiver clock.
    #[serde(default)]
    pub clock: ClockConfig,
}

fn default_radius() -> f64 {
    14.98
}

/// One motion segment: constant speed along the circle (0 = parked).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Duration, s.
    pub duration_s: f64,
    /// Speed along the circle, m/s (positive counter-clockwise seen from above).
    pub speed_m_s: f64,
}

/// Receiver clock: offset `dt(t) = bias + drift·t + w(t)`, `w` a random walk (time tags are receiver time;
/// the true reception time is `tag − dt`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClockConfig {
    /// Offset at the first epoch, s.
    #[serde(default = "default_clock_bias")]
    pub bias_s: f64,
    /// Drift, s/s.
    #[serde(default = "default_clock_drift")]
    pub drift_s_per_s: f64,
    /// Random-walk standard deviation after one second, s/√s.
    #[serde(default = "default_clock_rw")]
    pub random_walk_s_per_sqrt_s: f64,
}

impl Default for ClockConfig {
    fn default() -> Self {
        ClockConfig {
            bias_s: default_clock_bias(),
            drift_s_per_s: default_clock_drift(),
            random_walk_s_per_sqrt_s: default_clock_rw(),
        }
    }
}
fn default_clock_bias() -> f64 {
    1.0e-7
}
fn default_clock_drift() -> f64 {
    1.0e-10
}
fn default_clock_rw() -> f64 {
    1.0e-10
}

/// Elevation-dependent white noise σ(e) = √(a² + b²/sin²e) (RTKLIB-style, METHOD-NOTES §6.3), per
/// receiver and satellite, independent between receivers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Code term a, m.
    #[serde(default = "default_code_a")]
    pub code_a_m: f64,
    /// Code term b, m.
    #[serde(default = "default_code_b")]
    pub code_b_m: f64,
    /// Phase term a, m.
    #[serde(default = "default_phase_a")]
    pub phase_a_m: f64,
    /// Phase term b, m.
    #[serde(default = "default_phase_b")]
    pub phase_b_m: f64,
    /// Doppler noise, Hz.
    #[serde(default = "default_doppler")]
    pub doppler_sigma_hz: f64,
    /// C/N0 at zenith, dB-Hz (linear in sin e down to `cn0_horizon_dbhz`).
    #[serde(default = "default_cn0_zenith")]
    pub cn0_zenith_dbhz: f64,
    /// C/N0 at the horizon, dB-Hz.
    #[serde(default = "default_cn0_horizon")]
    pub cn0_horizon_dbhz: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        NoiseConfig {
            code_a_m: default_code_a(),
            code_b_m: default_code_b(),
            phase_a_m: default_phase_a(),
            phase_b_m: default_phase_b(),
            doppler_sigma_hz: default_doppler(),
            cn0_zenith_dbhz: default_cn0_zenith(),
            cn0_horizon_dbhz: default_cn0_horizon(),
        }
    }
}
// Defaults: code 0.30 m at zenith, 1.0 m at 10°; phase 1.0 mm at zenith, 3.0 mm at 10°.
fn default_code_a() -> f64 {
    0.25
}
fn default_code_b() -> f64 {
    0.17
}
fn default_phase_a() -> f64 {
    0.85e-3
}
fn default_phase_b() -> f64 {
    0.50e-3
}
fn default_doppler() -> f64 {
    0.05
}
fn default_cn0_zenith() -> f64 {
    50.0
}
fn default_cn0_horizon() -> f64 {
    35.0
}

impl NoiseConfig {
    /// No noise at all (for exactness tests).
    pub fn zero() -> Self {
        NoiseConfig {
            code_a_m: 0.0,
            code_b_m: 0.0,
            phase_a_m: 0.0,
            phase_b_m: 0.0,
            doppler_sigma_hz: 0.0,
            ..NoiseConfig::default()
        }
    }
}

/// Atmospheric delays with simple 1/sin e mappings, computed at the base and applied equally to both
/// receivers (15 m baselines: differential atmosphere ≈ 1 ppm = 15 µm, METHOD-NOTES §6.3).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AtmosphereConfig {
    /// Zenith ionospheric group delay on L1, m (single-layer mapping at 350 km; L2 scaled by (f1/f2)²).
    #[serde(default)]
    pub iono_zenith_l1_m: f64,
    /// Zenith tropospheric delay, m (mapping 1/sin e, floored at e = 3°).
    #[serde(default)]
    pub tropo_zenith_m: f64,
}

/// Undifferenced integer ambiguities N ~ U[−max, max] per receiver, satellite and band (METHOD-NOTES §6.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AmbiguityConfig {
    /// Largest absolute value, cycles.
    #[serde(default = "default_amb_max")]
    pub max_abs_cycles: i64,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        AmbiguityConfig { max_abs_cycles: default_amb_max() }
    }
}
fn default_amb_max() -> i64 {
    1_000_000
}

/// A single specular reflector near the rover: a vertical rectangular metal plate (a parked bus side),
/// image-antenna model (METHOD-NOTES §6.4). The base is clean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MultipathConfig {
    /// Relative amplitude α of the reflected signal (0–1).
    pub alpha: f64,
    /// Reflection phase φ_r, degrees (metal: 180).
    #[serde(default = "default_refl_phase")]
    pub reflection_phase_deg: f64,
    /// Early–late correlator spacing D, chips.
    #[serde(default = "default_spacing")]
    pub correlator_spacing_chips: f64,
    /// The plate.
    pub plate: PlateConfig,
    /// Whether the plate also blocks the direct signal of satellites behind it (no observation then).
    #[serde(default)]
    pub obstructs: bool,
}

fn default_refl_phase() -> f64 {
    180.0
}
fn default_spacing() -> f64 {
    1.0
}

/// A vertical rectangle in the base's ENU frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateConfig {
    /// East of the plate's centre line, m (relative to the base).
    pub center_e_m: f64,
    /// North of the plate's centre line, m.
    pub center_n_m: f64,
    /// Azimuth of the outward normal (the side that reflects, facing the rover), degrees from north.
    pub normal_azimuth_deg: f64,
    /// Horizontal width, m (centred).
    pub width_m: f64,
    /// Lower edge, m above the base antenna (negative: below).
    pub bottom_up_m: f64,
    /// Upper edge, m above the base antenna.
    pub top_up_m: f64,
}

/// Cycle slips: a Poisson process per receiver, satellite and band (METHOD-NOTES §6.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlipConfig {
    /// Mean rate per satellite and band, slips per hour (§6.3: about 3).
    pub rate_per_hour: f64,
    /// Slip sizes in whole cycles, drawn uniformly with a random sign.
    #[serde(default = "default_slip_sizes")]
    pub sizes_cycles: Vec<i64>,
    /// Fraction of slips that are half-cycle slips (±0.5 cycle, LLI bit 1 set).
    #[serde(default)]
    pub half_cycle_fraction: f64,
    /// Fraction of slips flagged with LLI bit 0.
    #[serde(default = "default_half")]
    pub lli_fraction: f64,
    /// Receivers affected.
    #[serde(default = "default_rover_only")]
    pub receivers: Vec<Receiver>,
}

fn default_slip_sizes() -> Vec<i64> {
    vec![1, 5, 57, 1000]
}
fn default_half() -> f64 {
    0.5
}
fn default_rover_only() -> Vec<Receiver> {
    vec![Receiver::Rover]
}

/// Code outliers on C1C (METHOD-NOTES §6.3: 5–10 outliers of 5–20 m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutlierConfig {
    /// Number of outliers in the session.
    pub count: u32,
    /// Smallest absolute size, m.
    #[serde(default = "default_outlier_min")]
    pub min_m: f64,
    /// Largest absolute size, m.
    #[serde(default = "default_outlier_max")]
    pub max_m: f64,
    /// Receivers affected.
    #[serde(default = "default_rover_only")]
    pub receivers: Vec<Receiver>,
}
fn default_outlier_min() -> f64 {
    5.0
}
fn default_outlier_max() -> f64 {
    20.0
}

/// A forced reference-satellite change: at `at_s` after the start the satellite highest at the base is
/// masked at both receivers for `duration_s`; it comes back with a new ambiguity and LLI set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceChange {
    /// Start, s after the first epoch.
    pub at_s: f64,
    /// Masked time, s.
    #[serde(default = "default_mask_duration")]
    pub duration_s: f64,
}
fn default_mask_duration() -> f64 {
    30.0
}

/// Which receiver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Receiver {
    /// The base at the pivot.
    Base,
    /// The rover on the circle.
    Rover,
}

impl Receiver {
    /// `"base"` or `"rover"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Receiver::Base => "base",
            Receiver::Rover => "rover",
        }
    }
}

/// Output options.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Gzip the observation files (`.rnx.gz`).
    #[serde(default)]
    pub gzip: bool,
    /// Also write the per-epoch rover multipath truth (`multipath.csv`).
    #[serde(default)]
    pub multipath_truth: bool,
}

impl Scenario {
    /// Parses and validates a scenario from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, SimError> {
        let s: Scenario =
            toml::from_str(text).map_err(|e| SimError::ParseScenario { path: None, message: e.to_string() })?;
        s.validate()?;
        Ok(s)
    }

    /// Reads, parses and validates a scenario file. A relative `geometry.nav` path is resolved against the
    /// file's folder.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SimError::ReadScenario { path: path.to_path_buf(), source: e })?;
        let mut s: Scenario = toml::from_str(&text)
            .map_err(|e| SimError::ParseScenario { path: Some(path.to_path_buf()), message: e.to_string() })?;
        if let GeometryConfig::Broadcast { nav } = &mut s.geometry {
            if nav.is_relative() {
                if let Some(dir) = path.parent() {
                    *nav = dir.join(&*nav);
                }
            }
        }
        s.validate()?;
        Ok(s)
    }

    /// The TOML text of this scenario.
    pub fn to_toml_string(&self) -> Result<String, SimError> {
        toml::to_string_pretty(self).map_err(|e| SimError::ParseScenario { path: None, message: e.to_string() })
    }

    /// The first epoch.
    pub fn start_time(&self) -> Result<GpsTime, SimError> {
        parse_gpst(&self.start_gpst)
    }

    /// Number of epochs: ⌈duration / interval⌉.
    pub fn epoch_count(&self) -> usize {
        let n = (self.duration_s / self.interval_s - 1e-9).ceil();
        if n.is_finite() && n > 0.0 {
            n as usize
        } else {
            0
        }
    }

    /// Checks ranges and consistency; the error names the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &str, reason: String| Err(SimError::InvalidField { field: field.to_string(), reason });
        self.start_time()?;
        if self.seed > i64::MAX as u64 {
            return bad("seed", format!("{}: must be at most {} (a TOML integer)", self.seed, i64::MAX));
        }
        if self.name.is_empty() || !self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return bad("name", format!("{:?}: use letters, digits, '-' or '_'", self.name));
        }
        if !(self.duration_s > 0.0 && self.duration_s <= 86_400.0 * 7.0) {
            return bad("duration_s", format!("{} s: must be in (0, 604800]", self.duration_s));
        }
        if !(self.interval_s >= 0.01 && self.interval_s <= 3600.0) {
            return bad("interval_s", format!("{} s: must be in [0.01, 3600]", self.interval_s));
        }
        if (self.interval_s * 1e9).round() != self.interval_s * 1e9 {
            return bad("interval_s", format!("{} s: must be a whole number of nanoseconds", self.interval_s));
        }
        if !(0.0..90.0).contains(&self.elevation_mask_deg) {
            return bad("elevation_mask_deg", format!("{}: must be in [0, 90)", self.elevation_mask_deg));
        }
        if self.bands.is_empty() || !self.bands.contains(&Band::L1) {
            return bad("bands", "must contain L1".to_string());
        }
        let mut b = self.bands.clone();
        b.sort();
        b.dedup();
        if b.len() != self.bands.len() {
            return bad("bands", "a band is listed twice".to_string());
        }
        match &self.geometry {
            GeometryConfig::Nominal { semi_major_axis_m, inclination_deg, ephemeris_spacing_s } => {
                if !(1.0e7..1.0e8).contains(semi_major_axis_m) {
                    return bad("geometry.semi_major_axis_m", format!("{semi_major_axis_m}: must be in [1e7, 1e8) m"));
                }
                if !(0.0..=180.0).contains(inclination_deg) {
                    return bad("geometry.inclination_deg", format!("{inclination_deg}: must be in [0, 180]"));
                }
                if !(60.0..=14_400.0).contains(ephemeris_spacing_s) || ephemeris_spacing_s.fract() != 0.0 {
                    return bad(
                        "geometry.ephemeris_spacing_s",
                        format!("{ephemeris_spacing_s}: whole seconds in [60, 14400] (fit interval 4 h)"),
                    );
                }
            }
            GeometryConfig::Broadcast { .. } => {}
        }
        if !(-90.0..=90.0).contains(&self.base.lat_deg) {
            return bad("base.lat_deg", format!("{}: must be in [-90, 90]", self.base.lat_deg));
        }
        if !(-180.0..=360.0).contains(&self.base.lon_deg) {
            return bad("base.lon_deg", format!("{}: must be in [-180, 360]", self.base.lon_deg));
        }
        if !(-1000.0..=20_000.0).contains(&self.base.height_m) {
            return bad("base.height_m", format!("{}: must be in [-1000, 20000] m", self.base.height_m));
        }
        check_clock("base.clock", &self.base.clock)?;
        check_clock("rover.clock", &self.rover.clock)?;
        let r = &self.rover;
        if !(r.radius_m >= 0.0 && r.radius_m <= 100_000.0) {
            return bad("rover.radius_m", format!("{}: must be in [0, 100000] m", r.radius_m));
        }
        if !r.start_angle_deg.is_finite() || !r.up_m.is_finite() || r.up_m.abs() > 10_000.0 {
            return bad("rover", "start_angle_deg and up_m must be finite (|up_m| ≤ 10 km)".to_string());
        }
        if !(r.bounce_amplitude_m >= 0.0 && r.bounce_amplitude_m <= 10.0 && r.bounce_frequency_hz >= 0.0) {
            return bad("rover.bounce", "amplitude in [0, 10] m and frequency ≥ 0 Hz".to_string());
        }
        if r.segments.is_empty() {
            return bad("rover.segments", "at least one segment".to_string());
        }
        for (i, s) in r.segments.iter().enumerate() {
            if !(s.duration_s > 0.0 && s.duration_s.is_finite()) {
                return bad(&format!("rover.segments[{i}].duration_s"), format!("{}: must be > 0", s.duration_s));
            }
            if s.speed_m_s.is_nan() || s.speed_m_s.abs() > 100.0 {
                return bad(&format!("rover.segments[{i}].speed_m_s"), format!("{}: |v| ≤ 100 m/s", s.speed_m_s));
            }
            if s.speed_m_s != 0.0 && r.radius_m == 0.0 {
                return bad(&format!("rover.segments[{i}].speed_m_s"), "moving on a circle of radius 0".to_string());
            }
        }
        let n = &self.noise;
        for (f, v) in [
            ("noise.code_a_m", n.code_a_m),
            ("noise.code_b_m", n.code_b_m),
            ("noise.phase_a_m", n.phase_a_m),
            ("noise.phase_b_m", n.phase_b_m),
            ("noise.doppler_sigma_hz", n.doppler_sigma_hz),
            ("atmosphere.iono_zenith_l1_m", self.atmosphere.iono_zenith_l1_m),
            ("atmosphere.tropo_zenith_m", self.atmosphere.tropo_zenith_m),
        ] {
            if !(0.0..1000.0).contains(&v) {
                return bad(f, format!("{v}: must be in [0, 1000)"));
            }
        }
        if !(n.cn0_zenith_dbhz.is_finite() && n.cn0_horizon_dbhz.is_finite()) {
            return bad("noise.cn0", "C/N0 values must be finite".to_string());
        }
        if !(1..=100_000_000).contains(&self.ambiguities.max_abs_cycles) {
            return bad("ambiguities.max_abs_cycles", format!("{}: in [1, 1e8]", self.ambiguities.max_abs_cycles));
        }
        if let Some(m) = &self.multipath {
            if !(0.0..1.0).contains(&m.alpha) {
                return bad("multipath.alpha", format!("{}: must be in [0, 1)", m.alpha));
            }
            if !(m.correlator_spacing_chips > 0.0 && m.correlator_spacing_chips <= 1.0) {
                return bad("multipath.correlator_spacing_chips", format!("{}: in (0, 1]", m.correlator_spacing_chips));
            }
            if !m.reflection_phase_deg.is_finite() {
                return bad("multipath.reflection_phase_deg", "must be finite".to_string());
            }
            let p = &m.plate;
            if !(p.width_m > 0.0 && p.top_up_m > p.bottom_up_m) {
                return bad("multipath.plate", "width_m > 0 and top_up_m > bottom_up_m".to_string());
            }
            if ![p.center_e_m, p.center_n_m, p.normal_azimuth_deg, p.width_m, p.bottom_up_m, p.top_up_m]
                .iter()
                .all(|v| v.is_finite())
            {
                return bad("multipath.plate", "all values must be finite".to_string());
            }
        }
        if let Some(s) = &self.cycle_slips {
            if !(s.rate_per_hour >= 0.0 && s.rate_per_hour < 3600.0) {
                return bad("cycle_slips.rate_per_hour", format!("{}: in [0, 3600)", s.rate_per_hour));
            }
            if s.sizes_cycles.is_empty() || s.sizes_cycles.iter().any(|&k| k == 0 || k.abs() > 10_000_000) {
                return bad("cycle_slips.sizes_cycles", "non-empty, non-zero, |size| ≤ 1e7".to_string());
            }
            if !(0.0..=1.0).contains(&s.half_cycle_fraction) || !(0.0..=1.0).contains(&s.lli_fraction) {
                return bad("cycle_slips", "half_cycle_fraction and lli_fraction in [0, 1]".to_string());
            }
        }
        if let Some(o) = &self.code_outliers {
            if !(o.min_m > 0.0 && o.max_m >= o.min_m && o.max_m < 1.0e5) {
                return bad("code_outliers", "0 < min_m ≤ max_m < 1e5".to_string());
            }
            if o.receivers.is_empty() && o.count > 0 {
                return bad("code_outliers.receivers", "at least one receiver".to_string());
            }
        }
        for (i, c) in self.reference_changes.iter().enumerate() {
            if !(c.at_s >= 0.0 && c.at_s < self.duration_s && c.duration_s > 0.0) {
                return bad(&format!("reference_changes[{i}]"), "0 ≤ at_s < duration_s and duration_s > 0".to_string());
            }
        }
        Ok(())
    }
}

fn check_clock(field: &str, c: &ClockConfig) -> Result<(), SimError> {
    if !(c.bias_s.abs() < 1.0e-3 && c.drift_s_per_s.abs() < 1.0e-5 && c.random_walk_s_per_sqrt_s >= 0.0) {
        return Err(SimError::InvalidField {
            field: field.to_string(),
            reason: "|bias_s| < 1 ms, |drift_s_per_s| < 1e-5, random_walk_s_per_sqrt_s ≥ 0 (time tags are receiver \
                     time; the simulator keeps the offsets within a steered receiver's range)"
                .to_string(),
        });
    }
    Ok(())
}

/// Parses `YYYY-MM-DD HH:MM:SS[.fff]` (or with `T`) as GPST.
pub fn parse_gpst(s: &str) -> Result<GpsTime, SimError> {
    let err = || SimError::InvalidField {
        field: "start_gpst".to_string(),
        reason: format!("{s:?}: expected GPST \"YYYY-MM-DD HH:MM:SS\""),
    };
    let t = s.trim();
    let (date, time) = t.split_once(['T', ' ']).ok_or_else(err)?;
    let d: Vec<&str> = date.split('-').collect();
    let h: Vec<&str> = time.trim().split(':').collect();
    if d.len() != 3 || h.len() != 3 {
        return Err(err());
    }
    let year: i32 = d[0].parse().map_err(|_| err())?;
    let month: u8 = d[1].parse().map_err(|_| err())?;
    let day: u8 = d[2].parse().map_err(|_| err())?;
    let hour: u8 = h[0].parse().map_err(|_| err())?;
    let minute: u8 = h[1].parse().map_err(|_| err())?;
    let second: f64 = h[2].parse().map_err(|_| err())?;
    if !(1980..=2200).contains(&year) || hour > 23 || second >= 60.0 {
        return Err(err());
    }
    GpsTime::from_calendar(year, month, day, hour, minute, second).map_err(|_| err())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
        name = "T"
        start_gpst = "2024-06-24 12:00:00"
        duration_s = 100
        [base]
        lat_deg = -22.12
        lon_deg = -51.41
        height_m = 430
        [rover]
        segments = [{ duration_s = 100, speed_m_s = 0.5 }]
    "#;

    #[test]
    fn minimal_and_defaults() {
        let s = Scenario::from_toml_str(MINIMAL).unwrap();
        assert_eq!(s.epoch_count(), 100);
        assert_eq!(s.rover.radius_m, 14.98);
        assert_eq!(s.bands, vec![Band::L1]);
        assert!(
            matches!(s.geometry, GeometryConfig::Nominal { semi_major_axis_m, .. } if semi_major_axis_m == 26_561_760.0)
        );
        let t = s.start_time().unwrap();
        assert_eq!((t.week(), t.nanos() % 604_800_000_000_000), (2320, (86_400 + 12 * 3600) * 1_000_000_000));
        // Round trip through TOML text.
        let back = Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn errors_name_the_field() {
        let e = Scenario::from_toml_str(&MINIMAL.replace("duration_s = 100\n", "duration_s = -1\n")).unwrap_err();
        assert!(e.to_string().contains("duration_s"), "{e}");
        let e = Scenario::from_toml_str(&MINIMAL.replace("height_m = 430", "height_m = 430\nfoo = 1")).unwrap_err();
        assert!(e.to_string().contains("foo"), "{e}");
        let e = Scenario::from_toml_str(&MINIMAL.replace("12:00:00", "25:00:00")).unwrap_err();
        assert!(e.to_string().contains("start_gpst"), "{e}");
    }
}
