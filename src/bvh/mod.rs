//! The acceleration structure: an obvhs CwBvh (8-wide) built from the hittable
//! triangles, traversed by raypick's own loop.
//!
//! obvhs builds the tree; raypick does not use its traversal, whose behaviour gives
//! wrong answers (../shared/HAZARDS.md: `-0.0` directions, axis-parallel rays, a 1e-4
//! near clamp, hits at `tmax` rejected, a stack that clamps silently). The loop here
//! decodes each node's quantised child boxes conservatively (widened by a few ulps),
//! tests them with a slab test that cannot produce NaN and is widened by the rounding
//! bound of Ize 2013, honours `[tmin, tmax]` inclusively, and uses a growable stack.
//! Triangles are copied into BVH order so leaves read contiguous memory. Callers see
//! triangle ids, never BVH slots.
//!
//! Queries: [`Bvh::closest`], [`Bvh::any`] and [`Bvh::all`] (every hit sorted by t,
//! one per triangle; `crate::crossing` turns those into surface-crossing counts).
//! Ties in `closest` go to the lowest triangle id, so results do not depend on the
//! tree.

use crate::intersect::{Kernel, TriangleHit};
use crate::scene::Scene;
pub mod node;

use glam::Vec3;
pub use node::SimdPath;
use node::{ChildTest, RayConsts, WideNode};
use obvhs::aabb::Aabb;

/// A hit as the BVH reports it: triangle id plus the kernel's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    pub triangle: u32,
}

/// How much effort the builder spends: a better tree traces faster.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum BuildQuality {
    /// Pick from the amount of work: few rays, fastest build.
    #[default]
    Auto,
    Fastest,
    Fast,
    Medium,
    High,
}

impl BuildQuality {
    /// Resolves `Auto` for an expected number of rays and triangles.
    pub fn resolve(self, rays: Option<u64>, triangles: usize) -> BuildQuality {
        // Measured (BENCHMARKS.md, bench/run.sh): on the benchmark scenes the
        // `fastest` tree traces within a few percent of `fast` (camera and random
        // rays, spheres, terrain, soup) and builds 15-30% sooner, so it wins unless
        // the rays outnumber the triangles several times; without a ray count (a
        // pipe) `fast` is the safe middle.
        match (self, rays) {
            (BuildQuality::Auto, Some(n)) if n < (triangles as u64).saturating_mul(4) => {
                BuildQuality::Fastest
            }
            (BuildQuality::Auto, _) => BuildQuality::Fast,
            (q, _) => q,
        }
    }

    fn params(self) -> obvhs::BvhBuildParams {
        use obvhs::BvhBuildParams as P;
        match self {
            // obvhs's fastest preset with 8-triangle leaves allowed in the binary
            // tree (the CwBvh conversion still packs at most 3 per leaf): fewer,
            // fuller nodes, the same build work.
            BuildQuality::Fastest => P {
                max_prims_per_leaf: 8,
                collapse_traversal_cost: 3.0,
                ..P::fastest_build()
            },
            BuildQuality::Fast | BuildQuality::Auto => P::fast_build(),
            BuildQuality::Medium => P::medium_build(),
            // pre-splitting puts a triangle in several leaves; `all` dedupes anyway.
            BuildQuality::High => P::slow_build(),
        }
    }
}

/// A ray as the BVH traverses it: unit direction, inclusive `[tmin, tmax]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceRay {
    pub origin: Vec3,
    pub direction: Vec3,
    pub tmin: f32,
    pub tmax: f32,
}

/// The built tree and the triangles in tree order.
pub struct Bvh {
    nodes: Vec<WideNode>,
    /// Slot → triangle id.
    ids: Vec<u32>,
    /// Triangle vertices by slot.
    tris: Vec<[Vec3; 3]>,
    /// Empty, or (when triangles with identical boxes were built as one primitive)
    /// the first slot of each tree primitive, plus one past the end: tree primitive
    /// `p` covers slots `groups[p]..groups[p + 1]`.
    groups: Vec<u32>,
    /// The child-test implementation in use.
    path: SimdPath,
}

impl Bvh {
    /// Builds over the hittable triangles of `scene`. Runs on a thread with a large
    /// stack: obvhs's conversion recurses once per tree level, and many coincident
    /// triangles make a deep tree.
    pub fn build(scene: &Scene, quality: BuildQuality) -> Bvh {
        let ids: Vec<u32> = (0..scene.triangles.len() as u32)
            .filter(|&i| scene.valid[i as usize])
            .collect();
        if ids.is_empty() {
            return Bvh {
                nodes: Vec::new(),
                ids,
                tris: Vec::new(),
                groups: Vec::new(),
                path: SimdPath::detect(),
            };
        }
        let boxes: Vec<Aabb> = ids
            .iter()
            .map(|&i| {
                let [a, b, c] = scene.triangles[i as usize];
                Aabb::new(a.min(b).min(c).into(), a.max(b).max(c).into())
            })
            .collect();
        let (aabbs, members) = group_identical(&ids, boxes);
        let params = quality.resolve(None, ids.len()).params();
        let cw = std::thread::scope(|s| {
            std::thread::Builder::new()
                .name("raypick-build".into())
                .stack_size(1 << 30)
                .spawn_scoped(s, || {
                    obvhs::cwbvh::builder::build_cwbvh(
                        &aabbs,
                        params,
                        &mut std::time::Duration::default(),
                    )
                })
                .expect("spawning the BVH build thread")
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
        });
        let (slot_ids, groups) = match &members {
            None => (
                cw.primitive_indices
                    .iter()
                    .map(|&p| ids[p as usize])
                    .collect(),
                Vec::new(),
            ),
            Some(members) => {
                let mut slot_ids: Vec<u32> = Vec::with_capacity(ids.len());
                let mut groups = Vec::with_capacity(cw.primitive_indices.len() + 1);
                for &p in &cw.primitive_indices {
                    groups.push(slot_ids.len() as u32);
                    slot_ids.extend_from_slice(&members[p as usize]);
                }
                groups.push(slot_ids.len() as u32);
                (slot_ids, groups)
            }
        };
        let tris = slot_ids
            .iter()
            .map(|&i| scene.triangles[i as usize])
            .collect();
        let nodes = {
            use rayon::prelude::*;
            cw.nodes.par_iter().map(WideNode::decode).collect()
        };
        drop(cw);
        Bvh {
            nodes,
            ids: slot_ids,
            tris,
            groups,
            path: SimdPath::detect(),
        }
    }

    /// The child-test implementation the queries use.
    pub fn simd_path(&self) -> SimdPath {
        self.path
    }

    /// Chooses the child-test implementation (tests compare them; answers do not
    /// change). Returns false, and keeps the current path, if this CPU lacks it.
    pub fn set_simd_path(&mut self, path: SimdPath) -> bool {
        if path.available() {
            self.path = path;
            true
        } else {
            false
        }
    }

    /// Number of CwBvh nodes (for statistics).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of triangles in the tree.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The nearest hit in `[tmin, tmax]`; ties go to the lowest triangle id.
    pub fn closest<K: Kernel>(
        &self,
        kernel: K,
        ray: &TraceRay,
        accept: impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        let p = kernel.prepare(ray.origin, ray.direction);
        let mut best: Option<Hit> = None;
        let mut tmax = ray.tmax;
        self.traverse(ray, &mut tmax, |slot, tmax| {
            if let Some(h) = K::intersect(&p, &self.tris[slot], ray.tmin, *tmax) {
                let id = self.ids[slot];
                if !accept(id) {
                    return true;
                }
                let better = match best {
                    None => true,
                    Some(b) => h.t < b.t || (h.t == b.t && id < b.triangle),
                };
                if better {
                    best = Some(hit(h, id));
                    *tmax = h.t;
                }
            }
            true
        });
        best
    }

    /// Some hit in `[tmin, tmax]`, the first one found.
    pub fn any<K: Kernel>(
        &self,
        kernel: K,
        ray: &TraceRay,
        accept: impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        let p = kernel.prepare(ray.origin, ray.direction);
        let mut found = None;
        let mut tmax = ray.tmax;
        self.traverse(ray, &mut tmax, |slot, tmax| {
            match K::intersect(&p, &self.tris[slot], ray.tmin, *tmax) {
                Some(h) if accept(self.ids[slot]) => {
                    found = Some(hit(h, self.ids[slot]));
                    false
                }
                _ => true,
            }
        });
        found
    }

    /// Every hit in `[tmin, tmax]`, sorted by (t, triangle), one per triangle.
    pub fn all<K: Kernel>(
        &self,
        kernel: K,
        ray: &TraceRay,
        accept: impl Fn(u32) -> bool,
        out: &mut Vec<Hit>,
    ) {
        out.clear();
        let p = kernel.prepare(ray.origin, ray.direction);
        let mut tmax = ray.tmax;
        self.traverse(ray, &mut tmax, |slot, tmax| {
            if let Some(h) = K::intersect(&p, &self.tris[slot], ray.tmin, *tmax)
                && accept(self.ids[slot])
            {
                out.push(hit(h, self.ids[slot]));
            }
            true
        });
        sort_and_dedupe(out);
    }

    /// Walks every leaf slot whose box the ray may cross within `[tmin, *tmax]`,
    /// nearest boxes first. `visit(slot, tmax)` may shrink `tmax`; returning false
    /// stops the walk. Dispatches to the child test of [`Bvh::simd_path`].
    #[inline(always)]
    fn traverse(&self, ray: &TraceRay, tmax: &mut f32, visit: impl FnMut(usize, &mut f32) -> bool) {
        if self.nodes.is_empty() {
            return;
        }
        match self.path {
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => {
                // SAFETY: `path` is Avx2 only when `is_x86_feature_detected!("avx2")`
                // said so (`build`, `set_simd_path`).
                unsafe { self.traverse_avx2(ray, tmax, visit) }
            }
            _ => {
                // SAFETY: the scalar test needs no CPU feature.
                unsafe { self.walk::<node::Scalar>(ray, tmax, visit) }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn traverse_avx2(
        &self,
        ray: &TraceRay,
        tmax: &mut f32,
        visit: impl FnMut(usize, &mut f32) -> bool,
    ) {
        // SAFETY: this function is compiled for and only called on AVX2 CPUs.
        unsafe { self.walk::<node::Avx2>(ray, tmax, visit) }
    }

    /// The traversal loop, generic over the child test.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn walk<T: ChildTest>(
        &self,
        ray: &TraceRay,
        tmax: &mut f32,
        mut visit: impl FnMut(usize, &mut f32) -> bool,
    ) {
        let r = RayConsts::new(ray.origin, ray.direction, ray.tmin);
        let mut stack = Stack::new();
        let mut near = [0f32; 8];
        let mut keys = [0u64; 8];
        let mut current: (u32, f32) = (0, ray.tmin);
        loop {
            let (index, entry) = current;
            if entry <= *tmax {
                let node = &self.nodes[index as usize];
                // SAFETY: forwarded from the caller.
                let mask = unsafe { T::test(node, &r, *tmax, &mut near) };
                // Ask for every child's memory now, so the cache misses of the
                // children overlap instead of queueing one after another.
                let mut m = mask;
                while m != 0 {
                    let slot = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let c = node.child[slot] as usize;
                    if node.inner & (1 << slot) != 0 {
                        prefetch(self.nodes.as_ptr().wrapping_add(c) as *const u8, 4);
                    } else {
                        prefetch(self.tris.as_ptr().wrapping_add(c) as *const u8, 2);
                    }
                }
                // Sort the hit children by (entry distance, slot): keys order like
                // the floats (total order), ties by slot, so the walk is the same
                // whatever the child test's implementation.
                let mut n = 0;
                let mut m = mask;
                while m != 0 {
                    let slot = m.trailing_zeros();
                    m &= m - 1;
                    let key = ((ordered(near[slot as usize]) as u64) << 8) | slot as u64;
                    let mut j = n;
                    while j > 0 && keys[j - 1] > key {
                        keys[j] = keys[j - 1];
                        j -= 1;
                    }
                    keys[j] = key;
                    n += 1;
                }
                // Leaves first, near to far.
                if mask & !(node.inner as u32) != 0 {
                    for &key in &keys[..n] {
                        let slot = (key & 0xff) as usize;
                        let count = node.count[slot] as u32;
                        if count == 0 || unordered((key >> 8) as u32) > *tmax {
                            continue;
                        }
                        let first = node.child[slot];
                        let (lo, hi) = if self.groups.is_empty() {
                            (first, first + count)
                        } else {
                            let g = &self.groups;
                            (g[first as usize], g[(first + count) as usize])
                        };
                        for prim in lo..hi {
                            if !visit(prim as usize, tmax) {
                                return;
                            }
                        }
                    }
                }
                // Inner children: the nearest becomes the current node, the others
                // are pushed far to near (the order a push-all-then-pop walk has).
                let mut next: Option<(u32, f32)> = None;
                if mask & node.inner as u32 != 0 {
                    for &key in keys[..n].iter().rev() {
                        let slot = (key & 0xff) as usize;
                        let cnear = unordered((key >> 8) as u32);
                        if node.inner & (1 << slot) != 0 && cnear <= *tmax {
                            if let Some(far) = next {
                                stack.push(far);
                            }
                            next = Some((node.child[slot], cnear));
                        }
                    }
                }
                if let Some(nx) = next {
                    current = nx;
                    continue;
                }
            }
            match stack.pop() {
                Some(c) => current = c,
                None => return,
            }
        }
    }
}

/// Hints that `lines` cache lines from `p` will be read soon. Never faults: a
/// prefetch of any address is harmless.
#[inline(always)]
fn prefetch(p: *const u8, lines: usize) {
    #[cfg(target_arch = "x86_64")]
    for k in 0..lines {
        // SAFETY: prefetch instructions do not access memory architecturally and
        // cannot fault; SSE is part of the x86-64 baseline.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                p.wrapping_add(64 * k) as *const i8,
            )
        };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (p, lines);
}

/// f32 → u32 preserving order (negative below positive, -0 below +0).
#[inline(always)]
fn ordered(x: f32) -> u32 {
    let b = x.to_bits();
    if b >> 31 == 1 { !b } else { b | 0x8000_0000 }
}

/// The inverse of [`ordered`].
#[inline(always)]
fn unordered(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & 0x7fff_ffff } else { !k })
}

/// The traversal stack: 64 entries inline, more spill into a Vec (never clamped).
struct Stack {
    inline: [(u32, f32); 64],
    len: usize,
    spill: Vec<(u32, f32)>,
}

impl Stack {
    #[inline(always)]
    fn new() -> Stack {
        Stack {
            inline: [(0, 0.0); 64],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline(always)]
    fn push(&mut self, e: (u32, f32)) {
        if self.len < 64 {
            self.inline[self.len] = e;
        } else {
            self.spill.push(e);
        }
        self.len += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        if self.len >= 64 {
            self.spill.pop()
        } else {
            Some(self.inline[self.len])
        }
    }
}

/// Triangles whose boxes are bit-identical become one tree primitive: obvhs builds a
/// linear chain over many coincident boxes (100k take minutes and overflow the
/// stack), while one primitive per distinct box keeps the tree balanced. Returns
/// the boxes to build over and, when any box repeats, the triangle ids of each
/// (ascending).
fn group_identical(ids: &[u32], boxes: Vec<Aabb>) -> (Vec<Aabb>, Option<Vec<Vec<u32>>>) {
    use std::collections::HashMap;
    let key = |b: &Aabb| {
        let (mn, mx) = (b.min.to_array(), b.max.to_array());
        [mn[0], mn[1], mn[2], mx[0], mx[1], mx[2]].map(|x| (x + 0.0).to_bits())
    };
    let mut first: HashMap<[u32; 6], u32, std::hash::BuildHasherDefault<FxHasher>> =
        HashMap::with_capacity_and_hasher(boxes.len(), Default::default());
    let mut group_of = Vec::with_capacity(boxes.len());
    for b in &boxes {
        let next = first.len() as u32;
        group_of.push(*first.entry(key(b)).or_insert(next));
    }
    if first.len() == boxes.len() {
        return (boxes, None);
    }
    let mut unique = Vec::with_capacity(first.len());
    let mut members: Vec<Vec<u32>> = Vec::with_capacity(first.len());
    for (k, &g) in group_of.iter().enumerate() {
        if g as usize == members.len() {
            unique.push(boxes[k]);
            members.push(Vec::new());
        }
        members[g as usize].push(ids[k]);
    }
    (unique, Some(members))
}

/// A small fast hasher for the box keys (FxHash's multiply-rotate).
#[derive(Default)]
struct FxHasher(u64);

impl std::hash::Hasher for FxHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64);
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

fn hit(h: TriangleHit, triangle: u32) -> Hit {
    Hit {
        t: h.t,
        u: h.u,
        v: h.v,
        triangle,
    }
}

/// Sorts hits by (t, triangle) and keeps one hit per triangle (a triangle can sit in
/// several leaves when the builder splits it).
pub fn sort_and_dedupe(hits: &mut Vec<Hit>) {
    hits.sort_unstable_by(|a, b| a.t.total_cmp(&b.t).then(a.triangle.cmp(&b.triangle)));
    let mut seen = std::collections::HashSet::new();
    hits.retain(|h| seen.insert(h.triangle));
}

/// Brute force over every hittable triangle: the oracle the tests compare with.
pub mod brute {
    use super::*;

    pub fn closest<K: Kernel>(kernel: K, scene: &Scene, ray: &TraceRay) -> Option<Hit> {
        let mut hits = Vec::new();
        all(kernel, scene, ray, &mut hits);
        hits.first().copied()
    }

    pub fn all<K: Kernel>(kernel: K, scene: &Scene, ray: &TraceRay, out: &mut Vec<Hit>) {
        out.clear();
        let p = kernel.prepare(ray.origin, ray.direction);
        for (i, tri) in scene.triangles.iter().enumerate() {
            if scene.valid[i]
                && let Some(h) = K::intersect(&p, tri, ray.tmin, ray.tmax)
            {
                out.push(hit(h, i as u32));
            }
        }
        sort_and_dedupe(out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stack_spills_past_its_inline_part_and_pops_in_order() {
        let mut s = Stack::new();
        for i in 0..200u32 {
            s.push((i, i as f32));
        }
        for i in (0..200u32).rev() {
            assert_eq!(s.pop(), Some((i, i as f32)));
        }
        assert_eq!(s.pop(), None);
    }

    #[test]
    fn ordered_keys_sort_like_floats_and_round_trip() {
        let xs = [
            f32::NEG_INFINITY,
            -1e30,
            -1.0,
            -0.0,
            0.0,
            1e-40,
            1.0,
            3e38,
            f32::INFINITY,
        ];
        for w in xs.windows(2) {
            assert!(ordered(w[0]) < ordered(w[1]), "{} < {}", w[0], w[1]);
        }
        for x in xs {
            assert_eq!(unordered(ordered(x)).to_bits(), x.to_bits());
        }
    }
}
