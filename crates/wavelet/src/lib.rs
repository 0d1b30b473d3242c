//! # rtkwave-wavelet
//!
//! Discrete wavelet transforms for plain `f64` series, with PyWavelets' names, coefficient layout, lengths and
//! values, and a sliding-window wavelet denoiser. No GNSS dependency: usable by anyone who needs a DWT in Rust.
//!
//! * [`wavelet`]: the filter banks — `haar`, `db1`–`db10`, `sym2`–`sym10`, `coif1`–`coif5`, `bior`/`rbio`
//!   1.1 1.3 1.5 2.2 2.4 2.6 2.8 3.1 3.3 3.5 3.7 3.9 4.4 5.5 6.8 (spline pairs exact, from [`tables`]).
//! * [`mode`]: boundary extensions `zero`, `constant`, `symmetric` (half-point), `reflect` (whole-point),
//!   `periodic`, `smooth`, `periodization`.
//! * [`dwt`]: one analysis / synthesis step (`pywt.dwt` / `pywt.idwt`), allocation-free `_into` forms.
//! * [`multilevel`]: the Mallat pyramid — [`Dwt`] plan (no allocation per transform), [`wavedec`], [`waverec`].
//! * `circular_dwt` (private): the periodised DWT of a sliding window kept per phase, recomputing only the
//!   coefficients new samples reach (the estimator's fast path under periodisation).
//! * `rank1_dwt` (private): the same by rank-1 updates of the circular undecimated transform, exact to
//!   rounding (the estimator's default fast path under periodisation when `2^L` divides the window).
//! * `default_form` (private): the rank-1 path's thresholds and newest-sample form specialised to the default
//!   configuration (fixed read indices and band lengths; the generic path's bits).
//! * `pivot_median` (private): `median(|d|)` by counting around the previous median, then a short scan.
//! * `lambda_bound` (private): when a threshold zeroes every coefficient the estimate reads whatever its exact
//!   value — a lower bound on λ from one counting pass instead of the median.
//! * [`series_bank`]: [`SeriesBank`], the estimators of many series of the default configuration as a
//!   structure of arrays, eight series per vector operation (the same estimates bit for bit); `lanes`
//!   (private): the eight-lane values and operations it runs on; `median_network` (private): the medians of
//!   its bands by comparator networks.
//! * [`point_synthesis`]: one output sample of the inverse as a sparse linear form of the coefficients.
//! * `running_mad` (private): the MAD medians of a sliding window's detail bands, kept incrementally.
//! * [`sliding_dwt`]: the multi-level DWT of a sliding window, reading the edge-independent coefficients
//!   from undecimated streams and computing only those near the window's edges.
//! * [`threshold`]: hard / soft shrinkage, MAD noise estimate, universal threshold, level-dependent rule.
//! * [`denoise`]: one-shot denoising and the newest-sample projection weights.
//! * [`swt`]: stationary (à trous) transform and inverse (`pywt.swt` / `pywt.iswt`).
//! * [`estimator`]: [`SlidingEstimator`], the windowed multipath estimator of de Souza, Monico & Pagamisse
//!   (2009) in its paper and causal forms.
//!
//! See `docs/wavelet.md` for the τ = 4 degeneracy and the effect of the boundary mode, with this crate's numbers.
//!
//! ```
//! use rtkwave_wavelet::{wavedec, waverec, Mode, Wavelet};
//! let w = Wavelet::new("bior3.5")?;
//! let x: Vec<f64> = (0..64).map(|i| (i as f64 / 5.0).sin()).collect();
//! let c = wavedec(&x, &w, Mode::Periodization, 2)?;
//! assert_eq!(c.iter().map(Vec::len).collect::<Vec<_>>(), [16, 16, 32]);
//! let r = waverec(&c, &w, Mode::Periodization)?;
//! assert!(r.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-12));
//! # Ok::<(), rtkwave_wavelet::WaveletError>(())
//! ```

mod circular_dwt;
mod default_form;
pub mod denoise;
pub mod dwt;
pub mod error;
pub mod estimator;
mod lambda_bound;
mod lanes;
mod median_network;
pub mod mode;
pub mod multilevel;
mod pivot_median;
pub mod point_synthesis;
mod rank1_dwt;
mod running_mad;
pub mod series_bank;
pub mod sliding_dwt;
pub mod swt;
pub mod tables;
pub mod threshold;
pub mod wavelet;

pub use denoise::{denoise, newest_sample_weights};
pub use dwt::{dwt, dwt_into, dwt_len, dwt_max_level, idwt, idwt_into, idwt_len};
pub use error::WaveletError;
pub use estimator::{EstimatorConfig, EstimatorMode, Extrapolation, FastPath, SlidingEstimator, MIN_WINDOW};
pub use mode::Mode;
pub use multilevel::{wavedec, waverec, Dwt};
pub use point_synthesis::PointSynthesis;
pub use series_bank::SeriesBank;
pub use sliding_dwt::SlidingDwt;
pub use swt::{iswt, swt, swt_max_level, SwtLevel};
pub use threshold::{
    hard_threshold, mad_sigma, median_abs, shrink_value, soft_threshold, threshold, universal_threshold, NoiseSigma,
    ShrinkSummary, ThresholdKind, ThresholdRule, ThresholdScope,
};
pub use wavelet::{spline_pair, wavelet_names, Family, Wavelet, WAVELET_NAMES};
