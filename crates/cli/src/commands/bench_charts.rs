//! The bench CSVs in `docs/` drawn as speed-against-accuracy charts (they
//! replace the matplotlib scripts). Each reader names the file, line and
//! column of a bad value.

use std::path::Path;

use anyhow::{Context, bail};
use washboard_plot::Rgb;
use washboard_plot::chart::{Axis, Band, Marker, Panels, Rule, Series, XyChart};
use washboard_plot::colormap::palette;
use washboard_plot::figures::{LabelledPoint, speed_against_accuracy};

/// A CSV file with a header: quoted fields may hold commas, `""` is a
/// quote.
pub(crate) struct Csv {
    path: String,
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

impl Csv {
    pub(crate) fn read(path: &Path) -> anyhow::Result<Csv> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let header = match lines.next() {
            Some((_, l)) => split_csv(l),
            None => bail!("{} is empty (expected a header line)", path.display()),
        };
        let rows = lines.map(|(i, l)| (i + 1, split_csv(l))).collect();
        Ok(Csv {
            path: path.display().to_string(),
            header,
            rows,
        })
    }

    fn column(&self, name: &str) -> anyhow::Result<usize> {
        self.header.iter().position(|h| h == name).with_context(|| {
            format!(
                "{}: no column {name:?} (columns: {})",
                self.path,
                self.header.join(", ")
            )
        })
    }

    /// A text column.
    fn text(&self, name: &str) -> anyhow::Result<Vec<String>> {
        let c = self.column(name)?;
        self.rows
            .iter()
            .map(|(line, cells)| {
                cells
                    .get(c)
                    .cloned()
                    .with_context(|| format!("{} line {line}: no value for {name}", self.path))
            })
            .collect()
    }

    /// A numeric column; empty cells and NaN are NaN.
    fn number(&self, name: &str) -> anyhow::Result<Vec<f64>> {
        let c = self.column(name)?;
        self.rows
            .iter()
            .map(|(line, cells)| {
                let cell = cells.get(c).map(|s| s.trim()).unwrap_or("");
                if cell.is_empty() {
                    return Ok(f64::NAN);
                }
                cell.parse::<f64>().with_context(|| {
                    format!(
                        "{} line {line}, column {name}: {cell:?} is not a number",
                        self.path
                    )
                })
            })
            .collect()
    }
}

fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cell = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(ch) = chars.next() {
        match (ch, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cell.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cell)),
            _ => cell.push(ch),
        }
    }
    out.push(cell);
    out
}

/// The DEM time-step study (`docs/dem_timestep.csv` from the dem crate's
/// `dem_timestep` example): restitution error and energy drift (left) and
/// speed (right) against dt/t_c, the measured stability limit, the
/// unstable region, the engine's error law and the step it picks for the
/// default restitution tolerance.
pub(crate) fn dem_timestep(csv: &Csv) -> anyhow::Result<XyChart> {
    let r = csv.number("dt_over_tc")?;
    let gas = csv.number("gas_stable")?;
    let bed = csv.number("bed_stable")?;
    let ok: Vec<bool> = gas
        .iter()
        .zip(&bed)
        .map(|(g, b)| *g == 1.0 && *b == 1.0)
        .collect();
    let limit = r
        .iter()
        .zip(&ok)
        .filter(|(_, o)| **o)
        .map(|(r, _)| *r)
        .fold(f64::NAN, f64::max);
    let mut c = XyChart::new(
        "DEM time step: accuracy and speed against dt / t_c",
        Axis::log("time step dt / t_c"),
        Axis::log("relative error"),
    );
    c.y2 = Some(Axis::log("speed: simulated s per wall s"));
    c.size = (1100, 650);
    let stable = |name: &str| -> anyhow::Result<Vec<(f64, f64)>> {
        Ok(r.iter()
            .zip(csv.number(name)?)
            .zip(&ok)
            .filter(|(_, o)| **o)
            .map(|((&x, y), _)| (x, y))
            .collect())
    };
    for (i, (name, label, marker)) in [
        (
            "restitution_rel_error_m1",
            "restitution error, equal masses",
            Marker::Circle,
        ),
        (
            "restitution_rel_error_m5",
            "restitution error, mass ratio 5",
            Marker::Square,
        ),
        (
            "restitution_rel_error_worst",
            "restitution error, worst over t_c/dt offsets and phases",
            Marker::Cross,
        ),
        (
            "gas_energy_rel_drift",
            "energy drift, elastic gas",
            Marker::Triangle,
        ),
    ]
    .into_iter()
    // Files written before the worst-case sweep have no such column.
    .filter(|(name, _, _)| csv.header.iter().any(|h| h == name))
    .enumerate()
    {
        c.series.push(
            Series::line(label, stable(name)?)
                .marker(marker)
                .colour(palette(i)),
        );
    }
    c.series.push(
        Series::line(
            "simulated s per wall s, 400-disk bed (right)",
            stable("sim_s_per_wall_s")?,
        )
        .dashed()
        .marker(Marker::Cross)
        .colour(Rgb(60, 60, 60))
        .right(),
    );
    if limit.is_finite() {
        let top = r.iter().copied().fold(limit, f64::max) * 1.2;
        c.rules.push(Rule::vertical(
            limit,
            format!("stability limit (measured) {limit:.2} t_c"),
            Rgb(214, 39, 40),
        ));
        c.bands.push(Band {
            x0: limit,
            x1: top,
            label: Some(format!(
                "unstable (runs refused above {} t_c)",
                washboard_dem::MAX_STABLE_DT_OVER_TC
            )),
            colour: Rgb(214, 39, 40),
        });
    }
    // The error law the engine picks its step with, for the chart's e =
    // 0.5, over its range; and the step it picks by default.
    let e = washboard_dem::ContactParams::default().restitution;
    let tol = washboard_dem::DEFAULT_RESTITUTION_TOLERANCE;
    let law: Vec<(f64, f64)> = r
        .iter()
        .copied()
        .filter(|&x| x <= washboard_dem::ERROR_LAW_MAX_DT_OVER_TC)
        .filter_map(|x| washboard_dem::restitution_error_bound(x, e).map(|b| (x, b)))
        .collect();
    if !law.is_empty() {
        c.series.push(
            Series::line(
                format!("error law A(e) (dt/t_c)^2, e = {e} (the engine's bound)"),
                law,
            )
            .dashed()
            .colour(Rgb(148, 103, 189)),
        );
    }
    let default = washboard_dem::dt_over_tc_for_tolerance(tol, e)?;
    c.rules.push(Rule::vertical(
        default,
        format!(
            "default dt = t_c / {:.1} (restitution error <= {} %)",
            1.0 / default,
            100.0 * tol
        ),
        Rgb(31, 119, 180),
    ));
    c.rules.push(Rule::horizontal(
        tol,
        format!("default tolerance {} %", 100.0 * tol),
        Rgb(31, 119, 180),
    ));
    c.rules.push(Rule::vertical(
        0.02,
        "t_c / 50 (the fixed default before)",
        Rgb(160, 160, 160),
    ));
    Ok(c)
}

/// The analysis methods' RMS error against time per rotation
/// (`docs/analysis_bench.csv`), one panel per metric, with the time of one
/// real FFT and the 200 µs budget.
pub(crate) fn analysis_speed(csv: &Csv) -> anyhow::Result<Panels> {
    let metric = csv.text("metric")?;
    let method = csv.text("method")?;
    let class = csv.text("class")?;
    let time = csv.number("time_per_rotation_us")?;
    let err = csv.number("rms_error")?;
    let unit = csv.text("error_unit")?;
    let crb = csv.number("crb_ratio")?;
    let baseline = (0..metric.len())
        .find(|&i| class[i] == "baseline")
        .map(|i| time[i]);
    let mut metrics: Vec<(String, String)> = (0..metric.len())
        .filter(|&i| class[i] != "baseline" && time[i].is_finite() && err[i].is_finite())
        .map(|i| (metric[i].clone(), unit[i].clone()))
        .collect();
    metrics.sort();
    metrics.dedup();
    if metrics.is_empty() {
        bail!("{}: no row has both a time and an error", csv.path);
    }
    let charts = metrics
        .iter()
        .map(|(m, u)| {
            let rows: Vec<usize> = (0..metric.len())
                .filter(|&i| &metric[i] == m && &unit[i] == u && class[i] != "baseline")
                .filter(|&i| time[i].is_finite() && err[i].is_finite())
                .collect();
            // An exact method (zero error) sits a decade below the rest.
            let floor = rows
                .iter()
                .map(|&i| err[i])
                .filter(|e| *e > 0.0)
                .fold(f64::INFINITY, f64::min)
                / 10.0;
            let points: Vec<LabelledPoint> = rows
                .iter()
                .map(|&i| LabelledPoint {
                    group: format!(
                        "{} ({}){}{}",
                        method[i],
                        class[i],
                        if crb[i].is_finite() {
                            format!(", {:.2}x sqrt CRB", crb[i])
                        } else {
                            String::new()
                        },
                        if err[i] == 0.0 { " [exact: 0]" } else { "" }
                    ),
                    label: String::new(),
                    x: time[i],
                    y: if err[i] > 0.0 { err[i] } else { floor },
                    marker: if class[i] == "fast" {
                        Marker::Circle
                    } else {
                        Marker::Square
                    },
                })
                .collect();
            let mut c = speed_against_accuracy(
                m,
                Axis::log("time per rotation (µs), N = 4096"),
                Axis::log(format!("RMS error ({u})")),
                &points,
            );
            if let Some(b) = baseline.filter(|b| b.is_finite()) {
                c.rules
                    .push(Rule::vertical(b, "one real FFT", Rgb(120, 120, 120)));
            }
            c.rules
                .push(Rule::vertical(200.0, "200 µs budget", Rgb(214, 39, 40)));
            c
        })
        .collect();
    Ok(Panels {
        title: "analysis methods: accuracy against speed (synthetic truth)".into(),
        cols: 2,
        panel_size: (760, 460),
        charts,
    })
}

/// Where each analysis method fails (`docs/analysis_failure_map.csv`):
/// error over tolerance against each stress axis, one panel per axis.
pub(crate) fn analysis_failures(csv: &Csv) -> anyhow::Result<Panels> {
    let method = csv.text("method")?;
    let axis = csv.text("axis")?;
    let value = csv.number("value")?;
    let error = csv.number("error")?;
    let tol = csv.number("tolerance")?;
    let mut axes: Vec<String> = axis.clone();
    axes.sort();
    axes.dedup();
    if axes.is_empty() {
        bail!("{}: no rows", csv.path);
    }
    let charts = axes
        .iter()
        .map(|a| {
            let mut methods: Vec<&String> = (0..method.len())
                .filter(|&i| &axis[i] == a)
                .map(|i| &method[i])
                .collect();
            methods.sort();
            methods.dedup();
            let mut c = XyChart::new(
                a.replace('_', " "),
                Axis::linear(a.replace('_', " ")),
                Axis::log("error / tolerance (0 drawn at 1e-3)"),
            );
            for (k, m) in methods.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = (0..method.len())
                    .filter(|&i| &axis[i] == a && &method[i] == *m && tol[i] > 0.0)
                    .filter(|&i| value[i].is_finite() && error[i].is_finite())
                    .map(|i| (value[i], (error[i] / tol[i]).max(1e-3)))
                    .collect();
                pts.sort_by(|p, q| p.0.total_cmp(&q.0));
                let marker = [
                    Marker::Circle,
                    Marker::Square,
                    Marker::Triangle,
                    Marker::Cross,
                ][k % 4];
                c.series.push(
                    Series::line(m.as_str(), pts)
                        .marker(marker)
                        .colour(palette(k)),
                );
            }
            c.rules
                .push(Rule::horizontal(1.0, "tolerance", Rgb(214, 39, 40)));
            c
        })
        .collect();
    Ok(Panels {
        title: "failure map: where each method's error passes its tolerance".into(),
        cols: 2,
        panel_size: (760, 480),
        charts,
    })
}

/// The model hierarchy: each level's wall time per pass against its error
/// relative to the level above, one panel per measure. The CSV has a
/// `level` column (names, finest first), `wall_s_per_pass`, and one column
/// per error ending in `_error` (for example `count_error`,
/// `wavelength_error`, `amplitude_error`, `drift_error`; relative, empty
/// for the finest level, which has nothing above it). Each panel joins the
/// levels in file order, labelled by name.
pub(crate) fn model_hierarchy(csv: &Csv) -> anyhow::Result<Panels> {
    let level = csv.text("level")?;
    let wall = csv.number("wall_s_per_pass")?;
    let measures: Vec<String> = csv
        .header
        .iter()
        .filter(|h| h.ends_with("_error"))
        .cloned()
        .collect();
    if measures.is_empty() {
        bail!(
            "{}: no error column (a column whose name ends in _error)",
            csv.path
        );
    }
    let charts = measures
        .iter()
        .map(|m| -> anyhow::Result<XyChart> {
            let err = csv.number(m)?;
            let points: Vec<LabelledPoint> = (0..level.len())
                .filter(|&i| wall[i] > 0.0 && err[i].is_finite())
                .map(|i| LabelledPoint {
                    group: "levels, finest first".into(),
                    label: level[i].clone(),
                    x: wall[i],
                    y: err[i].abs(),
                    marker: Marker::Circle,
                })
                .collect();
            // A linear error axis from zero: with a handful of levels a
            // log axis stretches a 0.279-0.282 spread over the whole panel.
            let top = points.iter().map(|p| p.y).fold(0.05_f64, f64::max) * 1.15;
            let mut c = speed_against_accuracy(
                &m.trim_end_matches("_error").replace('_', " "),
                Axis::log("wall time per pass (s)"),
                Axis::linear("|relative error| against the level above").range(0.0, top),
                &points,
            );
            c.legend = false;
            // The reference levels (no level above them) as vertical rules
            // at their cost, so the speed-up of each step down is visible.
            for i in (0..level.len()).filter(|&i| wall[i] > 0.0 && !err[i].is_finite()) {
                c.rules.push(Rule::vertical(
                    wall[i],
                    format!("{} (reference)", level[i]),
                    Rgb(90, 90, 90),
                ));
                c.legend = true;
            }
            Ok(c)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(Panels {
        title: "model hierarchy: speed against accuracy".into(),
        cols: 2,
        panel_size: (760, 460),
        charts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_hierarchy_takes_every_error_column_and_skips_the_finest_level() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("h.csv");
        std::fs::write(
            &p,
            "level,wall_s_per_pass,count_error,drift_error\n\
             full DEM,120,,\n\
             active zone,30,0.01,0.02\n\
             coarse grains,4,0.05,0.1\n\
             reduced,0.01,0.2,0.3\n",
        )
        .expect("write");
        let panels = model_hierarchy(&Csv::read(&p).expect("reads")).expect("chart");
        assert_eq!(panels.charts.len(), 2);
        let s = &panels.charts[0].series[0];
        assert_eq!(s.points.len(), 3, "the finest level has no error");
        assert_eq!(s.labels, vec!["active zone", "coarse grains", "reduced"]);
        assert_eq!(panels.charts[1].title, "drift");
        std::fs::write(&p, "level,wall_s_per_pass\nfull,1\n").expect("write");
        let e = model_hierarchy(&Csv::read(&p).expect("reads")).expect_err("no errors");
        assert!(format!("{e:#}").contains("_error"), "{e:#}");
    }

    #[test]
    fn csv_fields_keep_quoted_commas_and_quotes() {
        assert_eq!(
            split_csv(r#""real FFT, planned",1.5,"say ""hi""",,x"#),
            vec!["real FFT, planned", "1.5", r#"say "hi""#, "", "x"]
        );
    }

    #[test]
    fn a_bad_number_names_file_line_and_column() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("t.csv");
        std::fs::write(&p, "dt_over_tc,gas_stable\n0.1,1\nzero,1\n").expect("write");
        let csv = Csv::read(&p).expect("reads");
        let e = csv.number("dt_over_tc").expect_err("bad");
        let msg = format!("{e:#}");
        assert!(
            msg.contains("line 3") && msg.contains("dt_over_tc"),
            "{msg}"
        );
        std::fs::write(&p, "dt_over_tc,gas_stable\n0.1,1\n").expect("write");
        let csv = Csv::read(&p).expect("reads");
        let e = dem_timestep(&csv).expect_err("missing columns");
        assert!(format!("{e:#}").contains("bed_stable"), "{e:#}");
    }
}
