//! Runs one benchmark workload in a loop, for instruction counts under callgrind / cachegrind:
//!
//! `valgrind --tool=callgrind target/release/examples/profile update_l1l2 1000`
//!
//! Workloads: `update_l1`, `update_l1l2` (and `fill_l1`, `fill_l1l2`: the same without the update), `lambda8`, `lambda16`, `lambda24`, `resolve16`,
//! and the engine epoch (`benches/engine_epoch.rs`): `engine_fill` (rows by `push_dd_row`; `engine_fill_seq`: by `push_row` + `set_h`), `engine_update` (fill + update),
//! `engine_resolve` (update once, then resolves), `engine_lambda` (LAMBDA alone on that epoch's Q_â), `engine_all` (fill + update + resolve).

#[path = "../benches/problems.rs"]
mod problems;

use problems::{lambda_problem, resolve_problem, EngineProblem, UpdateProblem, L1_M, L2_M};
use rtkwave_kalman::Lambda;
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "update_l1l2".into());
    let iters: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let mut acc = 0.0;
    let mut step: Box<dyn FnMut() -> f64> = match which.as_str() {
        "update_l1" | "update_l1l2" | "fill_l1" | "fill_l1l2" => {
            let wl: &[f64] = if which.ends_with("l1") { &[L1_M] } else { &[L1_M, L2_M] };
            let mut p = UpdateProblem::new(wl);
            if which.starts_with("fill") {
                Box::new(move || {
                    p.prepare();
                    p.meas.rows() as f64
                })
            } else {
                Box::new(move || p.run())
            }
        }
        "lambda8" | "lambda16" | "lambda24" => {
            let n: usize = which[6..].parse().unwrap();
            let (a, q) = lambda_problem(n);
            let mut lam = Lambda::with_capacity(n, 1_000_000);
            Box::new(move || lam.solve(black_box(&a), q.as_ref()).unwrap().ratio)
        }
        "resolve16" => {
            let (mut kf, st, pairs) = resolve_problem();
            Box::new(move || kf.resolve(&st, &pairs).unwrap().ratio)
        }
        "engine_fill" | "engine_fill_seq" => {
            let mut e = EngineProblem::new();
            let one_call = which == "engine_fill";
            Box::new(move || {
                e.fill_with(one_call);
                e.meas.rows() as f64
            })
        }
        "engine_update" => {
            let mut e = EngineProblem::new();
            Box::new(move || e.update())
        }
        "engine_resolve" => {
            let mut e = EngineProblem::new();
            e.update();
            Box::new(move || e.resolve())
        }
        "engine_lambda" => {
            let mut e = EngineProblem::new();
            e.update();
            let fix = e.kf.resolve(&e.st, &e.pairs).unwrap();
            let (a, q) = (fix.float_ambiguities_cycles().to_vec(), fix.float_covariance().to_owned());
            let mut lam = Lambda::with_capacity(96, 100_000);
            Box::new(move || lam.solve(black_box(&a), q.as_ref()).unwrap().ratio)
        }
        "engine_all" => {
            let mut e = EngineProblem::new();
            Box::new(move || e.update() + e.resolve())
        }
        "stats" => {
            let mut e = EngineProblem::new();
            e.update();
            let f = e.kf.resolve(&e.st, &e.pairs).unwrap();
            println!(
                "engine: q {} ratio {} status {:?} norms {:?}",
                f.ambiguities().len(),
                f.ratio,
                f.status,
                f.squared_norms
            );
            for n in [8usize, 16, 24] {
                let (a, q) = lambda_problem(n);
                let mut lam = Lambda::with_capacity(n, 1_000_000);
                let s = lam.solve(&a, q.as_ref()).unwrap();
                println!("lambda{n}: {s:?}");
            }
            let (mut kf, st, pairs) = resolve_problem();
            let f = kf.resolve(&st, &pairs).unwrap();
            println!("resolve16: ratio {} status {:?} norms {:?}", f.ratio, f.status, f.squared_norms);
            return;
        }
        other => {
            eprintln!("unknown workload {other}");
            std::process::exit(2);
        }
    };
    // Batches of 200 iterations: the fastest batch is the least disturbed by the other load on the machine.
    let batch = 200;
    let mut best = f64::INFINITY;
    let mut done = 0;
    while done < iters {
        let k = batch.min(iters - done);
        let t0 = std::time::Instant::now();
        for _ in 0..k {
            acc += step();
        }
        best = best.min(t0.elapsed().as_nanos() as f64 / k as f64);
        done += k;
    }
    println!("{which} x{iters}: best batch {:.3} µs/iteration, checksum {acc}", best / 1e3);
}
