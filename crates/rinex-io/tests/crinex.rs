//! CRINEX 1 and 3: files compressed by the `rinex` crate's Hatanaka compressor from generated RINEX
//! read back identical to the plain files.

mod common;
use common::*;
use rtkwave_rinex_io::{read_obs_text, ObsReadOptions, RinexIoError};
use std::path::Path;

/// Compresses plain RINEX text to CRINEX (version 1 for RINEX 2, 3 for RINEX 3).
pub fn compress(plain: &str) -> String {
    let mut rnx = rinex::Rinex::parse(&mut std::io::BufReader::new(plain.as_bytes())).unwrap();
    let major = rnx.header.version.major;
    let v = if major >= 3 {
        rinex::prelude::Version { major: 3, minor: 0 }
    } else {
        rinex::prelude::Version { major: 1, minor: 0 }
    };
    let obs = rnx.header.obs.as_mut().unwrap();
    obs.crinex = Some(rinex::hatanaka::CRINEX::default().with_version(v).with_prog("RNX2CRX ver.4.0.7"));
    let mut out = Vec::new();
    {
        let mut w = std::io::BufWriter::new(&mut out);
        rnx.format(&mut w).unwrap();
    }
    String::from_utf8(out).unwrap()
}

#[test]
fn crinex_reads_like_plain() {
    for v3 in [true, false] {
        let g = Gen { epochs: 20, prns: vec![2, 5, 7, 13, 21, 30], ..Gen::default() };
        let plain = if v3 { rinex3(&g) } else { rinex2(&g) };
        let crx = compress(&plain);
        assert!(crx.lines().next().unwrap().contains("CRINEX VERS"), "{}", &crx[..200]);
        let a = read_obs_text(Path::new("plain"), &plain, ObsReadOptions::default()).unwrap();
        let b = read_obs_text(Path::new("compressed.crx"), &crx, ObsReadOptions::default()).unwrap();
        assert_eq!(b.header.crinex, Some(if v3 { 3 } else { 1 }));
        assert_eq!(a.epochs.len(), 20);
        assert_eq!(a.epochs, b.epochs, "v3={v3}");
        assert!(b.warnings.is_empty(), "{:?}", b.warnings);
    }
}

#[test]
fn corrupt_crinex_is_an_error_not_a_panic() {
    let crx = compress(&rinex3(&Gen::default()));
    let header_end = crx.find("END OF HEADER").unwrap() + 80;
    // Garbage in the differenced data of the 3rd epoch.
    let mut bytes = crx.into_bytes();
    let pos = header_end + 400;
    for b in &mut bytes[pos..pos + 30] {
        *b = b'9';
    }
    let text = String::from_utf8(bytes).unwrap();
    match read_obs_text(Path::new("corrupt.crx"), &text, ObsReadOptions::default()) {
        Ok(f) => panic!("corrupt CRINEX accepted: {} epochs, warnings {:?}", f.epochs.len(), f.warnings),
        Err(e) => {
            eprintln!("{e}");
            assert!(matches!(e, RinexIoError::Crinex { .. }), "{e:?}");
            assert!(e.to_string().contains("corrupt.crx"), "{e}");
        }
    }
}
