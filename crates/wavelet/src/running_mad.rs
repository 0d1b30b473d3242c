//! The MAD medians `median(|d_L|)` of a sliding window's detail bands, maintained incrementally.
//!
//! [`crate::SlidingDwt`] reads the interior detail coefficients of level L of window `s` from the stream at
//! positions `s + c_L + 2^L k` (and the periodised fast path keeps them per phase, `circular_dwt`), so window
//! `s + 2^L` has the same interior coefficients shifted by one: the oldest leaves, one new enters, and only the
//! few near the window's edges differ otherwise. Per level and per phase `s mod 2^L` this module keeps the
//! interior values sorted (one replacement per window: a binary search and a shift of the values in between)
//! in window order as well (to know which leaves), sorts only the edge values of each window (insertion sort:
//! a handful), and finds the middle ranks of the union of the two sorted lists by bisection over the split
//! (O(log edges) comparisons) instead of a selection over all n coefficients.
//!
//! Values are compared as the bit patterns of `|d|` (non-negative, so the integer order is
//! `f64::total_cmp`'s, also for infinities and NaN) and the result is that of [`crate::median_abs`] bit for
//! bit: the median depends only on the multiset of values (checked in `tests/fast_estimate.rs` through the
//! threshold summaries, and against [`crate::median_abs`] below).

use std::ops::Range;

/// Sentinel above every key (`|d|` bits are at most `0x7FFF_FFFF_FFFF_FFFF`).
const TOP: u64 = u64::MAX;

/// Sorted interior values of one phase of one level.
#[derive(Debug, Clone)]
struct Phase {
    /// Interior keys, ascending, followed by [`TOP`].
    sorted: Vec<u64>,
    /// Interior keys in window order, a ring starting at `head`.
    fifo: Vec<u64>,
    head: usize,
    /// Window start of the last update, if any since the last reset.
    last_start: Option<usize>,
}

#[derive(Debug, Clone)]
struct LevelMedian {
    /// Detail outputs shared (shifted) between windows `2^L` apart, and `2^L − 1`.
    interior: Range<usize>,
    phase_mask: usize,
    /// One per phase (none when the interior is empty).
    phases: Vec<Phase>,
    /// Sorted edge keys of the current window, followed by [`TOP`].
    edges: Vec<u64>,
}

/// Incremental `median(|d_L|)` for levels `1..=levels()` of windows of one [`crate::SlidingDwt`].
#[derive(Debug, Clone)]
pub(crate) struct RunningMad {
    levels: Vec<LevelMedian>,
}

#[inline]
fn key(v: f64) -> u64 {
    v.abs().to_bits()
}

impl RunningMad {
    /// For levels `1..=interiors.len()`, with `interiors[L − 1]` the detail outputs of level L read from the
    /// streams ([`crate::SlidingDwt`]) and `lens[L − 1]` the band lengths (allocates; nothing later does).
    pub(crate) fn new(interiors: &[Range<usize>], lens: &[usize]) -> Self {
        let levels = interiors
            .iter()
            .zip(lens)
            .enumerate()
            .map(|(li, (interior, &len))| {
                let m = interior.len();
                let n_phases = if m == 0 { 0 } else { 1usize << (li + 1).min(usize::BITS as usize - 2) };
                let phase = Phase { sorted: vec![TOP; m + 1], fifo: vec![0; m], head: 0, last_start: None };
                LevelMedian {
                    interior: interior.clone(),
                    phase_mask: (1usize << (li + 1).min(usize::BITS as usize - 2)) - 1,
                    phases: vec![phase; n_phases],
                    edges: vec![TOP; len - m + 1],
                }
            })
            .collect();
        RunningMad { levels }
    }

    /// Forget the interior values (on a gap: the next windows share nothing with the previous ones).
    pub(crate) fn reset(&mut self) {
        for l in &mut self.levels {
            for p in &mut l.phases {
                p.last_start = None;
            }
        }
    }

    /// `median(|d|)` of the detail band `d` of `level` (1 = finest) of the window starting at absolute sample
    /// `start` (NumPy's mean of the two middle values for an even count; 0 for an empty band or a level
    /// beyond those planned). To be called once per window and level, windows in order.
    pub(crate) fn median_abs(&mut self, level: usize, d: &[f64], start: usize) -> f64 {
        let Some(l) = level.checked_sub(1).and_then(|li| self.levels.get_mut(li)) else { return 0.0 };
        let n = d.len();
        if n == 0 || l.edges.len() + l.interior.len() != n + 1 {
            return 0.0;
        }
        let interior = l.interior.clone();
        let sorted: &[u64] = if interior.is_empty() {
            &[TOP]
        } else {
            let p = &mut l.phases[start & l.phase_mask];
            let step = l.phase_mask + 1;
            let m = interior.len();
            if p.last_start.is_some_and(|s| s.wrapping_add(step) == start) {
                let old = p.fifo[p.head];
                let new = key(d[interior.end - 1]);
                p.fifo[p.head] = new;
                p.head = if p.head + 1 == m { 0 } else { p.head + 1 };
                replace(&mut p.sorted[..m], old, new);
            } else {
                for (o, &v) in p.fifo.iter_mut().zip(&d[interior.clone()]) {
                    *o = key(v);
                }
                p.head = 0;
                p.sorted[..m].copy_from_slice(&p.fifo);
                p.sorted[..m].sort_unstable();
            }
            p.last_start = Some(start);
            &p.sorted
        };
        let e = n - interior.len();
        let edges = &mut l.edges[..e];
        let (left, right) = edges.split_at_mut(interior.start.min(e));
        for (o, &v) in left.iter_mut().zip(&d[..interior.start]) {
            *o = key(v);
        }
        for (o, &v) in right.iter_mut().zip(&d[interior.end..]) {
            *o = key(v);
        }
        insertion_sort(edges);
        // The K-th smallest of the union (K = n/2 + 1, the upper middle), and the one before it.
        let (upper, lower) = kth_of_two(&sorted[..interior.len()], &l.edges[..e], n / 2 + 1);
        let upper = f64::from_bits(upper);
        if n % 2 == 1 {
            upper
        } else {
            0.5 * (f64::from_bits(lower) + upper)
        }
    }
}

/// Ascending sort of a few keys (the edge coefficients of one window: a handful).
fn insertion_sort(v: &mut [u64]) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1] > x {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

/// The k-th smallest (1-based, `1 ≤ k ≤ a.len() + b.len()`) of the union of the ascending `a` and `b`, and the
/// (k−1)-th (0 for k = 1): the split `i` from `b`, `k − i` from `a` with `a[k−i−1] ≤ b[i]` and `b[i−1] ≤ a[k−i]`,
/// found by bisection over i (Frederickson & Johnson 1982; O(log min(|a|, |b|)) comparisons).
fn kth_of_two(a: &[u64], b: &[u64], k: usize) -> (u64, u64) {
    let (m, e) = (a.len(), b.len());
    let (mut lo, mut hi) = (k.saturating_sub(m), k.min(e));
    // smallest i in lo..hi with a[k − 1 − i] ≤ b[i] (hi if none): the predicate rises with i
    while lo < hi {
        let i = (lo + hi) / 2;
        if a[k - 1 - i] <= b[i] {
            hi = i;
        } else {
            lo = i + 1;
        }
    }
    let (i, j) = (lo, k - lo);
    let at = |v: &[u64], c: usize, back: usize| if c >= back { v[c - back] } else { 0 };
    let (ta, tb) = (at(a, j, 1), at(b, i, 1));
    // the largest taken is the k-th; the (k−1)-th is the larger of the other top one and each side's second
    let top = ta.max(tb);
    let second = if ta >= tb {
        at(a, j, 2).max(if i >= 1 { tb } else { 0 })
    } else {
        at(b, i, 2).max(if j >= 1 { ta } else { 0 })
    };
    (top, second)
}

/// Replace one occurrence of `old` (present) by `new` in the ascending `sorted`, keeping it ascending: the
/// values between the two positions move by one (few, as the values change little from window to window).
fn replace(sorted: &mut [u64], old: u64, new: u64) {
    let mut i = sorted.partition_point(|&x| x < old);
    if new >= old {
        while let Some(&next) = sorted.get(i + 1).filter(|&&x| x < new) {
            sorted[i] = next;
            i += 1;
        }
    } else {
        while let Some(&prev) = i.checked_sub(1).and_then(|j| sorted.get(j)).filter(|&&x| x > new) {
            sorted[i] = prev;
            i -= 1;
        }
    }
    if let Some(x) = sorted.get_mut(i) {
        *x = new;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::threshold::median_abs;

    /// Brute force: against the selection median of every window of a long series, for several interior
    /// layouts and levels, with ties, signed zeros and a reset.
    #[test]
    fn running_median_equals_selection_median() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for (n, interior, level) in [(32, 3..29, 1), (16, 3..13, 2), (8, 3..5, 3), (4, 0..0, 4), (5, 1..4, 1)] {
            for ties in [false, true] {
                let step = 1usize << level;
                // stream[u]: the interior value at absolute position u; window s reads stream[s + step k]
                let stream: Vec<f64> =
                    (0..(400 + step * n)).map(|_| if ties { (next() * 6.0).round() / 2.0 } else { next() }).collect();
                let mut mad = RunningMad::new(
                    &vec![0..0; level - 1].into_iter().chain([interior.clone()]).collect::<Vec<_>>(),
                    &vec![n; level],
                );
                let mut scratch = vec![0.0; n];
                let mut d = vec![0.0; n];
                for s in 0..400 {
                    if s == 200 {
                        mad.reset();
                    }
                    for (k, o) in d.iter_mut().enumerate() {
                        *o = if interior.contains(&k) { stream[s + step * k] } else { next() };
                    }
                    let got = mad.median_abs(level, &d, s);
                    let expected = median_abs(&d, &mut scratch);
                    assert_eq!(got.to_bits(), expected.to_bits(), "n={n} L={level} s={s} {d:?}");
                }
            }
        }
    }
}
