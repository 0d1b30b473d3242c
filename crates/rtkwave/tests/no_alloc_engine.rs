//! Steady-state [`Engine::process`] performs no heap allocation (issue #7), for the Standard and the WAV
//! strategy, L1 and L1+L2: a counting global allocator (this test binary only) counts the allocations made on
//! the engine's thread while it processes the second half of a session, after a warm-up over the first half
//! (buffers grown to their working size, every satellite seen, wavelet windows full).
//!
//! Data: the glab UPC pair (`RTKWAVE_DATA` or `<workspace>/../shared/data`) when present, else the committed
//! simulated data set `testdata/sim/s1` (L1 only), so that a fresh clone tests too.

use clap::Parser;
use rtkwave::cli::{Cli, Command};
use rtkwave::engine::Engine;
use rtkwave::solve_cmd::{self, SolveArgs, SolveInputs};
use rtkwave_differencing::{match_epochs, EpochMatch};
use rtkwave_orbit::EphemerisStore;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;

struct Counting;

thread_local! {
    // Count only on the thread that runs the engine: the harness's own threads allocate at will. The count is
    // per thread too: the tests run in parallel, and `the_counter_sees_allocations` allocates on purpose.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn counting() -> bool {
    COUNTING.try_with(Cell::get).unwrap_or(false)
}

fn count_one() {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

fn set_counting(on: bool) {
    COUNTING.with(|c| c.set(on));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            count_one();
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if counting() {
            count_one();
        }
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            count_one();
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const UPC1: &str = "4789013.0077,176610.1555,4195034.8091";

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn args(extra: &[String]) -> SolveArgs {
    let cli = Cli::try_parse_from(["rtkwave", "solve"].into_iter().map(String::from).chain(extra.iter().cloned()))
        .expect("valid command line");
    match cli.command {
        Command::Solve(a) => *a,
        _ => unreachable!(),
    }
}

/// The command-line arguments of the data set: UPC when the shared data is there, else S1.
fn data_args(freq: &str) -> Option<Vec<String>> {
    let data = std::env::var("RTKWAVE_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|_| workspace_root().join("../shared/data"))
        .join("glab-upc1-upc2-2010");
    let s = |p: PathBuf| p.to_string_lossy().into_owned();
    if data.is_dir() {
        return Some(vec![
            "--rover".into(),
            s(data.join("UPC20770.11o.gz")),
            "--base".into(),
            s(data.join("UPC10770.11o.gz")),
            "--nav".into(),
            s(data.join("brdc0770.11n")),
            "--base-pos".into(),
            UPC1.into(),
            "--freq".into(),
            freq.into(),
        ]);
    }
    eprintln!("shared data not found at {}; using testdata/sim/s1", data.display());
    if freq != "l1" {
        eprintln!("testdata/sim/s1 is L1 only; skipping the {freq} case");
        return None;
    }
    let s1 = workspace_root().join("testdata/sim/s1");
    Some(vec![
        "--rover".into(),
        s(s1.join("rover.rnx.gz")),
        "--base".into(),
        s(s1.join("base.rnx.gz")),
        "--nav".into(),
        s(s1.join("nav.rnx")),
        "--base-pos-header".into(),
        "--freq".into(),
        freq.into(),
    ])
}

fn matches(inputs: &SolveInputs) -> Vec<EpochMatch> {
    let base: Vec<_> = inputs.base.epochs.iter().map(|e| e.time).collect();
    let rover: Vec<_> = inputs.rover.epochs.iter().map(|e| e.time).collect();
    let mut out = Vec::new();
    match_epochs(&base, &rover, 0.5, &mut out);
    out
}

/// Runs a session; returns (allocations counted over the second half, epochs counted, solutions there).
fn allocations(freq: &str, multipath: &str) -> Option<(usize, usize, usize)> {
    let mut a = data_args(freq)?;
    a.extend(["--multipath".into(), multipath.into(), "--out".into(), "unused.pos".into()]);
    let args = args(&a);
    let cfg = args.config().expect("valid configuration");
    let inputs = solve_cmd::load_inputs(&args).expect("inputs load");
    let m = matches(&inputs);
    assert!(m.len() > 500, "{} matched epochs", m.len());
    let store = EphemerisStore::new(inputs.nav.ephemerides.clone());
    let mut engine = Engine::new(cfg, store, inputs.nav.klobuchar, inputs.base_pos_m).expect("engine");
    let half = m.len() / 2;
    for x in &m[..half] {
        engine.process(&inputs.base.epochs[x.base_index], &inputs.rover.epochs[x.rover_index]);
    }
    let (mut solutions, mut worst) = (0, (0usize, 0usize));
    ALLOCS.with(|c| c.set(0));
    for (k, x) in m[half..].iter().enumerate() {
        let before = allocs();
        set_counting(true);
        let sol = engine.process(&inputs.base.epochs[x.base_index], &inputs.rover.epochs[x.rover_index]);
        let ok = sol.has_solution();
        set_counting(false);
        solutions += ok as usize;
        let n = allocs() - before;
        if n > worst.1 {
            worst = (half + k, n);
        }
    }
    let total = allocs();
    if total > 0 {
        eprintln!("{freq} {multipath}: worst epoch {} with {} allocations", worst.0, worst.1);
    }
    Some((total, m.len() - half, solutions))
}

fn check(freq: &str, multipath: &str) {
    let Some((allocs, epochs, solutions)) = allocations(freq, multipath) else { return };
    // The engine must actually have been solving (a failing engine allocates nothing either).
    assert!(solutions * 10 >= epochs * 9, "{freq} {multipath}: only {solutions} of {epochs} epochs solved");
    assert_eq!(allocs, 0, "{freq} {multipath}: {allocs} heap allocations over {epochs} steady-state epochs");
}

#[test]
fn standard_l1_does_not_allocate_per_epoch() {
    check("l1", "none");
}

#[test]
fn wavelet_l1_does_not_allocate_per_epoch() {
    check("l1", "wavelet");
}

#[test]
fn standard_l1l2_does_not_allocate_per_epoch() {
    check("l1l2", "none");
}

#[test]
fn wavelet_l1l2_does_not_allocate_per_epoch() {
    check("l1l2", "wavelet");
}

#[test]
fn the_counter_sees_allocations() {
    // Positive control: the counting allocator is installed and counts on this thread.
    let before = allocs();
    set_counting(true);
    let v: Vec<u64> = std::hint::black_box(Vec::with_capacity(16));
    set_counting(false);
    drop(v);
    assert!(allocs() > before);
}
