//! The sparse, hand-blocked update against an independent dense reference (textbook formulas with the
//! Gauss–Jordan inverse of `tests/common`, faer only for plain products) on random well-conditioned
//! problems of the pipeline's shapes: code and phase double differences on single-difference ambiguities,
//! R = D Q_SD Dᵀ correlated through the reference, 3 or 6 dynamic states, one or two carriers — for both
//! covariance forms. And the two forms against each other on the simulated pipeline, where the kinematic
//! reseed (900 m²) makes the covariance update cancel heavily.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{inverse, Rng, Scenario, L1_M, L2_M};
use proptest::prelude::*;
use rtkwave_kalman::faer::Mat;
use rtkwave_kalman::{
    AmbiguityKey, CovarianceUpdate, DdAmbiguityColumns, Dynamics, FilterConfig, FilterState, FixStatus, KalmanFilter,
    MeasurementModel, Prediction,
};

/// Largest |a_ij − b_ij| over the largest |b_ij| (max-norm relative error).
fn rel_err(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    let mut num: f64 = 0.0;
    let mut den: f64 = 0.0;
    for j in 0..b.ncols() {
        for i in 0..b.nrows() {
            num = num.max((a[(i, j)] - b[(i, j)]).abs());
            den = den.max(b[(i, j)].abs());
        }
    }
    num / den.max(f64::MIN_POSITIVE)
}

fn col(v: &[f64]) -> Mat<f64> {
    Mat::from_fn(v.len(), 1, |i, _| v[i])
}

/// A random problem: state with `sats · freqs` SD ambiguities and a well-conditioned dense P (eigenvalues
/// roughly 0.05 … 20), and a model of code + phase DDs per carrier with random geometry and per-satellite
/// SD variances (code 0.05–0.5 m, phase 0.01–0.05 m: S stays well conditioned).
struct Problem {
    kf: KalmanFilter,
    st: FilterState,
    meas: MeasurementModel,
}

fn problem(seed: u64, dynamics: Dynamics, sats: usize, freqs: usize, form: CovarianceUpdate) -> Problem {
    problem_with(seed, dynamics, sats, freqs, form, false)
}

/// [`problem`], optionally in the engine's row order: per carrier all phase DDs, then all code DDs, so that
/// R is block diagonal with one block per carrier and kind (the block-sequential update with its rank-3
/// form for the code blocks).
fn problem_with(
    seed: u64,
    dynamics: Dynamics,
    sats: usize,
    freqs: usize,
    form: CovarianceUpdate,
    engine_order: bool,
) -> Problem {
    let mut rng = Rng::new(seed);
    let mut cfg = FilterConfig::new(dynamics);
    cfg.max_ambiguities = sats * freqs + 3; // spare capacity: strides larger than the dimension
    cfg.max_measurements = 2 * sats * freqs + 5;
    cfg.covariance_update = form;
    let mut kf = KalmanFilter::new(cfg).unwrap();
    let mut st = kf.initial_state([1.0, -2.0, 3.0], 1.0).unwrap();
    let wl = [L1_M, L2_M];
    for f in 0..freqs {
        for s in 0..sats {
            st.add_ambiguity(AmbiguityKey((s * 4 + f) as u32), rng.normal() * 10.0, 1.0).unwrap();
        }
    }
    // A dense, correlated, well-conditioned P⁻: one preliminary update with a random dense n × n design
    // (H₀ = I + 0.3 G) and a diagonal R₀ correlates every state; the test then takes that P as given.
    let n = st.dim();
    let g = Mat::from_fn(n, n, |_, _| rng.normal());
    let h0 = Mat::from_fn(n, n, |i, j| g[(i, j)] * 0.3 + if i == j { 1.0 } else { 0.0 });
    let r0 = Mat::from_fn(n, n, |i, j| if i == j { 0.5 + rng.uniform() } else { 0.0 });
    let v0: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    kf.update_with(&mut st, &v0, h0.as_ref(), r0.as_ref()).unwrap();
    // Model: per carrier, satellite 0 is the reference.
    let mut meas = kf.measurement_model();
    meas.begin(n).unwrap();
    let los: Vec<[f64; 3]> = (0..sats)
        .map(|_| {
            let az = rng.uniform() * core::f64::consts::TAU;
            let el = 0.2 + rng.uniform() * 1.3;
            [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()]
        })
        .collect();
    for f in 0..freqs {
        let var_code: Vec<f64> = (0..sats).map(|_| (0.05 + 0.45 * rng.uniform()).powi(2)).collect();
        let var_phase: Vec<f64> = (0..sats).map(|_| (0.01 + 0.04 * rng.uniform()).powi(2)).collect();
        let first = meas.rows();
        let ri = st.ambiguity_index(AmbiguityKey(f as u32)).unwrap();
        if engine_order {
            let k = sats - 1;
            for s in 1..sats {
                let si = st.ambiguity_index(AmbiguityKey((s * 4 + f) as u32)).unwrap();
                let cols = DdAmbiguityColumns { satellite_index: si, reference_index: ri, wavelength_m: wl[f] };
                meas.push_double_difference(0.1 * rng.normal(), los[s], los[0], Some(cols)).unwrap();
            }
            for s in 1..sats {
                meas.push_double_difference(rng.normal(), los[s], los[0], None).unwrap();
            }
            for (block, var) in [(0, &var_phase), (k, &var_code)] {
                for a in 0..k {
                    for b in 0..k {
                        let v = var[0] + if a == b { var[a + 1] } else { 0.0 };
                        meas.set_r(first + block + a, first + block + b, v).unwrap();
                    }
                }
            }
            continue;
        }
        for s in 1..sats {
            meas.push_double_difference(rng.normal(), los[s], los[0], None).unwrap();
            let si = st.ambiguity_index(AmbiguityKey((s * 4 + f) as u32)).unwrap();
            let cols = DdAmbiguityColumns { satellite_index: si, reference_index: ri, wavelength_m: wl[f] };
            meas.push_double_difference(0.1 * rng.normal(), los[s], los[0], Some(cols)).unwrap();
        }
        // R = D Q_SD Dᵀ: rows alternate code, phase; same-type DDs share the reference's SD variance.
        for a in 0..2 * (sats - 1) {
            for b in 0..2 * (sats - 1) {
                if a % 2 != b % 2 {
                    continue;
                }
                let var = if a % 2 == 0 { &var_code } else { &var_phase };
                let (sa, sb) = (a / 2 + 1, b / 2 + 1);
                let v = var[0] + if sa == sb { var[sa] } else { 0.0 };
                meas.set_r(first + a, first + b, v).unwrap();
            }
        }
    }
    Problem { kf, st, meas }
}

/// The textbook update (dense, Joseph form, explicit inverse): (x⁺, P⁺, S, residuals, T, w).
#[allow(clippy::type_complexity)]
fn reference(
    x: &[f64],
    p: &Mat<f64>,
    h: &Mat<f64>,
    r: &Mat<f64>,
    v: &[f64],
) -> (Mat<f64>, Mat<f64>, Mat<f64>, Mat<f64>, f64, Vec<f64>) {
    let n = p.nrows();
    let m = h.nrows();
    let s = h * p * h.transpose() + r;
    let si = inverse(&s);
    let k = p * h.transpose() * &si;
    let vm = col(v);
    let dx = &k * &vm;
    let a = Mat::<f64>::identity(n, n) - &k * h;
    let pn = &a * p * a.transpose() + &k * r * k.transpose();
    let xn = Mat::from_fn(n, 1, |i, _| x[i] + dx[(i, 0)]);
    let res = &vm - h * &dx;
    let t = (vm.transpose() * &si * &vm)[(0, 0)] / m as f64;
    let siv = &si * &vm;
    let w = (0..m).map(|i| siv[(i, 0)] / si[(i, i)].sqrt()).collect();
    (xn, pn, s, res, t, w)
}

fn check_against_reference(seed: u64, dynamics: Dynamics, sats: usize, freqs: usize, form: CovarianceUpdate) {
    check_against_reference_with(seed, dynamics, sats, freqs, form, false);
}

fn check_against_reference_with(
    seed: u64,
    dynamics: Dynamics,
    sats: usize,
    freqs: usize,
    form: CovarianceUpdate,
    engine_order: bool,
) {
    let Problem { mut kf, mut st, meas } = problem_with(seed, dynamics, sats, freqs, form, engine_order);
    let x0 = st.x().to_vec();
    let p0 = st.covariance().to_owned();
    let h = meas.h().to_owned();
    let r = meas.r().to_owned();
    let v = meas.innovation().to_vec();
    let (xr, pr, sr, er, tr, wr) = reference(&x0, &p0, &h, &r, &v);
    let mut st_dense = st.clone();
    let out = kf.update(&mut st, &meas).unwrap();
    let tol = 1e-9;
    let dx = Mat::from_fn(x0.len(), 1, |i, _| st.x()[i] - x0[i]);
    let dxr = Mat::from_fn(x0.len(), 1, |i, _| xr[(i, 0)] - x0[i]);
    assert!(rel_err(&dx, &dxr) < tol, "Δx {}", rel_err(&dx, &dxr));
    assert!(rel_err(&st.covariance().to_owned(), &pr) < tol, "P⁺ {}", rel_err(&st.covariance().to_owned(), &pr));
    assert!(rel_err(&out.innovation_covariance().to_owned(), &sr) < tol);
    assert!(rel_err(&col(out.residuals()), &er) < tol, "residuals");
    assert!((out.lom - tr).abs() < tol * tr, "LOM {} vs {tr}", out.lom);
    assert!(rel_err(&col(out.w_tests()), &col(&wr)) < tol, "w-tests");
    // Exactly symmetric.
    let p = st.covariance();
    for i in 0..p.nrows() {
        for j in 0..p.ncols() {
            assert_eq!(p[(i, j)].to_bits(), p[(j, i)].to_bits());
        }
    }
    // The dense entry point (H scanned for its nonzeros) computes the same numbers bit for bit.
    let lom = out.lom;
    let out2 = kf.update_with(&mut st_dense, &v, h.as_ref(), r.as_ref()).unwrap();
    assert_eq!(out2.lom.to_bits(), lom.to_bits());
    assert_eq!(st_dense, st);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn cholesky_form_matches_reference(seed in any::<u64>(), sats in 4usize..=12, freqs in 1usize..=2, cv in any::<bool>()) {
        let dynamics = if cv {
            Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: [0.1; 3] }
        } else {
            Dynamics::Kinematic { position_variance_m2: 900.0 }
        };
        check_against_reference(seed, dynamics, sats, freqs, CovarianceUpdate::Cholesky);
    }

    /// The engine's row order (phase block, code block per carrier): R of 2 or 4 blocks, updated block by
    /// block, the code blocks (3 touched columns) in the rank-3 form once they have ≥ 6 rows (≥ 7 satellites).
    #[test]
    fn cholesky_form_engine_row_order_matches_reference(seed in any::<u64>(), sats in 4usize..=9, freqs in 1usize..=2, cv in any::<bool>()) {
        let dynamics = if cv {
            Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: [0.1; 3] }
        } else {
            Dynamics::Kinematic { position_variance_m2: 900.0 }
        };
        check_against_reference_with(seed, dynamics, sats, freqs, CovarianceUpdate::Cholesky, true);
    }

    #[test]
    fn joseph_form_matches_reference(seed in any::<u64>(), sats in 4usize..=12, freqs in 1usize..=2, cv in any::<bool>()) {
        let dynamics = if cv {
            Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: [0.1; 3] }
        } else {
            Dynamics::Static
        };
        check_against_reference(seed, dynamics, sats, freqs, CovarianceUpdate::Joseph);
    }
}

/// A model whose rows are dense (more than the 8 recorded columns, and edited through `h_mut`) gives the
/// same update as the dense entry point.
#[test]
fn dense_rows_and_h_mut_fall_back_to_scanning() {
    let Problem { mut kf, mut st, mut meas } = problem(5, Dynamics::Static, 6, 2, CovarianceUpdate::Cholesky);
    let n = st.dim();
    // Row 0 dense through set_h, row 1 edited through h_mut.
    for j in 0..n {
        meas.set_h(0, j, 0.01 * (j as f64 + 1.0)).unwrap();
    }
    meas.h_mut()[(1, n - 1)] = 0.5;
    let h = meas.h().to_owned();
    let r = meas.r().to_owned();
    let v = meas.innovation().to_vec();
    let mut st2 = st.clone();
    let a = kf.update(&mut st, &meas).unwrap().lom;
    let b = kf.update_with(&mut st2, &v, h.as_ref(), r.as_ref()).unwrap().lom;
    assert_eq!(a.to_bits(), b.to_bits());
    assert_eq!(st, st2);
}

/// On the simulated kinematic L1+L2 pipeline the two covariance forms agree to the rounding bound of the
/// Cholesky form's cancellation, |ΔP| ≲ c·m·ε·max P⁻_ii per epoch (P⁻ holds the 900 m² reseed): asserted
/// with c = 8 (measured: 1.3e-11 m² after the first epoch against a bound of 5e-11). The states agree to a
/// few ulps, the LOM statistics to the sensitivity of mm-level innovations, the fixes exactly.
#[test]
fn forms_agree_on_the_kinematic_pipeline() {
    let run = |form: CovarianceUpdate| {
        let sats = 9;
        let mut sc = Scenario::new(sats, &[L1_M, L2_M], 17);
        let mut cfg = FilterConfig::new(Dynamics::Kinematic { position_variance_m2: 900.0 });
        cfg.max_ambiguities = 2 * sats;
        cfg.max_measurements = 4 * sats;
        cfg.covariance_update = form;
        let mut kf = KalmanFilter::new(cfg).unwrap();
        let mut st = kf.initial_state(sc.truth_m, 100.0).unwrap();
        sc.add_ambiguities(&mut st);
        let mut meas = kf.measurement_model();
        let pairs = sc.pairs();
        let mut out = Vec::new();
        for k in 0..40 {
            let pred = Prediction { position_seed_m: Some(sc.truth_m), ..Prediction::new(1.0) };
            kf.predict(&mut st, &pred).unwrap();
            let pmax = (0..st.dim()).map(|i| st.covariance()[(i, i)]).fold(0.0, f64::max);
            sc.fill(k, &st, &mut meas);
            let lom = kf.update(&mut st, &meas).unwrap().lom;
            let fix = kf.resolve(&st, &pairs).unwrap();
            out.push((lom, st.clone(), pmax, fix.is_fixed(), fix.fixed_ambiguities_cycles().to_vec()));
        }
        out
    };
    let a = run(CovarianceUpdate::Cholesky);
    let b = run(CovarianceUpdate::Joseph);
    let m = 32.0;
    let mut worst: f64 = 0.0;
    for (k, (ea, eb)) in a.iter().zip(&b).enumerate() {
        // The innovations are mm-level differences of ~1e4-cycle ambiguity states: a few ulps of those
        // (ε · 1e4 cycles · λ ≈ 4e-13 m each) move T by ~1e-10 relative per ulp; allow 1e-6.
        assert!((ea.0 - eb.0).abs() <= 1e-6 * eb.0, "epoch {k}: LOM {} vs {}", ea.0, eb.0);
        let (pa, pb) = (ea.1.covariance(), eb.1.covariance());
        let bound = 8.0 * m * f64::EPSILON * ea.2.max(eb.2) * (k + 1) as f64;
        for i in 0..pa.nrows() {
            for j in 0..pa.ncols() {
                assert!(
                    (pa[(i, j)] - pb[(i, j)]).abs() <= bound,
                    "epoch {k} P[{i},{j}]: {} vs {}",
                    pa[(i, j)],
                    pb[(i, j)]
                );
            }
        }
        // States: the rounding-level differences of P (1e-11 relative) reach x through the gain, amplified
        // by the conditioning of S (mm phase against a 30 m position prior, ~1e5): within 1e-6 σ.
        for (i, (xa, xb)) in ea.1.x().iter().zip(eb.1.x()).enumerate() {
            let sigma = eb.1.covariance()[(i, i)].sqrt();
            worst = worst.max((xa - xb).abs() / sigma);
            assert!((xa - xb).abs() <= 1e-6 * sigma, "epoch {k}: x[{i}] {xa} vs {xb} (σ {sigma})");
        }
        assert_eq!(ea.3, eb.3, "epoch {k}: fix status");
        assert_eq!(ea.4, eb.4, "epoch {k}: fixed integers");
    }
    assert!(a.iter().any(|e| e.3), "the run fixes");
    eprintln!("largest state difference between the forms: {worst:.2e} σ");
}

/// The fixed solution of `resolve` against the dense conditional-estimation formulas (Teunissen 1995):
/// x̌ = x̂ − P Dᵀ Q_â⁻¹ (â − ǎ), P̌ = P − P Dᵀ Q_â⁻¹ D P with Q_â = D P Dᵀ, on fixed epochs of a simulated
/// kinematic L1+L2 run (n = 21, 16 DD ambiguities).
#[test]
fn fixed_solution_matches_reference() {
    let sats = 9;
    let mut sc = Scenario::new(sats, &[L1_M, L2_M], 23);
    let mut cfg = FilterConfig::new(Dynamics::Kinematic { position_variance_m2: 900.0 });
    cfg.max_ambiguities = 2 * sats + 2;
    cfg.max_measurements = 4 * sats;
    let mut kf = KalmanFilter::new(cfg).unwrap();
    let mut st = kf.initial_state(sc.truth_m, 100.0).unwrap();
    sc.add_ambiguities(&mut st);
    let mut meas = kf.measurement_model();
    let pairs = sc.pairs();
    let mut checked = 0;
    for k in 0..60 {
        let pred = Prediction { position_seed_m: Some(sc.truth_m), ..Prediction::new(1.0) };
        kf.predict(&mut st, &pred).unwrap();
        sc.fill(k, &st, &mut meas);
        kf.update(&mut st, &meas).unwrap();
        let fix = kf.resolve(&st, &pairs).unwrap();
        if !fix.is_fixed() {
            continue;
        }
        let n = st.dim();
        let q = pairs.len();
        let d = Mat::from_fn(q, n, |c, i| {
            let p = &pairs[c];
            let (s, r) = (st.ambiguity_index(p.satellite).unwrap(), st.ambiguity_index(p.reference).unwrap());
            if i == s {
                1.0
            } else if i == r {
                -1.0
            } else {
                0.0
            }
        });
        let p = st.covariance().to_owned();
        let xm = col(st.x());
        let qa = &d * &p * d.transpose();
        let qi = inverse(&qa);
        let a_hat = &d * &xm;
        let a_fix = col(fix.fixed_ambiguities_cycles());
        let x_ref = &xm - &p * d.transpose() * &qi * (&a_hat - &a_fix);
        let p_ref = &p - &p * d.transpose() * &qi * &d * &p;
        let x_fix = col(fix.fixed_state());
        let dx = &x_fix - &xm;
        let dx_ref = &x_ref - &xm;
        assert!(rel_err(&dx, &dx_ref) < 1e-9, "epoch {k}: x̌ {}", rel_err(&dx, &dx_ref));
        let pf = fix.fixed_covariance().to_owned();
        // P̌ is P minus nearly all of itself in the ambiguity block: relative to P's scale.
        let scale = (0..n).map(|i| p[(i, i)]).fold(0.0, f64::max);
        let worst = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| (pf[(i, j)] - p_ref[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-12 * scale, "epoch {k}: P̌ off by {worst} (scale {scale})");
        for i in 0..n {
            for j in 0..n {
                assert_eq!(pf[(i, j)].to_bits(), pf[(j, i)].to_bits());
            }
        }
        // The eager position block is the leading 3 × 3 block of the on-demand P̌, bit for bit.
        let cf = fix.fixed_position_covariance_m2();
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(cf[i][j].to_bits(), pf[(i, j)].to_bits(), "epoch {k}: position block ({i},{j})");
            }
        }
        // P̌ on demand after a later resolve that does not fix (the kept inputs are the fix's): same numbers.
        assert!(kf.resolve(&st, &pairs).unwrap().is_fixed());
        let single = kf.resolve(&st, &pairs[..1]).unwrap();
        assert_eq!(single.status, FixStatus::TooFewAmbiguities);
        let late = kf.last_fix().fixed_covariance();
        for i in 0..n {
            for j in 0..n {
                assert_eq!(late[(i, j)].to_bits(), pf[(i, j)].to_bits(), "epoch {k}: late P̌ ({i},{j})");
            }
        }
        checked += 1;
    }
    assert!(checked > 10, "only {checked} fixed epochs");
}

/// `set_r_with` fills the same R as `set_r` for every pair.
#[test]
fn set_r_with_equals_set_r() {
    let Problem { meas, .. } = problem(9, Dynamics::Static, 5, 2, CovarianceUpdate::Cholesky);
    let r = meas.r().to_owned();
    let mut other = meas.clone();
    let m = r.nrows();
    other.set_r_with(|a, b| r[(a, b)]);
    assert_eq!(other.r().to_owned(), r);
    let mut calls = 0;
    other.set_r_with(|a, b| {
        calls += 1;
        assert!(b <= a);
        r[(a, b)]
    });
    assert_eq!(calls, m * (m + 1) / 2);
}

/// R filled block by block (`set_r_block_with`, pairs inside the blocks only) is the R of `set_r` /
/// `set_r_with`, and the update on it is the same bit for bit (same recorded block structure).
#[test]
fn set_r_block_with_equals_set_r() {
    let (sats, freqs) = (8, 2);
    let Problem { mut kf, st, meas } =
        problem_with(21, Dynamics::Static, sats, freqs, CovarianceUpdate::Cholesky, true);
    let r = meas.r().to_owned();
    let (m, n) = (meas.rows(), meas.cols());
    let h = meas.h().to_owned();
    let mut other = kf.measurement_model();
    // A previous epoch with a dense R, so that `begin` has something to clear.
    other.begin(n).unwrap();
    for _ in 0..m {
        other.push_row(1.0).unwrap();
    }
    other.set_r_with(|a, b| 1.0 + (a + b) as f64);
    other.begin(n).unwrap();
    for i in 0..m {
        let row = other.push_row(meas.innovation()[i]).unwrap();
        for j in 0..n {
            if h[(i, j)] != 0.0 {
                other.set_h(row, j, h[(i, j)]).unwrap();
            }
        }
    }
    let k = sats - 1;
    let mut calls = 0;
    for blk in 0..2 * freqs {
        other
            .set_r_block_with(blk * k..(blk + 1) * k, |a, b| {
                calls += 1;
                assert!(b <= a && a / k == blk && b / k == blk);
                r[(a, b)]
            })
            .unwrap();
    }
    assert_eq!(calls, 2 * freqs * k * (k + 1) / 2);
    assert_eq!(other.r().to_owned(), r);
    assert!(other.set_r_block_with(0..m + 1, |_, _| 0.0).is_err());
    let (mut s1, mut s2) = (st.clone(), st.clone());
    kf.update(&mut s1, &meas).unwrap();
    kf.update(&mut s2, &other).unwrap();
    assert_eq!(
        s1.x().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        s2.x().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    let (p1, p2) = (s1.covariance(), s2.covariance());
    for i in 0..n {
        for j in 0..n {
            assert_eq!(p1[(i, j)].to_bits(), p2[(i, j)].to_bits(), "P ({i},{j})");
        }
    }
}

#[path = "../benches/problems.rs"]
mod problems;

/// One real epoch of the engine (UPC L1+L2 WAV, `benches/engine_epoch.rs`: n = 17, m = 24, R in 4 blocks of
/// 6, q = 12, buffers 99 / 192): the update against the textbook formulas (as in
/// [`check_against_reference_with`]) and the fixed solution against the conditional-estimation formulas (as
/// in [`fixed_solution_matches_reference`]), same tolerances.
#[test]
fn engine_epoch_update_and_fixed_solution_match_reference() {
    let mut e = problems::EngineProblem::new();
    e.fill();
    let x0 = e.st.x().to_vec();
    let p0 = e.st.covariance().to_owned();
    let (h, r, v) = (e.meas.h().to_owned(), e.meas.r().to_owned(), e.meas.innovation().to_vec());
    let (xr, pr, sr, _, tr, _) = reference(&x0, &p0, &h, &r, &v);
    let lom = e.kf.update(&mut e.st, &e.meas).unwrap().lom;
    let tol = 1e-9;
    // Δx = P Hᵀ S⁻¹ v with S of this epoch badly conditioned (900 m² position prior against 3 mm phase):
    // any backward-stable solve, the reference's explicit inverse included, is only good to ≈ κ(S) ε
    // (κ_F(S) ≈ 4e8 here, κ ε ≈ 1e-7; observed ≈ 2e-9), so that is the bound for Δx; P⁺ and T to 1e-9.
    let fro = |a: &Mat<f64>| {
        let mut s = 0.0;
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                s += a[(i, j)] * a[(i, j)];
            }
        }
        f64::sqrt(s)
    };
    let kappa_eps = fro(&sr) * fro(&inverse(&sr)) * f64::EPSILON;
    let dx = Mat::from_fn(x0.len(), 1, |i, _| e.st.x()[i] - x0[i]);
    let dxr = Mat::from_fn(x0.len(), 1, |i, _| xr[(i, 0)] - x0[i]);
    assert!(rel_err(&dx, &dxr) < kappa_eps, "Δx {} (κ ε {kappa_eps})", rel_err(&dx, &dxr));
    let p = e.st.covariance().to_owned();
    assert!(rel_err(&p, &pr) < tol, "P⁺ {}", rel_err(&p, &pr));
    assert!((lom - tr).abs() < tol * tr, "LOM {lom} vs {tr}");

    let fix = e.kf.resolve(&e.st, &e.pairs).unwrap();
    assert_eq!(fix.status, FixStatus::Fixed, "ratio {}", fix.ratio);
    let (n, q) = (e.st.dim(), e.pairs.len());
    assert_eq!(fix.ambiguities().len(), q);
    let d = Mat::from_fn(q, n, |c, i| {
        let (s, r) = problems::engine_epoch::PAIRS[c];
        if i == s {
            1.0
        } else if i == r {
            -1.0
        } else {
            0.0
        }
    });
    let xm = col(e.st.x());
    let qa = &d * &p * d.transpose();
    assert!(rel_err(&fix.float_covariance().to_owned(), &qa) < tol, "Q_â");
    let qi = inverse(&qa);
    let a_fix = col(fix.fixed_ambiguities_cycles());
    let x_ref = &xm - &p * d.transpose() * &qi * (&d * &xm - &a_fix);
    let p_ref = &p - &p * d.transpose() * &qi * &d * &p;
    let dx = &col(fix.fixed_state()) - &xm;
    let dx_ref = &x_ref - &xm;
    assert!(rel_err(&dx, &dx_ref) < tol, "x̌ {}", rel_err(&dx, &dx_ref));
    let pf = fix.fixed_covariance().to_owned();
    let scale = (0..n).map(|i| p[(i, i)]).fold(0.0, f64::max);
    let worst = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| (pf[(i, j)] - p_ref[(i, j)]).abs())
        .fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "P̌ off by {worst} (scale {scale})");
    let cf = fix.fixed_position_covariance_m2();
    for i in 0..3 {
        for j in 0..3 {
            assert_eq!(cf[i][j].to_bits(), pf[(i, j)].to_bits());
        }
    }
}
