//! The signed solid angle of a triangle seen from a point (Van Oosterom and
//! Strackee 1983), the term of the generalized winding number (Jacobson, Kavan
//! and Sorkine-Hornung 2013): `w(q) = Σ Ω_t(q) / 4π`.
//!
//! The sign follows the triangle's front side: a point behind a counter-clockwise
//! triangle (on the side its normal `(B-A)×(C-A)` points away from) sees a
//! positive angle, so a closed mesh with outward-facing triangles has winding
//! number 1 inside and 0 outside.

use glam::DVec3;

/// `Ω / 4π` for the triangle `a, b, c` seen from `q`, in f64: in `[-1/2, 1/2]`,
/// 0 for a degenerate triangle or a point in the triangle's plane.
#[inline]
pub fn winding(q: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (a, b, c) = (a - q, b - q, c - q);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    if det == 0.0 {
        // In the plane (or on the triangle): no angle.
        return 0.0;
    }
    det.atan2(den) / (2.0 * std::f64::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_tetrahedron_winds_once_around_its_inside() {
        let p = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        // Counter-clockwise seen from outside.
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let w = |q: DVec3| -> f64 {
            faces
                .iter()
                .map(|f| winding(q, p[f[0]], p[f[1]], p[f[2]]))
                .sum()
        };
        assert!((w(DVec3::splat(0.1)) - 1.0).abs() < 1e-12);
        assert!(w(DVec3::splat(2.0)).abs() < 1e-12);
        assert!(w(DVec3::new(-0.5, 0.2, 0.1)).abs() < 1e-12);
    }
}
