//! The simulation: storage (structure of arrays), construction, the step
//! pipeline (integrate -> neighbour search -> contact forces -> integrate),
//! blow-up detection, the run loop with its observer, and measurements.

use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;

use crate::contact::{
    CHUNK, ChunkMut, ForceInput, Law, MaxOverlap, dashpot_window, deferred_chunk, force_chunk,
};
use crate::error::{BlowUpKind, DemError};
use crate::integrate::kick_drift;
use crate::neighbour::{BuildInput, NeighbourList, min_image};
use crate::observe::{GrainView, Observer, OutputSchedule, Profile, surface_profile};
use crate::params::{ContactParams, Floor, GrainParams, SimParams};
use crate::state::State;
use crate::timestep::{TimeStep, TimeStepReport};

/// All parameters of a scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DemParams {
    /// Grain population (used for masses not given explicitly and by bed making).
    pub grain: GrainParams,
    /// Contact law.
    pub contact: ContactParams,
    /// Box, gravity, time step, numerics.
    pub sim: SimParams,
}

/// One body of the initial list. Its index in the list is its id.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GrainInit {
    /// Position x (m); wrapped into `[0, L)`.
    pub x_m: f64,
    /// Position y (m).
    pub y_m: f64,
    /// Radius (m).
    pub radius_m: f64,
    /// Velocity x (m/s).
    pub vx_m_s: f64,
    /// Velocity y (m/s).
    pub vy_m_s: f64,
    /// Angular velocity (rad/s, counter-clockwise).
    pub omega_rad_s: f64,
    /// Mass; `None` = areal density times disk area.
    pub mass_kg: Option<f64>,
    /// Fixed body: never moves (velocities are set to zero).
    pub fixed: bool,
    /// `Some(side)`: the body is a square of that side (m) with its sides
    /// along x and y that never rotates (its angular velocity is held at
    /// zero; see the `square` module for the contact geometry). It must be
    /// a big body, `radius_m` must be its circumscribed radius
    /// `side / sqrt 2` ([`GrainInit::square`]), and a scene holds at most
    /// one. `None` (default): a disk.
    pub square_side_m: Option<f64>,
}

impl GrainInit {
    /// A square body of side `side_m` centred at `(x_m, y_m)`, at rest.
    pub fn square(x_m: f64, y_m: f64, side_m: f64, mass_kg: f64) -> GrainInit {
        GrainInit {
            x_m,
            y_m,
            radius_m: side_m / std::f64::consts::SQRT_2,
            mass_kg: Some(mass_kg),
            square_side_m: Some(side_m),
            ..GrainInit::default()
        }
    }
}

/// One grain-grain contact at the last step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// Id of the first body.
    pub id_i: u32,
    /// Id of the second body.
    pub id_j: u32,
    /// Force exerted by `j` on `i`, x (N).
    pub fx_on_i_n: f64,
    /// Force exerted by `j` on `i`, y (N).
    pub fy_on_i_n: f64,
    /// Signed tangential force (N).
    pub tangential_n: f64,
    /// Overlap (m).
    pub overlap_m: f64,
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock time (s).
    pub wall_s: f64,
    /// Bodies times steps per wall-clock second.
    pub particle_steps_per_s: f64,
    /// Neighbour-list builds during the run.
    pub neighbour_builds: u64,
}

/// A 2D soft-disk DEM simulation. See the crate docs for the model.
pub struct Simulation {
    params: DemParams,
    law: Law,
    id: Vec<u32>,
    index_of: Vec<u32>,
    pos: Vec<[f64; 2]>,
    /// Half-step velocity `v(t - dt/2)` (see `integrate`); the full-step
    /// velocity is `vel + force * inv * dt/2`, or `vel` itself when `fresh`.
    vel: Vec<[f64; 3]>,
    /// No step taken since `vel` was set to full-step velocities.
    fresh: bool,
    vp: Vec<[f64; 3]>,
    force: Vec<[f64; 3]>,
    radius: Vec<f64>,
    mass: Vec<f64>,
    inertia: Vec<f64>,
    /// Half-side of each square body, 0 for disks (see `square`).
    half_side: Vec<f64>,
    /// Internal index of the first square (`len()` when there is none).
    first_square: usize,
    inv: Vec<[f64; 3]>,
    prop: Vec<[f64; 2]>,
    fixed: Vec<bool>,
    /// Frozen by the active zone (see [`crate::ActiveZoneParams`]).
    frozen: Vec<bool>,
    /// `fixed || frozen`: what the neighbour search treats as immovable.
    immobile: Vec<bool>,
    /// Per block of `BUSY_BLOCK` rows: must be processed (some mobile body
    /// or some listed pair). All true without the active zone.
    busy: Vec<bool>,
    /// Mean diameter of the small grains (the active zone's unit).
    d_mean: f64,
    imposed_vx: Vec<Option<f64>>,
    /// Vertical position held (vertical velocity zero).
    y_held: Vec<bool>,
    rot_locked: Vec<bool>,
    wall_xi: Vec<[f64; 2]>,
    /// Contacts per body (grains and walls) at the last step, counted when
    /// first asked for after a step (see `contact_counts`): counting costs
    /// about a force pass, which runs of a few steps between looks (a big
    /// bed in a benchmark, a wheel advanced a few steps at a time) would
    /// otherwise pay on every `run_steps` call.
    ncontact: std::sync::OnceLock<Vec<u32>>,
    acc: Vec<[f64; 3]>,
    partial: Vec<[f64; 3]>,
    n_small: usize,
    min_radius: f64,
    nl: NeighbourList,
    skin: f64,
    /// Skin of the contact list (`SimParams::contact_skin_m`).
    contact_skin: f64,
    dt: f64,
    t_c: f64,
    /// How `dt` was chosen and what it costs (`timestep`).
    time_step: TimeStepReport,
    t: f64,
    step: u64,
    ke_last_check: f64,
    ke_floor: f64,
    last_snapshot_t: f64,
    last_profile_t: f64,
    pool: Option<Arc<rayon::ThreadPool>>,
    /// Re-sorts that changed the order (see [`SimParams::resort_interval_steps`]).
    resorts: u64,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("bodies", &self.id.len())
            .field("big_bodies", &(self.id.len() - self.n_small))
            .field("t_s", &self.t)
            .field("step", &self.step)
            .field("dt_s", &self.dt)
            .field("t_c_s", &self.t_c)
            .field("dt_over_tc", &self.time_step.dt_over_tc)
            .field(
                "predicted_restitution_error",
                &self.time_step.restitution_error,
            )
            .field("pairs", &self.nl.pj.len())
            .finish()
    }
}

const BODY_CHUNK: usize = 2048;

/// Granularity of the active zone's skipping (rows). Finer than `CHUNK`
/// (which fixes the summation order and must not change with the active
/// set): the integration pass skips idle blocks of this size, the force
/// pass skips a whole chunk when all its blocks are idle and, inside a
/// chunk it processes, the immobile rows without pairs.
const BUSY_BLOCK: usize = 256;

fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

impl Simulation {
    /// Builds a simulation from a grain list (the list index is the id).
    ///
    /// Bodies larger than `big_body_radius_factor` times the median radius
    /// are big bodies (wheels). The engine reorders bodies internally for
    /// memory locality (small grains column by column, big bodies last);
    /// everything it reports carries the id.
    pub fn new(grains: &[GrainInit], params: &DemParams) -> Result<Simulation, DemError> {
        params.contact.validate()?;
        let sp = &params.sim;
        validate_sim(sp)?;
        if grains.len() >= u32::MAX as usize {
            return Err(DemError::InvalidParameter {
                name: "grains",
                value: grains.len() as f64,
                reason: "too many bodies",
            });
        }
        let mut masses = Vec::with_capacity(grains.len());
        for (k, g) in grains.iter().enumerate() {
            let bad = |field, value, reason| DemError::InvalidGrain {
                index: k,
                field,
                value,
                reason,
            };
            if !(g.radius_m > 0.0 && g.radius_m.is_finite()) {
                return Err(bad("radius_m", g.radius_m, "must be positive and finite"));
            }
            for (field, v) in [
                ("x_m", g.x_m),
                ("y_m", g.y_m),
                ("vx_m_s", g.vx_m_s),
                ("vy_m_s", g.vy_m_s),
                ("omega_rad_s", g.omega_rad_s),
            ] {
                if !v.is_finite() {
                    return Err(bad(field, v, "must be finite"));
                }
            }
            let m = match g.mass_kg {
                Some(m) => m,
                None => params.grain.mass_of_diameter(2.0 * g.radius_m),
            };
            if !(m > 0.0 && m.is_finite()) {
                return Err(bad("mass_kg", m, "must be positive and finite"));
            }
            masses.push(m);
        }
        let radii: Vec<f64> = grains.iter().map(|g| g.radius_m).collect();
        let med = median(&radii);
        let is_big = |r: f64| r > sp.big_body_radius_factor * med;
        let mut squares = 0;
        for (k, g) in grains.iter().enumerate() {
            let Some(side) = g.square_side_m else {
                continue;
            };
            let bad = |field, value, reason| DemError::InvalidGrain {
                index: k,
                field,
                value,
                reason,
            };
            squares += 1;
            if squares > 1 {
                return Err(bad(
                    "square_side_m",
                    side,
                    "only one square body is supported (square-square contacts are not modelled)",
                ));
            }
            check_square(side, g.radius_m).map_err(|reason| bad("square_side_m", side, reason))?;
            if !is_big(g.radius_m) {
                return Err(bad(
                    "square_side_m",
                    side,
                    "a square must be a big body (radius above big_body_radius_factor times the median)",
                ));
            }
            if g.omega_rad_s != 0.0 {
                return Err(bad(
                    "omega_rad_s",
                    g.omega_rad_s,
                    "a square does not rotate",
                ));
            }
        }
        let rmax_small = radii
            .iter()
            .copied()
            .filter(|&r| !is_big(r))
            .fold(0.0, f64::max);
        let skin = sp.skin_m.unwrap_or(0.5 * med);
        let cell = 2.0 * rmax_small + skin;
        let l = sp.length_m;
        let wrap = |x: f64| {
            let w = x.rem_euclid(l);
            if w >= l { 0.0 } else { w }
        };
        // Locality order: small grains by cell column, then height; big last
        // (in id order).
        let (small, big): (Vec<usize>, Vec<usize>) =
            (0..grains.len()).partition(|&k| !is_big(grains[k].radius_m));
        let n_small = small.len();
        let mut order = locality_order(
            small,
            |k| (wrap(grains[k].x_m), grains[k].y_m, k as u32),
            cell,
        );
        order.extend(big);
        let mut st = State {
            t_s: 0.0,
            step: 0,
            dt_s: 0.0,
            ..State::default()
        };
        for &k in &order {
            let g = &grains[k];
            st.id.push(k as u32);
            st.x_m.push(wrap(g.x_m));
            st.y_m.push(g.y_m);
            st.vx_m_s.push(g.vx_m_s);
            st.vy_m_s.push(g.vy_m_s);
            st.omega_rad_s.push(g.omega_rad_s);
            st.radius_m.push(g.radius_m);
            st.mass_kg.push(masses[k]);
            st.fixed.push(g.fixed);
            st.frozen.push(false);
            st.imposed_vx_m_s.push(None);
            st.vertical_held.push(false);
            st.rotation_locked.push(g.square_side_m.is_some());
        }
        if squares > 0 {
            st.square_side_m = order
                .iter()
                .map(|&k| grains[k].square_side_m.unwrap_or(0.0))
                .collect();
        }
        let mut sim = Simulation::assemble(&st, params, n_small, skin)?;
        sim.initial_forces()?;
        Ok(sim)
    }

    /// Rebuilds a simulation from a [`State`] (a checkpoint) with the given
    /// parameters. The body order of the state is kept, so continuing is
    /// bit-identical to never having stopped (same parameters and thread
    /// count, and in fact any thread count). The time step is the state's
    /// (`State::dt_s`, when set) whatever `params.sim.time_step` chooses:
    /// a run's step numbers, and so its pass boundaries, belong to its
    /// step.
    pub fn from_state(state: &State, params: &DemParams) -> Result<Simulation, DemError> {
        params.contact.validate()?;
        validate_sim(&params.sim)?;
        state
            .check_lengths()
            .map_err(|reason| DemError::Checkpoint {
                path: "<state>".into(),
                reason,
            })?;
        let med = median(&state.radius_m);
        let f = params.sim.big_body_radius_factor;
        let n_small = state.radius_m.iter().take_while(|&&r| r <= f * med).count();
        if state.radius_m[n_small..].iter().any(|&r| r <= f * med) {
            return Err(DemError::Checkpoint {
                path: "<state>".into(),
                reason: "big bodies are not stored last".into(),
            });
        }
        let skin = params.sim.skin_m.unwrap_or(0.5 * med);
        let mut sim = Simulation::assemble(state, params, n_small, skin)?;
        for k in 0..state.len() {
            sim.force[k] = [state.fx_n[k], state.fy_n[k], state.torque_n_m[k]];
            sim.wall_xi[k] = [state.floor_xi_m[k], state.ceiling_xi_m[k]];
        }
        sim.t = state.t_s;
        sim.step = state.step;
        if state.vx_half_m_s.len() == state.len() && !state.is_empty() {
            for k in 0..state.len() {
                sim.vel[k] = [
                    state.vx_half_m_s[k],
                    state.vy_half_m_s[k],
                    state.omega_half_rad_s[k],
                ];
            }
            sim.fresh = false;
        }
        sim.rebuild()?;
        sim.set_history(
            state
                .contact_i
                .iter()
                .zip(&state.contact_j)
                .zip(&state.contact_xi_m)
                .map(|((&a, &b), &xi)| (a, b, xi)),
        )?;
        // The predicted velocities of the last force pass are not stored;
        // the full-step velocities stand in for them in measurements until
        // the next step recomputes them (forces come from the state).
        sim.vp = (0..sim.len()).map(|k| sim.v_full(k)).collect();
        sim.refresh_contacts();
        sim.ke_last_check = sim.kinetic_energy_j();
        Ok(sim)
    }

    /// Puts tangential spring elongations `(id_a, id_b, xi)` into the
    /// listed pairs; pairs that are not listed are dropped. The elongation
    /// does not depend on which member is first: swapping them flips both
    /// the relative velocity and the tangent `t`, so the slip along `t`
    /// (and the rolling term `r_i w_i + r_j w_j`) is unchanged.
    fn set_history(
        &mut self,
        pairs: impl Iterator<Item = (u32, u32, f64)>,
    ) -> Result<(), DemError> {
        for (a, b, xi) in pairs {
            let (ia, ib) = (self.index(a)?, self.index(b)?);
            if let Some(slot) = self.nl.find(ia.min(ib), ia.max(ib)) {
                self.nl.hist[slot] = xi;
            }
        }
        Ok(())
    }

    /// The tangential spring elongations of the listed pairs that have one,
    /// as `(id_i, id_j, xi)`.
    fn history(&self) -> Vec<(u32, u32, f64)> {
        self.nl
            .hist
            .iter()
            .enumerate()
            .filter(|&(_, &h)| h != 0.0)
            .map(|(k, &h)| {
                (
                    self.id[self.nl.pi[k] as usize],
                    self.id[self.nl.pj[k] as usize],
                    h,
                )
            })
            .collect()
    }

    /// Re-sorts the small grains into cell order (see
    /// [`SimParams::resort_interval_steps`]) when they have left it:
    /// permutes every per-body array, rebuilds the neighbour list from
    /// scratch and carries the tangential history over by id. Returns
    /// whether the order changed. Runs between the drift and the force
    /// pass, so `force` (the last step's, already used by the kick) and
    /// `vp` (this step's prediction) are permuted like the rest; `acc`
    /// (zero between passes) and `partial` (written before it is read)
    /// are scratch.
    fn resort(&mut self) -> Result<bool, DemError> {
        let ns = self.n_small;
        let rmax_small = self.radius[..ns].iter().copied().fold(0.0, f64::max);
        let cell = 2.0 * rmax_small + self.skin;
        let mut order = locality_order(
            (0..ns).collect(),
            |k| (self.pos[k][0], self.pos[k][1], self.id[k]),
            cell,
        );
        if order.iter().enumerate().all(|(k, &o)| k == o) {
            return Ok(false);
        }
        order.extend(ns..self.id.len());
        let hist = self.history();
        permute(&mut self.id, &order);
        permute(&mut self.pos, &order);
        permute(&mut self.vel, &order);
        permute(&mut self.vp, &order);
        permute(&mut self.force, &order);
        permute(&mut self.radius, &order);
        permute(&mut self.mass, &order);
        permute(&mut self.inertia, &order);
        // All zero for the small grains (a square is a big body), permuted
        // so the arrays stay parallel whatever the order covers.
        permute(&mut self.half_side, &order);
        permute(&mut self.inv, &order);
        permute(&mut self.prop, &order);
        permute(&mut self.fixed, &order);
        permute(&mut self.frozen, &order);
        permute(&mut self.immobile, &order);
        permute(&mut self.imposed_vx, &order);
        permute(&mut self.y_held, &order);
        permute(&mut self.rot_locked, &order);
        permute(&mut self.wall_xi, &order);
        self.ncontact = std::sync::OnceLock::new();
        for (k, &id) in self.id.iter().enumerate() {
            self.index_of[id as usize] = k as u32;
        }
        self.nl = NeighbourList {
            builds: self.nl.builds,
            refreshes: self.nl.refreshes,
            ..NeighbourList::default()
        };
        self.rebuild()?;
        self.set_history(hist.into_iter())?;
        self.resorts += 1;
        Ok(true)
    }

    fn assemble(
        st: &State,
        params: &DemParams,
        n_small: usize,
        skin: f64,
    ) -> Result<Simulation, DemError> {
        let sp = &params.sim;
        let c = &params.contact;
        let n = st.len();
        let pool = if sp.threads > 1 {
            Some(Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(sp.threads)
                    .build()
                    .map_err(|_| DemError::InvalidParameter {
                        name: "threads",
                        value: sp.threads as f64,
                        reason: "could not start the thread pool",
                    })?,
            ))
        } else {
            None
        };
        let rmax_all = st.radius_m.iter().copied().fold(0.0, f64::max);
        let rmax_small = st.radius_m[..n_small].iter().copied().fold(0.0, f64::max);
        if sp.length_m <= 2.0 * (rmax_all + rmax_small + skin) {
            return Err(DemError::InvalidParameter {
                name: "length_m",
                value: sp.length_m,
                reason: "periodic length must exceed twice the largest contact cutoff \
                         (largest radius + largest grain radius + skin)",
            });
        }
        // With the active zone most bodies are frozen, and a refresh costs
        // O(all bodies) where the force pass costs O(active ones): one level.
        let share = if sp.active_zone.is_some() {
            1.0
        } else {
            DEFAULT_CONTACT_SKIN_OF_SKIN
        };
        let contact_skin = sp.contact_skin_m.unwrap_or(share * skin);
        if contact_skin > skin {
            return Err(DemError::InvalidParameter {
                name: "contact_skin_m",
                value: contact_skin,
                reason: "must not exceed the skin (skin_m, default 0.25 mean grain diameter)",
            });
        }
        let mut index_of = vec![u32::MAX; n];
        for (k, &id) in st.id.iter().enumerate() {
            let slot = index_of
                .get_mut(id as usize)
                .ok_or(DemError::UnknownGrain(id))?;
            *slot = k as u32;
        }
        let mut half_side = vec![0.0; n];
        for (k, &side) in st.square_side_m.iter().enumerate() {
            if side != 0.0 {
                check_square(side, st.radius_m[k]).map_err(|reason| DemError::Checkpoint {
                    path: "<state>".into(),
                    reason: format!("body {}: square_side_m {side}: {reason}", st.id[k]),
                })?;
                if k < n_small {
                    return Err(DemError::Checkpoint {
                        path: "<state>".into(),
                        reason: format!("body {}: a square must be a big body", st.id[k]),
                    });
                }
                half_side[k] = 0.5 * side;
            }
        }
        if half_side.iter().filter(|&&h| h > 0.0).count() > 1 {
            return Err(DemError::Checkpoint {
                path: "<state>".into(),
                reason: "more than one square body".into(),
            });
        }
        let first_square = half_side.iter().position(|&h| h > 0.0).unwrap_or(n);
        // Disk: m r^2 / 2; square: m s^2 / 6 (only for the energy books:
        // a square never rotates).
        let inertia: Vec<f64> = (0..n)
            .map(|k| {
                let h = half_side[k];
                if h > 0.0 {
                    st.mass_kg[k] * 4.0 * h * h / 6.0
                } else {
                    0.5 * st.mass_kg[k] * st.radius_m[k] * st.radius_m[k]
                }
            })
            .collect();
        let law = Law {
            k_n: c.k_n_n_m,
            k_t: c.k_t_over_k_n * c.k_n_n_m,
            mu: c.friction,
            damp: c.damping_factor(),
        };
        // Lightest pair: the two lightest bodies (or one against a wall).
        let mut ms: Vec<f64> = st.mass_kg.clone();
        ms.sort_by(f64::total_cmp);
        let m_eff = match ms.len() {
            0 => 1.0,
            1 => ms[0],
            _ => ms[0] * ms[1] / (ms[0] + ms[1]),
        };
        let t_c = c.collision_time_s(m_eff);
        // A checkpoint continues with the step it was written with, so
        // that step numbers (pass boundaries) and the trajectory stay
        // those of the uninterrupted run, whatever `time_step` now says.
        let chosen = sp.time_step.resolve(t_c, c.restitution, sp.force_dt);
        let time_step = match chosen {
            Ok(rep) if st.dt_s <= 0.0 || rep.dt_s == st.dt_s => rep,
            Err(e) if st.dt_s <= 0.0 => return Err(e),
            _ => TimeStep::Fixed(st.dt_s).resolve(t_c, c.restitution, sp.force_dt)?,
        };
        let dt = time_step.dt_s;
        let m_mean = if n > 0 {
            st.mass_kg[..n_small].iter().sum::<f64>() / n_small.max(1) as f64
        } else {
            0.0
        };
        let d_mean = if n_small > 0 {
            2.0 * st.radius_m[..n_small].iter().sum::<f64>() / n_small as f64
        } else {
            0.0
        };
        let gmag = sp.gravity_m_s2[0].hypot(sp.gravity_m_s2[1]).max(1.0);
        let ke_floor = match sp.blowup.ke_floor_per_grain_j {
            Some(v) => v * n as f64,
            None => n as f64 * m_mean * gmag * d_mean,
        };
        let mut sim = Simulation {
            params: params.clone(),
            law,
            id: st.id.clone(),
            index_of,
            pos: (0..n).map(|k| [st.x_m[k], st.y_m[k]]).collect(),
            vel: (0..n)
                .map(|k| [st.vx_m_s[k], st.vy_m_s[k], st.omega_rad_s[k]])
                .collect(),
            fresh: true,
            vp: vec![[0.0; 3]; n],
            force: vec![[0.0; 3]; n],
            radius: st.radius_m.clone(),
            mass: st.mass_kg.clone(),
            inertia,
            half_side,
            first_square,
            inv: vec![[0.0; 3]; n],
            prop: vec![[0.0; 2]; n],
            fixed: st.fixed.clone(),
            frozen: if st.frozen.len() == n {
                st.frozen.clone()
            } else {
                vec![false; n]
            },
            immobile: vec![false; n],
            busy: vec![true; n.div_ceil(BUSY_BLOCK)],
            d_mean,
            imposed_vx: st.imposed_vx_m_s.clone(),
            y_held: if st.vertical_held.len() == n {
                st.vertical_held.clone()
            } else {
                vec![false; n]
            },
            rot_locked: st.rotation_locked.clone(),
            wall_xi: vec![[0.0; 2]; n],
            ncontact: std::sync::OnceLock::new(),
            acc: vec![[0.0; 3]; n],
            partial: vec![[0.0; 3]; n],
            n_small,
            min_radius: st.radius_m.iter().copied().fold(f64::INFINITY, f64::min),
            nl: NeighbourList::default(),
            skin,
            contact_skin,
            dt,
            t_c,
            time_step,
            t: 0.0,
            step: 0,
            ke_last_check: 0.0,
            ke_floor,
            last_snapshot_t: f64::NEG_INFINITY,
            last_profile_t: f64::NEG_INFINITY,
            pool,
            resorts: 0,
        };
        for k in 0..n {
            sim.apply_constraints(k);
        }
        Ok(sim)
    }

    fn initial_forces(&mut self) -> Result<(), DemError> {
        self.vp.copy_from_slice(&self.vel);
        self.rebuild()?;
        let w = self.compute_forces(0.0);
        self.refresh_contacts();
        self.ke_last_check = self.kinetic_energy_j();
        if w.fraction > self.params.sim.blowup.max_overlap_fraction {
            return Err(DemError::BlowUp {
                step: self.step,
                t_s: self.t,
                grain_id: self.id[w.body],
                kind: BlowUpKind::Overlap {
                    fraction: w.fraction,
                },
            });
        }
        Ok(())
    }

    fn apply_constraints(&mut self, k: usize) {
        let m = self.mass[k];
        let i = self.inertia[k];
        let v_full = self.v_full(k);
        self.immobile[k] = self.fixed[k] || self.frozen[k];
        if self.immobile[k] {
            self.inv[k] = [0.0; 3];
            self.prop[k] = [self.radius[k], 0.0];
            self.vel[k] = [0.0; 3];
            self.vp[k] = [0.0; 3];
            return;
        }
        let mut inv = [1.0 / m, 1.0 / m, 1.0 / i];
        if self.imposed_vx[k].is_some() {
            inv[0] = 0.0;
        }
        if self.y_held[k] {
            inv[1] = 0.0;
        }
        let square = self.half_side[k] > 0.0;
        if self.rot_locked[k] || square {
            inv[2] = 0.0;
        }
        self.inv[k] = inv;
        self.prop[k] = [self.radius[k], 1.0 / m];
        let mut v = v_full;
        if let Some(vx) = self.imposed_vx[k] {
            v[0] = vx;
        }
        if self.y_held[k] {
            v[1] = 0.0;
        }
        if square {
            // A square never rotates, whatever it is told.
            v[2] = 0.0;
        }
        self.set_full_velocity(k, v);
    }

    /// Full-step velocity of body `k`.
    #[inline]
    fn v_full(&self, k: usize) -> [f64; 3] {
        let u = self.vel[k];
        if self.fresh {
            return u;
        }
        let h = 0.5 * self.dt;
        let (f, m) = (self.force[k], self.inv[k]);
        [
            u[0] + h * f[0] * m[0],
            u[1] + h * f[1] * m[1],
            u[2] + h * f[2] * m[2],
        ]
    }

    /// Sets the stored velocity so that the full-step velocity is `v`.
    fn set_full_velocity(&mut self, k: usize, v: [f64; 3]) {
        if self.fresh {
            self.vel[k] = v;
            return;
        }
        let h = 0.5 * self.dt;
        let (f, m) = (self.force[k], self.inv[k]);
        self.vel[k] = [
            v[0] - h * f[0] * m[0],
            v[1] - h * f[1] * m[1],
            v[2] - h * f[2] * m[2],
        ];
        // Exact for constrained components (zero inverse mass).
        for c in 0..3 {
            if m[c] == 0.0 {
                self.vel[k][c] = v[c];
            }
        }
    }

    fn index(&self, id: u32) -> Result<usize, DemError> {
        match self.index_of.get(id as usize) {
            Some(&k) if k != u32::MAX => Ok(k as usize),
            _ => Err(DemError::UnknownGrain(id)),
        }
    }

    fn parallel(&self) -> bool {
        self.id.len() >= self.params.sim.parallel_threshold && self.params.sim.threads != 1
    }

    fn rebuild(&mut self) -> Result<(), DemError> {
        let parallel = self.parallel();
        let inv_mass: Vec<f64> = self.prop.iter().map(|p| p[1]).collect();
        let inp = BuildInput {
            pos: &self.pos,
            radius: &self.radius,
            fixed: &self.immobile,
            inv_mass: &inv_mass,
            damping_factor: self.law.damp,
            k_n: self.law.k_n,
            ids: &self.id,
            n_small: self.n_small,
            length_m: self.params.sim.length_m,
            skin_m: self.skin,
            contact_skin_m: self.contact_skin,
            parallel,
        };
        self.nl.build(&inp)?;
        self.mark_busy();
        Ok(())
    }

    /// Recomputes which chunks the force and integration passes must
    /// process: with the active zone, a chunk with no mobile body and no
    /// listed pair holds only frozen (or fixed) bodies whose forces nobody
    /// reads (their inverse masses are zero), so it is skipped.
    fn mark_busy(&mut self) {
        let n = self.id.len();
        let zone = self.params.sim.active_zone.is_some();
        for (c, b) in self.busy.iter_mut().enumerate() {
            let (a, e) = (c * BUSY_BLOCK, ((c + 1) * BUSY_BLOCK).min(n));
            *b = !zone
                || self.nl.start[a] != self.nl.start[e]
                || self.immobile[a..e].iter().any(|&m| !m);
        }
    }

    /// Whether force chunk `c` (of `CHUNK` rows) has a busy block.
    fn chunk_busy(&self, c: usize) -> bool {
        let per = CHUNK / BUSY_BLOCK;
        let end = ((c + 1) * per).min(self.busy.len());
        self.busy[(c * per).min(end)..end].iter().any(|&b| b)
    }

    /// The active-zone stage (see [`crate::ActiveZoneParams`]): freezes
    /// grains outside the windows around the big bodies that are slower
    /// than the threshold, releases frozen grains inside a window. Returns
    /// whether anything changed (the neighbour list must then be rebuilt).
    fn update_active_zone(&mut self) -> bool {
        let Some(az) = self.params.sim.active_zone else {
            return false;
        };
        let l = self.params.sim.length_m;
        let hw = az.half_width_diameters * self.d_mean;
        let thr2 = az.speed_threshold_m_s * az.speed_threshold_m_s;
        let big_x: Vec<f64> = (self.n_small..self.id.len())
            .map(|k| self.pos[k][0])
            .collect();
        let mut changed = false;
        for k in 0..self.n_small {
            if self.fixed[k] {
                continue;
            }
            let x = self.pos[k][0];
            let near = big_x
                .iter()
                .any(|&xb| min_image(x - xb, l, 0.5 * l).abs() < hw);
            let moving = !self.frozen[k] && {
                let [vx, vy, _] = self.v_full(k);
                vx * vx + vy * vy > thr2
            };
            let freeze = !(near || moving);
            if freeze != self.frozen[k] {
                if freeze {
                    self.set_full_velocity(k, [0.0; 3]);
                } else {
                    // The stored force of a frozen grain may be stale (its
                    // chunk may have been skipped); a released grain starts
                    // at rest with no carried-over acceleration, the same
                    // in a resumed run as in an uninterrupted one.
                    self.force[k] = [0.0; 3];
                }
                self.frozen[k] = freeze;
                self.apply_constraints(k);
                changed = true;
            }
        }
        changed
    }

    /// Number of grains frozen by the active zone.
    pub fn frozen_count(&self) -> usize {
        self.frozen.iter().filter(|&&f| f).count()
    }

    /// The fused force pass (pairs, walls, gravity and the closing half
    /// kick when `kick_dt` > 0; see `contact`); returns the worst overlap.
    fn compute_forces(&mut self, dt_slip: f64) -> MaxOverlap {
        let parallel = self.parallel();
        let sp = &self.params.sim;
        let n = self.id.len();
        let cbusy: Vec<bool> = (0..n.div_ceil(CHUNK)).map(|c| self.chunk_busy(c)).collect();
        let nl = &mut self.nl;
        let g = ForceInput {
            pos: &self.pos,
            vp: &self.vp,
            prop: &self.prop,
            mass: &self.mass,
            inertia: &self.inertia,
            deferred: &nl.deferred,
            start: &nl.start,
            length_m: sp.length_m,
            law: self.law,
            dt_s: dt_slip,
            overlap_limit: sp.blowup.max_overlap_fraction,
            min_radius: self.min_radius,
            half_side: &self.half_side,
            first_square: self.first_square,
            gravity: sp.gravity_m_s2,
            floor_y: match sp.floor {
                Floor::None => None,
                Floor::Flat { y_m } => Some(y_m),
            },
            ceiling_y: sp.ceiling_y_m,
            background_damping: sp.background_damping_1_s,
            skip_idle_rows: sp.active_zone.is_some(),
        };
        let nch = n.div_ceil(CHUNK);
        let bounds: Vec<usize> = (0..=nch)
            .map(|c| nl.start[(c * CHUNK).min(n)] as usize)
            .collect();
        let mut chunks = Vec::with_capacity(nch);
        {
            let (mut hist, mut out) = (&mut nl.hist[..], &mut nl.out[..]);
            let mut acc = self.acc.chunks_mut(CHUNK);
            let mut partial = self.partial.chunks_mut(CHUNK);
            let mut force = self.force.chunks_mut(CHUNK);
            let mut wall = self.wall_xi.chunks_mut(CHUNK);
            for c in 0..nch {
                let len = bounds[c + 1] - bounds[c];
                let (h0, h1) = std::mem::take(&mut hist).split_at_mut(len);
                let (o0, o1) = std::mem::take(&mut out).split_at_mut(len);
                (hist, out) = (h1, o1);
                let (Some(ac), Some(pa), Some(fo), Some(wa)) =
                    (acc.next(), partial.next(), force.next(), wall.next())
                else {
                    break;
                };
                if !cbusy[c] {
                    continue;
                }
                chunks.push(ChunkMut {
                    a: c * CHUNK,
                    b: ((c + 1) * CHUNK).min(n),
                    pj: &nl.pj[bounds[c]..bounds[c + 1]],
                    damping: &nl.damping[bounds[c]..bounds[c + 1]],
                    hist: h0,
                    out: o0,
                    acc: ac,
                    partial: pa,
                    force: fo,
                    wall_xi: wa,
                });
            }
        }
        let mut worst = if parallel {
            chunks
                .into_par_iter()
                .map(|c| force_chunk(&g, c))
                .reduce(MaxOverlap::default, MaxOverlap::merge)
        } else {
            chunks
                .into_iter()
                .map(|c| force_chunk(&g, c))
                .fold(MaxOverlap::default(), MaxOverlap::merge)
        };
        if !nl.def.is_empty() {
            let out = &nl.out[..];
            let mut jobs = Vec::new();
            let mut partial = self.partial.chunks_mut(CHUNK);
            let mut force = self.force.chunks_mut(CHUNK);
            let mut wall = self.wall_xi.chunks_mut(CHUNK);
            for (c, &busy) in cbusy.iter().enumerate().take(nch) {
                let (a, b) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                let (Some(pa), Some(fo), Some(wa)) = (partial.next(), force.next(), wall.next())
                else {
                    break;
                };
                if !busy {
                    continue;
                }
                let lo = nl.def.partition_point(|&j| (j as usize) < a);
                let hi = nl.def.partition_point(|&j| (j as usize) < b);
                if lo == hi {
                    continue;
                }
                jobs.push((
                    ChunkMut {
                        a,
                        b,
                        pj: &[],
                        damping: &[],
                        hist: &mut [],
                        out: &mut [],
                        acc: &mut [],
                        partial: pa,
                        force: fo,
                        wall_xi: wa,
                    },
                    lo,
                    hi,
                ));
            }
            let run = |(c, lo, hi): (ChunkMut<'_>, usize, usize)| {
                deferred_chunk(
                    &g,
                    c,
                    out,
                    &nl.def[lo..hi],
                    &nl.def_start[lo..=hi],
                    &nl.def_slots,
                )
            };
            let w = if parallel {
                jobs.into_par_iter()
                    .map(run)
                    .reduce(MaxOverlap::default, MaxOverlap::merge)
            } else {
                jobs.into_iter()
                    .map(run)
                    .fold(MaxOverlap::default(), MaxOverlap::merge)
            };
            worst = worst.merge(w);
        }
        worst
    }

    /// Force on the first member of listed pair `k` (x, y, tangential) and
    /// the overlap, recomputed from the state after the last force pass
    /// (same predicted velocities, updated spring), or `None` when the pair
    /// does not touch.
    fn slot_force(&self, k: usize) -> Option<([f64; 3], f64)> {
        let l = self.params.sim.length_m;
        let (i, j) = (self.nl.pi[k] as usize, self.nl.pj[k] as usize);
        let (dx, dy) = self.offset(i, j, l);
        let rs = self.radius[i] + self.radius[j];
        let d2 = dx * dx + dy * dy;
        if d2 >= rs * rs || d2 == 0.0 {
            return None;
        }
        let d = d2.sqrt();
        let (nx, ny) = (dx / d, dy / d);
        let (vi, vj) = (self.vp[i], self.vp[j]);
        let vn = (vi[0] - vj[0]) * nx + (vi[1] - vj[1]) * ny;
        let f_n =
            self.law.k_n * (rs - d) + self.nl.damping[k] * vn * dashpot_window(rs - d, vn, self.dt);
        let f_t = -self.law.k_t * self.nl.hist[k];
        Some(([-f_n * nx - f_t * ny, -f_n * ny + f_t * nx, f_t], rs - d))
    }

    /// Forgets the contact counts (done at the end of every
    /// `step`/`run_steps` call and at construction): they are recounted
    /// from the state when next asked for. The count depends only on the
    /// positions, the radii and the listed pairs, which nothing changes
    /// between steps, so counting late gives what counting at the end of
    /// the step would.
    fn refresh_contacts(&mut self) {
        self.ncontact = std::sync::OnceLock::new();
    }

    /// Contacts per body (grains and walls) at the last step.
    fn contact_counts(&self) -> &[u32] {
        self.ncontact.get_or_init(|| self.count_contacts())
    }

    fn count_contacts(&self) -> Vec<u32> {
        let mut ncontact = vec![0u32; self.id.len()];
        for k in 0..self.nl.pj.len() {
            if self.slot_force(k).is_some() {
                ncontact[self.nl.pi[k] as usize] += 1;
                ncontact[self.nl.pj[k] as usize] += 1;
            }
        }
        let floor = match self.params.sim.floor {
            Floor::Flat { y_m } => Some(y_m),
            Floor::None => None,
        };
        for (k, count) in ncontact.iter_mut().enumerate() {
            let (r, y) = (self.wall_radius(k), self.pos[k][1]);
            if floor.is_some_and(|f| y - f < r) {
                *count += 1;
            }
            if self.params.sim.ceiling_y_m.is_some_and(|c| c - y < r) {
                *count += 1;
            }
        }
        ncontact
    }

    fn step_inner(&mut self) -> Result<(), DemError> {
        let dt = self.dt;
        let l = self.params.sim.length_m;
        let parallel = self.parallel();
        let kick = if self.fresh { 0.5 * dt } else { dt };
        self.fresh = false;
        let busy = &self.busy;
        // Frozen bodies have zero velocity and inverse mass, so skipping a
        // chunk that is not busy changes nothing.
        let max_v2 = if parallel {
            self.pos
                .par_chunks_mut(BUSY_BLOCK)
                .zip(self.vel.par_chunks_mut(BUSY_BLOCK))
                .zip(self.vp.par_chunks_mut(BUSY_BLOCK))
                .zip(self.force.par_chunks(BUSY_BLOCK))
                .zip(self.inv.par_chunks(BUSY_BLOCK))
                .with_min_len(BODY_CHUNK / BUSY_BLOCK)
                .enumerate()
                .filter(|(c, _)| busy[*c])
                .map(|(_, ((((p, v), w), f), m))| kick_drift(p, v, w, f, m, dt, kick, l))
                .reduce(|| 0.0, f64::max)
        } else {
            self.pos
                .chunks_mut(BUSY_BLOCK)
                .zip(self.vel.chunks_mut(BUSY_BLOCK))
                .zip(self.vp.chunks_mut(BUSY_BLOCK))
                .zip(self.force.chunks(BUSY_BLOCK))
                .zip(self.inv.chunks(BUSY_BLOCK))
                .enumerate()
                .filter(|(c, _)| busy[*c])
                .map(|(_, ((((p, v), w), f), m))| kick_drift(p, v, w, f, m, dt, kick, l))
                .fold(0.0, f64::max)
        };
        let moved = max_v2.sqrt() * dt;
        self.nl.moved_bound_m += moved;
        self.nl.wide_moved_bound_m += moved;
        // The active-zone stage runs at fixed step numbers (not at rebuilds,
        // whose timing a resumed run does not reproduce), so a resumed run
        // freezes and releases the same grains at the same steps.
        if let Some(az) = self.params.sim.active_zone
            && self.step.is_multiple_of(az.update_interval_steps.max(1))
            && self.update_active_zone()
        {
            self.nl.valid = false;
        }
        let every = self.params.sim.resort_interval_steps;
        let resorted = every > 0 && self.step.is_multiple_of(every) && self.resort()?;
        if !resorted && (!self.nl.valid || self.nl.moved_bound_m > 0.5 * self.contact_skin) {
            self.rebuild()?;
        }
        let worst = self.compute_forces(dt);
        self.step += 1;
        self.t += dt;
        if worst.fraction > self.params.sim.blowup.max_overlap_fraction {
            return Err(self.blowup(
                worst.body,
                BlowUpKind::Overlap {
                    fraction: worst.fraction,
                },
            ));
        }
        let every = self.params.sim.blowup.check_interval_steps.max(1);
        if self.step.is_multiple_of(every) {
            self.check_health()?;
        }
        Ok(())
    }

    fn blowup(&self, k: usize, kind: BlowUpKind) -> DemError {
        DemError::BlowUp {
            step: self.step,
            t_s: self.t,
            grain_id: self.id.get(k).copied().unwrap_or(u32::MAX),
            kind,
        }
    }

    fn check_health(&mut self) -> Result<(), DemError> {
        let mut ke = 0.0;
        let mut worst = (0.0_f64, 0usize);
        for k in 0..self.id.len() {
            if !self.busy[k / BUSY_BLOCK] {
                continue;
            }
            let [vx, vy, om] = self.v_full(k);
            let [x, y] = self.pos[k];
            if !(x.is_finite()
                && y.is_finite()
                && vx.is_finite()
                && vy.is_finite()
                && om.is_finite())
            {
                return Err(self.blowup(k, BlowUpKind::NonFinite));
            }
            if self.fixed[k] {
                continue;
            }
            let e = 0.5 * self.mass[k] * (vx * vx + vy * vy) + 0.5 * self.inertia[k] * om * om;
            if e > worst.0 {
                worst = (e, k);
            }
            ke += e;
        }
        let base = self.ke_last_check + self.ke_floor;
        let ratio = ke / base;
        self.ke_last_check = ke;
        if ratio > self.params.sim.blowup.ke_spike_factor {
            return Err(self.blowup(worst.1, BlowUpKind::KineticEnergySpike { ratio }));
        }
        Ok(())
    }

    fn in_pool<R: Send>(&mut self, f: impl FnOnce(&mut Simulation) -> R + Send) -> R {
        match self.pool.clone() {
            Some(p) => p.install(|| f(self)),
            None => f(self),
        }
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), DemError> {
        let r = self.in_pool(|s| s.step_inner());
        self.refresh_contacts();
        r
    }

    /// Advances `n` steps (no observer; a blow-up returns the error without
    /// calling any hook).
    pub fn run_steps(&mut self, n: u64) -> Result<(), DemError> {
        let r = self.in_pool(|s| {
            for _ in 0..n {
                s.step_inner()?;
            }
            Ok(())
        });
        self.refresh_contacts();
        r
    }

    /// Runs for `duration_s` of simulated time (rounded to whole steps),
    /// handing snapshots, profiles, samples and progress to `observer` as
    /// scheduled. On a blow-up the observer's [`Observer::blowup`] hook gets
    /// the state first, then the error is returned.
    pub fn run(
        &mut self,
        duration_s: f64,
        schedule: &OutputSchedule,
        observer: &mut dyn Observer,
    ) -> Result<RunSummary, DemError> {
        let total = (duration_s / self.dt).round().max(0.0) as u64;
        let start_step = self.step;
        let end = start_step + total;
        let builds0 = self.nl.builds;
        let wall = Instant::now();
        loop {
            self.emit_due(schedule, observer);
            let done = self.step - start_step;
            if let Some(every) = schedule.sample_every_steps.filter(|&e| e > 0)
                && done > 0
                && done.is_multiple_of(every)
            {
                {
                    let t = self.t;
                    let s = self.step;
                    observer.sample(t, s, &self.grains());
                }
            }
            if let Some(every) = schedule.progress_every_steps.filter(|&e| e > 0)
                && (done.is_multiple_of(every) || self.step == end)
            {
                {
                    observer.progress(self.t, done, total);
                }
            }
            if self.step >= end {
                break;
            }
            let mut next = end - self.step;
            for interval in [schedule.snapshot_interval_s, schedule.profile_interval_s]
                .into_iter()
                .flatten()
            {
                if interval > 0.0 {
                    let k = ((self.t + 0.5 * self.dt) / interval).floor() + 1.0;
                    let steps = ((k * interval - self.t) / self.dt - 0.5).ceil().max(1.0);
                    next = next.min(steps as u64);
                }
            }
            for every in [schedule.sample_every_steps, schedule.progress_every_steps]
                .into_iter()
                .flatten()
            {
                if every > 0 {
                    next = next.min(every - done % every);
                }
            }
            if let Err(e) = self.run_steps(next) {
                observer.blowup(&self.state(), &e);
                return Err(e);
            }
        }
        let wall_s = wall.elapsed().as_secs_f64();
        Ok(RunSummary {
            steps: total,
            wall_s,
            particle_steps_per_s: (total as f64 * self.id.len() as f64) / wall_s.max(1e-12),
            neighbour_builds: self.nl.builds - builds0,
        })
    }

    fn emit_due(&mut self, schedule: &OutputSchedule, observer: &mut dyn Observer) {
        let half = 0.5 * self.dt;
        if let Some(iv) = schedule.snapshot_interval_s.filter(|&v| v > 0.0) {
            let k = ((self.t + half) / iv).floor();
            let tk = k * iv;
            if self.t >= tk - half && tk > self.last_snapshot_t + 0.5 * iv {
                self.last_snapshot_t = tk;
                observer.snapshot(self.t, &self.grains());
            }
        }
        if let Some(iv) = schedule.profile_interval_s.filter(|&v| v > 0.0) {
            let k = ((self.t + half) / iv).floor();
            let tk = k * iv;
            if self.t >= tk - half && tk > self.last_profile_t + 0.5 * iv {
                self.last_profile_t = tk;
                let p = self.surface_profile(schedule.profile_bin_m);
                observer.profile(self.t, &p);
            }
        }
    }

    // ----- accessors -----

    /// Borrowed view of all bodies.
    pub fn grains(&self) -> GrainView<'_> {
        GrainView {
            id: &self.id,
            pos: &self.pos,
            vel: &self.vel,
            inv: &self.inv,
            half_dt: if self.fresh { 0.0 } else { 0.5 * self.dt },
            radius: &self.radius,
            mass: &self.mass,
            fixed: &self.fixed,
            frozen: &self.frozen,
            force: &self.force,
            contacts: self.contact_counts(),
        }
    }

    /// The full state (for checkpoints).
    pub fn state(&self) -> State {
        let n = self.id.len();
        let mut st = State {
            t_s: self.t,
            step: self.step,
            dt_s: self.dt,
            id: self.id.clone(),
            x_m: self.pos.iter().map(|p| p[0]).collect(),
            y_m: self.pos.iter().map(|p| p[1]).collect(),
            vx_m_s: (0..n).map(|k| self.v_full(k)[0]).collect(),
            vy_m_s: (0..n).map(|k| self.v_full(k)[1]).collect(),
            omega_rad_s: (0..n).map(|k| self.v_full(k)[2]).collect(),
            radius_m: self.radius.clone(),
            mass_kg: self.mass.clone(),
            fixed: self.fixed.clone(),
            imposed_vx_m_s: self.imposed_vx.clone(),
            vertical_held: self.y_held.clone(),
            rotation_locked: self.rot_locked.clone(),
            fx_n: self.force.iter().map(|f| f[0]).collect(),
            fy_n: self.force.iter().map(|f| f[1]).collect(),
            torque_n_m: self.force.iter().map(|f| f[2]).collect(),
            floor_xi_m: self.wall_xi.iter().map(|w| w[0]).collect(),
            ceiling_xi_m: self.wall_xi.iter().map(|w| w[1]).collect(),
            frozen: self.frozen.clone(),
            square_side_m: if self.first_square < n {
                self.half_side.iter().map(|h| 2.0 * h).collect()
            } else {
                Vec::new()
            },
            ..State::default()
        };
        if !self.fresh {
            st.vx_half_m_s = self.vel.iter().map(|v| v[0]).collect();
            st.vy_half_m_s = self.vel.iter().map(|v| v[1]).collect();
            st.omega_half_rad_s = self.vel.iter().map(|v| v[2]).collect();
        }
        for (a, b, h) in self.history() {
            st.contact_i.push(a);
            st.contact_j.push(b);
            st.contact_xi_m.push(h);
        }
        st
    }

    /// The parameters.
    pub fn params(&self) -> &DemParams {
        &self.params
    }
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True when there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.t
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// Time step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt
    }
    /// Collision time of the lightest pair (s).
    pub fn collision_time_s(&self) -> f64 {
        self.t_c
    }
    /// `dt / t_c`, `t_c` of the lightest pair.
    pub fn dt_over_tc(&self) -> f64 {
        self.time_step.dt_over_tc
    }
    /// The error law's bound on the relative restitution error of the
    /// lightest (worst) pair at this step (`timestep`); `None` outside
    /// the law's range.
    pub fn predicted_restitution_error(&self) -> Option<f64> {
        self.time_step.restitution_error
    }
    /// The time step, how it was chosen and its predicted restitution
    /// error; its `Display` is a one-line summary.
    pub fn time_step(&self) -> TimeStepReport {
        self.time_step
    }
    /// Neighbour-list builds (cell searches) so far.
    pub fn neighbour_builds(&self) -> u64 {
        self.nl.builds
    }
    /// Contact-list refreshes from the neighbour list so far (each build is
    /// one too).
    pub fn contact_list_refreshes(&self) -> u64 {
        self.nl.refreshes
    }
    /// Re-sorts into cell order so far that changed the body order (see
    /// [`SimParams::resort_interval_steps`]).
    pub fn resorts(&self) -> u64 {
        self.resorts
    }
    /// Pairs in the contact list (within the contact skin).
    pub fn listed_pairs(&self) -> usize {
        self.nl.pj.len()
    }
    /// Pairs in the neighbour list (within the skin); with one level (no
    /// separate neighbour list kept) the contact list's.
    pub fn neighbour_pairs(&self) -> usize {
        if self.contact_skin >= self.skin {
            self.nl.pj.len()
        } else {
            self.nl.wide_pj.len()
        }
    }
    /// Number of big bodies (wheels).
    pub fn big_bodies(&self) -> usize {
        self.id.len() - self.n_small
    }
    /// One body by id.
    pub fn grain(&self, id: u32) -> Result<crate::GrainRecord, DemError> {
        Ok(self.grains().get(self.index(id)?))
    }
    /// Total force and torque on a body by id at the last step, gravity
    /// included (N, N, N m). For the wheel this is what the bed exerts plus
    /// its weight.
    pub fn body_force(&self, id: u32) -> Result<[f64; 3], DemError> {
        Ok(self.force[self.index(id)?])
    }

    /// The current bodies as an initial grain list, in id order (ids are
    /// preserved: entry `k` is body `k`). Use it to add a wheel to a settled
    /// bed or to write a grain table. Imposed velocities and rotation locks
    /// are not part of [`GrainInit`] and must be set again.
    pub fn to_grain_inits(&self) -> Vec<GrainInit> {
        let mut v = vec![GrainInit::default(); self.id.len()];
        for k in 0..self.id.len() {
            v[self.id[k] as usize] = GrainInit {
                x_m: self.pos[k][0],
                y_m: self.pos[k][1],
                radius_m: self.radius[k],
                vx_m_s: self.v_full(k)[0],
                vy_m_s: self.v_full(k)[1],
                omega_rad_s: self.v_full(k)[2],
                mass_kg: Some(self.mass[k]),
                fixed: self.fixed[k],
                square_side_m: (self.half_side[k] > 0.0).then(|| 2.0 * self.half_side[k]),
            };
        }
        v
    }

    // ----- constraints -----

    /// Fixes or frees a body. Pairs of two fixed bodies are not listed, so
    /// the neighbour list is rebuilt on the next step; the tangential
    /// history of a pair of two fixed bodies is dropped.
    pub fn set_fixed(&mut self, id: u32, fixed: bool) -> Result<(), DemError> {
        let k = self.index(id)?;
        if self.fixed[k] != fixed {
            self.fixed[k] = fixed;
            self.apply_constraints(k);
            self.nl.valid = false;
        }
        Ok(())
    }

    /// Imposes (or releases with `None`) a horizontal velocity; the body stays
    /// free vertically and in rotation.
    pub fn set_imposed_vx(&mut self, id: u32, vx_m_s: Option<f64>) -> Result<(), DemError> {
        let k = self.index(id)?;
        self.imposed_vx[k] = vx_m_s;
        self.apply_constraints(k);
        Ok(())
    }

    /// Holds (or releases) a body's height: its vertical velocity is set to
    /// zero and no force moves it vertically, so it keeps its `y`; it stays
    /// free horizontally (unless [`Simulation::set_imposed_vx`]) and in
    /// rotation. A wheel dragged at an imposed depth uses it.
    pub fn set_vertical_held(&mut self, id: u32, held: bool) -> Result<(), DemError> {
        let k = self.index(id)?;
        self.y_held[k] = held;
        self.apply_constraints(k);
        Ok(())
    }

    /// Locks (keeps the angular velocity) or unlocks rotation.
    pub fn set_rotation_locked(&mut self, id: u32, locked: bool) -> Result<(), DemError> {
        let k = self.index(id)?;
        self.rot_locked[k] = locked;
        self.apply_constraints(k);
        Ok(())
    }

    /// Sets a body's velocity (m/s, m/s, rad/s). A fixed body ignores it.
    pub fn set_velocity(&mut self, id: u32, v: [f64; 3]) -> Result<(), DemError> {
        let k = self.index(id)?;
        self.set_full_velocity(k, v);
        self.apply_constraints(k);
        Ok(())
    }

    /// Changes the background drag rate (1/s); used by bed making.
    pub fn set_background_damping(&mut self, rate_1_s: f64) {
        self.params.sim.background_damping_1_s = rate_1_s;
    }

    /// Sets all velocities of free bodies to zero (keeps imposed ones).
    pub fn zero_velocities(&mut self) {
        for k in 0..self.id.len() {
            self.set_full_velocity(k, [0.0; 3]);
            self.apply_constraints(k);
        }
        self.ke_last_check = 0.0;
    }

    /// Resets the clock (time and step count) to zero, e.g. after bed making.
    pub fn reset_clock(&mut self) {
        self.t = 0.0;
        self.step = 0;
        self.last_snapshot_t = f64::NEG_INFINITY;
        self.last_profile_t = f64::NEG_INFINITY;
    }

    // ----- measurements -----

    /// Translational plus rotational kinetic energy of the free bodies (J).
    pub fn kinetic_energy_j(&self) -> f64 {
        let mut ke = 0.0;
        for k in 0..self.id.len() {
            if self.fixed[k] {
                continue;
            }
            let [vx, vy, om] = self.v_full(k);
            ke += 0.5 * self.mass[k] * (vx * vx + vy * vy) + 0.5 * self.inertia[k] * om * om;
        }
        ke
    }

    /// Elastic energy stored in the normal and tangential springs of all
    /// contacts (grains and walls) (J).
    pub fn elastic_energy_j(&self) -> f64 {
        let l = self.params.sim.length_m;
        let (kn, kt) = (self.law.k_n, self.law.k_t);
        let mut e = 0.0;
        for k in 0..self.nl.pj.len() {
            let (i, j) = (self.nl.pi[k] as usize, self.nl.pj[k] as usize);
            let (dx, dy) = self.offset(i, j, l);
            let delta = self.radius[i] + self.radius[j] - dx.hypot(dy);
            if delta > 0.0 {
                e += 0.5 * kn * delta * delta;
                e += 0.5 * kt * self.nl.hist[k] * self.nl.hist[k];
            }
        }
        for k in 0..self.id.len() {
            if self.fixed[k] {
                continue;
            }
            let (r, y) = (self.wall_radius(k), self.pos[k][1]);
            if let Floor::Flat { y_m } = self.params.sim.floor {
                let d = r - (y - y_m);
                if d > 0.0 {
                    e += 0.5 * kn * d * d + 0.5 * kt * self.wall_xi[k][0].powi(2);
                }
            }
            if let Some(yc) = self.params.sim.ceiling_y_m {
                let d = r - (yc - y);
                if d > 0.0 {
                    e += 0.5 * kn * d * d + 0.5 * kt * self.wall_xi[k][1].powi(2);
                }
            }
        }
        e
    }

    /// Gravitational potential energy `-sum m g . x` of the free bodies (J).
    pub fn potential_energy_j(&self) -> f64 {
        let g = self.params.sim.gravity_m_s2;
        let mut e = 0.0;
        for k in 0..self.id.len() {
            if !self.fixed[k] {
                e -= self.mass[k] * (g[0] * self.pos[k][0] + g[1] * self.pos[k][1]);
            }
        }
        e
    }

    /// Kinetic + elastic + gravitational energy (J). (With gravity along x
    /// and periodic wrapping the x term jumps at the wrap; tilt tests do not
    /// use it.)
    pub fn total_energy_j(&self) -> f64 {
        self.kinetic_energy_j() + self.elastic_energy_j() + self.potential_energy_j()
    }

    /// Grain-grain contacts at the last step.
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let mut v = Vec::new();
        for k in 0..self.nl.pj.len() {
            let Some((o, overlap_m)) = self.slot_force(k) else {
                continue;
            };
            let (i, j) = (self.nl.pi[k] as usize, self.nl.pj[k] as usize);
            v.push(ContactRecord {
                id_i: self.id[i],
                id_j: self.id[j],
                fx_on_i_n: o[0],
                fy_on_i_n: o[1],
                tangential_n: o[2],
                overlap_m,
            });
        }
        v
    }

    /// Total vertical force the grains with centres below `y_m` exert on
    /// those above through contacts crossing the line (N; positive =
    /// supporting). Divided by the length it is the mean vertical stress
    /// (N/m in 2D) at that height.
    pub fn vertical_force_across(&self, y_m: f64) -> f64 {
        let mut f = 0.0;
        for k in 0..self.nl.pj.len() {
            let (i, j) = (self.nl.pi[k] as usize, self.nl.pj[k] as usize);
            let (yi, yj) = (self.pos[i][1], self.pos[j][1]);
            let Some((o, _)) = self.slot_force(k) else {
                continue;
            };
            let fy_on_i = o[1];
            if yi >= y_m && yj < y_m {
                f += fy_on_i;
            } else if yj >= y_m && yi < y_m {
                f -= fy_on_i;
            }
        }
        f
    }

    /// Weight (N, along -g_y) of the free bodies with centres at or above `y_m`.
    pub fn weight_above(&self, y_m: f64) -> f64 {
        let gy = -self.params.sim.gravity_m_s2[1];
        (0..self.id.len())
            .filter(|&k| !self.fixed[k] && self.pos[k][1] >= y_m)
            .map(|k| self.mass[k] * gy)
            .sum()
    }

    /// Total normal force of the floor on the bodies (N), from the current
    /// overlaps and velocities.
    pub fn floor_normal_force(&self) -> f64 {
        let Floor::Flat { y_m } = self.params.sim.floor else {
            return 0.0;
        };
        let mut f = 0.0;
        for k in 0..self.id.len() {
            if self.fixed[k] {
                continue;
            }
            let d = self.wall_radius(k) - (self.pos[k][1] - y_m);
            if d > 0.0 {
                let c = self.law.damp * (self.mass[k] * self.law.k_n).sqrt();
                let vy = self.v_full(k)[1];
                f += self.law.k_n * d - c * vy * dashpot_window(d, -vy, self.dt);
            }
        }
        f
    }

    /// Surface profile with bins of `bin_m` (see [`Profile`]).
    pub fn surface_profile(&self, bin_m: f64) -> Profile {
        let n = ((self.params.sim.length_m / bin_m).round() as usize).max(1);
        self.profile_at(n, 0.5)
    }

    /// Surface profile (see [`Profile`]) on the even grid `x_i = i L / n`,
    /// `i = 0 .. n` (the session's profile grid).
    pub fn surface_profile_grid(&self, n: usize) -> Profile {
        self.profile_at(n, 0.0)
    }

    fn profile_at(&self, n: usize, offset: f64) -> Profile {
        let base = match self.params.sim.floor {
            Floor::Flat { y_m } => y_m,
            Floor::None => 0.0,
        };
        // Each big body's centre and horizontal half-extent: grains above
        // its centre within it ride on it (on a square's top face).
        let carriers: Vec<[f64; 3]> = (self.n_small..self.id.len())
            .map(|k| [self.pos[k][0], self.pos[k][1], self.wall_radius(k)])
            .collect();
        surface_profile(
            &self.grains(),
            self.n_small,
            &carriers,
            self.params.sim.length_m,
            n,
            offset,
            base,
        )
    }

    /// Whether body `id` touches a small grain or a wall now (geometric
    /// overlap; one pass over the grains).
    pub fn touching(&self, id: u32) -> Result<bool, DemError> {
        let k = self.index(id)?;
        let l = self.params.sim.length_m;
        let y = self.pos[k][1];
        let (r, rw) = (self.radius[k], self.wall_radius(k));
        if let Floor::Flat { y_m } = self.params.sim.floor
            && y - y_m < rw
        {
            return Ok(true);
        }
        if self.params.sim.ceiling_y_m.is_some_and(|c| c - y < rw) {
            return Ok(true);
        }
        Ok((0..self.n_small).any(|j| {
            if j == k {
                return false;
            }
            let (dx, dy) = self.offset(k, j, l);
            let rs = r + self.radius[j];
            dx * dx + dy * dy < rs * rs
        }))
    }

    /// Side of body `id` when it is a square (`None` for a disk).
    pub fn square_side_m(&self, id: u32) -> Result<Option<f64>, DemError> {
        let h = self.half_side[self.index(id)?];
        Ok((h > 0.0).then_some(2.0 * h))
    }

    /// Height of the lowest point of body `id` (m): its centre minus its
    /// radius, or minus half its side for a square.
    pub fn bottom_m(&self, id: u32) -> Result<f64, DemError> {
        let k = self.index(id)?;
        Ok(self.pos[k][1] - self.wall_radius(k))
    }

    /// How far body `k` reaches down to a flat wall: its radius, or half
    /// its side for a square.
    fn wall_radius(&self, k: usize) -> f64 {
        match self.half_side[k] {
            h if h > 0.0 => h,
            _ => self.radius[k],
        }
    }

    /// Centre offset from body `i` to body `j` (minimum image) as the
    /// force law sees it: to the stand-in disk of a square (`square`).
    fn offset(&self, i: usize, j: usize, l: f64) -> (f64, f64) {
        let dx = min_image(self.pos[j][0] - self.pos[i][0], l, 0.5 * l);
        let dy = self.pos[j][1] - self.pos[i][1];
        crate::square::pair_offset(
            dx,
            dy,
            self.half_side[i],
            self.half_side[j],
            self.radius[i],
            self.radius[j],
        )
    }
}

/// A square's side must be positive and its radius the circumscribed one.
fn check_square(side: f64, radius: f64) -> Result<(), &'static str> {
    if !(side > 0.0 && side.is_finite()) {
        return Err("must be positive and finite");
    }
    if (radius - side / std::f64::consts::SQRT_2).abs() > 1e-9 * side {
        return Err("radius_m must be the circumscribed radius side / sqrt 2");
    }
    Ok(())
}

/// `rows` sorted into cell order: by cell column of width `cell_m` (from
/// the wrapped x), then height, ties by id; `key(k)` is `(x, y, id)` of row
/// `k`. Shared by construction and the periodic re-sort so both make the
/// same order.
fn locality_order(
    mut rows: Vec<usize>,
    key: impl Fn(usize) -> (f64, f64, u32),
    cell_m: f64,
) -> Vec<usize> {
    let k = |r: usize| {
        let (x, y, id) = key(r);
        ((x / cell_m) as u64, y, id)
    };
    rows.sort_by(|&a, &b| {
        let (ka, kb) = (k(a), k(b));
        ka.0.cmp(&kb.0)
            .then(ka.1.total_cmp(&kb.1))
            .then(ka.2.cmp(&kb.2))
    });
    rows
}

/// `v` reordered so that entry `k` is the old entry `order[k]`.
fn permute<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
    *v = order.iter().map(|&k| v[k]).collect();
}

fn validate_sim(sp: &SimParams) -> Result<(), DemError> {
    let bad = |name, value, reason| {
        Err(DemError::InvalidParameter {
            name,
            value,
            reason,
        })
    };
    if !(sp.length_m > 0.0 && sp.length_m.is_finite()) {
        return bad("length_m", sp.length_m, "must be positive and finite");
    }
    if !(sp.gravity_m_s2[0].is_finite() && sp.gravity_m_s2[1].is_finite()) {
        return bad("gravity_m_s2", sp.gravity_m_s2[1], "must be finite");
    }
    if let Some(s) = sp.skin_m
        && !(positive(s) && s.is_finite())
    {
        return bad("skin_m", s, "must be positive");
    }
    if let Some(s) = sp.contact_skin_m
        && !(positive(s) && s.is_finite())
    {
        return bad("contact_skin_m", s, "must be positive");
    }
    if !at_least(sp.big_body_radius_factor, 1.0) {
        return bad(
            "big_body_radius_factor",
            sp.big_body_radius_factor,
            "must be >= 1",
        );
    }
    if !at_least(sp.background_damping_1_s, 0.0) {
        return bad(
            "background_damping_1_s",
            sp.background_damping_1_s,
            "must be >= 0",
        );
    }
    Ok(())
}

/// Default contact skin as a share of the skin (see
/// `SimParams::contact_skin_m`).
const DEFAULT_CONTACT_SKIN_OF_SKIN: f64 = 0.2;

/// `x > 0` (false for NaN).
fn positive(x: f64) -> bool {
    x > 0.0
}

/// `x >= lo` (false for NaN).
fn at_least(x: f64, lo: f64) -> bool {
    x >= lo
}
