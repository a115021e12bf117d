//! `session.toml`: what a session is, where it came from and what happened
//! while it was recorded.

use std::collections::BTreeMap;
use std::path::Path;

use chrono::{DateTime, SecondsFormat, Utc};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Version of the on-disk layout, written into every `session.toml`.
pub const FORMAT_VERSION: u32 = 1;

/// Lifecycle of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// A writer is (or was, if it died) appending to the journal.
    Recording,
    /// Closed normally.
    Complete,
    /// Stopped early on purpose (Ctrl-C); everything recorded is kept.
    Aborted,
    /// Its writer died; rebuilt from the journal by `recover`.
    Recovered,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Recording => "recording",
            Status::Complete => "complete",
            Status::Aborted => "aborted",
            Status::Recovered => "recovered",
        }
    }
}

/// What produced the session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// The physical rig.
    Rig,
    /// The emulated rig.
    Emulated,
    /// A DEM scene.
    Dem,
    /// The reduced model.
    Reduced,
    /// Profiles recorded elsewhere, brought in by `washboard import`.
    Import,
}

impl SourceKind {
    pub fn as_str(self) -> &'static str {
        match self {
            SourceKind::Rig => "rig",
            SourceKind::Emulated => "emulated",
            SourceKind::Dem => "dem",
            SourceKind::Reduced => "reduced",
            SourceKind::Import => "import",
        }
    }
}

/// The source and a full copy of the description that produced it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Source {
    pub kind: SourceKind,
    /// Human name (the rig file's `name`, or the imported files).
    pub name: String,
    /// The rig or scene file as it was read, or for imports the options
    /// and files used.
    #[serde(default)]
    pub description: toml::Table,
}

/// Run parameters. Only the circumference is always known; the rest is
/// whatever the source could tell.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunParameters {
    /// Period of the track coordinate `x_m`.
    pub circumference_m: f64,
    /// Nominal bed speed under the wheel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_m_s: Option<f64>,
    /// Nominal table rotation rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_mass_kg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_diameter_m: Option<f64>,
    /// Gravity, where it is not 9.81 (DEM scenes may set it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<f64>,
    /// Wheel width across the track.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel_width_m: Option<f64>,
    /// The paper's 2D bed density: the bed's mass per unit area of its
    /// side view (3D density times wheel width). The Froude number uses it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bed_density_kg_m2: Option<f64>,
    /// The bed's 3D (bulk) density, where it was given as such.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bed_density_kg_m3: Option<f64>,
    /// Anything else known about the run, as it was given (an import's
    /// `--meta KEY=VALUE`): kept, never interpreted.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub meta: BTreeMap<String, toml::Value>,
}

/// Kinds of entries in the event log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Info,
    Warning,
    /// Data missing for a stretch of time (a port that went away).
    Gap,
    /// A port that came back.
    Reconnect,
    /// Bytes of the journal that recovery could not use.
    TornTail,
    Recovered,
}

impl EventKind {
    /// The name used in `session.toml`.
    pub fn as_str(self) -> &'static str {
        match self {
            EventKind::Info => "info",
            EventKind::Warning => "warning",
            EventKind::Gap => "gap",
            EventKind::Reconnect => "reconnect",
            EventKind::TornTail => "torn_tail",
            EventKind::Recovered => "recovered",
        }
    }
}

/// One entry of the event log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// When it happened (UTC).
    #[serde(with = "rfc3339")]
    pub t: DateTime<Utc>,
    pub kind: EventKind,
    /// The rotation it concerns, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation: Option<u32>,
    pub message: String,
}

impl Event {
    /// An event stamped now.
    pub fn now(kind: EventKind, message: impl Into<String>) -> Self {
        Event {
            t: Utc::now(),
            kind,
            rotation: None,
            message: message.into(),
        }
    }

    /// The same event, about a rotation.
    pub fn at_rotation(mut self, rotation: u32) -> Self {
        self.rotation = Some(rotation);
        self
    }
}

/// The whole of `session.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionMeta {
    /// On-disk layout version ([`FORMAT_VERSION`]).
    pub format: u32,
    pub id: String,
    /// Creation time, UTC, RFC 3339.
    #[serde(with = "rfc3339")]
    pub created: DateTime<Utc>,
    pub status: Status,
    pub source: Source,
    pub run: RunParameters,
    #[serde(default)]
    pub events: Vec<Event>,
    /// Size and CRC-32 of each Parquet table, written on close, so that a
    /// damaged or altered table is named on reading instead of yielding
    /// wrong numbers.
    #[serde(default)]
    pub tables: BTreeMap<String, TableDigest>,
}

/// Fingerprint of one table file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableDigest {
    pub bytes: u64,
    /// CRC-32 (IEEE) of the file, as 8 hex digits.
    pub crc32: String,
}

impl SessionMeta {
    /// A new session's metadata, stamped now, with a fresh id.
    pub fn new(source: Source, run: RunParameters) -> Self {
        let created = Utc::now();
        SessionMeta {
            format: FORMAT_VERSION,
            id: new_id(created),
            created,
            status: Status::Recording,
            source,
            run,
            events: Vec::new(),
            tables: BTreeMap::new(),
        }
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let meta: SessionMeta =
            toml::from_str(text).map_err(|e| Error::from_toml(path, text, &e))?;
        if meta.format != FORMAT_VERSION {
            return Err(Error::invalid(
                path,
                format!(
                    "session format {} is not supported (this program reads format {FORMAT_VERSION})",
                    meta.format
                ),
            ));
        }
        if !(meta.run.circumference_m.is_finite() && meta.run.circumference_m > 0.0) {
            return Err(Error::invalid(
                path,
                "run.circumference_m must be a finite number > 0",
            ));
        }
        Ok(meta)
    }

    pub fn to_toml(&self) -> String {
        // A struct of strings, numbers and tables always serialises.
        toml::to_string_pretty(self).unwrap_or_default()
    }
}

/// A session id: creation time to the second plus 32 bits from the clock's
/// nanoseconds and the process id, so two sessions made in the same second
/// by different processes still differ.
fn new_id(created: DateTime<Utc>) -> String {
    let nanos = created.timestamp_subsec_nanos();
    let mix = nanos ^ std::process::id().rotate_left(16);
    format!("{}-{mix:08x}", created.format("%Y%m%dT%H%M%SZ"))
}

/// RFC 3339 in UTC with a `Z` suffix and microseconds, the form every
/// TOML reader and pandas understand.
mod rfc3339 {
    use super::*;
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(t: &DateTime<Utc>, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&t.to_rfc3339_opts(SecondsFormat::Micros, true))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<DateTime<Utc>, D::Error> {
        let text = String::deserialize(d)?;
        DateTime::parse_from_rfc3339(&text)
            .map(|t| t.with_timezone(&Utc))
            .map_err(|e| serde::de::Error::custom(format!("`{text}` is not an RFC 3339 time: {e}")))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn meta_round_trips_through_toml() {
        let mut description = toml::Table::new();
        description.insert("files".into(), toml::Value::Array(vec!["a.csv".into()]));
        let mut meta = SessionMeta::new(
            Source {
                kind: SourceKind::Import,
                name: "a.csv".into(),
                description,
            },
            RunParameters {
                circumference_m: 2.8,
                speed_m_s: Some(1.7),
                ..Default::default()
            },
        );
        // Stored to the microsecond.
        meta.created = DateTime::parse_from_rfc3339("2026-12-13T17:00:01.123456Z")
            .unwrap()
            .into();
        meta.events.push(Event {
            t: meta.created,
            kind: EventKind::Gap,
            rotation: Some(3),
            message: "arm port gone for 1.2 s".into(),
        });
        let text = meta.to_toml();
        assert!(
            text.contains("created = \"2026-12-13T17:00:01.123456Z\""),
            "{text}"
        );
        let back = SessionMeta::parse(&text, Path::new("session.toml")).unwrap();
        assert_eq!(back, meta);
    }

    #[test]
    fn event_kind_names_match_the_file_format() {
        for kind in [
            EventKind::Info,
            EventKind::Warning,
            EventKind::Gap,
            EventKind::Reconnect,
            EventKind::TornTail,
            EventKind::Recovered,
        ] {
            let e = Event::now(kind, "x");
            let text = toml::to_string(&e).unwrap();
            assert!(
                text.contains(&format!("kind = \"{}\"", kind.as_str())),
                "{text}"
            );
        }
    }

    #[test]
    fn newer_format_is_refused_by_name() {
        let meta = SessionMeta::new(
            Source {
                kind: SourceKind::Dem,
                name: "x".into(),
                description: toml::Table::new(),
            },
            RunParameters {
                circumference_m: 1.0,
                ..Default::default()
            },
        );
        let text = meta.to_toml().replace("format = 1", "format = 7");
        let e = SessionMeta::parse(&text, Path::new("s/session.toml")).unwrap_err();
        assert!(e.to_string().contains("s/session.toml"));
        assert!(e.to_string().contains("format 7"));
    }
}
