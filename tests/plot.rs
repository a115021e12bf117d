//! End-to-end tests of `washboard plot` and `washboard report`: every
//! fixture session draws the figures its data allows, each image has its
//! size, is not blank and has text where its labels go; figures a session
//! cannot have are refused naming what is missing.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use washboard_plot::check::{dark_pixels, grey_variance};
use washboard_plot::decode_png;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn washboard(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_washboard"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = washboard(args);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(out.status.success(), "washboard {args:?} failed:\n{stderr}");
    stderr
}

fn fails(args: &[&str]) -> String {
    let out = washboard(args);
    assert_eq!(
        out.status.code(),
        Some(1),
        "washboard {args:?} should have failed"
    );
    String::from_utf8(out.stderr).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Checks a PNG: its size, that it is not blank, and that there is text
/// under the plot (tick labels and the x-axis label) and left of it.
fn check_png(path: &Path, size: (u32, u32)) {
    let bytes = std::fs::read(path).unwrap();
    let (w, h, rgb) = decode_png(&bytes).unwrap();
    assert_eq!((w, h), size, "{}", path.display());
    let var = grey_variance(&rgb);
    assert!(
        var > 100.0,
        "{} looks blank: variance {var}",
        path.display()
    );
    let below = dark_pixels(&rgb, w, (w / 8, h - 45), (w * 3 / 4, h));
    assert!(
        below > 150,
        "{}: {below} dark pixels where the x-axis label should be",
        path.display()
    );
    let left = dark_pixels(&rgb, w, (0, h / 6), (60, h * 5 / 6));
    assert!(
        left > 100,
        "{}: {left} dark pixels where the y-axis label should be",
        path.display()
    );
}

/// (fixture, figures it must draw with their pixel sizes, figures it must
/// refuse with a word of the reason).
type Expectation = (
    &'static str,
    &'static [(&'static str, (u32, u32))],
    &'static [(&'static str, &'static str)],
);

const FIXTURES: &[Expectation] = &[(
    "ripples-import",
    &[
        ("fig2", (1000, 600)),
        ("fig3", (1000, 650)),
        ("fig4a", (1000, 600)),
        ("fig4b", (1000, 600)),
    ],
    &[("fig3-wheel", "no wheel track")],
)];

#[test]
fn every_fixture_session_draws_its_figures() {
    let tmp = tempfile::tempdir().unwrap();
    for (fixture, draws, refuses) in FIXTURES {
        let session = root().join("fixtures/sessions").join(fixture);
        for (figure, size) in *draws {
            let out = tmp.path().join(format!("{fixture}-{figure}.png"));
            ok(&["plot", s(&session), "--figure", figure, "-o", s(&out)]);
            check_png(&out, *size);
        }
        for (figure, why) in *refuses {
            let out = tmp.path().join(format!("{fixture}-{figure}.png"));
            let err = fails(&["plot", s(&session), "--figure", figure, "-o", s(&out)]);
            assert!(err.contains(why), "{fixture} {figure}: {err}");
            assert!(!out.exists());
        }
    }
}

#[test]
fn svg_output_has_its_labels_as_text() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("fig2.svg");
    ok(&[
        "plot",
        "fixtures/sessions/ripples-import",
        "--figure",
        "fig2",
        "--rotation",
        "3",
        "-o",
        s(&out),
    ]);
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..50.min(svg.len())]);
    assert!(svg.contains("<text"), "no text elements");
    assert!(svg.contains("height (mm)"));
    assert!(svg.contains("rotation 3"));
}

#[test]
fn bad_requests_name_what_is_wrong() {
    let tmp = tempfile::tempdir().unwrap();
    let session = "fixtures/sessions/ripples-import";
    let err = fails(&["plot", session, "--figure", "fig2", "--rotation", "99"]);
    assert!(
        err.contains("no rotation 99") && err.contains("0 to 5"),
        "{err}"
    );
    let out = tmp.path().join("x.jpg");
    let err = fails(&["plot", session, "--figure", "fig2", "-o", s(&out)]);
    assert!(err.contains(".png or .svg"), "{err}");
    let err = fails(&["plot", session, "--figure", "bifurcation"]);
    assert!(err.contains("two or more"), "{err}");
}

#[test]
fn bench_charts_draw_from_the_docs_csvs() {
    let tmp = tempfile::tempdir().unwrap();
    for (bench, csv, size) in [
        ("dem-timestep", "docs/dem_timestep.csv", (1100, 650)),
        ("analysis-speed", "docs/analysis_bench.csv", (1520, 1416)),
        (
            "analysis-failures",
            "docs/analysis_failure_map.csv",
            (1520, 996),
        ),
    ] {
        let out = tmp.path().join(format!("{bench}.png"));
        ok(&["plot", "--bench", bench, csv, "-o", s(&out)]);
        check_png(&out, size);
    }
}

#[test]
fn help_explains_the_figures() {
    let out = washboard(&["plot", "--help"]);
    let help = String::from_utf8(out.stdout).unwrap();
    for word in [
        "fig2",
        "fig3-wheel",
        "fig4a",
        "fig4b",
        "bifurcation",
        "collapse",
        "--bench",
        "--rotation",
    ] {
        assert!(help.contains(word), "plot --help lacks {word}:\n{help}");
    }
}
