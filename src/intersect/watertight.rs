//! The production kernel: Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2(1), 2013.
//!
//! The ray is turned into the +z axis by a permutation and a shear computed once per
//! ray; the triangle's vertices are translated, sheared and tested with 2D edge
//! functions. Edge functions that come out exactly zero are recomputed in f64, so a
//! ray through a shared edge or vertex is seen by at least one of the triangles that
//! share it: no ray slips through a closed mesh. Both faces are reported.

use super::{Kernel, TriangleHit};
use glam::Vec3;

#[derive(Clone, Copy, Debug, Default)]
pub struct Watertight;

/// Per-ray state: origin, the axis permutation and the shear.
#[derive(Clone, Copy, Debug)]
pub struct ShearedRay {
    origin: Vec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl Kernel for Watertight {
    type Prepared = ShearedRay;

    fn prepare(&self, origin: Vec3, d: Vec3) -> ShearedRay {
        let kz = d.abs().max_position();
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        ShearedRay {
            origin,
            kx,
            ky,
            kz,
            sx: d[kx] / d[kz],
            sy: d[ky] / d[kz],
            sz: 1.0 / d[kz],
        }
    }

    #[inline]
    fn intersect(r: &ShearedRay, tri: &[Vec3; 3], tmin: f32, tmax: f32) -> Option<TriangleHit> {
        let a = tri[0] - r.origin;
        let b = tri[1] - r.origin;
        let c = tri[2] - r.origin;
        let (kx, ky, kz) = (r.kx, r.ky, r.kz);
        let ax = a[kx] - r.sx * a[kz];
        let ay = a[ky] - r.sy * a[kz];
        let bx = b[kx] - r.sx * b[kz];
        let by = b[ky] - r.sy * b[kz];
        let cx = c[kx] - r.sx * c[kz];
        let cy = c[ky] - r.sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            let (ax, ay, bx, by, cx, cy) = (
                ax as f64, ay as f64, bx as f64, by as f64, cx as f64, cy as f64,
            );
            u = (cx * by - cy * bx) as f32;
            v = (ax * cy - ay * cx) as f32;
            w = (bx * ay - by * ax) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let az = r.sz * a[kz];
        let bz = r.sz * b[kz];
        let cz = r.sz * c[kz];
        let t_scaled = u * az + v * bz + w * cz;
        let inv = 1.0 / det;
        let t = t_scaled * inv;
        if !(t >= tmin && t <= tmax) {
            return None;
        }
        Some(TriangleHit {
            t,
            u: v * inv,
            v: w * inv,
        })
    }
}
