//! Criterion benchmarks of the orbit layer: broadcast orbit evaluation per satellite and SPP per epoch.
//!
//! The SPP epoch is synthetic but realistic: the eight GPS satellites of the UPC1 epoch 2010-03-18 05:00:00
//! are replaced by one real record (G06 of brdc0770.11n) rotated in the orbital plane, with pseudoranges made
//! from the truth position, so that the benchmark needs no shared data.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::{Ecef, EpochFlag, GpsEphemeris, GpsTime, ObsCode, ObsEpoch, ObsValue, SatId, SatObs};
use rtkwave_orbit::{broadcast, range_with_earth_rotation, EphemerisStore, SppConfig, SppSolver};

#[path = "../tests/common/brdc.rs"]
mod brdc;

fn constellation() -> Vec<GpsEphemeris> {
    // Eight satellites spread over node and anomaly (orbits of the real G06 record, rotated).
    (0..8)
        .map(|k| {
            let mut e = brdc::g06_0400();
            e.sat = SatId::gps(k as u8 + 1);
            e.omega0_rad += 0.9 * k as f64;
            e.m0_rad += 2.4 * k as f64;
            e
        })
        .collect()
}

fn synthetic_epoch(store: &EphemerisStore, rx: &Ecef, t: GpsTime) -> ObsEpoch {
    let mut sats = Vec::new();
    for sat in store.satellites() {
        // Pseudorange that a perfect receiver with a 1 ms clock offset would measure (no atmosphere).
        let mut p = 2.2e7;
        for _ in 0..4 {
            let Ok(em) = store.emission_state(sat, t, p) else { break };
            let (rho, _) = range_with_earth_rotation(rx, &em.state.pos_m);
            p = rho - SPEED_OF_LIGHT_M_S * (em.state.clock_bias_s - em.ephemeris.tgd_s) + SPEED_OF_LIGHT_M_S * 1e-3;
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
    let mut solver = SppSolver::new(SppConfig { ionosphere: false, troposphere: false, ..Default::default() });
    c.bench_function("spp/epoch_8_sats_cold_start", |b| b.iter(|| solver.solve(black_box(&epoch), &store, None, None)));
    c.bench_function("spp/epoch_8_sats_seeded", |b| {
        b.iter(|| solver.solve(black_box(&epoch), &store, None, Some(&Ecef::new(4789000.0, 176600.0, 4195000.0))))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
