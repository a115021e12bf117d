//! The interface between the recorder and an instrument.
//!
//! The recorder asks two things of each of the rig's instruments (the arm
//! controller with its trigger, and the bed profiler): to start, and to
//! hand over what it measured as messages of the rig protocol
//! ([`DeviceMessage::Samples`] and [`DeviceMessage::Trigger`] from the
//! arm, [`DeviceMessage::Profile`] from the profiler), stamped with the
//! instrument's own clock. A [`Driver`] does that for one instrument, an
//! [`Opener`] makes a fresh driver (at the start and after every loss of
//! the port, so that a replugged device is reopened by its path).
//! [`ProtocolDriver`] speaks the rig's own protocol
//! ([`crate::protocol`]) on a serial port; the emulated rig is that
//! protocol on pseudo-terminals.
//!
//! Adding a profiler of another make means writing its driver, not
//! touching the recorder: open its port, send it whatever starts it, and
//! in `poll` turn each line it sends into a `Profile` message.
//!
//! ```ignore
//! /// A laser profiler that prints `t_us,raw1,raw2,...` lines at 115200 baud.
//! struct AsciiProfiler { port: serialport::TTYPort, line: String, seq: u16 }
//!
//! impl Driver for AsciiProfiler {
//!     fn start(&mut self) -> Result<String, DeviceError> {
//!         self.port.write_all(b"START\r\n").map_err(|e| io_error("profiler", e))?;
//!         Ok("ascii profiler".into())
//!     }
//!     fn poll(&mut self, out: &mut Vec<DeviceMessage>) -> Result<(), DeviceError> {
//!         // read what is there (the port's timeout keeps this short),
//!         // split complete lines, parse each into numbers, then:
//!         out.push(DeviceMessage::Profile { seq: self.seq, t_us, raw });
//!         self.seq = self.seq.wrapping_add(1);
//!         Ok(())
//!     }
//!     fn stop(&mut self) {
//!         let _ = self.port.write_all(b"STOP\r\n");
//!     }
//! }
//! ```
//!
//! and handing [`crate::recorder::record_with_drivers`] an opener for it:
//! `Box::new(|| Ok(Box::new(AsciiProfiler::open("/dev/ttyUSB1")?) as Box<dyn Driver>))`.
//! The sequence number lets the recorder count lost messages; a make
//! without one numbers its messages itself.

use std::time::Duration;

use serialport::{DataBits, Parity as SpParity, SerialPort, StopBits, TTYPort};
use washboard_session::config::{Parity, PortConfig};

use crate::device::{Device, DeviceError};
use crate::frame::FrameStats;
use crate::protocol::{Command, DeviceMessage};

/// One instrument, as the recorder uses it.
pub trait Driver: Send {
    /// Identifies and starts the instrument; returns what it says it is
    /// (firmware version), for the event log.
    fn start(&mut self) -> Result<String, DeviceError>;
    /// Appends what has arrived since the last call to `out`, as rig
    /// protocol messages. Returns within tens of milliseconds when
    /// nothing arrives, so that the recorder can stop; an error means the
    /// port is lost (the recorder logs a gap and reopens it).
    fn poll(&mut self, out: &mut Vec<DeviceMessage>) -> Result<(), DeviceError>;
    /// Frames decoded and refused so far, for the live line. Default: none
    /// counted.
    fn frame_stats(&self) -> FrameStats {
        FrameStats::default()
    }
    /// Stops the instrument streaming, best effort (the port may be gone).
    fn stop(&mut self);
}

/// Makes a fresh driver: at the start of a recording and after each loss.
pub type Opener = Box<dyn Fn() -> Result<Box<dyn Driver>, DeviceError> + Send>;

/// An instrument that speaks the rig protocol on a serial port.
#[derive(Debug)]
pub struct ProtocolDriver {
    device: Device<TTYPort>,
    setup: Vec<Command>,
    stop_command: Command,
    timeout: Duration,
}

impl ProtocolDriver {
    /// Opens the port (`name` is what errors call it: `arm port /dev/x
    /// (from --arm-port)`); `setup` is sent in order by [`Driver::start`]
    /// (identify, set the rate, start), `stop_command` by [`Driver::stop`].
    /// `shared` opens a port without exclusive access (the emulator keeps
    /// the other end of its pseudo-terminals open).
    pub fn open(
        config: &PortConfig,
        name: &str,
        shared: bool,
        setup: Vec<Command>,
        stop_command: Command,
        timeout: Duration,
    ) -> Result<Self, DeviceError> {
        let port = open_port(config, name, shared)?;
        let _ = port.clear(serialport::ClearBuffer::All);
        Ok(ProtocolDriver {
            device: Device::new(port, name.to_string()),
            setup,
            stop_command,
            timeout,
        })
    }
}

impl Driver for ProtocolDriver {
    fn start(&mut self) -> Result<String, DeviceError> {
        let mut version = String::new();
        for &command in &self.setup {
            if let DeviceMessage::Version {
                major,
                minor,
                patch,
                text,
                ..
            } = self.device.command(command, self.timeout)?
            {
                version = format!("{major}.{minor}.{patch} ({text})");
            }
        }
        Ok(version)
    }

    fn poll(&mut self, out: &mut Vec<DeviceMessage>) -> Result<(), DeviceError> {
        self.device.poll(out)
    }

    fn frame_stats(&self) -> FrameStats {
        self.device.frame_stats()
    }

    fn stop(&mut self) {
        let _ = self
            .device
            .command(self.stop_command, Duration::from_millis(200));
    }
}

fn open_port(config: &PortConfig, name: &str, shared: bool) -> Result<TTYPort, DeviceError> {
    let io = |e: std::io::Error| DeviceError::Io {
        port: name.to_string(),
        error: e,
    };
    let builder = serialport::new(config.path.to_string_lossy(), config.baud)
        .data_bits(match config.data_bits {
            5 => DataBits::Five,
            6 => DataBits::Six,
            7 => DataBits::Seven,
            _ => DataBits::Eight,
        })
        .parity(match config.parity {
            Parity::None => SpParity::None,
            Parity::Even => SpParity::Even,
            Parity::Odd => SpParity::Odd,
        })
        .stop_bits(if config.stop_bits == 2 {
            StopBits::Two
        } else {
            StopBits::One
        })
        .exclusive(!shared)
        .timeout(Duration::from_millis(20));
    TTYPort::open(&builder).map_err(|e| io(e.into()))
}
