//! `washboard recover`: close a session whose writer died.

use std::path::PathBuf;

use anyhow::Context;

/// Rebuild a session whose recorder died (killed, crashed, power lost).
///
/// Every complete rotation in the journal is kept, bit for bit; a torn or
/// corrupted record is dropped and reported in the event log. The status
/// becomes `recovered`. Refused while a recorder still holds the session.
///
/// With --salvage, a closed session whose tables do not all read (a
/// truncated or altered file): every intact table and every rotation they
/// name is kept, each damaged table is moved aside as NAME.damaged, and
/// the event log says what was lost.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Session directory.
    session: PathBuf,
    /// Salvage a closed session with a damaged table (see above).
    #[arg(long)]
    salvage: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.salvage {
        let s = washboard_session::salvage(&args.session)
            .with_context(|| format!("salvaging session {}", args.session.display()))?;
        for (name, why) in &s.lost {
            eprintln!("lost {name} (kept as {name}.damaged): {why}");
        }
        println!(
            "salvaged {} rotations into {} from its intact tables; {} table(s) lost",
            s.rotations,
            args.session.display(),
            s.lost.len()
        );
        return Ok(());
    }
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
