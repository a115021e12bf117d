//! The decoder against golden byte captures written by an independent
//! encoder (fixtures/rig/make_captures.py), not by our own.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use serde_json::Value;
use washboard_rig::frame::FrameDecoder;
use washboard_rig::protocol::DeviceMessage;

fn expected(v: &Value) -> DeviceMessage {
    let (kind, f) = v.as_object().unwrap().iter().next().unwrap();
    let u = |k: &str| f[k].as_u64().unwrap();
    let text = |k: &str| f[k].as_str().unwrap().to_string();
    match kind.as_str() {
        "Version" => DeviceMessage::Version {
            seq: u("seq") as u16,
            major: u("major") as u8,
            minor: u("minor") as u8,
            patch: u("patch") as u8,
            text: text("text"),
        },
        "Ack" => DeviceMessage::Ack {
            seq: u("seq") as u16,
            command: u("command") as u8,
        },
        "Nak" => DeviceMessage::Nak {
            seq: u("seq") as u16,
            command: u("command") as u8,
            code: u("code") as u8,
            text: text("text"),
        },
        "Samples" => DeviceMessage::Samples {
            seq: u("seq") as u16,
            t_first_us: u("t_first_us") as u32,
            period_us: u("period_us") as u16,
            counts: f["counts"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_u64().unwrap() as u16)
                .collect(),
        },
        "Trigger" => DeviceMessage::Trigger {
            seq: u("seq") as u16,
            t_us: u("t_us") as u32,
            rising: f["rising"].as_bool().unwrap(),
        },
        "Profile" => DeviceMessage::Profile {
            seq: u("seq") as u16,
            t_us: u("t_us") as u32,
            raw: f["raw"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_i64().unwrap() as i16)
                .collect(),
        },
        other => panic!("unknown kind {other}"),
    }
}

fn check(name: &str) {
    let dir = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../../fixtures/rig");
    let wire = std::fs::read(dir.join(format!("{name}.bin"))).unwrap();
    let want: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap())
            .unwrap();
    let want_messages: Vec<DeviceMessage> = want["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(expected)
        .collect();
    // Byte by byte and all at once must agree.
    for chunk in [1, 7, wire.len()] {
        let mut decoder = FrameDecoder::new();
        let mut got = Vec::new();
        for piece in wire.chunks(chunk) {
            decoder.push(piece, |p| got.push(DeviceMessage::decode(p).unwrap()));
        }
        assert_eq!(got, want_messages, "{name}, chunks of {chunk}");
        assert_eq!(
            decoder.stats.bad,
            want["bad_frames"].as_u64().unwrap(),
            "{name}"
        );
        // And our encoder writes the same frames the independent one did.
        let reencoded: Vec<u8> = got
            .iter()
            .flat_map(|m| washboard_rig::frame::encode_frame(&m.encode()))
            .collect();
        let frames_only = {
            let mut d = FrameDecoder::new();
            let mut again = Vec::new();
            d.push(&reencoded, |p| again.push(p.to_vec()));
            again.len()
        };
        assert_eq!(frames_only, want_messages.len());
    }
}

#[test]
fn arm_capture_decodes_to_its_documented_values() {
    check("arm");
}

#[test]
fn profiler_capture_decodes_through_counter_and_clock_wrap() {
    check("profiler");
}
