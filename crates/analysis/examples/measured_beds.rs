//! `cargo run --release -p washboard-analysis --example measured_beds -- DIR`
//!
//! Writes the measured-bed fixtures (`fixtures/measured-beds/`): profiles
//! made by [`generate_measured_bed`] with the settings below, one CSV per
//! bed (`x_m,height_m`, 4096 samples on a 4.46 m track), and
//! `beds.csv`, the table of what each one holds. The fixture test
//! (`tests/measured_fixtures.rs`) checks that the files are what this
//! generator makes and that the analysis reads them right.

use std::fmt::Write as _;
use washboard_analysis::synthetic::{MeasuredBed, generate_measured_bed};

/// `(file stem, bed, seed)`: the axes where a white-noise test or a
/// height-only crest count fails.
fn beds() -> Vec<(&'static str, MeasuredBed, u64)> {
    let base = MeasuredBed::default();
    vec![
        (
            "flat-white-1mm",
            MeasuredBed {
                background_slope: 0.0,
                ..base.clone()
            },
            1,
        ),
        (
            "flat-pink-2mm",
            MeasuredBed {
                background_slope: -1.0,
                background_rms_m: 0.002,
                ..base.clone()
            },
            2,
        ),
        (
            "flat-red-3mm",
            MeasuredBed {
                background_slope: -2.0,
                background_rms_m: 0.003,
                ..base.clone()
            },
            3,
        ),
        (
            "flat-k3-1mm",
            MeasuredBed {
                background_slope: -3.0,
                ..base.clone()
            },
            4,
        ),
        (
            "ripples20-red-shoulders",
            MeasuredBed {
                ripples: Some((20.0, 0.006)),
                shoulder_fraction: 0.2,
                ..base.clone()
            },
            5,
        ),
        (
            "ripples9-red-30mm",
            MeasuredBed {
                ripples: Some((9.0, 0.03)),
                background_rms_m: 0.002,
                ..base
            },
            6,
        ),
    ]
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "fixtures/measured-beds".into());
    let dir = std::path::Path::new(&dir);
    if let Err(e) = std::fs::create_dir_all(dir) {
        eprintln!("error: cannot create {}: {e}", dir.display());
        std::process::exit(1);
    }
    let mut table = String::from(
        "file,ripples,crest_height_m,background_rms_m,background_slope,shoulder_fraction,seed\n",
    );
    for (stem, bed, seed) in beds() {
        let (h, count) = generate_measured_bed(&bed, seed);
        let dx = bed.circumference_m / h.len() as f64;
        let mut csv = String::from("x_m,height_m\n");
        for (i, v) in h.iter().enumerate() {
            let _ = writeln!(csv, "{:.6},{:.7}", i as f64 * dx, v);
        }
        let path = dir.join(format!("{stem}.csv"));
        if let Err(e) = std::fs::write(&path, csv) {
            eprintln!("error: cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        let _ = writeln!(
            table,
            "{stem}.csv,{count},{},{},{},{},{seed}",
            bed.ripples.map_or(0.0, |r| r.1),
            bed.background_rms_m,
            bed.background_slope,
            bed.shoulder_fraction
        );
        println!("{} ({count} ripples)", path.display());
    }
    if let Err(e) = std::fs::write(dir.join("beds.csv"), table) {
        eprintln!("error: cannot write beds.csv: {e}");
        std::process::exit(1);
    }
}
