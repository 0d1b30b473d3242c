//! Multipath in the simulated observations against the image-antenna model (METHOD-NOTES §6.4).

mod common;
use common::scenario;
use rtkwave_core::constants::GPS_L1_WAVELENGTH_M;
use rtkwave_core::ObsCode;
use rtkwave_sim::scenario::NoiseConfig;
use rtkwave_sim::{simulate, Band, Receiver};
use std::f64::consts::TAU;

#[test]
fn carrier_and_code_multipath_match_the_model() {
    let mut s = scenario("s1.toml");
    let alpha = s.multipath.unwrap().alpha;
    assert_eq!(alpha, 0.3);
    s.noise = NoiseConfig::zero();
    let with = simulate(&s, 3).unwrap();
    s.multipath = None;
    let without = simulate(&s, 3).unwrap();
    // Same seed, same ambiguities and clocks: the difference of the rover's observations is the multipath.
    let (mut n, mut max_phase, mut sq_phase) = (0usize, 0f64, 0f64);
    for m in with.multipath.iter().filter(|m| m.band == Band::L1) {
        let k = ((m.time.diff_s(with.truth[0].time)) / s.interval_s).round() as usize;
        let get = |sim: &rtkwave_sim::Simulation, code: &str| {
            sim.obs(Receiver::Rover)[k].sat(m.sat).unwrap().get(ObsCode::new(code).unwrap()).unwrap().value
        };
        let dphi = (get(&with, "L1C") - get(&without, "L1C")) * GPS_L1_WAVELENGTH_M;
        let dcode = get(&with, "C1C") - get(&without, "C1C");
        assert!((dphi - m.phase_m).abs() < 1e-7, "{} {}: {dphi} vs {}", m.sat, m.time, m.phase_m);
        assert!((dcode - m.code_m).abs() < 1e-7);
        // Short-delay bound of the DLL error: |τ| ≤ αδ/(1 − α).
        assert!(m.code_m.abs() <= alpha * m.path_delay_m / (1.0 - alpha) + 1e-12);
        // Plate 2 m away (2.3 m after the 3 m move): δ = 2d cos e |cos Δaz| < 2·2.3 m.
        assert!(m.path_delay_m > 0.0 && m.path_delay_m < 4.6, "δ = {}", m.path_delay_m);
        n += 1;
        max_phase = max_phase.max(m.phase_m.abs());
        sq_phase += m.phase_m * m.phase_m;
    }
    assert!(n > 1000, "{n} multipath samples");
    // Base clean: identical base files.
    assert_eq!(with.base_obs, without.base_obs);
    // Maximum carrier error λ·asin(α)/2π = 9.228 mm for α = 0.3 (§6.4: 9.2 mm), reached as θ sweeps.
    let bound = GPS_L1_WAVELENGTH_M * alpha.asin() / TAU;
    assert!((bound - 9.228e-3).abs() < 1e-6);
    assert!(max_phase <= bound + 1e-12 && max_phase > 0.99 * bound, "max {max_phase} bound {bound}");
    // RMS against the uniform-θ value λ/2π·√(Li₂(α²)/2) = 6.50 mm (§6.5: "≈ 6.4 mm"); θ sweeps several
    // cycles in 1000 s but not uniformly, so within 25 %.
    let li2: f64 = (1..40).map(|k| alpha.powi(2 * k) / (k * k) as f64).sum();
    let uniform = GPS_L1_WAVELENGTH_M / TAU * (li2 / 2.0).sqrt();
    let rms = (sq_phase / n as f64).sqrt();
    eprintln!("{n} samples: max carrier {max_phase:.6} m (bound {bound:.6}), RMS {rms:.6} m (uniform θ {uniform:.6})");
    assert!((uniform - 6.50e-3).abs() < 0.01e-3);
    assert!((rms / uniform - 1.0).abs() < 0.25, "RMS {rms} vs uniform-θ {uniform}");
}

#[test]
fn static_multipath_is_low_frequency() {
    // S1's parked rover (epochs 0-399 and 410-999): the carrier multipath of each satellite changes slowly
    // (periods of minutes, §6.4: 100 % of the power at periods > 8 s). One-second changes are small against
    // the amplitude: RMS of first differences < 10 % of the RMS (a sinusoid of period T gives 2π/T·√... ≈
    // 0.02 for T = 5 min).
    let mut s = scenario("s1.toml");
    s.noise = NoiseConfig::zero();
    let sim = simulate(&s, 1).unwrap();
    let mut by_sat: std::collections::BTreeMap<_, Vec<(f64, f64)>> = Default::default();
    for m in sim.multipath.iter().filter(|m| m.band == Band::L1) {
        let t = m.time.diff_s(sim.truth[0].time);
        if !(399.5..410.5).contains(&t) {
            by_sat.entry(m.sat).or_default().push((t, m.phase_m));
        }
    }
    for (sat, v) in by_sat {
        let (mut d2, mut x2, mut nd) = (0.0, 0.0, 0);
        for w in v.windows(2) {
            if (w[1].0 - w[0].0 - 1.0).abs() < 1e-9 {
                d2 += (w[1].1 - w[0].1).powi(2);
                nd += 1;
            }
        }
        for x in &v {
            x2 += x.1 * x.1;
        }
        let ratio = (d2 / nd as f64).sqrt() / (x2 / v.len() as f64).sqrt();
        assert!(ratio < 0.1, "{sat}: first-difference RMS / RMS = {ratio}");
        eprintln!("{sat}: {} parked samples, first-difference RMS / RMS = {ratio:.4}", v.len());
    }
}
