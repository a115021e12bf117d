//! `washboard run`: record a session from a rig (physical or emulated).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, bail};
use washboard_analysis::{AnalysisParams, Profile, RotationAnalyzer};
use washboard_rig::emulator::Emulator;
use washboard_rig::recorder::{self, LiveStatus, PortPaths, RecordOptions};
use washboard_session::{RigConfig, RigKind, Rotation, Status};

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
    /// Print the session written (path, id, status, source, rotations) as
    /// JSON on stdout; the human lines go to stderr.
    #[arg(long)]
    json: bool,
}

/// Every option either applies to this kind of file or is refused, with
/// what applies instead: an option that is silently ignored runs
/// something other than what was asked.
fn refuse_what_does_not_apply(args: &Args, kind: RigKind) -> anyhow::Result<()> {
    let file = args.rig.display();
    if args.rotations == Some(0) {
        bail!("--rotations 0 records nothing: give at least 1");
    }
    if args.passes == Some(0) {
        bail!("--passes 0 runs nothing: give at least 1");
    }
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--duration {d} must be a positive number of seconds");
    }
    let simulated = matches!(kind, RigKind::Dem | RigKind::Reduced);
    let what = match kind {
        RigKind::Dem => "a DEM scene",
        RigKind::Reduced => "a reduced-model scene",
        RigKind::Physical => "a physical rig",
        RigKind::Emulated => "the emulated rig",
    };
    if simulated {
        for (flag, given) in [
            ("--rotations", args.rotations.is_some()),
            ("--duration", args.duration.is_some()),
        ] {
            if given {
                bail!(
                    "{file}: {flag} applies to rigs (physical or emulated); {what} runs in passes \
                     of the wheel: give --passes N (or `passes` in the scene){}",
                    if kind == RigKind::Dem {
                        ", or `duration_s` in the scene for a run without a wheel"
                    } else {
                        ""
                    }
                );
            }
        }
        for (flag, given) in [
            ("--arm-port", args.arm_port.is_some()),
            ("--profiler-port", args.profiler_port.is_some()),
            ("--speedup", args.speedup.is_some()),
        ] {
            if given {
                bail!("{file}: {flag} applies to rigs (physical or emulated), not to {what}");
            }
        }
    } else if args.passes.is_some() {
        bail!(
            "{file}: --passes applies to DEM and reduced-model scenes only; {what} stops after \
             --rotations N or --duration S"
        );
    }
    if kind == RigKind::Physical && args.speedup.is_some() {
        bail!(
            "{file}: --speedup applies to the emulated rig only; a physical rig runs in real time"
        );
    }
    if args.resume && kind != RigKind::Dem {
        bail!("{file}: --resume applies to DEM scenes only");
    }
    Ok(())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.json {
        super::stdout_is_json();
    }
    let output = args.output.clone();
    let json = args.json;
    let result = run_kind(args);
    if json && result.is_ok() {
        print_session_json(&output)?;
    }
    result
}

/// The session a run wrote, as `--json` prints it.
fn print_session_json(dir: &Path) -> anyhow::Result<()> {
    let meta = washboard_session::read_meta(dir)?;
    let rotations = washboard_session::Session::count_rotations(dir)?;
    let v = serde_json::json!({
        "session": dir.display().to_string(),
        "id": meta.id,
        "status": meta.status.as_str(),
        "source_kind": meta.source.kind.as_str(),
        "source_name": meta.source.name,
        "rotations": rotations,
        "circumference_m": meta.run.circumference_m,
    });
    println!("{}", serde_json::to_string_pretty(&v)?);
    Ok(())
}

fn run_kind(args: Args) -> anyhow::Result<()> {
    let rig = RigConfig::load(&args.rig)?;
    refuse_what_does_not_apply(&args, rig.kind)?;
    if rig.kind == RigKind::Dem {
        let opts = super::run_dem::DemOptions {
            passes: args.passes,
            resume: args.resume,
            quiet: args.quiet,
        };
        let in_passes = args.passes.is_some()
            || args.resume
            || rig.dem.as_ref().is_some_and(|d| d.duration_s.is_none());
        on_ctrl_c_say_how_to_continue(&args.rig, &args.output, in_passes)?;
        if args.resume {
            return super::run_dem::run(&rig, &args.rig, &args.output, &opts);
        }
        if !args.force
            && args
                .output
                .join(washboard_session::layout::CHECKPOINT)
                .is_file()
        {
            bail!(
                "{} already exists and holds a DEM run with a checkpoint: continue it with\n  \
                 washboard run {} -o {} --resume\n(add --passes N to extend it; --force \
                 discards it and starts again)",
                args.output.display(),
                args.rig.display(),
                args.output.display()
            );
        }
        let previous = set_aside(&args.output, args.force)?;
        let result = super::run_dem::run(&rig, &args.rig, &args.output, &opts);
        settle_previous(previous, &args.output, result.is_ok())?;
        return result;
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
                arm_from: format!("{} [ports.arm]", args.rig.display()),
                profiler_from: format!("{} [ports.profiler]", args.rig.display()),
            };
            if let Some(p) = &args.arm_port {
                paths.arm.path = p.clone();
                paths.arm_from = "--arm-port".into();
            }
            if let Some(p) = &args.profiler_port {
                paths.profiler.path = p.clone();
                paths.profiler_from = "--profiler-port".into();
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
                (Some(a), Some(p)) => PortPaths {
                    arm_from: "--arm-port".into(),
                    profiler_from: "--profiler-port".into(),
                    ..PortPaths::at(a, p)
                },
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
    let mut live = LiveLine::new(args.rotations, args.duration);
    let result = recorder::record(&rig, &ports, &args.output, &options, |status, rotation| {
        if !quiet {
            live.show(status, rotation, circumference, &mut analyzer, &params);
        }
    });
    if !quiet {
        live.finish();
    }
    if let Some((e, dir)) = emulator {
        e.stop()
            .map_err(anyhow::Error::msg)
            .context("stopping the emulated rig")?;
        let _ = std::fs::remove_dir(dir);
    }
    let outcome = result.with_context(|| format!("recording {}", args.output.display()))?;
    super::say_result(format_args!(
        "wrote session {} to {}: {} rotations, status {}, {} dropped frames, {} bad frames",
        outcome.meta.id,
        args.output.display(),
        outcome.rotations,
        outcome.meta.status.as_str(),
        outcome.dropped_frames,
        outcome.bad_frames
    ));
    if outcome.meta.status == Status::Aborted {
        eprintln!(
            "stopped: the {} rotations recorded are kept in {}; a recording does not resume, \
             record on into a new session with\n  washboard run {} -o NEW_SESSION",
            outcome.rotations,
            args.output.display(),
            args.rig.display()
        );
    }
    Ok(())
}

/// Ctrl-C ends a DEM run at once (a pass can take minutes, and the
/// journal and checkpoint are safe at any byte), after saying what was
/// kept and the exact command that continues: `--resume` for a run
/// counted in passes, `washboard recover` for a run over a duration.
fn on_ctrl_c_say_how_to_continue(scene: &Path, out: &Path, in_passes: bool) -> anyhow::Result<()> {
    let message = if in_passes {
        format!(
            "\ninterrupted: {out} keeps every completed pass and the checkpoint after the last; \
             continue with\n  washboard run {scene} -o {out} --resume",
            out = out.display(),
            scene = scene.display()
        )
    } else {
        format!(
            "\ninterrupted: {out} keeps every profile and snapshot written (status recording); \
             close it with\n  washboard recover {out}",
            out = out.display()
        )
    };
    ctrlc::set_handler(move || {
        eprintln!("{message}");
        std::process::exit(130);
    })
    .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C handler: {e}"))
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

/// The recorder's live line: on a terminal redrawn in place after every
/// rotation; in a log (stderr not a terminal) a plain line at the
/// progress interval. Both say what is done of what and the time left.
struct LiveLine {
    terminal: bool,
    interval: std::time::Duration,
    last: Option<std::time::Instant>,
    rotations: Option<u32>,
    duration_s: Option<f64>,
}

impl LiveLine {
    fn new(rotations: Option<u32>, duration_s: Option<f64>) -> LiveLine {
        LiveLine {
            terminal: crate::progress::stderr_is_terminal(),
            interval: crate::progress::log_interval(),
            last: None,
            rotations,
            duration_s,
        }
    }

    /// `12/40 rotations`, and the time left, as far as the stop is known.
    fn done_and_left(&self, status: &LiveStatus) -> (String, String) {
        use crate::progress::format_duration;
        let written = status.rotations_written;
        let per_rotation_s = status.elapsed_s / written.max(1) as f64;
        match (self.rotations, self.duration_s) {
            (Some(n), _) => (
                format!("{written}/{n} rotations"),
                format!(
                    "ETA {}",
                    format_duration(n.saturating_sub(written as u32) as f64 * per_rotation_s)
                ),
            ),
            (None, Some(d)) => (
                format!("{written} rotations"),
                format!("ETA {}", format_duration(d - status.elapsed_s)),
            ),
            (None, None) => (
                format!("{written} rotations"),
                format!("{} so far, until Ctrl-C", format_duration(status.elapsed_s)),
            ),
        }
    }

    fn show(
        &mut self,
        status: &LiveStatus,
        rotation: &Rotation,
        circumference_m: f64,
        analyzer: &mut RotationAnalyzer,
        params: &AnalysisParams,
    ) {
        let now = std::time::Instant::now();
        if !self.terminal
            && self
                .last
                .is_some_and(|t| now.duration_since(t) < self.interval)
        {
            return;
        }
        self.last = Some(now);
        let metrics = analyzer.analyze(
            &Profile::new(&rotation.profile.height_m, circumference_m),
            params,
        );
        let ripples = match (metrics.pattern, metrics.ripple_count, metrics.amplitude_m) {
            (true, Some(n), Some(a)) => format!("{n} ripples, {:.1} mm", a * 1e3),
            _ => "flat".to_string(),
        };
        let (done, left) = self.done_and_left(status);
        let line = format!(
            "rotation {:>5} | {done} | {left} | {:.3} m/s | dropped {} | bad {} | {ripples}",
            status.rotation, status.speed_m_s, status.dropped_frames, status.bad_frames
        );
        if self.terminal {
            eprint!("\r{line}      ");
        } else {
            eprintln!("{line}");
        }
        let _ = std::io::stderr().flush();
    }

    /// Ends the redrawn line (a log has none open).
    fn finish(&self) {
        if self.terminal {
            eprintln!();
        }
    }
}
