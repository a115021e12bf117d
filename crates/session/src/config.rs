//! Rig and scene descriptions (`rig-config/*.toml`).
//!
//! One schema covers the four kinds of source that produce a session: the
//! physical rig, the emulated rig, a DEM scene and the reduced model. Which
//! sections a file must carry depends on its `kind`:
//!
//! | kind       | required sections                                  |
//! | ---------- | -------------------------------------------------- |
//! | `physical` | `table`, `wheel`, `arm`, `profiler`, `trigger`, `ports` |
//! | `emulated` | `table`, `wheel`, `arm`, `profiler`, `trigger`, `emulator` |
//! | `dem`      | `dem` (its wheel is sized relative to the grains, so no `wheel`) |
//! | `reduced`  | `table`, `wheel`, `reduced`                        |
//!
//! Unknown keys are errors, and every error names the file, line, column
//! and key. Range checks run while deserialising, so they get the line of
//! the offending value from the TOML parser. Defaults are stated once, in
//! the documentation of each field.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Deserializer, Serialize};

use crate::error::{Error, Result, line_column};

/// Which program produces the session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigKind {
    /// The rotating table in the lab, read over serial ports.
    Physical,
    /// A program that speaks the rig's serial protocols on pseudo-terminals.
    Emulated,
    /// A 2D soft-disk DEM scene.
    Dem,
    /// The reduced model: a wheel bouncing on a 1D height field.
    Reduced,
}

impl RigKind {
    /// The name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            RigKind::Physical => "physical",
            RigKind::Emulated => "emulated",
            RigKind::Dem => "dem",
            RigKind::Reduced => "reduced",
        }
    }
}

/// A whole rig or scene description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigConfig {
    /// Which source this file describes.
    pub kind: RigKind,
    /// A short human name, shown by `inspect`.
    pub name: String,
    /// Free text. Default: empty.
    #[serde(default)]
    pub description: String,
    pub table: Option<TableConfig>,
    pub wheel: Option<WheelConfig>,
    pub arm: Option<ArmConfig>,
    pub profiler: Option<ProfilerConfig>,
    pub trigger: Option<TriggerConfig>,
    pub ports: Option<PortsConfig>,
    pub emulator: Option<EmulatorConfig>,
    pub dem: Option<DemConfig>,
    pub reduced: Option<ReducedConfig>,
}

/// The rotating table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    /// Table diameter.
    #[serde(deserialize_with = "positive")]
    pub diameter_m: f64,
    /// Radius of the wheel's track, where the sand bed is. Must not exceed
    /// half the diameter.
    #[serde(deserialize_with = "positive")]
    pub track_radius_m: f64,
    /// Nominal rotation rate (the paper ran 0.2 to 0.8 Hz, typically 0.6).
    #[serde(deserialize_with = "positive")]
    pub rotation_hz: f64,
}

impl TableConfig {
    /// Length of the track: the period of the track coordinate `x_m`.
    pub fn circumference_m(&self) -> f64 {
        std::f64::consts::TAU * self.track_radius_m
    }

    /// Speed of the bed under the wheel at the nominal rotation rate.
    pub fn nominal_speed_m_s(&self) -> f64 {
        self.circumference_m() * self.rotation_hz
    }
}

/// When a DEM pass's bed profile is taken (`[dem] profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileTiming {
    /// Each point half a box behind the wheel (default).
    #[default]
    BehindWheel,
    /// The whole bed at the end of the pass.
    PassEnd,
}

/// Shape of the wheel. The paper also ran a non-rotating square.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WheelShape {
    /// A rolling disk (default).
    #[default]
    Disk,
    /// A non-rotating square of side `diameter_m`.
    Square,
}

/// The wheel of a rig or of the reduced model (a DEM scene sizes its wheel
/// relative to the grains, in `[dem]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelConfig {
    /// Mass of the wheel plus the share of the arm it carries.
    #[serde(deserialize_with = "positive")]
    pub mass_kg: f64,
    /// Wheel diameter (the paper's: 100 mm).
    #[serde(deserialize_with = "positive")]
    pub diameter_m: f64,
    /// Wheel width across the track (the paper's: 20 mm).
    #[serde(deserialize_with = "positive")]
    pub width_m: f64,
    /// Default: `disk`.
    #[serde(default)]
    pub shape: WheelShape,
}

/// The lever arm and its potentiometer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmConfig {
    /// Pivot to wheel axle (the paper's: 330 mm).
    #[serde(deserialize_with = "positive")]
    pub length_m: f64,
    /// Height of the pivot above the undisturbed bed surface.
    #[serde(deserialize_with = "finite")]
    pub pivot_height_m: f64,
    /// Potentiometer sample rate, 1 to 5 kHz. Default: 2000 Hz.
    #[serde(default = "default_adc_rate", deserialize_with = "positive")]
    pub sample_rate_hz: f64,
    pub potentiometer: PotentiometerCalibration,
}

/// ADC counts to arm angle: `angle = angle_at_zero_deg + deg_per_count * counts`,
/// the angle measured from the horizontal, positive with the wheel below
/// the pivot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PotentiometerCalibration {
    /// ADC resolution. Default: 12 bits.
    #[serde(default = "default_adc_bits")]
    pub adc_bits: u8,
    #[serde(deserialize_with = "finite")]
    pub angle_at_zero_deg: f64,
    #[serde(deserialize_with = "finite")]
    pub deg_per_count: f64,
}

fn default_adc_bits() -> u8 {
    12
}

/// The laser displacement profiler looking at the bed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilerConfig {
    /// Angular position of the laser spot on the table frame, measured in
    /// the driving direction from the trigger sensor.
    #[serde(deserialize_with = "finite")]
    pub angle_deg: f64,
    /// Profiles per second.
    #[serde(deserialize_with = "positive")]
    pub sample_rate_hz: f64,
    /// Points per profile across the track (1 for a point sensor).
    /// Default: 1.
    #[serde(default = "one")]
    pub points_per_profile: u32,
    pub calibration: ProfilerCalibration,
}

fn one() -> u32 {
    1
}

/// Raw profiler value to bed height: `height = offset_m + m_per_count * raw`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilerCalibration {
    #[serde(deserialize_with = "finite")]
    pub offset_m: f64,
    #[serde(deserialize_with = "finite")]
    pub m_per_count: f64,
}

/// Which edge of the optical sensor marks a rotation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Edge {
    #[default]
    Rising,
    Falling,
}

/// The once-per-rotation optical trigger.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriggerConfig {
    /// Angular position of the wheel contact point from the trigger, in
    /// the driving direction: where `x_m = 0` lies on the bed. Default: 0.
    #[serde(default, deserialize_with = "finite")]
    pub wheel_angle_deg: f64,
    /// Default: `rising`.
    #[serde(default)]
    pub edge: Edge,
    /// Pulses closer together than this are bounces of the sensor and
    /// ignored. Default: 0.5 s (the table turns at most at 0.8 Hz).
    #[serde(default = "default_debounce_s", deserialize_with = "positive")]
    pub min_period_s: f64,
}

fn default_debounce_s() -> f64 {
    0.5
}

/// The serial ports of the rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortsConfig {
    /// The arm and trigger microcontroller.
    pub arm: PortConfig,
    /// The laser profiler.
    pub profiler: PortConfig,
}

/// Parity of a serial line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Parity {
    #[default]
    None,
    Even,
    Odd,
}

/// One serial port.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortConfig {
    /// Device path, e.g. `/dev/ttyACM0`.
    pub path: PathBuf,
    /// Line rate. Default: 921600 baud.
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Default: 8.
    #[serde(default = "default_data_bits")]
    pub data_bits: u8,
    /// Default: `none`.
    #[serde(default)]
    pub parity: Parity,
    /// Default: 1.
    #[serde(default = "default_stop_bits")]
    pub stop_bits: u8,
}

fn default_baud() -> u32 {
    921_600
}
fn default_data_bits() -> u8 {
    8
}
fn default_stop_bits() -> u8 {
    1
}

/// The emulated rig: the bed it pretends to measure and the faults it
/// injects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EmulatorConfig {
    /// Seed of every random choice. Default: 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Ripples grow only above this bed speed. Default: 1.5 m/s (the paper's v_c).
    #[serde(default = "default_critical_speed", deserialize_with = "positive")]
    pub critical_speed_m_s: f64,
    /// Emulated seconds per wall-clock second: 1 is real time; more
    /// compresses time (same samples per rotation, higher data rate).
    /// Default: 1.
    #[serde(default = "default_speedup", deserialize_with = "positive")]
    pub speedup: f64,
    /// Bed noise seen by the profiler (standard deviation). Default: 0.1 mm.
    #[serde(default = "default_bed_noise", deserialize_with = "non_negative")]
    pub bed_noise_m: f64,
    /// Faults injected on the ports. Default: none.
    #[serde(default)]
    pub faults: FaultConfig,
}

fn default_seed() -> u64 {
    1
}
fn default_critical_speed() -> f64 {
    1.5
}
fn default_adc_rate() -> f64 {
    2000.0
}
fn default_speedup() -> f64 {
    1.0
}
fn default_bed_noise() -> f64 {
    1e-4
}

/// Faults the emulated rig injects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    /// Probability that a byte is corrupted. Default: 0.
    #[serde(default, deserialize_with = "probability")]
    pub corrupt_byte_rate: f64,
    /// Probability that a frame is dropped. Default: 0.
    #[serde(default, deserialize_with = "probability")]
    pub drop_frame_rate: f64,
    /// Relative error of the device clocks. Default: 0.
    #[serde(default, deserialize_with = "finite")]
    pub clock_drift_ppm: f64,
    /// Standard deviation of timestamp jitter. Default: 0.
    #[serde(default, deserialize_with = "non_negative")]
    pub clock_jitter_s: f64,
    /// Both devices stop sending at this emulated time... Default: never.
    #[serde(default, deserialize_with = "optional_non_negative")]
    pub stall_at_s: Option<f64>,
    /// ...for this long (the frames of the stall are lost). Default: 0.5 s.
    #[serde(default = "default_stall", deserialize_with = "non_negative")]
    pub stall_s: f64,
    /// A port is unplugged (closed and its path removed) at this emulated
    /// time... Default: never.
    #[serde(default, deserialize_with = "optional_non_negative")]
    pub unplug_at_s: Option<f64>,
    /// ...and reappears under the same path after this long. Default: 1 s.
    #[serde(default = "default_unplug", deserialize_with = "non_negative")]
    pub unplug_s: f64,
    /// Which port is unplugged. Default: `profiler`.
    #[serde(default)]
    pub unplug_port: PortName,
}

/// One of the rig's two serial ports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PortName {
    Arm,
    #[default]
    Profiler,
}

fn default_stall() -> f64 {
    0.5
}
fn default_unplug() -> f64 {
    1.0
}
fn optional_non_negative<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    non_negative(d).map(Some)
}

impl Default for FaultConfig {
    fn default() -> Self {
        FaultConfig {
            corrupt_byte_rate: 0.0,
            drop_frame_rate: 0.0,
            clock_drift_ppm: 0.0,
            clock_jitter_s: 0.0,
            stall_at_s: None,
            stall_s: default_stall(),
            unplug_at_s: None,
            unplug_s: default_unplug(),
            unplug_port: PortName::default(),
        }
    }
}

/// Where the DEM bed lies on: a flat frictional wall, a layer of fixed
/// grains, or nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Floor {
    #[default]
    Flat,
    Rough,
    None,
}

/// A DEM scene. Defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemConfig {
    /// Length of the periodic box (the paper's: 1500 diameters = 12 m).
    #[serde(deserialize_with = "positive")]
    pub periodic_length_m: f64,
    /// Mean grain diameter. Default: 8 mm.
    #[serde(default = "default_grain_diameter", deserialize_with = "positive")]
    pub grain_diameter_m: f64,
    /// Half-width of the uniform diameter spread, relative. Default: 0.2.
    #[serde(default = "default_polydispersity", deserialize_with = "fraction")]
    pub polydispersity: f64,
    /// Mass of an 8 mm grain; the 2D density is fixed, so mass grows as
    /// d^2. Default: 0.16 g.
    #[serde(default = "default_grain_mass", deserialize_with = "positive")]
    pub grain_mass_at_8mm_kg: f64,
    /// Bed thickness in mean diameters. Default: 20.
    #[serde(default = "default_thickness", deserialize_with = "positive")]
    pub bed_thickness_diameters: f64,
    /// Normal spring constant. Default: 40 kN/m.
    #[serde(default = "default_kn", deserialize_with = "positive")]
    pub normal_stiffness_n_per_m: f64,
    /// Coefficient of restitution. Default: 0.5.
    #[serde(default = "default_restitution", deserialize_with = "restitution")]
    pub restitution: f64,
    /// Coulomb friction coefficient. Default: 0.3.
    #[serde(default = "default_friction", deserialize_with = "non_negative")]
    pub friction: f64,
    /// Default: 9.81 m/s^2 (0 allowed).
    #[serde(default = "default_gravity", deserialize_with = "non_negative")]
    pub gravity_m_s2: f64,
    /// The time step by accuracy: the largest step whose predicted
    /// relative restitution error (the DEM engine's error law, for the
    /// lightest pair, which is the worst) is at most this. Not with
    /// `dt_over_tc`. Default: 0.005 (0.5 %: `dt = t_c / 31.9` at
    /// `restitution = 0.5`).
    #[serde(default, deserialize_with = "optional_positive")]
    pub restitution_tolerance: Option<f64>,
    /// Overrides the tolerance: `dt` is this fraction of the collision time
    /// `t_c` of the lightest pair (0.02 is the engine's former fixed
    /// `t_c / 50`; above 0.28 the engine refuses). Not with
    /// `restitution_tolerance`. Default: none.
    #[serde(default, deserialize_with = "optional_positive")]
    pub dt_over_tc: Option<f64>,
    /// Default: `flat`.
    #[serde(default)]
    pub floor: Floor,
    /// Wheel diameter (a square wheel's side) over mean grain diameter.
    /// Default: 12.5.
    #[serde(default = "default_wheel_ratio", deserialize_with = "positive")]
    pub wheel_diameter_ratio: f64,
    /// Wheel 2D density over grain 2D density; the mass is this times the
    /// grains' areal density times the wheel's area (`pi d^2 / 4`, or
    /// `d^2` for a square). Default: 0.2.
    #[serde(default = "default_wheel_density", deserialize_with = "positive")]
    pub wheel_density_ratio: f64,
    /// `disk` (rolls) or `square` (the paper's non-rotating square: side
    /// `wheel_diameter_ratio` grain diameters, sides along x and z, never
    /// rotates, the same size as the disk and as the reduced model's
    /// square). Default: `disk`.
    #[serde(default)]
    pub wheel_shape: WheelShape,
    /// Imposed horizontal wheel speed; scenes without the wheel (a bed
    /// settling, grains dropped) leave it out. Default: none.
    #[serde(default, deserialize_with = "optional_non_negative")]
    pub wheel_speed_m_s: Option<f64>,
    /// Simulated time, when the run is not counted in passes. Default: none.
    #[serde(default, deserialize_with = "optional_positive")]
    pub duration_s: Option<f64>,
    /// Passes of the wheel. Default: none.
    #[serde(default)]
    pub passes: Option<u32>,
    /// Grain snapshots every so many seconds. Default: none.
    #[serde(default, deserialize_with = "optional_positive")]
    pub snapshot_interval_s: Option<f64>,
    /// Runs counted in passes: grain snapshots after every this many
    /// passes (and of the initial bed). Default: none.
    #[serde(default)]
    pub snapshot_every_passes: Option<u32>,
    /// Runs counted in passes: wheel-track samples per pass. Default: one
    /// per half mean grain diameter of wheel travel (at least 100).
    #[serde(default)]
    pub samples_per_pass: Option<u32>,
    /// Runs counted in passes: when each pass's bed profile is taken.
    /// `behind_wheel`: every point when the wheel is half a box ahead of
    /// it, as the rig's laser (fixed at an angle from the wheel's arm)
    /// reads its bed; `pass_end`: the whole bed at the end of the pass,
    /// the wheel's footprint and the grains in flight around it included.
    /// Default: `behind_wheel`.
    #[serde(default)]
    pub profile: ProfileTiming,
    /// Level 2 of the model hierarchy: integrate only the grains within a
    /// window around the wheel or still moving (see the DEM crate's
    /// `ActiveZoneParams`). Default: false (the full DEM).
    #[serde(default)]
    pub active_zone: bool,
    /// Active-zone window half-width in mean (original) grain diameters.
    /// Default: 25 (two wheel diameters).
    #[serde(default = "default_zone_half_width", deserialize_with = "positive")]
    pub active_zone_half_width_diameters: f64,
    /// Active zone: grains outside the window slower than this freeze.
    /// Default: 5 mm/s.
    #[serde(default = "default_zone_speed", deserialize_with = "positive")]
    pub active_zone_speed_threshold_m_s: f64,
    /// Level 3 of the model hierarchy: grains this many times the
    /// `grain_diameter_m` (same 2D density, so 4x the mass at 2x), the
    /// same bed thickness in metres and the same wheel (its size and mass
    /// stay tied to `grain_diameter_m`). Default: 1.
    #[serde(default = "default_coarse", deserialize_with = "positive")]
    pub coarse_factor: f64,
    /// A grain table (CSV or Parquet) to start from instead of a settled
    /// random bed, relative to this file.
    #[serde(default)]
    pub initial_grains: Option<PathBuf>,
    /// Default: 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

impl DemConfig {
    /// The mean grain diameter the engine runs with: `grain_diameter_m`
    /// times `coarse_factor` (level 3 of the hierarchy coarsens the grains
    /// but keeps the wheel tied to `grain_diameter_m`). Every measure on
    /// the scale of a grain (texture, the shortest ripple) uses this one.
    pub fn grain_diameter_as_run_m(&self) -> f64 {
        self.grain_diameter_m * self.coarse_factor
    }
}

fn default_grain_diameter() -> f64 {
    0.008
}
fn default_polydispersity() -> f64 {
    0.2
}
fn default_grain_mass() -> f64 {
    0.16e-3
}
fn default_thickness() -> f64 {
    20.0
}
fn default_kn() -> f64 {
    40_000.0
}
fn default_restitution() -> f64 {
    0.5
}
fn default_friction() -> f64 {
    0.3
}
fn default_gravity() -> f64 {
    9.81
}
fn default_wheel_ratio() -> f64 {
    12.5
}
fn default_wheel_density() -> f64 {
    0.2
}
fn default_zone_half_width() -> f64 {
    25.0
}
fn default_zone_speed() -> f64 {
    5.0e-3
}
fn default_coarse() -> f64 {
    1.0
}

/// The reduced model: a wheel with vertical dynamics on a periodic height
/// field. Its force-law coefficients come from a calibration file made by
/// a command, not from constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReducedConfig {
    /// Cells of the height field around the track. Default: 4096.
    #[serde(default = "default_cells")]
    pub cells: u32,
    /// 2D bed density: 3D density times wheel width, so kg/m^2. Default:
    /// 30 kg/m^2 (1500 kg/m^3 sand under a 20 mm wheel). Scene files
    /// written before the key was renamed call it `bed_density_kg_per_m`,
    /// which is still read.
    #[serde(
        default = "default_rho2d",
        deserialize_with = "positive",
        alias = "bed_density_kg_per_m"
    )]
    pub bed_density_kg_m2: f64,
    /// Angle of repose. Default: 32 degrees.
    #[serde(default = "default_repose", deserialize_with = "positive")]
    pub repose_angle_deg: f64,
    /// Initial bed roughness (standard deviation). Default: 0.1 mm.
    #[serde(default = "default_roughness", deserialize_with = "non_negative")]
    pub initial_roughness_m: f64,
    /// Rotations to run. Default: 200.
    #[serde(default = "default_passes")]
    pub passes: u32,
    /// Calibration file of the force law (written by `washboard calibrate
    /// reduced`), relative to this file. Default: none, which uses the
    /// coefficients of `washboard_reduced::ForceLaw::default()` (our
    /// choice: the calibration's fit is refused, see the README).
    #[serde(default)]
    pub calibration: Option<PathBuf>,
    /// `c` in the sand flux `q = c z v` pushed by the wheel; not
    /// calibrated (our choice). Default: 0.05.
    #[serde(default = "default_flux", deserialize_with = "unit_interval")]
    pub flux_coefficient: f64,
    /// Wheel samples written per pass; must divide into `cells`. Default: 1024.
    #[serde(default = "default_wheel_samples")]
    pub wheel_samples: u32,
    /// Default: 1.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_flux() -> f64 {
    0.05
}
fn default_wheel_samples() -> u32 {
    1024
}
fn unit_interval<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, |v| (0.0..=1.0).contains(&v), "between 0 and 1")
}

/// A force-law calibration of the reduced model, as written by `washboard
/// calibrate reduced`: the fitted coefficients, the DEM set-up they were
/// measured on, and every measurement with its residual.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReducedCalibration {
    /// The command line that produced the file.
    pub command: String,
    /// When it was produced (RFC 3339, UTC).
    pub created: String,
    pub force_law: ForceLawFit,
    /// The DEM parameters of the measurements (free-form record).
    #[serde(default)]
    pub dem: toml::Table,
    /// The grid of measurements.
    #[serde(default)]
    pub measurements: Vec<ForceMeasurement>,
}

/// Fitted force-law coefficients (dimensionless) and the fit quality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceLawFit {
    /// `delta` of the dynamic term `delta rho v^2 z`.
    #[serde(deserialize_with = "non_negative")]
    pub dynamic: f64,
    /// `mu` of the plastic term `mu rho g z^2`.
    #[serde(deserialize_with = "positive")]
    pub plastic: f64,
    #[serde(default)]
    pub dynamic_stderr: f64,
    #[serde(default)]
    pub plastic_stderr: f64,
    /// Root mean square of the relative residuals.
    #[serde(default)]
    pub rms_relative_residual: f64,
}

/// One DEM drag: the wheel held at a depth below the settled bed's mean
/// surface and driven at a speed, and the bed's mean force on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceMeasurement {
    pub speed_m_s: f64,
    /// Depth of the wheel's lowest point below the mean surface.
    pub depth_m: f64,
    /// Mean vertical force of the bed on the wheel over the window.
    pub lift_n: f64,
    /// Standard error of `lift_n` (from block means).
    #[serde(default)]
    pub lift_stderr_n: f64,
    /// Mean lift over the first and second half of the window.
    #[serde(default)]
    pub lift_halves_n: Vec<f64>,
    /// Mean horizontal force of the bed against the motion.
    pub drag_n: f64,
    /// 2D bed density of the DEM bed.
    pub bed_density_kg_m2: f64,
    /// `(F_fit - F) / F` of the lift.
    pub relative_residual: f64,
    /// Fraction of the window the wheel touched a grain.
    #[serde(default)]
    pub contact_fraction: f64,
    /// Force samples over the window.
    #[serde(default)]
    pub samples: u32,
}

impl ReducedCalibration {
    /// Reads and checks a calibration file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        toml::from_str(&text).map_err(|e| Error::from_toml(path, &text, &e))
    }
}

fn default_cells() -> u32 {
    4096
}
fn default_rho2d() -> f64 {
    30.0
}
fn default_repose() -> f64 {
    32.0
}
fn default_roughness() -> f64 {
    1e-4
}
fn default_passes() -> u32 {
    200
}

/// The plausible rig: a table no faster than 5 Hz or 10 m/s at the track
/// (the paper's ran 0.2-0.8 Hz, bed speeds up to 3.3 m/s; above 10 m/s a
/// 100 mm wheel on sand is a projectile, not a washboard experiment).
pub const MAX_ROTATION_HZ: f64 = 5.0;
pub const MAX_TRACK_SPEED_M_S: f64 = 10.0;
/// The potentiometer's full scale spans 5 deg (about 29 mm of wheel
/// travel on the paper's 330 mm arm, the least that holds a ripple and a
/// flight) to ten turns (a multi-turn potentiometer).
pub const MIN_ARM_TRAVEL_DEG: f64 = 5.0;
pub const MAX_ARM_TRAVEL_DEG: f64 = 3600.0;
/// The profiler's 16-bit range spans 5 mm (a bed's ripples reach 10-40 mm,
/// so less cannot hold one) to 10 m (no laser profiler of this kind).
pub const MIN_PROFILER_RANGE_M: f64 = 5e-3;
pub const MAX_PROFILER_RANGE_M: f64 = 10.0;

// --- range checks that run inside deserialisation, so that the TOML
// parser attaches the line of the offending value to the error.

fn checked<'de, D: Deserializer<'de>>(
    d: D,
    ok: fn(f64) -> bool,
    what: &str,
) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if ok(v) {
        Ok(v)
    } else {
        Err(serde::de::Error::custom(format!(
            "{v} is out of range: must be {what}"
        )))
    }
}

fn positive<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, |v| v.is_finite() && v > 0.0, "a finite number > 0")
}
fn non_negative<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, |v| v.is_finite() && v >= 0.0, "a finite number >= 0")
}
fn finite<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, f64::is_finite, "finite")
}
fn probability<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, |v| (0.0..=1.0).contains(&v), "between 0 and 1")
}
fn fraction<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, |v| (0.0..1.0).contains(&v), "at least 0 and below 1")
}
fn restitution<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    checked(d, |v| v > 0.0 && v <= 1.0, "above 0 and at most 1")
}
fn optional_positive<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    positive(d).map(Some)
}

impl RigConfig {
    /// Reads and checks a rig or scene file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses and checks rig-file text; `path` is only used in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let config: RigConfig =
            toml::from_str(text).map_err(|e| Error::from_toml(path, text, &e))?;
        config.check(text, path)?;
        Ok(config)
    }

    /// The checks that involve more than one value.
    fn check(&self, text: &str, path: &Path) -> Result<()> {
        let required: &[(&str, bool)] = match self.kind {
            RigKind::Physical => &[
                ("table", self.table.is_some()),
                ("wheel", self.wheel.is_some()),
                ("arm", self.arm.is_some()),
                ("profiler", self.profiler.is_some()),
                ("trigger", self.trigger.is_some()),
                ("ports", self.ports.is_some()),
            ],
            RigKind::Emulated => &[
                ("table", self.table.is_some()),
                ("wheel", self.wheel.is_some()),
                ("arm", self.arm.is_some()),
                ("profiler", self.profiler.is_some()),
                ("trigger", self.trigger.is_some()),
                ("emulator", self.emulator.is_some()),
            ],
            RigKind::Dem => &[("dem", self.dem.is_some())],
            RigKind::Reduced => &[
                ("table", self.table.is_some()),
                ("wheel", self.wheel.is_some()),
                ("reduced", self.reduced.is_some()),
            ],
        };
        if let Some((section, _)) = required.iter().find(|(_, present)| !present) {
            return Err(semantic_error(
                path,
                text,
                "kind",
                format!("kind `{}` needs a [{section}] section", self.kind.as_str()),
            ));
        }
        if self.kind == RigKind::Dem && self.wheel.is_some() {
            return Err(semantic_error(
                path,
                text,
                "kind",
                "a DEM scene sizes its wheel by [dem] wheel_diameter_ratio and wheel_density_ratio; remove [wheel]".into(),
            ));
        }
        if let Some(dem) = &self.dem
            && dem.restitution_tolerance.is_some()
            && dem.dt_over_tc.is_some()
        {
            return Err(semantic_error(
                path,
                text,
                "dt_over_tc",
                "give either restitution_tolerance (the step chosen by accuracy) or dt_over_tc (a fixed fraction of t_c), not both".into(),
            ));
        }
        if let Some(table) = &self.table
            && table.track_radius_m > table.diameter_m / 2.0
        {
            return Err(semantic_error(
                path,
                text,
                "track_radius_m",
                format!(
                    "track radius {} m lies outside a table of diameter {} m",
                    table.track_radius_m, table.diameter_m
                ),
            ));
        }
        if let Some(arm) = &self.arm
            && !(1000.0..=5000.0).contains(&arm.sample_rate_hz)
        {
            return Err(semantic_error(
                path,
                text,
                "sample_rate_hz",
                format!(
                    "{} Hz is out of range: the arm ADC runs at 1 to 5 kHz",
                    arm.sample_rate_hz
                ),
            ));
        }
        self.check_plausible(text, path)
    }

    /// Values that parse but that no rig can have: a calibration that maps
    /// every count to one angle or height, a converter of no or too many
    /// bits, a table faster than any washboard experiment. Each names its
    /// key and the bound, so that a typo is caught by `check` rather than
    /// by a session that is 100 % airborne.
    fn check_plausible(&self, text: &str, path: &Path) -> Result<()> {
        let refuse = |key: &str, message: String| Err(semantic_error(path, text, key, message));
        if let Some(table) = &self.table {
            let v = table.nominal_speed_m_s();
            if table.rotation_hz > MAX_ROTATION_HZ || v > MAX_TRACK_SPEED_M_S {
                return refuse(
                    "rotation_hz",
                    format!(
                        "{} Hz turns the track at {v:.1} m/s: a washboard table runs below \
                         {MAX_ROTATION_HZ} Hz and {MAX_TRACK_SPEED_M_S} m/s (the paper's: \
                         0.2-0.8 Hz, up to 3.3 m/s)",
                        table.rotation_hz
                    ),
                );
            }
        }
        if let Some(arm) = &self.arm {
            let p = &arm.potentiometer;
            if !(1..=16).contains(&p.adc_bits) {
                return refuse(
                    "adc_bits",
                    format!("{} bits: the arm's ADC has 1 to 16", p.adc_bits),
                );
            }
            let travel_deg = p.deg_per_count.abs() * f64::from((1u32 << p.adc_bits) - 1);
            if !(MIN_ARM_TRAVEL_DEG..=MAX_ARM_TRAVEL_DEG).contains(&travel_deg) {
                return refuse(
                    "deg_per_count",
                    format!(
                        "{} deg per count spans {travel_deg:.3} deg over the {}-bit ADC: the \
                         potentiometer's full scale must span {MIN_ARM_TRAVEL_DEG} to \
                         {MAX_ARM_TRAVEL_DEG} deg (it must not be 0)",
                        p.deg_per_count, p.adc_bits
                    ),
                );
            }
        }
        if let Some(profiler) = &self.profiler {
            let m = profiler.calibration.m_per_count.abs();
            let range_m = m * f64::from(u16::MAX);
            if !(MIN_PROFILER_RANGE_M..=MAX_PROFILER_RANGE_M).contains(&range_m) {
                return refuse(
                    "m_per_count",
                    format!(
                        "{} m per count spans {range_m:.4} m over the profiler's 16-bit \
                         range: it must span {MIN_PROFILER_RANGE_M} to {MAX_PROFILER_RANGE_M} m \
                         (it must not be 0)",
                        profiler.calibration.m_per_count
                    ),
                );
            }
        }
        Ok(())
    }

    /// Length of the periodic track coordinate of sessions this source
    /// writes: the table track, or the DEM box.
    pub fn circumference_m(&self) -> Option<f64> {
        match (&self.dem, &self.table) {
            (Some(dem), _) if self.kind == RigKind::Dem => Some(dem.periodic_length_m),
            (_, Some(table)) => Some(table.circumference_m()),
            _ => None,
        }
    }

    /// The file as a TOML table, for the full copy kept in `session.toml`.
    pub fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self).unwrap_or_default()
    }

    /// What a session recorded from this rig or scene says of its source:
    /// the kind follows the file's kind, and the whole file is kept.
    pub fn source(&self) -> crate::meta::Source {
        use crate::meta::SourceKind;
        crate::meta::Source {
            kind: match self.kind {
                RigKind::Physical => SourceKind::Rig,
                RigKind::Emulated => SourceKind::Emulated,
                RigKind::Dem => SourceKind::Dem,
                RigKind::Reduced => SourceKind::Reduced,
            },
            name: self.name.clone(),
            description: self.to_table(),
        }
    }
}

/// The sections every rig (physical or emulated) has.
#[derive(Debug, Clone, Copy)]
pub struct RigSections<'a> {
    pub table: &'a TableConfig,
    pub wheel: &'a WheelConfig,
    pub arm: &'a ArmConfig,
    pub profiler: &'a ProfilerConfig,
    pub trigger: &'a TriggerConfig,
}

impl RigConfig {
    /// The rig's sections, or which one is missing. Parsing guarantees them
    /// for `physical` and `emulated` files; a config built in code, or of
    /// another kind, may lack them.
    pub fn rig_sections(&self) -> std::result::Result<RigSections<'_>, String> {
        let missing = |s: &str| format!("the rig file has no [{s}] section");
        Ok(RigSections {
            table: self.table.as_ref().ok_or_else(|| missing("table"))?,
            wheel: self.wheel.as_ref().ok_or_else(|| missing("wheel"))?,
            arm: self.arm.as_ref().ok_or_else(|| missing("arm"))?,
            profiler: self.profiler.as_ref().ok_or_else(|| missing("profiler"))?,
            trigger: self.trigger.as_ref().ok_or_else(|| missing("trigger"))?,
        })
    }
}

/// An error found after parsing, located at the first line that sets `key`.
fn semantic_error(path: &Path, text: &str, key: &str, message: String) -> Error {
    let offset = text
        .lines()
        .scan(0usize, |pos, line| {
            let start = *pos;
            *pos += line.len() + 1;
            Some((start, line))
        })
        .find(|(_, line)| {
            line.trim_start()
                .strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(0, |(start, _)| start);
    let (line, column) = line_column(text, offset);
    Error::Toml {
        path: PathBuf::from(path),
        line,
        column,
        key: Some(key.to_string()),
        message,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const MINIMAL_REDUCED: &str = r#"
kind = "reduced"
name = "test"

[table]
diameter_m = 1.0
track_radius_m = 0.45
rotation_hz = 0.6

[wheel]
mass_kg = 0.5
diameter_m = 0.1
width_m = 0.02

[reduced]
"#;

    fn err(text: &str) -> Error {
        RigConfig::parse(text, Path::new("x.toml")).unwrap_err()
    }

    #[test]
    fn minimal_reduced_scene_takes_documented_defaults() {
        let c = RigConfig::parse(MINIMAL_REDUCED, Path::new("x.toml")).unwrap();
        let r = c.reduced.as_ref().unwrap();
        assert_eq!(r.cells, 4096);
        assert_eq!(r.passes, 200);
        assert_eq!(c.wheel.as_ref().unwrap().shape, WheelShape::Disk);
        let circ = c.circumference_m().unwrap();
        assert!((circ - 2.0 * std::f64::consts::PI * 0.45).abs() < 1e-12);
    }

    #[test]
    fn the_bed_density_is_read_under_its_new_and_its_old_name() {
        let parse = |line: &str| {
            let text = MINIMAL_REDUCED.replace("[reduced]", &format!("[reduced]\n{line}"));
            let c = RigConfig::parse(&text, Path::new("x.toml")).unwrap();
            c.reduced.unwrap().bed_density_kg_m2
        };
        assert_eq!(parse(""), 30.0);
        assert_eq!(parse("bed_density_kg_m2 = 2.5"), 2.5);
        assert_eq!(parse("bed_density_kg_per_m = 3.5"), 3.5);
        // Both at once is a mistake, not a silent choice.
        let both = MINIMAL_REDUCED.replace(
            "[reduced]",
            "[reduced]\nbed_density_kg_m2 = 2.5\nbed_density_kg_per_m = 3.5",
        );
        assert!(RigConfig::parse(&both, Path::new("x.toml")).is_err());
    }

    #[test]
    fn unknown_key_names_line_and_key() {
        let text = MINIMAL_REDUCED.replace("width_m = 0.02", "width_m = 0.02\ncolour = \"red\"");
        match err(&text) {
            Error::Toml {
                line, key, message, ..
            } => {
                assert_eq!(line, 14);
                assert_eq!(key.as_deref(), Some("colour"));
                assert!(message.contains("unknown field"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn wrong_type_names_line_and_key() {
        let text = MINIMAL_REDUCED.replace("mass_kg = 0.5", "mass_kg = \"heavy\"");
        match err(&text) {
            Error::Toml { line, key, .. } => {
                assert_eq!(line, 11);
                assert_eq!(key.as_deref(), Some("mass_kg"));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn out_of_range_value_names_line() {
        let text = MINIMAL_REDUCED.replace("mass_kg = 0.5", "mass_kg = -0.5");
        let e = err(&text);
        let shown = e.to_string();
        assert!(shown.starts_with("x.toml:11:"), "{shown}");
        assert!(shown.contains("mass_kg"), "{shown}");
        assert!(shown.contains("> 0"), "{shown}");
    }

    #[test]
    fn missing_section_for_kind_is_an_error_at_kind() {
        let text = MINIMAL_REDUCED.replace("[reduced]", "");
        let shown = err(&text).to_string();
        assert!(shown.starts_with("x.toml:2:"), "{shown}");
        assert!(shown.contains("[reduced]"), "{shown}");
    }

    #[test]
    fn track_outside_table_is_rejected() {
        let text = MINIMAL_REDUCED.replace("track_radius_m = 0.45", "track_radius_m = 0.6");
        let shown = err(&text).to_string();
        assert!(shown.starts_with("x.toml:7:"), "{shown}");
    }

    #[test]
    fn config_round_trips_through_a_toml_table() {
        let c = RigConfig::parse(MINIMAL_REDUCED, Path::new("x.toml")).unwrap();
        let table = c.to_table();
        let back: RigConfig = table.try_into().unwrap();
        assert_eq!(back, c);
    }

    const MINIMAL_DEM: &str = "kind = \"dem\"\nname = \"t\"\n\n[dem]\nperiodic_length_m = 0.4\n";

    #[test]
    fn a_dem_step_is_a_tolerance_or_a_fraction_of_t_c_not_both() {
        let c = RigConfig::parse(MINIMAL_DEM, Path::new("x.toml")).unwrap();
        let dem = c.dem.as_ref().unwrap();
        assert_eq!((dem.restitution_tolerance, dem.dt_over_tc), (None, None));
        let text = format!("{MINIMAL_DEM}restitution_tolerance = 0.002\n");
        let c = RigConfig::parse(&text, Path::new("x.toml")).unwrap();
        assert_eq!(c.dem.as_ref().unwrap().restitution_tolerance, Some(0.002));
        let text = format!("{MINIMAL_DEM}restitution_tolerance = 0.002\ndt_over_tc = 0.02\n");
        let shown = err(&text).to_string();
        assert!(shown.starts_with("x.toml:7:"), "{shown}");
        assert!(shown.contains("not both"), "{shown}");
        let text = format!("{MINIMAL_DEM}dt_over_tc = -0.02\n");
        let shown = err(&text).to_string();
        assert!(
            shown.starts_with("x.toml:6:") && shown.contains("> 0"),
            "{shown}"
        );
    }
}
