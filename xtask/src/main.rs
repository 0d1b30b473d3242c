//! `cargo xtask` — drives the project's checks; holds no algorithm.
//!
//! - `cargo xtask validate [--quick] [--seeds N] [--data DIR]`: simulation-vs-truth and real-data checks through
//!   the `rtkwave` binary; prints one table (case, metric, value, bar, pass/fail), writes docs/VALIDATION.md and
//!   exits non-zero when a bar fails.
//! - `cargo xtask bench [--quick]`: runs the criterion benches of every layer and whole-process runs, and writes
//!   docs/PERFORMANCE.md.

mod bench;
mod validate;
mod validate_sim;

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("validate") => validate::run(&args[1..]),
        Some("bench") => bench::run(&args[1..]),
        _ => {
            eprintln!(
                "usage: cargo xtask validate [--quick] [--seeds N] [--data DIR]\n       cargo xtask bench [--quick] [--skip-criterion] [--runs N] [--data DIR]"
            );
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::from(2)
        }
    }
}

/// The workspace root (xtask's manifest dir is `<root>/xtask`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

/// The shared data directory: `--data DIR`, else `RTKWAVE_DATA`, else `<root>/../shared/data`.
pub fn data_dir(flag: Option<&str>) -> PathBuf {
    if let Some(d) = flag {
        return PathBuf::from(d);
    }
    if let Ok(d) = std::env::var("RTKWAVE_DATA") {
        return PathBuf::from(d);
    }
    workspace_root().join("../shared/data")
}

/// Builds the release `rtkwave` binary and returns its path.
pub fn build_rtkwave() -> Result<PathBuf, String> {
    let root = workspace_root();
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(["build", "--release", "-p", "rtkwave", "--bin", "rtkwave"])
        .current_dir(&root)
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !status.success() {
        return Err("cargo build --release -p rtkwave failed".into());
    }
    let target = std::env::var("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|_| root.join("target"));
    Ok(target.join("release/rtkwave"))
}

/// Value of `--name V` in `args`.
pub fn flag_value<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).map(String::as_str)
}
