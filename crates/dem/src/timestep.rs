//! The time step: chosen by accuracy, from the engine's own error law.
//!
//! # The error law
//!
//! The relative error of the normal restitution of a binary collision,
//! worst over where between two steps the contact starts and over the
//! fractional part of `t_c / dt` (a polydisperse bed meets every one), is
//! second order in `dt / t_c`:
//!
//! ```text
//! |e_measured - e| / e  <=  A(e) (dt / t_c)^2,      dt <= t_c / 10,
//! ```
//!
//! `t_c` the collision time of the pair ([`crate::ContactParams::collision_time_s`]
//! of its reduced mass). `A(e)` is measured by the `dem_timestep` example
//! (`cargo run --release -p washboard-dem --example dem_timestep -- --law`):
//! the worst of 8 fractional parts of `t_c / dt` times 4 start phases at
//! `dt / t_c` = 1/200, 1/100, 1/50, 1/35, 1/25, 1/20 and 1/10, for six pair
//! types (free disks of mass ratio 1, 5 and 31.25, the disk wheel's; a
//! fixed disk, which is also how a grain frozen by the active zone acts;
//! the flat floor; a face of the square wheel), divided by `(dt / t_c)^2`.
//! Measured (largest over pair types and steps):
//!
//! | e | 0.05 | 0.1 | 0.15 | 0.2 | 0.3 | 0.5 | 0.7 | 0.9 | 1.0 |
//! | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |
//! | measured | 21.7 | 18.0 | 14.5 | 11.7 | 8.3 | 4.85 | 2.9 | 1.7 | 1.2 |
//! | `A(e)` | 23 | 19 | 15.5 | 12.5 | 8.8 | 5.1 | 3.1 | 1.8 | 1.25 |
//!
//! `A(e)` is the measured value rounded up by about 5 % and interpolated
//! linearly in `e` between the columns, which overestimates between them
//! (the measured `A` is convex in `e`; the example's law table checks
//! intermediate values against the interpolation).
//!
//! **The pair does not matter.** At a given `dt / t_c` of the pair, the six
//! pair types agree within the scatter of the phase sweep (a head-on
//! contact is the same damped oscillator in the relative coordinate,
//! whatever the masses, since the dashpot is set from the pair's reduced
//! mass). What differs between pairs is `t_c`: it grows with the reduced
//! mass, so at one `dt` the lightest pair (the two lightest bodies, whose
//! `t_c` the engine takes) has the largest `dt / t_c` and the largest
//! error; grain-wheel pairs (reduced mass about the grain's) and
//! grain-floor or grain-fixed-grain pairs (the grain's mass) have `t_c`
//! about `sqrt(2)` longer than an equal grain pair and half its error. The
//! step is chosen for the lightest pair, so it holds for every pair.
//!
//! **Where it holds.** Up to `t_c / 10` for `0.05 <= e <= 1`; at `e = 0.1`
//! the coefficient is 14-17 up to `t_c / 6.5` but 32-60 from `t_c / 5`;
//! at `e = 0.02` it is not even second order (6 at `t_c / 200`, 15 at
//! `t_c / 20`, 600 at `t_c / 8`), so restitutions below 0.05 have no law
//! and need an explicit step. The law is for the normal restitution of a
//! head-on contact; the tangential spring has a period of the same order
//! (`k_t = 2/7 k_n`), and energy errors of a gas are in the example.

use crate::error::DemError;
use crate::params::MAX_STABLE_DT_OVER_TC;

/// Default tolerance on the relative restitution error of the lightest
/// pair: 0.5 %, which the error law meets at `dt = t_c / 31.9` for the
/// paper's `e = 0.5`.
pub const DEFAULT_RESTITUTION_TOLERANCE: f64 = 0.005;

/// The error law is measured up to this `dt / t_c` (see the module docs);
/// a tolerance never picks a larger step.
pub const ERROR_LAW_MAX_DT_OVER_TC: f64 = 0.1;

/// The error law is measured down to this restitution (see the module
/// docs).
pub const ERROR_LAW_MIN_RESTITUTION: f64 = 0.05;

/// `(e, A(e))`, the measured coefficient rounded up (module docs).
const ERROR_LAW: [(f64, f64); 9] = [
    (0.05, 23.0),
    (0.1, 19.0),
    (0.15, 15.5),
    (0.2, 12.5),
    (0.3, 8.8),
    (0.5, 5.1),
    (0.7, 3.1),
    (0.9, 1.8),
    (1.0, 1.25),
];

/// `A(e)` of the error law (module docs): the worst relative restitution
/// error is at most `A(e) (dt / t_c)^2`. `None` outside the measured
/// range of `e`, `[0.05, 1]`.
pub fn restitution_error_coefficient(restitution: f64) -> Option<f64> {
    let e = restitution;
    if !(ERROR_LAW_MIN_RESTITUTION..=1.0).contains(&e) {
        return None;
    }
    ERROR_LAW.windows(2).find_map(|w| {
        let ((e0, a0), (e1, a1)) = (w[0], w[1]);
        (e <= e1).then(|| a0 + (a1 - a0) * (e - e0) / (e1 - e0))
    })
}

/// The error law's bound on the relative restitution error of a pair at
/// `dt_over_tc` (its own `t_c`). `None` outside the law's range
/// (`dt_over_tc` above [`ERROR_LAW_MAX_DT_OVER_TC`], `e` below
/// [`ERROR_LAW_MIN_RESTITUTION`]).
pub fn restitution_error_bound(dt_over_tc: f64, restitution: f64) -> Option<f64> {
    if !(dt_over_tc > 0.0 && dt_over_tc <= ERROR_LAW_MAX_DT_OVER_TC) {
        return None;
    }
    restitution_error_coefficient(restitution).map(|a| a * dt_over_tc * dt_over_tc)
}

/// The largest `dt / t_c` whose predicted restitution error meets
/// `tolerance` (relative): `sqrt(tolerance / A(e))`, capped at
/// [`ERROR_LAW_MAX_DT_OVER_TC`] (and so below the stability limit
/// [`MAX_STABLE_DT_OVER_TC`]).
pub fn dt_over_tc_for_tolerance(tolerance: f64, restitution: f64) -> Result<f64, DemError> {
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(DemError::InvalidParameter {
            name: "restitution_tolerance",
            value: tolerance,
            reason: "must be positive and finite",
        });
    }
    let a = restitution_error_coefficient(restitution).ok_or(DemError::InvalidParameter {
        name: "restitution",
        value: restitution,
        reason: "the restitution error law is measured for 0.05 <= e <= 1 only: \
                 choose the step by steps per collision or an explicit dt",
    })?;
    let mut r = (tolerance / a).sqrt();
    // Rounding must not put the bound above the tolerance.
    while a * r * r > tolerance {
        r *= 1.0 - f64::EPSILON;
    }
    Ok(r.min(ERROR_LAW_MAX_DT_OVER_TC).min(MAX_STABLE_DT_OVER_TC))
}

/// How the time step is chosen ([`crate::SimParams::time_step`]); `t_c` is
/// the collision time of the lightest pair (the two lightest bodies, or
/// the lightest against a wall when it is alone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    /// The largest step whose predicted relative restitution error (the
    /// error law of this module, for the lightest pair, which is the
    /// worst) is at most this tolerance, and at most `t_c / 10`. The
    /// default, with [`DEFAULT_RESTITUTION_TOLERANCE`] (0.5 %: `t_c / 31.9`
    /// at `e = 0.5`).
    RestitutionTolerance(f64),
    /// `dt = t_c / n` (the engine's fixed choice before the tolerance:
    /// 50, a predicted restitution error of 0.2 % at `e = 0.5`).
    StepsPerCollision(f64),
    /// An explicit time step (s).
    Fixed(f64),
}

impl Default for TimeStep {
    fn default() -> Self {
        TimeStep::RestitutionTolerance(DEFAULT_RESTITUTION_TOLERANCE)
    }
}

impl TimeStep {
    /// The step for a lightest pair of collision time `t_c_s` and the
    /// restitution `restitution`; refused above [`MAX_STABLE_DT_OVER_TC`]
    /// `t_c` unless `force` (`SimParams::force_dt`).
    pub fn resolve(
        self,
        t_c_s: f64,
        restitution: f64,
        force: bool,
    ) -> Result<TimeStepReport, DemError> {
        let positive = |name, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(v)
            } else {
                Err(DemError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be positive and finite",
                })
            }
        };
        let (dt_s, dt_over_tc) = match self {
            TimeStep::RestitutionTolerance(tol) => {
                let r = dt_over_tc_for_tolerance(tol, restitution)?;
                (r * t_c_s, r)
            }
            TimeStep::StepsPerCollision(n) => {
                let n = positive("steps_per_collision", n)?;
                (t_c_s / n, 1.0 / n)
            }
            TimeStep::Fixed(dt) => (positive("dt_s", dt)?, dt / t_c_s),
        };
        positive("dt_s", dt_s)?;
        if dt_over_tc > MAX_STABLE_DT_OVER_TC && !force {
            return Err(DemError::TimeStepTooLarge {
                dt_s,
                t_c_s,
                ratio: dt_over_tc,
                limit: MAX_STABLE_DT_OVER_TC,
            });
        }
        Ok(TimeStepReport {
            choice: self,
            dt_s,
            t_c_s,
            dt_over_tc,
            restitution_error: restitution_error_bound(dt_over_tc, restitution),
        })
    }
}

/// The time step a simulation runs with, and what it costs in accuracy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepReport {
    /// How it was chosen.
    pub choice: TimeStep,
    /// The time step (s).
    pub dt_s: f64,
    /// Collision time of the lightest pair (s).
    pub t_c_s: f64,
    /// `dt_s / t_c_s`.
    pub dt_over_tc: f64,
    /// The error law's bound on the relative restitution error of the
    /// lightest pair (the worst pair); `None` outside the law's range.
    pub restitution_error: Option<f64>,
}

impl std::fmt::Display for TimeStepReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "dt = {:.3e} s = t_c / {:.1}",
            self.dt_s,
            1.0 / self.dt_over_tc
        )?;
        match self.choice {
            TimeStep::RestitutionTolerance(tol) => {
                write!(f, " (restitution tolerance {:.2} %)", 100.0 * tol)?
            }
            TimeStep::StepsPerCollision(n) => write!(f, " ({n} steps per collision)")?,
            TimeStep::Fixed(_) => write!(f, " (fixed)")?,
        }
        match self.restitution_error {
            Some(err) => write!(f, ", predicted restitution error <= {:.2} %", 100.0 * err),
            None => write!(f, ", restitution error outside the measured law"),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn the_law_interpolates_its_table_and_refuses_outside_it() {
        assert_eq!(restitution_error_coefficient(0.5), Some(5.1));
        assert_eq!(restitution_error_coefficient(0.05), Some(23.0));
        assert_eq!(restitution_error_coefficient(1.0), Some(1.25));
        let mid = restitution_error_coefficient(0.4).unwrap();
        assert!((mid - 0.5 * (8.8 + 5.1)).abs() < 1e-12, "{mid}");
        assert_eq!(restitution_error_coefficient(0.04), None);
        assert_eq!(restitution_error_coefficient(f64::NAN), None);
        assert_eq!(restitution_error_bound(0.11, 0.5), None);
        let b = restitution_error_bound(0.02, 0.5).unwrap();
        assert!((b - 5.1 * 4e-4).abs() < 1e-15, "{b}");
    }

    #[test]
    fn the_default_step_is_the_largest_that_meets_the_tolerance() {
        let r = dt_over_tc_for_tolerance(DEFAULT_RESTITUTION_TOLERANCE, 0.5).unwrap();
        assert!((1.0 / r - 31.94).abs() < 0.01, "t_c / {}", 1.0 / r);
        let bound = restitution_error_bound(r, 0.5).unwrap();
        assert!((bound - DEFAULT_RESTITUTION_TOLERANCE).abs() < 1e-12);
        // A step 1 % longer misses it.
        assert!(restitution_error_bound(1.01 * r, 0.5).unwrap() > DEFAULT_RESTITUTION_TOLERANCE);
    }

    #[test]
    fn a_report_says_how_the_step_was_chosen() {
        let rep = TimeStep::default().resolve(1e-4, 0.5, false).unwrap();
        let s = rep.to_string();
        assert!(
            s.contains("t_c / 31.9") && s.contains("tolerance 0.50 %") && s.contains("<= 0.50 %"),
            "{s}"
        );
        let rep = TimeStep::Fixed(3e-5).resolve(1e-4, 0.5, true).unwrap();
        assert!(
            rep.to_string().contains("outside the measured law"),
            "{rep}"
        );
        assert!(matches!(
            TimeStep::StepsPerCollision(0.0).resolve(1e-4, 0.5, false),
            Err(DemError::InvalidParameter {
                name: "steps_per_collision",
                ..
            })
        ));
        assert!(matches!(
            TimeStep::RestitutionTolerance(0.005).resolve(1e-4, 0.01, false),
            Err(DemError::InvalidParameter {
                name: "restitution",
                ..
            })
        ));
    }
}
