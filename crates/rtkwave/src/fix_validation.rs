//! Validation of an integer fix before the engine reports it: the ratio test and the bootstrapped success rate
//! (in `rtkwave-kalman`) judge the float solution *as modelled*; they cannot see a float solution biased by
//! time-correlated multipath, which is the case on the simulated bus scenarios (METHOD-NOTES §6): after minutes
//! of averaging code multipath with periods of minutes, the float DD ambiguities are off by ~1 cycle with a
//! formal σ of 0.14 cycles, and LAMBDA fixes the wrong integers with ratio 4–15 and success rate 0.999.
//! The rules here look at what the fix *implies* instead:
//!
//! 1. **Redundancy of the fixed phase solution** ([`fixed_redundancy`]). With the rover position free at every
//!    epoch (kinematic; RTKLIB re-initialises it the same way), q fixed DD ambiguities and 3 position
//!    unknowns leave q − 3 carrier-phase redundancies. With q ≤ 3 every integer vector fits the carrier phases
//!    exactly: the fix is the rounding of a code-driven float solution and nothing can detect a wrong one
//!    (Teunissen & Verhagen 2009: validation needs redundancy beyond the ambiguities; RTKLIB demo5's
//!    `pos2-minfixsats` serves the same purpose). A fix needs q − 3 ≥ `min_fix_redundancy`.
//! 2. **Fixed-solution residual test** ([`max_normalized_fixed_residual`]), RTKLIB `valpos()`: every DD carrier
//!    phase residual of the fixed solution, v = y − H x̌ (the measurement model linearised at the predicted
//!    state x₀, so v = δy − H (x̌ − x₀)), must satisfy v² ≤ k² σ², σ² the DD phase variance of the stochastic
//!    model (RTKLIB 2.4.2 `valpos(rtk, v, R, vflg, nv, 4.0)`: k = 4). A wrong integer on a redundant set moves
//!    the position by decimetres along a direction the other carrier phases contradict at the mm level.
//!    Code rows are not tested: their residuals are dominated by the code multipath this is about.
//! 3. **Confirmation over consecutive epochs** ([`FixConfirmation`]): the same integers (pair by pair, where
//!    the pairs of consecutive fixes overlap) must come out of N consecutive accepted searches before the
//!    fix is reported (the fix-and-hold idea of RTKLIB `manage_amb_LAMBDA` / demo5 `minfix`, applied to the
//!    reporting rather than the state). A float solution drifting across a pull-in boundary produces integers
//!    that change from epoch to epoch; those never reach the output.

use rtkwave_kalman::faer::MatRef;
use rtkwave_kalman::{AmbiguityKey, DdAmbiguity};

/// Number of position unknowns that the fixed carrier phases must determine before they become redundant.
pub const POSITION_UNKNOWNS: usize = 3;

/// Carrier-phase redundancy of a fix of `n_fixed` DD ambiguities: q − 3 (rule 1 of the module docs); negative
/// when the fixed phases cannot even determine the position.
pub fn fixed_redundancy(n_fixed: usize) -> i64 {
    n_fixed as i64 - POSITION_UNKNOWNS as i64
}

/// The largest |v_i| / σ_i over the carrier-phase rows of the fixed solution (rule 2 of the module docs, RTKLIB
/// `valpos`), with its row index, or `None` when no row is a phase row.
///
/// - `innovation`: δy = y − h(x₀) per row (the measurement model of the last float update);
/// - `h`: its design matrix (rows × states), `r`: its measurement covariance (σ_i² = R_ii);
/// - `x_prior`: the state x₀ the model was linearised at; `x_fixed`: the fixed state x̌;
/// - `is_phase(i)`: whether row i is a carrier-phase DD.
pub fn max_normalized_fixed_residual(
    innovation: &[f64],
    h: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    x_prior: &[f64],
    x_fixed: &[f64],
    is_phase: impl Fn(usize) -> bool,
) -> Option<(f64, usize)> {
    let n = h.ncols().min(x_prior.len()).min(x_fixed.len());
    let rows = innovation.len().min(h.nrows()).min(r.nrows());
    worst_normalized(rows, r, is_phase, |i| {
        let mut v = innovation[i];
        for j in 0..n {
            let hij = h[(i, j)];
            if hij != 0.0 {
                v -= hij * (x_fixed[j] - x_prior[j]);
            }
        }
        v
    })
}

/// The largest |v_i| / √R_ii over the rows i < `rows` with `is_phase(i)`, `residual(i)` giving v_i (NaN for a
/// row that cannot be evaluated); infinity at the first row with a non-finite v_i or a non-positive variance.
fn worst_normalized(
    rows: usize,
    r: MatRef<'_, f64>,
    is_phase: impl Fn(usize) -> bool,
    residual: impl Fn(usize) -> f64,
) -> Option<(f64, usize)> {
    let mut worst: Option<(f64, usize)> = None;
    for i in (0..rows).filter(|&i| is_phase(i)) {
        let v = residual(i);
        let var = r[(i, i)];
        if var.is_nan() || var <= 0.0 || !v.is_finite() {
            return Some((f64::INFINITY, i));
        }
        let z = v.abs() / var.sqrt();
        if worst.is_none_or(|(w, _)| z > w) {
            worst = Some((z, i));
        }
    }
    worst
}

/// One design-matrix row by its nonzero entries, in ascending column order: a DD row has the 3 position
/// columns and, for carrier phase, its two single-difference ambiguity columns (+λ, −λ). The engine keeps one
/// per row of the float update, with the values it wrote into H, so the fixed-solution residuals need no pass
/// over H.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseRow {
    cols: [usize; 5],
    vals: [f64; 5],
    len: usize,
}

impl SparseRow {
    /// A DD row: `design` on the position columns 0, 1, 2 and, for carrier phase,
    /// `ambiguity = Some((col_s, value_s, col_r, value_r))` (both columns ≥ 3, distinct).
    pub fn dd(design: [f64; 3], ambiguity: Option<(usize, f64, usize, f64)>) -> SparseRow {
        match ambiguity {
            None => SparseRow { cols: [0, 1, 2, 0, 0], vals: [design[0], design[1], design[2], 0.0, 0.0], len: 3 },
            Some((a, va, b, vb)) => {
                let ((lo, vlo), (hi, vhi)) = if a <= b { ((a, va), (b, vb)) } else { ((b, vb), (a, va)) };
                SparseRow { cols: [0, 1, 2, lo, hi], vals: [design[0], design[1], design[2], vlo, vhi], len: 5 }
            }
        }
    }

    /// The columns, ascending.
    pub fn columns(&self) -> &[usize] {
        &self.cols[..self.len]
    }
}

/// The fixed-solution residual of one row, v = δy − Σ_j h_j (x̌_j − x₀_j), summed over the row's nonzero
/// entries in ascending column order: bit for bit the dense sum over every column of H, whose other terms are
/// 0 · Δx = 0. Every column of `row` must be an index of `x_prior` and `x_fixed`.
pub fn fixed_residual(dy: f64, row: &SparseRow, x_prior: &[f64], x_fixed: &[f64]) -> f64 {
    let mut v = dy;
    for (&j, &h) in row.cols[..row.len].iter().zip(&row.vals) {
        v -= h * (x_fixed[j] - x_prior[j]);
    }
    v
}

/// [`max_normalized_fixed_residual`] with H given by its rows' nonzero entries `rows[i]` (5 of ≈ 21 columns on
/// L1 + L2): the same result bit for bit when `rows` holds H's nonzeros.
pub fn max_normalized_fixed_residual_sparse(
    innovation: &[f64],
    r: MatRef<'_, f64>,
    x_prior: &[f64],
    x_fixed: &[f64],
    rows: &[SparseRow],
    is_phase: impl Fn(usize) -> bool,
) -> Option<(f64, usize)> {
    let n = x_prior.len().min(x_fixed.len());
    let m = innovation.len().min(r.nrows()).min(rows.len());
    worst_normalized(m, r, is_phase, |i| {
        let row = &rows[i];
        if row.columns().iter().any(|&j| j >= n) {
            return f64::NAN;
        }
        fixed_residual(innovation[i], row, x_prior, x_fixed)
    })
}

/// One fixed DD ambiguity remembered by [`FixConfirmation`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct FixedPair {
    satellite: AmbiguityKey,
    reference: AmbiguityKey,
    cycles: i64,
}

/// Rule 3 of the module docs: counts the consecutive epochs whose accepted integers agree with the previous
/// epoch's on every pair both contain (preallocated; no allocation per epoch).
#[derive(Debug, Clone)]
pub struct FixConfirmation {
    last: Vec<FixedPair>,
    next: Vec<FixedPair>,
    streak: u32,
}

impl FixConfirmation {
    /// Room for `capacity` DD ambiguities.
    pub fn with_capacity(capacity: usize) -> Self {
        FixConfirmation { last: Vec::with_capacity(capacity), next: Vec::with_capacity(capacity), streak: 0 }
    }

    /// Records this epoch's accepted fix (`pairs` with integers `fixed_cycles`) and returns the number of
    /// consecutive epochs (this one included) with mutually consistent integers.
    pub fn push(&mut self, pairs: &[DdAmbiguity], fixed_cycles: &[f64]) -> u32 {
        self.next.clear();
        for (a, &c) in pairs.iter().zip(fixed_cycles) {
            self.next.push(FixedPair { satellite: a.satellite, reference: a.reference, cycles: c.round() as i64 });
        }
        let consistent = self.streak > 0
            && self.next.iter().all(|p| {
                self.last
                    .iter()
                    .find(|q| q.satellite == p.satellite && q.reference == p.reference)
                    .is_none_or(|q| q.cycles == p.cycles)
            })
            && self
                .next
                .iter()
                .any(|p| self.last.iter().any(|q| q.satellite == p.satellite && q.reference == p.reference));
        self.streak = if consistent { self.streak.saturating_add(1) } else { 1 };
        std::mem::swap(&mut self.last, &mut self.next);
        self.streak
    }

    /// Forgets the history (an epoch without an accepted fix).
    pub fn reset(&mut self) {
        self.streak = 0;
        self.last.clear();
    }

    /// The current streak.
    pub fn streak(&self) -> u32 {
        self.streak
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rtkwave_kalman::faer::Mat;

    fn pair(s: u32, r: u32) -> DdAmbiguity {
        DdAmbiguity { satellite: AmbiguityKey(s), reference: AmbiguityKey(r), priority: 0.0 }
    }

    #[test]
    fn redundancy_counts_phases_beyond_the_position() {
        assert_eq!(fixed_redundancy(3), 0);
        assert_eq!(fixed_redundancy(5), 2);
        assert_eq!(fixed_redundancy(2), -1);
    }

    #[test]
    fn residual_test_sees_a_wrong_integer_on_a_redundant_set() {
        // 1-D position x (m), two phase rows y_i = x + λ N_i with λ = 0.19 m, prior x₀ = 0, N₀ = 0.
        // Observed: x = 0.05, N = (0, 0) → δy = (0.05, 0.05). Fixed state with N₂ wrongly 1 and x from row 1.
        let h = Mat::from_fn(2, 3, |i, j| match (i, j) {
            (_, 0) => 1.0,
            (0, 1) | (1, 2) => 0.19,
            _ => 0.0,
        });
        let r = Mat::from_fn(2, 2, |i, j| if i == j { 0.003f64.powi(2) } else { 0.0 });
        let dy = [0.05, 0.05];
        let x0 = [0.0, 0.0, 0.0];
        let right = [0.05, 0.0, 0.0];
        let (z, _) = max_normalized_fixed_residual(&dy, h.as_ref(), r.as_ref(), &x0, &right, |_| true).unwrap();
        assert!(z < 1e-9, "{z}");
        let wrong = [0.05, 0.0, 1.0];
        let (z, i) = max_normalized_fixed_residual(&dy, h.as_ref(), r.as_ref(), &x0, &wrong, |_| true).unwrap();
        // |0.05 − 0.05 − 0.19| / 0.003 = 63.3 σ on row 1.
        assert_eq!(i, 1);
        assert!((z - 0.19 / 0.003).abs() < 1e-9, "{z}");
        assert!(max_normalized_fixed_residual(&dy, h.as_ref(), r.as_ref(), &x0, &wrong, |_| false).is_none());
    }

    #[test]
    fn sparse_residual_test_equals_the_dense_one_bit_for_bit() {
        // DD rows as the engine fills them: 8 code rows (position columns only) and 8 phase rows (position and
        // two ambiguity columns ±λ), 3 + 9 states; prior and fixed states from a splitmix sequence.
        let mut seed = 11u64;
        let mut next = move || {
            seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (m, n, lambda) = (16, 12, 0.190_293_672_798_365);
        let mut h = Mat::<f64>::zeros(m, n);
        let mut rows = Vec::new();
        for i in 0..m {
            let design = [2.0 * next(), 2.0 * next(), 2.0 * next()];
            for j in 0..3 {
                h[(i, j)] = design[j];
            }
            if i < 8 {
                rows.push(SparseRow::dd(design, None));
            } else {
                let (a, b) = (3 + (i - 8 + 1) % 9, 3 + (i - 8 + 5) % 9);
                h[(i, a)] = lambda;
                h[(i, b)] = -lambda;
                rows.push(SparseRow::dd(design, Some((a, lambda, b, -lambda))));
            }
        }
        let r = Mat::from_fn(m, m, |i, j| if i == j { 1e-5 * (1.0 + i as f64) } else { 0.0 });
        for _ in 0..200 {
            let dy: Vec<f64> = (0..m).map(|_| next()).collect();
            let x0: Vec<f64> = (0..n).map(|_| 10.0 * next()).collect();
            let xf: Vec<f64> = x0.iter().map(|x| x + 0.1 * next()).collect();
            let phase = |i: usize| i >= 8;
            let dense = max_normalized_fixed_residual(&dy, h.as_ref(), r.as_ref(), &x0, &xf, phase);
            let sparse = max_normalized_fixed_residual_sparse(&dy, r.as_ref(), &x0, &xf, &rows, phase);
            assert_eq!(dense.map(|(z, i)| (z.to_bits(), i)), sparse.map(|(z, i)| (z.to_bits(), i)));
            for (i, row) in rows.iter().enumerate() {
                let mut v = dy[i];
                for j in 0..n {
                    v -= h[(i, j)] * (xf[j] - x0[j]);
                }
                assert_eq!(fixed_residual(dy[i], row, &x0, &xf).to_bits(), v.to_bits(), "row {i}");
            }
        }
    }

    #[test]
    fn confirmation_counts_consistent_epochs_and_restarts_on_a_change() {
        let mut c = FixConfirmation::with_capacity(8);
        let p = [pair(1, 9), pair(2, 9)];
        assert_eq!(c.push(&p, &[3.0, -2.0]), 1);
        assert_eq!(c.push(&p, &[3.0, -2.0]), 2);
        // A partial fix of a subset with the same integers continues the streak.
        assert_eq!(c.push(&p[..1], &[3.0]), 3);
        // A changed integer restarts it.
        assert_eq!(c.push(&p, &[4.0, -2.0]), 1);
        c.reset();
        assert_eq!(c.push(&p, &[4.0, -2.0]), 1);
        // Disjoint pairs (nothing to compare) restart it.
        assert_eq!(c.push(&[pair(5, 9)], &[1.0]), 1);
    }
}
