//! Arbitrary bytes into the frame decoder and both message parsers: no
//! panic, the same result whole or in chunks, and every message that
//! parses re-encodes to itself.
#![no_main]

use libfuzzer_sys::fuzz_target;
use washboard_rig::frame::{FrameDecoder, encode_frame};
use washboard_rig::protocol::{Command, DeviceMessage};

fuzz_target!(|data: &[u8]| {
    let mut whole = FrameDecoder::new();
    let mut payloads = Vec::new();
    whole.push(data, |p| payloads.push(p.to_vec()));

    let chunk = 1 + data.first().map_or(0, |&b| usize::from(b % 17));
    let mut chunked = FrameDecoder::new();
    let mut again = Vec::new();
    for piece in data.chunks(chunk) {
        chunked.push(piece, |p| again.push(p.to_vec()));
    }
    assert_eq!(payloads, again);
    assert_eq!(whole.stats, chunked.stats);
    assert!(whole.stats.bad_bytes <= data.len() as u64);

    for p in &payloads {
        if let Some(m) = DeviceMessage::decode(p) {
            assert_eq!(DeviceMessage::decode(&m.encode()), Some(m.clone()));
            let mut d = FrameDecoder::new();
            let mut back = Vec::new();
            d.push(&encode_frame(&m.encode()), |q| back.push(q.to_vec()));
            assert_eq!(back, vec![m.encode()]);
        }
        if let Some((seq, c)) = Command::decode(p) {
            assert_eq!(Command::decode(&c.encode(seq)), Some((seq, c)));
        }
    }
});
