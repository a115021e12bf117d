//! Parameters as plain structs; every default is the paper's (Taberlet,
//! Morris & McElwaine, PRL 2007) unless stated otherwise.

use crate::error::DemError;
use crate::timestep::TimeStep;

/// Measured stability limit on `dt / t_c` (see the `dem_timestep` example
/// and the crate docs): a time step above `MAX_STABLE_DT_OVER_TC * t_c` is
/// refused unless [`SimParams::force_dt`] is set.
pub const MAX_STABLE_DT_OVER_TC: f64 = 0.28;

/// Grain population.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainParams {
    /// Mean grain diameter. Default 8 mm.
    pub diameter_m: f64,
    /// Half-width of the uniform diameter distribution, relative to the mean:
    /// diameters are uniform in `d (1 - s, 1 + s)`. Default 0.2 (+-20 %).
    pub size_spread: f64,
    /// Mass per unit area of a disk (fixed 2D density, so mass grows with
    /// d^2). Default `0.16 g / (pi (4 mm)^2)` = 3.183 kg/m^2, i.e. 0.16 g
    /// for an 8 mm grain.
    pub areal_density_kg_m2: f64,
}

/// 0.16 g spread over an 8 mm disk.
pub const PAPER_AREAL_DENSITY_KG_M2: f64 = 0.16e-3 / (std::f64::consts::PI * 4.0e-3 * 4.0e-3);

impl Default for GrainParams {
    fn default() -> Self {
        GrainParams {
            diameter_m: 8.0e-3,
            size_spread: 0.2,
            areal_density_kg_m2: PAPER_AREAL_DENSITY_KG_M2,
        }
    }
}

impl GrainParams {
    /// Mass of a disk of this diameter: `0.16 g (d / 8 mm)^2` with defaults.
    pub fn mass_of_diameter(&self, d_m: f64) -> f64 {
        self.areal_density_kg_m2 * std::f64::consts::PI * 0.25 * d_m * d_m
    }
}

/// Contact law.
///
/// Normal: linear spring-dashpot, `F_n = k_n delta + c_ij v_n` with
/// `c_ij = 2 sqrt(m_ij k_n) (-ln e) / sqrt(pi^2 + ln^2 e)`, `m_ij` the
/// reduced mass of the pair (the grain's mass against a wall or a fixed
/// grain), so every pair rebounds with the same `e`.
///
/// Tangential: Cundall-Strack spring on the accumulated slip `xi`,
/// `F_t = -k_t xi`, capped at `mu |F_n|` (the spring is reset to the cap
/// when sliding). No tangential dashpot.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactParams {
    /// Normal stiffness. Default 40 kN/m.
    pub k_n_n_m: f64,
    /// Normal restitution coefficient, in (0, 1]. Default 0.5.
    pub restitution: f64,
    /// Coulomb friction coefficient (grain-grain and grain-wall). Default 0.3.
    pub friction: f64,
    /// `k_t / k_n`. Default 2/7: the classic Cundall-Strack choice that makes
    /// the tangential and normal contact frequencies equal for spheres
    /// (`I = 2/5 m r^2`); it is also LAMMPS's `gran/hooke/history` default
    /// `Kt = 2/7 Kn`, which keeps the LAMMPS comparison one-to-one. (For
    /// disks, `I = 1/2 m r^2`, equal frequencies would need 1/3; the 15 %
    /// difference changes no result we measure.)
    pub k_t_over_k_n: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        ContactParams {
            k_n_n_m: 40.0e3,
            restitution: 0.5,
            friction: 0.3,
            k_t_over_k_n: 2.0 / 7.0,
        }
    }
}

impl ContactParams {
    /// `2 (-ln e) / sqrt(pi^2 + ln^2 e)`: the dashpot is `c = this * sqrt(m k_n)`.
    pub fn damping_factor(&self) -> f64 {
        let l = self.restitution.ln();
        2.0 * (-l) / (std::f64::consts::PI.powi(2) + l * l).sqrt()
    }

    /// Normal dashpot coefficient (kg/s) of a pair of reduced mass `m_eff_kg`.
    pub fn damping_coefficient(&self, m_eff_kg: f64) -> f64 {
        self.damping_factor() * (m_eff_kg * self.k_n_n_m).sqrt()
    }

    /// Collision time of a pair of reduced mass `m_eff_kg`:
    /// `t_c = pi / sqrt(k_n / m - c^2 / (4 m^2))`.
    pub fn collision_time_s(&self, m_eff_kg: f64) -> f64 {
        let c = self.damping_coefficient(m_eff_kg);
        let w2 = self.k_n_n_m / m_eff_kg - c * c / (4.0 * m_eff_kg * m_eff_kg);
        std::f64::consts::PI / w2.sqrt()
    }

    pub(crate) fn validate(&self) -> Result<(), DemError> {
        let bad = |name, value, reason| {
            Err(DemError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(self.k_n_n_m > 0.0 && self.k_n_n_m.is_finite()) {
            return bad("k_n_n_m", self.k_n_n_m, "must be positive and finite");
        }
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return bad("restitution", self.restitution, "must be in (0, 1]");
        }
        if !(self.friction >= 0.0 && self.friction.is_finite()) {
            return bad("friction", self.friction, "must be >= 0 and finite");
        }
        if !(self.k_t_over_k_n > 0.0 && self.k_t_over_k_n.is_finite()) {
            return bad("k_t_over_k_n", self.k_t_over_k_n, "must be positive");
        }
        Ok(())
    }
}

/// The floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Floor {
    /// No floor.
    None,
    /// A flat frictional wall (same `k_n`, `e`, `mu` as grain contacts) at
    /// height `y_m`; grains live above it.
    Flat {
        /// Wall height.
        y_m: f64,
    },
}

/// Blow-up detection.
#[derive(Debug, Clone, PartialEq)]
pub struct BlowUpParams {
    /// Largest allowed overlap divided by the smaller radius of a pair
    /// (checked every step). Default 0.3.
    pub max_overlap_fraction: f64,
    /// Kinetic energy and finiteness are checked every this many steps, so a
    /// blow-up stops the run within this many steps. Default 10.
    pub check_interval_steps: u64,
    /// A kinetic-energy spike is `KE_now > factor * (KE_last_check + KE_floor)`.
    /// Default 10.
    pub ke_spike_factor: f64,
    /// `KE_floor = N * ke_floor_per_grain_j`. Default `None`: the energy to
    /// lift every grain by one mean diameter (`m g d`, or `m d^2/s^2 * 10`
    /// without gravity).
    pub ke_floor_per_grain_j: Option<f64>,
}

impl Default for BlowUpParams {
    fn default() -> Self {
        BlowUpParams {
            max_overlap_fraction: 0.3,
            check_interval_steps: 10,
            ke_spike_factor: 10.0,
            ke_floor_per_grain_j: None,
        }
    }
}

/// Scene-level simulation parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct SimParams {
    /// Periodic length in x. Required (no default is meaningful); the
    /// `Default` value 0.1 m is a placeholder for tiny tests.
    pub length_m: f64,
    /// Gravity vector. Default (0, -9.81) m/s^2. Tilt it to model a slope.
    pub gravity_m_s2: [f64; 2],
    /// The floor. Default a flat wall at y = 0.
    pub floor: Floor,
    /// Optional flat frictional ceiling at this height. Default none.
    pub ceiling_y_m: Option<f64>,
    /// How the time step is chosen ([`TimeStep`]). Default: the largest
    /// step whose predicted restitution error (the error law in
    /// `timestep`, for the lightest pair, the worst) is at most 0.5 %:
    /// `t_c / 31.9` at the default `e = 0.5`.
    pub time_step: TimeStep,
    /// Accept a time step above the measured stability limit. Default false.
    pub force_dt: bool,
    /// Verlet skin; the neighbour list is rebuilt when some body moved more
    /// than half of it. Default `None` = 0.25 mean grain diameter.
    pub skin_m: Option<f64>,
    /// Skin of the contact list that the force pass runs over, taken from
    /// the Verlet list (see `neighbour`): it is refreshed when some body
    /// moved more than half of it. At most `skin_m`; equal to it, the two
    /// levels are one. The forces do not depend on it, only the cost does.
    /// Default `None` = a fifth of the skin (0.05 mean grain diameter), the
    /// cheapest of 1/20, 1/10, 1/5 and 1 of it on a settled bed and a wheel
    /// pass together (the `dem_lammps` example, a wheel at 3 m/s); with the
    /// active zone, the whole skin (one level): a refresh costs O(all
    /// bodies), most of them frozen, and at 1/5 the active zone's cost per
    /// step grew 1.30x from 300 to 1500 d (`dem_washboard`) against 1.19x.
    pub contact_skin_m: Option<f64>,
    /// Bodies larger than this times the median radius (a wheel) are kept out
    /// of the cell grid and tested against grains directly. Default 2.
    pub big_body_radius_factor: f64,
    /// Viscous drag rate on every free body (force `-b m v`, torque
    /// `-b I omega`), used only to settle beds quickly. Default 0.
    pub background_damping_1_s: f64,
    /// Worker threads for the force and integration stages; 0 = rayon's
    /// global pool, 1 = everything on the calling thread. Results do not
    /// depend on this (deterministic reductions). Default 0.
    pub threads: usize,
    /// Below this many bodies everything runs on the calling thread.
    /// Default 4096.
    pub parallel_threshold: usize,
    /// Blow-up detection.
    pub blowup: BlowUpParams,
    /// Active-zone integration (level 2 of the model hierarchy): only
    /// grains near a big body (the wheel) or still moving are integrated.
    /// Default `None`: every grain is integrated (the full DEM).
    pub active_zone: Option<ActiveZoneParams>,
    /// Every this many steps (when the step number is a multiple of it,
    /// so a resumed run re-sorts at the same steps), the small grains are
    /// re-sorted into cell order (by cell column, then height) if they
    /// have drifted out of it, and the neighbour list is rebuilt; ids, the
    /// tangential history and the big bodies (kept last) follow. 0 = never
    /// (the order stays the one made at construction). Default 10,000: a
    /// re-sort costs about one rebuild from scratch plus a sort (tens of
    /// steps' worth at most), under 0.1 % of the steps in between, and in
    /// 10,000 steps (44 ms with the paper's grains at the default step) a
    /// grain flowing at 0.3 m/s moves under two diameters, too little to
    /// lose locality. Re-sorting
    /// changes the summation order, so a run with it agrees with one
    /// without to rounding, not bitwise, once the order has changed.
    pub resort_interval_steps: u64,
}

/// Active-zone integration: a pipeline stage run every
/// `update_interval_steps` steps (at fixed step numbers, so checkpoint and
/// resume stay bit-identical), before the neighbour search, that freezes grains far from the wheel and at rest, and releases them
/// when the wheel's window reaches them again.
///
/// A grain is *active* when its centre lies within `half_width_diameters`
/// mean diameters (along x, periodic) of a big body's centre, or when it is
/// already active and its speed is above `speed_threshold_m_s`; otherwise
/// it is *frozen*: zero velocity, zero inverse mass, not integrated. Frozen
/// grains still act as obstacles: pairs of an active and a frozen grain are
/// listed and computed (the frozen side as immovable, like a fixed grain),
/// pairs of two frozen (or fixed) grains are not. Blocks of 256 rows with
/// no active grain and no listed pair are skipped by the integration pass,
/// whole force chunks made of such blocks by the force pass, and frozen
/// rows without pairs inside the chunks it processes; the neighbour search
/// skips the cell search of frozen grains with no mobile grain in the
/// neighbouring cell columns. So the cost per step follows the active
/// grains, not the box length (the rebuild still visits every grain,
/// amortised over the rebuild interval: measured 1.19x from 300 to 1500 d,
/// `examples/dem_washboard.rs`).
///
/// What is lost: the slow creep of a frozen grain, the tangential history
/// between two frozen grains (dropped: such pairs are not listed; springs
/// restart from zero when the pair is active again) and the weight
/// transfer through frozen grains (they carry forces but never move).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveZoneParams {
    /// Half-width of the window around each big body, in mean grain
    /// diameters. Default 25 (two wheel diameters of 12.5 d): the bed
    /// ahead of the wheel is pushed up to about one wheel diameter in front
    /// of its centre, and the grains it throws or leaves behind stay active
    /// through the speed test, so the window needs no long tail.
    pub half_width_diameters: f64,
    /// Speed below which a grain outside the window is frozen. Default
    /// 5 mm/s: about 2 % of `sqrt(g d)` for 8 mm grains, the speed scale of
    /// grains the wheel moves; a grain at 5 mm/s moves a thousandth of a
    /// diameter in the rebuild interval, i.e. it is creeping, not flowing.
    pub speed_threshold_m_s: f64,
    /// The active set is refreshed every this many steps (when the step
    /// number is a multiple of it). Default 100: the wheel moves about
    /// 1.1 mm (a seventh of a diameter) in 100 steps at 3 m/s with the
    /// paper's grains at the default time step (0.7 mm at `t_c / 50`), and
    /// the refresh (one pass over the grains) costs about one percent of
    /// the steps in between.
    pub update_interval_steps: u64,
}

impl Default for ActiveZoneParams {
    fn default() -> Self {
        ActiveZoneParams {
            half_width_diameters: 25.0,
            speed_threshold_m_s: 5.0e-3,
            update_interval_steps: 100,
        }
    }
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            length_m: 0.1,
            gravity_m_s2: [0.0, -9.81],
            floor: Floor::Flat { y_m: 0.0 },
            ceiling_y_m: None,
            time_step: TimeStep::default(),
            force_dt: false,
            skin_m: None,
            contact_skin_m: None,
            big_body_radius_factor: 2.0,
            background_damping_1_s: 0.0,
            threads: 0,
            parallel_threshold: 4096,
            blowup: BlowUpParams::default(),
            active_zone: None,
            resort_interval_steps: 10_000,
        }
    }
}
