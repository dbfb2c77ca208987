//! The `latentbn` command line: a thin shell over the library.

mod cli;

/// mimalloc instead of glibc malloc: the GP-LVM allocates a few MiB of ψ blocks per bound
/// evaluation, and glibc hands such blocks back to the kernel and faults them in again every
/// time (a fifth of the evaluation time in page faults, measured; see BENCHMARKS.md).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes joined by ": ".
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
