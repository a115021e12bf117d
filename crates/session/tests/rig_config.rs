//! Every shipped rig and scene file parses, including those whose source
//! is not built yet.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use washboard_session::{RigConfig, RigKind};

#[test]
fn every_file_in_rig_config_parses() {
    let dir = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap()).join("../../rig-config");
    let mut kinds = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let config = RigConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                config.circumference_m().is_some_and(|c| c > 0.0),
                "{}",
                path.display()
            );
            kinds.push(config.kind);
        }
    }
    for kind in [
        RigKind::Physical,
        RigKind::Emulated,
        RigKind::Dem,
        RigKind::Reduced,
    ] {
        assert!(kinds.contains(&kind), "no {kind:?} file in rig-config/");
    }
}

#[test]
fn the_paper_rig_has_the_papers_geometry() {
    let path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../../rig-config/paper-rig.toml");
    let c = RigConfig::load(&path).unwrap();
    let table = c.table.unwrap();
    assert_eq!(table.diameter_m, 1.0);
    assert!((0.2..=0.8).contains(&table.rotation_hz));
    assert_eq!(c.arm.unwrap().length_m, 0.330);
    assert_eq!(c.wheel.unwrap().diameter_m, 0.100);
}

/// The paper rig's text with one `key = value` line replaced.
fn paper_rig_with(key: &str, value: &str) -> String {
    let path = Path::new(&std::env::var("CARGO_MANIFEST_DIR").unwrap())
        .join("../../rig-config/paper-rig.toml");
    let text = std::fs::read_to_string(path).unwrap();
    let mut replaced = 0;
    let out: Vec<String> = text
        .lines()
        .map(|line| {
            if line.trim_start().starts_with(&format!("{key} =")) {
                replaced += 1;
                format!("{key} = {value}")
            } else {
                line.to_string()
            }
        })
        .collect();
    assert_eq!(replaced, 1, "{key} is not set once in paper-rig.toml");
    out.join("\n")
}

#[test]
fn impossible_calibrations_and_speeds_are_refused_with_the_key_and_its_line() {
    for (key, value, says) in [
        ("deg_per_count", "0.0", "must not be 0"),
        ("deg_per_count", "1e-6", "full scale must span"),
        ("m_per_count", "0.0", "must not be 0"),
        ("rotation_hz", "60.0", "m/s"),
        ("adc_bits", "0", "1 to 16"),
    ] {
        let text = paper_rig_with(key, value);
        let err = RigConfig::parse(&text, Path::new("rig.toml"))
            .expect_err(&format!("{key} = {value} was accepted"))
            .to_string();
        let line = text
            .lines()
            .position(|l| l.starts_with(&format!("{key} =")))
            .unwrap()
            + 1;
        assert!(err.contains(says), "{key} = {value}: {err}");
        assert!(err.contains(key), "{key} = {value} not named: {err}");
        assert!(
            err.contains(&format!("{line}")),
            "line {line} not named: {err}"
        );
    }
    // A reversed potentiometer (negative gain) is a real wiring.
    assert!(
        RigConfig::parse(
            &paper_rig_with("deg_per_count", "-0.0146484375"),
            Path::new("r")
        )
        .is_ok()
    );
}
