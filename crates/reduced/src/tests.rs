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

#[test]
fn sand_is_moved_not_created() {
    let p = small(3.5);
    let mut m = Model::new(&p).unwrap();
    let before: f64 = m.heights_m().iter().sum();
    let mut moved = 0.0_f64;
    let start = m.heights_m().to_vec();
    m.run(60, &mut |r: &PassRecord<'_>| {
        let now: f64 = r.height_m.iter().sum();
        assert!(
            (now - before).abs() < 1e-12 * r.height_m.len() as f64,
            "pass {}: volume changed by {:e}",
            r.pass,
            now - before
        );
        ControlFlow::Continue(())
    });
    for (a, b) in start.iter().zip(m.heights_m()) {
        moved = moved.max((a - b).abs());
    }
    // And sand did move (the test would pass trivially on a frozen bed).
    assert!(moved > 1e-4, "{moved}");
}

#[test]
fn slopes_stay_within_the_angle_of_repose() {
    let p = small(3.5);
    let limit = p.repose_angle_deg.to_radians().tan();
    let dx = p.circumference_m / p.cells as f64;
    let mut steepest = 0.0_f64;
    for h in profiles(&p, 80) {
        let n = h.len();
        for i in 0..n {
            let s = (h[(i + 1) % n] - h[i]).abs() / dx;
            assert!(
                s <= limit * (1.0 + 1.1e-3),
                "slope {s} above tan theta {limit}"
            );
            steepest = steepest.max(s);
        }
    }
    // Ripples reached the bound: the relaxation did work.
    assert!(steepest > 0.5 * limit, "{steepest}");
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
                    bits(&r.wheel.z_m),
                    bits(&r.wheel.force_n),
                    r.mean_force_n.to_bits(),
                    r.relax_moves,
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
