//! `washboard`: record, import, inspect and analyse washboard-road
//! sessions. This binary only parses arguments, resolves settings and
//! reports errors; the work is done by the library crates.

mod commands;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = commands::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The whole chain: what failed, and why, down to the file and line.
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
