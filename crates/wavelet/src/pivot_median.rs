//! `median(|d|)` of each detail band of a sliding window by one counting pass around a pivot near the median
//! (the last one found for that band), then a scan for the few values between the pivot and the middle ranks.
//!
//! With c values of `|d|` below the pivot π, the middle ranks `r_lo = ⌊(n−1)/2⌋`, `r_hi = ⌊n/2⌋` (0-based, of the
//! ascending order) are the `c − r` largest below π or the `r − c + 1` smallest at or above it; when the pivot is
//! the previous window's median these are one to three values, found by one pass keeping them in a tiny sorted
//! buffer. When the pivot is far (the first window, a jump in the noise level: more than [`NEAR`] values away) a
//! selection over the whole band is made instead (`select_nth_unstable_by`, as [`crate::median_abs`]). Either
//! way the result is the exact order statistics of the values, so [`crate::median_abs`]'s bit for bit (tested):
//! the pivot only decides the work. Bands of at most [`SMALL`] values are sorted outright.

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
    pub(crate) fn median_abs(&mut self, level: usize, d: &[f64], start: usize) -> f64 {
        let Some(pivots) = level.checked_sub(1).and_then(|li| self.pivots.get_mut(li)) else { return 0.0 };
        let Some(pivot) = pivots.get_mut(start & ((1 << level) - 1)) else { return 0.0 };
        let m = median_abs_near(d, *pivot, &mut self.scratch);
        *pivot = if m.is_finite() { m } else { 0.0 };
        m
    }
}

/// `median(|d|)` (as [`crate::median_abs`]) using `pivot` as a guess, in `scratch` (at least `d.len()` long).
fn median_abs_near(d: &[f64], pivot: f64, scratch: &mut [f64]) -> f64 {
    let n = d.len();
    let Some(a) = scratch.get_mut(..n) else { return 0.0 };
    if n == 0 {
        return 0.0;
    }
    if n <= SMALL {
        return median_small(d);
    }
    let mut c = 0usize;
    for (o, v) in a.iter_mut().zip(d) {
        *o = v.abs();
        c += (*o < pivot) as usize;
    }
    let (r_lo, r_hi) = ((n - 1) / 2, n / 2);
    // from the values below the pivot: the `below` largest (ranks c − 1, c − 2, …); from those at or above it:
    // the `above` smallest (ranks c, c + 1, …)
    let below = c.saturating_sub(r_lo);
    let above = (r_hi + 1).saturating_sub(c);
    let (lower, upper) = if below <= NEAR && above <= NEAR {
        let mut top = [f64::NEG_INFINITY; NEAR];
        let mut bottom = [f64::INFINITY; NEAR];
        for &v in a.iter() {
            if v < pivot {
                if below > 0 && v > top[below - 1] {
                    insert_desc(&mut top[..below], v);
                }
            } else if above > 0 && v < bottom[above - 1] {
                insert_asc(&mut bottom[..above], v);
            }
        }
        let at = |r: usize| if r < c { top[c - 1 - r] } else { bottom[r - c] };
        (at(r_lo), at(r_hi))
    } else {
        far(a, r_lo, r_hi)
    };
    if n % 2 == 1 {
        upper
    } else {
        0.5 * (lower + upper)
    }
}

/// Bands of at most this many coefficients are sorted outright (insertion sort, no pivot).
const SMALL: usize = 8;

/// `median(|d|)` of at most [`SMALL`] values by insertion sort.
fn median_small(d: &[f64]) -> f64 {
    // keys: the bits of |d|, whose integer order is `f64::total_cmp`'s
    let n = d.len().min(SMALL);
    let mut a = [0u64; SMALL];
    for (i, v) in d.iter().take(n).enumerate() {
        let v = v.abs().to_bits();
        let mut j = i;
        while j > 0 && a[j - 1] > v {
            a[j] = a[j - 1];
            j -= 1;
        }
        a[j] = v;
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

/// Insert `v` into the descending `buf`, dropping its last value.
#[inline]
fn insert_desc(buf: &mut [f64], v: f64) {
    let mut i = buf.len() - 1;
    while i > 0 && buf[i - 1] < v {
        buf[i] = buf[i - 1];
        i -= 1;
    }
    buf[i] = v;
}

/// Insert `v` into the ascending `buf`, dropping its last value.
#[inline]
fn insert_asc(buf: &mut [f64], v: f64) {
    let mut i = buf.len() - 1;
    while i > 0 && buf[i - 1] > v {
        buf[i] = buf[i - 1];
        i -= 1;
    }
    buf[i] = v;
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
}
