//! The `kinescope` binary: a thin shell over the library. Errors are printed here, once.

use std::process::ExitCode;

/// mimalloc keeps the memory a frame frees for the next frame's arrays, where glibc
/// returns large blocks to the kernel and the next frame pays a page fault for every
/// 4 KiB it writes again (a third of the per-frame cost at a million entities).
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `mi_option_purge_delay` in the mimalloc 3 bundled with libmimalloc-sys 0.1.49 (the
/// 16th entry of `mi_option_e` in its mimalloc.h; the crate does not name it).
const PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// mimalloc 3's default purge delay (milliseconds), which identifies the option above.
const DEFAULT_PURGE_DELAY: std::ffi::c_long = 1000;

/// Memory freed is returned to the system at once rather than a second later: a frame
/// frees arrays of up to a hundred megabytes (a million-entity tree's build) just
/// before it allocates others of the same size, and with the delay both count towards
/// the process's peak. Arrays worth keeping are kept by the program itself (a frame's
/// spares go to the next). `MIMALLOC_PURGE_DELAY` in the environment still rules.
fn purge_freed_memory_at_once() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_some() {
        return;
    }
    // SAFETY: both calls take and return plain integers; they are made before any other
    // thread exists (mimalloc documents `mi_option_set` as not thread-safe). The option
    // is only set when the index holds the purge delay's documented default, so a
    // different enum layout leaves mimalloc as it is.
    unsafe {
        if libmimalloc_sys::mi_option_get(PURGE_DELAY) == DEFAULT_PURGE_DELAY {
            libmimalloc_sys::mi_option_set(PURGE_DELAY, 0);
        }
    }
}

fn main() -> ExitCode {
    purge_freed_memory_at_once();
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
