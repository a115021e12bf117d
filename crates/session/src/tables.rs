//! The Parquet tables of a closed session, and the only place polars is
//! used for them.
//!
//! | file                | columns                                                        |
//! | ------------------- | -------------------------------------------------------------- |
//! | `rotations.parquet` | rotation u32, start_t_s?, period_s?, speed_m_s? f64, profile_samples, wheel_samples, dropped_samples u32 |
//! | `profiles.parquet`  | rotation u32, x_m f64, height_m f64                            |
//! | `wheel.parquet`     | rotation u32, t_s f64, x_m f64, z_m f64, in_contact bool, [fx_n? fz_n? f64], [valid bool] |
//!
//! `fx_n`, `fz_n` (force of the bed on the wheel, weight excluded) are
//! written only when some rotation measured them (DEM sessions); null in
//! the rows of rotations that did not. `valid` (bool) is written only when
//! some wheel sample is not a measurement (a sensor at its rail, see
//! [`WheelTrack::valid`]); a table without it is all valid.
//!
//! `?` marks nullable columns. Rows are in rotation order, then in order
//! along the track (profiles) or in time (wheel).

use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;

use polars::prelude::*;

use crate::error::{Error, Result};
use crate::fsutil;
use crate::meta::TableDigest;
use crate::rotation::{BedProfile, Rotation, WheelTrack};

pub const ROTATIONS: &str = "rotations.parquet";
pub const PROFILES: &str = "profiles.parquet";
pub const WHEEL: &str = "wheel.parquet";

/// Writes the three tables of `rotations` into `dir`, each atomically
/// (temporary file, fsync, rename).
/// Returns each file's digest, for `session.toml`.
pub(crate) fn write_all(
    dir: &Path,
    rotations: &[Rotation],
) -> Result<BTreeMap<String, TableDigest>> {
    let n_profile: usize = rotations.iter().map(|r| r.profile.x_m.len()).sum();
    let n_wheel: usize = rotations.iter().map(|r| r.wheel.len()).sum();

    let rotation_table = DataFrame::new(
        rotations.len(),
        vec![
            Column::new(
                "rotation".into(),
                rotations.iter().map(|r| r.rotation).collect::<Vec<u32>>(),
            ),
            Column::new(
                "start_t_s".into(),
                rotations
                    .iter()
                    .map(|r| r.start_t_s)
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                "period_s".into(),
                rotations
                    .iter()
                    .map(|r| r.period_s)
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                "speed_m_s".into(),
                rotations
                    .iter()
                    .map(|r| r.speed_m_s)
                    .collect::<Vec<Option<f64>>>(),
            ),
            Column::new(
                "profile_samples".into(),
                rotations
                    .iter()
                    .map(|r| r.profile.x_m.len() as u32)
                    .collect::<Vec<u32>>(),
            ),
            Column::new(
                "wheel_samples".into(),
                rotations
                    .iter()
                    .map(|r| r.wheel.len() as u32)
                    .collect::<Vec<u32>>(),
            ),
            Column::new(
                "dropped_samples".into(),
                rotations
                    .iter()
                    .map(|r| r.dropped_samples)
                    .collect::<Vec<u32>>(),
            ),
        ],
    );
    write_table(dir, ROTATIONS, rotation_table)?;

    let profile_table = DataFrame::new(
        n_profile,
        vec![
            Column::new(
                "rotation".into(),
                repeat_numbers(rotations, |r| r.profile.x_m.len()),
            ),
            Column::new("x_m".into(), flatten(rotations, |r| &r.profile.x_m)),
            Column::new(
                "height_m".into(),
                flatten(rotations, |r| &r.profile.height_m),
            ),
        ],
    );
    write_table(dir, PROFILES, profile_table)?;

    let wheel_table = DataFrame::new(
        n_wheel,
        vec![
            Column::new(
                "rotation".into(),
                repeat_numbers(rotations, |r| r.wheel.len()),
            ),
            Column::new("t_s".into(), flatten(rotations, |r| &r.wheel.t_s)),
            Column::new("x_m".into(), flatten(rotations, |r| &r.wheel.x_m)),
            Column::new("z_m".into(), flatten(rotations, |r| &r.wheel.z_m)),
            Column::new(
                "in_contact".into(),
                rotations
                    .iter()
                    .flat_map(|r| r.wheel.in_contact.iter().copied())
                    .collect::<Vec<bool>>(),
            ),
        ],
    );
    let mut wheel_table = wheel_table.map_err(|e| Error::table(dir.join(WHEEL), e))?;
    if rotations.iter().any(|r| !r.wheel.fz_n.is_empty()) {
        let forces = |pick: fn(&WheelTrack) -> &Vec<f64>| -> Vec<Option<f64>> {
            rotations
                .iter()
                .flat_map(|r| {
                    let v = pick(&r.wheel);
                    (0..r.wheel.len()).map(move |i| v.get(i).copied())
                })
                .collect()
        };
        for (name, pick) in [
            (
                "fx_n",
                (|w: &WheelTrack| &w.fx_n) as fn(&WheelTrack) -> &Vec<f64>,
            ),
            ("fz_n", |w: &WheelTrack| &w.fz_n),
        ] {
            wheel_table
                .with_column(Column::new(name.into(), forces(pick)))
                .map_err(|e| Error::table(dir.join(WHEEL), e))?;
        }
    }
    if rotations.iter().any(|r| r.wheel.invalid_count() > 0) {
        let valid: Vec<bool> = rotations
            .iter()
            .flat_map(|r| (0..r.wheel.len()).map(|i| r.wheel.is_valid(i)))
            .collect();
        wheel_table
            .with_column(Column::new("valid".into(), valid))
            .map_err(|e| Error::table(dir.join(WHEEL), e))?;
    }
    write_table(dir, WHEEL, Ok(wheel_table))?;
    [ROTATIONS, PROFILES, WHEEL]
        .iter()
        .map(|name| Ok((name.to_string(), digest(&dir.join(name))?)))
        .collect()
}

/// Size and CRC-32 of a file.
pub(crate) fn digest(path: &Path) -> Result<TableDigest> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    Ok(TableDigest {
        bytes: bytes.len() as u64,
        crc32: format!("{:08x}", crc32fast::hash(&bytes)),
    })
}

/// Checks a table against the digest `session.toml` recorded for it.
pub(crate) fn verify(path: &Path, expected: Option<&TableDigest>) -> Result<()> {
    let Some(expected) = expected else {
        return Ok(());
    };
    let got = digest(path)?;
    if &got != expected {
        return Err(Error::table(
            path,
            format!(
                "is damaged or was changed after the session closed: {} bytes with CRC-32 {}, session.toml recorded {} bytes with CRC-32 {}",
                got.bytes, got.crc32, expected.bytes, expected.crc32
            ),
        ));
    }
    Ok(())
}

fn repeat_numbers(rotations: &[Rotation], len: impl Fn(&Rotation) -> usize) -> Vec<u32> {
    rotations
        .iter()
        .flat_map(|r| std::iter::repeat_n(r.rotation, len(r)))
        .collect()
}

fn flatten(rotations: &[Rotation], column: impl Fn(&Rotation) -> &Vec<f64>) -> Vec<f64> {
    rotations
        .iter()
        .flat_map(|r| column(r).iter().copied())
        .collect()
}

fn write_table(dir: &Path, name: &str, frame: PolarsResult<DataFrame>) -> Result<()> {
    let path = dir.join(name);
    let mut frame = frame.map_err(|e| Error::table(&path, e))?;
    fsutil::write_atomic_with(&path, |file| {
        ParquetWriter::new(file)
            .with_compression(ParquetCompression::Zstd(None))
            .finish(&mut frame)
            .map(|_| ())
            .map_err(std::io::Error::other)
    })
}

/// The number of rotations in a closed session: the rows of its rotation
/// table (checked against its digest; it is small), read off the Parquet
/// footer. The large profile and wheel tables are not read, which is what
/// makes this cheaper than [`read_all`] for a sweep counting the passes of
/// every run.
pub(crate) fn count_rotations(
    dir: &Path,
    digests: &BTreeMap<String, TableDigest>,
) -> Result<usize> {
    let path = dir.join(ROTATIONS);
    verify(&path, digests.get(ROTATIONS))?;
    with_reader(&path, |mut reader| reader.num_rows())
}

/// Reads the three tables back into rotations, checking that they fit
/// together.
pub(crate) fn read_all(
    dir: &Path,
    digests: &BTreeMap<String, TableDigest>,
) -> Result<Vec<Rotation>> {
    for name in [ROTATIONS, PROFILES, WHEEL] {
        verify(&dir.join(name), digests.get(name))?;
    }
    let path = dir.join(ROTATIONS);
    let table = read_table(&path)?;
    let numbers = u32_column(&table, "rotation", &path)?;
    let start = optional_f64_column(&table, "start_t_s", &path)?;
    let period = optional_f64_column(&table, "period_s", &path)?;
    let speed = optional_f64_column(&table, "speed_m_s", &path)?;
    let profile_samples = u32_column(&table, "profile_samples", &path)?;
    let wheel_samples = u32_column(&table, "wheel_samples", &path)?;
    let dropped = u32_column(&table, "dropped_samples", &path)?;

    let path_p = dir.join(PROFILES);
    let profiles = read_table(&path_p)?;
    let p_rot = u32_column(&profiles, "rotation", &path_p)?;
    let p_x = f64_column(&profiles, "x_m", &path_p)?;
    let p_h = f64_column(&profiles, "height_m", &path_p)?;

    let path_w = dir.join(WHEEL);
    let wheel = read_table(&path_w)?;
    let w_rot = u32_column(&wheel, "rotation", &path_w)?;
    let w_t = f64_column(&wheel, "t_s", &path_w)?;
    let w_x = f64_column(&wheel, "x_m", &path_w)?;
    let w_z = f64_column(&wheel, "z_m", &path_w)?;
    let w_c = bool_column(&wheel, "in_contact", &path_w)?;
    let has_forces = wheel
        .get_column_names()
        .iter()
        .any(|c| c.as_str() == "fz_n");
    let (w_fx, w_fz) = if has_forces {
        (
            optional_f64_column(&wheel, "fx_n", &path_w)?,
            optional_f64_column(&wheel, "fz_n", &path_w)?,
        )
    } else {
        (Vec::new(), Vec::new())
    };
    let has_valid = wheel
        .get_column_names()
        .iter()
        .any(|c| c.as_str() == "valid");
    let w_valid = if has_valid {
        bool_column(&wheel, "valid", &path_w)?
    } else {
        Vec::new()
    };
    // A rotation's validity: empty when all its samples are valid, as the
    // recorder writes it.
    let valid_of = |range: std::ops::Range<usize>| -> Vec<bool> {
        match w_valid.get(range) {
            Some(v) if v.iter().any(|ok| !ok) => v.to_vec(),
            _ => Vec::new(),
        }
    };
    // A rotation's forces: all present, or none (empty).
    let forces_of = |v: &[Option<f64>], range: std::ops::Range<usize>| -> Vec<f64> {
        v.get(range)
            .and_then(|s| s.iter().copied().collect::<Option<Vec<f64>>>())
            .unwrap_or_default()
    };

    let mut rotations = Vec::with_capacity(numbers.len());
    let (mut p_at, mut w_at) = (0usize, 0usize);
    for i in 0..numbers.len() {
        let n = numbers[i];
        let np = profile_samples[i] as usize;
        let nw = wheel_samples[i] as usize;
        let p_range = rows_of(&p_rot, p_at, np, n, &path_p)?;
        let w_range = rows_of(&w_rot, w_at, nw, n, &path_w)?;
        p_at = p_range.end;
        w_at = w_range.end;
        rotations.push(Rotation {
            rotation: n,
            start_t_s: start[i],
            period_s: period[i],
            speed_m_s: speed[i],
            dropped_samples: dropped[i],
            profile: BedProfile {
                x_m: p_x[p_range.clone()].to_vec(),
                height_m: p_h[p_range].to_vec(),
            },
            wheel: WheelTrack {
                t_s: w_t[w_range.clone()].to_vec(),
                x_m: w_x[w_range.clone()].to_vec(),
                z_m: w_z[w_range.clone()].to_vec(),
                in_contact: w_c[w_range.clone()].to_vec(),
                fx_n: forces_of(&w_fx, w_range.clone()),
                fz_n: forces_of(&w_fz, w_range.clone()),
                valid: valid_of(w_range),
            },
        });
    }
    for (rows, used, path) in [(p_rot.len(), p_at, &path_p), (w_rot.len(), w_at, &path_w)] {
        if rows != used {
            return Err(Error::table(
                path,
                format!("{} rows belong to no rotation in {ROTATIONS}", rows - used),
            ));
        }
    }
    Ok(rotations)
}

/// What can be read of a session whose tables do not fit together or do
/// not all read: each of the three tables on its own (checked against
/// its digest), the rotations numbered by whichever intact table has
/// them, and for each table that failed, its name and why. A rotation
/// keeps every part an intact table holds; a part whose table is lost is
/// empty (a profile or wheel track) or unknown (times, speed).
pub(crate) fn read_salvageable(
    dir: &Path,
    digests: &BTreeMap<String, TableDigest>,
) -> (Vec<Rotation>, Vec<(String, String)>) {
    let mut lost = Vec::new();
    let mut keep = |name: &str, r: Result<RowsByRotation>| match r {
        Ok(rows) => Some(rows),
        Err(e) => {
            lost.push((name.to_string(), e.to_string()));
            None
        }
    };
    let load = |name: &str| -> Result<(DataFrame, std::path::PathBuf)> {
        let path = dir.join(name);
        verify(&path, digests.get(name))?;
        Ok((read_table(&path)?, path))
    };
    let rotations = keep(
        ROTATIONS,
        load(ROTATIONS).and_then(|(t, path)| {
            let numbers = u32_column(&t, "rotation", &path)?;
            let start = optional_f64_column(&t, "start_t_s", &path)?;
            let period = optional_f64_column(&t, "period_s", &path)?;
            let speed = optional_f64_column(&t, "speed_m_s", &path)?;
            let dropped = u32_column(&t, "dropped_samples", &path)?;
            Ok(numbers
                .iter()
                .enumerate()
                .map(|(i, &n)| {
                    let mut r = Rotation {
                        rotation: n,
                        start_t_s: start[i],
                        period_s: period[i],
                        speed_m_s: speed[i],
                        dropped_samples: dropped[i],
                        ..Rotation::default()
                    };
                    r.profile = BedProfile::default();
                    (n, r)
                })
                .collect())
        }),
    );
    let profiles = keep(
        PROFILES,
        load(PROFILES).and_then(|(t, path)| {
            let n = u32_column(&t, "rotation", &path)?;
            let x = f64_column(&t, "x_m", &path)?;
            let h = f64_column(&t, "height_m", &path)?;
            Ok(group_rows(&n, |range, r: &mut Rotation| {
                r.profile = BedProfile {
                    x_m: x[range.clone()].to_vec(),
                    height_m: h[range].to_vec(),
                };
            }))
        }),
    );
    let wheel = keep(
        WHEEL,
        load(WHEEL).and_then(|(t, path)| {
            let n = u32_column(&t, "rotation", &path)?;
            let ts = f64_column(&t, "t_s", &path)?;
            let x = f64_column(&t, "x_m", &path)?;
            let z = f64_column(&t, "z_m", &path)?;
            let c = bool_column(&t, "in_contact", &path)?;
            let valid = if t.get_column_names().iter().any(|c| c.as_str() == "valid") {
                bool_column(&t, "valid", &path)?
            } else {
                Vec::new()
            };
            Ok(group_rows(&n, |range, r: &mut Rotation| {
                let v = valid.get(range.clone()).unwrap_or_default();
                r.wheel = WheelTrack {
                    t_s: ts[range.clone()].to_vec(),
                    x_m: x[range.clone()].to_vec(),
                    z_m: z[range.clone()].to_vec(),
                    in_contact: c[range].to_vec(),
                    // Validity, kept: a rail sample stays marked.
                    valid: if v.iter().any(|ok| !ok) {
                        v.to_vec()
                    } else {
                        Vec::new()
                    },
                    ..WheelTrack::default()
                };
            }))
        }),
    );
    // Every rotation any intact table names, in order; the parts merged.
    let mut merged: BTreeMap<u32, Rotation> = BTreeMap::new();
    for rows in [rotations, profiles, wheel].into_iter().flatten() {
        for (n, part) in rows {
            let r = merged.entry(n).or_insert_with(|| Rotation {
                rotation: n,
                ..Rotation::default()
            });
            if part.start_t_s.is_some() || part.period_s.is_some() || part.speed_m_s.is_some() {
                r.start_t_s = part.start_t_s;
                r.period_s = part.period_s;
                r.speed_m_s = part.speed_m_s;
                r.dropped_samples = part.dropped_samples;
            }
            if !part.profile.x_m.is_empty() {
                r.profile = part.profile;
            }
            if !part.wheel.is_empty() {
                r.wheel = part.wheel;
            }
        }
    }
    (merged.into_values().collect(), lost)
}

/// Rows of a table grouped by their rotation number, in order.
type RowsByRotation = Vec<(u32, Rotation)>;

/// One partial rotation per run of equal rotation numbers, filled by `fill`
/// from the rows of that run.
fn group_rows(
    numbers: &[u32],
    mut fill: impl FnMut(std::ops::Range<usize>, &mut Rotation),
) -> RowsByRotation {
    let mut out = Vec::new();
    let mut start = 0;
    while start < numbers.len() {
        let n = numbers[start];
        let end = numbers[start..]
            .iter()
            .position(|&m| m != n)
            .map_or(numbers.len(), |k| start + k);
        let mut r = Rotation {
            rotation: n,
            ..Rotation::default()
        };
        fill(start..end, &mut r);
        out.push((n, r));
        start = end;
    }
    out
}

/// The `len` rows from `at`, which must all belong to rotation `n`.
fn rows_of(
    numbers: &[u32],
    at: usize,
    len: usize,
    n: u32,
    path: &Path,
) -> Result<std::ops::Range<usize>> {
    let range = at..at + len;
    match numbers.get(range.clone()) {
        Some(rows) if rows.iter().all(|&r| r == n) => Ok(range),
        _ => Err(Error::table(
            path,
            format!(
                "rows {at}..{} should all be rotation {n}, as {ROTATIONS} says; they are not",
                at + len
            ),
        )),
    }
}

/// Reads one Parquet file whole.
///
/// The Parquet decoder panics on some corrupted footers instead of
/// returning an error; a file from outside must not bring the program
/// down, so such a panic becomes an error naming the file.
pub fn read_table(path: &Path) -> Result<DataFrame> {
    with_reader(path, |reader| reader.finish())
}

/// Opens a Parquet file and asks `read` something of it, turning the
/// decoder's errors and panics into errors naming the file.
fn with_reader<T>(
    path: &Path,
    read: impl FnOnce(ParquetReader<File>) -> PolarsResult<T>,
) -> Result<T> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    match quiet_panics::catch(move || read(ParquetReader::new(file))) {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(e)) => Err(Error::table(
            path,
            format!("not a readable Parquet table: {e}"),
        )),
        Err(panic) => Err(Error::table(
            path,
            format!("not a readable Parquet table: the decoder failed ({panic})"),
        )),
    }
}

/// Runs a closure, turning a panic into an `Err` with its message, and
/// keeping the default hook from printing it (the caller reports it).
mod quiet_panics {
    use std::cell::Cell;
    use std::panic::{self, AssertUnwindSafe};
    use std::sync::Once;

    thread_local! {
        static QUIET: Cell<bool> = const { Cell::new(false) };
    }

    pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, String> {
        static HOOK: Once = Once::new();
        HOOK.call_once(|| {
            let previous = panic::take_hook();
            panic::set_hook(Box::new(move |info| {
                if !QUIET.with(Cell::get) {
                    previous(info);
                }
            }));
        });
        QUIET.with(|q| q.set(true));
        let result = panic::catch_unwind(AssertUnwindSafe(f));
        QUIET.with(|q| q.set(false));
        result.map_err(|payload| {
            payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string())
        })
    }
}

fn column<'a>(frame: &'a DataFrame, name: &str, path: &Path) -> Result<&'a Column> {
    frame
        .column(name)
        .map_err(|_| Error::table(path, format!("has no column `{name}`")))
}

fn wrong_type(path: &Path, name: &str, column: &Column, expected: &str) -> Error {
    Error::table(
        path,
        format!("column `{name}` is {}, expected {expected}", column.dtype()),
    )
}

fn no_nulls<T>(values: Vec<Option<T>>, path: &Path, name: &str) -> Result<Vec<T>> {
    let n = values.len();
    let out: Vec<T> = values.into_iter().flatten().collect();
    if out.len() != n {
        return Err(Error::table(
            path,
            format!("column `{name}` has {} nulls", n - out.len()),
        ));
    }
    Ok(out)
}

pub(crate) fn optional_f64_column(
    frame: &DataFrame,
    name: &str,
    path: &Path,
) -> Result<Vec<Option<f64>>> {
    let c = column(frame, name, path)?;
    let values = c.f64().map_err(|_| wrong_type(path, name, c, "f64"))?;
    Ok(values.iter().collect())
}

pub(crate) fn f64_column(frame: &DataFrame, name: &str, path: &Path) -> Result<Vec<f64>> {
    no_nulls(optional_f64_column(frame, name, path)?, path, name)
}

fn u32_column(frame: &DataFrame, name: &str, path: &Path) -> Result<Vec<u32>> {
    let c = column(frame, name, path)?;
    let values = c.u32().map_err(|_| wrong_type(path, name, c, "u32"))?;
    no_nulls(values.iter().collect(), path, name)
}

fn bool_column(frame: &DataFrame, name: &str, path: &Path) -> Result<Vec<bool>> {
    let c = column(frame, name, path)?;
    let values = c.bool().map_err(|_| wrong_type(path, name, c, "bool"))?;
    no_nulls(values.iter().collect(), path, name)
}

/// A column of a derived table (analysis results beside a session).
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    F64(Vec<Option<f64>>),
    U32(Vec<Option<u32>>),
    Bool(Vec<Option<bool>>),
    Text(Vec<Option<String>>),
}

impl ColumnData {
    fn len(&self) -> usize {
        match self {
            ColumnData::F64(v) => v.len(),
            ColumnData::U32(v) => v.len(),
            ColumnData::Bool(v) => v.len(),
            ColumnData::Text(v) => v.len(),
        }
    }
}

/// Writes named columns as one Parquet table, atomically. All columns
/// must have the same length.
pub fn write_columns(path: &Path, columns: Vec<(&str, ColumnData)>) -> Result<()> {
    let height = columns.first().map_or(0, |c| c.1.len());
    if let Some((name, c)) = columns.iter().find(|c| c.1.len() != height) {
        return Err(Error::table(
            path,
            format!(
                "column `{name}` has {} rows, the first column {height}",
                c.len()
            ),
        ));
    }
    let columns = columns
        .into_iter()
        .map(|(name, data)| match data {
            ColumnData::F64(v) => Column::new(name.into(), v),
            ColumnData::U32(v) => Column::new(name.into(), v),
            ColumnData::Bool(v) => Column::new(name.into(), v),
            ColumnData::Text(v) => Column::new(name.into(), v),
        })
        .collect();
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("table.parquet");
    write_table(dir, name, DataFrame::new(height, columns))
}
