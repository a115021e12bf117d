//! `washboard run` on a reduced-model scene: the glue between a scene
//! file, the `washboard-reduced` model and a session. One pass of the
//! wheel is one rotation: its bed profile on the even grid and the wheel
//! track go into the session as the rig's would, with the model's normal
//! force as `fz_n` (and `fx_n` zero: the model has no horizontal force).

use std::ops::ControlFlow;
use std::path::Path;
use std::sync::atomic::Ordering;

use anyhow::Context;

use crate::progress::Progress;
use washboard_reduced::{ForceLaw, Model, PassRecord, ReducedParams, WheelShape};
use washboard_session::config::{ReducedCalibration, WheelShape as ConfigShape};
use washboard_session::{
    BedProfile, Event, EventKind, RigConfig, Rotation, RunParameters, SessionWriter, Status,
    WheelTrack,
};

/// The model's parameters from a reduced scene, and where its force law
/// came from (the calibration file, or the built-in defaults).
pub fn model_params(rig: &RigConfig, scene_path: &Path) -> anyhow::Result<(ReducedParams, String)> {
    let sections = || {
        format!(
            "{}: a reduced scene needs [table], [wheel] and [reduced]",
            scene_path.display()
        )
    };
    let table = rig.table.as_ref().with_context(sections)?;
    let wheel = rig.wheel.as_ref().with_context(sections)?;
    let reduced = rig.reduced.as_ref().with_context(sections)?;
    let (force, origin) = match &reduced.calibration {
        Some(file) => {
            let path = scene_path.parent().unwrap_or(Path::new(".")).join(file);
            let c = ReducedCalibration::load(&path).with_context(|| {
                format!("reading the calibration named by {}", scene_path.display())
            })?;
            (
                ForceLaw {
                    dynamic: c.force_law.dynamic,
                    plastic: c.force_law.plastic,
                },
                format!("calibration {}", path.display()),
            )
        }
        None => (
            ForceLaw::default(),
            "the built-in default calibration".to_string(),
        ),
    };
    let params = ReducedParams {
        circumference_m: table.circumference_m(),
        cells: reduced.cells as usize,
        speed_m_s: table.nominal_speed_m_s(),
        wheel_mass_kg: wheel.mass_kg,
        wheel_diameter_m: wheel.diameter_m,
        wheel_shape: match wheel.shape {
            ConfigShape::Disk => WheelShape::Disk,
            ConfigShape::Square => WheelShape::Square,
        },
        bed_density_kg_m2: reduced.bed_density_kg_m2,
        repose_angle_deg: reduced.repose_angle_deg,
        force,
        flux_coefficient: reduced.flux_coefficient,
        initial_roughness_m: reduced.initial_roughness_m,
        wheel_samples: reduced.wheel_samples as usize,
        seed: reduced.seed,
        ..ReducedParams::default()
    };
    params
        .check()
        .with_context(|| format!("{}: the reduced scene", scene_path.display()))?;
    Ok((params, origin))
}

fn rotation_of(record: &PassRecord<'_>, speed_m_s: f64) -> Rotation {
    Rotation {
        rotation: record.pass as u32,
        start_t_s: Some(record.start_t_s),
        period_s: Some(record.period_s),
        speed_m_s: Some(speed_m_s),
        dropped_samples: 0,
        profile: BedProfile {
            x_m: record.x_m.to_vec(),
            height_m: record.height_m.to_vec(),
        },
        wheel: WheelTrack {
            t_s: record.wheel.t_s.clone(),
            x_m: record.wheel.x_m.clone(),
            z_m: record.wheel.z_m.clone(),
            in_contact: record.wheel.in_contact.clone(),
            // The model's force is the normal force of Eq. 1, vertical
            // only: no horizontal drag is modelled.
            fx_n: vec![0.0; record.wheel.force_n.len()],
            fz_n: record.wheel.force_n.clone(),
            valid: Vec::new(),
        },
    }
}

/// Runs a reduced scene into a new session at `out`.
pub fn run(
    rig: &RigConfig,
    scene_path: &Path,
    out: &Path,
    passes: Option<u32>,
    quiet: bool,
) -> anyhow::Result<()> {
    let (params, origin) = model_params(rig, scene_path)?;
    let passes = passes
        .or(rig.reduced.as_ref().map(|r| r.passes))
        .unwrap_or(200);
    let mut model = Model::new(&params).context("starting the reduced model")?;
    let stop = super::stop_on_ctrl_c()?;
    let source = rig.source();
    let run = RunParameters {
        circumference_m: params.circumference_m,
        speed_m_s: Some(params.speed_m_s),
        rotation_hz: rig.table.as_ref().map(|t| t.rotation_hz),
        wheel_mass_kg: Some(params.wheel_mass_kg),
        wheel_diameter_m: Some(params.wheel_diameter_m),
        ..RunParameters::default()
    };
    let mut writer = SessionWriter::create(out, source, run)?;
    writer.log(Event::now(
        EventKind::Info,
        format!(
            "reduced model: force law from {origin} (delta = {}, mu = {}), flux coefficient {}, Fr = {:.3}, dt = {:.3e} s in {} substeps",
            params.force.dynamic,
            params.force.plastic,
            params.flux_coefficient,
            params.froude(),
            model.dt_s(),
            model.substeps()
        ),
    ))?;
    let bar = Progress::new(
        &format!("{}", out.display()),
        "passes",
        u64::from(passes),
        "{bar:40} {pos}/{len} passes  {per_sec}  ETA {eta}  {msg}",
        quiet,
    );
    let mut error = None;
    let speed = params.speed_m_s;
    let started = std::time::Instant::now();
    let summary = model.run(u64::from(passes), &mut |record: &PassRecord<'_>| {
        if let Err(e) = writer.append(&rotation_of(record, speed)) {
            error = Some(e);
            return ControlFlow::Break(());
        }
        bar.inc(1);
        bar.set_message(format!(
            "in contact {:.0} %",
            record.contact_fraction * 100.0
        ));
        if stop.load(Ordering::SeqCst) {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    bar.finish();
    let wall_s = started.elapsed().as_secs_f64();
    if let Some(e) = error {
        let _ = writer.finish(Status::Aborted);
        return Err(e).context("writing the session");
    }
    let status = if summary.stopped {
        writer.log(Event::now(
            EventKind::Warning,
            format!("stopped by the user after {} passes", summary.passes),
        ))?;
        Status::Aborted
    } else {
        Status::Complete
    };
    writer.log(Event::now(
        EventKind::Info,
        format!(
            "{} passes in {wall_s:.2} s wall ({:.0} passes/s, session writing included)",
            summary.passes,
            summary.passes as f64 / wall_s.max(1e-9)
        ),
    ))?;
    let rotations = writer.rotations();
    let meta = writer.finish(status)?;
    super::say_result(format_args!(
        "wrote session {} to {}: {rotations} passes at {:.3} m/s (Fr = {:.2}), status {}",
        meta.id,
        out.display(),
        params.speed_m_s,
        params.froude(),
        meta.status.as_str()
    ));
    if summary.stopped {
        // A reduced run has no checkpoint: it is seconds long, and a
        // longer one is a new run.
        eprintln!(
            "interrupted: the {rotations} passes run are kept; a reduced run does not resume, \
             run it again with\n  washboard run {} -o {} --force",
            scene_path.display(),
            out.display()
        );
    }
    Ok(())
}
