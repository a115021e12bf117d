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
    Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../..")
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

const FIXTURES: &[Expectation] = &[
    (
        "ripples-import",
        &[
            ("fig2", (1000, 600)),
            ("fig3", (1000, 650)),
            ("fig4a", (1000, 600)),
            ("fig4b", (1000, 600)),
        ],
        &[
            ("fig3-wheel", "no wheel track"),
            ("fig5", "no grain snapshots"),
        ],
    ),
    (
        "emulated-wheel",
        &[
            ("fig2", (1000, 600)),
            ("fig3", (1000, 650)),
            ("fig3-wheel", (1000, 650)),
            ("fig4a", (1000, 600)),
            ("fig4b", (1000, 600)),
        ],
        &[("fig5", "no grain snapshots")],
    ),
    (
        "dem-settle",
        &[
            ("fig2", (1000, 600)),
            ("fig3", (1000, 650)),
            ("fig5", (1200, 646)),
        ],
        &[
            ("fig3-wheel", "no wheel track"),
            ("fig4a", "no pattern detected"),
            ("fig4b", "no rotation has both"),
        ],
    ),
    (
        "dem-wheel",
        &[
            ("fig2", (1000, 600)),
            ("fig3", (1000, 650)),
            ("fig3-wheel", (1000, 650)),
            ("fig5", (1200, 1210)),
        ],
        // Six passes of a small DEM bed: its texture has no line above
        // its own continuum, so there are no ripples to draw.
        &[
            ("fig4a", "no pattern detected"),
            ("fig4b", "no rotation has both"),
        ],
    ),
];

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
            (1520, 1956),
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

/// A session at `speed_m_s` whose bed carries eight sinusoidal ripples of
/// the supercritical amplitude `4 mm sqrt((v - 1.5)/1.5)` (none below
/// 1.5 m/s) over white noise.
fn synthetic_session(dir: &Path, speed_m_s: f64, seed: u64) {
    use washboard_session::{
        BedProfile, Rotation, RunParameters, SessionWriter, Source, SourceKind, Status,
    };
    let c = 3.0;
    let amp = if speed_m_s > 1.5 {
        0.004 * ((speed_m_s - 1.5) / 1.5).sqrt()
    } else {
        0.0
    };
    let mut state = seed;
    let mut noise = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2e-4
    };
    let mut w = SessionWriter::create(
        dir,
        Source {
            kind: SourceKind::Import,
            name: format!("synthetic {speed_m_s} m/s"),
            description: toml::Table::new(),
        },
        RunParameters {
            circumference_m: c,
            speed_m_s: Some(speed_m_s),
            wheel_mass_kg: Some(0.45),
            ..RunParameters::default()
        },
    )
    .unwrap();
    let n = 1024;
    for rot in 0..12u32 {
        // The ripples grow to their saturated amplitude over the first
        // rotations: a washboard is a pattern that grew.
        let grown = amp * (f64::from(rot + 1) / 6.0).min(1.0);
        let x: Vec<f64> = (0..n).map(|i| i as f64 * c / n as f64).collect();
        let h = x
            .iter()
            .map(|x| grown * (2.0 * std::f64::consts::PI * 8.0 * x / c).sin() + noise())
            .collect();
        w.append(&Rotation {
            rotation: rot,
            start_t_s: Some(rot as f64 * c / speed_m_s),
            period_s: Some(c / speed_m_s),
            speed_m_s: Some(speed_m_s),
            profile: BedProfile {
                x_m: x,
                height_m: h,
            },
            ..Rotation::default()
        })
        .unwrap();
    }
    w.finish(Status::Complete).unwrap();
}

#[test]
fn a_speed_sweep_draws_the_bifurcation_and_the_collapse() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs: Vec<PathBuf> = [1.0, 1.3, 1.7, 2.0, 2.3, 2.6]
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let d = tmp.path().join(format!("v{v}"));
            synthetic_session(&d, v, i as u64 + 1);
            d
        })
        .collect();
    let mut args: Vec<&str> = vec!["plot"];
    args.extend(dirs.iter().map(|d| s(d)));
    for figure in ["bifurcation", "collapse"] {
        let out = tmp.path().join(format!("{figure}.svg"));
        let mut a = args.clone();
        a.extend(["--figure", figure, "-o", s(&out)]);
        ok(&a);
        let svg = std::fs::read_to_string(&out).unwrap();
        assert!(svg.contains("<text"), "{figure}");
        if figure == "bifurcation" {
            // The fitted critical speed is drawn and lies between the
            // flat and the rippled sessions.
            let at = svg.find("v_c = ").expect("v_c in the legend");
            let v: f64 = svg[at + 6..at + 11].parse().unwrap();
            assert!(v > 1.3 && v < 1.7, "v_c {v}");
        } else {
            assert!(svg.contains("Froude number"));
        }
        let png = tmp.path().join(format!("{figure}.png"));
        let mut a = args.clone();
        a.extend(["--figure", figure, "-o", s(&png)]);
        ok(&a);
        check_png(&png, (1000, 600));
    }
}

#[test]
fn report_puts_two_sessions_side_by_side_with_every_figure_that_applies() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("report");
    ok(&[
        "report",
        "fixtures/sessions/emulated-wheel",
        "fixtures/sessions/dem-settle",
        "-o",
        s(&out),
    ]);
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert!(page.contains("side by side"));
    // Nothing loaded from elsewhere.
    assert!(!page.contains("http://") && !page.contains("https://"));
    assert!(!page.contains("<script"));
    let srcs: Vec<&str> = page
        .split("<img src=\"")
        .skip(1)
        .map(|rest| &rest[..rest.find('"').unwrap()])
        .collect();
    let want = [
        "emulated-wheel/fig2.png",
        "emulated-wheel/fig3.png",
        "emulated-wheel/fig3-wheel.png",
        "emulated-wheel/fig4a.png",
        "emulated-wheel/fig4b.png",
        "dem-settle/fig2.png",
        "dem-settle/fig3.png",
        "dem-settle/fig5.png",
        // No collapse: neither session grew a washboard (the emulated
        // bed's line flickers under the continuum test in its last
        // rotations, the settled DEM bed has none), so neither has a
        // saturated wavelength to scale.
        "bifurcation.png",
    ];
    for w in want {
        assert!(srcs.contains(&w), "{w} missing from {srcs:?}");
    }
    assert_eq!(srcs.len(), want.len(), "{srcs:?}");
    for src in &srcs {
        let bytes = std::fs::read(out.join(src)).unwrap();
        let (_, _, rgb) = decode_png(&bytes).unwrap();
        assert!(grey_variance(&rgb) > 100.0, "{src} blank");
    }
    // What does not apply says why.
    assert!(page.contains("fig5 does not apply: session emulated-wheel has no grain snapshots"));
    assert!(page.contains("fig3-wheel does not apply: session dem-settle has no wheel track"));
    // The summary tables carry the inspect and analyze facts.
    for fact in [
        "rotations",
        "24 (0 to 23)",
        "wavelength (mm)",
        "merges, splits",
        "onset rotation",
    ] {
        assert!(page.contains(fact), "table lacks {fact}");
    }
}

#[test]
fn fig5_leaves_the_wheel_out_of_the_grains_and_refuses_a_missing_snapshot() {
    let tmp = tempfile::tempdir().unwrap();
    let session = "fixtures/sessions/dem-wheel";
    let out = tmp.path().join("fig5.svg");
    ok(&[
        "plot",
        session,
        "--figure",
        "fig5",
        "--pass",
        "3",
        "-o",
        s(&out),
    ]);
    let svg = std::fs::read_to_string(&out).unwrap();
    // The diameter colour bar spans the grains (8 mm +-20 %), not the
    // 100 mm wheel: its top tick is below 10 mm.
    assert!(svg.contains("diameter (mm)"));
    assert!(svg.contains("open (surface)"));
    assert!(svg.contains("displacement since the previous snapshot"));
    assert!(
        !svg.contains(">100<") && !svg.contains(">50<"),
        "wheel in the size scale"
    );
    let err = fails(&["plot", session, "--figure", "fig5", "--pass", "99"]);
    assert!(
        err.contains("not 99") && err.contains("7 grain snapshots"),
        "{err}"
    );
}

#[test]
fn report_of_one_session_has_one_column_and_svg_on_request() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    ok(&[
        "report",
        "fixtures/sessions/ripples-import",
        "-o",
        s(&out),
        "--svg",
    ]);
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(!page.contains("side by side") && !page.contains("Across sessions"));
    for f in ["fig2", "fig3", "fig4a", "fig4b"] {
        let svg = std::fs::read_to_string(out.join(format!("ripples-import/{f}.svg"))).unwrap();
        assert!(svg.contains("<text"), "{f}.svg has no text");
        assert!(page.contains(&format!("ripples-import/{f}.svg")));
    }
    let help = String::from_utf8(washboard(&["report", "--help"]).stdout).unwrap();
    for word in ["side by side", "does not apply", "--svg", "index.html"] {
        assert!(help.contains(word), "report --help lacks {word}:\n{help}");
    }
}
