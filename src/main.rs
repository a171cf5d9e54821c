//! The `rivernav` command line: parses arguments and calls the library.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    // SAFETY: the first statements of `main`; no other thread exists yet.
    unsafe {
        rivernav::camera::prefer_more_lavapipe_threads();
        rivernav::threads::let_candles_workers_sleep_sooner();
    }
    rivernav::memory::keep_freed_memory();
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            // No window can open here: status 2, as for a usage error.
            match err.downcast_ref::<cli::NoWindow>() {
                Some(_) => std::process::ExitCode::from(2),
                None => std::process::ExitCode::FAILURE,
            }
        }
    }
}
