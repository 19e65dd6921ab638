//! Coherent rays (a pinhole camera's neighbouring pixels, an orthographic camera's)
//! traced as one packet: each node is fetched once for the whole packet and tested
//! against every ray still interested in it, so the node's memory latency and the
//! traversal decisions are shared, and the independent per-ray tests pipeline.
//!
//! Every ray gets exactly the answer it gets alone. For closest hits the packet
//! walks the tree in an order that suits the packet, not each ray's own near-to-far
//! order, and the closest hit does not depend on the order (ties go to the lowest
//! triangle id, and a box is dropped only when it lies beyond a ray's current hit).
//! For `any` the packet takes children in slot order, which is the order of every
//! ray's own walk, so each ray meets its leaves in the same sequence and stops at
//! the same first hit.

use super::node::{self, ChildTest, RayConsts};
use super::{Bvh, Hit, Ray, Stack, StackEntry, places};
use crate::intersect::Kernel;

/// Rays per packet.
pub const PACKET: usize = 8;

/// Whether two rays can share a walk: directions within about 6° (cosine at least
/// 0.995) and origins the same or at most `near` apart. Packets use it with a
/// fraction of the scene's size, `rays::order` with a fraction of a batch's extent.
#[inline]
pub fn alike(o0: glam::Vec3, d0: glam::Vec3, o1: glam::Vec3, d1: glam::Vec3, near: f32) -> bool {
    d0.dot(d1) >= 0.995 && (o0 == o1 || o0.distance(o1) <= near)
}

/// A child waiting on the packet's stack: what it is, which rays entered its box,
/// and the nearest of their entry distances (which `any`, walking in slot order,
/// does not read).
#[derive(Clone, Copy, Debug)]
struct Entry {
    child: u32,
    count: u32,
    rays: u32,
    dist: f32,
}

impl StackEntry for Entry {
    const EMPTY: Entry = Entry {
        child: 0,
        count: 0,
        rays: 0,
        dist: 0.0,
    };
}

impl Bvh {
    /// Whether `rays` are coherent enough to gain from a packet: all with
    /// `tmin >= 0`, directions within about 6° of the first, and origins together
    /// (the same point, or within 2% of the scene's size, as an orthographic
    /// camera's neighbouring pixels are).
    pub fn coherent(&self, rays: &[Ray; PACKET]) -> bool {
        let Some(root) = self.nodes.first() else {
            return false;
        };
        let mut lo = glam::Vec3::splat(f32::INFINITY);
        let mut hi = glam::Vec3::splat(f32::NEG_INFINITY);
        for slot in 0..8 {
            if root.valid & (1 << slot) != 0 {
                let p = &root.planes;
                lo = lo.min(glam::Vec3::new(p[0][slot], p[2][slot], p[4][slot]));
                hi = hi.max(glam::Vec3::new(p[1][slot], p[3][slot], p[5][slot]));
            }
        }
        let size = (hi - lo).length();
        let r0 = &rays[0];
        rays.iter().all(|r| {
            r.tmin >= 0.0 && alike(r.origin, r.direction, r0.origin, r0.direction, 0.02 * size)
        })
    }

    /// [`Bvh::closest`] (`ANY = false`) or [`Bvh::any`] (`ANY = true`) for each ray
    /// of a coherent packet (see [`Bvh::coherent`]), into `out`.
    pub(super) fn packet<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray; PACKET],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        match self.path {
            #[cfg(target_arch = "x86_64")]
            super::SimdPath::Avx2 => {
                // SAFETY: `path` is Avx2 only when `SimdPath::available` found AVX2
                // and the bit-manipulation features (`build`, `set_simd_path`).
                unsafe { self.packet_avx2::<K, ANY>(kernel, rays, accept, out) }
            }
            // SAFETY: the scalar test needs no CPU feature.
            _ => unsafe { self.packet_walk::<node::Scalar, K, ANY>(kernel, rays, accept, out) },
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,bmi1,bmi2,lzcnt,popcnt")]
    fn packet_avx2<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray; PACKET],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        // SAFETY: this function is compiled for and only called on CPUs with
        // `SimdPath::Avx2`'s features.
        unsafe { self.packet_walk::<node::Avx2, K, ANY>(kernel, rays, accept, out) }
    }

    /// The packet walk.
    ///
    /// Closest hits: children are taken in order of the nearest entry distance among
    /// the rays that entered them; a popped entry keeps only the rays whose current
    /// hit may still lie in its box.
    ///
    /// `any`: children in slot order (the same for every ray of the packet, and
    /// the order each ray's own `any` walk takes), so each ray meets its leaves in
    /// the order of its own walk and stops at the same first hit; a ray leaves the
    /// packet when it has one.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn packet_walk<T: ChildTest, K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        rays: &[Ray; PACKET],
        accept: &impl Fn(u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        let rc: [RayConsts; PACKET] = std::array::from_fn(|k| {
            RayConsts::new(rays[k].origin, rays[k].direction, rays[k].tmin)
        });
        let p: [K::Prepared; PACKET] =
            std::array::from_fn(|k| kernel.prepare(rays[k].origin, rays[k].direction));
        let mut tmax: [f32; PACKET] = std::array::from_fn(|k| rays[k].tmax);
        let mut limit: [f32; PACKET] = std::array::from_fn(|k| node::widen_tmax(tmax[k]));
        let mut hits: [Option<Hit>; PACKET] = [None; PACKET];
        // Rays still walking (`any` drops a ray at its first hit).
        let mut active: u32 = (1 << PACKET) - 1;
        let one_octant = rc.iter().all(|r| r.sign == rc[0].sign);
        let mut stack: Stack<Entry> = Stack::new();
        let mut cur = Entry {
            child: 0,
            count: 0,
            rays: active,
            dist: 0.0,
        };
        loop {
            if cur.count == 0 {
                let node = &self.nodes[cur.child as usize];
                let mut child_rays = [0u32; 8];
                let mut child_near = [0f32; 8];
                // SAFETY: forwarded from the caller.
                let union = unsafe {
                    T::test_packet(
                        node,
                        &rc,
                        cur.rays,
                        &limit,
                        one_octant,
                        &mut child_rays,
                        &mut child_near,
                    )
                };
                if union != 0 {
                    let entry = |slot: usize| Entry {
                        child: node.child[slot],
                        count: node.count[slot] as u32,
                        rays: child_rays[slot],
                        dist: child_near[slot],
                    };
                    if union & (union - 1) == 0 {
                        cur = entry(union.trailing_zeros() as usize);
                        continue;
                    }
                    // As a single walk does: each child straight to its place,
                    // nearest on top, ties by lowest slot (`any`: in slot order).
                    stack.make_room();
                    // SAFETY: forwarded from the caller.
                    let place = unsafe { places::<T, ANY>(&child_near, union) };
                    stack.push_placed(union, &place, entry);
                    cur = stack.pop_unchecked();
                    continue;
                }
            } else {
                let mut m = cur.rays;
                while m != 0 {
                    let k = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let (first, count, tmin) = (cur.child, cur.count, rays[k].tmin);
                    let hit = &mut hits[k];
                    self.leaf_visit::<K, ANY>(&p[k], first, count, tmin, &mut tmax[k], accept, hit);
                    if ANY && hit.is_some() {
                        active &= !(1 << k);
                    }
                    limit[k] = node::widen_tmax(tmax[k]);
                }
                if active == 0 {
                    break;
                }
            }
            let Some(next) = self.next_entry::<ANY>(&mut stack, active, &limit) else {
                break;
            };
            cur = next;
        }
        out.copy_from_slice(&hits);
    }

    /// Pops entries until one still has rays to walk it: the active ones, and for
    /// closest hits only those whose current hit may still lie in the box (`any`'s
    /// keys are not distances, and its `tmax` never shrinks).
    #[inline(always)]
    fn next_entry<const ANY: bool>(
        &self,
        stack: &mut Stack<Entry>,
        active: u32,
        limit: &[f32; PACKET],
    ) -> Option<Entry> {
        loop {
            let mut e = stack.pop()?;
            e.rays &= active;
            if !ANY {
                let mut m = e.rays;
                while m != 0 {
                    let k = m.trailing_zeros() as usize;
                    m &= m - 1;
                    if e.dist > limit[k] {
                        e.rays &= !(1 << k);
                    }
                }
            }
            if e.rays != 0 {
                return Some(e);
            }
        }
    }
}
