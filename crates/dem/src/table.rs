//! A plain CSV grain table (the columns of the session's grain tables:
//! `x_m,y_m,radius_m,vx_m_s,vy_m_s,omega_rad_s,mass_kg,fixed`), for the
//! examples and the LAMMPS comparison. Row `k` is grain id `k`. An empty
//! `mass_kg` means "from the areal density"; `fixed` is `0`/`1` or
//! `false`/`true`. The optional columns may be absent.

use std::io::Write;
use std::path::Path;

use crate::error::DemError;
use crate::sim::GrainInit;

/// Writes grains as CSV (17 significant digits, round-trips exactly).
pub fn write_grain_csv(path: &Path, grains: &[GrainInit]) -> Result<(), DemError> {
    let io = |error| DemError::Io {
        path: path.to_path_buf(),
        error,
    };
    let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(
        w,
        "x_m,y_m,radius_m,vx_m_s,vy_m_s,omega_rad_s,mass_kg,fixed"
    )
    .map_err(io)?;
    for g in grains {
        let m = g.mass_kg.map(|m| format!("{m:e}")).unwrap_or_default();
        writeln!(
            w,
            "{:e},{:e},{:e},{:e},{:e},{:e},{},{}",
            g.x_m, g.y_m, g.radius_m, g.vx_m_s, g.vy_m_s, g.omega_rad_s, m, g.fixed as u8
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Reads a grain table written by [`write_grain_csv`] (or any CSV with
/// at least `x_m,y_m,radius_m` in its header).
pub fn read_grain_csv(path: &Path) -> Result<Vec<GrainInit>, DemError> {
    let text = std::fs::read_to_string(path).map_err(|error| DemError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let bad = |line: usize, reason: String| DemError::Table {
        path: path.to_path_buf(),
        line,
        reason,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| bad(1, "empty file".into()))?
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (cx, cy, cr) = match (col("x_m"), col("y_m"), col("radius_m")) {
        (Some(a), Some(b), Some(c)) => (a, b, c),
        _ => return Err(bad(1, "header needs x_m, y_m and radius_m".into())),
    };
    let opt = ["vx_m_s", "vy_m_s", "omega_rad_s", "mass_kg", "fixed"].map(col);
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let ln = k + 2;
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let num = |c: usize, name: &str| -> Result<f64, DemError> {
            f.get(c)
                .ok_or_else(|| bad(ln, format!("missing column {name}")))?
                .parse::<f64>()
                .map_err(|e| bad(ln, format!("column {name}: {e}")))
        };
        let optnum = |c: Option<usize>, name: &str| -> Result<Option<f64>, DemError> {
            match c.and_then(|c| f.get(c)) {
                Some(s) if !s.is_empty() => s
                    .parse::<f64>()
                    .map(Some)
                    .map_err(|e| bad(ln, format!("column {name}: {e}"))),
                _ => Ok(None),
            }
        };
        let fixed = match opt[4].and_then(|c| f.get(c)) {
            Some(&"1") | Some(&"true") => true,
            Some(&"0") | Some(&"false") | Some(&"") | None => false,
            Some(other) => return Err(bad(ln, format!("column fixed: `{other}`"))),
        };
        out.push(GrainInit {
            x_m: num(cx, "x_m")?,
            y_m: num(cy, "y_m")?,
            radius_m: num(cr, "radius_m")?,
            vx_m_s: optnum(opt[0], "vx_m_s")?.unwrap_or(0.0),
            vy_m_s: optnum(opt[1], "vy_m_s")?.unwrap_or(0.0),
            omega_rad_s: optnum(opt[2], "omega_rad_s")?.unwrap_or(0.0),
            mass_kg: optnum(opt[3], "mass_kg")?,
            fixed,
            // Grain tables hold disks.
            square_side_m: None,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn csv_round_trip_is_exact() {
        let g = vec![
            GrainInit {
                x_m: 0.1 + 1e-17,
                y_m: 1.0 / 3.0,
                radius_m: 4e-3,
                vx_m_s: -0.25,
                mass_kg: Some(1.6e-4),
                fixed: true,
                ..GrainInit::default()
            },
            GrainInit {
                x_m: 0.2,
                y_m: 0.01,
                radius_m: 3.3e-3,
                omega_rad_s: 12.5,
                ..GrainInit::default()
            },
        ];
        let p = std::env::temp_dir().join(format!("wbdem-table-{}.csv", std::process::id()));
        write_grain_csv(&p, &g).unwrap();
        assert_eq!(read_grain_csv(&p).unwrap(), g);
        std::fs::write(&p, "x_m,y_m\n1,2\n").unwrap();
        assert!(read_grain_csv(&p).is_err());
        std::fs::remove_file(&p).unwrap();
    }
}
