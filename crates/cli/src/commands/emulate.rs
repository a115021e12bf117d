//! `washboard emulate`: the emulated rig alone, for recording from it with
//! `washboard run --arm-port ... --profiler-port ...` or any other program.

use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::{Context, bail};
use washboard_rig::emulator::Emulator;
use washboard_session::{RigConfig, RigKind};

/// Run the emulated rig: both devices' serial protocols on
/// pseudo-terminals, reachable as DIR/arm and DIR/profiler, until Ctrl-C.
///
/// Faults (corrupted bytes, dropped frames, clock drift and jitter,
/// stalls, an unplug) come from the rig file's [emulator.faults].
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Rig file of kind `emulated`.
    rig: PathBuf,
    /// Directory for the port links.
    #[arg(long, default_value = "washboard-emulator")]
    dir: PathBuf,
    /// Stop after this many seconds (default: until Ctrl-C).
    #[arg(long)]
    duration: Option<f64>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let rig = RigConfig::load(&args.rig)?;
    if rig.kind != RigKind::Emulated {
        bail!(
            "{}: kind is `{}`, not `emulated`",
            args.rig.display(),
            rig.kind.as_str()
        );
    }
    let stop = super::stop_on_ctrl_c()?;
    let emulator = Emulator::start(&rig, &args.dir)
        .map_err(anyhow::Error::msg)
        .context("starting the emulated rig")?;
    println!("arm/trigger port: {}", emulator.arm_path.display());
    println!("profiler port:    {}", emulator.profiler_path.display());
    println!("(Ctrl-C to stop)");
    let started = std::time::Instant::now();
    while !stop.load(Ordering::SeqCst)
        && args
            .duration
            .is_none_or(|d| started.elapsed().as_secs_f64() < d)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    emulator.stop().map_err(anyhow::Error::msg)?;
    Ok(())
}
