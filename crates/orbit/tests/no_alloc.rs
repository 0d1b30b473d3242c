//! Steady-state SPP and orbit evaluation allocate nothing on the heap: a counting global allocator (per
//! thread, so that the test harness's other threads do not count) around repeated solves of the same epoch.

#[path = "common/brdc.rs"]
mod brdc;

use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::{Ecef, EpochFlag, GpsTime, ObsCode, ObsEpoch, ObsValue, SatId, SatObs};
use rtkwave_orbit::{broadcast, range_with_earth_rotation, EphemerisStore, SppConfig, SppSolver};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

#[test]
fn spp_and_orbits_do_not_allocate() {
    let mut ephs = Vec::new();
    for k in 0..24u8 {
        let mut e = brdc::g06_0400();
        e.sat = SatId::gps(k + 1);
        e.omega0_rad += (k / 4) as f64 * std::f64::consts::FRAC_PI_3;
        e.m0_rad += (k % 4) as f64 * std::f64::consts::FRAC_PI_2 + (k / 4) as f64 * 0.26;
        ephs.push(e);
    }
    let store = EphemerisStore::new(ephs);
    let rx = Ecef::new(4789013.0077, 176610.1555, 4195034.8091);
    let t = GpsTime::from_week_tow(1575, 363_600.0);
    let mut sats = Vec::new();
    for sat in store.satellites() {
        let mut p = 2.2e7;
        for _ in 0..4 {
            let em = store.emission_state(sat, t, p).unwrap();
            let (rho, _) = range_with_earth_rotation(&rx, &em.state.pos_m);
            p = rho - SPEED_OF_LIGHT_M_S * (em.state.clock_bias_s - em.ephemeris.tgd_s);
        }
        sats.push(SatObs {
            sat,
            signals: vec![(ObsCode::new("C1C").unwrap(), ObsValue { value: p, lli: None, snr: None })],
        });
    }
    let epoch = ObsEpoch { time: t, flag: EpochFlag::Ok, clock_offset_s: None, sats };
    let mut solver = SppSolver::new(SppConfig { ionosphere: false, troposphere: false, ..Default::default() });
    let first = solver.solve(&epoch, &store, None, None).unwrap();
    assert!((first.pos_m - rx).norm() < 1e-3);

    let before = allocations();
    let mut n_used = 0;
    for k in 0..100 {
        let sol = solver.solve(&epoch, &store, None, if k % 2 == 0 { None } else { Some(&rx) }).unwrap();
        n_used += sol.n_used;
        let s = broadcast::sat_state(store.records(SatId::gps(3)).first().unwrap(), t.add_s(k as f64)).unwrap();
        assert!(s.pos_m.norm() > 2e7);
    }
    let after = allocations();
    assert_eq!(after - before, 0, "{} heap allocations in 100 epochs", after - before);
    assert_eq!(n_used, 100 * first.n_used);
}
