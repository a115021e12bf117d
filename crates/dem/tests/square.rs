//! The square body (the paper's non-rotating square "wheel") against
//! disks: analytic checks of its contact geometry and force law, and the
//! square wheel on a bed (no rotation, bit-identical resume).
#![allow(clippy::unwrap_used)]

use washboard_dem::*;

const R: f64 = 4.0e-3;
const SIDE: f64 = 0.1;

fn params(gravity: f64) -> DemParams {
    DemParams {
        sim: SimParams {
            length_m: 1.0,
            gravity_m_s2: [0.0, -gravity],
            floor: Floor::None,
            ..SimParams::default()
        },
        ..DemParams::default()
    }
}

/// Fixed spectator grains far from everything, so that the median radius
/// is a grain's and the square counts as a big body.
fn spectators() -> Vec<GrainInit> {
    (0..4)
        .map(|k| GrainInit {
            x_m: 0.6 + 0.05 * k as f64,
            y_m: 0.5,
            radius_m: R,
            fixed: true,
            ..GrainInit::default()
        })
        .collect()
}

/// The square (id 0, centred at (0.3, 0.5)), a grain (id 1) and the
/// spectators.
fn scene(square_fixed: bool, grain: GrainInit) -> Vec<GrainInit> {
    let mut v = vec![
        GrainInit {
            fixed: square_fixed,
            ..GrainInit::square(0.3, 0.5, SIDE, 0.05)
        },
        GrainInit {
            radius_m: R,
            ..grain
        },
    ];
    v.extend(spectators());
    v
}

fn pair_force(sim: &Simulation) -> Option<ContactRecord> {
    sim.contacts()
        .into_iter()
        .find(|c| (c.id_i, c.id_j) == (0, 1) || (c.id_i, c.id_j) == (1, 0))
}

/// Force of the square on the grain (N).
fn force_on_grain(sim: &Simulation) -> [f64; 2] {
    match pair_force(sim) {
        Some(c) if c.id_i == 1 => [c.fx_on_i_n, c.fy_on_i_n],
        Some(c) => [-c.fx_on_i_n, -c.fy_on_i_n],
        None => [0.0, 0.0],
    }
}

#[test]
fn a_grain_rests_on_the_top_face_with_the_static_overlap() {
    let mut p = params(9.81);
    // Drag settles the grain quickly; it acts on velocities only.
    p.sim.background_damping_1_s = 20.0;
    let h = 0.5 * SIDE;
    let grain = GrainInit {
        x_m: 0.3 + 0.6 * h,
        y_m: 0.5 + h + R + 1e-4,
        ..GrainInit::default()
    };
    let mut sim = Simulation::new(&scene(true, grain), &p).unwrap();
    sim.run_steps(40_000).unwrap();
    let g = sim.grain(1).unwrap();
    let m = g.mass_kg;
    let expect_overlap = m * 9.81 / p.contact.k_n_n_m;
    let overlap = R - (g.y_m - (0.5 + h));
    assert!(
        (overlap - expect_overlap).abs() < 0.01 * expect_overlap,
        "overlap {overlap} vs m g / k_n {expect_overlap}"
    );
    // It stays where it landed on the face (a flat face has no slope).
    assert!((g.x_m - (0.3 + 0.6 * h)).abs() < 1e-9, "x {}", g.x_m);
    let f = force_on_grain(&sim);
    assert!((f[1] - m * 9.81).abs() < 0.01 * m * 9.81, "{f:?}");
    assert!(f[0].abs() < 1e-6 * m * 9.81, "{f:?}");
    // A grain riding on the square is not bed: the surface profile there
    // is the floor level (0 without a floor), the spectators still show.
    let prof = sim.surface_profile_grid(1000);
    let at = |x: f64| prof.height_m[(x * 1000.0).round() as usize];
    assert_eq!(at(g.x_m), 0.0);
    assert!((at(0.6) - (0.5 + R)).abs() < 1e-9, "{}", at(0.6));
}

#[test]
fn a_grain_on_a_corner_is_pushed_along_the_corner_to_centre_vector() {
    let p = params(0.0);
    let h = 0.5 * SIDE;
    let corner = [0.3 + h, 0.5 + h];
    // Centres around the top-right corner, outside both faces' extensions,
    // at a distance of 0.75 r from it (overlap 0.25 r), at rest.
    for angle_deg in [10.0_f64, 30.0, 45.0, 60.0, 80.0] {
        let a = angle_deg.to_radians();
        let dist = 0.75 * R;
        let grain = GrainInit {
            x_m: corner[0] + dist * a.cos(),
            y_m: corner[1] + dist * a.sin(),
            ..GrainInit::default()
        };
        let sim = Simulation::new(&scene(true, grain), &p).unwrap();
        let f = force_on_grain(&sim);
        let k = p.contact.k_n_n_m;
        let mag = f[0].hypot(f[1]);
        assert!(
            (mag - k * 0.25 * R).abs() < 1e-9 * mag,
            "{angle_deg} deg: |F| {mag} vs k delta {}",
            k * 0.25 * R
        );
        let (ux, uy) = (a.cos(), a.sin());
        assert!(
            (f[0] / mag - ux).abs() < 1e-12 && (f[1] / mag - uy).abs() < 1e-12,
            "{angle_deg} deg: direction {:?}",
            [f[0] / mag, f[1] / mag]
        );
    }
    // Beside the right face, below the corner: pushed straight out along x.
    let grain = GrainInit {
        x_m: 0.3 + h + 0.7 * R,
        y_m: 0.5 + 0.8 * h,
        ..GrainInit::default()
    };
    let sim = Simulation::new(&scene(true, grain), &p).unwrap();
    let f = force_on_grain(&sim);
    assert!(f[0] > 0.0 && f[1] == 0.0, "{f:?}");
}

#[test]
fn a_grain_with_its_centre_inside_the_square_is_pushed_out_through_the_nearest_face() {
    let mut p = params(0.0);
    let h = 0.5 * SIDE;
    let k = p.contact.k_n_n_m;
    // Centre 0.1 r inside the left face: overlap 1.1 r, above the default
    // blow-up limit, which refuses it.
    let grain = GrainInit {
        x_m: 0.3 - h + 0.1 * R,
        y_m: 0.5 + 0.3 * h,
        ..GrainInit::default()
    };
    let e = Simulation::new(&scene(true, grain), &p).unwrap_err();
    assert!(matches!(e, DemError::BlowUp { .. }), "{e}");
    // With the limit raised, the force is well defined: out through the
    // left face, k (r + depth).
    p.sim.blowup.max_overlap_fraction = 2.0;
    let sim = Simulation::new(&scene(true, grain), &p).unwrap();
    let f = force_on_grain(&sim);
    assert!(
        f[1] == 0.0 && (f[0] + k * 1.1 * R).abs() < 1e-9 * k * R,
        "{f:?}"
    );
    // At the very centre: out through the top face, k (r + h).
    let grain = GrainInit {
        x_m: 0.3,
        y_m: 0.5,
        ..GrainInit::default()
    };
    p.sim.blowup.max_overlap_fraction = 100.0;
    let sim = Simulation::new(&scene(true, grain), &p).unwrap();
    let f = force_on_grain(&sim);
    assert!(
        f[0] == 0.0 && (f[1] - k * (R + h)).abs() < 1e-9 * k * h,
        "{f:?}"
    );
    // Below the bottom face (centre 0.8 r from it): pushed down, k 0.2 r.
    let grain = GrainInit {
        x_m: 0.3 + 0.2 * h,
        y_m: 0.5 - h - 0.8 * R,
        ..GrainInit::default()
    };
    let sim = Simulation::new(&scene(true, grain), &p).unwrap();
    let f = force_on_grain(&sim);
    assert!(
        f[0] == 0.0 && (f[1] + k * 0.2 * R).abs() < 1e-9 * k * R,
        "{f:?}"
    );
}

/// A grain sent at 0.5 m/s onto the fixed square, along `dir` (unit,
/// pointing at the face), from `gap` away, with the time step `step`.
/// Returns the measured restitution.
fn bounce(dir: [f64; 2], at: [f64; 2], gap: f64, step: TimeStep) -> f64 {
    let mut p = params(0.0);
    p.sim.time_step = step;
    let v = 0.5;
    let grain = GrainInit {
        x_m: at[0] - dir[0] * gap,
        y_m: at[1] - dir[1] * gap,
        vx_m_s: v * dir[0],
        vy_m_s: v * dir[1],
        ..GrainInit::default()
    };
    let mut sim = Simulation::new(&scene(true, grain), &p).unwrap();
    let mut touched = false;
    for _ in 0..400_000 {
        sim.step().unwrap();
        let c = pair_force(&sim).is_some();
        if touched && !c {
            break;
        }
        touched |= c;
    }
    assert!(touched, "the grain never reached the face");
    // The step just after the contact still takes part of the dashpot
    // (the window around the contact's end), and a step's force reaches
    // the reported velocity only half by the end of that step: read two
    // steps later, once the pair is out of reach.
    sim.run_steps(2).unwrap();
    let g = sim.grain(1).unwrap();
    -(g.vx_m_s * dir[0] + g.vy_m_s * dir[1]) / v
}

#[test]
fn restitution_off_a_face_meets_the_default_tolerance() {
    let e = ContactParams::default().restitution;
    let h = 0.5 * SIDE;
    // Grain centres at first touch: onto the top face, onto the left face.
    let faces = [
        ("top", [0.0, -1.0], [0.3 + 0.2 * h, 0.5 + h + R]),
        ("left", [1.0, 0.0], [0.3 - h - R, 0.5 - 0.4 * h]),
    ];
    // The contact's start falls anywhere between steps (the gaps); at the
    // default step, chosen for the lightest pair (the grain and a
    // spectator), and at t_c / 50, the face contact is within the default
    // tolerance like a disk's (read two steps after the contact: read on
    // the step it ends, it was up to 1.3 % off at t_c / 50).
    for step in [TimeStep::default(), TimeStep::StepsPerCollision(50.0)] {
        for (name, dir, at) in faces {
            for gap in [1.0e-4, 1.37e-4, 2.0e-4, 2.71e-4] {
                let m = bounce(dir, at, gap, step);
                assert!(
                    (m - e).abs() <= DEFAULT_RESTITUTION_TOLERANCE * e,
                    "{step:?}, {name} face, gap {gap}: e = {m}, expected {e}"
                );
            }
        }
    }
}

#[test]
fn a_square_on_a_flat_grain_layer_bears_its_weight_and_never_rotates() {
    let mut p = params(9.81);
    p.sim.background_damping_1_s = 5.0;
    // A row of fixed grains touching along x (top at y = 2 r).
    let mut grains: Vec<GrainInit> = (0..120)
        .map(|k| GrainInit {
            x_m: (k as f64 + 0.5) * 2.0 * R,
            y_m: R,
            radius_m: R,
            fixed: true,
            ..GrainInit::default()
        })
        .collect();
    let mass = 0.05;
    let h = 0.5 * SIDE;
    let id = grains.len() as u32;
    grains.push(GrainInit {
        // Told to spin: a square ignores it.
        omega_rad_s: 0.0,
        ..GrainInit::square(0.4, 2.0 * R + h + 1e-3, SIDE, mass)
    });
    let mut sim = Simulation::new(&grains, &p).unwrap();
    sim.set_velocity(id, [0.0, 0.0, 3.0]).unwrap();
    sim.set_rotation_locked(id, false).unwrap();
    assert_eq!(sim.grain(id).unwrap().omega_rad_s, 0.0);
    sim.run_steps(30_000).unwrap();
    // Mean bed force over the last steps: m g.
    let n = 2000;
    let mut fz = 0.0;
    for _ in 0..n {
        sim.step().unwrap();
        let f = sim.body_force(id).unwrap();
        fz += f[1] + mass * 9.81;
        assert_eq!(sim.grain(id).unwrap().omega_rad_s, 0.0);
    }
    fz /= n as f64;
    assert!(
        (fz - mass * 9.81).abs() < 0.01 * mass * 9.81,
        "bed force {fz} N vs weight {}",
        mass * 9.81
    );
    // Its bottom face rests on the grains' tops, slightly pressed in.
    let bottom = sim.bottom_m(id).unwrap();
    assert!(
        bottom < 2.0 * R && bottom > 2.0 * R - 1e-4,
        "bottom {bottom}"
    );
    assert_eq!(sim.square_side_m(id).unwrap(), Some(SIDE));
    assert_eq!(sim.state().omega_rad_s[sim.state().len() - 1], 0.0);
}

#[test]
fn squares_are_checked_on_construction() {
    let p = params(9.81);
    let mut bad = scene(true, GrainInit::default());
    bad[0].radius_m *= 1.1;
    let e = Simulation::new(&bad, &p).unwrap_err();
    assert!(e.to_string().contains("circumscribed"), "{e}");
    let mut two = scene(true, GrainInit::default());
    two.push(GrainInit::square(0.8, 0.3, SIDE, 0.05));
    let e = Simulation::new(&two, &p).unwrap_err();
    assert!(e.to_string().contains("only one square"), "{e}");
    let mut spin = scene(true, GrainInit::default());
    spin[0].omega_rad_s = 1.0;
    assert!(Simulation::new(&spin, &p).is_err());
}

fn square_run() -> (Washboard, DemParams) {
    let mut p = DemParams::default();
    p.sim.length_m = 40.0 * p.grain.diameter_m;
    let bed = BedParams {
        thickness_diameters: 4.0,
        seed: 3,
        ..BedParams::default()
    };
    let (sim, _) = make_bed(&bed, &p).unwrap();
    let wheel = WheelParams::relative(
        p.grain.diameter_m,
        p.grain.areal_density_kg_m2,
        12.5,
        0.2,
        1.0,
    );
    let square = wheel.with_shape(WheelShape::Square);
    assert!((square.mass_kg / wheel.mass_kg - 4.0 / std::f64::consts::PI).abs() < 1e-12);
    (Washboard::new(&sim, &p, &square).unwrap(), p)
}

#[test]
fn the_square_wheel_rides_the_bed_without_rotating_and_resumes_bit_identically() {
    let (mut a, p) = square_run();
    let opts = PassOptions {
        samples_per_pass: 40,
        profile_points: 64,
        ..PassOptions::default()
    };
    let id = a.wheel_id();
    let side = a.sim().square_side_m(id).unwrap().unwrap();
    assert!((side - 12.5 * p.grain.diameter_m).abs() < 1e-12);
    let first = a.run_pass(&opts, &mut |_| {}).unwrap();
    // Its flat bottom rides on the highest grains (pushing a heap ahead of
    // its leading face): touching now and then, never sinking into this
    // 4 d bed nor flying off from where it started, just above the bed.
    assert!(first.track.iter().filter(|s| s.in_contact).count() >= 3);
    let (z0, d) = (first.track[0].z_m, p.grain.diameter_m);
    for s in &first.track {
        assert!(
            s.z_m > z0 - 2.0 * d && s.z_m < z0 + 2.0 * d,
            "bottom {} started at {z0}",
            s.z_m
        );
    }
    assert!(
        first
            .track
            .iter()
            .filter(|s| !s.in_contact)
            .all(|s| s.fx_n == 0.0 && s.fz_n == 0.0)
    );
    let st = State::decode(&{
        let mut b = Vec::new();
        a.sim().state().encode(&mut b);
        b
    })
    .unwrap();
    assert_eq!(st.square_side_m.iter().filter(|&&s| s > 0.0).count(), 1);
    let pa = a.run_pass(&opts, &mut |_| {}).unwrap();
    let mut b = Washboard::from_state(&st, &p).unwrap();
    assert_eq!(b.sim().square_side_m(b.wheel_id()).unwrap(), Some(side));
    let pb = b.run_pass(&opts, &mut |_| {}).unwrap();
    assert_eq!(pa.profile, pb.profile);
    assert_eq!(pa.track, pb.track);
    assert_eq!(a.sim().state(), b.sim().state());
    let w = a.sim().grain(id).unwrap();
    assert_eq!(w.omega_rad_s, 0.0, "the square turned");
}

#[test]
fn checkpoints_before_square_bodies_still_read() {
    let p = params(9.81);
    let grain = GrainInit {
        x_m: 0.3,
        y_m: 0.5 + 0.5 * SIDE + R + 1e-3,
        ..GrainInit::default()
    };
    let mut sim = Simulation::new(&scene(false, grain), &p).unwrap();
    sim.run_steps(10).unwrap();
    let mut b = Vec::new();
    sim.state().encode(&mut b);
    assert_eq!(&b[..8], b"WBDEMCK4");
    let st = State::decode(&b).unwrap();
    assert_eq!(st, sim.state());
    // The old format: another magic and no square_side_m field (nor the
    // later optional vertical_held: two empty vectors, 8 bytes each).
    let mut disks = sim.state();
    disks.square_side_m.clear();
    disks.vertical_held.clear();
    let mut old = Vec::new();
    disks.encode(&mut old);
    old.truncate(old.len() - 16);
    old[..8].copy_from_slice(b"WBDEMCK3");
    assert_eq!(State::decode(&old).unwrap(), disks);
}
