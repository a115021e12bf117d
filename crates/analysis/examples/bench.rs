//! `cargo run --release -p washboard-analysis --example bench [-- --quick] [-- --no-map]`
//!
//! Prints time per rotation and error against truth for every method, with
//! ratios against a real FFT measured in the same run and against the
//! Cramer-Rao bound, then the failure map.

use washboard_analysis::bench::{BenchConfig, failure_map, format_bench, format_failure_map, run};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let cfg = if quick {
        BenchConfig {
            timing_rotations: 50,
            trials: 40,
            ..BenchConfig::default()
        }
    } else {
        BenchConfig::default()
    };
    println!(
        "washboard-analysis benchmark: N = {}, {} rotations timed per method, {} trials per error",
        cfg.n_samples, cfg.timing_rotations, cfg.trials
    );
    let rows = run(&cfg);
    print!("{}", format_bench(&rows));
    if !args.iter().any(|a| a == "--no-map") {
        println!("\nfailure map (error vs tolerance)");
        print!("{}", format_failure_map(&failure_map(&cfg)));
    }
}
