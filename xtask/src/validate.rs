//! `cargo xtask validate`: every bar the issues set, checked through the `rtkwave` binary's summary JSON.

use crate::{build_rtkwave, data_dir, flag_value, workspace_root};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A bar a metric must meet.
#[derive(Debug, Clone, Copy)]
pub enum Bar {
    /// value ≤ limit.
    AtMost(f64),
    /// value ≥ limit.
    AtLeast(f64),
}

impl Bar {
    fn passes(self, v: f64) -> bool {
        match self {
            Bar::AtMost(l) => v <= l,
            Bar::AtLeast(l) => v >= l,
        }
    }
    fn text(self) -> String {
        match self {
            Bar::AtMost(l) => format!("<= {l}"),
            Bar::AtLeast(l) => format!(">= {l}"),
        }
    }
}

/// One checked metric.
pub struct Check {
    case: String,
    metric: String,
    value: Option<f64>,
    bar: Bar,
}

impl Check {
    fn pass(&self) -> bool {
        self.value.map(|v| self.bar.passes(v)).unwrap_or(false)
    }
}

/// Looks up a dotted path (`fixed.error_h_rms_m`) in a JSON value as f64 (null → None).
fn get(v: &Value, path: &str) -> Option<f64> {
    let mut cur = v;
    for key in path.split('.') {
        cur = cur.get(key)?;
    }
    cur.as_f64()
}

/// Runs the binary with `args`, then reads the summary JSON it wrote to `summary`.
fn run_summary(bin: &Path, args: &[String], summary: &Path) -> Result<Value, String> {
    let out = Command::new(bin).args(args).output().map_err(|e| format!("cannot run {}: {e}", bin.display()))?;
    if !out.status.success() {
        return Err(format!(
            "rtkwave {} failed: {}",
            args.first().map(String::as_str).unwrap_or(""),
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let text = std::fs::read_to_string(summary).map_err(|e| format!("{}: {e}", summary.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))
}

struct RealCase {
    name: &'static str,
    dir: &'static str,
    rover: &'static str,
    base: &'static str,
    nav: &'static str,
    base_pos: &'static str,
    truth: &'static str,
    freq: &'static str,
    /// (metric path, bar)
    bars: &'static [(&'static str, Bar)],
}

/// The real-data bars of the filter issue (#3).
const UPC_BARS: &[(&str, Bar)] = &[
    ("fix_rate", Bar::AtLeast(0.95)),
    ("fixed.error_h_rms_m", Bar::AtMost(0.02)),
    ("fixed.error_v_rms_m", Bar::AtMost(0.02)),
    ("fixed.error_h_std_m", Bar::AtMost(0.005)),
    ("fixed.error_v_std_m", Bar::AtMost(0.01)),
    ("wrong_fixes", Bar::AtMost(0.0)),
];
const MAT_BARS: &[(&str, Bar)] = &[
    ("fix_rate", Bar::AtLeast(0.95)),
    ("fixed.error_h_rms_m", Bar::AtMost(0.01)),
    ("fixed.error_v_rms_m", Bar::AtMost(0.02)),
    ("wrong_fixes", Bar::AtMost(0.0)),
];

const REAL_CASES: &[RealCase] = &[
    RealCase {
        name: "upc-l1",
        dir: "glab-upc1-upc2-2010",
        rover: "UPC20770.11o.gz",
        base: "UPC10770.11o.gz",
        nav: "brdc0770.11n",
        base_pos: "4789013.0077,176610.1555,4195034.8091",
        truth: "4789031.3284,176583.3954,4195015.1071",
        freq: "l1",
        bars: UPC_BARS,
    },
    RealCase {
        name: "upc-l1l2",
        dir: "glab-upc1-upc2-2010",
        rover: "UPC20770.11o.gz",
        base: "UPC10770.11o.gz",
        nav: "brdc0770.11n",
        base_pos: "4789013.0077,176610.1555,4195034.8091",
        truth: "4789031.3284,176583.3954,4195015.1071",
        freq: "l1l2",
        bars: UPC_BARS,
    },
    RealCase {
        name: "matrtklib-l1l2",
        dir: "matrtklib-static-2024",
        rover: "rover.obs",
        base: "base.obs",
        nav: "base.nav",
        base_pos: "-3817681.1213,3562839.4311,3650159.1593",
        truth: "-3817681.3807,3562839.9785,3650158.3760",
        freq: "l1l2",
        bars: MAT_BARS,
    },
];

fn real_checks(bin: &Path, data: &Path, out: &Path, checks: &mut Vec<Check>, notes: &mut Vec<String>) {
    for c in REAL_CASES {
        let dir = data.join(c.dir);
        if !dir.is_dir() {
            notes.push(format!("{}: shared data not found at {}; real-data case skipped", c.name, dir.display()));
            continue;
        }
        let summary = out.join(format!("{}.json", c.name));
        let args: Vec<String> = [
            "solve",
            "--rover",
            &dir.join(c.rover).to_string_lossy(),
            "--base",
            &dir.join(c.base).to_string_lossy(),
            "--nav",
            &dir.join(c.nav).to_string_lossy(),
            "--base-pos",
            c.base_pos,
            "--mode",
            "kinematic",
            "--freq",
            c.freq,
            "--truth",
            c.truth,
            "--out",
            &out.join(format!("{}.pos", c.name)).to_string_lossy(),
            "--summary",
            &summary.to_string_lossy(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        match run_summary(bin, &args, &summary) {
            Ok(v) => {
                for (metric, bar) in c.bars {
                    checks.push(Check {
                        case: c.name.into(),
                        metric: metric.to_string(),
                        value: get(&v, metric),
                        bar: *bar,
                    });
                }
                let info = ["ttff_s", "error_3d_rms_m", "fixed.error_3d_rms_m", "lom_max"]
                    .iter()
                    .map(|k| format!("{k} = {}", get(&v, k).map(|x| format!("{x:.4}")).unwrap_or("-".into())))
                    .collect::<Vec<_>>()
                    .join(", ");
                notes.push(format!("{}: {info}", c.name));
            }
            Err(e) => checks.push(Check {
                case: c.name.into(),
                metric: format!("run ({e})"),
                value: None,
                bar: Bar::AtLeast(0.0),
            }),
        }
    }
}

/// Runs the validation; `Ok(true)` when every bar passes.
pub fn run(args: &[String]) -> Result<bool, String> {
    let quick = args.iter().any(|a| a == "--quick");
    let data = data_dir(flag_value(args, "--data"));
    let seeds: u64 = flag_value(args, "--seeds")
        .map(|s| s.parse().map_err(|_| format!("--seeds {s}: not a number")))
        .transpose()?
        .unwrap_or(if quick { 3 } else { 20 });
    let bin = build_rtkwave()?;
    let out = workspace_root().join("target/validate");
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;

    let mut checks = Vec::new();
    let mut notes = Vec::new();
    crate::validate_sim::sim_checks(&bin, &out, seeds, quick, &mut checks, &mut notes);
    real_checks(&bin, &data, &out, &mut checks, &mut notes);

    let mut table = String::new();
    let _ = writeln!(table, "| case | metric | value | bar | result |\n|---|---|---|---|---|");
    for c in &checks {
        let _ = writeln!(
            table,
            "| {} | {} | {} | {} | {} |",
            c.case,
            c.metric,
            c.value.map(|v| format!("{v:.4}")).unwrap_or_else(|| "-".into()),
            c.bar.text(),
            if c.pass() { "pass" } else { "FAIL" }
        );
    }
    print!("{table}");
    for n in &notes {
        println!("note: {n}");
    }
    let all = checks.iter().all(Check::pass);
    let doc = format!(
        "# Validation\n\nWritten by `cargo xtask validate{}` (seeds: {seeds}). Every row is a bar from the issues; \
         the run exits non-zero when one fails.\n\n{table}\n{}\n{}",
        if quick { " --quick" } else { "" },
        notes.iter().map(|n| format!("- {n}\n")).collect::<String>(),
        crate::validate_sim::S1_READING
    );
    let path = workspace_root().join("docs/VALIDATION.md");
    let tmp = path.with_extension("md.tmp");
    std::fs::write(&tmp, doc)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    println!(
        "{} of {} checks pass; wrote {}",
        checks.iter().filter(|c| c.pass()).count(),
        checks.len(),
        path.display()
    );
    Ok(all)
}

/// Public for the simulation module.
pub(crate) fn push(checks: &mut Vec<Check>, case: &str, metric: &str, value: Option<f64>, bar: Bar) {
    checks.push(Check { case: case.into(), metric: metric.into(), value, bar });
}

pub(crate) fn summary_of(bin: &Path, args: &[String], summary: &Path) -> Result<Value, String> {
    run_summary(bin, args, summary)
}

pub(crate) fn json_get(v: &Value, path: &str) -> Option<f64> {
    get(v, path)
}

#[allow(dead_code)]
pub(crate) fn out_file(out: &Path, name: &str) -> PathBuf {
    out.join(name)
}
