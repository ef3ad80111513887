//! The `kinescope` binary: a thin shell over the library. Errors are printed here, once.

use std::process::ExitCode;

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
