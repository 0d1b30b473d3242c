//! Observation / navigation parse throughput (MB/s of RINEX text, epochs/s).
//!
//! On the UPC 1 h files (`glab-upc1-upc2-2010`, RINEX 2.11 gz, 3600 epochs) and the MatRTKLIB
//! RINEX 3.04 file when the shared data is present (`$RTKWAVE_DATA` or `../shared/data`), and on a
//! generated RINEX 2.11 file of the same size otherwise. Stages timed apart: gunzip alone, the
//! `rinex` crate alone (`Rinex::parse` on the decompressed text), and the whole `read_obs` with each
//! record decoder (`read_obs/native`, the default, and `read_obs/rinex-crate`).

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rtkwave_rinex_io::{read_obs_with, ObsDecoder, ObsReadOptions};
use std::io::Read;
use std::path::{Path, PathBuf};

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("RTKWAVE_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
    };
    dir.is_dir().then_some(dir)
}

fn gunzip(bytes: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    flate2::read::MultiGzDecoder::new(bytes).read_to_end(&mut out).unwrap();
    out
}

struct Case {
    name: String,
    path: PathBuf,
    raw: Vec<u8>,
    text: Vec<u8>,
    epochs: u64,
}

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    if let Some(d) = data_dir() {
        for (rel, epochs) in [
            ("glab-upc1-upc2-2010/UPC20770.11o.gz", 3600),
            ("glab-upc1-upc2-2010/UPC10770.11o.gz", 3600),
            ("matrtklib-static-2024/base.obs", 301),
        ] {
            let path = d.join(rel);
            if let Ok(raw) = std::fs::read(&path) {
                let text = if raw.starts_with(&[0x1f, 0x8b]) { gunzip(&raw) } else { raw.clone() };
                out.push(Case { name: rel.rsplit('/').next().unwrap().to_string(), path, raw, text, epochs });
            }
        }
    }
    if out.is_empty() {
        eprintln!("shared data not found; benchmarking a generated RINEX 2.11 file (3600 epochs, 10 satellites)");
        // 30 s spacing in the generator; the epoch count and size are what matter here.
        let g = common::Gen {
            epochs: 3600,
            prns: vec![3, 6, 7, 11, 16, 18, 19, 21, 22, 24],
            last_obs: false,
            ..Default::default()
        };
        let text = common::rinex2(&g).into_bytes();
        let path = std::env::temp_dir().join("rtkwave-bench-generated.11o");
        std::fs::write(&path, &text).unwrap();
        out.push(Case { name: "generated.11o".into(), path, raw: text.clone(), text, epochs: 3600 });
    }
    out
}

fn decoders() -> [(&'static str, ObsReadOptions); 2] {
    [
        ("native", ObsReadOptions::default()),
        ("rinex-crate", ObsReadOptions::default().with_decoder(ObsDecoder::RinexCrate)),
    ]
}

fn bench(c: &mut Criterion) {
    for case in cases() {
        let mut g = c.benchmark_group(format!("obs-bytes/{}", case.name));
        g.sample_size(20);
        g.throughput(Throughput::Bytes(case.text.len() as u64));
        if case.raw.starts_with(&[0x1f, 0x8b]) {
            g.bench_function("gunzip", |b| b.iter(|| gunzip(&case.raw)));
        }
        g.bench_function("rinex-crate-parse", |b| {
            b.iter(|| rinex::Rinex::parse(&mut std::io::BufReader::new(case.text.as_slice())).unwrap())
        });
        for (name, options) in decoders() {
            g.bench_function(format!("read_obs/{name}"), |b| b.iter(|| read_obs_with(&case.path, options).unwrap()));
        }
        g.finish();
        let mut g = c.benchmark_group(format!("obs-epochs/{}", case.name));
        g.sample_size(20);
        g.throughput(Throughput::Elements(case.epochs));
        for (name, options) in decoders() {
            g.bench_function(BenchmarkId::new(format!("read_obs/{name}"), case.epochs), |b| {
                b.iter(|| read_obs_with(&case.path, options).unwrap())
            });
        }
        g.finish();
    }
    let nav = data_dir().map(|d| d.join("glab-upc1-upc2-2010/brdc0770.11n")).filter(|p| p.is_file());
    let (nav_path, nav_bytes) = match nav {
        Some(p) => {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        }
        None => {
            let p = std::env::temp_dir().join("rtkwave-bench-generated.10n");
            std::fs::write(&p, common::nav2()).unwrap();
            let b = std::fs::read(&p).unwrap();
            (p, b)
        }
    };
    let mut g = c.benchmark_group("nav");
    g.sample_size(20);
    g.throughput(Throughput::Bytes(nav_bytes.len() as u64));
    g.bench_function(nav_path.file_name().unwrap().to_string_lossy().to_string(), |b| {
        b.iter(|| rtkwave_rinex_io::read_nav(Path::new(&nav_path)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
