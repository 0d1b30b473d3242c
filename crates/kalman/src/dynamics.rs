//! Rover dynamics models: state transition Φ(Δt) and process noise Q(Δt), with noise given per ENU axis.
//!
//! Continuous white-noise models discretised exactly (Bar-Shalom, Li & Kirubarajan 2001, *Estimation with
//! Applications to Tracking and Navigation*, §6.2–6.3; Brown & Hwang 2012, §9.3). With a spectral density
//! matrix S in ECEF, `S = R_enu→ecef · diag(q_e, q_n, q_u) · R_enu→ecefᵀ`:
//!
//! - constant velocity (white acceleration, q in m²/s³): Q = [[Δt³/3, Δt²/2], [Δt²/2, Δt]] ⊗ S;
//! - constant acceleration (white jerk, q in m²/s⁵): Q = [[Δt⁵/20, Δt⁴/8, Δt³/6], [Δt⁴/8, Δt³/3, Δt²/2],
//!   [Δt³/6, Δt²/2, Δt]] ⊗ S.

use crate::error::{KalmanError, Result};

/// How the rover moves between epochs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dynamics {
    /// Fixed position (3 states), no process noise.
    Static,
    /// Position re-initialised at every prediction (3 states) to the caller's seed (e.g. the single-point
    /// solution) or, without a seed, to the current estimate, with this variance and no correlation with the
    /// ambiguities (RTKLIB "kinematic, dynamics off").
    Kinematic {
        /// Variance of the re-initialised position per axis, m² (RTKLIB uses 30² m²).
        position_variance_m2: f64,
    },
    /// Position and velocity (6 states), white-noise acceleration with spectral density per ENU axis.
    ConstantVelocity {
        /// Acceleration spectral density [east, north, up], m²/s³.
        acceleration_psd_enu_m2_s3: [f64; 3],
    },
    /// Position, velocity and acceleration (9 states), white-noise jerk with spectral density per ENU axis.
    ConstantAcceleration {
        /// Jerk spectral density [east, north, up], m²/s⁵.
        jerk_psd_enu_m2_s5: [f64; 3],
    },
}

impl Dynamics {
    /// Number of dynamic states: 3 (static, kinematic), 6 (constant velocity) or 9 (constant acceleration).
    pub fn dim(&self) -> usize {
        match self {
            Dynamics::Static | Dynamics::Kinematic { .. } => 3,
            Dynamics::ConstantVelocity { .. } => 6,
            Dynamics::ConstantAcceleration { .. } => 9,
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let check = |what, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(KalmanError::InvalidParameter { what, value: v, reason: "must be finite and >= 0" })
            }
        };
        match *self {
            Dynamics::Static => Ok(()),
            Dynamics::Kinematic { position_variance_m2 } => {
                if position_variance_m2.is_finite() && position_variance_m2 > 0.0 {
                    Ok(())
                } else {
                    Err(KalmanError::InvalidParameter {
                        what: "kinematic position_variance_m2",
                        value: position_variance_m2,
                        reason: "must be finite and > 0",
                    })
                }
            }
            Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3: q } => {
                q.iter().try_for_each(|&v| check("acceleration_psd_enu_m2_s3", v))
            }
            Dynamics::ConstantAcceleration { jerk_psd_enu_m2_s5: q } => {
                q.iter().try_for_each(|&v| check("jerk_psd_enu_m2_s5", v))
            }
        }
    }

    /// Fills `phi` (n_dyn × n_dyn, row-major in a 9 × 9 array) with Φ(Δt) and `q` with Q(Δt) (ECEF).
    ///
    /// `enu_to_ecef` has the east, north and up unit vectors (in ECEF) as its columns.
    pub(crate) fn transition(
        &self,
        dt_s: f64,
        enu_to_ecef: &[[f64; 3]; 3],
        phi: &mut [[f64; 9]; 9],
        q: &mut [[f64; 9]; 9],
    ) {
        *phi = [[0.0; 9]; 9];
        *q = [[0.0; 9]; 9];
        let nd = self.dim();
        for (i, row) in phi.iter_mut().enumerate().take(nd) {
            row[i] = 1.0;
        }
        let (psd, order) = match *self {
            Dynamics::Static | Dynamics::Kinematic { .. } => return,
            Dynamics::ConstantVelocity { acceleration_psd_enu_m2_s3 } => (acceleration_psd_enu_m2_s3, 2),
            Dynamics::ConstantAcceleration { jerk_psd_enu_m2_s5 } => (jerk_psd_enu_m2_s5, 3),
        };
        let s = rotate_psd(enu_to_ecef, &psd);
        let t = dt_s;
        // Φ: block upper triangular with Δt^k/k! on the k-th block super-diagonal.
        for b in 0..order {
            for c in (b + 1)..order {
                let k = (c - b) as i32;
                let coef = t.powi(k) / factorial(k);
                for a in 0..3 {
                    phi[3 * b + a][3 * c + a] = coef;
                }
            }
        }
        // Q = M(Δt) ⊗ S, M from the exact discretisation of a white-noise derivative of order `order`.
        let m: [[f64; 3]; 3] = if order == 2 {
            [[t.powi(3) / 3.0, t * t / 2.0, 0.0], [t * t / 2.0, t, 0.0], [0.0; 3]]
        } else {
            [
                [t.powi(5) / 20.0, t.powi(4) / 8.0, t.powi(3) / 6.0],
                [t.powi(4) / 8.0, t.powi(3) / 3.0, t * t / 2.0],
                [t.powi(3) / 6.0, t * t / 2.0, t],
            ]
        };
        for b in 0..order {
            for c in 0..order {
                for i in 0..3 {
                    for j in 0..3 {
                        q[3 * b + i][3 * c + j] = m[b][c] * s[i][j];
                    }
                }
            }
        }
    }
}

fn factorial(k: i32) -> f64 {
    (1..=k).map(f64::from).product()
}

/// `R · diag(q) · Rᵀ`: a diagonal ENU spectral density (or covariance) expressed in ECEF.
pub fn rotate_psd(enu_to_ecef: &[[f64; 3]; 3], q_enu: &[f64; 3]) -> [[f64; 3]; 3] {
    let r = enu_to_ecef;
    let mut s = [[0.0; 3]; 3];
    for (i, row) in s.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| r[i][k] * q_enu[k] * r[j][k]).sum();
        }
    }
    s
}

/// Rotation ENU → ECEF at geodetic latitude/longitude (radians): columns are the east, north and up unit
/// vectors in ECEF (e.g. Hofmann-Wellenhof, Lichtenegger & Wasle 2008, eq. 10.32, transposed).
pub fn enu_to_ecef_rotation(lat_rad: f64, lon_rad: f64) -> [[f64; 3]; 3] {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    [[-so, -sl * co, cl * co], [co, -sl * so, cl * so], [0.0, cl, sl]]
}
