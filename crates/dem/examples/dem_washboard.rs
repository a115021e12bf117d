//! Washboard-scene benchmarks (issue 6): the active zone's cost against box
//! length, the paper's scene projected to 500 passes, and the table-sized
//! scene with coarse grains and the active zone.
//!
//! `cargo run --release -p washboard-dem --example dem_washboard [--quick]`
//!
//! With `--time-step`, instead: the cost of a pass at the default time step
//! (chosen by the restitution tolerance) against the former fixed
//! `t_c / 50`, on the 300 d bed with the wheel at 3 m/s, full DEM and
//! active zone, the two steps measured in turn, twice, minima kept.
//!
//! Beds are the settled 100 x 20 d base bed of the other benchmarks tiled
//! along x (so 1500 d is about 31,000 disks: the base bed packs 20.6 disks
//! per diameter of length, where the paper's 25,000 over 1500 d is 16.7),
//! with the paper's wheel (12.5 d, 1/5 of the grain density). Every cost
//! is wall time on one thread measured after the wheel has landed; the
//! lengths are measured in turn, twice, in the same process, and the lower
//! of the two is kept, because the machine is shared.
#![allow(clippy::unwrap_used)]

#[path = "bench_util/mod.rs"]
mod bench_util;

use std::time::Instant;

use washboard_dem::table::{read_grain_csv, write_grain_csv};
use washboard_dem::*;

fn wheel(speed: f64) -> WheelParams {
    let g = GrainParams::default();
    WheelParams::relative(g.diameter_m, g.areal_density_kg_m2, 12.5, 0.2, speed)
}

fn washboard(g: &[GrainInit], p: &DemParams, zone: bool, speed: f64) -> Washboard {
    let bed = Simulation::new(g, p).unwrap();
    let mut q = p.clone();
    q.sim.threads = 1;
    if zone {
        q.sim.active_zone = Some(ActiveZoneParams::default());
    }
    Washboard::new(&bed, &q, &wheel(speed)).unwrap()
}

/// Wall seconds per step over `steps` steps after `warm` steps.
fn per_step(wb: &mut Washboard, warm: u64, steps: u64) -> f64 {
    wb.advance(warm).unwrap();
    let t0 = Instant::now();
    wb.advance(steps).unwrap();
    t0.elapsed().as_secs_f64() / steps as f64
}

/// A coarse base bed: grains of 16 mm, 0.75 m long, 10 coarse diameters
/// thick (the same 160 mm as 20 fine ones), cached like the fine one.
fn coarse_base() -> (Vec<GrainInit>, DemParams) {
    let mut p = DemParams::default();
    p.grain.diameter_m = 0.016;
    p.sim.length_m = 0.75;
    let path = std::env::temp_dir().join("washboard-dem-coarse-bed-0.75m-seed1.csv");
    if let Ok(g) = read_grain_csv(&path) {
        return (g, p);
    }
    let bed = BedParams {
        thickness_diameters: 10.0,
        placement: Placement::Lattice,
        settle_damping_1_s: 30.0,
        ..BedParams::default()
    };
    let (sim, _) = make_bed(&bed, &p).unwrap();
    let g = sim.to_grain_inits();
    write_grain_csv(&path, &g).unwrap();
    (g, p)
}

/// Wall seconds per pass at the default step and at `t_c / 50`.
fn time_step_choice() {
    let (g, p) = bench_util::tiled_bed(3).unwrap();
    let steps = [
        ("default (tolerance 0.5 %)", TimeStep::default()),
        ("t_c / 50", TimeStep::StepsPerCollision(50.0)),
    ];
    println!(
        "\n## one pass of the 300 d bed ({} disks), wheel at 3 m/s, one thread\n",
        g.len()
    );
    println!(
        "| level | time step | steps per pass | us per step | s per pass | builds, refreshes per 1000 steps |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: |");
    let mut best = [[f64::INFINITY; 2]; 2];
    let mut spp = [[0.0; 2]; 2];
    let mut label = [
        [String::new(), String::new()],
        [String::new(), String::new()],
    ];
    // Neighbour builds and contact-list refreshes per 1000 steps.
    let mut lists = [[[0.0; 2]; 2]; 2];
    for _round in 0..2 {
        for (z, zone) in [false, true].into_iter().enumerate() {
            for (k, (_, step)) in steps.iter().enumerate() {
                let mut q = p.clone();
                q.sim.time_step = *step;
                let mut wb = washboard(&g, &q, zone, 3.0);
                spp[z][k] = wb.steps_per_pass();
                label[z][k] = wb.sim().time_step().to_string();
                let n = if zone { 6000 } else { 2000 };
                wb.advance(4000).unwrap();
                let (b0, r0) = (
                    wb.sim().neighbour_builds(),
                    wb.sim().contact_list_refreshes(),
                );
                best[z][k] = best[z][k].min(per_step(&mut wb, 0, n));
                lists[z][k] = [
                    1000.0 * (wb.sim().neighbour_builds() - b0) as f64 / n as f64,
                    1000.0 * (wb.sim().contact_list_refreshes() - r0) as f64 / n as f64,
                ];
            }
        }
    }
    for (z, name) in ["full DEM", "active zone"].into_iter().enumerate() {
        for k in 0..2 {
            println!(
                "| {name} | {} | {:.0} | {:.1} | {:.2} | {:.1}, {:.1} |",
                label[z][k],
                spp[z][k],
                best[z][k] * 1e6,
                best[z][k] * spp[z][k],
                lists[z][k][0],
                lists[z][k][1]
            );
        }
        println!(
            "\n{name}: a pass at t_c / 50 costs {:.2} times one at the default step ({:.2} times the steps, {:.3} the cost per step)\n",
            best[z][1] * spp[z][1] / (best[z][0] * spp[z][0]),
            spp[z][1] / spp[z][0],
            best[z][1] / best[z][0]
        );
    }
}

fn main() {
    if std::env::args().any(|a| a == "--time-step") {
        println!(
            "load average at start: {:.2}",
            bench_util::load_average().unwrap_or(f64::NAN)
        );
        time_step_choice();
        println!(
            "load average at end: {:.2}",
            bench_util::load_average().unwrap_or(f64::NAN)
        );
        return;
    }
    let quick = std::env::args().any(|a| a == "--quick");
    let steps: u64 = if quick { 4_000 } else { 15_000 };
    let warm: u64 = if quick { 4_000 } else { 15_000 };
    let d = GrainParams::default().diameter_m;
    println!("code path: {}", washboard_cpu::code_path());
    println!(
        "load average at start: {:.2}",
        bench_util::load_average().unwrap_or(f64::NAN)
    );

    // 1. Active zone: cost per step (= per metre of wheel travel) against
    // box length, wheel at 3 m/s.
    println!("\n## active zone: cost against box length (wheel at 3 m/s)\n");
    println!(
        "| length (d) | disks | active bodies at the end | us per step (active zone) | us per step (full DEM) | active/full | active vs 300 d |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let copies = [3usize, 6, 15];
    let mut az = vec![f64::INFINITY; copies.len()];
    let mut full = vec![f64::INFINITY; copies.len()];
    let mut disks = vec![0usize; copies.len()];
    let mut active = vec![0usize; copies.len()];
    for _round in 0..2 {
        for (i, &c) in copies.iter().enumerate() {
            let (g, p) = bench_util::tiled_bed(c).unwrap();
            disks[i] = g.len();
            let mut a = washboard(&g, &p, true, 3.0);
            az[i] = az[i].min(per_step(&mut a, warm, steps));
            active[i] = a.sim().len() - a.sim().frozen_count();
            let mut f = washboard(&g, &p, false, 3.0);
            full[i] = full[i].min(per_step(&mut f, warm, steps / 3));
        }
    }
    for (i, &c) in copies.iter().enumerate() {
        println!(
            "| {} | {} | {} | {:.1} | {:.1} | {:.3} | {:.3} |",
            c * 100,
            disks[i],
            active[i],
            az[i] * 1e6,
            full[i] * 1e6,
            az[i] / full[i],
            az[i] / az[0]
        );
    }
    let spread =
        az.iter().copied().fold(0.0, f64::max) / az.iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "\nactive-zone cost per step (per metre of wheel travel), max/min over 300-1500 d: {spread:.3} (target <= 1.20)"
    );

    // 2. The paper's scene: 1500 d, wheel at 3 m/s, 500 passes projected.
    let wb = washboard(
        &bench_util::tiled_bed(15).unwrap().0,
        &bench_util::tiled_bed(15).unwrap().1,
        false,
        3.0,
    );
    let spp = wb.steps_per_pass();
    println!(
        "\n## paper's scene (1500 d, {} disks, wheel 3 m/s): {spp:.0} steps per pass\n",
        disks[2]
    );
    println!("| level | us per step | s per pass | 500 passes (h) |");
    println!("| --- | ---: | ---: | ---: |");
    for (name, c) in [("full DEM", full[2]), ("active zone", az[2])] {
        println!(
            "| {name} | {:.1} | {:.0} | {:.1} |",
            c * 1e6,
            c * spp,
            c * spp * 500.0 / 3600.0
        );
    }
    // Scaled to 25,000 disks (the paper's count): the full DEM's cost is
    // proportional to the disks; the active zone's is not (the window
    // holds the same grains), so it is reported as measured.
    println!(
        "| full DEM scaled to 25,000 disks | {:.1} | {:.0} | {:.1} |",
        full[2] * 25_000.0 / disks[2] as f64 * 1e6,
        full[2] * 25_000.0 / disks[2] as f64 * spp,
        full[2] * 25_000.0 / disks[2] as f64 * spp * 500.0 / 3600.0
    );
    println!("(target: 500 passes of the paper's scene within 24 h)");

    // 3. The table-sized scene: 3 m, coarse grains (16 mm), active zone,
    // wheel (12.5 x 8 mm, 1/5 density of the 8 mm grains) at 2 m/s.
    let (cg, mut cp) = coarse_base();
    let g = tile_grains(&cg, cp.sim.length_m, 4);
    cp.sim.length_m *= 4.0;
    let bed = Simulation::new(&g, &cp).unwrap();
    let mut q = cp.clone();
    q.sim.threads = 1;
    q.sim.active_zone = Some(ActiveZoneParams {
        half_width_diameters: 12.5,
        ..ActiveZoneParams::default()
    });
    let mut wb = Washboard::new(&bed, &q, &wheel(2.0)).unwrap();
    let opts = PassOptions {
        samples_per_pass: 6000,
        profile_points: 12_000,
        ..PassOptions::default()
    };
    let passes = if quick { 1 } else { 2 };
    let mut walls = Vec::new();
    for _ in 0..passes + 1 {
        walls.push(wb.run_pass(&opts, &mut |_| {}).unwrap().wall_s);
    }
    // The first pass includes the landing; the others are the steady cost.
    let steady = walls[1..].iter().copied().fold(f64::INFINITY, f64::min);
    println!(
        "\n## table-sized scene ({} m, {} coarse disks of 16 mm, active zone, wheel 2 m/s): {:.0} steps per pass\n",
        cp.sim.length_m,
        g.len(),
        wb.steps_per_pass()
    );
    println!(
        "measured passes: {:?} s wall; 500 passes projected from the fastest steady pass: {:.1} min (target <= 60 min)",
        walls
            .iter()
            .map(|w| (w * 100.0).round() / 100.0)
            .collect::<Vec<_>>(),
        steady * 500.0 / 60.0
    );
    println!(
        "\nload average at end: {:.2}",
        bench_util::load_average().unwrap_or(f64::NAN)
    );
    let _ = d;
}
