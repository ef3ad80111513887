//! The `kinescope` binary: a thin shell over the library. Errors are printed here, once.

use std::process::ExitCode;

fn main() -> ExitCode {
    match kinescope::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
