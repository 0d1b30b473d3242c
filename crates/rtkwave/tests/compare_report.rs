//! `rtkwave compare`: every number of the report is recomputed here from the runs' own per-epoch diagnostics
//! (`--diag csv|jsonl`), from the definitions (RMS, maximum, LOM share, ENU error, baseline length), and from the
//! truth; nothing is copied from a run.
//!
//! Data: the committed simulation `testdata/sim/s1` (always), the shared UPC pair (skipped with a message when
//! absent), and the UPC pair with a known multipath injected into the rover's observations in memory.

mod common;

use common::*;
use rtkwave::compare_cmd::{self, CompareArgs};
use rtkwave::progress::Progress;
use rtkwave::solve_cmd::{load_inputs, MultipathArg, SolveInputs};
use rtkwave_core::{obs::ObsKind, SatId};
use serde_json::Value;
use std::path::Path;
use std::time::Instant;

/// CSV diagnostics carry 6 decimals: each value is within 5e-7 of the engine's, and so are an RMS (1-Lipschitz
/// in the largest deviation) and a maximum.
const CSV_TOL: f64 = 5.000001e-7;
/// JSON lines carry shortest round-trip f64: the only difference is the summation order of ≤ 4000 squares,
/// n·ε·max ≈ 4000 · 2.2e-16 · 3 m ≈ 3e-12 m.
const JSONL_TOL: f64 = 1e-11;

fn run(args: &CompareArgs) -> compare_cmd::CompareRun {
    compare_cmd::run(args, |_| Progress::hidden()).expect("compare runs")
}

fn check_truth_and_baseline(out: &Path, std_d: &[DiagEpoch], wav_d: &[DiagEpoch], truth: [f64; 3], base: [f64; 3]) {
    let cmp = read_json(&out.join("comparison.json"));
    let known = ((truth[0] - base[0]).powi(2) + (truth[1] - base[1]).powi(2) + (truth[2] - base[2]).powi(2)).sqrt();
    for (name, d, k) in [("standard", std_d, 0usize), ("wavelet", wav_d, 1)] {
        let s = &cmp[name];
        let (n, h, v, r3, max) = truth_figures(d, |_| Some(truth));
        let t = &s["truth_errors"];
        assert_eq!(t["epochs"].as_u64().unwrap() as usize, n, "{name}");
        // ENU rotation vs the up-vector projection: both exact to rounding (1e-9 m on cm errors).
        close(t["h_rms_m"].as_f64().unwrap(), h, 1e-9, &format!("{name} h RMS"));
        close(t["v_rms_m"].as_f64().unwrap(), v, 1e-9, &format!("{name} v RMS"));
        close(t["rms_3d_m"].as_f64().unwrap(), r3, 1e-9, &format!("{name} 3D RMS"));
        close(t["max_3d_m"].as_f64().unwrap(), max, 1e-9, &format!("{name} 3D max"));
        // The solve summary (another implementation of the same figure) agrees.
        close(cmp["summaries"][k]["error_3d_rms_m"].as_f64().unwrap(), r3, 1e-9, &format!("{name} summary 3D RMS"));
        let bl = baseline_rms(d, base, |_| known);
        close(s["baseline_length"]["rms_discrepancy_m"].as_f64().unwrap(), bl, 1e-9, &format!("{name} baseline"));
        close(s["baseline_length"]["known_m"].as_f64().unwrap(), known, 1e-9, "known baseline length");
        let ttff = ttff_s(d);
        assert_eq!(s["ttff_s"].as_f64(), ttff, "{name} TTFF");
        assert_eq!(cmp["summaries"][k]["ttff_s"].as_f64(), ttff, "{name} summary TTFF");
        let fixed = d.iter().filter(|e| e.outcome == "fixed").count();
        assert_eq!(s["fixed_epochs"].as_u64().unwrap() as usize, fixed, "{name} fixed epochs");
        check_lom(&cmp, name, d, JSONL_TOL);
        // The solve summary's per-pair figures (the same definition, accumulated by the engine's summary).
        let mine = pair_stats(d);
        let pairs = cmp["summaries"][k]["pairs"].as_array().unwrap();
        assert_eq!(pairs.len(), mine.len(), "{name}: pairs in the summary");
        for p in pairs {
            let key = (
                p["freq"].as_str().unwrap().to_string(),
                p["observable"].as_str().unwrap().to_string(),
                p["pair"].as_str().unwrap().to_string(),
            );
            let m = mine.get(&key).unwrap_or_else(|| panic!("{key:?} not in the diagnostics"));
            assert_eq!(p["epochs"].as_u64().unwrap() as usize, m.0);
            close(p["rms_m"].as_f64().unwrap(), m.1, JSONL_TOL, &format!("{name} summary {key:?} RMS"));
            close(p["max_m"].as_f64().unwrap(), m.2, JSONL_TOL, &format!("{name} summary {key:?} max"));
        }
    }
    let ratio = cmp["verdict"]["truth_3d_rms_ratio"].as_f64().unwrap();
    let (a, b) = (truth_figures(std_d, |_| Some(truth)).3, truth_figures(wav_d, |_| Some(truth)).3);
    close(ratio, b / a, 1e-9, "verdict ratio");
    assert!(cmp["note"].as_str().unwrap().contains("not proof"));
}

#[test]
fn s1_tables_and_lom_are_recomputed_from_the_csv_diagnostics() {
    let dir = workspace().join("testdata/sim/s1");
    if !dir.join("rover.rnx.gz").is_file() {
        eprintln!("testdata/sim/s1 not found at {}; skipping", dir.display());
        return;
    }
    let out = scratch("s1-csv");
    let mut line = sim_line(&dir, &out);
    line.extend(["--diag", "csv", "--plots", "none"].map(String::from));
    let r = run(&compare_args(&line));
    let std_d = parse_csv(&std::fs::read_to_string(out.join("standard.diag.csv")).unwrap());
    let wav_d = parse_csv(&std::fs::read_to_string(out.join("wavelet.diag.csv")).unwrap());
    assert_eq!(std_d.len(), r.standard.epochs.len());
    check_tables_against_diag(&out, &std_d, &wav_d, CSV_TOL);
    let cmp = read_json(&out.join("comparison.json"));
    for (name, d) in [("standard", &std_d), ("wavelet", &wav_d)] {
        let (max, mean, share) = lom_stats(d);
        let l = &cmp[name]["lom"];
        close(l["max"].as_f64().unwrap(), max, CSV_TOL, "LOM max");
        close(l["mean"].as_f64().unwrap(), mean, CSV_TOL, "LOM mean");
        // A 6-decimal rounding may move an epoch across the critical value; none is that close here, or one is.
        close(l["share_above_critical"].as_f64().unwrap(), share, 1.0 / d.len() as f64 + 1e-12, "LOM share");
        assert_eq!(cmp[name]["ttff_s"].as_f64(), ttff_s(d), "{name} TTFF");
    }
    // The WAV diagnostics carry the multipath estimate; Standard's is zero and its residual is not corrected.
    assert!(std_d
        .iter()
        .flat_map(|e| &e.pairs)
        .all(|p| p.multipath_m == 0.0 && p.residual_m == p.corrected_residual_m));
    assert!(wav_d.iter().flat_map(|e| &e.pairs).any(|p| p.multipath_m != 0.0));
    // Markdown tables name every pair of the JSON tables.
    let md = std::fs::read_to_string(out.join("tables.md")).unwrap();
    for (k, _) in table_rows(&read_json(&out.join("tables.json"))) {
        if k.2 != "all" {
            assert!(md.contains(&format!("| {} |", k.2)), "{k:?} missing from tables.md");
        }
    }
    assert!(md.contains("## Table 2: pseudorange (PR) DD residuals, L1") && md.contains("## Table 3: carrier phase"));
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn upc_l1_report_is_recomputed_from_the_jsonl_diagnostics_and_the_truth() {
    let Some(data) = data_dir() else { return };
    let out = scratch("upc-jsonl");
    let mut line = upc_line(&data, &out);
    line.extend(["--freq", "l1", "--diag", "jsonl", "--plots", "both"].map(String::from));
    let t0 = Instant::now();
    let r = run(&compare_args(&line));
    eprintln!("compare UPC L1 with plots (PNG+SVG): {:.2} s", t0.elapsed().as_secs_f64());
    let std_d = parse_jsonl(&std::fs::read_to_string(out.join("standard.diag.jsonl")).unwrap());
    let wav_d = parse_jsonl(&std::fs::read_to_string(out.join("wavelet.diag.jsonl")).unwrap());
    assert_eq!((std_d.len(), wav_d.len()), (3600, 3600));
    check_tables_against_diag(&out, &std_d, &wav_d, JSONL_TOL);
    check_truth_and_baseline(&out, &std_d, &wav_d, UPC2, UPC1);
    // Both .pos files hold one record per solution.
    for (name, d) in [("standard", &std_d), ("wavelet", &wav_d)] {
        let pos = std::fs::read_to_string(out.join(format!("{name}.pos"))).unwrap();
        let records = pos.lines().filter(|l| !l.starts_with('%') && !l.trim().is_empty()).count();
        assert_eq!(records, d.iter().filter(|e| e.has_solution()).count(), "{name}.pos");
    }
    // The figures: PNG signature and size, SVG text, for every figure of an L1 run with truth.
    for stem in [
        "residuals_L1_PR",
        "residuals_L1_CP",
        "observations_L1_PR",
        "observations_L1_CP",
        "lom",
        "enu_error",
        "track",
        "baseline_length",
    ] {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap_or_else(|e| panic!("{stem}.png: {e}"));
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png");
        let (w, h) =
            (u32::from_be_bytes(png[16..20].try_into().unwrap()), u32::from_be_bytes(png[20..24].try_into().unwrap()));
        assert!(w >= 400 && h >= 200, "{stem}.png is {w}x{h}");
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{stem}.svg");
    }
    assert!(r.written.iter().all(|p| p.is_file()));
    std::fs::remove_dir_all(&out).ok();
}

/// Adds a slow sinusoid to the rover's L1 phase (amplitude `phase_m`) and code (`code_m`) of `sat`, period
/// `period_s`: a known multipath (de Souza et al.'s experiment has periods of minutes).
pub fn inject(inputs: &mut SolveInputs, sat: SatId, phase_m: f64, code_m: f64, period_s: f64) -> usize {
    let lambda_l1 = rtkwave_core::constants::GPS_L1_WAVELENGTH_M;
    let t0 = inputs.rover.epochs[0].time;
    let mut n = 0;
    for e in &mut std::sync::Arc::make_mut(&mut inputs.rover).epochs {
        let w = (2.0 * std::f64::consts::PI * e.time.diff_s(t0) / period_s).sin();
        for s in e.sats.iter_mut().filter(|s| s.sat == sat) {
            for (code, v) in s.signals.iter_mut() {
                if code.band() != b'1' {
                    continue;
                }
                match code.kind() {
                    ObsKind::Phase => v.value += phase_m * w / lambda_l1,
                    ObsKind::Code => v.value += code_m * w,
                    _ => continue,
                }
                n += 1;
            }
        }
    }
    n
}

#[test]
fn upc_with_injected_multipath_report_is_recomputed_from_the_diagnostics() {
    let Some(data) = data_dir() else { return };
    let out = scratch("upc-injected");
    let mut line = upc_line(&data, &out);
    line.extend(["--diag", "jsonl", "--plots", "none"].map(String::from));
    let args = compare_args(&line);
    let mut inputs = load_inputs(&args.solve_args(MultipathArg::None)).unwrap();
    let sat: SatId = "G22".parse().unwrap();
    assert!(inject(&mut inputs, sat, 0.015, 0.5, 180.0) > 3000);
    let r = compare_cmd::run_with_inputs(&args, &inputs, &Progress::hidden()).unwrap();
    let std_d = parse_jsonl(&std::fs::read_to_string(out.join("standard.diag.jsonl")).unwrap());
    let wav_d = parse_jsonl(&std::fs::read_to_string(out.join("wavelet.diag.jsonl")).unwrap());
    check_tables_against_diag(&out, &std_d, &wav_d, JSONL_TOL);
    check_truth_and_baseline(&out, &std_d, &wav_d, UPC2, UPC1);
    let tables: Value = read_json(&out.join("tables.json"));
    let pr =
        tables["tables"].as_array().unwrap().iter().find(|t| t["observable"] == "PR" && t["freq"] == "L1").unwrap();
    let rms = |pair: &str| {
        pr["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["pair"] == pair)
            .map(|r| r["standard"]["rms_m"].as_f64().unwrap())
    };
    let g22 = rms("G06-G22").expect("G06-G22 in table 2");
    eprintln!(
        "injected: Standard PR RMS G06-G22 {g22:.3} m; truth 3D RMS Standard {:.2} cm, WAV {:.2} cm",
        100.0 * r.comparison.standard.truth_errors.unwrap().rms_3d_m,
        100.0 * r.comparison.wavelet.truth_errors.unwrap().rms_3d_m
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn matrtklib_l1l2_report_is_recomputed_from_the_jsonl_diagnostics_and_the_truth() {
    let Some(data) = data_dir() else { return };
    let d = data.join("matrtklib-static-2024");
    let out = scratch("mat-jsonl");
    let line: Vec<String> = [
        "--rover",
        &d.join("rover.obs").display().to_string(),
        "--base",
        &d.join("base.obs").display().to_string(),
        "--nav",
        &d.join("base.nav").display().to_string(),
        &format!("--base-pos={}", xyz(MAT_BASE)),
        &format!("--truth={}", xyz(MAT_ROVER)),
        "--freq",
        "l1l2",
        "--diag",
        "jsonl",
        "--plots",
        "svg",
        "--out-dir",
        &out.display().to_string(),
    ]
    .map(String::from)
    .to_vec();
    run(&compare_args(&line));
    let std_d = parse_jsonl(&std::fs::read_to_string(out.join("standard.diag.jsonl")).unwrap());
    let wav_d = parse_jsonl(&std::fs::read_to_string(out.join("wavelet.diag.jsonl")).unwrap());
    assert_eq!(std_d.len(), 301);
    check_tables_against_diag(&out, &std_d, &wav_d, JSONL_TOL);
    check_truth_and_baseline(&out, &std_d, &wav_d, MAT_ROVER, MAT_BASE);
    // Four tables: PR and CP on L1 and L2, Table 2 before Table 3.
    let t = read_json(&out.join("tables.json"));
    let names: Vec<String> = t["tables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| format!("{} {} {}", x["table"], x["freq"].as_str().unwrap(), x["observable"].as_str().unwrap()))
        .collect();
    assert_eq!(names, ["2 L1 PR", "2 L2 PR", "3 L1 CP", "3 L2 CP"]);
    for stem in ["residuals_L2_CP", "observations_L2_PR", "lom", "track"] {
        assert!(out.join(format!("{stem}.svg")).is_file(), "{stem}.svg");
        assert!(!out.join(format!("{stem}.png")).exists(), "--plots svg wrote {stem}.png");
    }
    std::fs::remove_dir_all(&out).ok();
}
