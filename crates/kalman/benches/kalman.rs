//! Criterion benchmarks: KF update latency (9 satellites, L1 and L1+L2 code + phase DDs) and LAMBDA for
//! n = 8, 16, 24 ambiguities. Problems are built deterministically (fixed geometry, no RNG).

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use rtkwave_kalman::faer::Mat;
use rtkwave_kalman::{
    AmbiguityKey, DdAmbiguity, DdAmbiguityColumns, Dynamics, FilterConfig, KalmanFilter, Lambda, Prediction,
};

const L1_M: f64 = 0.190_293_672_798_364_9;
const L2_M: f64 = 0.244_210_213_424_568_2;

/// Unit line-of-sight vectors of `k` satellites spread in azimuth and elevation.
fn geometry(k: usize) -> Vec<[f64; 3]> {
    (0..k)
        .map(|i| {
            let az = i as f64 * 2.4;
            let el = 0.25 + 1.2 * ((i * 7 % k) as f64 / k as f64);
            [el.cos() * az.sin(), el.cos() * az.cos(), el.sin()]
        })
        .collect()
}

fn bench_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("kf_update");
    for (name, freqs) in [("9sat_L1", vec![L1_M]), ("9sat_L1L2", vec![L1_M, L2_M])] {
        let sats = 9;
        let los = geometry(sats);
        let mut cfg = FilterConfig::new(Dynamics::Kinematic { position_variance_m2: 900.0 });
        cfg.max_ambiguities = 2 * sats;
        cfg.max_measurements = 4 * sats;
        let mut kf = KalmanFilter::new(cfg).unwrap();
        let mut st = kf.initial_state([0.0; 3], 100.0).unwrap();
        for f in 0..freqs.len() {
            for s in 0..sats {
                st.add_ambiguity(AmbiguityKey((s * 4 + f) as u32), 0.0, 900.0).unwrap();
            }
        }
        let mut meas = kf.measurement_model();
        let base = st.clone();
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                st.clone_from(&base);
                kf.predict(&mut st, &Prediction::new(1.0)).unwrap();
                meas.begin(st.dim()).unwrap();
                for (f, &lam) in freqs.iter().enumerate() {
                    let ref_idx = st.ambiguity_index(AmbiguityKey(f as u32)).unwrap();
                    let first = meas.rows();
                    for s in 1..sats {
                        let si = st.ambiguity_index(AmbiguityKey((s * 4 + f) as u32)).unwrap();
                        meas.push_double_difference(0.01, los[s], los[0], None).unwrap();
                        meas.push_double_difference(
                            0.002,
                            los[s],
                            los[0],
                            Some(DdAmbiguityColumns {
                                satellite_index: si,
                                reference_index: ref_idx,
                                wavelength_m: lam,
                            }),
                        )
                        .unwrap();
                    }
                    // R = D Q_SD Dᵀ: code 0.3 m and phase 3 mm SD sigmas, correlated through the reference.
                    let rows = meas.rows() - first;
                    for i in 0..rows {
                        for j in 0..rows {
                            if i % 2 != j % 2 {
                                continue;
                            }
                            let sd = if i % 2 == 0 { 2.0 * 0.09 } else { 2.0 * 9e-6 };
                            meas.set_r(first + i, first + j, if i == j { 2.0 * sd } else { sd }).unwrap();
                        }
                    }
                }
                black_box(kf.update(&mut st, &meas).unwrap().lom)
            })
        });
    }
    group.finish();
}

/// A deterministic, strongly correlated SPD ambiguity covariance like a short-baseline float solution after a
/// few epochs: Q = G Gᵀ σ_p² + diag(1e-3 …) cycles², G the DD geometry in cycles per metre, σ_p = 0.1 m.
/// The float vector is consistent with Q: â = a + C ξ (C Cᵀ = Q, ξ deterministic standard normals), so the
/// search effort is the typical one, not that of a model error.
fn lambda_problem(n: usize) -> (Vec<f64>, Mat<f64>) {
    let los = geometry(n + 1);
    let g = Mat::from_fn(n, 3, |i, k| (los[i + 1][k] - los[0][k]) / L1_M);
    let mut q = &g * g.transpose() * 0.01;
    for i in 0..n {
        q[(i, i)] += 1e-3 + 1e-4 * i as f64;
    }
    let c = q.as_ref().llt(rtkwave_kalman::faer::Side::Lower).unwrap().L().to_owned();
    let mut seed = 0x2545_F491_4F6C_DD1Du64;
    let mut uniform = move || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((seed >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let xi: Vec<f64> =
        (0..n).map(|_| (-2.0 * uniform().ln()).sqrt() * (2.0 * core::f64::consts::PI * uniform()).cos()).collect();
    let a: Vec<f64> = (0..n)
        .map(|i| (i as f64 * 3.7).sin().mul_add(20.0, 0.0).round() + (0..=i).map(|k| c[(i, k)] * xi[k]).sum::<f64>())
        .collect();
    (a, q)
}

fn bench_lambda(c: &mut Criterion) {
    let mut group = c.benchmark_group("lambda");
    for n in [8usize, 16, 24] {
        let (a, q) = lambda_problem(n);
        let mut lam = Lambda::with_capacity(n, 1_000_000);
        group.bench_function(BenchmarkId::from_parameter(n), |b| {
            b.iter(|| black_box(lam.solve(black_box(&a), q.as_ref()).unwrap().ratio))
        });
    }
    group.finish();
}

fn bench_resolve(c: &mut Criterion) {
    let mut group = c.benchmark_group("resolve");
    // Full resolve on a filter state: 16 DD ambiguities (9 satellites L1+L2 minus two references).
    let sats = 9;
    let mut cfg = FilterConfig::new(Dynamics::Static);
    cfg.max_ambiguities = 2 * sats;
    let mut kf = KalmanFilter::new(cfg).unwrap();
    let mut st = kf.initial_state([0.0; 3], 1e-4).unwrap();
    let (a, q) = lambda_problem(2 * sats);
    for i in 0..2 * sats {
        st.add_ambiguity(AmbiguityKey(i as u32), a[i], q[(i, i)]).unwrap();
    }
    let pairs: Vec<DdAmbiguity> = (1..sats)
        .map(|s| (s, 0))
        .chain((sats + 1..2 * sats).map(|s| (s, sats)))
        .map(|(s, r)| DdAmbiguity {
            satellite: AmbiguityKey(s as u32),
            reference: AmbiguityKey(r as u32),
            priority: 0.0,
        })
        .collect();
    group.bench_function("16dd_L1L2", |b| b.iter(|| black_box(kf.resolve(&st, &pairs).unwrap().ratio)));
    group.finish();
}

criterion_group!(benches, bench_update, bench_lambda, bench_resolve);
criterion_main!(benches);
