//! The subcommands. Each exists only when it works.

mod analyze;
mod bench_charts;
mod calibrate;
mod check;
mod emulate;
mod import;
mod inspect;
mod plot;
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
        Command::Sweep(args) => sweep::run(args),
        Command::Calibrate(args) => calibrate::run(args),
    }
}

/// A stop flag set by Ctrl-C (SIGINT) or SIGTERM, so long work ends
/// cleanly with everything recorded kept.
pub fn stop_on_ctrl_c() -> anyhow::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, std::sync::atomic::Ordering::SeqCst))
        .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))?;
    Ok(stop)
}
