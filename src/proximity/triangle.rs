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
        let inv = 1.0 / (d00[l] * d11[l] - d01[l] * d01[l]);
        s[l] = (d11[l] * d20[l] - d01[l] * d21[l]) * inv;
        t[l] = (d00[l] * d21[l] - d01[l] * d20[l]) * inv;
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

/// Lower bounds, in f32, of the squared distances from `p` (rounded to f32) to
/// the four triangles `v[vertex][axis][lane]`, cheap enough to skip most exact
/// tests. When the point's projection is clearly outside a triangle (by a
/// tolerance that covers f32 rounding, scaled by the triangle's conditioning),
/// the closest point is on an edge, and the nearest edge's distance shrunk by a
/// margin of 64 f32 roundings of the magnitudes involved bounds it from below;
/// otherwise (the projection may be inside, or the triangle is a sliver whose
/// plane f32 cannot resolve) the bound is 0 and the exact test decides.
#[inline(always)]
pub fn lower_bounds4(p: [f32; 3], v: &[[[f32; 4]; 3]; 3]) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE2 is part of the x86-64 baseline.
    unsafe {
        sse::lower_bounds4(p, v)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::array::from_fn(|l| lower_bound(p, v, l))
    }
}

/// Rounding unit of f32.
const EPS: f32 = f32::EPSILON * 0.5;

/// [`lower_bounds4`] for one lane, the portable version of its SSE code.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn lower_bound(p: [f32; 3], v: &[[[f32; 4]; 3]; 3], l: usize) -> f32 {
    let a = [v[0][0][l], v[0][1][l], v[0][2][l]];
    let b = [v[1][0][l], v[1][1][l], v[1][2][l]];
    let c = [v[2][0][l], v[2][1][l], v[2][2][l]];
    let sub = |x: [f32; 3], y: [f32; 3]| [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
    let dot = |x: [f32; 3], y: [f32; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let (ab, ac, bc, ap, bp) = (sub(b, a), sub(c, a), sub(c, b), sub(p, a), sub(p, b));
    let (d00, d01, d11) = (dot(ab, ab), dot(ab, ac), dot(ac, ac));
    let (d20, d21, dbc, dbp) = (dot(ap, ab), dot(ap, ac), dot(bc, bc), dot(bp, bc));
    let den = d00 * d11 - d01 * d01;
    let sn = d11 * d20 - d01 * d21;
    let tn = d00 * d21 - d01 * d20;
    let shortest = d00.min(d11).min(dbc);
    // |ap| / shortest edge, squared, bounded so the tolerance stays finite.
    let reach = (dot(ap, ap) / shortest).min(1e30);
    let tol = 64.0 * EPS * d00 * d11 * (reach.sqrt() + 1.0);
    let sound = den > 1e-4 * d00 * d11;
    let outside = sn < -tol || tn < -tol || sn + tn > den + tol;
    let edge = |o: [f32; 3], e: [f32; 3], num: f32, len2: f32| {
        let t = num / len2;
        let t = if t > 0.0 { t } else { 0.0 };
        let t = if t < 1.0 { t } else { 1.0 };
        let r = [o[0] - t * e[0], o[1] - t * e[1], o[2] - t * e[2]];
        dot(r, r)
    };
    let near = edge(ap, ab, d20, d00)
        .min(edge(ap, ac, d21, d11))
        .min(edge(bp, bc, dbp, dbc));
    let big = |x: [f32; 3]| x[0].abs().max(x[1].abs()).max(x[2].abs());
    let margin = 64.0 * EPS * (big(p) + big(a).max(big(b)).max(big(c)));
    let d = near.sqrt() - margin;
    if sound && outside && d > 0.0 {
        d * d * (1.0 - 8.0 * EPS)
    } else {
        0.0
    }
}

/// The SSE2 version of [`lower_bound`], four lanes at once.
#[cfg(target_arch = "x86_64")]
mod sse {
    use super::EPS;
    use std::arch::x86_64::*;

    type V = [__m128; 3];

    #[inline(always)]
    unsafe fn sub(x: &V, y: &V) -> V {
        unsafe {
            [
                _mm_sub_ps(x[0], y[0]),
                _mm_sub_ps(x[1], y[1]),
                _mm_sub_ps(x[2], y[2]),
            ]
        }
    }

    #[inline(always)]
    unsafe fn dot(x: &V, y: &V) -> __m128 {
        unsafe {
            _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(x[0], y[0]), _mm_mul_ps(x[1], y[1])),
                _mm_mul_ps(x[2], y[2]),
            )
        }
    }

    /// `|o - clamp(num / len2, 0, 1)·e|²`; a NaN quotient clamps to 0.
    #[inline(always)]
    unsafe fn edge(o: &V, e: &V, num: __m128, len2: __m128) -> __m128 {
        unsafe {
            // maxps gives its second operand when the first is NaN.
            let t = _mm_max_ps(_mm_div_ps(num, len2), _mm_setzero_ps());
            let t = _mm_min_ps(t, _mm_set1_ps(1.0));
            let r = [
                _mm_sub_ps(o[0], _mm_mul_ps(t, e[0])),
                _mm_sub_ps(o[1], _mm_mul_ps(t, e[1])),
                _mm_sub_ps(o[2], _mm_mul_ps(t, e[2])),
            ];
            dot(&r, &r)
        }
    }

    #[inline(always)]
    unsafe fn big(x: &V) -> __m128 {
        unsafe {
            let abs = |v| _mm_andnot_ps(_mm_set1_ps(-0.0), v);
            _mm_max_ps(_mm_max_ps(abs(x[0]), abs(x[1])), abs(x[2]))
        }
    }

    /// # Safety
    /// Needs SSE2 only, which every x86-64 CPU has.
    #[inline(always)]
    pub(super) unsafe fn lower_bounds4(p: [f32; 3], v: &[[[f32; 4]; 3]; 3]) -> [f32; 4] {
        unsafe {
            let ld = |x: &[f32; 4]| _mm_loadu_ps(x.as_ptr());
            let a = [ld(&v[0][0]), ld(&v[0][1]), ld(&v[0][2])];
            let b = [ld(&v[1][0]), ld(&v[1][1]), ld(&v[1][2])];
            let c = [ld(&v[2][0]), ld(&v[2][1]), ld(&v[2][2])];
            let q = [_mm_set1_ps(p[0]), _mm_set1_ps(p[1]), _mm_set1_ps(p[2])];
            let (ab, ac, bc) = (sub(&b, &a), sub(&c, &a), sub(&c, &b));
            let (ap, bp) = (sub(&q, &a), sub(&q, &b));
            let (d00, d01, d11) = (dot(&ab, &ab), dot(&ab, &ac), dot(&ac, &ac));
            let (d20, d21) = (dot(&ap, &ab), dot(&ap, &ac));
            let (dbc, dbp) = (dot(&bc, &bc), dot(&bp, &bc));
            let near = _mm_min_ps(
                _mm_min_ps(edge(&ap, &ab, d20, d00), edge(&ap, &ac, d21, d11)),
                edge(&bp, &bc, dbp, dbc),
            );
            let g = _mm_mul_ps(d00, d11);
            let den = _mm_sub_ps(g, _mm_mul_ps(d01, d01));
            let sn = _mm_sub_ps(_mm_mul_ps(d11, d20), _mm_mul_ps(d01, d21));
            let tn = _mm_sub_ps(_mm_mul_ps(d00, d21), _mm_mul_ps(d01, d20));
            let shortest = _mm_min_ps(_mm_min_ps(d00, d11), dbc);
            // minps gives its second operand when the first is NaN.
            let reach = _mm_min_ps(_mm_div_ps(dot(&ap, &ap), shortest), _mm_set1_ps(1e30));
            let tol = _mm_mul_ps(
                _mm_mul_ps(_mm_set1_ps(64.0 * EPS), g),
                _mm_add_ps(_mm_sqrt_ps(reach), _mm_set1_ps(1.0)),
            );
            let sound = _mm_cmpgt_ps(den, _mm_mul_ps(_mm_set1_ps(1e-4), g));
            let ntol = _mm_sub_ps(_mm_setzero_ps(), tol);
            let outside = _mm_or_ps(
                _mm_or_ps(_mm_cmplt_ps(sn, ntol), _mm_cmplt_ps(tn, ntol)),
                _mm_cmpgt_ps(_mm_add_ps(sn, tn), _mm_add_ps(den, tol)),
            );
            let largest = _mm_max_ps(_mm_max_ps(big(&a), big(&b)), big(&c));
            let margin = _mm_mul_ps(_mm_set1_ps(64.0 * EPS), _mm_add_ps(big(&q), largest));
            let d = _mm_sub_ps(_mm_sqrt_ps(near), margin);
            let ok = _mm_and_ps(
                _mm_and_ps(sound, outside),
                _mm_cmpgt_ps(d, _mm_setzero_ps()),
            );
            let bound = _mm_mul_ps(_mm_mul_ps(d, d), _mm_set1_ps(1.0 - 8.0 * EPS));
            let mut out = [0f32; 4];
            _mm_storeu_ps(out.as_mut_ptr(), _mm_and_ps(ok, bound));
            out
        }
    }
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
