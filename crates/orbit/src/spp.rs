//! Code single-point positioning: weighted least squares for the receiver position and clock.
//!
//! Observation equation per satellite s (e.g. Misra & Enge, 2nd ed., §6.1; RTKLIB `pntpos`):
//! P_s + c·dt_s = ρ_s(x) + c·dt_r + I_s + T_s + ε, with ρ_s the geometric range including the Earth rotation
//! during the flight ([`crate::emission::range_with_earth_rotation`]), dt_s the satellite clock for the signal
//! used ([`crate::group_delay`]), I_s the Klobuchar delay ([`crate::iono`], single frequency only) and T_s the
//! Saastamoinen delay ([`crate::tropo`]). Linearised about the current estimate and iterated (Gauss–Newton)
//! until the update is below [`SppConfig::convergence_m`]. Weights 1/σ² with the elevation model
//! σ² = a² + b² / sin² el (RTKLIB's default, a = b = 0.3 m). The elevation mask, ionosphere and troposphere
//! apply once the estimate is near the Earth's surface (the iteration may start at the centre of the Earth).
//!
//! State: x, y, z (ECEF m) and c·dt_r for GPS. Other constellations are counted and skipped for now; a
//! further system adds one inter-system clock column (see [`SppSolver::solve`]).
//!
//! The elevation, azimuth, weight and both atmospheric delays of each satellite are evaluated at the first
//! iterate near the surface and re-evaluated only when the estimate moves by more than
//! [`ATMOSPHERE_REUSE_M`]: per metre of height the Saastamoinen delay changes by ≈ 0.3 mm at the zenith and
//! ≈ 1.7 mm at 10° elevation, the Klobuchar delay and the angles by far less, so the model at the converged
//! estimate is within ≈ 2 mm of the one used, against a code noise of decimetres. A seeded epoch then evaluates
//! them once instead of once per iteration.
//!
//! [`SppSolver::solve_with_states`] takes the satellite states from an [`EpochStates`] table shared with the
//! double differences, and an [`SppSeed`] with the receiver clock (the previous epoch's solution), which
//! saves the iteration that would find the clock.
//!
//! All buffers are fixed-size arrays inside [`SppSolver`] and [`SppSolution`]: no heap allocation per epoch.
//!
//! Cost of the engine's seeded [`SppSolver::solve_with_states`] (callgrind, UPC, ≈ 9 satellites, 3
//! linearisations per epoch): 27.8 k instructions per epoch before, 25.7 k after (O(1) table lookups, one
//! sin(e) for the weight and the troposphere); bit-identical. What remains is arithmetic the results depend on
//! bit for bit: three Sagnac range iterations per satellite and linearisation, one atmosphere evaluation
//! (two atan2, Klobuchar's trigonometry), the DOPs' sin/cos.
//!
//! That arithmetic is latency-bound (chains of square roots, divisions and libm calls per satellite), so
//! the linearisation runs it by loop fission: first the ranges of all candidates, then (when
//! evaluated) the angles of all, the Klobuchar delays of all, the troposphere and weights of all, then the
//! normal equations in the same satellite order as before. The CPU overlaps the satellites' independent
//! chains instead of running one satellite's whole chain at a time; every value is computed by the same
//! operations, so the results are bit-identical (UPC `.pos`/`.json` of `rtkwave solve` and the `rtkwave spp`
//! csv/json unchanged). Instructions barely move (26.4 k → 26.3 k per epoch, callgrind, UPC L1+L2 Standard);
//! the wall time does (engine epoch below).
//!
//! [`SppConfig::post_fit`] = false (for a caller that uses only position and clock, like the engine) skips
//! the third linearisation (the converged-residual pass) unless it would re-evaluate the atmosphere, and the
//! DOPs: 26.3 k → 20.2 k instructions per epoch; position, clock, satellites used and the outcome are the same
//! bits (unit test; the UPC `.pos`/`.json` of `rtkwave solve`, Standard and WAV, are byte-identical with the
//! engine so configured). The default stays on, so `rtkwave spp` is unchanged.
//!
//! The atmosphere pass takes sin/cos of the azimuth and sin of the elevation from the local line of sight
//! (e/h, n/h, u/|enu|) instead of evaluating them from the angles (Klobuchar through
//! [`iono::klobuchar_delay_sin_cos_s`], whose day remainder no longer calls `fmod`): 20.3 k → 18.2 k
//! instructions per epoch for the engine's `solve_with_states` (callgrind, UPC L1+L2 Standard, with the orbit
//! changes of [`crate::broadcast`]); values to a few ulps, the UPC `.pos` as in [`crate::epoch_states`].
//!
//! Whole engine epoch (`epoch` bench, per-epoch median, best of 3 sessions, UPC, busy 2-core machine), before
//! → this module's, `EpochStates::fill`'s and the double differences' fission → also `post_fit: false` in the
//! engine: Standard L1+L2 25.6 → 22.9 → 22.4 µs, Standard L1 17.4 → 15.2 → 14.7 µs, WAV L1 26.3 → 23.9 →
//! 23.3 µs, WAV L1+L2 43.2 → 40.7 → 39.8 µs.

use crate::emission::{range_with_earth_rotation, Emission};
use crate::group_delay::{clock_bias_for_s, ClockSignal, GAMMA_L1_L2};
use crate::{dop, iono, tropo, Dops, EphemerisStore, EpochStates, OrbitError};
use nalgebra::{Matrix4, Vector4};
use rtkwave_core::constants::SPEED_OF_LIGHT_M_S;
use rtkwave_core::coords::{ecef_to_enu_rotation, ecef_vector_to_enu};
use rtkwave_core::{Constellation, Ecef, Geodetic, GpsTime, KlobucharParams, ObsEpoch, SatId, SatObs};

/// Most satellites one epoch can use; further ones are ignored (counted in [`SkipCounts::over_capacity`]).
pub const MAX_SATS: usize = 64;
/// Unknowns: position and one receiver clock.
const N_UNKNOWNS: usize = 4;
/// Below this distance from the Earth's centre, m, the estimate is not yet a position on the Earth: no mask, no
/// atmosphere, unit weights.
const NEAR_SURFACE_M: f64 = 6.0e6;
/// The atmosphere, angles and weights are re-evaluated when the estimate moved more than this, m (module docs).
pub const ATMOSPHERE_REUSE_M: f64 = 1.0;

/// A starting point for [`SppSolver::solve_with_states`]: a position and, when known, the receiver clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SppSeed {
    /// Position, ECEF m.
    pub pos_m: Ecef,
    /// Receiver clock bias, s (None: start at 0).
    pub clock_bias_s: Option<f64>,
}

/// Which code measurement to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CodeCombination {
    /// L1 code (C1C preferred, else C1W / C1P / C1X); satellite clock with T_GD; Klobuchar ionosphere.
    L1,
    /// L1/L2 ionosphere-free combination P_IF = (γ P1 − P2)/(γ − 1), γ = (f1/f2)²; no T_GD, no ionosphere model.
    IonoFreeL1L2,
    /// Per satellite: the ionosphere-free combination where L1 and L2 codes are both observed, else L1 with
    /// T_GD and Klobuchar. The combination's noise is [`IONO_FREE_NOISE_FACTOR`] times that of one code, and
    /// the weights say so.
    Auto,
}

/// Noise amplification of the ionosphere-free code combination for equal noise on both codes:
/// √(γ² + 1)/(γ − 1) ≈ 2.98.
pub const IONO_FREE_NOISE_FACTOR: f64 = 2.978_255_244_444_736;

/// Settings of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SppConfig {
    /// Elevation mask, rad (default 10°).
    pub elevation_mask_rad: f64,
    /// Code measurement (default [`CodeCombination::L1`]).
    pub code: CodeCombination,
    /// Apply the Klobuchar model (single frequency, when parameters are given; default true).
    pub ionosphere: bool,
    /// Apply the Saastamoinen model (default true).
    pub troposphere: bool,
    /// Relative humidity of the standard atmosphere, 0–1 (default 0.5).
    pub relative_humidity: f64,
    /// Constant part a of the code noise model σ² = a² + b²/sin² el, m (default 0.3).
    pub sigma_a_m: f64,
    /// Elevation-dependent part b of the code noise model, m (default 0.3).
    pub sigma_b_m: f64,
    /// Iteration limit (default 10).
    pub max_iterations: usize,
    /// Convergence threshold on the norm of the position-and-clock update, m (default 1e-4).
    pub convergence_m: f64,
    /// Post-fit pass at the converged estimate (default true): the residuals, their RMS and the DOPs of
    /// [`SppSolution`] at the solution. When false (a caller that uses only the position and the clock), the
    /// linearisation that follows the converged step is skipped unless it would re-evaluate the atmosphere
    /// (which may change the satellites used), and the DOPs are not computed ([`Dops`] of NaN); the residuals
    /// and their RMS are then those of the last iteration (about the estimate before the last step, which moved
    /// it by less than [`Self::convergence_m`]). Position, clock, satellites used and the `Ok`/`Err` outcome are
    /// the same either way (module docs).
    pub post_fit: bool,
    /// Take a Gauss–Newton step that moves the position by less than this, m, as the last one (default `None`:
    /// iterate until [`Self::convergence_m`]), when it needs no re-evaluation of the atmosphere. For a caller
    /// that starts from the previous epoch's solution and needs the position to well below a millimetre only
    /// (the engine's seed): after a step d the linearisation's remainder is ≤ |d|²/(2ρ) per satellite and the
    /// Jacobian moves by ≈ |d|/ρ (ρ ≈ 2·10⁷ m), so the step that would follow is of order
    /// κ·|d|·(|v̂| + |d|)/ρ, κ the geometry's amplification and v̂ the post-fit residuals (metres): ≈ 10⁻⁶ m for
    /// |d| < 1 m ([`ATMOSPHERE_REUSE_M`], below which the next linearisation would not re-evaluate the
    /// atmosphere either). Saves the second of the two linearisations a seeded epoch takes.
    pub accept_step_below_m: Option<f64>,
}

impl Default for SppConfig {
    fn default() -> Self {
        SppConfig {
            elevation_mask_rad: 10f64.to_radians(),
            code: CodeCombination::L1,
            ionosphere: true,
            troposphere: true,
            relative_humidity: 0.5,
            sigma_a_m: 0.3,
            sigma_b_m: 0.3,
            max_iterations: 10,
            convergence_m: 1e-4,
            post_fit: true,
            accept_step_below_m: None,
        }
    }
}

/// Why satellites of an epoch were not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SkipCounts {
    /// Not a supported constellation (only GPS for now).
    pub unsupported_system: usize,
    /// No code measurement of the kind configured.
    pub no_code: usize,
    /// No usable broadcast ephemeris (none, unhealthy, outside the fit interval, or an implausible pseudorange).
    pub no_ephemeris: usize,
    /// Below the elevation mask at the final position.
    pub below_mask: usize,
    /// Beyond [`MAX_SATS`].
    pub over_capacity: usize,
}

/// One satellite's post-fit residual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SppResidual {
    /// Satellite.
    pub sat: SatId,
    /// Observed minus computed code, m, at the solution.
    pub residual_m: f64,
    /// Azimuth, rad.
    pub azimuth_rad: f64,
    /// Elevation, rad.
    pub elevation_rad: f64,
    /// Weight used, 1/m².
    pub weight: f64,
    /// Ionospheric delay applied, m.
    pub iono_m: f64,
    /// Tropospheric delay applied, m.
    pub tropo_m: f64,
}

impl SppResidual {
    const EMPTY: SppResidual = SppResidual {
        sat: SatId::gps(0),
        residual_m: 0.0,
        azimuth_rad: 0.0,
        elevation_rad: 0.0,
        weight: 0.0,
        iono_m: 0.0,
        tropo_m: 0.0,
    };
}

/// A single-point position.
#[derive(Debug, Clone, Copy)]
pub struct SppSolution {
    /// Receiver time tag of the epoch.
    pub time: GpsTime,
    /// Receiver antenna position, ECEF m.
    pub pos_m: Ecef,
    /// Receiver clock bias against GPS time, s (GPST = receiver time − bias).
    pub clock_bias_s: f64,
    /// Geometry.
    pub dops: Dops,
    /// Satellites used.
    pub n_used: usize,
    /// Gauss–Newton iterations made.
    pub iterations: usize,
    /// Weighted root-mean-square of the residuals, m (√(Σ w v² / Σ w)).
    pub residual_rms_m: f64,
    /// Satellites not used, by reason.
    pub skipped: SkipCounts,
    residuals: [SppResidual; MAX_SATS],
}

impl SppSolution {
    /// Post-fit residuals of the satellites used, in satellite order.
    pub fn residuals(&self) -> &[SppResidual] {
        &self.residuals[..self.n_used]
    }
}

/// Per-satellite quantities fixed for the epoch (computed once, before the iterations).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    sat: SatId,
    /// Pseudorange corrected for the satellite clock: P + c·dt_s, m.
    corrected_m: f64,
    /// Satellite position at emission, ECEF of the emission instant.
    sat_pos_m: Ecef,
    /// L1 ionosphere scale (1 for L1, 0 for ionosphere-free).
    iono_scale: f64,
    /// Noise of the code used relative to one code.
    sigma_scale: f64,
    /// Below the elevation mask at the last atmosphere evaluation.
    below_mask: bool,
    /// Azimuth, elevation (rad), Klobuchar and Saastamoinen delays (m) and weight (1/m²) at the last evaluation.
    azimuth_rad: f64,
    elevation_rad: f64,
    /// sin and cos of the azimuth and sin of the elevation at the last evaluation, from the local line of sight.
    sin_cos_az: (f64, f64),
    sin_el: f64,
    iono_m: f64,
    tropo_m: f64,
    weight: f64,
}

impl Candidate {
    const EMPTY: Candidate = Candidate {
        sat: SatId::gps(0),
        corrected_m: 0.0,
        sat_pos_m: Ecef::new(0.0, 0.0, 0.0),
        iono_scale: 0.0,
        sigma_scale: 1.0,
        below_mask: false,
        azimuth_rad: 0.0,
        elevation_rad: 0.0,
        sin_cos_az: (0.0, 1.0),
        sin_el: 0.0,
        iono_m: 0.0,
        tropo_m: 0.0,
        weight: 1.0,
    };
}

/// The solver: configuration plus preallocated buffers; reuse one per receiver.
#[derive(Debug, Clone)]
pub struct SppSolver {
    config: SppConfig,
    candidates: [Candidate; MAX_SATS],
    residuals: [SppResidual; MAX_SATS],
    /// Sagnac-corrected range, m, and satellite position in the reception frame of each candidate, from the
    /// first pass of [`SppSolver::linearise`].
    ranges: [(f64, Ecef); MAX_SATS],
    /// Where the candidates' atmosphere, angles and weights were last evaluated (this solve).
    atmosphere_at: Option<Ecef>,
}

/// Code attributes tried on L1 for [`CodeCombination::L1`], in order.
const L1_ATTRIBUTES: &[u8] = b"CWPXSLY";
/// Attributes tried on L1 for the ionosphere-free combination (P(Y) first: the broadcast clock refers to it).
const IF_L1_ATTRIBUTES: &[u8] = b"WPYCX";
/// Attributes tried on L2 for the ionosphere-free combination.
const IF_L2_ATTRIBUTES: &[u8] = b"WPYLSXC";

/// The code value of a satellite for the configured combination, m, with the matching clock signal.
fn code_of(obs: &SatObs, code: CodeCombination) -> Option<(f64, ClockSignal)> {
    let ok = |v: f64| v.is_finite() && v != 0.0;
    let l1 =
        || obs.find(b'C', b'1', L1_ATTRIBUTES).map(|(_, v)| v.value).filter(|v| ok(*v)).map(|v| (v, ClockSignal::L1));
    let iono_free = || {
        let (_, p1) = obs.find(b'C', b'1', IF_L1_ATTRIBUTES)?;
        let (_, p2) = obs.find(b'C', b'2', IF_L2_ATTRIBUTES)?;
        (ok(p1.value) && ok(p2.value))
            .then(|| ((GAMMA_L1_L2 * p1.value - p2.value) / (GAMMA_L1_L2 - 1.0), ClockSignal::IonoFreeL1L2))
    };
    match code {
        CodeCombination::L1 => l1(),
        CodeCombination::IonoFreeL1L2 => iono_free(),
        CodeCombination::Auto => iono_free().or_else(l1),
    }
}

impl SppSolver {
    /// A solver with `config`.
    pub fn new(config: SppConfig) -> Self {
        SppSolver {
            config,
            candidates: [Candidate::EMPTY; MAX_SATS],
            residuals: [SppResidual::EMPTY; MAX_SATS],
            ranges: [(0.0, Ecef::new(0.0, 0.0, 0.0)); MAX_SATS],
            atmosphere_at: None,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SppConfig {
        &self.config
    }

    /// Solves one epoch.
    ///
    /// `klobuchar`: the navigation file's ionosphere parameters (no ionosphere correction without them).
    /// `seed`: a starting position (e.g. the previous solution or the header's approximate position); without
    /// one the iteration starts at the centre of the Earth, which converges for GNSS geometry in ≤ 8 steps.
    ///
    /// Errors: [`OrbitError::TooFewSatellites`] (with [`SkipCounts`] reasons folded into the message numbers),
    /// [`OrbitError::SingularGeometry`], [`OrbitError::NotConverged`]. Never panics on input.
    pub fn solve(
        &mut self,
        epoch: &ObsEpoch,
        store: &EphemerisStore,
        klobuchar: Option<&KlobucharParams>,
        seed: Option<&Ecef>,
    ) -> Result<SppSolution, OrbitError> {
        let seed = seed.map(|p| SppSeed { pos_m: *p, clock_bias_s: None });
        self.solve_impl(epoch, |sat, t, p| store.emission_state(sat, t, p), klobuchar, seed)
    }

    /// [`Self::solve`] with the satellite states of `states` (filled for this epoch; the store serves what the
    /// table cannot, see [`EpochStates::emission_state`]) and a seed that may carry the receiver clock.
    pub fn solve_with_states(
        &mut self,
        epoch: &ObsEpoch,
        store: &EphemerisStore,
        states: &EpochStates,
        klobuchar: Option<&KlobucharParams>,
        seed: Option<&SppSeed>,
    ) -> Result<SppSolution, OrbitError> {
        self.solve_impl(epoch, |sat, t, p| states.emission_state(store, sat, t, p), klobuchar, seed.copied())
    }

    fn solve_impl<'a>(
        &mut self,
        epoch: &ObsEpoch,
        emission: impl Fn(SatId, GpsTime, f64) -> Result<Emission<'a>, OrbitError>,
        klobuchar: Option<&KlobucharParams>,
        seed: Option<SppSeed>,
    ) -> Result<SppSolution, OrbitError> {
        let cfg = self.config;
        self.atmosphere_at = None;
        let mut skipped = SkipCounts::default();
        let mut n_cand = 0usize;
        for obs in &epoch.sats {
            if obs.sat.constellation != Constellation::Gps {
                skipped.unsupported_system += 1;
                continue;
            }
            let Some((p_m, signal)) = code_of(obs, cfg.code) else {
                skipped.no_code += 1;
                continue;
            };
            let Ok(em) = emission(obs.sat, epoch.time, p_m) else {
                skipped.no_ephemeris += 1;
                continue;
            };
            if n_cand == MAX_SATS {
                skipped.over_capacity += 1;
                continue;
            }
            let dts = clock_bias_for_s(em.state.clock_bias_s, em.ephemeris, signal);
            self.candidates[n_cand] = Candidate {
                sat: obs.sat,
                corrected_m: p_m + SPEED_OF_LIGHT_M_S * dts,
                sat_pos_m: em.state.pos_m,
                iono_scale: if signal == ClockSignal::L1 { 1.0 } else { 0.0 },
                sigma_scale: if signal == ClockSignal::IonoFreeL1L2 { IONO_FREE_NOISE_FACTOR } else { 1.0 },
                ..Candidate::EMPTY
            };
            n_cand += 1;
        }
        let too_few = |used: usize, below_mask: usize| OrbitError::TooFewSatellites {
            time: epoch.time,
            used,
            observed: epoch.sats.len(),
            needed: N_UNKNOWNS,
            no_ephemeris: skipped.no_ephemeris,
            below_mask,
        };
        if n_cand < N_UNKNOWNS {
            return Err(too_few(n_cand, 0));
        }

        let mut x = Vector4::new(0.0, 0.0, 0.0, 0.0);
        if let Some(s) = seed {
            if s.pos_m.iter().all(|v| v.is_finite()) {
                let clock_m = s.clock_bias_s.filter(|c| c.is_finite()).map_or(0.0, |c| c * SPEED_OF_LIGHT_M_S);
                x = Vector4::new(s.pos_m.x, s.pos_m.y, s.pos_m.z, clock_m);
            }
        }
        let klob = if cfg.ionosphere { klobuchar } else { None };
        let mut last_step = f64::INFINITY;
        for iter in 1..=cfg.max_iterations {
            let (n_used, below_mask, normal, rhs) = self.linearise(&x, n_cand, epoch.time, klob);
            if n_used < N_UNKNOWNS {
                return Err(too_few(n_used, below_mask));
            }
            let Some(chol) = normal.cholesky() else {
                return Err(OrbitError::SingularGeometry { time: epoch.time, used: n_used });
            };
            let dx = chol.solve(&rhs);
            if !dx.iter().all(|v| v.is_finite()) {
                return Err(OrbitError::SingularGeometry { time: epoch.time, used: n_used });
            }
            x += dx;
            last_step = dx.norm();
            let position_step_m = (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt();
            let accepted = cfg.accept_step_below_m.is_some_and(|t| position_step_m < t) && !self.would_evaluate(&x);
            if last_step < cfg.convergence_m || accepted {
                // Residuals, DOPs and counts at the converged estimate. Without the post-fit pass, the last
                // iteration's when the pass would not re-evaluate the atmosphere: the same candidates below the
                // mask, the same ranges' validity (x is finite), hence the same counts (module docs).
                let (n_used, below_mask) = if cfg.post_fit || self.would_evaluate(&x) {
                    let (n_used, below_mask, _, _) = self.linearise(&x, n_cand, epoch.time, klob);
                    (n_used, below_mask)
                } else {
                    (n_used, below_mask)
                };
                if n_used < N_UNKNOWNS {
                    return Err(too_few(n_used, below_mask));
                }
                skipped.below_mask = below_mask;
                let used = &self.residuals[..n_used];
                let dops = if cfg.post_fit {
                    dop::dops(used.iter().map(|r| (r.azimuth_rad, r.elevation_rad)))
                        .ok_or(OrbitError::SingularGeometry { time: epoch.time, used: n_used })?
                } else {
                    Dops::NOT_COMPUTED
                };
                let (sw, swv2) = used
                    .iter()
                    .fold((0.0, 0.0), |(a, b), r| (a + r.weight, b + r.weight * r.residual_m * r.residual_m));
                return Ok(SppSolution {
                    time: epoch.time,
                    pos_m: Ecef::new(x[0], x[1], x[2]),
                    clock_bias_s: x[3] / SPEED_OF_LIGHT_M_S,
                    dops,
                    n_used,
                    iterations: iter,
                    residual_rms_m: (swv2 / sw).sqrt(),
                    skipped,
                    residuals: self.residuals,
                });
            }
        }
        Err(OrbitError::NotConverged { time: epoch.time, iterations: cfg.max_iterations, last_step_m: last_step })
    }

    /// Builds the weighted normal equations about `x` and fills `self.residuals` with the pre-fit residuals of
    /// the satellites used. Returns (used, below mask, N, b).
    fn linearise(
        &mut self,
        x: &Vector4<f64>,
        n_cand: usize,
        t: GpsTime,
        klob: Option<&KlobucharParams>,
    ) -> (usize, usize, Matrix4<f64>, Vector4<f64>) {
        let cfg = &self.config;
        let rx = Ecef::new(x[0], x[1], x[2]);
        let on_earth = rx.norm() > NEAR_SURFACE_M;
        // Re-evaluate the atmosphere, angles and weights only when the estimate moved (module docs).
        let evaluate = self.would_evaluate(x);
        let frame = evaluate.then(|| {
            let geo = Geodetic::from_ecef(&rx);
            // The local frame once per evaluation (what `coords::azimuth_elevation` would recompute per satellite).
            (
                geo,
                ecef_to_enu_rotation(&geo),
                tropo::SaastamoinenSite::new(geo.lat_rad, geo.height_m, cfg.relative_humidity),
            )
        });
        // The normal equations' upper triangle and right-hand side, accumulated per element as
        // `N += h hᵀ w`, `b += h (w v)` would (the same products and sums in the same order: the same bits).
        let mut upper = [0.0f64; 10];
        let mut rhs = [0.0f64; 4];
        let mut n_used = 0usize;
        let mut below = 0usize;
        // First the ranges of all candidates: independent chains of square roots and divisions, which the CPU
        // overlaps across satellites in this short loop (loop fission; the same arithmetic, module docs).
        for (c, out) in self.candidates[..n_cand].iter().zip(&mut self.ranges[..n_cand]) {
            *out = range_with_earth_rotation(&rx, &c.sat_pos_m);
        }
        let valid = |range: f64| !(range.is_nan() || range <= 0.0);
        if let Some((geo, enu_rot, site)) = &frame {
            // The atmosphere in three passes over the candidates (angles, ionosphere, troposphere and weight):
            // each pass a set of independent libm chains, overlapped across satellites (same arithmetic).
            for (c, &(range, sat_rot)) in self.candidates[..n_cand].iter_mut().zip(&self.ranges[..n_cand]) {
                if valid(range) {
                    let a = azimuth_elevation_in(enu_rot, &(sat_rot - rx));
                    (c.azimuth_rad, c.elevation_rad, c.sin_cos_az, c.sin_el) = a;
                    c.below_mask = c.elevation_rad < cfg.elevation_mask_rad;
                }
            }
            for (c, &(range, _)) in self.candidates[..n_cand].iter_mut().zip(&self.ranges[..n_cand]) {
                if valid(range) {
                    c.iono_m = match klob {
                        Some(k) if !c.below_mask => {
                            let (lat, lon, el) = (geo.lat_rad, geo.lon_rad, c.elevation_rad);
                            let delay_s = iono::klobuchar_delay_sin_cos_s(k, t, lat, lon, c.sin_cos_az, el);
                            c.iono_scale * (SPEED_OF_LIGHT_M_S * delay_s)
                        }
                        _ => 0.0,
                    };
                }
            }
            for (c, &(range, _)) in self.candidates[..n_cand].iter_mut().zip(&self.ranges[..n_cand]) {
                if valid(range) {
                    let (el, s) = (c.elevation_rad, c.sin_el);
                    c.tropo_m = if cfg.troposphere && !c.below_mask { site.delay_from_sin_m(el, s) } else { 0.0 };
                    let var = cfg.sigma_a_m * cfg.sigma_a_m + cfg.sigma_b_m * cfg.sigma_b_m / (s * s);
                    c.weight = 1.0 / (var * c.sigma_scale * c.sigma_scale);
                }
            }
        }
        for (c, &(range, sat_rot)) in self.candidates[..n_cand].iter_mut().zip(&self.ranges[..n_cand]) {
            if !valid(range) {
                continue;
            }
            let los = (sat_rot - rx) / range;
            if frame.is_none() && !on_earth {
                (c.azimuth_rad, c.elevation_rad, c.iono_m, c.tropo_m, c.weight, c.below_mask) =
                    (0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 1.0, false);
            }
            if c.below_mask {
                below += 1;
                continue;
            }
            let v = c.corrected_m - (range + x[3] + c.iono_m + c.tropo_m);
            let h = [-los.x, -los.y, -los.z, 1.0];
            let mut u = 0;
            for i in 0..4 {
                for j in i..4 {
                    upper[u] += h[i] * h[j] * c.weight;
                    u += 1;
                }
            }
            let wv = c.weight * v;
            for i in 0..4 {
                rhs[i] += h[i] * wv;
            }
            self.residuals[n_used] = SppResidual {
                sat: c.sat,
                residual_m: v,
                azimuth_rad: c.azimuth_rad,
                elevation_rad: c.elevation_rad,
                weight: c.weight,
                iono_m: c.iono_m,
                tropo_m: c.tropo_m,
            };
            n_used += 1;
        }
        if evaluate {
            self.atmosphere_at = Some(rx);
        }
        let mut normal = Matrix4::<f64>::zeros();
        let mut u = 0;
        for i in 0..4 {
            for j in i..4 {
                normal[(i, j)] = upper[u];
                normal[(j, i)] = upper[u];
                u += 1;
            }
        }
        (n_used, below, normal, Vector4::from(rhs))
    }

    /// Whether [`Self::linearise`] about `x` evaluates the atmosphere, angles and weights (module docs).
    fn would_evaluate(&self, x: &Vector4<f64>) -> bool {
        let rx = Ecef::new(x[0], x[1], x[2]);
        rx.norm() > NEAR_SURFACE_M && self.atmosphere_at.is_none_or(|p| (p - rx).norm() > ATMOSPHERE_REUSE_M)
    }
}

/// Azimuth (from north, clockwise, in [0, 2π)) and elevation, rad, of the line of sight `los` (ECEF, any
/// length) in the local frame `enu_rot` (`coords::ecef_to_enu_rotation` at the receiver): the arithmetic of
/// `rtkwave_core::coords::azimuth_elevation` with the frame computed once (the elevation as asin(u/|enu|)
/// instead of atan2(u, h): see the comment inside). Also (sin A, cos A) = (e, n)/h and sin E = u/|enu| of the local
/// components (e, n, u), h = √(e² + n²): the values of sin/cos of the returned angles to a few ulps, without
/// evaluating them ((0, 1) for the azimuth straight overhead, as atan2(0, 0) = 0).
fn azimuth_elevation_in(enu_rot: &nalgebra::Matrix3<f64>, los: &Ecef) -> (f64, f64, (f64, f64), f64) {
    let enu = enu_rot * los;
    let h2 = enu.x * enu.x + enu.y * enu.y;
    let horiz = h2.sqrt();
    let mut az = enu.x.atan2(enu.y);
    if az < 0.0 {
        az += 2.0 * std::f64::consts::PI;
    }
    let sin_cos_az = if horiz > 0.0 { (enu.x / horiz, enu.y / horiz) } else { (0.0, 1.0) };
    let sin_el = (enu.z / (h2 + enu.z * enu.z).sqrt()).clamp(-1.0, 1.0);
    // asin of the sine rather than atan2(u, h), for half the cost: the same angle to an ulp but near the zenith,
    // where asin amplifies the sine's rounding (to ≈ 10⁻¹³ rad at 89.9°, immaterial to the atmosphere, the
    // weights and the mask it feeds).
    (az, sin_el.asin(), sin_cos_az, sin_el)
}

/// Error of a solution against a known position, in the local frame of the truth: (east, north, up), m.
pub fn enu_error_m(solution_m: &Ecef, truth_m: &Ecef) -> Ecef {
    ecef_vector_to_enu(&(solution_m - truth_m), &Geodetic::from_ecef(truth_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::g06_0400;
    use rtkwave_core::coords::azimuth_elevation;
    use rtkwave_core::{EpochFlag, GpsEphemeris, ObsCode, ObsValue};

    const UPC1: [f64; 3] = [4789013.0077, 176610.1555, 4195034.8091];

    /// 24 satellites in 6 planes (the real G06 record's orbit, rotated in node and anomaly).
    fn constellation() -> Vec<GpsEphemeris> {
        let mut out = Vec::new();
        for plane in 0..6 {
            for slot in 0..4 {
                let mut e = g06_0400();
                e.sat = SatId::gps((plane * 4 + slot + 1) as u8);
                e.omega0_rad += plane as f64 * std::f64::consts::FRAC_PI_3;
                e.m0_rad += slot as f64 * std::f64::consts::FRAC_PI_2 + plane as f64 * 0.26;
                e.tgd_s = -4.7e-9 + 1e-9 * slot as f64;
                out.push(e);
            }
        }
        out
    }

    fn klob() -> KlobucharParams {
        // brdc0770.11n header ION ALPHA / ION BETA.
        KlobucharParams {
            alpha: [1.1176e-08, 7.4506e-09, -5.9605e-08, -5.9605e-08],
            beta: [9.0112e+04, 0.0, -1.9661e+05, -6.5536e+04],
        }
    }

    /// Pseudoranges (C1C and C2W) that a perfect receiver at `rx` with clock bias `dtr_s` measures: geometry with
    /// Earth rotation, satellite clock with T_GD, Klobuchar (scaled by (f1/f)² on L2) and Saastamoinen delays.
    fn synthetic_epoch(store: &EphemerisStore, rx: &Ecef, t: GpsTime, dtr_s: f64) -> ObsEpoch {
        let c = SPEED_OF_LIGHT_M_S;
        let geo = Geodetic::from_ecef(rx);
        let mut sats = Vec::new();
        for sat in store.satellites() {
            let mut p1 = 2.2e7;
            let mut p2 = 2.2e7;
            let mut el = 0.0;
            for _ in 0..6 {
                let em = store.emission_state(sat, t, p1).unwrap();
                let (rho, rot) = range_with_earth_rotation(rx, &em.state.pos_m);
                let (az, e) = azimuth_elevation(rx, &rot);
                el = e;
                let i1 = iono::klobuchar_delay_l1_m(&klob(), t, geo.lat_rad, geo.lon_rad, az, e);
                let trop = tropo::saastamoinen_delay_m(geo.lat_rad, geo.height_m, e, 0.5);
                let dts = em.state.clock_bias_s;
                let tgd = em.ephemeris.tgd_s;
                p1 = rho + i1 + trop + c * dtr_s - c * (dts - tgd);
                p2 = rho + GAMMA_L1_L2 * i1 + trop + c * dtr_s - c * (dts - GAMMA_L1_L2 * tgd);
            }
            if el < 0.0 {
                continue;
            }
            let v = |value| ObsValue { value, lli: None, snr: None };
            sats.push(SatObs {
                sat,
                signals: vec![(ObsCode::new("C1C").unwrap(), v(p1)), (ObsCode::new("C2W").unwrap(), v(p2))],
            });
        }
        ObsEpoch { time: t, flag: EpochFlag::Ok, clock_offset_s: None, sats }
    }

    #[test]
    fn recovers_position_and_clock_from_consistent_pseudoranges() {
        let store = EphemerisStore::new(constellation());
        let rx = Ecef::from(UPC1);
        let t = GpsTime::from_week_tow(1575, 363_600.0);
        let dtr = 3.1e-4;
        let epoch = synthetic_epoch(&store, &rx, t, dtr);
        let mut solver = SppSolver::new(SppConfig::default());
        let sol = solver.solve(&epoch, &store, Some(&klob()), None).unwrap();
        assert!(sol.n_used >= 5, "{}", sol.n_used);
        assert!((sol.pos_m - rx).norm() < 1e-3, "{:?}", sol.pos_m - rx);
        assert!((sol.clock_bias_s - dtr).abs() < 1e-11);
        assert!(sol.residuals().iter().all(|r| r.residual_m.abs() < 1e-3 && r.elevation_rad >= 10f64.to_radians()));
        assert_eq!(sol.n_used + sol.skipped.below_mask, epoch.sats.len());
        assert!(sol.dops.pdop > 1.0 && sol.dops.pdop < 10.0 && sol.dops.gdop > sol.dops.pdop);

        // The ionosphere-free combination needs neither T_GD nor the Klobuchar model.
        let mut iflc = SppSolver::new(SppConfig { code: CodeCombination::IonoFreeL1L2, ..Default::default() });
        let sol = iflc.solve(&epoch, &store, None, Some(&Ecef::new(4.7e6, 1.7e5, 4.2e6))).unwrap();
        assert!((sol.pos_m - rx).norm() < 1e-3, "{:?}", sol.pos_m - rx);
        assert!((sol.clock_bias_s - dtr).abs() < 1e-11);

        // Auto with L2 missing on some satellites mixes the two kinds and still recovers the truth.
        let mut mixed = epoch.clone();
        for s in mixed.sats.iter_mut().step_by(2) {
            s.signals.truncate(1);
        }
        let mut auto = SppSolver::new(SppConfig { code: CodeCombination::Auto, ..Default::default() });
        let sol = auto.solve(&mixed, &store, Some(&klob()), None).unwrap();
        assert!((sol.pos_m - rx).norm() < 1e-3, "{:?}", sol.pos_m - rx);
        let w: Vec<f64> =
            sol.residuals().iter().map(|r| r.weight * (r.elevation_rad.sin().powi(-2) * 0.09 + 0.09)).collect();
        assert!(w.iter().any(|w| (w - 1.0).abs() < 1e-9), "{w:?}");
        assert!(w.iter().any(|w| (w * IONO_FREE_NOISE_FACTOR.powi(2) - 1.0).abs() < 1e-9), "{w:?}");
    }

    #[test]
    fn without_post_fit_the_position_clock_and_counts_are_the_same_bits() {
        let store = EphemerisStore::new(constellation());
        let rx = Ecef::from(UPC1);
        let klob = klob();
        let mut full = SppSolver::new(SppConfig::default());
        let mut lean = SppSolver::new(SppConfig { post_fit: false, ..Default::default() });
        for k in 0..40 {
            let t = GpsTime::from_week_tow(1575, 363_600.0 + 97.0 * k as f64);
            let epoch = synthetic_epoch(&store, &rx, t, 1e-4 * k as f64);
            // Cold starts, seeds a few metres off (one atmosphere evaluation) and seeds far enough off that the
            // atmosphere is re-evaluated during the iterations.
            let off = [0.0, 0.3, 3.0, 40.0][k % 4];
            let seed = SppSeed { pos_m: rx + Ecef::new(off, -off, 0.5 * off), clock_bias_s: Some(1e-4 * k as f64) };
            let seed = (k % 4 != 0).then_some(seed);
            let states = {
                let mut s = EpochStates::with_capacity(64);
                s.fill(&store, &epoch);
                s
            };
            let a = full.solve_with_states(&epoch, &store, &states, Some(&klob), seed.as_ref()).unwrap();
            let b = lean.solve_with_states(&epoch, &store, &states, Some(&klob), seed.as_ref()).unwrap();
            assert_eq!(a.pos_m.map(f64::to_bits), b.pos_m.map(f64::to_bits));
            assert_eq!(a.clock_bias_s.to_bits(), b.clock_bias_s.to_bits());
            assert_eq!((a.n_used, a.iterations, a.skipped), (b.n_used, b.iterations, b.skipped));
            assert!(b.dops.pdop.is_nan() && a.dops.pdop > 1.0);
            // The lean residuals are the last iteration's: within the last step (< 1e-4 m) of the post-fit ones.
            for (ra, rb) in a.residuals().iter().zip(b.residuals()) {
                assert_eq!((ra.sat, ra.weight.to_bits()), (rb.sat, rb.weight.to_bits()));
                assert!((ra.residual_m - rb.residual_m).abs() < 2e-4, "{} {}", ra.residual_m, rb.residual_m);
            }
        }
    }

    /// [`SppConfig::accept_step_below_m`]: from seeds within the limit of the solution, with pseudoranges
    /// perturbed by metres (post-fit residuals as in real data), the one-step position and clock are within
    /// 10⁻⁵ m of the fully iterated ones (the bound of the config's docs: ≈ 10⁻⁶ m), and so are the solutions
    /// from seeds farther off whose later step is accepted; a solve that takes no shorter path gives the same
    /// bits.
    #[test]
    fn accepted_first_steps_are_within_a_micrometre_scale_of_convergence() {
        let store = EphemerisStore::new(constellation());
        let rx = Ecef::from(UPC1);
        let klob = klob();
        let mut full = SppSolver::new(SppConfig { post_fit: false, ..Default::default() });
        let mut one =
            SppSolver::new(SppConfig { post_fit: false, accept_step_below_m: Some(1.0), ..Default::default() });
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let (mut accepted, mut worst) = (0, 0.0f64);
        for k in 0..200 {
            let t = GpsTime::from_week_tow(1575, 363_600.0 + 11.0 * k as f64);
            let mut epoch = synthetic_epoch(&store, &rx, t, 1e-4);
            for s in &mut epoch.sats {
                for (_, v) in &mut s.signals {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    v.value += 6.0 * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
                }
            }
            let states = {
                let mut s = EpochStates::with_capacity(64);
                s.fill(&store, &epoch);
                s
            };
            let reference = full.solve_with_states(&epoch, &store, &states, Some(&klob), None).unwrap();
            let off = [0.05, 0.3, 0.6, 2.0, 30.0][k % 5];
            let seed = SppSeed {
                pos_m: reference.pos_m + Ecef::new(off, -off, 0.5 * off),
                clock_bias_s: Some(reference.clock_bias_s + 3e-8),
            };
            let a = full.solve_with_states(&epoch, &store, &states, Some(&klob), Some(&seed)).unwrap();
            let b = one.solve_with_states(&epoch, &store, &states, Some(&klob), Some(&seed)).unwrap();
            if b.iterations < a.iterations {
                accepted += 1;
                let d = (a.pos_m - b.pos_m).norm();
                let dc = (a.clock_bias_s - b.clock_bias_s).abs() * SPEED_OF_LIGHT_M_S;
                assert!(d < 1e-5 && dc < 1e-5, "seed {off} m off: {d} m, clock {dc} m");
                worst = worst.max(d.max(dc));
            } else {
                assert_eq!(a.pos_m.map(f64::to_bits), b.pos_m.map(f64::to_bits));
                assert_eq!((a.clock_bias_s.to_bits(), a.iterations), (b.clock_bias_s.to_bits(), b.iterations));
            }
            assert_eq!(a.n_used, b.n_used);
        }
        // every seed (the 2 and 30 m ones at their second or third step)
        assert!(accepted >= 100, "{accepted} one-step solutions");
        eprintln!("{accepted} one-step solutions, worst {worst:.2e} m from the iterated ones");
    }

    #[test]
    fn iono_free_noise_factor() {
        let g = GAMMA_L1_L2;
        assert!((IONO_FREE_NOISE_FACTOR - (g * g + 1.0).sqrt() / (g - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn ignoring_the_ionosphere_costs_metres() {
        let store = EphemerisStore::new(constellation());
        let rx = Ecef::from(UPC1);
        let t = GpsTime::from_week_tow(1575, 363_600.0);
        let epoch = synthetic_epoch(&store, &rx, t, 0.0);
        let mut solver = SppSolver::new(SppConfig { ionosphere: false, ..Default::default() });
        let sol = solver.solve(&epoch, &store, Some(&klob()), None).unwrap();
        let err = enu_error_m(&sol.pos_m, &rx);
        // Klobuchar delays of a few metres, mostly common to all satellites, go into the clock and the height.
        assert!(err.norm() > 0.5 && err.norm() < 30.0, "{err:?}");
    }

    #[test]
    fn too_few_satellites_is_an_error_not_a_panic() {
        let store = EphemerisStore::new(constellation());
        let rx = Ecef::from(UPC1);
        let t = GpsTime::from_week_tow(1575, 363_600.0);
        let mut epoch = synthetic_epoch(&store, &rx, t, 0.0);
        epoch.sats.truncate(3);
        let mut solver = SppSolver::new(SppConfig::default());
        match solver.solve(&epoch, &store, None, None) {
            Err(OrbitError::TooFewSatellites { used: 3, observed: 3, needed: 4, .. }) => {}
            other => panic!("unexpected {other:?}"),
        }
        // No ephemeris at all: counted as such.
        let empty = EphemerisStore::new(Vec::new());
        let epoch = synthetic_epoch(&store, &rx, t, 0.0);
        match solver.solve(&epoch, &empty, None, None) {
            Err(OrbitError::TooFewSatellites { used: 0, no_ephemeris, .. }) => {
                assert_eq!(no_ephemeris, epoch.sats.len())
            }
            other => panic!("unexpected {other:?}"),
        }
        // Garbage values never panic.
        let mut bad = synthetic_epoch(&store, &rx, t, 0.0);
        for (i, s) in bad.sats.iter_mut().enumerate() {
            s.signals[0].1.value = [f64::NAN, f64::INFINITY, -1.0, 1e30, 0.0][i % 5];
        }
        assert!(solver.solve(&bad, &store, None, None).is_err());
    }
}
