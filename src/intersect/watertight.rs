//! The production kernel: Woop, Benthin and Wald, "Watertight Ray/Triangle
//! Intersection", JCGT 2(1), 2013.
//!
//! The ray is turned into the +z axis by a permutation and a shear computed once per
//! ray; the triangle's vertices are translated, sheared and tested with 2D edge
//! functions. Edge functions that come out exactly zero are recomputed in f64, so a
//! ray through a shared edge or vertex is seen by at least one of the triangles that
//! share it: no ray slips through a closed mesh. Both faces are reported.

use super::{BlockHits, Kernel, TriBlock, TriangleHit};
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

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn intersect_block(
        r: &ShearedRay,
        block: &TriBlock,
        lanes: u32,
        tmin: f32,
        tmax: f32,
    ) -> BlockHits {
        sse_block(r, block, lanes, tmin, tmax)
    }
}

/// [`Watertight::intersect`] on four lanes at once with SSE2 (x86-64 baseline): the
/// same operations in the same order, no fused multiply-add, so every lane's answer
/// is bit-identical to the scalar test. Lanes with an edge function of exactly zero
/// (the f64 re-computation) are handed to the scalar test.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn sse_block(r: &ShearedRay, block: &TriBlock, lanes: u32, tmin: f32, tmax: f32) -> BlockHits {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86-64 baseline; every load reads one aligned
    // `[f32; 4]` row of `block`, and every store writes one `[f32; 4]` of `out`.
    unsafe {
        let row = |k: usize, a: usize| _mm_load_ps(block.v[k][a].as_ptr());
        let (kx, ky, kz) = (r.kx, r.ky, r.kz);
        let ox = _mm_set1_ps(r.origin[kx]);
        let oy = _mm_set1_ps(r.origin[ky]);
        let oz = _mm_set1_ps(r.origin[kz]);
        let sx = _mm_set1_ps(r.sx);
        let sy = _mm_set1_ps(r.sy);
        // Vertex k translated to the origin, then sheared: (x, y) and the raw z.
        let vertex = |k: usize| {
            let x = _mm_sub_ps(row(k, kx), ox);
            let y = _mm_sub_ps(row(k, ky), oy);
            let z = _mm_sub_ps(row(k, kz), oz);
            (
                _mm_sub_ps(x, _mm_mul_ps(sx, z)),
                _mm_sub_ps(y, _mm_mul_ps(sy, z)),
                z,
            )
        };
        let (ax, ay, az) = vertex(0);
        let (bx, by, bz) = vertex(1);
        let (cx, cy, cz) = vertex(2);
        let u = _mm_sub_ps(_mm_mul_ps(cx, by), _mm_mul_ps(cy, bx));
        let v = _mm_sub_ps(_mm_mul_ps(ax, cy), _mm_mul_ps(ay, cx));
        let w = _mm_sub_ps(_mm_mul_ps(bx, ay), _mm_mul_ps(by, ax));
        let zero = _mm_setzero_ps();
        let on_edge = _mm_or_ps(
            _mm_or_ps(_mm_cmpeq_ps(u, zero), _mm_cmpeq_ps(v, zero)),
            _mm_cmpeq_ps(w, zero),
        );
        let scalar_lanes = _mm_movemask_ps(on_edge) as u32 & lanes;
        let neg = _mm_or_ps(
            _mm_or_ps(_mm_cmplt_ps(u, zero), _mm_cmplt_ps(v, zero)),
            _mm_cmplt_ps(w, zero),
        );
        let pos = _mm_or_ps(
            _mm_or_ps(_mm_cmpgt_ps(u, zero), _mm_cmpgt_ps(v, zero)),
            _mm_cmpgt_ps(w, zero),
        );
        // Most blocks a ray reaches miss on every lane's edge test: stop before
        // the distance and its division.
        let inside = !(_mm_movemask_ps(_mm_and_ps(neg, pos)) as u32) & lanes;
        if inside | scalar_lanes == 0 {
            return BlockHits::default();
        }
        let det = _mm_add_ps(_mm_add_ps(u, v), w);
        let finite = _mm_cmplt_ps(
            _mm_andnot_ps(_mm_set1_ps(-0.0), det),
            _mm_set1_ps(f32::INFINITY),
        );
        let sz = _mm_set1_ps(r.sz);
        let t_scaled = _mm_add_ps(
            _mm_add_ps(
                _mm_mul_ps(u, _mm_mul_ps(sz, az)),
                _mm_mul_ps(v, _mm_mul_ps(sz, bz)),
            ),
            _mm_mul_ps(w, _mm_mul_ps(sz, cz)),
        );
        let inv = _mm_div_ps(_mm_set1_ps(1.0), det);
        let t = _mm_mul_ps(t_scaled, inv);
        let ok = _mm_andnot_ps(
            _mm_and_ps(neg, pos),
            _mm_and_ps(
                _mm_and_ps(_mm_cmpneq_ps(det, zero), finite),
                _mm_and_ps(
                    _mm_cmpge_ps(t, _mm_set1_ps(tmin)),
                    _mm_cmple_ps(t, _mm_set1_ps(tmax)),
                ),
            ),
        );
        let mut out = BlockHits {
            mask: _mm_movemask_ps(ok) as u32 & lanes & !scalar_lanes,
            ..BlockHits::default()
        };
        _mm_storeu_ps(out.t.as_mut_ptr(), t);
        _mm_storeu_ps(out.u.as_mut_ptr(), _mm_mul_ps(v, inv));
        _mm_storeu_ps(out.v.as_mut_ptr(), _mm_mul_ps(w, inv));
        let mut m = scalar_lanes;
        while m != 0 {
            let lane = m.trailing_zeros() as usize;
            m &= m - 1;
            if let Some(h) = Watertight::intersect(r, &block.triangle(lane), tmin, tmax) {
                out.set(lane, h);
            }
        }
        out
    }
}

#[cfg(test)]
mod block_tests {
    use super::*;
    use crate::random::SplitMix64;

    /// The SSE block test answers exactly what the scalar test answers lane by lane:
    /// random triangles and rays, and rays through the vertices and edge midpoints of
    /// a grid (edge functions of exactly zero, handed to the scalar test).
    #[test]
    fn block_test_is_bit_identical_to_the_scalar_test() {
        let mut rng = SplitMix64::new(7);
        let mut v = || Vec3::new(rng.f32(), rng.f32(), rng.f32());
        let mut cases = Vec::new();
        for _ in 0..3000 {
            let mut block = TriBlock::default();
            for lane in 0..4 {
                let c = v();
                block.set(
                    lane,
                    lane as u32,
                    &[c, c + (v() - 0.5) * 0.6, c + (v() - 0.5) * 0.6],
                );
            }
            // Aimed near one lane's triangle, so lanes hit often.
            let o = v() * 3.0 - 1.0;
            let [a, b, c] = block.triangle(cases.len() % 4);
            let aim = (a + b + c) / 3.0 + (v() - 0.5) * 0.2;
            cases.push((block, o, (aim - o).normalize()));
        }
        // A grid of right triangles, rays straight down through vertices and edges.
        for k in 0..400 {
            let (i, j) = ((k % 20) as f32 * 0.5, (k / 20) as f32 * 0.5);
            let mut block = TriBlock::default();
            let p = |a: f32, b: f32| Vec3::new(a, b, 0.0);
            block.set(0, 0, &[p(0.0, 0.0), p(1.0, 0.0), p(0.0, 1.0)]);
            block.set(1, 1, &[p(1.0, 0.0), p(1.0, 1.0), p(0.0, 1.0)]);
            block.set(2, 2, &[p(0.0, 0.0), p(0.0, 1.0), p(-1.0, 0.0)]);
            block.set(3, 3, &[p(0.0, 0.0), p(-1.0, 0.0), p(0.0, -1.0)]);
            cases.push((
                block,
                Vec3::new(i - 2.0, j - 2.0, 1.0),
                Vec3::new(0.0, 0.0, -1.0),
            ));
        }
        let mut hits = 0;
        for (n, (block, o, d)) in cases.iter().enumerate() {
            let r = Watertight.prepare(*o, *d);
            let lanes = [0xf, 0x7, 0x1, 0xa][n % 4];
            let (tmin, tmax) = if n % 5 == 0 {
                (0.5, 2.0)
            } else {
                (0.0, f32::INFINITY)
            };
            let got = Watertight::intersect_block(&r, block, lanes, tmin, tmax);
            for lane in 0..4 {
                let want = (lanes & (1 << lane) != 0)
                    .then(|| Watertight::intersect(&r, &block.triangle(lane), tmin, tmax))
                    .flatten();
                let have = (got.mask & (1 << lane) != 0).then(|| TriangleHit {
                    t: got.t[lane],
                    u: got.u[lane],
                    v: got.v[lane],
                });
                let bits = |h: Option<TriangleHit>| {
                    h.map(|h| (h.t.to_bits(), h.u.to_bits(), h.v.to_bits()))
                };
                assert_eq!(bits(have), bits(want), "case {n}, lane {lane}");
                hits += want.is_some() as usize;
            }
        }
        assert!(hits > 600, "the cases should hit: {hits}");
    }
}
