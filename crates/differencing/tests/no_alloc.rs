//! Steady state allocates nothing: after a warm-up, `Differencer::form` into a reused `DdEpoch` performs no
//! heap allocation (counted by a global allocator wrapper; this file holds a single test so no other test
//! thread allocates meanwhile).

mod common;

use common::*;
use rtkwave_differencing::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steady_state_does_not_allocate() {
    let sc = Scenario::nine();
    let src = sc.source();
    let epochs: Vec<_> = (0..30).map(|k| epoch_pair(&sc, k, true, 15)).collect();
    let mut d = Differencer::new(DdConfig::gps_l1_l2()).unwrap();
    let mut out = DdEpoch::default();
    let run = |d: &mut Differencer, out: &mut DdEpoch, k: usize| {
        let (b, r) = &epochs[k];
        d.form(&ReceiverInput::new(b, base_pos()), &ReceiverInput::new(r, rover_pos()), &src, out).unwrap();
    };
    for k in 0..5 {
        run(&mut d, &mut out, k);
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for k in 5..30 {
        run(&mut d, &mut out, k);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(out.len(), 32);
    assert_eq!(after - before, 0, "{} allocations in 25 steady-state epochs", after - before);
}
