//! Benchmark: passes per second of the reduced model on the paper rig
//! (`ReducedParams::default()`, 4096 cells), against a baseline measured
//! in the same process: a naive update that touches every cell of the
//! height field once per step (what an implementation updating the whole
//! bed each step, e.g. a global Exner step, would cost at the least).
//!
//! `cargo run --release -p washboard-reduced --example reduced_speed [PASSES] [SPEED_M_S]`

use std::ops::ControlFlow;
use std::time::Instant;

use washboard_reduced::{Model, PassRecord, ReducedParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let passes: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(500);
    let mut params = ReducedParams::default();
    if let Some(v) = args.next() {
        params.speed_m_s = v.parse()?;
    }
    let mut model = Model::new(&params)?;
    let mut amplitude = 0.0;
    let t = Instant::now();
    model.run(passes, &mut |r: &PassRecord<'_>| {
        let (lo, hi) = r
            .height_m
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
        amplitude = hi - lo;
        ControlFlow::Continue(())
    });
    let model_s = t.elapsed().as_secs_f64();
    // Baseline: one sweep over all N cells per step, for a few passes.
    let n = params.cells;
    let base_passes = 5;
    let mut h = model.heights_m().to_vec();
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
    println!(
        "reduced model, {} cells, v = {:.2} m/s (Fr = {:.2}), {} substeps: {passes} passes in {model_s:.3} s = {:.0} passes/s (target: 500 passes in 2 s = 250 passes/s); final range {:.1} mm",
        n,
        params.speed_m_s,
        params.froude(),
        model.substeps(),
        passes as f64 / model_s,
        amplitude * 1e3
    );
    println!(
        "baseline (every cell touched once per step), projected from {base_passes} passes: {base_s:.3} s for {passes} passes; model / baseline time = {:.3} (checksum {acc:.3e})",
        model_s / base_s
    );
    Ok(())
}
