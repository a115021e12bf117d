//! `washboard inspect`: what a session holds, for a person or a script.

use std::path::PathBuf;

use anyhow::Context;
use washboard_session::Session;
use washboard_session::summary::Summary;

/// Summarise a session: source, status, rotations, duration, speed,
/// samples per rotation, gaps and the event log.
///
/// A session still recording (or whose writer died) is read from its
/// journal without changing it.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Session directory.
    session: PathBuf,
    /// Print the same facts as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let session = Session::open(&args.session)
        .with_context(|| format!("reading session {}", args.session.display()))?;
    let summary = Summary::of(&session);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{summary}");
    }
    Ok(())
}
