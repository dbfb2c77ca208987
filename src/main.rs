//! The `latentbn` command line: a thin shell over the library.

mod cli;

/// mimalloc instead of glibc malloc: the GP-LVM allocates a few MiB of ψ blocks per bound
/// evaluation, and glibc hands such blocks back to the kernel and faults them in again every
/// time (a fifth of the evaluation time in page faults, measured; see BENCHMARKS.md).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's `mi_option_purge_delay` (the same index in the v2 and v3 `mimalloc.h`;
/// libmimalloc-sys names no constant for it).
const MI_OPTION_PURGE_DELAY: std::ffi::c_int = 15;

unsafe extern "C" {
    /// mimalloc's `mi_option_set`, exported by the allocator linked above.
    fn mi_option_set(option: std::ffi::c_int, value: std::ffi::c_long);
}

/// Keeps freed memory for 10 s before returning it to the kernel. mimalloc's default (10 ms,
/// times 10 for arenas) hands the ψ blocks of one bound evaluation back before the next one
/// allocates them again, so each evaluation faulted fresh zeroed pages in: 10 400 page faults
/// in 60 iterations of a 14 000-row stream against 580 with the delay (BENCHMARKS.md).
/// A `MIMALLOC_PURGE_DELAY` in the environment is left to rule.
fn keep_freed_memory() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: an option setter of the linked allocator, called with a valid option index.
        unsafe { mi_option_set(MI_OPTION_PURGE_DELAY, 10_000) };
    }
}

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    keep_freed_memory();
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
