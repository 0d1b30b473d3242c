//! `rtkwave solve`: relative positioning of a rover against a base on a known point, from RINEX files to a
//! `.pos` trajectory (RTKLIB format) and a summary (printed and JSON).
//!
//! Steps: read the three files ([`load_inputs`]); take the base position (flag, geodetic flag or the base file's
//! header) and check it against the base's own single point positions (more than [`MAX_BASE_SPP_OFFSET_M`] away
//! is an error: a wrong base position biases every solution); match the epochs in time; run the [`Engine`]
//! epoch by epoch ([`run_engine`]); write the outputs atomically.

use crate::cli::parse_ecef;
use crate::config::{Config, Freq, Mode, MultipathMethod};
use crate::engine::{Engine, EpochSolution};
use crate::output::{commit, stage, Staged};
use crate::parsed_files::ParsedFiles;
use crate::pos::{self, PosRecord, Quality};
use crate::solve_summary::{SolveSummary, SummaryBuilder};
use crate::truth::Truth;
use crate::Error;
use clap::Args;
use rtkwave_core::{Ecef, Geodetic};
use rtkwave_differencing::match_epochs;
use rtkwave_orbit::{EphemerisStore, SppConfig, SppSolver};
use rtkwave_rinex_io::{NavFile, ObsFile};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A base position further than this from the base's own single point solution is rejected, m.
pub const MAX_BASE_SPP_OFFSET_M: f64 = 100.0;

/// The inputs and processing options shared by `solve` and `compare` (same flag names in both).
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// Rover observation file (RINEX 2.1x/3.0x, plain, .gz or CRINEX).
    #[arg(long, value_name = "FILE")]
    pub rover: PathBuf,
    /// Base observation file.
    #[arg(long, value_name = "FILE")]
    pub base: PathBuf,
    /// GPS navigation file (RINEX 2/3).
    #[arg(long, value_name = "FILE")]
    pub nav: PathBuf,
    /// Base antenna position, ECEF m: X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_ecef, allow_hyphen_values = true)]
    pub base_pos: Option<Ecef>,
    /// Base antenna position, geodetic: LAT,LON,H (degrees, degrees, m).
    #[arg(long, value_name = "LAT,LON,H", value_parser = parse_llh, allow_hyphen_values = true)]
    pub base_pos_llh: Option<Ecef>,
    /// Take the base position from the base file's APPROX POSITION XYZ header line.
    #[arg(long)]
    pub base_pos_header: bool,
    /// Rover dynamics (overrides the config file).
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Frequencies (overrides the config file).
    #[arg(long, value_enum)]
    pub freq: Option<FreqArg>,
    /// Elevation mask, degrees (overrides the config file).
    #[arg(long, value_name = "DEG")]
    pub elev_mask: Option<f64>,
    /// Ratio-test threshold (overrides the config file).
    #[arg(long, value_name = "RATIO")]
    pub ratio: Option<f64>,
    /// Fix-and-hold (overrides the config file).
    #[arg(long)]
    pub fix_and_hold: bool,
    /// Wavelet options (the WAV strategy).
    #[command(flatten)]
    pub wav: WaveletArgs,
    /// Options as TOML (see `rtkwave::config`); flags override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Static rover truth, ECEF m: X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_ecef, allow_hyphen_values = true)]
    pub truth: Option<Ecef>,
    /// Rover truth trajectory CSV (week, tow, x, y, z columns).
    #[arg(long, value_name = "FILE")]
    pub truth_csv: Option<PathBuf>,
    /// Known baseline length, m (for the baseline-length discrepancy; default: from the truth).
    #[arg(long, value_name = "M")]
    pub baseline_length: Option<f64>,
}

/// Arguments of `rtkwave solve`.
#[derive(Debug, Clone, Args)]
pub struct SolveArgs {
    /// Inputs and processing options.
    #[command(flatten)]
    pub run: RunArgs,
    /// Multipath correction (overrides the config file).
    #[arg(long, value_enum)]
    pub multipath: Option<MultipathArg>,
    /// Output trajectory, RTKLIB .pos format.
    #[arg(long, value_name = "OUT.pos")]
    pub out: PathBuf,
    /// Summary as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,
    /// Per-epoch diagnostics: `.csv` for CSV, anything else JSON lines.
    #[arg(long, value_name = "FILE")]
    pub diag: Option<PathBuf>,
}

/// The wavelet flags shared by `solve` and `compare` (override the config file's `[multipath]`).
#[derive(Debug, Clone, Default, Args)]
pub struct WaveletArgs {
    /// Wavelet name in PyWavelets' spelling (rbio3.5, bior3.5, db4, ...).
    #[arg(long, value_name = "NAME")]
    pub wavelet: Option<String>,
    /// Wavelet window length τ, epochs (>= 4).
    #[arg(long, value_name = "EPOCHS")]
    pub tau: Option<usize>,
    /// Wavelet decomposition levels.
    #[arg(long, value_name = "N")]
    pub levels: Option<usize>,
    /// Wavelet boundary mode (periodization, symmetric, reflect, zero, constant, smooth).
    #[arg(long, value_name = "MODE")]
    pub boundary: Option<String>,
    /// Threshold rule (universal-hard, universal-soft, level-dependent-hard, level-dependent-soft).
    #[arg(long, value_name = "RULE")]
    pub threshold: Option<String>,
    /// Wavelet window: paper (k−τ+1..k) or causal (k−τ..k−1 with a one-step extrapolation).
    #[arg(long, value_name = "paper|causal")]
    pub window: Option<String>,
    /// Residuals feeding the wavelet series: fixed (against the fixed solution, correcting the next epoch) or
    /// float (the paper's literal step: float residuals correcting the same epoch).
    #[arg(long, value_name = "fixed|float|cmc")]
    pub wav_residuals: Option<String>,
    /// Wavelet code weighting: inflate each code DD's variance by its persistent (wavelet low-frequency)
    /// float residual (`multipath.code_weighting`).
    #[arg(long, value_name = "on|off")]
    pub wav_code_weighting: Option<OnOff>,
}

/// `on` / `off` flag values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

impl WaveletArgs {
    /// Applies the flags given over `mp`.
    pub fn apply(&self, mp: &mut crate::config::MultipathConfig) {
        if let Some(w) = &self.wavelet {
            mp.wavelet = w.clone();
        }
        if let Some(t) = self.tau {
            mp.tau = t;
        }
        if let Some(l) = self.levels {
            mp.levels = l;
        }
        if let Some(b) = &self.boundary {
            mp.boundary = b.clone();
        }
        if let Some(t) = &self.threshold {
            mp.threshold = t.clone();
        }
        if let Some(w) = &self.window {
            mp.window = w.clone();
        }
        if let Some(r) = &self.wav_residuals {
            mp.residuals = r.clone();
        }
        if let Some(w) = self.wav_code_weighting {
            mp.code_weighting = w == OnOff::On;
        }
    }
}

/// `--mode` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModeArg {
    /// One position for the session.
    Static,
    /// Position re-initialised every epoch.
    Kinematic,
    /// Constant-velocity dynamics.
    ConstantVelocity,
}

/// `--freq` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FreqArg {
    /// GPS L1.
    L1,
    /// GPS L1 + L2.
    L1l2,
}

/// `--multipath` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MultipathArg {
    /// Standard strategy.
    None,
    /// Wavelet (WAV) strategy.
    Wavelet,
}

/// Parses `LAT,LON,H` (degrees, degrees, metres) into ECEF.
pub fn parse_llh(s: &str) -> Result<Ecef, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected LAT,LON,H (degrees, degrees, metres), got {s:?}"));
    }
    let v: Vec<f64> = parts
        .iter()
        .map(|p| p.parse::<f64>().map_err(|_| format!("{p:?} is not a number")))
        .collect::<Result<_, _>>()?;
    if !(-90.0..=90.0).contains(&v[0]) || !(-180.0..=360.0).contains(&v[1]) || !(-1000.0..1e5).contains(&v[2]) {
        return Err(format!("{s:?} is not a latitude, longitude and height on the ground"));
    }
    Ok(Geodetic::from_degrees(v[0], v[1], v[2]).to_ecef())
}

impl RunArgs {
    /// The configuration: the TOML file (if any) with the flags applied over it.
    pub fn config(&self, multipath: Option<MultipathArg>) -> Result<Config, Error> {
        let mut cfg = match &self.config {
            Some(p) => Config::load(p).map_err(|e| Error::Argument(e.to_string()))?,
            None => Config::default(),
        };
        if let Some(m) = self.mode {
            cfg.mode = match m {
                ModeArg::Static => Mode::Static,
                ModeArg::Kinematic => Mode::Kinematic,
                ModeArg::ConstantVelocity => Mode::ConstantVelocity,
            };
        }
        if let Some(f) = self.freq {
            cfg.freq = match f {
                FreqArg::L1 => Freq::L1,
                FreqArg::L1l2 => Freq::L1l2,
            };
        }
        if let Some(e) = self.elev_mask {
            cfg.elev_mask_deg = e;
        }
        if let Some(r) = self.ratio {
            cfg.ambiguity.ratio_threshold = r;
        }
        if self.fix_and_hold {
            cfg.ambiguity.fix_and_hold = true;
        }
        if let Some(m) = multipath {
            cfg.multipath.method = match m {
                MultipathArg::None => MultipathMethod::None,
                MultipathArg::Wavelet => MultipathMethod::Wavelet,
            };
        }
        self.wav.apply(&mut cfg.multipath);
        cfg.validate().map_err(|e| Error::Argument(e.to_string()))?;
        Ok(cfg)
    }
}

impl SolveArgs {
    /// The configuration: the TOML file (if any) with the flags applied over it.
    pub fn config(&self) -> Result<Config, Error> {
        self.run.config(self.multipath)
    }
}

/// Everything read from the files.
#[derive(Debug)]
pub struct SolveInputs {
    /// Rover observations (shared with other runs of a batch that name the same file).
    pub rover: Arc<ObsFile>,
    /// Base observations (shared likewise).
    pub base: Arc<ObsFile>,
    /// Navigation data (shared likewise).
    pub nav: Arc<NavFile>,
    /// Base antenna position, ECEF m.
    pub base_pos_m: Ecef,
    /// Rover truth, if any.
    pub truth: Option<Truth>,
    /// Warnings gathered while reading.
    pub warnings: Vec<String>,
}

/// Reads the files named by `args` and settles the base position and the truth.
pub fn load_inputs(args: &SolveArgs) -> Result<SolveInputs, Error> {
    load_inputs_with(args, &ParsedFiles::none())
}

/// [`load_inputs`], taking the files `parsed` holds from it instead of reading them again (`rtkwave batch`).
pub fn load_inputs_with(args: &SolveArgs, parsed: &ParsedFiles) -> Result<SolveInputs, Error> {
    let rover = parsed.obs(&args.run.rover)?;
    let base = parsed.obs(&args.run.base)?;
    let nav = parsed.nav(&args.run.nav)?;
    let mut warnings = Vec::new();
    for (file, w) in
        rover.warnings.iter().map(|w| (&args.run.rover, w)).chain(base.warnings.iter().map(|w| (&args.run.base, w)))
    {
        warnings.push(format!("{}: {w}", file.display()));
    }
    let base_pos_m =
        match (args.run.base_pos, args.run.base_pos_llh, args.run.base_pos_header) {
            (Some(p), _, _) | (None, Some(p), _) => p,
            (None, None, true) => {
                base.header.approx_position_m.filter(|p| (6.0e6..7.0e6).contains(&p.norm())).ok_or_else(|| {
                    Error::Argument(format!(
                        "{}: --base-pos-header given but the header has no usable APPROX POSITION XYZ",
                        args.run.base.display()
                    ))
                })?
            }
            (None, None, false) => return Err(Error::Argument(
                "the base position is missing: give --base-pos X,Y,Z, --base-pos-llh LAT,LON,H or --base-pos-header"
                    .into(),
            )),
        };
    let truth = match (&args.run.truth, &args.run.truth_csv) {
        (Some(p), _) => Some(Truth::Static(*p)),
        (None, Some(path)) => Some(Truth::from_csv(path).map_err(|e| Error::Argument(e.to_string()))?),
        (None, None) => None,
    };
    Ok(SolveInputs { rover, base, nav, base_pos_m, truth, warnings })
}

/// The median offset of the base position from the base's own single point positions over its first epochs, m.
pub fn base_spp_offset_m(base: &ObsFile, store: &EphemerisStore, nav: &NavFile, base_pos_m: &Ecef) -> Option<f64> {
    let mut solver = SppSolver::new(SppConfig::default());
    let mut offsets: Vec<f64> = base
        .epochs
        .iter()
        .take(30)
        .filter_map(|e| solver.solve(e, store, nav.klobuchar.as_ref(), Some(base_pos_m)).ok())
        .map(|s| (s.pos_m - base_pos_m).norm())
        .collect();
    if offsets.is_empty() {
        return None;
    }
    offsets.sort_by(f64::total_cmp);
    Some(offsets[offsets.len() / 2])
}

/// The result of a run: per-epoch records and the summary.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The .pos records of the epochs with a solution.
    pub records: Vec<PosRecord>,
    /// The summary.
    pub summary: SolveSummary,
}

/// Runs the engine over the matched epochs of `inputs` with `cfg`; `on_epoch` sees every epoch's solution
/// (diagnostics). Errors: no ephemeris, wrong base position, no common epochs.
pub fn run_engine(
    inputs: &SolveInputs,
    cfg: &Config,
    files: [String; 3],
    baseline_length_m: Option<f64>,
    mut on_epoch: impl FnMut(&EpochSolution, &Engine),
) -> Result<RunResult, Error> {
    let n_records = inputs.nav.ephemerides.len();
    let store = EphemerisStore::new(inputs.nav.ephemerides.clone());
    if store.is_empty() {
        return Err(Error::NoEphemerides {
            path: PathBuf::from(&files[2]),
            records: n_records,
            invalid: store.dropped_invalid(),
        });
    }
    if let Some(off) = base_spp_offset_m(&inputs.base, &store, &inputs.nav, &inputs.base_pos_m) {
        if off > MAX_BASE_SPP_OFFSET_M {
            return Err(Error::Argument(format!(
                "{}: the base position given is {off:.0} m from the base's own single point position (more than \
                 {MAX_BASE_SPP_OFFSET_M} m): check --base-pos (ECEF metres X,Y,Z) and that base and rover files \
                 are not swapped",
                files[1]
            )));
        }
    }
    let base_times: Vec<_> = inputs.base.epochs.iter().map(|e| e.time).collect();
    let rover_times: Vec<_> = inputs.rover.epochs.iter().map(|e| e.time).collect();
    let interval = inputs.rover.header.interval_s.unwrap_or(1.0).max(0.01);
    let mut matches = Vec::new();
    match_epochs(&base_times, &rover_times, (0.5 * interval).min(0.5), &mut matches);
    if matches.is_empty() {
        return Err(Error::Argument(format!(
            "no common epochs: rover {} ({} epochs) and base {} ({} epochs) do not overlap in time",
            files[0],
            rover_times.len(),
            files[1],
            base_times.len()
        )));
    }
    let mut engine = Engine::new(cfg.clone(), store, inputs.nav.klobuchar, inputs.base_pos_m)
        .map_err(|e| Error::Argument(e.to_string()))?;
    let mut builder = SummaryBuilder::new(inputs.base_pos_m, inputs.truth.clone(), baseline_length_m);
    let mut records = Vec::with_capacity(matches.len());
    for (j, m) in matches.iter().enumerate() {
        // the next epoch's records on their way into the cache while this one is processed (`ObsEpoch::prefetch`)
        if let Some(next) = matches.get(j + 1) {
            inputs.base.epochs[next.base_index].prefetch();
            inputs.rover.epochs[next.rover_index].prefetch();
        }
        engine.process(&inputs.base.epochs[m.base_index], &inputs.rover.epochs[m.rover_index]);
        let sol = engine.solution();
        builder.push(sol);
        if sol.has_solution() {
            records.push(PosRecord {
                time: sol.time,
                pos_m: sol.pos_m,
                cov_ecef_m2: sol.cov_ecef_m2,
                quality: if sol.outcome == crate::engine::EpochOutcome::Fixed {
                    Quality::Fixed
                } else {
                    Quality::Float
                },
                nsat: sol.nsat,
                age_s: m.offset_s.abs(),
                ratio: sol.ratio,
            });
        }
        on_epoch(sol, &engine);
    }
    let strategy = match cfg.multipath.method {
        MultipathMethod::None => "standard",
        MultipathMethod::Wavelet => "wavelet",
    };
    let mut warnings = inputs.warnings.clone();
    if matches.len() < rover_times.len() {
        warnings.push(format!(
            "{} of {} rover epochs have no base epoch within {:.3} s",
            rover_times.len() - matches.len(),
            rover_times.len(),
            (0.5 * interval).min(0.5)
        ));
    }
    let summary = builder.finish(strategy, files, cfg.echo(), warnings);
    Ok(RunResult { records, summary })
}

/// The .pos text of a run.
pub fn pos_text(options: &[(String, String)], records: &[PosRecord]) -> String {
    let mut s = pos::header(options);
    s.reserve(records.len() * 160);
    for r in records {
        pos::write_record(&mut s, r);
    }
    s
}

fn display(p: &Path) -> String {
    p.display().to_string()
}

/// Runs `rtkwave solve` (module docs).
pub fn run(args: &SolveArgs) -> Result<SolveSummary, Error> {
    let (summary, _inputs, staged) = run_with_inputs(args, &ParsedFiles::none())?;
    commit(staged)?;
    Ok(summary)
}

/// [`run`] with the outputs staged (`output::stage`) rather than in place: the caller commits them
/// (`output::commit`), e.g. on another thread, as `rtkwave batch` does so that its workers do not wait for
/// the disk.
pub fn run_staged(args: &SolveArgs) -> Result<(SolveSummary, Vec<Staged>), Error> {
    run_staged_with(args, &ParsedFiles::none())
}

/// [`run_staged`] with the input files `parsed` holds taken from it ([`load_inputs_with`]).
pub fn run_staged_with(args: &SolveArgs, parsed: &ParsedFiles) -> Result<(SolveSummary, Vec<Staged>), Error> {
    let (summary, _inputs, staged) = run_with_inputs(args, parsed)?;
    Ok((summary, staged))
}

/// [`run`] for a process that exits right after it (the `rtkwave solve` binary): the parsed input — two
/// observation files as tens of thousands of small allocations — is left to the operating system instead of
/// being freed one allocation at a time (≈ 3 % of the CPU of a 1 h L1+L2 run). Outputs are written and
/// closed before it returns, as with [`run`].
pub fn run_for_exit(args: &SolveArgs) -> Result<SolveSummary, Error> {
    let (summary, inputs, staged) = run_with_inputs(args, &ParsedFiles::none())?;
    std::mem::forget(inputs);
    commit(staged)?;
    Ok(summary)
}

/// The run, its inputs and its outputs staged (not yet committed).
fn run_with_inputs(args: &SolveArgs, parsed: &ParsedFiles) -> Result<(SolveSummary, SolveInputs, Vec<Staged>), Error> {
    let cfg = args.config()?;
    let inputs = load_inputs_with(args, parsed)?;
    let files = [display(&args.run.rover), display(&args.run.base), display(&args.run.nav)];
    let mut diag = args.diag.as_ref().map(|p| crate::diag::DiagWriter::new(p));
    let result = run_engine(&inputs, &cfg, files, args.run.baseline_length, |sol, engine| {
        if let Some(d) = diag.as_mut() {
            d.push(sol, engine);
        }
    })?;
    let mut options = vec![
        (
            "inp file".to_string(),
            format!(
                "{} (rover), {} (base), {}",
                args.run.rover.display(),
                args.run.base.display(),
                args.run.nav.display()
            ),
        ),
        ("ref pos".to_string(), {
            let g = Geodetic::from_ecef(&inputs.base_pos_m);
            format!("{:.9} {:.9} {:.4}", g.lat_rad.to_degrees(), g.lon_rad.to_degrees(), g.height_m)
        }),
    ];
    options.extend(cfg.echo());
    let mut staged = vec![stage(&args.out, pos_text(&options, &result.records).as_bytes())?];
    if let Some(p) = &args.summary {
        staged.push(stage(p, result.summary.to_json().as_bytes())?);
    }
    if let (Some(d), Some(p)) = (diag, &args.diag) {
        staged.push(stage(p, d.finish().as_bytes())?);
    }
    Ok((result.summary, inputs, staged))
}
