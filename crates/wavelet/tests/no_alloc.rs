//! The estimator's steady-state update must not touch the heap: a counting global allocator (per thread, so
//! the test harness's own threads do not interfere) counts allocations during 10 000 updates.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rtkwave_wavelet::{
    EstimatorConfig, EstimatorMode, Extrapolation, Mode, NoiseSigma, SlidingEstimator, ThresholdKind, ThresholdRule,
    ThresholdScope, Wavelet,
};

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn steady_state_updates_do_not_allocate() {
    // The counter sees allocations made on this thread.
    let before = allocations();
    let probe = std::hint::black_box(vec![1u8; 16]);
    assert!(allocations() > before, "counting allocator inactive");
    drop(probe);
    let configs = [
        ("bior3.5", 4, Mode::Periodization, EstimatorMode::Paper, ThresholdRule::PAPER, 1),
        ("rbio3.5", 16, Mode::Symmetric, EstimatorMode::Causal, ThresholdRule::PAPER, 2),
        (
            "db4",
            64,
            Mode::Smooth,
            EstimatorMode::Causal,
            ThresholdRule { kind: ThresholdKind::Soft, sigma: NoiseSigma::Mad, scope: ThresholdScope::LevelDependent },
            3,
        ),
        (
            "sym8",
            33,
            Mode::Reflect,
            EstimatorMode::Paper,
            ThresholdRule {
                kind: ThresholdKind::Hard,
                sigma: NoiseSigma::Known(0.003),
                scope: ThresholdScope::AllLevels,
            },
            2,
        ),
    ];
    for (name, tau, mode, estimator_mode, rule, levels) in configs {
        let mut cfg = EstimatorConfig::paper(Wavelet::new(name).unwrap(), tau);
        cfg.mode = mode;
        cfg.estimator_mode = estimator_mode;
        cfg.rule = rule;
        cfg.levels = levels;
        cfg.extrapolation = Extrapolation::Linear;
        let mut est = SlidingEstimator::new(cfg).unwrap();
        // warm-up: fill the window
        for k in 0..tau + 2 {
            est.push((k as f64 * 0.1).sin());
        }
        let before = allocations();
        let mut acc = 0.0;
        for k in 0..10_000 {
            if k == 5_000 {
                est.reset();
            }
            if let Some(e) = est.push((k as f64 * 0.37).sin() * 0.01 + (k % 7) as f64 * 1e-3) {
                acc += e;
            }
        }
        let after = allocations();
        assert!(acc.is_finite());
        assert_eq!(after - before, 0, "{name} tau={tau}: {} heap allocations in 10 000 updates", after - before);
    }
}
