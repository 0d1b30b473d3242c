//! Truth for error statistics: a fixed point (`--truth X,Y,Z`) or a trajectory (`--truth-csv FILE`).
//!
//! The trajectory CSV needs a header line; columns are found by name, case-insensitively:
//! - time: `week` + `tow` (seconds of week), with an optional `cycle` (week rollovers, Spirent's `GpsCycle`), or
//!   Spirent's `GpsWeek` / `GpsToW[s]`;
//! - position: `x`, `y`, `z` (ECEF m), or Spirent's `Pos ECEF X [m]` etc. (any column whose name contains
//!   `ecef x` / `ecef y` / `ecef z` or is `x_m`, `y_m`, `z_m`).
//!
//! Positions between rows are linearly interpolated; an epoch outside the trajectory (or more than
//! [`MAX_GAP_S`] from the nearest rows) has no truth.

use rtkwave_core::{Ecef, GpsTime};
use std::path::{Path, PathBuf};

/// Rows further apart than this are not interpolated across, s.
pub const MAX_GAP_S: f64 = 2.0;

/// Errors reading a truth file.
#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    /// The file could not be read.
    #[error("{path}: cannot read truth file: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A required column is missing from the header.
    #[error("{path}: truth CSV header has no {what} column (header: {header:?})")]
    MissingColumn {
        /// File.
        path: PathBuf,
        /// Which column.
        what: &'static str,
        /// The header line.
        header: String,
    },
    /// A value could not be parsed.
    #[error("{path}:{line}: cannot parse {what} from {value:?}")]
    BadValue {
        /// File.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// Which column.
        what: &'static str,
        /// The text found.
        value: String,
    },
    /// No data rows.
    #[error("{path}: truth CSV has no data rows")]
    Empty {
        /// File.
        path: PathBuf,
    },
}

/// Truth positions of the rover.
#[derive(Debug, Clone)]
pub enum Truth {
    /// A static point, ECEF m.
    Static(Ecef),
    /// A time-tagged trajectory, sorted by time.
    Trajectory(Vec<(GpsTime, Ecef)>),
}

impl Truth {
    /// The truth position at `t`, if known.
    pub fn at(&self, t: GpsTime) -> Option<Ecef> {
        match self {
            Truth::Static(p) => Some(*p),
            Truth::Trajectory(rows) => {
                let i = rows.partition_point(|(rt, _)| *rt <= t);
                if i > 0 && rows[i - 1].0 == t {
                    return Some(rows[i - 1].1);
                }
                if i == 0 || i == rows.len() {
                    return None;
                }
                let (t0, p0) = rows[i - 1];
                let (t1, p1) = rows[i];
                let span = t1.diff_s(t0);
                if span > MAX_GAP_S || span <= 0.0 {
                    return None;
                }
                let w = t.diff_s(t0) / span;
                Some(p0 + (p1 - p0) * w)
            }
        }
    }

    /// The error of `pos` against the truth at `t`, (east, north, up) in the local frame of the truth, m.
    pub fn enu_error_m(&self, t: GpsTime, pos: &Ecef) -> Option<Ecef> {
        Some(rtkwave_orbit::spp::enu_error_m(pos, &self.at(t)?))
    }

    /// Reads a trajectory CSV (see the module docs for the columns).
    pub fn from_csv(path: &Path) -> Result<Truth, TruthError> {
        let text = std::fs::read_to_string(path).map_err(|source| TruthError::Io { path: path.into(), source })?;
        Self::parse_csv(&text, path)
    }

    fn parse_csv(text: &str, path: &Path) -> Result<Truth, TruthError> {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
        let (_, header) = lines.next().ok_or_else(|| TruthError::Empty { path: path.into() })?;
        let names: Vec<String> = header.split(',').map(|s| s.trim().to_ascii_lowercase()).collect();
        let find = |pred: &dyn Fn(&str) -> bool, what: &'static str| {
            names.iter().position(|n| pred(n)).ok_or_else(|| TruthError::MissingColumn {
                path: path.into(),
                what,
                header: header.to_string(),
            })
        };
        let week = find(&|n| n == "week" || n == "gpsweek" || n == "gps_week", "week")?;
        let tow = find(&|n| n == "tow" || n == "tow_s" || n.starts_with("gpstow") || n == "gps_tow", "tow")?;
        let cycle = names.iter().position(|n| n == "cycle" || n == "gpscycle");
        let axis = |a: char| {
            move |n: &str| {
                n == a.to_string()
                    || n == format!("{a}_m")
                    || n.contains(&format!("ecef {a}"))
                    || n == format!("ecef_{a}_m")
            }
        };
        let x = find(&axis('x'), "ECEF X")?;
        let y = find(&axis('y'), "ECEF Y")?;
        let z = find(&axis('z'), "ECEF Z")?;
        let mut rows = Vec::new();
        for (i, line) in lines {
            let f: Vec<&str> = line.split(',').map(str::trim).collect();
            let get = |c: usize, what: &'static str| -> Result<f64, TruthError> {
                f.get(c).and_then(|v| v.parse::<f64>().ok()).ok_or_else(|| TruthError::BadValue {
                    path: path.into(),
                    line: i + 1,
                    what,
                    value: f.get(c).unwrap_or(&"").to_string(),
                })
            };
            let mut w = get(week, "week")?;
            if let Some(c) = cycle {
                w += 1024.0 * get(c, "cycle")?;
            }
            if !(0.0..10_000.0).contains(&w) {
                return Err(TruthError::BadValue {
                    path: path.into(),
                    line: i + 1,
                    what: "week",
                    value: w.to_string(),
                });
            }
            let t = GpsTime::from_week_tow(w as u32, get(tow, "tow")?);
            rows.push((t, Ecef::new(get(x, "ECEF X")?, get(y, "ECEF Y")?, get(z, "ECEF Z")?)));
        }
        if rows.is_empty() {
            return Err(TruthError::Empty { path: path.into() });
        }
        rows.sort_by_key(|r| r.0);
        Ok(Truth::Trajectory(rows))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spirent_layout_and_interpolation() {
        let csv = "Time[s],GpsCycle,GpsWeek,GpsToW[s],Pos ECEF X [m],Pos ECEF Y [m],Pos ECEF Z [m]\n\
                   0.0,2,196,36000.0,100.0,200.0,300.0\n\
                   0.1,2,196,36000.1,101.0,200.0,300.0\n";
        let t = Truth::parse_csv(csv, Path::new("x.csv")).unwrap();
        let t0 = GpsTime::from_week_tow(2244, 36000.0);
        assert_eq!(t.at(t0).unwrap(), Ecef::new(100.0, 200.0, 300.0));
        let mid = t.at(t0.add_s(0.05)).unwrap();
        assert!((mid.x - 100.5).abs() < 1e-9);
        assert!(t.at(t0.add_s(1.0)).is_none());
    }

    #[test]
    fn errors_name_the_line() {
        let csv = "week,tow,x,y,z\n2000,1.0,1,2,3\n2000,oops,1,2,3\n";
        let e = Truth::parse_csv(csv, Path::new("t.csv")).unwrap_err().to_string();
        assert!(e.contains("t.csv:3") && e.contains("tow"), "{e}");
        let e = Truth::parse_csv("a,b\n1,2\n", Path::new("t.csv")).unwrap_err().to_string();
        assert!(e.contains("week"), "{e}");
    }
}
