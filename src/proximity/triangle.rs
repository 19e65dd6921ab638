//! The closest point of a triangle to a query point.
//!
//! [`closest4`] answers for the four lanes of a leaf block at once: the squared
//! distance and the barycentrics `(u, v)` of the closest point
//! `(1-u-v)·A + u·B + v·C`. It is branch-free lane arithmetic in f64 (written as
//! loops over the four lanes, which the compiler turns into SIMD on every target,
//! with the same operations in the same order, so every build gets the same bits):
//! the projection onto the plane counts when it falls inside the triangle, and the
//! closest points of the three edges (clamped projections) always count; the
//! nearest of these wins. A degenerate triangle (zero area) never gets an
//! interior candidate, and a zero-length edge projects to its end point, so no
//! lane ever yields NaN; the BVH holds no degenerate triangles anyway.

use glam::DVec3;

/// The closest points of four triangles: squared distance, and the barycentrics
/// of B and C, per lane.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Closest4 {
    pub d2: [f64; 4],
    pub u: [f64; 4],
    pub v: [f64; 4],
}

/// `[x, y, z]` per lane, from a block's `v[vertex][axis][lane]`.
type Lanes = [[f64; 4]; 3];

#[inline(always)]
fn widen(v: &[[f32; 4]; 3]) -> Lanes {
    v.map(|axis| axis.map(f64::from))
}

#[inline(always)]
fn sub(a: &Lanes, b: &Lanes) -> Lanes {
    std::array::from_fn(|k| std::array::from_fn(|l| a[k][l] - b[k][l]))
}

#[inline(always)]
fn dot(a: &Lanes, b: &Lanes) -> [f64; 4] {
    std::array::from_fn(|l| a[0][l] * b[0][l] + a[1][l] * b[1][l] + a[2][l] * b[2][l])
}

/// `|a - s·e|²` per lane.
#[inline(always)]
fn rest2(a: &Lanes, s: &[f64; 4], e: &Lanes) -> [f64; 4] {
    let r: Lanes = std::array::from_fn(|k| std::array::from_fn(|l| a[k][l] - s[l] * e[k][l]));
    dot(&r, &r)
}

/// `x` clamped to [0, 1]; NaN becomes 0.
#[inline(always)]
fn unit(x: f64) -> f64 {
    let x = if x > 0.0 { x } else { 0.0 };
    if x < 1.0 { x } else { 1.0 }
}

/// The closest point to `p` of each of the four triangles `v[vertex][axis][lane]`.
#[inline(always)]
pub fn closest4(p: DVec3, v: &[[[f32; 4]; 3]; 3]) -> Closest4 {
    let [a, b, c] = [widen(&v[0]), widen(&v[1]), widen(&v[2])];
    let q: Lanes = [[p.x; 4], [p.y; 4], [p.z; 4]];
    let ab = sub(&b, &a);
    let ac = sub(&c, &a);
    let bc = sub(&c, &b);
    let ap = sub(&q, &a);
    let bp = sub(&q, &b);
    let d00 = dot(&ab, &ab);
    let d01 = dot(&ab, &ac);
    let d11 = dot(&ac, &ac);
    let d20 = dot(&ap, &ab);
    let d21 = dot(&ap, &ac);
    let dbc = dot(&bc, &bc);
    let dbp = dot(&bp, &bc);
    let mut s = [0.0; 4];
    let mut t = [0.0; 4];
    let mut inside = [false; 4];
    let mut tab = [0.0; 4];
    let mut tac = [0.0; 4];
    let mut tbc = [0.0; 4];
    for l in 0..4 {
        let den = d00[l] * d11[l] - d01[l] * d01[l];
        s[l] = (d11[l] * d20[l] - d01[l] * d21[l]) / den;
        t[l] = (d00[l] * d21[l] - d01[l] * d20[l]) / den;
        inside[l] = s[l] >= 0.0 && t[l] >= 0.0 && s[l] + t[l] <= 1.0;
        tab[l] = unit(d20[l] / d00[l]);
        tac[l] = unit(d21[l] / d11[l]);
        tbc[l] = unit(dbp[l] / dbc[l]);
    }
    // The plane's closest point, off the plane by `ap - s·ab - t·ac`.
    let face: Lanes = std::array::from_fn(|k| {
        std::array::from_fn(|l| ap[k][l] - s[l] * ab[k][l] - t[l] * ac[k][l])
    });
    let face = dot(&face, &face);
    let on_ab = rest2(&ap, &tab, &ab);
    let on_ac = rest2(&ap, &tac, &ac);
    let on_bc = rest2(&bp, &tbc, &bc);
    let mut out = Closest4::default();
    for l in 0..4 {
        let (mut d2, mut u, mut w) = (on_ab[l], tab[l], 0.0);
        if on_ac[l] < d2 {
            (d2, u, w) = (on_ac[l], 0.0, tac[l]);
        }
        if on_bc[l] < d2 {
            (d2, u, w) = (on_bc[l], 1.0 - tbc[l], tbc[l]);
        }
        if inside[l] && face[l] <= d2 {
            (d2, u, w) = (face[l], s[l], t[l]);
        }
        out.d2[l] = d2;
        out.u[l] = u;
        out.v[l] = w;
    }
    out
}

/// The closest point of one triangle: squared distance and barycentrics `(u, v)`.
pub fn closest(p: DVec3, tri: &[glam::Vec3; 3]) -> (f64, f64, f64) {
    let mut v = [[[0.0f32; 4]; 3]; 3];
    for (k, corner) in tri.iter().enumerate() {
        for a in 0..3 {
            v[k][a] = [corner[a]; 4];
        }
    }
    let c = closest4(p, &v);
    (c.d2[0], c.u[0], c.v[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    const TRI: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

    #[test]
    fn regions_of_a_right_triangle() {
        // Above the interior: straight down.
        let (d2, u, v) = closest(DVec3::new(0.25, 0.25, 2.0), &TRI);
        assert_eq!((d2, u, v), (4.0, 0.25, 0.25));
        // Beyond vertex A, B and C.
        assert_eq!(closest(DVec3::new(-1.0, -1.0, 0.0), &TRI), (2.0, 0.0, 0.0));
        assert_eq!(closest(DVec3::new(2.0, 0.0, 0.0), &TRI), (1.0, 1.0, 0.0));
        assert_eq!(closest(DVec3::new(0.0, 3.0, 0.0), &TRI), (4.0, 0.0, 1.0));
        // Beside edge AB, AC and BC.
        assert_eq!(closest(DVec3::new(0.5, -2.0, 0.0), &TRI), (4.0, 0.5, 0.0));
        assert_eq!(closest(DVec3::new(-3.0, 0.5, 0.0), &TRI), (9.0, 0.0, 0.5));
        let (d2, u, v) = closest(DVec3::new(1.0, 1.0, 0.0), &TRI);
        assert!((d2 - 0.5).abs() < 1e-15 && (u - 0.5).abs() < 1e-15 && (v - 0.5).abs() < 1e-15);
        // On a vertex and on the face: distance 0.
        assert_eq!(closest(DVec3::new(1.0, 0.0, 0.0), &TRI).0, 0.0);
        assert_eq!(closest(DVec3::new(0.1, 0.2, 0.0), &TRI).0, 0.0);
    }

    #[test]
    fn degenerate_triangles_give_numbers() {
        for tri in [
            [Vec3::ZERO, Vec3::X, Vec3::new(2.0, 0.0, 0.0)],
            [Vec3::ONE, Vec3::ONE, Vec3::ONE],
            [Vec3::ZERO, Vec3::ZERO, Vec3::Y],
        ] {
            let (d2, u, v) = closest(DVec3::new(0.5, 1.0, 1.0), &tri);
            assert!(d2.is_finite() && u.is_finite() && v.is_finite(), "{tri:?}");
            let [a, b, c] = tri.map(|p| p.as_dvec3());
            let q = a * (1.0 - u - v) + b * u + c * v;
            assert!((q.distance_squared(DVec3::new(0.5, 1.0, 1.0)) - d2).abs() < 1e-12);
        }
    }
}
