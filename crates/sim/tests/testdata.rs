//! The committed `testdata/sim/s1` files are exactly what the simulator produces from
//! `testdata/scenarios/s1.toml`, and they carry the truth they claim (read through `rtkwave-rinex-io`).
//!
//! Gzip files are compared after decompression: the compressed bytes depend on flate2's deflate backend, which
//! cargo's feature unification chooses per build (miniz_oxide alone, zlib-rs when `rtkwave-rinex-io` is in the
//! graph), while the simulator's output is the decompressed text.

mod common;
use common::{temp_dir, workspace_root};
use rtkwave_sim::{simulate, write, Scenario};
use std::io::Read;
use std::path::Path;

/// The file's content: its bytes, or for `.gz` its decompressed bytes.
fn content(path: &Path) -> Vec<u8> {
    let raw = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if path.extension().is_some_and(|e| e == "gz") {
        let mut out = Vec::new();
        flate2::read::GzDecoder::new(&raw[..])
            .read_to_end(&mut out)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        out
    } else {
        raw
    }
}

#[test]
fn committed_s1_matches_a_fresh_simulation() {
    let root = workspace_root();
    let committed = root.join("testdata/sim/s1");
    let s = Scenario::load(root.join("testdata/scenarios/s1.toml")).unwrap();
    let sim = simulate(&s, s.seed).unwrap();
    let fresh = temp_dir("testdata-s1");
    let files = write(&sim, &fresh).unwrap();
    for f in &files {
        let name = f.file_name().unwrap();
        let a = content(f);
        let b = content(&committed.join(name));
        assert!(
            a == b,
            "testdata/sim/s1/{name:?} differs from a fresh simulation ({} vs {} bytes); regenerate with \
             `cargo run -p rtkwave-sim --example simulate -- testdata/scenarios/s1.toml testdata/sim/s1`",
            b.len(),
            a.len()
        );
    }
    let _ = std::fs::remove_dir_all(fresh);
    let total: u64 =
        files.iter().map(|f| std::fs::metadata(committed.join(f.file_name().unwrap())).unwrap().len()).sum();
    assert!(total < 500_000, "committed S1 is {total} bytes");
}

#[test]
fn committed_s1_truth() {
    let dir = workspace_root().join("testdata/sim/s1");
    let rover = rtkwave_rinex_io::read_obs(dir.join("rover.rnx.gz")).unwrap();
    let base = rtkwave_rinex_io::read_obs(dir.join("base.rnx.gz")).unwrap();
    assert_eq!(rover.epochs.len(), 1000);
    assert_eq!(base.epochs.len(), 1000);
    assert!(rover.epochs.iter().all(|e| e.sats.len() == 8));
    let nav = rtkwave_rinex_io::read_nav(dir.join("nav.rnx")).unwrap();
    assert_eq!(nav.ephemerides.len(), 24);
    // truth.csv: the baseline is 14.98 m at every epoch, ECEF and ENU consistent with the base.
    let text = std::fs::read_to_string(dir.join("truth.csv")).unwrap();
    let base_ecef = base.header.approx_position_m.unwrap();
    let g = rtkwave_core::Geodetic::from_ecef(&base_ecef);
    let mut rows = 0;
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let ecef = rtkwave_core::Ecef::new(v[2], v[3], v[4]);
        let enu = rtkwave_core::coords::ecef_vector_to_enu(&(ecef - base_ecef), &g);
        assert!((enu - rtkwave_core::Enu::new(v[5], v[6], v[7])).norm() < 3e-4, "{line}");
        assert!(((v[5] * v[5] + v[6] * v[6]).sqrt() - 14.98).abs() < 1e-4, "{line}");
        assert!((enu.norm() - 14.98).abs() < 3e-4);
        rows += 1;
    }
    assert_eq!(rows, 1000);
}
