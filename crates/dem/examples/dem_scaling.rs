//! Cost per particle-step against system size (2,000 to 200,000 disks, one
//! thread) and two threads against one on the 25,000-disk bed.
//!
//! `cargo run --release -p washboard-dem --example dem_scaling [--quick]`
//!
//! The beds are one settled periodic base bed (100 x 20 mean diameters,
//! ~2,060 disks, made once and cached in the temp directory) tiled along x,
//! so every size is a settled bed with the same structure. Targets (issue
//! 3): cost flat within 25 % over the range, two threads >= 1.7x one.
#![allow(clippy::unwrap_used)]

#[path = "bench_util/mod.rs"]
mod bench_util;

use washboard_dem::*;

fn main() -> Result<(), DemError> {
    let quick = std::env::args().any(|a| a == "--quick");
    let min_s = if quick { 1.0 } else { 3.0 };
    let copies: &[usize] = if quick {
        &[1, 12, 100]
    } else {
        &[1, 2, 5, 12, 25, 50, 100]
    };
    println!("| disks | threads | ns per particle-step | particle-steps/s | vs 2k baseline |");
    println!("| ---: | ---: | ---: | ---: | ---: |");
    let mut base = None;
    let mut worst: f64 = 1.0;
    let mut best: f64 = 1.0;
    for &c in copies {
        let (g, mut p) = bench_util::tiled_bed(c)?;
        p.sim.threads = 1;
        let mut sim = Simulation::new(&g, &p)?;
        let (rate, _) = bench_util::throughput(&mut sim, 50, min_s)?;
        let ns = 1e9 / rate;
        let b = *base.get_or_insert(ns);
        worst = worst.max(ns / b);
        best = best.min(ns / b);
        println!(
            "| {} | 1 | {ns:.1} | {:.3e} | {:.3} |",
            sim.len(),
            rate,
            ns / b
        );
    }
    println!(
        "\ncost spread over sizes: max/min = {:.3} (target <= 1.25)",
        worst / best
    );
    let (g, mut p) = bench_util::tiled_bed(12)?;
    let mut rates = Vec::new();
    let mut cpu_rates = Vec::new();
    for threads in [1usize, 2] {
        p.sim.threads = threads;
        p.sim.parallel_threshold = 0;
        let mut sim = Simulation::new(&g, &p)?;
        sim.run_steps(50)?;
        let c0 = bench_util::process_cpu_s().unwrap_or(0.0);
        let (rate, steps) = bench_util::throughput(&mut sim, 0, min_s)?;
        let cpu = bench_util::process_cpu_s().unwrap_or(0.0) - c0;
        let cpu_rate = sim.len() as f64 * steps as f64 / cpu;
        println!(
            "{} disks, {threads} thread(s): {rate:.3e} particle-steps/s wall, {cpu_rate:.3e} per CPU-s of all threads (load average {:.2})",
            sim.len(),
            bench_util::load_average().unwrap_or(f64::NAN)
        );
        rates.push(rate);
        cpu_rates.push(cpu_rate);
    }
    println!(
        "two threads / one thread = {:.3} wall (target >= 1.7)",
        rates[1] / rates[0]
    );
    println!(
        "parallel efficiency (CPU work per particle-step, 1 thread / 2 threads) = {:.3}: \
         {:.2}x is the wall speed-up two idle cores would give",
        cpu_rates[1] / cpu_rates[0],
        2.0 * cpu_rates[1] / cpu_rates[0]
    );
    Ok(())
}
