//! The 8-wide child test: one CwBvh node against one ray, all eight children at once.
//!
//! Two implementations compute bit-identical answers: [`Scalar`] (portable, any CPU)
//! and [`Avx2`] (x86-64 with AVX2, chosen at run time by [`SimdPath::detect`]). Both
//! decode the quantised child planes the same way and with the same operations in the
//! same order (no fused multiply-add, whose single rounding would differ from the
//! scalar path), and both use x86 `minps`/`maxps` semantics (`max(a, b)` is `a` if
//! `a > b`, else `b`), so the entry distances, the hit mask and therefore the
//! traversal order, and `any`'s answer, do not depend on the path taken.
//!
//! The decode is conservative: a child plane is `p + ext·q`, widened outwards by
//! `(|p| + 256·ext)·BOX_SLACK`, which covers the rounding of the decode; the slab
//! distances are widened by `SLAB_SLACK` (2γ₃ of Ize 2013, rounded up), which covers
//! the rounding of `(plane - o)·inv`. Zero direction components have a huge finite
//! inverse (never 0·∞). For each axis the ray's sign picks the near and far planes up
//! front (`(b - o)·inv` is monotone in `b`, so this equals the min/max of the two).
//! Entry distances that overflow to ±∞ make the widening produce NaN, and the
//! `maxps`/`minps` semantics then fall back to `tmin`/`tmax`: the child is kept,
//! never lost.

use obvhs::cwbvh::node::CwBvhNode;
use std::mem::offset_of;

/// Relative widening of decoded child planes.
pub const BOX_SLACK: f32 = 4.8e-7;
/// Relative widening of slab distances (2γ₃, Ize 2013, rounded up).
pub const SLAB_SLACK: f32 = 4.0e-7;

/// Which implementation of the child test a [`super::Bvh`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdPath {
    /// Portable scalar code.
    Scalar,
    /// AVX2: all eight children in one 256-bit vector per plane.
    Avx2,
}

impl SimdPath {
    /// The best path this CPU supports; `RAYPICK_SIMD=scalar` forces the fallback
    /// (for benchmarks and tests; results do not change).
    pub fn detect() -> SimdPath {
        if std::env::var_os("RAYPICK_SIMD").is_some_and(|v| v == "scalar") {
            return SimdPath::Scalar;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") {
                return SimdPath::Avx2;
            }
        }
        SimdPath::Scalar
    }

    /// Whether this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            SimdPath::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            SimdPath::Avx2 => false,
        }
    }
}

/// Per-ray constants shared by both paths.
#[derive(Clone, Copy, Debug)]
pub struct RayConsts {
    pub o: [f32; 3],
    pub inv: [f32; 3],
    /// Byte offsets in a node of the near and far plane arrays, per axis.
    pub near_off: [usize; 3],
    pub far_off: [usize; 3],
    /// Sign of the widening of the near and far planes, per axis (±1).
    pub near_sign: [f32; 3],
    /// Per axis: the direction is negative (the near plane is the max plane).
    pub neg: [bool; 3],
    pub tmin: f32,
}

const MIN_OFF: [usize; 3] = [
    offset_of!(CwBvhNode, child_min_x),
    offset_of!(CwBvhNode, child_min_y),
    offset_of!(CwBvhNode, child_min_z),
];
const MAX_OFF: [usize; 3] = [
    offset_of!(CwBvhNode, child_max_x),
    offset_of!(CwBvhNode, child_max_y),
    offset_of!(CwBvhNode, child_max_z),
];

/// 1/d, with a huge finite value for zero components so no slab test meets 0·∞.
#[inline]
pub fn robust_inverse(d: f32) -> f32 {
    if d.abs() < 1e-30 {
        if d.is_sign_negative() { -1e30 } else { 1e30 }
    } else {
        1.0 / d
    }
}

impl RayConsts {
    pub fn new(origin: glam::Vec3, direction: glam::Vec3, tmin: f32) -> RayConsts {
        let inv = direction.to_array().map(robust_inverse);
        let mut c = RayConsts {
            o: origin.to_array(),
            inv,
            near_off: MIN_OFF,
            far_off: MAX_OFF,
            near_sign: [-1.0; 3],
            neg: [false; 3],
            tmin,
        };
        for a in 0..3 {
            if inv[a] < 0.0 {
                c.near_off[a] = MAX_OFF[a];
                c.far_off[a] = MIN_OFF[a];
                c.near_sign[a] = 1.0;
                c.neg[a] = true;
            }
        }
        c
    }
}

/// `maxps` semantics: `a` if `a > b`, else `b` (so a NaN `a` gives `b`).
#[inline(always)]
fn maxps(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// `minps` semantics: `a` if `a < b`, else `b`.
#[inline(always)]
fn minps(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

/// Per-node decode constants: origin, scale and widening per axis.
#[inline(always)]
fn node_consts(node: &CwBvhNode) -> ([f32; 3], [f32; 3], [f32; 3]) {
    let p = [node.p.x, node.p.y, node.p.z];
    let ext = node.e.map(|e| f32::from_bits((e as u32) << 23));
    let slack = [0, 1, 2].map(|a| (p[a].abs() + ext[a] * 256.0) * BOX_SLACK);
    (p, ext, slack)
}

/// Bit i set when child slot i is not empty.
#[inline(always)]
fn valid_mask(node: &CwBvhNode) -> u32 {
    let m = u64::from_le_bytes(node.child_meta);
    // Per byte: high bit set iff the byte is non-zero.
    let nz = (((m & 0x7f7f_7f7f_7f7f_7f7f) + 0x7f7f_7f7f_7f7f_7f7f) | m) & 0x8080_8080_8080_8080;
    // Gather the eight high bits into the low byte.
    ((nz >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u32
}

/// The child test; `test` writes each child's entry distance into `near` and returns
/// the mask of children the ray enters within `[tmin, tmax]`.
pub trait ChildTest {
    /// # Safety
    /// The CPU must support the implementation's instruction set.
    unsafe fn test(node: &CwBvhNode, r: &RayConsts, tmax: f32, near: &mut [f32; 8]) -> u32;
}

pub struct Scalar;

impl ChildTest for Scalar {
    #[inline(always)]
    unsafe fn test(node: &CwBvhNode, r: &RayConsts, tmax: f32, near: &mut [f32; 8]) -> u32 {
        let (p, ext, slack) = node_consts(node);
        let planes = [
            [&node.child_min_x, &node.child_max_x],
            [&node.child_min_y, &node.child_max_y],
            [&node.child_min_z, &node.child_max_z],
        ];
        let mut mask = 0;
        let valid = valid_mask(node);
        for (i, out) in near.iter_mut().enumerate() {
            let mut tn = [0f32; 3];
            let mut tf = [0f32; 3];
            for a in 0..3 {
                let [lo, hi] = planes[a];
                let (nq, fq) = if r.neg[a] { (hi, lo) } else { (lo, hi) };
                let qn = nq[i] as f32;
                let qf = fq[i] as f32;
                let sn = slack[a] * r.near_sign[a];
                let bn = (p[a] + ext[a] * qn) + sn;
                let bf = (p[a] + ext[a] * qf) - sn;
                tn[a] = (bn - r.o[a]) * r.inv[a];
                tf[a] = (bf - r.o[a]) * r.inv[a];
            }
            let n = maxps(maxps(tn[0], tn[1]), tn[2]);
            let f = minps(minps(tf[0], tf[1]), tf[2]);
            let n = maxps(n - n.abs() * SLAB_SLACK, r.tmin);
            let f = minps(f + f.abs() * SLAB_SLACK, tmax);
            *out = n;
            mask |= ((n <= f) as u32) << i;
        }
        mask & valid
    }
}

#[cfg(target_arch = "x86_64")]
pub struct Avx2;

#[cfg(target_arch = "x86_64")]
impl ChildTest for Avx2 {
    #[inline(always)]
    unsafe fn test(node: &CwBvhNode, r: &RayConsts, tmax: f32, near: &mut [f32; 8]) -> u32 {
        // SAFETY: the caller guarantees AVX2 (the BVH only takes this path after
        // `is_x86_feature_detected!("avx2")`).
        unsafe { avx2_test(node, r, tmax, near) }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_test(node: &CwBvhNode, r: &RayConsts, tmax: f32, near: &mut [f32; 8]) -> u32 {
    use std::arch::x86_64::*;
    let (p, ext, slack) = node_consts(node);
    let base = node as *const CwBvhNode as *const u8;
    let load = |off: usize| {
        // SAFETY: `off` is the offset of one of the node's `[u8; 8]` plane arrays
        // (offset_of!), so the 8 bytes read lie inside the 80-byte node.
        let q = unsafe { _mm_loadl_epi64(base.add(off) as *const __m128i) };
        _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(q))
    };
    let sign = _mm256_set1_ps(-0.0);
    let mut tn = [_mm256_setzero_ps(); 3];
    let mut tf = [_mm256_setzero_ps(); 3];
    for a in 0..3 {
        let pa = _mm256_set1_ps(p[a]);
        let ea = _mm256_set1_ps(ext[a]);
        let sn = _mm256_set1_ps(slack[a] * r.near_sign[a]);
        let oa = _mm256_set1_ps(r.o[a]);
        let ia = _mm256_set1_ps(r.inv[a]);
        let bn = _mm256_add_ps(
            _mm256_add_ps(pa, _mm256_mul_ps(ea, load(r.near_off[a]))),
            sn,
        );
        let bf = _mm256_sub_ps(_mm256_add_ps(pa, _mm256_mul_ps(ea, load(r.far_off[a]))), sn);
        tn[a] = _mm256_mul_ps(_mm256_sub_ps(bn, oa), ia);
        tf[a] = _mm256_mul_ps(_mm256_sub_ps(bf, oa), ia);
    }
    let n = _mm256_max_ps(_mm256_max_ps(tn[0], tn[1]), tn[2]);
    let f = _mm256_min_ps(_mm256_min_ps(tf[0], tf[1]), tf[2]);
    let slab = _mm256_set1_ps(SLAB_SLACK);
    let n = _mm256_sub_ps(n, _mm256_mul_ps(_mm256_andnot_ps(sign, n), slab));
    let f = _mm256_add_ps(f, _mm256_mul_ps(_mm256_andnot_ps(sign, f), slab));
    let n = _mm256_max_ps(n, _mm256_set1_ps(r.tmin));
    let f = _mm256_min_ps(f, _mm256_set1_ps(tmax));
    // SAFETY: `near` is 8 f32s; the unaligned store writes exactly those.
    unsafe { _mm256_storeu_ps(near.as_mut_ptr(), n) };
    let hit = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(n, f)) as u32;
    hit & valid_mask(node)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valid_mask_marks_non_empty_slots() {
        let mut n = CwBvhNode::default();
        assert_eq!(valid_mask(&n), 0);
        n.child_meta = [0, 1, 0, 0x80, 0xff, 0, 0x20, 0];
        assert_eq!(valid_mask(&n), 0b0101_1010);
        n.child_meta = [0xff; 8];
        assert_eq!(valid_mask(&n), 0xff);
    }

    #[test]
    fn x86_min_max_semantics() {
        assert_eq!(maxps(f32::NAN, 1.0), 1.0);
        assert!(maxps(1.0, f32::NAN).is_nan());
        assert!(maxps(-0.0, 0.0).is_sign_positive());
        assert!(maxps(0.0, -0.0).is_sign_negative());
        assert_eq!(minps(f32::NAN, 2.0), 2.0);
    }
}
