//! `washboard calibrate reduced`: fit the reduced model's force law to DEM
//! measurements of the force on the wheel.
//!
//! The wheel rides freely (vertically, and in rotation) at an imposed
//! horizontal speed over a settled DEM bed, at several speeds and masses.
//! After a transient it is sampled every 0.1 ms: its penetration depth
//! `z`, defined as in the reduced model (the deepest overlap of its lower
//! contour with the bed surface, `max_s (h(x + s) - contour(s)) -
//! y_bottom`, the surface being the engine's profile of resting grains at
//! that moment, the bow pushed by the wheel included), and whether `z`
//! grows.
//! Over the measuring window the bed carries the wheel's weight, up to its
//! mean acceleration: `<F> = m (g + du/T)`. The law of the paper gives
//! for the same history `<F> = delta <rho v^2 z+> + mu <rho g z+^2
//! [dz/dt > 0]>`, one linear equation in `delta` and `mu` per ride, and
//! the rides are fitted by least squares (`washboard_reduced::fit`). The
//! instantaneous DEM force is a train of grain impacts, too spiky to fit
//! sample by sample; the mean over a ride is exact. Riding freely needs no
//! engine change (holding the wheel at a depth would need an imposed
//! vertical velocity, which the engine lacks); the light paper wheel is
//! airborne much of the time, which is why the default masses go up to
//! four times the paper's.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use washboard_dem::{BedParams, DemParams, GrainInit, Simulation, make_bed};
use washboard_reduced::{ForceRow, fit_force_rows};
use washboard_session::config::{ForceLawFit, ForceMeasurement, ReducedCalibration};

/// Calibrate a model's coefficients from DEM measurements.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    Reduced(ReducedArgs),
}

/// Fit the reduced model's force law, F = delta rho v^2 z + mu rho g z^2,
/// to DEM runs of a wheel riding over a settled bed at several speeds and
/// masses. Prints the grid of measurements, the fit and its residuals,
/// and writes them with the DEM parameters to OUTPUT (TOML), which a
/// reduced scene names with `calibration = "..."`. The default grid takes
/// a few minutes on two cores.
#[derive(Debug, clap::Args)]
struct ReducedArgs {
    /// Calibration file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Wheel speeds (m/s), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3")]
    speeds: Vec<f64>,
    /// Wheel masses as multiples of the paper's (1/5 the grain density,
    /// 12.5 grain diameters across), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
    mass_factors: Vec<f64>,
    /// Length of the periodic bed, in mean grain diameters.
    #[arg(long, default_value_t = 100.0)]
    length_diameters: f64,
    /// Bed thickness, in mean grain diameters.
    #[arg(long, default_value_t = 10.0)]
    thickness_diameters: f64,
    /// Distance the wheel travels before measuring (transient), in wheel
    /// diameters.
    #[arg(long, default_value_t = 1.5)]
    settle_wheel_diameters: f64,
    /// Distance measured over, in wheel diameters (must fit, with the
    /// transient, in one pass of the box: the wheel does not meet its own
    /// track).
    #[arg(long, default_value_t = 4.0)]
    measure_wheel_diameters: f64,
    /// Seed of the bed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replace OUTPUT if it exists.
    #[arg(long)]
    force: bool,
    /// No progress bar.
    #[arg(long, short)]
    quiet: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.what {
        What::Reduced(a) => reduced(a),
    }
}

/// One DEM ride, averaged over its measuring window.
struct Ride {
    speed_m_s: f64,
    mass_kg: f64,
    /// `<z+>`.
    penetration_m: f64,
    /// `<z+^2 [dz/dt > 0]>`.
    penetrating_square_m2: f64,
    /// `m (g + du/T)`.
    force_n: f64,
    contact_fraction: f64,
    samples: usize,
}

fn reduced(args: ReducedArgs) -> anyhow::Result<()> {
    if args.output.exists() && !args.force {
        bail!(
            "{} exists; give --force to replace it",
            args.output.display()
        );
    }
    for &v in &args.speeds {
        if !(v.is_finite() && v > 0.0) {
            bail!("--speeds: {v} is not a positive speed");
        }
    }
    for &f in &args.mass_factors {
        if !(f.is_finite() && f > 0.0) {
            bail!("--mass-factors: {f} is not a positive factor");
        }
    }
    let travel = args.settle_wheel_diameters + args.measure_wheel_diameters;
    let mut params = DemParams::default();
    let d = params.grain.diameter_m;
    let wheel_d = 12.5 * d;
    params.sim.length_m = args.length_diameters * d;
    if travel * wheel_d > params.sim.length_m - 2.0 * wheel_d {
        bail!(
            "the wheel would travel {:.2} m, more than one pass of the {:.2} m box less two wheel diameters: lengthen --length-diameters or shorten the distances",
            travel * wheel_d,
            params.sim.length_m
        );
    }
    let bed = BedParams {
        thickness_diameters: args.thickness_diameters,
        seed: args.seed,
        ..BedParams::default()
    };
    let spinner = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    };
    spinner.set_message("settling the DEM bed");
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let (settled, report) = make_bed(&bed, &params).context("making the DEM bed")?;
    spinner.finish_and_clear();
    let grains = settled.to_grain_inits();
    let profile = settled.surface_profile(d / 8.0);
    let surface_m = profile.mean_m();
    let bed_mass: f64 = grains
        .iter()
        .filter(|g| !g.fixed)
        .map(|g| {
            g.mass_kg
                .unwrap_or_else(|| params.grain.mass_of_diameter(2.0 * g.radius_m))
        })
        .sum();
    // The paper's 2D density: mass per unit area of the bed (the floor is
    // at y = 0).
    let rho = bed_mass / (params.sim.length_m * surface_m);
    let paper_mass = 0.2 * params.grain.mass_of_diameter(wheel_d);
    let g = -params.sim.gravity_m_s2[1];
    if !args.quiet {
        eprintln!(
            "bed: {} grains, surface at {:.1} mm, 2D density {rho:.3} kg/m^2; paper wheel {:.2} g",
            report.free_grains,
            surface_m * 1e3,
            paper_mass * 1e3
        );
    }
    let runs: Vec<(f64, f64)> = args
        .speeds
        .iter()
        .flat_map(|&v| args.mass_factors.iter().map(move |&f| (v, f * paper_mass)))
        .collect();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(runs.len() as u64).with_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} rides  {msg}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        )
    };
    let started = Instant::now();
    let mut rides = Vec::new();
    for &(v, m) in &runs {
        bar.set_message(format!("v = {v} m/s, m = {:.2} g", m * 1e3));
        let ride = ride(&grains, &params, &profile, wheel_d, v, m, &args)
            .with_context(|| format!("the DEM ride at {v} m/s with {:.2} g", m * 1e3))?;
        rides.push(ride);
        bar.inc(1);
    }
    bar.finish_and_clear();
    let rows: Vec<ForceRow> = rides
        .iter()
        .map(|r| ForceRow {
            dynamic_n: rho * r.speed_m_s * r.speed_m_s * r.penetration_m,
            plastic_n: rho * g * r.penetrating_square_m2,
            force_n: r.force_n,
        })
        .collect();
    let fit = fit_force_rows(&rows).context("fitting the force law")?;
    println!(
        "{:>6} {:>8} {:>8} {:>9} {:>11} {:>9} {:>9} {:>9}",
        "v m/s", "m g", "contact", "<z+> mm", "<z+^2> mm2", "F mN", "fit mN", "residual"
    );
    for (r, res) in rides.iter().zip(&fit.relative_residuals) {
        println!(
            "{:>6.2} {:>8.3} {:>8.2} {:>9.3} {:>11.3} {:>9.3} {:>9.3} {:>+9.3}",
            r.speed_m_s,
            r.mass_kg * 1e3,
            r.contact_fraction,
            r.penetration_m * 1e3,
            r.penetrating_square_m2 * 1e6,
            r.force_n * 1e3,
            r.force_n * (1.0 + res) * 1e3,
            res
        );
    }
    println!(
        "fit: delta = {:.4} +- {:.4}, mu = {:.3} +- {:.3}, rms relative residual {:.3} ({} rides, {:.0} s)",
        fit.dynamic,
        fit.dynamic_stderr,
        fit.plastic,
        fit.plastic_stderr,
        fit.rms_relative_residual,
        rides.len(),
        started.elapsed().as_secs_f64()
    );
    if !(fit.dynamic >= 0.0 && fit.plastic > 0.0) {
        bail!(
            "the fit is unphysical (delta = {:.4}, mu = {:.3}: both must be positive); not written",
            fit.dynamic,
            fit.plastic
        );
    }
    let mut dem = toml::Table::new();
    let mut put = |k: &str, v: f64| {
        dem.insert(k.to_string(), toml::Value::Float(v));
    };
    put("grain_diameter_m", d);
    put("polydispersity", params.grain.size_spread);
    put(
        "grain_areal_density_kg_m2",
        params.grain.areal_density_kg_m2,
    );
    put("normal_stiffness_n_per_m", params.contact.k_n_n_m);
    put("restitution", params.contact.restitution);
    put("friction", params.contact.friction);
    put("gravity_m_s2", g);
    put("wheel_diameter_m", wheel_d);
    put("paper_wheel_mass_kg", paper_mass);
    put("bed_length_m", params.sim.length_m);
    put("bed_thickness_diameters", args.thickness_diameters);
    put("bed_surface_m", surface_m);
    put("bed_density_kg_m2", rho);
    put("settle_wheel_diameters", args.settle_wheel_diameters);
    put("measure_wheel_diameters", args.measure_wheel_diameters);
    dem.insert("seed".into(), toml::Value::Integer(args.seed as i64));
    let calibration = ReducedCalibration {
        command: std::env::args().collect::<Vec<_>>().join(" "),
        created: chrono::Utc::now().to_rfc3339_opts(chrono::SecondsFormat::Secs, true),
        force_law: ForceLawFit {
            dynamic: fit.dynamic,
            plastic: fit.plastic,
            dynamic_stderr: fit.dynamic_stderr,
            plastic_stderr: fit.plastic_stderr,
            rms_relative_residual: fit.rms_relative_residual,
        },
        dem,
        measurements: rides
            .iter()
            .zip(&fit.relative_residuals)
            .map(|(r, &res)| ForceMeasurement {
                speed_m_s: r.speed_m_s,
                wheel_mass_kg: r.mass_kg,
                penetration_m: r.penetration_m,
                penetrating_square_m2: r.penetrating_square_m2,
                force_n: r.force_n,
                bed_density_kg_m2: rho,
                relative_residual: res,
                contact_fraction: r.contact_fraction,
                samples: r.samples as u32,
            })
            .collect(),
    };
    let text = format!(
        "# Force-law calibration of the reduced model, written by `washboard calibrate reduced`.\n{}",
        toml::to_string(&calibration).context("encoding the calibration")?
    );
    std::fs::write(&args.output, text)
        .with_context(|| format!("writing {}", args.output.display()))?;
    println!("wrote {}", args.output.display());
    Ok(())
}

/// The wheel dropped onto the bed just clear of it, driven at `v`; its
/// penetration history and mean force over the measuring distance.
fn ride(
    bed: &[GrainInit],
    params: &DemParams,
    surface: &washboard_dem::Profile,
    wheel_d: f64,
    v: f64,
    mass_kg: f64,
    args: &ReducedArgs,
) -> anyhow::Result<Ride> {
    let r = wheel_d / 2.0;
    let d = params.grain.diameter_m;
    let top_m = surface.height_m.iter().fold(f64::MIN, |a, &b| a.max(b));
    let mut grains = bed.to_vec();
    grains.push(GrainInit {
        x_m: wheel_d,
        y_m: top_m + r + 0.1 * d,
        radius_m: r,
        vx_m_s: v,
        mass_kg: Some(mass_kg),
        ..GrainInit::default()
    });
    let wheel = (grains.len() - 1) as u32;
    let mut sim = Simulation::new(&grains, params)?;
    sim.set_imposed_vx(wheel, Some(v))?;
    let dt = sim.dt_s();
    let g = -params.sim.gravity_m_s2[1];
    let settle_steps = (args.settle_wheel_diameters * wheel_d / v / dt).ceil() as u64;
    let measure_steps = (args.measure_wheel_diameters * wheel_d / v / dt).ceil() as u64;
    sim.run_steps(settle_steps)?;
    // The wheel's lower contour on the bins of the surface profile.
    let n = surface.height_m.len();
    let bin = params.sim.length_m / n as f64;
    let half = (r / bin).floor() as usize;
    let contour: Vec<f64> = (0..=2 * half)
        .map(|k| {
            let s = (k as f64 - half as f64) * bin;
            r - (r * r - s * s).max(0.0).sqrt()
        })
        .collect();
    // Penetration into the bed as it is now (the bow the wheel pushes
    // included), sampled on the same bins.
    let depth = |sim: &Simulation, x_m: f64, y_bottom: f64| {
        let now = sim.surface_profile(bin);
        let m = now.height_m.len();
        let centre = (x_m / bin).floor() as usize;
        let mut reach = f64::MIN;
        for (k, c) in contour.iter().enumerate() {
            let j = (centre + m + k - half) % m;
            reach = reach.max(now.height_m[j] - c);
        }
        reach - y_bottom
    };
    let every = ((1e-4 / dt).ceil() as u64).max(1);
    let start = sim.grain(wheel)?;
    let (mut sum_z, mut sum_z2, mut total, mut touching) = (0.0, 0.0, 0usize, 0usize);
    let mut z_prev = depth(&sim, start.x_m, start.y_m - r);
    let mut done = 0;
    while done < measure_steps {
        let k = every.min(measure_steps - done);
        sim.run_steps(k)?;
        done += k;
        let w = sim.grain(wheel)?;
        let z = depth(&sim, w.x_m, w.y_m - r);
        total += 1;
        if z > 0.0 {
            sum_z += z;
            if z > z_prev {
                sum_z2 += z * z;
            }
        }
        // body_force includes the weight; the rest is the bed's push.
        if sim.body_force(wheel)?[1] + mass_kg * g > 0.0 {
            touching += 1;
        }
        z_prev = z;
    }
    let end = sim.grain(wheel)?;
    let t = done as f64 * dt;
    let n = total.max(1) as f64;
    Ok(Ride {
        speed_m_s: v,
        mass_kg,
        penetration_m: sum_z / n,
        penetrating_square_m2: sum_z2 / n,
        force_n: mass_kg * (g + (end.vy_m_s - start.vy_m_s) / t),
        contact_fraction: touching as f64 / n,
        samples: total,
    })
}
