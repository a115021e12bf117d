//! Fig. 5 glue: a DEM session's grain snapshots to the radical
//! tessellation (`washboard_dem::structure`) and the grain panels of
//! `washboard_plot::grains`.

use std::collections::HashMap;

use anyhow::{Context, bail};
use washboard_dem::structure::{Bounds, radical_cells};
use washboard_plot::AnyFigure;
use washboard_plot::Rgb;
use washboard_plot::grains::{Colouring, Disk, GrainPanels, OutlineShape};
use washboard_session::Session;

use super::plot::FigureOptions;

/// Colour of open (surface) cells, outside viridis.
const OPEN: Rgb = Rgb(0xe3, 0x77, 0xc2);

pub(crate) fn fig5(
    session: &Session,
    label: &str,
    opts: &FigureOptions,
) -> anyhow::Result<AnyFigure> {
    let snapshots = session
        .snapshots()
        .with_context(|| format!("reading the grain snapshots of {label}"))?;
    if snapshots.is_empty() {
        bail!(
            "session {label} has no grain snapshots (no grains.parquet): fig5 needs a DEM \
             session recorded with snapshot_interval_s"
        );
    }
    let k = opts.pass.unwrap_or(snapshots.len() - 1);
    let snap = snapshots.get(k).with_context(|| {
        format!(
            "session {label} has {} grain snapshots (0 to {}), not {k}",
            snapshots.len(),
            snapshots.len() - 1
        )
    })?;
    let l = session.meta.run.circumference_m;
    // Big bodies (the wheel, 12.5 grain diameters across) are not grains:
    // drawn as outlines, left out of the tessellation and the colours.
    let mut radii: Vec<f64> = snap.grains.iter().map(|g| g.radius_m).collect();
    radii.sort_by(f64::total_cmp);
    let median_r = radii.get(radii.len() / 2).copied().unwrap_or(0.0);
    let is_body = |r: f64| r > 3.0 * median_r;
    let keep: Vec<usize> = (0..snap.grains.len())
        .filter(|&i| !is_body(snap.grains[i].radius_m))
        .collect();
    let outlines: Vec<Disk> = snap
        .grains
        .iter()
        .filter(|g| is_body(g.radius_m))
        .map(|g| Disk {
            x_m: g.x_m.rem_euclid(l),
            y_m: g.y_m,
            radius_m: g.radius_m,
        })
        .collect();
    let floor = session
        .meta
        .source
        .description
        .get("dem")
        .and_then(|d| d.get("floor"))
        .and_then(toml::Value::as_str)
        .unwrap_or("flat");
    let square = session
        .meta
        .source
        .description
        .get("dem")
        .and_then(|d| d.get("wheel_shape"))
        .and_then(toml::Value::as_str)
        == Some("square");
    let bounds = Bounds {
        periodic_length_m: l,
        floor_y_m: (floor != "none").then_some(0.0),
        ceiling_y_m: None,
    };
    let x: Vec<f64> = keep.iter().map(|&i| snap.grains[i].x_m).collect();
    let y: Vec<f64> = keep.iter().map(|&i| snap.grains[i].y_m).collect();
    let r: Vec<f64> = keep.iter().map(|&i| snap.grains[i].radius_m).collect();
    let cells = radical_cells(&x, &y, &r, &bounds)
        .with_context(|| format!("tessellating snapshot {k} of {label}"))?;
    let disks: Vec<Disk> = keep
        .iter()
        .map(|&i| &snap.grains[i])
        .map(|g| Disk {
            x_m: g.x_m.rem_euclid(l),
            y_m: g.y_m,
            radius_m: g.radius_m,
        })
        .collect();
    let mut panels = vec![
        Colouring {
            title: "grain size".into(),
            label: "diameter (mm)".into(),
            values: r.iter().map(|r| 2e3 * r).collect(),
            flagged: Vec::new(),
            flag_label: String::new(),
            flag_colour: OPEN,
        },
        Colouring {
            title: "local packing fraction (radical Voronoi cell)".into(),
            label: "disk area / cell area".into(),
            values: cells
                .iter()
                .map(|c| if c.open { f64::NAN } else { c.packing_fraction })
                .collect(),
            flagged: cells.iter().map(|c| c.open).collect(),
            flag_label: "open (surface)".into(),
            flag_colour: OPEN,
        },
    ];
    let mut title = format!("{label}: internal structure at t = {:.3} s", snap.t_s);
    if k > 0 {
        let before = &snapshots[k - 1];
        let at: HashMap<u32, (f64, f64)> = before
            .ids
            .iter()
            .zip(&before.grains)
            .map(|(&id, g)| (id, (g.x_m, g.y_m)))
            .collect();
        let values = keep
            .iter()
            .map(|&i| (&snap.ids[i], &snap.grains[i]))
            .map(|(id, g)| match at.get(id) {
                Some(&(x0, y0)) => {
                    // Minimum image across the period.
                    let dx = g.x_m - x0;
                    let dx = dx - l * (dx / l).round();
                    1e3 * (dx * dx + (g.y_m - y0).powi(2)).sqrt()
                }
                None => f64::NAN,
            })
            .collect();
        panels.push(Colouring {
            title: format!(
                "displacement since the previous snapshot (t = {:.3} s)",
                before.t_s
            ),
            label: "displacement (mm)".into(),
            values,
            flagged: Vec::new(),
            flag_label: String::new(),
            flag_colour: OPEN,
        });
    } else {
        title.push_str(" (first snapshot: no displacement panel)");
    }
    let window = opts.window.unwrap_or((0.0, l));
    let mut fig = GrainPanels::new(title, disks, panels, window)?;
    fig.outlines = outlines;
    fig.period_m = Some(l);
    // The snapshot stores a square wheel by its circumscribed radius.
    if square {
        fig.outline_shape = OutlineShape::Square;
    }
    Ok(AnyFigure::Grains(fig))
}
