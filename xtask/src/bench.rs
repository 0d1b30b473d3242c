//! `cargo xtask bench [--quick] [--skip-criterion] [--runs N] [--batch-repeats N] [--data DIR]`: the performance figures of
//! issue #7, written into docs/PERFORMANCE.md.
//!
//! 1. Criterion benches of every layer, one after the other (the machine has 2 shared cores): rinex-io
//!    `parse`, orbit `orbit`, differencing `differencing`, kalman `kalman`, wavelet `wavelet`, rtkwave `epoch`
//!    (`--quick`: shorter warm-up and measurement). Their medians are read back from
//!    `target/criterion/**/new/estimates.json` (the per-benchmark `benchmark.json` names them); the layer of
//!    each result is remembered in `target/criterion/xtask-layers.json`, so `--skip-criterion` tabulates the
//!    results of an earlier run.
//! 2. Whole-process runs of the release `rtkwave solve` on the 1 h glab UPC pair, GPS L1 and L1+L2, Standard
//!    and WAV (`--runs N` each, default 5): CPU time (user + system) and peak resident memory of the child from
//!    `wait4`'s `rusage`, wall time, and the fix rate from the summary JSON (so a run that did nothing shows).
//! 3. `rtkwave batch` on a manifest of 8 baselines (the UPC pair, L1/L1+L2 × Standard/WAV, twice) with
//!    `RAYON_NUM_THREADS=1` and `=2`, alternately, `--batch-repeats N` times each (default 15, `--quick` 3; a
//!    batch takes 0.3–0.6 s): the wall-time speed-up on two cores (issue bar ≥ 1.8) from the best run of each.
//!    The host's speed swings by up to 40 % within minutes, so a few runs rarely catch both thread counts
//!    undisturbed: with 3 repeats the same binary read 1.49–1.80×. The baselines
//!    name the same three files, which the batch parses once (`rtkwave::parsed_files`); the same batch over a
//!    private copy of the two observation files per baseline (nothing shared, every baseline parses its own) is
//!    measured as well and reported beside it.
//! 4. docs/PERFORMANCE.md: only the blocks between `<!-- bench:begin NAME -->` and `<!-- bench:end NAME -->`
//!    are regenerated (NAME = `summary`, `whole-process`); everything else (each layer author's section, the
//!    hand-written analysis) is kept byte for byte. A missing block is inserted: `summary` after the title
//!    paragraph under a "## summary" heading, `whole-process` at the end under "## whole process".
//!
//! Exit status: success when every run worked; the figures against the targets are reported in the
//! file and on stdout (a performance figure on a shared machine is not a pass/fail test).

use crate::{build_rtkwave, data_dir, flag_value, workspace_root};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// (package, bench target, layer label) in pipeline order.
const LAYERS: &[(&str, &str, &str)] = &[
    ("rtkwave-rinex-io", "parse", "rinex-io"),
    ("rtkwave-orbit", "orbit", "orbit"),
    ("rtkwave-differencing", "differencing", "differencing"),
    ("rtkwave-kalman", "kalman", "kalman"),
    ("rtkwave-wavelet", "wavelet", "wavelet"),
    ("rtkwave", "epoch", "whole epoch"),
];

const UPC1: &str = "4789013.0077,176610.1555,4195034.8091";
const UPC2: &str = "4789031.3284,176583.3954,4195015.1071";
/// Issue #7 targets.
const TARGET_EPOCH_US: f64 = 20.0;
const TARGET_RUN_CPU_S: f64 = 0.16;
const TARGET_SPEEDUP: f64 = 1.8;

/// Runs the command (module docs).
pub fn run(args: &[String]) -> Result<bool, String> {
    let quick = args.iter().any(|a| a == "--quick");
    let skip_criterion = args.iter().any(|a| a == "--skip-criterion");
    let runs: usize = match flag_value(args, "--runs") {
        Some(v) => v.parse().map_err(|_| format!("--runs {v:?} is not a count"))?,
        None if quick => 2,
        None => 5,
    };
    let data = data_dir(flag_value(args, "--data"));
    let root = workspace_root();
    let target = std::env::var("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|_| root.join("target"));
    let criterion_dir = target.join("criterion");

    let mut ok = true;
    if !skip_criterion {
        ok &= run_criterion(&root, &criterion_dir, quick)?;
    }
    let results = collect_criterion(&criterion_dir)?;
    let per_epoch = read_per_epoch(&criterion_dir);

    let upc = data.join("glab-upc1-upc2-2010");
    let (whole, batch) = if upc.is_dir() {
        let bin = build_rtkwave()?;
        let whole = whole_process(&bin, &upc, runs)?;
        let repeats: usize = match flag_value(args, "--batch-repeats") {
            Some(v) => v.parse().map_err(|_| format!("--batch-repeats {v:?} is not a count"))?,
            None if quick => 3,
            None => 15,
        };
        let batch: Vec<Batch> = [false, true]
            .into_iter()
            .map(|distinct| batch_speedup(&bin, &upc, repeats, distinct))
            .collect::<Result<Vec<_>, _>>()?
            .into_iter()
            .flatten()
            .collect();
        (Some(whole), batch)
    } else {
        println!("shared data not found at {}; no whole-process or batch figures", upc.display());
        (None, Vec::new())
    };

    let summary = summary_block(&results, &per_epoch, whole.as_deref(), &batch);
    let whole_block = whole_process_block(whole.as_deref(), &batch, &per_epoch);
    print!("{summary}\n{whole_block}");
    let doc = root.join("docs/PERFORMANCE.md");
    let text = std::fs::read_to_string(&doc).unwrap_or_else(|_| "# Performance\n".into());
    let text = replace_block(&text, "summary", &summary, "## summary");
    let text = replace_block(&text, "whole-process", &whole_block, "## whole process");
    std::fs::write(&doc, text).map_err(|e| format!("{}: {e}", doc.display()))?;
    println!("wrote {}", doc.display());
    Ok(ok)
}

/// Runs every layer's criterion bench; records the layer of every result directory written.
fn run_criterion(root: &Path, criterion_dir: &Path, quick: bool) -> Result<bool, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let times: &[&str] = if quick {
        &["--warm-up-time", "0.5", "--measurement-time", "1"]
    } else {
        &["--warm-up-time", "1", "--measurement-time", "4"]
    };
    let mut layers = read_layers(criterion_dir);
    let mut ok = true;
    for &(pkg, bench, layer) in LAYERS {
        let started = std::time::SystemTime::now();
        println!("== cargo bench -p {pkg} --bench {bench}");
        let status = Command::new(&cargo)
            .args(["bench", "-p", pkg, "--bench", bench, "--"])
            .args(times)
            .current_dir(root)
            .status()
            .map_err(|e| format!("cannot run cargo bench: {e}"))?;
        if !status.success() {
            eprintln!("xtask bench: cargo bench -p {pkg} --bench {bench} failed");
            ok = false;
        }
        for (id, path) in estimate_files(criterion_dir) {
            let fresh = std::fs::metadata(&path).and_then(|m| m.modified()).map(|t| t >= started).unwrap_or(false);
            if fresh {
                layers.insert(id, layer.to_string());
            }
        }
    }
    let text = serde_json::to_string_pretty(&layers).map_err(|e| e.to_string())?;
    std::fs::write(criterion_dir.join("xtask-layers.json"), text).map_err(|e| e.to_string())?;
    Ok(ok)
}

fn read_layers(criterion_dir: &Path) -> BTreeMap<String, String> {
    std::fs::read_to_string(criterion_dir.join("xtask-layers.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// Every `<dir>/new/estimates.json` under the criterion directory, with the benchmark's full id.
fn estimate_files(criterion_dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let mut stack = vec![criterion_dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if !p.is_dir() {
                continue;
            }
            if p.file_name().is_some_and(|n| n == "new") {
                let est = p.join("estimates.json");
                if est.is_file() {
                    let id = std::fs::read_to_string(p.join("benchmark.json"))
                        .ok()
                        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
                        .and_then(|v| v["full_id"].as_str().map(String::from))
                        .unwrap_or_else(|| d.strip_prefix(criterion_dir).unwrap_or(&d).to_string_lossy().into_owned());
                    out.push((id, est));
                }
            } else if p.file_name().is_some_and(|n| n != "report" && n != "base" && n != "change") {
                stack.push(p);
            }
        }
    }
    out.sort();
    out
}

/// One criterion result.
#[derive(Debug, Clone)]
struct Estimate {
    id: String,
    layer: String,
    median_ns: f64,
    lower_ns: f64,
    upper_ns: f64,
    /// Bytes per iteration when the bench declared a byte throughput.
    bytes: Option<f64>,
}

fn collect_criterion(criterion_dir: &Path) -> Result<Vec<Estimate>, String> {
    let layers = read_layers(criterion_dir);
    let mut out = Vec::new();
    for (id, path) in estimate_files(criterion_dir) {
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let v: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        let m = &v["median"];
        let (Some(median_ns), Some(lower_ns), Some(upper_ns)) = (
            m["point_estimate"].as_f64(),
            m["confidence_interval"]["lower_bound"].as_f64(),
            m["confidence_interval"]["upper_bound"].as_f64(),
        ) else {
            continue;
        };
        let bytes = path
            .parent()
            .and_then(|d| std::fs::read_to_string(d.join("benchmark.json")).ok())
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .and_then(|b| b["throughput"]["Bytes"].as_f64().or_else(|| b["throughput"]["BytesDecimal"].as_f64()));
        let Some(layer) = layers.get(&id).cloned() else {
            // A result directory no bench of this run (or of the run `xtask-layers.json` records) wrote: a
            // benchmark since renamed or removed. Left out of the tables.
            continue;
        };
        out.push(Estimate { id, layer, median_ns, lower_ns, upper_ns, bytes });
    }
    let order = |l: &str| LAYERS.iter().position(|x| x.2 == l).unwrap_or(LAYERS.len());
    out.sort_by(|a, b| order(&a.layer).cmp(&order(&b.layer)).then_with(|| a.id.cmp(&b.id)));
    Ok(out)
}

/// The per-epoch distribution written by the `epoch` bench.
fn read_per_epoch(criterion_dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(criterion_dir.join("epoch/per_epoch.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Vec<Value>>(&t).ok())
        .unwrap_or_default()
}

/// CPU and memory of one finished child process.
#[derive(Debug, Clone, Copy)]
struct Usage {
    cpu_s: f64,
    wall_s: f64,
    max_rss_kib: i64,
    success: bool,
}

/// Runs `cmd` and reads its own resource usage (`wait4`, not the sum over all children).
fn run_measured(cmd: &mut Command) -> Result<Usage, String> {
    let t0 = Instant::now();
    let child = cmd.spawn().map_err(|e| format!("cannot start {cmd:?}: {e}"))?;
    let pid = child.id() as libc::pid_t;
    let mut status: libc::c_int = 0;
    // SAFETY: `rusage` is plain old data that wait4 fills; `pid` is our own child, reaped here exactly once
    // (std's `Child` is dropped without waiting).
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let wall_s = t0.elapsed().as_secs_f64();
    drop(child);
    if r != pid {
        return Err(format!("wait4 failed for {cmd:?}"));
    }
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Ok(Usage {
        cpu_s: tv(ru.ru_utime) + tv(ru.ru_stime),
        wall_s,
        max_rss_kib: ru.ru_maxrss,
        success: libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
    })
}

/// One whole-process case.
#[derive(Debug, Clone)]
struct WholeRun {
    freq: &'static str,
    strategy: &'static str,
    epochs: f64,
    fix_rate: f64,
    cpu_min_s: f64,
    cpu_median_s: f64,
    wall_median_s: f64,
    max_rss_kib: i64,
}

fn solve_args(upc: &Path, freq: &str, multipath: &str, out: &Path, summary: &Path) -> Vec<String> {
    let p = |f: &str| upc.join(f).to_string_lossy().into_owned();
    [
        "solve",
        "--rover",
        &p("UPC20770.11o.gz"),
        "--base",
        &p("UPC10770.11o.gz"),
        "--nav",
        &p("brdc0770.11n"),
        "--base-pos",
        UPC1,
        "--truth",
        UPC2,
        "--freq",
        freq,
        "--multipath",
        multipath,
        "--out",
        &out.to_string_lossy(),
        "--summary",
        &summary.to_string_lossy(),
    ]
    .map(String::from)
    .to_vec()
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn whole_process(bin: &Path, upc: &Path, runs: usize) -> Result<Vec<WholeRun>, String> {
    let dir = std::env::temp_dir().join(format!("rtkwave-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for freq in ["l1", "l1l2"] {
        for (multipath, strategy) in [("none", "Standard"), ("wavelet", "WAV")] {
            let (pos, summary) = (dir.join("run.pos"), dir.join("run.json"));
            let args = solve_args(upc, freq, multipath, &pos, &summary);
            let (mut cpu, mut wall, mut rss) = (Vec::new(), Vec::new(), 0);
            for _ in 0..runs.max(1) {
                let u = run_measured(
                    Command::new(bin)
                        .args(&args)
                        .stdout(std::process::Stdio::null())
                        .stderr(std::process::Stdio::null()),
                )?;
                if !u.success {
                    return Err(format!("rtkwave {} failed", args.join(" ")));
                }
                cpu.push(u.cpu_s);
                wall.push(u.wall_s);
                rss = rss.max(u.max_rss_kib);
            }
            let s: Value = std::fs::read_to_string(&summary)
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .ok_or_else(|| format!("no summary at {}", summary.display()))?;
            let cpu_min_s = cpu.iter().copied().fold(f64::INFINITY, f64::min);
            let run = WholeRun {
                freq: if freq == "l1" { "L1" } else { "L1+L2" },
                strategy,
                epochs: s["epochs"].as_f64().unwrap_or(f64::NAN),
                fix_rate: s["fix_rate"].as_f64().unwrap_or(f64::NAN),
                cpu_min_s,
                cpu_median_s: median(&mut cpu),
                wall_median_s: median(&mut wall),
                max_rss_kib: rss,
            };
            println!(
                "solve {} {}: CPU min {:.3} s median {:.3} s, wall {:.3} s, peak RSS {} KiB, fix rate {:.4}",
                run.freq, run.strategy, run.cpu_min_s, run.cpu_median_s, run.wall_median_s, rss, run.fix_rate
            );
            out.push(run);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(out)
}

/// Batch timing with one and two threads.
#[derive(Debug, Clone)]
struct Batch {
    baselines: usize,
    /// Every baseline names its own copy of the observation files (nothing parsed once for several).
    distinct_files: bool,
    wall_1_s: f64,
    wall_2_s: f64,
    cpu_1_s: f64,
    cpu_2_s: f64,
    load_before: Option<f64>,
    /// Runs of each thread count.
    repeats: usize,
}

fn batch_speedup(bin: &Path, upc: &Path, repeats: usize, distinct_files: bool) -> Result<Option<Batch>, String> {
    let repeats = repeats.max(1);
    let dir = std::env::temp_dir().join(format!("rtkwave-batch-bench-{}-{distinct_files}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let mut manifest = String::from("# cargo xtask bench: 8 baselines of the glab UPC pair\n");
    let mut n = 0;
    for copy in 0..2 {
        for freq in ["l1", "l1l2"] {
            for mp in ["none", "wavelet"] {
                n += 1;
                let (rover, base) = if distinct_files {
                    let own = |f: &str| -> Result<PathBuf, String> {
                        let p = dir.join(format!("{n}-{f}"));
                        std::fs::copy(upc.join(f), &p).map_err(|e| format!("{}: {e}", p.display()))?;
                        Ok(p)
                    };
                    (own("UPC20770.11o.gz")?, own("UPC10770.11o.gz")?)
                } else {
                    (upc.join("UPC20770.11o.gz"), upc.join("UPC10770.11o.gz"))
                };
                let _ = write!(
                    manifest,
                    "\n[[baseline]]\nname = \"upc-{freq}-{mp}-{copy}\"\nrover = {:?}\nbase = {:?}\nnav = {:?}\n\
                     base_pos = [{UPC1}]\ntruth = [{UPC2}]\nfreq = \"{freq}\"\nmultipath = \"{mp}\"\n",
                    rover.to_string_lossy(),
                    base.to_string_lossy(),
                    upc.join("brdc0770.11n").to_string_lossy(),
                );
            }
        }
    }
    let manifest_path = dir.join("batch.toml");
    std::fs::write(&manifest_path, manifest).map_err(|e| e.to_string())?;
    let load_before = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|t| t.split_whitespace().next().and_then(|v| v.parse().ok()));
    let run_once = |threads: &str| -> Result<Usage, String> {
        let u = run_measured(
            Command::new(bin)
                .args(["batch", &manifest_path.to_string_lossy(), "--out-dir", &dir.to_string_lossy()])
                .env("RAYON_NUM_THREADS", threads)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null()),
        )?;
        if !u.success {
            return Err(format!("rtkwave batch {} failed (RAYON_NUM_THREADS={threads})", manifest_path.display()));
        }
        Ok(u)
    };
    // One and two threads alternately, the best of each: other work on the shared machine only ever slows a
    // run down, so the minimum is the figure least disturbed by it.
    let (mut wall_1_s, mut wall_2_s, mut cpu_1_s, mut cpu_2_s) = (f64::INFINITY, f64::INFINITY, 0.0, 0.0);
    for _ in 0..repeats {
        let u1 = run_once("1")?;
        if u1.wall_s < wall_1_s {
            (wall_1_s, cpu_1_s) = (u1.wall_s, u1.cpu_s);
        }
        let u2 = run_once("2")?;
        if u2.wall_s < wall_2_s {
            (wall_2_s, cpu_2_s) = (u2.wall_s, u2.cpu_s);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "batch of {n}{}: 1 thread {wall_1_s:.3} s wall, 2 threads {wall_2_s:.3} s wall: speed-up {:.2}",
        if distinct_files { " (own copies of the files)" } else { "" },
        wall_1_s / wall_2_s
    );
    Ok(Some(Batch { baselines: n, distinct_files, wall_1_s, wall_2_s, cpu_1_s, cpu_2_s, load_before, repeats }))
}

fn fmt_time_ns(ns: f64) -> String {
    if ns >= 1e9 {
        format!("{:.3} s", ns / 1e9)
    } else if ns >= 1e6 {
        format!("{:.2} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.2} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

fn machine_line() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let rustc = Command::new("rustc")
        .arg("--version")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    format!(
        "{cpu}, {cores} cores, load average {} when written; {rustc}; release profile",
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    )
}

fn summary_block(results: &[Estimate], per_epoch: &[Value], whole: Option<&[WholeRun]>, batch: &[Batch]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Generated by `cargo xtask bench` ({}).", machine_line());
    let _ = writeln!(s);
    let _ = writeln!(s, "Issue #7 targets against the figures below:");
    let _ = writeln!(s);
    let _ = writeln!(s, "| target | bar | measured |");
    let _ = writeln!(s, "|---|---|---|");
    for row in per_epoch {
        let case = row["case"].as_str().unwrap_or("?");
        if case.contains("l1l2") {
            let m = row["median_us"].as_f64().unwrap_or(f64::NAN);
            let _ = writeln!(s, "| whole epoch median, {case} | ≤ {TARGET_EPOCH_US} µs | {m:.1} µs |");
        }
    }
    if let Some(w) = whole {
        for r in w.iter().filter(|r| r.freq == "L1+L2") {
            let _ = writeln!(
                s,
                "| whole 1 h UPC run, {} {}, CPU (both files parsed) | ≤ {TARGET_RUN_CPU_S} s | {:.3} s |",
                r.freq, r.strategy, r.cpu_min_s
            );
        }
    }
    for b in batch {
        let _ = writeln!(
            s,
            "| `rtkwave batch` speed-up, 2 threads vs 1{} | ≥ {TARGET_SPEEDUP} | {:.2} |",
            if b.distinct_files { " (own copies of the files per baseline)" } else { "" },
            b.wall_1_s / b.wall_2_s
        );
    }
    let _ =
        writeln!(s, "| heap allocations per steady-state epoch | 0 | 0 (`crates/rtkwave/tests/no_alloc_engine.rs`) |");
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Criterion medians of every layer's bench (95 % interval of the median; MB/s where the bench declares bytes):"
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "| layer | benchmark | median | interval | throughput |");
    let _ = writeln!(s, "|---|---|---|---|---|");
    for e in results {
        let thr = e.bytes.map(|b| format!("{:.0} MB/s", b / e.median_ns * 1e3)).unwrap_or_default();
        let _ = writeln!(
            s,
            "| {} | `{}` | {} | {} – {} | {thr} |",
            e.layer,
            e.id,
            fmt_time_ns(e.median_ns),
            fmt_time_ns(e.lower_ns),
            fmt_time_ns(e.upper_ns)
        );
    }
    s
}

fn whole_process_block(whole: Option<&[WholeRun]>, batch: &[Batch], per_epoch: &[Value]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Generated by `cargo xtask bench` ({}).", machine_line());
    let _ = writeln!(s);
    if !per_epoch.is_empty() {
        let _ = writeln!(
            s,
            "Whole epoch (`crates/rtkwave/benches/epoch.rs`: `Engine::process` + the `.pos` line), every epoch of \
             the session timed alone, best of 3 sessions:"
        );
        let _ = writeln!(s);
        let _ = writeln!(s, "| case | epochs | median | p90 | p99 | max | mean | epochs/s (mean) |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        for r in per_epoch {
            let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
            let _ = writeln!(
                s,
                "| {} | {} | {:.1} µs | {:.1} µs | {:.1} µs | {:.1} µs | {:.1} µs | {:.0} |",
                r["case"].as_str().unwrap_or("?"),
                f("epochs"),
                f("median_us"),
                f("p90_us"),
                f("p99_us"),
                f("max_us"),
                f("mean_us"),
                1e6 / f("mean_us")
            );
        }
        let _ = writeln!(s);
    }
    match whole {
        Some(w) => {
            let _ = writeln!(
                s,
                "`rtkwave solve` on the 1 h glab UPC pair (both observation files parsed from .gz, the navigation \
                 file, summary and .pos written), CPU = user + system of the process (`wait4`):"
            );
            let _ = writeln!(s);
            let _ = writeln!(s, "| signals | strategy | epochs | fix rate | CPU (min) | CPU (median) | wall (median) | CPU per epoch | peak RSS |");
            let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
            for r in w {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.0} | {:.1} % | {:.3} s | {:.3} s | {:.3} s | {:.1} µs | {:.1} MiB |",
                    r.freq,
                    r.strategy,
                    r.epochs,
                    100.0 * r.fix_rate,
                    r.cpu_min_s,
                    r.cpu_median_s,
                    r.wall_median_s,
                    r.cpu_min_s / r.epochs * 1e6,
                    r.max_rss_kib as f64 / 1024.0
                );
            }
            let _ = writeln!(s);
        }
        None => {
            let _ = writeln!(s, "No whole-process figures: the shared data were not found.");
            let _ = writeln!(s);
        }
    }
    for b in batch {
        let _ = writeln!(
            s,
            "`rtkwave batch` of {} baselines (the UPC pair, L1 and L1+L2, Standard and WAV, twice; {}), wall time \
             (best of {} runs each, one and two threads alternately){}:",
            b.baselines,
            if b.distinct_files {
                "each baseline names its own copy of the two observation files, so each parses its own"
            } else {
                "all name the same three files, parsed once by the batch"
            },
            b.repeats,
            b.load_before.map(|l| format!(", load average {l:.2} before the runs")).unwrap_or_default()
        );
        let _ = writeln!(s);
        let _ = writeln!(s, "| threads | wall | CPU | speed-up |");
        let _ = writeln!(s, "|---|---|---|---|");
        let _ = writeln!(s, "| 1 (`RAYON_NUM_THREADS=1`) | {:.3} s | {:.3} s | 1.00 |", b.wall_1_s, b.cpu_1_s);
        let _ = writeln!(
            s,
            "| 2 (`RAYON_NUM_THREADS=2`) | {:.3} s | {:.3} s | {:.2} |",
            b.wall_2_s,
            b.cpu_2_s,
            b.wall_1_s / b.wall_2_s
        );
        let _ = writeln!(s);
    }
    s
}

/// Replaces the text between the block's markers, or inserts the block under `heading` (module docs).
fn replace_block(text: &str, name: &str, body: &str, heading: &str) -> String {
    let begin = format!("<!-- bench:begin {name} -->");
    let end = format!("<!-- bench:end {name} -->");
    let block = format!("{begin}\n{body}{end}");
    if let (Some(b), Some(e)) = (text.find(&begin), text.find(&end)) {
        if b < e {
            return format!("{}{block}{}", &text[..b], &text[e + end.len()..]);
        }
    }
    if let Some(h) = text.find(&format!("\n{heading}\n")) {
        // The heading exists without markers: put the block right under it.
        let at = h + heading.len() + 2;
        return format!("{}\n{block}\n{}", &text[..at], &text[at..]);
    }
    if name == "summary" {
        // After the title paragraph: before the first "## " heading.
        if let Some(h) = text.find("\n## ") {
            return format!("{}{heading}\n\n{block}\n\n{}", &text[..h + 1], &text[h + 1..]);
        }
    }
    format!("{}\n\n{heading}\n\n{block}\n", text.trim_end())
}

#[cfg(test)]
mod tests {
    use super::replace_block;

    #[test]
    fn blocks_are_replaced_or_inserted_and_the_rest_kept() {
        let doc = "# Performance\n\nIntro.\n\n## wavelet\n\nprose\n";
        let once = replace_block(doc, "summary", "table 1\n", "## summary");
        assert!(once.starts_with("# Performance\n\nIntro.\n\n## summary\n\n<!-- bench:begin summary -->\ntable 1\n"));
        assert!(once.ends_with("## wavelet\n\nprose\n"));
        let twice = replace_block(&once, "summary", "table 2\n", "## summary");
        assert_eq!(twice, once.replace("table 1", "table 2"));
        let end = replace_block(&twice, "whole-process", "w\n", "## whole process");
        assert!(end.ends_with(
            "## whole process\n\n<!-- bench:begin whole-process -->\nw\n<!-- bench:end whole-process -->\n"
        ));
        assert!(end.contains("## wavelet\n\nprose\n"));
        // Hand-written text under the heading, before the block, stays.
        let hand = end.replace("## whole process\n\n", "## whole process\n\nmy analysis\n\n");
        let again = replace_block(&hand, "whole-process", "w2\n", "## whole process");
        assert!(again.contains("my analysis\n\n<!-- bench:begin whole-process -->\nw2\n"));
    }
}
