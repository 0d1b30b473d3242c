//! Broadcast geometry: the simulator driven by a real navigation file reproduces real pseudoranges.
//! Shared data: `../shared/data/glab-upc1-upc2-2010` (or `$RTKWAVE_DATA/glab-upc1-upc2-2010`).

mod common;
use common::{temp_dir, workspace_root};
use rtkwave_core::ObsCode;
use rtkwave_sim::scenario::GeometryConfig;
use rtkwave_sim::{simulate, write, NavSource, Receiver, Scenario};
use std::path::PathBuf;

fn data_dir() -> Option<PathBuf> {
    let base =
        std::env::var_os("RTKWAVE_DATA").map(PathBuf::from).unwrap_or_else(|| workspace_root().join("../shared/data"));
    let d = base.join("glab-upc1-upc2-2010");
    if d.join("brdc0770.11n").exists() && d.join("UPC10770.11o.gz").exists() {
        Some(d)
    } else {
        eprintln!("shared data not found at {}; skipping", d.display());
        None
    }
}

#[test]
fn upc1_pseudoranges_from_the_broadcast_file() {
    let Some(dir) = data_dir() else { return };
    // UPC1 (PROVENANCE.md truth), 2010-03-18 05:00:00-05:10:00 GPST every 10 s, rover at the base, no noise.
    let text = format!(
        r#"
        name = "UPC1"
        start_gpst = "2010-03-18 05:00:00"
        duration_s = 600
        interval_s = 10
        elevation_mask_deg = 10
        [geometry]
        kind = "broadcast"
        nav = {:?}
        [base]
        lat_deg = 41.388922095
        lon_deg = 2.112007831
        height_m = 166.416
        clock = {{ bias_s = 0.0, drift_s_per_s = 0.0, random_walk_s_per_sqrt_s = 0.0 }}
        [rover]
        radius_m = 0.0
        segments = [{{ duration_s = 600, speed_m_s = 0.0 }}]
        [noise]
        code_a_m = 0.0
        code_b_m = 0.0
        phase_a_m = 0.0
        phase_b_m = 0.0
        doppler_sigma_hz = 0.0
        [atmosphere]
        iono_zenith_l1_m = 2.0
        tropo_zenith_m = 2.3
        "#,
        dir.join("brdc0770.11n").display().to_string()
    );
    let s = Scenario::from_toml_str(&text).unwrap();
    assert!(matches!(s.geometry, GeometryConfig::Broadcast { .. }));
    let sim = simulate(&s, 1).unwrap();
    assert!(matches!(sim.nav, NavSource::File(_)));
    let real = rtkwave_rinex_io::read_obs(dir.join("UPC10770.11o.gz")).unwrap();
    let c1c = ObsCode(*b"C1C");
    let (mut n, mut worst, mut sats_checked) = (0usize, 0f64, 0usize);
    for me in sim.obs(Receiver::Base) {
        let re = real.epochs.iter().find(|e| e.time == me.time).expect("real epoch");
        // Real − simulated = c(dt_real − 0) + (real − modelled atmosphere) + multipath + noise: remove the
        // common receiver clock with the mean over the satellites.
        let pairs: Vec<(f64, f64)> = me
            .sats
            .iter()
            .map(|ms| {
                let rs =
                    re.sat(ms.sat).unwrap_or_else(|| panic!("{} simulated above 10° but not in the real file", ms.sat));
                (rs.get(c1c).unwrap().value, ms.get(c1c).unwrap().value)
            })
            .collect();
        assert!(pairs.len() >= 6, "{}: {} satellites", me.time, pairs.len());
        let mean = pairs.iter().map(|(r, s)| r - s).sum::<f64>() / pairs.len() as f64;
        for (r, sim_p) in &pairs {
            worst = worst.max((r - sim_p - mean).abs());
            n += 1;
        }
        sats_checked += pairs.len();
    }
    eprintln!("{n} UPC1 pseudoranges, worst |real − sim − clock| = {worst:.2} m");
    // Budget: ionosphere and troposphere model error (a few m at 10°), the receiver's ms-level clock
    // offset moving the satellites by ρ̇·dt ≤ 800 m/s · 4 ms ≈ 3 m, code multipath and noise ≈ 1 m.
    assert!(worst < 10.0, "worst {worst} m");
    assert!(sats_checked > 300);
    // The output references the navigation file and writes none of its own.
    let out = temp_dir("broadcast");
    let files = write(&sim, &out).unwrap();
    assert!(!files.iter().any(|f| f.ends_with("nav.rnx")));
    let manifest = std::fs::read_to_string(out.join("simulation.toml")).unwrap();
    assert!(manifest.contains("brdc0770.11n"));
    let _ = std::fs::remove_dir_all(out);
}
