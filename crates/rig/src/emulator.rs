//! The emulated rig: both devices' protocols spoken on pseudo-terminals,
//! as the real devices would, over a synthetic bed and a wheel that
//! follows it (and flies off crests when the bed falls away faster than
//! gravity can pull the wheel down).
//!
//! Each device gets a pseudo-terminal pair; its slave is reachable under a
//! fixed path, a symlink in the emulator's directory (`DIR/arm`,
//! `DIR/profiler`), so that an unplug (the pair closed, the link removed)
//! and replug (a new pair behind the same link) look to the recorder like
//! a USB device going away and coming back under the same name.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};
use washboard_session::RigConfig;
use washboard_session::config::{EmulatorConfig, PortName};

use crate::bed::{Rng, SyntheticBed};
use crate::calibration::Calibration;
use crate::frame::{FrameDecoder, encode_frame};
use crate::protocol::{
    ARM_CLOCK_MODULUS_US, Command, DeviceMessage, PROFILER_CLOCK_MODULUS_US, nak,
};

/// Firmware versions the emulated devices report.
pub const ARM_VERSION: (u8, u8, u8) = (2, 1, 0);
pub const PROFILER_VERSION: (u8, u8, u8) = (4, 0, 3);

/// Samples per arm frame (10 ms at 2 kHz).
const ARM_BATCH: usize = 20;
/// Emulated time advanced per step of the loop.
const TICK_S: f64 = 0.005;

/// A running emulator.
#[derive(Debug)]
pub struct Emulator {
    pub arm_path: PathBuf,
    pub profiler_path: PathBuf,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<Result<(), String>>>,
}

impl Emulator {
    /// Creates the pseudo-terminals under `dir` and starts the devices.
    pub fn start(rig: &RigConfig, dir: &Path) -> Result<Emulator, String> {
        let world = World::new(rig)?;
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let arm_path = dir.join("arm");
        let profiler_path = dir.join("profiler");
        let arm = Pty::open(&arm_path)?;
        let profiler = Pty::open(&profiler_path)?;
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("emulator".into())
            .spawn(move || world.run(arm, profiler, &stop_flag))
            .map_err(|e| e.to_string())?;
        Ok(Emulator {
            arm_path,
            profiler_path,
            stop,
            thread: Some(thread),
        })
    }

    /// Stops the devices and removes the port links.
    pub fn stop(mut self) -> Result<(), String> {
        self.stop.store(true, Ordering::SeqCst);
        let result = match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|_| Err("emulator thread panicked".into())),
            None => Ok(()),
        };
        let _ = std::fs::remove_file(&self.arm_path);
        let _ = std::fs::remove_file(&self.profiler_path);
        result
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// One device's pseudo-terminal pair behind a fixed path.
struct Pty {
    link: PathBuf,
    master: Option<TTYPort>,
    /// Kept open so the master does not see a hang-up while the recorder
    /// reopens the port.
    _slave: Option<TTYPort>,
    decoder: FrameDecoder,
}

impl Pty {
    fn open(link: &Path) -> Result<Pty, String> {
        let mut pty = Pty {
            link: link.to_path_buf(),
            master: None,
            _slave: None,
            decoder: FrameDecoder::new(),
        };
        pty.plug()?;
        Ok(pty)
    }

    fn plug(&mut self) -> Result<(), String> {
        let (mut master, mut slave) =
            TTYPort::pair().map_err(|e| format!("cannot create a pseudo-terminal: {e}"))?;
        slave.set_exclusive(false).map_err(|e| e.to_string())?;
        // Writes wait this long for a slow reader before data is lost;
        // reads only take what is there (see `commands`).
        master
            .set_timeout(Duration::from_millis(200))
            .map_err(|e| e.to_string())?;
        let name = slave.name().ok_or("pseudo-terminal without a name")?;
        let _ = std::fs::remove_file(&self.link);
        std::os::unix::fs::symlink(&name, &self.link)
            .map_err(|e| format!("{}: {e}", self.link.display()))?;
        self.master = Some(master);
        self._slave = Some(slave);
        self.decoder = FrameDecoder::new();
        Ok(())
    }

    fn unplug(&mut self) {
        let _ = std::fs::remove_file(&self.link);
        self.master = None;
        self._slave = None;
    }

    /// Commands that arrived since the last call, with their type byte
    /// (kept for the NAK of a command this device does not know).
    fn commands(&mut self) -> Vec<(u8, Option<Command>)> {
        let mut out = Vec::new();
        let Some(master) = self.master.as_mut() else {
            return out;
        };
        let mut buf = [0u8; 512];
        while master.bytes_to_read().is_ok_and(|n| n > 0) {
            match master.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => self.decoder.push(&buf[..n], |p| {
                    let code = p.first().copied().unwrap_or(0);
                    out.push((code, Command::decode(p).map(|c| c.1)));
                }),
            }
        }
        out
    }

    fn send(&mut self, bytes: &[u8]) {
        if let Some(master) = self.master.as_mut() {
            // A full buffer (no reader) loses data, as a real UART would.
            let _ = master.write_all(bytes);
        }
    }
}

/// Per-device protocol state.
struct DeviceState {
    started: bool,
    seq: u16,
}

impl DeviceState {
    fn next_seq(&mut self) -> u16 {
        let s = self.seq;
        self.seq = self.seq.wrapping_add(1);
        s
    }
}

struct World {
    bed: SyntheticBed,
    rng: Rng,
    calibration: Calibration,
    period_s: f64,
    adc_rate_hz: f64,
    profiler_rate_hz: f64,
    points: usize,
    config: EmulatorConfig,
    wheel_z_m: f64,
    wheel_vz_m_s: f64,
    last_x_m: f64,
    /// The bed of the current rotation on a fine grid (cheap lookups).
    profile_cells: Vec<f64>,
}

impl World {
    /// The devices' world for a rig file with an `[emulator]` section.
    fn new(rig: &RigConfig) -> Result<World, String> {
        let config = rig
            .emulator
            .clone()
            .ok_or_else(|| "the rig file has no [emulator] section".to_string())?;
        let calibration = Calibration::from_rig(rig)?;
        let sections = rig.rig_sections()?;
        let table = sections.table.clone();
        Ok(World {
            bed: SyntheticBed::new(
                table.circumference_m(),
                table.nominal_speed_m_s(),
                config.critical_speed_m_s,
                config.seed,
            ),
            rng: Rng::new(config.seed ^ 0xA5A5),
            calibration,
            period_s: 1.0 / table.rotation_hz,
            adc_rate_hz: sections.arm.sample_rate_hz,
            profiler_rate_hz: sections.profiler.sample_rate_hz,
            points: sections.profiler.points_per_profile.clamp(1, 255) as usize,
            config,
            wheel_z_m: 0.0,
            wheel_vz_m_s: 0.0,
            last_x_m: 0.0,
            profile_cells: Vec::new(),
        })
    }

    fn refresh_bed(&mut self) {
        let n = 8192;
        let c = self.calibration.circumference_m;
        self.profile_cells = (0..n)
            .map(|i| self.bed.height_m(i as f64 * c / n as f64))
            .collect();
    }

    fn bed_at(&self, x_m: f64) -> f64 {
        let n = self.profile_cells.len();
        let c = self.calibration.circumference_m;
        let u = x_m.rem_euclid(c) / c * n as f64;
        let i = (u as usize).min(n - 1);
        let f = u - i as f64;
        self.profile_cells[i] * (1.0 - f) + self.profile_cells[(i + 1) % n] * f
    }

    /// The wheel's lowest point after `dt_s`, over the bed at `x_m`: in
    /// free flight under gravity unless the bed is at or above it.
    ///
    /// A wheel on the bed leaves it with the bed's vertical velocity under
    /// it: the slope of the bed as it is now, between the previous and the
    /// present position. Differencing against the height remembered from
    /// the previous sample instead would read the bed's once-per-rotation
    /// growth and drift (and the step at the seam) as a velocity of metres
    /// per second, and launch the wheel to the arm's end stop.
    fn step_wheel(&mut self, x_m: f64, dt_s: f64) -> f64 {
        let bed = self.bed_at(x_m);
        self.wheel_vz_m_s -= 9.81 * dt_s;
        self.wheel_z_m += self.wheel_vz_m_s * dt_s;
        if self.wheel_z_m <= bed {
            self.wheel_z_m = bed;
            self.wheel_vz_m_s = (bed - self.bed_at(self.last_x_m)) / dt_s;
        }
        self.last_x_m = x_m;
        self.wheel_z_m
    }

    fn device_us(&mut self, t_s: f64, modulus: u64) -> u32 {
        let drift = 1.0 + self.config.faults.clock_drift_ppm * 1e-6;
        let jitter = self.config.faults.clock_jitter_s * self.rng.normal();
        let us = ((t_s * drift + jitter).max(0.0) * 1e6) as u64;
        (us % modulus) as u32
    }

    fn send(&mut self, pty: &mut Pty, message: &DeviceMessage, stalled: bool) {
        let faults = &self.config.faults;
        if stalled || (faults.drop_frame_rate > 0.0 && self.rng.uniform() < faults.drop_frame_rate)
        {
            return;
        }
        let mut bytes = encode_frame(&message.encode());
        if faults.corrupt_byte_rate > 0.0 {
            let rate = faults.corrupt_byte_rate;
            for b in &mut bytes {
                if self.rng.uniform() < rate {
                    *b ^= 1 << (self.rng.next_u64() % 8);
                }
            }
        }
        pty.send(&bytes);
    }

    fn answer(&mut self, pty: &mut Pty, state: &mut DeviceState, is_arm: bool) {
        for (code, command) in pty.commands() {
            let seq = state.next_seq();
            // Each device knows only its own commands.
            let command = command.filter(|c| c.is_arm() == is_arm);
            let reply = match command {
                None => DeviceMessage::Nak {
                    seq,
                    command: code,
                    code: nak::UNKNOWN_COMMAND,
                    text: format!("command 0x{code:02x} is not known to this device"),
                },
                Some(Command::ArmGetVersion | Command::ProfilerGetVersion) => {
                    let (major, minor, patch) = if is_arm {
                        ARM_VERSION
                    } else {
                        PROFILER_VERSION
                    };
                    DeviceMessage::Version {
                        seq,
                        major,
                        minor,
                        patch,
                        text: if is_arm {
                            "washboard-arm emulated"
                        } else {
                            "laser profiler emulated"
                        }
                        .into(),
                    }
                }
                Some(
                    c @ (Command::ArmSetRate { rate_hz } | Command::ProfilerSetRate { rate_hz }),
                ) => {
                    // The arm ADC runs at 1 to 5 kHz; the profiler at any rate.
                    let range = if is_arm { 1000..=5000 } else { 1..=u16::MAX };
                    if range.contains(&rate_hz) {
                        let hz = f64::from(rate_hz);
                        if is_arm {
                            self.adc_rate_hz = hz;
                        } else {
                            self.profiler_rate_hz = hz;
                        }
                        DeviceMessage::Ack {
                            seq,
                            command: c.code(),
                        }
                    } else {
                        DeviceMessage::Nak {
                            seq,
                            command: c.code(),
                            code: nak::BAD_ARGUMENT,
                            text: format!(
                                "rate {rate_hz} Hz outside {}..{}",
                                range.start(),
                                range.end()
                            ),
                        }
                    }
                }
                Some(c @ (Command::ArmStart | Command::ProfilerStart)) => {
                    state.started = true;
                    DeviceMessage::Ack {
                        seq,
                        command: c.code(),
                    }
                }
                Some(c @ (Command::ArmStop | Command::ProfilerStop)) => {
                    state.started = false;
                    DeviceMessage::Ack {
                        seq,
                        command: c.code(),
                    }
                }
                Some(c @ Command::ProfilerSetExposure { .. }) => DeviceMessage::Ack {
                    seq,
                    command: c.code(),
                },
            };
            pty.send(&encode_frame(&reply.encode()));
        }
    }

    fn run(mut self, mut arm: Pty, mut profiler: Pty, stop: &AtomicBool) -> Result<(), String> {
        let mut arm_state = DeviceState {
            started: false,
            seq: 0,
        };
        let mut profiler_state = DeviceState {
            started: false,
            seq: 0,
        };
        self.refresh_bed();
        let speedup = self.config.speedup;
        let wall_start = Instant::now();
        let mut t_s = 0.0f64; // emulated time
        let mut next_adc_s = 0.0f64;
        let mut next_profile_s = 0.0f64;
        let mut next_trigger_s = 0.0f64;
        let mut batch: Vec<u16> = Vec::with_capacity(ARM_BATCH);
        let mut batch_t0 = 0.0;
        let mut unplugged_until: Option<f64> = None;
        let faults = self.config.faults.clone();
        while !stop.load(Ordering::SeqCst) {
            // Pace emulated time against the wall clock.
            let target = wall_start + Duration::from_secs_f64(t_s / speedup);
            if let Some(wait) = target.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            self.answer(&mut arm, &mut arm_state, true);
            self.answer(&mut profiler, &mut profiler_state, false);

            let stalled = faults
                .stall_at_s
                .is_some_and(|a| t_s >= a && t_s < a + faults.stall_s);
            if let Some(at) = faults.unplug_at_s {
                let pty = match faults.unplug_port {
                    PortName::Arm => &mut arm,
                    PortName::Profiler => &mut profiler,
                };
                if unplugged_until.is_none()
                    && t_s >= at
                    && pty.master.is_some()
                    && t_s < at + faults.unplug_s
                {
                    pty.unplug();
                    unplugged_until = Some(at + faults.unplug_s);
                }
                if let Some(until) = unplugged_until
                    && t_s >= until
                    && pty.master.is_none()
                {
                    pty.plug()?;
                    // A replugged device powers up stopped.
                    match faults.unplug_port {
                        PortName::Arm => arm_state.started = false,
                        PortName::Profiler => profiler_state.started = false,
                    }
                }
            }

            let tick_end = t_s + TICK_S;
            // Trigger pulses and the bed's evolution, once per rotation.
            while next_trigger_s < tick_end {
                if next_trigger_s > 0.0 {
                    self.bed.advance();
                    self.refresh_bed();
                }
                if arm_state.started {
                    let seq = arm_state.next_seq();
                    let t_us = self.device_us(next_trigger_s, ARM_CLOCK_MODULUS_US);
                    self.send(
                        &mut arm,
                        &DeviceMessage::Trigger {
                            seq,
                            t_us,
                            rising: true,
                        },
                        stalled,
                    );
                }
                next_trigger_s += self.period_s;
            }
            // Arm samples, in batches.
            let adc_dt = 1.0 / self.adc_rate_hz;
            while next_adc_s < tick_end {
                let phase = (next_adc_s / self.period_s).fract();
                let z = self.step_wheel(self.calibration.wheel_x_m(phase), adc_dt);
                if batch.is_empty() {
                    batch_t0 = next_adc_s;
                }
                batch.push(self.calibration.counts_for_wheel_bottom(z));
                if batch.len() == ARM_BATCH {
                    if arm_state.started {
                        let seq = arm_state.next_seq();
                        let t_first_us = self.device_us(batch_t0, ARM_CLOCK_MODULUS_US);
                        let message = DeviceMessage::Samples {
                            seq,
                            t_first_us,
                            period_us: (adc_dt * 1e6).round() as u16,
                            counts: std::mem::take(&mut batch),
                        };
                        self.send(&mut arm, &message, stalled);
                    }
                    batch.clear();
                }
                next_adc_s += adc_dt;
            }
            // Profiles.
            while next_profile_s < tick_end {
                if profiler_state.started {
                    let phase = (next_profile_s / self.period_s).fract();
                    let h = self.bed_at(self.calibration.profiler_x_m(phase));
                    let raw = (0..self.points)
                        .map(|_| {
                            let noisy = h + self.config.bed_noise_m * self.rng.normal();
                            self.calibration.raw_for_bed_height(noisy)
                        })
                        .collect();
                    let seq = profiler_state.next_seq();
                    let t_us = self.device_us(next_profile_s, PROFILER_CLOCK_MODULUS_US);
                    self.send(
                        &mut profiler,
                        &DeviceMessage::Profile { seq, t_us, raw },
                        stalled,
                    );
                }
                next_profile_s += 1.0 / self.profiler_rate_hz;
            }
            t_s = tick_end;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// The README's emulated rig runs above its onset, so its ripples grow
    /// and drift every rotation; the wheel riding them must stay on the
    /// arm's travel (no sample at an ADC rail) and never fly higher than
    /// ripples of a few millimetres can throw it.
    #[test]
    fn the_wheel_rides_a_growing_drifting_bed_without_reaching_a_rail() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../rig-config/emulated.toml");
        let rig = RigConfig::load(&path).unwrap();
        let mut world = World::new(&rig).unwrap();
        world.refresh_bed();
        let dt = 1.0 / world.adc_rate_hz;
        let per_rotation = (world.period_s / dt).round() as usize;
        let (mut rails, mut highest_m, mut bed_peak_m) = (0usize, 0.0f64, 0.0f64);
        for rotation in 0..80 {
            if rotation > 0 {
                world.bed.advance();
                world.refresh_bed();
            }
            for k in 0..per_rotation {
                let phase = k as f64 / per_rotation as f64;
                let z = world.step_wheel(world.calibration.wheel_x_m(phase), dt);
                let counts = world.calibration.counts_for_wheel_bottom(z);
                rails += usize::from(!world.calibration.arm_counts_valid(counts));
                highest_m = highest_m.max(z);
            }
            bed_peak_m = world
                .profile_cells
                .iter()
                .copied()
                .fold(bed_peak_m, f64::max);
        }
        assert!(bed_peak_m > 2e-3, "the bed never rippled ({bed_peak_m} m)");
        assert_eq!(rails, 0, "samples at a rail");
        assert!(
            highest_m < bed_peak_m + 0.02,
            "the wheel flew to {highest_m} m over a bed peaking at {bed_peak_m} m"
        );
    }
}
