//! The two device protocols: the arm/trigger microcontroller and the laser
//! profiler. Both use the framing of [`crate::frame`]; this module is the
//! payload inside a frame. All integers are little-endian.
//!
//! # Arm and trigger microcontroller
//!
//! Every frame the device sends starts with its type and a 16-bit frame
//! counter (`seq`, wrapping), so the host can count dropped frames. Times
//! are the device's own microsecond counter (`u32`, wraps every 71.6 min);
//! the trigger's edges are input captures in the same clock.
//!
//! | type | name | after `type seq:u16` |
//! | ---- | ---- | --------------------- |
//! | 0x01 | SAMPLES | `t_first_us:u32 period_us:u16 n:u8 counts:u16*n` |
//! | 0x02 | TRIGGER | `t_us:u32 edge:u8` (1 rising, 0 falling) |
//! | 0x80 | ACK | `command:u8` |
//! | 0x81 | NAK | `command:u8 code:u8` then UTF-8 text |
//! | 0x82 | VERSION | `major:u8 minor:u8 patch:u8` then UTF-8 text |
//!
//! Host commands are `type seq:u16 [argument]`: 0x41 START, 0x42 STOP,
//! 0x43 SET_RATE `rate_hz:u16` (1000 to 5000), 0x44 GET_VERSION. Each is
//! answered by ACK/NAK (VERSION for GET_VERSION) carrying the command type.
//!
//! Example: 16 samples from t = 1000 µs at 500 µs spacing, frame 7:
//! `01 07 00 e8 03 00 00 f4 01 10` then 16 counts, e.g. `00 08` for 2048.
//! The command SET_RATE 2000 Hz with seq 3 is `43 03 00 d0 07`.
//!
//! # Laser profiler
//!
//! Modelled on the scanCONTROL family: each profile carries the profile
//! counter (`u16`, wrapping) and a timestamp in microseconds that wraps
//! every 128 s (`t_us` in `0..128_000_000`).
//!
//! | type | name | after `type seq:u16` |
//! | ---- | ---- | --------------------- |
//! | 0x11 | PROFILE | `t_us:u32 n:u8 raw:i16*n` (n points across the track) |
//! | 0x80 | ACK | `command:u8` |
//! | 0x81 | NAK | `command:u8 code:u8` then UTF-8 text |
//! | 0x82 | VERSION | `major:u8 minor:u8 patch:u8` then UTF-8 text |
//!
//! Host commands: 0x51 SET_RATE `rate_hz:u16`, 0x52 SET_EXPOSURE
//! `exposure_us:u32`, 0x53 GET_VERSION, 0x54 START, 0x55 STOP.

/// The profiler's timestamp period: it wraps every 128 s.
pub const PROFILER_CLOCK_MODULUS_US: u64 = 128_000_000;
/// The arm controller's microsecond counter wraps at 2^32.
pub const ARM_CLOCK_MODULUS_US: u64 = 1 << 32;

/// NAK codes.
pub mod nak {
    pub const BAD_ARGUMENT: u8 = 1;
    pub const UNKNOWN_COMMAND: u8 = 2;
    pub const BUSY: u8 = 3;
}

/// Frames from either device.
#[derive(Debug, Clone, PartialEq)]
pub enum DeviceMessage {
    /// Potentiometer ADC counts, evenly spaced in device time.
    Samples {
        seq: u16,
        t_first_us: u32,
        period_us: u16,
        counts: Vec<u16>,
    },
    /// An optical trigger edge.
    Trigger {
        seq: u16,
        t_us: u32,
        rising: bool,
    },
    /// One laser profile across the track.
    Profile {
        seq: u16,
        t_us: u32,
        raw: Vec<i16>,
    },
    Ack {
        seq: u16,
        command: u8,
    },
    Nak {
        seq: u16,
        command: u8,
        code: u8,
        text: String,
    },
    Version {
        seq: u16,
        major: u8,
        minor: u8,
        patch: u8,
        text: String,
    },
}

impl DeviceMessage {
    pub fn seq(&self) -> u16 {
        match self {
            DeviceMessage::Samples { seq, .. }
            | DeviceMessage::Trigger { seq, .. }
            | DeviceMessage::Profile { seq, .. }
            | DeviceMessage::Ack { seq, .. }
            | DeviceMessage::Nak { seq, .. }
            | DeviceMessage::Version { seq, .. } => *seq,
        }
    }

    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(16);
        let head = |out: &mut Vec<u8>, kind: u8, seq: u16| {
            out.push(kind);
            out.extend_from_slice(&seq.to_le_bytes());
        };
        match self {
            DeviceMessage::Samples {
                seq,
                t_first_us,
                period_us,
                counts,
            } => {
                head(&mut out, 0x01, *seq);
                out.extend_from_slice(&t_first_us.to_le_bytes());
                out.extend_from_slice(&period_us.to_le_bytes());
                out.push(counts.len().min(255) as u8);
                for c in counts.iter().take(255) {
                    out.extend_from_slice(&c.to_le_bytes());
                }
            }
            DeviceMessage::Trigger { seq, t_us, rising } => {
                head(&mut out, 0x02, *seq);
                out.extend_from_slice(&t_us.to_le_bytes());
                out.push(u8::from(*rising));
            }
            DeviceMessage::Profile { seq, t_us, raw } => {
                head(&mut out, 0x11, *seq);
                out.extend_from_slice(&t_us.to_le_bytes());
                out.push(raw.len().min(255) as u8);
                for r in raw.iter().take(255) {
                    out.extend_from_slice(&r.to_le_bytes());
                }
            }
            DeviceMessage::Ack { seq, command } => {
                head(&mut out, 0x80, *seq);
                out.push(*command);
            }
            DeviceMessage::Nak {
                seq,
                command,
                code,
                text,
            } => {
                head(&mut out, 0x81, *seq);
                out.extend_from_slice(&[*command, *code]);
                out.extend_from_slice(text.as_bytes());
            }
            DeviceMessage::Version {
                seq,
                major,
                minor,
                patch,
                text,
            } => {
                head(&mut out, 0x82, *seq);
                out.extend_from_slice(&[*major, *minor, *patch]);
                out.extend_from_slice(text.as_bytes());
            }
        }
        out
    }

    /// Parses a payload; `None` for anything malformed.
    pub fn decode(payload: &[u8]) -> Option<DeviceMessage> {
        let mut r = Reader(payload);
        let kind = r.u8()?;
        let seq = r.u16()?;
        let msg = match kind {
            0x01 => {
                let t_first_us = r.u32()?;
                let period_us = r.u16()?;
                let n = usize::from(r.u8()?);
                let counts = (0..n).map(|_| r.u16()).collect::<Option<Vec<_>>>()?;
                DeviceMessage::Samples {
                    seq,
                    t_first_us,
                    period_us,
                    counts,
                }
            }
            0x02 => DeviceMessage::Trigger {
                seq,
                t_us: r.u32()?,
                rising: match r.u8()? {
                    0 => false,
                    1 => true,
                    _ => return None,
                },
            },
            0x11 => {
                let t_us = r.u32()?;
                if u64::from(t_us) >= PROFILER_CLOCK_MODULUS_US {
                    return None;
                }
                let n = usize::from(r.u8()?);
                let raw = (0..n)
                    .map(|_| r.u16().map(|v| v as i16))
                    .collect::<Option<Vec<_>>>()?;
                DeviceMessage::Profile { seq, t_us, raw }
            }
            0x80 => DeviceMessage::Ack {
                seq,
                command: r.u8()?,
            },
            0x81 => DeviceMessage::Nak {
                seq,
                command: r.u8()?,
                code: r.u8()?,
                text: r.text()?,
            },
            0x82 => DeviceMessage::Version {
                seq,
                major: r.u8()?,
                minor: r.u8()?,
                patch: r.u8()?,
                text: r.text()?,
            },
            _ => return None,
        };
        r.0.is_empty().then_some(msg)
    }
}

/// Commands from the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    ArmStart,
    ArmStop,
    ArmSetRate { rate_hz: u16 },
    ArmGetVersion,
    ProfilerSetRate { rate_hz: u16 },
    ProfilerSetExposure { exposure_us: u32 },
    ProfilerGetVersion,
    ProfilerStart,
    ProfilerStop,
}

impl Command {
    pub fn code(self) -> u8 {
        match self {
            Command::ArmStart => 0x41,
            Command::ArmStop => 0x42,
            Command::ArmSetRate { .. } => 0x43,
            Command::ArmGetVersion => 0x44,
            Command::ProfilerSetRate { .. } => 0x51,
            Command::ProfilerSetExposure { .. } => 0x52,
            Command::ProfilerGetVersion => 0x53,
            Command::ProfilerStart => 0x54,
            Command::ProfilerStop => 0x55,
        }
    }

    /// Whether the arm controller (rather than the profiler) takes it.
    pub fn is_arm(self) -> bool {
        self.code() < 0x50
    }

    /// A name for error messages.
    pub fn name(self) -> &'static str {
        match self {
            Command::ArmStart | Command::ProfilerStart => "START",
            Command::ArmStop | Command::ProfilerStop => "STOP",
            Command::ArmSetRate { .. } | Command::ProfilerSetRate { .. } => "SET_RATE",
            Command::ArmGetVersion | Command::ProfilerGetVersion => "GET_VERSION",
            Command::ProfilerSetExposure { .. } => "SET_EXPOSURE",
        }
    }

    /// Whether a reply answers this command.
    pub fn is_answered_by(self, reply: &DeviceMessage) -> bool {
        match reply {
            DeviceMessage::Version { .. } => {
                matches!(self, Command::ArmGetVersion | Command::ProfilerGetVersion)
            }
            DeviceMessage::Ack { command, .. } | DeviceMessage::Nak { command, .. } => {
                *command == self.code()
            }
            _ => false,
        }
    }

    pub fn encode(self, seq: u16) -> Vec<u8> {
        let mut out = vec![self.code()];
        out.extend_from_slice(&seq.to_le_bytes());
        match self {
            Command::ArmSetRate { rate_hz } | Command::ProfilerSetRate { rate_hz } => {
                out.extend_from_slice(&rate_hz.to_le_bytes());
            }
            Command::ProfilerSetExposure { exposure_us } => {
                out.extend_from_slice(&exposure_us.to_le_bytes())
            }
            _ => {}
        }
        out
    }

    pub fn decode(payload: &[u8]) -> Option<(u16, Command)> {
        let mut r = Reader(payload);
        let code = r.u8()?;
        let seq = r.u16()?;
        let cmd = match code {
            0x41 => Command::ArmStart,
            0x42 => Command::ArmStop,
            0x43 => Command::ArmSetRate { rate_hz: r.u16()? },
            0x44 => Command::ArmGetVersion,
            0x51 => Command::ProfilerSetRate { rate_hz: r.u16()? },
            0x52 => Command::ProfilerSetExposure {
                exposure_us: r.u32()?,
            },
            0x53 => Command::ProfilerGetVersion,
            0x54 => Command::ProfilerStart,
            0x55 => Command::ProfilerStop,
            _ => return None,
        };
        r.0.is_empty().then_some((seq, cmd))
    }
}

struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let (head, tail) = self.0.split_first_chunk::<N>()?;
        self.0 = tail;
        Some(*head)
    }
    fn u8(&mut self) -> Option<u8> {
        self.take::<1>().map(|b| b[0])
    }
    fn u16(&mut self) -> Option<u16> {
        self.take::<2>().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take::<4>().map(u32::from_le_bytes)
    }
    fn text(&mut self) -> Option<String> {
        let s = std::str::from_utf8(self.0).ok()?.to_string();
        self.0 = &[];
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn documented_examples_are_the_bytes() {
        let m = DeviceMessage::Samples {
            seq: 7,
            t_first_us: 1000,
            period_us: 500,
            counts: vec![2048; 16],
        };
        let bytes = m.encode();
        assert_eq!(
            &bytes[..10],
            &[0x01, 0x07, 0x00, 0xe8, 0x03, 0x00, 0x00, 0xf4, 0x01, 0x10]
        );
        assert_eq!(&bytes[10..12], &[0x00, 0x08]);
        assert_eq!(
            Command::ArmSetRate { rate_hz: 2000 }.encode(3),
            [0x43, 0x03, 0x00, 0xd0, 0x07]
        );
    }

    fn message() -> impl Strategy<Value = DeviceMessage> {
        prop_oneof![
            (
                any::<u16>(),
                any::<u32>(),
                any::<u16>(),
                proptest::collection::vec(any::<u16>(), 0..64)
            )
                .prop_map(|(seq, t_first_us, period_us, counts)| {
                    DeviceMessage::Samples {
                        seq,
                        t_first_us,
                        period_us,
                        counts,
                    }
                }),
            (any::<u16>(), any::<u32>(), any::<bool>())
                .prop_map(|(seq, t_us, rising)| DeviceMessage::Trigger { seq, t_us, rising }),
            (
                any::<u16>(),
                0u32..128_000_000,
                proptest::collection::vec(any::<i16>(), 0..64)
            )
                .prop_map(|(seq, t_us, raw)| DeviceMessage::Profile { seq, t_us, raw }),
            (any::<u16>(), any::<u8>(), any::<u8>(), ".{0,20}").prop_map(
                |(seq, command, code, text)| {
                    DeviceMessage::Nak {
                        seq,
                        command,
                        code,
                        text,
                    }
                }
            ),
        ]
    }

    proptest! {
        #[test]
        fn messages_round_trip(m in message()) {
            prop_assert_eq!(DeviceMessage::decode(&m.encode()), Some(m));
        }

        #[test]
        fn arbitrary_payloads_never_panic(p in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = DeviceMessage::decode(&p);
            let _ = Command::decode(&p);
        }
    }
}
