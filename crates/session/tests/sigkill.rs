//! A child process records a session and is killed with SIGKILL at random
//! moments; recovery must give exactly the complete rotations, bit for bit.
#![allow(clippy::unwrap_used)]

mod common;

use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use common::{assert_bitwise_eq, rotation, run, source};
use washboard_session::{EventKind, Session, SessionWriter, Status, recover};

/// Set in the child: the session directory to record into.
const CHILD_ENV: &str = "WASHBOARD_TEST_SIGKILL_CHILD";
const TEST_NAME: &str = "sigkill_at_random_moments_loses_no_complete_rotation";
/// About 80 kB a record. A SIGKILL rarely tears a single write(2) to a
/// regular file, so torn records are covered byte by byte in `store.rs`;
/// this test covers a real process dying at random moments.
const SAMPLES: usize = 3000;

/// The child: append rotations 0, 1, 2, ... and acknowledge each on stdout
/// once `append` has returned (that is, once it is on disk).
fn child(dir: &str) {
    let mut w = SessionWriter::create(std::path::Path::new(dir), source(), run()).unwrap();
    let mut out = std::io::stdout();
    for n in 0..100_000 {
        w.append(&rotation(n, SAMPLES)).unwrap();
        writeln!(out, "appended {n}").unwrap();
        out.flush().unwrap();
    }
}

#[test]
fn sigkill_at_random_moments_loses_no_complete_rotation() {
    if let Ok(dir) = std::env::var(CHILD_ENV) {
        child(&dir);
        return;
    }
    let seed = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos() as u64
        | 1;
    println!("seed {seed}");
    let mut state = seed;
    let mut random = move |below: u64| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) % below
    };
    let tmp = tempfile::tempdir().unwrap();
    let exe = std::env::current_exe().unwrap();
    let (mut killed_with_session, mut torn) = (0, 0);
    for round in 0..24 {
        let dir = tmp.path().join(format!("round{round}"));
        let mut child = Command::new(&exe)
            .args([TEST_NAME, "--exact", "--nocapture", "--test-threads=1"])
            .env(CHILD_ENV, &dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Wait until the child has acknowledged a random number of
        // rotations (0 to 6), then a random extra delay, then kill it.
        let want = random(7);
        let stdout = child.stdout.take().unwrap();
        let reader = std::thread::spawn(move || {
            let mut acked: Option<u32> = None;
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                // Not a prefix match: the child's test harness prints
                // "test NAME ... " without a newline before the test
                // runs, so the first acknowledgement shares its line.
                if let Some((_, n)) = line.rsplit_once("appended ") {
                    acked = n.trim().parse().ok();
                }
            }
            acked
        });
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(20) {
            let records = dir.join("journal.wbj");
            let size = std::fs::metadata(&records).map(|m| m.len()).unwrap_or(0);
            if size as f64 >= want as f64 * (SAMPLES as f64 * 16.0) {
                break;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        std::thread::sleep(Duration::from_micros(random(30_000)));
        child.kill().unwrap(); // SIGKILL on Unix
        child.wait().unwrap();
        let acked = reader.join().unwrap();

        if !dir.join("session.toml").exists() {
            continue; // killed before it had created the session
        }
        if !dir.join("journal.wbj").exists()
            || std::fs::metadata(dir.join("journal.wbj")).unwrap().len() < 8
        {
            // Killed between creating session.toml and writing the
            // journal header: nothing was acknowledged.
            assert_eq!(acked, None, "round {round}");
            continue;
        }
        killed_with_session += 1;
        let report = recover(&dir).unwrap();
        let s = Session::open(&dir).unwrap();
        assert_eq!(s.meta.status, Status::Recovered);
        let kept = s.rotations.len();
        let acked_count = acked.map_or(0, |n| n as usize + 1);
        // Every acknowledged rotation is kept, and at most the one being
        // acknowledged when the kill came is extra.
        assert!(
            kept >= acked_count && kept <= acked_count + 1,
            "round {round} (seed {seed}): kept {kept}, acknowledged {acked_count}"
        );
        for (i, r) in s.rotations.iter().enumerate() {
            assert_bitwise_eq(r, &rotation(i as u32, SAMPLES));
        }
        if !report.damage.is_empty() {
            torn += 1;
            assert!(s.meta.events.iter().any(|e| e.kind == EventKind::TornTail));
        }
    }
    println!("{killed_with_session} kills with a session, {torn} of them mid-record");
    assert!(
        killed_with_session >= 12,
        "only {killed_with_session} of 24 kills found a session"
    );
}
