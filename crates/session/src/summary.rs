//! The facts `washboard inspect` shows about a session.

use serde::Serialize;

use crate::meta::{Event, EventKind, SourceKind};
use crate::store::Session;

/// A session at a glance. Every field is also printed by `inspect`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub id: String,
    /// RFC 3339, UTC.
    pub created: String,
    pub status: String,
    pub source_kind: String,
    pub source_name: String,
    pub circumference_m: f64,
    /// Nominal speed from the run parameters.
    pub nominal_speed_m_s: Option<f64>,
    /// Mean of the rotations' measured speeds, where they have one.
    pub mean_speed_m_s: Option<f64>,
    pub rotations: usize,
    pub first_rotation: Option<u32>,
    pub last_rotation: Option<u32>,
    /// Experiment time the rotations cover: the sum of their periods, in
    /// the source's own clock (the rig controller's for a lab or emulated
    /// run, simulated time for a DEM or reduced run); where a rotation has
    /// no period, from the first rotation's start to the end of the last.
    /// `None` where the source has no clock (an import).
    pub duration_s: Option<f64>,
    /// Wall-clock time from the first rotation's start to the last's, for
    /// sources recorded on the host clock (a lab or emulated rig; an
    /// emulated rig at 8x runs 8 s of experiment in 1 s of wall time).
    pub wall_s: Option<f64>,
    pub samples_per_rotation: SampleCounts,
    pub wheel_samples: usize,
    pub dropped_samples: u64,
    /// Rotation numbers missing between the first and the last, as
    /// inclusive ranges.
    pub missing_rotations: Vec<[u32; 2]>,
    /// Gap events in the log (streams that went away).
    pub gap_events: usize,
    /// Bytes of the journal that could not be read, for a session still
    /// recording (or whose writer died).
    pub damaged_journal_bytes: u64,
    pub events: Vec<EventSummary>,
}

/// Minimum, median and maximum of the profile samples per rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct SampleCounts {
    pub min: usize,
    pub median: usize,
    pub max: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventSummary {
    pub t: String,
    pub kind: String,
    pub rotation: Option<u32>,
    pub message: String,
}

impl From<&Event> for EventSummary {
    fn from(e: &Event) -> Self {
        EventSummary {
            t: e.t.to_rfc3339_opts(chrono::SecondsFormat::Micros, true),
            kind: e.kind.as_str().to_string(),
            rotation: e.rotation,
            message: e.message.clone(),
        }
    }
}

impl Summary {
    pub fn of(session: &Session) -> Summary {
        let meta = &session.meta;
        let rotations = &session.rotations;
        let speeds: Vec<f64> = rotations.iter().filter_map(|r| r.speed_m_s).collect();
        let mut counts: Vec<usize> = rotations.iter().map(|r| r.profile.x_m.len()).collect();
        counts.sort_unstable();
        let samples_per_rotation = match (counts.first(), counts.last()) {
            (Some(&min), Some(&max)) => SampleCounts {
                min,
                median: counts[counts.len() / 2],
                max,
            },
            _ => SampleCounts::default(),
        };
        let periods: Option<Vec<f64>> = rotations.iter().map(|r| r.period_s).collect();
        let duration_s = match periods {
            Some(p) if !p.is_empty() => Some(p.iter().sum()),
            _ => match (rotations.first(), rotations.last()) {
                (Some(first), Some(last)) => {
                    match (first.start_t_s, last.start_t_s, last.period_s) {
                        (Some(a), Some(b), Some(p)) => Some(b + p - a),
                        _ => None,
                    }
                }
                _ => None,
            },
        };
        let host_clock = matches!(meta.source.kind, SourceKind::Rig | SourceKind::Emulated);
        let wall_s = match (rotations.first(), rotations.last()) {
            (Some(first), Some(last)) if host_clock && rotations.len() > 1 => {
                match (first.start_t_s, last.start_t_s) {
                    (Some(a), Some(b)) => Some(b - a),
                    _ => None,
                }
            }
            _ => None,
        };
        let missing_rotations = rotations
            .windows(2)
            .filter(|w| w[1].rotation > w[0].rotation + 1)
            .map(|w| [w[0].rotation + 1, w[1].rotation - 1])
            .collect();
        Summary {
            id: meta.id.clone(),
            created: meta
                .created
                .to_rfc3339_opts(chrono::SecondsFormat::Micros, true),
            status: meta.status.as_str().to_string(),
            source_kind: meta.source.kind.as_str().to_string(),
            source_name: meta.source.name.clone(),
            circumference_m: meta.run.circumference_m,
            nominal_speed_m_s: meta.run.speed_m_s,
            mean_speed_m_s: (!speeds.is_empty())
                .then(|| speeds.iter().sum::<f64>() / speeds.len() as f64),
            rotations: rotations.len(),
            first_rotation: rotations.first().map(|r| r.rotation),
            last_rotation: rotations.last().map(|r| r.rotation),
            duration_s,
            wall_s,
            samples_per_rotation,
            wheel_samples: rotations.iter().map(|r| r.wheel.len()).sum(),
            dropped_samples: rotations.iter().map(|r| u64::from(r.dropped_samples)).sum(),
            missing_rotations,
            gap_events: meta
                .events
                .iter()
                .filter(|e| e.kind == EventKind::Gap)
                .count(),
            damaged_journal_bytes: session.live_damage.iter().map(|d| d.len).sum(),
            events: meta.events.iter().map(EventSummary::from).collect(),
        }
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let opt = |v: Option<f64>, scale: f64, unit: &str, digits: usize| match v {
            Some(v) => format!("{:.digits$} {unit}", v * scale),
            None => "unknown".to_string(),
        };
        writeln!(f, "session    {} ({})", self.id, self.status)?;
        writeln!(f, "created    {}", self.created)?;
        writeln!(f, "source     {}: {}", self.source_kind, self.source_name)?;
        writeln!(f, "track      {:.1} mm around", self.circumference_m * 1e3)?;
        match (self.first_rotation, self.last_rotation) {
            (Some(a), Some(b)) => {
                writeln!(f, "rotations  {} (numbers {a} to {b})", self.rotations)?
            }
            _ => writeln!(f, "rotations  0")?,
        }
        let duration = match self.duration_s {
            Some(d) => format!("{d:.3} s of experiment time"),
            None => "unknown (the source has no clock)".to_string(),
        };
        let wall = self
            .wall_s
            .map(|w| format!(" (wall clock between the first and last starts: {w:.3} s)"))
            .unwrap_or_default();
        writeln!(f, "duration   {duration}{wall}")?;
        writeln!(
            f,
            "speed      nominal {}, measured mean {}",
            opt(self.nominal_speed_m_s, 1.0, "m/s", 3),
            opt(self.mean_speed_m_s, 1.0, "m/s", 3)
        )?;
        let s = self.samples_per_rotation;
        if s.min == s.max {
            writeln!(f, "samples    {} per rotation", s.min)?;
        } else {
            writeln!(
                f,
                "samples    {} per rotation (min {}, max {})",
                s.median, s.min, s.max
            )?;
        }
        writeln!(f, "wheel      {} samples", self.wheel_samples)?;
        writeln!(f, "dropped    {} samples", self.dropped_samples)?;
        let missing: Vec<String> = self
            .missing_rotations
            .iter()
            .map(|[a, b]| {
                if a == b {
                    format!("{a}")
                } else {
                    format!("{a}-{b}")
                }
            })
            .collect();
        let mut gaps = Vec::new();
        if !missing.is_empty() {
            gaps.push(format!("missing rotations {}", missing.join(", ")));
        }
        if self.gap_events > 0 {
            gaps.push(format!("{} gap events in the log", self.gap_events));
        }
        if gaps.is_empty() {
            gaps.push("none".to_string());
        }
        writeln!(f, "gaps       {}", gaps.join("; "))?;
        if self.damaged_journal_bytes > 0 {
            writeln!(
                f,
                "journal    {} damaged bytes (run `washboard recover`)",
                self.damaged_journal_bytes
            )?;
        }
        writeln!(f, "events     {}", self.events.len())?;
        for e in &self.events {
            let at = e
                .rotation
                .map(|r| format!(" [rotation {r}]"))
                .unwrap_or_default();
            writeln!(f, "  {} {:<9}{at} {}", e.t, e.kind, e.message)?;
        }
        Ok(())
    }
}
