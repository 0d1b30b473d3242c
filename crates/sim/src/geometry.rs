//! Satellite geometry: the source of satellite states (a trait) and the light-time (emission-time)
//! solution with the Earth-rotation (Sagnac) correction.
//!
//! Light time: for a reception at true GPS time t_r at receiver position x_r(t_r), the emission time
//! t_e = t_r − τ solves c·τ = |R_z(ω_E τ)·x_s(t_e) − x_r(t_r)|, where x_s is ECEF at t_e and
//! R_z(θ) = [[cos θ, sin θ, 0], [−sin θ, cos θ, 0], [0, 0, 1]] turns it into the ECEF frame of the reception
//! instant (Misra & Enge 2006 §5.1.2; IS-GPS-200 §20.3.3.4.3.4). Fixed-point iteration; it contracts by
//! |v_s|/c ≈ 1e-5 per pass, so four passes reach the f64 floor.

use crate::SimError;
use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, SPEED_OF_LIGHT_M_S};
use rtkwave_core::{Ecef, GpsTime, SatId, SatState};
use rtkwave_orbit::{broadcast, EphemerisStore};

/// Where satellite states come from. Implemented with the IS-GPS-200 broadcast-orbit algorithm of
/// `rtkwave-orbit` over a set of ephemerides ([`BroadcastOrbits`]); tests may plug in other sources.
pub trait SatelliteSource {
    /// The satellites this source knows, sorted.
    fn satellites(&self) -> Vec<SatId>;
    /// The state at GPS time `t`: ECEF position and velocity of the instant `t`, clock bias (with the
    /// relativistic term) and drift.
    fn state(&self, sat: SatId, t: GpsTime) -> Result<SatState, SimError>;
    /// Group delay T_GD of the record in use at `t`, s (L1 C/A clock = bias − T_GD, L2 P = bias − γ T_GD,
    /// IS-GPS-200 §20.3.3.3.3.2).
    fn group_delay_s(&self, sat: SatId, t: GpsTime) -> Result<f64, SimError>;
}

/// Broadcast ephemerides evaluated with the IS-GPS-200 user algorithm (`rtkwave-orbit`), record selected
/// by `rtkwave_orbit::EphemerisStore` (nearest healthy t_oe within the fit interval).
#[derive(Debug, Clone)]
pub struct BroadcastOrbits {
    store: EphemerisStore,
}

impl BroadcastOrbits {
    /// From ephemeris records (invalid ones are dropped by the store).
    pub fn new(records: Vec<rtkwave_core::GpsEphemeris>) -> Self {
        BroadcastOrbits { store: EphemerisStore::new(records) }
    }
    /// The underlying store.
    pub fn store(&self) -> &EphemerisStore {
        &self.store
    }
}

impl SatelliteSource for BroadcastOrbits {
    fn satellites(&self) -> Vec<SatId> {
        let mut v: Vec<SatId> = self.store.satellites().collect();
        v.sort();
        v.dedup();
        v
    }
    fn state(&self, sat: SatId, t: GpsTime) -> Result<SatState, SimError> {
        let eph = self.store.select(sat, t).map_err(|_| SimError::NoEphemeris { sat, time: t })?;
        broadcast::sat_state(eph, t).map_err(|e| SimError::Geometry(format!("{sat} at {t}: {e}")))
    }
    fn group_delay_s(&self, sat: SatId, t: GpsTime) -> Result<f64, SimError> {
        Ok(self.store.select(sat, t).map_err(|_| SimError::NoEphemeris { sat, time: t })?.tgd_s)
    }
}

/// The solved line of sight of one satellite at one reception.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightTime {
    /// Geometric range |R_z(ω_E τ) x_s(t_e) − x_r(t_r)|, m.
    pub range_m: f64,
    /// Range rate dρ/dt_r, m/s.
    pub range_rate_m_s: f64,
    /// Flight time τ, s.
    pub flight_time_s: f64,
    /// Satellite position at emission in the ECEF frame of the reception instant, m.
    pub sat_pos_m: Ecef,
    /// Unit vector receiver → satellite (ECEF of the reception instant).
    pub unit_los: Ecef,
    /// Satellite clock bias at emission (relativistic term included, no T_GD), s.
    pub sat_clock_s: f64,
    /// Satellite clock drift, s/s.
    pub sat_clock_drift: f64,
}

/// Rotation R_z(θ)·v (the frame turning by θ about z).
fn rotate_z(v: &Ecef, theta_rad: f64) -> Ecef {
    let (s, c) = theta_rad.sin_cos();
    Ecef::new(c * v.x + s * v.y, -s * v.x + c * v.y, v.z)
}

/// Solves the light-time equation for a reception at `t_rx + rx_offset_s` (`t_rx` on the nanosecond grid,
/// the f64 offset carries the sub-nanosecond part) by a receiver at `rx_pos_m` moving with `rx_vel_m_s`.
///
/// The satellite state is taken at the nanosecond nearest the emission time and moved to the exact time
/// along its velocity (|Δt| ≤ 0.5 ns: the neglected acceleration term is below 1e-18 m).
/// Range rate: ρ̇ = ê·(v_s − v_r)/(1 + ê·v_s/c) (differentiating ρ = |x_s(t_r − τ) − x_r(t_r)| with
/// dτ/dt_r = ρ̇/c; the turn of the Sagnac rotation, ω_E·dτ/dt ≈ 2e-10 rad/s, is neglected).
pub fn solve_light_time(
    source: &dyn SatelliteSource,
    sat: SatId,
    t_rx: GpsTime,
    rx_offset_s: f64,
    rx_pos_m: &Ecef,
    rx_vel_m_s: &Ecef,
) -> Result<LightTime, SimError> {
    let mut tau = 0.075;
    for _ in 0..10 {
        let dt_rel = rx_offset_s - tau;
        let t_e = t_rx.add_s(dt_rel);
        let frac = dt_rel - t_e.diff_s(t_rx);
        let st = source.state(sat, t_e)?;
        let pos = st.pos_m + st.vel_m_s * frac;
        let rot = rotate_z(&pos, EARTH_ROTATION_RAD_S * tau);
        let d = rot - rx_pos_m;
        let range = d.norm();
        let new_tau = range / SPEED_OF_LIGHT_M_S;
        let converged = (new_tau - tau).abs() < 1e-16;
        tau = new_tau;
        if converged {
            // Re-evaluate at the converged τ so that position, clock and range are consistent.
            let dt_rel = rx_offset_s - tau;
            let t_e = t_rx.add_s(dt_rel);
            let frac = dt_rel - t_e.diff_s(t_rx);
            let st = source.state(sat, t_e)?;
            let pos = rotate_z(&(st.pos_m + st.vel_m_s * frac), EARTH_ROTATION_RAD_S * tau);
            let vel = rotate_z(&st.vel_m_s, EARTH_ROTATION_RAD_S * tau);
            let d = pos - rx_pos_m;
            let range = d.norm();
            let e = d / range;
            let es = e.dot(&vel);
            let range_rate = (es - e.dot(rx_vel_m_s)) / (1.0 + es / SPEED_OF_LIGHT_M_S);
            return Ok(LightTime {
                range_m: range,
                range_rate_m_s: range_rate,
                flight_time_s: range / SPEED_OF_LIGHT_M_S,
                sat_pos_m: pos,
                unit_los: e,
                sat_clock_s: st.clock_bias_s + st.clock_drift * frac,
                sat_clock_drift: st.clock_drift,
            });
        }
    }
    Err(SimError::LightTime { sat, time: t_rx })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constellation::NominalConstellation;
    use rtkwave_core::Geodetic;

    fn nominal() -> (NominalConstellation, BroadcastOrbits, GpsTime) {
        let c = NominalConstellation { semi_major_axis_m: 26_561_760.0, inclination_rad: 55f64.to_radians() };
        let t = GpsTime::from_calendar(2024, 6, 24, 12, 0, 0.0).unwrap();
        let src = BroadcastOrbits::new(c.ephemerides(t, t.add_s(3600.0), 7200.0));
        (c, src, t)
    }

    #[test]
    fn ephemerides_reproduce_the_circular_orbits() {
        // The IS-GPS-200 evaluation of the generated records equals the §6.1 circular-orbit model.
        let (c, src, t0) = nominal();
        for k in 0..7 {
            let t = t0.add_s(k as f64 * 600.0 + 0.3);
            for i in 0..24 {
                let st = src.state(NominalConstellation::sat(i), t).unwrap();
                let p = c.circular_position(i, t);
                // Both routes evaluate n·(t − t₀) ≈ 1.4e5 rad in f64 (resolution ≈ 3e-11 rad ≈ 0.8 mm at the
                // orbit radius), so they agree to the millimetre, not better.
                assert!((st.pos_m - p).norm() < 2e-3, "slot {i} t+{k}: {} m", (st.pos_m - p).norm());
                assert!((st.pos_m.norm() - 26_561_760.0).abs() < 1e-4);
                assert_eq!(st.clock_bias_s, 0.0);
                // Velocity against a central difference of the circular model over ±5 s (truncation
                // n²|v|h²/6 ≈ 3e-4 m/s, position resolution 1.6 mm / 10 s).
                let v = (c.circular_position(i, t.add_s(5.0)) - c.circular_position(i, t.add_s(-5.0))) / 10.0;
                assert!((st.vel_m_s - v).norm() < 1e-3, "slot {i}: {}", (st.vel_m_s - v).norm());
            }
        }
    }

    #[test]
    fn light_time_satisfies_its_equation_and_sagnac() {
        let (c, src, t) = nominal();
        let rx = Geodetic::from_degrees(-22.12, -51.41, 430.0).to_ecef();
        let zero = Ecef::zeros();
        for i in 0..24 {
            let sat = NominalConstellation::sat(i);
            let lt = solve_light_time(&src, sat, t, 0.0, &rx, &zero).unwrap();
            // Residual of c·τ = |R(ωτ) x_s(t − τ) − x_r| with the independent circular model.
            let tau = lt.flight_time_s;
            let xs = c.circular_position(i, t.add_s(-tau));
            let rot = rotate_z(&xs, EARTH_ROTATION_RAD_S * tau);
            assert!(((rot - rx).norm() - lt.range_m).abs() < 2e-3, "slot {i}");
            // The Sagnac term to first order: ρ − |x_s − x_r| ≈ ω/c (x_s y_r − y_s x_r) (≤ ~40 m); the
            // second-order terms are (ωτ|x_s|)²/2ρ ≈ 0.5 mm, hence the 2 mm bound.
            let plain = (lt.sat_pos_m - rx).norm();
            let unrot = rotate_z(&lt.sat_pos_m, -EARTH_ROTATION_RAD_S * tau);
            let sagnac = EARTH_ROTATION_RAD_S / SPEED_OF_LIGHT_M_S * (unrot.x * rx.y - unrot.y * rx.x);
            let direct = (unrot - rx).norm();
            assert!((plain - direct - sagnac).abs() < 2e-3, "slot {i}: {} vs {}", plain - direct, sagnac);
            // Range rate against a numerical derivative of the light-time range (±0.5 s).
            let a = solve_light_time(&src, sat, t, -0.5, &rx, &zero).unwrap();
            let b = solve_light_time(&src, sat, t, 0.5, &rx, &zero).unwrap();
            assert!((b.range_m - a.range_m - lt.range_rate_m_s).abs() < 1e-3, "slot {i}");
        }
    }
}
