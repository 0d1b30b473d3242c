//! The injected events of S3 are in the files as the truth says: slips move the ambiguity by their size
//! and set LLI when flagged; outliers add their error to C1C; the forced reference change removes the
//! highest satellite from both receivers for 30 s.

mod common;
use common::scenario;
use rtkwave_core::ObsCode;
use rtkwave_sim::{simulate, Band, EventKind};

#[test]
fn s3_events_are_in_the_observations() {
    let mut s = scenario("s3_events.toml");
    let sim = simulate(&s, 9).unwrap();
    s.cycle_slips = None;
    s.code_outliers = None;
    let clean = simulate(&s, 9).unwrap();
    let t0 = sim.truth[0].time;
    let idx = |t: rtkwave_core::GpsTime| (t.diff_s(t0) / s.interval_s).round() as usize;
    let (mut slips, mut flagged, mut outliers, mut masks) = (0, 0, 0, 0);
    for e in &sim.events {
        let k = idx(e.time);
        match e.kind {
            EventKind::CycleSlip { cycles, lli } => {
                let (r, band) = (e.receiver.unwrap(), e.band.unwrap());
                let before = sim.ambiguity(r, e.sat, band, sim.truth[k - 1].time).unwrap();
                let after = sim.ambiguity(r, e.sat, band, e.time).unwrap();
                assert_eq!(after - before, cycles, "{e:?}");
                let code = ObsCode::new(if band == Band::L1 { "L1C" } else { "L2W" }).unwrap();
                let v = sim.obs(r)[k].sat(e.sat).unwrap().get(code).unwrap();
                if lli {
                    assert_eq!(v.lli.unwrap_or(0) & 1, 1, "{e:?}");
                    if cycles.fract() != 0.0 {
                        assert_eq!(v.lli.unwrap() & 2, 2, "half-cycle flag: {e:?}");
                    }
                    flagged += 1;
                } else {
                    assert_eq!(v.lli, None, "unflagged slip must not set LLI: {e:?}");
                }
                slips += 1;
            }
            EventKind::CodeOutlier { error_m } => {
                let r = e.receiver.unwrap();
                let c1c = ObsCode(*b"C1C");
                let a = sim.obs(r)[k].sat(e.sat).unwrap().get(c1c).unwrap().value;
                let b = clean.obs(r)[k].sat(e.sat).unwrap().get(c1c).unwrap().value;
                assert!((a - b - error_m).abs() < 1e-6 && (5.0..=20.0).contains(&error_m.abs()), "{e:?}");
                outliers += 1;
            }
            EventKind::Masked { until } => {
                assert_eq!(until.nanos() - e.time.nanos(), 30_000_000_000);
                assert_eq!(e.time.nanos() - t0.nanos(), 600_000_000_000);
                // Highest at the base just before the mask: the largest clean C/N0 (linear in sin e).
                let cn0 = |sat| sim.base_obs[k - 1].sat(sat).unwrap().get(ObsCode(*b"S1C")).unwrap().value;
                let best = sim.base_obs[k - 1].sats.iter().map(|x| cn0(x.sat)).fold(f64::MIN, f64::max);
                assert_eq!(cn0(e.sat), best);
                for j in k..k + 30 {
                    assert!(sim.base_obs[j].sat(e.sat).is_none() && sim.rover_obs[j].sat(e.sat).is_none());
                }
                assert!(sim.base_obs[k + 30].sat(e.sat).is_some());
                // Back with a new lock: LLI set and a new ambiguity arc.
                let l1 = sim.base_obs[k + 30].sat(e.sat).unwrap().get(ObsCode(*b"L1C")).unwrap();
                assert_eq!(l1.lli, Some(1));
                masks += 1;
            }
            EventKind::Reacquired => {
                let r = e.receiver.unwrap();
                assert!(sim.obs(r)[k - 1].sat(e.sat).is_none());
            }
        }
    }
    eprintln!(
        "S3 seed 9: {slips} slips ({flagged} with LLI), {outliers} outliers, {masks} masks, {} events",
        sim.events.len()
    );
    // 3 per satellite-band-hour over ≈ 8 satellites × 2 bands × 2 receivers × 1000 s ≈ 27 expected.
    assert!((10..=50).contains(&slips), "{slips} slips");
    assert!(flagged > 0 && flagged < slips);
    assert_eq!(outliers, 8);
    assert_eq!(masks, 1);
    // Without LLI on the rover, nothing else differs between the slip-free and the slipped files than the
    // slips and outliers: the same satellites in every epoch.
    for (a, b) in sim.rover_obs.iter().zip(&clean.rover_obs) {
        assert_eq!(a.sats.len(), b.sats.len());
    }
}
