//! `cargo run --release -p washboard-dem --example structure_cells`
//!
//! Time of the radical tessellation (`washboard_dem::structure`) per
//! grain on jittered poly-disperse beds of 2,000 to 100,000 grains, 20
//! diameters thick (the paper's), so Fig. 5 of a full-size DEM snapshot
//! costs what it prints. Also checks on each bed that the closed cells
//! tile the box (areas summing to its area with a ceiling).

use std::time::Instant;

use washboard_dem::structure::{Bounds, radical_cells};

fn bed(n: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let d = 0.008;
    let rows = 20;
    let cols = n / rows;
    let mut s = seed;
    let mut rand = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut x, mut y, mut r) = (Vec::new(), Vec::new(), Vec::new());
    for row in 0..rows {
        for col in 0..cols {
            let shift = if row % 2 == 1 { 0.5 * d } else { 0.0 };
            x.push(col as f64 * d + shift + 0.1 * d * (rand() - 0.5));
            y.push(0.5 * d + row as f64 * 0.87 * d + 0.1 * d * (rand() - 0.5));
            r.push(0.5 * d * (0.8 + 0.4 * rand()) * 0.95);
        }
    }
    (x, y, r, cols as f64 * d)
}

fn main() {
    println!(
        "{:>8} {:>10} {:>12} {:>14}",
        "grains", "time ms", "us/grain", "tiling error"
    );
    let mut first = None;
    for n in [2_000, 25_000, 100_000] {
        let (x, y, r, l) = bed(n, 7);
        let top = y.iter().copied().fold(0.0, f64::max) + 0.008;
        let open = Bounds {
            periodic_length_m: l,
            floor_y_m: Some(0.0),
            ceiling_y_m: None,
        };
        let t = Instant::now();
        let cells = radical_cells(&x, &y, &r, &open).expect("valid bed");
        let dt = t.elapsed().as_secs_f64();
        let closed = Bounds {
            ceiling_y_m: Some(top),
            ..open
        };
        let total: f64 = radical_cells(&x, &y, &r, &closed)
            .expect("valid bed")
            .iter()
            .map(|c| c.area_m2)
            .sum();
        let per = 1e6 * dt / cells.len() as f64;
        let base = *first.get_or_insert(per);
        println!(
            "{:>8} {:>10.1} {:>12.2} {:>14.1e}   ({:.2}x the 2,000-grain cost per grain; {} open)",
            cells.len(),
            1e3 * dt,
            per,
            (total - l * top).abs() / (l * top),
            per / base,
            cells.iter().filter(|c| c.open).count()
        );
    }
}
