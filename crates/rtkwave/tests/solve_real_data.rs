//! `rtkwave solve` on the shared real data (issue #3's bars), and its bad-input behaviour.
//!
//! Data: `RTKWAVE_DATA` or `<workspace>/../shared/data`; each test says so and returns when it is absent.
//! Truth: the PROVENANCE coordinates (UPC: published gAGE coordinates, which carry ~1.5 cm of their own error;
//! MatRTKLIB: the mean of an RTKLIB fixed solution).

use clap::Parser;
use rtkwave::cli::{Cli, Command};
use rtkwave::solve_cmd::{self, SolveArgs};
use rtkwave::solve_summary::SolveSummary;
mod common;

use common::data_dir;

const UPC1: &str = "4789013.0077,176610.1555,4195034.8091";
const UPC2: &str = "4789031.3284,176583.3954,4195015.1071";
const MAT_BASE: &str = "-3817681.1213,3562839.4311,3650159.1593";
const MAT_ROVER: &str = "-3817681.3807,3562839.9785,3650158.3760";

fn args(extra: &[&str]) -> SolveArgs {
    let cli =
        Cli::try_parse_from(std::iter::once("rtkwave").chain(std::iter::once("solve")).chain(extra.iter().copied()))
            .expect("valid command line");
    match cli.command {
        Command::Solve(a) => *a,
        _ => unreachable!(),
    }
}

fn out(name: &str) -> String {
    let d = std::env::temp_dir().join(format!("rtkwave-test-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name).to_string_lossy().into_owned()
}

fn upc(freq: &str, d: &std::path::Path, pos: &str) -> SolveArgs {
    let g = d.join("glab-upc1-upc2-2010");
    args(&[
        "--rover",
        &g.join("UPC20770.11o.gz").to_string_lossy(),
        "--base",
        &g.join("UPC10770.11o.gz").to_string_lossy(),
        "--nav",
        &g.join("brdc0770.11n").to_string_lossy(),
        "--base-pos",
        UPC1,
        "--mode",
        "kinematic",
        "--freq",
        freq,
        "--truth",
        UPC2,
        "--out",
        pos,
    ])
}

fn check_upc(s: &SolveSummary) {
    assert_eq!(s.epochs, 3600, "every matched epoch processed");
    assert!(s.fix_rate >= 0.95, "fix rate {}", s.fix_rate);
    assert_eq!(s.wrong_fixes, Some(0), "no wrong fix");
    let f = &s.fixed;
    // Bars of issue #3: fixed RMS <= 2 cm h and v (the published coordinates carry ~1.5 cm), scatter <= 0.5 / 1 cm.
    assert!(f.error_h_rms_m.unwrap() <= 0.02, "fixed h rms {:?}", f.error_h_rms_m);
    assert!(f.error_v_rms_m.unwrap() <= 0.02, "fixed v rms {:?}", f.error_v_rms_m);
    assert!(f.error_h_std_m.unwrap() <= 0.005, "fixed h std {:?}", f.error_h_std_m);
    assert!(f.error_v_std_m.unwrap() <= 0.01, "fixed v std {:?}", f.error_v_std_m);
    // The estimated baseline agrees with the published 37.946 m to the published coordinates' own error.
    assert!((s.baseline_length_mean_m.unwrap() - 37.946).abs() < 0.03, "{:?}", s.baseline_length_mean_m);
    assert!(s.float.epochs + s.fixed.epochs == s.solutions);
}

#[test]
fn upc_l1_kinematic_meets_the_bars() {
    let Some(d) = data_dir() else { return };
    let pos = out("upc_l1.pos");
    let s = solve_cmd::run(&upc("l1", &d, &pos)).expect("solve runs");
    check_upc(&s);
    // The .pos file: RTKLIB layout, one line per solution, Q = 1 on fixed epochs.
    let text = std::fs::read_to_string(&pos).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| !l.starts_with('%')).collect();
    assert_eq!(lines.len(), s.solutions);
    let q1 = lines.iter().filter(|l| l.split_whitespace().nth(5) == Some("1")).count();
    assert_eq!(q1, s.fixed_epochs);
    assert!(text.contains("% pos mode  : kinematic"));
    // Residual tables exist for code and phase of every pair.
    assert!(s.pairs.iter().any(|p| p.observable == "CP" && p.freq == "L1" && p.rms_m < 0.02));
    assert!(s.pairs.iter().any(|p| p.observable == "PR" && p.rms_m > 0.05 && p.rms_m < 2.0));
}

#[test]
fn upc_l1l2_kinematic_meets_the_bars() {
    let Some(d) = data_dir() else { return };
    let s = solve_cmd::run(&upc("l1l2", &d, &out("upc_l1l2.pos"))).expect("solve runs");
    check_upc(&s);
    assert!(s.pairs.iter().any(|p| p.freq == "L2" && p.observable == "CP"));
}

#[test]
fn matrtklib_l1l2_meets_the_bars() {
    let Some(d) = data_dir() else { return };
    let m = d.join("matrtklib-static-2024");
    let s = solve_cmd::run(&args(&[
        "--rover",
        &m.join("rover.obs").to_string_lossy(),
        "--base",
        &m.join("base.obs").to_string_lossy(),
        "--nav",
        &m.join("base.nav").to_string_lossy(),
        "--base-pos",
        MAT_BASE,
        "--freq",
        "l1l2",
        "--truth",
        MAT_ROVER,
        "--out",
        &out("mat.pos"),
    ]))
    .expect("solve runs");
    assert_eq!(s.epochs, 301);
    assert!(s.fix_rate >= 0.95, "fix rate {}", s.fix_rate);
    assert_eq!(s.wrong_fixes, Some(0));
    assert!(s.fixed.error_h_rms_m.unwrap() <= 0.01, "{:?}", s.fixed.error_h_rms_m);
    assert!(s.fixed.error_v_rms_m.unwrap() <= 0.02, "{:?}", s.fixed.error_v_rms_m);
}

#[test]
fn base_position_llh_and_negative_values_work_as_typed() {
    let Some(d) = data_dir() else { return };
    let m = d.join("matrtklib-static-2024");
    // base_position.txt: 35.134707705 136.977577939 104.853 — the same point as MAT_BASE.
    let a = args(&[
        "--rover",
        &m.join("rover.obs").to_string_lossy(),
        "--base",
        &m.join("base.obs").to_string_lossy(),
        "--nav",
        &m.join("base.nav").to_string_lossy(),
        "--base-pos-llh",
        "35.134707705,136.977577939,104.853",
        "--truth",
        MAT_ROVER,
        "--out",
        &out("mat_llh.pos"),
    ]);
    let p = a.run.base_pos_llh.unwrap();
    assert!((p - rtkwave::cli::parse_ecef(MAT_BASE).unwrap()).norm() < 0.002);
    let s = solve_cmd::run(&a).unwrap();
    assert_eq!(s.wrong_fixes, Some(0));
}

#[test]
fn bad_inputs_give_clear_errors() {
    let Some(d) = data_dir() else { return };
    let g = d.join("glab-upc1-upc2-2010");
    let m = d.join("matrtklib-static-2024");
    let s = |p: &std::path::Path| p.to_string_lossy().into_owned();
    // Base position missing.
    let a = args(&[
        "--rover",
        &s(&g.join("UPC20770.11o.gz")),
        "--base",
        &s(&g.join("UPC10770.11o.gz")),
        "--nav",
        &s(&g.join("brdc0770.11n")),
        "--out",
        &out("x.pos"),
    ]);
    let e = solve_cmd::run(&a).unwrap_err().to_string();
    assert!(e.contains("base position is missing"), "{e}");
    // A base position far from the base's own SPP (the rover's truth of another data set).
    let mut a2 = a.clone();
    a2.run.base_pos = Some(rtkwave::cli::parse_ecef("4789113.0077,176610.1555,4195134.8091").unwrap());
    let e = solve_cmd::run(&a2).unwrap_err().to_string();
    assert!(e.contains("from the base's own single point position"), "{e}");
    // No common epochs: UPC rover against the 2024 base.
    let a3 = args(&[
        "--rover",
        &s(&g.join("UPC20770.11o.gz")),
        "--base",
        &s(&m.join("base.obs")),
        "--nav",
        &s(&g.join("brdc0770.11n")),
        "--base-pos",
        MAT_BASE,
        "--out",
        &out("y.pos"),
    ]);
    let e = solve_cmd::run(&a3).unwrap_err().to_string();
    assert!(e.contains("no common epochs") || e.contains("single point"), "{e}");
    assert!(!std::path::Path::new(&out("y.pos")).exists(), "no output on failure");
}

#[test]
fn epochs_without_enough_satellites_are_counted_and_the_run_goes_on() {
    let Some(d) = data_dir() else { return };
    let a = upc("l1", &d, &out("upc_gaps.pos"));
    let cfg = a.config().unwrap();
    let mut inputs = solve_cmd::load_inputs(&a).unwrap();
    // Epochs 100..110: the rover keeps 3 satellites (no solution possible; after the 11 s outage every
    // ambiguity restarts and the float is biased by code multipath for minutes: the success-rate gate must keep
    // the ratio test from accepting wrong integers); epochs 200..205: the base has
    // satellites the rover does not see (no common satellites).
    // (`make_mut`: the files are shared values; this run's are its own, so no copy is made.)
    for e in &mut std::sync::Arc::make_mut(&mut inputs.rover).epochs[100..110] {
        e.sats.truncate(3);
    }
    let rover_sats: Vec<_> = inputs.rover.epochs[200].sats.iter().map(|s| s.sat).collect();
    for e in &mut std::sync::Arc::make_mut(&mut inputs.base).epochs[200..205] {
        e.sats.retain(|s| !rover_sats.contains(&s.sat));
    }
    let files = [String::from("rover"), String::from("base"), String::from("nav")];
    let r = solve_cmd::run_engine(&inputs, &cfg, files, None, |_, _| {}).unwrap();
    let s = r.summary;
    assert_eq!(s.epochs, 3600);
    assert_eq!(s.skipped.no_spp + s.skipped.no_double_differences, 15, "{:?}", s.skipped);
    assert_eq!(s.solutions, 3600 - 15);
    assert_eq!(s.wrong_fixes, Some(0));
    assert!(s.fix_rate >= 0.95);
}
