//! Single-ray traversal: the [`Walker`] that takes one ray through the tree a node
//! or a leaf at a time, and the one-ray queries built on it ([`Bvh::closest`],
//! [`Bvh::any`], [`Bvh::all`]).
//!
//! A walk honours `[tmin, tmax]` inclusively and never loses a child: the child
//! test is conservative (see [`super::node`]) and the stack grows as needed. Its
//! order is fixed by the ray and the tree alone: children nearest first, ties by
//! lowest slot, or, for `any`, in slot order, so the lockstep stream, which steps
//! the same walkers, gives every ray exactly the answer it gets here.

use super::dispatch::Walk;
use super::leaf::{Leaf, LeafVisit};
use super::node::{self, ChildTest, RayConsts, WideNode};
use super::prefetch::prefetch_child;
use super::stack::{Stack, StackEntry, places};
use super::tree::{Bvh, Hit, hit, sort_and_dedupe};
use crate::intersect::Kernel;
use crate::ray::Ray;

/// A child waiting on the traversal stack: node index (`count == 0`) or leaf
/// (first block, triangle count), and the distance at which the ray enters its box.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry {
    child: u32,
    count: u32,
    dist: f32,
}

impl StackEntry for Entry {
    const EMPTY: Entry = Entry {
        child: 0,
        count: 0,
        dist: 0.0,
    };
}

/// Whether a ray with this `tmin` needs the signed child test (`tmin < 0`, or NaN).
#[inline(always)]
pub(super) fn signed(tmin: f32) -> bool {
    tmin.is_nan() || tmin < 0.0
}

impl Bvh {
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
        self.traverse::<false>(ray, &mut tmax, |leaf, tmax| {
            self.leaf_hits::<K>(&p, leaf, ray.tmin, tmax, |id, h, _| {
                if accept(id) {
                    out.push(hit(h, id));
                }
                true
            })
        });
        sort_and_dedupe(out);
    }

    /// One ray's `any` (`ANY`) or closest hit.
    pub(super) fn one<K: Kernel, const ANY: bool>(
        &self,
        kernel: K,
        ray: &Ray,
        accept: &impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        let p = kernel.prepare(ray.origin, ray.direction);
        let mut hit = None;
        let mut tmax = ray.tmax;
        let mut leaves = LeafVisit::<K, _> {
            prepared: &p,
            tmin: ray.tmin,
            accept,
            hit: &mut hit,
        };
        self.traverse::<ANY>(ray, &mut tmax, |leaf, tmax| {
            leaves.visit::<ANY>(self, leaf, tmax)
        });
        hit
    }

    /// Walks every leaf whose box the ray may cross within `[tmin, *tmax]`, nearest
    /// boxes first (in slot order with `SLOT_ORDER`); `visit(leaf, tmax)` may shrink
    /// `tmax`, and returning false stops the walk. Dispatches to the child test of
    /// [`Bvh::simd_path`], signed for rays with `tmin < 0`.
    #[inline(always)]
    fn traverse<const SLOT_ORDER: bool>(
        &self,
        ray: &Ray,
        tmax: &mut f32,
        visit: impl FnMut(Leaf, &mut f32) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let bvh = self;
        if signed(ray.tmin) {
            self.dispatch(Traverse::<_, true, SLOT_ORDER> {
                bvh,
                ray,
                tmax,
                visit,
            });
        } else {
            self.dispatch(Traverse::<_, false, SLOT_ORDER> {
                bvh,
                ray,
                tmax,
                visit,
            });
        }
    }
}

/// One ray's walk to the end (see [`Bvh::traverse`]), as a [`Walk`].
struct Traverse<'a, V, const SIGNED: bool, const SLOT_ORDER: bool> {
    bvh: &'a Bvh,
    ray: &'a Ray,
    tmax: &'a mut f32,
    visit: V,
}

impl<V, const SIGNED: bool, const SLOT_ORDER: bool> Walk for Traverse<'_, V, SIGNED, SLOT_ORDER>
where
    V: FnMut(Leaf, &mut f32) -> bool,
{
    type Output = ();

    #[inline(always)]
    unsafe fn walk<T: ChildTest>(self) {
        let Traverse {
            bvh,
            ray,
            tmax,
            mut visit,
        } = self;
        let mut w = Walker::<SIGNED, SLOT_ORDER>::new(ray, *tmax);
        // SAFETY: forwarded from the caller.
        while unsafe { w.step::<T>(bvh, tmax, &mut visit) } {}
    }
}

/// One ray's traversal state, advanced a node or a leaf at a time by
/// [`Walker::step`]. Children the ray enters are taken nearest first, ties by slot
/// (with `SLOT_ORDER`, for `any`: in slot order): one child is entered directly, the
/// nearer of two is entered and the other pushed, three or more are written
/// straight to their sorted places ([`ChildTest::farther`], no compare-and-
/// move loop) and the nearest popped. Popped entries farther than the current
/// `tmax` are dropped. With `SIGNED` the walk uses the signed child test (rays with
/// `tmin < 0`).
pub(super) struct Walker<const SIGNED: bool, const SLOT_ORDER: bool> {
    r: RayConsts,
    /// What boxes are compared with (see [`ChildTest`]); follows `tmax`.
    limit: f32,
    cur: Entry,
    near: [f32; 8],
    stack: Stack<Entry>,
}

impl<const SIGNED: bool, const SLOT_ORDER: bool> Walker<SIGNED, SLOT_ORDER> {
    #[inline(always)]
    pub(super) fn new(ray: &Ray, tmax: f32) -> Self {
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
    pub(super) fn reset(&mut self, ray: &Ray, tmax: f32) {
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
    pub(super) unsafe fn step<T: ChildTest>(
        &mut self,
        bvh: &Bvh,
        tmax: &mut f32,
        visit: &mut impl FnMut(Leaf, &mut f32) -> bool,
    ) -> bool {
        if self.cur.count == 0 {
            let node = &bvh.nodes[self.cur.child as usize];
            // SAFETY: forwarded from the caller.
            let mask = unsafe { T::test::<SIGNED>(node, &self.r, self.limit, &mut self.near) };
            if mask != 0 {
                // SAFETY: forwarded from the caller.
                unsafe { self.enter::<T>(bvh, node, mask) };
                return true;
            }
        } else {
            let leaf = Leaf {
                first: self.cur.child,
                count: self.cur.count,
            };
            if !visit(leaf, tmax) {
                return false;
            }
            self.limit = Self::widen(*tmax);
        }
        self.pop()
    }

    /// Makes the nearest of `node`'s children in `mask` (not empty; entry distances
    /// in `self.near`) the current entry and pushes the others, asking for their
    /// memory on the way.
    ///
    /// # Safety
    /// The CPU must support `T`'s instruction set.
    #[inline(always)]
    unsafe fn enter<T: ChildTest>(&mut self, bvh: &Bvh, node: &WideNode, mask: u32) {
        let near = &self.near;
        let entry = |slot: u32| Entry {
            child: node.child[slot as usize],
            count: node.count[slot as usize] as u32,
            // In slot order the key is the slot (the two-child case compares it;
            // `places` ignores it).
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
            // The walk comes back to it after the other rays' steps.
            prefetch_child(bvh, self.cur.child, self.cur.count != 0);
            return;
        }
        // Ask for the children's memory now, so their cache misses overlap
        // instead of queueing one after another.
        let mut m = mask;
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
            return;
        }
        // Each child goes straight to its place, no compare-and-move loop.
        // SAFETY: forwarded from the caller.
        let place = unsafe { places::<T, SLOT_ORDER>(&self.near, mask) };
        self.stack
            .push_placed(mask, &place, |slot| entry(slot as u32));
        self.cur = self.stack.pop_unchecked();
    }

    /// Pops the next entry still in reach into the current one; false when the
    /// stack is empty.
    #[inline(always)]
    fn pop(&mut self) -> bool {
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
