//! Steady-state predict / update / resolve / hold / snapshot-restore perform no heap allocation, counted
//! by a global allocator wrapper (this test binary only).

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::{Scenario, L1_M, L2_M};
use rtkwave_kalman::{CovarianceUpdate, Dynamics, FilterConfig, KalmanFilter, Prediction};

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Count only on the thread that runs the filter: the test harness's own threads allocate at will.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn counting() -> bool {
    COUNTING.try_with(Cell::get).unwrap_or(false)
}

fn set_counting(on: bool) {
    COUNTING.with(|c| c.set(on));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steady_state_epochs_do_not_allocate() {
    for (dynamics, form) in [
        (Dynamics::Kinematic { position_variance_m2: 900.0 }, CovarianceUpdate::Cholesky),
        (Dynamics::ConstantAcceleration { jerk_psd_enu_m2_s5: [0.1, 0.1, 0.01] }, CovarianceUpdate::Cholesky),
        (Dynamics::Kinematic { position_variance_m2: 900.0 }, CovarianceUpdate::Joseph),
    ] {
        let sats = 9;
        let mut sc = Scenario::new(sats, &[L1_M, L2_M], 21);
        let mut cfg = FilterConfig::new(dynamics);
        cfg.max_ambiguities = 2 * sats;
        cfg.max_measurements = 4 * sats;
        cfg.covariance_update = form;
        let mut kf = KalmanFilter::new(cfg).unwrap();
        let mut st = kf.initial_state(sc.truth_m, 100.0).unwrap();
        sc.add_ambiguities(&mut st);
        let mut meas = kf.measurement_model();
        let pairs = sc.pairs();
        let mut snapshot = st.clone();
        let rot = rtkwave_kalman::enu_to_ecef_rotation(0.7, 0.2);
        let mut fixed = 0;
        let mut epoch = |k: usize, count: bool, fixed: &mut usize| {
            // The scenario's own bookkeeping (line-of-sight vectors, noise draws) allocates; count only the
            // filter calls.
            let pred = Prediction { dt_s: 1.0, enu_to_ecef: rot, position_seed_m: Some(sc.truth_m) };
            set_counting(count);
            snapshot.clone_from(&st);
            kf.predict(&mut st, &pred).unwrap();
            set_counting(false);
            sc.fill(k, &st, &mut meas);
            set_counting(count);
            let lom = kf.update(&mut st, &meas).unwrap().lom;
            assert!(lom.is_finite());
            // Re-run from the snapshot (the wavelet strategy's path), then resolve and hold.
            st.clone_from(&snapshot);
            kf.predict(&mut st, &pred).unwrap();
            kf.update(&mut st, &meas).unwrap();
            if kf.resolve(&st, &pairs).unwrap().is_fixed() {
                *fixed += 1;
                // The on-demand fixed covariance reuses its buffers too.
                assert!(kf.last_fix().fixed_covariance()[(0, 0)] > 0.0);
                kf.hold(&mut st).unwrap();
            }
            set_counting(false);
        };
        for k in 0..3 {
            epoch(k, false, &mut fixed);
        }
        ALLOCS.store(0, Ordering::SeqCst);
        for k in 3..80 {
            epoch(k, true, &mut fixed);
        }
        let n = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(n, 0, "{dynamics:?}: {n} allocations in 77 steady-state epochs");
        assert!(fixed > 0, "the hold path was exercised");
    }
}
