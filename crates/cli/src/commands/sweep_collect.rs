//! `washboard sweep collect DIR`: every run of a sweep as one row (its
//! parameters, its status, the saturated state of its session), written
//! as Parquet and CSV, and the cross-session analysis: the bifurcation
//! diagram (saturated amplitude against speed), v_c fitted for each group
//! of runs that differ only in speed and seed, and the scaling variables
//! (Froude number, wavelength over v^2/g).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;
use washboard_analysis::{AnalysisParams, fit_critical_speed};
use washboard_session::tables::{ColumnData, write_columns};

use washboard_plot::AnyFigure;
use washboard_plot::figures::{self, Onset, SweepPoint};

use super::analyze::{DEFAULT_BED_DENSITY_KG_M2, SessionSummary, analyze_dir, write_json};
use super::plot::write_figure;
use super::sweep::{RUNS_DIR, RunFile, RunState, SweepIndex, collected_state};

/// Gather a sweep's finished sessions into one table and analyse them.
///
/// Writes DIR/sweep.parquet and DIR/sweep.csv (one row per run: `run`,
/// `status`, one column per swept parameter, `rotations`, `speed_m_s`,
/// `wheel_mass_kg`, `saturated_amplitude_m`, `saturated_wavelength_m`,
/// `ripple_count`, `froude`, `scaled_wavelength`; empty where a run is
/// not complete) and DIR/sweep.json (v_c with its uncertainty for each
/// group of runs that differ only in speed and seed). Each complete
/// session also gets its own analysis (SESSION/analysis/).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep directory (made by `washboard sweep` or `--emit slurm`).
    dir: PathBuf,
    /// Fraction of the last rotations averaged as the saturated state.
    #[arg(long, default_value_t = 0.25)]
    saturated_fraction: f64,
}

/// Parameters that set the bed speed: a v_c group varies them.
const SPEED_KEYS: &[&str] = &[
    "table.rotation_hz",
    "table.track_radius_m",
    "dem.wheel_speed_m_s",
];
/// Seeds: replicates within a group.
const SEED_KEYS: &[&str] = &["reduced.seed", "dem.seed", "emulator.seed"];

/// One run as collected.
#[derive(Debug)]
struct Row {
    run: String,
    status: &'static str,
    session: PathBuf,
    parameters: toml::Table,
    summary: Option<SessionSummary>,
    froude: Option<f64>,
    scaled_wavelength: Option<f64>,
}

#[derive(Debug, Serialize)]
struct Group {
    /// The parameters the group's runs share (other than speed and seed).
    parameters: BTreeMap<String, toml::Value>,
    /// Complete runs with a speed in the group.
    points: usize,
    critical_speed_m_s: Option<f64>,
    critical_speed_uncertainty_m_s: Option<f64>,
    /// The bifurcation figure of the group, when drawn.
    #[serde(skip_serializing_if = "Option::is_none")]
    figure: Option<PathBuf>,
    /// Which runs (indices in the table) belong to the group.
    #[serde(skip)]
    members: Vec<usize>,
    #[serde(skip)]
    fit: Option<washboard_analysis::CriticalSpeed>,
}

#[derive(Debug, Serialize)]
struct Collected {
    runs: usize,
    complete: usize,
    keys: Vec<String>,
    groups: Vec<Group>,
    /// The scaling-collapse figure, when drawn.
    #[serde(skip_serializing_if = "Option::is_none")]
    collapse_figure: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.saturated_fraction > 0.0 && args.saturated_fraction <= 1.0) {
        anyhow::bail!(
            "--saturated-fraction {} must be in (0, 1]",
            args.saturated_fraction
        );
    }
    let index = SweepIndex::load(&args.dir)?;
    let params = AnalysisParams::default();
    let mut rows = Vec::with_capacity(index.runs.len());
    for name in &index.runs {
        let run_dir = args.dir.join(RUNS_DIR).join(name);
        let file = RunFile::load(&run_dir)?;
        let session_dir = run_dir.join("session");
        let st = collected_state(&run_dir, &file.run);
        let status = match &st {
            RunState::Complete => "complete",
            RunState::BlownUp => "failed",
            RunState::Fresh if run_dir.join("log.txt").exists() => "failed",
            RunState::Fresh => "not run",
            RunState::Partial(_) | RunState::Resumable | RunState::Extendable { .. } => {
                "incomplete"
            }
            RunState::Live => "running",
        };
        let mut row = Row {
            run: name.clone(),
            status,
            session: session_dir.clone(),
            parameters: file.parameters,
            summary: None,
            froude: None,
            scaled_wavelength: None,
        };
        if st == RunState::Complete {
            let (_, summary) = analyze_dir(&session_dir, &params, args.saturated_fraction)?;
            row.froude = summary.froude(DEFAULT_BED_DENSITY_KG_M2);
            row.scaled_wavelength = summary.scaled_wavelength();
            row.summary = Some(summary);
        }
        rows.push(row);
    }

    let points: Vec<_> = rows
        .iter()
        .map(|r| {
            let point = r
                .summary
                .as_ref()
                .map(|s| (s.speed_m_s, s.saturated_amplitude_m));
            (&r.parameters, point)
        })
        .collect();
    let groups = fit_groups(&points);
    let columns = table_columns(&index.keys, &rows);
    let parquet = args.dir.join("sweep.parquet");
    write_columns(
        &parquet,
        columns
            .iter()
            .map(|(n, c)| (n.as_str(), c.clone()))
            .collect(),
    )?;
    let csv = args.dir.join("sweep.csv");
    std::fs::write(&csv, csv_text(&columns))
        .with_context(|| format!("writing {}", csv.display()))?;
    let complete = rows.iter().filter(|r| r.status == "complete").count();
    let mut collected = Collected {
        runs: rows.len(),
        complete,
        keys: index.keys.clone(),
        groups,
        collapse_figure: None,
    };
    print_table(&rows, &collected);
    println!("wrote {} and {}", parquet.display(), csv.display());
    collected.collapse_figure = draw_figures(&args.dir, &rows, &mut collected.groups);
    let json = args.dir.join("sweep.json");
    write_json(&json, &collected)?;
    println!("wrote {}", json.display());
    if complete < rows.len() {
        eprintln!(
            "note: {} of {} runs are not complete (status column); run the sweep again to finish them",
            rows.len() - complete,
            rows.len()
        );
    }
    Ok(())
}

/// A complete run's speed and saturated amplitude, either undefined
/// when the session could not tell.
type SpeedAmplitude = (Option<f64>, Option<f64>);

/// v_c for each group of complete runs (`Some((speed, saturated
/// amplitude))`, either possibly undefined) that share every parameter
/// but speed and seed.
fn fit_groups(runs: &[(&toml::Table, Option<SpeedAmplitude>)]) -> Vec<Group> {
    type Shared = BTreeMap<String, toml::Value>;
    /// Speed and amplitude points, and the runs they come from.
    type Members = (Vec<(f64, f64)>, Vec<usize>);
    let mut groups: BTreeMap<String, (Shared, Members)> = BTreeMap::new();
    for (i, (parameters, point)) in runs.iter().enumerate() {
        let Some((speed, amplitude)) = point else {
            continue;
        };
        let shared: BTreeMap<String, toml::Value> = parameters
            .iter()
            .filter(|(k, _)| !SPEED_KEYS.contains(&k.as_str()) && !SEED_KEYS.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let label = format!("{shared:?}");
        let entry = groups
            .entry(label)
            .or_insert_with(|| (shared, (Vec::new(), Vec::new())));
        if let (Some(v), Some(a)) = (speed, amplitude) {
            entry.1.0.push((*v, *a));
            entry.1.1.push(i);
        }
    }
    groups
        .into_values()
        .map(|(parameters, (points, members))| {
            let fit = fit_critical_speed(&points);
            Group {
                parameters,
                points: points.len(),
                critical_speed_m_s: fit.map(|f| f.v_c_m_s),
                critical_speed_uncertainty_m_s: fit.map(|f| f.uncertainty_m_s),
                figure: None,
                members,
                fit,
            }
        })
        .collect()
}

/// The figures, into the sweep directory: a bifurcation diagram per v_c
/// group (`bifurcation.png`, or `bifurcation-N.png` with several groups)
/// and one scaling collapse over every complete run (`collapse.png`).
/// A figure without data is said and skipped, not an error: the tables
/// are the result, the figures a view of them. Returns the collapse's path.
fn draw_figures(dir: &Path, rows: &[Row], groups: &mut [Group]) -> Option<PathBuf> {
    let point = |r: &Row| -> Option<SweepPoint> {
        let s = r.summary.as_ref()?;
        Some(SweepPoint {
            label: r.run.clone(),
            speed_m_s: s.speed_m_s?,
            saturated_amplitude_m: s.saturated_amplitude_m,
            froude: r.froude,
            scaled_wavelength: r.scaled_wavelength,
        })
    };
    let several = groups.len() > 1;
    for (k, g) in groups.iter_mut().enumerate() {
        let points: Vec<SweepPoint> = g.members.iter().filter_map(|&i| point(&rows[i])).collect();
        let label = group_label(&g.parameters);
        let title = if g.parameters.is_empty() {
            "bifurcation: saturated amplitude against speed".to_string()
        } else {
            format!("bifurcation, {label}")
        };
        let onset = g.fit.map(|f| Onset {
            v_c_m_s: f.v_c_m_s,
            uncertainty_m_s: f.uncertainty_m_s,
            slope_m2_per_m_s: f.slope_m2_per_m_s,
            baseline_m2: f.baseline_m2,
        });
        let path = dir.join(if several {
            format!("bifurcation-{}.png", k + 1)
        } else {
            "bifurcation.png".to_string()
        });
        match figures::bifurcation(&title, &points, onset)
            .map_err(anyhow::Error::from)
            .and_then(|c| write_figure(&AnyFigure::Chart(c), &path))
        {
            Ok(()) => {
                println!("wrote {}", path.display());
                g.figure = Some(path);
            }
            Err(e) => println!(
                "bifurcation figure for {label} not drawn: {}",
                super::error_chain(&e)
            ),
        }
    }
    // The collapse is of the ripples: below the onset a wavelength is
    // the noise's. A run counts above its group's fitted v_c, or, where
    // none was fitted, when its last rotation shows a pattern.
    let mut above = vec![false; rows.len()];
    for g in groups.iter() {
        for &i in &g.members {
            let s = rows[i].summary.as_ref();
            above[i] = match (g.fit, s.and_then(|s| s.speed_m_s)) {
                (Some(f), Some(v)) => v > f.v_c_m_s,
                _ => s.and_then(|s| s.pattern) == Some(true),
            };
        }
    }
    let points: Vec<SweepPoint> = rows
        .iter()
        .zip(&above)
        .filter(|(_, a)| **a)
        .filter_map(|(r, _)| point(r))
        .collect();
    let path = dir.join("collapse.png");
    match figures::scaling_collapse(
        "scaling collapse above the onset: wavelength/(v\u{b2}/g) against Fr",
        &points,
    )
    .map_err(anyhow::Error::from)
    .and_then(|c| write_figure(&AnyFigure::Chart(c), &path))
    {
        Ok(()) => {
            println!("wrote {}", path.display());
            Some(path)
        }
        Err(e) => {
            println!("collapse figure not drawn: {}", super::error_chain(&e));
            None
        }
    }
}

fn group_label(parameters: &BTreeMap<String, toml::Value>) -> String {
    if parameters.is_empty() {
        "all runs".to_string()
    } else {
        parameters
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The table, as named columns: run, status, the parameters, the metrics.
fn table_columns(keys: &[String], rows: &[Row]) -> Vec<(String, ColumnData)> {
    let text = |f: &dyn Fn(&Row) -> Option<String>| ColumnData::Text(rows.iter().map(f).collect());
    let float = |f: &dyn Fn(&Row) -> Option<f64>| ColumnData::F64(rows.iter().map(f).collect());
    let mut cols = vec![
        ("run".to_string(), text(&|r| Some(r.run.clone()))),
        ("status".to_string(), text(&|r| Some(r.status.to_string()))),
    ];
    for k in keys {
        let values: Vec<Option<&toml::Value>> = rows.iter().map(|r| r.parameters.get(k)).collect();
        let col = if values
            .iter()
            .flatten()
            .all(|v| v.as_integer().is_some_and(|i| u32::try_from(i).is_ok()))
        {
            ColumnData::U32(
                values
                    .iter()
                    .map(|v| {
                        v.and_then(|v| v.as_integer())
                            .and_then(|i| u32::try_from(i).ok())
                    })
                    .collect(),
            )
        } else if values
            .iter()
            .flatten()
            .all(|v| v.as_float().is_some() || v.as_integer().is_some())
        {
            ColumnData::F64(
                values
                    .iter()
                    .map(|v| v.and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64))))
                    .collect(),
            )
        } else {
            ColumnData::Text(
                values
                    .iter()
                    .map(|v| {
                        v.map(|v| match v {
                            toml::Value::String(s) => s.clone(),
                            other => other.to_string(),
                        })
                    })
                    .collect(),
            )
        };
        cols.push((k.clone(), col));
    }
    let summary = |f: &dyn Fn(&SessionSummary) -> Option<f64>| {
        ColumnData::F64(
            rows.iter()
                .map(|r| r.summary.as_ref().and_then(f))
                .collect(),
        )
    };
    cols.extend([
        (
            "rotations".to_string(),
            ColumnData::U32(
                rows.iter()
                    .map(|r| {
                        r.summary
                            .as_ref()
                            .and_then(|s| u32::try_from(s.rotations).ok())
                    })
                    .collect(),
            ),
        ),
        ("speed_m_s".to_string(), summary(&|s| s.speed_m_s)),
        ("wheel_mass_kg".to_string(), summary(&|s| s.wheel_mass_kg)),
        (
            "saturated_amplitude_m".to_string(),
            summary(&|s| s.saturated_amplitude_m),
        ),
        (
            "saturated_wavelength_m".to_string(),
            summary(&|s| s.saturated_wavelength_m),
        ),
        (
            "ripple_count".to_string(),
            ColumnData::U32(
                rows.iter()
                    .map(|r| r.summary.as_ref().and_then(|s| s.ripple_count))
                    .collect(),
            ),
        ),
        ("froude".to_string(), float(&|r| r.froude)),
        (
            "scaled_wavelength".to_string(),
            float(&|r| r.scaled_wavelength),
        ),
        (
            "session".to_string(),
            text(&|r| Some(r.session.display().to_string())),
        ),
    ]);
    cols
}

/// RFC 4180 CSV: a header, then one line per row; empty for null.
fn csv_text(columns: &[(String, ColumnData)]) -> String {
    let quote = |s: &str| {
        if s.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    let height = columns.first().map_or(0, |(_, c)| match c {
        ColumnData::F64(v) => v.len(),
        ColumnData::U32(v) => v.len(),
        ColumnData::Bool(v) => v.len(),
        ColumnData::Text(v) => v.len(),
    });
    let cell = |c: &ColumnData, i: usize| -> String {
        match c {
            ColumnData::F64(v) => v
                .get(i)
                .copied()
                .flatten()
                .map_or(String::new(), |x| x.to_string()),
            ColumnData::U32(v) => v
                .get(i)
                .copied()
                .flatten()
                .map_or(String::new(), |x| x.to_string()),
            ColumnData::Bool(v) => v
                .get(i)
                .copied()
                .flatten()
                .map_or(String::new(), |x| x.to_string()),
            ColumnData::Text(v) => v
                .get(i)
                .cloned()
                .flatten()
                .map_or(String::new(), |x| quote(&x)),
        }
    };
    let mut out = columns
        .iter()
        .map(|(n, _)| quote(n))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for i in 0..height {
        out.push_str(
            &columns
                .iter()
                .map(|(_, c)| cell(c, i))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}

fn print_table(rows: &[Row], collected: &Collected) {
    let f = |v: Option<f64>, scale: f64| v.map_or("-".into(), |v| format!("{:.3}", v * scale));
    println!(
        "{:<36} {:>10} {:>8} {:>9} {:>10} {:>7} {:>14}",
        "run", "status", "v m/s", "A_sat mm", "lambda mm", "Fr", "lambda/(v^2/g)"
    );
    for r in rows {
        let s = r.summary.as_ref();
        println!(
            "{:<36} {:>10} {:>8} {:>9} {:>10} {:>7} {:>14}",
            r.run,
            r.status,
            f(s.and_then(|s| s.speed_m_s), 1.0),
            f(s.and_then(|s| s.saturated_amplitude_m), 1e3),
            f(s.and_then(|s| s.saturated_wavelength_m), 1e3),
            f(r.froude, 1.0),
            f(r.scaled_wavelength, 1.0)
        );
    }
    println!("{} of {} runs complete", collected.complete, collected.runs);
    for g in &collected.groups {
        let label = group_label(&g.parameters);
        match (g.critical_speed_m_s, g.critical_speed_uncertainty_m_s) {
            (Some(v), Some(u)) => {
                println!("v_c = {v:.3} +- {u:.3} m/s ({label}, {} runs)", g.points)
            }
            _ => println!(
                "v_c: not determined for {label} ({} runs with a speed; needs runs on both sides of the onset)",
                g.points
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn csv_quotes_what_needs_it_and_leaves_nulls_empty() {
        let cols = vec![
            (
                "run".to_string(),
                ColumnData::Text(vec![Some("a,b".into()), Some("say \"x\"".into())]),
            ),
            ("v".to_string(), ColumnData::F64(vec![Some(0.25), None])),
            ("n".to_string(), ColumnData::U32(vec![None, Some(7)])),
        ];
        assert_eq!(
            csv_text(&cols),
            "run,v,n\n\"a,b\",0.25,\n\"say \"\"x\"\"\",,7\n"
        );
    }

    #[test]
    fn groups_split_on_everything_but_speed_and_seed() {
        // Two wheel masses with onsets at 1.3 and 1.7 m/s, two seeds each,
        // speeds set by the rotation rate; one run incomplete.
        let mut tables = Vec::new();
        let mut points = Vec::new();
        for (mass, vc) in [(0.3, 1.3), (0.6, 1.7)] {
            for seed in [1, 2] {
                for i in 0..10 {
                    let rot = 0.2 + 0.05 * i as f64;
                    let v = rot * 2.0 * std::f64::consts::PI * 0.48;
                    let amp = (1e-5 * (v - vc).max(0.0) + 1e-10 * seed as f64).sqrt();
                    let t: toml::Table = [
                        ("table.rotation_hz".to_string(), toml::Value::Float(rot)),
                        ("wheel.mass_kg".to_string(), toml::Value::Float(mass)),
                        ("reduced.seed".to_string(), toml::Value::Integer(seed)),
                    ]
                    .into_iter()
                    .collect();
                    tables.push(t);
                    points.push(Some((Some(v), Some(amp))));
                }
            }
        }
        points[3] = None;
        let runs: Vec<_> = tables.iter().zip(points).collect();
        let groups = fit_groups(&runs);
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[0].points, 19);
        assert_eq!(groups[1].points, 20);
        for (g, (mass, vc)) in groups.iter().zip([(0.3, 1.3), (0.6, 1.7)]) {
            assert_eq!(g.parameters.len(), 1);
            assert_eq!(g.parameters["wheel.mass_kg"].as_float(), Some(mass));
            let fitted = g.critical_speed_m_s.unwrap();
            assert!((fitted - vc).abs() < 0.02, "{fitted} vs {vc}");
        }
    }
}
