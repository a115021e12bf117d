//! Analytic physics checks (issue 3 verification list).
#![allow(clippy::unwrap_used)]

use washboard_dem::*;

fn no_gravity(length_m: f64) -> DemParams {
    DemParams {
        sim: SimParams {
            length_m,
            gravity_m_s2: [0.0, 0.0],
            floor: Floor::None,
            ..SimParams::default()
        },
        ..DemParams::default()
    }
}

fn overlap(sim: &Simulation, a: u32, b: u32) -> f64 {
    let (ga, gb) = (sim.grain(a).unwrap(), sim.grain(b).unwrap());
    let l = sim.params().sim.length_m;
    let mut dx = gb.x_m - ga.x_m;
    if dx > 0.5 * l {
        dx -= l;
    } else if dx < -0.5 * l {
        dx += l;
    }
    ga.radius_m + gb.radius_m - dx.hypot(gb.y_m - ga.y_m)
}

/// Head-on collision; returns (measured e, measured contact time, expected t_c).
fn head_on(e: f64, mass_ratio: f64) -> (f64, f64, f64) {
    head_on_at(e, mass_ratio, 50.0, 0.0)
}

/// Head-on collision at `dt = t_c / steps_per_collision` (`t_c` of the
/// lightest pair), the second grain `extra_gap_m` further away.
fn head_on_at(
    e: f64,
    mass_ratio: f64,
    steps_per_collision: f64,
    extra_gap_m: f64,
) -> (f64, f64, f64) {
    let mut p = no_gravity(1.0);
    p.contact.restitution = e;
    p.sim.time_step = TimeStep::StepsPerCollision(steps_per_collision);
    let r = 4.0e-3;
    let m = p.grain.mass_of_diameter(2.0 * r);
    let grains = [
        GrainInit {
            x_m: 0.5 - r - 1e-4,
            y_m: 0.5,
            radius_m: r,
            vx_m_s: 0.5,
            ..GrainInit::default()
        },
        GrainInit {
            x_m: 0.5 + r + 1e-4 + extra_gap_m,
            y_m: 0.5,
            radius_m: r,
            vx_m_s: -0.3,
            mass_kg: Some(mass_ratio * m),
            ..GrainInit::default()
        },
    ];
    let mut sim = Simulation::new(&grains, &p).unwrap();
    let m_eff = m * mass_ratio * m / (m + mass_ratio * m);
    let t_c = p.contact.collision_time_s(m_eff);
    let v_rel0 = 0.5 - (-0.3);
    let (mut t_in, mut t_out) = (None, None);
    let mut prev = (sim.time_s(), overlap(&sim, 0, 1));
    for _ in 0..100_000 {
        sim.step().unwrap();
        let now = (sim.time_s(), overlap(&sim, 0, 1));
        // Linear interpolation of the zero crossings of the overlap.
        let cross = prev.0 + (now.0 - prev.0) * (0.0 - prev.1) / (now.1 - prev.1);
        if prev.1 <= 0.0 && now.1 > 0.0 && t_in.is_none() {
            t_in = Some(cross);
        }
        if prev.1 > 0.0 && now.1 <= 0.0 && t_in.is_some() {
            t_out = Some(cross);
            break;
        }
        prev = now;
    }
    // The step just after the contact still takes part of the dashpot
    // (the window around the contact's end), and a step's force reaches
    // the reported velocity only half by the end of that step: measured
    // once the pair is out of reach, two steps later. (Measured right at
    // the crossing, e = 0.1 read up to 1.2 % high or low, depending on
    // where between steps the contact ended.)
    sim.run_steps(2).unwrap();
    let (a, b) = (sim.grain(0).unwrap(), sim.grain(1).unwrap());
    let e_meas = (b.vx_m_s - a.vx_m_s) / v_rel0;
    (e_meas, t_out.unwrap() - t_in.unwrap(), t_c)
}

#[test]
fn binary_collision_restitution_and_duration() {
    for e in [0.1, 0.5, 0.9] {
        for ratio in [1.0, 5.0] {
            let (e_meas, dur, t_c) = head_on(e, ratio);
            let e_err = (e_meas - e).abs() / e;
            let t_err = (dur - t_c).abs() / t_c;
            println!(
                "e={e} ratio={ratio}: e_meas={e_meas:.5} ({e_err:.2e}), t={dur:.4e} vs {t_c:.4e} ({t_err:.2e})"
            );
            assert!(
                e_err < 0.01,
                "e = {e}, mass ratio {ratio}: measured {e_meas}"
            );
            assert!(
                t_err < 0.01,
                "e = {e}, mass ratio {ratio}: duration {dur} vs {t_c}"
            );
        }
    }
}

/// In a bed every pair has its own reduced mass, so `t_c / dt` is not a
/// whole number and contacts start anywhere between two steps. The
/// dashpot's force jumps at a contact's start and end, and without the
/// contact-window weighting of the force pass this cost up to 2.5 % in `e`
/// at `t_c / 50` (it cancels at whole numbers, where the test above runs).
#[test]
fn restitution_is_within_tolerance_whatever_the_step_and_the_start_phase() {
    // The 1 % for every e. Without the dashpot's weighting at a
    // contact's start and end: up to 2.5 %.
    let tolerance = |_e: f64| 0.01;
    let mut worst: f64 = 0.0;
    for e in [0.1, 0.5, 0.9] {
        let mut worst_e: f64 = 0.0;
        for ratio in [1.0, 5.0] {
            for steps in [50.25, 50.5, 50.75] {
                for phase in [0.0, 0.25, 0.5, 0.75] {
                    // Closing at 0.8 m/s, `0.8 phase dt` of extra gap starts the
                    // contact about `phase` of a step later (dt of the
                    // equal-mass pair).
                    let dt = no_gravity(1.0)
                        .contact
                        .collision_time_s(0.5 * no_gravity(1.0).grain.mass_of_diameter(8.0e-3))
                        / steps;
                    let (e_meas, _, _) = head_on_at(e, ratio, steps, 0.8 * phase * dt);
                    let err = (e_meas - e).abs() / e;
                    worst = worst.max(err);
                    worst_e = worst_e.max(err);
                    assert!(
                        err < tolerance(e),
                        "e = {e}, mass ratio {ratio}, t_c/dt = {steps}, phase {phase}: measured {e_meas}"
                    );
                }
            }
        }
        println!("e = {e}: worst relative restitution error {worst_e:.2e}");
    }
    println!("worst relative restitution error {worst:.2e}");
}

/// A dense gas, elastic and frictionless, between a floor and a ceiling.
fn gas(n_side: usize, seed: u64) -> (Vec<GrainInit>, DemParams) {
    let d = 8.0e-3;
    let pitch = 1.15 * d * 1.2;
    let l = n_side as f64 * pitch;
    let mut p = no_gravity(l);
    p.contact.restitution = 1.0;
    p.contact.friction = 0.0;
    p.sim.floor = Floor::Flat { y_m: 0.0 };
    p.sim.ceiling_y_m = Some(l);
    let mut rng = rng::Rng::new(seed);
    let mut g = Vec::new();
    for i in 0..n_side {
        for j in 0..n_side {
            g.push(GrainInit {
                x_m: (i as f64 + 0.5) * pitch,
                y_m: (j as f64 + 0.5) * pitch,
                radius_m: 0.5 * d * rng.range(0.8, 1.2),
                vx_m_s: 0.3 * rng.normal(),
                vy_m_s: 0.3 * rng.normal(),
                omega_rad_s: 10.0 * rng.normal(),
                ..GrainInit::default()
            });
        }
    }
    (g, p)
}

#[test]
fn elastic_gas_conserves_energy() {
    // 8 x 8 = 64 disks at packing fraction ~0.45, 1e5 steps of t_c/100.
    // (At t_c/50 the error is ~2e-4: each contact's onset is a
    // kink in the force, which leaves an O(dt^2) energy error per collision
    // that random-walks; see the dem_timestep example for the whole curve.)
    // Release builds (`cargo test --release`) run a bigger gas, 14 x 14.
    let side = if cfg!(debug_assertions) { 8 } else { 14 };
    let (g, mut p) = gas(side, 3);
    p.sim.time_step = TimeStep::StepsPerCollision(100.0);
    let mut sim = Simulation::new(&g, &p).unwrap();
    let e0 = sim.total_energy_j();
    let mut worst = 0.0_f64;
    for _ in 0..100 {
        sim.run_steps(1000).unwrap();
        let e = sim.total_energy_j();
        worst = worst.max((e - e0).abs() / e0);
    }
    println!("max relative energy error over 1e5 steps: {worst:.3e}");
    assert_eq!(sim.steps(), 100_000);
    assert!(worst < 1e-4, "relative energy drift {worst}");
}

fn on_tilted_floor(angle: f64, lock_rotation: bool, t_end: f64) -> (f64, f64, f64, f64) {
    let g = 9.81;
    let mut p = DemParams::default();
    p.sim.length_m = 10.0;
    p.sim.gravity_m_s2 = [g * angle.sin(), -g * angle.cos()];
    let r = 4.0e-3;
    let m = p.grain.mass_of_diameter(2.0 * r);
    let y = r - m * g * angle.cos() / p.contact.k_n_n_m;
    let grains = [GrainInit {
        x_m: 1.0,
        y_m: y,
        radius_m: r,
        ..GrainInit::default()
    }];
    let mut sim = Simulation::new(&grains, &p).unwrap();
    sim.set_rotation_locked(0, lock_rotation).unwrap();
    let n1 = (0.2 * t_end / sim.dt_s()).round() as u64;
    sim.run_steps(n1).unwrap();
    let a = sim.grain(0).unwrap();
    let t1 = sim.time_s();
    sim.run_steps(((t_end - t1) / sim.dt_s()).round() as u64)
        .unwrap();
    let b = sim.grain(0).unwrap();
    let acc = (b.vx_m_s - a.vx_m_s) / (sim.time_s() - t1);
    let mut disp = b.x_m - 1.0;
    if disp < -5.0 {
        disp += 10.0;
    }
    (acc, disp, b.vx_m_s + b.omega_rad_s * r, b.vy_m_s)
}

#[test]
fn tilted_floor_stick_slide_roll() {
    let mu: f64 = 0.3;
    let g = 9.81;
    // Rotation locked (a block): sticks below tan = mu ...
    let th = (0.5 * mu).atan();
    let (_, disp, _, _) = on_tilted_floor(th, true, 0.1);
    println!("locked, tan = mu/2: displacement {disp:.3e} m");
    assert!(disp.abs() < 1e-6, "stuck grain moved {disp} m");
    // ... and slides with g (sin - mu cos) above.
    let th = (2.0 * mu).atan();
    let (acc, _, _, vy) = on_tilted_floor(th, true, 0.05);
    let want = g * (th.sin() - mu * th.cos());
    println!("locked, tan = 2 mu: a = {acc:.5} vs {want:.5}");
    assert!((acc - want).abs() / want < 0.01);
    assert!(vy.abs() < 1e-3);
    // A free disk rolls without slipping while tan < 3 mu: a = 2/3 g sin.
    let (acc, _, slip, _) = on_tilted_floor(th, false, 0.05);
    let want = 2.0 / 3.0 * g * th.sin();
    println!("free, tan = 2 mu: a = {acc:.5} vs {want:.5} (rolling), slip {slip:.2e}");
    assert!((acc - want).abs() / want < 0.01);
    assert!(slip.abs() < 1e-4);
    // ... and slips above 3 mu with g (sin - mu cos).
    let th = (4.0 * mu).atan();
    let (acc, _, slip, _) = on_tilted_floor(th, false, 0.05);
    let want = g * (th.sin() - mu * th.cos());
    println!("free, tan = 4 mu: a = {acc:.5} vs {want:.5} (sliding), slip {slip:.3}");
    assert!((acc - want).abs() / want < 0.01);
    assert!(slip > 0.01);
}

#[test]
fn settled_bed_vertical_stress_equals_weight_above() {
    let mut p = DemParams::default();
    p.sim.length_m = 20.0 * p.grain.diameter_m;
    let bed = BedParams {
        thickness_diameters: 5.0,
        placement: Placement::Lattice,
        settle_damping_1_s: 40.0,
        ..BedParams::default()
    };
    let (sim, rep) = make_bed(&bed, &p).unwrap();
    println!("{rep:?}");
    let w = sim.weight_above(f64::NEG_INFINITY);
    let floor = sim.floor_normal_force();
    println!("floor {floor:.6e} N, weight {w:.6e} N");
    assert!((floor - w).abs() / w < 0.02);
    let h = rep.mean_height_m;
    for frac in [0.25, 0.5, 0.75] {
        let y = frac * h;
        let f = sim.vertical_force_across(y);
        let wa = sim.weight_above(y);
        println!(
            "y = {y:.4}: stress {:.4} N/m, weight above {:.4} N/m",
            f / p.sim.length_m,
            wa / p.sim.length_m
        );
        assert!((f - wa).abs() / wa < 0.02, "at y = {y}: {f} vs {wa}");
    }
}

#[test]
fn fixed_bed_and_dropped_grain_stay_in_box() {
    let mut p = DemParams::default();
    let d = p.grain.diameter_m;
    p.sim.length_m = 20.0 * d;
    p.sim.floor = Floor::None;
    let mut g: Vec<GrainInit> = (0..20)
        .map(|i| GrainInit {
            x_m: (i as f64 + 0.5) * d,
            y_m: 0.5 * d,
            radius_m: 0.5 * d,
            fixed: true,
            ..GrainInit::default()
        })
        .collect();
    for k in 0..3 {
        g.push(GrainInit {
            x_m: (3.3 + 6.1 * k as f64) * d,
            y_m: 4.0 * d + k as f64 * d,
            radius_m: 0.45 * d,
            vx_m_s: 0.2,
            ..GrainInit::default()
        });
    }
    let mut sim = Simulation::new(&g, &p).unwrap();
    let schedule = OutputSchedule {
        snapshot_interval_s: Some(0.05),
        ..OutputSchedule::default()
    };
    let mut rec = Recorder::default();
    sim.run(0.3, &schedule, &mut rec).unwrap();
    assert_eq!(rec.snapshots.len(), 7, "snapshots at 0, 0.05, ..., 0.3 s");
    for (_, snap) in &rec.snapshots {
        assert_eq!(snap.len(), 23);
        for gr in snap {
            assert!((0.0..p.sim.length_m).contains(&gr.x_m));
            if gr.fixed {
                assert_eq!((gr.vx_m_s, gr.vy_m_s, gr.omega_rad_s), (0.0, 0.0, 0.0));
            } else {
                assert!(
                    gr.y_m > d,
                    "free grain {} fell into the fixed bed: y = {}",
                    gr.id,
                    gr.y_m
                );
                assert!(gr.y_m < 6.5 * d);
            }
        }
    }
    let last = &rec.snapshots.last().unwrap().1;
    let fixed_now: Vec<_> = last.iter().filter(|g| g.fixed).collect();
    for gr in fixed_now {
        let id = gr.id as usize;
        assert_eq!((gr.x_m, gr.y_m), (g[id].x_m, g[id].y_m));
    }
}

/// An oblique frictional collision centred at `xc`; returns the final
/// grains with x made relative to `xc`.
fn oblique_collision(xc: f64) -> Vec<GrainRecord> {
    let mut p = no_gravity(0.2);
    p.contact.friction = 0.3;
    let r = 4.0e-3;
    let g = [
        GrainInit {
            x_m: xc - r - 2e-4,
            y_m: 0.05,
            radius_m: r,
            vx_m_s: 0.4,
            omega_rad_s: 30.0,
            ..GrainInit::default()
        },
        GrainInit {
            x_m: xc + 0.9 * r + 2e-4,
            y_m: 0.05 + 0.4 * r,
            radius_m: 0.9 * r,
            vx_m_s: -0.4,
            vy_m_s: -0.1,
            ..GrainInit::default()
        },
    ];
    let mut sim = Simulation::new(&g, &p).unwrap();
    sim.run_steps(2000).unwrap();
    let l = p.sim.length_m;
    (0..2)
        .map(|id| {
            let mut gr = sim.grain(id).unwrap();
            let mut x = gr.x_m - xc;
            if x > 0.5 * l {
                x -= l;
            } else if x < -0.5 * l {
                x += l;
            }
            gr.x_m = x;
            gr
        })
        .collect()
}

#[test]
fn periodic_wrap_is_seamless() {
    let inside = oblique_collision(0.1);
    let across = oblique_collision(0.0);
    for (a, b) in inside.iter().zip(&across) {
        println!("{a:?}\n{b:?}");
        for (u, v, scale) in [
            (a.x_m, b.x_m, 1e-3),
            (a.y_m, b.y_m, 1e-3),
            (a.vx_m_s, b.vx_m_s, 1.0),
            (a.vy_m_s, b.vy_m_s, 1.0),
            (a.omega_rad_s, b.omega_rad_s, 100.0),
        ] {
            assert!((u - v).abs() <= 1e-9 * scale, "{u} vs {v}");
        }
    }
    // The collision did happen.
    assert!(inside[0].vx_m_s < 0.3);
}
