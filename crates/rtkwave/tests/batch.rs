//! `rtkwave batch`: baselines that share input files (one base station and its navigation file for several
//! runs) read each shared file once (`rtkwave::parsed_files`), and every baseline's outputs are byte for byte
//! those of the same `rtkwave solve` run on its own; the solutions are right against the truth.
//!
//! - The committed simulated set `testdata/sim/s1` (truth trajectory known): four baselines over the same three
//!   files, one of them naming the base through another spelling of its path, one with τ = 32, and one baseline whose
//!   navigation file does not exist (it fails alone, with its own error naming the file).
//! - The 1 h glab UPC pair when `RTKWAVE_DATA` / `../shared/data` has it (UPC2's published coordinates as
//!   truth): two baselines, L1 Standard and WAV, on two worker threads.

use clap::Parser;
use rtkwave::batch_cmd::{self, BatchArgs};
use rtkwave::cli::{Cli, Command};
use rtkwave::solve_cmd::{self, SolveArgs};
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtkwave-batch-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn solve_args(argv: &[String]) -> SolveArgs {
    let argv: Vec<&str> = ["rtkwave", "solve"].into_iter().chain(argv.iter().map(String::as_str)).collect();
    match Cli::try_parse_from(argv).expect("valid command line").command {
        Command::Solve(a) => *a,
        _ => unreachable!(),
    }
}

fn batch(manifest: &Path, out_dir: &Path, threads: usize) -> batch_cmd::BatchRun {
    let args: BatchArgs = batch_cmd::parse_args(&[
        "rtkwave",
        "batch",
        &manifest.to_string_lossy(),
        "--out-dir",
        &out_dir.to_string_lossy(),
        "--threads",
        &threads.to_string(),
    ])
    .expect("batch arguments");
    batch_cmd::run(&args).expect("batch runs")
}

/// The S1 base position from its simulation manifest.
fn s1_base_position() -> [f64; 3] {
    let text = std::fs::read_to_string(workspace().join("testdata/sim/s1/simulation.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let a = v["simulation"]["base_ecef_m"].as_array().unwrap();
    [0, 1, 2].map(|i| a[i].as_float().unwrap())
}

/// `rtkwave solve` arguments of one baseline run on its own: L1, `multipath`, `.pos` to `pos`.
fn alone_args(
    [rover, base, nav]: [&Path; 3],
    base_pos: &str,
    truth: [&str; 2],
    multipath: &str,
    pos: &Path,
) -> Vec<String> {
    let file = |p: &Path| p.to_string_lossy().into_owned();
    let mut a = vec!["--rover".into(), file(rover), "--base".into(), file(base), "--nav".into(), file(nav)];
    a.extend(["--base-pos", base_pos, truth[0], truth[1], "--freq", "l1", "--multipath", multipath].map(String::from));
    a.extend(["--out".into(), file(pos)]);
    a
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn shared_inputs_give_the_outputs_of_separate_runs_on_s1() {
    let s1 = workspace().join("testdata/sim/s1").canonicalize().unwrap();
    let dir = scratch("s1");
    let [x, y, z] = s1_base_position();
    let base_alias = s1.join("../s1/base.rnx.gz");
    let runs: [(&str, &str, &str, PathBuf); 4] = [
        ("std", "none", "", s1.join("base.rnx.gz")),
        ("wav", "wavelet", "", s1.join("base.rnx.gz")),
        ("std-mask10", "none", "elev_mask = 10.0\n", base_alias.clone()),
        ("wav-tau32", "wavelet", "tau = 32\n", s1.join("base.rnx.gz")),
    ];
    let mut manifest = String::new();
    for (name, mp, extra, base) in &runs {
        manifest += &format!(
            "[[baseline]]\nname = {name:?}\nrover = {:?}\nbase = {:?}\nnav = {:?}\nbase_pos = [{x}, {y}, {z}]\n\
             truth_csv = {:?}\nfreq = \"l1\"\nmultipath = {mp:?}\n{extra}\n",
            s1.join("rover.rnx.gz"),
            base,
            s1.join("nav.rnx"),
            s1.join("truth.csv"),
        );
    }
    // A baseline whose navigation file is missing fails on its own, naming the file.
    manifest += &format!(
        "[[baseline]]\nname = \"no-nav\"\nrover = {:?}\nbase = {:?}\nnav = {:?}\nbase_pos = [{x}, {y}, {z}]\n",
        s1.join("rover.rnx.gz"),
        s1.join("base.rnx.gz"),
        dir.join("missing.nav"),
    );
    let manifest_path = dir.join("batch.toml");
    std::fs::write(&manifest_path, manifest).unwrap();
    let out = dir.join("out");
    let run = batch(&manifest_path, &out, 2);
    assert_eq!(run.results.len(), 5);
    assert_eq!(run.failures(), 1, "only the baseline without its navigation file fails");
    let e = run.results[4].summary.as_ref().expect_err("no-nav fails");
    assert!(e.contains("missing.nav"), "the error names the missing file: {e}");

    for (k, (name, mp, extra, base)) in runs.iter().enumerate() {
        let summary = run.results[k].summary.as_ref().unwrap_or_else(|e| panic!("{name}: {e}"));
        // Against the truth trajectory: no wrong fix, fixed solutions at the carrier noise and multipath level
        // (≈ 2 mm DD noise, ≤ 9.2 mm carrier multipath on two satellites: well under 2 cm 3D RMS).
        assert_eq!(summary.epochs, 1000, "{name}");
        assert_eq!(summary.wrong_fixes, Some(0), "{name}: no wrong fix");
        let f3d = summary.fixed.error_3d_rms_m.unwrap_or_else(|| panic!("{name}: some fixed epochs"));
        assert!(f3d < 0.02, "{name}: fixed 3D RMS {f3d} m");

        // The same run on its own: byte-identical outputs.
        let (pos, json) = (dir.join(format!("{name}.single.pos")), dir.join(format!("{name}.single.json")));
        let mut argv = alone_args(
            [&s1.join("rover.rnx.gz"), base, &s1.join("nav.rnx")],
            &format!("{x},{y},{z}"),
            ["--truth-csv", &s1.join("truth.csv").to_string_lossy()],
            mp,
            &pos,
        );
        argv.extend(["--summary".into(), json.to_string_lossy().into_owned()]);
        if extra.starts_with("elev_mask") {
            argv.extend(["--elev-mask".into(), "10".into()]);
        }
        if extra.starts_with("tau") {
            argv.extend(["--tau".into(), "32".into()]);
        }
        let single = solve_cmd::run(&solve_args(&argv)).expect("single run");
        assert_eq!(single.epochs, summary.epochs, "{name}");
        assert!(read(&out.join(format!("{name}.pos"))) == read(&pos), "{name}: .pos differs from the single run");
        assert!(read(&out.join(format!("{name}.json"))) == read(&json), "{name}: summary differs from the single run");
    }
    // The options took effect: the masked run and the shorter window differ from the plain runs.
    assert!(read(&out.join("std-mask10.pos")) != read(&out.join("std.pos")));
    assert!(read(&out.join("wav-tau32.pos")) != read(&out.join("wav.pos")));
}

#[test]
fn upc_baselines_sharing_their_files_match_separate_runs_and_the_published_coordinates() {
    let data = std::env::var("RTKWAVE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| workspace().join("../shared/data"))
        .join("glab-upc1-upc2-2010");
    if !data.is_dir() {
        eprintln!("shared data not found at {}; skipping", data.display());
        return;
    }
    let dir = scratch("upc");
    // UPC1 (base) and UPC2 (rover), the published coordinates (PROVENANCE.md).
    let (upc1, upc2) = ("4789013.0077, 176610.1555, 4195034.8091", [4789031.3284, 176583.3954, 4195015.1071]);
    let mut manifest = String::new();
    for mp in ["none", "wavelet"] {
        manifest += &format!(
            "[[baseline]]\nname = \"upc-{mp}\"\nrover = {:?}\nbase = {:?}\nnav = {:?}\nbase_pos = [{upc1}]\n\
             truth = [{}, {}, {}]\nfreq = \"l1\"\nmultipath = {mp:?}\n\n",
            data.join("UPC20770.11o.gz"),
            data.join("UPC10770.11o.gz"),
            data.join("brdc0770.11n"),
            upc2[0],
            upc2[1],
            upc2[2],
        );
    }
    let manifest_path = dir.join("batch.toml");
    std::fs::write(&manifest_path, manifest).unwrap();
    let out = dir.join("out");
    let run = batch(&manifest_path, &out, 2);
    assert_eq!(run.failures(), 0);
    for (k, mp) in ["none", "wavelet"].into_iter().enumerate() {
        let s = run.results[k].summary.as_ref().expect("solved");
        // Short static baseline (≈ 30 m) processed kinematically: L1 fixed solutions at the cm level against
        // UPC2's published position (validate: 99.8 % fixed, 1.5 / 0.9 cm horizontal / vertical RMS).
        assert_eq!(s.epochs, 3600);
        assert!(s.fix_rate > 0.99, "{mp}: fix rate {}", s.fix_rate);
        let f3d = s.fixed.error_3d_rms_m.expect("fixed epochs");
        assert!(f3d < 0.03, "{mp}: fixed 3D RMS {f3d} m");
        let pos = dir.join(format!("{mp}.single.pos"));
        let argv = alone_args(
            [&data.join("UPC20770.11o.gz"), &data.join("UPC10770.11o.gz"), &data.join("brdc0770.11n")],
            &upc1.replace(' ', ""),
            ["--truth", &format!("{},{},{}", upc2[0], upc2[1], upc2[2])],
            mp,
            &pos,
        );
        solve_cmd::run(&solve_args(&argv)).expect("single run");
        assert!(read(&out.join(format!("upc-{mp}.pos"))) == read(&pos), "upc-{mp}: .pos differs from the single run");
    }
}
