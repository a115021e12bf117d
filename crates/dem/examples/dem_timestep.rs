//! Speed against accuracy of the time step: for dt/t_c from 1/200 up to
//! blow-up, the restitution error of a head-on collision (e = 0.5, mass
//! ratios 1 and 5; also its worst case over fractional parts of t_c/dt,
//! where between two steps the contact begins and six pair types: free
//! disks of mass ratio 1, 5 and 31.25, a fixed disk, the floor, the square
//! wheel's face), the energy drift of an elastic frictionless gas, the
//! stability of a settled bed, and the speed (steps per second and simulated
//! seconds per wall second on the bed). Prints a table and writes a CSV.
//!
//! `cargo run --release -p washboard-dem --example dem_timestep [-- --out FILE.csv]`
//!
//! With `-- --law`, instead: the coefficient of the restitution error law
//! (`washboard_dem::timestep`), worst error over `(dt/t_c)^2`, for
//! restitutions 0.02 to 1 and six pair types (free disks of mass ratio 1,
//! 5 and 31.25, a fixed disk, the floor, the square wheel's face), checked
//! against the law's `A(e)` (exits with 1 when the law is below it).
//!
//! The measured stability limit is the largest dt/t_c at which the settled
//! bed (and the gas) ran 0.05 s without a blow-up error and stayed at rest
//! (kinetic energy per grain below 1e-3 m g d); `MAX_STABLE_DT_OVER_TC` in
//! the crate is set at or below it.
#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;
use std::time::Instant;

use washboard_dem::*;

/// The partner of a grain in a binary collision: the pair types of the
/// washboard scenes.
#[derive(Clone, Copy, Debug)]
enum Partner {
    /// A free disk this many times as heavy, coming at 0.3 m/s (1: two
    /// grains; 31.25: the paper's disk wheel, 12.5 d across at 1/5 of the
    /// grain density).
    Free(f64),
    /// A fixed disk of the grain's size (a rough floor's grain, or a grain
    /// frozen by the active zone: both immovable).
    Fixed,
    /// The flat floor (the wall code path, not a pair).
    Floor,
    /// A face of the square wheel (side 12.5 d, mass 31.25 grains; free,
    /// coming at 0.3 m/s).
    Square,
}

impl Partner {
    const ALL: [Partner; 6] = [
        Partner::Free(1.0),
        Partner::Free(5.0),
        Partner::Free(31.25),
        Partner::Fixed,
        Partner::Floor,
        Partner::Square,
    ];

    fn label(self) -> String {
        match self {
            Partner::Free(q) => format!("free disk x{q}"),
            Partner::Fixed => "fixed disk".into(),
            Partner::Floor => "floor".into(),
            Partner::Square => "square face".into(),
        }
    }
}

/// Relative restitution error of a head-on collision at `dt = ratio_dt
/// t_c` (`t_c` of the pair's reduced mass) of a grain (8 mm, the paper's
/// mass) at 0.5 m/s with `partner`, restitution `e`. The contact begins
/// `phase` (in `[0, 1)`) of a step later than at phase 0, so a sweep of
/// phases finds the worst case a bed's random contact times meet.
fn head_on(ratio_dt: f64, partner: Partner, e: f64, phase: f64) -> f64 {
    let mut p = DemParams::default();
    p.contact.restitution = e;
    p.sim.length_m = 1.0;
    p.sim.gravity_m_s2 = [0.0, 0.0];
    p.sim.floor = Floor::None;
    p.sim.force_dt = true;
    let r = 4.0e-3;
    let m = p.grain.mass_of_diameter(2.0 * r);
    // A lone grain on the floor has almost no kinetic energy at its
    // deepest, and the blow-up watch's floor (`m g d`, g taken as 1 m/s^2
    // without gravity) is small against its energy: the rebound reads as
    // a spike when a check falls there. The grain's energy is the scale.
    p.sim.blowup.ke_floor_per_grain_j = Some(0.5 * m * 0.25);
    let (m_eff, partner_v) = match partner {
        Partner::Free(q) => (m * q * m / (m + q * m), -0.3),
        Partner::Square => {
            let q = 31.25;
            (m * q * m / (m + q * m), -0.3)
        }
        Partner::Fixed | Partner::Floor => (m, 0.0),
    };
    let closing = 0.5 - partner_v;
    let dt_s = ratio_dt * p.contact.collision_time_s(m_eff);
    p.sim.time_step = TimeStep::Fixed(dt_s);
    // A gap wider by `closing phase dt` touches `phase` of a step later.
    let gap = 1e-4 + closing * phase * dt_s;
    let mut g = match partner {
        Partner::Floor => {
            p.sim.floor = Floor::Flat { y_m: 0.0 };
            vec![GrainInit {
                x_m: 0.5,
                y_m: r + gap,
                radius_m: r,
                vy_m_s: -0.5,
                ..GrainInit::default()
            }]
        }
        Partner::Square => {
            let side = 12.5 * 2.0 * r;
            vec![
                GrainInit {
                    x_m: 0.3 - r - 1e-4,
                    y_m: 0.5,
                    radius_m: r,
                    vx_m_s: 0.5,
                    ..GrainInit::default()
                },
                GrainInit {
                    vx_m_s: partner_v,
                    ..GrainInit::square(0.3 + 0.5 * side + gap - 1e-4, 0.5, side, 31.25 * m)
                },
            ]
        }
        Partner::Free(_) | Partner::Fixed => vec![
            GrainInit {
                x_m: 0.5 - r - 1e-4,
                y_m: 0.5,
                radius_m: r,
                vx_m_s: 0.5,
                ..GrainInit::default()
            },
            GrainInit {
                x_m: 0.5 + r + gap,
                y_m: 0.5,
                radius_m: r,
                vx_m_s: partner_v,
                mass_kg: match partner {
                    Partner::Free(q) => Some(q * m),
                    _ => None,
                },
                fixed: matches!(partner, Partner::Fixed),
                ..GrainInit::default()
            },
        ],
    };
    if matches!(partner, Partner::Square) {
        // Fixed spectators far away, so that the median radius is a
        // grain's and the square is a big body.
        g.extend((0..4).map(|k| GrainInit {
            x_m: 0.7 + 0.05 * k as f64,
            y_m: 0.2,
            radius_m: r,
            fixed: true,
            ..GrainInit::default()
        }));
    }
    let Ok(mut sim) = Simulation::new(&g, &p) else {
        return f64::NAN;
    };
    // Run until well past the contact.
    let steps = ((4e-4 + 2.0 * 2e-4 / closing) / sim.dt_s()).ceil() as u64 + 2;
    if sim.run_steps(steps).is_err() {
        return f64::NAN;
    }
    let a = sim.grain(0).unwrap();
    let measured = match partner {
        Partner::Floor => a.vy_m_s / 0.5,
        _ => (sim.grain(1).unwrap().vx_m_s - a.vx_m_s) / closing,
    };
    (measured - e).abs() / e
}

/// The worst relative restitution error over the start phases and
/// fractional parts of `t_c / dt` a polydisperse bed meets (each pair has
/// its own reduced mass, so `t_c / dt` is not a whole number for most
/// pairs, and contacts start anywhere between two steps): eight
/// fractional parts of `t_c / dt` (above `1 / ratio_dt`) times four start
/// phases. NaN when any run failed.
fn worst_of_phases(ratio_dt: f64, partner: Partner, e: f64) -> f64 {
    (0..8)
        .flat_map(|u| (0..4).map(move |k| (u, k)))
        .map(|(u, k)| {
            let ratio = 1.0 / (1.0 / ratio_dt + u as f64 / 8.0);
            head_on(ratio, partner, e, k as f64 / 4.0)
        })
        .fold(0.0f64, |a, x| {
            if a.is_nan() || x.is_nan() {
                f64::NAN
            } else {
                a.max(x)
            }
        })
}

fn gas_drift(ratio_dt: f64, sim_time_s: f64) -> (f64, bool) {
    let d = 8.0e-3;
    let n_side = 8;
    let pitch = 1.15 * d * 1.2;
    let l = n_side as f64 * pitch;
    let mut p = DemParams::default();
    p.sim.length_m = l;
    p.sim.gravity_m_s2 = [0.0, 0.0];
    p.contact.restitution = 1.0;
    p.contact.friction = 0.0;
    p.sim.floor = Floor::Flat { y_m: 0.0 };
    p.sim.ceiling_y_m = Some(l);
    p.sim.time_step = TimeStep::StepsPerCollision(1.0 / ratio_dt);
    p.sim.force_dt = true;
    let mut rng = rng::Rng::new(3);
    let mut g = Vec::new();
    for i in 0..n_side {
        for j in 0..n_side {
            g.push(GrainInit {
                x_m: (i as f64 + 0.5) * pitch,
                y_m: (j as f64 + 0.5) * pitch,
                radius_m: 0.5 * d * rng.range(0.8, 1.2),
                vx_m_s: 0.3 * rng.normal(),
                vy_m_s: 0.3 * rng.normal(),
                omega_rad_s: 10.0 * rng.normal(),
                ..GrainInit::default()
            });
        }
    }
    let mut sim = Simulation::new(&g, &p).unwrap();
    let e0 = sim.total_energy_j();
    let total = (sim_time_s / sim.dt_s()).round() as u64;
    let chunk = (total / 50).max(1);
    let mut worst = 0.0_f64;
    let mut done = 0;
    while done < total {
        if sim.run_steps(chunk).is_err() {
            return (f64::NAN, false);
        }
        done += chunk;
        let e = sim.total_energy_j();
        if !e.is_finite() {
            return (f64::NAN, false);
        }
        worst = worst.max((e - e0).abs() / e0);
    }
    (worst, worst < 0.5)
}

/// (stable, steps per second, simulated seconds per wall second)
fn bed_run(bed: &[GrainInit], p0: &DemParams, ratio_dt: f64, sim_time_s: f64) -> (bool, f64, f64) {
    let mut p = p0.clone();
    p.sim.time_step = TimeStep::StepsPerCollision(1.0 / ratio_dt);
    p.sim.force_dt = true;
    p.sim.threads = 1;
    let mut sim = match Simulation::new(bed, &p) {
        Ok(s) => s,
        Err(_) => return (false, f64::NAN, f64::NAN),
    };
    let steps = (sim_time_s / sim.dt_s()).round() as u64;
    let t0 = Instant::now();
    let res = sim.run_steps(steps);
    let wall = t0.elapsed().as_secs_f64();
    let m = p.grain.mass_of_diameter(p.grain.diameter_m);
    let rest = sim.kinetic_energy_j() / (sim.len() as f64) < 1e-3 * m * 9.81 * p.grain.diameter_m;
    (
        res.is_ok() && rest,
        steps as f64 / wall,
        steps as f64 * sim.dt_s() / wall,
    )
}

fn main() -> Result<(), DemError> {
    let args: Vec<String> = std::env::args().collect();
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|k| args.get(k + 1))
        .cloned()
        .unwrap_or_else(|| "dem_timestep.csv".to_string());
    if args.iter().any(|a| a == "--law") {
        error_law();
        return Ok(());
    }
    // A small settled bed (40 x 10 diameters, ~400 disks) for stability and speed.
    let mut p = DemParams::default();
    p.sim.length_m = 40.0 * p.grain.diameter_m;
    let bed_params = BedParams {
        thickness_diameters: 10.0,
        placement: Placement::Lattice,
        settle_damping_1_s: 30.0,
        ..BedParams::default()
    };
    let (bed_sim, rep) = make_bed(&bed_params, &p)?;
    let bed = bed_sim.to_grain_inits();
    eprintln!(
        "bed: {} disks, height {:.1} mm",
        rep.free_grains,
        rep.mean_height_m * 1e3
    );
    let gas_time = 100_000.0 / 50.0 * bed_sim.collision_time_s() / 5.0;
    // The default step (the tolerance's, at e = 0.5) among them.
    let default = dt_over_tc_for_tolerance(DEFAULT_RESTITUTION_TOLERANCE, 0.5)?;
    let ratios: &[f64] = &[
        1.0 / 200.0,
        1.0 / 100.0,
        1.0 / 70.0,
        1.0 / 50.0,
        1.0 / 35.0,
        default,
        1.0 / 25.0,
        1.0 / 20.0,
        1.0 / 15.0,
        1.0 / 10.0,
        1.0 / 8.0,
        1.0 / 6.0,
        1.0 / 5.0,
        1.0 / 4.0,
        1.0 / 3.5,
        1.0 / 3.0,
        1.0 / 2.5,
        1.0 / 2.0,
        1.0 / 1.5,
        1.0,
    ];
    let mut csv = String::from(
        "dt_over_tc,restitution_rel_error_m1,restitution_rel_error_m5,restitution_rel_error_worst,gas_energy_rel_drift,gas_stable,bed_stable,steps_per_s,sim_s_per_wall_s\n",
    );
    println!(
        "| dt/t_c | e error (m1) | e error (m5) | e error, worst of t_c/dt + 0..7/8, 4 phases and 6 pair types | gas energy drift | gas stable | bed stable | steps/s (400 disks) | simulated s per wall s |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | :---: | :---: | ---: | ---: |");
    let mut limit = 0.0;
    let mut all_stable_so_far = true;
    let mut base_speed = None;
    for &r in ratios {
        let e1 = head_on(r, Partner::Free(1.0), 0.5, 0.0);
        let e5 = head_on(r, Partner::Free(5.0), 0.5, 0.0);
        // The worst case over the phases and over every pair type.
        let worst = Partner::ALL
            .iter()
            .map(|&q| worst_of_phases(r, q, 0.5))
            .fold(0.0f64, |a, x| {
                if a.is_nan() || x.is_nan() {
                    f64::NAN
                } else {
                    a.max(x)
                }
            });
        let (drift, gas_ok) = gas_drift(r, gas_time);
        let (bed_ok, sps, simsps) = bed_run(&bed, &p, r, 0.05);
        let b = *base_speed.get_or_insert(simsps);
        if all_stable_so_far && gas_ok && bed_ok {
            limit = r;
        } else {
            all_stable_so_far = false;
        }
        println!(
            "| 1/{:.1} | {e1:.2e} | {e5:.2e} | {worst:.2e} | {drift:.2e} | {} | {} | {sps:.3e} | {simsps:.3e} ({:.1}x) |",
            1.0 / r,
            if gas_ok { "yes" } else { "no" },
            if bed_ok { "yes" } else { "no" },
            simsps / b
        );
        writeln!(
            csv,
            "{r:.6},{e1:.6e},{e5:.6e},{worst:.6e},{drift:.6e},{},{},{sps:.6e},{simsps:.6e}",
            gas_ok as u8, bed_ok as u8
        )
        .unwrap();
        if !gas_ok && !bed_ok {
            break;
        }
    }
    std::fs::write(&out, csv).map_err(|error| DemError::Io {
        path: out.clone().into(),
        error,
    })?;
    println!(
        "\nmeasured stability limit: dt/t_c = {limit:.3} (1/{:.1}); the engine refuses dt > {MAX_STABLE_DT_OVER_TC} t_c unless forced",
        1.0 / limit
    );
    println!("CSV written to {out}");
    Ok(())
}

/// The error law's coefficient (`washboard_dem::timestep`), measured: for
/// each restitution and pair type, the worst relative restitution error
/// (`worst_of_phases`) over `(dt/t_c)^2` at each step up to `t_c / 10`,
/// and beyond it to the stability limit; then the largest at or below
/// `t_c / 10` against the law's `A(e)`, which must not be smaller.
fn error_law() {
    let ratios = [
        1.0 / 200.0,
        1.0 / 100.0,
        1.0 / 50.0,
        1.0 / 35.0,
        1.0 / 25.0,
        1.0 / 20.0,
        1.0 / 10.0,
        1.0 / 6.5,
        1.0 / 5.0,
        1.0 / 3.6,
    ];
    let es = [
        0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0,
    ];
    let mut header = String::from("| e | pair |");
    for r in ratios {
        write!(header, " t_c/{:.1} |", 1.0 / r).unwrap();
    }
    println!("{header} largest to t_c/10 | law A(e) |");
    println!("|{}", " ---: |".repeat(ratios.len() + 4));
    let mut bad = 0;
    for &e in &es {
        let mut largest = 0.0f64;
        for &q in &Partner::ALL {
            let mut line = format!("| {e:.2} | {} |", q.label());
            for &r in &ratios {
                let a = worst_of_phases(r, q, e) / (r * r);
                if r <= ERROR_LAW_MAX_DT_OVER_TC {
                    largest = if a.is_nan() { a } else { largest.max(a) };
                }
                write!(line, " {a:.2} |").unwrap();
            }
            println!("{line} | |");
        }
        let law = restitution_error_coefficient(e);
        let ok = law.is_none_or(|a| largest <= a);
        bad += usize::from(!ok);
        println!(
            "| {e:.2} | all | {} {largest:.2} | {} |{}",
            " |".repeat(ratios.len()),
            law.map_or("none".to_string(), |a| format!("{a:.2}")),
            if ok { "" } else { " LAW TOO SMALL" }
        );
    }
    if bad > 0 {
        println!("\nthe law's A(e) is below the measured coefficient at {bad} restitutions");
        std::process::exit(1);
    }
    println!("\nthe law's A(e) covers every measured coefficient up to t_c/10");
}
