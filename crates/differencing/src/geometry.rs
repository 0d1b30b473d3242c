//! Receiver–satellite geometry at one receiver's own epoch: emission time, Earth-rotation (Sagnac) correction,
//! geometric range, line of sight, elevation, and the receiver clock estimated from the code.
//!
//! # Timing (what is computed at which time)
//!
//! A receiver time-tags an epoch `t_tag` on its own clock; the true (GPST) reception time is
//! `t_rx = t_tag − δt_r` with the receiver clock bias δt_r (milliseconds for receivers that steer by millisecond
//! jumps; the two glab UPC receivers differ by up to ~4 ms and UPC2 jumps by ~5 ms at 05:27:28). Each
//! receiver's geometry is computed at **its own** true times:
//!
//! 1. Emission time from the receiver's own pseudorange P (IS-GPS-200 §20.3.3.3.3.1, RTKLIB `satposs`):
//!    `t_tx = t_tag − P/c − δt^s(t_tx)`. Because `P = c(t_rx − t_tx) + c(δt_r − δt^s) + I + T + ε`, this equals
//!    the true `t_rx − τ` (τ the light time) up to (I + T + ε)/c, i.e. tens of ns, which moves the satellite by
//!    < 0.2 mm and the range by < 30 µm. It therefore needs no prior receiver clock, and a 4 ms tag mismatch
//!    or a 5 ms clock jump (which would otherwise cost range-rate × 4 ms ≈ 3 m) is absorbed exactly.
//!    The source is evaluated at `t_tag − P/c`, then again at `t_tx` once the satellite clock is known.
//! 2. Earth rotation during the flight (IS-GPS-200 §20.3.3.4.3.4): the satellite position, Earth-fixed at
//!    `t_tx`, is rotated about Z by θ = ω_E τ into the frame of `t_rx`, with τ = ρ/c iterated until a pass moves
//!    τ by less than 10⁻¹² s (`rtkwave_orbit::emission::FLIGHT_TIME_TOL_S`; two passes for GNSS geometry, at
//!    most three): each pass contracts the error by ω_E·|r_sat|/c ≈ 10⁻⁵, so the range is within ≈ 4·10⁻⁹ m of
//!    the fixed point (three fixed passes before: 1 k instructions per epoch more, the same ranges to an ulp).
//! 3. The model of an undifferenced observable is `ρ − c·δt^s(t_tx)`; the receiver clock term c·δt_r is
//!    common to all satellites of the receiver and cancels in the double differences.
//! 4. The receiver clock is then estimated (reported, and used for true times in the Doppler slip test and for
//!    the epoch's true time) as δt_r = median_s (P_s − ρ_s + c δt^s_s) / c, whose error (the common
//!    atmospheric delay, ~10–100 ns) does not enter the geometry.
//!
//! [`ReceiverFrame::satellite_with`] computes one satellite; [`emitted`] (step 1), [`ReceiverFrame::sagnac`]
//! (step 2) and [`ReceiverFrame::finish_all`] (steps 2 and the angles for many satellites, by loop fission)
//! are the same arithmetic split so that a receiver's satellites are computed stage by stage.
//!
//! No tropospheric or ionospheric model is applied: the layer is meant for short baselines where both cancel in
//! the double differences to well below a centimetre.

use nalgebra::{Matrix3, Vector3};
use rtkwave_core::constants::{EARTH_ROTATION_RAD_S, SPEED_OF_LIGHT_M_S};
use rtkwave_core::coords::ecef_to_enu_rotation;
use rtkwave_core::{Ecef, Geodetic, GpsTime, SatId};
use rtkwave_orbit::emission::FLIGHT_TIME_TOL_S;

use crate::source::SatelliteSource;

/// The geometry of one satellite seen from one receiver at one epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SatGeometry {
    /// Satellite.
    pub sat: SatId,
    /// True emission time, GPST.
    pub t_emission: GpsTime,
    /// Satellite position rotated into the Earth-fixed frame of the reception epoch, m.
    pub sat_pos_m: Ecef,
    /// Satellite clock bias at emission (with the relativistic term), s.
    pub sat_clock_s: f64,
    /// Geometric range |r^s − r_r| (Sagnac-corrected), m.
    pub range_m: f64,
    /// Unit line-of-sight vector from the receiver to the satellite, ECEF.
    pub los: Vector3<f64>,
    /// Elevation at the receiver, rad.
    pub elevation_rad: f64,
    /// sin of the elevation: the up component of the unit line of sight (of which `elevation_rad` is the asin).
    pub sin_elevation: f64,
    /// Azimuth at the receiver (from north, clockwise), rad.
    pub azimuth_rad: f64,
    /// The pseudorange used for the emission time, m.
    pub pseudorange_m: f64,
}

impl SatGeometry {
    /// The model of an undifferenced observable without receiver clock and ambiguity: ρ − c·δt^s, m.
    pub fn model_m(&self) -> f64 {
        self.range_m - SPEED_OF_LIGHT_M_S * self.sat_clock_s
    }
}

/// Rotates an Earth-fixed position by the Earth's rotation during `tau_s` (IS-GPS-200 §20.3.3.4.3.4):
/// the position in the frame of the later (reception) epoch.
#[inline]
pub fn earth_rotation(pos_m: &Ecef, tau_s: f64) -> Ecef {
    // Taylor polynomials for the tiny angle (≈ 5·10⁻⁶ rad), within an ulp of libm's sin_cos and far cheaper.
    let (s, c) = rtkwave_orbit::emission::small_angle_sin_cos(EARTH_ROTATION_RAD_S * tau_s);
    Vector3::new(c * pos_m.x + s * pos_m.y, -s * pos_m.x + c * pos_m.y, pos_m.z)
}

/// One receiver's position with its local frame, computed once per epoch.
#[derive(Debug, Clone, Copy)]
pub struct ReceiverFrame {
    /// Position, ECEF m.
    pub pos_m: Ecef,
    /// ECEF → ENU rotation at the position.
    pub enu: Matrix3<f64>,
}

impl ReceiverFrame {
    /// The frame at `pos_m` (geodetic conversion and rotation matrix).
    pub fn new(pos_m: Ecef) -> Self {
        ReceiverFrame { pos_m, enu: ecef_to_enu_rotation(&Geodetic::from_ecef(&pos_m)) }
    }

    /// Geometry of `sat` for a receiver epoch tagged `t_tag` with pseudorange `pseudorange_m`, from `source`
    /// with its ephemeris record chosen at `t_select` (module docs, steps 1–2; [`SatelliteSource`]). `None`
    /// when the source has no state, or the result is not finite.
    pub fn satellite<S: SatelliteSource + ?Sized>(
        &self,
        source: &S,
        sat: SatId,
        t_tag: GpsTime,
        pseudorange_m: f64,
        t_select: GpsTime,
    ) -> Option<SatGeometry> {
        self.satellite_with(source, sat, t_tag, pseudorange_m, t_select, true)
    }

    /// [`Self::satellite`], with the azimuth (an `atan2`) only when `with_azimuth`; NaN otherwise.
    pub fn satellite_with<S: SatelliteSource + ?Sized>(
        &self,
        source: &S,
        sat: SatId,
        t_tag: GpsTime,
        pseudorange_m: f64,
        t_select: GpsTime,
        with_azimuth: bool,
    ) -> Option<SatGeometry> {
        let mut g = emitted(source, sat, t_tag, pseudorange_m, t_select)?;
        (g.sat_pos_m, g.range_m) = self.sagnac(&g.sat_pos_m);
        self.finish(g, with_azimuth)
    }

    /// Step 2 of the module docs: the satellite position `sat_at_emission_m` (Earth-fixed at emission) rotated
    /// into the frame of the reception, and the range to it, m: fixed-point passes τ = ρ/c from the unrotated
    /// range until a pass moves ρ by less than c·[`FLIGHT_TIME_TOL_S`] (at most three passes).
    #[inline]
    pub fn sagnac(&self, sat_at_emission_m: &Ecef) -> (Ecef, f64) {
        let mut rot = *sat_at_emission_m;
        let mut range = (rot - self.pos_m).norm();
        for _ in 0..3 {
            rot = earth_rotation(sat_at_emission_m, range / SPEED_OF_LIGHT_M_S);
            let next = (rot - self.pos_m).norm();
            let converged = (next - range).abs() < SPEED_OF_LIGHT_M_S * FLIGHT_TIME_TOL_S;
            range = next;
            if converged {
                break;
            }
        }
        (rot, range)
    }

    /// The geometry of `g` (from [`emitted`], its position and range set by [`Self::sagnac`]): line of
    /// sight, elevation, azimuth when `with_azimuth` (NaN otherwise); `None` when not finite.
    #[inline]
    fn finish(&self, mut g: SatGeometry, with_azimuth: bool) -> Option<SatGeometry> {
        let range = g.range_m;
        let los = (g.sat_pos_m - self.pos_m) / range;
        let enu = self.enu * los;
        g.los = los;
        g.sin_elevation = enu.z.clamp(-1.0, 1.0);
        g.elevation_rad = g.sin_elevation.asin();
        let mut azimuth_rad = if with_azimuth { enu.x.atan2(enu.y) } else { f64::NAN };
        if azimuth_rad < 0.0 {
            azimuth_rad += std::f64::consts::TAU;
        }
        g.azimuth_rad = azimuth_rad;
        (range.is_finite() && los.iter().all(|v| v.is_finite()) && g.sat_clock_s.is_finite()).then_some(g)
    }

    /// [`Self::satellite_with`] for many satellites at once, in three passes over `out` (loop fission: the
    /// source lookups, then the Sagnac iterations of all satellites, then the angles), so that the CPU
    /// overlaps the satellites' independent chains of square roots, divisions and libm calls instead of
    /// running one satellite's whole chain at a time. The same arithmetic per satellite, so the same bits as
    /// `satellite_with`. `out` must hold the [`emitted`] states (range NaN); the entries whose geometry is not
    /// finite are removed, and `keep(i, kept)` is called for every input index `i` with whether it was kept
    /// (callers keep parallel lists in step).
    pub fn finish_all(&self, out: &mut Vec<SatGeometry>, with_azimuth: bool, mut keep: impl FnMut(usize, bool)) {
        for g in out.iter_mut() {
            (g.sat_pos_m, g.range_m) = self.sagnac(&g.sat_pos_m);
        }
        let mut w = 0;
        for i in 0..out.len() {
            match self.finish(out[i], with_azimuth) {
                Some(g) => {
                    out[w] = g;
                    w += 1;
                    keep(i, true);
                }
                None => keep(i, false),
            }
        }
        out.truncate(w);
    }
}

/// Step 1 of the module docs: the emission time and the source's state for `sat` (ephemeris record chosen
/// at `t_select`), as a [`SatGeometry`] whose position is the state's, Earth-fixed at emission, and whose
/// range, line of sight and angles are NaN/zero (set by [`ReceiverFrame::sagnac`] and the angles of
/// [`ReceiverFrame::finish_all`]). `None` for an implausible pseudorange or no state.
#[inline]
pub fn emitted<S: SatelliteSource + ?Sized>(
    source: &S,
    sat: SatId,
    t_tag: GpsTime,
    pseudorange_m: f64,
    t_select: GpsTime,
) -> Option<SatGeometry> {
    if !pseudorange_m.is_finite() || pseudorange_m <= 0.0 {
        return None;
    }
    let t0 = rtkwave_orbit::broadcast::add_seconds(t_tag, -pseudorange_m / SPEED_OF_LIGHT_M_S);
    let (t_tx, st) = source.emission_selected(sat, t0, t_select)?;
    Some(SatGeometry {
        sat,
        t_emission: t_tx,
        sat_pos_m: st.pos_m,
        sat_clock_s: st.clock_bias_s,
        range_m: f64::NAN,
        los: Vector3::zeros(),
        elevation_rad: f64::NAN,
        sin_elevation: f64::NAN,
        azimuth_rad: f64::NAN,
        pseudorange_m,
    })
}

/// Receiver clock bias from code residuals, s: median over satellites of (P − ρ + c·δt^s)/c (module docs,
/// step 4). `scratch` is reordered. `None` when empty.
pub fn estimate_clock_s(geoms: &[SatGeometry], scratch: &mut Vec<f64>) -> Option<f64> {
    scratch.clear();
    scratch.extend(geoms.iter().map(|g| g.pseudorange_m - g.model_m()));
    median(scratch).map(|m| m / SPEED_OF_LIGHT_M_S)
}

/// Largest slice [`median`] sorts by insertion.
const SMALL_SORT: usize = 32;

/// Median of `v` (reordered in place: sorted by `total_cmp`), `None` when empty.
pub fn median(v: &mut [f64]) -> Option<f64> {
    let n = v.len();
    if n == 0 {
        return None;
    }
    if n <= SMALL_SORT {
        // Insertion sort: for the ≤ a few dozen values of an epoch cheaper than the library sort's set-up. The
        // order is total (`total_cmp`), so the sorted sequence, hence the median, is the library sort's.
        for i in 1..n {
            let x = v[i];
            let mut j = i;
            while j > 0 && v[j - 1].total_cmp(&x).is_gt() {
                v[j] = v[j - 1];
                j -= 1;
            }
            v[j] = x;
        }
    } else {
        v.sort_unstable_by(|a, b| a.total_cmp(b));
    }
    Some(if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rtkwave_core::SatState;

    /// A satellite fixed in inertial space seen from a receiver on the rotating Earth: the Sagnac-corrected
    /// range must equal the inertial-frame range |r_s(ECI) − r_r(ECI at t_rx)| computed independently.
    #[test]
    fn sagnac_matches_inertial_range() {
        // Satellite at rest in the ECI frame that coincides with ECEF at t = 0 (emission frame).
        let t_ref = GpsTime::from_week_tow(1575, 363_600.0);
        let sat_eci = Vector3::new(15_000e3, 10_000e3, 18_000e3);
        let omega = EARTH_ROTATION_RAD_S;
        // Earth-fixed position at time t of an inertial point p: R_z(ω t) rotation, x' = c x + s y.
        let to_ecef = move |p: Vector3<f64>, dt: f64| earth_rotation(&p, dt);
        let source = move |sat: SatId, t: GpsTime| {
            let dt = t.diff_s(t_ref);
            let w = Vector3::new(0.0, 0.0, omega);
            let pos = to_ecef(sat_eci, dt);
            Some(SatState { sat, pos_m: pos, vel_m_s: -w.cross(&pos), clock_bias_s: 0.0, clock_drift: 0.0 })
        };
        let rx = Geodetic::from_degrees(41.39, 2.11, 166.0).to_ecef();
        // True reception at t_rx: solve the light-time equation in the inertial frame by fixed point.
        let t_rx_s = 0.08;
        let rx_eci = earth_rotation(&rx, -t_rx_s); // inertial position of the receiver at t_rx
                                                   // The satellite is at rest in the inertial frame, so the light-time equation is solved directly.
        let range_true = (sat_eci - rx_eci).norm();
        // Receiver clock 3 ms fast: tag = t_rx + 3 ms, P = c τ + c δt_r.
        let clock = 3e-3;
        let tag = t_ref.add_s(t_rx_s + clock);
        let p = range_true + SPEED_OF_LIGHT_M_S * clock;
        let frame = ReceiverFrame::new(rx);
        let g = frame.satellite(&source, SatId::gps(1), tag, p, tag).unwrap();
        assert!((g.range_m - range_true).abs() < 1e-6, "range {} vs {}", g.range_m, range_true);
        let mut scratch = Vec::new();
        let est = estimate_clock_s(&[g], &mut scratch).unwrap();
        assert!((est - clock).abs() < 1e-14);
        // The Sagnac term itself is tens of metres here: it was not a no-op.
        assert!(((sat_eci - rx).norm() - range_true).abs() > 1.0);
    }

    #[test]
    fn median_by_insertion_is_the_library_sorts() {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for n in 1..=40 {
            for _ in 0..50 {
                let mut v: Vec<f64> = (0..n)
                    .map(|_| {
                        x ^= x << 13;
                        x ^= x >> 7;
                        x ^= x << 17;
                        [((x % 2001) as f64 - 1000.0) * 0.37, 0.0, -0.0, 5.0][(x >> 40) as usize % 4]
                    })
                    .collect();
                let mut sorted = v.clone();
                sorted.sort_unstable_by(|a, b| a.total_cmp(b));
                let m = median(&mut v).unwrap();
                let want = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
                assert_eq!(m.to_bits(), want.to_bits());
                assert!(v.iter().zip(&sorted).all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
    }

    #[test]
    fn median_values() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.5));
    }
}
