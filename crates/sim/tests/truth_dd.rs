//! The simulated observations against the truth: with no noise the double differences of phase at the
//! truth positions are the truth integer ambiguities to 1e-6 cycles; with noise the errors have the
//! configured σ(e).

mod common;
use common::{model_range, reference, scenario};
use rtkwave_core::constants::GPS_L1_WAVELENGTH_M;
use rtkwave_core::ObsCode;
use rtkwave_sim::constellation::NominalConstellation;
use rtkwave_sim::scenario::{GeometryConfig, NoiseConfig};
use rtkwave_sim::{simulate, Band, BroadcastOrbits, Receiver, SatelliteSource, Scenario};

const C1C: ObsCode = ObsCode(*b"C1C");
const L1C: ObsCode = ObsCode(*b"L1C");

fn source(s: &Scenario) -> BroadcastOrbits {
    let GeometryConfig::Nominal { semi_major_axis_m, inclination_deg, ephemeris_spacing_s } = s.geometry else {
        panic!("nominal geometry expected")
    };
    let c = NominalConstellation { semi_major_axis_m, inclination_rad: inclination_deg.to_radians() };
    let start = s.start_time().unwrap();
    BroadcastOrbits::new(c.ephemerides(start, start.add_s(s.duration_s), ephemeris_spacing_s))
}

#[test]
fn noiseless_double_differences_are_the_integers() {
    // The paper's trajectory (S0: moving rover), clocks and atmosphere on, no noise, no multipath.
    let mut s = scenario("s0.toml");
    s.noise = NoiseConfig::zero();
    let sim = simulate(&s, 7).unwrap();
    let src = source(&s);
    let (mut n_dd, mut worst_phase, mut worst_code) = (0usize, 0f64, 0f64);
    for (k, t) in sim.truth.iter().enumerate() {
        let Some(reference) = reference(&sim, k) else { continue };
        let sd = |sat, code: ObsCode| {
            let v = |r: Receiver| sim.obs(r)[k].sat(sat).unwrap().get(code).unwrap().value;
            v(Receiver::Rover) - v(Receiver::Base)
        };
        let sd_model =
            |sat| model_range(&src, &sim, t, Receiver::Rover, sat) - model_range(&src, &sim, t, Receiver::Base, sat);
        for so in &sim.rover_obs[k].sats {
            let sat = so.sat;
            if sat == reference || sim.base_obs[k].sat(sat).is_none() {
                continue;
            }
            let dd_phase = sd(sat, L1C) - sd(reference, L1C);
            let dd_model = (sd_model(sat) - sd_model(reference)) / GPS_L1_WAVELENGTH_M;
            let dd_n = sim.dd_ambiguity(reference, sat, Band::L1, t.time).unwrap();
            assert_eq!(dd_n.fract(), 0.0);
            worst_phase = worst_phase.max((dd_phase - dd_model - dd_n).abs());
            let dd_code = sd(sat, C1C) - sd(reference, C1C);
            let code_err = dd_code - (sd_model(sat) - sd_model(reference));
            assert!(code_err.is_finite());
            worst_code = worst_code.max(code_err.abs());
            n_dd += 1;
        }
    }
    eprintln!("{n_dd} DD: worst phase {worst_phase:e} cycles, worst code {worst_code:e} m");
    assert!(n_dd > 6000, "{n_dd} double differences");
    assert!(worst_phase < 1e-6, "DD phase − DD range/λ − DD N: worst {worst_phase} cycles");
    assert!(worst_code < 1e-6, "DD code − DD range: worst {worst_code} m");
    // The DD ambiguities are the difference of U[−1e6, 1e6] integers: not all small.
    assert!(sim.ambiguities.iter().any(|a| a.cycles.abs() > 1e5));
}

#[test]
fn noise_has_the_configured_sigma() {
    // Between-receiver single differences remove everything common; what remains is ε_rover − ε_base with
    // variance σ²(e_rover) + σ²(e_base), σ(e) = √(a² + b²/sin²e). Normalised, the variance must be 1.
    let s = scenario("s0.toml");
    let sim = simulate(&s, 11).unwrap();
    let src = source(&s);
    let n = s.noise;
    let site = sim.base_ecef_m;
    let mut z_code = Vec::new();
    let mut z_phase = Vec::new();
    for (k, t) in sim.truth.iter().enumerate() {
        for so in &sim.rover_obs[k].sats {
            let sat = so.sat;
            let Some(bo) = sim.base_obs[k].sat(sat) else { continue };
            let sd_model =
                model_range(&src, &sim, t, Receiver::Rover, sat) - model_range(&src, &sim, t, Receiver::Base, sat);
            let st = src.state(sat, t.time).unwrap();
            let (_, el) = rtkwave_core::coords::azimuth_elevation(&site, &st.pos_m);
            let sig = |a: f64, b: f64| (2.0 * (a * a + b * b / el.sin().powi(2))).sqrt();
            let code = so.get(C1C).unwrap().value - bo.get(C1C).unwrap().value - sd_model;
            let n_sd = sim.ambiguity(Receiver::Rover, sat, Band::L1, t.time).unwrap()
                - sim.ambiguity(Receiver::Base, sat, Band::L1, t.time).unwrap();
            let phase =
                (so.get(L1C).unwrap().value - bo.get(L1C).unwrap().value - n_sd) * GPS_L1_WAVELENGTH_M - sd_model;
            z_code.push(code / sig(n.code_a_m, n.code_b_m));
            z_phase.push(phase / sig(n.phase_a_m, n.phase_b_m));
        }
    }
    for (name, z) in [("code", &z_code), ("phase", &z_phase)] {
        let m = z.len() as f64;
        let mean = z.iter().sum::<f64>() / m;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0);
        // 5-sigma bounds: mean 1/√m, variance √(2/m) (the elevation of a satellite barely changes between
        // the receivers; its error is below 1e-5 relative).
        eprintln!("{name}: {m} single differences, normalised mean {mean:.4}, variance {var:.4}");
        assert!(mean.abs() < 5.0 / m.sqrt(), "{name}: mean {mean} over {m}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / m).sqrt(), "{name}: normalised variance {var} over {m}");
    }
}
