//! Per-epoch DD formation latency: `Differencer::form` for 9 satellites, GPS L1 (16 DDs) and L1 + L2 (32 DDs),
//! on the synthetic geometry of the tests (closure source: a circular orbit, so the figure is the
//! differencing cost plus a cheap orbit), and with broadcast ephemerides (`EphemerisStore`, IS-GPS-200 orbit
//! evaluation included) on the first glab UPC epoch when the shared data are present.

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use criterion::{criterion_group, criterion_main, Criterion};
use rtkwave_differencing::*;
use std::hint::black_box;

fn synthetic(c: &mut Criterion) {
    let sc = Scenario::nine();
    let src = sc.source();
    for (name, dual, cfg) in [("L1", false, DdConfig::default()), ("L1+L2", true, DdConfig::gps_l1_l2())] {
        let epochs: Vec<_> = (0..300).map(|k| epoch_pair(&sc, k, dual, usize::MAX)).collect();
        let mut d = Differencer::new(cfg).unwrap();
        let mut out = DdEpoch::default();
        let mut k = 0;
        c.bench_function(&format!("dd_form_synthetic_9sat_{name}"), |b| {
            b.iter(|| {
                if k % epochs.len() == 0 {
                    d.reset(); // time restarts: forget the slip history (amortised over 300 epochs)
                }
                let (be, re) = &epochs[k % epochs.len()];
                k += 1;
                let res =
                    d.form(&ReceiverInput::new(be, base_pos()), &ReceiverInput::new(re, rover_pos()), &src, &mut out);
                black_box(res.is_ok());
                black_box(out.len())
            })
        });
    }
}

fn broadcast(c: &mut Criterion) {
    let root = std::env::var_os("RTKWAVE_DATA")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let dir = root.join("glab-upc1-upc2-2010");
    if !dir.is_dir() {
        eprintln!("shared data not found at {}; skipping the broadcast bench", dir.display());
        return;
    }
    let b = rtkwave_rinex_io::read_obs(dir.join("UPC10770.11o.gz")).expect("base");
    let r = rtkwave_rinex_io::read_obs(dir.join("UPC20770.11o.gz")).expect("rover");
    let nav = rtkwave_rinex_io::read_nav(dir.join("brdc0770.11n")).expect("nav");
    let store = rtkwave_orbit::EphemerisStore::new(nav.ephemerides);
    for (name, cfg) in [("L1", DdConfig::default()), ("L1+L2", DdConfig::gps_l1_l2())] {
        // `_cached`: the engine's path, the epoch's satellite states evaluated once (`EpochStates::fill`, timed
        // with the differencing) and served to both receivers through `CachedEphemerides`.
        for cached in [false, true] {
            let mut d = Differencer::new(cfg.clone()).unwrap();
            let mut out = DdEpoch::default();
            let mut states = rtkwave_orbit::EpochStates::with_capacity(64);
            let mut k = 0;
            let n = 600.min(b.epochs.len()).min(r.epochs.len());
            let id = format!("dd_form_upc_broadcast_{name}{}", if cached { "_cached" } else { "" });
            c.bench_function(&id, |bch| {
                bch.iter(|| {
                    let i = k % n;
                    if i == 0 {
                        d.reset();
                    }
                    k += 1;
                    let (base, rover) =
                        (ReceiverInput::new(&b.epochs[i], base_pos()), ReceiverInput::new(&r.epochs[i], rover_pos()));
                    let res = if cached {
                        states.fill(&store, &r.epochs[i]);
                        let src = rtkwave_differencing::CachedEphemerides { store: &store, states: &states };
                        d.form(&base, &rover, &src, &mut out)
                    } else {
                        d.form(&base, &rover, &store, &mut out)
                    };
                    black_box(res.is_ok());
                    black_box(out.len())
                })
            });
        }
    }
}

criterion_group!(benches, synthetic, broadcast);
criterion_main!(benches);
