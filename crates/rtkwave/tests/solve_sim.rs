//! Integer ambiguity resolution on the simulated scenarios (METHOD-NOTES §6), where the truth integers are
//! known: no wrong fix, whatever the multipath.
//!
//! - S1 from the committed files `testdata/sim/s1` (rover parked 2 m from a bus, carrier multipath up to
//!   9.2 mm on G01/G08, code multipath up to ~2 m with periods of minutes), through `rtkwave solve`, Standard
//!   and WAV: 0 wrong fixes (fixed epochs with a 3D error > 5 cm), and without the validation rules of
//!   `rtkwave::fix_validation` the same data does produce wrong fixes (the test exercises the failure).
//! - S0 (no multipath) simulated in memory with `rtkwave_sim`, run through the [`Engine`] directly, every fixed
//!   epoch's integers compared with the simulator's DD ambiguities.

use clap::Parser;
use rtkwave::cli::{Cli, Command};
use rtkwave::config::Config;
use rtkwave::engine::{ambiguity_key, Engine, EpochOutcome};
use rtkwave::solve_cmd::{self, SolveArgs};
use rtkwave::solve_summary::SolveSummary;
use rtkwave_differencing::FreqId;
use rtkwave_orbit::EphemerisStore;
use rtkwave_sim::{Band, NavSource, Scenario};
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn out(name: &str) -> String {
    let d = std::env::temp_dir().join(format!("rtkwave-solve-sim-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name).to_string_lossy().into_owned()
}

/// `simulation.base_ecef_m` of the committed manifest, as `X,Y,Z`.
fn s1_base_position() -> String {
    let text = std::fs::read_to_string(workspace().join("testdata/sim/s1/simulation.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let xyz: Vec<String> = v["simulation"]["base_ecef_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| format!("{:.4}", c.as_float().unwrap()))
        .collect();
    xyz.join(",")
}

fn solve_s1(name: &str, extra: &[&str]) -> SolveSummary {
    let d = workspace().join("testdata/sim/s1");
    let p = |f: &str| d.join(f).to_string_lossy().into_owned();
    let (rover, base, nav, truth, pos) = (p("rover.rnx.gz"), p("base.rnx.gz"), p("nav.rnx"), p("truth.csv"), out(name));
    let base_pos = s1_base_position();
    let mut argv = vec![
        "rtkwave",
        "solve",
        "--rover",
        &rover,
        "--base",
        &base,
        "--nav",
        &nav,
        "--base-pos",
        &base_pos,
        "--truth-csv",
        &truth,
        "--freq",
        "l1",
        "--out",
        &pos,
    ];
    argv.extend_from_slice(extra);
    let args: SolveArgs = match Cli::try_parse_from(argv).expect("valid command line").command {
        Command::Solve(a) => *a,
        _ => unreachable!(),
    };
    solve_cmd::run(&args).expect("solve runs")
}

#[test]
fn s1_standard_has_no_wrong_fix_and_cm_level_fixed_solutions() {
    let s = solve_s1("s1_std.pos", &[]);
    assert_eq!(s.epochs, 1000);
    assert_eq!(s.wrong_fixes, Some(0), "no wrong fix");
    // Once fixed, the error is the carrier noise (~2 mm DD) plus the carrier multipath (≤ 9.2 mm on two
    // satellites): well under 2 cm 3D.
    let f3d = s.fixed.error_3d_rms_m.expect("some fixed epochs");
    assert!(f3d < 0.02, "fixed 3D RMS {f3d}");
    assert!(s.fixed.error_3d_max_m.unwrap() < 0.05);
    // The code multipath (periods of minutes) keeps the float solution biased by decimetres: the correct fix
    // comes only after the rover's 3 m move changes the multipath (about 7.5 min); after it, the fix holds.
    assert!(s.fix_rate > 0.45, "fix rate {}", s.fix_rate);
    let ttff = s.ttff_s.expect("fixed");
    assert!((300.0..=600.0).contains(&ttff), "TTFF {ttff}");
}

#[test]
fn s1_wavelet_has_no_wrong_fix() {
    for extra in [&["--multipath", "wavelet"][..], &["--multipath", "wavelet", "--window", "causal"]] {
        let s = solve_s1("s1_wav.pos", extra);
        assert_eq!(s.wrong_fixes, Some(0), "{extra:?}: no wrong fix");
    }
}

#[test]
fn s1_without_the_validation_rules_fixes_wrong_integers() {
    // The ratio test (3) and the success rate (0.999) alone: the biased float solution gives wrong fixes
    // with 2-3 ambiguities (no carrier-phase redundancy beyond the position).
    let cfg = out("no_validation.toml");
    std::fs::write(&cfg, "[ambiguity]\nmin_fix_redundancy = 0\nfixed_residual_sigma = 0.0\n").unwrap();
    let s = solve_s1("s1_noval.pos", &["--config", &cfg]);
    assert!(s.wrong_fixes.unwrap() > 20, "wrong fixes {:?}", s.wrong_fixes);
}

#[test]
fn s0_in_memory_fixes_every_epoch_right_after_convergence() {
    let sc = Scenario::load(workspace().join("testdata/scenarios/s0.toml")).unwrap();
    let sim = rtkwave_sim::simulate(&sc, sc.seed).unwrap();
    let NavSource::Generated(ephs) = &sim.nav else { panic!("S0 uses the nominal constellation") };
    let mut engine = Engine::new(Config::default(), EphemerisStore::new(ephs.clone()), None, sim.base_ecef_m).unwrap();
    let sats: Vec<_> = {
        let mut v: Vec<_> = sim.rover_obs.iter().flat_map(|e| e.sats.iter().map(|s| s.sat)).collect();
        v.sort();
        v.dedup();
        v
    };
    let sat_of = |k| *sats.iter().find(|&&s| ambiguity_key(s, FreqId::GPS_L1) == k).expect("known key");
    let (mut fixed, mut wrong_integers, mut wrong_positions, mut first_fix) = (0usize, 0usize, 0usize, None);
    let mut sum_sq_m2 = 0.0;
    for (i, (b, r)) in sim.base_obs.iter().zip(&sim.rover_obs).enumerate() {
        let sol = engine.process(b, r);
        if sol.outcome != EpochOutcome::Fixed {
            continue;
        }
        let (time, pos) = (sol.time, sol.pos_m);
        fixed += 1;
        first_fix.get_or_insert(i);
        let err = (pos - sim.truth[i].rover_ecef_m).norm();
        sum_sq_m2 += err * err;
        if err > 0.05 {
            wrong_positions += 1;
        }
        let fix = engine.last_fix();
        let wrong = fix.ambiguities().iter().zip(fix.fixed_ambiguities_cycles()).any(|(a, &n)| {
            let truth = sim.dd_ambiguity(sat_of(a.reference), sat_of(a.satellite), Band::L1, time).expect("observed");
            n != truth
        });
        wrong_integers += usize::from(wrong);
    }
    assert_eq!(wrong_integers, 0, "fixed epochs with a wrong integer");
    assert_eq!(wrong_positions, 0, "fixed epochs with a 3D error > 5 cm");
    // Without multipath, the fixed error is the DD carrier noise propagated through the geometry (2-3 mm
    // per DD, PDOP ~2-3): a few mm.
    let rms = (sum_sq_m2 / fixed as f64).sqrt();
    assert!(rms < 0.01, "fixed 3D RMS {rms}");
    // The float DD ambiguities converge on the code alone (kinematic: the position is free at every epoch):
    // σ_N ≈ σ_PDD/(λ√t) ≈ 0.6 m/(0.19 m·√t), ~0.3 cycles after ~100 s, when the bootstrapped success rate of
    // the 6-7 ambiguities passes 0.999. After that every epoch can be fixed, except around set changes.
    let ttff = first_fix.expect("a fix") as f64;
    assert!((40.0..=200.0).contains(&ttff), "first fix at epoch {ttff}");
    let rate = fixed as f64 / sim.truth.len() as f64;
    assert!(rate >= 0.8, "fix rate {rate}");
}
