//! Output: the observer trait, the grain view handed to it, and the bed
//! surface profile.

use crate::error::DemError;
use crate::neighbour::min_image;
use crate::state::State;

/// One grain as written in a snapshot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrainRecord {
    /// Grain id (index in the initial list).
    pub id: u32,
    /// Position x (m), in `[0, L)`.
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
    /// Mass (kg).
    pub mass_kg: f64,
    /// Fixed grain.
    pub fixed: bool,
}

/// Borrowed view of all bodies (internal order; use `id` to identify them).
#[derive(Debug, Clone, Copy)]
pub struct GrainView<'a> {
    pub(crate) id: &'a [u32],
    pub(crate) pos: &'a [[f64; 2]],
    /// Stored (half-step) velocities; see `integrate`.
    pub(crate) vel: &'a [[f64; 3]],
    pub(crate) inv: &'a [[f64; 3]],
    /// `dt/2`, or 0 when `vel` already holds full-step velocities.
    pub(crate) half_dt: f64,
    pub(crate) radius: &'a [f64],
    pub(crate) mass: &'a [f64],
    pub(crate) fixed: &'a [bool],
    pub(crate) frozen: &'a [bool],
    pub(crate) force: &'a [[f64; 3]],
    pub(crate) contacts: &'a [u32],
}

impl<'a> GrainView<'a> {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    /// Body `k` (internal order).
    pub fn get(&self, k: usize) -> GrainRecord {
        let v = self.velocity(k);
        GrainRecord {
            id: self.id[k],
            x_m: self.pos[k][0],
            y_m: self.pos[k][1],
            radius_m: self.radius[k],
            vx_m_s: v[0],
            vy_m_s: v[1],
            omega_rad_s: v[2],
            mass_kg: self.mass[k],
            fixed: self.fixed[k],
        }
    }
    /// Velocity of body `k` at the current time (m/s, m/s, rad/s).
    pub fn velocity(&self, k: usize) -> [f64; 3] {
        let (u, f, m, h) = (self.vel[k], self.force[k], self.inv[k], self.half_dt);
        [
            u[0] + h * f[0] * m[0],
            u[1] + h * f[1] * m[1],
            u[2] + h * f[2] * m[2],
        ]
    }
    /// All bodies.
    pub fn iter(&self) -> impl Iterator<Item = GrainRecord> + '_ {
        (0..self.len()).map(|k| self.get(k))
    }
    /// All bodies in increasing id order (what snapshot tables hold, so a
    /// table does not depend on the engine's internal order, which the
    /// periodic re-sort changes).
    pub fn iter_by_id(&self) -> impl Iterator<Item = GrainRecord> + '_ {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_unstable_by_key(|&k| self.id[k]);
        order.into_iter().map(|k| self.get(k))
    }
    /// Ids, internal order.
    pub fn ids(&self) -> &'a [u32] {
        self.id
    }
    /// Total force (x, y) and torque on body `k` at the last step, gravity
    /// included (N, N m).
    pub fn force(&self, k: usize) -> [f64; 3] {
        self.force[k]
    }
    /// Number of contacts (grains and walls) of body `k` at the last step.
    pub fn contacts(&self, k: usize) -> u32 {
        self.contacts[k]
    }
}

/// Bed surface profile along x on evenly spaced bins.
///
/// Surface definition: for each bin centre `x`, the top of the highest
/// small grain whose disk covers `x` (`y_i + sqrt(r_i^2 - (x - x_i)^2)`),
/// counting only grains that touch something (at least one contact with a
/// grain or a wall) or are fixed, so grains in flight (ejecta) do not make
/// spikes (grains frozen by the active zone count as resting). Big bodies
/// (the wheel) are excluded, and so are grains whose centre lies above a
/// big body's centre within its horizontal extent: they ride on the wheel
/// (grains land and stay on the flat top of the square wheel), they are
/// not bed. A bin no grain covers gets the floor height (0 without a
/// floor).
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Bin centres (m).
    pub x_m: Vec<f64>,
    /// Surface height (m).
    pub height_m: Vec<f64>,
}

impl Profile {
    /// Mean height (m).
    pub fn mean_m(&self) -> f64 {
        if self.height_m.is_empty() {
            return 0.0;
        }
        self.height_m.iter().sum::<f64>() / self.height_m.len() as f64
    }
}

/// When the run loop calls the observer.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputSchedule {
    /// Grain snapshots at `t = k * interval` (absolute simulated time,
    /// `t = 0` included). Default none.
    pub snapshot_interval_s: Option<f64>,
    /// Surface profiles at `t = k * interval`. Default none.
    pub profile_interval_s: Option<f64>,
    /// Profile bin width. Default 1 mm.
    pub profile_bin_m: f64,
    /// [`Observer::sample`] every this many steps (e.g. the wheel track).
    /// Default none.
    pub sample_every_steps: Option<u64>,
    /// [`Observer::progress`] every this many steps. Default 10,000.
    pub progress_every_steps: Option<u64>,
}

impl Default for OutputSchedule {
    fn default() -> Self {
        OutputSchedule {
            snapshot_interval_s: None,
            profile_interval_s: None,
            profile_bin_m: 1.0e-3,
            sample_every_steps: None,
            progress_every_steps: Some(10_000),
        }
    }
}

/// Receives the output of [`crate::Simulation::run`]. Every method has a
/// do-nothing default.
pub trait Observer {
    /// A grain snapshot at a scheduled time.
    fn snapshot(&mut self, _t_s: f64, _grains: &GrainView<'_>) {}
    /// A surface profile at a scheduled time.
    fn profile(&mut self, _t_s: f64, _profile: &Profile) {}
    /// Called every `sample_every_steps` steps.
    fn sample(&mut self, _t_s: f64, _step: u64, _grains: &GrainView<'_>) {}
    /// Called every `progress_every_steps` steps and at the end.
    fn progress(&mut self, _t_s: f64, _steps_done: u64, _steps_total: u64) {}
    /// The checkpoint hook: called with the state at the failing step just
    /// before `run` returns a blow-up error.
    fn blowup(&mut self, _state: &State, _error: &DemError) {}
}

/// An observer that ignores everything.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// An observer that keeps everything in memory (tests, small runs).
#[derive(Debug, Default, Clone)]
pub struct Recorder {
    /// `(t_s, grains)` per snapshot, grains in id order.
    pub snapshots: Vec<(f64, Vec<GrainRecord>)>,
    /// `(t_s, profile)` per profile.
    pub profiles: Vec<(f64, Profile)>,
    /// State handed to the checkpoint hook, if a blow-up happened.
    pub blowup_state: Option<State>,
}

impl Observer for Recorder {
    fn snapshot(&mut self, t_s: f64, grains: &GrainView<'_>) {
        self.snapshots.push((t_s, grains.iter_by_id().collect()));
    }
    fn profile(&mut self, t_s: f64, profile: &Profile) {
        self.profiles.push((t_s, profile.clone()));
    }
    fn blowup(&mut self, state: &State, _error: &DemError) {
        self.blowup_state = Some(state.clone());
    }
}

/// Writes a checkpoint file when the run blows up (wrap another observer).
#[derive(Debug)]
pub struct CheckpointOnBlowup<O> {
    /// The wrapped observer.
    pub inner: O,
    /// Where to write.
    pub path: std::path::PathBuf,
    /// The write error, if writing the checkpoint failed.
    pub write_error: Option<DemError>,
}

impl<O: Observer> Observer for CheckpointOnBlowup<O> {
    fn snapshot(&mut self, t_s: f64, grains: &GrainView<'_>) {
        self.inner.snapshot(t_s, grains);
    }
    fn profile(&mut self, t_s: f64, profile: &Profile) {
        self.inner.profile(t_s, profile);
    }
    fn sample(&mut self, t_s: f64, step: u64, grains: &GrainView<'_>) {
        self.inner.sample(t_s, step, grains);
    }
    fn progress(&mut self, t_s: f64, done: u64, total: u64) {
        self.inner.progress(t_s, done, total);
    }
    fn blowup(&mut self, state: &State, error: &DemError) {
        if let Err(e) = state.write_checkpoint(&self.path) {
            self.write_error = Some(e);
        }
        self.inner.blowup(state, error);
    }
}

/// Computes the surface profile (see [`Profile`]) of the bodies in `g`;
/// only bodies `[0, n_small)` are considered, less those carried by a big
/// body (`carriers`: its centre x, y and horizontal half-extent).
///
/// The profile is sampled at `x_k = (k + offset) L / n`, `n` points:
/// `offset = 0.5` gives bin centres, `offset = 0` the even grid from 0.
pub(crate) fn surface_profile(
    g: &GrainView<'_>,
    n_small: usize,
    carriers: &[[f64; 3]],
    length_m: f64,
    n: usize,
    offset: f64,
    base_y: f64,
) -> Profile {
    let n = n.max(1);
    let w = length_m / n as f64;
    let x_m: Vec<f64> = (0..n).map(|k| (k as f64 + offset) * w).collect();
    let mut h = vec![f64::NEG_INFINITY; n];
    for k in 0..n_small.min(g.len()) {
        // Frozen grains (active zone) are at rest on the bed by definition.
        if g.contacts[k] == 0 && !g.fixed[k] && !g.frozen[k] {
            continue;
        }
        let [x, y] = g.pos[k];
        let r = g.radius[k];
        if !(x.is_finite() && y.is_finite()) {
            continue;
        }
        let half = 0.5 * length_m;
        if carriers
            .iter()
            .any(|c| y > c[1] && min_image(x - c[0], length_m, half).abs() < c[2])
        {
            continue;
        }
        let b0 = ((x - r) / w - offset).ceil() as i64;
        let b1 = ((x + r) / w - offset).floor() as i64;
        for b in b0..=b1 {
            let xc = (b as f64 + offset) * w;
            let dx = xc - x;
            let s = r * r - dx * dx;
            if s < 0.0 {
                continue;
            }
            let top = y + s.sqrt();
            let idx = b.rem_euclid(n as i64) as usize;
            if top > h[idx] {
                h[idx] = top;
            }
        }
    }
    for v in &mut h {
        if *v == f64::NEG_INFINITY {
            *v = base_y;
        }
    }
    Profile { x_m, height_m: h }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use crate::{DemParams, GrainInit, Simulation};

    #[test]
    fn profile_is_the_top_of_resting_grains_and_ignores_flying_ones() {
        let mut p = DemParams::default();
        p.sim.length_m = 0.1;
        p.sim.force_dt = true;
        let r = 4e-3;
        let g = [
            // Resting on the floor (touching it) at x = 0.02.
            GrainInit {
                x_m: 0.02,
                y_m: r - 1e-7,
                radius_m: r,
                ..GrainInit::default()
            },
            // Flying at x = 0.06: not part of the surface.
            GrainInit {
                x_m: 0.06,
                y_m: 0.05,
                radius_m: r,
                ..GrainInit::default()
            },
            // Resting across the periodic seam.
            GrainInit {
                x_m: 0.099,
                y_m: r - 1e-7,
                radius_m: r,
                ..GrainInit::default()
            },
        ];
        let sim = Simulation::new(&g, &p).unwrap();
        let prof = sim.surface_profile(1e-3);
        assert_eq!(prof.x_m.len(), 100);
        let at = |x: f64| prof.height_m[(x / 1e-3) as usize];
        let expect = (r - 1e-7) + (r * r - 0.0005f64.powi(2)).sqrt();
        assert!((at(0.0205) - expect).abs() < 1e-12);
        assert_eq!(at(0.0605), 0.0, "flying grain ignored");
        assert!(at(0.0015) > 0.0, "seam grain covers x = 1.5 mm");
        assert!(at(0.0985) > 0.0);
        assert!((at(0.0995) - expect).abs() < 1e-9);
    }
}
