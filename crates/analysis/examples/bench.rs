//! `cargo run --release -p washboard-analysis --example bench [-- --quick] [-- --no-map] [-- --csv DIR]`
//!
//! Prints time per rotation and error against truth for every method, with
//! ratios against a real FFT measured in the same run and against the
//! Cramer-Rao bound, then the failure map. With `--csv DIR`, also writes
//! `DIR/analysis_bench.csv` and `DIR/analysis_failure_map.csv`, which
//! `washboard plot --bench analysis-speed` and `analysis-failures` chart.

use std::fmt::Write as _;

use washboard_analysis::bench::{BenchConfig, failure_map, format_bench, format_failure_map, run};

/// A CSV field, quoted (method names hold commas).
fn q(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let csv_dir = args
        .iter()
        .position(|a| a == "--csv")
        .and_then(|i| args.get(i + 1))
        .cloned();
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
    let mut bench_csv = String::from(
        "metric,method,class,time_per_rotation_us,time_ratio,rms_error,error_unit,crb_ratio,case\n",
    );
    for r in &rows {
        let _ = writeln!(
            bench_csv,
            "{},{},{},{},{},{},{},{},{}",
            q(r.metric),
            q(r.method),
            q(r.class),
            r.time_per_rotation_us,
            r.time_ratio,
            r.rms_error,
            q(r.error_unit),
            r.crb_ratio.map_or(String::new(), |c| c.to_string()),
            q(r.case)
        );
    }
    let mut map_csv = String::from("method,axis,value,error,tolerance,pass\n");
    if !args.iter().any(|a| a == "--no-map") {
        println!("\nfailure map (error vs tolerance)");
        let map = failure_map(&cfg);
        print!("{}", format_failure_map(&map));
        for f in &map {
            let _ = writeln!(
                map_csv,
                "{},{},{},{},{},{}",
                q(f.method),
                q(f.axis),
                f.value,
                f.error,
                f.tolerance,
                u8::from(f.pass)
            );
        }
    }
    if let Some(dir) = csv_dir {
        let dir = std::path::Path::new(&dir);
        let written = std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::write(dir.join("analysis_bench.csv"), &bench_csv))
            .and_then(|()| std::fs::write(dir.join("analysis_failure_map.csv"), &map_csv));
        match written {
            Ok(()) => println!("CSV written to {}", dir.display()),
            Err(e) => {
                eprintln!("error: writing CSV to {}: {e}", dir.display());
                std::process::exit(1);
            }
        }
    }
}
