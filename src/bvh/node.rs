//! The 8-wide child test: one tree node against one ray, all eight children at once.
//!
//! Two implementations compute bit-identical answers: [`Scalar`] (portable, any CPU)
//! and [`Avx2`] (x86-64 with AVX2, chosen at run time by [`SimdPath::detect`]). Both
//! perform the same operations in the same order (no fused multiply-add, whose single
//! rounding would differ from the scalar path), and both use x86 `minps`/`maxps`
//! semantics (`max(a, b)` is `a` if `a > b`, else `b`), so the entry distances, the
//! hit mask and therefore the traversal order, and `any`'s answer, do not depend on
//! the path taken.
//!
//! Child boxes are exact (the binary tree's boxes, see `collapse`); the slab
//! distances are widened by `SLAB_SLACK` (2γ₃ of Ize 2013, rounded up), which covers
//! the rounding of `(plane - o)·inv`. For each axis the ray's sign picks the near and
//! far planes up front (`(b - o)·inv` is monotone in `b`, so this equals the min/max
//! of the two). A zero direction component has an infinite inverse: the slab
//! distances are then ±∞ (origin outside the slab: no hit; inside: no constraint), or
//! NaN when the origin lies exactly on the plane (`0·∞`), and the `maxps`/`minps`
//! semantics let a NaN drop out of the min/max, so that axis constrains nothing: a
//! ray in the plane of a flat box is kept. Every NaN only ever widens the interval,
//! and the widening keeps ±∞ as they are, so a child is never lost.

/// Relative widening of slab distances (2γ₃, Ize 2013, rounded up).
pub const SLAB_SLACK: f32 = 4.0e-7;

/// Which implementation of the child test a [`super::Bvh`] uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimdPath {
    /// Portable scalar code.
    Scalar,
    /// AVX2: all eight children in one 256-bit vector per plane. The walks
    /// that use it are also compiled for the bit-manipulation instructions
    /// every AVX2 CPU has (BMI1, BMI2, LZCNT, POPCNT), and checked for them.
    Avx2,
}

impl SimdPath {
    /// The best path this CPU supports; `RAYPICK_SIMD=scalar` forces the fallback
    /// (for benchmarks and tests; results do not change).
    pub fn detect() -> SimdPath {
        if std::env::var_os("RAYPICK_SIMD").is_some_and(|v| v == "scalar") {
            return SimdPath::Scalar;
        }
        if SimdPath::Avx2.available() {
            return SimdPath::Avx2;
        }
        SimdPath::Scalar
    }

    /// Whether this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            SimdPath::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => {
                is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("lzcnt")
                    && is_x86_feature_detected!("popcnt")
            }
            #[cfg(not(target_arch = "x86_64"))]
            SimdPath::Avx2 => false,
        }
    }
}

/// A tree node: the boxes of up to eight children, exact in f32, one lane per child
/// slot, and what each child is. 256 bytes, four cache lines, aligned to them: the
/// size of an Embree BVH8 node.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct WideNode {
    /// `[min_x, max_x, min_y, max_y, min_z, max_z]`, one lane per child slot.
    pub planes: [[f32; 8]; 6],
    /// Inner child: its node index. Leaf child: its first block.
    pub child: [u32; 8],
    /// Leaf child: its number of triangles (in consecutive blocks, four per block);
    /// 0 for inner and empty slots.
    pub count: [u16; 8],
    /// Bit i: slot i holds a child.
    pub valid: u8,
    /// Bit i: slot i holds an inner node.
    pub inner: u8,
}

/// Per-ray constants shared by both paths.
#[derive(Clone, Copy, Debug)]
pub struct RayConsts {
    pub o: [f32; 3],
    pub inv: [f32; 3],
    /// `inv · FAR_SCALE`: far distances computed with it are never below the exact
    /// ones when they are not negative (Ize 2013).
    pub inv_far: [f32; 3],
    /// Per axis, the plane row (in [`WideNode::planes`]) the ray enters and leaves by;
    /// always below 6 (only [`RayConsts::new`] sets them), which the AVX2 path's
    /// unchecked row loads rely on.
    near_row: [usize; 3],
    far_row: [usize; 3],
    pub tmin: f32,
    /// Per axis, -1 where the ray goes towards -∞ (negative inverse), else 1.
    pub sign: [f32; 3],
}

/// `1 + 2^-20`: covers the relative error of the near distance (γ₃) and of the far
/// distance with the scaled inverse (γ₄), with room to spare.
pub const FAR_SCALE: f32 = 1.0 + 1.0 / (1 << 20) as f32;

impl RayConsts {
    pub fn new(origin: glam::Vec3, direction: glam::Vec3, tmin: f32) -> RayConsts {
        let inv = direction.to_array().map(|d| 1.0 / d);
        let neg = inv.map(|x| (x < 0.0) as usize);
        RayConsts {
            o: origin.to_array(),
            inv,
            inv_far: inv.map(|x| x * FAR_SCALE),
            near_row: [0, 1, 2].map(|a| 2 * a + neg[a]),
            far_row: [0, 1, 2].map(|a| 2 * a + 1 - neg[a]),
            tmin,
            sign: neg.map(|n| if n == 1 { -1.0 } else { 1.0 }),
        }
    }
}

/// The `tmax` the child test compares with: `tmax` widened like the far distances,
/// so a box entered exactly at `tmax` is kept. Only for rays with `tmin >= 0`.
#[inline(always)]
pub fn widen_tmax(tmax: f32) -> f32 {
    tmax * FAR_SCALE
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

/// The child test; `test` writes each child's entry distance into `near` and returns
/// the mask of children the ray enters within `[tmin, tmax]`.
///
/// With `SIGNED = false` (rays with `tmin >= 0`) the far distances use
/// [`RayConsts::inv_far`] and `tmax` must come through [`widen_tmax`]: distances
/// behind the origin may then be off, which cannot matter when `tmin >= 0`. With
/// `SIGNED = true` (any `tmin`) both distances are widened by `SLAB_SLACK` of their
/// own magnitude, two more operations per plane.
pub trait ChildTest {
    /// # Safety
    /// The CPU must support the implementation's instruction set.
    unsafe fn test<const SIGNED: bool>(
        node: &WideNode,
        r: &RayConsts,
        tmax: f32,
        near: &mut [f32; 8],
    ) -> u32;

    /// For each slot in `mask`, how many slots of `mask` are taken after it:
    /// nearer by `near` is taken first, ties by lower slot. Other slots' values
    /// are unspecified. `near` holds no NaN in `mask`'s slots.
    ///
    /// # Safety
    /// The CPU must support the implementation's instruction set.
    #[inline(always)]
    unsafe fn farther(near: &[f32; 8], mask: u32) -> [u32; 8] {
        std::array::from_fn(|i| {
            let mut n = 0;
            for j in 0..8 {
                let after = near[j] > near[i] || (near[j] == near[i] && j > i);
                n += (mask >> j & 1 == 1 && after) as u32;
            }
            n
        })
    }

    /// The unsigned test for the rays of a packet whose bits are set in `rays`
    /// (`tmax[k]` already widened): for each child slot, the rays that enter it
    /// and the nearest of their entry distances (∞ when none). Returns the slots
    /// some ray enters. `one_octant` says that all `P` rays share an octant (so
    /// the same near and far planes), which lets a path pick the planes once.
    ///
    /// # Safety
    /// The CPU must support the implementation's instruction set.
    #[inline(always)]
    unsafe fn test_packet<const P: usize>(
        node: &WideNode,
        r: &[RayConsts; P],
        rays: u32,
        tmax: &[f32; P],
        one_octant: bool,
        child_rays: &mut [u32; 8],
        child_near: &mut [f32; 8],
    ) -> u32 {
        let _ = one_octant;
        let mut near = [0f32; 8];
        let mut union = 0;
        *child_rays = [0; 8];
        *child_near = [f32::INFINITY; 8];
        let mut m = rays;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            // SAFETY: forwarded from the caller.
            let hits = unsafe { Self::test::<false>(node, &r[k], tmax[k], &mut near) };
            union |= hits;
            let mut h = hits;
            while h != 0 {
                let slot = h.trailing_zeros() as usize;
                h &= h - 1;
                child_rays[slot] |= 1 << k;
                child_near[slot] = minps(near[slot], child_near[slot]);
            }
        }
        union
    }
}

pub struct Scalar;

impl ChildTest for Scalar {
    #[inline(always)]
    unsafe fn test<const SIGNED: bool>(
        node: &WideNode,
        r: &RayConsts,
        tmax: f32,
        near: &mut [f32; 8],
    ) -> u32 {
        let mut mask = 0;
        let inv_far = if SIGNED { r.inv } else { r.inv_far };
        for (i, out) in near.iter_mut().enumerate() {
            let mut tn = [0f32; 3];
            let mut tf = [0f32; 3];
            for a in 0..3 {
                tn[a] = (node.planes[r.near_row[a]][i] - r.o[a]) * r.inv[a];
                tf[a] = (node.planes[r.far_row[a]][i] - r.o[a]) * inv_far[a];
            }
            let (n, f) = if SIGNED {
                let n = maxps(maxps(tn[0], tn[1]), tn[2]);
                let f = minps(minps(tf[0], tf[1]), tf[2]);
                // Widened; ±∞ stays as it is (∞ - ∞ is NaN, and min/max keep n).
                let n = maxps(minps(n - n.abs() * SLAB_SLACK, n), r.tmin);
                let f = minps(maxps(f + f.abs() * SLAB_SLACK, f), tmax);
                (n, f)
            } else {
                let n = maxps(maxps(tn[0], tn[1]), maxps(tn[2], r.tmin));
                let f = minps(minps(tf[0], tf[1]), minps(tf[2], tmax));
                (n, f)
            };
            *out = n;
            mask |= ((n <= f) as u32) << i;
        }
        mask & node.valid as u32
    }
}

#[cfg(target_arch = "x86_64")]
pub struct Avx2;

#[cfg(target_arch = "x86_64")]
impl ChildTest for Avx2 {
    #[inline(always)]
    unsafe fn test<const SIGNED: bool>(
        node: &WideNode,
        r: &RayConsts,
        tmax: f32,
        near: &mut [f32; 8],
    ) -> u32 {
        // SAFETY: the caller guarantees AVX2 (the BVH only takes this path after
        // `SimdPath::available`).
        unsafe { avx2_test::<SIGNED>(node, r, tmax, near) }
    }

    #[inline(always)]
    unsafe fn farther(near: &[f32; 8], mask: u32) -> [u32; 8] {
        // SAFETY: as above.
        unsafe { avx2_farther(near, mask) }
    }

    #[inline(always)]
    unsafe fn test_packet<const P: usize>(
        node: &WideNode,
        r: &[RayConsts; P],
        rays: u32,
        tmax: &[f32; P],
        one_octant: bool,
        child_rays: &mut [u32; 8],
        child_near: &mut [f32; 8],
    ) -> u32 {
        // SAFETY: as above.
        unsafe {
            if one_octant {
                avx2_packet::<P, true>(node, r, rays, tmax, child_rays, child_near)
            } else {
                avx2_packet::<P, false>(node, r, rays, tmax, child_rays, child_near)
            }
        }
    }
}

/// One ray's entry and exit distances for all eight children (see [`ChildTest`]):
/// the AVX2 form of [`Scalar`]'s arithmetic, shared by the single-ray and the
/// packet test.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_entry_exit<const SIGNED: bool>(
    node: &WideNode,
    r: &RayConsts,
    tmax: f32,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    let (near, far) = avx2_near_far(node, r);
    avx2_slabs::<SIGNED>(&near, &far, r, tmax)
}

/// The rows of `node`'s planes that `r` enters and leaves each axis by, loaded
/// straight from the node.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_near_far(
    node: &WideNode,
    r: &RayConsts,
) -> (
    [std::arch::x86_64::__m256; 3],
    [std::arch::x86_64::__m256; 3],
) {
    use std::arch::x86_64::*;
    // SAFETY: rows are below 6 (`RayConsts::new`), so each load reads one row of 8
    // f32s inside `node`.
    let row = |k: usize| unsafe { _mm256_loadu_ps(node.planes.get_unchecked(k).as_ptr()) };
    (
        std::array::from_fn(|a| row(r.near_row[a])),
        std::array::from_fn(|a| row(r.far_row[a])),
    )
}

/// [`avx2_entry_exit`] with the near and far plane rows already picked.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_slabs<const SIGNED: bool>(
    near: &[std::arch::x86_64::__m256; 3],
    far: &[std::arch::x86_64::__m256; 3],
    r: &RayConsts,
    tmax: f32,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let inv_far = if SIGNED { r.inv } else { r.inv_far };
    let mut tn = [_mm256_setzero_ps(); 3];
    let mut tf = [_mm256_setzero_ps(); 3];
    for a in 0..3 {
        let oa = _mm256_set1_ps(r.o[a]);
        tn[a] = _mm256_mul_ps(_mm256_sub_ps(near[a], oa), _mm256_set1_ps(r.inv[a]));
        tf[a] = _mm256_mul_ps(_mm256_sub_ps(far[a], oa), _mm256_set1_ps(inv_far[a]));
    }
    let tmin = _mm256_set1_ps(r.tmin);
    let tmax = _mm256_set1_ps(tmax);
    if SIGNED {
        let sign = _mm256_set1_ps(-0.0);
        let n = _mm256_max_ps(_mm256_max_ps(tn[0], tn[1]), tn[2]);
        let f = _mm256_min_ps(_mm256_min_ps(tf[0], tf[1]), tf[2]);
        let slab = _mm256_set1_ps(SLAB_SLACK);
        let n = _mm256_min_ps(
            _mm256_sub_ps(n, _mm256_mul_ps(_mm256_andnot_ps(sign, n), slab)),
            n,
        );
        let f = _mm256_max_ps(
            _mm256_add_ps(f, _mm256_mul_ps(_mm256_andnot_ps(sign, f), slab)),
            f,
        );
        (_mm256_max_ps(n, tmin), _mm256_min_ps(f, tmax))
    } else {
        (
            _mm256_max_ps(_mm256_max_ps(tn[0], tn[1]), _mm256_max_ps(tn[2], tmin)),
            _mm256_min_ps(_mm256_min_ps(tf[0], tf[1]), _mm256_min_ps(tf[2], tmax)),
        )
    }
}

/// [`ChildTest::test_packet`] with the per-ray results kept in vectors: the child
/// masks become per-slot ray bits with an and/or, the nearest distances a blend and
/// a min, so no ray's answer goes through memory.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_packet<const P: usize, const ONE_OCTANT: bool>(
    node: &WideNode,
    r: &[RayConsts; P],
    rays: u32,
    tmax: &[f32; P],
    child_rays: &mut [u32; 8],
    child_near: &mut [f32; 8],
) -> u32 {
    use std::arch::x86_64::*;
    // One octant: every ray enters and leaves by the same planes, picked once.
    let shared = avx2_near_far(node, &r[0]);
    let inf = _mm256_set1_ps(f32::INFINITY);
    let mut cn = inf;
    let mut cr = _mm256_setzero_si256();
    let mut m = rays;
    while m != 0 {
        let k = m.trailing_zeros() as usize;
        m &= m - 1;
        let (n, f) = if ONE_OCTANT {
            avx2_slabs::<false>(&shared.0, &shared.1, &r[k], tmax[k])
        } else {
            avx2_entry_exit::<false>(node, &r[k], tmax[k])
        };
        let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(n, f);
        cn = _mm256_min_ps(_mm256_blendv_ps(inf, n, hit), cn);
        cr = _mm256_or_si256(
            cr,
            _mm256_and_si256(_mm256_castps_si256(hit), _mm256_set1_epi32(1 << k)),
        );
    }
    let any = _mm256_cmpeq_epi32(cr, _mm256_setzero_si256());
    let union = !(_mm256_movemask_ps(_mm256_castsi256_ps(any)) as u32) & 0xff;
    let union = union & node.valid as u32;
    // SAFETY: 8 u32s and 8 f32s; the unaligned stores write exactly those.
    unsafe {
        _mm256_storeu_si256(child_rays.as_mut_ptr() as *mut __m256i, cr);
        _mm256_storeu_ps(child_near.as_mut_ptr(), cn);
    }
    union
}

/// [`ChildTest::farther`] for all eight slots at once: each slot's distance is
/// compared with every other slot's, brought to it by a rotation of the vector.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_farther(near: &[f32; 8], mask: u32) -> [u32; 8] {
    use std::arch::x86_64::*;
    let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    let in_mask = _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(mask as i32), bits), bits);
    // SAFETY: `near` is 8 f32s; the unaligned load reads exactly those.
    let d = unsafe { _mm256_loadu_ps(near.as_ptr()) };
    // Slots outside `mask` are NaN: the ordered compares below never count them
    // (-∞ would tie with a slot in `mask` whose distance is -∞, which a signed
    // walk with `tmin = -∞` can produce).
    let d = _mm256_blendv_ps(_mm256_set1_ps(f32::NAN), d, _mm256_castsi256_ps(in_mask));
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut count = _mm256_setzero_si256();
    for r in 1..8 {
        // Lane i sees slot j = (i + r) mod 8, which is a higher slot when i < 8 - r.
        let j = _mm256_and_si256(
            _mm256_add_epi32(lane, _mm256_set1_epi32(r)),
            _mm256_set1_epi32(7),
        );
        let other = _mm256_permutevar8x32_ps(d, j);
        let higher = _mm256_cmpgt_epi32(_mm256_set1_epi32(8 - r), lane);
        let after = _mm256_or_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(other, d),
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(other, d),
                _mm256_castsi256_ps(higher),
            ),
        );
        // A true compare is -1.
        count = _mm256_sub_epi32(count, _mm256_castps_si256(after));
    }
    let mut out = [0u32; 8];
    // SAFETY: 8 u32s; the unaligned store writes exactly those.
    unsafe { _mm256_storeu_si256(out.as_mut_ptr() as *mut __m256i, count) };
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn avx2_test<const SIGNED: bool>(
    node: &WideNode,
    r: &RayConsts,
    tmax: f32,
    near: &mut [f32; 8],
) -> u32 {
    use std::arch::x86_64::*;
    let (n, f) = avx2_entry_exit::<SIGNED>(node, r, tmax);
    // SAFETY: `near` is 8 f32s; the unaligned store writes exactly those.
    unsafe { _mm256_storeu_ps(near.as_mut_ptr(), n) };
    let hit = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(n, f)) as u32;
    hit & node.valid as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_nodes_are_four_cache_lines() {
        assert_eq!(std::mem::size_of::<WideNode>(), 256);
        assert_eq!(std::mem::align_of::<WideNode>(), 64);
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
