//! The LAMBDA implementation of rtkwave-kalman before the flat-array rewrite (commit 13235af), kept
//! verbatim in its arithmetic as the reference the new one must reproduce bit for bit (same reduction
//! order, same search, same back-transformation). Only the storage is a local column-major matrix type.
#![allow(dead_code, clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use rtkwave_kalman::faer::MatRef;
use rtkwave_kalman::stats::normal_cdf;
use rtkwave_kalman::{IlsSummary, KalmanError, RATIO_MAX};

type Result<T> = core::result::Result<T, KalmanError>;

/// Column-major n × c matrix (the old `Buf`).
#[derive(Debug, Clone)]
struct Buf {
    data: Vec<f64>,
    stride: usize,
}

impl Buf {
    fn new(rows: usize, cols: usize) -> Self {
        Self { data: vec![0.0; rows.max(1) * cols.max(1)], stride: rows.max(1) }
    }
    fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.stride]
    }
    fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.stride] = v;
    }
    fn zero(&mut self, rows: usize, cols: usize) {
        for j in 0..cols {
            for i in 0..rows {
                self.set(i, j, 0.0);
            }
        }
    }
    fn col(&self, j: usize, rows: usize) -> &[f64] {
        &self.data[j * self.stride..j * self.stride + rows]
    }
    fn col_mut(&mut self, j: usize, rows: usize) -> &mut [f64] {
        &mut self.data[j * self.stride..j * self.stride + rows]
    }
    fn col_pair(&mut self, dst: usize, src: usize, rows: std::ops::Range<usize>) -> (&mut [f64], &[f64]) {
        let s = self.stride;
        if dst < src {
            let (lo, hi) = self.data.split_at_mut(src * s);
            (&mut lo[dst * s + rows.start..dst * s + rows.end], &hi[rows])
        } else {
            let (lo, hi) = self.data.split_at_mut(dst * s);
            (&mut hi[rows.start..rows.end], &lo[src * s + rows.start..src * s + rows.end])
        }
    }
}

fn check_finite(what: &'static str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(KalmanError::NonFinite { what, index }),
        None => Ok(()),
    }
}

fn bootstrap_success_rate(conditional_variances: &[f64]) -> f64 {
    conditional_variances.iter().map(|&d| 2.0 * normal_cdf(0.5 / d.sqrt()) - 1.0).product()
}

/// The previous LAMBDA solver.
#[derive(Debug, Clone)]
pub struct LambdaV1 {
    n: usize,
    max_iterations: usize,
    l: Buf,
    d: Vec<f64>,
    z: Buf,
    w: Buf,
    zhat: Vec<f64>,
    s: Buf,
    dist: Vec<f64>,
    zb: Vec<f64>,
    zc: Vec<f64>,
    step: Vec<f64>,
    cand: Buf,
    fixed: Buf,
}

impl LambdaV1 {
    pub fn with_capacity(n_max: usize, max_iterations: usize) -> Self {
        let n = n_max.max(1);
        Self {
            n: 0,
            max_iterations,
            l: Buf::new(n, n),
            d: vec![0.0; n],
            z: Buf::new(n, n),
            w: Buf::new(n, n),
            zhat: vec![0.0; n],
            s: Buf::new(n, n),
            dist: vec![0.0; n],
            zb: vec![0.0; n],
            zc: vec![0.0; n],
            step: vec![0.0; n],
            cand: Buf::new(n, 2),
            fixed: Buf::new(n, 2),
        }
    }

    pub fn capacity(&self) -> usize {
        self.d.len()
    }

    pub fn solve(&mut self, a_hat: &[f64], q: MatRef<'_, f64>) -> Result<IlsSummary> {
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

        self.n = n;
        ltdl(q, &mut self.l, &mut self.d)?;
        self.reduction();
        // ẑ = Zᵀ â.
        for j in 0..n {
            self.zhat[j] = (0..n).map(|i| self.z.get(i, j) * a_hat[i]).sum();
        }
        let (norms, iterations) = self.search()?;
        // ǎ = Z⁻ᵀ ž.
        for c in 0..2 {
            for i in 0..n {
                let v: f64 = (0..n).map(|k| self.w.get(i, k) * self.cand.get(k, c)).sum();
                self.fixed.set(i, c, v.round());
            }
        }
        let ratio = if norms[0] > 0.0 { (norms[1] / norms[0]).min(RATIO_MAX) } else { RATIO_MAX };
        Ok(IlsSummary {
            n,
            squared_norms: norms,
            ratio,
            bootstrap_success_rate: bootstrap_success_rate(&self.d[..n]),
            iterations,
        })
    }

    pub fn best(&self) -> &[f64] {
        self.fixed.col(0, self.n)
    }

    pub fn second(&self) -> &[f64] {
        self.fixed.col(1, self.n)
    }

    pub fn conditional_variances(&self) -> &[f64] {
        &self.d[..self.n]
    }

    pub fn z_entry(&self, i: usize, j: usize) -> f64 {
        self.z.get(i, j)
    }

    /// Integer Gauss transformation making |L_ij| ≤ ½ (column j, pivot row i > j).
    fn gauss(&mut self, i: usize, j: usize) {
        let n = self.n;
        let mu = (self.l.get(i, j) + 0.5).floor();
        if mu != 0.0 {
            // Column operations on contiguous slices (the same arithmetic as element by element).
            let (lj, li) = self.l.col_pair(j, i, i..n);
            for (a, b) in lj.iter_mut().zip(li) {
                *a -= mu * b;
            }
            let (zj, zi) = self.z.col_pair(j, i, 0..n);
            for (a, b) in zj.iter_mut().zip(zi) {
                *a -= mu * b;
            }
            let (wi, wj) = self.w.col_pair(i, j, 0..n);
            for (a, b) in wi.iter_mut().zip(wj) {
                *a += mu * b;
            }
        }
    }

    /// Permutes j and j+1, updating L and D (de Jonge & Tiberius 1996, eqs. 3.19–3.21).
    fn perm(&mut self, j: usize, del: f64) {
        let n = self.n;
        let l10 = self.l.get(j + 1, j);
        let eta = self.d[j] / del;
        let lam = self.d[j + 1] * l10 / del;
        self.d[j] = eta * self.d[j + 1];
        self.d[j + 1] = del;
        for k in 0..j {
            let a0 = self.l.get(j, k);
            let a1 = self.l.get(j + 1, k);
            self.l.set(j, k, -l10 * a0 + a1);
            self.l.set(j + 1, k, eta * a0 + lam * a1);
        }
        self.l.set(j + 1, j, lam);
        for k in (j + 2)..n {
            let a = self.l.get(k, j);
            self.l.set(k, j, self.l.get(k, j + 1));
            self.l.set(k, j + 1, a);
        }
        for k in 0..n {
            let a = self.z.get(k, j);
            self.z.set(k, j, self.z.get(k, j + 1));
            self.z.set(k, j + 1, a);
            let b = self.w.get(k, j);
            self.w.set(k, j, self.w.get(k, j + 1));
            self.w.set(k, j + 1, b);
        }
    }

    /// Decorrelation (reduction) in the MLAMBDA form (Chang, Yang & Zhou 2005, §3): before each swap test
    /// only L_{k+1,k} is size-reduced; after a swap at k the pair (k+1, k+2), whose D_{k+1} changed, is
    /// revisited instead of restarting from the end (symmetric pivoting); a final pass size-reduces every
    /// L_ij. The result satisfies the same conditions as the LAMBDA reduction of de Jonge & Tiberius (1996):
    /// |L_ij| ≤ ½ and D_k + L²_{k+1,k} D_{k+1} ≥ D_{k+1} − 1e-6 for every k. Z, Z⁻ᵀ start from the identity.
    fn reduction(&mut self) {
        let n = self.n;
        self.z.zero(n, n);
        self.w.zero(n, n);
        for i in 0..n {
            self.z.set(i, i, 1.0);
            self.w.set(i, i, 1.0);
        }
        if n < 2 {
            return;
        }
        let mut k = n as isize - 2;
        while k >= 0 {
            let ku = k as usize;
            self.gauss(ku + 1, ku);
            let l10 = self.l.get(ku + 1, ku);
            let del = self.d[ku] + l10 * l10 * self.d[ku + 1];
            if del + 1e-6 < self.d[ku + 1] {
                self.perm(ku, del);
                if ku + 2 < n {
                    k += 1;
                }
            } else {
                k -= 1;
            }
        }
        for j in (0..n - 1).rev() {
            for i in (j + 1)..n {
                self.gauss(i, j);
            }
        }
    }

    /// MLAMBDA search for the two best candidates (in z space); returns sorted norms and iterations.
    fn search(&mut self) -> Result<([f64; 2], usize)> {
        let n = self.n;
        let sgn = |x: f64| if x <= 0.0 { -1.0 } else { 1.0 };
        self.s.zero(n, n);
        let mut norms = [f64::INFINITY; 2];
        let mut found = 0usize;
        let mut imax = 0usize;
        let mut maxdist = f64::INFINITY;
        let mut k = n - 1;
        self.dist[k] = 0.0;
        self.zb[k] = self.zhat[k];
        self.zc[k] = (self.zb[k] + 0.5).floor();
        let mut y = self.zb[k] - self.zc[k];
        self.step[k] = sgn(y);
        let mut it = 0usize;
        let mut done = false;
        while it < self.max_iterations {
            it += 1;
            let newdist = self.dist[k] + y * y / self.d[k];
            if newdist < maxdist {
                if k != 0 {
                    k -= 1;
                    self.dist[k] = newdist;
                    let dz = self.zc[k + 1] - self.zb[k + 1];
                    for i in 0..=k {
                        let v = self.s.get(k + 1, i) + dz * self.l.get(k + 1, i);
                        self.s.set(k, i, v);
                    }
                    self.zb[k] = self.zhat[k] + self.s.get(k, k);
                    self.zc[k] = (self.zb[k] + 0.5).floor();
                    y = self.zb[k] - self.zc[k];
                    self.step[k] = sgn(y);
                } else {
                    if found < 2 {
                        self.cand.col_mut(found, n).copy_from_slice(&self.zc[..n]);
                        norms[found] = newdist;
                        found += 1;
                        if found == 2 {
                            imax = if norms[0] > norms[1] { 0 } else { 1 };
                            maxdist = norms[imax];
                        }
                    } else if newdist < norms[imax] {
                        self.cand.col_mut(imax, n).copy_from_slice(&self.zc[..n]);
                        norms[imax] = newdist;
                        imax = if norms[0] > norms[1] { 0 } else { 1 };
                        maxdist = norms[imax];
                    }
                    self.zc[0] += self.step[0];
                    y = self.zb[0] - self.zc[0];
                    self.step[0] = -self.step[0] - sgn(self.step[0]);
                }
            } else {
                if k == n - 1 {
                    done = true;
                    break;
                }
                k += 1;
                self.zc[k] += self.step[k];
                y = self.zb[k] - self.zc[k];
                self.step[k] = -self.step[k] - sgn(self.step[k]);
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

/// Lᵀ D L factorisation Q = Lᵀ diag(d) L (L unit lower triangular), from the last row up
/// (de Jonge & Tiberius 1996, §3.3). Uses the symmetric part of `q`.
fn ltdl(q: MatRef<'_, f64>, l: &mut Buf, d: &mut [f64]) -> Result<()> {
    let n = q.nrows();
    // Work in the lower triangle of l: A = sym(Q).
    for j in 0..n {
        for i in j..n {
            l.set(i, j, 0.5 * (q[(i, j)] + q[(j, i)]));
        }
        for i in 0..j {
            l.set(i, j, 0.0);
        }
    }
    for i in (0..n).rev() {
        let di = l.get(i, i);
        if !(di > 0.0) || !di.is_finite() {
            return Err(KalmanError::NotPositiveDefinite {
                matrix: "ambiguity covariance Q_a (LtDL)",
                pivot: i,
                dim: n,
            });
        }
        d[i] = di;
        for j in 0..i {
            let v = l.get(i, j) / di;
            l.set(i, j, v);
        }
        l.set(i, i, 1.0);
        for j in 0..i {
            let lij = l.get(i, j);
            for k in 0..=j {
                let v = l.get(j, k) - lij * l.get(i, k) * di;
                l.set(j, k, v);
            }
        }
    }
    Ok(())
}
