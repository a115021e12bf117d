//! `washboard run` on a DEM scene: the glue between a scene file, the DEM
//! engine and a session. The engine knows nothing of sessions; this
//! module hands its observer callbacks to the session writer.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, bail};
use indicatif::ProgressBar;

use crate::progress::Progress;
use washboard_dem::{
    Base, BedParams, ContactParams, DemError, DemParams, Floor as DemFloor, GrainInit, GrainParams,
    GrainView, Observer, OutputSchedule, Profile, SimParams, Simulation, State, TimeStep, make_bed,
};
use washboard_session::config::{DemConfig, Floor};
use washboard_session::grains::{GrainRow, Snapshot, read_grain_table};
use washboard_session::{
    BedProfile, Event, EventKind, RigConfig, Rotation, RunParameters, SessionWriter, Status,
};

/// Engine parameters from a scene's `[dem]` section (grains scaled by its
/// `coarse_factor`; the active zone is not switched on here: bed making
/// always runs the full DEM).
pub(super) fn engine_params(dem: &DemConfig) -> DemParams {
    let r8 = 4.0e-3;
    DemParams {
        grain: GrainParams {
            diameter_m: dem.grain_diameter_as_run_m(),
            size_spread: dem.polydispersity,
            areal_density_kg_m2: dem.grain_mass_at_8mm_kg / (std::f64::consts::PI * r8 * r8),
        },
        contact: ContactParams {
            k_n_n_m: dem.normal_stiffness_n_per_m,
            restitution: dem.restitution,
            friction: dem.friction,
            ..ContactParams::default()
        },
        sim: SimParams {
            length_m: dem.periodic_length_m,
            gravity_m_s2: [0.0, -dem.gravity_m_s2],
            floor: match dem.floor {
                Floor::None => DemFloor::None,
                Floor::Flat | Floor::Rough => DemFloor::Flat { y_m: 0.0 },
            },
            // The scene file refuses both at once.
            time_step: match (dem.restitution_tolerance, dem.dt_over_tc) {
                (_, Some(r)) => TimeStep::StepsPerCollision(1.0 / r),
                (Some(tol), None) => TimeStep::RestitutionTolerance(tol),
                (None, None) => TimeStep::default(),
            },
            ..SimParams::default()
        },
    }
}

/// Hands the engine's output to the session writer. The observer
/// interface cannot fail, so the first error is kept and reported after
/// the run.
struct SessionObserver<'a> {
    writer: &'a mut SessionWriter,
    profile_interval_s: f64,
    next_rotation: u32,
    error: Option<washboard_session::Error>,
    bar: Progress,
    checkpoint: std::path::PathBuf,
    checkpoint_written: Option<Result<(), String>>,
}

impl SessionObserver<'_> {
    fn keep(&mut self, result: washboard_session::Result<()>) {
        if let Err(e) = result
            && self.error.is_none()
        {
            self.error = Some(e);
        }
    }
}

/// A session snapshot of the bodies, in id order (the engine's internal
/// order changes when it re-sorts for locality).
pub(super) fn snapshot_of(t_s: f64, grains: &GrainView<'_>) -> Snapshot {
    let mut s = Snapshot {
        t_s,
        ..Snapshot::default()
    };
    for g in grains.iter_by_id() {
        s.ids.push(g.id);
        s.grains.push(GrainRow {
            x_m: g.x_m,
            y_m: g.y_m,
            radius_m: g.radius_m,
            vx_m_s: g.vx_m_s,
            vy_m_s: g.vy_m_s,
            omega_rad_s: g.omega_rad_s,
            mass_kg: Some(g.mass_kg),
            fixed: g.fixed,
        });
    }
    s
}

impl Observer for SessionObserver<'_> {
    fn snapshot(&mut self, t_s: f64, grains: &GrainView<'_>) {
        let r = self.writer.append_snapshot(&snapshot_of(t_s, grains));
        self.keep(r);
    }

    fn profile(&mut self, t_s: f64, profile: &Profile) {
        let rotation = Rotation {
            rotation: self.next_rotation,
            start_t_s: Some(t_s),
            period_s: Some(self.profile_interval_s),
            profile: BedProfile {
                x_m: profile.x_m.clone(),
                height_m: profile.height_m.clone(),
            },
            ..Rotation::default()
        };
        self.next_rotation += 1;
        let r = self.writer.append(&rotation);
        self.keep(r);
    }

    fn progress(&mut self, t_s: f64, done: u64, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(done);
        self.bar.set_message(format!("t = {t_s:.4} s"));
    }

    fn blowup(&mut self, state: &State, _error: &DemError) {
        self.checkpoint_written = Some(
            state
                .write_checkpoint(&self.checkpoint)
                .map_err(|e| e.to_string()),
        );
    }
}

/// How a DEM scene is run.
#[derive(Debug, Clone, Copy)]
pub struct DemOptions {
    /// Passes of the wheel (overrides the scene's `passes`).
    pub passes: Option<u32>,
    /// Continue the session at `out` from its last checkpoint.
    pub resume: bool,
    pub quiet: bool,
}

/// Runs a DEM scene into a session at `out`: counted in passes of the
/// wheel when the scene (or `--passes`) gives passes, else for its
/// `duration_s` without a wheel.
pub fn run(
    rig: &RigConfig,
    scene_path: &Path,
    out: &Path,
    opts: &DemOptions,
) -> anyhow::Result<()> {
    let dem = rig.dem.as_ref().context("the scene has no [dem] section")?;
    let quiet = opts.quiet;
    if opts.resume || opts.passes.is_some() || dem.duration_s.is_none() {
        return super::run_passes::run(rig, dem, scene_path, out, opts);
    }
    let Some(duration_s) = dem.duration_s else {
        bail!("{}: the scene gives no duration_s", scene_path.display());
    };
    let params = engine_params(dem);
    let mut sim = initial_bed(dem, &params, scene_path, quiet)?;
    sim.reset_clock();
    let source = rig.source();
    let run = RunParameters {
        circumference_m: dem.periodic_length_m,
        gravity_m_s2: Some(dem.gravity_m_s2),
        ..RunParameters::default()
    };
    let mut writer = SessionWriter::create(out, source, run)?;
    writer.log(Event::now(
        EventKind::Info,
        format!("{} bodies, {}", sim.len(), sim.time_step()),
    ))?;
    if !quiet {
        eprintln!("time step: {}", sim.time_step());
    }
    let profile_interval_s = dem.snapshot_interval_s.unwrap_or(duration_s / 10.0);
    let schedule = OutputSchedule {
        snapshot_interval_s: dem.snapshot_interval_s,
        profile_interval_s: Some(profile_interval_s),
        // Eight bins per mean grain diameter.
        profile_bin_m: dem.grain_diameter_m / 8.0,
        progress_every_steps: Some(2000),
        ..OutputSchedule::default()
    };
    let bar = Progress::new(
        &format!("{}", out.display()),
        "steps",
        1,
        "{bar:40} {pos}/{len} steps  {msg}  {per_sec}  ETA {eta}",
        quiet,
    );
    let mut observer = SessionObserver {
        writer: &mut writer,
        profile_interval_s,
        next_rotation: 0,
        error: None,
        bar,
        checkpoint: out.join(washboard_session::layout::CHECKPOINT),
        checkpoint_written: None,
    };
    let result = sim.run(duration_s, &schedule, &mut observer);
    observer.bar.finish();
    let (error, checkpoint) = (observer.error.take(), observer.checkpoint_written.take());
    if let Some(e) = error {
        let _ = writer.finish(Status::Aborted);
        return Err(e).context("writing the session");
    }
    match result {
        Ok(summary) => {
            let rotations = writer.rotations();
            writer.log(Event::now(
                EventKind::Info,
                format!(
                    "{} steps in {:.2} s wall, {:.3e} particle-steps/s",
                    summary.steps, summary.wall_s, summary.particle_steps_per_s
                ),
            ))?;
            let meta = writer.finish(Status::Complete)?;
            super::say_result(format_args!(
                "wrote session {} to {}: {rotations} profiles, {} steps, {:.3e} particle-steps/s",
                meta.id,
                out.display(),
                summary.steps,
                summary.particle_steps_per_s
            ));
            Ok(())
        }
        Err(e) => {
            let where_ = match checkpoint {
                Some(Ok(())) => format!(
                    "checkpoint written to {}",
                    out.join(washboard_session::layout::CHECKPOINT).display()
                ),
                Some(Err(w)) => format!("the checkpoint could not be written: {w}"),
                None => "no checkpoint".to_string(),
            };
            writer.log(Event::now(
                EventKind::Warning,
                format!("the run stopped: {e}; {where_}"),
            ))?;
            writer.finish(Status::Aborted)?;
            Err(anyhow::Error::new(e).context(format!(
                "the DEM run stopped ({where_}); the session is kept as aborted"
            )))
        }
    }
}

/// The bed a scene starts from: its grain table, or grains placed at
/// random and settled (full DEM, whatever the scene's active zone).
pub(super) fn initial_bed(
    dem: &DemConfig,
    params: &DemParams,
    scene_path: &Path,
    quiet: bool,
) -> anyhow::Result<Simulation> {
    let sim = match &dem.initial_grains {
        Some(table) => {
            let path = scene_path.parent().unwrap_or(Path::new(".")).join(table);
            let grains: Vec<GrainInit> = read_grain_table(&path)?
                .into_iter()
                .map(|g| GrainInit {
                    x_m: g.x_m,
                    y_m: g.y_m,
                    radius_m: g.radius_m,
                    vx_m_s: g.vx_m_s,
                    vy_m_s: g.vy_m_s,
                    omega_rad_s: g.omega_rad_s,
                    mass_kg: g.mass_kg,
                    fixed: g.fixed,
                    // Grain tables hold disks.
                    square_side_m: None,
                })
                .collect();
            Simulation::new(&grains, params)
                .with_context(|| format!("starting from {}", path.display()))?
        }
        None => {
            let spinner = if quiet {
                ProgressBar::hidden()
            } else {
                ProgressBar::new_spinner()
            };
            spinner.set_message("placing grains and letting them settle");
            if !quiet && !crate::progress::stderr_is_terminal() {
                eprintln!("placing grains and letting them settle");
            }
            spinner.enable_steady_tick(Duration::from_millis(200));
            let bed = BedParams {
                // The same thickness in metres for coarse grains.
                thickness_diameters: dem.bed_thickness_diameters / dem.coarse_factor,
                base: if dem.floor == Floor::Rough {
                    Base::FixedGrains
                } else {
                    Base::Flat
                },
                seed: dem.seed,
                ..BedParams::default()
            };
            let (sim, report) = make_bed(&bed, params).context("making the bed")?;
            spinner.finish_and_clear();
            if !quiet {
                eprintln!(
                    "bed: {} grains ({} fixed), settled in {:.3} s of simulated time, mean height {:.1} mm",
                    report.free_grains,
                    report.fixed_grains,
                    report.settle_time_s,
                    report.mean_height_m * 1e3
                );
            }
            sim
        }
    };
    Ok(sim)
}
