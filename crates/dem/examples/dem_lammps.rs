//! The LAMMPS comparison (driven by `scripts/lammps/compare.sh`).
//!
//! ```text
//! dem_lammps export DIR [--copies 12] [--steps 4000] [--vel 0.05]
//! dem_lammps run DIR [--threads 1]
//! dem_lammps compare DIR
//! ```
//!
//! `export` writes one grain table `DIR/bed.csv` (the settled base bed tiled
//! `copies` times, ~2,060 disks each, with random velocities of rms `vel`
//! m/s per component so the two engines have something to dissipate), and
//! from it the LAMMPS data file `DIR/bed.data` and input `DIR/in.bed`.
//! `run` runs our engine from `DIR/bed.csv` for the same steps and time
//! step, one thread, and writes `DIR/ours_ke.txt` and `DIR/ours_final.csv`.
//! `compare` reads LAMMPS's log and final dump and prints speed and
//! agreement.
//!
//! Parameter conversion (SI units in both):
//! - normal stiffness `Kn = k_n` (Hooke, force/distance), `Kt = k_t`;
//! - LAMMPS's normal damping is `m_eff gamma_n v_n` with one `gamma_n` (1/s)
//!   for all pairs; ours is `2 sqrt(m_eff k_n)(-ln e)/sqrt(pi^2+ln^2 e) v_n`
//!   per pair. We set `gamma_n = 2 sqrt(k_n / m_ref)(-ln e)/sqrt(pi^2+ln^2 e)`
//!   with `m_ref` the reduced mass of two mean (8 mm) grains for grain pairs
//!   and the mean grain mass for `fix wall/gran`, so the mean pair has the
//!   same `e` in both; other pairs differ in LAMMPS by `sqrt(m_eff/m_ref)`
//!   in damping (e between ~0.44 and ~0.56 for the +-20 % sizes);
//! - `gamma_t = 0` (no tangential dashpot in our law), `xmu = mu`,
//!   `dampflag = 0`;
//! - 2D disc masses: LAMMPS's `read_data` computes `mass = 4/3 pi r^3 rho`
//!   even in 2D, so each atom's density is written as `m / (4/3 pi r^3)`;
//!   `fix nve/sphere disc` uses the disc inertia `m r^2 / 2` as we do;
//! - the same skin (0.25 d), time step and step count; `fix enforce2d`.
//!
//! LAMMPS keeps the 3D shear-history vector and projects it; ours is the
//! scalar tangential elongation: identical for a contact whose normal does
//! not rotate, slightly different otherwise.
#![allow(clippy::unwrap_used)]

#[path = "bench_util/mod.rs"]
mod bench_util;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use washboard_dem::table::{read_grain_csv, write_grain_csv};
use washboard_dem::*;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|k| args.get(k + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn read_meta(dir: &Path) -> (f64, u64, f64) {
    let s = std::fs::read_to_string(dir.join("meta.txt")).unwrap();
    let v: Vec<&str> = s.split_whitespace().collect();
    (
        v[0].parse().unwrap(),
        v[1].parse().unwrap(),
        v[2].parse().unwrap(),
    )
}

fn main() -> Result<(), DemError> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: dem_lammps export|run|compare DIR [options]";
    let (Some(cmd), Some(dir)) = (args.get(1), args.get(2)) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let dir = PathBuf::from(dir);
    std::fs::create_dir_all(&dir).map_err(|error| DemError::Io {
        path: dir.clone(),
        error,
    })?;
    match cmd.as_str() {
        "export" => export(&dir, &args),
        "run" => run(&dir, &args),
        "compare" => {
            compare(&dir);
            Ok(())
        }
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    }
}

fn export(dir: &Path, args: &[String]) -> Result<(), DemError> {
    let copies: usize = arg(args, "--copies", 12);
    let steps: u64 = arg(args, "--steps", 4000);
    let vel: f64 = arg(args, "--vel", 0.05);
    let (mut g, mut p) = bench_util::tiled_bed(copies)?;
    // The step of the recorded comparisons (docs/benchmarks.md), kept so
    // that they can be remade; the two engines run the same dt anyway.
    p.sim.time_step = TimeStep::StepsPerCollision(50.0);
    let mut rng = rng::Rng::new(2024);
    for gi in &mut g {
        gi.vx_m_s = vel * rng.normal();
        gi.vy_m_s = vel * rng.normal();
        gi.omega_rad_s = 0.0;
    }
    write_grain_csv(&dir.join("bed.csv"), &g)?;
    let sim = Simulation::new(&g, &p)?;
    let dt = sim.dt_s();
    let l = p.sim.length_m;
    let c = &p.contact;
    let top = g.iter().map(|q| q.y_m + q.radius_m).fold(0.0, f64::max);
    let mut data = String::new();
    writeln!(data, "washboard-dem bed ({} disks)\n", g.len()).unwrap();
    writeln!(data, "{} atoms\n1 atom types\n", g.len()).unwrap();
    writeln!(data, "0 {l:e} xlo xhi").unwrap();
    writeln!(data, "-0.001 {:e} ylo yhi", 3.0 * top).unwrap();
    writeln!(data, "-0.01 0.01 zlo zhi\n").unwrap();
    writeln!(data, "Atoms # sphere\n").unwrap();
    let gr = sim.grains();
    let mut by_id: Vec<GrainRecord> = gr.iter().collect();
    by_id.sort_by_key(|r| r.id);
    for r in &by_id {
        let vol = 4.0 / 3.0 * std::f64::consts::PI * r.radius_m.powi(3);
        writeln!(
            data,
            "{} 1 {:e} {:e} {:e} {:e} 0",
            r.id + 1,
            2.0 * r.radius_m,
            r.mass_kg / vol,
            r.x_m,
            r.y_m
        )
        .unwrap();
    }
    writeln!(data, "\nVelocities\n").unwrap();
    for r in &by_id {
        writeln!(
            data,
            "{} {:e} {:e} 0 0 0 {:e}",
            r.id + 1,
            r.vx_m_s,
            r.vy_m_s,
            r.omega_rad_s
        )
        .unwrap();
    }
    std::fs::write(dir.join("bed.data"), data).map_err(|error| DemError::Io {
        path: dir.join("bed.data"),
        error,
    })?;
    let m8 = p.grain.mass_of_diameter(p.grain.diameter_m);
    let df = c.damping_factor();
    let gamma_pair = df * (c.k_n_n_m / (0.5 * m8)).sqrt();
    let gamma_wall = df * (c.k_n_n_m / m8).sqrt();
    let kt = c.k_t_over_k_n * c.k_n_n_m;
    let skin = 0.25 * p.grain.diameter_m;
    let input = format!(
        "# generated by dem_lammps export: same scene as bed.csv
units si
dimension 2
atom_style sphere
atom_modify map array
boundary p f p
comm_modify vel yes

read_data bed.data
pair_style gran/hooke/history {kn:e} {kt:e} {gamma_pair:e} 0.0 {mu} 0
pair_coeff * *
neighbor {skin:e} bin
neigh_modify delay 0 every 1 check yes
fix integ all nve/sphere disc
fix twod all enforce2d
fix grav all gravity 9.81 vector 0 -1 0
fix floor all wall/gran hooke/history {kn:e} {kt:e} {gamma_wall:e} 0.0 {mu} 0 yplane 0.0 NULL
compute ke all ke
variable ycm equal xcm(all,y)
thermo_style custom step atoms c_ke v_ycm
thermo_modify format float %.10e
thermo 1000
timestep {dt:e}
run {steps}
write_dump all custom final.dump id x y vx vy radius modify sort id format float %.17g
",
        kn = c.k_n_n_m,
        mu = c.friction,
    );
    std::fs::write(dir.join("in.bed"), input).map_err(|error| DemError::Io {
        path: dir.join("in.bed"),
        error,
    })?;
    std::fs::write(dir.join("meta.txt"), format!("{dt:e} {steps} {l:e}\n")).map_err(|error| {
        DemError::Io {
            path: dir.join("meta.txt"),
            error,
        }
    })?;
    println!(
        "exported {} disks, L = {l:.3} m, dt = {dt:.4e} s (t_c/{:.1}), {steps} steps; gamma_n pair {gamma_pair:.1} 1/s, wall {gamma_wall:.1} 1/s",
        g.len(),
        1.0 / sim.dt_over_tc()
    );
    Ok(())
}

fn translational_ke(sim: &Simulation) -> f64 {
    sim.grains()
        .iter()
        .map(|r| 0.5 * r.mass_kg * (r.vx_m_s.powi(2) + r.vy_m_s.powi(2)))
        .sum()
}

fn run(dir: &Path, args: &[String]) -> Result<(), DemError> {
    let threads: usize = arg(args, "--threads", 1);
    let (dt, steps, l) = read_meta(dir);
    let g = read_grain_csv(&dir.join("bed.csv"))?;
    let mut p = bench_util::params(l);
    p.sim.time_step = TimeStep::Fixed(dt);
    p.sim.threads = threads;
    if threads > 1 {
        p.sim.parallel_threshold = 0;
    }
    let mut sim = Simulation::new(&g, &p)?;
    let mut ke = String::new();
    let mut wall = 0.0;
    let ycm = |s: &Simulation| {
        let gr = s.grains();
        let m: f64 = gr.iter().map(|r| r.mass_kg).sum();
        gr.iter().map(|r| r.mass_kg * r.y_m).sum::<f64>() / m
    };
    writeln!(ke, "0 {:.10e} {:.10e}", translational_ke(&sim), ycm(&sim)).unwrap();
    let mut done = 0;
    let mut cpu = 0.0;
    while done < steps {
        let n = 1000.min(steps - done);
        let t0 = Instant::now();
        let c0 = bench_util::thread_cpu_s().unwrap_or(0.0);
        sim.run_steps(n)?;
        wall += t0.elapsed().as_secs_f64();
        cpu += bench_util::thread_cpu_s().unwrap_or(0.0) - c0;
        done += n;
        writeln!(
            ke,
            "{done} {:.10e} {:.10e}",
            translational_ke(&sim),
            ycm(&sim)
        )
        .unwrap();
    }
    std::fs::write(dir.join("ours_ke.txt"), ke).map_err(|error| DemError::Io {
        path: dir.join("ours_ke.txt"),
        error,
    })?;
    write_grain_csv(&dir.join("ours_final.csv"), &sim.to_grain_inits())?;
    let rate = sim.len() as f64 * steps as f64 / wall;
    let cpu_rate = sim.len() as f64 * steps as f64 / cpu;
    std::fs::write(
        dir.join("ours_rate.txt"),
        format!("{rate:e} {cpu_rate:e}\n"),
    )
    .map_err(|error| DemError::Io {
        path: dir.join("ours_rate.txt"),
        error,
    })?;
    println!(
        "washboard-dem: {} disks, {steps} steps in {wall:.2} s wall, {cpu:.2} s CPU (main thread), {threads} thread(s): {rate:.3e} particle-steps/s wall, {cpu_rate:.3e} per CPU-s, {} ({} neighbour builds, {} contact-list refreshes; per disk at the end: {:.2} pairs in the neighbour list, {:.2} in the contact list, {:.2} touching)",
        sim.len(),
        washboard_cpu::code_path(),
        sim.neighbour_builds(),
        sim.contact_list_refreshes(),
        sim.neighbour_pairs() as f64 / sim.len() as f64,
        sim.listed_pairs() as f64 / sim.len() as f64,
        sim.contacts().len() as f64 / sim.len() as f64
    );
    Ok(())
}

fn profile_mean(grains: &[GrainInit], l: f64) -> f64 {
    // The same surface definition as the engine (grains touching something),
    // computed by the engine itself from the positions.
    let mut p = bench_util::params(l);
    p.sim.force_dt = true;
    match Simulation::new(grains, &p) {
        Ok(s) => s.surface_profile(2e-3).mean_m(),
        Err(_) => f64::NAN,
    }
}

fn compare(dir: &Path) {
    let (_dt, steps, l) = read_meta(dir);
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap_or_default();
    // Thermo rows: step atoms ke ycm.
    let mut lmp_rows: Vec<(u64, f64, f64)> = Vec::new();
    let mut loop_time = None;
    let mut cpu_use: Option<f64> = None;
    let mut atoms = 0usize;
    for line in log.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() == 4
            && let (Ok(s), Ok(a), Ok(k), Ok(y)) = (
                f[0].parse::<u64>(),
                f[1].parse::<usize>(),
                f[2].parse::<f64>(),
                f[3].parse::<f64>(),
            )
        {
            lmp_rows.push((s, k, y));
            atoms = a;
        }
        if line.starts_with("Loop time of") {
            loop_time = f.get(3).and_then(|v| v.parse::<f64>().ok());
        }
        if line.contains("% CPU use") {
            cpu_use = f
                .first()
                .and_then(|v| v.trim_end_matches('%').parse::<f64>().ok());
        }
    }
    let ours: Vec<(u64, f64, f64)> = std::fs::read_to_string(dir.join("ours_ke.txt"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            Some((
                f.first()?.parse().ok()?,
                f.get(1)?.parse().ok()?,
                f.get(2)?.parse().ok()?,
            ))
        })
        .collect();
    println!("| step | KE LAMMPS (J) | KE ours (J) | ratio | y_cm LAMMPS (mm) | y_cm ours (mm) |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: |");
    for (s, k, y) in &lmp_rows {
        if let Some((_, ko, yo)) = ours.iter().find(|r| r.0 == *s) {
            println!(
                "| {s} | {k:.4e} | {ko:.4e} | {:.3} | {:.4} | {:.4} |",
                ko / k,
                y * 1e3,
                yo * 1e3
            );
        }
    }
    // Bed height from LAMMPS's final positions, with our surface definition.
    let dump = std::fs::read_to_string(dir.join("final.dump")).unwrap_or_default();
    let mut lg = Vec::new();
    let mut in_atoms = false;
    for line in dump.lines() {
        if line.starts_with("ITEM: ATOMS") {
            in_atoms = true;
            continue;
        }
        if in_atoms {
            let f: Vec<f64> = line
                .split_whitespace()
                .filter_map(|v| v.parse().ok())
                .collect();
            if f.len() == 6 {
                lg.push(GrainInit {
                    x_m: f[1].rem_euclid(l),
                    y_m: f[2],
                    radius_m: f[5],
                    ..GrainInit::default()
                });
            }
        }
    }
    let og = read_grain_csv(&dir.join("ours_final.csv")).unwrap_or_default();
    let strip = |v: &[GrainInit]| -> Vec<GrainInit> {
        v.iter()
            .map(|g| GrainInit {
                vx_m_s: 0.0,
                vy_m_s: 0.0,
                omega_rad_s: 0.0,
                mass_kg: None,
                ..*g
            })
            .collect()
    };
    let h_l = profile_mean(&strip(&lg), l);
    let h_o = profile_mean(&strip(&og), l);
    println!(
        "\nbed height (mean surface, 2 mm bins) after {steps} steps: LAMMPS {:.4} mm, ours {:.4} mm, difference {:.2e} mm ({} and {} disks)",
        h_l * 1e3,
        h_o * 1e3,
        (h_o - h_l) * 1e3,
        lg.len(),
        og.len()
    );
    let rates: Vec<f64> = std::fs::read_to_string(dir.join("ours_rate.txt"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    if let (Some(lt), [or, ocpu]) = (loop_time, rates.as_slice()) {
        let lr = atoms as f64 * steps as f64 / lt;
        let cu = cpu_use.unwrap_or(100.0) / 100.0;
        let lcpu = lr / cu;
        println!(
            "LAMMPS: {atoms} disks, {steps} steps, loop time {lt:.2} s ({:.1}% CPU use): {lr:.3e} particle-steps/s wall, {lcpu:.3e} per CPU-s",
            cu * 100.0
        );
        println!("washboard-dem: {or:.3e} particle-steps/s wall, {ocpu:.3e} per CPU-s");
        println!(
            "speed ratio washboard-dem / LAMMPS = {:.2} wall, {:.2} CPU time (target >= 2)",
            or / lr,
            ocpu / lcpu
        );
    } else {
        println!("missing LAMMPS loop time or our rate");
    }
}
