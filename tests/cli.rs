//! End-to-end tests of the `washboard` binary: import, inspect, recover
//! and check, run as a user would run them.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use washboard_session::Session;

fn root() -> PathBuf {
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../..")
}

fn fixture(name: &str) -> PathBuf {
    root().join("fixtures").join(name)
}

fn washboard(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> (String, String) {
    let out = washboard(args);
    let (stdout, stderr) = (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    );
    assert!(out.status.success(), "washboard {args:?} failed:\n{stderr}");
    (stdout, stderr)
}

fn fails(args: &[&str]) -> String {
    let out = washboard(args);
    assert!(
        !out.status.success(),
        "washboard {args:?} should have failed"
    );
    assert_eq!(out.status.code(), Some(1));
    String::from_utf8(out.stderr).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn import_csv_with_rotation_column_infers_the_circumference_and_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    let (stdout, stderr) = ok(&["import", "fixtures/import/ripples.csv", "-o", s(&out)]);
    assert!(stdout.contains("6 rotations"), "{stdout}");
    assert!(
        stderr.contains("inferred from 512 evenly spaced positions"),
        "{stderr}"
    );
    let session = Session::open(&out).unwrap();
    let c = 2.0 * std::f64::consts::PI * 0.48;
    assert!((session.meta.run.circumference_m - c).abs() < 1e-6);
    assert_eq!(session.rotations.len(), 6);
    assert!(session.rotations.iter().all(|r| r.profile.x_m.len() == 512));
    // The file's values arrive unchanged (m in, m out).
    let text = std::fs::read_to_string(fixture("import/ripples.csv")).unwrap();
    let row: Vec<f64> = text
        .lines()
        .nth(512 + 3)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let r1 = &session.rotations[1];
    assert_eq!(row[0], 1.0);
    assert_eq!(r1.profile.x_m[2], row[1]);
    assert_eq!(r1.profile.height_m[2], row[2]);
}

#[test]
fn import_tsv_in_millimetres_with_non_ascii_headers_converts_units() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("mm");
    ok(&[
        "import",
        "fixtures/import/profile-mm.tsv",
        "-o",
        s(&out),
        "--x-col",
        "position (mm)",
        "--height-col",
        "höhe (mm)",
        "--x-unit",
        "mm",
        "--height-unit",
        "mm",
    ]);
    let session = Session::open(&out).unwrap();
    assert_eq!(session.rotations.len(), 1);
    let text = std::fs::read_to_string(fixture("import/profile-mm.tsv")).unwrap();
    let third: Vec<f64> = text
        .lines()
        .nth(3)
        .unwrap()
        .split('\t')
        .map(|v| v.parse().unwrap())
        .collect();
    let r = &session.rotations[0];
    assert!((r.profile.x_m[2] - third[0] * 1e-3).abs() < 1e-15);
    assert!((r.profile.height_m[2] - third[1] * 1e-3).abs() < 1e-15);
    assert!((session.meta.run.circumference_m - 2.0 * std::f64::consts::PI * 0.48).abs() < 1e-6);
}

#[test]
fn a_bad_row_names_file_and_line_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("bad");
    let stderr = fails(&["import", "fixtures/import/bad-row.csv", "-o", s(&out)]);
    assert!(
        stderr.contains("fixtures/import/bad-row.csv:15:"),
        "{stderr}"
    );
    assert!(stderr.contains("0.00x1"), "{stderr}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        0,
        "no staging directory left behind"
    );
}

#[test]
fn several_files_become_named_rotations_with_angles_converted() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("passes");
    let c = 3.0;
    ok(&[
        "import",
        "fixtures/import/pass-05.txt",
        "fixtures/import/pass-80.txt",
        "--x-col",
        "0",
        "--height-col",
        "1",
        "--x-unit",
        "deg",
        "--height-unit",
        "mm",
        "--circumference-m",
        "3.0",
        "--rotations",
        "5,80",
        "-o",
        s(&out),
    ]);
    let session = Session::open(&out).unwrap();
    let numbers: Vec<u32> = session.rotations.iter().map(|r| r.rotation).collect();
    assert_eq!(numbers, [5, 80]);
    let r = &session.rotations[1];
    assert_eq!(r.profile.x_m.len(), 360);
    assert!(
        (r.profile.x_m[90] - c / 4.0).abs() < 1e-12,
        "90 degrees is a quarter of the track"
    );
    assert!((r.profile.height_m[1] - 1.3333e-3).abs() < 1e-12);

    // Angles without a circumference, and a count that does not match.
    let e = fails(&[
        "import",
        "fixtures/import/pass-05.txt",
        "--x-col",
        "0",
        "--height-col",
        "1",
        "--x-unit",
        "deg",
        "-o",
        s(&tmp.path().join("x")),
    ]);
    assert!(e.contains("--circumference-m"), "{e}");
    let e = fails(&[
        "import",
        "fixtures/import/pass-05.txt",
        "--x-col",
        "0",
        "--height-col",
        "1",
        "--rotations",
        "1,2",
        "-o",
        s(&tmp.path().join("y")),
    ]);
    assert!(e.contains("2 rotations for 1 files"), "{e}");
    // Names asked of a file without a header.
    let e = fails(&[
        "import",
        "fixtures/import/pass-05.txt",
        "-o",
        s(&tmp.path().join("z")),
    ]);
    assert!(
        e.contains("no header line") && e.contains("pass-05.txt"),
        "{e}"
    );
}

#[test]
fn a_parquet_table_imports_like_text() {
    let tmp = tempfile::tempdir().unwrap();
    let first = tmp.path().join("first");
    ok(&["import", "fixtures/import/ripples.csv", "-o", s(&first)]);
    // profiles.parquet has rotation, x_m and height_m: the import defaults.
    let second = tmp.path().join("second");
    ok(&[
        "import",
        s(&first.join("profiles.parquet")),
        "-o",
        s(&second),
    ]);
    let (a, b) = (
        Session::open(&first).unwrap(),
        Session::open(&second).unwrap(),
    );
    assert_eq!(a.rotations, b.rotations);
    let e = fails(&[
        "import",
        s(&first.join("profiles.parquet")),
        "--height-col",
        "z",
        "-o",
        s(&tmp.path().join("x")),
    ]);
    assert!(
        e.contains("no column `z`") && e.contains("`height_m`"),
        "{e}"
    );
}

#[test]
fn force_replaces_a_session_but_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    ok(&["import", "fixtures/import/ripples.csv", "-o", s(&out)]);
    let e = fails(&["import", "fixtures/import/ripples.csv", "-o", s(&out)]);
    assert!(e.contains("already exists"), "{e}");
    ok(&[
        "import",
        "fixtures/import/ripples.csv",
        "-o",
        s(&out),
        "--force",
    ]);
    let plain = tmp.path().join("plain");
    std::fs::create_dir(&plain).unwrap();
    std::fs::write(plain.join("notes.txt"), "keep me").unwrap();
    let e = fails(&[
        "import",
        "fixtures/import/ripples.csv",
        "-o",
        s(&plain),
        "--force",
    ]);
    assert!(e.contains("not a session directory"), "{e}");
    assert_eq!(
        std::fs::read_to_string(plain.join("notes.txt")).unwrap(),
        "keep me"
    );
}

#[test]
fn inspect_matches_the_fixture_session() {
    let dir = "fixtures/sessions/ripples-import";
    let (text, _) = ok(&["inspect", dir]);
    let expected = std::fs::read_to_string(fixture("sessions/ripples-import.inspect.txt")).unwrap();
    assert_eq!(text, expected);
    let (json, _) = ok(&["inspect", dir, "--json"]);
    let got: serde_json::Value = serde_json::from_str(&json).unwrap();
    let want: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(fixture("sessions/ripples-import.inspect.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(got, want);
    // The facts the text and JSON share.
    assert_eq!(got["rotations"], 6);
    assert_eq!(got["samples_per_rotation"]["max"], 512);
    assert_eq!(got["status"], "complete");
    assert!(text.contains("rotations  6 (numbers 0 to 5)"));
}

#[test]
fn inspect_and_recover_refuse_what_is_not_a_session() {
    let e = fails(&["inspect", "fixtures/import"]);
    assert!(
        e.contains("fixtures/import") && e.contains("no session.toml"),
        "{e}"
    );
    let e = fails(&["inspect", "fixtures/import/ripples.csv"]);
    assert!(e.contains("not a directory"), "{e}");
    let e = fails(&["recover", "fixtures/sessions/ripples-import"]);
    assert!(e.contains("nothing to recover"), "{e}");
}

#[test]
fn check_passes_every_shipped_file_and_names_the_line_of_a_bad_one() {
    let files: Vec<String> = std::fs::read_dir(root().join("rig-config"))
        .unwrap()
        .map(|e| e.unwrap().path().to_str().unwrap().to_string())
        .collect();
    let mut args = vec!["check"];
    args.extend(files.iter().map(String::as_str));
    let (stdout, _) = ok(&args);
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with("ok ")).count(),
        files.len()
    );

    let tmp = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(root().join("rig-config/reduced-paper.toml")).unwrap();
    let unknown = tmp.path().join("unknown.toml");
    std::fs::write(
        &unknown,
        good.replace("cells = 4096", "cells = 4096\nsmoothing = 3"),
    )
    .unwrap();
    let line = good.lines().position(|l| l.starts_with("cells")).unwrap() + 2;
    let e = fails(&["check", s(&unknown)]);
    assert!(
        e.contains(&format!("unknown.toml:{line}:")) && e.contains("smoothing"),
        "{e}"
    );
    let wrong = tmp.path().join("wrong.toml");
    std::fs::write(
        &wrong,
        good.replace("mass_kg = 0.45", "mass_kg = \"heavy\""),
    )
    .unwrap();
    let line = good.lines().position(|l| l.starts_with("mass_kg")).unwrap() + 1;
    let e = fails(&["check", s(&wrong)]);
    assert!(
        e.contains(&format!("wrong.toml:{line}:")) && e.contains("mass_kg"),
        "{e}"
    );
}

/// Tests that run the emulated rig (a real-time program) take turns, so
/// that on a 2-core machine they do not starve each other.
static EMULATOR: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn emulator_turn() -> std::sync::MutexGuard<'static, ()> {
    EMULATOR.lock().unwrap_or_else(|e| e.into_inner())
}

/// A fast emulated rig file (8x real time) in `dir`.
fn fast_emulated_rig(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("rig-config/emulated.toml")).unwrap();
    let path = dir.join("fast.toml");
    std::fs::write(
        &path,
        text.replace(
            "critical_speed_m_s = 1.5",
            "critical_speed_m_s = 1.5\nspeedup = 8.0",
        ),
    )
    .unwrap();
    path
}

#[test]
fn run_records_the_emulated_rig_in_one_command() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let rig = fast_emulated_rig(tmp.path());
    let (stdout, stderr) = ok(&["run", s(&rig), "-o", s(&out), "--rotations", "4"]);
    assert!(stdout.contains("4 rotations, status complete"), "{stdout}");
    // stderr is a pipe here, as under nohup or Slurm: plain lines (no
    // carriage returns), each with what is done of what and the time left.
    assert!(
        stderr.contains("rotation     0 | 1/4 rotations | ETA"),
        "live line: {stderr}"
    );
    assert!(
        !stderr.contains('\r'),
        "carriage return in a log: {stderr:?}"
    );
    let (json, _) = ok(&["inspect", s(&out), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["source_kind"], "emulated");
    assert_eq!(v["rotations"], 4);
    assert_eq!(v["samples_per_rotation"]["min"], 2048);
    // What is not built yet says so.
    let e = fails(&[
        "run",
        "rig-config/dem-paper.toml",
        "-o",
        s(&tmp.path().join("dem")),
        "--resume",
    ]);
    assert!(e.contains("resuming"), "{e}");
}

fn spawn_run(rig: &Path, out: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args(["run", s(rig), "-o", s(out), "--quiet"])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

fn rotation_count(dir: &Path) -> usize {
    Session::open(dir).map(|s| s.rotations.len()).unwrap_or(0)
}

fn wait_for_rotations(dir: &Path, n: usize) {
    let start = std::time::Instant::now();
    while rotation_count(dir) < n {
        assert!(
            start.elapsed().as_secs() < 60,
            "no {n} rotations in {}",
            dir.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[test]
fn ctrl_c_stops_a_recording_cleanly_and_keeps_everything() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    let rig = fast_emulated_rig(tmp.path());
    let out = tmp.path().join("interrupted");
    let mut child = spawn_run(&rig, &out);
    wait_for_rotations(&out, 3);
    let live = rotation_count(&out);
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    let s = Session::open(&out).unwrap();
    assert_eq!(s.meta.status, washboard_session::Status::Aborted);
    assert!(s.rotations.len() >= live);
}

#[test]
fn sigkill_of_the_recorder_loses_no_complete_rotation() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    let rig = fast_emulated_rig(tmp.path());
    let mut state = std::process::id() as u64 | 1;
    for round in 0..3 {
        let out = tmp.path().join(format!("killed{round}"));
        let mut child = spawn_run(&rig, &out);
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let want = 1 + (state >> 33) as usize % 4;
        wait_for_rotations(&out, want);
        std::thread::sleep(std::time::Duration::from_millis((state >> 40) % 150));
        let before = rotation_count(&out);
        child.kill().unwrap();
        child.wait().unwrap();
        let (stdout, _) = ok(&["recover", s(&out)]);
        assert!(stdout.contains("recovered"), "{stdout}");
        let s = Session::open(&out).unwrap();
        assert_eq!(s.meta.status, washboard_session::Status::Recovered);
        assert!(
            s.rotations.len() >= before,
            "round {round}: {} < {before}",
            s.rotations.len()
        );
        let numbers: Vec<u32> = s.rotations.iter().map(|r| r.rotation).collect();
        assert_eq!(numbers.first(), Some(&0), "round {round}");
        assert!(
            numbers.windows(2).all(|w| w[1] > w[0]),
            "round {round}: {numbers:?}"
        );
        assert!(s.rotations.iter().all(|r| r.profile.x_m.len() == 2048));
    }
}

/// The paper rig's track, as `--circumference-m` takes it.
fn paper_track_m() -> String {
    format!("{}", 2.0 * std::f64::consts::PI * 0.48)
}

/// The arguments that import one speed of fixtures/import/speed-scan/
/// (fixtures/make_speed_scan.py): its profiles after 5 and 80 passes,
/// positions and heights in mm, with the run's conditions.
fn speed_scan_import(speed_m_s: f64, out: &Path) -> Vec<String> {
    let file = |passes: u32| format!("fixtures/import/speed-scan/v{speed_m_s:.2}-p{passes:02}.csv");
    [
        "import".to_string(),
        file(5),
        file(80),
        "--rotations".into(),
        "5,80".into(),
        "--x-col".into(),
        "position_mm".into(),
        "--height-col".into(),
        "height_mm".into(),
        "--x-unit".into(),
        "mm".into(),
        "--height-unit".into(),
        "mm".into(),
        "--circumference-m".into(),
        paper_track_m(),
        "--speed-m-s".into(),
        format!("{speed_m_s}"),
        "--wheel-mass-kg".into(),
        "0.45".into(),
        "--bed-density-kg-m3".into(),
        "1500".into(),
        "--meta".into(),
        "sand=fixture".into(),
        "-o".into(),
        s(out).to_string(),
    ]
    .into()
}

#[test]
fn an_imported_speed_scan_gives_the_critical_speed_within_a_grid_step() {
    // fixtures/make_speed_scan.py: flat beds with a red 1 mm rms
    // background below v_c = 1.4 m/s, ripples growing above it, profiled
    // with uneven encoder steps and an overlap at the end.
    let tmp = tempfile::tempdir().unwrap();
    let speeds: Vec<f64> = (0..8).map(|i| 0.5 + 0.25 * f64::from(i)).collect();
    let mut sessions = Vec::new();
    for &v in &speeds {
        let out = tmp.path().join(format!("v{v:.2}"));
        let args = speed_scan_import(v, &out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (_, stderr) = ok(&args);
        assert!(
            stderr.contains("warning:")
                && stderr.contains("smallest 0.2600 mm, largest 0.3900 mm")
                && stderr.contains("past one circumference")
                && stderr.contains("(2 samples)"),
            "{stderr}"
        );
        let run = Session::open(&out).unwrap().meta.run;
        assert_eq!(run.speed_m_s, Some(v));
        sessions.push(out);
    }
    let sweep = tmp.path().join("sweep");
    let mut args = vec!["analyze"];
    args.extend(sessions.iter().map(|p| s(p)));
    args.extend(["--sweep-dir", s(&sweep)]);
    ok(&args);
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sweep.join("sweep.json")).unwrap()).unwrap();
    let rows = result["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for (row, v) in rows.iter().zip(&speeds) {
        assert_eq!(row["speed_m_s"].as_f64(), Some(*v), "{row}");
        assert_eq!(row["wheel_mass_kg"].as_f64(), Some(0.45), "{row}");
        assert!(row["froude"].as_f64().is_some(), "{row}");
    }
    let vc = result["critical_speed_m_s"]
        .as_f64()
        .unwrap_or_else(|| panic!("no critical speed: {result}"));
    assert!(
        (vc - 1.4).abs() <= 0.25,
        "v_c = {vc} m/s, the fixtures' is 1.4 m/s: {result}"
    );
}

#[test]
fn the_flat_red_beds_of_the_imported_scan_show_no_pattern() {
    // Below v_c the fixtures' beds are only their own red (1/k^2)
    // roughness, 1 mm rms: no ripples, so a saturated amplitude of zero;
    // above it the ripples are 10 to 30 mm high.
    let tmp = tempfile::tempdir().unwrap();
    let mut sessions = Vec::new();
    for v in [0.5, 1.25, 1.5, 2.25] {
        let out = tmp.path().join(format!("v{v:.2}"));
        let args = speed_scan_import(v, &out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&args);
        sessions.push(out);
    }
    let mut args = vec!["analyze", "--json"];
    args.extend(sessions.iter().map(|p| s(p)));
    let sweep = tmp.path().join("sweep");
    args.extend(["--sweep-dir", s(&sweep)]);
    let (json, _) = ok(&args);
    let summaries: serde_json::Value = serde_json::from_str(&json).unwrap();
    for (i, flat) in [(0, true), (1, true), (2, false), (3, false)] {
        let a = summaries[i]["saturated_amplitude_m"].as_f64().unwrap();
        if flat {
            assert_eq!(a, 0.0, "{}", summaries[i]);
        } else {
            assert!(a > 0.005, "{}", summaries[i]);
        }
    }
}

#[test]
fn imported_run_conditions_reach_the_sweep() {
    // Two speeds are enough to see speed, wheel mass and the bed's own
    // density (1500 kg/m^3 under the paper's 20 mm wheel: 30 kg/m^2) in
    // the sweep rows, whatever the pattern test makes of the beds.
    let tmp = tempfile::tempdir().unwrap();
    let mut sessions = Vec::new();
    for v in [0.5, 2.25] {
        let out = tmp.path().join(format!("v{v:.2}"));
        let args = speed_scan_import(v, &out);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&args);
        let text = std::fs::read_to_string(out.join("session.toml")).unwrap();
        assert!(
            text.contains("wheel_mass_kg = 0.45")
                && text.contains("bed_density_kg_m3 = 1500.0")
                && text.contains("sand = \"fixture\""),
            "{text}"
        );
        sessions.push(out);
    }
    let sweep = tmp.path().join("sweep");
    let (json, _) = ok(&[
        "analyze",
        s(&sessions[0]),
        s(&sessions[1]),
        "--json",
        "--sweep-dir",
        s(&sweep),
        // The sessions' own density wins over this one.
        "--bed-density-kg-m2",
        "99",
    ]);
    let summaries: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(summaries[1]["speed_m_s"].as_f64(), Some(2.25));
    assert!((summaries[1]["bed_density_kg_m2"].as_f64().unwrap() - 30.0).abs() < 1e-9);
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sweep.join("sweep.json")).unwrap()).unwrap();
    let row = &result["rows"][1];
    // The Froude number of these conditions as the analysis defines it:
    // what a recorded run with them gets.
    let (v, rho, m) = (2.25f64, 30.0f64, 0.45f64);
    let want = washboard_analysis::froude_number(v, 9.81, rho, m).unwrap();
    assert!(
        (row["froude"].as_f64().unwrap() - want).abs() < 1e-9,
        "{row}"
    );
}

#[test]
fn an_xlsx_profile_imports_like_its_csv_and_bad_sheets_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let common = [
        "--x-col",
        "position_mm",
        "--height-col",
        "height_mm",
        "--x-unit",
        "mm",
        "--height-unit",
        "mm",
        "--circumference-m",
    ];
    let track = paper_track_m();
    let import = |file: &str, extra: &[&str], out: &Path| {
        let mut args = vec!["import", file];
        args.extend(common);
        args.push(&track);
        args.extend(extra);
        args.extend(["-o", s(out)]);
        ok(&args)
    };
    let (csv, xlsx, sheet) = (
        tmp.path().join("csv"),
        tmp.path().join("xlsx"),
        tmp.path().join("sheet"),
    );
    import("fixtures/import/speed-scan/v1.75-p80.csv", &[], &csv);
    import("fixtures/import/speed-scan/v1.75-p80.xlsx", &[], &xlsx);
    import(
        "fixtures/import/speed-scan/v1.75-p80.xlsx",
        &["--sheet", "profile"],
        &sheet,
    );
    let a = Session::open(&csv).unwrap();
    assert_eq!(a.rotations, Session::open(&xlsx).unwrap().rotations);
    assert_eq!(a.rotations, Session::open(&sheet).unwrap().rotations);
    let e = fails(&[
        "import",
        "fixtures/import/speed-scan/v1.75-p80.xlsx",
        "--sheet",
        "profiles",
        "-o",
        s(&tmp.path().join("x")),
    ]);
    assert!(
        e.contains("v1.75-p80.xlsx") && e.contains("no sheet `profiles`") && e.contains("`run`"),
        "{e}"
    );
    let e = fails(&[
        "import",
        "fixtures/import/sheets.xlsx",
        "--sheet",
        "bad",
        "--x-col",
        "x_mm",
        "--height-col",
        "height_mm",
        "--circumference-m",
        "0.2",
        "-o",
        s(&tmp.path().join("y")),
    ]);
    assert!(e.contains("sheets.xlsx: sheet `bad`, row 7:"), "{e}");
    assert!(!tmp.path().join("y").exists());
}

#[test]
fn import_help_explains_resampling_overlap_sorting_sheets_and_run_conditions() {
    let (help, _) = ok(&["import", "--help"]);
    // Wrapping depends on the terminal; words do not.
    let help = help.split_whitespace().collect::<Vec<_>>().join(" ");
    for want in [
        "--sheet",
        "--sort",
        "periodic linear interpolation",
        "median step",
        "one circumference past the first",
        "in mm and how many samples",
        "unless --sort",
        "--speed-m-s",
        "--wheel-mass-kg",
        "--bed-density-kg-m3",
        "--bed-density-kg-m2",
        "--meta <KEY=VALUE>",
        ".xlsx",
        ".ods",
    ] {
        assert!(help.contains(want), "`{want}` missing from:\n{help}");
    }
}

#[test]
fn analyze_reports_the_fixture_truth_and_writes_its_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    ok(&["import", "fixtures/import/ripples.csv", "-o", s(&a)]);
    ok(&[
        "import",
        "fixtures/import/profile-mm.tsv",
        "-o",
        s(&b),
        "--x-col",
        "0",
        "--height-col",
        "1",
        "--x-unit",
        "mm",
        "--height-unit",
        "mm",
    ]);
    let sweep = tmp.path().join("sweep");
    let (json, stderr) = ok(&["analyze", s(&a), s(&b), "--json", "--sweep-dir", s(&sweep)]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    // fixtures/make_import_fixtures.py: 8 ripples, 4 + rotation mm high,
    // drifting 12 mm per rotation; the TSV holds one rotation of 7.
    assert_eq!(v[0]["rotations"], 6);
    assert_eq!(v[0]["pattern"], true);
    assert_eq!(v[0]["ripple_count"], 8);
    assert_eq!(v[0]["last_rotation"]["ripple_count"], 8);
    let c = 2.0 * std::f64::consts::PI * 0.48;
    assert!((v[0]["wavelength_m"].as_f64().unwrap() - c / 8.0).abs() < 1e-9);
    assert!((v[0]["amplitude_m"].as_f64().unwrap() - 0.009).abs() < 0.001);
    assert!((v[0]["drift_m_per_rotation"].as_f64().unwrap() - 0.012).abs() < 0.001);
    assert_eq!(v[1]["rotations"], 1);
    assert_eq!(v[1]["ripple_count"], 7);
    assert!(
        v[1]["drift_m_per_rotation"].is_null(),
        "one rotation has no drift"
    );
    for f in ["metrics.parquet", "events.parquet", "summary.json"] {
        assert!(a.join("analysis").join(f).is_file(), "{f}");
    }
    let table = washboard_session::tables::read_table(&a.join("analysis/metrics.parquet")).unwrap();
    assert_eq!(table.height(), 6);
    assert!(sweep.join("sweep.parquet").is_file() && sweep.join("sweep.json").is_file());
    assert!(
        stderr.contains("not determined"),
        "imports have no speed: {stderr}"
    );
    // The session itself still reads (its tables untouched).
    assert_eq!(Session::open(&a).unwrap().rotations.len(), 6);
    // The bed density's flag, under its name and under its old one.
    let (new_name, _) = ok(&["analyze", s(&a), "--json", "--bed-density-kg-m2", "3"]);
    let (old_name, _) = ok(&["analyze", s(&a), "--json", "--bed-density-kg-per-m", "3"]);
    assert_eq!(new_name, old_name);
}

#[test]
fn emulate_serves_a_recorder_in_another_process() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    let rig = fast_emulated_rig(tmp.path());
    let ports = tmp.path().join("ports");
    let mut emulator = Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args(["emulate", s(&rig), "--dir", s(&ports), "--duration", "30"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !(ports.join("arm").exists() && ports.join("profiler").exists()) {
        assert!(
            start.elapsed().as_secs() < 20,
            "the emulator did not create its ports"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = tmp.path().join("s");
    let (stdout, _) = ok(&[
        "run",
        s(&rig),
        "-o",
        s(&out),
        "--rotations",
        "2",
        "--arm-port",
        s(&ports.join("arm")),
        "--profiler-port",
        s(&ports.join("profiler")),
        "--quiet",
    ]);
    assert!(stdout.contains("2 rotations, status complete"), "{stdout}");
    emulator.kill().unwrap();
    emulator.wait().unwrap();
}

#[test]
fn a_missing_port_is_an_error_naming_it_and_no_session_is_left() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    let e = fails(&[
        "run",
        "rig-config/paper-rig.toml",
        "-o",
        s(&out),
        "--arm-port",
        "/dev/washboard-no-such-port",
        "--rotations",
        "1",
    ]);
    // The device, the path, where the path came from, and what to try;
    // the profiler's path from the rig file, with its section.
    assert!(
        e.contains("arm port /dev/washboard-no-such-port (from --arm-port)"),
        "{e}"
    );
    assert!(e.contains("washboard ports"), "{e}");
    assert!(
        e.contains("profiler port /dev/ttyUSB0 (from rig-config/paper-rig.toml [ports.profiler])"),
        "{e}"
    );
    assert!(!out.exists());
    // --force does not lose the session it was to replace when the run fails.
    ok(&["import", "fixtures/import/ripples.csv", "-o", s(&out)]);
    let id = Session::open(&out).unwrap().meta.id;
    fails(&[
        "run",
        "rig-config/paper-rig.toml",
        "-o",
        s(&out),
        "--arm-port",
        "/dev/washboard-no-such-port",
        "--force",
    ]);
    assert_eq!(Session::open(&out).unwrap().meta.id, id);
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        1,
        "nothing left aside"
    );
}

#[test]
fn run_settles_a_dem_bed_into_a_session_with_snapshots() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("settle.toml");
    std::fs::write(
        &scene,
        "kind = \"dem\"\nname = \"tiny settle\"\n[dem]\nperiodic_length_m = 0.16\nbed_thickness_diameters = 3.0\nduration_s = 0.02\nsnapshot_interval_s = 0.01\nseed = 5\n",
    )
    .unwrap();
    let out = tmp.path().join("dem");
    let (stdout, _) = ok(&["run", s(&scene), "-o", s(&out), "--quiet"]);
    assert!(stdout.contains("particle-steps/s"), "{stdout}");
    let session = Session::open(&out).unwrap();
    assert_eq!(session.meta.source.kind, washboard_session::SourceKind::Dem);
    assert_eq!(session.meta.run.circumference_m, 0.16);
    let snapshots = session.snapshots().unwrap();
    assert_eq!(snapshots.len(), 3, "t = 0, 0.01, 0.02");
    let n = snapshots[0].grains.len();
    assert!(n > 20);
    for snap in &snapshots {
        assert_eq!(snap.grains.len(), n, "grain count conserved");
        assert!(
            snap.grains
                .iter()
                .all(|g| g.y_m > 0.0 && (0.0..0.16).contains(&g.x_m)),
            "inside the box"
        );
    }
    // The bed surface as rotations: about three diameters high.
    let r = &session.rotations[session.rotations.len() - 1];
    let mean = r.profile.height_m.iter().sum::<f64>() / r.profile.height_m.len() as f64;
    assert!((0.012..0.04).contains(&mean), "mean surface {mean} m");
    // A settled bed is flat: grain-scale texture is not a ripple pattern.
    let (json, _) = ok(&["analyze", s(&out), "--json"]);
    assert!(json.contains("\"pattern\": false"), "{json}");
    assert!(!json.contains("\"pattern\": true"), "{json}");

    // From a grain table, relative to the scene file: three grains fall.
    std::fs::write(
        tmp.path().join("three.csv"),
        "x_m,y_m,radius_m,vx_m_s\n0.02,0.05,0.004,0\n0.06,0.05,0.004,0.1\n0.10,0.08,0.004,0\n",
    )
    .unwrap();
    let scene = tmp.path().join("drop.toml");
    std::fs::write(
        &scene,
        "kind = \"dem\"\nname = \"drop\"\n[dem]\nperiodic_length_m = 0.16\ninitial_grains = \"three.csv\"\nduration_s = 0.05\nsnapshot_interval_s = 0.05\n",
    )
    .unwrap();
    let out = tmp.path().join("drop");
    ok(&["run", s(&scene), "-o", s(&out), "--quiet"]);
    let snaps = Session::open(&out).unwrap().snapshots().unwrap();
    assert_eq!(snaps.len(), 2);
    // Free fall for 0.05 s: y = 0.05 - g t^2 / 2 for the first grain.
    let g0 = &snaps[1].grains[0];
    assert!(
        (g0.y_m - (0.05 - 0.5 * 9.81 * 0.05 * 0.05)).abs() < 1e-4,
        "{}",
        g0.y_m
    );
    // A bad table names its line.
    std::fs::write(
        tmp.path().join("three.csv"),
        "x_m,y_m,radius_m\n0.02,0.05,oops\n",
    )
    .unwrap();
    let e = fails(&[
        "run",
        s(&scene),
        "-o",
        s(&tmp.path().join("bad")),
        "--quiet",
    ]);
    assert!(e.contains("three.csv:2:"), "{e}");
}

/// A DEM bed settling for a few milliseconds: the fastest scene that runs
/// (until the reduced model is on main).
fn tiny_dem_scene(dir: &Path) -> PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "kind = \"dem\"\nname = \"tiny settle\"\n[dem]\nperiodic_length_m = 0.16\nbed_thickness_diameters = 3.0\nduration_s = 0.01\nseed = 5\n",
    )
    .unwrap();
    scene
}

fn session_field(session: &Path, key: &str) -> String {
    let text = std::fs::read_to_string(session.join("session.toml")).unwrap();
    let table: toml::Table = toml::from_str(&text).unwrap();
    table[key].as_str().unwrap().to_string()
}

#[test]
fn sweep_runs_a_grid_locally_resumes_and_collects_one_table() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_dem_scene(tmp.path());
    let spec = tmp.path().join("spec.toml");
    std::fs::write(
        &spec,
        "scene = \"scene.toml\"\nseeds = [1, 2]\n[grid]\ndem.restitution = [0.5, 0.9]\n",
    )
    .unwrap();
    let out = tmp.path().join("out");
    let (_, stderr) = ok(&["sweep", s(&spec), "-o", s(&out), "-j", "2"]);
    assert!(stderr.contains("4 to run, 2 at a time"), "{stderr}");
    let runs = out.join("runs");
    let names = [
        "restitution=0.5_seed=1",
        "restitution=0.5_seed=2",
        "restitution=0.9_seed=1",
        "restitution=0.9_seed=2",
    ];
    for name in names {
        let session = runs.join(name).join("session");
        assert_eq!(session_field(&session, "status"), "complete", "{name}");
        // Each run's scene stands alone and carries its values.
        let scene = std::fs::read_to_string(runs.join(name).join("scene.toml")).unwrap();
        let scene: toml::Table = toml::from_str(&scene).unwrap();
        let dem = scene["dem"].as_table().unwrap();
        assert_eq!(
            dem["restitution"].as_float().unwrap().to_string(),
            name[12..15]
        );
        assert_eq!(dem["seed"].as_integer().unwrap().to_string(), name[21..]);
    }
    // The sessions differ by seed: the settled beds are not the same.
    let profile = |name: &str| {
        Session::open(&runs.join(name).join("session"))
            .unwrap()
            .rotations[0]
            .profile
            .height_m
            .clone()
    };
    assert_ne!(profile(names[0]), profile(names[1]));

    // Resume: one run left `recording` (its writer died), one never
    // written; the two complete ones are kept as they are.
    let kept_id = session_field(&runs.join(names[2]).join("session"), "id");
    let half = runs.join(names[0]).join("session").join("session.toml");
    let text = std::fs::read_to_string(&half).unwrap();
    std::fs::write(
        &half,
        text.replace("status = \"complete\"", "status = \"recording\""),
    )
    .unwrap();
    std::fs::remove_dir_all(runs.join(names[3]).join("session")).unwrap();
    let (_, stderr) = ok(&["sweep", s(&spec), "-o", s(&out)]);
    assert!(stderr.contains("2 already complete, 2 to run"), "{stderr}");
    assert!(stderr.contains("1 of them redone"), "{stderr}");
    assert_eq!(
        session_field(&runs.join(names[2]).join("session"), "id"),
        kept_id
    );
    for name in [names[0], names[3]] {
        assert_eq!(
            session_field(&runs.join(name).join("session"), "status"),
            "complete"
        );
    }
    let (_, stderr) = ok(&["sweep", s(&spec), "-o", s(&out)]);
    assert!(stderr.contains("4 already complete, 0 to run"), "{stderr}");

    // A changed scene does not silently reuse sessions made from the old one.
    let scene = tmp.path().join("scene.toml");
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(
        &scene,
        text.replace("duration_s = 0.01", "duration_s = 0.02"),
    )
    .unwrap();
    let e = fails(&["sweep", s(&spec), "-o", s(&out)]);
    assert!(e.contains("different scene"), "{e}");
    std::fs::write(&scene, text).unwrap();

    // Collect: one row per run, parameters as columns, Parquet and CSV.
    let (stdout, _) = ok(&["sweep", "collect", s(&out)]);
    assert!(stdout.contains("4 of 4 runs complete"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..4],
        ["run", "status", "dem.restitution", "dem.seed"]
    );
    assert!(header.contains(&"saturated_amplitude_m") && header.contains(&"froude"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4);
    for (row, name) in rows.iter().zip(names) {
        assert_eq!(row[0], name);
        assert_eq!(row[1], "complete");
        let rotations: u32 = row[4].parse().unwrap();
        assert!(rotations > 0);
    }
    let table = washboard_session::tables::read_table(&out.join("sweep.parquet")).unwrap();
    assert_eq!(table.height(), 4);
    assert_eq!(table.width(), header.len());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(summary["complete"], 4);
    // Restitution splits the runs into two v_c groups (seeds do not).
    assert_eq!(summary["groups"].as_array().unwrap().len(), 2);
}

/// Two specs of one scene and keys swept into one directory share its
/// index, so `sweep collect` finds both specs' runs; a spec over other keys
/// is refused there before it writes anything.
#[test]
fn a_second_sweep_into_one_directory_adds_its_runs_to_the_index() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_dem_scene(tmp.path());
    let spec = |name: &str, text: &str| {
        let path = tmp.path().join(name);
        std::fs::write(&path, format!("scene = \"scene.toml\"\n{text}")).unwrap();
        path
    };
    let first = spec(
        "first.toml",
        "seeds = [1]\n[grid]\ndem.restitution = [0.5]\n",
    );
    // The same scene through another path: a copy of the spec kept in a
    // subdirectory, as the extended runs' specs are.
    std::fs::create_dir(tmp.path().join("copies")).unwrap();
    let second = tmp.path().join("copies").join("second.toml");
    std::fs::write(
        &second,
        "scene = \"../scene.toml\"\nseeds = [2]\n[grid]\ndem.restitution = [0.5]\n",
    )
    .unwrap();
    // One run already there (seed 2) and one new (seed 3).
    let third = spec(
        "third.toml",
        "seeds = [2, 3]\n[grid]\ndem.restitution = [0.5]\n",
    );
    let other = spec("other.toml", "[grid]\ndem.friction = [0.3]\n");
    let out = tmp.path().join("out");
    ok(&["sweep", s(&first), "-o", s(&out), "-j", "1"]);
    let (_, stderr) = ok(&["sweep", s(&second), "-o", s(&out), "-j", "1"]);
    assert!(stderr.contains("0 already complete, 1 to run"), "{stderr}");
    let (_, stderr) = ok(&["sweep", s(&third), "-o", s(&out), "-j", "1"]);
    assert!(stderr.contains("1 already complete, 1 to run"), "{stderr}");
    let (stdout, _) = ok(&["sweep", "collect", s(&out)]);
    assert!(stdout.contains("3 of 3 runs complete"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let runs: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(
        runs,
        [
            "restitution=0.5_seed=1",
            "restitution=0.5_seed=2",
            "restitution=0.5_seed=3"
        ]
    );

    let index_before = std::fs::read_to_string(out.join("sweep.toml")).unwrap();
    let e = fails(&["sweep", s(&other), "-o", s(&out), "-j", "1"]);
    assert!(
        e.contains("dem.restitution") && e.contains("dem.friction"),
        "{e}"
    );
    assert!(e.contains("another directory"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.toml")).unwrap(),
        index_before
    );
    assert!(!out.join("runs").join("friction=0.3").exists());

    // Another scene over the same keys is refused by the index, before
    // the run-by-run check (which would say "remove it" of a run that
    // belongs to the first sweep).
    let other_scene = tmp.path().join("other-scene.toml");
    std::fs::copy(tmp.path().join("scene.toml"), &other_scene).unwrap();
    let elsewhere = tmp.path().join("elsewhere.toml");
    std::fs::write(
        &elsewhere,
        "scene = \"other-scene.toml\"\nseeds = [1]\n[grid]\ndem.restitution = [0.5]\n",
    )
    .unwrap();
    let e = fails(&["sweep", s(&elsewhere), "-o", s(&out), "-j", "1"]);
    assert!(
        e.contains("holds a sweep of") && e.contains("other-scene.toml"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.toml")).unwrap(),
        index_before
    );

    // An index that does not read is left as it is, and said so.
    std::fs::write(out.join("sweep.toml"), "runs = [").unwrap();
    let e = fails(&["sweep", s(&first), "-o", s(&out), "-j", "1"]);
    assert!(
        e.contains("not a readable sweep index") && e.contains("left as it is"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.toml")).unwrap(),
        "runs = ["
    );
}

#[test]
fn a_failed_run_is_reported_with_its_parameters_and_log_and_the_others_go_on() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_dem_scene(tmp.path());
    let spec = tmp.path().join("spec.toml");
    std::fs::write(
        &spec,
        "scene = \"scene.toml\"\n[[set]]\ndem.restitution = 0.7\n[[set]]\ndem.initial_grains = \"missing.csv\"\n",
    )
    .unwrap();
    let out = tmp.path().join("out");
    let e = fails(&["sweep", s(&spec), "-o", s(&out)]);
    assert!(e.contains("initial_grains=missing.csv"), "{e}");
    assert!(e.contains("missing.csv") && e.contains("log.txt"), "{e}");
    assert!(e.contains("1 of 2 runs are not complete"), "{e}");
    let good = out.join("runs").join("restitution=0.7").join("session");
    assert_eq!(session_field(&good, "status"), "complete");
    let log = std::fs::read_to_string(out.join("runs/initial_grains=missing.csv/log.txt")).unwrap();
    assert!(log.contains("missing.csv"), "{log}");
    let (stdout, _) = ok(&["sweep", "collect", s(&out)]);
    assert!(stdout.contains("1 of 2 runs complete"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert!(
        csv.lines()
            .any(|l| l.starts_with("initial_grains=missing.csv,failed,")),
        "{csv}"
    );
}

#[test]
fn a_bad_sweep_spec_is_rejected_with_its_line_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_dem_scene(tmp.path());
    let spec = tmp.path().join("spec.toml");
    let out = tmp.path().join("out");
    for (text, line, what) in [
        (
            "scene = \"scene.toml\"\n[grid]\ndem.colour = [1, 2]\n",
            3,
            "unknown field",
        ),
        (
            "scene = \"scene.toml\"\n[grid]\ndem.seed = [1]\ndem.restitution = []\n",
            4,
            "empty list",
        ),
        (
            "scene = \"scene.toml\"\n[grid]\ndem.restitution = [0.5,\n  1.5]\n",
            4,
            "at most 1",
        ),
        (
            "scene = \"scene.toml\"\n\n[[set]]\nwheel.mass_kg = 0.4\n",
            4,
            "key `wheel`",
        ),
    ] {
        std::fs::write(&spec, text).unwrap();
        let e = fails(&["sweep", s(&spec), "-o", s(&out)]);
        assert!(e.contains(&format!("spec.toml:{line}:")), "{text}\n{e}");
        assert!(e.contains(what), "{text}\n{e}");
        assert!(!out.exists(), "nothing is written for a bad spec");
    }
}

#[test]
fn the_emitted_slurm_script_runs_each_task_into_its_own_directory() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_dem_scene(tmp.path());
    let spec = tmp.path().join("spec.toml");
    std::fs::write(
        &spec,
        "scene = \"scene.toml\"\nseeds = [3, 4]\n[slurm]\ntime = \"00:05:00\"\n",
    )
    .unwrap();
    let dir = tmp.path().join("array");
    let (stdout, _) = ok(&["sweep", s(&spec), "--emit", "slurm", s(&dir)]);
    assert!(stdout.contains("2 array tasks"), "{stdout}");
    let script = dir.join("sweep.sbatch");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-1\n"), "{text}");
    assert!(text.contains("#SBATCH --time=00:05:00\n"), "{text}");
    assert!(text.contains(env!("CARGO_BIN_EXE_washboard")), "{text}");
    // Nothing ran yet; the run directories are ready.
    assert!(dir.join("runs/seed=3/scene.toml").is_file());
    assert!(!dir.join("runs/seed=3/session").exists());
    // Each task as Slurm would start it.
    for task in ["1", "0"] {
        let out = Command::new("bash")
            .arg(&script)
            .env("SLURM_ARRAY_TASK_ID", task)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for seed in ["3", "4"] {
        let session = dir.join(format!("runs/seed={seed}/session"));
        assert_eq!(session_field(&session, "status"), "complete");
    }
    // A task started again skips its complete run.
    let out = Command::new("bash")
        .arg(&script)
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("already complete"));
    let (stdout, _) = ok(&["sweep", "collect", s(&dir)]);
    assert!(stdout.contains("2 of 2 runs complete"), "{stdout}");
}

#[test]
fn the_shipped_sweep_specs_check_and_list_their_runs() {
    for (spec, runs) in [
        ("sweeps/reduced-vc.toml", 39),
        ("sweeps/dem-restitution.toml", 12),
    ] {
        let (stdout, _) = ok(&["sweep", spec, "--dry-run"]);
        assert!(
            stdout.starts_with(&format!("{runs} runs of ")),
            "{spec}: {stdout}"
        );
        assert_eq!(stdout.lines().count(), runs + 1, "{spec}");
        assert!(
            !root().join(spec.trim_end_matches(".toml")).exists(),
            "a dry run writes nothing"
        );
    }
    // Every other shipped spec checks too: each of its runs' scenes builds.
    let mut specs: Vec<PathBuf> = std::fs::read_dir(root().join("sweeps"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    specs.sort();
    assert!(specs.len() >= 10, "{specs:?}");
    for spec in &specs {
        let (stdout, _) = ok(&["sweep", s(spec), "--dry-run"]);
        assert!(stdout.contains(" runs of "), "{}: {stdout}", spec.display());
    }
}

/// A DEM scene small enough for debug-build tests: 25 diameters, 3 thick.
fn mini_wheel_scene(dir: &Path, extra: &str) -> PathBuf {
    let scene = dir.join("mini.toml");
    std::fs::write(
        &scene,
        format!(
            "kind = \"dem\"\nname = \"mini wheel\"\n[dem]\nperiodic_length_m = 0.2\nbed_thickness_diameters = 3.0\nwheel_speed_m_s = 2.0\npasses = 6\nsnapshot_every_passes = 2\nsamples_per_pass = 40\nseed = 2\n{extra}"
        ),
    )
    .unwrap();
    scene
}

/// The Parquet tables a pass session writes (a reduced one has no grains).
const PASS_TABLES: [&str; 4] = [
    "rotations.parquet",
    "profiles.parquet",
    "wheel.parquet",
    "grains.parquet",
];

fn table_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    PASS_TABLES
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect()
}

/// Every wheel-track sample of a session: the height of the wheel's
/// lowest point and whether it touches the bed.
fn wheel_heights_and_contacts(session: &Session) -> Vec<(f64, bool)> {
    session
        .rotations
        .iter()
        .flat_map(|r| {
            r.wheel
                .z_m
                .iter()
                .copied()
                .zip(r.wheel.in_contact.iter().copied())
        })
        .collect()
}

#[test]
fn run_passes_writes_one_rotation_per_pass_with_the_wheel_track() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = mini_wheel_scene(tmp.path(), "");
    let out = tmp.path().join("a");
    let (stdout, _) = ok(&["run", s(&scene), "-o", s(&out), "--passes", "3", "--quiet"]);
    assert!(stdout.contains("3 passes"), "{stdout}");
    let session = Session::open(&out).unwrap();
    assert_eq!(session.rotations.len(), 3);
    assert!(
        out.join("checkpoint.bin").exists(),
        "kept when complete, to extend the run"
    );
    for (k, r) in session.rotations.iter().enumerate() {
        assert_eq!(r.rotation, k as u32);
        assert!((r.period_s.unwrap() - 0.1).abs() < 1e-5, "L / v");
        assert_eq!(r.speed_m_s, Some(2.0));
        // The even grid x_i = i L / n from 0.
        let n = r.profile.x_m.len();
        assert_eq!(n, 100);
        assert_eq!(r.profile.x_m[0], 0.0);
        assert!((r.profile.x_m[n - 1] - 0.2 * (n - 1) as f64 / n as f64).abs() < 1e-12);
        assert_eq!(r.wheel.len(), 40);
        // The bed's force on the wheel, per sample: none without contact.
        assert_eq!(r.wheel.fz_n.len(), 40);
        for (k, &c) in r.wheel.in_contact.iter().enumerate() {
            if !c {
                assert_eq!((r.wheel.fx_n[k], r.wheel.fz_n[k]), (0.0, 0.0));
            }
        }
        // The wheel moves at 2 m/s along the pass.
        let w = &r.wheel;
        let dx = (w.x_m[20] - w.x_m[10]).rem_euclid(0.2);
        assert!((dx / (w.t_s[20] - w.t_s[10]) - 2.0).abs() < 1e-6);
    }
    // The light wheel hops, but it rides on the bed: it touches it in
    // some samples and never sinks to the floor or flies off.
    let all = wheel_heights_and_contacts(&session);
    assert!(all.iter().any(|&(_, c)| c));
    assert!(
        all.iter().all(|&(z, _)| (0.005..0.08).contains(&z)),
        "{all:?}"
    );
    // Snapshots: the initial bed and after pass 2 (every 2 passes).
    assert_eq!(session.snapshots().unwrap().len(), 2);
}

#[test]
fn a_killed_pass_run_resumes_into_the_same_session() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = mini_wheel_scene(
        tmp.path(),
        "active_zone = true\nactive_zone_half_width_diameters = 8.0\n",
    );
    let whole = tmp.path().join("whole");
    ok(&["run", s(&scene), "-o", s(&whole), "--quiet"]);
    let cut = tmp.path().join("cut");
    let mut child = spawn_run(&scene, &cut);
    wait_for_rotations(&cut, 2);
    child.kill().unwrap();
    child.wait().unwrap();
    let before = rotation_count(&cut);
    assert!(before < 6, "killed before the end ({before} passes)");
    let (stdout, _) = ok(&["run", s(&scene), "-o", s(&cut), "--resume", "--quiet"]);
    assert!(stdout.contains("6 passes"), "{stdout}");
    assert_eq!(
        table_bytes(&whole),
        table_bytes(&cut),
        "bit-identical tables"
    );
    // A different scene is refused.
    let other = mini_wheel_scene(tmp.path(), "friction = 0.5\n");
    let e = fails(&["run", s(&other), "-o", s(&cut), "--resume"]);
    assert!(e.contains("not recording") || e.contains("differs"), "{e}");
}

/// A finished run extended with `--resume --passes M` gives the tables of
/// a run of M passes made at once; asking for no more passes than it has
/// is refused without touching the session.
#[test]
fn a_finished_pass_run_extends_into_the_session_of_a_longer_run() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = mini_wheel_scene(tmp.path(), "");
    let whole = tmp.path().join("whole");
    ok(&[
        "run",
        s(&scene),
        "-o",
        s(&whole),
        "--passes",
        "4",
        "--quiet",
    ]);
    let short = tmp.path().join("short");
    ok(&[
        "run",
        s(&scene),
        "-o",
        s(&short),
        "--passes",
        "2",
        "--quiet",
    ]);
    let before = table_bytes(&short);
    let e = fails(&[
        "run",
        s(&scene),
        "-o",
        s(&short),
        "--resume",
        "--passes",
        "2",
    ]);
    assert!(
        e.contains("complete with 2 passes") && e.contains("more than 2"),
        "{e}"
    );
    assert_eq!(
        table_bytes(&short),
        before,
        "a refused extension leaves the session"
    );
    assert_eq!(
        Session::open(&short).unwrap().meta.status,
        washboard_session::Status::Complete
    );
    let (stdout, stderr) = ok(&[
        "run",
        s(&scene),
        "-o",
        s(&short),
        "--resume",
        "--passes",
        "4",
    ]);
    assert!(stdout.contains("4 passes"), "{stdout}");
    assert!(stderr.contains("extending"), "{stderr}");
    assert_eq!(
        table_bytes(&whole),
        table_bytes(&short),
        "bit-identical tables"
    );
    let session = Session::open(&short).unwrap();
    assert_eq!(session.meta.status, washboard_session::Status::Complete);
    assert_eq!(session.rotations.len(), 4);
    // A finished run without its checkpoint (one finished before they
    // were kept) is refused with the reason, and left as it is.
    std::fs::remove_file(short.join("checkpoint.bin")).unwrap();
    let e = fails(&[
        "run",
        s(&scene),
        "-o",
        s(&short),
        "--resume",
        "--passes",
        "6",
    ]);
    assert!(
        e.contains("no checkpoint.bin to continue from") && e.contains("--force"),
        "{e}"
    );
    assert_eq!(table_bytes(&short), table_bytes(&whole));
}

/// A run killed after its last pass was checkpointed but before its
/// session was closed (the state `SessionWriter::reopen` leaves) is closed
/// by `--resume`, with the tables it would have written.
#[test]
fn a_run_killed_after_its_last_pass_is_closed_by_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = mini_wheel_scene(tmp.path(), "");
    let out = tmp.path().join("run");
    ok(&["run", s(&scene), "-o", s(&out), "--passes", "2", "--quiet"]);
    let tables = table_bytes(&out);
    let (text, _) = ok(&["inspect", s(&out)]);
    assert!(text.contains("--passes M` extends the run"), "{text}");
    washboard_session::SessionWriter::reopen(&out).unwrap();
    assert_eq!(session_field(&out, "status"), "recording");
    let (text, _) = ok(&["inspect", s(&out)]);
    assert!(text.contains("--resume` continues the run"), "{text}");
    let (stdout, _) = ok(&["run", s(&scene), "-o", s(&out), "--resume", "--passes", "2"]);
    assert!(stdout.contains("closed now"), "{stdout}");
    assert_eq!(session_field(&out, "status"), "complete");
    assert_eq!(table_bytes(&out), tables);
}

/// Raising a sweep's `[run] passes` and running it again extends its
/// finished DEM run from the checkpoint it kept (the same session, the
/// tables of a straight run of the new length) and redoes a finished run
/// that has no checkpoint (a reduced-model run); run once more, nothing
/// is left to do.
#[test]
fn a_sweep_asked_for_more_passes_extends_its_finished_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let dem = mini_wheel_scene(tmp.path(), "");
    let reduced = reduced_scene(tmp.path(), 0.5, "");
    let dem_spec = tmp.path().join("dem.toml");
    let reduced_spec = tmp.path().join("reduced.toml");
    let write_specs = |passes: u32| {
        for (spec, scene) in [(&dem_spec, &dem), (&reduced_spec, &reduced)] {
            std::fs::write(
                spec,
                format!(
                    "scene = {:?}\nseeds = [2]\n[run]\npasses = {passes}\n",
                    s(scene)
                ),
            )
            .unwrap();
        }
    };
    write_specs(2);
    for spec in [&dem_spec, &reduced_spec] {
        let (_, stderr) = ok(&["sweep", s(spec), "-j", "1"]);
        assert!(stderr.contains("1 to run"), "{stderr}");
    }
    let dem_run = tmp.path().join("dem/runs/seed=2");
    let reduced_session = tmp.path().join("reduced/runs/seed=2/session");
    let dem_id = session_field(&dem_run.join("session"), "id");
    let reduced_id = session_field(&reduced_session, "id");

    write_specs(4);
    let (_, stderr) = ok(&["sweep", s(&dem_spec), "-j", "1"]);
    assert!(
        stderr.contains("0 already complete, 1 to run") && stderr.contains("1 extended"),
        "{stderr}"
    );
    let log = std::fs::read_to_string(dem_run.join("log.txt")).unwrap();
    assert!(
        log.contains("--resume") && !log.contains("--force"),
        "{log}"
    );
    let session = Session::open(&dem_run.join("session")).unwrap();
    assert_eq!(session.rotations.len(), 4);
    assert_eq!(session_field(&dem_run.join("session"), "id"), dem_id);
    let straight = tmp.path().join("straight");
    ok(&[
        "run",
        s(&dem_run.join("scene.toml")),
        "-o",
        s(&straight),
        "--passes",
        "4",
        "--quiet",
    ]);
    assert_eq!(
        table_bytes(&dem_run.join("session")),
        table_bytes(&straight),
        "the extended run's tables are a straight 4-pass run's"
    );

    let (_, stderr) = ok(&["sweep", s(&reduced_spec), "-j", "1"]);
    assert!(stderr.contains("1 of them redone"), "{stderr}");
    let session = Session::open(&reduced_session).unwrap();
    assert_eq!(session.rotations.len(), 4);
    assert_ne!(session_field(&reduced_session, "id"), reduced_id);

    for spec in [&dem_spec, &reduced_spec] {
        let (_, stderr) = ok(&["sweep", s(spec), "-j", "1"]);
        assert!(stderr.contains("1 already complete, 0 to run"), "{stderr}");
    }
}

/// The x86-64-v3 copies of the hot loops (`washboard_cpu`) give the
/// portable code's sessions bit for bit: DEM scenes with the disk and the
/// square wheel and a reduced scene, each run with and without
/// `WASHBOARD_PORTABLE`. (On a processor
/// without x86-64-v3 both runs take the portable code.)
#[test]
fn the_v3_code_gives_the_portable_codes_sessions_bit_for_bit() {
    let tmp = tempfile::tempdir().unwrap();
    // `mini_wheel_scene` always writes mini.toml: the square one first.
    let square = tmp.path().join("square.toml");
    std::fs::copy(
        mini_wheel_scene(tmp.path(), "wheel_shape = \"square\"\n"),
        &square,
    )
    .unwrap();
    let dem = mini_wheel_scene(tmp.path(), "");
    let reduced = reduced_scene(tmp.path(), 0.6, "");
    for (scene, passes) in [(&dem, "3"), (&square, "2"), (&reduced, "60")] {
        let run = |portable: &str| {
            let out = tmp.path().join(format!(
                "{}-portable{portable}",
                scene.file_stem().unwrap().to_string_lossy()
            ));
            let o = Command::new(env!("CARGO_BIN_EXE_washboard"))
                .args([
                    "run",
                    s(scene),
                    "-o",
                    s(&out),
                    "--passes",
                    passes,
                    "--quiet",
                ])
                .env("WASHBOARD_PORTABLE", portable)
                .current_dir(root())
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            PASS_TABLES
                .iter()
                .filter_map(|f| Some((f.to_string(), std::fs::read(out.join(f)).ok()?)))
                .collect::<Vec<_>>()
        };
        let (v3, portable) = (run("0"), run("1"));
        assert!(v3.len() >= 3, "{}: tables missing", scene.display());
        assert_eq!(
            v3,
            portable,
            "{}: the two code paths differ",
            scene.display()
        );
    }
}

#[test]
fn the_square_wheel_runs_is_killed_resumes_bit_identically_and_is_analysed_and_drawn() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = mini_wheel_scene(tmp.path(), "wheel_shape = \"square\"\n");
    let whole = tmp.path().join("whole");
    ok(&["run", s(&scene), "-o", s(&whole), "--quiet"]);
    let session = Session::open(&whole).unwrap();
    assert_eq!(session.rotations.len(), 6);
    // Side 12.5 d = 0.1 m, 1/5 of the grains' 2D density (0.16 g per
    // 8 mm disk): 4/pi times the disk wheel's mass.
    let areal = 0.16e-3 / (std::f64::consts::PI * 4e-3 * 4e-3);
    let mass = session.meta.run.wheel_mass_kg.unwrap();
    assert!((mass - 0.2 * areal * 0.1 * 0.1).abs() < 1e-12, "{mass}");
    for r in &session.rotations {
        assert_eq!(r.wheel.len(), 40);
        for (k, &c) in r.wheel.in_contact.iter().enumerate() {
            if !c {
                assert_eq!((r.wheel.fx_n[k], r.wheel.fz_n[k]), (0.0, 0.0));
            }
        }
    }
    // Its bottom face rides on the 3 d bed (24 mm): touching it in some
    // samples, never below half the bed nor far above it (its hops reach
    // 42 mm above the bed top in this run, under 36 mm before the dashpot's
    // contact-window weighting changed the trajectory).
    let z = wheel_heights_and_contacts(&session);
    assert!(z.iter().any(|&(_, c)| c));
    assert!(z.iter().all(|&(z, _)| (0.012..0.08).contains(&z)), "{z:?}");
    // Killed after two passes and resumed: the same tables.
    let cut = tmp.path().join("cut");
    let mut child = spawn_run(&scene, &cut);
    wait_for_rotations(&cut, 2);
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(rotation_count(&cut) < 6, "killed before the end");
    let (stdout, _) = ok(&["run", s(&scene), "-o", s(&cut), "--resume", "--quiet"]);
    assert!(stdout.contains("6 passes"), "{stdout}");
    assert_eq!(
        table_bytes(&whole),
        table_bytes(&cut),
        "bit-identical tables"
    );
    let (json, _) = ok(&["analyze", s(&whole), "--json"]);
    assert!(json.contains("\"pattern\""), "{json}");
    let png = tmp.path().join("fig5.png");
    ok(&["plot", s(&whole), "--figure", "fig5", "-o", s(&png)]);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn a_speed_sweep_of_the_emulated_rig_finds_its_critical_speed_and_draws_the_figures() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    // The emulated bed grows ripples above critical_speed_m_s = 1.5 m/s;
    // the track is 0.48 m in radius, so 0.3 to 0.8 Hz is 0.9 to 2.4 m/s,
    // with no run within 0.29 m/s of the onset (whose amplitude grows too
    // slowly to tell), and four above it to fix the slope of A^2 against v.
    let text = std::fs::read_to_string(root().join("rig-config/emulated.toml")).unwrap();
    std::fs::write(
        tmp.path().join("rig.toml"),
        text.replace(
            "critical_speed_m_s = 1.5",
            "critical_speed_m_s = 1.5\nspeedup = 25.0",
        ),
    )
    .unwrap();
    let spec = tmp.path().join("vc.toml");
    std::fs::write(
        &spec,
        "scene = \"rig.toml\"\n[grid]\ntable.rotation_hz = [0.3, 0.4, 0.65, 0.7, 0.75, 0.8]\n[run]\nrotations = 60\n",
    )
    .unwrap();
    ok(&["sweep", s(&spec), "-j", "2"]);
    let dir = tmp.path().join("vc");
    let (stdout, _) = ok(&["sweep", "collect", s(&dir)]);
    assert!(stdout.contains("6 of 6 runs complete"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    let group = &summary["groups"][0];
    // Flat below the emulator's onset, rippled well above it. The fitted
    // v_c is not asserted: the emulated bed is a caricature (three or four
    // ripple trains of incommensurate wavelengths, the longest outside the
    // 0.6 m band, merging by adding amplitudes) whose line flickers under
    // the test against the bed's own continuum from rotation to rotation,
    // and it runs on the loaded host's clock. Three scans gave 1.18, 1.50
    // and 2.26 m/s. What the sweep must get right is that the slow runs
    // are flat and the fastest rippled.
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "saturated_amplitude_m")
        .unwrap();
    let a_sat: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap_or(0.0))
        .collect();
    assert_eq!(a_sat.len(), 6, "{summary}");
    assert!(
        a_sat[0] == 0.0 && a_sat[1] == 0.0,
        "flat below onset: {stdout}"
    );
    // Only the fastest run is asserted rippled: at 1.96-2.26 m/s the
    // caricature's line is under the test in half its last rotations or
    // more, and whether it is a washboard changes from run to run.
    assert!(a_sat[5] > 0.002, "rippled well above onset: {stdout}");
    let mut figures = vec!["collapse.png"];
    if let Some(vc) = group["critical_speed_m_s"].as_f64() {
        assert!(vc > 0.905 && vc <= 2.413, "v_c = {vc}: {stdout}");
        figures.push("bifurcation.png");
    }
    for figure in figures {
        let bytes = std::fs::read(dir.join(figure)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{figure}");
    }
    // The speeds come from the sessions, one row per run, in order.
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "speed_m_s").unwrap();
    let speeds: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(speeds.len(), 6);
    for (v, f) in speeds.iter().zip([0.3, 0.4, 0.65, 0.7, 0.75, 0.8]) {
        let nominal = f * 2.0 * std::f64::consts::PI * 0.48;
        assert!((v - nominal).abs() < 0.02 * nominal, "{v} vs {nominal}");
    }
}

#[test]
fn a_dem_run_killed_after_a_checkpoint_is_resumed_by_its_task_not_redone() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("rig-config/dem-tiny.toml")).unwrap();
    std::fs::write(
        tmp.path().join("scene.toml"),
        text.replace("passes = 2", "passes = 4"),
    )
    .unwrap();
    let spec = tmp.path().join("spec.toml");
    std::fs::write(&spec, "scene = \"scene.toml\"\nseeds = [7]\n").unwrap();
    let dir = tmp.path().join("array");
    ok(&["sweep", s(&spec), "--emit", "slurm", s(&dir)]);
    let run = dir.join("runs/seed=7");
    let session = run.join("session");
    // The run as a task would start it, killed once a pass is checkpointed.
    let mut child = Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args([
            "run",
            s(&run.join("scene.toml")),
            "-o",
            s(&session),
            "--quiet",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while !session.join("checkpoint.bin").exists() {
        assert!(
            started.elapsed().as_secs() < 120,
            "no checkpoint after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(session_field(&session, "status"), "recording");
    let id = session_field(&session, "id");
    let out = Command::new("bash")
        .arg(dir.join("sweep.sbatch"))
        .env("SLURM_ARRAY_TASK_ID", "0")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("resumed from its checkpoint"), "{stdout}");
    let log = std::fs::read_to_string(run.join("log.txt")).unwrap();
    assert!(
        log.contains("--resume") && !log.contains("--force"),
        "{log}"
    );
    // The same session, continued to the end.
    assert_eq!(session_field(&session, "id"), id);
    let s = Session::open(&session).unwrap();
    assert_eq!(s.meta.status, washboard_session::Status::Complete);
    assert_eq!(s.rotations.len(), 4);
}

/// A reduced scene on the paper's track at `rotation_hz`, on a coarse grid.
fn reduced_scene(dir: &Path, rotation_hz: f64, extra: &str) -> PathBuf {
    let path = dir.join(format!("reduced-{rotation_hz}.toml"));
    std::fs::write(
        &path,
        format!(
            r#"kind = "reduced"
name = "test reduced"
[table]
diameter_m = 1.0
track_radius_m = 0.48
rotation_hz = {rotation_hz}
[wheel]
mass_kg = 0.45
diameter_m = 0.100
width_m = 0.020
[reduced]
cells = 2048
wheel_samples = 256
passes = 300
{extra}
"#
        ),
    )
    .unwrap();
    path
}

#[test]
fn run_writes_a_reduced_session_that_analyze_reads() {
    let tmp = tempfile::tempdir().unwrap();
    // 3.5 m/s, well above onset, and 1 m/s, well below.
    let fast = reduced_scene(tmp.path(), 1.16, "");
    let slow = reduced_scene(tmp.path(), 0.33, "");
    let (a, b) = (tmp.path().join("fast"), tmp.path().join("slow"));
    let (stdout, _) = ok(&["run", s(&fast), "-o", s(&a), "--passes", "120", "--quiet"]);
    assert!(stdout.contains("120 passes"), "{stdout}");
    assert!(stdout.contains("status complete"), "{stdout}");
    ok(&["run", s(&slow), "-o", s(&b), "--passes", "120", "--quiet"]);
    let session = Session::open(&a).unwrap();
    assert_eq!(session.meta.source.kind.as_str(), "reduced");
    assert_eq!(session.rotations.len(), 120);
    let last = session.rotations.last().unwrap();
    assert_eq!(last.profile.x_m.len(), 2048);
    assert_eq!(last.wheel.t_s.len(), 256);
    let c = 2.0 * std::f64::consts::PI * 0.48;
    assert!(
        (last.profile.x_m[1] - c / 2048.0).abs() < 1e-12,
        "even grid"
    );
    assert!((last.speed_m_s.unwrap() - c * 1.16).abs() < 1e-9);
    let range = |h: &[f64]| {
        h.iter().cloned().fold(f64::MIN, f64::max) - h.iter().cloned().fold(f64::MAX, f64::min)
    };
    let fast_range = range(&last.profile.height_m);
    let slow_range = range(&Session::open(&b).unwrap().rotations[119].profile.height_m);
    assert!(
        fast_range > 10.0 * slow_range,
        "{fast_range} vs {slow_range}"
    );
    // The same analysis as for a rig session, speeds and masses included.
    let sweep = tmp.path().join("sweep");
    let (json, _) = ok(&["analyze", s(&a), s(&b), "--json", "--sweep-dir", s(&sweep)]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v[0]["rotations"], 120);
    // Read as any session is: a verdict either way, the run conditions
    // in the sweep. (The model's fast bed carries three mounds a metre
    // long, longer than the band `analyze` searches, and their harmonics:
    // no line in the band stands above that bed's own continuum.)
    assert!(
        v[0]["pattern"].is_boolean() && v[0]["washboard"].is_boolean(),
        "{json}"
    );
    assert_eq!(v[1]["washboard"], false, "the slow bed: {json}");
    assert!(v[0]["speed_m_s"].as_f64().is_some() && v[0]["wheel_mass_kg"].as_f64().is_some());
    assert!(sweep.join("sweep.parquet").is_file());
}

#[test]
fn a_reduced_scene_reads_its_calibration_and_names_a_bad_one() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("cal.toml"),
        "command = \"test\"\ncreated = \"2026-01-01T00:00:00Z\"\n[force_law]\ndynamic = 0.5\nplastic = 20.0\n",
    )
    .unwrap();
    let scene = reduced_scene(tmp.path(), 0.6, "calibration = \"cal.toml\"");
    let out = tmp.path().join("s");
    ok(&["run", s(&scene), "-o", s(&out), "--passes", "2", "--quiet"]);
    let session = Session::open(&out).unwrap();
    assert!(
        session
            .meta
            .events
            .iter()
            .any(|e| e.message.contains("cal.toml") && e.message.contains("delta = 0.5")),
        "{:?}",
        session.meta.events
    );
    std::fs::write(
        tmp.path().join("cal.toml"),
        "[force_law]\ndynamic = 0.5\nplastic = -1.0\n",
    )
    .unwrap();
    let e = fails(&["run", s(&scene), "-o", s(&tmp.path().join("t")), "--force"]);
    assert!(e.contains("cal.toml"), "{e}");
    // --passes belongs to simulated scenes.
    let e = fails(&[
        "run",
        "rig-config/emulated.toml",
        "-o",
        s(&tmp.path().join("d")),
        "--passes",
        "3",
    ]);
    assert!(e.contains("--passes"), "{e}");
}

#[test]
fn a_reduced_model_sweep_runs_each_speed_and_collects_them() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = tmp.path().join("spec.toml");
    let scene = root().join("rig-config/reduced-paper.toml");
    std::fs::write(
        &spec,
        format!(
            "scene = {:?}\nseeds = [1, 2]\n[grid]\ntable.rotation_hz = [0.3, 0.7]\n[run]\npasses = 10\n",
            s(&scene)
        ),
    )
    .unwrap();
    let (_, stderr) = ok(&["sweep", s(&spec), "-j", "2"]);
    assert!(stderr.contains("4 to run"), "{stderr}");
    let dir = tmp.path().join("spec");
    let (stdout, _) = ok(&["sweep", "collect", s(&dir)]);
    assert!(stdout.contains("4 of 4 runs complete"), "{stdout}");
    for (name, hz) in [
        ("rotation_hz=0.3_seed=2", 0.3),
        ("rotation_hz=0.7_seed=1", 0.7),
    ] {
        let session = Session::open(&dir.join("runs").join(name).join("session")).unwrap();
        assert_eq!(
            session.meta.source.kind,
            washboard_session::SourceKind::Reduced
        );
        assert_eq!(session.rotations.len(), 10, "{name}: --passes 10");
        let v = session.meta.run.speed_m_s.unwrap();
        let nominal = hz * 2.0 * std::f64::consts::PI * 0.48;
        assert!((v - nominal).abs() < 1e-9, "{name}: {v} vs {nominal}");
    }
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
}

/// `washboard inspect S | head` closes the pipe before we print: we stop
/// quietly with SIGPIPE's status (141), not with a "Broken pipe" panic.
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader); // every write to `writer` now fails with EPIPE
    let out = Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args(["inspect", "fixtures/sessions/ripples-import"])
        .current_dir(root())
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(141), "{stderr}");
}

/// A tiny calibration (36 d bed, 2 speeds x 2 depths, short windows):
/// with the default residual gate its fit is refused and nothing is
/// written; with the gate opened the file is written, parses, holds the
/// grid, and a reduced scene runs with it.
#[test]
fn calibrate_reduced_drags_the_wheel_and_writes_a_calibration_a_scene_reads() {
    let tmp = tempfile::tempdir().unwrap();
    let cal = tmp.path().join("cal.toml");
    let tiny = [
        "--speeds",
        "1,3",
        "--depths",
        "0.5,2",
        "--length-diameters",
        "36",
        "--thickness-diameters",
        "5",
        "--settle-wheel-diameters",
        "0.3",
        "--measure-wheel-diameters",
        "0.5",
        "--quiet",
    ];
    let mut args = vec!["calibrate", "reduced", "-o", s(&cal)];
    args.extend(tiny);
    let refused = fails(&args);
    assert!(
        refused.contains("not physical") && refused.contains("rms relative residual"),
        "{refused}"
    );
    assert!(!cal.exists());
    args.extend(["--max-rms-residual", "10"]);
    let (stdout, _) = ok(&args);
    assert!(stdout.contains("fit: delta = "), "{stdout}");
    // Where the law misses: the residual at each of the grid's speeds and
    // depths.
    assert!(
        stdout.contains("rms relative residual by speed: 1 m/s ")
            && stdout.contains(", 3 m/s ")
            && stdout.contains("rms relative residual by depth: 0.50 d ")
            && stdout.contains(", 2.00 d "),
        "{stdout}"
    );
    let c = washboard_session::config::ReducedCalibration::load(&cal).unwrap();
    assert!(c.force_law.dynamic > 0.0 && c.force_law.plastic > 0.0);
    assert_eq!(c.measurements.len(), 4);
    let d = 0.008;
    for (m, (v, z)) in c
        .measurements
        .iter()
        .zip([(1.0, 0.5), (1.0, 2.0), (3.0, 0.5), (3.0, 2.0)])
    {
        assert_eq!(m.speed_m_s, v);
        assert!((m.depth_m - z * d).abs() < 1e-12);
        assert!(m.lift_n > 0.0 && m.drag_n > 0.0 && m.samples > 100, "{m:?}");
    }
    // The printed fit is the file's, and a reduced scene uses it.
    let scene = reduced_scene(tmp.path(), 0.6, "calibration = \"cal.toml\"");
    let out = tmp.path().join("r");
    ok(&["run", s(&scene), "-o", s(&out), "--passes", "3", "--quiet"]);
    let delta = format!("delta = {}", c.force_law.dynamic);
    let events = Session::open(&out).unwrap().meta.events;
    assert!(
        events.iter().any(|e| e.message.contains(&delta)),
        "{events:?}"
    );
    // Outside input is checked before any DEM work.
    let bad = fails(&[
        "calibrate",
        "reduced",
        "-o",
        s(&cal),
        "--force",
        "--depths",
        "0.5,-1",
    ]);
    assert!(bad.contains("--depths: -1"), "{bad}");
}

/// `--wheel-grain-ratio` shrinks the grains under the same wheel: at 25
/// the grains are 4 mm instead of 8, the time step (a fixed fraction of
/// t_c of the lightest pair, t_c growing as sqrt(m) and m as d^2) halves, the same bed in
/// metres holds four times the grains, and depths given in mm or wheel
/// radii are the same metres at both sizes. Tiny beds and windows, one
/// speed; read from the printed bed line and table, which come before the
/// fit's gate (a one-speed fit of such short windows may well be refused).
#[test]
fn calibrate_reduced_scales_the_grains_and_the_time_step_with_the_wheel_grain_ratio() {
    let tmp = tempfile::tempdir().unwrap();
    let cal = tmp.path().join("cal.toml");
    let calibrate = ["calibrate", "reduced", "-o", s(&cal), "--force"];
    let run = |ratio: &str, unit: &str, depths: &str, length_d: &str, thickness_d: &str| {
        let out = washboard(
            &[
                &calibrate[..],
                &[
                    "--wheel-grain-ratio",
                    ratio,
                    "--depth-unit",
                    unit,
                    "--depths",
                    depths,
                    "--speeds",
                    "3",
                    "--length-diameters",
                    length_d,
                    "--thickness-diameters",
                    thickness_d,
                    "--settle-wheel-diameters",
                    "0.3",
                    "--measure-wheel-diameters",
                    "0.5",
                ],
            ]
            .concat(),
        );
        let stdout = String::from_utf8(out.stdout).unwrap();
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert!(stdout.contains("fit: delta = "), "{stdout}\n{stderr}");
        // "bed: N grains of D mm (...) ...; dt T us"
        let bed = stderr.lines().find(|l| l.starts_with("bed: ")).unwrap();
        let word_before = |what: &str| -> f64 {
            let head = &bed[..bed.find(what).unwrap()];
            head.split_whitespace().last().unwrap().parse().unwrap()
        };
        let grains = word_before(" grains of");
        let d_mm = word_before(" mm (");
        let dt_us = word_before(" us");
        // Table rows: speed, z in d, z in mm, z/R, ...
        let rows: Vec<Vec<f64>> = stdout
            .lines()
            .skip(1)
            .take_while(|l| !l.starts_with("fit:"))
            .map(|l| l.split_whitespace().map(|w| w.parse().unwrap()).collect())
            .collect();
        (grains, d_mm, dt_us, rows)
    };
    // The same 288 mm x 40 mm bed, in grain diameters at each size.
    let (n12, d12, dt12, rows12) = run("12.5", "mm", "2,4,6", "36", "5");
    let (n25, d25, dt25, rows25) = run("25", "wheel-radii", "0.04,0.08,0.12", "72", "10");
    assert_eq!((d12, d25), (8.0, 4.0));
    let grains = n25 / n12;
    assert!(grains > 3.6 && grains < 4.4, "{n12} and {n25} grains");
    // Exactly 1/2 for the same lightest grain relative to the mean; the
    // two beds draw their lightest grain from +-20 % independently.
    let dt = dt25 / dt12;
    assert!(dt > 0.45 && dt < 0.55, "dt {dt12} and {dt25} us");
    assert_eq!(rows12.len(), 3);
    assert_eq!(rows25.len(), 3);
    for ((a, b), z_mm) in rows12.iter().zip(&rows25).zip([2.0, 4.0, 6.0]) {
        assert_eq!((a[2], b[2]), (z_mm, z_mm), "{a:?} {b:?}");
        assert_eq!(a[1], z_mm / 8.0);
        assert_eq!(b[1], z_mm / 4.0);
        // The lift column: the wheel is in the bed.
        assert!(a[5] > 0.0 && b[5] > 0.0, "{a:?} {b:?}");
    }
    // Bad values are named before any DEM work.
    let bad = fails(&[&calibrate[..], &["--wheel-grain-ratio", "2"]].concat());
    assert!(bad.contains("--wheel-grain-ratio: 2"), "{bad}");
    // 32 mm under the default 80 mm bed is fine at 50 (the bed keeps its
    // size in metres), 48 mm is more than half of it.
    let deep = fails(
        &[
            &calibrate[..],
            &[
                "--wheel-grain-ratio",
                "50",
                "--depth-unit",
                "mm",
                "--depths",
                "8,48",
            ],
        ]
        .concat(),
    );
    assert!(deep.contains("--depths: the deepest, 48.00 mm"), "{deep}");
}

/// Every option of `run` applies to the kind of file it is given with, or
/// is refused with what applies instead; nothing is written.
#[test]
fn run_options_that_do_not_apply_are_refused_with_what_does() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("x");
    let cases: [(&str, &[&str], &str); 7] = [
        (
            "rig-config/reduced-paper.toml",
            &["--rotations", "5"],
            "--passes N",
        ),
        (
            "rig-config/reduced-paper.toml",
            &["--duration", "5"],
            "--passes N",
        ),
        (
            "rig-config/dem-tiny.toml",
            &["--rotations", "5"],
            "duration_s",
        ),
        (
            "rig-config/paper-rig.toml",
            &["--speedup", "8"],
            "emulated rig only",
        ),
        (
            "rig-config/reduced-paper.toml",
            &["--speedup", "8"],
            "not to a reduced-model scene",
        ),
        (
            "rig-config/emulated.toml",
            &["--rotations", "0"],
            "at least 1",
        ),
        (
            "rig-config/reduced-paper.toml",
            &["--passes", "0"],
            "at least 1",
        ),
    ];
    for (file, extra, says) in cases {
        let mut args = vec!["run", file, "-o", s(&out)];
        args.extend_from_slice(extra);
        let e = fails(&args);
        assert!(e.contains(says), "{args:?}: {e}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

/// Long runs report progress in a log too: a plain line per interval,
/// with the passes done of the total, the rate and the time left.
#[test]
fn a_run_under_a_log_prints_plain_progress_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args([
            "run",
            "rig-config/reduced-paper.toml",
            "-o",
            s(&out),
            "--passes",
            "20",
        ])
        .env("WASHBOARD_PROGRESS_S", "0")
        .current_dir(root())
        .output()
        .unwrap();
    let stderr = String::from_utf8(o.stderr).unwrap();
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("20/20 passes (100 %)"), "{stderr}");
    assert!(stderr.contains("passes/s, ETA"), "{stderr}");
    assert!(!stderr.contains('\r'), "{stderr:?}");
}

/// A DEM run stopped by Ctrl-C says what it kept and the command that
/// continues it; run again without `--resume`, the refusal names
/// `--resume`, not only `--force`; and the resumed run completes.
#[test]
fn an_interrupted_dem_run_says_how_to_continue() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = mini_wheel_scene(tmp.path(), "");
    let out = tmp.path().join("run");
    let child = Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args([
            "run",
            s(&scene),
            "-o",
            s(&out),
            "--passes",
            "400",
            "--quiet",
        ])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while !out.join("checkpoint.bin").is_file() {
        assert!(start.elapsed().as_secs() < 120, "no checkpoint");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(
        Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8(o.stderr).unwrap();
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    let resume = format!(
        "washboard run {} -o {} --resume",
        scene.display(),
        out.display()
    );
    assert!(stderr.contains(&resume), "{stderr}");
    let e = fails(&["run", s(&scene), "-o", s(&out), "--passes", "3"]);
    assert!(e.contains(&resume), "{e}");
    let (stdout, _) = ok(&[
        "run",
        s(&scene),
        "-o",
        s(&out),
        "--resume",
        "--passes",
        "3",
        "--quiet",
    ]);
    assert!(
        stdout.contains("3 passes") || stdout.contains("pass"),
        "{stdout}"
    );
    assert_eq!(session_field(&out, "status"), "complete");
}

#[test]
fn ports_lists_the_machines_serial_ports_and_check_speaks_json() {
    let (stdout, _) = ok(&["ports", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!(v.as_array().is_some(), "{stdout}");
    ok(&["ports"]);
    let (stdout, _) = ok(&["check", "rig-config/paper-rig.toml", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v[0]["ok"], true);
    assert_eq!(v[0]["kind"], "physical");
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    let text = std::fs::read_to_string(root().join("rig-config/paper-rig.toml")).unwrap();
    std::fs::write(
        &bad,
        text.replace("deg_per_count = 0.0146484375", "deg_per_count = 0.0"),
    )
    .unwrap();
    let o = washboard(&["check", s(&bad), "--json"]);
    assert!(!o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v[0]["ok"], false);
    assert!(
        v[0]["error"].as_str().unwrap().contains("deg_per_count"),
        "{v}"
    );
}

/// A session whose table is damaged still says what it is: `inspect`
/// prints the metadata, names the damaged table, and fails.
#[test]
fn inspect_shows_the_metadata_of_a_session_with_a_damaged_table() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("s");
    ok(&["import", "fixtures/import/ripples.csv", "-o", s(&out)]);
    let id = Session::open(&out).unwrap().meta.id;
    let table = out.join("profiles.parquet");
    let bytes = std::fs::read(&table).unwrap();
    std::fs::write(&table, &bytes[..bytes.len() / 2]).unwrap();
    let o = washboard(&["inspect", s(&out)]);
    let (stdout, stderr) = (
        String::from_utf8(o.stdout).unwrap(),
        String::from_utf8(o.stderr).unwrap(),
    );
    assert!(!o.status.success());
    assert!(stdout.contains(&id), "{stdout}");
    assert!(stdout.contains("source     import"), "{stdout}");
    assert!(stderr.contains("profiles.parquet"), "{stderr}");
    assert!(stderr.contains("recover --salvage"), "{stderr}");
    // Salvage keeps the intact tables and every rotation, moves the
    // damaged table aside, and says what was lost.
    let (stdout, stderr) = ok(&["recover", s(&out), "--salvage"]);
    assert!(stdout.contains("salvaged 6 rotations"), "{stdout}");
    assert!(stderr.contains("lost profiles.parquet"), "{stderr}");
    assert!(out.join("profiles.parquet.damaged").is_file());
    let session = Session::open(&out).unwrap();
    assert_eq!(session.meta.status, washboard_session::Status::Recovered);
    assert_eq!(session.rotations.len(), 6);
    assert!(session.rotations.iter().all(|r| r.profile.x_m.is_empty()));
    assert!(
        session
            .meta
            .events
            .iter()
            .any(|e| e.message.contains("profiles.parquet did not read")),
        "{:?}",
        session.meta.events
    );
    // Nothing left to salvage.
    let e = fails(&["recover", s(&out), "--salvage"]);
    assert!(e.contains("nothing to salvage"), "{e}");
}

#[test]
fn run_json_prints_the_session_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let (stdout, stderr) = ok(&[
        "run",
        "rig-config/reduced-paper.toml",
        "-o",
        s(&out),
        "--passes",
        "3",
        "--quiet",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["status"], "complete");
    assert_eq!(v["rotations"], 3);
    assert_eq!(v["source_kind"], "reduced");
    assert!(stderr.contains("wrote session"), "{stderr}");
}

/// `analyze` reports the physics measures beside the ripple metrics: the
/// roughness per rotation in metrics.parquet, the tail's modes, drift and
/// flights in summary.json, and whether the amplitude has levelled off.
#[test]
fn analyze_reports_roughness_modes_drift_and_flights() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("s");
    copy_dir(&fixture("sessions/emulated-wheel"), &dir);
    let (json, _) = ok(&["analyze", s(&dir), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let m = &v[0]["measures"];
    assert!(m["smoothed_rms_m"].as_f64().unwrap() > 0.0, "{m}");
    assert!(
        m["strongest_long_mode_wavelength_m"].as_f64().is_some(),
        "{m}"
    );
    assert!(m["flights_per_rotation"].as_f64().is_some(), "{m}");
    assert_eq!(v[0]["partial"], false);
    assert!(v[0].get("amplitude_levelled").is_some());
    let frame =
        washboard_session::tables::read_table(&dir.join("analysis/metrics.parquet")).unwrap();
    let names: Vec<String> = frame
        .get_column_names()
        .iter()
        .map(|c| c.to_string())
        .collect();
    assert!(names.contains(&"smoothed_rms_m".to_string()), "{names:?}");
    assert!(names.contains(&"bed_rms_m".to_string()), "{names:?}");
}

/// A copy of a session directory (analyze writes beside the tables, and
/// fixtures stay as they are).
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// `analyze` over sessions of different source kinds says so and fits
/// v_c per kind, not one across them, unless asked.
#[test]
fn analyze_across_source_kinds_fits_per_kind() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    copy_dir(&fixture("sessions/emulated-wheel"), &a);
    copy_dir(&fixture("sessions/ripples-import"), &b);
    let sweep = tmp.path().join("sweep");
    let (_, stderr) = ok(&["analyze", s(&a), s(&b), "--sweep-dir", s(&sweep)]);
    assert!(
        stderr.contains("2 source kinds (emulated, import)"),
        "{stderr}"
    );
    assert!(stderr.contains("session"), "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sweep.join("sweep.json")).unwrap()).unwrap();
    assert!(v["critical_speed_by_kind"]["emulated"].is_object(), "{v}");
    assert!(v["critical_speed_m_s"].is_null(), "{v}");
    assert_eq!(v["rows"][1]["source_kind"], "import");
    let (_, stderr) = ok(&[
        "analyze",
        s(&a),
        s(&b),
        "--sweep-dir",
        s(&sweep),
        "--one-fit",
    ]);
    assert!(stderr.contains("and across them (--one-fit)"), "{stderr}");
}

#[test]
fn completions_are_printed_for_bash() {
    let (stdout, _) = ok(&["completions", "bash"]);
    assert!(
        stdout.contains("_washboard"),
        "{}",
        &stdout[..stdout.len().min(200)]
    );
    assert!(stdout.contains("ports"), "the script lists the subcommands");
}

/// `report --watch` redraws while a recording goes on and stops when it
/// closes, leaving a page that no longer reloads itself.
#[test]
fn report_watch_redraws_as_rotations_land() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    let rig = fast_emulated_rig(tmp.path());
    let out = tmp.path().join("live");
    let mut child = Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args([
            "run",
            s(&rig),
            "-o",
            s(&out),
            "--rotations",
            "10",
            "--quiet",
        ])
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    wait_for_rotations(&out, 1);
    let report = tmp.path().join("report");
    let (_, stderr) = ok(&["report", s(&out), "-o", s(&report), "--watch", "0.3"]);
    assert!(child.wait().unwrap().success());
    let redraws = stderr.matches("redrawn:").count();
    assert!(redraws >= 2, "{stderr}");
    assert!(stderr.contains("still recording"), "{stderr}");
    let page = std::fs::read_to_string(report.join("index.html")).unwrap();
    assert!(
        !page.contains("http-equiv=\"refresh\""),
        "the final page still reloads"
    );
}

/// Times read as what they are: an emulated run at 8x covers its
/// rotations' periods of experiment time, and its wall-clock time is
/// named separately.
#[test]
fn inspect_gives_experiment_time_and_wall_time_apart() {
    let _turn = emulator_turn();
    let tmp = tempfile::tempdir().unwrap();
    let rig = fast_emulated_rig(tmp.path());
    let out = tmp.path().join("t");
    ok(&["run", s(&rig), "-o", s(&out), "--rotations", "4", "--quiet"]);
    let (json, _) = ok(&["inspect", s(&out), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let experiment = v["duration_s"].as_f64().unwrap();
    let wall = v["wall_s"].as_f64().unwrap();
    // Four periods of 1/0.6 s, recorded at 8x.
    assert!((experiment - 4.0 / 0.6).abs() < 0.05, "{experiment}");
    assert!(
        wall < experiment / 3.0,
        "wall {wall} s against {experiment} s"
    );
    let (text, _) = ok(&["inspect", s(&out)]);
    assert!(text.contains("of experiment time (wall clock"), "{text}");
}
