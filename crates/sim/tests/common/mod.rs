//! Helpers shared by the integration tests.
#![allow(dead_code)]

use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::{Ecef, SatId};
use rtkwave_sim::geometry::solve_light_time;
use rtkwave_sim::{Receiver, SatelliteSource, Scenario, Simulation, TruthEpoch};
use std::path::PathBuf;

/// The workspace root (two levels above this crate).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A shipped scenario.
pub fn scenario(name: &str) -> Scenario {
    Scenario::load(workspace_root().join("testdata/scenarios").join(name)).unwrap()
}

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtkwave-sim-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// ρ + c(dt_r − dt_s) of `sat` at the truth of `receiver` at epoch `t` (L1, T_GD = 0 for the nominal
/// constellation), recomputed from the truth positions and clocks.
pub fn model_range(
    source: &dyn SatelliteSource,
    sim: &Simulation,
    t: &TruthEpoch,
    receiver: Receiver,
    sat: SatId,
) -> f64 {
    let (pos, vel, clock): (Ecef, Ecef, f64) = match receiver {
        Receiver::Base => (sim.base_ecef_m, Ecef::zeros(), t.base_clock_s),
        Receiver::Rover => {
            let rot = rtkwave_core::coords::ecef_to_enu_rotation(&sim.base_geodetic).transpose();
            (t.rover_ecef_m, rot * t.rover_vel_enu_m_s, t.rover_clock_s)
        }
    };
    let lt = solve_light_time(source, sat, t.time, -clock, &pos, &vel).unwrap();
    lt.range_m + SPEED_OF_LIGHT_M_S * (clock - lt.sat_clock_s)
}

/// The satellite with the highest elevation at the base among those in both epochs.
pub fn reference(sim: &Simulation, k: usize) -> Option<SatId> {
    let b = &sim.base_obs[k];
    let r = &sim.rover_obs[k];
    let common: Vec<SatId> = b.sats.iter().map(|s| s.sat).filter(|s| r.sat(*s).is_some()).collect();
    // Highest C/N0 at the base = highest elevation (C/N0 is linear in sin e without multipath at the base).
    common.into_iter().max_by(|x, y| {
        let c = |s: SatId| b.sat(s).unwrap().signals.iter().find(|(c, _)| c.0[0] == b'S').unwrap().1.value;
        c(*x).total_cmp(&c(*y)).then(y.cmp(x))
    })
}
