//! The washboard session: the one format every source writes and every
//! consumer reads.
//!
//! A session is a directory: `session.toml` (id, creation time, source and
//! a full copy of its description, run parameters, status, event log) and
//! tidy Parquet tables with SI units in the column names. While a session
//! records, rotations go into an append-only journal that survives
//! `kill -9` and power loss at any byte; the tables are written when it
//! closes or is recovered. See [`store`] for the layout and [`tables`] for
//! the columns.
//!
//! This is the only crate of the workspace that uses polars.

pub mod config;
pub mod error;
mod fsutil;
pub mod grains;
pub mod import;
pub mod journal;
pub mod layout;
pub mod meta;
pub mod rotation;
mod sheet;
pub mod store;
pub mod summary;
pub mod tables;

pub use config::{RigConfig, RigKind};
pub use error::{Error, Result};
pub use meta::{
    Event, EventKind, RunParameters, SessionMeta, Source, SourceKind, Status, TableDigest,
};
pub use rotation::{BedProfile, Rotation, WheelTrack};
pub use store::{Recovery, Salvage, Session, SessionWriter, read_meta, recover, salvage};
