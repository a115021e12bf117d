//! Profiles recorded elsewhere, turned into a session.
//!
//! Reads comma-, tab- or whitespace-separated text, Parquet and one sheet
//! of a spreadsheet (`.xlsx`, `.xls`, `.ods`). Columns are chosen by name
//! or 0-based index; positions may be lengths (m, mm) or angles (deg,
//! rad), heights m or mm. A file without a rotation column is one
//! rotation; several such files are successive rotations.
//!
//! Real profilers are not tidy, so each rotation is put on the track the
//! way the analysis needs it: positions must run one way (or are sorted
//! on request); positions from one circumference past the first on (a
//! profiler overshooting its trigger) are dropped; uneven steps (an
//! encoder-triggered profiler) are resampled onto an even grid. Each such
//! change is a warning, on the terminal and in the event log. How the run
//! was made (speed, wheel, bed density) goes into the run parameters.
//!
//! The import is all or nothing: the session is built in a temporary
//! directory beside the target and renamed into place only when complete.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::error::{Error, Result};
use crate::meta::{Event, EventKind, RunParameters, SessionMeta, Source, SourceKind, Status};
use crate::rotation::{BedProfile, Rotation};
use crate::store::SessionWriter;

/// A column chosen by header name or by 0-based index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnRef {
    Name(String),
    Index(usize),
}

impl FromStr for ColumnRef {
    type Err = std::convert::Infallible;

    /// A plain non-negative integer is an index; anything else a name.
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Ok(match s.parse::<usize>() {
            Ok(i) => ColumnRef::Index(i),
            Err(_) => ColumnRef::Name(s.to_string()),
        })
    }
}

impl fmt::Display for ColumnRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ColumnRef::Name(n) => write!(f, "`{n}`"),
            ColumnRef::Index(i) => write!(f, "#{i}"),
        }
    }
}

/// Unit of the position column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PositionUnit {
    #[default]
    M,
    Mm,
    Deg,
    Rad,
}

impl PositionUnit {
    fn is_angle(self) -> bool {
        matches!(self, PositionUnit::Deg | PositionUnit::Rad)
    }

    /// The position in metres along a track of the given circumference.
    fn to_m(self, value: f64, circumference_m: f64) -> f64 {
        match self {
            PositionUnit::M => value,
            PositionUnit::Mm => value * 1e-3,
            PositionUnit::Deg => value / 360.0 * circumference_m,
            PositionUnit::Rad => value / std::f64::consts::TAU * circumference_m,
        }
    }
}

/// Unit of the height column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HeightUnit {
    #[default]
    M,
    Mm,
}

/// How to read the files. Defaults: columns `rotation` (if present),
/// `x_m`, `height_m`; positions and heights in metres; circumference
/// inferred from the positions; files numbered 0, 1, 2, ...; the first
/// sheet of a spreadsheet; positions that turn back refused; nothing
/// known about the run.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// `None`: use a column named `rotation` if there is one, else each
    /// file is one rotation.
    pub rotation_col: Option<ColumnRef>,
    pub x_col: ColumnRef,
    pub height_col: ColumnRef,
    pub x_unit: PositionUnit,
    pub height_unit: HeightUnit,
    pub circumference_m: Option<f64>,
    /// Rotation numbers of files that have no rotation column, one per file.
    pub rotations: Option<Vec<u32>>,
    /// The sheet of spreadsheet files: a sheet's name, else a 0-based
    /// index. `None`: the first sheet.
    pub sheet: Option<String>,
    /// Sort each rotation's positions instead of refusing positions that
    /// turn back.
    pub sort: bool,
    /// How the run was made, for the session's run parameters.
    pub conditions: RunConditions,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            rotation_col: None,
            x_col: ColumnRef::Name("x_m".into()),
            height_col: ColumnRef::Name("height_m".into()),
            x_unit: PositionUnit::M,
            height_unit: HeightUnit::M,
            circumference_m: None,
            rotations: None,
            sheet: None,
            sort: false,
            conditions: RunConditions::default(),
        }
    }
}

/// The wheel width a 3D bed density is multiplied by when no width is
/// given: the paper's wheel, 20 mm.
pub const DEFAULT_WHEEL_WIDTH_M: f64 = 0.02;

/// How a run was made, where its files cannot say. Stored in the
/// session's run parameters, the fields a recorded run fills, so that
/// `analyze` and its sweep read them the same way. Defaults: nothing
/// known. A 3D bed density becomes the 2D one (kg/m^2) times the wheel
/// width, [`DEFAULT_WHEEL_WIDTH_M`] unless given; a rotation rate without
/// a speed gives the speed as rate times circumference.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunConditions {
    pub speed_m_s: Option<f64>,
    pub rotation_hz: Option<f64>,
    pub wheel_mass_kg: Option<f64>,
    pub wheel_diameter_m: Option<f64>,
    pub wheel_width_m: Option<f64>,
    pub bed_density_kg_m2: Option<f64>,
    pub bed_density_kg_m3: Option<f64>,
    /// Anything else, kept as given in `[run.meta]`.
    pub meta: Vec<MetaEntry>,
}

/// One `KEY=VALUE` of `--meta`. The value is stored as an integer, a
/// float or a boolean where it reads as one, else as text.
#[derive(Debug, Clone, PartialEq)]
pub struct MetaEntry {
    pub key: String,
    pub value: toml::Value,
}

impl FromStr for MetaEntry {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        let Some((key, value)) = s.split_once('=') else {
            return Err(format!("`{s}` is not KEY=VALUE"));
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() {
            return Err(format!("`{s}` has an empty key"));
        }
        let value = if let Ok(i) = value.parse::<i64>() {
            toml::Value::Integer(i)
        } else if let Some(f) = value.parse::<f64>().ok().filter(|f| f.is_finite()) {
            toml::Value::Float(f)
        } else if let Ok(b) = value.parse::<bool>() {
            toml::Value::Boolean(b)
        } else {
            toml::Value::String(value.to_string())
        };
        Ok(MetaEntry {
            key: key.to_string(),
            value,
        })
    }
}

/// Run parameters with a flag of their own, which `--meta` must not
/// shadow: the flag, or `None` for those an import cannot set.
const RUN_FIELDS: [(&str, Option<&str>); 10] = [
    ("circumference_m", Some("--circumference-m")),
    ("speed_m_s", Some("--speed-m-s")),
    ("rotation_hz", Some("--rotation-hz")),
    ("wheel_mass_kg", Some("--wheel-mass-kg")),
    ("wheel_diameter_m", Some("--wheel-diameter-m")),
    ("wheel_width_m", Some("--wheel-width-m")),
    ("bed_density_kg_m2", Some("--bed-density-kg-m2")),
    ("bed_density_kg_m3", Some("--bed-density-kg-m3")),
    ("gravity_m_s2", None),
    ("meta", None),
];

impl RunConditions {
    /// The run parameters of a track of `circumference_m` under these
    /// conditions; what was derived is said in `notes`. Errors name the
    /// flag and are reported against `path` (the first input file).
    fn run_parameters(
        &self,
        circumference_m: f64,
        path: &Path,
        notes: &mut Vec<Note>,
    ) -> Result<RunParameters> {
        let positive = |v: Option<f64>, flag: &str| match v {
            Some(x) if !(x.is_finite() && x > 0.0) => Err(Error::invalid(
                path,
                format!("{flag} {x} must be a finite number > 0"),
            )),
            _ => Ok(v),
        };
        let mut speed_m_s = positive(self.speed_m_s, "--speed-m-s")?;
        let rotation_hz = positive(self.rotation_hz, "--rotation-hz")?;
        let wheel_mass_kg = positive(self.wheel_mass_kg, "--wheel-mass-kg")?;
        let wheel_diameter_m = positive(self.wheel_diameter_m, "--wheel-diameter-m")?;
        let wheel_width_m = positive(self.wheel_width_m, "--wheel-width-m")?;
        let kg_m2 = positive(self.bed_density_kg_m2, "--bed-density-kg-m2")?;
        let kg_m3 = positive(self.bed_density_kg_m3, "--bed-density-kg-m3")?;
        let bed_density_kg_m2 = match (kg_m2, kg_m3) {
            (Some(_), Some(_)) => {
                return Err(Error::invalid(
                    path,
                    "give the bed density once: --bed-density-kg-m2 (2D, per area of the side view) or --bed-density-kg-m3 (3D)",
                ));
            }
            (Some(r), None) => Some(r),
            (None, Some(r3)) => {
                let width_m = wheel_width_m.unwrap_or(DEFAULT_WHEEL_WIDTH_M);
                let r = r3 * width_m;
                notes.push(Note::info(format!(
                    "2D bed density {r:.4} kg/m^2 = {r3} kg/m^3 times the wheel width {:.1} mm{}",
                    width_m * 1e3,
                    if wheel_width_m.is_none() {
                        " (the paper's; give --wheel-width-m to set it)"
                    } else {
                        ""
                    }
                )));
                Some(r)
            }
            (None, None) => None,
        };
        if speed_m_s.is_none()
            && let Some(f) = rotation_hz
        {
            let v = f * circumference_m;
            notes.push(Note::info(format!(
                "speed {v:.4} m/s = {f} rotations per second times the circumference {circumference_m:.6} m"
            )));
            speed_m_s = Some(v);
        }
        let mut meta = std::collections::BTreeMap::new();
        for entry in &self.meta {
            if let Some((_, flag)) = RUN_FIELDS.iter().find(|(k, _)| *k == entry.key) {
                return Err(Error::invalid(
                    path,
                    match flag {
                        Some(flag) => format!(
                            "--meta {}: a run parameter of its own; give it with {flag}",
                            entry.key
                        ),
                        None => format!(
                            "--meta {}: the name of a run parameter; choose another key",
                            entry.key
                        ),
                    },
                ));
            }
            if meta
                .insert(entry.key.clone(), entry.value.clone())
                .is_some()
            {
                return Err(Error::invalid(
                    path,
                    format!("--meta {} is given twice", entry.key),
                ));
            }
        }
        Ok(RunParameters {
            circumference_m,
            speed_m_s,
            rotation_hz,
            wheel_mass_kg,
            wheel_diameter_m,
            gravity_m_s2: None,
            wheel_width_m,
            bed_density_kg_m2,
            bed_density_kg_m3: kg_m3,
            meta,
        })
    }
}

/// Something the import decided on its own (an inferred circumference,
/// resampled positions, a dropped overlap): said to the user and kept in
/// the session's event log.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// [`EventKind::Info`] or [`EventKind::Warning`].
    pub kind: EventKind,
    /// The rotation it concerns, where it is one.
    pub rotation: Option<u32>,
    pub message: String,
}

impl Note {
    fn info(message: String) -> Self {
        Note {
            kind: EventKind::Info,
            rotation: None,
            message,
        }
    }
}

impl fmt::Display for Note {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let label = match self.kind {
            EventKind::Warning => "warning",
            _ => "note",
        };
        write!(f, "{label}: {}", self.message)
    }
}

/// The profiles read from the files, before they are written.
#[derive(Debug, Clone)]
pub struct Imported {
    pub rotations: Vec<Rotation>,
    pub circumference_m: f64,
    /// The run parameters the session gets.
    pub run: RunParameters,
    /// What the import decided on its own, in the order it happened.
    pub notes: Vec<Note>,
}

/// One sample read from a file, with where it came from.
struct Sample {
    line: usize,
    rotation: Option<u32>,
    x: f64,
    height_m: f64,
}

struct FileSamples {
    path: PathBuf,
    /// Whether the file had a rotation column.
    has_rotation: bool,
    place: Place,
    samples: Vec<Sample>,
}

/// A position (the file's unit, then metres), a height and its line.
#[derive(Debug, Clone, Copy)]
struct Point {
    x: f64,
    h: f64,
    line: usize,
}

/// How a rotation's positions were put in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Order {
    AsGiven,
    Reversed,
    Sorted,
}

/// A rotation's samples in increasing position, in the file's unit.
struct Ordered {
    number: u32,
    file: usize,
    points: Vec<Point>,
    order: Order,
}

/// What building a rotation changed.
#[derive(Debug, Clone, Copy, Default)]
struct Fixes {
    /// Metres past one circumference from the first position, and the
    /// number of samples dropped there.
    overlap: Option<(f64, usize)>,
    /// Smallest and largest step (m), and the even grid's size.
    resampled: Option<(f64, f64, usize)>,
}

/// A rotation may run this far (as a fraction of the circumference) past
/// one circumference from its first position; more is not an overlap but
/// a second rotation or a wrong circumference.
pub const MAX_OVERLAP_FRACTION: f64 = 0.05;

/// Reads every file and builds the rotations, checking everything.
pub fn read_files(files: &[PathBuf], opts: &ImportOptions) -> Result<Imported> {
    let first = files
        .first()
        .ok_or_else(|| Error::invalid(".", "no input files given"))?;
    if let Some(c) = opts.circumference_m
        && !(c.is_finite() && c > 0.0)
    {
        return Err(Error::invalid(
            first,
            format!("--circumference-m {c} must be a finite number > 0"),
        ));
    }
    if opts.x_unit.is_angle() && opts.circumference_m.is_none() {
        return Err(Error::invalid(
            first,
            "positions given as angles need --circumference-m: the track length cannot be inferred from angles",
        ));
    }
    if let Some(sheet) = &opts.sheet
        && !files.iter().any(|f| crate::sheet::has_sheet_extension(f))
    {
        return Err(Error::invalid(
            first,
            format!(
                "--sheet {sheet}: none of the files is a spreadsheet (.xlsx, .xlsm, .xlsb, .xls, .ods)"
            ),
        ));
    }
    let read: Vec<FileSamples> = files
        .iter()
        .map(|f| read_file(f, opts))
        .collect::<Result<_>>()?;

    // Group samples into rotations: (number, file index, samples).
    let mut groups: Vec<(u32, usize, Vec<&Sample>)> = Vec::new();
    let without_rotation = read.iter().filter(|f| !f.has_rotation).count();
    if let Some(numbers) = &opts.rotations {
        if without_rotation != read.len() {
            let f = read
                .iter()
                .find(|f| f.has_rotation)
                .map_or(first.as_path(), |f| &f.path);
            return Err(Error::invalid(
                f,
                "has a rotation column, so --rotations cannot number it",
            ));
        }
        if numbers.len() != read.len() {
            return Err(Error::invalid(
                first,
                format!(
                    "--rotations names {} rotations for {} files",
                    numbers.len(),
                    read.len()
                ),
            ));
        }
    }
    for (i, file) in read.iter().enumerate() {
        if file.samples.is_empty() {
            return Err(Error::invalid(&file.path, "holds no data rows"));
        }
        if file.has_rotation {
            for s in &file.samples {
                let n = s.rotation.unwrap_or_default();
                match groups.last_mut() {
                    Some((last, fi, members)) if *last == n && *fi == i => members.push(s),
                    _ => groups.push((n, i, vec![s])),
                }
            }
        } else {
            let n = match &opts.rotations {
                Some(numbers) => numbers[i],
                None => i as u32,
            };
            groups.push((n, i, file.samples.iter().collect()));
        }
    }
    // Numbers must increase, which also rules out a rotation split over
    // non-adjacent rows or over two files.
    for pair in groups.windows(2) {
        let ((a, _, _), (b, fb, members)) = (&pair[0], &pair[1]);
        if b <= a {
            let file = &read[*fb];
            return Err(file.place.error(
                &file.path,
                members[0].line,
                format!(
                    "rotation {b} comes after rotation {a}: rotations must be in increasing order, each in one block"
                ),
            ));
        }
    }
    let ordered: Vec<Ordered> = groups
        .iter()
        .map(|(n, fi, members)| order_positions(*n, *fi, &read[*fi], members, opts.sort))
        .collect::<Result<_>>()?;

    let mut notes = Vec::new();
    let circumference_m = match opts.circumference_m {
        Some(c) => c,
        None => {
            let inferred = infer_circumference(&ordered, &read)?;
            let m = |v: f64| inferred_in_m(v, opts.x_unit);
            let c = m(inferred.circumference);
            notes.push(Note::info(if inferred.even {
                format!(
                    "circumference {c:.6} m inferred from {} evenly spaced positions {:.4} mm apart (give --circumference-m to set it)",
                    inferred.samples,
                    m(inferred.median_step) * 1e3
                )
            } else {
                format!(
                    "circumference {c:.6} m inferred from rotation {}: the span of its {} positions plus their median step {:.4} mm (give --circumference-m to set it)",
                    inferred.rotation,
                    inferred.samples,
                    m(inferred.median_step) * 1e3
                )
            }));
            c
        }
    };

    let mut rotations = Vec::with_capacity(ordered.len());
    let mut fixes = Vec::with_capacity(ordered.len());
    for o in &ordered {
        let file = &read[o.file];
        let (r, f) = build_rotation(o, file, opts.x_unit, circumference_m)?;
        rotations.push(r);
        fixes.push(f);
    }
    notes.extend(fix_notes(&ordered, &fixes, &read, circumference_m));
    let run = opts
        .conditions
        .run_parameters(circumference_m, first, &mut notes)?;
    Ok(Imported {
        rotations,
        circumference_m,
        run,
        notes,
    })
}

/// A rotation's samples in increasing position: as given when they
/// increase, reversed when they all decrease, sorted when `sort` is set;
/// anything else is refused at the line where the positions turn back.
fn order_positions(
    number: u32,
    file_index: usize,
    file: &FileSamples,
    members: &[&Sample],
    sort: bool,
) -> Result<Ordered> {
    let mut points: Vec<Point> = members
        .iter()
        .map(|s| Point {
            x: s.x,
            h: s.height_m,
            line: s.line,
        })
        .collect();
    let increasing = points.windows(2).all(|w| w[1].x > w[0].x);
    let order = if increasing {
        Order::AsGiven
    } else if points.windows(2).all(|w| w[1].x < w[0].x) {
        points.reverse();
        Order::Reversed
    } else if sort {
        // Stable, so repeated positions keep their order and are named
        // with both lines below.
        points.sort_by(|a, b| a.x.total_cmp(&b.x));
        Order::Sorted
    } else {
        let up = points[1].x > points[0].x;
        let noun = file.place.noun();
        let bad = points
            .windows(2)
            .find(|w| w[1].x == w[0].x || (w[1].x > w[0].x) != up)
            .unwrap_or(&points[0..2]);
        let message = if bad[1].x == bad[0].x {
            format!(
                "rotation {number}: position {} repeats the one on {noun} {}",
                bad[1].x, bad[0].line
            )
        } else {
            format!(
                "rotation {number}: position {} after {} on {noun} {} turns back: positions must run one way along a rotation (give --sort to sort them)",
                bad[1].x, bad[0].x, bad[0].line
            )
        };
        return Err(file.place.error(&file.path, bad[1].line, message));
    };
    Ok(Ordered {
        number,
        file: file_index,
        points,
        order,
    })
}

/// Positions on the track, wrapped into one circumference and in
/// increasing order, with the overlap past one circumference dropped and
/// uneven steps resampled onto an even grid.
fn build_rotation(
    o: &Ordered,
    file: &FileSamples,
    x_unit: PositionUnit,
    circumference_m: f64,
) -> Result<(Rotation, Fixes)> {
    let c = circumference_m;
    let number = o.number;
    let mut points: Vec<Point> = o
        .points
        .iter()
        .map(|p| Point {
            x: x_unit.to_m(p.x, c),
            ..*p
        })
        .collect();
    let mut fixes = Fixes::default();
    // A profiler that runs on past its trigger writes the start of the
    // track again: the samples from one circumference after the first on
    // are the overlap. (The tolerance keeps a last sample a rounding error
    // short of it.)
    let (x_first, x_last) = (points[0].x, points[points.len() - 1].x);
    let limit = x_first + c * (1.0 - 1e-9);
    if let Some(keep) = points.iter().position(|p| p.x >= limit) {
        let past_m = (x_last - x_first - c).max(0.0);
        if past_m > MAX_OVERLAP_FRACTION * c {
            return Err(file.place.error(
                &file.path,
                points[points.len() - 1].line,
                format!(
                    "rotation {number}: positions span {:.6} m, {:.1} mm more than one circumference ({c:.6} m): more than {:.0} % of a circumference is not an overlap; is this several rotations (give a rotation column) or the wrong --circumference-m?",
                    x_last - x_first,
                    past_m * 1e3,
                    MAX_OVERLAP_FRACTION * 100.0
                ),
            ));
        }
        fixes.overlap = Some((past_m, points.len() - keep));
        points.truncate(keep);
    }
    for p in &mut points {
        p.x = p.x.rem_euclid(c);
        // rem_euclid of a tiny negative number rounds to c itself.
        if p.x >= c {
            p.x = 0.0;
        }
    }
    points.sort_by(|a, b| a.x.total_cmp(&b.x));
    if let Some(w) = points.windows(2).find(|w| w[0].x == w[1].x) {
        return Err(file.place.error(
            &file.path,
            w[1].line,
            format!(
                "rotation {number}: position {} m repeats the one on {} {}",
                w[1].x,
                file.place.noun(),
                w[0].line
            ),
        ));
    }
    let n = points.len();
    let x_m: Vec<f64> = points.iter().map(|p| p.x).collect();
    let h: Vec<f64> = points.iter().map(|p| p.h).collect();
    let profile = match even_steps(&x_m, c) {
        Ok(()) => BedProfile { x_m, height_m: h },
        Err((min, max)) => {
            fixes.resampled = Some((min, max, n));
            BedProfile {
                x_m: (0..n).map(|i| i as f64 * c / n as f64).collect(),
                height_m: resample_periodic(&x_m, &h, c, n),
            }
        }
    };
    Ok((
        Rotation {
            rotation: number,
            profile,
            ..Rotation::default()
        },
        fixes,
    ))
}

/// Whether increasing positions in `[0, c)` step evenly round the track,
/// the step from the last back to the first included; if not, the
/// smallest and largest step.
fn even_steps(x_m: &[f64], c: f64) -> std::result::Result<(), (f64, f64)> {
    let n = x_m.len();
    if n < 2 {
        return Ok(());
    }
    let dx = c / n as f64;
    let steps = x_m
        .windows(2)
        .map(|w| w[1] - w[0])
        .chain(std::iter::once(x_m[0] + c - x_m[n - 1]));
    let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in steps {
        min = min.min(s);
        max = max.max(s);
    }
    // Positions printed with a few digits are not exactly even.
    let tolerance = 1e-3 * dx;
    if (min - dx).abs() <= tolerance && (max - dx).abs() <= tolerance {
        Ok(())
    } else {
        Err((min, max))
    }
}

/// Heights at `x_i = i c / n` by linear interpolation between the
/// samples at increasing positions `x_m` in `[0, c)`, periodically: a
/// grid point before the first sample or after the last lies between the
/// last and the first one round the track.
pub fn resample_periodic(x_m: &[f64], height_m: &[f64], c: f64, n: usize) -> Vec<f64> {
    let m = x_m.len().min(height_m.len());
    if m == 0 {
        return vec![0.0; n];
    }
    let mut j = 0usize;
    (0..n)
        .map(|i| {
            let x = i as f64 * c / n as f64;
            while j + 1 < m && x_m[j + 1] <= x {
                j += 1;
            }
            // The samples either side of x, the right one round the track
            // when x is past the last sample or before the first.
            let (lo, hi, x_lo, x_hi, xq) = if x < x_m[0] {
                (m - 1, 0, x_m[m - 1] - c, x_m[0], x)
            } else if j + 1 < m {
                (j, j + 1, x_m[j], x_m[j + 1], x)
            } else {
                (m - 1, 0, x_m[m - 1], x_m[0] + c, x)
            };
            let f = if x_hi > x_lo {
                ((xq - x_lo) / (x_hi - x_lo)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            height_m[lo] + (height_m[hi] - height_m[lo]) * f
        })
        .collect()
}

/// The warnings and notes on what building the rotations changed, one of
/// each kind per file.
fn fix_notes(
    ordered: &[Ordered],
    fixes: &[Fixes],
    read: &[FileSamples],
    circumference_m: f64,
) -> Vec<Note> {
    let mut notes = Vec::new();
    for (fi, file) in read.iter().enumerate() {
        let of_file: Vec<(&Ordered, &Fixes)> = ordered
            .iter()
            .zip(fixes)
            .filter(|(o, _)| o.file == fi)
            .collect();
        let path = file.path.display();
        let which = |numbers: &[u32]| match numbers {
            [one] => format!("rotation {one}"),
            [first, .., last] => format!("{} rotations ({first} to {last})", numbers.len()),
            [] => String::new(),
        };
        let single = |numbers: &[u32]| (numbers.len() == 1).then(|| numbers[0]);
        let mut note = |kind, numbers: &[u32], message: String| {
            notes.push(Note {
                kind,
                rotation: single(numbers),
                message,
            });
        };
        for (order, what) in [
            (
                Order::Reversed,
                "positions decrease along the file; read in reverse",
            ),
            (
                Order::Sorted,
                "positions sorted into increasing order (--sort)",
            ),
        ] {
            let numbers: Vec<u32> = of_file
                .iter()
                .filter(|(o, _)| o.order == order)
                .map(|(o, _)| o.number)
                .collect();
            if !numbers.is_empty() {
                note(
                    EventKind::Info,
                    &numbers,
                    format!("{path}: {}: {what}", which(&numbers)),
                );
            }
        }
        let overlaps: Vec<(u32, f64, usize)> = of_file
            .iter()
            .filter_map(|(o, f)| f.overlap.map(|(m, k)| (o.number, m, k)))
            .collect();
        if !overlaps.is_empty() {
            let numbers: Vec<u32> = overlaps.iter().map(|o| o.0).collect();
            let max_mm = overlaps.iter().map(|o| o.1).fold(0.0, f64::max) * 1e3;
            let samples: usize = overlaps.iter().map(|o| o.2).sum();
            let amount = if overlaps.len() == 1 {
                format!("by {max_mm:.3} mm ({samples} samples)")
            } else {
                format!("by up to {max_mm:.3} mm ({samples} samples in all)")
            };
            note(
                EventKind::Warning,
                &numbers,
                format!(
                    "{path}: {}: positions run past one circumference ({:.3} mm) from the first one {amount}; that overlap repeats the start of the track and is dropped",
                    which(&numbers),
                    circumference_m * 1e3
                ),
            );
        }
        let resampled: Vec<(u32, f64, f64, usize)> = of_file
            .iter()
            .filter_map(|(o, f)| f.resampled.map(|(lo, hi, n)| (o.number, lo, hi, n)))
            .collect();
        if !resampled.is_empty() {
            let numbers: Vec<u32> = resampled.iter().map(|r| r.0).collect();
            let min = resampled.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
            let max = resampled
                .iter()
                .map(|r| r.2)
                .fold(f64::NEG_INFINITY, f64::max);
            let (n_lo, n_hi) = resampled
                .iter()
                .fold((usize::MAX, 0), |(lo, hi), r| (lo.min(r.3), hi.max(r.3)));
            let grid = if n_lo == n_hi {
                format!(
                    "{n_lo} even positions {:.4} mm apart",
                    circumference_m / n_lo as f64 * 1e3
                )
            } else {
                format!("{n_lo} to {n_hi} even positions (as many as samples)")
            };
            note(
                EventKind::Warning,
                &numbers,
                format!(
                    "{path}: {}: position steps are uneven (smallest {:.4} mm, largest {:.4} mm); heights resampled by periodic linear interpolation onto {grid}",
                    which(&numbers),
                    min * 1e3,
                    max * 1e3
                ),
            );
        }
    }
    notes
}

/// What the positions of the rotations imply for the circumference.
struct Inferred {
    /// In the file's unit.
    circumference: f64,
    median_step: f64,
    samples: usize,
    rotation: u32,
    even: bool,
}

/// The circumference implied by increasing positions: their span plus
/// their median step (N evenly spaced samples cover N steps; the median
/// is the step of an encoder that skips or doubles now and then). Every
/// rotation must agree to within half a step.
fn infer_circumference(ordered: &[Ordered], read: &[FileSamples]) -> Result<Inferred> {
    let mut found: Option<Inferred> = None;
    for o in ordered {
        let path = &read[o.file].path;
        let n = o.number;
        let xs = &o.points;
        if xs.len() < 3 {
            return Err(Error::invalid(
                path,
                format!(
                    "rotation {n} has {} samples, too few to infer the circumference; give --circumference-m",
                    xs.len()
                ),
            ));
        }
        let mut steps: Vec<f64> = xs.windows(2).map(|w| w[1].x - w[0].x).collect();
        steps.sort_by(f64::total_cmp);
        let k = steps.len();
        let median = if k % 2 == 1 {
            steps[k / 2]
        } else {
            0.5 * (steps[k / 2 - 1] + steps[k / 2])
        };
        let span = xs[xs.len() - 1].x - xs[0].x;
        let c = span + median;
        if !(median > 0.0 && c.is_finite()) {
            return Err(Error::invalid(
                path,
                format!(
                    "rotation {n}: positions give no circumference (span {span}, median step {median}); give --circumference-m"
                ),
            ));
        }
        // Positions printed with a few digits are not exactly even.
        let even = (steps[0] - median).abs() <= 1e-3 * median
            && (steps[k - 1] - median).abs() <= 1e-3 * median;
        match &found {
            None => {
                found = Some(Inferred {
                    circumference: c,
                    median_step: median,
                    samples: xs.len(),
                    rotation: n,
                    even,
                });
            }
            Some(f) => {
                let tolerance = if f.even && even {
                    1e-6 * f.circumference
                } else {
                    0.5 * f.median_step
                };
                if (f.circumference - c).abs() > tolerance {
                    return Err(Error::invalid(
                        path,
                        format!(
                            "rotation {n} implies a circumference of {c} but rotation {} one of {}; give --circumference-m",
                            f.rotation, f.circumference
                        ),
                    ));
                }
                if let Some(f) = found.as_mut() {
                    f.even &= even;
                }
            }
        }
    }
    // The positions are in the file's unit; only lengths are inferred.
    found.ok_or_else(|| Error::invalid(".", "no rotations"))
}

/// Scales a length inferred in the file's unit to metres.
fn inferred_in_m(value: f64, unit: PositionUnit) -> f64 {
    match unit {
        PositionUnit::Mm => value * 1e-3,
        _ => value,
    }
}

fn read_file(path: &Path, opts: &ImportOptions) -> Result<FileSamples> {
    read_table(path, opts.sheet.as_deref())?.samples(path, opts)
}

/// Reads a delimited text, Parquet or spreadsheet file (its first sheet)
/// into text cells.
pub(crate) fn read_raw_table(path: &Path) -> Result<RawTable> {
    read_table(path, None)
}

/// Reads a file into text cells; `sheet` chooses the sheet of a
/// spreadsheet and is ignored for other files.
fn read_table(path: &Path, sheet: Option<&str>) -> Result<RawTable> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    if crate::sheet::is_sheet(path, &bytes) {
        return crate::sheet::sheet_table(path, bytes, sheet);
    }
    let is_parquet = bytes.starts_with(b"PAR1")
        || path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("parquet") || e.eq_ignore_ascii_case("pq"));
    let table = if is_parquet {
        parquet_table(path)?
    } else {
        let text = String::from_utf8(bytes).map_err(|e| {
            Error::invalid(
                path,
                format!(
                    "is not UTF-8 text (byte {}); is it a Parquet file, or a spreadsheet without its .xlsx, .xls or .ods name?",
                    e.utf8_error().valid_up_to()
                ),
            )
        })?;
        text_table(path, &text)?
    };
    Ok(table)
}

/// A file read as text cells, before the columns are chosen.
pub(crate) struct RawTable {
    pub(crate) header: Option<Vec<String>>,
    /// (1-based line or row number, cells)
    pub(crate) rows: Vec<(usize, Vec<String>)>,
    /// What the numbers in `rows` count.
    pub(crate) place: Place,
}

/// What a row number counts, which decides how a bad row is named.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Place {
    /// Lines of a text file (comments and blank lines included).
    Line,
    /// Rows of a Parquet table, from 1.
    Row,
    /// Rows of the named sheet, as the spreadsheet program shows them.
    Sheet(String),
}

impl Place {
    /// The word for one of the numbers in messages.
    pub(crate) fn noun(&self) -> &'static str {
        match self {
            Place::Line => "line",
            Place::Row | Place::Sheet(_) => "row",
        }
    }

    /// The error for a bad row `line` of `path`.
    pub(crate) fn error(&self, path: &Path, line: usize, message: impl Into<String>) -> Error {
        let message = message.into();
        match self {
            Place::Line => Error::BadRow {
                path: path.to_path_buf(),
                line,
                message,
            },
            Place::Row => Error::BadRow {
                path: path.to_path_buf(),
                line,
                message: format!("row {line}: {message}"),
            },
            Place::Sheet(sheet) => Error::BadSheetRow {
                path: path.to_path_buf(),
                sheet: sheet.clone(),
                row: line,
                message,
            },
        }
    }
}

#[derive(Clone, Copy)]
enum Delimiter {
    Char(char),
    Whitespace,
}

fn text_table(path: &Path, text: &str) -> Result<RawTable> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((first_line, first)) = lines.next() else {
        return Err(Error::invalid(
            path,
            "is empty (no header and no data rows)",
        ));
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let delimiter = match ext.as_str() {
        "csv" => Delimiter::Char(','),
        "tsv" | "tab" => Delimiter::Char('\t'),
        _ if first.contains('\t') => Delimiter::Char('\t'),
        _ if first.contains(',') => Delimiter::Char(','),
        _ if first.contains(';') => Delimiter::Char(';'),
        _ => Delimiter::Whitespace,
    };
    let split = |line_no: usize, line: &str| -> Result<Vec<String>> {
        match delimiter {
            Delimiter::Whitespace => Ok(line.split_whitespace().map(str::to_string).collect()),
            Delimiter::Char(c) => split_quoted(line, c).map_err(|message| Error::BadRow {
                path: path.to_path_buf(),
                line: line_no,
                message,
            }),
        }
    };
    let first_cells = split(first_line, first)?;
    let is_header = first_cells.iter().any(|c| c.trim().parse::<f64>().is_err());
    let mut rows = Vec::new();
    let header = if is_header {
        Some(first_cells.iter().map(|c| c.trim().to_string()).collect())
    } else {
        rows.push((first_line, first_cells));
        None
    };
    for (n, line) in lines {
        rows.push((n, split(n, line)?));
    }
    Ok(RawTable {
        header,
        rows,
        place: Place::Line,
    })
}

/// Splits one delimited line, honouring double quotes (`""` inside quotes
/// is a literal quote), as spreadsheets write them.
fn split_quoted(line: &str, delimiter: char) -> std::result::Result<Vec<String>, String> {
    let mut cells = Vec::new();
    let mut cell = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                cell.push('"');
                chars.next();
            }
            (true, '"') => quoted = false,
            (true, c) => cell.push(c),
            (false, '"') if cell.trim().is_empty() => {
                cell.clear();
                quoted = true;
            }
            (false, c) if c == delimiter => cells.push(std::mem::take(&mut cell)),
            (false, c) => cell.push(c),
        }
    }
    if quoted {
        return Err("a quoted field is not closed".into());
    }
    cells.push(cell);
    Ok(cells)
}

fn parquet_table(path: &Path) -> Result<RawTable> {
    use polars::prelude::*;
    let frame = crate::tables::read_table(path)?;
    let header: Vec<String> = frame
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    let mut columns = Vec::with_capacity(header.len());
    for c in frame.columns() {
        // Non-numeric columns come through as text so that choosing one
        // gives the same error as in a text file.
        let text = c
            .cast(&DataType::String)
            .map_err(|e| Error::table(path, format!("column `{}`: {e}", c.name())))?;
        let values: Vec<String> = text
            .str()
            .map_err(|e| Error::table(path, e))?
            .iter()
            .map(|v| v.unwrap_or("").to_string())
            .collect();
        columns.push(values);
    }
    let rows = (0..frame.height())
        .map(|r| (r + 1, columns.iter().map(|c| c[r].clone()).collect()))
        .collect();
    Ok(RawTable {
        header: Some(header),
        rows,
        place: Place::Row,
    })
}

impl RawTable {
    fn resolve(&self, path: &Path, col: &ColumnRef, flag: &str) -> Result<usize> {
        let width = self
            .header
            .as_ref()
            .map_or_else(|| self.rows.first().map_or(0, |r| r.1.len()), Vec::len);
        match col {
            ColumnRef::Index(i) if *i < width => Ok(*i),
            ColumnRef::Index(i) => Err(Error::invalid(
                path,
                format!(
                    "{flag} {i}: the file has {width} columns (indices 0 to {})",
                    width.saturating_sub(1)
                ),
            )),
            ColumnRef::Name(name) => {
                let Some(header) = &self.header else {
                    return Err(Error::invalid(
                        path,
                        format!(
                            "has no header line, so column `{name}` cannot be found; choose columns by 0-based index with {flag}"
                        ),
                    ));
                };
                header.iter().position(|h| h == name).ok_or_else(|| {
                    let names: Vec<String> = header.iter().map(|h| format!("`{h}`")).collect();
                    Error::invalid(
                        path,
                        format!(
                            "has no column `{name}` (its columns: {}); choose one with {flag}",
                            names.join(", ")
                        ),
                    )
                })
            }
        }
    }

    fn samples(self, path: &Path, opts: &ImportOptions) -> Result<FileSamples> {
        let x = self.resolve(path, &opts.x_col, "--x-col")?;
        let h = self.resolve(path, &opts.height_col, "--height-col")?;
        let rotation = match &opts.rotation_col {
            Some(c) => Some(self.resolve(path, c, "--rotation-col")?),
            None => self
                .header
                .as_ref()
                .and_then(|hd| hd.iter().position(|n| n == "rotation")),
        };
        let width = self.header.as_ref().map(Vec::len);
        let bad = |line: usize, message: String| self.place.error(path, line, message);
        let column_name = |i: usize| match &self.header {
            Some(hd) => format!("`{}`", hd[i]),
            None => format!("#{i}"),
        };
        let mut samples = Vec::with_capacity(self.rows.len());
        for (line, cells) in &self.rows {
            let expected = width.unwrap_or_else(|| self.rows[0].1.len());
            if cells.len() != expected {
                return Err(bad(
                    *line,
                    format!("has {} fields, expected {expected}", cells.len()),
                ));
            }
            let number = |i: usize| -> Result<f64> {
                let cell = cells[i].trim();
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    Ok(v) => Err(bad(
                        *line,
                        format!("column {} is {v}, not a finite number", column_name(i)),
                    )),
                    Err(_) => Err(bad(
                        *line,
                        format!(
                            "column {}: cannot read {cell:?} as a number",
                            column_name(i)
                        ),
                    )),
                }
            };
            let height = number(h)?;
            let rotation = match rotation {
                Some(r) => {
                    let v = number(r)?;
                    if v < 0.0 || v.fract() != 0.0 || v > f64::from(u32::MAX) {
                        return Err(bad(
                            *line,
                            format!(
                                "column {}: rotation {v} is not a whole number >= 0",
                                column_name(r)
                            ),
                        ));
                    }
                    Some(v as u32)
                }
                None => None,
            };
            samples.push(Sample {
                line: *line,
                rotation,
                x: number(x)?,
                height_m: match opts.height_unit {
                    HeightUnit::M => height,
                    HeightUnit::Mm => height * 1e-3,
                },
            });
        }
        Ok(FileSamples {
            path: path.to_path_buf(),
            has_rotation: rotation.is_some(),
            place: self.place.clone(),
            samples,
        })
    }
}

/// Imports `files` into a new session at `out`. With `replace`, an
/// existing session directory there is replaced; anything else in the way
/// is an error. Nothing is written at `out` unless the whole import
/// succeeds.
pub fn import(
    files: &[PathBuf],
    opts: &ImportOptions,
    out: &Path,
    replace: bool,
) -> Result<(SessionMeta, Imported)> {
    let imported = read_files(files, opts)?;
    crate::store::check_replaceable(out, replace)?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    let staging = parent.join(format!(
        ".{}.importing-{}",
        out.file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("session"),
        std::process::id()
    ));
    let result = write_staged(&staging, files, opts, &imported);
    let meta = match result {
        Ok(meta) => meta,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(e);
        }
    };
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| Error::io(out, e))?;
    }
    std::fs::rename(&staging, out).map_err(|e| Error::io(out, e))?;
    Ok((meta, imported))
}

fn write_staged(
    staging: &Path,
    files: &[PathBuf],
    opts: &ImportOptions,
    imported: &Imported,
) -> Result<SessionMeta> {
    if staging.exists() {
        std::fs::remove_dir_all(staging).map_err(|e| Error::io(staging, e))?;
    }
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    let mut description = toml::Table::new();
    description.insert(
        "files".into(),
        toml::Value::Array(names.iter().cloned().map(Into::into).collect()),
    );
    let col = |c: &ColumnRef| match c {
        ColumnRef::Name(n) => toml::Value::String(n.clone()),
        ColumnRef::Index(i) => toml::Value::Integer(*i as i64),
    };
    if let Some(c) = &opts.rotation_col {
        description.insert("rotation_col".into(), col(c));
    }
    if let Some(sheet) = &opts.sheet {
        description.insert("sheet".into(), sheet.clone().into());
    }
    if opts.sort {
        description.insert("sort".into(), true.into());
    }
    description.insert("x_col".into(), col(&opts.x_col));
    description.insert("height_col".into(), col(&opts.height_col));
    description.insert(
        "x_unit".into(),
        format!("{:?}", opts.x_unit).to_lowercase().into(),
    );
    description.insert(
        "height_unit".into(),
        format!("{:?}", opts.height_unit).to_lowercase().into(),
    );
    let source = Source {
        kind: SourceKind::Import,
        name: names.join(", "),
        description,
    };
    let mut writer = SessionWriter::create(staging, source, imported.run.clone())?;
    for note in &imported.notes {
        let event = Event::now(note.kind, note.message.clone());
        writer.log(match note.rotation {
            Some(r) => event.at_rotation(r),
            None => event,
        })?;
    }
    for r in &imported.rotations {
        writer.append(r)?;
    }
    writer.finish(Status::Complete)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn fixture(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../fixtures/import")
            .join(name)
    }

    /// Writes `rows` ("x,h" per line) under a `position_mm,height_mm`
    /// header and returns the file.
    fn csv(dir: &Path, name: &str, rows: &[(f64, f64)]) -> PathBuf {
        let mut text = String::from("position_mm,height_mm\n");
        for (x, h) in rows {
            text.push_str(&format!("{x},{h}\n"));
        }
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    }

    fn mm_options(circumference_m: Option<f64>) -> ImportOptions {
        ImportOptions {
            x_col: ColumnRef::Name("position_mm".into()),
            height_col: ColumnRef::Name("height_mm".into()),
            x_unit: PositionUnit::Mm,
            height_unit: HeightUnit::Mm,
            circumference_m,
            ..ImportOptions::default()
        }
    }

    /// Positions of an encoder whose steps alternate 0.26 and 0.39 mm,
    /// `pairs` of them from 0, in hundredths of a mm made exact.
    fn alternating_mm(pairs: usize) -> Vec<f64> {
        (0..pairs)
            .flat_map(|k| [65 * k, 65 * k + 26])
            .map(|h| h as f64 / 100.0)
            .collect()
    }

    #[test]
    fn alternating_steps_are_resampled_reproducing_a_linear_profile() {
        let tmp = tempfile::tempdir().unwrap();
        // 100 pairs of steps: 200 samples on a 65 mm track, the last at
        // 64.61 mm, 0.39 mm short of the first one round the track.
        let height_mm = |x: f64| 2.0 + 0.1 * x;
        let rows: Vec<(f64, f64)> = alternating_mm(100)
            .into_iter()
            .map(|x| (x, height_mm(x)))
            .collect();
        let f = csv(tmp.path(), "enc.csv", &rows);
        let imported = read_files(&[f], &mm_options(Some(0.065))).unwrap();
        let p = &imported.rotations[0].profile;
        assert_eq!(p.x_m.len(), 200, "as many even positions as samples");
        for (i, (&x, &h)) in p.x_m.iter().zip(&p.height_m).enumerate() {
            let x_mm = i as f64 * 0.325;
            assert!((x - x_mm * 1e-3).abs() < 1e-15, "grid x_{i} = {x}");
            let want_mm = if x_mm <= 64.61 {
                height_mm(x_mm)
            } else {
                // Between the last sample and the first one round the
                // track (at 65 mm, height 2 mm).
                let f = (x_mm - 64.61) / 0.39;
                height_mm(64.61) + (height_mm(0.0) - height_mm(64.61)) * f
            };
            assert!(
                (h - want_mm * 1e-3).abs() < 1e-12,
                "height at {x_mm} mm: {h} m, want {want_mm} mm"
            );
        }
        let warning = imported
            .notes
            .iter()
            .find(|n| n.message.contains("uneven"))
            .unwrap();
        assert_eq!(warning.kind, EventKind::Warning);
        assert_eq!(warning.rotation, Some(0));
        assert!(
            warning
                .message
                .contains("smallest 0.2600 mm, largest 0.3900 mm")
                && warning
                    .message
                    .contains("200 even positions 0.3250 mm apart")
                && warning.message.contains("enc.csv"),
            "{}",
            warning.message
        );
    }

    #[test]
    fn evenly_spaced_positions_are_kept_as_they_are() {
        let tmp = tempfile::tempdir().unwrap();
        let rows: Vec<(f64, f64)> = (0..50).map(|i| (0.25 + i as f64, i as f64)).collect();
        let f = csv(tmp.path(), "even.csv", &rows);
        let imported = read_files(&[f], &mm_options(Some(0.05))).unwrap();
        let p = &imported.rotations[0].profile;
        assert!((p.x_m[3] - 3.25e-3).abs() < 1e-15);
        assert!((p.height_m[3] - 3e-3).abs() < 1e-15);
        assert!(imported.notes.is_empty(), "{:?}", imported.notes);
    }

    #[test]
    fn the_circumference_is_the_span_plus_the_median_step() {
        let tmp = tempfile::tempdir().unwrap();
        // Steps of 1 mm with two skipped samples (steps of 2 mm): span
        // 50 mm, median step 1 mm, so 51 mm (a mean step would give
        // 50 + 50/48).
        let rows: Vec<(f64, f64)> = (0..=50)
            .filter(|i| *i != 10 && *i != 20)
            .map(|i| (i as f64, 0.0))
            .collect();
        let f = csv(tmp.path(), "gaps.csv", &rows);
        let imported = read_files(&[f], &mm_options(None)).unwrap();
        assert!((imported.circumference_m - 0.051).abs() < 1e-15);
        let note = &imported.notes[0];
        assert_eq!(note.kind, EventKind::Info);
        assert!(
            note.message.contains("0.051000 m") && note.message.contains("median step 1.0000 mm"),
            "{}",
            note.message
        );
        // Alternating steps: an odd number of samples has as many steps
        // of each kind, and the median is their mean.
        let rows: Vec<(f64, f64)> = alternating_mm(50)
            .into_iter()
            .chain([32.5])
            .map(|x| (x, 0.0))
            .collect();
        let f = csv(tmp.path(), "alt.csv", &rows);
        let imported = read_files(&[f], &mm_options(None)).unwrap();
        assert!((imported.circumference_m - 0.032825).abs() < 1e-12);
        // Evenly spaced positions say so, as before.
        let rows: Vec<(f64, f64)> = (0..40).map(|i| (i as f64 * 0.5, 0.0)).collect();
        let f = csv(tmp.path(), "even.csv", &rows);
        let imported = read_files(&[f], &mm_options(None)).unwrap();
        assert!((imported.circumference_m - 0.02).abs() < 1e-15);
        assert!(
            imported.notes[0]
                .message
                .contains("from 40 evenly spaced positions 0.5000 mm apart"),
            "{:?}",
            imported.notes
        );
    }

    #[test]
    fn an_overlap_past_one_circumference_is_dropped_with_a_warning_saying_how_much() {
        let tmp = tempfile::tempdir().unwrap();
        // 0, 0.5, ..., 100.5 mm on a 100 mm track: 100 and 100.5 mm are
        // the start seen again.
        let rows: Vec<(f64, f64)> = (0..=201).map(|i| (i as f64 * 0.5, i as f64)).collect();
        let f = csv(tmp.path(), "over.csv", &rows);
        let out = tmp.path().join("s");
        let (_, imported) = import(
            std::slice::from_ref(&f),
            &mm_options(Some(0.1)),
            &out,
            false,
        )
        .unwrap();
        let p = &imported.rotations[0].profile;
        assert_eq!(p.x_m.len(), 200);
        assert!(
            (p.x_m[199] - 0.0995).abs() < 1e-15,
            "the rest kept as it is"
        );
        assert!((p.height_m[199] - 0.199).abs() < 1e-15);
        assert_eq!(imported.notes.len(), 1, "evenly spaced: not resampled");
        let message = &imported.notes[0].message;
        assert!(
            message.contains("by 0.500 mm (2 samples)") && message.contains("over.csv"),
            "{message}"
        );
        // In the session's event log, as a warning about rotation 0.
        let session = crate::store::Session::open(&out).unwrap();
        let event = session
            .meta
            .events
            .iter()
            .find(|e| e.message.contains("past one circumference"))
            .unwrap();
        assert_eq!(event.kind, EventKind::Warning);
        assert_eq!(event.rotation, Some(0));

        // Far past one circumference is not an overlap: refused at the
        // last line (202 rows after the header: line 203 holds 100.5 mm).
        let e = read_files(&[f], &mm_options(Some(0.09))).unwrap_err();
        match &e {
            Error::BadRow { line, message, .. } => {
                assert_eq!(*line, 203);
                assert!(message.contains("more than 5 %"), "{message}");
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn positions_that_turn_back_are_refused_with_their_line_unless_sorted() {
        let tmp = tempfile::tempdir().unwrap();
        let mut rows: Vec<(f64, f64)> = (0..20).map(|i| (i as f64, i as f64)).collect();
        rows.swap(4, 5); // data rows 5 and 6: lines 6 and 7
        let f = csv(tmp.path(), "swapped.csv", &rows);
        let e = read_files(std::slice::from_ref(&f), &mm_options(Some(0.02))).unwrap_err();
        let text = e.to_string();
        match &e {
            Error::BadRow { path, line, .. } => {
                assert_eq!(path, &f);
                assert_eq!(*line, 7, "4 after 5 turns back: {text}");
            }
            other => panic!("{other}"),
        }
        assert!(
            text.contains("--sort") && text.contains("swapped.csv:7:"),
            "{text}"
        );

        let opts = ImportOptions {
            sort: true,
            ..mm_options(Some(0.02))
        };
        let imported = read_files(&[f], &opts).unwrap();
        let p = &imported.rotations[0].profile;
        assert!((p.x_m[4] - 0.004).abs() < 1e-15);
        assert!(
            (p.height_m[4] - 0.004).abs() < 1e-15,
            "heights travel with their positions"
        );
        assert!(imported.notes.iter().any(|n| n.message.contains("sorted")));

        // Repeated positions are refused even when sorting.
        rows[5].0 = rows[6].0;
        let f = csv(tmp.path(), "repeat.csv", &rows);
        let e = read_files(&[f], &opts).unwrap_err().to_string();
        assert!(e.contains("repeats"), "{e}");

        // Positions that all decrease are read in reverse.
        let rows: Vec<(f64, f64)> = (0..20).rev().map(|i| (i as f64, i as f64)).collect();
        let f = csv(tmp.path(), "backwards.csv", &rows);
        let imported = read_files(&[f], &mm_options(Some(0.02))).unwrap();
        assert!((imported.rotations[0].profile.height_m[19] - 0.019).abs() < 1e-15);
    }

    fn sheet_options(sheet: &str) -> ImportOptions {
        ImportOptions {
            x_col: ColumnRef::Name("x_mm".into()),
            height_col: ColumnRef::Name("height_mm".into()),
            sheet: Some(sheet.into()),
            ..mm_options(Some(0.2))
        }
    }

    #[test]
    fn an_xlsx_sheet_is_read_by_name_or_index() {
        // fixtures/make_speed_scan.py: sheet `profile`, header on row 3 in
        // columns B and C, x_mm = 10 i, height_mm = 0.5 i.
        let book = fixture("sheets.xlsx");
        let by_name = read_files(std::slice::from_ref(&book), &sheet_options("profile")).unwrap();
        let p = &by_name.rotations[0].profile;
        assert_eq!(p.x_m.len(), 20);
        assert!((p.x_m[3] - 0.03).abs() < 1e-15);
        assert!((p.height_m[3] - 1.5e-3).abs() < 1e-15);
        // Sheet 1 is `profile`; column A is index 0, so B and C are 1, 2.
        let by_index = ImportOptions {
            x_col: ColumnRef::Index(1),
            height_col: ColumnRef::Index(2),
            ..sheet_options("1")
        };
        let again = read_files(std::slice::from_ref(&book), &by_index).unwrap();
        assert_eq!(again.rotations, by_name.rotations);
        // The first sheet is the default, and has no such columns.
        let first = ImportOptions {
            sheet: None,
            ..sheet_options("")
        };
        let e = read_files(&[book], &first).unwrap_err().to_string();
        assert!(e.contains("no column `x_mm`"), "{e}");
    }

    #[test]
    fn an_ods_sheet_reads_like_the_same_xlsx_sheet() {
        let xlsx = read_files(&[fixture("sheets.xlsx")], &sheet_options("profile")).unwrap();
        let ods = read_files(&[fixture("sheets.ods")], &sheet_options("profile")).unwrap();
        assert_eq!(ods.rotations, xlsx.rotations);
        assert_eq!(ods.rotations[0].profile.x_m.len(), 20);
        let e = read_files(&[fixture("sheets.ods")], &sheet_options("bad"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sheets.ods") && e.contains("`notes`, `profile`"),
            "{e}"
        );
    }

    #[test]
    fn a_missing_sheet_is_refused_naming_the_sheets_there_are() {
        let book = fixture("sheets.xlsx");
        let e = read_files(std::slice::from_ref(&book), &sheet_options("nope"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sheets.xlsx")
                && e.contains("no sheet `nope`")
                && e.contains("`notes`, `profile`, `bad`"),
            "{e}"
        );
        let e = read_files(&[book], &sheet_options("3"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--sheet 3: the file has 3 sheets"), "{e}");
        // --sheet on text files only is a mistake worth saying.
        let e = read_files(&[fixture("ripples.csv")], &sheet_options("profile"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("none of the files is a spreadsheet"), "{e}");
    }

    #[test]
    fn a_bad_cell_names_its_sheet_and_row() {
        let e = read_files(&[fixture("sheets.xlsx")], &sheet_options("bad")).unwrap_err();
        match &e {
            Error::BadSheetRow {
                sheet,
                row,
                message,
                ..
            } => {
                assert_eq!(sheet, "bad");
                assert_eq!(*row, 7);
                assert!(
                    message.contains("n/a") && message.contains("height_mm"),
                    "{message}"
                );
            }
            other => panic!("{other}"),
        }
        assert!(
            e.to_string().contains("sheets.xlsx: sheet `bad`, row 7:"),
            "{e}"
        );
    }

    #[test]
    fn the_xlsx_twin_of_a_csv_profile_imports_identically() {
        let opts = ImportOptions {
            x_col: ColumnRef::Name("position_mm".into()),
            height_col: ColumnRef::Name("height_mm".into()),
            ..mm_options(Some(2.0 * std::f64::consts::PI * 0.48))
        };
        let a = read_files(&[fixture("speed-scan/v1.75-p80.csv")], &opts).unwrap();
        let b = read_files(&[fixture("speed-scan/v1.75-p80.xlsx")], &opts).unwrap();
        assert_eq!(a.rotations, b.rotations);
        assert!(a.rotations[0].profile.x_m.len() > 9000);
        // The same warnings, but for the file's name.
        let strip = |i: &Imported| -> Vec<String> {
            i.notes
                .iter()
                .map(|n| n.message.split_once(": ").unwrap().1.to_string())
                .collect()
        };
        assert_eq!(strip(&a), strip(&b));
        assert_eq!(a.notes.len(), 2, "{:?}", a.notes);
    }

    #[test]
    fn damaged_spreadsheets_are_errors_not_panics() {
        let tmp = tempfile::tempdir().unwrap();
        let bytes = std::fs::read(fixture("sheets.xlsx")).unwrap();
        let mut cases: Vec<(String, Vec<u8>)> =
            [0, 1, 4, 30, 100, 1000, bytes.len() / 2, bytes.len() - 1]
                .iter()
                .map(|&n| (format!("cut{n}.xlsx"), bytes[..n.min(bytes.len())].to_vec()))
                .collect();
        for ext in ["xlsx", "xls", "ods", "xlsb"] {
            cases.push((
                format!("noise.{ext}"),
                (0..4096u32).map(|i| (i * 7919 % 251) as u8).collect(),
            ));
        }
        let mut flipped = bytes.clone();
        for i in (200..flipped.len()).step_by(97) {
            flipped[i] ^= 0x5a;
        }
        cases.push(("flipped.xlsx".into(), flipped));
        for (name, data) in cases {
            let path = tmp.path().join(&name);
            std::fs::write(&path, data).unwrap();
            let e = read_files(&[path], &sheet_options("profile")).unwrap_err();
            assert!(e.to_string().contains(&name), "{name}: {e}");
        }
    }

    #[test]
    fn run_conditions_round_trip_through_session_toml() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("s");
        let opts = ImportOptions {
            conditions: RunConditions {
                speed_m_s: Some(1.75),
                wheel_mass_kg: Some(0.45),
                wheel_diameter_m: Some(0.1),
                bed_density_kg_m3: Some(1500.0),
                meta: [
                    "sand=Leighton Buzzard",
                    "humidity_percent=42.5",
                    "passes=80",
                    "dry=true",
                ]
                .iter()
                .map(|s| s.parse().unwrap())
                .collect(),
                ..RunConditions::default()
            },
            ..ImportOptions::default()
        };
        let (_, imported) = import(&[fixture("ripples.csv")], &opts, &out, false).unwrap();
        let run = crate::store::Session::open(&out).unwrap().meta.run;
        assert_eq!(run, imported.run);
        assert_eq!(run.speed_m_s, Some(1.75));
        assert_eq!(run.wheel_mass_kg, Some(0.45));
        assert_eq!(run.wheel_diameter_m, Some(0.1));
        assert_eq!(run.bed_density_kg_m3, Some(1500.0));
        // 1500 kg/m^3 under the paper's 20 mm wheel.
        assert!((run.bed_density_kg_m2.unwrap() - 30.0).abs() < 1e-12);
        assert!(
            imported
                .notes
                .iter()
                .any(|n| n.message.contains("the paper's"))
        );
        assert_eq!(
            run.meta["sand"],
            toml::Value::String("Leighton Buzzard".into())
        );
        assert_eq!(run.meta["humidity_percent"], toml::Value::Float(42.5));
        assert_eq!(run.meta["passes"], toml::Value::Integer(80));
        assert_eq!(run.meta["dry"], toml::Value::Boolean(true));
        let text = std::fs::read_to_string(out.join("session.toml")).unwrap();
        assert!(
            text.contains("speed_m_s = 1.75") && text.contains("[run.meta]"),
            "{text}"
        );

        // A rotation rate alone gives the speed.
        let rate = ImportOptions {
            conditions: RunConditions {
                rotation_hz: Some(0.5),
                ..RunConditions::default()
            },
            ..ImportOptions::default()
        };
        let imported = read_files(&[fixture("ripples.csv")], &rate).unwrap();
        let c = imported.circumference_m;
        assert!((imported.run.speed_m_s.unwrap() - 0.5 * c).abs() < 1e-12);
    }

    #[test]
    fn bad_run_conditions_are_refused_by_flag() {
        let refuse = |conditions: RunConditions, want: &str| {
            let opts = ImportOptions {
                conditions,
                ..ImportOptions::default()
            };
            let e = read_files(&[fixture("ripples.csv")], &opts)
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{e}");
        };
        refuse(
            RunConditions {
                speed_m_s: Some(-1.0),
                ..RunConditions::default()
            },
            "--speed-m-s -1 must be a finite number > 0",
        );
        refuse(
            RunConditions {
                bed_density_kg_m2: Some(30.0),
                bed_density_kg_m3: Some(1500.0),
                ..RunConditions::default()
            },
            "give the bed density once",
        );
        let meta = |items: &[&str]| RunConditions {
            meta: items.iter().map(|s| s.parse().unwrap()).collect(),
            ..RunConditions::default()
        };
        refuse(meta(&["speed_m_s=2"]), "give it with --speed-m-s");
        refuse(meta(&["a=1", "a=2"]), "--meta a is given twice");
        assert!("novalue".parse::<MetaEntry>().is_err());
        assert!("=3".parse::<MetaEntry>().is_err());
        let e: MetaEntry = "note = a=b ".parse().unwrap();
        assert_eq!(
            (e.key.as_str(), e.value),
            ("note", toml::Value::String("a=b".into()))
        );
    }
}
