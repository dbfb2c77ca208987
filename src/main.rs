//! The `latentbn` command line: a thin shell over the library.

mod cli;

/// mimalloc instead of glibc malloc: the GP-LVM allocates a few MiB of ψ blocks per bound
/// evaluation, and glibc hands such blocks back to the kernel and faults them in again every
/// time (a fifth of the evaluation time in page faults, measured; see BENCHMARKS.md).
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc's `mi_option_allow_large_os_pages` and `mi_option_purge_delay` (the same indices in
/// the v2 and v3 `mimalloc.h`; libmimalloc-sys names no constant for the second).
const MI_OPTION_ALLOW_LARGE_OS_PAGES: std::ffi::c_int = 6;
const MI_OPTION_PURGE_DELAY: std::ffi::c_int = 15;

unsafe extern "C" {
    /// mimalloc's `mi_option_set`, exported by the allocator linked above.
    fn mi_option_set(option: std::ffi::c_int, value: std::ffi::c_long);
    /// The C library's `prctl`.
    #[cfg(target_os = "linux")]
    fn prctl(option: std::ffi::c_int, ...) -> std::ffi::c_int;
}

/// `PR_SET_THP_DISABLE` of `<linux/prctl.h>`.
#[cfg(target_os = "linux")]
const PR_SET_THP_DISABLE: std::ffi::c_int = 41;

/// The allocator's options, each unless the environment sets it:
/// - freed memory is kept 10 s before it goes back to the kernel: with mimalloc's default the
///   ψ blocks of one bound evaluation went back before the next evaluation allocated them
///   again, and every evaluation faulted zeroed pages in (17 000 page faults in 100 iterations
///   of a 14 000-row stream, against 570);
/// - no transparent huge pages: on a kernel that compacts memory for them on demand
///   (`defrag = madvise`), a short process such as `bn learn` spent up to 0.35 s of system
///   time in one run out of four, against 0.02 s without them (BENCHMARKS.md). mimalloc's own
///   switch (`allow_thp`) is read when it initialises, before `main`, and its large-page option
///   alone still left the first arena advised for huge pages (their zeroing was a quarter of a
///   `bn learn` profile), so the process opts out with `prctl` unless `MIMALLOC_ALLOW_THP` is
///   set. A GP-LVM fit of 14 000 rows runs as fast either way (1.9 s for 150 iterations).
fn tune_allocator() {
    #[cfg(target_os = "linux")]
    if std::env::var_os("MIMALLOC_ALLOW_THP").is_none() {
        // SAFETY: prctl with integer arguments (the unused ones must be 0); it changes only this
        // process's memory policy, and a kernel without it returns an error, which changes
        // nothing.
        let zero: std::ffi::c_ulong = 0;
        unsafe { prctl(PR_SET_THP_DISABLE, 1 as std::ffi::c_ulong, zero, zero, zero) };
    }
    for (option, env, value) in [
        (MI_OPTION_PURGE_DELAY, "MIMALLOC_PURGE_DELAY", 10_000),
        (
            MI_OPTION_ALLOW_LARGE_OS_PAGES,
            "MIMALLOC_ALLOW_LARGE_OS_PAGES",
            0,
        ),
    ] {
        if std::env::var_os(env).is_none() {
            // SAFETY: an option setter of the linked allocator, called with a valid index.
            unsafe { mi_option_set(option, value) };
        }
    }
}

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    tune_allocator();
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
