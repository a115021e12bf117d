//! Engine behaviour: determinism, checkpoints, blow-up handling, big bodies,
//! bed making and output.
#![allow(clippy::unwrap_used)]

use washboard_dem::*;

/// A small loose bed (lattice, not settled) that is falling and colliding.
fn small_scene(threads: usize, parallel_threshold: usize) -> Simulation {
    let mut p = DemParams::default();
    p.sim.length_m = 16.0 * p.grain.diameter_m;
    p.sim.threads = threads;
    p.sim.parallel_threshold = parallel_threshold;
    let bed = BedParams {
        thickness_diameters: 4.0,
        placement: Placement::Lattice,
        seed: 11,
        ..BedParams::default()
    };
    let mut g = place_grains(&bed, &p).unwrap();
    let mut rng = rng::Rng::new(5);
    for gi in &mut g {
        gi.vx_m_s = 0.2 * rng.normal();
        gi.vy_m_s = 0.2 * rng.normal();
    }
    Simulation::new(&g, &p).unwrap()
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let mut a = small_scene(1, usize::MAX);
    let mut b = small_scene(2, 0);
    a.run_steps(1500).unwrap();
    b.run_steps(1500).unwrap();
    assert!(a.neighbour_builds() > 1);
    assert_eq!(a.state(), b.state());
}

#[test]
fn checkpoint_resume_is_bit_identical() {
    // The loose bed touches now and then: checkpoint at the first
    // hundredth step after 2,000 with a contact in the tangential history,
    // whatever the time step makes of the collisions' timing.
    let mut first = small_scene(0, usize::MAX);
    first.run_steps(2000).unwrap();
    while first.state().contact_xi_m.is_empty() && first.steps() < 5000 {
        first.run_steps(100).unwrap();
    }
    let mut straight = small_scene(0, usize::MAX);
    straight.run_steps(first.steps() + 700).unwrap();

    let dir = std::env::temp_dir().join(format!("wbdem-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ck");
    first.state().write_checkpoint(&path).unwrap();
    let st = State::read_checkpoint(&path).unwrap();
    assert_eq!(st, first.state());
    assert!(!st.contact_xi_m.is_empty(), "history is saved");
    let mut resumed = Simulation::from_state(&st, first.params()).unwrap();
    resumed.run_steps(700).unwrap();
    assert_eq!(resumed.state(), straight.state());
    std::fs::remove_dir_all(&dir).unwrap();

    // A damaged file is a typed error, not a panic.
    let mut bytes = Vec::new();
    st.encode(&mut bytes);
    for cut in [0, 7, 8, 100, bytes.len() - 1] {
        assert!(State::decode(&bytes[..cut]).is_err());
    }
}

/// A wheel (12.5 d, imposed 1 m/s) ploughing a settled bed 30 d long and
/// 3 d thick: dense, sheared flow that takes grains out of cell order
/// within a few hundred steps. Re-sorted every `resort` steps.
fn ploughed_scene(threads: usize, parallel_threshold: usize, resort: u64) -> Simulation {
    ploughed_scene_with(threads, parallel_threshold, resort, None)
}

/// [`ploughed_scene`] with the skin and the contact skin set (`None`: the
/// defaults).
fn ploughed_scene_with(
    threads: usize,
    parallel_threshold: usize,
    resort: u64,
    skins_m: Option<(f64, f64)>,
) -> Simulation {
    let mut p = DemParams::default();
    if let Some((skin, contact)) = skins_m {
        p.sim.skin_m = Some(skin);
        p.sim.contact_skin_m = Some(contact);
    }
    let d = p.grain.diameter_m;
    p.sim.length_m = 30.0 * d;
    p.sim.threads = threads;
    p.sim.parallel_threshold = parallel_threshold;
    let bed = BedParams {
        thickness_diameters: 3.0,
        placement: Placement::Lattice,
        settle_damping_1_s: 40.0,
        ..BedParams::default()
    };
    let (settled, _) = make_bed(&bed, &p).unwrap();
    let mut g = settled.to_grain_inits();
    let (r, xw) = (12.5 * d / 2.0, 10.0 * d);
    // Pressed 0.05 d into the grains under it.
    let yw = g
        .iter()
        .filter(|q| (q.x_m - xw).abs() < q.radius_m + r)
        .map(|q| q.y_m + ((q.radius_m + r).powi(2) - (q.x_m - xw).powi(2)).sqrt())
        .fold(0.0, f64::max)
        - 0.05 * d;
    let wheel = g.len() as u32;
    g.push(GrainInit {
        x_m: xw,
        y_m: yw,
        radius_m: r,
        mass_kg: Some(0.2 * p.grain.mass_of_diameter(2.0 * r)),
        ..GrainInit::default()
    });
    p.sim.resort_interval_steps = resort;
    let mut sim = Simulation::new(&g, &p).unwrap();
    sim.set_imposed_vx(wheel, Some(1.0)).unwrap();
    sim
}

#[test]
fn resorting_is_thread_independent_and_resumes_bit_identically() {
    // Re-sorts every 50 steps, one of them at the resume step 1,000.
    let mut straight = ploughed_scene(1, usize::MAX, 50);
    straight.run_steps(1600).unwrap();
    assert!(
        straight.resorts() >= 3,
        "the plough takes grains out of order"
    );
    let mut two = ploughed_scene(2, 0, 50);
    two.run_steps(1600).unwrap();
    assert_eq!(two.state(), straight.state());

    let mut first = ploughed_scene(1, usize::MAX, 50);
    first.run_steps(1000).unwrap();
    let dir = std::env::temp_dir().join(format!("wbdem-resort-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.ck");
    first.state().write_checkpoint(&path).unwrap();
    let st = State::read_checkpoint(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let mut resumed = Simulation::from_state(&st, first.params()).unwrap();
    resumed.run_steps(600).unwrap();
    assert!(resumed.resorts() > 0, "re-sorted after the resume");
    assert_eq!(resumed.state(), straight.state());
}

#[test]
fn the_contact_list_changes_the_cost_not_the_forces() {
    // One level (the contact skin is the whole skin) against two levels
    // (a fifth of it, the default share), on the plough (fast bodies,
    // contacts opening and closing, re-sorts): the same state bit for bit.
    // The skin itself is the same in all three: it also sizes the re-sort's
    // cells, so another skin gives another storage order and other
    // rounding.
    let d = GrainParams::default().diameter_m;
    let skin = 0.25 * d;
    let mut one = ploughed_scene_with(1, usize::MAX, 50, Some((skin, skin)));
    let mut two = ploughed_scene_with(1, usize::MAX, 50, Some((skin, 0.2 * skin)));
    let mut two_threads = ploughed_scene_with(2, 0, 50, Some((skin, 0.2 * skin)));
    for sim in [&mut one, &mut two, &mut two_threads] {
        sim.run_steps(1200).unwrap();
    }
    assert_eq!(one.contact_list_refreshes(), one.neighbour_builds());
    assert_eq!(one.listed_pairs(), one.neighbour_pairs());
    assert!(one.listed_pairs() > 0);
    // The default refreshes the contact list between cell searches, and it
    // holds fewer pairs than the neighbour list.
    assert!(two.contact_list_refreshes() > two.neighbour_builds());
    assert!(
        (two.listed_pairs() as f64) < 0.95 * two.neighbour_pairs() as f64,
        "{} contact pairs of {} neighbours",
        two.listed_pairs(),
        two.neighbour_pairs()
    );
    assert_eq!(two.state(), one.state());
    assert_eq!(two_threads.state(), one.state());

    // A contact skin wider than the skin is refused, by name.
    let mut p = DemParams::default();
    p.sim.length_m = 30.0 * d;
    p.sim.contact_skin_m = Some(0.3 * d);
    let g = [GrainInit {
        x_m: 0.1,
        y_m: d,
        radius_m: 0.5 * d,
        ..GrainInit::default()
    }];
    let err = Simulation::new(&g, &p).unwrap_err().to_string();
    assert!(err.contains("contact_skin_m"), "{err}");
}

/// `st` with its small grains stored in reverse order (the big bodies stay
/// last, where the engine keeps them).
fn reversed(st: &State, big: usize) -> State {
    let n = st.len();
    let mut order: Vec<usize> = (0..n - big).rev().collect();
    order.extend(n - big..n);
    st.reordered(&order).unwrap()
}

#[test]
fn resort_from_a_scrambled_order_is_bitwise_the_sorted_run() {
    // One physical state stored in two orders: once both are re-sorted (at
    // step 500, a multiple of the interval) they hold the same order, the
    // same tangential history (carried over by id) and the same forces, so
    // they stay bitwise equal, wheel included.
    let mut a = ploughed_scene(1, usize::MAX, 0);
    a.run_steps(500).unwrap();
    let st = a.state();
    assert!(st.contact_xi_m.len() > 20, "springs are loaded");
    let mut p = a.params().clone();
    p.sim.resort_interval_steps = 500;
    let mut sorted = Simulation::from_state(&st, &p).unwrap();
    assert!(
        st.reordered(&vec![0; st.len()]).is_err(),
        "not a permutation"
    );
    assert!(st.reordered(&[0]).is_err(), "too short");
    let mut scrambled = Simulation::from_state(&reversed(&st, 1), &p).unwrap();
    assert_ne!(scrambled.state(), sorted.state(), "different storage order");
    // Snapshots (iter_by_id) do not show the storage order.
    let ids = |s: &Simulation| s.grains().iter_by_id().map(|g| g.id).collect::<Vec<_>>();
    assert_eq!(ids(&scrambled), (0..st.len() as u32).collect::<Vec<_>>());
    assert_eq!(
        scrambled.grains().iter_by_id().collect::<Vec<_>>(),
        sorted.grains().iter_by_id().collect::<Vec<_>>()
    );
    scrambled.run_steps(400).unwrap();
    sorted.run_steps(400).unwrap();
    assert_eq!(scrambled.resorts(), 1);
    assert_eq!(scrambled.state(), sorted.state());
}

/// Largest difference by id between two runs of the same bodies: position
/// (in grain diameters) and velocity (m/s).
fn largest_difference(a: &Simulation, b: &Simulation) -> (f64, f64) {
    let d = a.params().grain.diameter_m;
    let (mut dx, mut dv) = (0.0_f64, 0.0_f64);
    for id in 0..a.len() as u32 {
        let (g, h) = (a.grain(id).unwrap(), b.grain(id).unwrap());
        dx = dx.max((g.x_m - h.x_m).abs().max((g.y_m - h.y_m).abs()) / d);
        dv = dv.max((g.vx_m_s - h.vx_m_s).abs().max((g.vy_m_s - h.vy_m_s).abs()));
        dv = dv.max((g.omega_rad_s - h.omega_rad_s).abs() * d);
    }
    (dx, dv)
}

#[test]
fn resorting_changes_the_physics_only_by_rounding() {
    // Re-sorting changes the summation order of the forces, so runs with and
    // without it agree to rounding, not bitwise; compared by id. (A wrong
    // sign of the carried-over tangential history showed up here as 1e-2
    // m/s within ten steps of the first re-sort.)
    let mut with = ploughed_scene(1, usize::MAX, 20);
    let mut without = ploughed_scene(1, usize::MAX, 0);
    with.run_steps(600).unwrap();
    without.run_steps(600).unwrap();
    assert!(with.resorts() > 0);
    assert_eq!(without.resorts(), 0);
    assert_ne!(with.state().id, without.state().id, "the orders differ");
    let (dx, dv) = largest_difference(&with, &without);
    println!("largest difference: {dx:.2e} d in position, {dv:.2e} m/s in velocity");
    assert!(dx < 1e-9 && dv < 1e-9, "{dx:e} d, {dv:e} m/s");
}

#[test]
fn a_checkpoint_in_any_order_resumes_the_same_physics() {
    // A state whose bodies are stored in another order (and whose springs
    // are therefore listed with their members swapped) continues the same
    // motion, to rounding, without any re-sort.
    let mut a = ploughed_scene(1, usize::MAX, 0);
    a.run_steps(500).unwrap();
    let st = a.state();
    let mut b = Simulation::from_state(&reversed(&st, 1), a.params()).unwrap();
    a.run_steps(300).unwrap();
    b.run_steps(300).unwrap();
    let (dx, dv) = largest_difference(&a, &b);
    assert!(dx < 1e-9 && dv < 1e-9, "{dx:e} d, {dv:e} m/s");
}

#[test]
fn time_step_above_limit_is_refused_unless_forced() {
    let mut p = DemParams::default();
    p.sim.time_step = TimeStep::StepsPerCollision(2.0);
    let g = [GrainInit {
        x_m: 0.05,
        y_m: 0.01,
        radius_m: 4e-3,
        ..GrainInit::default()
    }];
    match Simulation::new(&g, &p) {
        Err(DemError::TimeStepTooLarge { ratio, limit, .. }) => {
            assert!((ratio - 0.5).abs() < 1e-12);
            assert_eq!(limit, MAX_STABLE_DT_OVER_TC);
        }
        other => panic!("expected TimeStepTooLarge, got {other:?}"),
    }
    p.sim.force_dt = true;
    assert!(Simulation::new(&g, &p).is_ok());
}

#[test]
fn blow_up_stops_with_named_grain_after_checkpoint_hook() {
    // Grains thrown hard together at dt = t_c: unstable.
    let mut p = DemParams::default();
    p.sim.length_m = 16.0 * p.grain.diameter_m;
    p.sim.time_step = TimeStep::StepsPerCollision(1.0);
    p.sim.force_dt = true;
    let bed = BedParams {
        thickness_diameters: 4.0,
        placement: Placement::Lattice,
        ..BedParams::default()
    };
    let mut g = place_grains(&bed, &p).unwrap();
    for gi in &mut g {
        gi.vy_m_s = -2.0;
    }
    let mut sim = Simulation::new(&g, &p).unwrap();
    let mut rec = Recorder::default();
    let err = sim
        .run(1.0, &OutputSchedule::default(), &mut rec)
        .unwrap_err();
    let DemError::BlowUp { step, grain_id, .. } = err else {
        panic!("expected a blow-up, got {err}");
    };
    println!("{err}");
    assert!((grain_id as usize) < g.len());
    assert!(step < 2000, "detected late: step {step}");
    let st = rec.blowup_state.unwrap();
    assert_eq!(st.step, step);
}

#[test]
fn wheel_with_imposed_velocity_rides_on_the_bed() {
    let mut p = DemParams::default();
    let d = p.grain.diameter_m;
    p.sim.length_m = 30.0 * d;
    let bed = BedParams {
        thickness_diameters: 3.0,
        placement: Placement::Lattice,
        settle_damping_1_s: 40.0,
        ..BedParams::default()
    };
    let (settled, _) = make_bed(&bed, &p).unwrap();
    let mut g = settled.to_grain_inits();
    let top = g.iter().map(|x| x.y_m + x.radius_m).fold(0.0, f64::max);
    let wheel_r = 12.5 * d / 2.0;
    let wheel_id = g.len() as u32;
    // Lowered onto the grains under it.
    let xw = 10.0 * d;
    let yw = g
        .iter()
        .filter(|q| (q.x_m - xw).abs() < q.radius_m + wheel_r)
        .map(|q| q.y_m + ((q.radius_m + wheel_r).powi(2) - (q.x_m - xw).powi(2)).sqrt())
        .fold(0.0, f64::max);
    g.push(GrainInit {
        x_m: xw,
        y_m: yw + 1e-6,
        radius_m: wheel_r,
        mass_kg: Some(0.2 * p.grain.mass_of_diameter(2.0 * wheel_r)),
        ..GrainInit::default()
    });
    let mut sim = Simulation::new(&g, &p).unwrap();
    assert_eq!(sim.big_bodies(), 1);
    sim.set_imposed_vx(wheel_id, Some(0.3)).unwrap();
    let mut touched = 0;
    for _ in 0..40 {
        sim.run_steps(500).unwrap();
        let c = sim.contacts();
        let k = c
            .iter()
            .filter(|c| c.id_i == wheel_id || c.id_j == wheel_id)
            .count();
        touched += (k > 0) as usize;
        let w = sim.grain(wheel_id).unwrap();
        let mut gap = f64::INFINITY;
        for q in sim.grains().iter() {
            if q.id == wheel_id {
                continue;
            }
            let mut dx = (q.x_m - w.x_m).abs();
            dx = dx.min(p.sim.length_m - dx);
            gap = gap.min(dx.hypot(q.y_m - w.y_m) - q.radius_m - w.radius_m);
        }
        // Never sinks into the grains (contacts with the big body are found).
        assert!(gap > -0.05 * d, "wheel overlaps a grain by {}", -gap);
        assert_eq!(w.vx_m_s, 0.3);
        assert!(
            w.y_m > wheel_r && w.y_m < top + wheel_r + d,
            "wheel at {}",
            w.y_m
        );
    }
    println!("wheel touched the bed in {touched} of 40 samples");
    assert!(
        touched >= 3,
        "the wheel touched the bed in {touched} of 40 samples"
    );
    assert_eq!(sim.len(), g.len());
    // The profile ignores the wheel.
    let prof = sim.surface_profile(1e-3);
    assert!(prof.height_m.iter().all(|&h| h < top + d));
}

#[test]
fn random_placement_is_deterministic_and_overlap_free() {
    let mut p = DemParams::default();
    p.sim.length_m = 30.0 * p.grain.diameter_m;
    let bed = BedParams {
        thickness_diameters: 10.0,
        base: Base::FixedGrains,
        seed: 42,
        ..BedParams::default()
    };
    let a = place_grains(&bed, &p).unwrap();
    let b = place_grains(&bed, &p).unwrap();
    assert_eq!(a, b);
    let c = place_grains(
        &BedParams {
            seed: 43,
            ..bed.clone()
        },
        &p,
    )
    .unwrap();
    assert_ne!(a, c);
    let free: Vec<_> = a.iter().filter(|g| !g.fixed).collect();
    assert_eq!(free.len(), bed::grain_count(&bed, &p.grain, p.sim.length_m));
    assert!(a.iter().filter(|g| g.fixed).count() >= 25);
    let l = p.sim.length_m;
    let d = p.grain.diameter_m;
    for (i, g) in free.iter().enumerate() {
        assert!(g.radius_m >= 0.4 * d - 1e-12 && g.radius_m <= 0.6 * d + 1e-12);
        for h in &free[i + 1..] {
            let mut dx = (g.x_m - h.x_m).abs();
            dx = dx.min(l - dx);
            assert!(dx.hypot(g.y_m - h.y_m) >= g.radius_m + h.radius_m);
        }
    }
    // The simulation accepts it and nothing overlaps initially.
    let sim = Simulation::new(&a, &p).unwrap();
    assert!(sim.contacts().iter().all(|c| c.overlap_m < 1e-9));
}

#[test]
fn schedule_emits_profiles_and_snapshots_on_time() {
    let mut sim = small_scene(0, usize::MAX);
    let schedule = OutputSchedule {
        snapshot_interval_s: Some(0.004),
        profile_interval_s: Some(0.002),
        profile_bin_m: 2e-3,
        sample_every_steps: Some(500),
        progress_every_steps: Some(1000),
    };
    #[derive(Default)]
    struct Count {
        snaps: Vec<f64>,
        profs: Vec<f64>,
        samples: usize,
        progress: usize,
    }
    impl Observer for Count {
        fn snapshot(&mut self, t: f64, g: &GrainView<'_>) {
            assert!(!g.is_empty());
            self.snaps.push(t);
        }
        fn profile(&mut self, t: f64, p: &Profile) {
            assert_eq!(p.x_m.len(), 64);
            assert!(p.height_m.iter().all(|h| h.is_finite()));
            self.profs.push(t);
        }
        fn sample(&mut self, _t: f64, _s: u64, _g: &GrainView<'_>) {
            self.samples += 1;
        }
        fn progress(&mut self, _t: f64, _d: u64, _n: u64) {
            self.progress += 1;
        }
    }
    let mut c = Count::default();
    let sum = sim.run(0.01, &schedule, &mut c).unwrap();
    let dt = sim.dt_s();
    assert_eq!(c.snaps.len(), 3, "{:?}", c.snaps);
    assert_eq!(c.profs.len(), 6, "{:?}", c.profs);
    for (k, t) in c.profs.iter().enumerate() {
        assert!(
            (t - 0.002 * k as f64).abs() <= 0.5 * dt + 1e-12,
            "{:?} dt {dt}",
            c.profs
        );
    }
    assert_eq!(c.samples as u64, sum.steps / 500);
    assert!(c.progress >= 2);
    // A second run continues the schedule without repeating t = 0.01.
    let mut c2 = Count::default();
    sim.run(0.004, &schedule, &mut c2).unwrap();
    assert_eq!(c2.profs.len(), 2, "{:?}", c2.profs);
}
