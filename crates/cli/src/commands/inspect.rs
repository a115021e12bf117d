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
    let session = match Session::open(&args.session) {
        Ok(session) => session,
        Err(damage) => return inspect_damaged(&args, damage),
    };
    let summary = Summary::of(&session);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{summary}");
        if args
            .session
            .join(washboard_session::layout::CHECKPOINT)
            .is_file()
        {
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
                washboard_session::layout::CHECKPOINT
            );
        }
    }
    Ok(())
}

/// A session whose tables do not read: what its `session.toml` says (id,
/// status, source, run conditions, tables and their digests, the event
/// log), then the error that names the damaged table, and a failure exit.
fn inspect_damaged(args: &Args, damage: washboard_session::Error) -> anyhow::Result<()> {
    let dir = &args.session;
    let meta = washboard_session::read_meta(dir)
        .with_context(|| format!("reading session {}", dir.display()))?;
    if args.json {
        let tables: serde_json::Map<String, serde_json::Value> = meta
            .tables
            .iter()
            .map(|(name, d)| {
                (
                    name.clone(),
                    serde_json::json!({"bytes": d.bytes, "crc32": d.crc32}),
                )
            })
            .collect();
        let v = serde_json::json!({
            "id": meta.id,
            "created": meta.created.to_rfc3339(),
            "status": meta.status.as_str(),
            "source_kind": meta.source.kind.as_str(),
            "source_name": meta.source.name,
            "circumference_m": meta.run.circumference_m,
            "tables": tables,
            "events": meta.events.len(),
            "damage": damage.to_string(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        println!("session    {} ({})", meta.id, meta.status.as_str());
        println!("created    {}", meta.created.to_rfc3339());
        println!(
            "source     {}: {}",
            meta.source.kind.as_str(),
            meta.source.name
        );
        println!("track      {:.1} mm around", meta.run.circumference_m * 1e3);
        for (name, d) in &meta.tables {
            println!("table      {name}: {} bytes, crc32 {}", d.bytes, d.crc32);
        }
        println!("events     {}", meta.events.len());
        for e in &meta.events {
            println!(
                "  {} {:<9} {}",
                e.t.to_rfc3339(),
                e.kind.as_str(),
                e.message
            );
        }
    }
    Err(anyhow::Error::new(damage).context(format!(
        "{}: the metadata above reads, but the tables do not; `washboard recover --salvage {}` \
         keeps every intact table and rotation",
        dir.display(),
        dir.display()
    )))
}
