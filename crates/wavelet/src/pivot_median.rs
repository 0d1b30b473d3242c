//! `median(|d|)` of each detail band of a sliding window by one counting pass around a pivot near the median
//! (the last one found for that band), without a data-dependent branch.
//!
//! With c values of `|d|` below the pivot π, the middle ranks `r_lo = ⌊(n−1)/2⌋`, `r_hi = ⌊n/2⌋` (0-based, of the
//! ascending order) are the `below = c − r` largest values below π or the `above = r − c + 1` smallest at or
//! above it; when the pivot is the previous window's median these are one or two values (ranks move by one or
//! two per window). A first pass writes `|d|` and counts c (and NaN), four lanes at a time with AVX2; a second
//! collects just the lists the ranks need — the largest `below` values below π and the smallest `above` at or
//! above it — by fixed min/max insertion networks (a value on the other side of π enters as ∓∞), one network
//! per lane, merged at the end; the ranks are then read from the lists by index. The cost does not depend on
//! the data and nothing inside is mispredicted (one branch picks the list lengths). The earlier form scanned
//! with a branch per value and side of the pivot: ≈ 53 mispredicted branches per update at the default
//! configuration, τ = 64 (callgrind's branch simulation), against ≈ 5 now. When the pivot is far (the first
//! window, a jump in the noise level: a middle rank more than [`NEAR`] values away) or some value is NaN, a
//! selection over the whole band is made instead (`select_nth_unstable_by`, as [`crate::median_abs`]). Bands
//! of 4 or 8 values (the default configuration's levels 4 and 3) are sorted by AVX2 sorting networks (8: two
//! sorted quads split by a lane-wise min/max), other bands of at most [`SMALL`] values by a network of 5 or 19
//! exchanges on the keys' bits. Either way the result is the exact order statistics of the values, so
//! [`crate::median_abs`]'s bit for bit (tested, also with infinities and NaN, and the 4-lane passes against the
//! scalar ones): the pivot only decides the work.

/// Largest number of values between the pivot and a middle rank handled by the scan.
const NEAR: usize = 4;

/// Median of `|d|` per level and window phase, with the last result of each kept as its next pivot.
///
/// Level j of the windows s and s + 2^j holds nearly the same coefficients (shifted by one), while the windows
/// in between read the other phases of the undecimated band (other values): the pivot of level j is kept per
/// phase `s mod 2^j`.
#[derive(Debug, Clone)]
pub(crate) struct PivotMedian {
    /// `pivots[j − 1][s mod 2^j]`.
    pivots: Vec<Vec<f64>>,
    scratch: Vec<f64>,
}

impl PivotMedian {
    /// For `levels` bands of at most `longest` coefficients (allocates; nothing later does).
    pub(crate) fn new(levels: usize, longest: usize) -> Self {
        let pivots = (1..=levels.min(20)).map(|j| vec![0.0; 1 << j]).collect();
        PivotMedian { pivots, scratch: vec![0.0; longest] }
    }

    /// `median(|d|)` of the band `d` of `level` (1 = finest) of the window starting at absolute sample `start`
    /// (any count congruent to it modulo `2^level`), NumPy's convention for even counts; 0 for an empty band or
    /// a level beyond those planned.
    #[inline(always)]
    pub(crate) fn median_abs(&mut self, level: usize, d: &[f64], start: usize) -> f64 {
        let Some(pivots) = level.checked_sub(1).and_then(|li| self.pivots.get_mut(li)) else { return 0.0 };
        let Some(pivot) = pivots.get_mut(start & ((1 << level) - 1)) else { return 0.0 };
        let m = median_abs_near(d, *pivot, &mut self.scratch);
        *pivot = if m.is_finite() { m } else { 0.0 };
        m
    }
}

/// `median(|d|)` (as [`crate::median_abs`]) using `pivot` as a guess, in `scratch` (at least `d.len()` long).
#[inline]
fn median_abs_near(d: &[f64], pivot: f64, scratch: &mut [f64]) -> f64 {
    let n = d.len();
    let Some(a) = scratch.get_mut(..n) else { return 0.0 };
    if n == 0 {
        return 0.0;
    }
    if n <= SMALL {
        return median_small(d);
    }
    let (c, nan) = count_below(d, pivot, a);
    let (r_lo, r_hi) = ((n - 1) / 2, n / 2);
    // from the values below the pivot: the `below` largest (ranks c − 1, c − 2, …); from those at or above it:
    // the `above` smallest (ranks c, c + 1, …); below + above = r_hi − r_lo + 1 unless one is 0
    let below = c.saturating_sub(r_lo);
    let above = (r_hi + 1).saturating_sub(c);
    let (lower, upper) = match (nan, below, above) {
        (true, ..) => far(a, r_lo, r_hi),
        (_, 1, 1) => ranks(&lists::<1, 1>(a, pivot), c, r_lo, r_hi),
        (_, 0, 1) => ranks(&lists::<0, 1>(a, pivot), c, r_lo, r_hi),
        (_, 1, 0) => ranks(&lists::<1, 0>(a, pivot), c, r_lo, r_hi),
        (_, 0, 2) => ranks(&lists::<0, 2>(a, pivot), c, r_lo, r_hi),
        (_, 2, 0) => ranks(&lists::<2, 0>(a, pivot), c, r_lo, r_hi),
        (_, 0..=NEAR, 0..=NEAR) => ranks(&lists::<NEAR, NEAR>(a, pivot), c, r_lo, r_hi),
        _ => far(a, r_lo, r_hi),
    };
    if n % 2 == 1 {
        upper
    } else {
        0.5 * (lower + upper)
    }
}

/// A certificate that `median(|d|)` (as [`crate::median_abs`]) is at least `t`: no value is NaN and at most
/// `⌊(n − 1)/2⌋` values of `|d|` lie below t, so that both middle ranks are ≥ t, and so is their floating-point
/// mean (sufficient, not necessary: with an even count the median may reach t with its lower middle rank below). One branch-free counting pass, nothing stored, which the compiler vectorises (four lanes inside
/// [`crate::SlidingEstimator::push`]'s AVX2 build); an empty band has the median 0.
#[inline(always)]
pub(crate) fn median_at_least(d: &[f64], t: f64) -> bool {
    let (mut below, mut nan) = (0usize, false);
    for v in d {
        let a = v.abs();
        below += (a < t) as usize;
        nan |= a.is_nan();
    }
    match d.len().checked_sub(1) {
        Some(m) => !nan && below <= m / 2,
        None => t <= 0.0,
    }
}

/// The values of ranks `r_lo`, `r_hi` (within B below and A at or above the c-th) from the lists.
#[inline(always)]
fn ranks<const B: usize, const A: usize>(l: &Lists<B, A>, c: usize, r_lo: usize, r_hi: usize) -> (f64, f64) {
    let at = |r: usize| if r < c { l.top.get(c - 1 - r) } else { l.bottom.get(r - c) };
    (at(r_lo).copied().unwrap_or(0.0), at(r_hi).copied().unwrap_or(0.0))
}

/// The B largest values below a pivot π (descending, `−∞` where fewer) and the A smallest at or above it
/// (ascending, `+∞` where fewer).
struct Lists<const B: usize, const A: usize> {
    top: [f64; B],
    bottom: [f64; A],
}

/// `max` and `min` of two values that are not NaN, as one `maxsd`/`minsd` each (no branch).
#[inline(always)]
fn max2(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
fn min2(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// `a = |d|`, the number of values below `pivot` and whether one is NaN (no data-dependent branch).
#[inline]
fn count_below(d: &[f64], pivot: f64, a: &mut [f64]) -> (usize, bool) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (just checked; the detection result is cached by std).
        return unsafe { count_below_avx2(d, pivot, a) };
    }
    count_below_scalar(d, pivot, a)
}

#[inline(always)]
fn count_below_scalar(d: &[f64], pivot: f64, a: &mut [f64]) -> (usize, bool) {
    let (mut c, mut nan) = (0, false);
    for (o, v) in a.iter_mut().zip(d) {
        let v = v.abs();
        *o = v;
        nan |= v.is_nan();
        c += (v < pivot) as usize;
    }
    (c, nan)
}

/// [`count_below_scalar`] four lanes at a time.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn count_below_avx2(d: &[f64], pivot: f64, a: &mut [f64]) -> (usize, bool) {
    use std::arch::x86_64::*;
    let n = d.len().min(a.len());
    let quads = n / 4;
    let sign = _mm256_set1_pd(-0.0);
    let pv = _mm256_set1_pd(pivot);
    let mut count = _mm256_setzero_si256();
    let mut nan = _mm256_setzero_pd();
    for q in 0..quads {
        // SAFETY: 4q + 3 < n ≤ both lengths.
        let v = _mm256_andnot_pd(sign, _mm256_loadu_pd(d.as_ptr().add(4 * q)));
        _mm256_storeu_pd(a.as_mut_ptr().add(4 * q), v);
        nan = _mm256_or_pd(nan, _mm256_cmp_pd::<_CMP_UNORD_Q>(v, v));
        // the mask is −1 per lane below the pivot
        count = _mm256_sub_epi64(count, _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_LT_OQ>(v, pv)));
    }
    let mut counts = [0i64; 4];
    _mm256_storeu_si256(counts.as_mut_ptr().cast(), count);
    let done = 4 * quads;
    let (c, t) = match (d.get(done..n), a.get_mut(done..n)) {
        (Some(d), Some(a)) => count_below_scalar(d, pivot, a),
        _ => (0, false),
    };
    (counts.iter().sum::<i64>() as usize + c, t || _mm256_movemask_pd(nan) != 0)
}

/// [`Lists`] of the values `a` (not NaN) around `pivot`, without a data-dependent branch: each value goes
/// through a fixed min/max insertion network into the top list (or `−∞` does) and into the bottom list (or `+∞`).
#[inline]
fn lists<const B: usize, const A: usize>(a: &[f64], pivot: f64) -> Lists<B, A> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (just checked).
        return unsafe { lists_avx2(a, pivot) };
    }
    let mut l = Lists { top: [f64::NEG_INFINITY; B], bottom: [f64::INFINITY; A] };
    lists_scalar_into(&mut l, a, pivot);
    l
}

#[inline(always)]
fn lists_scalar_into<const B: usize, const A: usize>(l: &mut Lists<B, A>, a: &[f64], pivot: f64) {
    for &v in a {
        let lt = v < pivot;
        let mut x = if lt { v } else { f64::NEG_INFINITY };
        let mut y = if lt { f64::INFINITY } else { v };
        for t in l.top.iter_mut() {
            (*t, x) = (max2(*t, x), min2(*t, x));
        }
        for b in l.bottom.iter_mut() {
            (*b, y) = (min2(*b, y), max2(*b, y));
        }
    }
}

/// [`lists`] four lanes at a time (one insertion network per lane, merged at the end).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn lists_avx2<const B: usize, const A: usize>(a: &[f64], pivot: f64) -> Lists<B, A> {
    use std::arch::x86_64::*;
    let quads = a.len() / 4;
    let pv = _mm256_set1_pd(pivot);
    let ninf = _mm256_set1_pd(f64::NEG_INFINITY);
    let pinf = _mm256_set1_pd(f64::INFINITY);
    let mut top = [ninf; B];
    let mut bottom = [pinf; A];
    for q in 0..quads {
        // SAFETY: 4q + 3 < a.len().
        let v = _mm256_loadu_pd(a.as_ptr().add(4 * q));
        let lt = _mm256_cmp_pd::<_CMP_LT_OQ>(v, pv);
        let mut x = _mm256_blendv_pd(ninf, v, lt);
        let mut y = _mm256_blendv_pd(v, pinf, lt);
        for t in top.iter_mut() {
            (*t, x) = (_mm256_max_pd(*t, x), _mm256_min_pd(*t, x));
        }
        for b in bottom.iter_mut() {
            (*b, y) = (_mm256_min_pd(*b, y), _mm256_max_pd(*b, y));
        }
    }
    // merge the lanes: insert the other half's lists (then the other pair's), the i-th value from position i on
    // (the i-th of the other list has i values of the merged list above it)
    for step in 0..2 {
        let swap =
            |v: __m256d| if step == 0 { _mm256_permute2f128_pd::<1>(v, v) } else { _mm256_permute_pd::<0b0101>(v) };
        let (other_top, other_bottom) = (top.map(swap), bottom.map(swap));
        for (i, &o) in other_top.iter().enumerate() {
            let mut x = o;
            for t in top.iter_mut().skip(i) {
                (*t, x) = (_mm256_max_pd(*t, x), _mm256_min_pd(*t, x));
            }
        }
        for (i, &o) in other_bottom.iter().enumerate() {
            let mut y = o;
            for b in bottom.iter_mut().skip(i) {
                (*b, y) = (_mm256_min_pd(*b, y), _mm256_max_pd(*b, y));
            }
        }
    }
    let mut l = Lists { top: top.map(|v| _mm256_cvtsd_f64(v)), bottom: bottom.map(|v| _mm256_cvtsd_f64(v)) };
    if let Some(rest) = a.get(4 * quads..) {
        lists_scalar_into(&mut l, rest, pivot);
    }
    l
}

/// Bands of at most this many coefficients are sorted outright (sorting network, no pivot).
const SMALL: usize = 8;

/// `min`/`max` exchange of two keys (no branch).
#[inline(always)]
fn exchange(a: &mut [u64; SMALL], i: usize, j: usize) {
    let (x, y) = (a[i], a[j]);
    a[i] = x.min(y);
    a[j] = x.max(y);
}

/// `median(|d|)` of a band of at most [`SMALL`] values, as [`PivotMedian::median_abs`] gives it (which keeps
/// no pivot for such bands), without the dispatch: for the default configuration's levels 3 and 4.
#[inline(always)]
pub(crate) fn median_abs_small(d: &[f64]) -> f64 {
    if d.is_empty() {
        return 0.0;
    }
    median_small(d)
}

/// `median(|d|)` of at most [`SMALL`] values: 4 or 8 values without NaN by a sorting network in AVX2 lanes,
/// otherwise [`median_small_keys`] (the same order statistics).
#[inline(always)]
fn median_small(d: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if (d.len() == 4 || d.len() == 8) && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 detected; the function reads `d.len()` values.
        if let Some(m) = unsafe { median_4_or_8_avx2(d) } {
            return m;
        }
    }
    median_small_keys(d)
}

/// Sort the four lanes of `v` (ascending; not NaN) by the network (0,1)(2,3), (0,2)(1,3), (1,2).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn sort4(v: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let p = _mm256_permute_pd::<0b0101>(v);
    let v = _mm256_blend_pd::<0b1010>(_mm256_min_pd(v, p), _mm256_max_pd(v, p));
    let p = _mm256_permute2f128_pd::<1>(v, v);
    let v = _mm256_blend_pd::<0b1100>(_mm256_min_pd(v, p), _mm256_max_pd(v, p));
    let p = _mm256_permute4x64_pd::<0b11_01_10_00>(v);
    _mm256_blend_pd::<0b0100>(_mm256_min_pd(v, p), _mm256_max_pd(v, p))
}

/// `median(|d|)` of exactly 4 or 8 values (`None` if one is NaN or the length is another): 4 by [`sort4`];
/// 8 by sorting both quads, reversing one and splitting (lane-wise min holds the 4 smallest, max the 4
/// largest), the middle values then the largest of the one and the smallest of the other.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn median_4_or_8_avx2(d: &[f64]) -> Option<f64> {
    use std::arch::x86_64::*;
    let sign = _mm256_set1_pd(-0.0);
    let (lower, upper) = match d.len() {
        4 => {
            // SAFETY: 4 values.
            let a = _mm256_andnot_pd(sign, _mm256_loadu_pd(d.as_ptr()));
            if _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_UNORD_Q>(a, a)) != 0 {
                return None;
            }
            let mut s = [0.0; 4];
            _mm256_storeu_pd(s.as_mut_ptr(), sort4(a));
            (s[1], s[2])
        }
        8 => {
            // SAFETY: 8 values.
            let a = _mm256_andnot_pd(sign, _mm256_loadu_pd(d.as_ptr()));
            let b = _mm256_andnot_pd(sign, _mm256_loadu_pd(d.as_ptr().add(4)));
            let nan = _mm256_or_pd(_mm256_cmp_pd::<_CMP_UNORD_Q>(a, a), _mm256_cmp_pd::<_CMP_UNORD_Q>(b, b));
            if _mm256_movemask_pd(nan) != 0 {
                return None;
            }
            let (a, b) = (sort4(a), _mm256_permute4x64_pd::<0b00_01_10_11>(sort4(b)));
            let (small, large) = (_mm256_min_pd(a, b), _mm256_max_pd(a, b));
            // horizontal max of `small`, min of `large`
            let sm = _mm256_max_pd(small, _mm256_permute2f128_pd::<1>(small, small));
            let sm = _mm256_max_pd(sm, _mm256_permute_pd::<0b0101>(sm));
            let lg = _mm256_min_pd(large, _mm256_permute2f128_pd::<1>(large, large));
            let lg = _mm256_min_pd(lg, _mm256_permute_pd::<0b0101>(lg));
            (_mm256_cvtsd_f64(sm), _mm256_cvtsd_f64(lg))
        }
        _ => return None,
    };
    Some(0.5 * (lower + upper))
}

/// `median(|d|)` of at most [`SMALL`] values by a sorting network on the keys (padded with the largest key).
fn median_small_keys(d: &[f64]) -> f64 {
    // keys: the bits of |d|, whose integer order is `f64::total_cmp`'s
    let n = d.len().min(SMALL);
    let mut a = [u64::MAX; SMALL];
    for (k, v) in a.iter_mut().zip(d) {
        *k = v.abs().to_bits();
    }
    if n <= 4 {
        for (i, j) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
            exchange(&mut a, i, j);
        }
    } else {
        for (i, j) in [
            (0, 2),
            (1, 3),
            (4, 6),
            (5, 7),
            (0, 4),
            (1, 5),
            (2, 6),
            (3, 7),
            (0, 1),
            (2, 3),
            (4, 5),
            (6, 7),
            (2, 4),
            (3, 5),
            (1, 4),
            (3, 6),
            (1, 2),
            (3, 4),
            (5, 6),
        ] {
            exchange(&mut a, i, j);
        }
    }
    let at = |i: usize| f64::from_bits(a[i]);
    if n % 2 == 1 {
        at(n / 2)
    } else {
        0.5 * (at(n / 2 - 1) + at(n / 2))
    }
}

/// The values of ranks `r_lo ≤ r_hi` (at most one apart) of `a` by selection (reorders `a`).
#[cold]
fn far(a: &mut [f64], r_lo: usize, r_hi: usize) -> (f64, f64) {
    let (left, upper, _) = a.select_nth_unstable_by(r_hi, f64::total_cmp);
    let upper = *upper;
    (if r_lo == r_hi { upper } else { left.iter().copied().fold(f64::NEG_INFINITY, f64::max) }, upper)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threshold::median_abs;

    /// Brute force against the selection median, for every length up to 70, pivots near and far, ties,
    /// signed zeros, and a slowly varying series (the pivot the previous median).
    #[test]
    fn equals_the_selection_median_for_any_pivot() {
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut s1 = [0.0; 80];
        let mut s2 = [0.0; 80];
        let mut s3 = [0.0; 80];
        for n in 1..70 {
            for round in 0..40 {
                let d: Vec<f64> =
                    (0..n).map(|_| if round % 3 == 0 { (next() * 6.0).round() / 2.0 } else { next() }).collect();
                let expected = median_abs(&d, &mut s1);
                let mut sorted: Vec<f64> = d.iter().map(|v| v.abs()).collect();
                sorted.sort_by(f64::total_cmp);
                for pivot in [0.0, -1.0, 10.0, f64::NAN, expected, sorted[n / 2], sorted[(n - 1) / 2], sorted[n / 3]]
                    .into_iter()
                    .chain((0..4).map(|_| (next() + 0.5) * 0.5))
                {
                    let got = median_abs_near(&d, pivot, &mut s2);
                    assert_eq!(got.to_bits(), expected.to_bits(), "n={n} pivot={pivot} {d:?}");
                    // the 4-lane passes find the same as the scalar ones
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") {
                        let s = count_below_scalar(&d, pivot, &mut s2);
                        // SAFETY: AVX2 detected.
                        let v = unsafe { count_below_avx2(&d, pivot, &mut s3) };
                        assert_eq!(s, v, "n={n} pivot={pivot}");
                        let mut l = Lists { top: [f64::NEG_INFINITY; NEAR], bottom: [f64::INFINITY; 3] };
                        lists_scalar_into(&mut l, &s2[..n], pivot);
                        // SAFETY: AVX2 detected.
                        let lv: Lists<NEAR, 3> = unsafe { lists_avx2(&s2[..n], pivot) };
                        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&l.top), bits(&lv.top), "n={n} pivot={pivot}");
                        assert_eq!(bits(&l.bottom), bits(&lv.bottom), "n={n} pivot={pivot}");
                    }
                }
            }
        }
        // infinities and NaN among the values (NaN sorts last, as in `f64::total_cmp`)
        for n in [3, 8, 9, 12, 17, 32] {
            for special in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, -f64::NAN] {
                for at in [0, n / 2, n - 1] {
                    let mut d: Vec<f64> = (0..n).map(|_| next()).collect();
                    d[at] = special;
                    let expected = median_abs(&d, &mut s1);
                    for pivot in [0.0, 0.25, f64::INFINITY, expected] {
                        let got = median_abs_near(&d, pivot, &mut s2);
                        assert_eq!(got.to_bits(), expected.to_bits(), "n={n} pivot={pivot} {d:?}");
                    }
                }
            }
        }
        // a sliding series through the kept pivots
        let mut pm = PivotMedian::new(2, 32);
        let x: Vec<f64> = (0..2000).map(|k| next() * (1.0 + 0.5 * (k as f64 * 0.01).sin())).collect();
        for k in 0..2000 - 32 {
            let d = &x[k..k + 32];
            assert_eq!(pm.median_abs(1, d, k).to_bits(), median_abs(d, &mut s1).to_bits(), "k={k}");
            assert_eq!(pm.median_abs(2, &d[..15], k).to_bits(), median_abs(&d[..15], &mut s1).to_bits(), "k={k}");
        }
        assert_eq!(pm.median_abs(3, &x[..4], 0), 0.0);
    }

    /// [`median_at_least`] against the sorted values for every length up to 40 (the lower middle rank at least t,
    /// and then the median too), thresholds at, between and around the values, ties, signed zeros, infinities
    /// and NaN.
    #[test]
    fn median_at_least_equals_the_comparison_with_the_median() {
        let mut state = 0x0bad_cafe_dead_beefu64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut s1 = [0.0; 64];
        for n in 0..40 {
            for round in 0..60 {
                let mut d: Vec<f64> =
                    (0..n).map(|_| if round % 3 == 0 { (next() * 6.0).round() / 2.0 } else { next() }).collect();
                if round % 10 == 7 && n > 0 {
                    let at = (((next() + 0.5) * n as f64) as usize).min(n - 1);
                    d[at] = [f64::INFINITY, f64::NEG_INFINITY, f64::NAN][round % 3];
                }
                let median = median_abs(&d, &mut s1);
                let mut probes: Vec<f64> = d.iter().map(|v| v.abs()).collect();
                probes.extend([0.0, -0.0, median, f64::INFINITY, (next() + 0.5) * 0.6]);
                probes.extend(d.iter().map(|v| f64::from_bits(v.abs().to_bits() + 1)));
                for t in probes.into_iter().filter(|t| !t.is_nan()) {
                    // the lower middle rank at least t (sufficient for the median, the mean of both middle ranks)
                    let mut sorted: Vec<f64> = d.iter().map(|v| v.abs()).collect();
                    sorted.sort_by(f64::total_cmp);
                    let lower = sorted.get(n.saturating_sub(1) / 2).copied().unwrap_or(0.0);
                    let want = !d.iter().any(|v| v.is_nan()) && lower >= t;
                    let got = median_at_least(&d, t);
                    assert_eq!(got, want, "n={n} t={t} median={median} {d:?}");
                    assert!(!got || median >= t, "n={n} t={t} median={median} {d:?}");
                }
            }
        }
    }
}
