//! `washboard import`: profiles recorded elsewhere become a session.

use std::path::PathBuf;

use anyhow::Context;
use clap::ValueEnum;
use washboard_session::import::{
    self, ColumnRef, HeightUnit, ImportOptions, MetaEntry, PositionUnit, RunConditions,
};

/// Turn bed profiles from CSV, TSV, whitespace-separated text, Parquet or
/// a spreadsheet (.xlsx, .xlsm, .xlsb, .xls, .ods) into a session.
///
/// Each file holds positions along the track and bed heights. A file with
/// a `rotation` column may hold many rotations; a file without one is one
/// rotation, and several such files become successive rotations (numbered
/// 0, 1, ... or by --rotations). Columns are chosen by header name or by
/// 0-based index (in a spreadsheet, column A is 0); a spreadsheet is read
/// from its first sheet unless --sheet names another.
///
/// The track length comes from --circumference-m, or is inferred as the
/// span of a rotation's positions plus their median step (and said so).
/// Each rotation is then put on the track as the analysis needs it:
///
/// - Positions must run one way along a rotation (increasing, or all
///   decreasing, which is read in reverse). Positions that turn back are
///   refused, naming the file and line, unless --sort sorts them.
///
/// - Overlap: positions from one circumference past the first on (a
///   profiler that runs on past its trigger and sees the start again) are
///   dropped, with a warning giving how far in mm and how many samples.
///   More than 5 % of a circumference past is refused.
///
/// - Uneven steps (an encoder-triggered profiler writing 0.26 and 0.39 mm
///   steps): heights are resampled onto as many evenly spaced positions,
///   x_i = i C / N, by periodic linear interpolation, with a warning giving
///   the smallest and largest step. Evenly spaced positions are kept as
///   they are.
///
/// Warnings go to stderr and into the session's event log. How the run
/// was made (--speed-m-s, --wheel-mass-kg, --bed-density-kg-m3 or -kg-m2,
/// ...) goes into session.toml's [run], the fields a recorded run fills,
/// so that `washboard analyze` over several imports gives the critical
/// speed, the bifurcation and the Froude collapse; --meta KEY=VALUE keeps
/// anything else under [run.meta]. Nothing is written unless every row of
/// every file is good.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input files, in rotation order.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Session directory to create.
    #[arg(short, long)]
    output: PathBuf,
    /// Column with the rotation number (name or 0-based index). Default:
    /// `rotation` if the file has it, else one rotation per file.
    #[arg(long)]
    rotation_col: Option<ColumnRef>,
    /// Column with the position along the track.
    #[arg(long, default_value = "x_m")]
    x_col: ColumnRef,
    /// Column with the bed height.
    #[arg(long, default_value = "height_m")]
    height_col: ColumnRef,
    /// Unit of the position column: a length (m, mm) or an angle (deg, rad).
    #[arg(long, value_enum, default_value_t = XUnit::M)]
    x_unit: XUnit,
    /// Unit of the height column.
    #[arg(long, value_enum, default_value_t = HUnit::M)]
    height_unit: HUnit,
    /// Track length, m; needed for angles, else inferred as the span of
    /// the positions plus their median step.
    #[arg(long)]
    circumference_m: Option<f64>,
    /// Rotation numbers of the files, comma-separated (e.g. `5,80`).
    #[arg(long, value_delimiter = ',')]
    rotations: Option<Vec<u32>>,
    /// Sheet of spreadsheet files: a sheet's name, else a 0-based index.
    /// Default: the first sheet.
    #[arg(long, value_name = "NAME_OR_INDEX")]
    sheet: Option<String>,
    /// Sort each rotation's positions instead of refusing positions that
    /// turn back (repeated positions are refused all the same).
    #[arg(long)]
    sort: bool,
    /// Bed speed under the wheel during the run, m/s.
    #[arg(long, help_heading = "Run conditions")]
    speed_m_s: Option<f64>,
    /// Table rotation rate, 1/s; gives the speed (rate times
    /// circumference) when --speed-m-s is not given.
    #[arg(long, help_heading = "Run conditions")]
    rotation_hz: Option<f64>,
    /// Wheel mass, kg.
    #[arg(long, help_heading = "Run conditions")]
    wheel_mass_kg: Option<f64>,
    /// Wheel diameter, m.
    #[arg(long, help_heading = "Run conditions")]
    wheel_diameter_m: Option<f64>,
    /// Wheel width across the track, m; turns --bed-density-kg-m3 into the
    /// 2D density (default for that: the paper's 0.02 m).
    #[arg(long, help_heading = "Run conditions")]
    wheel_width_m: Option<f64>,
    /// The paper's 2D bed density, kg/m^2 (3D density times wheel width),
    /// used by the Froude number.
    #[arg(
        long,
        help_heading = "Run conditions",
        conflicts_with = "bed_density_kg_m3"
    )]
    bed_density_kg_m2: Option<f64>,
    /// The bed's 3D (bulk) density, kg/m^3; stored, and times the wheel
    /// width as the 2D density.
    #[arg(long, help_heading = "Run conditions")]
    bed_density_kg_m3: Option<f64>,
    /// Anything else about the run, kept in session.toml under
    /// [run.meta] (numbers and true/false as such, else text); repeat
    /// for several.
    #[arg(long, value_name = "KEY=VALUE", help_heading = "Run conditions")]
    meta: Vec<MetaEntry>,
    /// Replace OUTPUT if it is an existing session directory.
    #[arg(long)]
    force: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum XUnit {
    M,
    Mm,
    Deg,
    Rad,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum HUnit {
    M,
    Mm,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let opts = ImportOptions {
        rotation_col: args.rotation_col,
        x_col: args.x_col,
        height_col: args.height_col,
        x_unit: match args.x_unit {
            XUnit::M => PositionUnit::M,
            XUnit::Mm => PositionUnit::Mm,
            XUnit::Deg => PositionUnit::Deg,
            XUnit::Rad => PositionUnit::Rad,
        },
        height_unit: match args.height_unit {
            HUnit::M => HeightUnit::M,
            HUnit::Mm => HeightUnit::Mm,
        },
        circumference_m: args.circumference_m,
        rotations: args.rotations,
        sheet: args.sheet,
        sort: args.sort,
        conditions: RunConditions {
            speed_m_s: args.speed_m_s,
            rotation_hz: args.rotation_hz,
            wheel_mass_kg: args.wheel_mass_kg,
            wheel_diameter_m: args.wheel_diameter_m,
            wheel_width_m: args.wheel_width_m,
            bed_density_kg_m2: args.bed_density_kg_m2,
            bed_density_kg_m3: args.bed_density_kg_m3,
            meta: args.meta,
        },
    };
    let (meta, imported) = import::import(&args.files, &opts, &args.output, args.force)
        .with_context(|| format!("importing into {}", args.output.display()))?;
    for note in &imported.notes {
        eprintln!("{note}");
    }
    let samples: usize = imported.rotations.iter().map(|r| r.profile.x_m.len()).sum();
    println!(
        "wrote session {} to {}: {} rotations, {samples} samples, track {:.1} mm",
        meta.id,
        args.output.display(),
        imported.rotations.len(),
        imported.circumference_m * 1e3
    );
    Ok(())
}
