//! Double differences on synthetic geometry with known truth (tests/common): o−c at the truth equals λN in
//! phase and 0 in code; design rows are the derivative of the computed DD; the covariance equals D Q Dᵀ
//! built by hand; reference changes re-express continuously; injected slips are flagged.

mod common;

use common::*;
use nalgebra::DMatrix;
use rtkwave_core::constants::{GPS_L1_WAVELENGTH_M, GPS_L2_WAVELENGTH_M};
use rtkwave_core::{ObsCode, ObsEpoch, SatId};
use rtkwave_differencing::*;

/// Time quantisation bound: GpsTime has 1 ns resolution, so each emission time is rounded by ≤ 0.5 ns, which
/// moves a range by ≤ 0.5 ns × 800 m/s = 0.4 µm; a DD combines four ranges.
const TIME_QUANTISATION_M: f64 = 4.0 * 0.5e-9 * 800.0;

fn truth_dd_cycles(sat: SatId, reference: SatId, freq: FreqId) -> f64 {
    let pick = |a: (f64, f64)| if freq == FreqId::GPS_L1 { a.0 } else { a.1 };
    let sd = |s: SatId| pick(amb_rover(s)) - pick(amb_base(s));
    sd(sat) - sd(reference)
}

fn form(
    d: &mut Differencer,
    sc: &Scenario,
    b: &ObsEpoch,
    r: &ObsEpoch,
    out: &mut DdEpoch,
) -> Result<(), DifferencingError> {
    let src = sc.source();
    d.form(&ReceiverInput::new(b, base_pos()), &ReceiverInput::new(r, rover_pos()), &src, out)
}

#[test]
fn omc_at_truth_is_integer_ambiguity() {
    let sc = Scenario::nine();
    let mut d = Differencer::new(DdConfig { elevation_mask_rad: 10f64.to_radians(), ..DdConfig::gps_l1_l2() }).unwrap();
    let mut out = DdEpoch::default();
    let mut worst = 0.0f64;
    for k in 0..40 {
        let (b, r) = epoch_pair(&sc, k, true, 20);
        form(&mut d, &sc, &b, &r, &mut out).unwrap();
        // 9 satellites, 2 frequencies, phase + code: 4 groups of 8.
        assert_eq!(out.n_common, 9);
        assert_eq!(out.groups.len(), 4);
        assert_eq!(out.len(), 32);
        assert_eq!(out.n_phase(), 16);
        for o in &out.obs {
            let expect = match o.kind {
                DdKind::Phase => o.wavelength_m * truth_dd_cycles(o.pair.sat, o.pair.reference, o.pair.freq),
                DdKind::Code => 0.0,
            };
            let err = o.omc_m() - expect;
            worst = worst.max(err.abs());
            assert!(err.abs() < TIME_QUANTISATION_M, "epoch {k} {} {}: o−c error {err:e} m", o.pair, o.kind);
        }
        // True times: each receiver clock is recovered to < 1 ns (no atmosphere in the simulation).
        let (cb, cr) = clocks(k, 20);
        assert!((out.base_clock_s - cb).abs() < 1e-9, "base clock {} vs {cb}", out.base_clock_s);
        assert!((out.rover_clock_s - cr).abs() < 1e-9);
        assert_eq!(out.time, r.time.add_s(-cr));
        // No slips after the first epoch, even across the 5 ms rover clock jump at epoch 20.
        if k > 0 {
            assert!(out.obs.iter().all(|o| !o.slip), "epoch {k}: unexpected slip");
            assert!(out.reference_changes.is_empty());
        } else {
            assert!(out.obs.iter().all(|o| o.slip), "first epoch: every channel is new");
            assert_eq!(out.reference_changes.len(), 2);
        }
        // The reference is the highest satellite (80° at t_ref).
        let highest = out.sats.iter().max_by(|a, b| a.elevation_rover_rad.total_cmp(&b.elevation_rover_rad)).unwrap();
        assert_eq!(out.reference(FreqId::GPS_L1), Some(highest.sat));
    }
    eprintln!("worst |o−c − λN| = {worst:e} m");
}

/// The receiver clock mismatch does not bias the DDs: with the base clock at +1.2 ms and the rover clock at
/// 0, ±4 ms and +0.9 ms from it (geometry at a common time would cost range-rate × 4 ms ≈ 3 m), the code DD o−c
/// at the truth stays at the time-quantisation level and the phase DD o−c at λN.
#[test]
fn clock_mismatch_does_not_bias() {
    let sc = Scenario::nine();
    let tag = sc.t_ref.add_s(3.0);
    let base_clock = 1.2e-3;
    let b = sc.observe(&RxEpoch { pos: base_pos(), tag, clock_s: base_clock, clock_drift: 0.0 }, false, amb_base);
    for mismatch_s in [0.0, 4e-3, -4e-3, 0.9e-3] {
        let rx = RxEpoch { pos: rover_pos(), tag, clock_s: base_clock + mismatch_s, clock_drift: 0.0 };
        let r = sc.observe(&rx, false, amb_rover);
        let mut d = Differencer::new(DdConfig::default()).unwrap();
        let mut out = DdEpoch::default();
        form(&mut d, &sc, &b, &r, &mut out).unwrap();
        assert_eq!(out.len(), 16);
        for o in &out.obs {
            let expect = match o.kind {
                DdKind::Phase => o.wavelength_m * truth_dd_cycles(o.pair.sat, o.pair.reference, o.pair.freq),
                DdKind::Code => 0.0,
            };
            assert!(
                (o.omc_m() - expect).abs() < TIME_QUANTISATION_M,
                "mismatch {mismatch_s} s, {}: {}",
                o.pair,
                o.omc_m()
            );
        }
        assert!((out.rover_clock_s - out.base_clock_s - mismatch_s).abs() < 1e-9);
    }
}

#[test]
fn design_rows_are_derivatives() {
    let sc = Scenario::nine();
    let src = sc.source();
    let mut d = Differencer::new(DdConfig::default()).unwrap();
    let (b, r) = epoch_pair(&sc, 0, false, usize::MAX);
    let mut out0 = DdEpoch::default();
    d.form(&ReceiverInput::new(&b, base_pos()), &ReceiverInput::new(&r, rover_pos()), &src, &mut out0).unwrap();
    for axis in 0..3 {
        let mut p = rover_pos();
        p[axis] += 1.0;
        let mut d2 = Differencer::new(DdConfig::default()).unwrap();
        let mut out1 = DdEpoch::default();
        d2.form(&ReceiverInput::new(&b, base_pos()), &ReceiverInput::new(&r, p), &src, &mut out1).unwrap();
        for (o0, o1) in out0.obs.iter().zip(&out1.obs) {
            assert_eq!(o0.pair, o1.pair);
            let numeric = o1.computed_m - o0.computed_m;
            // Second-order term of a 1 m step at 2e7 m: < 1/(2·2e7) m per range.
            assert!(
                (numeric - o0.design[axis]).abs() < 1e-6,
                "{} axis {axis}: {numeric} vs {}",
                o0.pair,
                o0.design[axis]
            );
        }
    }
}

#[test]
fn covariance_is_d_q_dt() {
    let sc = Scenario::nine();
    let cfg = DdConfig { elevation_mask_rad: 10f64.to_radians(), ..DdConfig::gps_l1_l2() };
    let w = cfg.weighting;
    let mut d = Differencer::new(cfg).unwrap();
    let mut out = DdEpoch::default();
    let (b, r) = epoch_pair(&sc, 1, true, usize::MAX);
    form(&mut d, &sc, &b, &r, &mut out).unwrap();
    let n = out.len();
    // Hand-built: SD index per (sat, freq, kind) over all satellites; D has +1 at the satellite, −1 at the
    // reference; Q_SD diagonal with σ²(e_rover) + σ²(e_base), σ² = a² + b²/sin²e.
    let sd_keys: Vec<(SatId, FreqId, DdKind)> =
        out.sats.iter().flat_map(|s| [(s.sat, s.freq, DdKind::Phase), (s.sat, s.freq, DdKind::Code)]).collect();
    let m = sd_keys.len();
    let mut q = DMatrix::<f64>::zeros(m, m);
    for (i, &(sat, freq, kind)) in sd_keys.iter().enumerate() {
        let st = out.sats.iter().find(|s| s.sat == sat && s.freq == freq).unwrap();
        let (a, bb) = match kind {
            DdKind::Phase => (w.phase.a_m, w.phase.b_m),
            DdKind::Code => (w.code.a_m, w.code.b_m),
        };
        let var = |e: f64| a * a + bb * bb / e.sin().powi(2);
        q[(i, i)] = var(st.elevation_rover_rad) + var(st.elevation_base_rad);
    }
    let mut dm = DMatrix::<f64>::zeros(n, m);
    for (i, o) in out.obs.iter().enumerate() {
        let col = |s: SatId| sd_keys.iter().position(|k| *k == (s, o.pair.freq, o.kind)).unwrap();
        dm[(i, col(o.pair.sat))] = 1.0;
        dm[(i, col(o.pair.reference))] = -1.0;
    }
    let r_hand = &dm * q * dm.transpose();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (out.cov(i, j), r_hand[(i, j)]);
            assert!((x - y).abs() <= 1e-15 + 1e-12 * y.abs(), "R[{i}][{j}] = {x} vs {y}");
        }
    }
    // Spot values: zenith phase σ² per receiver = 2·(3 mm)²; off-diagonals within a block are the reference's
    // SD variance and zero across blocks.
    let g0 = out.groups[0];
    assert!(out.cov(g0.start, g0.start + 1) > 0.0);
    assert_eq!(out.cov(g0.start, out.groups[1].start), 0.0);
}

#[test]
fn reference_change_keeps_series_continuous() {
    let sc = Scenario::nine();
    let mut d = Differencer::new(DdConfig::gps_l1_l2()).unwrap();
    let mut out = DdEpoch::default();
    let mut prev: Option<DdEpoch> = None;
    let mut changes = 0;
    for k in 0..12 {
        let (b, mut r) = epoch_pair(&sc, k, true, usize::MAX);
        let first_ref = SatId::gps(2); // the 80° satellite
        if (5..8).contains(&k) {
            r.sats.retain(|s| s.sat != first_ref); // the reference is lost at the rover for 3 epochs
        }
        if k == 9 {
            // LLI on the current reference's L1 phase at the rover: it must hand over (reason Slip).
            let cur = d.reference(FreqId::GPS_L1).unwrap();
            let s = r.sats.iter_mut().find(|s| s.sat == cur).unwrap();
            s.signals.iter_mut().find(|(c, _)| *c == ObsCode(*b"L1C")).unwrap().1.lli = Some(1);
        }
        form(&mut d, &sc, &b, &r, &mut out).unwrap();
        if let (Some(p), false) = (&prev, out.reference_changes.is_empty()) {
            for ch in &out.reference_changes {
                changes += 1;
                let old = ch.old.unwrap();
                for kind in [DdKind::Phase, DdKind::Code] {
                    // Previous epoch's series under `old`, re-expressed under `new`, equals this epoch's values
                    // (at the truth every DD o−c is a constant λN or 0: the series is continuous only if the
                    // re-expression is right).
                    let g = p.group(ch.freq, kind).unwrap();
                    assert_eq!(g.reference, old);
                    let mut series: Vec<(SatId, f64)> =
                        p.obs[g.range()].iter().map(|o| (o.pair.sat, o.omc_m())).collect();
                    rereference(&mut series, old, ch.new, ch.freq).unwrap();
                    for (sat, v) in series {
                        if let Some(o) = out.find(PairId { reference: ch.new, sat, freq: ch.freq }, kind) {
                            assert!(
                                (o.omc_m() - v).abs() < TIME_QUANTISATION_M,
                                "{} {kind}: {} vs {v}",
                                o.pair,
                                o.omc_m()
                            );
                            // And the same through the single differences.
                            let via_sd = out.omc_against(ch.new, sat, ch.freq, kind).unwrap();
                            assert!((via_sd - o.omc_m()).abs() < 1e-9);
                        } else {
                            assert_eq!(sat, old, "only the lost old reference may be missing");
                        }
                    }
                }
                let expect = if k == 5 { ReferenceChangeReason::Lost } else { ReferenceChangeReason::Slip };
                if k == 5 || (k == 9 && ch.freq == FreqId::GPS_L1) {
                    assert_eq!(ch.reason, expect, "epoch {k}");
                }
            }
        }
        if k == 5 {
            assert_eq!(out.reference_changes.len(), 2, "L1 and L2 both lose the reference");
            assert!(out.lost.contains(&(SatId::gps(2), FreqId::GPS_L1)));
        }
        if k == 8 {
            // G02 is back: it joins, with a new channel (3 s gap < max_gap: continuity kept), not the reference.
            let st = out.sats.iter().find(|s| s.sat == SatId::gps(2) && s.freq == FreqId::GPS_L1).unwrap();
            assert!(st.joined && !st.is_reference);
            assert!(!st.slipped(), "a 3 s gap with no slip keeps continuity");
        }
        if k == 9 {
            assert_eq!(out.reference_changes.len(), 1, "only L1 slipped");
        }
        prev = Some(out.clone());
    }
    assert_eq!(changes, 3);
}

#[test]
fn slips_are_detected() {
    let sc = Scenario::nine();
    for (dual, lli) in [(true, false), (false, false), (true, true)] {
        let mut d = Differencer::new(if dual { DdConfig::gps_l1_l2() } else { DdConfig::default() }).unwrap();
        let mut out = DdEpoch::default();
        let victim = SatId::gps(12);
        for k in 0..10 {
            let (b, mut r) = epoch_pair(&sc, k, dual, usize::MAX);
            if k >= 6 {
                let s = r.sats.iter_mut().find(|s| s.sat == victim).unwrap();
                let ph = &mut s.signals.iter_mut().find(|(c, _)| *c == ObsCode(*b"L1C")).unwrap().1;
                ph.value += 1.0; // one cycle from epoch 6 on
                if lli && k == 6 {
                    ph.lli = Some(1);
                }
            }
            form(&mut d, &sc, &b, &r, &mut out).unwrap();
            if k == 0 {
                continue;
            }
            for st in &out.sats {
                let f = st.rover_flags;
                if k == 6 && st.sat == victim && (st.freq == FreqId::GPS_L1 || dual) {
                    if lli && st.freq == FreqId::GPS_L1 {
                        assert!(f.contains(SlipFlags::LLI), "{f}");
                    }
                    if dual {
                        assert!(f.contains(SlipFlags::GEOMETRY_FREE), "dual {dual} {}: {f}", st.freq);
                    }
                    if st.freq == FreqId::GPS_L1 {
                        assert!(f.contains(SlipFlags::DOPPLER), "{f}");
                    }
                    assert!(!f.contains(SlipFlags::PHASE_MINUS_CODE), "0.19 m is below the code test");
                } else {
                    assert!(f.is_empty() && st.base_flags.is_empty(), "epoch {k} {} {}: {f}", st.sat, st.freq);
                }
            }
            let slipped: Vec<_> = out.obs.iter().filter(|o| o.slip).map(|o| (o.pair.sat, o.pair.freq)).collect();
            if k == 6 {
                assert!(slipped.contains(&(victim, FreqId::GPS_L1)));
            } else {
                assert!(slipped.is_empty(), "epoch {k}: {slipped:?}");
            }
            // After the slip, the DD o−c of the victim on L1 is λ(N + 1): the filter re-estimates it.
            if k >= 6 {
                let o = out
                    .obs
                    .iter()
                    .find(|o| o.pair.sat == victim && o.kind == DdKind::Phase && o.pair.freq == FreqId::GPS_L1)
                    .unwrap();
                let n = truth_dd_cycles(victim, o.pair.reference, FreqId::GPS_L1) + 1.0;
                assert!((o.omc_cycles() - n).abs() < 1e-5);
            }
        }
    }
}

#[test]
fn mask_rising_setting_and_errors() {
    let sc = Scenario::nine();
    // A 20° mask drops the 18° satellite.
    let mut d = Differencer::new(DdConfig { elevation_mask_rad: 20f64.to_radians(), ..Default::default() }).unwrap();
    let mut out = DdEpoch::default();
    let (b, r) = epoch_pair(&sc, 0, false, usize::MAX);
    form(&mut d, &sc, &b, &r, &mut out).unwrap();
    assert_eq!(out.n_common, 8);
    assert!(out.sats.iter().all(|s| s.elevation_rover_rad >= 20f64.to_radians()));
    // A satellite seen only at the base is not common; it does not appear.
    let (b, mut r) = epoch_pair(&sc, 1, false, usize::MAX);
    r.sats.retain(|s| s.sat != SatId::gps(5));
    form(&mut d, &sc, &b, &r, &mut out).unwrap();
    assert_eq!(out.n_common, 7);
    assert_eq!(out.lost, vec![(SatId::gps(5), FreqId::GPS_L1)]);
    // Back: joined.
    let (b, r) = epoch_pair(&sc, 2, false, usize::MAX);
    form(&mut d, &sc, &b, &r, &mut out).unwrap();
    assert!(out.sats.iter().find(|s| s.sat == SatId::gps(5)).unwrap().joined);

    // Errors name the epochs.
    let (b, r) = epoch_pair(&sc, 3, false, usize::MAX);
    let (b_far, _) = epoch_pair(&sc, 4, false, usize::MAX);
    let e = form(&mut d, &sc, &b_far, &r, &mut out).unwrap_err();
    assert!(matches!(e, DifferencingError::EpochsTooFarApart { .. }), "{e}");
    assert!(e.to_string().contains("2010/03/18 05:00:03.000") && e.to_string().contains("05:00:04.000"), "{e}");
    let mut few = r.clone();
    few.sats.truncate(3);
    let e = form(&mut d, &sc, &b, &few, &mut out).unwrap_err();
    assert_eq!(e, DifferencingError::TooFewSatellites { rover: r.time, found: 3, needed: 4 });
    let mut none = r.clone();
    none.sats.clear();
    assert!(matches!(form(&mut d, &sc, &b, &none, &mut out), Err(DifferencingError::NoCommonSatellites { .. })));
    let src = sc.source();
    let e = d
        .form(&ReceiverInput::new(&b, base_pos()), &ReceiverInput::new(&r, nalgebra::Vector3::zeros()), &src, &mut out)
        .unwrap_err();
    assert!(matches!(e, DifferencingError::InvalidPosition { receiver: "rover", .. }));
    // Wavelengths in the output.
    form(&mut d, &sc, &b, &r, &mut out).unwrap();
    assert!(out.obs.iter().all(|o| o.wavelength_m == GPS_L1_WAVELENGTH_M));
    let _ = GPS_L2_WAVELENGTH_M;
}

/// Optional C/N0 weighting adds c²·10^((C/N0_ref − C/N0)/10) per receiver (the synthetic S1C is 45 dB-Hz).
#[test]
fn snr_weighting_adds_its_term() {
    let sc = Scenario::nine();
    let (b, r) = epoch_pair(&sc, 0, false, usize::MAX);
    let mut plain = DdEpoch::default();
    form(&mut Differencer::new(DdConfig::default()).unwrap(), &sc, &b, &r, &mut plain).unwrap();
    let snr = SnrWeighting { cn0_ref_dbhz: 35.0, phase_c_m: 0.004, code_c_m: 0.4 };
    let mut cfg = DdConfig::default();
    cfg.weighting.snr = Some(snr);
    let mut weighted = DdEpoch::default();
    form(&mut Differencer::new(cfg).unwrap(), &sc, &b, &r, &mut weighted).unwrap();
    let factor = 10f64.powf((35.0 - 45.0) / 10.0); // 0.1
    for (p, w) in plain.sds.iter().zip(&weighted.sds) {
        let c = if p.kind == DdKind::Phase { snr.phase_c_m } else { snr.code_c_m };
        let added = w.variance_m2 - p.variance_m2;
        assert!((added - 2.0 * c * c * factor).abs() < 1e-15, "{:?}: added {added}", p.kind);
    }
}
