//! Framing shared by both devices: COBS-encoded frames between zero bytes,
//! each carrying its payload and a CRC-16.
//!
//! ```text
//! on the wire:  00 | COBS(payload ++ crc16_le(payload)) | 00
//! ```
//!
//! COBS removes every zero from the encoded bytes, so a zero always marks
//! a frame boundary and the decoder resynchronises at the next zero after
//! any garbage. The sender puts a zero before as well as after each frame:
//! garbage on the line (a glitch, a half frame from before a reconnect) is
//! then closed off by the next frame's leading zero and costs no valid
//! frame. The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF), stored
//! little-endian.
//!
//! Golden captures of every message kind, with their decoded values, are
//! in `fixtures/rig/`; the protocol modules show byte-level examples.

/// CRC-16/CCITT-FALSE. `crc16(b"123456789") == 0x29B1`.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// COBS encoding: no zero byte in the output.
pub fn cobs_encode(data: &[u8], out: &mut Vec<u8>) {
    let mut code_at = out.len();
    out.push(0);
    let mut code: u8 = 1;
    for &b in data {
        if b == 0 {
            out[code_at] = code;
            code_at = out.len();
            out.push(0);
            code = 1;
        } else {
            out.push(b);
            code += 1;
            if code == 0xFF {
                out[code_at] = code;
                code_at = out.len();
                out.push(0);
                code = 1;
            }
        }
    }
    out[code_at] = code;
}

/// COBS decoding; `None` for input that no encoder produces.
pub fn cobs_decode(data: &[u8]) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(data.len());
    let mut i = 0;
    while i < data.len() {
        let code = usize::from(data[i]);
        let end = i + code;
        if code == 0 || end > data.len() || data[i + 1..end].contains(&0) {
            return None;
        }
        out.extend_from_slice(&data[i + 1..end]);
        // A block shorter than the maximum stands for its data and a zero,
        // except at the very end.
        if code < 0xFF && end < data.len() {
            out.push(0);
        }
        i = end;
    }
    Some(out)
}

/// One frame on the wire for `payload`.
pub fn encode_frame(payload: &[u8]) -> Vec<u8> {
    let mut body = Vec::with_capacity(payload.len() + 2);
    body.extend_from_slice(payload);
    body.extend_from_slice(&crc16(payload).to_le_bytes());
    let mut out = Vec::with_capacity(body.len() + body.len() / 254 + 3);
    out.push(0);
    cobs_encode(&body, &mut out);
    out.push(0);
    out
}

/// Counts kept by the decoder.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameStats {
    /// Frames whose CRC matched.
    pub good: u64,
    /// Stretches between zeros that were not a valid frame.
    pub bad: u64,
    /// Bytes in those stretches.
    pub bad_bytes: u64,
}

/// The longest frame either device sends, encoded; longer stretches are
/// garbage and are dropped without buffering them.
pub const MAX_FRAME: usize = 1024;

/// Splits a byte stream into checked payloads.
#[derive(Debug, Default)]
pub struct FrameDecoder {
    buf: Vec<u8>,
    overflow: bool,
    pub stats: FrameStats,
}

impl FrameDecoder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds bytes; calls `on_payload` for every valid frame completed.
    pub fn push(&mut self, bytes: &[u8], mut on_payload: impl FnMut(&[u8])) {
        for &b in bytes {
            if b != 0 {
                if self.buf.len() < MAX_FRAME {
                    self.buf.push(b);
                } else {
                    self.overflow = true;
                    self.stats.bad_bytes += 1;
                }
                continue;
            }
            if self.buf.is_empty() && !self.overflow {
                continue; // the zero between two frames
            }
            if self.overflow {
                self.stats.bad += 1;
                self.stats.bad_bytes += self.buf.len() as u64;
            } else {
                match cobs_decode(&self.buf).filter(|body| body.len() >= 2) {
                    Some(body) => {
                        let (payload, crc) = body.split_at(body.len() - 2);
                        if crc16(payload).to_le_bytes() == [crc[0], crc[1]] {
                            self.stats.good += 1;
                            on_payload(payload);
                        } else {
                            self.stats.bad += 1;
                            self.stats.bad_bytes += self.buf.len() as u64;
                        }
                    }
                    None => {
                        self.stats.bad += 1;
                        self.stats.bad_bytes += self.buf.len() as u64;
                    }
                }
            }
            self.buf.clear();
            self.overflow = false;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn crc16_check_value() {
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }

    #[test]
    fn cobs_known_vectors() {
        // Vectors from the COBS paper / common test suites.
        let cases: &[(&[u8], &[u8])] = &[
            (&[0x00], &[0x01, 0x01]),
            (&[0x00, 0x00], &[0x01, 0x01, 0x01]),
            (&[0x11, 0x22, 0x00, 0x33], &[0x03, 0x11, 0x22, 0x02, 0x33]),
            (&[0x11, 0x22, 0x33, 0x44], &[0x05, 0x11, 0x22, 0x33, 0x44]),
            (&[0x11, 0x00, 0x00, 0x00], &[0x02, 0x11, 0x01, 0x01, 0x01]),
        ];
        for (raw, enc) in cases {
            let mut out = Vec::new();
            cobs_encode(raw, &mut out);
            assert_eq!(&out, enc, "{raw:02x?}");
            assert_eq!(cobs_decode(enc).unwrap(), *raw);
        }
        let long: Vec<u8> = (1..=254).collect();
        let mut out = Vec::new();
        cobs_encode(&long, &mut out);
        assert_eq!(out[0], 0xFF);
        assert_eq!(out.len(), 256);
        assert_eq!(cobs_decode(&out).unwrap(), long);
    }

    fn decode_all(bytes: &[u8]) -> (Vec<Vec<u8>>, FrameStats) {
        let mut d = FrameDecoder::new();
        let mut got = Vec::new();
        d.push(bytes, |p| got.push(p.to_vec()));
        (got, d.stats)
    }

    proptest! {
        #[test]
        fn cobs_round_trips(data in proptest::collection::vec(any::<u8>(), 0..700)) {
            let mut enc = Vec::new();
            cobs_encode(&data, &mut enc);
            prop_assert!(!enc.contains(&0));
            prop_assert_eq!(cobs_decode(&enc).unwrap(), data);
        }

        #[test]
        fn random_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..4000)) {
            let (_, stats) = decode_all(&data);
            prop_assert!(stats.bad_bytes <= data.len() as u64);
        }

        /// Frames separated by arbitrary garbage: every frame comes through.
        #[test]
        fn no_valid_frame_is_lost_to_garbage(
            frames in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 1..200), 1..20),
            garbage in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..300), 20),
        ) {
            let mut wire = Vec::new();
            for (f, g) in frames.iter().zip(&garbage) {
                wire.extend_from_slice(g);
                wire.extend(encode_frame(f));
            }
            let (got, _) = decode_all(&wire);
            // Garbage can by chance hold a valid frame (2^-16); every real
            // frame must be there, in order.
            let mut it = got.iter();
            for f in &frames {
                prop_assert!(it.any(|g| g == f), "frame lost");
            }
        }

        /// A corrupted byte costs at most the frame it hits.
        #[test]
        fn a_flipped_byte_costs_one_frame(
            frames in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 1..100), 3..10),
            at in any::<prop::sample::Index>(),
            flip in 1u8..=255,
        ) {
            let encoded: Vec<Vec<u8>> = frames.iter().map(|f| encode_frame(f)).collect();
            let wire: Vec<u8> = encoded.concat();
            let pos = at.index(wire.len());
            let mut bad = wire.clone();
            bad[pos] ^= flip;
            let (got, _) = decode_all(&bad);
            prop_assert!(got.len() + 1 >= frames.len(), "{} of {}", got.len(), frames.len());
            for g in &got {
                prop_assert!(frames.contains(g));
            }
        }
    }
}
