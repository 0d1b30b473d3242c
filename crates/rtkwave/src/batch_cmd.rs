//! `rtkwave batch MANIFEST.toml`: many baselines (each a rover, a base, a navigation file and options)
//! processed in parallel with rayon, one `rtkwave solve` run per baseline, and one combined table.
//!
//! Manifest (TOML; relative paths are relative to the manifest's directory):
//!
//! ```toml
//! [defaults]                 # optional: options every baseline starts from
//! freq = "l1l2"
//! multipath = "wavelet"
//!
//! [[baseline]]
//! name = "upc"               # names the outputs <out-dir>/<name>.pos and <name>.json (unique)
//! rover = "UPC20770.11o.gz"
//! base = "UPC10770.11o.gz"
//! nav = "brdc0770.11n"
//! base_pos = [4789013.0077, 176610.1555, 4195034.8091]   # or base_pos_llh = [lat, lon, h], or base_pos_header = true
//! truth = [4789031.3284, 176583.3954, 4195015.1071]      # optional; or truth_csv = "truth.csv"
//! mode = "kinematic"         # optional: static, kinematic, constant-velocity
//! freq = "l1"                # optional: l1, l1l2
//! multipath = "none"         # optional: none, wavelet
//! config = "options.toml"    # optional: a `solve --config` file
//! elev_mask = 15.0           # optional, degrees; also ratio, fix_and_hold, tau, wavelet, baseline_length
//! ```
//!
//! Each baseline becomes the command line of `rtkwave solve` and goes through the same parser and checks, so a
//! baseline behaves exactly as the single run would. The threads are rayon's global pool
//! (`RAYON_NUM_THREADS`, default one per core) or `--threads N`; baselines start longest first (estimated from
//! the file sizes and options) and each thread takes the next one when it is free. A failing baseline does not stop the others:
//! it is reported in its row of the table and the command fails at the end.
//!
//! Inputs: a file that several baselines name (typically the base station's observation file and the
//! navigation file, shared by many rovers) is parsed once, before the baselines start, all such files in
//! parallel ([`crate::parsed_files`]); the baselines use the parsed value, so their outputs are those of separate
//! runs byte for byte. Files named once are read by their own baseline.
//!
//! Outputs: each worker stages a baseline's `.pos` and summary (`output::stage`) and hands them to a committer
//! thread (`output::commit`: fsync, rename, directory sync) as soon as the baseline is done, so no worker waits
//! for the disk. On this machine's ext4 the fsyncs of an 8-baseline batch took ≈ 0.1 s of each of the two
//! workers' ≈ 0.5 s (serialised across threads by the journal); the committer does them in ≈ 0.02 s, one
//! journal commit carrying several files. A failed commit fails that baseline, naming the file.

use crate::cli::{Cli, Command};
use crate::config::{Freq, MultipathMethod};
use crate::output::{commit, write_atomic, Staged};
use crate::parsed_files::{FileKind, ParsedFiles};
use crate::solve_cmd::SolveArgs;
use crate::solve_summary::SolveSummary;
use crate::Error;
use clap::{Args, Parser};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Instant;

/// Arguments of `rtkwave batch`.
#[derive(Debug, Clone, Args)]
pub struct BatchArgs {
    /// The manifest (module docs of `rtkwave::batch_cmd` give the format).
    #[arg(value_name = "MANIFEST.toml")]
    pub manifest: PathBuf,
    /// Directory of the outputs (<name>.pos, <name>.json, batch-summary.json); default: the manifest's directory.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    /// Worker threads (default: rayon's, i.e. RAYON_NUM_THREADS or one per core).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// Options of one baseline (every field optional in `[defaults]`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineSpec {
    /// Name of the baseline and of its output files.
    pub name: Option<String>,
    /// Rover observation file.
    pub rover: Option<PathBuf>,
    /// Base observation file.
    pub base: Option<PathBuf>,
    /// Navigation file.
    pub nav: Option<PathBuf>,
    /// Base position, ECEF m.
    pub base_pos: Option<[f64; 3]>,
    /// Base position, geodetic (deg, deg, m).
    pub base_pos_llh: Option<[f64; 3]>,
    /// Base position from the base file's header.
    pub base_pos_header: Option<bool>,
    /// Static rover truth, ECEF m.
    pub truth: Option<[f64; 3]>,
    /// Rover truth trajectory CSV.
    pub truth_csv: Option<PathBuf>,
    /// Known baseline length, m.
    pub baseline_length: Option<f64>,
    /// `static`, `kinematic` or `constant-velocity`.
    pub mode: Option<String>,
    /// `l1` or `l1l2`.
    pub freq: Option<String>,
    /// `none` or `wavelet`.
    pub multipath: Option<String>,
    /// Options file (`solve --config`).
    pub config: Option<PathBuf>,
    /// Elevation mask, degrees.
    pub elev_mask: Option<f64>,
    /// Ratio-test threshold.
    pub ratio: Option<f64>,
    /// Fix-and-hold.
    pub fix_and_hold: Option<bool>,
    /// Wavelet name.
    pub wavelet: Option<String>,
    /// Wavelet window τ, epochs.
    pub tau: Option<usize>,
}

/// The manifest file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Options applied to every baseline before its own.
    #[serde(default)]
    pub defaults: BaselineSpec,
    /// The baselines.
    #[serde(default, rename = "baseline")]
    pub baselines: Vec<BaselineSpec>,
}

macro_rules! merge {
    ($own:expr, $defaults:expr, $($field:ident),*) => {
        BaselineSpec { $($field: $own.$field.clone().or_else(|| $defaults.$field.clone()),)* }
    };
}

impl BaselineSpec {
    /// `self` with the unset fields taken from `defaults`.
    fn over(&self, defaults: &BaselineSpec) -> BaselineSpec {
        merge!(
            self,
            defaults,
            name,
            rover,
            base,
            nav,
            base_pos,
            base_pos_llh,
            base_pos_header,
            truth,
            truth_csv,
            baseline_length,
            mode,
            freq,
            multipath,
            config,
            elev_mask,
            ratio,
            fix_and_hold,
            wavelet,
            tau
        )
    }

    /// The `rtkwave solve` command line of this baseline; `dir` resolves relative paths.
    fn solve_command_line(&self, name: &str, dir: &Path, out_dir: &Path) -> Result<Vec<String>, String> {
        let path = |p: &PathBuf| if p.is_absolute() { p.clone() } else { dir.join(p) };
        let required = |v: &Option<PathBuf>, what: &str| {
            v.as_ref().map(|p| path(p).to_string_lossy().into_owned()).ok_or(format!("baseline {name:?}: no {what}"))
        };
        let xyz = |v: [f64; 3]| format!("{},{},{}", v[0], v[1], v[2]);
        let mut a: Vec<String> = vec!["rtkwave".into(), "solve".into()];
        for (flag, v) in [("--rover", &self.rover), ("--base", &self.base), ("--nav", &self.nav)] {
            a.extend([flag.to_string(), required(v, &flag[2..])?]);
        }
        if let Some(p) = self.base_pos {
            a.extend(["--base-pos".into(), xyz(p)]);
        }
        if let Some(p) = self.base_pos_llh {
            a.extend(["--base-pos-llh".into(), xyz(p)]);
        }
        if self.base_pos_header == Some(true) {
            a.push("--base-pos-header".into());
        }
        if let Some(p) = self.truth {
            a.extend(["--truth".into(), xyz(p)]);
        }
        if let Some(p) = &self.truth_csv {
            a.extend(["--truth-csv".into(), path(p).to_string_lossy().into_owned()]);
        }
        if let Some(p) = &self.config {
            a.extend(["--config".into(), path(p).to_string_lossy().into_owned()]);
        }
        for (flag, v) in [("--mode", &self.mode), ("--freq", &self.freq), ("--multipath", &self.multipath)] {
            if let Some(v) = v {
                a.extend([flag.to_string(), v.clone()]);
            }
        }
        if let Some(w) = &self.wavelet {
            a.extend(["--wavelet".into(), w.clone()]);
        }
        for (flag, v) in
            [("--elev-mask", self.elev_mask), ("--ratio", self.ratio), ("--baseline-length", self.baseline_length)]
        {
            if let Some(v) = v {
                a.extend([flag.to_string(), v.to_string()]);
            }
        }
        if let Some(t) = self.tau {
            a.extend(["--tau".into(), t.to_string()]);
        }
        if self.fix_and_hold == Some(true) {
            a.push("--fix-and-hold".into());
        }
        let out = |ext: &str| out_dir.join(format!("{name}.{ext}")).to_string_lossy().into_owned();
        a.extend(["--out".into(), out("pos"), "--summary".into(), out("json")]);
        Ok(a)
    }
}

/// The outcome of one baseline.
#[derive(Debug, Clone)]
pub struct BaselineResult {
    /// Baseline name.
    pub name: String,
    /// The run's summary, or why it failed.
    pub summary: Result<SolveSummary, String>,
    /// Wall time of this baseline on its worker, s.
    pub wall_s: f64,
}

/// A finished batch.
#[derive(Debug, Clone)]
pub struct BatchRun {
    /// Per baseline, in manifest order.
    pub results: Vec<BaselineResult>,
    /// Wall time of the whole batch, s.
    pub wall_s: f64,
    /// Worker threads used.
    pub threads: usize,
    /// Where the outputs went.
    pub out_dir: PathBuf,
}

impl BatchRun {
    /// Baselines that failed.
    pub fn failures(&self) -> usize {
        self.results.iter().filter(|r| r.summary.is_err()).count()
    }

    /// The combined table (one row per baseline).
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "batch: {} baselines on {} threads in {:.2} s ({} failed)",
            self.results.len(),
            self.threads,
            self.wall_s,
            self.failures()
        );
        let _ = writeln!(
            s,
            "  {:<24} {:>8} {:>6} {:>6} {:>6} {:>9} {:>10} {:>10} {:>6}",
            "baseline", "strategy", "epochs", "fix %", "TTFF s", "3D RMS cm", "fixed h cm", "fixed v cm", "time s"
        );
        let cm = |v: Option<f64>| v.map(|v| format!("{:.2}", 100.0 * v)).unwrap_or_else(|| "-".into());
        for r in &self.results {
            match &r.summary {
                Ok(m) => {
                    let _ = writeln!(
                        s,
                        "  {:<24} {:>8} {:>6} {:>6.1} {:>6} {:>9} {:>10} {:>10} {:>6.2}",
                        r.name,
                        m.strategy,
                        m.epochs,
                        100.0 * m.fix_rate,
                        m.ttff_s.map(|t| format!("{t:.0}")).unwrap_or_else(|| "-".into()),
                        cm(m.error_3d_rms_m),
                        cm(m.fixed.error_h_rms_m),
                        cm(m.fixed.error_v_rms_m),
                        r.wall_s
                    );
                }
                Err(e) => {
                    let _ = writeln!(s, "  {:<24} FAILED: {e}", r.name);
                }
            }
        }
        s
    }

    /// The combined summary as JSON: `{threads, wall_s, baselines: [{name, wall_s, summary | error}]}`.
    pub fn to_json(&self) -> String {
        let rows: Vec<serde_json::Value> = self
            .results
            .iter()
            .map(|r| match &r.summary {
                Ok(m) => serde_json::json!({ "name": r.name, "wall_s": r.wall_s, "summary": m }),
                Err(e) => serde_json::json!({ "name": r.name, "wall_s": r.wall_s, "error": e }),
            })
            .collect();
        let v = serde_json::json!({ "threads": self.threads, "wall_s": self.wall_s, "baselines": rows });
        serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
    }
}

/// Reads and checks a manifest: at least one baseline, unique names (default `baseline-<k>`).
pub fn load_manifest(path: &Path) -> Result<Vec<(String, BaselineSpec)>, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Argument(format!("{}: {e}", path.display())))?;
    let m: Manifest =
        toml::from_str(&text).map_err(|e| Error::Argument(format!("{}: not a batch manifest: {e}", path.display())))?;
    if m.baselines.is_empty() {
        return Err(Error::Argument(format!("{}: no [[baseline]] entries", path.display())));
    }
    let mut names = BTreeSet::new();
    let mut out = Vec::with_capacity(m.baselines.len());
    for (k, b) in m.baselines.iter().enumerate() {
        let spec = b.over(&m.defaults);
        let name = b.name.clone().unwrap_or_else(|| format!("baseline-{}", k + 1));
        if name.is_empty() || name.contains(['/', '\\']) {
            return Err(Error::Argument(format!("{}: baseline name {name:?} cannot name a file", path.display())));
        }
        if !names.insert(name.clone()) {
            return Err(Error::Argument(format!("{}: baseline name {name:?} is used twice", path.display())));
        }
        out.push((name, spec));
    }
    Ok(out)
}

/// A relative cost for the scheduling order (only the order matters), in units of "an L1 Standard solve of one
/// byte of observation text". The factors were measured on the UPC pair (`rtkwave batch` of the 8-baseline bench
/// manifest, one thread; docs/PERFORMANCE.md, session 7):
/// - a solve costs the size of the rover and base files, × 1.55 for L1+L2 and × 1.22 for the wavelet strategy
///   (per baseline 42, 50, 65 and 85 ms for L1, L1 WAV, L1+L2, L1+L2 WAV; the engine's epoch bench gives the
///   same ratios);
/// - a file the baseline reads itself (one not in `parsed`) adds ≈ 0.7 × its size for the parse (≈ 15 ms for one
///   UPC file against 21 ms per file of the L1 Standard solve); a shared file was parsed before the baselines
///   start and adds nothing;
/// - sizes are scaled to text: × 3 for a gzip or Unix-compressed file (2.97 for the UPC files), × 3 for Hatanaka
///   (CRINEX) compression.
///
/// The former factors (× 2 for L1+L2 and × 2 for WAV) ranked an L1 WAV baseline with an L1+L2 Standard one: on the
/// bench manifest one worker drew both L1 WAV baselines and the other both L1+L2 ones, and the batch ended 31 ms
/// after the first worker ran dry (of ≈ 290 ms).
///
/// The options are those the baseline's solve runs with (`SolveArgs::config`: the command line over the
/// `config` file), the paths those it reads; a baseline whose arguments do not parse costs nothing (it fails
/// at once).
fn estimated_cost(args: &Result<SolveArgs, String>, parsed: &ParsedFiles) -> f64 {
    const PARSE_PER_SOLVE: f64 = 0.7;
    let Ok(args) = args else { return 0.0 };
    let cfg = args.config().unwrap_or_default();
    let solve_factor = if cfg.freq == Freq::L1l2 { 1.55 } else { 1.0 }
        * if cfg.multipath.method == MultipathMethod::Wavelet { 1.22 } else { 1.0 };
    let mut cost = 0.0;
    for p in [&args.run.rover, &args.run.base] {
        let bytes = std::fs::metadata(p).map_or(0.0, |m| m.len() as f64) * text_per_file_byte(p);
        cost += bytes * solve_factor;
        if !parsed.holds(FileKind::Observation, p) {
            cost += bytes * PARSE_PER_SOLVE;
        }
    }
    cost
}

/// Bytes of RINEX text per byte of the file at `path`, from its name (see [`estimated_cost`]): × 3 for `.gz`/`.Z`,
/// × 3 for CRINEX (`.crx`, or the RINEX 2 short name's type letter `d`: `ssssdddf.yyd`).
fn text_per_file_byte(path: &Path) -> f64 {
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let (stem, compressed) = match name.rsplit_once('.') {
        Some((stem, "gz" | "z")) => (stem, 3.0),
        _ => (name.as_str(), 1.0),
    };
    let ext = stem.rsplit_once('.').map_or("", |(_, e)| e);
    let rinex2_crinex = ext.len() == 3 && ext.ends_with('d') && ext[..2].bytes().all(|b| b.is_ascii_digit());
    let hatanaka = if ext == "crx" || rinex2_crinex { 3.0 } else { 1.0 };
    compressed * hatanaka
}

/// One baseline's `rtkwave solve` arguments, from its manifest entry (the same parser and checks as the command
/// line).
fn solve_args(name: &str, spec: &BaselineSpec, dir: &Path, out_dir: &Path) -> Result<SolveArgs, String> {
    let argv = spec.solve_command_line(name, dir, out_dir)?;
    let cli = Cli::try_parse_from(&argv).map_err(|e| format!("baseline {name:?}: {}", e.to_string().trim()))?;
    let Command::Solve(args) = cli.command else { return Err(format!("baseline {name:?}: not a solve")) };
    Ok(*args)
}

/// One baseline's `rtkwave solve`, its outputs staged for the committer thread; the input files `parsed` holds
/// are taken from it.
fn solve_one(args: &Result<SolveArgs, String>, parsed: &ParsedFiles) -> Result<(SolveSummary, Vec<Staged>), String> {
    let args = args.as_ref().map_err(Clone::clone)?;
    crate::solve_cmd::run_staged_with(args, parsed).map_err(|e| e.to_string())
}

/// The input files named by more than one baseline, parsed once ([`ParsedFiles::read_shared`]).
fn shared_inputs(args: &[Result<SolveArgs, String>]) -> ParsedFiles {
    let mut named = Vec::new();
    for a in args.iter().flatten() {
        named.push((FileKind::Observation, a.run.rover.clone()));
        named.push((FileKind::Observation, a.run.base.clone()));
        named.push((FileKind::Navigation, a.run.nav.clone()));
    }
    ParsedFiles::read_shared(&named)
}

/// The committer thread: commits (`output::commit`: fsync, rename, directory sync) each baseline's staged
/// outputs as they arrive, so that the workers never wait for the disk; returns the baselines whose commit
/// failed, with the error.
fn commit_outputs(staged: mpsc::Receiver<(usize, Vec<Staged>)>) -> Vec<(usize, String)> {
    let mut failed = Vec::new();
    for (k, files) in staged {
        if let Err(e) = commit(files) {
            failed.push((k, e.to_string()));
        }
    }
    failed
}

/// Runs `rtkwave batch` (module docs): every baseline in parallel, then `batch-summary.json` in the output
/// directory.
pub fn run(args: &BatchArgs) -> Result<BatchRun, Error> {
    let baselines = load_manifest(&args.manifest)?;
    let dir = args.manifest.parent().map(Path::to_path_buf).unwrap_or_default();
    let out_dir = args.out_dir.clone().unwrap_or_else(|| dir.clone());
    std::fs::create_dir_all(&out_dir).map_err(|e| Error::Argument(format!("{}: {e}", out_dir.display())))?;
    let args_of: Vec<Result<SolveArgs, String>> =
        baselines.iter().map(|(name, spec)| solve_args(name, spec, &dir, &out_dir)).collect();
    let work = |to_commit: &mpsc::Sender<(usize, Vec<Staged>)>| -> Vec<BaselineResult> {
        // Files several baselines name (a common base, the navigation file), parsed once and in parallel.
        let parsed = shared_inputs(&args_of);
        // Longest first, then each worker takes the next baseline as it becomes free (greedy list scheduling of
        // the sorted list, "LPT"): with the plain halving split of `par_iter` two long baselines in one half ran
        // one after the other while the other thread idled.
        let cost: Vec<f64> = args_of.iter().map(|a| estimated_cost(a, &parsed)).collect();
        let mut order: Vec<usize> = (0..baselines.len()).collect();
        order.sort_by(|&a, &b| cost[b].total_cmp(&cost[a]));
        let next = AtomicUsize::new(0);
        let slots: Vec<Mutex<Option<BaselineResult>>> = baselines.iter().map(|_| Mutex::new(None)).collect();
        rayon::scope(|s| {
            for _ in 0..rayon::current_num_threads().min(baselines.len()) {
                s.spawn(|_| {
                    while let Some(&k) = order.get(next.fetch_add(1, Ordering::Relaxed)) {
                        let name = &baselines[k].0;
                        let t0 = Instant::now();
                        let summary = solve_one(&args_of[k], &parsed).map(|(summary, staged)| {
                            // A closed channel (the committer gone) drops the staged files: reported below.
                            let _ = to_commit.send((k, staged));
                            summary
                        });
                        let r = BaselineResult { name: name.clone(), summary, wall_s: t0.elapsed().as_secs_f64() };
                        if let Ok(mut slot) = slots[k].lock() {
                            *slot = Some(r);
                        }
                    }
                });
            }
        });
        parsed.release_in_background();
        slots
            .into_iter()
            .zip(&baselines)
            .map(|(slot, (name, _))| {
                slot.into_inner().ok().flatten().unwrap_or_else(|| BaselineResult {
                    name: name.clone(),
                    summary: Err("the worker running this baseline stopped".into()),
                    wall_s: 0.0,
                })
            })
            .collect()
    };
    let t0 = Instant::now();
    let pool = match args.threads {
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n.max(1))
                .build()
                .map_err(|e| Error::Argument(format!("--threads {n}: {e}")))?,
        ),
        None => None,
    };
    let (mut results, threads, failed) = std::thread::scope(|scope| {
        let (to_commit, staged) = mpsc::channel();
        let committer = scope.spawn(move || commit_outputs(staged));
        let (results, threads) = match &pool {
            Some(p) => (p.install(|| work(&to_commit)), p.current_num_threads()),
            None => (work(&to_commit), rayon::current_num_threads()),
        };
        drop(to_commit);
        let failed = committer.join().unwrap_or_else(|_| vec![(usize::MAX, "the output committer stopped".into())]);
        (results, threads, failed)
    });
    for (k, e) in failed {
        for (i, r) in results.iter_mut().enumerate() {
            if (k == i || k == usize::MAX) && r.summary.is_ok() {
                r.summary = Err(format!("baseline {:?}: {e}", r.name));
            }
        }
    }
    let run = BatchRun { results, wall_s: t0.elapsed().as_secs_f64(), threads, out_dir: out_dir.clone() };
    write_atomic(&out_dir.join("batch-summary.json"), run.to_json().as_bytes())?;
    Ok(run)
}

/// `BatchArgs` from a command line (tests).
pub fn parse_args(argv: &[&str]) -> Result<BatchArgs, String> {
    let cli = Cli::try_parse_from(argv).map_err(|e| e.to_string())?;
    match cli.command {
        Command::Batch(a) => Ok(a),
        _ => Err("not a batch command line".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_defaults_and_command_line() {
        let dir = std::env::temp_dir().join(format!("rtkwave-batch-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("m.toml");
        std::fs::write(
            &p,
            "[defaults]\nfreq = \"l1l2\"\nnav = \"/data/brdc.n\"\n\n[[baseline]]\nname = \"a\"\nrover = \"r.obs\"\n\
             base = \"b.obs\"\nbase_pos = [4789013.0077, 176610.1555, 4195034.8091]\nmultipath = \"wavelet\"\n\n\
             [[baseline]]\nrover = \"r2.obs\"\nbase = \"b2.obs\"\nbase_pos_header = true\nfreq = \"l1\"\n",
        )
        .unwrap();
        let b = load_manifest(&p).unwrap();
        assert_eq!(b.len(), 2);
        assert_eq!(b[1].0, "baseline-2");
        let a = b[0].1.solve_command_line(&b[0].0, &dir, Path::new("/out")).unwrap();
        let joined = a.join(" ");
        assert!(joined.contains(&format!("--rover {}", dir.join("r.obs").display())), "{joined}");
        assert!(joined.contains("--nav /data/brdc.n"), "{joined}");
        assert!(joined.contains("--base-pos 4789013.0077,176610.1555,4195034.8091"), "{joined}");
        assert!(joined.contains("--freq l1l2") && joined.contains("--multipath wavelet"), "{joined}");
        assert!(joined.ends_with("--out /out/a.pos --summary /out/a.json"), "{joined}");
        // The command line is one `rtkwave solve` accepts.
        let cli = Cli::try_parse_from(&a).unwrap();
        assert!(matches!(cli.command, Command::Solve(_)));
        let a2 = b[1].1.solve_command_line(&b[1].0, &dir, Path::new("/out")).unwrap().join(" ");
        assert!(a2.contains("--base-pos-header") && a2.contains("--freq l1"), "{a2}");

        // Duplicate names, an empty manifest and unknown keys are refused with the file named.
        std::fs::write(&p, "[[baseline]]\nname = \"x\"\n[[baseline]]\nname = \"x\"\n").unwrap();
        assert!(load_manifest(&p).unwrap_err().to_string().contains("used twice"));
        std::fs::write(&p, "").unwrap();
        assert!(load_manifest(&p).unwrap_err().to_string().contains("no [[baseline]]"));
        std::fs::write(&p, "[[baseline]]\nrovr = \"x\"\n").unwrap();
        assert!(load_manifest(&p).unwrap_err().to_string().contains("m.toml"));
        // A missing file is an error of that baseline, not of the batch.
        std::fs::write(&p, "[[baseline]]\nname = \"lonely\"\nrover = \"r.obs\"\n").unwrap();
        let b = load_manifest(&p).unwrap();
        let e = solve_one(&solve_args(&b[0].0, &b[0].1, &dir, &dir), &ParsedFiles::none()).unwrap_err();
        assert!(e.contains("no base"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn batch_arguments_parse() {
        let a = parse_args(&["rtkwave", "batch", "m.toml", "--threads", "2", "--out-dir", "o"]).unwrap();
        assert_eq!(a.manifest, PathBuf::from("m.toml"));
        assert_eq!(a.threads, Some(2));
        assert_eq!(a.out_dir, Some(PathBuf::from("o")));
    }

    /// The scheduling order is the measured cost order (42 < 50 < 65 < 85 ms for L1, L1 WAV, L1+L2, L1+L2 WAV on
    /// the UPC pair): L1 WAV below L1+L2 Standard, which the former × 2 / × 2 factors tied; a file the baseline
    /// parses itself costs more than a shared one; compressed files count by their text.
    #[test]
    fn estimated_cost_follows_measured_order() {
        let dir = std::env::temp_dir().join(format!("rtkwave-batch-cost-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (f, n) in [("r.obs", 3000), ("b.obs", 3000), ("r.obs.gz", 1000), ("b.obs.gz", 1000)] {
            std::fs::write(dir.join(f), vec![b' '; n]).unwrap();
        }
        // The arguments of the solve each manifest entry becomes (paths relative to `dir`).
        let args = |dir: &Path, rover: &str, base: &str, freq: &str, mp: &str| {
            let spec = BaselineSpec {
                rover: Some(rover.into()),
                base: Some(base.into()),
                nav: Some("brdc.n".into()),
                base_pos: Some([4789013.0077, 176610.1555, 4195034.8091]),
                freq: Some(freq.into()),
                multipath: Some(mp.into()),
                ..BaselineSpec::default()
            };
            solve_args("b", &spec, dir, dir)
        };
        let none = ParsedFiles::none();
        let c =
            |rover: &str, base: &str, freq: &str, mp: &str| estimated_cost(&args(&dir, rover, base, freq, mp), &none);
        let l1 = c("r.obs", "b.obs", "l1", "none");
        let l1_wav = c("r.obs", "b.obs", "l1", "wavelet");
        let l1l2 = c("r.obs", "b.obs", "l1l2", "none");
        let l1l2_wav = c("r.obs", "b.obs", "l1l2", "wavelet");
        assert!(l1 < l1_wav && l1_wav < l1l2 && l1l2 < l1l2_wav, "{l1} {l1_wav} {l1l2} {l1l2_wav}");
        // 1 000 gzip bytes stand for 3 000 bytes of text.
        assert_eq!(c("r.obs.gz", "b.obs.gz", "l1", "none"), l1);
        assert_eq!(l1, 6000.0 * (1.0 + 0.7));
        // Arguments that do not parse cost nothing.
        assert_eq!(estimated_cost(&Err("bad".into()), &none), 0.0);
        // A shared base (parsed up front) leaves only its solve.
        let sim = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../testdata/sim/s1");
        let base = sim.join("base.rnx.gz");
        let named = vec![(FileKind::Observation, base.clone()), (FileKind::Observation, base.clone())];
        let parsed = ParsedFiles::read_shared(&named);
        assert!(parsed.holds(FileKind::Observation, &base) && !parsed.holds(FileKind::Navigation, &base));
        let sim_args = args(&sim, "rover.rnx.gz", "base.rnx.gz", "l1", "none");
        let (own, shared) = (estimated_cost(&sim_args, &none), estimated_cost(&sim_args, &parsed));
        let base_text = std::fs::metadata(&base).unwrap().len() as f64 * 3.0;
        assert!((own - shared - 0.7 * base_text).abs() < 1e-6 * own, "{own} {shared} {base_text}");
        assert_eq!(text_per_file_byte(Path::new("UPC10770.11d")), 3.0);
        assert_eq!(text_per_file_byte(Path::new("UPC10770.11d.Z")), 9.0);
        assert_eq!(text_per_file_byte(Path::new("ABMF00GLP_R_20240010000_01D_30S_MO.crx.gz")), 9.0);
        assert_eq!(text_per_file_byte(Path::new("UPC10770.11o")), 1.0);
        assert_eq!(text_per_file_byte(Path::new("brdc0770.11n")), 1.0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
