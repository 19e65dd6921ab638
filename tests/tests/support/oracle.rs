//! Independent references the library's answers are checked against. They are
//! written here on purpose rather than taken from the library: an oracle that
//! shares the code under test cannot catch its mistakes.

use glam::DVec3;

/// Möller–Trumbore in f64: `(t, u, v)` where the line `o + t·d` meets the
/// triangle, for either sign of `t` (callers pick the interval); `None` when `d`
/// is parallel to the triangle's plane (or the triangle is degenerate) or the line
/// passes outside it. Edges and vertices count as inside.
pub fn moller_trumbore_f64(tri: &[DVec3; 3], o: DVec3, d: DVec3) -> Option<(f64, f64, f64)> {
    let [a, b, c] = *tri;
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0).then_some((t, u, v))
}

/// The closest point of a triangle to `p` by Ericson's region test ("Real-Time
/// Collision Detection", 5.1.5), in f64: the squared distance and the point.
/// Degenerate triangles fall through to their edges.
pub fn closest_point_f64(tri: &[DVec3; 3], p: DVec3) -> (f64, DVec3) {
    let [a, b, c] = *tri;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let segment = |s: DVec3, e: DVec3| {
        let d = e - s;
        let len2 = d.length_squared();
        let t = if len2 > 0.0 {
            ((p - s).dot(d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        s + t * d
    };
    let n = ab.cross(ac);
    let point = if n.length_squared() == 0.0 {
        [segment(a, b), segment(b, c), segment(c, a)]
            .into_iter()
            .min_by(|x, y| x.distance_squared(p).total_cmp(&y.distance_squared(p)))
            .unwrap()
    } else {
        let (d1, d2) = (ab.dot(ap), ac.dot(ap));
        let bp = p - b;
        let (d3, d4) = (ab.dot(bp), ac.dot(bp));
        let cp = p - c;
        let (d5, d6) = (ab.dot(cp), ac.dot(cp));
        let (va, vb, vc) = (d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2);
        if d1 <= 0.0 && d2 <= 0.0 {
            a
        } else if d3 >= 0.0 && d4 <= d3 {
            b
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            a + ab * (d1 / (d1 - d3))
        } else if d6 >= 0.0 && d5 <= d6 {
            c
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            a + ac * (d2 / (d2 - d6))
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
        } else {
            let denom = 1.0 / (va + vb + vc);
            a + ab * (vb * denom) + ac * (vc * denom)
        }
    };
    (point.distance_squared(p), point)
}

/// The signed solid angle of a triangle seen from `q` over 4π, by the spherical
/// excess (Girard: the angles of the spherical triangle minus π), positive when
/// `q` is behind the counter-clockwise side.
pub fn winding_f64(tri: &[DVec3; 3], q: DVec3) -> f64 {
    let [a, b, c] = tri.map(|v| (v - q).normalize());
    let det = a.dot(b.cross(c));
    if det == 0.0 || !det.is_finite() {
        return 0.0;
    }
    let corner = |x: DVec3, y: DVec3, z: DVec3| {
        let (n1, n2) = (x.cross(y).normalize(), x.cross(z).normalize());
        n1.dot(n2).clamp(-1.0, 1.0).acos()
    };
    let excess = corner(a, b, c) + corner(b, c, a) + corner(c, a, b) - std::f64::consts::PI;
    excess.copysign(det) / (4.0 * std::f64::consts::PI)
}
