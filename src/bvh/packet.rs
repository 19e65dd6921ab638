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

use super::dispatch::Walk;
use super::leaf::{Leaf, LeafVisit};
use super::node::{self, ChildTest, RayConsts};
use super::stack::{Stack, StackEntry, places};
use super::tree::{Bvh, Hit};
use crate::intersect::Kernel;
use crate::ray::Ray;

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
        self.dispatch(PacketWalk::<K, _, ANY> {
            bvh: self,
            kernel,
            rays,
            accept,
            out,
        });
    }
}

/// The packet walk, as a [`Walk`].
///
/// Closest hits: children are taken in order of the nearest entry distance among
/// the rays that entered them; a popped entry keeps only the rays whose current
/// hit may still lie in its box.
///
/// `any`: children in slot order (the same for every ray of the packet, and
/// the order each ray's own `any` walk takes), so each ray meets its leaves in
/// the order of its own walk and stops at the same first hit; a ray leaves the
/// packet when it has one.
struct PacketWalk<'a, K: Kernel, A, const ANY: bool> {
    bvh: &'a Bvh,
    kernel: K,
    rays: &'a [Ray; PACKET],
    accept: &'a A,
    out: &'a mut [Option<Hit>],
}

impl<K: Kernel, A: Fn(u32) -> bool, const ANY: bool> Walk for PacketWalk<'_, K, A, ANY> {
    type Output = ();

    #[inline(always)]
    unsafe fn walk<T: ChildTest>(self) {
        let PacketWalk {
            bvh,
            kernel,
            rays,
            accept,
            out,
        } = self;
        let mut state = Rays::<K>::new(kernel, rays);
        let mut stack: Stack<Entry> = Stack::new();
        let mut cur = Entry {
            child: 0,
            count: 0,
            rays: state.active,
            dist: 0.0,
        };
        loop {
            if cur.count == 0 {
                // SAFETY: forwarded from the caller.
                if let Some(next) = unsafe { state.enter::<T, ANY>(bvh, cur, &mut stack) } {
                    cur = next;
                    continue;
                }
            } else {
                state.leaf::<ANY>(bvh, cur, accept);
                if state.active == 0 {
                    break;
                }
            }
            let Some(next) = next_entry::<ANY>(&mut stack, state.active, &state.limit) else {
                break;
            };
            cur = next;
        }
        out.copy_from_slice(&state.hits);
    }
}

/// The packet's rays as the walk goes: their constants for the child test and the
/// kernel, their `tmax` (and the widened limit the child test compares with), the
/// hits so far, and which rays still walk (`any` drops a ray at its first hit).
struct Rays<'a, K: Kernel> {
    rays: &'a [Ray; PACKET],
    rc: [RayConsts; PACKET],
    p: [K::Prepared; PACKET],
    tmax: [f32; PACKET],
    limit: [f32; PACKET],
    hits: [Option<Hit>; PACKET],
    active: u32,
    /// All rays share an octant (see [`ChildTest::test_packet`]).
    one_octant: bool,
}

impl<'a, K: Kernel> Rays<'a, K> {
    #[inline(always)]
    fn new(kernel: K, rays: &'a [Ray; PACKET]) -> Self {
        let rc: [RayConsts; PACKET] = std::array::from_fn(|k| {
            RayConsts::new(rays[k].origin, rays[k].direction, rays[k].tmin)
        });
        let p: [K::Prepared; PACKET] =
            std::array::from_fn(|k| kernel.prepare(rays[k].origin, rays[k].direction));
        let tmax: [f32; PACKET] = std::array::from_fn(|k| rays[k].tmax);
        let limit: [f32; PACKET] = std::array::from_fn(|k| node::widen_tmax(tmax[k]));
        let one_octant = rc.iter().all(|r| r.sign == rc[0].sign);
        Rays {
            rays,
            rc,
            p,
            tmax,
            limit,
            hits: [None; PACKET],
            active: (1 << PACKET) - 1,
            one_octant,
        }
    }

    /// Tests node `cur.child` against the rays of `cur`: the child to take next
    /// when some ray enters one (the others pushed, nearest on top, ties by lowest
    /// slot; `any`: in slot order, as a single walk does), else None.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn enter<T: ChildTest, const ANY: bool>(
        &self,
        bvh: &Bvh,
        cur: Entry,
        stack: &mut Stack<Entry>,
    ) -> Option<Entry> {
        let node = &bvh.nodes[cur.child as usize];
        let mut child_rays = [0u32; 8];
        let mut child_near = [0f32; 8];
        let (rc, limit, one_octant) = (&self.rc, &self.limit, self.one_octant);
        // SAFETY: forwarded from the caller.
        let union = unsafe {
            T::test_packet(
                node,
                rc,
                cur.rays,
                limit,
                one_octant,
                &mut child_rays,
                &mut child_near,
            )
        };
        if union == 0 {
            return None;
        }
        let entry = |slot: usize| Entry {
            child: node.child[slot],
            count: node.count[slot] as u32,
            rays: child_rays[slot],
            dist: child_near[slot],
        };
        if union & (union - 1) == 0 {
            return Some(entry(union.trailing_zeros() as usize));
        }
        stack.make_room();
        // SAFETY: forwarded from the caller.
        let place = unsafe { places::<T, ANY>(&child_near, union) };
        stack.push_placed(union, &place, entry);
        Some(stack.pop_unchecked())
    }

    /// Visits leaf `cur` for each of its rays.
    #[inline(always)]
    fn leaf<const ANY: bool>(&mut self, bvh: &Bvh, cur: Entry, accept: &impl Fn(u32) -> bool) {
        let leaf = Leaf {
            first: cur.child,
            count: cur.count,
        };
        let mut m = cur.rays;
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            let mut visit = LeafVisit::<K, _> {
                prepared: &self.p[k],
                tmin: self.rays[k].tmin,
                accept,
                hit: &mut self.hits[k],
            };
            visit.visit::<ANY>(bvh, leaf, &mut self.tmax[k]);
            if ANY && self.hits[k].is_some() {
                self.active &= !(1 << k);
            }
            self.limit[k] = node::widen_tmax(self.tmax[k]);
        }
    }
}

/// Pops entries until one still has rays to walk it: the active ones, and for
/// closest hits only those whose current hit may still lie in the box (`any`'s
/// keys are not distances, and its `tmax` never shrinks).
#[inline(always)]
fn next_entry<const ANY: bool>(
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
