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
//! # Blocks that touch few columns
//!
//! A block whose rows touch only t ≤ m_b/2 distinct state columns T (the code DDs: the 3 position columns)
//! changes P by a rank-t term. With H_b = C E_T (C = H_b[:, T], m_b × t) and C̃ = L_b⁻¹ C = Q [R_t; 0] (a
//! Householder QR, stable also when C is rank deficient):
//! Yᵀ Y = P[:, T] C̃ᵀ C̃ P[T, :] = Y'ᵀ Y' with Y' = R_t P[T, :] (t × n), and Δx += Y'ᵀ w with w the first
//! t entries of Qᵀ z_b. The downdate then costs n² t/2 instead of n² m_b/2.
//!
//! Blocks of ≤ 8 rows (all of them: larger blocks take the batch form) factorise R_b and S_b on stack arrays
//! with constant trip counts ([`crate::kernels::cholesky_fixed_pair`], the same numbers as the slice
//! version): on the engine's epoch (4 blocks of 6) 14 700 → 7 600 instructions per update for the eight
//! factorisations, the update 67 500 → 60 400 (`examples/profile.rs engine_update` − `engine_fill`).
//!
//! Every block's R_b is factorised too (R must be positive definite: R is iff every R_b is). P is kept
//! exactly symmetric (lower triangle computed, mirrored after each block).

use crate::dense::pad4;
use crate::dense::Buf;
use crate::error::{KalmanError, Result};
use crate::kernels::{
    axpy_add, axpy_sub, cholesky_fixed_pair, cholesky_small_pair, dot, mirror_lower, scale, scale_copy, solve_lower,
    syrk4_sub_lower,
};
use crate::sparse::RowSparse;

/// Scratch of the sequential update, sized once for `m_max` rows and `n_max` states.
#[derive(Debug)]
pub(crate) struct SeqScratch {
    /// S_b, factorised in place into L_b (stride `m_max`).
    sb: Buf,
    /// The Cholesky factor of R_b (positive-definiteness check).
    lrb: Buf,
    /// Rank form: C (m_b × t) then C̃ = L_b⁻¹ C, with z_b in column t; then overwritten by its QR.
    c: Buf,
    /// Rank form: P[T, T] (t × t), then M = C P[T, T] (m_b × t) in `mc`.
    ptt: Buf,
    mc: Buf,
    /// Rank form: the touched columns T (first-seen order) and, per state column, (stamp, position in T).
    tcols: Vec<usize>,
    tpos: Vec<(u32, u32)>,
    stamp: u32,
    /// The sequential innovation of a block, then z_b.
    z: Vec<f64>,
    /// Consecutive diagonal blocks of R, `[start, end)`.
    pub(crate) blocks: Vec<(usize, usize)>,
    /// Per column of R, the last row that may hold a lower-triangle nonzero (see `measurement::block_end`).
    pub(crate) r_last: Vec<usize>,
}

impl SeqScratch {
    pub(crate) fn new(m_max: usize, n_max: usize) -> Self {
        let m = m_max.max(1);
        Self {
            sb: Buf::new(m, m),
            lrb: Buf::new(m, m),
            c: Buf::new(m, m + 1),
            ptt: Buf::new(m, m),
            mc: Buf::new(m, m),
            tcols: vec![0; m],
            tpos: vec![(0, 0); n_max.max(1)],
            stamp: 0,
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
    // P ← P⁻ (then updated in place, block by block), over n4 = pad4(n) rows: rows n..n4 of P⁻ are zero
    // (outside n × n), so they are in P and in every column operation below (U, Yᵀ, the downdate), which
    // then run on whole 4-vectors.
    let ldp = pn.rows_max();
    let n4 = pad4(n);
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
    // Whether the upper triangle of P is current (P⁻ is full; each downdate writes the lower triangle and
    // the diagonal 4 × 4 blocks, so only columns < 4 stay readable in full without a mirror).
    let mut full = true;
    let mut norm2 = 0.0;
    let nb = sc.blocks.len();
    for bi in 0..nb {
        let (s, e) = sc.blocks[bi];
        let mb = e - s;
        // The block's touched columns (first-seen order).
        sc.stamp = sc.stamp.wrapping_add(1);
        if sc.stamp == 0 {
            sc.tpos.iter_mut().for_each(|t| *t = (0, 0));
            sc.stamp = 1;
        }
        let mut t = 0usize;
        'rows: for i in s..e {
            for &c in sp.row(i).0 {
                if sc.tpos[c].0 != sc.stamp {
                    // The rank form pays for its QR and M = C P[T, T] only when t is well below m_b.
                    if 2 * (t + 1) > mb {
                        t = mb;
                        break 'rows;
                    }
                    sc.tpos[c] = (sc.stamp, t as u32);
                    sc.tcols[t] = c;
                    t += 1;
                }
            }
        }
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
        if 2 * t <= mb {
            norm2 += rank_block(sc, sp, pn, u, dx, n4, (s, e), t, (rb, ldr))?;
        } else {
            norm2 += row_block(sc, sp, pn, u, dx, n4, (s, e), (rb, ldr))?;
        }
        full = false;
    }
    if !full {
        mirror_lower(pn.as_mut_slice(), ldp, n);
    }
    Ok(norm2)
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

/// One block in the rank-t form (module docs); returns z_bᵀ z_b. `sc.z` holds ṽ_b on entry, `sc.tcols[..t]`
/// the touched columns and `sc.tpos` their positions.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rank_block(
    sc: &mut SeqScratch,
    sp: &RowSparse,
    pn: &mut Buf,
    u: &mut Buf,
    dx: &mut [f64],
    n4: usize,
    (s, e): (usize, usize),
    t: usize,
    (rb, ldr): (&[f64], usize),
) -> Result<f64> {
    let mb = e - s;
    let ldp = pn.rows_max();
    let ldu = u.rows_max();
    let lds = sc.sb.rows_max();
    let ldc = sc.c.rows_max();
    {
        let tcols = &sc.tcols[..t];
        // C = H_b[:, T] (m_b × t), P[T, T], M = C P[T, T], S_b = M Cᵀ + R_b (lower).
        let cd = sc.c.as_mut_slice();
        for k in 0..t {
            cd[k * ldc..k * ldc + mb].fill(0.0);
        }
        for i in 0..mb {
            let (cols, vals) = sp.row(s + i);
            for (&c, &h) in cols.iter().zip(vals) {
                cd[i + sc.tpos[c].1 as usize * ldc] = h;
            }
        }
        let pd = pn.as_slice();
        let ptt = sc.ptt.as_mut_slice();
        for (l, &cl) in tcols.iter().enumerate() {
            for (k, &ck) in tcols.iter().enumerate() {
                ptt[k + l * ldc] = pd[ck + cl * ldp];
            }
        }
        let mc = sc.mc.as_mut_slice();
        for l in 0..t {
            let ml = &mut mc[l * ldc..l * ldc + mb];
            ml.fill(0.0);
            for k in 0..t {
                axpy_add(ml, ptt[k + l * ldc], &cd[k * ldc..k * ldc + mb]);
            }
        }
        let sbd = sc.sb.as_mut_slice();
        for i in 0..mb {
            for r in i..mb {
                let mut acc = 0.0;
                for l in 0..t {
                    acc += mc[r + l * ldc] * cd[i + l * ldc];
                }
                sbd[r + i * lds] = rb[r + i * ldr] + acc;
            }
        }
    }
    factor_pair(sc, mb, s, sp.rows(), (rb, ldr))?;
    let ld = sc.sb.as_slice();
    let cd = sc.c.as_mut_slice();
    // C̃ = L_b⁻¹ C, and z_b = L_b⁻¹ ṽ_b in column t.
    cd[t * ldc..t * ldc + mb].copy_from_slice(&sc.z[..mb]);
    for k in 0..=t {
        solve_lower(ld, lds, mb, &mut cd[k * ldc..k * ldc + mb]);
    }
    let zz = {
        let z = &cd[t * ldc..t * ldc + mb];
        dot(z, z)
    };
    // Householder QR of [C̃ | z]: C̃ = Q [R_t; 0], column t becomes Qᵀ z.
    for k in 0..t {
        let (head, tail) = cd.split_at_mut((k + 1) * ldc);
        let x = &mut head[k * ldc + k..k * ldc + mb];
        let norm = dot(x, x).sqrt();
        if norm == 0.0 {
            continue;
        }
        let alpha = if x[0] > 0.0 { -norm } else { norm };
        // v = x − α e₁ (kept in x), β = 2 / vᵀv = 1 / (α (α − x₀)).
        x[0] -= alpha;
        let beta = 1.0 / (alpha * (alpha - (x[0] + alpha)));
        let vk = &*x;
        for j in (k + 1)..=t {
            let col = &mut tail[(j - k - 1) * ldc + k..(j - k - 1) * ldc + mb];
            let g = -beta * dot(vk, col);
            for (cv, &vv) in col.iter_mut().zip(vk) {
                *cv += g * vv;
            }
        }
        head[k * ldc + k] = alpha;
    }
    // Yᵀ[:, k] = Σ_{l ≥ k} R_t[k, l] P[:, T_l] (n × t, in `u`), Δx += Yᵀ w, P ← P − Yᵀ Y.
    {
        let tcols = &sc.tcols[..t];
        let pd = pn.as_slice();
        let ud = u.as_mut_slice();
        for k in 0..t {
            let yk = &mut ud[k * ldu..k * ldu + n4];
            let c = tcols[k];
            scale_copy(yk, cd[k + k * ldc], &pd[c * ldp..c * ldp + n4]);
            for (l, &cl) in tcols.iter().enumerate().skip(k + 1) {
                axpy_add(yk, cd[k + l * ldc], &pd[cl * ldp..cl * ldp + n4]);
            }
        }
        for k in 0..t {
            axpy_add(dx, cd[k + t * ldc], &ud[k * ldu..k * ldu + n4]);
        }
    }
    syrk4_sub_lower(pn.as_mut_slice(), ldp, u.as_slice(), ldu, n4, t);
    Ok(zz)
}
