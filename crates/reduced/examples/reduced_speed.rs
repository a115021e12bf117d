//! Benchmark: passes per second of the reduced model on the paper rig
//! (`ReducedParams::default()`, 4096 cells), against two baselines
//! measured in the same process:
//! - the reference step ([`Kernel::Reference`], the step as the equations
//!   read, which the fast one must reproduce bit for bit: checked here on
//!   the final bed as well);
//! - a naive update that touches every cell of the height field once per
//!   step (what an implementation updating the whole bed each step, e.g.
//!   a global Exner step, would cost at the least).
//!
//! The machine may be shared: each kernel runs `REPEATS` times,
//! alternating, and the minimum is reported with the load average, of the
//! wall time and of the time this thread spent on a processor (Linux's
//! `/proc/thread-self/schedstat`, in ns: under load, the wall time counts
//! the time other processes had the processor, the CPU time does not).
//!
//! `cargo run --release -p washboard-reduced --example reduced_speed [PASSES] [REPEATS] [SPEED_M_S]`

use std::ops::ControlFlow;
use std::time::Instant;

use washboard_reduced::{Kernel, Model, PassRecord, ReducedParams};

/// Seconds this thread has run on a processor (NaN where the kernel does
/// not say).
fn cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// Wall and CPU time of one run.
#[derive(Clone, Copy)]
struct Times {
    wall_s: f64,
    cpu_s: f64,
}

impl Times {
    fn min(self, other: Times) -> Times {
        Times {
            wall_s: self.wall_s.min(other.wall_s),
            cpu_s: self.cpu_s.min(other.cpu_s),
        }
    }
}

/// Runs `passes` passes with `kernel`; returns the times, the final bed
/// and its range.
fn timed(
    params: &ReducedParams,
    kernel: Kernel,
    passes: u64,
) -> Result<(Times, Vec<f64>, f64), washboard_reduced::ReducedError> {
    let mut model = Model::new(params)?;
    model.set_kernel(kernel);
    let mut amplitude = 0.0;
    let t = Instant::now();
    let cpu0 = cpu_s();
    model.run(passes, &mut |r: &PassRecord<'_>| {
        let (lo, hi) = r
            .height_m
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
        amplitude = hi - lo;
        ControlFlow::Continue(())
    });
    let times = Times {
        wall_s: t.elapsed().as_secs_f64(),
        cpu_s: cpu_s() - cpu0,
    };
    Ok((times, model.heights_m().to_vec(), amplitude))
}

fn load() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let passes: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(500);
    let repeats: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(3);
    let mut params = ReducedParams::default();
    if let Some(v) = args.next() {
        params.speed_m_s = v.parse()?;
    }
    println!("load average before: {}", load());
    println!("code path: {}", washboard_cpu::code_path());
    let never = Times {
        wall_s: f64::INFINITY,
        cpu_s: f64::INFINITY,
    };
    let (mut fast, mut reference) = (never, never);
    let mut identical = true;
    let mut amplitude = 0.0;
    for _ in 0..repeats.max(1) {
        let (t, ref_bed, _) = timed(&params, Kernel::Reference, passes)?;
        reference = reference.min(t);
        let (t, fast_bed, a) = timed(&params, Kernel::Fast, passes)?;
        fast = fast.min(t);
        amplitude = a;
        identical &= ref_bed
            .iter()
            .zip(&fast_bed)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    }
    // Baseline: one sweep over all N cells per step, for a few passes.
    let n = params.cells;
    let base_passes = 5;
    let mut h = vec![0.0_f64; n];
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..base_passes {
        for s in 0..n {
            let k = 1e-9 * (s as f64);
            for v in h.iter_mut() {
                *v += k;
                acc += *v;
            }
        }
    }
    let base_s = t.elapsed().as_secs_f64() / base_passes as f64 * passes as f64;
    let substeps = Model::new(&params)?.substeps();
    println!(
        "reduced model, {} cells, v = {:.2} m/s (Fr = {:.2}), {} substeps, {passes} passes, min of {} runs each:",
        n,
        params.speed_m_s,
        params.froude(),
        substeps,
        repeats.max(1)
    );
    println!(
        "  fast kernel:      {:.3} s wall ({:.0} passes/s), {:.3} s CPU; target 500 passes in 2 s = 250 passes/s; final range {:.1} mm",
        fast.wall_s,
        passes as f64 / fast.wall_s,
        fast.cpu_s,
        amplitude * 1e3
    );
    println!(
        "  reference kernel: {:.3} s wall ({:.0} passes/s), {:.3} s CPU; reference / fast: {:.2}x wall, {:.2}x CPU; final beds bit-identical: {identical}",
        reference.wall_s,
        passes as f64 / reference.wall_s,
        reference.cpu_s,
        reference.wall_s / fast.wall_s,
        reference.cpu_s / fast.cpu_s
    );
    println!(
        "  baseline (every cell touched once per step), projected from {base_passes} passes: {base_s:.3} s wall; fast / baseline wall time = {:.3} (checksum {acc:.3e})",
        fast.wall_s / base_s
    );
    println!("load average after: {}", load());
    Ok(())
}
