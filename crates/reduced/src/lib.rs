//! The reduced washboard model (level 4 of the model hierarchy): a wheel
//! with vertical dynamics moving at constant horizontal speed `v` over a
//! 1D periodic sand height field `h(x)`, after the scaling model of
//! Taberlet, Morris & McElwaine, "Washboard road", PRL 2007.
//!
//! DESIGN.md suggests the reduced model in `crates/dem`; it is a crate of
//! its own so that sweeps and the emulated rig can use it without the DEM
//! engine (it depends on nothing but `thiserror`, `nalgebra` for the
//! fits' small solves, and `washboard-cpu`). The DEM enters only
//! through the calibration of its force law, done by the binary
//! (`washboard calibrate reduced`), which fits [`fit::fit_force_law`] to
//! DEM measurements.
//!
//! # The model
//!
//! - **Track**: `N` cells of width `dx = C / N` on a periodic track of
//!   length `C`; one pass of the wheel is one rotation of the table, a
//!   stretch of one continuous ride: the wheel's state carries over and
//!   no step is special, so nothing depends on where a pass starts or on
//!   absolute position (test
//!   `shifting_the_bed_and_the_start_shifts_the_whole_run`). Heights `h_i`
//!   start flat with white roughness (seeded), the wheel set down on them
//!   at x = 0 ([`Model::with_bed`] takes any bed and start cell).
//! - **Wheel**: mass `m`, lowest point at height `y`, vertical velocity
//!   `u`, gravity `g`; its lower contour is a circle of the wheel's radius
//!   (or the flat bottom of the paper's non-rotating square). It advances
//!   one cell per step, `dt = dx / v`. The penetration depth `z` is the
//!   deepest overlap of the contour with the bed,
//!   `z = max_j (h_j - contour_j) - y`.
//! - **Normal force** (paper, Eq. 1; [`ForceLaw`]): `N = 0` out of
//!   contact; `delta rho v^2 z` while the wheel rises out of the bed;
//!   `delta rho v^2 z + mu rho g z^2` while it penetrates (`dz/dt > 0`,
//!   where `dz/dt` includes the bed rising under the moving wheel). At rest
//!   in the bed the plastic term is a yield force up to `mu rho g z^2`, as
//!   Coulomb friction is, so a slow wheel is held by the bed instead of
//!   creeping into it. `m du/dt = N - m g`, semi-implicit Euler in enough
//!   substeps to resolve `sqrt(delta rho v^2 / m)`.
//! - **Sand flux** (paper: "roughly proportional to `z v`"): under the
//!   wheel each cell with local overlap `z_j > 0` sends `q_j = c z_j v
//!   f(slope)` forward to the next cell; the bed follows the Exner equation
//!   in flux form, `dh/dt = -dq/dx`, upwind (Courant number `c f <= 1`).
//!   Sand is taken from the rear of the contact and put at its front: the
//!   wheel pushes a bow of sand ahead; where its penetration falls (the
//!   wheel rising, taking off) the load is left behind as a bump, where it
//!   grows (landing, digging in) a trough is dug. This phase lag between
//!   flux and force, opened by the wheel's bounce, is the paper's
//!   mechanism of the instability. `f = 1 / (1 + slope / tan theta)`: the
//!   paper's flux "should diverge as the surface angle approaches the angle
//!   of repose" (capped at `1/c`).
//! - **Plow** (contact closes): the wheel cannot leave sand inside itself.
//!   After each step, sand standing above the rim at and behind the axle
//!   is cut down to the rim and poured ahead of the wheel's contact at the
//!   angle of repose, the bow it pushes. So the bed the wheel leaves is
//!   at most its lowest point (test
//!   `the_wheel_never_ends_a_step_inside_the_bed_it_leaves`); ahead of the
//!   axle the overlap with the rim is the penetration `z` of the force
//!   law. Of the sand the wheel penetrates, `c` of it moves with the flux
//!   above and the rest with the plow: on a flat bed the wheel rides at
//!   the bed's level, pushing its bow.
//! - **Avalanches**: any slope steeper than the angle of repose `theta`
//!   relaxes (half the excess of a pair moves from the high cell to the
//!   low one): under the wheel in two sweeps each step, and behind it, as
//!   each cell leaves the footprint, until no slope exceeds `tan theta`
//!   by more than a part in 10^3 (within a budget of moves per step; no
//!   sand slides into the wheel).
//! - **Profile**: a pass records each cell as the wheel's lowest point
//!   leaves it ([`PassRecord::height_m`]), as the rig's profiler records a
//!   rotation; [`PassRecord::bed_m`] is the bed at the end of the pass.
//!
//! Sand is only moved: the total volume is conserved to rounding over any
//! number of passes (test `sand_is_moved_not_created`). The run is a pure
//! function of [`ReducedParams`] (seed included).
//!
//! # Coefficients
//!
//! `delta` and `mu` are dimensionless, so a fit on the DEM's bed (2D
//! density of its disks) carries over to the rig's sand (3D density times
//! wheel width). `washboard calibrate reduced` measures the lift on the
//! DEM wheel dragged at imposed depths and speeds and fits them ([`fit`]);
//! with its default grid both come out positive but the fit is refused
//! (rms relative residual 0.61, `docs/reduced_calibration.log`): the DEM
//! lift grows with speed but barely with depth at depths of a quarter of
//! a grain to two grains, which Eq. 1 does not describe. The defaults of
//! [`ForceLaw`] are therefore our choice, not a calibration;
//! `c`, the flux coefficient, is not calibrated either.
//!
//! # Use
//!
//! ```
//! use std::ops::ControlFlow;
//! use washboard_reduced::{Model, PassRecord, ReducedParams};
//! let params = ReducedParams { cells: 512, wheel_samples: 128, ..ReducedParams::default() };
//! let mut model = Model::new(&params)?;
//! let mut amplitude = Vec::new();
//! model.run(5, &mut |p: &PassRecord<'_>| {
//!     let (lo, hi) = p.height_m.iter().fold((f64::MAX, f64::MIN), |(a, b), &h| (a.min(h), b.max(h)));
//!     amplitude.push(hi - lo);
//!     ControlFlow::Continue(())
//! });
//! assert_eq!(amplitude.len(), 5);
//! # Ok::<(), washboard_reduced::ReducedError>(())
//! ```

pub mod fit;
mod model;
mod params;
mod rng;

pub use fit::{
    ForceFit, ForceRow, ForceSample, PowerLawFit, ResidualsBy, fit_force_law, fit_force_rows,
    fit_power_law, log_log_slope, residuals_by_speed_and_depth,
};
pub use model::{
    Kernel, Model, PassObserver, PassRecord, RunSummary, WheelTrack, relax_periodic,
    relax_periodic_from,
};
pub use params::{ForceLaw, ReducedParams, WheelShape};

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum ReducedError {
    /// A parameter out of range.
    #[error("reduced model parameter `{field}` = {value} is out of range: must be {must}")]
    InvalidParameter {
        field: &'static str,
        value: f64,
        must: &'static str,
    },
    /// The force-law fit could not be made.
    #[error("force-law fit: {0}")]
    Fit(String),
    /// The power law through the measurements could not be fitted.
    #[error("power-law fit: {0}")]
    PowerLaw(String),
}

impl ReducedError {
    fn invalid(field: &'static str, value: f64, must: &'static str) -> ReducedError {
        ReducedError::InvalidParameter { field, value, must }
    }
}

#[cfg(test)]
mod tests;
