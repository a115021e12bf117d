//! Grain tables: the initial state of a DEM scene (CSV or Parquet), and
//! the grain snapshots a DEM session stores (`grains.parquet`).
//!
//! Columns (a stable interface): `x_m`, `y_m`, `radius_m`, and optional
//! `vx_m_s`, `vy_m_s`, `omega_rad_s`, `mass_kg`, `fixed` (0/1 or
//! true/false). Snapshots add `id` and `t_s` in front.

use std::path::Path;

use crate::error::{Error, Result};
use crate::import::read_raw_table;
use crate::tables::{ColumnData, write_columns};

/// One grain of a table.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GrainRow {
    pub x_m: f64,
    pub y_m: f64,
    pub radius_m: f64,
    pub vx_m_s: f64,
    pub vy_m_s: f64,
    pub omega_rad_s: f64,
    /// `None`: from the scene's 2D density.
    pub mass_kg: Option<f64>,
    pub fixed: bool,
}

/// Grains at one time of a DEM run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Snapshot {
    pub t_s: f64,
    /// Grain ids, parallel to `grains`.
    pub ids: Vec<u32>,
    pub grains: Vec<GrainRow>,
}

/// Reads an initial grain table; every bad value names its file and line.
pub fn read_grain_table(path: &Path) -> Result<Vec<GrainRow>> {
    let table = read_raw_table(path)?;
    let header = table.header.as_ref().ok_or_else(|| {
        Error::invalid(
            path,
            "a grain table needs a header line (x_m, y_m, radius_m, ...)",
        )
    })?;
    let find = |name: &str| header.iter().position(|h| h == name);
    let required = |name: &str| {
        find(name).ok_or_else(|| {
            Error::invalid(
                path,
                format!("has no column `{name}` (a grain table needs x_m, y_m and radius_m)"),
            )
        })
    };
    let (x, y, r) = (required("x_m")?, required("y_m")?, required("radius_m")?);
    let (vx, vy, om, mass, fixed) = (
        find("vx_m_s"),
        find("vy_m_s"),
        find("omega_rad_s"),
        find("mass_kg"),
        find("fixed"),
    );
    let mut out = Vec::with_capacity(table.rows.len());
    for (line, cells) in &table.rows {
        let bad = |message: String| table.place.error(path, *line, message);
        if cells.len() != header.len() {
            return Err(bad(format!(
                "has {} fields, expected {}",
                cells.len(),
                header.len()
            )));
        }
        let number = |i: usize| -> Result<f64> {
            let cell = cells[i].trim();
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(format!(
                    "column `{}`: {cell:?} is not a finite number",
                    header[i]
                ))),
            }
        };
        let optional = |i: Option<usize>| i.map(number).transpose();
        let radius_m = number(r)?;
        if radius_m <= 0.0 {
            return Err(bad(format!("radius_m {radius_m} must be > 0")));
        }
        let mass_kg = optional(mass)?;
        if let Some(m) = mass_kg
            && m <= 0.0
        {
            return Err(bad(format!("mass_kg {m} must be > 0")));
        }
        let fixed = match fixed.map(|i| cells[i].trim().to_ascii_lowercase()) {
            None => false,
            Some(v) if v == "1" || v == "true" => true,
            Some(v) if v == "0" || v == "false" || v.is_empty() => false,
            Some(v) => {
                return Err(bad(format!(
                    "column `fixed`: {v:?} is not 0, 1, true or false"
                )));
            }
        };
        out.push(GrainRow {
            x_m: number(x)?,
            y_m: number(y)?,
            radius_m,
            vx_m_s: optional(vx)?.unwrap_or(0.0),
            vy_m_s: optional(vy)?.unwrap_or(0.0),
            omega_rad_s: optional(om)?.unwrap_or(0.0),
            mass_kg,
            fixed,
        });
    }
    if out.is_empty() {
        return Err(Error::invalid(path, "holds no grains"));
    }
    Ok(out)
}

/// Writes snapshots as one tidy table: one row per grain and time.
pub(crate) fn write_snapshots(path: &Path, snapshots: &[Snapshot]) -> Result<()> {
    let rows = || {
        snapshots.iter().flat_map(|s| {
            s.ids
                .iter()
                .zip(&s.grains)
                .map(move |(&id, g)| (s.t_s, id, g))
        })
    };
    let f =
        |get: fn(&GrainRow) -> f64| ColumnData::F64(rows().map(|(_, _, g)| Some(get(g))).collect());
    write_columns(
        path,
        vec![
            (
                "id",
                ColumnData::U32(rows().map(|(_, id, _)| Some(id)).collect()),
            ),
            (
                "t_s",
                ColumnData::F64(rows().map(|(t, _, _)| Some(t)).collect()),
            ),
            ("x_m", f(|g| g.x_m)),
            ("y_m", f(|g| g.y_m)),
            ("radius_m", f(|g| g.radius_m)),
            ("vx_m_s", f(|g| g.vx_m_s)),
            ("vy_m_s", f(|g| g.vy_m_s)),
            ("omega_rad_s", f(|g| g.omega_rad_s)),
            (
                "mass_kg",
                ColumnData::F64(rows().map(|(_, _, g)| g.mass_kg).collect()),
            ),
            (
                "fixed",
                ColumnData::Bool(rows().map(|(_, _, g)| Some(g.fixed)).collect()),
            ),
        ],
    )
}

/// Reads `grains.parquet` back into snapshots (in time order).
pub fn read_snapshots(path: &Path) -> Result<Vec<Snapshot>> {
    use crate::tables::{f64_column, optional_f64_column};
    let frame = crate::tables::read_table(path)?;
    let ids = frame
        .column("id")
        .and_then(|c| c.u32().cloned())
        .map_err(|_| Error::table(path, "column `id` missing or not u32"))?;
    let fixed = frame
        .column("fixed")
        .and_then(|c| c.bool().cloned())
        .map_err(|_| Error::table(path, "column `fixed` missing or not bool"))?;
    let t = f64_column(&frame, "t_s", path)?;
    let cols: Vec<Vec<f64>> = ["x_m", "y_m", "radius_m", "vx_m_s", "vy_m_s", "omega_rad_s"]
        .iter()
        .map(|n| f64_column(&frame, n, path))
        .collect::<Result<_>>()?;
    let mass = optional_f64_column(&frame, "mass_kg", path)?;
    let mut out: Vec<Snapshot> = Vec::new();
    for (i, (id, fx)) in ids.iter().zip(fixed.iter()).enumerate() {
        let (Some(id), Some(fx)) = (id, fx) else {
            return Err(Error::table(path, format!("row {i}: null id or fixed")));
        };
        if out.last().is_none_or(|s| s.t_s.to_bits() != t[i].to_bits()) {
            out.push(Snapshot {
                t_s: t[i],
                ..Snapshot::default()
            });
        }
        if let Some(s) = out.last_mut() {
            s.ids.push(id);
            s.grains.push(GrainRow {
                x_m: cols[0][i],
                y_m: cols[1][i],
                radius_m: cols[2][i],
                vx_m_s: cols[3][i],
                vy_m_s: cols[4][i],
                omega_rad_s: cols[5][i],
                mass_kg: mass[i],
                fixed: fx,
            });
        }
    }
    Ok(out)
}
