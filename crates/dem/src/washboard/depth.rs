//! The wheel's vertical constraint: free (the washboard runs), or held at
//! an imposed depth (the force-law calibration of the reduced model).
//!
//! At an imposed depth the wheel's lowest point is kept `depth_m` below
//! the settled bed's mean surface (the mean of the engine's surface
//! profile, [`Profile`](crate::observe::Profile)): its vertical velocity is zero and no force moves
//! it vertically ([`Simulation::set_vertical_held`]), its horizontal
//! velocity is imposed as in a free run, and it stays free to rotate, like
//! the free wheel (so the force measured is the force on that wheel,
//! dragged rather than carried; imposing rolling would add a torque the
//! free wheel never gets). It starts at `x = 0` at its depth, rolling,
//! with the grains it would overlap there removed (a wheel cannot be
//! lowered into a packed bed without an imposed vertical velocity); in
//! front of it the bed is undisturbed, and the first wheel diameter or so
//! of travel is the transient of building the bow it pushes.

use super::{Washboard, WheelParams, settled_surface};
use crate::error::DemError;
use crate::sim::{DemParams, Simulation};

/// How the wheel moves vertically.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum WheelVertical {
    /// Free: the bed carries the wheel's weight (the washboard runs).
    #[default]
    Free,
    /// Lowest point held `depth_m` below the settled bed's mean surface
    /// (negative: above it).
    ImposedDepth {
        /// Depth of the wheel's lowest point below the mean surface (m).
        depth_m: f64,
    },
}

/// The bed's force on the wheel averaged over a window of steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceWindow {
    /// Mean horizontal force of the bed on the wheel (N; positive along
    /// +x, so a drag is negative).
    pub fx_n: f64,
    /// Mean vertical force of the bed on the wheel (N; the lift).
    pub fz_n: f64,
    /// Mean `fz_n` over the first and the second half of the window: how
    /// steady the lift was.
    pub fz_halves_n: [f64; 2],
    /// Standard error of `fz_n` from the spread of 8 block means (N).
    pub fz_stderr_n: f64,
    /// Fraction of samples with the wheel touching a grain.
    pub contact_fraction: f64,
    /// Samples averaged.
    pub samples: usize,
}

impl Washboard {
    /// Puts a wheel on a settled bed with the given vertical constraint
    /// (`Free` is [`Washboard::new`]; an imposed depth needs a disk
    /// wheel). At an imposed depth the grains the
    /// wheel overlaps at its start are removed, so ids of the bodies after
    /// them shift down (the wheel is the last body).
    pub fn with_vertical(
        bed: &Simulation,
        params: &DemParams,
        wheel: &WheelParams,
        vertical: WheelVertical,
    ) -> Result<Washboard, DemError> {
        // `new` checks the wheel and builds the free run; at an imposed
        // depth its bodies are taken from there and the wheel moved down.
        let free = Washboard::new(bed, params, wheel)?;
        let depth_m = match vertical {
            WheelVertical::Free => return Ok(free),
            WheelVertical::ImposedDepth { depth_m } => depth_m,
        };
        if wheel.shape != super::WheelShape::Disk {
            return Err(DemError::InvalidParameter {
                name: "depth_m",
                value: depth_m,
                reason: "an imposed depth is for the disk wheel (its start clears a disk's footprint)",
            });
        }
        if !depth_m.is_finite() {
            return Err(DemError::InvalidParameter {
                name: "depth_m",
                value: depth_m,
                reason: "the imposed depth must be finite",
            });
        }
        let surface = settled_surface(bed, params).mean_m();
        let l = params.sim.length_m;
        let mut bodies = free.sim.to_grain_inits();
        let Some(mut w) = bodies.pop() else {
            return Err(DemError::InvalidParameter {
                name: "diameter_m",
                value: wheel.diameter_m,
                reason: "no wheel was placed",
            });
        };
        w.y_m = surface - depth_m + w.radius_m;
        bodies.retain(|g| {
            let dx = (g.x_m - w.x_m).rem_euclid(l);
            let dx = dx.min(l - dx);
            let dy = g.y_m - w.y_m;
            let reach = g.radius_m + w.radius_m;
            g.fixed || dx * dx + dy * dy >= reach * reach
        });
        bodies.push(w);
        let id = (bodies.len() - 1) as u32;
        let mut sim = Simulation::new(&bodies, params)?;
        sim.set_imposed_vx(id, Some(wheel.speed_m_s))?;
        sim.set_vertical_held(id, true)?;
        sim.reset_clock();
        Ok(Washboard::around(sim, id, wheel.speed_m_s))
    }

    /// One wheel-track sample now (its time is the simulation's).
    pub fn sample_now(&self) -> Result<super::WheelSample, DemError> {
        self.sample(0.0)
    }

    /// Runs `steps` steps and averages the bed's force on the wheel over
    /// them, sampled every `every` steps (at least 1; the force is a train
    /// of grain impacts a few `t_c` long, so sample several times per
    /// `t_c`, i.e. `every` well below `steps_per_collision`).
    pub fn mean_bed_force(&mut self, steps: u64, every: u64) -> Result<ForceWindow, DemError> {
        let every = every.max(1);
        let n = (steps / every).max(1) as usize;
        let mut fz = Vec::with_capacity(n);
        let (mut fx, mut touching) = (0.0, 0usize);
        for _ in 0..n {
            self.sim.run_steps(every)?;
            let s = self.sample_now()?;
            fx += s.fx_n;
            fz.push(s.fz_n);
            touching += s.in_contact as usize;
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let half = n / 2;
        let blocks = 8.min(n);
        let block_means: Vec<f64> = (0..blocks)
            .map(|b| mean(&fz[b * n / blocks..(b + 1) * n / blocks]))
            .collect();
        let m = mean(&fz);
        let var =
            block_means.iter().map(|b| (b - m).powi(2)).sum::<f64>() / (blocks.max(2) - 1) as f64;
        Ok(ForceWindow {
            fx_n: fx / n as f64,
            fz_n: m,
            fz_halves_n: [mean(&fz[..half]), mean(&fz[half..])],
            fz_stderr_n: (var / blocks as f64).sqrt(),
            contact_fraction: touching as f64 / n as f64,
            samples: n,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{BedParams, make_bed};

    fn bed() -> (Simulation, DemParams) {
        let mut p = DemParams::default();
        p.sim.length_m = 40.0 * p.grain.diameter_m;
        let bed = BedParams {
            thickness_diameters: 5.0,
            seed: 5,
            ..BedParams::default()
        };
        let (sim, _) = make_bed(&bed, &p).unwrap();
        (sim, p)
    }

    fn dragged(bed: &Simulation, p: &DemParams, depth_d: f64) -> Washboard {
        let d = p.grain.diameter_m;
        let wheel = WheelParams::relative(d, p.grain.areal_density_kg_m2, 12.5, 0.2, 1.0);
        Washboard::with_vertical(
            bed,
            p,
            &wheel,
            WheelVertical::ImposedDepth {
                depth_m: depth_d * d,
            },
        )
        .unwrap()
    }

    #[test]
    fn the_held_wheel_keeps_its_depth_and_is_held_back_more_the_deeper() {
        let (bed, p) = bed();
        let d = p.grain.diameter_m;
        let surface = settled_surface(&bed, &p).mean_m();
        let mut lifts = Vec::new();
        for depth_d in [-2.0, 0.25, 2.0] {
            let mut wb = dragged(&bed, &p, depth_d);
            let z0 = wb.sample_now().unwrap().z_m;
            assert!((z0 - (surface - depth_d * d)).abs() < 1e-12, "{z0}");
            // Half a wheel diameter of transient, then a window of two.
            let steps = (0.5 * 12.5 * d / 1.0 / wb.sim().dt_s()) as u64;
            wb.advance(steps).unwrap();
            let f = wb.mean_bed_force(4 * steps, 5).unwrap();
            let s = wb.sample_now().unwrap();
            // Held exactly: not a drift of the integrator either.
            assert_eq!(s.z_m, z0);
            assert_eq!(wb.sim().grain(wb.wheel_id()).unwrap().vy_m_s, 0.0);
            // Driven horizontally as before.
            assert!(
                (s.x_m - 1.0 * wb.sim().time_s()).abs() < 1e-6 * d,
                "{}",
                s.x_m
            );
            lifts.push((depth_d, f));
        }
        let (_, above) = lifts[0];
        assert_eq!(above.fz_n, 0.0, "a wheel above the bed feels no force");
        assert_eq!(above.contact_fraction, 0.0);
        let (_, shallow) = lifts[1];
        let (_, deep) = lifts[2];
        // In the bed: lifted and held back, the more the deeper. The drag
        // is the measure of depth here; the lift of this short window is
        // dominated by grain impacts and barely depends on it (`washboard
        // calibrate reduced` measures that on a larger bed). How much more
        // drag at 2 d than at 0.25 d is a matter of one realisation: 1.7x
        // before the dashpot's contact-window weighting, 1.13x after it,
        // over the same two wheel diameters.
        for f in [shallow, deep] {
            assert!(f.fz_n > 0.0 && f.fx_n < 0.0, "{f:?}");
        }
        assert!(
            deep.fx_n < shallow.fx_n,
            "drag {shallow:?} at 0.25 d, {deep:?} at 2 d"
        );
    }

    #[test]
    fn the_constraint_survives_a_checkpoint() {
        let (bed, p) = bed();
        let mut a = dragged(&bed, &p, 1.0);
        a.advance(500).unwrap();
        let st = crate::State::decode(&{
            let mut b = Vec::new();
            a.sim().state().encode(&mut b);
            b
        })
        .unwrap();
        let k = st.id.iter().position(|&i| i == a.wheel_id()).unwrap();
        assert!(st.vertical_held[k]);
        assert_eq!(st.vertical_held.iter().filter(|&&h| h).count(), 1);
        let mut b = Washboard::from_state(&st, &p).unwrap();
        a.advance(300).unwrap();
        b.advance(300).unwrap();
        assert_eq!(a.sim().state(), b.sim().state());
        assert_eq!(a.sample_now().unwrap(), b.sample_now().unwrap());
    }
}
