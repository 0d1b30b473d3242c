//! Writing a [`Simulation`] to a folder: RINEX observation files, the navigation file, truth CSVs and a
//! manifest. Every file is written to a temporary name in the same folder and renamed (atomic on POSIX).
//! Gzip output uses a fixed header (no name, mtime 0) so the bytes depend only on the content.
//!
//! Files (in `out_dir`):
//! - `base.rnx`, `rover.rnx` (or `.rnx.gz`): RINEX 3.04 observations;
//! - `nav.rnx`: RINEX 3.04 GPS navigation, only for generated (nominal) orbits; a broadcast-geometry
//!   simulation references its file in `simulation.toml` instead;
//! - `truth.csv`: per epoch `week,tow_s,x_m,y_m,z_m,e_m,n_m,u_m,ve_m_s,vn_m_s,vu_m_s,base_clock_s,rover_clock_s,
//!   base_sats,rover_sats` (rover ECEF at its true reception instant; ENU relative to the base);
//! - `ambiguities.csv`: `receiver,sat,band,start_week,start_tow_s,end_week,end_tow_s,cycles`, the
//!   undifferenced ambiguity arcs (DD truth = (N_rover,s − N_base,s) − (N_rover,ref − N_base,ref));
//! - `events.csv`: `week,tow_s,receiver,sat,band,kind,value,lli` (kinds `slip` cycles, `outlier` m,
//!   `masked` seconds, `reacquired`);
//! - `multipath.csv` (when `output.multipath_truth`): `week,tow_s,sat,band,elevation_deg,path_delay_m,code_m,
//!   phase_m`;
//! - `simulation.toml`: seed, base position, nav reference, file list, and the scenario itself.

use crate::navfile::nav_text;
use crate::obsfile::{obs_text, ObsHeader};
use crate::scenario::{Band, Receiver};
use crate::signals::Signal;
use crate::simulate::{NavSource, Simulation};
use crate::truth::EventKind;
use crate::SimError;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

fn band_str(b: Band) -> &'static str {
    match b {
        Band::L1 => "L1",
        Band::L2 => "L2",
    }
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let err = |source| SimError::Write { path: path.to_path_buf(), source };
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// Gzip with a reproducible header.
fn gzip(bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    let mut enc = flate2::GzBuilder::new().mtime(0).write(Vec::new(), flate2::Compression::best());
    enc.write_all(bytes)?;
    enc.finish()
}

/// The truth CSV text.
pub fn truth_csv(sim: &Simulation) -> String {
    let mut s = String::with_capacity(64 + sim.truth.len() * 200);
    s.push_str(
        "week,tow_s,x_m,y_m,z_m,e_m,n_m,u_m,ve_m_s,vn_m_s,vu_m_s,base_clock_s,rover_clock_s,base_sats,rover_sats\n",
    );
    for t in &sim.truth {
        let _ = writeln!(
            s,
            "{},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.6e},{:.6e},{},{}",
            t.time.week(),
            t.time.tow_s(),
            t.rover_ecef_m.x,
            t.rover_ecef_m.y,
            t.rover_ecef_m.z,
            t.rover_enu_m.x,
            t.rover_enu_m.y,
            t.rover_enu_m.z,
            t.rover_vel_enu_m_s.x,
            t.rover_vel_enu_m_s.y,
            t.rover_vel_enu_m_s.z,
            t.base_clock_s,
            t.rover_clock_s,
            t.base_sat_count,
            t.rover_sat_count
        );
    }
    s
}

/// The ambiguity-arc CSV text.
pub fn ambiguities_csv(sim: &Simulation) -> String {
    let mut s = String::from("receiver,sat,band,start_week,start_tow_s,end_week,end_tow_s,cycles\n");
    for a in &sim.ambiguities {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.3},{},{:.3},{:.1}",
            a.receiver.as_str(),
            a.sat,
            band_str(a.band),
            a.start.week(),
            a.start.tow_s(),
            a.end.week(),
            a.end.tow_s(),
            a.cycles
        );
    }
    s
}

/// The events CSV text.
pub fn events_csv(sim: &Simulation) -> String {
    let mut s = String::from("week,tow_s,receiver,sat,band,kind,value,lli\n");
    for e in &sim.events {
        let receiver = e.receiver.map_or("both", Receiver::as_str);
        let band = e.band.map_or("all", band_str);
        let (kind, value, lli) = match e.kind {
            EventKind::CycleSlip { cycles, lli } => ("slip", format!("{cycles:.1}"), if lli { "1" } else { "0" }),
            EventKind::CodeOutlier { error_m } => ("outlier", format!("{error_m:.3}"), ""),
            EventKind::Masked { until } => ("masked", format!("{:.3}", until.diff_s(e.time)), ""),
            EventKind::Reacquired => ("reacquired", String::new(), "1"),
        };
        let _ = writeln!(s, "{},{:.3},{receiver},{},{band},{kind},{value},{lli}", e.time.week(), e.time.tow_s(), e.sat);
    }
    s
}

/// The multipath CSV text.
pub fn multipath_csv(sim: &Simulation) -> String {
    let mut s = String::from("week,tow_s,sat,band,elevation_deg,path_delay_m,code_m,phase_m\n");
    for m in &sim.multipath {
        let _ = writeln!(
            s,
            "{},{:.3},{},{},{:.4},{:.4},{:.4},{:.6}",
            m.time.week(),
            m.time.tow_s(),
            m.sat,
            band_str(m.band),
            m.elevation_rad.to_degrees(),
            m.path_delay_m,
            m.code_m,
            m.phase_m
        );
    }
    s
}

/// The names of the files [`write`] produces for `sim` (relative to the output folder), in writing order.
pub fn file_names(sim: &Simulation) -> Vec<String> {
    let ext = if sim.scenario.output.gzip { "rnx.gz" } else { "rnx" };
    let mut v = vec![format!("base.{ext}"), format!("rover.{ext}")];
    if matches!(sim.nav, NavSource::Generated(_)) {
        v.push("nav.rnx".to_string());
    }
    v.extend(["truth.csv", "ambiguities.csv", "events.csv"].map(String::from));
    if sim.scenario.output.multipath_truth {
        v.push("multipath.csv".to_string());
    }
    v.push("simulation.toml".to_string());
    v
}

/// The manifest text (`simulation.toml`).
fn manifest(sim: &Simulation, files: &[String]) -> Result<String, SimError> {
    let g = &sim.base_geodetic;
    let mut s = String::new();
    s.push_str("# rtkwave-sim output manifest; [scenario] is the scenario that produced these files.\n");
    s.push_str("[simulation]\n");
    let _ = writeln!(s, "seed = \"{}\"", sim.seed);
    let _ = writeln!(s, "generator = \"rtkwave-sim {}\"", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(s, "epochs = {}", sim.truth.len());
    let _ = writeln!(s, "base_ecef_m = [{:.4}, {:.4}, {:.4}]", sim.base_ecef_m.x, sim.base_ecef_m.y, sim.base_ecef_m.z);
    let _ = writeln!(
        s,
        "base_geodetic = {{ lat_deg = {:.9}, lon_deg = {:.9}, height_m = {:.4} }}",
        g.lat_rad.to_degrees(),
        g.lon_rad.to_degrees(),
        g.height_m
    );
    match &sim.nav {
        NavSource::Generated(e) => {
            let _ = writeln!(s, "nav = \"nav.rnx\"\nnav_records = {}", e.len());
        }
        NavSource::File(p) => {
            let _ = writeln!(s, "nav = {:?}", p.display().to_string());
        }
    }
    let list: Vec<String> = files.iter().map(|f| format!("{f:?}")).collect();
    let _ = writeln!(s, "files = [{}]", list.join(", "));
    #[derive(serde::Serialize)]
    struct Wrap<'a> {
        scenario: &'a crate::Scenario,
    }
    s.push('\n');
    s.push_str(
        &toml::to_string_pretty(&Wrap { scenario: &sim.scenario })
            .map_err(|e| SimError::ParseScenario { path: None, message: e.to_string() })?,
    );
    Ok(s)
}

/// Writes all files of `sim` into `out_dir` (created if needed) and returns their paths.
pub fn write(sim: &Simulation, out_dir: impl AsRef<Path>) -> Result<Vec<PathBuf>, SimError> {
    let out_dir = out_dir.as_ref();
    std::fs::create_dir_all(out_dir).map_err(|e| SimError::Write { path: out_dir.to_path_buf(), source: e })?;
    let names = file_names(sim);
    let signals: Vec<Signal> = sim.scenario.bands.iter().map(|&b| Signal::of(b)).collect();
    let (first, last) = match (sim.truth.first(), sim.truth.last()) {
        (Some(a), Some(b)) => (a.time, b.time),
        _ => return Err(SimError::InvalidField { field: "duration_s".to_string(), reason: "no epochs".to_string() }),
    };
    let mut written = Vec::with_capacity(names.len());
    let mut put = |name: &str, bytes: Vec<u8>| -> Result<(), SimError> {
        let path = out_dir.join(name);
        let bytes = if name.ends_with(".gz") {
            gzip(&bytes).map_err(|e| SimError::Write { path: path.clone(), source: e })?
        } else {
            bytes
        };
        write_atomic(&path, &bytes)?;
        written.push(path);
        Ok(())
    };
    for (receiver, name) in [(Receiver::Base, &names[0]), (Receiver::Rover, &names[1])] {
        let approx = match receiver {
            Receiver::Base => sim.base_ecef_m,
            // The rover's first position rounded to the metre ("approximate").
            Receiver::Rover => sim.truth[0].rover_ecef_m.map(f64::round),
        };
        let header = ObsHeader {
            receiver,
            scenario_name: &sim.scenario.name,
            approx_position_m: approx,
            interval_s: sim.scenario.interval_s,
            signals: &signals,
            first,
            last,
            seed: sim.seed,
        };
        put(name, obs_text(&header, sim.obs(receiver))?.into_bytes())?;
    }
    if let NavSource::Generated(ephs) = &sim.nav {
        let (y, mo, d, ..) = first.to_calendar();
        put("nav.rnx", nav_text(ephs, &format!("{y:04}{mo:02}{d:02} 000000 GPS")).into_bytes())?;
    }
    put("truth.csv", truth_csv(sim).into_bytes())?;
    put("ambiguities.csv", ambiguities_csv(sim).into_bytes())?;
    put("events.csv", events_csv(sim).into_bytes())?;
    if sim.scenario.output.multipath_truth {
        put("multipath.csv", multipath_csv(sim).into_bytes())?;
    }
    put("simulation.toml", manifest(sim, &names)?.into_bytes())?;
    Ok(written)
}
