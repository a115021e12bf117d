//! `washboard`: record, import, inspect and analyse washboard-road
//! sessions. This binary only parses arguments, resolves settings and
//! reports errors; the work is done by the library crates.

mod commands;
mod progress;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    quiet_on_closed_stdout();
    let cli = commands::Cli::parse();
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The whole chain: what failed, and why, down to the file and line.
            eprintln!("error: {}", commands::error_chain(&e));
            ExitCode::FAILURE
        }
    }
}

/// `washboard inspect S | head` closes our stdout early. Rust ignores
/// SIGPIPE, so the next `println!` panics with "Broken pipe"; a reader
/// going away is not an error of ours. Exit quietly with the status a
/// SIGPIPE death would give (128 + 13), as other command-line tools do,
/// and leave every other panic to the default hook.
fn quiet_on_closed_stdout() {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let message = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if message.contains("failed printing to stdout") && message.contains("Broken pipe") {
            std::process::exit(141);
        }
        default_hook(info);
    }));
}
