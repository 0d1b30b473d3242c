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

/// What the S1 rows mean (appended to docs/VALIDATION.md).
pub const S1_READING: &str = "## Reading the S1 rows

S1 parks the rover 2 m from a bus for 400 s, moves it 3 m, and parks it for 590 s (L1 only, 1 Hz). The code
multipath of a parked antenna is a bias of up to ≈ 1 m that changes over minutes. In kinematic mode that bias
goes into the float ambiguities, and no epoch-k residual correction can take it out: the residual of a
least-squares fit is orthogonal to the fitted model, so subtracting it moves the solution only through the
filter's prior (measured: the paper's literal step raises the truth error, UPC L1 3.1 → 14.9 cm, S0 8.0 →
37.8 cm). The default WAV corrects only from the first fix on, so on S1 it equals Standard.

The opt-in code weighting (`--wav-code-weighting on`) de-weights the biased codes instead, which brings the first
fix under 7 minutes with no wrong fix (seeds 1–10: 327–353 s against Standard's 392–467 s) and the
baseline-length RMS error to ≈ 0.55 of Standard's. The bar of one third is not reached, and cannot be with an
L1-only kinematic float: even with no multipath at all (S0) the first fix takes 106 s, and allowing a fix with a
single redundant ambiguity (`min_fix_redundancy = 1`, first fix 150 s on every seed, no wrong fix) still leaves
the ratio at 0.42–0.55, because the float epochs before any fix dominate both RMS values. Inflating the weights
100× or 10⁴× more, or changing the noise gate, does not move the first fix: after the codes are de-weighted,
what holds it at ≈ 340 s is the fix validation (from ≈ 150 s the partial fix of 4 ambiguities passes the ratio
test and the success rate, and rule 1 rejects it for lack of redundancy).

Calibration against the paper: with α = 0.3, a 2 m plate, code σ 0.25/0.10 m and phase σ 1.8/0.4 mm
(`testdata/scenarios/s1.toml`), Standard's DD residual RMS is 0.75 m (PR; pairs 0.57–1.08 m) and 2.7–2.9 mm
(CP; pairs 1.7–3.6 mm), the levels METHOD-NOTES §6.5 derives for the paper's factors (DD PR multipath ≈ 1.3×
the DD noise). The residual factor Standard/WAV is ≈ 1.05 here, not the paper's 2.3–3.1 (PR) and 1.8–4.3 (CP),
because the default WAV corrects fixed epochs only; the paper's literal step reaches such factors (UPC L1: PR
÷5.9, CP ÷3.6) while raising the truth error, which is why residual factors are not evidence.
";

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
fn calibration_note(label: &str, standard: &Value, wavelet: &Value) -> String {
    let mut line = format!("{label}:");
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
            let mut cw_note = None;
            if let Some(cw) = res.get(2) {
                cw_runs += 1;
                cw_wrong += json_get(cw, "wrong_fixes").unwrap_or(f64::NAN);
                if let (Some(a), Some(b)) =
                    (json_get(&res[0], "baseline_length_rms_error_m"), json_get(cw, "baseline_length_rms_error_m"))
                {
                    cw_bl_ratio.push(b / a);
                }
                cw_ttff_max = cw_ttff_max.max(json_get(cw, "ttff_s").unwrap_or(f64::INFINITY));
                cw_note = Some(calibration_note(&format!("S1 seed {seed}, --wav-code-weighting on"), &res[0], cw));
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
                calibration.push(calibration_note(&format!("S1 seed {seed}"), &res[0], &res[1]));
                calibration.extend(cw_note.take());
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
