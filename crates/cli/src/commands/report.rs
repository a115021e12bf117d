//! `washboard report`: every figure that applies to each session, the
//! summary tables, and one HTML page that needs nothing but the files
//! beside it.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use washboard_session::Session;
use washboard_session::summary::Summary;

use super::plot::{
    Analysed, FigureName, FigureOptions, open_all, session_figure, sweep_figure, write_figure,
};

/// Write a report: every figure that applies to each session, the
/// summary tables (inspect and analyze facts) and DIR/index.html.
///
/// With one session the page is one column; with two it puts them
/// side by side, figure by figure (a lab run beside a DEM run at the same
/// Froude number, say); with more, one section each. With two or more sessions
/// it adds the bifurcation diagram and the scaling collapse. A figure
/// that does not apply to a session (fig5 on a lab run, fig3-wheel on an
/// import without a wheel track) is listed with the reason. The page
/// loads no scripts, styles or fonts from anywhere: open DIR/index.html
/// in any browser. Figures are PNG (or SVG with --svg) in
/// DIR/SESSION_NAME/.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment)]
pub struct Args {
    /// Session directories.
    #[arg(required = true)]
    sessions: Vec<PathBuf>,
    /// Output directory (created; files in it are replaced).
    #[arg(short, long)]
    output: PathBuf,
    /// Draw SVG figures instead of PNG.
    #[arg(long)]
    svg: bool,
    /// Live view: redraw the report whenever a session has new rotations,
    /// checking every SECONDS (default 2), until no session is still
    /// recording (or Ctrl-C). While sessions record, the page reloads
    /// itself at the same interval, so a browser left open on
    /// DIR/index.html shows the space-time diagram and the ripple count
    /// grow during the run.
    #[arg(long, value_name = "SECONDS", num_args = 0..=1, default_missing_value = "2")]
    watch: Option<f64>,
    #[command(flatten)]
    options: FigureOptions,
}

/// One figure slot of a session: the file drawn, or why it does not apply.
struct Slot {
    figure: FigureName,
    result: Result<String, String>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let Some(interval_s) = args.watch else {
        return write_report(&args, None);
    };
    if !(interval_s.is_finite() && interval_s > 0.0) {
        anyhow::bail!("--watch {interval_s} must be a positive number of seconds");
    }
    let stop = super::stop_on_ctrl_c()?;
    // What was last drawn: the rotation counts, and whether it was a live
    // page (one that reloads itself, to be redrawn once recording ends).
    let mut drawn: Option<(Vec<usize>, bool)> = None;
    loop {
        let recording = args.sessions.iter().any(|d| {
            washboard_session::read_meta(d)
                .is_ok_and(|m| m.status == washboard_session::Status::Recording)
        });
        let counts: Vec<usize> = args
            .sessions
            .iter()
            .map(|d| Session::count_rotations(d).unwrap_or(0))
            .collect();
        // A session with no rotation yet has nothing to draw.
        let stale = drawn
            .as_ref()
            .is_none_or(|(n, live)| *n != counts || (*live && !recording));
        if stale && counts.iter().all(|&n| n > 0) {
            write_report(&args, recording.then_some(interval_s))?;
            eprintln!(
                "redrawn: {} rotations{}",
                counts
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join(", "),
                if recording { ", still recording" } else { "" }
            );
            drawn = Some((counts, recording));
        }
        if !recording || stop.load(std::sync::atomic::Ordering::SeqCst) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_secs_f64(interval_s));
    }
    if drawn.is_none() {
        // Nothing was drawable: draw once for the errors that say why.
        write_report(&args, None)?;
    }
    Ok(())
}

/// Draws every figure and the page once; `refresh_s` makes the page
/// reload itself (a live view).
fn write_report(args: &Args, refresh_s: Option<f64>) -> anyhow::Result<()> {
    let sessions = open_all(&args.sessions)?;
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("creating {}", args.output.display()))?;
    let ext = if args.svg { "svg" } else { "png" };
    let analysed: Vec<Analysed> = sessions.iter().map(Analysed::of).collect();
    let dirs = unique_names(&analysed);
    let sweep_figures: &[FigureName] = if sessions.len() > 1 {
        &[FigureName::Bifurcation, FigureName::Collapse]
    } else {
        &[]
    };
    let total = sessions.len() * FigureName::PER_SESSION.len() + sweep_figures.len();
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} figures  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut slots: Vec<Vec<Slot>> = Vec::new();
    for ((session, a), dir) in sessions.iter().zip(&analysed).zip(&dirs) {
        let mut mine = Vec::new();
        for &figure in &FigureName::PER_SESSION {
            bar.set_message(format!("{dir}/{}", figure.name()));
            let rel = format!("{dir}/{}.{ext}", figure.name());
            let result = session_figure(session, a, figure, &args.options)
                .and_then(|f| write_figure(&f, &args.output.join(&rel)))
                .map(|()| rel)
                .map_err(|e| super::error_chain(&e));
            mine.push(Slot { figure, result });
            bar.inc(1);
        }
        slots.push(mine);
    }
    let mut across = Vec::new();
    for &figure in sweep_figures {
        let rel = format!("{}.{ext}", figure.name());
        let result = sweep_figure(&analysed, figure, &args.options)
            .and_then(|f| write_figure(&f, &args.output.join(&rel)))
            .map(|()| rel)
            .map_err(|e| super::error_chain(&e));
        across.push(Slot { figure, result });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let page = html(&sessions, &analysed, &dirs, &slots, &across, refresh_s);
    let index = args.output.join("index.html");
    std::fs::write(&index, page).with_context(|| format!("writing {}", index.display()))?;
    let drawn = slots
        .iter()
        .flatten()
        .chain(&across)
        .filter(|s| s.result.is_ok())
        .count();
    eprintln!(
        "wrote {} ({drawn} figures for {} sessions)",
        index.display(),
        sessions.len()
    );
    Ok(())
}

/// A directory name per session (its directory's name, numbered when two
/// share one), safe in a URL.
fn unique_names(analysed: &[Analysed]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for a in analysed {
        let base: String = a
            .label
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let base = if base.is_empty() || base.starts_with('.') {
            format!("session{base}")
        } else {
            base
        };
        let mut name = base.clone();
        let mut k = 2;
        while out.contains(&name) {
            name = format!("{base}-{k}");
            k += 1;
        }
        out.push(name);
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{:.2}", v * 1e3))
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;color:#222;max-width:2400px}\
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em}\
table{border-collapse:collapse;margin:.5em 0}\
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}\
th{background:#f3f3f3}\
.figs{display:grid;gap:1em}.figs img{width:100%;height:auto;border:1px solid #ddd}\
.na{color:#777;font-style:italic;padding:1em;border:1px dashed #ccc}\
figure{margin:0}figcaption{font-size:.9em;color:#555}";

fn html(
    sessions: &[Session],
    analysed: &[Analysed],
    dirs: &[String],
    slots: &[Vec<Slot>],
    across: &[Slot],
    refresh_s: Option<f64>,
) -> String {
    let mut h = String::new();
    let title = if sessions.len() == 1 {
        format!("washboard report: {}", analysed[0].label)
    } else {
        format!(
            "washboard report: {}",
            analysed
                .iter()
                .map(|a| a.label.as_str())
                .collect::<Vec<_>>()
                .join(" | ")
        )
    };
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{}</title>\n{}<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        esc(&title),
        refresh_s.map_or(String::new(), |s| format!(
            "<meta http-equiv=\"refresh\" content=\"{}\">\n",
            s.ceil().max(1.0)
        )),
        esc(&title)
    );
    if refresh_s.is_some() {
        h.push_str("<p class=\"live\">Live: still recording; this page reloads itself.</p>\n");
    }
    // Summary tables: one column per session.
    let summaries: Vec<Summary> = sessions.iter().map(Summary::of).collect();
    h.push_str("<h2>Sessions</h2>\n<table>\n<tr><th></th>");
    for a in analysed {
        let _ = write!(h, "<th>{}</th>", esc(&a.label));
    }
    h.push_str("</tr>\n");
    let rows: Vec<(&str, Vec<String>)> = vec![
        ("id", summaries.iter().map(|s| s.id.clone()).collect()),
        (
            "status",
            summaries.iter().map(|s| s.status.clone()).collect(),
        ),
        (
            "source",
            summaries
                .iter()
                .map(|s| format!("{}: {}", s.source_kind, s.source_name))
                .collect(),
        ),
        (
            "track (mm around)",
            summaries
                .iter()
                .map(|s| format!("{:.1}", s.circumference_m * 1e3))
                .collect(),
        ),
        (
            "rotations",
            summaries
                .iter()
                .map(|s| match (s.first_rotation, s.last_rotation) {
                    (Some(a), Some(b)) => format!("{} ({a} to {b})", s.rotations),
                    _ => s.rotations.to_string(),
                })
                .collect(),
        ),
        (
            "experiment / simulated time (s)",
            summaries.iter().map(|s| num(s.duration_s, 1)).collect(),
        ),
        (
            "wall-clock time (s)",
            summaries.iter().map(|s| num(s.wall_s, 1)).collect(),
        ),
        (
            "mean speed (m/s)",
            summaries
                .iter()
                .map(|s| num(s.mean_speed_m_s.or(s.nominal_speed_m_s), 3))
                .collect(),
        ),
        (
            "profile samples per rotation (median)",
            summaries
                .iter()
                .map(|s| s.samples_per_rotation.median.to_string())
                .collect(),
        ),
        (
            "wheel samples",
            summaries
                .iter()
                .map(|s| s.wheel_samples.to_string())
                .collect(),
        ),
        (
            "dropped samples",
            summaries
                .iter()
                .map(|s| s.dropped_samples.to_string())
                .collect(),
        ),
        (
            "gaps, events in the log",
            summaries
                .iter()
                .map(|s| format!("{}, {}", s.gap_events, s.events.len()))
                .collect(),
        ),
    ];
    let a = |f: &dyn Fn(&Analysed) -> String| analysed.iter().map(f).collect::<Vec<_>>();
    let analysis_rows: Vec<(&str, Vec<String>)> = vec![
        (
            "pattern (last rotation)",
            a(&|x| {
                x.summary
                    .pattern
                    .map_or("-".into(), |p| if p { "yes" } else { "no" }.into())
            }),
        ),
        (
            "ripples",
            a(&|x| x.summary.ripple_count.map_or("-".into(), |n| n.to_string())),
        ),
        ("wavelength (mm)", a(&|x| mm(x.summary.wavelength_m))),
        ("amplitude (mm)", a(&|x| mm(x.summary.amplitude_m))),
        (
            "drift (mm per rotation)",
            a(&|x| mm(x.summary.drift_m_per_rotation)),
        ),
        (
            "amplitude over the last quarter (mm)",
            a(&|x| mm(x.summary.saturated_amplitude_m)),
        ),
        (
            "levelled off (saturated)",
            a(&|x| x.summary.saturation_word()),
        ),
        (
            "saturated wavelength (mm)",
            a(&|x| mm(x.summary.saturated_wavelength_m)),
        ),
        (
            "onset rotation",
            a(&|x| {
                x.summary
                    .onset
                    .as_ref()
                    .map_or("-".into(), |o| o.rotation.to_string())
            }),
        ),
        (
            "merges, splits",
            a(&|x| {
                let n = |k: &str| x.summary.events.iter().filter(|e| e.kind == k).count();
                format!("{}, {}", n("merge"), n("split"))
            }),
        ),
    ];
    for (name, values) in rows.iter().chain(&analysis_rows) {
        let _ = write!(h, "<tr><th>{}</th>", esc(name));
        for v in values {
            let _ = write!(h, "<td>{}</td>", esc(v));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");

    // Figures: side by side for two sessions, one section each otherwise.
    let slot_html = |s: &Slot| match &s.result {
        Ok(rel) => format!(
            "<figure><img src=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
            esc(rel),
            esc(s.figure.name()),
            esc(s.figure.name())
        ),
        Err(why) => format!(
            "<div class=\"na\">{} does not apply: {}</div>",
            esc(s.figure.name()),
            esc(why)
        ),
    };
    if sessions.len() == 2 {
        h.push_str("<h2>Figures, side by side</h2>\n");
        let _ = writeln!(
            h,
            "<div class=\"figs\" style=\"grid-template-columns:1fr 1fr\">\
             <div><b>{}</b></div><div><b>{}</b></div>",
            esc(&analysed[0].label),
            esc(&analysed[1].label)
        );
        for (a, b) in slots[0].iter().zip(&slots[1]) {
            // A figure that applies to neither is listed once, below.
            if a.result.is_err() && b.result.is_err() {
                continue;
            }
            let _ = writeln!(h, "<div>{}</div><div>{}</div>", slot_html(a), slot_html(b));
        }
        h.push_str("</div>\n");
        let none: Vec<&Slot> = slots[0]
            .iter()
            .zip(&slots[1])
            .filter(|(a, b)| a.result.is_err() && b.result.is_err())
            .map(|(a, _)| a)
            .collect();
        for s in none {
            let _ = writeln!(h, "{}", slot_html(s));
        }
    } else {
        for ((a, mine), dir) in analysed.iter().zip(slots).zip(dirs) {
            let _ = write!(
                h,
                "<h2 id=\"{}\">{}</h2>\n<div class=\"figs\" style=\"grid-template-columns:1fr\">\n",
                esc(dir),
                esc(&a.label)
            );
            for s in mine {
                let _ = writeln!(h, "<div>{}</div>", slot_html(s));
            }
            h.push_str("</div>\n");
        }
    }
    if !across.is_empty() {
        h.push_str("<h2>Across sessions</h2>\n<div class=\"figs\" style=\"grid-template-columns:1fr 1fr\">\n");
        for s in across {
            let _ = writeln!(h, "<div>{}</div>", slot_html(s));
        }
        h.push_str("</div>\n");
    }
    h.push_str("</body>\n</html>\n");
    h
}
