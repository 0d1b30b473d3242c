//! What the truth says about WAV against Standard (issue #5's acceptance criteria), with the documented default
//! options (`rbio3.5`, τ = 64, 4 levels, periodization, level-dependent soft threshold, paper window, series fed
//! with the residuals of the fixed solution):
//!
//! - with no multipath (the simulated S0, the real UPC pair whose multipath is small), WAV's truth error (3D RMS
//!   over every solution) is within 10 % of Standard's: the correction must not invent errors;
//! - with a known slow multipath (injected into the UPC rover's G22 L1 phase and code; the simulated S1 with its
//!   reflector), WAV lowers the truth error.
//!
//! With the paper's literal settings (τ = 16, finest-level hard threshold, float residuals correcting the same
//! epoch) WAV raised the truth error (UPC L1 3.13 → 14.9 cm, S0 8.0 → 37.8 cm): the low-frequency estimate traded
//! off with the float ambiguities. With the defaults the null cases hold (ratios 0.99–1.00) and the injected slow
//! multipath is lowered slightly (3.20 → 3.18 cm). S1: the corrections alone do not lower it (ratio 1.000: they
//! start at the first fix, and S1's error is the float epochs before it); the opt-in wavelet code weighting
//! (`--wav-code-weighting on`, fixes confirmed over 3 epochs) does, 33.11 → 22.7 cm (ratio 0.69), first fix 458 → 353 s.
//! `wav_option_sweep` prints which options help and which do not.

mod common;

use common::*;
use rtkwave::compare_cmd::{self, CompareArgs};
use rtkwave::progress::Progress;
use rtkwave::report::Comparison;
use rtkwave::solve_cmd::{load_inputs, MultipathArg, SolveInputs};
use rtkwave_core::{obs::ObsKind, SatId};
use std::path::{Path, PathBuf};

/// The 10 % of the issue: on multipath-free data WAV may differ from Standard by sampling noise, not more.
const NULL_TOLERANCE: f64 = 0.10;

fn compare(line: Vec<String>, inputs: Option<&SolveInputs>) -> Comparison {
    let args: CompareArgs = compare_args(&line);
    let run = match inputs {
        Some(i) => compare_cmd::run_with_inputs(&args, i, &Progress::hidden()),
        None => compare_cmd::run(&args, |_| Progress::hidden()),
    }
    .expect("compare runs");
    std::fs::remove_dir_all(&args.out_dir).ok();
    run.comparison
}

fn rms3d(c: &Comparison) -> (f64, f64) {
    (c.standard.truth_errors.expect("truth").rms_3d_m, c.wavelet.truth_errors.expect("truth").rms_3d_m)
}

fn report(name: &str, c: &Comparison) -> (f64, f64) {
    let (s, w) = rms3d(c);
    eprintln!(
        "{name}: 3D RMS truth error Standard {:.2} cm ({} fixed), WAV {:.2} cm ({} fixed), ratio {:.3}",
        100.0 * s,
        c.standard.fixed_epochs,
        100.0 * w,
        c.wavelet.fixed_epochs,
        w / s
    );
    (s, w)
}

fn with(mut line: Vec<String>, extra: &[&str]) -> Vec<String> {
    line.extend(extra.iter().map(|s| s.to_string()));
    line.extend(["--plots", "none"].map(String::from));
    line
}

/// Simulates `testdata/scenarios/<name>.toml` into a scratch folder (rtkwave-sim), or takes the committed copy.
fn simulated(name: &str) -> Option<PathBuf> {
    let committed = workspace().join("testdata/sim").join(name);
    if committed.join("rover.rnx.gz").is_file() {
        return Some(committed);
    }
    let scenario = workspace().join(format!("testdata/scenarios/{name}.toml"));
    if !scenario.is_file() {
        eprintln!("scenario {} not found; skipping", scenario.display());
        return None;
    }
    let dir = scratch(&format!("sim-{name}"));
    rtkwave_sim::run_simulate(&scenario, &dir, None).expect("simulation");
    Some(dir)
}

/// The slow multipath of the injected test: 1.5 cm on the L1 phase, 0.5 m on the L1 code, period 180 s.
fn inject(inputs: &mut SolveInputs, sat: SatId, phase_m: f64, code_m: f64, period_s: f64) {
    let lambda_l1 = rtkwave_core::constants::GPS_L1_WAVELENGTH_M;
    let t0 = inputs.rover.epochs[0].time;
    for e in &mut std::sync::Arc::make_mut(&mut inputs.rover).epochs {
        let w = (2.0 * std::f64::consts::PI * e.time.diff_s(t0) / period_s).sin();
        for s in e.sats.iter_mut().filter(|s| s.sat == sat) {
            for (code, v) in s.signals.iter_mut().filter(|(c, _)| c.band() == b'1') {
                match code.kind() {
                    ObsKind::Phase => v.value += phase_m * w / lambda_l1,
                    ObsKind::Code => v.value += code_m * w,
                    _ => {}
                }
            }
        }
    }
}

fn injected_upc(data: &Path, out: &Path) -> (Vec<String>, SolveInputs) {
    let line = upc_line(data, out);
    let args = compare_args(&with(line.clone(), &[]));
    let mut inputs = load_inputs(&args.solve_args(MultipathArg::None)).unwrap();
    inject(&mut inputs, "G22".parse().unwrap(), 0.015, 0.5, 180.0);
    (line, inputs)
}

#[test]
fn null_upc_wav_truth_error_is_within_10_percent_of_standard() {
    let Some(data) = data_dir() else { return };
    let c = compare(with(upc_line(&data, &scratch("null-upc")), &[]), None);
    let (s, w) = report("UPC L1 (no injected multipath)", &c);
    assert!((w - s).abs() <= NULL_TOLERANCE * s, "WAV {w} vs Standard {s}");
}

#[test]
fn null_s0_wav_truth_error_is_within_10_percent_of_standard() {
    let Some(dir) = simulated("s0") else { return };
    let c = compare(with(sim_line(&dir, &scratch("null-s0")), &[]), None);
    let (s, w) = report("S0 (no multipath)", &c);
    assert!((w - s).abs() <= NULL_TOLERANCE * s, "WAV {w} vs Standard {s}");
}

#[test]
fn injected_slow_multipath_wav_lowers_the_truth_error() {
    let Some(data) = data_dir() else { return };
    let out = scratch("inj-upc");
    let (line, inputs) = injected_upc(&data, &out);
    let c = compare(with(line, &[]), Some(&inputs));
    let (s, w) = report("UPC L1 + G22 1.5 cm / 0.5 m / 180 s", &c);
    assert!(w < s, "WAV {w} vs Standard {s}");
}

#[test]
fn s1_wav_lowers_the_truth_error() {
    let Some(dir) = simulated("s1") else { return };
    let c = compare(with(sim_line(&dir, &scratch("s1-truth")), &["--wav-code-weighting", "on"]), None);
    let (s, w) = report("S1 (reflector multipath), WAV with code weighting", &c);
    assert!(w < 0.99 * s, "WAV {w} vs Standard {s}");
    // Issue #6: WAV fixes within 7 minutes (the rover moves at 400 s; Standard's first fix comes after it), and
    // no fixed epoch is wrong.
    let (ts, tw) = (c.summaries[0].ttff_s, c.summaries[1].ttff_s);
    eprintln!("S1 first fix: Standard {ts:?} s, WAV {tw:?} s");
    assert!(tw.is_some_and(|t| t <= 420.0), "WAV first fix {tw:?} s");
    assert_eq!(c.summaries[1].wrong_fixes, Some(0), "WAV wrong fixes");
}

/// Not an assertion: prints WAV against Standard for a grid of options on the null and multipath data sets.
#[test]
#[ignore = "exploration: prints a table (run with --ignored --nocapture)"]
fn wav_option_sweep() {
    let settings: &[&[&str]] = &[
        &[],
        &["--window", "causal"],
        &["--tau", "8"],
        &["--tau", "32"],
        &["--tau", "64"],
        &["--tau", "32", "--window", "causal"],
        &["--tau", "64", "--window", "causal"],
        &["--boundary", "symmetric"],
        &["--boundary", "reflect", "--window", "causal"],
        &["--boundary", "smooth", "--window", "causal"],
        &["--threshold", "universal-soft"],
        &["--fix-and-hold"],
        &["--fix-and-hold", "--window", "causal", "--tau", "32"],
    ];
    let data = data_dir();
    for s in settings {
        let name = if s.is_empty() { "defaults".to_string() } else { s.join(" ") };
        if let Some(d) = &data {
            let c = compare(with(upc_line(d, &scratch("sweep-upc")), s), None);
            report(&format!("[{name}] UPC null"), &c);
            let out = scratch("sweep-inj");
            let (line, inputs) = injected_upc(d, &out);
            let c = compare(with(line, s), Some(&inputs));
            report(&format!("[{name}] UPC + injected"), &c);
        }
        if let Some(dir) = simulated("s0") {
            report(&format!("[{name}] S0"), &compare(with(sim_line(&dir, &scratch("sweep-s0")), s), None));
        }
        if let Some(dir) = simulated("s1") {
            report(&format!("[{name}] S1"), &compare(with(sim_line(&dir, &scratch("sweep-s1")), s), None));
        }
    }
}
