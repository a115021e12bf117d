//! 2D soft-disk DEM engine for washboard-road scenes.
//!
//! Disks translate and rotate in a box periodic in x (length `L`), under
//! gravity, above an optional flat frictional floor (and below an optional
//! ceiling), among optional fixed grains, with optional big bodies (the
//! wheel: a disk 12.5 grain diameters across, with an imposed horizontal
//! velocity, free vertically and in rotation; or the paper's non-rotating
//! square, [`GrainInit::square`], whose contact geometry is in the `square`
//! module). The reference is Taberlet,
//! Morris and McElwaine, PRL 2007.
//!
//! # Units and conventions
//!
//! SI throughout (m, s, kg, N, rad). `x` runs along the periodic bed in
//! `[0, L)`, `y` up; angles and angular velocities are counter-clockwise.
//! Every body has an id: its index in the initial list ([`GrainInit`]);
//! the engine reorders bodies internally for memory locality and reports
//! ids everywhere.
//!
//! # Model (defaults are the paper's: [`GrainParams`], [`ContactParams`])
//!
//! - grains: mean diameter 8 mm, uniform +-20 %, fixed areal density so
//!   `m = 0.16 g (d / 8 mm)^2`; disk inertia `m r^2 / 2`;
//! - normal force: linear spring-dashpot `F_n = k_n delta + c_ij v_n`,
//!   `k_n = 40 kN/m`, with the dashpot of each pair from its reduced mass,
//!   `c_ij = 2 sqrt(m_ij k_n) (-ln e)/sqrt(pi^2 + ln^2 e)`, so every pair
//!   (grain-grain, grain-wheel, grain-wall with `m_ij = m`, grain-fixed
//!   grain with `m_ij = m`) rebounds with the same `e = 0.5`; not clipped
//!   at zero, contact ends when the overlap does;
//! - tangential force: Cundall-Strack spring on the accumulated slip,
//!   `k_t = 2/7 k_n` (equal normal/tangential frequencies for spheres and
//!   LAMMPS's default, see [`ContactParams::k_t_over_k_n`]), capped at
//!   `mu |F_n|`, `mu = 0.3`; the history is keyed by pair and survives
//!   neighbour-list rebuilds;
//! - integration: velocity Verlet (stored in leapfrog form), dashpots and
//!   slip increments evaluated with the predicted full-step velocity
//!   (module docs of `integrate`);
//! - time step: by accuracy, the largest whose predicted restitution
//!   error is at most 0.5 % ([`TimeStep`], [`SimParams::time_step`]):
//!   `dt = t_c / 31.9` at `e = 0.5`, `t_c = pi / sqrt(k_n/m - c^2/(4 m^2))`
//!   of the lightest pair, the worst one; the error law, `A(e)
//!   (dt/t_c)^2`, is measured by the `dem_timestep` example for every
//!   pair type of the scenes (module `timestep`). Steps per collision or
//!   an explicit `dt` override it; [`Simulation::time_step`] reports the
//!   step, `dt / t_c` and the predicted error;
//! - neighbour search: cell grid over the grains plus a Verlet skin of
//!   0.25 d; big bodies stay out of the grid and are tested against every
//!   grain at each rebuild, so the wheel does not inflate the cells. The
//!   force pass runs over a contact list taken from the Verlet list with a
//!   fifth of the skin ([`SimParams::contact_skin_m`]), refreshed when a
//!   bound on the largest displacement exceeds half of it; the cell search
//!   is redone at a refresh when the bound since the last search exceeds
//!   half the difference of the skins. A settled bed lists 2.47 pairs a
//!   disk in the Verlet list, 2.04 in the contact list, 1.46 touching; the
//!   forces do not depend on either list's timing (module docs of
//!   `neighbour`). With the active zone, one level by default.
//!
//! # Pipeline and determinism
//!
//! A step is `integrate::kick_drift` (half kick merged with the previous
//! closing kick, drift, predicted velocity), the optional active-zone stage
//! (every `update_interval_steps`: freeze grains far from the wheel and at
//! rest, release those the window reaches; [`ActiveZoneParams`]),
//! the periodic re-sort into cell order (every `resort_interval_steps`,
//! at fixed step numbers; [`SimParams::resort_interval_steps`]),
//! `neighbour` rebuild or contact-list refresh when needed, then the fused `contact` pass (pairs, walls, drag, gravity) in
//! fixed chunks of 2,048 rows run in parallel with rayon. The summation order
//! of every force depends only on the neighbour list, never on the threads:
//! results are bit-identical for any thread count, and a run resumed from a
//! [`State`] checkpoint is bit-identical to an uninterrupted one (tests
//! `results_do_not_depend_on_thread_count`, `checkpoint_resume_is_bit_identical`).
//!
//! # Use
//!
//! ```no_run
//! use washboard_dem::*;
//! # fn main() -> Result<(), DemError> {
//! let mut p = DemParams::default();
//! p.sim.length_m = 300.0 * p.grain.diameter_m;
//! // A settled bed (or Simulation::new(&grains, &p) from a grain table).
//! let (bed, _report) = make_bed(&BedParams::default(), &p)?;
//! // Add a wheel: 12.5 d across, 1/5 of the grain density.
//! let mut grains = bed.to_grain_inits();
//! let r = 12.5 * p.grain.diameter_m / 2.0;
//! grains.push(GrainInit {
//!     x_m: 0.1,
//!     y_m: 0.3,
//!     radius_m: r,
//!     mass_kg: Some(0.2 * p.grain.mass_of_diameter(2.0 * r)),
//!     ..GrainInit::default()
//! });
//! let wheel = (grains.len() - 1) as u32;
//! let mut sim = Simulation::new(&grains, &p)?;
//! sim.set_imposed_vx(wheel, Some(2.0))?;
//! let schedule = OutputSchedule {
//!     profile_interval_s: Some(0.01),
//!     snapshot_interval_s: Some(0.1),
//!     ..OutputSchedule::default()
//! };
//! let mut out = CheckpointOnBlowup {
//!     inner: Recorder::default(),
//!     path: "blowup.ck".into(),
//!     write_error: None,
//! };
//! sim.run(1.0, &schedule, &mut out)?;
//! sim.state().write_checkpoint(std::path::Path::new("run.ck"))?;
//! # Ok(())
//! # }
//! ```
//!
//! # Washboard runs
//!
//! [`Washboard`] puts the wheel on a settled bed and runs it pass after
//! pass ([`Washboard::run_pass`]: wheel track with the bed's force on the
//! wheel, surface profile on the even grid, by default each point half a box
//! behind the wheel as the rig's laser reads it); pass
//! boundaries are step numbers, so a run continued from a [`State`]
//! written at a boundary is bit-identical. `examples/dem_washboard.rs`
//! measures the active zone and projects the paper's and the table's
//! scenes to 500 passes.
//!
//! # Blow-up detection
//!
//! Every step: an overlap above 0.3 of the smaller radius. Every 10 steps: a
//! non-finite position or velocity, or a kinetic energy more than 10 times
//! the previous check's plus a floor (`N m g d`). The run stops with
//! [`DemError::BlowUp`] naming the step and the grain, after handing the
//! state to [`Observer::blowup`] (the checkpoint hook). A time step above
//! [`MAX_STABLE_DT_OVER_TC`] `t_c` is refused unless `force_dt` is set.
//!
//! # Measured limits (this 2-core machine, shared; commands in the examples)
//!
//! `cargo run --release -p washboard-dem --example dem_timestep`:
//! restitution error (e = 0.5) 1.5e-3 at `dt = t_c/50` (1.9e-3 at worst
//! over fractional parts of `t_c/dt`, start phases and pair types, thanks
//! to the dashpot's contact-window weighting in `contact`; 2.5e-2 without
//! it), 3.9e-3 at `t_c/35`, 9.2e-3 at `t_c/20`, 3.5 % at `t_c/10` (second
//! order: worst `4.85 (dt/t_c)^2`, whatever the pair; the default
//! tolerance's `t_c/31.9` is predicted at 0.5 %, measured at worst 4.4e-3,
//! test `the_step_chosen_for_a_tolerance_meets_it_for_every_pair_type`);
//! elastic-gas energy drift 1.5e-4 at `t_c/50`, 2e-5 at `t_c/100`; a
//! settled bed is stable (comes to rest) up to `dt = t_c/3.5` and not at
//! `t_c/3` (before the weighting: up to `t_c/3`), the gas up to `t_c/2`:
//! the refusal limit is 0.28 `t_c`.
//!
//! `cargo run --release -p washboard-dem --example dem_scaling` (all
//! sizes in one process, interleaved rounds, minima): one thread, 34.7 CPU
//! ns per particle-step at 2,000 disks (a 0.8 MB working set, inside the
//! 2 MB L2 cache), 38 at 10,000, 42 at 25,000 and 49 at 200,000 (streamed
//! from memory): a spread of 1.40 against the 1.25 target (1.28 from
//! 10,000 up); 1.31-1.40 (load average 5-6) once the wall springs were
//! read as a stream and the contact counts made only when asked for, 37
//! and 49 CPU ns at 2,000 and 200,000 disks. Settled beds keep their cell order; a bed stored in random
//! order costs 1.6x (25,000) to 2.8x (200,000) more until the periodic
//! re-sort ([`SimParams::resort_interval_steps`]) restores it. Two threads
//! on the 25,000-disk bed: 1.95x one thread when the machine was otherwise
//! idle; about 1.0x when the other users kept both cores busy. The CPU
//! work per particle-step is nearly the same with two threads as with one
//! (efficiency 0.95-1.01), so the wall-clock gain is whatever free core
//! the machine has.
//!
//! `scripts/lammps/compare.sh` (25,000-disk settled bed with small random
//! velocities, 4,000 steps, one thread each, same grain table, parameters
//! converted as documented in `examples/dem_lammps.rs`): 2.3e7 against
//! 1.06e7 particle-steps per CPU second for LAMMPS (29 Sep 2021, Debian)
//! `gran/hooke/history`, ratio 2.17 (2.0-2.2 over runs on the shared
//! machine); kinetic energy within 1 % of LAMMPS's at every 1,000 steps,
//! centre-of-mass height within 0.3 um, bed height within 3 um.

#![warn(missing_docs)]

pub mod bed;
mod contact;
pub mod error;
mod integrate;
mod neighbour;
pub mod observe;
pub mod params;
pub mod rng;
mod sim;
mod square;
pub mod state;
pub mod structure;
pub mod table;
pub mod timestep;
pub mod washboard;

pub use bed::{Base, BedParams, BedReport, Placement, make_bed, place_grains, tile_grains};
pub use error::{BlowUpKind, DemError};
pub use observe::{
    CheckpointOnBlowup, GrainRecord, GrainView, NoObserver, Observer, OutputSchedule, Profile,
    Recorder,
};
pub use params::{
    ActiveZoneParams, BlowUpParams, ContactParams, Floor, GrainParams, MAX_STABLE_DT_OVER_TC,
    SimParams,
};
pub use sim::{ContactRecord, DemParams, GrainInit, RunSummary, Simulation};
pub use state::State;
pub use timestep::{
    DEFAULT_RESTITUTION_TOLERANCE, ERROR_LAW_MAX_DT_OVER_TC, ERROR_LAW_MIN_RESTITUTION, TimeStep,
    TimeStepReport, dt_over_tc_for_tolerance, restitution_error_bound,
    restitution_error_coefficient,
};
pub use washboard::{
    ForceWindow, Pass, PassOptions, ProfileTiming, Washboard, WheelParams, WheelSample, WheelShape,
    WheelVertical,
};

/// Every `#[target_feature]` copy of a hot loop is compiled with exactly
/// the features `washboard_cpu::x86_64_v3` checks for (the attribute takes
/// a literal, so the lists could drift apart).
#[cfg(test)]
#[test]
fn the_v3_copies_use_the_features_that_are_checked() {
    let attr = format!(
        "#[target_feature(enable = \"{}\")]",
        washboard_cpu::V3_FEATURES
    );
    for (file, src) in [
        ("contact.rs", include_str!("contact.rs")),
        ("integrate.rs", include_str!("integrate.rs")),
    ] {
        let copies = src.matches("#[target_feature").count();
        assert!(copies > 0, "{file} has no v3 copy");
        assert_eq!(src.matches(attr.as_str()).count(), copies, "{file}: {attr}");
    }
}
