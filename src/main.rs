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
    // latentbn chooses its own graphics adapter (figures prefer the software one); Mesa's
    // implicit device-select Vulkan layer would only connect to Wayland to rank devices and, on
    // a headless machine, print a libwayland warning on stderr. Set before any thread starts.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: the process is still single-threaded here; nothing reads the environment
        // concurrently.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    let args = match cli::Cli::try_parse() {
        Ok(a) => a,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap's message, kept to its first line.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("invalid arguments");
            eprintln!("{first} (see --help)");
            return ExitCode::from(2);
        }
    };
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of causes joined by ": ".
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}
