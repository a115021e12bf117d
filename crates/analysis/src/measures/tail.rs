//! The physics measures of a session's tail (its last rotations or
//! passes), in one call: what `washboard analyze` reports beside the
//! ripple metrics, so that the roughness, box modes, drift and flights a
//! study quotes come from the same code for a lab run and a simulation.

use super::flights::{FlightSummary, flight_summary, wheel_flights};
use super::modes::{LongModes, ModeParams, ModeSpectrum};
use super::roughness::{Smoothing, median, smoothed_rms_m};
use crate::drift::{LaggedDriftParams, lagged_drift};

/// One rotation (or pass) as the tail measures read it.
#[derive(Debug, Clone, Copy)]
pub struct TailInput<'a> {
    pub rotation: u32,
    /// Bed heights on an even grid round the track, metres.
    pub heights_m: &'a [f64],
    /// The wheel's track positions and contact flags (may be empty).
    pub wheel_x_m: &'a [f64],
    pub wheel_in_contact: &'a [bool],
    /// Which wheel samples are measurements (empty: all).
    pub wheel_valid: &'a [bool],
}

/// The tail's measures.
#[derive(Debug, Clone, PartialEq)]
pub struct TailMeasures {
    /// First and last rotation of the tail.
    pub first_rotation: u32,
    pub last_rotation: u32,
    /// Median over the tail of each rotation's smoothed rms, metres.
    pub smoothed_rms_m: Option<f64>,
    /// The long modes of the tail's mean spectrum.
    pub long_modes: Option<LongModes>,
    /// Lagged cross-correlation drift over the tail, metres per rotation.
    pub drift_m_per_rotation: Option<f64>,
    /// The wheel's flights that took off in the tail.
    pub flights: Option<FlightSummary>,
}

/// The measures over the last `tail_fraction` (in (0, 1]) of `rotations`.
/// `crater_m` is the track masked at either end of a periodic box in the
/// drift (a DEM wheel's landing crater; 0 for a rig's track). `None`
/// without rotations.
pub fn tail_measures(
    rotations: &[TailInput<'_>],
    circumference_m: f64,
    tail_fraction: f64,
    crater_m: f64,
) -> Option<TailMeasures> {
    let n = rotations.len();
    let take = ((n as f64 * tail_fraction).ceil() as usize).clamp(1, n.max(1));
    let tail = rotations.get(n.checked_sub(take)?..)?;
    let (first, last) = (tail.first()?.rotation, tail.last()?.rotation);
    let smoothing = Smoothing::default();
    let mut rms: Vec<f64> = tail
        .iter()
        .filter_map(|r| smoothed_rms_m(r.heights_m, circumference_m, &smoothing))
        .collect();
    let smoothed_rms = median(&mut rms);
    let heights: Vec<&[f64]> = tail.iter().map(|r| r.heights_m).collect();
    let long_modes = ModeSpectrum::of_passes(&heights, circumference_m, &smoothing)
        .and_then(|s| s.long_modes(&ModeParams::default()));
    let drift = lagged_drift(
        &heights,
        circumference_m,
        &LaggedDriftParams {
            crater_m,
            ..LaggedDriftParams::default()
        },
    )
    .map(|d| d.drift_m_per_pass);
    // The whole session's wheel track, measured samples only, so that a
    // flight that took off before the tail and one running on from it are
    // seen whole.
    let (mut pass, mut x, mut contact) = (Vec::new(), Vec::new(), Vec::new());
    for r in rotations {
        for i in 0..r.wheel_x_m.len().min(r.wheel_in_contact.len()) {
            if r.wheel_valid.get(i).copied().unwrap_or(true) {
                pass.push(r.rotation);
                x.push(r.wheel_x_m[i]);
                contact.push(r.wheel_in_contact[i]);
            }
        }
    }
    let flights = (!x.is_empty())
        .then(|| wheel_flights(&pass, &x, &contact, circumference_m))
        .flatten()
        .and_then(|f| flight_summary(&f, first, last));
    Some(TailMeasures {
        first_rotation: first,
        last_rotation: last,
        smoothed_rms_m: smoothed_rms,
        long_modes,
        drift_m_per_rotation: drift,
        flights,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drifting_sinusoid_gives_its_mode_drift_and_rms() {
        let (n, c) = (512usize, 3.0f64);
        let k = 8.0; // eight wavelengths of 0.375 m
        let a = 2e-3;
        let drift = 0.01; // m per rotation
        let beds: Vec<Vec<f64>> = (0..20)
            .map(|r| {
                (0..n)
                    .map(|i| {
                        let x = i as f64 * c / n as f64 - drift * f64::from(r);
                        let phase = std::f64::consts::TAU * x / c;
                        // A weaker long undulation so that the
                        // correlation has one peak, not eight.
                        a * (k * phase).sin() + 0.3 * a * (phase + 0.4).sin()
                    })
                    .collect()
            })
            .collect();
        let input: Vec<TailInput<'_>> = beds
            .iter()
            .enumerate()
            .map(|(r, h)| TailInput {
                rotation: r as u32,
                heights_m: h,
                wheel_x_m: &[],
                wheel_in_contact: &[],
                wheel_valid: &[],
            })
            .collect();
        let m = tail_measures(&input, c, 0.5, 0.0).expect("measures");
        assert_eq!((m.first_rotation, m.last_rotation), (10, 19));
        let modes = m.long_modes.expect("modes");
        assert!(
            (modes.strongest.wavelength_m - 0.375).abs() < 1e-9,
            "{modes:?}"
        );
        let d = m.drift_m_per_rotation.expect("drift");
        assert!((d - drift).abs() < 5e-4, "{d}");
        // A 40 mm running mean keeps most of a 0.375 m sinusoid's rms.
        let rms = m.smoothed_rms_m.expect("rms");
        let full = a * (1.0f64 + 0.09).sqrt() / 2f64.sqrt();
        assert!(rms > 0.9 * full && rms < full, "{rms}");
        assert!(m.flights.is_none());
    }

    #[test]
    fn no_rotations_no_measures() {
        assert!(tail_measures(&[], 1.0, 0.25, 0.0).is_none());
    }
}
