//! The square body: a non-rotating square with sides along x and y (the
//! paper's square "wheel"), against disks.
//!
//! A square of half-side `h` is stored like a disk of its circumscribed
//! radius `R = h sqrt(2)`: the neighbour search lists every grain within
//! `r + R + skin` of its centre, as for the disk wheel, so it needs no code
//! of its own. Only the contact geometry differs. For a grain of radius `r`
//! whose centre lies at `u` from the square's centre:
//!
//! - outside the square, the closest point is `q = clamp(u, -h, h)` (a
//!   face or a corner), the distance `s = |u - q|` and the outward normal
//!   `m = (u - q) / s`;
//! - inside (or on the boundary), the closest face is the one with the
//!   smallest depth `h - |u_x|` or `h - |u_y|` (ties go to the horizontal
//!   faces), `s = -depth` and `m` that face's outward normal; so a grain
//!   pushed into the square is pushed out through its nearest face, never
//!   left with an undefined direction.
//!
//! The overlap is `r - s`. The engine's disk-disk force code is reused
//! unchanged by standing a virtual disk of radius `R` at `-(s + R) m` from
//! the grain's centre (a distance always > 0, since `s >= -h > -R`): then
//! `r + R - (s + R) = r - s` is the overlap and `-m` the pair normal, so
//! the same spring-dashpot (with the pair's reduced mass), Coulomb cap and
//! tangential history apply as to every other pair. The tangential term `r_j omega_j` of the square is
//! zero because its angular velocity is held at zero, so the contact
//! point's velocity is the square's translation, as it must be for a body
//! that does not rotate.

/// Signed distance `s` from a square of half-side `half` centred at the
/// origin to the point `(ux, uy)`, and the outward normal `(m_x, m_y)` (see
/// the module docs): `(s, m_x, m_y)`.
#[inline]
pub(crate) fn signed_distance(ux: f64, uy: f64, half: f64) -> (f64, f64, f64) {
    let (ax, ay) = (ux.abs(), uy.abs());
    if ax > half || ay > half {
        let (ex, ey) = ((ax - half).max(0.0), (ay - half).max(0.0));
        let s = ex.hypot(ey);
        (s, ex.copysign(ux) / s, ey.copysign(uy) / s)
    } else {
        let (dx, dy) = (half - ax, half - ay);
        // Compared, not copysign: a centre at u = -0.0 goes out through
        // the top (or right) face like one at +0.0.
        let sign = |v: f64| if v >= 0.0 { 1.0 } else { -1.0 };
        if dy <= dx {
            (-dy, 0.0, sign(uy))
        } else {
            (-dx, sign(ux), 0.0)
        }
    }
}

/// Offset from a disk's centre to the virtual disk (radius `rc`, the
/// square's circumscribed radius) that stands in for the square; `(ux, uy)`
/// is the disk's centre relative to the square's.
#[inline]
pub(crate) fn stand_in_offset(ux: f64, uy: f64, half: f64, rc: f64) -> (f64, f64) {
    let (s, mx, my) = signed_distance(ux, uy, half);
    let d = s + rc;
    (-mx * d, -my * d)
}

/// The centre offset `(dx, dy)` from body `i` to body `j` as the disk-disk
/// force code must see it: unchanged for two disks; when one of them is a
/// square (half-side `hi` or `hj` > 0, circumscribed radius `ri` or `rj`),
/// the offset to (or from) its stand-in disk. Two squares never form a
/// pair (the engine refuses a second square).
#[inline]
pub(crate) fn pair_offset(dx: f64, dy: f64, hi: f64, hj: f64, ri: f64, rj: f64) -> (f64, f64) {
    if hj > 0.0 {
        // The disk i sits at -d from the square j.
        stand_in_offset(-dx, -dy, hj, rj)
    } else if hi > 0.0 {
        // The disk j sits at d from the square i.
        let (ox, oy) = stand_in_offset(dx, dy, hi, ri);
        (-ox, -oy)
    } else {
        (dx, dy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_corners_and_the_inside() {
        let h = 1.0;
        // Above the top face.
        let (s, mx, my) = signed_distance(0.3, 1.5, h);
        assert!((s - 0.5).abs() < 1e-15 && mx == 0.0 && my == 1.0);
        // Left of the left face.
        let (s, mx, my) = signed_distance(-1.25, -0.2, h);
        assert!((s - 0.25).abs() < 1e-15 && mx == -1.0 && my == 0.0);
        // Beyond the corner (1, -1): along the diagonal.
        let (s, mx, my) = signed_distance(1.3, -1.4, h);
        assert!((s - 0.3_f64.hypot(0.4)).abs() < 1e-15);
        assert!((mx - 0.6).abs() < 1e-15 && (my + 0.8).abs() < 1e-15);
        // Inside, nearest the right face.
        let (s, mx, my) = signed_distance(0.9, 0.2, h);
        assert!((s + 0.1).abs() < 1e-15 && mx == 1.0 && my == 0.0);
        // At the centre: out through the top (ties go to horizontal faces).
        assert_eq!(signed_distance(0.0, 0.0, h), (-1.0, 0.0, 1.0));
        // On the bottom face.
        assert_eq!(signed_distance(0.2, -1.0, h), (0.0, 0.0, -1.0));
    }

    #[test]
    fn the_stand_in_disk_gives_the_overlap_and_normal() {
        let (h, r) = (1.0, 0.2);
        let rc = h * std::f64::consts::SQRT_2;
        for (ux, uy) in [
            (0.3, 1.1),
            (1.1, 1.1),
            (-1.05, 0.5),
            (0.0, 0.5),
            (0.1, -0.95),
        ] {
            let (s, mx, my) = signed_distance(ux, uy, h);
            // Square j, disk i at u: the offset from i to j's stand-in.
            let (dx, dy) = pair_offset(-ux, -uy, 0.0, h, r, rc);
            let d = dx.hypot(dy);
            assert!(
                ((r + rc - d) - (r - s)).abs() < 1e-14,
                "overlap at {ux},{uy}"
            );
            assert!((dx / d + mx).abs() < 1e-14 && (dy / d + my).abs() < 1e-14);
            // The same pair with the square first.
            let (ex, ey) = pair_offset(ux, uy, h, 0.0, rc, r);
            assert!((ex + dx).abs() < 1e-14 && (ey + dy).abs() < 1e-14);
        }
        // Two disks: untouched.
        assert_eq!(pair_offset(0.3, -0.4, 0.0, 0.0, 1.0, 1.0), (0.3, -0.4));
    }
}
