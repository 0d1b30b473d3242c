//! `rtkwave spp` on the shared real data sets, against the truth in each set's PROVENANCE.md.
//!
//! Data: `$RTKWAVE_DATA` or `<workspace>/../shared/data`. Without it every test prints
//! "shared data not found at ...; skipping" and returns.
//!
//! Requirements asserted (issue #2): every epoch read (3600 per glab file, 301 per matrtklib file, checked
//! against the header interval and the first/last epoch), every epoch solved, SPP 3D RMS error < 5 m and
//! horizontal RMS < 3 m with the default code choice (`auto`: ionosphere-free where L1 and L2 codes are both
//! observed). The single-frequency L1 + Klobuchar figures are asserted where they meet the same bounds; at
//! Nagoya in June 2024 (solar maximum) Klobuchar leaves ≈ 3 m of north error (the real ionosphere's
//! north–south gradient is steeper than the model's), so there only the 3D bound is asserted for L1.

use rtkwave::cli::{CodeArg, SppArgs};
use rtkwave::spp_cmd;
use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::coords::azimuth_elevation;
use rtkwave_core::{Ecef, Geodetic};
use rtkwave_orbit::group_delay::GAMMA_L1_L2;
use rtkwave_orbit::{range_with_earth_rotation, tropo, EphemerisStore};
use std::path::{Path, PathBuf};
use std::process::Command;

const UPC1: [f64; 3] = [4789013.0077, 176610.1555, 4195034.8091];
const UPC2: [f64; 3] = [4789031.3284, 176583.3954, 4195015.1071];
const MAT_BASE: [f64; 3] = [-3817681.1213, 3562839.4311, 3650159.1593];
const MAT_ROVER: [f64; 3] = [-3817681.3807, 3562839.9785, 3650158.3760];

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("RTKWAVE_DATA") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join("../shared/data"),
    };
    if dir.join("glab-upc1-upc2-2010").is_dir() && dir.join("matrtklib-static-2024").is_dir() {
        Some(dir)
    } else {
        eprintln!("shared data not found at {}; skipping", dir.display());
        None
    }
}

struct Case {
    name: &'static str,
    obs: &'static str,
    nav: &'static str,
    truth: [f64; 3],
    epochs: usize,
}

const CASES: [Case; 4] = [
    Case {
        name: "UPC1",
        obs: "glab-upc1-upc2-2010/UPC10770.11o.gz",
        nav: "glab-upc1-upc2-2010/brdc0770.11n",
        truth: UPC1,
        epochs: 3600,
    },
    Case {
        name: "UPC2",
        obs: "glab-upc1-upc2-2010/UPC20770.11o.gz",
        nav: "glab-upc1-upc2-2010/brdc0770.11n",
        truth: UPC2,
        epochs: 3600,
    },
    Case {
        name: "matrtklib base",
        obs: "matrtklib-static-2024/base.obs",
        nav: "matrtklib-static-2024/base.nav",
        truth: MAT_BASE,
        epochs: 301,
    },
    Case {
        name: "matrtklib rover",
        obs: "matrtklib-static-2024/rover.obs",
        nav: "matrtklib-static-2024/base.nav",
        truth: MAT_ROVER,
        epochs: 301,
    },
];

fn run(dir: &Path, case: &Case, code: CodeArg) -> spp_cmd::SppRun {
    let mut args = SppArgs::new(dir.join(case.obs), dir.join(case.nav));
    args.truth = Some(Ecef::from(case.truth));
    args.code = code;
    spp_cmd::run(&args).unwrap_or_else(|e| panic!("{}: {e}", case.name))
}

#[test]
fn every_epoch_solved_within_the_error_budget() {
    let Some(dir) = data_dir() else { return };
    for case in &CASES {
        let run = run(&dir, case, CodeArg::Auto);
        let s = &run.summary;
        // Every epoch read, consistent with the first/last epoch and the 1 s interval of the headers.
        assert_eq!(s.epochs, case.epochs, "{}", case.name);
        assert_eq!(s.solutions, case.epochs, "{}: {:?}", case.name, s.warnings);
        let (first, last) = (run.solutions[0].time, run.solutions[run.solutions.len() - 1].time);
        assert_eq!(last.diff_s(first).round() as usize + 1, case.epochs, "{}", case.name);
        assert_eq!((s.skipped_no_ephemeris, s.skipped_other), (0, 0));
        let (h, d3) = (s.error_h_rms_m.unwrap(), s.error_3d_rms_m.unwrap());
        let enu = s.error_enu_rms_m.unwrap();
        eprintln!(
            "{:16} auto: epochs {} solutions {} RMS E/N/U {:.2}/{:.2}/{:.2} m, H {h:.2} m, 3D {d3:.2} m, max {:.2} m, PDOP {:.2}",
            case.name,
            s.epochs,
            s.solutions,
            enu[0],
            enu[1],
            enu[2],
            s.error_3d_max_m.unwrap(),
            s.mean_pdop.unwrap()
        );
        assert!(d3 < 5.0, "{}: 3D RMS {d3} m", case.name);
        assert!(h < 3.0, "{}: horizontal RMS {h} m", case.name);
        // A position every epoch: solutions near the truth, never wild (the 3D max stays below 3× the bound).
        assert!(s.error_3d_max_m.unwrap() < 15.0);
    }
}

#[test]
fn single_frequency_klobuchar() {
    let Some(dir) = data_dir() else { return };
    for case in &CASES {
        let run = run(&dir, case, CodeArg::L1);
        let s = &run.summary;
        assert_eq!(s.solutions, case.epochs, "{}", case.name);
        let (h, d3) = (s.error_h_rms_m.unwrap(), s.error_3d_rms_m.unwrap());
        eprintln!(
            "{:16} L1+Klobuchar: H {h:.2} m, 3D {d3:.2} m, mean ENU {:.2?}",
            case.name,
            s.error_enu_mean_m.unwrap()
        );
        assert!(d3 < 5.0, "{}: 3D RMS {d3} m", case.name);
        if case.name.starts_with("UPC") {
            assert!(h < 3.0, "{}: horizontal RMS {h} m", case.name);
        } else {
            // Solar-maximum ionosphere at 35° N: see the module docs.
            assert!(h < 4.0, "{}: horizontal RMS {h} m", case.name);
        }
    }
}

/// Broadcast orbits and clocks reproduce the measured pseudoranges at the known station: the ionosphere-free
/// code minus (geometric range with Earth rotation − c·dt_sat + Saastamoinen), less its mean over the
/// satellites of the epoch (the receiver clock), is what remains of orbit, clock, troposphere-model and code
/// errors. Budget: broadcast signal-in-space range error ≈ 1 m RMS (2010), ionosphere-free code noise and
/// multipath ≈ 3 × 0.3–0.5 m, model troposphere at ≥ 10° ≈ 0.3 m → ≈ 1.5–2 m RMS; an error in the orbit
/// algorithm (a sign of Ω̇_e, the Sagnac term, the relativistic clock term of up to 45 ns = 13 m) would show as
/// metres to kilometres.
#[test]
fn broadcast_orbits_reproduce_pseudoranges_at_upc1() {
    let Some(dir) = data_dir() else { return };
    let obs = rtkwave_rinex_io::read_obs(dir.join(CASES[0].obs)).unwrap();
    let nav = rtkwave_rinex_io::read_nav(dir.join(CASES[0].nav)).unwrap();
    let store = EphemerisStore::new(nav.ephemerides);
    let rx = Ecef::from(UPC1);
    let geo = Geodetic::from_ecef(&rx);
    let (mut sum_sq, mut n, mut worst) = (0.0, 0usize, 0.0f64);
    let mut residuals = Vec::new();
    for epoch in obs.epochs.iter().step_by(60) {
        residuals.clear();
        for s in &epoch.sats {
            let (Some((_, p1)), Some((_, p2))) = (s.find(b'C', b'1', b"W"), s.find(b'C', b'2', b"W")) else { continue };
            let p_if = (GAMMA_L1_L2 * p1.value - p2.value) / (GAMMA_L1_L2 - 1.0);
            let em = store.emission_state(s.sat, epoch.time, p_if).unwrap();
            let (rho, rot) = range_with_earth_rotation(&rx, &em.state.pos_m);
            let (_, el) = azimuth_elevation(&rx, &rot);
            if el < 10f64.to_radians() {
                continue;
            }
            let trop = tropo::saastamoinen_delay_m(geo.lat_rad, geo.height_m, el, 0.5);
            residuals.push(p_if + SPEED_OF_LIGHT_M_S * em.state.clock_bias_s - rho - trop);
        }
        assert!(residuals.len() >= 5);
        let mean = residuals.iter().sum::<f64>() / residuals.len() as f64;
        for r in &residuals {
            sum_sq += (r - mean).powi(2);
            worst = worst.max((r - mean).abs());
            n += 1;
        }
    }
    let rms = (sum_sq / n as f64).sqrt();
    eprintln!("UPC1 ionosphere-free pseudorange residuals at the truth: RMS {rms:.2} m, max {worst:.2} m over {n}");
    assert!(rms < 2.0, "RMS {rms} m");
    assert!(worst < 8.0, "max {worst} m");
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtkwave-spp-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn binary_with_negative_truth_writes_csv_and_summary() {
    let Some(dir) = data_dir() else { return };
    let out = scratch("bin");
    let (csv, json) = (out.join("base.csv"), out.join("base.json"));
    let o = Command::new(env!("CARGO_BIN_EXE_rtkwave"))
        .arg("spp")
        .arg("--obs")
        .arg(dir.join(CASES[2].obs))
        .arg("--nav")
        .arg(dir.join(CASES[2].nav))
        .args(["--truth", "-3817681.1213,3562839.4311,3650159.1593", "--elev-mask", "10"])
        .arg("--out")
        .arg(&csv)
        .arg("--summary")
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("epochs 301") && stdout.contains("3D"), "{stdout}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["epochs"], 301);
    assert_eq!(v["solutions"], 301);
    for k in ["error_h_rms_m", "error_v_rms_m", "error_3d_rms_m", "error_3d_max_m"] {
        assert!(v[k].as_f64().is_some_and(|x| x > 0.0 && x < 5.0), "{k}: {}", v[k]);
    }
    assert_eq!(v["error_enu_rms_m"].as_array().map(|a| a.len()), Some(3));
    assert_eq!(v["truth_m"][0], -3817681.1213);
    let text = std::fs::read_to_string(&csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 302);
    assert!(lines[0].starts_with("week,tow_s,x_m,y_m,z_m,lat_deg,lon_deg,height_m,east_err_m"));
    let f: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(f[0], "2320");
    assert_eq!(f[1], "116400.000"); // 2024-06-24 08:20:00 = Monday 08:20 → 86400 + 30000 s.
    let lat: f64 = f[5].parse().unwrap();
    assert!((lat - 35.134707705).abs() < 1e-4);
    // No temporary files are left next to the outputs.
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 2);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn binary_errors_are_one_line_with_the_file_and_a_failure_code() {
    let Some(dir) = data_dir() else { return };
    let nav = dir.join(CASES[0].nav);
    let run = |obs: &Path| {
        let o = Command::new(env!("CARGO_BIN_EXE_rtkwave"))
            .arg("spp")
            .arg("--obs")
            .arg(obs)
            .arg("--nav")
            .arg(&nav)
            .output()
            .unwrap();
        (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let missing = dir.join("no-such-file.obs");
    let (code, err) = run(&missing);
    assert_ne!(code, Some(0));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("rtkwave: error: ") && err.contains("no-such-file.obs"), "{err}");
    // A navigation file given as observations.
    let (code, err) = run(&nav);
    assert_ne!(code, Some(0));
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("brdc0770.11n"), "{err}");
    // Usage errors: clap's exit code 2.
    let o = Command::new(env!("CARGO_BIN_EXE_rtkwave"))
        .args(["spp", "--obs", "x", "--nav", "y", "--truth", "1,2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// A navigation file whose records cover only part of the hour: the epochs without a usable ephemeris are
/// skipped and counted, the others solved. Built from brdc0770.11n: only the 04:00 records, with the fit
/// interval field set to 2 h, so they are valid to 04:00 + 1 h + the 300 s margin = 05:05:00.
#[test]
fn epochs_without_usable_ephemeris_are_skipped_and_counted() {
    let Some(dir) = data_dir() else { return };
    let text = std::fs::read_to_string(dir.join(CASES[0].nav)).unwrap();
    let end = text.find("END OF HEADER").unwrap();
    let body_start = text[end..].find('\n').unwrap() + end + 1;
    let mut nav = text[..body_start].to_string();
    let lines: Vec<&str> = text[body_start..].lines().collect();
    let mut kept = 0;
    for rec in lines.chunks(8) {
        if rec.len() == 8 && &rec[0][3..22] == "10  3 18  4  0  0.0" {
            for (i, l) in rec.iter().enumerate() {
                if i == 7 {
                    // Fit interval: last D19.12 field of the 8th line.
                    let cut = l.len() - 19;
                    nav.push_str(&l[..cut]);
                    nav.push_str(" 2.000000000000E+00\n");
                } else {
                    nav.push_str(l);
                    nav.push('\n');
                }
            }
            kept += 1;
        }
    }
    assert!(kept >= 10, "{kept}");
    let out = scratch("partial");
    let nav_path = out.join("brdc_0400_only.11n");
    std::fs::write(&nav_path, nav).unwrap();
    let mut args = SppArgs::new(dir.join(CASES[0].obs), &nav_path);
    args.truth = Some(Ecef::from(UPC1));
    let run = spp_cmd::run(&args).unwrap();
    let s = &run.summary;
    assert_eq!(s.epochs, 3600);
    // 05:00:00 … 05:05:00 inclusive: 301 epochs solved, the other 3299 skipped for want of ephemerides.
    assert_eq!(s.solutions, 301, "{:?}", s.warnings);
    assert_eq!(s.skipped_no_ephemeris, 3299);
    assert!(
        s.warnings.iter().any(|w| w.contains("3299 epoch(s) skipped") && w.contains("usable ephemerides")),
        "{:?}",
        s.warnings
    );
    // The epochs solved are exactly the first 301, and they are real positions (every one within the 3D max
    // bound of the full-file test).
    let t0 = run.solutions[0].time;
    assert!(run.solutions.iter().enumerate().all(|(k, r)| r.time.diff_s(t0).round() as usize == k));
    assert_eq!(t0.tow_s(), 363_600.0);
    assert!(s.error_3d_max_m.unwrap() < 15.0, "{:?}", s.error_3d_max_m);

    // With nothing usable at all, the run is an error naming the observation file.
    let mut args = SppArgs::new(dir.join(CASES[0].obs), dir.join(CASES[2].nav));
    args.truth = Some(Ecef::from(UPC1));
    let e = spp_cmd::run(&args).unwrap_err().to_string();
    assert!(e.contains("UPC10770.11o.gz") && e.contains("none of the 3600 epochs"), "{e}");
    std::fs::remove_dir_all(&out).unwrap();
}
