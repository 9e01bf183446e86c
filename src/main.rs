//! `cl1`: the command-line tool of the cl1 framework.
//!
//! Exit status: 0 on success, 1 when a computation completed but failed its own checks or
//! failed internally, 2 on bad input (a malformed world file, a bad argument, a missing
//! file), 130/143 when stopped by SIGINT/SIGTERM (nothing written). Errors are one line on
//! stderr naming the file, line, column and field.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let _ = cl1_systems::link();
    let args = cli::Cli::parse();
    cli::signals::install();
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            if let cl1::Error::Interrupted { signal } = e {
                ExitCode::from(cl1::interrupt::exit_status(signal))
            } else if e.is_bad_input() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
