//! Simulation-vs-truth cases of `cargo xtask validate` (issue #6 bars), through `rtkwave simulate` and
//! `rtkwave solve`.
//!
//! Per seed: S0 (no multipath) and S1 (paper-comparable multipath) are simulated, then solved with the Standard
//! and the WAV strategy. Bars: S0, WAV's 3D truth error RMS within 10 % of Standard's (median over seeds); S1,
//! WAV's baseline-length RMS error at most a third of Standard's (median) and WAV fixed within 7 minutes (every
//! seed); no wrong fix in any run. S1 is also solved with the opt-in code weighting (`--wav-code-weighting on`),
//! with the same bars in rows of its own.

use crate::validate::{json_get, push, summary_of, Bar, Check};
use crate::workspace_root;
use serde_json::Value;
use std::path::Path;

/// Pooled DD residual RMS over the pairs of one observable in a summary's `pairs` (epoch-weighted), with the
/// smallest and largest per-pair RMS, m.
fn residual_levels(summary: &Value, observable: &str) -> Option<(f64, f64, f64)> {
    let pairs = summary.get("pairs")?.as_array()?;
    let (mut sum2, mut n, mut lo, mut hi) = (0.0, 0.0, f64::INFINITY, 0.0f64);
    for p in pairs.iter().filter(|p| p.get("observable").and_then(Value::as_str) == Some(observable)) {
        let (Some(rms), Some(epochs)) =
            (p.get("rms_m").and_then(Value::as_f64), p.get("epochs").and_then(Value::as_f64))
        else {
            continue;
        };
        sum2 += rms * rms * epochs;
        n += epochs;
        lo = lo.min(rms);
        hi = hi.max(rms);
    }
    (n > 0.0).then(|| ((sum2 / n).sqrt(), lo, hi))
}

/// One line of the S1 calibration note: Standard's residual levels (the paper's Tables 2–3 "standard" columns
/// are what the scenario is calibrated against) and the residual-RMS factor Standard/WAV.
fn calibration_note(seed: u64, standard: &Value, wavelet: &Value) -> String {
    let mut line = format!("S1 seed {seed}:");
    for (obs, unit, scale) in [("PR", "m", 1.0), ("CP", "mm", 1000.0)] {
        if let (Some((s, lo, hi)), Some((w, _, _))) = (residual_levels(standard, obs), residual_levels(wavelet, obs)) {
            line.push_str(&format!(
                " Standard {obs} residual RMS {:.3} {unit} (pairs {:.3}–{:.3}), Standard/WAV {:.2};",
                s * scale,
                lo * scale,
                hi * scale,
                s / w
            ));
        }
    }
    let f = |v: &Value, k: &str| json_get(v, k).map_or("-".to_string(), |x| format!("{x:.3}"));
    line.push_str(&format!(
        " first fix {} / {} s, baseline-length RMS {} / {} m, 3D RMS {} / {} m (Standard / WAV)",
        f(standard, "ttff_s"),
        f(wavelet, "ttff_s"),
        f(standard, "baseline_length_rms_error_m"),
        f(wavelet, "baseline_length_rms_error_m"),
        f(standard, "error_3d_rms_m"),
        f(wavelet, "error_3d_rms_m")
    ));
    line
}

fn base_position(sim_dir: &Path) -> Result<String, String> {
    let text =
        std::fs::read_to_string(sim_dir.join("simulation.toml")).map_err(|e| format!("{}: {e}", sim_dir.display()))?;
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with("base_ecef_m"))
        .ok_or_else(|| format!("{}: no base_ecef_m in simulation.toml", sim_dir.display()))?;
    let inner = line.split('[').nth(1).and_then(|s| s.split(']').next()).ok_or("malformed base_ecef_m")?;
    Ok(inner.split(',').map(str::trim).collect::<Vec<_>>().join(","))
}

fn find(dir: &Path, stem: &str) -> String {
    let gz = dir.join(format!("{stem}.rnx.gz"));
    if gz.exists() { gz } else { dir.join(format!("{stem}.rnx")) }.to_string_lossy().into_owned()
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[v.len() / 2])
}

/// Runs the simulation cases and appends their checks.
pub fn sim_checks(bin: &Path, out: &Path, seeds: u64, _quick: bool, checks: &mut Vec<Check>, notes: &mut Vec<String>) {
    let scen = workspace_root().join("testdata/scenarios");
    let mut s0_ratio = Vec::new();
    let mut s1_bl_ratio = Vec::new();
    let mut s1_ttff_max: f64 = 0.0;
    let mut wrong = 0.0;
    let mut runs = 0usize;
    let mut failures = Vec::new();
    let mut calibration = Vec::new();
    let (mut cw_bl_ratio, mut cw_ttff_max, mut cw_wrong, mut cw_runs) = (Vec::new(), 0.0f64, 0.0, 0usize);
    for seed in 1..=seeds {
        for name in ["s0", "s1"] {
            let dir = out.join(format!("{name}-seed{seed}"));
            let sim_args: Vec<String> = vec![
                "simulate".into(),
                "--scenario".into(),
                scen.join(format!("{name}.toml")).to_string_lossy().into_owned(),
                "--out".into(),
                dir.to_string_lossy().into_owned(),
                "--seed".into(),
                seed.to_string(),
            ];
            let st = std::process::Command::new(bin).args(&sim_args).output();
            if !matches!(&st, Ok(o) if o.status.success()) {
                failures.push(format!("{name} seed {seed}: simulate failed"));
                continue;
            }
            let base = match base_position(&dir) {
                Ok(b) => b,
                Err(e) => {
                    failures.push(e);
                    continue;
                }
            };
            let mut res = Vec::new();
            let strategies: &[&str] =
                if name == "s1" { &["none", "wavelet", "wavelet-cw"] } else { &["none", "wavelet"] };
            for &strategy in strategies {
                let (mp, extra): (&str, &[&str]) = match strategy {
                    "wavelet-cw" => ("wavelet", &["--wav-code-weighting", "on"]),
                    other => (other, &[]),
                };
                let summary = dir.join(format!("{strategy}.json"));
                let args: Vec<String> = [
                    "solve",
                    "--rover",
                    &find(&dir, "rover"),
                    "--base",
                    &find(&dir, "base"),
                    "--nav",
                    &dir.join("nav.rnx").to_string_lossy(),
                    "--base-pos",
                    &base,
                    "--truth-csv",
                    &dir.join("truth.csv").to_string_lossy(),
                    "--freq",
                    "l1",
                    "--multipath",
                    mp,
                    "--out",
                    &dir.join(format!("{strategy}.pos")).to_string_lossy(),
                    "--summary",
                    &summary.to_string_lossy(),
                ]
                .iter()
                .chain(extra.iter())
                .map(|s| s.to_string())
                .collect();
                match summary_of(bin, &args, &summary) {
                    Ok(v) => res.push(v),
                    Err(e) => failures.push(format!("{name} seed {seed} {strategy}: {e}")),
                }
            }
            if res.len() != strategies.len() {
                continue;
            }
            runs += 2;
            wrong += json_get(&res[0], "wrong_fixes").unwrap_or(f64::NAN)
                + json_get(&res[1], "wrong_fixes").unwrap_or(f64::NAN);
            if let Some(cw) = res.get(2) {
                cw_runs += 1;
                cw_wrong += json_get(cw, "wrong_fixes").unwrap_or(f64::NAN);
                if let (Some(a), Some(b)) =
                    (json_get(&res[0], "baseline_length_rms_error_m"), json_get(cw, "baseline_length_rms_error_m"))
                {
                    cw_bl_ratio.push(b / a);
                }
                cw_ttff_max = cw_ttff_max.max(json_get(cw, "ttff_s").unwrap_or(f64::INFINITY));
                calibration.push(format!(
                    "S1 seed {seed} with --wav-code-weighting on: {}",
                    calibration_note(seed, &res[0], cw)
                ));
            }
            if name == "s0" {
                if let (Some(a), Some(b)) = (json_get(&res[0], "error_3d_rms_m"), json_get(&res[1], "error_3d_rms_m")) {
                    s0_ratio.push(b / a);
                }
            } else {
                if let (Some(a), Some(b)) =
                    (json_get(&res[0], "baseline_length_rms_error_m"), json_get(&res[1], "baseline_length_rms_error_m"))
                {
                    s1_bl_ratio.push(b / a);
                }
                s1_ttff_max = s1_ttff_max.max(json_get(&res[1], "ttff_s").unwrap_or(f64::INFINITY));
                calibration.push(calibration_note(seed, &res[0], &res[1]));
            }
        }
    }
    push(
        checks,
        "S0 (no multipath)",
        "WAV / Standard 3D truth error RMS (median)",
        median(s0_ratio),
        Bar::AtMost(1.10),
    );
    push(
        checks,
        "S1 (paper-comparable)",
        "WAV / Standard baseline-length RMS error (median)",
        median(s1_bl_ratio),
        Bar::AtMost(1.0 / 3.0),
    );
    push(
        checks,
        "S1 (paper-comparable)",
        "WAV time to first fix, worst seed (s)",
        (runs > 0).then_some(s1_ttff_max),
        Bar::AtMost(420.0),
    );
    push(checks, "S0+S1", &format!("wrong fixes over {runs} runs"), (runs > 0).then_some(wrong), Bar::AtMost(0.0));
    let cw = "S1, WAV + code weighting (opt-in)";
    push(checks, cw, "WAV / Standard baseline-length RMS error (median)", median(cw_bl_ratio), Bar::AtMost(1.0 / 3.0));
    push(checks, cw, "WAV time to first fix, worst seed (s)", (cw_runs > 0).then_some(cw_ttff_max), Bar::AtMost(420.0));
    push(
        checks,
        cw,
        &format!("wrong fixed epochs over {cw_runs} runs"),
        (cw_runs > 0).then_some(cw_wrong),
        Bar::AtMost(0.0),
    );
    notes.push(format!("simulation: {seeds} seeds x (S0, S1) x (Standard, WAV); outputs in {}", out.display()));
    notes.push(
        "S1 calibration (testdata/scenarios/s1.toml: alpha 0.3, plate 2 m, code sigma 0.25/0.10 m, phase sigma \
         1.8/0.4 mm; the paper's residual-RMS factors Standard/WAV: PR 2.3-3.1, CP 1.8-4.3):"
            .to_string(),
    );
    notes.extend(calibration);
    for f in failures {
        notes.push(format!("simulation failure: {f}"));
    }
}
