//! Per-epoch diagnostics (`--diag FILE`): CSV when the file name ends in `.csv`, JSON lines otherwise.
//!
//! CSV: one row per epoch and DD pair: `week,tow_s,outcome,nsat,references,lom,lom_critical,ratio,success_rate,
//! n_ambiguities,fix_reason,pair,freq,observable,residual_m,multipath_m,corrected_residual_m` (epochs without a
//! pair get one row with empty pair columns). JSON lines: one object per epoch with the same epoch fields and a
//! `pairs` array.

use crate::engine::{Engine, EpochSolution};
use rtkwave_differencing::DdKind;
use std::fmt::Write as _;
use std::path::Path;

/// Accumulates the diagnostics text of a run (written atomically at the end).
#[derive(Debug, Clone)]
pub struct DiagWriter {
    csv: bool,
    text: String,
}

fn kind_name(k: DdKind) -> &'static str {
    match k {
        DdKind::Code => "PR",
        DdKind::Phase => "CP",
    }
}

impl DiagWriter {
    /// A writer for `path` (the format follows the extension).
    pub fn new(path: &Path) -> Self {
        let csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let mut text = String::new();
        if csv {
            text.push_str("week,tow_s,outcome,nsat,references,lom,lom_critical,ratio,success_rate,n_ambiguities,fix_reason,pair,freq,observable,residual_m,multipath_m,corrected_residual_m\n");
        }
        DiagWriter { csv, text }
    }

    /// Adds one epoch.
    pub fn push(&mut self, s: &EpochSolution, _engine: &Engine) {
        let outcome = serde_json::to_string(&s.outcome).unwrap_or_default().trim_matches('"').to_string();
        let refs: Vec<String> = s.references.iter().map(|(f, sat)| format!("L{}:{sat}", f.band as char)).collect();
        let num = |x: f64| if x.is_finite() { format!("{x:.6}") } else { String::new() };
        if self.csv {
            let head = format!(
                "{},{:.3},{},{},{},{},{},{},{},{},{}",
                s.time.week(),
                s.time.tow_s(),
                outcome,
                s.nsat,
                refs.join(" "),
                num(s.lom),
                num(s.lom_critical),
                num(s.ratio),
                num(s.success_rate),
                s.n_ambiguities,
                s.fix_reason
            );
            if s.residuals.is_empty() {
                let _ = writeln!(self.text, "{head},,,,,,");
            }
            for r in &s.residuals {
                let _ = writeln!(
                    self.text,
                    "{head},{}-{},L{},{},{:.6},{:.6},{:.6}",
                    r.pair.reference,
                    r.pair.sat,
                    r.pair.freq.band as char,
                    kind_name(r.kind),
                    r.residual_m,
                    r.multipath_m,
                    r.corrected_residual_m
                );
            }
        } else {
            let pairs: Vec<serde_json::Value> = s
                .residuals
                .iter()
                .map(|r| {
                    serde_json::json!({
                        "pair": format!("{}-{}", r.pair.reference, r.pair.sat),
                        "freq": format!("L{}", r.pair.freq.band as char),
                        "observable": kind_name(r.kind),
                        "residual_m": r.residual_m,
                        "multipath_m": r.multipath_m,
                        "corrected_residual_m": r.corrected_residual_m,
                    })
                })
                .collect();
            let finite = |x: f64| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null };
            let v = serde_json::json!({
                "week": s.time.week(),
                "tow_s": s.time.tow_s(),
                "outcome": outcome,
                "nsat": s.nsat,
                "references": refs,
                "lom": finite(s.lom),
                "lom_critical": finite(s.lom_critical),
                "ratio": s.ratio,
                "success_rate": s.success_rate,
                "n_ambiguities": s.n_ambiguities,
                "fix_reason": s.fix_reason,
                "pos_m": [s.pos_m.x, s.pos_m.y, s.pos_m.z],
                "pairs": pairs,
            });
            let _ = writeln!(self.text, "{v}");
        }
    }

    /// The whole text.
    pub fn finish(self) -> String {
        self.text
    }
}
