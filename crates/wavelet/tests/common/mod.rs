//! Shared by the wavelet crate's tests of the default configuration's fast paths.

#![allow(dead_code)]

use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, Mode, NoiseSigma, ThresholdKind, ThresholdRule, ThresholdScope,
    Wavelet,
};

/// The default configuration (rbio3.5, τ = 64, 4 levels, periodization, level-dependent MAD) with `kind`,
/// `estimator_mode` and `extrapolation`.
pub fn default_config(
    kind: ThresholdKind,
    estimator_mode: EstimatorMode,
    extrapolation: Extrapolation,
) -> EstimatorConfig {
    EstimatorConfig {
        window: 64,
        wavelet: Wavelet::new("rbio3.5").unwrap(),
        levels: 4,
        mode: Mode::Periodization,
        rule: ThresholdRule { kind, sigma: NoiseSigma::Mad, scope: ThresholdScope::LevelDependent },
        estimator_mode,
        extrapolation,
    }
}

/// xorshift64* in [0, 1): deterministic and platform independent.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}
