//! Recorder throughput through real pseudo-terminals: the emulated paper
//! rig at 1x (CPU use) and compressed in time (data rate), dropped frames,
//! and memory over a long recording. Prints measured figures and ratios
//! against the 1x baseline measured in the same run.
//!
//!     cargo run --release -p washboard-rig --example rig_throughput [-- SPEEDUP SECONDS]
//!
//! CPU and memory are of this process, which runs both the emulator and
//! the recorder: an upper bound for the recorder alone.

use std::path::Path;
use std::time::Instant;

use washboard_rig::emulator::Emulator;
use washboard_rig::recorder::{PortPaths, RecordOptions, record};
use washboard_session::RigConfig;

fn cpu_seconds() -> f64 {
    // utime and stime, fields 14 and 15 of /proc/self/stat, in clock ticks.
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit(')').next().unwrap_or("");
    let f: Vec<f64> = after
        .split_whitespace()
        .filter_map(|v| v.parse().ok())
        .collect();
    // after ')' fields start at 3 (state is not numeric and is skipped by
    // the parse filter), so utime/stime are at 11 and 12 here.
    (f.get(10).copied().unwrap_or(0.0) + f.get(11).copied().unwrap_or(0.0)) / 100.0
}

fn rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

struct Row {
    speedup: f64,
    rotations: usize,
    wall_s: f64,
    cpu_s: f64,
    dropped: u64,
    bad: u64,
    rss_first_mib: f64,
    rss_last_mib: f64,
}

fn measure(rig: &RigConfig, speedup: f64, seconds: f64) -> Row {
    let mut rig = rig.clone();
    if let Some(e) = rig.emulator.as_mut() {
        e.speedup = speedup;
    }
    let tmp = std::env::temp_dir().join(format!(
        "washboard-throughput-{}-{speedup}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&tmp);
    let emulator = Emulator::start(&rig, &tmp.join("ports")).expect("emulator");
    let ports = PortPaths::at(&emulator.arm_path, &emulator.profiler_path);
    let options = RecordOptions {
        duration_s: Some(seconds),
        ..RecordOptions::default()
    };
    let (cpu0, t0) = (cpu_seconds(), Instant::now());
    let mut rss = Vec::new();
    let outcome = record(&rig, &ports, &tmp.join("session"), &options, |_, _| {
        rss.push(rss_mib())
    })
    .expect("record");
    let (cpu, wall) = (cpu_seconds() - cpu0, t0.elapsed().as_secs_f64());
    emulator.stop().expect("stop");
    let _ = std::fs::remove_dir_all(&tmp);
    let quarter = (rss.len() / 4).max(1);
    let max = |s: &[f64]| s.iter().copied().fold(0.0, f64::max);
    Row {
        speedup,
        rotations: outcome.rotations,
        wall_s: wall,
        cpu_s: cpu,
        dropped: outcome.dropped_frames,
        bad: outcome.bad_frames,
        rss_first_mib: max(&rss[..quarter.min(rss.len())]),
        rss_last_mib: max(&rss[rss.len().saturating_sub(quarter)..]),
    }
}

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let speedup = args.first().copied().unwrap_or(50.0);
    let seconds = args.get(1).copied().unwrap_or(60.0);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rig-config/emulated.toml");
    let rig = RigConfig::load(&path).expect("rig-config/emulated.toml");
    let arm_hz = rig.arm.as_ref().map_or(2000.0, |a| a.sample_rate_hz);
    let profiler = rig.profiler.as_ref().expect("profiler");
    // Wire bytes per second at 1x: payload, CRC, COBS and two delimiters.
    let arm_bps = arm_hz * 2.0 + arm_hz / 20.0 * (10.0 + 5.0);
    let profiler_bps =
        profiler.sample_rate_hz * (f64::from(profiler.points_per_profile) * 2.0 + 8.0 + 5.0);
    let base_bps = arm_bps + profiler_bps;

    println!(
        "emulated paper rig: {:.1} kB/s on the wire at 1x",
        base_bps / 1e3
    );
    let base = measure(&rig, 1.0, 10.0);
    let fast = measure(&rig, speedup, seconds);
    println!(
        "{:>8} {:>9} {:>8} {:>8} {:>10} {:>8} {:>5} {:>12} {:>12}",
        "speedup",
        "rotations",
        "wall s",
        "cpu s",
        "cpu %",
        "dropped",
        "bad",
        "rss 1st MiB",
        "rss last MiB"
    );
    for r in [&base, &fast] {
        println!(
            "{:>8.0} {:>9} {:>8.1} {:>8.2} {:>9.1}% {:>8} {:>5} {:>12.1} {:>12.1}",
            r.speedup,
            r.rotations,
            r.wall_s,
            r.cpu_s,
            100.0 * r.cpu_s / r.wall_s,
            r.dropped,
            r.bad,
            r.rss_first_mib,
            r.rss_last_mib
        );
    }
    let rate_ratio =
        (fast.rotations as f64 / fast.wall_s) / (base.rotations as f64 / base.wall_s).max(1e-9);
    println!(
        "data rate: {:.2} MB/s at {speedup}x, {rate_ratio:.1}x the 1x run's rotations per second",
        base_bps * speedup / 1e6
    );
    println!(
        "CPU at 1x: {:.1}% of one core (emulator and recorder together)",
        100.0 * base.cpu_s / base.wall_s
    );
    println!(
        "memory over the {speedup}x run: {:.1} MiB in the first quarter, {:.1} MiB in the last ({:+.1}%)",
        fast.rss_first_mib,
        fast.rss_last_mib,
        100.0 * (fast.rss_last_mib / fast.rss_first_mib.max(1e-9) - 1.0)
    );
    println!(
        "target: 50x with zero dropped frames: {}",
        if speedup >= 50.0 && fast.dropped == 0 && fast.bad == 0 {
            "met"
        } else {
            "NOT met"
        }
    );
}
