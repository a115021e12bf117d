//! `washboard analyze`: ripple metrics and events for sessions, and the
//! cross-session sweep (bifurcation, v_c, scaling collapse). This is the
//! glue between sessions and the analysis crate: it resamples profiles
//! onto the even grid the analysis expects and writes its results.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;
use washboard_analysis::{
    AnalysisParams, CoarseningKind, Profile, SessionAnalysis, airborne_fraction_from_contact,
    analyze_session, fit_critical_speed, froude_number, scaled_wavelength,
};
use washboard_session::Session;
use washboard_session::layout;
use washboard_session::tables::{ColumnData, write_columns};

/// Ripple count, amplitude, wavelength, drift, growth, onset and
/// coarsening for each session; across several sessions, the sweep.
///
/// Writes SESSION/analysis/metrics.parquet (one row per rotation),
/// events.parquet (onset, merges, splits) and summary.json, and prints a
/// table. With several sessions, also the sweep table (saturated
/// amplitude and wavelength against speed, the critical speed v_c with its
/// uncertainty, and lambda/(v^2/g) against the Froude number) into
/// --sweep-dir. The same for rig, emulated, DEM, reduced-model and
/// imported sessions.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Session directories.
    #[arg(required = true)]
    sessions: Vec<PathBuf>,
    /// Print a JSON array, one object per session, instead of the table.
    #[arg(long)]
    json: bool,
    /// Where the sweep results go when several sessions are given.
    #[arg(long, default_value = "washboard-sweep")]
    sweep_dir: PathBuf,
    /// 2D bed density for the Froude number (kg/m^2: 3D density times
    /// wheel width), for sessions that give none: a reduced scene states
    /// its own and a DEM session's is weighed from its grains.
    /// (`--bed-density-kg-per-m`, its old name, is still accepted.)
    #[arg(long, default_value_t = DEFAULT_BED_DENSITY_KG_M2, alias = "bed-density-kg-per-m")]
    bed_density_kg_m2: f64,
    /// Fraction of the last rotations averaged as the saturated state.
    #[arg(long, default_value_t = 0.25)]
    saturated_fraction: f64,
    /// Fit one critical speed across sessions of different source kinds
    /// (a lab run, an emulated, a reduced and a DEM session). By default
    /// each kind gets its own fit: their onsets need not agree, and a
    /// single fit across them would hide it.
    #[arg(long)]
    one_fit: bool,
}

/// The facts of the last rotation that scripts read.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct LastRotation {
    pub(crate) rotation: u32,
    pub(crate) pattern: bool,
    pub(crate) ripple_count: Option<u32>,
    pub(crate) wavelength_m: Option<f64>,
    pub(crate) amplitude_m: Option<f64>,
    pub(crate) drift_m_per_rotation: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub(crate) struct OnsetSummary {
    pub(crate) rotation: u32,
    pub(crate) alarm_rotation: u32,
    pub(crate) position_m: Option<f64>,
    pub(crate) false_alarm_per_rotation: f64,
}

#[derive(Debug, Clone, Serialize)]
pub(crate) struct EventRow {
    pub(crate) kind: &'static str,
    pub(crate) rotation: u32,
    pub(crate) count_before: Option<u32>,
    pub(crate) count_after: Option<u32>,
    pub(crate) position_m: Option<f64>,
}

/// The tail's physics measures, as `summary.json` holds them
/// (`washboard_analysis::tail_measures`).
#[derive(Debug, Clone, Serialize)]
pub(crate) struct TailSummary {
    pub(crate) first_rotation: u32,
    pub(crate) last_rotation: u32,
    pub(crate) smoothed_rms_m: Option<f64>,
    pub(crate) strongest_long_mode_wavelength_m: Option<f64>,
    pub(crate) close_modes_wavelength_m: Option<(f64, f64)>,
    pub(crate) mode_centroid_wavelength_m: Option<f64>,
    pub(crate) lagged_drift_m_per_rotation: Option<f64>,
    pub(crate) flights_per_rotation: Option<f64>,
    pub(crate) flight_mean_m: Option<f64>,
    pub(crate) flight_weighted_mean_m: Option<f64>,
}

impl From<&washboard_analysis::TailMeasures> for TailSummary {
    fn from(m: &washboard_analysis::TailMeasures) -> Self {
        let modes = m.long_modes.as_ref();
        TailSummary {
            first_rotation: m.first_rotation,
            last_rotation: m.last_rotation,
            smoothed_rms_m: m.smoothed_rms_m,
            strongest_long_mode_wavelength_m: modes.map(|l| l.strongest.wavelength_m),
            close_modes_wavelength_m: modes
                .map(|l| (l.close_shortest_wavelength_m, l.close_longest_wavelength_m)),
            mode_centroid_wavelength_m: modes.map(|l| l.centroid_wavelength_m),
            lagged_drift_m_per_rotation: m.drift_m_per_rotation,
            flights_per_rotation: m.flights.map(|f| f.takeoffs_per_pass),
            flight_mean_m: m.flights.and_then(|f| f.mean_m),
            flight_weighted_mean_m: m.flights.and_then(|f| f.weighted_mean_m),
        }
    }
}

/// Everything `analyze` says about one session.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct SessionSummary {
    pub(crate) session: String,
    pub(crate) id: String,
    pub(crate) source_kind: String,
    /// The session's status when analysed; `partial` when it was still
    /// recording (the analysis covers the rotations written so far, and
    /// goes stale as more arrive).
    pub(crate) status: String,
    pub(crate) partial: bool,
    pub(crate) rotations: usize,
    // The last rotation's facts, flat, as scripts expect them ...
    pub(crate) pattern: Option<bool>,
    pub(crate) ripple_count: Option<u32>,
    pub(crate) wavelength_m: Option<f64>,
    pub(crate) amplitude_m: Option<f64>,
    pub(crate) drift_m_per_rotation: Option<f64>,
    // ... and the same nested.
    pub(crate) last_rotation: Option<LastRotation>,
    pub(crate) speed_m_s: Option<f64>,
    pub(crate) wheel_mass_kg: Option<f64>,
    /// The bed's own 2D density (kg/m^2), where the session gives one
    /// ([`bed_density_kg_m2`]); the Froude number uses it.
    pub(crate) bed_density_kg_m2: Option<f64>,
    pub(crate) saturated_amplitude_m: Option<f64>,
    pub(crate) saturated_wavelength_m: Option<f64>,
    /// Whether the amplitude has levelled off over the tail (the
    /// saturation test of `washboard_analysis::saturation`): only then is
    /// the tail's amplitude a saturated one.
    pub(crate) amplitude_levelled: Option<bool>,
    /// Relative change of the crest amplitude across the tail.
    pub(crate) tail_amplitude_change: Option<f64>,
    /// Roughness, box modes, drift and flights over the same tail.
    pub(crate) measures: Option<TailSummary>,
    /// The session's verdict: a line above the bed's own background in the
    /// last rotation that also grew over the session (see the analysis
    /// crate's `SessionAnalysis::washboard`).
    pub(crate) washboard: Option<bool>,
    /// The strongest band line's growth, last rotation over first.
    pub(crate) growth_ratio: Option<f64>,
    pub(crate) onset: Option<OnsetSummary>,
    pub(crate) events: Vec<EventRow>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if !(args.saturated_fraction > 0.0 && args.saturated_fraction <= 1.0) {
        anyhow::bail!(
            "--saturated-fraction {} must be in (0, 1]",
            args.saturated_fraction
        );
    }
    let params = AnalysisParams::default();
    let mut summaries = Vec::new();
    for dir in &args.sessions {
        summaries.push(analyze_dir(dir, &params, args.saturated_fraction)?.1);
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summaries)?);
    } else {
        print_table(&summaries);
    }
    if summaries.len() > 1 {
        sweep(&summaries, &args)?;
    }
    Ok(())
}

/// Heights on the even grid the analysis expects, and the position of its
/// first sample. A profile evenly spaced from some `x0` (the DEM's bin
/// centres sit half a bin in) is used as it is, with positions shifted by
/// `x0`; anything else is interpolated periodically onto `x_i = i C / N`.
/// Interpolation between samples low-passes the noise, so the noise floor
/// of such profiles looks lower than it is and detection is optimistic.
fn even_grid(x_m: &[f64], height_m: &[f64], circumference_m: f64) -> (Vec<f64>, f64) {
    let n = x_m.len();
    let dx = circumference_m / n.max(1) as f64;
    let x0 = x_m.first().copied().unwrap_or(0.0);
    let tolerance = 1e-9 * circumference_m;
    let even = x0 >= 0.0
        && x0 < dx
        && x_m
            .iter()
            .enumerate()
            .all(|(i, &x)| (x - x0 - i as f64 * dx).abs() <= tolerance);
    if even || n < 2 {
        return (height_m.to_vec(), if n < 2 { 0.0 } else { x0 });
    }
    let mut j = 0usize;
    let grid = (0..n)
        .map(|i| {
            let x = i as f64 * dx;
            // The last sample at or before x (x_m is increasing).
            while j + 1 < n && x_m[j + 1] <= x {
                j += 1;
            }
            let (lo, hi) = if x < x_m[0] {
                (n - 1, 0)
            } else {
                (j, (j + 1) % n)
            };
            let (x0, mut x1) = (x_m[lo], x_m[hi]);
            let mut xq = x;
            if x1 <= x0 {
                x1 += circumference_m;
                if xq < x0 {
                    xq += circumference_m;
                }
            }
            let f = if x1 > x0 {
                ((xq - x0) / (x1 - x0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            height_m[lo] + (height_m[hi] - height_m[lo]) * f
        })
        .collect();
    (grid, 0.0)
}

/// Reads and analyses one session directory, writing its tables and
/// `analysis/summary.json`.
pub(super) fn analyze_dir(
    dir: &Path,
    params: &AnalysisParams,
    saturated_fraction: f64,
) -> anyhow::Result<(Session, SessionSummary)> {
    let session =
        Session::open(dir).with_context(|| format!("reading session {}", dir.display()))?;
    let summary = analyze_one(&session, params, saturated_fraction)
        .with_context(|| format!("analysing session {}", dir.display()))?;
    write_json(
        &dir.join(layout::ANALYSIS_DIR).join(layout::SUMMARY),
        &summary,
    )?;
    if summary.partial {
        eprintln!(
            "note: {} is still recording: this analysis covers the {} rotations written so far \
             (summary.json says \"partial\": true); run analyze again when it is closed",
            dir.display(),
            summary.rotations
        );
    }
    Ok((session, summary))
}

fn analyze_one(
    session: &Session,
    params: &AnalysisParams,
    saturated_fraction: f64,
) -> anyhow::Result<SessionSummary> {
    let (summary, analysis) = compute(session, params, saturated_fraction);
    write_tables(session, &analysis)?;
    Ok(summary)
}

/// The analysis of one session and its summary, without writing anything
/// (figures and reports read fixtures that must stay as they are).
pub(crate) fn compute(
    session: &Session,
    params: &AnalysisParams,
    saturated_fraction: f64,
) -> (SessionSummary, SessionAnalysis) {
    let c = session.meta.run.circumference_m;
    let params = &params_for(session, params);
    let grids: Vec<(Vec<f64>, f64)> = session
        .rotations
        .iter()
        .map(|r| even_grid(&r.profile.x_m, &r.profile.height_m, c))
        .collect();
    let input: Vec<(u32, Profile<'_>, f64)> = session
        .rotations
        .iter()
        .zip(&grids)
        .map(|(r, (h, _))| {
            (
                r.rotation,
                Profile::new(h, c),
                r.period_s.unwrap_or(f64::NAN),
            )
        })
        .collect();
    let mut analysis = analyze_session(&input, params);
    // Positions back onto the session's track coordinate.
    let offset_m = grids.first().map_or(0.0, |g| g.1);
    shift_positions(&mut analysis, offset_m, c);

    let last = analysis.rotations.last().map(|r| LastRotation {
        rotation: r.rotation,
        pattern: r.metrics.pattern,
        ripple_count: r.metrics.ripple_count,
        wavelength_m: r.metrics.wavelength_m,
        amplitude_m: r.metrics.amplitude_m,
        drift_m_per_rotation: r.drift_m_per_rotation,
    });
    let saturation = washboard_analysis::saturation(&analysis, saturated_fraction);
    let tail_input: Vec<washboard_analysis::TailInput<'_>> = session
        .rotations
        .iter()
        .zip(&grids)
        .map(|(r, (h, _))| washboard_analysis::TailInput {
            rotation: r.rotation,
            heights_m: h,
            wheel_x_m: &r.wheel.x_m,
            wheel_in_contact: &r.wheel.in_contact,
            wheel_valid: &r.wheel.valid,
        })
        .collect();
    // A DEM wheel leaves a landing crater fixed at the box's ends; a
    // table's track has none.
    let crater_m = if session.meta.source.kind == washboard_session::SourceKind::Dem {
        washboard_analysis::LaggedDriftParams::default().crater_m
    } else {
        0.0
    };
    let measures = washboard_analysis::tail_measures(&tail_input, c, saturated_fraction, crater_m)
        .map(|m| TailSummary::from(&m));
    let mean = |values: Vec<f64>| {
        (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
    };
    let speeds: Vec<f64> = session
        .rotations
        .iter()
        .filter_map(|r| r.speed_m_s)
        .collect();
    let speed_m_s = mean(speeds).or(session.meta.run.speed_m_s);
    let summary = SessionSummary {
        session: session.dir.display().to_string(),
        id: session.meta.id.clone(),
        source_kind: session.meta.source.kind.as_str().to_string(),
        status: session.meta.status.as_str().to_string(),
        partial: session.meta.status == washboard_session::Status::Recording,
        rotations: session.rotations.len(),
        pattern: last.as_ref().map(|l| l.pattern),
        ripple_count: last.as_ref().and_then(|l| l.ripple_count),
        wavelength_m: last.as_ref().and_then(|l| l.wavelength_m),
        amplitude_m: last.as_ref().and_then(|l| l.amplitude_m),
        drift_m_per_rotation: last.as_ref().and_then(|l| l.drift_m_per_rotation),
        last_rotation: last,
        speed_m_s,
        wheel_mass_kg: session.meta.run.wheel_mass_kg,
        bed_density_kg_m2: bed_density_kg_m2(session),
        saturated_amplitude_m: saturation.amplitude_m,
        saturated_wavelength_m: saturation.wavelength_m,
        amplitude_levelled: saturation.levelled,
        tail_amplitude_change: saturation.tail_change,
        measures,
        washboard: analysis.washboard,
        growth_ratio: analysis.growth.map(|g| g.ratio).filter(|r| r.is_finite()),
        onset: analysis.onset.as_ref().map(|o| OnsetSummary {
            rotation: o.rotation,
            alarm_rotation: o.alarm_rotation,
            position_m: o.position_m,
            false_alarm_per_rotation: o.false_alarm_per_rotation,
        }),
        events: event_rows(&analysis),
    };
    (summary, analysis)
}

/// The analysis settings for one session. A DEM bed is bumpy on the scale
/// of its grains: the shortest wavelength searched is six diameters of the
/// grains as run (`coarse_factor` included), since a ripple shorter than
/// that is not resolved by the grains that make it. The pattern itself is
/// decided against the bed's own continuum, as on every other source.
fn params_for(session: &Session, params: &AnalysisParams) -> AnalysisParams {
    let mut p = params.clone();
    if session.meta.source.kind == washboard_session::SourceKind::Dem
        && let Some(d) = dem_grain_as_run_m(session)
    {
        p.min_wavelength_m = p.min_wavelength_m.max(6.0 * d);
    }
    p
}

/// The grain diameter a DEM session ran with, from its scene copy.
fn dem_grain_as_run_m(session: &Session) -> Option<f64> {
    let dem = session.meta.source.description.get("dem")?;
    let dem: washboard_session::config::DemConfig = dem.clone().try_into().ok()?;
    Some(dem.grain_diameter_as_run_m())
}

/// Adds the grid's origin to every position the analysis reports.
fn shift_positions(analysis: &mut SessionAnalysis, offset_m: f64, circumference_m: f64) {
    if offset_m == 0.0 {
        return;
    }
    let shift = |x: &mut f64| *x = (*x + offset_m).rem_euclid(circumference_m);
    for r in &mut analysis.rotations {
        let m = &mut r.metrics;
        m.crest_positions_m.iter_mut().for_each(shift);
        m.steep_face_positions_m.iter_mut().for_each(shift);
        for p in [&mut m.patch, &mut m.crest_patch].into_iter().flatten() {
            shift(&mut p.start_m);
        }
        if let Some(x) = m.energy_peak_position_m.as_mut() {
            shift(x);
        }
    }
    if let Some(x) = analysis.onset.as_mut().and_then(|o| o.position_m.as_mut()) {
        shift(x);
    }
    for e in &mut analysis.coarsening {
        if let Some(x) = e.position_m.as_mut() {
            shift(x);
        }
    }
}

fn event_rows(analysis: &SessionAnalysis) -> Vec<EventRow> {
    let mut rows: Vec<EventRow> = analysis
        .onset
        .iter()
        .map(|o| EventRow {
            kind: "onset",
            rotation: o.rotation,
            count_before: None,
            count_after: None,
            position_m: o.position_m,
        })
        .collect();
    rows.extend(analysis.coarsening.iter().map(|e| EventRow {
        kind: match e.kind {
            CoarseningKind::Merge => "merge",
            CoarseningKind::Split => "split",
        },
        rotation: e.rotation,
        count_before: Some(e.count_before),
        count_after: Some(e.count_after),
        position_m: e.position_m,
    }));
    rows
}

fn write_tables(session: &Session, analysis: &SessionAnalysis) -> anyhow::Result<()> {
    let dir = session.dir.join(layout::ANALYSIS_DIR);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let r = &analysis.rotations;
    let f = |get: &dyn Fn(&washboard_analysis::RotationRecord) -> Option<f64>| {
        ColumnData::F64(r.iter().map(get).collect())
    };
    let airborne: Vec<Option<f64>> = session
        .rotations
        .iter()
        .map(|rot| airborne_fraction_from_contact(&rot.wheel.in_contact, &rot.wheel.valid))
        .collect();
    let c = session.meta.run.circumference_m;
    let smoothing = washboard_analysis::Smoothing::default();
    let bed_rms: Vec<Option<f64>> = session
        .rotations
        .iter()
        .map(|rot| washboard_analysis::bed_rms_m(&rot.profile.height_m))
        .collect();
    let smoothed_rms: Vec<Option<f64>> = session
        .rotations
        .iter()
        .map(|rot| washboard_analysis::smoothed_rms_m(&rot.profile.height_m, c, &smoothing))
        .collect();
    write_columns(
        &dir.join(layout::METRICS),
        vec![
            (
                "rotation",
                ColumnData::U32(r.iter().map(|x| Some(x.rotation)).collect()),
            ),
            (
                "pattern",
                ColumnData::Bool(r.iter().map(|x| Some(x.metrics.pattern)).collect()),
            ),
            (
                "ripple_count",
                ColumnData::U32(r.iter().map(|x| x.metrics.ripple_count).collect()),
            ),
            ("fft_wavenumber", f(&|x| x.metrics.fft_wavenumber)),
            ("wavelength_m", f(&|x| x.metrics.wavelength_m)),
            ("fft_wavelength_m", f(&|x| x.metrics.fft_wavelength_m)),
            (
                "mean_crest_spacing_m",
                f(&|x| x.metrics.mean_crest_spacing_m),
            ),
            ("amplitude_m", f(&|x| x.metrics.amplitude_m)),
            ("fourier_amplitude_m", f(&|x| x.metrics.fourier_amplitude_m)),
            ("drift_m_per_rotation", f(&|x| x.drift_m_per_rotation)),
            (
                "drift_tracking_m_per_rotation",
                f(&|x| x.drift_tracking_m_per_rotation),
            ),
            ("drift_m_s", f(&|x| x.drift_m_s)),
            (
                "growth_rate_per_rotation",
                f(&|x| x.growth_rate_per_rotation),
            ),
            ("patch_start_m", f(&|x| x.metrics.patch.map(|p| p.start_m))),
            (
                "patch_length_m",
                f(&|x| x.metrics.patch.map(|p| p.length_m)),
            ),
            ("noise_floor_m", f(&|x| Some(x.metrics.noise_floor_m))),
            ("airborne_fraction", ColumnData::F64(airborne)),
            ("bed_rms_m", ColumnData::F64(bed_rms)),
            ("smoothed_rms_m", ColumnData::F64(smoothed_rms)),
        ],
    )?;
    let events = event_rows(analysis);
    write_columns(
        &dir.join(layout::EVENTS),
        vec![
            (
                "kind",
                ColumnData::Text(events.iter().map(|e| Some(e.kind.to_string())).collect()),
            ),
            (
                "rotation",
                ColumnData::U32(events.iter().map(|e| Some(e.rotation)).collect()),
            ),
            (
                "count_before",
                ColumnData::U32(events.iter().map(|e| e.count_before).collect()),
            ),
            (
                "count_after",
                ColumnData::U32(events.iter().map(|e| e.count_after).collect()),
            ),
            (
                "position_m",
                ColumnData::F64(events.iter().map(|e| e.position_m).collect()),
            ),
        ],
    )?;
    Ok(())
}

fn mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{:.1}", v * 1e3))
}

fn print_table(summaries: &[SessionSummary]) {
    println!(
        "{:<32} {:>9} {:>7} {:>9} {:>7} {:>11} {:>7} {:>9} {:>8} {:>10} {:>7} {:>7}",
        "session",
        "rotations",
        "pattern",
        "washboard",
        "growth",
        "saturated",
        "ripples",
        "lambda mm",
        "amp mm",
        "drift mm/r",
        "onset",
        "merges"
    );
    for s in summaries {
        let onset = s
            .onset
            .as_ref()
            .map_or("-".into(), |o| o.rotation.to_string());
        let merges = s.events.iter().filter(|e| e.kind == "merge").count();
        let yes_no = |v: Option<bool>| v.map_or("-", |p| if p { "yes" } else { "no" });
        println!(
            "{:<32} {:>9} {:>7} {:>9} {:>7} {:>11} {:>7} {:>9} {:>8} {:>10} {:>7} {:>7}",
            truncate(&s.session, 32),
            s.rotations,
            yes_no(s.pattern),
            yes_no(s.washboard),
            s.growth_ratio.map_or("-".into(), |g| format!("x{g:.1}")),
            s.saturation_word(),
            s.ripple_count.map_or("-".into(), |n| n.to_string()),
            mm(s.wavelength_m),
            mm(s.amplitude_m),
            mm(s.drift_m_per_rotation),
            onset,
            merges
        );
    }
}

fn truncate(s: &str, n: usize) -> String {
    let chars: Vec<char> = s.chars().collect();
    if chars.len() <= n {
        s.to_string()
    } else {
        format!(
            "...{}",
            chars[chars.len() - (n - 3)..].iter().collect::<String>()
        )
    }
}

#[derive(Debug, Serialize)]
pub(crate) struct SweepRow {
    pub(crate) session: String,
    pub(crate) source_kind: String,
    pub(crate) speed_m_s: Option<f64>,
    pub(crate) wheel_mass_kg: Option<f64>,
    pub(crate) saturated_amplitude_m: Option<f64>,
    pub(crate) saturated_wavelength_m: Option<f64>,
    pub(crate) froude: Option<f64>,
    pub(crate) scaled_wavelength: Option<f64>,
}

#[derive(Debug, Serialize)]
struct SweepResult {
    rows: Vec<SweepRow>,
    /// One fit over every row: over sessions of one source kind, or
    /// across kinds with `--one-fit`; none when kinds are mixed without it.
    critical_speed_m_s: Option<f64>,
    critical_speed_uncertainty_m_s: Option<f64>,
    /// A fit per source kind, when the sessions are of several kinds.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    critical_speed_by_kind: std::collections::BTreeMap<String, KindFit>,
}

#[derive(Debug, Serialize)]
struct KindFit {
    sessions: usize,
    critical_speed_m_s: Option<f64>,
    critical_speed_uncertainty_m_s: Option<f64>,
}

/// The paper's 2D bed density rho (kg/m^2: the bed's mass per unit area
/// of its side view, the 3D density times the wheel's width) that a
/// session gives: a reduced scene states it; a DEM session's is weighed
/// from its first grain snapshot, the grains' mass over the track length
/// times the bed's mean height after the first pass, so the packing is in
/// it. A session whose run parameters give one (an import's
/// `--bed-density-kg-m2` or `-kg-m3`) has that. None for other sessions,
/// which take `--bed-density-kg-m2`.
pub(crate) fn bed_density_kg_m2(session: &Session) -> Option<f64> {
    if let Some(rho) = session.meta.run.bed_density_kg_m2 {
        return Some(rho);
    }
    let description = &session.meta.source.description;
    if let Some(rho) = description
        .get("reduced")
        // Sessions written before the key was renamed have its old name.
        .and_then(|r| {
            r.get("bed_density_kg_m2")
                .or_else(|| r.get("bed_density_kg_per_m"))
        })
        .and_then(toml::Value::as_float)
    {
        return Some(rho);
    }
    if session.meta.source.kind != washboard_session::SourceKind::Dem {
        return None;
    }
    // The wheel is a body of the snapshot too, many grains across; it is
    // told by its radius (its mass need not exceed a coarse grain's).
    let wheel_radius_m = 0.5 * session.meta.run.wheel_diameter_m?;
    let snapshots = session.snapshots().ok()?;
    let bed_mass_kg: f64 = snapshots
        .first()?
        .grains
        .iter()
        .filter(|g| g.radius_m < 0.5 * wheel_radius_m)
        .map(|g| g.mass_kg)
        .sum::<Option<f64>>()?;
    let heights = &session.rotations.first()?.profile.height_m;
    let mean_height_m = heights.iter().sum::<f64>() / heights.len() as f64;
    let rho = bed_mass_kg / (session.meta.run.circumference_m * mean_height_m);
    (rho.is_finite() && rho > 0.0).then_some(rho)
}

/// Gravity for the paper's scales (the Froude number, lambda/(v^2/g)).
const G_M_S2: f64 = 9.81;

/// The paper's 2D bed density (1500 kg/m^3 sand under a 20 mm wheel, in
/// kg/m^2), for sessions that give none (not reduced or DEM): the default
/// of `analyze` and `plot`, and what `sweep collect` takes.
pub(crate) const DEFAULT_BED_DENSITY_KG_M2: f64 = 30.0;

impl SessionSummary {
    /// `yes`, `no (+29 %)` (the amplitude still changing across the tail),
    /// or `-` where the test does not apply.
    pub(crate) fn saturation_word(&self) -> String {
        match (self.amplitude_levelled, self.tail_amplitude_change) {
            (Some(true), _) => "yes".into(),
            (Some(false), Some(c)) => format!("no ({:+.0} %)", 100.0 * c),
            _ => "-".into(),
        }
    }

    /// The paper's Froude number, with the session's own bed density or,
    /// where it gives none, `default_bed_density_kg_m2`.
    pub(crate) fn froude(&self, default_bed_density_kg_m2: f64) -> Option<f64> {
        let rho = self.bed_density_kg_m2.unwrap_or(default_bed_density_kg_m2);
        froude_number(self.speed_m_s?, G_M_S2, rho, self.wheel_mass_kg?)
    }

    /// The saturated wavelength over v^2/g.
    pub(crate) fn scaled_wavelength(&self) -> Option<f64> {
        scaled_wavelength(self.saturated_wavelength_m?, self.speed_m_s?, G_M_S2)
    }
}

/// The sweep rows (one a session) and the critical speed fitted to them.
pub(crate) fn sweep_rows(
    summaries: &[SessionSummary],
    bed_density_kg_m2: f64,
) -> (Vec<SweepRow>, Option<washboard_analysis::CriticalSpeed>) {
    let rows: Vec<SweepRow> = summaries
        .iter()
        .map(|s| SweepRow {
            session: s.session.clone(),
            source_kind: s.source_kind.clone(),
            speed_m_s: s.speed_m_s,
            wheel_mass_kg: s.wheel_mass_kg,
            saturated_amplitude_m: s.saturated_amplitude_m,
            saturated_wavelength_m: s.saturated_wavelength_m,
            froude: s.froude(bed_density_kg_m2),
            scaled_wavelength: s.scaled_wavelength(),
        })
        .collect();
    let points: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((r.speed_m_s?, r.saturated_amplitude_m?)))
        .collect();
    let fit = fit_critical_speed(&points);
    (rows, fit)
}

fn sweep(summaries: &[SessionSummary], args: &Args) -> anyhow::Result<()> {
    let (rows, fit) = sweep_rows(summaries, args.bed_density_kg_m2);
    let dir = &args.sweep_dir;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_columns(
        &dir.join("sweep.parquet"),
        vec![
            (
                "session",
                ColumnData::Text(rows.iter().map(|r| Some(r.session.clone())).collect()),
            ),
            (
                "speed_m_s",
                ColumnData::F64(rows.iter().map(|r| r.speed_m_s).collect()),
            ),
            (
                "wheel_mass_kg",
                ColumnData::F64(rows.iter().map(|r| r.wheel_mass_kg).collect()),
            ),
            (
                "saturated_amplitude_m",
                ColumnData::F64(rows.iter().map(|r| r.saturated_amplitude_m).collect()),
            ),
            (
                "saturated_wavelength_m",
                ColumnData::F64(rows.iter().map(|r| r.saturated_wavelength_m).collect()),
            ),
            (
                "froude",
                ColumnData::F64(rows.iter().map(|r| r.froude).collect()),
            ),
            (
                "scaled_wavelength",
                ColumnData::F64(rows.iter().map(|r| r.scaled_wavelength).collect()),
            ),
        ],
    )?;
    let kinds: std::collections::BTreeSet<String> =
        rows.iter().map(|r| r.source_kind.clone()).collect();
    let mixed = kinds.len() > 1;
    let mut by_kind = std::collections::BTreeMap::new();
    if mixed {
        for kind in &kinds {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.source_kind == *kind)
                .filter_map(|r| Some((r.speed_m_s?, r.saturated_amplitude_m?)))
                .collect();
            let f = fit_critical_speed(&points);
            by_kind.insert(
                kind.to_string(),
                KindFit {
                    sessions: rows.iter().filter(|r| r.source_kind == *kind).count(),
                    critical_speed_m_s: f.as_ref().map(|f| f.v_c_m_s),
                    critical_speed_uncertainty_m_s: f.as_ref().map(|f| f.uncertainty_m_s),
                },
            );
        }
    }
    let fit = if mixed && !args.one_fit { None } else { fit };
    let result = SweepResult {
        critical_speed_m_s: fit.as_ref().map(|f| f.v_c_m_s),
        critical_speed_uncertainty_m_s: fit.as_ref().map(|f| f.uncertainty_m_s),
        critical_speed_by_kind: by_kind,
        rows,
    };
    write_json(&dir.join("sweep.json"), &result)?;
    eprintln!();
    eprintln!(
        "sweep over {} sessions, written to {}",
        summaries.len(),
        dir.display()
    );
    eprintln!(
        "{:<32} {:<9} {:>10} {:>12} {:>12} {:>8} {:>14}",
        "session", "source", "v m/s", "A_sat mm", "lambda mm", "Fr", "lambda/(v^2/g)"
    );
    for r in &result.rows {
        let f = |v: Option<f64>, scale: f64| v.map_or("-".into(), |v| format!("{:.3}", v * scale));
        eprintln!(
            "{:<32} {:<9} {:>10} {:>12} {:>12} {:>8} {:>14}",
            truncate(&r.session, 32),
            r.source_kind,
            f(r.speed_m_s, 1.0),
            f(r.saturated_amplitude_m, 1e3),
            f(r.saturated_wavelength_m, 1e3),
            f(r.froude, 1.0),
            f(r.scaled_wavelength, 1.0)
        );
    }
    if mixed {
        eprintln!(
            "the sessions come from {} source kinds ({}): v_c is fitted per kind{}",
            kinds.len(),
            kinds.iter().cloned().collect::<Vec<_>>().join(", "),
            if args.one_fit {
                ", and across them (--one-fit)"
            } else {
                " (--one-fit fits one across them)"
            }
        );
        for (kind, k) in &result.critical_speed_by_kind {
            match (k.critical_speed_m_s, k.critical_speed_uncertainty_m_s) {
                (Some(v), Some(u)) => {
                    eprintln!(
                        "  {kind}: v_c = {v:.3} +- {u:.3} m/s ({} sessions)",
                        k.sessions
                    )
                }
                _ => eprintln!("  {kind}: v_c not determined ({} sessions)", k.sessions),
            }
        }
        if !args.one_fit {
            return Ok(());
        }
    }
    match fit {
        Some(f) => eprintln!(
            "critical speed v_c = {:.3} +- {:.3} m/s",
            f.v_c_m_s, f.uncertainty_m_s
        ),
        None => {
            eprintln!("critical speed: not determined (needs sessions on both sides of the onset)")
        }
    }
    Ok(())
}

pub(super) fn write_json(path: &Path, value: &impl Serialize) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    std::fs::write(path, text + "\n").with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    use washboard_session::grains::{GrainRow, Snapshot};
    use washboard_session::{
        BedProfile, Rotation, RunParameters, SessionWriter, Source, SourceKind, Status, WheelTrack,
    };

    /// A closed session of one rotation over a 2 m track at 2 m/s, with
    /// the given source, wheel mass and diameter, bed heights (evenly
    /// spaced) and an optional grain snapshot: what the bed-density tests
    /// read.
    #[allow(clippy::unwrap_used)]
    fn one_rotation_session(
        dir: &Path,
        source: Source,
        wheel: (f64, Option<f64>),
        height_m: Vec<f64>,
        snapshot: Option<Snapshot>,
    ) -> Session {
        let run = RunParameters {
            circumference_m: 2.0,
            speed_m_s: Some(2.0),
            rotation_hz: None,
            wheel_mass_kg: Some(wheel.0),
            wheel_diameter_m: wheel.1,
            ..RunParameters::default()
        };
        let mut w = SessionWriter::create(dir, source, run).unwrap();
        if let Some(s) = snapshot {
            w.append_snapshot(&s).unwrap();
        }
        let n = height_m.len();
        w.append(&Rotation {
            rotation: 0,
            start_t_s: None,
            period_s: None,
            speed_m_s: None,
            dropped_samples: 0,
            profile: BedProfile {
                x_m: (0..n).map(|i| 2.0 * i as f64 / n as f64).collect(),
                height_m,
            },
            wheel: WheelTrack::default(),
        })
        .unwrap();
        w.finish(Status::Complete).unwrap();
        Session::open(dir).unwrap()
    }

    #[test]
    #[allow(clippy::unwrap_used)]
    fn a_dem_sessions_bed_density_is_weighed_from_its_grains_without_the_wheel() {
        let tmp = tempfile::tempdir().unwrap();
        let source = Source {
            kind: SourceKind::Dem,
            name: "t".into(),
            description: toml::Table::new(),
        };
        // 40 grains of 5 g in a bed 0.1 m deep over 2 m: 0.2 kg over
        // 0.2 m^2, 1 kg/m^2; and the 1 kg wheel, which is not bed.
        let mut grains: Vec<GrainRow> = (0..40)
            .map(|i| GrainRow {
                x_m: 0.05 * i as f64,
                y_m: 0.05,
                radius_m: 0.004,
                mass_kg: Some(0.005),
                ..GrainRow::default()
            })
            .collect();
        grains.push(GrainRow {
            x_m: 0.0,
            y_m: 0.15,
            radius_m: 0.05,
            mass_kg: Some(1.0),
            ..GrainRow::default()
        });
        let snapshot = Snapshot {
            t_s: 0.0,
            ids: (0..grains.len() as u32).collect(),
            grains,
        };
        let session = one_rotation_session(
            &tmp.path().join("session"),
            source,
            (0.005, Some(0.1)),
            vec![0.09, 0.11, 0.09, 0.11],
            Some(snapshot),
        );
        let rho = bed_density_kg_m2(&session).unwrap();
        assert!((rho - 1.0).abs() < 1e-12, "{rho}");
        // The Froude number takes it over the flag's default (30 kg/m^2).
        let (summary, _) = compute(&session, &AnalysisParams::default(), 0.25);
        let (rows, _) = sweep_rows(&[summary], 30.0);
        let expected = froude_number(2.0, 9.81, 1.0, 0.005).unwrap();
        assert!((rows[0].froude.unwrap() - expected).abs() < 1e-9 * expected);
    }

    #[test]
    #[allow(clippy::unwrap_used)]
    fn a_reduced_sessions_bed_density_is_read_under_its_new_and_its_old_key() {
        let tmp = tempfile::tempdir().unwrap();
        let density = |key: &str| {
            let reduced: toml::Table = toml::from_str(&format!("{key} = 2.5")).unwrap();
            let mut description = toml::Table::new();
            description.insert("reduced".into(), toml::Value::Table(reduced));
            let source = Source {
                kind: SourceKind::Reduced,
                name: "t".into(),
                description,
            };
            let session = one_rotation_session(
                &tmp.path().join(key),
                source,
                (0.5, None),
                vec![0.0; 2],
                None,
            );
            bed_density_kg_m2(&session)
        };
        assert_eq!(density("bed_density_kg_m2"), Some(2.5));
        assert_eq!(density("bed_density_kg_per_m"), Some(2.5));
        assert_eq!(density("some_other_key"), None);
    }

    #[test]
    fn uneven_profiles_are_interpolated_and_shifted_grids_kept() {
        let c = 1.0;
        let n = 8;
        // Uneven: every other sample nudged.
        let x: Vec<f64> = (0..n)
            .map(|i| (i as f64 + 0.3 * (i % 2) as f64) / n as f64)
            .collect();
        let h: Vec<f64> = x.clone(); // a ramp, wrapping at 1
        let (g, origin) = even_grid(&x, &h, c);
        assert_eq!(origin, 0.0);
        for (i, v) in g.iter().enumerate() {
            assert!((v - i as f64 / n as f64).abs() < 1e-12, "{i}: {v}");
        }
        // Evenly spaced from half a bin: kept, with its origin.
        let centres: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) / n as f64).collect();
        let (g, origin) = even_grid(&centres, &h, c);
        assert_eq!(g, h);
        assert!((origin - 0.5 / n as f64).abs() < 1e-15);
    }
}
