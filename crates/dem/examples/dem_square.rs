//! Cost of the square wheel against the disk wheel on the same scene.
//!
//! `cargo run --release -p washboard-dem --example dem_square [--quick]`
//!
//! The settled 100 x 20 d base bed of the other benchmarks (about 2,060
//! disks, 0.8 m), the paper's wheel (12.5 d, 1/5 of the grain density) at
//! 2 m/s, and the square of the same side and density; one thread. Cost
//! per step after the wheel has landed, full DEM and active zone, the two
//! shapes measured in turn, twice, in the same process, the lower of each
//! kept (the machine is shared); then one whole pass of each with the
//! active zone. Prints the ratios square / disk.
#![allow(clippy::unwrap_used)]

#[path = "bench_util/mod.rs"]
mod bench_util;

use std::time::Instant;

use washboard_dem::*;

fn washboard(g: &[GrainInit], p: &DemParams, zone: bool, shape: WheelShape) -> Washboard {
    let bed = Simulation::new(g, p).unwrap();
    let mut q = p.clone();
    q.sim.threads = 1;
    if zone {
        q.sim.active_zone = Some(ActiveZoneParams::default());
    }
    let gp = GrainParams::default();
    let wheel = WheelParams::relative(gp.diameter_m, gp.areal_density_kg_m2, 12.5, 0.2, 2.0)
        .with_shape(shape);
    Washboard::new(&bed, &q, &wheel).unwrap()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let (warm, steps): (u64, u64) = if quick {
        (4_000, 4_000)
    } else {
        (20_000, 20_000)
    };
    println!(
        "load average at start: {:.2}",
        bench_util::load_average().unwrap_or(f64::NAN)
    );
    let (g, p) = bench_util::base_bed().unwrap();
    let shapes = [("disk", WheelShape::Disk), ("square", WheelShape::Square)];
    for zone in [false, true] {
        let mut best = [f64::INFINITY; 2];
        let mut pairs = [0usize; 2];
        let mut spp = 0.0;
        for _round in 0..2 {
            for (k, &(_, shape)) in shapes.iter().enumerate() {
                let mut wb = washboard(&g, &p, zone, shape);
                spp = wb.steps_per_pass();
                wb.advance(warm).unwrap();
                let t0 = Instant::now();
                wb.advance(steps).unwrap();
                let per = t0.elapsed().as_secs_f64() / steps as f64;
                best[k] = best[k].min(per);
                pairs[k] = wb.sim().listed_pairs();
            }
        }
        let label = if zone { "active zone" } else { "full DEM" };
        for (k, (name, _)) in shapes.iter().enumerate() {
            println!(
                "{label:12} {name:6}: {:.1} us per step, {:.2} s per pass projected ({spp:.0} steps), {} listed pairs",
                best[k] * 1e6,
                best[k] * spp,
                pairs[k]
            );
        }
        println!(
            "{label:12} square / disk per step: {:.3}",
            best[1] / best[0]
        );
    }
    if quick {
        return;
    }
    // Whole passes with the active zone, the landing included.
    let mut wall = [0.0; 2];
    for (k, &(name, shape)) in shapes.iter().enumerate() {
        let mut wb = washboard(&g, &p, true, shape);
        let opts = PassOptions::default();
        let pass = wb.run_pass(&opts, &mut |_| {}).unwrap();
        let contact = pass.track.iter().filter(|s| s.in_contact).count();
        let mean_fz = pass.track.iter().map(|s| s.fz_n).sum::<f64>() / pass.track.len() as f64;
        let w = wb.sim().grain(wb.wheel_id()).unwrap();
        println!(
            "active zone  {name:6}: pass 0 in {:.2} s wall; in contact in {contact} of {} samples, mean bed force {:.4} N against a weight of {:.4} N",
            pass.wall_s,
            pass.track.len(),
            mean_fz,
            w.mass_kg * 9.81
        );
        wall[k] = pass.wall_s;
    }
    println!(
        "active zone  square / disk, whole pass 0: {:.3}",
        wall[1] / wall[0]
    );
}
