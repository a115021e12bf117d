//! The subcommands. Each exists only when it works.

mod check;
mod import;
mod inspect;
mod recover;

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
    Import(import::Args),
    Inspect(inspect::Args),
    Recover(recover::Args),
    Check(check::Args),
}

pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Import(args) => import::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Recover(args) => recover::run(args),
        Command::Check(args) => check::run(args),
    }
}
