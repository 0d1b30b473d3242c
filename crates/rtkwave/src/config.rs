//! Processing options: one [`Config`] value, read from TOML (`--config FILE.toml`) and overridden by flags.
//!
//! Every field has a default, so a TOML file names only what it changes. Unknown keys are an error (a typo
//! must not silently fall back to a default). Example:
//!
//! ```toml
//! mode = "kinematic"
//! freq = "l1l2"
//! elev_mask_deg = 15.0
//! [ambiguity]
//! ratio_threshold = 3.0
//! [multipath]
//! method = "wavelet"
//! wavelet = "rbio3.5"
//! tau = 16
//! ```

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Rover dynamics model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The rover does not move: one position for the whole session.
    Static,
    /// The rover moves freely: its position is re-initialised every epoch (RTKLIB "kinematic").
    #[default]
    Kinematic,
    /// Constant velocity with white-acceleration process noise.
    ConstantVelocity,
}

/// Frequencies processed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Freq {
    /// GPS L1 only.
    #[default]
    L1,
    /// GPS L1 and L2.
    L1l2,
}

/// Multipath correction strategy (the paper's "Standard" and "WAV").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum MultipathMethod {
    /// No correction: the paper's Standard strategy.
    #[default]
    None,
    /// Sliding-window wavelet correction of the DD observables: the paper's WAV strategy (§3).
    Wavelet,
}

/// Measurement noise model σ² = a² + b²/sin²(e), per observable, m (RTKLIB's `stats-errphase` form).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Carrier phase, constant term a, m.
    pub phase_a_m: f64,
    /// Carrier phase, elevation term b, m.
    pub phase_b_m: f64,
    /// Pseudorange, constant term a, m.
    pub code_a_m: f64,
    /// Pseudorange, elevation term b, m.
    pub code_b_m: f64,
    /// Process noise of the SD ambiguities, cycles/√s.
    pub ambiguity_process_cycles: f64,
    /// Process noise of the horizontal acceleration (constant-velocity mode), m/s²/√s.
    pub accel_h_m_s2: f64,
    /// Process noise of the vertical acceleration (constant-velocity mode), m/s²/√s.
    pub accel_v_m_s2: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        NoiseConfig {
            phase_a_m: 0.003,
            phase_b_m: 0.003,
            code_a_m: 0.3,
            code_b_m: 0.3,
            ambiguity_process_cycles: 1e-4,
            accel_h_m_s2: 3.0,
            accel_v_m_s2: 1.0,
        }
    }
}

/// Integer ambiguity resolution options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmbiguityConfig {
    /// Ratio-test threshold (second-best over best squared norm), RTKLIB's default 3.
    pub ratio_threshold: f64,
    /// Keep the fixed ambiguities as tight constraints once validated (RTKLIB "fix-and-hold").
    pub fix_and_hold: bool,
    /// Elevation below which a satellite's ambiguities are not fixed, deg.
    pub fix_elev_mask_deg: f64,
    /// Epochs a satellite must be tracked without slip before its ambiguity enters the fix.
    pub min_lock_epochs: u32,
    /// A fix is accepted only when the bootstrapped success rate of the fixed set (Teunissen 1998) is at least
    /// this, besides the ratio test: the ratio test alone accepts wrong integers when the float solution is
    /// biased and overconfident (time-correlated code multipath after a restart).
    pub min_success_rate: f64,
    /// A fix needs at least this many carrier-phase redundancies: fixed DD ambiguities minus the 3 position
    /// unknowns (`fix_validation` rule 1). With 3 or fewer fixed ambiguities every integer vector fits the
    /// phases exactly and a wrong fix cannot be detected (Teunissen & Verhagen 2009; RTKLIB demo5
    /// `pos2-minfixsats`).
    pub min_fix_redundancy: u32,
    /// Fixed-solution residual test (RTKLIB `valpos`): every fixed DD carrier-phase residual must be within
    /// this many σ of the stochastic model; a failing pair is excluded and the search repeated. 0 disables.
    pub fixed_residual_sigma: f64,
    /// Most pairs excluded by the residual test before the epoch is left float.
    pub max_residual_exclusions: u32,
    /// A fix is reported only after this many consecutive epochs with consistent integers
    /// (`fix_validation` rule 3; 1 reports every validated fix).
    pub confirm_epochs: u32,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        AmbiguityConfig {
            ratio_threshold: 3.0,
            fix_and_hold: false,
            fix_elev_mask_deg: 15.0,
            min_lock_epochs: 5,
            min_success_rate: 0.999,
            min_fix_redundancy: 2,
            fixed_residual_sigma: 4.0,
            max_residual_exclusions: 2,
            confirm_epochs: 1,
        }
    }
}

/// Wavelet multipath options (see `rtkwave-wavelet`).
///
/// Defaults: rbio3.5, τ = 64, 4 levels, periodization, level-dependent soft threshold, residuals of the fixed
/// solution. The paper's literal settings are `tau = 16, levels = 1, threshold = "universal-hard",
/// residuals = "float"`; measured against the truth (docs/VALIDATION.md) they raise the position error, while the
/// defaults keep it within 1 % of the Standard strategy where there is no multipath.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MultipathConfig {
    /// Strategy.
    pub method: MultipathMethod,
    /// Wavelet name in PyWavelets' spelling (`rbio3.5`, `bior3.5`, `db4`, ...).
    pub wavelet: String,
    /// Window length τ, epochs (≥ 4).
    pub tau: usize,
    /// Decomposition levels.
    pub levels: usize,
    /// Boundary mode (`periodization`, `symmetric`, `reflect`, `zero`, `constant`, `smooth`).
    pub boundary: String,
    /// Threshold rule (`universal-hard`, `universal-soft`).
    pub threshold: String,
    /// `paper` (window k−τ+1..k) or `causal` (window k−τ..k−1 and a one-step extrapolation).
    pub window: String,
    /// Which residuals feed the wavelet series:
    /// - `fixed` (default): the residuals of the **uncorrected** DD observables against the **fixed** solution of
    ///   each epoch; the estimate made at epoch k corrects epoch k+1 (held one step), and nothing is corrected
    ///   while the ambiguities are float. The residuals then carry multipath and noise but no ambiguity error.
    /// - `float`: the paper's literal §3 step: the float residuals of epoch k correct epoch k itself. Measured on
    ///   UPC and on the simulated S0/S1 (docs/VALIDATION.md): the low-frequency part of the estimate trades off
    ///   with the float ambiguities, which drift, and the truth error grows 1.5–14×.
    /// - `cmc`: phase as `fixed`; code from the DD code-minus-carrier series (no filter state in it, so it also
    ///   works while the ambiguities are float), minus its recent mean.
    pub residuals: String,
    /// Wavelet code weighting (in the spirit of Satirapod, Wang & Rizos' wavelet-based stochastic modelling):
    /// every code DD's float residual series goes through the same wavelet estimator, and the low-frequency
    /// part m̂ it keeps (persistent code multipath), beyond twice what white noise leaks through, inflates that
    /// DD's variance by τ·(m̂² − 4σ²_m̂)₊/r̄² at the next epoch: r̄ = (n − 3)/n is the mean redundancy of the n
    /// code DDs (the share of a one-satellite bias the residuals show), τ the window (an error correlated over
    /// the window averages down like one sample per window: equivalent white-noise variance σ²·2T/Δt,
    /// T = τΔt/2). Unlike a residual correction, which a least-squares fit cannot follow (the residual is
    /// orthogonal to the fitted model), the weight takes a biased code out of the float ambiguities before any
    /// fix. With it the engine requires `ambiguity.confirm_epochs` ≥ 3 (without, one S1 seed in ten had 2–3 wrong
    /// fixed epochs while the rover moved). Opt-in (default off: the confirmation costs 2 s of first fix and, on
    /// the UPC L1+L2 pair, 0.5 cm of 3D RMS): on S1 (10 seeds) the first fix goes from 392–467 s to 327–353 s,
    /// the baseline-length RMS error to ×0.53–0.62 of Standard's, no wrong fix; S0 unchanged.
    pub code_weighting: bool,
}

impl Default for MultipathConfig {
    fn default() -> Self {
        MultipathConfig {
            method: MultipathMethod::None,
            wavelet: "rbio3.5".into(),
            tau: 64,
            levels: 4,
            boundary: "periodization".into(),
            threshold: "level-dependent-soft".into(),
            window: "paper".into(),
            residuals: "fixed".into(),
            code_weighting: false,
        }
    }
}

/// All processing options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Rover dynamics.
    pub mode: Mode,
    /// Frequencies.
    pub freq: Freq,
    /// Elevation mask, deg.
    pub elev_mask_deg: f64,
    /// Measurement noise.
    pub noise: NoiseConfig,
    /// Ambiguity resolution.
    pub ambiguity: AmbiguityConfig,
    /// Multipath correction.
    pub multipath: MultipathConfig,
    /// Significance level of the Local Overall Model test.
    pub lom_alpha: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            mode: Mode::Kinematic,
            freq: Freq::L1,
            elev_mask_deg: 15.0,
            noise: NoiseConfig::default(),
            ambiguity: AmbiguityConfig::default(),
            multipath: MultipathConfig::default(),
            lom_alpha: 0.01,
        }
    }
}

/// Errors reading a configuration file.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read config: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The TOML is invalid or names an unknown option.
    #[error("{path}: invalid config: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// The TOML parser's message (with line and column).
        message: String,
    },
    /// A value is out of range.
    #[error("invalid option {name} = {value}: {why}")]
    Invalid {
        /// Option name.
        name: &'static str,
        /// Value given.
        value: String,
        /// What is allowed.
        why: &'static str,
    },
}

impl Config {
    /// Reads a TOML file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: path.into(), source })?;
        let cfg: Config =
            toml::from_str(&text).map_err(|e| ConfigError::Parse { path: path.into(), message: e.to_string() })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(0.0..90.0).contains(&self.elev_mask_deg) {
            return Err(ConfigError::Invalid {
                name: "elev_mask_deg",
                value: self.elev_mask_deg.to_string(),
                why: "must be in [0, 90) degrees",
            });
        }
        if !(self.ambiguity.ratio_threshold >= 1.0) {
            return Err(ConfigError::Invalid {
                name: "ambiguity.ratio_threshold",
                value: self.ambiguity.ratio_threshold.to_string(),
                why: "must be >= 1",
            });
        }
        let k = self.ambiguity.fixed_residual_sigma;
        if !(k.is_finite() && k >= 0.0) {
            return Err(ConfigError::Invalid {
                name: "ambiguity.fixed_residual_sigma",
                value: k.to_string(),
                why: "must be >= 0 (0 disables the fixed-solution residual test)",
            });
        }
        if self.multipath.tau < 4 {
            return Err(ConfigError::Invalid {
                name: "multipath.tau",
                value: self.multipath.tau.to_string(),
                why: "the window needs at least 4 epochs",
            });
        }
        if !matches!(self.multipath.residuals.as_str(), "fixed" | "float" | "cmc") {
            return Err(ConfigError::Invalid {
                name: "multipath.residuals",
                value: self.multipath.residuals.clone(),
                why: "must be fixed, float or cmc",
            });
        }
        if !(self.lom_alpha > 0.0 && self.lom_alpha < 0.5) {
            return Err(ConfigError::Invalid {
                name: "lom_alpha",
                value: self.lom_alpha.to_string(),
                why: "must be in (0, 0.5)",
            });
        }
        Ok(())
    }

    /// The options as (name, value) pairs, for the `.pos` header and the summary.
    pub fn echo(&self) -> Vec<(String, String)> {
        let mut v = vec![
            ("pos mode".to_string(), format!("{:?}", self.mode).to_lowercase()),
            (
                "freqs".to_string(),
                match self.freq {
                    Freq::L1 => "L1".into(),
                    Freq::L1l2 => "L1+L2".into(),
                },
            ),
            ("elev mask".to_string(), format!("{:.1} deg", self.elev_mask_deg)),
            (
                "noise".to_string(),
                format!(
                    "phase a={} b={} m, code a={} b={} m",
                    self.noise.phase_a_m, self.noise.phase_b_m, self.noise.code_a_m, self.noise.code_b_m
                ),
            ),
            (
                "amb res".to_string(),
                format!(
                    "lambda, ratio {}, {}",
                    self.ambiguity.ratio_threshold,
                    if self.ambiguity.fix_and_hold { "fix-and-hold" } else { "continuous" }
                ),
            ),
            ("multipath".to_string(), format!("{:?}", self.multipath.method).to_lowercase()),
        ];
        if self.multipath.method == MultipathMethod::Wavelet {
            let m = &self.multipath;
            v.push((
                "wavelet".to_string(),
                format!(
                    "{} tau={} levels={} boundary={} threshold={} window={} residuals={} code-weighting={}",
                    m.wavelet, m.tau, m.levels, m.boundary, m.threshold, m.window, m.residuals, m.code_weighting
                ),
            ));
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_overrides_and_rejects_typos() {
        let c: Config = toml::from_str("freq = \"l1l2\"\n[ambiguity]\nratio_threshold = 2.5\n").unwrap();
        assert_eq!(c.freq, Freq::L1l2);
        assert_eq!(c.ambiguity.ratio_threshold, 2.5);
        assert_eq!(c.elev_mask_deg, 15.0);
        assert!(toml::from_str::<Config>("elev_mask = 10\n").is_err());
        let bad = Config { elev_mask_deg: 95.0, ..Config::default() };
        assert!(bad.validate().is_err());
        let c: Config = toml::from_str("[ambiguity]\nmin_fix_redundancy = 3\nconfirm_epochs = 4\n").unwrap();
        assert_eq!((c.ambiguity.min_fix_redundancy, c.ambiguity.confirm_epochs), (3, 4));
        assert_eq!(c.ambiguity.fixed_residual_sigma, 4.0);
        let mut bad = Config::default();
        bad.ambiguity.fixed_residual_sigma = -1.0;
        assert!(bad.validate().is_err());
    }
}
