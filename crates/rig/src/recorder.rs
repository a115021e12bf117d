//! The recorder: opens both ports, configures the devices, splits the
//! streams into rotations at trigger pulses, resamples them onto the track
//! coordinate and appends every complete rotation to the session as it
//! ends.
//!
//! One thread per port reads frames (and reopens the port by path, with
//! backoff, when it disappears); the calling thread assembles rotations.
//! Arm samples and trigger edges share the controller's clock, so the
//! wheel track needs no clock mapping; profiler samples are placed on the
//! rotation through both devices' running fits onto host time.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use washboard_session::config::{Parity, PortConfig, PortName, RigConfig};
use washboard_session::{
    BedProfile, Event, EventKind, Rotation, RunParameters, SessionMeta, SessionWriter, Status,
    WheelTrack,
};

use crate::calibration::Calibration;
use crate::clock::{ClockMap, Unwrapper};
use crate::device::DeviceError;
use crate::driver::{Driver, Opener, ProtocolDriver};
use crate::frame::FrameStats;
use crate::protocol::{ARM_CLOCK_MODULUS_US, Command, DeviceMessage, PROFILER_CLOCK_MODULUS_US};

/// Errors that end a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error(transparent)]
    Device(#[from] DeviceError),
    #[error(transparent)]
    Session(#[from] washboard_session::Error),
    #[error("{0}")]
    Setup(String),
}

/// When to stop. With neither limit, the recording runs until `stop` is
/// set (Ctrl-C).
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub rotations: Option<u32>,
    pub duration_s: Option<f64>,
    pub stop: Arc<AtomicBool>,
    /// How long a device may take to answer a command. Default: 1 s.
    pub command_timeout: Duration,
}

impl Default for RecordOptions {
    fn default() -> Self {
        RecordOptions {
            rotations: None,
            duration_s: None,
            stop: Arc::new(AtomicBool::new(false)),
            command_timeout: Duration::from_secs(1),
        }
    }
}

/// What the live status line shows after each rotation.
#[derive(Debug, Clone, Default)]
pub struct LiveStatus {
    pub rotation: u32,
    pub rotations_written: usize,
    pub speed_m_s: f64,
    pub dropped_frames: u64,
    pub bad_frames: u64,
    pub elapsed_s: f64,
}

/// The result of a recording.
#[derive(Debug, Clone)]
pub struct RecordOutcome {
    pub meta: SessionMeta,
    pub rotations: usize,
    pub dropped_frames: u64,
    pub bad_frames: u64,
}

/// Where the two devices are.
#[derive(Debug, Clone)]
pub struct PortPaths {
    pub arm: PortConfig,
    pub profiler: PortConfig,
    /// Open the ports shared rather than exclusive (`TIOCEXCL` and an
    /// exclusive `flock`): needed for the emulator's pseudo-terminals,
    /// whose emulator side keeps a handle open. Real devices are opened
    /// exclusive, so a second recorder cannot steal their bytes.
    pub shared: bool,
    /// Where each path came from (`the rig file's [ports.arm]`,
    /// `--arm-port`, `the emulator`), named in errors.
    pub arm_from: String,
    pub profiler_from: String,
}

impl PortPaths {
    /// Both ports at the given paths with default line settings, shared
    /// (for the emulator).
    pub fn at(arm: impl Into<PathBuf>, profiler: impl Into<PathBuf>) -> Self {
        let port = |path: PathBuf| PortConfig {
            path,
            baud: 921_600,
            data_bits: 8,
            parity: Parity::None,
            stop_bits: 1,
        };
        PortPaths {
            arm: port(arm.into()),
            profiler: port(profiler.into()),
            shared: true,
            arm_from: "the emulator".into(),
            profiler_from: "the emulator".into(),
        }
    }

    /// The device, its path and where the path came from, as errors name
    /// them: `arm port /dev/ttyUSB0 (from --arm-port)`.
    pub fn describe(&self, port: PortName) -> String {
        let (config, from) = match port {
            PortName::Arm => (&self.arm, &self.arm_from),
            PortName::Profiler => (&self.profiler, &self.profiler_from),
        };
        format!(
            "{} port {} (from {from})",
            port_label(port),
            config.path.display()
        )
    }
}

enum PortEvent {
    Up {
        port: PortName,
        version: String,
    },
    Down {
        port: PortName,
        error: String,
    },
    Fatal(DeviceError),
    Data {
        port: PortName,
        host_s: f64,
        messages: Vec<DeviceMessage>,
        stats: FrameStats,
    },
}

fn port_label(port: PortName) -> &'static str {
    match port {
        PortName::Arm => "arm",
        PortName::Profiler => "profiler",
    }
}

/// One instrument's thread: opens its driver (again after each loss),
/// starts it, and forwards what it measures to the recorder.
fn port_thread(
    port: PortName,
    open: Opener,
    epoch: Instant,
    tx: Sender<PortEvent>,
    stop: Arc<AtomicBool>,
) {
    let mut first = true;
    let mut backoff = Duration::from_millis(50);
    while !stop.load(Ordering::SeqCst) {
        let started = open().and_then(|mut d| d.start().map(|v| (d, v)));
        let (mut driver, version) = match started {
            Ok(d) => d,
            Err(e) if first => {
                let _ = tx.send(PortEvent::Fatal(e));
                return;
            }
            Err(_) => {
                std::thread::sleep(backoff);
                backoff = (backoff * 2).min(Duration::from_secs(1));
                continue;
            }
        };
        first = false;
        backoff = Duration::from_millis(50);
        if tx.send(PortEvent::Up { port, version }).is_err() {
            return;
        }
        let mut messages = Vec::new();
        loop {
            if stop.load(Ordering::SeqCst) {
                driver.stop();
                return;
            }
            match driver.poll(&mut messages) {
                Ok(()) => {
                    if !messages.is_empty() {
                        let event = PortEvent::Data {
                            port,
                            host_s: epoch.elapsed().as_secs_f64(),
                            messages: std::mem::take(&mut messages),
                            stats: driver.frame_stats(),
                        };
                        if tx.send(event).is_err() {
                            return;
                        }
                    }
                }
                Err(e) => {
                    let _ = tx.send(PortEvent::Down {
                        port,
                        error: e.to_string(),
                    });
                    break;
                }
            }
        }
    }
}

/// Per-stream bookkeeping: sequence gaps are dropped frames.
#[derive(Default)]
struct Stream {
    last_seq: Option<u16>,
    dropped_frames: u64,
    stats: FrameStats,
    up: bool,
}

impl Stream {
    /// Frames missing before this one.
    fn see(&mut self, seq: u16) -> u64 {
        let missing = match self.last_seq {
            Some(last) => u64::from(seq.wrapping_sub(last).wrapping_sub(1)).min(1000),
            None => 0,
        };
        self.last_seq = Some(seq);
        self.dropped_frames += missing;
        missing
    }
}

struct Assembler {
    calibration: Calibration,
    nominal_period_s: f64,
    min_period_s: f64,
    cells: usize,
    arm_clock: Unwrapper,
    profiler_clock: Unwrapper,
    arm_map: ClockMap,
    profiler_map: ClockMap,
    /// (device s, counts)
    arm_samples: VecDeque<(f64, u16)>,
    /// (device s of the profiler, height m)
    profiles: VecDeque<(f64, f64)>,
    last_trigger_s: Option<f64>,
    windows: VecDeque<(f64, f64, Instant)>,
    previous: Option<(u32, f64)>,
    dropped_samples: u32,
    /// Profiler points at a rail since the last rotation was built.
    profiler_rail_points: u64,
    arm_batch: u32,
    arm: Stream,
    profiler: Stream,
}

impl Assembler {
    fn accept(
        &mut self,
        port: PortName,
        host_s: f64,
        messages: Vec<DeviceMessage>,
        stats: FrameStats,
    ) {
        match port {
            PortName::Arm => self.arm.stats = stats,
            PortName::Profiler => self.profiler.stats = stats,
        }
        for m in messages {
            match m {
                DeviceMessage::Samples {
                    seq,
                    t_first_us,
                    period_us,
                    counts,
                } => {
                    let lost = self.arm.see(seq);
                    self.arm_batch = counts.len().max(1) as u32;
                    self.dropped_samples += (lost as u32).saturating_mul(self.arm_batch);
                    let t0 = self.arm_clock.unwrap(u64::from(t_first_us)) as f64 * 1e-6;
                    let dt = f64::from(period_us) * 1e-6;
                    self.arm_map.observe(t0 + dt * counts.len() as f64, host_s);
                    for (i, c) in counts.into_iter().enumerate() {
                        self.arm_samples.push_back((t0 + dt * i as f64, c));
                    }
                }
                DeviceMessage::Trigger { seq, t_us, rising } => {
                    let lost = self.arm.see(seq);
                    self.dropped_samples += (lost as u32).saturating_mul(self.arm_batch);
                    let t = self.arm_clock.unwrap(u64::from(t_us)) as f64 * 1e-6;
                    if !rising {
                        continue;
                    }
                    match self.last_trigger_s {
                        Some(last) if t - last < self.min_period_s => {} // a bounce
                        Some(last) => {
                            self.windows.push_back((last, t, Instant::now()));
                            self.last_trigger_s = Some(t);
                        }
                        None => self.last_trigger_s = Some(t),
                    }
                }
                DeviceMessage::Profile { seq, t_us, raw } => {
                    let lost = self.profiler.see(seq);
                    self.dropped_samples += lost as u32;
                    let t = self.profiler_clock.unwrap(u64::from(t_us)) as f64 * 1e-6;
                    self.profiler_map.observe(t, host_s);
                    if raw.is_empty() {
                        continue;
                    }
                    // The median across the line, of the points that are
                    // measurements: robust to a speck of dust, and a point
                    // at the profiler's rail (no return) is not a height.
                    let mut heights: Vec<f64> = raw
                        .iter()
                        .filter(|&&r| Calibration::profiler_raw_valid(r))
                        .map(|&r| self.calibration.bed_height_m(r))
                        .collect();
                    self.profiler_rail_points += (raw.len() - heights.len()) as u64;
                    if heights.is_empty() {
                        // A line with no valid point leaves a gap, filled
                        // from its neighbours as any uncovered cell.
                        continue;
                    }
                    heights.sort_by(f64::total_cmp);
                    self.profiles.push_back((t, heights[heights.len() / 2]));
                }
                _ => {}
            }
        }
    }

    /// The oldest finished rotation, once the profiler has delivered data
    /// past its end (or could not: port down, or a second has passed).
    fn next_window(&mut self) -> Option<(f64, f64)> {
        let &(a, b, closed) = self.windows.front()?;
        let end_host = self.arm_map.map(b);
        let profiler_caught_up = self
            .profiles
            .back()
            .is_some_and(|&(t, _)| self.profiler_map.map(t) >= end_host);
        if profiler_caught_up || !self.profiler.up || closed.elapsed() > Duration::from_secs(1) {
            self.windows.pop_front();
            Some((a, b))
        } else {
            None
        }
    }

    /// Builds the rotation between triggers `a` and `b` (device seconds),
    /// or says why there is none.
    fn build(&mut self, a: f64, b: f64, created_offset_s: f64) -> Result<Rotation, String> {
        let period = b - a;
        let number = match self.previous {
            None => 0,
            Some((n, last_a)) => n + ((a - last_a) / self.nominal_period_s).round().max(1.0) as u32,
        };
        self.previous = Some((number, a));
        let c = self.calibration.circumference_m;
        while self.arm_samples.front().is_some_and(|s| s.0 < a) {
            self.arm_samples.pop_front();
        }
        let (ha, hb) = (self.arm_map.map(a), self.arm_map.map(b));
        while self
            .profiles
            .front()
            .is_some_and(|&(t, _)| self.profiler_map.map(t) < ha)
        {
            self.profiles.pop_front();
        }
        let dropped = std::mem::take(&mut self.dropped_samples);
        if period > 1.5 * self.nominal_period_s {
            return Err(format!(
                "rotation {number}: {period:.3} s between trigger pulses (nominal {:.3} s): a pulse was missed, data discarded",
                self.nominal_period_s
            ));
        }
        // Profile: averages in cells centred on the even grid x_i = i C / N
        // (the grid the analysis expects, so it needs no interpolation,
        // which would low-pass the noise), gaps filled linearly.
        let n = self.cells;
        let mut sum = vec![0.0; n];
        let mut count = vec![0u32; n];
        while let Some(&(t, h)) = self.profiles.front() {
            let host = self.profiler_map.map(t);
            if host >= hb {
                break;
            }
            self.profiles.pop_front();
            let phase = (host - ha) / (hb - ha);
            let x = self.calibration.profiler_x_m(phase);
            let i = cell_of(x, c, n);
            sum[i] += h;
            count[i] += 1;
        }
        let empty = count.iter().filter(|&&k| k == 0).count();
        if empty * 4 > n {
            return Err(format!(
                "rotation {number}: the profiler covered only {} of {n} cells, rotation not recorded",
                n - empty
            ));
        }
        let mut height: Vec<Option<f64>> = sum
            .iter()
            .zip(&count)
            .map(|(&s, &k)| (k > 0).then(|| s / f64::from(k)))
            .collect();
        fill_periodic_gaps(&mut height);
        let height_m: Vec<f64> = height.into_iter().map(|h| h.unwrap_or(0.0)).collect();
        let x_m: Vec<f64> = (0..n).map(|i| i as f64 * c / n as f64).collect();

        // Wheel track, from samples in the same clock as the triggers.
        let mut wheel = WheelTrack::default();
        while self.arm_samples.front().is_some_and(|s| s.0 < b) {
            if let Some((t, counts)) = self.arm_samples.pop_front() {
                let phase = (t - a) / period;
                let x = self.calibration.wheel_x_m(phase);
                let z = self.calibration.wheel_bottom_m(counts);
                let valid = self.calibration.arm_counts_valid(counts);
                let i = cell_of(x, c, n);
                wheel.t_s.push(t - a);
                wheel.x_m.push(x);
                wheel.z_m.push(z);
                // In contact within the paper's 1 mm vertical accuracy; a
                // sample at a rail says nothing of contact.
                wheel.in_contact.push(valid && z - height_m[i] < 1e-3);
                wheel.valid.push(valid);
            }
        }
        // The session stores validity only where some sample is invalid.
        if wheel.invalid_count() == 0 {
            wheel.valid.clear();
        }
        Ok(Rotation {
            rotation: number,
            // Host seconds since the session was created (the clock maps
            // count from the recorder's start, a little earlier).
            start_t_s: Some(self.arm_map.map(a) - created_offset_s),
            period_s: Some(period),
            speed_m_s: Some(c / period),
            dropped_samples: dropped,
            profile: BedProfile { x_m, height_m },
            wheel,
        })
    }
}

/// Cells of the recorded profile: the largest power of two not above the
/// profiles per rotation, so every cell normally holds a measurement (and
/// FFT-based analysis gets a friendly length). At least 16.
fn profile_cells(profiles_per_rotation: f64) -> usize {
    let n = profiles_per_rotation.max(16.0) as usize;
    1 << (usize::BITS - 1 - n.leading_zeros())
}

/// The cell of `x_m` on a track of `n` cells centred on `i C / n`.
fn cell_of(x_m: f64, circumference_m: f64, n: usize) -> usize {
    ((x_m / circumference_m * n as f64).round() as usize) % n
}

/// Fills `None` cells by linear interpolation between the nearest known
/// cells on either side, around the periodic track.
fn fill_periodic_gaps(cells: &mut [Option<f64>]) {
    let n = cells.len();
    let known: Vec<usize> = (0..n).filter(|&i| cells[i].is_some()).collect();
    if known.is_empty() {
        return;
    }
    for w in 0..known.len() {
        let i = known[w];
        let j = known[(w + 1) % known.len()];
        let span = (j + n - i) % n;
        let span = if span == 0 { n } else { span };
        let (hi, hj) = (cells[i].unwrap_or(0.0), cells[j].unwrap_or(0.0));
        for k in 1..span {
            let f = k as f64 / span as f64;
            cells[(i + k) % n] = Some(hi + (hj - hi) * f);
        }
    }
}

/// Records a session from the rig's two ports into `out`, both devices
/// speaking the rig protocol ([`ProtocolDriver`]).
///
/// `on_rotation` is called after each rotation is on disk (for the live
/// status line). The session is created only once both devices answered.
pub fn record(
    rig: &RigConfig,
    ports: &PortPaths,
    out: &Path,
    options: &RecordOptions,
    on_rotation: impl FnMut(&LiveStatus, &Rotation),
) -> Result<RecordOutcome, RecordError> {
    let sections = rig.rig_sections().map_err(RecordError::Setup)?;
    let (arm_rate, profiler_rate) = (
        sections.arm.sample_rate_hz,
        sections.profiler.sample_rate_hz,
    );
    let opener = |port: PortName, setup: Vec<Command>, stop_command: Command| -> Opener {
        let config = match port {
            PortName::Arm => ports.arm.clone(),
            PortName::Profiler => ports.profiler.clone(),
        };
        let (name, shared, timeout) = (ports.describe(port), ports.shared, options.command_timeout);
        Box::new(move || {
            ProtocolDriver::open(&config, &name, shared, setup.clone(), stop_command, timeout)
                .map(|d| Box::new(d) as Box<dyn Driver>)
        })
    };
    let arm = opener(
        PortName::Arm,
        vec![
            Command::ArmGetVersion,
            Command::ArmSetRate {
                rate_hz: arm_rate.round() as u16,
            },
            Command::ArmStart,
        ],
        Command::ArmStop,
    );
    let profiler = opener(
        PortName::Profiler,
        vec![
            Command::ProfilerGetVersion,
            Command::ProfilerSetRate {
                rate_hz: profiler_rate.round().min(65535.0) as u16,
            },
            Command::ProfilerStart,
        ],
        Command::ProfilerStop,
    );
    record_with_drivers(rig, arm, profiler, out, options, on_rotation)
}

/// Records a session into `out` from any two drivers ([`crate::driver`]):
/// `arm` yields arm samples and trigger edges, `profiler` profiles, each
/// in its own clock. What [`record`] does with the rig protocol's devices.
pub fn record_with_drivers(
    rig: &RigConfig,
    arm: Opener,
    profiler: Opener,
    out: &Path,
    options: &RecordOptions,
    mut on_rotation: impl FnMut(&LiveStatus, &Rotation),
) -> Result<RecordOutcome, RecordError> {
    let calibration = Calibration::from_rig(rig).map_err(RecordError::Setup)?;
    let sections = rig.rig_sections().map_err(RecordError::Setup)?;
    let (table, profiler_config, trigger) = (
        sections.table.clone(),
        sections.profiler.clone(),
        sections.trigger.clone(),
    );
    let epoch = Instant::now();
    let threads_stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let spawn = |port: PortName, open: Opener| -> JoinHandle<()> {
        let (tx, stop) = (tx.clone(), threads_stop.clone());
        std::thread::spawn(move || port_thread(port, open, epoch, tx, stop))
    };
    let threads = [
        spawn(PortName::Arm, arm),
        spawn(PortName::Profiler, profiler),
    ];
    drop(tx);
    let result = run_recording(
        rig,
        &table,
        calibration,
        &profiler_config,
        &trigger,
        out,
        options,
        &rx,
        epoch,
        &mut on_rotation,
    );
    threads_stop.store(true, Ordering::SeqCst);
    drop(rx);
    for t in threads {
        let _ = t.join();
    }
    result
}

#[allow(clippy::too_many_arguments)]
fn run_recording(
    rig: &RigConfig,
    table: &washboard_session::config::TableConfig,
    calibration: Calibration,
    profiler: &washboard_session::config::ProfilerConfig,
    trigger: &washboard_session::config::TriggerConfig,
    out: &Path,
    options: &RecordOptions,
    rx: &Receiver<PortEvent>,
    epoch: Instant,
    on_rotation: &mut impl FnMut(&LiveStatus, &Rotation),
) -> Result<RecordOutcome, RecordError> {
    // Both devices must answer before a session exists; when one or both
    // fail, every failure is reported, not just the first to arrive.
    let mut versions = Vec::new();
    let mut failures: Vec<DeviceError> = Vec::new();
    let mut early = Vec::new();
    while versions.len() + failures.len() < 2 {
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(PortEvent::Up { port, version }) => versions.push((port, version)),
            Ok(PortEvent::Fatal(e)) => failures.push(e),
            Ok(other) => early.push(other),
            Err(_) => {
                return Err(RecordError::Setup(
                    "the devices did not come up within 10 s".into(),
                ));
            }
        }
    }
    if failures.len() == 1 {
        return Err(failures.remove(0).into());
    }
    if !failures.is_empty() {
        let all: Vec<String> = failures.iter().map(ToString::to_string).collect();
        return Err(RecordError::Setup(all.join("; ")));
    }
    let nominal_period_s = 1.0 / table.rotation_hz;
    let source = rig.source();
    let run = RunParameters {
        circumference_m: table.circumference_m(),
        speed_m_s: Some(table.nominal_speed_m_s()),
        rotation_hz: Some(table.rotation_hz),
        wheel_mass_kg: rig.wheel.as_ref().map(|w| w.mass_kg),
        wheel_diameter_m: rig.wheel.as_ref().map(|w| w.diameter_m),
        ..RunParameters::default()
    };
    let mut writer = SessionWriter::create(out, source, run)?;
    let created_offset_s = epoch.elapsed().as_secs_f64();
    for (port, version) in &versions {
        writer.log(Event::now(
            EventKind::Info,
            format!("{} device: firmware {version}", port_label(*port)),
        ))?;
    }
    let mut asm = Assembler {
        calibration,
        nominal_period_s,
        min_period_s: trigger.min_period_s.min(0.5 * nominal_period_s),
        cells: profile_cells(profiler.sample_rate_hz * nominal_period_s),
        arm_clock: Unwrapper::new(ARM_CLOCK_MODULUS_US),
        profiler_clock: Unwrapper::new(PROFILER_CLOCK_MODULUS_US),
        arm_map: ClockMap::default(),
        profiler_map: ClockMap::default(),
        arm_samples: VecDeque::new(),
        profiles: VecDeque::new(),
        last_trigger_s: None,
        windows: VecDeque::new(),
        previous: None,
        dropped_samples: 0,
        profiler_rail_points: 0,
        arm_batch: 1,
        arm: Stream {
            up: true,
            ..Stream::default()
        },
        profiler: Stream {
            up: true,
            ..Stream::default()
        },
    };
    let mut down_since: [Option<Instant>; 2] = [None, None];
    let mut status = LiveStatus::default();
    let mut final_status = Status::Complete;
    let mut pending: VecDeque<PortEvent> = early.into();
    loop {
        if options.stop.load(Ordering::SeqCst) {
            final_status = Status::Aborted;
            break;
        }
        if options
            .rotations
            .is_some_and(|n| status.rotations_written >= n as usize)
            || options
                .duration_s
                .is_some_and(|d| epoch.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        let event = match pending.pop_front() {
            Some(e) => Some(e),
            None => match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(e) => Some(e),
                Err(RecvTimeoutError::Timeout) => None,
                Err(RecvTimeoutError::Disconnected) => break,
            },
        };
        match event {
            Some(PortEvent::Data {
                port,
                host_s,
                messages,
                stats,
            }) => asm.accept(port, host_s, messages, stats),
            Some(PortEvent::Down { port, error }) => {
                let i = port as usize;
                down_since[i] = Some(Instant::now());
                match port {
                    PortName::Arm => asm.arm.up = false,
                    PortName::Profiler => asm.profiler.up = false,
                }
                writer.log(Event::now(
                    EventKind::Gap,
                    format!("{} port lost ({error}); reopening", port_label(port)),
                ))?;
            }
            Some(PortEvent::Up { port, version }) => {
                let i = port as usize;
                let gap = down_since[i]
                    .take()
                    .map_or(0.0, |t| t.elapsed().as_secs_f64());
                match port {
                    PortName::Arm => {
                        asm.arm.up = true;
                        asm.arm.last_seq = None;
                    }
                    PortName::Profiler => {
                        asm.profiler.up = true;
                        asm.profiler.last_seq = None;
                    }
                }
                writer.log(Event::now(
                    EventKind::Reconnect,
                    format!(
                        "{} port back after {gap:.2} s (firmware {version})",
                        port_label(port)
                    ),
                ))?;
            }
            Some(PortEvent::Fatal(e)) => {
                writer.log(Event::now(EventKind::Warning, format!("giving up: {e}")))?;
                writer.finish(Status::Aborted)?;
                return Err(e.into());
            }
            None => {}
        }
        while let Some((a, b)) = asm.next_window() {
            match asm.build(a, b, created_offset_s) {
                Ok(rotation) => {
                    writer.append(&rotation)?;
                    let arm_rail = rotation.wheel.invalid_count();
                    let profiler_rail = std::mem::take(&mut asm.profiler_rail_points);
                    if arm_rail > 0 || profiler_rail > 0 {
                        writer.log(Event::now(
                            EventKind::Warning,
                            format!(
                                "rotation {}: {arm_rail} arm samples at an ADC rail or out of \
                                 the arm's range (kept, marked invalid), {profiler_rail} \
                                 profiler points at a rail (left out of the profile)",
                                rotation.rotation
                            ),
                        ))?;
                    }
                    status.rotation = rotation.rotation;
                    status.rotations_written += 1;
                    status.speed_m_s = rotation.speed_m_s.unwrap_or(0.0);
                    status.dropped_frames = asm.arm.dropped_frames + asm.profiler.dropped_frames;
                    status.bad_frames = asm.arm.stats.bad + asm.profiler.stats.bad;
                    status.elapsed_s = epoch.elapsed().as_secs_f64();
                    on_rotation(&status, &rotation);
                }
                Err(why) => writer.log(Event::now(EventKind::Gap, why))?,
            }
            if options
                .rotations
                .is_some_and(|n| status.rotations_written >= n as usize)
            {
                break;
            }
        }
    }
    let dropped_frames = asm.arm.dropped_frames + asm.profiler.dropped_frames;
    let bad_frames = asm.arm.stats.bad + asm.profiler.stats.bad;
    if dropped_frames + bad_frames > 0 {
        writer.log(Event::now(
            EventKind::Warning,
            format!("{dropped_frames} frames dropped, {bad_frames} frames failed their CRC"),
        ))?;
    }
    let rotations = writer.rotations();
    let meta = writer.finish(final_status)?;
    Ok(RecordOutcome {
        meta,
        rotations,
        dropped_frames,
        bad_frames,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_cells_are_a_power_of_two_not_above_the_samples() {
        assert_eq!(profile_cells(3333.3), 2048);
        assert_eq!(profile_cells(4096.0), 4096);
        assert_eq!(profile_cells(3.0), 16);
    }

    #[test]
    fn gaps_are_filled_around_the_track() {
        let mut cells = vec![Some(1.0), None, None, Some(4.0), None];
        fill_periodic_gaps(&mut cells);
        let got: Vec<f64> = cells.into_iter().map(|c| c.unwrap_or(f64::NAN)).collect();
        // 4 -> 1 across the wrap over two steps.
        assert_eq!(got, vec![1.0, 2.0, 3.0, 4.0, 2.5]);
    }
}
