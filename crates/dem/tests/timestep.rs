//! The time step chosen by accuracy (`timestep`): the step the engine
//! picks for a restitution tolerance meets it when the collisions are
//! simulated, for every pair type of the washboard scenes; tighter
//! tolerances give smaller steps; the cap and the overrides hold.
#![allow(clippy::unwrap_used)]

use washboard_dem::*;

const R: f64 = 4.0e-3;

/// The partner of a grain in a head-on collision.
#[derive(Clone, Copy, Debug)]
enum Partner {
    /// A free disk this many times as heavy (1: two grains; 31.25: the
    /// paper's disk wheel).
    Free(f64),
    /// A fixed disk (a rough floor's grain; a grain frozen by the active
    /// zone is immovable in the same way).
    Fixed,
    /// The flat floor.
    Floor,
    /// A face of the square wheel (side 12.5 d, 31.25 grain masses, free).
    Square,
}

const PARTNERS: [Partner; 6] = [
    Partner::Free(1.0),
    Partner::Free(5.0),
    Partner::Free(31.25),
    Partner::Fixed,
    Partner::Floor,
    Partner::Square,
];

fn base(e: f64) -> DemParams {
    let mut p = DemParams::default();
    p.contact.restitution = e;
    p.sim.length_m = 1.0;
    p.sim.gravity_m_s2 = [0.0, 0.0];
    p.sim.floor = Floor::None;
    p
}

/// Reduced mass of the grain's pair with `partner`.
fn pair_mass(partner: Partner) -> f64 {
    let m = DemParams::default().grain.mass_of_diameter(2.0 * R);
    match partner {
        Partner::Free(q) => m * q / (1.0 + q),
        Partner::Square => m * 31.25 / 32.25,
        Partner::Fixed | Partner::Floor => m,
    }
}

/// The measured restitution of a grain at 0.5 m/s hitting `partner`
/// (coming at 0.3 m/s when free) with the time step `step`, the contact
/// starting `phase` of a step after a whole step. Also the simulation's
/// `dt / t_c` of its lightest pair.
fn collide(partner: Partner, e: f64, step: TimeStep, phase: f64) -> (f64, f64) {
    let mut p = base(e);
    p.sim.time_step = step;
    let m = p.grain.mass_of_diameter(2.0 * R);
    // A lone grain on the floor has almost no kinetic energy at its
    // deepest, and the blow-up watch's floor (`m g d`, with g taken as
    // 1 m/s^2 without gravity) is 6 % of its energy: the rebound reads as
    // a tenfold spike when a check falls there. The grain's energy is the
    // scale instead.
    p.sim.blowup.ke_floor_per_grain_j = Some(0.5 * m * 0.25);
    let partner_v = match partner {
        Partner::Free(_) | Partner::Square => -0.3,
        Partner::Fixed | Partner::Floor => 0.0,
    };
    let closing = 0.5 - partner_v;
    // The step this scene will get, to place the start phase.
    let probe = scene(partner, &mut p, m, partner_v, 0.0);
    let dt = Simulation::new(&probe, &p).unwrap().dt_s();
    let g = scene(partner, &mut p, m, partner_v, closing * phase * dt);
    let mut sim = Simulation::new(&g, &p).unwrap();
    let steps = ((4e-4 + 4e-4 / closing) / sim.dt_s()).ceil() as u64 + 2;
    sim.run_steps(steps).unwrap();
    let a = sim.grain(0).unwrap();
    let measured = match partner {
        Partner::Floor => a.vy_m_s / 0.5,
        _ => (sim.grain(1).unwrap().vx_m_s - a.vx_m_s) / closing,
    };
    (measured, sim.dt_over_tc())
}

/// The grain (id 0) and its partner, `extra` further apart than 0.1 mm.
fn scene(
    partner: Partner,
    p: &mut DemParams,
    m: f64,
    partner_v: f64,
    extra: f64,
) -> Vec<GrainInit> {
    let gap = 1e-4 + extra;
    let grain = GrainInit {
        x_m: 0.3 - R - 1e-4,
        y_m: 0.5,
        radius_m: R,
        vx_m_s: 0.5,
        ..GrainInit::default()
    };
    match partner {
        Partner::Floor => {
            p.sim.floor = Floor::Flat { y_m: 0.0 };
            vec![GrainInit {
                x_m: 0.5,
                y_m: R + gap,
                radius_m: R,
                vy_m_s: -0.5,
                ..GrainInit::default()
            }]
        }
        Partner::Square => {
            let side = 25.0 * R;
            let mut g = vec![
                grain,
                GrainInit {
                    vx_m_s: partner_v,
                    ..GrainInit::square(0.3 + 0.5 * side + gap - 1e-4, 0.5, side, 31.25 * m)
                },
            ];
            // Far fixed spectators: the median radius is a grain's, so the
            // square is a big body.
            g.extend((0..4).map(|k| GrainInit {
                x_m: 0.7 + 0.05 * k as f64,
                y_m: 0.2,
                radius_m: R,
                fixed: true,
                ..GrainInit::default()
            }));
            g
        }
        Partner::Free(_) | Partner::Fixed => vec![
            grain,
            GrainInit {
                x_m: 0.3 + R + gap,
                y_m: 0.5,
                radius_m: R,
                vx_m_s: partner_v,
                mass_kg: match partner {
                    Partner::Free(q) => Some(q * m),
                    _ => None,
                },
                fixed: matches!(partner, Partner::Fixed),
                ..GrainInit::default()
            },
        ],
    }
}

/// At the step the tolerance picks for the pair itself (its own `t_c`),
/// every pair type rebounds within the tolerance, whatever the start
/// phase and the fractional part of `t_c / dt`. The engine takes `t_c`
/// of the lightest pair, so in a scene every other pair runs at a smaller
/// `dt / t_c` than this.
#[test]
fn the_step_chosen_for_a_tolerance_meets_it_for_every_pair_type() {
    let p = DemParams::default();
    for e in [0.1, 0.5, 0.9] {
        for tol in [DEFAULT_RESTITUTION_TOLERANCE, 0.002] {
            let r = dt_over_tc_for_tolerance(tol, e).unwrap();
            let mut worst: f64 = 0.0;
            for partner in PARTNERS {
                let t_c = base(e).contact.collision_time_s(pair_mass(partner));
                for shorter in [1.0, 0.99, 0.97] {
                    for phase in [0.0, 0.2, 0.45, 0.7, 0.9] {
                        let step = TimeStep::Fixed(shorter * r * t_c);
                        let (measured, _) = collide(partner, e, step, phase);
                        let err = (measured - e).abs() / e;
                        worst = worst.max(err);
                        assert!(
                            err <= tol,
                            "e = {e}, tolerance {tol}, {partner:?}, dt = {shorter} x t_c / {:.2}, phase {phase}: e measured {measured} (relative error {err:.3e})",
                            1.0 / r
                        );
                    }
                }
            }
            println!(
                "e = {e}, tolerance {tol}: dt = t_c / {:.1}, worst relative error {worst:.3e}",
                1.0 / r
            );
        }
    }
    // The default is the paper's e with 0.5 %.
    assert_eq!(
        p.sim.time_step,
        TimeStep::RestitutionTolerance(DEFAULT_RESTITUTION_TOLERANCE)
    );
}

/// With the default parameters the engine picks the tolerance's step
/// itself, reports it, and two equal grains rebound within it.
#[test]
fn the_engine_reports_the_step_it_chose_and_its_predicted_error() {
    for phase in [0.0, 0.3, 0.6] {
        let (measured, ratio) = collide(Partner::Free(1.0), 0.5, TimeStep::default(), phase);
        let r = dt_over_tc_for_tolerance(DEFAULT_RESTITUTION_TOLERANCE, 0.5).unwrap();
        assert!((ratio - r).abs() < 1e-12, "{ratio} vs {r}");
        assert!(
            (measured - 0.5).abs() <= DEFAULT_RESTITUTION_TOLERANCE * 0.5,
            "phase {phase}: e = {measured}"
        );
    }
    let g = scene(
        Partner::Free(1.0),
        &mut base(0.5),
        DemParams::default().grain.mass_of_diameter(2.0 * R),
        -0.3,
        0.0,
    );
    let sim = Simulation::new(&g, &base(0.5)).unwrap();
    let rep = sim.time_step();
    assert_eq!(rep.dt_s, sim.dt_s());
    assert_eq!(rep.t_c_s, sim.collision_time_s());
    assert!((rep.dt_over_tc * rep.t_c_s - rep.dt_s).abs() < 1e-18);
    let predicted = sim.predicted_restitution_error().unwrap();
    assert!((predicted - DEFAULT_RESTITUTION_TOLERANCE).abs() < 1e-12);
    let debug = format!("{sim:?}");
    assert!(
        debug.contains("dt_over_tc") && debug.contains("predicted_restitution_error"),
        "{debug}"
    );
    assert!(rep.to_string().contains("t_c / 31.9"), "{rep}");
}

fn two_grains() -> Vec<GrainInit> {
    scene(
        Partner::Free(1.0),
        &mut base(0.5),
        DemParams::default().grain.mass_of_diameter(2.0 * R),
        -0.3,
        0.0,
    )
}

#[test]
fn a_tighter_tolerance_gives_a_smaller_step() {
    let dt = |tol: f64| {
        let mut p = base(0.5);
        p.sim.time_step = TimeStep::RestitutionTolerance(tol);
        Simulation::new(&two_grains(), &p).unwrap().dt_s()
    };
    let (loose, default, tight) = (dt(0.02), dt(0.005), dt(0.001));
    assert!(
        tight < default && default < loose,
        "{tight} {default} {loose}"
    );
    // Second order: a quarter of the tolerance is half the step.
    assert!((dt(0.005 / 4.0) / default - 0.5).abs() < 1e-12);
    // A lower restitution needs a smaller step for the same tolerance.
    let mut p = base(0.1);
    p.sim.time_step = TimeStep::default();
    let low_e = Simulation::new(&two_grains(), &p).unwrap();
    assert!(low_e.dt_over_tc() < 0.6 * dt_over_tc_for_tolerance(0.005, 0.5).unwrap());
}

#[test]
fn a_loose_tolerance_is_capped_below_the_stability_limit() {
    let mut p = base(0.5);
    for tol in [0.05, 0.5, 10.0] {
        p.sim.time_step = TimeStep::RestitutionTolerance(tol);
        let sim = Simulation::new(&two_grains(), &p).unwrap();
        assert!(sim.dt_over_tc() <= ERROR_LAW_MAX_DT_OVER_TC + 1e-15);
        assert!(sim.dt_over_tc() <= MAX_STABLE_DT_OVER_TC);
        assert!(sim.predicted_restitution_error().unwrap() <= tol);
    }
    p.sim.time_step = TimeStep::RestitutionTolerance(10.0);
    let sim = Simulation::new(&two_grains(), &p).unwrap();
    assert_eq!(sim.dt_over_tc(), ERROR_LAW_MAX_DT_OVER_TC);
    // Refused without a measured law, and for a meaningless tolerance.
    p.contact.restitution = 0.02;
    assert!(matches!(
        Simulation::new(&two_grains(), &p),
        Err(DemError::InvalidParameter {
            name: "restitution",
            ..
        })
    ));
    p.contact.restitution = 0.5;
    p.sim.time_step = TimeStep::RestitutionTolerance(0.0);
    assert!(matches!(
        Simulation::new(&two_grains(), &p),
        Err(DemError::InvalidParameter {
            name: "restitution_tolerance",
            ..
        })
    ));
}

#[test]
fn steps_per_collision_and_a_fixed_step_still_override_the_tolerance() {
    let mut p = base(0.5);
    p.sim.time_step = TimeStep::StepsPerCollision(50.0);
    let sim = Simulation::new(&two_grains(), &p).unwrap();
    assert_eq!(sim.dt_s(), sim.collision_time_s() / 50.0);
    let predicted = sim.predicted_restitution_error().unwrap();
    assert!((predicted - 5.1 / 2500.0).abs() < 1e-15, "{predicted}");
    p.sim.time_step = TimeStep::Fixed(1.0e-6);
    let sim = Simulation::new(&two_grains(), &p).unwrap();
    assert_eq!(sim.dt_s(), 1.0e-6);
    // Beyond the law's range: no prediction, but allowed below the
    // stability limit; refused above it unless forced.
    p.sim.time_step = TimeStep::StepsPerCollision(5.0);
    let sim = Simulation::new(&two_grains(), &p).unwrap();
    assert_eq!(sim.predicted_restitution_error(), None);
    p.sim.time_step = TimeStep::StepsPerCollision(3.0);
    assert!(matches!(
        Simulation::new(&two_grains(), &p),
        Err(DemError::TimeStepTooLarge { .. })
    ));
}

#[test]
fn a_checkpoint_continues_with_its_own_step() {
    let mut p = base(0.5);
    p.sim.time_step = TimeStep::StepsPerCollision(50.0);
    let mut a = Simulation::new(&two_grains(), &p).unwrap();
    a.run_steps(30).unwrap();
    // Resumed with the default (tolerance) choice: still t_c / 50.
    let b = Simulation::from_state(&a.state(), &base(0.5)).unwrap();
    assert_eq!(b.dt_s(), a.dt_s());
    assert_eq!(b.time_step().choice, TimeStep::Fixed(a.dt_s()));
    let c = Simulation::from_state(&a.state(), &p).unwrap();
    assert_eq!(c.time_step().choice, TimeStep::StepsPerCollision(50.0));
}
