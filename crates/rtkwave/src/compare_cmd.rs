//! `rtkwave compare`: the Standard and WAV strategies on the same data, side by side.
//!
//! The three files are read once ([`crate::solve_cmd::load_inputs`]); the two strategies run on them at the same
//! time (one thread each, [`crate::solve_cmd::run_engine`]), with the same options except `multipath`. Written into
//! `--out-dir`: `tables.md` and `tables.json` (the paper's Tables 2 and 3), `comparison.json` (both summaries,
//! LOM, baseline length, time to first fix, truth errors, the verdict and the caveat `note`), `standard.pos` and
//! `wavelet.pos`, the figures ([`crate::plots`]) and, with `--diag csv|jsonl`, both runs' per-epoch diagnostics
//! (`standard.diag.csv`, `wavelet.diag.csv`, or `.jsonl`) in the format of `rtkwave solve --diag`.

use crate::config::Config;
use crate::diag::DiagWriter;
use crate::output::write_atomic;
use crate::plots::{self, Format, PlotInput};
use crate::progress::Progress;
use crate::report::{tables_markdown, Comparison, EpochRecord};
use crate::solve_cmd::{
    load_inputs, pos_text, run_engine, MultipathArg, RunArgs, RunResult, SolveArgs, SolveInputs, WaveletArgs,
};
use crate::Error;
use clap::{Args, ValueEnum};
use rtkwave_core::{Ecef, Geodetic};
use std::path::{Path, PathBuf};

/// `--diag` values of `compare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DiagFormat {
    /// One CSV row per epoch and pair (values to 1e-6).
    Csv,
    /// One JSON object per epoch (full precision).
    Jsonl,
}

/// `--plots` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlotsArg {
    /// PNG and SVG.
    Both,
    /// PNG only.
    Png,
    /// SVG only.
    Svg,
    /// No figures.
    None,
}

/// Arguments of `rtkwave compare` (the flags of `rtkwave solve` without `--multipath`, `--out` and `--diag FILE`).
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// Inputs and processing options (as `rtkwave solve`).
    #[command(flatten)]
    pub run: RunArgs,
    /// Output folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out_dir: PathBuf,
    /// The comparison (as `comparison.json`) also written here.
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,
    /// Write both runs' per-epoch diagnostics into the output folder.
    #[arg(long, value_enum, value_name = "csv|jsonl")]
    pub diag: Option<DiagFormat>,
    /// Figure formats.
    #[arg(long, value_enum, default_value_t = PlotsArg::Both)]
    pub plots: PlotsArg,
}

impl CompareArgs {
    /// Arguments with the command line's defaults for the required values.
    pub fn new(
        rover: impl Into<PathBuf>,
        base: impl Into<PathBuf>,
        nav: impl Into<PathBuf>,
        out_dir: impl Into<PathBuf>,
    ) -> Self {
        CompareArgs {
            run: RunArgs {
                rover: rover.into(),
                base: base.into(),
                nav: nav.into(),
                base_pos: None,
                base_pos_llh: None,
                base_pos_header: false,
                mode: None,
                freq: None,
                elev_mask: None,
                ratio: None,
                fix_and_hold: false,
                wav: WaveletArgs::default(),
                config: None,
                truth: None,
                truth_csv: None,
                baseline_length: None,
            },
            out_dir: out_dir.into(),
            summary: None,
            diag: None,
            plots: PlotsArg::Both,
        }
    }

    /// The `solve` arguments of one strategy (`out` and `diag` are not used by compare).
    pub fn solve_args(&self, multipath: MultipathArg) -> SolveArgs {
        SolveArgs {
            run: self.run.clone(),
            multipath: Some(multipath),
            out: self.out_dir.join(strategy_name(multipath)).with_extension("pos"),
            summary: None,
            diag: None,
        }
    }

    /// The configurations of the two runs (Standard, WAV).
    pub fn configs(&self) -> Result<(Config, Config), Error> {
        Ok((self.solve_args(MultipathArg::None).config()?, self.solve_args(MultipathArg::Wavelet).config()?))
    }

    fn formats(&self) -> &'static [Format] {
        match self.plots {
            PlotsArg::Both => &[Format::Png, Format::Svg],
            PlotsArg::Png => &[Format::Png],
            PlotsArg::Svg => &[Format::Svg],
            PlotsArg::None => &[],
        }
    }
}

/// `standard` or `wavelet`: file stem of a strategy's outputs.
pub fn strategy_name(m: MultipathArg) -> &'static str {
    match m {
        MultipathArg::None => "standard",
        MultipathArg::Wavelet => "wavelet",
    }
}

/// One strategy's run as kept by compare.
#[derive(Debug, Clone)]
pub struct StrategyRun {
    /// The .pos records and the summary.
    pub result: RunResult,
    /// Every epoch's record.
    pub epochs: Vec<EpochRecord>,
    /// The configuration used.
    pub config: Config,
}

/// The outcome of `rtkwave compare`.
#[derive(Debug, Clone)]
pub struct CompareRun {
    /// The report (`comparison.json`).
    pub comparison: Comparison,
    /// Standard run.
    pub standard: StrategyRun,
    /// WAV run.
    pub wavelet: StrategyRun,
    /// Files written, in order.
    pub written: Vec<PathBuf>,
}

fn run_one(
    inputs: &SolveInputs,
    cfg: Config,
    files: [String; 3],
    baseline_length_m: Option<f64>,
    diag: Option<DiagFormat>,
    progress: &Progress,
) -> Result<(StrategyRun, Option<String>), Error> {
    let mut epochs = Vec::with_capacity(inputs.rover.epochs.len());
    let mut writer = diag.map(|d| {
        DiagWriter::new(Path::new(match d {
            DiagFormat::Csv => "x.csv",
            DiagFormat::Jsonl => "x.jsonl",
        }))
    });
    let result = run_engine(inputs, &cfg, files, baseline_length_m, |sol, engine| {
        epochs.push(EpochRecord::from_solution(sol, engine));
        if let Some(w) = writer.as_mut() {
            w.push(sol, engine);
        }
        progress.inc(1);
    })?;
    Ok((StrategyRun { result, epochs, config: cfg }, writer.map(DiagWriter::finish)))
}

/// The `.pos` header options of a run (as `rtkwave solve` writes them).
fn pos_options(args: &CompareArgs, base_pos_m: &Ecef, cfg: &Config) -> Vec<(String, String)> {
    let g = Geodetic::from_ecef(base_pos_m);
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
        (
            "ref pos".to_string(),
            format!("{:.9} {:.9} {:.4}", g.lat_rad.to_degrees(), g.lon_rad.to_degrees(), g.height_m),
        ),
    ];
    options.extend(cfg.echo());
    options
}

/// Runs both strategies on already loaded inputs (tests change the observations in memory) and writes the
/// outputs (module docs).
pub fn run_with_inputs(args: &CompareArgs, inputs: &SolveInputs, progress: &Progress) -> Result<CompareRun, Error> {
    let (cfg_std, cfg_wav) = args.configs()?;
    std::fs::create_dir_all(&args.out_dir).map_err(|source| Error::Write { path: args.out_dir.clone(), source })?;
    let files =
        [args.run.rover.display().to_string(), args.run.base.display().to_string(), args.run.nav.display().to_string()];
    let (std_run, wav_run) = std::thread::scope(|s| {
        let (f1, f2) = (files.clone(), files.clone());
        let (c1, c2) = (cfg_std.clone(), cfg_wav.clone());
        let h = s.spawn(move || run_one(inputs, c2, f2, args.run.baseline_length, args.diag, progress));
        let a = run_one(inputs, c1, f1, args.run.baseline_length, args.diag, progress);
        let b = h.join().unwrap_or_else(|_| Err(Error::Argument("the WAV run panicked".into())));
        (a, b)
    });
    let (standard, std_diag) = std_run?;
    let (wavelet, wav_diag) = wav_run?;
    progress.finish();

    let dir = &args.out_dir;
    let mut written = Vec::new();
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), Error> {
        let p = dir.join(name);
        write_atomic(&p, bytes)?;
        written.push(p);
        Ok(())
    };
    for (name, run) in [("standard.pos", &standard), ("wavelet.pos", &wavelet)] {
        let options = pos_options(args, &inputs.base_pos_m, &run.config);
        put(name, pos_text(&options, &run.result.records).as_bytes())?;
    }
    let comparison = Comparison::new(
        (&standard.epochs, standard.result.summary.clone()),
        (&wavelet.epochs, wavelet.result.summary.clone()),
        &inputs.base_pos_m,
        inputs.truth.as_ref(),
        args.run.baseline_length,
    );
    let header: Vec<(String, String)> = vec![
        ("rover".into(), args.run.rover.display().to_string()),
        ("base".into(), args.run.base.display().to_string()),
        ("Standard options".into(), option_line(&cfg_std)),
        ("WAV options".into(), option_line(&cfg_wav)),
        (
            "residuals".into(),
            "final a-posteriori float DD residuals of every epoch with the pair (Standard: the update; WAV: the \
             re-run with corrected observables)"
                .into(),
        ),
    ];
    put("tables.md", tables_markdown(&comparison.tables, &header).as_bytes())?;
    put("tables.json", comparison.tables_json().as_bytes())?;
    let json = comparison.to_json();
    put("comparison.json", json.as_bytes())?;
    if let (Some(d), Some(sd), Some(wd)) = (args.diag, std_diag, wav_diag) {
        let ext = match d {
            DiagFormat::Csv => "csv",
            DiagFormat::Jsonl => "jsonl",
        };
        put(&format!("standard.diag.{ext}"), sd.as_bytes())?;
        put(&format!("wavelet.diag.{ext}"), wd.as_bytes())?;
    }
    if let Some(p) = &args.summary {
        write_atomic(p, json.as_bytes())?;
        written.push(p.clone());
    }
    let input = PlotInput {
        standard: &standard.epochs,
        wavelet: &wavelet.epochs,
        base_pos_m: inputs.base_pos_m,
        truth: inputs.truth.as_ref(),
        baseline_length_m: args.run.baseline_length,
    };
    let formats = args.formats();
    if !formats.is_empty() {
        written.extend(plots::write_figures(dir, &plots::all_figures(&input), formats)?);
    }
    Ok(CompareRun { comparison, standard, wavelet, written })
}

fn option_line(cfg: &Config) -> String {
    cfg.echo().into_iter().map(|(k, v)| format!("{k}: {v}")).collect::<Vec<_>>().join("; ")
}

/// Runs `rtkwave compare` (module docs): reads the files once, then [`run_with_inputs`]. `make_progress` gets
/// the number of engine steps (two per rover epoch) and returns the progress display to use (the binary draws a
/// bar on a terminal; library callers pass `|_| Progress::hidden()`).
pub fn run(args: &CompareArgs, make_progress: impl FnOnce(u64) -> Progress) -> Result<CompareRun, Error> {
    args.configs()?;
    let inputs = load_inputs(&args.solve_args(MultipathArg::None))?;
    let progress = make_progress(2 * inputs.rover.epochs.len() as u64);
    run_with_inputs(args, &inputs, &progress)
}
