//! `washboard plot`: one figure of a session (or of several, or of a bench
//! CSV) as PNG or SVG. The glue between sessions and `washboard-plot`:
//! reads the tables, runs the analysis where a figure needs it, and hands
//! plain slices to the plot crate.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use washboard_analysis::{AnalysisParams, CoarseningKind, SessionAnalysis};
use washboard_plot::figures::{self, CountChange, Onset, RotationPoint, SweepPoint, WheelPath};
use washboard_plot::spacetime::{Row, SpaceTime};
use washboard_plot::{AnyFigure, Format};
use washboard_session::Session;

use super::analyze::{self, SessionSummary};
use super::bench_charts::{self, Csv};

/// Draw one figure as PNG or SVG (chosen by the output's extension).
///
/// Figures of one session:
///   fig2        bed profile and wheel trajectory over one rotation
///               (--rotation, default the last), heights in mm, airborne
///               stretches shaded; the wheel is drawn when the session has
///               a wheel track
///   fig3        space-time diagram of the bed height (rotation against
///               position, viridis, colour bar)
///   fig3-wheel  the same for the wheel's height (needs a wheel track)
///   fig4a       number of ripples and amplitude against rotation, merges
///               and onset marked (needs a detected pattern)
///   fig4b       drift per rotation against the number of ripples
///   fig5        DEM grains drawn to scale, coloured by size, by local
///               packing fraction (radical Voronoi cell; open surface cells
///               in pink) and by displacement since the snapshot before
///               (--pass picks the snapshot, default the last; needs grain
///               snapshots: DEM sessions only)
///
/// Figures across sessions (give two or more):
///   bifurcation saturated amplitude against speed, with the fitted v_c
///   collapse    wavelength/(v^2/g) against the Froude number
///
/// Bench charts (the input is a CSV, see docs/):
///   --bench dem-timestep       docs/dem_timestep.csv
///   --bench analysis-speed     docs/analysis_bench.csv
///   --bench analysis-failures  docs/analysis_failure_map.csv
///   --bench model-hierarchy    a CSV with columns level, wall_s_per_pass
///                              and any number of *_error columns (error
///                              against the level above; empty for the
///                              finest level)
///
/// Examples:
///   washboard plot demo-session --figure fig2 --rotation 30 -o fig2.png
///   washboard plot run-a run-b run-c run-d --figure bifurcation -o bif.svg
///   washboard plot --bench dem-timestep docs/dem_timestep.csv -o docs/dem_timestep.png
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Session directories (or, with --bench, the CSV file).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Which figure (see above).
    #[arg(
        long,
        value_enum,
        required_unless_present = "bench",
        conflicts_with = "bench"
    )]
    figure: Option<FigureName>,
    /// Draw a bench chart from a CSV instead of a session figure.
    #[arg(long, value_enum)]
    bench: Option<BenchName>,
    /// Output file, .png or .svg [default: FIGURE.png in the current
    /// directory].
    #[arg(short, long)]
    output: Option<PathBuf>,
    #[command(flatten)]
    options: FigureOptions,
}

/// Options that pick what a figure shows.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct FigureOptions {
    /// fig2: the rotation drawn [default: the last].
    #[arg(long)]
    pub rotation: Option<u32>,
    /// fig5: the pass whose structure is drawn, as the index of a grain
    /// snapshot (its displacement is from the snapshot before)
    /// [default: the last].
    #[arg(long)]
    pub pass: Option<usize>,
    /// fig2 and fig5: the stretch of track drawn, START:END in metres
    /// [default: all of it].
    #[arg(long, value_parser = parse_window)]
    pub window: Option<(f64, f64)>,
    /// 2D bed density for the Froude number (3D density times wheel
    /// width, kg/m^2), when the session does not state one (as for
    /// analyze; `--bed-density-kg-per-m`, its old name, is still accepted).
    #[arg(long, default_value_t = analyze::DEFAULT_BED_DENSITY_KG_M2, alias = "bed-density-kg-per-m")]
    pub bed_density_kg_m2: f64,
}

fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s
        .split_once(':')
        .ok_or_else(|| format!("{s:?} is not START:END (metres)"))?;
    let a: f64 = a
        .trim()
        .parse()
        .map_err(|_| format!("{a:?} is not a number"))?;
    let b: f64 = b
        .trim()
        .parse()
        .map_err(|_| format!("{b:?} is not a number"))?;
    if !(a.is_finite() && b.is_finite()) || b <= a {
        return Err(format!("the window {s} is empty (END must exceed START)"));
    }
    Ok((a, b))
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FigureName {
    Fig2,
    Fig3,
    #[value(name = "fig3-wheel")]
    Fig3Wheel,
    Fig4a,
    Fig4b,
    Fig5,
    Bifurcation,
    Collapse,
}

impl FigureName {
    pub fn name(self) -> &'static str {
        match self {
            FigureName::Fig2 => "fig2",
            FigureName::Fig3 => "fig3",
            FigureName::Fig3Wheel => "fig3-wheel",
            FigureName::Fig4a => "fig4a",
            FigureName::Fig4b => "fig4b",
            FigureName::Fig5 => "fig5",
            FigureName::Bifurcation => "bifurcation",
            FigureName::Collapse => "collapse",
        }
    }

    /// The figures of a single session, in report order.
    pub const PER_SESSION: [FigureName; 6] = [
        FigureName::Fig2,
        FigureName::Fig3,
        FigureName::Fig3Wheel,
        FigureName::Fig4a,
        FigureName::Fig4b,
        FigureName::Fig5,
    ];
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchName {
    DemTimestep,
    AnalysisSpeed,
    AnalysisFailures,
    ModelHierarchy,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (figure, default_name) = match (args.bench, args.figure) {
        (Some(bench), _) => {
            let [csv] = args.inputs.as_slice() else {
                bail!("--bench takes one CSV file, got {}", args.inputs.len());
            };
            let csv = Csv::read(csv)?;
            let fig = match bench {
                BenchName::DemTimestep => AnyFigure::Chart(bench_charts::dem_timestep(&csv)?),
                BenchName::AnalysisSpeed => AnyFigure::Panels(bench_charts::analysis_speed(&csv)?),
                BenchName::AnalysisFailures => {
                    AnyFigure::Panels(bench_charts::analysis_failures(&csv)?)
                }
                BenchName::ModelHierarchy => {
                    AnyFigure::Panels(bench_charts::model_hierarchy(&csv)?)
                }
            };
            (fig, "bench")
        }
        (None, Some(name @ (FigureName::Bifurcation | FigureName::Collapse))) => {
            let sessions = open_all(&args.inputs)?;
            let analysed: Vec<Analysed> = sessions.iter().map(Analysed::of).collect();
            (sweep_figure(&analysed, name, &args.options)?, name.name())
        }
        (None, Some(name)) => {
            let [dir] = args.inputs.as_slice() else {
                bail!(
                    "{} is a figure of one session, got {} (bifurcation and collapse take several)",
                    name.name(),
                    args.inputs.len()
                );
            };
            let session = open(dir)?;
            let analysed = Analysed::of(&session);
            (
                session_figure(&session, &analysed, name, &args.options)?,
                name.name(),
            )
        }
        (None, None) => bail!("give --figure NAME or --bench NAME"),
    };
    let out = args
        .output
        .unwrap_or_else(|| PathBuf::from(format!("{default_name}.png")));
    write_figure(&figure, &out)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

pub(crate) fn open(dir: &Path) -> anyhow::Result<Session> {
    Session::open(dir).with_context(|| format!("reading session {}", dir.display()))
}

pub(crate) fn open_all(dirs: &[PathBuf]) -> anyhow::Result<Vec<Session>> {
    dirs.iter().map(|d| open(d)).collect()
}

/// Renders a figure to a file; the format is the file's extension.
pub(crate) fn write_figure(figure: &AnyFigure, out: &Path) -> anyhow::Result<()> {
    let format = Format::from_extension(out)
        .with_context(|| format!("{}: the output must end in .png or .svg", out.display()))?;
    let rendered = washboard_plot::render(figure, format)
        .with_context(|| format!("drawing {}", out.display()))?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    std::fs::write(out, &rendered.bytes).with_context(|| format!("writing {}", out.display()))
}

/// A session's analysis, computed once for all its figures (nothing is
/// written into the session).
pub(crate) struct Analysed {
    pub(crate) summary: SessionSummary,
    pub(crate) analysis: SessionAnalysis,
    pub(crate) label: String,
}

impl Analysed {
    pub(crate) fn of(session: &Session) -> Analysed {
        let (summary, analysis) = analyze::compute(session, &AnalysisParams::default(), 0.25);
        let label = session.dir.file_name().map_or_else(
            || session.meta.id.clone(),
            |n| n.to_string_lossy().into_owned(),
        );
        Analysed {
            summary,
            analysis,
            label,
        }
    }
}

/// One figure of one session, or an error naming what it lacks.
pub(crate) fn session_figure(
    session: &Session,
    analysed: &Analysed,
    name: FigureName,
    opts: &FigureOptions,
) -> anyhow::Result<AnyFigure> {
    let label = &analysed.label;
    let c = session.meta.run.circumference_m;
    match name {
        FigureName::Fig2 => {
            let rot = match opts.rotation {
                Some(n) => session
                    .rotations
                    .iter()
                    .find(|r| r.rotation == n)
                    .with_context(|| {
                        format!(
                            "session {label} has no rotation {n} (it has {})",
                            rotation_span(session)
                        )
                    })?,
                None => session
                    .rotations
                    .last()
                    .with_context(|| format!("session {label} has no rotations"))?,
            };
            let wheel = (!rot.wheel.is_empty()).then(|| WheelPath {
                x_m: &rot.wheel.x_m,
                z_m: &rot.wheel.z_m,
                in_contact: &rot.wheel.in_contact,
                valid: &rot.wheel.valid,
            });
            let title = format!(
                "{label}: bed and wheel, rotation {}{}",
                rot.rotation,
                if wheel.is_none() {
                    " (no wheel track)"
                } else {
                    ""
                }
            );
            let mut chart =
                figures::profile_and_wheel(&title, &rot.profile.x_m, &rot.profile.height_m, wheel)?;
            if let Some((a, b)) = opts.window {
                chart.x.range = Some((a, b));
                // Only what is in the window sets the height range.
                for s in &mut chart.series {
                    for p in &mut s.points {
                        if p.0 < a || p.0 > b {
                            *p = (f64::NAN, f64::NAN);
                        }
                    }
                }
            }
            Ok(AnyFigure::Chart(chart))
        }
        FigureName::Fig3 => {
            let rows = session
                .rotations
                .iter()
                .map(|r| Row {
                    rotation: r.rotation,
                    x_m: r.profile.x_m.clone(),
                    value_m: r.profile.height_m.clone(),
                })
                .collect();
            Ok(AnyFigure::SpaceTime(SpaceTime::new(
                format!("{label}: bed height, space-time"),
                "bed height about the rotation mean (mm)",
                c,
                rows,
            )?))
        }
        FigureName::Fig3Wheel => {
            if session.rotations.iter().all(|r| r.wheel.is_empty()) {
                bail!(
                    "session {label} has no wheel track (wheel.parquet has no samples): \
                     fig3-wheel needs the wheel's height; fig3 draws the bed instead"
                );
            }
            let rows = session
                .rotations
                .iter()
                .filter(|r| !r.wheel.is_empty())
                .map(|r| {
                    // Samples at a sensor rail are not heights.
                    let (x_m, value_m) = (0..r.wheel.len())
                        .filter(|&i| r.wheel.is_valid(i))
                        .map(|i| (r.wheel.x_m[i], r.wheel.z_m[i]))
                        .unzip();
                    Row {
                        rotation: r.rotation,
                        x_m,
                        value_m,
                    }
                })
                .collect();
            Ok(AnyFigure::SpaceTime(SpaceTime::new(
                format!("{label}: wheel height, space-time"),
                "wheel height about the rotation mean (mm)",
                c,
                rows,
            )?))
        }
        FigureName::Fig4a => {
            let a = &analysed.analysis;
            let points: Vec<RotationPoint> = a
                .rotations
                .iter()
                .map(|r| RotationPoint {
                    rotation: r.rotation,
                    ripple_count: r
                        .metrics
                        .pattern
                        .then_some(r.metrics.ripple_count)
                        .flatten(),
                    amplitude_m: r.metrics.pattern.then_some(r.metrics.amplitude_m).flatten(),
                })
                .collect();
            let merges: Vec<CountChange> = a
                .coarsening
                .iter()
                .filter(|e| e.kind == CoarseningKind::Merge)
                .map(|e| CountChange {
                    rotation: e.rotation,
                    count_before: e.count_before,
                    count_after: e.count_after,
                })
                .collect();
            Ok(AnyFigure::Chart(figures::ripple_evolution(
                &format!("{label}: ripples against rotation"),
                &points,
                &merges,
                a.onset.as_ref().map(|o| o.rotation),
            )?))
        }
        FigureName::Fig4b => {
            let points: Vec<(u32, f64)> = analysed
                .analysis
                .rotations
                .iter()
                .filter(|r| r.metrics.pattern)
                .filter_map(|r| Some((r.metrics.ripple_count?, r.drift_m_per_rotation?)))
                .collect();
            Ok(AnyFigure::Chart(figures::drift_against_count(
                &format!("{label}: drift against number of ripples"),
                &points,
            )?))
        }
        FigureName::Fig5 => super::structure_fig::fig5(session, label, opts),
        FigureName::Bifurcation | FigureName::Collapse => {
            bail!("{} is drawn across sessions: give two or more", name.name())
        }
    }
}

fn rotation_span(session: &Session) -> String {
    match (session.rotations.first(), session.rotations.last()) {
        (Some(a), Some(b)) => format!(
            "{} rotations, {} to {}",
            session.rotations.len(),
            a.rotation,
            b.rotation
        ),
        _ => "none".into(),
    }
}

/// The figures across sessions.
pub(crate) fn sweep_figure(
    analysed: &[Analysed],
    name: FigureName,
    opts: &FigureOptions,
) -> anyhow::Result<AnyFigure> {
    if analysed.len() < 2 {
        bail!(
            "{} needs two or more sessions, got {}",
            name.name(),
            analysed.len()
        );
    }
    let summaries: Vec<SessionSummary> = analysed.iter().map(|a| a.summary.clone()).collect();
    let (rows, fit) = analyze::sweep_rows(&summaries, opts.bed_density_kg_m2);
    let points: Vec<SweepPoint> = rows
        .iter()
        .zip(analysed)
        .filter_map(|(r, a)| {
            Some(SweepPoint {
                label: a.label.clone(),
                speed_m_s: r.speed_m_s?,
                saturated_amplitude_m: r.saturated_amplitude_m,
                froude: r.froude,
                scaled_wavelength: r.scaled_wavelength,
            })
        })
        .collect();
    if points.is_empty() {
        bail!(
            "no session states its speed (rotations.parquet speed_m_s and [run] speed_m_s are empty)"
        );
    }
    let chart = match name {
        FigureName::Collapse => figures::scaling_collapse("scaling collapse", &points)?,
        _ => figures::bifurcation(
            "bifurcation: saturated amplitude against speed",
            &points,
            fit.map(|f| Onset {
                v_c_m_s: f.v_c_m_s,
                uncertainty_m_s: f.uncertainty_m_s,
                slope_m2_per_m_s: f.slope_m2_per_m_s,
                baseline_m2: f.baseline_m2,
            }),
        )?,
    };
    Ok(AnyFigure::Chart(chart))
}
