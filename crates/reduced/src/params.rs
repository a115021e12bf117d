//! Parameters of the reduced model: plain structs with documented defaults.

use crate::ReducedError;

/// Shape of the wheel's lower contour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WheelShape {
    /// A disk of the wheel's diameter (default).
    #[default]
    Disk,
    /// A non-rotating square of side equal to the diameter: a flat bottom.
    Square,
}

/// The paper's normal force on the wheel (Taberlet, Morris & McElwaine,
/// PRL 2007, Eq. 1), with `z` the penetration depth of the wheel's lower
/// contour into the bed, `rho` the 2D bed density and `v` the speed:
///
/// ```text
/// N = 0                                   z <= 0
/// N = delta rho v^2 z                     z > 0, wheel leaving the bed (dz/dt < 0)
/// N = delta rho v^2 z + mu rho g z^2      z > 0, wheel penetrating (dz/dt > 0)
/// ```
///
/// The first term is the dynamic (inertial) support, conservative; the
/// second the plastic (yield) response of the bed, dissipative. At
/// `dz/dt = 0` the plastic term is a yield force, like Coulomb friction:
/// any value up to `mu rho g z^2` that stops the penetration (the model
/// resolves it so; see [`crate::Model`]). `delta` and `mu` are the paper's
/// geometric factors. `washboard calibrate reduced` fits them to the lift
/// on the DEM wheel dragged at imposed depths and speeds ([`crate::fit`]),
/// but its fit is refused (`docs/reduced_calibration.log`): the DEM lift
/// barely grows with the depth (a quarter of a grain to two grains), so
/// the law's form leaves residuals of 60 %. The defaults are therefore
/// our choice, not a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceLaw {
    /// `delta`, the dynamic coefficient (dimensionless). Default 0.40 (our
    /// choice: the calibration's fit is refused, see above).
    pub dynamic: f64,
    /// `mu`, the plastic coefficient (dimensionless). Default 1000 (our
    /// choice, as `delta`): the wheel moves all the sand it penetrates
    /// (the plow, see [`crate::Model`]), so `mu` sets how much sand it
    /// pushes: 1000 puts the paper rig's wheel (0.45 kg at 1.81 m/s on
    /// 30 kg/m^2) 3.8 mm deep on a flat bed, a rut of a few millimetres,
    /// and the onset of ripples between 1.4 and 1.6 m/s, near the
    /// paper's 1.5 m/s. (25, chosen when the wheel rode through the sand
    /// without moving most of it, put it 22 mm deep: plowing that much it
    /// digs and is thrown out of its own bow at any speed.)
    pub plastic: f64,
}

impl Default for ForceLaw {
    fn default() -> Self {
        ForceLaw {
            dynamic: 0.40,
            plastic: 1000.0,
        }
    }
}

impl ForceLaw {
    /// The dynamic term `delta rho v^2 z` (0 out of contact).
    pub fn dynamic_n(&self, z_m: f64, speed_m_s: f64, rho_kg_m2: f64) -> f64 {
        if z_m > 0.0 {
            self.dynamic * rho_kg_m2 * speed_m_s * speed_m_s * z_m
        } else {
            0.0
        }
    }

    /// The largest plastic term `mu rho g z^2` (0 out of contact).
    pub fn plastic_max_n(&self, z_m: f64, rho_kg_m2: f64, g_m_s2: f64) -> f64 {
        if z_m > 0.0 {
            self.plastic * rho_kg_m2 * g_m_s2 * z_m * z_m
        } else {
            0.0
        }
    }

    /// Eq. 1 of the paper as written: the normal force for penetration
    /// `z_m` changing at `z_rate_m_s` (positive: penetrating).
    pub fn normal_force_n(
        &self,
        z_m: f64,
        z_rate_m_s: f64,
        speed_m_s: f64,
        rho_kg_m2: f64,
        g_m_s2: f64,
    ) -> f64 {
        let plastic = if z_rate_m_s > 0.0 {
            self.plastic_max_n(z_m, rho_kg_m2, g_m_s2)
        } else {
            0.0
        };
        self.dynamic_n(z_m, speed_m_s, rho_kg_m2) + plastic
    }

    /// Penetration at which the force of a penetrating wheel carries its
    /// weight `m g` on a flat bed: the positive root of
    /// `mu rho g z^2 + delta rho v^2 z = m g`.
    pub fn equilibrium_depth_m(
        &self,
        mass_kg: f64,
        speed_m_s: f64,
        rho_kg_m2: f64,
        g_m_s2: f64,
    ) -> f64 {
        let a = self.plastic * rho_kg_m2 * g_m_s2;
        let b = self.dynamic * rho_kg_m2 * speed_m_s * speed_m_s;
        let c = mass_kg * g_m_s2;
        if a > 0.0 {
            // Stable form of (-b + sqrt(b^2 + 4ac)) / 2a.
            2.0 * c / (b + (b * b + 4.0 * a * c).sqrt())
        } else if b > 0.0 {
            c / b
        } else {
            f64::INFINITY
        }
    }
}

/// Everything the reduced model needs. Defaults: the paper's rig
/// (`rig-config/reduced-paper.toml`): a 0.48 m track radius at 0.6 Hz, a
/// 0.45 kg, 100 mm wheel on sand of 2D density 30 kg/m^2.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedParams {
    /// Length of the periodic track; one pass of the wheel is one rotation.
    /// Default `2 pi 0.48 m` = 3.016 m.
    pub circumference_m: f64,
    /// Cells of the height field (the profile's grid `x_i = i C / N`).
    /// Default 4096.
    pub cells: usize,
    /// Horizontal speed of the wheel over the bed. Default 1.81 m/s
    /// (0.6 Hz on the 0.48 m track).
    pub speed_m_s: f64,
    /// Default 9.81 m/s^2.
    pub gravity_m_s2: f64,
    /// Mass carried by the wheel. Default 0.45 kg.
    pub wheel_mass_kg: f64,
    /// Default 0.100 m (the paper's wheel).
    pub wheel_diameter_m: f64,
    /// Default [`WheelShape::Disk`].
    pub wheel_shape: WheelShape,
    /// The paper's 2D bed density `rho`: 3D density times wheel width
    /// (kg/m^2). Default 30 (1500 kg/m^3 under a 20 mm wheel).
    pub bed_density_kg_m2: f64,
    /// Angle of repose; steeper slopes avalanche. Default 32 degrees.
    pub repose_angle_deg: f64,
    /// Force-law coefficients. Default [`ForceLaw::default`].
    pub force: ForceLaw,
    /// `c` in the sand flux `q = c z v` pushed forward by the wheel (paper:
    /// "roughly proportional to z v"). Not calibrated: our choice, made
    /// so that on the paper rig ripples take tens of passes to appear, as
    /// the paper reports (the growth rate per pass scales with `c`).
    /// Default 0.05.
    pub flux_coefficient: f64,
    /// Standard deviation of the initial bed heights (white, per cell).
    /// Default 0.1 mm.
    pub initial_roughness_m: f64,
    /// Wheel samples recorded per pass (every `cells / wheel_samples`
    /// steps). Default 1024.
    pub wheel_samples: usize,
    /// Seed of the initial roughness, the only random input. Default 1.
    pub seed: u64,
}

impl Default for ReducedParams {
    fn default() -> Self {
        ReducedParams {
            circumference_m: std::f64::consts::TAU * 0.48,
            cells: 4096,
            speed_m_s: std::f64::consts::TAU * 0.48 * 0.6,
            gravity_m_s2: 9.81,
            wheel_mass_kg: 0.45,
            wheel_diameter_m: 0.100,
            wheel_shape: WheelShape::Disk,
            bed_density_kg_m2: 30.0,
            repose_angle_deg: 32.0,
            force: ForceLaw::default(),
            flux_coefficient: 0.05,
            initial_roughness_m: 1e-4,
            wheel_samples: 1024,
            seed: 1,
        }
    }
}

impl ReducedParams {
    /// Checks every value; the error names the field.
    pub fn check(&self) -> Result<(), ReducedError> {
        let positive: [(&'static str, f64); 7] = [
            ("circumference_m", self.circumference_m),
            ("speed_m_s", self.speed_m_s),
            ("gravity_m_s2", self.gravity_m_s2),
            ("wheel_mass_kg", self.wheel_mass_kg),
            ("wheel_diameter_m", self.wheel_diameter_m),
            ("bed_density_kg_m2", self.bed_density_kg_m2),
            ("force.plastic", self.force.plastic),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ReducedError::invalid(field, value, "a finite number > 0"));
            }
        }
        for (field, value) in [
            ("force.dynamic", self.force.dynamic),
            ("initial_roughness_m", self.initial_roughness_m),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ReducedError::invalid(field, value, "a finite number >= 0"));
            }
        }
        if !(self.repose_angle_deg > 0.0 && self.repose_angle_deg < 90.0) {
            return Err(ReducedError::invalid(
                "repose_angle_deg",
                self.repose_angle_deg,
                "between 0 and 90 degrees",
            ));
        }
        if !(self.flux_coefficient >= 0.0 && self.flux_coefficient <= 1.0) {
            // Above 1 the upwind update of the height field is unstable
            // (its Courant number is c, see Model::step).
            return Err(ReducedError::invalid(
                "flux_coefficient",
                self.flux_coefficient,
                "between 0 and 1",
            ));
        }
        let dx = self.circumference_m / self.cells as f64;
        if self.cells < 16 || self.wheel_diameter_m < 4.0 * dx {
            return Err(ReducedError::invalid(
                "cells",
                self.cells as f64,
                "at least 16, and at least 4 cells across the wheel",
            ));
        }
        if self.wheel_diameter_m >= self.circumference_m / 2.0 {
            return Err(ReducedError::invalid(
                "wheel_diameter_m",
                self.wheel_diameter_m,
                "below half the circumference",
            ));
        }
        if self.wheel_samples == 0 || self.wheel_samples > self.cells {
            return Err(ReducedError::invalid(
                "wheel_samples",
                self.wheel_samples as f64,
                "between 1 and the number of cells",
            ));
        }
        Ok(())
    }

    /// The paper's Froude number `Fr = (v^2/g) sqrt(rho/m)`.
    pub fn froude(&self) -> f64 {
        self.speed_m_s * self.speed_m_s / self.gravity_m_s2
            * (self.bed_density_kg_m2 / self.wheel_mass_kg).sqrt()
    }
}
