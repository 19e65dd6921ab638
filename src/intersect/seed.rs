//! The seed method (the ray-plane intersection and barycentric coordinates of the
//! document raypick grew from; docs/kernels.md writes it out), kept as the
//! reference kernel: intersect the triangle's plane, then compute the barycentric
//! coordinates of the hit point in the frame (A; AB, AC) and test them.
//!
//! It is exact enough away from edges and is what every other kernel is checked
//! against there. On shared edges it can leave cracks (the inside test is done on
//! rounded coordinates), which is why it is not the default.

use super::{Kernel, TriangleHit};
use glam::Vec3;

#[derive(Clone, Copy, Debug, Default)]
pub struct Seed;

#[derive(Clone, Copy, Debug)]
pub struct SeedRay {
    origin: Vec3,
    direction: Vec3,
}

impl Kernel for Seed {
    type Prepared = SeedRay;

    fn prepare(&self, origin: Vec3, direction: Vec3) -> SeedRay {
        SeedRay { origin, direction }
    }

    #[inline]
    fn intersect(r: &SeedRay, tri: &[Vec3; 3], tmin: f32, tmax: f32) -> Option<TriangleHit> {
        let [a, b, c] = *tri;
        let ab = b - a;
        let ac = c - a;
        // Step 1: the plane normal, in the document's order (AC × AB).
        let n = ac.cross(ab).normalize_or_zero();
        // Step 2: parallel rays (and degenerate triangles, n = 0) never hit.
        let nr = n.dot(r.direction);
        if nr == 0.0 || !nr.is_finite() {
            return None;
        }
        // Step 3: distance along the ray to the plane.
        let t = n.dot(a - r.origin) / nr;
        if !(t >= tmin && t <= tmax) {
            return None;
        }
        let s = r.origin + t * r.direction;
        // Step 4: barycentrics of S in the frame (A; AB, AC).
        let as_ = s - a;
        let (d00, d01, d11) = (ab.dot(ab), ab.dot(ac), ac.dot(ac));
        let (d20, d21) = (ab.dot(as_), ac.dot(as_));
        let den = d00 * d11 - d01 * d01;
        if den == 0.0 || !den.is_finite() {
            return None;
        }
        let u = (d11 * d20 - d01 * d21) / den;
        let v = (d00 * d21 - d01 * d20) / den;
        // Step 5: the inside test, boundaries included.
        (u >= 0.0 && v >= 0.0 && u + v <= 1.0).then_some(TriangleHit { t, u, v })
    }
}
