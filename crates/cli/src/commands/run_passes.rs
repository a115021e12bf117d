//! `washboard run SCENE --passes N` on a DEM scene: the wheel driven along
//! the periodic bed, one session rotation per pass, a checkpoint after
//! every pass so a killed run resumes (`--resume`) into the same session.
//!
//! Per pass the session gets: the bed profile of the pass (`[dem] profile`:
//! each point half a box behind the wheel, or all at the pass end) on the
//! even grid `x_i = i L / n` (n = L / (d/4), d the mean grain diameter;
//! the surface is the top of the highest resting grain over each point, see
//! `washboard_dem::Profile`), the wheel track (time since the pass began,
//! wheel x, height of its lowest point (a square's bottom face), whether it touches a grain, and
//! the force of the bed on the wheel, `fx_n` and `fz_n`), the
//! pass duration and wheel speed; grain snapshots of the initial bed and
//! after every `snapshot_every_passes` passes.
//!
//! Resume: the checkpoint (`checkpoint.bin` in the session directory,
//! written atomically after the pass's rotation and snapshot are durable in
//! the journal) holds the engine state at a pass boundary. Resuming drops
//! from the journal what came after it (a rotation or snapshot written
//! before a kill but after the last checkpoint) and runs on. The engine is
//! deterministic for any thread count, so the resumed session's tables are
//! bit-identical to an uninterrupted run's; only the event log and the
//! session id and creation time differ.
//!
//! Extend: a complete run keeps its last checkpoint, and `--resume` with
//! more `--passes` than it has reopens the session (its tables read back
//! into a journal, `SessionWriter::reopen`) and runs on from there, into
//! the tables an uninterrupted run of the longer length writes.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, bail};

use crate::progress::Progress;
use washboard_dem::{
    ActiveZoneParams, DemParams, Pass, PassOptions, ProfileTiming, State, Washboard, WheelParams,
    WheelShape,
};
use washboard_session::config::{
    DemConfig, ProfileTiming as ConfigTiming, WheelShape as ConfigShape,
};
use washboard_session::{
    BedProfile, Event, EventKind, RigConfig, Rotation, RunParameters, Session, SessionWriter,
    Status, WheelTrack,
};

use super::run_dem::{DemOptions, engine_params, initial_bed, snapshot_of};

use washboard_session::layout::{BLOWUP, CHECKPOINT};

/// Engine parameters of the washboard run (the active zone switched on when
/// the scene asks for it).
fn run_params(dem: &DemConfig) -> DemParams {
    let mut p = engine_params(dem);
    if dem.active_zone {
        p.sim.active_zone = Some(ActiveZoneParams {
            // The window is measured in original grain diameters, so that a
            // coarse-grained scene keeps the same window in metres.
            half_width_diameters: dem.active_zone_half_width_diameters / dem.coarse_factor,
            speed_threshold_m_s: dem.active_zone_speed_threshold_m_s,
            ..ActiveZoneParams::default()
        });
    }
    p
}

fn wheel_params(dem: &DemConfig, speed_m_s: f64) -> WheelParams {
    let r8 = 4.0e-3;
    // Tied to the original grain size and density, whatever coarse_factor.
    // A square's side is the disk's diameter, its mass its area's share
    // (`WheelShape::Square` says why).
    WheelParams::relative(
        dem.grain_diameter_m,
        dem.grain_mass_at_8mm_kg / (std::f64::consts::PI * r8 * r8),
        dem.wheel_diameter_ratio,
        dem.wheel_density_ratio,
        speed_m_s,
    )
    .with_shape(match dem.wheel_shape {
        ConfigShape::Disk => WheelShape::Disk,
        ConfigShape::Square => WheelShape::Square,
    })
}

fn pass_options(dem: &DemConfig) -> PassOptions {
    let d = dem.grain_diameter_m;
    let l = dem.periodic_length_m;
    PassOptions {
        samples_per_pass: dem
            .samples_per_pass
            .map(|s| s as usize)
            .unwrap_or_else(|| ((l / (0.5 * d)).round() as usize).max(100)),
        profile_points: ((l / (0.25 * d)).round() as usize).max(16),
        profile_timing: match dem.profile {
            ConfigTiming::BehindWheel => ProfileTiming::BehindWheel,
            ConfigTiming::PassEnd => ProfileTiming::PassEnd,
        },
        ..PassOptions::default()
    }
}

fn rotation_of(pass: &Pass) -> Rotation {
    let mut wheel = WheelTrack::default();
    for s in &pass.track {
        wheel.t_s.push(s.t_s);
        wheel.x_m.push(s.x_m);
        wheel.z_m.push(s.z_m);
        wheel.in_contact.push(s.in_contact);
        wheel.fx_n.push(s.fx_n);
        wheel.fz_n.push(s.fz_n);
    }
    Rotation {
        rotation: pass.index,
        start_t_s: Some(pass.start_t_s),
        period_s: Some(pass.duration_s),
        speed_m_s: Some(pass.speed_m_s),
        dropped_samples: 0,
        profile: BedProfile {
            x_m: pass.profile.x_m.clone(),
            height_m: pass.profile.height_m.clone(),
        },
        wheel,
    }
}

pub fn run(
    rig: &RigConfig,
    dem: &DemConfig,
    scene_path: &Path,
    out: &Path,
    opts: &DemOptions,
) -> anyhow::Result<()> {
    let Some(speed) = dem.wheel_speed_m_s.filter(|&v| v > 0.0) else {
        bail!(
            "{}: a run counted in passes needs the wheel: give [dem] wheel_speed_m_s > 0",
            scene_path.display()
        );
    };
    let Some(passes) = opts.passes.or(dem.passes) else {
        bail!(
            "{}: give the number of passes (--passes N or [dem] passes), or duration_s for a run without the wheel",
            scene_path.display()
        );
    };
    let params = run_params(dem);
    let checkpoint = out.join(CHECKPOINT);
    let (mut wb, mut writer) = if opts.resume {
        let session = Session::open(out).with_context(|| format!("resuming {}", out.display()))?;
        if session.meta.source.description != rig.to_table() {
            bail!(
                "{}: the scene differs from the one the session at {} was started with; resume with the same scene file",
                scene_path.display(),
                out.display()
            );
        }
        if !checkpoint.is_file() {
            let why = match session.meta.status {
                Status::Recording => "the run died before its first checkpoint",
                Status::Complete | Status::Recovered => {
                    "a finished run keeps its checkpoint, but runs finished before 2026-12-17 had theirs removed"
                }
                _ => "it was removed",
            };
            bail!(
                "{}: no {CHECKPOINT} to continue from (the session is {}: {why}); run it again with --passes N --force",
                out.display(),
                session.meta.status.as_str()
            );
        }
        let state = State::read_checkpoint(&checkpoint)
            .with_context(|| format!("reading the checkpoint of {}", out.display()))?;
        let wb = Washboard::from_state(&state, &params)
            .with_context(|| format!("restarting from {}", checkpoint.display()))?;
        let done = wb.passes_done();
        // A finished run keeps its last checkpoint, so it can be extended:
        // checked before the session is touched.
        let closed = session.meta.status != Status::Recording;
        if closed && done >= passes {
            bail!(
                "{}: the session is {} with {done} passes; give --passes more than {done} to extend it",
                out.display(),
                session.meta.status.as_str()
            );
        }
        if closed {
            SessionWriter::reopen(out).with_context(|| format!("extending {}", out.display()))?;
        }
        let writer = SessionWriter::resume(out, done, state.t_s + 0.5 * state.dt_s)?;
        if !opts.quiet {
            let verb = if closed { "extending" } else { "resuming" };
            eprintln!(
                "{verb} {} after pass {done} to pass {passes}; time step (the checkpoint's): {}",
                out.display(),
                wb.sim().time_step()
            );
        }
        (wb, writer)
    } else {
        let bed = initial_bed(dem, &engine_params(dem), scene_path, opts.quiet)?;
        let wheel = wheel_params(dem, speed);
        let wb = Washboard::new(&bed, &params, &wheel).context("putting the wheel on the bed")?;
        let source = rig.source();
        let run = RunParameters {
            circumference_m: dem.periodic_length_m,
            speed_m_s: Some(speed),
            wheel_mass_kg: Some(wheel.mass_kg),
            wheel_diameter_m: Some(wheel.diameter_m),
            gravity_m_s2: Some(dem.gravity_m_s2),
            ..RunParameters::default()
        };
        let mut writer = SessionWriter::create(out, source, run)?;
        let sim = wb.sim();
        writer.log(Event::now(
            EventKind::Info,
            format!(
                "{} bodies, {}, {:.0} steps per pass, active zone {}",
                sim.len(),
                sim.time_step(),
                wb.steps_per_pass(),
                if dem.active_zone { "on" } else { "off" }
            ),
        ))?;
        if !opts.quiet {
            eprintln!(
                "time step: {}, {:.0} steps per pass",
                sim.time_step(),
                wb.steps_per_pass()
            );
        }
        if dem.snapshot_every_passes.is_some() {
            writer.append_snapshot(&snapshot_of(sim.time_s(), &sim.grains()))?;
        }
        sim.state().write_checkpoint(&checkpoint)?;
        (wb, writer)
    };
    let first = wb.passes_done();
    if opts.resume && first == passes {
        // Killed after its last pass was checkpointed but before the
        // session was closed (writing the tables of hundreds of passes
        // takes a while): nothing is left to run, only the closing.
        let meta = writer.finish(Status::Complete)?;
        super::say_result(format_args!(
            "wrote session {} to {}: {passes} passes (all run before; closed now)",
            meta.id,
            out.display()
        ));
        return Ok(());
    }
    if first >= passes {
        bail!(
            "{}: the checkpoint is already at pass {first}, not before pass {passes}",
            out.display()
        );
    }
    let popts = pass_options(dem);
    let bar = Progress::scaled(
        &format!("{}", out.display()),
        "passes",
        u64::from(passes) * 1000,
        1000.0,
        "{bar:40} {msg}  ETA {eta}",
        opts.quiet,
    );
    bar.start_at(u64::from(first) * 1000);
    let wall = Instant::now();
    let mut wall_per_pass = Vec::new();
    for k in first..passes {
        let elapsed = wall.elapsed().as_secs_f64();
        let rate = (k - first) as f64 / elapsed.max(1e-9);
        let mut report = |f: f64| {
            bar.set_position((f64::from(k) * 1000.0 + f * 1000.0) as u64);
            bar.set_message(format!(
                "pass {}/{passes}  {:.3} passes/s",
                k + 1,
                if k > first { rate } else { 0.0 }
            ));
        };
        let pass = match wb.run_pass(&popts, &mut report) {
            Ok(p) => p,
            Err(e) => {
                bar.finish();
                let at = out.join(BLOWUP);
                let saved = wb.sim().state().write_checkpoint(&at);
                writer.log(Event::now(
                    EventKind::Warning,
                    format!("pass {k} stopped: {e}"),
                ))?;
                writer.finish(Status::Aborted)?;
                return Err(anyhow::Error::new(e).context(format!(
                    "the DEM run stopped in pass {k}; {}; the session is kept as aborted",
                    match saved {
                        Ok(()) => format!("state written to {}", at.display()),
                        Err(w) => format!("the state could not be written: {w}"),
                    }
                )));
            }
        };
        wall_per_pass.push(pass.wall_s);
        writer.append(&rotation_of(&pass))?;
        let sim = wb.sim();
        if let Some(every) = dem.snapshot_every_passes.filter(|&e| e > 0)
            && (k + 1).is_multiple_of(every)
        {
            writer.append_snapshot(&snapshot_of(sim.time_s(), &sim.grains()))?;
        }
        sim.state().write_checkpoint(&checkpoint)?;
    }
    bar.finish();
    let mean = wall_per_pass.iter().sum::<f64>() / wall_per_pass.len().max(1) as f64;
    writer.log(Event::now(
        EventKind::Info,
        format!(
            "passes {first}..{passes} in {:.2} s wall, {mean:.3} s per pass, {} grains frozen at the end",
            wall.elapsed().as_secs_f64(),
            wb.sim().frozen_count()
        ),
    ))?;
    let rotations = writer.rotations();
    // The checkpoint (the state after the last pass) stays, so that
    // `--resume --passes M` can extend the finished run.
    let meta = writer.finish(Status::Complete)?;
    super::say_result(format_args!(
        "wrote session {} to {}: {rotations} passes, {mean:.3} s wall per pass",
        meta.id,
        out.display()
    ));
    Ok(())
}
