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
