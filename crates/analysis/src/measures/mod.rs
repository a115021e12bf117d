//! The physics measures of a run and of a scan that need no pattern to be
//! detected: the bed's roughness, the modes of a periodic box, the
//! wheel's flights, and the fits that turn a scan into a law or an onset.
//! The drift of the bed over several passes, by the same smoothing, is
//! [`crate::drift::lagged_drift`].
//!
//! - [`roughness`]: rms about the mean, raw and smoothed (a 40 mm periodic
//!   running mean, [`Smoothing`]), and when the smoothed rms starts to
//!   grow ([`roughness_growth`]);
//! - [`modes`]: mean mode amplitudes of the smoothed bed over passes, the
//!   strongest long mode, the modes close behind it and the power-weighted
//!   centroid ([`ModeSpectrum`]), the spectral wavelength of one pass;
//! - [`flights`]: the wheel's flights from its contact flag, and their
//!   mean, median and length-weighted mean over a window of passes;
//! - [`fits`]: least-squares line, line through the origin, power law and
//!   hinge (the onset fit behind [`crate::fit_critical_speed`]);
//! - [`tail`]: all of the above over a session's last rotations, in one call;
//! - [`levels`]: a level of the model hierarchy against the level above,
//!   on the late patterned means of the ripple metrics.
//!
//! Heights and lengths are metres; a pass is one traversal of a periodic
//! box or one rotation of the table, profiles sampled evenly on it as in
//! [`crate::Profile`]. Nothing here panics on bad input: what is undefined
//! is `None`.

pub mod fits;
pub mod flights;
pub mod levels;
pub mod modes;
pub mod roughness;
pub mod tail;

pub use fits::{
    HingeFit, LineFit, PowerLawFit, ProportionalFit, fit_hinge, fit_line, fit_power_law,
    fit_proportional,
};
pub use flights::{Flight, FlightSummary, flight_summary, wheel_flights};
pub use levels::{LevelErrors, PassMetrics, PatternMeans, late_pattern_means, level_errors};
pub use modes::{LongModes, Mode, ModeParams, ModeSpectrum, spectral_wavelength_m};
pub use roughness::{
    GrowthParams, RoughnessGrowth, Smoothing, bed_rms_m, roughness_growth, smoothed_profile_m,
    smoothed_rms_m, window_median,
};
pub use tail::{TailInput, TailMeasures, tail_measures};
