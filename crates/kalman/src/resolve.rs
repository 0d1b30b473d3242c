//! Ambiguity resolution on the filter state: double-difference ambiguities formed from the single-difference
//! states, LAMBDA, ratio test, optional partial fixing, the conditional (fixed) solution and fix-and-hold.
//!
//! # From SD states to DD ambiguities
//!
//! The state holds single-difference ambiguities N_s (cycles). The caller passes the DD ambiguities to fix as
//! [`DdAmbiguity`] pairs (satellite key, reference key): each pair is one row of the SD→DD operator D with
//! +1 on the satellite's and −1 on the reference's SD state (RTKLIB `ddmat()`), one reference per frequency
//! group chosen by the caller. Then (Teunissen 1995; RTKLIB `resamb_LAMBDA()`):
//!
//! - â = D x̂, Q_â = D P Dᵀ, Q_xâ = P Dᵀ;
//! - ǎ = LAMBDA(â, Q_â), accepted if the ratio q₂/q₁ ≥ [`AmbiguityConfig::ratio_threshold`];
//! - fixed state x̌ = x̂ − Q_xâ Q_â⁻¹ (â − ǎ), P̌ = P − Q_xâ Q_â⁻¹ Q_âx (the covariance conditioned on the
//!   fix, valid if the fix is right).
//!
//! The fixed solution is an output ([`FixOutput`]); the filter state stays float unless the caller applies
//! [`KalmanFilter::hold`] (fix-and-hold: the fixed DD values enter as pseudo-measurements D x = ǎ with
//! variance [`AmbiguityConfig::hold_variance_cycles2`], RTKLIB `holdamb()`, VAR_HOLDAMB = 0.001 cycle²).
//!
//! # What is computed when
//!
//! Q_â is formed in one pass over its lower triangle straight from P; P Dᵀ only once a fix is accepted. The
//! fixed solution computes eagerly what an engine reads every epoch, x̌ and the 3 × 3 position block of P̌
//! ([`FixOutput::fixed_position_covariance_m2`]); the full P̌ is computed on the first
//! [`FixOutput::fixed_covariance`] call after a fix, with the same numbers (no allocation). On the UPC
//! L1+L2 epochs this took the resolve step from 96 300 to 87 200 instructions (fixed solution 16 500 →
//! 11 200, Q_â and bookkeeping 8 600 → 4 700; LAMBDA 71 300 unchanged; README, third round).
//!
//! # Partial ambiguity resolution
//!
//! With [`PartialFixing::DropLowestPriority`] (caller's priority, e.g. elevation) or
//! [`PartialFixing::DropLargestVariance`] (largest diagonal of Q_â), one DD ambiguity is dropped and the
//! search repeated until the ratio passes or fewer than [`AmbiguityConfig::min_ambiguities`] remain.

use std::sync::{Mutex, OnceLock, PoisonError};

use faer::MatRef;

use crate::dense::Buf;
use crate::error::{KalmanError, Result};
use crate::filter::{update_impl, Design, KalmanFilter};
use crate::kernels::{
    cholesky_lower, gemm_nt, mirror_lower, right_solve_lower_transpose, solve_lower, solve_lower_transpose,
    sub_syrk_lower, Base,
};
use crate::lambda::{IlsSummary, Lambda};
use crate::state::{AmbiguityKey, FilterState};

/// One double-difference ambiguity N_sat − N_ref (cycles) to resolve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DdAmbiguity {
    /// SD ambiguity of the satellite.
    pub satellite: AmbiguityKey,
    /// SD ambiguity of the reference satellite (same frequency).
    pub reference: AmbiguityKey,
    /// Partial fixing priority: higher is kept longer (e.g. the satellite's elevation in radians).
    pub priority: f64,
}

/// Partial ambiguity resolution strategy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PartialFixing {
    /// Fix all or nothing.
    Off,
    /// Drop the lowest-priority DD ambiguity and retry.
    DropLowestPriority,
    /// Drop the DD ambiguity with the largest float variance and retry.
    DropLargestVariance,
}

/// Ambiguity resolution settings.
#[derive(Debug, Clone, PartialEq)]
pub struct AmbiguityConfig {
    /// Ratio-test threshold c: accept if q₂/q₁ ≥ c (default 3).
    pub ratio_threshold: f64,
    /// Minimum number of DD ambiguities to attempt a fix (default 2).
    pub min_ambiguities: usize,
    /// Partial fixing strategy (default off).
    pub partial: PartialFixing,
    /// Variance of the fix-and-hold pseudo-measurements, cycles² (default 0.001).
    pub hold_variance_cycles2: f64,
    /// LAMBDA search iteration cap (default 100 000).
    pub max_search_iterations: usize,
}

impl Default for AmbiguityConfig {
    fn default() -> Self {
        Self {
            ratio_threshold: 3.0,
            min_ambiguities: 2,
            partial: PartialFixing::Off,
            hold_variance_cycles2: 0.001,
            max_search_iterations: 100_000,
        }
    }
}

impl AmbiguityConfig {
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.ratio_threshold.is_finite() && self.ratio_threshold >= 1.0) {
            return Err(KalmanError::InvalidParameter {
                what: "ratio_threshold",
                value: self.ratio_threshold,
                reason: "must be finite and >= 1",
            });
        }
        if !(self.hold_variance_cycles2.is_finite() && self.hold_variance_cycles2 > 0.0) {
            return Err(KalmanError::InvalidParameter {
                what: "hold_variance_cycles2",
                value: self.hold_variance_cycles2,
                reason: "must be finite and > 0",
            });
        }
        if self.min_ambiguities == 0 {
            return Err(KalmanError::InvalidParameter { what: "min_ambiguities", value: 0.0, reason: "must be >= 1" });
        }
        Ok(())
    }
}

/// Outcome of a resolve attempt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixStatus {
    /// No resolve has run yet.
    NotAttempted,
    /// The ratio test passed: the fixed solution is valid.
    Fixed,
    /// The ratio test failed (for every subset tried, with partial fixing).
    RatioRejected,
    /// Fewer DD ambiguities than `min_ambiguities`.
    TooFewAmbiguities,
}

/// Result of [`KalmanFilter::resolve`], held inside the filter (no allocation per epoch).
///
/// The resolve step computes eagerly what an engine reads every epoch: the fixed state x̌ and the 3 × 3
/// covariance block of the fixed position. The full P̌ ([`Self::fixed_covariance`]) is computed on its first
/// call after a fix, from the kept factors (bit for bit the same numbers as an eager computation; no
/// allocation in steady state).
#[derive(Debug)]
pub struct FixOutput {
    /// Outcome.
    pub status: FixStatus,
    /// Ratio q₂/q₁ of the last subset searched (0 if none).
    pub ratio: f64,
    /// Squared norms q₁ ≤ q₂ of the last subset searched.
    pub squared_norms: [f64; 2],
    /// Bootstrapped success rate of the last subset searched.
    pub bootstrap_success_rate: f64,
    /// Number of DD ambiguities passed in.
    pub candidates: usize,
    n: usize,
    pairs: Vec<DdAmbiguity>,
    float_dd: Vec<f64>,
    fixed_dd: Vec<f64>,
    q_a: Buf,
    x: Vec<f64>,
    /// P̌[0..3, 0..3] of the last fix (mirrored from the lower triangle).
    pos_cov: [[f64; 3]; 3],
    /// P̌ of the last fix, computed on the first [`Self::fixed_covariance`] call after it.
    cov: OnceLock<Buf>,
    /// What that computation needs (and the buffer it fills).
    lazy: Mutex<LazyCovariance>,
}

/// The inputs of the on-demand P̌ = P − Yᵀ Y of the last fix (see [`fixed_solution`]).
#[derive(Debug, Clone)]
struct LazyCovariance {
    /// Yᵀ = P Dᵀ L⁻ᵀ (n × q); rows `head..n` still hold P Dᵀ until the first [`FixOutput::fixed_covariance`].
    y: Buf,
    /// Rows of `y` already solved.
    head: usize,
    /// Cholesky factor L of Q_â.
    l: Buf,
    /// Copy of the float covariance P (n × n).
    p: Buf,
    n: usize,
    q: usize,
    /// The buffer [`FixOutput::cov`] takes (returned to here by the next fix).
    spare: Option<Buf>,
}

impl Clone for FixOutput {
    fn clone(&self) -> Self {
        Self {
            status: self.status,
            ratio: self.ratio,
            squared_norms: self.squared_norms,
            bootstrap_success_rate: self.bootstrap_success_rate,
            candidates: self.candidates,
            n: self.n,
            pairs: self.pairs.clone(),
            float_dd: self.float_dd.clone(),
            fixed_dd: self.fixed_dd.clone(),
            q_a: self.q_a.clone(),
            x: self.x.clone(),
            pos_cov: self.pos_cov,
            cov: self.cov.clone(),
            lazy: Mutex::new(self.lazy.lock().unwrap_or_else(PoisonError::into_inner).clone()),
        }
    }
}

impl FixOutput {
    fn new(n_max: usize, q_max: usize) -> Self {
        Self {
            status: FixStatus::NotAttempted,
            ratio: 0.0,
            squared_norms: [0.0; 2],
            bootstrap_success_rate: 0.0,
            candidates: 0,
            n: 0,
            pairs: Vec::with_capacity(q_max),
            float_dd: vec![0.0; q_max],
            fixed_dd: vec![0.0; q_max],
            q_a: Buf::new(q_max, q_max),
            x: vec![0.0; n_max],
            pos_cov: [[0.0; 3]; 3],
            cov: OnceLock::new(),
            lazy: Mutex::new(LazyCovariance {
                y: Buf::new(n_max, q_max),
                head: 0,
                l: Buf::new(q_max, q_max),
                p: Buf::new(n_max, n_max),
                n: 0,
                q: 0,
                spare: Some(Buf::new(n_max, n_max)),
            }),
        }
    }

    /// Whether the fix was accepted.
    pub fn is_fixed(&self) -> bool {
        self.status == FixStatus::Fixed
    }

    /// The DD ambiguities of the last subset searched (the fixed set when [`Self::is_fixed`]).
    pub fn ambiguities(&self) -> &[DdAmbiguity] {
        &self.pairs
    }

    /// Float DD ambiguities â of the last subset searched, cycles.
    pub fn float_ambiguities_cycles(&self) -> &[f64] {
        &self.float_dd[..self.pairs.len()]
    }

    /// Their covariance Q_â = D P Dᵀ, cycles².
    pub fn float_covariance(&self) -> MatRef<'_, f64> {
        self.q_a.view(self.pairs.len(), self.pairs.len())
    }

    /// Best integer DD ambiguities ǎ of the last subset searched, cycles.
    pub fn fixed_ambiguities_cycles(&self) -> &[f64] {
        &self.fixed_dd[..self.pairs.len()]
    }

    /// Fixed state x̌ (valid when fixed; same layout as the filter state).
    pub fn fixed_state(&self) -> &[f64] {
        &self.x[..self.n]
    }

    /// Fixed rover position, ECEF m (valid when fixed).
    pub fn fixed_position_m(&self) -> [f64; 3] {
        [self.x[0], self.x[1], self.x[2]]
    }

    /// Covariance of the fixed state P̌ (valid when fixed).
    ///
    /// Computed on the first call after a fix (P̌ = P − Yᵀ Y from the kept P, L and the unsolved rows of
    /// P Dᵀ; no allocation), then kept until the next fix.
    pub fn fixed_covariance(&self) -> MatRef<'_, f64> {
        self.cov.get_or_init(|| self.lock_lazy().covariance()).view(self.n, self.n)
    }

    /// Covariance of the fixed position, m² (computed with the fix: the same numbers as the leading 3 × 3
    /// block of [`Self::fixed_covariance`]).
    pub fn fixed_position_covariance_m2(&self) -> [[f64; 3]; 3] {
        self.pos_cov
    }

    fn lock_lazy(&self) -> std::sync::MutexGuard<'_, LazyCovariance> {
        self.lazy.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl LazyCovariance {
    /// P̌ = P − Yᵀ Y (lower triangle, mirrored) into the spare buffer: solves the rows `head..n` of Yᵀ first
    /// (rows are independent in [`right_solve_lower_transpose`], so they get the numbers a solve of all rows
    /// gives).
    fn covariance(&mut self) -> Buf {
        let (n, q) = (self.n, self.q);
        let mut out = self.spare.take().unwrap_or_else(|| Buf::new(self.p.rows_max(), self.p.cols_max()));
        let ldy = self.y.rows_max();
        if self.head < n {
            let rest = n - self.head;
            let (ld, ldl) = (self.l.as_slice(), self.l.rows_max());
            right_solve_lower_transpose(ld, ldl, q, &mut self.y.as_mut_slice()[self.head..], ldy, |_| rest);
            self.head = n;
        }
        let ldo = out.rows_max();
        sub_syrk_lower(out.as_mut_slice(), ldo, self.p.as_slice(), self.p.rows_max(), self.y.as_slice(), ldy, n, q);
        mirror_lower(out.as_mut_slice(), ldo, n);
        out
    }
}

/// Scratch of the resolve step.
#[derive(Debug)]
pub(crate) struct ResolveWorkspace {
    pub(crate) out: FixOutput,
    lambda: Lambda,
    active: Vec<usize>,
    idx: Vec<(usize, usize)>,
    /// State indices (satellite, reference) of the active subset, in order.
    sr: Vec<(usize, usize)>,
    t: Buf,
}

impl ResolveWorkspace {
    pub(crate) fn new(n_max: usize, q_max: usize, cfg: &AmbiguityConfig) -> Self {
        Self {
            out: FixOutput::new(n_max, q_max),
            lambda: Lambda::with_capacity(q_max, cfg.max_search_iterations),
            active: Vec::with_capacity(q_max),
            idx: Vec::with_capacity(q_max),
            sr: Vec::with_capacity(q_max),
            t: Buf::new(q_max, 1),
        }
    }
}

impl KalmanFilter {
    /// Resolves the DD ambiguities `ambiguities` (see module docs) on the float `state`; the result (fixed
    /// solution, ratio, success rate) is returned and kept for [`Self::hold`]. The state is not modified.
    pub fn resolve(&mut self, state: &FilterState, ambiguities: &[DdAmbiguity]) -> Result<&FixOutput> {
        self.check_state(state)?;
        let cfg = &self.config.ambiguity;
        let rw = &mut self.resolve;
        let q_max = rw.lambda.capacity();
        if ambiguities.len() > q_max {
            return Err(KalmanError::CapacityExceeded {
                what: "DD ambiguities to resolve",
                capacity: q_max,
                requested: ambiguities.len(),
            });
        }
        rw.idx.clear();
        for a in ambiguities {
            let s = state.ambiguity_index(a.satellite).ok_or(KalmanError::UnknownAmbiguity(a.satellite))?;
            let r = state.ambiguity_index(a.reference).ok_or(KalmanError::UnknownAmbiguity(a.reference))?;
            if s == r {
                return Err(KalmanError::DimensionMismatch {
                    what: "DD ambiguity (satellite and reference keys must differ)",
                    expected: r,
                    got: s,
                });
            }
            rw.idx.push((s, r));
        }
        let n = state.n;
        let out = &mut rw.out;
        out.status = FixStatus::NotAttempted;
        out.ratio = 0.0;
        out.squared_norms = [0.0; 2];
        out.bootstrap_success_rate = 0.0;
        out.candidates = ambiguities.len();
        out.n = n;
        out.pairs.clear();
        rw.active.clear();
        rw.active.extend(0..ambiguities.len());
        let (pd, ldp) = (state.p.as_slice(), state.p.rows_max());
        loop {
            let q = rw.active.len();
            if q < cfg.min_ambiguities {
                out.status = FixStatus::TooFewAmbiguities;
                break;
            }
            // â and Q_â = D P Dᵀ.
            out.pairs.clear();
            rw.sr.clear();
            for (c, &k) in rw.active.iter().enumerate() {
                let (s, r) = rw.idx[k];
                out.pairs.push(ambiguities[k]);
                rw.sr.push((s, r));
                out.float_dd[c] = state.x[s] - state.x[r];
            }
            form_q_a(&mut out.q_a, pd, ldp, &rw.sr);
            let summary: IlsSummary = rw.lambda.solve(&out.float_dd[..q], out.q_a.view(q, q))?;
            out.ratio = summary.ratio;
            out.squared_norms = summary.squared_norms;
            out.bootstrap_success_rate = summary.bootstrap_success_rate;
            out.fixed_dd[..q].copy_from_slice(rw.lambda.best());
            if summary.ratio >= cfg.ratio_threshold {
                out.status = FixStatus::Fixed;
                break;
            }
            if cfg.partial == PartialFixing::Off || q <= cfg.min_ambiguities {
                out.status = FixStatus::RatioRejected;
                break;
            }
            // Drop one and retry.
            let drop = match cfg.partial {
                PartialFixing::DropLowestPriority => (0..q)
                    .min_by(|&a, &b| {
                        out.pairs[a].priority.partial_cmp(&out.pairs[b].priority).unwrap_or(core::cmp::Ordering::Equal)
                    })
                    .unwrap_or(0),
                _ => (0..q)
                    .max_by(|&a, &b| {
                        out.q_a.get(a, a).partial_cmp(&out.q_a.get(b, b)).unwrap_or(core::cmp::Ordering::Equal)
                    })
                    .unwrap_or(0),
            };
            rw.active.remove(drop);
        }
        if out.status != FixStatus::Fixed {
            return Ok(&rw.out);
        }
        // Conditional update: x̌ = x̂ − PDᵀ Q_â⁻¹ (â − ǎ); P̌ = P − (L⁻¹ DP)ᵀ (L⁻¹ DP), Q_â = L Lᵀ.
        let q = out.pairs.len();
        fixed_solution(rw, &state.p, &state.x, n, q)?;
        Ok(&rw.out)
    }

    /// Fix-and-hold: applies the last accepted fix to `state` as pseudo-measurements
    /// N_sat − N_ref = ǎ with variance [`AmbiguityConfig::hold_variance_cycles2`], through an ordinary
    /// update ([`crate::FilterConfig::covariance_update`]). Pairs whose keys left the state since the resolve are skipped.
    pub fn hold(&mut self, state: &mut FilterState) -> Result<()> {
        self.check_state(state)?;
        if self.resolve.out.status != FixStatus::Fixed {
            return Err(KalmanError::NoFixToHold);
        }
        let var = self.config.ambiguity.hold_variance_cycles2;
        let meas = &mut self.hold_meas;
        meas.begin(state.n)?;
        for (a, &fixed) in self.resolve.out.pairs.iter().zip(&self.resolve.out.fixed_dd) {
            let (Some(s), Some(r)) = (state.ambiguity_index(a.satellite), state.ambiguity_index(a.reference)) else {
                continue;
            };
            let i = meas.push_row(fixed - (state.x[s] - state.x[r]))?;
            meas.set_h(i, s, 1.0)?;
            meas.set_h(i, r, -1.0)?;
            meas.set_r(i, i, var)?;
        }
        update_impl(
            &mut self.ws,
            &mut self.hold_out,
            &self.lom_crit,
            self.config.lom_significance,
            self.config.covariance_update,
            state,
            meas.innovation(),
            Design::Model(meas),
            meas.r(),
        )
    }
}

/// Q_â = D P Dᵀ for the pairs `sr` = (satellite, reference) state indices, from P (stride `ldp`):
/// Q_ij = (P_{s_i s_j} − P_{s_i r_j}) − (P_{r_i s_j} − P_{r_i r_j}) (column j of P Dᵀ, then the DD of its rows),
/// made exactly symmetric as ½ (Q_ij + Q_ji) off the diagonal (both computed), in one pass over the lower
/// triangle with the four columns of P it reads.
fn form_q_a(q_a: &mut Buf, pd: &[f64], ldp: usize, sr: &[(usize, usize)]) {
    let q = sr.len();
    let ldq = q_a.rows_max();
    let qa = q_a.as_mut_slice();
    if q == 0 {
        return;
    }
    let top = sr.iter().map(|&(s, r)| s.max(r)).max().unwrap_or(0);
    assert!(top < ldp && top * (ldp + 1) < pd.len() && (q - 1) * (ldq + 1) < qa.len(), "form_q_a: out of bounds");
    let (p, o) = (pd.as_ptr(), qa.as_mut_ptr());
    // SAFETY: every P index is i + j·ldp with i, j ≤ top (asserted above), every Q index i + j·ldq with
    // i, j < q (asserted above).
    unsafe {
        let at = |i: usize, j: usize| *p.add(i + j * ldp);
        for (j, &(sj, rj)) in sr.iter().enumerate() {
            *o.add(j + j * ldq) = (at(sj, sj) - at(sj, rj)) - (at(rj, sj) - at(rj, rj));
            for (i, &(si, ri)) in sr.iter().enumerate().skip(j + 1) {
                // Q_ij from column j of P Dᵀ, Q_ji from column i.
                let a = (at(si, sj) - at(si, rj)) - (at(ri, sj) - at(ri, rj));
                let b = (at(sj, si) - at(sj, ri)) - (at(rj, si) - at(rj, ri));
                let v = 0.5 * (a + b);
                *o.add(i + j * ldq) = v;
                *o.add(j + i * ldq) = v;
            }
        }
    }
}

/// The conditional (fixed) solution of [`KalmanFilter::resolve`] into `rw.out` (AVX2 instantiation when the
/// CPU has it; see [`crate::kernels`]): Yᵀ = P Dᵀ, Q_â = L Lᵀ, t = Q_â⁻¹ (â − ǎ), x̌ = x̂ − P Dᵀ t, then
/// Yᵀ ← P Dᵀ L⁻ᵀ in place for the first four rows only and P̌[0..3, 0..3] = P − Yᵀ Y on them (lower triangle,
/// mirrored). The rest of P̌ waits for [`FixOutput::fixed_covariance`] (P is copied for it).
fn fixed_solution(rw: &mut ResolveWorkspace, p: &Buf, x: &[f64], n: usize, q: usize) -> Result<()> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of `fixed_solution_avx2`.
        return unsafe { fixed_solution_avx2(rw, p, x, n, q) };
    }
    fixed_solution_inline(rw, p, x, n, q)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn fixed_solution_avx2(rw: &mut ResolveWorkspace, p: &Buf, x: &[f64], n: usize, q: usize) -> Result<()> {
    fixed_solution_inline(rw, p, x, n, q)
}

#[inline(always)]
fn fixed_solution_inline(rw: &mut ResolveWorkspace, p: &Buf, x: &[f64], n: usize, q: usize) -> Result<()> {
    let out = &mut rw.out;
    let lz = out.lazy.get_mut().unwrap_or_else(PoisonError::into_inner);
    if let Some(b) = out.cov.take() {
        lz.spare = Some(b);
    }
    // The lazy inputs describe no valid fix until they are complete.
    lz.n = 0;
    lz.head = 0;
    let (pd, ldp) = (p.as_slice(), p.rows_max());
    for (c, &(s, r)) in rw.sr.iter().enumerate() {
        let (ps, pr) = (&pd[s * ldp..s * ldp + n], &pd[r * ldp..r * ldp + n]);
        for ((d, a), b) in lz.y.col_mut(c, n).iter_mut().zip(ps).zip(pr) {
            *d = a - b;
        }
    }
    let ldl = lz.l.rows_max();
    cholesky_lower(lz.l.as_mut_slice(), ldl, q, Some((out.q_a.as_slice(), out.q_a.rows_max()))).map_err(|pivot| {
        KalmanError::NotPositiveDefinite { matrix: "DD ambiguity covariance Q_a = D P Dᵀ", pivot, dim: q }
    })?;
    let ld = lz.l.as_slice();
    let t = rw.t.col_mut(0, q);
    for ((tc, a), z) in t.iter_mut().zip(&out.float_dd[..q]).zip(&out.fixed_dd[..q]) {
        *tc = a - z;
    }
    solve_lower(ld, ldl, q, t);
    solve_lower_transpose(ld, ldl, q, t);
    let ldy = lz.y.rows_max();
    let xs = &mut out.x[..n];
    gemm_nt(xs, n, (0, 0), lz.y.as_slice(), ldy, 0, t, (0, 1), 0, (n, 1), 0..q, -1.0, Base::From(x, n, (0, 0)));
    // Rows are independent in the right solve: the first four now, the others on demand.
    let head = n.min(4);
    right_solve_lower_transpose(ld, ldl, q, lz.y.as_mut_slice(), ldy, |_| head);
    let h3 = n.min(3);
    let mut c = [0.0f64; 9];
    let y = lz.y.as_slice();
    gemm_nt(&mut c, 3, (0, 0), y, ldy, 0, y, (1, ldy), 0, (h3, h3), 0..q, -1.0, Base::From(pd, ldp, (0, 0)));
    for (i, row) in out.pos_cov.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = if i < h3 && j < h3 { c[i.max(j) + i.min(j) * 3] } else { 0.0 };
        }
    }
    for j in 0..n {
        lz.p.col_mut(j, n).copy_from_slice(&pd[j * ldp..j * ldp + n]);
    }
    (lz.n, lz.q, lz.head) = (n, q, head);
    Ok(())
}
