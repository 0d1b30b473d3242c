//! The `rtkwave` binary: parses the command line and dispatches to the subcommand's module. Errors end as one
//! line on stderr and a non-zero exit code (1 for a failed run; clap uses 2 for usage errors).

use clap::Parser;
use rtkwave::cli::{Cli, Command};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Spp(args) => rtkwave::spp_cmd::run(args).map(|run| {
            for w in &run.summary.warnings {
                eprintln!("rtkwave: warning: {w}");
            }
            print!("{}", run.summary);
        }),
        Command::Demo(args) => {
            rtkwave::demo_cmd::run(args, |n| rtkwave::progress::Progress::stderr_if_terminal(n, "demo")).map(|run| {
                print!("{}", run.comparison);
                println!("  wrote {} files to {}", run.written.len(), args.out.display());
                println!("  look at {}/tables.md and the figures there", args.out.display());
            })
        }
        Command::Simulate(args) => rtkwave::simulate_cmd::run(args).map(|report| print!("{report}")),
        Command::Solve(args) => rtkwave::solve_cmd::run_for_exit(args).map(|summary| {
            for w in &summary.warnings {
                eprintln!("rtkwave: warning: {w}");
            }
            print!("{summary}");
        }),
        Command::Compare(args) => {
            rtkwave::compare_cmd::run(args, |n| rtkwave::progress::Progress::stderr_if_terminal(n, "compare")).map(
                |run| {
                    // Both runs read the same files: print each warning once.
                    let mut warnings: Vec<&String> = Vec::new();
                    for w in run.standard.result.summary.warnings.iter().chain(&run.wavelet.result.summary.warnings) {
                        if !warnings.contains(&w) {
                            warnings.push(w);
                        }
                    }
                    for w in warnings {
                        eprintln!("rtkwave: warning: {w}");
                    }
                    print!("{}", run.comparison);
                    println!("  wrote {} files to {}", run.written.len(), args.out_dir.display());
                },
            )
        }
        Command::Batch(args) => rtkwave::batch_cmd::run(args).and_then(|run| {
            print!("{}", run.table());
            match run.failures() {
                0 => Ok(()),
                n => Err(rtkwave::Error::Argument(format!("{n} of {} baselines failed", run.results.len()))),
            }
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rtkwave: error: {e}");
            ExitCode::FAILURE
        }
    }
}
