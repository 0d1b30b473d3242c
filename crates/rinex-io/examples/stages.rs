//! Times the stages of `read_obs` on one file, with each record decoder:
//! `cargo run --release --example stages -- FILE [native|crate] [REPEATS]`.
//!
//! With a decoder named, runs only `read_obs` with it REPEATS times (default 1) and prints nothing
//! else: the form to count instructions with (`valgrind --tool=callgrind`, `perf stat -e instructions`).
use rtkwave_rinex_io::{read_obs_bytes, read_obs_with, ObsDecoder, ObsReadOptions};
use std::io::Read;
fn main() {
    let Some(p) = std::env::args().nth(1) else {
        eprintln!("usage: stages FILE [native|crate] [REPEATS]");
        std::process::exit(2);
    };
    let path = std::path::Path::new(&p);
    let decoder = |name: &str| match name {
        "native" => ObsDecoder::Native,
        "crate" => ObsDecoder::RinexCrate,
        other => {
            eprintln!("unknown decoder {other:?} (native or crate)");
            std::process::exit(2);
        }
    };
    if let Some(which) = std::env::args().nth(2) {
        let options = ObsReadOptions::default().with_decoder(decoder(&which));
        let repeats: usize = std::env::args().nth(3).and_then(|r| r.parse().ok()).unwrap_or(1);
        let mut epochs = 0;
        for _ in 0..repeats {
            epochs += read_obs_with(path, options).unwrap().epochs.len();
        }
        std::hint::black_box(epochs);
        return;
    }
    let raw = std::fs::read(&p).unwrap();
    let best = |f: &mut dyn FnMut()| {
        (0..15)
            .map(|_| {
                let t = std::time::Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .fold(f64::INFINITY, f64::min)
    };
    let mut text = Vec::new();
    let gz = raw.starts_with(&[0x1f, 0x8b]);
    let t_gz = if gz {
        best(&mut || {
            text.clear();
            flate2::read::MultiGzDecoder::new(raw.as_slice()).read_to_end(&mut text).unwrap();
        })
    } else {
        text = raw.clone();
        0.0
    };
    let t_crate = best(&mut || {
        let _ = rinex::Rinex::parse_with_diagnostics(&mut std::io::BufReader::new(text.as_slice())).unwrap();
    });
    println!("best of 15, ms: gunzip {t_gz:.1}  rinex-crate parse alone {t_crate:.1}");
    for (name, d) in [("native", ObsDecoder::Native), ("rinex-crate", ObsDecoder::RinexCrate)] {
        let options = ObsReadOptions::default().with_decoder(d);
        let t_text = best(&mut || {
            let _ = read_obs_bytes(path, text.clone(), options).unwrap();
        });
        let t_all = best(&mut || {
            let _ = read_obs_with(path, options).unwrap();
        });
        println!("  {name:>11} decoder: read_obs_bytes(plain) {t_text:.1}  read_obs(file) {t_all:.1}");
    }
}
