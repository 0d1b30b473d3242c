//! Prints the statistics of a simulated scenario: satellites, visibility, rover multipath per satellite.
//!
//! `cargo run -p rtkwave-sim --example stats -- testdata/scenarios/s1.toml [seed]`

use rtkwave_sim::{simulate, Band, Scenario};
use std::collections::BTreeMap;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: stats SCENARIO.toml [seed]")?;
    let mut scenario = Scenario::load(path)?;
    if let Some(start) = args.get(3) {
        scenario.start_gpst = start.replace('_', " ");
    }
    let seed = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(scenario.seed);
    let sim = simulate(&scenario, seed)?;
    let counts: Vec<usize> = sim.truth.iter().map(|t| t.rover_sat_count).collect();
    println!(
        "{}: {} epochs, rover satellites min {} max {}, events {}, multipath samples {}",
        scenario.name,
        sim.truth.len(),
        counts.iter().min().unwrap_or(&0),
        counts.iter().max().unwrap_or(&0),
        sim.events.len(),
        sim.multipath.len()
    );
    let mut per: BTreeMap<String, (usize, f64, f64, f64, f64)> = BTreeMap::new();
    for m in sim.multipath.iter().filter(|m| m.band == Band::L1) {
        let e = per.entry(m.sat.to_string()).or_default();
        e.0 += 1;
        e.1 += m.code_m * m.code_m;
        e.2 += m.phase_m * m.phase_m;
        e.3 = e.3.max(m.phase_m.abs());
        e.4 += m.elevation_rad.to_degrees();
    }
    for (sat, (n, c2, p2, pmax, el)) in per {
        let n_f = n as f64;
        println!(
            "  {sat}: {n:5} epochs, mean el {:5.1}°, code RMS {:.3} m, carrier RMS {:.2} mm, max {:.2} mm",
            el / n_f,
            (c2 / n_f).sqrt(),
            (p2 / n_f).sqrt() * 1e3,
            pmax * 1e3
        );
    }
    for e in &sim.events {
        println!("  event {:?}", e);
    }
    Ok(())
}
