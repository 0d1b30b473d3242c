//! Same scenario and seed → identical bytes; another seed → other noise, ambiguities and slips.

mod common;
use common::{scenario, temp_dir};
use rtkwave_sim::{simulate, write};

#[test]
fn same_seed_same_bytes() {
    // S3 uses every random stream: noise, clocks, ambiguities, slips, outliers; L1 and L2; gzip.
    let s = scenario("s3_events.toml");
    let (a, b, c) = (temp_dir("det-a"), temp_dir("det-b"), temp_dir("det-c"));
    let files_a = write(&simulate(&s, 42).unwrap(), &a).unwrap();
    let files_b = write(&simulate(&s, 42).unwrap(), &b).unwrap();
    write(&simulate(&s, 43).unwrap(), &c).unwrap();
    assert_eq!(files_a.len(), files_b.len());
    assert!(files_a.len() >= 7);
    for fa in &files_a {
        let name = fa.file_name().unwrap();
        let bytes_a = std::fs::read(fa).unwrap();
        assert!(!bytes_a.is_empty());
        assert_eq!(bytes_a, std::fs::read(b.join(name)).unwrap(), "{name:?} differs between two runs");
    }
    for name in ["base.rnx.gz", "rover.rnx.gz", "ambiguities.csv", "events.csv", "truth.csv"] {
        assert_ne!(
            std::fs::read(a.join(name)).unwrap(),
            std::fs::read(c.join(name)).unwrap(),
            "{name} same for seeds 42 and 43"
        );
    }
    // The navigation file depends on the scenario only.
    assert_eq!(std::fs::read(a.join("nav.rnx")).unwrap(), std::fs::read(c.join("nav.rnx")).unwrap());
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}
