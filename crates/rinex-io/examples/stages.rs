//! Times the stages of `read_obs` on one file: `cargo run --release --example stages -- FILE`.
use std::io::Read;
fn main() {
    let Some(p) = std::env::args().nth(1) else {
        eprintln!("usage: stages FILE");
        std::process::exit(2);
    };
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
    let path = std::path::Path::new(&p);
    let t_text = best(&mut || {
        let _ = rtkwave_rinex_io::read_obs_bytes(path, text.clone(), Default::default()).unwrap();
    });
    let t_all = best(&mut || {
        let _ = rtkwave_rinex_io::read_obs(path).unwrap();
    });
    println!("best of 15, ms: gunzip {t_gz:.1}  rinex-crate parse {t_crate:.1}  read_obs_bytes(plain) {t_text:.1}  read_obs(file) {t_all:.1}");
}
