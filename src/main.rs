//! The `kinescope` binary: a thin shell over the library. Errors are printed here, once.

use std::process::ExitCode;

/// mimalloc keeps the memory a frame frees for the next frame's arrays, where glibc
/// returns large blocks to the kernel and the next frame pays a page fault for every
/// 4 KiB it writes again (a third of the per-frame cost at a million entities).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    match kinescope::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            // Interrupted by Ctrl-C: the shell's convention for SIGINT.
            if matches!(e.downcast_ref(), Some(kinescope::Error::Cancelled)) {
                ExitCode::from(130)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
