#![allow(clippy::unwrap_used)]

use std::ops::ControlFlow;

use crate::*;

/// The paper rig, on a coarser grid so that tests run quickly unoptimised.
fn small(speed_m_s: f64) -> ReducedParams {
    ReducedParams {
        cells: 2048,
        speed_m_s,
        wheel_samples: 256,
        ..ReducedParams::default()
    }
}

fn rms(h: &[f64]) -> f64 {
    let mean = h.iter().sum::<f64>() / h.len() as f64;
    (h.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / h.len() as f64).sqrt()
}

/// Runs `passes` passes and returns the profile after each.
fn profiles(params: &ReducedParams, passes: u64) -> Vec<Vec<f64>> {
    let mut m = Model::new(params).unwrap();
    let mut out = Vec::new();
    m.run(passes, &mut |r: &PassRecord<'_>| {
        out.push(r.height_m.to_vec());
        ControlFlow::Continue(())
    });
    out
}

#[test]
fn force_is_zero_out_of_contact_and_continuous_at_contact() {
    let law = ForceLaw::default();
    let (v, rho, g) = (2.0, 30.0, 9.81);
    for rate in [-1.0, 0.0, 1.0] {
        assert_eq!(law.normal_force_n(0.0, rate, v, rho, g), 0.0);
        assert_eq!(law.normal_force_n(-1e-3, rate, v, rho, g), 0.0);
        // Continuous at z = 0: the force of a barely touching wheel is small.
        let f = law.normal_force_n(1e-9, rate, v, rho, g);
        assert!(f > 0.0 || rate <= 0.0 && law.dynamic == 0.0);
        assert!(f < 1e-6, "{f}");
    }
}

#[test]
fn plastic_term_acts_only_while_penetrating() {
    let law = ForceLaw {
        dynamic: 0.5,
        plastic: 20.0,
    };
    let (z, v, rho, g) = (0.01, 2.0, 30.0, 9.81);
    let rising = law.normal_force_n(z, -0.1, v, rho, g);
    let sinking = law.normal_force_n(z, 0.1, v, rho, g);
    assert!((rising - 0.5 * rho * v * v * z).abs() < 1e-12);
    assert!((sinking - rising - 20.0 * rho * g * z * z).abs() < 1e-12);
    // The equilibrium depth carries the weight.
    let m = 0.45;
    let z0 = law.equilibrium_depth_m(m, v, rho, g);
    assert!((law.normal_force_n(z0, 1.0, v, rho, g) - m * g).abs() < 1e-9);
}

/// The bed's volume (per unit width: its mass over the density) is
/// conserved to rounding over hundreds of passes, above onset (hard
/// landings, long avalanches) and below it, though the wheel moves sand on
/// every step.
#[test]
fn sand_is_moved_not_created() {
    for (speed, passes) in [(3.5, 300), (1.0, 100)] {
        let p = small(speed);
        let mut m = Model::new(&p).unwrap();
        let start = m.heights_m().to_vec();
        let before: f64 = start.iter().sum();
        let mut plowed = 0.0;
        let mut worst = 0.0_f64;
        m.run(passes, &mut |r: &PassRecord<'_>| {
            let now: f64 = r.bed_m.iter().sum();
            worst = worst.max((now - before).abs());
            plowed += r.plowed_m2;
            ControlFlow::Continue(())
        });
        // 2048 heights of up to ~0.1 m: rounding of the moves is ~1e-14 m
        // on the sum; a lost or doubled cell of sand would be >= 1e-6.
        assert!(worst < 1e-11, "{speed} m/s: volume changed by {worst:e} m");
        let moved = start
            .iter()
            .zip(m.heights_m())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        // And sand did move (the test would pass trivially on a frozen bed).
        assert!(moved > 1e-4, "{speed} m/s: {moved}");
        assert!(plowed > 1e-3, "{speed} m/s: plowed {plowed} m^2");
    }
}

/// The plow's rule, checked after every step of long runs: under the
/// wheel at and behind its axle the bed is at or below the rim, so at the
/// axle at or below the wheel's lowest point (rounding aside), and the
/// profile a pass records is at or below the wheel's track.
#[test]
fn the_wheel_never_ends_a_step_inside_the_bed_it_leaves() {
    for (speed, shape, passes) in [
        (3.5, WheelShape::Disk, 60),
        (1.0, WheelShape::Disk, 20),
        (2.5, WheelShape::Square, 20),
    ] {
        let p = ReducedParams {
            wheel_shape: shape,
            ..small(speed)
        };
        let n = p.cells;
        let mut m = Model::new(&p).unwrap();
        let (mut steps, mut deepest_cut) = (0u64, 0.0_f64);
        m.run_checking_steps(passes, &mut |i, h, y, contour, half| {
            steps += 1;
            for (k, c) in contour[..=half].iter().enumerate() {
                let j = (i + n + k - half) % n;
                assert!(
                    h[j] <= y + c + 1e-15,
                    "{speed} m/s {shape:?}: step {steps}, cell {j}: bed {} above the rim {}",
                    h[j],
                    y + c
                );
            }
            assert!(h[i] <= y + 1e-15, "{speed} m/s {shape:?}: step {steps}");
            deepest_cut = deepest_cut.max(-y);
        });
        assert_eq!(steps, passes * n as u64);
        // The wheel was in the bed (the rule was not met by flying over it).
        assert!(deepest_cut > 1e-3, "{speed} m/s {shape:?}: {deepest_cut}");
        // The profile the next pass records lies under the wheel's track.
        m.run(1, &mut |r: &PassRecord<'_>| {
            let dx = p.circumference_m / n as f64;
            for (x, z) in r.wheel.x_m.iter().zip(&r.wheel.z_m) {
                let i = (x / dx).round() as usize % n;
                assert!(r.height_m[i] <= z + 1e-15, "{speed} m/s {shape:?}: x {x}");
            }
            ControlFlow::Continue(())
        });
    }
}

/// A pass is a stretch of one ride: rolling the initial bed by `s` cells
/// and starting the wheel `s` cells on rolls every profile by `s` cells
/// and shifts the wheel's track by `s dx`, to the bit, above onset (so
/// through flights, landings and avalanches).
#[test]
fn shifting_the_bed_and_the_start_shifts_the_whole_run() {
    let p = small(3.0);
    let n = p.cells;
    let bed = Model::new(&p).unwrap().heights_m().to_vec();
    type Pass = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, u64);
    let record = |shift: usize| -> Vec<Pass> {
        let mut rolled = bed.clone();
        rolled.rotate_right(shift);
        let mut m = Model::with_bed(&p, rolled, shift).unwrap();
        let mut out = Vec::new();
        m.run(40, &mut |r: &PassRecord<'_>| {
            let (mut h, mut b) = (r.height_m.to_vec(), r.bed_m.to_vec());
            h.rotate_left(shift);
            b.rotate_left(shift);
            out.push((
                h,
                b,
                r.wheel.z_m.clone(),
                r.wheel.force_n.clone(),
                r.wheel.x_m.clone(),
                r.plowed_m2.to_bits(),
            ));
            ControlFlow::Continue(())
        });
        out
    };
    let base = record(0);
    let dx = p.circumference_m / n as f64;
    for shift in [1, 517, n - 1] {
        let moved = record(shift);
        for (k, (a, b)) in base.iter().zip(&moved).enumerate() {
            assert!(a.0 == b.0, "shift {shift}, pass {k}: profile");
            assert!(a.1 == b.1, "shift {shift}, pass {k}: bed");
            assert!(a.2 == b.2, "shift {shift}, pass {k}: wheel height");
            assert!(a.3 == b.3, "shift {shift}, pass {k}: force");
            assert_eq!(a.5, b.5, "shift {shift}, pass {k}: plowed");
            for (xa, xb) in a.4.iter().zip(&b.4) {
                let cells = ((xb - xa) / dx).round() as i64;
                assert_eq!(cells.rem_euclid(n as i64), shift as i64, "shift {shift}");
            }
        }
    }
    // The run is not trivial: ripples grew.
    let last = &base.last().unwrap().0;
    assert!(rms(last) > 1e-3, "{}", rms(last));
}

/// No seam: the wheel rides on across the start cell. Sampled on every
/// step, its height from the last step of a pass to the first of the next
/// changes no more than between any two steps inside a pass (a restart
/// would set it down afresh), through flights and landings.
#[test]
fn the_wheel_rides_on_across_the_start_cell() {
    let p = ReducedParams {
        wheel_samples: 2048,
        ..small(3.0)
    };
    let mut m = Model::new(&p).unwrap();
    let mut last: Option<f64> = None;
    let (mut across, mut inside) = (0.0_f64, 0.0_f64);
    m.run(30, &mut |r: &PassRecord<'_>| {
        let z = &r.wheel.z_m;
        if let Some(z0) = last {
            across = across.max((z[0] - z0).abs());
        }
        for w in z.windows(2) {
            inside = inside.max((w[1] - w[0]).abs());
        }
        last = Some(z[z.len() - 1]);
        ControlFlow::Continue(())
    });
    assert!(inside > 1e-4, "the wheel barely moved: {inside:e}");
    assert!(
        across <= inside,
        "across the start cell {across:e} m, inside a pass at most {inside:e} m"
    );
}

/// No feature stays at the start cell. On a flat bed below onset the
/// wheel, set down at x = 0, sinks to its depth over its first few
/// centimetres and leaves a trough there of the sand its bow took; with
/// no seam nothing holds the trough and it fills in pass after pass.
/// (Once a pass relaxed the whole bed with the wheel at the start cell,
/// which left a 2 mm heap there for as long as the run went on.)
#[test]
fn no_feature_stays_at_the_start_cell() {
    let p = ReducedParams {
        initial_roughness_m: 0.0,
        ..small(1.0)
    };
    let n = p.cells;
    let profiles = profiles(&p, 100);
    let dx = p.circumference_m / n as f64;
    // The largest departure from the bed's median within two wheel
    // diameters of the start cell, and the spread elsewhere.
    let near = (2.0 * p.wheel_diameter_m / dx) as usize;
    let feature = |h: &[f64]| {
        let mut far: Vec<f64> = h[near..n - near].to_vec();
        far.sort_by(f64::total_cmp);
        let median = far[far.len() / 2];
        let seam = (n - near..n)
            .chain(0..near)
            .map(|i| (h[i] - median).abs())
            .fold(0.0, f64::max);
        (seam, far[far.len() - 1] - far[0])
    };
    let (first, _) = feature(&profiles[1]);
    let (mid, _) = feature(&profiles[20]);
    let (end, spread) = feature(&profiles[99]);
    assert!(
        first > 1e-3,
        "the set-down left no trough to watch: {first:e}"
    );
    assert!(
        mid < 0.7 * first && end < 0.6 * mid,
        "{first:e} {mid:e} {end:e}"
    );
    assert!(end < first / 8.0, "pass 1: {first:e} m, pass 99: {end:e} m");
    // Elsewhere the bed stayed flat (but for the trough's tail, which
    // drifts back past the start cell as it fills).
    assert!(spread < 3e-4, "{spread:e}");
}

/// Below onset the bed behind the wheel stays within the angle of repose
/// at the end of every pass, from a start rough enough to sit at it.
/// (Well above onset the relaxation of a step has a budget, and a hard
/// landing's crater can stay steeper until the wheel comes back.)
#[test]
fn slopes_stay_within_the_angle_of_repose() {
    let p = ReducedParams {
        initial_roughness_m: 2e-3,
        ..small(1.0)
    };
    let n = p.cells;
    let limit = p.repose_angle_deg.to_radians().tan();
    let dx = p.circumference_m / n as f64;
    // The wheel ends a pass over cell n - 1; its window reaches 1.25
    // radii ahead and a radius and a cell behind.
    let half = (p.wheel_diameter_m / 2.0 / dx) as usize;
    let start = Model::new(&p).unwrap().heights_m().to_vec();
    let steepest_start = (0..n - 1)
        .map(|i| (start[i + 1] - start[i]).abs() / dx)
        .fold(0.0, f64::max);
    // The relaxed start is at the bound: the test has slopes to keep.
    assert!(steepest_start > 0.99 * limit, "{steepest_start}");
    let mut m = Model::new(&p).unwrap();
    m.run(40, &mut |r: &PassRecord<'_>| {
        for i in 2 * half + 3..n - half - 3 {
            let s = (r.bed_m[i + 1] - r.bed_m[i]).abs() / dx;
            assert!(
                s <= limit * (1.0 + 1.1e-3),
                "pass {}: slope {s} above tan theta {limit} at cell {i}",
                r.pass
            );
        }
        ControlFlow::Continue(())
    });
}

#[test]
fn relaxation_conserves_and_bounds() {
    let mut h = vec![0.0; 64];
    h[10] = 1.0;
    relax_periodic(&mut h, 0.01);
    assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for i in 0..64 {
        assert!((h[(i + 1) % 64] - h[i]).abs() <= 0.01 * (1.0 + 1.1e-3));
    }
}

#[test]
fn a_run_is_a_function_of_its_seed() {
    let p = small(3.0);
    let a = profiles(&p, 5);
    let b = profiles(&p, 5);
    assert_eq!(a, b);
    let c = profiles(&ReducedParams { seed: 2, ..p }, 5);
    assert_ne!(a, c);
}

#[test]
fn bed_stays_flat_well_below_onset_and_ripples_grow_well_above() {
    let slow = profiles(&small(1.0), 150);
    let fast = profiles(&small(3.5), 150);
    let r0 = rms(&slow[0]);
    let slow_end = rms(slow.last().unwrap());
    let fast_end = rms(fast.last().unwrap());
    // Initial roughness 0.1 mm: the slow bed keeps grain-scale texture of
    // a few tenths of a millimetre; the fast one grows ripples of
    // millimetres to centimetres.
    assert!(slow_end < 1e-3, "slow rms {slow_end}");
    assert!(fast_end > 5e-3, "fast rms {fast_end}");
    assert!(fast_end > 10.0 * slow_end.max(r0));
}

#[test]
fn wheel_track_is_sampled_on_the_pass() {
    let p = small(2.0);
    let mut m = Model::new(&p).unwrap();
    m.run(1, &mut |r: &PassRecord<'_>| {
        assert_eq!(r.wheel.t_s.len(), 256);
        assert_eq!(r.x_m.len(), 2048);
        assert!((r.period_s - p.circumference_m / p.speed_m_s).abs() < 1e-12);
        assert!(r.wheel.x_m.windows(2).all(|w| w[1] > w[0]));
        assert!(r.wheel.t_s.last().unwrap() < &r.period_s);
        // Resting on the bed at its weight on average.
        let w = p.wheel_mass_kg * p.gravity_m_s2;
        assert!((r.mean_force_n - w).abs() < 0.2 * w, "{}", r.mean_force_n);
        ControlFlow::Continue(())
    });
}

#[test]
fn bad_parameters_name_the_field() {
    let e = Model::new(&ReducedParams {
        speed_m_s: -1.0,
        ..ReducedParams::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("speed_m_s"), "{e}");
    let e = Model::new(&ReducedParams {
        flux_coefficient: 2.0,
        ..ReducedParams::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("flux_coefficient"), "{e}");
}

/// Every pass (bed, wheel track, force, relaxation) of the fast step
/// equals the reference step's to the bit, below onset, above it (deep
/// contact, long avalanches) and with the flat-bottomed square wheel.
#[test]
fn fast_kernel_is_bit_identical_to_the_reference() {
    for (speed, shape, passes) in [
        (1.0, WheelShape::Disk, 5),
        (3.5, WheelShape::Disk, 40),
        (2.5, WheelShape::Square, 10),
    ] {
        let p = ReducedParams {
            wheel_shape: shape,
            initial_roughness_m: 1e-3,
            ..small(speed)
        };
        let record = |kernel: Kernel| {
            let mut m = Model::new(&p).unwrap();
            m.set_kernel(kernel);
            let mut out = Vec::new();
            m.run(passes, &mut |r: &PassRecord<'_>| {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                out.push((
                    bits(r.height_m),
                    bits(r.bed_m),
                    bits(&r.wheel.z_m),
                    bits(&r.wheel.force_n),
                    r.mean_force_n.to_bits(),
                    r.plowed_m2.to_bits(),
                ));
                ControlFlow::Continue(())
            });
            out
        };
        let fast = record(Kernel::Fast);
        let reference = record(Kernel::Reference);
        assert_eq!(fast.len(), passes as usize);
        for (k, (a, b)) in fast.iter().zip(&reference).enumerate() {
            assert!(a == b, "{speed} m/s {shape:?}: pass {k} differs");
        }
        // The bed moved: the comparison is not of two frozen beds.
        assert_ne!(fast[0].0, fast[passes as usize - 1].0);
    }
}

#[test]
fn a_bed_of_the_callers_is_checked() {
    let p = small(2.0);
    let e = Model::with_bed(&p, vec![0.0; 7], 0).unwrap_err();
    assert!(e.to_string().contains("heights_m"), "{e}");
    let e = Model::with_bed(&p, vec![f64::NAN; p.cells], 0).unwrap_err();
    assert!(e.to_string().contains("heights_m"), "{e}");
    let e = Model::with_bed(&p, vec![0.0; p.cells], p.cells).unwrap_err();
    assert!(e.to_string().contains("start_cell"), "{e}");
    let m = Model::with_bed(&p, vec![0.0; p.cells], 5).unwrap();
    assert_eq!(m.heights_m(), vec![0.0; p.cells].as_slice());
}

/// Every `#[target_feature]` copy of a hot loop is compiled with exactly
/// the features `washboard_cpu::x86_64_v3` checks for (the attribute takes
/// a literal, so the lists could drift apart).
#[test]
fn the_v3_copies_use_the_features_that_are_checked() {
    let attr = format!(
        "#[target_feature(enable = \"{}\")]",
        washboard_cpu::V3_FEATURES
    );
    let src = include_str!("model.rs");
    let copies = src.matches("#[target_feature").count();
    assert!(copies > 0, "model.rs has no v3 copy");
    assert_eq!(
        src.matches(attr.as_str()).count(),
        copies,
        "model.rs: {attr}"
    );
}
