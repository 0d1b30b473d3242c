//! `median(|d|)` of 32, 16, 8 or 4 values in each of eight lanes by comparator networks (min/max, no branch):
//! the medians of the default configuration's four detail bands in a [`crate::SeriesBank`] chunk.
//!
//! Each network is Batcher's odd–even merge sort of the band (191, 63, 19 and 5 comparators) pruned to the
//! comparators the two middle ranks depend on (157, 53, 17, 5): after it, positions n/2 − 1 and n/2 hold the
//! order statistics of those ranks, and the median is `0.5 · (lower + upper)`, NumPy's convention and the
//! expression of [`crate::median_abs`] and of the estimator's pivot and sorting-network medians, so the same
//! bits for values that are not NaN (the bank takes lanes with a non-finite value apart). The comparators are
//! written out (a macro, no loop), so the whole network stays in registers, ≈ 2 instructions per comparator for
//! eight lanes. Tested exhaustively on 0–1 inputs (the 0–1 principle) for 4, 8 and 16 values and on random,
//! tied and signed-zero inputs against [`crate::median_abs`] for all four lengths.

use crate::lanes::Lanes;

/// Compare-exchange `a[i] ≤ a[j]` for each listed pair (min/max of the build `ISA` in scope).
macro_rules! network {
    ($a:ident; $(($i:literal, $j:literal))*) => {
        $(
            let (x, y) = ($a[$i], $a[$j]);
            $a[$i] = x.min_in::<ISA>(y);
            $a[$j] = x.max_in::<ISA>(y);
        )*
    };
}

#[inline(always)]
fn middle<const N: usize>(a: &[Lanes; N]) -> Lanes {
    Lanes::splat(0.5).mul(a[N / 2 - 1].add(a[N / 2]))
}

/// The median of the 32 values of each lane (not NaN; see the module documentation).
#[inline(always)]
pub(crate) fn median_32<const ISA: u8>(mut a: [Lanes; 32]) -> Lanes {
    network!(a;
        (0, 1) (2, 3) (0, 2) (1, 3) (1, 2) (4, 5) (6, 7) (4, 6) (5, 7) (5, 6) (0, 4) (2, 6) (2, 4) (1, 5) (3, 7) (3, 5) (1, 2) (3, 4)
        (5, 6) (8, 9) (10, 11) (8, 10) (9, 11) (9, 10) (12, 13) (14, 15) (12, 14) (13, 15) (13, 14) (8, 12) (10, 14) (10, 12) (9, 13)
        (11, 15) (11, 13) (9, 10) (11, 12) (13, 14) (0, 8) (4, 12) (4, 8) (2, 10) (6, 14) (6, 10) (2, 4) (6, 8) (10, 12) (1, 9)
        (5, 13) (5, 9) (3, 11) (7, 15) (7, 11) (3, 5) (7, 9) (11, 13) (1, 2) (3, 4) (5, 6) (7, 8) (9, 10) (11, 12) (13, 14) (16, 17)
        (18, 19) (16, 18) (17, 19) (17, 18) (20, 21) (22, 23) (20, 22) (21, 23) (21, 22) (16, 20) (18, 22) (18, 20) (17, 21)
        (19, 23) (19, 21) (17, 18) (19, 20) (21, 22) (24, 25) (26, 27) (24, 26) (25, 27) (25, 26) (28, 29) (30, 31) (28, 30)
        (29, 31) (29, 30) (24, 28) (26, 30) (26, 28) (25, 29) (27, 31) (27, 29) (25, 26) (27, 28) (29, 30) (16, 24) (20, 28)
        (20, 24) (18, 26) (22, 30) (22, 26) (18, 20) (22, 24) (26, 28) (17, 25) (21, 29) (21, 25) (19, 27) (23, 31) (23, 27)
        (19, 21) (23, 25) (27, 29) (17, 18) (19, 20) (21, 22) (23, 24) (25, 26) (27, 28) (29, 30) (0, 16) (8, 24) (8, 16) (4, 20)
        (12, 28) (12, 20) (12, 16) (2, 18) (10, 26) (10, 18) (6, 22) (14, 30) (14, 22) (14, 18) (14, 16) (1, 17) (9, 25) (9, 17)
        (5, 21) (13, 29) (13, 21) (13, 17) (3, 19) (11, 27) (11, 19) (7, 23) (15, 31) (15, 23) (15, 19) (15, 17) (15, 16)
    );
    middle(&a)
}

/// The median of the 16 values of each lane (not NaN; see the module documentation).
#[inline(always)]
pub(crate) fn median_16<const ISA: u8>(mut a: [Lanes; 16]) -> Lanes {
    network!(a;
        (0, 1) (2, 3) (0, 2) (1, 3) (1, 2) (4, 5) (6, 7) (4, 6) (5, 7) (5, 6) (0, 4) (2, 6) (2, 4) (1, 5) (3, 7) (3, 5) (1, 2) (3, 4)
        (5, 6) (8, 9) (10, 11) (8, 10) (9, 11) (9, 10) (12, 13) (14, 15) (12, 14) (13, 15) (13, 14) (8, 12) (10, 14) (10, 12) (9, 13)
        (11, 15) (11, 13) (9, 10) (11, 12) (13, 14) (0, 8) (4, 12) (4, 8) (2, 10) (6, 14) (6, 10) (6, 8) (1, 9) (5, 13) (5, 9) (3, 11)
        (7, 15) (7, 11) (7, 9) (7, 8)
    );
    middle(&a)
}

/// The median of the 8 values of each lane (not NaN; see the module documentation).
#[inline(always)]
pub(crate) fn median_8<const ISA: u8>(mut a: [Lanes; 8]) -> Lanes {
    network!(a;
        (0, 1) (2, 3) (0, 2) (1, 3) (1, 2) (4, 5) (6, 7) (4, 6) (5, 7) (5, 6) (0, 4) (2, 6) (2, 4) (1, 5) (3, 7) (3, 5) (3, 4)
    );
    middle(&a)
}

/// The median of the 4 values of each lane (not NaN; see the module documentation).
#[inline(always)]
pub(crate) fn median_4<const ISA: u8>(mut a: [Lanes; 4]) -> Lanes {
    network!(a;
        (0, 1) (2, 3) (0, 2) (1, 3) (1, 2)
    );
    middle(&a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::{BASELINE, W};
    use crate::threshold::median_abs;

    fn check<const N: usize>(f: fn([Lanes; N]) -> Lanes, rows: &[[f64; N]]) {
        let mut scratch = [0.0; 64];
        for group in rows.chunks(W) {
            let mut a = [Lanes::splat(0.0); N];
            for (l, row) in group.iter().enumerate() {
                for k in 0..N {
                    a[k].0[l] = row[k].abs();
                }
            }
            let m = f(a);
            for (l, row) in group.iter().enumerate() {
                assert_eq!(m.0[l].to_bits(), median_abs(row, &mut scratch).to_bits(), "{row:?}");
            }
        }
    }

    fn zero_one<const N: usize>(f: fn([Lanes; N]) -> Lanes) {
        let rows: Vec<[f64; N]> =
            (0u32..1 << N).map(|bits| std::array::from_fn(|k| ((bits >> k) & 1) as f64)).collect();
        check(f, &rows);
    }

    fn random<const N: usize>(f: fn([Lanes; N]) -> Lanes) {
        let mut state = 0x0123_4567_89ab_cdefu64 ^ N as u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let rows: Vec<[f64; N]> = (0..40_000)
            .map(|r| {
                std::array::from_fn(|_| match r % 4 {
                    0 => (next() * 6.0).round() / 2.0,
                    1 => next() * 1e-3 + 1234.5,
                    2 => {
                        if next() > 0.0 {
                            0.0
                        } else {
                            -0.0
                        }
                    }
                    _ => next() * f64::from(1 + (r % 7) as u8),
                })
            })
            .collect();
        check(f, &rows);
    }

    /// The 0–1 principle: a comparator network puts the right values at the middle ranks of every input
    /// iff it does so for every input of zeros and ones.
    #[test]
    fn middle_ranks_of_every_zero_one_input() {
        zero_one(median_4::<BASELINE>);
        zero_one(median_8::<BASELINE>);
        zero_one(median_16::<BASELINE>);
    }

    #[test]
    fn equal_to_median_abs_on_random_tied_and_signed_zero_inputs() {
        random(median_4::<BASELINE>);
        random(median_8::<BASELINE>);
        random(median_16::<BASELINE>);
        random(median_32::<BASELINE>);
    }
}
