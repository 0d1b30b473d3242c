//! Signal-extension (boundary) modes, with PyWavelets' names and semantics.
//!
//! PyWavelets documents the modes in `pywt.Modes`; the extension rules below are those of its C routine
//! `downsampling_convolution` (`pywt/_extensions/c/convolution.template.c`), including filters longer than
//! the signal, where the extension keeps bouncing (symmetric, reflect) or wrapping (periodic).

use std::fmt;
use std::str::FromStr;

use crate::error::WaveletError;

/// How a finite signal `x[0..n]` is continued beyond its ends before filtering.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Zero padding: `… 0 0 | x0 … x(n−1) | 0 0 …` (MATLAB `zpd`).
    Zero,
    /// Constant padding with the edge values: `… x0 x0 | x0 … x(n−1) | x(n−1) x(n−1) …` (MATLAB `sp0`).
    Constant,
    /// Half-point symmetric: `… x1 x0 | x0 x1 … x(n−1) | x(n−1) x(n−2) …`, period 2n (MATLAB `sym`, the
    /// PyWavelets and MATLAB default).
    Symmetric,
    /// Whole-point symmetric: `… x2 x1 | x0 x1 … x(n−1) | x(n−2) x(n−3) …`, period 2n − 2 (MATLAB `symw`).
    Reflect,
    /// Periodic continuation with period n, but with the redundant output length of the padded modes
    /// (MATLAB `ppd`).
    Periodic,
    /// First-order extrapolation from the two edge samples: `x(−k) = x0 + k (x0 − x1)` (MATLAB `sp1`).
    Smooth,
    /// Periodisation: the critically sampled periodic transform, `ceil(n/2)` coefficients per band; an odd-length
    /// signal is first extended by a copy of its last sample (MATLAB `per`).
    Periodization,
}

impl Mode {
    /// All modes, in PyWavelets' `Modes.modes` order (without the antisymmetric variants).
    pub const ALL: [Mode; 7] =
        [Mode::Zero, Mode::Constant, Mode::Symmetric, Mode::Periodic, Mode::Smooth, Mode::Periodization, Mode::Reflect];

    /// PyWavelets' name of the mode.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Zero => "zero",
            Mode::Constant => "constant",
            Mode::Symmetric => "symmetric",
            Mode::Reflect => "reflect",
            Mode::Periodic => "periodic",
            Mode::Smooth => "smooth",
            Mode::Periodization => "periodization",
        }
    }

    /// Value of the extended signal at any integer index (non-periodisation modes).
    ///
    /// `x` must be non-empty (callers check). For one-sample signals `reflect` and `smooth` fall back to
    /// `constant` (PyWavelets does the same for `smooth`; its `reflect` has no defined result for n = 1).
    #[inline]
    pub(crate) fn extended(self, x: &[f64], i: isize) -> f64 {
        let n = x.len() as isize;
        if (0..n).contains(&i) {
            return x[i as usize];
        }
        match self {
            Mode::Zero => 0.0,
            Mode::Constant | Mode::Periodization => {
                if i < 0 {
                    x[0]
                } else {
                    x[(n - 1) as usize]
                }
            }
            Mode::Symmetric => {
                let p = 2 * n;
                let m = i.rem_euclid(p);
                x[if m < n { m } else { p - 1 - m } as usize]
            }
            Mode::Reflect => {
                if n == 1 {
                    return x[0];
                }
                let p = 2 * n - 2;
                let m = i.rem_euclid(p);
                x[if m < n { m } else { p - m } as usize]
            }
            Mode::Periodic => x[i.rem_euclid(n) as usize],
            Mode::Smooth => {
                if n < 2 {
                    return x[0];
                }
                if i < 0 {
                    let k = (-i) as f64;
                    x[0] + k * (x[0] - x[1])
                } else {
                    let k = (i - (n - 1)) as f64;
                    let last = x[(n - 1) as usize];
                    last + k * (last - x[(n - 2) as usize])
                }
            }
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Mode {
    type Err = WaveletError;

    /// Accepts PyWavelets' names and MATLAB's `dwtmode` short names.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "zero" | "zeros" | "zpd" => Mode::Zero,
            "constant" | "sp0" => Mode::Constant,
            "symmetric" | "sym" | "symh" => Mode::Symmetric,
            "reflect" | "symw" => Mode::Reflect,
            "periodic" | "ppd" => Mode::Periodic,
            "smooth" | "sp1" => Mode::Smooth,
            "periodization" | "per" => Mode::Periodization,
            _ => return Err(WaveletError::UnknownMode { name: s.to_string() }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const X: [f64; 4] = [1.0, 2.0, 4.0, 8.0];

    fn ext(mode: Mode, range: std::ops::Range<isize>) -> Vec<f64> {
        range.map(|i| mode.extended(&X, i)).collect()
    }

    #[test]
    fn extensions_match_pywavelets_definitions() {
        // pywt.Modes docstring: symmetric "x2 x1 | x1 x2 ... xn | xn xn-1", reflect "x3 x2 | x1 x2 ... xn | xn-1 xn-2".
        assert_eq!(ext(Mode::Symmetric, -5..9), [8., 8., 4., 2., 1., 1., 2., 4., 8., 8., 4., 2., 1., 1.]);
        assert_eq!(ext(Mode::Reflect, -5..9), [2., 4., 8., 4., 2., 1., 2., 4., 8., 4., 2., 1., 2., 4.]);
        assert_eq!(ext(Mode::Periodic, -5..7), [8., 1., 2., 4., 8., 1., 2., 4., 8., 1., 2., 4.]);
        assert_eq!(ext(Mode::Zero, -2..6), [0., 0., 1., 2., 4., 8., 0., 0.]);
        assert_eq!(ext(Mode::Constant, -2..6), [1., 1., 1., 2., 4., 8., 8., 8.]);
        // smooth: slope 1 at the left edge, slope 4 at the right edge.
        assert_eq!(ext(Mode::Smooth, -2..7), [-1., 0., 1., 2., 4., 8., 12., 16., 20.]);
    }

    #[test]
    fn names_round_trip_and_aliases() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>(), Ok(m));
        }
        assert_eq!("per".parse::<Mode>(), Ok(Mode::Periodization));
        assert_eq!("sym".parse::<Mode>(), Ok(Mode::Symmetric));
        assert!(matches!("mirror".parse::<Mode>(), Err(WaveletError::UnknownMode { .. })));
    }
}
