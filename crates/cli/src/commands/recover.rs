//! `washboard recover`: close a session whose writer died.

use std::path::PathBuf;

use anyhow::Context;

/// Rebuild a session whose recorder died (killed, crashed, power lost).
///
/// Every complete rotation in the journal is kept, bit for bit; a torn or
/// corrupted record is dropped and reported in the event log. The status
/// becomes `recovered`. Refused while a recorder still holds the session.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Session directory.
    session: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let recovery = washboard_session::recover(&args.session)
        .with_context(|| format!("recovering session {}", args.session.display()))?;
    let damaged: u64 = recovery.damage.iter().map(|d| d.len).sum();
    println!(
        "recovered {} rotations into {}; {damaged} damaged journal bytes discarded",
        recovery.rotations,
        args.session.display()
    );
    Ok(())
}
