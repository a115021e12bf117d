//! Speed against accuracy of the time step: for dt/t_c from 1/200 up to
//! blow-up, the restitution error of a head-on collision (e = 0.5, mass
//! ratios 1 and 5; also its worst case over fractional parts of t_c/dt
//! and where between two steps the contact begins, with a fixed partner
//! too), the energy drift of an elastic frictionless gas, the
//! stability of a settled bed, and the speed (steps per second and simulated
//! seconds per wall second on the bed). Prints a table and writes a CSV.
//!
//! `cargo run --release -p washboard-dem --example dem_timestep [-- --out FILE.csv]`
//!
//! The measured stability limit is the largest dt/t_c at which the settled
//! bed (and the gas) ran 0.05 s without a blow-up error and stayed at rest
//! (kinetic energy per grain below 1e-3 m g d); `MAX_STABLE_DT_OVER_TC` in
//! the crate is set at or below it.
#![allow(clippy::unwrap_used)]

use std::fmt::Write as _;
use std::time::Instant;

use washboard_dem::*;

/// Relative restitution error of a head-on collision at `dt = ratio_dt
/// t_c` (`t_c` of the pair's reduced mass) of a grain at 0.5 m/s with a
/// partner `mass_ratio` times as heavy coming at 0.3 m/s, or with a fixed
/// one (`None`). The contact begins `phase` (in `[0, 1)`) of a step later
/// than at phase 0, so a sweep of phases finds the worst case a bed's
/// random contact times meet.
fn head_on(ratio_dt: f64, mass_ratio: Option<f64>, phase: f64) -> f64 {
    let mut p = DemParams::default();
    p.sim.length_m = 1.0;
    p.sim.gravity_m_s2 = [0.0, 0.0];
    p.sim.floor = Floor::None;
    p.sim.force_dt = true;
    let r = 4.0e-3;
    let m = p.grain.mass_of_diameter(2.0 * r);
    let (m_eff, partner_v) = match mass_ratio {
        Some(q) => (m * q * m / (m + q * m), -0.3),
        None => (m, 0.0),
    };
    let closing = 0.5 - partner_v;
    let dt_s = ratio_dt * p.contact.collision_time_s(m_eff);
    p.sim.dt_s = Some(dt_s);
    // A gap wider by `closing phase dt` touches `phase` of a step later.
    let later_m = closing * phase * dt_s;
    let g = [
        GrainInit {
            x_m: 0.5 - r - 1e-4,
            y_m: 0.5,
            radius_m: r,
            vx_m_s: 0.5,
            ..GrainInit::default()
        },
        GrainInit {
            x_m: 0.5 + r + 1e-4 + later_m,
            y_m: 0.5,
            radius_m: r,
            vx_m_s: partner_v,
            mass_kg: mass_ratio.map(|q| q * m),
            fixed: mass_ratio.is_none(),
            ..GrainInit::default()
        },
    ];
    let Ok(mut sim) = Simulation::new(&g, &p) else {
        return f64::NAN;
    };
    // Run until well past the contact.
    let steps = ((4e-4 + 2.0 * 2e-4 / closing) / sim.dt_s()).ceil() as u64 + 2;
    if sim.run_steps(steps).is_err() {
        return f64::NAN;
    }
    let (a, b) = (sim.grain(0).unwrap(), sim.grain(1).unwrap());
    let e = (b.vx_m_s - a.vx_m_s) / closing;
    (e - 0.5).abs() / 0.5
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
    p.sim.steps_per_collision = 1.0 / ratio_dt;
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
    p.sim.steps_per_collision = 1.0 / ratio_dt;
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
    let ratios: &[f64] = &[
        1.0 / 200.0,
        1.0 / 100.0,
        1.0 / 70.0,
        1.0 / 50.0,
        1.0 / 35.0,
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
        "| dt/t_c | e error (m1) | e error (m5) | e error, worst of t_c/dt + 0..7/8 and 4 phases (m1, m5, fixed) | gas energy drift | gas stable | bed stable | steps/s (400 disks) | simulated s per wall s |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | :---: | :---: | ---: | ---: |");
    let mut limit = 0.0;
    let mut all_stable_so_far = true;
    let mut base_speed = None;
    for &r in ratios {
        let e1 = head_on(r, Some(1.0), 0.0);
        let e5 = head_on(r, Some(5.0), 0.0);
        // Worst case a polydisperse bed meets: t_c / dt is not a whole
        // number for most pairs (each pair has its own reduced mass), and
        // contacts start anywhere between two steps. Eight fractional
        // parts of t_c / dt times four start phases, for mass ratios 1 and
        // 5 and a fixed partner.
        let worst = (0..8)
            .flat_map(|u| (0..4).map(move |k| (u, k)))
            .flat_map(|(u, k)| {
                let ratio = 1.0 / (1.0 / r + u as f64 / 8.0);
                let phase = k as f64 / 4.0;
                [Some(1.0), Some(5.0), None].map(|q| head_on(ratio, q, phase))
            })
            .fold(0.0f64, |a, e| {
                if a.is_nan() || e.is_nan() {
                    f64::NAN
                } else {
                    a.max(e)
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
