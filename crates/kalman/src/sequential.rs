//! The Cholesky-form measurement update processed block by block of R (the default
//! [`crate::CovarianceUpdate::Cholesky`] path of [`crate::KalmanFilter::update`]).
//!
//! # Blocks of R
//!
//! When R is block diagonal, R = diag(R₁, …, R_B) over consecutive rows (a DD model: code and phase DDs of
//! each carrier are uncorrelated with each other, RTKLIB `ddcov()`), the batch update equals B updates in
//! turn, block b with the estimate and covariance left by blocks 1 … b−1 and the *sequential* innovation
//! ṽ_b = v_b − H_b Δx_{<b} (Δx_{<b} the correction so far; the linearisation point stays x̂⁻). This is the
//! block Cholesky factorisation of S in row order: the diagonal blocks of L (S = L Lᵀ) are the factors of the
//! conditional S_b = H_b P_{<b} H_bᵀ + R_b, so S is positive definite iff every S_b is, and
//! vᵀ S⁻¹ v = Σ_b z_bᵀ z_b with z_b = L_b⁻¹ ṽ_b (the LOM statistic, exactly). Per block, as in the batch form:
//! U = P H_bᵀ, S_b = H_b U + R_b = L_b L_bᵀ, Yᵀ = U L_b⁻ᵀ, Δx += Yᵀ z_b, P ← P − Yᵀ Y.
//! The cost of the triangular solves and factorisations drops from n m²/2 + m³/3 to Σ_b (n m_b²/2 + m_b³/3);
//! the rank-m downdate n² m/2 stays. A dense R is one block: the batch Cholesky form.
//!
//! # Blocks that touch few columns: information form, grouped
//!
//! A block whose rows touch only t ≤ m_b/2 distinct state columns T (the code DDs: the 3 position columns)
//! changes P by a rank-t term. Such blocks are processed first (on the full P⁻), and consecutive ones whose
//! touched columns stay within 4 (the code DDs of every carrier: T = the position) as *one* rank-t step.
//! With H_g = C E_T for the group (C = H_g[:, T], stacked over its blocks), each block whitened by its
//! R_b = L_R L_Rᵀ (C̄ = L_R⁻¹ C, v̄ = L_R⁻¹ ṽ), and the Householder QR [C̄ | v̄] = Q [R_t w; 0 ρ] accumulated
//! block by block (t × (t + 1) trapezoid and ρ² on the stack):
//!
//! S̄ = C̄ P_TT C̄ᵀ + I = Q diag(K, I) Qᵀ with K = I + R_t P_TT R_tᵀ = L_K L_Kᵀ (so S is positive definite iff
//! K is), hence with X = L_K⁻¹ R_t, Yᵀ = P[:, T] Xᵀ (n × t) and z = L_K⁻¹ w:
//! P⁺ = P − Yᵀ Y, Δx = Yᵀ z, vᵀ S⁻¹ v = ρ² + zᵀ z (Woodbury in the whitened coordinates). Neither S_b nor
//! its factor is formed (R_b is factorised anyway, for its check), and the code blocks of L1 and L2 make one
//! rank-3 downdate instead of two. On the engine epoch (`examples/profile engine_update`, n = 17, m = 24):
//! 74 500 → 66 000 instructions per fill + update (the two rank blocks and their downdates). Same results
//! up to rounding (the order of the blocks changes: the batch update is order-independent).
//!
//! Blocks of ≤ 8 rows (all of them: larger blocks take the batch form) factorise R_b and S_b on stack arrays
//! with constant trip counts ([`crate::kernels::cholesky_fixed_pair`], the same numbers as the slice
//! version): on the engine's epoch (4 blocks of 6) 14 700 → 7 600 instructions per update for the eight
//! factorisations, the update 67 500 → 60 400 (`examples/profile.rs engine_update` − `engine_fill`).
//!
//! The column operations run over n4 = pad4(n) rows with n4 a compile-time constant for n ≤ 32 (one
//! instantiation per chunk count n4/4 = 1..8, a run-time count beyond): the 4-wide axpys and the downdate's
//! block loops unroll. Engine epoch, fill + update: 80 400 → 74 500 instructions.
//!
//! Every block's R_b is factorised too (R must be positive definite: R is iff every R_b is). P is kept
//! exactly symmetric (lower triangle computed, mirrored after each block).

// Small stack matrices are indexed by position on purpose.
#![allow(clippy::needless_range_loop)]

use crate::dense::pad4;
use crate::dense::Buf;
use crate::error::{KalmanError, Result};
use crate::kernels::{
    axpy_add, axpy_sub, cholesky_fixed_pair, cholesky_small_pair, dot, mirror_lower, scale, scale_copy, solve_lower,
    syrk4_sub_lower,
};
use crate::sparse::RowSparse;

/// Largest number of touched columns t of a rank group (the code DDs: the 3 position columns).
const RANK_T_MAX: usize = 4;
/// Largest block of R (rows) the rank form takes (its small matrices live on the stack).
const RANK_ROWS_MAX: usize = 8;

/// Scratch of the sequential update, sized once for `m_max` rows and `n_max` states.
#[derive(Debug)]
pub(crate) struct SeqScratch {
    /// S_b, factorised in place into L_b (stride `m_max`).
    sb: Buf,
    /// The Cholesky factor of R_b (positive-definiteness check).
    lrb: Buf,
    /// Per block: whether it goes through the rank form (set in the classification pass).
    rank: Vec<bool>,
    /// The blocks of the rank group being collected.
    group: Vec<(usize, usize)>,
    /// The sequential innovation of a block, then z_b.
    z: Vec<f64>,
    /// Consecutive diagonal blocks of R, `[start, end)`.
    pub(crate) blocks: Vec<(usize, usize)>,
    /// Per column of R, the last row that may hold a lower-triangle nonzero (see `measurement::block_end`).
    pub(crate) r_last: Vec<usize>,
}

impl SeqScratch {
    pub(crate) fn new(m_max: usize, _n_max: usize) -> Self {
        let m = m_max.max(1);
        Self {
            sb: Buf::new(m, m),
            lrb: Buf::new(m, m),
            rank: vec![false; m + 1],
            group: Vec::with_capacity(m + 1),
            z: vec![0.0; m],
            blocks: Vec::with_capacity(m + 1),
            r_last: vec![0; m],
        }
    }

    /// Sets [`Self::blocks`] from [`Self::r_last`] (first `m` entries).
    pub(crate) fn set_blocks(&mut self, m: usize) {
        self.blocks.clear();
        let mut s = 0;
        while s < m {
            let e = crate::measurement::block_end(&self.r_last[..m], s);
            self.blocks.push((s, e + 1));
            s = e + 1;
        }
    }
}

/// The update of the module docs: P⁻ in `p` (full, symmetric), H in `sp`, R (lower triangle read, zero outside
/// [`SeqScratch::blocks`]) at `r` with its stride, innovations `v`. Writes P⁺ (full, exactly symmetric) into the
/// leading n × n block of `pn` and Δx into `dx`; returns vᵀ S⁻¹ v. `u` is n × m scratch.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn update_sequential(
    sc: &mut SeqScratch,
    sp: &RowSparse,
    p: &Buf,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n: usize,
    v: &[f64],
    (rd, ldr): (&[f64], usize),
) -> Result<f64> {
    match pad4(n) / 4 {
        1 => update_nc::<1>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        2 => update_nc::<2>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        3 => update_nc::<3>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        4 => update_nc::<4>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        5 => update_nc::<5>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        6 => update_nc::<6>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        7 => update_nc::<7>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        8 => update_nc::<8>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
        _ => update_nc::<0>(sc, sp, p, pn, u, dx, n, v, (rd, ldr)),
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn update_nc<const NC: usize>(
    sc: &mut SeqScratch,
    sp: &RowSparse,
    p: &Buf,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n: usize,
    v: &[f64],
    (rd, ldr): (&[f64], usize),
) -> Result<f64> {
    // P ← P⁻ (then updated in place, block by block), over n4 = pad4(n) rows: rows n..n4 of P⁻ are zero
    // (outside n × n), so they are in P and in every column operation below (U, Yᵀ, the downdate), which
    // then run on whole 4-vectors.
    let ldp = pn.rows_max();
    let n4 = if NC == 0 { pad4(n) } else { 4 * NC };
    assert!(n4 <= ldp && n4 <= p.rows_max() && n4 <= u.rows_max() && n4 <= dx.len(), "sequential: padding");
    {
        let (src, lds) = (p.as_slice(), p.rows_max());
        let dst = pn.as_mut_slice();
        for j in 0..n {
            dst[j * ldp..j * ldp + n4].copy_from_slice(&src[j * lds..j * lds + n4]);
        }
    }
    let dx = &mut dx[..n4];
    dx.fill(0.0);
    let mut norm2 = 0.0;
    // Pass 1, on P⁻ (full): the blocks touching few columns, in groups whose touched columns T (union)
    // stay within RANK_T_MAX, each group one rank-t step (module docs). The other blocks are marked.
    let nb = sc.blocks.len();
    sc.group.clear();
    let mut gcols = [0usize; RANK_T_MAX];
    let mut gt = 0usize;
    let mut full = true;
    for bi in 0..nb {
        let (s, e) = sc.blocks[bi];
        let mb = e - s;
        let mut cols = [0usize; RANK_T_MAX];
        let t = if mb <= RANK_ROWS_MAX { touched_columns(sp, s, e, &mut cols, (mb / 2).min(RANK_T_MAX)) } else { None };
        sc.rank[bi] = t.is_some();
        let Some(t) = t else { continue };
        // The union with the group's columns.
        let mut ucols = gcols;
        let mut ut = gt;
        let mut fits = true;
        for &c in &cols[..t] {
            if !ucols[..ut].contains(&c) {
                if ut == RANK_T_MAX {
                    fits = false;
                    break;
                }
                ucols[ut] = c;
                ut += 1;
            }
        }
        if !fits {
            norm2 += flush_group::<NC>(sc, sp, pn, u, dx, n, n4, &gcols[..gt], &mut full, v, (rd, ldr))?;
            ucols[..t].copy_from_slice(&cols[..t]);
            ut = t;
        }
        sc.group.push((s, e));
        gcols = ucols;
        gt = ut;
    }
    norm2 += flush_group::<NC>(sc, sp, pn, u, dx, n, n4, &gcols[..gt], &mut full, v, (rd, ldr))?;
    // Pass 2: the other blocks, in order, in the row form.
    for bi in 0..nb {
        if sc.rank[bi] {
            continue;
        }
        let (s, e) = sc.blocks[bi];
        let mb = e - s;
        // Sequential innovation ṽ_b = v_b − H_b Δx.
        {
            let z = &mut sc.z[..mb];
            for (i, zi) in z.iter_mut().enumerate() {
                let (cols, vals) = sp.row(s + i);
                let mut acc = 0.0;
                for (&c, &h) in cols.iter().zip(vals) {
                    acc += h * dx[c];
                }
                *zi = v[s + i] - acc;
            }
        }
        let rb = &rd[s + s * ldr..];
        let needs_full = (s..e).any(|i| sp.row(i).0.iter().any(|&c| c >= 4));
        if needs_full && !full {
            mirror_lower(pn.as_mut_slice(), ldp, n);
        }
        norm2 += row_block(sc, sp, pn, u, dx, n4, (s, e), (rb, ldr))?;
        full = false;
    }
    if !full {
        mirror_lower(pn.as_mut_slice(), ldp, n);
    }
    Ok(norm2)
}

/// The touched columns of rows `s..e` in first-seen order into `cols`, their number t; `None` when there are
/// more than `limit`.
#[inline(always)]
fn touched_columns(sp: &RowSparse, s: usize, e: usize, cols: &mut [usize; RANK_T_MAX], limit: usize) -> Option<usize> {
    let mut t = 0usize;
    for i in s..e {
        for &c in sp.row(i).0 {
            if !cols[..t].contains(&c) {
                if t == limit {
                    return None;
                }
                cols[t] = c;
                t += 1;
            }
        }
    }
    Some(t)
}

/// Processes the collected rank group `sc.group` (touched columns `tcols`) in the rank form, mirroring P
/// first when it needs columns that are not current; returns its share of vᵀ S⁻¹ v and clears the group.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn flush_group<const NC: usize>(
    sc: &mut SeqScratch,
    sp: &RowSparse,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n: usize,
    n4: usize,
    tcols: &[usize],
    full: &mut bool,
    v: &[f64],
    (rd, ldr): (&[f64], usize),
) -> Result<f64> {
    if sc.group.is_empty() {
        return Ok(0.0);
    }
    if !*full && tcols.iter().any(|&c| c >= 4) {
        let ldp = pn.rows_max();
        mirror_lower(pn.as_mut_slice(), ldp, n);
        *full = true;
    }
    let r = rank_group(sc, sp, pn, u, dx, n4, tcols, v, (rd, ldr));
    sc.group.clear();
    if !tcols.is_empty() {
        *full = false;
    }
    r
}

/// Factorises R_b (check) and S_b (in `sc.sb`, in place); maps failures to the errors of the batch form.
/// Blocks of ≤ 8 rows go through [`cholesky_fixed_pair`] on stack copies (the same numbers as
/// [`cholesky_small_pair`], ≈ 5× fewer instructions at m_b = 6; R_b's factor is not kept, only checked).
#[inline(always)]
fn factor_pair(sc: &mut SeqScratch, mb: usize, s: usize, m: usize, (rb, ldr): (&[f64], usize)) -> Result<()> {
    let lds = sc.sb.rows_max();
    let (r_ok, s_ok) = match mb {
        1 => factor_fixed::<1>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        2 => factor_fixed::<2>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        3 => factor_fixed::<3>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        4 => factor_fixed::<4>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        5 => factor_fixed::<5>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        6 => factor_fixed::<6>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        7 => factor_fixed::<7>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        8 => factor_fixed::<8>(sc.sb.as_mut_slice(), lds, (rb, ldr)),
        _ => cholesky_small_pair((sc.lrb.as_mut_slice(), lds, Some((rb, ldr))), (sc.sb.as_mut_slice(), lds, None), mb),
    };
    r_ok.map_err(|pivot| KalmanError::NotPositiveDefinite {
        matrix: "measurement covariance R",
        pivot: s + pivot,
        dim: m,
    })?;
    s_ok.map_err(|pivot| KalmanError::NotPositiveDefinite {
        matrix: "innovation covariance S = H P Hᵀ + R",
        pivot: s + pivot,
        dim: m,
    })
}

/// [`factor_pair`] for m_b = N ≤ 8: the lower triangles of R_b (at `rb`, stride `ldr`) and S_b (at `sd`,
/// stride `lds`) copied to the stack, factorised, L_b written back over S_b.
#[inline(always)]
fn factor_fixed<const N: usize>(
    sd: &mut [f64],
    lds: usize,
    (rb, ldr): (&[f64], usize),
) -> (core::result::Result<(), usize>, core::result::Result<(), usize>) {
    assert!((N - 1) * (lds + 1) < sd.len() && (N - 1) * (ldr + 1) < rb.len(), "factor_fixed: out of bounds");
    let mut r = [[0.0f64; N]; N];
    let mut a = [[0.0f64; N]; N];
    for j in 0..N {
        for i in j..N {
            r[j][i] = rb[i + j * ldr];
            a[j][i] = sd[i + j * lds];
        }
    }
    let out = cholesky_fixed_pair(&mut r, &mut a);
    for j in 0..N {
        for i in j..N {
            sd[i + j * lds] = a[j][i];
        }
    }
    out
}

/// One block in the row form; returns z_bᵀ z_b. `sc.z` holds ṽ_b on entry.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn row_block(
    sc: &mut SeqScratch,
    sp: &RowSparse,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n4: usize,
    (s, e): (usize, usize),
    (rb, ldr): (&[f64], usize),
) -> Result<f64> {
    let mb = e - s;
    let ldp = pn.rows_max();
    let ldu = u.rows_max();
    let lds = sc.sb.rows_max();
    {
        let pd = pn.as_slice();
        let ud = u.as_mut_slice();
        // U = P H_bᵀ: column i = Σ_k h_ik P[:, c_ik].
        for i in 0..mb {
            let (cols, vals) = sp.row(s + i);
            let ui = &mut ud[i * ldu..i * ldu + n4];
            match cols.first() {
                None => ui.fill(0.0),
                Some(&c0) => {
                    scale_copy(ui, vals[0], &pd[c0 * ldp..c0 * ldp + n4]);
                    for (&c, &h) in cols[1..].iter().zip(&vals[1..]) {
                        axpy_add(ui, h, &pd[c * ldp..c * ldp + n4]);
                    }
                }
            }
        }
        // S_b = H_b U + R_b, lower triangle.
        let sbd = sc.sb.as_mut_slice();
        for i in 0..mb {
            let ui = &ud[i * ldu..i * ldu + n4];
            for r in i..mb {
                let (cols, vals) = sp.row(s + r);
                let mut acc = 0.0;
                for (&c, &h) in cols.iter().zip(vals) {
                    acc += h * ui[c];
                }
                sbd[r + i * lds] = rb[r + i * ldr] + acc;
            }
        }
    }
    factor_pair(sc, mb, s, sp.rows(), (rb, ldr))?;
    let ld = sc.sb.as_slice();
    // Yᵀ = U L_b⁻ᵀ (in place, column k ← (U_k − Σ_{j<k} L_kj Yᵀ_j) / L_kk), z_b = L_b⁻¹ ṽ_b, Δx += Yᵀ z_b.
    {
        let ud = u.as_mut_slice();
        for k in 0..mb {
            let (done, rest) = ud.split_at_mut(k * ldu);
            let uk = &mut rest[..n4];
            for j in 0..k {
                let lkj = ld[k + j * lds];
                if lkj != 0.0 {
                    axpy_sub(uk, lkj, &done[j * ldu..j * ldu + n4]);
                }
            }
            scale(uk, 1.0 / ld[k + k * lds]);
        }
    }
    let z = &mut sc.z[..mb];
    solve_lower(ld, lds, mb, z);
    let ud = u.as_slice();
    for (i, &zi) in z.iter().enumerate() {
        axpy_add(dx, zi, &ud[i * ldu..i * ldu + n4]);
    }
    // P ← P − Yᵀ Y (lower triangle).
    syrk4_sub_lower(pn.as_mut_slice(), ldp, ud, ldu, n4, mb);
    Ok(dot(z, z))
}

/// A group of blocks in the rank-t form (module docs); returns its share of vᵀ S⁻¹ v. The group's blocks are
/// `sc.group` (each at most [`RANK_ROWS_MAX`] rows), their touched columns `tcols` (t ≤ [`RANK_T_MAX`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rank_group(
    sc: &mut SeqScratch,
    sp: &RowSparse,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n4: usize,
    tcols: &[usize],
    v: &[f64],
    (rd, ldr): (&[f64], usize),
) -> Result<f64> {
    const T1: usize = RANK_T_MAX + 1;
    const ROWS: usize = RANK_T_MAX + RANK_ROWS_MAX;
    let t = tcols.len();
    let m = sp.rows();
    // [R_t | w] (row i of the t × (t + 1) upper trapezoid) accumulated over the blocks, and ρ².
    let mut rt = [[0.0f64; T1]; RANK_T_MAX];
    let mut rho2 = 0.0;
    for &(s, e) in &sc.group {
        let mb = e - s;
        // L_R (column-major: l[j][i] = (i, j)), R_b's lower triangle.
        let mut l = [[0.0f64; RANK_ROWS_MAX]; RANK_ROWS_MAX];
        for j in 0..mb {
            for i in j..mb {
                l[j][i] = rd[(s + i) + (s + j) * ldr];
            }
        }
        cholesky_rows(&mut l, mb).map_err(|pivot| KalmanError::NotPositiveDefinite {
            matrix: "measurement covariance R",
            pivot: s + pivot,
            dim: m,
        })?;
        // The stack [R_t | w; L_R⁻¹ (C | ṽ_b)], column-major: a[k][i] = (i, k), rows 0..t from rt.
        let mut a = [[0.0f64; ROWS]; T1];
        for k in 0..=t {
            for i in 0..t {
                a[k][i] = rt[i][k];
            }
        }
        for i in 0..mb {
            let (cols, vals) = sp.row(s + i);
            let mut acc = 0.0;
            for (&c, &h) in cols.iter().zip(vals) {
                acc += h * dx[c];
                let k = tcols.iter().position(|&tc| tc == c).unwrap_or(0);
                a[k][t + i] = h;
            }
            a[t][t + i] = v[s + i] - acc;
        }
        // Whitening: L_R⁻¹ on every column (forward substitution).
        for col in a.iter_mut().take(t + 1) {
            let x = &mut col[t..t + mb];
            for j in 0..mb {
                let xj = x[j] / l[j][j];
                x[j] = xj;
                if xj != 0.0 {
                    for i in (j + 1)..mb {
                        x[i] -= l[j][i] * xj;
                    }
                }
            }
        }
        // Householder QR of the t columns over the t + m_b rows; the last column follows (Qᵀ).
        let rows = t + mb;
        for k in 0..t {
            let mut nrm2 = 0.0;
            for i in k..rows {
                nrm2 += a[k][i] * a[k][i];
            }
            let norm = nrm2.sqrt();
            if norm == 0.0 {
                continue;
            }
            let x0 = a[k][k];
            let alpha = if x0 > 0.0 { -norm } else { norm };
            // v = x − α e₁ (kept in column k), β = 2 / vᵀv = 1 / (α (α − x₀)).
            a[k][k] = x0 - alpha;
            let beta = 1.0 / (alpha * (alpha - x0));
            let (head, tail) = a.split_at_mut(k + 1);
            let vk = &head[k];
            for col in tail.iter_mut().take(t - k) {
                let mut g = 0.0;
                for i in k..rows {
                    g += vk[i] * col[i];
                }
                let g = -beta * g;
                for i in k..rows {
                    col[i] += g * vk[i];
                }
            }
            head[k][k] = alpha;
        }
        for i in 0..t {
            for k in 0..=t {
                rt[i][k] = if k >= i { a[k][i] } else { 0.0 };
            }
        }
        for i in t..rows {
            rho2 += a[t][i] * a[t][i];
        }
    }
    if t == 0 {
        return Ok(rho2);
    }
    let s0 = sc.group[0].0;
    let ldp = pn.rows_max();
    let ldu = u.rows_max();
    // K = I + R_t P[T, T] R_tᵀ = L_K L_Kᵀ (S is positive definite iff K is).
    let mut k_mat = [[0.0f64; RANK_T_MAX]; RANK_T_MAX];
    {
        let pd = pn.as_slice();
        let mut ptt = [[0.0f64; RANK_T_MAX]; RANK_T_MAX];
        for (l, &cl) in tcols.iter().enumerate() {
            for (k, &ck) in tcols.iter().enumerate() {
                ptt[k][l] = pd[ck + cl * ldp];
            }
        }
        // B = R_t P[T, T] (rows i), then K[i][j] (j ≤ i, column-major k_mat[j][i]).
        let mut b = [[0.0f64; RANK_T_MAX]; RANK_T_MAX];
        for i in 0..t {
            for l in 0..t {
                let mut acc = 0.0;
                for k in i..t {
                    acc += rt[i][k] * ptt[k][l];
                }
                b[i][l] = acc;
            }
        }
        for j in 0..t {
            for i in j..t {
                let mut acc = 0.0;
                for l in j..t {
                    acc += b[i][l] * rt[j][l];
                }
                k_mat[j][i] = acc + if i == j { 1.0 } else { 0.0 };
            }
        }
    }
    cholesky_rows(&mut k_mat, t).map_err(|pivot| KalmanError::NotPositiveDefinite {
        matrix: "innovation covariance S = H P Hᵀ + R",
        pivot: s0 + pivot,
        dim: m,
    })?;
    // X = L_K⁻¹ R_t (t × t, rows k: x[k][l]) and z = L_K⁻¹ w (column t).
    let mut x = [[0.0f64; T1]; RANK_T_MAX];
    for col in 0..=t {
        for j in 0..t {
            let mut acc = rt[j][col];
            for q in 0..j {
                acc -= k_mat[q][j] * x[q][col];
            }
            x[j][col] = acc / k_mat[j][j];
        }
    }
    // Yᵀ[:, k] = Σ_l X[k, l] P[:, T_l] (n × t, in `u`), Δx += Yᵀ z, P ← P − Yᵀ Y.
    let mut zz = 0.0;
    {
        let pd = pn.as_slice();
        let ud = u.as_mut_slice();
        for k in 0..t {
            let yk = &mut ud[k * ldu..k * ldu + n4];
            let c = tcols[0];
            scale_copy(yk, x[k][0], &pd[c * ldp..c * ldp + n4]);
            for (l, &cl) in tcols.iter().enumerate().skip(1) {
                axpy_add(yk, x[k][l], &pd[cl * ldp..cl * ldp + n4]);
            }
            let zk = x[k][t];
            zz += zk * zk;
            axpy_add(dx, zk, &ud[k * ldu..k * ldu + n4]);
        }
    }
    syrk4_sub_lower(pn.as_mut_slice(), ldp, u.as_slice(), ldu, n4, t);
    Ok(rho2 + zz)
}

/// Cholesky factorisation A = L Lᵀ of the leading n × n block of a stack matrix (`a[j][i]` = entry (i, j),
/// lower triangle), in place, column by column (the order of [`crate::kernels::cholesky_fixed_pair`]).
/// Returns `Err(j)` for the first pivot that is not > 0 or not finite.
#[inline(always)]
fn cholesky_rows<const N: usize>(a: &mut [[f64; N]; N], n: usize) -> core::result::Result<(), usize> {
    for j in 0..n {
        crate::kernels::cholesky_column(a, j, n)?;
    }
    Ok(())
}
