//! Typed errors of the engine.

use std::path::PathBuf;

/// What kind of blow-up stopped a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BlowUpKind {
    /// A position or velocity became NaN or infinite.
    NonFinite,
    /// Two bodies (or a body and a wall) overlap by more than the allowed
    /// fraction of the smaller radius; the value is the measured fraction.
    Overlap {
        /// Overlap divided by the smaller radius of the pair.
        fraction: f64,
    },
    /// The total kinetic energy grew by more than the allowed factor
    /// between two checks; the value is the measured ratio.
    KineticEnergySpike {
        /// `KE_now / (KE_before + KE_floor)`.
        ratio: f64,
    },
}

impl std::fmt::Display for BlowUpKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BlowUpKind::NonFinite => write!(f, "non-finite position or velocity"),
            BlowUpKind::Overlap { fraction } => {
                write!(f, "overlap of {fraction:.3} of the smaller radius")
            }
            BlowUpKind::KineticEnergySpike { ratio } => {
                write!(f, "kinetic energy grew {ratio:.3e}-fold between checks")
            }
        }
    }
}

/// Errors of the DEM crate.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A parameter is out of its valid range.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Field name, as in the parameter struct.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// A grain of the initial list is unusable.
    #[error("grain {index}: field `{field}` = {value}: {reason}")]
    InvalidGrain {
        /// Index in the list handed to the constructor (= the grain id).
        index: usize,
        /// Field name of [`crate::GrainInit`].
        field: &'static str,
        /// The offending value.
        value: f64,
        /// Why it is refused.
        reason: &'static str,
    },
    /// The time step exceeds the measured stability limit and `force_dt`
    /// was not set.
    #[error(
        "time step {dt_s:.3e} s is {ratio:.3} t_c, above the measured stability limit \
         {limit:.3} t_c (t_c = {t_c_s:.3e} s); set `force_dt` to run anyway"
    )]
    TimeStepTooLarge {
        /// Requested time step.
        dt_s: f64,
        /// Collision time of the lightest pair.
        t_c_s: f64,
        /// `dt_s / t_c_s`.
        ratio: f64,
        /// The limit on `dt / t_c`.
        limit: f64,
    },
    /// The run blew up; the run loop called the observer's checkpoint hook
    /// before returning this.
    #[error("blow-up at step {step} (t = {t_s:.6e} s), grain {grain_id}: {kind}")]
    BlowUp {
        /// Step number (counted from the start of the simulation).
        step: u64,
        /// Simulated time.
        t_s: f64,
        /// Id of the grain (index in the initial list).
        grain_id: u32,
        /// What was detected.
        kind: BlowUpKind,
    },
    /// The bodies spread over a region too tall for the cell grid
    /// (a grain escaped far from the others).
    #[error("grain {grain_id} at y = {y_m:.3e} m is too far from the bed for the cell grid")]
    Escaped {
        /// Id of the highest or lowest grain.
        grain_id: u32,
        /// Its height.
        y_m: f64,
    },
    /// Bed making could not reach the requested state.
    #[error("bed making: {0}")]
    Bed(String),
    /// Reading or writing a checkpoint or table failed. The OS error is
    /// in the message and not returned as `source()` (a printed chain
    /// would repeat it).
    #[error("{path}: {error}")]
    Io {
        /// File concerned.
        path: PathBuf,
        /// Underlying error.
        error: std::io::Error,
    },
    /// A checkpoint file is malformed.
    #[error("{path}: malformed checkpoint: {reason}")]
    Checkpoint {
        /// File concerned.
        path: PathBuf,
        /// What was wrong.
        reason: String,
    },
    /// A grain table is malformed.
    #[error("{path}, line {line}: {reason}")]
    Table {
        /// File concerned.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong (names the column).
        reason: String,
    },
    /// An unknown grain id was passed.
    #[error("no grain with id {0}")]
    UnknownGrain(u32),
}
