//! The `rivernav` command line: parses arguments and calls the library.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    // SAFETY: the first statement of `main`; no other thread exists yet.
    unsafe { rivernav::camera::prefer_more_lavapipe_threads() };
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
