//! `cl1`: the command-line tool of the cl1 framework.
//!
//! Exit status: 0 on success, 1 when a computation completed but failed its own checks or
//! failed internally (out of memory included), 2 on bad input (a malformed world file, a bad
//! argument, a missing file, an output path cl1 may not write), 130/143 when stopped by
//! SIGINT/SIGTERM (nothing written). Errors are one line on stderr naming the file, line,
//! column and field.

mod cli;

use clap::Parser;

/// Failed allocations end in one line and a clean exit, not an abort ([`cli::memory`]).
#[global_allocator]
static ALLOCATOR: cli::memory::Guarded = cli::memory::Guarded;

fn main() {
    cli::memory::reserve();
    let _ = cl1_systems::link();
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(e) => cli::exit::now(cli::usage_error(&e)),
    };
    cli::signals::install();
    let status = match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", cl1::input_error::one_line(&e.to_string()));
            if let cl1::Error::Interrupted { signal } = e {
                cl1::interrupt::exit_status(signal)
            } else if e.is_bad_input() {
                2
            } else {
                1
            }
        }
    };
    // Not a return from main: the C library's exit handlers would wait for OpenBLAS's threads.
    cli::exit::now(status)
}
