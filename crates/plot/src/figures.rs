//! The paper's line figures built from plain data: the bed and wheel over
//! one rotation (Fig. 2), ripple count and amplitude against rotation
//! (Fig. 4a), drift against ripple count (Fig. 4b), and across sessions the
//! bifurcation diagram and the scaling collapse.

use plotters::style::RGBColor;

use crate::chart::{Axis, Band, Marker, Rule, Series, XyChart};
use crate::{Error, Result};

const BED: RGBColor = RGBColor(0x8c, 0x56, 0x4b);
const WHEEL: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
const AIRBORNE: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const MERGE: RGBColor = RGBColor(0xd6, 0x27, 0x28);
const GREY: RGBColor = RGBColor(0x60, 0x60, 0x60);

/// The wheel over one rotation: position on the track, height of its
/// lowest point, and whether it touches the bed (parallel slices); and
/// which samples are measurements (empty: all), so that a sensor at its
/// rail is left out rather than drawn as a flight.
#[derive(Debug, Clone, Copy)]
pub struct WheelPath<'a> {
    pub x_m: &'a [f64],
    pub z_m: &'a [f64],
    pub in_contact: &'a [bool],
    pub valid: &'a [bool],
}

/// Fig. 2: the bed profile of one rotation and, when the session has one,
/// the wheel's trajectory over it, airborne stretches in red on a shaded
/// background. Positions in metres, heights in millimetres. The wheel's
/// line is broken where its position wraps round the track.
pub fn profile_and_wheel(
    title: &str,
    bed_x_m: &[f64],
    bed_height_m: &[f64],
    wheel: Option<WheelPath<'_>>,
) -> Result<XyChart> {
    if bed_x_m.is_empty() || bed_x_m.len() != bed_height_m.len() {
        return Err(Error::NoData(format!(
            "{title}: the bed profile is empty or its columns differ in length"
        )));
    }
    let mut c = XyChart::new(
        title,
        Axis::linear("position along the track x (m)"),
        Axis::linear("height (mm)"),
    );
    c.series.push(
        Series::line(
            "bed profile",
            bed_x_m
                .iter()
                .zip(bed_height_m)
                .map(|(&x, &h)| (x, h * 1e3))
                .collect(),
        )
        .colour(BED),
    );
    if let Some(w) = wheel.filter(|w| !w.x_m.is_empty()) {
        let n = w.x_m.len().min(w.z_m.len()).min(w.in_contact.len());
        let point = |i: usize| (w.x_m[i], w.z_m[i] * 1e3);
        let mut contact = Vec::with_capacity(n);
        let mut air = Vec::with_capacity(n);
        let valid = |i: usize| w.valid.get(i).copied().unwrap_or(true);
        for i in 0..n {
            if !valid(i) {
                // Not a measurement: a break in both lines.
                contact.push((f64::NAN, f64::NAN));
                air.push((f64::NAN, f64::NAN));
                continue;
            }
            let wrapped = i > 0 && w.x_m[i] < w.x_m[i - 1];
            if wrapped {
                contact.push((f64::NAN, f64::NAN));
                air.push((f64::NAN, f64::NAN));
            }
            // An airborne stretch is drawn from the last contact before it
            // to the first after it, so it joins the contact line.
            let airborne_here = !w.in_contact[i]
                || (i > 0 && !w.in_contact[i - 1] && !wrapped)
                || (i + 1 < n && !w.in_contact[i + 1] && w.x_m[i + 1] >= w.x_m[i]);
            contact.push(if w.in_contact[i] {
                point(i)
            } else {
                (f64::NAN, f64::NAN)
            });
            air.push(if airborne_here {
                point(i)
            } else {
                (f64::NAN, f64::NAN)
            });
        }
        // Shade each airborne stretch (one legend entry for all).
        let mut start: Option<f64> = None;
        for i in 0..n {
            if !valid(i) {
                // An airborne stretch ends where the measurements stop.
                if let Some(s) = start.take() {
                    c.bands.push(Band {
                        x0: s,
                        x1: w.x_m[i],
                        label: None,
                        colour: AIRBORNE,
                    });
                }
                continue;
            }
            match (start, w.in_contact[i]) {
                (None, false) => start = Some(w.x_m[i]),
                (Some(s), true) => {
                    c.bands.push(Band {
                        x0: s,
                        x1: w.x_m[i],
                        label: None,
                        colour: AIRBORNE,
                    });
                    start = None;
                }
                _ => {}
            }
            if i + 1 < n
                && w.x_m[i + 1] < w.x_m[i]
                && let Some(s) = start.take()
            {
                // Airborne across the wrap: close here, reopen at the start.
                c.bands.push(Band {
                    x0: s,
                    x1: w.x_m[i],
                    label: None,
                    colour: AIRBORNE,
                });
                start = Some(w.x_m[i + 1]);
            }
        }
        if let (Some(s), Some(&last)) = (start, w.x_m[..n].last()) {
            c.bands.push(Band {
                x0: s,
                x1: last,
                label: None,
                colour: AIRBORNE,
            });
        }
        let measured = (0..n).filter(|&i| valid(i)).count();
        let airborne_fraction = (0..n).filter(|&i| valid(i) && !w.in_contact[i]).count() as f64
            / measured.max(1) as f64;
        if let Some(b) = c.bands.first_mut() {
            b.label = Some(format!(
                "airborne ({:.0} % of samples)",
                100.0 * airborne_fraction
            ));
        }
        c.series
            .push(Series::line("wheel, lowest point, on the bed", contact).colour(WHEEL));
        c.series.push(
            Series::line("wheel in the air", air)
                .colour(AIRBORNE)
                .width(3),
        );
    }
    Ok(c)
}

/// Per-rotation values for Fig. 4a.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationPoint {
    pub rotation: u32,
    pub ripple_count: Option<u32>,
    pub amplitude_m: Option<f64>,
}

/// A coarsening event: two ripples merging (or one splitting).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CountChange {
    pub rotation: u32,
    pub count_before: u32,
    pub count_after: u32,
}

/// Fig. 4a: ripple count (left axis) and amplitude in mm (right axis)
/// against rotation, merges marked at their rotation with the counts
/// before and after, the onset as a vertical line.
pub fn ripple_evolution(
    title: &str,
    points: &[RotationPoint],
    merges: &[CountChange],
    onset_rotation: Option<u32>,
) -> Result<XyChart> {
    let count: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            (
                p.rotation as f64,
                p.ripple_count.map_or(f64::NAN, f64::from),
            )
        })
        .collect();
    let amp: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            (
                p.rotation as f64,
                p.amplitude_m.map_or(f64::NAN, |a| a * 1e3),
            )
        })
        .collect();
    if !count.iter().chain(&amp).any(|p| p.1.is_finite()) {
        return Err(Error::NoData(format!(
            "{title}: no rotation has a ripple count or an amplitude (no pattern detected)"
        )));
    }
    let mut c = XyChart::new(
        title,
        Axis::count("rotation"),
        Axis::count("number of ripples"),
    );
    c.y2 = Some(Axis::linear("amplitude (mm)"));
    c.series.push(
        Series::line("number of ripples", count)
            .marker(Marker::Circle)
            .colour(WHEEL),
    );
    c.series.push(
        Series::line("amplitude (right axis)", amp)
            .colour(RGBColor(0x2c, 0xa0, 0x2c))
            .dashed()
            .right(),
    );
    if !merges.is_empty() {
        let labels = if merges.len() <= 12 {
            merges
                .iter()
                .map(|m| format!("{}\u{2192}{}", m.count_before, m.count_after))
                .collect()
        } else {
            Vec::new()
        };
        c.series.push(
            Series::markers(
                format!("merge ({})", merges.len()),
                merges
                    .iter()
                    .map(|m| (m.rotation as f64, m.count_after as f64))
                    .collect(),
                Marker::Cross,
            )
            .colour(MERGE)
            .labelled(labels),
        );
    }
    if let Some(r) = onset_rotation {
        c.rules.push(Rule::vertical(
            r as f64,
            format!("onset (rotation {r})"),
            GREY,
        ));
    }
    Ok(c)
}

/// Fig. 4b: drift per rotation (mm) against the number of ripples, one
/// point per rotation, and the mean at each count.
pub fn drift_against_count(title: &str, points: &[(u32, f64)]) -> Result<XyChart> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.1.is_finite())
        .map(|&(n, d)| (n as f64, d * 1e3))
        .collect();
    if pts.is_empty() {
        return Err(Error::NoData(format!(
            "{title}: no rotation has both a ripple count and a drift"
        )));
    }
    let mut counts: Vec<u32> = points.iter().map(|p| p.0).collect();
    counts.sort_unstable();
    counts.dedup();
    let means: Vec<(f64, f64)> = counts
        .iter()
        .filter_map(|&n| {
            let v: Vec<f64> = pts
                .iter()
                .filter(|p| p.0 == n as f64)
                .map(|p| p.1)
                .collect();
            (!v.is_empty()).then(|| (n as f64, v.iter().sum::<f64>() / v.len() as f64))
        })
        .collect();
    let mut c = XyChart::new(
        title,
        Axis::count("number of ripples"),
        Axis::linear("drift (mm per rotation)"),
    );
    c.series.push(
        Series::markers("one rotation", pts, Marker::Circle).colour(RGBColor(0x9e, 0xc3, 0xe6)),
    );
    c.series.push(
        Series::line("mean at each count", means)
            .marker(Marker::Square)
            .colour(WHEEL),
    );
    Ok(c)
}

/// One session of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    pub label: String,
    pub speed_m_s: f64,
    pub saturated_amplitude_m: Option<f64>,
    pub froude: Option<f64>,
    pub scaled_wavelength: Option<f64>,
}

/// The fitted onset `A^2 = b + a max(0, v - v_c)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Onset {
    pub v_c_m_s: f64,
    pub uncertainty_m_s: f64,
    pub slope_m2_per_m_s: f64,
    pub baseline_m2: f64,
}

/// The bifurcation diagram: saturated amplitude (mm) against speed, with
/// the fitted critical speed, its one-sigma band and the fitted curve.
pub fn bifurcation(title: &str, points: &[SweepPoint], onset: Option<Onset>) -> Result<XyChart> {
    let pts: Vec<&SweepPoint> = points
        .iter()
        .filter(|p| p.speed_m_s.is_finite() && p.saturated_amplitude_m.is_some())
        .collect();
    if pts.is_empty() {
        return Err(Error::NoData(format!(
            "{title}: no session has both a speed and a saturated amplitude"
        )));
    }
    // Amplitude from zero: below v_c the saturated amplitude vanishes.
    let top = pts
        .iter()
        .filter_map(|p| p.saturated_amplitude_m)
        .fold(0.0, f64::max)
        * 1e3;
    let y = Axis::linear("saturated amplitude A (mm)");
    let mut c = XyChart::new(
        title,
        Axis::linear("speed v (m/s)"),
        if top > 0.0 {
            y.range(0.0, 1.12 * top)
        } else {
            y
        },
    );
    c.series.push(
        Series::markers(
            "sessions",
            pts.iter()
                .map(|p| {
                    (
                        p.speed_m_s,
                        p.saturated_amplitude_m.unwrap_or(f64::NAN) * 1e3,
                    )
                })
                .collect(),
            Marker::Circle,
        )
        .colour(WHEEL)
        .labelled(if pts.len() <= 12 {
            pts.iter().map(|p| p.label.clone()).collect()
        } else {
            Vec::new()
        }),
    );
    if let Some(o) = onset {
        let (lo, hi) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.speed_m_s), a.1.max(p.speed_m_s))
        });
        let curve = (0..=200)
            .map(|i| {
                let v = lo + (hi - lo) * i as f64 / 200.0;
                let a2 = o.baseline_m2 + o.slope_m2_per_m_s * (v - o.v_c_m_s).max(0.0);
                (v, a2.max(0.0).sqrt() * 1e3)
            })
            .collect();
        c.series.push(
            Series::line("fit A\u{b2} = b + a max(0, v - v_c)", curve)
                .colour(GREY)
                .dashed(),
        );
        c.rules.push(Rule::vertical(
            o.v_c_m_s,
            format!("v_c = {:.3} \u{b1} {:.3} m/s", o.v_c_m_s, o.uncertainty_m_s),
            AIRBORNE,
        ));
        c.bands.push(Band {
            x0: o.v_c_m_s - o.uncertainty_m_s,
            x1: o.v_c_m_s + o.uncertainty_m_s,
            label: Some("v_c one sigma".into()),
            colour: AIRBORNE,
        });
    }
    Ok(c)
}

/// The scaling collapse: wavelength over v^2/g against the Froude number,
/// with the mean as a horizontal line (a collapse puts every session on
/// it).
pub fn scaling_collapse(title: &str, points: &[SweepPoint]) -> Result<XyChart> {
    let pts: Vec<(f64, f64, String)> = points
        .iter()
        .filter_map(|p| Some((p.froude?, p.scaled_wavelength?, p.label.clone())))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if pts.is_empty() {
        return Err(Error::NoData(format!(
            "{title}: no session has both a Froude number and a saturated wavelength"
        )));
    }
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len() as f64;
    let mut c = XyChart::new(
        title,
        Axis::linear("Froude number Fr"),
        Axis::linear("wavelength / (v\u{b2}/g)"),
    );
    c.series.push(
        Series::markers(
            "sessions",
            pts.iter().map(|p| (p.0, p.1)).collect(),
            Marker::Square,
        )
        .colour(WHEEL)
        .labelled(if pts.len() <= 12 {
            pts.iter().map(|p| p.2.clone()).collect()
        } else {
            Vec::new()
        }),
    );
    c.rules.push(Rule::horizontal(
        mean,
        format!("mean {}", crate::chart::format_number(mean)),
        GREY,
    ));
    Ok(c)
}

/// One point of a speed-against-accuracy chart: a method or model level
/// (`group`, its legend entry), an optional text beside the point, cost
/// `x` and error `y`.
#[derive(Debug, Clone, PartialEq)]
pub struct LabelledPoint {
    pub group: String,
    pub label: String,
    pub x: f64,
    pub y: f64,
    pub marker: Marker,
}

/// Speed against accuracy: one colour and legend entry per group, points
/// of a group joined in the order given when there are several, labels
/// beside points. The bench charts and the model-hierarchy chart are this
/// with their own axes.
pub fn speed_against_accuracy(title: &str, x: Axis, y: Axis, points: &[LabelledPoint]) -> XyChart {
    let mut groups: Vec<&str> = Vec::new();
    for p in points {
        if !groups.contains(&p.group.as_str()) {
            groups.push(&p.group);
        }
    }
    let mut c = XyChart::new(title, x, y);
    for (i, g) in groups.iter().enumerate() {
        let members: Vec<&LabelledPoint> = points.iter().filter(|p| p.group == *g).collect();
        let mut s = Series::markers(
            *g,
            members.iter().map(|p| (p.x, p.y)).collect(),
            members[0].marker,
        )
        .colour(crate::colormap::palette(i))
        .labelled(members.iter().map(|p| p.label.clone()).collect());
        if members.len() > 1 {
            s = s.with_line();
        }
        c.series.push(s);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chart::Line;

    #[test]
    fn airborne_stretches_are_shaded_and_joined_to_the_contact_line() {
        let x: Vec<f64> = (0..10).map(|i| i as f64 * 0.1).collect();
        let z = vec![0.0; 10];
        let contact = [
            true, true, false, false, true, true, true, false, true, true,
        ];
        let bed_h = vec![0.0; 10];
        let c = profile_and_wheel(
            "t",
            &x,
            &bed_h,
            Some(WheelPath {
                x_m: &x,
                z_m: &z,
                in_contact: &contact,
                valid: &[],
            }),
        )
        .expect("figure");
        assert_eq!(c.bands.len(), 2);
        assert!((c.bands[0].x0 - 0.2).abs() < 1e-12 && (c.bands[0].x1 - 0.4).abs() < 1e-12);
        let air = &c.series[2];
        assert_eq!(air.line, Line::Solid);
        // Points 1..=4 (the contact before, two airborne, the contact after).
        let drawn: Vec<usize> = air
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.0.is_finite())
            .map(|(i, _)| i)
            .collect();
        assert_eq!(drawn, vec![1, 2, 3, 4, 6, 7, 8]);
    }

    #[test]
    fn samples_at_a_rail_are_neither_drawn_nor_airborne() {
        let x: Vec<f64> = (0..10).map(|i| i as f64 * 0.1).collect();
        // Samples 5..8 sat at the ADC rail: a "flight" of 175 mm.
        let z: Vec<f64> = (0..10)
            .map(|i| if (5..8).contains(&i) { 0.175 } else { 0.0 })
            .collect();
        let contact: Vec<bool> = (0..10).map(|i| !(5..8).contains(&i)).collect();
        let valid = contact.clone();
        let c = profile_and_wheel(
            "t",
            &x,
            &[0.0; 10],
            Some(WheelPath {
                x_m: &x,
                z_m: &z,
                in_contact: &contact,
                valid: &valid,
            }),
        )
        .expect("figure");
        assert!(c.bands.is_empty(), "{:?}", c.bands);
        let highest = c
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| p.1.is_finite())
            .fold(f64::NEG_INFINITY, |m, p| m.max(p.1));
        assert!(highest < 1.0, "a rail sample drawn at {highest} mm");
    }

    #[test]
    fn empty_inputs_are_named() {
        let e = profile_and_wheel("fig2", &[], &[], None).expect_err("empty");
        assert!(e.to_string().contains("bed profile"), "{e}");
        let e = ripple_evolution(
            "fig4a",
            &[RotationPoint {
                rotation: 0,
                ripple_count: None,
                amplitude_m: None,
            }],
            &[],
            None,
        )
        .expect_err("no data");
        assert!(e.to_string().contains("no pattern"), "{e}");
        assert!(drift_against_count("fig4b", &[(3, f64::NAN)]).is_err());
        assert!(bifurcation("b", &[], None).is_err());
        assert!(scaling_collapse("s", &[]).is_err());
    }
}
