//! The filter on a simulated linear problem with known truth, the update algebra against an independent
//! reference, the DD mapping, snapshots, determinism and bad input.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{inverse, key, Scenario, L1_M, L2_M};
use proptest::prelude::*;
use rtkwave_kalman::faer::Mat;
use rtkwave_kalman::{
    AmbiguityKey, DdAmbiguityColumns, Dynamics, FilterConfig, FixStatus, KalmanError, KalmanFilter, PartialFixing,
    Prediction,
};

fn filter(dynamics: Dynamics, sats: usize, freqs: usize) -> KalmanFilter {
    let mut cfg = FilterConfig::new(dynamics);
    cfg.max_ambiguities = sats * freqs;
    cfg.max_measurements = 2 * sats * freqs;
    KalmanFilter::new(cfg).unwrap()
}

/// Runs `epochs` epochs; returns (filter, state, scenario, epoch of first accepted fix).
fn run(
    dynamics: Dynamics,
    wavelengths: &[f64],
    epochs: usize,
    seed: u64,
) -> (KalmanFilter, rtkwave_kalman::FilterState, Scenario, Option<usize>) {
    let sats = 8;
    let mut sc = Scenario::new(sats, wavelengths, seed);
    let mut kf = filter(dynamics, sats, wavelengths.len());
    let start = [sc.truth_m[0] + 3.0, sc.truth_m[1] - 2.0, sc.truth_m[2] + 4.0];
    let mut st = kf.initial_state(start, 100.0).unwrap();
    sc.add_ambiguities(&mut st);
    let mut meas = kf.measurement_model();
    let pairs = sc.pairs();
    let mut first_fix = None;
    for k in 0..epochs {
        let seed_pos = [sc.truth_m[0] + 1.0, sc.truth_m[1] - 1.0, sc.truth_m[2] + 2.0];
        let pred = Prediction { position_seed_m: Some(seed_pos), ..Prediction::new(1.0) };
        kf.predict(&mut st, &pred).unwrap();
        sc.fill(k, &st, &mut meas);
        kf.update(&mut st, &meas).unwrap();
        let fix = kf.resolve(&st, &pairs).unwrap();
        if fix.is_fixed() && first_fix.is_none() {
            first_fix = Some(k);
        }
    }
    (kf, st, sc, first_fix)
}

fn err3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// χ²(3) 99.9 % bound on e ᵀ C⁻¹ e for a 3-D error e with covariance C.
fn mahalanobis3(e: [f64; 3], c: [[f64; 3]; 3]) -> f64 {
    let m = Mat::from_fn(3, 3, |i, j| c[i][j]);
    let mi = inverse(&m);
    (0..3).map(|i| (0..3).map(|j| e[i] * mi[(i, j)] * e[j]).sum::<f64>()).sum()
}

#[test]
fn static_l1_converges_and_fixes_true_integers() {
    let (kf, st, sc, first_fix) = run(Dynamics::Static, &[L1_M], 120, 7);
    // Float: the error is consistent with the filter covariance (χ²₃ at 99.9 % = 16.27).
    let e = err3(st.position_m(), sc.truth_m);
    assert!(mahalanobis3(e, st.position_covariance_m2()) < 16.27, "float error {e:?}");
    // It has converged: from ~0.8 m (one epoch of 0.3 m code) to below 2 cm after 120 s of slow geometry change.
    let c = st.position_covariance_m2();
    assert!((c[0][0] + c[1][1] + c[2][2]).sqrt() < 0.02, "float sigma {c:?}");
    let fix = kf.last_fix();
    assert_eq!(fix.status, FixStatus::Fixed, "ratio {}", fix.ratio);
    assert!(first_fix.is_some());
    assert_eq!(fix.fixed_ambiguities_cycles(), &sc.true_dd()[..]);
    assert!(fix.ratio >= 3.0);
    assert!(fix.bootstrap_success_rate > 0.999, "P_s {}", fix.bootstrap_success_rate);
    // Fixed position: within the 99.9 % ellipsoid of its covariance, and at the mm level (3 mm phase noise).
    let ef = err3(fix.fixed_position_m(), sc.truth_m);
    let cf = fix.fixed_position_covariance_m2();
    assert!(mahalanobis3(ef, cf) < 16.27, "fixed error {ef:?}");
    let sigma3d = (cf[0][0] + cf[1][1] + cf[2][2]).sqrt();
    assert!(sigma3d < 0.003, "fixed 3-D sigma {sigma3d}");
    let e3d = (ef[0] * ef[0] + ef[1] * ef[1] + ef[2] * ef[2]).sqrt();
    assert!(e3d < 4.0 * sigma3d, "fixed 3-D error {e3d} vs sigma {sigma3d}");
    // The fixed DD combinations of the fixed state are the integers, to rounding.
    let x = fix.fixed_state();
    for (p, z) in fix.ambiguities().iter().zip(fix.fixed_ambiguities_cycles()) {
        let dd = x[st.ambiguity_index(p.satellite).unwrap()] - x[st.ambiguity_index(p.reference).unwrap()];
        assert!((dd - z).abs() < 1e-6, "{dd} vs {z}");
    }
}

#[test]
fn kinematic_l1l2_fixes_and_fixed_position_within_noise() {
    let (kf, st, sc, first_fix) = run(Dynamics::Kinematic { position_variance_m2: 900.0 }, &[L1_M, L2_M], 60, 11);
    let fix = kf.last_fix();
    assert_eq!(fix.status, FixStatus::Fixed, "ratio {}", fix.ratio);
    assert_eq!(fix.fixed_ambiguities_cycles(), &sc.true_dd()[..]);
    assert!(first_fix.unwrap() < 60);
    // Kinematic: the position depends on this epoch only; fixed error at the phase-noise level.
    let ef = err3(fix.fixed_position_m(), sc.truth_m);
    let cf = fix.fixed_position_covariance_m2();
    assert!(mahalanobis3(ef, cf) < 16.27, "fixed error {ef:?} cov {cf:?}");
    // Phase-limited: 3 mm undifferenced phase noise gives a sub-centimetre 3-D sigma with 7 DDs per carrier.
    let sigma3d = (cf[0][0] + cf[1][1] + cf[2][2]).sqrt();
    assert!(sigma3d < 0.01, "fixed 3-D sigma {sigma3d}");
    // The float state after 60 epochs agrees with the fixed one within its own uncertainty.
    let ed = err3(st.position_m(), fix.fixed_position_m());
    assert!(mahalanobis3(ed, st.position_covariance_m2()) < 16.27);
    // LOM under H0: the mean T over the run is ~1 (checked on the last update: below its 99 % critical value
    // is not guaranteed, but T must be finite and the critical value the χ² one).
    let out = kf.last_update();
    let m = out.len();
    assert_eq!(m, 2 * 2 * 7);
    assert!(
        (out.lom_critical - rtkwave_kalman::stats::chi_square_quantile_upper(0.01, m as u32) / m as f64).abs() < 1e-12
    );
}

#[test]
fn lom_is_chi_square_distributed_under_h0() {
    // Over many epochs T·m ~ χ²(m): its mean is m and the rejection rate at α = 1 % is ≈ 1 %.
    let sats = 8;
    let mut sc = Scenario::new(sats, &[L1_M], 3);
    let mut kf = filter(Dynamics::Kinematic { position_variance_m2: 900.0 }, sats, 1);
    let mut st = kf.initial_state(sc.truth_m, 900.0).unwrap();
    sc.add_ambiguities(&mut st);
    let mut meas = kf.measurement_model();
    let epochs = 2000;
    let (mut sum, mut rejected) = (0.0, 0usize);
    for k in 0..epochs {
        // The seed must carry the error its variance claims (30 m per axis), or T is biased low by 3/m.
        let seed = [0, 1, 2].map(|i| sc.truth_m[i] + 30.0 * sc.rng.normal());
        kf.predict(&mut st, &Prediction { position_seed_m: Some(seed), ..Prediction::new(1.0) }).unwrap();
        sc.fill(k, &st, &mut meas);
        let out = kf.update(&mut st, &meas).unwrap();
        sum += out.lom;
        if !out.lom_passed() {
            rejected += 1;
        }
    }
    let mean = sum / epochs as f64;
    // E[T] = 1, sd of the mean of χ²(14)/14 over 2000 epochs = √(2/14)/√2000 = 0.0085.
    assert!((mean - 1.0).abs() < 4.0 * 0.0085, "mean LOM {mean}");
    // Binomial(2000, 0.01): mean 20, sd 4.45.
    assert!((rejected as f64 - 20.0).abs() < 4.0 * 4.45, "rejections {rejected}");
}

#[test]
fn update_matches_independent_reference_and_identities() {
    // Random-ish 5-state problem, 3 correlated measurements: compare with the textbook
    // K = P Hᵀ (H P Hᵀ + R)⁻¹, x⁺ = x + K v, P⁺ = (I − K H) P.
    let mut cfg = FilterConfig::new(Dynamics::Static);
    cfg.max_ambiguities = 2;
    cfg.max_measurements = 3;
    let mut kf = KalmanFilter::new(cfg).unwrap();
    let mut st = kf.initial_state([1.0, 2.0, 3.0], 4.0).unwrap();
    st.add_ambiguity(AmbiguityKey(1), 10.0, 9.0).unwrap();
    st.add_ambiguity(AmbiguityKey(2), -5.0, 16.0).unwrap();
    let p0 = st.covariance().to_owned();
    let x0 = st.x().to_vec();
    let h = Mat::from_fn(3, 5, |i, j| ((i * 5 + j) as f64 * 0.37).sin());
    let r = Mat::from_fn(3, 3, |i, j| if i == j { 0.5 + i as f64 * 0.1 } else { 0.2 });
    let v = [0.3, -0.7, 1.1];
    let out = kf.update_with(&mut st, &v, h.as_ref(), r.as_ref()).unwrap();
    let s = &h * &p0 * h.transpose() + &r;
    let si = inverse(&s);
    let k = &p0 * h.transpose() * &si;
    let vm = Mat::from_fn(3, 1, |i, _| v[i]);
    let dx = &k * &vm;
    let pref = (Mat::<f64>::identity(5, 5) - &k * &h) * &p0;
    for i in 0..5 {
        assert!((st.x()[i] - (x0[i] + dx[(i, 0)])).abs() < 1e-12);
        for j in 0..5 {
            assert!((st.covariance()[(i, j)] - pref[(i, j)]).abs() < 1e-12, "P[{i},{j}]");
            assert_eq!(st.covariance()[(i, j)], st.covariance()[(j, i)], "symmetric");
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            assert!((out.innovation_covariance()[(i, j)] - s[(i, j)]).abs() < 1e-12);
        }
    }
    // LOM: vᵀS⁻¹v/m = (êᵀR⁻¹ê + Δxᵀ P⁻¹ Δx)/m (Teunissen & Salzmann 1989).
    let e = Mat::from_fn(3, 1, |i, _| out.residuals()[i]);
    let ehat = &vm - &h * &dx;
    for i in 0..3 {
        assert!((e[(i, 0)] - ehat[(i, 0)]).abs() < 1e-12);
    }
    let t_pred = (vm.transpose() * &si * &vm)[(0, 0)] / 3.0;
    let t_post = ((e.transpose() * inverse(&r) * &e)[(0, 0)] + (dx.transpose() * inverse(&p0) * &dx)[(0, 0)]) / 3.0;
    assert!((out.lom - t_pred).abs() < 1e-12);
    assert!((out.lom - t_post).abs() < 1e-10);
    // w-tests.
    let siv = &si * &vm;
    for i in 0..3 {
        let w = siv[(i, 0)] / si[(i, i)].sqrt();
        assert!((out.w_tests()[i] - w).abs() < 1e-12);
    }
    // Critical value for m = 3 at α = 0.01: χ²_{3,0.01} = 11.345 ⇒ 3.782.
    assert!((out.lom_critical - 11.344_866_730_144_37 / 3.0).abs() < 1e-9);
}

#[test]
fn dd_row_mapping_on_sd_ambiguities() {
    // Example: satellites s = key 7 and reference r = key 3 on L1. Row = [−(u_s − u_r), …, +λ at N_s, −λ at N_r].
    let mut kf = filter(Dynamics::Static, 3, 1);
    let mut st = kf.initial_state([0.0; 3], 1.0).unwrap();
    let ir = st.add_ambiguity(AmbiguityKey(3), 0.0, 1.0).unwrap();
    let _other = st.add_ambiguity(AmbiguityKey(5), 0.0, 1.0).unwrap();
    let is = st.add_ambiguity(AmbiguityKey(7), 0.0, 1.0).unwrap();
    assert_eq!((ir, is), (3, 5));
    let u_s = [0.6, 0.0, 0.8];
    let u_r = [0.0, 0.0, 1.0];
    let mut m = kf.measurement_model();
    m.begin(st.dim()).unwrap();
    m.push_double_difference(
        0.01,
        u_s,
        u_r,
        Some(DdAmbiguityColumns { satellite_index: is, reference_index: ir, wavelength_m: L1_M }),
    )
    .unwrap();
    m.push_double_difference(0.5, u_s, u_r, None).unwrap();
    let h = m.h();
    let expect_phase = [-0.6, 0.0, 0.2, -L1_M, 0.0, L1_M];
    let expect_code = [-0.6, 0.0, 0.2, 0.0, 0.0, 0.0];
    for j in 0..6 {
        assert!((h[(0, j)] - expect_phase[j]).abs() < 1e-15);
        assert!((h[(1, j)] - expect_code[j]).abs() < 1e-15);
    }
    // A unit rover displacement along u_s shortens ρ to s by 1 m, and to r by u_r·u_s = 0.8 m: DD −0.2 m.
    let dx = [0.6, 0.0, 0.8];
    let ddrho: f64 = (0..3).map(|k| h[(1, k)] * dx[k]).sum();
    assert!((ddrho - (-1.0 + 0.8)).abs() < 1e-15);
    kf.update(&mut st, &{
        m.set_r(0, 0, 1e-4).unwrap();
        m.set_r(1, 1, 0.1).unwrap();
        m.set_r(0, 1, 0.0).unwrap();
        m
    })
    .unwrap();
}

#[test]
fn constant_velocity_prediction_is_exact() {
    let q = [0.5, 1.0, 2.0];
    let mut kf = filter(Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: q }, 2, 1);
    let mut st = kf.initial_state([10.0, 20.0, 30.0], 1e-6).unwrap();
    for i in 3..6 {
        st.set_dynamic_state(i, [1.0, -2.0, 0.5][i - 3], 1e-6).unwrap();
    }
    let rot = rtkwave_kalman::enu_to_ecef_rotation(0.7, 0.3);
    let dt = 2.0;
    let p0 = st.covariance().to_owned();
    kf.predict(&mut st, &Prediction { dt_s: dt, enu_to_ecef: rot, position_seed_m: None }).unwrap();
    assert_eq!(st.position_m(), [12.0, 16.0, 31.0]);
    let s = rtkwave_kalman::rotate_psd(&rot, &q);
    let p = st.covariance();
    for i in 0..3 {
        for j in 0..3 {
            let base = if i == j { 1e-6 } else { 0.0 };
            assert!((p[(i, j)] - (base * (1.0 + dt * dt) + s[i][j] * dt.powi(3) / 3.0)).abs() < 1e-12);
            assert!((p[(i, j + 3)] - (base * dt + s[i][j] * dt * dt / 2.0)).abs() < 1e-12);
            assert!((p[(i + 3, j + 3)] - (base + s[i][j] * dt)).abs() < 1e-12);
        }
    }
    // Rotating back to ENU gives diag(q)·dt on the velocity block.
    let mut venu = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            venu[a][b] = (0..3)
                .map(|i| (0..3).map(|j| rot[i][a] * (p[(i + 3, j + 3)] - p0[(i + 3, j + 3)]) * rot[j][b]).sum::<f64>())
                .sum();
        }
    }
    for a in 0..3 {
        for b in 0..3 {
            assert!((venu[a][b] - if a == b { q[a] * dt } else { 0.0 }).abs() < 1e-12);
        }
    }
}

#[test]
fn constant_acceleration_prediction() {
    let q = [0.1, 0.1, 0.4];
    let mut kf = filter(Dynamics::ConstantAcceleration { jerk_psd_enu_m2_s5: q }, 1, 1);
    let mut st = kf.initial_state([0.0, 0.0, 0.0], 1.0).unwrap();
    for (i, v) in [(3, 1.0), (6, 0.5)] {
        st.set_dynamic_state(i, v, 1.0).unwrap();
    }
    let dt = 3.0;
    kf.predict(&mut st, &Prediction::new(dt)).unwrap();
    // x = v t + a t²/2.
    assert!((st.position_m()[0] - (3.0 + 0.5 * 9.0 / 2.0)).abs() < 1e-12);
    assert!((st.velocity_mps().unwrap()[0] - (1.0 + 0.5 * 3.0)).abs() < 1e-12);
    // P_pos,x = 1 + t² + t⁴/4 + q t⁵/20 (identity rotation: east = x).
    let p = st.covariance();
    assert!((p[(0, 0)] - (1.0 + 9.0 + 81.0 / 4.0 + 0.1 * 243.0 / 20.0)).abs() < 1e-10);
    assert!((p[(6, 6)] - (1.0 + 0.1 * dt)).abs() < 1e-12);
    // z acceleration: configured initial variance (10 m/s²)² plus q_u Δt.
    assert!((p[(8, 8)] - (100.0 + 0.4 * dt)).abs() < 1e-12);
}

#[test]
fn kinematic_reinitialises_position() {
    let mut kf = filter(Dynamics::Kinematic { position_variance_m2: 900.0 }, 2, 1);
    let mut st = kf.initial_state([1.0, 2.0, 3.0], 1.0).unwrap();
    st.add_ambiguity(AmbiguityKey(0), 4.0, 2.0).unwrap();
    let mut m = kf.measurement_model();
    m.begin(st.dim()).unwrap();
    m.push_row(0.5).unwrap();
    m.set_h(0, 0, 1.0).unwrap();
    m.set_h(0, 3, 1.0).unwrap();
    m.set_r(0, 0, 0.1).unwrap();
    kf.update(&mut st, &m).unwrap();
    assert!(st.covariance()[(0, 3)] != 0.0);
    kf.predict(&mut st, &Prediction { position_seed_m: Some([7.0, 8.0, 9.0]), ..Prediction::new(1.0) }).unwrap();
    assert_eq!(st.position_m(), [7.0, 8.0, 9.0]);
    let p = st.covariance();
    for i in 0..3 {
        for j in 0..4 {
            assert_eq!(p[(i, j)], if i == j { 900.0 } else { 0.0 });
        }
    }
    assert!(p[(3, 3)] < 2.0);
}

#[test]
fn ambiguity_bookkeeping() {
    let mut kf = filter(Dynamics::Static, 3, 1);
    let mut st = kf.initial_state([0.0; 3], 1.0).unwrap();
    for k in 0..3 {
        st.add_ambiguity(AmbiguityKey(k), k as f64, 1.0 + k as f64).unwrap();
    }
    assert!(matches!(st.add_ambiguity(AmbiguityKey(9), 0.0, 1.0), Err(KalmanError::CapacityExceeded { .. })));
    assert!(matches!(st.add_ambiguity(AmbiguityKey(1), 0.0, 1.0), Err(KalmanError::DuplicateAmbiguity(_))));
    // Correlate everything with one update.
    let mut m = kf.measurement_model();
    m.begin(st.dim()).unwrap();
    for i in 0..3 {
        m.push_row(0.1 * i as f64).unwrap();
        m.set_h(i, i, 1.0).unwrap();
        m.set_h(i, 3 + i, 0.19).unwrap();
        m.set_h(i, 3 + (i + 1) % 3, -0.19).unwrap();
        m.set_r(i, i, 0.01).unwrap();
    }
    kf.update(&mut st, &m).unwrap();
    let before = st.covariance().to_owned();
    let xb = st.x().to_vec();
    st.remove_ambiguity(AmbiguityKey(1)).unwrap();
    assert_eq!(st.dim(), 5);
    assert_eq!(st.ambiguity_keys(), &[AmbiguityKey(0), AmbiguityKey(2)]);
    assert_eq!(st.ambiguity_index(AmbiguityKey(2)), Some(4));
    let keep = [0, 1, 2, 3, 5];
    for (a, &i) in keep.iter().enumerate() {
        assert_eq!(st.x()[a], xb[i]);
        for (b, &j) in keep.iter().enumerate() {
            assert_eq!(st.covariance()[(a, b)], before[(i, j)]);
        }
    }
    st.reset_ambiguity(AmbiguityKey(2), 42.0, 100.0).unwrap();
    assert_eq!(st.ambiguity_cycles(AmbiguityKey(2)), Some((42.0, 100.0)));
    for j in 0..5 {
        if j != 4 {
            assert_eq!(st.covariance()[(4, j)], 0.0);
            assert_eq!(st.covariance()[(j, 4)], 0.0);
        }
    }
    assert!(matches!(st.remove_ambiguity(AmbiguityKey(1)), Err(KalmanError::UnknownAmbiguity(_))));
    // Re-adding after removal goes to the end.
    assert_eq!(st.add_ambiguity(AmbiguityKey(1), 0.0, 1.0).unwrap(), 5);
}

#[test]
fn snapshot_restore_and_determinism_are_bit_exact() {
    let run_from = |snap_at: usize| {
        let sats = 8;
        let mut sc = Scenario::new(sats, &[L1_M, L2_M], 5);
        let mut kf = filter(Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: [1.0, 1.0, 0.1] }, sats, 2);
        let mut st = kf.initial_state(sc.truth_m, 100.0).unwrap();
        sc.add_ambiguities(&mut st);
        let mut meas = kf.measurement_model();
        let pairs = sc.pairs();
        let rot = rtkwave_kalman::enu_to_ecef_rotation(0.8, 0.1);
        let mut snapshot = st.clone();
        let mut outputs = Vec::new();
        for k in 0..snap_at + 1 {
            if k == snap_at {
                snapshot.clone_from(&st);
            }
            kf.predict(&mut st, &Prediction { enu_to_ecef: rot, ..Prediction::new(1.0) }).unwrap();
            sc.fill(k, &st, &mut meas);
            let out = kf.update(&mut st, &meas).unwrap();
            outputs.push((out.lom, out.residuals().to_vec()));
            let fix = kf.resolve(&st, &pairs).unwrap();
            outputs.push((fix.ratio, fix.fixed_state().to_vec()));
        }
        // Re-run the last epoch from the snapshot with the same measurement model.
        let mut st2 = snapshot.clone();
        kf.predict(&mut st2, &Prediction { enu_to_ecef: rot, ..Prediction::new(1.0) }).unwrap();
        let out = kf.update(&mut st2, &meas).unwrap();
        let redo_lom = out.lom;
        (st, st2, outputs, redo_lom)
    };
    let (a_state, a_redo, a_out, a_lom) = run_from(30);
    let (b_state, _, b_out, _) = run_from(30);
    // Same input → bit-identical output.
    assert_eq!(a_state, b_state);
    for (x, y) in a_out.iter().zip(&b_out) {
        assert_eq!(x.0.to_bits(), y.0.to_bits());
        assert_eq!(
            x.1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            y.1.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    // Re-run from the snapshot reproduces epoch k exactly.
    assert_eq!(a_redo, a_state);
    assert_eq!(a_lom.to_bits(), a_out[a_out.len() - 2].0.to_bits());
}

#[test]
fn bad_input_is_an_error_and_leaves_state_untouched() {
    let mut kf = filter(Dynamics::Static, 2, 1);
    let mut st = kf.initial_state([0.0; 3], 1.0).unwrap();
    st.add_ambiguity(AmbiguityKey(0), 0.0, 1.0).unwrap();
    let before = st.clone();
    let h = Mat::from_fn(1, 4, |_, j| j as f64);
    let r = Mat::from_fn(1, 1, |_, _| 1.0);
    assert!(matches!(
        kf.update_with(&mut st, &[f64::NAN], h.as_ref(), r.as_ref()),
        Err(KalmanError::NonFinite { what: "innovation", index: 0 })
    ));
    let hb = Mat::from_fn(1, 3, |_, j| j as f64);
    assert!(matches!(
        kf.update_with(&mut st, &[0.1], hb.as_ref(), r.as_ref()),
        Err(KalmanError::DimensionMismatch { .. })
    ));
    let rneg = Mat::from_fn(1, 1, |_, _| -1.0);
    assert!(matches!(
        kf.update_with(&mut st, &[0.1], h.as_ref(), rneg.as_ref()),
        Err(KalmanError::NotPositiveDefinite { matrix: "measurement covariance R", .. })
    ));
    let hnan = Mat::from_fn(1, 4, |_, j| if j == 2 { f64::INFINITY } else { 0.0 });
    assert!(matches!(
        kf.update_with(&mut st, &[0.1], hnan.as_ref(), r.as_ref()),
        Err(KalmanError::NonFinite { what: "H", .. })
    ));
    assert!(matches!(kf.predict(&mut st, &Prediction::new(f64::NAN)), Err(KalmanError::InvalidParameter { .. })));
    assert!(matches!(kf.predict(&mut st, &Prediction::new(-1.0)), Err(KalmanError::InvalidParameter { .. })));
    assert!(st.add_ambiguity(AmbiguityKey(5), f64::NAN, 1.0).is_err());
    assert!(st.add_ambiguity(AmbiguityKey(5), 0.0, 0.0).is_err());
    assert_eq!(st, before);
    // Measurement capacity.
    let mut m = kf.measurement_model();
    m.begin(st.dim()).unwrap();
    for _ in 0..4 {
        m.push_row(0.0).unwrap();
    }
    assert!(matches!(m.push_row(0.0), Err(KalmanError::CapacityExceeded { .. })));
    assert!(matches!(m.begin(99), Err(KalmanError::CapacityExceeded { .. })));
    // Hold without a fix.
    assert!(matches!(kf.hold(&mut st), Err(KalmanError::NoFixToHold)));
    // Config.
    let mut cfg = FilterConfig::new(Dynamics::Static);
    cfg.lom_significance = 1.5;
    assert!(KalmanFilter::new(cfg).is_err());
}

#[test]
fn fix_and_hold_constrains_the_dd_ambiguities() {
    let (mut kf, mut st, sc, _) = run(Dynamics::Static, &[L1_M], 120, 7);
    assert!(kf.last_fix().is_fixed());
    let pairs = sc.pairs();
    kf.hold(&mut st).unwrap();
    // After holding, the float DD ambiguities are the integers within a few σ of the hold variance, and
    // their variance is at most the hold variance.
    let fix = kf.resolve(&st, &pairs).unwrap();
    assert!(fix.is_fixed());
    let truth = sc.true_dd();
    for (i, (&a, &z)) in fix.float_ambiguities_cycles().iter().zip(&truth).enumerate() {
        assert!((a - z).abs() < 0.05, "DD {i}: {a} vs {z}");
        assert!(fix.float_covariance()[(i, i)] <= 0.001 + 1e-12);
    }
    // And the float position is as good as the fixed one.
    let e = err3(st.position_m(), sc.truth_m);
    assert!((e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() < 0.01);
}

#[test]
fn partial_fixing_drops_a_bad_ambiguity() {
    // A short static run where one satellite's SD ambiguity was just reset (slip): full-set fixing fails the
    // ratio test, dropping the largest-variance DD lets the rest fix to the true integers.
    let (mut kf, mut st, mut sc, _) = run(Dynamics::Static, &[L1_M], 120, 7);
    st.reset_ambiguity(key(3, 0), sc.n_sd[0][3] + 0.5, 4.0).unwrap();
    let pairs = sc.pairs();
    let full = kf.resolve(&st, &pairs).unwrap();
    assert_eq!(full.status, FixStatus::RatioRejected, "ratio {}", full.ratio);
    let mut cfg = kf.config().clone();
    cfg.ambiguity.partial = PartialFixing::DropLargestVariance;
    let mut kf2 = KalmanFilter::new(cfg).unwrap();
    let fix = kf2.resolve(&st, &pairs).unwrap();
    assert_eq!(fix.status, FixStatus::Fixed);
    assert_eq!(fix.ambiguities().len(), pairs.len() - 1);
    assert!(fix.ambiguities().iter().all(|p| p.satellite != key(3, 0)));
    let truth = sc.true_dd();
    for (p, z) in fix.ambiguities().iter().zip(fix.fixed_ambiguities_cycles()) {
        let i = pairs.iter().position(|q| q == p).unwrap();
        assert_eq!(*z, truth[i]);
    }
    let _ = &mut sc;
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// After any sequence of well-posed updates the covariance stays symmetric positive definite.
    #[test]
    fn covariance_stays_spd(seed in any::<u64>(), steps in 1usize..12) {
        let mut rng = common::Rng::new(seed);
        let mut kf = filter(Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: [0.1, 0.1, 0.1] }, 4, 1);
        let mut st = kf.initial_state([0.0; 3], 100.0).unwrap();
        for k in 0..4 {
            st.add_ambiguity(AmbiguityKey(k), 0.0, 1e4).unwrap();
        }
        let mut m = kf.measurement_model();
        for _ in 0..steps {
            kf.predict(&mut st, &Prediction::new(rng.uniform())).unwrap();
            let n = st.dim();
            m.begin(n).unwrap();
            let rows = 1 + (rng.uniform() * 7.0) as usize;
            for i in 0..rows {
                m.push_row(rng.normal()).unwrap();
                for j in 0..n {
                    if rng.uniform() < 0.5 {
                        m.set_h(i, j, rng.normal()).unwrap();
                    }
                }
            }
            // R = A Aᵀ + εI with tiny ε: near-singular but SPD (precise phase-like measurements).
            let a: Vec<f64> = (0..rows * rows).map(|_| rng.normal()).collect();
            for i in 0..rows {
                for j in 0..=i {
                    let mut v: f64 = (0..rows).map(|k| a[i * rows + k] * a[j * rows + k]).sum::<f64>() * 1e-4;
                    if i == j { v += 1e-8; }
                    m.set_r(i, j, v).unwrap();
                }
            }
            kf.update(&mut st, &m).unwrap();
        }
        let p = st.covariance().to_owned();
        let n = p.nrows();
        for i in 0..n {
            for j in 0..n {
                prop_assert_eq!(p[(i, j)], p[(j, i)]);
            }
        }
        // Positive definite: Cholesky succeeds with positive pivots.
        let llt = p.as_ref().llt(rtkwave_kalman::faer::Side::Lower);
        prop_assert!(llt.is_ok(), "P not SPD");
    }
}
