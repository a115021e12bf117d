//! The names inside a session directory, in one place: what the session
//! format itself holds, and the files the engines and the analysis keep
//! beside it.
//!
//! | name | written by | what |
//! | --- | --- | --- |
//! | [`META`] `session.toml` | every source | id, source, run parameters, status, events, table digests |
//! | [`JOURNAL`] `journal.wbj` | the writer, while recording | the append-only journal ([`crate::journal`]) |
//! | [`ROTATIONS`], [`PROFILES`], [`WHEEL`] | on close | the tables ([`crate::tables`]) |
//! | [`GRAINS`] `grains.parquet` | DEM runs | grain snapshots ([`crate::grains`]) |
//! | [`CHECKPOINT`] `checkpoint.bin` | DEM runs counted in passes | the engine state after the last pass, to resume or extend from |
//! | [`BLOWUP`] `blowup.bin` | a DEM pass that blew up | the engine state where it did, beside the aborted session |
//! | [`ANALYSIS_DIR`]`/`[`METRICS`], [`EVENTS`], [`SUMMARY`] | `washboard analyze` | per-rotation metrics, onset and coarsening events, the session's summary |
//!
//! A `NAME.damaged` file is a table that `recover --salvage` found
//! damaged and set aside.

pub use crate::journal::FILE_NAME as JOURNAL;
pub use crate::store::{GRAINS_FILE as GRAINS, META_FILE as META};
pub use crate::tables::{PROFILES, ROTATIONS, WHEEL};

pub const CHECKPOINT: &str = "checkpoint.bin";
pub const BLOWUP: &str = "blowup.bin";
pub const ANALYSIS_DIR: &str = "analysis";
pub const METRICS: &str = "metrics.parquet";
pub const EVENTS: &str = "events.parquet";
pub const SUMMARY: &str = "summary.json";
