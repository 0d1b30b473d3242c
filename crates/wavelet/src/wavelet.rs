//! Filter banks under PyWavelets' names and coefficient layout.
//!
//! A [`Wavelet`] holds the four filters `dec_lo`, `dec_hi`, `rec_lo`, `rec_hi` exactly as `pywt.Wavelet(name)`
//! reports them (same length, same zero padding, same tap order), so coefficient arrays index identically.
//! Construction follows `pywt/_extensions/c/wavelets.c`:
//!
//! * orthogonal (`haar`, `dbN`, `symN`, `coifN`), from the tabulated `dec_lo = h̃` of length F:
//!   `rec_lo[i] = dec_lo[F−1−i]`, `rec_hi[i] = (−1)^i dec_lo[i]`, `dec_hi[i] = (−1)^(i+1) rec_lo[i]`
//!   (the quadrature-mirror relations, Daubechies, *Ten Lectures* eq. 5.1.34);
//! * biorthogonal `biorNr.Nd`, from `dec_lo` and `rec_lo`: `dec_hi[i] = (−1)^(i+1) rec_lo[i]`,
//!   `rec_hi[i] = (−1)^i dec_lo[i]` (Cohen–Daubechies–Feauveau 1992, eq. 3.4);
//! * `rbioNr.Nd`: the bior filters with analysis and synthesis swapped and every filter reversed.

use std::fmt;
use std::str::FromStr;

use crate::error::WaveletError;
use crate::tables::{SplinePair, COIF_DEC_LO, DB_DEC_LO, IRRATIONAL_BIOR, SPLINE_PAIRS, SYM_DEC_LO};

/// The wavelet family and its order parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Family {
    /// Haar (= `db1`).
    Haar,
    /// Daubechies extremal phase `dbN`: N vanishing moments, 2N taps.
    Daubechies(u32),
    /// Daubechies least asymmetric `symN`: N vanishing moments, 2N taps.
    Symlets(u32),
    /// Coiflets `coifN`: 2N wavelet vanishing moments, 2N − 1 vanishing scaling-function moments, 6N taps.
    Coiflets(u32),
    /// Biorthogonal `biorNr.Nd`: `nr` zeros at π of `rec_lo`, nominally `nd` of `dec_lo`.
    Biorthogonal {
        /// Reconstruction order.
        nr: u32,
        /// Decomposition order.
        nd: u32,
    },
    /// Reverse biorthogonal `rbioNr.Nd`: the bior pair with analysis and synthesis swapped.
    ReverseBiorthogonal {
        /// Reconstruction order of the underlying bior pair.
        nr: u32,
        /// Decomposition order of the underlying bior pair.
        nd: u32,
    },
    /// A user-supplied filter bank.
    Custom,
}

/// A two-channel FIR filter bank in PyWavelets' layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Wavelet {
    name: String,
    family: Family,
    orthogonal: bool,
    dec_lo: Vec<f64>,
    dec_hi: Vec<f64>,
    rec_lo: Vec<f64>,
    rec_hi: Vec<f64>,
}

/// Every built-in name accepted by [`Wavelet::new`].
pub const WAVELET_NAMES: [&str; 55] = [
    "haar", "db1", "db2", "db3", "db4", "db5", "db6", "db7", "db8", "db9", "db10", "sym2", "sym3", "sym4", "sym5",
    "sym6", "sym7", "sym8", "sym9", "sym10", "coif1", "coif2", "coif3", "coif4", "coif5", "bior1.1", "bior1.3",
    "bior1.5", "bior2.2", "bior2.4", "bior2.6", "bior2.8", "bior3.1", "bior3.3", "bior3.5", "bior3.7", "bior3.9",
    "bior4.4", "bior5.5", "bior6.8", "rbio1.1", "rbio1.3", "rbio1.5", "rbio2.2", "rbio2.4", "rbio2.6", "rbio2.8",
    "rbio3.1", "rbio3.3", "rbio3.5", "rbio3.7", "rbio3.9", "rbio4.4", "rbio5.5", "rbio6.8",
];

/// Iterator over every built-in wavelet name.
pub fn wavelet_names() -> impl Iterator<Item = &'static str> {
    WAVELET_NAMES.iter().copied()
}

fn alternate(x: &[f64], odd_negative: bool) -> Vec<f64> {
    x.iter().enumerate().map(|(i, &v)| if (i % 2 == 1) == odd_negative { -v } else { v }).collect()
}

impl Wavelet {
    /// The built-in filter bank of that PyWavelets name (`"db4"`, `"bior3.5"`, `"rbio3.5"`, …).
    pub fn new(name: &str) -> Result<Self, WaveletError> {
        let unknown = || WaveletError::UnknownWavelet { name: name.to_string() };
        let lname = name.trim().to_ascii_lowercase();
        let order = |prefix: &str| -> Option<u32> { lname.strip_prefix(prefix).and_then(|s| s.parse::<u32>().ok()) };
        if lname == "haar" {
            return Ok(Self::orthogonal("haar".into(), Family::Haar, &[std::f64::consts::FRAC_1_SQRT_2; 2]));
        }
        if let Some(n) = order("db") {
            return match n {
                1 => Ok(Self::orthogonal(lname, Family::Daubechies(1), &[std::f64::consts::FRAC_1_SQRT_2; 2])),
                2..=10 => Ok(Self::orthogonal(lname, Family::Daubechies(n), DB_DEC_LO[n as usize - 2])),
                _ => Err(unknown()),
            };
        }
        if let Some(n) = order("sym") {
            return match n {
                2..=10 => Ok(Self::orthogonal(lname, Family::Symlets(n), SYM_DEC_LO[n as usize - 2])),
                _ => Err(unknown()),
            };
        }
        if let Some(n) = order("coif") {
            return match n {
                1..=5 => Ok(Self::orthogonal(lname, Family::Coiflets(n), COIF_DEC_LO[n as usize - 1])),
                _ => Err(unknown()),
            };
        }
        let (reverse, rest) = if let Some(r) = lname.strip_prefix("bior") {
            (false, r)
        } else if let Some(r) = lname.strip_prefix("rbio") {
            (true, r)
        } else {
            return Err(unknown());
        };
        let (a, b) = rest.split_once('.').ok_or_else(unknown)?;
        let (nr, nd) = (a.parse::<u32>().map_err(|_| unknown())?, b.parse::<u32>().map_err(|_| unknown())?);
        let (dec_lo, rec_lo) = if let Some(p) = spline_pair(nr, nd) {
            (p.dec_lo.to_f64(), p.rec_lo.to_f64())
        } else if let Some((_, _, d, r)) = IRRATIONAL_BIOR.iter().find(|(a, b, _, _)| *a == nr && *b == nd) {
            (d.to_vec(), r.to_vec())
        } else {
            return Err(unknown());
        };
        let dec_hi = alternate(&rec_lo, false);
        let rec_hi = alternate(&dec_lo, true);
        let bior = Wavelet {
            name: lname.clone(),
            family: Family::Biorthogonal { nr, nd },
            orthogonal: false,
            dec_lo,
            dec_hi,
            rec_lo,
            rec_hi,
        };
        if !reverse {
            return Ok(bior);
        }
        let rev = |v: &[f64]| v.iter().rev().copied().collect::<Vec<f64>>();
        Ok(Wavelet {
            name: lname,
            family: Family::ReverseBiorthogonal { nr, nd },
            orthogonal: false,
            dec_lo: rev(&bior.rec_lo),
            dec_hi: rev(&bior.rec_hi),
            rec_lo: rev(&bior.dec_lo),
            rec_hi: rev(&bior.dec_hi),
        })
    }

    fn orthogonal(name: String, family: Family, dec_lo: &[f64]) -> Self {
        let rec_lo: Vec<f64> = dec_lo.iter().rev().copied().collect();
        Wavelet {
            name,
            family,
            orthogonal: true,
            dec_hi: alternate(&rec_lo, false),
            rec_hi: alternate(dec_lo, true),
            dec_lo: dec_lo.to_vec(),
            rec_lo,
        }
    }

    /// A user-supplied biorthogonal quartet in PyWavelets' layout (all four of one even length ≥ 2, finite).
    ///
    /// Perfect reconstruction is the caller's responsibility; [`Wavelet::perfect_reconstruction_error`] measures it.
    pub fn from_filters(
        name: &str,
        dec_lo: Vec<f64>,
        dec_hi: Vec<f64>,
        rec_lo: Vec<f64>,
        rec_hi: Vec<f64>,
    ) -> Result<Self, WaveletError> {
        let bad = |reason: String| WaveletError::InvalidFilterBank { name: name.to_string(), reason };
        let f = dec_lo.len();
        if f < 2 || f & 1 == 1 {
            return Err(bad(format!("filter length {f} must be even and at least 2")));
        }
        for (label, v) in [("dec_hi", &dec_hi), ("rec_lo", &rec_lo), ("rec_hi", &rec_hi)] {
            if v.len() != f {
                return Err(bad(format!("{label} has {} taps, dec_lo has {f}", v.len())));
            }
        }
        for (label, v) in [("dec_lo", &dec_lo), ("dec_hi", &dec_hi), ("rec_lo", &rec_lo), ("rec_hi", &rec_hi)] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(bad(format!("{label}[{i}] = {} is not finite", v[i])));
            }
        }
        let orthogonal = dec_lo.iter().rev().zip(&rec_lo).all(|(a, b)| a == b)
            && (0..f).all(|i| (f64::powi(-1.0, i as i32) * dec_lo[i] - rec_hi[i]).abs() == 0.0);
        Ok(Wavelet { name: name.to_string(), family: Family::Custom, orthogonal, dec_lo, dec_hi, rec_lo, rec_hi })
    }

    /// PyWavelets name (lower case).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Family and orders.
    pub fn family(&self) -> Family {
        self.family
    }
    /// True for orthonormal filter banks (`rec_lo` is `dec_lo` reversed).
    pub fn is_orthogonal(&self) -> bool {
        self.orthogonal
    }
    /// Filter length F (all four filters have it, zero padding included).
    pub fn filter_len(&self) -> usize {
        self.dec_lo.len()
    }
    /// Decomposition lowpass filter (convolution taps).
    pub fn dec_lo(&self) -> &[f64] {
        &self.dec_lo
    }
    /// Decomposition highpass filter.
    pub fn dec_hi(&self) -> &[f64] {
        &self.dec_hi
    }
    /// Reconstruction lowpass filter.
    pub fn rec_lo(&self) -> &[f64] {
        &self.rec_lo
    }
    /// Reconstruction highpass filter.
    pub fn rec_hi(&self) -> &[f64] {
        &self.rec_hi
    }

    /// Largest deviation from the two-channel perfect-reconstruction conditions
    /// `G0(z) H̃0(z) + G1(z) H̃1(z) = 2 z^−(F−1)` and `G0(z) H̃0(−z) + G1(z) H̃1(−z) = 0`
    /// (Vetterli & Kovačević, *Wavelets and Subband Coding*, eq. 3.2.21), with the delay F − 1 that the
    /// periodisation offsets of [`crate::dwt`] assume.
    pub fn perfect_reconstruction_error(&self) -> f64 {
        let f = self.filter_len();
        let mut worst: f64 = 0.0;
        for n in 0..(2 * f - 1) {
            let (mut dist, mut alias) = (0.0, 0.0);
            for i in 0..f {
                if n >= i && n - i < f {
                    let j = n - i;
                    let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
                    dist += self.rec_lo[i] * self.dec_lo[j] + self.rec_hi[i] * self.dec_hi[j];
                    alias += sign * (self.rec_lo[i] * self.dec_lo[j] + self.rec_hi[i] * self.dec_hi[j]);
                }
            }
            let target = if n == f - 1 { 2.0 } else { 0.0 };
            worst = worst.max((dist - target).abs()).max(alias.abs());
        }
        worst
    }
}

/// Exact rational filters of the CDF spline pair `biorNr.Nd`, if it is one of the twelve spline pairs.
pub fn spline_pair(nr: u32, nd: u32) -> Option<&'static SplinePair> {
    SPLINE_PAIRS.iter().find(|p| p.nr == nr && p.nd == nd)
}

impl FromStr for Wavelet {
    type Err = WaveletError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Wavelet::new(s)
    }
}

impl fmt::Display for Wavelet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Number of leading vanishing moments Σ_k (−1)^k u_k^p h_k = 0 (zeros of H at π), relative tolerance `tol`.
    fn zeros_at_pi(h: &[f64], tol: f64) -> usize {
        let c = (h.len() as f64 - 1.0) / 2.0;
        let scale = c.max(1.0);
        let mut p = 0;
        loop {
            let (mut s, mut mag) = (0.0, 0.0);
            for (k, &v) in h.iter().enumerate() {
                let u = (k as f64 - c) / scale;
                let t = if k % 2 == 0 { v } else { -v } * u.powi(p as i32);
                s += t;
                mag += t.abs();
            }
            if s.abs() > tol * mag || p > 40 {
                return p;
            }
            p += 1;
        }
    }

    #[test]
    fn every_name_constructs_and_satisfies_perfect_reconstruction() {
        for name in wavelet_names() {
            let w = Wavelet::new(name).unwrap();
            assert_eq!(w.name(), name);
            // Taps are correctly rounded doubles: the PR identities hold to a few ulp.
            assert!(w.perfect_reconstruction_error() < 1e-15, "{name}: {}", w.perfect_reconstruction_error());
        }
        assert_eq!(wavelet_names().count(), 55);
    }

    #[test]
    fn orthogonal_families_are_orthonormal_with_right_vanishing_moments() {
        for name in wavelet_names() {
            let w = Wavelet::new(name).unwrap();
            let (expected_vm, expected_len) = match w.family() {
                Family::Haar => (1, 2),
                Family::Daubechies(n) | Family::Symlets(n) => (n as usize, 2 * n as usize),
                Family::Coiflets(n) => (2 * n as usize, 6 * n as usize),
                _ => continue,
            };
            assert!(w.is_orthogonal());
            let h = w.rec_lo();
            assert_eq!(h.len(), expected_len, "{name}");
            // Σ h[k] h[k+2m] = δ(m): orthonormality of the integer translates (Ten Lectures eq. 5.1.39).
            for m in 0..h.len() / 2 {
                let s: f64 = (0..h.len() - 2 * m).map(|k| h[k] * h[k + 2 * m]).sum();
                let target = if m == 0 { 1.0 } else { 0.0 };
                assert!((s - target).abs() < 1e-15, "{name} m={m}: {s}");
            }
            let sum: f64 = h.iter().sum();
            assert!((sum - std::f64::consts::SQRT_2).abs() < 1e-15, "{name}: Σh = {sum}");
            // Exactly `expected_vm` vanishing wavelet moments: zeros of H at π. Tolerance: relative 1e-11, what
            // 17-digit taps support for moments up to order 9; the first non-vanishing moment is O(1) relative.
            assert_eq!(zeros_at_pi(h, 1e-11), expected_vm, "{name}");
        }
    }

    #[test]
    fn coiflet_scaling_functions_have_vanishing_moments() {
        // Ten Lectures §8.2: Σ_k (k − c)^p h_k = 0 for p = 1 .. 2N−1, for an integer shift c.
        for n in 1..=5u32 {
            let w = Wavelet::new(&format!("coif{n}")).unwrap();
            let h = w.rec_lo();
            let s0: f64 = h.iter().sum();
            let c: f64 = h.iter().enumerate().map(|(k, v)| k as f64 * v).sum::<f64>() / s0;
            assert!((c - c.round()).abs() < 1e-12, "coif{n}: centre {c} not an integer");
            let c = c.round();
            let scale = h.len() as f64 / 2.0;
            for p in 1..(2 * n) {
                let (mut s, mut mag) = (0.0, 0.0);
                for (k, &v) in h.iter().enumerate() {
                    let t = v * ((k as f64 - c) / scale).powi(p as i32);
                    s += t;
                    mag += t.abs();
                }
                assert!(s.abs() < 1e-11 * mag, "coif{n} moment {p}: {s}");
            }
        }
    }

    #[test]
    fn spline_pairs_are_exactly_biorthogonal() {
        // Integer form of the halfband condition on P = rec_lo * dec_lo (CDF 1992 eq. 3.4):
        // Σ_i r_i d_(n−i) = 2^(pd+pr−1) δ(n, F−1) for every odd n.
        for p in SPLINE_PAIRS.iter() {
            let (d, r) = (p.dec_lo.numerators, p.rec_lo.numerators);
            assert_eq!(d.len(), r.len());
            let f = d.len();
            let half = 1i64 << (p.dec_lo.log2_denominator + p.rec_lo.log2_denominator - 1);
            for n in (1..2 * f - 1).step_by(2) {
                let s: i64 = (0..f).filter(|&i| n >= i && n - i < f).map(|i| r[i] * d[n - i]).sum();
                assert_eq!(s, if n == f - 1 { half } else { 0 }, "bior{}.{} n={n}", p.nr, p.nd);
            }
            // Exact zeros at π: Σ (−1)^k k^q num_k = 0 for q < order, and not for q = order.
            let exact_zeros = |num: &[i64]| -> u32 {
                let mut q = 0;
                loop {
                    let s: i128 = num
                        .iter()
                        .enumerate()
                        .map(|(k, &v)| (if k % 2 == 0 { 1 } else { -1 }) * (k as i128).pow(q) * v as i128)
                        .sum();
                    if s != 0 {
                        return q;
                    }
                    q += 1;
                }
            };
            assert_eq!(exact_zeros(r), p.nr, "bior{}.{} rec_lo", p.nr, p.nd);
            assert_eq!(exact_zeros(d), p.nd, "bior{}.{} dec_lo", p.nr, p.nd);
            // B-spline side: binomial coefficients.
            let nz: Vec<i64> = r.iter().copied().filter(|&v| v != 0).collect();
            let binom: Vec<i64> =
                (0..=p.nr as i64).map(|k| (1..=k).fold(1i64, |acc, i| acc * (p.nr as i64 - i + 1) / i)).collect();
            assert_eq!(nz, binom);
        }
    }

    #[test]
    fn irrational_bior_pairs_zeros_at_pi() {
        // PyWavelets' bior4.4 is CDF 9/7 (4/4 zeros); its bior5.5 has dec_lo 4 / rec_lo 6 (METHOD-NOTES §1.2),
        // bior6.8 dec_lo 8 / rec_lo 6.
        for (name, dec, rec) in [("bior4.4", 4, 4), ("bior5.5", 4, 6), ("bior6.8", 8, 6)] {
            let w = Wavelet::new(name).unwrap();
            assert_eq!(zeros_at_pi(w.dec_lo(), 1e-11), dec, "{name} dec_lo");
            assert_eq!(zeros_at_pi(w.rec_lo(), 1e-11), rec, "{name} rec_lo");
        }
    }

    #[test]
    fn bior35_and_rbio35_match_pywavelets_layout() {
        // METHOD-NOTES §1.3, printed from PyWavelets 1.9.0.
        let w = Wavelet::new("bior3.5").unwrap();
        let dec_lo = [
            -0.013810679320049757,
            0.04143203796014927,
            0.052480581416189075,
            -0.26792717880896527,
            -0.07181553246425873,
            0.966747552403483,
            0.966747552403483,
            -0.07181553246425873,
            -0.26792717880896527,
            0.052480581416189075,
            0.04143203796014927,
            -0.013810679320049757,
        ];
        let a = 0.1767766952966369;
        let b = 0.5303300858899106;
        let z = 0.0;
        assert_eq!(w.dec_lo(), dec_lo);
        assert_eq!(w.dec_hi(), [z, z, z, z, -a, b, -b, a, z, z, z, z]);
        assert_eq!(w.rec_lo(), [z, z, z, z, a, b, b, a, z, z, z, z]);
        let rec_hi: Vec<f64> = dec_lo.iter().enumerate().map(|(i, v)| if i % 2 == 1 { -v } else { *v }).collect();
        assert_eq!(w.rec_hi(), rec_hi);
        let r = Wavelet::new("rbio3.5").unwrap();
        assert_eq!(r.dec_lo(), w.rec_lo());
        assert_eq!(r.rec_lo(), w.dec_lo());
        assert_eq!(r.rec_hi(), [z, z, z, z, a, -b, b, -a, z, z, z, z]);
        assert_eq!(r.dec_hi()[0], 0.013810679320049757);
        assert_eq!(r.dec_hi()[5], 0.966747552403483);
        // db2 as printed by modern pywt.Wavelet('db2') (60-digit table): dec_hi and rec_hi.
        let d = Wavelet::new("db2").unwrap();
        assert_eq!(d.dec_hi(), [-0.48296291314453416, 0.8365163037378079, -0.2241438680420134, -0.12940952255126037]);
        assert_eq!(d.rec_hi(), [-0.12940952255126037, -0.2241438680420134, 0.8365163037378079, -0.48296291314453416]);
        // Closed form of db2 (Ten Lectures eq. 6.1.12): rec_lo = [1+√3, 3+√3, 3−√3, 1−√3] / (4√2).
        let (s3, q) = (3f64.sqrt(), 4.0 * std::f64::consts::SQRT_2);
        for (a, b) in d.rec_lo().iter().zip([(1.0 + s3) / q, (3.0 + s3) / q, (3.0 - s3) / q, (1.0 - s3) / q]) {
            assert!((a - b).abs() < 4e-16, "{a} vs {b}: closed form evaluated in f64 carries a few ulp");
        }
    }

    #[test]
    fn unknown_names_and_bad_custom_filters_are_errors() {
        for bad in ["db0", "db11", "sym1", "coif6", "bior2.3", "rbio7.7", "bior3", "mexh", ""] {
            assert!(matches!(Wavelet::new(bad), Err(WaveletError::UnknownWavelet { .. })), "{bad}");
        }
        let e = Wavelet::from_filters("x", vec![1.0; 3], vec![1.0; 3], vec![1.0; 3], vec![1.0; 3]);
        assert!(matches!(e, Err(WaveletError::InvalidFilterBank { .. })));
        let e = Wavelet::from_filters("x", vec![1.0, f64::NAN], vec![1.0; 2], vec![1.0; 2], vec![1.0; 2]);
        assert!(matches!(e, Err(WaveletError::InvalidFilterBank { .. })));
        let h = Wavelet::new("db3").unwrap();
        let c = Wavelet::from_filters("mine", h.dec_lo.clone(), h.dec_hi.clone(), h.rec_lo.clone(), h.rec_hi.clone())
            .unwrap();
        assert!(c.is_orthogonal());
        assert_eq!(c.perfect_reconstruction_error(), h.perfect_reconstruction_error());
    }
}
