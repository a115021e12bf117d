//! Time integration: velocity Verlet.
//!
//! One step is
//! 1. `v += a dt/2; x += v dt` (x wrapped into `[0, L)`), and the predicted
//!    full-step velocity `v* = v + a dt/2` (= `v(t) + a(t) dt`);
//! 2. forces from the new positions, with `v*` in the dashpots and slip
//!    increments (second order in the dissipative terms too; plain velocity
//!    Verlet would use the half-step velocity, which lags by `dt/2`);
//! 3. `v += a_new dt/2`.
//!
//! Storage is the equivalent leapfrog form: the engine keeps the half-step
//! velocity `u = v(t - dt/2)` after each step and merges step 3 with step 1
//! of the next step (`u += a dt`), which saves a pass over memory per step.
//! The full-step velocity `v(t) = u + a(t) dt/2` is computed whenever it is
//! reported. Right after construction `u` is `v(t)` itself and the first
//! kick is a half kick.
//!
//! Without dissipation this is exactly velocity Verlet (symplectic, second
//! order). Constraints are inverse masses set to zero per axis: a fixed body
//! has `(0, 0, 0)`, a body with imposed horizontal velocity `(0, 1/m, 1/I)`,
//! a body with locked rotation `(1/m, 1/m, 0)`.

/// Stage 1 on a chunk of bodies, with kick `kick` (`dt`, or `dt/2` for the
/// first step); returns the largest squared drift speed (so
/// `sqrt(max) * dt` bounds every body's displacement in this step). On a
/// processor with x86-64-v3, a copy compiled for it (`washboard_cpu`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn kick_drift(
    pos: &mut [[f64; 2]],
    vel: &mut [[f64; 3]],
    vp: &mut [[f64; 3]],
    force: &[[f64; 3]],
    inv: &[[f64; 3]],
    dt: f64,
    kick: f64,
    length: f64,
) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if washboard_cpu::x86_64_v3() {
        // SAFETY: `x86_64_v3()` checked that this processor has every
        // feature `kick_drift_v3` is compiled with.
        #[allow(unsafe_code)]
        return unsafe { kick_drift_v3(pos, vel, vp, force, inv, dt, kick, length) };
    }
    kick_drift_body(pos, vel, vp, force, inv, dt, kick, length)
}

/// [`kick_drift_body`] compiled for x86-64-v3 (the features are
/// `washboard_cpu::V3_FEATURES`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
#[allow(clippy::too_many_arguments)]
fn kick_drift_v3(
    pos: &mut [[f64; 2]],
    vel: &mut [[f64; 3]],
    vp: &mut [[f64; 3]],
    force: &[[f64; 3]],
    inv: &[[f64; 3]],
    dt: f64,
    kick: f64,
    length: f64,
) -> f64 {
    kick_drift_body(pos, vel, vp, force, inv, dt, kick, length)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kick_drift_body(
    pos: &mut [[f64; 2]],
    vel: &mut [[f64; 3]],
    vp: &mut [[f64; 3]],
    force: &[[f64; 3]],
    inv: &[[f64; 3]],
    dt: f64,
    kick: f64,
    length: f64,
) -> f64 {
    let h = 0.5 * dt;
    let mut worst = 0.0_f64;
    for ((((p, v), w), f), m) in pos
        .iter_mut()
        .zip(vel.iter_mut())
        .zip(vp.iter_mut())
        .zip(force)
        .zip(inv)
    {
        let a = [f[0] * m[0], f[1] * m[1], f[2] * m[2]];
        v[0] += kick * a[0];
        v[1] += kick * a[1];
        v[2] += kick * a[2];
        let mut x = p[0] + v[0] * dt;
        if x >= length {
            x -= length;
        } else if x < 0.0 {
            x += length;
            if x >= length {
                x -= length;
            }
        }
        p[0] = x;
        p[1] += v[1] * dt;
        *w = [v[0] + h * a[0], v[1] + h * a[1], v[2] + h * a[2]];
        let v2 = v[0] * v[0] + v[1] * v[1];
        // NaN never compares greater, so a non-finite body is caught by the
        // finiteness check, not here.
        if v2 > worst {
            worst = v2;
        }
    }
    worst
}
