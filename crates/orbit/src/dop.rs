//! Dilution of precision from the satellite geometry (e.g. Misra & Enge, 2nd ed., §6.1.2).
//!
//! With the unit-weight design matrix G whose rows are [−cos el sin az, −cos el cos az, −sin el, 1] (local
//! east, north, up and the receiver clock), Q = (GᵀG)⁻¹ and GDOP = √tr Q, PDOP = √(Q_ee + Q_nn + Q_uu),
//! HDOP = √(Q_ee + Q_nn), VDOP = √Q_uu, TDOP = √Q_tt.

use nalgebra::{Matrix4, Vector4};

/// Dilutions of precision.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dops {
    /// Geometric DOP.
    pub gdop: f64,
    /// Position DOP.
    pub pdop: f64,
    /// Horizontal DOP.
    pub hdop: f64,
    /// Vertical DOP.
    pub vdop: f64,
    /// Time DOP.
    pub tdop: f64,
}

impl Dops {
    /// All NaN: not computed (e.g. [`crate::SppConfig::post_fit`] off).
    pub const NOT_COMPUTED: Dops =
        Dops { gdop: f64::NAN, pdop: f64::NAN, hdop: f64::NAN, vdop: f64::NAN, tdop: f64::NAN };
}

/// DOPs of the satellites at the given (azimuth, elevation) pairs, rad; `None` with fewer than four satellites
/// or a singular geometry.
pub fn dops<I: IntoIterator<Item = (f64, f64)>>(az_el_rad: I) -> Option<Dops> {
    let mut n = Matrix4::<f64>::zeros();
    let mut count = 0usize;
    for (az, el) in az_el_rad {
        let (sa, ca) = az.sin_cos();
        let (se, ce) = el.sin_cos();
        let g = Vector4::new(-ce * sa, -ce * ca, -se, 1.0);
        n += g * g.transpose();
        count += 1;
    }
    if count < 4 {
        return None;
    }
    let q = n.try_inverse()?;
    let (qe, qn, qu, qt) = (q[(0, 0)], q[(1, 1)], q[(2, 2)], q[(3, 3)]);
    if !(qe > 0.0 && qn > 0.0 && qu > 0.0 && qt > 0.0) {
        return None;
    }
    Some(Dops {
        gdop: (qe + qn + qu + qt).sqrt(),
        pdop: (qe + qn + qu).sqrt(),
        hdop: (qe + qn).sqrt(),
        vdop: qu.sqrt(),
        tdop: qt.sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn zenith_plus_three_at_the_horizon() {
        // One satellite at zenith and three equally spaced on the horizon: by symmetry Q is diagonal and
        // N = diag(3/2, 3/2, 1, 4) with off-diagonal N_ut = −1 (zenith row [0,0,−1,1]); solve in closed form:
        // Q_ee = Q_nn = 2/3, the (u,t) block [[1, −1], [−1, 4]]⁻¹ = [[4, 1], [1, 1]] / 3.
        let d = dops([(0.0, FRAC_PI_2), (0.0, 0.0), (2.0 * PI / 3.0, 0.0), (4.0 * PI / 3.0, 0.0)]).unwrap();
        assert!((d.hdop - (4.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((d.vdop - (4.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((d.tdop - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((d.gdop - (4.0f64 / 3.0 + 4.0 / 3.0 + 1.0 / 3.0).sqrt()).abs() < 1e-12);
        assert!(dops([(0.0, 1.0); 3]).is_none());
        // Four satellites in one spot: singular.
        assert!(dops([(0.3, 0.7); 4]).is_none());
    }
}
