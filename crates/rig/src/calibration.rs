//! From raw device values to SI quantities on the track, with the
//! calibrations and geometry of the rig file.
//!
//! Track coordinate: `x_m = 0` is the bed point under the wheel at the
//! trigger pulse, and `x_m` grows in the driving direction, so the wheel
//! is over `x = C t / T` at time `t` after the pulse (C the circumference,
//! T the rotation period). The profiler's spot sits `angle_deg` from the
//! trigger in the driving direction, the wheel `wheel_angle_deg`; the bed
//! point under the profiler is therefore `C (t / T + Δθ / 360)` with
//! `Δθ = profiler.angle_deg - trigger.wheel_angle_deg`.

use washboard_session::config::{ArmConfig, ProfilerCalibration, RigConfig};

/// Everything needed to turn raw values into heights and positions.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub circumference_m: f64,
    pub arm: ArmConfig,
    pub wheel_radius_m: f64,
    pub profiler: ProfilerCalibration,
    /// Δθ / 360: where the profiler looks, as a fraction of a turn ahead
    /// of the wheel.
    pub profiler_lead_turns: f64,
}

impl Calibration {
    /// The calibration of a physical or emulated rig file.
    pub fn from_rig(rig: &RigConfig) -> Result<Self, String> {
        let rig = rig.rig_sections()?;
        let (table, wheel, profiler, trigger) = (rig.table, rig.wheel, rig.profiler, rig.trigger);
        Ok(Calibration {
            circumference_m: table.circumference_m(),
            arm: rig.arm.clone(),
            wheel_radius_m: wheel.diameter_m / 2.0,
            profiler: profiler.calibration.clone(),
            profiler_lead_turns: (profiler.angle_deg - trigger.wheel_angle_deg) / 360.0,
        })
    }

    /// Arm angle below the horizontal, radians.
    pub fn arm_angle_rad(&self, counts: u16) -> f64 {
        let p = &self.arm.potentiometer;
        (p.angle_at_zero_deg + p.deg_per_count * f64::from(counts)).to_radians()
    }

    /// Whether an ADC count is a measurement: not at either rail of the
    /// converter (0 or full scale, where a disconnected wiper or an arm
    /// beyond the potentiometer's travel reads), and an arm angle within
    /// the quarter-turns either side of horizontal that the geometry can
    /// reach.
    pub fn arm_counts_valid(&self, counts: u16) -> bool {
        let p = &self.arm.potentiometer;
        let full_scale = (1u32 << p.adc_bits.min(16)) - 1;
        let angle = self.arm_angle_rad(counts);
        counts != 0 && u32::from(counts) < full_scale && angle.abs() < std::f64::consts::FRAC_PI_2
    }

    /// Whether a profiler raw value is a measurement: not at either end of
    /// its signed 16-bit range, where a profiler reports out-of-range or
    /// no return.
    pub fn profiler_raw_valid(raw: i16) -> bool {
        raw != i16::MIN && raw != i16::MAX
    }

    /// Height of the wheel's lowest point above the bed reference: the
    /// axle hangs `L sin(angle)` below the pivot.
    pub fn wheel_bottom_m(&self, counts: u16) -> f64 {
        self.arm.pivot_height_m
            - self.arm.length_m * self.arm_angle_rad(counts).sin()
            - self.wheel_radius_m
    }

    /// The ADC count that puts the wheel's lowest point at `height_m`
    /// (the inverse of [`wheel_bottom_m`](Self::wheel_bottom_m), used by
    /// the emulator).
    pub fn counts_for_wheel_bottom(&self, height_m: f64) -> u16 {
        let s = ((self.arm.pivot_height_m - self.wheel_radius_m - height_m) / self.arm.length_m)
            .clamp(-1.0, 1.0);
        let p = &self.arm.potentiometer;
        let counts = (s.asin().to_degrees() - p.angle_at_zero_deg) / p.deg_per_count;
        let max = f64::from((1u32 << p.adc_bits.min(16)) - 1);
        counts.round().clamp(0.0, max) as u16
    }

    /// Bed height from a profiler raw value.
    pub fn bed_height_m(&self, raw: i16) -> f64 {
        self.profiler.offset_m + self.profiler.m_per_count * f64::from(raw)
    }

    /// The raw value for a bed height (emulator side).
    pub fn raw_for_bed_height(&self, height_m: f64) -> i16 {
        ((height_m - self.profiler.offset_m) / self.profiler.m_per_count)
            .round()
            .clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    }

    /// Track position under the wheel at `phase` (time since the trigger
    /// over the period).
    pub fn wheel_x_m(&self, phase: f64) -> f64 {
        (phase * self.circumference_m).rem_euclid(self.circumference_m)
    }

    /// Track position under the profiler at `phase`.
    pub fn profiler_x_m(&self, phase: f64) -> f64 {
        ((phase + self.profiler_lead_turns) * self.circumference_m).rem_euclid(self.circumference_m)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::path::Path;

    fn paper() -> Calibration {
        let path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap())
            .join("../../rig-config/paper-rig.toml");
        Calibration::from_rig(&RigConfig::load(&path).unwrap()).unwrap()
    }

    #[test]
    fn lever_geometry_inverts() {
        let c = paper();
        for h in [-0.02, -0.005, 0.0, 0.01, 0.03] {
            let counts = c.counts_for_wheel_bottom(h);
            // One count moves the wheel by L * deg_per_count (in rad): ~84 µm.
            let step = c.arm.length_m * c.arm.potentiometer.deg_per_count.to_radians();
            assert!((c.wheel_bottom_m(counts) - h).abs() <= step, "{h}");
        }
        // Horizontal arm: the axle at pivot height.
        let zero = (-c.arm.potentiometer.angle_at_zero_deg / c.arm.potentiometer.deg_per_count)
            .round() as u16;
        assert!((c.wheel_bottom_m(zero) - (c.arm.pivot_height_m - c.wheel_radius_m)).abs() < 1e-4);
    }

    #[test]
    fn profiler_calibration_inverts_and_positions_wrap() {
        let c = paper();
        assert!(
            (c.bed_height_m(c.raw_for_bed_height(0.0123)) - 0.0123).abs() <= c.profiler.m_per_count
        );
        assert!((c.wheel_x_m(0.25) - c.circumference_m / 4.0).abs() < 1e-12);
        // The paper rig's profiler is half a turn ahead of the wheel.
        assert!((c.profiler_x_m(0.75) - c.circumference_m / 4.0).abs() < 1e-12);
    }
}
