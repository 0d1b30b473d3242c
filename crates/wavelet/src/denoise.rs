//! One-shot wavelet denoising of a whole signal: decompose, shrink, reconstruct.

use crate::error::WaveletError;
use crate::mode::Mode;
use crate::multilevel::Dwt;
use crate::threshold::{highpass_gains, shrink, ShrinkSummary, ThresholdRule};
use crate::wavelet::Wavelet;

/// Denoise `x`: `levels`-level DWT, `rule` applied to the details, inverse DWT (Donoho & Johnstone 1994).
/// Returns the reconstruction (same length as `x`) and what the finest-level threshold did.
pub fn denoise(
    x: &[f64],
    wavelet: &Wavelet,
    mode: Mode,
    levels: usize,
    rule: &ThresholdRule,
) -> Result<(Vec<f64>, ShrinkSummary), WaveletError> {
    rule.validate()?;
    let mut plan = Dwt::new(wavelet.clone(), mode, x.len(), levels)?;
    let gains = highpass_gains(wavelet.dec_lo(), wavelet.dec_hi(), levels);
    let mut scratch =
        vec![0.0; (1..=plan.levels()).filter_map(|l| plan.detail(l)).map(<[f64]>::len).max().unwrap_or(0)];
    plan.forward(x)?;
    let summary = shrink(&mut plan, rule, &gains, &mut scratch);
    let mut out = vec![0.0; x.len()];
    plan.inverse(&mut out)?;
    Ok((out, summary))
}

/// The weights `w` with `estimate[n−1] = Σ_i w_i x_i` when every finest detail is zeroed: the newest-sample row
/// of the linear projection "drop the finest details" (METHOD-NOTES §1.4, table "boundary handling"). With the
/// universal threshold this is what the estimator computes whenever λ exceeds every finest coefficient — always
/// so at τ = 4 under periodisation.
pub fn newest_sample_weights(
    wavelet: &Wavelet,
    mode: Mode,
    window: usize,
    levels: usize,
) -> Result<Vec<f64>, WaveletError> {
    let mut plan = Dwt::new(wavelet.clone(), mode, window, levels)?;
    let mut e = vec![0.0; window];
    let mut out = vec![0.0; window];
    let mut weights = vec![0.0; window];
    for i in 0..window {
        e.fill(0.0);
        e[i] = 1.0;
        plan.forward(&e)?;
        if let Some(d) = plan.detail_mut(1) {
            d.fill(0.0);
        }
        plan.inverse(&mut out)?;
        weights[i] = out[window - 1];
    }
    Ok(weights)
}
