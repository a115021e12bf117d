//! A device on a byte stream: commands with replies and timeouts, and the
//! stream of data frames. Written against `Read + Write`, so unit tests
//! drive it with scripted transcripts and the recorder with serial ports.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

use crate::frame::{FrameDecoder, FrameStats, encode_frame};
use crate::protocol::{Command, DeviceMessage};

/// What can go wrong talking to a device. Every variant names the port.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The port's OS error, in the message and not returned as `source()`
    /// (a printed chain would repeat it).
    #[error("{port}: {error}{hint}", hint = io_hint(error))]
    Io { port: String, error: std::io::Error },
    #[error("{port}: no reply to {command} within {timeout:?}")]
    NoReply {
        port: String,
        command: &'static str,
        timeout: Duration,
    },
    #[error("{port}: the device refused {command} (code {code}): {text}")]
    Refused {
        port: String,
        command: &'static str,
        code: u8,
        text: String,
    },
}

/// What to try for the port errors an operator meets first.
fn io_hint(error: &std::io::Error) -> &'static str {
    match error.kind() {
        std::io::ErrorKind::NotFound => {
            "; is the device plugged in? `washboard ports` lists this machine's serial ports"
        }
        std::io::ErrorKind::PermissionDenied => {
            "; the user needs the `dialout` group (`sudo usermod -aG dialout $USER`, then log in \
             again) or a udev rule for the device"
        }
        _ => "",
    }
}

/// A device behind a byte stream.
#[derive(Debug)]
pub struct Device<P> {
    port: P,
    name: String,
    decoder: FrameDecoder,
    seq: u16,
    /// Data frames that arrived while waiting for a reply.
    pending: VecDeque<DeviceMessage>,
    /// Frames whose CRC matched but whose payload did not parse.
    pub undecodable: u64,
    buf: Vec<u8>,
}

impl<P: Read + Write> Device<P> {
    /// `name` is used in errors (the port path).
    pub fn new(port: P, name: impl Into<String>) -> Self {
        Device {
            port,
            name: name.into(),
            decoder: FrameDecoder::new(),
            seq: 0,
            pending: VecDeque::new(),
            undecodable: 0,
            buf: vec![0; 8192],
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn frame_stats(&self) -> FrameStats {
        self.decoder.stats
    }

    fn io(&self, error: std::io::Error) -> DeviceError {
        DeviceError::Io {
            port: self.name.clone(),
            error,
        }
    }

    /// Sends a command and waits for its reply. Data frames that arrive
    /// meanwhile are kept for [`poll`](Self::poll).
    pub fn command(
        &mut self,
        command: Command,
        timeout: Duration,
    ) -> Result<DeviceMessage, DeviceError> {
        let seq = self.seq;
        self.seq = self.seq.wrapping_add(1);
        let frame = encode_frame(&command.encode(seq));
        self.port
            .write_all(&frame)
            .and_then(|()| self.port.flush())
            .map_err(|e| self.io(e))?;
        let deadline = Instant::now() + timeout;
        let mut received = Vec::new();
        loop {
            received.clear();
            self.read_once(&mut received)?;
            let mut reply = None;
            for m in received.drain(..) {
                if reply.is_none() && command.is_answered_by(&m) {
                    reply = Some(m);
                } else {
                    self.pending.push_back(m);
                }
            }
            match reply {
                Some(DeviceMessage::Nak { code, text, .. }) => {
                    return Err(DeviceError::Refused {
                        port: self.name.clone(),
                        command: command.name(),
                        code,
                        text,
                    });
                }
                Some(m) => return Ok(m),
                None if Instant::now() >= deadline => {
                    return Err(DeviceError::NoReply {
                        port: self.name.clone(),
                        command: command.name(),
                        timeout,
                    });
                }
                None => {}
            }
        }
    }

    /// Reads what is available (waiting at most the port's timeout) and
    /// appends the decoded messages to `out`.
    pub fn poll(&mut self, out: &mut Vec<DeviceMessage>) -> Result<(), DeviceError> {
        out.extend(self.pending.drain(..));
        self.read_once(out)
    }

    fn read_once(&mut self, out: &mut Vec<DeviceMessage>) -> Result<(), DeviceError> {
        match self.port.read(&mut self.buf) {
            Ok(0) => Err(self.io(std::io::Error::new(
                ErrorKind::UnexpectedEof,
                "the port closed",
            ))),
            Ok(n) => {
                let mut undecodable = 0;
                let (decoder, buf) = (&mut self.decoder, &self.buf);
                decoder.push(&buf[..n], |p| match DeviceMessage::decode(p) {
                    Some(m) => out.push(m),
                    None => undecodable += 1,
                });
                self.undecodable += undecodable;
                Ok(())
            }
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                Ok(())
            }
            Err(e) => Err(self.io(e)),
        }
    }

    /// The port, for closing or reconfiguring it.
    pub fn into_inner(self) -> P {
        self.port
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A scripted device: replies are queued bytes handed out on read;
    /// writes are recorded.
    struct Transcript {
        to_host: VecDeque<Vec<u8>>,
        written: Vec<u8>,
    }

    impl Read for Transcript {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            match self.to_host.pop_front() {
                Some(chunk) => {
                    let n = chunk.len().min(buf.len());
                    buf[..n].copy_from_slice(&chunk[..n]);
                    if n < chunk.len() {
                        self.to_host.push_front(chunk[n..].to_vec());
                    }
                    Ok(n)
                }
                None => {
                    std::thread::sleep(Duration::from_millis(1));
                    Err(ErrorKind::TimedOut.into())
                }
            }
        }
    }

    impl Write for Transcript {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.written.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn device(replies: Vec<Vec<u8>>) -> Device<Transcript> {
        Device::new(
            Transcript {
                to_host: replies.into(),
                written: Vec::new(),
            },
            "/dev/ttyTEST0",
        )
    }

    #[test]
    fn a_reply_is_matched_and_data_in_between_is_kept() {
        let data = DeviceMessage::Trigger {
            seq: 1,
            t_us: 5,
            rising: true,
        };
        let reply = DeviceMessage::Version {
            seq: 2,
            major: 2,
            minor: 1,
            patch: 0,
            text: "x".into(),
        };
        let mut d = device(vec![
            encode_frame(&data.encode()),
            encode_frame(&reply.encode()),
        ]);
        let got = d
            .command(Command::ArmGetVersion, Duration::from_millis(200))
            .unwrap();
        assert_eq!(got, reply);
        assert_eq!(
            d.port.written,
            encode_frame(&Command::ArmGetVersion.encode(0))
        );
        let mut out = Vec::new();
        d.poll(&mut out).unwrap();
        assert_eq!(out, vec![data]);
    }

    #[test]
    fn a_refusal_names_port_and_command() {
        let nak = DeviceMessage::Nak {
            seq: 0,
            command: 0x43,
            code: 1,
            text: "rate 9000 Hz outside 1000..5000".into(),
        };
        let mut d = device(vec![encode_frame(&nak.encode())]);
        let e = d
            .command(
                Command::ArmSetRate { rate_hz: 9000 },
                Duration::from_millis(200),
            )
            .unwrap_err();
        let shown = e.to_string();
        assert!(
            shown.contains("/dev/ttyTEST0") && shown.contains("SET_RATE") && shown.contains("9000"),
            "{shown}"
        );
    }

    #[test]
    fn silence_is_a_timeout_naming_port_and_command() {
        let mut d = device(vec![vec![0x13, 0x37]]); // garbage, then nothing
        let started = Instant::now();
        let e = d
            .command(
                Command::ProfilerSetExposure { exposure_us: 100 },
                Duration::from_millis(50),
            )
            .unwrap_err();
        assert!(started.elapsed() < Duration::from_secs(2));
        let shown = e.to_string();
        assert!(
            shown.contains("/dev/ttyTEST0")
                && shown.contains("SET_EXPOSURE")
                && shown.contains("50ms"),
            "{shown}"
        );
        // A reply to another command does not count as this one's.
        let other = DeviceMessage::Ack {
            seq: 0,
            command: 0x41,
        };
        let mut d = device(vec![encode_frame(&other.encode())]);
        assert!(matches!(
            d.command(Command::ArmStop, Duration::from_millis(30)),
            Err(DeviceError::NoReply { .. })
        ));
    }
}
