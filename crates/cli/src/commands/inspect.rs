//! `washboard inspect`: what a session holds, for a person or a script.

use std::path::PathBuf;

use anyhow::Context;
use washboard_session::summary::Summary;
use washboard_session::{Session, Status};

/// Summarise a session: source, status, rotations, duration, speed,
/// samples per rotation, gaps and the event log; for a DEM run counted in
/// passes, whether it kept a checkpoint to continue or extend it from.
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
        if args.session.join(super::run_passes::CHECKPOINT).is_file() {
            // What can be done with it, since the checkpoint is ours and not
            // part of the session format.
            let what = match session.meta.status {
                Status::Recording => "`washboard run SCENE -o DIR --resume` continues the run",
                Status::Complete | Status::Recovered => {
                    "`washboard run SCENE -o DIR --resume --passes M` extends the run"
                }
                _ => "the run cannot be continued from it",
            };
            println!(
                "checkpoint {} (the state after the last pass): {what}",
                super::run_passes::CHECKPOINT
            );
        }
    }
    Ok(())
}
