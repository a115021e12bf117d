//! The subcommands. Each exists only when it works.

mod analyze;
mod bench_charts;
mod calibrate;
mod check;
mod completions;
mod emulate;
mod import;
mod inspect;
mod plot;
mod ports;
mod recover;
mod report;
mod run;
mod run_dem;
mod run_passes;
mod run_reduced;
mod structure_fig;
mod sweep;
mod sweep_collect;
mod sweep_slurm;
mod sweep_spec;

use clap::{Parser, Subcommand};

/// Washboard-road experiments: lab runs, simulations and their analysis,
/// all as sessions (a directory with `session.toml` and Parquet tables).
#[derive(Debug, Parser)]
#[command(name = "washboard", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    Run(run::Args),
    Emulate(emulate::Args),
    Import(import::Args),
    Inspect(inspect::Args),
    Analyze(analyze::Args),
    Plot(plot::Args),
    Report(report::Args),
    Recover(recover::Args),
    Check(check::Args),
    Ports(ports::Args),
    Completions(completions::Args),
    Sweep(sweep::Args),
    Calibrate(calibrate::Args),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Emulate(args) => emulate::run(args),
        Command::Import(args) => import::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Report(args) => report::run(args),
        Command::Recover(args) => recover::run(args),
        Command::Check(args) => check::run(args),
        Command::Ports(args) => ports::run(args),
        Command::Completions(args) => completions::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Calibrate(args) => calibrate::run(args),
    }
}

/// An error and its causes on one line, `what failed: why: ...`, as
/// `{:#}` prints them, but with a cause left out when the message above
/// it already ends with it. Our own typed errors no longer both print and
/// return their OS error (they used to, and `{:#}` said `file: No such
/// file (os error 2): No such file (os error 2)`); this keeps an error of
/// another crate that does so from printing its cause twice.
pub fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        // The whole message, or its last `: `-separated part: a cause is
        // never dropped for merely ending in the same characters.
        if out == text || out.ends_with(&format!(": {text}")) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}

/// A stop flag set by Ctrl-C (SIGINT) or SIGTERM, so long work ends
/// cleanly with everything recorded kept.
/// Set when a command prints JSON on stdout: its human lines then go to
/// stderr, so that stdout stays one JSON document.
static STDOUT_IS_JSON: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The one-line result of a command ("wrote session ..."): on stdout, or
/// on stderr when stdout is JSON.
/// Sends the human result lines to stderr from now on (see [`say_result`]).
pub(crate) fn stdout_is_json() {
    STDOUT_IS_JSON.store(true, std::sync::atomic::Ordering::Relaxed);
}

pub(crate) fn say_result(line: std::fmt::Arguments<'_>) {
    if STDOUT_IS_JSON.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("{line}");
    } else {
        println!("{line}");
    }
}

pub fn stop_on_ctrl_c() -> anyhow::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst))
        .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))?;
    Ok(stop)
}

#[cfg(test)]
mod tests {
    use super::error_chain;

    /// An error that, like many, names its cause in its message and also
    /// returns it as its source.
    #[derive(Debug)]
    struct Repeats {
        path: String,
        source: std::io::Error,
    }

    impl std::fmt::Display for Repeats {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "{}: {}", self.path, self.source)
        }
    }

    impl std::error::Error for Repeats {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.source)
        }
    }

    #[test]
    fn a_cause_the_message_above_already_ends_with_is_printed_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let typed = Repeats {
            path: "out/checkpoint.bin".into(),
            source: io,
        };
        let e = anyhow::Error::new(typed).context("reading the checkpoint of out");
        assert_eq!(
            error_chain(&e),
            "reading the checkpoint of out: out/checkpoint.bin: no such file"
        );
        // Causes that add something are all kept, in order.
        let e = anyhow::anyhow!("bad value")
            .context("line 3")
            .context("reading spec.toml");
        assert_eq!(error_chain(&e), "reading spec.toml: line 3: bad value");
    }

    #[test]
    fn our_io_errors_name_the_os_error_once_even_in_a_plain_chain() {
        let io = || std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let errors: Vec<anyhow::Error> = vec![
            washboard_session::Error::Io {
                path: "a.toml".into(),
                error: io(),
            }
            .into(),
            washboard_dem::DemError::Io {
                path: "a.toml".into(),
                error: io(),
            }
            .into(),
            washboard_rig::device::DeviceError::Io {
                port: "a.toml".into(),
                error: io(),
            }
            .into(),
        ];
        for e in errors {
            // Once, and first; a port's error may add a hint after it.
            let text = format!("{:#}", e.context("reading"));
            assert!(text.starts_with("reading: a.toml: no such file"), "{text}");
            assert_eq!(text.matches("no such file").count(), 1, "{text}");
        }
    }
}
