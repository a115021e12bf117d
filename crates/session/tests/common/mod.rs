//! Shared helpers of the session integration tests.
#![allow(dead_code, clippy::unwrap_used)]

use washboard_session::{BedProfile, Rotation, RunParameters, Source, SourceKind, WheelTrack};

/// A deterministic rotation whose every value depends on `n` and `samples`,
/// with some optional fields absent, so round trips can be checked bit for bit.
pub fn rotation(n: u32, samples: usize) -> Rotation {
    let c = 3.0;
    let mut state = u64::from(n).wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let x_m: Vec<f64> = (0..samples)
        .map(|i| i as f64 * c / samples as f64)
        .collect();
    let height_m = (0..samples).map(|_| (next() - 0.5) * 0.01).collect();
    let m = samples / 2;
    Rotation {
        rotation: n,
        start_t_s: (n % 5 != 4).then(|| f64::from(n) * 1.66 + next() * 1e-3),
        period_s: (n % 3 != 2).then(|| 1.66 + next() * 1e-3),
        speed_m_s: (n % 4 != 3).then(|| 1.8 + next() * 1e-2),
        dropped_samples: n % 7,
        profile: BedProfile { x_m, height_m },
        wheel: WheelTrack {
            t_s: (0..m).map(|i| i as f64 * 1e-3).collect(),
            x_m: (0..m)
                .map(|i| i as f64 * 2.0 * c / samples as f64)
                .collect(),
            z_m: (0..m).map(|_| next() * 0.02).collect(),
            in_contact: (0..m).map(|_| next() > 0.3).collect(),
            // Some rotations carry the wheel force (DEM sessions do).
            fx_n: if n.is_multiple_of(3) {
                (0..m).map(|i| i as f64 * 1e-3).collect()
            } else {
                Vec::new()
            },
            fz_n: if n.is_multiple_of(3) {
                (0..m).map(|i| 0.05 + i as f64 * 1e-3).collect()
            } else {
                Vec::new()
            },
            // Some rotations hold samples at a sensor rail.
            valid: if n % 4 == 1 {
                (0..m).map(|i| i % 5 != 0).collect()
            } else {
                Vec::new()
            },
        },
    }
}

pub fn source() -> Source {
    let mut description = toml::Table::new();
    description.insert("note".into(), "test source".into());
    Source {
        kind: SourceKind::Emulated,
        name: "test rig".into(),
        description,
    }
}

pub fn run() -> RunParameters {
    RunParameters {
        circumference_m: 3.0,
        speed_m_s: Some(1.8),
        rotation_hz: Some(0.6),
        wheel_mass_kg: Some(0.45),
        wheel_diameter_m: Some(0.1),
        ..RunParameters::default()
    }
}

/// Bitwise equality of two rotations (so that -0.0 and 0.0 differ, as
/// they would on disk).
pub fn assert_bitwise_eq(a: &Rotation, b: &Rotation) {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let obits = |v: Option<f64>| v.map(f64::to_bits);
    assert_eq!(a.rotation, b.rotation);
    assert_eq!(
        obits(a.start_t_s),
        obits(b.start_t_s),
        "rotation {}",
        a.rotation
    );
    assert_eq!(
        obits(a.period_s),
        obits(b.period_s),
        "rotation {}",
        a.rotation
    );
    assert_eq!(
        obits(a.speed_m_s),
        obits(b.speed_m_s),
        "rotation {}",
        a.rotation
    );
    assert_eq!(a.dropped_samples, b.dropped_samples);
    assert_eq!(bits(&a.profile.x_m), bits(&b.profile.x_m));
    assert_eq!(bits(&a.profile.height_m), bits(&b.profile.height_m));
    assert_eq!(bits(&a.wheel.t_s), bits(&b.wheel.t_s));
    assert_eq!(bits(&a.wheel.fx_n), bits(&b.wheel.fx_n));
    assert_eq!(bits(&a.wheel.fz_n), bits(&b.wheel.fz_n));
    assert_eq!(bits(&a.wheel.x_m), bits(&b.wheel.x_m));
    assert_eq!(bits(&a.wheel.z_m), bits(&b.wheel.z_m));
    assert_eq!(a.wheel.in_contact, b.wheel.in_contact);
    assert_eq!(a.wheel.valid, b.wheel.valid);
}
