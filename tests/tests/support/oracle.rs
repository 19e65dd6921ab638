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
