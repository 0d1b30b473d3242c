//! `rtkwave spp`: code single-point positioning of one observation file with broadcast GPS orbits.
//!
//! Reads the files with `rtkwave-rinex-io`, solves every epoch with [`rtkwave_orbit::SppSolver`] (seeded with
//! the header's approximate position, then with the previous solution), and gathers per-epoch results and a
//! [`SppSummary`]. An epoch that cannot be solved is skipped and counted, never an abort: "no usable
//! ephemeris" (fewer than four satellites with a healthy record inside its fit interval) separately from the
//! other reasons. Outputs (`--out` CSV, `--summary` JSON) are written atomically ([`crate::output`]).
//!
//! CSV columns: `week,tow_s,x_m,y_m,z_m,lat_deg,lon_deg,height_m,east_err_m,north_err_m,up_err_m,nsat,pdop,
//! clock_bias_s` (error columns empty without `--truth`).

use crate::cli::{CodeArg, SppArgs};
use crate::output::write_atomic;
use crate::summary::{ErrorStats, SppSummary};
use crate::Error;
use rtkwave_core::{Ecef, Enu, Geodetic, GpsTime};
use rtkwave_orbit::spp::enu_error_m;
use rtkwave_orbit::{CodeCombination, EphemerisStore, OrbitError, SppConfig, SppSolver};
use std::fmt::Write as _;

/// How many skipped-epoch messages of each kind are kept verbatim (the rest are only counted).
const MAX_SKIP_MESSAGES: usize = 1;

/// One epoch's position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpochSolution {
    /// Receiver time tag, GPST.
    pub time: GpsTime,
    /// Position, ECEF m.
    pub pos_m: Ecef,
    /// Position, geodetic.
    pub geodetic: Geodetic,
    /// Error against the truth, east/north/up m.
    pub enu_error_m: Option<Enu>,
    /// Satellites used.
    pub nsat: usize,
    /// Position DOP.
    pub pdop: f64,
    /// Receiver clock bias, s.
    pub clock_bias_s: f64,
}

/// Result of a run.
#[derive(Debug, Clone)]
pub struct SppRun {
    /// Positions of the epochs solved, in time order.
    pub solutions: Vec<EpochSolution>,
    /// Summary (also written to `--summary`).
    pub summary: SppSummary,
}

/// The solver configuration the arguments ask for.
pub fn config(args: &SppArgs) -> SppConfig {
    SppConfig {
        elevation_mask_rad: args.elev_mask.to_radians(),
        code: match args.code {
            CodeArg::L1 => CodeCombination::L1,
            CodeArg::IonoFree => CodeCombination::IonoFreeL1L2,
            CodeArg::Auto => CodeCombination::Auto,
        },
        ionosphere: !args.no_iono,
        troposphere: !args.no_tropo,
        ..SppConfig::default()
    }
}

/// Runs `rtkwave spp` (module docs). Errors for unreadable inputs, unwritable outputs, or when not a single
/// epoch could be solved ([`Error::NoSolution`]).
pub fn run(args: &SppArgs) -> Result<SppRun, Error> {
    let obs = rtkwave_rinex_io::read_obs(&args.obs)?;
    let nav = rtkwave_rinex_io::read_nav(&args.nav)?;
    let n_records = nav.ephemerides.len();
    let store = EphemerisStore::new(nav.ephemerides);
    if store.is_empty() {
        return Err(Error::NoEphemerides {
            path: args.nav.clone(),
            records: n_records,
            invalid: store.dropped_invalid(),
        });
    }
    let mut warnings: Vec<String> = Vec::new();
    for w in &obs.warnings {
        warnings.push(format!("{}: {w}", args.obs.display()));
    }
    for w in &nav.warnings {
        warnings.push(format!("{}: line {}: {}", args.nav.display(), w.line, w.detail));
    }
    if store.dropped_invalid() > 0 {
        warnings.push(format!(
            "{}: {} ephemeris records with impossible orbit parameters ignored",
            args.nav.display(),
            store.dropped_invalid()
        ));
    }

    let mut solver = SppSolver::new(config(args));
    let mut seed = obs.header.approx_position_m.filter(|p| (6.0e6..7.0e6).contains(&p.norm()));
    let mut solutions = Vec::with_capacity(obs.epochs.len());
    let mut stats = ErrorStats::default();
    let (mut skipped_no_eph, mut skipped_other) = (0usize, 0usize);
    let (mut msgs_no_eph, mut msgs_other) = (Vec::new(), Vec::new());
    let (mut sum_pos, mut sum_nsat, mut sum_pdop) = (Ecef::zeros(), 0usize, 0.0);
    for epoch in &obs.epochs {
        match solver.solve(epoch, &store, nav.klobuchar.as_ref(), seed.as_ref()) {
            Ok(sol) => {
                seed = Some(sol.pos_m);
                let enu_error_m = args.truth.map(|t| enu_error_m(&sol.pos_m, &t));
                if let Some(e) = &enu_error_m {
                    stats.push(e);
                }
                sum_pos += sol.pos_m;
                sum_nsat += sol.n_used;
                sum_pdop += sol.dops.pdop;
                solutions.push(EpochSolution {
                    time: sol.time,
                    pos_m: sol.pos_m,
                    geodetic: Geodetic::from_ecef(&sol.pos_m),
                    enu_error_m,
                    nsat: sol.n_used,
                    pdop: sol.dops.pdop,
                    clock_bias_s: sol.clock_bias_s,
                });
            }
            Err(e @ OrbitError::TooFewSatellites { no_ephemeris, .. }) if no_ephemeris > 0 => {
                skipped_no_eph += 1;
                if msgs_no_eph.len() < MAX_SKIP_MESSAGES {
                    msgs_no_eph.push(e.to_string());
                }
            }
            Err(e) => {
                skipped_other += 1;
                if msgs_other.len() < MAX_SKIP_MESSAGES {
                    msgs_other.push(e.to_string());
                }
            }
        }
    }
    if skipped_no_eph > 0 {
        warnings.push(format!(
            "{}: {skipped_no_eph} epoch(s) skipped for want of usable ephemerides in {}; first: {}",
            args.obs.display(),
            args.nav.display(),
            msgs_no_eph.join(" | ")
        ));
    }
    if skipped_other > 0 {
        warnings.push(format!(
            "{}: {skipped_other} epoch(s) not solved; first: {}",
            args.obs.display(),
            msgs_other.join(" | ")
        ));
    }

    let n = solutions.len();
    if n == 0 && !obs.epochs.is_empty() {
        let first_reason = msgs_no_eph.first().or(msgs_other.first()).cloned().unwrap_or_default();
        return Err(Error::NoSolution { path: args.obs.clone(), epochs: obs.epochs.len(), first_reason });
    }
    let mean = |v: f64| (n > 0).then(|| v / n as f64);
    let mut summary = SppSummary {
        obs: args.obs.display().to_string(),
        nav: args.nav.display().to_string(),
        epochs: obs.epochs.len(),
        solutions: n,
        skipped_no_ephemeris: skipped_no_eph,
        skipped_other,
        elevation_mask_deg: args.elev_mask,
        code: match args.code {
            CodeArg::L1 => "l1".into(),
            CodeArg::IonoFree => "iono-free".into(),
            CodeArg::Auto => "auto".into(),
        },
        truth_m: args.truth.map(|t| [t.x, t.y, t.z]),
        mean_position_m: (n > 0).then(|| {
            let m = sum_pos / n as f64;
            [m.x, m.y, m.z]
        }),
        mean_nsat: mean(sum_nsat as f64),
        mean_pdop: mean(sum_pdop),
        error_enu_mean_m: None,
        error_enu_rms_m: None,
        error_h_rms_m: None,
        error_v_rms_m: None,
        error_3d_rms_m: None,
        error_3d_max_m: None,
        warnings,
    };
    summary.set_errors(&stats);

    if let Some(path) = &args.out {
        write_atomic(path, csv_text(&solutions).as_bytes())?;
    }
    if let Some(path) = &args.summary {
        write_atomic(path, summary.to_json().as_bytes())?;
    }
    Ok(SppRun { solutions, summary })
}

/// The per-epoch CSV (module docs give the columns).
pub fn csv_text(solutions: &[EpochSolution]) -> String {
    let mut s = String::with_capacity(64 + solutions.len() * 160);
    s.push_str(
        "week,tow_s,x_m,y_m,z_m,lat_deg,lon_deg,height_m,east_err_m,north_err_m,up_err_m,nsat,pdop,clock_bias_s\n",
    );
    for r in solutions {
        let _ = write!(
            s,
            "{},{:.3},{:.4},{:.4},{:.4},{:.9},{:.9},{:.4},",
            r.time.week(),
            r.time.tow_s(),
            r.pos_m.x,
            r.pos_m.y,
            r.pos_m.z,
            r.geodetic.lat_rad.to_degrees(),
            r.geodetic.lon_rad.to_degrees(),
            r.geodetic.height_m
        );
        match r.enu_error_m {
            Some(e) => {
                let _ = write!(s, "{:.4},{:.4},{:.4},", e.x, e.y, e.z);
            }
            None => s.push_str(",,,"),
        }
        let _ = writeln!(s, "{},{:.3},{:.12e}", r.nsat, r.pdop, r.clock_bias_s);
    }
    s
}
