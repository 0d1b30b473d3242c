//! Shared helpers of the rtkwave integration tests: data location, command lines, the diagnostics parser and an
//! independent recomputation of the report's figures (written from the definitions, not from `report.rs`).

#![allow(dead_code)]

use clap::Parser;
use rtkwave::cli::{Cli, Command};
use rtkwave::compare_cmd::CompareArgs;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// UPC1 (base) and UPC2 (rover), PROVENANCE.md of glab-upc1-upc2-2010, ECEF m.
pub const UPC1: [f64; 3] = [4789013.0077, 176610.1555, 4195034.8091];
pub const UPC2: [f64; 3] = [4789031.3284, 176583.3954, 4195015.1071];
/// MatRTKLIB base and rover (PROVENANCE.md of matrtklib-static-2024), ECEF m.
pub const MAT_BASE: [f64; 3] = [-3817681.1213, 3562839.4311, 3650159.1593];
pub const MAT_ROVER: [f64; 3] = [-3817681.3807, 3562839.9785, 3650158.3760];
/// The simulated base (testdata/sim/s1/simulation.toml), ECEF m.
pub const SIM_BASE: [f64; 3] = [3687503.0536, -4620909.1685, -2386889.7579];

pub fn xyz(p: [f64; 3]) -> String {
    format!("{},{},{}", p[0], p[1], p[2])
}

pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shared data folder, or None with the message of the workplace rules.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var("RTKWAVE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("shared data not found at {} (set RTKWAVE_DATA); skipping", dir.display());
        None
    }
}

/// A fresh scratch folder.
pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtkwave-compare-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `rtkwave compare` arguments parsed from a command line (so the tests go through the real flags).
pub fn compare_args(extra: &[String]) -> CompareArgs {
    let cli = Cli::try_parse_from(["rtkwave", "compare"].into_iter().map(String::from).chain(extra.iter().cloned()))
        .expect("valid command line");
    match cli.command {
        Command::Compare(a) => *a,
        _ => unreachable!(),
    }
}

/// The UPC pair command line (rover UPC2 on base UPC1, truth UPC2).
pub fn upc_line(data: &Path, out: &Path) -> Vec<String> {
    let d = data.join("glab-upc1-upc2-2010");
    vec![
        "--rover".into(),
        d.join("UPC20770.11o.gz").display().to_string(),
        "--base".into(),
        d.join("UPC10770.11o.gz").display().to_string(),
        "--nav".into(),
        d.join("brdc0770.11n").display().to_string(),
        "--base-pos".into(),
        xyz(UPC1),
        "--truth".into(),
        xyz(UPC2),
        "--out-dir".into(),
        out.display().to_string(),
    ]
}

/// The simulated data set in `dir` (rtkwave-sim layout).
pub fn sim_line(dir: &Path, out: &Path) -> Vec<String> {
    vec![
        "--rover".into(),
        dir.join("rover.rnx.gz").display().to_string(),
        "--base".into(),
        dir.join("base.rnx.gz").display().to_string(),
        "--nav".into(),
        dir.join("nav.rnx").display().to_string(),
        "--base-pos".into(),
        xyz(SIM_BASE),
        "--truth-csv".into(),
        dir.join("truth.csv").display().to_string(),
        "--out-dir".into(),
        out.display().to_string(),
    ]
}

/// One pair residual of one epoch, from the diagnostics.
#[derive(Debug, Clone)]
pub struct DiagPair {
    pub pair: String,
    pub freq: String,
    pub observable: String,
    pub residual_m: f64,
    pub multipath_m: f64,
    pub corrected_residual_m: f64,
}

/// One epoch of the diagnostics.
#[derive(Debug, Clone)]
pub struct DiagEpoch {
    pub week: u32,
    pub tow_s: f64,
    pub outcome: String,
    pub lom: Option<f64>,
    pub lom_critical: Option<f64>,
    pub pos_m: Option<[f64; 3]>,
    pub pairs: Vec<DiagPair>,
}

impl DiagEpoch {
    pub fn time_s(&self) -> f64 {
        self.week as f64 * 604800.0 + self.tow_s
    }
    pub fn has_solution(&self) -> bool {
        self.outcome == "fixed" || self.outcome == "float"
    }
}

/// Parses `rtkwave solve --diag x.jsonl` output.
pub fn parse_jsonl(text: &str) -> Vec<DiagEpoch> {
    text.lines()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("a JSON line");
            let f = |k: &str| v[k].as_f64();
            DiagEpoch {
                week: v["week"].as_u64().unwrap() as u32,
                tow_s: f("tow_s").unwrap(),
                outcome: v["outcome"].as_str().unwrap().to_string(),
                lom: f("lom"),
                lom_critical: f("lom_critical"),
                pos_m: v["pos_m"]
                    .as_array()
                    .map(|a| [a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap()]),
                pairs: v["pairs"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|p| DiagPair {
                        pair: p["pair"].as_str().unwrap().into(),
                        freq: p["freq"].as_str().unwrap().into(),
                        observable: p["observable"].as_str().unwrap().into(),
                        residual_m: p["residual_m"].as_f64().unwrap(),
                        multipath_m: p["multipath_m"].as_f64().unwrap(),
                        corrected_residual_m: p["corrected_residual_m"].as_f64().unwrap(),
                    })
                    .collect(),
            }
        })
        .collect()
}

/// Parses `rtkwave solve --diag x.csv` output (one row per epoch and pair; no positions).
pub fn parse_csv(text: &str) -> Vec<DiagEpoch> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (week, tow, outcome, lom, crit) = (col("week"), col("tow_s"), col("outcome"), col("lom"), col("lom_critical"));
    let (pair, freq, obs, res, mp, cor) = (
        col("pair"),
        col("freq"),
        col("observable"),
        col("residual_m"),
        col("multipath_m"),
        col("corrected_residual_m"),
    );
    let mut out: Vec<DiagEpoch> = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), header.len(), "{l}");
        let (w, t) = (f[week].parse::<u32>().unwrap(), f[tow].parse::<f64>().unwrap());
        let num = |s: &str| if s.is_empty() { None } else { Some(s.parse::<f64>().unwrap()) };
        if !matches!(out.last(), Some(e) if e.week == w && e.tow_s == t) {
            out.push(DiagEpoch {
                week: w,
                tow_s: t,
                outcome: f[outcome].into(),
                lom: num(f[lom]),
                lom_critical: num(f[crit]),
                pos_m: None,
                pairs: Vec::new(),
            });
        }
        if !f[pair].is_empty() {
            out.last_mut().unwrap().pairs.push(DiagPair {
                pair: f[pair].into(),
                freq: f[freq].into(),
                observable: f[obs].into(),
                residual_m: f[res].parse().unwrap(),
                multipath_m: f[mp].parse().unwrap(),
                corrected_residual_m: f[cor].parse().unwrap(),
            });
        }
    }
    out
}

/// (freq, observable, pair) → (epochs, RMS, max |v|) of the corrected residuals, by the definitions.
pub fn pair_stats(epochs: &[DiagEpoch]) -> BTreeMap<(String, String, String), (usize, f64, f64)> {
    let mut acc: BTreeMap<(String, String, String), Vec<f64>> = BTreeMap::new();
    for e in epochs {
        for p in &e.pairs {
            acc.entry((p.freq.clone(), p.observable.clone(), p.pair.clone())).or_default().push(p.corrected_residual_m);
        }
    }
    acc.into_iter()
        .map(|(k, v)| {
            let rms = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
            let max = v.iter().map(|x| x.abs()).fold(0.0, f64::max);
            (k, (v.len(), rms, max))
        })
        .collect()
}

/// (max, mean, share above critical) of the LOM over epochs with a statistic.
pub fn lom_stats(epochs: &[DiagEpoch]) -> (f64, f64, f64) {
    let v: Vec<(f64, f64)> = epochs.iter().filter_map(|e| Some((e.lom?, e.lom_critical?))).collect();
    let max = v.iter().map(|x| x.0).fold(f64::NEG_INFINITY, f64::max);
    let mean = v.iter().map(|x| x.0).sum::<f64>() / v.len() as f64;
    let share = v.iter().filter(|x| x.0 > x.1).count() as f64 / v.len() as f64;
    (max, mean, share)
}

/// The ellipsoidal up unit vector at an ECEF point (WGS-84, latitude by fixed-point iteration).
pub fn up_unit(p: [f64; 3]) -> [f64; 3] {
    let a = 6378137.0;
    let f = 1.0 / 298.257223563;
    let e2 = f * (2.0 - f);
    let r = (p[0] * p[0] + p[1] * p[1]).sqrt();
    let lon = p[1].atan2(p[0]);
    let mut lat = p[2].atan2(r * (1.0 - e2));
    for _ in 0..10 {
        let n = a / (1.0 - e2 * lat.sin().powi(2)).sqrt();
        let h = r / lat.cos() - n;
        lat = p[2].atan2(r * (1.0 - e2 * n / (n + h)));
    }
    [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()]
}

/// Truth figures of the epochs with a solution: (epochs, h RMS, v RMS, 3D RMS, 3D max), against `truth(t)`.
pub fn truth_figures(epochs: &[DiagEpoch], truth: impl Fn(f64) -> Option<[f64; 3]>) -> (usize, f64, f64, f64, f64) {
    let (mut n, mut sh, mut sv, mut max) = (0usize, 0.0, 0.0, 0.0f64);
    for e in epochs.iter().filter(|e| e.has_solution()) {
        let (Some(p), Some(t)) = (e.pos_m, truth(e.time_s())) else { continue };
        let d = [p[0] - t[0], p[1] - t[1], p[2] - t[2]];
        let u = up_unit(t);
        let up = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
        let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        n += 1;
        sv += up * up;
        sh += d2 - up * up;
        max = max.max(d2.sqrt());
    }
    let nf = n as f64;
    (n, (sh / nf).sqrt(), (sv / nf).sqrt(), ((sh + sv) / nf).sqrt(), max)
}

/// RMS of |pos − base| − known over the epochs with a solution.
pub fn baseline_rms(epochs: &[DiagEpoch], base: [f64; 3], known: impl Fn(f64) -> f64) -> f64 {
    let v: Vec<f64> = epochs
        .iter()
        .filter(|e| e.has_solution())
        .filter_map(|e| {
            let p = e.pos_m?;
            let l = ((p[0] - base[0]).powi(2) + (p[1] - base[1]).powi(2) + (p[2] - base[2]).powi(2)).sqrt();
            Some(l - known(e.time_s()))
        })
        .collect();
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Seconds from the first epoch to the first fixed one.
pub fn ttff_s(epochs: &[DiagEpoch]) -> Option<f64> {
    let first = epochs.first()?.time_s();
    epochs.iter().find(|e| e.outcome == "fixed").map(|e| e.time_s() - first)
}

/// The rows of `tables.json` as (freq, observable, pair) → (standard, wavelet) with (epochs, rms, max).
pub type TableRows = BTreeMap<(String, String, String), (Option<(usize, f64, f64)>, Option<(usize, f64, f64)>)>;

pub fn table_rows(tables_json: &Value) -> TableRows {
    let mut m = BTreeMap::new();
    for t in tables_json["tables"].as_array().unwrap() {
        let (freq, obs) = (t["freq"].as_str().unwrap().to_string(), t["observable"].as_str().unwrap().to_string());
        assert_eq!(t["table"].as_u64().unwrap(), if obs == "PR" { 2 } else { 3 });
        for r in t["rows"].as_array().unwrap() {
            let s = |v: &Value| {
                v.as_object().map(|_| {
                    (v["epochs"].as_u64().unwrap() as usize, v["rms_m"].as_f64().unwrap(), v["max_m"].as_f64().unwrap())
                })
            };
            m.insert(
                (freq.clone(), obs.clone(), r["pair"].as_str().unwrap().to_string()),
                (s(&r["standard"]), s(&r["wavelet"])),
            );
        }
    }
    m
}

pub fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

/// Asserts |a − b| ≤ tol with a message.
pub fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tolerance {tol})");
}

/// Checks a run's report files against the recomputation from its diagnostics; `tol` is the precision of the
/// diagnostics (full f64 for JSON lines, 6 decimals for CSV).
pub fn check_tables_against_diag(out: &Path, standard: &[DiagEpoch], wavelet: &[DiagEpoch], tol: f64) {
    let rows = table_rows(&read_json(&out.join("tables.json")));
    let (s, w) = (pair_stats(standard), pair_stats(wavelet));
    assert!(!s.is_empty() && !w.is_empty());
    let mut keys: Vec<_> = s.keys().chain(w.keys()).cloned().collect();
    keys.sort();
    keys.dedup();
    for k in &keys {
        let (rs, rw) = rows.get(k).unwrap_or_else(|| panic!("{k:?} missing from tables.json"));
        for (name, mine, theirs) in [("standard", s.get(k), rs), ("wavelet", w.get(k), rw)] {
            match (mine, theirs) {
                (Some(a), Some(b)) => {
                    assert_eq!(a.0, b.0, "{k:?} {name} epochs");
                    close(a.1, b.1, tol, &format!("{k:?} {name} RMS"));
                    close(a.2, b.2, tol, &format!("{k:?} {name} max"));
                }
                (None, None) => {}
                _ => panic!("{k:?} {name}: present in one of diagnostics/tables only"),
            }
        }
    }
    // Every table row is a diagnosed pair or the pooled `all` row.
    for (k, (rs, rw)) in &rows {
        if k.2 == "all" {
            let pool = |d: &[DiagEpoch]| {
                let v: Vec<f64> = d
                    .iter()
                    .flat_map(|e| e.pairs.iter())
                    .filter(|p| p.freq == k.0 && p.observable == k.1)
                    .map(|p| p.corrected_residual_m)
                    .collect();
                (v.len(), (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt())
            };
            let (ns, rms_s) = pool(standard);
            let (nw, rms_w) = pool(wavelet);
            assert_eq!((rs.unwrap().0, rw.unwrap().0), (ns, nw));
            close(rs.unwrap().1, rms_s, tol, "pooled standard RMS");
            close(rw.unwrap().1, rms_w, tol, "pooled wavelet RMS");
        } else {
            assert!(keys.contains(k), "{k:?} in tables.json but not in the diagnostics");
        }
    }
}

/// Checks the LOM block of `comparison.json` for one strategy.
pub fn check_lom(cmp: &Value, strategy: &str, diag: &[DiagEpoch], tol: f64) {
    let (max, mean, share) = lom_stats(diag);
    let l = &cmp[strategy]["lom"];
    close(l["max"].as_f64().unwrap(), max, tol, "LOM max");
    close(l["mean"].as_f64().unwrap(), mean, tol, "LOM mean");
    close(l["share_above_critical"].as_f64().unwrap(), share, 1e-12, "LOM share");
}
