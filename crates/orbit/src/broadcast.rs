//! GPS LNAV broadcast orbit and clock of one ephemeris record.
//!
//! Position: the user algorithm of IS-GPS-200 Table 20-IV ("Elements of Coordinate Systems").
//! Velocity: its analytic time derivative (the "SV velocity" rows added to Table 20-IV in later revisions of
//! IS-GPS-200; see also Remondi, "Computing satellite velocity using the broadcast ephemeris", GPS Solutions 8,
//! 2004). Clock: IS-GPS-200 §20.3.3.3.3.1, Δt_sv = a_f0 + a_f1 (t − t_oc) + a_f2 (t − t_oc)² + Δt_r with the
//! relativistic term Δt_r = F e √A sin E_k, and its derivative for the drift.
//!
//! The result is ECEF (WGS-84) at the time `t` itself: the rotation of the Earth during the signal's flight is
//! the consumer's business (see [`crate::emission`]).
//!
//! The clock bias returned excludes the group delay T_GD: see [`crate::group_delay`].
//!
//! # Trigonometry
//!
//! Table 20-IV as written costs seven sin/cos pairs and an arctangent per evaluation (Kepler's iterations,
//! E_k, ν_k, 2Φ_k, u_k, i_k, Ω_k). The same quantities come from two library calls by exact identities:
//! - Kepler's equation: sin/cos of M_k once; every Newton iterate's sin/cos by angle addition with the step's
//!   Taylor sin/cos ([`step_sin_cos`]), including the last step, so that sin E_k and cos E_k come out of the
//!   solve;
//! - ν_k is never formed: sin ν = √(1−e²) sin E / (1 − e cos E), cos ν = (cos E − e) / (1 − e cos E);
//!   Φ_k = ν_k + ω by angle addition with sin/cos ω of the record ([`RecordConstants`]), 2Φ_k by the double
//!   angle; u_k = Φ_k + δu_k and i_k = i₀ + (δi_k + IDOT t_k) by angle addition with the small corrections'
//!   Taylor sin/cos and sin/cos i₀ of the record;
//! - Ω_k: the one remaining library call (its rate term reaches 0.5 rad over a fit interval).
//!
//! Each identity holds exactly; in f64 they agree with the library evaluation to a few ulps of the unit
//! circle (≈ 10⁻⁸ m on a 2.66·10⁷ m orbit radius). [`RecordConstants`] holds what depends on the record alone
//! (A, n, √(1−e²), sin/cos ω and i₀, …): [`crate::EphemerisStore`] keeps one per record, a lone
//! [`sat_state`] computes it. Cost of the engine's per-epoch [`crate::EpochStates::fill`] (callgrind, UPC
//! L1+L2, ≈ 9 satellites): see [`crate::epoch_states`].

use crate::emission::{small_angle_sin_cos, SMALL_ANGLE_RAD};
use crate::OrbitError;
use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, GM_GPS_M3_S2, REL_F_S_PER_SQRT_M};
use rtkwave_core::{Ecef, GpsEphemeris, GpsTime, SatState};

/// Convergence threshold of Kepler's equation, rad (≈ 3 µm along a GPS orbit).
const KEPLER_TOL_RAD: f64 = 1e-13;
/// Newton iterations allowed for Kepler's equation (converges in ≤ 5 for GPS eccentricities).
const KEPLER_MAX_ITER: usize = 30;
/// Below this |step|, rad, [`step_sin_cos`] uses its Taylor polynomials; the first Newton step from M is
/// ≈ e sin M / (1 − e cos M), i.e. below 0.031 for every GPS eccentricity (≤ 0.03).
pub const STEP_TAYLOR_RAD: f64 = 0.05;

/// `(sin θ, cos θ)` for a Newton step of Kepler's equation: [`small_angle_sin_cos`] below [`SMALL_ANGLE_RAD`];
/// below [`STEP_TAYLOR_RAD`] the Taylor polynomials to θ⁹ and θ⁸, whose first omitted terms
/// (θ¹¹/11! < 1.3·10⁻²² and θ¹⁰/10! < 2.7·10⁻²⁰ at 0.05 rad) are far below an ulp of the results; the library
/// call beyond.
#[inline]
pub fn step_sin_cos(theta_rad: f64) -> (f64, f64) {
    let a = theta_rad.abs();
    if a < SMALL_ANGLE_RAD {
        small_angle_sin_cos(theta_rad)
    } else if a < STEP_TAYLOR_RAD {
        let t2 = theta_rad * theta_rad;
        const S3: f64 = -1.0 / 6.0;
        const S5: f64 = 1.0 / 120.0;
        const S7: f64 = -1.0 / 5040.0;
        const S9: f64 = 1.0 / 362_880.0;
        const C4: f64 = 1.0 / 24.0;
        const C6: f64 = -1.0 / 720.0;
        const C8: f64 = 1.0 / 40_320.0;
        let s = theta_rad + theta_rad * t2 * (S3 + t2 * (S5 + t2 * (S7 + t2 * S9)));
        let c = 1.0 + t2 * (-0.5 + t2 * (C4 + t2 * (C6 + t2 * C8)));
        (s, c)
    } else {
        theta_rad.sin_cos()
    }
}

/// `(sin(a + δ), cos(a + δ))` from `(sin a, cos a)` and `(sin δ, cos δ)` (angle addition).
#[inline]
fn add_angle((sa, ca): (f64, f64), (sd, cd): (f64, f64)) -> (f64, f64) {
    (sa * cd + ca * sd, ca * cd - sa * sd)
}

/// Solves Kepler's equation M = E − e sin E for the eccentric anomaly E (Newton's method), rad.
///
/// IS-GPS-200 Table 20-IV, "Kepler's equation for eccentric anomaly (may be solved by iteration)".
/// The mean anomaly is first reduced to [−π, π) (E − M is 2π-periodic in M), so the result lies within
/// [−π − e, π + e).
pub fn eccentric_anomaly(mean_anomaly_rad: f64, e: f64) -> Option<f64> {
    eccentric_anomaly_sin_cos(mean_anomaly_rad, e).map(|(ek, _, _)| ek)
}

/// [`eccentric_anomaly`] with sin E and cos E: `(E, sin E, cos E)`.
///
/// One library sin/cos (of the starting point); each Newton iterate's sin/cos follows by angle addition with
/// the step's sin/cos ([`step_sin_cos`]: Taylor polynomials for every step of a GPS orbit), the last step's
/// included, so that the returned sin E and cos E are those of the returned E to within a few ulps.
pub fn eccentric_anomaly_sin_cos(mean_anomaly_rad: f64, e: f64) -> Option<(f64, f64, f64)> {
    use std::f64::consts::{PI, TAU};
    if !(mean_anomaly_rad.is_finite() && e.is_finite()) {
        return None;
    }
    // (M + π) mod 2π − π; the library remainder only when M + π is outside [0, 2π) (it returns its argument
    // unchanged inside, so the result is the same bits either way).
    let shifted = mean_anomaly_rad + PI;
    let mean_anomaly_rad = if (0.0..TAU).contains(&shifted) { shifted } else { shifted.rem_euclid(TAU) } - PI;
    let ek = if e > 0.8 { PI.copysign(mean_anomaly_rad) } else { mean_anomaly_rad };
    let (sin_ek, cos_ek) = ek.sin_cos();
    kepler_newton(mean_anomaly_rad, e, (ek, sin_ek, cos_ek))
}

/// Newton's iteration of Kepler's equation from `(E, sin E, cos E)`, each iterate's sin/cos by angle addition
/// with the step's ([`step_sin_cos`]), until a step is below [`KEPLER_TOL_RAD`] or certifies the new iterate to
/// [`KEPLER_QUADRATIC_TOL_RAD`]: with f(E) = E − e sin E − M, |f″| ≤ e and f′ ≥ 1 − e, Newton's error after a
/// step s is ≈ e·s²/(2(1 − e)), so e·s²/(1 − e) below the tolerance (a factor 2 of margin) bounds it.
#[inline]
fn kepler_newton(
    mean_anomaly_rad: f64,
    e: f64,
    (mut ek, mut sin_ek, mut cos_ek): (f64, f64, f64),
) -> Option<(f64, f64, f64)> {
    for _ in 0..KEPLER_MAX_ITER {
        let f = ek - e * sin_ek - mean_anomaly_rad;
        let step = f / (1.0 - e * cos_ek);
        ek -= step;
        // sin(E − step), cos(E − step).
        let (sd, cd) = step_sin_cos(step);
        (sin_ek, cos_ek) = (sin_ek * cd - cos_ek * sd, cos_ek * cd + sin_ek * sd);
        if step.abs() < KEPLER_TOL_RAD || e * step * step < KEPLER_QUADRATIC_TOL_RAD * (1.0 - e) {
            return Some((ek, sin_ek, cos_ek));
        }
    }
    None
}

/// The error of the last Newton iterate that [`kepler_newton`] accepts by the quadratic bound, rad (below an
/// ulp of E for |E| ≥ 1; a GPS orbit's 2.66·10⁷ m radius turns it into 3 nm).
const KEPLER_QUADRATIC_TOL_RAD: f64 = 1e-16;

/// Largest |M − M₀|, rad, for which [`eccentric_anomaly_sin_cos_near`] starts from the kept solution (≈ 20 s of
/// GPS mean motion: the start is then within e·ΔM²/2 < 1.4·10⁻⁷ rad of the root, and Newton's second step is
/// below [`KEPLER_TOL_RAD`]).
pub const NEAR_START_MAX_RAD: f64 = 0.003;

/// A cold-started solution of Kepler's equation kept to start later ones from ([`eccentric_anomaly_sin_cos_near`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeplerSolution {
    /// Mean anomaly M (as given, not reduced), rad.
    pub mean_anomaly_rad: f64,
    /// Eccentricity e.
    pub e: f64,
    /// Eccentric anomaly E, rad, and its sine and cosine.
    pub ek_rad: f64,
    pub sin_ek: f64,
    pub cos_ek: f64,
}

/// [`eccentric_anomaly_sin_cos`] of `mean_anomaly_rad` started from `near`, a solution of the same orbit within
/// [`NEAR_START_MAX_RAD`] of mean anomaly: E₀ = E + ΔM/(1 − e cos E), whose sin/cos follow from the kept ones
/// by angle addition with [`step_sin_cos`] of ΔE (no library call); two Newton iterations instead of four or
/// five. `None` when `near` is of another eccentricity or too far, or M is not finite (the caller then takes
/// the cold start and keeps it). Returns `(E, sin E, cos E)` with E on the branch of the unreduced M (only
/// sin/cos matter to the orbit). `near` should itself be a cold start: a chain of near starts would add each
/// start's rounding (≈ 10⁻¹⁶ rad) to the next.
pub fn eccentric_anomaly_sin_cos_near(mean_anomaly_rad: f64, e: f64, near: &KeplerSolution) -> Option<(f64, f64, f64)> {
    let dm = mean_anomaly_rad - near.mean_anomaly_rad;
    if !(dm.abs() <= NEAR_START_MAX_RAD && near.e == e && e.is_finite()) {
        return None;
    }
    let de = dm / (1.0 - e * near.cos_ek);
    let (s0, c0) = add_angle((near.sin_ek, near.cos_ek), step_sin_cos(de));
    kepler_newton(mean_anomaly_rad, e, (near.ek_rad + de, s0, c0))
}

/// `a − b` in seconds, correctly rounded (integer nanoseconds divided by 10⁹, so that whole seconds are exact).
pub fn seconds_between(a: GpsTime, b: GpsTime) -> f64 {
    (a.nanos() - b.nanos()) as f64 / 1e9
}

/// `t.add_s(dt_s)`, the same value (the nanoseconds rounded half away from zero), without the library call of
/// `f64::round`: below 2⁵² ns the fraction x − trunc(x) is exact, so comparing it with ±½ rounds as `round`
/// does; larger, non-finite or NaN arguments go to `add_s` itself. Emission times take several per satellite
/// and epoch (≈ 20 instructions saved each).
#[inline]
pub fn add_seconds(t: GpsTime, dt_s: f64) -> GpsTime {
    let x = dt_s * 1e9;
    if x.is_nan() || x.abs() >= 4.0e15 {
        return t.add_s(dt_s);
    }
    let i = x as i64;
    let frac = x - i as f64;
    let ns = if frac >= 0.5 {
        i + 1
    } else if frac <= -0.5 {
        i - 1
    } else {
        i
    };
    GpsTime::from_nanos(t.nanos() + ns)
}

/// Checks that the record can describe an elliptic orbit at all.
pub fn validate(eph: &GpsEphemeris) -> Result<(), OrbitError> {
    let bad = |what| Err(OrbitError::InvalidEphemeris { sat: eph.sat, toe: eph.toe, what });
    if !(eph.sqrt_a.is_finite() && eph.sqrt_a > 1000.0) {
        return bad("sqrt(A) not finite or below 1000 sqrt(m)");
    }
    if !(eph.e.is_finite() && (0.0..0.9).contains(&eph.e)) {
        return bad("eccentricity not in [0, 0.9)");
    }
    let angles = [
        eph.m0_rad,
        eph.omega0_rad,
        eph.omega_rad,
        eph.i0_rad,
        eph.delta_n_rad_s,
        eph.omega_dot_rad_s,
        eph.idot_rad_s,
        eph.cuc_rad,
        eph.cus_rad,
        eph.cic_rad,
        eph.cis_rad,
        eph.crc_m,
        eph.crs_m,
        eph.af0_s,
        eph.af1,
        eph.af2_per_s,
    ];
    if angles.iter().any(|v| !v.is_finite()) {
        return bad("a parameter is not finite");
    }
    Ok(())
}

/// Satellite clock offset Δt_sv and its rate at GPS time `t`, from one ephemeris (IS-GPS-200 §20.3.3.3.3.1),
/// including the relativistic correction, excluding T_GD. Returns `(bias_s, drift)`.
///
/// `t` is GPS system time (the caller corrects the satellite's own time tag by this very offset; see
/// [`crate::emission`]).
pub fn clock_at(eph: &GpsEphemeris, t: GpsTime) -> Result<(f64, f64), OrbitError> {
    validate(eph)?;
    let (a_m, n_rad_s) = mean_motion(eph);
    let k = kepler_with(eph, a_m, n_rad_s, t)?;
    Ok(clock_from(eph, t, &k))
}

/// What the evaluation of a record needs that depends on the record alone (module docs), computed once per
/// record by [`crate::EphemerisStore`] (and per call by a lone [`sat_state`]): the same operations either way,
/// hence the same bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordConstants {
    /// Semi-major axis A = (√A)², m.
    pub a_m: f64,
    /// Corrected mean motion n = √(μ/A³) + Δn, rad/s.
    pub n_rad_s: f64,
    /// √(1 − e²).
    pub sqrt_1me2: f64,
    /// sin ω, cos ω (argument of perigee).
    pub sin_omega: f64,
    /// cos ω.
    pub cos_omega: f64,
    /// sin i₀, cos i₀ (inclination at t_oe).
    pub sin_i0: f64,
    /// cos i₀.
    pub cos_i0: f64,
}

impl RecordConstants {
    /// The constants of `eph` (a record that passed [`validate`]).
    pub fn new(eph: &GpsEphemeris) -> Self {
        let (a_m, n_rad_s) = mean_motion(eph);
        let (sin_omega, cos_omega) = eph.omega_rad.sin_cos();
        let (sin_i0, cos_i0) = eph.i0_rad.sin_cos();
        RecordConstants { a_m, n_rad_s, sqrt_1me2: (1.0 - eph.e * eph.e).sqrt(), sin_omega, cos_omega, sin_i0, cos_i0 }
    }
}

/// A = (√A)² and n = √(μ/A³) + Δn (IS-GPS-200 Table 20-IV).
#[inline]
fn mean_motion(eph: &GpsEphemeris) -> (f64, f64) {
    let a_m = eph.sqrt_a * eph.sqrt_a;
    let n0 = (GM_GPS_M3_S2 / (a_m * a_m * a_m)).sqrt();
    (a_m, n0 + eph.delta_n_rad_s)
}

/// Anomalies at one instant.
#[derive(Debug, Clone, Copy)]
pub(crate) struct KeplerState {
    /// Time from ephemeris reference epoch t_k, s.
    tk_s: f64,
    /// Corrected mean motion n, rad/s.
    n_rad_s: f64,
    /// Semi-major axis A, m.
    a_m: f64,
    /// sin E_k and cos E_k of the eccentric anomaly E_k.
    sin_ek: f64,
    cos_ek: f64,
}

/// Kepler's equation at `t` for a record that already passed [`validate`], with its constants.
pub(crate) fn kepler_validated(eph: &GpsEphemeris, c: &RecordConstants, t: GpsTime) -> Result<KeplerState, OrbitError> {
    kepler_with(eph, c.a_m, c.n_rad_s, t)
}

/// [`kepler_validated`] started from `near` when it is close enough ([`eccentric_anomaly_sin_cos_near`]), else
/// cold-started; returns the cold solution to keep for later starts (`None` when started from `near`).
pub(crate) fn kepler_validated_near(
    eph: &GpsEphemeris,
    c: &RecordConstants,
    t: GpsTime,
    near: Option<&KeplerSolution>,
) -> Result<(KeplerState, Option<KeplerSolution>), OrbitError> {
    kepler_from(eph, c.a_m, c.n_rad_s, t, near)
}

fn kepler_with(eph: &GpsEphemeris, a_m: f64, n_rad_s: f64, t: GpsTime) -> Result<KeplerState, OrbitError> {
    kepler_from(eph, a_m, n_rad_s, t, None).map(|(k, _)| k)
}

/// Kepler's equation at `t`: M_k = M₀ + n t_k, then E_k from `near` ([`eccentric_anomaly_sin_cos_near`]) or
/// cold; the cold solution is returned to be kept.
fn kepler_from(
    eph: &GpsEphemeris,
    a_m: f64,
    n_rad_s: f64,
    t: GpsTime,
    near: Option<&KeplerSolution>,
) -> Result<(KeplerState, Option<KeplerSolution>), OrbitError> {
    // t_k = t − t_oe; GpsTime is continuous across weeks, so no week-crossover fold is needed here.
    let tk_s = seconds_between(t, eph.toe);
    let mk = eph.m0_rad + n_rad_s * tk_s;
    let not_converged = OrbitError::KeplerNotConverged { sat: eph.sat, toe: eph.toe, e: eph.e };
    let (sin_ek, cos_ek, kept) = match near.and_then(|n| eccentric_anomaly_sin_cos_near(mk, eph.e, n)) {
        Some((_, sin_ek, cos_ek)) => (sin_ek, cos_ek, None),
        None => {
            let (ek, sin_ek, cos_ek) = eccentric_anomaly_sin_cos(mk, eph.e).ok_or(not_converged)?;
            (sin_ek, cos_ek, Some(KeplerSolution { mean_anomaly_rad: mk, e: eph.e, ek_rad: ek, sin_ek, cos_ek }))
        }
    };
    Ok((KeplerState { tk_s, n_rad_s, a_m, sin_ek, cos_ek }, kept))
}

fn clock_from(eph: &GpsEphemeris, t: GpsTime, k: &KeplerState) -> (f64, f64) {
    let dt = seconds_between(t, eph.toc);
    let (sin_e, cos_e) = (k.sin_ek, k.cos_ek);
    let e_dot = k.n_rad_s / (1.0 - eph.e * cos_e);
    let rel_s = REL_F_S_PER_SQRT_M * eph.e * eph.sqrt_a * sin_e;
    let rel_rate = REL_F_S_PER_SQRT_M * eph.e * eph.sqrt_a * cos_e * e_dot;
    let bias = eph.af0_s + eph.af1 * dt + eph.af2_per_s * dt * dt + rel_s;
    let drift = eph.af1 + 2.0 * eph.af2_per_s * dt + rel_rate;
    (bias, drift)
}

/// Satellite position, velocity (ECEF at `t`), clock bias and drift at GPS time `t` from one LNAV ephemeris.
///
/// IS-GPS-200 Table 20-IV, step by step (symbols as in the table):
/// A = (√A)², n₀ = √(μ/A³), t_k = t − t_oe, n = n₀ + Δn, M_k = M₀ + n t_k, M_k = E_k − e sin E_k,
/// ν_k = atan2(√(1−e²) sin E_k, cos E_k − e), Φ_k = ν_k + ω,
/// δu_k = c_us sin 2Φ_k + c_uc cos 2Φ_k, δr_k = c_rs sin 2Φ_k + c_rc cos 2Φ_k, δi_k = c_is sin 2Φ_k + c_ic cos 2Φ_k,
/// u_k = Φ_k + δu_k, r_k = A(1 − e cos E_k) + δr_k, i_k = i₀ + δi_k + IDOT t_k,
/// x'_k = r_k cos u_k, y'_k = r_k sin u_k, Ω_k = Ω₀ + (Ω̇ − Ω̇_e) t_k − Ω̇_e t_oe,
/// x_k = x'_k cos Ω_k − y'_k cos i_k sin Ω_k, y_k = x'_k sin Ω_k + y'_k cos i_k cos Ω_k, z_k = y'_k sin i_k.
/// The angles enter through their sines and cosines only, obtained by the identities of the module docs.
///
/// The velocity is the exact time derivative of these expressions (Ė_k = n / (1 − e cos E_k),
/// ν̇_k = Ė_k √(1−e²) / (1 − e cos E_k), and the chain rule through every harmonic correction).
pub fn sat_state(eph: &GpsEphemeris, t: GpsTime) -> Result<SatState, OrbitError> {
    validate(eph)?;
    sat_state_validated(eph, &RecordConstants::new(eph), t)
}

/// [`sat_state`] for a record that already passed [`validate`] (every record of an [`crate::EphemerisStore`]
/// did, when the store was built, and the store's records cannot change), with its constants: the same
/// arithmetic without the checks.
pub(crate) fn sat_state_validated(eph: &GpsEphemeris, c: &RecordConstants, t: GpsTime) -> Result<SatState, OrbitError> {
    let k = kepler_validated(eph, c, t)?;
    Ok(state_from_kepler(eph, c, t, &k))
}

/// The rest of [`sat_state`] once Kepler's equation is solved ([`kepler_validated`] of the same `eph` and `t`):
/// split so that a table of many satellites can solve all their Kepler equations first, then evaluate all
/// their states (independent chains the CPU overlaps; the same arithmetic, the same bits).
#[inline]
pub(crate) fn state_from_kepler(eph: &GpsEphemeris, c: &RecordConstants, t: GpsTime, k: &KeplerState) -> SatState {
    state_from_kepler_near(eph, c, t, k, None).0
}

/// Largest |Ω_k − Ω_a|, rad, for which [`state_from_kepler_near`] turns the kept (sin Ω_a, cos Ω_a) instead of
/// calling the library (≈ 40 s of the node's rate in the Earth-fixed frame, 7.3·10⁻⁵ rad/s).
pub const NODE_NEAR_MAX_RAD: f64 = 0.003;

/// A library evaluation of the node's sine and cosine, kept to turn later ones from ([`state_from_kepler_near`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NodeSinCos {
    /// Longitude of the ascending node Ω_k, rad.
    pub(crate) omega_rad: f64,
    pub(crate) sin: f64,
    pub(crate) cos: f64,
}

/// [`state_from_kepler`] with the node's sin/cos from `node_near` (Ω_a and its sin/cos), a library evaluation
/// kept from an earlier epoch, by angle addition with [`step_sin_cos`] of Ω_k − Ω_a when that is within
/// [`NODE_NEAR_MAX_RAD`] (an ulp or two of the unit circle, ≈ 5·10⁻⁹ m on the orbit radius); else the library's.
/// Also returns Ω_k with its sin/cos when the library evaluated them (to keep).
#[inline]
pub(crate) fn state_from_kepler_near(
    eph: &GpsEphemeris,
    c: &RecordConstants,
    t: GpsTime,
    k: &KeplerState,
    node_near: Option<&NodeSinCos>,
) -> (SatState, Option<NodeSinCos>) {
    let e = eph.e;
    let (sin_e, cos_e) = (k.sin_ek, k.cos_ek);
    let one_minus_ecos = 1.0 - e * cos_e;
    let sqrt_1me2 = c.sqrt_1me2;
    // sin ν, cos ν (true anomaly) from E; Φ = ν + ω and 2Φ by angle addition (module docs).
    let inv = 1.0 / one_minus_ecos;
    let (sin_nu, cos_nu) = (sqrt_1me2 * sin_e * inv, (cos_e - e) * inv);
    let (sp, cp) = add_angle((sin_nu, cos_nu), (c.sin_omega, c.cos_omega));
    let (s2p, c2p) = (2.0 * sp * cp, (cp - sp) * (cp + sp));

    let du = eph.cus_rad * s2p + eph.cuc_rad * c2p;
    let dr = eph.crs_m * s2p + eph.crc_m * c2p;
    let di = eph.cis_rad * s2p + eph.cic_rad * c2p;
    let r = k.a_m * one_minus_ecos + dr;

    // Rates.
    let e_dot = k.n_rad_s / one_minus_ecos;
    let nu_dot = e_dot * sqrt_1me2 / one_minus_ecos;
    let u_dot = nu_dot * (1.0 + 2.0 * (eph.cus_rad * c2p - eph.cuc_rad * s2p));
    let r_dot = k.a_m * e * sin_e * e_dot + 2.0 * nu_dot * (eph.crs_m * c2p - eph.crc_m * s2p);
    let inc_dot = eph.idot_rad_s + 2.0 * nu_dot * (eph.cis_rad * c2p - eph.cic_rad * s2p);

    // u = Φ + δu, i = i₀ + (δi + IDOT t_k): small corrections added to known sines and cosines.
    let (su, cu) = add_angle((sp, cp), small_angle_sin_cos(du));
    let (si, ci) = add_angle((c.sin_i0, c.cos_i0), small_angle_sin_cos(di + eph.idot_rad_s * k.tk_s));
    let xp = r * cu;
    let yp = r * su;
    let xp_dot = r_dot * cu - r * u_dot * su;
    let yp_dot = r_dot * su + r * u_dot * cu;

    let omega_k_dot = eph.omega_dot_rad_s - EARTH_ROTATION_RAD_S;
    let omega_k = eph.omega0_rad + omega_k_dot * k.tk_s - EARTH_ROTATION_RAD_S * eph.toe.tow_s();
    let (so, co, kept) = match node_near {
        Some(a) if (omega_k - a.omega_rad).abs() <= NODE_NEAR_MAX_RAD => {
            let (so, co) = add_angle((a.sin, a.cos), step_sin_cos(omega_k - a.omega_rad));
            (so, co, None)
        }
        _ => {
            let (so, co) = omega_k.sin_cos();
            (so, co, Some(NodeSinCos { omega_rad: omega_k, sin: so, cos: co }))
        }
    };

    let x = xp * co - yp * ci * so;
    let y = xp * so + yp * ci * co;
    let z = yp * si;

    let vx = xp_dot * co - yp_dot * ci * so + yp * si * so * inc_dot - omega_k_dot * y;
    let vy = xp_dot * so + yp_dot * ci * co - yp * si * co * inc_dot + omega_k_dot * x;
    let vz = yp_dot * si + yp * ci * inc_dot;

    let (clock_bias_s, clock_drift) = clock_from(eph, t, k);
    let state =
        SatState { sat: eph.sat, pos_m: Ecef::new(x, y, z), vel_m_s: Ecef::new(vx, vy, vz), clock_bias_s, clock_drift };
    (state, kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Started from a kept cold solution up to [`NEAR_START_MAX_RAD`] away (1 s steps of mean motion, a new cold
    /// solution kept when the last is too far), Kepler's equation gives the cold start's E to 10⁻¹⁴ rad and sin E,
    /// cos E to 4·10⁻¹⁵ (two ulps of M ≤ 8 rad: the cold start's own reduction of M rounds so), for GPS
    /// eccentricities over whole orbits; a start too far away or of another
    /// eccentricity is refused.
    #[test]
    fn near_start_gives_the_cold_solution() {
        let n = 1.458e-4;
        let mut near_starts = 0;
        for e in [0.0, 0.004, 0.012, 0.03] {
            for m_start in [-3.0, -0.1, 0.0, 1.0, 3.1, 7.5] {
                let mut kept: Option<KeplerSolution> = None;
                for k in 0..3600 {
                    let m = m_start + n * k as f64;
                    let (e0, s0, c0) = eccentric_anomaly_sin_cos(m, e).unwrap();
                    let (ek, s, c) = match kept.as_ref().and_then(|near| eccentric_anomaly_sin_cos_near(m, e, near)) {
                        Some(v) => {
                            near_starts += 1;
                            v
                        }
                        None => {
                            kept = Some(KeplerSolution { mean_anomaly_rad: m, e, ek_rad: e0, sin_ek: s0, cos_ek: c0 });
                            (e0, s0, c0)
                        }
                    };
                    // the near start keeps the branch of the unreduced M; the cold one reduces M to [−π, π)
                    let turns = ((ek - e0) / std::f64::consts::TAU).round();
                    assert!((ek - e0 - turns * std::f64::consts::TAU).abs() < 1e-14, "e {e} M {m}: {ek} vs {e0}");
                    assert!(
                        (s - s0).abs() < 4e-15 && (c - c0).abs() < 4e-15,
                        "e {e} M {m}: ({s}, {c}) vs ({s0}, {c0})"
                    );
                }
            }
        }
        assert!(near_starts > 20 * 3600, "{near_starts} near starts");
        let near = KeplerSolution { mean_anomaly_rad: 1.0, e: 0.01, ek_rad: 1.0085, sin_ek: 0.846, cos_ek: 0.533 };
        assert!(eccentric_anomaly_sin_cos_near(1.0 + 2.0 * NEAR_START_MAX_RAD, 0.01, &near).is_none());
        assert!(eccentric_anomaly_sin_cos_near(1.001, 0.02, &near).is_none());
        assert!(eccentric_anomaly_sin_cos_near(f64::NAN, 0.01, &near).is_none());
    }
    use rtkwave_core::SatId;

    /// A circular, unperturbed orbit: the algorithm must reduce to textbook geometry.
    fn circular() -> GpsEphemeris {
        let toe = GpsTime::from_week_tow(1575, 345_600.0);
        GpsEphemeris {
            sat: SatId::gps(1),
            toc: toe,
            af0_s: 1e-4,
            af1: 1e-11,
            af2_per_s: 0.0,
            iode: 1,
            iodc: 1,
            crs_m: 0.0,
            delta_n_rad_s: 0.0,
            m0_rad: 0.0,
            cuc_rad: 0.0,
            e: 0.0,
            cus_rad: 0.0,
            sqrt_a: 5153.7,
            toe,
            cic_rad: 0.0,
            omega0_rad: 1.0,
            cis_rad: 0.0,
            i0_rad: 0.3 * std::f64::consts::PI,
            crc_m: 0.0,
            omega_rad: 0.0,
            omega_dot_rad_s: 0.0,
            idot_rad_s: 0.0,
            health: 0,
            tgd_s: 0.0,
            ura_m: 2.0,
            fit_interval_h: 4.0,
        }
    }

    #[test]
    fn kepler_equation_solution_satisfies_the_equation() {
        for &e in &[0.0, 0.01, 0.3, 0.85] {
            for i in 0..50 {
                let m = -7.0 + i as f64 * 0.3;
                let ek = eccentric_anomaly(m, e).unwrap();
                let resid = (ek - e * ek.sin() - m).rem_euclid(std::f64::consts::TAU);
                assert!(resid.min(std::f64::consts::TAU - resid) < 1e-13, "e {e} m {m}");
            }
        }
    }

    /// The accepted iterate (by either stopping rule of `kepler_newton`) is Newton's fixed point with library
    /// sin/cos to 10⁻¹⁵ rad, and its sin/cos are those of E to 10⁻¹⁵, over GPS eccentricities and whole orbits.
    #[test]
    fn kepler_iterate_is_the_converged_root() {
        for &e in &[0.0, 0.002, 0.01, 0.02, 0.03] {
            for i in 0..2000 {
                let m = -3.14 + i as f64 * 0.00314;
                let (ek, s, c) = eccentric_anomaly_sin_cos(m, e).unwrap();
                let mut r = m;
                for _ in 0..50 {
                    r -= (r - e * r.sin() - m) / (1.0 - e * r.cos());
                }
                assert!((ek - r).abs() < 1e-15, "e {e} M {m}: {ek} vs {r}");
                assert!((s - ek.sin()).abs() < 1e-15 && (c - ek.cos()).abs() < 1e-15, "e {e} M {m}");
            }
        }
    }

    #[test]
    fn circular_orbit_geometry() {
        let eph = circular();
        let a = eph.sqrt_a * eph.sqrt_a;
        let n = (GM_GPS_M3_S2 / (a * a * a)).sqrt();
        // At toe, u = 0: the satellite is at the ascending node, longitude Ω0 − ω_e toe in ECEF, z = 0.
        let s = sat_state(&eph, eph.toe).unwrap();
        let lon = eph.omega0_rad - EARTH_ROTATION_RAD_S * eph.toe.tow_s();
        assert!((s.pos_m - Ecef::new(a * lon.cos(), a * lon.sin(), 0.0)).norm() < 1e-6);
        // Inertial speed is n·A; in ECEF the Earth-rotation term −ω_e × r is added.
        let inertial = s.vel_m_s + Ecef::new(0.0, 0.0, EARTH_ROTATION_RAD_S).cross(&s.pos_m);
        assert!((inertial.norm() - n * a).abs() < 1e-6);
        // A quarter of the period later, u = π/2: z = A sin i.
        let q = sat_state(&eph, eph.toe.add_s(std::f64::consts::FRAC_PI_2 / n)).unwrap();
        assert!((q.pos_m.z - a * eph.i0_rad.sin()).abs() < 1e-3);
        assert!((q.pos_m.norm() - a).abs() < 1e-6);
        // No relativistic term on a circular orbit.
        assert!((s.clock_bias_s - 1e-4).abs() < 1e-18);
        assert!((s.clock_drift - 1e-11).abs() < 1e-22);
    }

    #[test]
    fn relativistic_term_magnitude() {
        // Δt_r = F e √A sin E: for e = 0.01 at E = 90° it is −4.4428e-10 · 0.01 · 5153.7 ≈ −22.9 ns.
        let mut eph = circular();
        eph.e = 0.01;
        eph.af0_s = 0.0;
        eph.af1 = 0.0;
        // Choose M0 so that E = π/2 at toe: M = E − e sin E.
        eph.m0_rad = std::f64::consts::FRAC_PI_2 - 0.01;
        let (b, _) = clock_at(&eph, eph.toe).unwrap();
        assert!((b - REL_F_S_PER_SQRT_M * 0.01 * 5153.7).abs() < 1e-15);
        assert!((b + 22.897e-9).abs() < 0.01e-9);
    }

    /// IS-GPS-200 Table 20-IV as written (library sin/cos of every angle, ν by atan2, Kepler by Newton with a
    /// library sin/cos per iterate): the reference the identities of the module docs are checked against.
    fn table_as_written(eph: &GpsEphemeris, t: GpsTime) -> Ecef {
        let a = eph.sqrt_a * eph.sqrt_a;
        let n = (GM_GPS_M3_S2 / (a * a * a)).sqrt() + eph.delta_n_rad_s;
        let tk = seconds_between(t, eph.toe);
        let m = eph.m0_rad + n * tk;
        let mut ek = m;
        for _ in 0..50 {
            ek -= (ek - eph.e * ek.sin() - m) / (1.0 - eph.e * ek.cos());
        }
        let nu = ((1.0 - eph.e * eph.e).sqrt() * ek.sin()).atan2(ek.cos() - eph.e);
        let phi = nu + eph.omega_rad;
        let (s2, c2) = (2.0 * phi).sin_cos();
        let u = phi + eph.cus_rad * s2 + eph.cuc_rad * c2;
        let r = a * (1.0 - eph.e * ek.cos()) + eph.crs_m * s2 + eph.crc_m * c2;
        let i = eph.i0_rad + eph.cis_rad * s2 + eph.cic_rad * c2 + eph.idot_rad_s * tk;
        let (xp, yp) = (r * u.cos(), r * u.sin());
        let om =
            eph.omega0_rad + (eph.omega_dot_rad_s - EARTH_ROTATION_RAD_S) * tk - EARTH_ROTATION_RAD_S * eph.toe.tow_s();
        Ecef::new(xp * om.cos() - yp * i.cos() * om.sin(), xp * om.sin() + yp * i.cos() * om.cos(), yp * i.sin())
    }

    /// The trigonometric identities (module docs) against the table as written, over real and varied records and
    /// the whole fit interval: within the f64 rounding of a 2.66·10⁷ m radius (a few 10⁻⁸ m).
    #[test]
    fn identities_match_the_table_as_written() {
        let mut worst: f64 = 0.0;
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for k in 0..400 {
            let mut eph = if k % 2 == 0 { crate::test_support::g06_0400() } else { crate::test_support::g06_0600() };
            eph.e = 0.03 * next();
            eph.m0_rad = std::f64::consts::PI * (2.0 * next() - 1.0);
            eph.omega_rad = std::f64::consts::PI * (2.0 * next() - 1.0);
            eph.omega0_rad = std::f64::consts::PI * (2.0 * next() - 1.0);
            eph.i0_rad = 0.9 + 0.2 * next();
            let t = eph.toe.add_s((7200.0 * (2.0 * next() - 1.0)).round());
            let d = (sat_state(&eph, t).unwrap().pos_m - table_as_written(&eph, t)).norm();
            worst = worst.max(d);
        }
        eprintln!("identities vs table as written: worst {worst:.3e} m");
        assert!(worst < 5e-8, "worst {worst:e} m");
    }

    /// The Taylor sin/cos of Kepler's steps against the library, within 2 ulps over the range they serve.
    #[test]
    fn step_sin_cos_is_within_ulps_of_libm() {
        for k in 0..=50_000 {
            let theta = STEP_TAYLOR_RAD * (k as f64 / 50_000.0) * if k % 2 == 0 { 1.0 } else { -1.0 } * 0.999_999;
            let (s, c) = step_sin_cos(theta);
            let (s0, c0) = theta.sin_cos();
            assert!((s - s0).abs() <= 2.0 * f64::EPSILON * s0.abs().max(f64::MIN_POSITIVE), "sin({theta:e})");
            assert!((c - c0).abs() <= 2.0 * f64::EPSILON, "cos({theta:e})");
        }
        assert_eq!(step_sin_cos(0.5), 0.5f64.sin_cos());
    }

    /// `add_seconds` is `add_s`, nanosecond for nanosecond: random and half-way arguments of both signs, tiny,
    /// large (the `add_s` path) and NaN.
    #[test]
    fn add_seconds_is_add_s() {
        let t = GpsTime::from_week_tow(1575, 363_600.0);
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut cases = vec![0.0, -0.0, 0.5e-9, -0.5e-9, 1.5e-9, -2.5e-9, 4e6, -4e6, 1e7, f64::NAN];
        for _ in 0..200_000 {
            let r = next();
            let scale = [1e-9, 1e-6, 1e-3, 0.08, 1.0, 1e3, 1e6][(r % 7) as usize];
            let v = ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * scale;
            cases.push(v);
            cases.push(((r >> 20) % 2_000_000) as f64 * 0.5e-9 - 0.5e-3);
        }
        for v in cases {
            assert_eq!(add_seconds(t, v), t.add_s(v), "{v:e}");
        }
    }

    #[test]
    fn rejects_corrupt_records() {
        let mut eph = circular();
        eph.sqrt_a = f64::NAN;
        assert!(matches!(sat_state(&eph, eph.toe), Err(OrbitError::InvalidEphemeris { .. })));
        let mut eph = circular();
        eph.e = 1.5;
        assert!(matches!(sat_state(&eph, eph.toe), Err(OrbitError::InvalidEphemeris { .. })));
    }
}
