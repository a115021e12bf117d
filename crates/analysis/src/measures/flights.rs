//! The wheel's flights: where it leaves the bed and how far it flies.
//!
//! The paper's saturated wheel flies ballistically from crest to crest,
//! so the length of its flights is set against the wavelength. A flight
//! is a stretch of consecutive samples out of contact; its length runs
//! along the track from the last sample in contact before it to the first
//! in contact after it.
//!
//! The track is one recording in time order, and a pass boundary is only
//! where the box (or the trigger) happens to wrap: a flight that crosses
//! from one pass into the next is one flight, taken off in the first.
//! Only a break in the recording (a pass number that does not follow on)
//! or its start or end cuts a flight, and a cut flight (its take-off or
//! its landing not seen) is counted apart and left out of the lengths.

use super::roughness::median;

/// One flight of the wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flight {
    /// The pass of its first airborne sample.
    pub pass: u32,
    /// Track position where it left the bed (the last sample in contact
    /// before it; the first airborne sample for a flight cut at its
    /// start), metres.
    pub takeoff_x_m: f64,
    /// Distance along the track from take-off to landing, metres.
    pub length_m: f64,
    /// Its take-off or landing lies outside the recording (or across a
    /// break in it): `length_m` is then a lower bound.
    pub cut: bool,
}

/// The flights of a wheel track: samples in time order, each with its
/// pass number, track position `x_m` in `[0, C)` (any wrap of the
/// periodic track is undone sample to sample, as the shorter way round)
/// and contact flag. Consecutive samples of the same pass or of the next
/// pass are contiguous track. `None` when the slices differ in length, a
/// position is not finite, or the circumference is not finite and
/// positive.
pub fn wheel_flights(
    pass: &[u32],
    x_m: &[f64],
    in_contact: &[bool],
    circumference_m: f64,
) -> Option<Vec<Flight>> {
    let n = pass.len();
    if x_m.len() != n
        || in_contact.len() != n
        || !(circumference_m > 0.0 && circumference_m.is_finite())
        || x_m.iter().any(|x| !x.is_finite())
    {
        return None;
    }
    let c = circumference_m;
    let step = |j: usize| {
        let d = (x_m[j + 1] - x_m[j]).rem_euclid(c);
        if d > 0.5 * c { d - c } else { d }
    };
    let length = |from: usize, to: usize| (from..to).map(step).sum::<f64>();
    let mut out = Vec::new();
    // (index of take-off sample, pass, take-off seen)
    let mut flying: Option<(usize, u32, bool)> = None;
    let mut last_contact: Option<usize> = None;
    for i in 0..n {
        if i > 0 && !(pass[i] == pass[i - 1] || Some(pass[i]) == pass[i - 1].checked_add(1)) {
            if let Some((from, p, _)) = flying.take() {
                out.push(Flight {
                    pass: p,
                    takeoff_x_m: x_m[from],
                    length_m: length(from, i - 1),
                    cut: true,
                });
            }
            last_contact = None;
        }
        match (in_contact[i], flying) {
            (false, None) => {
                flying = Some(match last_contact {
                    Some(j) => (j, pass[i], true),
                    None => (i, pass[i], false),
                });
            }
            (true, Some((from, p, seen))) => {
                out.push(Flight {
                    pass: p,
                    takeoff_x_m: x_m[from],
                    length_m: length(from, i),
                    cut: !seen,
                });
                flying = None;
                last_contact = Some(i);
            }
            (true, None) => last_contact = Some(i),
            (false, Some(_)) => {}
        }
    }
    if let Some((from, p, _)) = flying {
        out.push(Flight {
            pass: p,
            takeoff_x_m: x_m[from],
            length_m: length(from, n - 1),
            cut: true,
        });
    }
    Some(out)
}

/// The flights taken off in a window of passes, from [`flight_summary`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightSummary {
    /// Whole flights (take-off and landing seen) taken off in the window.
    pub flights: usize,
    /// Cut flights in the window, left out of everything else here.
    pub cut_flights: usize,
    /// Whole flights per pass of the window.
    pub takeoffs_per_pass: f64,
    /// Mean flight length, metres; `None` without a flight.
    pub mean_m: Option<f64>,
    /// Median flight length, metres.
    pub median_m: Option<f64>,
    /// Length-weighted mean `sum l^2 / sum l`, metres: the length of the
    /// flight a point of the track most likely lies under, which many
    /// short hops do not drag down as they drag the mean. `None` without a
    /// flight or when all lengths are 0.
    pub weighted_mean_m: Option<f64>,
}

/// Summary of the flights taken off in passes `first_pass..=last_pass`.
/// `None` when `last_pass < first_pass`.
pub fn flight_summary(
    flights: &[Flight],
    first_pass: u32,
    last_pass: u32,
) -> Option<FlightSummary> {
    if last_pass < first_pass {
        return None;
    }
    let inside = |f: &&Flight| (first_pass..=last_pass).contains(&f.pass);
    let mut l: Vec<f64> = flights
        .iter()
        .filter(inside)
        .filter(|f| !f.cut)
        .map(|f| f.length_m)
        .collect();
    let cut_flights = flights.iter().filter(inside).filter(|f| f.cut).count();
    let passes = f64::from(last_pass - first_pass) + 1.0;
    let sum: f64 = l.iter().sum();
    let sum2: f64 = l.iter().map(|x| x * x).sum();
    let count = l.len();
    Some(FlightSummary {
        flights: count,
        cut_flights,
        takeoffs_per_pass: count as f64 / passes,
        mean_m: (count > 0).then(|| sum / count as f64),
        median_m: median(&mut l),
        weighted_mean_m: (sum > 0.0).then(|| sum2 / sum),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// Three passes of 300 samples, 10 mm apart, on a 3 m track; airborne
    /// where `air(pass, sample)`.
    fn track(air: impl Fn(u32, usize) -> bool) -> (Vec<u32>, Vec<f64>, Vec<bool>) {
        let (mut p, mut x, mut c) = (vec![], vec![], vec![]);
        for pass in 0..3u32 {
            for i in 0..300 {
                p.push(pass);
                x.push(0.01 * i as f64);
                c.push(!air(pass, i));
            }
        }
        (p, x, c)
    }

    #[test]
    fn known_flights_including_one_across_a_pass_boundary() {
        let (p, x, c) = track(|pass, i| match pass {
            0 => (50..70).contains(&i) || i >= 280,
            1 => i < 10 || i == 150,
            _ => i >= 290,
        });
        let f = wheel_flights(&p, &x, &c, 3.0).unwrap();
        let got: Vec<(u32, f64, bool)> = f
            .iter()
            .map(|f| (f.pass, (f.length_m * 1e6).round() / 1e6, f.cut))
            .collect();
        // 0.49 -> 0.70; 2.79 -> 0.10 across the wrap (one flight, not two);
        // 1.49 -> 1.51; 2.89 -> still in the air at the end (2.99).
        assert_eq!(
            got,
            vec![
                (0, 0.21, false),
                (0, 0.31, false),
                (1, 0.02, false),
                (2, 0.1, true)
            ]
        );
        assert!((f[1].takeoff_x_m - 2.79).abs() < 1e-12);
        let s = flight_summary(&f, 0, 2).unwrap();
        assert_eq!((s.flights, s.cut_flights), (3, 1));
        assert!((s.takeoffs_per_pass - 1.0).abs() < 1e-12);
        assert!((s.mean_m.unwrap() - 0.18).abs() < 1e-9);
        assert!((s.median_m.unwrap() - 0.21).abs() < 1e-9);
        let w = (0.21f64.powi(2) + 0.31f64.powi(2) + 0.02f64.powi(2)) / 0.54;
        assert!((s.weighted_mean_m.unwrap() - w).abs() < 1e-9);
        let s0 = flight_summary(&f, 0, 0).unwrap();
        assert_eq!(s0.flights, 2);
        assert!((s0.takeoffs_per_pass - 2.0).abs() < 1e-12);
        let s2 = flight_summary(&f, 2, 2).unwrap();
        assert_eq!((s2.flights, s2.cut_flights, s2.mean_m), (0, 1, None));
        assert!(flight_summary(&f, 2, 1).is_none());
    }

    #[test]
    fn a_break_in_the_recording_cuts_a_flight() {
        let (mut p, x, c) = track(|pass, i| (pass == 0 && i >= 290) || (pass == 1 && i < 5));
        // pass 1 is missing: the samples after pass 0 are pass 2's
        p.iter_mut().filter(|q| **q >= 1).for_each(|q| *q += 1);
        let f = wheel_flights(&p, &x, &c, 3.0).unwrap();
        assert_eq!(f.len(), 2);
        assert!(f.iter().all(|f| f.cut));
        assert_eq!((f[0].pass, f[1].pass), (0, 2));
        assert!(wheel_flights(&p, &x[1..], &c, 3.0).is_none());
        assert!(wheel_flights(&p, &x, &c, f64::NAN).is_none());
    }
}
