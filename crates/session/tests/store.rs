//! Write -> read round trips, recovery after truncation at any byte, and
//! errors on damaged or foreign files.
#![allow(clippy::unwrap_used)]

mod common;

use std::fs;
use std::path::Path;

use common::{assert_bitwise_eq, rotation, run, source};
use washboard_session::{Event, EventKind, Session, SessionWriter, Status, recover};

fn write_session(dir: &Path, rotations: &[washboard_session::Rotation], status: Status) {
    let mut w = SessionWriter::create(dir, source(), run()).unwrap();
    w.log(Event::now(EventKind::Gap, "arm port gone for 1.2 s").at_rotation(1))
        .unwrap();
    for r in rotations {
        w.append(r).unwrap();
    }
    w.log(Event::now(EventKind::Reconnect, "arm port back"))
        .unwrap();
    w.finish(status).unwrap();
}

#[test]
fn write_then_read_preserves_every_value_and_type() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let rotations: Vec<_> = [0, 1, 2, 3, 5, 8, 13]
        .iter()
        .map(|&n| rotation(n, 64 + n as usize))
        .collect();
    write_session(&dir, &rotations, Status::Complete);

    let s = Session::open(&dir).unwrap();
    assert_eq!(s.meta.status, Status::Complete);
    assert_eq!(s.meta.source, source());
    assert_eq!(s.meta.run, run());
    assert_eq!(s.meta.events.len(), 2);
    assert_eq!(s.meta.events[0].kind, EventKind::Gap);
    assert_eq!(s.meta.events[0].rotation, Some(1));
    assert_eq!(s.rotations.len(), rotations.len());
    for (a, b) in rotations.iter().zip(&s.rotations) {
        assert_bitwise_eq(a, b);
    }
    // The journal is gone once the tables are written.
    assert!(!dir.join("journal.wbj").exists());
    for t in ["rotations.parquet", "profiles.parquet", "wheel.parquet"] {
        assert!(dir.join(t).is_file(), "{t}");
    }
}

#[test]
fn tables_have_the_documented_columns_and_types() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    write_session(&dir, &[rotation(0, 8), rotation(1, 8)], Status::Aborted);
    let expect: &[(&str, &[(&str, &str)])] = &[
        (
            "rotations.parquet",
            &[
                ("rotation", "u32"),
                ("start_t_s", "f64"),
                ("period_s", "f64"),
                ("speed_m_s", "f64"),
                ("profile_samples", "u32"),
                ("wheel_samples", "u32"),
                ("dropped_samples", "u32"),
            ],
        ),
        (
            "profiles.parquet",
            &[("rotation", "u32"), ("x_m", "f64"), ("height_m", "f64")],
        ),
        (
            "wheel.parquet",
            &[
                ("rotation", "u32"),
                ("t_s", "f64"),
                ("x_m", "f64"),
                ("z_m", "f64"),
                ("in_contact", "bool"),
                // The test rotations carry wheel forces in every third.
                ("fx_n", "f64"),
                ("fz_n", "f64"),
                // ... and samples at a sensor rail in some.
                ("valid", "bool"),
            ],
        ),
    ];
    for (file, columns) in expect {
        let frame = washboard_session::tables::read_table(&dir.join(file)).unwrap();
        let got: Vec<(String, String)> = frame
            .columns()
            .iter()
            .map(|c| (c.name().to_string(), c.dtype().to_string()))
            .collect();
        let want: Vec<(String, String)> = columns
            .iter()
            .map(|(n, t)| (n.to_string(), t.to_string()))
            .collect();
        assert_eq!(got, want, "{file}");
    }
    assert_eq!(Session::open(&dir).unwrap().meta.status, Status::Aborted);
}

#[test]
fn a_live_session_reads_from_its_journal_and_recovery_is_refused_while_locked() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let mut w = SessionWriter::create(&dir, source(), run()).unwrap();
    w.append(&rotation(0, 16)).unwrap();
    w.append(&rotation(1, 16)).unwrap();
    let live = Session::open(&dir).unwrap();
    assert_eq!(live.meta.status, Status::Recording);
    assert_eq!(live.rotations.len(), 2);
    let e = recover(&dir).unwrap_err().to_string();
    assert!(e.contains("live writer"), "{e}");
    w.finish(Status::Complete).unwrap();
    assert!(
        recover(&dir)
            .unwrap_err()
            .to_string()
            .contains("nothing to recover")
    );
}

#[test]
fn rotations_are_counted_without_reading_the_tables_and_a_damaged_count_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let rotations: Vec<_> = (0..5).map(|n| rotation(n, 24)).collect();
    write_session(&dir, &rotations, Status::Complete);
    assert_eq!(Session::count_rotations(&dir).unwrap(), 5);
    // The large tables are not read: a damaged profile table does not
    // change the count (Session::open would refuse it).
    fs::write(dir.join("profiles.parquet"), b"not parquet").unwrap();
    assert!(Session::open(&dir).is_err());
    assert_eq!(Session::count_rotations(&dir).unwrap(), 5);
    // The rotation table is checked against its digest.
    let p = dir.join("rotations.parquet");
    let mut bytes = fs::read(&p).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0xff;
    fs::write(&p, &bytes).unwrap();
    let e = Session::count_rotations(&dir).unwrap_err().to_string();
    assert!(
        e.contains("rotations.parquet") && e.contains("damaged"),
        "{e}"
    );

    // A live session is counted from its journal.
    let live = tmp.path().join("live");
    let mut w = SessionWriter::create(&live, source(), run()).unwrap();
    w.append(&rotation(0, 16)).unwrap();
    w.append(&rotation(1, 16)).unwrap();
    assert_eq!(Session::count_rotations(&live).unwrap(), 2);
    w.finish(Status::Complete).unwrap();
    assert_eq!(Session::count_rotations(&live).unwrap(), 2);
}

#[test]
fn writer_refuses_bad_rotations_without_touching_the_journal() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    let mut w = SessionWriter::create(&dir, source(), run()).unwrap();
    w.append(&rotation(3, 16)).unwrap();
    let size = fs::metadata(dir.join("journal.wbj")).unwrap().len();
    let e = w.append(&rotation(3, 16)).unwrap_err().to_string();
    assert!(e.contains("must increase"), "{e}");
    let mut bad = rotation(4, 16);
    bad.profile.height_m[5] = f64::NAN;
    let e = w.append(&bad).unwrap_err().to_string();
    assert!(e.contains("height_m[5]"), "{e}");
    assert_eq!(fs::metadata(dir.join("journal.wbj")).unwrap().len(), size);
    drop(w);
    assert_eq!(recover(&dir).unwrap().rotations, 1);
}

#[test]
fn recovery_after_truncation_at_many_bytes_keeps_exactly_the_whole_rotations() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("live");
    let rotations: Vec<_> = (0..5).map(|n| rotation(n, 40)).collect();
    let mut w = SessionWriter::create(&dir, source(), run()).unwrap();
    let mut ends = vec![fs::metadata(dir.join("journal.wbj")).unwrap().len()];
    for r in &rotations {
        w.append(r).unwrap();
        ends.push(fs::metadata(dir.join("journal.wbj")).unwrap().len());
    }
    drop(w); // the writer "dies": status stays recording
    let journal = fs::read(dir.join("journal.wbj")).unwrap();
    let meta = fs::read(dir.join("session.toml")).unwrap();
    // Every record boundary, every byte around it, and a stride in between.
    let mut cuts: Vec<u64> = (8..journal.len() as u64).step_by(97).collect();
    for &e in &ends {
        cuts.extend([e.saturating_sub(1), e, e + 1]);
    }
    cuts.retain(|&c| c >= 8 && c <= journal.len() as u64);
    for cut in cuts {
        let d = tmp.path().join(format!("cut{cut}"));
        fs::create_dir(&d).unwrap();
        fs::write(d.join("session.toml"), &meta).unwrap();
        fs::write(d.join("journal.wbj"), &journal[..cut as usize]).unwrap();
        let report = recover(&d).unwrap();
        let whole = ends.iter().filter(|&&e| e <= cut).count() - 1;
        assert_eq!(report.rotations, whole, "cut at byte {cut}");
        let torn = !ends.contains(&cut);
        assert_eq!(report.damage.len(), usize::from(torn), "cut at byte {cut}");
        let s = Session::open(&d).unwrap();
        assert_eq!(s.meta.status, Status::Recovered);
        assert_eq!(
            s.meta.events.iter().any(|e| e.kind == EventKind::TornTail),
            torn,
            "cut at byte {cut}"
        );
        for (a, b) in rotations.iter().zip(&s.rotations) {
            assert_bitwise_eq(a, b);
        }
        fs::remove_dir_all(&d).unwrap();
    }
}

fn error_of(dir: &Path) -> String {
    format!("{}", Session::open(dir).unwrap_err())
}

#[test]
fn damaged_and_foreign_files_give_errors_that_name_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good");
    write_session(&good, &[rotation(0, 32), rotation(1, 32)], Status::Complete);
    let copy = |name: &str| {
        let d = tmp.path().join(name);
        fs::create_dir(&d).unwrap();
        for entry in fs::read_dir(&good).unwrap() {
            let entry = entry.unwrap();
            fs::copy(entry.path(), d.join(entry.file_name())).unwrap();
        }
        d
    };

    // A truncated Parquet table.
    let d = copy("truncated");
    let p = d.join("profiles.parquet");
    let bytes = fs::read(&p).unwrap();
    for cut in [0, 4, bytes.len() / 2, bytes.len() - 1] {
        fs::write(&p, &bytes[..cut]).unwrap();
        let e = error_of(&d);
        assert!(e.contains("profiles.parquet"), "cut {cut}: {e}");
    }

    // Corrupted bytes in the middle of a table: an error or (if the
    // damage hits padding) the same data, never a panic.
    let d = copy("corrupt");
    let p = d.join("wheel.parquet");
    let bytes = fs::read(&p).unwrap();
    for i in (0..bytes.len()).step_by(7) {
        let mut b = bytes.clone();
        b[i] ^= 0xff;
        fs::write(&p, &b).unwrap();
        if let Err(e) = Session::open(&d) {
            assert!(e.to_string().contains("wheel.parquet"), "byte {i}: {e}");
        }
    }

    // The Parquet decoder itself, on corrupted bytes (digests aside): an
    // error naming the file or the same table, never a panic.
    let bytes = fs::read(good.join("wheel.parquet")).unwrap();
    let scratch = tmp.path().join("scratch.parquet");
    for i in (0..bytes.len()).step_by(3) {
        let mut b = bytes.clone();
        b[i] = b[i].wrapping_add(0x55);
        fs::write(&scratch, &b).unwrap();
        if let Err(e) = washboard_session::tables::read_table(&scratch) {
            assert!(e.to_string().contains("scratch.parquet"), "byte {i}: {e}");
        }
    }

    // A foreign file in place of a table.
    let d = copy("foreign");
    fs::write(d.join("rotations.parquet"), b"rotation,x_m\n1,2\n").unwrap();
    assert!(error_of(&d).contains("rotations.parquet"));

    // A Parquet file with other columns, in a session.toml without
    // digests (as another tool might write it).
    let d = copy("wrong-columns");
    fs::copy(good.join("profiles.parquet"), d.join("wheel.parquet")).unwrap();
    let meta = fs::read_to_string(d.join("session.toml")).unwrap();
    let without_digests = &meta[..meta.find("[tables.").unwrap()];
    fs::write(d.join("session.toml"), without_digests).unwrap();
    let e = error_of(&d);
    assert!(e.contains("wheel.parquet") && e.contains("t_s"), "{e}");

    // A missing table.
    let d = copy("missing");
    fs::remove_file(d.join("rotations.parquet")).unwrap();
    assert!(error_of(&d).contains("rotations.parquet"));

    // session.toml damaged: binary, truncated, unknown key.
    let d = copy("meta");
    let meta = fs::read_to_string(good.join("session.toml")).unwrap();
    fs::write(d.join("session.toml"), [0xff, 0xfe, 0x00, 0x01]).unwrap();
    assert!(error_of(&d).contains("session.toml"));
    fs::write(d.join("session.toml"), &meta[..meta.len() / 3]).unwrap();
    assert!(error_of(&d).contains("session.toml"));
    fs::write(d.join("session.toml"), format!("colour = \"red\"\n{meta}")).unwrap();
    let e = error_of(&d);
    assert!(e.contains("session.toml:1:") && e.contains("colour"), "{e}");

    // A journal with a foreign header.
    let live = tmp.path().join("live");
    let w = SessionWriter::create(&live, source(), run()).unwrap();
    drop(w);
    fs::write(live.join("journal.wbj"), b"PAR1 not a journal").unwrap();
    assert!(error_of(&live).contains("journal.wbj"));
    assert!(
        recover(&live)
            .unwrap_err()
            .to_string()
            .contains("journal.wbj")
    );

    // Not a session at all.
    assert!(error_of(tmp.path()).contains("no session.toml"));
}

#[test]
fn creating_over_a_non_empty_directory_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    fs::write(tmp.path().join("precious.txt"), "data").unwrap();
    let e = SessionWriter::create(tmp.path(), source(), run())
        .unwrap_err()
        .to_string();
    assert!(e.contains("not empty"), "{e}");
    assert_eq!(
        fs::read_to_string(tmp.path().join("precious.txt")).unwrap(),
        "data"
    );
}

#[test]
fn grain_snapshots_round_trip_and_grain_tables_name_bad_lines() {
    use washboard_session::grains::{GrainRow, Snapshot, read_grain_table};
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("dem");
    let snap = |t: f64| Snapshot {
        t_s: t,
        ids: vec![0, 1, 2],
        grains: (0..3)
            .map(|i| GrainRow {
                x_m: 0.01 * f64::from(i) + t,
                y_m: 0.004,
                radius_m: 0.004,
                vx_m_s: t,
                mass_kg: (i != 1).then_some(1.6e-4),
                fixed: i == 2,
                ..GrainRow::default()
            })
            .collect(),
    };
    let mut w = SessionWriter::create(&dir, source(), run()).unwrap();
    w.append_snapshot(&snap(0.0)).unwrap();
    w.append(&rotation(0, 8)).unwrap();
    w.append_snapshot(&snap(0.5)).unwrap();
    w.finish(Status::Complete).unwrap();
    let s = Session::open(&dir).unwrap();
    assert_eq!(s.snapshots().unwrap(), vec![snap(0.0), snap(0.5)]);
    assert!(s.meta.tables.contains_key("grains.parquet"));

    let csv = tmp.path().join("bed.csv");
    fs::write(
        &csv,
        "x_m,y_m,radius_m,fixed\n0.0,0.004,0.004,1\n0.01,0.004,-0.004,0\n",
    )
    .unwrap();
    let e = read_grain_table(&csv).unwrap_err().to_string();
    assert!(e.contains("bed.csv:3:") && e.contains("radius_m"), "{e}");
    fs::write(
        &csv,
        "x_m,y_m,radius_m,fixed\n0.0,0.004,0.004,1\n0.01,0.012,0.004,0\n",
    )
    .unwrap();
    let grains = read_grain_table(&csv).unwrap();
    assert_eq!(grains.len(), 2);
    assert!(grains[0].fixed && !grains[1].fixed);
    assert_eq!(grains[1].mass_kg, None);
}

/// A closed session reopened and resumed (a DEM run extended past its
/// passes) ends with the tables of one written straight through, and its
/// event log keeps the old events once; an aborted or live one is refused.
#[test]
fn a_reopened_session_continues_into_the_tables_of_one_written_straight_through() {
    use washboard_session::grains::{GrainRow, Snapshot};
    let snap = |t: f64| Snapshot {
        t_s: t,
        ids: vec![0, 1],
        grains: (0..2)
            .map(|i| GrainRow {
                x_m: 0.01 * f64::from(i) + t,
                y_m: 0.004,
                radius_m: 0.004,
                ..GrainRow::default()
            })
            .collect(),
    };
    let tmp = tempfile::tempdir().unwrap();
    let write = |dir: &Path, rotations: std::ops::Range<u32>, w: Option<SessionWriter>| {
        let mut w = w.unwrap_or_else(|| {
            let mut w = SessionWriter::create(dir, source(), run()).unwrap();
            w.log(Event::now(EventKind::Info, "started")).unwrap();
            w.append_snapshot(&snap(0.0)).unwrap();
            w
        });
        for n in rotations {
            w.append(&rotation(n, 16 + n as usize)).unwrap();
            w.append_snapshot(&snap(f64::from(n + 1))).unwrap();
        }
        w.finish(Status::Complete).unwrap();
    };
    let whole = tmp.path().join("whole");
    write(&whole, 0..5, None);
    let cut = tmp.path().join("cut");
    write(&cut, 0..3, None);

    SessionWriter::reopen(&cut).unwrap();
    let live = Session::open(&cut).unwrap();
    assert_eq!(live.meta.status, Status::Recording);
    assert_eq!(live.rotations.len(), 3, "read back from the journal");
    // Continued after rotation 1, as from a checkpoint one pass behind:
    // rotation 2 and the snapshot after it are made again.
    let w = SessionWriter::resume(&cut, 2, 2.5).unwrap();
    write(&cut, 2..5, Some(w));

    let (a, b) = (Session::open(&whole).unwrap(), Session::open(&cut).unwrap());
    assert_eq!(b.meta.status, Status::Complete);
    assert_eq!(a.rotations.len(), b.rotations.len());
    for (x, y) in a.rotations.iter().zip(&b.rotations) {
        assert_bitwise_eq(x, y);
    }
    assert_eq!(a.snapshots().unwrap(), b.snapshots().unwrap());
    for t in [
        "rotations.parquet",
        "profiles.parquet",
        "wheel.parquet",
        "grains.parquet",
    ] {
        assert_eq!(
            fs::read(whole.join(t)).unwrap(),
            fs::read(cut.join(t)).unwrap(),
            "{t}"
        );
    }
    let started = b
        .meta
        .events
        .iter()
        .filter(|e| e.message == "started")
        .count();
    assert_eq!(started, 1, "the old event log is kept once");
    assert!(
        b.meta
            .events
            .iter()
            .any(|e| e.message.starts_with("resumed"))
    );

    // A recovered session (its writer died) is reopened too.
    let died = tmp.path().join("died");
    {
        let mut w = SessionWriter::create(&died, source(), run()).unwrap();
        w.append(&rotation(0, 8)).unwrap();
        w.append(&rotation(1, 8)).unwrap();
    }
    recover(&died).unwrap();
    SessionWriter::reopen(&died).unwrap();
    let s = Session::open(&died).unwrap();
    assert_eq!((s.meta.status, s.rotations.len()), (Status::Recording, 2));

    // Only closed sessions with their rotations intact are reopened.
    let aborted = tmp.path().join("aborted");
    write_session(&aborted, &[rotation(0, 8)], Status::Aborted);
    let e = SessionWriter::reopen(&aborted).unwrap_err().to_string();
    assert!(
        e.contains("aborted") && e.contains("complete or recovered"),
        "{e}"
    );
    let recording = tmp.path().join("recording");
    let _live = SessionWriter::create(&recording, source(), run()).unwrap();
    let e = SessionWriter::reopen(&recording).unwrap_err().to_string();
    assert!(e.contains("recording"), "{e}");
}
