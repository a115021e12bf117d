//! `washboard import`: profiles recorded elsewhere become a session.

use std::path::PathBuf;

use anyhow::Context;
use clap::ValueEnum;
use washboard_session::import::{self, ColumnRef, HeightUnit, ImportOptions, PositionUnit};

/// Turn bed profiles from CSV, TSV, whitespace-separated text or Parquet
/// into a session.
///
/// Each file holds positions along the track and bed heights. A file with
/// a `rotation` column may hold many rotations; a file without one is one
/// rotation, and several such files become successive rotations (numbered
/// 0, 1, ... or by --rotations). Columns are chosen by header name or by
/// 0-based index. The track length comes from --circumference-m, or is
/// inferred from evenly spaced positions (and said so). Nothing is written
/// unless every row of every file is good.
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
    /// Track length; needed for angles, else inferred from even spacing.
    #[arg(long)]
    circumference_m: Option<f64>,
    /// Rotation numbers of the files, comma-separated (e.g. `5,80`).
    #[arg(long, value_delimiter = ',')]
    rotations: Option<Vec<u32>>,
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
    };
    let (meta, imported) = import::import(&args.files, &opts, &args.output, args.force)
        .with_context(|| format!("importing into {}", args.output.display()))?;
    for note in &imported.notes {
        eprintln!("note: {note}");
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
