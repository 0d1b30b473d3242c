//! Eight `f64` lanes, one per series of a [`crate::SeriesBank`] chunk, and the lane-wise operations the bank
//! runs on them (structure of arrays: the same arithmetic for eight series per instruction).
//!
//! Every operation is written lane by lane in plain Rust (no intrinsics), so it is the same IEEE 754
//! operation on every lane whatever the build: the bank compiles its work loop once for AVX-512 (one register
//! per [`Lanes`]), once for AVX2 (two) and once for the baseline (four SSE2 registers), chosen at run time, and
//! the three give the same bits (no fused multiply-add is formed: Rust does not contract `a * b + c`).
//! [`Lanes::min`] and [`Lanes::max`] are `vminpd`/`vmaxpd` (`if a < b { a } else { b }`): exact order statistics of
//! values that are not NaN (the bank checks for non-finite values and takes those lanes' medians apart).

/// An empty statement the compiler must keep in place: in a loop over a band's positions, it keeps LLVM's
/// loop vectoriser from widening the loop across positions (which turns each lane-wise operation into
/// strided gathers), so that the lane-wise operations of the body become one vector operation each. No
/// instruction is emitted.
#[inline(always)]
pub(crate) fn keep_lanes_together() {
    #[cfg(any(target_arch = "x86_64", target_arch = "aarch64"))]
    // SAFETY: an empty assembly statement: no instruction, no register, memory or flag touched.
    unsafe {
        std::arch::asm!("", options(nomem, nostack, preserves_flags));
    }
}

/// The build a lane-wise operation is compiled for ([`Lanes::min_in`], [`Lanes::max_in`]).
pub(crate) const BASELINE: u8 = 0;
/// AVX2 (two 4-lane registers per [`Lanes`]).
pub(crate) const AVX2: u8 = 1;
/// AVX-512 (one 8-lane register).
pub(crate) const AVX512: u8 = 2;

/// Lanes per [`Lanes`] (a chunk of the bank).
pub(crate) const W: usize = 8;

/// Eight `f64` lanes (64-byte aligned: one AVX-512 register).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Lanes(pub(crate) [f64; W]);

/// A lane mask: all ones where selected, 0 elsewhere (for [`Lanes::select`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(64))]
pub(crate) struct Mask(pub(crate) [u64; W]);

impl Mask {
    /// The lanes whose bit is set in `bits` (bit l: lane l).
    #[inline(always)]
    pub(crate) fn from_bits(bits: u32) -> Self {
        let mut m = [0u64; W];
        for (l, m) in m.iter_mut().enumerate() {
            *m = ((bits >> l) & 1) as u64;
            *m = m.wrapping_neg();
        }
        Mask(m)
    }
}

#[allow(clippy::needless_range_loop)] // indexed by lane on purpose: one operation per lane
impl Lanes {
    /// Every lane `v`.
    #[inline(always)]
    pub(crate) fn splat(v: f64) -> Self {
        Lanes([v; W])
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut r = [0.0; W];
        for l in 0..W {
            r[l] = f(self.0[l], o.0[l]);
        }
        Lanes(r)
    }

    #[inline(always)]
    pub(crate) fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }

    #[inline(always)]
    pub(crate) fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }

    #[inline(always)]
    pub(crate) fn div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }

    /// `if a < b { a } else { b }` per lane (`vminpd a, b`).
    #[inline(always)]
    pub(crate) fn min(self, o: Self) -> Self {
        self.zip(o, |a, b| if a < b { a } else { b })
    }

    /// [`Lanes::min`] as one `vminpd` per register of the build `ISA` (which the caller must run under: a
    /// function compiled with its target features), the same bits.
    #[inline(always)]
    pub(crate) fn min_in<const ISA: u8>(self, o: Self) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            let (a, b) = (self.0.as_ptr(), o.0.as_ptr());
            let mut r = [0.0; W];
            if ISA == AVX512 {
                // SAFETY: the caller runs under AVX-512F; 8 values each.
                unsafe { _mm512_storeu_pd(r.as_mut_ptr(), _mm512_min_pd(_mm512_loadu_pd(a), _mm512_loadu_pd(b))) };
                return Lanes(r);
            }
            if ISA == AVX2 {
                // SAFETY: the caller runs under AVX2; 8 values each.
                unsafe {
                    _mm256_storeu_pd(r.as_mut_ptr(), _mm256_min_pd(_mm256_loadu_pd(a), _mm256_loadu_pd(b)));
                    _mm256_storeu_pd(
                        r.as_mut_ptr().add(4),
                        _mm256_min_pd(_mm256_loadu_pd(a.add(4)), _mm256_loadu_pd(b.add(4))),
                    );
                }
                return Lanes(r);
            }
        }
        self.min(o)
    }

    /// [`Lanes::max`] as one `vmaxpd` per register of the build `ISA` (as [`Lanes::min_in`]).
    #[inline(always)]
    pub(crate) fn max_in<const ISA: u8>(self, o: Self) -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            let (a, b) = (self.0.as_ptr(), o.0.as_ptr());
            let mut r = [0.0; W];
            if ISA == AVX512 {
                // SAFETY: the caller runs under AVX-512F; 8 values each.
                unsafe { _mm512_storeu_pd(r.as_mut_ptr(), _mm512_max_pd(_mm512_loadu_pd(a), _mm512_loadu_pd(b))) };
                return Lanes(r);
            }
            if ISA == AVX2 {
                // SAFETY: the caller runs under AVX2; 8 values each.
                unsafe {
                    _mm256_storeu_pd(r.as_mut_ptr(), _mm256_max_pd(_mm256_loadu_pd(a), _mm256_loadu_pd(b)));
                    _mm256_storeu_pd(
                        r.as_mut_ptr().add(4),
                        _mm256_max_pd(_mm256_loadu_pd(a.add(4)), _mm256_loadu_pd(b.add(4))),
                    );
                }
                return Lanes(r);
            }
        }
        self.max(o)
    }

    /// `if a > b { a } else { b }` per lane (`vmaxpd a, b`).
    #[inline(always)]
    pub(crate) fn max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }

    #[inline(always)]
    pub(crate) fn abs(self) -> Self {
        let mut r = self.0;
        for v in &mut r {
            *v = f64::from_bits(v.to_bits() & !(1u64 << 63));
        }
        Lanes(r)
    }

    /// `self` where `m` is set, `other` elsewhere (bit for bit).
    #[inline(always)]
    pub(crate) fn select(self, m: Mask, other: Self) -> Self {
        let mut r = [0.0; W];
        for l in 0..W {
            r[l] = if (m.0[l] as i64) < 0 { self.0[l] } else { other.0[l] };
        }
        Lanes(r)
    }

    /// [`crate::shrink_value`] per lane (`SOFT`: soft rule, else hard), the same bits.
    #[inline(always)]
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN on purpose, as `shrink_value`
    pub(crate) fn shrink<const SOFT: bool>(self, lambda: Self) -> Self {
        let mut r = [0.0; W];
        for l in 0..W {
            let (v, t) = (self.0[l], lambda.0[l]);
            let (keep, value) = if SOFT {
                let m = v.abs() - t;
                (m > 0.0, m.copysign(v))
            } else {
                (!(v.abs() < t), v)
            };
            r[l] = f64::from_bits(value.to_bits() & (keep as u64).wrapping_neg());
        }
        Lanes(r)
    }

    /// Bit l set where lane l is not finite (NaN or ±∞).
    #[inline(always)]
    pub(crate) fn non_finite_bits(self) -> u32 {
        let mut bits = 0u32;
        for l in 0..W {
            bits |= (!self.0[l].is_finite() as u32) << l;
        }
        bits
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threshold::{shrink_value, ThresholdKind};

    /// The lane-wise shrink is [`shrink_value`] bit for bit, also at ±0, ±∞, NaN and ties; select and masks.
    #[test]
    fn lane_operations_match_the_scalar_ones() {
        let vals = [0.0, -0.0, 1.5, -1.5, 2.0, -2.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e-300, -3.25];
        for &lambda in &[0.0, 1.5, 2.0, f64::INFINITY, f64::NAN, 1e-300] {
            for chunk in vals.chunks(W) {
                let mut v = [0.0; W];
                v[..chunk.len()].copy_from_slice(chunk);
                let soft = Lanes(v).shrink::<true>(Lanes::splat(lambda));
                let hard = Lanes(v).shrink::<false>(Lanes::splat(lambda));
                for l in 0..W {
                    let s = shrink_value(v[l], lambda, ThresholdKind::Soft);
                    let h = shrink_value(v[l], lambda, ThresholdKind::Hard);
                    assert_eq!(soft.0[l].to_bits(), s.to_bits(), "soft {} {lambda}", v[l]);
                    assert_eq!(hard.0[l].to_bits(), h.to_bits(), "hard {} {lambda}", v[l]);
                }
            }
        }
        let (a, b) = (Lanes([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]), Lanes::splat(-1.0));
        assert_eq!(a.select(Mask::from_bits(0b1010_0101), b).0, [1.0, -1.0, 3.0, -1.0, -1.0, 6.0, -1.0, 8.0]);
        assert_eq!(
            Lanes([0.0, f64::NAN, 1.0, f64::INFINITY, 0.0, 0.0, -f64::INFINITY, 2.0]).non_finite_bits(),
            0b0100_1010
        );
        assert_eq!(a.min(Lanes::splat(4.5)).0, [1.0, 2.0, 3.0, 4.0, 4.5, 4.5, 4.5, 4.5]);
        assert_eq!(a.max(Lanes::splat(4.5)).0, [4.5, 4.5, 4.5, 4.5, 5.0, 6.0, 7.0, 8.0]);
    }
}
