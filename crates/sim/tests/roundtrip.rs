//! The written files read back through `rtkwave-rinex-io` (the engine's door) equal the simulation.

mod common;
use common::{scenario, temp_dir};
use rtkwave_core::Constellation;
use rtkwave_sim::{simulate, write, NavSource, Receiver};

fn check_roundtrip(gzip: bool) {
    let mut s = scenario("s3_events.toml");
    s.output.gzip = gzip;
    let sim = simulate(&s, 5).unwrap();
    let dir = temp_dir(if gzip { "rt-gz" } else { "rt-plain" });
    write(&sim, &dir).unwrap();
    let ext = if gzip { "rnx.gz" } else { "rnx" };
    for receiver in [Receiver::Base, Receiver::Rover] {
        let path = dir.join(format!("{}.{ext}", receiver.as_str()));
        let file = rtkwave_rinex_io::read_obs(&path).unwrap();
        assert!(file.warnings.is_empty(), "{path:?}: {:?}", file.warnings);
        let h = &file.header;
        assert_eq!((h.version.major, h.version.minor), (3, 4));
        assert_eq!(h.interval_s, Some(1.0));
        assert_eq!(h.time_of_first_obs, Some(sim.truth[0].time));
        let types = &h.obs_types[0];
        assert_eq!(types.constellation, Constellation::Gps);
        assert_eq!(types.written, ["C1C", "L1C", "D1C", "S1C", "C2W", "L2W", "D2W", "S2W"]);
        if receiver == Receiver::Base {
            assert!((h.approx_position_m.unwrap() - sim.base_ecef_m).norm() < 1e-4);
        }
        let mem = sim.obs(receiver);
        assert_eq!(file.epochs.len(), mem.len());
        let mut lli_count = 0;
        for (fe, me) in file.epochs.iter().zip(mem) {
            assert_eq!(fe.time, me.time);
            assert_eq!(fe.sats.len(), me.sats.len(), "{}", me.time);
            for (fs, ms) in fe.sats.iter().zip(&me.sats) {
                assert_eq!(fs.sat, ms.sat);
                for (code, mv) in &ms.signals {
                    let fv = fs.get(*code).unwrap_or_else(|| panic!("{} {} {code} missing", me.time, ms.sat));
                    // F14.3: rounding to 0.5e-3, plus the parse of a 13-digit number (≤ 1e-8 here).
                    assert!(
                        (fv.value - mv.value).abs() <= 0.5e-3 + 1e-8,
                        "{} {} {code}: {} vs {}",
                        me.time,
                        ms.sat,
                        fv.value,
                        mv.value
                    );
                    assert_eq!(fv.lli.filter(|&l| l != 0), mv.lli, "{} {} {code} LLI", me.time, ms.sat);
                    assert_eq!(fv.snr, mv.snr, "{} {} {code} SSI", me.time, ms.sat);
                    if mv.lli.is_some() {
                        lli_count += 1;
                    }
                }
            }
        }
        // Slips with LLI, reacquisitions and rising satellites all show up as LLI.
        assert!(lli_count > 0);
    }
    // The navigation file: every record back, to the 13 digits of D19.12, and the same satellite positions.
    let NavSource::Generated(ephs) = &sim.nav else { panic!("nominal") };
    let nav = rtkwave_rinex_io::read_nav(dir.join("nav.rnx")).unwrap();
    assert!(nav.warnings.is_empty(), "{:?}", nav.warnings);
    assert_eq!(nav.ephemerides.len(), ephs.len());
    let mut mine = ephs.clone();
    mine.sort_by_key(|e| (e.sat, e.toc));
    for (r, m) in nav.ephemerides.iter().zip(&mine) {
        assert_eq!((r.sat, r.toc, r.toe, r.iode, r.health), (m.sat, m.toc, m.toe, m.iode, m.health));
        for (a, b) in [(r.sqrt_a, m.sqrt_a), (r.m0_rad, m.m0_rad), (r.omega0_rad, m.omega0_rad), (r.i0_rad, m.i0_rad)] {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{}: {a} vs {b}", m.sat);
        }
        assert_eq!((r.e, r.af0_s, r.omega_rad, r.omega_dot_rad_s), (0.0, 0.0, 0.0, 0.0));
        for dt in [0.0, 1000.0, -3600.0] {
            let t = m.toe.add_s(dt);
            let a = rtkwave_orbit::broadcast::sat_state(r, t).unwrap();
            let b = rtkwave_orbit::broadcast::sat_state(m, t).unwrap();
            assert!((a.pos_m - b.pos_m).norm() < 1e-3, "{} at {t}: {} m", m.sat, (a.pos_m - b.pos_m).norm());
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn plain_roundtrip() {
    check_roundtrip(false);
}

#[test]
fn gzip_roundtrip() {
    check_roundtrip(true);
}
