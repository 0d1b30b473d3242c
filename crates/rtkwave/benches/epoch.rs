//! The whole epoch (issue #7): `Engine::process` (rover SPP seed, prediction, double differences, ambiguity
//! bookkeeping, float update, the WAV correction and re-run, LAMBDA and the fixed solution) plus the `.pos`
//! line of the epoch, for the Standard and the WAV strategy, GPS L1 and L1 + L2.
//!
//! Data: the 1 h glab UPC pair (`RTKWAVE_DATA` or `<workspace>/../shared/data`, 3600 epochs, 7–9 satellites)
//! when present, else the committed simulated set `testdata/sim/s1` (L1 only, 8 satellites).
//!
//! Two measurements per case:
//! - criterion (`epoch/<strategy>_<freq>`): the mean epoch over consecutive epochs of the session in steady
//!   state (the engine is rebuilt, outside the timing, when the session ends; the first 30 epochs after a
//!   rebuild are processed untimed);
//! - the per-epoch distribution: every epoch of the session timed on its own, best of 3 sessions per epoch;
//!   median, 90th and 99th percentiles and maximum are printed and written to
//!   `<target>/criterion/epoch/per_epoch.json` for `cargo xtask bench`.
//!
//! For profiling: `RTKWAVE_EPOCH_CASES=wav_l1l2` keeps the cases whose names start so (comma-separated),
//! `RTKWAVE_EPOCH_RUNS=20` times 20 sessions per case instead of 3.

use clap::Parser;
use criterion::{criterion_group, criterion_main, Criterion};
use rtkwave::cli::{Cli, Command};
use rtkwave::engine::{Engine, EpochOutcome};
use rtkwave::pos::{self, PosRecord, Quality};
use rtkwave::solve_cmd::{self, SolveInputs};
use rtkwave_differencing::{match_epochs, EpochMatch};
use rtkwave_orbit::EphemerisStore;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

const UPC1: &str = "4789013.0077,176610.1555,4195034.8091";
/// Epochs processed untimed after an engine (re)build.
const WARM_UP_EPOCHS: usize = 30;

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// (data set name, command-line arguments) for `freq`, or None when only S1 is there and `freq` is L1+L2.
fn data_args(freq: &str) -> Option<(&'static str, Vec<String>)> {
    let data = std::env::var("RTKWAVE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| workspace_root().join("../shared/data"))
        .join("glab-upc1-upc2-2010");
    let s = |p: PathBuf| p.to_string_lossy().into_owned();
    if data.is_dir() {
        let a = ["--rover", &s(data.join("UPC20770.11o.gz")), "--base", &s(data.join("UPC10770.11o.gz"))]
            .into_iter()
            .chain(["--nav", &s(data.join("brdc0770.11n")), "--base-pos", UPC1, "--freq", freq])
            .map(String::from)
            .collect();
        return Some(("upc", a));
    }
    if freq != "l1" {
        eprintln!("shared data not found at {}; testdata/sim/s1 is L1 only: no {freq} case", data.display());
        return None;
    }
    let s1 = workspace_root().join("testdata/sim/s1");
    let a = ["--rover", &s(s1.join("rover.rnx.gz")), "--base", &s(s1.join("base.rnx.gz"))]
        .into_iter()
        .chain(["--nav", &s(s1.join("nav.rnx")), "--base-pos-header", "--freq", freq])
        .map(String::from)
        .collect();
    Some(("s1", a))
}

/// One benchmark case: the inputs, the matched epochs and the configuration.
struct Case {
    name: String,
    inputs: SolveInputs,
    matches: Vec<EpochMatch>,
    cfg: rtkwave::config::Config,
}

impl Case {
    fn load(freq: &str, multipath: &str) -> Option<Case> {
        let (set, mut a) = data_args(freq)?;
        a.extend(["--multipath", multipath, "--out", "unused.pos"].map(String::from));
        let cli = Cli::try_parse_from(["rtkwave", "solve"].into_iter().map(String::from).chain(a)).ok()?;
        let Command::Solve(args) = cli.command else { return None };
        let cfg = args.config().ok()?;
        let inputs = solve_cmd::load_inputs(&args).ok()?;
        let base: Vec<_> = inputs.base.epochs.iter().map(|e| e.time).collect();
        let rover: Vec<_> = inputs.rover.epochs.iter().map(|e| e.time).collect();
        let mut matches = Vec::new();
        match_epochs(&base, &rover, 0.5, &mut matches);
        let strategy = if multipath == "none" { "standard" } else { "wav" };
        Some(Case { name: format!("{strategy}_{freq}_{set}"), inputs, matches, cfg })
    }

    fn engine(&self) -> Engine {
        let store = EphemerisStore::new(self.inputs.nav.ephemerides.clone());
        Engine::new(self.cfg.clone(), store, self.inputs.nav.klobuchar, self.inputs.base_pos_m).expect("engine")
    }

    /// Processes matched epoch `k` and appends its `.pos` line to `out` (the output part of an epoch), with the
    /// prefetch of epoch k + 1's records that `rtkwave solve`'s loop issues (`ObsEpoch::prefetch`).
    fn epoch(&self, engine: &mut Engine, k: usize, out: &mut String) {
        if let Some(next) = self.matches.get(k + 1) {
            self.inputs.base.epochs[next.base_index].prefetch();
            self.inputs.rover.epochs[next.rover_index].prefetch();
        }
        let m = &self.matches[k];
        let sol = engine.process(&self.inputs.base.epochs[m.base_index], &self.inputs.rover.epochs[m.rover_index]);
        if sol.has_solution() {
            let quality = if sol.outcome == EpochOutcome::Fixed { Quality::Fixed } else { Quality::Float };
            let rec = PosRecord {
                time: sol.time,
                pos_m: sol.pos_m,
                cov_ecef_m2: sol.cov_ecef_m2,
                quality,
                nsat: sol.nsat,
                age_s: m.offset_s.abs(),
                ratio: sol.ratio,
            };
            if out.len() > 1 << 15 {
                out.clear();
            }
            pos::write_record(out, &rec);
        }
    }
}

/// The cases, all four unless `RTKWAVE_EPOCH_CASES` names some (comma-separated prefixes of the case names,
/// e.g. `wav_l1l2`: for profiling one case).
fn cases() -> Vec<Case> {
    let only = std::env::var("RTKWAVE_EPOCH_CASES").unwrap_or_default();
    let wanted = |name: &str| only.is_empty() || only.split(',').any(|p| !p.is_empty() && name.starts_with(p));
    let mut v = Vec::new();
    for freq in ["l1", "l1l2"] {
        for mp in ["none", "wavelet"] {
            let strategy = if mp == "none" { "standard" } else { "wav" };
            if !wanted(&format!("{strategy}_{freq}")) {
                continue;
            }
            match Case::load(freq, mp) {
                Some(c) => v.push(c),
                None => eprintln!("epoch bench: no data for {freq} {mp}; skipped"),
            }
        }
    }
    v
}

fn whole_epoch(c: &mut Criterion, cases: &[Case]) {
    let mut group = c.benchmark_group("epoch");
    for case in cases {
        let n = case.matches.len();
        let mut engine = case.engine();
        let mut out = String::with_capacity(1 << 16);
        let mut k = 0;
        group.bench_function(&case.name, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut start = Instant::now();
                for _ in 0..iters {
                    if k == n {
                        // The session ended: rebuild and warm up outside the timing.
                        total += start.elapsed();
                        engine = case.engine();
                        for j in 0..WARM_UP_EPOCHS.min(n) {
                            case.epoch(&mut engine, j, &mut out);
                        }
                        k = WARM_UP_EPOCHS.min(n);
                        start = Instant::now();
                    }
                    case.epoch(&mut engine, k, &mut out);
                    k += 1;
                }
                total += start.elapsed();
                black_box(out.len());
                total
            })
        });
    }
    group.finish();
}

/// Every epoch timed alone, best of `runs` sessions; returns the sorted per-epoch times, µs.
fn per_epoch_us(case: &Case, runs: usize) -> Vec<f64> {
    let n = case.matches.len();
    let mut best = vec![f64::INFINITY; n];
    let mut out = String::with_capacity(1 << 16);
    for _ in 0..runs {
        let mut engine = case.engine();
        for (k, b) in best.iter_mut().enumerate() {
            let t0 = Instant::now();
            case.epoch(&mut engine, k, &mut out);
            *b = b.min(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    best.sort_by(f64::total_cmp);
    best
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| workspace_root().join("target"))
}

fn distribution(cases: &[Case]) {
    let mut rows = Vec::new();
    // `RTKWAVE_EPOCH_RUNS`: sessions per case (default 3; more for profiling).
    let runs = std::env::var("RTKWAVE_EPOCH_RUNS").ok().and_then(|v| v.parse().ok()).unwrap_or(3usize).max(1);
    for case in cases {
        let t = per_epoch_us(case, runs);
        let row = serde_json::json!({
            "case": case.name,
            "epochs": t.len(),
            "median_us": quantile(&t, 0.5),
            "p90_us": quantile(&t, 0.9),
            "p99_us": quantile(&t, 0.99),
            "max_us": t[t.len() - 1],
            "mean_us": t.iter().sum::<f64>() / t.len() as f64,
        });
        println!(
            "epoch/{}: per-epoch median {:.1} µs, p90 {:.1} µs, p99 {:.1} µs, max {:.1} µs over {} epochs",
            case.name,
            row["median_us"].as_f64().unwrap_or(0.0),
            row["p90_us"].as_f64().unwrap_or(0.0),
            row["p99_us"].as_f64().unwrap_or(0.0),
            row["max_us"].as_f64().unwrap_or(0.0),
            t.len()
        );
        rows.push(row);
    }
    let dir = target_dir().join("criterion/epoch");
    if std::fs::create_dir_all(&dir).is_ok() {
        let text = serde_json::to_string_pretty(&rows).unwrap_or_default();
        if let Err(e) = std::fs::write(dir.join("per_epoch.json"), text) {
            eprintln!("cannot write {}: {e}", dir.join("per_epoch.json").display());
        }
    }
}

fn benches(c: &mut Criterion) {
    let cases = cases();
    whole_epoch(c, &cases);
    // `cargo bench -- <filter>` runs the criterion part only for the matching names; the distribution is
    // skipped in `--test` mode (cargo test --benches) to keep that quick.
    if !std::env::args().any(|a| a == "--test") {
        distribution(&cases);
    }
}

criterion_group!(epoch, benches);
criterion_main!(epoch);
