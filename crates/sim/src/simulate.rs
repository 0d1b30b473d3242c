//! The epoch loop: geometry, errors and observables of both receivers.
//!
//! Observation model per receiver r, satellite s and band b at time tag T (receiver time; the true
//! reception time is t = T − dt_r):
//!
//! - P = ρ + c(dt_r − dt_s,b) + I_b + T_trop + MP_code + ε_P (+ outlier)
//! - Φ [cycles] = (ρ + c(dt_r − dt_s,b) − I_b + T_trop + MP_phase + ε_Φ)/λ_b + N
//! - D [Hz] = −(ρ̇ + c(ḋt_r − ḋt_s))/λ_b + ε_D
//! - S [dB-Hz] = C/N0(e) + 10 log10|1 + α e^{iθ}|², rounded to 0.25 dB-Hz
//!
//! with ρ the light-time range with Sagnac ([`crate::geometry`]), dt_s,b = dt_sv − k_b T_GD
//! (IS-GPS-200 §20.3.3.3.3.2), I and T_trop computed at the base's elevation and applied to both receivers
//! (short baseline), MP from the plate ([`crate::multipath`], rover only), ε white with
//! σ(e) = √(a² + b²/sin²e), N ~ U[−N_max, N_max] integers. The receiver clock offset is
//! dt_r(t_k) = bias + drift·t_k + Σ w_j, w_j ~ N(0, q²Δt) (a random walk), its rate in the Doppler = drift.

use crate::constellation::NominalConstellation;
use crate::geometry::{solve_light_time, BroadcastOrbits, LightTime, SatelliteSource};
use crate::multipath::{carrier_error_m, cn0_change_db, dll_error_chips, relative_phase_rad, Plate};
use crate::rng::{Rng, Stream};
use crate::scenario::{Band, GeometryConfig, Receiver, Scenario};
use crate::signals::{ssi_from_cn0, Signal};
use crate::trajectory::Trajectory;
use crate::truth::{AmbiguityArc, EventKind, MultipathSample, SimEvent, TruthEpoch};
use crate::SimError;
use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::coords::{ecef_to_enu_rotation, ecef_vector_to_enu};
use rtkwave_core::{Ecef, EpochFlag, Geodetic, GpsEphemeris, GpsTime, ObsEpoch, ObsValue, SatId, SatObs};
use std::path::PathBuf;

/// Where the simulation's orbits came from, for the output.
#[derive(Debug, Clone, PartialEq)]
pub enum NavSource {
    /// Generated ephemerides (nominal constellation), to be written as a RINEX navigation file.
    Generated(Vec<GpsEphemeris>),
    /// A real navigation file, referenced (not copied).
    File(PathBuf),
}

/// A finished simulation, in memory.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The scenario simulated.
    pub scenario: Scenario,
    /// The seed.
    pub seed: u64,
    /// Base antenna ECEF, m.
    pub base_ecef_m: Ecef,
    /// Base antenna geodetic position.
    pub base_geodetic: Geodetic,
    /// The orbits' source.
    pub nav: NavSource,
    /// Truth per epoch.
    pub truth: Vec<TruthEpoch>,
    /// Base observation epochs (one per epoch, possibly with no satellite).
    pub base_obs: Vec<ObsEpoch>,
    /// Rover observation epochs.
    pub rover_obs: Vec<ObsEpoch>,
    /// Undifferenced ambiguity arcs, sorted by receiver, satellite, band, start.
    pub ambiguities: Vec<AmbiguityArc>,
    /// Injected events in time order.
    pub events: Vec<SimEvent>,
    /// Rover multipath where a reflection exists.
    pub multipath: Vec<MultipathSample>,
}

impl Simulation {
    /// The undifferenced ambiguity of `receiver`, `sat`, `band` at epoch `t`, cycles, if observed.
    pub fn ambiguity(&self, receiver: Receiver, sat: SatId, band: Band, t: GpsTime) -> Option<f64> {
        self.ambiguities
            .iter()
            .find(|a| a.receiver == receiver && a.sat == sat && a.band == band && a.start <= t && t <= a.end)
            .map(|a| a.cycles)
    }

    /// The truth double-difference ambiguity (rover − base) of (`sat` − `reference`) at `t`, cycles.
    pub fn dd_ambiguity(&self, reference: SatId, sat: SatId, band: Band, t: GpsTime) -> Option<f64> {
        let n = |r, s| self.ambiguity(r, s, band, t);
        Some(
            (n(Receiver::Rover, sat)? - n(Receiver::Base, sat)?)
                - (n(Receiver::Rover, reference)? - n(Receiver::Base, reference)?),
        )
    }

    /// The observation epochs of one receiver.
    pub fn obs(&self, receiver: Receiver) -> &[ObsEpoch] {
        match receiver {
            Receiver::Base => &self.base_obs,
            Receiver::Rover => &self.rover_obs,
        }
    }
}

/// Simulates `scenario` with `seed`. Nominal geometry needs no external data; broadcast geometry reads the
/// scenario's navigation file.
pub fn simulate(scenario: &Scenario, seed: u64) -> Result<Simulation, SimError> {
    scenario.validate()?;
    let start = scenario.start_time()?;
    let end = start.add_s(scenario.duration_s);
    match &scenario.geometry {
        GeometryConfig::Nominal { semi_major_axis_m, inclination_deg, ephemeris_spacing_s } => {
            let c = NominalConstellation {
                semi_major_axis_m: *semi_major_axis_m,
                inclination_rad: inclination_deg.to_radians(),
            };
            let ephs = c.ephemerides(start, end, *ephemeris_spacing_s);
            let source = BroadcastOrbits::new(ephs.clone());
            simulate_with(scenario, seed, &source, NavSource::Generated(ephs))
        }
        GeometryConfig::Broadcast { nav } => {
            let ephs = crate::navfile::read_gps_ephemerides(nav)?;
            let source = BroadcastOrbits::new(ephs);
            simulate_with(scenario, seed, &source, NavSource::File(nav.clone()))
        }
    }
}

/// Per (receiver, satellite, band) phase-lock bookkeeping.
#[derive(Debug, Clone, Copy, Default)]
struct Lock {
    active: bool,
    cycles: f64,
    start_k: usize,
    last_k: usize,
    next_slip: usize,
}

/// A scheduled slip.
#[derive(Debug, Clone, Copy)]
struct Slip {
    t_s: f64,
    cycles: f64,
    lli: bool,
}

/// A scheduled code outlier.
#[derive(Debug, Clone, Copy)]
struct Outlier {
    k: usize,
    receiver: Receiver,
    pick: u64,
    error_m: f64,
}

/// Single-layer ionospheric mapping (shell at 350 km), 1/cos z'.
fn iono_mapping(el_rad: f64) -> f64 {
    let re = 6_371_000.0;
    let x = re / (re + 350_000.0) * el_rad.cos();
    1.0 / (1.0 - x * x).sqrt()
}

/// Elevation-dependent σ = √(a² + b²/sin²e).
fn sigma(a: f64, b: f64, el_rad: f64) -> f64 {
    let s = el_rad.sin().max(0.01);
    (a * a + b * b / (s * s)).sqrt()
}

/// Simulates with an explicit satellite source (`nav` only labels the output).
pub fn simulate_with(
    scenario: &Scenario,
    seed: u64,
    source: &dyn SatelliteSource,
    nav: NavSource,
) -> Result<Simulation, SimError> {
    scenario.validate()?;
    let start = scenario.start_time()?;
    let n_epochs = scenario.epoch_count();
    let interval_ns = (scenario.interval_s * 1e9).round() as i64;
    let dt = scenario.interval_s;
    let mask_rad = scenario.elevation_mask_deg.to_radians();
    let base_geo = Geodetic::from_degrees(scenario.base.lat_deg, scenario.base.lon_deg, scenario.base.height_m);
    let base_ecef = base_geo.to_ecef();
    let rot_base = ecef_to_enu_rotation(&base_geo);
    let traj = Trajectory::new(&scenario.rover);
    let signals: Vec<Signal> = scenario.bands.iter().map(|&b| Signal::of(b)).collect();
    let nb = signals.len();
    let sats = source.satellites();
    let ns = sats.len();
    let plate = scenario.multipath.as_ref().map(|m| (m, Plate::new(&m.plate)));
    let noise = scenario.noise;
    let epoch_time = |k: usize| GpsTime::from_nanos(start.nanos() + k as i64 * interval_ns);

    // Random streams.
    let mut rng_clock = [Rng::stream(seed, Stream::BaseClock), Rng::stream(seed, Stream::RoverClock)];
    let mut rng_noise = [Rng::stream(seed, Stream::BaseNoise), Rng::stream(seed, Stream::RoverNoise)];
    let mut rng_amb = Rng::stream(seed, Stream::Ambiguities);
    let clock_cfg = [scenario.base.clock, scenario.rover.clock];
    let mut clock_walk = [0.0f64; 2];

    // Slip schedules per (receiver, sat, band), drawn in a fixed order.
    let key = |r: usize, i: usize, b: usize| (r * ns + i) * nb + b;
    let mut slips: Vec<Vec<Slip>> = vec![Vec::new(); 2 * ns * nb];
    if let Some(cfg) = &scenario.cycle_slips {
        let mut rng = Rng::stream(seed, Stream::Slips);
        let rate_per_s = cfg.rate_per_hour / 3600.0;
        for (r, receiver) in [Receiver::Base, Receiver::Rover].into_iter().enumerate() {
            if !cfg.receivers.contains(&receiver) || rate_per_s <= 0.0 {
                continue;
            }
            for i in 0..ns {
                for b in 0..nb {
                    let mut t = 0.0;
                    loop {
                        t += rng.exponential(rate_per_s);
                        if t >= scenario.duration_s {
                            break;
                        }
                        let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
                        let half = rng.uniform() < cfg.half_cycle_fraction;
                        let size = cfg.sizes_cycles[rng.integer(0, cfg.sizes_cycles.len() as i64 - 1) as usize];
                        let lli = rng.uniform() < cfg.lli_fraction;
                        let cycles = if half { 0.5 * sign } else { size as f64 * sign };
                        slips[key(r, i, b)].push(Slip { t_s: t, cycles, lli });
                    }
                }
            }
        }
    }

    // Code-outlier schedule.
    let mut outliers: Vec<Outlier> = Vec::new();
    if let Some(cfg) = &scenario.code_outliers {
        let mut rng = Rng::stream(seed, Stream::Outliers);
        for _ in 0..cfg.count {
            let k = rng.integer(0, n_epochs as i64 - 1) as usize;
            let receiver = cfg.receivers[rng.integer(0, cfg.receivers.len() as i64 - 1) as usize];
            let pick = rng.next_u64();
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            let error_m = sign * rng.uniform_range(cfg.min_m, cfg.max_m);
            outliers.push(Outlier { k, receiver, pick, error_m });
        }
        outliers.sort_by_key(|o| o.k);
    }
    let mut next_outlier = 0usize;

    let mut ref_changes: Vec<_> = scenario.reference_changes.clone();
    ref_changes.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    let mut next_ref_change = 0usize;
    let mut mask_until: Vec<Option<GpsTime>> = vec![None; ns];

    let mut locks = vec![Lock::default(); 2 * ns * nb];
    let mut truth = Vec::with_capacity(n_epochs);
    let mut obs: [Vec<ObsEpoch>; 2] = [Vec::with_capacity(n_epochs), Vec::with_capacity(n_epochs)];
    let mut arcs: Vec<AmbiguityArc> = Vec::new();
    let mut events: Vec<SimEvent> = Vec::new();
    let mut mp_samples: Vec<MultipathSample> = Vec::new();
    let mut geo: Vec<[Option<LightTime>; 2]> = vec![[None, None]; ns];
    let mut tgd = vec![0.0f64; ns];
    let receivers = [Receiver::Base, Receiver::Rover];

    for k in 0..n_epochs {
        let t_s = k as f64 * dt;
        let tag = epoch_time(k);
        // Receiver clocks.
        let mut clock = [0.0f64; 2];
        for r in 0..2 {
            if k > 0 {
                clock_walk[r] += clock_cfg[r].random_walk_s_per_sqrt_s * dt.sqrt() * rng_clock[r].normal();
            }
            clock[r] = clock_cfg[r].bias_s + clock_cfg[r].drift_s_per_s * t_s + clock_walk[r];
        }
        // Rover position at its true reception instant.
        let (enu, vel_enu) = traj.enu(t_s - clock[1]);
        let rover_ecef = base_ecef + rot_base.transpose() * enu;
        let rover_vel = rot_base.transpose() * vel_enu;
        let rover_geo = Geodetic::from_ecef(&rover_ecef);
        let rot_rover = ecef_to_enu_rotation(&rover_geo);
        let pos = [base_ecef, rover_ecef];
        let vel = [Ecef::zeros(), rover_vel];
        let rot = [rot_base, rot_rover];

        // Geometry of every satellite at both receivers.
        for (i, &sat) in sats.iter().enumerate() {
            for r in 0..2 {
                geo[i][r] = match solve_light_time(source, sat, tag, -clock[r], &pos[r], &vel[r]) {
                    Ok(g) => Some(g),
                    Err(SimError::NoEphemeris { .. }) => None,
                    Err(e) => return Err(e),
                };
            }
            tgd[i] = match &geo[i][0] {
                Some(g) => source.group_delay_s(sat, tag.add_s(-g.flight_time_s)).unwrap_or(0.0),
                None => 0.0,
            };
        }
        let elevation = |i: usize, r: usize| -> Option<f64> {
            geo[i][r].as_ref().map(|g| (rot[r] * g.unit_los).z.clamp(-1.0, 1.0).asin())
        };

        // Forced reference-satellite change: mask the highest satellite at the base.
        while next_ref_change < ref_changes.len() && ref_changes[next_ref_change].at_s <= t_s + 1e-9 {
            let rc = ref_changes[next_ref_change];
            next_ref_change += 1;
            let highest = (0..ns)
                .filter(|&i| match mask_until[i] {
                    Some(u) => u <= tag,
                    None => true,
                })
                .filter_map(|i| elevation(i, 0).map(|e| (i, e)))
                .filter(|&(_, e)| e >= mask_rad)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, _)) = highest {
                let until = tag.add_s(rc.duration_s);
                mask_until[i] = Some(until);
                events.push(SimEvent {
                    time: tag,
                    receiver: None,
                    sat: sats[i],
                    band: None,
                    kind: EventKind::Masked { until },
                });
            }
        }

        let mut counts = [0usize; 2];
        for r in 0..2 {
            let receiver = receivers[r];
            let mut sat_obs: Vec<SatObs> = Vec::with_capacity(12);
            for (i, &sat) in sats.iter().enumerate() {
                let Some(g) = geo[i][r] else { continue };
                let Some(el) = elevation(i, r) else { continue };
                if el < mask_rad || mask_until[i].is_some_and(|u| tag < u) {
                    continue;
                }
                // Direction in the base's ENU frame (the plate's frame).
                let s_enu = ecef_vector_to_enu(&g.unit_los, &base_geo);
                let reflection = match (&plate, receiver) {
                    (Some((cfg, p)), Receiver::Rover) => {
                        if cfg.obstructs && p.blocks(&enu, &s_enu) {
                            continue;
                        }
                        p.reflect(&enu, &s_enu).map(|refl| (*cfg, refl))
                    }
                    _ => None,
                };
                // Atmosphere at the base's elevation (equal at both receivers).
                let el_atm = elevation(i, 0).unwrap_or(el);
                let iono_l1 = scenario.atmosphere.iono_zenith_l1_m * iono_mapping(el_atm);
                let tropo = scenario.atmosphere.tropo_zenith_m / el_atm.max(3f64.to_radians()).sin();
                let cn0_clean = noise.cn0_horizon_dbhz + (noise.cn0_zenith_dbhz - noise.cn0_horizon_dbhz) * el.sin();
                // C/N0 is reported at 0.25 dB-Hz resolution, as geodetic receivers do.
                let quantise_cn0 = |x: f64| (x * 4.0).round() / 4.0;
                let mut signals_out = Vec::with_capacity(4 * nb);
                for (b, sig) in signals.iter().enumerate() {
                    let (mut mp_code, mut mp_phase, mut cn0) = (0.0, 0.0, cn0_clean);
                    if let Some((cfg, refl)) = &reflection {
                        let theta = relative_phase_rad(
                            refl.path_delay_m,
                            sig.wavelength_m,
                            cfg.reflection_phase_deg.to_radians(),
                        );
                        mp_phase = carrier_error_m(cfg.alpha, theta, sig.wavelength_m);
                        mp_code = dll_error_chips(
                            cfg.alpha,
                            theta,
                            refl.path_delay_m / sig.chip_m,
                            cfg.correlator_spacing_chips,
                        ) * sig.chip_m;
                        cn0 += cn0_change_db(cfg.alpha, theta);
                        mp_samples.push(MultipathSample {
                            time: tag,
                            sat,
                            band: sig.band,
                            elevation_rad: el,
                            path_delay_m: refl.path_delay_m,
                            code_m: mp_code,
                            phase_m: mp_phase,
                        });
                    }
                    // Lock bookkeeping, ambiguity and slips.
                    let lk = &mut locks[key(r, i, b)];
                    let mut lli = 0u8;
                    if !lk.active || lk.last_k + 1 != k {
                        if lk.active {
                            arcs.push(AmbiguityArc {
                                receiver,
                                sat,
                                band: sig.band,
                                start: epoch_time(lk.start_k),
                                end: epoch_time(lk.last_k),
                                cycles: lk.cycles,
                            });
                            events.push(SimEvent {
                                time: tag,
                                receiver: Some(receiver),
                                sat,
                                band: Some(sig.band),
                                kind: EventKind::Reacquired,
                            });
                        }
                        let max = scenario.ambiguities.max_abs_cycles;
                        lk.cycles = rng_amb.integer(-max, max) as f64;
                        lk.start_k = k;
                        if k > 0 {
                            lli |= 1;
                        }
                        // Slips scheduled while the satellite was not tracked are lost in the new lock.
                        let sl = &slips[key(r, i, b)];
                        while lk.next_slip < sl.len() && sl[lk.next_slip].t_s <= t_s + 1e-9 {
                            lk.next_slip += 1;
                        }
                        lk.active = true;
                    } else {
                        let sl = &slips[key(r, i, b)];
                        while lk.next_slip < sl.len() && sl[lk.next_slip].t_s <= t_s + 1e-9 {
                            let s = sl[lk.next_slip];
                            lk.next_slip += 1;
                            if lk.start_k < k {
                                arcs.push(AmbiguityArc {
                                    receiver,
                                    sat,
                                    band: sig.band,
                                    start: epoch_time(lk.start_k),
                                    end: epoch_time(k - 1),
                                    cycles: lk.cycles,
                                });
                                lk.start_k = k;
                            }
                            lk.cycles += s.cycles;
                            if s.lli {
                                lli |= 1;
                                if s.cycles.fract() != 0.0 {
                                    lli |= 2;
                                }
                            }
                            events.push(SimEvent {
                                time: tag,
                                receiver: Some(receiver),
                                sat,
                                band: Some(sig.band),
                                kind: EventKind::CycleSlip { cycles: s.cycles, lli: s.lli },
                            });
                        }
                    }
                    lk.last_k = k;
                    let ambiguity = lk.cycles;

                    // Noise (fixed draw order: code, phase, Doppler).
                    let rng = &mut rng_noise[r];
                    let e_code = sigma(noise.code_a_m, noise.code_b_m, el) * rng.normal();
                    let e_phase = sigma(noise.phase_a_m, noise.phase_b_m, el) * rng.normal();
                    let e_dopp = noise.doppler_sigma_hz * rng.normal();

                    let sat_clock = g.sat_clock_s - sig.tgd_factor * tgd[i];
                    let clock_term = SPEED_OF_LIGHT_M_S * (clock[r] - sat_clock);
                    let iono = iono_l1 * sig.iono_factor;
                    let code = g.range_m + clock_term + iono + tropo + mp_code + e_code;
                    let phase =
                        (g.range_m + clock_term - iono + tropo + mp_phase + e_phase) / sig.wavelength_m + ambiguity;
                    let doppler = -(g.range_rate_m_s
                        + SPEED_OF_LIGHT_M_S * (clock_cfg[r].drift_s_per_s - g.sat_clock_drift))
                        / sig.wavelength_m
                        + e_dopp;
                    let cn0 = quantise_cn0(cn0);
                    let ssi = Some(ssi_from_cn0(cn0));
                    let v = |value: f64, lli: Option<u8>| ObsValue { value, lli, snr: ssi };
                    signals_out.push((sig.code, v(code, None)));
                    signals_out.push((sig.phase, v(phase, (lli != 0).then_some(lli))));
                    signals_out.push((sig.doppler, v(doppler, None)));
                    signals_out.push((sig.snr, v(cn0, None)));
                }
                sat_obs.push(SatObs { sat, signals: signals_out });
            }
            // Code outliers for this receiver at this epoch.
            let mut j = next_outlier;
            while j < outliers.len() && outliers[j].k == k {
                let o = outliers[j];
                j += 1;
                if o.receiver != receiver || sat_obs.is_empty() {
                    continue;
                }
                let idx = (o.pick % sat_obs.len() as u64) as usize;
                let so = &mut sat_obs[idx];
                if let Some((_, v)) = so.signals.iter_mut().find(|(c, _)| *c == signals[0].code) {
                    v.value += o.error_m;
                    events.push(SimEvent {
                        time: tag,
                        receiver: Some(receiver),
                        sat: so.sat,
                        band: Some(Band::L1),
                        kind: EventKind::CodeOutlier { error_m: o.error_m },
                    });
                }
            }
            counts[r] = sat_obs.len();
            obs[r].push(ObsEpoch { time: tag, flag: EpochFlag::Ok, clock_offset_s: None, sats: sat_obs });
        }
        while next_outlier < outliers.len() && outliers[next_outlier].k == k {
            next_outlier += 1;
        }
        truth.push(TruthEpoch {
            time: tag,
            rover_ecef_m: rover_ecef,
            rover_enu_m: enu,
            rover_vel_enu_m_s: vel_enu,
            base_clock_s: clock[0],
            rover_clock_s: clock[1],
            rover_sat_count: counts[1],
            base_sat_count: counts[0],
        });
    }
    // Close the open arcs.
    for r in 0..2 {
        for i in 0..ns {
            for (b, sig) in signals.iter().enumerate() {
                let lk = &locks[key(r, i, b)];
                if lk.active {
                    arcs.push(AmbiguityArc {
                        receiver: receivers[r],
                        sat: sats[i],
                        band: sig.band,
                        start: epoch_time(lk.start_k),
                        end: epoch_time(lk.last_k),
                        cycles: lk.cycles,
                    });
                }
            }
        }
    }
    arcs.sort_by_key(|a| (a.receiver, a.sat, a.band, a.start));
    events.sort_by_key(|e| e.time);
    let [base_obs, rover_obs] = obs;
    Ok(Simulation {
        scenario: scenario.clone(),
        seed,
        base_ecef_m: base_ecef,
        base_geodetic: base_geo,
        nav,
        truth,
        base_obs,
        rover_obs,
        ambiguities: arcs,
        events,
        multipath: mp_samples,
    })
}
