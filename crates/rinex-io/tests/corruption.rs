//! Random byte corruption never panics: every mutated file gives `Ok` (with consistent data) or a
//! `RinexIoError`, with either record decoder. The `rinex` crate can panic on corrupt CRINEX; those panics
//! must be contained.

mod common;
use common::*;
use proptest::prelude::*;
use rtkwave_rinex_io::{read_nav_bytes, read_obs_bytes, ObsDecoder, ObsReadOptions};
use std::path::Path;

mod crinex_gen {
    pub fn compress(plain: &str) -> String {
        let mut rnx = rinex::Rinex::parse(&mut std::io::BufReader::new(plain.as_bytes())).unwrap();
        let major = rnx.header.version.major;
        let v = rinex::prelude::Version { major: if major >= 3 { 3 } else { 1 }, minor: 0 };
        rnx.header.obs.as_mut().unwrap().crinex = Some(rinex::hatanaka::CRINEX::default().with_version(v));
        let mut out = Vec::new();
        rnx.format(&mut std::io::BufWriter::new(&mut out)).unwrap();
        String::from_utf8(out).unwrap()
    }
}

fn bases() -> Vec<Vec<u8>> {
    let g = Gen { epochs: 6, ..Gen::default() };
    let gx = Gen { epochs: 6, x1: true, ..Gen::default() };
    vec![
        rinex3(&g).into_bytes(),
        rinex2(&g).into_bytes(),
        rinex3(&gx).into_bytes(),
        crinex_gen::compress(&rinex3(&g)).into_bytes(),
        crinex_gen::compress(&rinex2(&g)).into_bytes(),
        nav2().into_bytes(),
    ]
}

#[derive(Debug, Clone)]
enum Mutation {
    Replace(f64, u8),
    Delete(f64, usize),
    Insert(f64, u8),
    Truncate(f64),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let byte = prop_oneof![b' '..=b'~', any::<u8>(), Just(b'\n'), Just(b' '), b'0'..=b'9'];
    prop_oneof![
        4 => (0.0..1.0f64, byte.clone()).prop_map(|(p, b)| Mutation::Replace(p, b)),
        2 => (0.0..1.0f64, 1usize..40).prop_map(|(p, n)| Mutation::Delete(p, n)),
        2 => (0.0..1.0f64, byte).prop_map(|(p, b)| Mutation::Insert(p, b)),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
    ]
}

fn apply(mut bytes: Vec<u8>, muts: &[Mutation]) -> Vec<u8> {
    for m in muts {
        if bytes.is_empty() {
            break;
        }
        let at = |p: f64, len: usize| ((p * len as f64) as usize).min(len.saturating_sub(1));
        match *m {
            Mutation::Replace(p, b) => {
                let i = at(p, bytes.len());
                bytes[i] = b;
            }
            Mutation::Delete(p, n) => {
                let i = at(p, bytes.len());
                let j = (i + n).min(bytes.len());
                bytes.drain(i..j);
            }
            Mutation::Insert(p, b) => {
                let i = at(p, bytes.len());
                bytes.insert(i, b);
            }
            Mutation::Truncate(p) => {
                let i = at(p, bytes.len());
                bytes.truncate(i);
            }
        }
    }
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 768, ..ProptestConfig::default() })]
    #[test]
    fn mutated_files_never_panic(which in 0usize..6, muts in prop::collection::vec(mutation(), 1..6), lenient in any::<bool>(), with_crate in any::<bool>()) {
        let base = bases().swap_remove(which);
        let bytes = apply(base, &muts);
        let path = Path::new("mutated.obs");
        match read_obs_bytes(path, bytes.clone(), ObsReadOptions { allow_truncated: lenient, decoder: if with_crate { ObsDecoder::RinexCrate } else { ObsDecoder::Native } }) {
            Ok(f) => {
                prop_assert!(!f.epochs.is_empty());
                prop_assert!(f.epochs.windows(2).all(|w| w[0].time <= w[1].time));
                for e in &f.epochs {
                    prop_assert!(e.sats.windows(2).all(|w| w[0].sat < w[1].sat));
                    prop_assert!(e.sats.iter().all(|s| s.signals.iter().all(|(_, v)| v.value.is_finite())));
                }
            }
            Err(e) => prop_assert!(e.to_string().contains("mutated.obs"), "{}", e),
        }
        match read_nav_bytes(Path::new("mutated.nav"), bytes) {
            Ok(n) => prop_assert!(n.ephemerides.iter().all(|e| e.sqrt_a.is_finite())),
            Err(e) => prop_assert!(e.to_string().contains("mutated.nav"), "{}", e),
        }
    }
}
