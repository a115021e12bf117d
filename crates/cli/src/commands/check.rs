//! `washboard check`: validate rig and scene files.

use std::path::PathBuf;

use washboard_session::RigConfig;

/// Check rig and scene descriptions (rig-config/*.toml) against the
/// schema: unknown keys, wrong types, out-of-range values and missing
/// sections are reported with file, line and key.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig or scene files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut failed = 0;
    for file in &args.files {
        match RigConfig::load(file) {
            Ok(config) => println!(
                "ok   {}: {} `{}`{}",
                file.display(),
                config.kind.as_str(),
                config.name,
                config
                    .circumference_m()
                    .map(|c| format!(", track {:.1} mm", c * 1e3))
                    .unwrap_or_default()
            ),
            Err(e) => {
                failed += 1;
                eprintln!("FAIL {e}");
            }
        }
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} files failed the check", args.files.len());
    }
    Ok(())
}
