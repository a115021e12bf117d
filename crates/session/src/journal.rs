//! The append-only journal a session is recorded into.
//!
//! Parquet cannot be appended to safely, so while a session records, each
//! complete rotation (and each event) is appended to `journal.wbj` as one
//! self-checking record and the file is flushed to disk (`fdatasync`)
//! before the writer returns. Whatever byte the writer dies at, every
//! record that was fully written reads back bit for bit, and a torn or
//! corrupted record is recognised by its length and CRC and skipped:
//! recovery keeps every complete rotation and never invents one.
//!
//! Layout (all integers little-endian):
//!
//! ```text
//! file    = header record*
//! header  = "WBJRNL" version:u16             (8 bytes, version 1)
//! record  = "WREC" len:u32 crc32:u32 payload  (payload is `len` bytes)
//! payload = 0x01 rotation | 0x02 event | 0x03 snapshot
//! rotation = number:u32 flags:u8 [start_t_s:f64] [period_s:f64] [speed_m_s:f64]
//!            dropped:u32 n:u32 x_m:f64*n height_m:f64*n
//!            m:u32 t_s:f64*m x_m:f64*m z_m:f64*m in_contact:u8*m
//!            [0x01 fx_n:f64*m fz_n:f64*m]   (wheel forces, when measured)
//!            [0x02 valid:u8*m]              (sample validity, when some is not)
//!            (flags bits 0, 1, 2: start, period, speed present)
//! event    = the event as UTF-8 TOML text
//! snapshot = t_s:f64 n:u32 id:u32*n x_m y_m radius_m vx_m_s vy_m_s omega_rad_s:f64*n each
//!            mass_kg:f64*n (NaN where absent) fixed:u8*n
//! ```

use crate::grains::{GrainRow, Snapshot};
use crate::meta::Event;
use crate::rotation::{BedProfile, Rotation, WheelTrack};

/// The journal's name inside a session directory (present only while recording).
pub const FILE_NAME: &str = "journal.wbj";
pub(crate) const HEADER: &[u8; 8] = b"WBJRNL\x01\x00";
const RECORD_MAGIC: &[u8; 4] = b"WREC";
const RECORD_HEAD: usize = 12;
/// A length field above this is corruption, not a record: no rotation of
/// any source comes near 1 GiB.
const MAX_PAYLOAD: usize = 1 << 30;

const TAG_ROTATION: u8 = 1;
const TAG_EVENT: u8 = 2;
const TAG_SNAPSHOT: u8 = 3;

/// What a journal record holds.
// Entries are decoded and handed on one at a time, so the size of the
// largest variant costs nothing worth a box.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    Rotation(Rotation),
    Event(Event),
    Snapshot(Snapshot),
}

/// Encodes one record, header and CRC included.
pub(crate) fn encode(entry: &Entry) -> Vec<u8> {
    let mut payload = Vec::new();
    match entry {
        Entry::Rotation(r) => {
            payload.push(TAG_ROTATION);
            encode_rotation(r, &mut payload);
        }
        Entry::Event(e) => {
            payload.push(TAG_EVENT);
            payload.extend_from_slice(toml::to_string(e).unwrap_or_default().as_bytes());
        }
        Entry::Snapshot(snap) => {
            payload.push(TAG_SNAPSHOT);
            encode_snapshot(snap, &mut payload);
        }
    }
    let mut record = Vec::with_capacity(RECORD_HEAD + payload.len());
    record.extend_from_slice(RECORD_MAGIC);
    record.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    record.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    record.extend_from_slice(&payload);
    record
}

fn encode_rotation(r: &Rotation, out: &mut Vec<u8>) {
    out.extend_from_slice(&r.rotation.to_le_bytes());
    let optional = [r.start_t_s, r.period_s, r.speed_m_s];
    let flags = optional
        .iter()
        .enumerate()
        .fold(0u8, |f, (bit, v)| f | (u8::from(v.is_some()) << bit));
    out.push(flags);
    for v in optional.into_iter().flatten() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&r.dropped_samples.to_le_bytes());
    put_len(out, r.profile.x_m.len());
    put_f64s(out, &r.profile.x_m);
    put_f64s(out, &r.profile.height_m);
    put_len(out, r.wheel.len());
    put_f64s(out, &r.wheel.t_s);
    put_f64s(out, &r.wheel.x_m);
    put_f64s(out, &r.wheel.z_m);
    out.extend(r.wheel.in_contact.iter().map(|&c| u8::from(c)));
    // Optional trailer: a record without forces is the version-1 record.
    if !r.wheel.fz_n.is_empty() {
        out.push(1);
        put_f64s(out, &r.wheel.fx_n);
        put_f64s(out, &r.wheel.fz_n);
    }
    // Second optional trailer: validity, only when some sample is invalid.
    if r.wheel.valid.iter().any(|v| !v) {
        out.push(2);
        out.extend(r.wheel.valid.iter().map(|&v| u8::from(v)));
    }
}

fn encode_snapshot(s: &Snapshot, out: &mut Vec<u8>) {
    out.extend_from_slice(&s.t_s.to_le_bytes());
    put_len(out, s.grains.len());
    for id in &s.ids {
        out.extend_from_slice(&id.to_le_bytes());
    }
    let columns: [fn(&GrainRow) -> f64; 7] = [
        |g| g.x_m,
        |g| g.y_m,
        |g| g.radius_m,
        |g| g.vx_m_s,
        |g| g.vy_m_s,
        |g| g.omega_rad_s,
        |g| g.mass_kg.unwrap_or(f64::NAN),
    ];
    for get in columns {
        let values: Vec<f64> = s.grains.iter().map(get).collect();
        put_f64s(out, &values);
    }
    out.extend(s.grains.iter().map(|g| u8::from(g.fixed)));
}

fn decode_snapshot(cur: &mut Cursor) -> Option<Snapshot> {
    let t_s = cur.f64()?;
    let n = cur.u32()? as usize;
    let ids = (0..n).map(|_| cur.u32()).collect::<Option<Vec<u32>>>()?;
    let mut columns = Vec::with_capacity(7);
    for _ in 0..7 {
        columns.push(cur.f64s(n)?);
    }
    let fixed = cur.take(n)?.to_vec();
    let grains = (0..n)
        .map(|i| GrainRow {
            x_m: columns[0][i],
            y_m: columns[1][i],
            radius_m: columns[2][i],
            vx_m_s: columns[3][i],
            vy_m_s: columns[4][i],
            omega_rad_s: columns[5][i],
            mass_kg: Some(columns[6][i]).filter(|m| !m.is_nan()),
            fixed: fixed[i] != 0,
        })
        .collect();
    Some(Snapshot { t_s, ids, grains })
}

fn put_len(out: &mut Vec<u8>, n: usize) {
    out.extend_from_slice(&(n as u32).to_le_bytes());
}

fn put_f64s(out: &mut Vec<u8>, values: &[f64]) {
    out.reserve(values.len() * 8);
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// A stretch of the journal that held no valid record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset where the unusable bytes start.
    pub offset: u64,
    /// How many bytes were skipped.
    pub len: u64,
    /// Whether they run to the end of the file (a torn tail, the normal
    /// result of a writer dying mid-record).
    pub at_end: bool,
}

/// Everything a journal holds.
#[derive(Debug, Clone, Default)]
pub struct Contents {
    pub entries: Vec<Entry>,
    pub damage: Vec<Damage>,
}

/// Decodes a whole journal. Fails only on a missing or foreign header;
/// damaged records are skipped (the next record is found by its magic and
/// CRC) and reported in [`Contents::damage`].
pub(crate) fn decode(bytes: &[u8]) -> Result<Contents, String> {
    if bytes.len() < HEADER.len() {
        return Err(format!(
            "journal is {} bytes long, shorter than its 8-byte header",
            bytes.len()
        ));
    }
    if bytes[..6] != HEADER[..6] {
        return Err("not a washboard journal (bad magic)".into());
    }
    if bytes[6..8] != HEADER[6..8] {
        return Err(format!(
            "journal version {} is not supported",
            u16::from_le_bytes([bytes[6], bytes[7]])
        ));
    }
    let mut contents = Contents::default();
    let mut pos = HEADER.len();
    let mut damaged_from: Option<usize> = None;
    while pos < bytes.len() {
        match record_at(bytes, pos) {
            Some((entry, next)) => {
                if let Some(start) = damaged_from.take() {
                    contents.damage.push(Damage {
                        offset: start as u64,
                        len: (pos - start) as u64,
                        at_end: false,
                    });
                }
                contents.entries.push(entry);
                pos = next;
            }
            None => {
                damaged_from.get_or_insert(pos);
                // Resynchronise on the next record magic.
                pos = find_magic(bytes, pos + 1).unwrap_or(bytes.len());
            }
        }
    }
    if let Some(start) = damaged_from {
        contents.damage.push(Damage {
            offset: start as u64,
            len: (bytes.len() - start) as u64,
            at_end: true,
        });
    }
    Ok(contents)
}

fn find_magic(bytes: &[u8], from: usize) -> Option<usize> {
    bytes
        .get(from..)?
        .windows(RECORD_MAGIC.len())
        .position(|w| w == RECORD_MAGIC)
        .map(|i| from + i)
}

/// The record starting at `pos` and the offset after it, if it is whole
/// and its CRC matches.
fn record_at(bytes: &[u8], pos: usize) -> Option<(Entry, usize)> {
    let head = bytes.get(pos..pos + RECORD_HEAD)?;
    if &head[..4] != RECORD_MAGIC {
        return None;
    }
    let len = u32::from_le_bytes(head[4..8].try_into().ok()?) as usize;
    let crc = u32::from_le_bytes(head[8..12].try_into().ok()?);
    if len > MAX_PAYLOAD {
        return None;
    }
    let payload = bytes.get(pos + RECORD_HEAD..pos + RECORD_HEAD + len)?;
    if crc32fast::hash(payload) != crc {
        return None;
    }
    let entry = decode_payload(payload)?;
    Some((entry, pos + RECORD_HEAD + len))
}

fn decode_payload(payload: &[u8]) -> Option<Entry> {
    let (&tag, rest) = payload.split_first()?;
    match tag {
        TAG_ROTATION => {
            let mut cur = Cursor { bytes: rest };
            let r = decode_rotation(&mut cur)?;
            cur.bytes.is_empty().then_some(Entry::Rotation(r))
        }
        TAG_EVENT => {
            let text = std::str::from_utf8(rest).ok()?;
            toml::from_str(text).ok().map(Entry::Event)
        }
        TAG_SNAPSHOT => {
            let mut cur = Cursor { bytes: rest };
            let s = decode_snapshot(&mut cur)?;
            cur.bytes.is_empty().then_some(Entry::Snapshot(s))
        }
        _ => None,
    }
}

struct Cursor<'a> {
    bytes: &'a [u8],
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        if n > self.bytes.len() {
            return None;
        }
        let (head, tail) = self.bytes.split_at(n);
        self.bytes = tail;
        Some(head)
    }

    fn u8(&mut self) -> Option<u8> {
        self.take(1).map(|b| b[0])
    }

    fn u32(&mut self) -> Option<u32> {
        self.take(4)
            .and_then(|b| b.try_into().ok())
            .map(u32::from_le_bytes)
    }

    fn f64(&mut self) -> Option<f64> {
        self.take(8)
            .and_then(|b| b.try_into().ok())
            .map(f64::from_le_bytes)
    }

    fn f64s(&mut self, n: usize) -> Option<Vec<f64>> {
        let raw = self.take(n.checked_mul(8)?)?;
        Some(
            raw.chunks_exact(8)
                .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                .collect(),
        )
    }
}

fn decode_rotation(cur: &mut Cursor) -> Option<Rotation> {
    let rotation = cur.u32()?;
    let flags = cur.u8()?;
    if flags > 0b111 {
        return None;
    }
    let mut optional = [None; 3];
    for (bit, slot) in optional.iter_mut().enumerate() {
        if flags & (1 << bit) != 0 {
            *slot = Some(cur.f64()?);
        }
    }
    let [start_t_s, period_s, speed_m_s] = optional;
    let dropped_samples = cur.u32()?;
    let n = cur.u32()? as usize;
    let x_m = cur.f64s(n)?;
    let height_m = cur.f64s(n)?;
    let m = cur.u32()? as usize;
    let t_s = cur.f64s(m)?;
    let wx = cur.f64s(m)?;
    let z_m = cur.f64s(m)?;
    let in_contact = cur.take(m)?.iter().map(|&b| b != 0).collect();
    let (mut fx_n, mut fz_n, mut valid) = (Vec::new(), Vec::new(), Vec::new());
    // Trailers, each at most once and in tag order.
    let mut last_tag = 0u8;
    while !cur.bytes.is_empty() {
        let tag = cur.take(1)?[0];
        if tag <= last_tag {
            return None;
        }
        match tag {
            1 => (fx_n, fz_n) = (cur.f64s(m)?, cur.f64s(m)?),
            2 => valid = cur.take(m)?.iter().map(|&b| b != 0).collect(),
            _ => return None,
        }
        last_tag = tag;
    }
    Some(Rotation {
        rotation,
        start_t_s,
        period_s,
        speed_m_s,
        dropped_samples,
        profile: BedProfile { x_m, height_m },
        wheel: WheelTrack {
            t_s,
            x_m: wx,
            z_m,
            in_contact,
            fx_n,
            fz_n,
            valid,
        },
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    fn rotation(n: u32, samples: usize) -> Rotation {
        Rotation {
            rotation: n,
            start_t_s: (n != 1).then_some(f64::from(n) * 1.7),
            period_s: Some(1.7),
            speed_m_s: n.is_multiple_of(2).then_some(1.66),
            dropped_samples: n,
            profile: BedProfile {
                x_m: (0..samples).map(|i| i as f64 * 1e-3).collect(),
                height_m: (0..samples).map(|i| (i as f64).sin() * 1e-3).collect(),
            },
            wheel: WheelTrack {
                t_s: vec![0.0, 0.5],
                x_m: vec![0.0, 1.4],
                z_m: vec![0.01, -0.02],
                in_contact: vec![true, false],
                // Odd rotations carry wheel forces (the DEM's trailer).
                fx_n: if n % 2 == 1 {
                    vec![0.1, 0.0]
                } else {
                    Vec::new()
                },
                fz_n: if n % 2 == 1 {
                    vec![0.5, 0.0]
                } else {
                    Vec::new()
                },
                // Every third rotation has a sample at a sensor rail.
                valid: if n.is_multiple_of(3) {
                    vec![true, false]
                } else {
                    Vec::new()
                },
            },
        }
    }

    fn journal(entries: &[Entry]) -> Vec<u8> {
        let mut bytes = HEADER.to_vec();
        for e in entries {
            bytes.extend(encode(e));
        }
        bytes
    }

    #[test]
    fn records_round_trip() {
        let snapshot = Snapshot {
            t_s: 0.25,
            ids: vec![3, 9],
            grains: vec![
                GrainRow {
                    x_m: 0.1,
                    y_m: 0.2,
                    radius_m: 0.004,
                    mass_kg: Some(1.6e-4),
                    ..GrainRow::default()
                },
                GrainRow {
                    vx_m_s: -1.5,
                    omega_rad_s: 3.0,
                    radius_m: 0.0035,
                    fixed: true,
                    ..GrainRow::default()
                },
            ],
        };
        let entries = vec![
            Entry::Snapshot(snapshot),
            Entry::Rotation(rotation(0, 10)),
            Entry::Event(crate::meta::Event::now(
                crate::meta::EventKind::Info,
                "hello \"quoted\" ü",
            )),
            Entry::Rotation(rotation(1, 0)),
        ];
        let got = decode(&journal(&entries)).unwrap();
        assert!(got.damage.is_empty());
        // Events go through TOML at microsecond precision; compare the rest.
        assert_eq!(got.entries.len(), 4);
        assert_eq!(got.entries[0], entries[0]);
        assert_eq!(got.entries[1], entries[1]);
        assert_eq!(got.entries[3], entries[3]);
    }

    #[test]
    fn every_truncation_keeps_exactly_the_whole_records() {
        let entries: Vec<_> = (0..4).map(|n| Entry::Rotation(rotation(n, 7))).collect();
        let bytes = journal(&entries);
        let mut ends = vec![HEADER.len()];
        for e in &entries {
            ends.push(ends[ends.len() - 1] + encode(e).len());
        }
        for cut in HEADER.len()..=bytes.len() {
            let got = decode(&bytes[..cut]).unwrap();
            let whole = ends.iter().filter(|&&e| e <= cut).count() - 1;
            assert_eq!(got.entries.len(), whole, "cut at {cut}");
            assert_eq!(&got.entries[..], &entries[..whole]);
            let torn = !ends.contains(&cut);
            assert_eq!(got.damage.len(), usize::from(torn), "cut at {cut}");
        }
    }

    #[test]
    fn a_corrupted_middle_record_is_skipped_and_the_rest_kept() {
        let entries: Vec<_> = (0..3).map(|n| Entry::Rotation(rotation(n, 5))).collect();
        let mut bytes = journal(&entries);
        let second = HEADER.len() + encode(&entries[0]).len();
        bytes[second + 20] ^= 0x40;
        let got = decode(&bytes).unwrap();
        assert_eq!(got.entries, vec![entries[0].clone(), entries[2].clone()]);
        assert_eq!(got.damage.len(), 1);
        assert_eq!(got.damage[0].offset, second as u64);
        assert!(!got.damage[0].at_end);
    }

    #[test]
    fn foreign_and_short_files_are_errors() {
        assert!(
            decode(b"PAR1....")
                .unwrap_err()
                .contains("not a washboard journal")
        );
        assert!(decode(b"WBJ").unwrap_err().contains("shorter"));
        assert!(decode(b"WBJRNL\x09\x00").unwrap_err().contains("version 9"));
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..512)) {
            let mut bytes = HEADER.to_vec();
            bytes.extend(tail);
            let got = decode(&bytes).unwrap();
            // Random bytes essentially never carry a valid CRC-checked record.
            prop_assert!(got.entries.len() <= 1);
        }

        #[test]
        fn flipping_any_byte_never_invents_a_rotation(pos in 0usize..400, bit in 0u8..8) {
            let entries: Vec<_> = (0..3).map(|n| Entry::Rotation(rotation(n, 4))).collect();
            let mut bytes = journal(&entries);
            let pos = HEADER.len() + pos % (bytes.len() - HEADER.len());
            bytes[pos] ^= 1 << bit;
            let got = decode(&bytes).unwrap();
            for e in &got.entries {
                prop_assert!(entries.contains(e));
            }
            prop_assert!(got.entries.len() >= 2);
        }
    }
}
