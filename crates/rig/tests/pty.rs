//! The emulated rig on real pseudo-terminals: drivers round trip against
//! it, and the recorder survives corruption, drops, stalls, an unplug,
//! clock wraps and drift.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering as AtomicOrdering};
use std::time::{Duration, Instant};

use washboard_rig::device::{Device, DeviceError};
use washboard_rig::emulator::{ARM_VERSION, Emulator, PROFILER_VERSION};
use washboard_rig::protocol::{Command, DeviceMessage};
use washboard_rig::recorder::{PortPaths, RecordOptions, record};
use washboard_session::config::{FaultConfig, PortName};
use washboard_session::{EventKind, RigConfig, Session, Status};

/// The emulator and recorder are real-time programs: run these tests one
/// at a time, so that on a 2-core machine they do not starve each other
/// (and then rightly drop data) when the harness runs tests in parallel.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn emulated_rig() -> RigConfig {
    let path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../../rig-config/emulated.toml");
    RigConfig::load(&path).unwrap()
}

fn rig_with(speedup: f64, faults: FaultConfig) -> RigConfig {
    let mut rig = emulated_rig();
    let e = rig.emulator.as_mut().unwrap();
    e.speedup = speedup;
    e.faults = faults;
    rig
}

fn open(path: &Path) -> Device<serialport::TTYPort> {
    let builder = serialport::new(path.to_string_lossy(), 921_600)
        .exclusive(false)
        .timeout(Duration::from_millis(20));
    Device::new(
        serialport::TTYPort::open(&builder).unwrap(),
        path.display().to_string(),
    )
}

#[test]
fn both_devices_round_trip_through_pseudo_terminals() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let rig = rig_with(1.0, FaultConfig::default());
    let points = rig.profiler.as_ref().unwrap().points_per_profile as usize;
    let emulator = Emulator::start(&rig, tmp.path()).unwrap();
    let t = Duration::from_secs(1);

    let mut arm = open(&emulator.arm_path);
    match arm.command(Command::ArmGetVersion, t).unwrap() {
        DeviceMessage::Version {
            major,
            minor,
            patch,
            ..
        } => assert_eq!((major, minor, patch), ARM_VERSION),
        other => panic!("{other:?}"),
    }
    let e = arm
        .command(Command::ArmSetRate { rate_hz: 9000 }, t)
        .unwrap_err();
    assert!(matches!(e, DeviceError::Refused { .. }), "{e}");
    assert!(
        e.to_string()
            .contains(&emulator.arm_path.display().to_string())
    );
    arm.command(Command::ArmSetRate { rate_hz: 2000 }, t)
        .unwrap();
    arm.command(Command::ArmStart, t).unwrap();

    let mut profiler = open(&emulator.profiler_path);
    match profiler.command(Command::ProfilerGetVersion, t).unwrap() {
        DeviceMessage::Version {
            major,
            minor,
            patch,
            ..
        } => assert_eq!((major, minor, patch), PROFILER_VERSION),
        other => panic!("{other:?}"),
    }
    let e = profiler.command(Command::ArmStart, t).unwrap_err();
    assert!(matches!(e, DeviceError::Refused { .. }), "{e}");
    assert!(e.to_string().contains("START"), "{e}");
    profiler.command(Command::ProfilerStart, t).unwrap();

    // 2 s of data: 2 kHz of arm samples in frames of 20, a trigger
    // every 1/0.6 s, 2 kHz of profiles.
    let (mut samples, mut triggers, mut profiles) = (0usize, 0usize, 0usize);
    let mut last_profile_seq: Option<u16> = None;
    let started = Instant::now();
    let mut out = Vec::new();
    while started.elapsed() < Duration::from_millis(2000) {
        arm.poll(&mut out).unwrap();
        profiler.poll(&mut out).unwrap();
        for m in out.drain(..) {
            match m {
                DeviceMessage::Samples {
                    counts, period_us, ..
                } => {
                    assert_eq!(period_us, 500);
                    samples += counts.len();
                }
                DeviceMessage::Trigger { .. } => triggers += 1,
                DeviceMessage::Profile { seq, raw, .. } => {
                    assert_eq!(raw.len(), points);
                    if let Some(last) = last_profile_seq {
                        assert_eq!(seq, last.wrapping_add(1), "no profile lost on a clean line");
                    }
                    last_profile_seq = Some(seq);
                    profiles += 1;
                }
                _ => {}
            }
        }
    }
    assert!((3400..=4400).contains(&samples), "{samples} samples in 2 s");
    assert!((1..=2).contains(&triggers), "{triggers} triggers");
    assert!((3400..=4400).contains(&profiles), "{profiles} profiles");
    assert_eq!(arm.frame_stats().bad + profiler.frame_stats().bad, 0);
    emulator.stop().unwrap();
}

/// Records `rotations` from the emulator with the given faults.
fn record_with(
    speedup: f64,
    faults: FaultConfig,
    rotations: u32,
) -> (Session, washboard_rig::recorder::RecordOutcome) {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let rig = rig_with(speedup, faults);
    let emulator = Emulator::start(&rig, &tmp.path().join("ports")).unwrap();
    let ports = PortPaths::at(&emulator.arm_path, &emulator.profiler_path);
    let out = tmp.path().join("session");
    let options = RecordOptions {
        rotations: Some(rotations),
        duration_s: Some(120.0),
        ..RecordOptions::default()
    };
    let outcome = record(&rig, &ports, &out, &options, |_, _| {}).unwrap();
    emulator.stop().unwrap();
    let session = Session::open(&out).unwrap();
    // Keep the directory alive until the session is read.
    drop(tmp);
    (session, outcome)
}

#[test]
fn a_clean_recording_has_every_rotation_and_no_drops() {
    let (s, outcome) = record_with(8.0, FaultConfig::default(), 6);
    assert_eq!(s.meta.status, Status::Complete);
    assert_eq!(outcome.dropped_frames + outcome.bad_frames, 0);
    let numbers: Vec<u32> = s.rotations.iter().map(|r| r.rotation).collect();
    assert_eq!(numbers, (0..6).collect::<Vec<_>>());
    let c = s.meta.run.circumference_m;
    for r in &s.rotations {
        // Periods in the controller's clock: 1/0.6 s.
        assert!(
            (r.period_s.unwrap() - 1.0 / 0.6).abs() < 1e-3,
            "{:?}",
            r.period_s
        );
        assert!((r.speed_m_s.unwrap() - c * 0.6).abs() < 2e-3);
        assert_eq!(r.profile.x_m.len(), 2048);
        assert!(r.profile.x_m.windows(2).all(|w| w[1] > w[0]));
        assert!(r.profile.x_m.iter().all(|&x| (0.0..c).contains(&x)));
        assert!((3300..=3340).contains(&r.wheel.len()), "{}", r.wheel.len());
        // A flat bed (before the onset) seen by the profiler: the noise
        // is 0.1 mm; the wheel sits on it.
        let mean = r.profile.height_m.iter().sum::<f64>() / 2048.0;
        assert!(mean.abs() < 2e-4, "mean bed {mean}");
        assert!(r.wheel.in_contact.iter().filter(|&&c| c).count() > r.wheel.len() * 9 / 10);
    }
    let starts: Vec<f64> = s.rotations.iter().map(|r| r.start_t_s.unwrap()).collect();
    assert!(starts.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn corrupted_and_dropped_frames_are_counted_and_the_recording_goes_on() {
    let faults = FaultConfig {
        corrupt_byte_rate: 2e-4,
        drop_frame_rate: 2e-3,
        ..FaultConfig::default()
    };
    let (s, outcome) = record_with(8.0, faults, 6);
    assert_eq!(s.rotations.len(), 6);
    assert!(outcome.bad_frames > 0, "corruption was not detected");
    assert!(outcome.dropped_frames > 0, "drops were not counted");
    assert!(s.rotations.iter().map(|r| r.dropped_samples).sum::<u32>() > 0);
    assert!(
        s.meta
            .events
            .iter()
            .any(|e| e.kind == EventKind::Warning && e.message.contains("frames dropped"))
    );
}

#[test]
fn an_unplugged_profiler_is_reopened_and_the_gap_logged() {
    let faults = FaultConfig {
        unplug_at_s: Some(3.0),
        unplug_s: 2.0,
        unplug_port: PortName::Profiler,
        ..FaultConfig::default()
    };
    let (s, _) = record_with(8.0, faults, 8);
    let kinds: Vec<EventKind> = s.meta.events.iter().map(|e| e.kind).collect();
    assert!(kinds.contains(&EventKind::Gap), "{:?}", s.meta.events);
    assert!(kinds.contains(&EventKind::Reconnect), "{:?}", s.meta.events);
    assert_eq!(s.rotations.len(), 8);
    // Rotations during the unplug are missing from the numbering, the
    // arm (and the triggers) kept going.
    let last = s.rotations.last().unwrap().rotation;
    assert!(
        last >= 8,
        "numbers {:?}",
        s.rotations.iter().map(|r| r.rotation).collect::<Vec<_>>()
    );
}

#[test]
fn a_stall_loses_frames_but_not_the_session() {
    let faults = FaultConfig {
        stall_at_s: Some(2.5),
        stall_s: 0.4,
        ..FaultConfig::default()
    };
    let (s, outcome) = record_with(8.0, faults, 5);
    assert_eq!(s.rotations.len(), 5);
    assert!(outcome.dropped_frames > 0);
}

#[test]
fn clocks_unwrap_through_the_profilers_128_s_wrap_and_drift() {
    let faults = FaultConfig {
        clock_drift_ppm: 300.0,
        clock_jitter_s: 20e-6,
        ..FaultConfig::default()
    };
    // 90 rotations of 1.67 s: 150 s of emulated time, past one wrap of
    // the profiler clock (at rotation 77), at 25x.
    let (s, _) = record_with(25.0, faults, 90);
    assert_eq!(s.rotations.len(), 90);
    let numbers: Vec<u32> = s.rotations.iter().map(|r| r.rotation).collect();
    // Consecutive, unless a rotation was lost and the log says so (a
    // loaded machine can starve the recorder at 25x real time).
    let skipped = numbers.windows(2).filter(|w| w[1] != w[0] + 1).count();
    let gaps = s
        .meta
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Gap)
        .count();
    assert!(numbers.windows(2).all(|w| w[1] > w[0]), "{numbers:?}");
    assert!(
        skipped <= gaps,
        "{skipped} unexplained jumps in {numbers:?}"
    );
    // Starvation loses whole rotations, logged as gaps (one CI run under
    // load lost 13 of 90 in 4 gaps); what this test is about is the clocks,
    // so it asks for most rotations, and for some on both sides of the wrap.
    let lost = *numbers.last().unwrap() as usize + 1 - numbers.len();
    assert!(lost <= 18, "{lost} rotations lost: {numbers:?}");
    assert!(numbers.iter().any(|&n| n < 77), "{numbers:?}");
    // After the wrap: the last rotation.
    assert!(*numbers.last().unwrap() >= 89, "{numbers:?}");
    for r in &s.rotations {
        // The controller's clock runs 300 ppm fast: its periods are that
        // much longer.
        let p = r.period_s.unwrap();
        assert!(
            (p - (1.0 / 0.6) * (1.0 + 300e-6)).abs() < 1e-4,
            "rotation {}: {p}",
            r.rotation
        );
        // The profiler still covers the track after its clock wrapped.
        assert_eq!(r.profile.x_m.len(), 2048);
    }
    let starts: Vec<f64> = s.rotations.iter().map(|r| r.start_t_s.unwrap()).collect();
    assert!(
        starts.windows(2).all(|w| w[1] > w[0]),
        "monotonic start times"
    );
}

/// A driver of the test's own, wrapped round the protocol's: what a new
/// instrument's driver does, seen by the recorder through the same
/// interface. It counts the profiles it hands over.
struct CountingDriver {
    inner: Box<dyn washboard_rig::driver::Driver>,
    profiles: Arc<AtomicUsize>,
}

impl washboard_rig::driver::Driver for CountingDriver {
    fn start(&mut self) -> Result<String, washboard_rig::device::DeviceError> {
        self.inner.start().map(|v| format!("{v} (counted)"))
    }
    fn poll(
        &mut self,
        out: &mut Vec<DeviceMessage>,
    ) -> Result<(), washboard_rig::device::DeviceError> {
        let before = out.len();
        self.inner.poll(out)?;
        let new = out[before..]
            .iter()
            .filter(|m| matches!(m, DeviceMessage::Profile { .. }))
            .count();
        self.profiles.fetch_add(new, AtomicOrdering::SeqCst);
        Ok(())
    }
    fn stop(&mut self) {
        self.inner.stop();
    }
}

#[test]
fn the_recorder_takes_any_driver_behind_the_interface() {
    use washboard_rig::driver::{Driver, ProtocolDriver};
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let rig = rig_with(8.0, FaultConfig::default());
    let emulator = Emulator::start(&rig, &tmp.path().join("ports")).unwrap();
    let ports = PortPaths::at(&emulator.arm_path, &emulator.profiler_path);
    let timeout = std::time::Duration::from_secs(1);
    let (arm_cfg, prof_cfg) = (ports.arm.clone(), ports.profiler.clone());
    let arm: washboard_rig::driver::Opener = Box::new(move || {
        let setup = vec![
            Command::ArmGetVersion,
            Command::ArmSetRate { rate_hz: 2000 },
            Command::ArmStart,
        ];
        ProtocolDriver::open(&arm_cfg, "arm", true, setup, Command::ArmStop, timeout)
            .map(|d| Box::new(d) as Box<dyn Driver>)
    });
    let profiles = Arc::new(AtomicUsize::new(0));
    let counted = profiles.clone();
    let profiler: washboard_rig::driver::Opener = Box::new(move || {
        let setup = vec![
            Command::ProfilerGetVersion,
            Command::ProfilerSetRate { rate_hz: 2000 },
            Command::ProfilerStart,
        ];
        let inner = ProtocolDriver::open(
            &prof_cfg,
            "profiler",
            true,
            setup,
            Command::ProfilerStop,
            timeout,
        )?;
        Ok(Box::new(CountingDriver {
            inner: Box::new(inner),
            profiles: counted.clone(),
        }) as Box<dyn Driver>)
    });
    let out = tmp.path().join("session");
    let options = RecordOptions {
        rotations: Some(2),
        duration_s: Some(60.0),
        ..RecordOptions::default()
    };
    let outcome = washboard_rig::recorder::record_with_drivers(
        &rig,
        arm,
        profiler,
        &out,
        &options,
        |_, _| {},
    )
    .unwrap();
    emulator.stop().unwrap();
    assert_eq!(outcome.rotations, 2);
    assert!(profiles.load(AtomicOrdering::SeqCst) > 2048, "{profiles:?}");
    let s = Session::open(&out).unwrap();
    assert!(
        s.meta
            .events
            .iter()
            .any(|e| e.message.contains("(counted)")),
        "{:?}",
        s.meta.events
    );
}
