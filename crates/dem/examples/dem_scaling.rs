//! Cost per particle-step against system size (2,000 to 200,000 disks, one
//! thread), the periodic re-sort against a lost storage order, and two
//! threads against one on the 25,000-disk bed.
//!
//! `cargo run --release -p washboard-dem --example dem_scaling [--quick] [--rounds N]`
//!
//! The beds are one settled periodic base bed (100 x 20 mean diameters,
//! ~2,060 disks, made once and cached in the temp directory) tiled along x,
//! so every size is a settled bed with the same structure. Targets (issue
//! 3): cost flat within 25 % over the range, two threads >= 1.7x one.
//!
//! Built for a noisy shared machine: all cases live in one process and are
//! measured round-robin (every round runs every case once, ~5e6
//! particle-steps each), and the table gives the minimum (least disturbed)
//! and median over rounds, in wall time and in the CPU time of the calling
//! thread (which excludes time other processes took from it). The spread
//! target is checked on the minima.
//!
//! Re-sorting ([`SimParams::resort_interval_steps`]): a settled bed keeps
//! the cell order made at construction, so there the re-sort never changes
//! anything (it finds the order intact). To show what it is for, the same
//! beds are also stored in a random order (the order of a bed whose grains
//! have all wandered far, the worst case) and run with the re-sort off (the
//! order stays lost) and on (re-sorted at the first step), side by side.
#![allow(clippy::unwrap_used)]

#[path = "bench_util/mod.rs"]
mod bench_util;

use std::time::Instant;

use washboard_dem::*;

/// Particle-steps per measurement (about a quarter of a second).
const PARTICLE_STEPS: f64 = 5.0e6;

/// Per-body and per-pair storage of the engine (bytes), for the working-set
/// column: positions, velocities (half-step and predicted), forces,
/// radius, mass, inertia, inverse masses, pair properties, wall springs,
/// flags, contact counts, scratch accumulators, ids; per pair: members,
/// spring, dashpot, output slot.
const BYTES_PER_BODY: usize = 16 + 24 + 24 + 24 + 8 + 8 + 8 + 24 + 16 + 16 + 16 + 4 + 48 + 8 + 5;
const BYTES_PER_PAIR: usize = 4 + 4 + 8 + 8 + 24;

struct Case {
    label: &'static str,
    copies: usize,
    sim: Simulation,
    /// Wall and calling-thread CPU ns per particle-step, one per round.
    wall_ns: Vec<f64>,
    cpu_ns: Vec<f64>,
    /// CPU seconds of the whole process and particle-steps, summed over rounds.
    process_cpu_s: f64,
    particle_steps: f64,
}

impl Case {
    fn new(label: &'static str, copies: usize, sim: Simulation) -> Case {
        Case {
            label,
            copies,
            sim,
            wall_ns: Vec::new(),
            cpu_ns: Vec::new(),
            process_cpu_s: 0.0,
            particle_steps: 0.0,
        }
    }

    fn measure(&mut self) -> Result<(), DemError> {
        let n = self.sim.len() as f64;
        let steps = (PARTICLE_STEPS / n).ceil() as u64;
        let (c0, p0) = (
            bench_util::thread_cpu_s().unwrap_or(f64::NAN),
            bench_util::process_cpu_s().unwrap_or(f64::NAN),
        );
        let t0 = Instant::now();
        self.sim.run_steps(steps)?;
        let wall = t0.elapsed().as_secs_f64();
        let cpu = bench_util::thread_cpu_s().unwrap_or(f64::NAN) - c0;
        let ps = n * steps as f64;
        self.wall_ns.push(1e9 * wall / ps);
        self.cpu_ns.push(1e9 * cpu / ps);
        self.process_cpu_s += bench_util::process_cpu_s().unwrap_or(f64::NAN) - p0;
        self.particle_steps += ps;
        Ok(())
    }

    fn min_wall(&self) -> f64 {
        self.wall_ns.iter().copied().fold(f64::INFINITY, f64::min)
    }
    fn min_cpu(&self) -> f64 {
        self.cpu_ns.iter().copied().fold(f64::INFINITY, f64::min)
    }
    fn median_wall(&self) -> f64 {
        let mut v = self.wall_ns.clone();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }
}

/// A simulation of the tiled bed, one thread unless `threads` says
/// otherwise, with the re-sort on or off, stored in cell order or (with
/// `scrambled`) in a random order.
fn bed_sim(
    copies: usize,
    threads: usize,
    resort: bool,
    scrambled: bool,
) -> Result<Simulation, DemError> {
    let (g, mut p) = bench_util::tiled_bed(copies)?;
    p.sim.threads = threads;
    p.sim.parallel_threshold = if threads == 1 { usize::MAX } else { 0 };
    if !resort {
        p.sim.resort_interval_steps = 0;
    }
    let sim = Simulation::new(&g, &p)?;
    if !scrambled {
        return Ok(sim);
    }
    let st = sim.state();
    let mut order: Vec<usize> = (0..st.len()).collect();
    let mut rng = rng::Rng::new(7);
    for k in (1..order.len()).rev() {
        order.swap(k, (rng.next_u64() % (k as u64 + 1)) as usize);
    }
    let st = st
        .reordered(&order)
        .map_err(|reason| DemError::Checkpoint {
            path: "<scrambled>".into(),
            reason,
        })?;
    Simulation::from_state(&st, &p)
}

fn main() -> Result<(), DemError> {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let rounds: usize = args
        .iter()
        .position(|a| a == "--rounds")
        .and_then(|k| args.get(k + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(if quick { 3 } else { 7 });
    let copies: &[usize] = if quick {
        &[1, 12, 100]
    } else {
        &[1, 2, 5, 12, 25, 50, 100]
    };
    let scrambled_copies: &[usize] = if quick { &[12] } else { &[1, 12, 100] };

    let mut cases = Vec::new();
    for &c in copies {
        cases.push(Case::new("cell order", c, bed_sim(c, 1, true, false)?));
    }
    for &c in scrambled_copies {
        cases.push(Case::new(
            "random order, re-sort off",
            c,
            bed_sim(c, 1, false, true)?,
        ));
        cases.push(Case::new(
            "random order, re-sort on",
            c,
            bed_sim(c, 1, true, true)?,
        ));
    }
    cases.push(Case::new("1 thread", 12, bed_sim(12, 1, true, false)?));
    cases.push(Case::new("2 threads", 12, bed_sim(12, 2, true, false)?));
    // Warm-up: first steps (the scrambled beds with the re-sort on are
    // re-sorted here), caches, thread pools.
    for c in &mut cases {
        c.sim
            .run_steps((2.0e5 / c.sim.len() as f64).ceil() as u64)?;
    }
    let load0 = bench_util::load_average().unwrap_or(f64::NAN);
    println!("code path: {}", washboard_cpu::code_path());
    let t0 = Instant::now();
    for _ in 0..rounds {
        for c in &mut cases {
            c.measure()?;
        }
    }
    println!(
        "{rounds} rounds over {} cases, ~{PARTICLE_STEPS:.0e} particle-steps each, {:.0} s; \
         load average {load0:.2} before, {:.2} after (2 cores)\n",
        cases.len(),
        t0.elapsed().as_secs_f64(),
        bench_util::load_average().unwrap_or(f64::NAN)
    );

    println!(
        "| disks | storage order | working set (MB) | ns per particle-step, min | median | CPU ns, min | min vs 2k | re-sorts |"
    );
    println!("| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    let base = cases[0].min_wall();
    for c in cases.iter().filter(|c| !c.label.contains("thread")) {
        let ws = (c.sim.len() * BYTES_PER_BODY + c.sim.listed_pairs() * BYTES_PER_PAIR) as f64;
        println!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.3} | {} |",
            c.sim.len(),
            c.label,
            ws / 1e6,
            c.min_wall(),
            c.median_wall(),
            c.min_cpu(),
            c.min_wall() / base,
            c.sim.resorts()
        );
    }
    let sorted: Vec<&Case> = cases.iter().filter(|c| c.label == "cell order").collect();
    let spread = |f: &dyn Fn(&Case) -> f64| {
        let v: Vec<f64> = sorted.iter().map(|c| f(c)).collect();
        v.iter().copied().fold(0.0, f64::max) / v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    println!(
        "\ncost spread over sizes (cell order), max/min: {:.3} of the minima (target <= 1.25), \
         {:.3} of the medians, {:.3} of the CPU-time minima",
        spread(&|c| c.min_wall()),
        spread(&|c| c.median_wall()),
        spread(&|c| c.min_cpu())
    );
    // From 10,000 disks up the working set (3.8 MB and more) no longer
    // fits the 2 MB L2 cache of a core.
    let beyond_l2: Vec<&Case> = sorted.iter().copied().filter(|c| c.copies >= 5).collect();
    if beyond_l2.len() > 1 {
        let s = |f: &dyn Fn(&Case) -> f64| {
            let v: Vec<f64> = beyond_l2.iter().map(|c| f(c)).collect();
            v.iter().copied().fold(0.0, f64::max) / v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        println!(
            "spread from 10,000 disks up (working set beyond the 2 MB L2 cache): {:.3} wall, {:.3} CPU",
            s(&|c| c.min_wall()),
            s(&|c| c.min_cpu())
        );
    }
    for &c in scrambled_copies {
        let find = |label: &str| {
            cases
                .iter()
                .find(|k| k.label == label && k.copies == c)
                .map(|k| (k.min_wall(), k.min_cpu(), k.sim.len()))
                .unwrap_or((f64::NAN, f64::NAN, 0))
        };
        let (off, on) = (
            find("random order, re-sort off"),
            find("random order, re-sort on"),
        );
        println!(
            "{} disks in random order: re-sort off / on = {:.2}x wall, {:.2}x CPU (minima)",
            off.2,
            off.0 / on.0,
            off.1 / on.1
        );
    }

    let one = &cases[cases.len() - 2];
    let two = &cases[cases.len() - 1];
    println!(
        "\n{} disks: 1 thread {:.1} ns (median {:.1}), 2 threads {:.1} ns (median {:.1}) per particle-step",
        one.sim.len(),
        one.min_wall(),
        one.median_wall(),
        two.min_wall(),
        two.median_wall()
    );
    println!(
        "two threads / one thread = {:.3} on the minima, {:.3} on the medians (target >= 1.7)",
        one.min_wall() / two.min_wall(),
        one.median_wall() / two.median_wall()
    );
    let (e1, e2) = (
        one.process_cpu_s / one.particle_steps,
        two.process_cpu_s / two.particle_steps,
    );
    println!(
        "CPU work per particle-step, all threads: 1 thread {:.1} ns, 2 threads {:.1} ns \
         (efficiency {:.3}: {:.2}x is the wall speed-up two idle cores would give)",
        1e9 * e1,
        1e9 * e2,
        e1 / e2,
        2.0 * e1 / e2
    );
    Ok(())
}
