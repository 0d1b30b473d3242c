//! Error statistics of a positioning run against a truth position, and the run summary (JSON and text).
//!
//! Errors are east/north/up components of (solution − truth) in the local frame at the truth. RMS values are
//! root-mean-square over the epochs with a solution: horizontal √mean(e² + n²), vertical √mean(u²),
//! 3D √mean(e² + n² + u²). The JSON keys `epochs`, `solutions`, `error_enu_rms_m` ([e, n, u]), `error_h_rms_m`,
//! `error_v_rms_m`, `error_3d_rms_m` and `error_3d_max_m` are a contract (scripts and tests read them); they
//! are `null` without a truth.

use rtkwave_core::Enu;
use std::fmt;

/// Running sums of position errors (no storage per epoch).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ErrorStats {
    n: usize,
    sum: [f64; 3],
    sum_sq: [f64; 3],
    max_3d_m: f64,
}

/// Final error figures.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorFigures {
    /// Epochs counted.
    pub epochs: usize,
    /// Mean error, east/north/up, m.
    pub enu_mean_m: [f64; 3],
    /// RMS error, east/north/up, m.
    pub enu_rms_m: [f64; 3],
    /// Horizontal RMS, m.
    pub h_rms_m: f64,
    /// Vertical RMS, m.
    pub v_rms_m: f64,
    /// 3D RMS, m.
    pub rms_3d_m: f64,
    /// Largest 3D error, m.
    pub max_3d_m: f64,
}

impl ErrorStats {
    /// Adds one epoch's ENU error, m.
    pub fn push(&mut self, enu_m: &Enu) {
        self.n += 1;
        for k in 0..3 {
            self.sum[k] += enu_m[k];
            self.sum_sq[k] += enu_m[k] * enu_m[k];
        }
        self.max_3d_m = self.max_3d_m.max(enu_m.norm());
    }

    /// Epochs counted.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no epoch was counted.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The figures, or `None` without any epoch.
    pub fn figures(&self) -> Option<ErrorFigures> {
        if self.n == 0 {
            return None;
        }
        let n = self.n as f64;
        let ms = [self.sum_sq[0] / n, self.sum_sq[1] / n, self.sum_sq[2] / n];
        Some(ErrorFigures {
            epochs: self.n,
            enu_mean_m: [self.sum[0] / n, self.sum[1] / n, self.sum[2] / n],
            enu_rms_m: [ms[0].sqrt(), ms[1].sqrt(), ms[2].sqrt()],
            h_rms_m: (ms[0] + ms[1]).sqrt(),
            v_rms_m: ms[2].sqrt(),
            rms_3d_m: (ms[0] + ms[1] + ms[2]).sqrt(),
            max_3d_m: self.max_3d_m,
        })
    }
}

/// Summary of an `rtkwave spp` run (serialised as the `--summary` JSON).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SppSummary {
    /// Observation file.
    pub obs: String,
    /// Navigation file.
    pub nav: String,
    /// Observation epochs read.
    pub epochs: usize,
    /// Epochs with a position.
    pub solutions: usize,
    /// Epochs skipped because too few satellites had a usable ephemeris.
    pub skipped_no_ephemeris: usize,
    /// Epochs skipped for another reason (too few satellites above the mask, geometry, convergence).
    pub skipped_other: usize,
    /// Elevation mask, degrees.
    pub elevation_mask_deg: f64,
    /// Code measurement used (`l1` or `iono-free`).
    pub code: String,
    /// Truth position, ECEF m, if given.
    pub truth_m: Option<[f64; 3]>,
    /// Mean of the solutions, ECEF m.
    pub mean_position_m: Option<[f64; 3]>,
    /// Mean number of satellites used.
    pub mean_nsat: Option<f64>,
    /// Mean PDOP.
    pub mean_pdop: Option<f64>,
    /// Mean ENU error, m.
    pub error_enu_mean_m: Option<[f64; 3]>,
    /// RMS ENU error, m.
    pub error_enu_rms_m: Option<[f64; 3]>,
    /// Horizontal RMS error, m.
    pub error_h_rms_m: Option<f64>,
    /// Vertical RMS error, m.
    pub error_v_rms_m: Option<f64>,
    /// 3D RMS error, m.
    pub error_3d_rms_m: Option<f64>,
    /// Largest 3D error, m.
    pub error_3d_max_m: Option<f64>,
    /// Warnings of the run (file warnings, skipped epochs), one line each.
    pub warnings: Vec<String>,
}

impl SppSummary {
    /// Sets the error fields from `stats`.
    pub fn set_errors(&mut self, stats: &ErrorStats) {
        let f = stats.figures();
        self.error_enu_mean_m = f.map(|f| f.enu_mean_m);
        self.error_enu_rms_m = f.map(|f| f.enu_rms_m);
        self.error_h_rms_m = f.map(|f| f.h_rms_m);
        self.error_v_rms_m = f.map(|f| f.v_rms_m);
        self.error_3d_rms_m = f.map(|f| f.rms_3d_m);
        self.error_3d_max_m = f.map(|f| f.max_3d_m);
    }

    /// Pretty JSON (with a final newline).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
        s.push('\n');
        s
    }
}

impl fmt::Display for SppSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "spp {} (nav {})", self.obs, self.nav)?;
        writeln!(
            f,
            "  epochs {}  solutions {}  skipped: no ephemeris {}, other {}",
            self.epochs, self.solutions, self.skipped_no_ephemeris, self.skipped_other
        )?;
        if let (Some(n), Some(p)) = (self.mean_nsat, self.mean_pdop) {
            writeln!(
                f,
                "  mean satellites {n:.1}  mean PDOP {p:.2}  mask {}°  code {}",
                self.elevation_mask_deg, self.code
            )?;
        }
        if let Some(m) = self.mean_position_m {
            writeln!(f, "  mean position ECEF {:.3} {:.3} {:.3} m", m[0], m[1], m[2])?;
        }
        match (self.error_enu_rms_m, self.error_enu_mean_m) {
            (Some(rms), Some(mean)) => {
                writeln!(f, "  error mean E/N/U {:+.3} {:+.3} {:+.3} m", mean[0], mean[1], mean[2])?;
                writeln!(f, "  error RMS  E/N/U {:.3} {:.3} {:.3} m", rms[0], rms[1], rms[2])?;
                writeln!(
                    f,
                    "  error RMS horizontal {:.3} m  vertical {:.3} m  3D {:.3} m  (3D max {:.3} m)",
                    self.error_h_rms_m.unwrap_or(f64::NAN),
                    self.error_v_rms_m.unwrap_or(f64::NAN),
                    self.error_3d_rms_m.unwrap_or(f64::NAN),
                    self.error_3d_max_m.unwrap_or(f64::NAN)
                )?;
            }
            _ => writeln!(f, "  no truth given (--truth X,Y,Z): no error statistics")?,
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_by_hand() {
        let mut s = ErrorStats::default();
        assert!(s.figures().is_none());
        s.push(&Enu::new(3.0, 0.0, 4.0));
        s.push(&Enu::new(-3.0, 4.0, 0.0));
        let f = s.figures().unwrap();
        assert_eq!(f.enu_mean_m, [0.0, 2.0, 2.0]);
        assert_eq!(f.enu_rms_m, [3.0, 8f64.sqrt(), 8f64.sqrt()]);
        assert!((f.h_rms_m - (9.0f64 + 8.0).sqrt()).abs() < 1e-12);
        assert!((f.rms_3d_m - 25f64.sqrt()).abs() < 1e-12);
        assert_eq!(f.max_3d_m, 5.0);
    }

    #[test]
    fn json_has_the_contract_keys() {
        let mut sum = SppSummary {
            obs: "a".into(),
            nav: "b".into(),
            epochs: 2,
            solutions: 2,
            skipped_no_ephemeris: 0,
            skipped_other: 0,
            elevation_mask_deg: 10.0,
            code: "l1".into(),
            truth_m: None,
            mean_position_m: None,
            mean_nsat: None,
            mean_pdop: None,
            error_enu_mean_m: None,
            error_enu_rms_m: None,
            error_h_rms_m: None,
            error_v_rms_m: None,
            error_3d_rms_m: None,
            error_3d_max_m: None,
            warnings: vec![],
        };
        let v: serde_json::Value = serde_json::from_str(&sum.to_json()).unwrap();
        for k in [
            "epochs",
            "solutions",
            "error_enu_rms_m",
            "error_h_rms_m",
            "error_v_rms_m",
            "error_3d_rms_m",
            "error_3d_max_m",
        ] {
            assert!(v.get(k).is_some(), "{k}");
        }
        let mut s = ErrorStats::default();
        s.push(&Enu::new(1.0, 2.0, 2.0));
        sum.set_errors(&s);
        let v: serde_json::Value = serde_json::from_str(&sum.to_json()).unwrap();
        assert_eq!(v["error_3d_max_m"], 3.0);
        assert_eq!(v["error_enu_rms_m"][2], 2.0);
    }
}
