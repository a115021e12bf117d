//! Writing, reading and recovering session directories.
//!
//! ```text
//! SESSION_DIR/
//!   session.toml        metadata, status, event log (rewritten atomically)
//!   journal.wbj         append-only records while recording (removed on close)
//!   rotations.parquet   written on close or recovery
//!   profiles.parquet
//!   wheel.parquet
//!   grains.parquet      DEM grain snapshots, when there are any
//! ```

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::fsutil;
use crate::grains::Snapshot;
use crate::journal::{self, Damage, Entry};
use crate::meta::{Event, EventKind, RunParameters, SessionMeta, Source, Status};
use crate::rotation::Rotation;
use crate::tables;

pub const META_FILE: &str = "session.toml";
/// Grain snapshots of DEM sessions.
pub const GRAINS_FILE: &str = "grains.parquet";

/// Appends rotations to a new session, one durable record at a time.
///
/// Each [`append`](Self::append) returns only after the record is on disk,
/// so a writer killed at any byte loses at most the rotation it was
/// writing. While it lives, the writer holds an exclusive lock on the
/// journal, so `recover` cannot run under a live recording.
#[derive(Debug)]
pub struct SessionWriter {
    dir: PathBuf,
    meta: SessionMeta,
    journal: File,
    last_rotation: Option<u32>,
    rotations: usize,
}

impl SessionWriter {
    /// Creates `dir` (which must not exist, or be empty) and starts a
    /// session in it with status `recording`.
    pub fn create(dir: &Path, source: Source, run: RunParameters) -> Result<Self> {
        if !(run.circumference_m.is_finite() && run.circumference_m > 0.0) {
            return Err(Error::invalid(
                dir,
                format!(
                    "circumference {} m must be a finite number > 0",
                    run.circumference_m
                ),
            ));
        }
        if dir.exists() {
            let empty = fs::read_dir(dir)
                .map_err(|e| Error::io(dir, e))?
                .next()
                .is_none();
            if !empty {
                return Err(Error::state(
                    dir,
                    "already exists and is not empty; choose a new session directory",
                ));
            }
        }
        fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let meta = SessionMeta::new(source, run);
        fsutil::write_atomic(&dir.join(META_FILE), meta.to_toml().as_bytes())?;
        let journal_path = dir.join(journal::FILE_NAME);
        let mut journal = OpenOptions::new()
            .create_new(true)
            .append(true)
            .open(&journal_path)
            .map_err(|e| Error::io(&journal_path, e))?;
        journal
            .try_lock()
            .map_err(|e| Error::state(&journal_path, format!("cannot lock the journal: {e}")))?;
        journal
            .write_all(journal::HEADER)
            .and_then(|()| journal.sync_all())
            .map_err(|e| Error::io(&journal_path, e))?;
        fsutil::sync_dir(dir)?;
        Ok(SessionWriter {
            dir: dir.to_path_buf(),
            meta,
            journal,
            last_rotation: None,
            rotations: 0,
        })
    }

    /// Reopens a session that is still `recording` (its writer died or was
    /// stopped) to continue it, as a resumed simulation does: the journal
    /// is rewritten (atomically, through a temporary file) with its complete
    /// entries minus the rotations numbered `drop_rotations_from` or above
    /// and the snapshots later than `drop_snapshots_after_t_s` (what the
    /// resumed run will produce again), and appending continues after them.
    /// Events are all kept. A torn or damaged record is dropped and logged.
    pub fn resume(
        dir: &Path,
        drop_rotations_from: u32,
        drop_snapshots_after_t_s: f64,
    ) -> Result<Self> {
        let (meta, journal_path, old) = open_abandoned_journal(dir, "it cannot be continued")?;
        drop(old); // reopened for writing below
        let bytes = fs::read(&journal_path).map_err(|e| Error::io(&journal_path, e))?;
        let contents = journal::decode(&bytes).map_err(|message| Error::Journal {
            path: journal_path.clone(),
            message,
        })?;
        let mut out = journal::HEADER.to_vec();
        let (mut last_rotation, mut rotations) = (None, 0);
        let mut dropped = (0usize, 0usize);
        for entry in &contents.entries {
            let keep = match entry {
                Entry::Rotation(r) => r.rotation < drop_rotations_from,
                Entry::Snapshot(s) => s.t_s <= drop_snapshots_after_t_s,
                Entry::Event(_) => true,
            };
            if !keep {
                match entry {
                    Entry::Rotation(_) => dropped.0 += 1,
                    _ => dropped.1 += 1,
                }
                continue;
            }
            if let Entry::Rotation(r) = entry {
                last_rotation = Some(r.rotation);
                rotations += 1;
            }
            out.extend_from_slice(&journal::encode(entry));
        }
        let damaged: u64 = contents.damage.iter().map(|d| d.len).sum();
        fsutil::write_atomic(&journal_path, &out)?;
        let journal = OpenOptions::new()
            .append(true)
            .open(&journal_path)
            .map_err(|e| Error::io(&journal_path, e))?;
        journal
            .try_lock()
            .map_err(|e| Error::state(&journal_path, format!("cannot lock the journal: {e}")))?;
        let mut w = SessionWriter {
            dir: dir.to_path_buf(),
            meta,
            journal,
            last_rotation,
            rotations,
        };
        w.log(Event::now(
            EventKind::Info,
            format!(
                "resumed: kept {rotations} rotations; dropped {} rotations and {} snapshots \
                 the resumed run makes again, and {damaged} damaged journal bytes",
                dropped.0, dropped.1
            ),
        ))?;
        Ok(w)
    }

    /// Puts a closed session (`complete` or `recovered`) back to
    /// `recording`, so that [`resume`](Self::resume) can continue it: a DEM
    /// run extended past the passes it was started for. Its rotations and
    /// grain snapshots are read back from the Parquet tables (checked
    /// against their digests) into a new journal, written atomically; the
    /// event log stays in `session.toml`. Only then does the status change,
    /// so a crash in between leaves the session closed as it was (the stray
    /// journal is replaced by the next reopen). The tables stay on disk
    /// until the session is closed again.
    pub fn reopen(dir: &Path) -> Result<()> {
        let session = Session::open(dir)?;
        let mut meta = session.meta.clone();
        if !matches!(meta.status, Status::Complete | Status::Recovered) {
            return Err(Error::state(
                dir,
                format!(
                    "session is {}: only a complete or recovered session can be continued",
                    meta.status.as_str()
                ),
            ));
        }
        let mut bytes = journal::HEADER.to_vec();
        for r in &session.rotations {
            bytes.extend_from_slice(&journal::encode(&Entry::Rotation(r.clone())));
        }
        for s in session.snapshots()? {
            bytes.extend_from_slice(&journal::encode(&Entry::Snapshot(s)));
        }
        fsutil::write_atomic(&dir.join(journal::FILE_NAME), &bytes)?;
        meta.status = Status::Recording;
        fsutil::write_atomic(&dir.join(META_FILE), meta.to_toml().as_bytes())?;
        fsutil::sync_dir(dir)
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn meta(&self) -> &SessionMeta {
        &self.meta
    }

    /// Rotations appended so far.
    pub fn rotations(&self) -> usize {
        self.rotations
    }

    /// Appends one complete rotation and flushes it to disk. Rotation
    /// numbers must increase.
    pub fn append(&mut self, rotation: &Rotation) -> Result<()> {
        let journal_path = self.dir.join(journal::FILE_NAME);
        rotation
            .check()
            .map_err(|m| Error::invalid(&journal_path, m))?;
        if let Some(last) = self.last_rotation
            && rotation.rotation <= last
        {
            return Err(Error::invalid(
                &journal_path,
                format!(
                    "rotation {} does not follow rotation {last}: numbers must increase",
                    rotation.rotation
                ),
            ));
        }
        self.write_record(&Entry::Rotation(rotation.clone()))?;
        self.last_rotation = Some(rotation.rotation);
        self.rotations += 1;
        Ok(())
    }

    /// Appends a grain snapshot (DEM sessions), durably.
    pub fn append_snapshot(&mut self, snapshot: &Snapshot) -> Result<()> {
        if snapshot.ids.len() != snapshot.grains.len() {
            return Err(Error::invalid(
                self.dir.join(journal::FILE_NAME),
                format!(
                    "snapshot at t = {} s has {} ids for {} grains",
                    snapshot.t_s,
                    snapshot.ids.len(),
                    snapshot.grains.len()
                ),
            ));
        }
        self.write_record(&Entry::Snapshot(snapshot.clone()))
    }

    /// Adds an entry to the event log, durably.
    pub fn log(&mut self, event: Event) -> Result<()> {
        self.write_record(&Entry::Event(event))
    }

    fn write_record(&mut self, entry: &Entry) -> Result<()> {
        let record = journal::encode(entry);
        self.journal
            .write_all(&record)
            .and_then(|()| self.journal.sync_data())
            .map_err(|e| Error::io(self.dir.join(journal::FILE_NAME), e))
    }

    /// Closes the session: writes the Parquet tables and sets `status`
    /// (`complete` or `aborted`).
    pub fn finish(self, status: Status) -> Result<SessionMeta> {
        let SessionWriter { dir, journal, .. } = self;
        Ok(finalize(&dir, status, journal)?.meta)
    }
}

/// Whether a new session may be written at `out`: `Ok(false)` when
/// nothing is there, `Ok(true)` when an old session is there and `replace`
/// allows replacing it; an error for anything else in the way.
pub fn check_replaceable(out: &Path, replace: bool) -> Result<bool> {
    if !out.exists() {
        return Ok(false);
    }
    if !replace {
        return Err(Error::state(
            out,
            "already exists; choose another output directory or pass --force",
        ));
    }
    if !out.join(META_FILE).is_file() {
        return Err(Error::state(
            out,
            "exists and is not a session directory; not replacing it",
        ));
    }
    Ok(true)
}

/// What `recover` found.
#[derive(Debug, Clone)]
pub struct Recovery {
    pub meta: SessionMeta,
    pub rotations: usize,
    pub damage: Vec<Damage>,
}

/// The journal of a session left `recording` by a writer that is gone,
/// opened and locked (so no second writer or recovery starts on it).
/// `refusal` finishes the error for a session that is not `recording`.
fn open_abandoned_journal(dir: &Path, refusal: &str) -> Result<(SessionMeta, PathBuf, File)> {
    let meta = read_meta(dir)?;
    if meta.status != Status::Recording {
        return Err(Error::state(
            dir,
            format!(
                "session is {}, not recording: {refusal}",
                meta.status.as_str()
            ),
        ));
    }
    let journal_path = dir.join(journal::FILE_NAME);
    let journal = File::open(&journal_path).map_err(|e| Error::io(&journal_path, e))?;
    if journal.try_lock().is_err() {
        return Err(Error::state(
            &journal_path,
            "is locked by a live writer: the session is still recording",
        ));
    }
    Ok((meta, journal_path, journal))
}

/// Rebuilds a session whose writer died: every complete rotation in the
/// journal is kept, damaged bytes are reported in the event log, and the
/// status becomes `recovered`.
pub fn recover(dir: &Path) -> Result<Recovery> {
    let (_, _, journal) = open_abandoned_journal(dir, "there is nothing to recover")?;
    finalize(dir, Status::Recovered, journal)
}

/// What `salvage` kept and lost.
#[derive(Debug, Clone)]
pub struct Salvage {
    pub meta: SessionMeta,
    pub rotations: usize,
    /// Each table that did not read, and why; it is kept beside the
    /// session as `NAME.damaged`.
    pub lost: Vec<(String, String)>,
}

/// Rebuilds a closed session whose tables do not all read (a truncated or
/// altered file): every intact table is kept, every rotation any of them
/// names is kept with the parts they hold, each damaged table is moved
/// aside as `NAME.damaged` (nothing is deleted), what was lost goes into
/// the event log, and the status becomes `recovered`. A session still
/// recording is [`recover`]ed instead; one whose tables all read is left
/// alone.
pub fn salvage(dir: &Path) -> Result<Salvage> {
    let mut meta = read_meta(dir)?;
    if meta.status == Status::Recording {
        return Err(Error::state(
            dir,
            "is still recording (or its writer died): `washboard recover` closes it from its journal",
        ));
    }
    if tables::read_all(dir, &meta.tables).is_ok()
        && meta
            .tables
            .get(GRAINS_FILE)
            .is_none_or(|d| tables::verify(&dir.join(GRAINS_FILE), Some(d)).is_ok())
    {
        return Err(Error::state(
            dir,
            "has no damaged table: nothing to salvage",
        ));
    }
    let (rotations, mut lost) = tables::read_salvageable(dir, &meta.tables);
    let grains_ok = match meta.tables.get(GRAINS_FILE) {
        None => true,
        Some(d) => {
            let path = dir.join(GRAINS_FILE);
            match tables::verify(&path, Some(d)).and_then(|()| crate::grains::read_snapshots(&path))
            {
                Ok(_) => true,
                Err(e) => {
                    lost.push((GRAINS_FILE.to_string(), e.to_string()));
                    false
                }
            }
        }
    };
    for (name, _) in &lost {
        let from = dir.join(name);
        if from.exists() {
            let to = dir.join(format!("{name}.damaged"));
            fs::rename(&from, &to).map_err(|e| Error::io(&from, e))?;
        }
    }
    let grains_digest = meta.tables.get(GRAINS_FILE).cloned().filter(|_| grains_ok);
    meta.tables = tables::write_all(dir, &rotations)?;
    if let Some(d) = grains_digest {
        meta.tables.insert(GRAINS_FILE.to_string(), d);
    }
    for (name, why) in &lost {
        meta.events.push(Event::now(
            EventKind::Recovered,
            format!("salvage: {name} did not read and is kept as {name}.damaged: {why}"),
        ));
    }
    meta.events.push(Event::now(
        EventKind::Recovered,
        format!(
            "salvage: kept {} rotations from the intact tables{}",
            rotations.len(),
            if lost.iter().any(|(n, _)| n == tables::PROFILES) {
                " (their bed profiles are lost)"
            } else if lost.iter().any(|(n, _)| n == tables::WHEEL) {
                " (their wheel tracks are lost)"
            } else {
                ""
            }
        ),
    ));
    meta.status = Status::Recovered;
    fsutil::write_atomic(&dir.join(META_FILE), meta.to_toml().as_bytes())?;
    fsutil::sync_dir(dir)?;
    Ok(Salvage {
        meta,
        rotations: rotations.len(),
        lost,
    })
}

/// Turns the journal into Parquet tables and sets the final status. The
/// order (tables, then `session.toml`, then removing the journal) means a
/// crash at any step leaves a session that is either still `recording`
/// (and recoverable again) or fully closed.
///
/// `_lock` is the locked journal handle, held until the journal is gone.
fn finalize(dir: &Path, status: Status, _lock: File) -> Result<Recovery> {
    let mut meta = read_meta(dir)?;
    let mut extra_events = Vec::new();
    let journal_path = dir.join(journal::FILE_NAME);
    let (rotations, events, snapshots, damage) = read_journal(&journal_path)?;
    for d in &damage {
        let what = if d.at_end {
            "torn tail (a record the writer did not finish)"
        } else {
            "corrupted record"
        };
        extra_events.push(Event::now(
            EventKind::TornTail,
            format!(
                "journal: {} bytes at offset {} discarded: {what}",
                d.len, d.offset
            ),
        ));
    }
    if status == Status::Recovered {
        extra_events.push(Event::now(
            EventKind::Recovered,
            format!(
                "recovered {} complete rotations from the journal",
                rotations.len()
            ),
        ));
    }
    meta.tables = tables::write_all(dir, &rotations)?;
    if !snapshots.is_empty() {
        let path = dir.join(GRAINS_FILE);
        crate::grains::write_snapshots(&path, &snapshots)?;
        meta.tables
            .insert(GRAINS_FILE.to_string(), tables::digest(&path)?);
    }
    meta.events.extend(events);
    meta.events.extend(extra_events);
    meta.status = status;
    fsutil::write_atomic(&dir.join(META_FILE), meta.to_toml().as_bytes())?;
    fs::remove_file(&journal_path).map_err(|e| Error::io(&journal_path, e))?;
    fsutil::sync_dir(dir)?;
    Ok(Recovery {
        meta,
        rotations: rotations.len(),
        damage,
    })
}

type JournalParts = (Vec<Rotation>, Vec<Event>, Vec<Snapshot>, Vec<Damage>);

fn read_journal(path: &Path) -> Result<JournalParts> {
    let bytes = fs::read(path).map_err(|e| Error::io(path, e))?;
    let contents = journal::decode(&bytes).map_err(|message| Error::Journal {
        path: path.to_path_buf(),
        message,
    })?;
    let mut rotations = Vec::new();
    let mut events = Vec::new();
    let mut snapshots = Vec::new();
    for entry in contents.entries {
        match entry {
            Entry::Rotation(r) => rotations.push(r),
            Entry::Event(e) => events.push(e),
            Entry::Snapshot(s) => snapshots.push(s),
        }
    }
    Ok((rotations, events, snapshots, contents.damage))
}

/// Reads only a session's `session.toml`: its metadata and event log,
/// whatever the state of its tables (so that a session with a damaged
/// table still says what it is).
pub fn read_meta(dir: &Path) -> Result<SessionMeta> {
    let path = dir.join(META_FILE);
    if !dir.is_dir() {
        return Err(Error::state(
            dir,
            "is not a directory (a session is a directory)",
        ));
    }
    let text = match fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(Error::state(
                dir,
                format!("not a session directory: it has no {META_FILE}"),
            ));
        }
        Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
            return Err(Error::invalid(
                &path,
                "is not UTF-8 text (not a session.toml)",
            ));
        }
        Err(e) => return Err(Error::io(&path, e)),
    };
    SessionMeta::parse(&text, &path)
}

/// A session read from disk.
#[derive(Debug, Clone)]
pub struct Session {
    pub dir: PathBuf,
    pub meta: SessionMeta,
    pub rotations: Vec<Rotation>,
    /// Journal damage seen while reading a session that is still
    /// recording (closed sessions report it in their event log).
    pub live_damage: Vec<Damage>,
}

impl Session {
    /// The grain snapshots of a closed DEM session (empty when it has none),
    /// checked against their recorded digest.
    pub fn snapshots(&self) -> Result<Vec<Snapshot>> {
        let path = self.dir.join(GRAINS_FILE);
        match self.meta.tables.get(GRAINS_FILE) {
            None => Ok(Vec::new()),
            Some(expected) => {
                tables::verify(&path, Some(expected))?;
                crate::grains::read_snapshots(&path)
            }
        }
    }

    /// The number of rotations a session holds, without reading them all
    /// when it is closed: the row count of its rotation table. The profile
    /// and wheel tables are not checked, so [`open`](Self::open) may still
    /// refuse a session counted here. One still recording is counted from
    /// its journal.
    pub fn count_rotations(dir: &Path) -> Result<usize> {
        let meta = read_meta(dir)?;
        if meta.status == Status::Recording {
            Ok(Session::open(dir)?.rotations.len())
        } else {
            tables::count_rotations(dir, &meta.tables)
        }
    }

    /// Reads a session. A closed one is read from its Parquet tables; one
    /// still recording (or whose writer died) from its journal, read-only.
    pub fn open(dir: &Path) -> Result<Session> {
        let mut meta = read_meta(dir)?;
        let (rotations, live_damage) = if meta.status == Status::Recording {
            let (rotations, events, _, damage) = read_journal(&dir.join(journal::FILE_NAME))?;
            meta.events.extend(events);
            (rotations, damage)
        } else {
            (tables::read_all(dir, &meta.tables)?, Vec::new())
        };
        Ok(Session {
            dir: dir.to_path_buf(),
            meta,
            rotations,
            live_damage,
        })
    }
}
