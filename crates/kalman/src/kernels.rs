//! Hand-written dense kernels for the epoch-sized matrices of the update and the resolve step (n ≈ 3…100
//! states, m ≈ 1…200 measurements, q ≤ 100 ambiguities), on column-major slices with an explicit column
//! stride `ld` (entry (i, j) at `i + j * ld`, the layout of [`crate::dense::Buf`]).
//!
//! # Why not faer here
//!
//! At these sizes a faer call spends more in dispatch, blocking and workspace set-up than in arithmetic:
//! profiled with callgrind on the 9-satellite L1+L2 update (n = 21, m = 32), the two 32 × 32 Cholesky
//! factorisations (R and S) took ≈ 40 000 instructions and the eight products ≈ 146 000, i.e. 60 % of
//! the update for ≈ 30 000 useful multiply-adds. The loops below are written so that every inner loop is
//! an axpy over a contiguous column, x ← x ± a·y, which LLVM vectorises *without reassociating*: the result
//! is bit for bit that of the scalar loop whatever the vector width, so the AVX2 instantiation of the
//! update (runtime-detected, [`crate::filter`]) and the baseline x86-64 build give identical numbers.
//! Reductions (dot products) stay scalar and sequential for the same reason. Zero multipliers are skipped
//! (exactly: x − 0·y = x for finite y), which makes the Cholesky factor of a block-diagonal R cost only
//! its blocks.
//!
//! faer is still used where its cost is amortised or irrelevant: the user-facing views (`MatRef`), the
//! prediction's Φ P Φᵀ (n_dyn ≤ 9 rows) and the tests' independent references.

// Register-block code indexes fixed-size arrays by position on purpose.
#![allow(clippy::needless_range_loop)]

/// x ← x − a·y (elementwise, so bit-exact whatever the vector width). Written as straight-line 4-wide
/// chunks on raw pointers (plus a scalar tail): LLVM's loop vectoriser, which at these lengths (n ≈ 5…20)
/// spends ~200 instructions per call on runtime alias checks, leaves such a loop alone, and the chunk body
/// becomes one vector operation (SLP).
#[inline(always)]
pub(crate) fn axpy_sub(x: &mut [f64], a: f64, y: &[f64]) {
    let n = x.len().min(y.len());
    let (xp, yp) = (x.as_mut_ptr(), y.as_ptr());
    let mut i = 0;
    // SAFETY: every index is < n ≤ both lengths; x and y are distinct borrows (no overlap).
    unsafe {
        while i + 4 <= n {
            let (x0, x1, x2, x3) = (*xp.add(i), *xp.add(i + 1), *xp.add(i + 2), *xp.add(i + 3));
            let (y0, y1, y2, y3) = (*yp.add(i), *yp.add(i + 1), *yp.add(i + 2), *yp.add(i + 3));
            *xp.add(i) = x0 - a * y0;
            *xp.add(i + 1) = x1 - a * y1;
            *xp.add(i + 2) = x2 - a * y2;
            *xp.add(i + 3) = x3 - a * y3;
            i += 4;
        }
        while i < n {
            *xp.add(i) -= a * *yp.add(i);
            i += 1;
        }
    }
}

/// x ← x + a·y: [`axpy_sub`] with −a (x − (−a)·y is x + a·y bit for bit: negation is exact).
#[inline(always)]
pub(crate) fn axpy_add(x: &mut [f64], a: f64, y: &[f64]) {
    axpy_sub(x, -a, y);
}

/// x ← a·y (elementwise; as [`axpy_sub`]).
#[inline(always)]
pub(crate) fn scale_copy(x: &mut [f64], a: f64, y: &[f64]) {
    let n = x.len().min(y.len());
    let (xp, yp) = (x.as_mut_ptr(), y.as_ptr());
    let mut i = 0;
    // SAFETY: as in `axpy_sub`.
    unsafe {
        while i + 4 <= n {
            let (y0, y1, y2, y3) = (*yp.add(i), *yp.add(i + 1), *yp.add(i + 2), *yp.add(i + 3));
            *xp.add(i) = a * y0;
            *xp.add(i + 1) = a * y1;
            *xp.add(i + 2) = a * y2;
            *xp.add(i + 3) = a * y3;
            i += 4;
        }
        while i < n {
            *xp.add(i) = a * *yp.add(i);
            i += 1;
        }
    }
}

/// x ← a·x (elementwise; as [`axpy_sub`]).
#[inline(always)]
pub(crate) fn scale(x: &mut [f64], a: f64) {
    let n = x.len();
    let xp = x.as_mut_ptr();
    let mut i = 0;
    // SAFETY: every index is < n.
    unsafe {
        while i + 4 <= n {
            let (x0, x1, x2, x3) = (*xp.add(i), *xp.add(i + 1), *xp.add(i + 2), *xp.add(i + 3));
            *xp.add(i) = a * x0;
            *xp.add(i + 1) = a * x1;
            *xp.add(i + 2) = a * x2;
            *xp.add(i + 3) = a * x3;
            i += 4;
        }
        while i < n {
            *xp.add(i) *= a;
            i += 1;
        }
    }
}

/// Dot product Σ x_i y_i in four interleaved partial sums (lane i mod 4, combined as (s₀ + s₁) + (s₂ + s₃)):
/// a fixed order, so deterministic, and four times shorter a dependency chain than the sequential sum.
#[inline(always)]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0f64; 4];
    let mut xc = x.chunks_exact(4);
    let mut yc = y.chunks_exact(4);
    for (a, b) in (&mut xc).zip(&mut yc) {
        for l in 0..4 {
            acc[l] += a[l] * b[l];
        }
    }
    for (l, (a, b)) in xc.remainder().iter().zip(yc.remainder()).enumerate() {
        acc[l] += a * b;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Whether every value is finite (a branch-free fold, vectorised).
#[inline(always)]
pub(crate) fn all_finite(x: &[f64]) -> bool {
    x.iter().fold(true, |ok, v| ok & v.is_finite())
}

/// Column width of the register blocks of [`gemm_nt`] and of the panels of the factorisations.
const NB: usize = 4;

/// What [`gemm_nt`] adds its product to.
#[derive(Clone, Copy)]
pub(crate) enum Base<'a> {
    /// D itself: D ← D + α Σ.
    Acc,
    /// Zero: D ← α Σ.
    Zero,
    /// Another matrix C (stride `ld`, block at row `r`, column `c`): D ← C + α Σ. Fuses the copy of C
    /// into the product (a short `copy_from_slice` per column is a `memcpy` call, costlier than the data).
    From(&'a [f64], usize, (usize, usize)),
}

/// D[dr + i, dc + t] ← B[i, t] + α Σ_{k ∈ ks} X[xr + i, k] · Y(yr + t, k) for i < `rows`, t < `cols`, B per
/// [`Base`], where X is column-major (stride `ldx`) and Y(c, k) = `y[c * ycs + k * yks]` (Y = a
/// column-major matrix: `ycs = 1`, `yks = ld`; Y = its transpose: `ycs = ld`, `yks = 1`).
///
/// Register blocks of 8 (then 4, then 1) rows × 4 columns accumulate Σ_k in order (k ascending), then add
/// α·Σ to B: per k, one or two vector loads of X and four broadcasts of Y for up to 32 multiply-adds. Every
/// entry is computed with the same order of operations whichever block it falls in.
///
/// Panics if an index would fall outside a slice (an internal invariant, checked once per call).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn gemm_nt(
    d: &mut [f64],
    ldd: usize,
    (dr, dc): (usize, usize),
    x: &[f64],
    ldx: usize,
    xr: usize,
    y: &[f64],
    (ycs, yks): (usize, usize),
    yr: usize,
    (rows, cols): (usize, usize),
    ks: core::ops::Range<usize>,
    alpha: f64,
    base: Base<'_>,
) {
    if rows == 0 || cols == 0 || (ks.is_empty() && matches!(base, Base::Acc)) {
        return;
    }
    let (k0, nk) = (ks.start, ks.end.saturating_sub(ks.start));
    // The largest index each operand is read or written at.
    assert!(dr + rows - 1 + (dc + cols - 1) * ldd < d.len(), "gemm_nt: D out of bounds");
    if nk > 0 {
        assert!(xr + rows - 1 + (ks.end - 1) * ldx < x.len(), "gemm_nt: X out of bounds");
        assert!((yr + cols - 1) * ycs + (ks.end - 1) * yks < y.len(), "gemm_nt: Y out of bounds");
    }
    let (bp, ldb, br, bc) = match base {
        Base::From(c, ldc, (cr, cc)) => {
            assert!(cr + rows - 1 + (cc + cols - 1) * ldc < c.len(), "gemm_nt: C out of bounds");
            (c.as_ptr(), ldc, cr, cc)
        }
        _ => (d.as_ptr(), ldd, dr, dc),
    };
    let (dp, xp, yp) = (d.as_mut_ptr(), x.as_ptr(), y.as_ptr());
    let mut c = 0;
    while c < cols {
        let full = cols - c >= NB;
        let mut r = 0;
        // SAFETY (all calls below): the block starts at row r < rows, column c < cols, and spans at most the
        // rows and columns left (r + R ≤ rows, c + C ≤ cols) and the k range: every index it forms is at most
        // the maximum asserted above (for X and Y only when nk > 0, the only case they are read).
        macro_rules! run {
            ($rr:literal, $mode:literal) => {
                unsafe {
                    let dpb = dp.add(dr + r + (dc + c) * ldd);
                    let bpb = bp.add(br + r + (bc + c) * ldb);
                    let xpb = xp.wrapping_add(xr + r + k0 * ldx);
                    let ypb = yp.wrapping_add((yr + c) * ycs + k0 * yks);
                    if full {
                        block::<$rr, NB, $mode>(dpb, ldd, bpb, ldb, xpb, ldx, ypb, ycs, yks, nk, alpha);
                    } else {
                        for t in 0..cols - c {
                            block::<$rr, 1, $mode>(
                                dpb.add(t * ldd),
                                ldd,
                                bpb.add(t * ldb),
                                ldb,
                                xpb,
                                ldx,
                                ypb.wrapping_add(t * ycs),
                                ycs,
                                yks,
                                nk,
                                alpha,
                            );
                        }
                    }
                }
            };
        }
        macro_rules! rows_of {
            ($mode:literal) => {{
                while r + 8 <= rows {
                    run!(8, $mode);
                    r += 8;
                }
                if r + 4 <= rows {
                    run!(4, $mode);
                    r += 4;
                }
                while r < rows {
                    run!(1, $mode);
                    r += 1;
                }
            }};
        }
        match base {
            Base::Zero => rows_of!(1),
            _ => rows_of!(0),
        }
        c += NB;
    }
}

/// One R × C register block of [`gemm_nt`]: D[s, t] ← B[s, t] + α Σ_{k < nk} X[s, k] Y(t, k), pointers at
/// the block's first entries; B = 0 when `ZERO == 1`, else read at `b` (stride `ldb`; D itself or C).
///
/// # Safety
/// Every `d[s + t·ldd]`, `b[s + t·ldb]`, `x[s + k·ldx]` and `y[t·ycs + k·yks]` for s < R, t < C, k < nk
/// must be in bounds of one allocation, and D must not overlap X or Y.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn block<const R: usize, const C: usize, const ZERO: u8>(
    d: *mut f64,
    ldd: usize,
    b: *const f64,
    ldb: usize,
    x: *const f64,
    ldx: usize,
    y: *const f64,
    ycs: usize,
    yks: usize,
    nk: usize,
    alpha: f64,
) {
    let mut acc = [[0.0f64; R]; C];
    for k in 0..nk {
        let mut xs = [0.0f64; R];
        for (s, v) in xs.iter_mut().enumerate() {
            *v = unsafe { *x.add(s + k * ldx) };
        }
        for (t, at) in acc.iter_mut().enumerate() {
            let yt = unsafe { *y.add(t * ycs + k * yks) };
            for s in 0..R {
                at[s] += xs[s] * yt;
            }
        }
    }
    for (t, at) in acc.iter().enumerate() {
        for (s, &a) in at.iter().enumerate() {
            let base = if ZERO == 1 { 0.0 } else { unsafe { *b.add(s + t * ldb) } };
            unsafe { *d.add(s + t * ldd) = base + alpha * a };
        }
    }
}

/// Cholesky factorisation A = L Lᵀ of the leading n × n block, in place, left-looking by panels of 4
/// columns: the panel is reduced by the finished columns with [`gemm_nt`], then factorised column by
/// column. Reads and overwrites the lower triangle only.
///
/// With `src = Some((c, ldc))` the matrix is read from the lower triangle of C (stride `ldc`) instead of
/// `a`, the copy fused into the panel products; `a` then only receives L.
///
/// Returns `Err(j)` for the first pivot that is not > 0 or not finite (NaN included).
#[inline(always)]
pub(crate) fn cholesky_lower(a: &mut [f64], ld: usize, n: usize, src: Option<(&[f64], usize)>) -> Result<(), usize> {
    let mut jb = 0;
    while jb < n {
        cholesky_panel(a, ld, n, src, jb)?;
        jb += NB;
    }
    Ok(())
}

/// One factorisation for [`cholesky_lower_pair`]: (matrix, stride, dimension, source as in [`cholesky_lower`]).
pub(crate) type CholeskyJob<'a> = (&'a mut [f64], usize, usize, Option<(&'a [f64], usize)>);

/// Two independent factorisations of [`cholesky_lower`] advanced panel by panel in turn: each panel's
/// diagonal block is a chain of dependent square roots and divisions, and interleaving two such chains
/// keeps the core busy during each other's latency (the measurement update factorises R, for its
/// positive-definiteness check, and S). Results as for two separate calls; a failure of one stops it, not
/// the other.
#[inline(always)]
pub(crate) fn cholesky_lower_pair(
    (a, lda, na, srca): CholeskyJob<'_>,
    (b, ldb, nb, srcb): CholeskyJob<'_>,
) -> (Result<(), usize>, Result<(), usize>) {
    let (mut ra, mut rb) = (Ok(()), Ok(()));
    let mut jb = 0;
    while jb < na.max(nb) {
        if ra.is_ok() && jb < na {
            ra = cholesky_panel(a, lda, na, srca, jb);
        }
        if rb.is_ok() && jb < nb {
            rb = cholesky_panel(b, ldb, nb, srcb, jb);
        }
        jb += NB;
    }
    (ra, rb)
}

/// Panel `jb..jb+4` of [`cholesky_lower`]: reduced by the finished columns (gemm, reading the source matrix
/// when given), its diagonal block factorised column by column, the rows below solved with [`trsm_panel`].
#[inline(always)]
fn cholesky_panel(a: &mut [f64], ld: usize, n: usize, src: Option<(&[f64], usize)>, jb: usize) -> Result<(), usize> {
    let w = NB.min(n - jb);
    let base = match src {
        Some((c, ldc)) => Base::From(c, ldc, (jb, jb)),
        None => Base::Acc,
    };
    let (done, rest) = a.split_at_mut(jb * ld);
    // A[jb.., jb..jb+w] −= L[jb.., ..jb] L[jb..jb+w, ..jb]ᵀ.
    gemm_nt(rest, ld, (jb, 0), done, ld, jb, done, (1, ld), jb, (n - jb, w), 0..jb, -1.0, base);
    // The w × w diagonal block, column by column.
    let mut lb = [[0.0f64; NB]; NB];
    let mut inv = [0.0f64; NB];
    for t in 0..w {
        let j = jb + t;
        let (panel_done, panel_rest) = rest.split_at_mut(t * ld);
        let colj = &mut panel_rest[j..jb + w];
        for s in 0..t {
            let ljs = panel_done[s * ld + j];
            axpy_sub(colj, ljs, &panel_done[s * ld + j..s * ld + jb + w]);
        }
        let d = colj[0];
        if !(d > 0.0) || !d.is_finite() {
            return Err(j);
        }
        // 1/√d as √d · (1/d): the square root and the division run in parallel, not one after the other.
        let (sq, rd) = (d.sqrt(), 1.0 / d);
        colj[0] = sq;
        inv[t] = sq * rd;
        for v in &mut colj[1..] {
            *v *= inv[t];
        }
    }
    for t in 0..w {
        for q in 0..t {
            lb[t][q] = rest[(jb + t) + q * ld];
        }
    }
    // The rows below: L21 = A21 L11⁻ᵀ.
    trsm_panel(rest, ld, jb + w..n, w, &lb, &inv);
    Ok(())
}

/// Solves L x = b in place (forward substitution by columns), L the lower factor in `l`.
#[inline(always)]
pub(crate) fn solve_lower(l: &[f64], ld: usize, n: usize, b: &mut [f64]) {
    for k in 0..n {
        let col = &l[k * ld..k * ld + n];
        let bk = b[k] / col[k];
        b[k] = bk;
        if bk != 0.0 {
            axpy_sub(&mut b[k + 1..n], bk, &col[k + 1..n]);
        }
    }
}

/// Solves Lᵀ x = b in place (backward substitution, sequential dot products).
#[inline(always)]
pub(crate) fn solve_lower_transpose(l: &[f64], ld: usize, n: usize, b: &mut [f64]) {
    for k in (0..n).rev() {
        let col = &l[k * ld..k * ld + n];
        let s = dot(&col[k + 1..n], &b[k + 1..n]);
        b[k] = (b[k] - s) / col[k];
    }
}

/// X ← X L⁻ᵀ for X of m columns (stride `ldx`): column k becomes (X_k − Σ_{j<k} L_kj X_j) / L_kk, by panels
/// of 4 columns (the finished columns enter through [`gemm_nt`]). Only rows `0..rows_of(k)` of column k are
/// computed: `rows_of` (non-decreasing) bounds the nonzero rows, e.g. `|_| rows` for a full X or `k + 1` for
/// X = I (whose rows below that stay as they are, zero).
#[inline(always)]
pub(crate) fn right_solve_lower_transpose(
    l: &[f64],
    ldl: usize,
    m: usize,
    x: &mut [f64],
    ldx: usize,
    rows_of: impl Fn(usize) -> usize,
) {
    let mut kb = 0;
    while kb < m {
        let w = NB.min(m - kb);
        let (done, rest) = x.split_at_mut(kb * ldx);
        if kb > 0 {
            // X[:, kb..kb+w] −= X[:, ..kb] L[kb..kb+w, ..kb]ᵀ over the rows the finished columns can fill.
            let rows = rows_of(kb - 1);
            gemm_nt(rest, ldx, (0, 0), done, ldx, 0, l, (1, ldl), kb, (rows, w), 0..kb, -1.0, Base::Acc);
        }
        let mut lb = [[0.0f64; NB]; NB];
        let mut inv = [0.0f64; NB];
        for t in 0..w {
            inv[t] = 1.0 / l[(kb + t) * (1 + ldl)];
            for q in 0..t {
                lb[t][q] = l[(kb + t) + (kb + q) * ldl];
            }
        }
        trsm_panel(rest, ldx, 0..rows_of(kb + w - 1), w, &lb, &inv);
        kb += w;
    }
}

/// X ← X L⁻¹ for X of `rows` × m (stride `ldx`): from the last panel of 4 columns down,
/// X_j ← (X_j − Σ_{k>j} L_kj X_k) / L_jj.
#[inline(always)]
pub(crate) fn right_solve_lower(l: &[f64], ldl: usize, m: usize, x: &mut [f64], ldx: usize, rows: usize) {
    let mut end = m;
    while end > 0 {
        let w = NB.min(end);
        let jb = end - w;
        let (head, tail) = x.split_at_mut(end * ldx);
        // X[:, jb..end] −= X[:, end..m] · L[end..m, jb..end]  (Y(t, k) = L[k, jb + t]).
        gemm_nt(head, ldx, (0, jb), tail, ldx, 0, &l[end..], (ldl, 1), jb, (rows, w), 0..m - end, -1.0, Base::Acc);
        for t in (0..w).rev() {
            let j = jb + t;
            let (pd, pr) = head.split_at_mut((j + 1) * ldx);
            let xj = &mut pd[j * ldx..j * ldx + rows];
            for s in (t + 1)..w {
                let k = jb + s;
                let lkj = l[k + j * ldl];
                if lkj != 0.0 {
                    let off = (k - j - 1) * ldx;
                    axpy_sub(xj, lkj, &pr[off..off + rows]);
                }
            }
            let inv = 1.0 / l[j + j * ldl];
            for v in xj.iter_mut() {
                *v *= inv;
            }
        }
        end = jb;
    }
}

/// diag(S⁻¹)_i = Σ_k (L⁻ᵀ)²_ik for S = L Lᵀ: T = L⁻ᵀ (upper triangular) from the identity by
/// [`right_solve_lower_transpose`] restricted to the nonzero rows, in `t` (n × n, stride `ldt`), then its
/// row sums of squares into `out`.
#[inline(always)]
pub(crate) fn inverse_diagonal(l: &[f64], ld: usize, n: usize, t: &mut [f64], ldt: usize, out: &mut [f64]) {
    for j in 0..n {
        let c = &mut t[j * ldt..j * ldt + n];
        c.fill(0.0);
        c[j] = 1.0;
    }
    right_solve_lower_transpose(l, ld, n, t, ldt, |k| k + 1);
    let out = &mut out[..n];
    out.fill(0.0);
    for k in 0..n {
        let c = &t[k * ldt..k * ldt + k + 1];
        for (o, v) in out.iter_mut().zip(c) {
            *o += v * v;
        }
    }
}

/// Lower triangle of D = P − Y Yᵀ (n × n, stride `ldd`), Y of n × m (stride `ldy`), P (stride `ldp`), by
/// panels of 4 columns with [`gemm_nt`]. Entries above the diagonal inside a panel's diagonal block are
/// written too; the rest of the upper triangle is not.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn sub_syrk_lower(
    d: &mut [f64],
    ldd: usize,
    p: &[f64],
    ldp: usize,
    y: &[f64],
    ldy: usize,
    n: usize,
    m: usize,
) {
    let mut cb = 0;
    while cb < n {
        let w = NB.min(n - cb);
        gemm_nt(d, ldd, (cb, cb), y, ldy, cb, y, (1, ldy), cb, (n - cb, w), 0..m, -1.0, Base::From(p, ldp, (cb, cb)));
        cb += w;
    }
}

/// One factorisation for [`cholesky_small_pair`]: (matrix, stride, source as in [`cholesky_lower`]).
pub(crate) type SmallJob<'a> = (&'a mut [f64], usize, Option<(&'a [f64], usize)>);

/// Two independent Cholesky factorisations A = L Lᵀ of the same (small) size in place, lower triangle,
/// column by column in turn (their square-root/division chains overlap), for the blocks of the sequential
/// update (n ≲ 16), where the panel machinery of [`cholesky_lower`] costs more than the arithmetic. Results
/// as for two separate factorisations; the first pivot that is not > 0 or not finite stops one (`Err(j)`).
#[inline(always)]
pub(crate) fn cholesky_small_pair(
    (a, lda, srca): SmallJob<'_>,
    (b, ldb, srcb): SmallJob<'_>,
    n: usize,
) -> (Result<(), usize>, Result<(), usize>) {
    let (mut ra, mut rb) = (Ok(()), Ok(()));
    for j in 0..n {
        if ra.is_ok() {
            ra = cholesky_small_column(a, lda, n, srca, j);
        }
        if rb.is_ok() {
            rb = cholesky_small_column(b, ldb, n, srcb, j);
        }
    }
    (ra, rb)
}

/// Cholesky factorisation A = L Lᵀ of one small matrix (see [`cholesky_small_pair`]), column j of n: column j
/// loses Σ_{k<j} L_jk L[j.., k] (axpys over contiguous columns, zero multipliers skipped) and is scaled by
/// 1/√d, computed as √d · (1/d). With `src = Some((c, ldc))` A is read from the lower triangle of C. Returns
/// `Err(j)` if the pivot is not > 0 or not finite.
#[inline(always)]
fn cholesky_small_column(
    a: &mut [f64],
    ld: usize,
    n: usize,
    src: Option<(&[f64], usize)>,
    j: usize,
) -> Result<(), usize> {
    let (done, rest) = a.split_at_mut(j * ld);
    let colj = &mut rest[j..n];
    if let Some((c, ldc)) = src {
        colj.copy_from_slice(&c[j * ldc + j..j * ldc + n]);
    }
    for k in 0..j {
        let ljk = done[k * ld + j];
        if ljk != 0.0 {
            axpy_sub(colj, ljk, &done[k * ld + j..k * ld + n]);
        }
    }
    let d = colj[0];
    if !(d > 0.0) || !d.is_finite() {
        return Err(j);
    }
    let (sq, rd) = (d.sqrt(), 1.0 / d);
    colj[0] = sq;
    scale(&mut colj[1..], sq * rd);
    Ok(())
}

/// Two Cholesky factorisations A = L Lᵀ of N × N matrices (N ≤ 8: the blocks of the sequential update) held
/// in stack arrays, `a[j][i]` = entry (i, j), lower triangle read and overwritten: the operations of
/// [`cholesky_small_column`] in the same order (column j loses L_jk L[j.., k] for k ascending, zero
/// multipliers skipped, then the pivot check and the scaling by √d · (1/d)), so the same numbers, with the
/// columns of the two interleaved as in [`cholesky_small_pair`]; the loops have constant trip counts and
/// unroll. Results as for [`cholesky_small_pair`].
#[inline(always)]
pub(crate) fn cholesky_fixed_pair<const N: usize>(
    a: &mut [[f64; N]; N],
    b: &mut [[f64; N]; N],
) -> (Result<(), usize>, Result<(), usize>) {
    let (mut ra, mut rb) = (Ok(()), Ok(()));
    for j in 0..N {
        if ra.is_ok() {
            ra = cholesky_fixed_column(a, j);
        }
        if rb.is_ok() {
            rb = cholesky_fixed_column(b, j);
        }
    }
    (ra, rb)
}

#[inline(always)]
fn cholesky_fixed_column<const N: usize>(a: &mut [[f64; N]; N], j: usize) -> Result<(), usize> {
    cholesky_column(a, j, N)
}

/// Column `j` of the in-place Cholesky factorisation of the leading `n × n` block of `a` (rows as stored, the
/// lower triangle), columns `0..j` already done: `Err(j)` when the pivot is not > 0 or not finite. Shared by
/// [`cholesky_fixed_column`] (n = N) and the sequential update's blocks (`sequential::cholesky_rows`).
#[inline(always)]
pub(crate) fn cholesky_column<const N: usize>(a: &mut [[f64; N]; N], j: usize, n: usize) -> Result<(), usize> {
    for k in 0..j {
        let ljk = a[k][j];
        if ljk != 0.0 {
            for i in j..n {
                a[j][i] -= ljk * a[k][i];
            }
        }
    }
    let d = a[j][j];
    if !(d > 0.0) || !d.is_finite() {
        return Err(j);
    }
    let (sq, rd) = (d.sqrt(), 1.0 / d);
    a[j][j] = sq;
    let inv = sq * rd;
    for i in (j + 1)..n {
        a[j][i] *= inv;
    }
    Ok(())
}

/// Lower triangle of D ← D − Y Yᵀ in place (D: n4 × n4, stride `ldd`; Y: n4 × r, stride `ldy`) in 4 × 4
/// register blocks, k ascending, for n4 a multiple of 4: the caller pads n to n4 with rows (of D and Y)
/// that are zero, and stay zero (0 − Σ 0·y). Entries above the diagonal inside the diagonal 4 × 4 blocks
/// are written too. Panics if n4 is not a multiple of 4 or a block would fall outside a slice.
#[inline(always)]
pub(crate) fn syrk4_sub_lower(d: &mut [f64], ldd: usize, y: &[f64], ldy: usize, n4: usize, r: usize) {
    if n4 == 0 || r == 0 {
        return;
    }
    assert!(n4 & 3 == 0 && (n4 - 1) * (ldd + 1) < d.len() && (n4 - 1) + (r - 1) * ldy < y.len());
    let (dp, yp) = (d.as_mut_ptr(), y.as_ptr());
    let mut jb = 0;
    while jb < n4 {
        let mut ib = jb;
        while ib < n4 {
            let mut acc = [[0.0f64; 4]; 4];
            for k in 0..r {
                let mut yi = [0.0f64; 4];
                for (s, v) in yi.iter_mut().enumerate() {
                    // SAFETY: ib + s < n4 and k < r (asserted bound above).
                    *v = unsafe { *yp.add(ib + s + k * ldy) };
                }
                for (t, at) in acc.iter_mut().enumerate() {
                    // SAFETY: jb + t < n4, k < r.
                    let yj = unsafe { *yp.add(jb + t + k * ldy) };
                    for s in 0..4 {
                        at[s] += yi[s] * yj;
                    }
                }
            }
            for (t, at) in acc.iter().enumerate() {
                for (s, &a) in at.iter().enumerate() {
                    // SAFETY: ib + s, jb + t < n4 (asserted bound above).
                    unsafe { *dp.add(ib + s + (jb + t) * ldd) -= a };
                }
            }
            ib += 4;
        }
        jb += 4;
    }
}

/// Copies the strictly lower triangle of the leading n × n block onto the upper one (exact symmetry).
#[inline(always)]
pub(crate) fn mirror_lower(a: &mut [f64], ld: usize, n: usize) {
    if n == 0 {
        return;
    }
    assert!((n - 1) * (ld + 1) < a.len(), "mirror_lower: out of bounds");
    let p = a.as_mut_ptr();
    for j in 0..n {
        for i in (j + 1)..n {
            // SAFETY: i, j < n, so both indices are at most (n − 1)(ld + 1) < a.len().
            unsafe { *p.add(j + i * ld) = *p.add(i + j * ld) };
        }
    }
}

/// The panel step of the blocked factorisations: for the rows `rows` of the w ≤ 4 columns of X at `x`
/// (stride `ldx`), X[r, t] ← (X[r, t] − Σ_{s<t} lb[t][s] X[r, s]) · inv[t], s ascending, t ascending
/// (a triangular solve with the w × w block of `lb`, diagonal inverted in `inv`). Four rows are kept in
/// registers at a time.
///
/// Panics if an index would fall outside `x` (an internal invariant, checked once per call).
#[inline(always)]
pub(crate) fn trsm_panel(
    x: &mut [f64],
    ldx: usize,
    rows: core::ops::Range<usize>,
    w: usize,
    lb: &[[f64; NB]; NB],
    inv: &[f64; NB],
) {
    if rows.is_empty() || w == 0 {
        return;
    }
    assert!(w <= NB && rows.end - 1 + (w - 1) * ldx < x.len(), "trsm_panel: out of bounds");
    let p = x.as_mut_ptr();
    let mut r = rows.start;
    while r < rows.end {
        let h = (rows.end - r).min(NB);
        if h == NB && w == NB {
            let mut v = [[0.0f64; NB]; NB];
            for (t, vt) in v.iter_mut().enumerate() {
                for (s, e) in vt.iter_mut().enumerate() {
                    // SAFETY: r + s < rows.end and t < w (asserted bound above).
                    *e = unsafe { *p.add(r + s + t * ldx) };
                }
            }
            for t in 0..NB {
                for q in 0..t {
                    let c = lb[t][q];
                    for s in 0..NB {
                        v[t][s] -= c * v[q][s];
                    }
                }
                for s in 0..NB {
                    v[t][s] *= inv[t];
                }
            }
            for (t, vt) in v.iter().enumerate() {
                for (s, &e) in vt.iter().enumerate() {
                    // SAFETY: as above.
                    unsafe { *p.add(r + s + t * ldx) = e };
                }
            }
        } else {
            for rr in r..r + h {
                let mut v = [0.0f64; NB];
                for t in 0..w {
                    let mut e = x[rr + t * ldx];
                    for q in 0..t {
                        e -= lb[t][q] * v[q];
                    }
                    e *= inv[t];
                    v[t] = e;
                    x[rr + t * ldx] = e;
                }
            }
        }
        r += h;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut g = vec![0.0; n * n];
        for v in g.iter_mut() {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            *v = ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
        }
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i + j * n] =
                    (0..n).map(|k| g[i + k * n] * g[j + k * n]).sum::<f64>() + if i == j { 0.5 } else { 0.0 };
            }
        }
        a
    }

    #[test]
    fn cholesky_and_solves_reconstruct() {
        let n = 7;
        let a = spd(n, 3);
        let mut l = a.clone();
        cholesky_lower(&mut l, n, n, None).unwrap();
        // L Lᵀ = A on the lower triangle.
        for i in 0..n {
            for j in 0..=i {
                let s: f64 = (0..=j).map(|k| l[i + k * n] * l[j + k * n]).sum();
                assert!((s - a[i + j * n]).abs() < 1e-13, "({i},{j})");
            }
        }
        // L x = b, Lᵀ y = x ⇒ A y = b.
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut y = b.clone();
        solve_lower(&l, n, n, &mut y);
        solve_lower_transpose(&l, n, n, &mut y);
        for i in 0..n {
            let s: f64 = (0..n).map(|k| a[i + k * n] * y[k]).sum();
            assert!((s - b[i]).abs() < 1e-12);
        }
        // Right solves: X L⁻ᵀ L⁻¹ = X A⁻¹ ⇒ (X A⁻¹) A = X.
        let rows = 5;
        let x0: Vec<f64> = (0..rows * n).map(|i| (i as f64 * 0.31).cos()).collect();
        let mut x = x0.clone();
        right_solve_lower_transpose(&l, n, n, &mut x, rows, |_| rows);
        right_solve_lower(&l, n, n, &mut x, rows, rows);
        for r in 0..rows {
            for c in 0..n {
                let s: f64 = (0..n).map(|k| x[r + k * rows] * a[k + c * n]).sum();
                assert!((s - x0[r + c * rows]).abs() < 1e-11);
            }
        }
        // diag(A⁻¹) from the columns of A⁻¹ = (solve with e_i).
        let mut diag = vec![0.0; n];
        let mut scratch = vec![0.0; n * n];
        inverse_diagonal(&l, n, n, &mut scratch, n, &mut diag);
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            solve_lower(&l, n, n, &mut e);
            solve_lower_transpose(&l, n, n, &mut e);
            assert!((diag[i] - e[i]).abs() < 1e-12 * e[i].abs());
        }
    }

    fn fixed_pair_matches_small_pair<const N: usize>(seed: u64) {
        let a = spd(N, seed);
        let b = spd(N, seed + 100);
        let (mut la, mut lb) = (a.clone(), b.clone());
        let (ra, rb) = cholesky_small_pair((&mut la, N, None), (&mut lb, N, None), N);
        let mut fa = [[0.0f64; N]; N];
        let mut fb = [[0.0f64; N]; N];
        for j in 0..N {
            for i in j..N {
                fa[j][i] = a[i + j * N];
                fb[j][i] = b[i + j * N];
            }
        }
        let (sa, sb) = cholesky_fixed_pair(&mut fa, &mut fb);
        assert_eq!((ra, rb), (sa, sb));
        for j in 0..N {
            for i in j..N {
                assert_eq!(fa[j][i].to_bits(), la[i + j * N].to_bits(), "N {N} ({i},{j})");
                assert_eq!(fb[j][i].to_bits(), lb[i + j * N].to_bits(), "N {N} ({i},{j})");
            }
        }
        // A pivot that fails stops that factorisation at the same column, not the other.
        let mut bad = fa;
        bad[0][0] = f64::NAN;
        let mut good = [[0.0f64; N]; N];
        for j in 0..N {
            for i in j..N {
                good[j][i] = b[i + j * N];
            }
        }
        let (e, ok) = cholesky_fixed_pair(&mut bad, &mut good);
        assert_eq!((e, ok), (Err(0), Ok(())));
    }

    #[test]
    fn cholesky_fixed_pair_is_bit_identical_to_the_small_pair() {
        for seed in 0..20 {
            fixed_pair_matches_small_pair::<1>(seed);
            fixed_pair_matches_small_pair::<2>(seed);
            fixed_pair_matches_small_pair::<3>(seed);
            fixed_pair_matches_small_pair::<4>(seed);
            fixed_pair_matches_small_pair::<5>(seed);
            fixed_pair_matches_small_pair::<6>(seed);
            fixed_pair_matches_small_pair::<7>(seed);
            fixed_pair_matches_small_pair::<8>(seed);
        }
    }

    #[test]
    fn cholesky_rejects_indefinite_and_nan() {
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert_eq!(cholesky_lower(&mut a, 2, 2, None), Err(1));
        let mut a = vec![f64::NAN, 0.0, 0.0, 1.0];
        assert_eq!(cholesky_lower(&mut a, 2, 2, None), Err(0));
    }
}
