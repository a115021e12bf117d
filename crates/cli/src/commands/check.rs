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
    /// Print one JSON object per file (`file`, `ok`, `kind`, `name`,
    /// `circumference_m`, or `error`) as a JSON array.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let mut failed = 0;
    let mut rows = Vec::new();
    for file in &args.files {
        match RigConfig::load(file) {
            Ok(config) => {
                if args.json {
                    rows.push(serde_json::json!({
                        "file": file.display().to_string(),
                        "ok": true,
                        "kind": config.kind.as_str(),
                        "name": config.name,
                        "circumference_m": config.circumference_m(),
                    }));
                } else {
                    println!(
                        "ok   {}: {} `{}`{}",
                        file.display(),
                        config.kind.as_str(),
                        config.name,
                        config
                            .circumference_m()
                            .map(|c| format!(", track {:.1} mm", c * 1e3))
                            .unwrap_or_default()
                    );
                }
            }
            Err(e) => {
                failed += 1;
                if args.json {
                    rows.push(serde_json::json!({
                        "file": file.display().to_string(),
                        "ok": false,
                        "error": e.to_string(),
                    }));
                } else {
                    eprintln!("FAIL {e}");
                }
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} files failed the check", args.files.len());
    }
    Ok(())
}
