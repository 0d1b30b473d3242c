//! The rover's path: a horizontal circle of radius R around the base (METHOD-NOTES §6.2),
//! p(t) = B + [R cos φ(t), R sin φ(t), up + A sin(2π f t)] in the base's ENU frame, with φ(t) piecewise
//! linear (constant speed per segment, φ̇ = v/R). Truth: |p_horizontal − B| = R at every instant.

use crate::scenario::RoverConfig;
use nalgebra::Vector3;
use rtkwave_core::Enu;
use std::f64::consts::TAU;

/// The precomputed trajectory (segment start angles and times).
#[derive(Debug, Clone)]
pub struct Trajectory {
    radius_m: f64,
    up_m: f64,
    bounce_amplitude_m: f64,
    bounce_frequency_hz: f64,
    /// (start time s, start angle rad, angular rate rad/s) per segment, and a final parked entry.
    pieces: Vec<(f64, f64, f64)>,
}

impl Trajectory {
    /// From the rover configuration.
    pub fn new(cfg: &RoverConfig) -> Self {
        let mut pieces = Vec::with_capacity(cfg.segments.len() + 1);
        let (mut t, mut phi) = (0.0, cfg.start_angle_deg.to_radians());
        for s in &cfg.segments {
            let rate = if cfg.radius_m > 0.0 { s.speed_m_s / cfg.radius_m } else { 0.0 };
            pieces.push((t, phi, rate));
            t += s.duration_s;
            phi += rate * s.duration_s;
        }
        pieces.push((t, phi, 0.0));
        Trajectory {
            radius_m: cfg.radius_m,
            up_m: cfg.up_m,
            bounce_amplitude_m: cfg.bounce_amplitude_m,
            bounce_frequency_hz: cfg.bounce_frequency_hz,
            pieces,
        }
    }

    /// Angle φ (rad) and rate φ̇ (rad/s) at `t_s` seconds after the first epoch (before 0: the first piece
    /// extended backwards, which only matters for sub-microsecond clock offsets).
    pub fn angle(&self, t_s: f64) -> (f64, f64) {
        let i = self.pieces.partition_point(|p| p.0 <= t_s).saturating_sub(1);
        let (t0, phi0, rate) = self.pieces[i];
        (phi0 + rate * (t_s - t0), rate)
    }

    /// ENU position (m) and velocity (m/s) relative to the base at `t_s`.
    pub fn enu(&self, t_s: f64) -> (Enu, Enu) {
        let (phi, rate) = self.angle(t_s);
        let (s, c) = phi.sin_cos();
        let w = TAU * self.bounce_frequency_hz;
        let (sb, cb) = (w * t_s).sin_cos();
        let pos = Vector3::new(self.radius_m * c, self.radius_m * s, self.up_m + self.bounce_amplitude_m * sb);
        let vel = Vector3::new(-self.radius_m * rate * s, self.radius_m * rate * c, self.bounce_amplitude_m * w * cb);
        (pos, vel)
    }

    /// Number of full loops completed by `t_s`.
    pub fn loops(&self, t_s: f64) -> f64 {
        (self.angle(t_s).0 - self.pieces[0].1).abs() / TAU
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Segment;

    #[test]
    fn paper_trajectory() {
        // Static 400 s, then five loops in 600 s: v = 5·2π·14.98/600 = 0.7843 m/s.
        let v = 5.0 * TAU * 14.98 / 600.0;
        let cfg = RoverConfig {
            radius_m: 14.98,
            start_angle_deg: 0.0,
            up_m: 0.0,
            bounce_amplitude_m: 0.0,
            bounce_frequency_hz: 0.0,
            segments: vec![Segment { duration_s: 400.0, speed_m_s: 0.0 }, Segment { duration_s: 600.0, speed_m_s: v }],
            clock: Default::default(),
        };
        let tr = Trajectory::new(&cfg);
        for k in 0..=1200 {
            let t = k as f64;
            let (p, vel) = tr.enu(t);
            assert!((p.xy().norm() - 14.98).abs() < 1e-12);
            let speed = if (400.0..1000.0).contains(&t) { v } else { 0.0 };
            assert!((vel.norm() - speed).abs() < 1e-12, "t {t}");
        }
        assert!((tr.loops(1000.0) - 5.0).abs() < 1e-12);
        assert!((tr.enu(1000.0).0 - Vector3::new(14.98, 0.0, 0.0)).norm() < 1e-9);
        // Velocity is the derivative of position.
        let (p0, v0) = tr.enu(700.0);
        let (p1, _) = tr.enu(700.001);
        assert!(((p1 - p0) / 0.001 - v0).norm() < 1e-4);
    }
}
