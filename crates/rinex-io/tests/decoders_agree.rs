//! The native record decoder and the `rinex`-crate decoder give identical [`ObsFile`]s on every
//! observation file of the shared data (`$RTKWAVE_DATA` or `../shared/data`, every sub-directory), on
//! the committed simulated files `testdata/sim/s1/*.rnx.gz` and on generated files (RINEX 2 and 3,
//! `X1` columns, CRINEX): same header, epochs (time, flag, receiver clock offset, satellites, every
//! signal's code, LLI and signal strength), events and warnings, and values **bit-identical**
//! (`f64::to_bits`): both decoders produce the correctly rounded double of the decimal as written —
//! the `rinex` crate through `str::parse::<f64>`, the native one through Clinger's exact fast path
//! (see `rtkwave_rinex_io::records`) — so no tolerance is needed or allowed.

mod common;
use common::*;
use rtkwave_rinex_io::{read_obs_bytes, read_obs_text, ObsDecoder, ObsFile, ObsReadOptions};
use std::path::{Path, PathBuf};

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn data_dir() -> Option<PathBuf> {
    let dir = match std::env::var_os("RTKWAVE_DATA") {
        Some(d) => PathBuf::from(d),
        None => workspace_root().join("../shared/data"),
    };
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("shared data not found at {}; skipping", dir.display());
        None
    }
}

fn gunzip(bytes: Vec<u8>) -> Vec<u8> {
    if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut out = Vec::new();
        std::io::Read::read_to_end(&mut flate2::read::MultiGzDecoder::new(bytes.as_slice()), &mut out).unwrap();
        out
    } else {
        bytes
    }
}

/// Whether the (decompressed) bytes are a RINEX or CRINEX observation file, from the first lines.
fn is_observation(text: &[u8]) -> bool {
    let head = String::from_utf8_lossy(&text[..text.len().min(400)]);
    head.lines()
        .take(3)
        .any(|l| l.get(60..).is_some_and(|lab| lab.trim() == "RINEX VERSION / TYPE") && l.get(20..21) == Some("O"))
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files_under(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// Asserts the two files are identical, values bit for bit; returns (epochs, satellite records, values).
fn assert_same(name: &str, a: &ObsFile, b: &ObsFile) -> (usize, usize, usize) {
    assert_eq!(a.header, b.header, "{name}: header");
    assert_eq!(a.epochs.len(), b.epochs.len(), "{name}: epoch count");
    let (mut sats, mut values) = (0, 0);
    for (k, (x, y)) in a.epochs.iter().zip(&b.epochs).enumerate() {
        let at = format!("{name}: epoch {k} ({})", x.time);
        assert_eq!(x.time, y.time, "{at}: time");
        assert_eq!(x.flag, y.flag, "{at}: flag");
        assert_eq!(x.clock_offset_s.map(f64::to_bits), y.clock_offset_s.map(f64::to_bits), "{at}: clock offset");
        let ids = |e: &rtkwave_core::ObsEpoch| e.sats.iter().map(|s| s.sat).collect::<Vec<_>>();
        assert_eq!(ids(x), ids(y), "{at}: satellites");
        for (s, t) in x.sats.iter().zip(&y.sats) {
            assert_eq!(s.signals.len(), t.signals.len(), "{at} {}: signal count", s.sat);
            for ((c, v), (d, w)) in s.signals.iter().zip(&t.signals) {
                assert_eq!(c, d, "{at} {}: code", s.sat);
                assert_eq!(v.value.to_bits(), w.value.to_bits(), "{at} {} {c}: {} vs {}", s.sat, v.value, w.value);
                assert_eq!((v.lli, v.snr), (w.lli, w.snr), "{at} {} {c}: LLI / signal strength", s.sat);
                values += 1;
            }
            sats += 1;
        }
    }
    assert_eq!(a.events, b.events, "{name}: events");
    assert_eq!(a.warnings, b.warnings, "{name}: warnings");
    (a.epochs.len(), sats, values)
}

fn both(path: &Path, bytes: Vec<u8>) -> (ObsFile, ObsFile) {
    let native = read_obs_bytes(path, bytes.clone(), ObsReadOptions::default()).unwrap();
    let krate = read_obs_bytes(path, bytes, ObsReadOptions::default().with_decoder(ObsDecoder::RinexCrate)).unwrap();
    (native, krate)
}

#[test]
fn native_and_rinex_crate_agree_on_shared_and_simulated_files() {
    let mut files = Vec::new();
    if let Some(d) = data_dir() {
        files_under(&d, &mut files);
    }
    let sim = workspace_root().join("testdata/sim/s1");
    let mut sim_files: Vec<PathBuf> = match std::fs::read_dir(&sim) {
        Ok(rd) => rd.map(|e| e.unwrap().path()).filter(|p| p.to_string_lossy().ends_with(".rnx.gz")).collect(),
        Err(_) => {
            eprintln!("simulated files not found at {}; skipping them", sim.display());
            Vec::new()
        }
    };
    sim_files.sort();
    files.extend(sim_files);
    let mut compared = 0;
    for p in files {
        let bytes = std::fs::read(&p).unwrap();
        if !is_observation(&gunzip(bytes.clone())) {
            continue;
        }
        let (native, krate) = both(&p, bytes);
        let (epochs, sats, values) = assert_same(&p.display().to_string(), &native, &krate);
        eprintln!(
            "{}: identical: {epochs} epochs, {sats} satellite records, {values} values, {} events, {} warnings",
            p.display(),
            native.events.len(),
            native.warnings.len()
        );
        assert!(epochs > 0);
        compared += 1;
    }
    eprintln!("{compared} observation files compared");
}

#[test]
fn native_and_rinex_crate_agree_on_generated_files() {
    let gens = [
        Gen::default(),
        Gen { x1: true, ..Gen::default() },
        Gen { prns: (1..=30).rev().collect(), skip: vec![2, 5], ..Gen::default() },
    ];
    for (k, g) in gens.iter().enumerate() {
        for v3 in [true, false] {
            if g.x1 && !v3 {
                continue;
            }
            let text = if v3 { rinex3(g) } else { rinex2(g) };
            let name = format!("gen{k}-v{}", if v3 { 3 } else { 2 });
            let path = Path::new(&name);
            let native = read_obs_text(path, &text, ObsReadOptions::default()).unwrap();
            let krate =
                read_obs_text(path, &text, ObsReadOptions::default().with_decoder(ObsDecoder::RinexCrate)).unwrap();
            let (epochs, _, values) = assert_same(&name, &native, &krate);
            assert_eq!(epochs, g.epochs - g.skip.len());
            assert_eq!(values, epochs * g.prns.len() * if v3 { 4 } else { 6 });
        }
    }
}
