//! Command-line definitions (clap derive). One [`Command`] variant per subcommand; each subcommand's
//! arguments are a struct here and its behaviour lives in its own module (`spp` → [`crate::spp_cmd`]).
//!
//! Conventions: coordinates are ECEF metres written `X,Y,Z`; a value that starts with a minus sign works as
//! typed (`--truth -3817681.1213,3562839.4311,3650159.1593`); angles are degrees at this edge.

use clap::{Args, Parser, Subcommand, ValueEnum};
use rtkwave_core::Ecef;
use std::path::PathBuf;

/// rtkwave: GNSS relative positioning (RTK) with wavelet multipath correction.
#[derive(Debug, Parser)]
#[command(name = "rtkwave", version, about, propagate_version = true)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Code single-point positioning (GPS, broadcast orbits) of one observation file, epoch by epoch.
    Spp(SppArgs),
    /// Relative (RTK) positioning of a rover against a base: float and fixed ambiguities, Standard or WAV.
    Solve(Box<crate::solve_cmd::SolveArgs>),
    /// Simulates base and rover RINEX files and the truth from a scenario (the paper's experiment).
    Simulate(crate::simulate_cmd::SimulateArgs),
    /// The paper's experiment in one step: simulate, run Standard and WAV, write the comparison (no data needed).
    Demo(crate::demo_cmd::DemoArgs),
    /// Standard and WAV on the same data: the paper's Tables 2 and 3, LOM, baseline length, truth errors, plots.
    Compare(Box<crate::compare_cmd::CompareArgs>),
    /// Many baselines from a TOML manifest, in parallel (rayon): one summary per baseline and a combined table.
    Batch(crate::batch_cmd::BatchArgs),
}

/// Code combination on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CodeArg {
    /// L1 code (C1C, else P1) with T_GD and the Klobuchar ionosphere.
    L1,
    /// L1/L2 P-code ionosphere-free combination.
    IonoFree,
    /// Per satellite: ionosphere-free where L1 and L2 codes are both observed, else L1 with Klobuchar.
    Auto,
}

/// Arguments of `rtkwave spp`.
#[derive(Debug, Clone, Args)]
pub struct SppArgs {
    /// Observation file (RINEX 2.1x/3.0x, plain, .gz or CRINEX).
    #[arg(long, value_name = "FILE")]
    pub obs: PathBuf,
    /// GPS navigation file (RINEX 2/3, GPS or mixed).
    #[arg(long, value_name = "FILE")]
    pub nav: PathBuf,
    /// Known antenna position for error statistics, ECEF m: X,Y,Z.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_ecef, allow_hyphen_values = true)]
    pub truth: Option<Ecef>,
    /// Per-epoch positions as CSV.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Summary as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,
    /// Elevation mask, degrees.
    #[arg(long, value_name = "DEG", default_value_t = 10.0, allow_negative_numbers = true, value_parser = parse_elevation_deg)]
    pub elev_mask: f64,
    /// Code measurement: `auto` uses the L1/L2 ionosphere-free combination where both codes are observed
    /// (Klobuchar leaves metres of ionospheric error at solar maximum), else L1 with Klobuchar.
    #[arg(long, value_enum, default_value_t = CodeArg::Auto)]
    pub code: CodeArg,
    /// Do not apply the Klobuchar ionosphere model.
    #[arg(long)]
    pub no_iono: bool,
    /// Do not apply the Saastamoinen troposphere model.
    #[arg(long)]
    pub no_tropo: bool,
}

impl SppArgs {
    /// Arguments with the defaults of the command line for the two required files.
    pub fn new(obs: impl Into<PathBuf>, nav: impl Into<PathBuf>) -> Self {
        SppArgs {
            obs: obs.into(),
            nav: nav.into(),
            truth: None,
            out: None,
            summary: None,
            elev_mask: 10.0,
            code: CodeArg::Auto,
            no_iono: false,
            no_tropo: false,
        }
    }
}

/// Parses `X,Y,Z` (ECEF metres, finite, separated by commas, spaces allowed) into an [`Ecef`].
pub fn parse_ecef(s: &str) -> Result<Ecef, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected X,Y,Z (three ECEF coordinates in metres separated by commas), got {s:?}"));
    }
    let mut v = [0.0; 3];
    for (slot, (p, axis)) in v.iter_mut().zip(parts.iter().zip(["X", "Y", "Z"])) {
        *slot = p.parse::<f64>().map_err(|_| format!("{axis} coordinate {p:?} is not a number"))?;
        if !slot.is_finite() {
            return Err(format!("{axis} coordinate {p:?} is not finite"));
        }
    }
    let r = Ecef::from(v);
    if !(6.0e6..=7.0e6).contains(&r.norm()) {
        return Err(format!(
            "{s:?} is {:.0} m from the Earth's centre, not a position on the ground (ECEF metres?)",
            r.norm()
        ));
    }
    Ok(r)
}

/// Parses an elevation mask in degrees, −90…90.
pub fn parse_elevation_deg(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("{s:?} is not a number of degrees"))?;
    if !(-90.0..=90.0).contains(&v) {
        return Err(format!("elevation mask {v}° is outside −90…90°"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("rtkwave").chain(args.iter().copied()))
    }

    #[test]
    fn negative_truth_works_as_typed() {
        let cli =
            parse(&["spp", "--obs", "a.obs", "--nav", "a.nav", "--truth", "-3817681.1213,3562839.4311,3650159.1593"])
                .unwrap();
        let Command::Spp(a) = cli.command else { panic!("not spp") };
        assert_eq!(a.truth, Some(Ecef::new(-3817681.1213, 3562839.4311, 3650159.1593)));
        // The `=` form and a negative elevation mask too.
        let cli = parse(&[
            "spp",
            "--obs",
            "a.obs",
            "--nav",
            "a.nav",
            "--truth=-3817681.1213,3562839.4311,-3650159.1593",
            "--elev-mask",
            "-5",
        ])
        .unwrap();
        let Command::Spp(a) = cli.command else { panic!("not spp") };
        assert_eq!(a.truth.unwrap().z, -3650159.1593);
        assert_eq!(a.elev_mask, -5.0);
        assert_eq!(a.code, CodeArg::Auto);
    }

    #[test]
    fn bad_values_are_rejected_with_a_reason() {
        let e = parse(&["spp", "--obs", "a", "--nav", "b", "--truth", "1,2"]).unwrap_err().to_string();
        assert!(e.contains("X,Y,Z"), "{e}");
        let e =
            parse(&["spp", "--obs", "a", "--nav", "b", "--truth", "4789013.0,abc,4195034.8"]).unwrap_err().to_string();
        assert!(e.contains("Y coordinate"), "{e}");
        let e = parse(&["spp", "--obs", "a", "--nav", "b", "--truth", "41.38,2.11,166"]).unwrap_err().to_string();
        assert!(e.contains("Earth's centre"), "{e}");
        assert!(parse(&["spp", "--obs", "a", "--nav", "b", "--elev-mask", "95"]).is_err());
        assert!(parse(&["spp", "--nav", "b"]).is_err());
    }

    #[test]
    fn clap_definitions_are_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
