//! The `rtkwave` binary: parses the command line and dispatches to the subcommand's module. Errors end as one
//! line on stderr and a non-zero exit code (1 for a failed run; clap uses 2 for usage errors).

use clap::Parser;
use rtkwave::cli::{Cli, Command};
use std::process::ExitCode;

fn main() -> ExitCode {
    keep_freed_memory();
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

/// Keeps memory that the process frees for its own reuse instead of handing it back to the kernel.
///
/// glibc's allocator unmaps a freed block above its mmap threshold (128 KiB, raised as blocks are freed) and
/// trims the heap above its trim threshold; the next allocation of that size then faults in fresh pages, which
/// the kernel zeroes (≈ 3 µs per 4 KiB page on the 2-core VMs: `clear_page_erms` was 3.6 % of an 8-baseline
/// `rtkwave batch`). A run parses its files into buffers of megabytes, and a batch builds and drops one engine and
/// one output per baseline, so the same sizes come back again and again. With both thresholds raised (mmap at
/// 32 MiB, glibc's largest, trim at 256 MiB) the memory is reused: on the 1 h UPC L1+L2 WAV solve 6 261 → 4 845
/// page faults and 0.122 → 0.117 s of CPU (min of 10, peak RSS 26.1 → 27.2 MB); on the 8-baseline batch bench
/// 9 039 → 7 098 faults with two threads, 0.290 → 0.274 s wall (min of 20; docs/PERFORMANCE.md, session 7). The
/// peak is unchanged (memory is retained at it, not grown beyond it). Other platforms and C libraries: nothing.
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const M_TRIM_THRESHOLD: i32 = -1;
        const M_MMAP_THRESHOLD: i32 = -3;
        extern "C" {
            fn mallopt(param: i32, value: i32) -> i32;
        }
        // SAFETY: `mallopt` only sets allocator parameters; it is called before any other thread exists. A
        // refused value (return 0) leaves glibc's default, which is correct, only slower.
        unsafe {
            mallopt(M_MMAP_THRESHOLD, 32 << 20);
            mallopt(M_TRIM_THRESHOLD, 256 << 20);
        }
    }
}
