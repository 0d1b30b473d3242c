//! Runs one benchmark workload in a loop, for instruction counts under callgrind / cachegrind:
//!
//! `valgrind --tool=callgrind target/release/examples/profile update_l1l2 1000`
//!
//! Workloads: `update_l1`, `update_l1l2` (and `fill_l1`, `fill_l1l2`: the same without the update), `lambda8`, `lambda16`, `lambda24`, `resolve16`,
//! and the engine epoch (`benches/engine_epoch.rs`): `engine_fill` (rows by `push_dd_row`; `engine_fill_seq`: by `push_row` + `set_h`), `engine_update` (fill + update),
//! `engine_resolve` (update once, then resolves), `engine_lambda` (LAMBDA alone on that epoch's Q_â), `engine_all` (fill + update + resolve).
//!
//! Recorded problems: `dump_lambda` / `dump_lambda_plain` solve, one per iteration in turn, the (â, Q_â) of a
//! file named by `RTKWAVE_LAMBDA_DUMP` (records of little-endian f64: n, â (n), Q_â column-major (n²); e.g.
//! every epoch's last resolve of a real run, written through `Engine::last_fix`), with and without the
//! LᵀDL's pivoting; `dump_compare` compares the two on every record (candidates, norms, ratio, success rate).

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
        "dump_lambda" | "dump_lambda_plain" => {
            let probs = load_dump();
            let mut lam = Lambda::with_capacity(96, 100_000).with_pivoting(which == "dump_lambda");
            let mut k = 0;
            Box::new(move || {
                let (a, q) = &probs[k % probs.len()];
                k += 1;
                lam.solve(black_box(a), q.as_ref()).map_or(0.0, |s| s.ratio)
            })
        }
        "dump_compare" => {
            dump_compare(&load_dump());
            return;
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

/// The recorded problems of `RTKWAVE_LAMBDA_DUMP` (see the module docs).
fn load_dump() -> Vec<(Vec<f64>, rtkwave_kalman::faer::Mat<f64>)> {
    let path = std::env::var("RTKWAVE_LAMBDA_DUMP").expect("RTKWAVE_LAMBDA_DUMP names the recorded problems");
    let bytes = std::fs::read(&path).expect("readable dump");
    let v: Vec<f64> = bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let n = v[i] as usize;
        let a = v[i + 1..i + 1 + n].to_vec();
        let q = rtkwave_kalman::faer::Mat::from_fn(n, n, |r, c| v[i + 1 + n + r + c * n]);
        out.push((a, q));
        i += 1 + n + n * n;
    }
    out
}

/// Pivoted against plain LᵀDL on every recorded problem.
fn dump_compare(probs: &[(Vec<f64>, rtkwave_kalman::faer::Mat<f64>)]) {
    let mut p = Lambda::with_capacity(96, 100_000).with_pivoting(true);
    let mut o = Lambda::with_capacity(96, 100_000).with_pivoting(false);
    let (mut same, mut diff, mut norm_rel, mut ratio_rel, mut ps_abs, mut flips, mut its) =
        (0, 0, 0f64, 0f64, 0f64, 0, [0usize; 2]);
    let mut nsum = 0;
    for (a, q) in probs {
        let (Ok(sp), Ok(so)) = (p.solve(a, q.as_ref()), o.solve(a, q.as_ref())) else {
            println!("solve failed on one of the two");
            continue;
        };
        nsum += a.len();
        if p.best() == o.best() && p.second() == o.second() {
            same += 1;
        } else {
            diff += 1;
            println!("candidates differ: n {} norms {:?} vs {:?}", a.len(), sp.squared_norms, so.squared_norms);
        }
        for k in 0..2 {
            norm_rel =
                norm_rel.max((sp.squared_norms[k] - so.squared_norms[k]).abs() / so.squared_norms[k].max(1e-300));
        }
        ratio_rel = ratio_rel.max((sp.ratio - so.ratio).abs() / so.ratio);
        ps_abs = ps_abs.max((sp.bootstrap_success_rate - so.bootstrap_success_rate).abs());
        if (sp.bootstrap_success_rate < 0.999) != (so.bootstrap_success_rate < 0.999) {
            flips += 1;
            println!(
                "P_s gate (0.999) flips: {} vs {} (n {}, ratio {})",
                sp.bootstrap_success_rate,
                so.bootstrap_success_rate,
                a.len(),
                so.ratio
            );
        }
        its[0] += sp.iterations;
        its[1] += so.iterations;
    }
    println!(
        "{} problems (mean n {:.1}): candidates same {same}, differ {diff}; max rel norm diff {norm_rel:e}, ratio {ratio_rel:e}; max |dP_s| {ps_abs:e}, 0.999-gate flips {flips}; search iterations pivoted {} plain {}",
        probs.len(),
        nsum as f64 / probs.len() as f64,
        its[0],
        its[1]
    );
}
