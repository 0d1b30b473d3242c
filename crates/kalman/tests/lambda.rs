//! LAMBDA against brute force, Z unimodularity, the classic 3-D example.

mod common;
#[path = "common/lambda_v1.rs"]
mod lambda_v1;

use common::inverse;
use lambda_v1::LambdaV1;

use proptest::prelude::*;
use rtkwave_kalman::faer::Mat;
use rtkwave_kalman::{bootstrap_success_rate, IlsSummary, Lambda, RATIO_MAX};

/// Inverse of a small SPD matrix by Gauss–Jordan (independent of the crate's code).
fn norm2(qi: &Mat<f64>, a: &[f64], z: &[f64]) -> f64 {
    let n = a.len();
    let mut s = 0.0;
    for i in 0..n {
        for j in 0..n {
            s += (a[i] - z[i]) * qi[(i, j)] * (a[j] - z[j]);
        }
    }
    s
}

/// Two best integer vectors by exhaustive enumeration of the box that must contain them; None if too large.
fn brute_force(a: &[f64], q: &Mat<f64>, max_points: f64) -> Option<[(f64, Vec<f64>); 2]> {
    let n = a.len();
    let qi = inverse(q);
    let r: Vec<f64> = a.iter().map(|x| x.round()).collect();
    // Upper bound of the second-best norm: the best two of round(â) and its 2n unit neighbours.
    let mut bounds: Vec<f64> = vec![norm2(&qi, a, &r)];
    for k in 0..n {
        for d in [-1.0, 1.0] {
            let mut z = r.clone();
            z[k] += d;
            bounds.push(norm2(&qi, a, &z));
        }
    }
    bounds.sort_by(f64::total_cmp);
    let chi2 = bounds[1] * (1.0 + 1e-9);
    // |z_i − â_i| ≤ √(χ² Q_ii) on the ellipsoid.
    let lo: Vec<i64> = (0..n).map(|i| (a[i] - (chi2 * q[(i, i)]).sqrt()).floor() as i64).collect();
    let hi: Vec<i64> = (0..n).map(|i| (a[i] + (chi2 * q[(i, i)]).sqrt()).ceil() as i64).collect();
    let points: f64 = (0..n).map(|i| (hi[i] - lo[i] + 1) as f64).product();
    if points > max_points {
        return None;
    }
    let mut best: [(f64, Vec<f64>); 2] = [(f64::INFINITY, vec![]), (f64::INFINITY, vec![])];
    let mut z: Vec<i64> = lo.clone();
    loop {
        let zf: Vec<f64> = z.iter().map(|&v| v as f64).collect();
        let s = norm2(&qi, a, &zf);
        if s < best[0].0 {
            best[1] = std::mem::replace(&mut best[0], (s, zf));
        } else if s < best[1].0 {
            best[1] = (s, zf);
        }
        let mut k = 0;
        loop {
            if k == n {
                return Some(best);
            }
            z[k] += 1;
            if z[k] <= hi[k] {
                break;
            }
            z[k] = lo[k];
            k += 1;
        }
    }
}

/// Exact integer determinant (Bareiss) of an integer-valued matrix.
fn det_integer(m: &Mat<f64>) -> i128 {
    let n = m.nrows();
    let mut a: Vec<Vec<i128>> = (0..n).map(|i| (0..n).map(|j| m[(i, j)] as i128).collect()).collect();
    let mut sign = 1i128;
    let mut prev = 1i128;
    for k in 0..n {
        if a[k][k] == 0 {
            match (k + 1..n).find(|&i| a[i][k] != 0) {
                Some(i) => {
                    a.swap(i, k);
                    sign = -sign;
                }
                None => return 0,
            }
        }
        for i in k + 1..n {
            for j in k + 1..n {
                a[i][j] = (a[i][j] * a[k][k] - a[i][k] * a[k][j]) / prev;
            }
        }
        prev = a[k][k];
    }
    sign * a[n - 1][n - 1]
}

#[test]
fn classic_three_dimensional_example() {
    // Teunissen's LAMBDA example (de Jonge & Tiberius 1996; LAMBDA toolbox demo): â and Q_â.
    let q = Mat::from_fn(3, 3, |i, j| [[6.290, 5.978, 0.544], [5.978, 6.292, 2.340], [0.544, 2.340, 6.288]][i][j]);
    let a = [5.45, 3.10, 2.97];
    let mut lam = Lambda::with_capacity(3, 10_000);
    let s = lam.solve(&a, q.as_ref()).unwrap();
    let bf = brute_force(&a, &q, 1e7).unwrap();
    assert_eq!(lam.best(), &bf[0].1[..]);
    assert_eq!(lam.second(), &bf[1].1[..]);
    assert!((s.squared_norms[0] - bf[0].0).abs() < 1e-9);
    assert!((s.squared_norms[1] - bf[1].0).abs() < 1e-9);
    // The published solution of this example.
    assert_eq!(lam.best(), &[5.0, 3.0, 4.0]);
    // Decorrelation makes the conditional variances far more even than those of Q_â itself, and the
    // bootstrapped success rate is that of the decorrelated d_i.
    let d = lam.conditional_variances();
    assert!((bootstrap_success_rate(d) - s.bootstrap_success_rate).abs() < 1e-15);
    let det_q: f64 = d.iter().product();
    let det_direct = 6.290 * (6.292 * 6.288 - 2.340 * 2.340) - 5.978 * (5.978 * 6.288 - 2.340 * 0.544)
        + 0.544 * (5.978 * 2.340 - 6.292 * 0.544);
    assert!((det_q - det_direct).abs() < 1e-9 * det_direct, "det preserved by unimodular Z");
    assert_eq!(det_integer(&lam.z_matrix().to_owned()).abs(), 1);
}

fn spd_strategy() -> impl Strategy<Value = (Vec<f64>, Mat<f64>)> {
    (1usize..=4).prop_flat_map(|n| {
        (
            proptest::collection::vec(-30.0f64..30.0, n),
            proptest::collection::vec(-1.5f64..1.5, n * n),
            proptest::collection::vec(0.05f64..1.0, n),
        )
            .prop_map(move |(a, g, dg)| {
                // Q = G Gᵀ + diag(δ): SPD, often strongly correlated.
                let g = Mat::from_fn(n, n, |i, j| g[i * n + j]);
                let mut q = &g * g.transpose();
                for i in 0..n {
                    q[(i, i)] += dg[i];
                }
                (a, q)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn lambda_equals_brute_force((a, q) in spd_strategy()) {
        let bf = brute_force(&a, &q, 4e5);
        prop_assume!(bf.is_some());
        let bf = bf.unwrap();
        let mut lam = Lambda::with_capacity(4, 1_000_000);
        let s = lam.solve(&a, q.as_ref()).unwrap();
        let tol = 1e-8 * (1.0 + bf[1].0);
        prop_assert!((s.squared_norms[0] - bf[0].0).abs() < tol, "best {} vs {}", s.squared_norms[0], bf[0].0);
        prop_assert!((s.squared_norms[1] - bf[1].0).abs() < tol, "second {} vs {}", s.squared_norms[1], bf[1].0);
        if bf[1].0 - bf[0].0 > tol {
            prop_assert_eq!(lam.best(), &bf[0].1[..]);
        }
        // Candidates are integers.
        for v in lam.best().iter().chain(lam.second()) {
            prop_assert_eq!(*v, v.round());
        }
    }

    #[test]
    fn z_is_unimodular((a, q) in spd_strategy()) {
        let mut lam = Lambda::with_capacity(4, 1_000_000);
        lam.solve(&a, q.as_ref()).unwrap();
        let z = lam.z_matrix().to_owned();
        let w = lam.z_inverse_transpose().to_owned();
        let n = z.nrows();
        for i in 0..n {
            for j in 0..n {
                prop_assert_eq!(z[(i, j)], z[(i, j)].round());
                prop_assert_eq!(w[(i, j)], w[(i, j)].round());
            }
        }
        prop_assert_eq!(det_integer(&z).abs(), 1);
        // Wᵀ Z = I exactly.
        let wz = w.transpose() * &z;
        for i in 0..n {
            for j in 0..n {
                prop_assert_eq!(wz[(i, j)], if i == j { 1.0 } else { 0.0 });
            }
        }
        // Zᵀ Q Z equals Lᵀ D L of the reduced factors; |L_ij| ≤ ½.
        let l = lam.decorrelated_factor().to_owned();
        let d = lam.conditional_variances().to_vec();
        let qz = z.transpose() * &q * &z;
        for i in 0..n {
            for j in 0..n {
                let r: f64 = (0..n).map(|k| l[(k, i)] * d[k] * l[(k, j)]).sum();
                prop_assert!((qz[(i, j)] - r).abs() < 1e-9 * (1.0 + qz[(i, j)].abs()));
                if j < i {
                    prop_assert!(l[(i, j)].abs() <= 0.5 + 1e-9);
                }
            }
        }
    }
}

#[test]
fn rejects_bad_input() {
    let mut lam = Lambda::with_capacity(3, 1000);
    let q = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 2.0 });
    assert!(matches!(lam.solve(&[0.2, 0.3], q.as_ref()), Err(rtkwave_kalman::KalmanError::NotPositiveDefinite { .. })));
    let q = Mat::<f64>::identity(2, 2);
    assert!(matches!(lam.solve(&[f64::NAN, 0.3], q.as_ref()), Err(rtkwave_kalman::KalmanError::NonFinite { .. })));
    assert!(matches!(lam.solve(&[0.1], q.as_ref()), Err(rtkwave_kalman::KalmanError::DimensionMismatch { .. })));
    let q4 = Mat::<f64>::identity(4, 4);
    assert!(matches!(lam.solve(&[0.1; 4], q4.as_ref()), Err(rtkwave_kalman::KalmanError::CapacityExceeded { .. })));
    // A non-finite entry of Q_â anywhere (upper or lower triangle, a pair summing to NaN), reported with its
    // row-major index (the first in column order); huge finite entries whose sum overflows are not an error of that kind.
    for (i, j, v) in
        [(0usize, 1usize, f64::NAN), (2, 1, f64::INFINITY), (1, 1, f64::NEG_INFINITY), (0, 2, f64::INFINITY)]
    {
        let mut q = Mat::<f64>::identity(3, 3);
        q[(i, j)] = v;
        if i == 0 && j == 2 {
            q[(2, 0)] = f64::NEG_INFINITY;
        }
        match lam.solve(&[0.1, 0.2, 0.3], q.as_ref()) {
            Err(rtkwave_kalman::KalmanError::NonFinite { index, .. }) => {
                assert_eq!(index, if i == 0 && j == 2 { 6 } else { i * 3 + j })
            }
            other => panic!("({i}, {j}) = {v}: {other:?}"),
        }
    }
    let q = Mat::from_fn(3, 3, |i, j| if i == j { 1.5e308 } else { 0.0 });
    let s = lam.solve(&[0.1, 0.2, 0.3], q.as_ref());
    assert!(!matches!(s, Err(rtkwave_kalman::KalmanError::NonFinite { .. })), "{s:?}");
}

#[test]
fn success_rate_one_dimensional() {
    // n = 1: P_s = 2Φ(1/(2σ)) − 1; σ = 0.25 cycle ⇒ 2Φ(2) − 1 = 0.954 499 736 103 642.
    assert!((bootstrap_success_rate(&[0.0625]) - 0.954_499_736_103_642).abs() < 1e-13);
}

#[test]
fn success_rates_monte_carlo() {
    // Draw â = a + C ξ (C Cᵀ = Q_â) for the classic example scaled to σ ≈ 0.3 cycle. Bootstrapping (sequential
    // conditional rounding of ẑ with the reduced L, D) succeeds with probability exactly P_s,IB
    // (Teunissen 1998); ILS (LAMBDA) succeeds at least as often (Teunissen 1999, optimality of ILS).
    let q =
        Mat::from_fn(3, 3, |i, j| [[6.290, 5.978, 0.544], [5.978, 6.292, 2.340], [0.544, 2.340, 6.288]][i][j] / 60.0);
    let c = q.as_ref().llt(rtkwave_kalman::faer::Side::Lower).unwrap().L().to_owned();
    let truth = [3.0, -7.0, 12.0];
    let mut rng = common::Rng::new(99);
    let mut lam = Lambda::with_capacity(3, 100_000);
    let trials = 20_000;
    let (mut ils_ok, mut boot_ok) = (0usize, 0usize);
    let mut ps = 0.0;
    for _ in 0..trials {
        let xi = [rng.normal(), rng.normal(), rng.normal()];
        let a: Vec<f64> = (0..3).map(|i| truth[i] + (0..=i).map(|k| c[(i, k)] * xi[k]).sum::<f64>()).collect();
        let s = lam.solve(&a, q.as_ref()).unwrap();
        ps = s.bootstrap_success_rate;
        if lam.best() == truth {
            ils_ok += 1;
        }
        // Bootstrapping in the decorrelated space, then back with Z⁻ᵀ.
        let l = lam.decorrelated_factor();
        let zh = lam.decorrelated_float();
        let mut z = [0.0; 3];
        let mut zc = [0.0; 3];
        for i in (0..3).rev() {
            zc[i] = zh[i] + ((i + 1)..3).map(|j| l[(j, i)] * (z[j] - zc[j])).sum::<f64>();
            z[i] = zc[i].round();
        }
        let w = lam.z_inverse_transpose();
        let ab: Vec<f64> = (0..3).map(|i| (0..3).map(|k| w[(i, k)] * z[k]).sum::<f64>()).collect();
        if ab == truth {
            boot_ok += 1;
        }
    }
    let sigma = (ps * (1.0 - ps) / trials as f64).sqrt();
    let boot = boot_ok as f64 / trials as f64;
    let ils = ils_ok as f64 / trials as f64;
    eprintln!("P_s,IB {ps:.4}, bootstrapping {boot:.4}, ILS {ils:.4}");
    assert!(ps > 0.5 && ps < 0.99, "informative regime: P_s = {ps}");
    assert!((boot - ps).abs() < 4.0 * sigma, "bootstrapping {boot} vs P_s,IB {ps} (sigma {sigma})");
    // ILS ≥ bootstrapping in probability; after decorrelation the two are close (here within a few samples).
    assert!(ils > boot - 3.0 * sigma && ils > ps - 4.0 * sigma, "ILS {ils} vs bootstrapping {boot}");
}

/// A GNSS-like float solution: Q = G Gᵀ σ² + diag(δ) with G a random DD geometry in cycles per metre, and
/// â = integers + C ξ (C Cᵀ = Q): strongly correlated, the regime the reduction is for.
fn gnss_problem(n: usize, seed: u64, sigma_m: f64) -> (Vec<f64>, Mat<f64>) {
    let mut rng = common::Rng::new(seed);
    let los: Vec<[f64; 3]> = (0..=n)
        .map(|_| {
            let az = rng.uniform() * core::f64::consts::TAU;
            let el = 0.2 + rng.uniform() * 1.3;
            [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()]
        })
        .collect();
    let wl = |i: usize| [common::L1_M, common::L2_M][i % 2];
    let g = Mat::from_fn(n, 3, |i, k| (los[i + 1][k] - los[0][k]) / wl(i));
    let mut q = &g * g.transpose() * (sigma_m * sigma_m);
    for i in 0..n {
        q[(i, i)] += 1e-3 * (1.0 + rng.uniform());
    }
    let c = q.as_ref().llt(rtkwave_kalman::faer::Side::Lower).unwrap().L().to_owned();
    let xi: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let a = (0..n)
        .map(|i| (rng.uniform() * 200.0 - 100.0).round() + (0..=i).map(|k| c[(i, k)] * xi[k]).sum::<f64>())
        .collect();
    (a, q)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 120, ..ProptestConfig::default() })]

    /// Without the LᵀDL's pivoting, the rewritten solver reproduces the previous implementation bit for bit in
    /// the reduction (same reduced factors and Z) and gives its candidates (or better ones where it was
    /// wrong), squared norms and ratio to rounding, and its bootstrapped success rate to 1e-13, on GNSS-like
    /// problems of up to 32 ambiguities (beyond brute force) and on the generic small ones.
    #[test]
    fn identical_to_the_previous_implementation(seed in any::<u64>(), n in 2usize..=32, sigma_cm in 1u32..40) {
        let (a, q) = gnss_problem(n, seed, f64::from(sigma_cm) * 0.01);
        let mut new = Lambda::with_capacity(32, 1_000_000).with_pivoting(false);
        let mut old = LambdaV1::with_capacity(32, 1_000_000);
        let (sn, so) = (new.solve(&a, q.as_ref()), old.solve(&a, q.as_ref()));
        prop_assert_eq!(sn.is_ok(), so.is_ok());
        let (Ok(sn), Ok(so)) = (sn, so) else { return Ok(()) };
        // The search runs on Zᵀ(â − round(â)) (v1: Zᵀâ): norms and ratio to rounding, not to the bit.
        same_candidates((&sn, &new), (&so, &old), (&a, &q))?;
        // The success rate now evaluates its factors through erf directly (stats::erf_nonnegative, 2e-15 of
        // the incomplete-gamma route per factor): up to 32 factors near 1.
        prop_assert!((sn.bootstrap_success_rate - so.bootstrap_success_rate).abs() <= 1e-13 * so.bootstrap_success_rate);
        prop_assert_eq!(new.conditional_variances(), old.conditional_variances());
        let z = new.z_matrix();
        for i in 0..n {
            for j in 0..n {
                prop_assert_eq!(z[(i, j)], old.z_entry(i, j));
            }
        }
    }

    #[test]
    fn identical_to_the_previous_implementation_small((a, q) in spd_strategy()) {
        let mut new = Lambda::with_capacity(4, 1_000_000).with_pivoting(false);
        let mut old = LambdaV1::with_capacity(4, 1_000_000);
        let (sn, so) = (new.solve(&a, q.as_ref()).unwrap(), old.solve(&a, q.as_ref()).unwrap());
        same_candidates((&sn, &new), (&so, &old), (&a, &q))?;
        prop_assert!((sn.bootstrap_success_rate - so.bootstrap_success_rate).abs() <= 1e-13 * so.bootstrap_success_rate);
    }
}

/// Without pivoting: the engine sizes its solver for 96 ambiguities and solves q ≈ 8–16 (the buffers' stride follows q, not the
/// capacity; n > 32 takes the reduction with a run-time chunk count): same results as the previous
/// implementation, bit for bit, with the candidates from Z⁻ᵀ, and the
/// solver reused across sizes (stale values in the padded buffers must not leak into the next solve).
#[test]
fn identical_to_the_previous_implementation_engine_capacity() {
    let mut new = Lambda::with_capacity(96, 100_000).with_pivoting(false);
    let mut old = LambdaV1::with_capacity(96, 100_000);
    for (t, n) in [12usize, 5, 14, 16, 9, 13, 3, 24, 12, 7, 36, 40, 12].into_iter().enumerate() {
        let sigma_m = if n > 32 { 0.02 } else { 0.05 + 0.03 * t as f64 };
        let (a, q) = gnss_problem(n, 0x5eed_0000 + t as u64, sigma_m);
        let (sn, so) = (new.solve(&a, q.as_ref()).unwrap(), old.solve(&a, q.as_ref()).unwrap());
        assert_eq!(new.best(), old.best(), "n = {n}");
        assert_eq!(new.second(), old.second(), "n = {n}");
        norms_to_rounding(&sn, &so, (&a, &q), &new).unwrap_or_else(|e| panic!("n = {n}: {e}"));
        assert_eq!(new.conditional_variances(), old.conditional_variances(), "n = {n}");
        let (z, w) = (new.z_matrix().to_owned(), new.z_inverse_transpose().to_owned());
        for i in 0..n {
            for j in 0..n {
                assert_eq!(z[(i, j)], old.z_entry(i, j), "n = {n}");
                let zw: f64 = (0..n).map(|k| z[(k, i)] * w[(k, j)]).sum();
                assert_eq!(zw, if i == j { 1.0 } else { 0.0 }, "Zᵀ Z⁻ᵀ = I, n = {n}");
            }
        }
    }
}

/// (â − z)ᵀ Q⁻¹ (â − z) to a few ulps of Σ |r_i x_i| (r = â − z, x = Q⁻¹ r): x from the Gauss–Jordan
/// inverse with two steps of iterative refinement, the dot product compensated (Neumaier). The plain
/// quadratic form with the explicit inverse loses up to 1e-5 relative on the ill-conditioned problems here
/// (|r| of tens of cycles along the geometry directions, Q⁻¹ entries of 10³).
fn reference_norm(q: &Mat<f64>, qi: &Mat<f64>, a: &[f64], z: &[f64]) -> f64 {
    let n = a.len();
    let r: Vec<f64> = (0..n).map(|i| a[i] - z[i]).collect();
    let dot = |u: &[f64], v: &[f64]| {
        let (mut s, mut c) = (0.0f64, 0.0f64);
        for (x, y) in u.iter().zip(v) {
            let (p, e) = (x * y, x.mul_add(*y, -(x * y)));
            let t = s + p;
            c += if s.abs() >= p.abs() { (s - t) + p } else { (p - t) + s } + e;
            s = t;
        }
        s + c
    };
    let mut x: Vec<f64> = (0..n).map(|i| dot(&(0..n).map(|j| qi[(i, j)]).collect::<Vec<_>>(), &r)).collect();
    for _ in 0..2 {
        let res: Vec<f64> = (0..n).map(|i| r[i] - dot(&(0..n).map(|j| q[(i, j)]).collect::<Vec<_>>(), &x)).collect();
        for i in 0..n {
            x[i] += dot(&(0..n).map(|j| qi[(i, j)]).collect::<Vec<_>>(), &res);
        }
    }
    dot(&r, &x)
}

/// The squared norms and the ratio of `sn` (this crate) equal to rounding: those of the problem the solver
/// actually solved. Its reduced factors are those of Zᵀ Q Z + ΔQ (ΔQ = Lᵀ D L − Zᵀ Q Z, the reduction's
/// backward error, evaluated here: on the ill-conditioned problems of `gnss_problem` the lazy size
/// reduction's growth of L makes it up to 1e-6 against d_i of 1e-3, in this solver and in the previous
/// one alike), so each norm q_k = e_kᵀ (Zᵀ Q Z)⁻¹ e_k (e_k = Zᵀ(â − ǎ_k)) may be off by
/// |x_kᵀ ΔQ x_k| ≤ ‖ΔQ‖_∞ ‖x_k‖² to first order (x_k = (Lᵀ D L)⁻¹ e_k). The reference is [`reference_norm`];
/// the tolerance twice that bound plus 1e-10 (1 + q₂), or the error of `so` (the previous implementation)
/// if larger.
fn norms_to_rounding(
    sn: &IlsSummary,
    so: &IlsSummary,
    (a, q): (&[f64], &Mat<f64>),
    lam: &Lambda,
) -> Result<[f64; 2], TestCaseError> {
    let n = a.len();
    let qi = inverse(q);
    let cands = [lam.best().to_vec(), lam.second().to_vec()];
    let direct = [reference_norm(q, &qi, a, &cands[0]), reference_norm(q, &qi, a, &cands[1])];
    let z = lam.z_matrix().to_owned();
    let (l, d) = (lam.decorrelated_factor().to_owned(), lam.conditional_variances().to_vec());
    let qs = Mat::from_fn(n, n, |i, j| 0.5 * (q[(i, j)] + q[(j, i)]));
    let qz = z.transpose() * &qs * &z;
    let dq = (0..n)
        .map(|i| {
            (0..n).map(|j| ((0..n).map(|k| l[(k, i)] * d[k] * l[(k, j)]).sum::<f64>() - qz[(i, j)]).abs()).sum::<f64>()
        })
        .fold(0.0, f64::max);
    let tol: Vec<f64> = cands
        .iter()
        .map(|c| {
            // x = (Lᵀ D L)⁻¹ e: Lᵀ u = e, v = D⁻¹ u, L x = v.
            let e: Vec<f64> = (0..n).map(|j| (0..n).map(|i| z[(i, j)] * (a[i] - c[i])).sum()).collect();
            let mut u = vec![0.0; n];
            for i in (0..n).rev() {
                u[i] = e[i] - ((i + 1)..n).map(|k| l[(k, i)] * u[k]).sum::<f64>();
            }
            let mut x = vec![0.0; n];
            for i in 0..n {
                x[i] = u[i] / d[i] - (0..i).map(|k| l[(i, k)] * x[k]).sum::<f64>();
            }
            2.0 * dq * x.iter().map(|v| v * v).sum::<f64>() + 1e-10 * (1.0 + direct[1])
        })
        .collect();
    let err = |s: &IlsSummary| [(s.squared_norms[0] - direct[0]).abs(), (s.squared_norms[1] - direct[1]).abs()];
    let (en, eo) = (err(sn), err(so));
    for k in 0..2 {
        prop_assert!(
            en[k] <= tol[k].max(eo[k] * (1.0 + 1e-6)),
            "norm {k}: {:?} vs {:?}, reference {direct:?}, tolerance {tol:?}",
            sn.squared_norms,
            so.squared_norms
        );
    }
    // ratio = q₂/q₁ (capped at RATIO_MAX): its relative error is at most that of q₁ plus that of q₂.
    if direct[0] > 1e3 * tol[0] {
        let r = (direct[1] / direct[0]).min(RATIO_MAX);
        let bound = 2.0 * r * (tol[0].max(en[0]) / direct[0] + tol[1].max(en[1]) / direct[1]);
        prop_assert!((sn.ratio - r).abs() <= bound, "ratio {} vs {} (reference {r})", sn.ratio, so.ratio);
    }
    Ok([tol[0].max(eo[0]), tol[1].max(eo[1])])
}

/// The same two candidates as the previous implementation, or one at least as good (reference norm not above
/// the other's beyond the allowed error of [`norms_to_rounding`]): a tie to rounding, or a case where the
/// previous implementation was wrong (on a few of the most ill-conditioned problems here, n ≥ 24 and
/// σ ≥ 0.3 m, its candidate ǎ = Z⁻ᵀ ž from ẑ = Zᵀâ on the whole â is not an ILS minimiser at all: reference
/// norms of 10⁹–10²¹ against 15–40; the search on the fractional parts finds the minimiser); then the norms
/// and the ratio to rounding.
fn same_candidates(
    (sn, new): (&IlsSummary, &Lambda),
    (so, old): (&IlsSummary, &LambdaV1),
    (a, q): (&[f64], &Mat<f64>),
) -> Result<(), TestCaseError> {
    let allowed = norms_to_rounding(sn, so, (a, q), new)?;
    let qi = inverse(q);
    for (k, (cn, co)) in [(new.best(), old.best()), (new.second(), old.second())].into_iter().enumerate() {
        if cn != co {
            let (rn, ro) = (reference_norm(q, &qi, a, cn), reference_norm(q, &qi, a, co));
            prop_assert!(rn <= ro + 2.0 * allowed[k], "candidate {k} differs: reference norms {rn} vs {ro}");
        }
    }
    Ok(())
}

/// Pivoted (the default) against the previous implementation (no pivoting, `LambdaV1`) on one problem: the
/// same two integer candidates, the squared norms and the ratio equal to rounding. The ILS answer does not
/// depend on the basis the search runs in; the norms are evaluated in another one (another Z, so other
/// roundings of ẑ = Zᵀâ and of Σ y²/d). Both are compared with the direct evaluation (â − ǎ)ᵀ Q⁻¹ (â − ǎ)
/// (Gauss–Jordan inverse): the pivoted solver must be within 1e-9 (1 + q₂) of it or at least as close as the
/// previous one (whose larger Z loses digits in ẑ = Zᵀâ on ill-conditioned problems: 1e-4 relative on
/// some of these, where the pivoted one is within 1e-12).
fn check_pivoted_against_v1(
    new: &mut Lambda,
    old: &mut LambdaV1,
    a: &[f64],
    q: &Mat<f64>,
) -> Result<(), TestCaseError> {
    let (sn, so) = (new.solve(a, q.as_ref()), old.solve(a, q.as_ref()));
    prop_assert_eq!(sn.is_ok(), so.is_ok());
    let (Ok(sn), Ok(so)) = (sn, so) else { return Ok(()) };
    same_candidates((&sn, new), (&so, old), (a, q))?;
    // The reduced basis differs: the decorrelated conditional variances are another set with the same
    // product (det Q_â, Z unimodular).
    let pn: f64 = new.conditional_variances().iter().map(|d| d.ln()).sum();
    let po: f64 = old.conditional_variances().iter().map(|d| d.ln()).sum();
    prop_assert!((pn - po).abs() < 1e-9 * (1.0 + po.abs()), "log det {pn} vs {po}");
    for v in new.best().iter().chain(new.second()) {
        prop_assert_eq!(*v, v.round());
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// The pivoted LᵀDL (default) gives the previous implementation's integer candidates and its norms to
    /// rounding, on GNSS-like problems of up to 32 ambiguities (the regime of the engine: L1 and L2 of the
    /// same satellites, strongly correlated).
    #[test]
    fn pivoted_same_candidates_as_the_previous_implementation(seed in any::<u64>(), n in 2usize..=32, sigma_cm in 1u32..40) {
        let (a, q) = gnss_problem(n, seed, f64::from(sigma_cm) * 0.01);
        let mut new = Lambda::with_capacity(32, 1_000_000);
        let mut old = LambdaV1::with_capacity(32, 1_000_000);
        check_pivoted_against_v1(&mut new, &mut old, &a, &q)?;
    }

    #[test]
    fn pivoted_same_candidates_as_the_previous_implementation_small((a, q) in spd_strategy()) {
        let mut new = Lambda::with_capacity(4, 1_000_000);
        let mut old = LambdaV1::with_capacity(4, 1_000_000);
        check_pivoted_against_v1(&mut new, &mut old, &a, &q)?;
    }
}

/// The pivoted solver reused across sizes at the engine's capacity (stale permutation or padding must not
/// leak into the next solve), against the previous implementation.
#[test]
fn pivoted_same_candidates_engine_capacity() {
    let mut new = Lambda::with_capacity(96, 100_000);
    let mut old = LambdaV1::with_capacity(96, 100_000);
    for (t, n) in [12usize, 5, 14, 16, 9, 13, 3, 24, 12, 7, 36, 40, 12].into_iter().enumerate() {
        let sigma_m = if n > 32 { 0.02 } else { 0.05 + 0.03 * t as f64 };
        let (a, q) = gnss_problem(n, 0x5eed_0000 + t as u64, sigma_m);
        check_pivoted_against_v1(&mut new, &mut old, &a, &q).unwrap_or_else(|e| panic!("n = {n}: {e}"));
        // Z maps the float vector: ẑ = Zᵀ â, and Z⁻ᵀ the candidates back (Zᵀ Z⁻ᵀ = I exactly).
        let (z, w) = (new.z_matrix().to_owned(), new.z_inverse_transpose().to_owned());
        for i in 0..n {
            let zh: f64 = (0..n).map(|k| z[(k, i)] * a[k]).sum();
            assert!((zh - new.decorrelated_float()[i]).abs() < 1e-9 * (1.0 + zh.abs()), "n = {n}");
            for j in 0..n {
                let zw: f64 = (0..n).map(|k| z[(k, i)] * w[(k, j)]).sum();
                assert_eq!(zw, if i == j { 1.0 } else { 0.0 }, "Zᵀ Z⁻ᵀ = I, n = {n}");
            }
        }
    }
}
