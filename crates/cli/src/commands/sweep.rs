//! `washboard sweep`: parameter scans of a scene, run locally by a bounded
//! pool of `washboard run` processes or emitted as a Slurm job array, and
//! collected into one table with the cross-session analysis.
//!
//! A sweep directory holds `sweep.toml` (the spec that last ran there, the
//! base scene, the swept keys and the names of every run made there; specs
//! of one scene and keys may share a directory) and one directory per run
//! under `runs/`: its `scene.toml` (the
//! base scene with the run's values, reproducible alone), `run.toml` (its
//! parameters and the options of `washboard run`), `log.txt` (the run's
//! output) and `session/`. Whether a run is done is read off its
//! session's status, so a sweep started again skips what is complete and
//! redoes what was left half-written.

use std::collections::VecDeque;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::sync::{Mutex, mpsc};

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use washboard_session::{RigConfig, Session, SessionMeta, Status};

use super::sweep_spec::{Plan, RunOptions, describe};

/// Run a scene over a grid or list of parameter sets and seeds.
///
/// SPEC is a TOML file: `scene` (the base scene, relative to the spec),
/// `[grid]` lists of values for dotted scene keys (every combination
/// runs, e.g. `table.rotation_hz = [0.3, 0.4]`), `[[set]]` tables of
/// explicit values (each crossed with the grid), `seeds` (each parameter
/// set once per seed), `[run]` options of `washboard run` (`rotations`,
/// `duration_s`) and `[slurm]` resources (`time`, `cpus_per_task`, `mem`,
/// `partition`, `account`, `max_parallel`, `extra`). Every run's scene is
/// checked before anything runs; a bad value is an error naming the
/// spec's line.
///
/// Runs go to OUTPUT/runs/NAME (scene.toml, run.toml, log.txt, session/),
/// at most -j at a time, with a progress bar over the whole sweep.
/// Complete sessions are skipped, and so are `washboard recover`ed ones
/// that hold every pass asked, so a sweep run again resumes; a session
/// left `recording` by a DEM run that died after a checkpoint continues
/// from it (`run --resume`); any other half-written session (`recording`
/// without a checkpoint, `aborted` by Ctrl-C) is redone; a DEM run that
/// blew up (`aborted` with `blowup.bin`) would blow up again, and is
/// reported, not redone. Raising `[run] passes` and running the sweep
/// again extends every shorter run: a DEM run from the checkpoint it kept
/// (`run --resume --passes M`, into the tables a run of M passes writes),
/// a run without one (a reduced-model run) is redone. A failed run is reported with
/// its parameters and log, the others go on, and the exit status is 1.
/// Another spec of the same base scene and keys (a copy with other seeds
/// or values) may sweep into the same OUTPUT: its runs join the index, and
/// `sweep collect` finds them all; a spec of another scene or other keys is
/// refused there.
///
/// `--emit slurm DIR` prepares the same run directories in DIR and writes
/// DIR/sweep.sbatch, a job array with one task per run, for `sbatch`.
/// `washboard sweep collect DIR` then gathers the sessions into one table.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    command: Option<SweepCommand>,
    /// Sweep spec (TOML).
    #[arg(required = true)]
    spec: Option<PathBuf>,
    /// Sweep directory. Default: the spec's `output`, else a directory
    /// named after the spec, beside it.
    #[arg(short, long, conflicts_with = "emit")]
    output: Option<PathBuf>,
    /// Runs at once. Default: one per core.
    #[arg(short, long, conflicts_with = "emit")]
    jobs: Option<usize>,
    /// Write a batch script instead of running: `--emit slurm DIR`.
    #[arg(long, num_args = 2, value_names = ["FORMAT", "DIR"])]
    emit: Option<Vec<String>>,
    /// With --emit: the washboard binary the tasks call. Default: this
    /// one (it must be reachable from the compute nodes).
    #[arg(long, requires = "emit")]
    washboard: Option<PathBuf>,
    /// Check the spec and list the runs, without running anything.
    #[arg(long)]
    dry_run: bool,
}

#[derive(Debug, clap::Subcommand)]
enum SweepCommand {
    Collect(super::sweep_collect::Args),
    /// Run one run directory of a sweep (what each Slurm array task does).
    #[command(hide = true)]
    Task {
        /// A run directory: OUTPUT/runs/NAME.
        run_dir: PathBuf,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Some(SweepCommand::Collect(c)) => return super::sweep_collect::run(c),
        Some(SweepCommand::Task { run_dir }) => return task(&run_dir),
        None => {}
    }
    let Some(spec) = &args.spec else {
        bail!("give a sweep spec, or `collect DIR`");
    };
    let plan = Plan::load(spec)?;
    if args.dry_run {
        println!("{} runs of {}:", plan.runs.len(), plan.scene_path.display());
        for r in &plan.runs {
            println!("  {:<40} {}", r.name, describe(&r.parameters));
        }
        return Ok(());
    }
    if let Some(emit) = &args.emit {
        let [format, dir] = emit.as_slice() else {
            bail!("--emit takes a format and a directory: --emit slurm DIR");
        };
        if format != "slurm" {
            bail!("--emit {format}: the only batch format is `slurm`");
        }
        let dir = PathBuf::from(dir);
        let exe = match &args.washboard {
            Some(p) => std::path::absolute(p)?,
            None => std::env::current_exe().context("finding the washboard binary")?,
        };
        let runs = prepare(&plan, &dir)?;
        let script = super::sweep_slurm::write_script(&plan, &dir, &runs, &exe)?;
        println!(
            "wrote {} ({} array tasks, one per run)\nsubmit with: sbatch {}\nthen: washboard sweep collect {}",
            script.display(),
            runs.len(),
            script.display(),
            dir.display()
        );
        return Ok(());
    }
    let dir = match (&args.output, &plan.output) {
        (Some(o), _) => o.clone(),
        (None, Some(o)) => o.clone(),
        (None, None) => default_output(spec),
    };
    let jobs = match args.jobs {
        Some(0) => bail!("-j 0: at least one run at a time"),
        Some(j) => j,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let runs = prepare(&plan, &dir)?;
    let exe = std::env::current_exe().context("finding the washboard binary")?;
    run_local(&plan, &dir, &runs, &exe, jobs)
}

/// `sweeps/vc.toml` -> `sweeps/vc`.
fn default_output(spec: &Path) -> PathBuf {
    let stem = spec
        .file_stem()
        .map_or("sweep".into(), |s| s.to_os_string());
    spec.with_file_name(stem)
}

/// The index of a sweep directory.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepIndex {
    /// The spec that last ran into the directory.
    pub spec: PathBuf,
    /// The base scene.
    pub scene: PathBuf,
    /// The swept keys, in column order.
    pub keys: Vec<String>,
    /// Run directory names under `runs/`: every run any spec of this
    /// scene and these keys made in the directory, in the order made.
    pub runs: Vec<String>,
}

pub const INDEX_FILE: &str = "sweep.toml";
/// Held while a sweep prepares its directory.
pub const LOCK_FILE: &str = "sweep.lock";
pub const RUNS_DIR: &str = "runs";

/// `run.toml` in a run directory.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunFile {
    pub name: String,
    /// Options of `washboard run`.
    #[serde(default)]
    pub run: RunOptions,
    /// Dotted scene key to value.
    pub parameters: toml::Table,
}

impl SweepIndex {
    pub fn load(dir: &Path) -> anyhow::Result<SweepIndex> {
        let path = dir.join(INDEX_FILE);
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "reading {} (is {} a sweep directory?)",
                path.display(),
                dir.display()
            )
        })?;
        toml::from_str(&text).with_context(|| format!("reading {}", path.display()))
    }
}

impl RunFile {
    pub fn load(run_dir: &Path) -> anyhow::Result<RunFile> {
        let path = run_dir.join("run.toml");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        toml::from_str(&text).with_context(|| format!("reading {}", path.display()))
    }
}

fn write_atomic(path: &Path, text: &str) -> anyhow::Result<()> {
    let tmp = path.with_extension("toml.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

/// Creates (or checks) every run directory and the index, before anything
/// runs. A directory holding a sweep of another scene or other keys is
/// refused, and so is a run directory whose scene differs from what the
/// spec makes now: its session belongs to another sweep. Two sweeps
/// preparing one directory at once take turns (a lock on `sweep.lock`), so
/// neither drops the other's runs from the index.
pub fn prepare(plan: &Plan, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let lock_path = dir.join(LOCK_FILE);
    let lock =
        File::create(&lock_path).with_context(|| format!("creating {}", lock_path.display()))?;
    lock.lock()
        .with_context(|| format!("locking {}", lock_path.display()))?;
    // Checked first: of the refusals, it says the most.
    let index = merged_index(plan, dir)?;
    let runs_dir = dir.join(RUNS_DIR);
    let mut out = Vec::with_capacity(plan.runs.len());
    for r in &plan.runs {
        let run_dir = runs_dir.join(&r.name);
        let scene = run_dir.join("scene.toml");
        // Compared as TOML, so the comment header (which names the spec
        // and scene as given) does not matter.
        if let Ok(old) = std::fs::read_to_string(&scene)
            && toml::from_str::<toml::Table>(&old).ok()
                != toml::from_str::<toml::Table>(&r.scene_text).ok()
        {
            bail!(
                "{} was made from a different scene or spec than {} makes now; sweep into another directory, or remove it",
                scene.display(),
                plan.spec_path.display()
            );
        }
        out.push(run_dir);
    }
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("creating {}", runs_dir.display()))?;
    for (r, run_dir) in plan.runs.iter().zip(&out) {
        std::fs::create_dir_all(run_dir)
            .with_context(|| format!("creating {}", run_dir.display()))?;
        write_atomic(&run_dir.join("scene.toml"), &r.scene_text)?;
        let file = RunFile {
            name: r.name.clone(),
            run: plan.run_options.clone(),
            parameters: r.parameters.iter().cloned().collect(),
        };
        write_atomic(&run_dir.join("run.toml"), &toml::to_string(&file)?)?;
    }
    write_atomic(&dir.join(INDEX_FILE), &toml::to_string(&index)?)?;
    Ok(out)
}

/// The index this plan leaves in `dir`. A directory that already holds a
/// sweep of the same base scene and keys (the same spec, or a copy of it
/// with other values or more passes) keeps its runs, and the plan's new
/// ones are added after them, so `sweep collect` still finds every run
/// made there. A sweep of another scene or other keys is refused: its
/// runs would not fit the index's columns.
fn merged_index(plan: &Plan, dir: &Path) -> anyhow::Result<SweepIndex> {
    let mut index = SweepIndex {
        spec: std::path::absolute(&plan.spec_path)?,
        scene: std::path::absolute(&plan.scene_path)?,
        keys: plan.keys.clone(),
        runs: plan.runs.iter().map(|r| r.name.clone()).collect(),
    };
    let path = dir.join(INDEX_FILE);
    if !path
        .try_exists()
        .with_context(|| format!("reading {}", path.display()))?
    {
        return Ok(index);
    }
    let old = SweepIndex::load(dir).with_context(|| {
        format!(
            "{} is not a readable sweep index, and it is left as it is: repair or remove it, or sweep into another directory",
            path.display()
        )
    })?;
    if !same_file(&old.scene, &index.scene) || old.keys != index.keys {
        bail!(
            "{} holds a sweep of {} over [{}] (from {}); {} sweeps {} over [{}]; sweep into another directory",
            dir.display(),
            old.scene.display(),
            old.keys.join(", "),
            old.spec.display(),
            plan.spec_path.display(),
            index.scene.display(),
            index.keys.join(", ")
        );
    }
    let new_runs = std::mem::replace(&mut index.runs, old.runs);
    for name in new_runs {
        if !index.runs.contains(&name) {
            index.runs.push(name);
        }
    }
    Ok(index)
}

/// Whether two paths name one file: `sweeps/../rig-config/x.toml` and
/// `/abs/rig-config/x.toml` do. Paths that cannot be resolved (a file
/// since removed) are compared as written.
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Where a run stands, read off its session.
#[derive(Debug, Clone, PartialEq)]
pub enum RunState {
    /// No session yet.
    Fresh,
    /// A complete session, or a recovered one with all the passes asked:
    /// nothing to do.
    Complete,
    /// A session left `recording` by a DEM run counted in passes that
    /// died after a checkpoint: continued from it (`run --resume`).
    Resumable,
    /// A closed DEM run (`complete`, or `recovered` by hand) with fewer
    /// passes than the spec now asks and the checkpoint of its last pass:
    /// extended from it (`run --resume`, which reopens the session).
    Extendable {
        /// Passes in the session.
        has: usize,
    },
    /// A session left half-written (`recording` by a writer that died,
    /// `aborted`, `recovered` from a run not counted in passes), one whose
    /// `session.toml` is unreadable, or a complete or recovered one
    /// shorter than asked with no checkpoint: redone.
    Partial(String),
    /// A DEM run stopped by a blow-up (`aborted`, its state in
    /// `blowup.bin`): the engine is deterministic, so it would stop at the
    /// same pass again; reported and left as it is.
    BlownUp,
    /// A writer holds the session's journal: another process is running it.
    Live,
}

/// The passes a run is asked for: `[run] passes`, else its scene's own
/// (`[dem] passes`, `[reduced] passes`); none for runs not counted in
/// passes (a DEM scene with `duration_s` runs for that long unless
/// `--passes` is given, whatever its `passes`).
pub fn wanted_passes(run_dir: &Path, options: &RunOptions) -> Option<u32> {
    if options.passes.is_some() {
        return options.passes;
    }
    if options.duration_s.is_some() || options.rotations.is_some() {
        return None;
    }
    let rig = RigConfig::load(&run_dir.join("scene.toml")).ok()?;
    match (rig.dem, rig.reduced) {
        (Some(dem), _) if dem.duration_s.is_some() => None,
        (Some(dem), _) => dem.passes,
        (None, Some(reduced)) => Some(reduced.passes),
        (None, None) => None,
    }
}

/// Passes (rotations) in a closed session, or None when its `session.toml`
/// or rotation table cannot be read.
fn passes_in(session: &Path) -> Option<usize> {
    Session::count_rotations(session).ok()
}

/// The state of the session in `run_dir/session`, for a run asked for
/// `wanted` passes (None: not counted in passes).
pub fn state(run_dir: &Path, wanted: Option<u32>) -> RunState {
    let session = run_dir.join("session");
    let meta_path = session.join(washboard_session::store::META_FILE);
    if !meta_path.exists() {
        return RunState::Fresh;
    }
    let meta = match std::fs::read_to_string(&meta_path)
        .map_err(|e| e.to_string())
        .and_then(|t| SessionMeta::parse(&t, &meta_path).map_err(|e| e.to_string()))
    {
        Ok(m) => m,
        Err(e) => return RunState::Partial(format!("unreadable session.toml: {e}")),
    };
    let checkpoint = session
        .join(washboard_session::layout::CHECKPOINT)
        .is_file();
    // A closed session's passes are counted off its rotation table; only
    // one that comes out short is then read whole, so that a session that
    // cannot be read (a damaged profile or wheel table) is left as it is
    // (`sweep collect` names it), never extended or redone over.
    let short = |session: &Path| -> Option<usize> {
        let want = usize::try_from(wanted?).ok()?;
        passes_in(session).filter(|&has| has < want && Session::open(session).is_ok())
    };
    match meta.status {
        // A run not counted in passes (a rig run for a duration) that was
        // recovered may have stopped anywhere: nothing tells it is whole.
        Status::Recovered if wanted.is_none() => RunState::Partial("left recovered".into()),
        // A recovered session holds every pass its journal did, grain
        // snapshots too: one with all the passes asked is as good as a
        // complete one, and redoing it would spend the run's hours again.
        Status::Complete | Status::Recovered => match short(&session) {
            None => RunState::Complete,
            Some(has) if checkpoint => RunState::Extendable { has },
            Some(has) => RunState::Partial(format!(
                "{} with {has} passes, fewer than asked, and no checkpoint to extend it from",
                meta.status.as_str()
            )),
        },
        Status::Recording => {
            let journal = session.join(washboard_session::journal::FILE_NAME);
            match File::open(&journal) {
                // The writer holds an exclusive lock while it lives.
                Ok(f) if f.try_lock().is_err() => RunState::Live,
                _ if checkpoint => RunState::Resumable,
                _ => RunState::Partial("left recording by a run that died".into()),
            }
        }
        Status::Aborted if session.join(washboard_session::layout::BLOWUP).is_file() => {
            RunState::BlownUp
        }
        other => RunState::Partial(format!("left {}", other.as_str())),
    }
}

/// The state `sweep collect` reads a run in: a complete run as it is,
/// even when the spec now asks for more passes than it has; a recovered
/// one as the sweep judges it, whole when it holds the passes its run asks.
pub fn collected_state(run_dir: &Path, options: &RunOptions) -> RunState {
    match recorded_status(run_dir) {
        Some(Status::Recovered) => state(run_dir, wanted_passes(run_dir, options)),
        _ => state(run_dir, None),
    }
}

/// The status in `run_dir/session/session.toml`, if it reads.
fn recorded_status(run_dir: &Path) -> Option<Status> {
    let path = run_dir
        .join("session")
        .join(washboard_session::store::META_FILE);
    let text = std::fs::read_to_string(&path).ok()?;
    SessionMeta::parse(&text, &path).ok().map(|m| m.status)
}

/// What happened to one run.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Already complete.
    Skipped,
    /// Ran now, from scratch, from its checkpoint, or replacing a
    /// half-written session.
    Ran(How),
    /// Another process is writing it.
    Busy,
    /// The run failed; the last line of its log says why.
    Failed { log: PathBuf, reason: String },
}

/// How a run was run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum How {
    Fresh,
    Resumed,
    /// A closed run taken on to more passes from its checkpoint.
    Extended,
    Redone,
}

/// Runs one run directory unless it is complete: `washboard run` as a
/// child process, output into `log.txt`.
pub fn execute(exe: &Path, run_dir: &Path, options: &RunOptions) -> anyhow::Result<Outcome> {
    let session = run_dir.join("session");
    let wanted = wanted_passes(run_dir, options);
    let how = match state(run_dir, wanted) {
        RunState::Complete => return Ok(Outcome::Skipped),
        RunState::Live => return Ok(Outcome::Busy),
        RunState::BlownUp => {
            return Ok(Outcome::Failed {
                log: run_dir.join("log.txt"),
                reason: format!(
                    "it blew up (session aborted, its state in {}); the engine would stop at the same pass again, so it is left as it is: change the scene (a smaller restitution_tolerance or dt_over_tc), or remove the session to run it again",
                    session.join(washboard_session::layout::BLOWUP).display()
                ),
            });
        }
        RunState::Fresh => {
            // A directory without session.toml is a run that died before
            // writing anything: nothing in it to keep.
            if session.exists() {
                std::fs::remove_dir_all(&session)
                    .with_context(|| format!("removing the empty {}", session.display()))?;
            }
            How::Fresh
        }
        RunState::Resumable => How::Resumed,
        RunState::Extendable { .. } => How::Extended,
        RunState::Partial(_) => How::Redone,
    };
    let log_path = run_dir.join("log.txt");
    let mut log =
        File::create(&log_path).with_context(|| format!("creating {}", log_path.display()))?;
    let mut outcome = run_child(exe, run_dir, options, how, &mut log, &log_path)?;
    // An extension that fails is not redone: its first passes are a
    // finished run's, and what stopped it (a blow-up in a later pass) would
    // stop a run from scratch too. A failure left `recording` with its
    // checkpoint resumes at the next sweep.
    if how == How::Resumed && matches!(outcome, Outcome::Failed { .. }) {
        // A checkpoint that cannot be continued (a scene changed under
        // it, a damaged file): the run is done again.
        writeln!(log, "washboard sweep: resuming failed; redoing the run")?;
        outcome = run_child(exe, run_dir, options, How::Redone, &mut log, &log_path)?;
    }
    Ok(outcome)
}

/// One `washboard run` of a run directory, its output appended to `log`.
fn run_child(
    exe: &Path,
    run_dir: &Path,
    options: &RunOptions,
    how: How,
    log: &mut File,
    log_path: &Path,
) -> anyhow::Result<Outcome> {
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(run_dir.join("scene.toml"))
        .arg("-o")
        .arg(run_dir.join("session"))
        .arg("--quiet")
        .args(options.args());
    match how {
        How::Fresh => {}
        How::Resumed | How::Extended => {
            cmd.arg("--resume");
        }
        // `run --force` moves the old session aside and drops it only
        // when the new one succeeded.
        How::Redone => {
            cmd.arg("--force");
        }
    }
    writeln!(log, "washboard sweep: {cmd:?}")?;
    log.flush()?;
    let status = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::from(log.try_clone()?))
        .stderr(Stdio::from(log.try_clone()?))
        .status()
        .with_context(|| format!("starting {}", exe.display()))?;
    let reason = if !status.success() {
        last_line(log_path).unwrap_or_else(|| format!("exit status {status}"))
    } else {
        match state(run_dir, wanted_passes(run_dir, options)) {
            RunState::Complete => return Ok(Outcome::Ran(how)),
            other => format!("the run ended but its session is not complete ({other:?})"),
        }
    };
    Ok(Outcome::Failed {
        log: log_path.to_path_buf(),
        reason,
    })
}

/// The last non-empty line of a log (where `washboard` prints its error).
fn last_line(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    text.lines()
        .rev()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .map(str::to_string)
}

/// `washboard sweep task RUN_DIR`: one Slurm array task.
fn task(run_dir: &Path) -> anyhow::Result<()> {
    let file = RunFile::load(run_dir)?;
    let exe = std::env::current_exe().context("finding the washboard binary")?;
    let what = describe(&file.parameters.clone().into_iter().collect::<Vec<_>>());
    match execute(&exe, run_dir, &file.run)? {
        Outcome::Skipped => println!("{}: already complete ({what})", file.name),
        Outcome::Ran(how) => println!(
            "{}: {} ({what})",
            file.name,
            match how {
                How::Fresh => "done",
                How::Resumed => "resumed from its checkpoint and done",
                How::Extended => "extended from its checkpoint and done",
                How::Redone => "redone",
            }
        ),
        Outcome::Busy => bail!("{}: another process is running it", run_dir.display()),
        Outcome::Failed { log, reason } => {
            bail!(
                "run {} ({what}) failed: {reason} (log: {})",
                file.name,
                log.display()
            )
        }
    }
    Ok(())
}

/// A line above the progress bar (and on stderr when there is no bar).
fn say(bar: &ProgressBar, line: String) {
    bar.suspend(|| eprintln!("{line}"));
}

/// The bounded pool: `jobs` workers take runs off a queue; the main
/// thread draws the progress bar and reports failures as they come.
fn run_local(
    plan: &Plan,
    dir: &Path,
    runs: &[PathBuf],
    exe: &Path,
    jobs: usize,
) -> anyhow::Result<()> {
    let total = runs.len();
    let pending: VecDeque<usize> = (0..total)
        .filter(|&i| {
            state(&runs[i], wanted_passes(&runs[i], &plan.run_options)) != RunState::Complete
        })
        .collect();
    let already = total - pending.len();
    eprintln!(
        "sweep of {total} runs into {}: {already} already complete, {} to run{}",
        dir.display(),
        pending.len(),
        if pending.is_empty() {
            String::new()
        } else {
            format!(", {} at a time", jobs.min(pending.len()))
        }
    );
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} runs [{elapsed_precise}, ETA {eta}] {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(already as u64);
    let to_run = pending.len();
    let in_flight = |finished: usize| jobs.min(to_run - finished);
    bar.set_message(format!("{} running", in_flight(0)));
    // Runs can take minutes each: the clock and ETA move between them.
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    let stop = super::stop_on_ctrl_c()?;
    let queue = Mutex::new(pending);
    let (tx, rx) = mpsc::channel::<(usize, anyhow::Result<Outcome>)>();
    let (mut ran, mut redone, mut resumed, mut extended) = (0usize, 0usize, 0usize, 0usize);
    let (mut failed, mut busy) = (Vec::new(), 0usize);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (queue, stop) = (&queue, stop.clone());
            let options = &plan.run_options;
            s.spawn(move || {
                loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let next = match queue.lock() {
                        Ok(mut q) => q.pop_front(),
                        Err(_) => None,
                    };
                    let Some(i) = next else { break };
                    let outcome = execute(exe, &runs[i], options);
                    if tx.send((i, outcome)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, outcome) in rx {
            let p = &plan.runs[i];
            match outcome {
                Ok(Outcome::Skipped) => {}
                Ok(Outcome::Ran(how)) => {
                    ran += 1;
                    redone += usize::from(how == How::Redone);
                    resumed += usize::from(how == How::Resumed);
                    extended += usize::from(how == How::Extended);
                }
                Ok(Outcome::Busy) => {
                    busy += 1;
                    say(
                        &bar,
                        format!(
                            "run {} is being written by another process; left alone",
                            p.name
                        ),
                    );
                }
                Ok(Outcome::Failed { log, reason }) => {
                    say(
                        &bar,
                        format!(
                            "run {} ({}) failed: {reason}\n  log: {}",
                            p.name,
                            describe(&p.parameters),
                            log.display()
                        ),
                    );
                    failed.push(p.name.clone());
                }
                Err(e) => {
                    say(
                        &bar,
                        format!("run {} could not start: {}", p.name, super::error_chain(&e)),
                    );
                    failed.push(p.name.clone());
                }
            }
            bar.inc(1);
            let finished = ran + failed.len() + busy;
            let mut message = format!("{} running", in_flight(finished.min(to_run)));
            if !failed.is_empty() {
                message.push_str(&format!(", {} failed", failed.len()));
            }
            bar.set_message(message);
        }
    });
    bar.finish_and_clear();
    let not_run = total - already - ran - failed.len() - busy;
    eprintln!(
        "sweep: {ran} run now ({redone} of them redone, {resumed} resumed, {extended} extended), {already} already complete, {} failed{}",
        failed.len(),
        if not_run > 0 {
            format!(", {not_run} not started (interrupted)")
        } else {
            String::new()
        }
    );
    if !failed.is_empty() || busy > 0 || not_run > 0 {
        bail!(
            "{} of {total} runs are not complete; run the sweep again to resume, then `washboard sweep collect {}`",
            failed.len() + busy + not_run,
            dir.display()
        );
    }
    eprintln!("collect with: washboard sweep collect {}", dir.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn write_meta(run_dir: &Path, status: &str) {
        let session = run_dir.join("session");
        std::fs::create_dir_all(&session).unwrap();
        let meta = format!(
            "format = 1\nid = \"x\"\ncreated = \"2026-01-01T00:00:00Z\"\nstatus = \"{status}\"\n[source]\nkind = \"dem\"\nname = \"t\"\n[run]\ncircumference_m = 1.0\n"
        );
        std::fs::write(session.join("session.toml"), meta).unwrap();
    }

    #[test]
    fn states_are_read_off_the_session_status() {
        let tmp = tempfile::tempdir().unwrap();
        let r = tmp.path();
        assert_eq!(state(r, None), RunState::Fresh);
        write_meta(r, "complete");
        assert_eq!(state(r, None), RunState::Complete);
        write_meta(r, "aborted");
        assert!(matches!(state(r, None), RunState::Partial(m) if m.contains("aborted")));
        // Aborted by a blow-up: left alone, not redone.
        let blowup = r.join("session").join(washboard_session::layout::BLOWUP);
        std::fs::write(&blowup, b"").unwrap();
        assert_eq!(state(r, None), RunState::BlownUp);
        std::fs::remove_file(&blowup).unwrap();
        // Recording, with nobody holding the journal: a run that died.
        write_meta(r, "recording");
        let journal = r
            .join("session")
            .join(washboard_session::journal::FILE_NAME);
        std::fs::write(&journal, b"").unwrap();
        assert!(matches!(state(r, None), RunState::Partial(m) if m.contains("died")));
        // The same with a DEM checkpoint: continued, not redone.
        let checkpoint = r
            .join("session")
            .join(washboard_session::layout::CHECKPOINT);
        std::fs::write(&checkpoint, b"").unwrap();
        assert_eq!(state(r, None), RunState::Resumable);
        // With a live writer holding the lock.
        let f = File::open(&journal).unwrap();
        f.lock().unwrap();
        assert_eq!(state(r, None), RunState::Live);
        drop(f);
        std::fs::remove_file(&checkpoint).unwrap();
        std::fs::write(r.join("session").join("session.toml"), "garbage").unwrap();
        assert!(matches!(state(r, None), RunState::Partial(m) if m.contains("unreadable")));
    }

    /// A closed DEM session of three passes under `run_dir`, left `status`.
    fn write_session(run_dir: &Path, status: Status) {
        use washboard_session::{
            BedProfile, Rotation, RunParameters, SessionWriter, Source, SourceKind, WheelTrack,
        };
        let source = Source {
            kind: SourceKind::Dem,
            name: "t".into(),
            description: toml::Table::new(),
        };
        let run = RunParameters {
            circumference_m: 1.0,
            speed_m_s: None,
            rotation_hz: None,
            wheel_mass_kg: None,
            ..RunParameters::default()
        };
        let mut w = SessionWriter::create(&run_dir.join("session"), source, run).unwrap();
        for n in 0..3 {
            w.append(&Rotation {
                rotation: n,
                start_t_s: None,
                period_s: None,
                speed_m_s: None,
                dropped_samples: 0,
                profile: BedProfile {
                    x_m: vec![0.0, 0.5],
                    height_m: vec![0.0, 0.001],
                },
                wheel: WheelTrack::default(),
            })
            .unwrap();
        }
        w.finish(status).unwrap();
    }

    fn write_checkpoint(run_dir: &Path) {
        std::fs::write(
            run_dir
                .join("session")
                .join(washboard_session::layout::CHECKPOINT),
            b"",
        )
        .unwrap();
    }

    #[test]
    fn a_short_session_is_extended_only_when_all_its_tables_read() {
        let tmp = tempfile::tempdir().unwrap();
        let r = tmp.path();
        write_session(r, Status::Complete);
        write_checkpoint(r);
        assert_eq!(state(r, Some(3)), RunState::Complete);
        assert_eq!(state(r, Some(5)), RunState::Extendable { has: 3 });
        // A damaged profile table: left as it is for `sweep collect` to
        // name, not extended (or redone) over.
        std::fs::write(r.join("session").join("profiles.parquet"), b"damaged").unwrap();
        assert_eq!(state(r, Some(5)), RunState::Complete);
    }

    #[test]
    fn a_recovered_session_with_all_its_passes_is_kept_and_a_short_one_extended_or_redone() {
        let tmp = tempfile::tempdir().unwrap();
        let r = tmp.path();
        write_session(r, Status::Recovered);
        assert_eq!(state(r, Some(3)), RunState::Complete);
        assert!(matches!(state(r, Some(5)),
            RunState::Partial(m) if m.contains("recovered with 3 passes")));
        // Not counted in passes: nothing says it is whole.
        assert!(matches!(state(r, None), RunState::Partial(m) if m.contains("recovered")));
        write_checkpoint(r);
        assert_eq!(state(r, Some(3)), RunState::Complete);
        assert_eq!(state(r, Some(5)), RunState::Extendable { has: 3 });
        // `sweep collect` reads it the same way.
        let asked = |n| RunOptions {
            passes: Some(n),
            ..RunOptions::default()
        };
        assert_eq!(collected_state(r, &asked(3)), RunState::Complete);
        assert_eq!(
            collected_state(r, &asked(5)),
            RunState::Extendable { has: 3 }
        );
        // A complete session is collected as it is, however many passes
        // the spec now asks.
        let c = tmp.path().join("complete");
        write_session(&c, Status::Complete);
        assert_eq!(collected_state(&c, &asked(5)), RunState::Complete);
    }

    #[test]
    fn the_passes_asked_for_come_from_the_run_options_else_the_scene() {
        let tmp = tempfile::tempdir().unwrap();
        let r = tmp.path();
        let scene = |extra: &str| {
            std::fs::write(
                r.join("scene.toml"),
                format!("kind = \"dem\"\nname = \"t\"\n[dem]\nperiodic_length_m = 0.2\n{extra}"),
            )
            .unwrap();
        };
        let passes = |n| RunOptions {
            passes: Some(n),
            ..RunOptions::default()
        };
        scene("passes = 6\nwheel_speed_m_s = 2.0\n");
        assert_eq!(wanted_passes(r, &RunOptions::default()), Some(6));
        assert_eq!(wanted_passes(r, &passes(9)), Some(9));
        // A scene with a duration runs for it, whatever its passes.
        scene("passes = 6\nduration_s = 0.1\n");
        assert_eq!(wanted_passes(r, &RunOptions::default()), None);
        assert_eq!(wanted_passes(r, &passes(9)), Some(9));
    }
}
