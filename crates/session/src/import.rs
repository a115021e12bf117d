//! Profiles recorded elsewhere, turned into a session.
//!
//! Reads comma-, tab- or whitespace-separated text and Parquet. Columns are
//! chosen by name or 0-based index; positions may be lengths (m, mm) or
//! angles (deg, rad), heights m or mm. A file without a rotation column is
//! one rotation; several such files are successive rotations. The import
//! is all or nothing: the session is built in a temporary directory beside
//! the target and renamed into place only when complete.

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
/// inferred from evenly spaced positions; files numbered 0, 1, 2, ...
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
        }
    }
}

/// The profiles read from the files, before they are written.
#[derive(Debug, Clone)]
pub struct Imported {
    pub rotations: Vec<Rotation>,
    pub circumference_m: f64,
    /// What the import decided on its own (an inferred circumference),
    /// said to the user and kept in the event log.
    pub notes: Vec<String>,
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
    samples: Vec<Sample>,
}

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
            return Err(Error::BadRow {
                path: read[*fb].path.clone(),
                line: members[0].line,
                message: format!(
                    "rotation {b} comes after rotation {a}: rotations must be in increasing order, each in one block"
                ),
            });
        }
    }

    let mut notes = Vec::new();
    let circumference_m = match opts.circumference_m {
        Some(c) => c,
        None => {
            let (c, n, dx) = infer_circumference(&groups, &read)?;
            let (c, dx) = (
                inferred_in_m(c, opts.x_unit),
                inferred_in_m(dx, opts.x_unit),
            );
            notes.push(format!(
                "circumference {c:.6} m inferred from {n} evenly spaced positions {:.4} mm apart (give --circumference-m to set it)",
                dx * 1e3
            ));
            c
        }
    };

    let rotations = groups
        .iter()
        .map(|(n, fi, members)| build_rotation(*n, &read[*fi].path, members, opts, circumference_m))
        .collect::<Result<Vec<_>>>()?;
    Ok(Imported {
        rotations,
        circumference_m,
        notes,
    })
}

fn build_rotation(
    number: u32,
    path: &Path,
    members: &[&Sample],
    opts: &ImportOptions,
    circumference_m: f64,
) -> Result<Rotation> {
    let mut points: Vec<(f64, f64, usize)> = members
        .iter()
        .map(|s| (opts.x_unit.to_m(s.x, circumference_m), s.height_m, s.line))
        .collect();
    let min = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let (max, max_line) = points
        .iter()
        .map(|p| (p.0, p.2))
        .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a });
    // Positions may start anywhere on the track, but a rotation covers at
    // most one circumference: more would put two samples on one spot.
    if max - min >= circumference_m * (1.0 - 1e-9) && members.len() > 1 {
        return Err(Error::BadRow {
            path: path.to_path_buf(),
            line: max_line,
            message: format!(
                "rotation {number}: positions span {:.6} m, at least one circumference ({circumference_m:.6} m)",
                max - min
            ),
        });
    }
    for p in &mut points {
        p.0 = p.0.rem_euclid(circumference_m);
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    if let Some(w) = points.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::BadRow {
            path: path.to_path_buf(),
            line: w[1].2,
            message: format!(
                "rotation {number}: position {} m repeats the one on line {}",
                w[1].0, w[0].2
            ),
        });
    }
    Ok(Rotation {
        rotation: number,
        profile: BedProfile {
            x_m: points.iter().map(|p| p.0).collect(),
            height_m: points.iter().map(|p| p.1).collect(),
        },
        ..Rotation::default()
    })
}

/// The circumference implied by evenly spaced positions: N samples a
/// spacing dx apart cover N dx. Every rotation must agree.
fn infer_circumference(
    groups: &[(u32, usize, Vec<&Sample>)],
    read: &[FileSamples],
) -> Result<(f64, usize, f64)> {
    let mut found: Option<(f64, usize, f64)> = None;
    for (n, fi, members) in groups {
        let path = &read[*fi].path;
        let mut xs: Vec<(f64, usize)> = members.iter().map(|s| (s.x, s.line)).collect();
        xs.sort_by(|a, b| a.0.total_cmp(&b.0));
        if xs.len() < 3 {
            return Err(Error::invalid(
                path,
                format!(
                    "rotation {n} has {} samples, too few to infer the circumference; give --circumference-m",
                    xs.len()
                ),
            ));
        }
        let span = xs[xs.len() - 1].0 - xs[0].0;
        let dx = span / (xs.len() - 1) as f64;
        // Positions printed with a few digits are not exactly even.
        let tolerance = 1e-3 * dx;
        if let Some(w) = xs
            .windows(2)
            .find(|w| ((w[1].0 - w[0].0) - dx).abs() > tolerance)
        {
            return Err(Error::BadRow {
                path: path.clone(),
                line: w[1].1,
                message: format!(
                    "positions are not evenly spaced (step {} instead of {dx}), so the circumference cannot be inferred; give --circumference-m",
                    w[1].0 - w[0].0
                ),
            });
        }
        let c_native = dx * xs.len() as f64;
        match found {
            None => found = Some((c_native, xs.len(), dx)),
            Some((c, _, _)) if (c - c_native).abs() > 1e-6 * c => {
                return Err(Error::invalid(
                    path,
                    format!(
                        "rotation {n} implies a circumference of {c_native} but an earlier one {c}; give --circumference-m"
                    ),
                ));
            }
            Some(_) => {}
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
    read_raw_table(path)?.samples(path, opts)
}

/// Reads a delimited text or Parquet file into text cells.
pub(crate) fn read_raw_table(path: &Path) -> Result<RawTable> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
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
                    "is not UTF-8 text (byte {}); is it a Parquet file?",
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
    /// "line" for text, "row" for Parquet.
    pub(crate) unit: &'static str,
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
        unit: "line",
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
        unit: "row",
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
        let unit = self.unit;
        let bad = |line: usize, message: String| Error::BadRow {
            path: path.to_path_buf(),
            line,
            message: if unit == "row" {
                format!("row {line}: {message}")
            } else {
                message
            },
        };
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
    let run = RunParameters {
        circumference_m: imported.circumference_m,
        ..RunParameters::default()
    };
    let mut writer = SessionWriter::create(staging, source, run)?;
    for note in &imported.notes {
        writer.log(Event::now(EventKind::Info, note.clone()))?;
    }
    for r in &imported.rotations {
        writer.append(r)?;
    }
    writer.finish(Status::Complete)
}
