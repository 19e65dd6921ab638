//! The acceleration structure: an 8-wide tree over the hittable triangles, built
//! from a binary tree (obvhs's PLOC, or [`sah`] for `--build high`) by [`collapse`]
//! and traversed by raypick's own loop.
//!
//! obvhs builds the binary tree; raypick uses neither its CwBvh nor its traversal,
//! whose behaviour gives wrong answers (../shared/HAZARDS.md: `-0.0` directions,
//! axis-parallel rays, a 1e-4 near clamp, hits at `tmax` rejected, a stack that clamps
//! silently). Nodes hold exact f32 child boxes; the loop tests them with a slab test
//! widened by the rounding bound of Ize 2013 (see [`node`]), honours `[tmin, tmax]`
//! inclusively, and uses a growable stack. Leaves are blocks of four triangles in
//! tree order, tested four at a time. Callers see triangle ids, never block lanes.
//! Groups of rays are walked in lockstep, coherent ones as packets ([`packet`]);
//! every ray gets the answer it gets alone.
//!
//! Queries: [`Bvh::closest`], [`Bvh::any`] and [`Bvh::all`] (every hit sorted by t,
//! one per triangle; `crate::query::crossing` turns those into surface-crossing counts).
//! Ties in `closest` go to the lowest triangle id, so results do not depend on the
//! tree.

use crate::intersect::{Kernel, TriBlock, TriangleHit};
pub use crate::ray::Ray;
use crate::scene::Scene;
pub mod collapse;
pub mod node;
pub mod packet;
pub mod sah;

use glam::Vec3;
pub use node::SimdPath;
use node::{ChildTest, RayConsts, WideNode};
use obvhs::aabb::Aabb;
use rayon::prelude::*;

/// A hit as the BVH reports it: triangle id plus the kernel's answer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub u: f32,
    pub v: f32,
    pub triangle: u32,
}

/// How much effort the builder spends: a better tree traces faster.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BuildQuality {
    /// Pick from the amount of work: few rays, fastest build.
    #[default]
    Auto,
    /// PLOC, short search radius.
    Fastest,
    /// PLOC plus a little reinsertion.
    Fast,
    /// PLOC plus more reinsertion.
    Medium,
    /// Top-down binned SAH ([`sah`]): 1.15-1.25× the build time of `fastest`,
    /// 5-15% faster tracing (bench/notes.md).
    High,
}

impl BuildQuality {
    /// Resolves `Auto` for an expected number of rays and triangles.
    pub fn resolve(self, rays: Option<u64>, triangles: usize) -> BuildQuality {
        // Measured (bench/notes.md): on the benchmark scenes `high` (SAH) traces
        // 5-15% faster than `fastest` and builds 15-25% later (about 0.1 s per
        // million triangles on two cores), and beats `fast` on both; so `fastest`
        // wins unless the rays outnumber the triangles several times, and without
        // a ray count (a pipe) `high` bounds the loss either way.
        match (self, rays) {
            (BuildQuality::Auto, Some(n)) if n < (triangles as u64).saturating_mul(4) => {
                BuildQuality::Fastest
            }
            (BuildQuality::Auto, _) => BuildQuality::High,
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
            BuildQuality::Fast => P::fast_build(),
            BuildQuality::Medium => P::medium_build(),
            // Built by `sah`, not PLOC (and `Auto` is resolved before); these
            // parameters are unused.
            BuildQuality::High | BuildQuality::Auto => P::medium_build(),
        }
    }
}

/// How many rays [`Bvh::closest_many`] and [`Bvh::any_many`] walk in lockstep
/// (a lane takes the next ray when its ray is done).
pub const LANES: usize = 8;
const PREFETCH: bool = true;

/// [`prefetch`] of a child: node `child` (`leaf` false) or a leaf's first block.
/// The address is picked without a branch (whether a child is a leaf is a coin
/// toss to the branch predictor), and four lines are asked for either way: a
/// block spans three, and the fourth costs less than the branch did.
#[inline(always)]
fn prefetch_child(bvh: &Bvh, child: u32, leaf: bool) {
    let node = bvh.nodes.as_ptr().wrapping_add(child as usize) as *const u8;
    let block = bvh.blocks.as_ptr().wrapping_add(child as usize) as *const u8;
    let p = std::hint::select_unpredictable(leaf, block, node);
    prefetch::<{ lines::<WideNode>() }>(p);
}

/// The built tree and the triangles in tree order.
pub struct Bvh {
    nodes: Vec<WideNode>,
    /// Leaf triangles, four per block, in tree order.
    blocks: Vec<TriBlock>,
    /// Number of triangles in the tree.
    triangles: usize,
    /// The child-test implementation in use.
    path: SimdPath,
}

impl Bvh {
    /// Builds over the hittable triangles of `scene`: obvhs builds a binary tree
    /// (PLOC, plus reinsertion for the better qualities; [`sah`] for `High`),
    /// [`collapse`] turns it into
    /// 8-wide nodes and leaf blocks. Runs on a thread with a large stack, in case a
    /// degenerate input makes obvhs's tree very deep.
    pub fn build(scene: &Scene, quality: BuildQuality) -> Bvh {
        let ids: Vec<u32> = (0..scene.triangles().len() as u32)
            .filter(|&i| scene.valid()[i as usize])
            .collect();
        let path = SimdPath::detect();
        if ids.is_empty() {
            return Bvh {
                nodes: Vec::new(),
                blocks: Vec::new(),
                triangles: 0,
                path,
            };
        }
        let boxes: Vec<Aabb> = ids
            .par_iter()
            .map(|&i| {
                let [a, b, c] = scene.triangles()[i as usize];
                Aabb::new(a.min(b).min(c).into(), a.max(b).max(c).into())
            })
            .collect();
        let (aabbs, members) = group_identical(&ids, boxes);
        let quality = quality.resolve(None, ids.len());
        let params = quality.params();
        let bvh2 = std::thread::scope(|s| {
            std::thread::Builder::new()
                .name("raypick-build".into())
                .stack_size(1 << 30)
                .spawn_scoped(s, || {
                    if quality == BuildQuality::High {
                        return sah::build(&aabbs);
                    }
                    let indices = (0..aabbs.len() as u32).collect();
                    let mut bvh2 = obvhs::ploc::PlocBuilder::with_capacity(aabbs.len()).build(
                        params.ploc_search_distance,
                        &aabbs,
                        indices,
                        params.sort_precision,
                        params.search_depth_threshold,
                    );
                    obvhs::bvh2::reinsertion::ReinsertionOptimizer::default().run(
                        &mut bvh2,
                        params.reinsertion_batch_ratio,
                        None,
                    );
                    bvh2
                })
                .expect("spawning the BVH build thread")
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
        });
        drop(aabbs);
        let members = match &members {
            None => collapse::Members::One(&ids),
            Some((offsets, flat)) => collapse::Members::Groups { offsets, flat },
        };
        let wide = collapse::collapse(&bvh2, members, scene.triangles());
        drop(bvh2);
        Bvh {
            nodes: wide.nodes,
            blocks: wide.blocks,
            triangles: ids.len(),
            path,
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

    /// Number of tree nodes (for statistics).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of triangles in the tree.
    pub fn len(&self) -> usize {
        self.triangles
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Calls `hit(id, h, tmax)` for every triangle of the leaf `first..` (`count`
    /// triangles) the kernel hits within `[tmin, *tmax]`, in lane order; `hit` may shrink
    /// `tmax` (later blocks are tested against the new value) and returns false to
    /// stop.
    #[inline(always)]
    fn leaf<K: Kernel>(
        &self,
        p: &K::Prepared,
        first: u32,
        count: u32,
        tmin: f32,
        tmax: &mut f32,
        mut hit: impl FnMut(u32, TriangleHit, &mut f32) -> bool,
    ) -> bool {
        let mut left = count;
        let mut b = first as usize;
        while left > 0 {
            let lanes = if left >= 4 { 0xf } else { (1 << left) - 1 };
            let block = &self.blocks[b];
            let hits = K::intersect_block(p, block, lanes, tmin, *tmax);
            let mut m = hits.mask;
            while m != 0 {
                let lane = m.trailing_zeros() as usize;
                m &= m - 1;
                let h = TriangleHit {
                    t: hits.t[lane],
                    u: hits.u[lane],
                    v: hits.v[lane],
                };
                if !hit(block.id[lane], h, tmax) {
                    return false;
                }
            }
            left = left.saturating_sub(4);
            b += 1;
        }
        true
    }

    /// The closest-hit visit of a leaf: keeps in `best` the accepted hit that is
    /// nearer than it, or as near on a lower triangle id, and shrinks `tmax` to it.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn closest_leaf<K: Kernel>(
        &self,
        p: &K::Prepared,
        first: u32,
        count: u32,
        tmin: f32,
        tmax: &mut f32,
        accept: &impl Fn(u32) -> bool,
        best: &mut Option<Hit>,
    ) -> bool {
        self.leaf::<K>(p, first, count, tmin, tmax, |id, h, tmax| {
            if accept(id) && best.is_none_or(|b| h.t < b.t || (h.t == b.t && id < b.triangle)) {
                *best = Some(hit(h, id));
                *tmax = h.t;
            }
            true
        })
    }

    /// The `any` visit of a leaf: the first accepted hit goes into `found` and
    /// stops the walk (returns false).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn any_leaf<K: Kernel>(
        &self,
        p: &K::Prepared,
        first: u32,
        count: u32,
        tmin: f32,
        tmax: &mut f32,
        accept: &impl Fn(u32) -> bool,
        found: &mut Option<Hit>,
    ) -> bool {
        self.leaf::<K>(p, first, count, tmin, tmax, |id, h, _| {
            if accept(id) {
                *found = Some(hit(h, id));
                return false;
            }
            true
        })
    }

    /// The nearest hit in `[tmin, tmax]`; ties go to the lowest triangle id.
    pub fn closest<K: Kernel>(
        &self,
        kernel: K,
        ray: &Ray,
        accept: impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        self.one::<K, false>(kernel, ray, &accept)
    }

    /// Some hit in `[tmin, tmax]`: the first one found, children taken in slot
    /// order (the order the build laid them out in, the same for every ray:
    /// leaves first, then larger boxes, see `collapse`).
    pub fn any<K: Kernel>(
        &self,
        kernel: K,
        ray: &Ray,
        accept: impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        self.one::<K, true>(kernel, ray, &accept)
    }

    /// [`Bvh::closest`] for each of `rays` into `out` (same length): the same
    /// answers, computed [`LANES`] rays at a time in lockstep, or eight coherent rays
    /// as a packet.
    pub fn closest_many<K: Kernel>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        self.many::<K, false>(kernel, rays, &accept, out)
    }

    /// [`Bvh::any`] for each of `rays` into `out` (same length): the same answers,
    /// computed [`LANES`] rays at a time in lockstep, or eight coherent rays as a
    /// packet.
    pub fn any_many<K: Kernel>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        self.many::<K, true>(kernel, rays, &accept, out)
    }

    /// The leaf visit of `any` (`ANY`) or of a closest-hit query.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn leaf_visit<K: Kernel, const ANY: bool>(
        &self,
        p: &K::Prepared,
        first: u32,
        count: u32,
        tmin: f32,
        tmax: &mut f32,
        accept: &impl Fn(u32) -> bool,
        hit: &mut Option<Hit>,
    ) -> bool {
        if ANY {
            self.any_leaf::<K>(p, first, count, tmin, tmax, accept, hit)
        } else {
            self.closest_leaf::<K>(p, first, count, tmin, tmax, accept, hit)
        }
    }

    /// One ray's `any` (`ANY`) or closest hit.
    fn one<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        ray: &Ray,
        accept: &impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        let p = kernel.prepare(ray.origin, ray.direction);
        let mut hit = None;
        let mut tmax = ray.tmax;
        self.traverse::<ANY>(ray, &mut tmax, |first, count, tmax| {
            self.leaf_visit::<K, ANY>(&p, first, count, ray.tmin, tmax, accept, &mut hit)
        });
        hit
    }

    /// `any` (`ANY`) or closest hits of `rays` into `out`: coherent groups of eight
    /// as packets, the runs of other rays streamed through [`LANES`] walkers
    /// ([`Bvh::stream`]).
    fn many<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        assert_eq!(rays.len(), out.len());
        // Set up on first use and reused by every run.
        let mut lanes: Option<Lanes<K, ANY>> = None;
        // `run..at`: rays since the last packet, not yet traced.
        let (mut run, mut at) = (0, 0);
        for rs in rays.chunks(packet::PACKET) {
            let end = at + rs.len();
            if let Ok(rs) = <&[Ray; packet::PACKET]>::try_from(rs)
                && self.coherent(rs)
            {
                let (before, os) = (&rays[run..at], &mut out[run..at]);
                self.stream::<K, ANY>(kernel, before, accept, os, &mut lanes);
                self.packet::<K, ANY>(kernel, rs, accept, &mut out[at..end]);
                run = end;
            }
            at = end;
        }
        self.stream::<K, ANY>(kernel, &rays[run..], accept, &mut out[run..], &mut lanes);
    }

    /// `any` (`ANY`) or closest hits of `rays` into `out`, [`LANES`] walks at a
    /// time in lockstep ([`Bvh::walk_stream`]); `lanes`, the walkers' state, is set
    /// up here on first use. Dispatches to the child test of [`Bvh::simd_path`].
    fn stream<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
        lanes: &mut Option<Lanes<K, ANY>>,
    ) {
        if rays.is_empty() {
            return;
        }
        if self.nodes.is_empty() {
            out.fill(None);
            return;
        }
        let lanes = lanes.get_or_insert_with(|| Lanes::new(kernel));
        match self.path {
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => {
                // SAFETY: `path` is Avx2 only when `SimdPath::available` found AVX2
                // and the bit-manipulation features (`build`, `set_simd_path`).
                unsafe { self.stream_avx2::<K, ANY>(kernel, rays, accept, out, lanes) }
            }
            // SAFETY: the scalar test needs no CPU feature.
            _ => unsafe {
                self.walk_stream::<node::Scalar, K, ANY>(kernel, rays, accept, out, lanes)
            },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn stream_avx2<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
        lanes: &mut Lanes<K, ANY>,
    ) {
        // SAFETY: this function is compiled for and only called on CPUs with
        // `SimdPath::Avx2`'s features.
        unsafe { self.walk_stream::<node::Avx2, K, ANY>(kernel, rays, accept, out, lanes) }
    }

    /// [`LANES`] walkers stepped in turn, one step each: every ray's walk is
    /// exactly its own single-ray walk (same order, same answers), but the
    /// independent walks overlap their memory and arithmetic latencies. A walker
    /// whose ray is done takes the next ray at once, so all lanes stay busy to the
    /// end of the run. Rays with `tmin < 0` (the signed child test) are traced one
    /// at a time as they come. The tree is not empty.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn walk_stream<T: ChildTest, K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
        lanes: &mut Lanes<K, ANY>,
    ) {
        let mut next = 0;
        // The next ray a walker can take; signed ones are traced on the way.
        let mut take = |out: &mut [Option<Hit>]| {
            while next < rays.len() {
                let i = next;
                next += 1;
                if signed(rays[i].tmin) {
                    out[i] = self.one::<K, ANY>(kernel, &rays[i], accept);
                } else {
                    return Some(i);
                }
            }
            None
        };
        let mut live: u32 = 0;
        for l in 0..LANES {
            if let Some(i) = take(out) {
                lanes.start(l, i, &rays[i], kernel);
                live |= 1 << l;
            }
        }
        while live != 0 {
            for l in 0..LANES {
                if live & (1 << l) == 0 {
                    continue;
                }
                let Lanes {
                    ws,
                    p,
                    idx,
                    tmax,
                    hits,
                } = &mut *lanes;
                let (pl, hit, tmin) = (&p[l], &mut hits[l], rays[idx[l]].tmin);
                // SAFETY: forwarded from the caller.
                let more = unsafe {
                    ws[l].step::<T>(self, &mut tmax[l], &mut |f, c, t: &mut f32| {
                        self.leaf_visit::<K, ANY>(pl, f, c, tmin, t, accept, hit)
                    })
                };
                if more {
                    continue;
                }
                out[idx[l]] = hits[l];
                match take(out) {
                    Some(i) => lanes.start(l, i, &rays[i], kernel),
                    None => live &= !(1 << l),
                }
            }
        }
    }

    /// Every hit in `[tmin, tmax]`, sorted by (t, triangle), one per triangle.
    pub fn all<K: Kernel>(
        &self,
        kernel: K,
        ray: &Ray,
        accept: impl Fn(u32) -> bool,
        out: &mut Vec<Hit>,
    ) {
        out.clear();
        let p = kernel.prepare(ray.origin, ray.direction);
        let mut tmax = ray.tmax;
        self.traverse::<false>(ray, &mut tmax, |first, count, tmax| {
            self.leaf::<K>(&p, first, count, ray.tmin, tmax, |id, h, _| {
                if accept(id) {
                    out.push(hit(h, id));
                }
                true
            })
        });
        sort_and_dedupe(out);
    }

    /// Walks every leaf whose box the ray may cross within `[tmin, *tmax]`, nearest
    /// boxes first; `visit(first_block, count, tmax)` may shrink `tmax`, and returning
    /// false stops the walk. Dispatches to the child test of [`Bvh::simd_path`].
    #[inline(always)]
    fn traverse<const SLOT_ORDER: bool>(
        &self,
        ray: &Ray,
        tmax: &mut f32,
        visit: impl FnMut(u32, u32, &mut f32) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let signed = signed(ray.tmin);
        match (self.path, signed) {
            #[cfg(target_arch = "x86_64")]
            (SimdPath::Avx2, false) => {
                // SAFETY: `path` is Avx2 only when `SimdPath::available` found AVX2
                // and the bit-manipulation features (`build`, `set_simd_path`).
                unsafe { self.traverse_avx2::<false, SLOT_ORDER>(ray, tmax, visit) }
            }
            #[cfg(target_arch = "x86_64")]
            (SimdPath::Avx2, true) => {
                // SAFETY: as above.
                unsafe { self.traverse_avx2::<true, SLOT_ORDER>(ray, tmax, visit) }
            }
            // SAFETY: the scalar test needs no CPU feature.
            (_, false) => unsafe { self.walk::<node::Scalar, false, SLOT_ORDER>(ray, tmax, visit) },
            (_, true) => unsafe { self.walk::<node::Scalar, true, SLOT_ORDER>(ray, tmax, visit) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn traverse_avx2<const SIGNED: bool, const SLOT_ORDER: bool>(
        &self,
        ray: &Ray,
        tmax: &mut f32,
        visit: impl FnMut(u32, u32, &mut f32) -> bool,
    ) {
        // SAFETY: this function is compiled for and only called on CPUs with
        // `SimdPath::Avx2`'s features.
        unsafe { self.walk::<node::Avx2, SIGNED, SLOT_ORDER>(ray, tmax, visit) }
    }

    /// The traversal loop for one ray: a [`Walker`] stepped to the end.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn walk<T: ChildTest, const SIGNED: bool, const SLOT_ORDER: bool>(
        &self,
        ray: &Ray,
        tmax: &mut f32,
        mut visit: impl FnMut(u32, u32, &mut f32) -> bool,
    ) {
        let mut w = Walker::<SIGNED, SLOT_ORDER>::new(ray, *tmax);
        // SAFETY: forwarded from the caller.
        while unsafe { w.step::<T>(self, tmax, &mut visit) } {}
    }
}

/// The lanes of [`Bvh::walk_stream`]: each lane's walker, its ray's prepared
/// kernel data, index, `tmax` and hit so far. A few kilobytes (each walker's
/// stack), so set up once per batch, not once per run.
struct Lanes<K: Kernel, const ANY: bool> {
    ws: [Walker<false, ANY>; LANES],
    p: [K::Prepared; LANES],
    idx: [usize; LANES],
    tmax: [f32; LANES],
    hits: [Option<Hit>; LANES],
}

impl<K: Kernel, const ANY: bool> Lanes<K, ANY> {
    fn new(kernel: K) -> Self {
        let idle = Ray {
            origin: Vec3::ZERO,
            direction: Vec3::Z,
            tmin: 0.0,
            tmax: 0.0,
        };
        Lanes {
            ws: std::array::from_fn(|_| Walker::new(&idle, 0.0)),
            p: std::array::from_fn(|_| kernel.prepare(idle.origin, idle.direction)),
            idx: [0; LANES],
            tmax: [0.0; LANES],
            hits: [None; LANES],
        }
    }

    /// Starts lane `l` on ray `i`, `ray`.
    #[inline(always)]
    fn start(&mut self, l: usize, i: usize, ray: &Ray, kernel: K) {
        (self.idx[l], self.tmax[l], self.hits[l]) = (i, ray.tmax, None);
        self.ws[l].reset(ray, ray.tmax);
        self.p[l] = kernel.prepare(ray.origin, ray.direction);
    }
}

/// One ray's traversal state, advanced a node or a leaf at a time by
/// [`Walker::step`]. Children the ray enters are taken nearest first, ties by slot
/// (with `SLOT_ORDER`, for `any`: in slot order): one child is entered directly, the
/// nearer of two is entered and the other pushed, three or more are written
/// straight to their sorted places ([`node::ChildTest::farther`], no compare-and-
/// move loop) and the nearest popped. Popped entries farther than the current
/// `tmax` are dropped.
struct Walker<const SIGNED: bool, const SLOT_ORDER: bool> {
    r: RayConsts,
    /// What boxes are compared with (see `node::ChildTest`); follows `tmax`.
    limit: f32,
    cur: Entry,
    near: [f32; 8],
    stack: Stack,
}

impl<const SIGNED: bool, const SLOT_ORDER: bool> Walker<SIGNED, SLOT_ORDER> {
    #[inline(always)]
    fn new(ray: &Ray, tmax: f32) -> Self {
        let (r, limit, cur) = Self::start(ray, tmax);
        Walker {
            r,
            limit,
            cur,
            near: [0.0; 8],
            stack: Stack::new(),
        }
    }

    /// Starts the walk of another ray, keeping the stack's allocation.
    #[inline(always)]
    fn reset(&mut self, ray: &Ray, tmax: f32) {
        (self.r, self.limit, self.cur) = Self::start(ray, tmax);
        self.stack.clear();
    }

    /// A walk's starting state: the ray's constants, the limit for `tmax`, and
    /// the root as the current entry.
    #[inline(always)]
    fn start(ray: &Ray, tmax: f32) -> (RayConsts, f32, Entry) {
        let root = Entry {
            child: 0,
            count: 0,
            dist: ray.tmin,
        };
        let r = RayConsts::new(ray.origin, ray.direction, ray.tmin);
        (r, Self::widen(tmax), root)
    }

    #[inline(always)]
    fn widen(t: f32) -> f32 {
        if SIGNED { t } else { node::widen_tmax(t) }
    }

    /// Tests the current node, or visits the current leaf, and moves on; false when
    /// the walk is over (nothing left, or `visit` said stop).
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn step<T: ChildTest>(
        &mut self,
        bvh: &Bvh,
        tmax: &mut f32,
        visit: &mut impl FnMut(u32, u32, &mut f32) -> bool,
    ) -> bool {
        if self.cur.count == 0 {
            let node = &bvh.nodes[self.cur.child as usize];
            // SAFETY: forwarded from the caller.
            let mask = unsafe { T::test::<SIGNED>(node, &self.r, self.limit, &mut self.near) };
            if mask != 0 {
                let near = &self.near;
                let entry = |slot: u32| Entry {
                    child: node.child[slot as usize],
                    count: node.count[slot as usize] as u32,
                    // In slot order the key is the slot (the two-child case
                    // compares it; `places` ignores it).
                    dist: if SLOT_ORDER {
                        slot as f32
                    } else {
                        near[slot as usize]
                    },
                };
                let a = mask.trailing_zeros();
                let rest = mask & (mask - 1);
                if rest == 0 {
                    self.cur = entry(a);
                    if PREFETCH {
                        // The walk comes back to it after the other rays' steps.
                        prefetch_child(bvh, self.cur.child, self.cur.count != 0);
                    }
                    return true;
                }
                // Ask for the children's memory now, so their cache misses overlap
                // instead of queueing one after another.
                let mut m = if PREFETCH { mask } else { 0 };
                while m != 0 {
                    let slot = m.trailing_zeros() as usize;
                    m &= m - 1;
                    prefetch_child(bvh, node.child[slot], node.inner & (1 << slot) == 0);
                }
                self.stack.make_room();
                if rest & (rest - 1) == 0 {
                    let (ea, eb) = (entry(a), entry(rest.trailing_zeros()));
                    // Whether the second is nearer is a coin toss: no branch.
                    let (far, near) =
                        std::hint::select_unpredictable(eb.dist < ea.dist, (ea, eb), (eb, ea));
                    self.stack.push(far);
                    self.cur = near;
                    return true;
                }
                // Each child goes straight to its place, no compare-and-move loop.
                // SAFETY: forwarded from the caller.
                let place = unsafe { places::<T, SLOT_ORDER>(&self.near, mask) };
                self.stack
                    .push_placed(mask, &place, |slot| entry(slot as u32));
                self.cur = self.stack.pop_unchecked();
                return true;
            }
        } else {
            if !visit(self.cur.child, self.cur.count, tmax) {
                return false;
            }
            self.limit = Self::widen(*tmax);
        }
        loop {
            match self.stack.pop() {
                // In slot order `dist` is a key, not a distance; `any` never
                // shrinks `tmax`, so there is nothing to drop.
                Some(e) if SLOT_ORDER || e.dist <= self.limit => {
                    self.cur = e;
                    return true;
                }
                Some(_) => {}
                None => return false,
            }
        }
    }
}

/// A child waiting on the traversal stack: node index (`count == 0`) or leaf
/// (first block, triangle count), and the distance at which the ray enters its box.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    child: u32,
    count: u32,
    dist: f32,
}

/// Hints that the `LINES` cache lines from the one `p` is in will be read soon (a
/// `WideNode` is four lines from its aligned start; a `TriBlock`, 160 bytes at a
/// multiple of 32, three; see [`lines`]). Never faults: a prefetch of any address
/// is harmless.
#[inline(always)]
fn prefetch<const LINES: usize>(p: *const u8) {
    #[cfg(target_arch = "x86_64")]
    {
        let first = p as usize & !63;
        for k in 0..LINES {
            // SAFETY: prefetch instructions do not access memory architecturally
            // and cannot fault; SSE is part of the x86-64 baseline.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                    first.wrapping_add(64 * k) as *const i8,
                )
            };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Cache lines a `T` at an address aligned to `align_of::<T>()` can span.
const fn lines<T>() -> usize {
    let (size, align) = (size_of::<T>(), align_of::<T>());
    let slack = 64_usize.saturating_sub(align);
    (size + slack).div_ceil(64)
}

/// What the traversal stacks hold: a copyable entry with a filler value.
trait StackEntry: Copy {
    const EMPTY: Self;
}

impl StackEntry for Entry {
    const EMPTY: Entry = Entry {
        child: 0,
        count: 0,
        dist: 0.0,
    };
}

/// Where the children in `mask` go on the stack (see [`Stack::push_placed`]):
/// nearest by `near` on top, ties by lowest slot; with `SLOT_ORDER` (`any`), by
/// slot alone.
///
/// # Safety
/// The CPU must support `T`'s instruction set.
#[inline(always)]
unsafe fn places<T: ChildTest, const SLOT_ORDER: bool>(near: &[f32; 8], mask: u32) -> [u32; 8] {
    if SLOT_ORDER {
        std::array::from_fn(|i| (mask >> i >> 1).count_ones())
    } else {
        // SAFETY: forwarded from the caller.
        unsafe { T::farther(near, mask) }
    }
}

/// The traversal stack: [`INLINE`] entries inline; when a node's children would not
/// fit, the bottom half moves to a Vec (and comes back when the inline part
/// empties), so the stack is never clamped and the top is always contiguous.
struct Stack<E: StackEntry = Entry> {
    inline: [E; INLINE],
    len: usize,
    spill: Vec<E>,
}

/// Entries a [`Stack`] holds inline.
const INLINE: usize = 64;

impl<E: StackEntry> Stack<E> {
    #[inline(always)]
    fn new() -> Self {
        Stack {
            inline: [E::EMPTY; INLINE],
            len: 0,
            spill: Vec::new(),
        }
    }

    /// Empties the stack.
    #[inline(always)]
    fn clear(&mut self) {
        self.len = 0;
        self.spill.clear();
    }

    /// Makes room for eight pushes.
    #[inline(always)]
    fn make_room(&mut self) {
        if self.len + 8 > INLINE {
            self.spill_bottom();
        }
    }

    #[cold]
    fn spill_bottom(&mut self) {
        let half = INLINE / 2;
        self.spill.extend_from_slice(&self.inline[..half]);
        self.inline.copy_within(half..self.len, 0);
        self.len -= half;
    }

    /// Pushes after [`Stack::make_room`] (at most eight times).
    #[inline(always)]
    fn push(&mut self, e: E) {
        self.inline[self.len] = e;
        self.len += 1;
    }

    /// Pushes the entries of the slots in `mask` (after [`Stack::make_room`]),
    /// slot `s`'s `place[s]` above the current top ([`places`]).
    #[inline(always)]
    fn push_placed(&mut self, mask: u32, place: &[u32; 8], entry: impl Fn(usize) -> E) {
        let base = self.len;
        let mut m = mask;
        while m != 0 {
            let slot = m.trailing_zeros() as usize;
            m &= m - 1;
            self.inline[base + place[slot] as usize] = entry(slot);
        }
        self.len += mask.count_ones() as usize;
    }

    /// Pops right after pushes (the inline part is not empty).
    #[inline(always)]
    fn pop_unchecked(&mut self) -> E {
        self.len -= 1;
        self.inline[self.len]
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<E> {
        if self.len == 0 {
            if self.spill.is_empty() {
                return None;
            }
            self.refill();
        }
        self.len -= 1;
        Some(self.inline[self.len])
    }

    #[cold]
    fn refill(&mut self) {
        let k = self.spill.len().min(INLINE / 2);
        let from = self.spill.len() - k;
        self.inline[..k].copy_from_slice(&self.spill[from..]);
        self.spill.truncate(from);
        self.len = k;
    }
}

/// CSR `(offsets, flat)`: tree primitive `p`'s triangles are
/// `flat[offsets[p]..offsets[p + 1]]`.
type Groups = (Vec<u32>, Vec<u32>);

/// Whether a ray with this `tmin` needs the signed child test (`tmin < 0`, or NaN).
#[inline(always)]
fn signed(tmin: f32) -> bool {
    tmin.is_nan() || tmin < 0.0
}

/// Triangles whose boxes are bit-identical become one tree primitive: obvhs builds a
/// linear chain over many coincident boxes (100k take minutes and overflow the
/// stack), while one primitive per distinct box keeps the tree balanced. Returns
/// the boxes to build over and, when any box repeats, each primitive's triangle ids
/// (ascending) as CSR `(offsets, flat)`; primitives are ordered by their first
/// triangle. Boxes are hashed and the hashes sorted in parallel; only runs of equal
/// hashes are compared exactly.
fn group_identical(ids: &[u32], boxes: Vec<Aabb>) -> (Vec<Aabb>, Option<Groups>) {
    let key = |b: &Aabb| {
        let (mn, mx) = (b.min.to_array(), b.max.to_array());
        [mn[0], mn[1], mn[2], mx[0], mx[1], mx[2]].map(|x| (x + 0.0).to_bits())
    };
    let hash = |b: &Aabb| {
        let mut h = 0u64;
        for x in key(b) {
            h = (h.rotate_left(5) ^ x as u64).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
        }
        h
    };
    let mut hashes: Vec<u64> = boxes.par_iter().map(hash).collect();
    hashes.par_sort_unstable();
    if !hashes.par_windows(2).any(|w| w[0] == w[1]) {
        return (boxes, None);
    }
    drop(hashes);
    // Some hashes repeat: sort (hash, index) and compare the runs exactly.
    let mut order: Vec<(u64, u32)> = boxes
        .par_iter()
        .enumerate()
        .map(|(i, b)| (hash(b), i as u32))
        .collect();
    order.par_sort_unstable();
    let mut leader: Vec<u32> = (0..boxes.len() as u32).collect();
    let mut run = Vec::new();
    for same in order.chunk_by(|a, b| a.0 == b.0).filter(|r| r.len() > 1) {
        run.clear();
        run.extend(same.iter().map(|&(_, i)| (key(&boxes[i as usize]), i)));
        run.sort_unstable();
        for group in run.chunk_by(|a, b| a.0 == b.0) {
            for &(_, i) in group {
                leader[i as usize] = group[0].1;
            }
        }
    }
    if leader.iter().enumerate().all(|(i, &l)| l == i as u32) {
        return (boxes, None);
    }
    // Primitive numbers in order of their leaders; members ascending.
    let mut number = vec![u32::MAX; boxes.len()];
    let mut unique = Vec::new();
    for (i, &l) in leader.iter().enumerate() {
        if l == i as u32 {
            number[i] = unique.len() as u32;
            unique.push(boxes[i]);
        }
    }
    let mut offsets = vec![0u32; unique.len() + 1];
    for &l in &leader {
        offsets[number[l as usize] as usize + 1] += 1;
    }
    for g in 0..unique.len() {
        offsets[g + 1] += offsets[g];
    }
    let mut next = offsets.clone();
    let mut flat = vec![0u32; ids.len()];
    for (i, &l) in leader.iter().enumerate() {
        let g = number[l as usize] as usize;
        flat[next[g] as usize] = ids[i];
        next[g] += 1;
    }
    (unique, Some((offsets, flat)))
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

    pub fn closest<K: Kernel>(kernel: K, scene: &Scene, ray: &Ray) -> Option<Hit> {
        let mut hits = Vec::new();
        all(kernel, scene, ray, &mut hits);
        hits.first().copied()
    }

    pub fn all<K: Kernel>(kernel: K, scene: &Scene, ray: &Ray, out: &mut Vec<Hit>) {
        out.clear();
        let p = kernel.prepare(ray.origin, ray.direction);
        for (i, tri) in scene.triangles().iter().enumerate() {
            if scene.valid()[i]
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

    fn e(i: u32, d: f32) -> Entry {
        Entry {
            child: i,
            count: 0,
            dist: d,
        }
    }

    #[test]
    fn auto_builds_fastest_for_few_rays_and_high_otherwise() {
        use BuildQuality::*;
        assert_eq!(Auto.resolve(Some(4), 1000), Fastest);
        assert_eq!(Auto.resolve(Some(3999), 1000), Fastest);
        assert_eq!(Auto.resolve(Some(4000), 1000), High);
        // Unknown (a pipe): the SAH tree.
        assert_eq!(Auto.resolve(None, 1000), High);
        assert_eq!(Auto.resolve(Some(0), 0), High);
        // An explicit quality is kept.
        for q in [Fastest, Fast, Medium, High] {
            assert_eq!(q.resolve(Some(1), 1_000_000), q);
            assert_eq!(q.resolve(None, 10), q);
        }
    }

    /// `any` takes children in slot order, so the collapse puts leaves first and
    /// then larger boxes first, on both builders.
    #[test]
    fn slots_hold_leaves_first_then_larger_boxes() {
        let scene = crate::generate::soup(3000, 10.0, 0.4, 5).to_scene();
        for quality in [BuildQuality::Fastest, BuildQuality::High] {
            let bvh = Bvh::build(&scene, quality);
            let (mut inner_seen, mut nodes_with_both) = (0, 0);
            for node in &bvh.nodes {
                let p = &node.planes;
                let mut last: Option<(bool, f32)> = None;
                for slot in (0..8).filter(|&s| node.valid & (1 << s) != 0) {
                    let e = [0, 2, 4].map(|a| p[a + 1][slot] - p[a][slot]);
                    let key = (
                        node.inner & (1 << slot) != 0,
                        e[0] * e[1] + e[1] * e[2] + e[2] * e[0],
                    );
                    if let Some((inner, area)) = last {
                        assert!(!inner || key.0, "{quality:?}: a leaf after an inner child");
                        assert!(
                            inner != key.0 || area >= key.1 * (1.0 - 1e-5),
                            "{quality:?}: a larger box later"
                        );
                        nodes_with_both += (!inner && key.0) as usize;
                    }
                    inner_seen += key.0 as usize;
                    last = Some(key);
                }
            }
            assert!(
                inner_seen > 10 && nodes_with_both > 0,
                "{quality:?}: a deep enough tree"
            );
        }
    }

    #[test]
    fn prefetches_cover_nodes_and_blocks() {
        assert_eq!(lines::<WideNode>(), 4);
        assert_eq!(lines::<TriBlock>(), 3);
        // `prefetch_child` asks for a node's lines whatever the child is.
        assert!(lines::<TriBlock>() <= lines::<WideNode>());
        // Any 32-byte aligned 160-byte block ends within three lines of its start.
        for offset in (0..64).step_by(align_of::<TriBlock>()) {
            let last = (offset + size_of::<TriBlock>() - 1) / 64;
            assert!(last < lines::<TriBlock>(), "offset {offset}");
        }
    }

    #[test]
    fn stack_spills_past_its_inline_part_and_pops_in_order() {
        let mut s = Stack::new();
        for i in 0..500u32 {
            if i % 8 == 0 {
                s.make_room();
            }
            s.push(e(i, i as f32));
        }
        assert!(!s.spill.is_empty());
        for i in (0..500u32).rev() {
            assert_eq!(s.pop(), Some(e(i, i as f32)));
        }
        assert_eq!(s.pop(), None);
    }

    /// The children of `mask` placed by `places` on every child-test path this
    /// CPU has, in the order they pop (an entry pushed before them pops last).
    fn pop_order<const SLOT_ORDER: bool>(near: &[f32; 8], mask: u32) -> Vec<Vec<u32>> {
        let mut paths = vec![SimdPath::Scalar];
        if SimdPath::Avx2.available() {
            paths.push(SimdPath::Avx2);
        }
        let mut orders = Vec::new();
        for path in paths {
            // SAFETY: only paths this CPU has.
            let place = unsafe {
                match path {
                    #[cfg(target_arch = "x86_64")]
                    SimdPath::Avx2 => places::<node::Avx2, SLOT_ORDER>(near, mask),
                    _ => places::<node::Scalar, SLOT_ORDER>(near, mask),
                }
            };
            let mut s = Stack::new();
            s.make_room();
            s.push(e(99, -1.0));
            s.make_room();
            s.push_placed(mask, &place, |slot| e(slot as u32, near[slot]));
            let mut order: Vec<u32> = std::iter::from_fn(|| s.pop().map(|x| x.child)).collect();
            assert_eq!(
                order.pop(),
                Some(99),
                "{path:?}: the entry below stays below"
            );
            orders.push(order);
        }
        orders
    }

    #[test]
    fn placed_children_pop_nearest_first_ties_by_lowest_slot() {
        let mut near = [9.0; 8];
        for (slot, d) in [(7, 3.0), (5, 1.0), (4, 3.0), (2, 1.0), (0, 2.0)] {
            near[slot] = d;
        }
        let mask = 0b1011_0101;
        for order in pop_order::<false>(&near, mask) {
            assert_eq!(order, [2, 5, 0, 4, 7]);
        }
        for order in pop_order::<true>(&near, mask) {
            assert_eq!(order, [0, 2, 4, 5, 7]);
        }
    }

    /// Placed children pop in the order of a stable sort by distance (so ties by
    /// slot), on both child-test paths, with ties, signed zeros and infinities;
    /// in slot order with `SLOT_ORDER`.
    #[test]
    fn placed_children_pop_in_stable_sorted_order() {
        let mut rng = crate::random::SplitMix64::new(11);
        let values = [
            0.0,
            -0.0,
            1.0,
            f32::NEG_INFINITY,
            2.5,
            f32::INFINITY,
            0.5,
            3.0,
        ];
        for _ in 0..20_000 {
            let mask = (rng.next_u64() & 0xff) as u32;
            let near: [f32; 8] = std::array::from_fn(|_| {
                let k = rng.next_u64() as usize;
                if k.is_multiple_of(3) {
                    rng.f32() * 4.0
                } else {
                    values[k % values.len()]
                }
            });
            let mut want: Vec<u32> = (0..8).filter(|&s| mask & (1 << s) != 0).collect();
            for got in pop_order::<true>(&near, mask) {
                assert_eq!(got, want, "slot order, mask {mask:#x}");
            }
            want.sort_by(|&a, &b| near[a as usize].partial_cmp(&near[b as usize]).unwrap());
            for got in pop_order::<false>(&near, mask) {
                assert_eq!(got, want, "mask {mask:#x} near {near:?}");
            }
        }
    }
}
