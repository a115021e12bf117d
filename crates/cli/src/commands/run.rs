//! `washboard run`: record a session from a rig (physical or emulated).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use washboard_analysis::{AnalysisParams, Profile, RotationAnalyzer};
use washboard_rig::emulator::Emulator;
use washboard_rig::recorder::{self, LiveStatus, PortPaths, RecordOptions};
use washboard_session::{RigConfig, RigKind, Rotation};

/// Record a session from the rig a rig file describes.
///
/// For a physical rig, the serial ports of the file are opened; for the
/// emulated rig, the emulator is started on pseudo-terminals and recorded
/// from, in one command. Every complete rotation is appended to the
/// session as it ends; a live line shows rotation, speed, dropped frames
/// and the ripple count and amplitude. Ctrl-C stops cleanly (status
/// `aborted`, everything recorded kept). A port that disappears is
/// reopened by path; the gap goes into the event log.
///
/// A DEM scene (kind `dem`) with a wheel runs pass after pass
/// (`--passes N` or the scene's `passes`): one rotation per pass with the
/// bed profile at its end and the wheel track, grain snapshots every
/// `snapshot_every_passes`, a checkpoint after every pass; a run killed
/// at any moment continues with `--resume` (same scene, same OUTPUT) into
/// the same session, and a finished one is extended by `--resume` with a
/// larger `--passes` (it keeps its last checkpoint). A DEM scene without passes runs for its `duration_s`
/// (grain snapshots every `snapshot_interval_s`, surface profiles as
/// rotations).
///
/// A reduced-model scene (kind `reduced`) runs its `passes` (or
/// `--passes`) with a progress bar: each pass of the wheel is a rotation
/// of the session (bed profile, wheel track, speed, start time). Ctrl-C
/// stops after the current pass, status `aborted`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig file (rig-config/*.toml).
    rig: PathBuf,
    /// Session directory to create.
    #[arg(short, long)]
    output: PathBuf,
    /// Stop after this many complete rotations.
    #[arg(long, conflicts_with = "duration")]
    rotations: Option<u32>,
    /// Stop after this many seconds.
    #[arg(long)]
    duration: Option<f64>,
    /// DEM and reduced-model scenes: passes of the wheel (overrides the
    /// scene's `passes`).
    #[arg(long, conflicts_with_all = ["rotations", "duration"])]
    passes: Option<u32>,
    /// DEM scenes: continue the session at OUTPUT from its last checkpoint
    /// (after a kill or a crash), with the same scene file; with a larger
    /// `--passes`, extend a finished run to that many passes.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Use this arm/trigger port instead of the rig file's.
    #[arg(long)]
    arm_port: Option<PathBuf>,
    /// Use this profiler port instead of the rig file's.
    #[arg(long)]
    profiler_port: Option<PathBuf>,
    /// Emulated rig only: emulated seconds per wall-clock second
    /// (overrides the file's `speedup`).
    #[arg(long)]
    speedup: Option<f64>,
    /// Replace OUTPUT if it is an existing session directory.
    #[arg(long)]
    force: bool,
    /// No live status line.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let rig = RigConfig::load(&args.rig)?;
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--duration {d} must be a positive number of seconds");
    }
    if rig.kind == RigKind::Dem {
        let opts = super::run_dem::DemOptions {
            passes: args.passes,
            resume: args.resume,
            quiet: args.quiet,
        };
        if args.resume {
            return super::run_dem::run(&rig, &args.rig, &args.output, &opts);
        }
        let previous = set_aside(&args.output, args.force)?;
        // Ctrl-C ends a DEM run at once; the journal keeps every profile
        // and snapshot written; `--resume` continues a run counted in
        // passes, `washboard recover` closes any run.
        let result = super::run_dem::run(&rig, &args.rig, &args.output, &opts);
        settle_previous(previous, &args.output, result.is_ok())?;
        return result;
    }
    if args.resume {
        bail!(
            "{}: --resume applies to DEM scenes only",
            args.rig.display()
        );
    }
    if args.passes.is_some() && rig.kind != RigKind::Reduced {
        bail!(
            "{}: --passes applies to DEM and reduced-model scenes only",
            args.rig.display()
        );
    }
    let previous = set_aside(&args.output, args.force)?;
    let result = if rig.kind == RigKind::Reduced {
        super::run_reduced::run(&rig, &args.rig, &args.output, args.passes, args.quiet)
    } else {
        record_rig(&args, rig)
    };
    settle_previous(previous, &args.output, result.is_ok())?;
    result
}

fn record_rig(args: &Args, mut rig: RigConfig) -> anyhow::Result<()> {
    let stop = super::stop_on_ctrl_c()?;
    let options = RecordOptions {
        rotations: args.rotations,
        duration_s: args.duration,
        stop,
        command_timeout: Duration::from_secs(1),
    };
    let mut emulator = None;
    let ports = match rig.kind {
        RigKind::Physical => {
            let ports = rig
                .ports
                .clone()
                .context("the rig file has no [ports] section")?;
            let mut paths = PortPaths {
                arm: ports.arm,
                profiler: ports.profiler,
                shared: false,
            };
            if let Some(p) = &args.arm_port {
                paths.arm.path = p.clone();
            }
            if let Some(p) = &args.profiler_port {
                paths.profiler.path = p.clone();
            }
            paths
        }
        RigKind::Emulated => {
            if let (Some(speedup), Some(e)) = (args.speedup, rig.emulator.as_mut()) {
                if !(speedup.is_finite() && speedup > 0.0) {
                    bail!("--speedup {speedup} must be a positive number");
                }
                e.speedup = speedup;
            }
            match (&args.arm_port, &args.profiler_port) {
                (Some(a), Some(p)) => PortPaths::at(a, p),
                (None, None) => {
                    let dir = std::env::temp_dir()
                        .join(format!("washboard-emulator-{}", std::process::id()));
                    let e = Emulator::start(&rig, &dir)
                        .map_err(anyhow::Error::msg)
                        .context("starting the emulated rig")?;
                    let paths = PortPaths::at(&e.arm_path, &e.profiler_path);
                    if !args.quiet {
                        eprintln!(
                            "emulated rig on {} (arm) and {} (profiler)",
                            e.arm_path.display(),
                            e.profiler_path.display()
                        );
                    }
                    emulator = Some((e, dir));
                    paths
                }
                _ => bail!("give both --arm-port and --profiler-port, or neither"),
            }
        }
        RigKind::Dem => bail!("DEM scenes are run before the rig set-up (internal error)"),
        RigKind::Reduced => bail!("reduced scenes are run before the rig set-up (internal error)"),
    };
    let circumference = rig.circumference_m().unwrap_or(1.0);
    let mut analyzer = RotationAnalyzer::new();
    let params = AnalysisParams::default();
    let quiet = args.quiet;
    let result = recorder::record(&rig, &ports, &args.output, &options, |status, rotation| {
        if !quiet {
            live_line(status, rotation, circumference, &mut analyzer, &params);
        }
    });
    if !quiet {
        eprintln!();
    }
    if let Some((e, dir)) = emulator {
        e.stop()
            .map_err(anyhow::Error::msg)
            .context("stopping the emulated rig")?;
        let _ = std::fs::remove_dir(dir);
    }
    let outcome = result.with_context(|| format!("recording {}", args.output.display()))?;
    println!(
        "wrote session {} to {}: {} rotations, status {}, {} dropped frames, {} bad frames",
        outcome.meta.id,
        args.output.display(),
        outcome.rotations,
        outcome.meta.status.as_str(),
        outcome.dropped_frames,
        outcome.bad_frames
    );
    Ok(())
}

/// With `--force`, an old session at `out` is moved aside (never deleted
/// before the new run has succeeded); anything else in the way is refused.
fn set_aside(out: &Path, force: bool) -> anyhow::Result<Option<PathBuf>> {
    if !washboard_session::store::check_replaceable(out, force)? {
        return Ok(None);
    }
    let name = out
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("session");
    let aside = out.with_file_name(format!(".{name}.replaced-{}", std::process::id()));
    std::fs::rename(out, &aside).with_context(|| format!("moving {} aside", out.display()))?;
    Ok(Some(aside))
}

/// After the run: the old session goes if the new one succeeded, and
/// comes back if the run failed before writing anything.
fn settle_previous(previous: Option<PathBuf>, out: &Path, succeeded: bool) -> anyhow::Result<()> {
    let Some(old) = previous else {
        return Ok(());
    };
    if succeeded {
        std::fs::remove_dir_all(&old)
            .with_context(|| format!("removing the replaced session {}", old.display()))
    } else if !out.exists() {
        std::fs::rename(&old, out).with_context(|| format!("restoring {}", out.display()))
    } else {
        eprintln!(
            "note: the session this run was to replace is kept at {}",
            old.display()
        );
        Ok(())
    }
}

fn live_line(
    status: &LiveStatus,
    rotation: &Rotation,
    circumference_m: f64,
    analyzer: &mut RotationAnalyzer,
    params: &AnalysisParams,
) {
    let metrics = analyzer.analyze(
        &Profile::new(&rotation.profile.height_m, circumference_m),
        params,
    );
    let ripples = match (metrics.pattern, metrics.ripple_count, metrics.amplitude_m) {
        (true, Some(n), Some(a)) => format!("{n} ripples, {:.1} mm", a * 1e3),
        _ => "flat".to_string(),
    };
    eprint!(
        "\rrotation {:>5} | {:.3} m/s | dropped {} | bad {} | {ripples}      ",
        status.rotation, status.speed_m_s, status.dropped_frames, status.bad_frames
    );
    let _ = std::io::stderr().flush();
}
