//! Criterion benchmarks: KF update latency (9 satellites, L1 and L1+L2 code + phase DDs), LAMBDA for
//! n = 8, 16, 24 ambiguities and a full resolve of 16 DD ambiguities. The problems (deterministic, no RNG)
//! live in `benches/problems.rs`, shared with `examples/profile.rs` for instruction counts.
//!
//! `engine_l1l2`: one real epoch of the engine (UPC L1+L2 WAV, `benches/engine_epoch.rs`: n = 17, m = 24,
//! R in 4 blocks of 6, q = 12, buffers 99 states / 192 rows): `kf_update/engine_l1l2_fill` restores the
//! predicted state and fills the model, `kf_update/engine_l1l2` does that and the update (the update alone
//! is the difference), `resolve/engine_l1l2` resolves its 12 DD ambiguities on the updated state (the
//! engine's eager outputs: x̌ and the position block of P̌) and `lambda/engine_l1l2` is its LAMBDA alone.

#[path = "problems.rs"]
mod problems;

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use problems::{lambda_problem, resolve_problem, EngineProblem, UpdateProblem, L1_M, L2_M};
use rtkwave_kalman::Lambda;

fn bench_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("kf_update");
    for (name, freqs) in [("9sat_L1", vec![L1_M]), ("9sat_L1L2", vec![L1_M, L2_M])] {
        let mut p = UpdateProblem::new(&freqs);
        group.bench_function(BenchmarkId::from_parameter(name), |b| b.iter(|| black_box(p.run())));
    }
    let mut e = EngineProblem::new();
    group.bench_function("engine_l1l2_fill", |b| {
        b.iter(|| {
            e.fill();
            black_box(e.meas.rows())
        })
    });
    group.bench_function("engine_l1l2", |b| b.iter(|| black_box(e.update())));
    group.finish();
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
    let mut e = EngineProblem::new();
    e.update();
    let fix = e.kf.resolve(&e.st, &e.pairs).unwrap();
    let (a, q) = (fix.float_ambiguities_cycles().to_vec(), fix.float_covariance().to_owned());
    let mut lam = Lambda::with_capacity(96, 100_000);
    group.bench_function("engine_l1l2", |b| b.iter(|| black_box(lam.solve(black_box(&a), q.as_ref()).unwrap().ratio)));
    group.finish();
}

fn bench_resolve(c: &mut Criterion) {
    let mut group = c.benchmark_group("resolve");
    let (mut kf, st, pairs) = resolve_problem();
    group.bench_function("16dd_L1L2", |b| b.iter(|| black_box(kf.resolve(&st, &pairs).unwrap().ratio)));
    let mut e = EngineProblem::new();
    e.update();
    group.bench_function("engine_l1l2", |b| b.iter(|| black_box(e.resolve())));
    group.finish();
}

criterion_group!(benches, bench_update, bench_lambda, bench_resolve);
criterion_main!(benches);
