//! The summary of a relative-positioning run (`rtkwave solve`), accumulated epoch by epoch.
//!
//! JSON keys are a contract (issue #3): `epochs`, `solutions`, `fixed_epochs`, `fix_rate`, `ttff_s`,
//! `error_enu_rms_m`, `error_h_rms_m`, `error_v_rms_m`, `error_3d_rms_m`, `error_3d_max_m`, `wrong_fixes`
//! (fixed epochs with a 3D error above [`WRONG_FIX_THRESHOLD_M`]), `baseline_length_mean_m`,
//! `baseline_length_rms_error_m`, `lom_max`, `lom_mean`, `fixed` (the same error keys over fixed epochs plus
//! `error_enu_mean_m`, `error_h_std_m`, `error_v_std_m`), and `pairs` (per DD pair and observable the residual
//! `rms_m` and `max_m`). Keys are added, never renamed.

use crate::engine::{EpochOutcome, EpochSolution};
use crate::summary::{ErrorFigures, ErrorStats};
use crate::truth::Truth;
use rtkwave_core::{Ecef, GpsTime};
use rtkwave_differencing::{DdKind, PairId};
use std::fmt;

/// A fixed epoch further than this from the truth is a wrong fix, m (issue #3).
pub const WRONG_FIX_THRESHOLD_M: f64 = 0.05;

/// Error figures over a set of epochs, as serialised.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ErrorBlock {
    /// Epochs counted.
    pub epochs: usize,
    /// Mean ENU error, m (the offset from the truth: accuracy).
    pub error_enu_mean_m: Option<[f64; 3]>,
    /// RMS ENU error, m.
    pub error_enu_rms_m: Option<[f64; 3]>,
    /// Horizontal RMS error, m.
    pub error_h_rms_m: Option<f64>,
    /// Vertical RMS error, m.
    pub error_v_rms_m: Option<f64>,
    /// 3D RMS error, m.
    pub error_3d_rms_m: Option<f64>,
    /// Largest 3D error, m.
    pub error_3d_max_m: Option<f64>,
    /// Horizontal scatter about the mean, m (precision, independent of a truth offset).
    pub error_h_std_m: Option<f64>,
    /// Vertical scatter about the mean, m.
    pub error_v_std_m: Option<f64>,
}

impl ErrorBlock {
    fn from_figures(f: Option<ErrorFigures>) -> Self {
        let Some(f) = f else { return ErrorBlock::default() };
        let var = |k: usize| (f.enu_rms_m[k].powi(2) - f.enu_mean_m[k].powi(2)).max(0.0);
        ErrorBlock {
            epochs: f.epochs,
            error_enu_mean_m: Some(f.enu_mean_m),
            error_enu_rms_m: Some(f.enu_rms_m),
            error_h_rms_m: Some(f.h_rms_m),
            error_v_rms_m: Some(f.v_rms_m),
            error_3d_rms_m: Some(f.rms_3d_m),
            error_3d_max_m: Some(f.max_3d_m),
            error_h_std_m: Some((var(0) + var(1)).sqrt()),
            error_v_std_m: Some(var(2).sqrt()),
        }
    }
}

/// Residual statistics of one DD pair and observable.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PairStats {
    /// `REF-SAT` (e.g. `G12-G05`).
    pub pair: String,
    /// Reference satellite.
    pub reference: String,
    /// Satellite.
    pub sat: String,
    /// `L1`, `L2`, ...
    pub freq: String,
    /// `PR` (pseudorange) or `CP` (carrier phase).
    pub observable: String,
    /// Epochs with a residual.
    pub epochs: usize,
    /// RMS of the a-posteriori DD residuals, m.
    pub rms_m: f64,
    /// Largest |residual|, m.
    pub max_m: f64,
    #[serde(skip)]
    sum_sq: f64,
    #[serde(skip)]
    key: (PairId, DdKind),
}

/// Counts of epochs without a solution, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SkippedEpochs {
    /// Rover single point position failed.
    pub no_spp: usize,
    /// No double differences (no common satellites, fewer than 4, epochs too far apart).
    pub no_double_differences: usize,
    /// Numerical failure of the filter.
    pub filter_failure: usize,
}

/// Summary of one `rtkwave solve` run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SolveSummary {
    /// Strategy: `standard` or `wavelet`.
    pub strategy: String,
    /// Rover, base and navigation files.
    pub files: [String; 3],
    /// Options used (as in the .pos header).
    pub options: Vec<(String, String)>,
    /// Matched base/rover epochs processed.
    pub epochs: usize,
    /// Epochs with a position (fixed or float).
    pub solutions: usize,
    /// Epochs with fixed ambiguities.
    pub fixed_epochs: usize,
    /// fixed_epochs / epochs.
    pub fix_rate: f64,
    /// Time from the first epoch to the first fixed epoch, s (null: never fixed).
    pub ttff_s: Option<f64>,
    /// RMS ENU error over all solutions, m.
    pub error_enu_rms_m: Option<[f64; 3]>,
    /// Horizontal RMS error over all solutions, m.
    pub error_h_rms_m: Option<f64>,
    /// Vertical RMS error over all solutions, m.
    pub error_v_rms_m: Option<f64>,
    /// 3D RMS error over all solutions, m.
    pub error_3d_rms_m: Option<f64>,
    /// Largest 3D error over all solutions, m.
    pub error_3d_max_m: Option<f64>,
    /// Fixed epochs with a 3D error above 5 cm (null without truth).
    pub wrong_fixes: Option<usize>,
    /// Mean estimated baseline length, m.
    pub baseline_length_mean_m: Option<f64>,
    /// Known baseline length (from the truth or `--baseline-length`), m.
    pub baseline_length_truth_m: Option<f64>,
    /// RMS of (estimated − known) baseline length, m.
    pub baseline_length_rms_error_m: Option<f64>,
    /// Largest LOM statistic.
    pub lom_max: Option<f64>,
    /// Mean LOM statistic.
    pub lom_mean: Option<f64>,
    /// Share of epochs whose LOM exceeds its critical value.
    pub lom_rejected_rate: Option<f64>,
    /// Errors over fixed epochs only.
    pub fixed: ErrorBlock,
    /// Errors over float epochs only.
    pub float: ErrorBlock,
    /// Epochs without a solution, by reason.
    pub skipped: SkippedEpochs,
    /// Per DD pair and observable, the residual RMS and maximum.
    pub pairs: Vec<PairStats>,
    /// Warnings of the run.
    pub warnings: Vec<String>,
}

/// Accumulates a [`SolveSummary`] over epochs.
#[derive(Debug, Clone)]
pub struct SummaryBuilder {
    base_pos_m: Ecef,
    truth: Option<Truth>,
    baseline_length_m: Option<f64>,
    epochs: usize,
    solutions: usize,
    fixed_epochs: usize,
    first_time: Option<GpsTime>,
    first_fix: Option<GpsTime>,
    all: ErrorStats,
    fixed: ErrorStats,
    float: ErrorStats,
    wrong_fixes: usize,
    bl_sum: f64,
    bl_n: usize,
    bl_err_sq: f64,
    bl_err_n: usize,
    bl_truth: Option<f64>,
    lom_sum: f64,
    lom_n: usize,
    lom_max: f64,
    lom_rejected: usize,
    skipped: SkippedEpochs,
    pairs: Vec<PairStats>,
    /// For the k-th residual of the previous epoch, the index of its pair in `pairs`: the residuals come in the
    /// same order epoch after epoch, so the lookup is one comparison instead of a scan of every pair seen.
    pair_hints: Vec<usize>,
}

impl SummaryBuilder {
    /// A builder; `truth` gives the error statistics, `baseline_length_m` overrides the truth baseline length.
    pub fn new(base_pos_m: Ecef, truth: Option<Truth>, baseline_length_m: Option<f64>) -> Self {
        SummaryBuilder {
            base_pos_m,
            truth,
            baseline_length_m,
            epochs: 0,
            solutions: 0,
            fixed_epochs: 0,
            first_time: None,
            first_fix: None,
            all: ErrorStats::default(),
            fixed: ErrorStats::default(),
            float: ErrorStats::default(),
            wrong_fixes: 0,
            bl_sum: 0.0,
            bl_n: 0,
            bl_err_sq: 0.0,
            bl_err_n: 0,
            bl_truth: None,
            lom_sum: 0.0,
            lom_n: 0,
            lom_max: f64::NEG_INFINITY,
            lom_rejected: 0,
            skipped: SkippedEpochs::default(),
            pairs: Vec::new(),
            pair_hints: Vec::new(),
        }
    }

    /// The ENU error of `pos` against the truth at `t` (frame at the truth), m.
    pub fn error_enu_m(&self, t: GpsTime, pos: &Ecef) -> Option<Ecef> {
        self.truth.as_ref()?.enu_error_m(t, pos)
    }

    /// Adds one epoch.
    pub fn push(&mut self, s: &EpochSolution) {
        self.epochs += 1;
        self.first_time.get_or_insert(s.time);
        match s.outcome {
            EpochOutcome::NoSpp => self.skipped.no_spp += 1,
            EpochOutcome::NoDoubleDifferences => self.skipped.no_double_differences += 1,
            EpochOutcome::FilterFailure => self.skipped.filter_failure += 1,
            EpochOutcome::Fixed | EpochOutcome::Float => {}
        }
        if !s.has_solution() {
            return;
        }
        self.solutions += 1;
        let fixed = s.outcome == EpochOutcome::Fixed;
        if fixed {
            self.fixed_epochs += 1;
            self.first_fix.get_or_insert(s.time);
        }
        if let Some(e) = self.error_enu_m(s.time, &s.pos_m) {
            self.all.push(&e);
            if fixed {
                self.fixed.push(&e);
                if e.norm() > WRONG_FIX_THRESHOLD_M {
                    self.wrong_fixes += 1;
                }
            } else {
                self.float.push(&e);
            }
        }
        let bl = (s.pos_m - self.base_pos_m).norm();
        self.bl_sum += bl;
        self.bl_n += 1;
        let known = self
            .baseline_length_m
            .or_else(|| self.truth.as_ref().and_then(|t| t.at(s.time)).map(|t| (t - self.base_pos_m).norm()));
        if let Some(k) = known {
            self.bl_truth = Some(k);
            self.bl_err_sq += (bl - k).powi(2);
            self.bl_err_n += 1;
        }
        if s.lom.is_finite() {
            self.lom_sum += s.lom;
            self.lom_n += 1;
            self.lom_max = self.lom_max.max(s.lom);
            if s.lom > s.lom_critical {
                self.lom_rejected += 1;
            }
        }
        for (k, r) in s.residuals.iter().enumerate() {
            let key = (r.pair, r.kind);
            let v = r.corrected_residual_m;
            let hint = self.pair_hints.get(k).copied().filter(|&i| self.pairs.get(i).is_some_and(|p| p.key == key));
            let found = hint.or_else(|| self.pairs.iter().position(|p| p.key == key));
            if k == self.pair_hints.len() {
                self.pair_hints.push(usize::MAX);
            }
            self.pair_hints[k] = found.unwrap_or(self.pairs.len());
            let p = match found {
                Some(i) => &mut self.pairs[i],
                None => {
                    let band = r.pair.freq.band as char;
                    self.pairs.push(PairStats {
                        pair: format!("{}-{}", r.pair.reference, r.pair.sat),
                        reference: r.pair.reference.to_string(),
                        sat: r.pair.sat.to_string(),
                        freq: format!("L{band}"),
                        observable: match r.kind {
                            DdKind::Code => "PR".into(),
                            DdKind::Phase => "CP".into(),
                        },
                        epochs: 0,
                        rms_m: 0.0,
                        max_m: 0.0,
                        sum_sq: 0.0,
                        key,
                    });
                    self.pairs.last_mut().expect("just pushed")
                }
            };
            p.epochs += 1;
            p.sum_sq += v * v;
            p.max_m = p.max_m.max(v.abs());
        }
    }

    /// The summary.
    pub fn finish(
        mut self,
        strategy: &str,
        files: [String; 3],
        options: Vec<(String, String)>,
        warnings: Vec<String>,
    ) -> SolveSummary {
        for p in &mut self.pairs {
            p.rms_m = if p.epochs > 0 { (p.sum_sq / p.epochs as f64).sqrt() } else { 0.0 };
        }
        self.pairs.sort_by(|a, b| (&a.freq, &a.observable, &a.pair).cmp(&(&b.freq, &b.observable, &b.pair)));
        let all = ErrorBlock::from_figures(self.all.figures());
        let has_truth = self.truth.is_some();
        SolveSummary {
            strategy: strategy.into(),
            files,
            options,
            epochs: self.epochs,
            solutions: self.solutions,
            fixed_epochs: self.fixed_epochs,
            fix_rate: if self.epochs > 0 { self.fixed_epochs as f64 / self.epochs as f64 } else { 0.0 },
            ttff_s: match (self.first_time, self.first_fix) {
                (Some(a), Some(b)) => Some(b.diff_s(a)),
                _ => None,
            },
            error_enu_rms_m: all.error_enu_rms_m,
            error_h_rms_m: all.error_h_rms_m,
            error_v_rms_m: all.error_v_rms_m,
            error_3d_rms_m: all.error_3d_rms_m,
            error_3d_max_m: all.error_3d_max_m,
            wrong_fixes: has_truth.then_some(self.wrong_fixes),
            baseline_length_mean_m: (self.bl_n > 0).then(|| self.bl_sum / self.bl_n as f64),
            baseline_length_truth_m: self.bl_truth,
            baseline_length_rms_error_m: (self.bl_err_n > 0).then(|| (self.bl_err_sq / self.bl_err_n as f64).sqrt()),
            lom_max: (self.lom_n > 0).then_some(self.lom_max),
            lom_mean: (self.lom_n > 0).then(|| self.lom_sum / self.lom_n as f64),
            lom_rejected_rate: (self.lom_n > 0).then(|| self.lom_rejected as f64 / self.lom_n as f64),
            fixed: ErrorBlock::from_figures(self.fixed.figures()),
            float: ErrorBlock::from_figures(self.float.figures()),
            skipped: self.skipped,
            pairs: self.pairs,
            warnings,
        }
    }
}

impl SolveSummary {
    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    }
}

fn opt(v: Option<f64>, scale: f64, unit: &str) -> String {
    v.map(|x| format!("{:.2} {unit}", x * scale)).unwrap_or_else(|| "-".into())
}

impl fmt::Display for SolveSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "solve ({}) rover {} base {}", self.strategy, self.files[0], self.files[1])?;
        writeln!(
            f,
            "  epochs {}  solutions {}  fixed {} ({:.1} %)  first fix after {}",
            self.epochs,
            self.solutions,
            self.fixed_epochs,
            100.0 * self.fix_rate,
            self.ttff_s.map(|t| format!("{t:.0} s")).unwrap_or_else(|| "never".into())
        )?;
        writeln!(
            f,
            "  all:   RMS horizontal {}  vertical {}  3D {}  (3D max {})",
            opt(self.error_h_rms_m, 100.0, "cm"),
            opt(self.error_v_rms_m, 100.0, "cm"),
            opt(self.error_3d_rms_m, 100.0, "cm"),
            opt(self.error_3d_max_m, 100.0, "cm")
        )?;
        writeln!(
            f,
            "  fixed: RMS horizontal {}  vertical {}  scatter h {}  v {}  wrong fixes {}",
            opt(self.fixed.error_h_rms_m, 100.0, "cm"),
            opt(self.fixed.error_v_rms_m, 100.0, "cm"),
            opt(self.fixed.error_h_std_m, 100.0, "cm"),
            opt(self.fixed.error_v_std_m, 100.0, "cm"),
            self.wrong_fixes.map(|w| w.to_string()).unwrap_or_else(|| "-".into())
        )?;
        if let Some(m) = self.fixed.error_enu_mean_m {
            writeln!(f, "  fixed mean offset E/N/U {:+.2} {:+.2} {:+.2} cm", m[0] * 100.0, m[1] * 100.0, m[2] * 100.0)?;
        }
        writeln!(
            f,
            "  baseline mean {}  RMS error {}  LOM max {}  mean {}",
            opt(self.baseline_length_mean_m, 1.0, "m"),
            opt(self.baseline_length_rms_error_m, 100.0, "cm"),
            self.lom_max.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into()),
            self.lom_mean.map(|x| format!("{x:.2}")).unwrap_or_else(|| "-".into())
        )?;
        let s = self.skipped;
        if s.no_spp + s.no_double_differences + s.filter_failure > 0 {
            writeln!(
                f,
                "  skipped: no SPP {}, no double differences {}, filter failure {}",
                s.no_spp, s.no_double_differences, s.filter_failure
            )?;
        }
        Ok(())
    }
}
