//! `washboard calibrate reduced`: fit the reduced model's force law to DEM
//! measurements of the force on the wheel.
//!
//! The paper's wheel is dragged over a settled DEM bed at an imposed
//! depth and speed (`washboard_dem::WheelVertical::ImposedDepth`: its
//! lowest point held `z` below the bed's mean surface, its horizontal
//! speed imposed, free to rotate), on a grid of speeds and depths. After
//! a transient (the bow it pushes builds up) the bed's force on the wheel
//! is averaged over a window: the lift `F_z` and the drag. Eq. 1 of the
//! paper for a wheel held at depth `z`, which penetrates fresh sand at its
//! front all the time, is `F_z = delta rho v^2 z + mu rho g z^2` (`rho`:
//! the bed's 2D density), linear in `delta` and `mu`; the grid is fitted
//! by least squares on relative residuals (`washboard_reduced::fit`).
//! `--wheel-grain-ratio` keeps the wheel (100 mm, 5 g) and shrinks the
//! grains under it, so the law can be measured with the bow made of many
//! grains rather than a few; depths can be given in mm or wheel radii so
//! that grain sizes are compared at the same depths.
//! (This replaces riding the wheel freely: the light paper wheel hops on
//! grain impacts and never resolves the continuum depth, so that fit gave
//! a negative `mu`.)
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use indicatif::{ProgressBar, ProgressStyle};
use washboard_dem::{
    BedParams, DemParams, ForceWindow, Simulation, Washboard, WheelParams, WheelVertical, make_bed,
};
use washboard_reduced::{
    ForceFit, ForceSample, fit_force_law, fit_power_law, log_log_slope,
    residuals_by_speed_and_depth,
};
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

/// Fit the reduced model's force law, F_z = delta rho v^2 z + mu rho g z^2
/// (the paper's Eq. 1 for a penetrating wheel), to the lift measured on
/// the DEM wheel dragged over a settled bed at imposed speeds v and depths
/// z. Prints the grid of measurements (lift, drag), the fit with standard
/// errors and residuals, and writes them with the DEM parameters to OUTPUT
/// (TOML), which a reduced scene names with `calibration = "..."`, when
/// the fit is physical (both coefficients positive, rms relative residual
/// at most --max-rms-residual). The default grid takes about 2 minutes on
/// two cores, most of it the slow wheels (many steps for their distance).
///
/// The wheel is always the paper's, 100 mm across and 5 g; the grains are
/// --wheel-grain-ratio times smaller (8 mm by default) with the same 2D
/// density, so a grain's mass goes as d^2, and the time step (the DEM
/// engine's default, chosen for a 0.5 % restitution error: t_c/31.9 of
/// the lightest pair) as d. The cost of a drag goes about as the cube of
/// the ratio (grains times steps): 25 costs 8 times the default, 50 64
/// times.
#[derive(Debug, clap::Args)]
struct ReducedArgs {
    /// Calibration file to write.
    #[arg(short, long)]
    output: PathBuf,
    /// Wheel speeds (m/s), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.5,1,2,3")]
    speeds: Vec<f64>,
    /// Depths of the wheel's lowest point below the settled bed's mean
    /// surface, comma-separated, in --depth-unit (grain diameters by
    /// default).
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1,2")]
    depths: Vec<f64>,
    /// Unit of --depths: mean grain diameters, millimetres or wheel radii
    /// (50 mm). Give mm or wheel-radii to compare grain sizes at the same
    /// depths.
    #[arg(long, value_enum, default_value_t = DepthUnit::GrainDiameters)]
    depth_unit: DepthUnit,
    /// Wheel diameter in mean grain diameters. The wheel stays 100 mm and
    /// 5 g; the grain diameter is 100 mm divided by this (8 mm at 12.5,
    /// the paper's).
    #[arg(long, default_value_t = WHEEL_DIAMETER_RATIO)]
    wheel_grain_ratio: f64,
    /// Length of the periodic bed, in mean grain diameters. Default: 5.12
    /// wheel diameters (512 mm; 64 grain diameters at the default ratio).
    #[arg(long)]
    length_diameters: Option<f64>,
    /// Bed thickness, in mean grain diameters. Default: 0.8 wheel
    /// diameters (80 mm; 10 grain diameters at the default ratio). It must
    /// be at least twice the deepest depth and leave at least 3 grains
    /// under the wheel.
    #[arg(long)]
    thickness_diameters: Option<f64>,
    /// Distance the wheel travels before measuring (transient), in wheel
    /// diameters.
    #[arg(long, default_value_t = 1.0)]
    settle_wheel_diameters: f64,
    /// Distance measured over, in wheel diameters (must fit, with the
    /// transient, in one pass of the box less two wheel diameters: the
    /// wheel does not meet its own track).
    #[arg(long, default_value_t = 2.0)]
    measure_wheel_diameters: f64,
    /// Largest rms relative residual of a fit that is written.
    #[arg(long, default_value_t = 0.3)]
    max_rms_residual: f64,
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

/// The paper's wheel against the grains: 12.5 mean diameters, 1/5 the
/// grains' 2D density.
const WHEEL_DIAMETER_RATIO: f64 = 12.5;
const WHEEL_DENSITY_RATIO: f64 = 0.2;
/// Default bed, in grain diameters at the paper's ratio (scaled with the
/// ratio, so the bed keeps its size in metres: 512 mm by 80 mm).
const PAPER_LENGTH_DIAMETERS: f64 = 64.0;
const PAPER_THICKNESS_DIAMETERS: f64 = 10.0;
/// Grains under the deepest point of the wheel, at least: fewer and the
/// floor, not the bed, holds the wheel up.
const MIN_GRAINS_UNDER_WHEEL: f64 = 3.0;
/// A smaller wheel is not a big body of the engine (its radius must
/// exceed twice the median grain radius) and no longer a wheel on a bed.
const MIN_WHEEL_GRAIN_RATIO: f64 = 4.0;

/// Unit of `--depths`.
#[derive(Debug, Clone, Copy, PartialEq, clap::ValueEnum)]
enum DepthUnit {
    /// Mean grain diameters.
    GrainDiameters,
    /// Millimetres.
    Mm,
    /// Wheel radii (50 mm).
    WheelRadii,
}

impl DepthUnit {
    /// Metres per unit, for grains of mean diameter `d_m` under a wheel of
    /// diameter `wheel_m`.
    fn metres(self, d_m: f64, wheel_m: f64) -> f64 {
        match self {
            DepthUnit::GrainDiameters => d_m,
            DepthUnit::Mm => 1e-3,
            DepthUnit::WheelRadii => 0.5 * wheel_m,
        }
    }
}

/// Force samples per window: every 5 steps, i.e. 6.4 per collision time
/// of the lightest pair at the default `dt = t_c / 31.9` (more for the
/// heavier pairs), so each grain impact is sampled.
const SAMPLE_EVERY_STEPS: u64 = 5;

/// One drag of the wheel at imposed depth and speed.
struct Drag {
    speed_m_s: f64,
    depth_m: f64,
    window: ForceWindow,
}

fn check_list(name: &str, values: &[f64], ok: fn(f64) -> bool, what: &str) -> anyhow::Result<()> {
    if values.is_empty() {
        bail!("--{name}: give at least one value");
    }
    for &v in values {
        if !(v.is_finite() && ok(v)) {
            bail!("--{name}: {v} is not {what}");
        }
    }
    Ok(())
}

fn reduced(args: ReducedArgs) -> anyhow::Result<()> {
    if args.output.exists() && !args.force {
        bail!(
            "{} exists; give --force to replace it",
            args.output.display()
        );
    }
    check_list("speeds", &args.speeds, |v| v > 0.0, "a positive speed")?;
    check_list("depths", &args.depths, |v| v > 0.0, "a positive depth")?;
    let ratio = args.wheel_grain_ratio;
    if !(ratio.is_finite() && ratio >= MIN_WHEEL_GRAIN_RATIO) {
        bail!(
            "--wheel-grain-ratio: {ratio} must be at least {MIN_WHEEL_GRAIN_RATIO} (the wheel must be several grains across)"
        );
    }
    let scale = ratio / WHEEL_DIAMETER_RATIO;
    let length_diameters = args
        .length_diameters
        .unwrap_or(PAPER_LENGTH_DIAMETERS * scale);
    let thickness_diameters = args
        .thickness_diameters
        .unwrap_or(PAPER_THICKNESS_DIAMETERS * scale);
    for (name, v) in [
        ("length-diameters", length_diameters),
        ("thickness-diameters", thickness_diameters),
        ("measure-wheel-diameters", args.measure_wheel_diameters),
        ("max-rms-residual", args.max_rms_residual),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("--{name}: {v} must be positive");
        }
    }
    if !(args.settle_wheel_diameters.is_finite() && args.settle_wheel_diameters >= 0.0) {
        bail!(
            "--settle-wheel-diameters: {} must be at least 0",
            args.settle_wheel_diameters
        );
    }
    let travel = args.settle_wheel_diameters + args.measure_wheel_diameters;
    let mut params = DemParams::default();
    // The paper's wheel, sized on the paper's grains: 100 mm, 5 g.
    let paper_wheel = WheelParams::relative(
        params.grain.diameter_m,
        params.grain.areal_density_kg_m2,
        WHEEL_DIAMETER_RATIO,
        WHEEL_DENSITY_RATIO,
        1.0,
    );
    let wheel_d = paper_wheel.diameter_m;
    // `scale` is exactly 1 at the default ratio, so the default run is the
    // paper's grains to the bit.
    params.grain.diameter_m /= scale;
    let d = params.grain.diameter_m;
    let depths_m: Vec<f64> = args
        .depths
        .iter()
        .map(|&z| z * args.depth_unit.metres(d, wheel_d))
        .collect();
    let max_depth_m = depths_m.iter().fold(0.0_f64, |a, &b| a.max(b));
    let thickness_m = thickness_diameters * d;
    if max_depth_m > 0.5 * thickness_m || max_depth_m > thickness_m - MIN_GRAINS_UNDER_WHEEL * d {
        bail!(
            "--depths: the deepest, {:.2} mm ({:.2} grain diameters), needs a bed at least twice as thick and {MIN_GRAINS_UNDER_WHEEL} grains thicker; the bed is {:.2} mm ({thickness_diameters} grain diameters): thicken it with --thickness-diameters",
            max_depth_m * 1e3,
            max_depth_m / d,
            thickness_m * 1e3
        );
    }
    params.sim.length_m = length_diameters * d;
    if travel * wheel_d > params.sim.length_m - 2.0 * wheel_d {
        bail!(
            "the wheel would travel {:.2} m, more than one pass of the {:.2} m box less two wheel diameters: lengthen --length-diameters or shorten the distances",
            travel * wheel_d,
            params.sim.length_m
        );
    }
    let bed = BedParams {
        thickness_diameters,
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
    let surface_m = settled.surface_profile(d / 8.0).mean_m();
    let rho = bed_density(&settled, &params, surface_m);
    let g = -params.sim.gravity_m_s2[1];
    let dt = settled.dt_s();
    if !args.quiet {
        eprintln!(
            "bed: {} grains of {:.2} mm ({:.0} mm x {:.0} mm), surface at {:.1} mm, 2D density {rho:.3} kg/m^2; wheel {:.0} mm ({ratio} grains), {:.2} g; dt {:.3} us",
            report.free_grains,
            d * 1e3,
            params.sim.length_m * 1e3,
            thickness_m * 1e3,
            surface_m * 1e3,
            wheel_d * 1e3,
            paper_wheel.mass_kg * 1e3,
            dt * 1e6
        );
    }
    let grid: Vec<(f64, f64)> = args
        .speeds
        .iter()
        .flat_map(|&v| depths_m.iter().map(move |&z| (v, z)))
        .collect();
    let steps_of = |distance_m: f64, v: f64| (distance_m / v / dt).ceil() as u64;
    let total: u64 = grid
        .iter()
        .map(|&(v, _)| steps_of(travel * wheel_d, v))
        .sum();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total).with_style(
            ProgressStyle::with_template(
                "{bar:30} {percent:>3}% of the steps, drag {msg}  {per_sec}  ETA {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        )
    };
    let started = Instant::now();
    let mut drags = Vec::new();
    for (i, &(v, z)) in grid.iter().enumerate() {
        bar.set_message(format!(
            "{}/{}: v = {v} m/s, z = {:.2} d",
            i + 1,
            grid.len(),
            z / d
        ));
        let wheel = WheelParams {
            speed_m_s: v,
            ..paper_wheel
        };
        let settle = steps_of(args.settle_wheel_diameters * wheel_d, v);
        let measure = steps_of(args.measure_wheel_diameters * wheel_d, v);
        let window = drag(&settled, &params, &wheel, z, settle, measure).with_context(|| {
            format!("the DEM drag at {v} m/s, {:.2} grain diameters deep", z / d)
        })?;
        if !args.quiet {
            // Each drag as it ends, so a long run's log holds what it has
            // measured even if it is stopped.
            bar.suspend(|| {
                eprintln!(
                    "drag {}/{}: v = {v} m/s, z = {:.2} mm: lift {:.2} mN, drag {:.2} mN ({:.0} s)",
                    i + 1,
                    grid.len(),
                    z * 1e3,
                    window.fz_n * 1e3,
                    -window.fx_n * 1e3,
                    started.elapsed().as_secs_f64()
                )
            });
        }
        drags.push(Drag {
            speed_m_s: v,
            depth_m: z,
            window,
        });
        bar.inc(settle + measure);
    }
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let samples: Vec<ForceSample> = drags
        .iter()
        .map(|r| ForceSample {
            z_m: r.depth_m,
            speed_m_s: r.speed_m_s,
            force_n: r.window.fz_n,
            rho_kg_m2: rho,
            gravity_m_s2: g,
        })
        .collect();
    let fit = fit_force_law(&samples).context("fitting the force law")?;
    print_table(&drags, &fit, d, wheel_d);
    println!(
        "fit: delta = {:.4} +- {:.4}, mu = {:.3} +- {:.3}, rms relative residual {:.3} ({} drags, {:.0} s of wall time)",
        fit.dynamic,
        fit.dynamic_stderr,
        fit.plastic,
        fit.plastic_stderr,
        fit.rms_relative_residual,
        drags.len(),
        wall_s
    );
    print_residuals_by(&samples, &fit, d);
    print_power_law(&samples, &args.speeds);
    if let Some(why) = unphysical(&fit, args.max_rms_residual) {
        bail!("the fit is not physical ({why}); not written");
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
    put("wheel_grain_ratio", ratio);
    put("dt_s", dt);
    put("wheel_mass_kg", paper_wheel.mass_kg);
    put("bed_length_m", params.sim.length_m);
    put("bed_thickness_diameters", thickness_diameters);
    put("bed_surface_m", surface_m);
    put("bed_density_kg_m2", rho);
    put("settle_wheel_diameters", args.settle_wheel_diameters);
    put("measure_wheel_diameters", args.measure_wheel_diameters);
    put("wall_time_s", wall_s);
    dem.insert("seed".into(), toml::Value::Integer(args.seed as i64));
    dem.insert(
        "sample_every_steps".into(),
        toml::Value::Integer(SAMPLE_EVERY_STEPS as i64),
    );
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
        measurements: drags
            .iter()
            .zip(&fit.relative_residuals)
            .map(|(r, &res)| ForceMeasurement {
                speed_m_s: r.speed_m_s,
                depth_m: r.depth_m,
                lift_n: r.window.fz_n,
                lift_stderr_n: r.window.fz_stderr_n,
                lift_halves_n: r.window.fz_halves_n.to_vec(),
                drag_n: -r.window.fx_n,
                bed_density_kg_m2: rho,
                relative_residual: res,
                contact_fraction: r.window.contact_fraction,
                samples: r.window.samples as u32,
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

/// The paper's 2D density: mass of the free grains per unit area of the
/// bed (its floor at y = 0, its surface at `surface_m`).
fn bed_density(bed: &Simulation, params: &DemParams, surface_m: f64) -> f64 {
    let mass: f64 = bed
        .to_grain_inits()
        .iter()
        .filter(|g| !g.fixed)
        .map(|g| {
            g.mass_kg
                .unwrap_or_else(|| params.grain.mass_of_diameter(2.0 * g.radius_m))
        })
        .sum();
    mass / (params.sim.length_m * surface_m)
}

/// Why a fit is not written, if it is not.
fn unphysical(fit: &ForceFit, max_rms: f64) -> Option<String> {
    if !(fit.dynamic > 0.0 && fit.plastic > 0.0) {
        Some(format!(
            "delta = {:.4}, mu = {:.3}: both must be positive",
            fit.dynamic, fit.plastic
        ))
    } else if fit.rms_relative_residual.is_nan() || fit.rms_relative_residual > max_rms {
        Some(format!(
            "rms relative residual {:.3} above --max-rms-residual {max_rms}",
            fit.rms_relative_residual
        ))
    } else {
        None
    }
}

fn print_table(drags: &[Drag], fit: &ForceFit, d: f64, wheel_d: f64) {
    println!(
        "{:>6} {:>6} {:>7} {:>6} {:>8} {:>8} {:>13} {:>8} {:>8} {:>9}",
        "v m/s",
        "z d",
        "z mm",
        "z/R",
        "contact",
        "lift mN",
        "halves mN",
        "drag mN",
        "fit mN",
        "residual"
    );
    for (r, res) in drags.iter().zip(&fit.relative_residuals) {
        let w = &r.window;
        println!(
            "{:>6.2} {:>6.2} {:>7.2} {:>6.3} {:>8.2} {:>8.2} {:>6.2} {:>6.2} {:>8.2} {:>8.2} {:>+9.3}",
            r.speed_m_s,
            r.depth_m / d,
            r.depth_m * 1e3,
            r.depth_m / (0.5 * wheel_d),
            w.contact_fraction,
            w.fz_n * 1e3,
            w.fz_halves_n[0] * 1e3,
            w.fz_halves_n[1] * 1e3,
            -w.fx_n * 1e3,
            w.fz_n * (1.0 + res) * 1e3,
            res
        );
    }
}

/// The fit's rms relative residual at each speed and at each depth of the
/// grid: where Eq. 1 fails, not only how much.
fn print_residuals_by(samples: &[ForceSample], fit: &ForceFit, d: f64) {
    let by = residuals_by_speed_and_depth(samples, &fit.relative_residuals);
    let speeds: Vec<String> = by
        .speed_m_s
        .iter()
        .map(|(v, rms, _)| format!("{v} m/s {rms:.3}"))
        .collect();
    let depths: Vec<String> = by
        .depth_m
        .iter()
        .map(|(z, rms, _)| format!("{:.2} d {rms:.3}", z / d))
        .collect();
    println!("rms relative residual by speed: {}", speeds.join(", "));
    println!("rms relative residual by depth: {}", depths.join(", "));
}

/// How the lift grows with speed and depth, whatever the law: a power
/// law through the grid, and the depth exponent at each speed (Eq. 1
/// wants it between 1 and 2).
fn print_power_law(samples: &[ForceSample], speeds: &[f64]) {
    match fit_power_law(samples) {
        Ok(p) => println!(
            "power law: lift ~ v^{:.2} z^{:.2} (+- {:.2}, {:.2}; rms log residual {:.3})",
            p.speed_exponent,
            p.depth_exponent,
            p.speed_exponent_stderr,
            p.depth_exponent_stderr,
            p.rms_log_residual
        ),
        Err(e) => println!("power law: not determined ({e})"),
    }
    let mut at_speed = Vec::new();
    let mut seen: Vec<f64> = Vec::new();
    for &v in speeds {
        if seen.contains(&v) {
            continue;
        }
        seen.push(v);
        let points: Vec<(f64, f64)> = samples
            .iter()
            .filter(|s| s.speed_m_s == v)
            .map(|s| (s.z_m, s.force_n))
            .collect();
        if let Some(b) = log_log_slope(&points) {
            at_speed.push(format!("z^{b:.2} at {v} m/s"));
        }
    }
    if !at_speed.is_empty() {
        println!("depth exponent at each speed: {}", at_speed.join(", "));
    }
}

/// The wheel dragged `depth_m` deep at its speed: `settle` steps of
/// transient, then the force averaged over `measure` steps.
fn drag(
    bed: &Simulation,
    params: &DemParams,
    wheel: &WheelParams,
    depth_m: f64,
    settle: u64,
    measure: u64,
) -> anyhow::Result<ForceWindow> {
    let mut wb =
        Washboard::with_vertical(bed, params, wheel, WheelVertical::ImposedDepth { depth_m })?;
    wb.advance(settle)?;
    Ok(wb.mean_bed_force(measure, SAMPLE_EVERY_STEPS)?)
}
