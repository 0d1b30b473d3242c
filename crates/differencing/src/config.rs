//! Configuration of the differencing layer: signals, elevation mask, weighting, reference-satellite hysteresis,
//! cycle-slip thresholds and the epoch-matching tolerance. Defaults follow RTKLIB where it has one.

use crate::ids::FreqId;
use crate::DifferencingError;
use rtkwave_core::Constellation;

/// Where the elevation mask is applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MaskAt {
    /// The satellite must be above the mask at the rover (its linearisation point).
    Rover,
    /// The satellite must be above the mask at the base and at the rover.
    Both,
}

/// One frequency to difference, with the tracking attributes accepted for its code and phase, in priority order.
/// For each satellite the first attribute that **both** receivers observe is used (a DD never mixes, e.g., C1C at
/// one receiver with C1W at the other).
#[derive(Debug, Clone, PartialEq)]
pub struct SignalSpec {
    /// Constellation and band.
    pub freq: FreqId,
    /// Code attributes in priority order (`b"CW"`: C1C, then C1W).
    pub code_attributes: Vec<u8>,
    /// Phase attributes in priority order.
    pub phase_attributes: Vec<u8>,
}

impl SignalSpec {
    /// GPS L1: code C1C then C1W (P1), C1X, C1P; phase L1C then L1W, L1X, L1P. RINEX-2 files map C1/L1 to
    /// C1C/L1C and P1 to C1W.
    pub fn gps_l1() -> Self {
        SignalSpec { freq: FreqId::GPS_L1, code_attributes: b"CWXP".to_vec(), phase_attributes: b"CWXP".to_vec() }
    }
    /// GPS L2: W (P2/L2 of RINEX 2, semi-codeless), then L (L2C), X, S, P, D.
    pub fn gps_l2() -> Self {
        SignalSpec { freq: FreqId::GPS_L2, code_attributes: b"WLXSPD".to_vec(), phase_attributes: b"WLXSPD".to_vec() }
    }
    /// GPS L5: Q, X, I.
    pub fn gps_l5() -> Self {
        SignalSpec { freq: FreqId::GPS_L5, code_attributes: b"QXI".to_vec(), phase_attributes: b"QXI".to_vec() }
    }
}

/// Elevation-dependent measurement noise of one undifferenced observable, σ² = a² + b²/sin²(e)
/// (RTKLIB `varerr`, without its baseline and clock terms), plus an optional C/N0 term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseModel {
    /// Constant term a, m.
    pub a_m: f64,
    /// Elevation term b, m (multiplied by 1/sin e).
    pub b_m: f64,
}

impl NoiseModel {
    /// Variance at elevation `elevation_rad`, m²: a² + b²/sin²(e). Elevations below 1e-3 rad are clamped.
    pub fn variance_m2(&self, elevation_rad: f64) -> f64 {
        self.variance_from_sin_m2(noise_sin(elevation_rad))
    }

    /// [`Self::variance_m2`] from `s` = sin(max(e, 10⁻³)) ([`noise_sin`]), for callers that evaluate several
    /// models at one elevation (phase and code of every frequency share it).
    #[inline]
    pub fn variance_from_sin_m2(&self, s: f64) -> f64 {
        self.a_m * self.a_m + self.b_m * self.b_m / (s * s)
    }
}

/// sin(max(e, 10⁻³)): the sine of [`NoiseModel::variance_m2`] (elevations below 1e-3 rad are clamped).
#[inline]
pub fn noise_sin(elevation_rad: f64) -> f64 {
    elevation_rad.max(1e-3).sin()
}

/// Optional signal-strength weighting: adds `c² · 10^((cn0_ref − C/N0)/10)` m² when the receiver reports
/// C/N0 (an `S` observable of the same band and attribute), as RTKLIB's `err[6]` term does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnrWeighting {
    /// Reference C/N0, dB-Hz (the term equals c² there).
    pub cn0_ref_dbhz: f64,
    /// Phase coefficient c, m.
    pub phase_c_m: f64,
    /// Code coefficient c, m.
    pub code_c_m: f64,
}

/// Measurement weighting of the single differences (each receiver contributes its own variance at its own
/// elevation: σ²_SD = σ²_rover + σ²_base).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weighting {
    /// Carrier phase, per receiver (metres of the carrier).
    pub phase: NoiseModel,
    /// Pseudorange, per receiver.
    pub code: NoiseModel,
    /// Optional C/N0 term.
    pub snr: Option<SnrWeighting>,
}

impl Default for Weighting {
    /// RTKLIB defaults: phase a = b = 3 mm; code = 100 × phase (0.3 m).
    fn default() -> Self {
        Weighting { phase: NoiseModel { a_m: 0.003, b_m: 0.003 }, code: NoiseModel { a_m: 0.3, b_m: 0.3 }, snr: None }
    }
}

/// Reference-satellite policy: the highest satellite, changed only when needed.
///
/// The current reference of a frequency is kept unless (a) it is no longer common or above the mask, (b) it
/// slipped (at either receiver), or (c) it is both lower than `low_elevation_rad` and more than
/// `switch_margin_rad` below the highest candidate. A new reference is the highest non-slipped candidate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePolicy {
    /// Margin below the highest satellite that triggers a change when the reference is also low, rad.
    pub switch_margin_rad: f64,
    /// The reference counts as low below this elevation, rad.
    pub low_elevation_rad: f64,
}

impl Default for ReferencePolicy {
    /// 10° margin, low below 40°.
    fn default() -> Self {
        ReferencePolicy { switch_margin_rad: 10f64.to_radians(), low_elevation_rad: 40f64.to_radians() }
    }
}

/// Cycle-slip detection thresholds (per receiver, satellite and frequency, between consecutive epochs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipConfig {
    /// Geometry-free phase λ1φ1 − λ2φ2 jump, m (RTKLIB `thresslip` default 0.05 m). A one-cycle L1 slip moves
    /// it by 0.190 m, one L2 cycle by 0.244 m.
    pub geometry_free_m: f64,
    /// Jump of phase-minus-code λφ − P, m, after removing the receiver-wide median jump (a receiver clock
    /// jump moves code and phase differently but identically for all satellites). Code noise sets it.
    pub phase_minus_code_m: f64,
    /// |Δφ_observed − Δφ_predicted| with Δφ_predicted = −(D₁ + D₂)/2 · Δt (trapezoidal Doppler integration over
    /// the true interval), after removing the receiver-wide median, cycles.
    pub doppler_cycles: f64,
    /// A satellite unseen for longer than this is treated as new (ambiguity reset), s.
    pub max_gap_s: f64,
    /// Use the LLI bit 0 (loss of lock) and changes of bit 1 (half-cycle ambiguity).
    pub use_lli: bool,
}

impl Default for SlipConfig {
    /// GF 0.05 m (RTKLIB), phase−code 5 m (≈ 10 σ of a 0.3 m code difference), Doppler 0.5 cycle (half the
    /// smallest slip; the trapezoid error of a 1 s interval is ≪ 0.01 cycle), max gap 10 s, LLI on.
    fn default() -> Self {
        SlipConfig {
            geometry_free_m: 0.05,
            phase_minus_code_m: 5.0,
            doppler_cycles: 0.5,
            max_gap_s: 10.0,
            use_lli: true,
        }
    }
}

/// Everything the [`crate::Differencer`] needs to know.
#[derive(Debug, Clone, PartialEq)]
pub struct DdConfig {
    /// Frequencies to difference, in the order of the output blocks. The first signal of each constellation is
    /// also the one whose code sets emission times.
    pub signals: Vec<SignalSpec>,
    /// Elevation mask, rad.
    pub elevation_mask_rad: f64,
    /// Where the mask applies.
    pub mask_at: MaskAt,
    /// Weighting.
    pub weighting: Weighting,
    /// Reference-satellite policy.
    pub reference: ReferencePolicy,
    /// Cycle-slip detection.
    pub slips: SlipConfig,
    /// Largest accepted |t_rover − t_base| between matched time tags, s (e.g. 0.5 × the interval).
    pub max_time_offset_s: f64,
    /// Fewest common satellites (above the mask, with the first signal) for an epoch to be formed; fewer is
    /// [`DifferencingError::TooFewSatellites`]. 4 is what a position needs.
    pub min_satellites: usize,
}

impl Default for DdConfig {
    /// GPS L1 only, 15° mask at the rover, RTKLIB weights, tolerance 0.5 s, at least 4 satellites.
    fn default() -> Self {
        DdConfig {
            signals: vec![SignalSpec::gps_l1()],
            elevation_mask_rad: 15f64.to_radians(),
            mask_at: MaskAt::Rover,
            weighting: Weighting::default(),
            reference: ReferencePolicy::default(),
            slips: SlipConfig::default(),
            max_time_offset_s: 0.5,
            min_satellites: 4,
        }
    }
}

impl DdConfig {
    /// GPS L1 + L2 with the other defaults.
    pub fn gps_l1_l2() -> Self {
        DdConfig { signals: vec![SignalSpec::gps_l1(), SignalSpec::gps_l2()], ..Default::default() }
    }

    /// Checks the configuration: at least one signal, no frequency twice, every frequency with a known
    /// wavelength, non-empty attribute lists, finite non-negative thresholds.
    pub fn validate(&self) -> Result<(), DifferencingError> {
        let bad = |m: String| Err(DifferencingError::InvalidConfig(m));
        if self.signals.is_empty() {
            return bad("no signal to difference".into());
        }
        for (i, s) in self.signals.iter().enumerate() {
            if s.freq.wavelength_m().is_none() || s.freq.constellation == Constellation::Glonass {
                return Err(DifferencingError::UnsupportedSignal(s.freq));
            }
            if s.code_attributes.is_empty() || s.phase_attributes.is_empty() {
                return bad(format!("signal {}: empty attribute list", s.freq));
            }
            if self.signals[..i].iter().any(|o| o.freq == s.freq) {
                return bad(format!("signal {} listed twice", s.freq));
            }
        }
        let nonneg = [
            ("elevation_mask_rad", self.elevation_mask_rad),
            ("max_time_offset_s", self.max_time_offset_s),
            ("slips.geometry_free_m", self.slips.geometry_free_m),
            ("slips.phase_minus_code_m", self.slips.phase_minus_code_m),
            ("slips.doppler_cycles", self.slips.doppler_cycles),
            ("slips.max_gap_s", self.slips.max_gap_s),
            ("weighting.phase.a_m", self.weighting.phase.a_m),
            ("weighting.phase.b_m", self.weighting.phase.b_m),
            ("weighting.code.a_m", self.weighting.code.a_m),
            ("weighting.code.b_m", self.weighting.code.b_m),
            ("reference.switch_margin_rad", self.reference.switch_margin_rad),
            ("reference.low_elevation_rad", self.reference.low_elevation_rad),
        ];
        for (name, v) in nonneg {
            if !v.is_finite() || v < 0.0 {
                return bad(format!("{name} = {v} (must be finite and >= 0)"));
            }
        }
        let w = &self.weighting;
        if w.phase.variance_m2(std::f64::consts::FRAC_PI_2) <= 0.0
            || w.code.variance_m2(std::f64::consts::FRAC_PI_2) <= 0.0
        {
            return bad("zero measurement variance (a and b both 0)".into());
        }
        if self.min_satellites < 2 {
            return bad(format!("min_satellites = {} (a double difference needs 2)", self.min_satellites));
        }
        Ok(())
    }
}
