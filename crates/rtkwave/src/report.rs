//! The report of `rtkwave compare`: the Standard and WAV runs side by side.
//!
//! - The paper's Tables 2 and 3 (de Souza, Monico & Pagamisse 2009, §4): per DD pair, the RMS and the maximum
//!   of the a-posteriori DD residuals under the Standard strategy, under WAV, and their ratio Standard/WAV;
//!   Table 2 for the pseudorange (PR), Table 3 for the carrier phase (CP), one table per frequency
//!   ([`pair_tables`], [`tables_markdown`], [`TablesFile`]).
//! - The Local Overall Model statistic per strategy: maximum, mean, and the share of epochs above its critical
//!   value χ²_{q,α}/q ([`lom_stats`]; METHOD-NOTES §2).
//! - The baseline-length discrepancy |b̂| − |b| against a known length (`--baseline-length` or the truth;
//!   the paper's 0.296 → 0.029 m) ([`baseline_stats`]), the time to first fix.
//! - With a truth: the position errors (ENU RMS, 3D RMS) of both ([`truth_errors`]). These are the only figures
//!   here that can show that multipath was removed: the residual RMS falls under WAV even when there is no
//!   multipath at all ([`NOTE`]; METHOD-NOTES §1.4 and §6.5).
//!
//! Every figure is computed from the per-epoch records ([`EpochRecord`]) kept during the runs, so the report can
//! be recomputed from the diagnostics (`--diag`).

use crate::engine::{ambiguity_key, Engine, EpochOutcome, EpochSolution};
use crate::solve_summary::{SolveSummary, WRONG_FIX_THRESHOLD_M};
use crate::truth::Truth;
use rtkwave_core::{Ecef, GpsTime};
use rtkwave_differencing::{DdKind, PairId};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The caveat printed with every comparison.
pub const NOTE: &str = "A lower DD residual RMS under WAV is not proof that multipath was removed: the wavelet \
correction lowers the residual RMS even when the data hold no multipath at all (by about 1.4 with periodization, \
almost to zero with symmetric extension; METHOD-NOTES 1.4 and 6.5), because the corrected observable is pulled \
towards the filter's own prediction. Only truth-based figures (position error against the truth, baseline-length \
discrepancy against a known length) tell whether the positions improved.";

/// One DD residual of one epoch, as kept for the report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualRecord {
    /// Stable pair identity.
    pub pair: PairId,
    /// Code or phase.
    pub kind: DdKind,
    /// A-posteriori residual of the uncorrected observable, m (see `engine::PairResidual::residual_m`).
    pub residual_m: f64,
    /// Multipath estimate subtracted from the observable (0 under Standard), m.
    pub multipath_m: f64,
    /// A-posteriori residual of the final update (the WAV re-run; equals `residual_m` under Standard), m.
    pub corrected_residual_m: f64,
    /// ∂DD/∂x_rover, the design row of the pair (unit-vector difference), for o − c at another position.
    pub design: [f64; 3],
    /// Phase: the float DD ambiguity of the filter state after the epoch, λ (N̂_sat − N̂_ref), m (0 for code).
    pub ambiguity_m: f64,
    /// The pair's ambiguity continuity broke at this epoch (slip or new channel).
    pub slip: bool,
}

impl ResidualRecord {
    /// The DD observation minus the DD computed at `at` (ECEF m), minus the filter's float ambiguity for phase:
    /// `o − c(at) − λ N̂ = ê + a·(x̂ − at)` with ê the final a-posteriori residual, a the design row and x̂ the
    /// float position of that update (first order in |x̂ − at|; the second-order term is |x̂ − at|²/ρ, about
    /// 1e-13 m for a metre). For the WAV run the multipath estimate is added back: the observation before the
    /// correction.
    pub fn omc_m(&self, float_pos_m: &Ecef, at: &Ecef) -> f64 {
        let d = float_pos_m - at;
        self.corrected_residual_m
            + self.multipath_m
            + self.design[0] * d.x
            + self.design[1] * d.y
            + self.design[2] * d.z
    }

    /// The raw DD observation minus the DD computed at `at`, m: [`Self::omc_m`] plus the float ambiguity back
    /// (phase: `λ N + errors`, the integer not removed).
    pub fn raw_omc_m(&self, float_pos_m: &Ecef, at: &Ecef) -> f64 {
        self.omc_m(float_pos_m, at) + self.ambiguity_m
    }
}

/// One epoch of a run, as kept for the report and the plots.
#[derive(Debug, Clone, PartialEq)]
pub struct EpochRecord {
    /// Rover time tag, GPST.
    pub time: GpsTime,
    /// Fixed, float, or why there is no solution.
    pub outcome: EpochOutcome,
    /// Reported position (fixed when fixed), ECEF m.
    pub pos_m: Ecef,
    /// Float position of the final update, ECEF m.
    pub float_pos_m: Ecef,
    /// Satellites used.
    pub nsat: usize,
    /// Ratio-test value (0 if no search).
    pub ratio: f64,
    /// LOM statistic (NaN without an update).
    pub lom: f64,
    /// Its critical value (NaN without an update).
    pub lom_critical: f64,
    /// The DD residuals of the epoch.
    pub residuals: Vec<ResidualRecord>,
}

impl EpochRecord {
    /// The record of one engine epoch, taken right after [`Engine::process`]: the engine's last double
    /// differences give the design rows and slip flags, its filter state the float ambiguities.
    pub fn from_solution(sol: &EpochSolution, engine: &Engine) -> Self {
        let dd = engine.last_double_differences();
        let state = engine.filter_state();
        let residuals = sol
            .residuals
            .iter()
            .map(|r| {
                let obs = dd.obs.iter().find(|o| o.pair == r.pair && o.kind == r.kind);
                let ambiguity_m = match (r.kind, state, obs) {
                    (DdKind::Phase, Some(st), Some(o)) => {
                        let n = |sat| st.ambiguity_cycles(ambiguity_key(sat, r.pair.freq)).map(|(v, _)| v);
                        match (n(r.pair.sat), n(r.pair.reference)) {
                            (Some(a), Some(b)) => o.wavelength_m * (a - b),
                            _ => f64::NAN,
                        }
                    }
                    (DdKind::Phase, _, _) => f64::NAN,
                    (DdKind::Code, _, _) => 0.0,
                };
                ResidualRecord {
                    pair: r.pair,
                    kind: r.kind,
                    residual_m: r.residual_m,
                    multipath_m: r.multipath_m,
                    corrected_residual_m: r.corrected_residual_m,
                    design: obs.map(|o| o.design).unwrap_or([f64::NAN; 3]),
                    ambiguity_m,
                    slip: obs.is_some_and(|o| o.slip),
                }
            })
            .collect();
        EpochRecord {
            time: sol.time,
            outcome: sol.outcome,
            pos_m: sol.pos_m,
            float_pos_m: sol.float_pos_m,
            nsat: sol.nsat,
            ratio: sol.ratio,
            lom: sol.lom,
            lom_critical: sol.lom_critical,
            residuals,
        }
    }

    /// Whether the epoch has a position.
    pub fn has_solution(&self) -> bool {
        matches!(self.outcome, EpochOutcome::Fixed | EpochOutcome::Float)
    }
}

/// `L1`, `L2`, ... of a pair.
pub fn freq_name(pair: &PairId) -> String {
    format!("L{}", pair.freq.band as char)
}

/// `PR` or `CP`.
pub fn kind_name(kind: DdKind) -> &'static str {
    match kind {
        DdKind::Code => "PR",
        DdKind::Phase => "CP",
    }
}

/// `REF-SAT`, e.g. `G06-G10`.
pub fn pair_name(pair: &PairId) -> String {
    format!("{}-{}", pair.reference, pair.sat)
}

/// RMS and maximum |residual| of one series.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ResidualStats {
    /// Epochs with a residual.
    pub epochs: usize,
    /// RMS, m.
    pub rms_m: f64,
    /// Largest |residual|, m.
    pub max_m: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    n: usize,
    sum_sq: f64,
    max: f64,
}

impl Acc {
    fn push(&mut self, v: f64) {
        self.n += 1;
        self.sum_sq += v * v;
        self.max = self.max.max(v.abs());
    }
    fn stats(&self) -> Option<ResidualStats> {
        (self.n > 0).then(|| ResidualStats {
            epochs: self.n,
            rms_m: (self.sum_sq / self.n as f64).sqrt(),
            max_m: self.max,
        })
    }
}

/// Sort key of a series: frequency, observable, reference, satellite.
type SeriesKey = (u8, &'static str, PairId);

/// The final residual statistics per series `(pair, kind)` of one run (over every epoch where the pair has
/// a residual, fixed or float).
pub fn residual_stats(epochs: &[EpochRecord]) -> BTreeMap<(PairId, DdKind), ResidualStats> {
    let mut acc: BTreeMap<(PairId, DdKind), Acc> = BTreeMap::new();
    for e in epochs {
        for r in &e.residuals {
            acc.entry((r.pair, r.kind)).or_default().push(r.corrected_residual_m);
        }
    }
    acc.into_iter().filter_map(|(k, a)| a.stats().map(|s| (k, s))).collect()
}

/// One row of Table 2 or 3.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PairRow {
    /// `REF-SAT`, or `all` for the pooled row.
    pub pair: String,
    /// Standard strategy (null: the pair never appeared in that run).
    pub standard: Option<ResidualStats>,
    /// WAV strategy.
    pub wavelet: Option<ResidualStats>,
    /// Standard RMS / WAV RMS (the paper's reduction factor).
    pub ratio_rms: Option<f64>,
    /// Standard max / WAV max.
    pub ratio_max: Option<f64>,
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b > 0.0 && a.is_finite() => Some(a / b),
        _ => None,
    }
}

impl PairRow {
    fn new(pair: String, standard: Option<ResidualStats>, wavelet: Option<ResidualStats>) -> Self {
        PairRow {
            pair,
            standard,
            wavelet,
            ratio_rms: ratio(standard.map(|s| s.rms_m), wavelet.map(|s| s.rms_m)),
            ratio_max: ratio(standard.map(|s| s.max_m), wavelet.map(|s| s.max_m)),
        }
    }
}

/// Table 2 (PR) or 3 (CP) of one frequency.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PairTable {
    /// 2 (pseudorange) or 3 (carrier phase), as in the paper.
    pub table: u8,
    /// `L1`, `L2`, ...
    pub freq: String,
    /// `PR` or `CP`.
    pub observable: String,
    /// One row per pair (sorted by reference, then satellite), then the pooled row `all`.
    pub rows: Vec<PairRow>,
}

/// Tables 2 and 3 per frequency from the two runs' records.
pub fn pair_tables(standard: &[EpochRecord], wavelet: &[EpochRecord]) -> Vec<PairTable> {
    let s = residual_stats(standard);
    let w = residual_stats(wavelet);
    let mut series: BTreeMap<SeriesKey, (Option<ResidualStats>, Option<ResidualStats>)> = BTreeMap::new();
    for (stats, slot) in [(&s, 0), (&w, 1)] {
        for (&(pair, kind), st) in stats {
            let e = series.entry((pair.freq.band, kind_name(kind), pair)).or_default();
            if slot == 0 {
                e.0 = Some(*st);
            } else {
                e.1 = Some(*st);
            }
        }
    }
    // Pooled over all pairs of the table: Σv² / Σn over the records.
    let mut pooled: BTreeMap<(u8, &'static str), (Acc, Acc)> = BTreeMap::new();
    for (recs, slot) in [(standard, 0), (wavelet, 1)] {
        for e in recs {
            for r in &e.residuals {
                let p = pooled.entry((r.pair.freq.band, kind_name(r.kind))).or_default();
                if slot == 0 { &mut p.0 } else { &mut p.1 }.push(r.corrected_residual_m);
            }
        }
    }
    let mut tables: Vec<PairTable> = Vec::new();
    for ((band, obs, pair), (st, wv)) in series {
        let freq = format!("L{}", band as char);
        let need_new = !matches!(tables.last(), Some(t) if t.freq == freq && t.observable == obs);
        if need_new {
            tables.push(PairTable {
                table: if obs == "PR" { 2 } else { 3 },
                freq,
                observable: obs.to_string(),
                rows: Vec::new(),
            });
        }
        tables.last_mut().expect("pushed above").rows.push(PairRow::new(pair_name(&pair), st, wv));
    }
    for t in &mut tables {
        let band = t.freq.as_bytes()[1];
        let obs = if t.observable == "PR" { "PR" } else { "CP" };
        if let Some((a, b)) = pooled.get(&(band, obs)) {
            t.rows.push(PairRow::new("all".into(), a.stats(), b.stats()));
        }
    }
    // The paper's order: Table 2 (PR) before Table 3 (CP), frequencies within each.
    tables.sort_by(|a, b| (a.table, &a.freq).cmp(&(b.table, &b.freq)));
    tables
}

fn cell(v: Option<f64>, scale: f64, digits: usize) -> String {
    v.map(|x| format!("{:.*}", digits, x * scale)).unwrap_or_else(|| "–".into())
}

/// Tables 2 and 3 as Markdown: PR in metres, CP in millimetres.
pub fn tables_markdown(tables: &[PairTable], header: &[(String, String)]) -> String {
    let mut s = String::from("# DD residuals per pair: Standard vs WAV\n\n");
    for (k, v) in header {
        let _ = writeln!(s, "- {k}: {v}");
    }
    let _ = writeln!(s, "\n> {NOTE}\n");
    for t in tables {
        let (unit, scale, digits, what) = if t.observable == "PR" {
            ("m", 1.0, 3, "pseudorange (PR)")
        } else {
            ("mm", 1000.0, 2, "carrier phase (CP)")
        };
        let _ = writeln!(s, "## Table {}: {} DD residuals, {}\n", t.table, what, t.freq);
        let _ = writeln!(
            s,
            "| pair | epochs | Standard RMS ({unit}) | WAV RMS ({unit}) | ratio RMS | Standard max ({unit}) | WAV max ({unit}) | ratio max |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|");
        for r in &t.rows {
            let n = r.standard.or(r.wavelet).map(|x| x.epochs).unwrap_or(0);
            let name = if r.pair == "all" { "**all**".to_string() } else { r.pair.clone() };
            let _ = writeln!(
                s,
                "| {name} | {n} | {} | {} | {} | {} | {} | {} |",
                cell(r.standard.map(|x| x.rms_m), scale, digits),
                cell(r.wavelet.map(|x| x.rms_m), scale, digits),
                cell(r.ratio_rms, 1.0, 2),
                cell(r.standard.map(|x| x.max_m), scale, digits),
                cell(r.wavelet.map(|x| x.max_m), scale, digits),
                cell(r.ratio_max, 1.0, 2),
            );
        }
        s.push('\n');
    }
    s
}

/// `tables.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TablesFile {
    /// The caveat.
    pub note: &'static str,
    /// Residuals are the final a-posteriori float residuals, m.
    pub units: &'static str,
    /// Tables 2 and 3 per frequency.
    pub tables: Vec<PairTable>,
}

/// LOM statistics of one run (epochs with a finite statistic).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LomStats {
    /// Epochs with a LOM statistic.
    pub epochs: usize,
    /// Largest T.
    pub max: Option<f64>,
    /// Mean T.
    pub mean: Option<f64>,
    /// Share of those epochs with T above its critical value χ²_{q,α}/q.
    pub share_above_critical: Option<f64>,
}

/// LOM statistics of one run.
pub fn lom_stats(epochs: &[EpochRecord]) -> LomStats {
    let (mut n, mut sum, mut max, mut above) = (0usize, 0.0, f64::NEG_INFINITY, 0usize);
    for e in epochs.iter().filter(|e| e.lom.is_finite()) {
        n += 1;
        sum += e.lom;
        max = max.max(e.lom);
        if e.lom > e.lom_critical {
            above += 1;
        }
    }
    LomStats {
        epochs: n,
        max: (n > 0).then_some(max),
        mean: (n > 0).then(|| sum / n as f64),
        share_above_critical: (n > 0).then(|| above as f64 / n as f64),
    }
}

/// Baseline-length figures of one run (epochs with a solution).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BaselineStats {
    /// Epochs with a solution.
    pub epochs: usize,
    /// Mean estimated length |x̂ − base|, m.
    pub mean_m: Option<f64>,
    /// The known length (the last one used, for a moving truth), m.
    pub known_m: Option<f64>,
    /// RMS of (estimated − known), m, over the epochs with a known length.
    pub rms_discrepancy_m: Option<f64>,
    /// Largest |estimated − known|, m.
    pub max_discrepancy_m: Option<f64>,
}

/// Baseline-length figures: `known_m` overrides the truth's length `|truth(t) − base|`.
pub fn baseline_stats(
    epochs: &[EpochRecord],
    base_pos_m: &Ecef,
    truth: Option<&Truth>,
    known_m: Option<f64>,
) -> BaselineStats {
    let (mut n, mut sum, mut nk, mut sum_sq, mut max, mut last_known) = (0usize, 0.0, 0usize, 0.0, 0.0f64, None);
    for e in epochs.iter().filter(|e| e.has_solution()) {
        let bl = (e.pos_m - base_pos_m).norm();
        n += 1;
        sum += bl;
        let k = known_m.or_else(|| truth.and_then(|t| t.at(e.time)).map(|t| (t - base_pos_m).norm()));
        if let Some(k) = k {
            nk += 1;
            sum_sq += (bl - k).powi(2);
            max = max.max((bl - k).abs());
            last_known = Some(k);
        }
    }
    BaselineStats {
        epochs: n,
        mean_m: (n > 0).then(|| sum / n as f64),
        known_m: last_known,
        rms_discrepancy_m: (nk > 0).then(|| (sum_sq / nk as f64).sqrt()),
        max_discrepancy_m: (nk > 0).then_some(max),
    }
}

/// Which epochs an error figure covers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpochSet {
    /// Every epoch with a solution.
    All,
    /// Fixed epochs only.
    Fixed,
}

/// Position errors against the truth (ENU at the truth point): the crate's one error-figures type.
pub type TruthErrors = crate::summary::ErrorFigures;

/// The ENU error of `pos` against the truth at `t`, m ([`Truth::enu_error_m`] as an array).
pub fn enu_error_m(truth: &Truth, t: GpsTime, pos: &Ecef) -> Option<[f64; 3]> {
    truth.enu_error_m(t, pos).map(|e| [e.x, e.y, e.z])
}

/// Position errors of one run against the truth (None: no epoch with both), accumulated by
/// [`crate::summary::ErrorStats`] like every other error figure of the crate.
pub fn truth_errors(epochs: &[EpochRecord], truth: &Truth, set: EpochSet) -> Option<TruthErrors> {
    let mut stats = crate::summary::ErrorStats::default();
    for e in epochs.iter().filter(|e| e.has_solution()) {
        if set == EpochSet::Fixed && e.outcome != EpochOutcome::Fixed {
            continue;
        }
        if let Some(d) = truth.enu_error_m(e.time, &e.pos_m) {
            stats.push(&d);
        }
    }
    stats.figures()
}

/// The figures of one strategy.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StrategyReport {
    /// `standard` or `wavelet`.
    pub strategy: String,
    /// Epochs processed.
    pub epochs: usize,
    /// Epochs with a position.
    pub solutions: usize,
    /// Fixed epochs.
    pub fixed_epochs: usize,
    /// fixed_epochs / epochs.
    pub fix_rate: f64,
    /// Time from the first epoch to the first fix, s (null: never fixed).
    pub ttff_s: Option<f64>,
    /// Fixed epochs more than 5 cm (3D) from the truth (null without truth).
    pub wrong_fixes: Option<usize>,
    /// LOM statistics.
    pub lom: LomStats,
    /// Baseline-length discrepancy.
    pub baseline_length: BaselineStats,
    /// Errors against the truth over every solution (null without truth).
    pub truth_errors: Option<TruthErrors>,
    /// Errors against the truth over fixed epochs.
    pub truth_errors_fixed: Option<TruthErrors>,
}

/// The inputs of one strategy's report.
#[derive(Debug, Clone, Copy)]
pub struct StrategyInput<'a> {
    /// `standard` or `wavelet`.
    pub strategy: &'a str,
    /// Per-epoch records.
    pub epochs: &'a [EpochRecord],
}

/// The figures of one strategy from its records.
pub fn strategy_report(
    input: StrategyInput<'_>,
    base_pos_m: &Ecef,
    truth: Option<&Truth>,
    baseline_length_m: Option<f64>,
) -> StrategyReport {
    let e = input.epochs;
    let solutions = e.iter().filter(|x| x.has_solution()).count();
    let fixed_epochs = e.iter().filter(|x| x.outcome == EpochOutcome::Fixed).count();
    let ttff_s = match (e.first(), e.iter().find(|x| x.outcome == EpochOutcome::Fixed)) {
        (Some(a), Some(b)) => Some(b.time.diff_s(a.time)),
        _ => None,
    };
    let wrong_fixes = truth.map(|t| {
        e.iter()
            .filter(|x| x.outcome == EpochOutcome::Fixed)
            .filter_map(|x| enu_error_m(t, x.time, &x.pos_m))
            .filter(|d| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() > WRONG_FIX_THRESHOLD_M)
            .count()
    });
    StrategyReport {
        strategy: input.strategy.into(),
        epochs: e.len(),
        solutions,
        fixed_epochs,
        fix_rate: if e.is_empty() { 0.0 } else { fixed_epochs as f64 / e.len() as f64 },
        ttff_s,
        wrong_fixes,
        lom: lom_stats(e),
        baseline_length: baseline_stats(e, base_pos_m, truth, baseline_length_m),
        truth_errors: truth.and_then(|t| truth_errors(e, t, EpochSet::All)),
        truth_errors_fixed: truth.and_then(|t| truth_errors(e, t, EpochSet::Fixed)),
    }
}

/// What the truth says about WAV against Standard.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Verdict {
    /// WAV 3D RMS truth error / Standard's (< 1: WAV better), over every solution.
    pub truth_3d_rms_ratio: Option<f64>,
    /// WAV baseline-length RMS discrepancy / Standard's.
    pub baseline_rms_ratio: Option<f64>,
    /// Pooled residual RMS ratios Standard/WAV per table (`L1 PR`, ...): the paper's factors, not evidence.
    pub residual_rms_ratios: Vec<(String, Option<f64>)>,
    /// One sentence.
    pub statement: String,
}

/// The verdict from the two strategy reports and the tables.
pub fn verdict(standard: &StrategyReport, wavelet: &StrategyReport, tables: &[PairTable]) -> Verdict {
    let t_ratio = match (standard.truth_errors, wavelet.truth_errors) {
        (Some(a), Some(b)) if a.rms_3d_m > 0.0 => Some(b.rms_3d_m / a.rms_3d_m),
        _ => None,
    };
    let b_ratio = match (standard.baseline_length.rms_discrepancy_m, wavelet.baseline_length.rms_discrepancy_m) {
        (Some(a), Some(b)) if a > 0.0 => Some(b / a),
        _ => None,
    };
    let residual_rms_ratios = tables
        .iter()
        .map(|t| {
            let all = t.rows.iter().find(|r| r.pair == "all").and_then(|r| r.ratio_rms);
            (format!("{} {}", t.freq, t.observable), all)
        })
        .collect();
    let statement = match (t_ratio, b_ratio) {
        (Some(r), _) => {
            let (a, b) = (
                standard.truth_errors.map(|x| x.rms_3d_m).unwrap_or(f64::NAN),
                wavelet.truth_errors.map(|x| x.rms_3d_m).unwrap_or(f64::NAN),
            );
            let word = if r < 0.99 {
                "lowers the 3D RMS position error"
            } else if r > 1.01 {
                "raises the 3D RMS position error"
            } else {
                "leaves the 3D RMS position error unchanged (within 1 %)"
            };
            format!(
                "against the truth, WAV {word}: {:.2} cm (Standard) -> {:.2} cm (WAV), ratio {r:.3}",
                a * 100.0,
                b * 100.0
            )
        }
        (None, Some(r)) => {
            format!("no position truth; against the known baseline length WAV's RMS discrepancy is {r:.3} x Standard's")
        }
        (None, None) => "no truth and no known baseline length: nothing here shows whether WAV removed multipath \
                         (residual RMS ratios are not evidence)"
            .into(),
    };
    Verdict { truth_3d_rms_ratio: t_ratio, baseline_rms_ratio: b_ratio, residual_rms_ratios, statement }
}

/// `comparison.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// The caveat (residual RMS reduction is not proof).
    pub note: &'static str,
    /// What the truth says.
    pub verdict: Verdict,
    /// Standard strategy figures.
    pub standard: StrategyReport,
    /// WAV strategy figures.
    pub wavelet: StrategyReport,
    /// Tables 2 and 3 (as in `tables.json`).
    pub tables: Vec<PairTable>,
    /// The full run summaries (as `rtkwave solve --summary` writes them).
    pub summaries: [SolveSummary; 2],
}

impl Comparison {
    /// Builds the comparison from the two runs.
    pub fn new(
        standard: (&[EpochRecord], SolveSummary),
        wavelet: (&[EpochRecord], SolveSummary),
        base_pos_m: &Ecef,
        truth: Option<&Truth>,
        baseline_length_m: Option<f64>,
    ) -> Self {
        let s = strategy_report(
            StrategyInput { strategy: "standard", epochs: standard.0 },
            base_pos_m,
            truth,
            baseline_length_m,
        );
        let w = strategy_report(
            StrategyInput { strategy: "wavelet", epochs: wavelet.0 },
            base_pos_m,
            truth,
            baseline_length_m,
        );
        let tables = pair_tables(standard.0, wavelet.0);
        Comparison {
            note: NOTE,
            verdict: verdict(&s, &w, &tables),
            standard: s,
            wavelet: w,
            tables,
            summaries: [standard.1, wavelet.1],
        }
    }

    /// Pretty JSON with a final newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    }

    /// `tables.json`.
    pub fn tables_json(&self) -> String {
        let f = TablesFile { note: NOTE, units: "m", tables: self.tables.clone() };
        let mut s = serde_json::to_string_pretty(&f).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    }
}

fn opt_cm(v: Option<f64>) -> String {
    v.map(|x| format!("{:.2} cm", x * 100.0)).unwrap_or_else(|| "-".into())
}

impl std::fmt::Display for Comparison {
    /// The short comparison printed by `rtkwave compare`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "compare: Standard vs WAV")?;
        writeln!(f, "  {:<28} {:>18} {:>18}", "", "Standard", "WAV")?;
        let (s, w) = (&self.standard, &self.wavelet);
        let row = |f: &mut std::fmt::Formatter<'_>, name: &str, a: String, b: String| {
            writeln!(f, "  {name:<28} {a:>18} {b:>18}")
        };
        row(f, "fixed epochs", format!("{}/{}", s.fixed_epochs, s.epochs), format!("{}/{}", w.fixed_epochs, w.epochs))?;
        let ttff = |x: Option<f64>| x.map(|t| format!("{t:.0} s")).unwrap_or_else(|| "never".into());
        row(f, "time to first fix", ttff(s.ttff_s), ttff(w.ttff_s))?;
        row(
            f,
            "3D RMS error vs truth",
            opt_cm(s.truth_errors.map(|x| x.rms_3d_m)),
            opt_cm(w.truth_errors.map(|x| x.rms_3d_m)),
        )?;
        row(
            f,
            "  horizontal / vertical",
            format!(
                "{} / {}",
                opt_cm(s.truth_errors.map(|x| x.h_rms_m)).replace(" cm", ""),
                opt_cm(s.truth_errors.map(|x| x.v_rms_m))
            ),
            format!(
                "{} / {}",
                opt_cm(w.truth_errors.map(|x| x.h_rms_m)).replace(" cm", ""),
                opt_cm(w.truth_errors.map(|x| x.v_rms_m))
            ),
        )?;
        let wf = |x: Option<usize>| x.map(|n| n.to_string()).unwrap_or_else(|| "-".into());
        row(f, "wrong fixes (> 5 cm)", wf(s.wrong_fixes), wf(w.wrong_fixes))?;
        row(
            f,
            "baseline length RMS error",
            opt_cm(s.baseline_length.rms_discrepancy_m),
            opt_cm(w.baseline_length.rms_discrepancy_m),
        )?;
        let num = |x: Option<f64>, d: usize| x.map(|v| format!("{v:.*}", d)).unwrap_or_else(|| "-".into());
        row(
            f,
            "LOM max / mean",
            format!("{} / {}", num(s.lom.max, 2), num(s.lom.mean, 2)),
            format!("{} / {}", num(w.lom.max, 2), num(w.lom.mean, 2)),
        )?;
        row(
            f,
            "LOM above critical",
            num(s.lom.share_above_critical.map(|x| 100.0 * x), 1) + " %",
            num(w.lom.share_above_critical.map(|x| 100.0 * x), 1) + " %",
        )?;
        for (name, r) in &self.verdict.residual_rms_ratios {
            writeln!(f, "  residual RMS Standard/WAV {name}: {}", num(*r, 2))?;
        }
        writeln!(f, "  verdict: {}", self.verdict.statement)?;
        writeln!(f, "  note: residual RMS reduction is not proof of multipath removal; see comparison.json \"note\"")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rtkwave_core::SatId;
    use rtkwave_differencing::FreqId;

    fn sat(p: u8) -> SatId {
        format!("G{p:02}").parse().unwrap()
    }

    fn rec(t: f64, lom: f64, crit: f64, res: &[(u8, u8, DdKind, f64)]) -> EpochRecord {
        EpochRecord {
            time: GpsTime::from_seconds(t),
            outcome: EpochOutcome::Float,
            pos_m: Ecef::new(4789031.0, 176583.0, 4195015.0),
            float_pos_m: Ecef::new(4789031.0, 176583.0, 4195015.0),
            nsat: 5,
            ratio: 0.0,
            lom,
            lom_critical: crit,
            residuals: res
                .iter()
                .map(|&(r, s, kind, v)| ResidualRecord {
                    pair: PairId { reference: sat(r), sat: sat(s), freq: FreqId::GPS_L1 },
                    kind,
                    residual_m: v,
                    multipath_m: 0.0,
                    corrected_residual_m: v,
                    design: [0.0; 3],
                    ambiguity_m: 0.0,
                    slip: false,
                })
                .collect(),
        }
    }

    #[test]
    fn tables_by_hand() {
        use DdKind::*;
        let std = vec![
            rec(0.0, 1.0, 2.0, &[(6, 10, Code, 3.0), (6, 10, Phase, 0.004)]),
            rec(1.0, 3.0, 2.0, &[(6, 10, Code, -4.0), (6, 12, Code, 1.0)]),
        ];
        let wav = vec![rec(0.0, 0.5, 2.0, &[(6, 10, Code, 1.0)]), rec(1.0, f64::NAN, f64::NAN, &[(6, 10, Code, -1.0)])];
        let t = pair_tables(&std, &wav);
        assert_eq!(t.len(), 2);
        assert_eq!((t[0].table, t[0].observable.as_str()), (2, "PR"));
        let r = &t[0].rows[0];
        assert_eq!(r.pair, "G06-G10");
        // RMS of (3, −4) = √12.5; max 4; WAV RMS 1, max 1.
        assert!((r.standard.unwrap().rms_m - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(r.standard.unwrap().max_m, 4.0);
        assert!((r.ratio_rms.unwrap() - 12.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(t[0].rows[1].pair, "G06-G12");
        assert!(t[0].rows[1].wavelet.is_none() && t[0].rows[1].ratio_rms.is_none());
        // Pooled PR: (9 + 16 + 1)/3.
        let all = t[0].rows.last().unwrap();
        assert_eq!(all.pair, "all");
        assert!((all.standard.unwrap().rms_m - (26.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((t[1].table, t[1].rows[0].standard.unwrap().max_m), (3, 0.004));
        let l = lom_stats(&std);
        assert_eq!((l.epochs, l.max, l.mean, l.share_above_critical), (2, Some(3.0), Some(2.0), Some(0.5)));
        let l = lom_stats(&wav);
        assert_eq!((l.epochs, l.max), (1, Some(0.5)));
        let md = tables_markdown(&t, &[]);
        assert!(md.contains("## Table 2: pseudorange (PR) DD residuals, L1"), "{md}");
        assert!(md.contains("| G06-G10 | 2 | 3.536 | 1.000 | 3.54 | 4.000 | 1.000 | 4.00 |"), "{md}");
    }

    #[test]
    fn omc_moves_with_the_design_row() {
        let r = ResidualRecord {
            pair: PairId { reference: sat(1), sat: sat(2), freq: FreqId::GPS_L1 },
            kind: DdKind::Code,
            residual_m: 0.0,
            multipath_m: 0.25,
            corrected_residual_m: 0.5,
            design: [0.5, -0.5, 0.0],
            ambiguity_m: 0.0,
            slip: false,
        };
        let x = Ecef::new(1.0, 2.0, 3.0);
        assert_eq!(r.omc_m(&x, &x), 0.75);
        assert_eq!(r.omc_m(&x, &Ecef::new(0.0, 2.0, 3.0)), 1.25);
    }

    #[test]
    fn truth_and_baseline_figures() {
        let base = Ecef::new(4789013.0077, 176610.1555, 4195034.8091);
        let truth_pos = Ecef::new(4789031.3284, 176583.3954, 4195015.1071);
        let mut a = rec(0.0, 1.0, 2.0, &[]);
        a.pos_m = truth_pos + Ecef::new(0.03, 0.0, 0.04);
        let mut b = rec(1.0, 1.0, 2.0, &[]);
        b.pos_m = truth_pos;
        b.outcome = EpochOutcome::Fixed;
        let e = truth_errors(&[a.clone(), b.clone()], &Truth::Static(truth_pos), EpochSet::All).unwrap();
        // |d| = 5 cm at one epoch, 0 at the other: 3D RMS = 5/√2 cm, max 5 cm.
        assert!((e.rms_3d_m - 0.05 / 2f64.sqrt()).abs() < 1e-9, "{e:?}");
        assert!((e.max_3d_m - 0.05).abs() < 1e-9);
        let f = truth_errors(&[a.clone(), b.clone()], &Truth::Static(truth_pos), EpochSet::Fixed).unwrap();
        assert_eq!(f.epochs, 1);
        let known = (truth_pos - base).norm();
        let bl = baseline_stats(&[a.clone(), b], &base, Some(&Truth::Static(truth_pos)), None);
        let d = (a.pos_m - base).norm() - known;
        assert!((bl.rms_discrepancy_m.unwrap() - (d * d / 2.0).sqrt()).abs() < 1e-12);
        let bl = baseline_stats(&[a], &base, None, Some(37.0));
        assert!(bl.known_m == Some(37.0) && bl.rms_discrepancy_m.unwrap() > 0.9);
    }
}
