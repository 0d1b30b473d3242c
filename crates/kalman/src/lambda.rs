//! LAMBDA integer least squares: ǎ = argmin_{z ∈ Zⁿ} (â − z)ᵀ Q_â⁻¹ (â − z).
//!
//! Teunissen (1995, *J. Geodesy* 70:65–82) with the modified search of Chang, Yang & Zhou (2005, MLAMBDA,
//! *J. Geodesy* 79:552–565), in the formulation of de Jonge & Tiberius (1996, LGR-12):
//!
//! 1. Πᵀ Q_â Π = Lᵀ D L, L unit lower triangular, D diagonal, Π the permutation of symmetric minimum
//!    pivoting (Chang, Yang & Zhou 2005, §3.1: at each step of the factorisation, from the last row up, the
//!    smallest conditional variance left is taken as the pivot; `ltdl`, `pivot_min`). Z starts as Π.
//! 2. Integer Gauss transformations (|L_ij| ≤ ½ after rounding) and neighbour permutations whenever
//!    D_j + L²_{j+1,j} D_{j+1} < D_{j+1} give a unimodular Z with ẑ = Zᵀâ and Q_ẑ = ZᵀQ_âZ = Lᵀ D L (new L, D)
//!    nearly diagonal and D nearly sorted (an LLL-type reduction); done in the cheaper MLAMBDA order
//!    (Chang et al. 2005): lazy size reduction and symmetric pivoting, see `Lambda::reduction`.
//! 3. Depth-first search from the last component with Schnorr–Euchner zig-zag enumeration around the
//!    conditional estimates ẑ_{i|I} = ẑ_i + Σ_{j>i} L_{ji}(z_j − ẑ_{j|J}), shrinking the ellipsoid to the
//!    second-best squared norm found (MLAMBDA), for the two best candidates.
//! 4. Back-transformation ǎ = Z⁻ᵀ ž. Z⁻ᵀ is tracked alongside Z (each Gauss step G = I − μ e_i e_jᵀ gives
//!    Z⁻ᵀ ← Z⁻ᵀ (I + μ e_j e_iᵀ)), so the candidates are exact integers without a linear solve.
//!
//! Reported: the squared norms q₁ ≤ q₂, the ratio q₂/q₁ (Euler & Schaffrin 1991 ratio test; capped at
//! [`RATIO_MAX`] as RTKLIB does), and the bootstrapped success rate P_s = Π_i (2Φ(1/(2√d_i)) − 1) of the
//! decorrelated conditional variances d_i (Teunissen 1998), a sharp lower bound of the ILS success rate.
//!
//! The search runs on the fractional parts: â = round(â) + f (f = â − round(â), exact, |f| ≤ ½),
//! ẑ_f = Zᵀ f, ǎ = round(â) + Z⁻ᵀ ž_f. The ILS problem is invariant under the integer shift (the same
//! minimisers and norms), and ẑ_f loses no digits to |â| (10⁶–10⁷ cycles for real DD ambiguities) times
//! the entries of Z: with ẑ = Zᵀâ on the whole â the previous implementation returned, on a few very
//! ill-conditioned problems (n ≥ 24, σ ≥ 0.3 m in `tests/lambda.rs`), candidates that are not ILS
//! minimisers at all.
//!
//! All buffers are preallocated for `n_max`; [`Lambda::solve`] does not allocate.
//!
//! # Pivoting (session 5)
//!
//! On dual-frequency DD ambiguities (L1 and L2 of the same satellite pairs: nearly collinear columns) the
//! unpivoted LᵀDL leaves D far from the decreasing order that the reduction establishes, and the reduction
//! needs many permutations: on the UPC L1+L2 run (3 596 resolves, every epoch's last (â, Q_â) recorded,
//! mean n = 12.6) 96 permutations and 106 non-zero Gauss steps per solve without pivoting, 43 and 87 with
//! it. Instructions per solve on those recorded problems (`examples/profile dump_lambda{,_plain}`,
//! callgrind): 40 806 (no pivoting, the previous solver) → 32 934 (→ 33 118 with the search on the
//! fractional parts, above). The reduced basis is another one (so are D and the bootstrapped success rate
//! computed from it: on UPC every P_s is 1 to the last bit either way, and no 0.999 gate changes on the
//! recorded problems); the candidates are the same on all 3 596 (`dump_compare`), the norms equal to 8e-12
//! relative (2e-6 before the fractional shift); the four UPC `.pos` files are byte-identical.
//! [`Lambda::with_pivoting`]`(false)` keeps the unpivoted order: then L, D and Z are bit for bit those of
//! the previous implementation (`tests/lambda.rs`, against `tests/common/lambda_v1.rs`).
//!
//! The search's descent S[k, ..=k] = S[k+1, ..=k] + dz L[k+1, ..=k] runs on whole 4-wide chunks (rows of
//! stride pad4(n); the same elementwise arithmetic): 33 118 → 32 098 per recorded UPC solve, `lambda16`
//! 79 183 → 74 871.
//!
//! Session 5 in all, instructions per solve (`examples/profile`, callgrind, 1000 iterations minus 0):
//! `engine_lambda` 30 669 → 23 708, `engine_resolve` 44 991 → 38 030, `lambda8` 22 442 → 17 682,
//! `lambda16` 90 856 → 74 871, `lambda24` 292 046 → 184 171; recorded UPC problems 40 806 → 32 098.
//!
//! Not kept (measured): carrying ẑ_f through the reduction (ẑ_j −= μ ẑ_i per Gauss step, swaps) instead of
//! tracking Z, with Z formed on request by replaying a log of the steps: 32 098 → 32 330 per recorded UPC
//! solve, `lambda16` 74 871 → 76 711 (the scalar update and the log cost more than Z's 4-wide column
//! operation and the final ẑ = Zᵀ f). A wide-lane pre-transformation (N1 − N2 and N2 per satellite pair,
//! composed into Z, then the pivoted LᵀDL): on the recorded problems where the L1/L2 pairing is visible
//! (142 of 360 sampled) it cuts the permutations only from 74.6 to 66.5 per solve over pivoting alone, and
//! needs the pairing, which the solver does not know (prototype, not implemented).
//!
//! Layout (performance): L, Z and Z⁻ᵀ live in compact column-major buffers whose stride is n rounded up to a
//! multiple of 4 (not the capacity), rows n.. zero, so the Gauss column operations, the L column swap of a
//! permutation, the LᵀDL row updates and the back-transformation run on whole 4-wide chunks (one vector
//! multiply and add each). The arithmetic of the reduction is element for element that of the previous
//! implementation: without pivoting, L, D and Z bit-identical to it (`tests/lambda.rs`, against
//! `tests/common/lambda_v1.rs`). Instructions per
//! solve (callgrind, `examples/profile <workload> 1000` minus the set-up run with 0 iterations), before →
//! after: engine epoch `engine_lambda` (q = 12, capacity 96) 56.1k → 30.7k, `engine_resolve` 70.4k → 45.0k,
//! `lambda8` 37.2k → 22.4k, `lambda16` 148.9k → 90.9k, `lambda24` 441.3k → 292.0k. The reduction and the
//! LᵀDL are instantiated per chunk count (ld/4 = 1..8 known at compile time: fully unrolled column
//! operations; a run-time count beyond), and the permutation's row update takes two columns per AVX2 vector
//! in the AVX2 instantiation (the same roundings; the portable one is checked against it bit for bit).
//!
//! Tried and measured, not kept (callgrind, `examples/profile`, per solve): L row-major (the permutation's
//! row update on two contiguous rows, 4-wide; bit-identical) costs more than it saves, because the Gauss
//! column operation and the column swap become one strided entry per row: `lambda16` 90.9k → 98.2k,
//! `engine_lambda` 30.7k → 31.9k; four columns per AVX2 step in the row update (unpack of two pair
//! registers): 90.9k → 91.1k and 30.7k → 31.0k.

use std::sync::OnceLock;

use faer::MatRef;

use crate::dense::Buf;
use crate::error::{check_finite, KalmanError, Result};
use crate::stats::erf_nonnegative;

/// Upper bound reported for the ratio q₂/q₁ (RTKLIB caps its output ratio at 999.9 as well).
pub const RATIO_MAX: f64 = 999.9;

/// Summary of one integer least-squares solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IlsSummary {
    /// Number of ambiguities.
    pub n: usize,
    /// Squared norms ‖â − ǎ_k‖²_Q of the best (k = 0) and second-best (k = 1) candidates.
    pub squared_norms: [f64; 2],
    /// Ratio q₂/q₁ (≥ 1; capped at [`RATIO_MAX`]).
    pub ratio: f64,
    /// Bootstrapped success rate of the decorrelated ambiguities, P_s = Π (2Φ(1/(2√d_i)) − 1).
    pub bootstrap_success_rate: f64,
    /// Search iterations spent.
    pub iterations: usize,
}

/// Bootstrapped success rate P_s = Π_i (2Φ(1/(2√d_i)) − 1) for conditional variances d_i (cycles²).
///
/// Each factor is 2Φ(x) − 1 = erf(x/√2) = erf(1/√(8 d_i)), evaluated by [`crate::stats::erf_nonnegative`]
/// (exactly 1 for d_i < 1/288, where 1 − erf < ½ ulp(1)).
pub fn bootstrap_success_rate(conditional_variances: &[f64]) -> f64 {
    conditional_variances.iter().map(|&d| erf_nonnegative(0.5 / (2.0 * d).sqrt())).product()
}

/// LAMBDA solver with preallocated buffers.
#[derive(Debug, Clone)]
pub struct Lambda {
    n: usize,
    max_iterations: usize,
    /// Column stride of `l`, `z`, `w` in this solve: n rounded up to a multiple of 4 ([`pad4`]); rows
    /// n..ld of every used column are zero, so column operations run on whole 4-wide chunks.
    ld: usize,
    /// L, column-major with stride `ld` (capacity pad4(n_max)²).
    l: Vec<f64>,
    d: Vec<f64>,
    /// Z and W = Z⁻ᵀ by physical columns (stride `ld`): logical column j is physical column `zcol[j]` (a
    /// neighbour permutation swaps the two indices, the same for both, instead of the columns).
    z: Vec<f64>,
    w: Vec<f64>,
    zcol: Vec<usize>,
    /// Symmetric minimum pivoting in the LᵀDL (see [`Lambda::with_pivoting`]).
    pivoting: bool,
    /// The LᵀDL's permutation: position j of the permuted problem holds ambiguity `perm[j]` of â.
    perm: Vec<usize>,
    /// Z and Z⁻ᵀ in logical order, formed on request after a solve.
    z_out: OnceLock<Vec<f64>>,
    w_out: OnceLock<Vec<f64>>,
    /// ẑ_f = Zᵀ f of the fractional parts f = â − round(â) (exact), which the search runs on.
    zhat: Vec<f64>,
    /// round(â) and f = â − round(â) of the last solve (â = round(â) + f exactly).
    shift: Vec<f64>,
    frac: Vec<f64>,
    /// ẑ = Zᵀ â, formed on request after a solve.
    zhat_out: OnceLock<Vec<f64>>,
    /// Search: S row-major (row k holds the partial sums of level k), and L row-major (row k = L[k, ..k]),
    /// both with row stride `ld` (capacity pad4(n_max)²).
    s: Vec<f64>,
    lrow: Vec<f64>,
    dist: Vec<f64>,
    zb: Vec<f64>,
    zc: Vec<f64>,
    step: Vec<f64>,
    cand: Buf,
    fixed: Buf,
    /// Back-transformation accumulators (2 × pad4(n_max)).
    acc: Vec<f64>,
}

impl Lambda {
    /// Solver for up to `n_max` ambiguities; the search gives up after `max_iterations` steps.
    pub fn with_capacity(n_max: usize, max_iterations: usize) -> Self {
        let n = n_max.max(1);
        let np = pad4(n);
        Self {
            n: 0,
            max_iterations,
            ld: np,
            l: vec![0.0; np * np],
            d: vec![0.0; n],
            z: vec![0.0; np * np],
            w: vec![0.0; np * np],
            zcol: (0..n).collect(),
            pivoting: true,
            perm: (0..n).collect(),
            z_out: OnceLock::new(),
            w_out: OnceLock::new(),
            zhat: vec![0.0; n],
            shift: vec![0.0; n],
            frac: vec![0.0; n],
            zhat_out: OnceLock::new(),
            s: vec![0.0; np * np],
            lrow: vec![0.0; np * np],
            dist: vec![0.0; n],
            zb: vec![0.0; n],
            zc: vec![0.0; n],
            step: vec![0.0; n],
            cand: Buf::new(n, 2),
            fixed: Buf::new(n, 2),
            acc: vec![0.0; 2 * np],
        }
    }

    /// Whether the LᵀDL orders the ambiguities by symmetric minimum pivoting (default: yes; see the module
    /// docs). Without it the ambiguities are reduced in the order given, as in the LAMBDA of de Jonge &
    /// Tiberius (1996) and RTKLIB: the same integer answer, another reduced basis.
    pub fn with_pivoting(mut self, pivoting: bool) -> Self {
        self.pivoting = pivoting;
        self
    }

    /// Capacity (maximum n).
    pub fn capacity(&self) -> usize {
        self.d.len()
    }

    /// Solves the ILS problem for float ambiguities `a_hat` (cycles) with covariance `q` (n × n, cycles²,
    /// symmetric positive definite; the symmetric part is used).
    pub fn solve(&mut self, a_hat: &[f64], q: MatRef<'_, f64>) -> Result<IlsSummary> {
        self.solve_with(a_hat, q, false)
    }

    /// [`Lambda::solve`], optionally on the portable instantiation even when the CPU has AVX2 (tests).
    #[inline(always)]
    fn solve_with(&mut self, a_hat: &[f64], q: MatRef<'_, f64>, portable: bool) -> Result<IlsSummary> {
        let n = a_hat.len();
        if n == 0 {
            return Err(KalmanError::DimensionMismatch {
                what: "LAMBDA ambiguity count (must be >= 1)",
                expected: 1,
                got: 0,
            });
        }
        if n > self.capacity() {
            return Err(KalmanError::CapacityExceeded {
                what: "LAMBDA ambiguities",
                capacity: self.capacity(),
                requested: n,
            });
        }
        if q.nrows() != n || q.ncols() != n {
            return Err(KalmanError::DimensionMismatch {
                what: "LAMBDA Q_a size vs a_hat length",
                expected: n,
                got: q.nrows(),
            });
        }
        check_finite("LAMBDA a_hat", a_hat)?;
        // Q_â is checked for non-finite entries inside `ltdl` (before any use of it).
        self.n = n;
        let (norms, iterations) = self.run(a_hat, q, portable)?;
        let ratio = if norms[0] > 0.0 { (norms[1] / norms[0]).min(RATIO_MAX) } else { RATIO_MAX };
        Ok(IlsSummary {
            n,
            squared_norms: norms,
            ratio,
            bootstrap_success_rate: bootstrap_success_rate(&self.d[..n]),
            iterations,
        })
    }

    /// Best integer candidate ǎ₁ (cycles) of the last solve.
    pub fn best(&self) -> &[f64] {
        self.fixed.col(0, self.n)
    }

    /// Second-best integer candidate ǎ₂ of the last solve.
    pub fn second(&self) -> &[f64] {
        self.fixed.col(1, self.n)
    }

    /// The decorrelating transformation Z (n × n, integer, |det Z| = 1) of the last solve: ẑ = Zᵀ â.
    /// Formed on the first call after a solve (one allocation).
    pub fn z_matrix(&self) -> MatRef<'_, f64> {
        let (n, ld) = (self.n, self.ld);
        let z = self.z_out.get_or_init(|| {
            let mut out = vec![0.0; n * n];
            for j in 0..n {
                let c = self.zcol[j] * ld;
                out[j * n..(j + 1) * n].copy_from_slice(&self.z[c..c + n]);
            }
            out
        });
        MatRef::from_column_major_slice(z, n, n)
    }

    /// Z⁻ᵀ (n × n, integer) of the last solve: â = Z⁻ᵀ ẑ. Formed on the first call after a solve (one
    /// allocation).
    pub fn z_inverse_transpose(&self) -> MatRef<'_, f64> {
        let (n, ld) = (self.n, self.ld);
        let w = self.w_out.get_or_init(|| {
            let mut out = vec![0.0; n * n];
            for j in 0..n {
                let c = self.zcol[j] * ld;
                out[j * n..(j + 1) * n].copy_from_slice(&self.w[c..c + n]);
            }
            out
        });
        MatRef::from_column_major_slice(w, n, n)
    }

    /// Decorrelated float ambiguities ẑ = Zᵀ â. Formed on the first call after a solve (one allocation; the
    /// search itself runs on Zᵀ (â − round(â)), see [`Lambda::solve`]'s module docs).
    pub fn decorrelated_float(&self) -> &[f64] {
        let (n, ld) = (self.n, self.ld);
        self.zhat_out.get_or_init(|| {
            (0..n)
                .map(|j| {
                    let c = self.zcol[j] * ld;
                    self.z[c..c + n].iter().zip(self.shift.iter().zip(&self.frac)).map(|(z, (r, f))| z * (r + f)).sum()
                })
                .collect()
        })
    }

    /// Conditional variances d_i of the decorrelated ambiguities (Q_ẑ = Lᵀ diag(d) L).
    pub fn conditional_variances(&self) -> &[f64] {
        &self.d[..self.n]
    }

    /// Unit lower-triangular factor L of the decorrelated covariance.
    pub fn decorrelated_factor(&self) -> MatRef<'_, f64> {
        let (n, ld) = (self.n, self.ld);
        let len = if n == 0 { 0 } else { (n - 1) * ld + n };
        MatRef::from_column_major_slice_with_stride(&self.l[..len], n, n, ld)
    }

    /// LᵀDL, reduction, search and back-transformation; the AVX2 instantiation when the CPU has it (the
    /// same operations in the same order: bit-identical results, `floor` becomes one instruction).
    fn run(&mut self, a_hat: &[f64], q: MatRef<'_, f64>, portable: bool) -> Result<([f64; 2], usize)> {
        #[cfg(target_arch = "x86_64")]
        if !portable && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of `run_avx2`.
            return unsafe { self.run_avx2(a_hat, q) };
        }
        self.run_inline::<false>(a_hat, q)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2(&mut self, a_hat: &[f64], q: MatRef<'_, f64>) -> Result<([f64; 2], usize)> {
        self.run_inline::<true>(a_hat, q)
    }

    /// `AVX`: called from the AVX2 instantiation (AVX2 intrinsics allowed).
    #[inline(always)]
    fn run_inline<const AVX: bool>(&mut self, a_hat: &[f64], q: MatRef<'_, f64>) -> Result<([f64; 2], usize)> {
        let n = self.n;
        let ld = pad4(n);
        self.ld = ld;
        let _ = self.z_out.take();
        let _ = self.w_out.take();
        let _ = self.zhat_out.take();
        match ld / 4 {
            1 => self.decorrelate::<1, AVX>(q)?,
            2 => self.decorrelate::<2, AVX>(q)?,
            3 => self.decorrelate::<3, AVX>(q)?,
            4 => self.decorrelate::<4, AVX>(q)?,
            5 => self.decorrelate::<5, AVX>(q)?,
            6 => self.decorrelate::<6, AVX>(q)?,
            7 => self.decorrelate::<7, AVX>(q)?,
            8 => self.decorrelate::<8, AVX>(q)?,
            _ => self.decorrelate::<0, AVX>(q)?,
        }
        // â = round(â) + f (f exact, |f| ≤ ½) and ẑ_f = Zᵀ f: the ILS problem is the same up to the integer
        // shift round(â) (ǎ = round(â) + ǎ_f, the same norms), and ẑ_f has no digits lost to |â| (≈ 10⁶–10⁷
        // cycles for real DD ambiguities) times the entries of Z.
        for ((r, f), &a) in self.shift[..n].iter_mut().zip(&mut self.frac[..n]).zip(a_hat) {
            *r = a.round();
            *f = a - *r;
        }
        for j in 0..n {
            let c = self.zcol[j] * ld;
            self.zhat[j] = self.z[c..c + n].iter().zip(&self.frac[..n]).map(|(z, f)| z * f).sum();
        }
        let (norms, iterations) = self.search()?;
        // ǎ = Z⁻ᵀ ž (logical column k of W is physical column zcol[k]).
        // Accumulated column by column over whole 4-wide chunks: per row the same sum as the dot product
        // Σ_k W_{i,zcol[k]} ž_k (from −0.0, in k order).
        let (acc0, acc1) = self.acc[..2 * ld].split_at_mut(ld);
        acc0.fill(-0.0);
        acc1.fill(-0.0);
        let (c0, c1) = (self.cand.col(0, n), self.cand.col(1, n));
        for k in 0..n {
            let w = &self.w[self.zcol[k] * ld..(self.zcol[k] + 1) * ld];
            let (u0, u1) = (c0[k], c1[k]);
            // SAFETY: the three pointers cover ld values each (distinct buffers); ld is a multiple of 4.
            unsafe { chunk_axpy2(acc0.as_mut_ptr(), acc1.as_mut_ptr(), w.as_ptr(), u0, u1, ld / 4) };
        }
        for i in 0..n {
            let r = self.shift[i];
            self.fixed.set(i, 0, acc0[i].round() + r);
            self.fixed.set(i, 1, acc1[i].round() + r);
        }
        Ok((norms, iterations))
    }

    /// LᵀDL of Q_â and the reduction, for `C` = ld/4 chunks per column (0: any, at run time).
    #[inline(always)]
    fn decorrelate<const C: usize, const AVX: bool>(&mut self, q: MatRef<'_, f64>) -> Result<()> {
        let perm = if self.pivoting { Some(&mut self.perm[..]) } else { None };
        ltdl::<C>(q, &mut self.l, self.ld, &mut self.d, &mut self.s, perm)?;
        self.reduction::<C, AVX>();
        Ok(())
    }

    /// Integer Gauss transformation making |L_ij| ≤ ½ (column j, pivot row i > j).
    ///
    /// The column operations run on whole 4-row chunks (the compiler's 4-wide vectors): Z and W over the
    /// padded column (rows n..ld zero and staying zero), L_j −= μ L_i over the whole column as well when the
    /// chunk count `C` = ld/4 is a compile-time constant (fully unrolled), else from the chunk holding row i
    /// (`C` = 0): rows above i of L_i are zero, and x + (−μ)·0 = x. Element for element the same arithmetic
    /// as before.
    #[inline(always)]
    fn gauss<const C: usize>(&mut self, i: usize, j: usize) {
        let ld = self.ld;
        // SAFETY (all raw accesses below): i, j < n ≤ ld and every buffer holds at least ld² values
        // (checked in `reduction`); the two columns of each pair are distinct (i ≠ j, so zcol[i] ≠ zcol[j]).
        let mu = (unsafe { *self.l.get_unchecked(i + j * ld) } + 0.5).floor();
        if mu != 0.0 {
            // L_j −= μ L_i (rows i..n), Z_j −= μ Z_i, W_i += μ W_j (Z and W on their physical columns).
            let (zi, zj) = unsafe { (*self.zcol.get_unchecked(i), *self.zcol.get_unchecked(j)) };
            let chunks = if C == 0 { ld / 4 } else { C };
            unsafe {
                let c0 = if C == 0 { i / 4 } else { 0 };
                let lp = self.l.as_mut_ptr();
                chunk_axpy(lp.add(j * ld + 4 * c0), lp.add(i * ld + 4 * c0), -mu, chunks - c0);
                let zp = self.z.as_mut_ptr();
                chunk_axpy(zp.add(zj * ld), zp.add(zi * ld), -mu, chunks);
                let wp = self.w.as_mut_ptr();
                chunk_axpy(wp.add(zi * ld), wp.add(zj * ld), mu, chunks);
            }
        }
    }

    /// Permutes j and j+1, updating L and D (de Jonge & Tiberius 1996, eqs. 3.19–3.21).
    #[inline(always)]
    fn perm<const C: usize, const AVX: bool>(&mut self, j: usize, del: f64) {
        let ld = self.ld;
        let lp = self.l.as_mut_ptr();
        // SAFETY (all raw accesses below): row and column indices are < n ≤ ld and L holds ld² values
        // (checked in `reduction`), so every index is in bounds; swapped columns are distinct.
        let at = |i: usize, c: usize| i + c * ld;
        let l10 = unsafe { *lp.add(at(j + 1, j)) };
        let (dj, dj1) = unsafe { (*self.d.get_unchecked(j), *self.d.get_unchecked(j + 1)) };
        let eta = dj / del;
        let lam = dj1 * l10 / del;
        unsafe {
            *self.d.get_unchecked_mut(j) = eta * dj1;
            *self.d.get_unchecked_mut(j + 1) = del;
        }
        #[cfg(target_arch = "x86_64")]
        if AVX {
            // SAFETY: AVX = true only in `run_avx2` (the CPU has AVX2); indices as below.
            unsafe { perm_rows_avx2(lp.add(j), ld, j, l10, eta, lam) };
        }
        if !AVX || cfg!(not(target_arch = "x86_64")) {
            for k in 0..j {
                unsafe {
                    let a0 = *lp.add(at(j, k));
                    let a1 = *lp.add(at(j + 1, k));
                    *lp.add(at(j, k)) = -l10 * a0 + a1;
                    *lp.add(at(j + 1, k)) = eta * a0 + lam * a1;
                }
            }
        }
        // Swap rows j+2..n of columns j and j+1 as whole chunks from the one holding row j (rows above j
        // are zero in both), then set the 2 × 2 diagonal block: [1, 0; λ, 1] in (j, j+1).
        unsafe {
            let c0 = if C == 0 { j / 4 } else { 0 };
            let chunks = if C == 0 { ld / 4 } else { C };
            chunk_swap(lp.add(at(4 * c0, j)), lp.add(at(4 * c0, j + 1)), chunks - c0);
            *lp.add(at(j, j)) = 1.0;
            *lp.add(at(j + 1, j)) = lam;
            *lp.add(at(j, j + 1)) = 0.0;
            *lp.add(at(j + 1, j + 1)) = 1.0;
        }
        self.zcol.swap(j, j + 1);
    }

    /// Decorrelation (reduction) in the MLAMBDA form (Chang, Yang & Zhou 2005, §3): before each swap test
    /// only L_{k+1,k} is size-reduced; after a swap at k the pair (k+1, k+2), whose D_{k+1} changed, is
    /// revisited instead of restarting from the end (symmetric pivoting); a final pass size-reduces every
    /// L_ij. The result satisfies the same conditions as the LAMBDA reduction of de Jonge & Tiberius (1996):
    /// |L_ij| ≤ ½ and D_k + L²_{k+1,k} D_{k+1} ≥ D_{k+1} − 1e-6 for every k. Z, Z⁻ᵀ start from the identity.
    ///
    /// `C` = ld/4 as a compile-time constant (the column operations fully unrolled), or 0 (any ld).
    #[inline(always)]
    fn reduction<const C: usize, const AVX: bool>(&mut self) {
        let (n, ld) = (self.n, self.ld);
        assert!(C == 0 || 4 * C == ld, "reduction: chunk count");
        assert!(
            n <= ld
                && ld.is_multiple_of(4)
                && self.l.len() >= ld * ld
                && self.z.len() >= ld * ld
                && self.w.len() >= ld * ld
                && self.zcol.len() >= n
                && self.d.len() >= n,
            "reduction: capacity"
        );
        // Z = W = Π (the LᵀDL's permutation: column j is e_perm[j]; Π⁻ᵀ = Π), or the identity.
        for b in [&mut self.z, &mut self.w] {
            b[..n * ld].fill(0.0);
            for j in 0..n {
                let i = if self.pivoting { self.perm[j] } else { j };
                b[j * ld + i] = 1.0;
            }
        }
        for (j, c) in self.zcol[..n].iter_mut().enumerate() {
            *c = j;
        }
        if n < 2 {
            return;
        }
        let mut k = n as isize - 2;
        while k >= 0 {
            let ku = k as usize;
            self.gauss::<C>(ku + 1, ku);
            // SAFETY: ku + 1 < n (checked above against the capacities).
            let (l10, d0, d1) = unsafe {
                (*self.l.get_unchecked(ku + 1 + ku * ld), *self.d.get_unchecked(ku), *self.d.get_unchecked(ku + 1))
            };
            let del = d0 + l10 * l10 * d1;
            if del + 1e-6 < d1 {
                self.perm::<C, AVX>(ku, del);
                if ku + 2 < n {
                    k += 1;
                }
            } else {
                k -= 1;
            }
        }
        for j in (0..n - 1).rev() {
            for i in (j + 1)..n {
                self.gauss::<C>(i, j);
            }
        }
    }

    /// MLAMBDA search for the two best candidates (in z space); returns sorted norms and iterations.
    ///
    /// The partial sums S and the rows of L are kept row-major, so that descending one level updates one
    /// contiguous row: S[k, ..=k] = S[k+1, ..=k] + (z_{k+1} − ẑ_{k+1|K}) L[k+1, ..=k].
    #[inline(always)]
    fn search(&mut self) -> Result<([f64; 2], usize)> {
        let n = self.n;
        let sgn = |x: f64| if x <= 0.0 { -1.0 } else { 1.0 };
        let ldl = self.ld;
        let ld = ldl;
        assert!(self.lrow.len() >= n * ld && self.s.len() >= n * ld, "search: capacity");
        {
            let (lr, l) = (&mut self.lrow[..n * ld], &self.l[..]);
            assert!(l.len() >= n * ldl, "search: capacity");
            for k in 0..n {
                for (i, v) in lr[k * ld..k * ld + k].iter_mut().enumerate() {
                    // SAFETY: k + i·ld < n·ld ≤ the length of L (asserted above).
                    *v = unsafe { *l.get_unchecked(k + i * ldl) };
                }
            }
        }
        let s = &mut self.s[..n * ld];
        s[(n - 1) * ld..].fill(0.0);
        let sp = s.as_mut_ptr();
        let lp = self.lrow.as_ptr();
        let (d, dist, zb, zc, step, zhat) = (
            &self.d[..n],
            &mut self.dist[..n],
            &mut self.zb[..n],
            &mut self.zc[..n],
            &mut self.step[..n],
            &self.zhat[..n],
        );
        let mut norms = [f64::INFINITY; 2];
        let mut found = 0usize;
        let mut imax = 0usize;
        let mut maxdist = f64::INFINITY;
        let mut k = n - 1;
        dist[k] = 0.0;
        zb[k] = zhat[k];
        zc[k] = (zb[k] + 0.5).floor();
        let mut y = zb[k] - zc[k];
        step[k] = sgn(y);
        let mut it = 0usize;
        let mut done = false;
        while it < self.max_iterations {
            it += 1;
            let newdist = dist[k] + y * y / d[k];
            if newdist < maxdist {
                if k != 0 {
                    k -= 1;
                    dist[k] = newdist;
                    let dz = zc[k + 1] - zb[k + 1];
                    // S[k, ..=k] = S[k+1, ..=k] + dz L[k+1, ..=k] over whole 4-wide chunks (elementwise the same
                    // b + dz·l; the entries past k of row k are never read, so the stale ones the last chunk
                    // mixes in do not matter).
                    // SAFETY: rows k, k+1 < n of stride ld in S and in lrow (n·ld values, asserted above);
                    // the chunks end at pad4(k + 1) ≤ ld within each row; S and lrow are distinct buffers.
                    let sk = unsafe {
                        let (x, b, l) = (
                            sp.add(k * ld).cast::<[f64; 4]>(),
                            sp.add((k + 1) * ld).cast::<[f64; 4]>(),
                            lp.add((k + 1) * ld).cast::<[f64; 4]>(),
                        );
                        for c in 0..(k + 4) / 4 {
                            let (u, v) = (b.add(c).read(), l.add(c).read());
                            x.add(c).write([u[0] + dz * v[0], u[1] + dz * v[1], u[2] + dz * v[2], u[3] + dz * v[3]]);
                        }
                        *sp.add(k * ld + k)
                    };
                    zb[k] = zhat[k] + sk;
                    zc[k] = (zb[k] + 0.5).floor();
                    y = zb[k] - zc[k];
                    step[k] = sgn(y);
                } else {
                    if found < 2 {
                        self.cand.col_mut(found, n).copy_from_slice(zc);
                        norms[found] = newdist;
                        found += 1;
                        if found == 2 {
                            imax = if norms[0] > norms[1] { 0 } else { 1 };
                            maxdist = norms[imax];
                        }
                    } else if newdist < norms[imax] {
                        self.cand.col_mut(imax, n).copy_from_slice(zc);
                        norms[imax] = newdist;
                        imax = if norms[0] > norms[1] { 0 } else { 1 };
                        maxdist = norms[imax];
                    }
                    zc[0] += step[0];
                    y = zb[0] - zc[0];
                    step[0] = -step[0] - sgn(step[0]);
                }
            } else {
                if k == n - 1 {
                    done = true;
                    break;
                }
                k += 1;
                zc[k] += step[k];
                y = zb[k] - zc[k];
                step[k] = -step[k] - sgn(step[k]);
            }
        }
        if !done || found < 2 {
            return Err(KalmanError::SearchFailed { found, iterations: it });
        }
        if norms[0] > norms[1] {
            norms.swap(0, 1);
            for i in 0..n {
                let a = self.cand.get(i, 0);
                self.cand.set(i, 0, self.cand.get(i, 1));
                self.cand.set(i, 1, a);
            }
        }
        Ok((norms, it))
    }
}

/// n rounded up to a multiple of 4 (the column stride of the reduction's buffers).
#[inline(always)]
fn pad4(n: usize) -> usize {
    n.div_ceil(4) * 4
}

/// x ← x + a·y over `chunks` chunks of 4 values (elementwise `x + a * y`, bit-exact; straight-line 4-wide
/// code that the compiler turns into one vector multiply and add per chunk).
///
/// # Safety
/// `x` and `y` valid for `4 · chunks` values each, and not overlapping.
#[inline(always)]
unsafe fn chunk_axpy(x: *mut f64, y: *const f64, a: f64, chunks: usize) {
    let (x, y) = (x.cast::<[f64; 4]>(), y.cast::<[f64; 4]>());
    for c in 0..chunks {
        // SAFETY: c < chunks (caller's contract); [f64; 4] has the alignment of f64.
        unsafe {
            let (u, v) = (x.add(c).read(), y.add(c).read());
            x.add(c).write([u[0] + a * v[0], u[1] + a * v[1], u[2] + a * v[2], u[3] + a * v[3]]);
        }
    }
}

/// The row update of a permutation at j (de Jonge & Tiberius 1996, eq. 3.20) for columns k < j:
/// (L_jk, L_{j+1,k}) ← (−L_{j+1,j} L_jk + L_{j+1,k}, η L_jk + λ L_{j+1,k}), two columns per 256-bit vector:
/// [a, b] of column k and of k+1 in one register, lanes (−l₁₀·a + 1·b, η·a + λ·b) — the same roundings as
/// the scalar form (1·b = b exactly).
///
/// # Safety
/// The CPU supports AVX2; `p` points at row j of column 0 of L (stride `ld`), rows j, j+1 of columns 0..j
/// in bounds.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn perm_rows_avx2(p: *mut f64, ld: usize, j: usize, l10: f64, eta: f64, lam: f64) {
    use core::arch::x86_64::*;
    let c0 = _mm256_setr_pd(-l10, eta, -l10, eta);
    let c1 = _mm256_setr_pd(1.0, lam, 1.0, lam);
    let mut k = 0;
    // SAFETY (raw accesses): k + 1 < j for the pairs, k < j for the last one (caller's contract).
    unsafe {
        while k + 2 <= j {
            let (pa, pb) = (p.add(k * ld), p.add((k + 1) * ld));
            let v = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(_mm_loadu_pd(pa)), _mm_loadu_pd(pb));
            let a = _mm256_movedup_pd(v);
            let b = _mm256_permute_pd::<0b1111>(v);
            let r = _mm256_add_pd(_mm256_mul_pd(c0, a), _mm256_mul_pd(c1, b));
            _mm_storeu_pd(pa, _mm256_castpd256_pd128(r));
            _mm_storeu_pd(pb, _mm256_extractf128_pd::<1>(r));
            k += 2;
        }
        if k < j {
            let pa = p.add(k * ld);
            let v = _mm_loadu_pd(pa);
            let a = _mm_movedup_pd(v);
            let b = _mm_permute_pd::<0b11>(v);
            let r = _mm_add_pd(_mm_mul_pd(_mm256_castpd256_pd128(c0), a), _mm_mul_pd(_mm256_castpd256_pd128(c1), b));
            _mm_storeu_pd(pa, r);
        }
    }
}

/// x ← x + y·a and u ← u + y·b over `chunks` chunks of 4 values (as [`chunk_axpy`]).
///
/// # Safety
/// `x`, `u` and `y` valid for `4 · chunks` values each, and not overlapping.
#[inline(always)]
unsafe fn chunk_axpy2(x: *mut f64, u: *mut f64, y: *const f64, a: f64, b: f64, chunks: usize) {
    let (x, u, y) = (x.cast::<[f64; 4]>(), u.cast::<[f64; 4]>(), y.cast::<[f64; 4]>());
    for c in 0..chunks {
        // SAFETY: c < chunks (caller's contract).
        unsafe {
            let (p, q, v) = (x.add(c).read(), u.add(c).read(), y.add(c).read());
            x.add(c).write([p[0] + v[0] * a, p[1] + v[1] * a, p[2] + v[2] * a, p[3] + v[3] * a]);
            u.add(c).write([q[0] + v[0] * b, q[1] + v[1] * b, q[2] + v[2] * b, q[3] + v[3] * b]);
        }
    }
}

/// Swaps `chunks` chunks of 4 values between `x` and `y`.
///
/// # Safety
/// As for [`chunk_axpy`].
#[inline(always)]
unsafe fn chunk_swap(x: *mut f64, y: *mut f64, chunks: usize) {
    let (x, y) = (x.cast::<[f64; 4]>(), y.cast::<[f64; 4]>());
    for c in 0..chunks {
        // SAFETY: c < chunks (caller's contract).
        unsafe {
            let (u, v) = (x.add(c).read(), y.add(c).read());
            x.add(c).write(v);
            y.add(c).write(u);
        }
    }
}

/// Lᵀ D L factorisation Q = Lᵀ diag(d) L (L unit lower triangular), from the last row up
/// (de Jonge & Tiberius 1996, §3.3). Uses the symmetric part of `q`.
///
/// Worked row-major in `scratch` (row stride ld = [`pad4`](n), ld² values; row j of L is contiguous, so the
/// updates L[j, ..=j] −= (L_ij L[i, ..=j]) d_i run as 4-wide vector operations over whole chunks, the
/// entries past column j of row j being unused), then stored column-major in `l` (stride `ld`, rows n..ld
/// and the upper triangle zero).
#[inline(always)]
pub(crate) fn ltdl<const C: usize>(
    q: MatRef<'_, f64>,
    l: &mut [f64],
    ld: usize,
    d: &mut [f64],
    scratch: &mut [f64],
    mut perm: Option<&mut [usize]>,
) -> Result<()> {
    let n = q.nrows();
    assert!(
        q.ncols() == n
            && (C == 0 || 4 * C == ld)
            && ld >= pad4(n)
            && ld.is_multiple_of(4)
            && scratch.len() >= ld * ld
            && l.len() >= ld * n
            && d.len() >= n
            && perm.as_ref().is_none_or(|p| p.len() >= n),
        "ltdl: capacity"
    );
    if let Some(p) = perm.as_deref_mut() {
        for (j, v) in p[..n].iter_mut().enumerate() {
            *v = j;
        }
    }
    let a = &mut scratch[..ld * ld];
    // A = sym(Q), lower triangle, row-major. The sum of all q_ij + q_ji is finite unless an entry is not
    // (or the sum overflows): only then is Q_â scanned for the non-finite entry to report.
    let mut sum = 0.0;
    if q.row_stride() == 1 {
        let (qp, cs) = (q.as_ptr(), q.col_stride());
        for j in 0..n {
            for i in j..n {
                // SAFETY: i, j < n = the size of q, unit row stride and column stride `cs`.
                let t = unsafe { *qp.offset(i as isize + j as isize * cs) + *qp.offset(j as isize + i as isize * cs) };
                sum += t;
                // SAFETY: i·ld + j < ld² (asserted above).
                unsafe { *a.get_unchecked_mut(i * ld + j) = 0.5 * t };
            }
        }
    } else {
        for j in 0..n {
            for i in j..n {
                // SAFETY: i, j < n = the size of q.
                let t = unsafe { *q.get_unchecked(i, j) + *q.get_unchecked(j, i) };
                sum += t;
                a[i * ld + j] = 0.5 * t;
            }
        }
    }
    if !f64::is_finite(sum) {
        crate::dense::check_finite_view("LAMBDA Q_a", q)?;
    }
    let ap = a.as_mut_ptr();
    for i in (0..n).rev() {
        // SAFETY (raw accesses below): row i and the rows j < i lie in `a` (ld² values); chunk ranges end at
        // pad4(j + 1) ≤ ld within a row; rows j and i are distinct.
        if let Some(perm) = perm.as_deref_mut() {
            // SAFETY: indices < n ≤ ld (asserted above).
            unsafe { pivot_min(ap, ld, n, i, perm) };
        }
        let row_i = unsafe { ap.add(i * ld) };
        let di = unsafe { *row_i.add(i) };
        if !(di > 0.0) || !di.is_finite() {
            return Err(KalmanError::NotPositiveDefinite {
                matrix: "ambiguity covariance Q_a (LtDL)",
                pivot: i,
                dim: n,
            });
        }
        d[i] = di;
        for c in 0..i {
            unsafe { *row_i.add(c) /= di };
        }
        unsafe { *row_i.add(i) = 1.0 };
        for j in 0..i {
            unsafe {
                let lij = *row_i.add(j);
                let (x, y) = (ap.add(j * ld).cast::<[f64; 4]>(), row_i.cast::<[f64; 4]>());
                for c in 0..(j + 4) / 4 {
                    let (u, v) = (x.add(c).read(), y.add(c).read());
                    x.add(c).write([
                        u[0] - lij * v[0] * di,
                        u[1] - lij * v[1] * di,
                        u[2] - lij * v[2] * di,
                        u[3] - lij * v[3] * di,
                    ]);
                }
            }
        }
    }
    let chunks = if C == 0 { ld / 4 } else { C };
    for j in 0..n {
        let col = &mut l[j * ld..(j + 1) * ld];
        for c in col.chunks_exact_mut(4).take(chunks) {
            c.copy_from_slice(&[0.0; 4]);
        }
        for (i, v) in col.iter_mut().enumerate().take(n).skip(j) {
            // SAFETY: i·ld + j < ld² (asserted above).
            *v = unsafe { *a.get_unchecked(i * ld + j) };
        }
    }
    Ok(())
}

/// Symmetric minimum pivoting at step i of the LᵀDL (Chang, Yang & Zhou 2005, §3.1): the smallest
/// diagonal entry of the leading (i+1) × (i+1) Schur complement (the first such index) is swapped into
/// position i, so that d_i is the smallest conditional variance left and D comes out nearly decreasing
/// (what the reduction would otherwise reach by permutations). Swaps rows and columns p, i of the leading
/// block (lower triangle, row-major, stride `ld`), columns p, i of the finished rows i+1..n of L, and
/// perm[p], perm[i].
///
/// # Safety
/// `a` holds n rows of stride `ld` ≥ n; i < n ≤ perm.len().
#[inline(always)]
unsafe fn pivot_min(a: *mut f64, ld: usize, n: usize, i: usize, perm: &mut [usize]) {
    let at = |r: usize, c: usize| a.wrapping_add(r * ld + c);
    let mut p = i;
    // SAFETY (all raw accesses): row and column indices < n ≤ ld (caller's contract).
    unsafe {
        let mut m = *at(i, i);
        for k in 0..i {
            let v = *at(k, k);
            if v < m {
                (p, m) = (k, v);
            }
        }
        if p == i {
            return;
        }
        for c in 0..p {
            core::ptr::swap(at(p, c), at(i, c));
        }
        core::ptr::swap(at(p, p), at(i, i));
        for r in p + 1..i {
            core::ptr::swap(at(r, p), at(i, r));
        }
        for r in i + 1..n {
            core::ptr::swap(at(r, p), at(r, i));
        }
    }
    perm.swap(p, i);
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn reconstruct(l: MatRef<'_, f64>, d: &[f64]) -> Mat<f64> {
        let n = d.len();
        Mat::from_fn(n, n, |i, j| (0..n).map(|k| l[(k, i)] * d[k] * l[(k, j)]).sum())
    }

    /// The classic 3-D example of Teunissen's LAMBDA papers / de Jonge & Tiberius (1996, §3.8; also the
    /// LAMBDA toolbox demo): Q_â and â below. Its decorrelated conditional variances and the ILS solution
    /// are checked against brute force in `tests/lambda.rs`; here the factorisation is reconstructed.
    #[test]
    fn ltdl_reconstructs() {
        let q = Mat::from_fn(3, 3, |i, j| [[6.290, 5.978, 0.544], [5.978, 6.292, 2.340], [0.544, 2.340, 6.288]][i][j]);
        let mut l = vec![0.0; 16];
        let mut d = vec![0.0; 3];
        ltdl::<1>(q.as_ref(), &mut l, 4, &mut d, &mut [0.0; 16], None).unwrap();
        let lv = MatRef::from_column_major_slice_with_stride(&l[..11], 3, 3, 4);
        let r = reconstruct(lv, &d);
        for i in 0..3 {
            assert_eq!(lv[(i, i)], 1.0);
            for j in 0..3 {
                assert!((r[(i, j)] - q[(i, j)]).abs() < 1e-12);
                if j > i {
                    assert_eq!(lv[(i, j)], 0.0);
                }
            }
        }
    }

    /// With pivoting the factors are those of Πᵀ Q Π (Π the reported permutation), the last pivot is the
    /// smallest diagonal entry of Q, and every pivot is the smallest conditional variance left at its step.
    #[test]
    #[allow(clippy::needless_range_loop)]
    fn pivoted_ltdl_reconstructs_the_permuted_matrix() {
        let n = 7;
        let g: Vec<f64> = (0..n * 3).map(|k| ((k * 37 % 23) as f64 - 11.0) * 0.3).collect();
        let q = Mat::from_fn(n, n, |i, j| {
            (0..3).map(|k| g[i * 3 + k] * g[j * 3 + k]).sum::<f64>() + if i == j { 0.05 + 0.01 * i as f64 } else { 0.0 }
        });
        let (mut l, mut d, mut perm) = (vec![0.0; 64], vec![0.0; n], vec![0usize; n]);
        ltdl::<2>(q.as_ref(), &mut l, 8, &mut d, &mut [0.0; 64], Some(&mut perm)).unwrap();
        let mut seen = perm.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n).collect::<Vec<_>>());
        assert_ne!(perm, (0..n).collect::<Vec<_>>(), "this Q needs pivoting");
        let lv = MatRef::from_column_major_slice_with_stride(&l[..6 * 8 + 7], n, n, 8);
        let r = reconstruct(lv, &d);
        for i in 0..n {
            for j in 0..n {
                assert!((r[(i, j)] - q[(perm[i], perm[j])]).abs() < 1e-12 * (1.0 + q[(perm[i], perm[j])].abs()));
            }
        }
        let min_diag = (0..n).map(|i| q[(i, i)]).fold(f64::INFINITY, f64::min);
        assert_eq!(d[n - 1], min_diag);
        // d_i = the smallest conditional variance of the ambiguities 0..=i given those after i: the variance
        // of ambiguity k (k ≤ i) conditioned on i+1..n is 1 / (Q_sub⁻¹)_kk, with Q_sub the block of 0..=i
        // conditioned (the Schur complement), equal to that of the factor when k = i.
        for i in 0..n {
            // Schur complement diagonal: Q_kk − Q_k,R Q_RR⁻¹ Q_R,k over R = i+1..n (permuted indices), by
            // Gaussian elimination on [Q_RR | Q_R,k].
            let sc = |k: usize| {
                let rest: Vec<usize> = (i + 1..n).map(|r| perm[r]).collect();
                let m = rest.len();
                let mut a: Vec<Vec<f64>> = (0..m)
                    .map(|r| (0..m).map(|c| q[(rest[r], rest[c])]).chain([q[(rest[r], perm[k])]]).collect())
                    .collect();
                for c in 0..m {
                    for r in c + 1..m {
                        let f = a[r][c] / a[c][c];
                        for t in c..=m {
                            a[r][t] -= f * a[c][t];
                        }
                    }
                }
                let mut x = vec![0.0; m];
                for r in (0..m).rev() {
                    x[r] = (a[r][m] - (r + 1..m).map(|t| a[r][t] * x[t]).sum::<f64>()) / a[r][r];
                }
                q[(perm[k], perm[k])] - (0..m).map(|r| q[(rest[r], perm[k])] * x[r]).sum::<f64>()
            };
            let di = sc(i);
            assert!((di - d[i]).abs() < 1e-10 * di, "d_{i}");
            for k in 0..i {
                assert!(sc(k) >= di * (1.0 - 1e-12), "pivot {i} not the smallest: {k}");
            }
        }
    }

    /// The portable instantiation (no AVX2 intrinsics, compiler-chosen vectors) and the AVX2 one give the
    /// same bits, on correlated problems of every chunk count (n = 1..40; n > 32 on run-time chunk counts).
    #[test]
    fn portable_and_avx2_agree() {
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut uniform = move || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (mut a, mut b) = (Lambda::with_capacity(48, 1_000_000), Lambda::with_capacity(48, 1_000_000));
        let mut solved = 0;
        for n in 1..=40usize {
            // Q = G Gᵀ s² + diag: three strongly correlated directions, as a short baseline's DD ambiguities.
            let g: Vec<[f64; 3]> =
                (0..n).map(|_| [uniform() * 10.0 - 5.0, uniform() * 10.0 - 5.0, uniform() * 10.0 - 5.0]).collect();
            let q = Mat::from_fn(n, n, |i, j| {
                let gg: f64 = (0..3).map(|k| g[i][k] * g[j][k]).sum();
                gg * 0.01 + if i == j { 1e-2 + 1e-2 * uniform() } else { 0.0 }
            });
            let x: Vec<f64> = (0..n).map(|_| uniform() * 40.0 - 20.0).collect();
            let (sa, sb) = (a.solve_with(&x, q.as_ref(), false), b.solve_with(&x, q.as_ref(), true));
            assert_eq!(format!("{sa:?}"), format!("{sb:?}"), "n = {n}");
            let (Ok(sa), Ok(sb)) = (sa, sb) else { continue };
            solved += 1;
            assert_eq!(sa.squared_norms.map(f64::to_bits), sb.squared_norms.map(f64::to_bits), "n = {n}");
            assert_eq!(sa.iterations, sb.iterations, "n = {n}");
            assert_eq!(a.best(), b.best(), "n = {n}");
            assert_eq!(a.second(), b.second(), "n = {n}");
            let (la, lb) = (a.decorrelated_factor(), b.decorrelated_factor());
            for j in 0..n {
                assert_eq!(a.conditional_variances()[j].to_bits(), b.conditional_variances()[j].to_bits());
                for i in 0..n {
                    assert_eq!(la[(i, j)], lb[(i, j)], "n = {n}");
                    assert_eq!(a.z_matrix()[(i, j)], b.z_matrix()[(i, j)], "n = {n}");
                }
            }
        }
        assert!(solved >= 35, "{solved} of 40 solved");
    }

    #[test]
    fn reduction_is_consistent() {
        let q = Mat::from_fn(3, 3, |i, j| [[6.290, 5.978, 0.544], [5.978, 6.292, 2.340], [0.544, 2.340, 6.288]][i][j]);
        let a = [5.450, 3.100, 2.970];
        let mut lam = Lambda::with_capacity(4, 10_000);
        let s = lam.solve(&a, q.as_ref()).unwrap();
        let z = lam.z_matrix().to_owned();
        let w = lam.z_inverse_transpose().to_owned();
        // Zᵀ W = I (W = Z⁻ᵀ ⇒ Wᵀ Z = I).
        let zw = z.transpose() * &w;
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(zw[(i, j)], if i == j { 1.0 } else { 0.0 });
            }
        }
        // Zᵀ Q Z = Lᵀ D L with the reduced factors.
        let qz = z.transpose() * &q * &z;
        let r = reconstruct(lam.decorrelated_factor(), lam.conditional_variances());
        for i in 0..3 {
            for j in 0..3 {
                assert!((qz[(i, j)] - r[(i, j)]).abs() < 1e-9, "{i} {j}");
            }
        }
        // Reduced: |L_ij| ≤ ½.
        let lr = lam.decorrelated_factor();
        for i in 0..3 {
            for j in 0..i {
                assert!(lr[(i, j)].abs() <= 0.5 + 1e-12);
            }
        }
        assert!(s.squared_norms[0] <= s.squared_norms[1]);
        assert!(s.ratio >= 1.0);
    }
}
