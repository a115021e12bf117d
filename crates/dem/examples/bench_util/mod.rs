//! Shared by the benchmark examples: a settled periodic base bed (cached as
//! a CSV grain table in the temp directory), tiled along x to any size.
#![allow(dead_code)]

use std::path::PathBuf;
use std::time::Instant;

use washboard_dem::table::{read_grain_csv, write_grain_csv};
use washboard_dem::*;

/// Base bed: 100 mean diameters long, 20 thick (about 2,060 disks).
pub const BASE_LENGTH_DIAMETERS: f64 = 100.0;

pub fn params(length_m: f64) -> DemParams {
    let mut p = DemParams::default();
    p.sim.length_m = length_m;
    p
}

/// The settled base bed and its parameters (made once, then cached).
pub fn base_bed() -> Result<(Vec<GrainInit>, DemParams), DemError> {
    let d = GrainParams::default().diameter_m;
    let p = params(BASE_LENGTH_DIAMETERS * d);
    let path: PathBuf = std::env::temp_dir().join("washboard-dem-base-bed-100x20-seed1.csv");
    if let Ok(g) = read_grain_csv(&path) {
        return Ok((g, p));
    }
    let t0 = Instant::now();
    let bed = BedParams {
        thickness_diameters: 20.0,
        placement: Placement::Lattice,
        settle_damping_1_s: 30.0,
        ..BedParams::default()
    };
    let (sim, rep) = make_bed(&bed, &p)?;
    eprintln!(
        "made the base bed in {:.1} s wall ({} grains, settled in {:.3} s simulated, height {:.1} mm)",
        t0.elapsed().as_secs_f64(),
        rep.free_grains,
        rep.settle_time_s,
        rep.mean_height_m * 1e3
    );
    let g = sim.to_grain_inits();
    write_grain_csv(&path, &g)?;
    Ok((g, p))
}

/// The base bed repeated `copies` times along x.
pub fn tiled_bed(copies: usize) -> Result<(Vec<GrainInit>, DemParams), DemError> {
    let (g, p) = base_bed()?;
    let l = p.sim.length_m;
    Ok((tile_grains(&g, l, copies), params(l * copies as f64)))
}

/// Particle-steps per second over at least `min_s` seconds of wall time
/// (after `warm` steps), and the number of steps measured.
pub fn throughput(sim: &mut Simulation, warm: u64, min_s: f64) -> Result<(f64, u64), DemError> {
    sim.run_steps(warm)?;
    let n = sim.len() as f64;
    let mut steps = 0u64;
    let mut batch = ((2.0e6 / n).ceil() as u64).max(1);
    let t0 = Instant::now();
    loop {
        sim.run_steps(batch)?;
        steps += batch;
        let el = t0.elapsed().as_secs_f64();
        if el >= min_s {
            return Ok((n * steps as f64 / el, steps));
        }
        batch = (batch * 2).min(((min_s - el) / el * steps as f64).ceil() as u64 + 1);
    }
}

/// CPU time of the calling thread (s), from /proc/thread-self/schedstat;
/// `None` where unavailable. On this shared machine wall time includes
/// time taken by other users' processes; CPU time does not.
pub fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// CPU time of the whole process, all threads (s), from /proc/self/stat
/// (utime + stime at 100 ticks per second).
pub fn process_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ut: f64 = f.get(11)?.parse().ok()?;
    let st: f64 = f.get(12)?.parse().ok()?;
    Some((ut + st) / 100.0)
}

/// The 1-minute load average (how busy the shared machine is).
pub fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}
