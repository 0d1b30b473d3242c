//! Criterion benchmarks of the orbit layer: broadcast orbit evaluation per satellite and SPP per epoch.
//!
//! The SPP epoch is synthetic but realistic, so that the benchmark needs no shared data: a 24-satellite
//! constellation in 6 planes made from one real record (G06 of brdc0770.11n) rotated in node and anomaly, seen
//! from UPC1 at 2010-03-18 05:00:00 (9 satellites above the 10° mask), pseudoranges made from the truth position,
//! solved with Klobuchar and Saastamoinen as in `rtkwave spp`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::{
    Ecef, EpochFlag, GpsEphemeris, GpsTime, KlobucharParams, ObsCode, ObsEpoch, ObsValue, SatId, SatObs,
};
use rtkwave_orbit::{broadcast, range_with_earth_rotation, EphemerisStore, EpochStates, SppConfig, SppSeed, SppSolver};

#[path = "../tests/common/brdc.rs"]
mod brdc;

fn constellation() -> Vec<GpsEphemeris> {
    (0..24u8)
        .map(|k| {
            let mut e = brdc::g06_0400();
            e.sat = SatId::gps(k + 1);
            e.omega0_rad += (k / 4) as f64 * std::f64::consts::FRAC_PI_3;
            e.m0_rad += (k % 4) as f64 * std::f64::consts::FRAC_PI_2 + (k / 4) as f64 * 0.26;
            e
        })
        .collect()
}

fn synthetic_epoch(store: &EphemerisStore, rx: &Ecef, t: GpsTime) -> ObsEpoch {
    let mut sats = Vec::new();
    for sat in store.satellites() {
        // Pseudorange that a perfect receiver with a 1 ms clock offset would measure (no atmosphere: the solver's
        // models then appear as metre-level residuals, which changes nothing in the cost).
        let mut p = 2.2e7;
        let mut el = -1.0;
        for _ in 0..4 {
            let Ok(em) = store.emission_state(sat, t, p) else { break };
            let (rho, rot) = range_with_earth_rotation(rx, &em.state.pos_m);
            el = rtkwave_core::coords::azimuth_elevation(rx, &rot).1;
            p = rho - SPEED_OF_LIGHT_M_S * (em.state.clock_bias_s - em.ephemeris.tgd_s) + SPEED_OF_LIGHT_M_S * 1e-3;
        }
        if el < 0.0 {
            continue; // below the horizon: not observed
        }
        let v = ObsValue { value: p, lli: None, snr: None };
        sats.push(SatObs { sat, signals: vec![(ObsCode::new("C1C").expect("code"), v)] });
    }
    ObsEpoch { time: t, flag: EpochFlag::Ok, clock_offset_s: None, sats }
}

fn bench(c: &mut Criterion) {
    let eph = brdc::g06_0400();
    let t = GpsTime::from_week_tow(1575, 363_600.0);
    c.bench_function("orbit/broadcast_sat_state", |b| b.iter(|| broadcast::sat_state(black_box(&eph), black_box(t))));

    let store = EphemerisStore::new(constellation());
    c.bench_function("orbit/emission_state_with_selection", |b| {
        b.iter(|| store.emission_state(black_box(SatId::gps(3)), black_box(t), black_box(2.1e7)))
    });

    let rx = Ecef::new(4789013.0077, 176610.1555, 4195034.8091);
    let epoch = synthetic_epoch(&store, &rx, t);
    let klob = KlobucharParams {
        alpha: [1.1176e-08, 7.4506e-09, -5.9605e-08, -5.9605e-08],
        beta: [9.0112e+04, 0.0, -1.9661e+05, -6.5536e+04],
    };
    let mut solver = SppSolver::new(SppConfig::default());
    let sol = solver.solve(&epoch, &store, Some(&klob), None).expect("synthetic epoch solves");
    eprintln!(
        "spp bench epoch: {} satellites observed, {} used, {} iterations from the Earth's centre",
        epoch.sats.len(),
        sol.n_used,
        sol.iterations
    );
    c.bench_function("spp/epoch_cold_start", |b| b.iter(|| solver.solve(black_box(&epoch), &store, Some(&klob), None)));
    let seed = Ecef::new(4789000.0, 176600.0, 4195000.0);
    c.bench_function("spp/epoch_seeded", |b| {
        b.iter(|| solver.solve(black_box(&epoch), &store, Some(&klob), Some(&seed)))
    });
    // The engine's call: the epoch's states table, a seed with the clock (the previous solution), and without
    // the post-fit pass (`SppConfig::post_fit`), which the engine does not use.
    let mut states = EpochStates::with_capacity(64);
    states.fill(&store, &epoch);
    let seeded = SppSeed { pos_m: sol.pos_m + Ecef::new(0.4, -0.3, 0.2), clock_bias_s: Some(sol.clock_bias_s) };
    for (name, post_fit) in [("spp/epoch_states_seeded", true), ("spp/epoch_states_seeded_no_post_fit", false)] {
        let mut solver = SppSolver::new(SppConfig { post_fit, ..SppConfig::default() });
        c.bench_function(name, |b| {
            b.iter(|| solver.solve_with_states(black_box(&epoch), &store, &states, Some(&klob), Some(&seeded)))
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
